/*
 * compositor: the lens-distortion pass in Vulkan (issue 6).
 *
 * Takes two eye images an app rendered and warps them onto the panel through
 * the lens model of PROTOCOL.md 4, one map per colour channel (chromatic
 * aberration is three maps). Runs headless (no window, no swapchain): it
 * renders into an offscreen panel image and reads it back, so it works on
 * Mesa lavapipe as on any Vulkan 1.1 GPU.
 *
 * Two pipelines draw the same thing:
 *   COMPOSITOR_PIPELINE_MESH       a warp mesh per eye, each vertex carrying
 *                                  three UV sets (R, G, B sampled separately).
 *   COMPOSITOR_PIPELINE_REFERENCE  a fragment shader that evaluates the lens
 *                                  polynomial per pixel and per channel, black
 *                                  past undistort_r2_cutoff: the accuracy
 *                                  reference the mesh is measured against.
 *                                  It draws a fan around the cutoff discs
 *                                  (shaders/cutoff_fan.vert): the clear is
 *                                  the black past them.
 * Both sample each channel with a gather of that channel and a four-tap
 * linear filter in the shader (shaders/compositor_common.glsl says why).
 * Both eyes are drawn in one render pass in one command buffer.
 *
 * Coordinates. Panel: x right, y down (Vulkan framebuffer), the left eye on
 * the panel's left half. Per eye, u,v in [0,1] over that eye's half (v = 0 at
 * the top row) and p = (2u - 1, (2v - 1)/aspect) as PROTOCOL.md 4; a warp
 * vertex's pos_ndc is (2u - 1, 2v - 1) (eye-local NDC). Texture uv is [0,1]
 * over the eye's sampled sub-rectangle, v = 0 at its top row.
 *
 * Colour. Eye images are VK_FORMAT_R8G8B8A8_SRGB, so sampling returns linear
 * values (the filter runs in linear light). The panel image is
 * VK_FORMAT_R8G8B8A8_UNORM and the fragment shaders encode sRGB themselves,
 * then add the screen-space dither of Valve's "Advanced VR Rendering" (GDC
 * 2015) before the 8-bit store: with an _SRGB target the hardware would
 * encode after the shader, and the dither would be added in linear light,
 * where one output code is not one step. Panel bytes are therefore sRGB.
 *
 * Errors: functions returning int give 0 on success and a negative
 * COMPOSITOR_ERROR_* with a message in compositor_last_error().
 * Thread rules: one thread at a time per compositor; compositors are
 * independent. Every call that submits work waits for it (no overlap yet).
 */
#ifndef HMD_COMPOSITOR_H
#define HMD_COMPOSITOR_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define COMPOSITOR_ERROR_NO_DEVICE (-1)   /* no Vulkan instance/device: callers may skip */
#define COMPOSITOR_ERROR_VULKAN (-2)      /* a Vulkan call failed (VkResult in the message) */
#define COMPOSITOR_ERROR_ARGUMENT (-3)
#define COMPOSITOR_ERROR_NO_VALIDATION (-4) /* validation asked for, layer not installed */

/* One colour channel's lens map (PROTOCOL.md 4): centre and k1..k4 (k4 = 0 for DPOLY3). */
typedef struct compositor_lens_channel {
    float center[2];
    float k[4];
} compositor_lens_channel;

/* One eye's lens model. */
typedef struct compositor_lens {
    compositor_lens_channel channel[3]; /* red, green, blue */
    float grow_for_undistort;
    float r2_cutoff;                    /* undistort_r2_cutoff: black past it */
    float aspect;                       /* eye aspect x over y (0.9 on the Vive) */
} compositor_lens;

/* The driver's description (driver/vive/vive_config.h) -> the compositor's. */
struct vive_eye;
void compositor_lens_from_vive(const struct vive_eye *eye, double aspect_x_over_y,
                               compositor_lens *out);

/* PROTOCOL.md 4 forward map for one channel: panel p -> texture uv. Past the
 * cutoff the distortion factor d(r^2) continues along its tangent (C1), so
 * mesh vertices there stay finite and cells straddling the cutoff interpolate
 * a smooth map; *inside is 0 past the cutoff (the pass draws black there). */
