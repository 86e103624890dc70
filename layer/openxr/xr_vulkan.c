/*
 * xr_vulkan: XR_KHR_vulkan_enable and _enable2 on the app's VkDevice.
 *
 * Swapchain images are the app's: created on its device, handed out in
 * COLOR_ATTACHMENT_OPTIMAL (DEPTH_STENCIL_ATTACHMENT_OPTIMAL for depth). The
 * runtime uses the app's queue (the binding's queue family and index) only
 * inside calls during which the spec makes the app keep off that queue: the
 * first layout transition in xrCreateSwapchain; in xrEndFrame, the copy of
 * a frame's layers into a frame slot (xr_present.h), or on the shared path
 * the release of its images to VK_QUEUE_FAMILY_EXTERNAL; in
 * xrWaitSwapchainImage the acquire of a shared image back. Queue order
 * makes either see the app's rendering (submitted before
 * xrReleaseSwapchainImage); xrEndFrame does not wait: the slot's fence is
 * waited by xrWaitSwapchainImage on an image that copy read, and by the
 * compositor thread's pick (its status) before it reads the slot.
 * Where the device has VK_KHR_external_memory_fd, swapchain memory is
 * allocated exportable (OPAQUE_FD) and the images get SAMPLED usage, so the
 * compositor's device can import and sample them.
 * Calls go through the Vulkan loader's trampolines (the app's instance and
 * device come from the same loader in this process).
 */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "xr_internal.h"

const int64_t xr_vk_formats[] = {
    VK_FORMAT_R8G8B8A8_SRGB, VK_FORMAT_B8G8R8A8_SRGB, VK_FORMAT_R8G8B8A8_UNORM,
    VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_D32_SFLOAT,  VK_FORMAT_D16_UNORM,
};
const uint32_t xr_vk_format_count = sizeof xr_vk_formats / sizeof xr_vk_formats[0];

static int format_is_depth(VkFormat f)
{
    return f == VK_FORMAT_D32_SFLOAT || f == VK_FORMAT_D16_UNORM;
}

VkPhysicalDevice xr_vk_choose_physical_device(VkInstance inst, char *name, size_t cap)
{
    uint32_t n = 0;
    if (vkEnumeratePhysicalDevices(inst, &n, NULL) != VK_SUCCESS || n == 0) return VK_NULL_HANDLE;
    VkPhysicalDevice *pd = calloc(n, sizeof *pd);
    if (!pd) return VK_NULL_HANDLE;
    if (vkEnumeratePhysicalDevices(inst, &n, pd) < 0) n = 0;
    const char *want = getenv("HMD_VK_DEVICE");
    VkPhysicalDevice pick = n ? pd[0] : VK_NULL_HANDLE;
    int picked_by = 0; /* 2: HMD_VK_DEVICE, 1: lavapipe */
    for (uint32_t i = 0; i < n; i++) {
        VkPhysicalDeviceProperties p;
        vkGetPhysicalDeviceProperties(pd[i], &p);
        if (want && *want && strstr(p.deviceName, want)) {
            pick = pd[i];
            picked_by = 2;
            break;
        }
        if (picked_by < 1 && (p.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU || strstr(p.deviceName, "llvmpipe"))) {
            pick = pd[i];
            picked_by = 1;
        }
    }
    if (pick && name) {
        VkPhysicalDeviceProperties p;
        vkGetPhysicalDeviceProperties(pick, &p);
        snprintf(name, cap, "%s", p.deviceName);
    }
    free(pd);
    return pick;
}

static int memory_type(const xr_session *s, uint32_t bits, VkMemoryPropertyFlags want)
{
    for (uint32_t i = 0; i < s->mem_props.memoryTypeCount; i++)
        if ((bits & (1u << i)) && (s->mem_props.memoryTypes[i].propertyFlags & want) == want) return (int)i;
    return -1;
}

static XrResult vk_fail(const char *what, VkResult r)
{
    fprintf(stderr, "libhmd openxr: %s failed: VkResult %d\n", what, (int)r);
    return r == VK_ERROR_OUT_OF_HOST_MEMORY || r == VK_ERROR_OUT_OF_DEVICE_MEMORY
               ? XR_ERROR_OUT_OF_MEMORY
               : XR_ERROR_RUNTIME_FAILURE;
}

