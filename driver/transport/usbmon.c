/*
 * Decoding of the usbmon pseudo-header, with explicit byte-order reads: the
 * header is in the capturing host's order, which need not be ours.
 */
#include <string.h>

#include "transport/usbmon.h"

size_t transport_usbmon_header_len(int linktype)
{
    switch (linktype) {
    case TRANSPORT_USBMON_LINKTYPE_LINUX: return 48;
    case TRANSPORT_USBMON_LINKTYPE_LINUX_MMAPPED: return 64;
    default: return 0;
    }
}

static uint64_t rd(const uint8_t *p, int n, int big)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++)
        v |= (uint64_t)p[big ? n - 1 - i : i] << (8 * i);
    return v;
}

static int decode(const uint8_t *rec, size_t caplen, size_t origlen, size_t hlen, int big,
                  transport_usbmon_hdr *h)
{
    h->urb_id = rd(rec + 0, 8, big);
    h->type = rec[8];
    h->xfer = rec[9];
    h->endpoint = rec[10];
    h->devnum = rec[11];
    h->busnum = (uint16_t)rd(rec + 12, 2, big);
    h->flag_setup = rec[14];
    h->flag_data = rec[15];
    h->status = (int32_t)(uint32_t)rd(rec + 28, 4, big);
    h->length = (uint32_t)rd(rec + 32, 4, big);
    h->len_cap = (uint32_t)rd(rec + 36, 4, big);
    memcpy(h->setup, rec + 40, 8);
    /* The single-byte fields cannot tell the orders apart; busnum and len_cap
     * can: a swapped bus 1 reads as 256, a swapped small len_cap as millions.
     * Bus numbers stay far below 256 on real hosts. */
    if (h->type != 'S' && h->type != 'C' && h->type != 'E')
        return -1;
    if (h->xfer > TRANSPORT_USBMON_BULK)
        return -1;
    if (h->busnum == 0 || h->busnum > 255)
        return -1;
    /* A record cut by the snap length may announce more than it holds. */
    size_t limit = origlen > caplen ? origlen : caplen;
    if (h->len_cap > limit - hlen)
        return -1;
    h->swapped = big;
    h->data = rec + hlen;
    h->data_len = h->len_cap < caplen - hlen ? h->len_cap : caplen - hlen;
    return 0;
}

int transport_usbmon_parse(const uint8_t *rec, size_t caplen, size_t origlen, int linktype,
                           transport_usbmon_hdr *out)
{
    size_t hlen = transport_usbmon_header_len(linktype);
    if (!hlen || caplen < hlen)
        return -1;
    /* Host order first: libpcap has already put a byte-swapped file's
     * headers into it, so this is the common case. */
    static const union { uint16_t u; uint8_t b[2]; } probe = {.u = 1};
    int host_big = probe.b[0] == 0;
    if (decode(rec, caplen, origlen, hlen, host_big, out) == 0)
        return 0;
    return decode(rec, caplen, origlen, hlen, !host_big, out);
}
