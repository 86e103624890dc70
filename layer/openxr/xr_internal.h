/*
 * The runtime's objects. Every handle the app sees is an xr_handle (table in
 * xr_runtime.c); every entry point takes the one runtime lock (XR_GUARD) for
 * its whole body, except xrWaitFrame, which drops it while it sleeps.
 */
#ifndef HMD_XR_INTERNAL_H
#define HMD_XR_INTERNAL_H

#include <pthread.h>
#include <stdint.h>
#include <time.h>

#include <vulkan/vulkan.h>
#define XR_USE_GRAPHICS_API_VULKAN 1
#define XR_USE_TIMESPEC 1
#include <openxr/openxr.h>
#include <openxr/openxr_platform.h>

#include "timing/pacer.h"
#include "xr_compositor.h"
#include "xr_device.h"
#include "xr_handle.h"
#include "xr_world.h"
#include "xr_present.h"
#include "xr_state.h"

#define XR_HMD_SYSTEM_ID ((XrSystemId)1)
#define XR_EVENTS_MAX 64
#define XR_SWAPCHAIN_IMAGES 3
#define XR_NAME_MAX 64

typedef struct xr_session xr_session;
typedef struct xr_action_set xr_action_set;

typedef struct xr_instance {
    uint64_t handle;
    char app_name[XR_MAX_APPLICATION_NAME_SIZE];
    XrVersion api_version;
    int ext_vulkan, ext_vulkan2, ext_visibility_mask, ext_timespec;
    XrEventDataBuffer events[XR_EVENTS_MAX];
    uint32_t ev_head, ev_count;
    int headset_open;
    xr_headset hs;
    int graphics_requirements_queried;
    VkDevice ext_mem_device; /* made by xrCreateVulkanDeviceKHR with VK_KHR_external_memory_fd */
    char **paths;            /* XrPath p is paths[p - 1] */
    uint32_t n_paths, cap_paths;
    xr_session *session;     /* at most one at a time */
    xr_action_set *action_sets;
} xr_instance;

typedef struct xr_space {
    uint64_t handle;
    xr_session *session;
    int kind;                /* XrReferenceSpaceType, or 0 for an action space */
    XrPosef offset;          /* pose in its reference space */
    struct xr_space *next;
} xr_space;

typedef struct xr_swapchain {
    uint64_t handle;
    xr_session *session;
    XrSwapchainCreateInfo info;
    VkFormat format;
    int depth;
    uint32_t n_images;
    VkImage images[XR_SWAPCHAIN_IMAGES];
    VkDeviceMemory memory[XR_SWAPCHAIN_IMAGES];
    uint32_t acquired[XR_SWAPCHAIN_IMAGES]; /* FIFO of acquired, unreleased indices */
    uint32_t n_acquired;
    int waited;              /* the oldest acquired image was waited on */
    uint32_t next;           /* index the next acquire returns */
    int last_released;       /* -1: none yet */
    uint64_t acquires;
    /* Which frame slot's copy last read each image, and that write's gen
     * (0: none): xrWaitSwapchainImage waits for that copy. */
    int read_slot[XR_SWAPCHAIN_IMAGES];
    uint64_t read_gen[XR_SWAPCHAIN_IMAGES];
    /* Shared with the compositor (VK_KHR_external_memory_fd): the memory's
     * fd (-1: not exportable), and whether the image is with the compositor
     * (released to VK_QUEUE_FAMILY_EXTERNAL) until xrWaitSwapchainImage. */
    int fd[XR_SWAPCHAIN_IMAGES];
    VkDeviceSize mem_size[XR_SWAPCHAIN_IMAGES];
    VkImageUsageFlags vk_usage;
    VkImageCreateFlags vk_flags;
    int shared_out[XR_SWAPCHAIN_IMAGES];
    VkCommandBuffer acq_cmd[XR_SWAPCHAIN_IMAGES]; /* the acquire back from the compositor */
    VkFence acq_fence[XR_SWAPCHAIN_IMAGES];
    int acq_pending[XR_SWAPCHAIN_IMAGES];
    struct xr_swapchain *next_sc;
} xr_swapchain;