XrResult xr_vk_session_init(xr_session *s, const XrGraphicsBindingVulkanKHR *b)
{
    s->vk_instance = b->instance;
    s->vk_phys = b->physicalDevice;
    s->vk_device = b->device;
    s->queue_family = b->queueFamilyIndex;
    s->queue_index = b->queueIndex;
    uint32_t nq = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(s->vk_phys, &nq, NULL);
    if (s->queue_family >= nq) return XR_ERROR_VALIDATION_FAILURE;
    vkGetPhysicalDeviceMemoryProperties(s->vk_phys, &s->mem_props);
    /* NULL where the app's device has no VK_KHR_external_memory_fd (the
     * xrGetVulkanDeviceExtensionsKHR list, or xrCreateVulkanDeviceKHR's
     * addition, enables it); HMD_XR_SHARE=0 keeps to the read-back. */
    const char *sh = getenv("HMD_XR_SHARE");
    if (!(sh && !strcmp(sh, "0")))
        s->get_memory_fd = (PFN_vkGetMemoryFdKHR)vkGetDeviceProcAddr(s->vk_device, "vkGetMemoryFdKHR");
    vkGetDeviceQueue(s->vk_device, s->queue_family, s->queue_index, &s->queue);
    VkCommandPoolCreateInfo pci = {.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO,
                                   .flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
                                   .queueFamilyIndex = s->queue_family};
    VkResult r = vkCreateCommandPool(s->vk_device, &pci, NULL, &s->pool);
    if (r != VK_SUCCESS) return vk_fail("vkCreateCommandPool", r);
    VkCommandBufferAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
                                      .commandPool = s->pool,
                                      .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
                                      .commandBufferCount = 1};
    if ((r = vkAllocateCommandBuffers(s->vk_device, &ai, &s->cmd)) != VK_SUCCESS)
        return vk_fail("vkAllocateCommandBuffers", r);
    VkFenceCreateInfo fci = {.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    if ((r = vkCreateFence(s->vk_device, &fci, NULL, &s->fence)) != VK_SUCCESS)
        return vk_fail("vkCreateFence", r);
    /* The frame slots' command buffers and fences, for the session's life. */
    for (int i = 0; i < XR_PRESENT_SLOTS; i++) {
        if ((r = vkAllocateCommandBuffers(s->vk_device, &ai, &s->slots[i].cmd)) != VK_SUCCESS)
            return vk_fail("vkAllocateCommandBuffers", r);
        if ((r = vkCreateFence(s->vk_device, &fci, NULL, &s->slots[i].fence)) != VK_SUCCESS)
            return vk_fail("vkCreateFence", r);
    }
    return XR_SUCCESS;
}

static void readback_free(xr_session *s, xr_readback *rb)
{
    if (rb->map) vkUnmapMemory(s->vk_device, rb->mem);
    if (rb->buf) vkDestroyBuffer(s->vk_device, rb->buf, NULL);
    if (rb->mem) vkFreeMemory(s->vk_device, rb->mem, NULL);
    memset(rb, 0, sizeof *rb);
}

void xr_vk_session_fini(xr_session *s)
{
    if (!s->vk_device) return;
    if (s->queue) vkQueueWaitIdle(s->queue);
    for (int i = 0; i < XR_PRESENT_SLOTS; i++) {
        xr_present_slot *sl = &s->slots[i];
        for (int e = 0; e < 2; e++) readback_free(s, &sl->eye[e]);
        for (int q = 0; q < XR_PRESENT_QUADS; q++) readback_free(s, &sl->quad[q].rb);
        if (sl->fence) vkDestroyFence(s->vk_device, sl->fence, NULL);
        sl->fence = VK_NULL_HANDLE;
    }
    if (s->fence) vkDestroyFence(s->vk_device, s->fence, NULL);
    if (s->pool) vkDestroyCommandPool(s->vk_device, s->pool, NULL);
    s->fence = VK_NULL_HANDLE;
    s->pool = VK_NULL_HANDLE;
    s->cmd = VK_NULL_HANDLE;
}

static VkResult submit_wait(xr_session *s)
{
    VkSubmitInfo si = {.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO, .commandBufferCount = 1,
                       .pCommandBuffers = &s->cmd};
    VkResult r = vkQueueSubmit(s->queue, 1, &si, s->fence);
    if (r != VK_SUCCESS) return r;
    r = vkWaitForFences(s->vk_device, 1, &s->fence, VK_TRUE, UINT64_MAX);
    vkResetFences(s->vk_device, 1, &s->fence);
    return r;
}

static VkResult cmd_begin(xr_session *s)
{
    vkResetCommandBuffer(s->cmd, 0);
    VkCommandBufferBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
                                   .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT};
    return vkBeginCommandBuffer(s->cmd, &bi);
}

