/* The optics calls: lazily built per-eye optics (driver/optics) behind the
 * public hmd_optics.h. The lens model and hidden area are built together on
 * first use; the warp mesh, which costs about a second, only when asked. */
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"
#include "api_struct.h"

_Static_assert(sizeof(hmd_warp_vertex) == sizeof(warp_vertex), "warp vertex layouts differ");
_Static_assert(sizeof(hmd_vec2f) == sizeof(float[2]), "hmd_vec2f is two floats");
_Static_assert((int)HMD_VISIBILITY_MASK_HIDDEN_TRIANGLES - 1 == (int)HIDDEN_AREA_HIDDEN &&
                   (int)HMD_VISIBILITY_MASK_VISIBLE_TRIANGLES - 1 == (int)HIDDEN_AREA_VISIBLE &&
                   (int)HMD_VISIBILITY_MASK_LINE_LOOP - 1 == (int)HIDDEN_AREA_LINE_LOOP,
               "mask kinds map by -1");

void api_optics_export(const optics_eye_summary *s, int with_warp, hmd_eye_optics *out)
{
    memset(out, 0, sizeof *out);
    out->size = sizeof *out;
    out->fov = (hmd_fov_tan){s->fov.left, s->fov.right, s->fov.top, s->fov.bottom};
    out->recommended_width_px = s->recommended_width_px;
    out->recommended_height_px = s->recommended_height_px;
    out->recommended_scalar = s->recommended_scalar;
    out->hidden_boundary_vertices = s->hidden_boundary_vertices;
    out->hidden_mesh_vertices = s->hidden_mesh_vertices;
    out->hidden_mesh_triangles = s->hidden_mesh_triangles;
    out->hidden_tolerance_px = s->hidden_tol_px;
    out->fill_saved = s->fill_saved;
    if (!with_warp)
        return;
    out->warp_grid = s->warp_grid;
    out->warp_vertices = s->warp_vertices;
    out->warp_triangles = s->warp_triangles;
    out->warp_error_max_px = s->warp_error_max_px;
    out->warp_error_p99_px = s->warp_error_p99_px;
    out->warp_error_p50_px = s->warp_error_p50_px;
    out->culled_share = s->culled_total;
    out->culled_outside = s->culled_outside;
    out->culled_hidden = s->culled_hidden;
    out->culled_wrap = s->culled_wrap;
}

void api_optics_free(api_device *dev)
{
    for (int e = 0; e < 2; e++) {
        if (dev->optics[e]) {
            optics_eye_free(dev->optics[e]);
            free(dev->optics[e]);
            dev->optics[e] = NULL;
        }
    }
}

/* Validates eye, builds the eye's optics (and its warp mesh when
 * want_warp) on first use. */
static hmd_result api_optics_eye(api_device *dev, hmd_eye eye, int want_warp, optics_eye **out)
{
    if (eye != HMD_EYE_LEFT && eye != HMD_EYE_RIGHT)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "eye %d is neither left (0) nor right (1)",
                        (int)eye);
    char err[256] = "";
    if (!dev->optics[eye]) {
        optics_eye *oe = calloc(1, sizeof *oe);
        if (!oe)
            return api_fail(dev->ctx, HMD_ERROR_OUT_OF_MEMORY, "optics: out of memory");
        optics_eye_params p = dev->optics_params;
        p.skip_warp = 1;
        hmd_result r = optics_eye_build(oe, &dev->desc, (int)eye, &p, err, sizeof err);
        if (r != HMD_SUCCESS) {
            free(oe);
            return api_fail(dev->ctx, r, "%s: optics of eye %d: %s", dev->transport->name, (int)eye, err);
        }
        dev->optics[eye] = oe;
    }
    optics_eye *oe = dev->optics[eye];
    if (want_warp && !dev->optics_warp_built[eye]) {
        warp_params wp = dev->optics_params.warp;
        hmd_result r = warp_mesh_build(&oe->warp, &oe->lens, oe->hidden, &wp, err, sizeof err);
        if (r != HMD_SUCCESS)
            return api_fail(dev->ctx, r, "%s: warp mesh of eye %d: %s", dev->transport->name, (int)eye,
                            err);
        dev->optics_warp_built[eye] = 1;
    }
    *out = oe;
    return HMD_SUCCESS;
}

