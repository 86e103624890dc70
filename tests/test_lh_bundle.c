/* Tests of driver/lighthouse/lh_bundle: perturbed stations come back from
 * windows of synthetic hits (lh_synth_hits, the true calibration), with and
 * without outliers; too few windows and no free station are refused with a
 * message; the ring keeps diverse windows and drops near-duplicates; a
 * nominal station's phase and tilt fitted from windows come to the true
 * ones (refused for LH2, too few windows, no term); and end
 * to end, hmd-synth's walk through the device: the light poses' error and
 * the stations' relative pose against the truth, the world pulled, never
 * jumped. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <stdio.h>

#include "api/api_light.h"
#include "hmd/hmd.h"
#include "lh_synth_hits.h"
#include "lh_truth.h"
#include "lighthouse/lh_bundle.h"
#include "synth_capture.h"

#define CAP 512
#define NW 40

/* One window: a cycle of hits from slot k0 on, each sensor taken into the
 * frame of the headset at the window's last hit (true motion); its start
 * pose the truth moved by a few millimetres. outlier_p of the hits get a
 * wrong angle. */
static void make_window(const lhs_world *w, lhs_scene s, synth_rng *r, int64_t k0, double outlier_p,
                        lh_bundle_window *out)
{
    lhs_window(w, s, r, k0, out);
    for (int i = 0; i < out->n; i++)
        if (synth_rng_uniform(r) < outlier_p)
            out->obs[i].angle_rad += (synth_rng_uniform(r) < 0.5 ? -1 : 1) * (0.005 + 0.05 * synth_rng_uniform(r));
    double dp[3] = {0.003 * synth_rng_gauss(r), 0.003 * synth_rng_gauss(r), 0.003 * synth_rng_gauss(r)};
    double dr[3] = {0.002 * synth_rng_gauss(r), 0.002 * synth_rng_gauss(r), 0.002 * synth_rng_gauss(r)};
    double d6[6] = {dp[0], dp[1], dp[2], dr[0], dr[1], dr[2]};
    for (int k = 0; k < 3; k++)
        out->head.p[k] += d6[k];
    out->head.q = quat_normalize(quat_mul(quat_exp(d6 + 3), out->head.q));
}

/* Windows spread over the slow walk (every 0.25 s from its still start). */
static lh_bundle_window *walk_windows(const lhs_world *w, uint64_t seed, double outlier_p, int nw)
{
    lh_bundle_window *win = calloc((size_t)nw, sizeof *win);
    assert_non_null(win);
    synth_rng r;
    synth_rng_seed(&r, seed, 7);
    for (int i = 0; i < nw; i++) {
        int64_t k0 = (int64_t)((LHS_STILL_START_S + 0.25 * i) / LHS_SLOT_S) & ~(int64_t)3;
        make_window(w, LHS_SLOW_WALK, &r, k0, outlier_p, &win[i]);
    }
    return win;
}

/* Station 1 moved by 10 mm and 0.3 deg about a random axis. */
static lh_pose perturbed(const lh_pose *truth, synth_rng *r)
{
    double d[3], a[3], nd = 0, na = 0;
    for (int k = 0; k < 3; k++) {
        d[k] = synth_rng_gauss(r);
        a[k] = synth_rng_gauss(r);
        nd += d[k] * d[k];
        na += a[k] * a[k];
    }
    lh_pose p = *truth;
    for (int k = 0; k < 3; k++) {
        p.p[k] += 0.010 * d[k] / sqrt(nd);
        a[k] *= 0.3 * M_PI / 180.0 / sqrt(na);
    }
    p.q = quat_normalize(quat_mul(quat_exp(a), p.q));
    return p;
}

static void pose_err(const lh_pose *a, const lh_pose *b, double *mm, double *deg)
{
    double d = 0;
    for (int k = 0; k < 3; k++)
        d += (a->p[k] - b->p[k]) * (a->p[k] - b->p[k]);
    *mm = 1e3 * sqrt(d);
    *deg = quat_angle_between(a->q, b->q) * 180.0 / M_PI;
}

