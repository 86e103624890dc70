/* lh_project: the station forward model (contract in lh_project.h). */
#include "lighthouse/lh_project.h"

#include <math.h>
#include <stddef.h>

lh_pose lh_pose_step(const lh_pose *pose, const double d[6])
{
    lh_pose out = *pose;
    for (int k = 0; k < 3; k++)
        out.p[k] += d[k];
    out.q = quat_normalize(quat_mul(quat_exp(d + 3), pose->q));
    return out;
}

void lh_pose_apply(const lh_pose *pose, const double in[3], double out[3])
{
    double r[3];
    quat_rotate(pose->q, in, r);
    out[0] = r[0] + pose->p[0];
    out[1] = r[1] + pose->p[1];
    out[2] = r[2] + pose->p[2];
}

lh_pose lh_pose_inverse(const lh_pose *pose)
{
    lh_pose inv;
    inv.q = quat_conj(quat_normalize(pose->q));
    double r[3];
    quat_rotate_unit(inv.q, pose->p, r);
    inv.p[0] = -r[0];
    inv.p[1] = -r[1];
    inv.p[2] = -r[2];
    return inv;
}

lh_pose lh_pose_compose(const lh_pose *a_from_b, const lh_pose *b_from_c)
{
    lh_pose out;
    out.q = quat_normalize(quat_mul(a_from_b->q, b_from_c->q));
    lh_pose_apply(a_from_b, b_from_c->p, out.p);
    return out;
}

/* ---- forward-mode dual numbers: a value and its gradient in the point ---- */

typedef struct dual {
    double v, d[3];
} dual;

static dual d_const(double c) { return (dual){c, {0, 0, 0}}; }
static dual d_var(double v, int i)
{
    dual r = d_const(v);
    r.d[i] = 1.0;
    return r;
}
/* r = a + k * b */
static dual d_axpy(dual a, double k, dual b)
{
    return (dual){a.v + k * b.v, {a.d[0] + k * b.d[0], a.d[1] + k * b.d[1], a.d[2] + k * b.d[2]}};
}
static dual d_add(dual a, dual b) { return d_axpy(a, 1.0, b); }
static dual d_sub(dual a, dual b) { return d_axpy(a, -1.0, b); }
static dual d_addc(dual a, double c) { return (dual){a.v + c, {a.d[0], a.d[1], a.d[2]}}; }
static dual d_scale(dual a, double k) { return (dual){a.v * k, {a.d[0] * k, a.d[1] * k, a.d[2] * k}}; }
/* f(a) with f(a.v) = fv and f'(a.v) = dfv */
static dual d_chain(dual a, double fv, double dfv) { return (dual){fv, {a.d[0] * dfv, a.d[1] * dfv, a.d[2] * dfv}}; }
static dual d_mul(dual a, dual b)
{
    dual r;
    r.v = a.v * b.v;
    for (int i = 0; i < 3; i++)
        r.d[i] = a.d[i] * b.v + a.v * b.d[i];
    return r;
}
static dual d_div(dual a, dual b)
{
    dual r;
    r.v = a.v / b.v;
    for (int i = 0; i < 3; i++)
        r.d[i] = (a.d[i] - r.v * b.d[i]) / b.v;
    return r;
}
static dual d_sin(dual a) { return d_chain(a, sin(a.v), cos(a.v)); }
static dual d_sqrt(dual a)
{
    double s = sqrt(a.v);
    return d_chain(a, s, s > 0 ? 0.5 / s : 0.0);
}
/* asin of the argument clamped to [-1, 1]; flat outside (and at) the ends. */
static dual d_asin_clamped(dual a)
{
    if (!(a.v > -1.0))
        return d_const(-M_PI_2);
    if (!(a.v < 1.0))
        return d_const(M_PI_2);
    return d_chain(a, asin(a.v), 1.0 / sqrt(1.0 - a.v * a.v));
}
static dual d_atan2(dual y, dual x)
{
    dual r;
    r.v = atan2(y.v, x.v);
    double n = x.v * x.v + y.v * y.v;
    double ky = n > 0 ? x.v / n : 0.0, kx = n > 0 ? -y.v / n : 0.0;
    for (int i = 0; i < 3; i++)
        r.d[i] = ky * y.d[i] + kx * x.d[i];
    return r;
}

/* ---- the two generations ---- */

static dual lh1_axis(int axis, const lh_axis_cal *c, dual X, dual Y, dual Z)
{
    dual u = axis == 0 ? d_scale(X, -1.0) : Y;
    dual v = axis == 0 ? Y : X;
    dual mag = d_sqrt(d_add(d_mul(u, u), d_mul(Z, Z)));
    dual b = d_addc(d_atan2(u, Z), -c->phase);
    b = d_sub(b, d_asin_clamped(d_div(d_scale(v, c->tilt), mag)));
    dual a = d_axpy(b, c->gib_mag, d_sin(d_addc(b, c->gib_phase)));
    dual cv = d_atan2(v, Z);
    return d_axpy(a, c->curve, d_mul(cv, cv));
}

/* libsurvive's fixed correction series of the LH2 plane's bend in the
 * elevation s: m = sum f[i] s^(n-i), a its derivative-like companion, as its
 * runtime reprojection (survive_reproject_gen2.c) evaluates them. */
static void lh2_series(dual s, dual *m, dual *a)
{
    static const double f[6] = {-8.0108022e-06, 0.0028679863, 5.3685255e-06, 0.0076069798, 0, 0};
    *m = d_const(f[0]);
    *a = d_const(0.0);
    for (int i = 1; i < 6; i++) {
        *a = d_add(d_mul(*a, s), *m);
        *m = d_addc(d_mul(*m, s), f[i]);
    }
}

