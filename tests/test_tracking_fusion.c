/*
 * Tests of driver/tracking/fusion*: every method on synthetic IMU streams
 * with exact ground truth (tests/tracking_synth.h). Bounds are derived in the
 * comments from the noise and the motion; "measured" numbers are what the
 * code gave when the bounds were set, for scale.
 *
 * Noise model of the scenes: gyro 0.002 rad/s and accel 0.02 m/s^2 per
 * sample (1 kHz), about what a still Vive shows (0.1 deg/s, 2 mg).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "tracking/fusion.h"
#include "tracking_synth.h"

#define GYRO_NOISE 0.002
#define ACC_NOISE 0.02
#define DEG SYNTH_DEG

static const fusion_method all_methods[] = {FUSION_GYRO, FUSION_COMPLEMENTARY, FUSION_MAHONY,
                                            FUSION_MADGWICK, FUSION_ESKF};
#define N_METHODS (sizeof all_methods / sizeof all_methods[0])

static void init_method(fusion_filter *f, fusion_method m)
{
    fusion_config c = {.method = m};
    fusion_init(f, &c);
}

/* Every state that leaves the filter: finite, unit, flagged valid. */
static void check_state(const fusion_state *st)
{
    assert_true(synth_quat_ok(st->q));
    assert_true(st->q.w >= 0.0);
    for (int i = 0; i < 3; i++) {
        assert_true(isfinite(st->omega_rad_s[i]));
        assert_true(isfinite(st->alpha_rad_s2[i]));
        assert_true(isfinite(st->gyro_bias_rad_s[i]));
    }
    assert_true(st->flags & FUSION_FLAG_VALID);
}

/* The first sample sets the tilt exactly (noise-free), with yaw 0: a headset
 * pitched 40 deg and rolled 10 deg starts at exactly that orientation. */
static void test_first_sample_sets_tilt(void **state)
{
    (void)state;
    double rv[3] = {40 * DEG, 0, 10 * DEG};
    quat q0 = quat_exp(rv);
    for (unsigned m = 0; m < N_METHODS; m++) {
        synth s;
        synth_init(&s, SYNTH_STILL, 1, 0.0, 0.0, q0);
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        fusion_filter f;
        init_method(&f, all_methods[m]);
        fusion_update(&f, &smp);
        const fusion_state *st = fusion_get_state(&f);
        check_state(st);
        assert_true(st->flags & FUSION_FLAG_TILT);
        assert_true(synth_tilt_error(q0, st->q) < 1e-12);
        /* yaw 0: the shortest rotation from up has no component about up. */
        assert_true(fabs(st->q.y) < 1e-12);
    }
}

/* A constant rate through the exact exponential, trapezoid of two equal
 * rates: no integration error at all. 2 s of 300 deg/s (600 deg) without
 * noise stays within 1e-9 rad of the truth: 2000 products of rounding error
 * ~1e-16 each, the truth's own 128000 substeps ~1e-11. */
static void test_gyro_exact_constant_rate(void **state)
{
    (void)state;
    synth s;
    synth_init(&s, SYNTH_TURN_300, 1, 0.0, 0.0, quat_identity());
    fusion_filter f;
    init_method(&f, FUSION_GYRO);
    double maxe = 0.0;
    for (int k = 0; k < 2000; k++) {
        quat truth = s.q;
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        fusion_update(&f, &smp);
        double e = quat_angle_between(truth, f.st.q);
        if (e > maxe)
            maxe = e;
    }
    assert_true(maxe < 1e-9);
    assert_true(fabs(f.st.omega_rad_s[1] - 300 * DEG) < 1e-12);
}

/* Gyro-only with a known, unlearned bias drifts by exactly |b| t: bias
 * 0.01 rad/s on y, still, 1999 intervals of 1 ms = 0.01999 rad of yaw. */
static void test_gyro_drift_from_known_bias(void **state)
{
    (void)state;
    synth s;
    synth_init(&s, SYNTH_STILL, 1, 0.0, 0.0, quat_identity());
    s.gyro_bias_rad_s[1] = 0.01;
    fusion_config c = {.method = FUSION_GYRO, .no_bias_learning = 1};
    fusion_filter f;
    fusion_init(&f, &c);
    quat truth = s.q;
    for (int k = 0; k < 2000; k++) {
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        fusion_update(&f, &smp);
    }
    assert_true(fabs(quat_angle_between(truth, f.st.q) - 0.01 * 1.999) < 1e-9);
    /* And a seed equal to the bias removes it: no drift at all. */
    synth_init(&s, SYNTH_STILL, 1, 0.0, 0.0, quat_identity());
    s.gyro_bias_rad_s[1] = 0.01;
    c.gyro_bias_seed_rad_s[1] = 0.01;
    fusion_init(&f, &c);
    for (int k = 0; k < 2000; k++) {
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        fusion_update(&f, &smp);
    }
    assert_true(quat_angle_between(truth, f.st.q) < 1e-12);
}

/* Bias learned while still, from a zero seed: true bias (0.01, -0.02,
 * 0.005) rad/s, 3 s still with noise. The estimate averages the gyro over
 * ~0.25-1 s: its noise is 0.002 / sqrt(2 * 250) ~ 1e-4 rad/s, so 1e-3 is
 * 10 sigma; convergence (0.25 s hold, then tau 0.25 s for 2 s: e^-7 of the
 * initial 0.02) is complete. Measured: <= 8e-5, Mahony 2.3e-4 (its integral
 * term moves the reported bias too). */
