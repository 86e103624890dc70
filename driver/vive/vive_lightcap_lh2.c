/*
 * vive_lightcap_lh2: report 0x28 and the .rec light form -> lh2_event
 * (layouts in vive_lightcap_lh2.h).
 */
#include <string.h>

#include "transport/transport.h"
#include "vive/vive_lightcap_lh2.h"
#include "vive/vive_reports.h"

#define LH2_CHANNEL_BYTE 0x01u
#define LH2_UNKNOWN_BITS 0x0au
#define LH2_CONFLICT 0x04u
#define LH2_SWEEP 0x02u

static hmd_result lh2_bad(vive_lh2_report *out, const char *why)
{
    out->count = 0;
    out->why = why;
    return HMD_ERROR_BAD_REPORT;
}

static uint64_t lh2_time(const vive_tick_unwrap *imu, uint32_t value, int bits)
{
    return imu && imu->started ? lh2_unwrap(imu->value, imu->last, value, bits)
                               : lh2_unwrap(0, 0, value, bits);
}

static lh2_event lh2_word(uint32_t w, uint8_t channel, const vive_tick_unwrap *imu)
{
    lh2_event e = {.channel = channel};
    if (w & LH2_SWEEP) {
        e.kind = LH2_EVENT_SWEEP;
        e.half_tick = (w >> 2) & 1u;
        e.ticks = lh2_time(imu, (w >> 3) & 0xffffffu, 24);
        e.sensor = (uint8_t)(w >> 27);
    } else {
        e.kind = LH2_EVENT_SYNC;
        e.ticks = lh2_time(imu, (w >> 2) & 0xffffffu, 24);
        e.ootx = (w >> 26) & 1u;
        e.gen = (w >> 27) & 1u;
    }
    return e;
}

hmd_result vive_decode_lightcap_lh2(const uint8_t *buf, size_t len, const vive_tick_unwrap *imu,
                                    vive_lh2_report *out)
{
    if (!out)
        return HMD_ERROR_INVALID_ARGUMENT;
    memset(out, 0, sizeof *out);
    if (!buf || len < 2 || buf[0] != VIVE_REPORT_LIGHTCAP_INDEX)
        return lh2_bad(out, "not a 0x28 report");
    if (len != VIVE_LH2_REPORT_LEN)
        return lh2_bad(out, "0x28 report is not 64 bytes");
    size_t n = buf[1];
    if (n > len - 2)
        return lh2_bad(out, "0x28 used-byte count runs past the report");
    const uint8_t *p = buf + 2;
    int channel = -1;
    for (size_t i = 0; i < n;) {
        if (p[i] & LH2_CHANNEL_BYTE) {
            if (p[i] & LH2_UNKNOWN_BITS) {
                out->unknown = 1;
                break;
            }
            out->conflict += (p[i] & LH2_CONFLICT) != 0;
            channel = p[i] >> 4;
            i++;
            continue;
        }
        if (n - i < 4)
            return lh2_bad(out, "0x28 entry cut by its used-byte count");
        uint32_t w = vive_le32(p + i);
        i += 4;
        if (channel < 0) {
            out->no_channel++;
            continue;
        }
        if (out->count < VIVE_LH2_EVENTS_MAX)
            out->ev[out->count++] = lh2_word(w, (uint8_t)channel, imu);
    }
    return HMD_SUCCESS;
}

hmd_result vive_decode_rec_light(const uint8_t *buf, size_t len, const vive_tick_unwrap *imu,
                                 lh2_event *out)
{
    if (!buf || !out || len != TRANSPORT_REPORT_REC_LIGHT_LEN ||
        buf[0] != TRANSPORT_REPORT_REC_LIGHT)
        return HMD_ERROR_BAD_REPORT;
    lh2_event e = {.channel = buf[2], .sensor = buf[3], .sensor_mapped = 1,
                   .ticks = lh2_time(imu, vive_le32(buf + 4), 32)};
    switch (buf[1]) {
    case 'W':
        e.kind = LH2_EVENT_SWEEP;
        e.half_tick = buf[8] & 1u;
        break;
    case 'B': {
        uint64_t bits = (uint64_t)vive_le32(buf + 12) | ((uint64_t)vive_le32(buf + 16) << 32);
        e.kind = LH2_EVENT_ANGLE;
        e.plane = buf[8];
        memcpy(&e.angle_rad, &bits, sizeof bits);
        break;
    }
    case 'Y':
        e.kind = LH2_EVENT_SYNC;
        e.ootx = buf[8] & 1u;
        e.gen = buf[9] & 1u;
        e.sensor = 0;
        break;
    default:
        return HMD_ERROR_BAD_REPORT;
    }
    *out = e;
    return HMD_SUCCESS;
}

hmd_result vive_lh2_request_raw_mode(transport *t)
{
    static const uint8_t mode[5] = {0x04, 0x01, 0, 0, 0}, more[5] = {0x07, 0x03, 0, 0, 0};
    hmd_result r = transport_send_feature(t, mode, sizeof mode);
    return r != HMD_SUCCESS ? r : transport_send_feature(t, more, sizeof more);
}
