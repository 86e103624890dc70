/*
 * The thread rules of hmd.h, exercised: a real-time replay with the
 * library's reader thread, one application thread locating poses and
 * asking for vsync timing, another reading samples. Built and run under
 * ThreadSanitizer by `make check` (and plainly here): a data race fails it.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hmd/hmd.h"
#include "synth.h"

typedef struct shared {
    hmd_device *dev;
    hmd_context *ctx;
    atomic_int done;
    uint64_t locates, valid_poses, samples;
} shared;

static void *locate_thread(void *arg)
{
    shared *sh = arg;
    while (!atomic_load(&sh->done)) {
        hmd_pose p;
        assert_int_equal(hmd_device_locate_from_now(sh->dev, 0.02, &p), HMD_SUCCESS);
        sh->locates++;
        if (p.flags & HMD_POSE_VALID)
            sh->valid_poses++;
        double since;
        uint64_t frame;
        hmd_result r = hmd_device_time_since_last_vsync(sh->dev, &since, &frame);
        assert_true(r == HMD_SUCCESS || r == HMD_PHASE_UNKNOWN);
        char msg[256];
        assert_int_equal(hmd_context_copy_last_error(sh->ctx, msg, sizeof msg), HMD_SUCCESS);
        usleep(500);
    }
    return NULL;
}

static void test_reader_thread_and_two_callers(void **state)
{
    (void)state;
    char dir[] = "/tmp/hmd-threads-XXXXXX", path[128], side[160];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/t.pcap", dir);
    snprintf(side, sizeof side, "%s.usbdevs", path);
    synth_options o = {.seed = 3, .profile = SYNTH_PROFILE_SHAKE, .seconds = 1.0, .out_path = path,
                       .truth_path = ""};
    char err[256];
    synth_summary sum;
    assert_int_equal(synth_write_capture(&o, &sum, err, sizeof err), 0);

    shared sh = {0};
    assert_int_equal(hmd_context_create(NULL, &sh.ctx), HMD_SUCCESS);
    hmd_device_open_info fast = {.size = sizeof fast, .source = HMD_SOURCE_REPLAY, .path = path, .reader_thread = 1};
    assert_int_equal(hmd_device_open(sh.ctx, &fast, &sh.dev), HMD_ERROR_INVALID_ARGUMENT);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path,
                               .pacing = HMD_PACING_REALTIME, .reader_thread = 1};
    assert_int_equal(hmd_device_open(sh.ctx, &oi, &sh.dev), HMD_SUCCESS);
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, locate_thread, &sh), 0);
    hmd_imu_sample buf[64];
    hmd_result r;
    uint64_t last_ticks = 0;
    for (;;) {
        uint32_t n = 0;
        r = hmd_device_read_samples(sh.dev, 200, 64, &n, buf);
        for (uint32_t i = 0; i < n; i++) {
            assert_true(buf[i].ticks > last_ticks);
            last_ticks = buf[i].ticks;
        }
        sh.samples += n;
        if (r != HMD_SUCCESS && r != HMD_TIMEOUT)
            break;
    }
    atomic_store(&sh.done, 1);
    pthread_join(t, NULL);
    print_message("reader thread: %llu samples, %llu locates (%llu valid)\n",
                  (unsigned long long)sh.samples, (unsigned long long)sh.locates,
                  (unsigned long long)sh.valid_poses);
    assert_int_equal(r, HMD_END_OF_STREAM);
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(sh.dev, &st), HMD_SUCCESS);
    assert_int_equal(sh.samples, st.samples);
    assert_true(sh.samples + 50 > sum.imu_samples);
    assert_true(sh.locates > 100);
    assert_true(sh.valid_poses > 0);
    assert_int_equal(hmd_device_close(sh.dev), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(sh.ctx), HMD_SUCCESS);
    unlink(path);
    unlink(side);
    rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reader_thread_and_two_callers),
    };
    return cmocka_run_group_tests_name("threads", tests, NULL, NULL);
}
