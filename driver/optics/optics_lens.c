#include <math.h>
#include <stdio.h>
#include <string.h>

#include "optics/optics_lens.h"

/* d(r2) and its derivative in r2. Returns 0 when the denominator is not
 * positive: there the polynomial has a pole and nothing it says means much. */
static int lens_d(const lens_channel_model *c, double r2, double *d, double *dd_dr2)
{
    const double *k = c->k;
    double den = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[2]));
    if (!(den > 1e-9))
        return 0;
    double dden = k[0] + r2 * (2.0 * k[1] + 3.0 * r2 * k[2]);
    *d = 1.0 / den + k[3];
    *dd_dr2 = -dden / (den * den);
    return 1;
}

static void panel_to_t(const lens_eye_model *m, const lens_channel_model *c, double u, double v,
                       double t[2])
{
    t[0] = (2.0 * u - 1.0) - c->center[0];
    t[1] = (2.0 * v - 1.0) / m->aspect - c->center[1];
}

double lens_r2(const lens_eye_model *m, int channel, double u, double v)
{
    double t[2];
    panel_to_t(m, &m->ch[channel], u, v, t);
    return t[0] * t[0] + t[1] * t[1];
}

int lens_forward_jacobian(const lens_eye_model *m, int channel, double u, double v,
                          double rt_uv[2], double jac[2][2])
{
    const lens_channel_model *c = &m->ch[channel];
    double t[2];
    panel_to_t(m, c, u, v, t);
    double r2 = t[0] * t[0] + t[1] * t[1], d, dd;
    if (!lens_d(c, r2, &d, &dd))
        return -1;
    double s = 0.5 / (1.0 + m->grow);
    double sx = s, sy = s * m->aspect;
    rt_uv[0] = 0.5 + (t[0] * d + c->center[0]) * sx;
    rt_uv[1] = 0.5 + (t[1] * d + c->center[1]) * sy;
    /* d(t d)/dt = d I + 2 d'(r2) t t^T; dt/d(u,v) = diag(2, 2/aspect). */
    double a00 = d + 2.0 * dd * t[0] * t[0];
    double a01 = 2.0 * dd * t[0] * t[1];
    double a11 = d + 2.0 * dd * t[1] * t[1];
    jac[0][0] = sx * a00 * 2.0;
    jac[0][1] = sx * a01 * 2.0 / m->aspect;
    jac[1][0] = sy * a01 * 2.0;
    jac[1][1] = sy * a11 * 2.0 / m->aspect;
    return r2 <= m->r2_cutoff ? 1 : 0;
}

int lens_forward(const lens_eye_model *m, int channel, double u, double v, double rt_uv[2])
{
    const lens_channel_model *c = &m->ch[channel];
    double t[2];
    panel_to_t(m, c, u, v, t);
    double r2 = t[0] * t[0] + t[1] * t[1], d, dd;
    if (r2 > m->r2_cutoff || !lens_d(c, r2, &d, &dd))
        return 0;
    double s = 0.5 / (1.0 + m->grow);
    rt_uv[0] = 0.5 + (t[0] * d + c->center[0]) * s;
    rt_uv[1] = 0.5 + (t[1] * d + c->center[1]) * s * m->aspect;
    return 1;
}

void optics_compute_distortion(const lens_eye_model *m, double u, double v,
                               optics_distortion_uv *out)
{
    float *dst[3] = {out->red_rt_uv, out->green_rt_uv, out->blue_rt_uv};
    out->valid = 1;
    for (int c = 0; c < 3; c++) {
        double uv[2];
        out->channel_valid[c] = lens_forward(m, c, u, v, uv);
        if (out->channel_valid[c]) {
            dst[c][0] = (float)uv[0];
            dst[c][1] = (float)uv[1];
        } else {
            dst[c][0] = dst[c][1] = -1.0f;
            out->valid = 0;
        }
    }
}

/* The radial profile f(s) = s d(s^2) must rise over the whole trusted range,
 * else the inverse has two answers inside the cutoff and neither can be
 * trusted. 4096 samples resolve any fold a cubic in r2 can make there. */
