#include "usbmon.h"

#include <string.h>

#include "le.h"

size_t usbmon_hdr_len(uint32_t linktype)
{
    return linktype == 189 ? USBMON_HDR_LEN_189 : linktype == 220 ? USBMON_HDR_LEN_220 : 0;
}

size_t usbmon_encode(const usbmon_hdr *h, uint32_t linktype, uint8_t *out)
{
    size_t n = usbmon_hdr_len(linktype);
    if (!n) return 0;
    le_put64(out, h->urb_id);
    out[8] = h->type;
    out[9] = h->xfer;
    out[10] = h->endpoint;
    out[11] = h->devnum;
    le_put16(out + 12, h->busnum);
    out[14] = h->flag_setup;
    out[15] = h->flag_data;
    le_put64(out + 16, (uint64_t)h->ts_sec);
    le_put32(out + 24, (uint32_t)h->ts_usec);
    le_put32(out + 28, (uint32_t)h->status);
    le_put32(out + 32, h->length);
    le_put32(out + 36, h->len_cap);
    memcpy(out + 40, h->setup, 8);
    if (n == USBMON_HDR_LEN_220) {
        le_put32(out + 48, (uint32_t)h->interval);
        le_put32(out + 52, (uint32_t)h->start_frame);
        le_put32(out + 56, h->xfer_flags);
        le_put32(out + 60, h->ndesc);
    }
    return n;
}

size_t usbmon_decode(const uint8_t *p, size_t len, uint32_t linktype, usbmon_hdr *h)
{
    size_t n = usbmon_hdr_len(linktype);
    if (!n || len < n) return 0;
    memset(h, 0, sizeof *h);
    h->urb_id = le_get64(p);
    h->type = p[8];
    h->xfer = p[9];
    h->endpoint = p[10];
    h->devnum = p[11];
    h->busnum = le_get16(p + 12);
    h->flag_setup = p[14];
    h->flag_data = p[15];
    h->ts_sec = (int64_t)le_get64(p + 16);
    h->ts_usec = (int32_t)le_get32(p + 24);
    h->status = (int32_t)le_get32(p + 28);
    h->length = le_get32(p + 32);
    h->len_cap = le_get32(p + 36);
    memcpy(h->setup, p + 40, 8);
    if (n == USBMON_HDR_LEN_220) {
        h->interval = (int32_t)le_get32(p + 48);
        h->start_frame = (int32_t)le_get32(p + 52);
        h->xfer_flags = le_get32(p + 56);
        h->ndesc = le_get32(p + 60);
    }
    return n;
}

void usbmon_set_time(usbmon_hdr *h, int64_t t_ns)
{
    h->ts_sec = t_ns / 1000000000;
    h->ts_usec = (int32_t)((t_ns % 1000000000) / 1000);
}