void compositor_lens_forward(const compositor_lens *lens, int channel, const float p[2],
                             float uv[2], int *inside);

/* A warp-mesh vertex. The optics module (driver/optics) will produce these. */
typedef struct compositor_warp_vertex {
    float pos_ndc[2];  /* eye-local NDC, see Coordinates */
    float uv_r[2];
    float uv_g[2];
    float uv_b[2];
} compositor_warp_vertex;

/* One eye's warp mesh: triangles (uint32 indices). Plain arrays, caller-owned. */
typedef struct compositor_warp_mesh {
    const compositor_warp_vertex *vertices;
    uint32_t vertex_count;
    const uint32_t *indices;
    uint32_t index_count;
} compositor_warp_mesh;

/* One eye's hidden-area mesh, in the eye image's NDC (x right, y down, over the
 * sampled sub-rectangle): triangles covering what the lens never shows. */
typedef struct compositor_hidden_mesh {
    const float (*pos_ndc)[2];
    uint32_t vertex_count;
    const uint32_t *indices;
    uint32_t index_count;
} compositor_hidden_mesh;

/*
 * REFERENCE MESH BUILDERS, compositor-local and temporary: used only until
 * driver/optics provides the warp and hidden-area meshes (the lead swaps
 * them). They allocate; free with the matching _free.
 */
typedef struct compositor_owned_warp_mesh {
    compositor_warp_vertex *vertices;
    uint32_t vertex_count;
    uint32_t *indices;
    uint32_t index_count;
} compositor_owned_warp_mesh;

/* grid x grid cells over the eye, uv from compositor_lens_forward; cells
 * wholly past the cutoff for all channels are left out. 0 or -1 (ENOMEM/args). */
int compositor_ref_warp_mesh_build(const compositor_lens *lens, uint32_t grid,
                                   compositor_owned_warp_mesh *out);
void compositor_ref_warp_mesh_free(compositor_owned_warp_mesh *m);

/* Sets both eyes' warp and hidden-area meshes from the driver's optics
 * (driver/optics, built from the headset's config: ~1 s per eye). 0 on
 * success, else a message in err. *grid_out gets the warp grid chosen.
 * grid_out NULL: the hidden-area meshes only, no warp mesh built (for the
 * per-pixel pipeline; milliseconds instead of seconds). */
struct vive_device_desc;
struct compositor;
int compositor_set_driver_meshes(struct compositor *c, const struct vive_device_desc *desc,
                                 uint32_t *grid_out, char *err, size_t err_cap);
static inline compositor_warp_mesh compositor_warp_mesh_view(const compositor_owned_warp_mesh *m)
{
    compositor_warp_mesh v = {m->vertices, m->vertex_count, m->indices, m->index_count};
    return v;
}

typedef struct compositor_owned_hidden_mesh {
    float (*pos_ndc)[2];
    uint32_t vertex_count;
    uint32_t *indices;
    uint32_t index_count;
} compositor_owned_hidden_mesh;

/* A traced boundary: from the lens centre, `rays` directions out to the eye's
 * panel edge or the r^2 cutoff, mapped to texture space (the farthest of the
 * three channels), pushed out by margin_px eye-image pixels; the mesh is the
 * ring between that polygon and far outside. eye_w/h: the eye image size. */
int compositor_ref_hidden_mesh_build(const compositor_lens *lens, uint32_t rays,
                                     uint32_t eye_w, uint32_t eye_h, float margin_px,
                                     compositor_owned_hidden_mesh *out);
void compositor_ref_hidden_mesh_free(compositor_owned_hidden_mesh *m);
static inline compositor_hidden_mesh
compositor_hidden_mesh_view(const compositor_owned_hidden_mesh *m)
{
    compositor_hidden_mesh v = {(const float (*)[2])m->pos_ndc, m->vertex_count, m->indices,
                                m->index_count};
    return v;
}

/* Geometric error of a warp mesh against the exact forward map, sampled at
 * every panel pixel centre of one eye where all three channels are inside the
 * cutoff: |interpolated uv - exact uv| converted to panel pixels through the
 * local Jacobian of the map. Max and 99th percentile over pixels and channels. */