struct xr_session {
    uint64_t handle;
    xr_instance *inst;
    xr_sm sm;
    XrViewConfigurationType view_config;
    /* The app's Vulkan objects (XrGraphicsBindingVulkanKHR). */
    VkInstance vk_instance;
    VkPhysicalDevice vk_phys;
    VkDevice vk_device;
    uint32_t queue_family, queue_index;
    VkQueue queue;
    VkCommandPool pool;
    VkCommandBuffer cmd;
    VkFence fence;
    VkPhysicalDeviceMemoryProperties mem_props;
    PFN_vkGetMemoryFdKHR get_memory_fd; /* NULL: the app's device cannot share (read-back only) */
    xr_present_slot slots[XR_PRESENT_SLOTS]; /* frames on their way to the compositor thread */
    xr_world world;         /* LOCAL and STAGE against the device's world (xr_world.h) */
    /* Frame loop. */
    pacer pacer;
    uint32_t frames_waited_unbegun; /* xrWaitFrame calls not yet matched by xrBeginFrame */
    int frame_begun;
    int64_t last_woke_ns, last_display_ns, period_ns;
    int64_t woke_ns[4];     /* xrWaitFrame returns not yet begun, oldest first (pipelined frames) */
    int64_t frame_woke_ns;  /* the wake of the frame begun last */
    int64_t app_reports[4][2]; /* xrEndFrame's (cpu, gpu) for the pacer, until the next xrWaitFrame */
    uint32_t n_app_reports;
    /* Compositor thread (xr_present.h), started with the first frame. */
    xr_present *present;
    int present_failed;
    int comp_validation;
    uint32_t comp_validation_messages;
    int32_t *end_us;        /* xrEndFrame call durations, for p50/p99 */
    uint32_t n_end_us, cap_end_us;
    /* Stats for the exit line and HMD_XR_STATS. */
    uint64_t frames_waited, frames_begun, frames_ended, frames_discarded, frames_empty;
    int64_t first_end_ns, last_end_ns, copy_ns_total; /* copy: xrEndFrame's hand-over to the thread */
    int64_t cpu_ns_total;   /* runtime CPU time inside the frame calls */
    uint64_t pacer_resets, pacer_fallbacks; /* see hxr_WaitFrame */
    int64_t ahead_ns_total; /* predictedDisplayTime - return of xrWaitFrame, summed */
    int32_t *frame_us;      /* xrEndFrame to xrEndFrame intervals, for p50/p99 */
    uint32_t n_frame_us, cap_frame_us;
    uint64_t exit_after_frames; /* HMD_XR_EXIT_AFTER_FRAMES: the runtime asks the app to exit */
    int actions_attached;
    xr_space *spaces;
    xr_swapchain *swapchains;
};

typedef struct xr_action {
    uint64_t handle;
    xr_action_set *set;
    char name[XR_MAX_ACTION_NAME_SIZE];
    char localized[XR_MAX_LOCALIZED_ACTION_NAME_SIZE];
    XrActionType type;
    uint32_t n_subaction;
    XrPath subaction[8];
    struct xr_action *next;
} xr_action;

struct xr_action_set {
    uint64_t handle;
    xr_instance *inst;
    char name[XR_MAX_ACTION_SET_NAME_SIZE];
    char localized[XR_MAX_LOCALIZED_ACTION_SET_NAME_SIZE];
    uint32_t priority;
    int attached;
    xr_action *actions;
    struct xr_action_set *next;
};

/* The lock and the handle table (xr_runtime.c). */
extern pthread_mutex_t xr_lock;
/* Signalled (with xr_lock) when a frame is begun or a session stops: a
 * second xrWaitFrame waits on it for the previous frame's xrBeginFrame. */