static void test_bias_learned_when_still(void **state)
{
    (void)state;
    const double b[3] = {0.01, -0.02, 0.005};
    for (unsigned m = 0; m < N_METHODS; m++) {
        synth s;
        synth_init(&s, SYNTH_STILL, 11 + m, GYRO_NOISE, ACC_NOISE, quat_identity());
        memcpy(s.gyro_bias_rad_s, b, sizeof b);
        fusion_filter f;
        init_method(&f, all_methods[m]);
        int saw_still = 0;
        for (int k = 0; k < 3000; k++) {
            hmd_imu_sample smp;
            synth_next(&s, &smp);
            fusion_update(&f, &smp);
            saw_still |= (f.st.flags & FUSION_FLAG_STILL) != 0;
        }
        assert_true(saw_still);
        for (int i = 0; i < 3; i++)
            assert_true(fabs(f.st.gyro_bias_rad_s[i] - b[i]) < 1e-3);
        /* omega is bias-corrected: ~0 while still. */
        for (int i = 0; i < 3; i++)
            assert_true(fabs(f.st.omega_rad_s[i]) < 0.01);
    }
}

/* An accelerometer whose reading drifts at rest (settling, temperature:
 * BROAD's trial 12 moves 0.3 deg in 13 s of rest) is not a slow turn. The
 * stillness test's gravity direction is compared with an anchor at most
 * FUSION_STILL_REANCHOR_S (5 s) old, so it asks for 0.3 deg in 5 s, 0.06
 * deg/s, against which a 0.02 deg/s drift (0.1 deg per anchor) stays
 * still throughout (with an anchor from where the stillness began it
 * passed 0.3 deg after 15 s and was not still for 2 s each time: 84.5 %
 * still over 1-30 s), while a 0.5 deg/s tilt (test_tracking_clip's slow
 * pitch) and a 0.2 deg/s one, 1 deg per anchor, are turns. Measured:
 * 100 % still with the drift, 1.6 % at 0.2 deg/s. */
static double still_share_with_drift(double rate_rad_s)
{
    synth s;
    synth_init(&s, SYNTH_STILL, 21, GYRO_NOISE, ACC_NOISE, quat_identity());
    fusion_filter f;
    init_method(&f, FUSION_DEFAULT);
    int still = 0, n = 0;
    for (int k = 0; k < 30000; k++) {
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        double th = rate_rad_s * k * SYNTH_DT_S, c = cos(th), sn = sin(th);
        double ay = smp.acc_m_s2[1], az = smp.acc_m_s2[2];
        smp.acc_m_s2[1] = ay * c - az * sn;
        smp.acc_m_s2[2] = ay * sn + az * c;
        fusion_update(&f, &smp);
        if (k >= 1000) {
            still += (f.st.flags & FUSION_FLAG_STILL) != 0;
            n++;
        }
    }
    return (double)still / n;
}

static void test_accel_drift_at_rest_is_rest(void **state)
{
    (void)state;
    double slow = still_share_with_drift(0.02 * DEG), turn = still_share_with_drift(0.2 * DEG);
    if (!(slow > 0.99) || !(turn < 0.5))
        fail_msg("still %.1f %% of 1-30 s with a 0.02 deg/s drift, %.1f %% with 0.2 deg/s",
                 100 * slow, 100 * turn);
}

/* Still headset: the orientation must not wander. From 4 s to 8 s (after the
 * start-up convergence: a start error of <= 0.5 deg decays to e^-4 of it,
 * 0.009 deg, with the 1 s time constants) no method moves more than 0.05 deg
 * from where it was at 4 s, and the tilt stays within 0.3 deg of the truth.
 * Justification: gyro random walk over 4 s is 0.002 sqrt(0.001 * 4) =
 * 1.3e-4 rad = 0.007 deg per axis, the bias estimate's residual (1e-4 rad/s)
 * adds 0.023 deg over 4 s, the accelerometer noise averaged over the 1 s
 * tilt time constants adds 0.02/9.8/sqrt(1000) rad ~ 0.004 deg; 0.05 deg
 * covers the sum with margin. Madgwick's fixed, normalised step is a
 * sign-LMS: it moves 2 beta dt = 1e-4 rad towards each noisy sample (noise
 * 0.0029 rad on two axes), which spreads it by ~sqrt(1e-4 * 0.0029) rad =
 * 0.03 deg rms; 0.15 deg is 5 sigma. The 0.3 deg tilt bound covers the gyro-only
 * filter, which keeps the error of its single-sample start (3 sigma of
 * 0.02/9.8 rad on two axes = 0.5 deg worst case, 0.28 deg measured).
 * Measured (4-8 s): gyro 0.009, complementary/Mahony 0.010, ESKF 0.005,
 * Madgwick 0.071 deg. */
static void test_still_jitter(void **state)
{
    (void)state;
    for (unsigned m = 0; m < N_METHODS; m++) {
        synth s;
        synth_init(&s, SYNTH_STILL, 7, GYRO_NOISE, ACC_NOISE, quat_identity());
        fusion_filter f;
        init_method(&f, all_methods[m]);
        quat ref = quat_identity();
        double jit = 0.0, tilt = 0.0;
        for (int k = 0; k < 8000; k++) {
            quat truth = s.q;
            hmd_imu_sample smp;
            synth_next(&s, &smp);
            fusion_update(&f, &smp);
            check_state(&f.st);
            if (k == 4000)
                ref = f.st.q;
            if (k > 4000) {
                double j = quat_angle_between(ref, f.st.q), t = synth_tilt_error(truth, f.st.q);
                jit = j > jit ? j : jit;
                tilt = t > tilt ? t : tilt;
            }
        }
        double jit_bound = all_methods[m] == FUSION_MADGWICK ? 0.15 * DEG : 0.05 * DEG;
        if (!(jit < jit_bound) || !(tilt < 0.3 * DEG))
            fail_msg("%s: jitter %.4f deg, tilt %.4f deg", fusion_method_name(all_methods[m]),
                     jit / DEG, tilt / DEG);
    }
}

