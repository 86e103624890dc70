/*
 * The light path on the real captures in $HMD_CAPTURES, through the device
 * as hmd-replay runs it: a cold start on each (no sidecar, no OOTX at the
 * start), the first pose soon after the first light, poses to the end of
 * each recording, no move of the world when the OOTX terms switch in, and
 * vive_cal's still jitter.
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

#include "api/api_light.h"
#include "hmd/hmd.h"

#define MAX_POSES 20000

typedef struct light_run {
    api_light_info info;
    lh_tracker_pose *poses;
    uint32_t n;
    uint64_t last_sample_ticks;
    /* still stretch: from the gyro, as pose_jitter.py judges it */
    uint64_t moving_ticks[4096];
    int moving_n;
} light_run;

static int open_capture(const char *name, hmd_context **ctx, hmd_device **dev)
{
    const char *d = getenv("HMD_CAPTURES");
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", d && d[0] ? d : "../shared/captures", name);
    FILE *f = fopen(path, "rb");
    if (!f) {
        print_message("skipped: %s is absent (set HMD_CAPTURES)\n", path);
        return -1;
    }
    fclose(f);
    assert_int_equal(hmd_context_create(NULL, ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.source = HMD_SOURCE_REPLAY, .path = path};
    assert_int_equal(hmd_device_open(*ctx, &oi, dev), HMD_SUCCESS);
    return 0;
}

static int run(const char *name, light_run *r)
{
    hmd_context *ctx;
    hmd_device *dev;
    if (open_capture(name, &ctx, &dev) != 0)
        return -1;
    memset(r, 0, sizeof *r);
    r->poses = malloc(MAX_POSES * sizeof *r->poses);
    assert_non_null(r->poses);
    hmd_imu_sample s[1024];
    uint32_t n;
    hmd_result res;
    do {
        res = hmd_device_read_samples(dev, -1, 1024, &n, s);
        for (uint32_t i = 0; i < n; i++) {
            double w = sqrt(s[i].gyro_rad_s[0] * s[i].gyro_rad_s[0] + s[i].gyro_rad_s[1] * s[i].gyro_rad_s[1] +
                            s[i].gyro_rad_s[2] * s[i].gyro_rad_s[2]);
            if (w > 0.08 && r->moving_n < 4096)
                r->moving_ticks[r->moving_n++] = s[i].ticks;
            r->last_sample_ticks = s[i].ticks;
        }
        uint32_t np = 0;
        assert_int_equal(api_light_read_poses(dev, MAX_POSES - r->n, &np, r->poses + r->n), HMD_SUCCESS);
        r->n += np;
    } while (res == HMD_SUCCESS || res == HMD_TIMEOUT);
    assert_int_equal(api_light_get_info(dev, &r->info), HMD_SUCCESS);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    return 0;
}

static double first_pose_after_light_s(const light_run *r)
{
    assert_true(r->info.first_light_ticks > 0);
    assert_true(r->n > 0);
    return ((double)r->poses[0].ticks - (double)r->info.first_light_ticks) / 48e6;
}

/* Poses until the recording ends: the last within 0.1 s of the last sample. */
static void assert_poses_to_the_end(const light_run *r)
{
    assert_true(r->n > 0);
    double gap = ((double)r->last_sample_ticks - (double)r->poses[r->n - 1].ticks) / 48e6;
    print_message("last pose %.3f s before the last sample, %u poses\n", gap, r->n);
    assert_true(gap < 0.1);
}

static void test_vive_cal(void **state)
{
    (void)state;
    light_run *r = malloc(sizeof *r);
    if (run("vive_cal.pcap.gz", r) != 0) {
        free(r);
        skip();
    }
    double first = first_pose_after_light_s(r);
    assert_true(first < 1.0);
    assert_poses_to_the_end(r);
    /* both stations decoded their OOTX and the switch moved nothing */
    assert_true(r->info.station[0].cal_in_use && r->info.station[1].cal_in_use);
    assert_true(r->info.tracker.switch_jump_m < 0.001);
    /* still jitter: from 2 s after the first pose, poses more than 0.3 s
     * from any sample turning faster than 0.08 rad/s */
    double mean[3] = {0, 0, 0};
    int m = 0;
    static uint8_t use[MAX_POSES];
    for (uint32_t i = 0; i < r->n; i++) {
        const lh_tracker_pose *p = &r->poses[i];
        use[i] = p->ticks > r->poses[0].ticks + 2 * 48000000ull;
        for (int k = 0; use[i] && k < r->moving_n; k++)
            if (llabs((long long)(p->ticks - r->moving_ticks[k])) < 14400000LL)
                use[i] = 0;
        for (int k = 0; use[i] && k < 3; k++)
            mean[k] += p->world_from_head.p[k];
        m += use[i];
    }
    assert_true(m > 1000);
    double ss = 0;
    for (int k = 0; k < 3; k++)
        mean[k] /= m;
    for (uint32_t i = 0; i < r->n; i++)
        for (int k = 0; use[i] && k < 3; k++)
            ss += pow(r->poses[i].world_from_head.p[k] - mean[k], 2);
    double rms_mm = 1000 * sqrt(ss / m);
    print_message("vive_cal: first pose +%.3f s, %d still poses, jitter %.3f mm RMS, switch moved %.4f mm\n", first,
                  m, rms_mm, 1000 * r->info.tracker.switch_jump_m);
    assert_true(rms_mm < 0.41);
    free(r->poses);
    free(r);
}

static void test_index_lh2_cal(void **state)
{
    (void)state;
    light_run *r = malloc(sizeof *r);
    if (run("index_lh2_cal.pcap.gz", r) != 0) {
        free(r);
        skip();
    }
    double first = first_pose_after_light_s(r);
    print_message("index_lh2_cal: first pose +%.3f s, switch moved %.4f mm\n", first,
                  1000 * r->info.tracker.switch_jump_m);
    assert_true(first < 1.0);
    assert_poses_to_the_end(r);
    assert_true(r->info.tracker.switch_jump_m < 0.001);
    free(r->poses);
    free(r);
}

/* libsurvive gives no pose at all on this one (its OOTX never completes). */
static void test_index_yank_cold(void **state)
{
    (void)state;
    light_run *r = malloc(sizeof *r);
    if (run("index-yank-up-down.rec.gz", r) != 0) {
        free(r);
        skip();
    }
    print_message("index-yank: first pose +%.3f s\n", first_pose_after_light_s(r));
    assert_poses_to_the_end(r);
    free(r->poses);
    free(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vive_cal),
        cmocka_unit_test(test_index_lh2_cal),
        cmocka_unit_test(test_index_yank_cold),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
