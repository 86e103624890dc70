/*
 * track6 (driver/tracking/track6.h): the 6-DoF fusion on exact-truth scenes
 * (tools/lib/track6_scene.h), each light-loss case, bad input, and the
 * device path: a synthesised walk with light through hmd_device_locate_ext.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "api/api_poses6.h"
#include "hmd/hmd.h"
#include "lh_truth.h"
#include "synth.h"
#include "synth_rng.h"
#include "track6_scene.h"
#include "tracking/track6.h"

static track6_scene_result run_scene(track6_scene_opts o)
{
    track6_scene_result r;
    assert_int_equal(track6_scene_run(&o, &r), 0);
    print_message("%s: pos %.3f/%.3f mm at 0 ms, %.3f/%.3f at 20 ms; ori %.4f deg at 20 ms; lost end %.2f mm, "
                  "sigma %.2f, step %.3f mm\n",
                  track6_scene_name(o.kind), r.pos_rms_mm[0], r.pos_p99_mm[0], r.pos_rms_mm[1], r.pos_p99_mm[1],
                  r.ori_rms_deg[1], r.lost_err_end_mm, r.lost_sigma_end_mm, r.return_step_mm);
    assert_true(r.scored > 1000);
    return r;
}

/* The targets at 20 ms: <= 1 mm RMS, <= 4 mm p99; orientation as
 * the IMU-only default's order (0.1 deg on these scenes). */
static void test_walk_turns_crouch_20ms(void **state)
{
    (void)state;
    for (int k = TRACK6_SCENE_WALK; k <= TRACK6_SCENE_CROUCH; k++) {
        track6_scene_result r = run_scene((track6_scene_opts){.kind = (track6_scene_kind)k, .seed = 3});
        assert_true(r.pos_rms_mm[1] <= 1.0);
        assert_true(r.pos_p99_mm[1] <= 4.0);
        assert_true(r.ori_rms_deg[1] <= 0.1);
        /* fusion beats the light it is given (0.5 mm per axis, 0.87 mm in 3-D) */
        assert_true(r.pos_rms_mm[0] < 0.6);
    }
}

static void test_yank(void **state)
{
    (void)state;
    track6_scene_result r = run_scene((track6_scene_opts){.kind = TRACK6_SCENE_YANK, .seed = 3});
    assert_true(r.pos_rms_mm[1] <= 1.5);
    assert_true(r.pos_p99_mm[1] <= 4.0);
    assert_true(r.ori_rms_deg[1] <= 0.5);
}

/* 0.3 m up-down moves at 2 Hz (4.8 g): the accelerometer clips at 4 g for
 * ~60 ms each half cycle; the light carries the position through. */
static void test_updown_clipped(void **state)
{
    (void)state;
    track6_scene_result r = run_scene((track6_scene_opts){.kind = TRACK6_SCENE_UPDOWN, .seed = 3});
    assert_true(r.pos_rms_mm[0] <= 3.0); /* 409 mm with the clipped IMU trusted */
    assert_true(r.pos_p99_mm[0] <= 10.0);
    assert_true(r.pos_rms_mm[1] <= 12.0); /* 20 ms ahead of 4.8 g: a h^2 / 2 is 9 mm */
    assert_int_equal(r.stats.resets, 0);
}

static void test_light_lost(void **state)
{
    (void)state;
    const double lens[2] = {0.5, 3.0}, bound_mm[2] = {10, 50};
    for (int s = 0; s < 2; s++)
        for (int i = 0; i < 2; i++) {
            track6_scene_result r = run_scene((track6_scene_opts){
                .kind = s ? TRACK6_SCENE_CROUCH : TRACK6_SCENE_WALK, .seed = 4, .lost_at_s = 5, .lost_s = lens[i]});
            assert_true(r.lost_err_end_mm <= bound_mm[i]);
            assert_true(r.lost_err_max_mm <= bound_mm[i]);
            assert_true(r.lost_untracked);
            /* the covariance does not claim better than the error was */
            assert_true(r.lost_sigma_end_mm >= r.lost_err_end_mm);
            assert_true(r.return_step_mm <= 5.0);
            assert_true(r.err_after_return_mm <= 3.0); /* and it converged back */
        }
}