static hmd_result api_locked_device_compute_distortion(api_device *dev, hmd_eye eye, float u, float v,
                                         hmd_distortion_uv *out)
{
    optics_eye *oe;
    hmd_result r = api_optics_eye(dev, eye, 0, &oe);
    if (r != HMD_SUCCESS)
        return r;
    if (!out)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "compute_distortion: out is NULL");
    optics_distortion_uv d;
    optics_compute_distortion(&oe->lens, u, v, &d);
    memcpy(out->red, d.red_rt_uv, sizeof out->red);
    memcpy(out->green, d.green_rt_uv, sizeof out->green);
    memcpy(out->blue, d.blue_rt_uv, sizeof out->blue);
    out->valid = d.valid;
    return HMD_SUCCESS;
}

hmd_result hmd_device_compute_distortion(hmd_device *handle, hmd_eye eye, float u, float v,
                                         hmd_distortion_uv *out)
{
    API_DEVICE_LOCKED(handle, api_locked_device_compute_distortion(dev, eye, u, v, out));
}

static hmd_result api_locked_device_get_projection_raw(api_device *dev, hmd_eye eye, hmd_fov_tan *out)
{
    optics_eye *oe;
    hmd_result r = api_optics_eye(dev, eye, 0, &oe);
    if (r != HMD_SUCCESS)
        return r;
    if (!out)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "get_projection_raw: out is NULL");
    optics_fov_tan f;
    optics_projection_raw(&oe->view, &f);
    *out = (hmd_fov_tan){f.left, f.right, f.top, f.bottom};
    return HMD_SUCCESS;
}

hmd_result hmd_device_get_projection_raw(hmd_device *handle, hmd_eye eye, hmd_fov_tan *out)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_projection_raw(dev, eye, out));
}

static hmd_result api_locked_device_get_recommended_size(api_device *dev, hmd_eye eye, double scale,
                                           uint32_t *width_px, uint32_t *height_px)
{
    optics_eye *oe;
    hmd_result r = api_optics_eye(dev, eye, 0, &oe);
    if (r != HMD_SUCCESS)
        return r;
    if (!width_px || !height_px)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "get_recommended_size: NULL output");
    if (scale != 0 && !(scale >= API_RENDER_SCALE_MIN && scale <= API_RENDER_SCALE_MAX))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "get_recommended_size: scale %g is outside %g..%g (or 0 for 1)", scale,
                        API_RENDER_SCALE_MIN, API_RENDER_SCALE_MAX);
    optics_recommended_size s;
    optics_recommended_size_get(&oe->lens, scale > 0 ? scale : dev->render_scale, &s);
    *width_px = s.width_px;
    *height_px = s.height_px;
    return HMD_SUCCESS;
}

hmd_result hmd_device_get_recommended_size(hmd_device *handle, hmd_eye eye, double scale,
                                           uint32_t *width_px, uint32_t *height_px)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_recommended_size(dev, eye, scale, width_px, height_px));
}

static int api_mask_kind_valid(hmd_visibility_mask_kind kind)
{
    return kind >= HMD_VISIBILITY_MASK_HIDDEN_TRIANGLES && kind <= HMD_VISIBILITY_MASK_LINE_LOOP;
}

static hmd_result api_locked_device_get_visibility_mask(api_device *dev, hmd_eye eye, hmd_visibility_mask_kind kind,
                                          uint32_t vertex_capacity, uint32_t *vertex_count,
                                          hmd_vec2f *vertices, uint32_t index_capacity,
                                          uint32_t *index_count, uint32_t *indices)
{
    optics_eye *oe;
    hmd_result r = api_optics_eye(dev, eye, 0, &oe);
    if (r != HMD_SUCCESS)
        return r;
    if (!api_mask_kind_valid(kind) || !vertex_count || !index_count ||
        (vertex_capacity && !vertices) || (index_capacity && !indices))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "get_visibility_mask: bad kind %d or NULL arrays", (int)kind);
    r = hidden_area_mesh_get(oe->hidden, &oe->view, (hidden_area_kind)(kind - 1), vertex_capacity,
                             vertex_count, (float(*)[2])vertices, index_capacity, index_count, indices);
    return r == HMD_SUCCESS ? r : api_fail(dev->ctx, r, "get_visibility_mask: capacity too small");
}

