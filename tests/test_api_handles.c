/*
 * The handle table: closed, destroyed, stale, foreign and wrong-kind handles
 * are refused with HMD_ERROR_INVALID_HANDLE without touching freed memory
 * (the ASan build of make check turns any such read into a failure), and a
 * context's destruction closes the devices still open on it.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hmd/hmd.h"
#include "synth_capture.h"

typedef synth_capture fixture;

static int setup(void **state)
{
    synth_options o = {.seed = 3, .profile = SYNTH_PROFILE_STILL, .seconds = 1};
    *state = synth_capture_make(&o);
    return *state ? 0 : -1;
}

static int teardown(void **state)
{
    synth_capture_free(*state);
    return 0;
}

static hmd_device *open_on(hmd_context *ctx, const fixture *f)
{
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = f->path};
    hmd_device *dev = NULL;
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_SUCCESS);
    assert_non_null(dev);
    return dev;
}

/* Every kind of device call on a handle that is not live. */
static void assert_device_refused(hmd_device *dev)
{
    hmd_device_info info = {.size = sizeof info};
    hmd_device_stats st = {.size = sizeof st};
    hmd_imu_sample s;
    hmd_vsync_event v;
    hmd_pose p;
    hmd_timing_info ti = {.size = sizeof ti};
    hmd_fov_tan fov;
    uint32_t n, w, h;
    int64_t ns;
    assert_int_equal(hmd_device_get_info(dev, &info), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_get_stats(dev, &st), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_read_samples(dev, 0, 1, &n, &s), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_read_vsyncs(dev, 1, &n, &v), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_locate(dev, 0, &p), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_set_tracking(dev, NULL), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_predict_vsync(dev, 1, &ns), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_ticks_to_host(dev, 1, &ns), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_get_timing(dev, &ti), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_get_projection_raw(dev, HMD_EYE_LEFT, &fov), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_get_recommended_size(dev, HMD_EYE_LEFT, 1, &w, &h),
                     HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_close(dev), HMD_ERROR_INVALID_HANDLE);
}

static void test_double_close(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device *dev = open_on(ctx, f);
    assert_int_equal(hmd_device_close(dev), HMD_SUCCESS);
    assert_int_equal(hmd_device_close(dev), HMD_ERROR_INVALID_HANDLE);
    assert_device_refused(dev);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

static void test_destroyed_context(void **state)
{
    (void)state;
    hmd_context *ctx;
    char buf[64];
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(ctx), HMD_ERROR_INVALID_HANDLE);
    assert_string_equal(hmd_context_last_error(ctx), "invalid context handle");
    assert_int_equal(hmd_context_copy_last_error(ctx, buf, sizeof buf), HMD_ERROR_INVALID_HANDLE);
    hmd_device *dev = NULL;
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = "/nonexistent"};
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_ERROR_INVALID_HANDLE);
    assert_null(dev);
}

/* A device used after its context is destroyed: the destroy closed it. */
static void test_device_after_context(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device *a = open_on(ctx, f);
    hmd_device *b = open_on(ctx, f);
    uint32_t n;
    hmd_imu_sample s[8];
    assert_int_equal(hmd_device_read_samples(a, 0, 8, &n, s), HMD_SUCCESS);
    assert_true(n > 0);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
    assert_device_refused(a);
    assert_device_refused(b);
}

/* Devices of one context survive the destruction of another. */
static void test_other_context_untouched(void **state)
{
    fixture *f = *state;
    hmd_context *c1, *c2;
    assert_int_equal(hmd_context_create(NULL, &c1), HMD_SUCCESS);
    assert_int_equal(hmd_context_create(NULL, &c2), HMD_SUCCESS);
    hmd_device *d1 = open_on(c1, f);
    hmd_device *d2 = open_on(c2, f);
    assert_int_equal(hmd_context_destroy(c1), HMD_SUCCESS);
    assert_device_refused(d1);
    hmd_device_info info = {.size = sizeof info};
    assert_int_equal(hmd_device_get_info(d2, &info), HMD_SUCCESS);
    assert_int_equal(strncmp(info.serial, "LHR-SYNTH", 9), 0);
    assert_int_equal(hmd_device_close(d2), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(c2), HMD_SUCCESS);
}

/* Closing a context's newest, oldest and a middle device, with another
 * context's devices opened in between, leaves the rest for the destroy to
 * close; the other context's devices stay live. */
