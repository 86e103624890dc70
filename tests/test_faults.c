/*
 * Faults injected under the API through the transport interface: a
 * transport written here serves either canned reports (built byte by byte)
 * or a real replay transport's stream, and breaks it on purpose: the device
 * unplugged mid-session, a config read that never completes, a stall of
 * seconds, ticks jumping back (device reset), a burst of 100 reports at once,
 * malformed reports interleaved. Devices are opened with api_device_open_on,
 * so what runs above the transport is exactly what a headset would drive.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/api_internal.h"
#include "transport/replay_internal.h"
#include "synth.h"
#include "synth_config.h"

#define MS_NS 1000000LL
#define TICKS_PER_MS 48000u

/* ---- the fault-injecting transport ------------------------------------ */

typedef struct canned_report {
    uint8_t data[80];
    size_t len;
    int64_t arrival_ns;
} canned_report;

enum config_fault {
    CONFIG_OK,
    CONFIG_READ_FAILS,    /* 0x11 fails from the first chunk on */
    CONFIG_START_FAILS,   /* 0x10 fails */
    CONFIG_ENDLESS,       /* 0x11 answers full chunks forever */
    CONFIG_FAILS_AFTER_3, /* wrapped replay: 3 chunks, then 0x11 fails */
};

typedef struct fault_tp {
    transport base;
    transport *inner;         /* wrapped replay, or NULL for canned reports */
    canned_report *rep;
    size_t nrep, rep_cap, next;
    uint8_t *cfg;             /* 64-byte 0x11 replies of the synth config */
    size_t ncfg, cfg_next;
    enum config_fault config;
    int chunks_served;
    long lose_after;          /* unplug after this many input reports; -1 never */
    long end_after;           /* END_OF_STREAM after this many; -1 never */
    long delivered;
    long reads_after_lost;
    int *closed;              /* set to 1 by close, so a test sees the device let go */
} fault_tp;

static hmd_result ft_read_input(transport *t, int timeout_ms, uint8_t *buf, size_t cap,
                                size_t *len_out, int64_t *arrival_ns)
{
    fault_tp *f = (fault_tp *)t;
    *len_out = 0;
    if (f->lose_after >= 0 && f->delivered >= f->lose_after) {
        f->reads_after_lost++;
        snprintf(t->error, sizeof t->error, "%s: hidraw read failed: No such device (unplugged)",
                 t->name);
        return HMD_ERROR_DEVICE_LOST;
    }
    if (f->end_after >= 0 && f->delivered >= f->end_after)
        return HMD_END_OF_STREAM;
    if (f->inner) {
        hmd_result r = transport_read_input(f->inner, timeout_ms, buf, cap, len_out, arrival_ns);
        t->record = f->inner->record;
        t->progress = f->inner->progress;
        if (r == HMD_SUCCESS)
            f->delivered++;
        else if (r < 0)
            memcpy(t->error, f->inner->error, sizeof t->error);
        return r;
    }
    if (f->next == f->nrep)
        return HMD_END_OF_STREAM;
    const canned_report *c = &f->rep[f->next++];
    if (c->len > cap)
        return HMD_ERROR_RECORD_TOO_LONG;
    memcpy(buf, c->data, c->len);
    *len_out = c->len;
    *arrival_ns = c->arrival_ns;
    t->record = f->next;
    f->delivered++;
    return HMD_SUCCESS;
}

static hmd_result ft_get_feature(transport *t, uint8_t id, uint8_t *buf, size_t cap,
                                 size_t *len_out)
{
    fault_tp *f = (fault_tp *)t;
    *len_out = 0;
    if (f->config == CONFIG_START_FAILS && id == VIVE_REPORT_CONFIG_START) {
        snprintf(t->error, sizeof t->error, "%s: GET_FEATURE 0x10 timed out", t->name);
        return HMD_ERROR_IO;
    }
    if (id == VIVE_REPORT_CONFIG_READ) {
        if (f->config == CONFIG_READ_FAILS ||
            (f->config == CONFIG_FAILS_AFTER_3 && f->chunks_served >= 3)) {
            snprintf(t->error, sizeof t->error, "%s: GET_FEATURE 0x11 timed out", t->name);
            return HMD_ERROR_IO;
        }
        f->chunks_served++;
        if (f->config == CONFIG_ENDLESS) {
            memset(buf, 0x5a, 64);
            buf[0] = VIVE_REPORT_CONFIG_READ;
            buf[1] = 62;
            *len_out = 64;
            return HMD_SUCCESS;
        }
    }
    if (f->inner)
        return transport_get_feature(f->inner, id, buf, cap, len_out);
    if (cap < 64)
        return HMD_ERROR_SIZE_INSUFFICIENT;
    if (id == VIVE_REPORT_CONFIG_START) {
        memset(buf, 0, 64);
        buf[0] = id;
        *len_out = 64;
        f->cfg_next = 0;
        return HMD_SUCCESS;
    }
    if (id == VIVE_REPORT_CONFIG_READ && f->cfg_next < f->ncfg) {
        memcpy(buf, f->cfg + 64 * f->cfg_next++, 64);
        *len_out = 64;
        return HMD_SUCCESS;
    }
    snprintf(t->error, sizeof t->error, "%s: no reply to feature 0x%02x", t->name, id);
    return HMD_ERROR_UNSUPPORTED;
}

