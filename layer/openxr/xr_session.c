/*
 * xr_session: sessions, reference spaces, views, swapchains, the frame loop
 * and the Vulkan extensions' instance/device calls.
 */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compositor.h"
#include "vive/vive_config.h"
#include "xr_entry.h"
#include "xr_layers.h"
#include "xr_math.h"


/* ---- Vulkan extension calls (instance level) ---- */

static XrResult vk_system_check(XrInstance h, XrSystemId id, int want_v2, xr_instance **out)
{
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (want_v2 == 1 && !inst->ext_vulkan2) return XR_ERROR_FUNCTION_UNSUPPORTED;
    if (want_v2 == 0 && !inst->ext_vulkan) return XR_ERROR_FUNCTION_UNSUPPORTED;
    XrResult r = xr_system_check(inst, id);
    if (r != XR_SUCCESS) return r;
    *out = inst;
    return XR_SUCCESS;
}

/* The enable2 calls that take a struct: a bad handle outranks a bad struct
 * (args_ok 0: NULL, wrong type), then as vk_system_check. id is read only
 * when args_ok. */
static XrResult vk2_args_check(XrInstance h, int args_ok, const XrSystemId *id, xr_instance **out)
{
    if (!args_ok) return xr_instance_get(h) ? XR_ERROR_VALIDATION_FAILURE : XR_ERROR_HANDLE_INVALID;
    return vk_system_check(h, *id, 1, out);
}

XrResult hxr_GetVulkanGraphicsRequirementsKHR(XrInstance h, XrSystemId id, XrGraphicsRequirementsVulkanKHR *req)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (!inst->ext_vulkan && !inst->ext_vulkan2) return XR_ERROR_FUNCTION_UNSUPPORTED;
    XrResult r = xr_system_check(inst, id);
    if (r != XR_SUCCESS) return r;
    if (!req || req->type != XR_TYPE_GRAPHICS_REQUIREMENTS_VULKAN_KHR) return XR_ERROR_VALIDATION_FAILURE;
    req->minApiVersionSupported = XR_MAKE_VERSION(1, 0, 0);
    req->maxApiVersionSupported = XR_MAKE_VERSION(1, 3, 0);
    inst->graphics_requirements_queried = 1;
    return XR_SUCCESS;
}

XrResult hxr_GetVulkanInstanceExtensionsKHR(XrInstance h, XrSystemId id, uint32_t cap, uint32_t *count, char *buf)
{
    XR_GUARD;
    xr_instance *inst;
    XrResult r = vk_system_check(h, id, 0, &inst);
    if (r != XR_SUCCESS) return r;
    /* For the shared path (xr_vulkan.c): the compositor samples the app's
     * images through exported memory; without them frames are copied. */
    return xr_two_call_string(xr_vk_instance_exts, cap, count, buf);
}

XrResult hxr_GetVulkanDeviceExtensionsKHR(XrInstance h, XrSystemId id, uint32_t cap, uint32_t *count, char *buf)
{
    XR_GUARD;
    xr_instance *inst;
    XrResult r = vk_system_check(h, id, 0, &inst);
    if (r != XR_SUCCESS) return r;
    return xr_two_call_string(xr_vk_device_exts, cap, count, buf);
}

XrResult hxr_GetVulkanGraphicsDeviceKHR(XrInstance h, XrSystemId id, VkInstance vk, VkPhysicalDevice *out)
{
    XR_GUARD;
    xr_instance *inst;
    XrResult r = vk_system_check(h, id, 0, &inst);
    if (r != XR_SUCCESS) return r;
    if (!vk || !out) return XR_ERROR_VALIDATION_FAILURE;
    *out = xr_vk_choose_physical_device(vk, NULL, 0);
    return *out ? XR_SUCCESS : XR_ERROR_RUNTIME_FAILURE;
}

XrResult hxr_GetVulkanGraphicsDevice2KHR(XrInstance h, const XrVulkanGraphicsDeviceGetInfoKHR *gi, VkPhysicalDevice *out)
{
    XR_GUARD;
    xr_instance *inst;
    int ok = gi && out && gi->type == XR_TYPE_VULKAN_GRAPHICS_DEVICE_GET_INFO_KHR;
    XrResult r = vk2_args_check(h, ok, ok ? &gi->systemId : NULL, &inst);
    if (r != XR_SUCCESS) return r;
    if (!gi->vulkanInstance) return XR_ERROR_VALIDATION_FAILURE;
    *out = xr_vk_choose_physical_device(gi->vulkanInstance, NULL, 0);
    return *out ? XR_SUCCESS : XR_ERROR_RUNTIME_FAILURE;
}

XrResult hxr_CreateVulkanInstanceKHR(XrInstance h, const XrVulkanInstanceCreateInfoKHR *ci, VkInstance *out,
                                     VkResult *vr)
{
    XR_GUARD;
    xr_instance *inst;
    int ok = ci && out && vr && ci->type == XR_TYPE_VULKAN_INSTANCE_CREATE_INFO_KHR;
    XrResult r = vk2_args_check(h, ok, ok ? &ci->systemId : NULL, &inst);
    if (r != XR_SUCCESS) return r;
    if (!ci->pfnGetInstanceProcAddr || !ci->vulkanCreateInfo || ci->createFlags) return XR_ERROR_VALIDATION_FAILURE;
    /* With the shared path's extensions where they can be had. */
    *vr = xr_vk_create_instance(ci->pfnGetInstanceProcAddr, ci->vulkanCreateInfo, ci->vulkanAllocator, out);
    if (*vr == VK_ERROR_INITIALIZATION_FAILED && !ci->pfnGetInstanceProcAddr(VK_NULL_HANDLE, "vkCreateInstance"))
        return XR_ERROR_RUNTIME_FAILURE;
    return *vr == VK_SUCCESS ? XR_SUCCESS : XR_ERROR_VALIDATION_FAILURE;
}

XrResult hxr_CreateVulkanDeviceKHR(XrInstance h, const XrVulkanDeviceCreateInfoKHR *ci, VkDevice *out, VkResult *vr)
{
    XR_GUARD;
    xr_instance *inst;
    int ok = ci && out && vr && ci->type == XR_TYPE_VULKAN_DEVICE_CREATE_INFO_KHR;
    XrResult r = vk2_args_check(h, ok, ok ? &ci->systemId : NULL, &inst);
    if (r != XR_SUCCESS) return r;
    if (!ci->pfnGetInstanceProcAddr || !ci->vulkanCreateInfo || !ci->vulkanPhysicalDevice || ci->createFlags)
        return XR_ERROR_VALIDATION_FAILURE;
    int shared;
    *vr = xr_vk_create_device(ci->pfnGetInstanceProcAddr, ci->vulkanPhysicalDevice, ci->vulkanCreateInfo,
                              ci->vulkanAllocator, out, &shared);
    if (*vr == VK_SUCCESS && shared) inst->ext_mem_device = *out;
    return *vr == VK_SUCCESS ? XR_SUCCESS : XR_ERROR_VALIDATION_FAILURE;
}

/* ---- session ---- */

