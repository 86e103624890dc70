/* Context: the root handle. Its devices are listed through the handle table
 * (ctx->devices), so destroying a context closes the devices still open on
 * it (their handles then answer HMD_ERROR_INVALID_HANDLE) at the cost of
 * those devices, not of the table. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"

hmd_result api_fail(api_context *ctx, hmd_result result, const char *fmt, ...)
{
    if (ctx) {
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
    /* Same major version only: minor versions add calls, and a struct that
     * grows carries its size (hmd_tracking_config, hmd_pose_ext), so an
     * older caller's is refused or read as far as it goes, never past. */
    if (wanted != 0 && (wanted >> 22) != HMD_VERSION_MAJOR)
        return HMD_ERROR_UNSUPPORTED;
    api_context *ctx = calloc(1, sizeof *ctx);
    if (!ctx)
        return HMD_ERROR_OUT_OF_MEMORY;
    if (pthread_mutex_init(&ctx->lock, NULL) != 0) {
        free(ctx);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    ctx->api_version = wanted ? wanted : HMD_VERSION;
    ctx->handle = (hmd_context *)api_handle_add(API_HANDLE_CONTEXT, ctx, NULL);
    if (!ctx->handle) {
        pthread_mutex_destroy(&ctx->lock);
        free(ctx);
        return HMD_ERROR_OUT_OF_MEMORY; /* the handle table is full */
    }
    *out = ctx->handle;
    return HMD_SUCCESS;
}

hmd_result hmd_context_destroy(hmd_context *handle)
{
    api_context *ctx = api_handle_remove((uintptr_t)handle, API_HANDLE_CONTEXT);
    if (!ctx)
        return HMD_ERROR_INVALID_HANDLE;
    void *devs[64];
    size_t n;
    while ((n = api_handle_take_owned(&ctx->devices, devs, sizeof devs / sizeof devs[0])) > 0)
        for (size_t i = 0; i < n; i++)
            api_device_free(devs[i]);
    pthread_mutex_destroy(&ctx->lock);
    free(ctx);
    return HMD_SUCCESS;
}

const char *hmd_context_last_error(const hmd_context *handle)
{
    api_context *ctx = api_context_get(handle);
    if (!ctx)
        return "invalid context handle";
    return ctx->last_error;
}

hmd_result hmd_context_copy_last_error(hmd_context *handle, char *buf, size_t cap)
{
    api_context *ctx = api_context_get(handle);
    if (!ctx)
        return HMD_ERROR_INVALID_HANDLE;
    if (!buf || cap == 0)
        return HMD_ERROR_INVALID_ARGUMENT;
    pthread_mutex_lock(&ctx->lock);
    snprintf(buf, cap, "%s", ctx->last_error);
    pthread_mutex_unlock(&ctx->lock);
    return HMD_SUCCESS;
}
