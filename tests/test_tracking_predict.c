/*
 * Tests of driver/tracking/predict*: each model on motions where its error
 * is known in closed form, the adaptive default on the synthetic scenes
 * end to end (fusion + prediction against the exact future truth), still
 * jitter, and garbage in. Bounds are derived in the comments.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "tracking/fusion.h"
#include "tracking/predict.h"
#include "tracking_synth.h"

#define DEG SYNTH_DEG
#define NSAMP 1200
#define MAXH 100 /* samples of horizon kept beyond the run */

static const predict_method all_predictors[] = {PREDICT_HOLD, PREDICT_CONST_VEL,
                                                PREDICT_CONST_ACC, PREDICT_SPEED_SCALED,
                                                PREDICT_DES, PREDICT_KALMAN, PREDICT_ADAPTIVE};
#define N_PRED (sizeof all_predictors / sizeof all_predictors[0])

/* Exact states of a scene (truth q, truth omega, alpha 0): the predictor
 * alone, without fusion error. truth[k] is the orientation at sample k. */
static quat truth[NSAMP + MAXH + 1];
static fusion_state states[NSAMP + MAXH + 1];

static void make_exact(synth_scene sc, double gyro_noise)
{
    synth s;
    synth_init(&s, sc, 1, gyro_noise, 0.0, quat_identity());
    for (int k = 0; k <= NSAMP + MAXH; k++) {
        truth[k] = s.q;
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        fusion_state *st = &states[k];
        memset(st, 0, sizeof *st);
        st->q = truth[k];
        memcpy(st->omega_rad_s, smp.gyro_rad_s, sizeof st->omega_rad_s);
        st->ticks = smp.ticks;
        st->flags = FUSION_FLAG_VALID | FUSION_FLAG_TILT;
    }
}

/* Max prediction error (rad) over samples [from, NSAMP) at horizon hk ms. */
static double max_error(predict_method m, int from, int hk)
{
    predictor p;
    predict_config c = {.method = m};
    predict_init(&p, &c);
    double maxe = 0.0;
    for (int k = 0; k < NSAMP; k++) {
        predict_update(&p, &states[k]);
        if (k < from)
            continue;
        quat q = predict_orientation(&p, hk * 1e-3);
        assert_true(synth_quat_ok(q));
        double e = quat_angle_between(q, truth[k + hk]);
        maxe = e > maxe ? e : maxe;
    }
    return maxe;
}

static void test_hold(void **state)
{
    (void)state;
    make_exact(SYNTH_TURN_300, 0.0);
    /* Hold at 20 ms on a 300 deg/s turn is wrong by exactly 6 deg. */
    double e = max_error(PREDICT_HOLD, 0, 20);
    assert_true(fabs(e - 6.0 * DEG) < 1e-9);
}

/* A constant rate: constant velocity, constant acceleration (the fit's slope
 * is 0 exactly), DES (exact on a linear trend once warmed up: 5 T = 50 ms
 * leaves e^-5 of the start transient; 300 ms leaves e^-30), the Kalman model
 * with alpha 0 and the adaptive default (slope 0 -> its CV term) are exact:
 * 1e-9 rad covers rounding. */
static void test_exact_on_constant_rate(void **state)
{
    (void)state;
    make_exact(SYNTH_TURN_300, 0.0);
    const predict_method exact[] = {PREDICT_CONST_VEL, PREDICT_CONST_ACC, PREDICT_SPEED_SCALED,
                                    PREDICT_DES, PREDICT_KALMAN, PREDICT_ADAPTIVE};
    const int hs[] = {0, 10, 20, 50, 100};
    for (unsigned m = 0; m < sizeof exact / sizeof exact[0]; m++)
        for (unsigned h = 0; h < sizeof hs / sizeof hs[0]; h++) {
            double e = max_error(exact[m], 300, hs[h]);
            if (!(e < 1e-9))
                fail_msg("%s at %d ms: %.3g rad", predict_method_name(exact[m]), hs[h], e);
        }
}

