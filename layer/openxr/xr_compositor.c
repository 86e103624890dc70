#include "xr_compositor.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "compositor.h"
#include "vive/vive_config.h"


struct xr_comp {
    compositor *c;          /* NULL: CPU fallback */
    uint32_t eye_w, eye_h, panel_w, panel_h;
    uint8_t *cpu_panel;     /* fallback panel, RGBA */
    uint32_t *cpu_col;      /* fallback: the eye column of each panel-half column */
    compositor_pipeline pipe;
    int have_frame;
};

/* The driver's meshes (driver/optics): the warp grid chosen for 0.5 panel
 * pixels from this headset's lens config, culled to what a lens shows. */
static int set_meshes(xr_comp *x, const vive_device_desc *desc, char *err, size_t cap)
{
    uint32_t grid = 0;
    /* The per-pixel pass needs no warp mesh: skip its ~1 s per eye build. */
    return compositor_set_driver_meshes(x->c, desc, x->pipe == COMPOSITOR_PIPELINE_MESH ? &grid : NULL,
                                        err, cap);
}

/* HMD_XR_COMPOSITOR, read when the compositor is made; any other value is
 * reported and ignored. */
typedef enum xr_comp_mode { XR_COMP_DEFAULT, XR_COMP_COPY, XR_COMP_MESH, XR_COMP_PER_PIXEL } xr_comp_mode;

static xr_comp_mode comp_mode_from_env(void)
{
    const char *v = getenv("HMD_XR_COMPOSITOR");
    if (!v || !*v) return XR_COMP_DEFAULT;
    if (!strcmp(v, "copy")) return XR_COMP_COPY;
    if (!strcmp(v, "mesh")) return XR_COMP_MESH;
    if (!strcmp(v, "per-pixel")) return XR_COMP_PER_PIXEL;
    fprintf(stderr, "libhmd openxr: HMD_XR_COMPOSITOR=%s ignored (mesh, per-pixel or copy)\n", v);
    return XR_COMP_DEFAULT;
}

int xr_comp_create(const xr_comp_info *info, xr_comp **out, char *err, size_t cap)
{
    *out = NULL;
    xr_comp *x = calloc(1, sizeof *x);
    if (!x) {
        snprintf(err, cap, "out of memory");
        return -1;
    }
    const hmd_device_info *hi = &info->desc->info;
    x->eye_w = info->eye_width;
    x->eye_h = info->eye_height;
    x->panel_w = 2 * hi->eye_width_px;
    x->panel_h = hi->eye_height_px;
    compositor_create_info ci = {0};
    for (int e = 0; e < 2; e++)
        compositor_lens_from_vive(&info->desc->eye[e], hi->aspect_x_over_y, &ci.lens[e]);
    ci.panel_width = x->panel_w;
    ci.panel_height = x->panel_h;
    ci.eye_width = x->eye_w;
    ci.eye_height = x->eye_h;
    ci.layout = COMPOSITOR_EYES_SEPARATE;
    ci.enable_validation = info->validation;
    ci.device_name = info->device_name;
    char e[512] = "";
    xr_comp_mode mode = comp_mode_from_env();
    if (mode == XR_COMP_COPY) {
        snprintf(e, sizeof e, "HMD_XR_COMPOSITOR=copy");
    } else if (compositor_create(&ci, &x->c, e, sizeof e) == 0) {
        x->pipe = mode == XR_COMP_MESH        ? COMPOSITOR_PIPELINE_MESH
                  : mode == XR_COMP_PER_PIXEL ? COMPOSITOR_PIPELINE_REFERENCE
                                              : compositor_default_pipeline(x->c);
        if (set_meshes(x, info->desc, err, cap) == 0) {
            *out = x;
            return 0;
        }
        compositor_destroy(x->c);
        free(x);
        return -1;
    }
    fprintf(stderr, "libhmd openxr: compositor unavailable (%s); CPU copy into the panel instead\n", e);
    x->c = NULL;
    x->cpu_panel = calloc((size_t)x->panel_w * x->panel_h, 4);
    x->cpu_col = calloc(x->panel_w / 2 + 1, sizeof *x->cpu_col);
    if (!x->cpu_panel || !x->cpu_col) {
        free(x->cpu_panel);
        free(x->cpu_col);
        free(x);
        snprintf(err, cap, "out of memory");
        return -1;
    }
    for (uint32_t px = 0; px < x->panel_w / 2; px++) x->cpu_col[px] = px * x->eye_w / (x->panel_w / 2);
    *out = x;
    return 0;
}

uint32_t xr_comp_destroy(xr_comp *x)
{
    if (!x) return 0;
    uint32_t msgs = x->c ? compositor_destroy(x->c) : 0;
    free(x->cpu_panel);
    free(x->cpu_col);
    free(x);
    return msgs;
}

uint32_t xr_comp_validation_messages(const xr_comp *x)
{
    return x->c ? compositor_validation_messages(x->c) : 0;
}

void xr_comp_eye_size(const xr_comp *x, uint32_t *w, uint32_t *h)
{
    *w = x->eye_w;
    *h = x->eye_h;
}

void xr_comp_panel_size(const xr_comp *x, uint32_t *w, uint32_t *h)
{
    *w = x->panel_w;
    *h = x->panel_h;
}

