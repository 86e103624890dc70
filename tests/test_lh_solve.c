/* Tests of driver/lighthouse/lh_solve: each solver on synthetic hits from
 * lh_project with a known pose (LH1 and LH2, calibrated stations), within
 * stated bounds; outliers and facing-away hits rejected; bad input counted. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "lh_synth_hits.h"
#include "lighthouse/lh_solve.h"

#define CAP 512

/* One full cycle of hits (LH1: 4 slots, LH2: 2) starting at slot k0. */
static int cycle_hits(const lhs_world *w, lhs_scene s, synth_rng *r, int64_t k0, lh_hit *h)
{
    int n = 0, slots = w->gen == LH_GEN1 ? 4 : 2;
    for (int k = 0; k < slots; k++)
        n += lhs_slot_hits(w, s, r, k0 + k, h + n, CAP - n);
    return n;
}

/* A calibrated LH1 world, its scene, one still cycle of hits and the truth. */
static int still_cycle(uint64_t seed, lhs_world *w, lh_scene *sc, lh_hit *h, lh_pose *truth)
{
    lhs_world_init(w, LH_GEN1, seed, 1);
    lhs_world_scene(w, sc);
    synth_rng r;
    synth_rng_seed(&r, seed, seed);
    lhs_head_pose(LHS_STILL, 0.0, truth);
    return cycle_hits(w, LHS_STILL, &r, 0, h);
}

static double pos_err_mm(const lh_pose *a, const lh_pose *b)
{
    return 1000.0 * sqrt(pow(a->p[0] - b->p[0], 2) + pow(a->p[1] - b->p[1], 2) + pow(a->p[2] - b->p[2], 2));
}

static double ang_err_deg(const lh_pose *a, const lh_pose *b) { return quat_angle_between(a->q, b->q) * 180 / M_PI; }

static void test_plane_contains_nominal_point(void **state)
{
    (void)state;
    double p[3] = {0.3, -0.2, -2.4}, n[3];
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++)
        for (int ax = 0; ax < 2; ax++) {
            double a = lh_project_axis(gen, ax, NULL, p, NULL);
            assert_int_equal(lh_hit_plane(gen, ax, a, n), 0);
            assert_true(fabs(n[0] * p[0] + n[1] * p[1] + n[2] * p[2]) < 1e-12);
        }
    assert_int_equal(lh_hit_plane(3, 0, 0.0, n), -1);
}

/* Noiseless, nominal: the linear solve is exact. */
static void test_linear_exact(void **state)
{
    (void)state;
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++) {
        lhs_world w;
        lhs_world_init(&w, gen, 1, 0);
        w.sigma_rad = 0.0;
        lh_scene sc;
        lhs_world_scene(&w, &sc);
        synth_rng r;
        synth_rng_seed(&r, 1, 1);
        lh_hit h[CAP];
        int n = cycle_hits(&w, LHS_STILL, &r, 0, h);
        lh_solve_opts o = {.solver = LH_SOLVER_LINEAR};
        lh_solution sol;
        assert_int_equal(lh_solve(&sc, h, n, NULL, &o, &sol, NULL), 0);
        lh_pose truth;
        lhs_head_pose(LHS_STILL, 0.0, &truth);
        assert_true(pos_err_mm(&sol.world_from_head, &truth) < 1e-3);
        assert_true(ang_err_deg(&sol.world_from_head, &truth) < 1e-4);
    }
}

/* Calibrated stations, realistic noise: LM from a cold start within 1 mm and
 * 0.1 deg on one cycle of the still scene (20 seeds); the nominal model on
 * the same hits is off by more (what the calibration buys). */