int compositor_warp_mesh_error(const compositor_lens *lens, const compositor_warp_mesh *mesh,
                               uint32_t eye_w_px, uint32_t eye_h_px, uint32_t eye_tex_w,
                               uint32_t eye_tex_h, double *max_px, double *p99_px);

typedef enum compositor_eye_layout {
    COMPOSITOR_EYES_SEPARATE = 0,      /* two images, one per eye */
    COMPOSITOR_EYES_SIDE_BY_SIDE = 1   /* one image 2*eye_width wide, left eye left */
} compositor_eye_layout;

typedef enum compositor_pipeline {
    COMPOSITOR_PIPELINE_MESH = 0,
    COMPOSITOR_PIPELINE_REFERENCE = 1
} compositor_pipeline;

/* A zeroed struct plus the lenses and sizes is a sensible default. */
typedef struct compositor_create_info {
    compositor_lens lens[2];         /* left, right */
    uint32_t panel_width;            /* both eyes; e.g. 2 * eye_width_px */
    uint32_t panel_height;
    uint32_t eye_width, eye_height;  /* eye image (render target) size per eye */
    compositor_eye_layout layout;
    /* Sampled sub-rectangle per eye, in pixels of its image; all zero = the
     * eye's whole image (its half for SIDE_BY_SIDE). */
    uint32_t rect[2][4];             /* x, y, w, h */
    int enable_validation;           /* 1: require VK_LAYER_KHRONOS_validation */
    int quiet;                       /* 1: do not print validation messages */
    const char *device_name;         /* substring of the device to pick; NULL = env
                                        HMD_VK_DEVICE, else first GPU, else CPU */
} compositor_create_info;

typedef struct compositor compositor;

/* Creates the device, the images and pipelines; no mesh set yet (the
 * MESH pipeline needs compositor_set_warp_mesh). err gets the message. */
int compositor_create(const compositor_create_info *info, compositor **out, char *err,
                      size_t err_cap);
/* Destroys everything; returns the number of validation messages (warnings
 * and errors) over the compositor's life, including the object-leak reports
 * validation makes at vkDestroyDevice/vkDestroyInstance. NULL is a no-op (0). */
uint32_t compositor_destroy(compositor *c);

const char *compositor_last_error(const compositor *c);
const char *compositor_device_name(const compositor *c);

/* The pipeline to draw with on this device: the cheaper one where it is
 * measured, both being within the optics' warp error of each other.
 *   CPU device (lavapipe): COMPOSITOR_PIPELINE_REFERENCE. It is exact and
 *     costs less than the driver's mesh (hmd-composite --bench, 2160x1200:
 *     per-pixel 0.7-0.85x the mesh's time): on a CPU rasteriser a fine mesh's
 *     small triangles shade their edge blocks twice, which costs more than
 *     the polynomial; and it needs no mesh, so no ~1 s per eye mesh build.
 *   Any GPU: COMPOSITOR_PIPELINE_MESH (the talk's choice: interpolated UVs,
 *     no per-pixel polynomial). Not measured here: no GPU on this machine.
 * HMD_XR_COMPOSITOR / hmd-composite's --mesh and --reference override it. */
compositor_pipeline compositor_default_pipeline(const compositor *c);
/* "mesh" or "per-pixel". */
const char *compositor_pipeline_name(compositor_pipeline p);
/* Validation messages counted so far (0 when validation is off). */
uint32_t compositor_validation_messages(const compositor *c);

/* Uploads both eyes' warp meshes (copied; the arrays may be freed after). */
int compositor_set_warp_mesh(compositor *c, const compositor_warp_mesh mesh[2]);
/* Hidden-area meshes for the compositor's own rendering (the test pattern). */
int compositor_set_hidden_mesh(compositor *c, const compositor_hidden_mesh mesh[2]);

/* Fill statistics of a render into the eye images (occlusion queries count
 * the fragments that passed the hidden-area stencil; the pattern shader uses
 * early fragment tests, so that is the number shaded). */
typedef struct compositor_fill_stats {
    uint64_t fragments_shaded;  /* both eyes */
    uint64_t fragments_total;   /* sub-rectangle pixels of both eyes */
    double saved;               /* 1 - shaded/total */
} compositor_fill_stats;

