/*
 * xr_compositor: the only file that knows layer/compositor's API, so its churn
 * touches one file. The runtime hands it the two eye images of a projection
 * layer as host RGBA8 (sRGB-encoded) rows; it uploads them into the
 * compositor's eye images, runs the distortion pass into the 2160x1200-style
 * panel image and can read the panel back (HMD_XR_DUMP_PNG).
 *
 * Why host rows: the compositor owns its VkInstance and VkDevice, the app
 * owns its own, and lavapipe has one queue per device. Copying the
 * released swapchain image on the app's queue into a host-visible buffer
 * (a frame slot, xr_present.h) and uploading that into the compositor's
 * device needs no external-memory support, no cross-device semaphores and
 * no use of the app's device by the compositor; on lavapipe "device memory"
 * is host memory, so the copy is a memcpy either way. That is the fallback:
 * where the app's device exports its memory (VK_KHR_external_memory_fd) and
 * the compositor's is the same driver and device, the swapchain images are
 * imported into the compositor's device and sampled there (xr_comp_import,
 * xr_comp_submit_images; xr_present.h says when), no copy at all.
 *
 * When compositor_create fails (no Vulkan device for it) the adapter falls
 * back to a CPU blit of both eyes side by side into a panel-sized buffer, so
 * frames are still "composited" and counted (and it says so on stderr).
 * HMD_XR_COMPOSITOR=copy picks that path on purpose (the runtime's own cost
 * without the distortion pass); =mesh or =per-pixel picks the distortion
 * pipeline, by default compositor_default_pipeline() (per-pixel on lavapipe,
 * where it is exact and cheaper, and needs no mesh build).
 * Thread rules: one thread at a time: the compositor thread (xr_present.h)
 * makes, uses and (after it stops) dumps it.
 */
#ifndef HMD_XR_COMPOSITOR_H
#define HMD_XR_COMPOSITOR_H

#include <stddef.h>
#include <stdint.h>

#include <vulkan/vulkan.h>

struct vive_device_desc;

typedef struct xr_comp_info {
    const struct vive_device_desc *desc; /* lenses and panel size */
    uint32_t eye_width, eye_height;      /* the eye images' size */
    const char *device_name;             /* Vulkan device substring, NULL: compositor's choice */
    int validation;                      /* 1: VK_LAYER_KHRONOS_validation on its device */
} xr_comp_info;

typedef struct xr_comp xr_comp;

int xr_comp_create(const xr_comp_info *info, xr_comp **out, char *err, size_t cap);
/* Validation messages counted on the compositor's device (0: off). */
uint32_t xr_comp_destroy(xr_comp *c);
uint32_t xr_comp_validation_messages(const xr_comp *c);
void xr_comp_eye_size(const xr_comp *c, uint32_t *w, uint32_t *h);
void xr_comp_panel_size(const xr_comp *c, uint32_t *w, uint32_t *h);
const char *xr_comp_backend(const xr_comp *c);
/* "mesh", "per-pixel" or "copy": what xr_comp_submit draws with. */
const char *xr_comp_pipeline(const xr_comp *c);
/* Composites one frame: eye images of eye_width x eye_height, stride bytes/row. */
int xr_comp_submit(xr_comp *c, const uint8_t *const rgba[2], const size_t stride[2],
                   uint32_t frame_index, char *err, size_t cap);
/* Writes the last composited panel as PNG; *lit_share: share of pixels that are
 * not black (the "is it blank" check). */
int xr_comp_dump_png(xr_comp *c, const char *path, double *lit_share, char *err, size_t cap);

/* The shared path: the app's image memory (an OPAQUE_FD export) imported
 * into the compositor's device and sampled there. */
typedef struct xr_comp_import_info {
    int fd;
    VkDeviceSize size;
    VkFormat format;
    uint32_t width, height, mip_levels, array_layers;
    VkImageUsageFlags usage;
    VkImageCreateFlags flags;
} xr_comp_import_info;
typedef struct xr_comp_image xr_comp_image;
/* 1 when the compositor can import from a device named by these properties
 * (same name, vendor, device and driver version: the same driver here). */
int xr_comp_can_import(const xr_comp *c, const VkPhysicalDeviceProperties *app_device);
/* fd is dup'd: the caller keeps its own. */
int xr_comp_import(xr_comp *c, const xr_comp_import_info *info, xr_comp_image **out, char *err, size_t cap);
void xr_comp_image_free(xr_comp *c, xr_comp_image *im);
int xr_comp_submit_images(xr_comp *c, xr_comp_image *const eye[2], const uint32_t rect[2][4], uint32_t frame_index,
                          char *err, size_t cap);

#endif
