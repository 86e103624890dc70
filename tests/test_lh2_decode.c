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
#include <unistd.h>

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

/* The capture's sensor model (its config's lighthouse_config). */
static void read_model(transport *t, lh_sensor_model *m)
{
    static vive_device_desc desc; /* large; the tests run one at a time */
    char err[256];
    assert_int_equal(vive_config_read(t, &desc, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(desc.lighthouse.count, LH_MAX_SENSORS);
    *m = desc.lighthouse;
}

/* A capture and its sensor model, or NULL when the captures are absent. */
static transport *open_with_model(const char *name, lh_sensor_model *m)
{
    transport *t = open_capture(name);
    if (t)
        read_model(t, m);
    return t;
}

/* The newest IMU ticks of a 0x20 report: the light's time base. */
static void track_imu(vive_tick_unwrap *u, const uint8_t *buf, size_t len)
{
    if (len == VIVE_REPORT_IMU_LEN && buf[0] == VIVE_REPORT_IMU)
        (void)vive_tick_unwrap_push(u, vive_le32(buf + 1 + 12));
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

/* A .rec's light events in order, their times unwrapped against its IMU. */
typedef struct rec_reader {
    transport *t;
    vive_tick_unwrap u;
    hmd_result end; /* why the stream stopped */
} rec_reader;

static int rec_next(rec_reader *rr, lh2_event *ev)
{
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t len;
    int64_t at;
    while ((rr->end = transport_read_input(rr->t, 0, buf, sizeof buf, &len, &at)) ==
           HMD_SUCCESS) {
        track_imu(&rr->u, buf, len);
        if (vive_decode_rec_light(buf, len, &rr->u, ev) == HMD_SUCCESS)
            return 1;
    }
    return 0;
}

static void test_rec_angles_match_b_lines(void **state)
{
    (void)state;
    lh_sensor_model model;
    transport *t = open_with_model("index-yank-up-down.rec.gz", &model);
    if (!t)
        skip();
    lh2_decoder d;
    lh2_decoder_init(&d, &model);
    rec_reader rr = {.t = t};
    uint64_t w_lines = 0, b_lines = 0, unmatched = 0;
    lh_hit last = {0};
    int have_last = 0;
    err_stats e = {0};
    lh2_event ev;
    while (rec_next(&rr, &ev)) {
        if (ev.kind == LH2_EVENT_ANGLE) {
            b_lines++;
            if (have_last && last.station == ev.channel && last.sensor == ev.sensor &&
                last.ticks == ev.ticks)
                err_add(&e, &last, ev.plane, ev.angle_rad);
            else
                unmatched++;
            lh_hit none;
            assert_int_equal(lh2_decoder_push(&d, &ev, &none, NULL), 0); /* compares only */
            continue;
        }
        w_lines += ev.kind == LH2_EVENT_SWEEP;
        have_last = lh2_decoder_push(&d, &ev, &last, NULL);
    }
    assert_int_equal(rr.end, HMD_END_OF_STREAM);
    transport_close(t);
    print_message("index-yank-up-down: %llu W, %llu B, %llu B without our hit, "
                  "%llu plane differs, angle error max %.3g rad RMS %.3g rad; "
                  "syncs %llu taken %llu off rate, %llu near half a turn\n",
                  (unsigned long long)w_lines, (unsigned long long)b_lines,
                  (unsigned long long)unmatched, (unsigned long long)e.plane_diff, e.max,
                  err_rms(&e), (unsigned long long)d.stats.syncs,
                  (unsigned long long)d.stats.syncs_off_rate,
                  (unsigned long long)d.stats.plane_border);
    assert_true(b_lines > 10000);
    assert_int_equal(b_lines, w_lines);
    /* The decoder's own comparison says the same. */
    assert_int_equal(d.stats.angles_compared, b_lines);
    assert_int_equal(d.stats.angles_plane_differs, 0);
    assert_true(d.stats.angles_max_err_rad <= e.max);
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
    const char *dir = getenv("HMD_FIXTURES");
    char path[1024];
    snprintf(path, sizeof path, "%s/lh2_cal_survive_b.txt", dir && dir[0] ? dir : "tests/data");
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
                           lh2_decoder *d, uint64_t *bad_reports, double ootx_s[LH2_CHANNELS])
{
    int64_t first_ns = -1;
    lh2_decoder_init(d, model);
    vive_tick_unwrap u = {0};
    size_t cap = 1 << 16;
    lh_hit *hits = malloc(cap * sizeof *hits);
    assert_non_null(hits);
    *n = 0;
    *bad_reports = 0;
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t len;
    int64_t at;
    while (transport_read_input(t, 0, buf, sizeof buf, &len, &at) == HMD_SUCCESS) {
        if (first_ns < 0)
            first_ns = at;
        track_imu(&u, buf, len);
        if (len < 1 || buf[0] != VIVE_REPORT_LIGHTCAP_INDEX)
            continue;
        vive_lh2_report rep;
        if (vive_decode_lightcap_lh2(buf, len, &u, &rep) != HMD_SUCCESS) {
            (*bad_reports)++;
            continue;
        }
        for (int i = 0; i < rep.count; i++) {
            if (*n == cap)
                assert_non_null(hits = realloc(hits, (cap *= 2) * sizeof *hits));
            *n += (size_t)lh2_decoder_push(d, &rep.ev[i], &hits[*n], NULL);
        }
        for (int c = 0; c < LH2_CHANNELS && ootx_s; c++)
            if (d->ootx_new & (1u << c))
                ootx_s[c] = (double)(at - first_ns) / 1e9;
        d->ootx_new = 0;
    }
    return hits;
}

static void test_pcap_angles_match_survive(void **state)
{
    (void)state;
    lh_sensor_model model;
    transport *t = open_with_model("index_lh2_cal.pcap.gz", &model);
    if (!t)
        skip();
    size_t nb, nh;
    survive_b *b = read_fixture(&nb);
    lh2_decoder d;
    uint64_t bad;
    lh_hit *h = decode_pcap(t, &model, &nh, &d, &bad, NULL);
    transport_close(t);
    /* Both lists are in report order: merge them on (channel, 24-bit ticks). */
    size_t k = 0, ours_extra = 0, missing = 0;
    size_t sensor_differs = 0;
    err_stats e = {0};
    for (size_t i = 0; i < nb; i++) {
        size_t j = k;
        while (j < nh && j < k + 64 &&
               !(h[j].station == b[i].channel &&
                 (h[j].ticks & 0xffffff) == (b[i].ticks & 0xffffff)))
            j++;
        if (j >= nh || j >= k + 64) {
            missing++;
            continue;
        }
        ours_extra += j - k;
        k = j + 1;
        sensor_differs += h[j].sensor != b[i].sensor;
        err_add(&e, &h[j], (int)b[i].plane, b[i].angle);
    }
    print_message("index_lh2_cal: %zu fixture B lines, %zu not found, %zu of our hits between "
                  "them without one, %llu plane differs, angle error max %.3g rad RMS %.3g rad, "
                  "%zu sensors differ; whole file: %zu hits, %llu bad reports\n",
                  nb, missing, ours_extra, (unsigned long long)e.plane_diff, e.max, err_rms(&e),
                  sensor_differs, nh, (unsigned long long)bad);
    assert_true(nb >= 500);
    assert_int_equal(missing, 0);
    assert_int_equal(e.plane_diff, 0);
    assert_true(e.max < 1e-6);
    assert_int_equal(sensor_differs, 0);
    assert_int_equal(bad, 0);
    free(b);
    free(h);
}

/* index_lh2_cal's OOTX, from its 0x28 syncs alone: both stations' frames
 * complete (good CRC, about 8.6 s each: 43 bytes and framing at one bit per
 * turn) and name the stations as libsurvive does ("Got OOTX packet 6
 * a4dbc8a4", "9 dadd6923"), each with the mode of its own channel. */
static void test_pcap_ootx(void **state)
{
    (void)state;
    lh_sensor_model model;
    transport *t = open_with_model("index_lh2_cal.pcap.gz", &model);
    if (!t)
        skip();
    lh2_decoder d;
    uint64_t bad;
    size_t nh;
    double at_s[LH2_CHANNELS] = {0};
    free(decode_pcap(t, &model, &nh, &d, &bad, at_s));
    transport_close(t);
    for (int c = 0; c < LH2_CHANNELS; c++)
        if (d.ootx[c].counts.bits)
            print_message("index_lh2_cal channel %d: %llu OOTX bits, %llu frames (%llu bad CRC, "
                          "%llu truncated), id %08x mode 0x%02x, first at %.2f s\n",
                          c, (unsigned long long)d.ootx[c].counts.bits,
                          (unsigned long long)d.ootx[c].counts.frames,
                          (unsigned long long)d.ootx[c].counts.bad_crc,
                          (unsigned long long)d.ootx[c].counts.truncated, d.station[c].id,
                          d.station[c].mode, at_s[c]);
    assert_int_equal(d.stats.ootx_frames, 2);
    assert_int_equal(d.stats.ootx_bad_payload, 0);
    assert_int_equal(d.station[6].have_ootx, 1);
    assert_int_equal(d.station[6].id, 0xa4dbc8a4u);
    assert_int_equal(d.station[6].channel, 6);
    assert_int_equal(d.station[9].have_ootx, 1);
    assert_int_equal(d.station[9].id, 0xdadd6923u);
    assert_int_equal(d.station[9].channel, 9);
    for (int c = 0; c < LH2_CHANNELS; c++) {
        assert_int_equal(d.ootx[c].counts.bad_crc, 0);
        if (c != 6 && c != 9)
            assert_int_equal(d.station[c].have_ootx, 0);
    }
    /* A frame is 43 bytes and its framing (about 430 bits) at ~51 bits/s. */
    assert_true(at_s[6] > 8.0 && at_s[6] < 19.6);
    assert_true(at_s[9] > 8.0 && at_s[9] < 19.6);
}

/* index-yank-up-down's 7 s hold no whole OOTX frame (libsurvive never gets
 * one either): no station gets a calibration, and none is made up. */
static void test_rec_ootx_incomplete(void **state)
{
    (void)state;
    transport *t = open_capture("index-yank-up-down.rec.gz");
    if (!t)
        skip();
    lh2_decoder d;
    lh2_decoder_init(&d, NULL);
    rec_reader rr = {.t = t};
    lh2_event ev;
    lh_hit h;
    while (rec_next(&rr, &ev))
        lh2_decoder_push(&d, &ev, &h, NULL);
    transport_close(t);
    assert_true(d.ootx[2].counts.bits > 300 && d.ootx[8].counts.bits > 300);
    assert_int_equal(d.stats.ootx_frames, 0);
    assert_int_equal(d.ootx[2].counts.bad_crc + d.ootx[8].counts.bad_crc, 0);
    assert_int_equal(d.ootx_new, 0);
    assert_int_equal(d.station[2].have_ootx + d.station[8].have_ootx, 0);
}

/* ---- synthetic truth: syncs and hits at known times -------------------- */

static lh2_event sync_at(uint64_t ticks, unsigned channel, int bit)
{
    return (lh2_event){.kind = LH2_EVENT_SYNC, .ticks = ticks, .channel = (uint8_t)channel,
                       .ootx = (uint8_t)bit};
}

static lh2_event sweep_at(uint64_t ticks, unsigned channel, unsigned sensor)
{
    return (lh2_event){.kind = LH2_EVENT_SWEEP, .ticks = ticks, .channel = (uint8_t)channel,
                       .sensor = (uint8_t)sensor, .sensor_mapped = 1};
}

/* A station turning at exactly its channel's rate: a hit at phase 2 pi / 3 +
 * x is plane 0 at angle x, at 4 pi / 3 + x plane 1 at x, to 3 ticks (a tick
 * is 2 pi * 50 / 48e6 = 6.5e-6 rad of phase; the sync, the hit and the
 * measured turn are each rounded to one). */
static void test_synthetic_angles(void **state)
{
    (void)state;
    lh2_decoder d;
    lh2_decoder_init(&d, NULL);
    const unsigned ch = 2;
    double turn = 48e6 / lh2_channel_hz(ch);
    uint64_t t0 = 1000000000ull;
    lh_hit h;
    lh2_ootx_bits bits;
    for (int k = 0; k < 3; k++) {
        lh2_event ev = sync_at(t0 + (uint64_t)llround(k * turn), ch, k & 1);
        assert_int_equal(lh2_decoder_push(&d, &ev, &h, &bits), 0);
        assert_int_equal(bits.count, 1);
        assert_int_equal(bits.bit[0], k & 1);
    }
    uint64_t last = t0 + (uint64_t)llround(2 * turn);
    const double xs[] = {-0.9, -0.3, 0.0, 0.25, 0.8};
    for (int plane = 0; plane < 2; plane++)
        for (size_t i = 0; i < sizeof xs / sizeof xs[0]; i++) {
            double phase = (plane ? 4.0 : 2.0) * M_PI / 3.0 + xs[i];
            lh2_event ev = sweep_at(last + (uint64_t)llround(phase / (2 * M_PI) * turn), ch,
                                    (unsigned)(i + 5 * plane));
            assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 1);
            assert_int_equal(h.axis, plane);
            assert_int_equal(h.station, ch);
            assert_int_equal(h.gen, LH_GEN2);
            assert_true(fabs(h.angle_rad - xs[i]) < 3 * 2 * M_PI / turn);
        }
    /* Two turns later (a sync missed) the same phase gives the same angle. */
    lh2_event ev = sweep_at(last + (uint64_t)llround((1 + 1.0 / 3.0) * turn), ch, 20);
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 1);
    assert_true(fabs(h.angle_rad) < 3 * 2 * M_PI / turn);
    /* A sync two turns on: one missed turn, its OOTX bit unknown (-1). */
    ev = sync_at(last + (uint64_t)llround(2 * turn), ch, 1);
    lh2_decoder_push(&d, &ev, &h, &bits);
    assert_int_equal(bits.count, 2);
    assert_int_equal(bits.bit[0], -1);
    assert_int_equal(bits.bit[1], 1);
    assert_int_equal(d.stats.missed_turns, 1);
    /* A sync off the channel's rate is not taken. */
    ev = sync_at(last + (uint64_t)llround(2.5 * turn), ch, 0);
    lh2_decoder_push(&d, &ev, &h, &bits);
    assert_int_equal(bits.count, 0);
    assert_int_equal(d.stats.syncs_off_rate, 1);
    assert_int_equal(d.stats.syncs, 4);
    /* Twenty turns without a sync: the station starts over (one unknown bit,
     * no missed turns counted), and hits use the nominal turn until the
     * next sync measures one. */
    uint64_t again = last + (uint64_t)llround(22 * turn) + 12345;
    ev = sync_at(again, ch, 0);
    lh2_decoder_push(&d, &ev, &h, &bits);
    assert_int_equal(d.stats.restarts, 1);
    assert_int_equal(d.stats.missed_turns, 1);
    assert_int_equal(bits.count, 2);
    assert_int_equal(bits.bit[0], -1);
    ev = sweep_at(again + (uint64_t)llround((2.0 / 3.0 + 0.1 / (2 * M_PI)) * turn), ch, 21);
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 1);
    assert_int_equal(h.axis, 1);
    assert_true(fabs(h.angle_rad - 0.1) < 3 * 2 * M_PI / turn);
    /* A sync from before the last one (a stale entry) also starts over. */
    ev = sync_at(again - 100 * (uint64_t)turn, ch, 1);
    lh2_decoder_push(&d, &ev, &h, &bits);
    assert_int_equal(d.stats.restarts, 2);
}

