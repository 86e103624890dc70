/*
 * The bytes under a replay: a file through zlib's gzFile, or a caller's
 * buffer (see replay_internal.h). The buffer is read in place when plain and
 * inflated window by window when gzip, with gzread's rules: members one after
 * another are one stream, bytes after the last member that are not another
 * member are ignored, and a stream cut short is "unexpected end of file".
 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <zlib.h>

#include "transport/replay_internal.h"

#define SRC_FILE_BUFFER (256 * 1024) /* zlib's 8 KiB default makes inflate the bottleneck; */
                                     /* 256 KiB brings a replay close to zcat speed */
#define SRC_WINDOW (2 * SRC_FILE_BUFFER) /* inflated at once: what zlib's gzFile holds */

struct transport_replay_src {
    gzFile gz;                /* file; NULL for a buffer */
    long long file_size;
    const uint8_t *data;      /* buffer: the caller's bytes */
    size_t size;
    int inflating;            /* buffer starts with the gzip magic */
    z_stream zs;
    uint8_t *win;             /* inflated bytes [win_pos, win_len) not yet handed out */
    size_t win_pos, win_len;
    const uint8_t *direct;    /* plain buffer: [direct + pos, direct + size) */
    size_t pos;
    int zerr;                 /* Z_OK, Z_BUF_ERROR (cut short), Z_DATA_ERROR, Z_MEM_ERROR */
    int member_done;          /* the last inflate ended a gzip member */
    int ended;
    char message[128];
};

static const char *gz_reason(const char *gzerror_text)
{
    /* zlib's own messages hold no ": ", so the last one ends the path. */
    const char *p = gzerror_text, *q;
    while ((q = strstr(p, ": ")) != NULL)
        p = q + 2;
    return p;
}

static double gz_progress(gzFile gz, long long file_size)
{
    if (file_size <= 0)
        return 1.0;
    double p = (double)gzoffset(gz) / (double)file_size;
    return p < 0 ? 0 : p > 1 ? 1 : p;
}

static long long file_size_of(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (long long)st.st_size : 0;
}

static int is_gzip(const uint8_t *p, size_t n) { return n >= 2 && p[0] == 0x1f && p[1] == 0x8b; }

static int src_inflate_start(transport_replay_src *s)
{
    memset(&s->zs, 0, sizeof s->zs);
    s->zs.next_in = (Bytef *)s->data;
    s->zs.avail_in = s->size > UINT32_MAX ? UINT32_MAX : (uInt)s->size;
    return inflateInit2(&s->zs, 16 + MAX_WBITS);
}

transport_replay_src *transport_replay_src_open(const char *path, const void *data, size_t size,
                                                char *err)
{
    char shown[TRANSPORT_PATH_SHOWN + 1];
    transport_replay_shown_path(path, shown);
    transport_replay_src *s = calloc(1, sizeof *s);
    if (!s) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: out of memory", shown);
        return NULL;
    }
    if (data) {
        s->data = data;
        s->size = size;
        s->inflating = is_gzip(data, size);
        if (!s->inflating) {
            s->direct = data;
            return s;
        }
        if (!(s->win = malloc(SRC_WINDOW)) || src_inflate_start(s) != Z_OK) {
            snprintf(err, TRANSPORT_ERROR_MAX, "%s: out of memory", shown);
            free(s->win);
            free(s);
            return NULL;
        }
        return s;
    }
    errno = 0;
    s->gz = gzopen(path, "rb");
    if (!s->gz) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: %s", shown, errno ? strerror(errno) : "cannot open");
        free(s);
        return NULL;
    }
    gzbuffer(s->gz, SRC_FILE_BUFFER);
    s->file_size = file_size_of(path);
    return s;
}

static void src_fail(transport_replay_src *s, int zerr, const char *msg)
{
    s->zerr = zerr;
    snprintf(s->message, sizeof s->message, "%s", msg);
}

static int src_failed(const transport_replay_src *s) { return s->zerr && s->zerr != Z_BUF_ERROR; }

/* Refills the window of a gzip buffer, as zlib's gz_fetch fills its output
 * buffer: inflate until the window is full or a member ends; a stream cut
 * short keeps what came before the cut, corrupt data loses the window. 1 with
 * bytes, 0 at the end or on error. */