/* Moving scenes with noise: look-around (<= 30 deg/s), 300 deg/s turn, 4 Hz
 * shake (251 deg/s peak, 110 rad/s^2). Over 3 s the error to the truth stays
 * under 0.6 deg for every method. Justification: the start error (single
 * sample, <= 0.5 deg as above) plus the gyro random walk (0.006 deg) plus
 * the trapezoid's integration error, which for the shake is |omega''| dt^3 /
 * 12 = 2.3e-7 rad per sample and oscillates (does not accumulate): 0.6 deg.
 * The gravity methods must also end within 0.15 deg of the true tilt over
 * the last second (they average the accelerometer: 0.004 deg noise, plus
 * Madgwick's dither, 0.03 deg rms, see test_still_jitter). Measured: max
 * <= 0.24 deg (the start), late tilt <= 0.03 deg, Madgwick 0.09 deg. */
static void test_moving_scenes(void **state)
{
    (void)state;
    const synth_scene scenes[] = {SYNTH_LOOK_AROUND, SYNTH_TURN_300, SYNTH_SHAKE_4HZ};
    for (unsigned sc = 0; sc < 3; sc++)
        for (unsigned m = 0; m < N_METHODS; m++) {
            synth s;
            synth_init(&s, scenes[sc], 3 + sc, GYRO_NOISE, ACC_NOISE, quat_identity());
            fusion_filter f;
            init_method(&f, all_methods[m]);
            double maxe = 0.0, tilt_late = 0.0;
            for (int k = 0; k < 3000; k++) {
                quat truth = s.q;
                hmd_imu_sample smp;
                synth_next(&s, &smp);
                fusion_update(&f, &smp);
                check_state(&f.st);
                double e = quat_angle_between(truth, f.st.q);
                maxe = e > maxe ? e : maxe;
                if (k >= 2000) {
                    double t = synth_tilt_error(truth, f.st.q);
                    tilt_late = t > tilt_late ? t : tilt_late;
                }
            }
            int gravity = all_methods[m] != FUSION_GYRO;
            if (!(maxe < 0.6 * DEG) || (gravity && !(tilt_late < 0.15 * DEG)))
                fail_msg("scene %u %s: max error %.4f deg, late tilt %.4f deg", sc,
                         fusion_method_name(all_methods[m]), maxe / DEG, tilt_late / DEG);
        }
}

/* Starting mid-shake with the IMU on a lever arm (10 cm above and 9 cm in
 * front of the neck pivot, as hmd-synth's neck model): the specific force
 * carries omega' x r + omega x (omega x r), ~10 m/s^2 peak here, periodic
 * and zero-mean in the world. The default filter's tilt, scored from 2 s to
 * 10 s, stays under 0.2 deg RMS. Justification: the gravity reference is a
 * mean weighted by age over its first 2 s, whose error from a bounded motion
 * falls as swing / t^2 (1.6 cm: 0.004 m/s^2 = 0.02 deg at 2 s), plus the
 * steady 1 s average's ripple, v / tau (0.4 m/s: 2.3 deg at 4 Hz), which the
 * attitude update's ~1.6 s time constant cuts ~40-fold (0.06 deg). Measured
 * 0.05 deg; with a plain running mean there (the reference before), whose
 * hard start edge costs v(0) / t, 0.81 deg. */
static double lever_test_dw(double t, int i)
{
    double a[3], b[3];
    synth_omega(SYNTH_SHAKE_4HZ, t + 1e-6, a);
    synth_omega(SYNTH_SHAKE_4HZ, t - 1e-6, b);
    return (a[i] - b[i]) / 2e-6;
}

static void test_shake_start_with_lever_arm(void **state)
{
    (void)state;
    static const double r[3] = {0.0, 0.10, -0.09};
    synth s;
    synth_init(&s, SYNTH_SHAKE_4HZ, 11, GYRO_NOISE, ACC_NOISE, quat_identity());
    fusion_filter f;
    init_method(&f, FUSION_DEFAULT);
    double ss = 0.0;
    int n = 0;
    for (int k = 0; k < 10000; k++) {
        double t = s.t_s, w[3], dw[3];
        synth_omega(SYNTH_SHAKE_4HZ, t, w);
        for (int i = 0; i < 3; i++)
            dw[i] = lever_test_dw(t, i);
        double wr[3] = {w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2],
                        w[0] * r[1] - w[1] * r[0]};
        double lin[3] = {dw[1] * r[2] - dw[2] * r[1] + w[1] * wr[2] - w[2] * wr[1],
                         dw[2] * r[0] - dw[0] * r[2] + w[2] * wr[0] - w[0] * wr[2],
                         dw[0] * r[1] - dw[1] * r[0] + w[0] * wr[1] - w[1] * wr[0]};
        quat truth = s.q;
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        for (int i = 0; i < 3; i++)
            smp.acc_m_s2[i] += lin[i];
        fusion_update(&f, &smp);
        check_state(&f.st);
        if (k >= 2000) {
            double e = synth_tilt_error(truth, f.st.q);
            ss += e * e;
            n++;
        }
    }
    double rms = sqrt(ss / n);
    if (!(rms < 0.2 * DEG))
        fail_msg("tilt %.4f deg RMS over 2-10 s", rms / DEG);
}

