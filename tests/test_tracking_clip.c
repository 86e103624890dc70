/*
 * Tests of the fusion's clips and rest (driver/tracking/fusion_clip.h,
 * fusion.h `still`, fusion_eskf.h `Clips`) against synthetic truth: the
 * clip fill's area, an accelerometer clipping at 4 g, the gyro's fill and
 * a yank past the gyro's range, the tilt's return after a gyro clip, the bias at rest, and slow steady turns that must not
 * pass for rest. Bounds are derived in the comments; "measured" numbers
 * are what the code gave when they were set, for scale.
 *
 * Noise: gyro 0.002 rad/s and accel 0.02 m/s^2 per sample at 1 kHz, as in
 * test_tracking_fusion.c.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include <cmocka.h>

#include "incl_eval.h"
#include "tracking/fusion.h"
#include "tracking/fusion_clip.h"
#include "tracking_synth.h"

#define DEG SYNTH_DEG
#define ACC_RANGE (4.0 * SYNTH_G)

/* ---- fusion_clip ------------------------------------------------------ */

/* A peak x(t) = c + h - s (t - t0)^2 clipped at c, sampled at rate hz: the
 * area the fill returns (u = dt, so sum e dt) against what the clipped
 * samples lost, sum (x(t_k) - c) dt. A cubic through the edges with their
 * one-interval slopes is exact for a parabola up to those slopes' error,
 * one interval's curvature (s dt), and the edges' position between
 * samples: 15 % at 286 Hz over a 40 ms clip (11 samples) covers it.
 * Measured: 0.3 % at 1 kHz, 9.6 % at 286 Hz. */
static double clip_fill_area(double hz, double h, double sl, double *truth)
{
    fusion_clip c;
    fusion_clip_init(&c);
    const double lvl = 8.7, dt = 1.0 / hz, t0 = 0.2;
    double got = 0.0;
    *truth = 0.0;
    for (int k = 0; k < (int)(0.4 * hz); k++) {
        double t = k * dt, x = lvl + h - sl * (t - t0) * (t - t0);
        int clipped = x >= lvl;
        if (clipped)
            *truth += (x - lvl) * dt;
        double u[3] = {dt, 0.0, 0.0}, out[3];
        if (fusion_clip_step(&c, clipped ? lvl : x, dt, clipped, u, out))
            got = out[0];
    }
    return got;
}

static void test_clip_fill_area(void **state)
{
    (void)state;
    const double rates[] = {1000.0, 285.714};
    for (int i = 0; i < 2; i++) {
        double truth, got = clip_fill_area(rates[i], 1.0, 2500.0, &truth); /* 40 ms clip */
        if (!(fabs(got - truth) < 0.15 * truth))
            fail_msg("%.0f Hz: fill %.6f, true area %.6f", rates[i], got, truth);
    }
}

/* What the fill must refuse: a clip with no reading before it, and edges
 * whose cubic stays below the level (its excess would have the wrong
 * sign). */
static void test_clip_fill_rejects(void **state)
{
    (void)state;
    double u[3] = {0.001, 0, 0}, out[3] = {1, 1, 1};
    fusion_clip c;
    fusion_clip_init(&c);
    assert_int_equal(fusion_clip_step(&c, 8.7, 0.001, 1, u, out), 0); /* clipped from the start */
    assert_int_equal(fusion_clip_step(&c, 8.0, 0.001, 0, u, out), 0);
    assert_int_equal(fusion_clip_step(&c, 7.0, 0.001, 0, u, out), 1);
    assert_true(out[0] == 0.0 && out[1] == 0.0 && out[2] == 0.0);
    /* Entering falling and leaving rising: a dip, not a peak. */
    fusion_clip_init(&c);
    const double x[] = {8.0, 7.0, 8.7, 8.7, 7.0, 8.0};
    int ret = 0;
    for (int k = 0; k < 6; k++)
        ret |= fusion_clip_step(&c, x[k], 0.001, k == 2 || k == 3, u, out);
    assert_int_equal(ret, 1);
    assert_true(out[0] == 0.0);
}

