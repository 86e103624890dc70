/*
 * Replay of libsurvive recordings (.rec, .rec.gz): text lines
 * `<seconds> <device> <op> ...`. The layer above speaks HID, so this backend
 * turns the headset's lines back into what the device would have sent: `i`
 * samples into 52-byte 0x20 reports (with the ring of the last three
 * samples), and its CONFIG JSON into the 0x10/0x11 feature replies of a
 * config read (the JSON zlib-compressed, in 62-byte chunks). Its light lines
 * (W raw LH2 hit, B libsurvive's angle, Y sync) become one
 * TRANSPORT_REPORT_REC_LIGHT report each (transport.h); a field that is not
 * a number, not finite or out of its range skips the line with
 * HMD_ERROR_BAD_LINE and its line number, like a broken `i` line.
 */
#include <errno.h>
#include <json-c/json.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "transport/replay_internal.h"

#define CONFIG_COMPRESSED_MAX (16 * 1024) /* PROTOCOL.md section 3 */
#define FALLBACK_MAX 16
#define IMU_REPORT_LEN 52
#define FEATURE_LEN 64
#define CHUNK_PAYLOAD 62
/* No real line is longer than a CONFIG line: at most 64 KiB of JSON
 * (PROTOCOL.md section 3) after its time, device and op. A longer line is
 * refused before it costs more memory than that. */
#define REC_LINE_MAX (64 * 1024 + 1024)

typedef struct imu_sample {
    int16_t acc[3], gyro[3];
    uint32_t ticks;
    uint8_t seq;
} imu_sample;

typedef struct rec_replay {
    transport base;
    char *path;
    hmd_pacing pacing;
    transport_replay_src *src;
    char *line;
    size_t line_cap;
    uint64_t lineno;
    char device[64];
    int have_first;
    double first_s;
    int64_t base_ns;
    uint8_t *zconfig;           /* the CONFIG JSON, compressed as the device holds it */
    size_t zconfig_len, chunk_off;
    int config_done;            /* the len 0 chunk was served */
    imu_sample ring[3];         /* newest first */
    int nring;
    int have_report;            /* report waits for its pacing time */
    uint8_t report[IMU_REPORT_LEN]; /* also holds a light report (shorter) */
    size_t report_len;
    int64_t report_arrival_ns;
    uint64_t report_line;
    uint64_t bad_lines;
    int line_cut;               /* the line last read ended the file without an end of line */
    int have_last_i;
    double last_i_s;            /* time of the headset's newest 'i' line */
    uint64_t last_i_line;
    hmd_result read_error;      /* why read_line last failed */
} rec_replay;

/* One line of up to REC_LINE_MAX bytes, without its end of line. 1, 0 at
 * end, -1 on error. r->line_cut says the file ended inside the line. */
static int read_line(rec_replay *r, char *err)
{
    size_t n = 0;
    r->line_cut = 0;
    for (;;) {
        if (n >= REC_LINE_MAX) {
            snprintf(err, TRANSPORT_ERROR_MAX,
                     "%s: line %llu is longer than %d bytes (no .rec line is: the longest, a "
                     "CONFIG, holds at most 64 KiB of JSON)",
                     r->path, (unsigned long long)(r->lineno + 1), REC_LINE_MAX);
            r->read_error = HMD_ERROR_RECORD_TOO_LONG;
            return -1;
        }
        if (r->line_cap - n < 2) {
            size_t cap = r->line_cap ? r->line_cap * 2 : 4096;
            if (cap > REC_LINE_MAX + 2)
                cap = REC_LINE_MAX + 2;
            char *p = realloc(r->line, cap);
            if (!p) {
                snprintf(err, TRANSPORT_ERROR_MAX, "%s: line %llu: out of memory", r->path,
                         (unsigned long long)(r->lineno + 1));
                r->read_error = HMD_ERROR_OUT_OF_MEMORY;
                return -1;
            }
            r->line = p;
            r->line_cap = cap;
        }
        if (!transport_replay_src_gets(r->src, r->line + n, (int)(r->line_cap - n > INT32_MAX ? INT32_MAX
                                                                            : r->line_cap - n))) {
            int zerr = 0;
            const char *msg = transport_replay_src_error(r->src, &zerr);
            if (zerr != Z_OK && zerr != Z_STREAM_END) {
                /* Z_BUF_ERROR: the gzip stream was cut short. */
                snprintf(err, TRANSPORT_ERROR_MAX, "%s: line %llu: %s (%s)", r->path,
                         (unsigned long long)(r->lineno + 1),
                         zerr == Z_BUF_ERROR ? "compressed data ends early" : "read failed",
                         zerr == Z_ERRNO ? strerror(errno) : msg);
                r->read_error = zerr == Z_BUF_ERROR ? HMD_ERROR_TRUNCATED : HMD_ERROR_IO;
                return -1;
            }
            if (n == 0)
                return 0;
            r->line_cut = 1; /* last line without a newline */
            break;
        }
        n += strlen(r->line + n);
        if (n && r->line[n - 1] == '\n')
            break;
    }
    r->lineno++;
    while (n && (r->line[n - 1] == '\n' || r->line[n - 1] == '\r'))
        r->line[--n] = '\0';
    return 1;
}

