/*
 * Unit tests of the OpenXR runtime, linked to its objects (no loader): the
 * handle table, the session state machine, the loader negotiation and the
 * spec's error results, misuse included (destroyed handles, wrong order,
 * NULL pointers, the two-call idiom with too small a capacity). The session
 * tests run on Vulkan (lavapipe) and skip when there is no Vulkan device.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "compositor.h"
#include "xr_entry.h"
#include "xr_loader.h"

/* ---- handle table ---- */

static void test_handle_table(void **state)
{
    (void)state;
    xr_handle_table t;
    xr_handle_table_init(&t);
    int a, b, c;
    uint64_t ha = xr_handle_new(&t, XR_HT_SESSION, &a);
    uint64_t hb = xr_handle_new(&t, XR_HT_SPACE, &b);
    assert_true(ha && hb && ha != hb);
    assert_ptr_equal(xr_handle_get(&t, ha, XR_HT_SESSION), &a);
    assert_ptr_equal(xr_handle_get(&t, hb, XR_HT_SPACE), &b);
    /* wrong type, null, made-up values */
    assert_null(xr_handle_get(&t, ha, XR_HT_SPACE));
    assert_null(xr_handle_get(&t, 0, XR_HT_SESSION));
    assert_null(xr_handle_get(&t, 1, XR_HT_SESSION));
    assert_null(xr_handle_get(&t, ha + 1, XR_HT_SESSION));
    assert_null(xr_handle_get(&t, ha ^ (1ull << 40), XR_HT_SESSION));
    assert_null(xr_handle_new(&t, XR_HT_NONE, &a) ? (void *)1 : NULL);
    assert_int_equal(xr_handle_new(&t, XR_HT_SESSION, NULL), 0);
    /* destroyed: invalid, also after its slot is reused */
    assert_ptr_equal(xr_handle_release(&t, ha, XR_HT_SESSION), &a);
    assert_null(xr_handle_get(&t, ha, XR_HT_SESSION));
    assert_null(xr_handle_release(&t, ha, XR_HT_SESSION));
    uint64_t hc = xr_handle_new(&t, XR_HT_SESSION, &c);
    assert_int_equal(hc & 0xffffff, ha & 0xffffff); /* same slot */
    assert_true(hc != ha);
    assert_null(xr_handle_get(&t, ha, XR_HT_SESSION));
    assert_ptr_equal(xr_handle_get(&t, hc, XR_HT_SESSION), &c);
    assert_int_equal(t.live, 2);
    /* many */
    int objs[500];
    uint64_t hs[500];
    for (int i = 0; i < 500; i++) hs[i] = xr_handle_new(&t, XR_HT_ACTION, &objs[i]);
    for (int i = 0; i < 500; i += 2) assert_ptr_equal(xr_handle_release(&t, hs[i], XR_HT_ACTION), &objs[i]);
    for (int i = 0; i < 500; i++)
        assert_ptr_equal(xr_handle_get(&t, hs[i], XR_HT_ACTION), i % 2 ? &objs[i] : NULL);
    xr_handle_table_free(&t);
}

/* ---- state machine ---- */

static int take_all(xr_sm *sm, XrSessionState *out, int cap)
{
    int n = 0;
    while (n < cap && xr_sm_take(sm, &out[n])) n++;
    return n;
}

static void test_state_machine_lifecycle(void **state)
{
    (void)state;
    xr_sm sm;
    XrSessionState st[16];
    xr_sm_init(&sm);
    assert_int_equal(take_all(&sm, st, 16), 2);
    assert_int_equal(st[0], XR_SESSION_STATE_IDLE);
    assert_int_equal(st[1], XR_SESSION_STATE_READY);
    /* out of order before begin */
    assert_int_equal(xr_sm_end(&sm), XR_ERROR_SESSION_NOT_RUNNING);
    assert_int_equal(xr_sm_request_exit(&sm), XR_ERROR_SESSION_NOT_RUNNING);
    assert_false(xr_sm_should_render(&sm));
    assert_int_equal(xr_sm_begin(&sm), XR_SUCCESS);
    assert_int_equal(xr_sm_begin(&sm), XR_ERROR_SESSION_RUNNING);
    assert_int_equal(xr_sm_end(&sm), XR_ERROR_SESSION_NOT_STOPPING);
    xr_sm_on_end_frame(&sm); /* before any wait: nothing */
    assert_int_equal(take_all(&sm, st, 16), 0);
    xr_sm_on_wait_frame(&sm);
    xr_sm_on_end_frame(&sm);
    assert_int_equal(take_all(&sm, st, 16), 3);
    assert_int_equal(st[0], XR_SESSION_STATE_SYNCHRONIZED);
    assert_int_equal(st[1], XR_SESSION_STATE_VISIBLE);
    assert_int_equal(st[2], XR_SESSION_STATE_FOCUSED);
    assert_true(xr_sm_should_render(&sm));
    assert_int_equal(xr_sm_request_exit(&sm), XR_SUCCESS);
    assert_int_equal(xr_sm_request_exit(&sm), XR_SUCCESS); /* twice: no second descent */
    assert_int_equal(take_all(&sm, st, 16), 3);
    assert_int_equal(st[0], XR_SESSION_STATE_VISIBLE);
    assert_int_equal(st[1], XR_SESSION_STATE_SYNCHRONIZED);
    assert_int_equal(st[2], XR_SESSION_STATE_STOPPING);
    xr_sm_on_end_frame(&sm); /* exiting: no way back up */
    assert_int_equal(take_all(&sm, st, 16), 0);
    assert_int_equal(xr_sm_end(&sm), XR_SUCCESS);
    assert_int_equal(take_all(&sm, st, 16), 2);
    assert_int_equal(st[0], XR_SESSION_STATE_IDLE);
    assert_int_equal(st[1], XR_SESSION_STATE_EXITING);
    assert_int_equal(xr_sm_end(&sm), XR_ERROR_SESSION_NOT_RUNNING);
}

static void test_state_machine_loss(void **state)
{
    (void)state;
    xr_sm sm;
    XrSessionState st[16];
    xr_sm_init(&sm);
    take_all(&sm, st, 16);
    assert_int_equal(xr_sm_begin(&sm), XR_SUCCESS);
    xr_sm_on_wait_frame(&sm);
    take_all(&sm, st, 16);
    xr_sm_lose(&sm);
    xr_sm_lose(&sm);
    assert_int_equal(take_all(&sm, st, 16), 1);
    assert_int_equal(st[0], XR_SESSION_STATE_LOSS_PENDING);
    assert_false(xr_sm_should_render(&sm));
    assert_int_equal(xr_sm_request_exit(&sm), XR_ERROR_SESSION_LOST);
    assert_int_equal(xr_sm_end(&sm), XR_SUCCESS); /* ending a lost session is allowed */
    assert_int_equal(xr_sm_begin(&sm), XR_ERROR_SESSION_LOST);
    assert_int_equal(take_all(&sm, st, 16), 0);
}