hmd_result hmd_device_get_visibility_mask(hmd_device *handle, hmd_eye eye, hmd_visibility_mask_kind kind,
                                          uint32_t vertex_capacity, uint32_t *vertex_count,
                                          hmd_vec2f *vertices, uint32_t index_capacity,
                                          uint32_t *index_count, uint32_t *indices)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_visibility_mask(dev, eye, kind, vertex_capacity, vertex_count, vertices, index_capacity, index_count, indices));
}

static hmd_result api_locked_device_get_hidden_area_mesh(api_device *dev, hmd_eye eye, hmd_visibility_mask_kind kind,
                                           uint32_t vertex_capacity, uint32_t *vertex_count,
                                           hmd_vec2f *vertices_uv)
{
    optics_eye *oe;
    hmd_result r = api_optics_eye(dev, eye, 0, &oe);
    if (r != HMD_SUCCESS)
        return r;
    if (!api_mask_kind_valid(kind) || !vertex_count || (vertex_capacity && !vertices_uv))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "get_hidden_area_mesh: bad kind %d or NULL arrays", (int)kind);
    r = hidden_area_openvr_get(oe->hidden, (hidden_area_kind)(kind - 1), vertex_capacity, vertex_count,
                               (float(*)[2])vertices_uv);
    return r == HMD_SUCCESS ? r : api_fail(dev->ctx, r, "get_hidden_area_mesh: capacity too small");
}

hmd_result hmd_device_get_hidden_area_mesh(hmd_device *handle, hmd_eye eye, hmd_visibility_mask_kind kind,
                                           uint32_t vertex_capacity, uint32_t *vertex_count,
                                           hmd_vec2f *vertices_uv)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_hidden_area_mesh(dev, eye, kind, vertex_capacity, vertex_count, vertices_uv));
}

static hmd_result api_locked_device_get_warp_mesh(api_device *dev, hmd_eye eye, uint32_t vertex_capacity,
                                    uint32_t *vertex_count, hmd_warp_vertex *vertices,
                                    uint32_t index_capacity, uint32_t *index_count, uint32_t *indices)
{
    optics_eye *oe;
    hmd_result r = api_optics_eye(dev, eye, 1, &oe);
    if (r != HMD_SUCCESS)
        return r;
    if (!vertex_count || !index_count || (vertex_capacity && !vertices) || (index_capacity && !indices))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "get_warp_mesh: NULL arrays");
    r = warp_mesh_get(&oe->warp, vertex_capacity, vertex_count, (warp_vertex *)vertices, index_capacity,
                      index_count, indices);
    return r == HMD_SUCCESS ? r : api_fail(dev->ctx, r, "get_warp_mesh: capacity too small");
}

hmd_result hmd_device_get_warp_mesh(hmd_device *handle, hmd_eye eye, uint32_t vertex_capacity,
                                    uint32_t *vertex_count, hmd_warp_vertex *vertices,
                                    uint32_t index_capacity, uint32_t *index_count, uint32_t *indices)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_warp_mesh(dev, eye, vertex_capacity, vertex_count, vertices, index_capacity, index_count, indices));
}

static hmd_result api_locked_device_get_eye_optics(api_device *dev, hmd_eye eye, int with_warp, hmd_eye_optics *out)
{
    optics_eye *oe;
    hmd_result r = api_optics_eye(dev, eye, with_warp, &oe);
    if (r != HMD_SUCCESS)
        return r;
    if (!out)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "get_eye_optics: out is NULL");
    optics_eye_summary s;
    optics_eye_summarize(oe, &s);
    hmd_eye_optics eo;
    api_optics_export(&s, dev->optics_warp_built[eye], &eo);
    static const api_struct_layout layout = API_STRUCT_LAYOUT(hmd_eye_optics, culled_wrap, "0.3");
    return api_struct_out(dev->ctx, "hmd_device_get_eye_optics", &layout, out, &eo);
}

hmd_result hmd_device_get_eye_optics(hmd_device *handle, hmd_eye eye, int with_warp, hmd_eye_optics *out)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_eye_optics(dev, eye, with_warp, out));
}
