/*
 * vive_status: the mainboard status report 0x03 and the IMU ranges feature
 * report 0x01. Offsets of 0x03 are the public drivers' (see vive_reports.h);
 * only the fields up to the IPD are decoded, so 18 bytes are enough and a
 * shorter report is refused rather than half-read.
 */
#include <string.h>

#include "vive/vive_reports.h"

#define VIVE_STATUS_MIN_LEN 18
#define VIVE_RANGES_MIN_LEN 3
#define VIVE_RANGES_MAX_EXP 4 /* PROTOCOL.md 2: n <= 4 */

hmd_result vive_decode_status(const uint8_t *buf, size_t len, vive_status *out)
{
    if (!out)
        return HMD_ERROR_INVALID_ARGUMENT;
    memset(out, 0, sizeof *out);
    if (!buf || len < VIVE_STATUS_MIN_LEN || buf[0] != VIVE_REPORT_STATUS)
        return HMD_ERROR_BAD_REPORT;
    out->lens_separation_raw = vive_le16(buf + 4);
    out->buttons = buf[8];
    out->proximity_change = buf[12];
    out->proximity = vive_le16(buf + 14);
    out->ipd_raw = vive_le16(buf + 16);
    return HMD_SUCCESS;
}

hmd_result vive_decode_ranges(const uint8_t *buf, size_t len, vive_ranges *out)
{
    if (!out)
        return HMD_ERROR_INVALID_ARGUMENT;
    memset(out, 0, sizeof *out);
    if (!buf || len < VIVE_RANGES_MIN_LEN || buf[0] != VIVE_REPORT_RANGES)
        return HMD_ERROR_BAD_REPORT;
    /* An exponent past 4 is not a range the sensor has: a misread reply, and
     * applying it would scale every sample by a wrong power of two. */
    if (buf[1] > VIVE_RANGES_MAX_EXP || buf[2] > VIVE_RANGES_MAX_EXP)
        return HMD_ERROR_BAD_REPORT;
    out->gyro_exp = buf[1];
    out->accel_exp = buf[2];
    return HMD_SUCCESS;
}