static void test_world_moved_and_reflections(void **state)
{
    (void)state;
    track6_scene_result r = run_scene((track6_scene_opts){.kind = TRACK6_SCENE_WALK, .seed = 5, .jump_at_s = 6,
                                                          .jump_m = 0.05});
    assert_true(r.stats.resets >= 1);
    assert_true(r.return_step_mm <= 5.0);
    /* a second later it follows the moved light: the truth + 50 mm */
    assert_true(fabs(r.err_after_return_mm - 50.0) <= 5.0);
    r = run_scene((track6_scene_opts){.kind = TRACK6_SCENE_WALK, .seed = 5, .reflect_frac = 0.05});
    assert_true(r.stats.light_rejected > 0);
    assert_int_equal(r.stats.resets, 0);
    assert_true(r.pos_rms_mm[1] <= 1.0);
    assert_true(r.pos_p99_mm[1] <= 4.0);
}

static void test_one_station(void **state)
{
    (void)state;
    /* one station's light: 3x the noise at half the rate */
    track6_scene_result r = run_scene((track6_scene_opts){.kind = TRACK6_SCENE_WALK, .seed = 6, .light_hz = 60,
                                                          .light_sigma_m = 0.0015, .light_sigma_rad = 0.006});
    assert_true(r.pos_rms_mm[1] <= 2.0);
    assert_true(r.ori_rms_deg[1] <= 0.2);
}

/* Two stations whose solves disagree: on index-yank, moving, alternate
 * poses sat 20-25 mm apart along x while each claimed 1 mm. Held to 1 mm,
 * every other pose failed the gate, 12 of 32 re-anchored the filter with
 * its velocity freed, and there the next pose, from the other station 7 ms
 * later, read as 1.5 m/s (the fused pose ran 170 mm off). The poses'
 * scatter about the filter's motion widens their noise instead. A head
 * swaying 50 mm at 1 Hz, exact IMU, poses at 140 Hz, 5 ms late,
 * alternating +-12 mm along x: held to 1 mm, 37 re-anchors, 7.4 mm RMS,
 * 14.9 mm worst. */
static void test_stations_disagree(void **state)
{
    (void)state;
    track6 *t = malloc(sizeof *t);
    assert_non_null(t);
    track6_init(t, NULL);
    const double w[3] = {0, 0, 0}, A = 0.05, om = 2 * M_PI;
    double worst_mm = 0, ss = 0;
    int n = 0, side = 0;
    for (uint64_t i = 1; i <= 6000; i++) {
        double ts = (double)i * 1e-3, x = A * sin(om * ts);
        double acc[3] = {-A * om * om * sin(om * ts), 9.80665, 0};
        track6_imu(t, i * 48000, quat_identity(), w, acc, 0);
        if (i % 7 == 0 && i > 5) { /* each pose arrives 5 ms after its time */
            double p[3] = {A * sin(om * (ts - 0.005)) + (side ? 0.012 : -0.012), 1.6, 0};
            side = !side;
            (void)track6_light(t, (i - 5) * 48000, p, quat_identity());
        }
        track6_pose o;
        track6_get(t, 0, &o);
        if (ts >= 1) {
            double e = 1000 * fabs(o.position_m[0] - x);
            worst_mm = fmax(worst_mm, ts >= 2 ? e : 0);
            ss += e * e;
            n++;
        }
    }
    print_message("stations 24 mm apart: fused %.2f mm RMS from 1 s, worst %.2f mm from 2 s along x; %llu re-anchors\n",
                  sqrt(ss / n), worst_mm, (unsigned long long)t->stats.resets);
    assert_true(sqrt(ss / n) <= 6.0);
    assert_true(worst_mm <= 8.0);
    assert_true(t->stats.resets <= 2); /* the first 0.2 s, while the scatter is learnt */
    free(t);
}