XrResult hxr_CreateSession(XrInstance h, const XrSessionCreateInfo *ci, XrSession *out)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (!ci || !out || ci->type != XR_TYPE_SESSION_CREATE_INFO || ci->createFlags) return XR_ERROR_VALIDATION_FAILURE;
    XrResult r = xr_system_check(inst, ci->systemId);
    if (r != XR_SUCCESS) return r;
    const XrGraphicsBindingVulkanKHR *b = NULL;
    for (const XrBaseInStructure *n = ci->next; n; n = n->next)
        if (n->type == XR_TYPE_GRAPHICS_BINDING_VULKAN_KHR) b = (const XrGraphicsBindingVulkanKHR *)n;
    if (!b) return XR_ERROR_GRAPHICS_DEVICE_INVALID;
    if (!inst->ext_vulkan && !inst->ext_vulkan2) return XR_ERROR_GRAPHICS_DEVICE_INVALID;
    /* Only here: GRAPHICS_REQUIREMENTS_CALL_MISSING is not a result the
     * xrCreateVulkan*KHR calls may return. */
    if (!inst->graphics_requirements_queried) return XR_ERROR_GRAPHICS_REQUIREMENTS_CALL_MISSING;
    if (!b->instance || !b->physicalDevice || !b->device) return XR_ERROR_GRAPHICS_DEVICE_INVALID;
    if (inst->session) return XR_ERROR_LIMIT_REACHED;
    if (inst->hs.lost) return XR_ERROR_INSTANCE_LOST;
    xr_session *s = calloc(1, sizeof *s);
    if (!s) return XR_ERROR_OUT_OF_MEMORY;
    s->inst = inst;
    xr_world_init(&s->world);
    if ((r = xr_vk_session_init(s, b)) != XR_SUCCESS) {
        xr_vk_session_fini(s);
        free(s);
        return r;
    }
    s->handle = xr_handle_new(&xr_handles, XR_HT_SESSION, s);
    if (!s->handle) {
        xr_vk_session_fini(s);
        free(s);
        return XR_ERROR_LIMIT_REACHED;
    }
    pacer_init(&s->pacer, NULL);
    double hz = xr_headset_refresh_hz(&inst->hs);
    s->period_ns = (int64_t)llround(1e9 / hz);
    const char *ea = getenv("HMD_XR_EXIT_AFTER_FRAMES");
    s->exit_after_frames = ea && *ea ? strtoull(ea, NULL, 10) : 0;
    const char *v = getenv("HMD_XR_VK_VALIDATE");
    s->comp_validation = v && *v == '1';
    xr_sm_init(&s->sm);
    inst->session = s;
    xr_session_flush_states(s);
    *out = (XrSession)(uintptr_t)s->handle;
    return XR_SUCCESS;
}

/* Appends a duration (ns, stored in us) to a growing array: doubling, so
 * amortised no allocation per frame; capped at a million samples. */
static void push_us(int32_t **a, uint32_t *n, uint32_t *cap, int64_t ns)
{
    if (*n >= 1000000) return;
    if (*n == *cap) {
        uint32_t c = *cap ? *cap * 2 : 1024;
        int32_t *p = realloc(*a, c * sizeof *p);
        if (!p) return;
        *a = p;
        *cap = c;
    }
    (*a)[(*n)++] = (int32_t)(ns / 1000);
}

static int cmp_i32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

/* The q-quantile of n sorted durations (us), in ms. */
static double pct_ms(const int32_t *us, uint32_t n, double q)
{
    if (!n) return 0;
    size_t i = (size_t)(q * (double)(n - 1) + 0.5);
    return us[i] / 1000.0;
}

static void write_stats(xr_session *s, const xr_present_stats *ps_comp)
{
    if (s->n_frame_us) qsort(s->frame_us, s->n_frame_us, sizeof s->frame_us[0], cmp_i32);
    if (s->n_end_us) qsort(s->end_us, s->n_end_us, sizeof s->end_us[0], cmp_i32);
    xr_present_stats cs = {0};
    if (ps_comp) cs = *ps_comp;
    double secs = s->frames_ended > 1 ? (double)(s->last_end_ns - s->first_end_ns) / 1e9 : 0;
    double sub = secs > 0 ? (double)(s->frames_ended - 1) / secs : 0;
    double comp = secs > 0 && cs.composited > 1 ? (double)(cs.composited - 1) / secs : 0;
    pacer_stats ps;
    pacer_get_stats(&s->pacer, &ps);
    double lit = -1;
    const char *png = getenv("HMD_XR_DUMP_PNG");
    xr_comp *xc = s->present ? xr_present_comp(s->present) : NULL;
    if (xc && cs.composited) {
        char err[512];
        if (xr_comp_dump_png(xc, png && *png ? png : NULL, &lit, err, sizeof err))
            fprintf(stderr, "libhmd openxr: HMD_XR_DUMP_PNG %s: %s\n", png, err);
    }
    uint32_t pw = 0, ph = 0, ew = 0, eh = 0;
    if (xc) {
        xr_comp_panel_size(xc, &pw, &ph);
        xr_comp_eye_size(xc, &ew, &eh);
    }
    double cms = cs.composited ? (double)cs.composite_ns_total / 1e6 / (double)cs.composited : 0;
    double rms = s->frames_ended ? (double)s->copy_ns_total / 1e6 / (double)s->frames_ended : 0;
    double win = cs.cpu_window_s > 0 ? cs.cpu_window_s : 0;
    double comp_share = win > 0 ? cs.comp_cpu_s / win : 0;
    double app_share = win > 0 ? (cs.process_cpu_s - cs.comp_cpu_s) / win : 0;
    double e50 = pct_ms(s->end_us, s->n_end_us, 0.5), e99 = pct_ms(s->end_us, s->n_end_us, 0.99);
    fprintf(stderr,
            "libhmd openxr: %" PRIu64 " frames submitted, %" PRIu64 " composited into the %ux%u panel in %.2f s "
            "(%.1f submitted/s, %.1f composited/s, %" PRIu64 " dropped, %" PRIu64 " shared without a copy); xrEndFrame p50 %.2f ms p99 %.2f ms, "
            "composite %.2f ms per frame on the compositor thread; CPU app %.2f cores, compositor %.2f; "
            "frame p50 %.1f ms p99 %.1f ms; xrWaitFrame lateness p50 %.3f ms p99 %.3f ms, %" PRIu64 " vblanks skipped\n",
            s->frames_ended, cs.composited, pw, ph, secs, sub, comp, cs.dropped, cs.shared, e50, e99, cms, app_share, comp_share,
            pct_ms(s->frame_us, s->n_frame_us, 0.5), pct_ms(s->frame_us, s->n_frame_us, 0.99), ps.late_p50_ns / 1e6,
            ps.late_p99_ns / 1e6, ps.skipped);
    const char *path = getenv("HMD_XR_STATS");
    if (path && *path) {
        char ferr[600];
        FILE *f = compositor_create_file(path, "w", ferr, sizeof ferr);
        if (!f)
            fprintf(stderr, "libhmd openxr: HMD_XR_STATS %s\n", ferr);
        if (f) {
            fprintf(f,
                    "frames_waited=%" PRIu64 "\nframes_submitted=%" PRIu64 "\nframes_composited=%" PRIu64
                    "\nframes_dropped=%" PRIu64 "\ncompositor_repeats=%" PRIu64 "\ncompositor_vblanks_skipped=%" PRIu64
                    "\nframes_discarded=%" PRIu64 "\nframes_empty=%" PRIu64 "\nseconds=%.3f\nsubmitted_per_s=%.2f\n"
                    "composited_per_s=%.2f\npanel=%ux%u\neye=%ux%u\ncompositor=%s\ncompositor_pipeline=%s\n"
                    "frame_source=%s\nframes_shared=%" PRIu64 "\n"
                    "readback_ms=%.3f\ncomposite_ms=%.3f\nendframe_p50_ms=%.3f\nendframe_p99_ms=%.3f\n"
                    "wait_late_p50_ms=%.4f\nwait_late_p99_ms=%.4f\nwait_late_max_ms=%.4f\nvblanks_skipped=%" PRIu64
                    "\ndisplay_ahead_ms=%.3f\nframe_p50_ms=%.3f\nframe_p99_ms=%.3f\npacer_resets=%" PRIu64
                    "\npacer_fallbacks=%" PRIu64 "\nruntime_cpu_ms=%.1f\nruntime_cpu_share=%.4f\ncpu_window_s=%.3f\n"
                    "app_cpu_share=%.4f\ncompositor_cpu_share=%.4f\ncompositor_threads=%u\nlit_share=%.4f\n"
                    "compositor_validation_messages=%u\nreplay_reopens=%" PRIu64 "\n"
                    "world_generation=%u\nhead_travel_m=%.4f,%.4f,%.4f\n",
                    s->frames_waited, s->frames_ended, cs.composited, cs.dropped, cs.repeats, cs.vblanks_skipped,
                    s->frames_discarded, s->frames_empty, secs, sub, comp, pw, ph, ew, eh, xc ? xr_comp_backend(xc) : "none",
                    xc ? xr_comp_pipeline(xc) : "none",
                    cs.shared == cs.composited && cs.shared ? "shared (the compositor samples the app's images)"
                    : cs.shared ? "shared and read-back (frames with quads, or before the compositor was made, copied)"
                                : "read-back (copied into frame slots on the app's queue)",
                    cs.shared, rms, cms, e50, e99, ps.late_p50_ns / 1e6,
                    ps.late_p99_ns / 1e6, ps.late_max_ns / 1e6, ps.skipped,
                    s->frames_waited ? s->ahead_ns_total / 1e6 / (double)s->frames_waited : 0,
                    pct_ms(s->frame_us, s->n_frame_us, 0.5), pct_ms(s->frame_us, s->n_frame_us, 0.99),
                    s->pacer_resets, s->pacer_fallbacks, s->cpu_ns_total / 1e6,
                    secs > 0 ? s->cpu_ns_total / 1e9 / secs : 0, win, app_share, comp_share, cs.comp_threads, lit,
                    s->comp_validation_messages + cs.validation_messages, s->inst->hs.reopens, s->world.gen,
                    s->world.head_max[0] - s->world.head_min[0], s->world.head_max[1] - s->world.head_min[1],
                    s->world.head_max[2] - s->world.head_min[2]);
            fclose(f);
        }
    }
}

