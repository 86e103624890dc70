/*
 * lh1_decode: angles from pulses with known angles, OOTX carried in sync
 * data bits, each rejection reason on hand-made pulses, and the real Vive
 * capture (vive_cal.pcap.gz): both stations' OOTX frames with a good CRC,
 * hits per station and axis, angles around the centre, rejections rare.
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

#include "lighthouse/lh1_decode.h"
#include "lighthouse/lh_solve.h"
#include "optics_fixtures.h"
#include "pcap_reader.h"
#include "synth.h"
#include "synth_light.h"
#include "usbmon.h"
#include "vive/vive_reports.h"

#define PAIR_TICKS 19550
#define HITS_MAX 200000

/* Collects what the decoder emits. */
typedef struct sink {
    lh1_decoder d;
    lh_hit *hits;
    size_t n, cap;
} sink;

static void sink_init(sink *s, const lh_sensor_model *m)
{
    lh1_decoder_init(&s->d, m);
    s->cap = HITS_MAX;
    s->hits = calloc(s->cap, sizeof *s->hits);
    s->n = 0;
}

static void sink_push(sink *s, uint8_t id, uint16_t len, uint64_t start)
{
    lh_hit h[LH1_HITS_PER_PUSH];
    size_t k = lh1_decoder_push(&s->d, id, len, start, h, LH1_HITS_PER_PUSH);
    for (size_t i = 0; i < k && s->n < s->cap; i++)
        s->hits[s->n++] = h[i];
}

static void sink_finish(sink *s)
{
    lh_hit h[LH1_HITS_PER_PUSH];
    size_t k = lh1_decoder_finish(&s->d, h, LH1_HITS_PER_PUSH);
    for (size_t i = 0; i < k && s->n < s->cap; i++)
        s->hits[s->n++] = h[i];
}

/* A flash seen by sensors 0..n-1, starts and lengths spread as on vive_cal. */
static void flash(sink *s, uint64_t t, int k, int n)
{
    for (int i = 0; i < n; i++)
        sink_push(s, (uint8_t)i, (uint16_t)(2950 + 500 * k + (i * 37) % 200 - 100),
                  t + (uint64_t)((i * 53) % 170));
}

/* One slot: station 0 flashes at t, station 1 PAIR_TICKS later; `sweeper`
 * sweeps `axis`; data bits d0, d1. */
static void slot(sink *s, uint64_t t, int sweeper, int axis, int d0, int d1)
{
    flash(s, t, (sweeper != 0) * 4 + d0 * 2 + axis, 14);
    flash(s, t + PAIR_TICKS, (sweeper != 1) * 4 + d1 * 2 + axis, 14);
}

/* Start ticks of a hit of `len` whose centre sits at `angle` of a sweep
 * whose sync median is at t_sync (the flash's median start). */
static uint64_t hit_start(uint64_t t_sync, double angle, uint16_t len)
{
    double mid = (double)t_sync + 200000.0 + angle * 400000.0 / M_PI;
    return (uint64_t)llround(mid - len / 2.0);
}

#define FLASH_MEDIAN 84 /* the median of (i * 53) % 170 over 14 sensors, as flash() spreads them */

static void test_angles_known(void **state)
{
    (void)state;
    sink s;
    sink_init(&s, NULL);
    uint64_t t0 = 1000000;
    int nslots = 80;
    double want[80][4];
    /* each slot: 4 sensors at known angles, station and axis cycling as the
     * real stations do (0/axis 0, 0/axis 1, 1/axis 0, 1/axis 1) */
    for (int i = 0; i < nslots; i++) {
        uint64_t t = t0 + (uint64_t)i * LH1_SLOT_TICKS;
        int st = (i >> 1) & 1, ax = i & 1;
        slot(&s, t, st, ax, 0, 0);
        uint64_t ts = t + (st ? PAIR_TICKS : 0) + FLASH_MEDIAN;
        for (int j = 0; j < 4; j++) {
            want[i][j] = (-0.6 + 0.4 * j + 0.004 * i) * (st ? -1 : 1);
            sink_push(&s, (uint8_t)(10 + j), 150, hit_start(ts, want[i][j], 150));
        }
    }
    sink_finish(&s);
    assert_int_equal(s.n, (size_t)nslots * 4);
    double worst = 0;
    for (size_t k = 0; k < s.n; k++) {
        int i = (int)(k / 4), j = (int)(k % 4);
        const lh_hit *h = &s.hits[k];
        assert_int_equal(h->station, (i >> 1) & 1);
        assert_int_equal(h->axis, i & 1);
        assert_int_equal(h->sensor, 10 + j);
        assert_int_equal(h->gen, LH_GEN1);
        assert_int_equal(h->length_ticks, 150);
        double e = fabs(h->angle_rad - want[i][j]);
        worst = e > worst ? e : worst;
    }
    /* the pulse start is rounded to a tick: half a tick of 400,000 per pi */
    print_message("worst angle error %.3g rad (bound %.3g)\n", worst, M_PI / 800000.0);
    assert_true(worst <= M_PI / 800000.0 + 1e-12);
    assert_int_equal(s.d.counts.syncs, (uint64_t)nslots * 2);
    assert_int_equal(s.d.counts.per_axis[0][0] + s.d.counts.per_axis[0][1] +
                         s.d.counts.per_axis[1][0] + s.d.counts.per_axis[1][1], s.n);
    free(s.hits);
}

