/*
 * compositor_vk: the Vulkan side of the compositor (compositor.h).
 *
 * One instance, one device, one graphics queue, one command buffer and one
 * fence: every operation records, submits and waits. That keeps the timing
 * honest (nothing else on the queue) and the object list short enough that
 * compositor_destroy can free it in reverse and validation's object tracker
 * can confirm nothing is left.
 *
 * The debug messenger is both chained into VkInstanceCreateInfo (so it also
 * sees vkCreateInstance / vkDestroyInstance) and created as an object (for
 * everything between, including the leak reports at vkDestroyDevice).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <vulkan/vulkan.h>

#include "compositor.h"
#include "compositor_internal.h"

typedef struct cimage {
    VkImage image;
    VkDeviceMemory mem;
    VkImageView view;
} cimage;

typedef struct cbuffer {
    VkBuffer buf;
    VkDeviceMemory mem;
    void *map;
    VkDeviceSize size;
} cbuffer;

/* Per-eye push constants, shaders/compositor_common.glsl (128 bytes). */
typedef struct eye_push {
    float rect[4];
    float c_rg[4];
    float c_b_grow[4];
    float k_r[4], k_g[4], k_b[4];
    float misc[4];
    float eye_px[4];
} eye_push;

/* shaders/pattern.frag */
typedef struct pattern_push {
    float geom[4];
    float m_rg[4];
    float m_b_rad[4];
    float grid[4];
} pattern_push;

enum { TS_START, TS_FIRST_DRAW, TS_LAST_DRAW, TS_END, TS_COUNT };

struct compositor {
    compositor_create_info info;
    char err[512];
    char device_name[VK_MAX_PHYSICAL_DEVICE_NAME_SIZE];
    VkPhysicalDeviceType device_type;
    uint32_t messages;

    VkInstance instance;
    VkDebugUtilsMessengerEXT messenger;
    PFN_vkCreateDebugUtilsMessengerEXT create_messenger;
    PFN_vkDestroyDebugUtilsMessengerEXT destroy_messenger;
    VkPhysicalDevice phys;
    VkPhysicalDeviceMemoryProperties memprops;
    double ts_period_ns;
    uint32_t ts_bits;
    VkDevice dev;
    VkQueue queue;
    uint32_t qfam;
    VkCommandPool pool;
    VkCommandBuffer cmd;
    VkFence fence;
    int cmd_pending;           /* cmd submitted, its fence not yet seen signalled */
    uint64_t fence_timeout_ns; /* each fence wait; compositor_debug_set_fence_timeout */
    VkQueryPool ts_pool;
    VkQueryPool occ_pool;

    VkFormat stencil_format;
    uint32_t n_images;         /* 2 separate, 1 side by side */
    uint32_t img_w, img_h;     /* each eye image */
    uint32_t rect[2][4];       /* per eye, pixels of its image */
    cimage eye_img[2];
    cimage eye_stencil[2];
    VkFramebuffer eye_fb[2];
    VkRenderPass eye_pass;

    cimage panel;
    cimage copy_dst;
    VkFramebuffer panel_fb;
    VkRenderPass panel_pass;
    cbuffer readback;
    cbuffer staging[2];        /* compositor_upload_eye's, made on first use, kept */

    VkSampler sampler;
    VkDescriptorSetLayout dsl;
    VkDescriptorPool dpool;
    VkDescriptorSet set[2];
    VkPipelineLayout panel_layout;
    VkPipelineLayout pattern_layout;
    VkPipeline mesh_pipe, ref_pipe, pattern_pipe, hidden_pipe;
    /* The per-pixel pass reading only the first N channels, N = 0, 1 (the
     * bench's cost split, compositor_internal.h): built on first use. */
    VkPipeline ref_partial_pipe[2];

    cbuffer mesh_vb, mesh_ib;
    int32_t mesh_vertex_offset[2];
    uint32_t mesh_first_index[2], mesh_index_count[2];
    int have_mesh;
    cbuffer hid_vb, hid_ib;
    int32_t hid_vertex_offset[2];
    uint32_t hid_first_index[2], hid_index_count[2];
    int have_hidden;
    int precise_occlusion;
    /* Imports (compositor_import_image): VK_KHR_external_memory_fd enabled. */
    int can_import;
    uint8_t device_uuid[VK_UUID_SIZE];
    VkDescriptorPool import_pool;
};

/* What one panel pass samples: per eye a descriptor set, its image's size and
 * the sub-rectangle; ext[e] an imported image to take from (and give back
 * to) VK_QUEUE_FAMILY_EXTERNAL, or VK_NULL_HANDLE for the compositor's own. */
typedef struct pass_src {
    VkDescriptorSet set[2];
    uint32_t img_w[2], img_h[2];
    uint32_t rect[2][4];
    VkImage ext[2];
} pass_src;

static void own_src(const compositor *c, pass_src *s)
{
    memset(s, 0, sizeof *s);
    for (int e = 0; e < 2; e++) {
        s->set[e] = c->set[e];
        s->img_w[e] = c->img_w;
        s->img_h[e] = c->img_h;
        memcpy(s->rect[e], c->rect[e], sizeof s->rect[e]);
    }
}

static int fail(compositor *c, int code, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int fail(compositor *c, int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(c->err, sizeof c->err, fmt, ap);
    va_end(ap);
    return code;
}

static const char *vk_result_name(VkResult r)
{
    switch (r) {
    case VK_SUCCESS: return "VK_SUCCESS";
    case VK_NOT_READY: return "VK_NOT_READY";
    case VK_TIMEOUT: return "VK_TIMEOUT";
    case VK_ERROR_OUT_OF_HOST_MEMORY: return "VK_ERROR_OUT_OF_HOST_MEMORY";
    case VK_ERROR_OUT_OF_DEVICE_MEMORY: return "VK_ERROR_OUT_OF_DEVICE_MEMORY";
    case VK_ERROR_INITIALIZATION_FAILED: return "VK_ERROR_INITIALIZATION_FAILED";
    case VK_ERROR_DEVICE_LOST: return "VK_ERROR_DEVICE_LOST";
    case VK_ERROR_LAYER_NOT_PRESENT: return "VK_ERROR_LAYER_NOT_PRESENT";
    case VK_ERROR_EXTENSION_NOT_PRESENT: return "VK_ERROR_EXTENSION_NOT_PRESENT";
    case VK_ERROR_FEATURE_NOT_PRESENT: return "VK_ERROR_FEATURE_NOT_PRESENT";
    case VK_ERROR_INCOMPATIBLE_DRIVER: return "VK_ERROR_INCOMPATIBLE_DRIVER";
    case VK_ERROR_FORMAT_NOT_SUPPORTED: return "VK_ERROR_FORMAT_NOT_SUPPORTED";
    default: return "VkResult";
    }
}

/* The per-pixel pass draws shaders/cutoff_fan.vert's fan (its SIDES). */
#define CUTOFF_FAN_SIDES 32

#define VKC(call)                                                                        \
    do {                                                                                 \
        VkResult r_ = (call);                                                            \
        if (r_ != VK_SUCCESS)                                                            \
            return fail(c, COMPOSITOR_ERROR_VULKAN, "%s failed: %s (%d)", #call,         \
                        vk_result_name(r_), (int)r_);                                    \
    } while (0)

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static VKAPI_ATTR VkBool32 VKAPI_CALL on_debug(VkDebugUtilsMessageSeverityFlagBitsEXT sev,
                                               VkDebugUtilsMessageTypeFlagsEXT type,
                                               const VkDebugUtilsMessengerCallbackDataEXT *d,
                                               void *user)
{
    (void)type;
    compositor *c = user;
    if (sev & (VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
               VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT)) {
        c->messages++;
        if (!c->info.quiet)
            fprintf(stderr, "vulkan validation: %s\n", d && d->pMessage ? d->pMessage : "?");
    }
    return VK_FALSE;
}

/* ---- memory, buffers, images ------------------------------------------- */

static int find_memory(compositor *c, uint32_t bits, VkMemoryPropertyFlags want,
                       VkMemoryPropertyFlags prefer, uint32_t *out)
{
    int best = -1;
    for (uint32_t i = 0; i < c->memprops.memoryTypeCount; i++) {
        VkMemoryPropertyFlags f = c->memprops.memoryTypes[i].propertyFlags;
        if (!(bits & (1u << i)) || (f & want) != want) continue;
        if ((f & prefer) == prefer) { best = (int)i; break; }
        if (best < 0) best = (int)i;
    }
    if (best < 0) return fail(c, COMPOSITOR_ERROR_VULKAN, "no Vulkan memory type fits (bits 0x%x)", bits);
    *out = (uint32_t)best;
    return 0;
}

static int buffer_create(compositor *c, VkDeviceSize size, VkBufferUsageFlags usage,
                         VkMemoryPropertyFlags prefer, cbuffer *b)
{
    memset(b, 0, sizeof *b);
    VkBufferCreateInfo bi = {.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO, .size = size,
                             .usage = usage, .sharingMode = VK_SHARING_MODE_EXCLUSIVE};
    VKC(vkCreateBuffer(c->dev, &bi, NULL, &b->buf));
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(c->dev, b->buf, &req);
    uint32_t type;
    int rc = find_memory(c, req.memoryTypeBits,
                         VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                         prefer, &type);
    if (rc) return rc;
    VkMemoryAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
                               .allocationSize = req.size, .memoryTypeIndex = type};
    VKC(vkAllocateMemory(c->dev, &ai, NULL, &b->mem));
    VKC(vkBindBufferMemory(c->dev, b->buf, b->mem, 0));
    VKC(vkMapMemory(c->dev, b->mem, 0, VK_WHOLE_SIZE, 0, &b->map));
    b->size = size;
    return 0;
}

static void buffer_destroy(compositor *c, cbuffer *b)
{
    if (b->map) vkUnmapMemory(c->dev, b->mem);
    if (b->buf) vkDestroyBuffer(c->dev, b->buf, NULL);
    if (b->mem) vkFreeMemory(c->dev, b->mem, NULL);
    memset(b, 0, sizeof *b);
}

