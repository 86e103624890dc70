/*
 * track6_ekf (driver/tracking/track6_ekf.h): the hit-by-hit EKF on the
 * exact-truth scenes (tools/lib/track6_scene.h with ekf = 1: LH1 hits from
 * lh_project, the same IMU as track6's), reflections, light loss, bad input;
 * and hmd-synth's fast turn through the device with --position hits.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "api/api_poses6.h"
#include "hmd/hmd.h"
#include "lh_truth.h"
#include "synth_capture.h"
#include "track6_scene.h"
#include "tracking/track6_ekf.h"

static track6_scene_result run_scene(track6_scene_opts o)
{
    track6_scene_result r;
    o.ekf = 1;
    assert_int_equal(track6_scene_run(&o, &r), 0);
    print_message("%s: pos %.3f/%.3f mm at 0 ms, %.3f/%.3f at 20 ms; ori %.4f deg at 20 ms; lost end %.2f mm "
                  "(max %.2f), sigma %.2f, untracked %d, step %.3f mm, after %.2f mm; hits %llu used %llu "
                  "rejected %llu seeds %llu\n",
                  track6_scene_name(o.kind), r.pos_rms_mm[0], r.pos_p99_mm[0], r.pos_rms_mm[1], r.pos_p99_mm[1],
                  r.ori_rms_deg[1], r.lost_err_end_mm, r.lost_err_max_mm, r.lost_sigma_end_mm, r.lost_untracked,
                  r.return_step_mm, r.err_after_return_mm, (unsigned long long)r.ekf_stats.hits,
                  (unsigned long long)r.ekf_stats.hits_used, (unsigned long long)r.ekf_stats.hits_rejected,
                  (unsigned long long)r.ekf_stats.seeds);
    assert_true(r.scored > 1000);
    return r;
}

/* The targets at 20 ms on the walk: <= 1 mm RMS, <= 4 mm p99;
 * orientation within track6's bound (0.1 deg). */
static void test_walk_20ms(void **state)
{
    (void)state;
    track6_scene_result r = run_scene((track6_scene_opts){.kind = TRACK6_SCENE_WALK, .seed = 3});
    assert_true(r.pos_rms_mm[1] <= 1.0);
    assert_true(r.pos_p99_mm[1] <= 4.0);
    assert_true(r.ori_rms_deg[1] <= 0.1);
    assert_int_equal(r.ekf_stats.seeds, 1); /* never lost its way */
    assert_true(r.ekf_stats.hits_used > 0.95 * (double)r.ekf_stats.hits);
}

/* The accelerometer clipped at 4 g in 0.3 m up-down moves (4.8 g): the
 * hits carry the position through (18 mm RMS with the clipped IMU trusted). */
static void test_updown_clipped(void **state)
{
    (void)state;
    track6_scene_result r = run_scene((track6_scene_opts){.kind = TRACK6_SCENE_UPDOWN, .seed = 3});
    assert_true(r.pos_rms_mm[0] <= 3.0);
    assert_true(r.pos_p99_mm[0] <= 12.0);
}

/* 5 % of hits 0.01-0.1 rad off (3-30 cm at the stations' range): gated,
 * and the accuracy holds. */
static void test_reflections(void **state)
{
    (void)state;
    track6_scene_result r =
        run_scene((track6_scene_opts){.kind = TRACK6_SCENE_WALK, .seed = 3, .reflect_frac = 0.05});
    double frac = (double)r.ekf_stats.hits_rejected / (double)r.ekf_stats.hits;
    assert_true(frac > 0.03 && frac < 0.08);
    assert_true(r.pos_rms_mm[1] <= 1.0);
    assert_true(r.pos_p99_mm[1] <= 4.0);
    assert_int_equal(r.ekf_stats.seeds, 1);
}

/* All light lost for 3 s mid-walk: the IMU carries the position, the error
 * stays within the target (50 mm) and within 3 sigma of what the filter
 * says, tracked drops, and no jump beyond 5 mm when the light returns. */
static void test_light_lost_3s(void **state)
{
    (void)state;
    track6_scene_result r =
        run_scene((track6_scene_opts){.kind = TRACK6_SCENE_WALK, .seed = 3, .lost_at_s = 5, .lost_s = 3});
    assert_true(r.lost_untracked);
    assert_true(r.lost_err_end_mm <= 50);
    assert_true(r.lost_err_end_mm <= 3 * r.lost_sigma_end_mm);
    assert_true(r.return_step_mm <= 5);
    assert_true(r.err_after_return_mm <= 5);
}

static void feed(track6_ekf *e, uint64_t ticks)
{
    double g[3] = {0, 0, 0}, a[3] = {0, 9.80665, 0};
    track6_ekf_imu(e, ticks, g, a, 0);
}

