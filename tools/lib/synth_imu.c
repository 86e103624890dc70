#include "synth_imu.h"

#include <math.h>
#include <string.h>

#include "hmd/hmd.h"
#include "le.h"

void synth_imu_model_init(synth_imu_model *m, uint64_t seed, int noise)
{
    memset(m, 0, sizeof *m);
    synth_config_calibration(&m->cal);
    if (noise) {
        m->gyro_noise_rad_s = 0.005;
        m->acc_noise_m_s2 = 0.02;
        m->gyro_walk_rad_s_sqrt_s = 1e-4;
    }
    synth_rng_seed(&m->rng, seed, 0x696d75ull /* "imu" */);
}

/* Counts for a calibrated value on one raw axis; flags saturation. */
static int16_t to_raw(double value, double bias, double scale, double full_scale, int *sat)
{
    double raw = round((value + bias) / scale * 32768.0 / full_scale);
    if (raw >= 32767.0) {
        *sat = 1;
        return 32767;
    }
    if (raw <= -32768.0) {
        *sat = 1;
        return -32768;
    }
    *sat = 0;
    return (int16_t)raw;
}

void synth_imu_measure(synth_imu_model *m, const synth_truth *t, double dt_s, synth_imu_meas *out)
{
    double walk = m->gyro_walk_rad_s_sqrt_s * sqrt(dt_s > 0 ? dt_s : 0);
    out->saturated = 0;
    for (int i = 0; i < 3; i++) {
        if (walk > 0) m->gyro_resid[i] += walk * synth_rng_gauss(&m->rng);
        out->gyro_resid[i] = m->gyro_resid[i];
        out->cal_gyro[i] =
            t->omega[i] + m->gyro_resid[i] + m->gyro_noise_rad_s * synth_rng_gauss(&m->rng);
        out->cal_acc[i] = t->force[i] + m->acc_noise_m_s2 * synth_rng_gauss(&m->rng);
    }
    /* Headset = (raw_x, -raw_y, -raw_z), so raw = (h_x, -h_y, -h_z). */
    static const double sign[3] = {1, -1, -1};
    for (int i = 0; i < 3; i++) {
        int sg, sa;
        out->raw_gyro[i] = to_raw(sign[i] * out->cal_gyro[i], m->cal.gyro_bias[i],
                                  m->cal.gyro_scale[i], m->cal.gyro_range_rad_s, &sg);
        out->raw_acc[i] = to_raw(sign[i] * out->cal_acc[i], m->cal.acc_bias[i],
                                 m->cal.acc_scale[i], m->cal.acc_range_m_s2, &sa);
        if (sa) out->saturated |= (uint32_t)HMD_SAMPLE_ACC_SATURATED_X << i;
        if (sg) out->saturated |= (uint32_t)HMD_SAMPLE_GYRO_SATURATED_X << i;
    }
}

void synth_imu_encode(const synth_imu_slot slots[3], uint8_t out[SYNTH_IMU_REPORT_LEN])
{
    out[0] = 0x20;
    for (int i = 0; i < 3; i++) {
        uint8_t *p = out + 1 + 17 * i;
        for (int k = 0; k < 3; k++) {
            le_put16(p + 2 * k, (uint16_t)slots[i].acc[k]);
            le_put16(p + 6 + 2 * k, (uint16_t)slots[i].gyro[k]);
        }
        le_put32(p + 12, slots[i].ticks);
        p[16] = slots[i].seq;
    }
}
