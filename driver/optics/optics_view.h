/*
 * optics_view: field of view, projection and render-target size of one eye,
 * from the config's `intrinsics` and the lens model (PROTOCOL.md 3-4).
 *
 * Derivation (checked against both real configs, Vive and Index)
 *   The lens map's output q = t d + c lives in lens space; the render target
 *   spans n = (q_x, q_y * aspect) in [-(1 + grow), 1 + grow]^2, with n's y
 *   pointing down like v. `intrinsics` K = [[fx, 0, cx], [0, fy, cy],
 *   [0, 0, -1]] projects a view direction (x, y, -1) (OpenXR: x right, y up,
 *   looking down -z) to K (x, y, -1) = (fx x - cx, fy y - cy, 1), i.e. to
 *   NDC with y up. The data pin the link: cx = -centre_x and
 *   cy = +centre_y * aspect in both configs, so NDC_x = n_x and
 *   NDC_y = -n_y (the lens centre looks straight ahead). Hence
 *     tan_x = (n_x + cx) / fx,   tan_y(up) = (cy - n_y) / fy,
 *   and the render target's edges n = +-(1 + grow) give the tangents.
 *
 * Coordinates
 *   Tangent space: the OpenXR view frame, a point (x, y) on the plane z = -1,
 *   x right, y up. Render-target UV: origin top left, v down (optics_lens.h).
 *   optics_projection_raw follows OpenVR GetProjectionRaw: tangents of the
 *   left, right, top and bottom edges with y pointing DOWN, so on these
 *   headsets left < 0 < right and top < 0 < bottom (as SteamVR reports).
 *
 * Thread rules: pure functions; any thread. Cost: a few flops.
 */
#ifndef HMD_OPTICS_VIEW_H
#define HMD_OPTICS_VIEW_H

#include <stdint.h>

#include "vive/vive_config.h"
#include "optics/optics_lens.h"

typedef struct optics_view {
    double fx, fy, cx, cy;   /* from intrinsics */
    double grow;             /* grow_for_undistort */
} optics_view;

/* HMD_ERROR_INVALID_ARGUMENT when fx or fy is not positive or K[2][2] != -1. */
hmd_result optics_view_init(optics_view *v, const vive_eye *eye, char *err, size_t err_cap);

/* OpenVR GetProjectionRaw (y down, see above). */
typedef struct optics_fov_tan {
    double left, right, top, bottom;
} optics_fov_tan;

void optics_projection_raw(const optics_view *v, optics_fov_tan *out);

/* Render-target UV <-> tangent space (x right, y up on z = -1). Affine. */
void optics_rt_uv_to_tan(const optics_view *v, const double rt_uv[2], double tan_xy[2]);
void optics_tan_to_rt_uv(const optics_view *v, const double tan_xy[2], double rt_uv[2]);

/* Recommended render-target size for one eye. The scalar is chosen so that
 * at the lens centre one render-target pixel lands on one panel pixel: the
 * lens map's derivative there is d(0)/(1 + grow) (render-target widths per
 * panel width, both axes), so the target needs (1 + grow)/d(0) times the
 * panel's pixels; with d(0) = 1 + k4 per channel, the largest over the three
 * channels (none undersampled). scale multiplies it (1 = 1:1 at the centre;
 * SteamVR's 100 % for the Vive is 1.4 / 1.6 of that). */
typedef struct optics_recommended_size {
    uint32_t width_px, height_px;
    double scalar;           /* size / panel size at scale 1 */
    double scalar_channel[3];
} optics_recommended_size;

void optics_recommended_size_get(const lens_eye_model *m, double scale,
                                 optics_recommended_size *out);

#endif
