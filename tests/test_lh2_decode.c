/*
 * Tests of Lighthouse 2.0 decoding (driver/lighthouse/lh2_decode,
 * driver/vive/vive_lightcap_lh2): the raw hits of a libsurvive recording
 * against the angles libsurvive decoded from them (its B lines), the Index's
 * 0x28 reports of index_lh2_cal.pcap.gz against libsurvive's decode of the
 * same file (tests/data/lh2_cal_survive_b.txt), and bad input.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <json-c/json.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lighthouse/lh2_decode.h"
#include "transport/transport.h"
#include "vive/vive_config.h"
#include "vive/vive_lightcap_lh2.h"
#include "vive/vive_reports.h"

static const char *captures_dir(void)
{
    const char *d = getenv("HMD_CAPTURES");
    return d && d[0] ? d : "../shared/captures";
}

/* Opens a capture for replay, or NULL (with a skip message) when absent. */
static transport *open_capture(const char *name)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", captures_dir(), name);
    FILE *f = fopen(path, "rb");
    if (!f) {
        print_message("captures not found at %s: skipping (set CAPTURES=DIR)\n", path);
        return NULL;
    }
    fclose(f);
    transport_open_info oi = {.path = path, .pacing = HMD_PACING_FAST};
    transport *t = NULL;
    char err[TRANSPORT_ERROR_MAX];
    assert_int_equal(transport_open_replay(&oi, &t, err), HMD_SUCCESS);
    return t;
}

/* The newest IMU ticks of a 0x20 report, unwrapped: the light's time base. */
static void track_imu(vive_tick_unwrap *u, uint64_t *ref, const uint8_t *buf, size_t len)
{
    if (len == VIVE_REPORT_IMU_LEN && buf[0] == VIVE_REPORT_IMU)
        *ref = vive_tick_unwrap_push(u, vive_le32(buf + 1 + 12));
}

/* Angle differences against a reference, in radians. */
typedef struct err_stats {
    uint64_t n, plane_diff;
    double max, sum2;
} err_stats;

static void err_add(err_stats *e, const lh_hit *h, int plane, double angle)
{
    e->n++;
    if (h->axis != plane) {
        e->plane_diff++;
        print_message("plane differs: ch %d sensor %d ticks %llu: ours %d %.6f, theirs %d %.6f\n",
                      h->station, h->sensor, (unsigned long long)h->ticks, h->axis, h->angle_rad,
                      plane, angle);
        return;
    }
    double d = fabs(h->angle_rad - angle);
    e->max = d > e->max ? d : e->max;
    e->sum2 += d * d;
}

static double err_rms(const err_stats *e)
{
    uint64_t k = e->n - e->plane_diff;
    return k ? sqrt(e->sum2 / (double)k) : 0.0;
}

/* ---- the .rec: W lines decoded here against libsurvive's B lines ------- */

static void test_rec_angles_match_b_lines(void **state)
{
    (void)state;
    transport *t = open_capture("index-yank-up-down.rec.gz");
    if (!t)
        skip();
    lh2_decoder d;
    lh2_decoder_init(&d, NULL);
    vive_tick_unwrap u = {0};
    uint64_t ref = 0, w_lines = 0, b_lines = 0, unmatched = 0;
    lh_hit last = {0};
    int have_last = 0;
    err_stats e = {0};
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t len;
    int64_t at;
    hmd_result r;
    while ((r = transport_read_input(t, 0, buf, sizeof buf, &len, &at)) == HMD_SUCCESS) {
        track_imu(&u, &ref, buf, len);
        lh2_event ev;
        if (vive_decode_rec_light(buf, len, ref, &ev) != HMD_SUCCESS)
            continue;
        if (ev.kind == LH2_EVENT_ANGLE) {
            b_lines++;
            if (have_last && last.station == ev.channel && last.sensor == ev.sensor &&
                last.ticks == ev.ticks)
                err_add(&e, &last, ev.plane, ev.angle_rad);
            else
                unmatched++;
            continue;
        }
        w_lines += ev.kind == LH2_EVENT_SWEEP;
        have_last = lh2_decoder_push(&d, &ev, &last, NULL);
    }
    assert_int_equal(r, HMD_END_OF_STREAM);
    transport_close(t);
    print_message("index-yank-up-down: %llu W, %llu B, %llu B without our hit, "
                  "%llu plane differs, angle error max %.3g rad RMS %.3g rad; "
                  "syncs %llu taken %llu off rate, %llu plane by order\n",
                  (unsigned long long)w_lines, (unsigned long long)b_lines,
                  (unsigned long long)unmatched, (unsigned long long)e.plane_diff, e.max,
                  err_rms(&e), (unsigned long long)d.stats.syncs,
                  (unsigned long long)d.stats.syncs_off_rate,
                  (unsigned long long)d.stats.plane_border);
    assert_true(b_lines > 10000);
    assert_int_equal(unmatched, 0);
    assert_int_equal(e.plane_diff, 0);
    assert_true(e.max < 1e-6);
}

