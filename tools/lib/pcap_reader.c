#include "pcap_reader.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "le.h"
#include "pcap_writer.h"

/* Far above any usbmon record; stops a corrupt length from allocating GBs. */
#define PCAP_READER_MAX_RECORD (16u << 20)

int pcap_reader_open(pcap_reader *r, const char *path, char *err, size_t errcap)
{
    memset(r, 0, sizeof *r);
    snprintf(r->path, sizeof r->path, "%s", path);
    gzFile gz = gzopen(path, "rb");
    if (!gz) {
        snprintf(err, errcap, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    r->gz = gz;
    int n = gzread(gz, r->header, sizeof r->header);
    if (n != (int)sizeof r->header) {
        snprintf(err, errcap, "%s: too short for a pcap header (%d bytes)", path, n < 0 ? 0 : n);
        return -1;
    }
    uint32_t magic = le_get32(r->header);
    if (magic == PCAP_MAGIC_USEC) {
        r->nanosecond = 0;
    } else if (magic == PCAP_MAGIC_NSEC) {
        r->nanosecond = 1;
    } else if (magic == 0x0a0d0d0au) {
        snprintf(err, errcap, "%s: pcapng is not supported here; convert with editcap -F pcap", path);
        return -1;
    } else {
        snprintf(err, errcap, "%s: not a little-endian classic pcap (magic 0x%08x)", path, magic);
        return -1;
    }
    r->snaplen = le_get32(r->header + 16);
    r->linktype = le_get32(r->header + 20);
    return 0;
}

int pcap_reader_next(pcap_reader *r, pcap_record *rec, char *err, size_t errcap)
{
    uint8_t h[16];
    int n = gzread(r->gz, h, sizeof h);
    if (n == 0) return 0;
    if (n != (int)sizeof h) {
        snprintf(err, errcap, "%s: record %llu header is truncated (%d of 16 bytes)", r->path,
                 (unsigned long long)r->records, n < 0 ? 0 : n);
        return -1;
    }
    uint32_t sec = le_get32(h), frac = le_get32(h + 4);
    rec->incl_len = le_get32(h + 8);
    rec->orig_len = le_get32(h + 12);
    rec->ts_ns = (int64_t)sec * 1000000000 + (int64_t)frac * (r->nanosecond ? 1 : 1000);
    if (rec->incl_len > PCAP_READER_MAX_RECORD) {
        snprintf(err, errcap, "%s: record %llu claims %u bytes", r->path,
                 (unsigned long long)r->records, rec->incl_len);
        return -1;
    }
    if (rec->incl_len > r->cap) {
        uint8_t *b = realloc(r->buf, rec->incl_len);
        if (!b) {
            snprintf(err, errcap, "%s: out of memory", r->path);
            return -1;
        }
        r->buf = b;
        r->cap = rec->incl_len;
    }
    n = rec->incl_len ? gzread(r->gz, r->buf, rec->incl_len) : 0;
    if (n != (int)rec->incl_len) {
        snprintf(err, errcap, "%s: record %llu is truncated (%d of %u bytes)", r->path,
                 (unsigned long long)r->records, n < 0 ? 0 : n, rec->incl_len);
        return -1;
    }
    rec->data = r->buf;
    r->records++;
    return 1;
}

void pcap_reader_close(pcap_reader *r)
{
    if (r->gz) gzclose((gzFile)r->gz);
    r->gz = NULL;
    free(r->buf);
    r->buf = NULL;
}
