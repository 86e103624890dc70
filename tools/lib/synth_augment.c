/* synth_augment_capture: copies a real capture and adds the panel vsync
 * reports the device would have sent with its display on. Ticks come from
 * the capture's own IMU clock, so vsyncs and IMU samples share a timebase. */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "le.h"
#include "pcap_reader.h"
#include "pcap_writer.h"
#include "synth.h"
#include "synth_config.h"
#include "synth_stream.h"
#include "usbmon.h"

/* The headset's devnum from NAME.usbdevs ("vid pid bus devnum name"), a Vive
 * or Vive Pro/Index sensor board; 0 when there is no such line. */
static int sidecar_devnum(const char *capture, int *bus)
{
    char path[4096];
    snprintf(path, sizeof path, "%s.usbdevs", capture);
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    char line[256];
    int devnum = 0;
    while (fgets(line, sizeof line, f)) {
        int vid, pid, b, d;
        if (sscanf(line, "%d %d %d %d", &vid, &pid, &b, &d) == 4 && vid == 0x28de &&
            (pid == 0x2000 || pid == 0x2300)) {
            devnum = d;
            *bus = b;
            break;
        }
    }
    fclose(f);
    return devnum;
}

static int copy_file(const char *from, const char *to)
{
    FILE *in = fopen(from, "rb");
    if (!in) return 0; /* nothing to copy is fine */
    FILE *out = fopen(to, "wb");
    int rc = 0;
    if (!out) {
        fclose(in);
        return -1;
    }
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, in)) > 0)
        if (fwrite(buf, 1, n, out) != n) rc = -1;
    fclose(in);
    if (fclose(out)) rc = -1;
    return rc;
}

/* An IMU report from the headset: 52-byte 0x20 interrupt completion. */
static int imu_report(const usbmon_hdr *h, const uint8_t *p, size_t avail, int devnum)
{
    return h->type == 'C' && h->xfer == USBMON_XFER_INTR && (h->endpoint & 0x80) &&
           h->status == 0 && h->len_cap >= 52 && avail >= 52 && p[0] == 0x20 &&
           (devnum == 0 || h->devnum == devnum);
}

/* The newest sample's ticks in a 0x20 report: the slot furthest ahead. */
static uint32_t newest_ticks(const uint8_t *p)
{
    uint32_t best = le_get32(p + 1 + 12);
    for (int i = 1; i < 3; i++) {
        uint32_t t = le_get32(p + 1 + 17 * i + 12);
        if ((int32_t)(t - best) > 0) best = t;
    }
    return best;
}

typedef struct imu_span {
    int devnum, busnum;
    uint64_t first_ticks, last_ticks; /* unwrapped from the first report's */
    int64_t first_ns, last_ns;
    uint64_t reports;
} imu_span;

/* Pass 1: which device, and how its ticks map to capture time. */
static int scan(const char *path, imu_span *s, char *err, size_t errcap)
{
    pcap_reader r;
    if (pcap_reader_open(&r, path, err, errcap)) {
        pcap_reader_close(&r);
        return -1;
    }
    size_t hl = usbmon_hdr_len(r.linktype);
    if (!hl) {
        snprintf(err, errcap, "%s: link type %u is not usbmon (189 or 220)", path, r.linktype);
        pcap_reader_close(&r);
        return -1;
    }
    pcap_record rec;
    int rc;
    uint32_t last_raw = 0;
    while ((rc = pcap_reader_next(&r, &rec, err, errcap)) == 1) {
        usbmon_hdr h;
        if (!usbmon_decode(rec.data, rec.incl_len, r.linktype, &h)) continue;
        const uint8_t *p = rec.data + hl;
        if (!imu_report(&h, p, rec.incl_len - hl, s->devnum)) continue;
        if (!s->devnum) s->devnum = h.devnum, s->busnum = h.busnum;
        uint32_t t = newest_ticks(p);
        if (!s->reports) {
            s->first_ticks = s->last_ticks = t;
            s->first_ns = s->last_ns = rec.ts_ns;
        } else {
            s->last_ticks += (uint32_t)(t - last_raw);
            s->last_ns = rec.ts_ns;
        }
        last_raw = t;
        s->reports++;
    }
    pcap_reader_close(&r);
    if (rc < 0) return -1;
    if (s->reports < 2) {
        snprintf(err, errcap, "%s: no IMU reports (52-byte 0x20) from the headset to time vsyncs by",
                 path);
        return -1;
    }
    return 0;
}