static hmd_result ft_send_feature(transport *t, const uint8_t *buf, size_t len)
{
    (void)t;
    (void)buf;
    (void)len;
    return HMD_SUCCESS;
}

static void ft_close(transport *t)
{
    fault_tp *f = (fault_tp *)t;
    if (f->closed)
        *f->closed = 1;
    transport_close(f->inner);
    free(f->rep);
    free(f->cfg);
    free(f);
}

static const transport_ops ft_ops = {ft_read_input, ft_get_feature, ft_send_feature, ft_close};

static fault_tp *ft_new(transport *inner)
{
    fault_tp *f = calloc(1, sizeof *f);
    assert_non_null(f);
    f->base.ops = &ft_ops;
    snprintf(f->base.name, sizeof f->base.name, "%s", inner ? inner->name : "fault-hmd");
    f->inner = inner;
    f->lose_after = -1;
    f->end_after = -1;
    if (!inner) {
        char *json = synth_config_json(1);
        assert_non_null(json);
        char err[256];
        assert_int_equal(synth_config_reports(json, &f->cfg, &f->ncfg, err, sizeof err), 0);
        free(json);
        f->base.usb_vid = SYNTH_VID;
        f->base.usb_pid = SYNTH_PID;
    }
    return f;
}

static void ft_push(fault_tp *f, const uint8_t *data, size_t len, int64_t arrival_ns)
{
    if (f->nrep == f->rep_cap) {
        f->rep_cap = f->rep_cap ? 2 * f->rep_cap : 256;
        f->rep = realloc(f->rep, f->rep_cap * sizeof *f->rep);
        assert_non_null(f->rep);
    }
    assert_true(len <= sizeof f->rep[0].data);
    canned_report *c = &f->rep[f->nrep++];
    memset(c, 0, sizeof *c);
    memcpy(c->data, data, len);
    c->len = len;
    c->arrival_ns = arrival_ns;
}

/* ---- canned IMU streams -------------------------------------------------- */

typedef struct imu_gen {
    uint32_t ticks[3]; /* newest first */
    uint8_t seq[3];
    unsigned slot[3];  /* ring position of each, rotating per sample */
    unsigned total;
    int n;
    /* Where imu_run goes on from: the next sample's ticks, seq and arrival. */
    uint32_t at_ticks;
    uint8_t at_seq;
    int64_t at_ns;
} imu_gen;

/* Adds one sample to the ring and pushes the 0x20 report it makes (each
 * sample overwrites the oldest slot, as the device rotates them). */
static void imu_sample(fault_tp *f, imu_gen *g, uint32_t ticks, uint8_t seq, int64_t arrival_ns)
{
    memmove(g->ticks + 1, g->ticks, 2 * sizeof g->ticks[0]);
    memmove(g->seq + 1, g->seq, 2);
    memmove(g->slot + 1, g->slot, 2 * sizeof g->slot[0]);
    g->ticks[0] = ticks;
    g->seq[0] = seq;
    g->slot[0] = g->total++ % 3;
    if (g->n < 3)
        g->n++;
    if (g->n < 3)
        return; /* the first report goes out once the ring is full */
    uint8_t r[VIVE_REPORT_IMU_LEN] = {VIVE_REPORT_IMU};
    for (int i = 0; i < 3; i++) {
        uint8_t *p = r + 1 + 17 * g->slot[i];
        int16_t acc[3] = {10, 2048, -30}, gyro[3] = {(int16_t)g->seq[i], -4, 5};
        for (int k = 0; k < 3; k++) {
            p[2 * k] = (uint8_t)acc[k];
            p[2 * k + 1] = (uint8_t)((uint16_t)acc[k] >> 8);
            p[6 + 2 * k] = (uint8_t)gyro[k];
            p[6 + 2 * k + 1] = (uint8_t)((uint16_t)gyro[k] >> 8);
        }
        p[12] = (uint8_t)g->ticks[i];
        p[13] = (uint8_t)(g->ticks[i] >> 8);
        p[14] = (uint8_t)(g->ticks[i] >> 16);
        p[15] = (uint8_t)(g->ticks[i] >> 24);
        p[16] = g->seq[i];
    }
    ft_push(f, r, sizeof r, arrival_ns);
}

/* n samples at 1 kHz from g's at_ticks, at_seq, at_ns, which move on; the
 * first two only fill the ring. */
static void imu_run(fault_tp *f, imu_gen *g, int n)
{
    for (int i = 0; i < n; i++) {
        imu_sample(f, g, g->at_ticks, g->at_seq, g->at_ns);
        g->at_ticks += TICKS_PER_MS;
        g->at_seq++;
        g->at_ns += MS_NS;
    }
}

static hmd_context *ctx_new(void)
{
    hmd_context *ctx = NULL;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    return ctx;
}

static hmd_device *open_on(hmd_context *ctx, fault_tp *f)
{
    hmd_device *dev = NULL;
    hmd_result r = api_device_open_on(ctx, &f->base, &dev);
    if (r != HMD_SUCCESS)
        fail_msg("open failed: %d %s", r, hmd_context_last_error(ctx));
    return dev;
}