static VkImageLayout handed_out_layout(const xr_swapchain *sc)
{
    if (sc->depth) return VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
    if (sc->info.usageFlags & XR_SWAPCHAIN_USAGE_COLOR_ATTACHMENT_BIT)
        return VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    return VK_IMAGE_LAYOUT_GENERAL;
}

XrResult xr_vk_swapchain_create(xr_session *s, const XrSwapchainCreateInfo *ci, xr_swapchain *sc)
{
    VkFormat f = (VkFormat)ci->format;
    sc->format = f;
    sc->depth = format_is_depth(f);
    VkImageUsageFlags usage = 0;
    XrSwapchainUsageFlags u = ci->usageFlags;
    if (u & XR_SWAPCHAIN_USAGE_COLOR_ATTACHMENT_BIT) usage |= VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
    if (u & XR_SWAPCHAIN_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT) usage |= VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT;
    if (u & XR_SWAPCHAIN_USAGE_UNORDERED_ACCESS_BIT) usage |= VK_IMAGE_USAGE_STORAGE_BIT;
    if (u & XR_SWAPCHAIN_USAGE_TRANSFER_SRC_BIT) usage |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    if (u & XR_SWAPCHAIN_USAGE_TRANSFER_DST_BIT) usage |= VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    if (u & XR_SWAPCHAIN_USAGE_SAMPLED_BIT) usage |= VK_IMAGE_USAGE_SAMPLED_BIT;
    if (u & XR_SWAPCHAIN_USAGE_INPUT_ATTACHMENT_BIT_MND) usage |= VK_IMAGE_USAGE_INPUT_ATTACHMENT_BIT;
    if (!sc->depth) usage |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT; /* the read-back */
    /* Shared with the compositor when the device can export its memory: it
     * samples the image itself. */
    /* Not a static image: it is never acquired again, so never taken back. */
    int share = s->get_memory_fd && !sc->depth && ci->sampleCount == 1 &&
                !(ci->createFlags & XR_SWAPCHAIN_CREATE_STATIC_IMAGE_BIT);
    if (share) usage |= VK_IMAGE_USAGE_SAMPLED_BIT;
    /* The format is one this runtime lists (xrCreateSwapchain checked), so
     * what the device refuses is the usage: FEATURE_UNSUPPORTED, as the spec
     * says for usage flags a runtime cannot honour (lavapipe has no storage
     * on sRGB formats). */
    if (sc->depth != !!(usage & VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT)) return XR_ERROR_FEATURE_UNSUPPORTED;
    VkImageCreateFlags flags = (u & XR_SWAPCHAIN_USAGE_MUTABLE_FORMAT_BIT) ? VK_IMAGE_CREATE_MUTABLE_FORMAT_BIT : 0;
    VkImageFormatProperties ifp;
    VkResult r = vkGetPhysicalDeviceImageFormatProperties(s->vk_phys, f, VK_IMAGE_TYPE_2D, VK_IMAGE_TILING_OPTIMAL,
                                                          usage, flags, &ifp);
    if (r == VK_ERROR_FORMAT_NOT_SUPPORTED) return XR_ERROR_FEATURE_UNSUPPORTED;
    if (r != VK_SUCCESS) return vk_fail("vkGetPhysicalDeviceImageFormatProperties", r);
    if (ci->width > ifp.maxExtent.width || ci->height > ifp.maxExtent.height ||
        ci->arraySize > ifp.maxArrayLayers || ci->mipCount > ifp.maxMipLevels)
        return XR_ERROR_VALIDATION_FAILURE;
    sc->n_images = (ci->createFlags & XR_SWAPCHAIN_CREATE_STATIC_IMAGE_BIT) ? 1 : XR_SWAPCHAIN_IMAGES;
    sc->vk_usage = usage;
    sc->vk_flags = flags;
    VkExternalMemoryImageCreateInfo emi = {.sType = VK_STRUCTURE_TYPE_EXTERNAL_MEMORY_IMAGE_CREATE_INFO,
                                           .handleTypes = VK_EXTERNAL_MEMORY_HANDLE_TYPE_OPAQUE_FD_BIT};
    VkExportMemoryAllocateInfo ema = {.sType = VK_STRUCTURE_TYPE_EXPORT_MEMORY_ALLOCATE_INFO,
                                      .handleTypes = VK_EXTERNAL_MEMORY_HANDLE_TYPE_OPAQUE_FD_BIT};
    for (uint32_t i = 0; i < XR_SWAPCHAIN_IMAGES; i++) sc->fd[i] = -1;
    for (uint32_t i = 0; i < sc->n_images; i++) {
        VkImageCreateInfo ii = {.sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO,
                                .pNext = share ? &emi : NULL,
                                .flags = flags,
                                .imageType = VK_IMAGE_TYPE_2D,
                                .format = f,
                                .extent = {ci->width, ci->height, 1},
                                .mipLevels = ci->mipCount,
                                .arrayLayers = ci->arraySize,
                                .samples = (VkSampleCountFlagBits)ci->sampleCount,
                                .tiling = VK_IMAGE_TILING_OPTIMAL,
                                .usage = usage,
                                .sharingMode = VK_SHARING_MODE_EXCLUSIVE,
                                .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED};
        if ((r = vkCreateImage(s->vk_device, &ii, NULL, &sc->images[i])) != VK_SUCCESS)
            return vk_fail("vkCreateImage", r);
        VkMemoryRequirements mr;
        vkGetImageMemoryRequirements(s->vk_device, sc->images[i], &mr);
        int mt = memory_type(s, mr.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
        if (mt < 0) mt = memory_type(s, mr.memoryTypeBits, 0);
        VkMemoryAllocateInfo mai = {.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
                                    .pNext = share ? &ema : NULL,
                                    .allocationSize = mr.size,
                                    .memoryTypeIndex = (uint32_t)mt};
        if ((r = vkAllocateMemory(s->vk_device, &mai, NULL, &sc->memory[i])) != VK_SUCCESS)
            return vk_fail("vkAllocateMemory", r);
        if ((r = vkBindImageMemory(s->vk_device, sc->images[i], sc->memory[i], 0)) != VK_SUCCESS)
            return vk_fail("vkBindImageMemory", r);
        sc->mem_size[i] = mr.size;
        if (share) {
            VkMemoryGetFdInfoKHR gi = {.sType = VK_STRUCTURE_TYPE_MEMORY_GET_FD_INFO_KHR, .memory = sc->memory[i],
                                       .handleType = VK_EXTERNAL_MEMORY_HANDLE_TYPE_OPAQUE_FD_BIT};
            if (s->get_memory_fd(s->vk_device, &gi, &sc->fd[i]) != VK_SUCCESS) sc->fd[i] = -1;
        }
        if (share) {
            VkCommandBufferAllocateInfo cai = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
                                               .commandPool = s->pool, .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
                                               .commandBufferCount = 1};
            VkFenceCreateInfo fci = {.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
            if ((r = vkAllocateCommandBuffers(s->vk_device, &cai, &sc->acq_cmd[i])) != VK_SUCCESS ||
                (r = vkCreateFence(s->vk_device, &fci, NULL, &sc->acq_fence[i])) != VK_SUCCESS)
                return vk_fail("the swapchain's command buffers", r);
        }
    }
    /* Hand them out in the layout the extension promises. */
    if ((r = cmd_begin(s)) != VK_SUCCESS) return vk_fail("vkBeginCommandBuffer", r);
    VkImageLayout layout = handed_out_layout(sc);
    for (uint32_t i = 0; i < sc->n_images; i++) {
        VkImageMemoryBarrier b = {
            .sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
            .dstAccessMask = sc->depth ? VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT
                                       : VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
            .oldLayout = VK_IMAGE_LAYOUT_UNDEFINED,
            .newLayout = layout,
            .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
            .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
            .image = sc->images[i],
            .subresourceRange = {sc->depth ? VK_IMAGE_ASPECT_DEPTH_BIT : VK_IMAGE_ASPECT_COLOR_BIT, 0,
                                 VK_REMAINING_MIP_LEVELS, 0, VK_REMAINING_ARRAY_LAYERS}};
        vkCmdPipelineBarrier(s->cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 0,
                             NULL, 0, NULL, 1, &b);
    }
    if ((r = vkEndCommandBuffer(s->cmd)) != VK_SUCCESS) return vk_fail("vkEndCommandBuffer", r);
    if ((r = submit_wait(s)) != VK_SUCCESS) return vk_fail("vkQueueSubmit (swapchain layout)", r);
    return XR_SUCCESS;
}

void xr_vk_swapchain_destroy(xr_session *s, xr_swapchain *sc)
{
    if (!s->vk_device) return;
    vkQueueWaitIdle(s->queue);
    for (uint32_t i = 0; i < sc->n_images; i++) {
        if (sc->fd[i] >= 0) close(sc->fd[i]);
        sc->fd[i] = -1;
        if (sc->acq_cmd[i]) vkFreeCommandBuffers(s->vk_device, s->pool, 1, &sc->acq_cmd[i]);
        if (sc->acq_fence[i]) vkDestroyFence(s->vk_device, sc->acq_fence[i], NULL);
        sc->acq_cmd[i] = VK_NULL_HANDLE;
        sc->acq_fence[i] = VK_NULL_HANDLE;
        if (sc->images[i]) vkDestroyImage(s->vk_device, sc->images[i], NULL);
        if (sc->memory[i]) vkFreeMemory(s->vk_device, sc->memory[i], NULL);
        sc->images[i] = VK_NULL_HANDLE;
        sc->memory[i] = VK_NULL_HANDLE;
    }
}

/* Grows rb to hold size bytes; kept for the session (no allocation per frame). */
static VkResult readback_ensure(xr_session *s, xr_readback *rb, VkDeviceSize size)
{
    if (rb->buf && rb->size >= size) return VK_SUCCESS;
    readback_free(s, rb);
    VkBufferCreateInfo bi = {.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO, .size = size,
                             .usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                             .sharingMode = VK_SHARING_MODE_EXCLUSIVE};
    VkResult r = vkCreateBuffer(s->vk_device, &bi, NULL, &rb->buf);
    if (r != VK_SUCCESS) return r;
    VkMemoryRequirements mr;
    vkGetBufferMemoryRequirements(s->vk_device, rb->buf, &mr);
    int mt = memory_type(s, mr.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                                   VK_MEMORY_PROPERTY_HOST_COHERENT_BIT |
                                                   VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
    rb->coherent = 1;
    if (mt < 0) mt = memory_type(s, mr.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    if (mt < 0) {
        mt = memory_type(s, mr.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT);
        rb->coherent = 0;
    }
    if (mt < 0) return VK_ERROR_FEATURE_NOT_PRESENT;
    VkMemoryAllocateInfo mai = {.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
                                .allocationSize = mr.size, .memoryTypeIndex = (uint32_t)mt};
    if ((r = vkAllocateMemory(s->vk_device, &mai, NULL, &rb->mem)) != VK_SUCCESS) return r;
    if ((r = vkBindBufferMemory(s->vk_device, rb->buf, rb->mem, 0)) != VK_SUCCESS) return r;
    if ((r = vkMapMemory(s->vk_device, rb->mem, 0, VK_WHOLE_SIZE, 0, &rb->map)) != VK_SUCCESS) return r;
    rb->size = size;
    return VK_SUCCESS;
}

/* Linear -> sRGB for UNORM swapchains (their values are linear light); the
 * table is made once per process, whichever thread asks first. */
static uint8_t srgb_lut[256];
static pthread_once_t srgb_once = PTHREAD_ONCE_INIT;
static void srgb_lut_init(void)
{
    for (int i = 0; i < 256; i++) {
        double l = i / 255.0;
        double v = l <= 0.0031308 ? 12.92 * l : 1.055 * pow(l, 1 / 2.4) - 0.055;
        srgb_lut[i] = (uint8_t)(v * 255.0 + 0.5);
    }
}

void xr_vk_convert_rows(uint8_t *p, size_t pixels, VkFormat f)
{
    int bgra = f == VK_FORMAT_B8G8R8A8_SRGB || f == VK_FORMAT_B8G8R8A8_UNORM;
    int unorm = f == VK_FORMAT_R8G8B8A8_UNORM || f == VK_FORMAT_B8G8R8A8_UNORM;
    if (!bgra && !unorm) return;
    if (unorm) pthread_once(&srgb_once, srgb_lut_init);
    for (size_t i = 0; i < pixels; i++, p += 4) {
        if (bgra) {
            uint8_t t = p[0];
            p[0] = p[2];
            p[2] = t;
        }
        if (unorm) {
            p[0] = srgb_lut[p[0]];
            p[1] = srgb_lut[p[1]];
            p[2] = srgb_lut[p[2]];
        }
    }
}

/* Records the copy of one view's sub-image into rb: to TRANSFER_SRC, copy,
 * back to the layout the app was handed. */
static void record_copy(xr_session *s, VkCommandBuffer cmd, const xr_vk_view *v, VkBuffer dst)
{
    VkImage img = v->sc->images[v->image];
    VkImageLayout lay = handed_out_layout(v->sc);
    VkImageSubresourceRange range = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, v->layer, 1};
    VkImageMemoryBarrier to = {.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
                               .srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                                                VK_ACCESS_TRANSFER_WRITE_BIT,
                               .dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT,
                               .oldLayout = lay,
                               .newLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                               .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                               .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                               .image = img,
                               .subresourceRange = range};
    (void)s;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, NULL, 0,
                         NULL, 1, &to);
    VkBufferImageCopy bc = {.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, v->layer, 1},
                            .imageOffset = {v->rect.offset.x, v->rect.offset.y, 0},
                            .imageExtent = {(uint32_t)v->rect.extent.width, (uint32_t)v->rect.extent.height, 1}};
    vkCmdCopyImageToBuffer(cmd, img, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, dst, 1, &bc);
    VkImageMemoryBarrier back = to;
    back.srcAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
    back.dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_COLOR_ATTACHMENT_READ_BIT;
    back.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
    back.newLayout = lay;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 0, NULL, 0,
                         NULL, 1, &back);
}