static void recover(uint64_t seed, double outlier_p)
{
    lhs_world w;
    lhs_world_init(&w, LH_GEN1, seed, 1);
    lh_scene sc;
    lhs_world_scene(&w, &sc);
    synth_rng r;
    synth_rng_seed(&r, seed, 3);
    sc.st[1].world_from_station = perturbed(&w.world_from_station[1], &r);
    double mm0, deg0;
    pose_err(&sc.st[1].world_from_station, &w.world_from_station[1], &mm0, &deg0);
    lh_bundle_window *win = walk_windows(&w, seed, outlier_p, NW);
    lh_pose out[LH_MAX_STATIONS];
    lh_bundle_result res;
    assert_int_equal(lh_bundle_solve(&sc, 0, win, NW, NULL, out, &res), 0);
    assert_true(res.ok);
    assert_int_equal(res.free_n, 1);
    assert_int_equal(res.free_station[0], 1);
    double mm, deg;
    pose_err(&out[1], &w.world_from_station[1], &mm, &deg);
    print_message("seed %llu outliers %.0f %%: station 1 %.2f mm %.3f deg -> %.3f mm %.4f deg (se %.3f mm), "
                  "%d iterations, rms %.2e -> %.2e rad, %d gated\n",
                  (unsigned long long)seed, 100 * outlier_p, mm0, deg0, mm, deg, 1e3 * res.se_m[0], res.iterations,
                  res.rms_before_rad, res.rms_after_rad, res.gated);
    assert_true(mm < 1.0);
    assert_true(deg < 0.02);
    /* the anchor is held */
    pose_err(&out[0], &w.world_from_station[0], &mm, &deg);
    assert_true(mm == 0.0 && deg < 1e-6);
    /* the windows' poses come to the truth too */
    for (int i = 0; i < NW; i++) {
        lh_pose t;
        lhs_head_pose(LHS_SLOW_WALK, (double)win[i].ticks / 48e6, &t);
        pose_err(&win[i].head, &t, &mm, &deg);
        assert_true(mm < 1.0);
    }
    if (outlier_p > 0)
        assert_true(res.gated > 0);
    /* the residual comes down to about the noise */
    assert_true(res.rms_after_rad < 2.0 * w.sigma_rad);
    free(win);
}

static void test_perturbed_stations_return(void **state)
{
    (void)state;
    for (uint64_t seed = 1; seed <= 3; seed++)
        recover(seed, 0.0);
}

static void test_outlier_hits(void **state)
{
    (void)state;
    recover(4, 0.05);
}

static void test_too_few_windows_refused(void **state)
{
    (void)state;
    lhs_world w;
    lhs_world_init(&w, LH_GEN1, 5, 1);
    lh_scene sc;
    lhs_world_scene(&w, &sc);
    lh_bundle_window *win = walk_windows(&w, 5, 0.0, LH_BUNDLE_MIN_WINDOWS);
    lh_pose out[LH_MAX_STATIONS];
    lh_bundle_result res;
    assert_int_equal(lh_bundle_solve(&sc, 0, win, LH_BUNDLE_MIN_WINDOWS - 1, NULL, out, &res), -1);
    assert_false(res.ok);
    assert_non_null(strstr(res.err, "windows"));
    print_message("refused: %s\n", res.err);
    /* the stations come back unchanged */
    assert_memory_equal(&out[1], &sc.st[1].world_from_station, sizeof out[1]);
    /* nothing to solve: station 1 unknown */
    sc.st[1].known = 0;
    assert_int_equal(lh_bundle_solve(&sc, 0, win, LH_BUNDLE_MIN_WINDOWS, NULL, out, &res), -1);
    assert_non_null(strstr(res.err, "no station"));
    /* no anchor */
    assert_int_equal(lh_bundle_solve(&sc, 1, win, LH_BUNDLE_MIN_WINDOWS, NULL, out, &res), -1);
    assert_non_null(strstr(res.err, "anchor"));
    free(win);
}

/* Windows of the fast turn (yaw +-60 deg) in station s's own frame, for
 * the terms' fit: station s carries hmd-synth's station 0 terms (phase
 * 0.06 rad: what a nominal station misses). */
static lh_bundle_window *fit_windows(lhs_world *w, int s, int nw)
{
    lh_bundle_window *win = calloc((size_t)nw, sizeof *win);
    assert_non_null(win);
    lhs_fit_windows(w, LHS_FAST_TURN, s, 11, 0.083, win, nw);
    return win;
}

/* Windows fitted with terms (LH_BUNDLE_FIT_*; 0: the poses alone, nominal
 * terms) from copies of win: the path error (mm), the fit's terms in cal. */