static void test_destroy_after_closes(void **state)
{
    fixture *f = *state;
    hmd_context *c1, *c2;
    assert_int_equal(hmd_context_create(NULL, &c1), HMD_SUCCESS);
    assert_int_equal(hmd_context_create(NULL, &c2), HMD_SUCCESS);
    hmd_device *a[5], *b[5];
    for (int i = 0; i < 5; i++) {
        a[i] = open_on(c1, f);
        b[i] = open_on(c2, f);
    }
    assert_int_equal(hmd_device_close(a[4]), HMD_SUCCESS);
    assert_int_equal(hmd_device_close(a[0]), HMD_SUCCESS);
    assert_int_equal(hmd_device_close(a[2]), HMD_SUCCESS);
    assert_int_equal(hmd_device_close(b[1]), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(c1), HMD_SUCCESS);
    hmd_device_info info = {.size = sizeof info};
    for (int i = 0; i < 5; i++) {
        assert_device_refused(a[i]);
        if (i != 1)
            assert_int_equal(hmd_device_get_info(b[i], &info), HMD_SUCCESS);
    }
    assert_int_equal(hmd_device_close(b[3]), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(c2), HMD_SUCCESS);
    for (int i = 0; i < 5; i++)
        assert_device_refused(b[i]);
}

/* A stale handle stays stale when later opens reuse memory and slots. */
static void test_stale_after_reuse(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device *old = open_on(ctx, f);
    assert_int_equal(hmd_device_close(old), HMD_SUCCESS);
    for (int i = 0; i < 8; i++) {
        hmd_device *dev = open_on(ctx, f);
        assert_ptr_not_equal(dev, old);
        assert_int_equal(hmd_device_close(old), HMD_ERROR_INVALID_HANDLE);
        hmd_device_info info = {.size = sizeof info};
        assert_int_equal(hmd_device_get_info(dev, &info), HMD_SUCCESS);
        assert_int_equal(hmd_device_close(dev), HMD_SUCCESS);
    }
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

/* Foreign values and handles of the other kind. */
static void test_foreign_handles(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device *dev = open_on(ctx, f);
    uint64_t garbage[32];
    memset(garbage, 0xa5, sizeof garbage);
    assert_device_refused((hmd_device *)garbage);
    assert_device_refused((hmd_device *)ctx);
    assert_device_refused((hmd_device *)(uintptr_t)1);
    assert_device_refused((hmd_device *)(uintptr_t)((uintptr_t)dev + 1));
    assert_int_equal(hmd_context_destroy((hmd_context *)dev), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_context_destroy((hmd_context *)garbage), HMD_ERROR_INVALID_HANDLE);
    hmd_device_info info = {.size = sizeof info};
    assert_int_equal(hmd_device_get_info(dev, &info), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

typedef struct closer {
    hmd_device *dev;
    hmd_result r;
} closer;

static void *close_it(void *arg)
{
    closer *c = arg;
    c->r = hmd_device_close(c->dev);
    return NULL;
}

/* Two threads closing the same device: exactly one frees it. */
static void test_concurrent_double_close(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    for (int round = 0; round < 4; round++) {
        hmd_device *dev = open_on(ctx, f);
        closer c[2] = {{dev, 1}, {dev, 1}};
        pthread_t t[2];
        for (int i = 0; i < 2; i++)
            assert_int_equal(pthread_create(&t[i], NULL, close_it, &c[i]), 0);
        for (int i = 0; i < 2; i++)
            pthread_join(t[i], NULL);
        assert_true((c[0].r == HMD_SUCCESS) != (c[1].r == HMD_SUCCESS));
        assert_true(c[0].r == HMD_ERROR_INVALID_HANDLE || c[1].r == HMD_ERROR_INVALID_HANDLE);
    }
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

typedef struct closer_pair {
    hmd_device *dev[2];
    hmd_result r[2];
} closer_pair;

static void *close_two(void *arg)
{
    closer_pair *c = arg;
    for (int i = 0; i < 2; i++)
        c->r[i] = hmd_device_close(c->dev[i]);
    return NULL;
}

/* Threads closing different devices of one context at once (each close
 * takes its device out of the context's list), then the destroy. */
static void test_concurrent_closes(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    closer_pair c[3];
    hmd_device *kept = open_on(ctx, f);
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 2; i++) {
            c[k].dev[i] = open_on(ctx, f);
            c[k].r[i] = HMD_ERROR_INVALID_HANDLE;
        }
    pthread_t t[3];
    for (int k = 0; k < 3; k++)
        assert_int_equal(pthread_create(&t[k], NULL, close_two, &c[k]), 0);
    for (int k = 0; k < 3; k++)
        pthread_join(t[k], NULL);
    hmd_device_info info = {.size = sizeof info};
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 2; i++) {
            assert_int_equal(c[k].r[i], HMD_SUCCESS);
            assert_device_refused(c[k].dev[i]);
        }
    assert_int_equal(hmd_device_get_info(kept, &info), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
    assert_device_refused(kept);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_double_close),
        cmocka_unit_test(test_destroyed_context),
        cmocka_unit_test(test_device_after_context),
        cmocka_unit_test(test_other_context_untouched),
        cmocka_unit_test(test_destroy_after_closes),
        cmocka_unit_test(test_stale_after_reuse),
        cmocka_unit_test(test_foreign_handles),
        cmocka_unit_test(test_concurrent_double_close),
        cmocka_unit_test(test_concurrent_closes),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
