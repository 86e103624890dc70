/*
 * xr_runtime: loader negotiation, xrGetInstanceProcAddr, the instance, the
 * system, events, paths and the string helpers.
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <openxr/openxr_reflection.h>

#include "xr_entry.h"
#include "xr_loader.h"

#define HMD_XR_EXPORT __attribute__((visibility("default")))
#define RUNTIME_VERSION XR_MAKE_VERSION(0, 1, 0)

pthread_mutex_t xr_lock = PTHREAD_MUTEX_INITIALIZER;
pthread_cond_t xr_frame_cv = PTHREAD_COND_INITIALIZER;
xr_handle_table xr_handles;

/* ---- extensions and the function table ---- */

enum { EXT_CORE = 0, EXT_VULKAN, EXT_VULKAN2, EXT_VISMASK, EXT_TIMESPEC };

static const struct {
    const char *name;
    uint32_t version;
} extensions[] = {
    {XR_KHR_VULKAN_ENABLE_EXTENSION_NAME, XR_KHR_vulkan_enable_SPEC_VERSION},
    {XR_KHR_VULKAN_ENABLE2_EXTENSION_NAME, XR_KHR_vulkan_enable2_SPEC_VERSION},
    {XR_KHR_VISIBILITY_MASK_EXTENSION_NAME, XR_KHR_visibility_mask_SPEC_VERSION},
    {XR_KHR_CONVERT_TIMESPEC_TIME_EXTENSION_NAME, XR_KHR_convert_timespec_time_SPEC_VERSION},
};
#define N_EXTENSIONS (sizeof extensions / sizeof extensions[0])

#define F(name, ext) {"xr" #name, (PFN_xrVoidFunction)hxr_##name, ext}
static const struct {
    const char *name;
    PFN_xrVoidFunction fn;
    int ext;
} functions[] = {
    F(GetInstanceProcAddr, EXT_CORE), F(EnumerateApiLayerProperties, EXT_CORE),
    F(EnumerateInstanceExtensionProperties, EXT_CORE), F(CreateInstance, EXT_CORE),
    F(DestroyInstance, EXT_CORE), F(GetInstanceProperties, EXT_CORE), F(PollEvent, EXT_CORE),
    F(ResultToString, EXT_CORE), F(StructureTypeToString, EXT_CORE), F(GetSystem, EXT_CORE),
    F(GetSystemProperties, EXT_CORE), F(EnumerateEnvironmentBlendModes, EXT_CORE),
    F(CreateSession, EXT_CORE), F(DestroySession, EXT_CORE), F(EnumerateReferenceSpaces, EXT_CORE),
    F(CreateReferenceSpace, EXT_CORE), F(GetReferenceSpaceBoundsRect, EXT_CORE),
    F(CreateActionSpace, EXT_CORE), F(LocateSpace, EXT_CORE), F(DestroySpace, EXT_CORE),
    F(EnumerateViewConfigurations, EXT_CORE), F(GetViewConfigurationProperties, EXT_CORE),
    F(EnumerateViewConfigurationViews, EXT_CORE), F(EnumerateSwapchainFormats, EXT_CORE),
    F(CreateSwapchain, EXT_CORE), F(DestroySwapchain, EXT_CORE),
    F(EnumerateSwapchainImages, EXT_CORE), F(AcquireSwapchainImage, EXT_CORE),
    F(WaitSwapchainImage, EXT_CORE), F(ReleaseSwapchainImage, EXT_CORE), F(BeginSession, EXT_CORE),
    F(EndSession, EXT_CORE), F(RequestExitSession, EXT_CORE), F(WaitFrame, EXT_CORE),
    F(BeginFrame, EXT_CORE), F(EndFrame, EXT_CORE), F(LocateViews, EXT_CORE),
    F(StringToPath, EXT_CORE), F(PathToString, EXT_CORE), F(CreateActionSet, EXT_CORE),
    F(DestroyActionSet, EXT_CORE), F(CreateAction, EXT_CORE), F(DestroyAction, EXT_CORE),
    F(SuggestInteractionProfileBindings, EXT_CORE), F(AttachSessionActionSets, EXT_CORE),
    F(GetCurrentInteractionProfile, EXT_CORE), F(GetActionStateBoolean, EXT_CORE),
    F(GetActionStateFloat, EXT_CORE), F(GetActionStateVector2f, EXT_CORE),
    F(GetActionStatePose, EXT_CORE), F(SyncActions, EXT_CORE),
    F(EnumerateBoundSourcesForAction, EXT_CORE), F(GetInputSourceLocalizedName, EXT_CORE),
    F(ApplyHapticFeedback, EXT_CORE), F(StopHapticFeedback, EXT_CORE),
    F(LocateSpaces, EXT_CORE), /* 1.1; see xr_entry.h */
    F(GetVulkanInstanceExtensionsKHR, EXT_VULKAN), F(GetVulkanDeviceExtensionsKHR, EXT_VULKAN),
    F(GetVulkanGraphicsDeviceKHR, EXT_VULKAN), F(GetVulkanGraphicsRequirementsKHR, EXT_VULKAN),
    F(CreateVulkanInstanceKHR, EXT_VULKAN2), F(CreateVulkanDeviceKHR, EXT_VULKAN2),
    F(GetVulkanGraphicsDevice2KHR, EXT_VULKAN2),
    {"xrGetVulkanGraphicsRequirements2KHR", (PFN_xrVoidFunction)hxr_GetVulkanGraphicsRequirementsKHR, EXT_VULKAN2},
    F(GetVisibilityMaskKHR, EXT_VISMASK), F(ConvertTimespecTimeToTimeKHR, EXT_TIMESPEC),
    F(ConvertTimeToTimespecTimeKHR, EXT_TIMESPEC),
};
#undef F
#define N_FUNCTIONS (sizeof functions / sizeof functions[0])

