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
#include <dirent.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>
#include <math.h>
#include <png.h>
#include <pthread.h>
#include <unistd.h>

#include "compositor.h"
#include "xr_device.h"
#include "xr_entry.h"
#include "xr_loader.h"
#include "xr_math.h"
#include "xr_profiles.h"
#include "xr_world.h"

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

/* ---- names and binding paths (the CTS's xrCreateAction*, xrSuggestInteractionProfileBindings) ---- */

static void test_action_names(void **state)
{
    (void)state;
    XrInstance inst;
    assert_int_equal(make_instance(XR_CURRENT_API_VERSION, NULL, 0, &inst), XR_SUCCESS);
    XrActionSetCreateInfo sci = {.type = XR_TYPE_ACTION_SET_CREATE_INFO};
    strcpy(sci.localizedActionSetName, "Set");
    XrActionSet set;
    assert_int_equal(hxr_CreateActionSet(inst, &sci, &set), XR_ERROR_NAME_INVALID); /* empty name */
    strcpy(sci.actionSetName, "a/b");
    assert_int_equal(hxr_CreateActionSet(inst, &sci, &set), XR_ERROR_PATH_FORMAT_INVALID);
    strcpy(sci.actionSetName, "set");
    assert_int_equal(hxr_CreateActionSet(inst, &sci, &set), XR_SUCCESS);
    XrActionCreateInfo aci = {.type = XR_TYPE_ACTION_CREATE_INFO, .actionType = XR_ACTION_TYPE_BOOLEAN_INPUT};
    strcpy(aci.localizedActionName, "Act");
    XrAction a;
    assert_int_equal(hxr_CreateAction(set, &aci, &a), XR_ERROR_NAME_INVALID);
    strcpy(aci.actionName, "A");
    assert_int_equal(hxr_CreateAction(set, &aci, &a), XR_ERROR_PATH_FORMAT_INVALID);
    strcpy(aci.actionName, "act");
    aci.localizedActionName[0] = 0;
    assert_int_equal(hxr_CreateAction(set, &aci, &a), XR_ERROR_LOCALIZED_NAME_INVALID);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
}

/* An action set "set" and in it an action named name of type t. */
static void make_set_action(XrInstance inst, XrActionSet *set, const char *name, XrActionType t, uint32_t n_sub,
                            const XrPath *subs, XrAction *a)
{
    if (*set == XR_NULL_HANDLE) {
        XrActionSetCreateInfo sci = {.type = XR_TYPE_ACTION_SET_CREATE_INFO};
        strcpy(sci.actionSetName, "set");
        strcpy(sci.localizedActionSetName, "Set");
        assert_int_equal(hxr_CreateActionSet(inst, &sci, set), XR_SUCCESS);
    }
    XrActionCreateInfo aci = {.type = XR_TYPE_ACTION_CREATE_INFO, .actionType = t, .countSubactionPaths = n_sub,
                              .subactionPaths = subs};
    snprintf(aci.actionName, sizeof aci.actionName, "%s", name);
    snprintf(aci.localizedActionName, sizeof aci.localizedActionName, "localized %s", name);
    assert_int_equal(hxr_CreateAction(*set, &aci, a), XR_SUCCESS);
}

static XrResult suggest(XrInstance inst, XrAction a, const char *profile, const char *binding)
{
    XrPath ip, bp;
    if (hxr_StringToPath(inst, profile, &ip) != XR_SUCCESS || hxr_StringToPath(inst, binding, &bp) != XR_SUCCESS)
        return XR_ERROR_RUNTIME_FAILURE;
    XrActionSuggestedBinding b = {a, bp};
    XrInteractionProfileSuggestedBinding sb = {.type = XR_TYPE_INTERACTION_PROFILE_SUGGESTED_BINDING,
                                               .interactionProfile = ip, .countSuggestedBindings = 1,
                                               .suggestedBindings = &b};
    return hxr_SuggestInteractionProfileBindings(inst, &sb);
}

static int has_all(const char *requires, void *ctx)
{
    (void)requires;
    (void)ctx;
    return 1;
}

static void test_binding_paths(void **state)
{
    (void)state;
    /* The table against the spec's lists: the nine 1.0 profiles, the Vive
     * controller's 13 core components (system, squeeze, menu, trigger
     * click/value, trackpad, x, y, click, touch, grip, aim, haptic). */
    assert_int_equal(xr_profile_count, 9);
    const xr_profile *vive = xr_profile_find("/interaction_profiles/htc/vive_controller");
    assert_non_null(vive);
    uint32_t core = 0;
    for (uint32_t i = 0; i < vive->n_components; i++) core += vive->components[i].requires == NULL;
    assert_int_equal(core, 13);
    assert_null(xr_profile_find("/interaction_profiles/htc/vive_cosmos_controller")); /* an extension's */

    XrInstance inst;
    assert_int_equal(make_instance(XR_CURRENT_API_VERSION, NULL, 0, &inst), XR_SUCCESS);
    XrActionSet set = XR_NULL_HANDLE;
    XrAction a;
    make_set_action(inst, &set, "act", XR_ACTION_TYPE_BOOLEAN_INPUT, 0, NULL, &a);
#define SIMPLE "/interaction_profiles/khr/simple_controller"
#define TOUCH "/interaction_profiles/oculus/touch_controller"
#define VIVE_PRO "/interaction_profiles/htc/vive_pro"
    static const struct {
        const char *profile, *binding;
        XrResult want;
    } cases[] = {
        {SIMPLE, "/user/hand/left/input/select/click", XR_SUCCESS},
        {SIMPLE, "/user/hand/left/input/select", XR_SUCCESS}, /* an identifier: the runtime picks */
        {SIMPLE, "/user/hand/right/input/select/click/invalid", XR_ERROR_PATH_UNSUPPORTED},
        {SIMPLE, "/user/hand/right/input", XR_ERROR_PATH_UNSUPPORTED},
        {SIMPLE, "/user/hand/right", XR_ERROR_PATH_UNSUPPORTED},
        {SIMPLE, "/user/hand/left/input_bad/menu/click", XR_ERROR_PATH_UNSUPPORTED},
        {SIMPLE, "/user/head/input/select/click", XR_ERROR_PATH_UNSUPPORTED},
        /* 1.1 and extension paths on a 1.0 instance without the extensions */
        {SIMPLE, "/user/hand/left/input/grip_surface/pose", XR_ERROR_PATH_UNSUPPORTED},
        {SIMPLE, "/user/hand/left/input/palm_ext/pose", XR_ERROR_PATH_UNSUPPORTED},
        {TOUCH, "/user/hand/left/input/trigger/proximity", XR_ERROR_PATH_UNSUPPORTED},
        {TOUCH, "/user/hand/left/input/thumbstick/dpad_up", XR_ERROR_PATH_UNSUPPORTED},
        {TOUCH, "/user/hand/left/input/trigger/proximity_fb", XR_ERROR_PATH_UNSUPPORTED},
        /* per-hand components: X on the left Touch only, system on the right */
        {TOUCH, "/user/hand/left/input/x/click", XR_SUCCESS},
        {TOUCH, "/user/hand/right/input/x/click", XR_ERROR_PATH_UNSUPPORTED},
        {TOUCH, "/user/hand/right/input/system/click", XR_SUCCESS},
        {VIVE_PRO, "/user/head/input/volume_up/click", XR_SUCCESS},
        {VIVE_PRO, "/user/hand/left/input/system/click", XR_ERROR_PATH_UNSUPPORTED},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        XrResult r = suggest(inst, a, cases[i].profile, cases[i].binding);
        if (r != cases[i].want) fail_msg("%s %s: %d, want %d", cases[i].profile, cases[i].binding, r, cases[i].want);
    }
    /* the same table with every requirement met takes the gated paths */
    const xr_profile *sp = xr_profile_find(SIMPLE);
    assert_true(xr_profile_binding_ok(sp, "/user/hand/left/input/grip_surface/pose", has_all, NULL));
    assert_false(xr_profile_binding_ok(sp, "/user/hand/left/input/grip_surface/pose", xr_instance_has,
                                       xr_instance_get(inst)));
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
}

