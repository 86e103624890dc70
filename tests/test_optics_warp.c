/*
 * warp_mesh: the error bound (checked here by an independent interpolation
 * over the output arrays), culling never removes a visible pixel (every
 * panel pixel checked: a pixel where some channel is within the cutoff, its
 * UV in 0..1 and not under the hidden mesh must be covered by a kept
 * triangle), the vertex layout, index ranges and the two-call idiom.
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

#include "optics/warp_mesh.h"
#include "optics_load.h"

typedef struct cover {
    int w, h;
    int32_t *tri;   /* per pixel: a covering triangle, -1 none */
} cover;

/* Own rasteriser: pixel centres inside (edges included) each triangle. */
static void rasterise(cover *cv, const warp_vertex *v, const uint32_t *ix, uint32_t ni)
{
    for (uint32_t t = 0; t < ni; t += 3) {
        double p[3][2];
        for (int q = 0; q < 3; q++) {
            p[q][0] = (v[ix[t + q]].pos[0] + 1.0) * 0.5 * cv->w;
            p[q][1] = (v[ix[t + q]].pos[1] + 1.0) * 0.5 * cv->h;
        }
        double area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
        assert_true(area > 0); /* all one way round (clockwise for Vulkan) */
        int x0 = (int)floor(fmin(p[0][0], fmin(p[1][0], p[2][0]))) - 1, x1 = (int)ceil(fmax(p[0][0], fmax(p[1][0], p[2][0])));
        int y0 = (int)floor(fmin(p[0][1], fmin(p[1][1], p[2][1]))) - 1, y1 = (int)ceil(fmax(p[0][1], fmax(p[1][1], p[2][1])));
        for (int y = y0 < 0 ? 0 : y0; y <= y1 && y < cv->h; y++)
            for (int x = x0 < 0 ? 0 : x0; x <= x1 && x < cv->w; x++) {
                double px = x + 0.5, py = y + 0.5, l[3];
                for (int q = 0; q < 3; q++) {
                    const double *a = p[(q + 1) % 3], *b = p[(q + 2) % 3];
                    l[q] = ((b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])) / area;
                }
                if (l[0] >= -1e-6 && l[1] >= -1e-6 && l[2] >= -1e-6)
                    cv->tri[(size_t)y * cv->w + x] = (int32_t)t;
            }
    }
}