/* Constant angular acceleration 10 rad/s^2 about a fixed axis: the fit's
 * line through exact rates is exact, so constant acceleration is exact
 * (1e-9). Constant velocity misses by alpha h^2 / 2 exactly (0.002 rad at
 * 20 ms: checked to 1e-9, so the scene has teeth). The adaptive default
 * damps alpha with tau = 40 ms: it misses by
 *   alpha (h^2/2 - tau (h - tau (1 - exp(-h/tau))))
 * (~ alpha h^3 / (6 tau): 3.1e-4 rad at 20 ms), checked to 1e-7: its 3-sigma
 * shrink sees the fit's sigma_alpha, whose floor on exact data is rounding:
 * RSS as a difference of running sums is ~1e-15 instead of 0, and over the
 * 6 ms window (Sxx = 2.8e-5 s^2) that is sigma ~1e-5 rad/s^2, times
 * 3 k(50 ms) = 2.6e-3 s^2: a few 1e-8 rad (measured 2.2e-8). */
static void test_const_acc_exact_on_constant_acceleration(void **state)
{
    (void)state;
    make_exact(SYNTH_CONST_ACC, 0.0);
    const int hs[] = {10, 20, 50};
    for (unsigned i = 0; i < 3; i++) {
        double h = hs[i] * 1e-3, tau = 0.04;
        assert_true(max_error(PREDICT_CONST_ACC, 100, hs[i]) < 1e-9);
        /* The error is the same at every k (fixed axis, constant alpha). */
        double cv = max_error(PREDICT_CONST_VEL, 100, hs[i]);
        assert_true(fabs(cv - 10.0 * h * h / 2) < 1e-9);
        double ad = max_error(PREDICT_ADAPTIVE, 100, hs[i]);
        double expect = 10.0 * (h * h / 2 - tau * (h - tau * (1 - exp(-h / tau))));
        if (!(fabs(ad - expect) < 1e-7))
            fail_msg("adaptive %.3g rad, expected %.3g (diff %.3g)", ad, expect, ad - expect);
        assert_true(ad < cv);
    }
}

/* A fit window longer than the ring (50 ms at 1 kHz: the 32 samples of
 * PREDICT_HISTORY are the window): each new sample overwrites the window's
 * tail, which must leave the running sums with its own values. Checked
 * against the least-squares line through the last 32 exact rates computed
 * here directly (two passes, centred): theta(20 ms) = c h + alpha h^2 / 2
 * agrees to rounding (measured 6e-16 rad; bound 1e-9) on the 4 Hz shake,
 * whose alpha keeps changing. Taking the new sample's values for the
 * tail's (the slot already overwritten), as an earlier form did, leaves
 * stale rates in the sums until the next rebase: off by 0.14 rad. */
static void test_const_acc_window_fills_ring(void **state)
{
    (void)state;
    make_exact(SYNTH_SHAKE_4HZ, 0.0);
    predictor p;
    predict_init(&p, &(predict_config){.method = PREDICT_CONST_ACC, .fit_window_s = 0.05});
    const double h = 0.02;
    double worst = 0.0;
    for (int k = 0; k < NSAMP; k++) {
        predict_update(&p, &states[k]);
        if (k < 100)
            continue;
        double tm = 0.0, wm[3] = {0, 0, 0};
        for (int j = k - 31; j <= k; j++) {
            tm += (double)(int64_t)(states[j].ticks - states[k].ticks) / 48e6 / 32.0;
            for (int i = 0; i < 3; i++)
                wm[i] += states[j].omega_rad_s[i] / 32.0;
        }
        double sxx = 0.0, sxy[3] = {0, 0, 0};
        for (int j = k - 31; j <= k; j++) {
            double dt = (double)(int64_t)(states[j].ticks - states[k].ticks) / 48e6 - tm;
            sxx += dt * dt;
            for (int i = 0; i < 3; i++)
                sxy[i] += dt * (states[j].omega_rad_s[i] - wm[i]);
        }
        double th[3];
        predict_rotation(&p, h, th);
        for (int i = 0; i < 3; i++) {
            double a = sxy[i] / sxx, c = wm[i] - a * tm;
            double e = fabs(th[i] - (c * h + 0.5 * a * h * h));
            worst = e > worst ? e : worst;
        }
    }
    print_message("const-acc, 50 ms window: %.3g rad from the direct fit\n", worst);
    if (!(worst < 1e-9))
        fail_msg("const-acc with a 50 ms window: %.3g rad from the direct fit at 20 ms", worst);
}