/* Bad input is counted and ignored, never makes the state non-finite. */
static void test_bad_input(void **state)
{
    (void)state;
    track6_ekf e;
    track6_ekf_init(&e, NULL);
    lh_pose head = {{1, 0, 0, 0}, {0, 1.5, 0}}, st = {{1, 0, 0, 0}, {0, 1.5, 3}};
    lh_axis_cal cal = {0};
    double s[3] = {0, 0, -0.05}, nan3[3] = {NAN, 0, 0}, g[3] = {0, 0, 0};
    lh_hit h = {.ticks = 48000, .gen = LH_GEN1, .axis = 0, .angle_rad = 0};
    assert_int_equal(track6_ekf_hit(&e, &h, &cal, &st, s), 0); /* not seeded: ignored, not bad */
    assert_int_equal(e.stats.hits_bad, 0);
    assert_int_equal(track6_ekf_seed(&e, 0, &head), 0);       /* no IMU yet */
    feed(&e, 48000);
    track6_ekf_imu(&e, 48000, g, g, 0);                         /* ticks not moving on */
    track6_ekf_imu(&e, 96000, nan3, g, 0);
    track6_ekf_imu(&e, 96000, g, nan3, 0);
    assert_int_equal(e.stats.imu_bad, 3);
    assert_int_equal(track6_ekf_seed(&e, 48000, &head), 1);
    assert_int_equal(track6_ekf_seed(&e, 48000, &head), 0);   /* seeded: ignored */
    h.angle_rad = lh_project_sensor(LH_GEN1, 0, &cal, &st, &head, s, NULL);
    feed(&e, 96000);
    h.ticks = 90000;
    assert_int_equal(track6_ekf_hit(&e, &h, &cal, &st, s), 1);
    lh_hit bad = h;
    bad.angle_rad = NAN;
    assert_int_equal(track6_ekf_hit(&e, &bad, &cal, &st, s), 0);
    bad = h, bad.axis = 2;
    assert_int_equal(track6_ekf_hit(&e, &bad, &cal, &st, s), 0);
    bad = h, bad.gen = 7;
    assert_int_equal(track6_ekf_hit(&e, &bad, &cal, &st, s), 0);
    bad = h, bad.ticks = 96000 + 48000000;                    /* a second in the future */
    assert_int_equal(track6_ekf_hit(&e, &bad, &cal, &st, s), 0);
    assert_int_equal(track6_ekf_hit(&e, &h, &cal, &st, nan3), 0);
    assert_int_equal(track6_ekf_hit(NULL == &e ? NULL : &e, NULL, &cal, &st, s), 0);
    assert_int_equal(e.stats.hits_bad, 6);
    track6_pose o;
    quat q;
    track6_ekf_get(&e, NAN, &o, &q);
    assert_true(o.have_world);
    for (int k = 0; k < 3; k++)
        assert_true(isfinite(o.position_m[k]) && fabs(o.position_m[k] - head.p[k]) < 0.01);
    assert_true(isfinite(o.position_sigma_m) && quat_is_finite(q));
    for (int i = 0; i < TRACK6_EKF_N; i++)
        assert_true(e.P[i][i] > 0);
}

/* The clip model on its own, no light: a yaw ramp of 100 rad/s^2 read by
 * a gyro that clips at 500 deg/s for 50 ms. While clipped, the turn
 * integrated is more than the level's (the entry slope extrapolated) and
 * no more than the truth's; the orientation's std about the axis grows by
 * about the level times the clip's length (in amplitude); the velocity is
 * not freed by a gyro clip, and is by an accelerometer clip. Error-state
 * indices: v 3-5, theta 6-8 (world). */
static void test_clip_model(void **state)
{
    (void)state;
    track6_ekf e;
    track6_ekf_init(&e, NULL);
    const double level = 500 * M_PI / 180, slope = 100, dt = 1e-3, g0 = 9.80665;
    double a[3] = {0, g0, 0}, w[3] = {0, 0, 0};
    uint64_t ticks = 48000;
    track6_ekf_imu(&e, ticks, w, a, 0);
    lh_pose head = {{1, 0, 0, 0}, {0, 1.6, 0}};
    assert_int_equal(track6_ekf_seed(&e, ticks, &head), 1);
    double t = 0, turned_true = 0;
    for (; slope * (t + dt) < level; t += dt) { /* the ramp up to the level, read as it is */
        w[1] = slope * (t + dt);
        turned_true += w[1] * dt;
        track6_ekf_imu(&e, ticks += 48000, w, a, 0);
    }
    quat q0 = e.q;
    double pv0 = e.P[4][4], th0 = sqrt(e.P[7][7]), clip_true = 0;
    for (int i = 0; i < 50; i++, t += dt) {
        clip_true += slope * (t + dt) * dt;
        w[1] = level;
        track6_ekf_imu(&e, ticks += 48000, w, a, HMD_SAMPLE_GYRO_SATURATED_Y);
    }
    quat d = quat_mul(quat_conj(q0), e.q);
    double turned = 2 * atan2(d.y, d.w), th = sqrt(e.P[7][7]);
    print_message("clip 50 ms: turned %.4f rad (level %.4f, truth %.4f); theta_y std %.4f -> %.4f rad; "
                  "P_vv %.3g -> %.3g\n", turned, level * 0.05, clip_true, th0, th, pv0, e.P[4][4]);
    assert_true(turned > level * 0.05 + 0.05);
    assert_true(turned < clip_true + 0.005);
    assert_true(th - th0 > 0.9 * level * 0.05 && th - th0 < 1.1 * level * 0.05);
    assert_true(e.P[4][4] - pv0 < 1e-3);
    w[1] = 0;
    a[1] = 4 * g0;
    double pv1 = e.P[4][4];
    track6_ekf_imu(&e, ticks += 48000, w, a, HMD_SAMPLE_ACC_SATURATED_Y);
    a[1] = g0;
    for (int i = 0; i < 10; i++)
        track6_ekf_imu(&e, ticks += 48000, w, a, 0);
    assert_true(e.P[4][4] - pv1 > 1); /* clip_noise for 0.1 s after it: the hits lead the velocity */
}

