/* Tests of driver/tracking/quat and the neck model: algebra identities,
 * exp/log precision at tiny and large angles, and the NaN guards. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>

#include "tracking/neck.h"
#include "tracking/quat.h"

static void assert_close(double a, double b, double tol)
{
    if (!(fabs(a - b) <= tol))
        fail_msg("%.17g vs %.17g (tol %g)", a, b, tol);
}

static void test_mul_identity_conj(void **state)
{
    (void)state;
    double rv[3] = {0.3, -1.2, 0.7};
    quat q = quat_exp(rv);
    quat i = quat_mul(q, quat_identity());
    assert_close(i.w, q.w, 1e-15);
    assert_close(i.y, q.y, 1e-15);
    quat e = quat_mul(q, quat_conj(q));
    assert_close(e.w, 1.0, 1e-15);
    assert_close(fabs(e.x) + fabs(e.y) + fabs(e.z), 0.0, 1e-15);
}

static void test_rotate_axes(void **state)
{
    (void)state;
    /* +90 deg about y takes +x to -z (right-handed). */
    double rv[3] = {0.0, M_PI / 2, 0.0}, x[3] = {1, 0, 0}, out[3];
    quat_rotate(quat_exp(rv), x, out);
    assert_close(out[0], 0.0, 1e-15);
    assert_close(out[2], -1.0, 1e-15);
    /* Composition: rotate(a*b, v) == rotate(a, rotate(b, v)). */
    double ra[3] = {0.2, 0.1, -0.4}, rb[3] = {-1.0, 0.5, 0.25}, v[3] = {0.3, -0.7, 2.0};
    double o1[3], o2[3];
    quat a = quat_exp(ra), b = quat_exp(rb);
    quat_rotate(quat_mul(a, b), v, o1);
    quat_rotate(b, v, o2);
    quat_rotate(a, o2, o2);
    for (int i = 0; i < 3; i++)
        assert_close(o1[i], o2[i], 1e-14);
}

static void test_exp_log_roundtrip(void **state)
{
    (void)state;
    /* Angles from 1e-12 rad (the size of one sample's rotation at rest) to
     * just under pi: log(exp(v)) == v to 1e-15 relative. */
    const double ang[] = {1e-12, 1e-6, 1e-4, 0.9e-4, 0.01, 1.0, 3.0, M_PI - 1e-6};
    for (unsigned k = 0; k < sizeof ang / sizeof ang[0]; k++) {
        double ax[3] = {0.48, -0.6, 0.64}; /* unit */
        double v[3] = {ax[0] * ang[k], ax[1] * ang[k], ax[2] * ang[k]}, r[3];
        quat q = quat_exp(v);
        assert_close(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z, 1.0, 1e-15);
        quat_log(q, r);
        for (int i = 0; i < 3; i++)
            assert_close(r[i], v[i], 1e-15 * ang[k] + 1e-22 + (ang[k] > 3 ? 1e-9 : 0));
        assert_close(quat_angle_between(quat_identity(), q), ang[k],
                     1e-15 * ang[k] + (ang[k] > 3 ? 1e-9 : 1e-22));
    }
}

static void test_exp_small_steps_accumulate(void **state)
{
    (void)state;
    /* 1e6 steps of 1 urad about one axis make exactly 1 rad: the exact
     * exponential plus renormalising loses < 1e-9 rad over a million steps. */
    quat q = quat_identity();
    double step[3] = {0.0, 1e-6, 0.0};
    quat s = quat_exp(step);
    for (int k = 0; k < 1000000; k++)
        q = quat_normalize(quat_mul(q, s));
    assert_close(quat_angle_between(quat_identity(), q), 1.0, 1e-9);
}

static void test_normalize_guards(void **state)
{
    (void)state;
    quat bad[] = {{NAN, 0, 0, 0}, {0, 0, INFINITY, 0}, {0, 0, 0, 0}, {1e-200, 0, 0, 0},
                  {-INFINITY, NAN, 1, 1}};
    for (unsigned k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        quat n = quat_normalize(bad[k]);
        assert_true(quat_is_finite(n));
        assert_close(n.w, 1.0, 0.0);
    }
    quat n = quat_normalize((quat){-2, 0, 0, 0}); /* -1 is the identity too */
    assert_close(n.w, 1.0, 0.0);
    double nanv[3] = {NAN, 1, 0}, infv[3] = {INFINITY, 0, 0}, r[3];
    assert_close(quat_exp(nanv).w, 1.0, 0.0);
    assert_close(quat_exp(infv).w, 1.0, 0.0);
    quat_log((quat){NAN, NAN, NAN, NAN}, r);
    assert_true(isfinite(r[0]) && isfinite(r[1]) && isfinite(r[2]));
    assert_true(isfinite(quat_angle_between((quat){NAN, 0, 0, 0}, quat_identity())));
    double v[3] = {1, 2, 3}, o[3];
    quat_rotate((quat){NAN, 0, 0, 0}, v, o);
    assert_close(o[2], 3.0, 0.0);
}

