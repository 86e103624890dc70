/*
 * test_compositor: the Vulkan distortion pass (layer/compositor) on the
 * synthesised Vive, with VK_LAYER_KHRONOS_validation on and a debug
 * messenger counting every warning and error.
 *
 * What is asserted:
 *   - the warp mesh (the compositor's reference builder at TEST_GRID) is within
 *     WARP_TOL_PX panel pixels of the exact map everywhere inside the cutoff
 *     (max, geometric: the optics issue's 0.5 px target), and its panel image
 *     matches the per-pixel reference pipeline's: the image-measured edge
 *     displacement (|diff| / |gradient|) has p99 <= DISP_P99_TOL_PX. That
 *     first-order estimate reads high on the pattern's 2 px lines (0.49 px
 *     measured where the geometric p99 is 0.19 px), hence 0.75 px, not 0.5;
 *     raw 8-bit differences are printed but not bounded (a 0.2 px shift of a
 *     full-contrast edge is ~50 codes);
 *   - each channel's centre marker lands on that channel's lens centre
 *     (centroid within CENTRE_TOL_PX) in both pipelines and both eyes;
 *   - the hidden-area stencil saves fill and shades only what it should;
 *   - timestamps give a consistent split of the pass;
 *   - side-by-side eye images with sub-rectangles give the same panel;
 *   - an uploaded eye image's sRGB codes survive the pass exactly;
 *   - zero validation messages over the compositor's life, including the
 *     object tracker's reports at vkDestroyDevice / vkDestroyInstance, and a
 *     deliberately leaked object IS reported (so "zero" means something).
 * Skips (with a message) when no Vulkan device can be created.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "compositor.h"
#include "compositor_internal.h"
#include "synth_config.h"
#include "vive/vive_config.h"

#define TEST_GRID 96
#define WARP_TOL_PX 0.5
#define DISP_P99_TOL_PX 0.75 /* image-measured displacement at edges, see below */
#define EDGE_GRAD 64         /* codes per pixel: what counts as an edge */
#define CENTRE_TOL_PX 0.5

typedef struct fixture {
    compositor_create_info ci;
    vive_device_desc desc;
    compositor *c;
    uint8_t *ref, *mesh;
    size_t bytes;
    int skip;
    char why[512];
} fixture;

static fixture fx;

static void vive_info(compositor_create_info *ci, vive_device_desc *descp)
{
    char err[256];
    char *json = synth_config_json(1);
    assert_non_null(json);
    vive_device_desc desc;
    memset(&desc, 0, sizeof desc);
    assert_int_equal(vive_config_parse(json, strlen(json), &desc, err, sizeof err), HMD_SUCCESS);
    free(json);
    if (descp)
        *descp = desc;
    memset(ci, 0, sizeof *ci);
    for (int e = 0; e < 2; e++)
        compositor_lens_from_vive(&desc.eye[e], desc.info.aspect_x_over_y, &ci->lens[e]);
    ci->eye_width = desc.info.eye_width_px;
    ci->eye_height = desc.info.eye_height_px;
    ci->panel_width = 2 * ci->eye_width;
    ci->panel_height = ci->eye_height;
    ci->enable_validation = 1;
}

static void set_meshes(compositor *c, const compositor_lens lens[2], uint32_t grid, uint32_t eye_w,
                       uint32_t eye_h)
{
    compositor_owned_warp_mesh wm[2];
    compositor_owned_hidden_mesh hm[2];
    for (int e = 0; e < 2; e++) {
        assert_int_equal(compositor_ref_warp_mesh_build(&lens[e], grid, &wm[e]), 0);
        assert_int_equal(compositor_ref_hidden_mesh_build(&lens[e], 256, eye_w, eye_h, 2.0f, &hm[e]), 0);
    }
    compositor_warp_mesh w[2] = {compositor_warp_mesh_view(&wm[0]), compositor_warp_mesh_view(&wm[1])};
    compositor_hidden_mesh h[2] = {compositor_hidden_mesh_view(&hm[0]), compositor_hidden_mesh_view(&hm[1])};
    assert_int_equal(compositor_set_warp_mesh(c, w), 0);
    assert_int_equal(compositor_set_hidden_mesh(c, h), 0);
    for (int e = 0; e < 2; e++) {
        compositor_ref_warp_mesh_free(&wm[e]);
        compositor_ref_hidden_mesh_free(&hm[e]);
    }
}

