/*
 * The usbmon pseudo-header that starts every record of link types 189 and
 * 220 (PROTOCOL.md section 6). Private to driver/transport.
 */
#ifndef HMD_TRANSPORT_USBMON_H
#define HMD_TRANSPORT_USBMON_H

#include <stddef.h>
#include <stdint.h>

#define TRANSPORT_USBMON_LINKTYPE_LINUX 189         /* 48-byte header */
#define TRANSPORT_USBMON_LINKTYPE_LINUX_MMAPPED 220 /* 64-byte header */

enum {
    TRANSPORT_USBMON_ISO = 0,
    TRANSPORT_USBMON_INTR = 1,
    TRANSPORT_USBMON_CTRL = 2,
    TRANSPORT_USBMON_BULK = 3
};

typedef struct transport_usbmon_hdr {
    uint64_t urb_id;
    uint8_t type; /* 'S', 'C', 'E' */
    uint8_t xfer;
    uint8_t endpoint;
    uint8_t devnum;
    uint16_t busnum;
    uint8_t flag_setup, flag_data;
    int32_t status;
    uint32_t length, len_cap;
    uint8_t setup[8];
    int swapped;          /* header was in the other byte order */
    const uint8_t *data;  /* the captured payload, never past the record */
    size_t data_len;      /* min(len_cap, bytes captured after the header) */
} transport_usbmon_hdr;

/* Header length of a link type, 0 when not usbmon. */
size_t transport_usbmon_header_len(int linktype);

/* Decodes the header of one record of caplen bytes (origlen on the wire). The byte order is the
 * one that makes the header plausible (libpcap only swaps it when the file
 * itself is byte-swapped, so a capture rewritten on another host can hold
 * either). Returns 0, or -1 when the record is shorter than the header or
 * implausible in both orders. */
int transport_usbmon_parse(const uint8_t *rec, size_t caplen, size_t origlen, int linktype,
                           transport_usbmon_hdr *out);

#endif
