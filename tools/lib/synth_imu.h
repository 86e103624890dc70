/*
 * synth_imu: the IMU's sensor model and the 0x20 report layout.
 *
 * The model turns a true motion sample into what the Vive's IMU sends:
 * gyro = rate + residual bias (a slow random walk) + white noise, accel =
 * specific force + white noise, then the config's calibration is inverted
 * exactly (PROTOCOL.md §2, value = raw·full_scale/32768·scale − bias per raw
 * axis, headset = (raw_x, −raw_y, −raw_z)) and rounded to counts, clamped to
 * int16: a rate past full scale saturates as on the real sensor.
 */
#ifndef HMD_TOOLS_SYNTH_IMU_H
#define HMD_TOOLS_SYNTH_IMU_H

#include <stdint.h>

#include "synth_config.h"
#include "synth_motion.h"
#include "synth_rng.h"

#define SYNTH_IMU_REPORT_LEN 52

typedef struct synth_imu_model {
    synth_calibration cal;
    double gyro_noise_rad_s;      /* white noise rms per sample */
    double acc_noise_m_s2;
    double gyro_walk_rad_s_sqrt_s;/* residual bias random walk density */
    double gyro_resid[3];         /* residual bias now, headset frame, rad/s */
    synth_rng rng;
} synth_imu_model;

/* One measured sample. cal_* is what a driver applying the config's
 * calibration should decode before quantisation (headset frame); raw_* are
 * the counts on the wire (sensor frame). */
typedef struct synth_imu_meas {
    double cal_gyro[3], cal_acc[3];
    double gyro_resid[3];
    int16_t raw_acc[3], raw_gyro[3];
    uint32_t saturated;           /* HMD_SAMPLE_*_SATURATED bits, headset axes */
} synth_imu_meas;

/* Noise off (noise=0) gives exact quantised truth, for tests. */
void synth_imu_model_init(synth_imu_model *m, uint64_t seed, int noise);
/* dt_s: time since the previous sample (drives the random walk). */
void synth_imu_measure(synth_imu_model *m, const synth_truth *t, double dt_s, synth_imu_meas *out);

/* One slot of the report ring. */
typedef struct synth_imu_slot {
    int16_t acc[3], gyro[3];
    uint32_t ticks;
    uint8_t seq;
} synth_imu_slot;

/* Writes the 52-byte report: slots[i] goes to position i. */
void synth_imu_encode(const synth_imu_slot slots[3], uint8_t out[SYNTH_IMU_REPORT_LEN]);

#endif
