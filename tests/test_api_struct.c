/*
 * The size field of the public structs (driver/api/api_struct.h): for each
 * struct the caller fills, a zero or too small size is refused with a
 * message naming the sizeof to set, a newer header's larger struct is taken
 * when its unknown bytes are zero and refused when one is set; for each one
 * the library fills (info, stats, timing, eye optics), a too small size is refused with nothing written, and
 * no size makes it write past the caller's struct (a canary after it; the
 * ASan build of make check also fails any such write, as every struct here
 * is its own exact heap block).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hmd/hmd.h"
#include "synth_capture.h"

typedef synth_capture fixture;

#define CANARY 0xa5
#define TAIL 16

static int setup(void **state)
{
    synth_options o = {.seed = 5, .profile = SYNTH_PROFILE_STILL, .seconds = 1};
    *state = synth_capture_make(&o);
    return *state ? 0 : -1;
}

static int teardown(void **state)
{
    synth_capture_free(*state);
    return 0;
}

/* A heap block of n bytes: the struct's bytes, its size field set to size. */
static unsigned char *block(const void *fill, size_t fill_n, size_t n, uint32_t size)
{
    unsigned char *b = malloc(n);
    assert_non_null(b);
    memset(b, 0, n);
    memcpy(b, fill, fill_n < n ? fill_n : n);
    if (n >= sizeof size)
        memcpy(b, &size, sizeof size);
    return b;
}

static void assert_error_has(hmd_context *ctx, const char *a, const char *b)
{
    const char *e = hmd_context_last_error(ctx);
    if (!strstr(e, a) || (b && !strstr(e, b)))
        fail_msg("last error \"%s\" lacks \"%s\" / \"%s\"", e, a, b ? b : "");
}

/* hmd_context_create_info: zero, short and a 0.2 caller's (api_version
 * where size now is, in a 4-byte struct) are refused with the message in
 * the context handed out; a larger one with a zero tail is taken. */
static void test_create_info_size(void **state)
{
    (void)state;
    hmd_context *ctx = NULL;
    hmd_context_create_info ci = {.size = 0, .api_version = HMD_VERSION};
    assert_int_equal(hmd_context_create(&ci, &ctx), HMD_ERROR_INVALID_ARGUMENT);
    assert_non_null(ctx);
    assert_error_has(ctx, "hmd_context_create_info.size is 0;", "sizeof(hmd_context_create_info)");
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);

    ci.size = sizeof ci - 1;
    assert_int_equal(hmd_context_create(&ci, &ctx), HMD_ERROR_INVALID_ARGUMENT);
    assert_error_has(ctx, "is 7;", "rebuilt");
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);

    /* Built against 0.2: {uint32_t api_version = HMD_MAKE_VERSION(0, 2, 0)}. */
    uint32_t v02 = HMD_MAKE_VERSION(0, 2, 0);
    unsigned char *old = block(&v02, sizeof v02, sizeof v02, v02);
    assert_int_equal(hmd_context_create((const hmd_context_create_info *)old, &ctx), HMD_ERROR_INVALID_ARGUMENT);
    assert_error_has(ctx, "hmd_context_create_info.size is 8192;", "before libhmd 0.3");
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
    free(old);

    ci.size = sizeof ci;
    unsigned char *newer = block(&ci, sizeof ci, sizeof ci + TAIL, sizeof ci + TAIL);
    assert_int_equal(hmd_context_create((const hmd_context_create_info *)newer, &ctx), HMD_SUCCESS);
    assert_string_equal(hmd_context_last_error(ctx), "");
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
    newer[sizeof ci + TAIL - 1] = 1;
    assert_int_equal(hmd_context_create((const hmd_context_create_info *)newer, &ctx), HMD_ERROR_INVALID_ARGUMENT);
    char want[96];
    snprintf(want, sizeof want, "size is %zu, and its byte %zu,", sizeof ci + TAIL, sizeof ci + TAIL - 1);
    assert_error_has(ctx, want, "not zero");
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
    free(newer);
}

static hmd_result open_bytes(hmd_context *ctx, const unsigned char *b, hmd_device **dev)
{
    *dev = NULL;
    return hmd_device_open(ctx, (const hmd_device_open_info *)b, dev);
}