typedef struct vsync_gen {
    synth_rng rng;
    synth_usb_delay usb;
    const imu_span *span;
    double period_ticks, ns_per_tick;
    uint64_t index;
    uint64_t ticks;       /* next vsync, unwrapped */
    int64_t arrival_ns;
    int dropped;
    int done;
    uint64_t made, lost;
} vsync_gen;

static int64_t span_ns(const imu_span *s, double ns_per_tick, uint64_t ticks)
{
    return s->first_ns + (int64_t)llround((double)(int64_t)(ticks - s->first_ticks) * ns_per_tick);
}

static void vsync_next(vsync_gen *g, FILE *truth)
{
    double jitter = (2.0 * synth_rng_uniform(&g->rng) - 1.0) * 96.0;
    double phase = g->period_ticks * 0.37;
    g->ticks = g->span->first_ticks +
               (uint64_t)llround(phase + (double)g->index * g->period_ticks + jitter);
    if (g->ticks >= g->span->last_ticks) {
        g->done = 1;
        return;
    }
    g->dropped = synth_rng_uniform(&g->rng) < 0.005;
    g->arrival_ns = g->dropped ? -1
                               : synth_usb_delay_order(&g->usb, span_ns(g->span, g->ns_per_tick,
                                                                        g->ticks) +
                                                                    synth_usb_delay_draw(&g->usb));
    if (truth)
        fprintf(truth, "vsync,%" PRIu64 ",%" PRIu64 ",%" PRId64 ",%d,%" PRId64 "\n", g->index,
                g->ticks, synth_ticks_to_ns(g->ticks), !g->dropped, g->arrival_ns);
    g->index++;
}

static int vsync_write(vsync_gen *g, pcap_writer *w, uint32_t linktype, char *err, size_t errcap)
{
    synth_bus bus = {(uint16_t)g->span->busnum, (uint8_t)g->span->devnum, 0, 0,
                     0xffff5f5f5f5f0082ull};
    synth_lightcap_entry e = {0xfe, 0, (uint32_t)g->ticks};
    uint8_t rep[64];
    synth_lightcap_encode(&e, 1, rep);
    /* Its own URB, submitted and completed at once, so the capture's own
     * 0x82 URB pairs are left as they were. */
    synth_record rs, rc;
    memset(&rs, 0, sizeof rs);
    memset(&rc, 0, sizeof rc);
    synth_record_intr(&rs, &bus, 0x82, bus.urb_lightcap, 'S', g->arrival_ns, NULL, 0);
    synth_record_intr(&rc, &bus, 0x82, bus.urb_lightcap, 'C', g->arrival_ns, rep, 64);
    const synth_record *both[2] = {&rs, &rc};
    for (int i = 0; i < 2; i++) {
        uint8_t buf[USBMON_HDR_LEN_220 + 64];
        size_t n = usbmon_encode(&both[i]->h, linktype, buf);
        memcpy(buf + n, both[i]->data, both[i]->len);
        if (pcap_writer_write(w, both[i]->t_ns, buf, (uint32_t)(n + both[i]->len), err, errcap))
            return -1;
    }
    g->made++;
    return 0;
}

