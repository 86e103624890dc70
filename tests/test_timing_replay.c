/* End to end: a synthesised capture replayed through the public API, its
 * IMU samples and vsync events fed to the timing estimators the way
 * `hmd-replay --timing` does (tools/lib/timing_replay.c), checked against
 * the capture's truth CSV. Bounds: the synthesiser's link (100 us floor +
 * exponential 120 us, bursts, gaps) is gentler than the 1 ms tests, so the
 * issue's 50 us / 100 us targets are asserted as they are. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "hmd/hmd.h"
#include "synth.h"
#include "timing_replay.h"

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

static int64_t p99_abs(int64_t *e, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (e[i] < 0) e[i] = -e[i];
    qsort(e, n, sizeof *e, cmp_i64);
    return e[(n * 99) / 100];
}

static void test_replay_against_truth(void **state)
{
    (void)state;
    char dir[] = "/tmp/test_timing_replay.XXXXXX";
    assert_non_null(mkdtemp(dir));
    char out[256], truth[300], side[300], err[512];
    snprintf(out, sizeof out, "%s/r.pcap", dir);
    snprintf(truth, sizeof truth, "%s.truth.csv", out);
    snprintf(side, sizeof side, "%s.usbdevs", out);
    synth_options o = {.seed = 11, .profile = SYNTH_PROFILE_LOOK_AROUND, .seconds = 8, .out_path = out};
    assert_int_equal(synth_write_capture(&o, NULL, err, sizeof err), 0);

    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = out};
    hmd_device *dev;
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_SUCCESS);
    hmd_device_info info = {.size = sizeof info};
    assert_int_equal(hmd_device_get_info(dev, &info), HMD_SUCCESS);
    timing_replay r;
    timing_replay_init(&r, info.refresh_hz, info.persistence_s, truth, err, sizeof err);
    assert_int_equal(r.has_truth, 1);

    hmd_imu_sample s[256];
    hmd_vsync_event v[64];
    for (;;) {
        uint32_t n = 0, nv = 0;
        hmd_result rc = hmd_device_read_samples(dev, 0, 256, &n, s);
        assert_true(rc >= 0);
        for (uint32_t i = 0; i < n; i++) timing_replay_imu(&r, s[i].ticks, s[i].host_ns);
        assert_int_equal(hmd_device_read_vsyncs(dev, 64, &nv, v), HMD_SUCCESS);
        for (uint32_t i = 0; i < nv; i++) timing_replay_vsync(&r, v[i].ticks, v[i].host_ns);
        if (rc == HMD_END_OF_STREAM) break;
    }
    FILE *devnull = fopen("/dev/null", "w");
    assert_non_null(devnull);
    timing_replay_print(&r, devnull);
    fclose(devnull);

    assert_true(r.has_shift);
    assert_int_equal(r.imu_unmatched, 0);
    assert_int_equal(r.vsync_unmatched, 0);
    assert_true(r.counter_checked > 500);
    assert_int_equal(r.counter_wrong, 0);
    assert_true(r.n_clock_err > 5000);
    assert_true(p99_abs(r.clock_err, r.n_clock_err) < 50000);
    assert_true(r.n_vsync_err > 400);
    assert_true(p99_abs(r.vsync_err, r.n_vsync_err) < 100000);
    clock_status cs;
    clock_get_status(&r.clock, &cs);
    assert_true(cs.skew_ppm - r.truth.link.skew_ppm < 1.0 && cs.skew_ppm - r.truth.link.skew_ppm > -1.0);

    timing_replay_free(&r);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    unlink(truth);
    unlink(out);
    unlink(side);
    rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_replay_against_truth),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
