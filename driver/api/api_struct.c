/* The size check of the public structs (api_struct.h). */
#include <string.h>

#include "api_internal.h"
#include "api_struct.h"

static uint32_t api_struct_size(const void *s)
{
    uint32_t size;
    memcpy(&size, s, sizeof size);
    return size;
}

static hmd_result api_struct_refuse_size(api_context *ctx, const char *call, const api_struct_layout *l,
                                         uint32_t size)
{
    return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT,
                    "%s: %s.size is %u; libhmd %d.%d.%d takes %zu or more (set it to sizeof(%s), %zu "
                    "here; a caller built before libhmd %s, whose struct had no size, must be rebuilt)",
                    call, l->name, size, HMD_VERSION_MAJOR, HMD_VERSION_MINOR, HMD_VERSION_PATCH, l->first,
                    l->name, l->ours, l->since);
}

hmd_result api_struct_in(api_context *ctx, const char *call, const api_struct_layout *l, const void *src,
                         void *dst)
{
    uint32_t size = api_struct_size(src);
    if (size < l->first || size >= API_STRUCT_SIZE_MAX)
        return api_struct_refuse_size(ctx, call, l, size);
    const unsigned char *b = src;
    for (size_t i = l->ours; i < size; i++)
        if (b[i] != 0)
            return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT,
                            "%s: %s.size is %u, and its byte %zu, past the %zu that libhmd %d.%d.%d knows, "
                            "is not zero: a field of a newer libhmd asks for what this one cannot do "
                            "(leave it zero, or install the newer libhmd)",
                            call, l->name, size, i, l->ours, HMD_VERSION_MAJOR, HMD_VERSION_MINOR,
                            HMD_VERSION_PATCH);
    memcpy(dst, src, size < l->ours ? size : l->ours);
    uint32_t ours = (uint32_t)l->ours;
    memcpy(dst, &ours, sizeof ours);
    return HMD_SUCCESS;
}

hmd_result api_struct_out(api_context *ctx, const char *call, const api_struct_layout *l, void *dst,
                          const void *src)
{
    uint32_t size = api_struct_size(dst);
    if (size < l->first || size >= API_STRUCT_SIZE_MAX)
        return api_struct_refuse_size(ctx, call, l, size);
    uint32_t n = size < l->ours ? size : (uint32_t)l->ours;
    memcpy(dst, src, n);
    memcpy(dst, &n, sizeof n);
    return HMD_SUCCESS;
}
