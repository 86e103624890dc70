#include <math.h>

#include "optics/optics_view.h"

hmd_result optics_view_init(optics_view *v, const vive_eye *eye, char *err, size_t err_cap)
{
    const double(*k)[3] = eye->intrinsics;
    if (!(k[0][0] > 0.0) || !(k[1][1] > 0.0) || fabs(k[2][2] + 1.0) > 1e-6 || k[0][1] != 0.0 ||
        k[1][0] != 0.0 || k[2][0] != 0.0 || k[2][1] != 0.0)
        return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap,
                         "optics: intrinsics [[%g, %g, %g], [%g, %g, %g], [%g, %g, %g]] is not "
                         "[[fx, 0, cx], [0, fy, cy], [0, 0, -1]] with fx, fy > 0",
                         k[0][0], k[0][1], k[0][2], k[1][0], k[1][1], k[1][2], k[2][0],
                         k[2][1], k[2][2]);
    v->fx = k[0][0];
    v->fy = k[1][1];
    v->cx = k[0][2];
    v->cy = k[1][2];
    v->grow = eye->grow_for_undistort;
    return HMD_SUCCESS;
}

void optics_rt_uv_to_tan(const optics_view *v, const double rt_uv[2], double tan_xy[2])
{
    double e = 2.0 * (1.0 + v->grow);
    double nx = (rt_uv[0] - 0.5) * e, ny = (rt_uv[1] - 0.5) * e;
    tan_xy[0] = (nx + v->cx) / v->fx;
    tan_xy[1] = (v->cy - ny) / v->fy;
}

void optics_tan_to_rt_uv(const optics_view *v, const double tan_xy[2], double rt_uv[2])
{
    double e = 2.0 * (1.0 + v->grow);
    double nx = tan_xy[0] * v->fx - v->cx, ny = v->cy - tan_xy[1] * v->fy;
    rt_uv[0] = 0.5 + nx / e;
    rt_uv[1] = 0.5 + ny / e;
}

void optics_projection_raw(const optics_view *v, optics_fov_tan *out)
{
    double tl[2], br[2];
    optics_rt_uv_to_tan(v, (const double[2]){0.0, 0.0}, tl);
    optics_rt_uv_to_tan(v, (const double[2]){1.0, 1.0}, br);
    out->left = tl[0];
    out->right = br[0];
    out->top = -tl[1];    /* OpenVR: y down */
    out->bottom = -br[1];
}

void optics_recommended_size_get(const lens_eye_model *m, double scale,
                                 optics_recommended_size *out)
{
    double best = 0.0;
    for (int c = 0; c < 3; c++) {
        double d0 = 1.0 + m->ch[c].k[3];
        out->scalar_channel[c] = (1.0 + m->grow) / d0;
        if (out->scalar_channel[c] > best)
            best = out->scalar_channel[c];
    }
    out->scalar = best;
    if (!(scale > 0.0))
        scale = 1.0;
    out->width_px = (uint32_t)lround(m->panel_px[0] * best * scale);
    out->height_px = (uint32_t)lround(m->panel_px[1] * best * scale);
}