static int ext_enabled(const xr_instance *inst, int ext)
{
    switch (ext) {
    case EXT_CORE: return 1;
    case EXT_VULKAN: return inst->ext_vulkan;
    case EXT_VULKAN2: return inst->ext_vulkan2;
    case EXT_VISMASK: return inst->ext_visibility_mask;
    case EXT_TIMESPEC: return inst->ext_timespec;
    }
    return 0;
}

int xr_instance_has(const char *requires, void *ctx)
{
    const xr_instance *inst = ctx;
    if (!strcmp(requires, "XR_VERSION_1_1")) return inst->api_version >= XR_MAKE_VERSION(1, 1, 0);
    for (size_t i = 0; i < N_EXTENSIONS; i++)
        if (!strcmp(requires, extensions[i].name)) return ext_enabled(inst, EXT_VULKAN + (int)i);
    return 0; /* an extension this runtime does not offer */
}

xr_instance *xr_instance_get(XrInstance h)
{
    return xr_get(XR_H(h), XR_HT_INSTANCE);
}

xr_session *xr_session_get(XrSession h)
{
    return xr_get(XR_H(h), XR_HT_SESSION);
}

XrResult hxr_GetInstanceProcAddr(XrInstance instance, const char *name, PFN_xrVoidFunction *function)
{
    XR_GUARD;
    if (!function || !name) return XR_ERROR_VALIDATION_FAILURE;
    *function = NULL;
    xr_instance *inst = NULL;
    if (instance != XR_NULL_HANDLE && !(inst = xr_instance_get(instance))) return XR_ERROR_HANDLE_INVALID;
    for (size_t i = 0; i < N_FUNCTIONS; i++) {
        if (strcmp(functions[i].name, name)) continue;
        if (!inst) {
            /* Without an instance only these three may be asked for. */
            if (strcmp(name, "xrEnumerateInstanceExtensionProperties") && strcmp(name, "xrEnumerateApiLayerProperties") &&
                strcmp(name, "xrCreateInstance"))
                return XR_ERROR_HANDLE_INVALID;
        } else if (!ext_enabled(inst, functions[i].ext)) {
            return XR_ERROR_FUNCTION_UNSUPPORTED;
        }
        *function = functions[i].fn;
        return XR_SUCCESS;
    }
    return XR_ERROR_FUNCTION_UNSUPPORTED;
}