/* ---- bad input ------------------------------------------------------------ */

static void test_bad_events(void **state)
{
    (void)state;
    lh_sensor_model m = {.count = 24};
    for (int i = 0; i < LH_MAX_SENSORS; i++)
        m.channel_map[i] = (int8_t)(i < 24 ? 23 - i : -1);
    lh2_decoder d;
    lh2_decoder_init(&d, &m);
    lh_hit h;
    /* A hit before any sync of its station. */
    lh2_event ev = sweep_at(5000, 3, 1);
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    assert_int_equal(d.stats.no_sync, 1);
    ev = sync_at(1000000, 3, 0);
    lh2_decoder_push(&d, &ev, &h, NULL);
    /* A channel past 15 (a .rec can say anything). */
    ev = sync_at(1000000, 17, 0);
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    ev = sweep_at(1000100, 17, 1);
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    assert_int_equal(d.stats.bad_channel, 2);
    /* Sensors past the model: a model index >= count, and a report id the
     * channel map does not answer. */
    ev = sweep_at(1000200, 3, 24);
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    ev = sweep_at(1000300, 3, 30);
    ev.sensor_mapped = 0;
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    ev = sweep_at(1000300, 3, 200);
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    assert_int_equal(d.stats.bad_sensor, 3);
    /* Report id 2 maps to model index 21. */
    ev = sweep_at(1000300, 3, 2);
    ev.sensor_mapped = 0;
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 1);
    assert_int_equal(h.sensor, 21);
    /* A hit eleven turns after its sync is stale. */
    ev = sweep_at(1000000 + 11 * 48000000ull / 50, 3, 1);
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    assert_int_equal(d.stats.stale, 1);
    /* With no raw hit seen yet an angle is a hit; a NaN one, one past pi and
     * a plane past 1 are refused. */
    lh2_decoder_init(&d, &m);
    ev = (lh2_event){.kind = LH2_EVENT_ANGLE, .channel = 3, .sensor = 4, .sensor_mapped = 1,
                     .angle_rad = NAN};
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    ev.angle_rad = 4.0; /* past +-pi: no rotor phase gives it */
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    ev.angle_rad = 0.25;
    ev.plane = 2;
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 0);
    assert_int_equal(d.stats.bad_value, 3);
    ev.angle_rad = 0.25;
    ev.plane = 1;
    assert_int_equal(lh2_decoder_push(&d, &ev, &h, NULL), 1);
    assert_int_equal(h.axis, 1);
    assert_true(h.angle_rad == 0.25);
}