/* hmd-synth's fast turn (600 deg/s peaks read by a 500 deg/s gyro, ~0.1 s
 * clipped a turn) through the device with the position from hits: every
 * fused pose against the truth, the worlds aligned on the orientations
 * (the head turns far more than it moves), from 2 s after the first. A
 * clipped axis integrated as if exact, with the orientation's usual process
 * noise, left the hidden rotation to the gyro bias and the position (tens
 * of mm RMS, hundreds at peaks; degrees off); with the std widened but the
 * level integrated, without the slope's extrapolation, the orientation's
 * p99 was 1.5-1.8 deg (the clip's peaks). */
static void test_fast_turn_device(void **state)
{
    (void)state;
    for (uint64_t seed = 1; seed <= 2; seed++) {
        synth_options so = {.seed = seed, .profile = SYNTH_PROFILE_FAST_TURN, .seconds = 10, .light = 1};
        synth_capture *f = synth_capture_make(&so);
        assert_non_null(f);
        hmd_context *ctx;
        hmd_device *dev;
        assert_int_equal(synth_capture_open(f, &ctx, &dev), HMD_SUCCESS);
        hmd_tracking_config tc = {.size = sizeof tc, .position = HMD_POSITION_HITS};
        assert_int_equal(hmd_device_set_tracking(dev, &tc), HMD_SUCCESS);
        assert_int_equal(api_poses6_record(dev, 1), HMD_SUCCESS);
        enum { CAP = 16384 };
        api_pose6 *fused = malloc(CAP * sizeof *fused);
        hmd_imu_sample s[1024];
        assert_non_null(fused);
        uint32_t n, nf = 0, np, clipped = 0;
        hmd_result res;
        do {
            res = hmd_device_read_samples(dev, -1, 1024, &n, s);
            for (uint32_t i = 0; i < n; i++)
                clipped += (s[i].flags & (HMD_SAMPLE_GYRO_SATURATED_X | HMD_SAMPLE_GYRO_SATURATED_Y |
                                          HMD_SAMPLE_GYRO_SATURATED_Z)) != 0;
            assert_int_equal(api_poses6_read(dev, CAP - nf, &np, fused + nf), HMD_SUCCESS);
            nf += np;
        } while (res == HMD_SUCCESS || res == HMD_TIMEOUT);
        hmd_device_close(dev);
        hmd_context_destroy(ctx);
        lh_truth tr;
        assert_int_equal(lh_truth_read(f->truth, &tr), 0);
        lh_pose *p = malloc(nf * sizeof *p);
        uint64_t *at = malloc(nf * sizeof *at);
        assert_non_null(p);
        assert_non_null(at);
        for (uint32_t i = 0; i < nf; i++) {
            memcpy(p[i].p, fused[i].position_m, sizeof p[i].p);
            p[i].q = fused[i].orientation;
            at[i] = fused[i].ticks;
        }
        lh_truth_errors e;
        lh_truth_score(&tr, p, at, nf, 2.0, 0, &e);
        print_message("fast turn with hits, seed %llu: %u clipped samples; %zu poses, %.3f/%.3f mm RMS/p99 "
                      "(max %.3f), %.3f/%.3f deg\n",
                      (unsigned long long)seed, clipped, e.n, e.rms_mm, e.p99_mm, e.max_mm, e.rms_deg, e.p99_deg);
        assert_true(clipped > 300); /* the case this is about */
        assert_true(e.n > 5000);
        assert_true(e.rms_mm <= 5.0);
        assert_true(e.p99_mm <= 15.0);
        assert_true(e.rms_deg <= 1.0);
        assert_true(e.p99_deg <= 1.25);
        free(p);
        free(at);
        free(fused);
        lh_truth_free(&tr);
        synth_capture_free(f);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_walk_20ms),
        cmocka_unit_test(test_updown_clipped),
        cmocka_unit_test(test_reflections),
        cmocka_unit_test(test_light_lost_3s),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_clip_model),
        cmocka_unit_test(test_fast_turn_device),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
