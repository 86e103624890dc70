/*
 * The API over a transport whose every answer is fuzzed: reports of any
 * length and id, timeouts, errors (device lost, I/O, bad lines, oversized
 * reports), arrival jumps in both directions, the end of the stream; and,
 * when the first byte asks for it, the config read's feature replies too.
 * No files: the device is opened with api_device_open_on, so this reaches
 * the pump and the config read much faster than the capture harnesses.
 *
 * Input: u8 mode, then ops. mode & 1: feature replies come from the input
 * (else the synthetic Vive's config is served, so the stream is reached).
 * Each op is a byte: op % 8 = 0..3 a report {u8 len, len bytes} (0: an IMU
 * report of exactly 52 bytes, the id forced), 4 timeout, 5 an error (next
 * byte picks which), 6 an arrival jump (next byte, signed, in 10 ms steps),
 * 7 the end of the stream. The calls on the device are picked by op >> 3.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/api_internal.h"
#include "synth_config.h"

typedef struct fz_tp {
    transport base;
    const uint8_t *data;
    size_t size, off;
    int feature_from_input;
    int64_t t_ns;
    size_t cfg_next;
    int lost;
} fz_tp;

static uint8_t *fz_cfg;
static size_t fz_ncfg;

static int fz_byte(fz_tp *f, uint8_t *b)
{
    if (f->off >= f->size)
        return 0;
    *b = f->data[f->off++];
    return 1;
}

static hmd_result fz_read_input(transport *t, int timeout_ms, uint8_t *buf, size_t cap,
                                size_t *len_out, int64_t *arrival_ns)
{
    (void)timeout_ms;
    fz_tp *f = (fz_tp *)t;
    *len_out = 0;
    if (f->lost) /* a lost device stays lost */
        return HMD_ERROR_DEVICE_LOST;
    for (;;) {
        uint8_t op, b;
        if (!fz_byte(f, &op))
            return HMD_END_OF_STREAM;
        f->t_ns += 1000000;
        switch (op & 7) {
        case 0:
        case 1:
        case 2:
        case 3: {
            size_t len = 0;
            if ((op & 7) == 0) {
                len = VIVE_REPORT_IMU_LEN;
            } else {
                if (!fz_byte(f, &b))
                    return HMD_END_OF_STREAM;
                len = b;
            }
            if (len > cap)
                return HMD_ERROR_RECORD_TOO_LONG;
            size_t have = f->size - f->off < len ? f->size - f->off : len;
            memset(buf, 0, len);
            memcpy(buf, f->data + f->off, have);
            f->off += have;
            if ((op & 7) == 0)
                buf[0] = VIVE_REPORT_IMU;
            *len_out = len;
            *arrival_ns = f->t_ns;
            t->record++;
            return HMD_SUCCESS;
        }
        case 4:
            return HMD_TIMEOUT;
        case 5: {
            static const hmd_result errs[] = {HMD_ERROR_DEVICE_LOST, HMD_ERROR_IO,
                                              HMD_ERROR_BAD_LINE, HMD_ERROR_RECORD_TOO_LONG,
                                              HMD_ERROR_TRUNCATED, HMD_ERROR_SIZE_INSUFFICIENT};
            b = 0;
            fz_byte(f, &b);
            hmd_result r = errs[b % (sizeof errs / sizeof errs[0])];
            snprintf(t->error, sizeof t->error, "%s: fuzzed error %d", t->name, (int)r);
            if (r == HMD_ERROR_DEVICE_LOST)
                f->lost = 1;
            return r;
        }
        case 6:
            b = 0;
            fz_byte(f, &b);
            f->t_ns += (int64_t)(int8_t)b * 10000000;
            continue;
        default:
            return HMD_END_OF_STREAM;
        }
    }
}

