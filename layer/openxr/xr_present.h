/*
 * xr_present: the compositor thread, beside the app.
 *
 * xrEndFrame copies the released swapchain images into one of a few frame
 * slots on the app's queue and returns without waiting for the copy (its
 * fence is the slot's). This thread wakes once per vblank with a running
 * start of its own (a pacer whose "app" is the composite: wake at
 * vsync - (composite time, made pessimistic, + margin)), takes the newest
 * slot whose copy is complete, composites it through xr_comp and frees the
 * slot. Older complete slots it passes over are dropped, not queued (a frame
 * the display can no longer show on time); a vblank with nothing new is a
 * repeat (the panel keeps its last image; nothing is redone).
 *
 * The compositor has its own VkInstance and VkDevice (xr_compositor.h says
 * why), so its queue is never the app's: on lavapipe, which has one queue
 * per device, each device has its own llvmpipe context and rasteriser
 * threads, and the app's rendering and the composite run at the same time.
 *
 * Two ways a frame reaches it:
 *   shared     the slot names the app's images; their memory (exported at
 *              xrCreateSwapchain, VK_KHR_external_memory_fd) is imported into
 *              the compositor's device once per image and sampled there. The
 *              app side releases them to VK_QUEUE_FAMILY_EXTERNAL in
 *              xrEndFrame (the slot's fence), and takes each back in
 *              xrWaitSwapchainImage: a frame not yet shown gives way, one
 *              being composited is waited for; xrAcquireSwapchainImage passes
 *              over the image being composited, so with three images the app
 *              does not wait for a composite. Used once the compositor is
 *              made and can import (same driver and device), for frames
 *              without quads, unless HMD_XR_SHARE=0.
 *   read-back  the slot holds copies (host rows) made on the app's queue; an
 *              image is free again when its copy's fence is. The fallback:
 *              the CPU copy compositor, quads (drawn into the copied eyes),
 *              a device without the extension, the first frame.
 * XR_PRESENT_SLOTS = 3: one being composited, one complete and waiting for
 * the next vblank, one being written; with fewer the app would wait for the
 * compositor, with more only the dropped count would grow.
 *
 * Every buffer lives as long as the session (reallocated only when a rect
 * grows): no allocation per frame.
 *
 * Slot states: FREE -> WRITING (app side, xr_present_begin_write) ->
 * PENDING (xr_present_end_write) -> BUSY (this thread) -> FREE. The app side
 * steals the oldest PENDING slot when none is FREE (a drop). The app side
 * resets a slot's fence only while WRITING; this thread reads fence status
 * only under its mutex and touches a slot's buffers only while BUSY.
 *
 * Thread rules: begin_write/end_write/set_timing/flush/need_ns/get_stats are
 * called by the runtime (its lock held); the present's own mutex guards the
 * slot states, the timing copy and the stats. stop joins the thread.
 */
#ifndef HMD_XR_PRESENT_H
#define HMD_XR_PRESENT_H

#include <stddef.h>
#include <stdint.h>

#include <vulkan/vulkan.h>
#include <openxr/openxr.h>

#include "timing/clock.h"
#include "timing/vsync.h"
#include "vive/vive_config.h"
#include "xr_compositor.h"

#define XR_PRESENT_SLOTS 3
#define XR_PRESENT_QUADS 4

/* A host-visible buffer on the app's device, mapped for its life. */
typedef struct xr_readback {
    VkBuffer buf;
    VkDeviceMemory mem;
    VkDeviceSize size;
    void *map;
    int coherent;
} xr_readback;

/* One quad layer of a frame (XrCompositionLayerQuad), drawn into both eyes'
 * images before the distortion pass. */
typedef struct xr_present_quad {
    xr_readback rb;             /* the sub-image, RGBA rows */
    uint32_t w, h;
    VkFormat format;
    XrPosef eye_from_quad[2];   /* the quad's centre in each eye's view frame */
    XrExtent2Df size_m;
    XrEyeVisibility eyes;
    XrCompositionLayerFlags flags;
} xr_present_quad;

/* One frame in flight. The app side (xr_vulkan.c) fills it while WRITING;
 * the thread reads it while BUSY. */
typedef struct xr_present_slot {
    VkCommandBuffer cmd;
    VkFence fence;              /* the slot's copies on the app's queue are done */
    int submitted;              /* the fence has a submission behind it */
    uint64_t gen;               /* +1 at each write: which copy read an image */
    xr_readback eye[2];
    uint32_t w, h;              /* both eyes' copied rect */
    VkFormat format[2];
    XrFovf fov[2];              /* the projection views' fov (quads are drawn through it) */
    xr_present_quad quad[XR_PRESENT_QUADS];
    uint32_t n_quads;
    /* The shared path (no copy): the eyes are the app's images themselves,
     * imported into the compositor's device once per image. */
    int shared;
    uint64_t sc_id[2];          /* swapchain handles: the import cache's key */
    uint32_t image[2];
    uint32_t rect[2][4];        /* x, y, w, h in the image */
    xr_comp_import_info imp[2]; /* fd: the swapchain's own (the thread dups it) */
    /* xr_present's, under its mutex */
    int state;
    uint64_t seq;
} xr_present_slot;