static double fit_path_mm(int s, const lh_bundle_window *win, int nw, int terms, lh_axis_cal cal[2],
                          lh_bundle_cal_fit *res)
{
    lh_bundle_window *c = malloc((size_t)nw * sizeof *c);
    assert_non_null(c);
    memcpy(c, win, (size_t)nw * sizeof *c);
    memset(cal, 0, 2 * sizeof *cal);
    assert_int_equal(lh_bundle_fit_cal(LH_GEN1, s, terms, c, nw, cal, res), 0);
    double mm = lhs_path_error_mm(LHS_FAST_TURN, c, nw);
    free(c);
    return mm;
}

/* A nominal station's phase and tilt fitted from windows of a turning
 * headset: the phase comes to within 10 mrad of the true one (60 mrad off
 * at the start; about 2 standard errors), the tilt within 5, the residual
 * to the hits' noise (nominal: 5 times it), and the headset's path seen
 * by the station to within a millimetre of the truth (nominal: 1.5 mm; the
 * tilt fitted alone, the phase held nominal, 3 mm). */
static void test_cal_fit_converges(void **state)
{
    (void)state;
    const int nw = 12, s = 0;
    lhs_world w;
    lh_bundle_window *win = fit_windows(&w, s, nw);
    lh_axis_cal cal[2], tilt_only[2], nominal[2];
    lh_bundle_cal_fit res, res_t, res_n;
    double path = fit_path_mm(s, win, nw, LH_BUNDLE_FIT_PHASE | LH_BUNDLE_FIT_TILT, cal, &res);
    double path_t = fit_path_mm(s, win, nw, LH_BUNDLE_FIT_TILT, tilt_only, &res_t);
    double path_n = fit_path_mm(s, win, nw, 0, nominal, &res_n);
    print_message("fit: phase %.4f/%.4f (true %.4f/%.4f, se %.4f/%.4f) tilt %.4f/%.4f (true %.4f/%.4f); "
                  "residual %.2g -> %.2g rad (noise %.2g); path off by %.3f mm (tilt alone %.3f, nominal %.3f; "
                  "residual %.2g, %.2g rad)\n",
                  cal[0].phase, cal[1].phase, w.cal[s][0].phase, w.cal[s][1].phase, res.se_rad[0], res.se_rad[1],
                  cal[0].tilt, cal[1].tilt, w.cal[s][0].tilt, w.cal[s][1].tilt, res.rms_before_rad,
                  res.rms_after_rad, w.sigma_rad, path, path_t, path_n, res_t.rms_after_rad, res_n.rms_after_rad);
    assert_true(res.ok && res.windows == nw);
    for (int k = 0; k < 2; k++) {
        assert_true(fabs(cal[k].phase - w.cal[s][k].phase) < 0.01);
        assert_true(fabs(cal[k].tilt - w.cal[s][k].tilt) < 0.005);
        assert_true(cal[k].curve == 0 && cal[k].gib_mag == 0); /* not fitted */
        assert_true(tilt_only[k].phase == 0 && nominal[k].phase == 0 && nominal[k].tilt == 0);
    }
    assert_true(res.rms_before_rad > 5 * w.sigma_rad);
    assert_true(res.rms_after_rad < 2 * w.sigma_rad);
    assert_true(res_n.rms_after_rad > 1.5 * w.sigma_rad);
    assert_true(path < 1.2 && path < 0.75 * path_n);
    assert_true(path_t > 2.5);
    free(win);
}

/* LH2 (nothing to fit from a common phase), too few windows, a station
 * not in them: a refusal with a message, the terms as they came. */
static void test_cal_fit_refused(void **state)
{
    (void)state;
    lhs_world w;
    lh_bundle_window *win = fit_windows(&w, 0, LH_BUNDLE_PHASE_WINDOWS);
    lh_axis_cal cal[2] = {{0.01f, 0, 0, 0, 0, 0, 0}, {0}}, keep[2];
    memcpy(keep, cal, sizeof keep);
    lh_bundle_cal_fit res;
    int all = LH_BUNDLE_FIT_PHASE | LH_BUNDLE_FIT_TILT;
    assert_int_equal(lh_bundle_fit_cal(LH_GEN2, 0, all, win, LH_BUNDLE_PHASE_WINDOWS, cal, &res), -1);
    assert_non_null(strstr(res.err, "LH2"));
    assert_int_equal(lh_bundle_fit_cal(LH_GEN1, 0, all, win, LH_BUNDLE_PHASE_WINDOWS - 1, cal, &res), -1);
    assert_non_null(strstr(res.err, "needs"));
    print_message("refused: %s\n", res.err);
    /* a station with no hits in the windows */
    assert_int_equal(lh_bundle_fit_cal(LH_GEN1, 5, all, win, LH_BUNDLE_PHASE_WINDOWS, cal, &res), -1);
    assert_memory_equal(cal, keep, sizeof keep);
    free(win);
}