/* ---- the system is tracked when xrGetSystem returns ---- */

static void test_system_pose_ready(void **state)
{
    (void)state;
    XrInstance inst;
    assert_int_equal(make_instance(XR_CURRENT_API_VERSION, NULL, 0, &inst), XR_SUCCESS);
    XrSystemGetInfo gi = {.type = XR_TYPE_SYSTEM_GET_INFO, .formFactor = XR_FORM_FACTOR_HEAD_MOUNTED_DISPLAY};
    XrSystemId id;
    assert_int_equal(hxr_GetSystem(inst, &gi, &id), XR_SUCCESS);
    /* at once, as the CTS's first xrLocateViews does: orientation valid */
    hmd_pose p;
    memset(&p, 0, sizeof p);
    assert_true(hmd_device_locate(xr_instance_get(inst)->hs.dev, xr_now_ns(), &p) >= 0);
    assert_true(p.flags & HMD_POSE_VALID);
    assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
}

/* HMD_XR_RENDER_SCALE: the recommended eye size the runtime reports is the
 * optics' at that scale; a value that is not a number is ignored. */
static void test_render_scale_env(void **state)
{
    (void)state;
    const char *vals[2] = {"0.5", "half"};
    const double want[2] = {0.5, 1.0};
    for (int i = 0; i < 2; i++) {
        setenv("HMD_XR_RENDER_SCALE", vals[i], 1);
        XrInstance inst;
        assert_int_equal(make_instance(XR_CURRENT_API_VERSION, NULL, 0, &inst), XR_SUCCESS);
        XrSystemGetInfo gi = {.type = XR_TYPE_SYSTEM_GET_INFO, .formFactor = XR_FORM_FACTOR_HEAD_MOUNTED_DISPLAY};
        XrSystemId id;
        assert_int_equal(hxr_GetSystem(inst, &gi, &id), XR_SUCCESS);
        XrViewConfigurationView v[2] = {{.type = XR_TYPE_VIEW_CONFIGURATION_VIEW},
                                        {.type = XR_TYPE_VIEW_CONFIGURATION_VIEW}};
        uint32_t n, w, h;
        assert_int_equal(hxr_EnumerateViewConfigurationViews(inst, id, XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO, 2,
                                                             &n, v),
                         XR_SUCCESS);
        assert_int_equal(hmd_device_get_recommended_size(xr_instance_get(inst)->hs.dev, HMD_EYE_LEFT, want[i], &w, &h),
                         HMD_SUCCESS);
        assert_int_equal(v[0].recommendedImageRectWidth, w);
        assert_int_equal(v[0].recommendedImageRectHeight, h);
        assert_int_equal(hxr_DestroyInstance(inst), XR_SUCCESS);
    }
    unsetenv("HMD_XR_RENDER_SCALE");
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
    assert_non_null(xs->present);
    xr_present_flush(xs->present); /* xrEndFrame handed it over; the thread composites it */
    xr_present_stats ps;
    xr_present_get_stats(xs->present, &ps);
    assert_int_equal(ps.submitted, 1);
    assert_int_equal(ps.composited, 1);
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

/* ---- frames beside the compositor thread ---- */

/* A running session on the fixture's device (IDLE, READY polled, begun) and
 * a VIEW space in it; XR_NULL_HANDLE when there is no Vulkan device. */
static XrSession running_session(vk_fixture *f, XrSpace *view)
{
    if (make_vulkan(f)) return XR_NULL_HANDLE;
    XrGraphicsBindingVulkanKHR b = {.type = XR_TYPE_GRAPHICS_BINDING_VULKAN_KHR, .instance = f->vki,
                                    .physicalDevice = f->phys, .device = f->dev, .queueFamilyIndex = 0};
    XrSessionCreateInfo sci = {.type = XR_TYPE_SESSION_CREATE_INFO, .next = &b, .systemId = f->sys};
    XrSession s;
    assert_int_equal(hxr_CreateSession(f->inst, &sci, &s), XR_SUCCESS);
    XrSessionState st;
    for (int i = 0; i < 2; i++) assert_int_equal(poll_state(f->inst, &st), XR_SUCCESS);
    XrSessionBeginInfo bi = {.type = XR_TYPE_SESSION_BEGIN_INFO,
                             .primaryViewConfigurationType = XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO};
    assert_int_equal(hxr_BeginSession(s, &bi), XR_SUCCESS);
    XrReferenceSpaceCreateInfo rci = {.type = XR_TYPE_REFERENCE_SPACE_CREATE_INFO,
                                      .referenceSpaceType = XR_REFERENCE_SPACE_TYPE_VIEW,
                                      .poseInReferenceSpace = {{0, 0, 0, 1}, {0, 0, 0}}};
    assert_int_equal(hxr_CreateReferenceSpace(s, &rci, view), XR_SUCCESS);
    return s;
}

static XrSwapchain color_swapchain(XrSession s, uint32_t w, uint32_t h, VkImage img[3])
{
    XrSwapchainCreateInfo ci = {.type = XR_TYPE_SWAPCHAIN_CREATE_INFO,
                                .usageFlags = XR_SWAPCHAIN_USAGE_COLOR_ATTACHMENT_BIT | XR_SWAPCHAIN_USAGE_TRANSFER_DST_BIT,
                                .format = VK_FORMAT_R8G8B8A8_SRGB, .sampleCount = 1, .width = w, .height = h,
                                .faceCount = 1, .arraySize = 1, .mipCount = 1};
    XrSwapchain sc;
    assert_int_equal(hxr_CreateSwapchain(s, &ci, &sc), XR_SUCCESS);
    XrSwapchainImageVulkanKHR im[3];
    for (int i = 0; i < 3; i++) im[i] = (XrSwapchainImageVulkanKHR){.type = XR_TYPE_SWAPCHAIN_IMAGE_VULKAN_KHR};
    uint32_t n;
    assert_int_equal(hxr_EnumerateSwapchainImages(sc, 3, &n, (XrSwapchainImageBaseHeader *)im), XR_SUCCESS);
    for (int i = 0; i < 3; i++) img[i] = im[i].image;
    return sc;
}

/* The app's rendering: the acquired image cleared to one colour on the
 * app's queue (left in COLOR_ATTACHMENT_OPTIMAL, as it was handed out). */
static void render_clear(vk_fixture *f, XrSwapchain sc, const VkImage img[3], float r, float g, float b)
{
    uint32_t idx;
    assert_int_equal(hxr_AcquireSwapchainImage(sc, NULL, &idx), XR_SUCCESS);
    XrSwapchainImageWaitInfo wi = {.type = XR_TYPE_SWAPCHAIN_IMAGE_WAIT_INFO, .timeout = XR_INFINITE_DURATION};
    assert_int_equal(hxr_WaitSwapchainImage(sc, &wi), XR_SUCCESS);
    VkCommandPoolCreateInfo pci = {.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO, .queueFamilyIndex = 0};
    VkCommandPool pool;
    assert_int_equal(vkCreateCommandPool(f->dev, &pci, NULL, &pool), VK_SUCCESS);
    VkCommandBufferAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO, .commandPool = pool,
                                      .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY, .commandBufferCount = 1};
    VkCommandBuffer cmd;
    assert_int_equal(vkAllocateCommandBuffers(f->dev, &ai, &cmd), VK_SUCCESS);
    VkCommandBufferBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    vkBeginCommandBuffer(cmd, &bi);
    VkImageSubresourceRange range = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    VkImageMemoryBarrier to = {.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
                               .srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
                               .dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT,
                               .oldLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                               .newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                               .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                               .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED, .image = img[idx],
                               .subresourceRange = range};
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, NULL, 0,
                         NULL, 1, &to);
    VkClearColorValue c = {.float32 = {r, g, b, 1}};
    vkCmdClearColorImage(cmd, img[idx], VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &c, 1, &range);
    VkImageMemoryBarrier back = to;
    back.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    back.dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    back.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    back.newLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 0, NULL, 0,
                         NULL, 1, &back);
    vkEndCommandBuffer(cmd);
    VkQueue q;
    vkGetDeviceQueue(f->dev, 0, 0, &q);
    VkSubmitInfo si = {.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO, .commandBufferCount = 1, .pCommandBuffers = &cmd};
    assert_int_equal(vkQueueSubmit(q, 1, &si, VK_NULL_HANDLE), VK_SUCCESS);
    assert_int_equal(hxr_ReleaseSwapchainImage(sc, NULL), XR_SUCCESS);
    /* The runtime's copy is queued behind this on the same queue; the pool
     * may go once the queue is idle. */
    vkQueueWaitIdle(q);
    vkDestroyCommandPool(f->dev, pool, NULL);
}