static void test_ootx_in_syncs(void **state)
{
    (void)state;
    uint8_t payload[33];
    for (int i = 0; i < 33; i++)
        payload[i] = (uint8_t)(i * 11 + 3);
    payload[2] = 0x78, payload[3] = 0x56, payload[4] = 0x34, payload[5] = 0x12; /* id */
    memset(payload + 6, 0, 27 - 6 + 4); /* calibration zero: finite */
    uint8_t bits[1024];
    size_t nb = lh_ootx_encode(payload, 33, bits, sizeof bits);
    sink s;
    sink_init(&s, NULL);
    /* station 1 carries the frame; station 0 a run of zeros (no frame) */
    for (size_t i = 0; i < nb + 40; i++)
        slot(&s, 5000000 + i * LH1_SLOT_TICKS, (int)(i & 1), 0, 0, i < nb ? bits[i] : 0);
    sink_finish(&s);
    assert_int_equal(s.d.ootx[1].counts.frames, 1);
    assert_int_equal(s.d.station[1].have_ootx, 1);
    assert_true(s.d.station[1].id == 0x12345678u);
    assert_int_equal(s.d.ootx[0].counts.frames, 0);
    assert_int_equal(s.d.station[0].have_ootx, 0);

    /* a station-1 sync missing mid-frame breaks the frame: truncated, and no
     * frame from the bits around the gap */
    free(s.hits);
    sink_init(&s, NULL);
    for (size_t i = 0; i < nb + 40; i++) {
        uint64_t t = 5000000 + i * LH1_SLOT_TICKS;
        if (i == nb / 2)
            flash(&s, t, 4, 14); /* station 0 only */
        else
            slot(&s, t, 0, 0, 0, i < nb ? bits[i] : 0);
    }
    sink_finish(&s);
    assert_int_equal(s.d.ootx[1].counts.frames, 0);
    assert_int_equal(s.d.ootx[1].counts.truncated, 1);
    free(s.hits);
}

static void test_bad_sync_length(void **state)
{
    (void)state;
    sink s;
    sink_init(&s, NULL);
    /* merged length 7000 (k would be 8) and 2600 (below k = 0) */
    for (int i = 0; i < 14; i++)
        sink_push(&s, (uint8_t)i, 7000, 1000000 + (uint64_t)i * 10);
    for (int i = 0; i < 14; i++)
        sink_push(&s, (uint8_t)i, 2600, 1400000 + (uint64_t)i * 10);
    /* and a hit after them: nobody sweeps */
    sink_push(&s, 3, 150, 1600000);
    sink_finish(&s);
    assert_int_equal(s.d.counts.sync_bad_length, 2);
    assert_int_equal(s.d.counts.syncs, 0);
    assert_int_equal(s.d.counts.no_sweep, 1);
    assert_int_equal(s.n, 0);
    free(s.hits);
}

static void test_sensor_past_model(void **state)
{
    (void)state;
    lh_sensor_model m;
    memset(&m, 0, sizeof m);
    m.count = 20;
    for (int i = 0; i < LH_MAX_SENSORS; i++)
        m.channel_map[i] = (int8_t)(i < 20 ? 19 - i : -1); /* reversed, as an Index map is shuffled */
    m.channel_map[25] = 40; /* past the model */
    sink s;
    sink_init(&s, &m);
    slot(&s, 1000000, 0, 1, 0, 0);
    sink_push(&s, 2, 150, hit_start(1000000 + FLASH_MEDIAN, 0.1, 150));
    sink_push(&s, 22, 150, hit_start(1000000 + FLASH_MEDIAN, 0.2, 150)); /* map -1 */
    sink_push(&s, 25, 150, hit_start(1000000 + FLASH_MEDIAN, 0.3, 150)); /* maps past count */
    sink_push(&s, 200, 150, hit_start(1000000 + FLASH_MEDIAN, 0.3, 150)); /* id past 32 */
    sink_finish(&s);
    assert_int_equal(s.d.counts.sensor_unknown, 3);
    assert_int_equal(s.n, 1);
    assert_int_equal(s.hits[0].sensor, 17);
    assert_int_equal(s.hits[0].axis, 1);
    free(s.hits);
}