static int image_create(compositor *c, uint32_t w, uint32_t h, VkFormat fmt,
                        VkImageUsageFlags usage, VkImageAspectFlags aspect, cimage *im)
{
    memset(im, 0, sizeof *im);
    VkImageCreateInfo ii = {.sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO,
                            .imageType = VK_IMAGE_TYPE_2D, .format = fmt,
                            .extent = {w, h, 1}, .mipLevels = 1, .arrayLayers = 1,
                            .samples = VK_SAMPLE_COUNT_1_BIT, .tiling = VK_IMAGE_TILING_OPTIMAL,
                            .usage = usage, .sharingMode = VK_SHARING_MODE_EXCLUSIVE,
                            .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED};
    VKC(vkCreateImage(c->dev, &ii, NULL, &im->image));
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(c->dev, im->image, &req);
    uint32_t type;
    int rc = find_memory(c, req.memoryTypeBits, 0, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, &type);
    if (rc) return rc;
    VkMemoryAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
                               .allocationSize = req.size, .memoryTypeIndex = type};
    VKC(vkAllocateMemory(c->dev, &ai, NULL, &im->mem));
    VKC(vkBindImageMemory(c->dev, im->image, im->mem, 0));
    if (aspect) {
        VkImageViewCreateInfo vi = {.sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO,
                                    .image = im->image, .viewType = VK_IMAGE_VIEW_TYPE_2D,
                                    .format = fmt,
                                    .subresourceRange = {aspect, 0, 1, 0, 1}};
        VKC(vkCreateImageView(c->dev, &vi, NULL, &im->view));
    }
    return 0;
}

static void image_destroy(compositor *c, cimage *im)
{
    if (im->view) vkDestroyImageView(c->dev, im->view, NULL);
    if (im->image) vkDestroyImage(c->dev, im->image, NULL);
    if (im->mem) vkFreeMemory(c->dev, im->mem, NULL);
    memset(im, 0, sizeof *im);
}

static void barrier(VkCommandBuffer cmd, VkImage img, VkImageAspectFlags aspect,
                    VkImageLayout from, VkImageLayout to, VkAccessFlags src_access,
                    VkAccessFlags dst_access, VkPipelineStageFlags src_stage,
                    VkPipelineStageFlags dst_stage)
{
    VkImageMemoryBarrier b = {.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
                              .srcAccessMask = src_access, .dstAccessMask = dst_access,
                              .oldLayout = from, .newLayout = to,
                              .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                              .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                              .image = img, .subresourceRange = {aspect, 0, 1, 0, 1}};
    vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, NULL, 0, NULL, 1, &b);
}

/* ---- command submission -------------------------------------------------- */

static int cmd_begin(compositor *c)
{
    /* A submission whose fence wait timed out may still be running: its
     * command buffer must not be reset under it (lavapipe frees the commands
     * its queue thread is executing: memcheck's invalid reads under hello_xr). */
    if (c->cmd_pending) {
        VkResult r = vkWaitForFences(c->dev, 1, &c->fence, VK_TRUE, c->fence_timeout_ns);
        if (r != VK_SUCCESS)
            return fail(c, COMPOSITOR_ERROR_VULKAN,
                        "the previous submission is still running on the device (%s after a "
                        "further %.0f s): its command buffer is left alone, try again later",
                        vk_result_name(r), (double)c->fence_timeout_ns / 1e9);
        c->cmd_pending = 0;
    }
    VKC(vkResetCommandBuffer(c->cmd, 0));
    VkCommandBufferBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
                                   .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT};
    VKC(vkBeginCommandBuffer(c->cmd, &bi));
    return 0;
}

/* Ends, submits, waits; *wall_ms gets submit -> fence. */
static int cmd_submit_wait(compositor *c, double *wall_ms)
{
    VKC(vkEndCommandBuffer(c->cmd));
    VKC(vkResetFences(c->dev, 1, &c->fence));
    VkSubmitInfo si = {.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO, .commandBufferCount = 1,
                       .pCommandBuffers = &c->cmd};
    double t0 = now_ms();
    VKC(vkQueueSubmit(c->queue, 1, &si, c->fence));
    c->cmd_pending = 1;
    VKC(vkWaitForFences(c->dev, 1, &c->fence, VK_TRUE, c->fence_timeout_ns));
    c->cmd_pending = 0;
    if (wall_ms) *wall_ms = now_ms() - t0;
    return 0;
}

static int read_timing(compositor *c, compositor_timing *t)
{
    if (!t) return 0;
    if (!c->ts_bits) {
        t->valid = 0;
        t->gpu_ms = t->pass_ms = t->idle_before_ms = t->idle_after_ms = 0;
        return 0;
    }
    uint64_t ts[TS_COUNT];
    VKC(vkGetQueryPoolResults(c->dev, c->ts_pool, 0, TS_COUNT, sizeof ts, ts, sizeof ts[0],
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    uint64_t mask = c->ts_bits >= 64 ? ~UINT64_C(0) : (UINT64_C(1) << c->ts_bits) - 1;
    double k = c->ts_period_ns / 1e6;
#define TS_DIFF(a, b) ((double)((ts[b] - ts[a]) & mask) * k)
    t->valid = 1;
    t->gpu_ms = TS_DIFF(TS_START, TS_END);
    t->pass_ms = TS_DIFF(TS_FIRST_DRAW, TS_LAST_DRAW);
    t->idle_before_ms = TS_DIFF(TS_START, TS_FIRST_DRAW);
    t->idle_after_ms = TS_DIFF(TS_LAST_DRAW, TS_END);
#undef TS_DIFF
    return 0;
}

static void ts_write(compositor *c, VkPipelineStageFlagBits stage, uint32_t q)
{
    if (c->ts_bits) vkCmdWriteTimestamp(c->cmd, stage, c->ts_pool, q);
}

/* ---- pipelines ------------------------------------------------------------- */

static int shader_module(compositor *c, const compositor_spirv *s, VkShaderModule *out)
{
    VkShaderModuleCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO,
                                   .codeSize = s->size, .pCode = s->code};
    VKC(vkCreateShaderModule(c->dev, &ci, NULL, out));
    return 0;
}

enum { STENCIL_NONE, STENCIL_WRITE_ONE, STENCIL_EQUAL_ZERO };

typedef struct pipe_desc {
    const compositor_spirv *vs, *fs;  /* fs NULL: no fragment stage (stencil only) */
    uint32_t stride;                  /* 0: no vertex buffer */
    uint32_t n_attr;
    VkVertexInputAttributeDescription attr[4];
    VkRenderPass pass;
    VkPipelineLayout layout;
    int stencil;
    int color_write;
    int has_ds;
    const VkSpecializationInfo *fs_spec; /* NULL: the shader's defaults */
} pipe_desc;

static int pipeline_create(compositor *c, const pipe_desc *d, VkPipeline *out)
{
    VkShaderModule vs = VK_NULL_HANDLE, fs = VK_NULL_HANDLE;
    int rc = shader_module(c, d->vs, &vs);
    if (!rc && d->fs) rc = shader_module(c, d->fs, &fs);
    if (rc) {
        if (vs) vkDestroyShaderModule(c->dev, vs, NULL);
        return rc;
    }
    VkPipelineShaderStageCreateInfo st[2] = {
        {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
         .stage = VK_SHADER_STAGE_VERTEX_BIT, .module = vs, .pName = "main"},
        {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
         .stage = VK_SHADER_STAGE_FRAGMENT_BIT, .module = fs, .pName = "main",
         .pSpecializationInfo = d->fs_spec}};
    VkVertexInputBindingDescription bind = {0, d->stride, VK_VERTEX_INPUT_RATE_VERTEX};
    VkPipelineVertexInputStateCreateInfo vin = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO,
        .vertexBindingDescriptionCount = d->stride ? 1 : 0, .pVertexBindingDescriptions = &bind,
        .vertexAttributeDescriptionCount = d->n_attr, .pVertexAttributeDescriptions = d->attr};
    VkPipelineInputAssemblyStateCreateInfo ia = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO,
        .topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST};
    VkPipelineViewportStateCreateInfo vp = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO, .viewportCount = 1,
        .scissorCount = 1};
    VkPipelineRasterizationStateCreateInfo rs = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO,
        .polygonMode = VK_POLYGON_MODE_FILL, .cullMode = VK_CULL_MODE_NONE,
        .frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE, .lineWidth = 1.0f};
    VkPipelineMultisampleStateCreateInfo ms = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO,
        .rasterizationSamples = VK_SAMPLE_COUNT_1_BIT};
    VkStencilOpState so = {.failOp = VK_STENCIL_OP_KEEP, .passOp = VK_STENCIL_OP_KEEP,
                           .depthFailOp = VK_STENCIL_OP_KEEP, .compareOp = VK_COMPARE_OP_ALWAYS,
                           .compareMask = 0xff, .writeMask = 0, .reference = 0};
    if (d->stencil == STENCIL_WRITE_ONE) {
        so.passOp = VK_STENCIL_OP_REPLACE;
        so.writeMask = 0xff;
        so.reference = 1;
    } else if (d->stencil == STENCIL_EQUAL_ZERO) {
        so.compareOp = VK_COMPARE_OP_EQUAL;
    }
    VkPipelineDepthStencilStateCreateInfo ds = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO,
        .stencilTestEnable = d->stencil != STENCIL_NONE, .front = so, .back = so,
        .depthCompareOp = VK_COMPARE_OP_ALWAYS, .maxDepthBounds = 1.0f};
    VkPipelineColorBlendAttachmentState cba = {
        .colorWriteMask = d->color_write ? (VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT |
                                            VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT)
                                         : 0};
    VkPipelineColorBlendStateCreateInfo cb = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO,
        .attachmentCount = 1, .pAttachments = &cba};
    VkDynamicState dyn[2] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
    VkPipelineDynamicStateCreateInfo dy = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO, .dynamicStateCount = 2,
        .pDynamicStates = dyn};
    VkGraphicsPipelineCreateInfo pi = {
        .sType = VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO, .stageCount = d->fs ? 2 : 1,
        .pStages = st, .pVertexInputState = &vin, .pInputAssemblyState = &ia,
        .pViewportState = &vp, .pRasterizationState = &rs, .pMultisampleState = &ms,
        .pDepthStencilState = d->has_ds ? &ds : NULL, .pColorBlendState = &cb,
        .pDynamicState = &dy, .layout = d->layout, .renderPass = d->pass, .subpass = 0};
    VkResult r = vkCreateGraphicsPipelines(c->dev, VK_NULL_HANDLE, 1, &pi, NULL, out);
    vkDestroyShaderModule(c->dev, vs, NULL);
    if (fs) vkDestroyShaderModule(c->dev, fs, NULL);
    if (r != VK_SUCCESS)
        return fail(c, COMPOSITOR_ERROR_VULKAN, "vkCreateGraphicsPipelines failed: %s (%d)",
                    vk_result_name(r), (int)r);
    return 0;
}