/* xrEndFrame with one projection layer: both eyes the whole size x size
 * image of sc, looking ahead in view space. */
static XrResult end_projection(XrSession s, XrSpace view, XrSwapchain sc, int32_t size, XrTime t)
{
    XrCompositionLayerProjectionView pv[2];
    for (int e = 0; e < 2; e++)
        pv[e] = (XrCompositionLayerProjectionView){.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION_VIEW,
                                                   .pose = {{0, 0, 0, 1}, {0, 0, 0}},
                                                   .fov = {-0.8f, 0.8f, 0.8f, -0.8f},
                                                   .subImage = {sc, {{0, 0}, {size, size}}, 0}};
    XrCompositionLayerProjection proj = {.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION, .space = view,
                                         .viewCount = 2, .views = pv};
    const XrCompositionLayerBaseHeader *layer = (const XrCompositionLayerBaseHeader *)&proj;
    XrFrameEndInfo ei = {.type = XR_TYPE_FRAME_END_INFO, .displayTime = t,
                         .environmentBlendMode = XR_ENVIRONMENT_BLEND_MODE_OPAQUE, .layerCount = 1, .layers = &layer};
    return hxr_EndFrame(s, &ei);
}

typedef struct pipe_frames {
    vk_fixture *f;
    XrSession s;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    XrFrameState queued[64];
    uint32_t head, count, done, n, max_depth;
    XrResult wait_rc;
} pipe_frames;

/* The CTS's Timed_Pipelined_Frame_Submission shape: xrWaitFrame on its own
 * thread, handing frame states to the render thread, which begins, renders
 * and ends them; frame N+1's wait runs while frame N renders. Every fourth
 * render is slow: the waits must not run ahead of the begins. */
static void *wait_thread(void *arg)
{
    pipe_frames *p = arg;
    for (uint32_t i = 0; i < p->n; i++) {
        XrFrameState fs = {.type = XR_TYPE_FRAME_STATE};
        XrResult r = hxr_WaitFrame(p->s, NULL, &fs);
        pthread_mutex_lock(&p->mu);
        if (r != XR_SUCCESS) p->wait_rc = r;
        p->queued[(p->head + p->count++) % 64] = fs;
        if (p->count > p->max_depth) p->max_depth = p->count;
        pthread_cond_signal(&p->cv);
        pthread_mutex_unlock(&p->mu);
        if (r != XR_SUCCESS) break;
    }
    pthread_mutex_lock(&p->mu);
    p->done = 1;
    pthread_cond_signal(&p->cv);
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

static void test_pipelined_frames(void **state)
{
    vk_fixture *f = *state;
    XrSpace view;
    XrSession s = running_session(f, &view);
    if (!s) skip();
    VkImage img[3];
    XrSwapchain sc = color_swapchain(s, 64, 64, img);
    pipe_frames p = {.f = f, .s = s, .n = 40, .wait_rc = XR_SUCCESS};
    pthread_mutex_init(&p.mu, NULL);
    pthread_cond_init(&p.cv, NULL);
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, wait_thread, &p), 0);
    XrTime last = 0;
    int64_t period = 0;
    uint32_t ended = 0, off_grid = 0;
    for (;;) {
        pthread_mutex_lock(&p.mu);
        while (!p.count && !p.done) pthread_cond_wait(&p.cv, &p.mu);
        if (!p.count) {
            pthread_mutex_unlock(&p.mu);
            break;
        }
        XrFrameState fs = p.queued[p.head];
        p.head = (p.head + 1) % 64;
        p.count--;
        pthread_mutex_unlock(&p.mu);
        /* Each frame aims at a later vblank than the one before, on the grid. */
        assert_true(fs.predictedDisplayTime > last);
        if (last) {
            double k = (double)(fs.predictedDisplayTime - last) / (double)fs.predictedDisplayPeriod;
            if (fabs(k - floor(k + 0.5)) > 0.1) off_grid++;
        }
        last = fs.predictedDisplayTime;
        period = fs.predictedDisplayPeriod;
        assert_int_equal(hxr_BeginFrame(s, NULL), XR_SUCCESS);
        render_clear(f, sc, img, 0.5f, 0.5f, 0.5f);
        if (ended % 4 == 0) usleep(25000); /* now and then a render slower than two vblanks */
        assert_int_equal(end_projection(s, view, sc, 64, fs.predictedDisplayTime), XR_SUCCESS);
        ended++;
    }
    pthread_join(t, NULL);
    assert_int_equal(p.wait_rc, XR_SUCCESS);
    assert_int_equal(ended, p.n);
    assert_true(period > 10000000 && period < 12000000);
    assert_true(off_grid <= 2); /* the vsync model may re-anchor once as real vsyncs arrive */
    /* xrWaitFrame blocked until the previous frame was begun: never more
     * than one frame state waiting for the render thread. */
    assert_int_equal(p.max_depth, 1);
    /* Every submitted frame was either composited or dropped for a newer one. */
    xr_session *xs = xr_session_get(s);
    xr_present_flush(xs->present);
    xr_present_stats ps;
    xr_present_get_stats(xs->present, &ps);
    assert_int_equal(ps.submitted, p.n);
    assert_true(ps.composited >= 1);
    assert_int_equal(ps.composited + ps.dropped, ps.submitted);
    assert_int_equal(hxr_DestroySession(s), XR_SUCCESS);
    pthread_cond_destroy(&p.cv);
    pthread_mutex_destroy(&p.mu);
}