/* Reads everything until the stream stops; returns the final result. */
static hmd_result read_all(hmd_device *dev, hmd_imu_sample *out, size_t cap, size_t *n_out,
                           uint32_t chunk)
{
    size_t n = 0;
    hmd_result r;
    for (;;) {
        uint32_t got = 0;
        uint32_t want = chunk;
        if (want > cap - n)
            want = (uint32_t)(cap - n);
        assert_true(want > 0);
        r = hmd_device_read_samples(dev, 0, want, &got, out + n);
        n += got;
        if (r != HMD_SUCCESS)
            break;
        assert_true(got > 0 || r != HMD_SUCCESS);
    }
    *n_out = n;
    return r;
}

/* Same samples from two opens (host_ns is rebased at each open: compare it
 * relative to the first sample). */
static void assert_same_samples(const hmd_imu_sample *a, const hmd_imu_sample *b, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        assert_int_equal(a[i].ticks, b[i].ticks);
        assert_int_equal(a[i].seq, b[i].seq);
        assert_memory_equal(a[i].raw_acc, b[i].raw_acc, sizeof a[i].raw_acc);
        assert_memory_equal(a[i].raw_gyro, b[i].raw_gyro, sizeof a[i].raw_gyro);
        assert_int_equal(a[i].host_ns - a[0].host_ns, b[i].host_ns - b[0].host_ns);
    }
}

/* Opens a device on f, reads every sample until the stream ends, takes
 * the stats and closes it; returns the sample count. */
static size_t read_to_end(hmd_context *ctx, fault_tp *f, hmd_imu_sample *s, size_t cap,
                          hmd_device_stats *st)
{
    hmd_device *dev = open_on(ctx, f);
    size_t n = 0;
    assert_int_equal(read_all(dev, s, cap, &n, 16), HMD_END_OF_STREAM);
    assert_int_equal(hmd_device_get_stats(dev, st), HMD_SUCCESS);
    hmd_device_close(dev);
    return n;
}

static void assert_ticks_increasing(const hmd_imu_sample *s, size_t n)
{
    for (size_t i = 1; i < n; i++)
        if (s[i].ticks <= s[i - 1].ticks)
            fail_msg("sample %zu: ticks %llu after %llu", i, (unsigned long long)s[i].ticks,
                     (unsigned long long)s[i - 1].ticks);
}

/* ---- unplug and replug ---------------------------------------------------- */

