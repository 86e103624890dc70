/*
 * hidden_area: the boundary against an independent trace (fine march on the
 * inverse map, written here), the 1 px bound, counter-clockwise triangles,
 * index ranges, the two-call idiom, coverage of the render target, and the
 * fill saved. Vive (synthetic and capture) and Index (hand and capture).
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

#include "optics/hidden_area.h"
#include "optics_load.h"

/* Visible, by the definition, written out here: some channel inverts within
 * the cutoff onto the panel, and the point is on the render target. */
static int truth_visible(const lens_eye_model *m, double u, double v)
{
    if (u < 0 || u > 1 || v < 0 || v > 1)
        return 0;
    for (int c = 0; c < 3; c++) {
        double p[2], uv[2] = {u, v};
        if (lens_inverse(m, c, uv, p, NULL) == LENS_INVERSE_OK && p[0] >= 0 && p[0] <= 1 &&
            p[1] >= 0 && p[1] <= 1)
            return 1;
    }
    return 0;
}

/* Independent boundary: march 1 px then bisect to 1e-4 px. */
static void truth_boundary(const lens_eye_model *m, const hidden_area *ha, double ang, double out_px[2])
{
    double cx = ha->center_rt_uv[0] * ha->rt_px[0], cy = ha->center_rt_uv[1] * ha->rt_px[1];
    double dx = cos(ang), dy = sin(ang), lo = 0, hi = 0;
    for (double s = 1.0;; s += 1.0) {
        if (!truth_visible(m, (cx + s * dx) / ha->rt_px[0], (cy + s * dy) / ha->rt_px[1])) {
            hi = s;
            break;
        }
        lo = s;
    }
    while (hi - lo > 1e-4) {
        double mid = (lo + hi) / 2;
        if (truth_visible(m, (cx + mid * dx) / ha->rt_px[0], (cy + mid * dy) / ha->rt_px[1]))
            lo = mid;
        else
            hi = mid;
    }
    out_px[0] = cx + lo * dx;
    out_px[1] = cy + lo * dy;
}

static double seg_dist(const double p[2], const double a[2], const double b[2])
{
    double vx = b[0] - a[0], vy = b[1] - a[1], wx = p[0] - a[0], wy = p[1] - a[1];
    double l2 = vx * vx + vy * vy, t = l2 > 0 ? (wx * vx + wy * vy) / l2 : 0.0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return hypot(wx - t * vx, wy - t * vy);
}

static double tri_area(const float a[2], const float b[2], const float c[2])
{
    return 0.5 * ((double)(b[0] - a[0]) * (c[1] - a[1]) - (double)(b[1] - a[1]) * (c[0] - a[0]));
}