static VkDeviceSize view_bytes(const xr_vk_view *v)
{
    return (VkDeviceSize)v->rect.extent.width * (VkDeviceSize)v->rect.extent.height * 4;
}

XrResult xr_vk_submit_slot(xr_session *s, xr_present_slot *sl, const xr_vk_view eyes[2], const xr_vk_view *quads,
                           uint32_t n_quads)
{
    VkResult r;
    if (n_quads > XR_PRESENT_QUADS) n_quads = XR_PRESENT_QUADS;
    for (int e = 0; e < 2; e++)
        if ((r = readback_ensure(s, &sl->eye[e], view_bytes(&eyes[e]))) != VK_SUCCESS)
            return vk_fail("frame slot buffer", r);
    for (uint32_t q = 0; q < n_quads; q++)
        if ((r = readback_ensure(s, &sl->quad[q].rb, view_bytes(&quads[q]))) != VK_SUCCESS)
            return vk_fail("frame slot buffer", r);
    vkResetCommandBuffer(sl->cmd, 0);
    VkCommandBufferBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
                                   .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT};
    if ((r = vkBeginCommandBuffer(sl->cmd, &bi)) != VK_SUCCESS) return vk_fail("vkBeginCommandBuffer", r);
    for (int e = 0; e < 2; e++) {
        record_copy(s, sl->cmd, &eyes[e], sl->eye[e].buf);
        sl->format[e] = eyes[e].sc->format;
    }
    sl->w = (uint32_t)eyes[0].rect.extent.width;
    sl->h = (uint32_t)eyes[0].rect.extent.height;
    for (uint32_t q = 0; q < n_quads; q++) {
        record_copy(s, sl->cmd, &quads[q], sl->quad[q].rb.buf);
        sl->quad[q].w = (uint32_t)quads[q].rect.extent.width;
        sl->quad[q].h = (uint32_t)quads[q].rect.extent.height;
        sl->quad[q].format = quads[q].sc->format;
    }
    sl->n_quads = n_quads;
    VkMemoryBarrier host = {.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER, .srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT,
                            .dstAccessMask = VK_ACCESS_HOST_READ_BIT};
    vkCmdPipelineBarrier(sl->cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &host, 0, NULL,
                         0, NULL);
    if ((r = vkEndCommandBuffer(sl->cmd)) != VK_SUCCESS) return vk_fail("vkEndCommandBuffer", r);
    VkSubmitInfo si = {.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO, .commandBufferCount = 1, .pCommandBuffers = &sl->cmd};
    if ((r = vkQueueSubmit(s->queue, 1, &si, sl->fence)) != VK_SUCCESS) return vk_fail("vkQueueSubmit (frame copy)", r);
    sl->submitted = 1;
    return XR_SUCCESS;
}

