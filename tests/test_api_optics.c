/*
 * The optics calls of the public API on a synthesised Vive: arguments,
 * the two-call idiom, and that what comes out agrees with itself
 * (distortion at the lens centre, CCW masks in tangent space, the warp
 * mesh's vertices inside the panel).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hmd/hmd.h"
#include "synth.h"

typedef struct fixture {
    char dir[64], path[128], truth[128], sidecar[160];
    hmd_context *ctx;
    hmd_device *dev;
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    strcpy(f->dir, "/tmp/hmd-optics-XXXXXX");
    if (!mkdtemp(f->dir))
        return -1;
    snprintf(f->path, sizeof f->path, "%s/v.pcap", f->dir);
    snprintf(f->sidecar, sizeof f->sidecar, "%s.usbdevs", f->path);
    synth_options o = {.seed = 1, .seconds = 0.2, .out_path = f->path, .truth_path = ""};
    char err[256];
    if (synth_write_capture(&o, NULL, err, sizeof err) != 0)
        return -1;
    if (hmd_context_create(NULL, &f->ctx) != HMD_SUCCESS)
        return -1;
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = f->path};
    if (hmd_device_open(f->ctx, &oi, &f->dev) != HMD_SUCCESS)
        return -1;
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    hmd_device_close(f->dev);
    hmd_context_destroy(f->ctx);
    unlink(f->path);
    unlink(f->sidecar);
    rmdir(f->dir);
    free(f);
    return 0;
}

static void test_bad_arguments(void **state)
{
    fixture *f = *state;
    hmd_distortion_uv d;
    hmd_fov_tan fov;
    uint32_t w, h, vc, ic;
    assert_int_equal(hmd_device_compute_distortion(NULL, HMD_EYE_LEFT, 0.5f, 0.5f, &d), HMD_ERROR_INVALID_HANDLE);
    assert_int_equal(hmd_device_compute_distortion(f->dev, (hmd_eye)2, 0.5f, 0.5f, &d), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_compute_distortion(f->dev, HMD_EYE_LEFT, 0.5f, 0.5f, NULL), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_get_projection_raw(f->dev, (hmd_eye)-1, &fov), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_get_recommended_size(f->dev, HMD_EYE_LEFT, -1, &w, &h), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_get_recommended_size(f->dev, HMD_EYE_LEFT, NAN, &w, &h), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_get_visibility_mask(f->dev, HMD_EYE_LEFT, (hmd_visibility_mask_kind)0, 0, &vc, NULL, 0, &ic, NULL),
                     HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hmd_device_get_visibility_mask(f->dev, HMD_EYE_LEFT, HMD_VISIBILITY_MASK_LINE_LOOP, 4, &vc, NULL, 0, &ic, NULL),
                     HMD_ERROR_INVALID_ARGUMENT);
}

static void test_distortion_and_projection(void **state)
{
    fixture *f = *state;
    for (int eye = 0; eye < 2; eye++) {
        hmd_fov_tan fov;
        assert_int_equal(hmd_device_get_projection_raw(f->dev, (hmd_eye)eye, &fov), HMD_SUCCESS);
        /* A Vive eye sees about 50-55 degrees to each side. */
        assert_true(fov.left < -1.0 && fov.right > 1.0 && fov.top < -1.0 && fov.bottom > 1.0);
        uint32_t w, h, w2, h2;
        assert_int_equal(hmd_device_get_recommended_size(f->dev, (hmd_eye)eye, 0, &w, &h), HMD_SUCCESS);
        assert_int_equal(hmd_device_get_recommended_size(f->dev, (hmd_eye)eye, 0.5, &w2, &h2), HMD_SUCCESS);
        assert_true(w > 1080 && h > 1200);            /* more than the panel: the lens magnifies */
        assert_true(abs((int)w2 * 2 - (int)w) <= 2); /* scale applies linearly */
        /* Far corners of the panel are past every lens's reach. */
        hmd_distortion_uv d;
        assert_int_equal(hmd_device_compute_distortion(f->dev, (hmd_eye)eye, 0.0f, 0.0f, &d), HMD_SUCCESS);
        assert_false(d.valid);
        /* The middle of the panel maps inside the render target, red and blue
         * straddling green (the lateral colour the warp corrects). */
        assert_int_equal(hmd_device_compute_distortion(f->dev, (hmd_eye)eye, 0.5f, 0.5f, &d), HMD_SUCCESS);
        assert_true(d.valid);
        for (int k = 0; k < 2; k++)
            assert_true(d.green[k] > 0 && d.green[k] < 1);
    }
}

static double signed_area(const hmd_vec2f *v, const uint32_t *t)
{
    return 0.5 * ((v[t[1]].x - v[t[0]].x) * (v[t[2]].y - v[t[0]].y) -
                  (v[t[2]].x - v[t[0]].x) * (v[t[1]].y - v[t[0]].y));
}