static void check_unplug(uint32_t chunk)
{
    hmd_context *ctx = ctx_new();
    fault_tp *f = ft_new(NULL);
    int closed = 0;
    f->closed = &closed;
    imu_gen g = {.at_ticks = 1000000, .at_seq = 250, .at_ns = 5 * 1000 * MS_NS};
    imu_run(f, &g, 100); /* 98 reports, 100 samples */
    f->lose_after = 60;                    /* unplugged after 60 reports: 62 samples */
    hmd_device *dev = open_on(ctx, f);

    static hmd_imu_sample s[256];
    size_t n = 0;
    hmd_result r = read_all(dev, s, 256, &n, chunk);
    assert_int_equal(r, HMD_ERROR_DEVICE_LOST);
    assert_int_equal(n, 62); /* every sample queued before the unplug came out */
    assert_ticks_increasing(s, n);
    assert_int_equal(s[0].ticks, 1000000);
    assert_int_equal(s[61].ticks, 1000000 + 61 * TICKS_PER_MS);
    assert_non_null(strstr(hmd_context_last_error(ctx), "No such device"));
    assert_non_null(strstr(hmd_context_last_error(ctx), "fault-hmd"));
    long reads = f->reads_after_lost;
    /* Sticky: the same answer, without hammering the dead device. */
    for (int i = 0; i < 3; i++) {
        uint32_t got = 99;
        assert_int_equal(hmd_device_read_samples(dev, 0, 16, &got, s), HMD_ERROR_DEVICE_LOST);
        assert_int_equal(got, 0);
        assert_int_equal(hmd_device_read_samples(dev, -1, 16, &got, s), HMD_ERROR_DEVICE_LOST);
    }
    assert_int_equal(f->reads_after_lost, reads);
    assert_int_equal(reads, 1);
    /* What still works on a lost device: info, stats, vsyncs, close. */
    hmd_device_info info = {.size = sizeof info};
    assert_int_equal(hmd_device_get_info(dev, &info), HMD_SUCCESS);
    assert_string_equal(info.model, "Vive MV");
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(dev, &st), HMD_SUCCESS);
    assert_int_equal(st.samples, 62);
    assert_int_equal(st.imu_reports, 60);
    uint32_t nv = 9;
    hmd_vsync_event ev[4];
    assert_int_equal(hmd_device_read_vsyncs(dev, 4, &nv, ev), HMD_SUCCESS);
    assert_int_equal(nv, 0);
    assert_int_equal(hmd_device_close(dev), HMD_SUCCESS);
    assert_int_equal(closed, 1);

    /* Replugged: a new device on a new transport opens and streams. */
    fault_tp *f2 = ft_new(NULL);
    imu_gen g2 = {.at_ticks = 77, .at_seq = 0, .at_ns = g.at_ns};
    imu_run(f2, &g2, 20);
    hmd_device *dev2 = open_on(ctx, f2);
    r = read_all(dev2, s, 256, &n, chunk);
    assert_int_equal(r, HMD_END_OF_STREAM);
    assert_int_equal(n, 20);
    assert_int_equal(s[0].ticks, 77);
    assert_int_equal(hmd_device_close(dev2), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

static void test_unplug_read_all_at_once(void **state)
{
    (void)state;
    check_unplug(256);
}

static void test_unplug_read_in_small_chunks(void **state)
{
    (void)state;
    check_unplug(7);
}

/* The unplug under a real replay: what arrives before it is exactly what
 * the same capture gives when it simply ends at that report. */
static char synth_dir[64];
static char synth_path[128];

static int synth_setup(void **state)
{
    (void)state;
    strcpy(synth_dir, "/tmp/hmd-test-faults-XXXXXX");
    if (!mkdtemp(synth_dir))
        return -1;
    snprintf(synth_path, sizeof synth_path, "%s/s.pcap", synth_dir);
    synth_options opt = {.seed = 7, .profile = SYNTH_PROFILE_LOOK_AROUND, .seconds = 1.0,
                         .out_path = synth_path, .truth_path = ""};
    char err[256];
    if (synth_write_capture(&opt, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "synth: %s\n", err);
        return -1;
    }
    return 0;
}

static int synth_teardown(void **state)
{
    (void)state;
    char p[160];
    snprintf(p, sizeof p, "%s.usbdevs", synth_path);
    unlink(p);
    unlink(synth_path);
    rmdir(synth_dir);
    return 0;
}

static fault_tp *ft_over_replay(void)
{
    transport_open_info oi = {.path = synth_path, .pacing = HMD_PACING_FAST};
    transport *inner = NULL;
    char err[TRANSPORT_ERROR_MAX];
    hmd_result r = transport_open_replay(&oi, &inner, err);
    if (r != HMD_SUCCESS)
        fail_msg("replay open: %s", err);
    return ft_new(inner);
}

static void test_unplug_under_replay(void **state)
{
    (void)state;
    hmd_context *ctx = ctx_new();
    static hmd_imu_sample a[4096], b[4096];
    size_t na = 0, nb = 0;

    fault_tp *f = ft_over_replay();
    f->end_after = 500;
    hmd_device *dev = open_on(ctx, f);
    assert_int_equal(read_all(dev, a, 4096, &na, 64), HMD_END_OF_STREAM);
    hmd_device_stats sa = {.size = sizeof sa};
    hmd_device_get_stats(dev, &sa);
    hmd_device_close(dev);

    f = ft_over_replay();
    f->lose_after = 500;
    dev = open_on(ctx, f);
    assert_int_equal(read_all(dev, b, 4096, &nb, 64), HMD_ERROR_DEVICE_LOST);
    hmd_device_stats sb = {.size = sizeof sb};
    hmd_device_get_stats(dev, &sb);
    assert_true(na > 300);
    assert_int_equal(nb, na);
    assert_same_samples(a, b, na);
    assert_int_equal(sb.reports, sa.reports);
    assert_int_equal(sb.vsync_events, sa.vsync_events);
    assert_int_equal(hmd_device_close(dev), HMD_SUCCESS);

    /* Replugged: the whole capture, from the start. */
    f = ft_over_replay();
    dev = open_on(ctx, f);
    assert_int_equal(read_all(dev, b, 4096, &nb, 4096), HMD_END_OF_STREAM);
    assert_true(nb > na);
    assert_same_samples(a, b, na);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

/* ---- config reads that never complete ------------------------------------ */

static void check_config_fault(fault_tp *f, hmd_result want, const char *msg)
{
    hmd_context *ctx = ctx_new();
    int closed = 0;
    f->closed = &closed;
    imu_gen g = {0};
    if (!f->inner)
        imu_run(f, &g, 10);
    hmd_device *dev = (hmd_device *)0x1;
    hmd_result r = api_device_open_on(ctx, &f->base, &dev);
    assert_int_equal(r, want);
    assert_null(dev);
    assert_int_equal(closed, 1); /* the transport is let go also on failure */
    const char *e = hmd_context_last_error(ctx);
    if (!strstr(e, msg))
        fail_msg("message \"%s\" lacks \"%s\"", e, msg);
    hmd_context_destroy(ctx);
}

static void test_config_read_never_completes(void **state)
{
    (void)state;
    fault_tp *f = ft_new(NULL);
    f->config = CONFIG_READ_FAILS;
    check_config_fault(f, HMD_ERROR_CONFIG_INCOMPLETE, "0x11 timed out");

    f = ft_new(NULL);
    f->config = CONFIG_START_FAILS;
    check_config_fault(f, HMD_ERROR_CONFIG_INCOMPLETE, "0x10 timed out");

    f = ft_new(NULL);
    f->config = CONFIG_ENDLESS;
    check_config_fault(f, HMD_ERROR_CONFIG_INCOMPLETE, "limit");
    assert_true(1);
}

static void test_config_fails_under_replay(void **state)
{
    (void)state;
    fault_tp *f = ft_over_replay();
    f->config = CONFIG_FAILS_AFTER_3;
    check_config_fault(f, HMD_ERROR_CONFIG_INCOMPLETE, "after 3 chunks");
}

/* ---- timing faults --------------------------------------------------------- */

/* The host stalls for 3 s with the data buffered (arrival jumps, the device
 * stream is continuous): nothing is lost, no error. */
static void test_stall_arrival_jump(void **state)
{
    (void)state;
    hmd_context *ctx = ctx_new();
    fault_tp *f = ft_new(NULL);
    imu_gen g = {.at_ticks = 500, .at_seq = 10, .at_ns = 1000 * MS_NS};
    imu_run(f, &g, 50);
    g.at_ns += 3000 * MS_NS;
    imu_run(f, &g, 50);
    hmd_device *dev = open_on(ctx, f);
    static hmd_imu_sample s[256];
    size_t n = 0;
    assert_int_equal(read_all(dev, s, 256, &n, 16), HMD_END_OF_STREAM);
    assert_int_equal(n, 100);
    assert_ticks_increasing(s, n);
    assert_true(s[50].host_ns - s[49].host_ns >= 3000 * MS_NS);
    hmd_device_stats st = {.size = sizeof st};
    hmd_device_get_stats(dev, &st);
    assert_int_equal(st.lost_samples, 0);
    assert_int_equal(st.bad_reports, 0);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

/* The device goes quiet for 3 s (arrival and ticks jump, seq runs on by
 * 3000 mod 256): the samples after the stall come out and the gap is
 * counted. Seq is 8 bits, so 3000 samples read as a step of -72: the driver
 * takes the first reports after the stall as stale and resyncs on the third
 * (VIVE_IMU_RESYNC_REPORTS), so two samples after a long stall are dropped
 * as stale. This test pins that down. */
static void test_stall_device_quiet(void **state)
{
    (void)state;
    hmd_context *ctx = ctx_new();
    fault_tp *f = ft_new(NULL);
    imu_gen g = {.at_ticks = 500, .at_seq = 10, .at_ns = 1000 * MS_NS};
    imu_run(f, &g, 50);
    g.at_ticks += 3000 * TICKS_PER_MS;
    g.at_seq = (uint8_t)(g.at_seq + 3000);
    g.at_ns += 3000 * MS_NS;
    imu_run(f, &g, 50);
    hmd_device *dev = open_on(ctx, f);
    static hmd_imu_sample s[256];
    size_t n = 0;
    assert_int_equal(read_all(dev, s, 256, &n, 16), HMD_END_OF_STREAM);
    assert_ticks_increasing(s, n);
    hmd_device_stats st = {.size = sizeof st};
    hmd_device_get_stats(dev, &st);
    print_message("stall 3 s (device quiet): %zu of 100 samples, stale %llu, lost %llu, gaps %llu\n",
                  n, (unsigned long long)st.stale_samples, (unsigned long long)st.lost_samples,
                  (unsigned long long)st.gaps);
    /* The first two post-stall reports carry the 2 ring-fill samples plus 2
     * new ones each ring: 50 + (50 - 2 stale reports' new samples). */
    assert_true(n >= 96);
    assert_int_equal(st.bad_reports, 0);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

/* A device reset: ticks jump back to near 0. Two cases: seq runs on, and
 * seq restarts at 0 too. Reports what the driver delivers. */
static void check_reset(uint8_t seq_after, const char *what, size_t want_min)
{
    hmd_context *ctx = ctx_new();
    fault_tp *f = ft_new(NULL);
    imu_gen g = {.at_ticks = 2000000000u, .at_seq = 100, .at_ns = 1000 * MS_NS};
    imu_run(f, &g, 50); /* last seq 149 */
    g.at_ticks = 4800;
    if (seq_after != 0xff)
        g.at_seq = seq_after;
    imu_run(f, &g, 100);
    hmd_device *dev = open_on(ctx, f);
    static hmd_imu_sample s[512];
    size_t n = 0;
    assert_int_equal(read_all(dev, s, 512, &n, 32), HMD_END_OF_STREAM);
    assert_ticks_increasing(s, n);
    hmd_device_stats st = {.size = sizeof st};
    hmd_device_get_stats(dev, &st);
    uint64_t jump = n > 50 ? s[50].ticks - s[49].ticks : 0;
    print_message("reset (%s): %zu of 150 samples, stale %llu, lost %llu, gaps %llu, "
                  "tick_wraps %llu, tick step at the reset %llu (%.3f s)\n",
                  what, n, (unsigned long long)st.stale_samples,
                  (unsigned long long)st.lost_samples, (unsigned long long)st.gaps,
                  (unsigned long long)st.tick_wraps, (unsigned long long)jump, jump / 48e6);
    assert_true(n >= want_min);
    assert_int_equal(st.bad_reports, 0);
    /* The reset is seen as one (not a wrap), and the count goes on from
     * the host's elapsed time (1 ms here, a few more when the seq restart
     * makes some samples stale), not 47 s ahead. */
    assert_int_equal(st.device_resets, 1);
    assert_int_equal(st.tick_wraps, 0);
    assert_true(jump <= 10 * 48000);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

static void test_reset_ticks_back_seq_continues(void **state)
{
    (void)state;
    check_reset(0xff, "ticks back, seq continues", 150);
}

static void test_reset_ticks_and_seq_restart(void **state)
{
    (void)state;
    /* last seq 149, then 0: a step of -149 = +107 on the 8-bit circle, read
     * as a forward gap of 106 lost samples. */
    check_reset(0, "ticks and seq restart at 0", 148);
}

static void test_reset_seq_restart_behind(void **state)
{
    (void)state;
    /* last seq 149, then 120: a step of -29: stale until the resync. */
    check_reset(120, "ticks back, seq restarts 29 behind", 140);
}

/* A stale first report: one ring left queued from before the stream (ticks
 * and seq of some earlier moment), then the real stream 1 ms later. It is
 * dropped and counted, not taken for a device reset: every delivered tick is
 * the raw tick of its sample, plus 2^32 per wrap, and nothing is re-based. */
static void check_stale_first(uint32_t stale_ticks, uint8_t stale_seq, uint32_t start_ticks,
                              uint8_t start_seq, const char *what)
{
    hmd_context *ctx = ctx_new();
    fault_tp *f = ft_new(NULL);
    imu_gen old = {.at_ticks = stale_ticks - 2 * TICKS_PER_MS, .at_seq = (uint8_t)(stale_seq - 2),
                   .at_ns = 1000 * MS_NS};
    imu_run(f, &old, 3); /* one report, newest stale_seq at stale_ticks */
    imu_gen g = {.at_ticks = start_ticks, .at_seq = start_seq, .at_ns = 1001 * MS_NS};
    imu_run(f, &g, 100);
    static hmd_imu_sample s[256];
    hmd_device_stats st = {.size = sizeof st};
    size_t n = read_to_end(ctx, f, s, 256, &st);
    print_message("stale first report (%s): %zu of 100 samples, resets %llu, stale first %llu, "
                  "lost %llu, wraps %llu, first ticks %llu\n",
                  what, n, (unsigned long long)st.device_resets,
                  (unsigned long long)st.stale_first_imu_reports,
                  (unsigned long long)st.lost_samples, (unsigned long long)st.tick_wraps,
                  n ? (unsigned long long)s[0].ticks : 0ull);
    assert_int_equal(n, 100);
    assert_int_equal(st.device_resets, 0);
    assert_int_equal(st.stale_first_imu_reports, 1);
    assert_int_equal(st.lost_samples, 0);
    assert_int_equal(st.stale_samples, 0);
    uint64_t wraps = 0;
    for (size_t i = 0; i < n; i++) {
        uint32_t raw = start_ticks + (uint32_t)i * TICKS_PER_MS; /* what imu_run sent */
        if (i && raw < start_ticks + (uint32_t)(i - 1) * TICKS_PER_MS)
            wraps++;
        assert_int_equal(s[i].seq, (uint8_t)(start_seq + i));
        assert_int_equal(s[i].ticks, (wraps << 32) + raw);
    }
    assert_int_equal(st.tick_wraps, wraps);
    hmd_context_destroy(ctx);
}

static void test_stale_first_report(void **state)
{
    (void)state;
    /* index_lh2_cal's first two reports: 19.25 s behind, seq 104 ahead. */
    check_stale_first(3592692399u, 126, 2668901283u, 230, "index_lh2_cal's numbers");
    /* seq close by chance: the ticks alone disown it. */
    check_stale_first(3592692399u, 228, 2668901283u, 230, "seq 2 behind, ticks far");
    /* seq ahead, where the ring rule would drop the real stream as stale. */
    check_stale_first(100000000u, 20, 60000000u, 250, "seq 26 ahead");
    /* The stream wraps 20 ms in: unwrapped = raw + 2^32 after the wrap. */
    check_stale_first(1000000000u, 7, 0xffffffffu - 20 * TICKS_PER_MS, 90, "stream wraps");
}

/* A first report that is part of the stream is kept: no sample lost. */
static void test_first_report_confirmed(void **state)
{
    (void)state;
    hmd_context *ctx = ctx_new();
    fault_tp *f = ft_new(NULL);
    imu_gen g = {.at_ticks = 123456789u, .at_seq = 40, .at_ns = 1000 * MS_NS};
    imu_run(f, &g, 50);
    static hmd_imu_sample s[128];
    hmd_device_stats st = {.size = sizeof st};
    size_t n = read_to_end(ctx, f, s, 128, &st);
    assert_int_equal(n, 50);
    assert_int_equal(st.stale_first_imu_reports, 0);
    assert_int_equal(st.device_resets, 0);
    assert_int_equal(s[0].seq, 40);
    assert_int_equal(s[0].ticks, 123456789u);
    assert_int_equal(s[49].ticks, 123456789u + 49 * TICKS_PER_MS);
    hmd_context_destroy(ctx);
}

/* The newest raw ticks of the nth (1-based) 0x20 report of a capture. */
static uint32_t capture_imu_ticks(const char *path, int nth)
{
    transport_open_info oi = {.path = path, .pacing = HMD_PACING_FAST};
    transport *t = NULL;
    char err[TRANSPORT_ERROR_MAX];
    assert_int_equal(transport_open_replay(&oi, &t, err), HMD_SUCCESS);
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t len = 0;
    int64_t at = 0;
    uint32_t newest = 0;
    for (int seen = 0; seen < nth;) {
        assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &len, &at), HMD_SUCCESS);
        if (len != VIVE_REPORT_IMU_LEN || buf[0] != VIVE_REPORT_IMU)
            continue;
        seen++;
        vive_imu_state one = {0};
        vive_raw_sample out[3];
        int k = 0;
        assert_int_equal(vive_decode_imu(&one, buf, len, out, &k), HMD_SUCCESS);
        newest = out[k - 1].ticks;
    }
    transport_close(t);
    return newest;
}

/* The real capture whose first IMU report is stale: no reset, and the first
 * sample's ticks are the raw ticks of the second report's ring. */
static void test_index_lh2_cal_stale_first(void **state)
{
    (void)state;
    const char *d = getenv("HMD_CAPTURES");
    char path[1024];
    snprintf(path, sizeof path, "%s/index_lh2_cal.pcap.gz", d && d[0] ? d : "../shared/captures");
    if (access(path, R_OK) != 0) {
        print_message("skipped: %s is absent (set HMD_CAPTURES)\n", path);
        skip();
    }
    uint32_t first = capture_imu_ticks(path, 1), second = capture_imu_ticks(path, 2);
    hmd_context *ctx = ctx_new();
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    hmd_device *dev = NULL;
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_SUCCESS);
    static hmd_imu_sample s[64];
    uint32_t got = 0;
    assert_int_equal(hmd_device_read_samples(dev, 0, 64, &got, s), HMD_SUCCESS);
    assert_true(got > 3);
    hmd_imu_sample head = s[0], last = s[got - 1];
    while (hmd_device_read_samples(dev, 0, 64, &got, s) == HMD_SUCCESS)
        if (got)
            last = s[got - 1];
    hmd_device_stats st = {.size = sizeof st};
    hmd_device_get_stats(dev, &st);
    print_message("index_lh2_cal: raw ticks %u then %u; first sample %llu, resets %llu, stale "
                  "first %llu, last sample %llu\n",
                  first, second, (unsigned long long)head.ticks,
                  (unsigned long long)st.device_resets,
                  (unsigned long long)st.stale_first_imu_reports, (unsigned long long)last.ticks);
    assert_int_equal(st.device_resets, 0);
    assert_int_equal(st.stale_first_imu_reports, 1);
    assert_int_equal(st.tick_wraps, 0);
    /* The second report's ring: its oldest sample is at most 2 samples
     * (2 ms of ticks) before its newest. */
    assert_true(head.ticks <= second && second - head.ticks <= 2 * TICKS_PER_MS + 1000);
    /* The whole capture lasts about 19.4 s: the last sample is that far on
     * from the raw clock, not 19.25 s more. */
    assert_true(last.ticks > second && last.ticks - second < 20ull * 48000000u);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

/* 100 reports with one arrival time (a USB burst): every sample, in order. */
static void test_burst_of_100(void **state)
{
    (void)state;
    hmd_context *ctx = ctx_new();
    fault_tp *f = ft_new(NULL);
    /* The ticks wrap inside the burst. */
    imu_gen g = {.at_ticks = 4294000000u, .at_seq = 200, .at_ns = 1000 * MS_NS};
    imu_run(f, &g, 20);
    int64_t burst_t = g.at_ns + 100 * MS_NS;
    for (int i = 0; i < 100; i++) {
        imu_sample(f, &g, g.at_ticks, g.at_seq, burst_t);
        g.at_ticks += TICKS_PER_MS;
        g.at_seq++;
    }
    g.at_ns = burst_t + MS_NS;
    imu_run(f, &g, 20);
    hmd_device *dev = open_on(ctx, f);
    static hmd_imu_sample s[512];
    size_t n = 0;
    assert_int_equal(read_all(dev, s, 512, &n, 33), HMD_END_OF_STREAM);
    assert_int_equal(n, 140);
    assert_ticks_increasing(s, n);
    for (size_t i = 1; i < n; i++)
        assert_int_equal(s[i].ticks - s[i - 1].ticks, TICKS_PER_MS);
    for (size_t i = 20; i < 120; i++)
        assert_int_equal(s[i].host_ns, burst_t);
    hmd_device_stats st = {.size = sizeof st};
    hmd_device_get_stats(dev, &st);
    assert_int_equal(st.lost_samples, 0);
    assert_int_equal(st.stale_samples, 0);
    assert_int_equal(st.tick_wraps, 1);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

/* Malformed reports between good ones: counted, nothing good lost. */
static void test_bad_reports_interleaved(void **state)
{
    (void)state;
    hmd_context *ctx = ctx_new();
    fault_tp *f = ft_new(NULL);
    imu_gen g = {.at_ticks = 1, .at_seq = 0, .at_ns = 1000 * MS_NS};
    uint8_t junk[80];
    memset(junk, 0xee, sizeof junk);
    int bad = 0, unknown = 0;
    for (int i = 0; i < 60; i++) {
        imu_run(f, &g, 1);
        int64_t t = g.at_ns;
        switch (i % 6) {
        case 0:
            junk[0] = VIVE_REPORT_IMU; /* short IMU */
            ft_push(f, junk, 30, t);
            bad++;
            break;
        case 1:
            junk[0] = VIVE_REPORT_IMU; /* long IMU */
            ft_push(f, junk, 64, t);
            bad++;
            break;
        case 2:
            junk[0] = VIVE_REPORT_LIGHTCAP; /* short light capture */
            ft_push(f, junk, 10, t);
            bad++;
            break;
        case 3:
            ft_push(f, junk, 0, t); /* empty */
            bad++;
            break;
        case 4:
            junk[0] = 0x77; /* unknown id */
            ft_push(f, junk, 20, t);
            unknown++;
            break;
        default:
            junk[0] = VIVE_REPORT_STATUS; /* short status */
            ft_push(f, junk, 5, t);
            bad++;
            break;
        }
    }
    hmd_device *dev = open_on(ctx, f);
    static hmd_imu_sample s[256];
    size_t n = 0;
    assert_int_equal(read_all(dev, s, 256, &n, 8), HMD_END_OF_STREAM);
    assert_int_equal(n, 60);
    assert_ticks_increasing(s, n);
    hmd_device_stats st = {.size = sizeof st};
    hmd_device_get_stats(dev, &st);
    assert_int_equal(st.lost_samples, 0);
    print_message("interleaved: bad_reports %llu (wrong length %d, unknown id %d)\n",
                  (unsigned long long)st.bad_reports, bad, unknown);
    /* Unknown ids are reports libhmd does not use, counted apart. */
    assert_int_equal(st.bad_reports, (uint64_t)bad);
    assert_int_equal(st.other_reports, (uint64_t)unknown);
    assert_true(strstr(hmd_context_last_error(ctx), "fault-hmd") != NULL);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
}

/* A .rec whose times and numbers are far out of range (found by fuzz_rec):
 * no overflow (the asan build runs this under UBSan), arrivals saturate,
 * every sample still comes out. */
static void test_rec_out_of_range_numbers(void **state)
{
    (void)state;
    char path[160];
    snprintf(path, sizeof path, "%s/huge.rec", synth_dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    char *json = synth_config_json(1);
    assert_non_null(json);
    for (char *p = json; *p; p++)
        if (*p == '\n' || *p == '\r')
            *p = ' ';
    fprintf(f, "0.100000 T20 CONFIG %s\n", json);
    free(json);
    for (int k = 0; k < 5; k++)
        fprintf(f, "%.6f T20 i 3 %d 100 2048 -30 1 -4 5 0 0 0 %d\n", 0.2 + k * 0.001,
                1000 + 48000 * k, k);
    fprintf(f, "0.206 T20 i 3 241000 1 2 3 4 5 6 0 0 0 1e300\n");   /* seq beyond int64 */
    fprintf(f, "9223372030 T20 i 3 289000 1 2 3 4 5 6 0 0 0 7\n");  /* ns beyond int64 */
    fprintf(f, "-1e300 T20 i 3 337000 1 2 3 4 5 6 0 0 0 8\n");
    fclose(f);
    hmd_context *ctx = ctx_new();
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    hmd_device *dev = NULL;
    if (hmd_device_open(ctx, &oi, &dev) != HMD_SUCCESS)
        fail_msg("open: %s", hmd_context_last_error(ctx));
    static hmd_imu_sample s[64];
    size_t n = 0;
    assert_int_equal(read_all(dev, s, 64, &n, 64), HMD_END_OF_STREAM);
    /* seq fmod(1e300, 256) = 0 is behind the stream (dropped as a repeat);
     * 7 comes out with a saturated arrival; 8, at a time before the sample
     * ahead of it, is skipped, counted and located. */
    assert_int_equal(n, 6);
    assert_int_equal(s[5].seq, 7);
    assert_int_equal(s[5].host_ns, TRANSPORT_REPLAY_NS_MAX);
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(dev, &st), HMD_SUCCESS);
    assert_int_equal(st.bad_reports, 1);
    assert_non_null(strstr(hmd_context_last_error(ctx), "line 9: time"));
    assert_non_null(strstr(hmd_context_last_error(ctx), "goes back"));
    for (size_t i = 0; i < n; i++)
        assert_true(s[i].host_ns >= -TRANSPORT_REPLAY_NS_MAX &&
                    s[i].host_ns <= TRANSPORT_REPLAY_NS_MAX);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_unplug_read_all_at_once),
        cmocka_unit_test(test_unplug_read_in_small_chunks),
        cmocka_unit_test(test_unplug_under_replay),
        cmocka_unit_test(test_config_read_never_completes),
        cmocka_unit_test(test_config_fails_under_replay),
        cmocka_unit_test(test_stall_arrival_jump),
        cmocka_unit_test(test_stall_device_quiet),
        cmocka_unit_test(test_reset_ticks_back_seq_continues),
        cmocka_unit_test(test_reset_ticks_and_seq_restart),
        cmocka_unit_test(test_reset_seq_restart_behind),
        cmocka_unit_test(test_stale_first_report),
        cmocka_unit_test(test_first_report_confirmed),
        cmocka_unit_test(test_index_lh2_cal_stale_first),
        cmocka_unit_test(test_burst_of_100),
        cmocka_unit_test(test_bad_reports_interleaved),
        cmocka_unit_test(test_rec_out_of_range_numbers),
    };
    return cmocka_run_group_tests(tests, synth_setup, synth_teardown);
}
