/* Tests of driver/lighthouse/lh_project: the angle conventions of the header
 * at known points, what each calibration term does, the rotor symmetry, and
 * both Jacobians and the phase and tilt derivatives against central
 * differences. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdlib.h>

#include "lighthouse/lh_project.h"

static void assert_close(double a, double b, double tol)
{
    if (!(fabs(a - b) <= tol))
        fail_msg("%.17g vs %.17g (tol %g)", a, b, tol);
}

static double urand(unsigned *s, double lo, double hi)
{
    *s = *s * 1103515245u + 12345u;
    return lo + (hi - lo) * ((*s >> 8) & 0xffffff) / 16777216.0;
}

static lh_axis_cal random_cal(unsigned *s, int gen)
{
    lh_axis_cal c = {0};
    c.phase = (float)urand(s, -0.05, 0.05);
    c.tilt = (float)urand(s, -0.05, 0.05);
    c.curve = (float)urand(s, -0.05, 0.05);
    c.gib_phase = (float)urand(s, -3, 3);
    c.gib_mag = (float)urand(s, -0.01, 0.01);
    if (gen == LH_GEN2) {
        c.ogee_phase = (float)urand(s, -3, 3);
        c.ogee_mag = (float)urand(s, -0.5, 0.5);
    }
    return c;
}

static void test_nominal_conventions(void **state)
{
    (void)state;
    double ahead[3] = {0, 0, -2};
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++)
        for (int ax = 0; ax < 2; ax++)
            assert_close(lh_project_axis(gen, ax, NULL, ahead, NULL), 0.0, 1e-15);
    /* LH1: axis 0 = atan2(-x, -z), axis 1 = atan2(y, -z). */
    double p[3] = {0.3, -0.4, -2.0};
    assert_close(lh_project_axis(LH_GEN1, 0, NULL, p, NULL), atan2(-0.3, 2.0), 1e-15);
    assert_close(lh_project_axis(LH_GEN1, 1, NULL, p, NULL), atan2(-0.4, 2.0), 1e-15);
    /* LH2 on the horizon (y = 0) both planes give the LH1 axis-0 angle; above
     * it plane 0 (tilted +30 deg) comes earlier, plane 1 later, by
     * asin(tan 30 y / |xz|). */
    double h[3] = {0.3, 0.0, -2.0};
    assert_close(lh_project_axis(LH_GEN2, 0, NULL, h, NULL), atan2(-0.3, 2.0), 1e-12);
    assert_close(lh_project_axis(LH_GEN2, 1, NULL, h, NULL), atan2(-0.3, 2.0), 1e-12);
    double up[3] = {0.0, 0.5, -2.0};
    double k = asin(tan(M_PI / 6) * 0.25);
    assert_close(lh_project_axis(LH_GEN2, 0, NULL, up, NULL), -k, 1e-12);
    assert_close(lh_project_axis(LH_GEN2, 1, NULL, up, NULL), k, 1e-12);
    /* Unknown generation or axis. */
    assert_true(isnan(lh_project_axis(3, 0, NULL, p, NULL)));
    assert_true(isnan(lh_project_axis(LH_GEN1, 2, NULL, p, NULL)));
}

static void test_lh1_terms(void **state)
{
    (void)state;
    double p[3] = {0.2, 0.3, -2.0}, X = 0.2, Y = 0.3, Z = 2.0;
    lh_axis_cal c = {.phase = 0.01f};
    assert_close(lh_project_axis(LH_GEN1, 0, &c, p, NULL), atan2(-X, Z) - c.phase, 1e-15);
    c = (lh_axis_cal){.tilt = 0.02f};
    assert_close(lh_project_axis(LH_GEN1, 0, &c, p, NULL),
                 atan2(-X, Z) - asin(c.tilt * Y / hypot(X, Z)), 1e-15);
    assert_close(lh_project_axis(LH_GEN1, 1, &c, p, NULL),
                 atan2(Y, Z) - asin(c.tilt * X / hypot(Y, Z)), 1e-15);
    c = (lh_axis_cal){.curve = 0.03f};
    assert_close(lh_project_axis(LH_GEN1, 1, &c, p, NULL), atan2(Y, Z) + c.curve * pow(atan2(X, Z), 2),
                 1e-15);
    c = (lh_axis_cal){.gib_phase = 1.0f, .gib_mag = 0.004f};
    double b = atan2(Y, Z);
    assert_close(lh_project_axis(LH_GEN1, 1, &c, p, NULL), b + c.gib_mag * sin(b + c.gib_phase), 1e-15);
    /* Far outside the asin's domain the angle stays finite. */
    c = (lh_axis_cal){.tilt = 0.5f};
    double side[3] = {0.01, 40.0, -0.01};
    assert_true(isfinite(lh_project_axis(LH_GEN1, 0, &c, side, NULL)));
}