/* ---- creation ------------------------------------------------------------- */

static int has_layer(const char *name)
{
    uint32_t n = 0;
    if (vkEnumerateInstanceLayerProperties(&n, NULL) != VK_SUCCESS || n == 0) return 0;
    VkLayerProperties *p = calloc(n, sizeof *p);
    if (!p) return 0;
    int found = 0;
    if (vkEnumerateInstanceLayerProperties(&n, p) == VK_SUCCESS)
        for (uint32_t i = 0; i < n; i++) found |= !strcmp(p[i].layerName, name);
    free(p);
    return found;
}

/* compositor.h: under AddressSanitizer only, see there. */
void compositor_pin_driver_libraries(void)
{
#if defined(__SANITIZE_ADDRESS__)
    static const char *libs[] = {"libvulkan_lvp.so", "libVkLayer_khronos_validation.so"};
    for (size_t i = 0; i < sizeof libs / sizeof libs[0]; i++) {
        void *h = dlopen(libs[i], RTLD_NOW | RTLD_NODELETE);
        if (h) dlclose(h); /* stays loaded: RTLD_NODELETE */
    }
#endif
}

static int create_instance(compositor *c)
{
    compositor_pin_driver_libraries();
    uint32_t version = VK_API_VERSION_1_0;
    PFN_vkEnumerateInstanceVersion env =
        (PFN_vkEnumerateInstanceVersion)vkGetInstanceProcAddr(NULL, "vkEnumerateInstanceVersion");
    if (!env || env(&version) != VK_SUCCESS || version < VK_API_VERSION_1_1)
        return fail(c, COMPOSITOR_ERROR_NO_DEVICE,
                    "the Vulkan loader is older than 1.1 (install libvulkan1 and mesa-vulkan-drivers)");
    const char *layers[1] = {"VK_LAYER_KHRONOS_validation"};
    const char *exts[1] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME};
    int validate = c->info.enable_validation;
    if (validate && !has_layer(layers[0]))
        return fail(c, COMPOSITOR_ERROR_NO_VALIDATION,
                    "VK_LAYER_KHRONOS_validation is not installed (apt-get install vulkan-validationlayers)");
    VkDebugUtilsMessengerCreateInfoEXT mi = {
        .sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT,
        .messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT,
        .messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT,
        .pfnUserCallback = on_debug, .pUserData = c};
    VkApplicationInfo app = {.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO,
                             .pApplicationName = "libhmd compositor", .pEngineName = "libhmd",
                             .apiVersion = VK_API_VERSION_1_1};
    VkInstanceCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO,
                               .pNext = validate ? &mi : NULL, .pApplicationInfo = &app,
                               .enabledLayerCount = validate ? 1 : 0, .ppEnabledLayerNames = layers,
                               .enabledExtensionCount = validate ? 1 : 0,
                               .ppEnabledExtensionNames = exts};
    VkResult r = vkCreateInstance(&ci, NULL, &c->instance);
    if (r != VK_SUCCESS) {
        c->instance = VK_NULL_HANDLE;
        return fail(c, r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED
                           ? COMPOSITOR_ERROR_NO_DEVICE : COMPOSITOR_ERROR_VULKAN,
                    "vkCreateInstance failed: %s (%d)", vk_result_name(r), (int)r);
    }
    if (validate) {
        c->create_messenger = (PFN_vkCreateDebugUtilsMessengerEXT)vkGetInstanceProcAddr(
            c->instance, "vkCreateDebugUtilsMessengerEXT");
        c->destroy_messenger = (PFN_vkDestroyDebugUtilsMessengerEXT)vkGetInstanceProcAddr(
            c->instance, "vkDestroyDebugUtilsMessengerEXT");
        if (!c->create_messenger || !c->destroy_messenger)
            return fail(c, COMPOSITOR_ERROR_VULKAN, "VK_EXT_debug_utils entry points missing");
        VKC(c->create_messenger(c->instance, &mi, NULL, &c->messenger));
    }
    return 0;
}

static int device_rank(VkPhysicalDeviceType t)
{
    switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
    }
}

static int pick_device(compositor *c)
{
    uint32_t n = 0;
    VkResult r = vkEnumeratePhysicalDevices(c->instance, &n, NULL);
    if (r != VK_SUCCESS || n == 0)
        return fail(c, COMPOSITOR_ERROR_NO_DEVICE,
                    "no Vulkan device (install mesa-vulkan-drivers for lavapipe)");
    VkPhysicalDevice *pd = calloc(n, sizeof *pd);
    if (!pd) return fail(c, COMPOSITOR_ERROR_VULKAN, "out of memory");
    r = vkEnumeratePhysicalDevices(c->instance, &n, pd);
    if (r != VK_SUCCESS && r != VK_INCOMPLETE) {
        free(pd);
        return fail(c, COMPOSITOR_ERROR_NO_DEVICE, "vkEnumeratePhysicalDevices failed (%d)", (int)r);
    }
    const char *want = c->info.device_name ? c->info.device_name : getenv("HMD_VK_DEVICE");
    int best = -1, best_rank = -1;
    uint32_t best_q = 0;
    for (uint32_t i = 0; i < n; i++) {
        VkPhysicalDeviceProperties p;
        vkGetPhysicalDeviceProperties(pd[i], &p);
        if (p.apiVersion < VK_API_VERSION_1_1) continue;
        uint32_t nq = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(pd[i], &nq, NULL);
        VkQueueFamilyProperties qp[16];
        if (nq > 16) nq = 16;
        vkGetPhysicalDeviceQueueFamilyProperties(pd[i], &nq, qp);
        int q = -1;
        for (uint32_t k = 0; k < nq && q < 0; k++)
            if (qp[k].queueFlags & VK_QUEUE_GRAPHICS_BIT) q = (int)k;
        if (q < 0) continue;
        int rank = device_rank(p.deviceType);
        if (want && *want) rank = strstr(p.deviceName, want) ? 10 : -1;
        if (rank > best_rank) {
            best = (int)i;
            best_rank = rank;
            best_q = (uint32_t)q;
        }
    }
    if (best < 0 || best_rank < 0) {
        free(pd);
        return fail(c, COMPOSITOR_ERROR_NO_DEVICE, "no Vulkan 1.1 device with graphics%s%s",
                    want && *want ? " named like " : "", want && *want ? want : "");
    }
    c->phys = pd[best];
    free(pd);
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(c->phys, &p);
    snprintf(c->device_name, sizeof c->device_name, "%s", p.deviceName);
    c->device_type = p.deviceType;
    c->ts_period_ns = p.limits.timestampPeriod;
    uint32_t nq = 0;
    VkQueueFamilyProperties qp[16];
    vkGetPhysicalDeviceQueueFamilyProperties(c->phys, &nq, NULL);
    if (nq > 16) nq = 16;
    vkGetPhysicalDeviceQueueFamilyProperties(c->phys, &nq, qp);
    c->qfam = best_q;
    c->ts_bits = qp[best_q].timestampValidBits;
    vkGetPhysicalDeviceMemoryProperties(c->phys, &c->memprops);
    static const VkFormat candidates[] = {VK_FORMAT_S8_UINT, VK_FORMAT_D24_UNORM_S8_UINT,
                                          VK_FORMAT_D32_SFLOAT_S8_UINT, VK_FORMAT_D16_UNORM_S8_UINT};
    c->stencil_format = VK_FORMAT_UNDEFINED;
    for (size_t i = 0; i < sizeof candidates / sizeof candidates[0]; i++) {
        VkFormatProperties fp;
        vkGetPhysicalDeviceFormatProperties(c->phys, candidates[i], &fp);
        if (fp.optimalTilingFeatures & VK_FORMAT_FEATURE_DEPTH_STENCIL_ATTACHMENT_BIT) {
            c->stencil_format = candidates[i];
            break;
        }
    }
    if (c->stencil_format == VK_FORMAT_UNDEFINED)
        return fail(c, COMPOSITOR_ERROR_VULKAN, "%s has no stencil attachment format", c->device_name);
    return 0;
}