/* The panel as the runtime dumped it (HMD_XR_DUMP_PNG), RGBA. */
static uint8_t *read_png(const char *path, uint32_t *w, uint32_t *h)
{
    png_image im;
    memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&im, path)) return NULL;
    im.format = PNG_FORMAT_RGBA;
    uint8_t *buf = malloc(PNG_IMAGE_SIZE(im));
    if (buf && !png_image_finish_read(&im, NULL, buf, 0, NULL)) {
        free(buf);
        return NULL;
    }
    *w = im.width;
    *h = im.height;
    return buf;
}

/* A quad layer 1 m ahead (view space), 0.5 m square, green over a black
 * projection: in the copy compositor (no distortion: each eye image scaled
 * onto its panel half) it covers the pixels its corners project to through
 * the views' fov, and only those. */
static void test_quad_layer(void **state)
{
    vk_fixture *f = *state;
    const uint32_t ew = 200, eh = 200;
    XrSpace view;
    XrSession s = running_session(f, &view);
    if (!s) skip();
    VkImage pimg[3], qimg[3];
    XrSwapchain psc = color_swapchain(s, ew, eh, pimg), qsc = color_swapchain(s, 32, 32, qimg);
    XrFrameState fs = {.type = XR_TYPE_FRAME_STATE};
    assert_int_equal(hxr_WaitFrame(s, NULL, &fs), XR_SUCCESS);
    assert_int_equal(hxr_BeginFrame(s, NULL), XR_SUCCESS);
    XrViewLocateInfo li = {.type = XR_TYPE_VIEW_LOCATE_INFO,
                           .viewConfigurationType = XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO,
                           .displayTime = fs.predictedDisplayTime, .space = view};
    XrViewState vs = {.type = XR_TYPE_VIEW_STATE};
    XrView views[2] = {{.type = XR_TYPE_VIEW}, {.type = XR_TYPE_VIEW}};
    uint32_t n;
    assert_int_equal(hxr_LocateViews(s, &li, &vs, 2, &n, views), XR_SUCCESS);
    render_clear(f, psc, pimg, 0, 0, 0);
    render_clear(f, qsc, qimg, 0, 1, 0);
    XrCompositionLayerProjectionView pv[2];
    for (int e = 0; e < 2; e++)
        pv[e] = (XrCompositionLayerProjectionView){.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION_VIEW,
                                                   .pose = views[e].pose, .fov = views[e].fov,
                                                   .subImage = {psc, {{0, 0}, {(int32_t)ew, (int32_t)eh}}, 0}};
    XrCompositionLayerProjection proj = {.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION, .space = view,
                                         .viewCount = 2, .views = pv};
    XrCompositionLayerQuad quad = {.type = XR_TYPE_COMPOSITION_LAYER_QUAD, .space = view,
                                   .eyeVisibility = XR_EYE_VISIBILITY_BOTH,
                                   .subImage = {qsc, {{0, 0}, {32, 32}}, 0},
                                   .pose = {{0, 0, 0, 1}, {0, 0, -1}}, .size = {0.5f, 0.5f}};
    const XrCompositionLayerBaseHeader *layers[2] = {(const XrCompositionLayerBaseHeader *)&proj,
                                                     (const XrCompositionLayerBaseHeader *)&quad};
    XrFrameEndInfo ei = {.type = XR_TYPE_FRAME_END_INFO, .displayTime = fs.predictedDisplayTime,
                         .environmentBlendMode = XR_ENVIRONMENT_BLEND_MODE_OPAQUE, .layerCount = 2,
                         .layers = layers};
    assert_int_equal(hxr_EndFrame(s, &ei), XR_SUCCESS);
    char png[] = "/tmp/libhmd-test-quad-XXXXXX";
    int fd = mkstemp(png);
    assert_true(fd >= 0);
    close(fd);
    setenv("HMD_XR_DUMP_PNG", png, 1);
    assert_int_equal(hxr_DestroySession(s), XR_SUCCESS); /* the last frame composited and dumped */
    unsetenv("HMD_XR_DUMP_PNG");
    uint32_t pw = 0, ph = 0;
    uint8_t *panel = read_png(png, &pw, &ph);
    unlink(png);
    assert_non_null(panel);
    uint32_t half = pw / 2;
    for (int e = 0; e < 2; e++) {
        /* Where the corners land in the eye image, through the view's fov
         * (the eye is offset from the view space's origin). */
        XrPosef inv = xr_pose_inv(views[e].pose);
        double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
        const XrFovf *fv = &views[e].fov;
        double tl = tan(fv->angleLeft), tr = tan(fv->angleRight), tu = tan(fv->angleUp), td = tan(fv->angleDown);
        for (int c = 0; c < 4; c++) {
            XrVector3f corner = {(c & 1) ? 0.25f : -0.25f, (c & 2) ? 0.25f : -0.25f, -1};
            XrVector3f q = xr_quat_rotate(inv.orientation, corner);
            q.x += inv.position.x, q.y += inv.position.y, q.z += inv.position.z;
            double px = (q.x / -q.z - tl) / (tr - tl) * ew, py = (q.y / -q.z - tu) / (td - tu) * eh;
            x0 = fmin(x0, px), x1 = fmax(x1, px), y0 = fmin(y0, py), y1 = fmax(y1, py);
        }
        assert_true(x0 > 2 && x1 < ew - 2 && y0 > 2 && y1 < eh - 2); /* inside the image */
        /* The green bounding box of this eye's panel half, in eye pixels. */
        double gx0 = 1e9, gx1 = -1e9, gy0 = 1e9, gy1 = -1e9;
        uint32_t green = 0, other = 0;
        for (uint32_t y = 0; y < ph; y++)
            for (uint32_t x = 0; x < half; x++) {
                const uint8_t *px = panel + ((size_t)y * pw + (size_t)e * half + x) * 4;
                double ex = ((double)x + 0.5) * ew / half, ey = ((double)y + 0.5) * eh / ph;
                if (px[1] > 200 && px[0] < 30 && px[2] < 30) {
                    green++;
                    gx0 = fmin(gx0, ex), gx1 = fmax(gx1, ex), gy0 = fmin(gy0, ey), gy1 = fmax(gy1, ey);
                } else if (px[0] > 30 || px[1] > 30 || px[2] > 30) {
                    other++; /* neither the quad nor the black projection */
                }
            }
        assert_true(green > 0);
        assert_int_equal(other, 0);
        /* Within one eye pixel (plus the half-pixel of nearest scaling). */
        assert_true(fabs(gx0 - x0) < 1.5 && fabs(gx1 - x1) < 1.5);
        assert_true(fabs(gy0 - y0) < 1.5 && fabs(gy1 - y1) < 1.5);
    }
    free(panel);
}