static int render(compositor *c, compositor_pipeline p, uint8_t *out, size_t bytes)
{
    if (compositor_submit(c, p, 0, NULL)) return -1;
    return compositor_read_panel(c, out, bytes);
}

#define SKIP_IF_NO_DEVICE()                                             \
    do {                                                                \
        if (fx.skip) {                                                  \
            print_message("test_compositor: skipped: %s\n", fx.why);    \
            skip();                                                     \
        }                                                               \
    } while (0)

static int group_setup(void **state)
{
    (void)state;
    memset(&fx, 0, sizeof fx);
    vive_info(&fx.ci, &fx.desc);
    int rc = compositor_create(&fx.ci, &fx.c, fx.why, sizeof fx.why);
    if (rc == COMPOSITOR_ERROR_NO_DEVICE) {
        fx.skip = 1;
        fprintf(stderr, "test_compositor: no Vulkan device, skipping: %s\n", fx.why);
        return 0;
    }
    if (rc) {
        fprintf(stderr, "test_compositor: compositor_create: %s\n", fx.why);
        return -1;
    }
    fprintf(stderr, "test_compositor: on %s\n", compositor_device_name(fx.c));
    fx.bytes = (size_t)fx.ci.panel_width * fx.ci.panel_height * 4;
    fx.ref = malloc(fx.bytes);
    fx.mesh = malloc(fx.bytes);
    if (!fx.ref || !fx.mesh) return -1;
    set_meshes(fx.c, fx.ci.lens, TEST_GRID, fx.ci.eye_width, fx.ci.eye_height);
    if (compositor_render_test_pattern(fx.c, 1, NULL)) return -1;
    if (render(fx.c, COMPOSITOR_PIPELINE_REFERENCE, fx.ref, fx.bytes)) return -1;
    if (render(fx.c, COMPOSITOR_PIPELINE_MESH, fx.mesh, fx.bytes)) return -1;
    return 0;
}

static int group_teardown(void **state)
{
    (void)state;
    if (fx.c) compositor_destroy(fx.c); /* normally destroyed by test_destroy_is_clean */
    free(fx.ref);
    free(fx.mesh);
    return 0;
}

static void test_warp_mesh_geometry(void **state)
{
    (void)state;
    /* CPU only, but keep the group's skip semantics simple: run it always. */
    compositor_create_info ci;
    vive_info(&ci, NULL);
    for (int e = 0; e < 2; e++) {
        compositor_owned_warp_mesh m;
        assert_int_equal(compositor_ref_warp_mesh_build(&ci.lens[e], TEST_GRID, &m), 0);
        compositor_warp_mesh v = compositor_warp_mesh_view(&m);
        double mx, p99;
        assert_int_equal(compositor_warp_mesh_error(&ci.lens[e], &v, ci.eye_width, ci.eye_height,
                                                    ci.eye_width, ci.eye_height, &mx, &p99), 0);
        print_message("eye %d grid %d: warp error max %.4f p99 %.4f panel px (tolerance %.2f)\n",
                      e, TEST_GRID, mx, p99, WARP_TOL_PX);
        assert_true(mx <= WARP_TOL_PX);
        compositor_ref_warp_mesh_free(&m);
    }
}

