/*
 * hidden_area: the part of one eye's render target that no lens channel
 * shows, traced from the lens model (never a fixed octagon), and its meshes.
 *
 * Contract
 *   A render-target point is visible when some colour channel's inverse map
 *   (optics_lens.h) succeeds, i.e. lands within undistort_r2_cutoff, and
 *   lands on that eye's panel (panel UV in 0..1). The visible region is
 *   star-shaped about the green lens centre: the boundary is found along
 *   rays from it (a march of 8 px steps, then bisection to 1e-3 px), and the
 *   region is clipped to the render target. The boundary polygon has the
 *   fewest vertices this greedy subdivision finds that keeps every traced
 *   boundary point within tol_px (default 1) render-target pixels of it;
 *   its vertices lie on the traced boundary, and the rays to the four
 *   render-target corners are always vertices (so the hidden mesh needs no
 *   corner special case).
 *
 * Meshes (hidden_area_mesh_get, XR_KHR_visibility_mask form)
 *   HIDDEN_AREA_HIDDEN: triangles covering render target minus polygon;
 *   HIDDEN_AREA_VISIBLE: a fan from the lens centre over the polygon;
 *   HIDDEN_AREA_LINE_LOOP: the polygon, indices 0..n-1 in order.
 *   Vertices are tangents (x, y) on z = -1, x right, y up (optics_view.h);
 *   triangles are counter-clockwise there (positive signed area), indices
 *   uint32 into that call's vertex array. hidden_area_openvr_get gives the
 *   OpenVR GetHiddenAreaMesh form: unindexed (3 vertices per triangle, or
 *   the loop's vertices in order) in render-target UV (origin top left, v
 *   down), same vertex order, hence clockwise as seen with v down.
 *   Two-call idiom as OpenXR: a zero capacity only reports the count(s);
 *   a non-zero capacity below the count is HMD_ERROR_SIZE_INSUFFICIENT
 *   (counts still written).
 *
 * Thread rules: a built hidden_area is read-only; any thread may read it.
 * Cost: building takes some thousand boundary traces (tens of ms); the
 *   getters are linear in the vertex count.
 */
#ifndef HMD_OPTICS_HIDDEN_AREA_H
#define HMD_OPTICS_HIDDEN_AREA_H

#include <stdint.h>

#include "optics/optics_lens.h"
#include "optics/optics_view.h"

#define HIDDEN_AREA_MAX_VERTICES 4096

typedef struct hidden_area_params {
    double tol_px;            /* boundary bound, render-target pixels; 0 = 1 */
    uint32_t rt_width_px;     /* render-target size that defines a pixel; */
    uint32_t rt_height_px;    /*   0 = optics_recommended_size at scale 1 */
} hidden_area_params;

typedef struct hidden_area {
    double center_rt_uv[2];   /* where the rays start (green lens centre) */
    double rt_px[2];          /* render-target size the tolerance is in */
    double tol_px;
    uint32_t count;           /* polygon vertices */
    /* In order of increasing angle in render-target pixels (v down), which is
     * clockwise as seen with y up; the getters reverse it for CCW output. */
    double rt_uv[HIDDEN_AREA_MAX_VERTICES][2];
    double angle[HIDDEN_AREA_MAX_VERTICES]; /* ray angle of each vertex, rad */
    double fill_saved;        /* share of render-target area under the hidden mesh */
    uint32_t traces;          /* boundary traces spent building */
} hidden_area;

typedef enum hidden_area_kind {
    HIDDEN_AREA_HIDDEN = 0,
    HIDDEN_AREA_VISIBLE = 1,
    HIDDEN_AREA_LINE_LOOP = 2
} hidden_area_kind;

/* 1 when some channel's inverse lands within the cutoff on the panel. */
int hidden_area_rt_visible(const lens_eye_model *m, const double rt_uv[2]);

/* Distance (render-target pixels) from the centre to the traced boundary
 * along the ray at `angle` (radians, in render-target pixels, v down),
 * clipped to the render target. */
double hidden_area_trace(const lens_eye_model *m, const double center_rt_uv[2],
                         const double rt_px[2], double angle);

/* HMD_ERROR_INVALID_ARGUMENT when the lens centre is not visible (nothing to
 * trace from), HMD_ERROR_SIZE_INSUFFICIENT when the bound needs more than
 * HIDDEN_AREA_MAX_VERTICES vertices. params may be NULL. */
hmd_result hidden_area_build(hidden_area *ha, const lens_eye_model *m,
                             const hidden_area_params *params, char *err, size_t err_cap);

/* 1 when rt_uv is inside the visible polygon (boundary included). O(log n). */
int hidden_area_polygon_contains(const hidden_area *ha, const double rt_uv[2]);

hmd_result hidden_area_mesh_get(const hidden_area *ha, const optics_view *view,
                                hidden_area_kind kind, uint32_t vertex_capacity,
                                uint32_t *vertex_count, float (*vertices_tan)[2],
                                uint32_t index_capacity, uint32_t *index_count,
                                uint32_t *indices);

hmd_result hidden_area_openvr_get(const hidden_area *ha, hidden_area_kind kind,
                                  uint32_t vertex_capacity, uint32_t *vertex_count,
                                  float (*vertices_rt_uv)[2]);

#endif