/* Still, gyro noise 0.002 rad/s per axis: constant velocity extrapolates the
 * noise, jitter = |noise| h = 0.002 sqrt(3) 0.02 = 6.9e-5 rad rms at 20 ms.
 * Speed-scaled and adaptive see |omega| ~ 0.0035 (and the fitted c ~ 0.002),
 * below speed_low = 0.01 rad/s, so they hold: their jitter must be under a
 * fifth of constant velocity's (measured: 0 for speed-scaled, ~0 for adaptive). */
static double still_jitter(predict_method m)
{
    make_exact(SYNTH_STILL, 0.002);
    predictor p;
    predict_config c = {.method = m};
    predict_init(&p, &c);
    double ss = 0.0;
    int n = 0;
    for (int k = 0; k < NSAMP; k++) {
        predict_update(&p, &states[k]);
        if (k < 100)
            continue;
        double e = quat_angle_between(predict_orientation(&p, 0.02), states[k].q);
        ss += e * e;
        n++;
    }
    return sqrt(ss / n);
}

static void test_still_jitter(void **state)
{
    (void)state;
    double cv = still_jitter(PREDICT_CONST_VEL);
    assert_true(cv > 4e-5 && cv < 1e-4); /* the derivation above: 6.9e-5 */
    assert_true(still_jitter(PREDICT_SPEED_SCALED) < 0.2 * cv);
    assert_true(still_jitter(PREDICT_ADAPTIVE) < 0.2 * cv);
    assert_true(still_jitter(PREDICT_HOLD) == 0.0);
}

/* Speed-scaled: 0 below speed_low, the full horizon above speed_high,
 * monotonic between. */
static void test_speed_scaled_ramp(void **state)
{
    (void)state;
    double prev = -1.0;
    for (double w = 0.0; w <= 0.1; w += 0.005) {
        predictor p;
        predict_config c = {.method = PREDICT_SPEED_SCALED};
        predict_init(&p, &c);
        fusion_state st = {.q = {1, 0, 0, 0}, .omega_rad_s = {0, w, 0}, .ticks = 48000,
                           .flags = FUSION_FLAG_VALID};
        predict_update(&p, &st);
        double th[3];
        predict_rotation(&p, 0.1, th);
        double frac = w > 0 ? th[1] / (w * 0.1) : 0.0;
        if (w <= 0.01)
            assert_true(frac == 0.0);
        if (w >= 0.05)
            assert_true(fabs(frac - 1.0) < 1e-12);
        assert_true(frac >= prev);
        prev = frac;
    }
}

/* Kalman prediction from the ESKF's own state on a noise-free constant
 * acceleration: it uses the alpha state, so it beats constant velocity; on a
 * constant rate it is constant velocity (alpha -> 0). */
static void test_kalman_from_eskf(void **state)
{
    (void)state;
    const synth_scene scenes[] = {SYNTH_CONST_ACC, SYNTH_TURN_300};
    for (int sc = 0; sc < 2; sc++) {
        synth s;
        synth_init(&s, scenes[sc], 1, 0.0, 0.0, quat_identity());
        fusion_config fc = {.method = FUSION_ESKF};
        fusion_filter f;
        fusion_init(&f, &fc);
        predictor pk, pv;
        predict_init(&pk, &(predict_config){.method = PREDICT_KALMAN});
        predict_init(&pv, &(predict_config){.method = PREDICT_CONST_VEL});
        for (int k = 0; k <= 1020; k++) {
            truth[k] = s.q;
            hmd_imu_sample smp;
            synth_next(&s, &smp);
            if (k > 1000)
                continue;
            fusion_update(&f, &smp);
            predict_update(&pk, &f.st);
            predict_update(&pv, &f.st);
        }
        /* The predicted turn over the horizon against the true one (as
         * the bench scores synthetic scenes): the fusion's own error at t
         * (its integration rule's, on these point-sampled rates) is not
         * the predictor's. */
        quat tt = quat_mul(quat_conj(truth[1000]), truth[1020]);
        double ek = quat_angle_between(quat_mul(quat_conj(f.st.q), predict_orientation(&pk, 0.02)), tt);
        double ev = quat_angle_between(quat_mul(quat_conj(f.st.q), predict_orientation(&pv, 0.02)), tt);
        if (sc == 0) {
            /* CV misses alpha h^2/2 = 0.002 rad; Kalman must recover most. */
            assert_true(ev > 0.0015);
            assert_true(ek < 0.3 * ev);
        } else {
            assert_true(fabs(ek - ev) < 1e-6);
        }
    }
}

