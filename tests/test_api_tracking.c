/*
 * Tracking and timing through the public API on a synthesised capture:
 * poses before and after samples, prediction flags, tilt against the
 * synthesiser's truth, the vblank counter and photon times, bad arguments.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hmd/hmd.h"
#include "synth_capture.h"

typedef synth_capture fixture;

static int setup(void **state)
{
    synth_options o = {.seed = 11, .profile = SYNTH_PROFILE_LOOK_AROUND, .seconds = 6};
    *state = synth_capture_make(&o);
    return *state ? 0 : -1;
}

static int teardown(void **state)
{
    synth_capture_free(*state);
    return 0;
}

static hmd_device *open_dev(hmd_context **ctx, const char *path)
{
    assert_int_equal(hmd_context_create(NULL, ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    hmd_device *dev = NULL;
    assert_int_equal(hmd_device_open(*ctx, &oi, &dev), HMD_SUCCESS);
    return dev;
}

/* The true orientations of the truth CSV, by ticks. */
typedef struct truth_q {
    uint64_t ticks;
    double q[4];
} truth_q;

static truth_q *read_truth(const char *path, size_t *n)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    size_t cap = 8192;
    truth_q *t = malloc(cap * sizeof *t);
    char line[1024];
    *n = 0;
    while (fgets(line, sizeof line, f)) {
        unsigned long long ticks;
        long long dev_ns, arr_ns;
        unsigned seq;
        truth_q x;
        if (sscanf(line, "imu,%u,%llu,%lld,%lld,%lf,%lf,%lf,%lf", &seq, &ticks, &dev_ns, &arr_ns,
                   &x.q[0], &x.q[1], &x.q[2], &x.q[3]) != 8)
            continue;
        x.ticks = ticks;
        if (*n == cap)
            t = realloc(t, (cap *= 2) * sizeof *t);
        t[(*n)++] = x;
    }
    fclose(f);
    return t;
}

/* The world "up" seen in the headset frame: q^-1 (0,1,0). */
static void up_in_head(const double q[4], double out[3])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    /* Second column of R(q), i.e. R^T applied to (0,1,0) is its second row. */
    out[0] = 2 * (x * y + w * z);
    out[1] = 1 - 2 * (x * x + z * z);
    out[2] = 2 * (y * z - w * x);
}

