/* Tests of driver/lighthouse/lh_tracker on synthetic hits (lh_synth_hits):
 * the world made from the still start, poses against truth after aligning
 * the two worlds by the start pose (the tracker's own definition), the cold
 * start and the switch to OOTX terms without a jump, a hidden station, a
 * station placed late, and bad hits counted. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lh_scene_run.h"

/* Scene s of generation gen for `seconds`, the true terms as OOTX at
 * ootx_s (0: before the first hit), errors from eval_from_s on, station
 * `hide` (or -1) hidden before hide_until_s. */
static lhs_run_result run_scene(int gen, lhs_scene s, double seconds, double ootx_s, double eval_from_s, int hide,
                                double hide_until_s)
{
    lhs_run_opts o = {.gen = gen,
                      .scene = s,
                      .seed = 9,
                      .seconds = seconds,
                      .ootx_s = ootx_s,
                      .cal_terms = LHS_CAL_ALL,
                      .eval_from_s = eval_from_s,
                      .hide = hide,
                      .hide_until_s = hide_until_s};
    lhs_run_result r;
    assert_int_equal(lhs_run(&o, &r), 0);
    return r;
}

static void test_still_cold_start_and_switch(void **state)
{
    (void)state;
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++) {
        lhs_run_result r = run_scene(gen, LHS_STILL, 6.0, 3.0, 3.1, -1, 0);
        print_message("gen %d still: first pose +%.3f s, after OOTX %.3f/%.3f mm, switch moved %.3f mm\n", gen,
                      r.first_pose_s, r.rms_mm, r.p99_mm, r.switch_jump_mm);
        assert_true(r.first_pose_s >= 0 && r.first_pose_s < 1.0);
        assert_int_equal(r.stations_placed, 2);
        assert_true(r.switch_jump_mm < 1.0);
        assert_true(r.rms_mm < 1.0);
    }
}

static void test_motion_within_bounds(void **state)
{
    (void)state;
    lhs_run_result walk = run_scene(LH_GEN1, LHS_SLOW_WALK, 6.0, 0.0, 1.0, -1, 0);
    lhs_run_result turn = run_scene(LH_GEN1, LHS_FAST_TURN, 6.0, 0.0, 1.0, -1, 0);
    lhs_run_result refl = run_scene(LH_GEN1, LHS_REFLECTIONS, 6.0, 0.0, 1.0, -1, 0);
    print_message("slow walk %.3f/%.3f mm %.3f deg; fast turn %.3f/%.3f mm %.3f deg; reflections %.3f/%.3f mm\n",
                  walk.rms_mm, walk.p99_mm, walk.max_deg, turn.rms_mm, turn.p99_mm, turn.max_deg, refl.rms_mm,
                  refl.p99_mm);
    assert_true(walk.rms_mm < 1.0);
    assert_true(turn.p99_mm < 5.0);
    assert_true(refl.rms_mm < 1.0);
}

/* The IMU's rate turns each hit to its time: on the fast turn the
 * orientation error (p99) falls against the rate differenced from poses. */
static void test_imu_rate_helps_fast_turn(void **state)
{
    (void)state;
    lhs_run_opts o = {.gen = LH_GEN1, .scene = LHS_FAST_TURN, .seed = 9, .seconds = 6.0, .ootx_s = 0.0,
                      .cal_terms = LHS_CAL_ALL, .eval_from_s = 1.0, .hide = -1};
    lhs_run_result plain, rate;
    assert_int_equal(lhs_run(&o, &plain), 0);
    o.imu_rate = 1;
    assert_int_equal(lhs_run(&o, &rate), 0);
    print_message("fast turn p99: from poses %.3f deg %.3f mm, with the IMU's rate %.3f deg %.3f mm\n",
                  plain.p99_deg, plain.p99_mm, rate.p99_deg, rate.p99_mm);
    assert_true(rate.p99_deg < plain.p99_deg);
    assert_true(rate.p99_mm < 5.0);
}

/* A head turns about its neck: the origin runs on a circle at up to 1 m/s
 * at 600 deg/s and the rate reverses within 0.3 s. Each hit turned to its
 * time by the integrated rates, about the pivot learned from the poses,
 * keeps the position under 2 mm RMS, 5 mm p99; a straight-line velocity
 * differenced from the poses lags the turn (about 6 / 10 mm) and one rate
 * for the whole window misses its acceleration (about 2.5 / 8 mm). */
static void test_neck_turn(void **state)
{
    (void)state;
    lhs_run_opts o = {.gen = LH_GEN1, .scene = LHS_NECK_TURN, .seed = 9, .seconds = 6.0, .ootx_s = 0.0,
                      .cal_terms = LHS_CAL_ALL, .eval_from_s = 1.0, .hide = -1, .imu_rate = 1};
    lhs_run_result r;
    assert_int_equal(lhs_run(&o, &r), 0);
    print_message("neck turn (600 deg/s): %d poses %.3f/%.3f mm, %.3f deg p99\n", r.poses, r.rms_mm, r.p99_mm,
                  r.p99_deg);
    assert_true(r.poses > 500);
    assert_true(r.rms_mm < 2.0);
    assert_true(r.p99_mm < 5.0);
}