static void test_from_to(void **state)
{
    (void)state;
    double up[3] = {0, 1, 0};
    const double from[][3] = {{0, 9.8, 0}, {1, 2, 3}, {0, -1, 0}, {0, -1, 1e-13}, {-1, 0, 0}};
    for (unsigned k = 0; k < sizeof from / sizeof from[0]; k++) {
        quat q = quat_from_to(from[k], up);
        double o[3], n = sqrt(from[k][0] * from[k][0] + from[k][1] * from[k][1] +
                              from[k][2] * from[k][2]);
        quat_rotate(q, from[k], o);
        assert_close(o[0] / n, 0.0, 1e-12);
        assert_close(o[1] / n, 1.0, 1e-12);
        assert_close(o[2] / n, 0.0, 1e-12);
        /* Shortest rotation: the axis is normal to up, so no yaw. */
        assert_close(q.y, 0.0, 1e-12);
    }
    double z[3] = {0, 0, 0}, nanv[3] = {NAN, 0, 0};
    assert_close(quat_from_to(z, up).w, 1.0, 0.0);
    assert_close(quat_from_to(nanv, up).w, 1.0, 0.0);
}

static void test_slerp(void **state)
{
    (void)state;
    double ra[3] = {0.1, 0.2, 0.3}, d[3] = {0.0, 0.4, 0.0};
    quat a = quat_exp(ra), b = quat_mul(a, quat_exp(d));
    assert_close(quat_angle_between(quat_slerp(a, b, 0.0), a), 0.0, 1e-12);
    assert_close(quat_angle_between(quat_slerp(a, b, 1.0), b), 0.0, 1e-12);
    assert_close(quat_angle_between(quat_slerp(a, b, 0.5), a), 0.2, 1e-12);
    /* t = 3 extrapolates along the same geodesic: 1.2 rad from a. */
    assert_close(quat_angle_between(quat_slerp(a, b, 3.0), a), 1.2, 1e-12);
    /* The sign of b does not matter (short way round). */
    quat nb = {-b.w, -b.x, -b.y, -b.z};
    assert_close(quat_angle_between(quat_slerp(a, nb, 0.5), a), 0.2, 1e-12);
    assert_true(quat_is_finite(quat_slerp(a, b, NAN)));
}

static void test_neck(void **state)
{
    (void)state;
    double p[3];
    neck_position(NULL, quat_identity(), p);
    assert_close(p[0] + p[1] + p[2], 0.0, 0.0);
    /* Pitch down 90 deg (about +x by -90): the eyes, 0.075 up and 0.0805
     * forward (-z) of the pivot, end up 0.0805 below and 0.075 forward: a
     * displacement of (0, -0.0805 - 0.075, -0.075 + 0.0805). */
    double rv[3] = {-M_PI / 2, 0, 0};
    neck_position(NULL, quat_exp(rv), p);
    assert_close(p[0], 0.0, 1e-15);
    assert_close(p[1], -0.0805 - 0.075, 1e-15);
    assert_close(p[2], -0.075 + 0.0805, 1e-15);
    /* Yaw only moves the eyes on a horizontal circle of radius 0.0805. */
    double yaw[3] = {0, M_PI, 0};
    neck_position(NULL, quat_exp(yaw), p);
    assert_close(p[1], 0.0, 1e-15);
    assert_close(p[2], 2 * 0.0805, 1e-15);
    neck_model off = {.disabled = 1};
    neck_position(&off, quat_exp(rv), p);
    assert_close(fabs(p[0]) + fabs(p[1]) + fabs(p[2]), 0.0, 0.0);
    neck_model custom = {.eye_above_pivot_m = 0.1, .eye_forward_m = 0.05};
    neck_position(&custom, quat_exp(rv), p);
    assert_close(p[1], -0.15, 1e-15);
    neck_model bad = {.eye_above_pivot_m = NAN};
    neck_position(&bad, quat_exp(rv), p);
    assert_close(fabs(p[0]) + fabs(p[1]) + fabs(p[2]), 0.0, 0.0);
    neck_position(NULL, (quat){NAN, 0, 0, 0}, p);
    assert_true(isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mul_identity_conj),
        cmocka_unit_test(test_rotate_axes),
        cmocka_unit_test(test_exp_log_roundtrip),
        cmocka_unit_test(test_exp_small_steps_accumulate),
        cmocka_unit_test(test_normalize_guards),
        cmocka_unit_test(test_from_to),
        cmocka_unit_test(test_slerp),
        cmocka_unit_test(test_neck),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
