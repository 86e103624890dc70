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
        pthread_mutex_lock(&ctx->lock);
        vsnprintf(ctx->last_error, sizeof ctx->last_error, fmt, ap);
        pthread_mutex_unlock(&ctx->lock);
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
    if (pthread_mutex_init(&ctx->lock, NULL) != 0) {
        free(ctx);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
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
    pthread_mutex_destroy(&ctx->lock);
    free(ctx);
    return HMD_SUCCESS;
}

const char *hmd_context_last_error(const hmd_context *ctx)
{
    if (!api_context_valid(ctx))
        return "invalid context handle";
    return ctx->last_error;
}

hmd_result hmd_context_copy_last_error(hmd_context *ctx, char *buf, size_t cap)
{
    if (!api_context_valid(ctx))
        return HMD_ERROR_INVALID_HANDLE;
    if (!buf || cap == 0)
        return HMD_ERROR_INVALID_ARGUMENT;
    pthread_mutex_lock(&ctx->lock);
    snprintf(buf, cap, "%s", ctx->last_error);
    pthread_mutex_unlock(&ctx->lock);
    return HMD_SUCCESS;
}