/*
 * End to end on the noisy scenes: default fusion (ESKF) then each
 * predictor at 20 ms, against the exact truth at t + 20 ms. Error is split
 * into what fusion already had at t (measured here, not bounded: fusion's
 * own tests bound it) and what prediction adds. Bounds on the added part,
 * 20 ms, after 0.5 s:
 *   look-around (<= 0.54 rad/s, <= 0.8 rad/s^2): CV adds <= alpha h^2/2 =
 *     1.6e-4 rad plus noise 0.002*sqrt(3)*0.02 * 4 sigma = 2.8e-4: 0.03 deg.
 *   turn 300: the rate is constant; noise only: 0.03 deg.
 *   4 Hz shake (yaw 4.39 rad/s, 110 rad/s^2 peak; nod 0.99 rad/s, 19 rad/s^2):
 *     CV adds up to |alpha| h^2 / 2 = 0.022 rad = 1.28 deg (measured 1.27).
 *     The adaptive default follows alpha, and misses by (worst case, the
 *     terms do not peak together): the fit's slope is the mean over its
 *     6 ms window, 3 ms old: 110 rad/s^2 * 2 pi 4 Hz * 0.003 s * h^2/2 =
 *     0.10 deg; the 40 ms damping keeps 85 % of alpha h^2/2: 0.19 deg; the
 *     jerk it ignores, 2770 rad/s^3 h^3/6: 0.21 deg. Sum 0.50 deg, so the
 *     bound is half of CV's (0.64 deg; measured 0.39).
 */
static void test_end_to_end_scenes(void **state)
{
    (void)state;
    const synth_scene scenes[] = {SYNTH_LOOK_AROUND, SYNTH_TURN_300, SYNTH_SHAKE_4HZ};
    const char *names[] = {"look-around", "turn-300", "shake-4hz"};
    for (int sc = 0; sc < 3; sc++) {
        double worst[PREDICT_METHOD_COUNT] = {0};
        for (unsigned m = 0; m < N_PRED; m++) {
            synth s;
            synth_init(&s, scenes[sc], 40 + sc, 0.002, 0.02, quat_identity());
            fusion_filter f;
            fusion_init(&f, NULL);
            predictor p;
            predict_init(&p, &(predict_config){.method = all_predictors[m]});
            static quat pred[NSAMP + MAXH + 1];
            static quat fused[NSAMP + MAXH + 1];
            for (int k = 0; k <= NSAMP + 20; k++) {
                truth[k] = s.q;
                hmd_imu_sample smp;
                synth_next(&s, &smp);
                fusion_update(&f, &smp);
                predict_update(&p, &f.st);
                fused[k] = f.st.q;
                pred[k] = predict_orientation(&p, 0.02);
            }
            for (int k = 500; k < NSAMP; k++) {
                /* Added by prediction: compare against where fusion will be,
                 * corrected by fusion's error then, i.e. the error of pred
                 * against truth minus the error fusion has at t + h. */
                double e = quat_angle_between(pred[k], truth[k + 20]) -
                           quat_angle_between(fused[k + 20], truth[k + 20]);
                worst[all_predictors[m]] = e > worst[all_predictors[m]] ? e : worst[all_predictors[m]];
            }
        }
        double cv = worst[PREDICT_CONST_VEL], ad = worst[PREDICT_ADAPTIVE];
        print_message("%-12s 20 ms added error, deg: hold %.4f cv %.4f ca %.4f speed %.4f des "
                      "%.4f kalman %.4f adaptive %.4f\n",
                      names[sc], worst[PREDICT_HOLD] / DEG, cv / DEG,
                      worst[PREDICT_CONST_ACC] / DEG, worst[PREDICT_SPEED_SCALED] / DEG,
                      worst[PREDICT_DES] / DEG, worst[PREDICT_KALMAN] / DEG, ad / DEG);
        if (sc < 2) {
            assert_true(cv < 0.03 * DEG);
            assert_true(ad < 0.03 * DEG);
        } else {
            assert_true(cv > 0.8 * DEG); /* the scene needs acceleration */
            assert_true(ad < 0.5 * cv);
        }
    }
}