static void test_mesh_matches_reference(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    uint8_t *mask = compositor_valid_mask(fx.ci.lens, fx.ci.panel_width, fx.ci.panel_height, 0.0f);
    assert_non_null(mask);
    int mx, p99;
    compositor_image_diff(fx.mesh, fx.ref, fx.ci.panel_width, fx.ci.panel_height, mask, 1, NULL, &mx, &p99);
    double dmax, dp99;
    assert_int_equal(compositor_image_displacement(fx.mesh, fx.ref, fx.ci.panel_width,
                                                   fx.ci.panel_height, mask, EDGE_GRAD, &dmax,
                                                   &dp99), 0);
    print_message("mesh vs reference inside the cutoff: max %d, p99 %d codes; displacement at "
                  "edges max %.3f, p99 %.3f px (p99 tolerance %.2f px)\n",
                  mx, p99, dmax, dp99, DISP_P99_TOL_PX);
    assert_true(dp99 <= DISP_P99_TOL_PX);
    /* Outside the cutoff both are black (the pass clears and the shaders cut). */
    uint8_t *outside = compositor_valid_mask(fx.ci.lens, fx.ci.panel_width, fx.ci.panel_height, -2.0f);
    assert_non_null(outside);
    size_t lit = 0;
    for (size_t i = 0; i < (size_t)fx.ci.panel_width * fx.ci.panel_height; i++)
        if (!outside[i])
            for (int ch = 0; ch < 3; ch++) lit += fx.ref[4 * i + ch] > 0 || fx.mesh[4 * i + ch] > 0;
    assert_int_equal(lit, 0);
    free(mask);
    free(outside);
}

/* What hmd-composite and the OpenXR runtime draw with: the driver's own
 * meshes (driver/optics: coarsest grid within 0.5 px, culled). Held to the
 * same image tolerance against the per-pixel reference. */
static void test_driver_mesh_matches_reference(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    uint32_t grid = 0;
    char err[256];
    assert_int_equal(compositor_set_driver_meshes(fx.c, &fx.desc, &grid, err, sizeof err), 0);
    uint8_t *img = malloc(fx.bytes);
    assert_non_null(img);
    assert_int_equal(compositor_render_test_pattern(fx.c, 1, NULL), 0);
    assert_int_equal(render(fx.c, COMPOSITOR_PIPELINE_MESH, img, fx.bytes), 0);
    uint8_t *mask = compositor_valid_mask(fx.ci.lens, fx.ci.panel_width, fx.ci.panel_height, 0.0f);
    assert_non_null(mask);
    double dmax, dp99;
    assert_int_equal(compositor_image_displacement(img, fx.ref, fx.ci.panel_width,
                                                   fx.ci.panel_height, mask, EDGE_GRAD, &dmax,
                                                   &dp99), 0);
    print_message("driver mesh (grid %u, culled) vs reference: displacement at edges max %.3f, "
                  "p99 %.3f px (p99 tolerance %.2f px)\n", grid, dmax, dp99, DISP_P99_TOL_PX);
    assert_true(grid >= 8);
    assert_true(dp99 <= DISP_P99_TOL_PX);
    free(mask);
    free(img);
    /* The remaining tests use the uniform grid again. */
    set_meshes(fx.c, fx.ci.lens, TEST_GRID, fx.ci.eye_width, fx.ci.eye_height);
    assert_int_equal(compositor_render_test_pattern(fx.c, 1, NULL), 0);
}

/* Centroid of channel ch above the background around (x0, y0), radius r. */
static void centroid(const uint8_t *img, uint32_t w, uint32_t h, int ch, double x0, double y0,
                     int r, double *cx, double *cy)
{
    double sw = 0, sx = 0, sy = 0;
    for (int y = (int)y0 - r; y <= (int)y0 + r; y++) {
        for (int x = (int)x0 - r; x <= (int)x0 + r; x++) {
            if (x < 0 || y < 0 || x >= (int)w || y >= (int)h) continue;
            int v = img[((size_t)y * w + x) * 4 + ch];
            if (v < 128) continue; /* background is sRGB ~39 */
            sw += v;
            sx += v * (x + 0.5);
            sy += v * (y + 0.5);
        }
    }
    *cx = sw > 0 ? sx / sw : -1;
    *cy = sw > 0 ? sy / sw : -1;
}