static int src_refill(transport_replay_src *s)
{
    s->win_pos = s->win_len = 0;
    if (s->ended || s->zerr)
        return 0;
    if (s->member_done) {
        /* Another member follows, or the stream is over (what follows is ignored). */
        if (!is_gzip(s->zs.next_in, s->zs.avail_in)) {
            s->ended = 1;
            return 0;
        }
        inflateReset(&s->zs);
        s->member_done = 0;
    }
    s->zs.next_out = s->win;
    s->zs.avail_out = SRC_WINDOW;
    int rc = Z_OK;
    do {
        if (s->zs.avail_in == 0) {
            src_fail(s, Z_BUF_ERROR, "unexpected end of file");
            break;
        }
        rc = inflate(&s->zs, Z_NO_FLUSH);
        if (rc == Z_MEM_ERROR || rc == Z_DATA_ERROR || rc == Z_NEED_DICT || rc == Z_STREAM_ERROR) {
            src_fail(s, rc == Z_MEM_ERROR ? Z_MEM_ERROR : Z_DATA_ERROR,
                     s->zs.msg ? s->zs.msg : "compressed data error");
            return 0;
        }
    } while (s->zs.avail_out && rc != Z_STREAM_END);
    s->member_done = rc == Z_STREAM_END;
    s->win_len = SRC_WINDOW - s->zs.avail_out;
    return s->win_len > 0;
}

int transport_replay_src_read(transport_replay_src *s, void *buf, unsigned n)
{
    if (s->gz)
        return gzread(s->gz, buf, n);
    if (s->direct) {
        size_t k = s->size - s->pos < n ? s->size - s->pos : n;
        memcpy(buf, s->direct + s->pos, k);
        s->pos += k;
        return (int)k;
    }
    size_t got = 0;
    while (got < n && (s->win_pos < s->win_len || src_refill(s))) {
        size_t k = s->win_len - s->win_pos < n - got ? s->win_len - s->win_pos : n - got;
        memcpy((uint8_t *)buf + got, s->win + s->win_pos, k);
        s->win_pos += k;
        got += k;
    }
    /* As gzread: corrupt data fails the whole call; a cut keeps what came before. */
    return src_failed(s) ? -1 : (int)got;
}

char *transport_replay_src_gets(transport_replay_src *s, char *buf, int n)
{
    if (s->gz)
        return gzgets(s->gz, buf, n);
    if (n < 1)
        return NULL;
    size_t got = 0;
    int nl = 0;
    while (!nl && got + 1 < (size_t)n) {
        const uint8_t *p;
        size_t avail;
        if (s->direct) {
            p = s->direct + s->pos;
            avail = s->size - s->pos;
        } else {
            if (s->win_pos == s->win_len && !src_refill(s))
                break;
            p = s->win + s->win_pos;
            avail = s->win_len - s->win_pos;
        }
        if (avail == 0)
            break;
        size_t k = (size_t)n - 1 - got < avail ? (size_t)n - 1 - got : avail;
        const uint8_t *e = memchr(p, '\n', k);
        if (e) {
            k = (size_t)(e - p) + 1;
            nl = 1;
        }
        memcpy(buf + got, p, k);
        got += k;
        if (s->direct)
            s->pos += k;
        else
            s->win_pos += k;
    }
    buf[got] = '\0';
    return got && !src_failed(s) ? buf : NULL; /* as gzgets */
}

const char *transport_replay_src_error(transport_replay_src *s, int *zerr)
{
    if (s->gz)
        return gz_reason(gzerror(s->gz, zerr));
    *zerr = s->zerr;
    return s->zerr ? s->message : "";
}

int transport_replay_src_rewind(transport_replay_src *s)
{
    if (s->gz)
        return gzrewind(s->gz);
    s->pos = 0;
    if (s->inflating) {
        inflateEnd(&s->zs);
        s->win_pos = s->win_len = 0;
        s->zerr = s->ended = s->member_done = 0;
        if (src_inflate_start(s) != Z_OK) {
            src_fail(s, Z_MEM_ERROR, "out of memory");
            return -1;
        }
    }
    return 0;
}

double transport_replay_src_progress(transport_replay_src *s)
{
    if (s->gz)
        return gz_progress(s->gz, s->file_size);
    if (s->size == 0)
        return 1.0;
    size_t used = s->direct ? s->pos : s->size - s->zs.avail_in;
    return (double)used / (double)s->size;
}

void transport_replay_src_close(transport_replay_src *s)
{
    if (!s)
        return;
    if (s->gz)
        gzclose_r(s->gz);
    if (s->inflating)
        inflateEnd(&s->zs);
    free(s->win);
    free(s);
}
