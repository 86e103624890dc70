/*
 * The documented ranges of the public API's time, frame, scale, pacing and
 * timeout arguments: inside them the calls answer, outside they return
 * HMD_ERROR_INVALID_ARGUMENT with the range in the message (and the UBSan
 * build of make check fails on any overflow on the way).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "hmd/hmd.h"
#include "synth_capture.h"

static int setup(void **state)
{
    synth_options o = {.seed = 5, .profile = SYNTH_PROFILE_LOOK_AROUND, .seconds = 2};
    *state = synth_capture_make(&o);
    return *state ? 0 : -1;
}

static int teardown(void **state)
{
    synth_capture_free(*state);
    return 0;
}

/* A device with every sample of the capture read. */
static hmd_device *open_read(const synth_capture *f, hmd_context **ctx, hmd_imu_sample *last)
{
    assert_int_equal(hmd_context_create(NULL, ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = f->path};
    hmd_device *dev = NULL;
    assert_int_equal(hmd_device_open(*ctx, &oi, &dev), HMD_SUCCESS);
    hmd_imu_sample s[512];
    uint32_t n;
    size_t total = 0;
    while (hmd_device_read_samples(dev, 0, 512, &n, s) == HMD_SUCCESS && n > 0) {
        *last = s[n - 1];
        total += n;
    }
    assert_true(total > 1000);
    return dev;
}

static void assert_refused(hmd_context *ctx, hmd_result r, const char *needle)
{
    assert_int_equal(r, HMD_ERROR_INVALID_ARGUMENT);
    const char *msg = hmd_context_last_error(ctx);
    if (!strstr(msg, needle) || !strstr(msg, "outside"))
        fail_msg("message \"%s\" lacks \"%s\" or the range", msg, needle);
}

static void test_locate_range(void **state)
{
    hmd_context *ctx;
    hmd_imu_sample last;
    hmd_device *dev = open_read(*state, &ctx, &last);
    hmd_pose p;
    assert_refused(ctx, hmd_device_locate(dev, INT64_MIN, &p), "at_ns");
    assert_refused(ctx, hmd_device_locate(dev, -1, &p), "at_ns");
    assert_refused(ctx, hmd_device_locate(dev, INT64_MAX, &p), "at_ns");
    assert_refused(ctx, hmd_device_locate(dev, last.sample_ns + 3700000000000LL, &p), "at_ns");
    /* Inside: the newest sample, 20 ms ahead, and 30 min ahead (clamped to 1 s). */
    assert_int_equal(hmd_device_locate(dev, last.sample_ns, &p), HMD_SUCCESS);
    assert_true(p.flags & HMD_POSE_VALID);
    assert_int_equal(hmd_device_locate(dev, last.sample_ns + 20000000, &p), HMD_SUCCESS);
    assert_true(p.flags & HMD_POSE_PREDICTED);
    assert_int_equal(hmd_device_locate(dev, last.sample_ns + 1800000000000LL, &p), HMD_SUCCESS);
    double norm = 0;
    for (int i = 0; i < 4; i++)
        norm += p.orientation[i] * p.orientation[i];
    assert_true(fabs(norm - 1) < 1e-9);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

static void test_vsync_frame_range(void **state)
{
    hmd_context *ctx;
    hmd_imu_sample last;
    hmd_device *dev = open_read(*state, &ctx, &last);
    double since;
    uint64_t frame;
    assert_true(hmd_device_time_since_last_vsync(dev, &since, &frame) >= 0);
    int64_t ns, prev;
    assert_refused(ctx, hmd_device_predict_vsync(dev, 1ull << 62, &ns), "frame");
    assert_refused(ctx, hmd_device_predict_vsync(dev, UINT64_MAX, &ns), "frame");
    assert_refused(ctx, hmd_device_photon_time(dev, 1ull << 62, &ns), "frame");
    assert_refused(ctx, hmd_device_predict_vsync(dev, frame + (1ull << 20) + 1, &ns), "frame");
    /* Inside, the vblanks are in order and an hour ahead is still after now. */
    assert_true(hmd_device_predict_vsync(dev, frame, &prev) >= 0);
    assert_true(hmd_device_predict_vsync(dev, frame + 1, &ns) >= 0);
    assert_true(ns > prev);
    assert_true(hmd_device_predict_vsync(dev, frame + (1ull << 20), &ns) >= 0);
    assert_true(ns > prev + 3600000000000LL);
    assert_true(hmd_device_photon_time(dev, frame + 1, &ns) >= 0);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

static void test_ticks_range(void **state)
{
    hmd_context *ctx;
    hmd_imu_sample last;
    hmd_device *dev = open_read(*state, &ctx, &last);
    int64_t ns, ns0;
    assert_refused(ctx, hmd_device_ticks_to_host(dev, UINT64_MAX, &ns), "ticks");
    assert_refused(ctx, hmd_device_ticks_to_host(dev, last.ticks + 3600ull * 48000000ull + 1, &ns),
                   "ticks");
    assert_int_equal(hmd_device_ticks_to_host(dev, last.ticks, &ns0), HMD_SUCCESS);
    assert_true(llabs(ns0 - last.sample_ns) < 5000000); /* the sample's own mapping, within 5 ms */
    assert_int_equal(hmd_device_ticks_to_host(dev, last.ticks + 48000000, &ns), HMD_SUCCESS);
    assert_true(llabs(ns - ns0 - 1000000000LL) < 1000000); /* one second later, within 1 ms */
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

static void test_recommended_size_range(void **state)
{
    hmd_context *ctx;
    hmd_imu_sample last;
    hmd_device *dev = open_read(*state, &ctx, &last);
    uint32_t w = 7, h = 7, w1, h1;
    assert_refused(ctx, hmd_device_get_recommended_size(dev, HMD_EYE_LEFT, 1e-300, &w, &h), "scale");
    assert_refused(ctx, hmd_device_get_recommended_size(dev, HMD_EYE_LEFT, -1, &w, &h), "scale");
    assert_refused(ctx, hmd_device_get_recommended_size(dev, HMD_EYE_LEFT, NAN, &w, &h), "scale");
    assert_refused(ctx, hmd_device_get_recommended_size(dev, HMD_EYE_LEFT, 17, &w, &h), "scale");
    assert_int_equal(hmd_device_get_recommended_size(dev, HMD_EYE_LEFT, 0, &w1, &h1), HMD_SUCCESS);
    assert_int_equal(hmd_device_get_recommended_size(dev, HMD_EYE_LEFT, 0.05, &w, &h), HMD_SUCCESS);
    assert_true(w >= 20 && h >= 20);
    assert_true(abs((int)w - (int)lround(w1 * 0.05)) <= 1);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

static void test_open_and_read_arguments(void **state)
{
    synth_capture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device *dev = NULL;
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = f->path, .pacing = (hmd_pacing)42};
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(hmd_context_last_error(ctx), "pacing 42"));
    assert_null(dev);
    oi.pacing = HMD_PACING_FAST;
    oi.usb_bus = -3;
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_ERROR_INVALID_ARGUMENT);
    oi.usb_bus = 0;
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_SUCCESS);
    hmd_imu_sample s[4];
    uint32_t n = 9;
    assert_refused(ctx, hmd_device_read_samples(dev, -5, 4, &n, s), "timeout_ms");
    assert_int_equal(hmd_device_read_samples(dev, 0, 4, &n, s), HMD_SUCCESS);
    assert_true(n > 0);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_locate_range),
        cmocka_unit_test(test_vsync_frame_range),
        cmocka_unit_test(test_ticks_range),
        cmocka_unit_test(test_recommended_size_range),
        cmocka_unit_test(test_open_and_read_arguments),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
