/*
 * quat: unit quaternions for orientation, in double precision.
 *
 * Convention: q = (w, x, y, z), Hamilton product, q maps a vector from the
 * frame it is attached to (the headset) into the reference frame (the world):
 * v_world = q (0,v) q*. Composition is right-multiplication by a body-frame
 * increment: q(t+dt) = q(t) * quat_exp(omega_body * dt).
 *
 * Rotation vectors ("rv") are axis * angle in radians (full angle, not half).
 *
 * Contract: every function is total. Non-finite inputs never produce
 * non-finite outputs: quat_normalize maps a zero, NaN or infinite quaternion
 * to the identity, quat_exp maps a non-finite rotation vector to the
 * identity. Functions that return a rotation take any quaternion and
 * normalise it first where the maths needs a unit one.
 *
 * Thread rules: pure functions, no state. Cost: a product is 16 mul + 12 add;
 * quat_exp below 0.1 rad and quat_normalize near unit are polynomials (a few
 * ns); quat_log/angle/slerp need a sqrt and an atan2 beyond small angles.
 */
#ifndef HMD_TRACKING_QUAT_H
#define HMD_TRACKING_QUAT_H

#include <math.h>

typedef struct quat {
    double w, x, y, z;
} quat;

static inline quat quat_identity(void) { return (quat){1.0, 0.0, 0.0, 0.0}; }

/* Defined inline at the end (they run several times per sample in every
 * filter; a call returning a 32-byte struct through memory costs more than
 * their arithmetic):
 *   quat_mul(a, b), quat_conj(q), quat_is_finite(q), quat_vec3_is_finite(v);
 *   quat_normalize(q): unit length with w >= 0 (the same rotation; keeps
 *     log/angle on the short way round); zero, NaN or inf gives the identity;
 *   quat_rotate(q, v, out): out = q v q*, q need not be unit, out may alias v;
 *   quat_rotate_unit(q, v, out): the same for a q known to be unit (the
 *     filters' own state), without the normalisation on the critical path;
 *   quat_exp(rv): exact exponential map, rotation by |rv| rad about rv/|rv|,
 *     unit, w >= 0; a series below 0.1 rad (exact to double there, unit to
 *     rounding without a normalisation) so tiny steps lose no precision and
 *     the hot path needs no sqrt/sin/cos; beyond, quat_exp_large. */
/* Also inline: quat_log(q, rv_out), the inverse of quat_exp on the short
 * way round (|rv_out| <= pi); quat_slerp(a, b, t) = a * exp(t * log(a* b)):
 * t = 0 gives a, t = 1 gives b, t > 1 extrapolates (the DES predictor runs
 * three per sample). */
/* Angle in rad (0..pi) of the rotation that takes a to b. */
double quat_angle_between(quat a, quat b);
/* Shortest rotation taking direction `from` onto direction `to` (neither
 * needs unit length). Degenerate (zero or non-finite) inputs give the
 * identity; opposite vectors give a half-turn about an axis normal to both. */
quat quat_from_to(const double from[3], const double to[3]);

/* ---- inline definitions (contracts above) ---- */

static inline quat quat_mul(quat a, quat b)
{
    return (quat){a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                  a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                  a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                  a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

static inline quat quat_conj(quat q) { return (quat){q.w, -q.x, -q.y, -q.z}; }

static inline int quat_is_finite(quat q)
{
    return isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z);
}

/* The same test for a 3-vector (a rate, a specific force, a position). */
static inline int quat_vec3_is_finite(const double v[3]) { return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]); }

static inline quat quat_normalize(quat q)
{
    double n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
    /* The common case is a product of unit quaternions, off by rounding
     * only: one Newton step for 1/sqrt(n2) from 1 is exact to (n2-1)^2,
     * < 1e-16 here, and skips the sqrt and the division. */
    if (n2 > 1.0 - 1e-8 && n2 < 1.0 + 1e-8) {
        double s1 = 1.5 - 0.5 * n2;
        if (q.w < 0.0)
            s1 = -s1;
        return (quat){q.w * s1, q.x * s1, q.y * s1, q.z * s1};
    }
    /* n2 catches every NaN/inf component (it becomes NaN or inf itself),
     * and an underflowing norm cannot give a direction. */
    if (!(n2 > 1e-300) || !isfinite(n2))
        return quat_identity();
    double s = 1.0 / sqrt(n2);
    if (q.w < 0.0)
        s = -s;
    return (quat){q.w * s, q.x * s, q.y * s, q.z * s};
}