static hmd_result fz_get_feature(transport *t, uint8_t id, uint8_t *buf, size_t cap,
                                 size_t *len_out)
{
    fz_tp *f = (fz_tp *)t;
    *len_out = 0;
    if (f->feature_from_input) {
        uint8_t len;
        if (!fz_byte(f, &len) || len == 0xff)
            return HMD_ERROR_UNSUPPORTED;
        if (len > cap)
            return HMD_ERROR_SIZE_INSUFFICIENT;
        size_t have = f->size - f->off < len ? f->size - f->off : len;
        memset(buf, 0, len);
        memcpy(buf, f->data + f->off, have);
        f->off += have;
        if (len)
            buf[0] = (buf[0] & 1) ? id : buf[0]; /* mostly the right id */
        *len_out = len;
        return HMD_SUCCESS;
    }
    if (cap < 64)
        return HMD_ERROR_SIZE_INSUFFICIENT;
    if (id == VIVE_REPORT_CONFIG_START) {
        memset(buf, 0, 64);
        buf[0] = id;
        *len_out = 64;
        f->cfg_next = 0;
        return HMD_SUCCESS;
    }
    if (id == VIVE_REPORT_CONFIG_READ && f->cfg_next < fz_ncfg) {
        memcpy(buf, fz_cfg + 64 * f->cfg_next++, 64);
        *len_out = 64;
        return HMD_SUCCESS;
    }
    return HMD_ERROR_UNSUPPORTED;
}

static hmd_result fz_send_feature(transport *t, const uint8_t *buf, size_t len)
{
    (void)t, (void)buf, (void)len;
    return HMD_SUCCESS;
}

static void fz_close(transport *t) { free(t); }

static const transport_ops fz_ops = {fz_read_input, fz_get_feature, fz_send_feature, fz_close};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!fz_cfg) {
        char *json = synth_config_json(1);
        char err[256];
        if (!json || synth_config_reports(json, &fz_cfg, &fz_ncfg, err, sizeof err) != 0)
            abort();
        free(json);
    }
    if (size < 1)
        return 0;
    hmd_context *ctx = NULL;
    if (hmd_context_create(NULL, &ctx) != HMD_SUCCESS)
        abort();
    fz_tp *f = calloc(1, sizeof *f);
    if (!f)
        abort();
    f->base.ops = &fz_ops;
    strcpy(f->base.name, "fuzz-transport");
    f->data = data + 1;
    f->size = size - 1;
    f->feature_from_input = data[0] & 1;
    f->t_ns = 1000000000;
    hmd_device *dev = NULL;
    hmd_result r = api_device_open_on(ctx, &f->base, &dev);
    if (r != HMD_SUCCESS) {
        if (dev || !hmd_context_last_error(ctx)[0])
            abort();
        hmd_context_destroy(ctx);
        return 0;
    }
    static hmd_imu_sample s[512];
    static hmd_vsync_event v[64];
    static const uint32_t caps[4] = {1, 3, 64, 512};
    uint64_t delivered = 0;
    hmd_result last = HMD_SUCCESS;
    for (int i = 0; i < 100000; i++) {
        size_t at = f->off < f->size ? f->off : 0;
        uint8_t pick = f->size ? f->data[at] >> 3 : 0;
        uint32_t n = 0;
        r = hmd_device_read_samples(dev, 0, caps[pick & 3], &n, s);
        if (n > caps[pick & 3])
            abort();
        delivered += n;
        if (pick & 4) {
            uint32_t nv = 0;
            if (hmd_device_read_vsyncs(dev, 64, &nv, v) != HMD_SUCCESS || nv > 64)
                abort();
        }
        if (pick & 8) {
            hmd_device_stats st = {.size = sizeof st};
            if (hmd_device_get_stats(dev, &st) != HMD_SUCCESS || st.samples < delivered)
                abort();
        }
        if (r < 0 && last < 0 && r != last)
            abort(); /* a fatal error is sticky: the same one each time */
        if (r < 0 || r == HMD_END_OF_STREAM) {
            if (last == r)
                break;
            last = r;
        }
    }
    hmd_device_stats st = {.size = sizeof st};
    if (hmd_device_get_stats(dev, &st) != HMD_SUCCESS || st.samples < delivered)
        abort();
    if (hmd_device_close(dev) != HMD_SUCCESS)
        abort();
    hmd_context_destroy(ctx);
    return 0;
}
