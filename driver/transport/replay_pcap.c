/*
 * Replay of usbmon captures (pcap or pcapng, plain or gzip) through libpcap.
 *
 * One pass, lazily: read_input streams records; get_feature, when the reply
 * it wants has not been seen yet, reads ahead and queues the input reports it
 * passes so none is lost. Decompressing twice would double the cost of a
 * replay, and the config read sits at the start of a capture anyway. Only if
 * the read-ahead would buffer more than readahead_max bytes (a feature that
 * is asked for but never captured, in a long capture) does it stop buffering
 * and re-read those records later from a fresh open.
 */
#include <pcap/pcap.h>
#include <stdlib.h>
#include <string.h>

#include "transport/replay_internal.h"
#include "transport/usbmon.h"

#define PENDING_MAX 32           /* GET_REPORTs in flight at once: a handful */
#define SCAN_RECORDS_MAX 20000   /* traffic scan for the headset: a few seconds */
#define READAHEAD_MAX_DEFAULT ((size_t)64 << 20)

typedef struct pending_urb {
    uint64_t urb_id;
    uint8_t report_id;
    uint8_t used;
} pending_urb;

typedef struct pcap_replay {
    transport base;
    char *path;
    const void *data;           /* a buffer replayed instead of the file, or NULL */
    size_t size;
    hmd_pacing pacing;
    pcap_t *pcap;
    transport_replay_gz_status gz;
    int linktype;
    int want_bus, want_dev;     /* want_bus 0 = any bus */
    int have_first;
    int64_t first_ns, base_ns;
    uint64_t pos;               /* records read since the last (re)open */
    uint64_t feat_hwm;          /* records up to here were scanned for replies */
    uint64_t resume_record;     /* first input record dropped by read-ahead, 0 none */
    size_t readahead_max;
    int features_complete;      /* the whole capture was scanned for replies */
    hmd_result stream_status;   /* 0, HMD_END_OF_STREAM or an error */
    char stream_error[TRANSPORT_ERROR_MAX];
    transport_replay_queue input;
    transport_replay_queue feat[256];
    pending_urb pending[PENDING_MAX];
    unsigned pending_next;
    uint8_t served[256];        /* a reply for this id was handed out */
    uint64_t bad_records;       /* records that are not usbmon: skipped */
    uint64_t bad_reported;      /* of those, handed to read_input's caller */
    char bad_note[TRANSPORT_ERROR_MAX];
} pcap_replay;

static const transport_ops pcap_ops;

static int contains(const char *s, const char *what) { return strstr(s, what) != NULL; }

/* A corrupt deflate stream can inflate to garbage before zlib notices, and
 * libpcap then complains about the garbage (a record "bigger than the snap
 * length"). On an error, read on through the decompressor, so that if the
 * gzip data is what is broken, the message says so. Error path only. */
static void settle_gz(pcap_replay *r, FILE *f)
{
    char scratch[64 * 1024];
    while (f && !r->gz.failed && fread(scratch, 1, sizeof scratch, f) == sizeof scratch)
        ;
}

/* libpcap reports everything as text; these are the distinctions a user
 * needs. A gzip failure underneath shows as a read error or short read. */
