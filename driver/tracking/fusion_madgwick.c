/* fusion_madgwick: see fusion_madgwick.h. */
#include "tracking/fusion_madgwick.h"

#include <math.h>

void fusion_madgwick_init(fusion_madgwick *m, double beta)
{
    m->beta = (beta > 0.0 && isfinite(beta)) ? beta : FUSION_MADGWICK_BETA;
}

void fusion_madgwick_step(fusion_madgwick *m, const fusion_step *in, fusion_state *st)
{
    double rv[3] = {in->omega_mean_rad_s[0] * in->dt_s, in->omega_mean_rad_s[1] * in->dt_s,
                    in->omega_mean_rad_s[2] * in->dt_s};
    quat q0 = st->q;
    quat q = quat_mul(q0, quat_exp(rv));
    double an = sqrt(in->acc_m_s2[0] * in->acc_m_s2[0] + in->acc_m_s2[1] * in->acc_m_s2[1] +
                     in->acc_m_s2[2] * in->acc_m_s2[2]);
    if (in->acc_weight > 0.0 && an > 0.0) {
        /* Gradient at the start of the step, as Madgwick's own code does. */
        double w = q0.w, x = q0.x, y = q0.y, z = q0.z;
        double inv_an = 1.0 / an;
        double f1 = 2.0 * (x * y + w * z) - in->acc_m_s2[0] * inv_an;
        double f2 = 1.0 - 2.0 * (x * x + z * z) - in->acc_m_s2[1] * inv_an;
        double f3 = 2.0 * (y * z - w * x) - in->acc_m_s2[2] * inv_an;
        double gw = 2.0 * z * f1 - 2.0 * x * f3;
        double gx = 2.0 * y * f1 - 4.0 * x * f2 - 2.0 * w * f3;
        double gy = 2.0 * x * f1 + 2.0 * z * f3;
        double gz = 2.0 * w * f1 - 4.0 * z * f2 + 2.0 * y * f3;
        double gn = sqrt(gw * gw + gx * gx + gy * gy + gz * gz);
        if (gn > 1e-12) {
            /* The normalised step moves the quaternion by beta dt whatever
             * the error; cap it at half the error |f| (a quaternion step s
             * turns by 2 s) so a long dt or a tiny error cannot overshoot. */
            double step = in->acc_weight * m->beta * in->dt_s;
            double fmag = 0.5 * sqrt(f1 * f1 + f2 * f2 + f3 * f3);
            if (step > fmag)
                step = fmag;
            double k = step / gn;
            q.w -= k * gw;
            q.x -= k * gx;
            q.y -= k * gy;
            q.z -= k * gz;
        }
    }
    st->q = quat_normalize(q);
}