static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

/* A 0x28 report: channel 6, a sync, channel 9, a sweep of sensor 5. */
static size_t good_0x28(uint8_t b[64])
{
    memset(b, 0, 64);
    b[0] = 0x28;
    uint8_t *p = b + 2;
    *p++ = 0x61;
    put32(p, (0x123456u << 2) | (1u << 26)), p += 4;
    *p++ = 0x91;
    put32(p, (5u << 27) | (0x234567u << 3) | 0x4u | 0x2u), p += 4;
    b[1] = (uint8_t)(p - (b + 2));
    return 64;
}

static void test_bad_0x28(void **state)
{
    (void)state;
    uint8_t b[64];
    vive_lh2_report rep;
    size_t len = good_0x28(b);
    /* The device's count re-based 2^32 + 5 ticks ahead of the raw ticks (a
     * reset): times follow the count, by their distance from the raw ticks. */
    vive_tick_unwrap imu = {.started = 1, .last = 0x7000000u, .value = 0x107000005ull};
    assert_int_equal(vive_decode_lightcap_lh2(b, len, &imu, &rep), HMD_SUCCESS);
    assert_int_equal(rep.count, 2);
    assert_int_equal(rep.ev[0].kind, LH2_EVENT_SYNC);
    assert_int_equal(rep.ev[0].channel, 6);
    assert_int_equal(rep.ev[0].ootx, 1);
    assert_int_equal(rep.ev[0].ticks, 0x107123456ull + 5);
    assert_int_equal(rep.ev[1].kind, LH2_EVENT_SWEEP);
    assert_int_equal(rep.ev[1].channel, 9);
    assert_int_equal(rep.ev[1].sensor, 5);
    assert_int_equal(rep.ev[1].half_tick, 1);
    assert_int_equal(rep.ev[1].ticks, 0x107234567ull + 5);
    /* A time just before the raw reference wrapped past 2^24: behind it. */
    imu.last = 0x7fffff0u;
    imu.value = 0x7fffff0u;
    put32(b + 3, 0x000010u << 2);
    assert_int_equal(vive_decode_lightcap_lh2(b, len, &imu, &rep), HMD_SUCCESS);
    assert_int_equal(rep.ev[0].ticks, 0x8000010ull);
    put32(b + 3, 0xffffe0u << 2);
    assert_int_equal(vive_decode_lightcap_lh2(b, len, &imu, &rep), HMD_SUCCESS);
    assert_int_equal(rep.ev[0].ticks, 0x7ffffe0ull);
    good_0x28(b);
    /* No IMU yet: the wire's 24 bits as they are. */
    assert_int_equal(vive_decode_lightcap_lh2(b, len, NULL, &rep), HMD_SUCCESS);
    assert_int_equal(rep.ev[0].ticks, 0x123456ull);
    /* Cut short: fewer bytes than a 0x28 report has. */
    assert_int_equal(vive_decode_lightcap_lh2(b, 40, NULL, &rep), HMD_ERROR_BAD_REPORT);
    assert_int_equal(rep.count, 0);
    assert_non_null(rep.why);
    assert_int_equal(vive_decode_lightcap_lh2(b, 1, NULL, &rep), HMD_ERROR_BAD_REPORT);
    /* A used-byte count past the report, and one that cuts the last word. */
    b[1] = 63;
    assert_int_equal(vive_decode_lightcap_lh2(b, len, NULL, &rep), HMD_ERROR_BAD_REPORT);
    assert_int_equal(rep.count, 0);
    good_0x28(b);
    b[1] = 9;
    assert_int_equal(vive_decode_lightcap_lh2(b, len, NULL, &rep), HMD_ERROR_BAD_REPORT);
    assert_int_equal(rep.count, 0);
    /* A word before any channel byte is skipped, counted. */
    good_0x28(b);
    memmove(b + 2, b + 3, 9);
    b[1] = 9;
    assert_int_equal(vive_decode_lightcap_lh2(b, len, NULL, &rep), HMD_SUCCESS);
    assert_int_equal(rep.no_channel, 1);
    assert_int_equal(rep.count, 1);
    assert_int_equal(rep.ev[0].channel, 9);
    /* An entry of unknown meaning ends the parse; what came before stands. */
    good_0x28(b);
    b[7] = 0x0b;
    assert_int_equal(vive_decode_lightcap_lh2(b, len, NULL, &rep), HMD_SUCCESS);
    assert_int_equal(rep.unknown, 1);
    assert_int_equal(rep.count, 1);
    /* The wrong report id. */
    good_0x28(b);
    b[0] = 0x25;
    assert_int_equal(vive_decode_lightcap_lh2(b, len, NULL, &rep), HMD_ERROR_BAD_REPORT);
}

