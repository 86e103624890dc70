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

#include "lh_synth_hits.h"
#include "lighthouse/lh_tracker.h"

#define CAP 512

typedef struct run_result {
    int poses;
    double first_pose_s;  /* after the first hit */
    double rms_mm, p99_mm, max_deg;
    double switch_jump_mm;
    int stations_placed;
} run_result;

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Runs scene s for seconds; OOTX (the true terms) arrives at ootx_s (< 0:
 * never, 0: before the first hit). Errors are taken from eval_from_s on,
 * with station `hide` (or -1) hidden before hide_until_s. */
static run_result run_scene(int gen, lhs_scene s, double seconds, double ootx_s, double eval_from_s, int hide,
                            double hide_until_s)
{
    lhs_world w;
    lhs_world_init(&w, gen, 9, 1);
    lh_tracker *t = malloc(sizeof *t);
    lh_tracker_init(t, NULL, &w.model);
    lh_pose truth0;
    lhs_head_pose(s, 0.0, &truth0);
    double up[3] = {0, 9.81, 0}, acc[3];
    quat_rotate(quat_conj(truth0.q), up, acc);
    lh_tracker_set_gravity(t, acc);
    synth_rng r;
    synth_rng_seed(&r, 9, 9);
    static double err[20000];
    int ne = 0, sent_ootx = 0;
    run_result res = {0};
    res.first_pose_s = -1;
    res.max_deg = 0;
    int64_t slots = (int64_t)(seconds / LHS_SLOT_S);
    for (int64_t k = 0; k < slots; k++) {
        double ts = (double)k * LHS_SLOT_S;
        if (!sent_ootx && ootx_s >= 0 && ts >= ootx_s) {
            for (int st = 0; st < 2; st++) {
                lh_station_info info = {.have_ootx = 1, .id = 0x100u + (unsigned)st};
                memcpy(info.axis, w.cal[st], sizeof info.axis);
                lh_tracker_set_station_info(t, st, &info);
            }
            sent_ootx = 1;
        }
        lh_hit h[CAP];
        int n = lhs_slot_hits(&w, s, &r, k, h, CAP);
        if (hide >= 0 && ts < hide_until_s) {
            int m = 0;
            for (int i = 0; i < n; i++)
                if (h[i].station != hide)
                    h[m++] = h[i];
            n = m;
        }
        lh_tracker_pose p[2];
        int np = lh_tracker_push(t, h, n, p, 2);
        for (int i = 0; i < np; i++) {
            res.poses++;
            double tp = (double)p[i].ticks / 48e6;
            if (res.first_pose_s < 0)
                res.first_pose_s = tp - (double)t->stats.first_hit_ticks / 48e6;
            if (tp < eval_from_s || ne >= 20000)
                continue;
            /* truth in the tracker's world: W * truth, W = head0_world * truth0^-1 */
            lh_pose tr, inv0 = lh_pose_inverse(&truth0), head0 = {t->world_from_head0.q, {0, 0, 0}};
            lhs_head_pose(s, tp, &tr);
            lh_pose W = lh_pose_compose(&head0, &inv0), exp_pose = lh_pose_compose(&W, &tr);
            double d2 = 0;
            for (int q = 0; q < 3; q++)
                d2 += pow(p[i].world_from_head.p[q] - exp_pose.p[q], 2);
            err[ne++] = 1000 * sqrt(d2);
            double deg = quat_angle_between(p[i].world_from_head.q, exp_pose.q) * 180 / M_PI;
            if (deg > res.max_deg)
                res.max_deg = deg;
        }
    }
    double ss = 0;
    for (int i = 0; i < ne; i++)
        ss += err[i] * err[i];
    res.rms_mm = ne ? sqrt(ss / ne) : INFINITY;
    qsort(err, (size_t)ne, sizeof *err, cmp_double);
    res.p99_mm = ne ? err[(int)(0.99 * (ne - 1))] : INFINITY;
    res.switch_jump_mm = 1000 * t->stats.switch_jump_m;
    for (int st = 0; st < LH_MAX_STATIONS; st++)
        res.stations_placed += t->station[st].calibrated;
    free(t);
    return res;
}

static void test_still_cold_start_and_switch(void **state)
{
    (void)state;
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++) {
        run_result r = run_scene(gen, LHS_STILL, 6.0, 3.0, 3.1, -1, 0);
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
    run_result walk = run_scene(LH_GEN1, LHS_SLOW_WALK, 6.0, 0.0, 1.0, -1, 0);
    run_result turn = run_scene(LH_GEN1, LHS_FAST_TURN, 6.0, 0.0, 1.0, -1, 0);
    run_result refl = run_scene(LH_GEN1, LHS_REFLECTIONS, 6.0, 0.0, 1.0, -1, 0);
    print_message("slow walk %.3f/%.3f mm %.3f deg; fast turn %.3f/%.3f mm %.3f deg; reflections %.3f/%.3f mm\n",
                  walk.rms_mm, walk.p99_mm, walk.max_deg, turn.rms_mm, turn.p99_mm, turn.max_deg, refl.rms_mm,
                  refl.p99_mm);
    assert_true(walk.rms_mm < 1.0);
    assert_true(turn.p99_mm < 5.0);
    assert_true(refl.rms_mm < 1.0);
}

static void test_one_station_and_late_station(void **state)
{
    (void)state;
    run_result one = run_scene(LH_GEN1, LHS_ONE_HIDDEN, 4.0, 0.0, 1.0, -1, 0);
    print_message("one station: %d poses %.3f/%.3f mm\n", one.poses, one.rms_mm, one.p99_mm);
    assert_true(one.poses > 100);
    assert_int_equal(one.stations_placed, 1);
    assert_true(one.rms_mm < 2.0);
    /* station 1 hidden for the first 3 s of a still scene: placed late */
    run_result late = run_scene(LH_GEN1, LHS_STILL, 6.0, 0.0, 5.0, 1, 3.0);
    print_message("late station: %d placed, after %.3f/%.3f mm\n", late.stations_placed, late.rms_mm, late.p99_mm);
    assert_int_equal(late.stations_placed, 2);
    assert_true(late.rms_mm < 1.0);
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
        cmocka_unit_test(test_one_station_and_late_station),
        cmocka_unit_test(test_bad_hits_counted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
