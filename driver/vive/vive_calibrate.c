/*
 * vive_calibrate: raw IMU counts -> SI units in the headset frame.
 *
 * The formula is PROTOCOL.md 2's, per RAW sensor axis, before the remap:
 *   value = raw * full_scale / 32768 * scale - bias
 * libsurvive applies (raw * fs / 32768 - bias) * scale instead; the two
 * differ by bias * (scale - 1), under 0.2 % of the bias for real scales.
 * The calibration keys are per raw axis, which is why the remap comes last.
 */
#include <math.h>

#include "vive/vive_config.h"

#define VIVE_G 9.80665
#define VIVE_RAW_FULL 32768.0

void vive_config_apply_ranges(vive_device_desc *d, const vive_ranges *r, int from_device)
{
    d->info.imu.acc_range_m_s2 = 2.0 * (double)(1u << r->accel_exp) * VIVE_G;
    d->info.imu.gyro_range_rad_s = 250.0 * (double)(1u << r->gyro_exp) * (M_PI / 180.0);
    d->info.imu.ranges_from_device = from_device;
}

/* The converter clips at the ends of its range: a raw value there is a lower
 * bound on the truth, not a measurement. */
static int vive_raw_saturated(int16_t v)
{
    return v == INT16_MAX || v == INT16_MIN;
}

void vive_calibrate(const vive_device_desc *d, const int16_t acc[3], const int16_t gyro[3],
                    double acc_out[3], double gyro_out[3], uint32_t *flags_out)
{
    const hmd_imu_calibration *c = &d->info.imu;
    double a[3], g[3];
    for (int i = 0; i < 3; i++) {
        a[i] = acc[i] * (c->acc_range_m_s2 / VIVE_RAW_FULL) * c->acc_scale[i] - c->acc_bias[i];
        g[i] = gyro[i] * (c->gyro_range_rad_s / VIVE_RAW_FULL) * c->gyro_scale[i] - c->gyro_bias[i];
    }
    uint32_t flags = 0;
    for (int i = 0; i < 3; i++) {
        int s = d->remap.src[i];
        /* A zeroed desc (no config yet) has src 0 / sign 0: stay in range. */
        if (s < 0 || s > 2)
            s = i;
        acc_out[i] = d->remap.sign[i] * a[s];
        gyro_out[i] = d->remap.sign[i] * g[s];
        if (vive_raw_saturated(acc[s]))
            flags |= (uint32_t)HMD_SAMPLE_ACC_SATURATED_X << i;
        if (vive_raw_saturated(gyro[s]))
            flags |= (uint32_t)HMD_SAMPLE_GYRO_SATURATED_X << i;
    }
    *flags_out = flags;
}
