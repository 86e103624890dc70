/*
 * test_synth: the synthesiser writes what a real Vive would put on the bus.
 *
 * Every check parses the pcap bytes here, in plain C, rather than through
 * the driver: these tests say what the capture holds, independent of the
 * code that will read it.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include <cmocka.h>

#include "pcap_writer.h"
#include "synth.h"
#include "synth_config.h"
#include "synth_motion.h"

#define TICK_HZ 48000000.0

static uint16_t rd16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* One parsed record: the usbmon fields the tests look at. */
typedef struct rec {
    int64_t t_ns;
    uint64_t urb;
    uint8_t type, xfer, ep, devnum, flag_setup;
    uint32_t length, len_cap;
    const uint8_t *setup;
    const uint8_t *data;
    uint32_t data_len;
} rec;

typedef struct capture {
    uint8_t *bytes;
    size_t size;
    uint32_t magic, linktype;
    rec *r;
    size_t n;
} capture;

typedef struct fixture {
    char dir[64];
    char path[128], truth[160];
} fixture;

static uint8_t *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *b = malloc((size_t)n + 1);
    assert_non_null(b);
    assert_int_equal(fread(b, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    b[n] = 0;
    *size = (size_t)n;
    return b;
}

static void parse(capture *c, const char *path)
{
    memset(c, 0, sizeof *c);
    c->bytes = slurp(path, &c->size);
    assert_true(c->size >= 24);
    c->magic = rd32(c->bytes);
    assert_true(c->magic == 0xa1b23c4du || c->magic == 0xa1b2c3d4u);
    c->linktype = rd32(c->bytes + 20);
    size_t cap = 1024;
    c->r = malloc(cap * sizeof *c->r);
    size_t off = 24;
    while (off < c->size) {
        assert_true(off + 16 <= c->size);
        uint32_t sec = rd32(c->bytes + off), frac = rd32(c->bytes + off + 4);
        uint32_t incl = rd32(c->bytes + off + 8);
        off += 16;
        assert_true(off + incl <= c->size);
        assert_true(incl >= 64);
        const uint8_t *p = c->bytes + off;
        if (c->n == cap) c->r = realloc(c->r, (cap *= 2) * sizeof *c->r);
        rec *r = &c->r[c->n++];
        r->t_ns = (int64_t)sec * 1000000000 + (int64_t)frac * (c->magic == 0xa1b2c3d4u ? 1000 : 1);
        r->urb = (uint64_t)rd32(p) | ((uint64_t)rd32(p + 4) << 32);
        r->type = p[8];
        r->xfer = p[9];
        r->ep = p[10];
        r->devnum = p[11];
        r->flag_setup = p[14];
        r->length = rd32(p + 32);
        r->len_cap = rd32(p + 36);
        r->setup = p + 40;
        r->data = p + 64;
        r->data_len = incl - 64;
        off += incl;
    }
}

static void capture_free(capture *c)
{
    free(c->bytes);
    free(c->r);
}

static void synth_opts(fixture *fx, uint64_t seed, synth_profile p, double seconds,
                       const char *name, int light)
{
    synth_options o = {0};
    o.light = light;
    o.reflections = light;
    o.seed = seed;
    o.profile = p;
    o.seconds = seconds;
    snprintf(fx->path, sizeof fx->path, "%s/%s.pcap", fx->dir, name);
    snprintf(fx->truth, sizeof fx->truth, "%s/%s.csv", fx->dir, name);
    o.out_path = fx->path;
    o.truth_path = fx->truth;
    char err[512] = "";
    int rc = synth_write_capture(&o, NULL, err, sizeof err);
    if (rc) fprintf(stderr, "synth: %s\n", err);
    assert_int_equal(rc, 0);
}

static void synth(fixture *fx, uint64_t seed, synth_profile p, double seconds, const char *name)
{
    synth_opts(fx, seed, p, seconds, name, 0);
}

static int setup(void **state)
{
    fixture *fx = calloc(1, sizeof *fx);
    snprintf(fx->dir, sizeof fx->dir, "/tmp/test_synth.XXXXXX");
    if (!mkdtemp(fx->dir)) return -1;
    *state = fx;
    return 0;
}

static int teardown(void **state)
{
    fixture *fx = *state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", fx->dir);
    if (system(cmd) != 0) return -1;
    free(fx);
    return 0;
}

static int is_imu(const rec *r)
{
    return r->type == 'C' && r->xfer == 1 && r->ep == 0x81 && r->data_len > 0 &&
           r->data[0] == 0x20;
}

/* The newest slot of a 0x20 report (by seq, wrap-aware). */
static int newest_slot(const uint8_t *p)
{
    int best = 0;
    for (int i = 1; i < 3; i++)
        if ((int8_t)(p[1 + 17 * i + 16] - p[1 + 17 * best + 16]) > 0) best = i;
    return best;
}

static void test_records_plausible(void **state)
{
    fixture *fx = *state;
    synth(fx, 7, SYNTH_PROFILE_LOOK_AROUND, 2.0, "plaus");
    capture c;
    parse(&c, fx->path);
    assert_int_equal(c.magic, 0xa1b23c4du);
    assert_int_equal(c.linktype, 220);
    size_t imu = 0, lcap = 0, subs = 0;
    for (size_t i = 0; i < c.n; i++) {
        if (i) assert_true(c.r[i].t_ns >= c.r[i - 1].t_ns);
        assert_int_equal(c.r[i].devnum, SYNTH_DEVNUM);
        if (is_imu(&c.r[i])) imu++;
        if (c.r[i].type == 'C' && c.r[i].ep == 0x82) lcap++;
        if (c.r[i].type == 'S' && c.r[i].xfer == 1) {
            subs++;
            assert_int_equal(c.r[i].length, 64);
            assert_int_equal(c.r[i].data_len, 0);
        }
    }
    /* 2 s at ~1000.3 Hz less a few lost; 89.5 Hz of vsyncs. */
    assert_in_range(imu, 1950, 2002);
    assert_in_range(lcap, 170, 180);
    assert_int_equal(subs, imu + lcap + 2); /* each completion resubmits; +1 first per ep */
    /* Each interrupt completion has its URB's submission before it. */
    int64_t last_s = -1;
    for (size_t i = 0; i < c.n; i++) {
        if (c.r[i].xfer == 1 && c.r[i].ep == 0x81) {
            if (c.r[i].type == 'S') {
                assert_int_equal(last_s, -1);
                last_s = (int64_t)i;
            } else {
                assert_true(last_s >= 0);
                assert_true(c.r[last_s].urb == c.r[i].urb);
                last_s = -1;
            }
        }
    }
    capture_free(&c);
    char side[200];
    snprintf(side, sizeof side, "%s.usbdevs", fx->path);
    size_t n;
    char *s = (char *)slurp(side, &n);
    assert_string_equal(s, "10462 8192 1 5 HMD\n");
    free(s);
}

static void test_imu_ring(void **state)
{
    fixture *fx = *state;
    synth(fx, 3, SYNTH_PROFILE_SHAKE, 1.0, "ring");
    capture c;
    parse(&c, fx->path);
    int prev_newest = -1, rotations = 0;
    size_t reports = 0;
    for (size_t i = 0; i < c.n; i++) {
        if (!is_imu(&c.r[i])) continue;
        const uint8_t *p = c.r[i].data;
        assert_int_equal(c.r[i].data_len, 52);
        assert_int_equal(c.r[i].len_cap, 52);
        int nw = newest_slot(p);
        uint8_t seq = p[1 + 17 * nw + 16];
        uint32_t ticks = rd32(p + 1 + 17 * nw + 12);
        /* The other slots hold the two samples before the newest. */
        for (int back = 1; back <= 2; back++) {
            int found = 0;
            for (int k = 0; k < 3; k++) {
                const uint8_t *s = p + 1 + 17 * k;
                if (s[16] == (uint8_t)(seq - back)) {
                    found = 1;
                    uint32_t dt = ticks - rd32(s + 12);
                    assert_in_range(dt, 47983u * (uint32_t)back, 47984u * (uint32_t)back);
                }
            }
            assert_true(found);
        }
        if (prev_newest >= 0 && nw != prev_newest) rotations++;
        prev_newest = nw;
        reports++;
    }
    assert_true(reports > 900);
    /* The newest sample moves through the slots, as on the real device. */
    assert_true(rotations > (int)reports / 2);
    capture_free(&c);
}

static void test_config_inflates(void **state)
{
    fixture *fx = *state;
    synth(fx, 11, SYNTH_PROFILE_STILL, 0.5, "cfg");
    capture c;
    parse(&c, fx->path);
    uint8_t z[16384];
    size_t zlen = 0;
    int saw_start = 0, saw_end = 0, saw_ranges = 0;
    for (size_t i = 0; i < c.n; i++) {
        const rec *r = &c.r[i];
        if (r->xfer != 2) continue;
        if (r->type == 'S') {
            assert_int_equal(r->flag_setup, 0);
            assert_int_equal(r->setup[0], 0xa1);
            assert_int_equal(r->setup[1], 0x01);
            assert_int_equal(r->setup[3], 0x03);
            assert_int_equal(rd16(r->setup + 6), 64);
            /* Its completion is the next control record, same URB. */
            size_t j = i + 1;
            while (c.r[j].xfer != 2) j++;
            assert_int_equal(c.r[j].type, 'C');
            assert_true(c.r[j].urb == r->urb);
            assert_int_equal(c.r[j].data_len, 64);
            assert_int_equal(c.r[j].data[0], r->setup[2]);
            continue;
        }
        if (r->data[0] == 0x10) {
            assert_false(saw_end);
            saw_start = 1;
        } else if (r->data[0] == 0x11) {
            assert_true(saw_start);
            assert_false(saw_end);
            uint8_t len = r->data[1];
            assert_true(len <= 62);
            if (len == 0) saw_end = 1;
            memcpy(z + zlen, r->data + 2, len);
            zlen += len;
        } else if (r->data[0] == 0x01) {
            assert_int_equal(r->data[1], 1);
            assert_int_equal(r->data[2], 1);
            saw_ranges = 1;
        }
        /* The read happens at ~0.1 s, before the first IMU sample. */
        assert_true(r->t_ns - c.r[0].t_ns < 150000000);
    }
    assert_true(saw_end && saw_ranges);
    char json[65536];
    uLongf jlen = sizeof json - 1;
    assert_int_equal(uncompress((Bytef *)json, &jlen, z, zlen), Z_OK);
    json[jlen] = 0;
    assert_non_null(strstr(json, "\"model_number\": \"Vive MV\""));
    assert_non_null(strstr(json, "\"device_serial_number\": \"LHR-SYNTH11\""));
    assert_non_null(strstr(json, "DISTORT_DPOLY3"));
    assert_non_null(strstr(json, "0.08885086215026966"));
    assert_non_null(strstr(json, "-0.08885086215026966"));
    capture_free(&c);
}

static void test_edid_timing(void **state)
{
    (void)state;
    uint8_t e[SYNTH_EDID_LEN];
    synth_config_edid(e);
    unsigned sum = 0;
    for (int i = 0; i < 128; i++) sum += e[i];
    assert_int_equal(sum % 256, 0);
    const uint8_t *d = e + 54;
    double clock = rd16(d) * 10000.0;
    unsigned ha = d[2] | ((d[4] >> 4) << 8), hb = d[3] | ((d[4] & 15) << 8);
    unsigned va = d[5] | ((d[7] >> 4) << 8), vb = d[6] | ((d[7] & 15) << 8);
    assert_int_equal(ha, 2160);
    assert_int_equal(hb, 106);
    assert_int_equal(va, 1200);
    assert_int_equal(vb, 264);
    assert_true(fabs(clock / ((ha + hb) * (va + vb)) - 89.527) < 0.001);
}

static void test_ticks_wrap(void **state)
{
    fixture *fx = *state;
    synth(fx, 5, SYNTH_PROFILE_STILL, 7.0, "wrap");
    capture c;
    parse(&c, fx->path);
    int wraps = 0;
    int have = 0;
    uint32_t first = 0, prev = 0;
    for (size_t i = 0; i < c.n; i++) {
        if (!is_imu(&c.r[i])) continue;
        uint32_t t = rd32(c.r[i].data + 1 + 17 * newest_slot(c.r[i].data) + 12);
        if (!have) {
            first = t;
            have = 1;
        } else if (t < prev) {
            wraps++;
            /* 4.5-5.5 s after the start of the IMU stream. */
            double at = ((double)(UINT32_MAX - first) + t) / TICK_HZ;
            assert_true(at > 4.4 && at < 5.6);
        }
        prev = t;
    }
    assert_int_equal(wraps, 1);
    capture_free(&c);
}

/* Decodes every sample with the driver's formula (PROTOCOL.md §2): value =
 * raw·fs/32768·scale − bias per raw axis, headset = (x, −y, −z). */
static void decode_means(const capture *c, double acc[3], double gyro[3], size_t *n,
                         size_t *gyro_sat)
{
    synth_calibration cal;
    synth_config_calibration(&cal);
    static const double sign[3] = {1, -1, -1};
    for (int k = 0; k < 3; k++) acc[k] = gyro[k] = 0;
    *n = 0;
    *gyro_sat = 0;
    for (size_t i = 0; i < c->n; i++) {
        if (!is_imu(&c->r[i])) continue;
        const uint8_t *s = c->r[i].data + 1 + 17 * newest_slot(c->r[i].data);
        for (int k = 0; k < 3; k++) {
            int16_t ra = (int16_t)rd16(s + 2 * k), rg = (int16_t)rd16(s + 6 + 2 * k);
            acc[k] += sign[k] * (ra * cal.acc_range_m_s2 / 32768 * cal.acc_scale[k] -
                                 cal.acc_bias[k]);
            gyro[k] += sign[k] * (rg * cal.gyro_range_rad_s / 32768 * cal.gyro_scale[k] -
                                  cal.gyro_bias[k]);
            if (rg == 32767 || rg == -32768) (*gyro_sat)++;
        }
        (*n)++;
    }
    for (int k = 0; k < 3; k++) {
        acc[k] /= (double)*n;
        gyro[k] /= (double)*n;
    }
}

static void test_still_reads_gravity_up(void **state)
{
    fixture *fx = *state;
    synth(fx, 2, SYNTH_PROFILE_STILL, 2.0, "still");
    capture c;
    parse(&c, fx->path);
    double acc[3], gyro[3];
    size_t n, sat;
    decode_means(&c, acc, gyro, &n, &sat);
    assert_true(n > 1900);
    assert_true(fabs(acc[0]) < 0.01);
    assert_true(fabs(acc[1] - 9.80665) < 0.01);
    assert_true(fabs(acc[2]) < 0.01);
    for (int k = 0; k < 3; k++) assert_true(fabs(gyro[k]) < 0.002);
    assert_int_equal(sat, 0);
    capture_free(&c);
}

static void test_fast_turn_saturates(void **state)
{
    fixture *fx = *state;
    synth(fx, 2, SYNTH_PROFILE_FAST_TURN, 3.0, "fast");
    capture c;
    parse(&c, fx->path);
    double acc[3], gyro[3];
    size_t n, sat;
    decode_means(&c, acc, gyro, &n, &sat);
    /* Turns at 0.5 and 2.5 s spend ~0.1 s each past 500 °/s. */
    assert_in_range(sat, 100, 400);
    capture_free(&c);
}

static void test_vsync_spacing(void **state)
{
    fixture *fx = *state;
    synth(fx, 9, SYNTH_PROFILE_LOOK_AROUND, 3.0, "vsync");
    capture c;
    parse(&c, fx->path);
    uint32_t prev = 0;
    int have = 0, n = 0, single = 0;
    for (size_t i = 0; i < c.n; i++) {
        const rec *r = &c.r[i];
        if (!(r->type == 'C' && r->ep == 0x82)) continue;
        assert_int_equal(r->data_len, 64);
        assert_int_equal(r->data[0], 0x25);
        for (int k = 0; k < 9; k++) {
            const uint8_t *s = r->data + 1 + 7 * k;
            if (s[0] != 0xfe) continue;
            uint32_t t = rd32(s + 3);
            if (have) {
                uint32_t d = t - prev;
                /* 48e6/89.527 = 536149 ticks, ±2 µs jitter at each end;
                 * a lost report doubles it. */
                if (d < 540000) {
                    assert_in_range(d, 536149 - 200, 536149 + 200);
                    single++;
                } else {
                    assert_in_range(d, 2 * 536149 - 200, 2 * 536149 + 200);
                }
            }
            prev = t;
            have = 1;
            n++;
        }
    }
    assert_in_range(n, 260, 270);
    assert_true(single > 250);
    capture_free(&c);
}

static void test_deterministic(void **state)
{
    fixture *fx = *state;
    size_t na, nb, nc, ta, tb;
    synth(fx, 42, SYNTH_PROFILE_SHAKE, 1.5, "da");
    uint8_t *a = slurp(fx->path, &na), *at = slurp(fx->truth, &ta);
    synth(fx, 42, SYNTH_PROFILE_SHAKE, 1.5, "db");
    uint8_t *b = slurp(fx->path, &nb), *bt = slurp(fx->truth, &tb);
    synth(fx, 43, SYNTH_PROFILE_SHAKE, 1.5, "dc");
    uint8_t *cc = slurp(fx->path, &nc);
    assert_int_equal(na, nb);
    assert_memory_equal(a, b, na);
    assert_int_equal(ta, tb);
    assert_memory_equal(at, bt, ta);
    assert_true(na != nc || memcmp(a, cc, na) != 0);
    free(a);
    free(b);
    free(cc);
    free(at);
    free(bt);
}

/* The truth's arrival times are the pcap times of reports that exist, and
 * the samples it says were never carried are missing from the capture. */
/* --light: the same bytes for a seed; light entries in 0x25 reports of
 * their own on the lightcap endpoint (a vsync keeps its report, with the
 * random pulses it always had), by pulse end within a report, up to 9 each,
 * reports in arrival order. */
static void test_light(void **state)
{
    fixture *fx = *state;
    size_t na, nb;
    synth_opts(fx, 42, SYNTH_PROFILE_WALK, 2.0, "la", 1);
    uint8_t *a = slurp(fx->path, &na);
    synth_opts(fx, 42, SYNTH_PROFILE_WALK, 2.0, "lb", 1);
    uint8_t *b = slurp(fx->path, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(a, b, na);
    free(a);
    free(b);
    capture c;
    parse(&c, fx->path);
    uint64_t reports = 0, entries = 0, syncs = 0;
    int64_t last_t = 0;
    for (size_t i = 0; i < c.n; i++) {
        const rec *r = &c.r[i];
        if (r->type != 'C' || r->ep != 0x82 || r->data_len != 64 || r->data[0] != 0x25)
            continue;
        assert_true(r->t_ns >= last_t);
        last_t = r->t_ns;
        if (r->data[1] == 0xfe) /* a vsync's report, with the old random pulses */
            continue;
        uint32_t prev_end = 0;
        int n = 0, light = 0;
        for (int k = 0; k < 9; k++) {
            const uint8_t *e = r->data + 1 + 7 * k;
            if (e[0] == 0xff) {
                n = n ? n : k;
                continue;
            }
            assert_int_equal(n, 0); /* no entry after an empty slot */
            if (e[0] >= 0xfd)
                continue;
            light = 1;
            assert_true(e[0] < 32);
            uint16_t len = (uint16_t)(e[1] | (e[2] << 8));
            uint32_t end = rd32(e + 3) + len;
            assert_true(prev_end == 0 || (int32_t)(end - prev_end) >= 0); /* by pulse end */
            prev_end = end;
            syncs += len > 2500;
            entries++;
        }
        reports += (uint64_t)light;
    }
    print_message("light: %llu reports, %llu entries (%llu of syncs)\n",
                  (unsigned long long)reports, (unsigned long long)entries,
                  (unsigned long long)syncs);
    /* 2 s: 240 slots of two flashes seen by ~20 sensors and a sweep of ~25 */
    assert_true(reports > 1000 && entries > 5 * reports);
    assert_true(syncs > entries / 3 && syncs < entries);
    capture_free(&c);
}

static void test_truth_matches_capture(void **state)
{
    fixture *fx = *state;
    synth(fx, 4, SYNTH_PROFILE_LOOK_AROUND, 4.0, "truth");
    capture c;
    parse(&c, fx->path);
    size_t size;
    char *csv = (char *)slurp(fx->truth, &size);
    size_t rows = 0, lost = 0, matched = 0, clock_lines = 0;
    size_t ri = 0;
    for (char *line = strtok(csv, "\n"); line; line = strtok(NULL, "\n")) {
        if (!strncmp(line, "clock,", 6)) clock_lines++;
        if (strncmp(line, "imu,", 4)) continue;
        unsigned seq;
        unsigned long long ticks;
        long long dev_ns, arrival;
        assert_int_equal(sscanf(line, "imu,%u,%llu,%lld,%lld", &seq, &ticks, &dev_ns, &arrival), 4);
        assert_true(llabs(dev_ns - (long long)((double)ticks * 1e9 / TICK_HZ)) <= 1);
        rows++;
        if (arrival < 0) {
            lost++;
            continue;
        }
        /* Arrivals only grow; find the IMU report at that time carrying it. */
        while (ri < c.n && c.r[ri].t_ns < arrival) ri++;
        assert_true(ri < c.n);
        int found = 0;
        for (size_t j = ri; j < c.n && c.r[j].t_ns == arrival; j++) {
            if (!is_imu(&c.r[j])) continue;
            for (int k = 0; k < 3; k++) {
                const uint8_t *s = c.r[j].data + 1 + 17 * k;
                if (rd32(s + 12) == (uint32_t)ticks && s[16] == seq) found = 1;
            }
        }
        assert_true(found);
        matched++;
    }
    assert_int_equal(clock_lines, 1);
    assert_true(rows > 3990);
    /* The forced gap at 2.5 s loses 2 samples (4 reports in a row). */
    assert_true(lost >= 2);
    assert_int_equal(matched + lost, rows);
    free(csv);
    capture_free(&c);
}

/* The quaternion is the integral of the stated rate: one step of
 * q·exp(ω·dt/2) from the midpoint rate lands on the next quaternion. */
static void test_motion_kinematics(void **state)
{
    (void)state;
    for (int p = 0; p < SYNTH_PROFILE_COUNT; p++) {
        synth_motion m;
        synth_motion_init(&m, (synth_profile)p, 99);
        const double dt = 1e-4;
        for (double t = 0; t < 4.0; t += 0.0137) {
            synth_truth a, b;
            double w[3];
            synth_motion_eval(&m, t, &a);
            synth_motion_eval(&m, t + dt, &b);
            synth_motion_omega(&m, t + dt / 2, w);
            double n = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
            double h = n * dt / 2, s = n > 0 ? sin(h) / n : 0;
            double d[4] = {cos(h), w[0] * s, w[1] * s, w[2] * s};
            const double *q = a.q;
            double r[4] = {q[0] * d[0] - q[1] * d[1] - q[2] * d[2] - q[3] * d[3],
                           q[0] * d[1] + q[1] * d[0] + q[2] * d[3] - q[3] * d[2],
                           q[0] * d[2] - q[1] * d[3] + q[2] * d[0] + q[3] * d[1],
                           q[0] * d[3] + q[1] * d[2] - q[2] * d[1] + q[3] * d[0]};
            double e = 0;
            for (int k = 0; k < 4; k++) e += (r[k] - b.q[k]) * (r[k] - b.q[k]);
            assert_true(sqrt(e) < 1e-9);
            /* Unit quaternion, and |force| ≈ g give or take the neck arm. */
            double qn = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
            assert_true(fabs(qn - 1) < 1e-12);
        }
        if (p == SYNTH_PROFILE_STILL) {
            synth_truth a;
            synth_motion_eval(&m, 1.0, &a);
            assert_true(fabs(a.force[1] - 9.80665) < 1e-12);
        }
    }
    /* Position: the force is the world acceleration of pos (numerically)
     * plus gravity, seen in the headset frame; on the walk as everywhere. */
    for (int p = 0; p < SYNTH_PROFILE_COUNT; p++) {
        synth_motion m;
        synth_motion_init(&m, (synth_profile)p, 7);
        const double h = 1e-3;
        for (double t = 0.1; t < 6.0; t += 0.371) {
            synth_truth a, b, c;
            synth_motion_eval(&m, t - h, &a);
            synth_motion_eval(&m, t, &b);
            synth_motion_eval(&m, t + h, &c);
            const double *q = b.q;
            double R[3][3];
            synth_quat_to_rot(q, R);
            double acc[3];
            for (int k = 0; k < 3; k++)
                acc[k] = (a.pos[k] - 2 * b.pos[k] + c.pos[k]) / (h * h) + (k == 1 ? 9.80665 : 0);
            for (int k = 0; k < 3; k++) {
                double f = R[0][k] * acc[0] + R[1][k] * acc[1] + R[2][k] * acc[2];
                assert_true(fabs(f - b.force[k]) < 2e-3 * (1 + fabs(f)));
            }
            assert_true(b.pos[1] > 1.3 && b.pos[1] < 1.8); /* head height */
        }
    }
    assert_int_equal(synth_profile_from_name("walk"), SYNTH_PROFILE_WALK);
    assert_int_equal(synth_profile_from_name("fast-turn"), SYNTH_PROFILE_FAST_TURN);
    assert_string_equal(synth_profile_name(SYNTH_PROFILE_LOOK_AROUND), "look-around");
    assert_int_equal(synth_profile_from_name("nope"), -1);
}

static size_t count_vsyncs(const capture *c)
{
    size_t n = 0;
    for (size_t i = 0; i < c->n; i++)
        if (c->r[i].type == 'C' && c->r[i].ep == 0x82)
            for (int k = 0; k < 9; k++)
                if (c->r[i].data[1 + 7 * k] == 0xfe) n++;
    return n;
}

/* Augments `real` and returns the 0xfe entries in the copy; *imu_span_s is
 * how long the headset's 52-byte IMU reports run in it. */
static size_t augment(fixture *fx, const char *real, double *imu_span_s)
{
    char out[200];
    snprintf(out, sizeof out, "%s/aug.pcap", fx->dir);
    synth_options o = {0};
    o.seed = 1;
    o.out_path = out;
    o.truth_path = "";
    o.augment_path = real;
    char err[512] = "";
    int rc = synth_write_capture(&o, NULL, err, sizeof err);
    if (rc) fprintf(stderr, "augment: %s\n", err);
    assert_int_equal(rc, 0);
    capture c;
    parse(&c, out);
    int64_t first = -1, last = -1;
    for (size_t i = 0; i < c.n; i++) {
        if (i) assert_true(c.r[i].t_ns >= c.r[i - 1].t_ns);
        if (is_imu(&c.r[i]) && c.r[i].data_len == 52) {
            if (first < 0) first = c.r[i].t_ns;
            last = c.r[i].t_ns;
        }
    }
    *imu_span_s = (double)(last - first) * 1e-9;
    size_t n = count_vsyncs(&c);
    capture_free(&c);
    return n;
}

static void test_augment_synthetic(void **state)
{
    fixture *fx = *state;
    synth(fx, 6, SYNTH_PROFILE_STILL, 3.0, "base");
    capture c;
    parse(&c, fx->path);
    size_t before = count_vsyncs(&c);
    capture_free(&c);
    char base[160];
    snprintf(base, sizeof base, "%s", fx->path);
    double span;
    size_t after = augment(fx, base, &span);
    double added = (double)(after - before), expect = span * 89.527;
    assert_true(added > expect * 0.97 && added < expect + 2);
}

static void test_augment_real(void **state)
{
    fixture *fx = *state;
    const char *dir = getenv("HMD_CAPTURES");
    char path[512];
    snprintf(path, sizeof path, "%s/vive_cal.pcap.gz", dir ? dir : "../shared/captures");
    if (access(path, R_OK) != 0) {
        fprintf(stderr, "skipping: %s not readable\n", path);
        skip();
    }
    /* The real capture has no vsyncs of its own (display off). */
    double span;
    size_t n = augment(fx, path, &span);
    double expect = span * 89.527;
    assert_true(span > 15);
    assert_true((double)n > expect * 0.97 && (double)n < expect + 2);
}

/* --clean: nothing lost, every sample has an arrival, one fixed delay. */
static void test_clean_mode(void **state)
{
    fixture *fx = *state;
    synth_options o = {0};
    o.seed = 8;
    o.profile = SYNTH_PROFILE_LOOK_AROUND;
    o.seconds = 3.0;
    o.clean = 1;
    o.noiseless = 1;
    snprintf(fx->path, sizeof fx->path, "%s/clean.pcap", fx->dir);
    snprintf(fx->truth, sizeof fx->truth, "%s/clean.csv", fx->dir);
    o.out_path = fx->path;
    o.truth_path = fx->truth;
    char err[512] = "";
    synth_summary s;
    assert_int_equal(synth_write_capture(&o, &s, err, sizeof err), 0);
    assert_int_equal(s.imu_reports_dropped, 0);
    assert_int_equal(s.vsyncs_dropped, 0);
    assert_int_equal(s.imu_reports + 2, s.imu_samples);
    size_t size;
    char *csv = (char *)slurp(fx->truth, &size);
    size_t imu = 0, vs = 0;
    for (char *line = strtok(csv, "\n"); line; line = strtok(NULL, "\n")) {
        long long a, b, c, d;
        int e;
        if (sscanf(line, "imu,%lld,%lld,%lld,%lld", &a, &b, &c, &d) == 4) {
            assert_true(d > 0);
            imu++;
        } else if (sscanf(line, "vsync,%lld,%lld,%lld,%d,%lld", &a, &b, &c, &e, &d) == 5) {
            assert_int_equal(e, 1);
            assert_true(d > 0);
            vs++;
        }
    }
    assert_int_equal(imu, s.imu_samples);
    assert_int_equal(vs, s.vsyncs);
    free(csv);
}

static void test_writer_refuses_disorder(void **state)
{
    fixture *fx = *state;
    char path[160];
    snprintf(path, sizeof path, "%s/w.pcap", fx->dir);
    pcap_writer w;
    char err[256] = "";
    uint8_t b[4] = {1, 2, 3, 4};
    assert_int_equal(pcap_writer_open(&w, path, 220, 1, err, sizeof err), 0);
    assert_int_equal(pcap_writer_write(&w, 2000, b, 4, err, sizeof err), 0);
    assert_int_equal(pcap_writer_write(&w, 1000, b, 4, err, sizeof err), -1);
    assert_non_null(strstr(err, "out of time order"));
    assert_int_equal(pcap_writer_close(&w, err, sizeof err), 0);
    size_t n;
    uint8_t *f = slurp(path, &n);
    assert_int_equal(n, 24 + 16 + 4);
    assert_int_equal(rd32(f), 0xa1b23c4du);
    assert_int_equal(rd32(f + 24 + 4), 2000); /* ns field */
    free(f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_records_plausible, setup, teardown),
        cmocka_unit_test_setup_teardown(test_imu_ring, setup, teardown),
        cmocka_unit_test_setup_teardown(test_config_inflates, setup, teardown),
        cmocka_unit_test(test_edid_timing),
        cmocka_unit_test_setup_teardown(test_ticks_wrap, setup, teardown),
        cmocka_unit_test_setup_teardown(test_still_reads_gravity_up, setup, teardown),
        cmocka_unit_test_setup_teardown(test_fast_turn_saturates, setup, teardown),
        cmocka_unit_test_setup_teardown(test_vsync_spacing, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deterministic, setup, teardown),
        cmocka_unit_test_setup_teardown(test_light, setup, teardown),
        cmocka_unit_test_setup_teardown(test_truth_matches_capture, setup, teardown),
        cmocka_unit_test(test_motion_kinematics),
        cmocka_unit_test_setup_teardown(test_augment_synthetic, setup, teardown),
        cmocka_unit_test_setup_teardown(test_augment_real, setup, teardown),
        cmocka_unit_test_setup_teardown(test_clean_mode, setup, teardown),
        cmocka_unit_test_setup_teardown(test_writer_refuses_disorder, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
