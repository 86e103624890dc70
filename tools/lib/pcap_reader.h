/*
 * pcap_reader: reads classic little-endian pcap files, plain or gzip'd
 * (zlib's gzread reads both), one record at a time.
 *
 * Only what the tools need: µs and ns magics, little-endian, any link type
 * (the caller checks). A record whose incl_len passes the cap is an error,
 * a file that ends inside a record is reported as truncated.
 *
 * Thread rules: one reader per thread; no shared state.
 */
#ifndef HMD_TOOLS_PCAP_READER_H
#define HMD_TOOLS_PCAP_READER_H

#include <stddef.h>
#include <stdint.h>

typedef struct pcap_reader {
    void *gz;             /* gzFile */
    int nanosecond;
    uint32_t linktype, snaplen;
    uint8_t header[24];   /* the global header as read */
    uint64_t records;
    uint8_t *buf;         /* current record's bytes, owned */
    size_t cap;
    char path[256];
} pcap_reader;

typedef struct pcap_record {
    int64_t ts_ns;
    uint32_t incl_len, orig_len;
    const uint8_t *data;  /* valid until the next read */
} pcap_record;

int pcap_reader_open(pcap_reader *r, const char *path, char *err, size_t errcap);
/* 1: a record; 0: end of file; -1: error (message in err). */
int pcap_reader_next(pcap_reader *r, pcap_record *rec, char *err, size_t errcap);
void pcap_reader_close(pcap_reader *r);

#endif