/*
 * Through saturation: the 700 deg/s yank read by a +-500 deg/s gyro, default
 * fusion and every predictor at 20 ms. Nothing non-finite, unit quaternions,
 * and bounded excess over fusion's own error at t + 20 ms:
 *   - the model term: the yank's peak acceleration is 700 deg/s * 2 pi /
 *     0.6 s = 128 rad/s^2, so ignoring it costs at most 128 h^2/2 = 1.5 deg;
 *   - the rate nobody measured: while clipped, fusion's rate is an
 *     extrapolation (the ESKF peaks at ~770 deg/s against the true 700, and
 *     lags when the truth falls back to 500): up to ~300 deg/s wrong, and
 *     the prediction carries that over h: 6 deg;
 *   - fusion's own error at t, which the clip's fill removes once the clip
 *     is over (fusion_clip.h; up to 4 deg on this yank, test_tracking_clip):
 *     in a prediction made before the fill, no longer in fusion's error at
 *     t + h.
 * So 10 deg; constant acceleration also fits its slope across the clip's
 * corner, 12 deg; hold misses the motion itself (700 deg/s * 20 ms = 14 deg)
 * and DES's extrapolation factor 2 + h/T = 4 overshoots a yank: 20 deg.
 * Measured: hold 13.9, CV 8.2, CA 8.3, speed-scaled 8.2, DES 8.4, Kalman 8.2,
 * adaptive 8.3 deg (the largest just before the second clip's fill).
 */
static void test_through_saturation(void **state)
{
    (void)state;
    for (unsigned m = 0; m < N_PRED; m++) {
        synth s;
        synth_init(&s, SYNTH_YANK_700, 5, 0.002, 0.02, quat_identity());
        s.gyro_range_rad_s = 500 * DEG;
        fusion_filter f;
        fusion_init(&f, NULL);
        predictor p;
        predict_init(&p, &(predict_config){.method = all_predictors[m]});
        static quat pred[1621], fused[1621], tr[1621];
        for (int k = 0; k < 1620; k++) {
            tr[k] = s.q;
            hmd_imu_sample smp;
            synth_next(&s, &smp);
            fusion_update(&f, &smp);
            predict_update(&p, &f.st);
            fused[k] = f.st.q;
            pred[k] = predict_orientation(&p, 0.02);
            assert_true(synth_quat_ok(pred[k]));
        }
        double worst = 0.0;
        for (int k = 0; k < 1600; k++) {
            double e = quat_angle_between(pred[k], tr[k + 20]) -
                       quat_angle_between(fused[k + 20], tr[k + 20]);
            worst = e > worst ? e : worst;
        }
        double bound = (all_predictors[m] == PREDICT_HOLD || all_predictors[m] == PREDICT_DES)
                           ? 20 * DEG
                           : (all_predictors[m] == PREDICT_CONST_ACC ? 12 * DEG : 10 * DEG);
        print_message("yank, 20 ms, %-12s %.3f deg beyond fusion's error\n",
                      predict_method_name(all_predictors[m]), worst / DEG);
        if (!(worst < bound))
            fail_msg("%s: %.3f deg beyond fusion's error", predict_method_name(all_predictors[m]),
                     worst / DEG);
    }
}

/* A clip's end: 20 states flagged SATURATED whose rate is the filter's
 * extrapolation (10 -> 11.9 rad/s), then a measured 8.7 rad/s. The fit
 * starts again there: const-acc predicts from the newest rate alone (c h,
 * no slope) until 3 measured samples are in. A line through both sides
 * (the earlier form) misses by 0.015 rad at 20 ms. */