static void test_bad_input(void **state)
{
    (void)state;
    track6 t;
    track6_init(&t, NULL);
    double p[3] = {0, 1.6, 0}, nanp[3] = {NAN, 0, 0}, acc[3] = {0, 9.80665, 0}, w[3] = {0, 0, 0};
    quat q = quat_identity();
    track6_pose o;
    assert_int_equal(track6_light(&t, 1000, p, q), 0); /* before any IMU sample */
    track6_get(&t, 0.02, &o);
    assert_int_equal(o.have_world, 0);
    for (uint64_t i = 1; i <= 100; i++)
        track6_imu(&t, i * 48000, q, w, acc, 0);
    track6_imu(&t, 50 * 48000, q, w, acc, 0); /* backwards */
    track6_imu(&t, 101 * 48000, q, w, nanp, 0);
    assert_int_equal(t.stats.imu_bad, 2);
    assert_int_equal(track6_light(&t, 99 * 48000, nanp, q), 0);
    assert_int_equal(track6_light(&t, 99 * 48000, p, (quat){NAN, 0, 0, 0}), 0);
    assert_int_equal(track6_light(&t, 5000 * 48000, p, q), 0); /* far in the future */
    assert_int_equal(t.stats.light_bad, 4);
    assert_int_equal(track6_light(&t, 99 * 48000, p, q), 1);
    track6_get(&t, NAN, &o);
    assert_int_equal(o.have_world, 1);
    assert_int_equal(o.world_gen, 1);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(o.position_m[k] - p[k]) < 1e-3);
    track6_get(&t, 1e9, &o); /* clamped to 1 s */
    assert_true(isfinite(o.position_sigma_m) && o.position_sigma_m > 0);
}

/* A still headset whose light world turns 20 deg about it (a station
 * re-solved while refining, as on index_lh2_cal: 39 deg there, the position
 * nearly unmoved): the filter turns its orientation and gravity with the
 * world, so the position holds instead of integrating g sin(20 deg). */
static void test_world_turned(void **state)
{
    (void)state;
    track6 t;
    track6_init(&t, NULL);
    const double p[3] = {0, 1.6, 0}, acc[3] = {0, 9.80665, 0}, w[3] = {0, 0, 0}, rv[3] = {20 * M_PI / 180, 0, 0};
    const quat turn = quat_exp(rv);
    double worst_mm = 0, ori_deg = 0;
    for (uint64_t i = 1; i <= 5000; i++) {
        uint64_t ticks = i * 48000;
        track6_imu(&t, ticks, quat_identity(), w, acc, 0);
        if (i % 10 == 0)
            (void)track6_light(&t, ticks - 48000, p, i < 1000 ? quat_identity() : turn);
        track6_pose o;
        track6_get(&t, 0, &o);
        for (int k = 0; i > 100 && k < 3; k++)
            worst_mm = fmax(worst_mm, 1000 * fabs(o.position_m[k] - p[k]));
        quat e = quat_mul(o.off_q, quat_conj(i < 1000 ? quat_identity() : turn));
        ori_deg = 2 * acos(fmin(1.0, fabs(e.w))) * 180 / M_PI;
    }
    print_message("world turned 20 deg: %llu resets, worst position error %.2f mm, orientation off %.3f deg at the end\n",
                  (unsigned long long)t.stats.resets, worst_mm, ori_deg);
    assert_true(t.stats.resets >= 1);
    assert_true(worst_mm < 1.0);
    assert_true(ori_deg < 0.5);
}

/* A still headset (IMU quiet) under noisy light, 0.5 mm and 0.11 deg as a
 * Vive's solves: the orientation pulled toward the light's carries its
 * tilt noise into gravity, and the position the IMU path makes from that
 * is what the light had to correct; while quiet the filter drops the IMU's
 * acceleration and averages the light. Then it glides off along x (0.5 s
 * at 1 m/s^2, then 0.5 m/s with no rotation or acceleration, quiet again):
 * the position keeps up (a constant acceleration is not quiet). Jitter:
 * 3-D RMS about the mean, 1-4 s. */