const char *xr_comp_backend(const xr_comp *x)
{
    return x->c ? compositor_device_name(x->c) : "CPU copy (no compositor)";
}

const char *xr_comp_pipeline(const xr_comp *x)
{
    return x->c ? compositor_pipeline_name(x->pipe) : "copy";
}

/* The fallback: nearest-neighbour scale of each eye into its panel half,
 * whole pixels as 32-bit words through the column table (no division per
 * pixel). */
static void cpu_blit(xr_comp *x, const uint8_t *const rgba[2], const size_t stride[2])
{
    uint32_t half = x->panel_w / 2;
    const uint32_t *col = x->cpu_col;
    for (int e = 0; e < 2; e++)
        for (uint32_t y = 0; y < x->panel_h; y++) {
            const uint8_t *src = rgba[e] + (size_t)(y * x->eye_h / x->panel_h) * stride[e];
            uint8_t *dst = x->cpu_panel + ((size_t)y * x->panel_w + (size_t)e * half) * 4;
            for (uint32_t px = 0; px < half; px++) {
                uint32_t v;
                memcpy(&v, src + (size_t)col[px] * 4, 4);
                memcpy(dst + (size_t)px * 4, &v, 4);
            }
        }
}

int xr_comp_submit(xr_comp *x, const uint8_t *const rgba[2], const size_t stride[2],
                   uint32_t frame_index, char *err, size_t cap)
{
    if (!x->c) {
        cpu_blit(x, rgba, stride);
        x->have_frame = 1;
        return 0;
    }
    for (int e = 0; e < 2; e++)
        if (compositor_upload_eye(x->c, e, rgba[e], stride[e])) goto fail;
    /* frame 0 is the tests' static dither; keep the dither moving. */
    if (compositor_submit(x->c, x->pipe, frame_index + 1, NULL)) goto fail;
    x->have_frame = 1;
    return 0;
fail:
    snprintf(err, cap, "%s", compositor_last_error(x->c));
    return -1;
}

int xr_comp_dump_png(xr_comp *x, const char *path, double *lit_share, char *err, size_t cap)
{
    size_t n = (size_t)x->panel_w * x->panel_h;
    uint8_t *buf = x->c ? malloc(n * 4) : x->cpu_panel;
    if (!buf) {
        snprintf(err, cap, "out of memory");
        return -1;
    }
    int rc = 0;
    if (x->c && compositor_read_panel(x->c, buf, n * 4)) {
        snprintf(err, cap, "%s", compositor_last_error(x->c));
        rc = -1;
    }
    if (!rc) {
        size_t lit = 0;
        for (size_t i = 0; i < n; i++)
            if (buf[i * 4] > 8 || buf[i * 4 + 1] > 8 || buf[i * 4 + 2] > 8) lit++;
        if (lit_share) *lit_share = x->have_frame ? (double)lit / (double)n : 0.0;
        if (path && compositor_write_png(path, buf, x->panel_w, x->panel_h, err, cap)) rc = -1;
    }
    if (x->c) free(buf);
    return rc;
}

/* ---- the shared path ---- */

int xr_comp_can_import(const xr_comp *x, const VkPhysicalDeviceProperties *app)
{
    uint8_t uuid[VK_UUID_SIZE];
    if (!x->c || compositor_device_uuid(x->c, uuid)) return 0;
    compositor_vk_handles h;
    compositor_get_vk_handles(x->c, &h);
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(h.physical_device, &p);
    return !strcmp(p.deviceName, app->deviceName) && p.vendorID == app->vendorID && p.deviceID == app->deviceID &&
           p.driverVersion == app->driverVersion;
}

int xr_comp_import(xr_comp *x, const xr_comp_import_info *in, xr_comp_image **out, char *err, size_t cap)
{
    *out = NULL;
    int fd = dup(in->fd);
    if (fd < 0) {
        snprintf(err, cap, "dup of the swapchain image's fd: %s", strerror(errno));
        return -1;
    }
    compositor_import_info ci = {.fd = fd, .size = in->size, .format = in->format, .width = in->width,
                                 .height = in->height, .mip_levels = in->mip_levels,
                                 .array_layers = in->array_layers, .usage = in->usage, .flags = in->flags};
    compositor_image *im;
    if (compositor_import_image(x->c, &ci, &im)) {
        snprintf(err, cap, "%s", compositor_last_error(x->c));
        return -1;
    }
    *out = (xr_comp_image *)im;
    return 0;
}

void xr_comp_image_free(xr_comp *x, xr_comp_image *im)
{
    compositor_image_destroy(x->c, (compositor_image *)im);
}

int xr_comp_submit_images(xr_comp *x, xr_comp_image *const eye[2], const uint32_t rect[2][4], uint32_t frame_index,
                          char *err, size_t cap)
{
    compositor_image *const ims[2] = {(compositor_image *)eye[0], (compositor_image *)eye[1]};
    if (compositor_submit_images(x->c, x->pipe, ims, rect, frame_index + 1)) {
        snprintf(err, cap, "%s", compositor_last_error(x->c));
        return -1;
    }
    x->have_frame = 1;
    return 0;
}
