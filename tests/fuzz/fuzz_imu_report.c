/*
 * Input-report decoders (0x20 IMU, 0x25 light capture, 0x03 status, 0x01
 * ranges) on arbitrary bytes. The input is a sequence of records
 * {u8 kind, u8 len, len bytes}; the IMU state persists across the records of
 * one input, so seq wraps, gaps, stale runs and resyncs are reached.
 * Every record is also fed, as it is, to each decoder.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "vive/vive_reports.h"

static void fuzz_check_imu(hmd_result r, const vive_raw_sample *out, int n)
{
    if (r == HMD_SUCCESS && (n < 0 || n > 3))
        abort();
    if (r != HMD_SUCCESS && n != 0)
        abort();
    volatile uint32_t sink = 0;
    for (int i = 0; i < n; i++)
        sink += out[i].ticks + out[i].seq + (uint16_t)out[i].acc[0];
    (void)sink;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    vive_imu_state st;
    memset(&st, 0, sizeof st);
    vive_tick_unwrap u;
    memset(&u, 0, sizeof u);
    size_t off = 0;
    while (off + 2 <= size) {
        uint8_t kind = data[off];
        size_t len = data[off + 1];
        off += 2;
        if (len > size - off)
            len = size - off;
        /* An exact-size heap copy, so ASan sees a read one past the report. */
        uint8_t *rep = malloc(len ? len : 1);
        if (!rep)
            return 0;
        memcpy(rep, data + off, len);
        off += len;

        vive_raw_sample out[3];
        int n = -1;
        switch (kind & 3) {
        case 0: { /* force a well-formed IMU header so decoding goes deep */
            uint8_t imu[VIVE_REPORT_IMU_LEN] = {VIVE_REPORT_IMU};
            memcpy(imu + 1, rep, len < sizeof imu - 1 ? len : sizeof imu - 1);
            hmd_result r = vive_decode_imu(&st, imu, sizeof imu, out, &n);
            fuzz_check_imu(r, out, n);
            for (int i = 0; r == HMD_SUCCESS && i < n; i++)
                (void)vive_tick_unwrap_push(&u, out[i].ticks);
            break;
        }
        case 1: {
            hmd_result r = vive_decode_imu(&st, rep, len, out, &n);
            fuzz_check_imu(r, out, n);
            break;
        }
        case 2: {
            vive_lightcap_result lc;
            if (vive_decode_lightcap(rep, len, &lc) == HMD_SUCCESS &&
                (lc.vsync_count < 0 || lc.vsync_count > 9 || lc.pulse_count < 0))
                abort();
            break;
        }
        default: {
            vive_status s;
            vive_ranges rg;
            (void)vive_decode_status(rep, len, &s);
            (void)vive_decode_ranges(rep, len, &rg);
            break;
        }
        }
        free(rep);
    }

    /* The whole input as one report, to every decoder. */
    vive_imu_state st2;
    memset(&st2, 0, sizeof st2);
    vive_raw_sample out[3];
    int n = -1;
    fuzz_check_imu(vive_decode_imu(&st2, data, size, out, &n), out, n);
    vive_lightcap_result lc;
    (void)vive_decode_lightcap(data, size, &lc);
    vive_status s;
    (void)vive_decode_status(data, size, &s);
    vive_ranges rg;
    (void)vive_decode_ranges(data, size, &rg);
    return 0;
}