static void check_centres(const uint8_t *img, const char *what)
{
    uint32_t ew = fx.ci.panel_width / 2, h = fx.ci.panel_height;
    for (int e = 0; e < 2; e++) {
        const compositor_lens *l = &fx.ci.lens[e];
        for (int ch = 0; ch < 3; ch++) {
            /* p = c  <=>  u = (c_x + 1)/2, v = (c_y * aspect + 1)/2 */
            double ex = e * ew + (l->channel[ch].center[0] + 1.0) * 0.5 * ew;
            double ey = (l->channel[ch].center[1] * l->aspect + 1.0) * 0.5 * h;
            double cx, cy;
            centroid(img, fx.ci.panel_width, h, ch, ex, ey, 24, &cx, &cy);
            double d = hypot(cx - ex, cy - ey);
            print_message("%s eye %d channel %d: marker centroid (%.3f, %.3f), lens centre "
                          "(%.3f, %.3f): %.3f px\n", what, e, ch, cx, cy, ex, ey, d);
            assert_true(cx >= 0);
            assert_true(d <= CENTRE_TOL_PX);
        }
    }
}

static void test_centre_lands_at_lens_centre(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    check_centres(fx.ref, "reference");
    check_centres(fx.mesh, "mesh");
}

static void test_hidden_area_saves_fill(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    compositor_fill_stats with, without;
    assert_int_equal(compositor_render_test_pattern(fx.c, 0, &without), 0);
    assert_int_equal(compositor_render_test_pattern(fx.c, 1, &with), 0);
    print_message("fill: %llu shaded without the hidden-area mesh, %llu with (%.1f %% saved)\n",
                  (unsigned long long)without.fragments_shaded,
                  (unsigned long long)with.fragments_shaded, 100.0 * with.saved);
    assert_int_equal(without.fragments_shaded, without.fragments_total);
    assert_true(with.fragments_shaded < without.fragments_shaded);
    assert_true(with.saved > 0.15);
    /* What the stencil hid is never sampled: the panel is unchanged. */
    uint8_t *again = malloc(fx.bytes);
    assert_non_null(again);
    assert_int_equal(render(fx.c, COMPOSITOR_PIPELINE_REFERENCE, again, fx.bytes), 0);
    assert_memory_equal(again, fx.ref, fx.bytes);
    free(again);
}

static void test_timing_queries(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    compositor_timing t, cp;
    assert_int_equal(compositor_submit(fx.c, COMPOSITOR_PIPELINE_MESH, 1, &t), 0);
    assert_int_equal(compositor_copy_floor(fx.c, 0, &cp), 0);
    assert_int_equal(compositor_copy_floor(fx.c, 1, &cp), 0);
    print_message("mesh: gpu %.3f ms = idle %.3f + draws %.3f + idle %.3f; wall %.3f ms; copy %.3f ms\n",
                  t.gpu_ms, t.idle_before_ms, t.pass_ms, t.idle_after_ms, t.wall_ms, cp.gpu_ms);
    assert_true(t.valid);
    assert_true(t.gpu_ms > 0);
    assert_true(fabs(t.idle_before_ms + t.pass_ms + t.idle_after_ms - t.gpu_ms) < 1e-3 + 1e-6 * t.gpu_ms);
    assert_true(t.wall_ms >= 0);
    assert_true(cp.valid && cp.gpu_ms >= 0);
}

