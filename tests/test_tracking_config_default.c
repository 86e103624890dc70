/*
 * config_default: zero, negative and non-finite fields take the default;
 * positive finite ones, however small or large, are kept.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <float.h>
#include <math.h>

#include "tracking/config_default.h"

static void test_default_taken(void **state)
{
    (void)state;
    const double bad[] = {0.0, -0.0, -1.0, -DBL_MIN, NAN, -NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_true(config_default(bad[i], 0.25) == 0.25);
}

static void test_value_kept(void **state)
{
    (void)state;
    const double good[] = {DBL_TRUE_MIN, DBL_MIN, 1e-9, 0.5, 12.0, DBL_MAX};
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++)
        assert_true(config_default(good[i], 0.25) == good[i]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_taken),
        cmocka_unit_test(test_value_kept),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