typedef struct xr_present_info {
    vive_device_desc desc;      /* lenses and panel (copied: a replay reopen frees the headset's) */
    char device_name[256];      /* the compositor's Vulkan device ("" its choice) */
    int validation;
    VkDevice app_device;        /* the slots' fences and memory */
    VkPhysicalDeviceProperties app_device_props; /* the shared path needs the same device */
    xr_present_slot *slots;     /* XR_PRESENT_SLOTS, owned by the caller, outliving the present */
    int64_t period_ns;          /* nominal refresh, until set_timing */
} xr_present_info;

typedef struct xr_present_stats {
    uint64_t submitted;         /* end_write with a frame */
    uint64_t shared;            /* of those composited, sampled from the app's images (no copy) */
    uint64_t composited;
    uint64_t dropped;           /* complete frames never composited: superseded or stolen */
    uint64_t repeats;           /* vblanks with no new frame */
    uint64_t vblanks_skipped;   /* by the compositor's pacer (composite longer than a period) */
    uint64_t late_wakes;
    int64_t composite_ns_total; /* convert, quads and xr_comp_submit */
    int64_t thread_cpu_ns;      /* this thread's CPU, all of its life */
    /* CPU over a window from the compositor's creation to stop (seconds): */
    double cpu_window_s;        /* the window's wall time */
    double comp_cpu_s;          /* this thread and the Vulkan threads its device started */
    double process_cpu_s;       /* every thread of the process (app = process - comp) */
    uint32_t comp_threads;      /* threads counted in comp_cpu_s */
    uint32_t validation_messages;
} xr_present_stats;

typedef struct xr_present xr_present;

/* Starts the thread (the compositor is made on it, with the first frame). */
int xr_present_start(const xr_present_info *info, xr_present **out, char *err, size_t cap);
/* The vblank model as of now (xrWaitFrame's copy). */
void xr_present_set_timing(xr_present *p, const vsync_est *v, const clock_est *c);
/* A slot for the next frame, WRITING; its previous copy is done when it
 * returns (waited here). *stolen: 1 when a complete frame was dropped for it. */
int xr_present_begin_write(xr_present *p, int *stolen);
/* ok 1: the slot's copy is submitted, PENDING; 0: back to FREE. */
void xr_present_end_write(xr_present *p, int slot, int ok);
/* Composites the newest submitted frame now, waiting for its copy, and
 * returns when it is on the panel (session end, the dump, tests). */
void xr_present_flush(xr_present *p);
/* 1 once the compositor can sample the app's images (same device, import
 * offered, not the CPU copy, HMD_XR_SHARE not 0); 0 until it is made. */
int xr_present_share_ok(xr_present *p);
/* 1 while the compositor samples image `image` of swapchain sc_id. */
int xr_present_image_busy(xr_present *p, uint64_t sc_id, uint32_t image);
/* The app wants image `image` of swapchain sc_id back: a PENDING slot
 * naming it is dropped, a BUSY one waited for, up to timeout_ns
 * (xrWaitSwapchainImage's; INT64_MAX none). 0, or -1 when it timed out. */
int xr_present_reclaim(xr_present *p, uint64_t sc_id, uint32_t image, int64_t timeout_ns);
/* The swapchain is going: slots naming it dropped or waited for, its
 * imports freed by the thread. */
void xr_present_forget(xr_present *p, uint64_t sc_id);
/* The compositor's running-start need (composite time + margin), ns. */
int64_t xr_present_need_ns(xr_present *p);
void xr_present_get_stats(xr_present *p, xr_present_stats *out);
/* Ends the thread; the compositor stays for the dump. The CPU figures of the
 * stats are taken here, before its device goes. */
void xr_present_stop(xr_present *p, xr_present_stats *final);
/* The compositor after stop (NULL when none was made). */
xr_comp *xr_present_comp(xr_present *p);
/* Frees it; the compositor's validation message count. */
uint32_t xr_present_destroy(xr_present *p);

/* Swaps B and R of BGRA formats and sRGB-encodes UNORM ones, in place
 * (xr_vulkan.c, which knows the formats). */
void xr_vk_convert_rows(uint8_t *p, size_t pixels, VkFormat f);

/* Draws the slot's quads into its eye rows (sRGB RGBA, eye_w x eye_h):
 * xr_quad.c. Ray-casts each eye pixel inside a quad's projected bounds
 * through the view's fov onto the quad plane, nearest sample, blended as
 * the layer's flags say. */
void xr_present_draw_quads(xr_present_slot *s, uint8_t *const rgba[2], const size_t stride[2],
                           uint32_t eye_w, uint32_t eye_h);

#endif