static void test_side_by_side_sub_rects(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    compositor_create_info ci = fx.ci;
    ci.layout = COMPOSITOR_EYES_SIDE_BY_SIDE;
    /* The eyes in the middle of a wider image, 8 px apart from each other. */
    ci.eye_width = fx.ci.eye_width + 8;
    ci.eye_height = fx.ci.eye_height + 4;
    for (int e = 0; e < 2; e++) {
        ci.rect[e][0] = 2 + (uint32_t)e * (fx.ci.eye_width + 8);
        ci.rect[e][1] = 2;
        ci.rect[e][2] = fx.ci.eye_width;
        ci.rect[e][3] = fx.ci.eye_height;
    }
    compositor *c = NULL;
    char err[512];
    assert_int_equal(compositor_create(&ci, &c, err, sizeof err), 0);
    set_meshes(c, ci.lens, TEST_GRID, fx.ci.eye_width, fx.ci.eye_height);
    assert_int_equal(compositor_render_test_pattern(c, 1, NULL), 0);
    uint8_t *img = malloc(fx.bytes);
    assert_non_null(img);
    assert_int_equal(render(c, COMPOSITOR_PIPELINE_MESH, img, fx.bytes), 0);
    /* Not bit-exact: the sampler's sub-texel weights are quantised (8 bits on
     * lavapipe) relative to a wider image, so edges move by ~1/100 px. */
    int mx, p99;
    double dmax, dp99;
    compositor_image_diff(img, fx.mesh, fx.ci.panel_width, fx.ci.panel_height, NULL, 1, NULL, &mx, &p99);
    assert_int_equal(compositor_image_displacement(img, fx.mesh, fx.ci.panel_width,
                                                   fx.ci.panel_height, NULL, EDGE_GRAD, &dmax, &dp99), 0);
    print_message("side by side vs separate: max %d, p99 %d codes; displacement max %.3f px\n",
                  mx, p99, dmax);
    assert_true(p99 <= 1);
    assert_true(dmax <= 0.1);
    free(img);
    assert_int_equal(compositor_destroy(c), 0);
}

/* The Vive's lenses on 256x256 eyes with a square aspect: small panels for
 * the uploaded-image tests. */
static compositor_create_info small_square_info(void)
{
    compositor_create_info ci = fx.ci;
    ci.eye_width = ci.eye_height = 256;
    ci.panel_width = 512;
    ci.panel_height = 256;
    ci.lens[0].aspect = ci.lens[1].aspect = 1.0f;
    return ci;
}

/* An app's eye image through compositor_upload_eye: uniform sRGB codes come
 * back as the same codes inside the cutoff (decode on sampling, linear
 * filter, manual encode, dither below half a step), black outside. */
static void test_uploaded_eye_srgb_roundtrip(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    compositor_create_info ci = small_square_info();
    compositor *c = NULL;
    char err[512];
    assert_int_equal(compositor_create(&ci, &c, err, sizeof err), 0);
    static const uint8_t codes[2][3] = {{128, 64, 200}, {1, 254, 37}};
    uint8_t *eye = malloc(256 * 256 * 4);
    assert_non_null(eye);
    for (int e = 0; e < 2; e++) {
        for (int i = 0; i < 256 * 256; i++) {
            memcpy(eye + 4 * i, codes[e], 3);
            eye[4 * i + 3] = 255;
        }
        assert_int_equal(compositor_upload_eye(c, e, eye, 256 * 4), 0);
    }
    free(eye);
    size_t bytes = 512 * 256 * 4;
    uint8_t *img = malloc(bytes);
    assert_non_null(img);
    for (int pipe = 0; pipe < 2; pipe++) {
        if (pipe == COMPOSITOR_PIPELINE_MESH) set_meshes(c, ci.lens, 16, 256, 256);
        assert_int_equal(compositor_submit(c, (compositor_pipeline)pipe, 7, NULL), 0);
        assert_int_equal(compositor_read_panel(c, img, bytes), 0);
        uint8_t *in = compositor_valid_mask(ci.lens, 512, 256, 2.0f);
        uint8_t *out = compositor_valid_mask(ci.lens, 512, 256, -2.0f);
        assert_non_null(in);
        assert_non_null(out);
        size_t bad = 0, n_in = 0;
        for (size_t i = 0; i < 512 * 256; i++) {
            int e = (i % 512) >= 256;
            for (int ch = 0; ch < 3; ch++) {
                if (in[i]) bad += img[4 * i + ch] != codes[e][ch];
                if (!out[i]) bad += img[4 * i + ch] != 0;
            }
            n_in += in[i];
        }
        print_message("pipeline %d: %zu of %zu channel values off in the round trip\n", pipe, bad,
                      n_in * 3);
        assert_true(n_in > 20000);
        assert_int_equal(bad, 0);
        free(in);
        free(out);
    }
    free(img);
    assert_int_equal(compositor_destroy(c), 0);
}

