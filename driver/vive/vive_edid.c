/*
 * vive_edid: nominal refresh from an EDID's first detailed timing descriptor
 * (VESA E-EDID 1.3/1.4, base block bytes 54..71). Only the base block is
 * read. The checksum is not verified: a wrong timing would fail the caller's
 * sanity range anyway, and synthetic EDIDs often skip it.
 */
#include "vive/vive_config.h"

#define VIVE_EDID_BLOCK 128
#define VIVE_EDID_DTD 54

double vive_edid_refresh_hz(const uint8_t *edid, size_t len)
{
    static const uint8_t header[8] = {0x00, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x00};
    if (!edid || len < VIVE_EDID_BLOCK)
        return 0;
    for (int i = 0; i < 8; i++)
        if (edid[i] != header[i])
            return 0;
    const uint8_t *d = edid + VIVE_EDID_DTD;
    /* A zero pixel clock marks a display descriptor (name, range limits),
     * not a timing: there is then no timing to read. */
    uint32_t clock_10khz = (uint32_t)d[0] | ((uint32_t)d[1] << 8);
    if (clock_10khz == 0)
        return 0;
    uint32_t h_active = d[2] | ((uint32_t)(d[4] >> 4) << 8);
    uint32_t h_blank = d[3] | ((uint32_t)(d[4] & 0xf) << 8);
    uint32_t v_active = d[5] | ((uint32_t)(d[7] >> 4) << 8);
    uint32_t v_blank = d[6] | ((uint32_t)(d[7] & 0xf) << 8);
    double total = (double)(h_active + h_blank) * (double)(v_active + v_blank);
    if (total <= 0)
        return 0;
    return (double)clock_10khz * 10000.0 / total;
}