static void test_strays(void **state)
{
    (void)state;
    sink s;
    sink_init(&s, NULL);
    sink_push(&s, 1, 150, 500000); /* before any sync */
    assert_int_equal(s.d.counts.no_sweep, 1);
    uint64_t t = 1000000, ts = t + FLASH_MEDIAN;
    slot(&s, t, 0, 0, 0, 0);
    sink_push(&s, 2, 1500, hit_start(ts, 0.0, 1500));  /* too long for a hit, too short for a sync */
    sink_push(&s, 3, 0, hit_start(ts, 0.0, 0));        /* zero length */
    sink_push(&s, 4, 150, hit_start(ts, 1.3, 150));    /* 74 degrees: outside the window */
    sink_push(&s, 5, 150, hit_start(ts, -1.3, 150));
    sink_push(&s, 6, 150, hit_start(ts, 0.2, 150));    /* twice: a reflection */
    sink_push(&s, 6, 150, hit_start(ts, 0.4, 150));
    sink_push(&s, 7, 150, hit_start(ts, -0.2, 150));   /* the one good hit */
    /* next slot; a short pulse inside its first flash, and a late piece of
     * the flash after it has closed (a weakly lit sensor) */
    t += LH1_SLOT_TICKS;
    flash(&s, t, 4, 7);
    sink_push(&s, 8, 200, t + 100);
    flash(&s, t + 300, 4, 7);
    sink_push(&s, 9, 40, t + 5500);
    sink_finish(&s);
    assert_int_equal(s.d.counts.bad_length, 2);
    assert_int_equal(s.d.counts.outside_window, 2);
    assert_int_equal(s.d.counts.multi_hit, 2);
    assert_int_equal(s.d.counts.in_sync, 2);
    assert_int_equal(s.n, 1);
    assert_int_equal(s.hits[0].sensor, 7);
    assert_true(fabs(s.hits[0].angle_rad + 0.2) < 1e-5);

    /* a hidden station 0: station 1's sync is placed by its phase */
    free(s.hits);
    sink_init(&s, NULL);
    slot(&s, 1000000, 1, 0, 0, 0);
    flash(&s, 1000000 + 3 * LH1_SLOT_TICKS + PAIR_TICKS, 0, 14);
    sink_push(&s, 9, 150, hit_start(1000000 + 3 * LH1_SLOT_TICKS + PAIR_TICKS + FLASH_MEDIAN, 0.5, 150));
    sink_finish(&s);
    assert_int_equal(s.n, 1);
    assert_int_equal(s.hits[0].station, 1);
    /* a capacity of 0 drops and counts */
    lh1_decoder d;
    lh1_decoder_init(&d, NULL);
    for (int i = 0; i < 14; i++)
        lh1_decoder_push(&d, (uint8_t)i, 3000, 1000000, NULL, 0);
    lh1_decoder_push(&d, 3, 150, 1000000 + 200000, NULL, 0);
    assert_int_equal(lh1_decoder_finish(&d, NULL, 0), 0);
    assert_int_equal(d.counts.dropped_capacity, 1);
    assert_int_equal(d.counts.hits, 0);
    free(s.hits);
}

/* Random pulses (any id, length and step, time running backwards too):
 * whatever comes out is a well-formed hit, and every pulse is accounted
 * for. ASan and UBSan watch the rest. */
static void test_random_pulses(void **state)
{
    (void)state;
    lh_sensor_model m;
    memset(&m, 0, sizeof m);
    m.count = 24;
    for (int i = 0; i < LH_MAX_SENSORS; i++)
        m.channel_map[i] = (int8_t)(i < 24 ? (i * 7) % 24 : -1);
    uint64_t x = 0x9e3779b97f4a7c15ull;
    for (int round = 0; round < 4; round++) {
        lh1_decoder d;
        lh1_decoder_init(&d, round & 1 ? &m : NULL);
        uint64_t t = 1000000, out = 0;
        for (int i = 0; i < 200000; i++) {
            x ^= x << 13, x ^= x >> 7, x ^= x << 17;
            uint8_t id = (uint8_t)(x & 0x3f);
            uint16_t len = (uint16_t)(x >> 8);
            if (round >= 2) /* mostly plausible lengths: syncs and hits */
                len = (x >> 30) & 1 ? (uint16_t)(2600 + (x >> 40) % 4500) : (uint16_t)((x >> 40) % 400);
            int64_t step = (int64_t)((x >> 20) % 60000) - 5000;
            if (((x >> 50) & 0xff) == 0)
                step = -(int64_t)((x >> 24) % 900000); /* far back */
            t = (uint64_t)((int64_t)t + step);
            lh_hit h[LH1_HITS_PER_PUSH];
            size_t n = lh1_decoder_push(&d, id, len, t, h, (size_t)(i % 3 ? LH1_HITS_PER_PUSH : 3));
            for (size_t k = 0; k < n; k++) {
                assert_true(isfinite(h[k].angle_rad) && fabs(h[k].angle_rad) < 1.2);
                assert_true(h[k].station < 2 && h[k].axis < 2);
                assert_true(h[k].sensor < (round & 1 ? 24 : LH_MAX_SENSORS));
                assert_true(h[k].length_ticks > 0 && h[k].length_ticks <= LH1_HIT_MAX_TICKS);
            }
            out += n;
        }
        lh_hit h[LH1_HITS_PER_PUSH];
        out += lh1_decoder_finish(&d, h, LH1_HITS_PER_PUSH);
        const lh1_counts *c = &d.counts;
        assert_int_equal(c->pulses, 200000);
        assert_int_equal(c->hits, out);
        assert_true(c->hits + c->sensor_unknown + c->bad_length + c->outside_window + c->no_sweep +
                        c->in_sync + c->multi_hit + c->dropped_capacity <= c->pulses);
        print_message("random pulses, round %d: %llu syncs, %llu hits, %llu impossible syncs\n",
                      round, (unsigned long long)c->syncs, (unsigned long long)c->hits,
                      (unsigned long long)c->sync_bad_length);
        if (round & 1)
            assert_true(c->sensor_unknown > 0);
        if (round >= 2) /* the plausible rounds do reach the hit path */
            assert_true(c->syncs > 0 && c->hits > 0);
    }
    /* random bits into OOTX: counted, never a frame with a bad CRC */
    lh_ootx o;
    lh_ootx_init(&o);
    for (int i = 0; i < 1000000; i++) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        /* long zero runs now and then, so preambles occur */
        lh_ootx_push_bit(&o, ((x >> 10) & 0x7) ? (int)(x & 1) : 0);
    }
    assert_int_equal(o.counts.bits, 1000000);
    print_message("random OOTX bits: %llu frames, %llu bad CRC, %llu truncated, %llu too long\n",
                  (unsigned long long)o.counts.frames, (unsigned long long)o.counts.bad_crc,
                  (unsigned long long)o.counts.truncated, (unsigned long long)o.counts.too_long);
    assert_true(o.counts.truncated + o.counts.bad_crc + o.counts.too_long > 0);
}