/* A transport that records the feature reports sent to it. */
typedef struct sent_features {
    transport base;
    uint8_t sent[4][8];
    size_t len[4];
    int n, fail_at;
} sent_features;

static hmd_result record_feature(transport *t, const uint8_t *buf, size_t len)
{
    sent_features *f = (sent_features *)t;
    if (f->n == f->fail_at)
        return HMD_ERROR_DEVICE_LOST;
    assert_true(f->n < 4 && len <= 8);
    memcpy(f->sent[f->n], buf, len);
    f->len[f->n++] = len;
    return HMD_SUCCESS;
}

/* The raw-mode request: 0x04 {04 01 00 00 00}, then 0x07 {07 03 00 00 00},
 * as index_lh2_cal's host sent them on the first 0x27; a failure stops it. */
static void test_raw_mode_request(void **state)
{
    (void)state;
    static const transport_ops ops = {.send_feature = record_feature};
    sent_features f = {.base.ops = &ops, .fail_at = -1};
    assert_int_equal(vive_lh2_request_raw_mode(&f.base), HMD_SUCCESS);
    static const uint8_t mode[5] = {0x04, 0x01, 0, 0, 0}, more[5] = {0x07, 0x03, 0, 0, 0};
    assert_int_equal(f.n, 2);
    assert_int_equal(f.len[0], 5);
    assert_memory_equal(f.sent[0], mode, 5);
    assert_int_equal(f.len[1], 5);
    assert_memory_equal(f.sent[1], more, 5);
    sent_features g = {.base.ops = &ops, .fail_at = 0};
    assert_int_equal(vive_lh2_request_raw_mode(&g.base), HMD_ERROR_DEVICE_LOST);
    assert_int_equal(g.n, 0);
}

