/*
 * The pcap/pcapng reader (and the usbmon decode, config read, pump behind
 * it) on an arbitrary capture, replayed from memory: open it, read every
 * sample, the vsyncs and the stats, close.
 */
#include <stdint.h>
#include <stdlib.h>

#include "fuzz_common.h"
#include "hmd/hmd.h"

#ifndef FUZZ_CAPTURE_NAME
#define FUZZ_CAPTURE_NAME "input.pcap"
#endif

/* Enough for any capture a fuzzer makes in one input, and a hard stop if the
 * stream ever fails to end (that would be a bug: the harness aborts). */
#define FUZZ_MAX_READS 1000000

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    hmd_context *ctx = NULL;
    if (hmd_context_create(NULL, &ctx) != HMD_SUCCESS)
        abort();
    hmd_device *dev = NULL;
    hmd_result r = fuzz_open_buffer(ctx, data, size, FUZZ_CAPTURE_NAME, &dev);
    if (r == HMD_SUCCESS) {
        hmd_device_info info = {.size = sizeof info};
        if (hmd_device_get_info(dev, &info) != HMD_SUCCESS)
            abort();
        static hmd_imu_sample s[256];
        static hmd_vsync_event v[64];
        uint32_t n = 0;
        uint64_t last_ticks = 0;
        int have = 0;
        for (int i = 0; i < FUZZ_MAX_READS; i++) {
            r = hmd_device_read_samples(dev, 0, 256, &n, s);
            if (n > 256)
                abort();
            for (uint32_t k = 0; k < n; k++) {
                /* The unwrapped count only ever goes forward. */
                if (have && s[k].ticks < last_ticks)
                    abort();
                last_ticks = s[k].ticks;
                have = 1;
            }
            uint32_t nv = 0;
            if (hmd_device_read_vsyncs(dev, 64, &nv, v) != HMD_SUCCESS || nv > 64)
                abort();
            if (r != HMD_SUCCESS && r != HMD_TIMEOUT)
                break;
            if (i == FUZZ_MAX_READS - 1)
                abort(); /* the stream never ended */
        }
        if (r >= 0 && r != HMD_END_OF_STREAM && r != HMD_TIMEOUT)
            abort();
        hmd_device_stats st = {.size = sizeof st};
        if (hmd_device_get_stats(dev, &st) != HMD_SUCCESS)
            abort();
        if (!(st.replay_progress >= 0.0 && st.replay_progress <= 1.0))
            abort();
        if (hmd_device_close(dev) != HMD_SUCCESS)
            abort();
    } else if (r >= 0 || !hmd_context_last_error(ctx)[0]) {
        abort(); /* a failed open must say why */
    }
    hmd_context_destroy(ctx);
    return 0;
}