static const char *ws = " \t\r";

enum { REC_HEAD_OK = 0, REC_HEAD_BLANK = 1, REC_HEAD_SHORT = 2, REC_HEAD_BAD_TIME = 3 };

/* Splits `<seconds> <device> <op>` off a line; *rest is what follows. The
 * time token is kept in *time_text for messages. */
static int split_head(char *line, double *seconds, char **device, char **op, char **rest,
                      const char **time_text)
{
    char *save = NULL, *sec = strtok_r(line, ws, &save);
    if (!sec)
        return REC_HEAD_BLANK;
    *time_text = sec;
    *device = strtok_r(NULL, ws, &save);
    *op = *device ? strtok_r(NULL, ws, &save) : NULL;
    if (!*device || !*op)
        return REC_HEAD_SHORT;
    *rest = save ? save : (char *)"";
    char *end;
    *seconds = strtod(sec, &end);
    return *end == '\0' && isfinite(*seconds) ? REC_HEAD_OK : REC_HEAD_BAD_TIME;
}

static int json_string_is(json_object *o, const char *key, const char *want)
{
    json_object *v;
    return json_object_object_get_ex(o, key, &v) && json_object_is_type(v, json_type_string) &&
           !strcmp(json_object_get_string(v), want);
}

static uint16_t json_u16(json_object *o, const char *key)
{
    json_object *v;
    if (!json_object_object_get_ex(o, key, &v) || !json_object_is_type(v, json_type_int))
        return 0;
    int64_t x = json_object_get_int64(v);
    return x >= 0 && x <= 0xffff ? (uint16_t)x : 0;
}

/* What the transport needs from a CONFIG, read in its one parse: whether it
 * is the headset's and its USB ids (0 when the JSON does not name them). */
typedef struct rec_config_info {
    int hmd;
    uint16_t vid, pid;
} rec_config_info;

static rec_config_info rec_config_scan(const char *json)
{
    rec_config_info ci = {0};
    json_object *o = json_tokener_parse(json);
    if (o) {
        ci.hmd = json_string_is(o, "device_class", "hmd");
        ci.vid = json_u16(o, "device_vid");
        ci.pid = json_u16(o, "device_pid");
        json_object_put(o);
    }
    return ci;
}

/* Takes the device's config: compressed as the headset stores it, and the
 * USB ids its scan found. */
static hmd_result take_config(rec_replay *r, const char *device, const char *json,
                              rec_config_info ci, char *err)
{
    size_t jlen = strlen(json);
    uLongf zlen = compressBound(jlen);
    uint8_t *z = malloc(zlen);
    if (!z) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: out of memory", r->path);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    if (compress2(z, &zlen, (const Bytef *)json, jlen, Z_BEST_COMPRESSION) != Z_OK ||
        zlen > CONFIG_COMPRESSED_MAX) {
        snprintf(err, TRANSPORT_ERROR_MAX,
                 "%s: the CONFIG of %s compresses to %lu bytes, more than a headset holds (%d)",
                 r->path, device, (unsigned long)zlen, CONFIG_COMPRESSED_MAX);
        free(z);
        return HMD_ERROR_CONFIG_INVALID;
    }
    free(r->zconfig);
    r->zconfig = z;
    r->zconfig_len = zlen;
    snprintf(r->device, sizeof r->device, "%s", device);
    r->base.usb_vid = ci.vid;
    r->base.usb_pid = ci.pid;
    return HMD_SUCCESS;
}