/* The per-pixel pass draws a fan around the union of the three cutoff discs
 * (shaders/cutoff_fan.vert), not the whole viewport. With the channels'
 * centres pulled apart (red 0.12 left, blue 0.12 right), every pixel inside
 * a channel's own disc (by 1.5 px, its uv on the image) still gets that
 * channel's code, including where only red or only blue is inside, and no
 * pixel outside its disc gets it. */
static void test_per_pixel_covers_every_disc(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    compositor_create_info ci = small_square_info();
    for (int e = 0; e < 2; e++) {
        ci.lens[e].channel[0].center[0] -= 0.12f;
        ci.lens[e].channel[2].center[0] += 0.12f;
    }
    compositor *c = NULL;
    char err[512];
    assert_int_equal(compositor_create(&ci, &c, err, sizeof err), 0);
    uint8_t *eye = malloc(256 * 256 * 4);
    assert_non_null(eye);
    memset(eye, 200, 256 * 256 * 4);
    for (int e = 0; e < 2; e++) assert_int_equal(compositor_upload_eye(c, e, eye, 256 * 4), 0);
    free(eye);
    size_t bytes = 512 * 256 * 4;
    uint8_t *img = malloc(bytes);
    assert_non_null(img);
    assert_int_equal(compositor_submit(c, COMPOSITOR_PIPELINE_REFERENCE, 3, NULL), 0);
    assert_int_equal(compositor_read_panel(c, img, bytes), 0);
    size_t lit = 0, off = 0, red_only = 0, blue_only = 0, stray = 0;
    for (uint32_t y = 0; y < 256; y++)
        for (uint32_t x = 0; x < 512; x++) {
            int e = x >= 256;
            const compositor_lens *l = &ci.lens[e];
            float p[2] = {2.0f * ((x - 256 * e) + 0.5f) / 256 - 1, 2.0f * (y + 0.5f) / 256 - 1};
            int in[3];
            for (int ch = 0; ch < 3; ch++) {
                float uv[2], dx = p[0] - l->channel[ch].center[0], dy = p[1] - l->channel[ch].center[1];
                int inside;
                compositor_lens_forward(l, ch, p, uv, &inside);
                float rm = sqrtf(l->r2_cutoff) - 1.5f * 2.0f / 256, rp = sqrtf(l->r2_cutoff) + 1.5f * 2.0f / 256;
                float r = sqrtf(dx * dx + dy * dy);
                uint8_t v = img[4 * ((size_t)y * 512 + x) + ch];
                in[ch] = r <= rm && uv[0] > 0.01f && uv[0] < 0.99f && uv[1] > 0.01f && uv[1] < 0.99f;
                if (in[ch]) {
                    lit++;
                    off += v != 200;
                }
                if (r >= rp) stray += v != 0;
            }
            red_only += in[0] && !in[1] && !in[2];
            blue_only += in[2] && !in[1] && !in[0];
        }
    print_message("%zu channel values inside their discs, %zu off; %zu red-only px, %zu blue-only; "
                  "%zu lit outside\n", lit, off, red_only, blue_only, stray);
    assert_true(lit > 50000);
    assert_true(red_only > 100 && blue_only > 100);
    assert_int_equal(off, 0);
    assert_int_equal(stray, 0);
    free(img);
    assert_int_equal(compositor_destroy(c), 0);
}