/* From a wrong start (the first accelerometer sample is rotated by 30 deg,
 * as a knock at power-up would), every gravity method brings the tilt under
 * 0.5 deg by 7 s and keeps it there, during slow motion. Justification:
 * complementary and Mahony decay as exp(-t/1 s): 30 deg e^-7 = 0.03 deg;
 * Madgwick removes at most 2 beta = 5.7 deg/s, 30 deg in 5.3 s; the ESKF's
 * initial attitude variance (0.05 rad)^2 is of the accelerometer's, so it
 * takes most of the error in the first samples. Gyro-only keeps the 30 deg
 * (checked, so the scene has teeth). Measured: under 1 deg for good from
 * 3.4 s, 3.4 s, 5.2 s and 0.03 s. */
static void test_gravity_alignment_from_wrong_tilt(void **state)
{
    (void)state;
    for (unsigned m = 0; m < N_METHODS; m++) {
        synth s;
        synth_init(&s, SYNTH_LOOK_AROUND, 3, GYRO_NOISE, ACC_NOISE, quat_identity());
        fusion_filter f;
        init_method(&f, all_methods[m]);
        double late = 0.0;
        for (int k = 0; k < 10000; k++) {
            quat truth = s.q;
            hmd_imu_sample smp;
            synth_next(&s, &smp);
            if (k == 0) {
                double rv[3] = {30 * DEG, 0, 0};
                quat_rotate(quat_exp(rv), smp.acc_m_s2, smp.acc_m_s2);
            }
            fusion_update(&f, &smp);
            check_state(&f.st);
            if (k >= 7000) {
                double t = synth_tilt_error(truth, f.st.q);
                late = t > late ? t : late;
            }
        }
        if (all_methods[m] == FUSION_GYRO)
            assert_true(late > 29 * DEG);
        else if (!(late < 0.5 * DEG))
            fail_msg("%s: tilt %.3f deg after 7 s", fusion_method_name(all_methods[m]), late / DEG);
    }
}

/*
 * Saturation: a pitch yank up and down peaking at 700 deg/s, read by a
 * +-500 deg/s gyro (samples clipped and flagged). Integrating the clipped
 * rate as truth loses, on the way up, the area above 500 deg/s:
 *   700 * 0.6/pi * 2 cos(asin(5/7)) - 500 * 0.148 s = 19.6 deg,
 * (the naive run below reproduces it: 17.5-19.3 deg measured, the gravity
 * methods pulling a little back). The filters must
 *   - flag SATURATED and DEGRADED on every clipped sample, and clear DEGRADED
 *     exactly FUSION_RECOVER_SAMPLES clean samples later;
 *   - lose at most half of what naive integration loses (the extrapolation
 *     with a decaying acceleration, bounded below by the clip, recovers more
 *     than half; measured 3.6-6.5 deg against 17.5-19.3);
 *   - after 3 s still, the gravity methods are back within 0.5 deg of the
 *     true tilt (exp(-3) of 6.5 deg = 0.3 deg for tau = 1 s).
 */
static double run_yank(fusion_method m, int trust_clipped, int check_flags, double *final_tilt)
{
    synth s;
    synth_init(&s, SYNTH_YANK_700, 7, GYRO_NOISE, ACC_NOISE, quat_identity());
    s.gyro_range_rad_s = 500 * DEG;
    fusion_filter f;
    init_method(&f, m);
    double maxe = 0.0;
    int last_sat = -1, n_sat = 0;
    for (int k = 0; k < 4100; k++) {
        quat truth = s.q;
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        int sat = (smp.flags & HMD_SAMPLE_ANY_SATURATED) != 0;
        if (trust_clipped)
            smp.flags = 0;
        fusion_update(&f, &smp);
        check_state(&f.st);
        if (sat) {
            last_sat = k;
            n_sat++;
        }
        if (check_flags) {
            if (sat) {
                assert_true(f.st.flags & FUSION_FLAG_SATURATED);
                assert_true(f.st.flags & FUSION_FLAG_DEGRADED);
            } else if (last_sat >= 0 && k - last_sat < FUSION_RECOVER_SAMPLES) {
                assert_true(f.st.flags & FUSION_FLAG_DEGRADED);
            } else {
                assert_false(f.st.flags & FUSION_FLAG_DEGRADED);
            }
        }
        double e = quat_angle_between(truth, f.st.q);
        maxe = e > maxe ? e : maxe;
        *final_tilt = synth_tilt_error(truth, f.st.q);
    }
    /* The scene saturates for ~148 ms on the way up and again on the way down. */
    assert_true(n_sat > 250 && n_sat < 320);
    return maxe;
}

static void test_saturation(void **state)
{
    (void)state;
    for (unsigned m = 0; m < N_METHODS; m++) {
        double tilt_naive, tilt;
        double naive = run_yank(all_methods[m], 1, 0, &tilt_naive);
        double ours = run_yank(all_methods[m], 0, 1, &tilt);
        assert_true(naive > 15 * DEG);
        double bound = 0.5 * naive;
        if (!(ours < bound) || (all_methods[m] != FUSION_GYRO && !(tilt < 0.5 * DEG)))
            fail_msg("%s: max error %.3f deg (naive %.3f), final tilt %.3f deg",
                     fusion_method_name(all_methods[m]), ours / DEG, naive / DEG, tilt / DEG);
    }
}

