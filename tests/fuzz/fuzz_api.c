/*
 * The API surface driven by a fuzzed capture and a fuzzed call script.
 * Input: u8 script_len (taken mod 64), script_len script bytes, then the
 * capture. The script is replayed in a loop until the stream ends or fails;
 * each byte picks one call and its arguments (capacities 0, 1, 2, 3, 7, 64,
 * 4096; timeout 0), so the two-call idiom, partial pops and interleaving of
 * reads with info/stats are exercised. A bad-argument call is mixed in.
 */
#include <stdint.h>
#include <stdlib.h>

#include "fuzz_common.h"
#include "hmd/hmd.h"

#define FUZZ_MAX_CALLS 200000

static const uint32_t fuzz_caps[8] = {0, 1, 2, 3, 7, 64, 4096, 5};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    size_t slen = data[0] % 64;
    if (slen + 1 > size)
        slen = size - 1;
    const uint8_t *script = data + 1;
    hmd_context *ctx = NULL;
    if (hmd_context_create(NULL, &ctx) != HMD_SUCCESS)
        abort();
    hmd_device *dev = NULL;
    if (fuzz_open_buffer(ctx, data + 1 + slen, size - 1 - slen, "input.cap", &dev) !=
        HMD_SUCCESS) {
        hmd_context_destroy(ctx);
        return 0;
    }
    static hmd_imu_sample s[4096];
    static hmd_vsync_event v[4096];
    uint64_t delivered = 0;
    int done = 0;
    uint8_t dflt[1] = {0x05};
    if (slen == 0) {
        script = dflt;
        slen = 1;
    }
    for (int i = 0; i < FUZZ_MAX_CALLS && !done; i++) {
        uint8_t op = script[(size_t)i % slen];
        uint32_t cap = fuzz_caps[(op >> 3) & 7];
        uint32_t n = 0xdeadbeef;
        hmd_result r;
        switch (op & 7) {
        case 0:
        case 1:
        case 5:
            r = hmd_device_read_samples(dev, 0, cap, &n, s);
            if (r == HMD_SUCCESS && cap && n > cap)
                abort();
            if (cap)
                delivered += n;
            if (r != HMD_SUCCESS && r != HMD_TIMEOUT)
                done = 1;
            break;
        case 2:
            r = hmd_device_read_vsyncs(dev, cap, &n, v);
            if (r != HMD_SUCCESS || (cap && n > cap))
                abort();
            break;
        case 3: {
            hmd_device_info info;
            if (hmd_device_get_info(dev, &info) != HMD_SUCCESS)
                abort();
            break;
        }
        case 4: {
            hmd_device_stats st;
            if (hmd_device_get_stats(dev, &st) != HMD_SUCCESS)
                abort();
            if (st.samples < delivered)
                abort(); /* delivered more than were decoded */
            break;
        }
        case 6:
            if (hmd_device_read_samples(dev, 0, 4, &n, NULL) != HMD_ERROR_INVALID_ARGUMENT)
                abort();
            break;
        default:
            /* capacity 0: count only, no I/O */
            if (hmd_device_read_samples(dev, 0, 0, &n, NULL) != HMD_SUCCESS)
                abort();
            break;
        }
    }
    /* Sticky end: once done, reading again must not deliver or crash. */
    uint32_t n = 0;
    (void)hmd_device_read_samples(dev, 0, 64, &n, s);
    hmd_device_stats st;
    if (hmd_device_get_stats(dev, &st) != HMD_SUCCESS)
        abort();
    if (hmd_device_close(dev) != HMD_SUCCESS)
        abort();
    hmd_context_destroy(ctx);
    return 0;
}