static void test_pose_before_samples_and_bad_args(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    hmd_device *dev = open_dev(&ctx, f->path);
    hmd_pose p;
    assert_int_equal(hmd_device_locate(dev, 0, &p), HMD_SUCCESS);
    assert_int_equal(p.flags, 0);
    assert_float_equal(p.orientation[0], 1, 0);
    assert_int_equal(hmd_device_locate(dev, 0, NULL), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_locate(NULL, 0, &p), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_locate_from_now(dev, NAN, &p), HMD_ERROR_INVALID_ARGUMENT);
    hmd_tracking_config bad = {.size = sizeof bad, .fusion = (hmd_fusion_method)42};
    assert_int_equal(hmd_device_set_tracking(dev, &bad), HMD_ERROR_INVALID_ARGUMENT);
    hmd_tracking_config neck = {.size = sizeof neck, .eye_forward_m = INFINITY};
    assert_int_equal(hmd_device_set_tracking(dev, &neck), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_set_tracking(dev, NULL), HMD_SUCCESS);
    /* No vsync seen yet: answers come from the nominal grid, and say so. */
    double since;
    uint64_t frame;
    int64_t ns;
    assert_int_equal(hmd_device_time_since_last_vsync(dev, &since, &frame), HMD_PHASE_UNKNOWN);
    assert_int_equal(hmd_device_predict_vsync(dev, 5, &ns), HMD_PHASE_UNKNOWN);
    assert_int_equal(hmd_device_ticks_to_host(dev, 0, &ns), HMD_ERROR_UNSUPPORTED);
    assert_int_equal(hmd_device_time_since_last_vsync(dev, NULL, &frame), HMD_ERROR_INVALID_ARGUMENT);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

/* Reads about n samples and locates at the newest. */
static hmd_pose read_and_locate(hmd_device *dev, uint32_t n)
{
    hmd_imu_sample buf[256];
    uint32_t got = 0, k = 0;
    int64_t last_ns = 0;
    while (got < n && hmd_device_read_samples(dev, -1, 256, &k, buf) == HMD_SUCCESS) {
        if (k > 0)
            last_ns = buf[k - 1].sample_ns;
        got += k;
    }
    assert_true(got >= n);
    hmd_pose p;
    assert_int_equal(hmd_device_locate(dev, last_ns, &p), HMD_SUCCESS);
    assert_true(p.flags & HMD_POSE_VALID);
    return p;
}

/* A caller's struct of a layout this library does not know, given exactly
 * as large as it is (the ASan build fails a read past it). */
static hmd_result set_tracking_bytes(hmd_device *dev, const void *cfg, size_t size)
{
    void *p = malloc(size);
    assert_non_null(p);
    memcpy(p, cfg, size);
    hmd_result r = hmd_device_set_tracking(dev, p);
    free(p);
    return r;
}

/* hmd_tracking_config.size: the layouts before libhmd 0.2 (no size: the
 * fusion method lands in it), a zero size and a newer header's larger struct
 * asking for a field this library lacks are refused with a message and
 * change nothing; the right size, or a larger one with a zero tail, applies. */
static void test_tracking_config_size(void **state)
{
    fixture *f = *state;
    hmd_context *ctx;
    hmd_device *dev = open_dev(&ctx, f->path);
    hmd_tracking_config no_neck = {.size = sizeof no_neck, .neck_model_disabled = 1};
    assert_int_equal(hmd_device_set_tracking(dev, &no_neck), HMD_SUCCESS);

    typedef struct config_0_1 {
        hmd_fusion_method fusion;
        hmd_predictor predictor;
        int neck_model_disabled;
        double eye_above_pivot_m, eye_forward_m;
    } config_0_1;
    typedef struct config_0_1_position {
        config_0_1 base;
        hmd_position_method position;
    } config_0_1_position;
    config_0_1 old = {.fusion = HMD_FUSION_GYRO};
    assert_int_equal(set_tracking_bytes(dev, &old, sizeof old), HMD_ERROR_INVALID_ARGUMENT);
    const char *e = hmd_context_last_error(ctx);
    assert_non_null(strstr(e, "hmd_tracking_config.size is 1;"));
    assert_non_null(strstr(e, "sizeof(hmd_tracking_config)"));
    assert_non_null(strstr(e, "rebuilt"));
    config_0_1_position old_pos = {.position = HMD_POSITION_HITS};
    assert_int_equal(set_tracking_bytes(dev, &old_pos, sizeof old_pos), HMD_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(hmd_context_last_error(ctx), "size is 0;"));
    hmd_tracking_config unsized = {.neck_model_disabled = 0};
    assert_int_equal(hmd_device_set_tracking(dev, &unsized), HMD_ERROR_INVALID_ARGUMENT);
    /* A newer header's larger struct: its unknown bytes zero, it is taken
     * (here the same neckless config); one of them set, it is refused. */
    unsigned char newer[sizeof(hmd_tracking_config) + 16] = {0};
    memcpy(newer, &no_neck, sizeof no_neck);
    uint32_t big = sizeof newer;
    memcpy(newer, &big, sizeof big);
    assert_int_equal(set_tracking_bytes(dev, newer, sizeof newer), HMD_SUCCESS);
    newer[sizeof(hmd_tracking_config) + 5] = 1;
    assert_int_equal(set_tracking_bytes(dev, newer, sizeof newer), HMD_ERROR_INVALID_ARGUMENT);
    char want[64];
    snprintf(want, sizeof want, "size is %zu, and its byte %zu,", sizeof newer, sizeof(hmd_tracking_config) + 5);
    assert_non_null(strstr(hmd_context_last_error(ctx), want));

    /* None of those replaced the neckless config: the position stays 0
     * while the head turns. */
    hmd_pose p = read_and_locate(dev, 1500);
    assert_true(fabs(p.orientation[0]) < 0.9999);
    for (int k = 0; k < 3; k++)
        assert_true(p.position_m[k] == 0);
    /* NULL: the defaults, the neck model moves the eyes again. */
    assert_int_equal(hmd_device_set_tracking(dev, NULL), HMD_SUCCESS);
    p = read_and_locate(dev, 1500);
    assert_true(fabs(p.position_m[0]) + fabs(p.position_m[1]) + fabs(p.position_m[2]) > 1e-4);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

static void test_tilt_and_prediction(void **state)
{
    fixture *f = *state;
    size_t nt;
    truth_q *truth = read_truth(f->truth, &nt);
    assert_true(nt > 5000);
    hmd_context *ctx;
    hmd_device *dev = open_dev(&ctx, f->path);
    hmd_imu_sample buf[256];
    size_t ti = 0, checked = 0;
    double worst_deg = 0;
    for (;;) {
        uint32_t n = 0;
        hmd_result r = hmd_device_read_samples(dev, -1, 256, &n, buf);
        if (n > 0) {
            const hmd_imu_sample *last = &buf[n - 1];
            hmd_pose now, ahead;
            assert_int_equal(hmd_device_locate(dev, last->sample_ns, &now), HMD_SUCCESS);
            assert_int_equal(hmd_device_locate(dev, last->sample_ns + 20000000, &ahead), HMD_SUCCESS);
            assert_true(now.flags & HMD_POSE_VALID);
            assert_false(now.flags & HMD_POSE_PREDICTED);
            assert_true(ahead.flags & HMD_POSE_PREDICTED);
            assert_int_equal(ahead.sample_ns, last->sample_ns);
            double norm = 0;
            for (int k = 0; k < 4; k++)
                norm += ahead.orientation[k] * ahead.orientation[k];
            assert_float_equal(norm, 1.0, 1e-9);
            while (ti < nt && truth[ti].ticks < last->ticks)
                ti++;
            /* After 2 s the tilt (gravity in the head frame) must match the truth. */
            if (ti < nt && truth[ti].ticks == last->ticks && last->ticks - buf[0].ticks < 48000000 &&
                (double)(last->ticks - truth[0].ticks) / 48e6 > 2.0) {
                double a[3], b[3];
                up_in_head(now.orientation, a);
                up_in_head(truth[ti].q, b);
                double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                double deg = acos(c > 1 ? 1 : c) * 180 / M_PI;
                if (deg > worst_deg)
                    worst_deg = deg;
                checked++;
            }
        }
        if (r != HMD_SUCCESS)
            break;
    }
    print_message("tilt error after 2 s: worst %.3f deg over %zu checks\n", worst_deg, checked);
    assert_true(checked > 10);
    /* The fusion tests bound moving-scene error at 0.6 deg; the full stack
     * adds only quantisation. */
    assert_true(worst_deg < 0.6);

    /* Timing: the synthesised panel's vsyncs gave a counter and a phase. */
    double since;
    uint64_t frame;
    assert_int_equal(hmd_device_time_since_last_vsync(dev, &since, &frame), HMD_SUCCESS);
    assert_true(since >= 0 && since < 1.0 / 89.0);
    hmd_timing_info ti_info = {.size = sizeof ti_info};
    assert_int_equal(hmd_device_get_timing(dev, &ti_info), HMD_SUCCESS);
    assert_true(ti_info.phase_known);
    assert_float_equal(ti_info.refresh_hz, 89.527, 0.01);
    assert_true(ti_info.frame_id > 500);
    int64_t v1, v2, photon;
    assert_int_equal(hmd_device_predict_vsync(dev, frame + 1, &v1), HMD_SUCCESS);
    assert_int_equal(hmd_device_predict_vsync(dev, frame + 2, &v2), HMD_SUCCESS);
    assert_true(llabs(v2 - v1 - 11169800) < 2000); /* one 89.527 Hz period */
    assert_int_equal(hmd_device_photon_time(dev, frame + 1, &photon), HMD_SUCCESS);
    assert_int_equal(photon - v1, ti_info.photon_offset_ns);
    assert_true(photon > v1);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    free(truth);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pose_before_samples_and_bad_args),
        cmocka_unit_test(test_tracking_config_size),
        cmocka_unit_test(test_tilt_and_prediction),
    };
    return cmocka_run_group_tests_name("api tracking", tests, setup, teardown);
}