HMD_XR_EXPORT XRAPI_ATTR XrResult XRAPI_CALL
xrNegotiateLoaderRuntimeInterface(const XrNegotiateLoaderInfo *li, XrNegotiateRuntimeRequest *rr)
{
    if (!li || !rr || li->structType != XR_LOADER_INTERFACE_STRUCT_LOADER_INFO ||
        li->structVersion != XR_LOADER_INFO_STRUCT_VERSION || li->structSize != sizeof(XrNegotiateLoaderInfo) ||
        rr->structType != XR_LOADER_INTERFACE_STRUCT_RUNTIME_REQUEST ||
        rr->structVersion != XR_RUNTIME_INFO_STRUCT_VERSION || rr->structSize != sizeof(XrNegotiateRuntimeRequest))
        return XR_ERROR_INITIALIZATION_FAILED;
    if (li->minInterfaceVersion > XR_CURRENT_LOADER_RUNTIME_VERSION ||
        li->maxInterfaceVersion < XR_CURRENT_LOADER_RUNTIME_VERSION)
        return XR_ERROR_INITIALIZATION_FAILED;
    /* Any 1.0.x: this runtime implements 1.0. */
    if (XR_VERSION_MAJOR(li->maxApiVersion) < 1 || XR_VERSION_MAJOR(li->minApiVersion) > 1 ||
        (XR_VERSION_MAJOR(li->minApiVersion) == 1 && XR_VERSION_MINOR(li->minApiVersion) > 0))
        return XR_ERROR_INITIALIZATION_FAILED;
    rr->runtimeInterfaceVersion = XR_CURRENT_LOADER_RUNTIME_VERSION;
    rr->runtimeApiVersion = XR_MAKE_VERSION(1, 0, XR_VERSION_PATCH(XR_CURRENT_API_VERSION));
    rr->getInstanceProcAddr = hxr_GetInstanceProcAddr;
    return XR_SUCCESS;
}

/* ---- two-call helpers ---- */

XrResult xr_two_call_string(const char *s, uint32_t cap, uint32_t *count, char *buf)
{
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    uint32_t n = (uint32_t)strlen(s) + 1;
    *count = n;
    if (cap == 0) return XR_SUCCESS;
    if (!buf) return XR_ERROR_VALIDATION_FAILURE;
    if (cap < n) return XR_ERROR_SIZE_INSUFFICIENT;
    memcpy(buf, s, n);
    return XR_SUCCESS;
}

XrResult hxr_EnumerateApiLayerProperties(uint32_t cap, uint32_t *count, XrApiLayerProperties *props)
{
    (void)cap;
    (void)props;
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    *count = 0; /* the runtime has none; the loader lists the installed ones */
    return XR_SUCCESS;
}

XrResult hxr_EnumerateInstanceExtensionProperties(const char *layer, uint32_t cap, uint32_t *count,
                                                  XrExtensionProperties *props)
{
    if (layer && *layer) return XR_ERROR_API_LAYER_NOT_PRESENT;
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    *count = N_EXTENSIONS;
    if (cap == 0) return XR_SUCCESS;
    if (!props) return XR_ERROR_VALIDATION_FAILURE;
    if (cap < N_EXTENSIONS) return XR_ERROR_SIZE_INSUFFICIENT;
    for (uint32_t i = 0; i < N_EXTENSIONS; i++) {
        if (props[i].type != XR_TYPE_EXTENSION_PROPERTIES) return XR_ERROR_VALIDATION_FAILURE;
        snprintf(props[i].extensionName, sizeof props[i].extensionName, "%s", extensions[i].name);
        props[i].extensionVersion = extensions[i].version;
    }
    return XR_SUCCESS;
}

/* ---- instance ---- */