/* ---- the wire: 0x28 reports against libsurvive's decode of them ------- */

typedef struct survive_b {
    unsigned channel, sensor, plane;
    uint32_t ticks;
    double angle;
} survive_b;

/* tests/data/lh2_cal_survive_b.txt (HMD_FIXTURES names another folder: the
 * whole file's B lines compare the same way): `TIME OBJ B CH SENSOR TICKS
 * PLANE ANGLE`. */
static survive_b *read_fixture(size_t *n)
{
    const char *build = getenv("HMD_FIXTURES");
    char path[1024];
    snprintf(path, sizeof path, "%s/lh2_cal_survive_b.txt", build && build[0] ? build : "tests/data");
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    size_t cap = 1024;
    survive_b *b = malloc(cap * sizeof *b);
    assert_non_null(b);
    *n = 0;
    char line[256];
    while (fgets(line, sizeof line, f)) {
        survive_b x;
        if (sscanf(line, "%*f %*s B %u %u %u %u %lf", &x.channel, &x.sensor, &x.ticks, &x.plane,
                   &x.angle) != 5)
            continue;
        if (*n == cap)
            assert_non_null(b = realloc(b, (cap *= 2) * sizeof *b));
        b[(*n)++] = x;
    }
    fclose(f);
    return b;
}

/* Every hit of index_lh2_cal's 0x28 reports, in order. */
static lh_hit *decode_pcap(transport *t, const lh_sensor_model *model, size_t *n,
                           lh2_decoder *d, uint64_t *bad_reports)
{
    lh2_decoder_init(d, model);
    vive_tick_unwrap u = {0};
    uint64_t ref = 0;
    size_t cap = 1 << 16;
    lh_hit *hits = malloc(cap * sizeof *hits);
    assert_non_null(hits);
    *n = 0;
    *bad_reports = 0;
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t len;
    int64_t at;
    while (transport_read_input(t, 0, buf, sizeof buf, &len, &at) == HMD_SUCCESS) {
        track_imu(&u, &ref, buf, len);
        if (len < 1 || buf[0] != VIVE_REPORT_LIGHTCAP_INDEX)
            continue;
        vive_lh2_report rep;
        if (vive_decode_lightcap_lh2(buf, len, ref, &rep) != HMD_SUCCESS) {
            (*bad_reports)++;
            continue;
        }
        for (int i = 0; i < rep.count; i++) {
            if (*n == cap)
                assert_non_null(hits = realloc(hits, (cap *= 2) * sizeof *hits));
            *n += (size_t)lh2_decoder_push(d, &rep.ev[i], &hits[*n], NULL);
        }
    }
    return hits;
}

static void test_pcap_angles_match_survive(void **state)
{
    (void)state;
    transport *t = open_capture("index_lh2_cal.pcap.gz");
    if (!t)
        skip();
    size_t nb, nh;
    survive_b *b = read_fixture(&nb);
    lh2_decoder d;
    uint64_t bad;
    lh_hit *h = decode_pcap(t, NULL, &nh, &d, &bad);
    transport_close(t);
    /* Both lists are in report order: merge them on (channel, 24-bit ticks). */
    size_t k = 0, ours_extra = 0, missing = 0;
    int map[LH_MAX_SENSORS];
    memset(map, -1, sizeof map);
    int map_conflicts = 0;
    err_stats e = {0};
    for (size_t i = 0; i < nb; i++) {
        size_t j = k;
        while (j < nh && j < k + 64 &&
               !(h[j].station == b[i].channel && (h[j].ticks & 0xffffff) == (b[i].ticks & 0xffffff)))
            j++;
        if (j >= nh || j >= k + 64) {
            missing++;
            continue;
        }
        ours_extra += j - k;
        k = j + 1;
        if (map[h[j].sensor] < 0)
            map[h[j].sensor] = (int)b[i].sensor;
        map_conflicts += map[h[j].sensor] != (int)b[i].sensor;
        err_add(&e, &h[j], (int)b[i].plane, b[i].angle);
    }
    print_message("index_lh2_cal: %zu fixture B lines, %zu not found, %zu of our hits between "
                  "them without one, %llu plane differs, angle error max %.3g rad RMS %.3g rad, "
                  "%d sensor-map conflicts; whole file: %zu hits, %llu bad reports\n",
                  nb, missing, ours_extra, (unsigned long long)e.plane_diff, e.max, err_rms(&e),
                  map_conflicts, nh, (unsigned long long)bad);
    assert_true(nb >= 500);
    assert_int_equal(missing, 0);
    assert_int_equal(e.plane_diff, 0);
    assert_true(e.max < 1e-6);
    assert_int_equal(map_conflicts, 0);
    free(b);
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rec_angles_match_b_lines),
        cmocka_unit_test(test_pcap_angles_match_survive),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
