/*
 * fusion: IMU samples in, orientation out. One front end, five methods.
 *
 * Contract
 *   fusion_init() then fusion_update() once per hmd_imu_sample, oldest first.
 *   fusion_get_state() gives orientation q (headset -> world; world y up,
 *   gravity along -y, so a still headset's +9.81 on its accelerometer maps to
 *   world +y), the bias-corrected angular velocity (headset frame), an angular
 *   acceleration estimate, the gyro bias estimate and FUSION_FLAG_* flags.
 *   Whatever comes in (NaN, inf, duplicate or backwards ticks, gaps,
 *   saturation), every output is finite and q is unit: the front end cleans
 *   the input, and a method's result that is not finite is discarded.
 *
 * The front end (fusion.c), shared by every method
 *   dt:     dt_s = (ticks - last_ticks) / 48e6. ticks <= last_ticks (a
 *           duplicate or a backwards step): not integrated, FLAG_SKIPPED.
 *           ticks more than FUSION_RESYNC_S (1 s) behind: the clock restarted
 *           (or a garbage timestamp ran ahead): re-anchor there, FLAG_GAP.
 *           dt_s > max_dt_s (default 0.05 s, i.e. 50 lost samples): integrate
 *           over max_dt_s only, FLAG_GAP + DEGRADED. Beyond 50 ms, integrating
 *           one stale rate over the whole gap is a guess, not a measurement.
 *   usable: an accelerometer sample is usable unless a component is
 *           non-finite or beyond FUSION_MAX_ACC_M_S2 (200 g, beyond every
 *           range; BAD_INPUT, like a non-finite one). A clipped (saturated)
 *           axis is usable at its clip level: leaving the sample out keeps
 *           a biased subset of the motion (fusion_clip.h); the ESKF also
 *           adds the excess the clip's edges imply. A clipped sample sets
 *           no start tilt and is no sign of stillness.
 *   start:  the first sample whose accelerometer is usable sets the tilt
 *           (shortest rotation taking it onto world up; yaw 0) and FLAG_TILT.
 *   trust:  a gyro axis flagged HMD_SAMPLE_GYRO_SATURATED_*, non-finite, or
 *           beyond 35 rad/s (garbage: BAD_INPUT) is untrusted. Its rate is replaced by the last
 *           trusted rate extrapolated with the last angular acceleration,
 *           decaying (omega0 + alpha0 tau (1 - exp(-t/tau)), tau = 20 ms), and
 *           never below the clipped reading (the true rate is at least the
 *           clip). The ESKF extrapolates with its own rate model and,
 *           once the clip is over, fills it from its edges (fusion_eskf.h
 *           `Clips`, fusion_clip.h).
 *           DEGRADED holds until FUSION_RECOVER_SAMPLES clean samples follow.
 *   accel:  the methods get a gravity reference, not the raw sample: the
 *           specific force averaged in the gyro-only (strapdown) frame
 *           (VQF's idea, Laidig & Seel 2023), handed over in the head frame.
 *           Head motion's linear acceleration is zero-mean there (a bounded
 *           position) and averages out; picking raw samples by their norm
 *           instead keeps a biased subset (a 4 Hz shake left 3.4 deg of tilt
 *           that way). The average: weights growing with each sample's age
 *           (1, 2, 3, ...: k = 2 dt / (age + dt)) until 2 tau, exponential
 *           with tau (FUSION_ACC_LOWPASS_TAU_S, 1 s) after, where the two
 *           gains meet. A plain running mean has a hard edge at the start
 *           whose error, (v(t) - v(0)) / t, a start mid-shake turned into
 *           2 deg at 1 s (0.44 deg RMS over 2-10 s; the ramp: 0.06 deg).
 *           Kept as the strapdown-world vector seen from the head,
 *           lp' = R(exp(omega_bar dt))^T lp, then blended: the same numbers
 *           as averaging in the world frame, one small rotation per sample.
 *           The ESKF keeps the same average in its own world frame instead
 *           (fusion_eskf.h); the front end hands it the raw sample, the
 *           blend gain and the trust (fusion_step.acc_blend_k, acc_trust).
 *           Its weight w_a = 1 within 5 % of g, falling to 0 at 25 % off g
 *           (from the average's norm), times age / tau for the first tau; 0
 *           when saturated, non-finite, or while a gyro axis is untrusted
 *           (the average goes on through it, in the extrapolated frame).
 *   still:  exponentially weighted (tau 0.1 s) mean and variance of gyro and
 *           accel (a sample's share of the variance capped at 100 times the
 *           threshold, so a yank is forgotten in 0.5 s, not 1.4). Still when
 *           gyro std < 0.01 rad/s, |gyro mean - bias| < 0.02 rad/s (0.05
 *           until 2 s of stillness have been seen: the seed may be off; a
 *           slower turn than 2.9 deg/s at start is then taken for bias, the
 *           price of learning an uncalibrated gyro; 0.005 once 10 s have:
 *           a bias drifts over minutes, a mean further off is a slow turn),
 *           the accelerometer mean within 0.3 deg of its direction where the
 *           stillness began or 5 s ago, whichever is later (a slow turn
 *           about a horizontal axis moves it; once it has, not still for
 *           2 s, from a new anchor; so it asks for 0.06 deg/s, and an
 *           accelerometer that drifts slower at rest, settling or warming,
 *           is still: BROAD's trial 12 moved 0.3 deg in 13 s), accel std
 *           < 0.2 m/s^2 (twice the noise of the noisiest accelerometer
 *           seen, BROAD's 0.07 m/s^2 per axis: at 0.1 a third of its rest
 *           went undetected), ||accel mean| - g| < 0.3 m/s^2 (compared
 *           squared: no sqrt), for at least 0.25 s. While still the bias
 *           is the mean of the gyro over all the stillness seen (time
 *           constant its length, from 0.25 s), over the latest
 *           FUSION_BIAS_TAU_MAX_S (5 s) of it once there is more: the noise
 *           averages as 1/sqrt(t), the bias drifts with temperature over
 *           minutes, and one short false rest moves a long mean little.
 *           The seed is config.gyro_bias_seed_rad_s (0 by default: the driver
 *           already subtracts the config's gyro_bias in calibration).
 *   rate:   the methods other than the ESKF integrate the interval mean
 *           (trapezoid) of the previous and current bias-corrected rates,
 *           through the exact exponential; the ESKF takes a reported rate
 *           as the mean over the interval it ends (fusion_eskf.h).
 *
 * Why a tagged union and not a struct of function pointers: the methods
 * share one front end and differ only in one step function; a union keeps
 * the whole filter one caller-allocated, copyable value (the bench snapshots
 * it to predict "with data up to t only"), needs no allocation, and the
 * switch costs less than an indirect call that defeats inlining.
 *
 * Cost per update: the front end (~50 ns on the development VM: one small
 * rotation, the stillness averages, no sqrt, exp or division on the usual
 * path; for the ESKF, which keeps its own rates and gravity average and
 * needs no last line of defence, ~21 ns of a 90 ns update on a slower VM)
 * plus the method; each method's header gives the measured total. Thread rules: a
 * filter is a plain value; one thread at a time. No global state.
 */
