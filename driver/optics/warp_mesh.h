/*
 * warp_mesh: the distortion mesh of one eye, ready for a Vulkan vertex
 * buffer. The compositor draws it over the eye's viewport on the panel and
 * samples the render target at three UVs per vertex (red, green, blue),
 * linearly interpolated across each triangle by the GPU.
 *
 * Vertex layout (32 bytes, tightly packed, binding stride 32):
 *   offset  0  float pos[2]   Vulkan NDC of the eye's viewport: 2 * panel UV - 1
 *                             (x right, y DOWN, -1..1 across that eye's pixels)
 *   offset  8  float uv_r[2]  render-target UV of red (origin top left, v down)
 *   offset 16  float uv_g[2]  green
 *   offset 24  float uv_b[2]  blue
 *   Indices: uint32, triangle list (VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST);
 *   every triangle is clockwise in Vulkan's sense (VK_FRONT_FACE_CLOCKWISE),
 *   or draw with culling off. Sample with CLAMP_TO_BORDER, black border:
 *   a UV outside 0..1 then shows black, as it should.
 *
 * Grid
 *   N x N cells over the eye's panel in panel UV, two triangles per cell.
 *   Vertex UVs are the exact lens map (optics_lens.h) within the cutoff;
 *   past it (where the map is not trusted) the radial profile is continued
 *   linearly from the cutoff, so cells that straddle it interpolate smoothly
 *   and their far side falls outside the image (those pixels show nothing
 *   visible: see culling). N is the coarsest for which the warp error is
 *   within target_px (default 0.5) over the visible area.
 *
 * Warp error (a definition)
 *   At a panel pixel centre where a channel is visible (within the cutoff,
 *   its exact UV inside 0..1 and not under the hidden-area mesh), the
 *   interpolated UV differs from the exact one by e (render-target UV). The
 *   error is |J^-1 e| in panel pixels, J the exact map's Jacobian there:
 *   how far across the panel the shown texel belongs. Max, p50, p99 over
 *   all visible (pixel, channel) pairs of the triangles as rasterised.
 *   The grid search estimates it on every 4th pixel each way; the reported
 *   numbers are from every pixel of the final mesh.
 *
 * Culling, each step measured as a share of the eye's panel pixels
 *   1. cells where no pixel has a channel within the cutoff with its UV in 0..1;
 *   2. cells where no pixel is visible (all such UVs lie under the hidden mesh);
 *   3. shrink-wrap: each vertex on the kept region's edge moves towards the
 *      lens centre as far as it can (up to one cell diagonal, triangles kept
 *      the right way round) without uncovering a visible pixel.
 *   All three decide on panel pixel centres, so no visible pixel is culled.
 *
 * Thread rules: a built mesh is read-only. Cost: build about 1 s per eye for
 *   a 1440x1600 panel (the per-pixel measurement dominates); get is a copy.
 */
#ifndef HMD_OPTICS_WARP_MESH_H
#define HMD_OPTICS_WARP_MESH_H

#include <stdint.h>

#include "optics/hidden_area.h"
#include "optics/optics_lens.h"

#define WARP_MAX_GRID 256

typedef struct warp_vertex {
    float pos[2];
    float uv_r[2];
    float uv_g[2];
    float uv_b[2];
} warp_vertex;

typedef struct warp_params {
    double target_px;   /* max warp error, panel pixels; 0 = 0.5 */
    uint32_t grid;      /* cells per side; 0 = the coarsest meeting target_px */
    uint32_t max_grid;  /* search limit; 0 = WARP_MAX_GRID */
    int no_cull;        /* 1: keep every cell (for measuring a bare grid) */
    int no_shrink_wrap; /* 1: skip step 3 */
} warp_params;

typedef struct warp_error {
    double max_px, p50_px, p99_px;
    uint64_t samples;   /* (pixel, channel) pairs measured */
} warp_error;

typedef struct warp_stats {
    uint32_t grid;
    warp_error channel[3];     /* red, green, blue */
    warp_error all;            /* the three pooled */
    uint64_t panel_pixels;
    uint64_t visible_pixels;   /* some channel visible */
    double culled_outside;     /* step 1, share of panel pixels */
    double culled_hidden;      /* step 2 */
    double culled_wrap;        /* step 3 */
    double culled_total;       /* share of panel pixels no triangle covers */
    uint32_t cells, cells_kept, vertices_moved;
    uint32_t grids_tried;      /* grid search evaluations */
} warp_stats;

typedef struct warp_mesh {
    warp_vertex *vertices;     /* malloc'd; warp_mesh_free */
    uint32_t *indices;
    uint32_t vertex_count, index_count;
    warp_stats stats;
} warp_mesh;

/* The eye's hidden area must have been built from the same model. On error
 * the mesh is empty: HMD_ERROR_OUT_OF_MEMORY, HMD_ERROR_INVALID_ARGUMENT
 * (grid out of 1..WARP_MAX_GRID, panel size missing). A target no grid up to
 * max_grid meets gives the finest grid and HMD_SUCCESS; check stats. */
hmd_result warp_mesh_build(warp_mesh *wm, const lens_eye_model *m, const hidden_area *ha,
                           const warp_params *params, char *err, size_t err_cap);
void warp_mesh_free(warp_mesh *wm);

/* Two-call idiom: a zero capacity reports the counts; a non-zero capacity
 * below a count is HMD_ERROR_SIZE_INSUFFICIENT (counts still written). */
hmd_result warp_mesh_get(const warp_mesh *wm, uint32_t vertex_capacity, uint32_t *vertex_count,
                         warp_vertex *vertices, uint32_t index_capacity, uint32_t *index_count,
                         uint32_t *indices);

/* The UV a vertex at panel_uv carries for a channel: the exact map within the
 * cutoff, the linear continuation of the radial profile past it. */
void warp_vertex_uv(const lens_eye_model *m, int channel, double u, double v, double rt_uv[2]);

#endif
