/*
 * vive_lightcap: the 0x25 light-capture report (PROTOCOL.md 5). The Index's
 * 0x28 has a layout of its own (vive_lightcap_lh2.h). The panel vsync entry
 * (sensor 0xfe) goes to timing; light pulses go out as they are, for the
 * lighthouse decoders (driver/lighthouse/lh1_decode.h turns them into syncs
 * and sweep angles).
 */
#include <string.h>

#include "vive/vive_reports.h"

#define VIVE_LIGHTCAP_SLOTS 9
#define VIVE_LIGHTCAP_SLOT_LEN 7

hmd_result vive_decode_lightcap(const uint8_t *buf, size_t len, vive_lightcap_result *out)
{
    if (!out)
        return HMD_ERROR_INVALID_ARGUMENT;
    memset(out, 0, sizeof *out);
    if (!buf || len != VIVE_REPORT_LIGHTCAP_LEN || buf[0] != VIVE_REPORT_LIGHTCAP)
        return HMD_ERROR_BAD_REPORT;
    for (int i = 0; i < VIVE_LIGHTCAP_SLOTS; i++) {
        const uint8_t *p = buf + 1 + VIVE_LIGHTCAP_SLOT_LEN * i;
        /* p[1..2] is the pulse length; a vsync entry has none. */
        switch (p[0]) {
        case VIVE_LIGHT_SENSOR_EMPTY:
            break;
        case VIVE_LIGHT_SENSOR_VSYNC:
            out->vsync_ticks[out->vsync_count++] = vive_le32(p + 3);
            break;
        case VIVE_LIGHT_SENSOR_CAMERA:
            out->camera_count++;
            break;
        default:
            out->pulses[out->pulse_count++] =
                (vive_light_pulse){p[0], vive_le16(p + 1), vive_le32(p + 3)};
            break;
        }
    }
    return HMD_SUCCESS;
}
