/*
 * Helpers both replay backends need: a decompressing FILE* for libpcap,
 * pacing onto CLOCK_MONOTONIC, and copying a report out.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <zlib.h>

#include "transport/replay_internal.h"

typedef struct gz_cookie {
    transport_replay_src *src;
    transport_replay_gz_status *status;
} gz_cookie;

static ssize_t gz_cookie_read(void *c, char *buf, size_t size)
{
    gz_cookie *k = c;
    if (size > (unsigned)INT32_MAX)
        size = INT32_MAX;
    int n = transport_replay_src_read(k->src, buf, (unsigned)size);
    k->status->progress = transport_replay_src_progress(k->src);
    int zerr = 0;
    const char *msg = transport_replay_src_error(k->src, &zerr);
    /* gzread reports a gzip stream cut short as a plain end of file
     * (Z_BUF_ERROR): remember it, or a cut capture would look complete. */
    if (n == 0 && zerr == Z_BUF_ERROR) {
        k->status->failed = 1;
        snprintf(k->status->message, sizeof k->status->message, "%s", msg);
        return 0;
    }
    if (n < 0) {
        k->status->failed = 1;
        snprintf(k->status->message, sizeof k->status->message, "%s",
                 zerr == Z_ERRNO ? strerror(errno) : msg);
        errno = EIO;
        return -1;
    }
    return n;
}

static int gz_cookie_close(void *c)
{
    gz_cookie *k = c;
    transport_replay_src_close(k->src);
    free(k);
    return 0;
}

FILE *transport_replay_gz_fopen(const char *path, const void *data, size_t size,
                                transport_replay_gz_status *status, char *err)
{
    memset(status, 0, sizeof *status);
    char shown[TRANSPORT_PATH_SHOWN + 1];
    transport_replay_shown_path(path, shown);
    gz_cookie *k = calloc(1, sizeof *k);
    if (!k) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: out of memory", shown);
        return NULL;
    }
    k->src = transport_replay_src_open(path, data, size, err);
    if (!k->src) {
        free(k);
        return NULL;
    }
    k->status = status;
    cookie_io_functions_t io = {.read = gz_cookie_read, .close = gz_cookie_close};
    FILE *f = fopencookie(k, "rb", io);
    if (!f) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: %s", shown, strerror(errno));
        transport_replay_src_close(k->src);
        free(k);
        return NULL;
    }
    /* libpcap freads 16-byte headers then small bodies: a large stdio buffer
     * turns those into few cookie calls. */
    setvbuf(f, NULL, _IOFBF, 64 * 1024);
    return f;
}

void transport_replay_shown_path(const char *path, char out[TRANSPORT_PATH_SHOWN + 1])
{
    size_t n = strlen(path);
    if (n <= TRANSPORT_PATH_SHOWN) {
        memcpy(out, path, n + 1);
        return;
    }
    memcpy(out, "...", 3);
    memcpy(out + 3, path + n - (TRANSPORT_PATH_SHOWN - 3), TRANSPORT_PATH_SHOWN - 3 + 1);
}

int64_t transport_replay_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int64_t clamp_ns(int64_t v)
{
    return v > TRANSPORT_REPLAY_NS_MAX ? TRANSPORT_REPLAY_NS_MAX
         : v < -TRANSPORT_REPLAY_NS_MAX ? -TRANSPORT_REPLAY_NS_MAX : v;
}

int64_t transport_replay_arrival_ns(int64_t base_ns, int64_t ts_ns, int64_t first_ns)
{
    /* Each operand clamped first, so neither step can overflow. */
    int64_t d = clamp_ns(clamp_ns(ts_ns) - clamp_ns(first_ns));
    return clamp_ns(clamp_ns(base_ns) + d);
}

int64_t transport_replay_seconds_to_ns(double s)
{
    double ns = s * 1e9;
    if (ns != ns)
        return 0;
    if (ns >= (double)TRANSPORT_REPLAY_NS_MAX)
        return TRANSPORT_REPLAY_NS_MAX;
    if (ns <= -(double)TRANSPORT_REPLAY_NS_MAX)
        return -TRANSPORT_REPLAY_NS_MAX;
    return llround(ns);
}

static void sleep_until_ns(int64_t t_ns)
{
    struct timespec ts = {.tv_sec = t_ns / 1000000000, .tv_nsec = t_ns % 1000000000};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
        ;
}

hmd_result transport_replay_pace(transport *t, hmd_pacing pacing, int64_t *arrival_io,
                                 int timeout_ms)
{
    if (pacing != HMD_PACING_REALTIME)
        return HMD_SUCCESS;
    int64_t now = transport_replay_now_ns();
    /* Both within +-TRANSPORT_REPLAY_NS_MAX, so neither difference overflows. */
    int64_t arrival_ns = *arrival_io - t->pacing_skipped_ns;
    if (arrival_ns - now > TRANSPORT_REPLAY_GAP_MAX_NS) {
        int64_t gap = arrival_ns - now;
        t->pacing_skipped_ns += gap;
        if (t->pacing_skipped_ns > TRANSPORT_REPLAY_NS_MAX)
            t->pacing_skipped_ns = TRANSPORT_REPLAY_NS_MAX;
        t->pacing_gaps_skipped++;
        snprintf(t->error, sizeof t->error,
                 "%s: record %llu: a gap of %.3f s in the capture, skipped in real-time pacing "
                 "(gaps over %lld s are)",
                 t->name, (unsigned long long)t->record + 1, (double)gap * 1e-9,
                 TRANSPORT_REPLAY_GAP_MAX_NS / 1000000000LL);
        arrival_ns = now;
    }
    *arrival_io = arrival_ns;
    if (timeout_ms >= 0 && arrival_ns - now > (int64_t)timeout_ms * 1000000) {
        sleep_until_ns(now + (int64_t)timeout_ms * 1000000);
        return HMD_TIMEOUT;
    }
    if (arrival_ns > now)
        sleep_until_ns(arrival_ns);
    return HMD_SUCCESS;
}

hmd_result transport_replay_deliver(transport *t, const transport_replay_entry *e,
                                    const uint8_t *data, uint8_t *buf, size_t cap,
                                    size_t *len_out, int64_t *arrival_ns)
{
    t->record = e->record;
    if (e->len > cap) {
        snprintf(t->error, sizeof t->error,
                 "%s: record %llu: report of %zu bytes does not fit the %zu-byte buffer",
                 t->name, (unsigned long long)e->record, e->len, cap);
        return HMD_ERROR_SIZE_INSUFFICIENT;
    }
    memcpy(buf, data, e->len);
    if (len_out)
        *len_out = e->len;
    if (arrival_ns)
        *arrival_ns = e->arrival_ns;
    return HMD_SUCCESS;
}
