/*
 * xr_layers: composition layer validation for xrEndFrame.
 */
#include "xr_layers.h"
#include "xr_math.h"

XrResult xr_layer_sub_image(const XrSwapchainSubImage *si, xr_swapchain **out)
{
    xr_swapchain *sc = xr_get(XR_H(si->swapchain), XR_HT_SWAPCHAIN);
    if (!sc) return XR_ERROR_HANDLE_INVALID;
    if (sc->last_released < 0 || sc->depth) return XR_ERROR_LAYER_INVALID;
    const XrRect2Di *rc = &si->imageRect;
    /* 64-bit sums: offset + extent of hostile values overflows int32. */
    if (rc->offset.x < 0 || rc->offset.y < 0 || rc->extent.width <= 0 || rc->extent.height <= 0 ||
        (int64_t)rc->offset.x + rc->extent.width > (int64_t)sc->info.width ||
        (int64_t)rc->offset.y + rc->extent.height > (int64_t)sc->info.height)
        return XR_ERROR_SWAPCHAIN_RECT_INVALID;
    if (si->imageArrayIndex >= sc->info.arraySize) return XR_ERROR_VALIDATION_FAILURE;
    *out = sc;
    return XR_SUCCESS;
}

static XrResult check_projection(const XrCompositionLayerProjection *p)
{
    if (!xr_get(XR_H(p->space), XR_HT_SPACE)) return XR_ERROR_HANDLE_INVALID;
    if (p->viewCount != 2 || !p->views) return XR_ERROR_VALIDATION_FAILURE;
    for (uint32_t i = 0; i < 2; i++) {
        const XrCompositionLayerProjectionView *v = &p->views[i];
        if (v->type != XR_TYPE_COMPOSITION_LAYER_PROJECTION_VIEW) return XR_ERROR_VALIDATION_FAILURE;
        if (!xr_quat_valid(v->pose.orientation)) return XR_ERROR_POSE_INVALID;
        xr_swapchain *sc;
        XrResult r = xr_layer_sub_image(&v->subImage, &sc);
        if (r != XR_SUCCESS) return r;
    }
    return XR_SUCCESS;
}

static XrResult check_quad(const XrCompositionLayerQuad *q)
{
    if (!xr_get(XR_H(q->space), XR_HT_SPACE)) return XR_ERROR_HANDLE_INVALID;
    if (q->eyeVisibility != XR_EYE_VISIBILITY_BOTH && q->eyeVisibility != XR_EYE_VISIBILITY_LEFT &&
        q->eyeVisibility != XR_EYE_VISIBILITY_RIGHT)
        return XR_ERROR_VALIDATION_FAILURE;
    if (!xr_quat_valid(q->pose.orientation)) return XR_ERROR_POSE_INVALID;
    xr_swapchain *sc;
    return xr_layer_sub_image(&q->subImage, &sc);
}

XrResult xr_layer_check(const XrCompositionLayerBaseHeader *l)
{
    if (!l) return XR_ERROR_LAYER_INVALID;
    switch (l->type) {
    case XR_TYPE_COMPOSITION_LAYER_PROJECTION: return check_projection((const XrCompositionLayerProjection *)l);
    case XR_TYPE_COMPOSITION_LAYER_QUAD: return check_quad((const XrCompositionLayerQuad *)l);
    default: return XR_ERROR_LAYER_INVALID;
    }
}