/* ---- the real capture ---- */

static const char *capture_path(char *buf, size_t cap, const char *name)
{
    FILE *f = fopen(optics_fixture_capture_path(buf, cap, name), "rb");
    if (!f)
        print_message("captures not found at %s: skipping (set CAPTURES=DIR)\n", buf);
    return f && !fclose(f) ? buf : NULL;
}

/* Pushes every light entry of the capture's 0x25 reports through s,
 * unwrapping each entry's ticks against the newest seen (signed 32-bit
 * steps: entries are not in time order). Returns the entries pushed. */
static long replay_light(sink *s, const char *path)
{
    pcap_reader r;
    char err[256];
    if (pcap_reader_open(&r, path, err, sizeof err) != 0)
        fail_msg("%s", err);
    pcap_record rec;
    long pushed = 0;
    int started = 0;
    uint32_t last = 0;
    uint64_t value = 0;
    while (pcap_reader_next(&r, &rec, err, sizeof err) == 1) {
        usbmon_hdr h;
        size_t hl = usbmon_decode(rec.data, rec.incl_len, r.linktype, &h);
        if (!hl || h.type != 'C' || h.xfer != USBMON_XFER_INTR || !(h.endpoint & 0x80) || h.status)
            continue;
        vive_lightcap_result lc;
        if (rec.incl_len - hl != VIVE_REPORT_LIGHTCAP_LEN || rec.data[hl] != VIVE_REPORT_LIGHTCAP ||
            vive_decode_lightcap(rec.data + hl, rec.incl_len - hl, &lc) != HMD_SUCCESS)
            continue;
        for (int i = 0; i < lc.pulse_count; i++) {
            const vive_light_pulse *p = &lc.pulses[i];
            if (!started) {
                started = 1;
                value = p->ticks;
                last = p->ticks;
            }
            int32_t step = (int32_t)(p->ticks - last);
            uint64_t t = (uint64_t)((int64_t)value + step);
            if (step > 0) {
                value = t;
                last = p->ticks;
            }
            sink_push(s, p->sensor, p->length_ticks, t);
            pushed++;
        }
    }
    pcap_reader_close(&r);
    sink_finish(s);
    return pushed;
}