static hmd_result map_read_error(pcap_replay *r, const char *pcap_msg, uint64_t record,
                                 char *err)
{
    const char *p = r->base.name;
    if (pcap_msg[0] && r->pcap)
        settle_gz(r, pcap_file(r->pcap));
    if (r->gz.failed) {
        int early = contains(r->gz.message, "unexpected end");
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: record %llu: compressed data %s (zlib: %.160s)", p,
                 (unsigned long long)record, early ? "ends early" : "is corrupt", r->gz.message);
        return early ? HMD_ERROR_TRUNCATED : HMD_ERROR_IO;
    }
    if (contains(pcap_msg, "truncated")) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: record %llu is truncated (%s)", p,
                 (unsigned long long)record, pcap_msg);
        return HMD_ERROR_TRUNCATED;
    }
    if (contains(pcap_msg, "capture length") || contains(pcap_msg, "bigger than")) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: record %llu is longer than the snap length (%s)",
                 p, (unsigned long long)record, pcap_msg);
        return HMD_ERROR_RECORD_TOO_LONG;
    }
    if (contains(pcap_msg, "link") && contains(pcap_msg, "type")) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: record %llu: %s", p, (unsigned long long)record,
                 pcap_msg);
        return HMD_ERROR_UNSUPPORTED_LINK_TYPE;
    }
    if (contains(pcap_msg, "error reading")) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: record %llu: %s", p, (unsigned long long)record,
                 pcap_msg);
        return HMD_ERROR_IO;
    }
    snprintf(err, TRANSPORT_ERROR_MAX, "%s: record %llu is malformed (%s)", p,
             (unsigned long long)record, pcap_msg);
    return HMD_ERROR_FILE_FORMAT;
}

static hmd_result open_pcap(pcap_replay *r, char *err)
{
    FILE *f = transport_replay_gz_fopen(r->path, r->data, r->size, &r->gz, err);
    if (!f)
        return HMD_ERROR_IO;
    char ebuf[PCAP_ERRBUF_SIZE] = "";
    /* Nano precision: libpcap scales microsecond files up, so both read the same. */
    r->pcap = pcap_fopen_offline_with_tstamp_precision(f, PCAP_TSTAMP_PRECISION_NANO, ebuf);
    if (!r->pcap) {
        settle_gz(r, f);
        fclose(f);
        if (r->gz.failed) {
            int early = contains(r->gz.message, "unexpected end");
            snprintf(err, TRANSPORT_ERROR_MAX, "%s: compressed data %s (zlib: %.160s)", r->base.name,
                     early ? "ends early" : "is corrupt", r->gz.message);
            return early ? HMD_ERROR_TRUNCATED : HMD_ERROR_IO;
        }
        if (contains(ebuf, "truncated")) {
            snprintf(err, TRANSPORT_ERROR_MAX, "%.160s: the file header is truncated (%s)", r->base.name,
                     ebuf);
            return HMD_ERROR_TRUNCATED;
        }
        snprintf(err, TRANSPORT_ERROR_MAX, "%.160s: not a pcap or pcapng capture (%s)", r->base.name,
                 ebuf);
        return HMD_ERROR_FILE_FORMAT;
    }
    r->linktype = pcap_datalink(r->pcap);
    if (!transport_usbmon_header_len(r->linktype)) {
        snprintf(err, TRANSPORT_ERROR_MAX,
                 "%s: link type %d is not usbmon (want 189 USB_LINUX or 220 USB_LINUX_MMAPPED)",
                 r->base.name, r->linktype);
        pcap_close(r->pcap);
        r->pcap = NULL;
        return HMD_ERROR_UNSUPPORTED_LINK_TYPE;
    }
    r->pos = 0;
    r->stream_status = HMD_SUCCESS;
    return HMD_SUCCESS;
}

/* Next usbmon record, of any device. Returns 1 with *u filled, 0 at the end,
 * or -1 with *res and err saying why. */
