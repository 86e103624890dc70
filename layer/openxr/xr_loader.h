/*
 * The loader <-> runtime negotiation structs of the OpenXR loader
 * specification ("Runtime Interface Negotiation"). Debian's libopenxr-dev
 * 1.0.20 installs openxr.h but not loader_interfaces.h, so they are written
 * out here from the spec; layout and values must match the loader's.
 */
#ifndef HMD_XR_LOADER_H
#define HMD_XR_LOADER_H

#include <openxr/openxr.h>

typedef enum XrLoaderInterfaceStructs {
    XR_LOADER_INTERFACE_STRUCT_UNINTIALIZED = 0,
    XR_LOADER_INTERFACE_STRUCT_LOADER_INFO = 1,
    XR_LOADER_INTERFACE_STRUCT_API_LAYER_REQUEST = 2,
    XR_LOADER_INTERFACE_STRUCT_RUNTIME_REQUEST = 3,
    XR_LOADER_INTERFACE_STRUCT_API_LAYER_CREATE_INFO = 4,
    XR_LOADER_INTERFACE_STRUCT_API_LAYER_NEXT_INFO = 5
} XrLoaderInterfaceStructs;

#define XR_LOADER_INFO_STRUCT_VERSION 1
#define XR_RUNTIME_INFO_STRUCT_VERSION 1
#define XR_CURRENT_LOADER_RUNTIME_VERSION 1

typedef struct XrNegotiateLoaderInfo {
    XrLoaderInterfaceStructs structType; /* LOADER_INFO */
    uint32_t structVersion;              /* XR_LOADER_INFO_STRUCT_VERSION */
    size_t structSize;                   /* sizeof(XrNegotiateLoaderInfo) */
    uint32_t minInterfaceVersion;
    uint32_t maxInterfaceVersion;
    XrVersion minApiVersion;
    XrVersion maxApiVersion;
} XrNegotiateLoaderInfo;

typedef struct XrNegotiateRuntimeRequest {
    XrLoaderInterfaceStructs structType; /* RUNTIME_REQUEST */
    uint32_t structVersion;              /* XR_RUNTIME_INFO_STRUCT_VERSION */
    size_t structSize;                   /* sizeof(XrNegotiateRuntimeRequest) */
    uint32_t runtimeInterfaceVersion;    /* out */
    XrVersion runtimeApiVersion;         /* out */
    PFN_xrGetInstanceProcAddr getInstanceProcAddr; /* out */
} XrNegotiateRuntimeRequest;

XRAPI_ATTR XrResult XRAPI_CALL xrNegotiateLoaderRuntimeInterface(
    const XrNegotiateLoaderInfo *loaderInfo, XrNegotiateRuntimeRequest *runtimeRequest);

#endif