XrResult xr_vk_wait_image_read(xr_session *s, const xr_swapchain *sc, uint32_t image, XrDuration timeout_ns)
{
    int k = sc->read_slot[image];
    if (!sc->read_gen[image] || k < 0 || k >= XR_PRESENT_SLOTS) return XR_SUCCESS;
    const xr_present_slot *sl = &s->slots[k];
    /* A newer write of the slot waited for this copy before it reused it. */
    if (sl->gen != sc->read_gen[image] || !sl->submitted) return XR_SUCCESS;
    uint64_t t = timeout_ns < 0 ? 0 : (uint64_t)timeout_ns;
    VkResult r = vkWaitForFences(s->vk_device, 1, &sl->fence, VK_TRUE, t);
    if (r == VK_TIMEOUT) return XR_TIMEOUT_EXPIRED;
    return r == VK_SUCCESS ? XR_SUCCESS : vk_fail("vkWaitForFences (swapchain image)", r);
}

/* ---- the shared path ---- */

int xr_vk_can_share(const xr_session *s, const xr_vk_view eyes[2])
{
    if (!s->get_memory_fd) return 0;
    for (int e = 0; e < 2; e++)
        if (eyes[e].sc->fd[eyes[e].image] < 0 || eyes[e].layer != 0) return 0;
    return 1;
}