static inline void quat_rotate_unit(quat q, const double v[3], double out[3])
{
    /* v' = v + 2w (u x v) + 2 u x (u x v), u = (x,y,z): 15 mul fewer than
     * two full products. */
    double vx = v[0], vy = v[1], vz = v[2];
    double tx = 2.0 * (q.y * vz - q.z * vy);
    double ty = 2.0 * (q.z * vx - q.x * vz);
    double tz = 2.0 * (q.x * vy - q.y * vx);
    out[0] = vx + q.w * tx + (q.y * tz - q.z * ty);
    out[1] = vy + q.w * ty + (q.z * tx - q.x * tz);
    out[2] = vz + q.w * tz + (q.x * ty - q.y * tx);
}

/* Row r (0..2) of the rotation matrix of unit q: the reference frame's
 * axis r in the own frame (row 1: world up in the headset's). */
static inline void quat_row(quat q, int r, double out[3])
{
    if (r == 0) {
        out[0] = 1.0 - 2.0 * (q.y * q.y + q.z * q.z);
        out[1] = 2.0 * (q.x * q.y - q.w * q.z);
        out[2] = 2.0 * (q.x * q.z + q.w * q.y);
    } else if (r == 1) {
        out[0] = 2.0 * (q.x * q.y + q.w * q.z);
        out[1] = 1.0 - 2.0 * (q.x * q.x + q.z * q.z);
        out[2] = 2.0 * (q.y * q.z - q.w * q.x);
    } else {
        out[0] = 2.0 * (q.x * q.z - q.w * q.y);
        out[1] = 2.0 * (q.y * q.z + q.w * q.x);
        out[2] = 1.0 - 2.0 * (q.x * q.x + q.y * q.y);
    }
}

static inline void quat_rotate(quat q, const double v[3], double out[3])
{
    quat_rotate_unit(quat_normalize(q), v, out);
}

/* quat_exp beyond 0.1 rad (quat.c): sqrt, sin and cos. Out of line so the
 * series path stays small enough to inline everywhere. */
quat quat_exp_large(const double rv[3], double t2);

static inline quat quat_exp(const double rv[3])
{
    double t2 = rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2];
    if (!(t2 < 0.01))
        return quat_exp_large(rv, t2); /* also every NaN and inf */
    /* |t| < 0.1 rad, every 1 kHz sample below 5700 deg/s: Taylor to t^6,
     * the first dropped term t^8/10321920 < 1e-15 relative. No sqrt, no
     * sin/cos, no normalisation (c^2 + t^2 s^2 = 1 to rounding, w > 0): this
     * is the hot path of every filter. */
    double c = 1.0 + t2 * (-1.0 / 8.0 + t2 * (1.0 / 384.0 + t2 * (-1.0 / 46080.0)));
    double s = 0.5 + t2 * (-1.0 / 48.0 + t2 * (1.0 / 3840.0 + t2 * (-1.0 / 645120.0)));
    return (quat){c, rv[0] * s, rv[1] * s, rv[2] * s};
}

static inline void quat_log(quat q, double rv_out[3])
{
    q = quat_normalize(q); /* w >= 0: angle in [0, pi] */
    double v = sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    double k; /* angle / v, angle = 2 atan2(v, w) */
    if (v < 0.05 * q.w) {
        /* 2 atan(x)/(x w), x = v/w < 0.05: series to x^8, first dropped
         * term x^10/11 < 1e-14 relative. The DES predictor's hot path. */
        double x2 = (v * v) / (q.w * q.w);
        k = 2.0 / q.w *
            (1.0 + x2 * (-1.0 / 3.0 + x2 * (1.0 / 5.0 + x2 * (-1.0 / 7.0 + x2 * (1.0 / 9.0)))));
    } else {
        k = 2.0 * atan2(v, q.w) / v;
    }
    rv_out[0] = q.x * k;
    rv_out[1] = q.y * k;
    rv_out[2] = q.z * k;
}

static inline quat quat_slerp(quat a, quat b, double t)
{
    if (!isfinite(t))
        t = 0.0;
    a = quat_normalize(a);
    double rv[3];
    quat_log(quat_mul(quat_conj(a), quat_normalize(b)), rv);
    double s[3] = {rv[0] * t, rv[1] * t, rv[2] * t};
    return quat_normalize(quat_mul(a, quat_exp(s)));
}

#endif