static void test_state_machine_restart(void **state)
{
    (void)state;
    xr_sm sm;
    XrSessionState st[16];
    xr_sm_init(&sm);
    take_all(&sm, st, 16);
    /* exit asked right after begin, before any frame */
    assert_int_equal(xr_sm_begin(&sm), XR_SUCCESS);
    assert_int_equal(xr_sm_request_exit(&sm), XR_SUCCESS);
    assert_int_equal(take_all(&sm, st, 16), 2);
    assert_int_equal(st[0], XR_SESSION_STATE_SYNCHRONIZED);
    assert_int_equal(st[1], XR_SESSION_STATE_STOPPING);
}

/* ---- loader negotiation ---- */

static void test_negotiate(void **state)
{
    (void)state;
    XrNegotiateLoaderInfo li = {XR_LOADER_INTERFACE_STRUCT_LOADER_INFO, XR_LOADER_INFO_STRUCT_VERSION,
                                sizeof li, 1, 1, XR_MAKE_VERSION(1, 0, 0), XR_MAKE_VERSION(1, 0x3ff, 0xfff)};
    XrNegotiateRuntimeRequest rr = {XR_LOADER_INTERFACE_STRUCT_RUNTIME_REQUEST, XR_RUNTIME_INFO_STRUCT_VERSION,
                                    sizeof rr, 0, 0, NULL};
    assert_int_equal(xrNegotiateLoaderRuntimeInterface(NULL, &rr), XR_ERROR_INITIALIZATION_FAILED);
    assert_int_equal(xrNegotiateLoaderRuntimeInterface(&li, NULL), XR_ERROR_INITIALIZATION_FAILED);
    XrNegotiateLoaderInfo bad = li;
    bad.structSize = 8;
    assert_int_equal(xrNegotiateLoaderRuntimeInterface(&bad, &rr), XR_ERROR_INITIALIZATION_FAILED);
    bad = li;
    bad.minInterfaceVersion = bad.maxInterfaceVersion = 2;
    assert_int_equal(xrNegotiateLoaderRuntimeInterface(&bad, &rr), XR_ERROR_INITIALIZATION_FAILED);
    bad = li;
    bad.minApiVersion = XR_MAKE_VERSION(2, 0, 0);
    bad.maxApiVersion = XR_MAKE_VERSION(2, 0, 0);
    assert_int_equal(xrNegotiateLoaderRuntimeInterface(&bad, &rr), XR_ERROR_INITIALIZATION_FAILED);
    assert_int_equal(xrNegotiateLoaderRuntimeInterface(&li, &rr), XR_SUCCESS);
    assert_int_equal(rr.runtimeInterfaceVersion, 1);
    assert_int_equal(XR_VERSION_MAJOR(rr.runtimeApiVersion), 1);
    assert_int_equal(XR_VERSION_MINOR(rr.runtimeApiVersion), 0);
    assert_ptr_equal(rr.getInstanceProcAddr, hxr_GetInstanceProcAddr);
}

/* ---- instance ---- */

static XrResult make_instance(XrVersion api, const char *const *exts, uint32_t n, XrInstance *out)
{
    XrInstanceCreateInfo ci = {.type = XR_TYPE_INSTANCE_CREATE_INFO, .enabledExtensionCount = n,
                               .enabledExtensionNames = exts};
    snprintf(ci.applicationInfo.applicationName, sizeof ci.applicationInfo.applicationName, "unit");
    ci.applicationInfo.apiVersion = api;
    return hxr_CreateInstance(&ci, out);
}

static const char *const all_exts[] = {XR_KHR_VULKAN_ENABLE_EXTENSION_NAME, XR_KHR_VULKAN_ENABLE2_EXTENSION_NAME,
                                       XR_KHR_VISIBILITY_MASK_EXTENSION_NAME,
                                       XR_KHR_CONVERT_TIMESPEC_TIME_EXTENSION_NAME};

static const char *const core_functions[] = {
    "xrGetInstanceProcAddr", "xrEnumerateApiLayerProperties", "xrEnumerateInstanceExtensionProperties",
    "xrCreateInstance", "xrDestroyInstance", "xrGetInstanceProperties", "xrPollEvent", "xrResultToString",
    "xrStructureTypeToString", "xrGetSystem", "xrGetSystemProperties", "xrEnumerateEnvironmentBlendModes",
    "xrCreateSession", "xrDestroySession", "xrEnumerateReferenceSpaces", "xrCreateReferenceSpace",
    "xrGetReferenceSpaceBoundsRect", "xrCreateActionSpace", "xrLocateSpace", "xrDestroySpace",
    "xrEnumerateViewConfigurations", "xrGetViewConfigurationProperties", "xrEnumerateViewConfigurationViews",
    "xrEnumerateSwapchainFormats", "xrCreateSwapchain", "xrDestroySwapchain", "xrEnumerateSwapchainImages",
    "xrAcquireSwapchainImage", "xrWaitSwapchainImage", "xrReleaseSwapchainImage", "xrBeginSession",
    "xrEndSession", "xrRequestExitSession", "xrWaitFrame", "xrBeginFrame", "xrEndFrame", "xrLocateViews",
    "xrStringToPath", "xrPathToString", "xrCreateActionSet", "xrDestroyActionSet", "xrCreateAction",
    "xrDestroyAction", "xrSuggestInteractionProfileBindings", "xrAttachSessionActionSets",
    "xrGetCurrentInteractionProfile", "xrGetActionStateBoolean", "xrGetActionStateFloat",
    "xrGetActionStateVector2f", "xrGetActionStatePose", "xrSyncActions", "xrEnumerateBoundSourcesForAction",
    "xrGetInputSourceLocalizedName", "xrApplyHapticFeedback", "xrStopHapticFeedback"};