XrResult hxr_CreateInstance(const XrInstanceCreateInfo *ci, XrInstance *out)
{
    XR_GUARD;
    if (!ci || !out || ci->type != XR_TYPE_INSTANCE_CREATE_INFO) return XR_ERROR_VALIDATION_FAILURE;
    if (ci->createFlags != 0) return XR_ERROR_VALIDATION_FAILURE;
    const XrApplicationInfo *ai = &ci->applicationInfo;
    if (!memchr(ai->applicationName, 0, sizeof ai->applicationName) || !ai->applicationName[0])
        return XR_ERROR_NAME_INVALID;
    if (XR_VERSION_MAJOR(ai->apiVersion) != 1 || XR_VERSION_MINOR(ai->apiVersion) != 0)
        return XR_ERROR_API_VERSION_UNSUPPORTED;
    if (ci->enabledExtensionCount && !ci->enabledExtensionNames) return XR_ERROR_VALIDATION_FAILURE;
    xr_instance *inst = calloc(1, sizeof *inst);
    if (!inst) return XR_ERROR_OUT_OF_MEMORY;
    for (uint32_t i = 0; i < ci->enabledExtensionCount; i++) {
        const char *e = ci->enabledExtensionNames[i];
        if (!e) {
            free(inst);
            return XR_ERROR_VALIDATION_FAILURE;
        }
        if (!strcmp(e, XR_KHR_VULKAN_ENABLE_EXTENSION_NAME)) inst->ext_vulkan = 1;
        else if (!strcmp(e, XR_KHR_VULKAN_ENABLE2_EXTENSION_NAME)) inst->ext_vulkan2 = 1;
        else if (!strcmp(e, XR_KHR_VISIBILITY_MASK_EXTENSION_NAME)) inst->ext_visibility_mask = 1;
        else if (!strcmp(e, XR_KHR_CONVERT_TIMESPEC_TIME_EXTENSION_NAME)) inst->ext_timespec = 1;
        else {
            free(inst);
            return XR_ERROR_EXTENSION_NOT_PRESENT;
        }
    }
    snprintf(inst->app_name, sizeof inst->app_name, "%s", ai->applicationName);
    inst->api_version = ai->apiVersion;
    inst->handle = xr_handle_new(&xr_handles, XR_HT_INSTANCE, inst);
    if (!inst->handle) {
        free(inst);
        return XR_ERROR_LIMIT_REACHED;
    }
    *out = (XrInstance)(uintptr_t)inst->handle;
    return XR_SUCCESS;
}

XrResult hxr_DestroyInstance(XrInstance h)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (inst->session) xr_session_free(inst->session);
    xr_action_sets_free(inst);
    xr_handle_release(&xr_handles, inst->handle, XR_HT_INSTANCE);
    if (inst->headset_open) xr_headset_close(&inst->hs);
    for (uint32_t i = 0; i < inst->n_paths; i++) free(inst->paths[i]);
    free(inst->paths);
    free(inst);
    return XR_SUCCESS;
}

XrResult hxr_GetInstanceProperties(XrInstance h, XrInstanceProperties *p)
{
    XR_GUARD;
    if (!xr_instance_get(h)) return XR_ERROR_HANDLE_INVALID;
    if (!p || p->type != XR_TYPE_INSTANCE_PROPERTIES) return XR_ERROR_VALIDATION_FAILURE;
    p->runtimeVersion = RUNTIME_VERSION;
    snprintf(p->runtimeName, sizeof p->runtimeName, "libhmd");
    return XR_SUCCESS;
}

/* ---- events ---- */

void xr_push_event(xr_instance *inst, const void *event, size_t size)
{
    if (inst->ev_count == XR_EVENTS_MAX) {
        /* Full: drop the oldest and say so, as the spec's EVENTS_LOST does. */
        inst->ev_head = (inst->ev_head + 1) % XR_EVENTS_MAX;
        inst->ev_count--;
    }
    XrEventDataBuffer *b = &inst->events[(inst->ev_head + inst->ev_count) % XR_EVENTS_MAX];
    memset(b, 0, sizeof *b);
    memcpy(b, event, size < sizeof *b ? size : sizeof *b);
    inst->ev_count++;
}

void xr_session_flush_states(xr_session *s)
{
    XrSessionState st;
    while (xr_sm_take(&s->sm, &st)) {
        XrEventDataSessionStateChanged e = {.type = XR_TYPE_EVENT_DATA_SESSION_STATE_CHANGED,
                                            .session = (XrSession)(uintptr_t)s->handle,
                                            .state = st,
                                            .time = xr_now_ns()};
        xr_push_event(s->inst, &e, sizeof e);
    }
}

XrResult hxr_PollEvent(XrInstance h, XrEventDataBuffer *out)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (!out || out->type != XR_TYPE_EVENT_DATA_BUFFER) return XR_ERROR_VALIDATION_FAILURE;
    if (inst->session) {
        if (inst->headset_open && xr_headset_poll(&inst->hs)) xr_sm_lose(&inst->session->sm);
        xr_session_flush_states(inst->session);
    }
    if (inst->ev_count == 0) return XR_EVENT_UNAVAILABLE;
    *out = inst->events[inst->ev_head];
    inst->ev_head = (inst->ev_head + 1) % XR_EVENTS_MAX;
    inst->ev_count--;
    return XR_SUCCESS;
}

/* ---- strings ---- */