static dual lh2_axis(int axis, const lh_axis_cal *c, dual X, dual Y, dual Z)
{
    double tilt = c->tilt + (axis ? -1.0 : 1.0) * M_PI / 6.0;
    double tan_a = tan(tilt), sin_a = sin(tilt), cos_a = cos(tilt);
    dual B = d_atan2(Z, X);
    dual n_xz = d_sqrt(d_add(d_mul(X, X), d_mul(Z, Z)));
    dual arg = d_div(d_scale(Y, tan_a), n_xz);
    dual ogee = d_scale(d_sin(d_addc(d_sub(B, d_asin_clamped(arg)), c->ogee_phase)), c->ogee_mag);
    dual n_xyz = d_sqrt(d_add(d_mul(n_xz, n_xz), d_mul(Y, Y)));
    dual elev = d_asin_clamped(d_scale(d_div(Y, n_xyz), 1.0 / cos_a));
    dual m, acc;
    lh2_series(elev, &m, &acc);
    dual bend = d_addc(ogee, c->curve);
    dual den = d_sub(d_const(cos_a), d_scale(d_mul(acc, bend), sin_a));
    dual arg2 = d_add(arg, d_div(d_mul(m, bend), den));
    dual rot = d_sub(B, d_asin_clamped(arg2));
    dual a = d_axpy(rot, c->gib_mag, d_sin(d_addc(rot, c->gib_phase)));
    return d_addc(a, -c->phase - M_PI_2);
}

double lh_project_axis(int gen, int axis, const lh_axis_cal *cal, const double p_station[3],
                       double grad[3])
{
    static const lh_axis_cal nominal;
    if ((gen != LH_GEN1 && gen != LH_GEN2) || (axis != 0 && axis != 1)) {
        if (grad)
            grad[0] = grad[1] = grad[2] = 0.0;
        return NAN;
    }
    if (!cal)
        cal = &nominal;
    dual X = d_var(p_station[0], 0), Y = d_var(p_station[1], 1), Z = d_var(p_station[2], 2);
    Z = d_scale(Z, -1.0);
    dual a = gen == LH_GEN1 ? lh1_axis(axis, cal, X, Y, Z) : lh2_axis(axis, cal, X, Y, Z);
    if (grad)
        for (int i = 0; i < 3; i++)
            grad[i] = a.d[i];
    return a.v;
}

int lh_project_axis_dterms(int gen, int axis, const lh_axis_cal *cal, const double p_station[3], double *d_phase,
                           double *d_tilt)
{
    *d_phase = *d_tilt = 0.0;
    if (gen != LH_GEN1 || (axis != 0 && axis != 1) || !cal)
        return -1;
    /* lh1_axis: b = atan2(u, Z) - phase - asin(tilt v / |u, Z|), a = b + gib_mag sin(b + gib_phase) + ... */
    double X = p_station[0], Y = p_station[1], Z = -p_station[2];
    double u = axis == 0 ? -X : Y, v = axis == 0 ? Y : X;
    double mag = sqrt(u * u + Z * Z);
    double arg = mag > 0 ? cal->tilt * v / mag : 0.0;
    double b = atan2(u, Z) - cal->phase - (arg > -1.0 && arg < 1.0 ? asin(arg) : (arg > 0 ? M_PI_2 : -M_PI_2));
    double da_db = 1.0 + cal->gib_mag * cos(b + cal->gib_phase);
    *d_phase = -da_db;
    if (mag > 0 && arg > -1.0 && arg < 1.0)
        *d_tilt = -da_db * (v / mag) / sqrt(1.0 - arg * arg);
    return 0;
}

double lh_project_sensor(int gen, int axis, const lh_axis_cal *cal,
                         const lh_pose *world_from_station, const lh_pose *world_from_head,
                         const double s_head[3], double jac[6])
{
    double r[3], w[3], d[3], ps[3], g[3];
    quat_rotate(world_from_head->q, s_head, r); /* sensor offset, world frame */
    for (int i = 0; i < 3; i++) {
        w[i] = r[i] + world_from_head->p[i];
        d[i] = w[i] - world_from_station->p[i];
    }
    quat qs = quat_conj(quat_normalize(world_from_station->q));
    quat_rotate_unit(qs, d, ps);
    double a = lh_project_axis(gen, axis, cal, ps, jac ? g : NULL);
    if (jac) {
        /* d angle / d world point = R_station g; the point moves by dp and
         * by dtheta x r. */
        double gw[3];
        quat_rotate_unit(quat_normalize(world_from_station->q), g, gw);
        jac[0] = gw[0];
        jac[1] = gw[1];
        jac[2] = gw[2];
        /* gw . (dtheta x r) = dtheta . (r x gw) */
        jac[3] = r[1] * gw[2] - r[2] * gw[1];
        jac[4] = r[2] * gw[0] - r[0] * gw[2];
        jac[5] = r[0] * gw[1] - r[1] * gw[0];
    }
    return a;
}

int lh_visible(const lh_pose *world_from_station, const lh_pose *world_from_head,
               const double s_head[3], const double n_head[3], double min_cos)
{
    double w[3], n[3], ps[3], to[3];
    lh_pose_apply(world_from_head, s_head, w);
    quat_rotate(world_from_head->q, n_head, n);
    lh_pose st = lh_pose_inverse(world_from_station);
    lh_pose_apply(&st, w, ps);
    if (!(ps[2] < 0.0))
        return 0;
    double len = 0.0;
    for (int i = 0; i < 3; i++) {
        to[i] = world_from_station->p[i] - w[i];
        len += to[i] * to[i];
    }
    len = sqrt(len);
    if (!(len > 0.0))
        return 0;
    double c = (to[0] * n[0] + to[1] * n[1] + to[2] * n[2]) / len;
    return c > min_cos;
}