int synth_augment_capture(const synth_options *opt, synth_summary *summary, char *err,
                          size_t errcap)
{
    imu_span span = {0};
    span.devnum = sidecar_devnum(opt->augment_path, &span.busnum);
    if (scan(opt->augment_path, &span, err, errcap)) return -1;

    vsync_gen g;
    memset(&g, 0, sizeof g);
    synth_rng_seed(&g.rng, opt->seed, 0x6175676dull /* "augm" */);
    synth_rng_seed(&g.usb.rng, opt->seed, 0x6175677573ull);
    g.usb.last_arrival_ns = INT64_MIN / 2;
    g.span = &span;
    g.period_ticks = SYNTH_TICK_HZ / SYNTH_REFRESH_HZ;
    /* Capture ns per device tick from the IMU's span: carries the capture's
     * own skew; delays average out over seconds. */
    g.ns_per_tick = span.last_ticks - span.first_ticks > (uint64_t)SYNTH_TICK_HZ
                        ? (double)(span.last_ns - span.first_ns) /
                              (double)(span.last_ticks - span.first_ticks)
                        : 1e9 / SYNTH_TICK_HZ;

    FILE *truth = NULL;
    char tpath[4096];
    if (!(opt->truth_path && !opt->truth_path[0])) {
        if (opt->truth_path)
            snprintf(tpath, sizeof tpath, "%s", opt->truth_path);
        else
            snprintf(tpath, sizeof tpath, "%s.truth.csv", opt->out_path);
        truth = fopen(tpath, "w");
        if (!truth) {
            snprintf(err, errcap, "%s: cannot create: %s", tpath, strerror(errno));
            return -1;
        }
        synth_truth_header(truth);
        fprintf(truth, "# augmented %s: headset devnum %d; ticks unwrapped from its first IMU"
                       " report's newest sample; capture ns per tick %.9f\n",
                opt->augment_path, span.devnum, g.ns_per_tick);
    }

    pcap_reader r;
    pcap_writer w = {0};
    int rc = -1;
    if (pcap_reader_open(&r, opt->augment_path, err, errcap)) goto out;
    if (pcap_writer_open_snaplen(&w, opt->out_path, r.linktype, r.nanosecond,
                                 r.snaplen < 128 ? 128 : r.snaplen, err, errcap))
        goto out;
    w.check_order = 0; /* the original's order is kept as it is */
    vsync_next(&g, truth);
    pcap_record rec;
    int n;
    while ((n = pcap_reader_next(&r, &rec, err, errcap)) == 1) {
        while (!g.done && (g.dropped || g.arrival_ns <= rec.ts_ns)) {
            if (g.dropped)
                g.lost++;
            else if (vsync_write(&g, &w, r.linktype, err, errcap))
                goto out;
            vsync_next(&g, truth);
        }
        if (pcap_writer_write_trunc(&w, rec.ts_ns, rec.data, rec.incl_len, rec.orig_len, err,
                                    errcap))
            goto out;
    }
    if (n < 0) goto out;
    while (!g.done) {
        if (g.dropped)
            g.lost++;
        else if (vsync_write(&g, &w, r.linktype, err, errcap))
            goto out;
        vsync_next(&g, truth);
    }
    if (summary) {
        memset(summary, 0, sizeof *summary);
        summary->records = w.records;
        summary->imu_reports = span.reports;
        summary->vsyncs = g.index;
        summary->vsyncs_dropped = g.lost;
    }
    rc = 0;
out:
    pcap_reader_close(&r);
    {
        char cerr[512];
        if (pcap_writer_close(&w, cerr, sizeof cerr) && rc == 0) {
            snprintf(err, errcap, "%s", cerr);
            rc = -1;
        }
    }
    if (truth && fclose(truth) && rc == 0) {
        snprintf(err, errcap, "%s: write failed: %s", tpath, strerror(errno));
        rc = -1;
    }
    if (rc == 0) {
        char from[4096], to[4096];
        snprintf(from, sizeof from, "%s.usbdevs", opt->augment_path);
        snprintf(to, sizeof to, "%s.usbdevs", opt->out_path);
        if (copy_file(from, to)) {
            snprintf(err, errcap, "%s: cannot write", to);
            rc = -1;
        }
    }
    return rc;
}