static void test_fit_restarts_at_clip_end(void **state)
{
    (void)state;
    predictor p;
    predict_init(&p, &(predict_config){.method = PREDICT_CONST_ACC});
    fusion_state st = {.q = {1, 0, 0, 0}, .ticks = 48000};
    for (int k = 0; k < 21; k++) {
        st.ticks += 48000;
        st.omega_rad_s[0] = k < 20 ? 10.0 + 0.1 * k : 8.7;
        st.flags = FUSION_FLAG_VALID | (k < 20 ? FUSION_FLAG_SATURATED | FUSION_FLAG_DEGRADED
                                               : FUSION_FLAG_DEGRADED);
        predict_update(&p, &st);
    }
    double th[3];
    predict_rotation(&p, 0.02, th);
    if (!(fabs(th[0] - 8.7 * 0.02) < 1e-12 && th[1] == 0.0 && th[2] == 0.0))
        fail_msg("after the clip: %.6g rad, want %.6g (the newest rate only)", th[0], 8.7 * 0.02);
}

/* Garbage in, finite out: NaN/inf state fields, NaN/inf/negative/huge
 * horizons, states before any valid one, stale and far-backwards ticks. */
static void test_garbage(void **state)
{
    (void)state;
    for (unsigned m = 0; m < N_PRED; m++) {
        predictor p;
        predict_init(&p, &(predict_config){.method = all_predictors[m]});
        assert_true(predict_orientation(&p, 0.02).w == 1.0); /* nothing yet */
        fusion_state st = {.q = {NAN, 0, 0, 0}, .omega_rad_s = {NAN, INFINITY, 1},
                           .alpha_rad_s2 = {-INFINITY, 0, NAN}, .ticks = 100000000,
                           .flags = FUSION_FLAG_VALID};
        for (int k = 0; k < 50; k++) {
            st.ticks += 48000;
            st.omega_rad_s[2] = k % 3 ? 1.0 : NAN;
            predict_update(&p, &st);
        }
        const double hs[] = {NAN, INFINITY, -INFINITY, -1.0, 0.0, 0.02, 1e300};
        for (unsigned h = 0; h < sizeof hs / sizeof hs[0]; h++) {
            assert_true(synth_quat_ok(predict_orientation(&p, hs[h])));
            double th[3];
            predict_rotation(&p, hs[h], th);
            assert_true(isfinite(th[0]) && isfinite(th[1]) && isfinite(th[2]));
        }
        /* Far backwards (a re-anchored clock) starts over instead of
         * ignoring everything from then on. */
        fusion_state back = {.q = {1, 0, 0, 0}, .omega_rad_s = {0, 1, 0}, .ticks = 1000,
                             .flags = FUSION_FLAG_VALID};
        predict_update(&p, &back);
        assert_true(p.last.ticks == 1000);
        /* Near backwards is a stale repeat: ignored. */
        back.ticks = 2000;
        predict_update(&p, &back);
        back.ticks = 1500;
        predict_update(&p, &back);
        assert_true(p.last.ticks == 2000);
        /* SKIPPED and invalid states are ignored. */
        back.ticks = 3000;
        back.flags |= FUSION_FLAG_SKIPPED;
        predict_update(&p, &back);
        assert_true(p.last.ticks == 2000);
    }
    predict_init(NULL, NULL);
    predict_update(NULL, NULL);
    assert_true(predict_orientation(NULL, 0.02).w == 1.0);
    predictor p;
    predict_init(&p, &(predict_config){.method = (predict_method)42, .speed_low_rad_s = NAN,
                                       .des_tau_s = -1});
    assert_int_equal(p.cfg.method, PREDICT_ADAPTIVE);
    assert_true(p.cfg.speed_high_rad_s > p.cfg.speed_low_rad_s);
    assert_string_equal(predict_method_name(PREDICT_DES), "des");
    assert_string_equal(predict_method_name((predict_method)99), "?");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hold),
        cmocka_unit_test(test_exact_on_constant_rate),
        cmocka_unit_test(test_const_acc_exact_on_constant_acceleration),
        cmocka_unit_test(test_const_acc_window_fills_ring),
        cmocka_unit_test(test_still_jitter),
        cmocka_unit_test(test_speed_scaled_ramp),
        cmocka_unit_test(test_kalman_from_eskf),
        cmocka_unit_test(test_end_to_end_scenes),
        cmocka_unit_test(test_through_saturation),
        cmocka_unit_test(test_fit_restarts_at_clip_end),
        cmocka_unit_test(test_garbage),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