static void test_vive_cal(void **state)
{
    (void)state;
    char path[512];
    if (!capture_path(path, sizeof path, "vive_cal.pcap.gz"))
        skip();
    sink s;
    sink_init(&s, NULL);
    long pushed = replay_light(&s, path);
    const lh1_counts *c = &s.d.counts;
    print_message("vive_cal: %ld pulses, %llu syncs, %llu hits (s0 %llu/%llu, s1 %llu/%llu)\n",
                  pushed, (unsigned long long)c->syncs, (unsigned long long)c->hits,
                  (unsigned long long)c->per_axis[0][0], (unsigned long long)c->per_axis[0][1],
                  (unsigned long long)c->per_axis[1][0], (unsigned long long)c->per_axis[1][1]);
    print_message("rejected: unknown %llu, length %llu, window %llu, no sweep %llu, in sync %llu, "
                  "multi %llu, conflict %llu, bad sync %llu\n",
                  (unsigned long long)c->sensor_unknown, (unsigned long long)c->bad_length,
                  (unsigned long long)c->outside_window, (unsigned long long)c->no_sweep,
                  (unsigned long long)c->in_sync, (unsigned long long)c->multi_hit,
                  (unsigned long long)c->sync_conflict, (unsigned long long)c->sync_bad_length);
    for (int i = 0; i < 2; i++) {
        const lh_station_info *st = &s.d.station[i];
        print_message("station %d: OOTX %llu frames, %llu bad CRC, %llu truncated; id %08x fw %u "
                      "mode %u phase %.4f/%.4f tilt %.4f/%.4f gravity %.3f %.3f %.3f\n",
                      i, (unsigned long long)s.d.ootx[i].counts.frames,
                      (unsigned long long)s.d.ootx[i].counts.bad_crc,
                      (unsigned long long)s.d.ootx[i].counts.truncated, (unsigned)st->id,
                      st->fw_version, st->mode, st->axis[0].phase, st->axis[1].phase,
                      st->axis[0].tilt, st->axis[1].tilt, st->gravity[0], st->gravity[1],
                      st->gravity[2]);
    }
    assert_int_equal(pushed, 105864);
    /* 22.7 s of 120 syncs/s, less the first 0.6 s before light */
    assert_in_range(c->syncs, 5000, 5500);
    /* both stations' frames, good CRC, the ids the info blocks carry */
    assert_true(s.d.ootx[0].counts.frames >= 4);
    assert_true(s.d.ootx[1].counts.frames >= 4);
    assert_int_equal(s.d.ootx[0].counts.bad_crc + s.d.ootx[1].counts.bad_crc, 0);
    assert_true(s.d.station[0].id == 0x0aa54f65u);
    assert_true(s.d.station[1].id == 0xf77e21f3u);
    /* 30 sweeps/s of each axis of each station over ~22 s, 11-14 sensors
     * in view: 7000-8500 each */
    for (int st = 0; st < 2; st++)
        for (int ax = 0; ax < 2; ax++)
            assert_in_range(c->per_axis[st][ax], 6500, 8600);
    /* rejections: about 1 %, most of them the hits of a slot whose sync was
     * missed (they fall a slot past the window of the last sync seen) */
    uint64_t rejected = c->outside_window + c->no_sweep + c->multi_hit + c->bad_length + c->in_sync;
    assert_true(rejected * 50 < c->hits);
    assert_true(c->sync_bad_length < 20);
    assert_int_equal(c->sensor_unknown, 0);
    assert_int_equal(c->dropped_capacity, 0);
    /* the headset sits in front of both stations: angles around 0 */
    double sum[2][2] = {{0}}, lo = 0, hi = 0;
    for (size_t i = 0; i < s.n; i++) {
        double a = s.hits[i].angle_rad;
        sum[s.hits[i].station][s.hits[i].axis] += a;
        lo = a < lo ? a : lo;
        hi = a > hi ? a : hi;
    }
    for (int st = 0; st < 2; st++)
        for (int ax = 0; ax < 2; ax++) {
            double mean = sum[st][ax] / (double)c->per_axis[st][ax];
            print_message("station %d axis %d: mean angle %+.2f deg\n", st, ax, mean * 180 / M_PI);
            assert_true(fabs(mean) < 0.5);
        }
    assert_true(lo > -0.6 && hi < 0.6);
    free(s.hits);
}


/* The Index on Lighthouse 2.0 base stations (28de:2300, ep 0x83) sends a
 * few 0x25 reports at the start of index_lh2_cal: no LH1 sync among them
 * (lengths of 0x8000 + n and LH2 hits), so nothing may come out, and the
 * config's channelMap (an Index's) maps every id. */