static void check_eye(const char *name, const vive_device_desc *d, int eye)
{
    lens_eye_model m;
    optics_view view;
    char err[256];
    assert_int_equal(lens_eye_model_init(&m, d, eye, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(optics_view_init(&view, &d->eye[eye], err, sizeof err), HMD_SUCCESS);
    hidden_area *ha = malloc(sizeof *ha);
    assert_int_equal(hidden_area_build(ha, &m, NULL, err, sizeof err), HMD_SUCCESS);
    assert_true(ha->count >= 8);

    /* 1. The bound: every true boundary point within 1 px of the polygon,
     * every polygon vertex on the true boundary. */
    double worst = 0;
    double (*poly)[2] = malloc(sizeof(double[2]) * ha->count);
    for (uint32_t i = 0; i < ha->count; i++) {
        poly[i][0] = ha->rt_uv[i][0] * ha->rt_px[0];
        poly[i][1] = ha->rt_uv[i][1] * ha->rt_px[1];
    }
    for (int k = 0; k < 2000; k++) {
        double ang = -M_PI + (k + 0.37) * 2 * M_PI / 2000, t[2], best = INFINITY;
        truth_boundary(&m, ha, ang, t);
        for (uint32_t i = 0; i < ha->count; i++)
            best = fmin(best, seg_dist(t, poly[i], poly[(i + 1) % ha->count]));
        worst = fmax(worst, best);
    }
    double vworst = 0;
    for (uint32_t i = 0; i < ha->count; i++) {
        double t[2];
        truth_boundary(&m, ha, ha->angle[i], t);
        vworst = fmax(vworst, hypot(t[0] - poly[i][0], t[1] - poly[i][1]));
    }
    print_message("%s eye %d: %u boundary vertices, true boundary within %.3f px "
                  "(vertices %.4f px), fill saved %.2f %% of %gx%g\n", name, eye, ha->count,
                  worst, vworst, 100 * ha->fill_saved, ha->rt_px[0], ha->rt_px[1]);
    assert_true(worst <= 1.0);
    assert_true(vworst < 0.01);
    assert_true(ha->fill_saved > 0.05 && ha->fill_saved < 0.5);

    /* 2. Meshes: two-call idiom, index ranges, CCW in tangent space. */
    double area_sum[3] = {0};
    for (int kind = 0; kind < 3; kind++) {
        uint32_t nv = 0, ni = 0;
        assert_int_equal(hidden_area_mesh_get(ha, &view, kind, 0, &nv, NULL, 0, &ni, NULL),
                         HMD_SUCCESS);
        assert_true(nv > 0 && ni > 0);
        float(*v)[2] = malloc(sizeof(float[2]) * nv);
        uint32_t *ix = malloc(sizeof(uint32_t) * ni), nv2, ni2;
        assert_int_equal(hidden_area_mesh_get(ha, &view, kind, nv - 1, &nv2, v, ni, &ni2, ix),
                         HMD_ERROR_SIZE_INSUFFICIENT);
        assert_int_equal(hidden_area_mesh_get(ha, &view, kind, nv, &nv2, v, ni - 1, &ni2, ix),
                         HMD_ERROR_SIZE_INSUFFICIENT);
        assert_int_equal(hidden_area_mesh_get(ha, &view, kind, nv, &nv2, v, ni, &ni2, ix),
                         HMD_SUCCESS);
        assert_int_equal(nv2, nv);
        assert_int_equal(ni2, ni);
        for (uint32_t i = 0; i < ni; i++)
            assert_true(ix[i] < nv);
        if (kind == HIDDEN_AREA_LINE_LOOP) {
            assert_int_equal(ni, ha->count);
            double a = 0;
            for (uint32_t i = 0; i < ni; i++) {
                const float *p = v[ix[i]], *q = v[ix[(i + 1) % ni]];
                a += 0.5 * ((double)p[0] * q[1] - (double)q[0] * p[1]);
            }
            assert_true(a > 0); /* counter-clockwise loop */
        } else {
            assert_int_equal(ni % 3, 0);
            for (uint32_t i = 0; i < ni; i += 3) {
                double a = tri_area(v[ix[i]], v[ix[i + 1]], v[ix[i + 2]]);
                assert_true(a > 0);
                area_sum[kind] += a;
            }
        }
        /* OpenVR form: unindexed render-target UV, same triangles. */
        uint32_t ov = 0;
        assert_int_equal(hidden_area_openvr_get(ha, kind, 0, &ov, NULL), HMD_SUCCESS);
        assert_int_equal(ov, ni);
        float(*o)[2] = malloc(sizeof(float[2]) * ov);
        assert_int_equal(hidden_area_openvr_get(ha, kind, ov - 1, &ov, o), HMD_ERROR_SIZE_INSUFFICIENT);
        assert_int_equal(hidden_area_openvr_get(ha, kind, ov, &ov, o), HMD_SUCCESS);
        for (uint32_t i = 0; i < ov; i++) {
            assert_true(o[i][0] >= 0 && o[i][0] <= 1 && o[i][1] >= 0 && o[i][1] <= 1);
            double t[2], uv[2] = {o[i][0], o[i][1]};
            optics_rt_uv_to_tan(&view, uv, t);
            assert_true(fabs(t[0] - v[ix[i]][0]) < 1e-5 && fabs(t[1] - v[ix[i]][1]) < 1e-5);
        }
        free(o);
        free(v);
        free(ix);
    }
    /* Hidden + visible tile the render target (tangent-space area). */
    optics_fov_tan ft;
    optics_projection_raw(&view, &ft);
    double rt_area = (ft.right - ft.left) * (ft.bottom - ft.top);
    assert_true(fabs(area_sum[0] + area_sum[1] - rt_area) < 1e-4 * rt_area);
    assert_true(fabs(area_sum[0] / rt_area - ha->fill_saved) < 1e-4);

    /* 3. Pixel check: a render-target pixel's visibility disagrees with the
     * polygon only within 1 px of the boundary; and the share of hidden
     * pixels matches fill_saved. */
    long hidden = 0, total = 0;
    int step = 4;
    for (int y = 0; y < (int)ha->rt_px[1]; y += step)
        for (int x = 0; x < (int)ha->rt_px[0]; x += step) {
            double uv[2] = {(x + 0.5) / ha->rt_px[0], (y + 0.5) / ha->rt_px[1]};
            int vis = truth_visible(&m, uv[0], uv[1]), in = hidden_area_polygon_contains(ha, uv);
            total++;
            hidden += !in;
            if (vis != in) {
                double p[2] = {x + 0.5, y + 0.5}, best = INFINITY;
                for (uint32_t i = 0; i < ha->count; i++)
                    best = fmin(best, seg_dist(p, poly[i], poly[(i + 1) % ha->count]));
                if (best > 1.0)
                    fail_msg("%s eye %d: pixel (%d, %d) visible %d but polygon says %d, %.2f px "
                             "from the boundary", name, eye, x, y, vis, in, best);
            }
        }
    assert_true(fabs((double)hidden / total - ha->fill_saved) < 0.005);

    /* 4. The polygon test (used by the warp mesh for "under the hidden mesh")
     * agrees with the hidden triangles themselves, OpenVR form. */
    uint32_t nt = 0;
    assert_int_equal(hidden_area_openvr_get(ha, HIDDEN_AREA_HIDDEN, 0, &nt, NULL), HMD_SUCCESS);
    float(*tri)[2] = malloc(sizeof(float[2]) * nt);
    assert_int_equal(hidden_area_openvr_get(ha, HIDDEN_AREA_HIDDEN, nt, &nt, tri), HMD_SUCCESS);
    long disagree = 0;
    for (int y = 0; y < (int)ha->rt_px[1]; y += 9)
        for (int x = 0; x < (int)ha->rt_px[0]; x += 9) {
            double uv[2] = {(x + 0.5) / ha->rt_px[0], (y + 0.5) / ha->rt_px[1]};
            int under = 0, near_edge = 0;
            for (uint32_t i = 0; i < nt && !under; i += 3) {
                double l[3], a2 = 0;
                for (int q = 0; q < 3; q++) {
                    const float *a = tri[i + (q + 1) % 3], *b = tri[i + (q + 2) % 3];
                    l[q] = (b[0] - a[0]) * (uv[1] - a[1]) - (b[1] - a[1]) * (uv[0] - a[0]);
                    a2 += l[q];
                }
                int in = 1;
                for (int q = 0; q < 3; q++) {
                    double rel = l[q] / a2;
                    if (rel < -1e-6)
                        in = 0;
                    else if (rel < 1e-6)
                        near_edge = 1;
                }
                under |= in;
            }
            if (under == hidden_area_polygon_contains(ha, uv) && !near_edge)
                disagree++;
        }
    assert_int_equal(disagree, 0);
    free(tri);
    free(poly);
    free(ha);
}

static void run(int which)
{
    vive_device_desc *d = malloc(sizeof *d);
    const char *name;
    if (!load(d, which, &name)) {
        free(d);
        skip();
        return;
    }
    check_eye(name, d, 0);
    check_eye(name, d, 1);
    free(d);
}

static void test_vive_synth(void **s) { (void)s; run(0); }
static void test_index_hand(void **s) { (void)s; run(1); }
static void test_vive_capture(void **s) { (void)s; run(2); }
static void test_index_capture(void **s) { (void)s; run(3); }

static void test_tolerance_and_args(void **state)
{
    (void)state;
    vive_device_desc *d = malloc(sizeof *d);
    const char *name;
    load(d, 0, &name);
    lens_eye_model m;
    optics_view view;
    char err[256];
    assert_int_equal(lens_eye_model_init(&m, d, 0, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(optics_view_init(&view, &d->eye[0], err, sizeof err), HMD_SUCCESS);
    hidden_area *a = malloc(sizeof *a), *b = malloc(sizeof *b);
    hidden_area_params p1 = {.tol_px = 1.0}, p4 = {.tol_px = 4.0};
    assert_int_equal(hidden_area_build(a, &m, &p1, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(hidden_area_build(b, &m, &p4, err, sizeof err), HMD_SUCCESS);
    assert_true(b->count < a->count); /* a looser bound needs fewer vertices */
    uint32_t nv, ni;
    assert_int_equal(hidden_area_mesh_get(a, &view, 7, 0, &nv, NULL, 0, &ni, NULL),
                     HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(hidden_area_mesh_get(NULL, &view, 0, 0, &nv, NULL, 0, &ni, NULL),
                     HMD_ERROR_INVALID_ARGUMENT);
    free(a);
    free(b);
    free(d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vive_synth),
        cmocka_unit_test(test_index_hand),
        cmocka_unit_test(test_vive_capture),
        cmocka_unit_test(test_index_capture),
        cmocka_unit_test(test_tolerance_and_args),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
