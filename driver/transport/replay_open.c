/*
 * transport_open_replay: pick the backend by content, not by file name, so a
 * renamed or gzip'd capture still opens (a file's or a buffer's alike).
 */
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <zlib.h>

#include "transport/replay_internal.h"

static int is_pcap_magic(const uint8_t m[4])
{
    static const uint8_t magics[][4] = {
        {0xd4, 0xc3, 0xb2, 0xa1}, {0xa1, 0xb2, 0xc3, 0xd4}, /* pcap, microseconds */
        {0x4d, 0x3c, 0xb2, 0xa1}, {0xa1, 0xb2, 0x3c, 0x4d}, /* pcap, nanoseconds */
        {0x0a, 0x0d, 0x0d, 0x0a},                           /* pcapng section header */
    };
    for (size_t i = 0; i < sizeof magics / sizeof magics[0]; i++)
        if (!memcmp(m, magics[i], 4))
            return 1;
    return 0;
}

/* A libsurvive recording starts with a timestamp: a digit, possibly after
 * blank lines. */
static int looks_like_rec(const uint8_t *b, size_t n)
{
    size_t i = 0;
    while (i < n && (b[i] == '\n' || b[i] == '\r' || b[i] == ' ' || b[i] == '\t'))
        i++;
    return i < n && b[i] >= '0' && b[i] <= '9';
}

hmd_result transport_open_replay(const transport_open_info *info, transport **out, char *err)
{
    if (!out || !err)
        return HMD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    err[0] = '\0';
    if (!info || !info->path) {
        snprintf(err, TRANSPORT_ERROR_MAX, "replay: no capture path given");
        return HMD_ERROR_INVALID_ARGUMENT;
    }
    const char *path = info->path;
    char shown[TRANSPORT_PATH_SHOWN + 1];
    transport_replay_shown_path(path, shown);
    uint8_t raw[2];
    size_t nraw = info->data ? (info->size < sizeof raw ? info->size : sizeof raw) : 0;
    if (info->data)
        memcpy(raw, info->data, nraw);
    FILE *f = info->data ? NULL : fopen(path, "rb");
    if (!info->data && !f) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: %s", shown, strerror(errno));
        return HMD_ERROR_IO;
    }
    if (f) {
        struct stat st;
        if (fstat(fileno(f), &st) == 0 && S_ISDIR(st.st_mode)) {
            fclose(f);
            snprintf(err, TRANSPORT_ERROR_MAX, "%s: is a directory, not a capture file", shown);
            return HMD_ERROR_IO;
        }
        nraw = fread(raw, 1, sizeof raw, f);
        int read_errno = ferror(f) ? errno : 0;
        fclose(f);
        if (read_errno) {
            snprintf(err, TRANSPORT_ERROR_MAX, "%s: %s", shown, strerror(read_errno));
            return HMD_ERROR_IO;
        }
    }
    if (nraw == 0) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: empty file", shown);
        return HMD_ERROR_FILE_FORMAT;
    }
    int gzipped = nraw == 2 && raw[0] == 0x1f && raw[1] == 0x8b;

    /* gzread passes plain files through, so one read path peeks at both. */
    uint8_t head[64];
    int n = 0;
    transport_replay_src *src = transport_replay_src_open(path, info->data, info->size, err);
    if (src) {
        n = transport_replay_src_read(src, head, sizeof head);
        transport_replay_src_close(src);
    }
    if (n <= 0) {
        snprintf(err, TRANSPORT_ERROR_MAX, "%s: %s", shown,
                 gzipped ? "gzip data is empty or corrupt" : "cannot read");
        return gzipped ? HMD_ERROR_FILE_FORMAT : HMD_ERROR_IO;
    }
    if (n >= 4 && is_pcap_magic(head))
        return transport_replay_pcap_open(info, out, err);
    if (looks_like_rec(head, (size_t)n))
        return transport_replay_rec_open(info, out, err);
    snprintf(err, TRANSPORT_ERROR_MAX,
             "%s: not a capture (magic %02x %02x %02x %02x%s is neither pcap, pcapng nor a "
             "libsurvive recording)",
             shown, head[0], n > 1 ? head[1] : 0, n > 2 ? head[2] : 0, n > 3 ? head[3] : 0,
             gzipped ? " after gunzip" : "");
    return HMD_ERROR_FILE_FORMAT;
}
