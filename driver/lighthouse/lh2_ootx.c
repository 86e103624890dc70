/*
 * lh2_ootx: the LH2 base station's OOTX payload (layout in lh2_decode.h,
 * field order as public descriptions give it; the test checks the decoded
 * mode against the channel the station's syncs came on).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "lighthouse/lh2_decode.h"
#include "lighthouse/lh_ootx.h"

static uint16_t le16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static hmd_result lh2_ootx_bad(char *err, size_t err_len, const char *what)
{
    if (err && err_len)
        snprintf(err, err_len, "LH2 OOTX payload: %s", what);
    return HMD_ERROR_BAD_REPORT;
}

hmd_result lh2_ootx_decode(const uint8_t *p, size_t len, lh_station_info *out, char *err,
                           size_t err_len)
{
    if (!p || !out)
        return HMD_ERROR_INVALID_ARGUMENT;
    if (len < LH2_OOTX_PAYLOAD_LEN)
        return lh2_ootx_bad(err, err_len, "shorter than the 43 bytes of its layout");
    lh_station_info s = {0};
    s.have_ootx = 1;
    s.fw_version = le16(p);
    s.id = (uint32_t)le16(p + 2) | ((uint32_t)le16(p + 4) << 16);
    for (int a = 0; a < 2; a++) {
        /* phase, tilt, curve, gibbous phase and magnitude, ogee phase and magnitude */
        static const int off[7] = {6, 10, 16, 23, 27, 33, 37};
        float v[7];
        for (int k = 0; k < 7; k++)
            if (!isfinite(v[k] = lh_half_to_float(le16(p + off[k] + 2 * a))))
                return lh2_ootx_bad(err, err_len, "a calibration value is not finite");
        s.axis[a] = (lh_axis_cal){v[0], v[1], v[2], v[3], v[4], v[5], v[6]};
    }
    /* p[14] rotor unlock count, p[15] OOTX model: not needed downstream. */
    float g2 = 0;
    for (int k = 0; k < 3; k++) {
        s.gravity[k] = (float)(int8_t)p[20 + k];
        g2 += s.gravity[k] * s.gravity[k];
    }
    for (int k = 0; k < 3 && g2 > 0; k++)
        s.gravity[k] /= sqrtf(g2);
    s.mode = p[31];
    s.channel = p[31] & 0x7f;
    s.faults = p[32];
    *out = s;
    return HMD_SUCCESS;
}