static void test_quiet_still_then_glide(void **state)
{
    (void)state;
    track6 *t = malloc(sizeof *t);
    assert_non_null(t);
    track6_init(t, NULL);
    synth_rng rng;
    synth_rng_seed(&rng, 7, 1);
    const double w[3] = {0, 0, 0};
    double sum[3] = {0}, sum2 = 0, glide_worst_mm = 0, x = 0, v = 0;
    int n = 0;
    for (uint64_t i = 1; i <= 7000; i++) {
        double ts = (double)i * 1e-3, a = ts >= 4 && ts < 4.5 ? 1.0 : 0;
        x += v * 1e-3 + 0.5 * a * 1e-6;
        v += a * 1e-3;
        double acc[3] = {a + 0.02 * synth_rng_gauss(&rng), 9.80665 + 0.02 * synth_rng_gauss(&rng),
                         0.02 * synth_rng_gauss(&rng)};
        track6_imu(t, i * 48000, quat_identity(), w, acc, 0);
        if (i % 8 == 0) {
            double p[3], rv[3];
            for (int k = 0; k < 3; k++) {
                p[k] = (k == 0 ? x : k == 1 ? 1.6 : 0) + 0.0005 * synth_rng_gauss(&rng);
                rv[k] = 0.002 * synth_rng_gauss(&rng);
            }
            (void)track6_light(t, i * 48000, p, quat_exp(rv));
        }
        track6_pose o;
        track6_get(t, 0, &o);
        if (ts >= 1 && ts < 4) {
            for (int k = 0; k < 3; k++)
                sum[k] += o.position_m[k];
            sum2 += o.position_m[0] * o.position_m[0] + o.position_m[1] * o.position_m[1] +
                    o.position_m[2] * o.position_m[2];
            n++;
        }
        if (ts >= 4)
            glide_worst_mm = fmax(glide_worst_mm, 1000 * fabs(o.position_m[0] - x));
    }
    double var = sum2 / n - (sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]) / ((double)n * n);
    double jitter_mm = 1000 * sqrt(fmax(var, 0));
    print_message("quiet: still jitter %.3f mm RMS (light 0.87), glide worst %.2f mm\n", jitter_mm, glide_worst_mm);
    assert_true(jitter_mm <= 0.18); /* 0.27 with the IMU path left on */
    assert_true(glide_worst_mm <= 3.0);
    free(t);
}

