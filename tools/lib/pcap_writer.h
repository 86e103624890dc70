/*
 * pcap_writer: writes classic little-endian pcap files, one record at a time.
 *
 * Timestamps go in as int64 nanoseconds; the file holds them at nanosecond
 * (magic 0xa1b23c4d) or microsecond (0xa1b2c3d4) resolution as chosen at
 * open. Records must be given in time order (the writer checks: a capture
 * out of order is a bug in the caller, reported, not silently written).
 * Output is buffered; pcap_writer_close reports a failed final flush.
 *
 * Thread rules: one writer per thread; no shared state.
 */
#ifndef HMD_TOOLS_PCAP_WRITER_H
#define HMD_TOOLS_PCAP_WRITER_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define PCAP_MAGIC_USEC 0xa1b2c3d4u
#define PCAP_MAGIC_NSEC 0xa1b23c4du
#define PCAP_LINKTYPE_USB_LINUX 189
#define PCAP_LINKTYPE_USB_LINUX_MMAPPED 220

typedef struct pcap_writer {
    FILE *f;
    int nanosecond;       /* 1: ns timestamps, 0: µs */
    uint32_t snaplen;
    int check_order;      /* 1 (default): refuse records that go back in time */
    int64_t last_ts_ns;
    uint64_t records;
    char *buf;            /* stdio buffer, owned */
    char path[256];
} pcap_writer;

/* Creates `path` and writes the global header. 0 on success, else -1 with a
 * message in err. */
int pcap_writer_open(pcap_writer *w, const char *path, uint32_t linktype, int nanosecond,
                     char *err, size_t errcap);
/* As pcap_writer_open with a chosen snap length (to copy another file's). */
int pcap_writer_open_snaplen(pcap_writer *w, const char *path, uint32_t linktype, int nanosecond,
                             uint32_t snaplen, char *err, size_t errcap);
/* Appends one record of `len` bytes (incl_len = orig_len = len). */
int pcap_writer_write(pcap_writer *w, int64_t ts_ns, const uint8_t *data, uint32_t len,
                      char *err, size_t errcap);
/* Appends a record whose original length was longer than what is kept. */
int pcap_writer_write_trunc(pcap_writer *w, int64_t ts_ns, const uint8_t *data, uint32_t incl_len,
                            uint32_t orig_len, char *err, size_t errcap);
/* Flushes and closes; safe on a writer that failed to open. */
int pcap_writer_close(pcap_writer *w, char *err, size_t errcap);

#endif