static void test_proc_addr(void **state)
{
    (void)state;
    PFN_xrVoidFunction f = (PFN_xrVoidFunction)1;
    assert_int_equal(hxr_GetInstanceProcAddr(XR_NULL_HANDLE, "xrCreateInstance", &f), XR_SUCCESS);
    assert_non_null(f);
    assert_int_equal(hxr_GetInstanceProcAddr(XR_NULL_HANDLE, "xrGetSystem", &f), XR_ERROR_HANDLE_INVALID);
    assert_null(f);
    assert_int_equal(hxr_GetInstanceProcAddr(XR_NULL_HANDLE, "xrCreateInstance", NULL), XR_ERROR_VALIDATION_FAILURE);
    XrInstance inst;
    assert_int_equal(make_instance(XR_MAKE_VERSION(1, 0, 0), NULL, 0, &inst), XR_SUCCESS);
    /* all 55 core functions resolve */
    for (size_t i = 0; i < sizeof core_functions / sizeof core_functions[0]; i++) {
        f = NULL;
        assert_int_equal(hxr_GetInstanceProcAddr(inst, core_functions[i], &f), XR_SUCCESS);
        assert_non_null(f);
    }
    assert_int_equal(sizeof core_functions / sizeof core_functions[0], 55);
    /* extension functions: unsupported unless enabled; unknown names */
    assert_int_equal(hxr_GetInstanceProcAddr(inst, "xrGetVulkanGraphicsDevice2KHR", &f), XR_ERROR_FUNCTION_UNSUPPORTED);
    assert_null(f);
    assert_int_equal(hxr_GetInstanceProcAddr(inst, "xrCreateHandTrackerEXT", &f), XR_ERROR_FUNCTION_UNSUPPORTED);
    assert_int_equal(hxr_GetInstanceProcAddr(inst, "xrNoSuchThing", &f), XR_ERROR_FUNCTION_UNSUPPORTED);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
    /* destroyed instance */
    assert_int_equal(hxr_GetInstanceProcAddr(inst, "xrGetSystem", &f), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(make_instance(XR_MAKE_VERSION(1, 0, 0), all_exts, 4, &inst), XR_SUCCESS);
    assert_int_equal(hxr_GetInstanceProcAddr(inst, "xrGetVulkanGraphicsDevice2KHR", &f), XR_SUCCESS);
    assert_int_equal(hxr_GetInstanceProcAddr(inst, "xrGetVulkanGraphicsRequirements2KHR", &f), XR_SUCCESS);
    assert_int_equal(hxr_GetInstanceProcAddr(inst, "xrGetVisibilityMaskKHR", &f), XR_SUCCESS);
    assert_int_equal(hxr_GetInstanceProcAddr(inst, "xrConvertTimespecTimeToTimeKHR", &f), XR_SUCCESS);
    /* The vulkan_enable2 calls with a bad struct: a bad handle outranks it. */
    VkInstance vki;
    VkDevice vkd;
    VkPhysicalDevice vkp;
    VkResult vr;
    XrVulkanInstanceCreateInfoKHR wrong = {.type = XR_TYPE_SESSION_CREATE_INFO};
    assert_int_equal(hxr_CreateVulkanInstanceKHR(inst, NULL, &vki, &vr), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_CreateVulkanInstanceKHR(inst, &wrong, &vki, &vr), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_CreateVulkanDeviceKHR(inst, NULL, &vkd, &vr), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_GetVulkanGraphicsDevice2KHR(inst, NULL, &vkp), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
    assert_int_equal(hxr_CreateVulkanInstanceKHR(inst, NULL, &vki, &vr), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_CreateVulkanDeviceKHR(inst, NULL, &vkd, &vr), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_GetVulkanGraphicsDevice2KHR(inst, NULL, &vkp), XR_ERROR_HANDLE_INVALID);
}

static void test_instance_errors(void **state)
{
    (void)state;
    XrInstance inst = XR_NULL_HANDLE;
    /* any 1.0.x; not 1.1 or 2.0 */
    assert_int_equal(make_instance(XR_MAKE_VERSION(1, 0, 99), NULL, 0, &inst), XR_SUCCESS);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
    assert_int_equal(make_instance(XR_MAKE_VERSION(1, 1, 0), NULL, 0, &inst), XR_ERROR_API_VERSION_UNSUPPORTED);
    assert_int_equal(make_instance(XR_MAKE_VERSION(2, 0, 0), NULL, 0, &inst), XR_ERROR_API_VERSION_UNSUPPORTED);
    const char *bad[] = {"XR_KHR_opengl_enable"};
    assert_int_equal(make_instance(XR_CURRENT_API_VERSION, bad, 1, &inst), XR_ERROR_EXTENSION_NOT_PRESENT);
    assert_int_equal(hxr_CreateInstance(NULL, &inst), XR_ERROR_VALIDATION_FAILURE);
    XrInstanceCreateInfo ci = {.type = XR_TYPE_INSTANCE_CREATE_INFO};
    ci.applicationInfo.apiVersion = XR_CURRENT_API_VERSION;
    assert_int_equal(hxr_CreateInstance(&ci, &inst), XR_ERROR_NAME_INVALID);
    ci.type = XR_TYPE_SESSION_CREATE_INFO;
    assert_int_equal(hxr_CreateInstance(&ci, &inst), XR_ERROR_VALIDATION_FAILURE);

    assert_int_equal(make_instance(XR_CURRENT_API_VERSION, NULL, 0, &inst), XR_SUCCESS);
    XrInstanceProperties p = {.type = XR_TYPE_INSTANCE_PROPERTIES};
    assert_int_equal(hxr_GetInstanceProperties(inst, &p), XR_SUCCESS);
    assert_string_equal(p.runtimeName, "libhmd");
    assert_int_equal(hxr_GetInstanceProperties(inst, NULL), XR_ERROR_VALIDATION_FAILURE);
    char buf[XR_MAX_RESULT_STRING_SIZE];
    assert_int_equal(hxr_ResultToString(inst, XR_ERROR_HANDLE_INVALID, buf), XR_SUCCESS);
    assert_string_equal(buf, "XR_ERROR_HANDLE_INVALID");
    assert_int_equal(hxr_ResultToString(inst, (XrResult)-999999, buf), XR_SUCCESS);
    assert_string_equal(buf, "XR_UNKNOWN_FAILURE_-999999");
    char sbuf[XR_MAX_STRUCTURE_NAME_SIZE];
    assert_int_equal(hxr_StructureTypeToString(inst, XR_TYPE_FRAME_STATE, sbuf), XR_SUCCESS);
    assert_string_equal(sbuf, "XR_TYPE_FRAME_STATE");
    XrEventDataBuffer ev = {.type = XR_TYPE_EVENT_DATA_BUFFER};
    assert_int_equal(hxr_PollEvent(inst, &ev), XR_EVENT_UNAVAILABLE);
    assert_int_equal(hxr_PollEvent(inst, NULL), XR_ERROR_VALIDATION_FAILURE);
    /* the system before xrGetSystem */
    assert_int_equal(hxr_GetSystemProperties(inst, XR_HMD_SYSTEM_ID, &(XrSystemProperties){.type = XR_TYPE_SYSTEM_PROPERTIES}),
                     XR_ERROR_SYSTEM_INVALID);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
    /* everything on a destroyed instance */
    assert_int_equal(hxr_DestroyInstance(inst), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_GetInstanceProperties(inst, &p), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_PollEvent(inst, &ev), XR_ERROR_HANDLE_INVALID);
    XrPath path;
    assert_int_equal(hxr_StringToPath(inst, "/user/head", &path), XR_ERROR_HANDLE_INVALID);
    XrSystemGetInfo gi = {.type = XR_TYPE_SYSTEM_GET_INFO, .formFactor = XR_FORM_FACTOR_HEAD_MOUNTED_DISPLAY};
    XrSystemId sys;
    assert_int_equal(hxr_GetSystem(inst, &gi, &sys), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_GetSystem((XrInstance)(uintptr_t)0x12345678, &gi, &sys), XR_ERROR_HANDLE_INVALID);
}

static void test_two_call(void **state)
{
    (void)state;
    uint32_t n = 0;
    assert_int_equal(hxr_EnumerateInstanceExtensionProperties(NULL, 0, &n, NULL), XR_SUCCESS);
    assert_int_equal(n, 4);
    XrExtensionProperties props[4];
    for (int i = 0; i < 4; i++) props[i] = (XrExtensionProperties){.type = XR_TYPE_EXTENSION_PROPERTIES};
    assert_int_equal(hxr_EnumerateInstanceExtensionProperties(NULL, 1, &n, props), XR_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(n, 4);
    assert_int_equal(hxr_EnumerateInstanceExtensionProperties(NULL, 4, &n, props), XR_SUCCESS);
    assert_string_equal(props[1].extensionName, XR_KHR_VULKAN_ENABLE2_EXTENSION_NAME);
    assert_int_equal(hxr_EnumerateInstanceExtensionProperties(NULL, 4, NULL, props), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_EnumerateInstanceExtensionProperties("XR_APILAYER_nope", 0, &n, NULL),
                     XR_ERROR_API_LAYER_NOT_PRESENT);

    XrInstance inst;
    assert_int_equal(make_instance(XR_CURRENT_API_VERSION, NULL, 0, &inst), XR_SUCCESS);
    XrPath p, p2;
    assert_int_equal(hxr_StringToPath(inst, "/user/hand/left", &p), XR_SUCCESS);
    assert_int_equal(hxr_StringToPath(inst, "/user/hand/left", &p2), XR_SUCCESS);
    assert_int_equal(p, p2);
    char buf[64];
    assert_int_equal(hxr_PathToString(inst, p, 0, &n, NULL), XR_SUCCESS);
    assert_int_equal(n, strlen("/user/hand/left") + 1);
    assert_int_equal(hxr_PathToString(inst, p, 4, &n, buf), XR_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(n, 16);
    assert_int_equal(hxr_PathToString(inst, p, sizeof buf, &n, buf), XR_SUCCESS);
    assert_string_equal(buf, "/user/hand/left");
    assert_int_equal(hxr_PathToString(inst, 9999, sizeof buf, &n, buf), XR_ERROR_PATH_INVALID);
    assert_int_equal(hxr_PathToString(inst, XR_NULL_PATH, sizeof buf, &n, buf), XR_ERROR_PATH_INVALID);
    const char *bad[] = {"", "user", "/user/", "/user//head", "/User/head", "/user/./head", "/user/../head", "/a b"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_int_equal(hxr_StringToPath(inst, bad[i], &p), XR_ERROR_PATH_FORMAT_INVALID);
    assert_int_equal(hxr_StringToPath(inst, NULL, &p), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_StringToPath(inst, "/a", NULL), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
}

static void test_timespec(void **state)
{
    (void)state;
    XrInstance inst;
    assert_int_equal(make_instance(XR_CURRENT_API_VERSION, all_exts + 3, 1, &inst), XR_SUCCESS);
    struct timespec ts = {12, 345}, back;
    XrTime t;
    assert_int_equal(hxr_ConvertTimespecTimeToTimeKHR(inst, &ts, &t), XR_SUCCESS);
    assert_int_equal(t, 12000000345LL);
    assert_int_equal(hxr_ConvertTimeToTimespecTimeKHR(inst, t, &back), XR_SUCCESS);
    assert_int_equal(back.tv_sec, 12);
    assert_int_equal(back.tv_nsec, 345);
    assert_int_equal(hxr_ConvertTimeToTimespecTimeKHR(inst, 0, &back), XR_ERROR_TIME_INVALID);
    assert_int_equal(hxr_ConvertTimespecTimeToTimeKHR(inst, NULL, &t), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
}

/* ---- actions ---- */

static void test_actions(void **state)
{
    (void)state;
    XrInstance inst;
    assert_int_equal(make_instance(XR_CURRENT_API_VERSION, NULL, 0, &inst), XR_SUCCESS);
    XrActionSetCreateInfo sci = {.type = XR_TYPE_ACTION_SET_CREATE_INFO};
    strcpy(sci.actionSetName, "gameplay");
    strcpy(sci.localizedActionSetName, "Gameplay");
    XrActionSet set, set2;
    assert_int_equal(hxr_CreateActionSet(inst, &sci, &set), XR_SUCCESS);
    assert_int_equal(hxr_CreateActionSet(inst, &sci, &set2), XR_ERROR_NAME_DUPLICATED);
    strcpy(sci.actionSetName, "other");
    assert_int_equal(hxr_CreateActionSet(inst, &sci, &set2), XR_ERROR_LOCALIZED_NAME_DUPLICATED);
    strcpy(sci.actionSetName, "Bad Name");
    assert_int_equal(hxr_CreateActionSet(inst, &sci, &set2), XR_ERROR_PATH_FORMAT_INVALID);
    XrPath left, right, select_click, simple, bogus;
    hxr_StringToPath(inst, "/user/hand/left", &left);
    hxr_StringToPath(inst, "/user/hand/right", &right);
    hxr_StringToPath(inst, "/user/hand/left/input/select/click", &select_click);
    hxr_StringToPath(inst, "/interaction_profiles/khr/simple_controller", &simple);
    hxr_StringToPath(inst, "/interaction_profiles/acme/teapot", &bogus);
    XrPath subs[2] = {left, right};
    XrActionCreateInfo aci = {.type = XR_TYPE_ACTION_CREATE_INFO, .actionType = XR_ACTION_TYPE_BOOLEAN_INPUT,
                              .countSubactionPaths = 2, .subactionPaths = subs};
    strcpy(aci.actionName, "grab");
    strcpy(aci.localizedActionName, "Grab");
    XrAction grab, dup;
    assert_int_equal(hxr_CreateAction(set, &aci, &grab), XR_SUCCESS);
    assert_int_equal(hxr_CreateAction(set, &aci, &dup), XR_ERROR_NAME_DUPLICATED);
    XrActionSuggestedBinding b = {grab, select_click};
    XrInteractionProfileSuggestedBinding sb = {.type = XR_TYPE_INTERACTION_PROFILE_SUGGESTED_BINDING,
                                               .interactionProfile = simple, .countSuggestedBindings = 1,
                                               .suggestedBindings = &b};
    assert_int_equal(hxr_SuggestInteractionProfileBindings(inst, &sb), XR_SUCCESS);
    sb.interactionProfile = bogus;
    assert_int_equal(hxr_SuggestInteractionProfileBindings(inst, &sb), XR_ERROR_PATH_UNSUPPORTED);
    sb.interactionProfile = 4242;
    assert_int_equal(hxr_SuggestInteractionProfileBindings(inst, &sb), XR_ERROR_PATH_INVALID);
    /* destroying the set destroys its actions */
    assert_int_equal(hxr_DestroyActionSet(set), XR_SUCCESS);
    assert_int_equal(hxr_DestroyAction(grab), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_CreateAction(set, &aci, &dup), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_DestroyActionSet(set), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
}

/* ---- system and session on lavapipe ---- */

typedef struct vk_fixture {
    XrInstance inst;
    XrSystemId sys;
    VkInstance vki;
    VkPhysicalDevice phys;
    VkDevice dev;
    uint32_t qfam;
} vk_fixture;

static int vk_setup(void **state)
{
    static vk_fixture f;
    memset(&f, 0, sizeof f);
    *state = &f;
    compositor_pin_driver_libraries(); /* the instance below is not the compositor's */
    if (make_instance(XR_CURRENT_API_VERSION, all_exts, 4, &f.inst) != XR_SUCCESS) return -1;
    XrSystemGetInfo gi = {.type = XR_TYPE_SYSTEM_GET_INFO, .formFactor = XR_FORM_FACTOR_HEAD_MOUNTED_DISPLAY};
    if (hxr_GetSystem(f.inst, &gi, &f.sys) != XR_SUCCESS) return -1;
    return 0;
}

static int vk_teardown(void **state)
{
    vk_fixture *f = *state;
    if (f->dev) vkDestroyDevice(f->dev, NULL);
    if (f->vki) vkDestroyInstance(f->vki, NULL);
    hxr_DestroyInstance(f->inst);
    return 0;
}

static void test_system(void **state)
{
    vk_fixture *f = *state;
    XrSystemProperties sp = {.type = XR_TYPE_SYSTEM_PROPERTIES};
    assert_int_equal(hxr_GetSystemProperties(f->inst, f->sys, &sp), XR_SUCCESS);
    assert_true(sp.trackingProperties.orientationTracking);
    assert_int_equal(hxr_GetSystemProperties(f->inst, f->sys + 1, &sp), XR_ERROR_SYSTEM_INVALID);
    XrSystemGetInfo gi = {.type = XR_TYPE_SYSTEM_GET_INFO, .formFactor = XR_FORM_FACTOR_HANDHELD_DISPLAY};
    XrSystemId id;
    assert_int_equal(hxr_GetSystem(f->inst, &gi, &id), XR_ERROR_FORM_FACTOR_UNSUPPORTED);
    uint32_t n;
    XrViewConfigurationView v[2] = {{.type = XR_TYPE_VIEW_CONFIGURATION_VIEW}, {.type = XR_TYPE_VIEW_CONFIGURATION_VIEW}};
    assert_int_equal(hxr_EnumerateViewConfigurationViews(f->inst, f->sys, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO, 0,
                                                         &n, NULL),
                     XR_SUCCESS);
    assert_int_equal(n, 2);
    assert_int_equal(hxr_EnumerateViewConfigurationViews(f->inst, f->sys, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO, 1,
                                                         &n, v),
                     XR_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(hxr_EnumerateViewConfigurationViews(f->inst, f->sys, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO, 2,
                                                         &n, v),
                     XR_SUCCESS);
    uint32_t w = 0, h = 0;
    hmd_device_get_recommended_size(f->inst ? ((xr_instance *)xr_get(XR_H(f->inst), XR_HT_INSTANCE))->hs.dev : NULL,
                                    HMD_EYE_LEFT, 0, &w, &h);
    assert_int_equal(v[0].recommendedImageRectWidth, w);
    assert_int_equal(v[0].recommendedImageRectHeight, h);
    assert_int_equal(hxr_EnumerateViewConfigurationViews(f->inst, f->sys, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_MONO, 2,
                                                         &n, v),
                     XR_ERROR_VIEW_CONFIGURATION_TYPE_UNSUPPORTED);
    XrEnvironmentBlendMode m[1];
    assert_int_equal(hxr_EnumerateEnvironmentBlendModes(f->inst, f->sys, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO, 1,
                                                        &n, m),
                     XR_SUCCESS);
    assert_int_equal(m[0], XR_ENVIRONMENT_BLEND_MODE_OPAQUE);
    /* a session before the graphics requirements, or without a binding */
    XrSessionCreateInfo sci = {.type = XR_TYPE_SESSION_CREATE_INFO, .systemId = f->sys};
    XrSession s;
    assert_int_equal(hxr_CreateSession(f->inst, &sci, &s), XR_ERROR_GRAPHICS_DEVICE_INVALID);
    XrGraphicsBindingVulkanKHR b = {.type = XR_TYPE_GRAPHICS_BINDING_VULKAN_KHR};
    sci.next = &b;
    assert_int_equal(hxr_CreateSession(f->inst, &sci, &s), XR_ERROR_GRAPHICS_REQUIREMENTS_CALL_MISSING);
}

static int make_vulkan(vk_fixture *f)
{
    XrGraphicsRequirementsVulkanKHR req = {.type = XR_TYPE_GRAPHICS_REQUIREMENTS_VULKAN2_KHR};
    if (hxr_GetVulkanGraphicsRequirementsKHR(f->inst, f->sys, &req) != XR_SUCCESS) return -1;
    VkApplicationInfo ai = {.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO, .apiVersion = VK_API_VERSION_1_1};
    VkInstanceCreateInfo ici = {.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO, .pApplicationInfo = &ai};
    XrVulkanInstanceCreateInfoKHR xci = {.type = XR_TYPE_VULKAN_INSTANCE_CREATE_INFO_KHR, .systemId = f->sys,
                                         .pfnGetInstanceProcAddr = vkGetInstanceProcAddr, .vulkanCreateInfo = &ici};
    VkResult vr;
    if (hxr_CreateVulkanInstanceKHR(f->inst, &xci, &f->vki, &vr) != XR_SUCCESS) return -1;
    XrVulkanGraphicsDeviceGetInfoKHR gdi = {.type = XR_TYPE_VULKAN_GRAPHICS_DEVICE_GET_INFO_KHR, .systemId = f->sys,
                                            .vulkanInstance = f->vki};
    if (hxr_GetVulkanGraphicsDevice2KHR(f->inst, &gdi, &f->phys) != XR_SUCCESS) return -1;
    float prio = 1;
    VkDeviceQueueCreateInfo qci = {.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO, .queueFamilyIndex = 0,
                                   .queueCount = 1, .pQueuePriorities = &prio};
    VkDeviceCreateInfo dci = {.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, .queueCreateInfoCount = 1,
                              .pQueueCreateInfos = &qci};
    XrVulkanDeviceCreateInfoKHR xdi = {.type = XR_TYPE_VULKAN_DEVICE_CREATE_INFO_KHR, .systemId = f->sys,
                                       .pfnGetInstanceProcAddr = vkGetInstanceProcAddr, .vulkanPhysicalDevice = f->phys,
                                       .vulkanCreateInfo = &dci};
    if (hxr_CreateVulkanDeviceKHR(f->inst, &xdi, &f->dev, &vr) != XR_SUCCESS) return -1;
    return 0;
}

static XrResult poll_state(XrInstance inst, XrSessionState *st)
{
    XrEventDataBuffer ev = {.type = XR_TYPE_EVENT_DATA_BUFFER};
    XrResult r = hxr_PollEvent(inst, &ev);
    if (r == XR_SUCCESS && ev.type == XR_TYPE_EVENT_DATA_SESSION_STATE_CHANGED)
        *st = ((XrEventDataSessionStateChanged *)&ev)->state;
    return r;
}

static void test_session_frames(void **state)
{
    vk_fixture *f = *state;
    if (make_vulkan(f)) {
        skip();
        return;
    }
    XrGraphicsBindingVulkanKHR b = {.type = XR_TYPE_GRAPHICS_BINDING_VULKAN_KHR, .instance = f->vki,
                                    .physicalDevice = f->phys, .device = f->dev, .queueFamilyIndex = 0};
    XrSessionCreateInfo sci = {.type = XR_TYPE_SESSION_CREATE_INFO, .next = &b, .systemId = f->sys};
    XrSession s, s2;
    assert_int_equal(hxr_CreateSession(f->inst, &sci, &s), XR_SUCCESS);
    assert_int_equal(hxr_CreateSession(f->inst, &sci, &s2), XR_ERROR_LIMIT_REACHED);
    XrSessionState st = XR_SESSION_STATE_UNKNOWN;
    assert_int_equal(poll_state(f->inst, &st), XR_SUCCESS);
    assert_int_equal(st, XR_SESSION_STATE_IDLE);
    assert_int_equal(poll_state(f->inst, &st), XR_SUCCESS);
    assert_int_equal(st, XR_SESSION_STATE_READY);
    assert_int_equal(poll_state(f->inst, &st), XR_EVENT_UNAVAILABLE);

    /* frame calls before begin */
    XrFrameState fs = {.type = XR_TYPE_FRAME_STATE};
    assert_int_equal(hxr_WaitFrame(s, NULL, &fs), XR_ERROR_SESSION_NOT_RUNNING);
    assert_int_equal(hxr_BeginFrame(s, NULL), XR_ERROR_SESSION_NOT_RUNNING);
    XrSessionBeginInfo bi = {.type = XR_TYPE_SESSION_BEGIN_INFO,
                             .primaryViewConfigurationType = XR_VIEW_CONFIGURATION_TYPE_PRIMARY_MONO};
    assert_int_equal(hxr_BeginSession(s, &bi), XR_ERROR_VIEW_CONFIGURATION_TYPE_UNSUPPORTED);
    bi.primaryViewConfigurationType = XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO;
    assert_int_equal(hxr_BeginSession(s, NULL), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_BeginSession(s, &bi), XR_SUCCESS);
    assert_int_equal(hxr_BeginSession(s, &bi), XR_ERROR_SESSION_RUNNING);

    /* spaces */
    XrReferenceSpaceCreateInfo rci = {.type = XR_TYPE_REFERENCE_SPACE_CREATE_INFO,
                                      .referenceSpaceType = XR_REFERENCE_SPACE_TYPE_LOCAL,
                                      .poseInReferenceSpace = {{0, 0, 0, 1}, {0, 0, 0}}};
    XrSpace local, view, bad;
    assert_int_equal(hxr_CreateReferenceSpace(s, &rci, &local), XR_SUCCESS);
    rci.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_VIEW;
    assert_int_equal(hxr_CreateReferenceSpace(s, &rci, &view), XR_SUCCESS);
    rci.poseInReferenceSpace.orientation.w = 2;
    assert_int_equal(hxr_CreateReferenceSpace(s, &rci, &bad), XR_ERROR_POSE_INVALID);
    uint32_t n;
    XrReferenceSpaceType types[3];
    assert_int_equal(hxr_EnumerateReferenceSpaces(s, 2, &n, types), XR_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(n, 3);

    /* swapchain: order of acquire / wait / release */
    int64_t fmts[8];
    assert_int_equal(hxr_EnumerateSwapchainFormats(s, 1, &n, fmts), XR_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(hxr_EnumerateSwapchainFormats(s, 8, &n, fmts), XR_SUCCESS);
    assert_int_equal(fmts[0], VK_FORMAT_R8G8B8A8_SRGB);
    XrSwapchainCreateInfo cci = {.type = XR_TYPE_SWAPCHAIN_CREATE_INFO,
                                 .usageFlags = XR_SWAPCHAIN_USAGE_COLOR_ATTACHMENT_BIT | XR_SWAPCHAIN_USAGE_SAMPLED_BIT,
                                 .format = VK_FORMAT_B8G8R8A8_SRGB, .sampleCount = 1, .width = 64, .height = 64,
                                 .faceCount = 1, .arraySize = 1, .mipCount = 1};
    XrSwapchain sc, scbad;
    cci.format = VK_FORMAT_R16G16B16A16_SFLOAT;
    assert_int_equal(hxr_CreateSwapchain(s, &cci, &scbad), XR_ERROR_SWAPCHAIN_FORMAT_UNSUPPORTED);
    cci.format = VK_FORMAT_B8G8R8A8_SRGB;
    assert_int_equal(hxr_CreateSwapchain(s, &cci, &sc), XR_SUCCESS);
    XrSwapchainImageVulkanKHR imgs[3];
    for (int i = 0; i < 3; i++) imgs[i] = (XrSwapchainImageVulkanKHR){.type = XR_TYPE_SWAPCHAIN_IMAGE_VULKAN_KHR};
    assert_int_equal(hxr_EnumerateSwapchainImages(sc, 0, &n, NULL), XR_SUCCESS);
    assert_int_equal(n, 3);
    assert_int_equal(hxr_EnumerateSwapchainImages(sc, 2, &n, (XrSwapchainImageBaseHeader *)imgs),
                     XR_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(hxr_EnumerateSwapchainImages(sc, 3, &n, (XrSwapchainImageBaseHeader *)imgs), XR_SUCCESS);
    XrSwapchainImageWaitInfo wi = {.type = XR_TYPE_SWAPCHAIN_IMAGE_WAIT_INFO, .timeout = XR_INFINITE_DURATION};
    uint32_t idx;
    assert_int_equal(hxr_WaitSwapchainImage(sc, &wi), XR_ERROR_CALL_ORDER_INVALID);
    assert_int_equal(hxr_ReleaseSwapchainImage(sc, NULL), XR_ERROR_CALL_ORDER_INVALID);
    assert_int_equal(hxr_AcquireSwapchainImage(sc, NULL, &idx), XR_SUCCESS);
    assert_int_equal(idx, 0);
    assert_int_equal(hxr_ReleaseSwapchainImage(sc, NULL), XR_ERROR_CALL_ORDER_INVALID); /* not waited */
    assert_int_equal(hxr_WaitSwapchainImage(sc, &wi), XR_SUCCESS);
    assert_int_equal(hxr_WaitSwapchainImage(sc, &wi), XR_ERROR_CALL_ORDER_INVALID);
    assert_int_equal(hxr_AcquireSwapchainImage(sc, NULL, &idx), XR_SUCCESS);
    assert_int_equal(hxr_AcquireSwapchainImage(sc, NULL, &idx), XR_SUCCESS);
    assert_int_equal(hxr_AcquireSwapchainImage(sc, NULL, &idx), XR_ERROR_CALL_ORDER_INVALID); /* all 3 out */
    for (int i = 0; i < 3; i++) {
        assert_int_equal(hxr_WaitSwapchainImage(sc, &wi), i == 0 ? XR_ERROR_CALL_ORDER_INVALID : XR_SUCCESS);
        assert_int_equal(hxr_ReleaseSwapchainImage(sc, NULL), XR_SUCCESS);
    }

    /* frames: order */
    assert_int_equal(hxr_BeginFrame(s, NULL), XR_ERROR_CALL_ORDER_INVALID);
    XrFrameEndInfo ei = {.type = XR_TYPE_FRAME_END_INFO, .environmentBlendMode = XR_ENVIRONMENT_BLEND_MODE_OPAQUE};
    assert_int_equal(hxr_EndFrame(s, &ei), XR_ERROR_CALL_ORDER_INVALID);
    assert_int_equal(hxr_WaitFrame(s, NULL, NULL), XR_ERROR_VALIDATION_FAILURE);
    assert_int_equal(hxr_WaitFrame(s, NULL, &fs), XR_SUCCESS);
    assert_true(fs.predictedDisplayTime > 0);
    assert_true(fs.predictedDisplayPeriod > 10000000 && fs.predictedDisplayPeriod < 12000000);
    assert_int_equal(poll_state(f->inst, &st), XR_SUCCESS);
    assert_int_equal(st, XR_SESSION_STATE_SYNCHRONIZED);
    assert_int_equal(hxr_BeginFrame(s, NULL), XR_SUCCESS);
    ei.displayTime = 0;
    assert_int_equal(hxr_EndFrame(s, &ei), XR_ERROR_TIME_INVALID);
    ei.displayTime = fs.predictedDisplayTime;
    ei.environmentBlendMode = XR_ENVIRONMENT_BLEND_MODE_ADDITIVE;
    assert_int_equal(hxr_EndFrame(s, &ei), XR_ERROR_ENVIRONMENT_BLEND_MODE_UNSUPPORTED);
    ei.environmentBlendMode = XR_ENVIRONMENT_BLEND_MODE_OPAQUE;
    ei.layerCount = 1;
    const XrCompositionLayerBaseHeader *nolayer = NULL;
    ei.layers = &nolayer;
    assert_int_equal(hxr_EndFrame(s, &ei), XR_ERROR_LAYER_INVALID);
    /* a projection layer of one view */
    XrCompositionLayerProjectionView pv[2] = {
        {.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION_VIEW, .pose = {{0, 0, 0, 1}, {0, 0, 0}},
         .subImage = {sc, {{0, 0}, {64, 64}}, 0}},
        {.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION_VIEW, .pose = {{0, 0, 0, 1}, {0, 0, 0}},
         .subImage = {sc, {{0, 0}, {64, 64}}, 0}}};
    XrCompositionLayerProjection proj = {.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION, .space = local,
                                         .viewCount = 1, .views = pv};
    const XrCompositionLayerBaseHeader *layer = (const XrCompositionLayerBaseHeader *)&proj;
    ei.layers = &layer;
    assert_int_equal(hxr_EndFrame(s, &ei), XR_ERROR_VALIDATION_FAILURE);
    proj.viewCount = 2;
    pv[1].subImage.imageRect.extent.width = 65;
    assert_int_equal(hxr_EndFrame(s, &ei), XR_ERROR_SWAPCHAIN_RECT_INVALID);
    pv[1].subImage.imageRect.extent.width = 64;
    assert_int_equal(hxr_EndFrame(s, &ei), XR_SUCCESS); /* composited */
    assert_int_equal(hxr_EndFrame(s, &ei), XR_ERROR_CALL_ORDER_INVALID);
    assert_int_equal(poll_state(f->inst, &st), XR_SUCCESS);
    assert_int_equal(st, XR_SESSION_STATE_VISIBLE);
    assert_int_equal(poll_state(f->inst, &st), XR_SUCCESS);
    assert_int_equal(st, XR_SESSION_STATE_FOCUSED);
    xr_session *xs = xr_session_get(s);
    assert_int_equal(xs->frames_composited, 1);
    /* two waits, then two begins: the second discards */
    assert_int_equal(hxr_WaitFrame(s, NULL, &fs), XR_SUCCESS);
    XrTime t1 = fs.predictedDisplayTime;
    assert_int_equal(hxr_BeginFrame(s, NULL), XR_SUCCESS);
    assert_int_equal(hxr_WaitFrame(s, NULL, &fs), XR_SUCCESS);
    assert_true(fs.predictedDisplayTime > t1);
    assert_int_equal(hxr_BeginFrame(s, NULL), XR_FRAME_DISCARDED);
    ei.displayTime = fs.predictedDisplayTime;
    ei.layerCount = 0;
    assert_int_equal(hxr_EndFrame(s, &ei), XR_SUCCESS);

    /* views */
    XrViewLocateInfo li = {.type = XR_TYPE_VIEW_LOCATE_INFO,
                           .viewConfigurationType = XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO,
                           .displayTime = fs.predictedDisplayTime, .space = local};
    XrViewState vs = {.type = XR_TYPE_VIEW_STATE};
    XrView views[2] = {{.type = XR_TYPE_VIEW}, {.type = XR_TYPE_VIEW}};
    assert_int_equal(hxr_LocateViews(s, &li, &vs, 1, &n, views), XR_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(n, 2);
    assert_int_equal(hxr_LocateViews(s, &li, &vs, 2, &n, views), XR_SUCCESS);
    assert_true(views[0].fov.angleLeft < 0 && views[0].fov.angleRight > 0);
    assert_true(views[0].fov.angleUp > 0 && views[0].fov.angleDown < 0);
    li.displayTime = 0;
    assert_int_equal(hxr_LocateViews(s, &li, &vs, 2, &n, views), XR_ERROR_TIME_INVALID);
    li.displayTime = fs.predictedDisplayTime;
    li.space = (XrSpace)(uintptr_t)0x77;
    assert_int_equal(hxr_LocateViews(s, &li, &vs, 2, &n, views), XR_ERROR_HANDLE_INVALID);
    XrSpaceLocation loc = {.type = XR_TYPE_SPACE_LOCATION};
    assert_int_equal(hxr_LocateSpace(view, local, fs.predictedDisplayTime, &loc), XR_SUCCESS);
    assert_int_equal(hxr_DestroySpace(view), XR_SUCCESS);
    assert_int_equal(hxr_LocateSpace(view, local, fs.predictedDisplayTime, &loc), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_DestroySpace(view), XR_ERROR_HANDLE_INVALID);

    /* visibility mask, two-call */
    XrVisibilityMaskKHR mask = {.type = XR_TYPE_VISIBILITY_MASK_KHR};
    assert_int_equal(hxr_GetVisibilityMaskKHR(s, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO, 0,
                                              XR_VISIBILITY_MASK_TYPE_HIDDEN_TRIANGLE_MESH_KHR, &mask),
                     XR_SUCCESS);
    assert_true(mask.vertexCountOutput > 0 && mask.indexCountOutput > 0);
    XrVector2f vtx[4];
    uint32_t ind[4];
    mask.vertexCapacityInput = 4;
    mask.vertices = vtx;
    mask.indexCapacityInput = 4;
    mask.indices = ind;
    assert_int_equal(hxr_GetVisibilityMaskKHR(s, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO, 0,
                                              XR_VISIBILITY_MASK_TYPE_HIDDEN_TRIANGLE_MESH_KHR, &mask),
                     XR_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(hxr_GetVisibilityMaskKHR(s, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO, 2,
                                              XR_VISIBILITY_MASK_TYPE_HIDDEN_TRIANGLE_MESH_KHR, &mask),
                     XR_ERROR_VALIDATION_FAILURE);

    /* exit */
    assert_int_equal(hxr_EndSession(s), XR_ERROR_SESSION_NOT_STOPPING);
    assert_int_equal(hxr_RequestExitSession(s), XR_SUCCESS);
    XrSessionState seen[4];
    for (int i = 0; i < 3; i++) assert_int_equal(poll_state(f->inst, &seen[i]), XR_SUCCESS);
    assert_int_equal(seen[0], XR_SESSION_STATE_VISIBLE);
    assert_int_equal(seen[1], XR_SESSION_STATE_SYNCHRONIZED);
    assert_int_equal(seen[2], XR_SESSION_STATE_STOPPING);
    assert_int_equal(hxr_EndSession(s), XR_SUCCESS);
    assert_int_equal(poll_state(f->inst, &st), XR_SUCCESS);
    assert_int_equal(st, XR_SESSION_STATE_IDLE);
    assert_int_equal(poll_state(f->inst, &st), XR_SUCCESS);
    assert_int_equal(st, XR_SESSION_STATE_EXITING);
    assert_int_equal(hxr_WaitFrame(s, NULL, &fs), XR_ERROR_SESSION_NOT_RUNNING);
    /* destroying the session destroys its children */
    assert_int_equal(hxr_DestroySession(s), XR_SUCCESS);
    assert_int_equal(hxr_DestroySwapchain(sc), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_DestroySpace(local), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_DestroySession(s), XR_ERROR_HANDLE_INVALID);
    assert_int_equal(hxr_BeginSession(s, &bi), XR_ERROR_HANDLE_INVALID);
}

int main(void)
{
    setenv("HMD_XR_QUIET", "1", 1);
    setenv("HMD_XR_COMPOSITOR", "copy", 0); /* frames through the adapter's CPU path: fast */
    unsetenv("HMD_XR_STATS");
    unsetenv("HMD_XR_DUMP_PNG");
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_handle_table),
        cmocka_unit_test(test_state_machine_lifecycle),
        cmocka_unit_test(test_state_machine_loss),
        cmocka_unit_test(test_state_machine_restart),
        cmocka_unit_test(test_negotiate),
        cmocka_unit_test(test_proc_addr),
        cmocka_unit_test(test_instance_errors),
        cmocka_unit_test(test_two_call),
        cmocka_unit_test(test_timespec),
        cmocka_unit_test(test_actions),
        cmocka_unit_test_setup_teardown(test_system, vk_setup, vk_teardown),
        cmocka_unit_test_setup_teardown(test_session_frames, vk_setup, vk_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