/* Synthesises a capture into dir and opens it for replay. */
static void synth_open(synth_options *so, hmd_context **ctx, hmd_device **dev)
{
    char err[512] = "";
    if (synth_write_capture(so, NULL, err, sizeof err))
        fail_msg("synth: %s", err);
    assert_int_equal(hmd_context_create(NULL, ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = so->out_path};
    assert_int_equal(hmd_device_open(*ctx, &oi, dev), HMD_SUCCESS);
}

static void close_and_remove(hmd_context *ctx, hmd_device *dev, const char *dir, const char *path)
{
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    char sc[300];
    unlink(path);
    snprintf(sc, sizeof sc, "%s.usbdevs", path);
    unlink(sc);
    rmdir(dir);
}

/* hmd-synth's walk with two stations in a scratch folder, open for
 * replay, its fused poses recorded. */
typedef struct walk_run {
    char dir[32], path[256], truth[256];
    hmd_context *ctx;
    hmd_device *dev;
} walk_run;

static void walk_open(walk_run *w, uint64_t seed, double seconds)
{
    snprintf(w->dir, sizeof w->dir, "/tmp/test_track6_XXXXXX");
    assert_non_null(mkdtemp(w->dir));
    snprintf(w->path, sizeof w->path, "%s/walk.pcap", w->dir);
    snprintf(w->truth, sizeof w->truth, "%s/walk.csv", w->dir);
    synth_options so = {.seed = seed, .profile = SYNTH_PROFILE_WALK, .seconds = seconds, .out_path = w->path,
                        .truth_path = w->truth, .light = 1};
    synth_open(&so, &w->ctx, &w->dev);
    assert_int_equal(api_poses6_record(w->dev, 1), HMD_SUCCESS);
}

/* Replays to the end; the fused rows, at most cap. */
static uint32_t walk_read(walk_run *w, api_pose6 *rows, uint32_t cap)
{
    static hmd_imu_sample buf[4096];
    uint32_t n, np, nrows = 0;
    hmd_result r;
    do {
        r = hmd_device_read_samples(w->dev, -1, 4096, &n, buf);
        while (nrows < cap && api_poses6_read(w->dev, cap - nrows, &np, rows + nrows) == HMD_SUCCESS && np > 0)
            nrows += np;
        assert_true(nrows < cap);
    } while (r == HMD_SUCCESS);
    assert_int_equal(r, HMD_END_OF_STREAM);
    return nrows;
}

static void walk_close(walk_run *w)
{
    unlink(w->truth);
    close_and_remove(w->ctx, w->dev, w->dir, w->path);
}

/* The device path: hmd-synth's walk with two stations, replayed, the
 * position from light poses (track6) or from every hit (track6_ekf). */
static void device_walk(hmd_position_method method)
{
    walk_run w;
    walk_open(&w, 3, 8);
    hmd_device *dev = w.dev;
    hmd_tracking_config tc = {.size = sizeof tc, .position = method};
    assert_int_equal(hmd_device_set_tracking(dev, &tc), HMD_SUCCESS);
    static api_pose6 rows[16384];
    uint32_t nrows = walk_read(&w, rows, 16384);
    hmd_pose pose;
    hmd_pose_ext ext = {.size = sizeof ext};
    assert_int_equal(hmd_device_locate_ext(dev, rows[nrows - 1].sample_ns + 20000000, &pose, &ext), HMD_SUCCESS);
    assert_true((pose.flags & (HMD_POSE_VALID | HMD_POSE_POSITION_VALID | HMD_POSE_POSITION_TRACKED)) ==
                (HMD_POSE_VALID | HMD_POSE_POSITION_VALID | HMD_POSE_POSITION_TRACKED));
    print_message("position sigma %.2f mm at +20 ms, world generation %u\n", 1e3 * ext.position_sigma_m,
                  (unsigned)ext.world_generation);
    assert_true(ext.world_generation >= 1 && ext.world_generation <= 3); /* no re-anchoring on clean light */
    assert_true(isfinite(ext.position_sigma_m) && ext.position_sigma_m < 0.01);
    assert_true(isfinite(ext.floor_y_m));
    /* the distance walked between 3 s and 7 s, fused against truth (a
     * distance: the worlds need no alignment) */
    FILE *f = fopen(w.truth, "r");
    assert_non_null(f);
    char line[2048];
    double tp[2][3] = {{0}}, fp[2][3] = {{0}};
    int got[2] = {0, 0};
    uint64_t t0 = rows[0].ticks;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "imu,", 4) != 0)
            continue;
        double v[40];
        int nv = 0;
        char *s = line + 4, *end;
        while (nv < 40 && (v[nv] = strtod(s, &end), end != s)) {
            nv++;
            s = *end ? end + 1 : end;
        }
        uint64_t ticks = (uint64_t)v[1];
        for (int k = 0; k < 2; k++) {
            uint64_t want = t0 + (uint64_t)((1 + 4 * k) * 48e6);
            if (got[k] || ticks < want)
                continue;
            for (uint32_t i = 0; i < nrows; i++)
                if (rows[i].ticks == ticks && isfinite(rows[i].position_sigma_m)) {
                    memcpy(fp[k], rows[i].position_m, sizeof fp[k]);
                    memcpy(tp[k], &v[nv - 3], sizeof tp[k]);
                    got[k] = 1;
                }
        }
    }
    fclose(f);
    assert_true(got[0] && got[1]);
    double dt = 0, df = 0;
    for (int k = 0; k < 3; k++) {
        dt += (tp[1][k] - tp[0][k]) * (tp[1][k] - tp[0][k]);
        df += (fp[1][k] - fp[0][k]) * (fp[1][k] - fp[0][k]);
    }
    print_message("walked %.1f mm (truth), %.1f mm (fused), %u rows\n", 1e3 * sqrt(dt), 1e3 * sqrt(df), nrows);
    assert_true(sqrt(dt) > 0.05);
    assert_true(fabs(sqrt(dt) - sqrt(df)) < 0.01);
    walk_close(&w);
}

