/* Context: the root handle. Its devices are listed through the handle table
 * (ctx->devices), so destroying a context closes the devices still open on
 * it (their handles then answer HMD_ERROR_INVALID_HANDLE) at the cost of
 * those devices, not of the table. */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"
#include "api_struct.h"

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

static const api_struct_layout api_create_info_layout = API_STRUCT_LAYOUT(hmd_context_create_info, api_version, "0.3");

/* The create info's checks, with the message in the new context. */
static hmd_result api_context_take_info(api_context *ctx, const hmd_context_create_info *info)
{
    hmd_context_create_info ci = {.size = sizeof ci};
    if (info) {
        hmd_result r = api_struct_in(ctx, "hmd_context_create", &api_create_info_layout, info, &ci);
        if (r != HMD_SUCCESS)
            return r;
    }
    /* Same major version only: minor versions add calls, and a struct that
     * grows carries its size, so an older caller's is refused or read as far
     * as it goes, never past. */
    if (ci.api_version != 0 && (ci.api_version >> 22) != HMD_VERSION_MAJOR)
        return api_fail(ctx, HMD_ERROR_UNSUPPORTED,
                        "hmd_context_create: api_version %u.%u.%u; this libhmd is %d.%d.%d and takes "
                        "major version %d only (0 for the current)",
                        ci.api_version >> 22, (ci.api_version >> 12) & 0x3ffu, ci.api_version & 0xfffu,
                        HMD_VERSION_MAJOR, HMD_VERSION_MINOR, HMD_VERSION_PATCH, HMD_VERSION_MAJOR);
    ctx->api_version = ci.api_version ? ci.api_version : HMD_VERSION;
    return HMD_SUCCESS;
}

hmd_result hmd_context_create(const hmd_context_create_info *info, hmd_context **out)
{
    if (!out)
        return HMD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    api_context *ctx = calloc(1, sizeof *ctx);
    if (!ctx)
        return HMD_ERROR_OUT_OF_MEMORY;
    if (pthread_mutex_init(&ctx->lock, NULL) != 0) {
        free(ctx);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    ctx->handle = (hmd_context *)api_handle_add(API_HANDLE_CONTEXT, ctx, NULL);
    if (!ctx->handle) {
        pthread_mutex_destroy(&ctx->lock);
        free(ctx);
        return HMD_ERROR_OUT_OF_MEMORY; /* the handle table is full */
    }
    *out = ctx->handle;
    /* A refusal keeps the context: it is where the message is. */
    return api_context_take_info(ctx, info);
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