/* A .rec's light lines with broken fields: each is skipped with its line
 * number, the good lines around them arrive. */
static void test_rec_bad_fields(void **state)
{
    (void)state;
    char path[] = "/tmp/test_lh2_decode_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    assert_non_null(f);
    fputs("0.1 T20 CONFIG {\"device_class\" : \"hmd\"}\n"
          "0.2 T20 Y 2 1000 1 0\n"
          "0.3 T20 B 2 3 1500 0 nan\n"
          "0.4 T20 W 2 3 1500 1\n"
          "0.5 T20 B 2 3 1500 0 inf\n"
          "0.6 T20 W 2 x3 1500 1\n"
          "0.7 T20 W 2 3 99999999999 1\n"
          "0.8 T20 W 2 3\n"
          "0.9 T20 W 17 3 1600 0\n"
          "1.0 T20 B 2 3 1500 1 -2.5e-01\n",
          f);
    fclose(f);
    transport_open_info oi = {.path = path, .pacing = HMD_PACING_FAST};
    transport *t = NULL;
    char err[TRANSPORT_ERROR_MAX];
    assert_int_equal(transport_open_replay(&oi, &t, err), HMD_SUCCESS);
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t len;
    int64_t at;
    static const char *const expect[] = {
        "good", "line 3: 'B' angle field 'nan' is not a finite number", "good",
        "line 5: 'B' angle field 'inf'", "line 6: 'W' sensor field 'x3'",
        "line 7: 'W' ticks field 99999999999 is not an integer", "line 8: 'W' has 2 of 4",
        "good", "good",
    };
    lh2_event ev[4];
    int good = 0;
    for (size_t i = 0; i < sizeof expect / sizeof expect[0]; i++) {
        hmd_result r = transport_read_input(t, 0, buf, sizeof buf, &len, &at);
        if (!strcmp(expect[i], "good")) {
            assert_int_equal(r, HMD_SUCCESS);
            assert_int_equal(vive_decode_rec_light(buf, len, NULL, &ev[good++]), HMD_SUCCESS);
        } else {
            assert_int_equal(r, HMD_ERROR_BAD_LINE);
            if (!strstr(t->error, expect[i]))
                fail_msg("'%s' does not say '%s'", t->error, expect[i]);
        }
    }
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &len, &at), HMD_END_OF_STREAM);
    transport_close(t);
    remove(path);
    assert_int_equal(ev[0].kind, LH2_EVENT_SYNC);
    assert_int_equal(ev[0].ootx, 1);
    assert_int_equal(ev[1].kind, LH2_EVENT_SWEEP);
    assert_int_equal(ev[1].half_tick, 1);
    assert_int_equal(ev[1].ticks, 1500);
    assert_int_equal(ev[3].kind, LH2_EVENT_ANGLE);
    assert_true(ev[3].angle_rad == -0.25);
    /* The channel past 15 travels (a u8 field) and the decoder refuses it. */
    lh2_decoder d;
    lh2_decoder_init(&d, NULL);
    lh_hit h;
    assert_int_equal(ev[2].channel, 17);
    assert_int_equal(lh2_decoder_push(&d, &ev[2], &h, NULL), 0);
    assert_int_equal(d.stats.bad_channel, 1);
}