/*
 * The ESKF's tilt gain follows the rate about the horizontal axes
 * (fusion_eskf.h, Q_theta). A head pitching on and on at w = 1 rad/s
 * read by a gyro 2 % fast drifts the tilt at d = 0.02 rad/s. Against it
 * stand the reference's lag tau_r (its two stages, 0.1 + 2.5 s) and the
 * correction's time constant tau_c, and the steady error is d (tau_r +
 * tau_c) (small angles: e' = d - K rho, rho' = (e - rho) / tau_r - K rho,
 * K = 1 / tau_c). With tau_c = 1.3 s / sqrt(1 + (w / 0.4 rad/s)^2) = 0.48 s
 * that is 3.53 deg; a gain that ignored the rate (1.3 s) would leave 4.47
 * (the fixed 1 s gain and 0.2 s first stage before it: 3.90 measured).
 * The motion bias takes part of that drift as bias (a constant pitch's
 * scale error is one), so the model uses the drift left, d - b (3.14 deg
 * over this window; 3.20 measured). The bound: the model within 5 %.
 */
static void test_eskf_tilt_gain_follows_rate(void **state)
{
    (void)state;
    const double w = 1.0, scale = 0.02;
    fusion_filter f;
    init_method(&f, FUSION_DEFAULT);
    quat truth = quat_identity();
    double sum = 0.0, sum_d = 0.0;
    int n = 0;
    for (int k = 0; k < 20000; k++) {
        double rv[3] = {w * SYNTH_DT_S, 0.0, 0.0}, up[3] = {0.0, SYNTH_G, 0.0};
        truth = quat_normalize(quat_mul(truth, quat_exp(rv)));
        hmd_imu_sample smp = {.ticks = 1000 + (uint64_t)k * SYNTH_TICKS_PER_SAMPLE};
        quat_rotate_unit(quat_conj(truth), up, smp.acc_m_s2);
        smp.gyro_rad_s[0] = w * (1.0 + scale);
        fusion_update(&f, &smp);
        check_state(&f.st);
        if (k >= 10000) {
            sum += synth_tilt_error(truth, f.st.q);
            sum_d += w * scale - f.st.gyro_bias_rad_s[0];
            n++;
        }
    }
    double tau_c = 1.3 / sqrt(1.0 + (w / 0.4) * (w / 0.4));
    double model = sum_d / n * (2.6 + tau_c), mean = sum / n;
    if (!(fabs(mean - model) < 0.05 * model))
        fail_msg("tilt %.3f deg while pitching at %.1f rad/s, model %.3f (drift %.4f rad/s)",
                 mean / DEG, w, model / DEG, sum_d / n);
}

/*
 * A head that never rests (no stillness, so no rest bias) turns at a
 * constant rate w (headset frame) from q0 for 120 s, read by a gyro with
 * bias b_true. Out: the bias error at the end and the tilt RMS over the
 * last 30 s (rad/s, rad).
 */
static void run_motion_bias_cfg(const fusion_config *c, quat q0, const double w[3], const double b_true[3],
                                double *bias_err, double *tilt_rms)
{
    fusion_filter f;
    fusion_init(&f, c);
    quat truth = q0;
    const double rv[3] = {w[0] * SYNTH_DT_S, w[1] * SYNTH_DT_S, w[2] * SYNTH_DT_S};
    const double up[3] = {0.0, SYNTH_G, 0.0};
    const int count = 120000;
    double sum = 0.0, e = 0.0;
    int n = 0;
    for (int k = 0; k < count; k++) {
        truth = quat_normalize(quat_mul(truth, quat_exp(rv)));
        hmd_imu_sample smp = {.ticks = 1000 + (uint64_t)k * SYNTH_TICKS_PER_SAMPLE};
        quat_rotate_unit(quat_conj(truth), up, smp.acc_m_s2);
        for (int i = 0; i < 3; i++)
            smp.gyro_rad_s[i] = w[i] + b_true[i];
        fusion_update(&f, &smp);
        check_state(&f.st);
        if (k >= count - 30000) {
            double t = synth_tilt_error(truth, f.st.q);
            sum += t * t;
            n++;
        }
    }
    for (int i = 0; i < 3; i++)
        e += (f.st.gyro_bias_rad_s[i] - b_true[i]) * (f.st.gyro_bias_rad_s[i] - b_true[i]);
    *bias_err = sqrt(e);
    *tilt_rms = sqrt(sum / n);
}

static void run_motion_bias(quat q0, const double w[3], const double b_true[3], double *bias_err,
                            double *tilt_rms)
{
    fusion_config c = {.method = FUSION_DEFAULT};
    run_motion_bias_cfg(&c, q0, w, b_true, bias_err, tilt_rms);
}

/*
 * The ESKF learns the gyro bias in motion from its tilt corrections, also
 * while the head pitches faster than the tilt gain's reference rate
 * (fusion_eskf.h, "bias, while moving"): pitching at 1 rad/s with a bias
 * of 5 mrad/s about the pitch axis. Measured: the bias error falls to 1.5
 * mrad/s and the tilt over the last 30 s is 0.32 deg RMS; with the bias
 * learned only while Pq is below twice its steady state at rest (so never
 * above ~0.7 rad/s), nothing is learned and the tilt is 0.88 deg. Bounds:
 * half the bias, and 0.5 deg.
 */
static void test_eskf_motion_bias_while_turning(void **state)
{
    (void)state;
    const double w[3] = {1.0, 0.0, 0.0}, b_true[3] = {0.005, 0.0, 0.0};
    double err, rms;
    run_motion_bias(quat_identity(), w, b_true, &err, &rms);
    if (!(err < 0.5 * 0.005) || !(rms < 0.5 * DEG))
        fail_msg("bias error %.2f mrad/s (from 5), tilt %.3f deg RMS over the last 30 s", 1e3 * err,
                 rms / DEG);
}

/* no_bias_learning keeps the seed in motion too: the same turn leaves the
 * ESKF's bias estimate at its zero seed (all 5 mrad/s of error), where
 * learning takes it to 1.5; Mahony's integral (its bias) stays at zero, so
 * its tilt is what the proportional term alone gives. */
