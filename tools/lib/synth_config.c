#include "synth_config.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "le.h"

static const double k_pi = 3.14159265358979323846;

void synth_config_calibration(synth_calibration *c)
{
    static const double acc_bias[3] = {0.04207, 0.03442, -0.08301};
    static const double acc_scale[3] = {1.001, 0.999, 0.9986};
    static const double gyro_bias[3] = {0.006062, -0.02049, -0.009264};
    for (int i = 0; i < 3; i++) {
        c->acc_bias[i] = acc_bias[i];
        c->acc_scale[i] = acc_scale[i];
        c->gyro_bias[i] = gyro_bias[i];
        c->gyro_scale[i] = 1.0;
    }
    c->acc_range_m_s2 = 4.0 * 9.80665;
    c->gyro_range_rad_s = 500.0 * k_pi / 180.0;
}

void synth_config_edid(uint8_t e[SYNTH_EDID_LEN])
{
    memset(e, 0, SYNTH_EDID_LEN);
    static const uint8_t header[8] = {0x00, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x00};
    memcpy(e, header, 8);
    /* Manufacturer "HVR" (HTC Vive), 5-bit letters packed big-endian. */
    uint16_t mfg = (uint16_t)((('H' - '@') << 10) | (('V' - '@') << 5) | ('R' - '@'));
    e[8] = (uint8_t)(mfg >> 8);
    e[9] = (uint8_t)mfg;
    le_put16(e + 10, 0xaa01);        /* product code */
    le_put32(e + 12, 0x53594e54);    /* serial "SYNT" */
    e[16] = 1;                       /* week */
    e[17] = 2016 - 1990;             /* year */
    e[18] = 1;                       /* EDID 1.3 */
    e[19] = 3;
    e[20] = 0x80;                    /* digital input */
    e[21] = 0;                       /* size unknown: a headset, not a monitor */
    e[22] = 0;
    e[23] = 120;                     /* gamma 2.2 */
    e[24] = 0x0a;                    /* RGB, preferred timing is DTD 1 */
    for (int i = 38; i < 54; i++) e[i] = 0x01; /* no standard timings */

    /* Detailed timing 1: the panel mode. Fields split into low 8 bits and
     * high nibbles as EDID 1.3 §3.10.2 packs them. */
    uint8_t *d = e + 54;
    const unsigned h_active = 2160, h_blank = 106, v_active = 1200, v_blank = 264;
    const unsigned h_front = 48, h_sync = 32, v_front = 3, v_sync = 10;
    le_put16(d, (uint16_t)(SYNTH_PIXEL_CLOCK_HZ / 10000.0)); /* 10 kHz units */
    d[2] = (uint8_t)h_active;
    d[3] = (uint8_t)h_blank;
    d[4] = (uint8_t)(((h_active >> 8) << 4) | (h_blank >> 8));
    d[5] = (uint8_t)v_active;
    d[6] = (uint8_t)v_blank;
    d[7] = (uint8_t)(((v_active >> 8) << 4) | (v_blank >> 8));
    d[8] = (uint8_t)h_front;
    d[9] = (uint8_t)h_sync;
    d[10] = (uint8_t)(((v_front & 0xf) << 4) | (v_sync & 0xf));
    d[11] = (uint8_t)(((h_front >> 8) << 6) | ((h_sync >> 8) << 4) | ((v_front >> 4) << 2) |
                      (v_sync >> 4));
    const unsigned w_mm = 122, h_mm = 68;
    d[12] = (uint8_t)w_mm;
    d[13] = (uint8_t)h_mm;
    d[14] = (uint8_t)(((w_mm >> 8) << 4) | (h_mm >> 8));
    d[17] = 0x18;                    /* digital separate sync */

    /* Descriptor 2: monitor name; 3 and 4: dummy (tag 0x10). */
    uint8_t *n = e + 72;
    n[3] = 0xfc;
    const char name[13] = "HTC-VIVE-SYN\n";
    memcpy(n + 5, name, 13);
    e[90 + 3] = 0x10;
    e[108 + 3] = 0x10;
    e[126] = 0; /* no extensions */
    unsigned sum = 0;
    for (int i = 0; i < 127; i++) sum += e[i];
    e[127] = (uint8_t)(256 - (sum & 0xff));
}

/* A growable string; `failed` sticks so callers check once at the end. */
typedef struct strbuf {
    char *p;
    size_t len, cap;
    int failed;
} strbuf;

