#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "optics/optics_eye.h"

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

hmd_result optics_eye_build(optics_eye *oe, const vive_device_desc *desc, int eye,
                            const optics_eye_params *params, char *err, size_t err_cap)
{
    memset(oe, 0, sizeof *oe);
    optics_eye_params p = params ? *params : (optics_eye_params){0};
    hmd_result r = lens_eye_model_init(&oe->lens, desc, eye, err, err_cap);
    if (r == HMD_SUCCESS)
        r = optics_view_init(&oe->view, &desc->eye[eye], err, err_cap);
    if (r != HMD_SUCCESS)
        return r;
    optics_recommended_size_get(&oe->lens, p.render_scale > 0 ? p.render_scale : 1.0, &oe->size);
    oe->hidden = malloc(sizeof *oe->hidden);
    if (!oe->hidden)
        return vive_fail(HMD_ERROR_OUT_OF_MEMORY, err, err_cap, "optics: out of memory");
    int64_t t0 = now_ns();
    r = hidden_area_build(oe->hidden, &oe->lens, &p.hidden, err, err_cap);
    oe->hidden_build_ns = now_ns() - t0;
    if (r == HMD_SUCCESS && !p.skip_warp) {
        t0 = now_ns();
        r = warp_mesh_build(&oe->warp, &oe->lens, oe->hidden, &p.warp, err, err_cap);
        oe->warp_build_ns = now_ns() - t0;
    }
    if (r != HMD_SUCCESS)
        optics_eye_free(oe);
    return r;
}

void optics_eye_free(optics_eye *oe)
{
    free(oe->hidden);
    oe->hidden = NULL;
    warp_mesh_free(&oe->warp);
}

void optics_eye_summarize(const optics_eye *oe, optics_eye_summary *out)
{
    memset(out, 0, sizeof *out);
    optics_projection_raw(&oe->view, &out->fov);
    out->recommended_width_px = oe->size.width_px;
    out->recommended_height_px = oe->size.height_px;
    out->recommended_scalar = oe->size.scalar;
    if (oe->hidden) {
        uint32_t nv = 0, ni = 0;
        out->hidden_boundary_vertices = oe->hidden->count;
        if (hidden_area_mesh_get(oe->hidden, &oe->view, HIDDEN_AREA_HIDDEN, 0, &nv, NULL, 0, &ni,
                                 NULL) == HMD_SUCCESS) {
            out->hidden_mesh_vertices = nv;
            out->hidden_mesh_triangles = ni / 3;
        }
        out->hidden_tol_px = oe->hidden->tol_px;
        out->fill_saved = oe->hidden->fill_saved;
    }
    const warp_stats *st = &oe->warp.stats;
    if (oe->warp.vertices) {
        out->warp_grid = st->grid;
        out->warp_vertices = oe->warp.vertex_count;
        out->warp_triangles = oe->warp.index_count / 3;
        out->warp_error_max_px = st->all.max_px;
        out->warp_error_p99_px = st->all.p99_px;
        out->warp_error_p50_px = st->all.p50_px;
        out->culled_outside = st->culled_outside;
        out->culled_hidden = st->culled_hidden;
        out->culled_wrap = st->culled_wrap;
        out->culled_total = st->culled_total;
    }
    out->hidden_build_ns = oe->hidden_build_ns;
    out->warp_build_ns = oe->warp_build_ns;
}

hmd_result optics_eye_summary_get(const vive_device_desc *desc, int eye,
                                  const optics_eye_params *params, optics_eye_summary *out,
                                  char *err, size_t err_cap)
{
    optics_eye oe;
    hmd_result r = optics_eye_build(&oe, desc, eye, params, err, err_cap);
    if (r != HMD_SUCCESS)
        return r;
    optics_eye_summarize(&oe, out);
    optics_eye_free(&oe);
    return HMD_SUCCESS;
}
