/* Context: the root handle. It holds no device list on purpose: devices point
 * at their context, and the caller closes them before destroying it. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"

int api_context_valid(const hmd_context *ctx)
{
    return ctx && ctx->magic == API_CONTEXT_MAGIC;
}

hmd_result api_fail(hmd_context *ctx, hmd_result result, const char *fmt, ...)
{
    if (api_context_valid(ctx)) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(ctx->last_error, sizeof ctx->last_error, fmt, ap);
        va_end(ap);
    }
    return result;
}

hmd_result hmd_context_create(const hmd_context_create_info *info, hmd_context **out)
{
    if (!out)
        return HMD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    uint32_t wanted = info ? info->api_version : 0;
    /* Same major version only: minor versions only add calls. */
    if (wanted != 0 && (wanted >> 22) != HMD_VERSION_MAJOR)
        return HMD_ERROR_UNSUPPORTED;
    hmd_context *ctx = calloc(1, sizeof *ctx);
    if (!ctx)
        return HMD_ERROR_OUT_OF_MEMORY;
    ctx->magic = API_CONTEXT_MAGIC;
    ctx->api_version = wanted ? wanted : HMD_VERSION;
    *out = ctx;
    return HMD_SUCCESS;
}

hmd_result hmd_context_destroy(hmd_context *ctx)
{
    if (!api_context_valid(ctx))
        return HMD_ERROR_INVALID_HANDLE;
    ctx->magic = 0;
    free(ctx);
    return HMD_SUCCESS;
}

const char *hmd_context_last_error(const hmd_context *ctx)
{
    if (!api_context_valid(ctx))
        return "invalid context handle";
    return ctx->last_error;
}