/* The barrier that hands an image to the compositor (release = 1) or
 * takes it back: a queue-family transfer with VK_QUEUE_FAMILY_EXTERNAL,
 * the app's layout on this side, SHADER_READ_ONLY_OPTIMAL on the other. */
static void external_barrier(const xr_session *s, VkCommandBuffer cmd, const xr_swapchain *sc, uint32_t image,
                             int release)
{
    VkImageLayout app = handed_out_layout(sc);
    VkImageMemoryBarrier b = {.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
                              .srcAccessMask = release ? VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT : 0,
                              .dstAccessMask = release ? 0 : VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT |
                                                                 VK_ACCESS_COLOR_ATTACHMENT_READ_BIT,
                              .oldLayout = release ? app : VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                              .newLayout = release ? VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL : app,
                              .srcQueueFamilyIndex = release ? s->queue_family : VK_QUEUE_FAMILY_EXTERNAL,
                              .dstQueueFamilyIndex = release ? VK_QUEUE_FAMILY_EXTERNAL : s->queue_family,
                              .image = sc->images[image],
                              .subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, VK_REMAINING_MIP_LEVELS, 0,
                                                   VK_REMAINING_ARRAY_LAYERS}};
    vkCmdPipelineBarrier(cmd, release ? VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT : VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT,
                         release ? VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT : VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT, 0,
                         0, NULL, 0, NULL, 1, &b);
}