static void sb_printf(strbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb_printf(strbuf *b, const char *fmt, ...)
{
    if (b->failed) return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(b->p + b->len, b->cap - b->len, fmt, ap);
        va_end(ap);
        if (n < 0) {
            b->failed = 1;
            return;
        }
        if ((size_t)n < b->cap - b->len) {
            b->len += (size_t)n;
            return;
        }
        size_t cap = b->cap * 2 + (size_t)n;
        char *p = realloc(b->p, cap);
        if (!p) {
            b->failed = 1;
            return;
        }
        b->p = p;
        b->cap = cap;
    }
}

/* Shortest %g that reads back as the same double, so the JSON states each
 * value as written in the spec rather than with 17-digit noise. */
static void sb_double(strbuf *b, double v)
{
    char tmp[40];
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(tmp, sizeof tmp, "%.*g", prec, v);
        if (strtod(tmp, NULL) == v) break;
    }
    /* JSON readers that type by syntax see 1 as an integer; keep it a float. */
    if (!strpbrk(tmp, ".eEn")) strcat(tmp, ".0");
    sb_printf(b, "%s", tmp);
}

static void sb_vec(strbuf *b, const double *v, int n)
{
    sb_printf(b, "[");
    for (int i = 0; i < n; i++) {
        if (i) sb_printf(b, ", ");
        sb_double(b, v[i]);
    }
    sb_printf(b, "]");
}

static void sb_distortion(strbuf *b, const char *key, double cx, double cy, const double k[3])
{
    double coeffs[8] = {k[0], k[1], k[2], 0, 0, 0, 0, 0};
    sb_printf(b, "      \"%s\": {\"type\": \"DISTORT_DPOLY3\", \"center_x\": ", key);
    sb_double(b, cx);
    sb_printf(b, ", \"center_y\": ");
    sb_double(b, cy);
    sb_printf(b, ", \"coeffs\": ");
    sb_vec(b, coeffs, 8);
    sb_printf(b, "},\n");
}

/* One eye; the right eye mirrors the left in x. */
static void sb_eye(strbuf *b, double mirror)
{
    static const double k_green[3] = {-0.2251051023602649, -0.02669528610222765,
                                      -0.04124746311864173};
    static const double k_red[3] = {-0.1902924300019513, -0.07806103844468804,
                                    -0.014397978514648};
    static const double k_blue[3] = {-0.2667821837498644, 0.03903180733704034,
                                     -0.07891363571476773};
    const double cx = 0.08885086215026966 * mirror, cy = -0.005737849680146054;
    sb_printf(b, "    {\n");
    sb_distortion(b, "distortion", cx, cy, k_green);
    sb_distortion(b, "distortion_red", cx, cy, k_red);
    sb_distortion(b, "distortion_blue", cx, cy, k_blue);
    double ext[3][4] = {{1, 0, 0, 0.03109734132885933 * mirror}, {0, 1, 0, 0}, {0, 0, 1, 0}};
    double in[3][3] = {{1.213508486747742, 0, -0.08885086327791214 * mirror},
                       {0, 1.091718792915344, -0.005164064932614565},
                       {0, 0, -1}};
    sb_printf(b, "      \"extrinsics\": [");
    for (int r = 0; r < 3; r++) {
        if (r) sb_printf(b, ", ");
        sb_vec(b, ext[r], 4);
    }
    sb_printf(b, "],\n      \"grow_for_undistort\": ");
    sb_double(b, 0.6000000238418579);
    sb_printf(b, ",\n      \"intrinsics\": [");
    for (int r = 0; r < 3; r++) {
        if (r) sb_printf(b, ", ");
        sb_vec(b, in[r], 3);
    }
    sb_printf(b, "],\n      \"undistort_r2_cutoff\": ");
    sb_double(b, 1.137343645095825);
    sb_printf(b, "\n    }");
}

char *synth_config_json(uint64_t seed)
{
    return synth_config_json_lighthouse(seed, NULL);
}

static void sb_lighthouse(strbuf *b, const lh_sensor_model *m)
{
    static const char *const keys[2] = {"modelPoints", "modelNormals"};
    sb_printf(b, "  \"lighthouse_config\": {\n    \"channelMap\": [");
    for (int i = 0; i < m->count; i++)
        sb_printf(b, "%s%d", i ? ", " : "", m->channel_map[i]);
    for (int k = 0; k < 2; k++) {
        sb_printf(b, "],\n    \"%s\": [", keys[k]);
        for (int i = 0; i < m->count; i++) {
            if (i) sb_printf(b, ", ");
            sb_vec(b, k ? m->normal[i] : m->pos_m[i], 3);
        }
    }
    /* the model is in the headset frame already: the head block says so */
    sb_printf(b, "]\n  },\n  \"head\": {\"plus_x\": [1, 0, 0], \"plus_z\": [0, 0, 1], "
                 "\"position\": [0, 0, 0]},\n");
}