static int create_device(compositor *c)
{
    float prio = 1.0f;
    VkDeviceQueueCreateInfo qi = {.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO,
                                  .queueFamilyIndex = c->qfam, .queueCount = 1,
                                  .pQueuePriorities = &prio};
    /* Precise occlusion counts, for the fill measurement, where offered. */
    VkPhysicalDeviceFeatures have, want = {0};
    vkGetPhysicalDeviceFeatures(c->phys, &have);
    want.occlusionQueryPrecise = have.occlusionQueryPrecise;
    c->precise_occlusion = have.occlusionQueryPrecise == VK_TRUE;
    /* Imports of an app's images need VK_KHR_external_memory_fd (memory
     * import itself is core in 1.1), and the same device UUID as the app's. */
    uint32_t ne = 0;
    vkEnumerateDeviceExtensionProperties(c->phys, NULL, &ne, NULL);
    VkExtensionProperties *ep = calloc(ne ? ne : 1, sizeof *ep);
    if (ep && vkEnumerateDeviceExtensionProperties(c->phys, NULL, &ne, ep) >= 0)
        for (uint32_t i = 0; i < ne; i++)
            if (!strcmp(ep[i].extensionName, VK_KHR_EXTERNAL_MEMORY_FD_EXTENSION_NAME)) c->can_import = 1;
    free(ep);
    const char *dev_ext[1] = {VK_KHR_EXTERNAL_MEMORY_FD_EXTENSION_NAME};
    VkPhysicalDeviceIDProperties idp = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ID_PROPERTIES};
    VkPhysicalDeviceProperties2 pp2 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, .pNext = &idp};
    vkGetPhysicalDeviceProperties2(c->phys, &pp2);
    memcpy(c->device_uuid, idp.deviceUUID, VK_UUID_SIZE);
    VkDeviceCreateInfo di = {.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO,
                             .queueCreateInfoCount = 1, .pQueueCreateInfos = &qi,
                             .enabledExtensionCount = c->can_import ? 1 : 0,
                             .ppEnabledExtensionNames = dev_ext, .pEnabledFeatures = &want};
    VKC(vkCreateDevice(c->phys, &di, NULL, &c->dev));
    vkGetDeviceQueue(c->dev, c->qfam, 0, &c->queue);
    VkCommandPoolCreateInfo pi = {.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO,
                                  .flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
                                  .queueFamilyIndex = c->qfam};
    VKC(vkCreateCommandPool(c->dev, &pi, NULL, &c->pool));
    VkCommandBufferAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
                                      .commandPool = c->pool,
                                      .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
                                      .commandBufferCount = 1};
    VKC(vkAllocateCommandBuffers(c->dev, &ai, &c->cmd));
    VkFenceCreateInfo fi = {.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VKC(vkCreateFence(c->dev, &fi, NULL, &c->fence));
    if (c->ts_bits) {
        VkQueryPoolCreateInfo qc = {.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO,
                                    .queryType = VK_QUERY_TYPE_TIMESTAMP, .queryCount = TS_COUNT};
        VKC(vkCreateQueryPool(c->dev, &qc, NULL, &c->ts_pool));
    }
    VkQueryPoolCreateInfo oc = {.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO,
                                .queryType = VK_QUERY_TYPE_OCCLUSION, .queryCount = 2};
    VKC(vkCreateQueryPool(c->dev, &oc, NULL, &c->occ_pool));
    return 0;
}