XrResult xr_vk_submit_shared(xr_session *s, xr_present_slot *sl, const xr_vk_view eyes[2])
{
    VkResult r;
    vkResetCommandBuffer(sl->cmd, 0);
    VkCommandBufferBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
                                   .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT};
    if ((r = vkBeginCommandBuffer(sl->cmd, &bi)) != VK_SUCCESS) return vk_fail("vkBeginCommandBuffer", r);
    for (int e = 0; e < 2; e++) {
        const xr_swapchain *sc = eyes[e].sc;
        uint32_t im = eyes[e].image;
        if (e == 0 || sc != eyes[0].sc || im != eyes[0].image) external_barrier(s, sl->cmd, sc, im, 1);
        sl->sc_id[e] = sc->handle;
        sl->image[e] = im;
        sl->rect[e][0] = (uint32_t)eyes[e].rect.offset.x;
        sl->rect[e][1] = (uint32_t)eyes[e].rect.offset.y;
        sl->rect[e][2] = (uint32_t)eyes[e].rect.extent.width;
        sl->rect[e][3] = (uint32_t)eyes[e].rect.extent.height;
        sl->imp[e] = (xr_comp_import_info){.fd = sc->fd[im], .size = sc->mem_size[im], .format = sc->format,
                                           .width = sc->info.width, .height = sc->info.height,
                                           .mip_levels = sc->info.mipCount, .array_layers = sc->info.arraySize,
                                           .usage = sc->vk_usage, .flags = sc->vk_flags};
        sl->format[e] = sc->format;
    }
    sl->w = sl->rect[0][2];
    sl->h = sl->rect[0][3];
    sl->n_quads = 0;
    sl->shared = 1;
    if ((r = vkEndCommandBuffer(sl->cmd)) != VK_SUCCESS) return vk_fail("vkEndCommandBuffer", r);
    VkSubmitInfo si = {.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO, .commandBufferCount = 1, .pCommandBuffers = &sl->cmd};
    if ((r = vkQueueSubmit(s->queue, 1, &si, sl->fence)) != VK_SUCCESS)
        return vk_fail("vkQueueSubmit (to the compositor)", r);
    sl->submitted = 1;
    return XR_SUCCESS;
}

XrResult xr_vk_reacquire(xr_session *s, xr_swapchain *sc, uint32_t image)
{
    VkResult r;
    if (sc->acq_pending[image]) {
        /* Its previous take-back: long done (a frame per image ago). */
        vkWaitForFences(s->vk_device, 1, &sc->acq_fence[image], VK_TRUE, UINT64_MAX);
        vkResetFences(s->vk_device, 1, &sc->acq_fence[image]);
        sc->acq_pending[image] = 0;
    }
    VkCommandBuffer cmd = sc->acq_cmd[image];
    vkResetCommandBuffer(cmd, 0);
    VkCommandBufferBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
                                   .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT};
    if ((r = vkBeginCommandBuffer(cmd, &bi)) != VK_SUCCESS) return vk_fail("vkBeginCommandBuffer", r);
    external_barrier(s, cmd, sc, image, 0);
    if ((r = vkEndCommandBuffer(cmd)) != VK_SUCCESS) return vk_fail("vkEndCommandBuffer", r);
    VkSubmitInfo si = {.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO, .commandBufferCount = 1, .pCommandBuffers = &cmd};
    if ((r = vkQueueSubmit(s->queue, 1, &si, sc->acq_fence[image])) != VK_SUCCESS)
        return vk_fail("vkQueueSubmit (from the compositor)", r);
    sc->acq_pending[image] = 1;
    return XR_SUCCESS;
}