/* The walk target through the whole device (hmd-synth --light
 * --profile walk --seconds 20, seed 1: the stations solved from the data):
 * the fused position and the one predicted 20 ms ahead against the truth
 * after a rigid alignment (lh_truth_score, as tools/pose_truth.py), within
 * the bounds given (the issue's: <= 1 mm RMS, <= 4 mm p99). It measures the light path too: the light-only poses
 * are ~1 mm here, so the fusion must not add to them. */
static void device_walk_20ms(uint64_t seed, double seconds, double rms_max_mm, double p99_max_mm)
{
    walk_run w;
    walk_open(&w, seed, seconds);
    assert_int_equal(api_poses6_set_horizon(w.dev, 0.020), HMD_SUCCESS);
    enum { CAP = 24000 };
    api_pose6 *rows = malloc(CAP * sizeof *rows);
    lh_pose *now = malloc(CAP * sizeof *now), *ahead = malloc(CAP * sizeof *ahead);
    uint64_t *t_now = malloc(CAP * sizeof *t_now), *t_ahead = malloc(CAP * sizeof *t_ahead);
    assert_true(rows && now && ahead && t_now && t_ahead);
    uint32_t nrows = walk_read(&w, rows, CAP);
    size_t m = 0;
    for (uint32_t i = 0; i < nrows; i++) {
        if (!isfinite(rows[i].position_sigma_m)) /* before the light's world: the neck model */
            continue;
        now[m].q = ahead[m].q = rows[i].orientation;
        memcpy(now[m].p, rows[i].position_m, sizeof now[m].p);
        memcpy(ahead[m].p, rows[i].predicted_position_m, sizeof ahead[m].p);
        t_now[m] = rows[i].ticks;
        t_ahead[m] = rows[i].ticks + 20 * 48000;
        m++;
    }
    lh_truth tr;
    assert_int_equal(lh_truth_read(w.truth, &tr), 0);
    lh_truth_errors e0, e20;
    lh_truth_score(&tr, now, t_now, m, 2.0, 1, &e0);
    lh_truth_score(&tr, ahead, t_ahead, m - 20, 2.0, 1, &e20); /* the last 20 ms have no truth ahead */
    lh_truth_free(&tr);
    print_message("device walk seed %llu, %.0f s: fused %.3f/%.3f mm RMS/p99 (%zu rows), predicted 20 ms %.3f/%.3f mm\n",
                  (unsigned long long)seed, seconds, e0.rms_mm, e0.p99_mm, e0.n, e20.rms_mm, e20.p99_mm);
    assert_true(e0.n > (seconds - 5) * 1000 && e20.n > (seconds - 5) * 1000);
    assert_true(e0.rms_mm <= 1.0);
    assert_true(e20.rms_mm <= rms_max_mm);
    assert_true(e20.p99_mm <= p99_max_mm);
    free(rows), free(now), free(ahead), free(t_now), free(t_ahead);
    walk_close(&w);
}

static void test_device_walk_20ms(void **state)
{
    (void)state;
    device_walk_20ms(1, 20, 1.0, 4.0); /* the bounds */
}

/* Seed 3's world is made mid-step and levelled by the motion while young
 * (it missed, 1.12/3.21 mm predicted, while its first re-level, 1 deg
 * about the headset, came 3.4 s after the world was made; 0.60/1.05 with
 * that and the stations' phase and tilt fitted before their OOTX). */
static void test_device_walk_20ms_seed3(void **state)
{
    (void)state;
    device_walk_20ms(3, 12, 0.8, 2.0);
}

/* Seed 5's boot places one station (the other's cold linear solve comes
 * out behind it): the other is placed late, on probation, and joins 1 s
 * after the first pose. */
static void test_device_walk_20ms_seed5(void **state)
{
    (void)state;
    device_walk_20ms(5, 12, 0.8, 2.0);
}

static void test_device_walk(void **state)
{
    (void)state;
    device_walk(HMD_POSITION_POSES);
}

static void test_device_walk_hits(void **state)
{
    (void)state;
    device_walk(HMD_POSITION_HITS);
}