/* The headset is the device whose CONFIG says device_class "hmd"; failing
 * that, the first device with both a CONFIG and IMU lines. */
static hmd_result choose_device(rec_replay *r, char *err)
{
    struct { char device[64]; char *json; rec_config_info ci; } cand[FALLBACK_MAX];
    char imu_dev[FALLBACK_MAX][64]; /* devices with `i` lines, CONFIG before or after */
    int ncand = 0, nimu = 0, rc;
    hmd_result res = HMD_ERROR_NO_HEADSET;
    while ((rc = read_line(r, err)) > 0) {
        double s;
        char *device, *op, *rest;
        const char *tt;
        if (split_head(r->line, &s, &device, &op, &rest, &tt) != REC_HEAD_OK)
            continue; /* counted and located when the samples are read */
        if (!strcmp(op, "i")) {
            int k = 0;
            while (k < nimu && strcmp(imu_dev[k], device))
                k++;
            if (k == nimu && nimu < FALLBACK_MAX)
                snprintf(imu_dev[nimu++], sizeof imu_dev[0], "%s", device);
            continue;
        }
        if (strcmp(op, "CONFIG"))
            continue;
        rest += strspn(rest, ws);
        for (size_t k = strlen(rest); k && strchr(ws, rest[k - 1]); k--)
            rest[k - 1] = '\0';
        rec_config_info ci = rec_config_scan(rest);
        if (ci.hmd) {
            res = take_config(r, device, rest, ci, err);
            break;
        }
        if (ncand < FALLBACK_MAX && (cand[ncand].json = strdup(rest))) {
            snprintf(cand[ncand].device, sizeof cand[ncand].device, "%s", device);
            cand[ncand].ci = ci;
            ncand++;
        }
    }
    if (rc < 0)
        res = r->read_error;
    for (int k = 0; k < ncand && res == HMD_ERROR_NO_HEADSET; k++)
        for (int m = 0; m < nimu && res == HMD_ERROR_NO_HEADSET; m++)
            if (!strcmp(cand[k].device, imu_dev[m]))
                res = take_config(r, cand[k].device, cand[k].json, cand[k].ci, err);
    for (int k = 0; k < ncand; k++)
        free(cand[k].json);
    if (res == HMD_ERROR_NO_HEADSET)
        snprintf(err, TRANSPORT_ERROR_MAX,
                 "%s: no headset found (no CONFIG with \"device_class\" : \"hmd\", nor a device "
                 "with both CONFIG and 'i' lines)",
                 r->path);
    return res;
}

static int16_t clamp16(double v)
{
    if (!(v == v))
        return 0;
    if (v >= 32767.0)
        return 32767;
    if (v <= -32768.0)
        return -32768;
    return (int16_t)lrint(v);
}