/* The gyro's fill (fusion_clip_gyro): a rate peak w(t) = c + h - s (t -
 * t0)^2 about the headset's y axis, clipped at c, with the headset turned
 * 90 deg about x (its y axis is world z there). The caller's rate and slope
 * before the clip are exact here. While clipped, the rate integrated is at
 * least the level, and above it (the entry slope points outwards); the
 * corrections summed over the run, plus what the extrapolation put in,
 * give the rotation the clip hid, sum (w(t_k) - c) dt, along world z. Bound
 * as for the accelerometer's fill above: 15 % at 286 Hz (the exit slope is
 * taken at its interval's middle, exact for a parabola, so what is left is
 * the edges' position between samples). Measured: 0.05 % at 1 kHz, 0.5 %
 * at 286 Hz. */
static void gyro_fill(double hz, double *got, double *truth, double *off_axis, int *below)
{
    fusion_clip_gyro g;
    fusion_clip_gyro_init(&g);
    const double lvl = 8.7, h = 1.0, sl = 2500.0, dt = 1.0 / hz, t0 = 0.2, tau = 0.04;
    const quat q = {cos(M_PI / 4), sin(M_PI / 4), 0.0, 0.0};
    double put[3] = {0.0, 0.0, 0.0}, sum[3] = {0.0, 0.0, 0.0};
    *truth = 0.0;
    *below = 0;
    for (int k = 1; k < (int)(0.4 * hz); k++) {
        double t = k * dt, w = lvl + h - sl * (t - t0) * (t - t0);
        double tp = t - dt, wp = lvl + h - sl * (tp - t0) * (tp - t0);
        unsigned clipped = w >= lvl ? 2u : 0u;
        if (clipped)
            *truth += (w - lvl) * dt;
        if (!clipped && !g.open)
            continue;
        double x[3] = {0.0, clipped ? lvl : w, 0.0}, y0[3] = {0.0, wp, 0.0};
        double m0[3] = {0.0, -2.0 * sl * (tp - t0), 0.0}, rate[3] = {0.0, 0.0, 0.0}, corr[3];
        double unsure = 0.0;
        fusion_clip_gyro_step(&g, x, clipped, q, y0, m0, tau, dt, rate, corr, &unsure);
        assert_true(unsure == 0.0);
        if (clipped) {
            *below |= rate[1] < lvl;
            put[2] += (rate[1] - lvl) * dt; /* headset y is world z */
        }
        for (int j = 0; j < 3; j++)
            sum[j] += corr[j];
    }
    *got = put[2] + sum[2];
    *off_axis = fabs(sum[0]) + fabs(sum[1]);
    assert_true(put[2] > 0.0); /* the extrapolation went beyond the level */
}

static void test_gyro_fill(void **state)
{
    (void)state;
    const double rates[] = {1000.0, 285.714};
    for (int i = 0; i < 2; i++) {
        double got, truth, off;
        int below;
        gyro_fill(rates[i], &got, &truth, &off, &below);
        assert_false(below);
        if (!(fabs(got - truth) < 0.15 * truth) || !(off < 1e-9))
            fail_msg("%.0f Hz: filled %.6f rad, hidden %.6f rad, %.2g off the axis", rates[i], got,
                     truth, off);
    }
}

/* Fills the curve refuses: edges below the level with slopes away from it
 * (the cubic through them never reaches the level: its excess has the
 * wrong sign), and a clip with no rate before it (y0 not finite: the axis
 * was never measured). The level is held (no slope outwards, nothing to take back),
 * no correction, and the clip's duration is reported as unsure. */
static void gyro_rejected(double y0_before, double m0_before)
{
    fusion_clip_gyro g;
    fusion_clip_gyro_init(&g);
    const double x[] = {8.7, 8.7, 7.0, 6.0}, dt = 0.001;
    const quat q = quat_identity();
    double corr_sum = 0.0, unsure = 0.0;
    unsigned closed = 0;
    for (int k = 0; k < 4; k++) {
        double r[3] = {x[k], 0.0, 0.0}, y0[3] = {y0_before, 0.0, 0.0}, m0[3] = {m0_before, 0.0, 0.0};
        double rate[3] = {0.0, 0.0, 0.0}, corr[3];
        closed |= fusion_clip_gyro_step(&g, r, k < 2 ? 1u : 0u, q, y0, m0, 0.04, dt, rate, corr,
                                        &unsure);
        if (k < 2)
            assert_true(rate[0] == 8.7);
        corr_sum += fabs(corr[0]) + fabs(corr[1]) + fabs(corr[2]);
    }
    assert_int_equal(closed, 1);
    assert_int_equal(g.open, 0);
    assert_true(corr_sum == 0.0);
    assert_true(fabs(unsure - 0.003) < 1e-12); /* two clipped intervals and the one after */
}

