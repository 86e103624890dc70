/* fusion_mahony: see fusion_mahony.h. */
#include "tracking/fusion_mahony.h"

#include <math.h>

void fusion_mahony_init(fusion_mahony *m, double kp, double ki)
{
    m->kp = (kp > 0.0 && isfinite(kp)) ? kp : FUSION_MAHONY_KP;
    m->ki = (ki >= 0.0 && isfinite(ki)) ? ki : FUSION_MAHONY_KI;
    m->integral[0] = m->integral[1] = m->integral[2] = 0.0;
    m->i_max = m->ki > 0.0 ? FUSION_MAHONY_I_MAX_RAD_S / m->ki : 0.0;
}

void fusion_mahony_step(fusion_mahony *m, const fusion_step *in, fusion_state *st)
{
    double corr[3] = {0.0, 0.0, 0.0};
    double an = sqrt(in->acc_m_s2[0] * in->acc_m_s2[0] + in->acc_m_s2[1] * in->acc_m_s2[1] +
                     in->acc_m_s2[2] * in->acc_m_s2[2]);
    if (in->acc_weight > 0.0 && an > 0.0) {
        /* v = R^T up: the second row of R(q). */
        double v[3];
        quat_row(st->q, 1, v);
        double inv_an = 1.0 / an;
        double a[3] = {in->acc_m_s2[0] * inv_an, in->acc_m_s2[1] * inv_an, in->acc_m_s2[2] * inv_an};
        double e[3] = {a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2],
                       a[0] * v[1] - a[1] * v[0]};
        double lim = m->i_max;
        /* Conditional integration: only near convergence. A large error is a
         * wrong start or a disturbance, not bias; integrating it winds I up
         * and the slow pole (Ki/Kp = 0.02/s) would take a minute to unwind.
         * The integral is a bias estimate: no_bias_learning stops it. */
        int integrate = in->learn_bias && e[0] * e[0] + e[1] * e[1] + e[2] * e[2] <
                                              FUSION_MAHONY_I_BAND_RAD * FUSION_MAHONY_I_BAND_RAD;
        for (int i = 0; i < 3; i++) {
            if (integrate)
                m->integral[i] += in->acc_weight * e[i] * in->dt_s;
            if (m->integral[i] > lim)
                m->integral[i] = lim;
            if (m->integral[i] < -lim)
                m->integral[i] = -lim;
            corr[i] = in->acc_weight * m->kp * e[i];
        }
    }
    double rv[3];
    for (int i = 0; i < 3; i++) {
        rv[i] = (in->omega_mean_rad_s[i] + corr[i] + m->ki * m->integral[i]) * in->dt_s;
        st->gyro_bias_rad_s[i] -= m->ki * m->integral[i];
        st->omega_rad_s[i] += m->ki * m->integral[i];
    }
    st->q = quat_normalize(quat_mul(st->q, quat_exp(rv)));
}