static int channel_monotone(const lens_channel_model *c, double r2_cutoff)
{
    double smax = sqrt(r2_cutoff), prev = 0.0;
    for (int i = 1; i <= 4096; i++) {
        double s = smax * i / 4096.0, d, dd;
        if (!lens_d(c, s * s, &d, &dd))
            return 0;
        double f = s * d;
        if (!(f > prev) || !(d + 2.0 * dd * s * s > 0.0))
            return 0;
        prev = f;
    }
    return 1;
}

hmd_result lens_eye_model_from_eye(lens_eye_model *m, const vive_eye *eye, double aspect,
                                   double width_px, double height_px, char *err,
                                   size_t err_cap)
{
    static const char *names[3] = {"distortion_red", "distortion", "distortion_blue"};
    memset(m, 0, sizeof *m);
    if (!(aspect > 0.0) || !(width_px > 0.0) || !(height_px > 0.0))
        return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap,
                         "lens: panel aspect %g and size %gx%g px must be positive", aspect,
                         width_px, height_px);
    if (!(eye->undistort_r2_cutoff > 0.0) || !(eye->grow_for_undistort > -1.0))
        return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap,
                         "lens: undistort_r2_cutoff %g must be > 0 and grow_for_undistort %g > -1",
                         eye->undistort_r2_cutoff, eye->grow_for_undistort);
    m->aspect = aspect;
    m->grow = eye->grow_for_undistort;
    m->r2_cutoff = eye->undistort_r2_cutoff;
    m->panel_px[0] = width_px;
    m->panel_px[1] = height_px;
    for (int c = 0; c < 3; c++) {
        const vive_lens_channel *src = &eye->channel[c];
        m->ch[c].center[0] = src->center[0];
        m->ch[c].center[1] = src->center[1];
        for (int i = 0; i < 3; i++)
            m->ch[c].k[i] = src->coeffs[i];
        m->ch[c].k[3] = src->type == VIVE_DISTORT_DPOLY3_SCALED ? src->coeffs[3] : 0.0;
        if (!channel_monotone(&m->ch[c], m->r2_cutoff))
            return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap,
                             "lens: %s folds or has a pole inside undistort_r2_cutoff %g",
                             names[c], m->r2_cutoff);
        double d, dd;
        lens_d(&m->ch[c], m->r2_cutoff, &d, &dd);
        m->ch[c].q_cutoff = sqrt(m->r2_cutoff) * d;
        m->ch[c].q_slope_cutoff = d + 2.0 * dd * m->r2_cutoff;
    }
    return HMD_SUCCESS;
}

hmd_result lens_eye_model_init(lens_eye_model *m, const vive_device_desc *desc, int eye,
                               char *err, size_t err_cap)
{
    if (!desc || eye < 0 || eye > 1)
        return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap, "lens: no config or eye %d",
                         eye);
    double w = desc->info.eye_width_px, h = desc->info.eye_height_px;
    double aspect = desc->info.aspect_x_over_y > 0.0 ? desc->info.aspect_x_over_y
                                                     : (h > 0 ? w / h : 0.0);
    return lens_eye_model_from_eye(m, &desc->eye[eye], aspect, w, h, err, err_cap);
}

