/*
 * xr_layers: xrEndFrame's checks of the composition layers it is given,
 * before anything is read from them. The same sub-image rules hold for
 * every layer type: a live swapchain with a released image (LAYER_INVALID:
 * never acquired and released, or a depth swapchain as a colour source), a
 * rect inside it with a positive extent (SWAPCHAIN_RECT_INVALID), an array
 * index below its arraySize (VALIDATION_FAILURE); and a normalised pose
 * (POSE_INVALID). Called with the runtime lock held.
 */
#ifndef HMD_XR_LAYERS_H
#define HMD_XR_LAYERS_H

#include "xr_internal.h"

/* The sub-image's swapchain in *out when it passes. */
XrResult xr_layer_sub_image(const XrSwapchainSubImage *si, xr_swapchain **out);
/* A projection (2 views, PRIMARY_STEREO) or quad layer; any other type is
 * LAYER_INVALID. */
XrResult xr_layer_check(const XrCompositionLayerBaseHeader *l);

#endif
