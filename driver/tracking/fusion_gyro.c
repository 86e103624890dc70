/* fusion_gyro: see fusion_gyro.h. */
#include "tracking/fusion_gyro.h"

void fusion_gyro_init(fusion_gyro *m) { m->unused = 0; }

void fusion_gyro_step(fusion_gyro *m, const fusion_step *in, fusion_state *st)
{
    (void)m;
    double rv[3] = {in->omega_mean_rad_s[0] * in->dt_s, in->omega_mean_rad_s[1] * in->dt_s,
                    in->omega_mean_rad_s[2] * in->dt_s};
    st->q = quat_normalize(quat_mul(st->q, quat_exp(rv)));
}