/* No light: the neck model's position, valid, not tracked, no world. */
static void test_device_no_light(void **state)
{
    (void)state;
    char dir[] = "/tmp/test_track6_XXXXXX", path[256];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/still.pcap", dir);
    synth_options so = {.seed = 3, .profile = SYNTH_PROFILE_LOOK_AROUND, .seconds = 2, .out_path = path,
                        .truth_path = ""};
    hmd_context *ctx;
    hmd_device *dev;
    synth_open(&so, &ctx, &dev);
    static hmd_imu_sample buf[4096];
    uint32_t n;
    int64_t last = 0;
    while (hmd_device_read_samples(dev, -1, 4096, &n, buf) == HMD_SUCCESS)
        if (n)
            last = buf[n - 1].sample_ns;
    hmd_pose pose;
    hmd_pose_ext ext = {.size = sizeof ext};
    assert_int_equal(hmd_device_locate_ext(dev, last, &pose, &ext), HMD_SUCCESS);
    assert_true(pose.flags & HMD_POSE_POSITION_VALID);
    assert_false(pose.flags & HMD_POSE_POSITION_TRACKED);
    assert_int_equal(ext.world_generation, 0);
    assert_true(isnan(ext.position_sigma_m));
    /* the neck model moves the eyes when the head turns */
    double len = sqrt(pose.position_m[0] * pose.position_m[0] + pose.position_m[1] * pose.position_m[1] +
                      pose.position_m[2] * pose.position_m[2]);
    assert_true(len < 0.2);
    /* ext follows the library-filled rule: a size below 0.1's layout is
     * refused with nothing written, and says so */
    hmd_pose_ext small = {.size = offsetof(hmd_pose_ext, position_sigma_m), .position_sigma_m = 7};
    hmd_pose untouched = {.time_ns = 42};
    assert_int_equal(hmd_device_locate_ext(dev, last, &untouched, &small), HMD_ERROR_INVALID_ARGUMENT);
    assert_true(small.size == offsetof(hmd_pose_ext, position_sigma_m) && small.world_generation == 0 &&
                small.position_sigma_m == 7 && untouched.time_ns == 42);
    assert_non_null(strstr(hmd_context_last_error(ctx), "hmd_pose_ext"));
    hmd_pose_ext zero = {0};
    assert_int_equal(hmd_device_locate_ext(dev, last, &pose, &zero), HMD_ERROR_INVALID_ARGUMENT);
    /* 0.1's layout (no world_change_*) gets only what it has */
    size_t v01 = offsetof(hmd_pose_ext, covered_max_xz_m) + sizeof ext.covered_max_xz_m;
    hmd_pose_ext old = {.size = (uint32_t)v01, .world_change_generation = 77};
    assert_int_equal(hmd_device_locate_ext(dev, last, &pose, &old), HMD_SUCCESS);
    assert_true(old.size == v01 && old.world_change_generation == 77 && isnan(old.position_sigma_m));
    /* a newer caller's larger struct: ours written, size says where they stop */
    struct {
        hmd_pose_ext e;
        unsigned char tail[16];
    } newer = {.e = {.size = sizeof newer}, .tail = {0xAB}};
    assert_int_equal(hmd_device_locate_ext(dev, last, &pose, &newer.e), HMD_SUCCESS);
    assert_true(newer.e.size == sizeof(hmd_pose_ext) && newer.tail[0] == 0xAB);
    close_and_remove(ctx, dev, dir, path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_walk_turns_crouch_20ms),
        cmocka_unit_test(test_yank),
        cmocka_unit_test(test_updown_clipped),
        cmocka_unit_test(test_light_lost),
        cmocka_unit_test(test_world_moved_and_reflections),
        cmocka_unit_test(test_one_station),
        cmocka_unit_test(test_world_turned),
        cmocka_unit_test(test_quiet_still_then_glide),
        cmocka_unit_test(test_stations_disagree),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_device_walk),
        cmocka_unit_test(test_device_walk_20ms),
        cmocka_unit_test(test_device_walk_20ms_seed3),
        cmocka_unit_test(test_device_walk_20ms_seed5),
        cmocka_unit_test(test_device_walk_hits),
        cmocka_unit_test(test_device_no_light),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