static void test_index_lh2_capture(void **state)
{
    (void)state;
    char path[512], err[512];
    if (!capture_path(path, sizeof path, "index_lh2_cal.pcap.gz"))
        skip();
    vive_device_desc desc;
    assert_int_equal(optics_fixture_from_capture(path, &desc, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(desc.lighthouse.count, 32);
    sink s;
    sink_init(&s, &desc.lighthouse);
    long pushed = replay_light(&s, path);
    const lh1_counts *c = &s.d.counts;
    print_message("index_lh2_cal 0x25: %ld entries, %llu LH1 syncs, %llu hits; impossible syncs "
                  "%llu, no sweep %llu, unknown %llu\n",
                  pushed, (unsigned long long)c->syncs, (unsigned long long)c->hits,
                  (unsigned long long)c->sync_bad_length, (unsigned long long)c->no_sweep,
                  (unsigned long long)c->sensor_unknown);
    assert_int_equal(pushed, 19 * 9);
    assert_int_equal(c->hits, 0);
    assert_int_equal(c->syncs, 0);
    assert_int_equal(c->sensor_unknown, 0);
    assert_true(c->sync_bad_length > 0);
    free(s.hits);
}

/* ---- synthetic light (hmd-synth --light): decoded against its truth ---- */

typedef struct truth_hit {
    int station, axis, sensor;
    uint64_t mid;
    double angle;
} truth_hit;

typedef struct synth_run {
    char dir[64], path[128], truth[160];
    truth_hit *hits;
    size_t n_hits;
    truth_hit *refl; /* lone reflections (angle unused) */
    size_t n_refl;
    uint32_t id[2];
    float cal[2][2][5];
    double st_pos[2][3], st_q[2][4]; /* station -> world */
    double head_pos[3], head_q[4];   /* the first IMU row's pose */
} synth_run;

static int truth_cmp(const void *a, const void *b)
{
    const truth_hit *x = a, *y = b;
    if (x->mid != y->mid)
        return x->mid < y->mid ? -1 : 1;
    return x->sensor - y->sensor;
}

/* Synthesises a capture with light and reads its truth's station and hit rows. */
static void synth_light_run(synth_run *r, uint64_t seed, synth_profile p, double seconds, int clean,
                            int reflections)
{
    memset(r, 0, sizeof *r);
    snprintf(r->dir, sizeof r->dir, "/tmp/test_lh1_XXXXXX");
    assert_non_null(mkdtemp(r->dir));
    snprintf(r->path, sizeof r->path, "%s/light.pcap", r->dir);
    snprintf(r->truth, sizeof r->truth, "%s/light.csv", r->dir);
    synth_options o = {0};
    o.seed = seed;
    o.profile = p;
    o.seconds = seconds;
    o.out_path = r->path;
    o.truth_path = r->truth;
    o.clean = clean;
    o.noiseless = clean;
    o.light = 1;
    o.reflections = reflections;
    char err[512] = "";
    if (synth_write_capture(&o, NULL, err, sizeof err))
        fail_msg("synth: %s", err);
    FILE *f = fopen(r->truth, "r");
    assert_non_null(f);
    size_t cap = 1 << 16;
    r->hits = malloc(cap * sizeof *r->hits);
    char line[1024];
    int have_imu = 0;
    while (fgets(line, sizeof line, f)) {
        double pq[7];
        truth_hit h;
        unsigned long long mid;
        int st;
        unsigned id;
        float c[10];
        if (sscanf(line, "hit,%d,%d,%d,%llu,%lf", &h.station, &h.axis, &h.sensor, &mid, &h.angle) ==
            5) {
            h.mid = mid;
            if (r->n_hits == cap)
                r->hits = realloc(r->hits, (cap *= 2) * sizeof *r->hits);
            r->hits[r->n_hits++] = h;
        } else if (sscanf(line, "reflection,%d,%d,%d,%llu", &h.station, &h.axis, &h.sensor, &mid) == 4) {
            h.mid = mid;
            h.angle = 0;
            r->refl = realloc(r->refl, (r->n_refl + 1) * sizeof *r->refl);
            r->refl[r->n_refl++] = h;
        } else if (sscanf(line, "station,%d,%x,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%*d,%f,%f,%f,%f,%f,%f,%f,%f,%f,%f",
                          &st, &id, &pq[0], &pq[1], &pq[2], &pq[3], &pq[4], &pq[5], &pq[6], &c[0],
                          &c[1], &c[2], &c[3], &c[4], &c[5], &c[6], &c[7], &c[8], &c[9]) == 19 &&
                   st >= 0 && st < 2) {
            r->id[st] = id;
            memcpy(r->cal[st], c, sizeof c);
            memcpy(r->st_pos[st], pq, sizeof r->st_pos[st]);
            memcpy(r->st_q[st], pq + 3, sizeof r->st_q[st]);
        } else if (!have_imu && !strncmp(line, "imu,", 4)) {
            /* q is fields 4-7 after "imu,", pos the last three */
            const char *f4 = line + 3;
            for (int k = 0; k < 5 && f4; k++)
                f4 = strchr(f4 + 1, ',');
            const char *last3 = line + strlen(line);
            for (int k = 0; k < 3 && last3 > line; k++)
                while (--last3 > line && *last3 != ',')
                    ;
            assert_int_equal(sscanf(f4 + 1, "%lf,%lf,%lf,%lf", &r->head_q[0], &r->head_q[1],
                                    &r->head_q[2], &r->head_q[3]), 4);
            assert_int_equal(sscanf(last3 + 1, "%lf,%lf,%lf", &r->head_pos[0], &r->head_pos[1],
                                    &r->head_pos[2]), 3);
            have_imu = 1;
        }
    }
    fclose(f);
    qsort(r->hits, r->n_hits, sizeof *r->hits, truth_cmp);
}

static void synth_run_free(synth_run *r)
{
    unlink(r->path);
    unlink(r->truth);
    char dev[160];
    snprintf(dev, sizeof dev, "%s.usbdevs", r->path);
    unlink(dev);
    rmdir(r->dir);
    free(r->hits);
    free(r->refl);
}

static const truth_hit *truth_find(const synth_run *r, const lh_hit *h)
{
    truth_hit key = {h->station, h->axis, h->sensor, h->ticks, 0};
    const truth_hit *t = bsearch(&key, r->hits, r->n_hits, sizeof *r->hits, truth_cmp);
    return t && t->station == h->station && t->axis == h->axis ? t : NULL;
}

static int is_lone_reflection(const synth_run *r, const lh_hit *h)
{
    for (size_t i = 0; i < r->n_refl; i++)
        if (r->refl[i].sensor == h->sensor && r->refl[i].mid == h->ticks)
            return 1;
    return 0;
}

/* Decodes r's capture. Returns the RMS and max angle error of the decoded
 * hits that are true ones, the fraction of true hits decoded, and how many
 * decoded hits are no true hit: lone reflections (a sensor its sweep did
 * not light: nothing on the wire tells them apart), and in *bogus the rest
 * (a second reflection whose true twin was in a lost report). */
static void synth_check(const synth_run *r, sink *s, double *rms, double *max, double *found,
                        size_t *bogus, size_t *lone)
{
    sink_init(s, NULL);
    replay_light(s, r->path);
    double se = 0, mx = 0, bias[2] = {0, 0};
    size_t nb[2] = {0, 0};
    *bogus = *lone = 0;
    for (size_t i = 0; i < s->n; i++) {
        const truth_hit *t = truth_find(r, &s->hits[i]);
        if (!t) {
            if (is_lone_reflection(r, &s->hits[i]))
                (*lone)++;
            else
                (*bogus)++;
            continue;
        }
        double e = fabs(s->hits[i].angle_rad - t->angle);
        bias[t->station] += s->hits[i].angle_rad - t->angle;
        nb[t->station]++;
        se += e * e;
        mx = e > mx ? e : mx;
    }
    size_t good = s->n - *bogus - *lone;
    *rms = good ? sqrt(se / (double)good) : 0;
    print_message("mean angle error: station 0 %+.3g rad, station 1 %+.3g rad\n",
                  nb[0] ? bias[0] / (double)nb[0] : 0, nb[1] ? bias[1] / (double)nb[1] : 0);
    *max = mx;
    *found = r->n_hits ? (double)good / (double)r->n_hits : 0;
    /* OOTX: both stations' info blocks, as the truth states them */
    for (int st = 0; st < 2; st++) {
        assert_true(s->d.ootx[st].counts.frames >= 1);
        assert_int_equal(s->d.ootx[st].counts.bad_crc, 0);
        assert_true(s->d.station[st].id == r->id[st]);
        for (int a = 0; a < 2; a++) {
            const lh_axis_cal *c = &s->d.station[st].axis[a];
            const float want[5] = {c->phase, c->tilt, c->curve, c->gib_phase, c->gib_mag};
            for (int k = 0; k < 5; k++) /* half-float precision: 2^-11 relative */
                assert_true(fabsf(want[k] - r->cal[st][a][k]) <= 1e-3f * fabsf(r->cal[st][a][k]) + 1e-6f);
        }
    }
}

static void test_synth_clean(void **state)
{
    (void)state;
    synth_run r;
    synth_light_run(&r, 5, SYNTH_PROFILE_LOOK_AROUND, 7.0, 1, 0); /* 7 s: two OOTX frames (3 s each) wherever the stream starts */
    sink s;
    double rms, max, found;
    size_t bogus, lone;
    synth_check(&r, &s, &rms, &max, &found, &bogus, &lone);
    print_message("clean look-around: %zu true hits, %zu decoded (%.2f %%), angle error RMS %.3g "
                  "max %.3g rad\n", r.n_hits, s.n, 100 * found, rms, max);
    assert_int_equal(bogus + lone, 0);
    /* exact flash times, no timing noise: only the start's rounding to a
     * tick (half a tick of 400,000 per pi) */
    assert_true(max <= M_PI / 800000.0 + 1e-9);
    /* the first sweep (before any sync) and the last (cut by the end) */
    assert_true(found > 0.995);
    assert_int_equal(s.d.counts.multi_hit + s.d.counts.outside_window + s.d.counts.bad_length, 0);
    free(s.hits);
    synth_run_free(&r);
}

static void test_synth_walk_reflections(void **state)
{
    (void)state;
    synth_run r;
    synth_light_run(&r, 7, SYNTH_PROFILE_WALK, 8.0, 0, 1);
    sink s;
    double rms, max, found;
    size_t bogus, lone;
    synth_check(&r, &s, &rms, &max, &found, &bogus, &lone);
    const lh1_counts *c = &s.d.counts;
    print_message("walk with reflections: %zu true hits, %zu decoded (%.2f %% of the true ones; "
                  "%zu lone reflections of %zu, %zu others with no true hit), angle error RMS "
                  "%.3g max %.3g rad; rejected: multi %llu, window %llu, no sweep %llu\n",
                  r.n_hits, s.n, 100 * found, lone, r.n_refl, bogus, rms, max,
                  (unsigned long long)c->multi_hit, (unsigned long long)c->outside_window,
                  (unsigned long long)c->no_sweep);
    /* lone reflections pass the decoder (the solver's to refuse); the
     * others with no true hit are second reflections whose direct twin was
     * in a lost report */
    assert_true(lone > r.n_refl / 2 && lone <= r.n_refl);
    assert_true(bogus * 1000 < s.n);
    /* timing noise (0.6 ticks a hit, 5.4 a whole sweep, as on vive_cal)
     * and the constant bias of the flash offsets' reference (the first
     * flash's median): a few ticks of 7.85 urad */
    assert_true(rms < 8e-5);
    assert_true(max < 3e-4);
    /* reflections were rejected (both hits of the sensor), strays too, and
     * lost reports cost whole sweeps: most true hits still come out */
    assert_true(c->multi_hit > 0);
    assert_true(c->outside_window > 0);
    assert_true(found > 0.9);
    free(s.hits);
    synth_run_free(&r);
}

/* End to end on a still headset: wire -> decoder -> lhsolve's LM solver
 * with the true stations and calibration, one solve per four slots (each
 * station's two axes), against the pose the truth states. The check that the
 * synthetic light, the decoder and lh_project agree on frames and signs.
 * Returns the solves; position RMS and max (m), orientation max (rad). */
static int solve_still(int clean, double *rms, double *worst, double *ang_worst)
{
    synth_run r;
    synth_light_run(&r, 11, SYNTH_PROFILE_STILL, 4.0, clean, 0);
    sink s;
    sink_init(&s, NULL);
    replay_light(&s, r.path);
    lh_sensor_model model;
    synth_light_model(&model);
    lh_scene sc;
    memset(&sc, 0, sizeof sc);
    sc.gen = LH_GEN1;
    sc.model = &model;
    for (int st = 0; st < 2; st++) {
        sc.st[st].known = 1;
        sc.st[st].world_from_station = (lh_pose){{r.st_q[st][0], r.st_q[st][1], r.st_q[st][2], r.st_q[st][3]},
                                                 {r.st_pos[st][0], r.st_pos[st][1], r.st_pos[st][2]}};
        for (int a = 0; a < 2; a++) { /* the truth's (OOTX may come late in 4 s) */
            const float *c = r.cal[st][a];
            sc.st[st].cal[a] = (lh_axis_cal){c[0], c[1], c[2], c[3], c[4], 0, 0};
        }
    }
    quat q_true = {r.head_q[0], r.head_q[1], r.head_q[2], r.head_q[3]};
    double se = 0;
    *worst = *ang_worst = 0;
    int solves = 0;
    size_t i = 0;
    while (i < s.n) {
        size_t j = i;
        while (j < s.n && s.hits[j].ticks < s.hits[i].ticks + 4 * LH1_SLOT_TICKS && j - i < LH_SOLVE_MAX_HITS)
            j++;
        lh_solve_opts o = {0};
        lh_solution sol;
        if (j - i >= 20 && lh_solve(&sc, s.hits + i, (int)(j - i), NULL, &o, &sol, NULL) == 0 && sol.ok) {
            double e2 = 0;
            for (int k = 0; k < 3; k++) {
                double d = sol.world_from_head.p[k] - r.head_pos[k];
                e2 += d * d;
            }
            se += e2;
            *worst = sqrt(e2) > *worst ? sqrt(e2) : *worst;
            double ang = quat_angle_between(sol.world_from_head.q, q_true);
            *ang_worst = ang > *ang_worst ? ang : *ang_worst;
            solves++;
        }
        i = j;
    }
    *rms = solves ? sqrt(se / solves) : 0;
    print_message("still%s, solved from decoded synthetic light: %d solves, position error RMS "
                  "%.3f mm max %.3f mm, orientation max %.4f deg\n", clean ? " (clean)" : "",
                  solves, 1e3 * *rms, 1e3 * *worst, *ang_worst * 180 / M_PI);
    free(s.hits);
    synth_run_free(&r);
    return solves;
}

static void test_synth_solve_still(void **state)
{
    (void)state;
    double rms, worst, ang;
    /* no noise: only the ticks' rounding (4 s, 30 cycles/s: all solve) */
    assert_true(solve_still(1, &rms, &worst, &ang) > 100);
    assert_true(rms < 2e-5 && worst < 1e-4 && ang < 0.01 * M_PI / 180);
    /* timing noise (mostly the sweep's shift against its flash) and the
     * bias of the flash's reference, each sensor seeing the flash at its
     * own offset */
    assert_true(solve_still(0, &rms, &worst, &ang) > 100);
    assert_true(rms < 5e-4 && worst < 1e-3 && ang < 0.25 * M_PI / 180);
}

/* Occlusion: on a still headset facing both stations, the sensors on its
 * left side face station 0 (on the left) and never station 1, and the
 * right side the other way round. */
static void test_synth_occlusion(void **state)
{
    (void)state;
    synth_run r;
    synth_light_run(&r, 9, SYNTH_PROFILE_STILL, 3.0, 1, 0);
    uint64_t seen[2][LH_MAX_SENSORS] = {{0}};
    for (size_t i = 0; i < r.n_hits; i++)
        seen[r.hits[i].station][r.hits[i].sensor]++;
    lh_sensor_model m;
    memset(&m, 0, sizeof m);
    for (int i = 0; i < LH_MAX_SENSORS; i++)
        m.channel_map[i] = (int8_t)i;
    int left = 0, right = 0;
    for (int i = 0; i < LH_MAX_SENSORS; i++) {
        /* the synthetic model: sensors 8-13 on the left side, 14-19 right */
        if (i >= 8 && i < 14) {
            assert_int_equal(seen[1][i], 0);
            left += seen[0][i] > 0;
        } else if (i >= 14 && i < 20) {
            assert_int_equal(seen[0][i], 0);
            right += seen[1][i] > 0;
        }
    }
    assert_true(left >= 3 && right >= 3);
    synth_run_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_angles_known),
        cmocka_unit_test(test_ootx_in_syncs),
        cmocka_unit_test(test_bad_sync_length),
        cmocka_unit_test(test_sensor_past_model),
        cmocka_unit_test(test_strays),
        cmocka_unit_test(test_random_pulses),
        cmocka_unit_test(test_vive_cal),
        cmocka_unit_test(test_index_lh2_capture),
        cmocka_unit_test(test_synth_clean),
        cmocka_unit_test(test_synth_walk_reflections),
        cmocka_unit_test(test_synth_solve_still),
        cmocka_unit_test(test_synth_occlusion),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