/* ---- the CTS's validation cases on a running session ---- */

static XrResult end_with(XrSession s, XrTime t, const void *layer)
{
    const XrCompositionLayerBaseHeader *l = layer;
    XrFrameEndInfo ei = {.type = XR_TYPE_FRAME_END_INFO, .displayTime = t,
                         .environmentBlendMode = XR_ENVIRONMENT_BLEND_MODE_OPAQUE, .layerCount = 1, .layers = &l};
    return hxr_EndFrame(s, &ei);
}

static void test_session_validation(void **state)
{
    vk_fixture *f = *state;
    XrSystemGetInfo gi = {.type = XR_TYPE_SYSTEM_GET_INFO, .formFactor = XR_FORM_FACTOR_MAX_ENUM};
    XrSystemId id;
    assert_int_equal(hxr_GetSystem(f->inst, &gi, &id), XR_ERROR_FORM_FACTOR_UNSUPPORTED);
    /* xrCreateVulkanInstanceKHR before the requirements call: only
     * xrCreateSession may answer GRAPHICS_REQUIREMENTS_CALL_MISSING. */
    VkApplicationInfo ai = {.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO, .apiVersion = VK_API_VERSION_1_1};
    VkInstanceCreateInfo ici = {.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO, .pApplicationInfo = &ai};
    XrVulkanInstanceCreateInfoKHR xci = {.type = XR_TYPE_VULKAN_INSTANCE_CREATE_INFO_KHR, .systemId = f->sys,
                                         .pfnGetInstanceProcAddr = vkGetInstanceProcAddr, .vulkanCreateInfo = &ici};
    VkInstance early = VK_NULL_HANDLE;
    VkResult vr;
    XrResult r = hxr_CreateVulkanInstanceKHR(f->inst, &xci, &early, &vr);
    if (early) vkDestroyInstance(early, NULL);
    if (r != XR_SUCCESS && vr == VK_ERROR_INCOMPATIBLE_DRIVER) {
        skip(); /* no Vulkan here */
        return;
    }
    assert_int_equal(r, XR_SUCCESS);
    if (make_vulkan(f)) {
        skip();
        return;
    }
    XrGraphicsBindingVulkanKHR b = {.type = XR_TYPE_GRAPHICS_BINDING_VULKAN_KHR, .instance = f->vki,
                                    .physicalDevice = f->phys, .device = f->dev, .queueFamilyIndex = 0};
    XrSessionCreateInfo sci = {.type = XR_TYPE_SESSION_CREATE_INFO, .next = &b, .systemId = f->sys};
    XrSession s;
    assert_int_equal(hxr_CreateSession(f->inst, &sci, &s), XR_SUCCESS);
    XrSessionBeginInfo bi = {.type = XR_TYPE_SESSION_BEGIN_INFO,
                             .primaryViewConfigurationType = XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO};
    assert_int_equal(hxr_BeginSession(s, &bi), XR_SUCCESS);

    /* reference spaces: any type not enumerated is UNSUPPORTED at creation */
    XrReferenceSpaceCreateInfo rci = {.type = XR_TYPE_REFERENCE_SPACE_CREATE_INFO,
                                      .referenceSpaceType = XR_REFERENCE_SPACE_TYPE_MAX_ENUM,
                                      .poseInReferenceSpace = {{0, 0, 0, 1}, {0, 0, 0}}};
    XrSpace local;
    assert_int_equal(hxr_CreateReferenceSpace(s, &rci, &local), XR_ERROR_REFERENCE_SPACE_UNSUPPORTED);
    rci.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_UNBOUNDED_MSFT;
    assert_int_equal(hxr_CreateReferenceSpace(s, &rci, &local), XR_ERROR_REFERENCE_SPACE_UNSUPPORTED);
    XrExtent2Df ext;
    assert_int_equal(hxr_GetReferenceSpaceBoundsRect(s, XR_REFERENCE_SPACE_TYPE_MAX_ENUM, &ext),
                     XR_ERROR_VALIDATION_FAILURE);
    rci.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_LOCAL;
    assert_int_equal(hxr_CreateReferenceSpace(s, &rci, &local), XR_SUCCESS);

    /* xrLocateSpaces (1.1) as xrLocateSpace, one space at a time */
    PFN_xrVoidFunction fn = NULL;
    assert_int_equal(hxr_GetInstanceProcAddr(f->inst, "xrLocateSpaces", &fn), XR_SUCCESS);
    assert_ptr_equal(fn, (PFN_xrVoidFunction)hxr_LocateSpaces);
    XrSpace view;
    rci.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_VIEW;
    assert_int_equal(hxr_CreateReferenceSpace(s, &rci, &view), XR_SUCCESS);
    XrTime now = xr_now_ns();
    XrSpace both[2] = {view, local};
    xr_spaces_locate_info sli = {.type = XR_TYPE_SPACES_LOCATE_INFO_1_1, .baseSpace = local, .time = now,
                                 .spaceCount = 2, .spaces = both};
    xr_space_location_data ld[2];
    xr_space_velocity_data vd[2];
    xr_space_velocities svel = {.type = XR_TYPE_SPACE_VELOCITIES_1_1, .velocityCount = 2, .velocities = vd};
    xr_space_locations sl = {.type = XR_TYPE_SPACE_LOCATIONS_1_1, .next = &svel, .locationCount = 2, .locations = ld};
    assert_int_equal(hxr_LocateSpaces(s, &sli, &sl), XR_SUCCESS);
    XrSpaceLocation one = {.type = XR_TYPE_SPACE_LOCATION};
    assert_int_equal(hxr_LocateSpace(view, local, now, &one), XR_SUCCESS);
    assert_int_equal(ld[0].locationFlags, one.locationFlags);
    assert_true(ld[0].locationFlags & XR_SPACE_LOCATION_ORIENTATION_VALID_BIT);
    /* same time; the reader thread may fuse a sample between the two calls */
    assert_float_equal(ld[0].pose.orientation.w, one.pose.orientation.w, 1e-3);
    assert_float_equal(ld[0].pose.orientation.y, one.pose.orientation.y, 1e-3);
    assert_true(vd[0].velocityFlags & XR_SPACE_VELOCITY_ANGULAR_VALID_BIT);
    assert_float_equal(ld[1].pose.orientation.w, 1, 1e-6); /* local in local */
    sl.locationCount = 1;
    assert_int_equal(hxr_LocateSpaces(s, &sli, &sl), XR_ERROR_VALIDATION_FAILURE);
    sl.locationCount = 2;
    sli.time = 0;
    assert_int_equal(hxr_LocateSpaces(s, &sli, &sl), XR_ERROR_TIME_INVALID);
    rci.referenceSpaceType = XR_REFERENCE_SPACE_TYPE_LOCAL;

    /* swapchains: usage the device cannot give a listed format is FEATURE_UNSUPPORTED */
    XrSwapchainCreateInfo cci = {.type = XR_TYPE_SWAPCHAIN_CREATE_INFO,
                                 .usageFlags = XR_SWAPCHAIN_USAGE_COLOR_ATTACHMENT_BIT |
                                               XR_SWAPCHAIN_USAGE_UNORDERED_ACCESS_BIT,
                                 .format = VK_FORMAT_R8G8B8A8_SRGB, .sampleCount = 1, .width = 64, .height = 64,
                                 .faceCount = 1, .arraySize = 1, .mipCount = 1};
    VkImageFormatProperties ifp;
    VkResult storage = vkGetPhysicalDeviceImageFormatProperties(
        f->phys, VK_FORMAT_R8G8B8A8_SRGB, VK_IMAGE_TYPE_2D, VK_IMAGE_TILING_OPTIMAL,
        VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, 0, &ifp);
    XrSwapchain sc, never;
    r = hxr_CreateSwapchain(s, &cci, &sc);
    assert_int_equal(r, storage == VK_SUCCESS ? XR_SUCCESS : XR_ERROR_FEATURE_UNSUPPORTED);
    if (r == XR_SUCCESS) hxr_DestroySwapchain(sc);
    cci.usageFlags = XR_SWAPCHAIN_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT; /* depth usage on a colour format */
    assert_int_equal(hxr_CreateSwapchain(s, &cci, &sc), XR_ERROR_FEATURE_UNSUPPORTED);
    cci.usageFlags = XR_SWAPCHAIN_USAGE_COLOR_ATTACHMENT_BIT | XR_SWAPCHAIN_USAGE_SAMPLED_BIT;
    assert_int_equal(hxr_CreateSwapchain(s, &cci, &sc), XR_SUCCESS);
    assert_int_equal(hxr_CreateSwapchain(s, &cci, &never), XR_SUCCESS); /* never acquired */
    uint32_t idx;
    XrSwapchainImageWaitInfo wi = {.type = XR_TYPE_SWAPCHAIN_IMAGE_WAIT_INFO, .timeout = XR_INFINITE_DURATION};
    assert_int_equal(hxr_AcquireSwapchainImage(sc, NULL, &idx), XR_SUCCESS);
    assert_int_equal(hxr_WaitSwapchainImage(sc, &wi), XR_SUCCESS);
    assert_int_equal(hxr_ReleaseSwapchainImage(sc, NULL), XR_SUCCESS);

    /* layers: each bad field gets its own result, quads as projections */
    XrFrameState fs = {.type = XR_TYPE_FRAME_STATE};
    assert_int_equal(hxr_WaitFrame(s, NULL, &fs), XR_SUCCESS);
    assert_int_equal(hxr_BeginFrame(s, NULL), XR_SUCCESS);
    XrTime t = fs.predictedDisplayTime;
    const XrCompositionLayerQuad good = {.type = XR_TYPE_COMPOSITION_LAYER_QUAD, .space = local,
                                         .eyeVisibility = XR_EYE_VISIBILITY_BOTH,
                                         .subImage = {sc, {{0, 0}, {64, 64}}, 0},
                                         .pose = {{0, 0, 0, 1}, {0, 0, -1}}, .size = {1, 1}};
    XrCompositionLayerQuad q = good;
    q.subImage.swapchain = never;
    assert_int_equal(end_with(s, t, &q), XR_ERROR_LAYER_INVALID);
    q = good;
    q.pose.orientation = (XrQuaternionf){0, 0, 0, 0.98f};
    assert_int_equal(end_with(s, t, &q), XR_ERROR_POSE_INVALID);
    q = good;
    q.subImage.imageRect.offset = (XrOffset2Di){-1, -1};
    assert_int_equal(end_with(s, t, &q), XR_ERROR_SWAPCHAIN_RECT_INVALID);
    q.subImage.imageRect.offset = (XrOffset2Di){1, 1};
    assert_int_equal(end_with(s, t, &q), XR_ERROR_SWAPCHAIN_RECT_INVALID);
    q.subImage.imageRect.offset = (XrOffset2Di){INT32_MAX, 0}; /* offset + extent overflows int32 */
    assert_int_equal(end_with(s, t, &q), XR_ERROR_SWAPCHAIN_RECT_INVALID);
    q = good;
    q.subImage.imageArrayIndex = 1;
    assert_int_equal(end_with(s, t, &q), XR_ERROR_VALIDATION_FAILURE);
    q = good;
    q.eyeVisibility = (XrEyeVisibility)7;
    assert_int_equal(end_with(s, t, &q), XR_ERROR_VALIDATION_FAILURE);
    XrCompositionLayerProjectionView pv[2] = {
        {.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION_VIEW, .pose = {{0, 0, 0, 1}, {0, 0, 0}},
         .subImage = {sc, {{0, 0}, {64, 64}}, 0}},
        {.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION_VIEW, .pose = {{0, 0, 0, 1}, {0, 0, 0}},
         .subImage = {never, {{0, 0}, {64, 64}}, 0}}};
    XrCompositionLayerProjection proj = {.type = XR_TYPE_COMPOSITION_LAYER_PROJECTION, .space = local,
                                         .viewCount = 2, .views = pv};
    assert_int_equal(end_with(s, t, &proj), XR_ERROR_LAYER_INVALID);
    pv[1].subImage.swapchain = sc;
    pv[1].subImage.imageArrayIndex = 1;
    assert_int_equal(end_with(s, t, &proj), XR_ERROR_VALIDATION_FAILURE);
    pv[1].subImage.imageArrayIndex = 0;
    q = good;
    q.size = (XrExtent2Df){0, 0}; /* legal: nothing to see */
    assert_int_equal(end_with(s, t, &q), XR_SUCCESS);

    /* action state queries and haptics: a non-path is PATH_INVALID, a path
     * the action was not created with PATH_UNSUPPORTED */
    XrPath left, right, gamepad;
    hxr_StringToPath(f->inst, "/user/hand/left", &left);
    hxr_StringToPath(f->inst, "/user/hand/right", &right);
    hxr_StringToPath(f->inst, "/user/gamepad", &gamepad);
    XrActionSet set = XR_NULL_HANDLE;
    XrPath hands[2] = {left, right};
    XrAction press, buzz;
    make_set_action(f->inst, &set, "press", XR_ACTION_TYPE_BOOLEAN_INPUT, 2, hands, &press);
    make_set_action(f->inst, &set, "buzz", XR_ACTION_TYPE_VIBRATION_OUTPUT, 2, hands, &buzz);
    XrSessionActionSetsAttachInfo at = {.type = XR_TYPE_SESSION_ACTION_SETS_ATTACH_INFO, .countActionSets = 1,
                                        .actionSets = &set};
    assert_int_equal(hxr_AttachSessionActionSets(s, &at), XR_SUCCESS);
    XrActionStateGetInfo sgi = {.type = XR_TYPE_ACTION_STATE_GET_INFO, .action = press, .subactionPath = left};
    XrActionStateBoolean bs = {.type = XR_TYPE_ACTION_STATE_BOOLEAN};
    assert_int_equal(hxr_GetActionStateBoolean(s, &sgi, &bs), XR_SUCCESS);
    sgi.subactionPath = (XrPath)0x1234;
    assert_int_equal(hxr_GetActionStateBoolean(s, &sgi, &bs), XR_ERROR_PATH_INVALID);
    sgi.subactionPath = gamepad;
    assert_int_equal(hxr_GetActionStateBoolean(s, &sgi, &bs), XR_ERROR_PATH_UNSUPPORTED);
    XrHapticActionInfo hai = {.type = XR_TYPE_HAPTIC_ACTION_INFO, .action = buzz, .subactionPath = gamepad};
    XrHapticVibration vib = {.type = XR_TYPE_HAPTIC_VIBRATION, .duration = XR_MIN_HAPTIC_DURATION,
                             .frequency = XR_FREQUENCY_UNSPECIFIED, .amplitude = 0.5f};
    assert_int_equal(hxr_ApplyHapticFeedback(s, &hai, (const XrHapticBaseHeader *)&vib), XR_ERROR_PATH_UNSUPPORTED);
    assert_int_equal(hxr_StopHapticFeedback(s, &hai), XR_ERROR_PATH_UNSUPPORTED);
    hai.subactionPath = (XrPath)0x1234;
    assert_int_equal(hxr_ApplyHapticFeedback(s, &hai, (const XrHapticBaseHeader *)&vib), XR_ERROR_PATH_INVALID);
    XrActiveActionSet aas = {set, (XrPath)0x1234};
    XrActionsSyncInfo si = {.type = XR_TYPE_ACTIONS_SYNC_INFO, .countActiveActionSets = 1, .activeActionSets = &aas};
    assert_int_equal(hxr_SyncActions(s, &si), XR_ERROR_PATH_INVALID);
    aas.subactionPath = gamepad;
    assert_int_equal(hxr_SyncActions(s, &si), XR_ERROR_PATH_UNSUPPORTED);
    aas.subactionPath = right;
    assert_true(XR_SUCCEEDED(hxr_SyncActions(s, &si)));
    assert_int_equal(hxr_DestroySession(s), XR_SUCCESS);
}