/* A submission that outlasts its fence wait (shortened to 0 for the test:
 * the full-size reference pass takes tens of ms) is reported, and the next
 * call waits for it before it reuses the command buffer: validation, which
 * flags a reset of a pending command buffer or an in-use fence, stays
 * silent and the upload works. */
static void test_timed_out_submit_not_reused(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    compositor_create_info ci = fx.ci;
    compositor *c = NULL;
    char err[512];
    assert_int_equal(compositor_create(&ci, &c, err, sizeof err), 0);
    uint8_t *eye = calloc((size_t)ci.eye_width * ci.eye_height, 4);
    assert_non_null(eye);
    assert_int_equal(compositor_upload_eye(c, 0, eye, (size_t)ci.eye_width * 4), 0);
    compositor_debug_set_fence_timeout(c, 0);
    assert_int_equal(compositor_submit(c, COMPOSITOR_PIPELINE_REFERENCE, 1, NULL), COMPOSITOR_ERROR_VULKAN);
    assert_non_null(strstr(compositor_last_error(c), "VK_TIMEOUT"));
    compositor_debug_set_fence_timeout(c, UINT64_C(30000000000));
    assert_int_equal(compositor_upload_eye(c, 1, eye, (size_t)ci.eye_width * 4), 0);
    free(eye);
    assert_int_equal(compositor_validation_messages(c), 0);
    assert_int_equal(compositor_destroy(c), 0);
}

static void test_leak_is_reported(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    compositor_create_info ci = fx.ci;
    ci.quiet = 1;
    ci.panel_width = 64;
    ci.panel_height = 32;
    ci.eye_width = 32;
    ci.eye_height = 32;
    compositor *c = NULL;
    char err[512];
    assert_int_equal(compositor_create(&ci, &c, err, sizeof err), 0);
    assert_int_equal(compositor_validation_messages(c), 0);
    assert_int_equal(compositor_debug_leak_object(c), 0);
    uint32_t n = compositor_destroy(c);
    print_message("a leaked VkSampler gave %u validation message(s) at destroy\n", n);
    assert_true(n > 0);
}

static void test_destroy_is_clean(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    uint32_t before = compositor_validation_messages(fx.c);
    uint32_t n = compositor_destroy(fx.c);
    fx.c = NULL;
    print_message("validation: %u messages before destroy, %u in all\n", before, n);
    assert_int_equal(before, 0);
    assert_int_equal(n, 0);
}

static void test_bad_arguments(void **state)
{
    (void)state;
    compositor_create_info ci = {0};
    compositor *c = (compositor *)&ci;
    char err[128];
    assert_int_equal(compositor_create(&ci, &c, err, sizeof err), COMPOSITOR_ERROR_ARGUMENT);
    assert_null(c);
    compositor_owned_warp_mesh m;
    vive_info(&ci, NULL);
    assert_int_equal(compositor_ref_warp_mesh_build(&ci.lens[0], 0, &m), -1);
    assert_int_equal(compositor_destroy(NULL), 0);
}

/* The device's default pipeline, and the hidden-area-only driver meshes it
 * goes with on a CPU device (no warp mesh built). */
/* The bench's cost split (compositor_submit_ref_fetching): with 1 channel
 * fetched, red is the reference's red byte for byte (same map, cutoff,
 * encode and dither) while green and blue are stand-ins; with 0, red is a
 * stand-in too; 3 is the reference; anything else is refused. */