/* What the shared path needs enabled, as names (for a create info) and as
 * the space-separated list the xrGetVulkan*ExtensionsKHR calls return. */
static const char *const inst_exts[] = {"VK_KHR_external_memory_capabilities",
                                        "VK_KHR_get_physical_device_properties2"};
static const char *const dev_exts[] = {"VK_KHR_external_memory", "VK_KHR_external_memory_fd"};
const char xr_vk_instance_exts[] = "VK_KHR_external_memory_capabilities VK_KHR_get_physical_device_properties2";
const char xr_vk_device_exts[] = "VK_KHR_external_memory VK_KHR_external_memory_fd";

/* have + the names of add it lacks, in a new array (NULL: out of memory). */
static const char **with_exts(const char *const *have, uint32_t n, const char *const add[2], uint32_t *out_n)
{
    const char **v = calloc(n + 2, sizeof *v);
    if (!v) return NULL;
    if (n) memcpy(v, have, n * sizeof *v);
    for (int k = 0; k < 2; k++) {
        int dup = 0;
        for (uint32_t i = 0; i < n; i++) dup |= !strcmp(v[i], add[k]);
        if (!dup) v[n++] = add[k];
    }
    *out_n = n;
    return v;
}

VkResult xr_vk_create_instance(PFN_vkGetInstanceProcAddr gipa, const VkInstanceCreateInfo *ci,
                               const VkAllocationCallbacks *alloc, VkInstance *out)
{
    PFN_vkCreateInstance create = (PFN_vkCreateInstance)gipa(VK_NULL_HANDLE, "vkCreateInstance");
    if (!create) return VK_ERROR_INITIALIZATION_FAILED;
    uint32_t n;
    const char **names = with_exts(ci->ppEnabledExtensionNames, ci->enabledExtensionCount, inst_exts, &n);
    if (names) {
        VkInstanceCreateInfo c2 = *ci;
        c2.enabledExtensionCount = n;
        c2.ppEnabledExtensionNames = names;
        VkResult r = create(&c2, alloc, out);
        free(names);
        if (r == VK_SUCCESS) return r;
    }
    return create(ci, alloc, out); /* without them: the read-back path */
}

VkResult xr_vk_create_device(PFN_vkGetInstanceProcAddr gipa, VkPhysicalDevice phys, const VkDeviceCreateInfo *ci,
                             const VkAllocationCallbacks *alloc, VkDevice *out, int *shared)
{
    *shared = 0;
    /* vkCreateDevice is resolved on the instance of the physical device; the
     * loader's trampoline dispatches from the physical device itself. */
    PFN_vkCreateDevice create = (PFN_vkCreateDevice)gipa(VK_NULL_HANDLE, "vkCreateDevice");
    if (!create) create = vkCreateDevice;
    uint32_t ne = 0, have = 0;
    vkEnumerateDeviceExtensionProperties(phys, NULL, &ne, NULL);
    VkExtensionProperties *ep = calloc(ne ? ne : 1, sizeof *ep);
    if (ep && vkEnumerateDeviceExtensionProperties(phys, NULL, &ne, ep) >= 0)
        for (uint32_t i = 0; i < ne; i++)
            for (int k = 0; k < 2; k++) have += !strcmp(ep[i].extensionName, dev_exts[k]);
    free(ep);
    uint32_t n;
    const char **names = have == 2 ? with_exts(ci->ppEnabledExtensionNames, ci->enabledExtensionCount, dev_exts, &n)
                                   : NULL;
    if (names) {
        VkDeviceCreateInfo c2 = *ci;
        c2.enabledExtensionCount = n;
        c2.ppEnabledExtensionNames = names;
        VkResult r = create(phys, &c2, alloc, out);
        free(names);
        if (r == VK_SUCCESS) {
            *shared = 1;
            return r;
        }
    }
    return create(phys, ci, alloc, out);
}