static void test_no_bias_learning_in_motion(void **state)
{
    (void)state;
    const double w[3] = {1.0, 0.0, 0.0}, b_true[3] = {0.005, 0.0, 0.0};
    fusion_config c = {.method = FUSION_ESKF, .no_bias_learning = 1};
    double err, rms;
    run_motion_bias_cfg(&c, quat_identity(), w, b_true, &err, &rms);
    if (fabs(err - 0.005) > 1e-12)
        fail_msg("eskf: bias estimate moved by %.3g mrad/s with no_bias_learning", 1e3 * fabs(err - 0.005));
    fusion_config m = {.method = FUSION_MAHONY, .no_bias_learning = 1};
    fusion_filter f;
    fusion_init(&f, &m);
    hmd_imu_sample smp = {.ticks = 1000, .acc_m_s2 = {0.3, SYNTH_G, 0.0}, .gyro_rad_s = {0.0, 0.0, 0.0}};
    for (int k = 0; k < 20000; k++) {
        smp.ticks += SYNTH_TICKS_PER_SAMPLE;
        fusion_update(&f, &smp);
    }
    assert_true(f.m.mahony.integral[0] == 0.0 && f.m.mahony.integral[1] == 0.0 && f.m.mahony.integral[2] == 0.0);
}

/*
 * The motion bias's corrections answer a drift the reference averaged
 * over its lag, so they are turned into the headset frame through R(q)
 * low-passed over it (fusion_eskf.h). A head pitched 0.5 rad yawing at
 * 0.5 rad/s about world up, bias 5 mrad/s about its x axis: the drift
 * turns in the world's horizontal plane, and through this sample's R(q)
 * the corrections went to axes the head had turned to since, a bias
 * estimate off by 6.9 mrad/s (worse than none) and 1.06 deg of tilt.
 * Measured: 4.1 mrad/s and 0.67 deg. Bounds: the bias no worse than
 * none, the tilt below 0.85 deg.
 */
static void test_eskf_motion_bias_turned_frame(void **state)
{
    (void)state;
    const double pitch[3] = {0.5, 0.0, 0.0}, up[3] = {0.0, 1.0, 0.0}, b_true[3] = {0.005, 0.0, 0.0};
    quat q0 = quat_exp(pitch);
    double w[3], err, rms;
    quat_rotate_unit(quat_conj(q0), up, w);
    for (int i = 0; i < 3; i++)
        w[i] *= 0.5;
    run_motion_bias(q0, w, b_true, &err, &rms);
    if (!(err < 0.005) || !(rms < 0.85 * DEG))
        fail_msg("bias error %.2f mrad/s (from 5), tilt %.3f deg RMS over the last 30 s", 1e3 * err,
                 rms / DEG);
}

/*
 * The ESKF computes one covariance for the three axes while they are equal
 * to the bit (fusion_eskf.c). The yank clips the pitch axis: on every
 * clipped sample the axes go separate ways; whenever the shared path is on,
 * the three are equal; and once the gyro is trusted again the recursion
 * brings them together, so the shared path resumes (measured: 25 samples
 * after the clip's end).
 */
#define ESKF_MERGE_WITHIN 200
static void test_eskf_shared_covariance(void **state)
{
    (void)state;
    synth s;
    synth_init(&s, SYNTH_YANK_700, 7, GYRO_NOISE, ACC_NOISE, quat_identity());
    s.gyro_range_rad_s = 500 * DEG;
    fusion_filter f;
    init_method(&f, FUSION_ESKF);
    int last_sat = -1, merged_late = 0, clips = 0, longest = 0;
    for (int k = 0; k < 4100; k++) {
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        int sat = (smp.flags & HMD_SAMPLE_ANY_SATURATED) != 0;
        fusion_update(&f, &smp);
        const fusion_eskf *m = &f.m.eskf;
        if (sat) {
            assert_false(m->cov_shared);
            if (last_sat != k - 1)
                clips++;
            last_sat = k;
        }
        if (m->cov_shared)
            for (int i = 1; i < 3; i++) {
                assert_memory_equal(&m->p00[i], &m->p00[0], sizeof m->p00[0]);
                assert_memory_equal(&m->p01[i], &m->p01[0], sizeof m->p01[0]);
                assert_memory_equal(&m->p11[i], &m->p11[0], sizeof m->p11[0]);
            }
        else if (last_sat >= 0 && !sat && k - last_sat > longest)
            longest = k - last_sat;
        if (last_sat >= 0 && k - last_sat > ESKF_MERGE_WITHIN && !m->cov_shared)
            merged_late = 1;
    }
    print_message("eskf: %d clips, covariances equal again %d samples after a clip at most\n",
                  clips, longest + 1);
    assert_true(clips >= 2);
    assert_false(merged_late);
}

/*
 * Dropped samples: 5 % of the samples of a 300 deg/s turn never arrive (and
 * one run of 10 in a row). A constant rate integrates exactly over any dt
 * (trapezoid of equal rates, exact exponential), so without noise the error
 * stays under 1e-9 rad as with every sample. Then a 200 ms hole while
 * still: flagged GAP and DEGRADED, integrated over max_dt_s (50 ms) only.
 * The head did not move, so the only jump allowed is the gyro noise over
 * 50 ms (1e-4 rad) plus one accelerometer correction, which a long dt lets
 * go at most all the way onto that one sample's noisy gravity: 3.5 sigma on
 * two axes = 0.02 * 3.5 * 1.41 / 9.8 = 0.01 rad (measured 0.002 rad, the
 * Madgwick; the others <= 2.6e-4).
 */