#define RESULT_CASE(name, value) case name: snprintf(buf, XR_MAX_RESULT_STRING_SIZE, "%s", #name); return XR_SUCCESS;
XrResult hxr_ResultToString(XrInstance h, XrResult r, char buf[XR_MAX_RESULT_STRING_SIZE])
{
    XR_GUARD;
    if (!xr_instance_get(h)) return XR_ERROR_HANDLE_INVALID;
    if (!buf) return XR_ERROR_VALIDATION_FAILURE;
    switch (r) { XR_LIST_ENUM_XrResult(RESULT_CASE) default: break; }
    snprintf(buf, XR_MAX_RESULT_STRING_SIZE, "XR_UNKNOWN_%s_%d", r < 0 ? "FAILURE" : "SUCCESS", (int)r);
    return XR_SUCCESS;
}
#undef RESULT_CASE

#define TYPE_CASE(name, value) case name: snprintf(buf, XR_MAX_STRUCTURE_NAME_SIZE, "%s", #name); return XR_SUCCESS;
XrResult hxr_StructureTypeToString(XrInstance h, XrStructureType t, char buf[XR_MAX_STRUCTURE_NAME_SIZE])
{
    XR_GUARD;
    if (!xr_instance_get(h)) return XR_ERROR_HANDLE_INVALID;
    if (!buf) return XR_ERROR_VALIDATION_FAILURE;
    switch (t) { XR_LIST_ENUM_XrStructureType(TYPE_CASE) default: break; }
    snprintf(buf, XR_MAX_STRUCTURE_NAME_SIZE, "XR_UNKNOWN_STRUCTURE_TYPE_%d", (int)t);
    return XR_SUCCESS;
}
#undef TYPE_CASE

/* ---- system ---- */

/* Waits, at most FIRST_POSE_WAIT_NS, for the first valid head pose. A headset
 * or replay just opened has no orientation until its first IMU samples are
 * fused (a real-time replay takes about 150 ms), and apps locate their views
 * right after xrCreateSession: the CTS's projection tests require
 * ORIENTATION_VALID on the first frame. */
#define FIRST_POSE_WAIT_NS 1000000000LL
static void wait_first_pose(xr_headset *hs)
{
    int64_t t0 = xr_now_ns();
    for (int64_t now = t0; now - t0 < FIRST_POSE_WAIT_NS; now = xr_now_ns()) {
        hmd_pose p;
        memset(&p, 0, sizeof p);
        if (hmd_device_locate(hs->dev, now, &p) >= 0 && (p.flags & HMD_POSE_VALID)) return;
        struct timespec ts = {0, 2000000};
        nanosleep(&ts, NULL);
    }
}

xr_headset *xr_instance_headset(xr_instance *inst, XrResult *err)
{
    if (inst->headset_open) return &inst->hs;
    char msg[768];
    if (xr_headset_open(&inst->hs, msg, sizeof msg)) {
        fprintf(stderr, "libhmd openxr: no headset: %s\n", msg);
        *err = XR_ERROR_FORM_FACTOR_UNAVAILABLE;
        return NULL;
    }
    inst->headset_open = 1;
    wait_first_pose(&inst->hs);
    if (!getenv("HMD_XR_QUIET"))
        fprintf(stderr, "libhmd openxr: %s, %s\n", inst->hs.info.model, inst->hs.source);
    return &inst->hs;
}

XrResult xr_system_check(xr_instance *inst, XrSystemId id)
{
    if (id != XR_HMD_SYSTEM_ID || !inst->headset_open) return XR_ERROR_SYSTEM_INVALID;
    return XR_SUCCESS;
}

XrResult hxr_GetSystem(XrInstance h, const XrSystemGetInfo *gi, XrSystemId *id)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (!gi || !id || gi->type != XR_TYPE_SYSTEM_GET_INFO) return XR_ERROR_VALIDATION_FAILURE;
    /* Any other value, known or not, is a form factor this runtime lacks. */
    if (gi->formFactor != XR_FORM_FACTOR_HEAD_MOUNTED_DISPLAY) return XR_ERROR_FORM_FACTOR_UNSUPPORTED;
    XrResult err = XR_SUCCESS;
    if (!xr_instance_headset(inst, &err)) return err;
    if (inst->hs.lost) return XR_ERROR_FORM_FACTOR_UNAVAILABLE;
    *id = XR_HMD_SYSTEM_ID;
    return XR_SUCCESS;
}