/* Renders the test pattern (grid, coloured lines every 5th, a marker disc per
 * channel at that channel's lens centre) into the eye images, with the
 * hidden-area stencil pre-pass when use_hidden_mesh and a mesh is set. */
int compositor_render_test_pattern(compositor *c, int use_hidden_mesh,
                                   compositor_fill_stats *stats);

/* Copies an app's eye image (RGBA8, sRGB-encoded, the sub-rectangle's size,
 * stride bytes per row) into eye `eye`'s sampled sub-rectangle. */
int compositor_upload_eye(compositor *c, int eye, const uint8_t *rgba, size_t stride);

/* The Vulkan objects, for a caller that renders into the eye images itself
 * (the OpenXR layer later). Include <vulkan/vulkan.h> before this header to
 * get it. Contract: between compositor calls the eye images are in
 * VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, format eye_format (sRGB); a
 * caller that writes them leaves them so, with its work finished (fence)
 * before compositor_submit. eye_image[1] == eye_image[0] for side by side. */
#ifdef VK_VERSION_1_0
typedef struct compositor_vk_handles {
    VkInstance instance;
    VkPhysicalDevice physical_device;
    VkDevice device;
    VkQueue queue;
    uint32_t queue_family;
    VkImage eye_image[2];
    VkFormat eye_format;
    VkImage panel_image;      /* VK_FORMAT_R8G8B8A8_UNORM, TRANSFER_SRC_OPTIMAL after a submit */
} compositor_vk_handles;
void compositor_get_vk_handles(const compositor *c, compositor_vk_handles *out);

/* An app's image shared with the compositor's device (VK_KHR_external_memory_fd,
 * OPAQUE_FD, same device UUID), sampled by the pass directly: no copy. The
 * compositor enables the extension where its device offers it. */
typedef struct compositor_image compositor_image;
typedef struct compositor_import_info {
    int fd;                     /* vkGetMemoryFdKHR's (a dup): the import owns it, closed on failure */
    VkDeviceSize size;          /* the exported allocation's size */
    VkFormat format;            /* sampled through a view of this format */
    uint32_t width, height, mip_levels, array_layers;
    VkImageUsageFlags usage;    /* as the exporter made it (SAMPLED among them) */
    VkImageCreateFlags flags;
} compositor_import_info;
/* 0 and the device's UUID when it can import (compare with the app's). */
int compositor_device_uuid(const compositor *c, uint8_t uuid[VK_UUID_SIZE]);
int compositor_import_image(compositor *c, const compositor_import_info *info, compositor_image **out);
void compositor_image_destroy(compositor *c, compositor_image *im);
/* The distortion pass on two imported images (array layer 0), each eye's
 * sub-rectangle x, y, w, h in its pixels. The images are acquired from
 * VK_QUEUE_FAMILY_EXTERNAL in SHADER_READ_ONLY_OPTIMAL and released back to
 * it in that layout; the exporter releases and re-acquires them on its side.
 * Waits, as compositor_submit. */
int compositor_submit_images(compositor *c, compositor_pipeline pipe, compositor_image *const eye[2],
                             const uint32_t rect[2][4], uint32_t frame_index);
#endif

/* GPU timing of one submission, from timestamp queries (the talk's
 * performance queries), in ms. `valid` is 0 when the queue has no timestamps.
 * Four timestamps: TOP_OF_PIPE at the start, TOP_OF_PIPE before the first
 * draw, BOTTOM_OF_PIPE after the last draw and at the end. gpu_ms is the
 * figure to compare across devices. The split is only as good as the
 * driver's stage semantics: on lavapipe a timestamp inside a render pass is
 * the latest over llvmpipe's tiles, so nearly all of the pass shows up as
 * idle_before_ms there; on GPUs the split is what the talk describes. */
typedef struct compositor_timing {
    int valid;
    double gpu_ms;             /* first to last timestamp of the command buffer */
    double pass_ms;            /* first draw begins -> last draw done */
    double idle_before_ms;     /* command buffer start -> first draw (load/clear, barriers) */
    double idle_after_ms;      /* last draw done -> end (store, transitions) */
    double wall_ms;            /* host: submit -> fence signalled */
} compositor_timing;

