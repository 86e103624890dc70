/*
 * vive_config_inflate: the config's zlib stream -> JSON text, with limits.
 *
 * The limits (16 KiB in, 64 KiB out, PROTOCOL.md 3) are what a real headset
 * sends with room to spare; anything bigger is not a config and must not make
 * us allocate or loop on the device's word.
 */
#include <stdarg.h>
#include <stdio.h>
#include <zlib.h>

#include "vive/vive_config.h"

/* Writes a NUL after the text when json_cap leaves room for it, so a caller
 * passing VIVE_CONFIG_JSON_MAX + 1 bytes gets a C string. */
hmd_result vive_config_inflate(const uint8_t *z, size_t zlen, char *json, size_t json_cap,
                               size_t *json_len, char *err, size_t err_cap)
{
    if (json_len)
        *json_len = 0;
    if (!z || !json || !json_len)
        return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap,
                                 "config: inflate called without a buffer");
    if (zlen > VIVE_CONFIG_ZLIB_MAX)
        return vive_fail(HMD_ERROR_CONFIG_CORRUPT, err, err_cap,
                                 "config: zlib stream is %zu bytes, over the %d-byte limit", zlen,
                                 VIVE_CONFIG_ZLIB_MAX);
    if (zlen == 0)
        return vive_fail(HMD_ERROR_CONFIG_INCOMPLETE, err, err_cap,
                                 "config: zlib stream is empty");
    size_t limit = json_cap < VIVE_CONFIG_JSON_MAX ? json_cap : VIVE_CONFIG_JSON_MAX;

    z_stream s = {0};
    if (inflateInit(&s) != Z_OK)
        return vive_fail(HMD_ERROR_OUT_OF_MEMORY, err, err_cap,
                                 "config: zlib could not initialise");
    s.next_in = (Bytef *)(uintptr_t)z; /* zlib's API is not const-correct */
    s.avail_in = (uInt)zlen;
    s.next_out = (Bytef *)json;
    s.avail_out = (uInt)limit;

    /* One call inflates everything that fits: input and output are whole. */
    int zr = inflate(&s, Z_FINISH);
    size_t produced = limit - s.avail_out;
    const char *msg = s.msg ? s.msg : "no detail";
    hmd_result r = HMD_SUCCESS;
    if (zr == Z_STREAM_END) {
        /* Bytes after the end of the stream (chunk padding) are ignored. */
    } else if (zr == Z_DATA_ERROR || zr == Z_NEED_DICT || zr == Z_STREAM_ERROR) {
        r = vive_fail(HMD_ERROR_CONFIG_CORRUPT, err, err_cap,
                              "config: zlib stream is corrupt (%s, after %zu of %zu bytes)",
                              zr == Z_NEED_DICT ? "needs a preset dictionary" : msg,
                              zlen - s.avail_in, zlen);
    } else if (zr == Z_MEM_ERROR) {
        r = vive_fail(HMD_ERROR_OUT_OF_MEMORY, err, err_cap,
                              "config: out of memory inflating");
    } else if (s.avail_out == 0) {
        /* Output full before the stream ended. */
        if (limit == VIVE_CONFIG_JSON_MAX)
            r = vive_fail(HMD_ERROR_CONFIG_INVALID, err, err_cap,
                                  "config: JSON inflates past the %d-byte limit",
                                  VIVE_CONFIG_JSON_MAX);
        else
            r = vive_fail(HMD_ERROR_SIZE_INSUFFICIENT, err, err_cap,
                                  "config: JSON does not fit the %zu-byte buffer", json_cap);
    } else {
        /* Z_BUF_ERROR with input used up: the stream was cut. */
        r = vive_fail(HMD_ERROR_CONFIG_INCOMPLETE, err, err_cap,
                              "config: zlib stream ends early (%zu bytes in, %zu bytes of JSON "
                              "out, no end marker)",
                              zlen, produced);
    }
    inflateEnd(&s);
    if (r != HMD_SUCCESS)
        return r;
    *json_len = produced;
    if (produced < json_cap)
        json[produced] = '\0';
    return HMD_SUCCESS;
}