/* hmd_device_open_info: the same four cases; a refusal opens nothing. */
static void test_open_info_size(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.source = HMD_SOURCE_REPLAY, .path = f->path};
    hmd_device *dev;
    size_t n = sizeof oi;

    unsigned char *b = block(&oi, n, n, 0);
    assert_int_equal(open_bytes(ctx, b, &dev), HMD_ERROR_INVALID_ARGUMENT);
    assert_null(dev);
    assert_error_has(ctx, "hmd_device_open_info.size is 0;", "sizeof(hmd_device_open_info)");
    free(b);

    b = block(&oi, n, n, (uint32_t)(n - sizeof(double)));
    assert_int_equal(open_bytes(ctx, b, &dev), HMD_ERROR_INVALID_ARGUMENT);
    assert_null(dev);
    char want[96];
    snprintf(want, sizeof want, "size is %zu;", n - sizeof(double));
    assert_error_has(ctx, want, NULL);
    free(b);

    /* Built against 0.2: the source first, where size now is. */
    typedef struct open_info_0_2 {
        hmd_source source;
        const char *serial, *path;
    } open_info_0_2;
    open_info_0_2 o02 = {.source = HMD_SOURCE_REPLAY, .path = f->path};
    b = block(&o02, sizeof o02, sizeof o02, HMD_SOURCE_REPLAY);
    assert_int_equal(open_bytes(ctx, b, &dev), HMD_ERROR_INVALID_ARGUMENT);
    assert_error_has(ctx, "hmd_device_open_info.size is 1;", "before libhmd 0.3");
    free(b);

    b = block(&oi, n, n + TAIL, (uint32_t)(n + TAIL));
    assert_int_equal(open_bytes(ctx, b, &dev), HMD_SUCCESS);
    assert_non_null(dev);
    assert_int_equal(hmd_device_close(dev), HMD_SUCCESS);
    b[n] = 0x80;
    assert_int_equal(open_bytes(ctx, b, &dev), HMD_ERROR_INVALID_ARGUMENT);
    assert_null(dev);
    snprintf(want, sizeof want, "and its byte %zu,", n);
    assert_error_has(ctx, want, NULL);
    free(b);

    /* NULL is still the defaults (a live headset: none here, or one). */
    hmd_result r = hmd_device_open(ctx, NULL, &dev);
    assert_true(r == HMD_SUCCESS || r == HMD_ERROR_NO_HEADSET);
    if (r == HMD_SUCCESS)
        hmd_device_close(dev);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

typedef hmd_result (*get_fn)(hmd_device *dev, void *out);
static hmd_result get_info(hmd_device *dev, void *out) { return hmd_device_get_info(dev, out); }
static hmd_result get_stats(hmd_device *dev, void *out) { return hmd_device_get_stats(dev, out); }
static hmd_result get_timing(hmd_device *dev, void *out) { return hmd_device_get_timing(dev, out); }
static hmd_result get_optics(hmd_device *dev, void *out)
{
    return hmd_device_get_eye_optics(dev, HMD_EYE_LEFT, 0, out);
}

static int all_bytes(const unsigned char *b, size_t from, size_t to, unsigned char v)
{
    for (size_t i = from; i < to; i++)
        if (b[i] != v)
            return 0;
    return 1;
}

/* One library-filled struct of `ours` bytes named `name`. */
static void check_out(hmd_context *ctx, hmd_device *dev, get_fn get, size_t ours, const char *name)
{
    /* The 0.2 caller's struct (no size: `ours` less the field and its
     * padding) and sizes below ours: refused, not a byte written. */
    size_t old = ours - 8;
    uint32_t sizes[] = {0, 4, (uint32_t)old, (uint32_t)ours - 1};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        unsigned char *b = malloc(old + TAIL);
        assert_non_null(b);
        memset(b, CANARY, old + TAIL);
        memcpy(b, &sizes[k], sizeof sizes[k]);
        assert_int_equal(get(dev, b), HMD_ERROR_INVALID_ARGUMENT);
        char want[96];
        snprintf(want, sizeof want, "%s.size is %u;", name, sizes[k]);
        assert_error_has(ctx, want, "sizeof(");
        assert_true(all_bytes(b, sizeof(uint32_t), old + TAIL, CANARY));
        free(b);
    }
    /* Our size: all written, the canary after it untouched. */
    unsigned char *b = malloc(ours + TAIL);
    assert_non_null(b);
    memset(b, CANARY, ours + TAIL);
    uint32_t size = (uint32_t)ours;
    memcpy(b, &size, sizeof size);
    assert_int_equal(get(dev, b), HMD_SUCCESS);
    memcpy(&size, b, sizeof size);
    assert_int_equal(size, ours);
    assert_false(all_bytes(b, sizeof size, ours, CANARY));
    assert_true(all_bytes(b, ours, ours + TAIL, CANARY));
    /* A newer header's larger struct: ours written, size says so, the
     * rest is the caller's (untouched). */
    size = (uint32_t)(ours + TAIL);
    memset(b, CANARY, ours + TAIL);
    memcpy(b, &size, sizeof size);
    assert_int_equal(get(dev, b), HMD_SUCCESS);
    memcpy(&size, b, sizeof size);
    assert_int_equal(size, ours);
    assert_true(all_bytes(b, ours, ours + TAIL, CANARY));
    free(b);
}

static void test_output_sizes(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = f->path};
    hmd_device *dev;
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_SUCCESS);
    hmd_imu_sample s[64];
    uint32_t n;
    assert_int_equal(hmd_device_read_samples(dev, 0, 64, &n, s), HMD_SUCCESS);
    assert_true(n > 0);

    check_out(ctx, dev, get_info, sizeof(hmd_device_info), "hmd_device_info");
    check_out(ctx, dev, get_stats, sizeof(hmd_device_stats), "hmd_device_stats");
    check_out(ctx, dev, get_timing, sizeof(hmd_timing_info), "hmd_timing_info");
    check_out(ctx, dev, get_optics, sizeof(hmd_eye_optics), "hmd_eye_optics");

    /* What a right-sized call returns is the device's. */
    hmd_device_info info = {.size = sizeof info};
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_info(dev, &info), HMD_SUCCESS);
    assert_memory_equal(info.serial, "LHR-SYNTH", 9);
    assert_int_equal(hmd_device_get_stats(dev, &st), HMD_SUCCESS);
    assert_true(st.samples >= n);
    assert_int_equal(hmd_device_get_info(dev, NULL), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_close(dev), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_create_info_size),
        cmocka_unit_test(test_open_info_size),
        cmocka_unit_test(test_output_sizes),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
