/*
 * quat: see quat.h. Numerics: exp and log use Taylor series at small angles
 * (quat.h: below 0.1 rad, and x = v/w < 0.05), where the closed forms would
 * divide two tiny numbers; the series are exact to double precision there.
 * Here: the out-of-line parts.
 */
#include "tracking/quat.h"

#include <math.h>

quat quat_exp_large(const double rv[3], double t2)
{
    if (!isfinite(t2))
        return quat_identity();
    double t = sqrt(t2);
    double s = sin(0.5 * t) / t; /* s = sin(t/2)/t */
    /* Normalised: beyond pi, cos(t/2) < 0 and the sign flips to w >= 0. */
    return quat_normalize((quat){cos(0.5 * t), rv[0] * s, rv[1] * s, rv[2] * s});
}

double quat_angle_between(quat a, quat b)
{
    quat d = quat_normalize(quat_mul(quat_conj(quat_normalize(a)), quat_normalize(b)));
    double v = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    /* atan2 keeps precision at small angles where acos(w) would not. */
    return 2.0 * atan2(v, d.w);
}

quat quat_from_to(const double from[3], const double to[3])
{
    double na = sqrt(from[0] * from[0] + from[1] * from[1] + from[2] * from[2]);
    double nb = sqrt(to[0] * to[0] + to[1] * to[1] + to[2] * to[2]);
    if (!(na > 1e-300) || !(nb > 1e-300) || !isfinite(na) || !isfinite(nb))
        return quat_identity();
    double a[3] = {from[0] / na, from[1] / na, from[2] / na};
    double b[3] = {to[0] / nb, to[1] / nb, to[2] / nb};
    double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    if (d < -1.0 + 1e-12) {
        /* Opposite: any axis normal to a works; take the one furthest from
         * a's largest component so the cross product is well conditioned. */
        double ax[3] = {0, 0, 0};
        int i = fabs(a[0]) < fabs(a[1]) ? (fabs(a[0]) < fabs(a[2]) ? 0 : 2)
                                        : (fabs(a[1]) < fabs(a[2]) ? 1 : 2);
        ax[i] = 1.0;
        double c[3] = {a[1] * ax[2] - a[2] * ax[1], a[2] * ax[0] - a[0] * ax[2],
                       a[0] * ax[1] - a[1] * ax[0]};
        return quat_normalize((quat){0.0, c[0], c[1], c[2]});
    }
    /* q = (1 + a.b, a x b) normalised is the half-angle rotation. */
    return quat_normalize((quat){1.0 + d, a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                                 a[0] * b[1] - a[1] * b[0]});
}