static void test_ring_keeps_diverse_windows(void **state)
{
    (void)state;
    lh_bundle_ring *ring = calloc(1, sizeof *ring);
    lh_bundle_window *c = calloc(1, sizeof *c);
    assert_non_null(ring);
    assert_non_null(c);
    c->n = LH_SOLVE_MIN_HITS;
    c->head = lh_pose_identity();
    c->ticks = 1;
    assert_int_equal(lh_bundle_ring_offer(ring, c), 1);
    /* the same place again, or barely moved: not kept */
    c->ticks = 2;
    assert_int_equal(lh_bundle_ring_offer(ring, c), 0);
    c->head.p[0] = 0.2 * LH_BUNDLE_DIV_M;
    assert_int_equal(lh_bundle_ring_offer(ring, c), 0);
    /* too few hits: not kept */
    c->head.p[0] = 10 * LH_BUNDLE_DIV_M;
    c->n = LH_SOLVE_MIN_HITS - 1;
    assert_int_equal(lh_bundle_ring_offer(ring, c), 0);
    c->n = LH_SOLVE_MIN_HITS;
    /* fill it along a line, 1.5 units apart */
    for (int i = 1; i < LH_BUNDLE_WINDOWS; i++) {
        c->head.p[0] = 1.5 * i * LH_BUNDLE_DIV_M;
        c->ticks = (uint64_t)(10 + i);
        assert_int_equal(lh_bundle_ring_offer(ring, c), 1);
    }
    assert_int_equal(ring->n, LH_BUNDLE_WINDOWS);
    /* full: a window as crowded as the kept ones is not taken, a far one is
     * (in place of a most crowded one) */
    c->head.p[0] = -1.2 * LH_BUNDLE_DIV_M;
    assert_int_equal(lh_bundle_ring_offer(ring, c), 0);
    c->head.p[0] = 0;
    c->head.p[1] = 5 * LH_BUNDLE_DIV_M;
    assert_int_equal(lh_bundle_ring_offer(ring, c), 1);
    assert_int_equal(ring->n, LH_BUNDLE_WINDOWS);
    int found = 0;
    for (int i = 0; i < ring->n; i++)
        found += ring->w[i].head.p[1] != 0;
    assert_int_equal(found, 1);
    /* a turn counts as well as a move */
    c->head.p[1] = 0;
    c->head.p[0] = 0;
    c->head.q = quat_exp((double[3]){0, 3 * LH_BUNDLE_DIV_RAD, 0});
    assert_int_equal(lh_bundle_ring_offer(ring, c), 1);
    /* the oldest ages out even into a crowded place */
    c->head = ring->w[5].head;
    c->head.p[2] = 1.2 * LH_BUNDLE_DIV_M;
    c->ticks = (uint64_t)((LH_BUNDLE_MAX_AGE_S + 1) * 48e6);
    assert_int_equal(lh_bundle_ring_offer(ring, c), 1);
    free(c);
    free(ring);
}

#define WALK_POSES 8192

/* The truth CSV's station rows: station,index,id,px,py,pz,qw,qx,qy,qz,... */
static int truth_stations(const char *path, lh_pose st[2])
{
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    char line[512];
    int got = 0;
    while (fgets(line, sizeof line, f)) {
        int i;
        unsigned id;
        lh_pose p;
        if (sscanf(line, "station,%d,%x,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &i, &id, &p.p[0], &p.p[1], &p.p[2], &p.q.w,
                   &p.q.x, &p.q.y, &p.q.z) == 9 &&
            i >= 0 && i < 2) {
            st[i] = p;
            got |= 1 << i;
        }
    }
    fclose(f);
    return got == 3 ? 0 : -1;
}