static void test_visibility_mask_two_call(void **state)
{
    fixture *f = *state;
    for (int kind = HMD_VISIBILITY_MASK_HIDDEN_TRIANGLES; kind <= HMD_VISIBILITY_MASK_LINE_LOOP; kind++) {
        uint32_t vc = 0, ic = 0;
        assert_int_equal(hmd_device_get_visibility_mask(f->dev, HMD_EYE_LEFT, (hmd_visibility_mask_kind)kind, 0, &vc, NULL, 0, &ic, NULL),
                         HMD_SUCCESS);
        assert_true(vc >= 3 && ic >= 3);
        hmd_vec2f *v = calloc(vc, sizeof *v);
        uint32_t *idx = calloc(ic, sizeof *idx);
        uint32_t vc2, ic2;
        assert_int_equal(hmd_device_get_visibility_mask(f->dev, HMD_EYE_LEFT, (hmd_visibility_mask_kind)kind, vc - 1, &vc2, v, ic, &ic2, idx),
                         HMD_ERROR_SIZE_INSUFFICIENT);
        assert_int_equal(hmd_device_get_visibility_mask(f->dev, HMD_EYE_LEFT, (hmd_visibility_mask_kind)kind, vc, &vc2, v, ic, &ic2, idx),
                         HMD_SUCCESS);
        assert_int_equal(vc2, vc);
        assert_int_equal(ic2, ic);
        for (uint32_t i = 0; i < ic; i++)
            assert_true(idx[i] < vc);
        if (kind != HMD_VISIBILITY_MASK_LINE_LOOP) {
            assert_int_equal(ic % 3, 0);
            for (uint32_t i = 0; i < ic; i += 3)
                assert_true(signed_area(v, idx + i) > 0); /* counter-clockwise */
        }
        free(v);
        free(idx);
        uint32_t n = 0;
        assert_int_equal(hmd_device_get_hidden_area_mesh(f->dev, HMD_EYE_LEFT, (hmd_visibility_mask_kind)kind, 0, &n, NULL), HMD_SUCCESS);
        assert_true(n >= 3);
    }
}

static void test_warp_mesh(void **state)
{
    fixture *f = *state;
    uint32_t vc = 0, ic = 0;
    assert_int_equal(hmd_device_get_warp_mesh(f->dev, HMD_EYE_RIGHT, 0, &vc, NULL, 0, &ic, NULL), HMD_SUCCESS);
    assert_true(vc > 100 && ic % 3 == 0);
    hmd_warp_vertex *v = calloc(vc, sizeof *v);
    uint32_t *idx = calloc(ic, sizeof *idx);
    assert_int_equal(hmd_device_get_warp_mesh(f->dev, HMD_EYE_RIGHT, vc, &vc, v, ic, &ic, idx), HMD_SUCCESS);
    for (uint32_t i = 0; i < vc; i++)
        assert_true(fabsf(v[i].pos[0]) <= 1.0f && fabsf(v[i].pos[1]) <= 1.0f);
    for (uint32_t i = 0; i < ic; i++)
        assert_true(idx[i] < vc);
    free(v);
    free(idx);
    hmd_eye_optics eo = {.size = sizeof eo};
    assert_int_equal(hmd_device_get_eye_optics(f->dev, HMD_EYE_RIGHT, 1, &eo), HMD_SUCCESS);
    assert_true(eo.warp_grid >= 8);
    assert_true(eo.warp_error_max_px <= 0.5);
    assert_true(eo.fill_saved > 0.05 && eo.fill_saved < 0.5);
    assert_true(eo.culled_share > 0 && eo.culled_share < 0.5);
    hmd_eye_optics lo = {.size = sizeof lo};
    assert_int_equal(hmd_device_get_eye_optics(f->dev, HMD_EYE_LEFT, 0, &lo), HMD_SUCCESS);
    assert_int_equal(lo.warp_grid, 0); /* not asked for: not built */
}

/* hmd_device_open_info.render_scale is the scale the recommended size takes
 * when the caller passes 0 (the runtime's HMD_XR_RENDER_SCALE); out of range
 * it fails the open. */
static void test_render_scale(void **state)
{
    fixture *f = *state;
    uint32_t w1, h1, wh, hh, w0, h0;
    assert_int_equal(hmd_device_get_recommended_size(f->dev, HMD_EYE_LEFT, 0, &w1, &h1), HMD_SUCCESS);
    assert_int_equal(hmd_device_get_recommended_size(f->dev, HMD_EYE_LEFT, 0.5, &wh, &hh), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = f->path, .render_scale = 0.5};
    hmd_device *d;
    assert_int_equal(hmd_device_open(f->ctx, &oi, &d), HMD_SUCCESS);
    assert_int_equal(hmd_device_get_recommended_size(d, HMD_EYE_LEFT, 0, &w0, &h0), HMD_SUCCESS);
    assert_int_equal(w0, wh);
    assert_int_equal(h0, hh);
    assert_true(w0 < w1 && h0 < h1);
    /* An explicit scale still wins over the device's. */
    assert_int_equal(hmd_device_get_recommended_size(d, HMD_EYE_LEFT, 1, &w0, &h0), HMD_SUCCESS);
    assert_int_equal(w0, w1);
    assert_int_equal(h0, h1);
    hmd_device_close(d);
    oi.render_scale = 100;
    assert_int_equal(hmd_device_open(f->ctx, &oi, &d), HMD_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(hmd_context_last_error(f->ctx), "render_scale"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_arguments),
        cmocka_unit_test(test_render_scale),
        cmocka_unit_test(test_distortion_and_projection),
        cmocka_unit_test(test_visibility_mask_two_call),
        cmocka_unit_test(test_warp_mesh),
    };
    return cmocka_run_group_tests_name("api optics", tests, setup, teardown);
}