char *synth_config_json_lighthouse(uint64_t seed, const lh_sensor_model *model)
{
    strbuf b = {0};
    b.cap = 8192;
    b.p = malloc(b.cap);
    if (!b.p) return NULL;
    synth_calibration c;
    synth_config_calibration(&c);
    uint8_t edid[SYNTH_EDID_LEN];
    synth_config_edid(edid);

    sb_printf(&b, "{\n  \"model_number\": \"Vive MV\",\n  \"manufacturer\": \"HTC\",\n");
    sb_printf(&b, "  \"device_class\": \"hmd\",\n");
    sb_printf(&b, "  \"device_serial_number\": \"LHR-SYNTH%llu\",\n", (unsigned long long)seed);
    sb_printf(&b, "  \"mb_serial_number\": \"SYNTHMB%llu\",\n", (unsigned long long)seed);
    sb_printf(&b, "  \"device_vid\": 10462,\n  \"device_pid\": 8192,\n");
    sb_printf(&b, "  \"acc_bias\": ");
    sb_vec(&b, c.acc_bias, 3);
    sb_printf(&b, ",\n  \"acc_scale\": ");
    sb_vec(&b, c.acc_scale, 3);
    sb_printf(&b, ",\n  \"gyro_bias\": ");
    sb_vec(&b, c.gyro_bias, 3);
    sb_printf(&b, ",\n  \"gyro_scale\": ");
    sb_vec(&b, c.gyro_scale, 3);
    sb_printf(&b, ",\n  \"lens_separation\": ");
    sb_double(&b, 0.06219471991062164);
    sb_printf(&b, ",\n  \"device\": {\n    \"eye_target_width_in_pixels\": 1080,\n"
                  "    \"eye_target_height_in_pixels\": 1200,\n"
                  "    \"first_eye\": \"eEYE_LEFT\",\n    \"last_eye\": \"eEYE_RIGHT\",\n"
                  "    \"num_windows\": 1,\n    \"physical_aspect_x_over_y\": 0.9,\n"
                  "    \"persistence\": 0.011111\n  },\n");
    if (model) sb_lighthouse(&b, model);
    sb_printf(&b, "  \"display_edid\": \"");
    for (int i = 0; i < SYNTH_EDID_LEN; i++) sb_printf(&b, "%02x", edid[i]);
    sb_printf(&b, "\",\n  \"tracking_to_eye_transform\": [\n");
    sb_eye(&b, 1.0);
    sb_printf(&b, ",\n");
    sb_eye(&b, -1.0);
    sb_printf(&b, "\n  ]\n}\n");
    if (b.failed) {
        free(b.p);
        return NULL;
    }
    return b.p;
}

int synth_config_reports(const char *json, uint8_t **reports, size_t *count, char *err,
                         size_t errcap)
{
    uLong src_len = (uLong)strlen(json);
    uLongf z_len = compressBound(src_len);
    uint8_t *z = malloc(z_len);
    if (!z) {
        snprintf(err, errcap, "config: out of memory");
        return -1;
    }
    int zrc = compress2(z, &z_len, (const Bytef *)json, src_len, Z_BEST_COMPRESSION);
    if (zrc != Z_OK) {
        free(z);
        snprintf(err, errcap, "config: compress2 failed (%d)", zrc);
        return -1;
    }
    /* The device caps the stream at 16 KiB (PROTOCOL.md §3). */
    if (z_len > 16384) {
        free(z);
        snprintf(err, errcap, "config: zlib stream of %lu bytes exceeds 16 KiB",
                 (unsigned long)z_len);
        return -1;
    }
    size_t n = (z_len + 61) / 62 + 1; /* payload reports plus the len-0 terminator */
    uint8_t *r = calloc(n, 64);
    if (!r) {
        free(z);
        snprintf(err, errcap, "config: out of memory");
        return -1;
    }
    size_t off = 0;
    for (size_t i = 0; i < n; i++) {
        size_t take = z_len - off < 62 ? z_len - off : 62;
        r[i * 64] = 0x11;
        r[i * 64 + 1] = (uint8_t)take;
        memcpy(r + i * 64 + 2, z + off, take);
        off += take;
    }
    free(z);
    *reports = r;
    *count = n;
    return 0;
}