#ifndef HMD_TRACKING_FUSION_H
#define HMD_TRACKING_FUSION_H

#include "hmd/hmd.h"
#include "tracking/fusion_complementary.h"
#include "tracking/fusion_eskf.h"
#include "tracking/fusion_gyro.h"
#include "tracking/fusion_madgwick.h"
#include "tracking/fusion_mahony.h"
#include "tracking/fusion_types.h"

typedef enum fusion_method {
    FUSION_DEFAULT = 0, /* the library's choice: FUSION_ESKF */
    FUSION_GYRO,
    FUSION_COMPLEMENTARY,
    FUSION_MAHONY,
    FUSION_MADGWICK,
    FUSION_ESKF,
    FUSION_METHOD_COUNT
} fusion_method;

#define FUSION_MAX_DT_S 0.05
#define FUSION_RECOVER_SAMPLES 20
#define FUSION_MAX_RATE_RAD_S 35.0
#define FUSION_MAX_ACC_M_S2 2000.0 /* 200 g: beyond every accelerometer's range */
#define FUSION_RESYNC_S 1.0
#define FUSION_ACC_LOWPASS_TAU_S 1.0

/* Zero is the default for every field. */
typedef struct fusion_config {
    fusion_method method;
    double gyro_bias_seed_rad_s[3]; /* initial bias, headset frame */
    double max_dt_s;                /* <= 0: FUSION_MAX_DT_S */
    double gain;          /* <= 0: the method's default (complementary tau_s,
                             Mahony Kp, Madgwick beta); unused otherwise */
    double gain_integral; /* Mahony Ki: 0 = default, < 0 = no integral term */
    int no_bias_learning; /* 1: keep the seed; learn no bias, still or moving */
    double gravity_m_s2;  /* <= 0: 9.80665 */
    double acc_lowpass_tau_s; /* gravity reference low-pass, see `accel` above;
                                 0: FUSION_ACC_LOWPASS_TAU_S, < 0: raw samples */
} fusion_config;

typedef struct fusion_filter {
    fusion_config cfg; /* resolved: no zero defaults left */
    fusion_state st;
    int started;
    uint64_t last_ticks;
    double omega_prev[3];    /* bias-corrected rate at the previous sample */
    double omega_trusted[3]; /* last trusted bias-corrected rate, per axis */
    double alpha_est[3];     /* smoothed d(omega)/dt over trusted samples */
    double untrusted_s[3];   /* time since the axis lost trust; < 0: trusted */
    double sat_omega0[3], sat_alpha0[3];
    unsigned recover_left;
    double bias[3];
    double gyro_mean[3], acc_mean[3], gyro_var, acc_var;
    double still_s, still_total_s;
    double still_acc_dir[3]; /* the accelerometer mean where the stillness began */
    double still_anchor_s;   /* since still_acc_dir was taken */
    double acc_lp[3];        /* low-passed specific force, averaged in the gyro-only
                                (strapdown) world, seen from the head; m/s^2 */
    int acc_lp_started;
    double acc_lp_age_s;     /* since the average (re)started */
    double acc_lp_inv_tau;   /* 1 / cfg.acc_lowpass_tau_s */
    union {
        fusion_gyro gyro;
        fusion_complementary complementary;
        fusion_mahony mahony;
        fusion_madgwick madgwick;
        fusion_eskf eskf;
    } m;
} fusion_filter;

/* cfg may be NULL (all defaults). An out-of-range method is FUSION_DEFAULT. */
void fusion_init(fusion_filter *f, const fusion_config *cfg);
/* NULL f or s: no-op. */
void fusion_update(fusion_filter *f, const hmd_imu_sample *s);
const fusion_state *fusion_get_state(const fusion_filter *f);
/* "gyro", "complementary", "mahony", "madgwick", "eskf"; "?" out of range. */
const char *fusion_method_name(fusion_method m);

#endif
