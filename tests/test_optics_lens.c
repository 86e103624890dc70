/*
 * optics_lens and optics_view: the forward map against PROTOCOL.md 4 computed
 * here from the parsed config's raw fields, the inverse against the forward,
 * the inverse's failure region, the projection and the recommended size.
 * Configs: the synthetic Vive (real Vive lens values), a hand-written Index
 * (DPOLY3_SCALED), and both real captures when $HMD_CAPTURES holds them.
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

#include "optics/optics_lens.h"
#include "optics/optics_view.h"
#include "optics_fixtures.h"

typedef struct fixture {
    const char *name;
    vive_device_desc desc;
} fixture;

static int load(fixture *f, int which)
{
    char err[512] = "", path[1024];
    hmd_result r;
    switch (which) {
    case 0: f->name = "synth vive"; r = optics_fixture_vive_synth(&f->desc, err, sizeof err); break;
    case 1: f->name = "hand index"; r = optics_fixture_index_hand(&f->desc, err, sizeof err); break;
    case 2:
        f->name = "vive_cal.pcap.gz";
        r = optics_fixture_from_capture(
            optics_fixture_capture_path(path, sizeof path, "vive_cal.pcap.gz"), &f->desc, err,
            sizeof err);
        break;
    default:
        f->name = "index-yank-up-down.rec.gz";
        r = optics_fixture_from_capture(
            optics_fixture_capture_path(path, sizeof path, "index-yank-up-down.rec.gz"),
            &f->desc, err, sizeof err);
        break;
    }
    if (r == HMD_ERROR_IO) {
        print_message("captures not found (%s): skipping %s\n", err, f->name);
        return 0;
    }
    if (r != HMD_SUCCESS)
        fail_msg("%s: %s", f->name, err);
    return 1;
}

/* PROTOCOL.md 4, written out again from the raw config, sharing no code. */
static int reference_forward(const vive_device_desc *d, int eye, int ch, double u, double v,
                             double out[2])
{
    const vive_eye *e = &d->eye[eye];
    const vive_lens_channel *c = &e->channel[ch];
    double aspect = d->info.aspect_x_over_y > 0 ? d->info.aspect_x_over_y
                                                : (double)d->info.eye_width_px / d->info.eye_height_px;
    double px = 2 * u - 1, py = (2 * v - 1) / aspect;
    double tx = px - c->center[0], ty = py - c->center[1];
    double r2 = tx * tx + ty * ty;
    double k4 = c->type == VIVE_DISTORT_DPOLY3_SCALED ? c->coeffs[3] : 0.0;
    double dd = 1.0 / (1.0 + r2 * c->coeffs[0] + r2 * r2 * c->coeffs[1] +
                       r2 * r2 * r2 * c->coeffs[2]) + k4;
    double s = 0.5 / (1 + e->grow_for_undistort);
    out[0] = 0.5 + (tx * dd + c->center[0]) * s;
    out[1] = 0.5 + (ty * dd + c->center[1]) * s * aspect;
    return r2 <= e->undistort_r2_cutoff;
}

static void check_forward(const fixture *f)
{
    for (int eye = 0; eye < 2; eye++) {
        lens_eye_model m;
        char err[256];
        assert_int_equal(lens_eye_model_init(&m, &f->desc, eye, err, sizeof err), HMD_SUCCESS);
        int inside = 0, outside = 0;
        for (int i = 0; i <= 40; i++)
            for (int j = 0; j <= 40; j++) {
                double u = i / 40.0, v = j / 40.0;
                optics_distortion_uv du;
                optics_compute_distortion(&m, u, v, &du);
                const float *got[3] = {du.red_rt_uv, du.green_rt_uv, du.blue_rt_uv};
                for (int c = 0; c < 3; c++) {
                    double want[2], fw[2];
                    int ok = reference_forward(&f->desc, eye, c, u, v, want);
                    assert_int_equal(du.channel_valid[c], ok);
                    assert_int_equal(lens_forward(&m, c, u, v, fw), ok);
                    if (ok) {
                        inside++;
                        assert_true(fabs(fw[0] - want[0]) < 1e-12 && fabs(fw[1] - want[1]) < 1e-12);
                        assert_true(fabs(got[c][0] - want[0]) < 1e-6 && fabs(got[c][1] - want[1]) < 1e-6);
                    } else {
                        outside++;
                        assert_true(got[c][0] == -1.0f && got[c][1] == -1.0f);
                        assert_int_equal(du.valid, 0);
                    }
                }
            }
        /* The panel corners are past the cutoff on both headsets. */
        assert_true(inside > 0 && outside > 0);
    }
}