static void test_gyro_fill_rejected(void **state)
{
    (void)state;
    gyro_rejected(8.0, -1000.0);
    gyro_rejected(NAN, NAN);
}

/* ---- a headset on a synthetic motion ----------------------------------- */

typedef struct gen {
    synth_rng rng;
    quat q;         /* truth */
    long k;
    double bias[3]; /* true gyro bias */
    double acc_range; /* m/s^2 */
    double gyro_range; /* rad/s; 0: none */
} gen;

/* One 1 kHz sample at body rate w, with linear acceleration lin (headset
 * frame) added, the accelerometer clipped and flagged at +-4 g; then the
 * truth advances by w dt. */
static void gen_next(gen *g, const double w[3], const double lin[3], hmd_imu_sample *out)
{
    memset(out, 0, sizeof *out);
    out->ticks = 1000000 + (uint64_t)g->k * SYNTH_TICKS_PER_SAMPLE;
    double up[3] = {0.0, SYNTH_G, 0.0}, a[3];
    quat_rotate(quat_conj(g->q), up, a);
    for (int i = 0; i < 3; i++) {
        out->gyro_rad_s[i] = w[i] + g->bias[i] + 0.002 * synth_gauss(&g->rng);
        if (g->gyro_range > 0.0 && fabs(out->gyro_rad_s[i]) >= g->gyro_range) {
            out->gyro_rad_s[i] = out->gyro_rad_s[i] > 0 ? g->gyro_range : -g->gyro_range;
            out->flags |= HMD_SAMPLE_GYRO_SATURATED_X << i;
        }
        double v = a[i] + (lin ? lin[i] : 0.0) + 0.02 * synth_gauss(&g->rng);
        if (fabs(v) >= g->acc_range) {
            v = v > 0 ? g->acc_range : -g->acc_range;
            out->flags |= HMD_SAMPLE_ACC_SATURATED_X << i;
        }
        out->acc_m_s2[i] = v;
    }
    double rv[3] = {w[0] * SYNTH_DT_S, w[1] * SYNTH_DT_S, w[2] * SYNTH_DT_S};
    g->q = quat_normalize(quat_mul(g->q, quat_exp(rv)));
    g->k++;
}

static void gen_init(gen *g, uint64_t seed, quat q0)
{
    memset(g, 0, sizeof *g);
    g->rng.s = seed * 0x9E3779B97F4A7C15ull + 1;
    g->q = q0;
    g->acc_range = ACC_RANGE;
}

/* A headset rolled 20 deg, still for 2 s, then shaken along its x axis at
 * 2 Hz with 45 m/s^2 peak: with gravity's 3.4 m/s^2 on x the accelerometer
 * clips at +4 g on one side (~60 ms a cycle) and not on the other, so the
 * clipped reading has a mean the motion does not (the shake's own is 0).
 * Over 4-10 s the default filter's tilt stays within 0.2 deg RMS of what
 * it is when nothing clips (the shake's onset at 2 s costs that much
 * already) and under a quarter of what the same readings give with the
 * clip flags removed (taken at the clip level: the excess lost).
 * Measured: 0.71 deg with the fill, 0.78 unclipped, 3.95 without. */
static double shake_clip_tilt(int flags)
{
    gen g;
    gen_init(&g, 5, (quat){cos(10 * DEG), 0, 0, sin(10 * DEG)});
    if (flags < 0)
        g.acc_range = 1e9;
    fusion_filter f;
    fusion_init(&f, NULL);
    double ss = 0.0;
    int n = 0;
    for (int k = 0; k < 10000; k++) {
        double t = k * SYNTH_DT_S, w[3] = {0, 0, 0};
        double lin[3] = {t < 2.0 ? 0.0 : 45.0 * sin(2.0 * M_PI * 2.0 * (t - 2.0)), 0.0, 0.0};
        hmd_imu_sample s;
        gen_next(&g, w, lin, &s);
        quat truth = g.q;
        if (!flags)
            s.flags = 0;
        fusion_update(&f, &s);
        if (k >= 4000) {
            double e = synth_tilt_error(truth, f.st.q);
            ss += e * e;
            n++;
        }
    }
    return sqrt(ss / n);
}