static int next_record(pcap_replay *r, transport_usbmon_hdr *u, int64_t *ts_ns, hmd_result *res,
                       char *err)
{
    for (;;) {
        struct pcap_pkthdr *h;
        const u_char *d;
        int rc = pcap_next_ex(r->pcap, &h, &d);
        if (rc == PCAP_ERROR_BREAK) {
            if (r->gz.failed) {
                *res = map_read_error(r, "", r->pos + 1, err);
                return -1;
            }
            *res = HMD_END_OF_STREAM;
            return 0;
        }
        if (rc != 1) {
            *res = map_read_error(r, pcap_geterr(r->pcap), r->pos + 1, err);
            return -1;
        }
        r->pos++;
        /* Nano precision: tv_usec holds ns. pcapng times are 64-bit, so a
         * corrupt one can be far beyond int64 ns: saturate, never overflow. */
        int64_t sec = (int64_t)h->ts.tv_sec;
        int64_t ts = sec > TRANSPORT_REPLAY_NS_MAX / 1000000000 ? TRANSPORT_REPLAY_NS_MAX
                   : sec < -TRANSPORT_REPLAY_NS_MAX / 1000000000
                       ? -TRANSPORT_REPLAY_NS_MAX
                       : sec * 1000000000 + (int64_t)(h->ts.tv_usec % 1000000000);
        if (!r->have_first) {
            r->first_ns = ts;
            r->have_first = 1;
        }
        *ts_ns = ts;
        /* Records that are not plausible usbmon (garbage, cut inside the
         * header, a data length beyond the record) carry nothing we could
         * use: skip them, counted, with the first reason kept. */
        if (transport_usbmon_parse(d, h->caplen, h->len, r->linktype, u) == 0)
            return 1;
        if (r->pos > r->feat_hwm) { /* once, however often the record is re-read */
            r->feat_hwm = r->pos;  /* scanned: it holds no reply either */
            r->bad_records++;
            size_t hlen = transport_usbmon_header_len(r->linktype);
            if (h->caplen < hlen)
                snprintf(r->bad_note, sizeof r->bad_note,
                         "%s: record %llu is %u bytes, shorter than a usbmon header (%zu): skipped",
                         r->base.name, (unsigned long long)r->pos, h->caplen, hlen);
            else
                snprintf(r->bad_note, sizeof r->bad_note,
                         "%s: record %llu is not a usbmon record (a bad type, bus or data "
                         "length, e.g. %u data bytes in a %u-byte record): skipped",
                         r->base.name, (unsigned long long)r->pos,
                         (unsigned)(d[36] | d[37] << 8 | d[38] << 16 | (uint32_t)d[39] << 24),
                         h->caplen);
        }
    }
}

static int is_input_report(const transport_usbmon_hdr *u)
{
    return u->xfer == TRANSPORT_USBMON_INTR && u->type == 'C' && (u->endpoint & 0x80) &&
           u->status == 0 && u->data_len > 0;
}

/* GET_REPORT(feature NN): bmRequestType 0xa1, bRequest 0x01, wValue 0x03NN. */
static int is_get_feature_setup(const transport_usbmon_hdr *u, uint8_t *id)
{
    if (u->xfer != TRANSPORT_USBMON_CTRL || u->type != 'S' || u->flag_setup != 0)
        return 0;
    if (u->setup[0] != 0xa1 || u->setup[1] != 0x01 || u->setup[3] != 0x03)
        return 0;
    *id = u->setup[2];
    return 1;
}

static int matches_device(const pcap_replay *r, const transport_usbmon_hdr *u)
{
    return u->devnum == r->want_dev && (r->want_bus == 0 || u->busnum == r->want_bus);
}

static hmd_result track_control(pcap_replay *r, const transport_usbmon_hdr *u, int64_t arrival)
{
    uint8_t id;
    if (is_get_feature_setup(u, &id)) {
        pending_urb *slot = NULL;
        for (unsigned i = 0; i < PENDING_MAX && !slot; i++)
            if (r->pending[i].used && r->pending[i].urb_id == u->urb_id)
                slot = &r->pending[i];
        for (unsigned i = 0; i < PENDING_MAX && !slot; i++)
            if (!r->pending[i].used)
                slot = &r->pending[i];
        if (!slot) /* completions went missing: forget the oldest */
            slot = &r->pending[r->pending_next++ % PENDING_MAX];
        *slot = (pending_urb){.urb_id = u->urb_id, .report_id = id, .used = 1};
        return HMD_SUCCESS;
    }
    if (u->xfer != TRANSPORT_USBMON_CTRL || u->type == 'S')
        return HMD_SUCCESS;
    for (unsigned i = 0; i < PENDING_MAX; i++) {
        pending_urb *p = &r->pending[i];
        if (!p->used || p->urb_id != u->urb_id)
            continue;
        p->used = 0;
        /* A stalled request (status -EPIPE) is no reply: the device said no. */
        if (u->type == 'C' && u->status == 0 && u->data_len > 0 &&
            transport_replay_queue_push(&r->feat[p->report_id], u->data, u->data_len, arrival,
                                        r->pos))
            return HMD_ERROR_OUT_OF_MEMORY;
        return HMD_SUCCESS;
    }
    return HMD_SUCCESS; /* a completion without its submission: nothing to pair */
}