static void check_jacobian(const fixture *f)
{
    lens_eye_model m;
    char err[256];
    assert_int_equal(lens_eye_model_init(&m, &f->desc, 0, err, sizeof err), HMD_SUCCESS);
    const double h = 1e-6;
    for (int c = 0; c < 3; c++)
        for (double u = 0.1; u < 0.95; u += 0.2)
            for (double v = 0.1; v < 0.95; v += 0.2) {
                double f0[2], j[2][2], fu[2], fv[2], fu2[2], fv2[2], jj[2][2];
                if (lens_forward_jacobian(&m, c, u, v, f0, j) != 1)
                    continue;
                lens_forward_jacobian(&m, c, u + h, v, fu, jj);
                lens_forward_jacobian(&m, c, u - h, v, fu2, jj);
                lens_forward_jacobian(&m, c, u, v + h, fv, jj);
                lens_forward_jacobian(&m, c, u, v - h, fv2, jj);
                for (int i = 0; i < 2; i++) {
                    assert_true(fabs((fu[i] - fu2[i]) / (2 * h) - j[i][0]) < 1e-6);
                    assert_true(fabs((fv[i] - fv2[i]) / (2 * h) - j[i][1]) < 1e-6);
                }
            }
}

/* inverse(forward(p)) = p wherever p is within the cutoff. */
static void check_inverse(const fixture *f)
{
    for (int eye = 0; eye < 2; eye++) {
        lens_eye_model m;
        char err[256];
        assert_int_equal(lens_eye_model_init(&m, &f->desc, eye, err, sizeof err), HMD_SUCCESS);
        double worst = 0;
        int n = 0, maxit = 0;
        for (int c = 0; c < 3; c++)
            for (int i = 0; i <= 100; i++)
                for (int j = 0; j <= 100; j++) {
                    double u = -0.05 + 1.1 * i / 100.0, v = -0.05 + 1.1 * j / 100.0, uv[2], back[2];
                    if (!lens_forward(&m, c, u, v, uv))
                        continue;
                    int it;
                    lens_inverse_status s = lens_inverse(&m, c, uv, back, &it);
                    if (s != LENS_INVERSE_OK)
                        fail_msg("%s eye %d ch %d: inverse of (%g, %g) r2 %g: %s", f->name, eye, c,
                                 u, v, lens_r2(&m, c, u, v), lens_inverse_status_string(s));
                    double e = hypot((back[0] - u) * m.panel_px[0], (back[1] - v) * m.panel_px[1]);
                    if (e > worst)
                        worst = e;
                    if (it > maxit)
                        maxit = it;
                    n++;
                }
        print_message("%s eye %d: inverse o forward, %d points: max error %.3g panel px, "
                      "<= %d Newton steps\n", f->name, eye, n, worst, maxit);
        assert_true(n > 10000);
        assert_true(worst < 1e-6);
    }
}

/* Past the cutoff: a render-target UV whose preimage is past the cutoff is
 * refused, never answered with a folded-back point. */
static void check_inverse_failure(const fixture *f)
{
    lens_eye_model m;
    char err[256];
    assert_int_equal(lens_eye_model_init(&m, &f->desc, 0, err, sizeof err), HMD_SUCCESS);
    for (int c = 0; c < 3; c++) {
        const lens_channel_model *ch = &m.ch[c];
        double rc = sqrt(m.r2_cutoff);
        for (int a = 0; a < 32; a++) {
            double th = a * 2 * M_PI / 32, dir[2] = {cos(th), sin(th)};
            /* Walk out along the ray in render-target space from the channel's
             * centre: inside the image of the cutoff it inverts, beyond it fails. */
            double cuv[2] = {0.5 + ch->center[0] * 0.5 / (1 + m.grow),
                             0.5 + ch->center[1] * 0.5 / (1 + m.grow) * m.aspect};
            /* Radius of the cutoff's image along this ray, from the forward map. */
            double pu = (ch->center[0] + rc * dir[0] * 0.999999 + 1) / 2;
            double pv = ((ch->center[1] + rc * dir[1] * 0.999999) * m.aspect + 1) / 2;
            double edge[2];
            assert_true(lens_forward(&m, c, pu, pv, edge));
            double ex = edge[0] - cuv[0], ey = edge[1] - cuv[1];
            for (double k = 0.1; k < 3.0; k += 0.05) {
                double uv[2] = {cuv[0] + ex * k, cuv[1] + ey * k}, p[2];
                lens_inverse_status s = lens_inverse(&m, c, uv, p, NULL);
                if (k < 0.999)
                    assert_int_equal(s, LENS_INVERSE_OK);
                else if (k > 1.001)
                    assert_int_not_equal(s, LENS_INVERSE_OK);
                if (s == LENS_INVERSE_OK)
                    assert_true(lens_r2(&m, c, p[0], p[1]) <= m.r2_cutoff);
            }
        }
    }
    double bad[2] = {NAN, 0.5}, p[2];
    assert_int_not_equal(lens_inverse(&m, 1, bad, p, NULL), LENS_INVERSE_OK);
    double far[2] = {40.0, -30.0};
    assert_int_not_equal(lens_inverse(&m, 1, far, p, NULL), LENS_INVERSE_OK);
}