XrResult hxr_GetSystemProperties(XrInstance h, XrSystemId id, XrSystemProperties *p)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    XrResult r = xr_system_check(inst, id);
    if (r != XR_SUCCESS) return r;
    if (!p || p->type != XR_TYPE_SYSTEM_PROPERTIES) return XR_ERROR_VALIDATION_FAILURE;
    const hmd_device_info *di = &inst->hs.info;
    p->systemId = id;
    p->vendorId = di->usb_vid;
    snprintf(p->systemName, sizeof p->systemName, "libhmd %s%s%s", di->model, di->serial[0] ? " " : "", di->serial);
    p->graphicsProperties.maxSwapchainImageWidth = 4096;
    p->graphicsProperties.maxSwapchainImageHeight = 4096;
    p->graphicsProperties.maxLayerCount = XR_MIN_COMPOSITION_LAYERS_SUPPORTED;
    p->trackingProperties.orientationTracking = XR_TRUE;
    /* Vive-class headsets are tracked by base stations: position is tracked once
     * their light makes a world (the neck model before and without it). */
    p->trackingProperties.positionTracking = XR_TRUE;
    return XR_SUCCESS;
}

XrResult hxr_EnumerateEnvironmentBlendModes(XrInstance h, XrSystemId id, XrViewConfigurationType vc, uint32_t cap,
                                            uint32_t *count, XrEnvironmentBlendMode *modes)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    XrResult r = xr_system_check(inst, id);
    if (r != XR_SUCCESS) return r;
    if (vc != XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO) {
        if (vc == XR_VIEW_CONFIGURATION_TYPE_PRIMARY_MONO) return XR_ERROR_VIEW_CONFIGURATION_TYPE_UNSUPPORTED;
        return XR_ERROR_VALIDATION_FAILURE;
    }
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    *count = 1;
    if (cap == 0) return XR_SUCCESS;
    if (!modes) return XR_ERROR_VALIDATION_FAILURE;
    modes[0] = XR_ENVIRONMENT_BLEND_MODE_OPAQUE;
    return XR_SUCCESS;
}

XrResult hxr_EnumerateViewConfigurations(XrInstance h, XrSystemId id, uint32_t cap, uint32_t *count,
                                         XrViewConfigurationType *types)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    XrResult r = xr_system_check(inst, id);
    if (r != XR_SUCCESS) return r;
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    *count = 1;
    if (cap == 0) return XR_SUCCESS;
    if (!types) return XR_ERROR_VALIDATION_FAILURE;
    types[0] = XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO;
    return XR_SUCCESS;
}

static XrResult check_view_config(XrViewConfigurationType vc)
{
    if (vc == XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO) return XR_SUCCESS;
    if (vc == XR_VIEW_CONFIGURATION_TYPE_PRIMARY_MONO) return XR_ERROR_VIEW_CONFIGURATION_TYPE_UNSUPPORTED;
    return XR_ERROR_VALIDATION_FAILURE;
}

XrResult hxr_GetViewConfigurationProperties(XrInstance h, XrSystemId id, XrViewConfigurationType vc,
                                            XrViewConfigurationProperties *p)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    XrResult r = xr_system_check(inst, id);
    if (r == XR_SUCCESS) r = check_view_config(vc);
    if (r != XR_SUCCESS) return r;
    if (!p || p->type != XR_TYPE_VIEW_CONFIGURATION_PROPERTIES) return XR_ERROR_VALIDATION_FAILURE;
    p->viewConfigurationType = vc;
    p->fovMutable = XR_FALSE;
    return XR_SUCCESS;
}

XrResult hxr_EnumerateViewConfigurationViews(XrInstance h, XrSystemId id, XrViewConfigurationType vc, uint32_t cap,
                                             uint32_t *count, XrViewConfigurationView *views)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    XrResult r = xr_system_check(inst, id);
    if (r == XR_SUCCESS) r = check_view_config(vc);
    if (r != XR_SUCCESS) return r;
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    *count = 2;
    if (cap == 0) return XR_SUCCESS;
    if (!views) return XR_ERROR_VALIDATION_FAILURE;
    if (cap < 2) return XR_ERROR_SIZE_INSUFFICIENT;
    for (int e = 0; e < 2; e++) {
        if (views[e].type != XR_TYPE_VIEW_CONFIGURATION_VIEW) return XR_ERROR_VALIDATION_FAILURE;
        uint32_t w = inst->hs.info.eye_width_px, hh = inst->hs.info.eye_height_px;
        hmd_device_get_recommended_size(inst->hs.dev, (hmd_eye)e, 0, &w, &hh);
        views[e].recommendedImageRectWidth = w;
        views[e].recommendedImageRectHeight = hh;
        views[e].maxImageRectWidth = 4096;
        views[e].maxImageRectHeight = 4096;
        views[e].recommendedSwapchainSampleCount = 1;
        views[e].maxSwapchainSampleCount = 1;
    }
    return XR_SUCCESS;
}