static void put_le(uint8_t *p, uint32_t v, int n)
{
    for (int i = 0; i < n; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

/* The device's report: newest sample in slot 0, the two before it after. At
 * the start, missing older slots repeat the newest (a decoder drops repeats). */
static void build_report(rec_replay *r)
{
    r->report[0] = 0x20;
    for (int slot = 0; slot < 3; slot++) {
        const imu_sample *s = &r->ring[slot < r->nring ? slot : 0];
        uint8_t *p = r->report + 1 + 17 * slot;
        for (int a = 0; a < 3; a++) {
            put_le(p + 2 * a, (uint16_t)s->acc[a], 2);
            put_le(p + 6 + 2 * a, (uint16_t)s->gyro[a], 2);
        }
        put_le(p + 12, s->ticks, 4);
        p[16] = s->seq;
    }
}

/* `i <mask> <ticks> ax ay az gx gy gz mx my mz <seq>`: 12 numbers. Returns
 * how many parsed; *bad is the token that stopped it (NULL: the line ended). */
static int parse_imu(char *rest, imu_sample *s, const char **bad)
{
    double v[12];
    int n = 0;
    char *save = NULL;
    *bad = NULL;
    for (char *tok = strtok_r(rest, ws, &save); tok && n < 12; tok = strtok_r(NULL, ws, &save)) {
        char *end;
        v[n] = strtod(tok, &end);
        if (*end || !isfinite(v[n])) {
            *bad = tok;
            break;
        }
        n++;
    }
    if (n < 12)
        return n;
    for (int a = 0; a < 3; a++) {
        s->acc[a] = clamp16(v[2 + a]);
        s->gyro[a] = clamp16(v[5 + a]);
    }
    s->ticks = (uint32_t)(uint64_t)fmod(fabs(v[1]), 4294967296.0);
    /* fmod first: a cast of a double beyond int64 is undefined. */
    s->seq = (uint8_t)(int64_t)fmod(v[11], 256.0);
    return 12;
}

/* The names of a light line's fields, for the messages (W, B, Y). */
static const char *const light_fields[3][5] = {
    {"channel", "sensor", "ticks", "flag", NULL},          /* W */
    {"channel", "sensor", "ticks", "plane", "angle"},      /* B */
    {"channel", "ticks", "ootx", "gen", NULL},             /* Y */
};

/* `W ch sensor ticks flag`, `B ch sensor ticks plane angle`,
 * `Y ch ticks ootx gen`. 0, or -1 with the reason in why. */
static int parse_light(char op, char *rest, uint8_t *report, char *why, size_t why_len)
{
    int kind = op == 'W' ? 0 : op == 'B' ? 1 : 2, want = kind == 1 ? 5 : 4;
    double v[5];
    int n = 0;
    char *save = NULL;
    for (char *tok = strtok_r(rest, ws, &save); tok && n < want; tok = strtok_r(NULL, ws, &save)) {
        char *end;
        v[n] = strtod(tok, &end);
        const char *name = light_fields[kind][n];
        int ticks = !strcmp(name, "ticks"), angle = !strcmp(name, "angle");
        double max = ticks ? 4294967295.0 : 255.0;
        if (*end || !isfinite(v[n])) {
            snprintf(why, why_len, "'%c' %s field '%.32s' is not a finite number", op, name, tok);
            return -1;
        }
        if (!angle && (v[n] < 0 || v[n] > max || v[n] != floor(v[n]))) {
            snprintf(why, why_len, "'%c' %s field %.32s is not an integer in 0..%.0f", op, name,
                     tok, max);
            return -1;
        }
        n++;
    }
    if (n < want) {
        snprintf(why, why_len, "'%c' has %d of %d fields", op, n, want);
        return -1;
    }
    memset(report, 0, TRANSPORT_REPORT_REC_LIGHT_LEN);
    report[0] = TRANSPORT_REPORT_REC_LIGHT;
    report[1] = (uint8_t)op;
    report[2] = (uint8_t)v[0];
    if (kind == 2) {
        put_le(report + 4, (uint32_t)v[1], 4);
        report[8] = (uint8_t)v[2];
        report[9] = (uint8_t)v[3];
    } else {
        report[3] = (uint8_t)v[1];
        put_le(report + 4, (uint32_t)v[2], 4);
        report[8] = (uint8_t)v[3];
    }
    if (kind == 1) {
        uint64_t bits;
        memcpy(&bits, &v[4], sizeof bits);
        put_le(report + 12, (uint32_t)bits, 4);
        put_le(report + 16, (uint32_t)(bits >> 32), 4);
    }
    return 0;
}

/* Reads to the next IMU or light line of the headset and builds its report. */
static hmd_result next_report(rec_replay *r)
{
    for (;;) {
        int rc = read_line(r, r->base.error);
        if (rc < 0) {
            r->base.record = r->lineno + 1;
            return r->read_error;
        }
        if (rc == 0) {
            r->base.progress = 1.0;
            return HMD_END_OF_STREAM;
        }
        if ((r->lineno & 1023) == 0)
            r->base.progress = transport_replay_src_progress(r->src);
        if (r->line_cut) {
            /* As the pcap reader does with a cut record: what came before
             * is delivered, then the stream ends with the reason. */
            r->base.record = r->lineno;
            snprintf(r->base.error, sizeof r->base.error,
                     "%s: line %llu is truncated: the file ends inside it (no end of line)",
                     r->path, (unsigned long long)r->lineno);
            return HMD_ERROR_TRUNCATED;
        }
        double s = 0;
        char *device = NULL, *op = NULL, *rest = NULL;
        const char *tt = "";
        int head = split_head(r->line, &s, &device, &op, &rest, &tt);
        if (head == REC_HEAD_BLANK)
            continue;
        if (head != REC_HEAD_OK) {
            /* Skipped, counted, and said with the line: a broken line is
             * either a corrupt file or a sample lost without a trace. */
            r->bad_lines++;
            r->base.record = r->lineno;
            if (head == REC_HEAD_SHORT)
                snprintf(r->base.error, sizeof r->base.error,
                         "%s: line %llu has no <time> <device> <op> head", r->path,
                         (unsigned long long)r->lineno);
            else
                snprintf(r->base.error, sizeof r->base.error,
                         "%s: line %llu: time '%.40s' is not a finite number of seconds", r->path,
                         (unsigned long long)r->lineno, tt);
            return HMD_ERROR_BAD_LINE;
        }
        if (!r->have_first) {
            r->first_s = s;
            r->have_first = 1;
        }
        if (strcmp(device, r->device))
            continue;
        int light = !strcmp(op, "W") || !strcmp(op, "B") || !strcmp(op, "Y");
        if (!light && strcmp(op, "i"))
            continue;
        if (light) {
            char why[128];
            if (parse_light(op[0], rest, r->report, why, sizeof why)) {
                r->bad_lines++;
                r->base.record = r->lineno;
                snprintf(r->base.error, sizeof r->base.error, "%s: line %llu: %s", r->path,
                         (unsigned long long)r->lineno, why);
                return HMD_ERROR_BAD_LINE;
            }
            r->report_len = TRANSPORT_REPORT_REC_LIGHT_LEN;
        } else {
            if (r->have_last_i && s < r->last_i_s) {
                r->bad_lines++;
                r->base.record = r->lineno;
                snprintf(r->base.error, sizeof r->base.error,
                         "%s: line %llu: time %.6f s goes back from %.6f s (line %llu): skipped",
                         r->path, (unsigned long long)r->lineno, s, r->last_i_s,
                         (unsigned long long)r->last_i_line);
                return HMD_ERROR_BAD_LINE;
            }
            imu_sample smp;
            const char *bad;
            int n = parse_imu(rest, &smp, &bad);
            if (n < 12) {
                /* Skipped, counted, and said once: losing a sample silently
                 * would look like a device gap. */
                r->bad_lines++;
                r->base.record = r->lineno;
                if (bad)
                    snprintf(r->base.error, sizeof r->base.error,
                             "%s: line %llu: 'i' field %d of 12 ('%.40s') is not a finite number",
                             r->path, (unsigned long long)r->lineno, n + 1, bad);
                else
                    snprintf(r->base.error, sizeof r->base.error,
                             "%s: line %llu: 'i' has %d of 12 fields", r->path,
                             (unsigned long long)r->lineno, n);
                return HMD_ERROR_BAD_LINE;
            }
            r->have_last_i = 1;
            r->last_i_s = s;
            r->last_i_line = r->lineno;
            memmove(&r->ring[1], &r->ring[0], 2 * sizeof r->ring[0]);
            r->ring[0] = smp;
            if (r->nring < 3)
                r->nring++;
            build_report(r);
            r->report_len = IMU_REPORT_LEN;
        }
        r->report_arrival_ns = transport_replay_arrival_ns(
            r->base_ns, transport_replay_seconds_to_ns(s - r->first_s), 0);
        r->report_line = r->lineno;
        r->have_report = 1;
        return HMD_SUCCESS;
    }
}

static hmd_result rec_read_input(transport *t, int timeout_ms, uint8_t *buf, size_t cap,
                                 size_t *len_out, int64_t *arrival_ns)
{
    rec_replay *r = (rec_replay *)t;
    if (!r->have_report) {
        hmd_result res = next_report(r);
        if (res != HMD_SUCCESS)
            return res;
    }
    int64_t paced_ns = r->report_arrival_ns;
    hmd_result res = transport_replay_pace(t, r->pacing, &paced_ns, timeout_ms);
    if (res != HMD_SUCCESS)
        return res;
    transport_replay_entry e = {.arrival_ns = paced_ns, .record = r->report_line,
                      .len = r->report_len};
    r->have_report = 0;
    return transport_replay_deliver(t, &e, r->report, buf, cap, len_out, arrival_ns);
}

static hmd_result rec_get_feature(transport *t, uint8_t id, uint8_t *buf, size_t cap,
                                  size_t *len_out)
{
    rec_replay *r = (rec_replay *)t;
    if (id != 0x10 && id != 0x11) {
        snprintf(t->error, sizeof t->error,
                 "%s: a libsurvive recording holds no feature report 0x%02x", r->path, id);
        return HMD_ERROR_UNSUPPORTED;
    }
    if (cap < FEATURE_LEN) {
        snprintf(t->error, sizeof t->error, "%s: feature report 0x%02x needs %d bytes, got %zu",
                 r->path, id, FEATURE_LEN, cap);
        return HMD_ERROR_SIZE_INSUFFICIENT;
    }
    memset(buf, 0, FEATURE_LEN);
    buf[0] = id;
    if (id == 0x10) {
        /* Starts a config read, as on the device. */
        r->chunk_off = 0;
        r->config_done = 0;
    } else if (r->config_done) {
        snprintf(t->error, sizeof t->error,
                 "%s: config read already finished (send 0x10 to start another)", r->path);
        return HMD_ERROR_UNSUPPORTED;
    } else {
        size_t n = r->zconfig_len - r->chunk_off;
        if (n > CHUNK_PAYLOAD)
            n = CHUNK_PAYLOAD;
        buf[1] = (uint8_t)n;
        memcpy(buf + 2, r->zconfig + r->chunk_off, n);
        r->chunk_off += n;
        r->config_done = n == 0;
    }
    *len_out = FEATURE_LEN;
    return HMD_SUCCESS;
}

static hmd_result rec_send_feature(transport *t, const uint8_t *buf, size_t len)
{
    (void)t, (void)buf, (void)len;
    return HMD_SUCCESS;
}

static void rec_free(rec_replay *r)
{
    transport_replay_src_close(r->src);
    free(r->zconfig);
    free(r->line);
    free(r->path);
    free(r);
}

static void rec_close(transport *t) { rec_free((rec_replay *)t); }

static const transport_ops rec_ops = {
    .read_input = rec_read_input,
    .get_feature = rec_get_feature,
    .send_feature = rec_send_feature,
    .close = rec_close,
};

hmd_result transport_replay_rec_open(const transport_open_info *info, transport **out, char *err)
{
    rec_replay *r = calloc(1, sizeof *r);
    /* r->path is the path as messages show it; the file opens by info->path. */
    char shown[TRANSPORT_PATH_SHOWN + 1];
    transport_replay_shown_path(info->path, shown);
    if (!r || !(r->path = strdup(shown))) {
        free(r);
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: out of memory", shown);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    r->base.ops = &rec_ops;
    snprintf(r->base.name, sizeof r->base.name, "%s", shown);
    r->pacing = info->pacing;
    r->src = transport_replay_src_open(info->path, info->data, info->size, err);
    if (!r->src) {
        rec_free(r);
        return HMD_ERROR_IO;
    }
    hmd_result res = choose_device(r, err);
    if (res == HMD_SUCCESS && transport_replay_src_rewind(r->src) != 0) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: cannot rewind", shown);
        res = HMD_ERROR_IO;
    }
    if (res) {
        rec_free(r);
        return res;
    }
    r->lineno = 0;
    r->base_ns = transport_replay_now_ns();
    *out = &r->base;
    return HMD_SUCCESS;
}
