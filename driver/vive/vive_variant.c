/*
 * vive_variant: what the model_number says about the hardware — which
 * variant, which way the IMU is mounted, what refresh to assume.
 */
#include <string.h>
#include <strings.h>

#include "vive/vive_config.h"

hmd_variant vive_variant_from_model(const char *model)
{
    /* Longest prefixes first: "Vive_Pro 2" must not read as "Vive_Pro". */
    static const struct {
        const char *prefix;
        hmd_variant variant;
    } table[] = {
        {"VIVE_Pro 2 MV", HMD_VARIANT_VIVE_PRO2},
        {"VIVE_Pro 2 PV", HMD_VARIANT_VIVE_PRO2},
        {"Vive_Pro MV", HMD_VARIANT_VIVE_PRO},
        {"Vive MV", HMD_VARIANT_VIVE},
        {"Utah MP", HMD_VARIANT_INDEX},
    };
    if (!model)
        return HMD_VARIANT_UNKNOWN;
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        size_t n = strlen(table[i].prefix);
        if (strncasecmp(model, table[i].prefix, n) == 0)
            return table[i].variant;
    }
    return HMD_VARIANT_UNKNOWN;
}

void vive_axis_remap_for_variant(hmd_variant v, vive_axis_remap *out)
{
    if (v == HMD_VARIANT_VIVE) {
        /* 28de:2000 board: (x, -y, -z). */
        *out = (vive_axis_remap){.src = {0, 1, 2}, .sign = {1, -1, -1}};
        return;
    }
    /* Index: PROTOCOL.md 2; the index-yank capture starts with raw x near
     * -7460 (gravity), which this maps to +y as it must. The Pro and
     * Pro 2 carry the same 28de:2300 sensor board, so they follow the Index
     * here: unverified, no Pro capture has been seen. An unknown model is far
     * more likely a newer 2300-based headset than an original Vive. */
    *out = (vive_axis_remap){.src = {1, 0, 2}, .sign = {-1, -1, -1}};
}

double vive_default_refresh_hz(hmd_variant v)
{
    return v == HMD_VARIANT_VIVE ? VIVE_REFRESH_HZ_VIVE : VIVE_REFRESH_HZ_DEFAULT;
}