/* Deterministic noise for the random test (xorshift64*). */
static uint64_t rnd(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ull;
}

/* 200,000 random 0x28 reports (any used count, any bytes, the time base
 * stepping on, back, far) through the report parser and the decoder, with
 * a shuffled model of 24 sensors: every hit is well-formed, every event is
 * counted once, and the OOTX framers find no frame in noise (a chance CRC
 * match is 2^-32 per candidate frame). */
static void test_random_reports(void **state)
{
    (void)state;
    lh_sensor_model m = {.count = 24};
    for (int i = 0; i < LH_MAX_SENSORS; i++)
        m.channel_map[i] = (int8_t)(i < 28 ? (i * 7) % 28 - 4 : -1); /* -4..23 */
    lh2_decoder d;
    lh2_decoder_init(&d, &m);
    uint64_t seed = 0x1234567, ref = 1ull << 33, events = 0, hits = 0, bad = 0;
    uint8_t b[64];
    for (int k = 0; k < 200000; k++) {
        for (int i = 0; i < 64; i += 8) {
            uint64_t r = rnd(&seed);
            memcpy(b + i, &r, 8);
        }
        b[0] = 0x28;
        b[1] = (uint8_t)(rnd(&seed) % 70);
        uint64_t step = rnd(&seed) % 16;
        if (step < 12)
            ref += rnd(&seed) % 100000;
        else if (step < 14)
            ref -= rnd(&seed) % 1000000;
        else
            ref += rnd(&seed) % (1ull << 30);
        vive_lh2_report rep;
        vive_tick_unwrap imu = {.started = 1, .last = (uint32_t)(ref * 3), .value = ref};
        if (vive_decode_lightcap_lh2(b, 64, &imu, &rep) != HMD_SUCCESS) {
            assert_int_equal(rep.count, 0);
            bad++;
            continue;
        }
        assert_true(rep.count >= 0 && rep.count <= VIVE_LH2_EVENTS_MAX);
        for (int i = 0; i < rep.count; i++) {
            lh_hit h;
            events++;
            if (!lh2_decoder_push(&d, &rep.ev[i], &h, NULL))
                continue;
            hits++;
            assert_true(h.station < LH2_CHANNELS && h.axis < 2 && h.sensor < m.count);
            assert_true(h.gen == LH_GEN2 && isfinite(h.angle_rad));
            assert_true(h.angle_rad >= -4 * M_PI / 3 && h.angle_rad <= 2 * M_PI);
        }
    }
    const lh2_stats *s = &d.stats;
    uint64_t counted = s->syncs + s->syncs_off_rate + s->hits + s->angles + s->angles_compared +
                       s->angles_ignored +
                       s->no_sync + s->stale + s->bad_channel + s->bad_sensor + s->bad_value;
    print_message("random 0x28: %llu refused, %llu events, %llu hits, %llu syncs taken, "
                  "%llu bad sensors\n",
                  (unsigned long long)bad, (unsigned long long)events, (unsigned long long)hits,
                  (unsigned long long)s->syncs, (unsigned long long)s->bad_sensor);
    assert_int_equal(counted, events);
    assert_int_equal(s->hits, hits);
    assert_true(bad > 0 && hits > 0 && s->bad_sensor > 0);
    assert_int_equal(s->ootx_frames, 0);
}