/* The shared path: with the distortion pass, once the compositor is made,
 * frames are sampled from the app's own images (no copy), the images come
 * back through xrWaitSwapchainImage, and the panel shows the newest frame. */
static void test_shared_frames(void **state)
{
    vk_fixture *f = *state;
    setenv("HMD_XR_COMPOSITOR", "per-pixel", 1);
    XrSpace view;
    XrSession s = running_session(f, &view);
    if (!s) {
        setenv("HMD_XR_COMPOSITOR", "copy", 1);
        skip();
    }
    VkImage img[3];
    XrSwapchain sc = color_swapchain(s, 200, 200, img);
    xr_session *xs = xr_session_get(s);
    const float colour[5][3] = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int i = 0; i < 5; i++) {
        XrFrameState fs = {.type = XR_TYPE_FRAME_STATE};
        assert_int_equal(hxr_WaitFrame(s, NULL, &fs), XR_SUCCESS);
        assert_int_equal(hxr_BeginFrame(s, NULL), XR_SUCCESS);
        render_clear(f, sc, img, colour[i][0], colour[i][1], colour[i][2]);
        assert_int_equal(end_projection(s, view, sc, 200, fs.predictedDisplayTime), XR_SUCCESS);
        xr_present_flush(xs->present); /* each frame onto the panel before the next */
    }
    xr_present_stats ps;
    xr_present_get_stats(xs->present, &ps);
    assert_int_equal(ps.submitted, 5);
    assert_int_equal(ps.composited, 5);
    /* The first frame made the compositor (copied); the rest were shared. */
    assert_int_equal(ps.shared, 4);
    char png[] = "/tmp/libhmd-test-shared-XXXXXX";
    int fd = mkstemp(png);
    assert_true(fd >= 0);
    close(fd);
    setenv("HMD_XR_DUMP_PNG", png, 1);
    assert_int_equal(hxr_DestroySession(s), XR_SUCCESS);
    unsetenv("HMD_XR_DUMP_PNG");
    setenv("HMD_XR_COMPOSITOR", "copy", 1);
    uint32_t pw = 0, ph = 0;
    uint8_t *panel = read_png(png, &pw, &ph);
    unlink(png);
    assert_non_null(panel);
    for (int e = 0; e < 2; e++) {
        /* The middle of each eye's half, inside the lens: the last frame's blue. */
        const uint8_t *px = panel + ((size_t)(ph / 2) * pw + (size_t)e * (pw / 2) + pw / 4) * 4;
        assert_true(px[2] > 200 && px[0] < 30 && px[1] < 30);
    }
    free(panel);
}