static size_t queue_cost(const transport_replay_queue *q)
{
    return transport_replay_queue_bytes(q) + (q->count - q->head) * sizeof(transport_replay_entry);
}

/* Consumes one record of the capture. Inputs go to the input queue, feature
 * replies to their id's queue (once per record, even when re-read). */
static hmd_result fill_one(pcap_replay *r, int readahead)
{
    transport_usbmon_hdr u;
    int64_t ts;
    hmd_result res = HMD_SUCCESS;
    int rc = next_record(r, &u, &ts, &res, r->stream_error);
    if (rc <= 0) {
        r->stream_status = res;
        return res;
    }
    if (!matches_device(r, &u))
        return HMD_SUCCESS;
    if (!r->base.usb_bus)
        r->base.usb_bus = u.busnum;
    int64_t arrival = transport_replay_arrival_ns(r->base_ns, ts, r->first_ns);
    if (is_input_report(&u)) {
        if (r->resume_record == 0 && (!readahead || queue_cost(&r->input) < r->readahead_max)) {
            if (transport_replay_queue_push(&r->input, u.data, u.data_len, arrival, r->pos))
                goto oom;
        } else if (r->resume_record == 0) {
            r->resume_record = r->pos;
        }
    }
    if (r->pos > r->feat_hwm) {
        r->feat_hwm = r->pos;
        if (track_control(r, &u, arrival))
            goto oom;
    }
    return HMD_SUCCESS;
oom:
    snprintf(r->stream_error, sizeof r->stream_error, "%s: record %llu: out of memory", r->base.name,
             (unsigned long long)r->pos);
    r->stream_status = HMD_ERROR_OUT_OF_MEMORY;
    return HMD_ERROR_OUT_OF_MEMORY;
}

/* After a read-ahead that dropped inputs: reopen and stop just before the
 * first dropped one. Replies up to feat_hwm are already queued, so the
 * re-read only looks at inputs until it passes that point. */
static hmd_result resume(pcap_replay *r)
{
    pcap_close(r->pcap);
    r->pcap = NULL;
    hmd_result res = open_pcap(r, r->stream_error);
    if (res) {
        r->stream_status = res;
        return res;
    }
    while (r->pos + 1 < r->resume_record) {
        struct pcap_pkthdr *h;
        const u_char *d;
        if (pcap_next_ex(r->pcap, &h, &d) != 1) {
            snprintf(r->stream_error, sizeof r->stream_error,
                     "%s: record %llu: the capture changed while it was replayed", r->base.name,
                     (unsigned long long)(r->pos + 1));
            return r->stream_status = HMD_ERROR_IO;
        }
        r->pos++;
    }
    r->resume_record = 0;
    return HMD_SUCCESS;
}

