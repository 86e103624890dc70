/* fusion_complementary: see fusion_complementary.h. */
#include "tracking/fusion_complementary.h"

#include <math.h>

void fusion_complementary_init(fusion_complementary *m, double tau_s)
{
    m->tau_s = (tau_s > 0.0 && isfinite(tau_s)) ? tau_s : FUSION_COMPLEMENTARY_TAU_S;
    m->inv_tau = 1.0 / m->tau_s;
}

void fusion_complementary_step(fusion_complementary *m, const fusion_step *in, fusion_state *st)
{
    double rv[3] = {in->omega_mean_rad_s[0] * in->dt_s, in->omega_mean_rad_s[1] * in->dt_s,
                    in->omega_mean_rad_s[2] * in->dt_s};
    /* Unit times unit: renormalised once, after the correction. */
    quat q = quat_mul(st->q, quat_exp(rv));
    if (in->acc_weight > 0.0) {
        double u[3];
        quat_rotate_unit(q, in->acc_m_s2, u);
        double n2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        double k = in->acc_weight * in->dt_s * m->inv_tau;
        if (k > 1.0)
            k = 1.0; /* a long dt must not overshoot past the measurement */
        if (n2 > 0.0) {
            /* e = u x (0,1,0) = (-u_z, 0, u_x) / |u| */
            double kn = k / sqrt(n2);
            double e[3] = {-u[2] * kn, 0.0, u[0] * kn};
            q = quat_mul(quat_exp(e), q);
        }
    }
    st->q = quat_normalize(q);
}