/* ---- files the runtime writes ---- */

static int dir_entries(const char *path)
{
    DIR *d = opendir(path);
    assert_non_null(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)))
        n += strcmp(e->d_name, ".") && strcmp(e->d_name, "..");
    closedir(d);
    return n;
}

/* With no headset and no HMD_CAPTURE, the default capture has no name in
 * any directory (TMPDIR and XDG_RUNTIME_DIR stay empty while it runs, so a
 * SIGKILL leaves nothing either) and nothing is written through a path. */
static void test_default_capture_unnamed(void **state)
{
    (void)state;
    char tmp[] = "/tmp/hmd-xrtmp-XXXXXX", run[] = "/tmp/hmd-xrrun-XXXXXX";
    assert_non_null(mkdtemp(tmp));
    assert_non_null(mkdtemp(run));
    char *old_tmp = getenv("TMPDIR") ? strdup(getenv("TMPDIR")) : NULL;
    char *old_run = getenv("XDG_RUNTIME_DIR") ? strdup(getenv("XDG_RUNTIME_DIR")) : NULL;
    setenv("TMPDIR", tmp, 1);
    setenv("XDG_RUNTIME_DIR", run, 1);
    unsetenv("HMD_CAPTURE");
    xr_headset h;
    char err[512] = "";
    int rc = xr_headset_open(&h, err, sizeof err);
    if (rc == 0 && strncmp(h.source, "live", 4) == 0) {
        xr_headset_close(&h);
        skip();
    }
    if (rc)
        fail_msg("xr_headset_open: %s", err);
    assert_int_equal(dir_entries(tmp), 0);
    assert_int_equal(dir_entries(run), 0);
    assert_non_null(strstr(h.source, "synthesised default capture (in memory"));
    assert_true(h.info.refresh_hz > 1);
    xr_headset_close(&h);
    assert_int_equal(dir_entries(tmp), 0);
    assert_int_equal(dir_entries(run), 0);
    if (old_tmp) setenv("TMPDIR", old_tmp, 1); else unsetenv("TMPDIR");
    if (old_run) setenv("XDG_RUNTIME_DIR", old_run, 1); else unsetenv("XDG_RUNTIME_DIR");
    free(old_tmp);
    free(old_run);
    rmdir(tmp);
    rmdir(run);
}

/* HMD_XR_DUMP_PNG and HMD_XR_STATS (and hmd-composite -o) write through
 * compositor_create_file: a symlink at the name is refused, its target
 * untouched. */