static void test_accel_clip_filled(void **state)
{
    (void)state;
    double ours = shake_clip_tilt(1), lost = shake_clip_tilt(0), free = shake_clip_tilt(-1);
    if (!(ours < free + 0.2 * DEG) || !(ours < 0.25 * lost))
        fail_msg("tilt %.3f deg RMS with the fill, %.3f deg without, %.3f unclipped", ours / DEG,
                 lost / DEG, free / DEG);
}

/* The synthetic 700 deg/s yank read by a 500 deg/s gyro (tracking_synth.h,
 * pitch up 0.5-0.8 s and down 0.8-1.1 s, each clipped for ~148 ms that
 * hide 19.5 deg beyond the range). Holding the reading loses all of it
 * until the accelerometer brings it back (19.3 deg worst, 13.8 deg still
 * 5-300 ms after a clip). The default filter extrapolates during the clip
 * and fills it once it is over (fusion_clip.h):
 *   - worst error over the run under 5 deg: the extrapolation's plateau,
 *     500 + 5130 deg/s^2 (the slope at entry) x 0.04 s = 705 deg/s, against
 *     the true rise to 700 and return to 500, overshoots by ~2.8 deg at the
 *     clip's end, plus the error before the clip;
 *   - from 5 to 300 ms after each clip's end under 1.5 deg: the cubic
 *     through the edges with their slopes is nearly a parabola here (peak
 *     ~m0 T / 4 = 690 deg/s against the sine's 700), area 18.5 of 19.5 deg.
 * Measured: 3.66 deg worst, 0.78 deg after. */
static void yank_start(synth *s, fusion_filter *f)
{
    synth_init(s, SYNTH_YANK_700, 7, 0.002, 0.02, quat_identity());
    s->gyro_range_rad_s = 500 * DEG;
    fusion_init(f, NULL);
}

static void test_yank_clip_filled(void **state)
{
    (void)state;
    synth s;
    fusion_filter f;
    yank_start(&s, &f);
    double worst = 0.0, after = 0.0;
    int last_clip = -1, clips = 0;
    for (int k = 0; k < 2000; k++) {
        quat truth = s.q;
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        if (smp.flags & HMD_SAMPLE_ANY_SATURATED) {
            clips += last_clip != k - 1;
            last_clip = k;
        }
        fusion_update(&f, &smp);
        double e = quat_angle_between(truth, f.st.q);
        worst = e > worst ? e : worst;
        if (last_clip >= 0 && k - last_clip >= 5 && k - last_clip <= 300)
            after = e > after ? e : after;
    }
    assert_int_equal(clips, 2);
    if (!(worst < 5.0 * DEG) || !(after < 1.5 * DEG))
        fail_msg("worst error %.3f deg, %.3f deg 5-300 ms after a clip", worst / DEG, after / DEG);
}

/* The same yank: once the headset is still, the accelerometer must take
 * whatever tilt is left back at once:
 * 0.25 s after the first STILL flag the tilt is within 0.3 deg, 1 s after
 * within 0.05 deg (the settled filter's noise: 0.02/9.8 rad per sample
 * averaged, ~0.01 deg). Measured: 0.23 deg at the flag, 0.11 at +0.25 s,
 * 0.012 at +1 s (holding the clipped reading, without the fill: 0.97,
 * 0.05, 0.006). */
static void test_tilt_back_after_clip(void **state)
{
    (void)state;
    synth s;
    fusion_filter f;
    yank_start(&s, &f);
    int clipped = 0;
    long still_at = -1;
    double at_quarter = -1, at_second = -1;
    for (int k = 0; k < 5000; k++) {
        quat truth = s.q;
        hmd_imu_sample smp;
        synth_next(&s, &smp);
        clipped |= (smp.flags & HMD_SAMPLE_ANY_SATURATED) != 0;
        fusion_update(&f, &smp);
        if (clipped && still_at < 0 && (f.st.flags & FUSION_FLAG_STILL))
            still_at = k;
        if (still_at >= 0 && k == still_at + 250)
            at_quarter = synth_tilt_error(truth, f.st.q);
        if (still_at >= 0 && k == still_at + 1000)
            at_second = synth_tilt_error(truth, f.st.q);
    }
    assert_true(clipped && still_at > 0);
    /* Stillness comes within 1.5 s of the yank's end at 1.1 s. */
    assert_true(still_at < 2600);
    if (!(at_quarter >= 0 && at_quarter < 0.3 * DEG) || !(at_second >= 0 && at_second < 0.05 * DEG))
        fail_msg("tilt %.3f deg 0.25 s after stillness, %.4f deg 1 s after", at_quarter / DEG,
                 at_second / DEG);
}