void xr_session_free(xr_session *s)
{
    pthread_cond_broadcast(&xr_frame_cv); /* a blocked xrWaitFrame sees the handle gone */
    xr_present_stats cs;
    if (s->present) {
        /* The newest frame onto the panel, then the thread ends (the app's
         * images and device must outlive it). */
        xr_present_flush(s->present);
        xr_present_stop(s->present, &cs);
    }
    if (s->frames_waited || s->frames_ended) write_stats(s, s->present ? &cs : NULL);
    while (s->spaces) {
        xr_space *sp = s->spaces;
        s->spaces = sp->next;
        xr_handle_release(&xr_handles, sp->handle, XR_HT_SPACE);
        free(sp);
    }
    while (s->swapchains) {
        xr_swapchain *sc = s->swapchains;
        s->swapchains = sc->next_sc;
        xr_handle_release(&xr_handles, sc->handle, XR_HT_SWAPCHAIN);
        xr_vk_swapchain_destroy(s, sc);
        free(sc);
    }
    uint32_t msgs = xr_present_destroy(s->present);
    if (s->comp_validation)
        fprintf(stderr, "libhmd openxr: compositor Vulkan validation: %u messages\n", msgs);
    xr_vk_session_fini(s);
    free(s->frame_us);
    free(s->end_us);
    xr_handle_release(&xr_handles, s->handle, XR_HT_SESSION);
    if (s->inst->session == s) s->inst->session = NULL;
    /* Events for a destroyed session would name a dead handle. */
    free(s);
}

XrResult hxr_DestroySession(XrSession h)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    xr_instance *inst = s->inst;
    xr_session_free(s);
    /* Drop queued events of this session. */
    XrEventDataBuffer keep[XR_EVENTS_MAX];
    uint32_t n = 0;
    for (uint32_t i = 0; i < inst->ev_count; i++) {
        XrEventDataBuffer *e = &inst->events[(inst->ev_head + i) % XR_EVENTS_MAX];
        if (e->type == XR_TYPE_EVENT_DATA_SESSION_STATE_CHANGED &&
            ((XrEventDataSessionStateChanged *)e)->session == h)
            continue;
        keep[n++] = *e;
    }
    memcpy(inst->events, keep, n * sizeof keep[0]);
    inst->ev_head = 0;
    inst->ev_count = n;
    return XR_SUCCESS;
}

XrResult hxr_BeginSession(XrSession h, const XrSessionBeginInfo *bi)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!bi || bi->type != XR_TYPE_SESSION_BEGIN_INFO) return XR_ERROR_VALIDATION_FAILURE;
    if (bi->primaryViewConfigurationType != XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO)
        return bi->primaryViewConfigurationType == XR_VIEW_CONFIGURATION_TYPE_PRIMARY_MONO
                   ? XR_ERROR_VIEW_CONFIGURATION_TYPE_UNSUPPORTED
                   : XR_ERROR_VALIDATION_FAILURE;
    XrResult r = xr_sm_begin(&s->sm);
    if (r == XR_SUCCESS) {
        s->view_config = bi->primaryViewConfigurationType;
        s->frames_waited_unbegun = 0;
        s->frame_begun = 0;
    }
    return r;
}

XrResult hxr_EndSession(XrSession h)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    XrResult r = xr_sm_end(&s->sm);
    if (r == XR_SUCCESS) {
        s->frame_begun = 0;
        s->frames_waited_unbegun = 0;
        pthread_cond_broadcast(&xr_frame_cv);
        xr_session_flush_states(s);
    }
    return r;
}

XrResult hxr_RequestExitSession(XrSession h)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    XrResult r = xr_sm_request_exit(&s->sm);
    if (r == XR_SUCCESS) xr_session_flush_states(s);
    return r;
}

/* ---- spaces ---- */

static const XrReferenceSpaceType ref_spaces[] = {XR_REFERENCE_SPACE_TYPE_VIEW, XR_REFERENCE_SPACE_TYPE_LOCAL,
                                                  XR_REFERENCE_SPACE_TYPE_STAGE};

XrResult hxr_EnumerateReferenceSpaces(XrSession h, uint32_t cap, uint32_t *count, XrReferenceSpaceType *out)
{
    XR_GUARD;
    if (!xr_session_get(h)) return XR_ERROR_HANDLE_INVALID;
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    *count = 3;
    if (cap == 0) return XR_SUCCESS;
    if (!out) return XR_ERROR_VALIDATION_FAILURE;
    if (cap < 3) return XR_ERROR_SIZE_INSUFFICIENT;
    memcpy(out, ref_spaces, sizeof ref_spaces);
    return XR_SUCCESS;
}

static XrResult space_new(xr_session *s, int kind, XrPosef offset, XrSpace *out)
{
    xr_space *sp = calloc(1, sizeof *sp);
    if (!sp) return XR_ERROR_OUT_OF_MEMORY;
    sp->session = s;
    sp->kind = kind;
    sp->offset = offset;
    sp->handle = xr_handle_new(&xr_handles, XR_HT_SPACE, sp);
    if (!sp->handle) {
        free(sp);
        return XR_ERROR_LIMIT_REACHED;
    }
    sp->next = s->spaces;
    s->spaces = sp;
    *out = (XrSpace)(uintptr_t)sp->handle;
    return XR_SUCCESS;
}

XrResult hxr_CreateReferenceSpace(XrSession h, const XrReferenceSpaceCreateInfo *ci, XrSpace *out)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!ci || !out || ci->type != XR_TYPE_REFERENCE_SPACE_CREATE_INFO) return XR_ERROR_VALIDATION_FAILURE;
    int known = 0;
    for (size_t i = 0; i < 3; i++) known |= ci->referenceSpaceType == ref_spaces[i];
    if (!known) return XR_ERROR_REFERENCE_SPACE_UNSUPPORTED; /* the spec's answer for any type not enumerated */
    if (!xr_quat_valid(ci->poseInReferenceSpace.orientation)) return XR_ERROR_POSE_INVALID;
    return space_new(s, (int)ci->referenceSpaceType, ci->poseInReferenceSpace, out);
}

XrResult hxr_GetReferenceSpaceBoundsRect(XrSession h, XrReferenceSpaceType t, XrExtent2Df *bounds)
{
    XR_GUARD;
    if (!xr_session_get(h)) return XR_ERROR_HANDLE_INVALID;
    if (!bounds) return XR_ERROR_VALIDATION_FAILURE;
    int known = 0;
    for (size_t i = 0; i < 3; i++) known |= t == ref_spaces[i];
    if (!known)
        return t == XR_REFERENCE_SPACE_TYPE_UNBOUNDED_MSFT || t == XR_REFERENCE_SPACE_TYPE_COMBINED_EYE_VARJO
                   ? XR_ERROR_REFERENCE_SPACE_UNSUPPORTED /* a real type, not offered */
                   : XR_ERROR_VALIDATION_FAILURE;         /* not a type at all */
    bounds->width = 0;
    bounds->height = 0;
    if (t != XR_REFERENCE_SPACE_TYPE_STAGE) return XR_SPACE_BOUNDS_UNAVAILABLE;
    return xr_world_bounds(&xr_session_get(h)->world, bounds);
}