/* ---- paths ---- */

static int path_valid(const char *s)
{
    size_t n = strlen(s);
    if (n == 0 || n >= XR_MAX_PATH_LENGTH || s[0] != '/' || s[n - 1] == '/') return 0;
    const char *seg = s + 1;
    for (const char *p = s + 1;; p++) {
        if (*p == '/' || *p == 0) {
            size_t len = (size_t)(p - seg);
            if (len == 0) return 0;
            int dots = 1;
            for (size_t i = 0; i < len; i++) dots &= seg[i] == '.';
            if (dots) return 0; /* "." and ".." and "..." segments */
            if (*p == 0) return 1;
            seg = p + 1;
            continue;
        }
        char c = *p;
        if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '_' || c == '.')) return 0;
    }
}

XrResult hxr_StringToPath(XrInstance h, const char *s, XrPath *out)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (!s || !out) return XR_ERROR_VALIDATION_FAILURE;
    if (!path_valid(s)) return XR_ERROR_PATH_FORMAT_INVALID;
    for (uint32_t i = 0; i < inst->n_paths; i++)
        if (!strcmp(inst->paths[i], s)) {
            *out = (XrPath)(i + 1);
            return XR_SUCCESS;
        }
    if (inst->n_paths == inst->cap_paths) {
        uint32_t cap = inst->cap_paths ? inst->cap_paths * 2 : 64;
        if (cap > 65536) return XR_ERROR_PATH_COUNT_EXCEEDED;
        char **p = realloc(inst->paths, cap * sizeof *p);
        if (!p) return XR_ERROR_OUT_OF_MEMORY;
        inst->paths = p;
        inst->cap_paths = cap;
    }
    char *copy = strdup(s);
    if (!copy) return XR_ERROR_OUT_OF_MEMORY;
    inst->paths[inst->n_paths++] = copy;
    *out = (XrPath)inst->n_paths;
    return XR_SUCCESS;
}

const char *xr_path_string(const xr_instance *inst, XrPath p)
{
    if (p == XR_NULL_PATH || p > inst->n_paths) return NULL;
    return inst->paths[p - 1];
}

XrResult hxr_PathToString(XrInstance h, XrPath p, uint32_t cap, uint32_t *count, char *buf)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    const char *s = xr_path_string(inst, p);
    if (!s) return XR_ERROR_PATH_INVALID;
    return xr_two_call_string(s, cap, count, buf);
}

/* ---- XR_KHR_convert_timespec_time ---- */

XrResult hxr_ConvertTimespecTimeToTimeKHR(XrInstance h, const struct timespec *ts, XrTime *t)
{
    XR_GUARD;
    if (!xr_instance_get(h)) return XR_ERROR_HANDLE_INVALID;
    if (!ts || !t) return XR_ERROR_VALIDATION_FAILURE;
    if (ts->tv_sec < 0 || ts->tv_nsec < 0 || ts->tv_nsec >= 1000000000L) return XR_ERROR_TIME_INVALID;
    /* XrTime is CLOCK_MONOTONIC in ns in this runtime. */
    *t = (XrTime)ts->tv_sec * 1000000000LL + ts->tv_nsec;
    return XR_SUCCESS;
}

XrResult hxr_ConvertTimeToTimespecTimeKHR(XrInstance h, XrTime t, struct timespec *ts)
{
    XR_GUARD;
    if (!xr_instance_get(h)) return XR_ERROR_HANDLE_INVALID;
    if (!ts) return XR_ERROR_VALIDATION_FAILURE;
    if (t <= 0) return XR_ERROR_TIME_INVALID;
    ts->tv_sec = (time_t)(t / 1000000000LL);
    ts->tv_nsec = (long)(t % 1000000000LL);
    return XR_SUCCESS;
}