static int create_passes(compositor *c)
{
    /* Eye images: colour (sRGB, cleared) + stencil for the hidden-area pre-pass. */
    VkAttachmentDescription ea[2] = {
        {.format = VK_FORMAT_R8G8B8A8_SRGB, .samples = VK_SAMPLE_COUNT_1_BIT,
         .loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR, .storeOp = VK_ATTACHMENT_STORE_OP_STORE,
         .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE,
         .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
         .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
         .finalLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL},
        {.format = c->stencil_format, .samples = VK_SAMPLE_COUNT_1_BIT,
         .loadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE, .storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
         .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_CLEAR,
         .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
         .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
         .finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL}};
    VkAttachmentReference ecol = {0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkAttachmentReference eds = {1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkSubpassDescription esp = {.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS,
                                .colorAttachmentCount = 1, .pColorAttachments = &ecol,
                                .pDepthStencilAttachment = &eds};
    VkSubpassDependency edep[2] = {
        {.srcSubpass = VK_SUBPASS_EXTERNAL, .dstSubpass = 0,
         .srcStageMask = VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT |
                         VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT |
                         VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
         .dstStageMask = VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT |
                         VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
         .srcAccessMask = VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT |
                          VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
         .dstAccessMask = VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT |
                          VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT |
                          VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT},
        {.srcSubpass = 0, .dstSubpass = VK_SUBPASS_EXTERNAL,
         .srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
         .dstStageMask = VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT,
         .srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
         .dstAccessMask = VK_ACCESS_SHADER_READ_BIT}};
    VkRenderPassCreateInfo eci = {.sType = VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO,
                                  .attachmentCount = 2, .pAttachments = ea, .subpassCount = 1,
                                  .pSubpasses = &esp, .dependencyCount = 2,
                                  .pDependencies = edep};
    VKC(vkCreateRenderPass(c->dev, &eci, NULL, &c->eye_pass));

    /* Panel: UNORM with the encode and dither in the shader; left for a copy. */
    VkAttachmentDescription pa = {
        .format = VK_FORMAT_R8G8B8A8_UNORM, .samples = VK_SAMPLE_COUNT_1_BIT,
        .loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR, .storeOp = VK_ATTACHMENT_STORE_OP_STORE,
        .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE,
        .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
        .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
        .finalLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL};
    VkAttachmentReference pcol = {0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription psp = {.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS,
                                .colorAttachmentCount = 1, .pColorAttachments = &pcol};
    VkSubpassDependency pdep[2] = {
        {.srcSubpass = VK_SUBPASS_EXTERNAL, .dstSubpass = 0,
         .srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT,
         .dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
         .srcAccessMask = 0, .dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT},
        {.srcSubpass = 0, .dstSubpass = VK_SUBPASS_EXTERNAL,
         .srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
         .dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT,
         .srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
         .dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT}};
    VkRenderPassCreateInfo pci = {.sType = VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO,
                                  .attachmentCount = 1, .pAttachments = &pa, .subpassCount = 1,
                                  .pSubpasses = &psp, .dependencyCount = 2,
                                  .pDependencies = pdep};
    VKC(vkCreateRenderPass(c->dev, &pci, NULL, &c->panel_pass));
    return 0;
}

static int create_images(compositor *c)
{
    int rc;
    for (uint32_t i = 0; i < c->n_images; i++) {
        rc = image_create(c, c->img_w, c->img_h, VK_FORMAT_R8G8B8A8_SRGB,
                          VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT |
                              VK_IMAGE_USAGE_TRANSFER_DST_BIT,
                          VK_IMAGE_ASPECT_COLOR_BIT, &c->eye_img[i]);
        if (rc) return rc;
        VkImageAspectFlags sa = VK_IMAGE_ASPECT_STENCIL_BIT;
        if (c->stencil_format != VK_FORMAT_S8_UINT) sa |= VK_IMAGE_ASPECT_DEPTH_BIT;
        rc = image_create(c, c->img_w, c->img_h, c->stencil_format,
                          VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, sa, &c->eye_stencil[i]);
        if (rc) return rc;
        VkImageView att[2] = {c->eye_img[i].view, c->eye_stencil[i].view};
        VkFramebufferCreateInfo fi = {.sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO,
                                      .renderPass = c->eye_pass, .attachmentCount = 2,
                                      .pAttachments = att, .width = c->img_w,
                                      .height = c->img_h, .layers = 1};
        VKC(vkCreateFramebuffer(c->dev, &fi, NULL, &c->eye_fb[i]));
    }
    uint32_t pw = c->info.panel_width, ph = c->info.panel_height;
    rc = image_create(c, pw, ph, VK_FORMAT_R8G8B8A8_UNORM,
                      VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                      VK_IMAGE_ASPECT_COLOR_BIT, &c->panel);
    if (rc) return rc;
    rc = image_create(c, pw, ph, VK_FORMAT_R8G8B8A8_UNORM, VK_IMAGE_USAGE_TRANSFER_DST_BIT, 0,
                      &c->copy_dst);
    if (rc) return rc;
    VkFramebufferCreateInfo fi = {.sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO,
                                  .renderPass = c->panel_pass, .attachmentCount = 1,
                                  .pAttachments = &c->panel.view, .width = pw, .height = ph,
                                  .layers = 1};
    VKC(vkCreateFramebuffer(c->dev, &fi, NULL, &c->panel_fb));
    rc = buffer_create(c, (VkDeviceSize)pw * ph * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                       VK_MEMORY_PROPERTY_HOST_CACHED_BIT, &c->readback);
    if (rc) return rc;

    /* Initial layouts: eye images black and sampleable, panel ready to be
     * copied, copy target ready to be written: every later command buffer
     * then starts from known layouts. */
    if ((rc = cmd_begin(c))) return rc;
    VkClearColorValue black = {{0, 0, 0, 1}};
    VkImageSubresourceRange range = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    for (uint32_t i = 0; i < c->n_images; i++) {
        barrier(c->cmd, c->eye_img[i].image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
                VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 0, VK_ACCESS_TRANSFER_WRITE_BIT,
                VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT);
        vkCmdClearColorImage(c->cmd, c->eye_img[i].image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                             &black, 1, &range);
        barrier(c->cmd, c->eye_img[i].image, VK_IMAGE_ASPECT_COLOR_BIT,
                VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                VK_ACCESS_TRANSFER_WRITE_BIT, VK_ACCESS_SHADER_READ_BIT,
                VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT);
    }
    barrier(c->cmd, c->panel.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
            VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, 0, VK_ACCESS_TRANSFER_READ_BIT,
            VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT);
    barrier(c->cmd, c->copy_dst.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
            VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 0, VK_ACCESS_TRANSFER_WRITE_BIT,
            VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT);
    return cmd_submit_wait(c, NULL);
}

/* The per-pixel pipeline: the cutoff fan and warp_ref.frag, with `spec`
 * for its fetched_channels (NULL: all three, the compositor's own). */
static int ref_pipeline_create(compositor *c, const VkSpecializationInfo *spec, VkPipeline *out)
{
    pipe_desc ref = {.vs = &compositor_spv_cutoff_fan_vert, .fs = &compositor_spv_warp_ref_frag,
                     .pass = c->panel_pass, .layout = c->panel_layout, .color_write = 1,
                     .fs_spec = spec};
    return pipeline_create(c, &ref, out);
}

static int create_pipelines(compositor *c)
{
    VkSamplerCreateInfo si = {.sType = VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO,
                              .magFilter = VK_FILTER_LINEAR, .minFilter = VK_FILTER_LINEAR,
                              .mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST,
                              .addressModeU = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                              .addressModeV = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                              .addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                              .maxLod = 0.0f};
    VKC(vkCreateSampler(c->dev, &si, NULL, &c->sampler));
    VkDescriptorSetLayoutBinding b = {0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1,
                                      VK_SHADER_STAGE_FRAGMENT_BIT, &c->sampler};
    VkDescriptorSetLayoutCreateInfo li = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO,
                                          .bindingCount = 1, .pBindings = &b};
    VKC(vkCreateDescriptorSetLayout(c->dev, &li, NULL, &c->dsl));
    VkDescriptorPoolSize ps = {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 2};
    VkDescriptorPoolCreateInfo pi = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO,
                                     .maxSets = 2, .poolSizeCount = 1, .pPoolSizes = &ps};
    VKC(vkCreateDescriptorPool(c->dev, &pi, NULL, &c->dpool));
    VkDescriptorSetLayout layouts[2] = {c->dsl, c->dsl};
    VkDescriptorSetAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO,
                                      .descriptorPool = c->dpool, .descriptorSetCount = 2,
                                      .pSetLayouts = layouts};
    VKC(vkAllocateDescriptorSets(c->dev, &ai, c->set));
    for (int e = 0; e < 2; e++) {
        VkDescriptorImageInfo ii = {c->sampler, c->eye_img[c->n_images == 2 ? e : 0].view,
                                    VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
        VkWriteDescriptorSet w = {.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET,
                                  .dstSet = c->set[e], .dstBinding = 0, .descriptorCount = 1,
                                  .descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                                  .pImageInfo = &ii};
        vkUpdateDescriptorSets(c->dev, 1, &w, 0, NULL);
    }
    VkPushConstantRange pr = {VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                              sizeof(eye_push)};
    VkPipelineLayoutCreateInfo pli = {.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO,
                                      .setLayoutCount = 1, .pSetLayouts = &c->dsl,
                                      .pushConstantRangeCount = 1, .pPushConstantRanges = &pr};
    VKC(vkCreatePipelineLayout(c->dev, &pli, NULL, &c->panel_layout));
    VkPushConstantRange pr2 = {VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(pattern_push)};
    VkPipelineLayoutCreateInfo pli2 = {.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO,
                                       .pushConstantRangeCount = 1, .pPushConstantRanges = &pr2};
    VKC(vkCreatePipelineLayout(c->dev, &pli2, NULL, &c->pattern_layout));

    pipe_desc mesh = {.vs = &compositor_spv_warp_mesh_vert, .fs = &compositor_spv_warp_mesh_frag,
                      .stride = sizeof(compositor_warp_vertex), .n_attr = 4,
                      .attr = {{0, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(compositor_warp_vertex, pos_ndc)},
                               {1, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(compositor_warp_vertex, uv_r)},
                               {2, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(compositor_warp_vertex, uv_g)},
                               {3, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(compositor_warp_vertex, uv_b)}},
                      .pass = c->panel_pass, .layout = c->panel_layout, .color_write = 1};
    int rc = pipeline_create(c, &mesh, &c->mesh_pipe);
    if (rc) return rc;
    if ((rc = ref_pipeline_create(c, NULL, &c->ref_pipe))) return rc;
    pipe_desc pat = {.vs = &compositor_spv_fullscreen_vert, .fs = &compositor_spv_pattern_frag,
                     .pass = c->eye_pass, .layout = c->pattern_layout,
                     .stencil = STENCIL_EQUAL_ZERO, .color_write = 1, .has_ds = 1};
    if ((rc = pipeline_create(c, &pat, &c->pattern_pipe))) return rc;
    pipe_desc hid = {.vs = &compositor_spv_hidden_vert, .fs = NULL, .stride = sizeof(float[2]),
                     .n_attr = 1, .attr = {{0, 0, VK_FORMAT_R32G32_SFLOAT, 0}},
                     .pass = c->eye_pass, .layout = c->pattern_layout,
                     .stencil = STENCIL_WRITE_ONE, .color_write = 0, .has_ds = 1};
    return pipeline_create(c, &hid, &c->hidden_pipe);
}

int compositor_create(const compositor_create_info *info, compositor **out, char *err,
                      size_t err_cap)
{
    *out = NULL;
    if (err && err_cap) err[0] = 0;
    if (!info || info->eye_width == 0 || info->eye_height == 0 || info->panel_width < 2 ||
        info->panel_height == 0 || info->panel_width > 16384 || info->panel_height > 16384 ||
        info->eye_width > 8192 || info->eye_height > 16384) {
        if (err && err_cap) snprintf(err, err_cap, "compositor: bad sizes");
        return COMPOSITOR_ERROR_ARGUMENT;
    }
    compositor *c = calloc(1, sizeof *c);
    if (!c) {
        if (err && err_cap) snprintf(err, err_cap, "compositor: out of memory");
        return COMPOSITOR_ERROR_VULKAN;
    }
    c->info = *info;
    c->fence_timeout_ns = UINT64_C(30000000000);
    c->n_images = info->layout == COMPOSITOR_EYES_SIDE_BY_SIDE ? 1 : 2;
    c->img_w = info->layout == COMPOSITOR_EYES_SIDE_BY_SIDE ? 2 * info->eye_width : info->eye_width;
    c->img_h = info->eye_height;
    for (int e = 0; e < 2; e++) {
        const uint32_t *r = info->rect[e];
        if (r[2] && r[3]) {
            if ((uint64_t)r[0] + r[2] > c->img_w || (uint64_t)r[1] + r[3] > c->img_h) {
                if (err && err_cap) snprintf(err, err_cap, "compositor: eye %d rect outside its image", e);
                free(c);
                return COMPOSITOR_ERROR_ARGUMENT;
            }
            memcpy(c->rect[e], r, sizeof c->rect[e]);
        } else {
            c->rect[e][0] = c->n_images == 1 ? (uint32_t)e * info->eye_width : 0;
            c->rect[e][1] = 0;
            c->rect[e][2] = info->eye_width;
            c->rect[e][3] = info->eye_height;
        }
    }
    int rc = create_instance(c);
    if (!rc) rc = pick_device(c);
    if (!rc) rc = create_device(c);
    if (!rc) rc = create_passes(c);
    if (!rc) rc = create_images(c);
    if (!rc) rc = create_pipelines(c);
    if (rc) {
        if (err && err_cap) snprintf(err, err_cap, "%s", c->err);
        compositor_destroy(c);
        return rc;
    }
    *out = c;
    return 0;
}

uint32_t compositor_destroy(compositor *c)
{
    if (!c) return 0;
    if (c->dev) {
        vkDeviceWaitIdle(c->dev);
        buffer_destroy(c, &c->mesh_vb);
        buffer_destroy(c, &c->mesh_ib);
        buffer_destroy(c, &c->hid_vb);
        buffer_destroy(c, &c->hid_ib);
        VkPipeline pipes[6] = {c->mesh_pipe, c->ref_pipe, c->pattern_pipe, c->hidden_pipe,
                               c->ref_partial_pipe[0], c->ref_partial_pipe[1]};
        for (int i = 0; i < 6; i++)
            if (pipes[i]) vkDestroyPipeline(c->dev, pipes[i], NULL);
        if (c->panel_layout) vkDestroyPipelineLayout(c->dev, c->panel_layout, NULL);
        if (c->pattern_layout) vkDestroyPipelineLayout(c->dev, c->pattern_layout, NULL);
        if (c->dpool) vkDestroyDescriptorPool(c->dev, c->dpool, NULL);
        if (c->import_pool) vkDestroyDescriptorPool(c->dev, c->import_pool, NULL);
        if (c->dsl) vkDestroyDescriptorSetLayout(c->dev, c->dsl, NULL);
        if (c->sampler) vkDestroySampler(c->dev, c->sampler, NULL);
        buffer_destroy(c, &c->readback);
        for (int i = 0; i < 2; i++) buffer_destroy(c, &c->staging[i]);
        if (c->panel_fb) vkDestroyFramebuffer(c->dev, c->panel_fb, NULL);
        image_destroy(c, &c->copy_dst);
        image_destroy(c, &c->panel);
        for (int i = 0; i < 2; i++) {
            if (c->eye_fb[i]) vkDestroyFramebuffer(c->dev, c->eye_fb[i], NULL);
            image_destroy(c, &c->eye_stencil[i]);
            image_destroy(c, &c->eye_img[i]);
        }
        if (c->panel_pass) vkDestroyRenderPass(c->dev, c->panel_pass, NULL);
        if (c->eye_pass) vkDestroyRenderPass(c->dev, c->eye_pass, NULL);
        if (c->occ_pool) vkDestroyQueryPool(c->dev, c->occ_pool, NULL);
        if (c->ts_pool) vkDestroyQueryPool(c->dev, c->ts_pool, NULL);
        if (c->fence) vkDestroyFence(c->dev, c->fence, NULL);
        if (c->pool) vkDestroyCommandPool(c->dev, c->pool, NULL);
        /* Validation reports any device child still alive here. */
        vkDestroyDevice(c->dev, NULL);
    }
    if (c->instance) {
        if (c->messenger) c->destroy_messenger(c->instance, c->messenger, NULL);
        /* The messenger chained at create time reports leaks of instance children. */
        vkDestroyInstance(c->instance, NULL);
    }
    uint32_t n = c->messages;
    free(c);
    return n;
}

const char *compositor_last_error(const compositor *c)
{
    return c ? c->err : "compositor: NULL";
}

const char *compositor_device_name(const compositor *c)
{
    return c->device_name;
}

compositor_pipeline compositor_default_pipeline(const compositor *c)
{
    return c->device_type == VK_PHYSICAL_DEVICE_TYPE_CPU ? COMPOSITOR_PIPELINE_REFERENCE
                                                          : COMPOSITOR_PIPELINE_MESH;
}

const char *compositor_pipeline_name(compositor_pipeline p)
{
    return p == COMPOSITOR_PIPELINE_REFERENCE ? "per-pixel" : "mesh";
}

uint32_t compositor_validation_messages(const compositor *c)
{
    return c->messages;
}

void compositor_panel_size(const compositor *c, uint32_t *w, uint32_t *h)
{
    *w = c->info.panel_width;
    *h = c->info.panel_height;
}

void compositor_debug_set_fence_timeout(compositor *c, uint64_t ns) { c->fence_timeout_ns = ns; }

int compositor_debug_leak_object(compositor *c)
{
    VkSamplerCreateInfo si = {.sType = VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO,
                              .magFilter = VK_FILTER_NEAREST, .minFilter = VK_FILTER_NEAREST};
    VkSampler s;
    VKC(vkCreateSampler(c->dev, &si, NULL, &s));
    return 0;
}

/* ---- meshes ------------------------------------------------------------------ */

static int upload(compositor *c, cbuffer *vb, cbuffer *ib, size_t vsize, size_t isize,
                  const void *const vsrc[2], const size_t vbytes[2], const uint32_t *const isrc[2],
                  const uint32_t icount[2], int32_t voff[2], uint32_t ifirst[2], uint32_t *icnt,
                  size_t vstride)
{
    VKC(vkDeviceWaitIdle(c->dev));
    buffer_destroy(c, vb);
    buffer_destroy(c, ib);
    int rc = buffer_create(c, vsize, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, 0, vb);
    if (!rc) rc = buffer_create(c, isize, VK_BUFFER_USAGE_INDEX_BUFFER_BIT, 0, ib);
    if (rc) return rc;
    size_t vo = 0, io = 0;
    for (int e = 0; e < 2; e++) {
        memcpy((char *)vb->map + vo, vsrc[e], vbytes[e]);
        memcpy((uint32_t *)ib->map + io, isrc[e], icount[e] * sizeof(uint32_t));
        voff[e] = (int32_t)(vo / vstride);
        ifirst[e] = (uint32_t)io;
        icnt[e] = icount[e];
        vo += vbytes[e];
        io += icount[e];
    }
    return 0;
}

/* A caller's mesh for one eye: triangles whose every index names a vertex. */
static int mesh_check(compositor *c, const char *what, int eye, const void *vertices,
                      uint32_t vertex_count, const uint32_t *indices, uint32_t index_count)
{
    if (!vertices || !indices || index_count % 3 || vertex_count == 0 || index_count == 0)
        return fail(c, COMPOSITOR_ERROR_ARGUMENT, "%s for eye %d is empty or not triangles", what, eye);
    for (uint32_t i = 0; i < index_count; i++)
        if (indices[i] >= vertex_count)
            return fail(c, COMPOSITOR_ERROR_ARGUMENT, "%s eye %d: index %u is %u, past %u vertices",
                        what, eye, i, indices[i], vertex_count);
    return 0;
}

int compositor_set_warp_mesh(compositor *c, const compositor_warp_mesh mesh[2])
{
    for (int e = 0; e < 2; e++) {
        int rc = mesh_check(c, "warp mesh", e, mesh[e].vertices, mesh[e].vertex_count,
                            mesh[e].indices, mesh[e].index_count);
        if (rc) return rc;
    }
    const void *vs[2] = {mesh[0].vertices, mesh[1].vertices};
    size_t vb[2] = {mesh[0].vertex_count * sizeof(compositor_warp_vertex),
                    mesh[1].vertex_count * sizeof(compositor_warp_vertex)};
    const uint32_t *is[2] = {mesh[0].indices, mesh[1].indices};
    uint32_t ic[2] = {mesh[0].index_count, mesh[1].index_count};
    c->have_mesh = 0;
    int rc = upload(c, &c->mesh_vb, &c->mesh_ib, vb[0] + vb[1], (ic[0] + ic[1]) * sizeof(uint32_t),
                    vs, vb, is, ic, c->mesh_vertex_offset, c->mesh_first_index,
                    c->mesh_index_count, sizeof(compositor_warp_vertex));
    if (!rc) c->have_mesh = 1;
    return rc;
}

int compositor_set_hidden_mesh(compositor *c, const compositor_hidden_mesh mesh[2])
{
    for (int e = 0; e < 2; e++) {
        int rc = mesh_check(c, "hidden-area mesh", e, mesh[e].pos_ndc, mesh[e].vertex_count,
                            mesh[e].indices, mesh[e].index_count);
        if (rc) return rc;
    }
    const void *vs[2] = {mesh[0].pos_ndc, mesh[1].pos_ndc};
    size_t vb[2] = {mesh[0].vertex_count * sizeof(float[2]), mesh[1].vertex_count * sizeof(float[2])};
    const uint32_t *is[2] = {mesh[0].indices, mesh[1].indices};
    uint32_t ic[2] = {mesh[0].index_count, mesh[1].index_count};
    c->have_hidden = 0;
    int rc = upload(c, &c->hid_vb, &c->hid_ib, vb[0] + vb[1], (ic[0] + ic[1]) * sizeof(uint32_t),
                    vs, vb, is, ic, c->hid_vertex_offset, c->hid_first_index, c->hid_index_count,
                    sizeof(float[2]));
    if (!rc) c->have_hidden = 1;
    return rc;
}

/* ---- the test pattern ------------------------------------------------------ */

static void set_view(VkCommandBuffer cmd, float x, float y, float w, float h)
{
    VkViewport vp = {x, y, w, h, 0.0f, 1.0f};
    VkRect2D sc = {{(int32_t)x, (int32_t)y}, {(uint32_t)w, (uint32_t)h}};
    vkCmdSetViewport(cmd, 0, 1, &vp);
    vkCmdSetScissor(cmd, 0, 1, &sc);
}

int compositor_render_test_pattern(compositor *c, int use_hidden_mesh,
                                   compositor_fill_stats *stats)
{
    int hidden = use_hidden_mesh && c->have_hidden;
    int rc = cmd_begin(c);
    if (rc) return rc;
    vkCmdResetQueryPool(c->cmd, c->occ_pool, 0, 2);
    for (uint32_t im = 0; im < c->n_images; im++) {
        VkClearValue clear[2] = {{.color = {{0, 0, 0, 1}}}, {.depthStencil = {1.0f, 0}}};
        VkRenderPassBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO,
                                    .renderPass = c->eye_pass, .framebuffer = c->eye_fb[im],
                                    .renderArea = {{0, 0}, {c->img_w, c->img_h}},
                                    .clearValueCount = 2, .pClearValues = clear};
        vkCmdBeginRenderPass(c->cmd, &bi, VK_SUBPASS_CONTENTS_INLINE);
        for (int e = 0; e < 2; e++) {
            if (c->n_images == 2 && (uint32_t)e != im) continue;
            const uint32_t *r = c->rect[e];
            set_view(c->cmd, (float)r[0], (float)r[1], (float)r[2], (float)r[3]);
            if (hidden) {
                VkDeviceSize off = 0;
                vkCmdBindPipeline(c->cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, c->hidden_pipe);
                vkCmdBindVertexBuffers(c->cmd, 0, 1, &c->hid_vb.buf, &off);
                vkCmdBindIndexBuffer(c->cmd, c->hid_ib.buf, 0, VK_INDEX_TYPE_UINT32);
                vkCmdDrawIndexed(c->cmd, c->hid_index_count[e], 1, c->hid_first_index[e],
                                 c->hid_vertex_offset[e], 0);
            }
            /* Markers at each channel's lens centre, in the sub-rectangle's pixels. */
            const compositor_lens *l = &c->info.lens[e];
            pattern_push pp = {{(float)r[0], (float)r[1], 0, 0}, {0}, {0}, {0}};
            for (int ch = 0; ch < 3; ch++) {
                float uv[2];
                compositor_lens_forward(l, ch, l->channel[ch].center, uv, NULL);
                float *dst = ch == 0 ? &pp.m_rg[0] : ch == 1 ? &pp.m_rg[2] : &pp.m_b_rad[0];
                dst[0] = uv[0] * (float)r[2];
                dst[1] = uv[1] * (float)r[3];
            }
            float s = (float)r[3] / 1200.0f; /* scale with the eye image */
            pp.m_b_rad[2] = 6.0f * s;   /* marker radius */
            pp.m_b_rad[3] = 30.0f * s;  /* clear zone */
            pp.grid[0] = 40.0f * s;     /* line spacing */
            pp.grid[1] = 1.0f * s;      /* half width */
            pp.grid[2] = 0.02f;         /* background, linear */
            vkCmdBindPipeline(c->cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, c->pattern_pipe);
            vkCmdPushConstants(c->cmd, c->pattern_layout, VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                               sizeof pp, &pp);
            vkCmdBeginQuery(c->cmd, c->occ_pool, (uint32_t)e, c->precise_occlusion ? VK_QUERY_CONTROL_PRECISE_BIT : 0);
            vkCmdDraw(c->cmd, 3, 1, 0, 0);
            vkCmdEndQuery(c->cmd, c->occ_pool, (uint32_t)e);
        }
        vkCmdEndRenderPass(c->cmd);
    }
    if ((rc = cmd_submit_wait(c, NULL))) return rc;
    if (stats) {
        uint64_t q[2];
        VKC(vkGetQueryPoolResults(c->dev, c->occ_pool, 0, 2, sizeof q, q, sizeof q[0],
                                  VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
        stats->fragments_shaded = q[0] + q[1];
        stats->fragments_total = (uint64_t)c->rect[0][2] * c->rect[0][3] +
                                 (uint64_t)c->rect[1][2] * c->rect[1][3];
        stats->saved = stats->fragments_total
                           ? 1.0 - (double)stats->fragments_shaded / (double)stats->fragments_total
                           : 0.0;
    }
    return 0;
}

/* ---- the distortion pass --------------------------------------------------- */

static void eye_constants(const compositor *c, const pass_src *src, int e, uint32_t frame, eye_push *pc)
{
    const compositor_lens *l = &c->info.lens[e];
    const uint32_t *r = src->rect[e];
    float iw = (float)src->img_w[e], ih = (float)src->img_h[e];
    memset(pc, 0, sizeof *pc);
    pc->rect[0] = (float)r[0] / iw;
    pc->rect[1] = (float)r[1] / ih;
    pc->rect[2] = (float)r[2] / iw;
    pc->rect[3] = (float)r[3] / ih;
    pc->c_rg[0] = l->channel[0].center[0];
    pc->c_rg[1] = l->channel[0].center[1];
    pc->c_rg[2] = l->channel[1].center[0];
    pc->c_rg[3] = l->channel[1].center[1];
    pc->c_b_grow[0] = l->channel[2].center[0];
    pc->c_b_grow[1] = l->channel[2].center[1];
    pc->c_b_grow[2] = l->grow_for_undistort;
    pc->c_b_grow[3] = l->aspect;
    memcpy(pc->k_r, l->channel[0].k, sizeof pc->k_r);
    memcpy(pc->k_g, l->channel[1].k, sizeof pc->k_g);
    memcpy(pc->k_b, l->channel[2].k, sizeof pc->k_b);
    pc->misc[0] = l->r2_cutoff;
    pc->misc[1] = iw;
    pc->misc[3] = ih;
    pc->misc[2] = (float)(frame % 4096u);
    uint32_t ew = c->info.panel_width / 2;
    pc->eye_px[0] = (float)(e * ew);
    pc->eye_px[1] = 0.0f;
    pc->eye_px[2] = (float)ew;
    pc->eye_px[3] = (float)c->info.panel_height;
}

static int panel_pass_run(compositor *c, compositor_pipeline pipe, VkPipeline vk_pipe, const pass_src *src,
                          uint32_t frame_index, compositor_timing *timing);

int compositor_submit(compositor *c, compositor_pipeline pipe, uint32_t frame_index,
                      compositor_timing *timing)
{
    if (pipe == COMPOSITOR_PIPELINE_MESH && !c->have_mesh)
        return fail(c, COMPOSITOR_ERROR_ARGUMENT, "the mesh pipeline needs compositor_set_warp_mesh first");
    pass_src src;
    own_src(c, &src);
    return panel_pass_run(c, pipe, pipe == COMPOSITOR_PIPELINE_MESH ? c->mesh_pipe : c->ref_pipe, &src,
                          frame_index, timing);
}

int compositor_submit_ref_fetching(compositor *c, int channels, uint32_t frame_index,
                                   compositor_timing *timing)
{
    if (channels == 3)
        return compositor_submit(c, COMPOSITOR_PIPELINE_REFERENCE, frame_index, timing);
    if (channels < 0 || channels > 1)
        return fail(c, COMPOSITOR_ERROR_ARGUMENT, "fetched channels %d: 0, 1 or 3", channels);
    VkPipeline *vp = &c->ref_partial_pipe[channels];
    if (!*vp) {
        int32_t n = channels;
        VkSpecializationMapEntry me = {0, 0, sizeof n};
        VkSpecializationInfo si = {1, &me, sizeof n, &n};
        int rc = ref_pipeline_create(c, &si, vp);
        if (rc) return rc;
    }
    pass_src src;
    own_src(c, &src);
    return panel_pass_run(c, COMPOSITOR_PIPELINE_REFERENCE, *vp, &src, frame_index, timing);
}

/* The queue-family transfer of imported images around a pass: acquired
 * from VK_QUEUE_FAMILY_EXTERNAL before it, released back after, both in
 * SHADER_READ_ONLY_OPTIMAL (the layout the app side hands them over in). */
static void external_barriers(compositor *c, const pass_src *src, int acquire)
{
    for (int e = 0; e < 2; e++) {
        if (!src->ext[e] || (e == 1 && src->ext[1] == src->ext[0])) continue;
        VkImageMemoryBarrier b = {.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
                                  .srcAccessMask = acquire ? 0 : VK_ACCESS_SHADER_READ_BIT,
                                  .dstAccessMask = acquire ? VK_ACCESS_SHADER_READ_BIT : 0,
                                  .oldLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                                  .newLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                                  .srcQueueFamilyIndex = acquire ? VK_QUEUE_FAMILY_EXTERNAL : c->qfam,
                                  .dstQueueFamilyIndex = acquire ? c->qfam : VK_QUEUE_FAMILY_EXTERNAL,
                                  .image = src->ext[e],
                                  .subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1}};
        vkCmdPipelineBarrier(c->cmd, acquire ? VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT : VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT,
                             acquire ? VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT : VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0, 0,
                             NULL, 0, NULL, 1, &b);
    }
}

/* One panel pass: clear, both eyes with `vk_pipe` (a MESH or REFERENCE
 * pipeline, as `pipe` says) sampling src, timestamps. */
static int panel_pass_run(compositor *c, compositor_pipeline pipe, VkPipeline vk_pipe, const pass_src *src,
                          uint32_t frame_index, compositor_timing *timing)
{
    int rc = cmd_begin(c);
    if (rc) return rc;
    external_barriers(c, src, 1);
    if (c->ts_bits) vkCmdResetQueryPool(c->cmd, c->ts_pool, 0, TS_COUNT);
    ts_write(c, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, TS_START);
    VkClearValue clear = {.color = {{0, 0, 0, 1}}};
    VkRenderPassBeginInfo bi = {.sType = VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO,
                                .renderPass = c->panel_pass, .framebuffer = c->panel_fb,
                                .renderArea = {{0, 0}, {c->info.panel_width, c->info.panel_height}},
                                .clearValueCount = 1, .pClearValues = &clear};
    vkCmdBeginRenderPass(c->cmd, &bi, VK_SUBPASS_CONTENTS_INLINE);
    vkCmdBindPipeline(c->cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, vk_pipe);
    if (pipe == COMPOSITOR_PIPELINE_MESH) {
        VkDeviceSize off = 0;
        vkCmdBindVertexBuffers(c->cmd, 0, 1, &c->mesh_vb.buf, &off);
        vkCmdBindIndexBuffer(c->cmd, c->mesh_ib.buf, 0, VK_INDEX_TYPE_UINT32);
    }
    uint32_t ew = c->info.panel_width / 2;
    for (int e = 0; e < 2; e++) {
        eye_push pc;
        eye_constants(c, src, e, frame_index, &pc);
        set_view(c->cmd, (float)(e * ew), 0.0f, (float)ew, (float)c->info.panel_height);
        vkCmdBindDescriptorSets(c->cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, c->panel_layout, 0, 1,
                                &src->set[e], 0, NULL);
        vkCmdPushConstants(c->cmd, c->panel_layout,
                           VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof pc, &pc);
        if (e == 0) ts_write(c, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, TS_FIRST_DRAW);
        if (pipe == COMPOSITOR_PIPELINE_MESH)
            vkCmdDrawIndexed(c->cmd, c->mesh_index_count[e], 1, c->mesh_first_index[e],
                             c->mesh_vertex_offset[e], 0);
        else
            vkCmdDraw(c->cmd, 3 * CUTOFF_FAN_SIDES, 1, 0, 0);
    }
    ts_write(c, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, TS_LAST_DRAW);
    vkCmdEndRenderPass(c->cmd);
    external_barriers(c, src, 0);
    ts_write(c, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, TS_END);
    double wall = 0;
    if ((rc = cmd_submit_wait(c, &wall))) return rc;
    if (timing) {
        if ((rc = read_timing(c, timing))) return rc;
        timing->wall_ms = wall;
    }
    return 0;
}

int compositor_read_panel(compositor *c, uint8_t *rgba, size_t cap)
{
    size_t need = (size_t)c->info.panel_width * c->info.panel_height * 4;
    if (cap < need) return fail(c, COMPOSITOR_ERROR_ARGUMENT, "panel buffer %zu < %zu bytes", cap, need);
    int rc = cmd_begin(c);
    if (rc) return rc;
    VkBufferImageCopy bc = {.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
                            .imageExtent = {c->info.panel_width, c->info.panel_height, 1}};
    vkCmdCopyImageToBuffer(c->cmd, c->panel.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           c->readback.buf, 1, &bc);
    VkBufferMemoryBarrier b = {.sType = VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER,
                               .srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT,
                               .dstAccessMask = VK_ACCESS_HOST_READ_BIT,
                               .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                               .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
                               .buffer = c->readback.buf, .size = VK_WHOLE_SIZE};
    vkCmdPipelineBarrier(c->cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0,
                         0, NULL, 1, &b, 0, NULL);
    if ((rc = cmd_submit_wait(c, NULL))) return rc;
    memcpy(rgba, c->readback.map, need);
    return 0;
}

int compositor_copy_floor(compositor *c, int blit, compositor_timing *timing)
{
    int rc = cmd_begin(c);
    if (rc) return rc;
    if (c->ts_bits) vkCmdResetQueryPool(c->cmd, c->ts_pool, 0, TS_COUNT);
    ts_write(c, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, TS_START);
    /* WAW on the copy target from the previous floor run. */
    barrier(c->cmd, c->copy_dst.image, VK_IMAGE_ASPECT_COLOR_BIT,
            VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
            VK_ACCESS_TRANSFER_WRITE_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
            VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT);
    ts_write(c, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, TS_FIRST_DRAW);
    if (blit) {
        /* An equal-size blit: on lavapipe a draw through the rasteriser,
         * the floor the issue names. */
        int32_t w = (int32_t)c->info.panel_width, h = (int32_t)c->info.panel_height;
        VkImageBlit ib = {.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
                          .srcOffsets = {{0, 0, 0}, {w, h, 1}},
                          .dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
                          .dstOffsets = {{0, 0, 0}, {w, h, 1}}};
        vkCmdBlitImage(c->cmd, c->panel.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                       c->copy_dst.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &ib,
                       VK_FILTER_LINEAR);
    } else {
        VkImageCopy ic = {.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
                          .dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
                          .extent = {c->info.panel_width, c->info.panel_height, 1}};
        vkCmdCopyImage(c->cmd, c->panel.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                       c->copy_dst.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &ic);
    }
    ts_write(c, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, TS_LAST_DRAW);
    ts_write(c, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, TS_END);
    double wall = 0;
    if ((rc = cmd_submit_wait(c, &wall))) return rc;
    if (timing) {
        if ((rc = read_timing(c, timing))) return rc;
        timing->wall_ms = wall;
    }
    return 0;
}

/* ---- LeakSanitizer ----------------------------------------------------------
 * Under SAN=1 the Vulkan loader, Mesa (lavapipe, LLVM) and the validation
 * layer keep allocations of their own until exit; the suppressions for them
 * live in tests/compositor/lsan.supp, embedded by the build, and are handed
 * to LSan here (this file is linked into every compositor program). */
__attribute__((visibility("default"))) const char *__lsan_default_suppressions(void);
__attribute__((visibility("default"))) const char *__lsan_default_suppressions(void)
{
    return compositor_lsan_supp;
}

/* ThreadSanitizer: lavapipe's threads race among themselves in ways TSan
 * cannot follow (tests/compositor/tsan.supp has the report); only its own
 * frames are suppressed. */
__attribute__((visibility("default"))) const char *__tsan_default_suppressions(void);
__attribute__((visibility("default"))) const char *__tsan_default_suppressions(void)
{
    return compositor_tsan_supp;
}

/* ---- app-provided eye images ----------------------------------------------- */

int compositor_upload_eye(compositor *c, int eye, const uint8_t *rgba, size_t stride)
{
    if (eye < 0 || eye > 1 || !rgba)
        return fail(c, COMPOSITOR_ERROR_ARGUMENT, "compositor_upload_eye: bad eye or data");
    const uint32_t *r = c->rect[eye];
    if (stride < (size_t)r[2] * 4)
        return fail(c, COMPOSITOR_ERROR_ARGUMENT, "compositor_upload_eye: stride %zu < %u bytes",
                    stride, r[2] * 4);
    /* The staging buffer lives as long as the compositor: a new one per
     * frame cost page faults and zeroing of its megabytes every time. */
    cbuffer *st = &c->staging[eye];
    int rc = 0;
    if (!st->buf &&
        (rc = buffer_create(c, (VkDeviceSize)r[2] * r[3] * 4, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, 0, st))) {
        buffer_destroy(c, st);
        return rc;
    }
    if (stride == (size_t)r[2] * 4)
        memcpy(st->map, rgba, (size_t)r[2] * r[3] * 4);
    else
        for (uint32_t y = 0; y < r[3]; y++)
            memcpy((uint8_t *)st->map + (size_t)y * r[2] * 4, rgba + y * stride, (size_t)r[2] * 4);
    VkImage img = c->eye_img[c->n_images == 2 ? eye : 0].image;
    if (!(rc = cmd_begin(c))) {
        barrier(c->cmd, img, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_ACCESS_SHADER_READ_BIT,
                VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT,
                VK_PIPELINE_STAGE_TRANSFER_BIT);
        VkBufferImageCopy bc = {.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
                                .imageOffset = {(int32_t)r[0], (int32_t)r[1], 0},
                                .imageExtent = {r[2], r[3], 1}};
        vkCmdCopyBufferToImage(c->cmd, st->buf, img, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &bc);
        barrier(c->cmd, img, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_ACCESS_TRANSFER_WRITE_BIT,
                VK_ACCESS_SHADER_READ_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT);
        rc = cmd_submit_wait(c, NULL);
    }
    return rc;
}

void compositor_get_vk_handles(const compositor *c, compositor_vk_handles *out)
{
    memset(out, 0, sizeof *out);
    out->instance = c->instance;
    out->physical_device = c->phys;
    out->device = c->dev;
    out->queue = c->queue;
    out->queue_family = c->qfam;
    out->eye_image[0] = c->eye_img[0].image;
    out->eye_image[1] = c->eye_img[c->n_images == 2 ? 1 : 0].image;
    out->eye_format = VK_FORMAT_R8G8B8A8_SRGB;
    out->panel_image = c->panel.image;
}

/* ---- app images imported from an fd (VK_KHR_external_memory_fd) ------------ */

struct compositor_image {
    VkImage image;
    VkDeviceMemory mem;
    VkImageView view;
    VkDescriptorSet set;
    uint32_t w, h;
};

#define COMPOSITOR_IMPORTS_MAX 32 /* descriptor sets in the import pool */

int compositor_device_uuid(const compositor *c, uint8_t uuid[VK_UUID_SIZE])
{
    if (!c->can_import) return fail((compositor *)c, COMPOSITOR_ERROR_ARGUMENT, "%s has no VK_KHR_external_memory_fd",
                                    c->device_name);
    memcpy(uuid, c->device_uuid, VK_UUID_SIZE);
    return 0;
}

void compositor_image_destroy(compositor *c, compositor_image *im)
{
    if (!im) return;
    if (im->set) vkFreeDescriptorSets(c->dev, c->import_pool, 1, &im->set);
    if (im->view) vkDestroyImageView(c->dev, im->view, NULL);
    if (im->image) vkDestroyImage(c->dev, im->image, NULL);
    if (im->mem) vkFreeMemory(c->dev, im->mem, NULL);
    free(im);
}

int compositor_import_image(compositor *c, const compositor_import_info *ii, compositor_image **out)
{
    *out = NULL;
    if (!c->can_import) return fail(c, COMPOSITOR_ERROR_ARGUMENT, "%s cannot import memory", c->device_name);
    if (!c->import_pool) {
        VkDescriptorPoolSize ps = {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, COMPOSITOR_IMPORTS_MAX};
        VkDescriptorPoolCreateInfo pi = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO,
                                         .flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT,
                                         .maxSets = COMPOSITOR_IMPORTS_MAX, .poolSizeCount = 1, .pPoolSizes = &ps};
        VKC(vkCreateDescriptorPool(c->dev, &pi, NULL, &c->import_pool));
    }
    compositor_image *im = calloc(1, sizeof *im);
    if (!im) return fail(c, COMPOSITOR_ERROR_VULKAN, "out of memory");
    im->w = ii->width;
    im->h = ii->height;
    /* The same image the exporter made (same create parameters: the layout
     * of the memory follows from them), bound to the imported memory. */
    VkExternalMemoryImageCreateInfo ei = {.sType = VK_STRUCTURE_TYPE_EXTERNAL_MEMORY_IMAGE_CREATE_INFO,
                                          .handleTypes = VK_EXTERNAL_MEMORY_HANDLE_TYPE_OPAQUE_FD_BIT};
    VkImageCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO, .pNext = &ei, .flags = ii->flags,
                            .imageType = VK_IMAGE_TYPE_2D, .format = ii->format,
                            .extent = {ii->width, ii->height, 1}, .mipLevels = ii->mip_levels,
                            .arrayLayers = ii->array_layers, .samples = VK_SAMPLE_COUNT_1_BIT,
                            .tiling = VK_IMAGE_TILING_OPTIMAL, .usage = ii->usage,
                            .sharingMode = VK_SHARING_MODE_EXCLUSIVE, .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED};
    VkResult r = vkCreateImage(c->dev, &ci, NULL, &im->image);
    VkMemoryRequirements mr = {0};
    if (r == VK_SUCCESS) vkGetImageMemoryRequirements(c->dev, im->image, &mr);
    uint32_t type = 0;
    int consumed = 0;
    int rc = r == VK_SUCCESS ? find_memory(c, mr.memoryTypeBits, 0, 0, &type) : 0;
    if (r == VK_SUCCESS && !rc) {
        VkImportMemoryFdInfoKHR fi = {.sType = VK_STRUCTURE_TYPE_IMPORT_MEMORY_FD_INFO_KHR,
                                      .handleType = VK_EXTERNAL_MEMORY_HANDLE_TYPE_OPAQUE_FD_BIT, .fd = ii->fd};
        VkMemoryAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO, .pNext = &fi,
                                   .allocationSize = ii->size > mr.size ? ii->size : mr.size, .memoryTypeIndex = type};
        r = vkAllocateMemory(c->dev, &ai, NULL, &im->mem); /* owns the fd from here */
        consumed = r == VK_SUCCESS;
    }
    if (r == VK_SUCCESS && !rc) r = vkBindImageMemory(c->dev, im->image, im->mem, 0);
    if (r == VK_SUCCESS && !rc) {
        VkImageViewCreateInfo vi = {.sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO, .image = im->image,
                                    .viewType = VK_IMAGE_VIEW_TYPE_2D, .format = ii->format,
                                    .subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1}};
        r = vkCreateImageView(c->dev, &vi, NULL, &im->view);
    }
    if (r == VK_SUCCESS && !rc) {
        VkDescriptorSetAllocateInfo dai = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO,
                                           .descriptorPool = c->import_pool, .descriptorSetCount = 1,
                                           .pSetLayouts = &c->dsl};
        r = vkAllocateDescriptorSets(c->dev, &dai, &im->set);
    }
    if (r != VK_SUCCESS || rc) {
        if (!consumed) close(ii->fd);
        compositor_image_destroy(c, im);
        return rc ? rc : fail(c, COMPOSITOR_ERROR_VULKAN, "importing a %ux%u image: %s (%d)", ii->width, ii->height,
                              vk_result_name(r), (int)r);
    }
    VkDescriptorImageInfo dii = {c->sampler, im->view, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkWriteDescriptorSet w = {.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET, .dstSet = im->set, .dstBinding = 0,
                              .descriptorCount = 1, .descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                              .pImageInfo = &dii};
    vkUpdateDescriptorSets(c->dev, 1, &w, 0, NULL);
    *out = im;
    return 0;
}

int compositor_submit_images(compositor *c, compositor_pipeline pipe, compositor_image *const eye[2],
                             const uint32_t rect[2][4], uint32_t frame_index)
{
    if (pipe == COMPOSITOR_PIPELINE_MESH && !c->have_mesh)
        return fail(c, COMPOSITOR_ERROR_ARGUMENT, "the mesh pipeline needs compositor_set_warp_mesh first");
    pass_src src;
    memset(&src, 0, sizeof src);
    for (int e = 0; e < 2; e++) {
        if (!eye[e] || rect[e][0] + rect[e][2] > eye[e]->w || rect[e][1] + rect[e][3] > eye[e]->h)
            return fail(c, COMPOSITOR_ERROR_ARGUMENT, "compositor_submit_images: eye %d: no image or rect outside it", e);
        src.set[e] = eye[e]->set;
        src.img_w[e] = eye[e]->w;
        src.img_h[e] = eye[e]->h;
        memcpy(src.rect[e], rect[e], sizeof src.rect[e]);
        src.ext[e] = eye[e]->image;
    }
    return panel_pass_run(c, pipe, pipe == COMPOSITOR_PIPELINE_MESH ? c->mesh_pipe : c->ref_pipe, &src,
                          frame_index, NULL);
}