XrResult xr_action_space_create(xr_session *s, const XrActionSpaceCreateInfo *ci, XrSpace *out);
XrResult xr_action_space_create(xr_session *s, const XrActionSpaceCreateInfo *ci, XrSpace *out)
{
    if (!xr_quat_valid(ci->poseInActionSpace.orientation)) return XR_ERROR_POSE_INVALID;
    return space_new(s, 0, ci->poseInActionSpace, out);
}

XrResult hxr_DestroySpace(XrSpace h)
{
    XR_GUARD;
    xr_space *sp = xr_get(XR_H(h), XR_HT_SPACE);
    if (!sp) return XR_ERROR_HANDLE_INVALID;
    for (xr_space **p = &sp->session->spaces; *p; p = &(*p)->next)
        if (*p == sp) {
            *p = sp->next;
            break;
        }
    xr_handle_release(&xr_handles, sp->handle, XR_HT_SPACE);
    free(sp);
    return XR_SUCCESS;
}

/* The head pose in LOCAL at time t (CLOCK_MONOTONIC ns); flags HMD_POSE_*. */
static uint32_t head_pose(xr_session *s, XrTime t, XrPosef *out, XrVector3f *angvel)
{
    *out = xr_pose_identity();
    hmd_pose p;
    hmd_pose_ext ext = {.size = sizeof ext};
    memset(&p, 0, sizeof p);
    xr_headset *hs = &s->inst->hs;
    if (hs->lost || !hs->dev || hmd_device_locate_ext(hs->dev, t, &p, &ext) < 0) return 0;
    if (!(p.flags & HMD_POSE_VALID)) return 0;
    out->orientation.w = (float)p.orientation[0];
    out->orientation.x = (float)p.orientation[1];
    out->orientation.y = (float)p.orientation[2];
    out->orientation.z = (float)p.orientation[3];
    out->position.x = (float)p.position_m[0];
    out->position.y = (float)p.position_m[1];
    out->position.z = (float)p.position_m[2];
    xr_world_update(&s->world, s->inst, (XrSession)(uintptr_t)s->handle, t, &ext, out);
    if (angvel) {
        angvel->x = (float)p.angular_velocity_rad_s[0];
        angvel->y = (float)p.angular_velocity_rad_s[1];
        angvel->z = (float)p.angular_velocity_rad_s[2];
    }
    return p.flags;
}

/* A space's pose in LOCAL at t; 0 when it has none (action spaces). */
static int space_pose(xr_session *s, const xr_space *sp, XrTime t, XrPosef *out, uint32_t *flags)
{
    XrPosef base = xr_pose_identity();
    *flags = HMD_POSE_VALID | HMD_POSE_TRACKED | HMD_POSE_POSITION_VALID | HMD_POSE_POSITION_TRACKED;
    switch (sp->kind) {
    case XR_REFERENCE_SPACE_TYPE_LOCAL: break;
    case XR_REFERENCE_SPACE_TYPE_STAGE: base = xr_world_stage_in_local(&s->world); break;
    case XR_REFERENCE_SPACE_TYPE_VIEW: *flags = head_pose(s, t, &base, NULL); break;
    default: return 0;
    }
    *out = xr_pose_mul(base, sp->offset);
    return 1;
}

/* sp located in base at t: the fields of an XrSpaceLocation, and of an
 * XrSpaceVelocity when vflags is not NULL. */
static void locate(const xr_space *sp, const xr_space *base, XrTime t, XrSpaceLocationFlags *flags, XrPosef *pose,
                   XrSpaceVelocityFlags *vflags, XrVector3f *lin, XrVector3f *ang)
{
    XrPosef a, b;
    uint32_t fa = 0, fb = 0;
    *flags = 0;
    *pose = xr_pose_identity();
    if (vflags) {
        *vflags = 0;
        memset(lin, 0, sizeof *lin);
        memset(ang, 0, sizeof *ang);
    }
    if (!space_pose(sp->session, sp, t, &a, &fa) || !space_pose(base->session, base, t, &b, &fb)) return;
    if (!(fa & HMD_POSE_VALID) || !(fb & HMD_POSE_VALID)) return;
    *pose = xr_pose_mul(xr_pose_inv(b), a);
    /* Orientation is tracked; position is valid (the neck model), and
     * tracked while the lighthouses' light reaches the headset. */
    *flags = XR_SPACE_LOCATION_ORIENTATION_VALID_BIT | XR_SPACE_LOCATION_ORIENTATION_TRACKED_BIT |
             XR_SPACE_LOCATION_POSITION_VALID_BIT;
    if ((sp->kind != XR_REFERENCE_SPACE_TYPE_VIEW && base->kind != XR_REFERENCE_SPACE_TYPE_VIEW) ||
        ((fa & fb) & HMD_POSE_POSITION_TRACKED))
        *flags |= XR_SPACE_LOCATION_POSITION_TRACKED_BIT; /* fixed relative to each other, or seen */
    if (vflags && sp->kind == XR_REFERENCE_SPACE_TYPE_VIEW && base->kind != XR_REFERENCE_SPACE_TYPE_VIEW) {
        XrPosef hp;
        XrVector3f w = {0, 0, 0};
        head_pose(sp->session, t, &hp, &w);
        *ang = xr_quat_rotate(xr_pose_inv(b).orientation, w);
        *vflags = XR_SPACE_VELOCITY_ANGULAR_VALID_BIT;
    }
}

XrResult hxr_LocateSpace(XrSpace h, XrSpace base_h, XrTime t, XrSpaceLocation *loc)
{
    XR_GUARD;
    xr_space *sp = xr_get(XR_H(h), XR_HT_SPACE), *base = xr_get(XR_H(base_h), XR_HT_SPACE);
    if (!sp || !base) return XR_ERROR_HANDLE_INVALID;
    if (!loc || loc->type != XR_TYPE_SPACE_LOCATION) return XR_ERROR_VALIDATION_FAILURE;
    if (t <= 0) return XR_ERROR_TIME_INVALID;
    XrSpaceVelocity *vel = NULL;
    for (XrBaseOutStructure *n = loc->next; n; n = n->next)
        if (n->type == XR_TYPE_SPACE_VELOCITY) vel = (XrSpaceVelocity *)n;
    locate(sp, base, t, &loc->locationFlags, &loc->pose, vel ? &vel->velocityFlags : NULL,
           vel ? &vel->linearVelocity : NULL, vel ? &vel->angularVelocity : NULL);
    return XR_SUCCESS;
}

XrResult hxr_LocateSpaces(XrSession h, const xr_spaces_locate_info *li, xr_space_locations *out)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!li || !out || li->type != XR_TYPE_SPACES_LOCATE_INFO_1_1 || out->type != XR_TYPE_SPACE_LOCATIONS_1_1 ||
        li->spaceCount == 0 || !li->spaces || out->locationCount != li->spaceCount || !out->locations)
        return XR_ERROR_VALIDATION_FAILURE;
    xr_space_velocities *vel = NULL;
    for (XrBaseOutStructure *n = out->next; n; n = n->next)
        if (n->type == XR_TYPE_SPACE_VELOCITIES_1_1) vel = (xr_space_velocities *)n;
    if (vel && (vel->velocityCount != li->spaceCount || !vel->velocities)) return XR_ERROR_VALIDATION_FAILURE;
    xr_space *base = xr_get(XR_H(li->baseSpace), XR_HT_SPACE);
    if (!base) return XR_ERROR_HANDLE_INVALID;
    for (uint32_t i = 0; i < li->spaceCount; i++)
        if (!xr_get(XR_H(li->spaces[i]), XR_HT_SPACE)) return XR_ERROR_HANDLE_INVALID;
    if (li->time <= 0) return XR_ERROR_TIME_INVALID;
    for (uint32_t i = 0; i < li->spaceCount; i++) {
        xr_space_location_data *l = &out->locations[i];
        xr_space_velocity_data *v = vel ? &vel->velocities[i] : NULL;
        locate(xr_get(XR_H(li->spaces[i]), XR_HT_SPACE), base, li->time, &l->locationFlags, &l->pose,
               v ? &v->velocityFlags : NULL, v ? &v->linearVelocity : NULL, v ? &v->angularVelocity : NULL);
    }
    return XR_SUCCESS;
}

