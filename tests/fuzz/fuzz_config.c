/*
 * The config path on arbitrary bytes: the input as a zlib stream (inflate,
 * then parse what comes out) and the input as JSON directly. The JSON buffer
 * is exactly as long as the data, not NUL-terminated, as the contract says
 * parse must accept.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "vive/vive_config.h"

static void fuzz_check_desc(const vive_device_desc *d)
{
    /* The strings must be terminated within their arrays. */
    if (!memchr(d->info.model, 0, sizeof d->info.model) ||
        !memchr(d->info.serial, 0, sizeof d->info.serial) ||
        !memchr(d->info.mainboard_serial, 0, sizeof d->info.mainboard_serial))
        abort();
    if (d->edid_len > sizeof d->edid)
        abort();
    for (int i = 0; i < 3; i++)
        if (d->remap.src[i] < 0 || d->remap.src[i] > 2)
            abort();
}

static void fuzz_parse(const char *json, size_t len)
{
    char *copy = malloc(len ? len : 1);
    if (!copy)
        return;
    memcpy(copy, json, len);
    vive_device_desc *d = malloc(sizeof *d);
    if (d) {
        memset(d, 0xa5, sizeof *d); /* parse must not rely on a zeroed output */
        char err[256];
        if (vive_config_parse(copy, len, d, err, sizeof err) == HMD_SUCCESS) {
            fuzz_check_desc(d);
            int16_t acc[3] = {32767, -32768, 0}, gyro[3] = {1, -1, 32767};
            double a[3], g[3];
            uint32_t flags;
            vive_calibrate(d, acc, gyro, a, g, &flags);
            (void)vive_edid_refresh_hz(d->edid, d->edid_len);
        } else if (!memchr(err, 0, sizeof err)) {
            abort();
        }
        free(d);
    }
    free(copy);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static char json[VIVE_CONFIG_JSON_MAX + 1];
    size_t jlen = 0;
    char err[256];
    if (vive_config_inflate(data, size, json, sizeof json, &jlen, err, sizeof err) ==
        HMD_SUCCESS) {
        if (jlen > VIVE_CONFIG_JSON_MAX || json[jlen] != '\0')
            abort();
        fuzz_parse(json, jlen);
        /* Again into a buffer just too small, then exactly the text's size
         * (no room for the NUL): the limit paths, never a write past cap. */
        if (jlen > 0) {
            char *tight = malloc(jlen);
            size_t tlen = 0;
            if (tight) {
                if (vive_config_inflate(data, size, tight, jlen - 1, &tlen, err, sizeof err) !=
                    HMD_ERROR_SIZE_INSUFFICIENT)
                    abort();
                if (vive_config_inflate(data, size, tight, jlen, &tlen, err, sizeof err) !=
                        HMD_SUCCESS ||
                    tlen != jlen || memcmp(tight, json, jlen) != 0)
                    abort();
                free(tight);
            }
        }
    }
    fuzz_parse((const char *)data, size);
    (void)vive_edid_refresh_hz(data, size);
    return 0;
}
