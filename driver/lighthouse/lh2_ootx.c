/*
 * lh2_ootx: the LH2 base station's OOTX payload (layout in lh2_decode.h,
 * field order as public descriptions give it; the test checks the decoded
 * mode against the channel the station's syncs came on).
 */
#include <math.h>
#include <string.h>

#include "lighthouse/lh2_decode.h"

static uint16_t le16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

/* IEEE 754 binary16, little-endian. */
static float half_le(const uint8_t *p)
{
    unsigned h = le16(p), e = (h >> 10) & 0x1f, m = h & 0x3ff;
    float v;
    if (e == 0)
        v = ldexpf((float)m, -24);
    else if (e == 31)
        v = m ? NAN : INFINITY;
    else
        v = ldexpf((float)(m | 0x400), (int)e - 25);
    return (h & 0x8000) ? -v : v;
}

int lh2_ootx_decode(const uint8_t *p, size_t len, lh_station_info *out)
{
    if (!p || !out || len < LH2_OOTX_PAYLOAD_LEN)
        return -1;
    lh_station_info s = {0};
    s.have_ootx = 1;
    s.fw_version = le16(p);
    s.id = (uint32_t)le16(p + 2) | ((uint32_t)le16(p + 4) << 16);
    for (int a = 0; a < 2; a++) {
        /* phase, tilt, curve, gibbous phase and magnitude, ogee phase and magnitude */
        static const int off[7] = {6, 10, 16, 23, 27, 33, 37};
        float v[7];
        for (int k = 0; k < 7; k++)
            if (!isfinite(v[k] = half_le(p + off[k] + 2 * a)))
                return -1;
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
    return 0;
}