/* ---- views ---- */

static XrPosef eye_offset(xr_session *s, int e)
{
    XrPosef p = xr_pose_identity();
    const vive_device_desc *d = xr_headset_desc(&s->inst->hs);
    const vive_eye *ve = &d->eye[e];
    double tx = ve->eye_to_head[0][3], ty = ve->eye_to_head[1][3], tz = ve->eye_to_head[2][3];
    if (tx == 0 && ty == 0 && tz == 0) {
        double sep = d->info.lens_separation_m > 0 ? d->info.lens_separation_m : 0.063;
        tx = (e == 0 ? -0.5 : 0.5) * sep;
    }
    p.position.x = (float)tx;
    p.position.y = (float)ty;
    p.position.z = (float)tz;
    p.orientation = xr_quat_from_matrix(ve->eye_to_head);
    return p;
}

static void eye_fov(xr_session *s, int e, XrFovf *fov)
{
    hmd_fov_tan t = {-1, 1, -1, 1};
    hmd_device_get_projection_raw(s->inst->hs.dev, (hmd_eye)e, &t);
    /* hmd_fov_tan is y down (OpenVR): top < 0 < bottom. */
    fov->angleLeft = (float)atan(t.left);
    fov->angleRight = (float)atan(t.right);
    fov->angleUp = (float)atan(-t.top);
    fov->angleDown = (float)atan(-t.bottom);
}

XrResult hxr_LocateViews(XrSession h, const XrViewLocateInfo *li, XrViewState *vs, uint32_t cap, uint32_t *count,
                         XrView *views)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!li || !vs || !count || li->type != XR_TYPE_VIEW_LOCATE_INFO || vs->type != XR_TYPE_VIEW_STATE)
        return XR_ERROR_VALIDATION_FAILURE;
    xr_space *base = xr_get(XR_H(li->space), XR_HT_SPACE);
    if (!base) return XR_ERROR_HANDLE_INVALID;
    if (li->viewConfigurationType != XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO)
        return li->viewConfigurationType == XR_VIEW_CONFIGURATION_TYPE_PRIMARY_MONO
                   ? XR_ERROR_VIEW_CONFIGURATION_TYPE_UNSUPPORTED
                   : XR_ERROR_VALIDATION_FAILURE;
    if (li->displayTime <= 0) return XR_ERROR_TIME_INVALID;
    *count = 2;
    if (cap == 0) return XR_SUCCESS;
    if (!views) return XR_ERROR_VALIDATION_FAILURE;
    if (cap < 2) return XR_ERROR_SIZE_INSUFFICIENT;
    for (int e = 0; e < 2; e++)
        if (views[e].type != XR_TYPE_VIEW) return XR_ERROR_VALIDATION_FAILURE;
    XrPosef head, b;
    uint32_t fh = head_pose(s, li->displayTime, &head, NULL), fb = 0;
    int have_base = space_pose(s, base, li->displayTime, &b, &fb);
    vs->viewStateFlags = 0;
    for (int e = 0; e < 2; e++) {
        eye_fov(s, e, &views[e].fov);
        views[e].pose = xr_pose_identity();
        if ((fh & HMD_POSE_VALID) && have_base && (fb & HMD_POSE_VALID))
            views[e].pose = xr_pose_mul(xr_pose_inv(b), xr_pose_mul(head, eye_offset(s, e)));
    }
    if ((fh & HMD_POSE_VALID) && have_base && (fb & HMD_POSE_VALID))
        vs->viewStateFlags = XR_VIEW_STATE_ORIENTATION_VALID_BIT | XR_VIEW_STATE_ORIENTATION_TRACKED_BIT |
                             XR_VIEW_STATE_POSITION_VALID_BIT |
                             ((fh & fb & HMD_POSE_POSITION_TRACKED) ? XR_VIEW_STATE_POSITION_TRACKED_BIT : 0);
    return XR_SUCCESS;
}

/* ---- XR_KHR_visibility_mask ---- */

XrResult hxr_GetVisibilityMaskKHR(XrSession h, XrViewConfigurationType vc, uint32_t view, XrVisibilityMaskTypeKHR type,
                                  XrVisibilityMaskKHR *mask)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!s->inst->ext_visibility_mask) return XR_ERROR_FUNCTION_UNSUPPORTED;
    if (!mask || mask->type != XR_TYPE_VISIBILITY_MASK_KHR) return XR_ERROR_VALIDATION_FAILURE;
    if (vc != XR_VIEW_CONFIGURATION_TYPE_PRIMARY_STEREO)
        return vc == XR_VIEW_CONFIGURATION_TYPE_PRIMARY_MONO ? XR_ERROR_VIEW_CONFIGURATION_TYPE_UNSUPPORTED
                                                             : XR_ERROR_VALIDATION_FAILURE;
    if (view > 1) return XR_ERROR_VALIDATION_FAILURE;
    if (type < XR_VISIBILITY_MASK_TYPE_HIDDEN_TRIANGLE_MESH_KHR || type > XR_VISIBILITY_MASK_TYPE_LINE_LOOP_KHR)
        return XR_ERROR_VALIDATION_FAILURE;
    if ((mask->vertexCapacityInput && !mask->vertices) || (mask->indexCapacityInput && !mask->indices))
        return XR_ERROR_VALIDATION_FAILURE;
    uint32_t vc_out = 0, ic_out = 0;
    hmd_result r = hmd_device_get_visibility_mask(s->inst->hs.dev, (hmd_eye)view, (hmd_visibility_mask_kind)type,
                                                  mask->vertexCapacityInput, &vc_out, (hmd_vec2f *)mask->vertices,
                                                  mask->indexCapacityInput, &ic_out, mask->indices);
    mask->vertexCountOutput = vc_out;
    mask->indexCountOutput = ic_out;
    if (r == HMD_ERROR_SIZE_INSUFFICIENT) return XR_ERROR_SIZE_INSUFFICIENT;
    if (r < 0) return XR_ERROR_RUNTIME_FAILURE;
    return XR_SUCCESS;
}

/* ---- swapchains ---- */

XrResult hxr_EnumerateSwapchainFormats(XrSession h, uint32_t cap, uint32_t *count, int64_t *formats)
{
    XR_GUARD;
    if (!xr_session_get(h)) return XR_ERROR_HANDLE_INVALID;
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    *count = xr_vk_format_count;
    if (cap == 0) return XR_SUCCESS;
    if (!formats) return XR_ERROR_VALIDATION_FAILURE;
    if (cap < xr_vk_format_count) return XR_ERROR_SIZE_INSUFFICIENT;
    memcpy(formats, xr_vk_formats, xr_vk_format_count * sizeof formats[0]);
    return XR_SUCCESS;
}