/* The LH2 OOTX payload of index_lh2_cal's channel-6 station, as its frame
 * (good CRC) carries it: libsurvive names that station a4dbc8a4. */
static void test_ootx_payload(void **state)
{
    (void)state;
    static const char hex[] = "080aa4c8dba400006c985aaa9e29010f4bacba34007f0112414f41d09b3699"
                              "8600193a5e3eb7b206b278e4";
    uint8_t p[LH2_OOTX_PAYLOAD_LEN];
    for (size_t i = 0; i < sizeof p; i++)
        assert_int_equal(sscanf(hex + 2 * i, "%2hhx", &p[i]), 1);
    lh_station_info s;
    assert_int_equal(lh2_ootx_decode(p, sizeof p, &s, NULL, 0), HMD_SUCCESS);
    assert_int_equal(s.have_ootx, 1);
    assert_int_equal(s.id, 0xa4dbc8a4u);
    assert_int_equal(s.channel, 6);
    assert_int_equal(s.fw_version, 0x0a08);
    /* Factory terms are small corrections (radians), gravity is up (y). */
    for (int a = 0; a < 2; a++) {
        assert_true(fabsf(s.axis[a].phase) < 0.1f && fabsf(s.axis[a].tilt) < 0.1f);
        assert_true(fabsf(s.axis[a].ogee_mag) < 0.5f && s.axis[a].ogee_mag != 0.0f);
    }
    assert_true(s.gravity[1] > 0.99f);
    /* Short, and a NaN half float: refused, out untouched. */
    lh_station_info before = s;
    char err[128] = "";
    assert_int_equal(lh2_ootx_decode(p, sizeof p - 1, &s, err, sizeof err), HMD_ERROR_BAD_REPORT);
    assert_non_null(strstr(err, "43 bytes"));
    p[11] = 0x7e; /* tilt[0] high byte: exponent all ones, mantissa set */
    assert_int_equal(lh2_ootx_decode(p, sizeof p, &s, err, sizeof err), HMD_ERROR_BAD_REPORT);
    assert_non_null(strstr(err, "not finite"));
    assert_memory_equal(&s, &before, sizeof s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rec_angles_match_b_lines),
        cmocka_unit_test(test_pcap_angles_match_survive),
        cmocka_unit_test(test_pcap_ootx),
        cmocka_unit_test(test_rec_ootx_incomplete),
        cmocka_unit_test(test_synthetic_angles),
        cmocka_unit_test(test_bad_events),
        cmocka_unit_test(test_bad_0x28),
        cmocka_unit_test(test_rec_bad_fields),
        cmocka_unit_test(test_raw_mode_request),
        cmocka_unit_test(test_random_reports),
        cmocka_unit_test(test_ootx_payload),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