static void test_ref_fetching_split(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    uint8_t *img = malloc(fx.bytes);
    assert_non_null(img);
    assert_int_equal(compositor_submit_ref_fetching(fx.c, 3, 0, NULL), 0);
    assert_int_equal(compositor_read_panel(fx.c, img, fx.bytes), 0);
    assert_memory_equal(img, fx.ref, fx.bytes);
    for (int n = 0; n <= 1; n++) {
        assert_int_equal(compositor_submit_ref_fetching(fx.c, n, 0, NULL), 0);
        assert_int_equal(compositor_read_panel(fx.c, img, fx.bytes), 0);
        size_t red_differs = 0, green_differs = 0;
        for (size_t i = 0; i < fx.bytes; i += 4) {
            red_differs += img[i] != fx.ref[i];
            green_differs += img[i + 1] != fx.ref[i + 1];
        }
        print_message("%d channel(s) fetched: red differs at %zu px, green at %zu\n", n, red_differs,
                      green_differs);
        if (n == 1)
            assert_int_equal(red_differs, 0);
        else
            assert_true(red_differs > fx.bytes / 4 / 10);
        assert_true(green_differs > fx.bytes / 4 / 10);
    }
    assert_int_equal(compositor_submit_ref_fetching(fx.c, 2, 0, NULL), COMPOSITOR_ERROR_ARGUMENT);
    assert_int_equal(compositor_submit_ref_fetching(fx.c, -1, 0, NULL), COMPOSITOR_ERROR_ARGUMENT);
    free(img);
}

static void test_default_pipeline_hidden_only(void **state)
{
    (void)state;
    SKIP_IF_NO_DEVICE();
    compositor_pipeline want = strstr(compositor_device_name(fx.c), "llvmpipe")
                                   ? COMPOSITOR_PIPELINE_REFERENCE
                                   : compositor_default_pipeline(fx.c);
    assert_int_equal(compositor_default_pipeline(fx.c), want);
    assert_string_equal(compositor_pipeline_name(COMPOSITOR_PIPELINE_REFERENCE), "per-pixel");
    assert_string_equal(compositor_pipeline_name(COMPOSITOR_PIPELINE_MESH), "mesh");
    compositor *c = NULL;
    char err[512];
    assert_int_equal(compositor_create(&fx.ci, &c, err, sizeof err), 0);
    assert_int_equal(compositor_set_driver_meshes(c, &fx.desc, NULL, err, sizeof err), 0);
    /* No warp mesh was set: the mesh pipeline refuses, the per-pixel one draws. */
    assert_int_equal(compositor_submit(c, COMPOSITOR_PIPELINE_MESH, 0, NULL), COMPOSITOR_ERROR_ARGUMENT);
    compositor_fill_stats fs;
    assert_int_equal(compositor_render_test_pattern(c, 1, &fs), 0);
    print_message("hidden-area only: %.1f %% of eye pixels saved\n", 100.0 * fs.saved);
    assert_true(fs.saved > 0.15);
    uint8_t *img = malloc(fx.bytes);
    assert_non_null(img);
    assert_int_equal(render(c, COMPOSITOR_PIPELINE_REFERENCE, img, fx.bytes), 0);
    size_t lit = 0;
    for (size_t i = 0; i < fx.bytes; i += 4) lit += img[i] || img[i + 1] || img[i + 2];
    assert_true(lit > fx.bytes / 4 / 2);
    free(img);
    assert_int_equal(compositor_destroy(c), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_arguments),
        cmocka_unit_test(test_warp_mesh_geometry),
        cmocka_unit_test(test_mesh_matches_reference),
        cmocka_unit_test(test_driver_mesh_matches_reference),
        cmocka_unit_test(test_centre_lands_at_lens_centre),
        cmocka_unit_test(test_hidden_area_saves_fill),
        cmocka_unit_test(test_timing_queries),
        cmocka_unit_test(test_side_by_side_sub_rects),
        cmocka_unit_test(test_uploaded_eye_srgb_roundtrip),
        cmocka_unit_test(test_per_pixel_covers_every_disc),
        cmocka_unit_test(test_timed_out_submit_not_reused),
        cmocka_unit_test(test_leak_is_reported),
        cmocka_unit_test(test_ref_fetching_split),
        cmocka_unit_test(test_default_pipeline_hidden_only),
        cmocka_unit_test(test_destroy_is_clean),
    };
    return cmocka_run_group_tests_name("compositor", tests, group_setup, group_teardown);
}
