/*
 * The light path on the real captures in $HMD_CAPTURES, through the device
 * as hmd-replay runs it: a cold start on each (no sidecar, no OOTX at the
 * start), the first pose soon after the first light, poses to the end of
 * each recording, no move of the world when the OOTX terms switch in, and
 * the still jitter of the light poses and of the fused 6-DoF pose.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/api_light.h"
#include "api/api_poses6.h"
#include "hmd/hmd.h"
#include "lh_truth.h"
#include "synth_capture.h"

#define MAX_POSES 20000
#define MAX_FUSED 32768 /* one a sample: 1 kHz */

typedef struct light_run {
    api_light_info info;
    lh_tracker_pose *poses;
    uint32_t n;
    api_pose6 *fused; /* the fused 6-DoF pose after every sample */
    uint32_t n_fused;
    uint64_t last_sample_ticks;
    /* still stretch: from the gyro, as pose_jitter.py judges it */
    uint64_t moving_ticks[4096];
    int moving_n;
    int truth_reflections; /* a synthesised capture's lone reflections */
} light_run;

static int open_capture(const char *name, hmd_context **ctx, hmd_device **dev)
{
    const char *d = getenv("HMD_CAPTURES");
    char path[4096];
    if (name[0] == '/')
        snprintf(path, sizeof path, "%s", name);
    else
        snprintf(path, sizeof path, "%s/%s", d && d[0] ? d : "../shared/captures", name);
    FILE *f = fopen(path, "rb");
    if (!f) {
        print_message("skipped: %s is absent (set HMD_CAPTURES)\n", path);
        return -1;
    }
    fclose(f);
    assert_int_equal(hmd_context_create(NULL, ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    assert_int_equal(hmd_device_open(*ctx, &oi, dev), HMD_SUCCESS);
    return 0;
}

static int run(const char *name, light_run *r)
{
    hmd_context *ctx;
    hmd_device *dev;
    if (open_capture(name, &ctx, &dev) != 0)
        return -1;
    memset(r, 0, sizeof *r);
    r->poses = malloc(MAX_POSES * sizeof *r->poses);
    r->fused = malloc(MAX_FUSED * sizeof *r->fused);
    assert_non_null(r->poses);
    assert_non_null(r->fused);
    assert_int_equal(api_poses6_record(dev, 1), HMD_SUCCESS);
    hmd_imu_sample s[1024];
    uint32_t n;
    hmd_result res;
    do {
        res = hmd_device_read_samples(dev, -1, 1024, &n, s);
        for (uint32_t i = 0; i < n; i++) {
            double w = sqrt(s[i].gyro_rad_s[0] * s[i].gyro_rad_s[0] + s[i].gyro_rad_s[1] * s[i].gyro_rad_s[1] +
                            s[i].gyro_rad_s[2] * s[i].gyro_rad_s[2]);
            if (w > 0.08 && r->moving_n < 4096)
                r->moving_ticks[r->moving_n++] = s[i].ticks;
            r->last_sample_ticks = s[i].ticks;
        }
        uint32_t np = 0;
        assert_int_equal(api_light_read_poses(dev, MAX_POSES - r->n, &np, r->poses + r->n), HMD_SUCCESS);
        r->n += np;
        assert_int_equal(api_poses6_read(dev, MAX_FUSED - r->n_fused, &np, r->fused + r->n_fused), HMD_SUCCESS);
        r->n_fused += np;
    } while (res == HMD_SUCCESS || res == HMD_TIMEOUT);
    assert_int_equal(api_light_get_info(dev, &r->info), HMD_SUCCESS);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    return 0;
}

static double first_pose_after_light_s(const light_run *r)
{
    assert_true(r->info.first_light_ticks > 0);
    assert_true(r->n > 0);
    return ((double)r->poses[0].ticks - (double)r->info.first_light_ticks) / 48e6;
}

/* Poses until the recording ends: the last within 0.1 s of the last sample. */
static void assert_poses_to_the_end(const light_run *r)
{
    assert_true(r->n > 0);
    double gap = ((double)r->last_sample_ticks - (double)r->poses[r->n - 1].ticks) / 48e6;
    print_message("last pose %.3f s before the last sample, %u poses\n", gap, r->n);
    assert_true(gap < 0.1);
}

/* Still jitter, 3-D RMS about the mean: from 2 s after the first light
 * pose, poses more than 0.3 s from any sample turning faster than
 * 0.08 rad/s (pose_jitter.py's rule). n positions at ticks; *m: how many
 * were still. */
static double still_jitter_mm(const light_run *r, uint32_t n, uint64_t (*ticks)(const light_run *, uint32_t),
                              const double *(*pos)(const light_run *, uint32_t), int *m)
{
    double mean[3] = {0, 0, 0}, ss = 0;
    uint8_t *use = calloc(n ? n : 1, 1);
    assert_non_null(use);
    *m = 0;
    for (uint32_t i = 0; i < n; i++) {
        uint64_t t = ticks(r, i);
        use[i] = r->n > 0 && t > r->poses[0].ticks + 2 * 48000000ull;
        for (int k = 0; use[i] && k < r->moving_n; k++)
            if (llabs((long long)(t - r->moving_ticks[k])) < 14400000LL)
                use[i] = 0;
        for (int k = 0; use[i] && k < 3; k++)
            mean[k] += pos(r, i)[k];
        *m += use[i];
    }
    for (int k = 0; *m && k < 3; k++)
        mean[k] /= *m;
    for (uint32_t i = 0; i < n; i++)
        for (int k = 0; use[i] && k < 3; k++)
            ss += pow(pos(r, i)[k] - mean[k], 2);
    free(use);
    return *m ? 1000 * sqrt(ss / *m) : NAN;
}

static uint64_t light_ticks(const light_run *r, uint32_t i) { return r->poses[i].ticks; }
static const double *light_pos(const light_run *r, uint32_t i) { return r->poses[i].world_from_head.p; }
static uint64_t fused_ticks(const light_run *r, uint32_t i) { return r->fused[i].ticks; }
static const double *fused_pos(const light_run *r, uint32_t i) { return r->fused[i].position_m; }

static double light_jitter_mm(const light_run *r, int *m) { return still_jitter_mm(r, r->n, light_ticks, light_pos, m); }

/* The fused pose's: its rows before the first light pose (the neck model's)
 * are outside the stretch. */
static double fused_jitter_mm(const light_run *r, int *m)
{
    return still_jitter_mm(r, r->n_fused, fused_ticks, fused_pos, m);
}

static void free_run(light_run *r)
{
    free(r->poses);
    free(r->fused);
    free(r);
}

static void test_vive_cal(void **state)
{
    (void)state;
    light_run *r = malloc(sizeof *r);
    if (run("vive_cal.pcap.gz", r) != 0) {
        free(r);
        skip();
    }
    double first = first_pose_after_light_s(r);
    assert_true(first < 1.0);
    assert_poses_to_the_end(r);
    /* both stations decoded their OOTX and the switch moved nothing */
    assert_true(r->info.station[0].cal_in_use && r->info.station[1].cal_in_use);
    assert_true(r->info.tracker.switch_jump_m < 0.001);
    int m = 0;
    double rms_mm = light_jitter_mm(r, &m);
    assert_true(m > 1000);
    int mf = 0;
    double fused_mm = fused_jitter_mm(r, &mf);
    print_message("vive_cal: first pose +%.3f s, %d still poses, jitter %.3f mm RMS (fused: %d rows, %.3f mm), "
                  "switch moved %.4f mm\n",
                  first, m, rms_mm, mf, fused_mm, 1000 * r->info.tracker.switch_jump_m);
    assert_true(rms_mm < 0.41);
    assert_true(mf > 10000);
    assert_true(fused_mm < rms_mm); /* the IMU smooths the light */
    assert_true(fused_mm <= 0.15); /* the target: the quiet IMU lets it average the light */
    free_run(r);
}

static void test_index_lh2_cal(void **state)
{
    (void)state;
    light_run *r = malloc(sizeof *r);
    if (run("index_lh2_cal.pcap.gz", r) != 0) {
        free(r);
        skip();
    }
    double first = first_pose_after_light_s(r);
    print_message("index_lh2_cal: first pose +%.3f s, switch moved %.4f mm\n", first,
                  1000 * r->info.tracker.switch_jump_m);
    assert_true(first < 1.0);
    assert_poses_to_the_end(r);
    assert_true(r->info.tracker.switch_jump_m < 0.001);
    /* The headset rests at both ends: the light world must not turn. Eight
     * stale hits 56 s before the rest once ended the boot at once, from
     * three sweeps of one station, and the first re-solve turned the world
     * 39 deg. */
    double turned = quat_angle_between(r->poses[0].world_from_head.q, r->poses[r->n - 1].world_from_head.q);
    print_message("index_lh2_cal: first to last pose turned %.3f deg\n", turned * 180 / M_PI);
    assert_true(turned < 2.0 * M_PI / 180);
    /* the fused pose holds still as the light does (its world turns while
     * the stations are refined: the filter must turn with it) */
    int m = 0, mf = 0;
    double light_mm = light_jitter_mm(r, &m), fused_mm = fused_jitter_mm(r, &mf);
    print_message("index_lh2_cal: still jitter light %.3f mm RMS (%d poses), fused %.3f mm RMS (%d rows)\n", light_mm, m,
                  fused_mm, mf);
    assert_true(mf > 10000);
    assert_true(fused_mm <= 2.0);
    assert_true(fused_mm < light_mm);
    free_run(r);
}

/* RMS distance (mm) of the fused pose (the row nearest each light pose's
 * ticks) from the light's, over the light poses after the first fused row. */
static double fused_from_light_mm(const light_run *r, int *m)
{
    double ss = 0;
    uint32_t j = 0;
    *m = 0;
    for (uint32_t i = 0; i < r->n && r->n_fused > 0; i++) {
        uint64_t t = r->poses[i].ticks;
        if (t < r->fused[0].ticks)
            continue;
        while (j + 1 < r->n_fused && r->fused[j + 1].ticks <= t)
            j++;
        for (int k = 0; k < 3; k++)
            ss += pow(r->fused[j].position_m[k] - r->poses[i].world_from_head.p[k], 2);
        (*m)++;
    }
    return *m ? 1000 * sqrt(ss / *m) : NAN;
}

/* A synthesised capture through the device; its light poses (and, with
 * fused, the fused poses) against its truth after the best rigid
 * alignment, from 2 s after the first pose. */
static light_run *synth_light_run(const synth_options *so, lh_truth_errors *e, lh_truth_errors *fused)
{
    synth_capture *f = synth_capture_make(so);
    assert_non_null(f);
    light_run *r = malloc(sizeof *r);
    assert_non_null(r);
    assert_int_equal(run(f->path, r), 0);
    lh_truth tr;
    assert_int_equal(lh_truth_read(f->truth, &tr), 0);
    FILE *tf = fopen(f->truth, "r");
    assert_non_null(tf);
    char line[512];
    while (fgets(line, sizeof line, tf))
        r->truth_reflections += !strncmp(line, "reflection,", 11);
    fclose(tf);
    lh_pose *p = malloc(r->n * sizeof *p);
    uint64_t *at = malloc(r->n * sizeof *at);
    assert_non_null(p);
    assert_non_null(at);
    for (uint32_t i = 0; i < r->n; i++) {
        p[i] = r->poses[i].world_from_head;
        at[i] = r->poses[i].ticks;
    }
    lh_truth_score(&tr, p, at, r->n, 2.0, 1, e);
    free(p);
    free(at);
    if (fused) {
        p = malloc(r->n_fused * sizeof *p);
        at = malloc(r->n_fused * sizeof *at);
        assert_non_null(p);
        assert_non_null(at);
        for (uint32_t i = 0; i < r->n_fused; i++) {
            memcpy(p[i].p, r->fused[i].position_m, sizeof p[i].p);
            p[i].q = r->fused[i].orientation;
            at[i] = r->fused[i].ticks;
        }
        lh_truth_score(&tr, p, at, r->n_fused, 2.0, 1, fused);
        free(p);
        free(at);
    }
    lh_truth_free(&tr);
    synth_capture_free(f);
    return r;
}

/* hmd-synth's fast turn (600 deg/s peaks, the gyro clipping at 500 deg/s,
 * one station's OOTX never complete), through the wire. Seeds 1 and 2 never
 * hold still at the start, so the world comes from one moving window and
 * station 1 from tracked poses: the stations must be refined after the boot
 * (7.3 and 550 mm p99 when they were not). Errors against the truth after
 * the best rigid alignment, from 2 s after the first pose. */
static void test_fast_turn_wire(void **state)
{
    (void)state;
    for (uint64_t seed = 1; seed <= 2; seed++) {
        synth_options so = {.seed = seed, .profile = SYNTH_PROFILE_FAST_TURN, .seconds = 10, .light = 1};
        lh_truth_errors e, ef;
        light_run *r = synth_light_run(&so, &e, &ef);
        print_message("fast turn, seed %llu: %zu poses scored, %.3f/%.3f mm RMS/p99 (max %.3f), %.3f/%.3f deg; "
                      "switch moved %.3f mm, largest station step %.3f mm\n",
                      (unsigned long long)seed, e.n, e.rms_mm, e.p99_mm, e.max_mm, e.rms_deg, e.p99_deg,
                      1000 * r->info.tracker.switch_jump_m, 1000 * r->info.tracker.step_max_m);
        assert_true(e.n > 500);
        assert_true(e.rms_mm < 2.5);
        assert_true(e.p99_mm <= 5.0);
        assert_true(r->info.tracker.switch_jump_m < 0.001);
        assert_true(r->info.tracker.step_max_m < 0.001);
        /* fused: a gyro clip alone leaves the IMU's acceleration good (the
         * clip fill keeps the orientation), so the filter keeps trusting it;
         * with a clip treated as an accelerometer's the fused pose went
         * 9 mm p99 on seed 1, worse than the light's own */
        print_message("fast turn, seed %llu: fused %zu rows, %.3f/%.3f mm RMS/p99 (max %.3f)\n",
                      (unsigned long long)seed, ef.n, ef.rms_mm, ef.p99_mm, ef.max_mm);
        assert_true(ef.n > 5000);
        assert_true(ef.p99_mm <= 6.0);
        free_run(r);
    }
}

/* The phases hmd-synth gave station s (its truth CSV's station row:
 * ...,cal_applied,phase0,tilt0,curve0,gib_phase0,gib_mag0,phase1,...). */
static void truth_phase(const char *truth, int s, double phase[2])
{
    FILE *f = fopen(truth, "r");
    assert_non_null(f);
    char line[1024];
    int found = 0;
    while (!found && fgets(line, sizeof line, f)) {
        int idx;
        if (sscanf(line, "station,%d,", &idx) != 1 || idx != s)
            continue;
        const char *c = line;
        for (int k = 0; k < 11 && c; k++)
            c = strchr(c + 1, ',');
        double v[6];
        assert_non_null(c);
        assert_int_equal(sscanf(c, ",%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5]), 6);
        phase[0] = v[0];
        phase[1] = v[5];
        found = 1;
    }
    fclose(f);
    assert_true(found);
}

/* hmd-synth's fast turn, seed 7: the headset holds still at the start
 * (the world from the boot's means), and then only the station without
 * OOTX yet (its phase nominal: 0.06 rad off) sees the turned headset, 7.4
 * mm p99 off (pose_truth.py, 12 s) before its phase was fitted. The fitted
 * phase comes to within 10 mrad of hmd-synth's on both axes, the light's
 * p99 is within 5 mm, and the switch to the OOTX terms later (a fitted
 * station keeps its view) moves nothing. */
static void test_fast_turn_cal_fit(void **state)
{
    (void)state;
    synth_options so = {.seed = 7, .profile = SYNTH_PROFILE_FAST_TURN, .seconds = 12, .light = 1};
    synth_capture *f = synth_capture_make(&so);
    assert_non_null(f);
    double phase[2] = {0, 0};
    truth_phase(f->truth, 0, phase);
    synth_capture_free(f);
    lh_truth_errors e;
    light_run *r = synth_light_run(&so, &e, NULL);
    const lh_tracker_station *st = &r->info.station[0];
    print_message("fast turn, seed 7: station 0 phase fitted %d: %.4f/%.4f rad (hmd-synth's %.4f/%.4f); light "
                  "%.3f/%.3f mm RMS/p99; switch moved %.3f mm\n",
                  st->fitted, st->fit[0].phase, st->fit[1].phase, phase[0], phase[1], e.rms_mm, e.p99_mm,
                  1000 * r->info.tracker.switch_jump_m);
    assert_true(st->fitted);
    for (int k = 0; k < 2; k++) {
        assert_true(fabs(phase[k]) > 0.05); /* what a nominal station misses */
        assert_true(fabs(st->fit[k].phase - phase[k]) < 0.01);
    }
    assert_true(e.p99_mm <= 5.0);
    assert_true(r->info.tracker.switch_jump_m < 0.001);
    free_run(r);
}

/* hmd-synth's fast turn with reflections, seed 9: its boot never holds
 * still, so a station is placed from one moving window, whose hits
 * include a lone reflection (sensor 20 of station 0, 0.13 rad, on a sensor
 * facing away): the cold linear solve put station 0 behind itself and
 * station 1 10 cm off, and the world from them scored 235 mm p99. A cold
 * solve leaves such a hit out; the facing test, at each hit's own time,
 * rejects the lone reflections after the boot and counts them (hmd-synth
 * writes one a ten slots; without reflections the seed's facing count is
 * 7). */
static void test_fast_turn_reflections(void **state)
{
    (void)state;
    synth_options so = {.seed = 9, .profile = SYNTH_PROFILE_FAST_TURN, .seconds = 12, .light = 1, .reflections = 1};
    lh_truth_errors e;
    light_run *r = synth_light_run(&so, &e, NULL);
    const lh_tracker_stats *st = &r->info.tracker;
    print_message("fast turn + reflections, seed 9: %zu poses scored, %.3f/%.3f mm RMS/p99 (max %.3f); %d lone "
                  "reflections, %llu hits rejected: %llu facing away, %llu off the fit\n",
                  e.n, e.rms_mm, e.p99_mm, e.max_mm, r->truth_reflections, (unsigned long long)st->hits_rejected,
                  (unsigned long long)st->hits_facing, (unsigned long long)st->hits_gated);
    assert_true(e.n > 700);
    assert_true(e.p99_mm <= 5.0);
    assert_true(r->truth_reflections > 50);
    assert_true(st->hits_facing + st->hits_gated >= (uint64_t)(0.7 * r->truth_reflections));
    assert_true(st->hits_facing + st->hits_gated <= st->hits_rejected);
    free_run(r);
}

/* hmd-synth's walk, seed 3 (its 2 Hz vertical bob accelerates the head
 * inside every window): each window's translation must be taken out with
 * the fused filter's velocity, not one differenced from earlier light
 * poses, which lags and makes the bob come out too large (1.35 mm RMS
 * so, against about 1.0 with the filter's); and its world, made mid-step,
 * must be levelled from the motion while young (turned 1 deg about the
 * headset at 4.4 s instead, it scored 1.0 mm RMS, 3.0 p99; 0.63/1.39
 * with the early level alone, 0.48/1.01 with the stations' phase and tilt
 * fitted before their OOTX too). */
static void test_walk_wire(void **state)
{
    (void)state;
    synth_options so = {.seed = 3, .profile = SYNTH_PROFILE_WALK, .seconds = 12, .light = 1};
    lh_truth_errors e;
    light_run *r = synth_light_run(&so, &e, NULL);
    print_message("walk, seed 3: %zu poses scored, %.3f/%.3f mm RMS/p99 (max %.3f), %.3f/%.3f deg\n", e.n, e.rms_mm,
                  e.p99_mm, e.max_mm, e.rms_deg, e.p99_deg);
    assert_true(e.n > 900);
    assert_true(e.rms_mm <= 0.65);
    assert_true(e.p99_mm <= 1.5);
    free_run(r);
}

/* libsurvive gives no pose at all on this one (its OOTX never completes). */
static void test_index_yank_cold(void **state)
{
    (void)state;
    light_run *r = malloc(sizeof *r);
    if (run("index-yank-up-down.rec.gz", r) != 0) {
        free(r);
        skip();
    }
    print_message("index-yank: first pose +%.3f s\n", first_pose_after_light_s(r));
    assert_poses_to_the_end(r);
    /* the 0.6 m up/down yanks clip the accelerometer at 4 g and the gyro at
     * 500 deg/s: the fused pose must follow the light through them, not
     * trust the clipped IMU and gate the light away (it lagged by 210 mm
     * RMS so; the light's own solves scatter by tens of mm at that speed) */
    int m = 0;
    double lag_mm = fused_from_light_mm(r, &m);
    print_message("index-yank: fused from light %.1f mm RMS over %d light poses\n", lag_mm, m);
    assert_true(m > 700);
    assert_true(lag_mm <= 50.0);
    free_run(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vive_cal),
        cmocka_unit_test(test_index_lh2_cal),
        cmocka_unit_test(test_index_yank_cold),
        cmocka_unit_test(test_fast_turn_wire),
        cmocka_unit_test(test_fast_turn_cal_fit),
        cmocka_unit_test(test_fast_turn_reflections),
        cmocka_unit_test(test_walk_wire),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