static void check_eye(const char *name, const vive_device_desc *d, int eye)
{
    lens_eye_model m;
    char err[256];
    assert_int_equal(lens_eye_model_init(&m, d, eye, err, sizeof err), HMD_SUCCESS);
    hidden_area *ha = malloc(sizeof *ha);
    assert_int_equal(hidden_area_build(ha, &m, NULL, err, sizeof err), HMD_SUCCESS);
    warp_mesh wm;
    assert_int_equal(warp_mesh_build(&wm, &m, ha, NULL, err, sizeof err), HMD_SUCCESS);
    const warp_stats *st = &wm.stats;
    print_message("%s eye %d: grid %u (%u tries), %u vertices, %u triangles, error max %.3f "
                  "p99 %.3f p50 %.3f px; culled %.1f %% (outside %.1f, hidden %.1f, wrap %.1f), "
                  "%u vertices wrapped\n", name, eye, st->grid, st->grids_tried, wm.vertex_count,
                  wm.index_count / 3, st->all.max_px, st->all.p99_px, st->all.p50_px,
                  100 * st->culled_total, 100 * st->culled_outside, 100 * st->culled_hidden,
                  100 * st->culled_wrap, st->vertices_moved);
    assert_true(st->all.max_px <= 0.5);
    assert_true(st->grid >= 2 && st->grid <= WARP_MAX_GRID);
    assert_true(st->culled_total > 0.0 && st->culled_total < 0.6);

    /* Two-call idiom. */
    uint32_t nv, ni;
    assert_int_equal(warp_mesh_get(&wm, 0, &nv, NULL, 0, &ni, NULL), HMD_SUCCESS);
    assert_int_equal(nv, wm.vertex_count);
    assert_int_equal(ni % 3, 0);
    warp_vertex *v = malloc(sizeof *v * nv);
    uint32_t *ix = malloc(sizeof *ix * ni);
    assert_int_equal(warp_mesh_get(&wm, nv - 1, &nv, v, ni, &ni, ix), HMD_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(warp_mesh_get(&wm, nv, &nv, v, ni - 1, &ni, ix), HMD_ERROR_SIZE_INSUFFICIENT);
    assert_int_equal(warp_mesh_get(&wm, nv, &nv, v, ni, &ni, ix), HMD_SUCCESS);
    assert_int_equal(sizeof(warp_vertex), 32);
    assert_int_equal(offsetof(warp_vertex, uv_g), 16);
    for (uint32_t i = 0; i < ni; i++)
        assert_true(ix[i] < nv);
    for (uint32_t i = 0; i < nv; i++)
        assert_true(v[i].pos[0] >= -1.0f && v[i].pos[0] <= 1.0f && v[i].pos[1] >= -1.0f &&
                    v[i].pos[1] <= 1.0f);

    /* Coverage and error, pixel by pixel, with this file's own code. */
    cover cv = {(int)m.panel_px[0], (int)m.panel_px[1], NULL};
    cv.tri = malloc(sizeof *cv.tri * (size_t)cv.w * cv.h);
    for (size_t i = 0; i < (size_t)cv.w * cv.h; i++)
        cv.tri[i] = -1;
    rasterise(&cv, v, ix, ni);
    long visible = 0, uncovered = 0, covered = 0;
    double worst = 0;
    for (int y = 0; y < cv.h; y++)
        for (int x = 0; x < cv.w; x++) {
            double u = (x + 0.5) / cv.w, vv = (y + 0.5) / cv.h;
            int32_t t = cv.tri[(size_t)y * cv.w + x];
            covered += t >= 0;
            for (int c = 0; c < 3; c++) {
                double uv[2];
                if (!lens_forward(&m, c, u, vv, uv) || uv[0] < 0 || uv[0] > 1 || uv[1] < 0 ||
                    uv[1] > 1 || !hidden_area_polygon_contains(ha, uv))
                    continue;
                visible++;
                if (t < 0) {
                    uncovered++;
                    continue;
                }
                /* Independent check of the error at every 7th pixel. */
                if ((x + y) % 7)
                    continue;
                double p[3][2], l[3], e[2] = {0, 0};
                for (int q = 0; q < 3; q++) {
                    p[q][0] = (v[ix[t + q]].pos[0] + 1.0) * 0.5;
                    p[q][1] = (v[ix[t + q]].pos[1] + 1.0) * 0.5;
                }
                double area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
                for (int q = 0; q < 3; q++) {
                    const double *a = p[(q + 1) % 3], *b = p[(q + 2) % 3];
                    l[q] = ((b[0] - a[0]) * (vv - a[1]) - (b[1] - a[1]) * (u - a[0])) / area;
                    const float *tuv = c == 0 ? v[ix[t + q]].uv_r : c == 1 ? v[ix[t + q]].uv_g : v[ix[t + q]].uv_b;
                    e[0] += l[q] * tuv[0];
                    e[1] += l[q] * tuv[1];
                }
                /* Error in panel px by inverting the map at the interpolated UV. */
                double back[2];
                if (lens_inverse(&m, c, e, back, NULL) != LENS_INVERSE_OK)
                    continue; /* interpolated just past the cutoff's image: sub-pixel */
                double px = hypot((back[0] - u) * cv.w, (back[1] - vv) * cv.h);
                if (px > worst)
                    worst = px;
            }
        }
    print_message("%s eye %d: %ld visible (pixel, channel) pairs, %ld uncovered; own error "
                  "check max %.3f px; %.1f %% of the panel covered\n", name, eye, visible,
                  uncovered, worst, 100.0 * covered / ((double)cv.w * cv.h));
    assert_int_equal(uncovered, 0);
    assert_true(worst <= 0.5 + 1e-3); /* float UVs */
    assert_true(fabs((1.0 - (double)covered / ((double)cv.w * cv.h)) - st->culled_total) < 0.002);
    free(cv.tri);
    free(v);
    free(ix);
    warp_mesh_free(&wm);
    free(ha);
}

static void run(int which, int eyes)
{
    vive_device_desc *d = malloc(sizeof *d);
    const char *name;
    if (!load(d, which, &name)) {
        free(d);
        skip();
        return;
    }
    for (int e = 0; e < eyes; e++)
        check_eye(name, d, e);
    free(d);
}

static void test_vive_synth(void **s) { (void)s; run(0, 2); }
static void test_index_hand(void **s) { (void)s; run(1, 2); }
static void test_vive_capture(void **s) { (void)s; run(2, 1); }
static void test_index_capture(void **s) { (void)s; run(3, 1); }

/* A finer grid has a smaller error; a fixed grid is honoured; culling off
 * covers the whole panel. */
static void test_grid_sweep(void **state)
{
    (void)state;
    vive_device_desc *d = malloc(sizeof *d);
    const char *name;
    load(d, 0, &name);
    lens_eye_model m;
    char err[256];
    assert_int_equal(lens_eye_model_init(&m, d, 0, err, sizeof err), HMD_SUCCESS);
    hidden_area *ha = malloc(sizeof *ha);
    assert_int_equal(hidden_area_build(ha, &m, NULL, err, sizeof err), HMD_SUCCESS);
    double prev = INFINITY;
    uint32_t grids[3] = {8, 16, 32};
    for (int i = 0; i < 3; i++) {
        warp_params p = {.grid = grids[i], .no_cull = 1};
        warp_mesh wm;
        assert_int_equal(warp_mesh_build(&wm, &m, ha, &p, err, sizeof err), HMD_SUCCESS);
        assert_int_equal(wm.stats.grid, grids[i]);
        assert_int_equal(wm.vertex_count, (grids[i] + 1) * (grids[i] + 1));
        assert_true(wm.stats.culled_total < 1e-9);
        assert_true(wm.stats.all.max_px < prev);
        prev = wm.stats.all.max_px;
        warp_mesh_free(&wm);
    }
    warp_params bad = {.grid = WARP_MAX_GRID + 1};
    warp_mesh wm;
    assert_int_equal(warp_mesh_build(&wm, &m, ha, &bad, err, sizeof err), HMD_ERROR_INVALID_ARGUMENT);
    free(ha);
    free(d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vive_synth),
        cmocka_unit_test(test_index_hand),
        cmocka_unit_test(test_vive_capture),
        cmocka_unit_test(test_index_capture),
        cmocka_unit_test(test_grid_sweep),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