/* The rotor turns about the station's y: turning the point about y by d
 * (right-handed) moves LH1 axis 0 and both LH2 planes by +d at any elevation:
 * the angle is the rotor's. */
static void test_rotor_symmetry(void **state)
{
    (void)state;
    double p[3] = {0.4, 0.7, -2.5}, d = 0.05, q[3];
    q[0] = cos(d) * p[0] + sin(d) * p[2];
    q[1] = p[1];
    q[2] = -sin(d) * p[0] + cos(d) * p[2];
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++)
        for (int ax = 0; ax < (gen == LH_GEN1 ? 1 : 2); ax++)
            assert_close(lh_project_axis(gen, ax, NULL, q, NULL) - lh_project_axis(gen, ax, NULL, p, NULL),
                         d, 1e-12);
}

static void test_gradient_numeric(void **state)
{
    (void)state;
    unsigned s = 7;
    double worst = 0.0;
    for (int n = 0; n < 400; n++) {
        int gen = n % 2 ? LH_GEN2 : LH_GEN1, ax = (n / 2) % 2;
        lh_axis_cal c = n < 8 ? (lh_axis_cal){0} : random_cal(&s, gen);
        double p[3] = {urand(&s, -1.5, 1.5), urand(&s, -1.2, 1.2), urand(&s, -4.0, -1.0)}, g[3];
        lh_project_axis(gen, ax, &c, p, g);
        for (int i = 0; i < 3; i++) {
            double h = 1e-6, pp[3] = {p[0], p[1], p[2]}, pm[3] = {p[0], p[1], p[2]};
            pp[i] += h;
            pm[i] -= h;
            double num = (lh_project_axis(gen, ax, &c, pp, NULL) - lh_project_axis(gen, ax, &c, pm, NULL)) / (2 * h);
            double e = fabs(num - g[i]);
            if (e > worst)
                worst = e;
            assert_close(g[i], num, 1e-7);
        }
    }
    print_message("worst gradient error %.3g rad/m\n", worst);
}

/* The closed-form derivatives in phase and tilt (lh_project_axis_dterms,
 * what the terms' fit uses) against central differences of the model
 * itself, LH1 with random terms; LH2 refused. */
static void test_dterms_numeric(void **state)
{
    (void)state;
    unsigned s = 11;
    double worst = 0.0;
    for (int n = 0; n < 400; n++) {
        int ax = n % 2;
        lh_axis_cal c = n < 4 ? (lh_axis_cal){0} : random_cal(&s, LH_GEN1);
        double p[3] = {urand(&s, -1.5, 1.5), urand(&s, -1.2, 1.2), urand(&s, -4.0, -1.0)}, d[2];
        assert_int_equal(lh_project_axis_dterms(LH_GEN1, ax, &c, p, &d[0], &d[1]), 0);
        for (int k = 0; k < 2; k++) {
            lh_axis_cal up = c, down = c;
            float *pu = k ? &up.tilt : &up.phase, *pd = k ? &down.tilt : &down.phase;
            *pu += 1e-4f;
            *pd -= 1e-4f;
            double num = (lh_project_axis(LH_GEN1, ax, &up, p, NULL) - lh_project_axis(LH_GEN1, ax, &down, p, NULL)) /
                         ((double)*pu - (double)*pd);
            worst = fmax(worst, fabs(num - d[k]));
            assert_close(d[k], num, 1e-6);
        }
    }
    print_message("worst phase/tilt derivative error %.3g\n", worst);
    double d0, d1, p[3] = {0.1, 0.2, -3.0};
    assert_int_equal(lh_project_axis_dterms(LH_GEN2, 0, &(lh_axis_cal){0}, p, &d0, &d1), -1);
    assert_true(d0 == 0 && d1 == 0);
}