extern pthread_cond_t xr_frame_cv;
extern xr_handle_table xr_handles;
static inline void xr_unlock_cleanup(int *locked)
{
    if (*locked) pthread_mutex_unlock(&xr_lock);
}
#define XR_GUARD                                                                       \
    __attribute__((cleanup(xr_unlock_cleanup))) int xr_guard_locked_ =                 \
        (pthread_mutex_lock(&xr_lock), 1)

static inline void *xr_get(uint64_t h, xr_handle_type t)
{
    return xr_handle_get(&xr_handles, h, t);
}
#define XR_H(x) ((uint64_t)(uintptr_t)(x))

/* Events (xr_runtime.c). */
void xr_push_event(xr_instance *inst, const void *event, size_t size);
/* Moves the session's queued state changes into the event queue. */
void xr_session_flush_states(xr_session *s);
/* The headset, opened on first use; NULL with *err when it cannot be. */
xr_headset *xr_instance_headset(xr_instance *inst, XrResult *err);

/* Vulkan (xr_vulkan.c). */
XrResult xr_vk_session_init(xr_session *s, const XrGraphicsBindingVulkanKHR *b);
void xr_vk_session_fini(xr_session *s);
VkPhysicalDevice xr_vk_choose_physical_device(VkInstance inst, char *name, size_t cap);
XrResult xr_vk_swapchain_create(xr_session *s, const XrSwapchainCreateInfo *ci, xr_swapchain *sc);
void xr_vk_swapchain_destroy(xr_session *s, xr_swapchain *sc);
/* One sub-image of a layer: which image, array layer and rect. */
typedef struct xr_vk_view {
    const xr_swapchain *sc;
    uint32_t image, layer;
    XrRect2Di rect;
} xr_vk_view;
/* Records and submits, on the app's queue, the copy of both eyes (rects of
 * equal size) and n_quads quad sub-images into the slot's buffers, with the
 * slot's fence; does not wait. */
XrResult xr_vk_submit_slot(xr_session *s, xr_present_slot *slot, const xr_vk_view eyes[2],
                           const xr_vk_view *quads, uint32_t n_quads);
/* Waits (up to timeout) for the copy that last read image of sc. */
XrResult xr_vk_wait_image_read(xr_session *s, const xr_swapchain *sc, uint32_t image, XrDuration timeout_ns);
/* The shared path: releases both eyes' images to VK_QUEUE_FAMILY_EXTERNAL
 * (in SHADER_READ_ONLY_OPTIMAL) with the slot's fence; the slot names them. */
XrResult xr_vk_submit_shared(xr_session *s, xr_present_slot *slot, const xr_vk_view eyes[2]);
/* Takes an image back from the compositor (acquire from EXTERNAL into the
 * layout the app was handed) on the app's queue; no wait. */
XrResult xr_vk_reacquire(xr_session *s, xr_swapchain *sc, uint32_t image);
/* 1 when both views can go to the compositor without a copy. */
int xr_vk_can_share(const xr_session *s, const xr_vk_view eyes[2]);
/* The extensions the shared path needs (space-separated, for the
 * xrGetVulkan*ExtensionsKHR calls), and the same appended to an app's
 * create info by xrCreateVulkanInstanceKHR / DeviceKHR. */
extern const char xr_vk_instance_exts[], xr_vk_device_exts[];
VkResult xr_vk_create_instance(PFN_vkGetInstanceProcAddr gipa, const VkInstanceCreateInfo *ci,
                               const VkAllocationCallbacks *alloc, VkInstance *out);
VkResult xr_vk_create_device(PFN_vkGetInstanceProcAddr gipa, VkPhysicalDevice phys, const VkDeviceCreateInfo *ci,
                             const VkAllocationCallbacks *alloc, VkDevice *out, int *shared);
extern const int64_t xr_vk_formats[];
extern const uint32_t xr_vk_format_count;

#endif