static void test_lm_calibrated_within_bounds(void **state)
{
    (void)state;
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++) {
        double worst = 0.0, worst_nominal = 0.0, worst_deg = 0.0;
        for (int seed = 1; seed <= 20; seed++) {
            lhs_world w;
            lhs_world_init(&w, gen, (uint64_t)seed, 1);
            lh_scene sc;
            lhs_world_scene(&w, &sc);
            synth_rng r;
            synth_rng_seed(&r, (uint64_t)seed, 2);
            lh_hit h[CAP];
            int n = cycle_hits(&w, LHS_STILL, &r, 0, h);
            lh_pose truth;
            lhs_head_pose(LHS_STILL, 0.0, &truth);
            lh_solution sol;
            assert_int_equal(lh_solve(&sc, h, n, NULL, NULL, &sol, NULL), 0);
            assert_true(sol.ok);
            assert_int_equal(sol.stations, 2);
            assert_true(sol.residual_rad < 4 * w.sigma_rad);
            worst = fmax(worst, pos_err_mm(&sol.world_from_head, &truth));
            worst_deg = fmax(worst_deg, ang_err_deg(&sol.world_from_head, &truth));
            lh_solve_opts nom = {.nominal = 1, .max_residual_rad = 1.0, .gate_rad = 1.0};
            assert_int_equal(lh_solve(&sc, h, n, NULL, &nom, &sol, NULL), 0);
            worst_nominal = fmax(worst_nominal, pos_err_mm(&sol.world_from_head, &truth));
        }
        print_message("gen %d: LM worst %.3f mm %.4f deg; nominal model %.1f mm\n", gen, worst, worst_deg,
                      worst_nominal);
        assert_true(worst < 1.0);
        assert_true(worst_deg < 0.1);
        assert_true(worst_nominal > 5.0 * worst);
    }
}

/* Reflections: LM gates them and stays within 1 mm; plain GN is pulled off. */
static void test_outliers_rejected(void **state)
{
    (void)state;
    lhs_world w;
    lh_scene sc;
    lh_hit h[CAP];
    lh_pose truth;
    int n = still_cycle(3, &w, &sc, h, &truth);
    /* four reflections: a true sensor and sweep, a late angle */
    for (int i = 0; i < 4; i++) {
        h[n] = h[3 * i];
        h[n].angle_rad += 0.05 + 0.02 * i;
        n++;
    }
    lh_solution lm, gn;
    uint8_t used[CAP];
    assert_int_equal(lh_solve(&sc, h, n, NULL, NULL, &lm, used), 0);
    assert_true(lm.ok);
    assert_true(lm.rejected >= 4);
    for (int i = n - 4; i < n; i++)
        assert_int_equal(used[i], 0);
    lh_solve_opts o = {.solver = LH_SOLVER_GN, .max_residual_rad = 1.0};
    assert_int_equal(lh_solve(&sc, h, n, NULL, &o, &gn, NULL), 0);
    double e_lm = pos_err_mm(&lm.world_from_head, &truth), e_gn = pos_err_mm(&gn.world_from_head, &truth);
    print_message("4 reflections: LM %.3f mm (%d rejected), GN %.1f mm\n", e_lm, lm.rejected, e_gn);
    assert_true(e_lm < 1.0);
    assert_true(e_gn > 5.0);
}

/* A hit on a sensor facing away from its station is light from elsewhere. */
static void test_facing_away_rejected(void **state)
{
    (void)state;
    lhs_world w;
    lh_scene sc;
    lh_hit h[CAP];
    lh_pose truth;
    int n = still_cycle(4, &w, &sc, h, &truth);
    /* a sensor facing away from station 0 */
    int away = -1;
    for (int i = 0; i < w.model.count && away < 0; i++)
        if (!lh_visible(&w.world_from_station[0], &truth, w.model.pos_m[i], w.model.normal[i], 0.0))
            away = i;
    assert_true(away >= 0);
    h[n] = h[0];
    h[n].sensor = (uint8_t)away;
    h[n].angle_rad = lh_project_sensor(LH_GEN1, h[0].axis, &w.cal[0][h[0].axis], &w.world_from_station[0], &truth,
                                       w.model.pos_m[away], NULL);
    h[n].station = 0;
    n++;
    lh_solution sol;
    assert_int_equal(lh_solve(&sc, h, n, NULL, NULL, &sol, NULL), 0);
    assert_true(sol.ok);
    assert_int_equal(sol.facing_away, 1);
}