/* hmd-synth --light --profile walk, 12 s, through the device as hmd-replay
 * runs it. Errors against the truth after the best rigid alignment (as
 * tools/pose_truth.py), from 2 s after the first pose. Without the bundle
 * (6e31458) seeds 1-2 gave 1.73 and 1.41 mm RMS, station 1 off the anchor
 * by millimetres and a few tenths of a degree: a field the alignment cannot
 * take out. */
static void test_walk_end_to_end(void **state)
{
    (void)state;
    for (uint64_t seed = 1; seed <= 2; seed++) {
        synth_options so = {.seed = seed, .profile = SYNTH_PROFILE_WALK, .seconds = 12, .light = 1};
        synth_capture *f = synth_capture_make(&so);
        assert_non_null(f);
        hmd_context *ctx;
        hmd_device *dev;
        assert_int_equal(synth_capture_open(f, &ctx, &dev), HMD_SUCCESS);
        lh_tracker_pose *poses = malloc(WALK_POSES * sizeof *poses);
        assert_non_null(poses);
        uint32_t n = 0, got;
        hmd_imu_sample smp[1024];
        hmd_result res;
        do {
            res = hmd_device_read_samples(dev, -1, 1024, &got, smp);
            assert_int_equal(api_light_read_poses(dev, WALK_POSES - n, &got, poses + n), HMD_SUCCESS);
            n += got;
        } while (res == HMD_SUCCESS || res == HMD_TIMEOUT);
        api_light_info *info = malloc(sizeof *info);
        assert_non_null(info);
        assert_int_equal(api_light_get_info(dev, info), HMD_SUCCESS);
        hmd_device_close(dev);
        hmd_context_destroy(ctx);

        lh_truth tr;
        assert_int_equal(lh_truth_read(f->truth, &tr), 0);
        lh_pose *p = malloc(n * sizeof *p);
        uint64_t *at = malloc(n * sizeof *at);
        assert_non_null(p);
        assert_non_null(at);
        for (uint32_t i = 0; i < n; i++) {
            p[i] = poses[i].world_from_head;
            at[i] = poses[i].ticks;
        }
        lh_truth_errors e;
        lh_truth_score(&tr, p, at, n, 2.0, 1, &e);
        /* station 1 in station 0's frame, ours against the truth's */
        lh_pose ts[2];
        assert_int_equal(truth_stations(f->truth, ts), 0);
        lh_pose ti = lh_pose_inverse(&ts[0]), oi0 = lh_pose_inverse(&info->station[0].world_from_station);
        lh_pose rel_t = lh_pose_compose(&ti, &ts[1]);
        lh_pose rel_o = lh_pose_compose(&oi0, &info->station[1].world_from_station);
        double mm, deg;
        pose_err(&rel_o, &rel_t, &mm, &deg);
        const lh_bundle_stats *bs = &info->bundle;
        print_message("walk seed %llu: %zu poses, %.3f/%.3f mm RMS/p99 (max %.3f), %.3f deg RMS; station 1 off "
                      "the anchor by %.2f mm %.3f deg; bundle %llu solves, %d windows, %.2f ms a solve; "
                      "largest station step %.3f mm\n",
                      (unsigned long long)seed, e.n, e.rms_mm, e.p99_mm, e.max_mm, e.rms_deg, mm, deg,
                      (unsigned long long)bs->solves, bs->windows,
                      bs->solves ? 1e-6 * (double)bs->cpu_ns_total / (double)bs->solves : 0.0,
                      1000 * info->tracker.step_max_m);
        assert_true(e.n > 900);
        assert_true(e.rms_mm < 1.25);
        assert_true(e.p99_mm < 2.5);
        assert_true(mm < 4.0);
        assert_true(deg < 0.08);
        assert_true(bs->solves > 5);
        assert_true(bs->windows >= LH_BUNDLE_MIN_WINDOWS);
        /* pulled, never jumped: at most a step's bound at the headset */
        assert_true(info->tracker.step_max_m <= 0.25e-3 + 1e-9);
        free(p);
        free(at);
        free(info);
        free(poses);
        lh_truth_free(&tr);
        synth_capture_free(f);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_perturbed_stations_return),
        cmocka_unit_test(test_outlier_hits),
        cmocka_unit_test(test_too_few_windows_refused),
        cmocka_unit_test(test_ring_keeps_diverse_windows),
        cmocka_unit_test(test_cal_fit_converges),
        cmocka_unit_test(test_cal_fit_refused),
        cmocka_unit_test(test_walk_end_to_end),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