lens_inverse_status lens_inverse(const lens_eye_model *m, int channel, const double rt_uv[2],
                                 double panel_uv[2], int *iter_out)
{
    const lens_channel_model *c = &m->ch[channel];
    int iter = 0;
    if (iter_out)
        *iter_out = 0;
    if (!isfinite(rt_uv[0]) || !isfinite(rt_uv[1]))
        return LENS_INVERSE_NO_CONVERGENCE;
    /* Start from the undistorted guess t = (q - c) / d(0), its radius capped
     * at the cutoff: the profile rises there, so from above Newton walks
     * down onto the one root inside, and it never starts past a pole. */
    double g2 = 2.0 * (1.0 + m->grow);
    double q[2] = {(rt_uv[0] - 0.5) * g2, (rt_uv[1] - 0.5) * g2 / m->aspect};
    /* The map is radial about c and its profile rises up to the cutoff
     * (checked at init), so a target farther from c than the cutoff's image
     * has its preimage past the cutoff: refused without iterating, which
     * also spares the caller Newton's slow failure out there. */
    double qr = hypot(q[0] - c->center[0], q[1] - c->center[1]);
    if (qr > c->q_cutoff * (1.0 + 1e-12))
        return LENS_INVERSE_OUTSIDE_CUTOFF;
    double t[2] = {(q[0] - c->center[0]) / (1.0 + c->k[3]),
                   (q[1] - c->center[1]) / (1.0 + c->k[3])};
    double tr = sqrt(t[0] * t[0] + t[1] * t[1]), rmax = sqrt(m->r2_cutoff);
    if (tr > rmax) {
        t[0] *= rmax / tr;
        t[1] *= rmax / tr;
    }
    double x[2] = {(t[0] + c->center[0] + 1.0) * 0.5,
                   ((t[1] + c->center[1]) * m->aspect + 1.0) * 0.5};
    double f[2], jac[2][2];
    if (lens_forward_jacobian(m, channel, x[0], x[1], f, jac) < 0)
        return LENS_INVERSE_NO_CONVERGENCE;
    double res[2] = {f[0] - rt_uv[0], f[1] - rt_uv[1]};
    double norm = hypot(res[0], res[1]);
    while (norm > LENS_INVERSE_TOL_UV) {
        if (++iter > LENS_INVERSE_MAX_ITER) {
            if (iter_out)
                *iter_out = iter;
            return LENS_INVERSE_NO_CONVERGENCE;
        }
        double det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        if (!(fabs(det) > 1e-14)) {
            if (iter_out)
                *iter_out = iter;
            return LENS_INVERSE_SINGULAR;
        }
        double dx0 = -(jac[1][1] * res[0] - jac[0][1] * res[1]) / det;
        double dx1 = -(-jac[1][0] * res[0] + jac[0][0] * res[1]) / det;
        /* Backtracking: a full step past a pole or a fold would land
         * anywhere; halve it until the residual shrinks. */
        double step = 1.0;
        int accepted = 0;
        for (int h = 0; h < 30; h++, step *= 0.5) {
            double y[2] = {x[0] + step * dx0, x[1] + step * dx1}, fy[2], jy[2][2];
            if (lens_forward_jacobian(m, channel, y[0], y[1], fy, jy) < 0)
                continue;
            double ry[2] = {fy[0] - rt_uv[0], fy[1] - rt_uv[1]};
            double ny = hypot(ry[0], ry[1]);
            if (ny < norm) {
                x[0] = y[0];
                x[1] = y[1];
                res[0] = ry[0];
                res[1] = ry[1];
                memcpy(jac, jy, sizeof jy);
                norm = ny;
                accepted = 1;
                break;
            }
        }
        if (!accepted) {
            if (iter_out)
                *iter_out = iter;
            return LENS_INVERSE_NO_CONVERGENCE;
        }
    }
    if (iter_out)
        *iter_out = iter;
    panel_uv[0] = x[0];
    panel_uv[1] = x[1];
    /* A root with a folded Jacobian lies past the fold: past the cutoff too,
     * since the profile rises all the way to it (checked at init). */
    double det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
    if (lens_r2(m, channel, x[0], x[1]) > m->r2_cutoff || !(det > 0.0))
        return LENS_INVERSE_OUTSIDE_CUTOFF;
    return LENS_INVERSE_OK;
}

const char *lens_inverse_status_string(lens_inverse_status s)
{
    switch (s) {
    case LENS_INVERSE_OK: return "ok";
    case LENS_INVERSE_OUTSIDE_CUTOFF: return "outside the cutoff";
    case LENS_INVERSE_NO_CONVERGENCE: return "no convergence";
    case LENS_INVERSE_SINGULAR: return "singular Jacobian";
    }
    return "unknown";
}