static void test_dropped_samples(void **state)
{
    (void)state;
    synth s;
    synth_init(&s, SYNTH_TURN_300, 5, 0.0, 0.0, quat_identity());
    synth_rng drop = {12345};
    fusion_filter f;
    init_method(&f, FUSION_GYRO);
    double maxe = 0.0;
    for (int k = 0; k < 2000; k++) {
        quat truth = s.q;
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        if (k > 0 && (synth_uniform(&drop) < 0.05 || (k >= 500 && k < 510)))
            continue;
        fusion_update(&f, &smp);
        assert_false(f.st.flags & FUSION_FLAG_GAP);
        double e = quat_angle_between(truth, f.st.q);
        maxe = e > maxe ? e : maxe;
    }
    assert_true(maxe < 1e-9);

    for (unsigned m = 0; m < N_METHODS; m++) {
        synth_init(&s, SYNTH_STILL, 5, GYRO_NOISE, ACC_NOISE, quat_identity());
        init_method(&f, all_methods[m]);
        quat before = quat_identity();
        for (int k = 0; k < 1500; k++) {
            hmd_imu_sample smp;
            synth_next(&s, &smp);
            if (k > 1000 && k < 1200)
                continue;
            if (k == 1200)
                before = f.st.q;
            fusion_update(&f, &smp);
            check_state(&f.st);
            if (k == 1200) {
                assert_true(f.st.flags & FUSION_FLAG_GAP);
                assert_true(f.st.flags & FUSION_FLAG_DEGRADED);
                /* 50 ms of noise-level rate (0.002 rad/s): 1e-4 rad at most. */
                double jump = quat_angle_between(before, f.st.q);
                if (!(jump < 1e-2))
                    fail_msg("%s: jump %.3g rad over the gap", fusion_method_name(all_methods[m]), jump);
            }
        }
        assert_false(f.st.flags & FUSION_FLAG_DEGRADED);
    }
}

/* Duplicates and backwards timestamps are skipped without a trace: the
 * result is bit-identical to the clean stream's. */
static void test_duplicates_and_backwards(void **state)
{
    (void)state;
    for (unsigned m = 0; m < N_METHODS; m++) {
        synth a, b;
        synth_init(&a, SYNTH_LOOK_AROUND, 9, GYRO_NOISE, ACC_NOISE, quat_identity());
        synth_init(&b, SYNTH_LOOK_AROUND, 9, GYRO_NOISE, ACC_NOISE, quat_identity());
        fusion_filter fa, fb;
        init_method(&fa, all_methods[m]);
        init_method(&fb, all_methods[m]);
        static hmd_imu_sample hist[2000];
        for (int k = 0; k < 2000; k++) {
            hmd_imu_sample sa, sb;
            synth_next(&a, &sa);
            synth_next(&b, &sb);
            fusion_update(&fa, &sa);
            fusion_update(&fb, &sb);
            hist[k] = sb;
            if (k % 10 == 3) {
                fusion_update(&fb, &sb); /* duplicate */
                assert_true(fb.st.flags & FUSION_FLAG_SKIPPED);
            }
            if (k % 17 == 5 && k > 20) {
                fusion_update(&fb, &hist[k - 15]); /* 15 ms back */
                assert_true(fb.st.flags & FUSION_FLAG_SKIPPED);
                assert_false(fb.st.flags & FUSION_FLAG_GAP);
            }
            check_state(&fb.st);
        }
        assert_memory_equal(&fa.st.q, &fb.st.q, sizeof fa.st.q);
    }
}

/*
 * Garbage in: 3 % of samples get a NaN, +-inf or 1e300 in a random gyro or
 * accelerometer component, 0.5 % are all-NaN, some carry random flags, one
 * has ticks = UINT64_MAX (a corrupt timestamp). Nothing non-finite leaves,
 * q stays unit, and the orientation stays within 2 deg of the truth over 5 s
 * of look-around (each bad gyro axis is held at its last rate for one
 * sample: at <= 30 deg/s and <= 15 deg/s^2 the hold costs 1e-5 deg; the
 * time-stamp jump costs one 50 ms clamped step of extrapolation, 1.5 deg at
 * most at 30 deg/s; measured 1.07-1.19 deg, nearly all of it that step).
 */
static void test_garbage_inputs(void **state)
{
    (void)state;
    const double bad[] = {NAN, INFINITY, -INFINITY, 1e300, -1e300};
    for (unsigned m = 0; m < N_METHODS; m++) {
        synth s;
        synth_init(&s, SYNTH_LOOK_AROUND, 21, GYRO_NOISE, ACC_NOISE, quat_identity());
        synth_rng r = {777 + m};
        fusion_filter f;
        init_method(&f, all_methods[m]);
        double maxe = 0.0;
        for (int k = 0; k < 5000; k++) {
            quat truth = s.q;
            hmd_imu_sample smp;
            synth_next(&s, &smp);
            double u = synth_uniform(&r);
            if (k > 0 && u < 0.03) {
                double v = bad[(int)(synth_uniform(&r) * 5) % 5];
                int c = (int)(synth_uniform(&r) * 6) % 6;
                if (c < 3)
                    smp.gyro_rad_s[c] = v;
                else
                    smp.acc_m_s2[c - 3] = v;
            } else if (k > 0 && u < 0.035) {
                for (int i = 0; i < 3; i++)
                    smp.gyro_rad_s[i] = smp.acc_m_s2[i] = NAN;
            } else if (u < 0.04) {
                smp.flags = (uint32_t)(synth_uniform(&r) * 4294967295.0);
            }
            if (k == 2500)
                smp.ticks = UINT64_MAX;
            fusion_update(&f, &smp);
            check_state(&f.st);
            double e = quat_angle_between(truth, f.st.q);
            maxe = e > maxe ? e : maxe;
        }
        if (!(maxe < 2 * DEG))
            fail_msg("%s: max error %.3f deg", fusion_method_name(all_methods[m]), maxe / DEG);
    }
}

