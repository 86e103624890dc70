/*
 * What the capture harnesses share: the input is replayed from memory
 * (transport_open_replay with .data, driver/transport/replay_internal.h):
 * the same parsers as a file replay, without a file, a syscall or a copy
 * per input.
 */
#ifndef HMD_FUZZ_COMMON_H
#define HMD_FUZZ_COMMON_H

#include <stdint.h>
#include <stdlib.h>

#include "api/api_internal.h"

/* Opens a replay of data[0, size) in ctx (FAST pacing, the headset found by
 * traffic as for a file without a sidecar). `name` only names it in
 * messages. The result of the open, as hmd_device_open returns it. */
static hmd_result fuzz_open_buffer(hmd_context *ctx, const uint8_t *data, size_t size,
                                   const char *name, hmd_device **dev)
{
    static const uint8_t none[1];
    transport_open_info ti = {.path = name, .data = size ? data : none, .size = size,
                              .pacing = HMD_PACING_FAST};
    char err[TRANSPORT_ERROR_MAX] = "";
    transport *t = NULL;
    *dev = NULL;
    hmd_result r = transport_open_replay(&ti, &t, err);
    if (r != HMD_SUCCESS) {
        api_context *c = api_context_get(ctx);
        return c ? api_fail(c, r, "%s", err[0] ? err : hmd_result_string(r)) : r;
    }
    return api_device_open_on(ctx, t, dev);
}

#endif
