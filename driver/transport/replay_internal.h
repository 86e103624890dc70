/*
 * Pieces the replay backends share. Private to driver/transport (and its
 * test): nothing here is part of the transport contract.
 */
#ifndef HMD_TRANSPORT_REPLAY_INTERNAL_H
#define HMD_TRANSPORT_REPLAY_INTERNAL_H

#include <stdio.h>
#include <zlib.h>

#include "transport/transport.h"

/* A FIFO of reports with their arrival and record number. Entries and bytes
 * live in two growable arrays that reset when the queue drains, so the
 * streaming case (push one, pop one) never allocates after warm-up. A zeroed
 * struct is an empty queue. */
typedef struct transport_replay_entry {
    int64_t arrival_ns;
    uint64_t record;
    size_t off, len;
} transport_replay_entry;

typedef struct transport_replay_queue {
    transport_replay_entry *entries;
    size_t head, count, entry_cap;
    uint8_t *bytes;
    size_t bytes_used, bytes_cap;
} transport_replay_queue;

/* 0, or -1 out of memory. */
int transport_replay_queue_push(transport_replay_queue *q, const uint8_t *data, size_t len,
                                int64_t arrival_ns, uint64_t record);
static inline int transport_replay_queue_empty(const transport_replay_queue *q)
{
    return q->head == q->count;
}
/* Oldest entry; its bytes stay valid until the next push or pop. */
const transport_replay_entry *transport_replay_queue_front(const transport_replay_queue *q,
                                                           const uint8_t **data);
void transport_replay_queue_pop(transport_replay_queue *q);
/* Bytes held (the memory cap of read-ahead counts these). */
static inline size_t transport_replay_queue_bytes(const transport_replay_queue *q)
{
    return q->bytes_used;
}
void transport_replay_queue_free(transport_replay_queue *q);

/* Where a replay's bytes come from: the file at path (plain or gzip, through
 * zlib's gzFile), or, when data is not NULL, the caller's buffer of size bytes
 * (plain, read in place, or gzip, inflated as it is read; path then only
 * names it in messages). The buffer must outlive the source; nothing is
 * copied or written anywhere. Both give the parsers above the same bytes and
 * the same errors, so the fuzzers (the buffer's only users) test the code a
 * file replay runs. The calls follow zlib's gzread, gzgets, gzerror
 * (without the path), gzrewind and gzclose_r. */
typedef struct transport_replay_src transport_replay_src;
transport_replay_src *transport_replay_src_open(const char *path, const void *data, size_t size,
                                                char *err);
/* Bytes read, 0 at the end (or a stream cut short: see _error), -1 on error. */
int transport_replay_src_read(transport_replay_src *s, void *buf, unsigned n);
char *transport_replay_src_gets(transport_replay_src *s, char *buf, int n);
/* The reason of the last failure; *zerr Z_OK when none, Z_BUF_ERROR when the
 * compressed data ends early. */
const char *transport_replay_src_error(transport_replay_src *s, int *zerr);
int transport_replay_src_rewind(transport_replay_src *s);
/* Share of the input consumed, 0..1. */
double transport_replay_src_progress(transport_replay_src *s);
void transport_replay_src_close(transport_replay_src *s);

/* A FILE* over a source (libpcap reads FILE*s), so libpcap reads .gz and
 * plain files and buffers alike. Read errors are written to *status,
 * which the caller owns and which outlives the FILE (pcap_close fcloses it). */
typedef struct transport_replay_gz_status {
    int failed;
    char message[256];
    double progress;     /* share of the input consumed */
} transport_replay_gz_status;

FILE *transport_replay_gz_fopen(const char *path, const void *data, size_t size,
                                transport_replay_gz_status *status, char *err);

/* A path as messages show it: whole up to TRANSPORT_PATH_SHOWN bytes, else
 * "..." and its tail (the file name is what a user needs), so that a long
 * path never pushes the reason out of a TRANSPORT_ERROR_MAX message. */
#define TRANSPORT_PATH_SHOWN 160
void transport_replay_shown_path(const char *path, char out[TRANSPORT_PATH_SHOWN + 1]);

int64_t transport_replay_now_ns(void);
/* Arrival of a record: base_ns + (ts_ns - first_ns), saturating. A corrupt
 * capture's timestamps can be anything (pcapng has 64-bit ones, a .rec any
 * number), and arrival times must neither overflow nor make the pacing's
 * arithmetic overflow: results stay within +-TRANSPORT_REPLAY_NS_MAX. */
#define TRANSPORT_REPLAY_NS_MAX (INT64_MAX / 4)
int64_t transport_replay_arrival_ns(int64_t base_ns, int64_t ts_ns, int64_t first_ns);
/* Seconds to ns, rounded, saturating at +-TRANSPORT_REPLAY_NS_MAX (NaN: 0). */
int64_t transport_replay_seconds_to_ns(double s);
/* Realtime pacing: sleeps until *arrival_ns (HMD_SUCCESS) or, when that is
 * more than timeout_ms away (timeout_ms >= 0), for timeout_ms (HMD_TIMEOUT).
 * A report more than TRANSPORT_REPLAY_GAP_MAX_NS ahead of the clock is a gap
 * in the capture (a pause, a corrupt timestamp): it is not slept but skipped,
 * counted in t->pacing_gaps_skipped and described in t->error; this and
 * every later arrival move back by the time skipped (*arrival_ns is the
 * moved one). Ten seconds: far longer than any USB or host stall, and short
 * enough that a user waiting on a replay notices nothing wrong. */
#define TRANSPORT_REPLAY_GAP_MAX_NS 10000000000LL
hmd_result transport_replay_pace(transport *t, hmd_pacing pacing, int64_t *arrival_ns,
                                 int timeout_ms);

/* Copies a queued report out, refusing (not cutting) one longer than cap. */
hmd_result transport_replay_deliver(transport *t, const transport_replay_entry *e,
                                    const uint8_t *data, uint8_t *buf, size_t cap,
                                    size_t *len_out, int64_t *arrival_ns);

hmd_result transport_replay_pcap_open(const transport_open_info *info, transport **out, char *err);
hmd_result transport_replay_rec_open(const transport_open_info *info, transport **out, char *err);

/* Test hook: the read-ahead of get_feature buffers at most this many bytes of
 * input reports before it stops buffering and re-reads them later. */
void transport_replay_pcap_set_readahead_max(transport *t, size_t bytes);

#endif
