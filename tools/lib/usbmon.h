/*
 * usbmon: the Linux usbmon packet header (PROTOCOL.md §6), encoded and
 * decoded field by field in little-endian order.
 *
 * Link type 189 has the first 48 bytes, link type 220 all 64. Timestamps in
 * the header are µs (ts_sec, ts_usec); the pcap record carries its own.
 */
#ifndef HMD_TOOLS_USBMON_H
#define HMD_TOOLS_USBMON_H

#include <stddef.h>
#include <stdint.h>

#define USBMON_HDR_LEN_189 48
#define USBMON_HDR_LEN_220 64

#define USBMON_XFER_ISO 0
#define USBMON_XFER_INTR 1
#define USBMON_XFER_CTRL 2
#define USBMON_XFER_BULK 3

/* What usbmon writes for "no setup" / "no data because the transfer is IN". */
#define USBMON_FLAG_SETUP_NONE '-'
#define USBMON_FLAG_DATA_IN '<'
#define USBMON_STATUS_INPROGRESS (-115) /* -EINPROGRESS on a submission */
#define USBMON_URB_DIR_IN 0x200u         /* xfer_flags bit the kernel sets on IN */

typedef struct usbmon_hdr {
    uint64_t urb_id;
    uint8_t type;         /* 'S', 'C', 'E' */
    uint8_t xfer;
    uint8_t endpoint;     /* 0x80 = IN */
    uint8_t devnum;
    uint16_t busnum;
    uint8_t flag_setup;   /* 0: setup valid */
    uint8_t flag_data;    /* 0: data present */
    int64_t ts_sec;
    int32_t ts_usec;
    int32_t status;
    uint32_t length;
    uint32_t len_cap;
    uint8_t setup[8];
    int32_t interval;     /* 220 only, from here on */
    int32_t start_frame;
    uint32_t xfer_flags;
    uint32_t ndesc;
} usbmon_hdr;

/* Header length for a link type: 48, 64, or 0 when not a usbmon type. */
size_t usbmon_hdr_len(uint32_t linktype);
/* Writes the header; returns its length (0 for an unknown link type). */
size_t usbmon_encode(const usbmon_hdr *h, uint32_t linktype, uint8_t *out);
/* Reads a header from len bytes; returns its length or 0 when too short. */
size_t usbmon_decode(const uint8_t *p, size_t len, uint32_t linktype, usbmon_hdr *h);
/* Sets ts_sec/ts_usec from nanoseconds. */
void usbmon_set_time(usbmon_hdr *h, int64_t t_ns);

#endif
