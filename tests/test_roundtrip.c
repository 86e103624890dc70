/*
 * Round trip: hmd-synth writes a capture with its ground truth, the driver
 * replays it through the public API, and every sample comes back: the same
 * ticks and counts, and calibrated values equal to the synthesiser's
 * pre-rounding values to within half a count (the quantisation).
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
#include "synth.h"

typedef struct truth_row {
    uint64_t ticks;
    int64_t arrival_ns;
    double gyro_cal[3], acc_cal[3];
    int raw_acc[3], raw_gyro[3];
    unsigned saturated;
} truth_row;

/* Reads the imu rows of a truth CSV; columns as synth_truth_header(). */
static truth_row *read_truth(const char *path, size_t *n_out)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    size_t cap = 1024, n = 0;
    truth_row *rows = malloc(cap * sizeof *rows);
    char line[1024];
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "imu,", 4) != 0)
            continue;
        double v[31];
        int k = 0;
        char *p = line + 4;
        while (k < 31) {
            char *end;
            v[k++] = strtod(p, &end);
            if (*end != ',')
                break;
            p = end + 1;
        }
        assert_int_equal(k, 31);
        if (n == cap) {
            cap *= 2;
            rows = realloc(rows, cap * sizeof *rows);
        }
        truth_row *r = &rows[n++];
        /* v: 0 seq, 1 ticks, 2 device_t, 3 arrival, 4-7 q, 8-10 w, 11-13 acc,
         * 14-16 gyro_cal, 17-19 acc_cal, 20-22 bias, 23-25 raw_acc, 26-28 raw_gyro, 29 sat */
        r->ticks = (uint64_t)v[1];
        r->arrival_ns = (int64_t)v[3];
        for (int i = 0; i < 3; i++) {
            r->gyro_cal[i] = v[14 + i];
            r->acc_cal[i] = v[17 + i];
            r->raw_acc[i] = (int)v[23 + i];
            r->raw_gyro[i] = (int)v[26 + i];
        }
        r->saturated = (unsigned)v[29];
    }
    fclose(f);
    *n_out = n;
    return rows;
}

static void roundtrip(synth_profile profile, int clean)
{
    char dir[] = "/tmp/hmd-roundtrip-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char cap_path[256], truth_path[256];
    snprintf(cap_path, sizeof cap_path, "%s/synth.pcap", dir);
    snprintf(truth_path, sizeof truth_path, "%s/synth.csv", dir);
    synth_options opt = {.seed = 7, .profile = profile, .seconds = 8, .out_path = cap_path,
                         .truth_path = truth_path, .clean = clean};
    char err[512];
    synth_summary sum;
    assert_int_equal(synth_write_capture(&opt, &sum, err, sizeof err), 0);

    size_t n_truth = 0;
    truth_row *truth = read_truth(truth_path, &n_truth);
    assert_true(n_truth > 7900);

    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = cap_path};
    hmd_device *dev;
    hmd_result r = hmd_device_open(ctx, &oi, &dev);
    if (r != HMD_SUCCESS)
        print_error("%s\n", hmd_context_last_error(ctx));
    assert_int_equal(r, HMD_SUCCESS);
    hmd_device_info info = {.size = sizeof info};
    assert_int_equal(hmd_device_get_info(dev, &info), HMD_SUCCESS);
    assert_string_equal(info.model, "Vive MV");
    assert_int_equal(info.imu.ranges_from_device, 1);
    assert_int_equal(info.refresh_from_edid, 1);
    assert_float_equal(info.refresh_hz, 89.53, 0.01);

    /* Half a count of each axis, times its scale (<= 1.001): the rounding. */
    const double gyro_q = 500.0 * M_PI / 180.0 / 32768.0, acc_q = 4 * 9.80665 / 32768.0;
    size_t ti = 0, matched = 0, saturated = 0;
    hmd_imu_sample buf[512];
    for (;;) {
        uint32_t n = 0;
        r = hmd_device_read_samples(dev, -1, 512, &n, buf);
        for (uint32_t i = 0; i < n; i++) {
            const hmd_imu_sample *s = &buf[i];
            while (ti < n_truth && truth[ti].ticks < s->ticks)
                ti++; /* samples that never reached the wire */
            assert_true(ti < n_truth);
            const truth_row *t = &truth[ti];
            assert_int_equal(s->ticks, t->ticks);
            for (int k = 0; k < 3; k++) {
                assert_int_equal(s->raw_acc[k], t->raw_acc[k]);
                assert_int_equal(s->raw_gyro[k], t->raw_gyro[k]);
            }
            assert_int_equal(s->flags, t->saturated);
            if (s->flags) {
                saturated++;
            } else {
                for (int k = 0; k < 3; k++) {
                    assert_true(fabs(s->gyro_rad_s[k] - t->gyro_cal[k]) <= 0.5005 * gyro_q * 1.001);
                    assert_true(fabs(s->acc_m_s2[k] - t->acc_cal[k]) <= 0.5005 * acc_q * 1.001);
                }
            }
            matched++;
            ti++;
        }
        if (r != HMD_SUCCESS)
            break;
    }
    assert_int_equal(r, HMD_END_OF_STREAM);
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(dev, &st), HMD_SUCCESS);
    print_message("%s%s: %zu of %zu samples back, %zu saturated, %llu wraps, %llu vsyncs\n",
                  synth_profile_name(profile), clean ? " (clean)" : "", matched, n_truth, saturated,
                  (unsigned long long)st.tick_wraps, (unsigned long long)st.vsync_events);
    /* Every sample the synthesiser put on the wire came back, none twice. */
    size_t on_wire = 0;
    for (size_t i = 0; i < n_truth; i++)
        on_wire += truth[i].arrival_ns >= 0;
    assert_int_equal(matched, on_wire);
    assert_int_equal(st.samples, matched);
    assert_int_equal(st.tick_wraps, 1);
    assert_int_equal(st.vsync_events, sum.vsyncs - sum.vsyncs_dropped);
    assert_int_equal(st.bad_reports, 0);
    if (profile == SYNTH_PROFILE_FAST_TURN)
        assert_true(saturated > 0);
    if (clean)
        assert_int_equal(matched, n_truth);

    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    free(truth);
    unlink(cap_path);
    unlink(truth_path);
    char sidecar[300];
    snprintf(sidecar, sizeof sidecar, "%s.usbdevs", cap_path);
    unlink(sidecar);
    rmdir(dir);
}

static void test_roundtrip_clean_still(void **state)
{
    (void)state;
    roundtrip(SYNTH_PROFILE_STILL, 1);
}

static void test_roundtrip_look_around(void **state)
{
    (void)state;
    roundtrip(SYNTH_PROFILE_LOOK_AROUND, 0);
}

static void test_roundtrip_fast_turn(void **state)
{
    (void)state;
    roundtrip(SYNTH_PROFILE_FAST_TURN, 0);
}

static void test_roundtrip_shake(void **state)
{
    (void)state;
    roundtrip(SYNTH_PROFILE_SHAKE, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roundtrip_clean_still),
        cmocka_unit_test(test_roundtrip_look_around),
        cmocka_unit_test(test_roundtrip_fast_turn),
        cmocka_unit_test(test_roundtrip_shake),
    };
    return cmocka_run_group_tests_name("roundtrip", tests, NULL, NULL);
}
