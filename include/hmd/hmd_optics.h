/*
 * libhmd optics: the lens model, projection, hidden-area and warp meshes of
 * a device, all computed from the lens parameters in the headset's own
 * config (never per model). Included by hmd.h.
 *
 * Coordinates
 *   Panel UV and render-target UV: origin top left, v down, 0..1 per eye.
 *   Tangents (projection, visibility mask): x right, y up, on the z = -1
 *   plane, as OpenXR. hmd_fov_tan follows OpenVR's GetProjectionRaw: y down,
 *   so top < 0 < bottom.
 *
 * Cost: the lens model is ready at open. The hidden-area mesh is traced on
 * the first call that needs it (tens of ms per eye); the warp mesh on the
 * first hmd_device_get_warp_mesh / hmd_device_get_eye_optics with warp
 * (about 1 s per eye: it measures the error at every panel pixel). Both are
 * cached for the device's life.
 * Thread rules: as hmd.h.
 */
#ifndef HMD_HMD_OPTICS_H
#define HMD_HMD_OPTICS_H

#include "hmd/hmd.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hmd_eye { HMD_EYE_LEFT = 0, HMD_EYE_RIGHT = 1 } hmd_eye;

typedef struct hmd_vec2f {
    float x, y;            /* layout of XrVector2f */
} hmd_vec2f;

/* OpenVR ComputeDistortion: render-target UVs to sample for each channel at
 * one panel UV. valid is 0 where no channel's lens model reaches (past the
 * r^2 cutoff); a channel that does not reach gets (-1, -1). */
typedef struct hmd_distortion_uv {
    float red[2], green[2], blue[2];
    int valid;
} hmd_distortion_uv;

typedef struct hmd_fov_tan {
    double left, right, top, bottom;
} hmd_fov_tan;

/* Values of XrVisibilityMaskTypeKHR. */
typedef enum hmd_visibility_mask_kind {
    HMD_VISIBILITY_MASK_HIDDEN_TRIANGLES = 1,
    HMD_VISIBILITY_MASK_VISIBLE_TRIANGLES = 2,
    HMD_VISIBILITY_MASK_LINE_LOOP = 3
} hmd_visibility_mask_kind;

/* One warp-mesh vertex, 32 bytes, ready for a Vulkan vertex buffer:
 * location 0 pos (panel NDC of the eye's half, 2*panel_uv - 1, y down),
 * locations 1-3 the render-target UV to sample for red, green, blue.
 * Indices are a uint32 triangle list, clockwise in Vulkan's y-down NDC. */
typedef struct hmd_warp_vertex {
    float pos[2];
    float uv_red[2], uv_green[2], uv_blue[2];
} hmd_warp_vertex;

/* What one eye's optics came to, for tools and logs. */
typedef struct hmd_eye_optics {
    uint32_t size;                      /* in: sizeof(hmd_eye_optics); out: the bytes written */
    hmd_fov_tan fov;
    uint32_t recommended_width_px, recommended_height_px;
    double recommended_scalar;          /* render size / panel size at scale 1 */
    uint32_t hidden_boundary_vertices;  /* vertices of the line loop */
    uint32_t hidden_mesh_vertices, hidden_mesh_triangles;
    double hidden_tolerance_px;         /* boundary within this of the traced one */
    double fill_saved;                  /* share of render-target pixels hidden */
    uint32_t warp_grid;                 /* cells per side; 0 when not built */
    uint32_t warp_vertices, warp_triangles;
    double warp_error_max_px, warp_error_p99_px, warp_error_p50_px; /* panel px, vs the exact map */
    double culled_share;                /* share of panel pixels no longer shaded */
    double culled_outside, culled_hidden, culled_wrap; /* by step */
} hmd_eye_optics;

HMD_API hmd_result hmd_device_compute_distortion(hmd_device *dev, hmd_eye eye, float u, float v,
                                                 hmd_distortion_uv *out);
HMD_API hmd_result hmd_device_get_projection_raw(hmd_device *dev, hmd_eye eye, hmd_fov_tan *out);
/* Render-target size for 1:1 pixels at the lens centre times scale (0: the
 * device's hmd_device_open_info.render_scale, itself 1 by default; lower for
 * slower GPUs; otherwise 0.05..16, else HMD_ERROR_INVALID_ARGUMENT). */
HMD_API hmd_result hmd_device_get_recommended_size(hmd_device *dev, hmd_eye eye, double scale,
                                                   uint32_t *width_px, uint32_t *height_px);
/* XR_KHR_visibility_mask form; two-call idiom on both arrays. */
HMD_API hmd_result hmd_device_get_visibility_mask(hmd_device *dev, hmd_eye eye,
                                                  hmd_visibility_mask_kind kind,
                                                  uint32_t vertex_capacity, uint32_t *vertex_count,
                                                  hmd_vec2f *vertices, uint32_t index_capacity,
                                                  uint32_t *index_count, uint32_t *indices);
/* OpenVR GetHiddenAreaMesh form: unindexed, render-target UV. */
HMD_API hmd_result hmd_device_get_hidden_area_mesh(hmd_device *dev, hmd_eye eye,
                                                   hmd_visibility_mask_kind kind,
                                                   uint32_t vertex_capacity, uint32_t *vertex_count,
                                                   hmd_vec2f *vertices_uv);
HMD_API hmd_result hmd_device_get_warp_mesh(hmd_device *dev, hmd_eye eye, uint32_t vertex_capacity,
                                            uint32_t *vertex_count, hmd_warp_vertex *vertices,
                                            uint32_t index_capacity, uint32_t *index_count,
                                            uint32_t *indices);
/* with_warp 0 skips the (slow) warp mesh: its fields are then 0. */
HMD_API hmd_result hmd_device_get_eye_optics(hmd_device *dev, hmd_eye eye, int with_warp,
                                             hmd_eye_optics *out);

#ifdef __cplusplus
}
#endif
#endif
