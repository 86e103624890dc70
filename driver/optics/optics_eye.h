/*
 * optics_eye: everything optical about one eye, built from the config in one
 * call (lens model, view, hidden area, warp mesh), and the summary that
 * `hmd-replay --optics` prints. The glue for the public API: a device keeps
 * one optics_eye per eye, built on first use (the warp mesh's search and
 * measurement take about a second per eye; the rest is milliseconds).
 *
 * Thread rules: build/free from one thread; a built optics_eye is read-only.
 */
#ifndef HMD_OPTICS_EYE_H
#define HMD_OPTICS_EYE_H

#include "optics/hidden_area.h"
#include "optics/optics_lens.h"
#include "optics/optics_view.h"
#include "optics/warp_mesh.h"

typedef struct optics_eye_params {
    double render_scale;          /* recommended size multiplier; 0 = 1 */
    hidden_area_params hidden;    /* zero = 1 px at the recommended size */
    warp_params warp;             /* zero = 0.5 px target, grid searched */
    int skip_warp;                /* 1: no warp mesh (cheap builds) */
} optics_eye_params;

typedef struct optics_eye {
    lens_eye_model lens;
    optics_view view;
    optics_recommended_size size;
    hidden_area *hidden;          /* malloc'd (it is 96 KiB) */
    warp_mesh warp;               /* empty when skip_warp */
    int64_t hidden_build_ns, warp_build_ns;
} optics_eye;

/* params may be NULL. On error nothing is left allocated and err says why. */
hmd_result optics_eye_build(optics_eye *oe, const vive_device_desc *desc, int eye,
                            const optics_eye_params *params, char *err, size_t err_cap);
void optics_eye_free(optics_eye *oe);

/* Per eye, what `hmd-replay --optics` prints. */
typedef struct optics_eye_summary {
    optics_fov_tan fov;               /* OpenVR GetProjectionRaw tangents (y down) */
    uint32_t recommended_width_px, recommended_height_px;
    double recommended_scalar;        /* size / panel size, 1:1 at the lens centre */
    uint32_t hidden_boundary_vertices;/* polygon vertices (line loop) */
    uint32_t hidden_mesh_vertices, hidden_mesh_triangles; /* HIDDEN_AREA_HIDDEN */
    double hidden_tol_px;
    double fill_saved;                /* share of render-target pixels hidden */
    uint32_t warp_grid;               /* cells per side; 0 when not built */
    uint32_t warp_vertices, warp_triangles;
    double warp_error_max_px, warp_error_p99_px, warp_error_p50_px;
    double culled_outside, culled_hidden, culled_wrap, culled_total; /* panel shares */
    int64_t hidden_build_ns, warp_build_ns;
} optics_eye_summary;

void optics_eye_summarize(const optics_eye *oe, optics_eye_summary *out);

/* Build, summarise, free: one call for the print. */
hmd_result optics_eye_summary_get(const vive_device_desc *desc, int eye,
                                  const optics_eye_params *params, optics_eye_summary *out,
                                  char *err, size_t err_cap);

#endif