/* Runs the distortion pass into the panel image and waits. frame_index seeds
 * the dither (0 = the static pattern the tests use). timing may be NULL. */
int compositor_submit(compositor *c, compositor_pipeline pipe, uint32_t frame_index,
                      compositor_timing *timing);
/* The panel image as RGBA8 sRGB rows, panel_width*4 bytes each (cap >= w*h*4). */
int compositor_read_panel(compositor *c, uint8_t *rgba, size_t cap);
/* The floor: the panel image copied (same size, same bytes) into a second
 * image, timed the same way (pass_ms = the copy): blit 1 an equal-size
 * vkCmdBlitImage (the floor issue 6 names; on lavapipe a rasterised draw),
 * blit 0 vkCmdCopyImage (on lavapipe a memcpy). */
int compositor_copy_floor(compositor *c, int blit, compositor_timing *timing);
void compositor_panel_size(const compositor *c, uint32_t *w, uint32_t *h);

/* Test hook: creates one VkSampler and never destroys it, so a test can show
 * that validation's object tracker reports leaks at vkDestroyDevice. */
int compositor_debug_leak_object(compositor *c);
/* Test hook: how long each wait for the device may take (default 30 s), so
 * a test can make a submission outlast it. */
void compositor_debug_set_fence_timeout(compositor *c, uint64_t ns);

/* A new or truncated file for writing at path, never through a symlink
 * (O_NOFOLLOW); NULL with err. */
FILE *compositor_create_file(const char *path, const char *mode, char *err, size_t err_cap);
/* PNG output (libpng), RGBA8 in, RGB8 written, through compositor_create_file.
 * 0 or -1 with err. */
int compositor_write_png(const char *path, const uint8_t *rgba, uint32_t w, uint32_t h,
                         char *err, size_t err_cap);
/* Per-pixel max channel difference of two RGBA8 images; max and p99 over
 * pixels with mask (NULL = all) nonzero; diff_rgba (may be NULL) gets
 * |a - b| * gain per channel, alpha 255. */
void compositor_image_diff(const uint8_t *a, const uint8_t *b, uint32_t w, uint32_t h,
                           const uint8_t *mask, int gain, uint8_t *diff_rgba, int *max_out,
                           int *p99_out);
/* Image-measured displacement of a against ref, in pixels: at each pixel and
 * channel where ref's gradient is at least min_grad codes per pixel (edges),
 * |a - ref| / |grad ref|, the shift that explains the difference to first
 * order. Max and p99 over those samples; -1 when there are none. This is how
 * an 8-bit image comparison is stated in the optics issue's units (panel px). */
int compositor_image_displacement(const uint8_t *a, const uint8_t *ref, uint32_t w, uint32_t h,
                                  const uint8_t *mask, int min_grad, double *max_px,
                                  double *p99_px);
/* 1 where all three channels are inside the cutoff by margin_px panel pixels
 * (both eyes side by side, panel_w x panel_h), 0 elsewhere. malloc'd. */
uint8_t *compositor_valid_mask(const compositor_lens lens[2], uint32_t panel_w,
                               uint32_t panel_h, float margin_px);

/* Under AddressSanitizer only (a no-op otherwise): the Vulkan loader
 * dlcloses the driver and the layer at vkDestroyInstance, and LeakSanitizer
 * cannot name the module of an allocation made by an unloaded library, so
 * tests/compositor/lsan.supp could not match it ("<unknown module>").
 * Pinning lavapipe and the validation layer (RTLD_NODELETE) keeps their
 * names, and their dependencies', in the report. compositor_create calls it;
 * a test that creates a Vulkan instance some other way (the OpenXR
 * runtime's xrCreateVulkanInstanceKHR) calls it first. */
void compositor_pin_driver_libraries(void);

/* The bench (bench_compositor.c): mesh grids 8..128, the reference pipeline
 * (and its cost split: the same pass reading 0 and 1 of its 3 channels) and
 * the copy floor on one Vive-sized compositor; writes out_dir/compositor.csv
 * and prints a table. 0 on success. */
int bench_compositor(const char *out_dir);

#endif