/* Against optical truth: BROAD's fast trial (captures/broad, skipped with
 * a message when absent), whose gyro clips 6 times for 42-70 ms at
 * 500 deg/s, hiding 0.3-3.3 deg each. The rotation the default filter
 * makes across each clip (from the sample before it to the one after its
 * fill) against the truth's over the same span, with the truth taken 0.75
 * samples earlier (where it agrees with the gyro outside the clips: 0.19
 * deg RMS over 100 ms windows, against 0.53 unshifted): each within 1 deg
 * (the fill's residual, up to 0.4 deg, plus the other axes' 0.3 deg of
 * gyro-to-truth mismatch over such a span); holding the readings misses
 * by the hidden rotation less what the accelerometer takes back at the
 * clip's end (0.3-2.6 deg, so this fails with it). Measured: 0.29-0.53
 * deg. */
static quat truth_at(const incl_trial *t, double k)
{
    size_t i = (size_t)floor(k);
    return quat_slerp(t->truth[i], t->truth[i + 1], k - (double)i);
}

static void test_broad_clips_against_truth(void **state)
{
    (void)state;
    char dir[1024], err[1400];
    if (!incl_trials_dir(dir, sizeof dir)) {
        print_message("%s: no BROAD trials there, the clip check is skipped\n", dir);
        skip();
    }
    incl_trial t;
    if (incl_trial_load(&t, dir, incl_trial_names[2], err, sizeof err) != 0)
        fail_msg("%s", err);
    quat *q = malloc(t.n * sizeof *q);
    assert_non_null(q);
    fusion_filter f;
    fusion_init(&f, NULL);
    for (size_t k = 0; k < t.n; k++) {
        fusion_update(&f, &t.s[k]);
        q[k] = f.st.q;
    }
    const uint32_t gyro_clip = HMD_SAMPLE_GYRO_SATURATED_X | HMD_SAMPLE_GYRO_SATURATED_Y |
                               HMD_SAMPLE_GYRO_SATURATED_Z;
    int clips = 0;
    double worst = 0.0;
    for (size_t k = 2; k + 3 < t.n; k++) {
        if (!(t.s[k].flags & gyro_clip) || (t.s[k - 1].flags & gyro_clip))
            continue;
        size_t k0 = k - 1, k1 = k;
        while (k1 + 3 < t.n && (t.s[k1].flags & gyro_clip))
            k1++;
        size_t k2 = k1 + 1; /* the fill is in */
        quat est = quat_mul(quat_conj(q[k0]), q[k2]);
        quat tru = quat_mul(quat_conj(truth_at(&t, (double)k0 - 0.75)), truth_at(&t, (double)k2 - 0.75));
        double e = quat_angle_between(est, tru) / DEG;
        print_message("BROAD 16 clip at sample %zu (%zu samples): %.3f deg off the truth\n", k,
                      k1 - k, e);
        worst = e > worst ? e : worst;
        clips++;
        k = k1;
    }
    free(q);
    incl_trial_free(&t);
    assert_int_equal(clips, 6);
    if (!(worst < 1.0))
        fail_msg("a clip's rotation %.3f deg off the optical truth", worst);
}

/* Long gyro clips in a fast rotation, far beyond the range: a roll about a
 * horizontal axis (headset x, level at the start) of 1300 deg/s peak at
 * 1 Hz for 4 s, read by a 500 deg/s gyro, so each half-cycle clips for
 * 0.37 s with a peak 2.6 times the range and hides ~60 deg (BROAD's fast
 * rotation trials: clips of 0.15-0.3 s at 2-2.7 times). The cubic through
 * the edges fills each to ~10 % (it is flatter than the sine's peak), so
 * a few degrees of tilt are left after each fill; the gravity reference,
 * averaged in the frame before the fill, agrees with that frame and would
 * hold the error (measured before the cut, 6de6f2e: 13.7 deg RMS and 21.9
 * worst between the clips, 20.0 deg within 0.5 s after the motion). With the
 * fill's uncertainty in the tilt variance and the reference's age cut
 * (fusion_eskf.h `Clips`), the samples after each fill, gravity alone in
 * this synthetic, take the tilt back: between the clips (20 ms and more
 * after one) under 8 deg RMS and 15 worst, and within 0.5 s after the
 * motion under 8 deg. Measured: 4.7 RMS, 12.6 worst, 4.0 after. */