static void test_sensor_jacobian_numeric(void **state)
{
    (void)state;
    unsigned s = 11;
    for (int n = 0; n < 100; n++) {
        int gen = n % 2 ? LH_GEN2 : LH_GEN1, ax = (n / 2) % 2;
        lh_axis_cal c = random_cal(&s, gen);
        double rs[3] = {urand(&s, -0.5, 0.5), urand(&s, -2, 2), urand(&s, -0.3, 0.3)};
        double rh[3] = {urand(&s, -1, 1), urand(&s, -1, 1), urand(&s, -1, 1)};
        lh_pose st = {quat_exp(rs), {urand(&s, -2, 2), 2.0, urand(&s, -2, 2)}};
        /* a headset 2-3 m in front of the station */
        double front[3] = {urand(&s, -0.5, 0.5), urand(&s, -0.5, 0.5), -2.5}, w[3];
        lh_pose_apply(&st, front, w);
        lh_pose hd = {quat_exp(rh), {w[0], w[1], w[2]}};
        double sh[3] = {urand(&s, -0.1, 0.1), urand(&s, -0.1, 0.1), urand(&s, -0.1, 0.1)}, J[6];
        lh_project_sensor(gen, ax, &c, &st, &hd, sh, J);
        for (int i = 0; i < 6; i++) {
            double h = 1e-6, sg[2];
            for (int k = 0; k < 2; k++) {
                lh_pose pp = hd;
                double e = k ? -h : h;
                if (i < 3) {
                    pp.p[i] += e;
                } else {
                    double dv[3] = {0, 0, 0};
                    dv[i - 3] = e;
                    pp.q = quat_mul(quat_exp(dv), hd.q);
                }
                sg[k] = lh_project_sensor(gen, ax, &c, &st, &pp, sh, NULL);
            }
            assert_close(J[i], (sg[0] - sg[1]) / (2 * h), 1e-7);
        }
    }
}

static void test_pose_algebra_and_visibility(void **state)
{
    (void)state;
    double r[3] = {0.3, -0.8, 0.2};
    lh_pose a = {quat_exp(r), {1, 2, 3}};
    lh_pose inv = lh_pose_inverse(&a);
    lh_pose id = lh_pose_compose(&a, &inv);
    assert_close(id.q.w, 1.0, 1e-14);
    for (int i = 0; i < 3; i++)
        assert_close(id.p[i], 0.0, 1e-14);
    /* A station at 2 m height looking along -z; a headset 3 m in front, 1 m
     * below, facing it (headset identity: its +z, "back", points at the
     * station's side). */
    lh_pose st = {quat_identity(), {0, 2, 0}};
    lh_pose hd = {quat_identity(), {0, 1, -3}};
    double s_front[3] = {0, 0, 0.05}, n_back[3] = {0, 0, 1}, n_fwd[3] = {0, 0, -1};
    assert_true(lh_visible(&st, &hd, s_front, n_back, 0.0));
    assert_false(lh_visible(&st, &hd, s_front, n_fwd, 0.0));
    /* behind the station: never */
    lh_pose behind = {quat_identity(), {0, 1, 3}};
    assert_false(lh_visible(&st, &behind, s_front, n_fwd, 0.0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nominal_conventions),
        cmocka_unit_test(test_lh1_terms),
        cmocka_unit_test(test_rotor_symmetry),
        cmocka_unit_test(test_gradient_numeric),
        cmocka_unit_test(test_dterms_numeric),
        cmocka_unit_test(test_sensor_jacobian_numeric),
        cmocka_unit_test(test_pose_algebra_and_visibility),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