static void test_outputs_not_through_symlinks(void **state)
{
    (void)state;
    char dir[] = "/tmp/hmd-xrlink-XXXXXX", victim[64], link[64], ok[64];
    assert_non_null(mkdtemp(dir));
    snprintf(victim, sizeof victim, "%s/victim", dir);
    snprintf(link, sizeof link, "%s/link", dir);
    snprintf(ok, sizeof ok, "%s/ok.png", dir);
    FILE *v = fopen(victim, "w");
    assert_non_null(v);
    fputs("precious\n", v);
    fclose(v);
    assert_int_equal(symlink(victim, link), 0);
    char err[256] = "";
    assert_null(compositor_create_file(link, "w", err, sizeof err));
    assert_non_null(strstr(err, "is a symbolic link (not followed)"));
    uint8_t rgba[4 * 4 * 4] = {0};
    assert_int_equal(compositor_write_png(link, rgba, 4, 4, err, sizeof err), -1);
    struct stat st;
    assert_int_equal(stat(victim, &st), 0);
    assert_int_equal(st.st_size, 9);
    assert_int_equal(compositor_write_png(ok, rgba, 4, 4, err, sizeof err), 0);
    assert_int_equal(stat(ok, &st), 0);
    assert_true(st.st_size > 8);
    unlink(ok);
    unlink(link);
    unlink(victim);
    rmdir(dir);
}

/* ---- LOCAL and STAGE across world changes (xr_world) ---- */

static float vlen(XrVector3f v) { return sqrtf(v.x * v.x + v.y * v.y + v.z * v.z); }

static int pending(xr_instance *inst, uint32_t i, XrReferenceSpaceType type,
                   XrEventDataReferenceSpaceChangePending *out)
{
    const XrEventDataReferenceSpaceChangePending *e =
        (const XrEventDataReferenceSpaceChangePending *)&inst->events[(inst->ev_head + i) % XR_EVENTS_MAX];
    *out = *e;
    return e->type == XR_TYPE_EVENT_DATA_REFERENCE_SPACE_CHANGE_PENDING && e->referenceSpaceType == type &&
           e->poseValid == XR_TRUE;
}

/* The first light world sets LOCAL at the head; a re-level (a change whose
 * transform the device gives) carries LOCAL and STAGE through it, so the
 * head keeps its place in them, and announces both; a change without a
 * transform sets LOCAL at the head again. */
static void test_world_relevel(void **state)
{
    (void)state;
    xr_instance *inst = calloc(1, sizeof *inst);
    assert_non_null(inst);
    xr_world w;
    xr_world_init(&w);
    hmd_pose_ext e = {.size = sizeof e, .world_generation = 1, .floor_y_m = -1.65};
    XrPosef head = {{0, sinf(0.25f), 0, cosf(0.25f)}, {0.5f, 0.0f, -0.3f}}, h = head;
    xr_world_update(&w, inst, XR_NULL_HANDLE, 1, &e, &h);
    assert_int_equal(inst->ev_count, 2);
    assert_true(vlen(h.position) < 1e-6f);
    /* the head walks on in world 1 */
    head.position = (XrVector3f){1.0f, 0.1f, -0.8f};
    h = head;
    xr_world_update(&w, inst, XR_NULL_HANDLE, 2, &e, &h);
    assert_int_equal(inst->ev_count, 2);
    XrVector3f in_local = h.position;
    /* re-level: 5 deg about x, about the head (p' = R (p - c) + c) */
    const double a = 5 * M_PI / 180;
    XrPosef T = {{(float)sin(a / 2), 0, 0, (float)cos(a / 2)}, {0, 0, 0}};
    XrVector3f rc = xr_quat_rotate(T.orientation, head.position);
    T.position = (XrVector3f){head.position.x - rc.x, head.position.y - rc.y, head.position.z - rc.z};
    e.world_generation = e.world_change_generation = 2;
    e.world_change_orientation[0] = cos(a / 2);
    e.world_change_orientation[1] = sin(a / 2);
    e.world_change_position_m[0] = T.position.x;
    e.world_change_position_m[1] = T.position.y;
    e.world_change_position_m[2] = T.position.z;
    h = xr_pose_mul(T, head);
    xr_world_update(&w, inst, XR_NULL_HANDLE, 3, &e, &h);
    assert_int_equal(inst->ev_count, 4);
    XrEventDataReferenceSpaceChangePending ev;
    assert_true(pending(inst, 2, XR_REFERENCE_SPACE_TYPE_LOCAL, &ev));
    assert_true(ev.changeTime == 3);
    /* LOCAL's new origin is its old one, levelled: the tilt alone */
    assert_true(vlen(ev.poseInPreviousSpace.position) < 1e-4f);
    assert_true(fabsf(2 * acosf(fminf(1.0f, fabsf(ev.poseInPreviousSpace.orientation.w))) - (float)a) < 1e-3f);
    assert_true(pending(inst, 3, XR_REFERENCE_SPACE_TYPE_STAGE, &ev));
    assert_true(vlen(ev.poseInPreviousSpace.position) < 1e-4f);
    /* the head has not jumped in LOCAL: its distance from the origin kept */
    assert_true(fabsf(vlen(h.position) - vlen(in_local)) < 1e-4f);
    assert_true(vlen(in_local) > 0.5f);
    /* and the head's range in LOCAL kept the walk before it */
    const float was[3] = {in_local.x, in_local.y, in_local.z};
    for (int k = 0; k < 3; k++)
        assert_true(w.head_min[k] <= was[k] + 1e-5f && w.head_max[k] >= was[k] - 1e-5f);
    /* a change without a transform (a re-anchor): LOCAL at the head again */
    e.world_generation = 3;
    h = head;
    xr_world_update(&w, inst, XR_NULL_HANDLE, 4, &e, &h);
    assert_int_equal(inst->ev_count, 6);
    assert_true(vlen(h.position) < 1e-6f);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(w.head_max[k] - w.head_min[k]) < 1e-6);
    free(inst);
}

int main(void)
{
    setenv("HMD_XR_QUIET", "1", 1);
    setenv("HMD_XR_COMPOSITOR", "copy", 0); /* frames through the adapter's CPU path: fast */
    unsetenv("HMD_XR_STATS");
    unsetenv("HMD_XR_DUMP_PNG");
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_handle_table),
        cmocka_unit_test(test_default_capture_unnamed),
        cmocka_unit_test(test_outputs_not_through_symlinks),
        cmocka_unit_test(test_state_machine_lifecycle),
        cmocka_unit_test(test_state_machine_loss),
        cmocka_unit_test(test_state_machine_restart),
        cmocka_unit_test(test_negotiate),
        cmocka_unit_test(test_proc_addr),
        cmocka_unit_test(test_instance_errors),
        cmocka_unit_test(test_two_call),
        cmocka_unit_test(test_timespec),
        cmocka_unit_test(test_world_relevel),
        cmocka_unit_test(test_actions),
        cmocka_unit_test(test_action_names),
        cmocka_unit_test(test_binding_paths),
        cmocka_unit_test(test_system_pose_ready),
        cmocka_unit_test(test_render_scale_env),
        cmocka_unit_test_setup_teardown(test_system, vk_setup, vk_teardown),
        cmocka_unit_test_setup_teardown(test_session_frames, vk_setup, vk_teardown),
        cmocka_unit_test_setup_teardown(test_session_validation, vk_setup, vk_teardown),
        cmocka_unit_test_setup_teardown(test_pipelined_frames, vk_setup, vk_teardown),
        cmocka_unit_test_setup_teardown(test_quad_layer, vk_setup, vk_teardown),
        cmocka_unit_test_setup_teardown(test_shared_frames, vk_setup, vk_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