static void test_long_gyro_clips_tilt_back(void **state)
{
    (void)state;
    gen g;
    gen_init(&g, 21, quat_identity());
    g.gyro_range = 500 * DEG;
    fusion_filter f;
    fusion_init(&f, NULL);
    double ss = 0.0, worst = 0.0, after = 0.0;
    long n = 0, last_clip = -1000, clipped = 0;
    for (long k = 0; k < 7000; k++) {
        double t = k * SYNTH_DT_S, w[3] = {0, 0, 0};
        if (t >= 1.0 && t < 5.0)
            w[0] = 1300 * DEG * sin(2 * M_PI * (t - 1.0));
        hmd_imu_sample s;
        gen_next(&g, w, NULL, &s);
        if (s.flags & HMD_SAMPLE_ANY_SATURATED) {
            last_clip = k;
            clipped++;
        }
        fusion_update(&f, &s);
        double e = synth_tilt_error(g.q, f.st.q) / DEG;
        if (t >= 1.0 && t < 5.0 && k - last_clip > 20) {
            ss += e * e;
            n++;
            worst = e > worst ? e : worst;
        }
        if (t >= 5.0 && t < 5.5)
            after = e > after ? e : after;
    }
    assert_true(clipped > 2500 && n > 500);
    print_message("long clips: tilt between them %.2f deg RMS, %.2f worst; %.2f within 0.5 s after\n",
                  sqrt(ss / n), worst, after);
    if (!(sqrt(ss / n) < 8.0) || !(worst < 15.0) || !(after < 8.0))
        fail_msg("tilt between the clips %.2f deg RMS, %.2f worst; %.2f within 0.5 s after",
                 sqrt(ss / n), worst, after);
}

/* A short rest between motions keeps the reference it found: still for 3 s
 * (the reference is then past its young phase), a 1 s yaw at 0.5 rad/s (not
 * still; no tilt), 1.2 s still (flagged after the detector's 0.7 s), then a
 * 2 Hz shake along headset x growing over 1 s to 20 m/s^2 (2 g). Restarted
 * at that rest, the reference is a mean weighted towards the newest
 * sample when the shake begins and takes the shake for gravity (BROAD 32:
 * 5 deg within 2 s of such a rest's end); the reference kept from before
 * the rest, which agrees with it, averages the shake out. Over the 2.5 s
 * after the rest the tilt stays under 0.25 deg RMS: the 0.1 s mean passes
 * 0.62 and the 2.5 s second-order low-pass (0.57 / 12.6)^2 of the 2 Hz
 * shake, 0.025 m/s^2 or 0.15 deg in the reference, before the tilt
 * filter's own averaging. Measured: 0.015 deg; 6de6f2e: 0.91. */
static void test_short_rest_keeps_reference(void **state)
{
    (void)state;
    gen g;
    gen_init(&g, 17, quat_identity());
    fusion_filter f;
    fusion_init(&f, NULL);
    double ss = 0.0;
    int n = 0, flagged = 0;
    for (int k = 0; k < 7700; k++) {
        double t = k * SYNTH_DT_S, w[3] = {0, t >= 3.0 && t < 4.0 ? 0.5 : 0.0, 0};
        double ramp = t < 5.2 ? 0.0 : (t < 6.2 ? t - 5.2 : 1.0);
        double lin[3] = {20.0 * ramp * sin(2 * M_PI * 2.0 * (t - 5.2)), 0, 0};
        hmd_imu_sample s;
        gen_next(&g, w, lin, &s);
        fusion_update(&f, &s);
        flagged |= t >= 4.0 && t < 5.2 && (f.st.flags & FUSION_FLAG_STILL);
        if (t >= 5.2) {
            double e = synth_tilt_error(g.q, f.st.q) / DEG;
            ss += e * e;
            n++;
        }
    }
    assert_true(flagged);
    print_message("short rest: tilt %.3f deg RMS over the shake after it\n", sqrt(ss / n));
    if (!(sqrt(ss / n) < 0.25))
        fail_msg("tilt %.3f deg RMS over the shake after a short rest", sqrt(ss / n));
}

/* Still for `rest_ms`, then a steady turn at `rate` rad/s about `axis`
 * (headset frame) for 20 s. Returns the samples flagged STILL during the
 * turn after its first `grace_ms`, and the bias error at the end. */
