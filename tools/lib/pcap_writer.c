#include "pcap_writer.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "le.h"

/* Big stdio buffer: an hour of capture is ~1 GB of small records. */
#define PCAP_WRITER_BUFSZ (1u << 20)

int pcap_writer_open(pcap_writer *w, const char *path, uint32_t linktype, int nanosecond,
                     char *err, size_t errcap)
{
    return pcap_writer_open_snaplen(w, path, linktype, nanosecond, 262144, err, errcap);
}

int pcap_writer_open_snaplen(pcap_writer *w, const char *path, uint32_t linktype, int nanosecond,
                             uint32_t snaplen, char *err, size_t errcap)
{
    memset(w, 0, sizeof *w);
    w->nanosecond = nanosecond;
    w->snaplen = snaplen;
    w->check_order = 1;
    w->last_ts_ns = INT64_MIN;
    snprintf(w->path, sizeof w->path, "%s", path);
    w->f = fopen(path, "wb");
    if (!w->f) {
        snprintf(err, errcap, "%s: cannot create: %s", path, strerror(errno));
        return -1;
    }
    w->buf = malloc(PCAP_WRITER_BUFSZ);
    if (w->buf) setvbuf(w->f, w->buf, _IOFBF, PCAP_WRITER_BUFSZ);
    uint8_t h[24];
    le_put32(h, nanosecond ? PCAP_MAGIC_NSEC : PCAP_MAGIC_USEC);
    le_put16(h + 4, 2);
    le_put16(h + 6, 4);
    le_put32(h + 8, 0);   /* thiszone */
    le_put32(h + 12, 0);  /* sigfigs */
    le_put32(h + 16, w->snaplen);
    le_put32(h + 20, linktype);
    if (fwrite(h, 1, sizeof h, w->f) != sizeof h) {
        snprintf(err, errcap, "%s: write failed: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

int pcap_writer_write_trunc(pcap_writer *w, int64_t ts_ns, const uint8_t *data, uint32_t incl_len,
                            uint32_t orig_len, char *err, size_t errcap)
{
    if (ts_ns < 0) {
        snprintf(err, errcap, "%s: record %llu has a negative time", w->path,
                 (unsigned long long)w->records);
        return -1;
    }
    if (w->check_order && ts_ns < w->last_ts_ns) {
        snprintf(err, errcap, "%s: record %llu is out of time order (%lld ns after %lld ns)",
                 w->path, (unsigned long long)w->records, (long long)ts_ns,
                 (long long)w->last_ts_ns);
        return -1;
    }
    w->last_ts_ns = ts_ns;
    uint8_t h[16];
    int64_t sec = ts_ns / 1000000000;
    int64_t frac = ts_ns % 1000000000;
    le_put32(h, (uint32_t)sec);
    le_put32(h + 4, (uint32_t)(w->nanosecond ? frac : frac / 1000));
    le_put32(h + 8, incl_len);
    le_put32(h + 12, orig_len);
    if (fwrite(h, 1, sizeof h, w->f) != sizeof h ||
        (incl_len && fwrite(data, 1, incl_len, w->f) != incl_len)) {
        snprintf(err, errcap, "%s: write failed: %s", w->path, strerror(errno));
        return -1;
    }
    w->records++;
    return 0;
}

int pcap_writer_write(pcap_writer *w, int64_t ts_ns, const uint8_t *data, uint32_t len,
                      char *err, size_t errcap)
{
    return pcap_writer_write_trunc(w, ts_ns, data, len, len, err, errcap);
}

int pcap_writer_close(pcap_writer *w, char *err, size_t errcap)
{
    int rc = 0;
    if (w->f) {
        if (fclose(w->f) != 0) {
            snprintf(err, errcap, "%s: close failed: %s", w->path, strerror(errno));
            rc = -1;
        }
        w->f = NULL;
    }
    free(w->buf);
    w->buf = NULL;
    return rc;
}