/*
 * A finite accelerometer reading beyond every range (FUSION_MAX_ACC_M_S2)
 * is garbage, not a gravity reference: flagged BAD_INPUT, and a still
 * headset's orientation does not move by more than the gyro noise
 * integrates over those samples (100 samples of 0.002 rad/s noise: ~1e-4
 * rad; bound 1e-3 rad). The ESKF's world-frame average would otherwise keep
 * a 1e300 for ever.
 */
static void test_accel_beyond_range(void **state)
{
    (void)state;
    for (unsigned m = 0; m < N_METHODS; m++) {
        synth s;
        synth_init(&s, SYNTH_STILL, 5, GYRO_NOISE, ACC_NOISE, quat_identity());
        fusion_filter f;
        init_method(&f, all_methods[m]);
        quat before = quat_identity();
        for (int k = 0; k < 3000; k++) {
            hmd_imu_sample smp;
            synth_next(&s, &smp);
            if (k == 2000)
                before = f.st.q;
            if (k >= 2000 && k < 2100)
                smp.acc_m_s2[k % 3] = (k & 1 ? -1.0 : 1.0) * (k < 2050 ? 1e300 : 3000.0);
            fusion_update(&f, &smp);
            check_state(&f.st);
            if (k >= 2000 && k < 2100)
                assert_true(f.st.flags & FUSION_FLAG_BAD_INPUT);
            if (k == 2099 && !(quat_angle_between(before, f.st.q) < 1e-3))
                fail_msg("%s: moved %.3g rad on out-of-range accelerometer samples",
                         fusion_method_name(all_methods[m]), quat_angle_between(before, f.st.q));
        }
        double t = synth_tilt_error(s.q, f.st.q);
        if (all_methods[m] != FUSION_GYRO && !(t < 0.1 * DEG))
            fail_msg("%s: tilt %.3f deg after out-of-range samples", fusion_method_name(all_methods[m]),
                     t / DEG);
    }
}

/* NULL and out-of-range arguments are harmless; zero config is the default. */
static void test_api_edges(void **state)
{
    (void)state;
    fusion_init(NULL, NULL);
    fusion_update(NULL, NULL);
    fusion_filter f;
    fusion_init(&f, NULL);
    assert_int_equal(f.cfg.method, FUSION_ESKF);
    fusion_update(&f, NULL);
    assert_false(fusion_get_state(&f)->flags & FUSION_FLAG_VALID);
    assert_true(synth_quat_ok(fusion_get_state(&f)->q));
    fusion_config c = {.method = (fusion_method)99, .max_dt_s = NAN, .gain = -1,
                       .gravity_m_s2 = INFINITY, .gyro_bias_seed_rad_s = {NAN, 1e9, 0}};
    fusion_init(&f, &c);
    assert_int_equal(f.cfg.method, FUSION_ESKF);
    assert_true(f.cfg.max_dt_s == FUSION_MAX_DT_S);
    assert_true(isfinite(f.bias[0]) && fabs(f.bias[1]) <= 0.2);
    assert_string_equal(fusion_method_name(FUSION_MAHONY), "mahony");
    assert_string_equal(fusion_method_name((fusion_method)-3), "?");
    /* A first sample without a usable accelerometer starts at the identity
     * without TILT; the first good one then sets the tilt. */
    hmd_imu_sample smp = {.ticks = 100, .acc_m_s2 = {NAN, 0, 0}};
    fusion_update(&f, &smp);
    assert_true(f.st.flags & FUSION_FLAG_VALID);
    assert_false(f.st.flags & FUSION_FLAG_TILT);
    smp = (hmd_imu_sample){.ticks = 48100, .acc_m_s2 = {9.80665, 0, 0}};
    fusion_update(&f, &smp);
    assert_true(f.st.flags & FUSION_FLAG_TILT);
    double up[3] = {0, 1, 0}, body_up[3];
    quat_rotate(quat_conj(f.st.q), up, body_up);
    assert_true(fabs(body_up[0] - 1.0) < 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_first_sample_sets_tilt),
        cmocka_unit_test(test_gyro_exact_constant_rate),
        cmocka_unit_test(test_gyro_drift_from_known_bias),
        cmocka_unit_test(test_bias_learned_when_still),
        cmocka_unit_test(test_accel_drift_at_rest_is_rest),
        cmocka_unit_test(test_still_jitter),
        cmocka_unit_test(test_moving_scenes),
        cmocka_unit_test(test_shake_start_with_lever_arm),
        cmocka_unit_test(test_gravity_alignment_from_wrong_tilt),
        cmocka_unit_test(test_saturation),
        cmocka_unit_test(test_eskf_tilt_gain_follows_rate),
        cmocka_unit_test(test_eskf_shared_covariance),
        cmocka_unit_test(test_eskf_motion_bias_while_turning),
        cmocka_unit_test(test_eskf_motion_bias_turned_frame),
        cmocka_unit_test(test_no_bias_learning_in_motion),
        cmocka_unit_test(test_dropped_samples),
        cmocka_unit_test(test_duplicates_and_backwards),
        cmocka_unit_test(test_garbage_inputs),
        cmocka_unit_test(test_accel_beyond_range),
        cmocka_unit_test(test_api_edges),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