XrResult hxr_CreateSwapchain(XrSession h, const XrSwapchainCreateInfo *ci, XrSwapchain *out)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!ci || !out || ci->type != XR_TYPE_SWAPCHAIN_CREATE_INFO) return XR_ERROR_VALIDATION_FAILURE;
    if (s->sm.lost) return XR_ERROR_SESSION_LOST;
    int known = 0;
    for (uint32_t i = 0; i < xr_vk_format_count; i++) known |= xr_vk_formats[i] == ci->format;
    if (!known) return XR_ERROR_SWAPCHAIN_FORMAT_UNSUPPORTED;
    if (ci->createFlags & ~(XrSwapchainCreateFlags)(XR_SWAPCHAIN_CREATE_PROTECTED_CONTENT_BIT |
                                                    XR_SWAPCHAIN_CREATE_STATIC_IMAGE_BIT))
        return XR_ERROR_VALIDATION_FAILURE;
    if (ci->createFlags & XR_SWAPCHAIN_CREATE_PROTECTED_CONTENT_BIT) return XR_ERROR_FEATURE_UNSUPPORTED;
    if (ci->width == 0 || ci->height == 0 || ci->width > 4096 || ci->height > 4096 || ci->arraySize == 0 ||
        ci->mipCount == 0 || ci->faceCount != 1 || ci->sampleCount != 1)
        return ci->faceCount == 6 || ci->sampleCount > 1 ? XR_ERROR_FEATURE_UNSUPPORTED : XR_ERROR_VALIDATION_FAILURE;
    xr_swapchain *sc = calloc(1, sizeof *sc);
    if (!sc) return XR_ERROR_OUT_OF_MEMORY;
    sc->session = s;
    sc->info = *ci;
    sc->info.next = NULL;
    sc->last_released = -1;
    XrResult r = xr_vk_swapchain_create(s, ci, sc);
    if (r == XR_SUCCESS && !(sc->handle = xr_handle_new(&xr_handles, XR_HT_SWAPCHAIN, sc))) r = XR_ERROR_LIMIT_REACHED;
    if (r != XR_SUCCESS) {
        xr_vk_swapchain_destroy(s, sc);
        free(sc);
        return r;
    }
    sc->next_sc = s->swapchains;
    s->swapchains = sc;
    *out = (XrSwapchain)(uintptr_t)sc->handle;
    return XR_SUCCESS;
}

XrResult hxr_DestroySwapchain(XrSwapchain h)
{
    XR_GUARD;
    xr_swapchain *sc = xr_get(XR_H(h), XR_HT_SWAPCHAIN);
    if (!sc) return XR_ERROR_HANDLE_INVALID;
    xr_session *s = sc->session;
    if (s->present) xr_present_forget(s->present, sc->handle); /* no slot may name it after this */
    for (xr_swapchain **p = &s->swapchains; *p; p = &(*p)->next_sc)
        if (*p == sc) {
            *p = sc->next_sc;
            break;
        }
    xr_handle_release(&xr_handles, sc->handle, XR_HT_SWAPCHAIN);
    xr_vk_swapchain_destroy(s, sc);
    free(sc);
    return XR_SUCCESS;
}

XrResult hxr_EnumerateSwapchainImages(XrSwapchain h, uint32_t cap, uint32_t *count, XrSwapchainImageBaseHeader *images)
{
    XR_GUARD;
    xr_swapchain *sc = xr_get(XR_H(h), XR_HT_SWAPCHAIN);
    if (!sc) return XR_ERROR_HANDLE_INVALID;
    if (!count) return XR_ERROR_VALIDATION_FAILURE;
    *count = sc->n_images;
    if (cap == 0) return XR_SUCCESS;
    if (!images) return XR_ERROR_VALIDATION_FAILURE;
    if (cap < sc->n_images) return XR_ERROR_SIZE_INSUFFICIENT;
    if (images[0].type != XR_TYPE_SWAPCHAIN_IMAGE_VULKAN_KHR) return XR_ERROR_VALIDATION_FAILURE;
    XrSwapchainImageVulkanKHR *vk = (XrSwapchainImageVulkanKHR *)images;
    for (uint32_t i = 0; i < sc->n_images; i++) {
        if (vk[i].type != XR_TYPE_SWAPCHAIN_IMAGE_VULKAN_KHR) return XR_ERROR_VALIDATION_FAILURE;
        vk[i].image = sc->images[i];
    }
    return XR_SUCCESS;
}

XrResult hxr_AcquireSwapchainImage(XrSwapchain h, const XrSwapchainImageAcquireInfo *ai, uint32_t *index)
{
    XR_GUARD;
    xr_swapchain *sc = xr_get(XR_H(h), XR_HT_SWAPCHAIN);
    if (!sc) return XR_ERROR_HANDLE_INVALID;
    if (!index || (ai && ai->type != XR_TYPE_SWAPCHAIN_IMAGE_ACQUIRE_INFO)) return XR_ERROR_VALIDATION_FAILURE;
    if (sc->n_acquired == sc->n_images) return XR_ERROR_CALL_ORDER_INVALID;
    if ((sc->info.createFlags & XR_SWAPCHAIN_CREATE_STATIC_IMAGE_BIT) && sc->acquires > 0)
        return XR_ERROR_CALL_ORDER_INVALID;
    /* The next image in turn that the app does not hold, passing over one
     * the compositor is sampling right now (the shared path), so the app
     * does not wait for a composite to finish. */
    uint32_t pick = sc->n_images;
    for (uint32_t k = 0; k < sc->n_images; k++) {
        uint32_t i = (sc->next + k) % sc->n_images;
        int held = 0;
        for (uint32_t j = 0; j < sc->n_acquired; j++) held |= sc->acquired[j] == i;
        if (held) continue;
        if (pick == sc->n_images) pick = i;
        if (!sc->shared_out[i] || !sc->session->present ||
            !xr_present_image_busy(sc->session->present, sc->handle, i)) {
            pick = i;
            break;
        }
    }
    *index = pick;
    sc->acquired[sc->n_acquired++] = pick;
    sc->next = (pick + 1) % sc->n_images;
    sc->acquires++;
    return XR_SUCCESS;
}

XrResult hxr_WaitSwapchainImage(XrSwapchain h, const XrSwapchainImageWaitInfo *wi)
{
    XR_GUARD;
    xr_swapchain *sc = xr_get(XR_H(h), XR_HT_SWAPCHAIN);
    if (!sc) return XR_ERROR_HANDLE_INVALID;
    if (!wi || wi->type != XR_TYPE_SWAPCHAIN_IMAGE_WAIT_INFO) return XR_ERROR_VALIDATION_FAILURE;
    if (sc->n_acquired == 0 || sc->waited) return XR_ERROR_CALL_ORDER_INVALID;
    /* The image is the app's again once the copy that read it is done (the
     * compositor reads the copy, not the image). */
    uint32_t img = sc->acquired[0];
    xr_session *s = sc->session;
    XrResult r = XR_SUCCESS;
    if (sc->shared_out[img]) {
        /* With the compositor: a frame not yet shown gives way; one being
         * composited is waited for; then the image comes back. */
        if (s->present && xr_present_reclaim(s->present, sc->handle, img, wi->timeout)) return XR_TIMEOUT_EXPIRED;
        if ((r = xr_vk_reacquire(s, sc, img)) == XR_SUCCESS) sc->shared_out[img] = 0;
    }
    if (r == XR_SUCCESS) r = xr_vk_wait_image_read(s, sc, img, wi->timeout);
    if (r == XR_SUCCESS) sc->waited = 1;
    return r;
}

XrResult hxr_ReleaseSwapchainImage(XrSwapchain h, const XrSwapchainImageReleaseInfo *ri)
{
    XR_GUARD;
    xr_swapchain *sc = xr_get(XR_H(h), XR_HT_SWAPCHAIN);
    if (!sc) return XR_ERROR_HANDLE_INVALID;
    if (ri && ri->type != XR_TYPE_SWAPCHAIN_IMAGE_RELEASE_INFO) return XR_ERROR_VALIDATION_FAILURE;
    if (sc->n_acquired == 0 || !sc->waited) return XR_ERROR_CALL_ORDER_INVALID;
    sc->last_released = (int)sc->acquired[0];
    memmove(sc->acquired, sc->acquired + 1, (sc->n_acquired - 1) * sizeof sc->acquired[0]);
    sc->n_acquired--;
    sc->waited = 0;
    return XR_SUCCESS;
}

/* ---- frame loop ---- */

static XrResult frame_session(XrSession h, xr_session **out)
{
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    *out = s;
    if (s->sm.lost) return XR_SESSION_LOSS_PENDING;
    if (!s->sm.running) return XR_ERROR_SESSION_NOT_RUNNING;
    return XR_SUCCESS;
}

