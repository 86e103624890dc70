/*
 * vive_config_read: the config read over a transport (PROTOCOL.md 3).
 *
 * GET_FEATURE 0x10 starts it; each GET_FEATURE 0x11 returns
 * {u8 0x11; u8 len; u8 payload[62]} until len == 0. The device decides how
 * long this goes on, so every way it can go wrong ends the loop: a failed
 * reply (a replay that ran out), a malformed one, the 16 KiB size limit, and
 * a hard cap on the number of chunks (a device answering len 1 forever).
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "vive/vive_config.h"

#define VIVE_CONFIG_CHUNK_MAX 62
/* 16 KiB / 62 = 265 full chunks; the cap leaves room for a few short ones. */
#define VIVE_CONFIG_MAX_CHUNKS 300

static const char *vive_transport_error(const transport *t)
{
    return t->error[0] ? t->error : "no detail";
}

/* Reads the zlib stream into z (VIVE_CONFIG_ZLIB_MAX bytes). */
static hmd_result vive_read_chunks(transport *t, uint8_t *z, size_t *zlen, char *err,
                                   size_t err_cap)
{
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t n = 0, got = 0;
    *zlen = 0;
    hmd_result r = transport_get_feature(t, VIVE_REPORT_CONFIG_START, buf, sizeof buf, &n);
    if (r != HMD_SUCCESS)
        return vive_fail(HMD_ERROR_CONFIG_INCOMPLETE, err, err_cap,
                              "config read could not start: feature 0x10 failed (%d: %s)", r,
                              vive_transport_error(t));
    for (int chunk = 0; chunk < VIVE_CONFIG_MAX_CHUNKS; chunk++) {
        r = transport_get_feature(t, VIVE_REPORT_CONFIG_READ, buf, sizeof buf, &n);
        if (r != HMD_SUCCESS)
            return vive_fail(HMD_ERROR_CONFIG_INCOMPLETE, err, err_cap,
                                  "config read never completed after %d chunks (%zu bytes; "
                                  "feature 0x11 failed: %d: %s)",
                                  chunk, got, r, vive_transport_error(t));
        if (n < 2 || n > sizeof buf || buf[0] != VIVE_REPORT_CONFIG_READ)
            return vive_fail(HMD_ERROR_BAD_REPORT, err, err_cap,
                                  "config chunk %d is not a 0x11 reply (%zu bytes, id 0x%02x)",
                                  chunk + 1, n, n ? buf[0] : 0);
        size_t len = buf[1];
        if (len == 0) {
            *zlen = got;
            return HMD_SUCCESS;
        }
        if (len > VIVE_CONFIG_CHUNK_MAX || n < 2 + len)
            return vive_fail(HMD_ERROR_BAD_REPORT, err, err_cap,
                                  "config chunk %d claims %zu payload bytes; a chunk holds at "
                                  "most %d and the reply has %zu",
                                  chunk + 1, len, VIVE_CONFIG_CHUNK_MAX, n < 2 ? 0 : n - 2);
        if (got + len > VIVE_CONFIG_ZLIB_MAX)
            return vive_fail(HMD_ERROR_CONFIG_INCOMPLETE, err, err_cap,
                                  "config read never completed: over the %d-byte limit after "
                                  "%d chunks",
                                  VIVE_CONFIG_ZLIB_MAX, chunk + 1);
        for (size_t i = 0; i < len; i++)
            z[got + i] = buf[2 + i];
        got += len;
    }
    return vive_fail(HMD_ERROR_CONFIG_INCOMPLETE, err, err_cap,
                          "config read never completed after %d chunks (%zu bytes, no end "
                          "marker)",
                          VIVE_CONFIG_MAX_CHUNKS, got);
}

/* The ranges are optional: the libsurvive recordings and some replays have
 * no 0x01 reply, and then PROTOCOL.md's n = 1 defaults stand. A reply that is
 * there but malformed is treated the same: the defaults are what every known
 * headset uses, a misread range would scale every sample wrong. */
static void vive_read_ranges(transport *t, vive_device_desc *out)
{
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t n = 0;
    vive_ranges rg;
    if (transport_get_feature(t, VIVE_REPORT_RANGES, buf, sizeof buf, &n) == HMD_SUCCESS &&
        n <= sizeof buf && vive_decode_ranges(buf, n, &rg) == HMD_SUCCESS)
        vive_config_apply_ranges(out, &rg, 1);
}

hmd_result vive_config_read(transport *t, vive_device_desc *out, char *err, size_t err_cap)
{
    if (err && err_cap)
        err[0] = '\0';
    if (!t || !out)
        return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap,
                              "config read: no transport or no output");
    /* Heap, not stack: 80 KiB is a lot for a thread someone else created. */
    uint8_t *z = malloc(VIVE_CONFIG_ZLIB_MAX);
    char *json = malloc(VIVE_CONFIG_JSON_MAX + 1);
    hmd_result r;
    if (!z || !json) {
        r = vive_fail(HMD_ERROR_OUT_OF_MEMORY, err, err_cap, "config read: out of memory");
        goto done;
    }
    size_t zlen = 0, jlen = 0;
    if ((r = vive_read_chunks(t, z, &zlen, err, err_cap)) != HMD_SUCCESS)
        goto done;
    if ((r = vive_config_inflate(z, zlen, json, VIVE_CONFIG_JSON_MAX + 1, &jlen, err, err_cap)) !=
        HMD_SUCCESS)
        goto done;
    if ((r = vive_config_parse(json, jlen, out, err, err_cap)) != HMD_SUCCESS)
        goto done;
    vive_read_ranges(t, out);
done:
    free(z);
    free(json);
    return r;
}