static hmd_result pcap_read_input(transport *t, int timeout_ms, uint8_t *buf, size_t cap,
                                  size_t *len_out, int64_t *arrival_ns)
{
    pcap_replay *r = (pcap_replay *)t;
    if (r->bad_reported < r->bad_records) {
        /* Each skipped record is one bad report to the layer above. */
        r->bad_reported++;
        snprintf(t->error, sizeof t->error, "%s", r->bad_note);
        return HMD_ERROR_BAD_LINE;
    }
    while (transport_replay_queue_empty(&r->input)) {
        if (r->resume_record) {
            if (resume(r))
                break;
            continue;
        }
        if (r->stream_status != HMD_SUCCESS)
            break;
        fill_one(r, 0);
    }
    const uint8_t *data;
    const transport_replay_entry *e = transport_replay_queue_front(&r->input, &data);
    /* Re-reads after a capped read-ahead show the furthest point reached. */
    if (r->gz.progress > t->progress)
        t->progress = r->gz.progress;
    if (!e) {
        if (r->stream_status == HMD_END_OF_STREAM)
            t->progress = 1.0;
        if (r->stream_status < 0) {
            snprintf(t->error, sizeof t->error, "%s", r->stream_error);
            t->record = r->pos + 1;
        }
        return r->stream_status;
    }
    transport_replay_entry paced = *e;
    hmd_result res = transport_replay_pace(t, r->pacing, &paced.arrival_ns, timeout_ms);
    if (res != HMD_SUCCESS)
        return res;
    res = transport_replay_deliver(t, &paced, data, buf, cap, len_out, arrival_ns);
    transport_replay_queue_pop(&r->input);
    return res;
}

static hmd_result pcap_get_feature(transport *t, uint8_t id, uint8_t *buf, size_t cap,
                                   size_t *len_out)
{
    pcap_replay *r = (pcap_replay *)t;
    transport_replay_queue *q = &r->feat[id];
    while (transport_replay_queue_empty(q) && !r->features_complete) {
        if (r->stream_status != HMD_SUCCESS) {
            /* The end of the capture, or an error that read_input will
             * report in its turn, after the inputs before it. */
            r->features_complete = 1;
            break;
        }
        fill_one(r, 1);
    }
    const uint8_t *data;
    const transport_replay_entry *e = transport_replay_queue_front(q, &data);
    if (!e) {
        snprintf(t->error, sizeof t->error,
                 "%s: no %sreply to GET_FEATURE 0x%02x from bus %d device %d in the capture",
                 r->base.name, r->served[id] ? "further " : "", id, t->usb_bus, t->usb_devnum);
        return HMD_ERROR_UNSUPPORTED;
    }
    hmd_result res = transport_replay_deliver(t, e, data, buf, cap, len_out, NULL);
    transport_replay_queue_pop(q);
    r->served[id] = 1;
    return res;
}

static hmd_result pcap_send_feature(transport *t, const uint8_t *buf, size_t len)
{
    (void)t, (void)buf, (void)len;
    return HMD_SUCCESS; /* the capture already holds the device's answers */
}

static void pcap_replay_free(pcap_replay *r)
{
    if (r->pcap)
        pcap_close(r->pcap);
    transport_replay_queue_free(&r->input);
    for (int i = 0; i < 256; i++)
        transport_replay_queue_free(&r->feat[i]);
    free(r->path);
    free(r);
}

static void pcap_close_transport(transport *t) { pcap_replay_free((pcap_replay *)t); }

static const transport_ops pcap_ops = {
    .read_input = pcap_read_input,
    .get_feature = pcap_get_feature,
    .send_feature = pcap_send_feature,
    .close = pcap_close_transport,
};

void transport_replay_pcap_set_readahead_max(transport *t, size_t bytes)
{
    if (t && t->ops == &pcap_ops)
        ((pcap_replay *)t)->readahead_max = bytes;
}

/* PATH.usbdevs: `vid pid bus devnum codename` lines. With want_dev given,
 * only fills in its vid:pid; otherwise picks the first sensors device. */