static long slow_turn(long rest_ms, int axis, double rate, long grace_ms, double *bias_err)
{
    gen g;
    gen_init(&g, 9, quat_identity());
    g.bias[0] = 0.004;
    g.bias[1] = -0.003;
    g.bias[2] = 0.002;
    fusion_filter f;
    fusion_init(&f, NULL);
    long flagged = 0;
    for (long k = 0; k < rest_ms + 20000; k++) {
        double w[3] = {0, 0, 0};
        if (k >= rest_ms)
            w[axis] = rate;
        hmd_imu_sample s;
        gen_next(&g, w, NULL, &s);
        fusion_update(&f, &s);
        if (k >= rest_ms + grace_ms && (f.st.flags & FUSION_FLAG_STILL))
            flagged++;
    }
    *bias_err = 0.0;
    for (int i = 0; i < 3; i++) {
        double e = fabs(f.st.gyro_bias_rad_s[i] - g.bias[i]);
        *bias_err = e > *bias_err ? e : *bias_err;
    }
    return flagged;
}

/* Slow steady turns are not rest. A 0.5 deg/s yaw, which no accelerometer
 * sees, after 12 s of rest (the bias then rests on more than
 * FUSION_BIAS_SURE_S of stillness: a mean 0.0087 rad/s from it is past the
 * 0.005 gate): never flagged, and the bias stays within 5e-4 rad/s. A 0.5
 * deg/s pitch after only 3 s of rest (the gate is still 0.02 rad/s): the
 * gravity direction moves 0.3 deg in 0.6 s, so nothing is flagged after
 * the first second, and the bias stays within 2e-3 rad/s (the turn's
 * first 0.6 s, until the direction has moved, in a 3 s mean: 0.6 / 3 x
 * 0.0087 = 1.7e-3). Measured: 0 and 0 samples flagged, bias error 9e-5
 * and 1.2e-3 rad/s. */
static void test_slow_turn_is_not_rest(void **state)
{
    (void)state;
    double be;
    long n = slow_turn(12000, 1, 0.5 * DEG, 200, &be);
    if (n != 0 || !(be < 5e-4))
        fail_msg("slow yaw: %ld samples flagged still, bias error %.2g rad/s", n, be);
    n = slow_turn(3000, 0, 0.5 * DEG, 1000, &be);
    if (n != 0 || !(be < 2e-3))
        fail_msg("slow pitch: %ld samples flagged still, bias error %.2g rad/s", n, be);
}

/* The bias at rest is the mean over all the stillness seen (the latest
 * 5 s of it): after 8 s still with a true bias of 0.01 rad/s on each axis,
 * the estimate is within 2e-4 rad/s of it (the 5 s mean's noise, 0.002 /
 * sqrt(5000) = 3e-5, is far below; the bound covers the ESKF's consider
 * state's lag). Measured: 4e-5. */
static void test_bias_converges(void **state)
{
    (void)state;
    gen g;
    gen_init(&g, 3, quat_identity());
    g.bias[0] = g.bias[1] = g.bias[2] = 0.01;
    fusion_filter f;
    fusion_init(&f, NULL);
    for (int k = 0; k < 8000; k++) {
        double w[3] = {0, 0, 0};
        hmd_imu_sample s;
        gen_next(&g, w, NULL, &s);
        fusion_update(&f, &s);
    }
    for (int i = 0; i < 3; i++)
        if (!(fabs(f.st.gyro_bias_rad_s[i] - 0.01) < 2e-4))
            fail_msg("axis %d: bias %.6f rad/s, true 0.01", i, f.st.gyro_bias_rad_s[i]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_clip_fill_area),        cmocka_unit_test(test_clip_fill_rejects),
        cmocka_unit_test(test_gyro_fill),             cmocka_unit_test(test_gyro_fill_rejected),
        cmocka_unit_test(test_yank_clip_filled),      cmocka_unit_test(test_broad_clips_against_truth),
        cmocka_unit_test(test_accel_clip_filled),     cmocka_unit_test(test_tilt_back_after_clip),
        cmocka_unit_test(test_slow_turn_is_not_rest), cmocka_unit_test(test_bias_converges),
        cmocka_unit_test(test_long_gyro_clips_tilt_back), cmocka_unit_test(test_short_rest_keeps_reference),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