static void check_view(const fixture *f)
{
    for (int eye = 0; eye < 2; eye++) {
        lens_eye_model m;
        optics_view v;
        char err[256];
        assert_int_equal(lens_eye_model_init(&m, &f->desc, eye, err, sizeof err), HMD_SUCCESS);
        assert_int_equal(optics_view_init(&v, &f->desc.eye[eye], err, sizeof err), HMD_SUCCESS);
        optics_fov_tan t;
        optics_projection_raw(&v, &t);
        assert_true(t.left < 0 && t.right > 0 && t.top < 0 && t.bottom > 0);
        /* Independently: the lens centre (green) looks straight ahead. */
        const lens_channel_model *g = &m.ch[VIVE_CHANNEL_GREEN];
        double cuv[2] = {0.5 + g->center[0] * 0.5 / (1 + m.grow),
                         0.5 + g->center[1] * 0.5 / (1 + m.grow) * m.aspect}, tan[2], back[2];
        optics_rt_uv_to_tan(&v, cuv, tan);
        assert_true(fabs(tan[0]) < 1e-6 && fabs(tan[1]) < 1e-6);
        optics_tan_to_rt_uv(&v, (double[2]){0.3, -0.7}, back);
        optics_rt_uv_to_tan(&v, back, tan);
        assert_true(fabs(tan[0] - 0.3) < 1e-12 && fabs(tan[1] + 0.7) < 1e-12);
        /* Edges from K directly: tan = (n + cx)/fx with n = -+(1+grow). */
        const double(*k)[3] = f->desc.eye[eye].intrinsics;
        double gr = 1 + f->desc.eye[eye].grow_for_undistort;
        assert_true(fabs(t.left - (-gr + k[0][2]) / k[0][0]) < 1e-12);
        assert_true(fabs(t.right - (gr + k[0][2]) / k[0][0]) < 1e-12);
        assert_true(fabs(t.top + (gr + k[1][2]) / k[1][1]) < 1e-12);
        assert_true(fabs(t.bottom + (-gr + k[1][2]) / k[1][1]) < 1e-12);

        optics_recommended_size rs, rs2;
        optics_recommended_size_get(&m, 1.0, &rs);
        optics_recommended_size_get(&m, 0.5, &rs2);
        /* Independently: numeric derivative of the forward map at the centre. */
        double pc[2] = {(g->center[0] + 1) / 2, (g->center[1] * m.aspect + 1) / 2}, a[2], b[2];
        double h = 1e-5;
        lens_forward(&m, 1, pc[0] + h, pc[1], a);
        lens_forward(&m, 1, pc[0] - h, pc[1], b);
        double dudu = (a[0] - b[0]) / (2 * h);
        assert_true(fabs(rs.scalar_channel[1] - 1.0 / dudu) < 1e-6);
        assert_true(rs.scalar >= rs.scalar_channel[0] && rs.scalar >= rs.scalar_channel[1] &&
                    rs.scalar >= rs.scalar_channel[2]);
        assert_true(labs((long)rs2.width_px * 2 - (long)rs.width_px) <= 1);
        print_message("%s eye %d: tan l %.4f r %.4f t %.4f b %.4f; recommended %ux%u "
                      "(scalar %.4f)\n", f->name, eye, t.left, t.right, t.top, t.bottom,
                      rs.width_px, rs.height_px, rs.scalar);
    }
}

static void run_all(int which)
{
    fixture f;
    if (!load(&f, which)) {
        skip();
        return;
    }
    check_forward(&f);
    check_jacobian(&f);
    check_inverse(&f);
    check_inverse_failure(&f);
    check_view(&f);
}

static void test_vive_synth(void **state) { (void)state; run_all(0); }
static void test_index_hand(void **state) { (void)state; run_all(1); }
static void test_vive_capture(void **state) { (void)state; run_all(2); }
static void test_index_capture(void **state) { (void)state; run_all(3); }

static void test_bad_configs(void **state)
{
    (void)state;
    fixture f;
    load(&f, 0);
    lens_eye_model m;
    optics_view v;
    char err[256] = "";
    vive_eye e = f.desc.eye[0];
    e.undistort_r2_cutoff = 0;
    assert_int_equal(lens_eye_model_from_eye(&m, &e, 0.9, 1080, 1200, err, sizeof err),
                     HMD_ERROR_INVALID_ARGUMENT);
    e = f.desc.eye[0];
    e.undistort_r2_cutoff = 9.0; /* the Vive's cubic has a pole well before r2 = 9 */
    assert_int_equal(lens_eye_model_from_eye(&m, &e, 0.9, 1080, 1200, err, sizeof err),
                     HMD_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(err, "folds"));
    assert_int_equal(lens_eye_model_from_eye(&m, &f.desc.eye[0], 0, 1080, 1200, err, sizeof err),
                     HMD_ERROR_INVALID_ARGUMENT);
    e = f.desc.eye[0];
    e.intrinsics[0][0] = 0;
    assert_int_equal(optics_view_init(&v, &e, err, sizeof err), HMD_ERROR_INVALID_ARGUMENT);
    assert_int_equal(lens_eye_model_init(&m, NULL, 0, err, sizeof err), HMD_ERROR_INVALID_ARGUMENT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vive_synth),
        cmocka_unit_test(test_index_hand),
        cmocka_unit_test(test_vive_capture),
        cmocka_unit_test(test_index_capture),
        cmocka_unit_test(test_bad_configs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
