/*
 * tracking_synth: synthetic IMU streams with exact ground truth, for the
 * tracking tests (test_tracking_*.c). Header-only (static inline) because the
 * tests are separate binaries and the build compiles only tests/test_*.c.
 *
 * A scene is an analytic body-frame angular velocity omega(t). Ground truth
 * q(t) is integrated from it with 64 exponential-midpoint substeps per 1 ms
 * sample: for a fixed axis the midpoint rule's error is h^3 |omega''| / 24
 * per substep, ~1e-14 rad per sample at 4 Hz shake amplitudes, so "truth" is
 * exact to the precision the tests assert. The accelerometer sees only
 * gravity (the IMU at the pivot: no linear acceleration), +g up in the world
 * expressed in the headset frame. Noise is Gaussian from a seeded xorshift
 * generator, so every run is the same.
 */
#ifndef HMD_TESTS_TRACKING_SYNTH_H
#define HMD_TESTS_TRACKING_SYNTH_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "hmd/hmd.h"
#include "tracking/quat.h"

#define SYNTH_G 9.80665
#define SYNTH_DEG (M_PI / 180.0)
#define SYNTH_DT_S 0.001
#define SYNTH_TICKS_PER_SAMPLE 48000u

typedef struct synth_rng {
    uint64_t s;
} synth_rng;

static inline double synth_uniform(synth_rng *r)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return (double)((r->s * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

static inline double synth_gauss(synth_rng *r)
{
    double u = synth_uniform(r), v = synth_uniform(r);
    if (u < 1e-300)
        u = 1e-300;
    return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

typedef enum synth_scene {
    SYNTH_STILL,
    SYNTH_LOOK_AROUND, /* slow multi-axis: up to ~30 deg/s */
    SYNTH_TURN_300,    /* constant 300 deg/s about y */
    SYNTH_SHAKE_4HZ,   /* +-10 deg yaw at 4 Hz (251 deg/s peak) plus a 3 Hz nod */
    SYNTH_YANK_700,    /* pitch up and down, peak 700 deg/s, from 0.5 to 1.1 s */
    SYNTH_CONST_ACC    /* omega_y = 10 rad/s^2 * t about y */
} synth_scene;

static inline void synth_omega(synth_scene sc, double t, double w[3])
{
    w[0] = w[1] = w[2] = 0.0;
    switch (sc) {
    case SYNTH_STILL: break;
    case SYNTH_LOOK_AROUND:
        w[0] = 0.2 * sin(2.0 * M_PI * 0.15 * t);
        w[1] = 0.5 * sin(2.0 * M_PI * 0.25 * t);
        w[2] = 0.1 * sin(2.0 * M_PI * 0.35 * t + 1.0);
        break;
    case SYNTH_TURN_300: w[1] = 300.0 * SYNTH_DEG; break;
    case SYNTH_SHAKE_4HZ:
        w[1] = 10.0 * SYNTH_DEG * 2.0 * M_PI * 4.0 * cos(2.0 * M_PI * 4.0 * t);
        w[0] = 3.0 * SYNTH_DEG * 2.0 * M_PI * 3.0 * cos(2.0 * M_PI * 3.0 * t);
        break;
    case SYNTH_YANK_700:
        if (t >= 0.5 && t <= 1.1)
            w[0] = 700.0 * SYNTH_DEG * sin(2.0 * M_PI * (t - 0.5) / 0.6);
        break;
    case SYNTH_CONST_ACC: w[1] = 10.0 * t; break;
    }
}

typedef struct synth {
    synth_scene scene;
    synth_rng rng;
    double gyro_noise_rad_s;  /* per-sample std */
    double acc_noise_m_s2;
    double gyro_bias_rad_s[3];
    double gyro_range_rad_s;  /* 0: never clip */
    quat q;                   /* truth at t */
    double t_s;
    uint64_t ticks0;
    long k;
} synth;

static inline void synth_init(synth *s, synth_scene sc, uint64_t seed, double gyro_noise,
                              double acc_noise, quat q0)
{
    memset(s, 0, sizeof *s);
    s->scene = sc;
    s->rng.s = seed * 0x9E3779B97F4A7C15ull + 1;
    s->gyro_noise_rad_s = gyro_noise;
    s->acc_noise_m_s2 = acc_noise;
    s->q = quat_normalize(q0);
    s->ticks0 = 1000000;
}

/* The sample at the current time (truth s->q), then advances truth by 1 ms. */
static inline void synth_next(synth *s, hmd_imu_sample *out)
{
    memset(out, 0, sizeof *out);
    double w[3];
    synth_omega(s->scene, s->t_s, w);
    out->ticks = s->ticks0 + (uint64_t)s->k * SYNTH_TICKS_PER_SAMPLE;
    out->seq = (uint8_t)s->k;
    for (int i = 0; i < 3; i++) {
        double g = w[i] + s->gyro_bias_rad_s[i] + s->gyro_noise_rad_s * synth_gauss(&s->rng);
        if (s->gyro_range_rad_s > 0.0 && fabs(g) >= s->gyro_range_rad_s) {
            g = g > 0 ? s->gyro_range_rad_s : -s->gyro_range_rad_s;
            out->flags |= HMD_SAMPLE_GYRO_SATURATED_X << i;
        }
        out->gyro_rad_s[i] = g;
    }
    double up[3] = {0.0, SYNTH_G, 0.0}, a[3];
    quat_rotate(quat_conj(s->q), up, a);
    for (int i = 0; i < 3; i++)
        out->acc_m_s2[i] = a[i] + s->acc_noise_m_s2 * synth_gauss(&s->rng);
    /* Advance the truth. */
    const int sub = 64;
    double h = SYNTH_DT_S / sub;
    for (int j = 0; j < sub; j++) {
        double wm[3];
        synth_omega(s->scene, s->t_s + (j + 0.5) * h, wm);
        double rv[3] = {wm[0] * h, wm[1] * h, wm[2] * h};
        s->q = quat_mul(s->q, quat_exp(rv));
    }
    s->q = quat_normalize(s->q);
    s->k++;
    s->t_s = s->k * SYNTH_DT_S;
}

/* Tilt error (rad): the angle between the true and estimated world up seen
 * from the headset, i.e. inclination error, blind to yaw. */
static inline double synth_tilt_error(quat truth, quat est)
{
    double up[3] = {0.0, 1.0, 0.0}, a[3], b[3];
    quat_rotate(quat_conj(truth), up, a);
    quat_rotate(quat_conj(est), up, b);
    double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    return atan2(sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]),
                 a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
}

static inline int synth_quat_ok(quat q)
{
    double n = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
    return quat_is_finite(q) && fabs(n - 1.0) < 1e-9;
}

#endif