/* A cold start from few hits of one station (a boot from one moving
 * window) with one lone reflection among them: light on a sensor facing
 * away, at an angle near another sensor's. The linear solve has nothing to
 * judge it by; the hit must be left out (gated), never become the pose. */
static void test_cold_start_reflection(void **state)
{
    (void)state;
    lhs_world w;
    lh_scene sc;
    lh_hit all[CAP], h[CAP];
    lh_pose truth;
    int na = still_cycle(9, &w, &sc, all, &truth), n = 0, per_axis[2] = {0, 0};
    sc.st[1].known = 0;
    for (int i = 0; i < na; i++)
        if (all[i].station == 0 && per_axis[all[i].axis] < 8)
            h[n++] = all[i], per_axis[all[i].axis]++;
    assert_int_equal(n, 16);
    int away = -1;
    for (int i = 0; i < w.model.count && away < 0; i++)
        if (!lh_visible(&w.world_from_station[0], &truth, w.model.pos_m[i], w.model.normal[i], 0.0))
            away = i;
    assert_true(away >= 0);
    lh_solution clean;
    assert_int_equal(lh_solve(&sc, h, n, NULL, NULL, &clean, NULL), 0);
    assert_true(clean.ok);
    int worst = 0;
    double worst_mm = 0;
    for (int k = 0; k < n; k++) {
        lh_hit t[CAP];
        memcpy(t, h, (size_t)n * sizeof *t);
        t[n] = h[k];
        t[n].sensor = (uint8_t)away;
        t[n].angle_rad = h[k].angle_rad - 0.03;
        uint8_t verdict[CAP];
        memset(verdict, LH_HIT_USED, sizeof verdict);
        lh_solve_opts o = {.verdict = verdict};
        lh_solution sol;
        assert_int_equal(lh_solve(&sc, t, n + 1, NULL, &o, &sol, NULL), 0);
        assert_true(sol.ok);
        assert_int_not_equal(verdict[n], LH_HIT_USED);
        assert_true(sol.rejected >= 1);
        double e = pos_err_mm(&sol.world_from_head, &clean.world_from_head);
        if (e > worst_mm)
            worst_mm = e, worst = k;
    }
    print_message("%d hits (%.3f mm from the truth) + a reflection beside each in turn: at most %.4f mm from the "
                  "pose without it (beside hit %d)\n",
                  n, pos_err_mm(&clean.world_from_head, &truth), worst_mm, worst);
    assert_true(worst_mm < 0.01);
}

static void test_bad_input(void **state)
{
    (void)state;
    lhs_world w;
    lh_scene sc;
    lh_hit h[CAP];
    lh_pose truth;
    int n = still_cycle(5, &w, &sc, h, &truth);
    h[n] = h[0], h[n].sensor = 200, n++;           /* past the model */
    h[n] = h[1], h[n].angle_rad = NAN, n++;         /* not a number */
    h[n] = h[2], h[n].station = 9, n++;             /* unknown station */
    h[n] = h[3], h[n].gen = LH_GEN2, n++;           /* other generation */
    lh_solution sol;
    assert_int_equal(lh_solve(&sc, h, n, NULL, NULL, &sol, NULL), 0);
    assert_true(sol.ok);
    assert_true(sol.rejected >= 4);
    /* Too few hits: no pose, no crash. */
    assert_int_equal(lh_solve(&sc, h, 5, NULL, NULL, &sol, NULL), -1);
    assert_false(sol.ok);
    assert_int_equal(lh_solve(&sc, NULL, 0, NULL, NULL, &sol, NULL), -1);
    /* No station known: nothing to solve against. */
    sc.st[0].known = sc.st[1].known = 0;
    assert_int_equal(lh_solve(&sc, h, n, NULL, NULL, &sol, NULL), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plane_contains_nominal_point),
        cmocka_unit_test(test_linear_exact),
        cmocka_unit_test(test_lm_calibrated_within_bounds),
        cmocka_unit_test(test_outliers_rejected),
        cmocka_unit_test(test_facing_away_rejected),
        cmocka_unit_test(test_cold_start_reflection),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