static int read_sidecar(pcap_replay *r)
{
    if (r->data)
        return 0; /* a buffer has no file beside it */
    size_t n = strlen(r->path) + sizeof ".usbdevs";
    char *name = malloc(n);
    if (!name)
        return 0;
    snprintf(name, n, "%s.usbdevs", r->path);
    FILE *f = fopen(name, "r");
    free(name);
    if (!f)
        return 0;
    char line[256];
    int found = 0;
    while (!found && fgets(line, sizeof line, f)) {
        int vid, pid, bus, dev;
        if (sscanf(line, "%d %d %d %d", &vid, &pid, &bus, &dev) != 4 || vid < 0 ||
            vid > 0xffff || pid < 0 || pid > 0xffff)
            continue;
        const transport_usb_id *id = transport_usb_id_find((uint16_t)vid, (uint16_t)pid);
        if (r->want_dev) {
            if (dev != r->want_dev || (r->want_bus && bus != r->want_bus))
                continue;
        } else if (!id || id->role != TRANSPORT_ROLE_SENSORS) {
            continue;
        } else {
            r->want_bus = bus;
            r->want_dev = dev;
        }
        r->base.usb_vid = (uint16_t)vid;
        r->base.usb_pid = (uint16_t)pid;
        found = 1;
    }
    fclose(f);
    return found;
}

/* No sidecar, no bus:dev given: the headset is the device that both streams
 * 52-byte IMU reports and reads its config. Watchman dongles read a config
 * too, but send 0x23/0x24 reports. */
static hmd_result choose_by_traffic(pcap_replay *r, char *err)
{
    enum { KEYS = 64 };
    struct seen_dev { int bus, dev; uint8_t imu, cfg; } seen[KEYS];
    size_t nseen = 0;
    transport_usbmon_hdr u;
    int64_t ts;
    hmd_result res = HMD_SUCCESS;
    int rc;
    while (r->pos < SCAN_RECORDS_MAX && (rc = next_record(r, &u, &ts, &res, err)) > 0) {
        uint8_t id = 0;
        int imu = is_input_report(&u) && u.data_len == 52 && u.data[0] == 0x20;
        int cfg = is_get_feature_setup(&u, &id) && id == 0x10;
        if (!imu && !cfg)
            continue;
        size_t k = 0;
        while (k < nseen && (seen[k].bus != u.busnum || seen[k].dev != u.devnum))
            k++;
        if (k == nseen) {
            if (nseen == KEYS)
                continue;
            seen[nseen++] = (struct seen_dev){.bus = u.busnum, .dev = u.devnum};
        }
        seen[k].imu |= imu;
        seen[k].cfg |= cfg;
        if (seen[k].imu && seen[k].cfg) {
            r->want_bus = seen[k].bus;
            r->want_dev = seen[k].dev;
            break;
        }
    }
    if (res < 0 && !r->want_dev)
        return res;
    pcap_close(r->pcap);
    r->pcap = NULL;
    if (!r->want_dev) {
        snprintf(err, TRANSPORT_ERROR_MAX,
                 "%s: no headset found (no device sent IMU report 0x20 and a config read)",
                 r->base.name);
        return HMD_ERROR_NO_HEADSET;
    }
    return open_pcap(r, err);
}

hmd_result transport_replay_pcap_open(const transport_open_info *info, transport **out, char *err)
{
    pcap_replay *r = calloc(1, sizeof *r);
    if (!r || !(r->path = strdup(info->path))) {
        free(r);
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: out of memory", info->path);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    r->base.ops = &pcap_ops;
    char shown[TRANSPORT_PATH_SHOWN + 1];
    transport_replay_shown_path(info->path, shown);
    snprintf(r->base.name, sizeof r->base.name, "%s", shown);
    r->data = info->data;
    r->size = info->size;
    r->pacing = info->pacing;
    r->readahead_max = READAHEAD_MAX_DEFAULT;
    r->want_bus = info->usb_devnum ? info->usb_bus : 0;
    r->want_dev = info->usb_devnum;
    hmd_result res = open_pcap(r, err);
    if (!res) {
        int sidecar = read_sidecar(r);
        if (!r->want_dev && !sidecar)
            res = choose_by_traffic(r, err);
    }
    if (res) {
        pcap_replay_free(r);
        return res;
    }
    r->base.usb_bus = r->want_bus;
    r->base.usb_devnum = r->want_dev;
    r->have_first = 0;
    r->base_ns = transport_replay_now_ns();
    *out = &r->base;
    return HMD_SUCCESS;
}