static void test_one_station_and_late_station(void **state)
{
    (void)state;
    lhs_run_result one = run_scene(LH_GEN1, LHS_ONE_HIDDEN, 4.0, 0.0, 1.0, -1, 0);
    print_message("one station: %d poses %.3f/%.3f mm\n", one.poses, one.rms_mm, one.p99_mm);
    assert_true(one.poses > 100);
    assert_int_equal(one.stations_placed, 1);
    assert_true(one.rms_mm < 2.0);
    /* station 1 hidden for the first 3 s of a still scene: placed late */
    lhs_run_result late = run_scene(LH_GEN1, LHS_STILL, 6.0, 0.0, 5.0, 1, 3.0);
    print_message("late station: %d placed, after %.3f/%.3f mm\n", late.stations_placed, late.rms_mm, late.p99_mm);
    assert_int_equal(late.stations_placed, 2);
    assert_true(late.rms_mm < 1.0);
}

/* A station placed roughly after the boot on a still headset (moved
 * 20.6 mm and marked as placed from tracked poses, as a late station is): the refinement pulls it back against the
 * anchor in small steps, so from 0.3 s after the move (the solves settle
 * on the moved station) the pose error never changes by more than
 * 1 mm from one pose to the next (a world jump), the anchor does not move,
 * and the poses end within 1 mm of the truth. Without the refinement the
 * error stays at several mm. */
static void test_world_pulled_not_jumped(void **state)
{
    (void)state;
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++) {
        lhs_run_opts o = {.gen = gen, .scene = LHS_STILL, .seed = 9, .seconds = 9.0, .ootx_s = 0.0,
                          .cal_terms = LHS_CAL_ALL, .eval_from_s = 8.0, .hide = -1, .perturb_s = 2.5,
                          .perturb_station = 1, .perturb_m = {0.015, -0.010, 0.010}, .jump_from_s = 2.8};
        lhs_run_result r;
        assert_int_equal(lhs_run(&o, &r), 0);
        print_message("gen %d, station 1 moved 20.6 mm at 2.5 s: largest pose step after %.3f mm, anchor moved "
                      "%.4f mm, station 1 %.1f mm; at the end %.3f/%.3f mm\n",
                      gen, r.max_jump_mm, r.station_moved_mm[0], r.station_moved_mm[1], r.rms_mm, r.p99_mm);
        assert_true(r.max_jump_mm < 1.0);
        assert_true(r.station_moved_mm[0] < 1e-6);
        assert_true(r.station_moved_mm[1] > 5.0);
        assert_true(r.rms_mm < 1.0);
    }
}

/* Hits long before the rest (a stale report's, as index_lh2_cal starts
 * with) must not count as boot time: the world waits boot_s of the real
 * light and is made from both stations. (Once it was made from three
 * sweeps of one station, and the first re-solve turned it 39 deg.) */
static void test_stale_light_restarts_boot(void **state)
{
    (void)state;
    lhs_world w;
    lhs_world_init(&w, LH_GEN1, 9, 1);
    lh_tracker *t = malloc(sizeof *t);
    assert_non_null(t);
    lh_tracker_init(t, NULL, &w.model);
    synth_rng r;
    synth_rng_seed(&r, 9, 9);
    lh_hit h[512];
    int n = lhs_slot_hits(&w, LHS_STILL, &r, 0, h, 512);
    assert_true(n > 8);
    lh_tracker_pose p[2];
    lh_tracker_push(t, h, 8, p, 2); /* the stale ones */
    const uint64_t later = 56ull * 48000000ull;
    int stations_at_first = 0;
    for (int64_t k = 1; k < 200 && !t->stats.have_first_pose; k++) {
        n = lhs_slot_hits(&w, LHS_STILL, &r, k, h, 512);
        for (int i = 0; i < n; i++)
            h[i].ticks += later;
        if (lh_tracker_push(t, h, n, p, 2) > 0)
            stations_at_first = p[0].stations;
    }
    assert_true(t->stats.have_first_pose);
    double first_s = (double)(t->stats.first_pose_ticks - later) / 48e6;
    print_message("stale light: first pose %.3f s into the real light, from %d stations\n", first_s,
                  stations_at_first);
    assert_true(first_s >= 0.3);
    assert_int_equal(stations_at_first, 2);
    free(t);
}

static void test_bad_hits_counted(void **state)
{
    (void)state;
    lhs_world w;
    lhs_world_init(&w, LH_GEN1, 2, 0);
    lh_tracker *t = malloc(sizeof *t);
    lh_tracker_init(t, NULL, &w.model);
    lh_hit h[4] = {{.gen = LH_GEN1, .sensor = 40, .angle_rad = 0.1},
                   {.gen = LH_GEN1, .sensor = 1, .angle_rad = NAN},
                   {.gen = LH_GEN1, .sensor = 1, .station = 200, .angle_rad = 0.1},
                   {.gen = LH_GEN1, .sensor = 1, .axis = 3, .angle_rad = 0.1}};
    lh_tracker_pose p;
    assert_int_equal(lh_tracker_push(t, h, 4, &p, 1), 0);
    assert_int_equal(t->stats.hits_bad, 4);
    assert_int_equal(t->stats.hits_in, 0);
    free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_still_cold_start_and_switch),
        cmocka_unit_test(test_motion_within_bounds),
        cmocka_unit_test(test_imu_rate_helps_fast_turn),
        cmocka_unit_test(test_neck_turn),
        cmocka_unit_test(test_one_station_and_late_station),
        cmocka_unit_test(test_world_pulled_not_jumped),
        cmocka_unit_test(test_stale_light_restarts_boot),
        cmocka_unit_test(test_bad_hits_counted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