XrResult hxr_WaitFrame(XrSession h, const XrFrameWaitInfo *wi, XrFrameState *fs)
{
    XR_GUARD;
    xr_session *s;
    if (!fs || fs->type != XR_TYPE_FRAME_STATE || (wi && wi->type != XR_TYPE_FRAME_WAIT_INFO)) {
        if (!xr_session_get(h)) return XR_ERROR_HANDLE_INVALID;
        return XR_ERROR_VALIDATION_FAILURE;
    }
    XrResult r = frame_session(h, &s);
    if (r < 0) return r;
    /* The spec: a second xrWaitFrame blocks until the previous frame has
     * been begun (and no longer than that: not until it ends). So the
     * waiting thread runs at most one frame ahead of the rendering one. */
    while (s->frames_waited_unbegun > 0 && s->sm.running && !s->sm.lost) {
        uint64_t hs = s->handle;
        pthread_cond_wait(&xr_frame_cv, &xr_lock);
        if (xr_session_get((XrSession)(uintptr_t)hs) != s) return XR_ERROR_HANDLE_INVALID; /* destroyed meanwhile */
    }
    if ((r = frame_session(h, &s)) < 0) return r;
    int64_t t0 = xr_now_ns(), c0 = xr_thread_cpu_ns();
    if (r == XR_SESSION_LOSS_PENDING || xr_headset_poll(&s->inst->hs)) {
        xr_sm_lose(&s->sm);
        xr_session_flush_states(s);
        fs->predictedDisplayTime = t0 + s->period_ns;
        fs->predictedDisplayPeriod = s->period_ns;
        fs->shouldRender = XR_FALSE;
        return XR_SESSION_LOSS_PENDING;
    }
    /* Fresh timing (the reader thread updates it), then the running start:
     * sleep without the lock so other threads' calls go on meanwhile. */
    vsync_est v;
    clock_est c;
    xr_headset_timing(&s->inst->hs, &v, &c);
    if (s->present) xr_present_set_timing(s->present, &v, &c);
    for (uint32_t i = 0; i < s->n_app_reports; i++) pacer_report_app(&s->pacer, s->app_reports[i][0], s->app_reports[i][1]);
    s->n_app_reports = 0;
    pacer_frame f;
    uint64_t handle = s->handle;
    /* The pacer never targets a vblank at or before its last target. When the
     * vblank numbering moves under it (the vsync estimator re-anchors: first
     * real vsync after the nominal grid, a reset, a replay reopened), that
     * rule alone would put the wake minutes away: forget the old target. */
    int64_t limit = t0 + pacer_need_ns(&s->pacer) + 4 * s->period_ns + 100000000LL;
    pacer_plan(&s->pacer, &v, &c, t0, &f);
    if (f.wake_ns > limit && s->pacer.has_target) {
        s->pacer.has_target = 0;
        s->pacer_resets++;
        pacer_plan(&s->pacer, &v, &c, t0, &f);
    }
    int sane = f.wake_ns <= limit;
    pthread_mutex_unlock(&xr_lock);
    if (sane) {
        pacer_wait(&s->pacer, &v, &c, &f);
    } else {
        /* No usable vsync model at all: one nominal period, display after it. */
        struct timespec ts = {(t0 + s->period_ns) / 1000000000LL, (t0 + s->period_ns) % 1000000000LL};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        f.display_ns = t0 + 2 * s->period_ns;
        f.woke_ns = xr_now_ns();
    }
    pthread_mutex_lock(&xr_lock);
    if (!sane) s->pacer_fallbacks++;
    if (xr_session_get((XrSession)(uintptr_t)handle) != s) return XR_ERROR_HANDLE_INVALID; /* destroyed meanwhile */
    int64_t now = xr_now_ns();
    int64_t display = f.display_ns;
    if (display <= now) display = now + s->period_ns; /* no clock yet: never hand out the past */
    if (display <= s->last_display_ns) display = s->last_display_ns + s->period_ns;
    s->last_display_ns = display;
    s->last_woke_ns = now;
    s->ahead_ns_total += display - now;
    fs->predictedDisplayTime = display;
    fs->predictedDisplayPeriod = s->period_ns;
    xr_sm_on_wait_frame(&s->sm);
    xr_session_flush_states(s);
    fs->shouldRender = xr_sm_should_render(&s->sm) ? XR_TRUE : XR_FALSE;
    if (s->frames_waited_unbegun < sizeof s->woke_ns / sizeof s->woke_ns[0])
        s->woke_ns[s->frames_waited_unbegun] = now;
    s->frames_waited_unbegun++;
    s->frames_waited++;
    s->cpu_ns_total += xr_thread_cpu_ns() - c0;
    return XR_SUCCESS;
}

XrResult hxr_BeginFrame(XrSession h, const XrFrameBeginInfo *bi)
{
    XR_GUARD;
    xr_session *s;
    if (bi && bi->type != XR_TYPE_FRAME_BEGIN_INFO) {
        if (!xr_session_get(h)) return XR_ERROR_HANDLE_INVALID;
        return XR_ERROR_VALIDATION_FAILURE;
    }
    XrResult r = frame_session(h, &s);
    if (r != XR_SUCCESS) return r;
    if (s->frames_waited_unbegun == 0) return XR_ERROR_CALL_ORDER_INVALID;
    /* This frame's wake: the oldest xrWaitFrame not yet begun. */
    s->frame_woke_ns = s->woke_ns[0];
    memmove(s->woke_ns, s->woke_ns + 1, sizeof s->woke_ns - sizeof s->woke_ns[0]);
    s->frames_waited_unbegun--;
    pthread_cond_broadcast(&xr_frame_cv); /* a blocked xrWaitFrame goes on */
    s->frames_begun++;
    if (s->frame_begun) {
        /* The previous frame never ended: it is discarded, this one goes on. */
        s->frames_discarded++;
        return XR_FRAME_DISCARDED;
    }
    s->frame_begun = 1;
    return XR_SUCCESS;
}

/* The views of a projection layer xr_layer_check passed. */
static void projection_views(const XrCompositionLayerProjection *p, xr_vk_view views[2])
{
    for (uint32_t i = 0; i < 2; i++) {
        const XrSwapchainSubImage *si = &p->views[i].subImage;
        const xr_swapchain *sc = xr_get(XR_H(si->swapchain), XR_HT_SWAPCHAIN);
        views[i].sc = sc;
        views[i].image = (uint32_t)sc->last_released;
        views[i].layer = si->imageArrayIndex;
        views[i].rect = si->imageRect;
    }
}

/* The compositor thread, started with the first frame that has something to
 * show; NULL (once, with a message) when it cannot be. */
static xr_present *session_present(xr_session *s)
{
    if (s->present || s->present_failed) return s->present;
    xr_present_info pi = {.desc = *xr_headset_desc(&s->inst->hs), .validation = s->comp_validation,
                          .app_device = s->vk_device, .slots = s->slots, .period_ns = s->period_ns};
    /* The compositor's own VkDevice on the app's physical device. */
    VkPhysicalDeviceProperties pp;
    vkGetPhysicalDeviceProperties(s->vk_phys, &pp);
    snprintf(pi.device_name, sizeof pi.device_name, "%s", pp.deviceName);
    pi.app_device_props = pp;
    char err[512];
    if (xr_present_start(&pi, &s->present, err, sizeof err)) {
        fprintf(stderr, "libhmd openxr: %s\n", err);
        s->present_failed = 1;
    }
    return s->present;
}

/* The quads after the first projection layer (the projection is opaque:
 * a quad before it is covered), each placed in both eyes' view frames at
 * the frame's display time. */
