/*
 * lh_ootx: OOTX framing and the LH1 payload (contract in lh_ootx.h).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <zlib.h>

#include "lighthouse/lh_ootx.h"

#define LH_OOTX_PREAMBLE_ZEROS 17

void lh_ootx_init(lh_ootx *o)
{
    memset(o, 0, sizeof *o);
}

static void lh_ootx_hunt(lh_ootx *o)
{
    o->phase = 0;
    o->word = 0;
    o->word_bits = 0;
    o->have = 0;
}

static uint32_t lh_ootx_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* A whole 16-bit word arrived (its stuffing bit was good). */
static lh_ootx_event lh_ootx_word(lh_ootx *o, uint16_t w)
{
    uint8_t hi = (uint8_t)(w >> 8), lo = (uint8_t)w;
    if (o->phase == 1) {
        o->length = (uint16_t)(hi | (lo << 8));
        if (o->length > LH_OOTX_PAYLOAD_MAX) {
            o->counts.too_long++;
            lh_ootx_hunt(o);
            return LH_OOTX_TOO_LONG;
        }
        o->need = (size_t)((o->length + 1u) & ~1u) + 4;
        o->have = 0;
        o->phase = 2;
        return LH_OOTX_MORE;
    }
    o->buf[o->have++] = hi;
    o->buf[o->have++] = lo;
    if (o->have < o->need)
        return LH_OOTX_MORE;
    uint32_t want = lh_ootx_le32(o->buf + o->need - 4);
    uint32_t got = (uint32_t)crc32(0L, o->buf, o->length);
    lh_ootx_hunt(o);
    if (want != got) {
        o->counts.bad_crc++;
        return LH_OOTX_BAD_CRC;
    }
    memcpy(o->payload, o->buf, o->length);
    o->payload_len = o->length;
    o->counts.frames++;
    return LH_OOTX_FRAME;
}

lh_ootx_event lh_ootx_push_bit(lh_ootx *o, int bit)
{
    bit = bit != 0;
    o->counts.bits++;
    uint32_t zeros_before = o->zeros;
    if (bit)
        o->zeros = 0;
    else if (o->zeros < UINT32_MAX)
        o->zeros++;
    if (o->phase == 0) {
        if (bit && zeros_before >= LH_OOTX_PREAMBLE_ZEROS) {
            o->phase = 1;
            o->word = 0;
            o->word_bits = 0;
        }
        return LH_OOTX_MORE;
    }
    if (o->word_bits == 16) {
        if (!bit) {
            o->counts.truncated++;
            lh_ootx_hunt(o);
            return LH_OOTX_TRUNCATED;
        }
        uint16_t w = o->word;
        o->word = 0;
        o->word_bits = 0;
        return lh_ootx_word(o, w);
    }
    o->word = (uint16_t)((o->word << 1) | (unsigned)bit);
    o->word_bits++;
    return LH_OOTX_MORE;
}

lh_ootx_event lh_ootx_break(lh_ootx *o)
{
    int open = o->phase != 0;
    lh_ootx_hunt(o);
    o->zeros = 0;
    if (!open)
        return LH_OOTX_MORE;
    o->counts.truncated++;
    return LH_OOTX_TRUNCATED;
}

size_t lh_ootx_encode(const uint8_t *payload, uint16_t len, uint8_t *bits, size_t cap)
{
    size_t n = 0;
#define LH_OOTX_PUT(b) do { if (n < cap) bits[n] = (uint8_t)(b); n++; } while (0)
    for (int i = 0; i < LH_OOTX_PREAMBLE_ZEROS; i++)
        LH_OOTX_PUT(0);
    LH_OOTX_PUT(1);
    uint32_t crc = (uint32_t)crc32(0L, payload, len);
    size_t padded = (size_t)((len + 1u) & ~1u);
    size_t total = 2 + padded + 4;
    for (size_t i = 0; i < total; i += 2) {
        uint8_t b[2];
        for (size_t j = 0; j < 2; j++) {
            size_t k = i + j;
            if (k < 2)
                b[j] = (uint8_t)(len >> (8 * k));
            else if (k < 2 + (size_t)len)
                b[j] = payload[k - 2];
            else if (k < 2 + padded)
                b[j] = 0;
            else
                b[j] = (uint8_t)(crc >> (8 * (k - 2 - padded)));
        }
        uint16_t w = (uint16_t)((b[0] << 8) | b[1]);
        for (int bit = 15; bit >= 0; bit--)
            LH_OOTX_PUT((w >> bit) & 1);
        LH_OOTX_PUT(1);
    }
#undef LH_OOTX_PUT
    return n;
}

float lh_half_to_float(uint16_t h)
{
    int sign = (h >> 15) & 1, e = (h >> 10) & 0x1f, m = h & 0x3ff;
    float v;
    if (e == 0)
        v = ldexpf((float)m, -24);
    else if (e == 31)
        v = m ? NAN : INFINITY;
    else
        v = ldexpf((float)(m | 0x400), e - 25);
    return sign ? -v : v;
}

static uint16_t lh_ootx_le16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

hmd_result lh_ootx_decode_lh1(const uint8_t *p, size_t len, lh_station_info *out,
                              char *err, size_t err_len)
{
    if (!p || !out)
        return HMD_ERROR_INVALID_ARGUMENT;
    if (len < LH1_OOTX_PAYLOAD_LEN) {
        if (err)
            snprintf(err, err_len, "OOTX payload of %zu bytes is too short for a Lighthouse 1.0 "
                     "info block (%d bytes)", len, LH1_OOTX_PAYLOAD_LEN);
        return HMD_ERROR_BAD_REPORT;
    }
    lh_station_info s;
    memset(&s, 0, sizeof s);
    s.fw_version = lh_ootx_le16(p + 0);
    s.id = lh_ootx_le32(p + 2);
    for (int a = 0; a < 2; a++) {
        s.axis[a].phase = lh_half_to_float(lh_ootx_le16(p + 6 + 2 * a));
        s.axis[a].tilt = lh_half_to_float(lh_ootx_le16(p + 10 + 2 * a));
        s.axis[a].curve = lh_half_to_float(lh_ootx_le16(p + 16 + 2 * a));
        s.axis[a].gib_phase = lh_half_to_float(lh_ootx_le16(p + 23 + 2 * a));
        s.axis[a].gib_mag = lh_half_to_float(lh_ootx_le16(p + 27 + 2 * a));
        const float *f = &s.axis[a].phase;
        for (int k = 0; k < 5; k++)
            if (!isfinite(f[k])) {
                if (err)
                    snprintf(err, err_len, "OOTX station %08x: axis %d calibration term %d is "
                             "not finite", (unsigned)s.id, a, k);
                return HMD_ERROR_BAD_REPORT;
            }
    }
    double g[3], n2 = 0;
    for (int i = 0; i < 3; i++) {
        g[i] = (int8_t)p[20 + i];
        n2 += g[i] * g[i];
    }
    for (int i = 0; i < 3; i++)
        s.gravity[i] = n2 > 0 ? (float)(g[i] / sqrt(n2)) : 0.0f;
    s.mode = p[31];
    s.faults = p[32];
    s.have_ootx = 1;
    *out = s;
    return HMD_SUCCESS;
}
