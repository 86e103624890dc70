/*
 * The default fusion against optical truth: the four BROAD trials of
 * $HMD_CAPTURES/broad (captures/broad/README.md), scored over their moving
 * samples as ../shared/tools/inclination_score.py scores them
 * (tools/lib/incl_eval.h). Skipped, with a message, where the folder is
 * absent.
 *
 * Bounds: VQF's scores (6D, fed the same clipped signal) on trials 11, 12
 * and 24 (0.420, 0.254 and 0.602 deg), and the 2.0 deg RMS and
 * 10 deg worst sample on the fast trial, whose accelerometer clips at 4 g
 * (VQF 5.91 deg). The measured values are in the commit messages.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "incl_eval.h"

typedef struct trial_bound {
    double rms_deg, max_deg;
} trial_bound;

static const trial_bound bounds[INCL_TRIAL_COUNT] = {
    {0.420, 3.0}, {0.254, 2.0}, {2.0, 10.0}, {0.602, 4.0}};

static void test_broad_trials(void **state)
{
    (void)state;
    char dir[1024];
    if (!incl_trials_dir(dir, sizeof dir)) {
        print_message("%s: no BROAD trials there, skipped\n", dir);
        skip();
    }
    for (int i = 0; i < INCL_TRIAL_COUNT; i++) {
        incl_trial t;
        char err[1400];
        if (incl_trial_load(&t, dir, incl_trial_names[i], err, sizeof err) != 0)
            fail_msg("%s", err);
        incl_score sc;
        assert_int_equal(incl_trial_score(&t, FUSION_DEFAULT, &sc), 0);
        print_message("%s: %zu moving samples, inclination RMSE %.6f deg, mean %.6f, max %.6f\n",
                      t.name, sc.scored, sc.rms_deg, sc.mean_deg, sc.max_deg);
        /* Every moving sample has its truth (the trials mark ~35k each). */
        assert_true(sc.scored == t.n_moving && sc.scored > 30000);
        if (!(sc.rms_deg <= bounds[i].rms_deg) || !(sc.max_deg < bounds[i].max_deg))
            fail_msg("%s: inclination RMSE %.3f deg (bound %.3f), max %.2f (bound %.1f)", t.name,
                     sc.rms_deg, bounds[i].rms_deg, sc.max_deg, bounds[i].max_deg);
        incl_trial_free(&t);
    }
}

/* The scorer itself: a known tilt scores exactly that, heading does not
 * count. */
static void test_incl_angle(void **state)
{
    (void)state;
    double a = 0.3, h = 1.1;
    quat tilt = {cos(a / 2), sin(a / 2), 0, 0};
    quat yaw = {cos(h / 2), 0, sin(h / 2), 0};
    assert_true(fabs(incl_angle_deg(tilt, quat_identity()) - a * 180 / M_PI) < 1e-9);
    assert_true(fabs(incl_angle_deg(quat_mul(yaw, tilt), tilt)) < 1e-9);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_incl_angle),
        cmocka_unit_test(test_broad_trials),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
