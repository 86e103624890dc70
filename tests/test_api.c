/*
 * The public API's contract without a capture: handles, arguments, result
 * strings, versions, and the live path with no headset plugged in.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hmd/hmd.h"

static void test_result_strings(void **state)
{
    (void)state;
    assert_string_equal(hmd_result_string(HMD_SUCCESS), "HMD_SUCCESS");
    assert_string_equal(hmd_result_string(HMD_ERROR_TRUNCATED), "HMD_ERROR_TRUNCATED");
    assert_string_equal(hmd_result_string((hmd_result)-999), "HMD_ERROR_UNKNOWN_RESULT");
    /* Every code from -17 to 3 has a name of its own. */
    for (int a = -17; a <= 3; a++)
        for (int b = a + 1; b <= 3; b++)
            assert_string_not_equal(hmd_result_string((hmd_result)a), hmd_result_string((hmd_result)b));
    assert_int_equal(hmd_version(), HMD_VERSION);
    assert_int_equal(HMD_VERSION >> 22, HMD_VERSION_MAJOR);
}

static void test_context_lifecycle(void **state)
{
    (void)state;
    hmd_context *ctx = NULL;
    assert_int_equal(hmd_context_create(NULL, NULL), HMD_ERROR_INVALID_ARGUMENT);
    /* A refused info still gives a context, which holds the reason. */
    hmd_context_create_info wrong = {.size = sizeof wrong, .api_version = HMD_MAKE_VERSION(7, 0, 0)};
    assert_int_equal(hmd_context_create(&wrong, &ctx), HMD_ERROR_UNSUPPORTED);
    assert_non_null(strstr(hmd_context_last_error(ctx), "api_version 7.0.0;"));
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
    ctx = NULL;
    hmd_context_create_info ok = {.size = sizeof ok, .api_version = HMD_VERSION};
    assert_int_equal(hmd_context_create(&ok, &ctx), HMD_SUCCESS);
    assert_string_equal(hmd_context_last_error(ctx), "");
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(NULL), HMD_ERROR_INVALID_HANDLE);
    assert_string_equal(hmd_context_last_error(NULL), "invalid context handle");
}

static void test_bad_handles(void **state)
{
    (void)state;
    /* A handle of the wrong kind, or garbage: refused, not dereferenced blindly. */
    uint32_t garbage[64] = {0};
    hmd_device *fake = (hmd_device *)garbage;
    hmd_device_info info = {.size = sizeof info};
    hmd_device_stats st = {.size = sizeof st};
    uint32_t n = 7;
    hmd_imu_sample s;
    hmd_vsync_event v;
    assert_int_equal(hmd_device_close(NULL), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_close(fake), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_get_info(fake, &info), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_get_stats(NULL, &st), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_read_samples(fake, 0, 1, &n, &s), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_read_vsyncs(NULL, 1, &n, &v), HMD_ERROR_INVALID_HANDLE);
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device *dev = (hmd_device *)0x1;
    assert_int_equal(hmd_device_open(NULL, NULL, &dev), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_open((hmd_context *)garbage, NULL, &dev), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_open(ctx, NULL, NULL), HMD_ERROR_INVALID_ARGUMENT);
    hmd_device_open_info no_path = {.size = sizeof no_path, .source = HMD_SOURCE_REPLAY};
    assert_int_equal(hmd_device_open(ctx, &no_path, &dev), HMD_ERROR_INVALID_ARGUMENT);
    assert_null(dev);
    assert_non_null(strstr(hmd_context_last_error(ctx), "path"));
    hmd_device_open_info bad_source = {.size = sizeof bad_source, .source = (hmd_source)9, .path = "x"};
    assert_int_equal(hmd_device_open(ctx, &bad_source, &dev), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

static void test_missing_file(void **state)
{
    (void)state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = "/nonexistent/capture.pcap"};
    hmd_device *dev = NULL;
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_ERROR_IO);
    assert_null(dev);
    assert_non_null(strstr(hmd_context_last_error(ctx), "/nonexistent/capture.pcap"));
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

static void test_live_without_headset(void **state)
{
    (void)state;
    /* No headset is plugged into a test machine: a clean NO_HEADSET. */
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi};
    hmd_device *dev = NULL;
    hmd_result r = hmd_device_open(ctx, &oi, &dev);
    if (r == HMD_SUCCESS) {
        print_message("a live headset is plugged in: skipping the no-headset check\n");
        hmd_device_close(dev);
    } else {
        assert_int_equal(r, HMD_ERROR_NO_HEADSET);
        assert_null(dev);
        assert_true(strlen(hmd_context_last_error(ctx)) > 10);
    }
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_result_strings),
        cmocka_unit_test(test_context_lifecycle),
        cmocka_unit_test(test_bad_handles),
        cmocka_unit_test(test_missing_file),
        cmocka_unit_test(test_live_without_headset),
    };
    return cmocka_run_group_tests_name("api", tests, NULL, NULL);
}