static uint32_t frame_quads(xr_session *s, const XrFrameEndInfo *ei, xr_present_slot *sl, xr_vk_view *qv)
{
    const XrCompositionLayerProjection *proj = NULL;
    uint32_t n = 0;
    for (uint32_t i = 0; i < ei->layerCount && n < XR_PRESENT_QUADS; i++) {
        const XrCompositionLayerBaseHeader *l = ei->layers[i];
        if (l->type == XR_TYPE_COMPOSITION_LAYER_PROJECTION && !proj) {
            proj = (const XrCompositionLayerProjection *)l;
            continue;
        }
        if (!proj || l->type != XR_TYPE_COMPOSITION_LAYER_QUAD) continue;
        const XrCompositionLayerQuad *q = (const XrCompositionLayerQuad *)l;
        const xr_swapchain *sc = xr_get(XR_H(q->subImage.swapchain), XR_HT_SWAPCHAIN);
        const xr_space *qs = xr_get(XR_H(q->space), XR_HT_SPACE), *ps = xr_get(XR_H(proj->space), XR_HT_SPACE);
        if (!sc || !qs || !ps || sc->last_released < 0 || sc->depth) continue;
        XrPosef a, b;
        uint32_t fa, fb;
        if (!space_pose(s, qs, ei->displayTime, &a, &fa) || !space_pose(s, ps, ei->displayTime, &b, &fb)) continue;
        /* quad in the projection's space, then in each eye's view */
        XrPosef in_proj = xr_pose_mul(xr_pose_mul(xr_pose_inv(b), a), q->pose);
        xr_present_quad *pq = &sl->quad[n];
        for (int e = 0; e < 2; e++) pq->eye_from_quad[e] = xr_pose_mul(xr_pose_inv(proj->views[e].pose), in_proj);
        pq->size_m = q->size;
        pq->eyes = q->eyeVisibility;
        pq->flags = q->layerFlags;
        qv[n] = (xr_vk_view){.sc = sc, .image = (uint32_t)sc->last_released, .layer = q->subImage.imageArrayIndex,
                             .rect = q->subImage.imageRect};
        n++;
    }
    if (proj)
        for (int e = 0; e < 2; e++) sl->fov[e] = proj->views[e].fov;
    return n;
}

/* Hands the frame to the compositor thread: its layers are copied into a
 * frame slot on the app's queue; nothing here waits for the composite. */
static void composite(xr_session *s, const xr_vk_view views[2], const XrFrameEndInfo *ei)
{
    uint32_t w = (uint32_t)views[0].rect.extent.width, hh = (uint32_t)views[0].rect.extent.height;
    if ((uint32_t)views[1].rect.extent.width != w || (uint32_t)views[1].rect.extent.height != hh) {
        /* Eyes of different sizes: the compositor takes one size; use the smaller. */
        if ((uint32_t)views[1].rect.extent.width < w) w = (uint32_t)views[1].rect.extent.width;
        if ((uint32_t)views[1].rect.extent.height < hh) hh = (uint32_t)views[1].rect.extent.height;
    }
    xr_present *p = session_present(s);
    if (!p) return;
    int64_t t0 = xr_now_ns();
    xr_vk_view v2[2] = {views[0], views[1]};
    for (int e = 0; e < 2; e++) {
        v2[e].rect.extent.width = (int32_t)w;
        v2[e].rect.extent.height = (int32_t)hh;
    }
    int stolen;
    int k = xr_present_begin_write(p, &stolen);
    if (k < 0) return;
    xr_present_slot *sl = &s->slots[k];
    xr_vk_view qv[XR_PRESENT_QUADS];
    uint32_t nq = frame_quads(s, ei, sl, qv);
    /* Shared (the compositor samples the images) where it can be; copied
     * when not, and for frames with quads (drawn into the copied eyes). */
    sl->shared = 0;
    int share = !nq && xr_present_share_ok(p) && xr_vk_can_share(s, v2);
    int ok = (share ? xr_vk_submit_shared(s, sl, v2) : xr_vk_submit_slot(s, sl, v2, qv, nq)) == XR_SUCCESS;
    if (ok && share)
        for (int e = 0; e < 2; e++) ((xr_swapchain *)v2[e].sc)->shared_out[v2[e].image] = 1;
    if (ok) {
        /* Which copy read each image: xrWaitSwapchainImage waits for it. */
        for (uint32_t i = 0; i < 2 + nq; i++) {
            xr_swapchain *sc = (xr_swapchain *)(i < 2 ? v2[i].sc : qv[i - 2].sc);
            uint32_t img = i < 2 ? v2[i].image : qv[i - 2].image;
            sc->read_slot[img] = k;
            sc->read_gen[img] = sl->gen;
        }
    }
    xr_present_end_write(p, k, ok);
    s->copy_ns_total += xr_now_ns() - t0;
}

XrResult hxr_EndFrame(XrSession h, const XrFrameEndInfo *ei)
{
    XR_GUARD;
    xr_session *s;
    if (!ei || ei->type != XR_TYPE_FRAME_END_INFO) {
        if (!xr_session_get(h)) return XR_ERROR_HANDLE_INVALID;
        return XR_ERROR_VALIDATION_FAILURE;
    }
    XrResult r = frame_session(h, &s);
    if (r != XR_SUCCESS) return r;
    if (!s->frame_begun) return XR_ERROR_CALL_ORDER_INVALID;
    if (ei->displayTime <= 0) return XR_ERROR_TIME_INVALID;
    if (ei->environmentBlendMode != XR_ENVIRONMENT_BLEND_MODE_OPAQUE)
        return ei->environmentBlendMode >= XR_ENVIRONMENT_BLEND_MODE_OPAQUE &&
                       ei->environmentBlendMode <= XR_ENVIRONMENT_BLEND_MODE_ALPHA_BLEND
                   ? XR_ERROR_ENVIRONMENT_BLEND_MODE_UNSUPPORTED
                   : XR_ERROR_VALIDATION_FAILURE;
    if (ei->layerCount > XR_MIN_COMPOSITION_LAYERS_SUPPORTED) return XR_ERROR_LAYER_LIMIT_EXCEEDED;
    if (ei->layerCount && !ei->layers) return XR_ERROR_VALIDATION_FAILURE;
    int64_t t0 = xr_now_ns(), c0 = xr_thread_cpu_ns();
    xr_vk_view views[2];
    int have_projection = 0;
    for (uint32_t i = 0; i < ei->layerCount; i++)
        if ((r = xr_layer_check(ei->layers[i])) != XR_SUCCESS) return r;
    for (uint32_t i = 0; i < ei->layerCount && !have_projection; i++) {
        /* The first projection layer is composited, with the quads after it. */
        if (ei->layers[i]->type != XR_TYPE_COMPOSITION_LAYER_PROJECTION) continue;
        projection_views((const XrCompositionLayerProjection *)ei->layers[i], views);
        have_projection = 1;
    }
    s->frame_begun = 0;
    s->frames_ended++;
    if (s->last_end_ns) push_us(&s->frame_us, &s->n_frame_us, &s->cap_frame_us, t0 - s->last_end_ns);
    s->last_end_ns = t0; /* the first frame's are set after it, below */
    if (have_projection)
        composite(s, views, ei);
    else
        s->frames_empty++;
    int64_t t1 = xr_now_ns();
    /* The rates and frame times start when the first frame is done: its
     * compositor creation (on lavapipe ~1.5 s with the warp-mesh build) is
     * start-up, not a frame. */
    if (s->frames_ended == 1)
        s->first_end_ns = s->last_end_ns = t1;
    /* The app's frame: from its wake to its submit (CPU); then the
     * compositor's running start, which must find it complete ("GPU"). */
    if (s->n_app_reports < 4) {
        /* Applied by the next xrWaitFrame: its pacer_wait runs without the
         * lock, so the pacer is only ever touched by xrWaitFrame. */
        s->app_reports[s->n_app_reports][0] = t0 - s->frame_woke_ns;
        s->app_reports[s->n_app_reports][1] = s->present ? xr_present_need_ns(s->present) : 0;
        s->n_app_reports++;
    }
    s->cpu_ns_total += xr_thread_cpu_ns() - c0;
    xr_sm_on_end_frame(&s->sm);
    if (s->exit_after_frames && s->frames_ended >= s->exit_after_frames && !s->sm.exit_requested)
        xr_sm_request_exit(&s->sm); /* as a runtime's "quit" menu would */
    xr_session_flush_states(s);
    if (s->frames_ended > 1) push_us(&s->end_us, &s->n_end_us, &s->cap_end_us, xr_now_ns() - t0);
    return XR_SUCCESS;
}
