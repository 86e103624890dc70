/*
 * lh_tracker_level: rest detection; a world re-levelled from the stations'
 * OOTX gravity (the up onto y, about the headset, once); a rest's world not
 * turned by the stations; a motion window levelling a world without OOTX;
 * and through the device on synthesised captures
 * whose start moves (walk, look-around): the world's tilt against the
 * truth's, the re-level announced as a new world generation with its
 * transform, the located position not jumping at it.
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

#include "api/api_light.h"
#include "hmd/hmd.h"
#include "lighthouse/lh_tracker.h"
#include "synth_capture.h"
#include "synth_truth.h"

#define DEG (M_PI / 180)

static double angle_to_y(const double v[3])
{
    double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    return acos(fmin(1.0, v[1] / n));
}

static void test_rest_detect(void **state)
{
    (void)state;
    lh_level_rest r = {0};
    double w0[3] = {0.01, -0.01, 0.005}, a0[3] = {0.3, 9.7, -1.0}, mean[3];
    uint32_t n = 0;
    for (int i = 0; i < 300; i++) {
        double a[3] = {a0[0] + 0.02 * ((i % 7) - 3), a0[1], a0[2]};
        n = lh_level_rest_push(&r, w0, a, mean);
    }
    assert_int_equal(n, 300);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(mean[k] - a0[k]) < 0.01);
    /* a turn ends it */
    double turn[3] = {0, 0.2, 0};
    assert_int_equal(lh_level_rest_push(&r, turn, a0, mean), 0);
    assert_int_equal(lh_level_rest_push(&r, w0, a0, mean), 1);
    /* a jolt without a turn ends it too */
    for (int i = 0; i < 50; i++)
        lh_level_rest_push(&r, w0, a0, mean);
    double jolt[3] = {a0[0] + 2.0, a0[1], a0[2]};
    assert_int_equal(lh_level_rest_push(&r, w0, jolt, mean), 0);
    /* a steady push (3 m/s^2 sideways: the mean is not g) is no rest */
    memset(&r, 0, sizeof r);
    double push[3] = {3.0, 9.80665, 0};
    for (int i = 0; i < 100; i++)
        n = lh_level_rest_push(&r, w0, push, mean);
    assert_int_equal(n, 0);
}

/* A tracker whose world exists, tilted by tilt about x against the truth
 * (up_true: the truth's up in it), the headset at c, two stations whose
 * OOTX gravity reads up_true (plus err about z on the second). */
static void tilted_tracker(lh_tracker *t, double tilt, double err, lh_up_source start)
{
    lh_tracker_init(t, NULL, NULL);
    double acc[3] = {0, 9.8, 0};
    lh_tracker_level_up(t, 0, acc, start);
    t->world = 1;
    double up_true[3] = {0, cos(tilt), sin(tilt)};
    t->hist_n = 1;
    t->hist[0].ticks = 1000;
    t->hist[0].world_from_head = (lh_pose){quat_identity(), {0.8, 0.1, -1.2}};
    const double pos[2][3] = {{-1.6, 2.3, -2.2}, {1.7, 2.2, -2.0}};
    for (int s = 0; s < 2; s++) {
        lh_tracker_station *st = &t->station[s];
        double ax[3] = {0.2, 1.0 - s, 0.3}, rv[3];
        for (int k = 0; k < 3; k++)
            rv[k] = 0.7 * ax[k];
        st->world_from_station = (lh_pose){quat_exp(rv), {pos[s][0], pos[s][1], pos[s][2]}};
        st->calibrated = 1;
        st->info.have_ootx = 1;
        double e[3] = {0, 0, s ? err : 0}, u[3], g[3];
        quat_rotate(quat_exp(e), up_true, u);
        quat_rotate(quat_conj(st->world_from_station.q), u, g);
        for (int k = 0; k < 3; k++)
            st->info.gravity[k] = (float)g[k];
    }
}

static void test_ootx_relevel(void **state)
{
    (void)state;
    lh_tracker *t = calloc(1, sizeof *t);
    assert_non_null(t);
    tilted_tracker(t, 5 * DEG, 0, LH_UP_TILT);
    lh_pose before = t->station[0].world_from_station, T;
    assert_int_equal(lh_tracker_level_update(t, &T), 1);
    assert_int_equal(t->level.source, LH_UP_OOTX);
    assert_int_equal(t->level.changes, 1);
    assert_true(fabs(t->level.last_angle_rad - 5 * DEG) < 1e-3);
    /* the truth's up is y now; the headset did not move */
    double up[3], c[3] = {0.8, 0.1, -1.2}, c2[3];
    assert_int_equal(lh_tracker_level_ootx_up(t, up), 2);
    assert_true(angle_to_y(up) < 1e-4);
    lh_pose_apply(&T, c, c2);
    for (int k = 0; k < 3; k++) {
        assert_true(fabs(c2[k] - c[k]) < 1e-9);
        assert_true(fabs(t->hist[0].world_from_head.p[k] - c[k]) < 1e-9);
    }
    /* the stations went through T */
    lh_pose want = lh_pose_compose(&T, &before);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(t->station[0].world_from_station.p[k] - want.p[k]) < 1e-9);
    /* no heading turn: T's axis is horizontal */
    assert_true(fabs(T.q.y) < 1e-9);
    /* once: the same up again is no change */
    assert_int_equal(lh_tracker_level_update(t, &T), 0);
    assert_int_equal(t->level.changes, 1);
    free(t);
}

static void test_rest_outranks_ootx(void **state)
{
    (void)state;
    lh_tracker *t = calloc(1, sizeof *t);
    assert_non_null(t);
    /* levelled from a rest; the stations say 1.5 deg off (2 deg apart) */
    tilted_tracker(t, 1.5 * DEG, 2 * DEG, LH_UP_REST);
    lh_pose T;
    assert_int_equal(lh_tracker_level_update(t, &T), 0);
    assert_int_equal(t->level.source, LH_UP_REST);
    assert_int_equal(t->level.changes, 0);
    /* the same stations turn a world made from the filter's tilt */
    tilted_tracker(t, 1.5 * DEG, 2 * DEG, LH_UP_TILT);
    assert_int_equal(lh_tracker_level_update(t, &T), 1);
    /* a later rest (the headset still, its specific force 0.5 deg off the
     * world's y through its pose) turns it again: it is better */
    double acc[3] = {0, 9.8 * cos(0.5 * DEG), 9.8 * sin(0.5 * DEG)}, acc_head[3];
    quat_rotate(quat_conj(t->hist[0].world_from_head.q), acc, acc_head);
    t->hist[0].ticks = 2000;
    lh_tracker_level_up(t, 2000, acc_head, LH_UP_REST);
    assert_int_equal(lh_tracker_level_update(t, &T), 1);
    assert_int_equal(t->level.source, LH_UP_REST);
    assert_true(fabs(t->level.last_angle_rad - 0.5 * DEG) < 1e-6);
    free(t);
}

/* A world levelled from the orientation filter's tilt, no OOTX gravity:
 * only a motion window can level it. */
static lh_tracker *tilt_levelled_tracker(void)
{
    lh_tracker *t = calloc(1, sizeof *t);
    assert_non_null(t);
    tilted_tracker(t, 0, 0, LH_UP_TILT);
    for (int s = 0; s < 2; s++)
        t->station[s].info.have_ootx = 0;
    lh_pose T;
    assert_int_equal(lh_tracker_level_update(t, &T), 0);
    return t;
}

/* No OOTX (index-yank's stations never send a whole frame), a start in
 * motion: a window of tracked motion levels the world; one levelled from a
 * rest is not turned by it (the same error), and a window is weighed once. */
static void test_motion_levels(void **state)
{
    (void)state;
    lh_tracker *t = tilt_levelled_tracker();
    lh_pose T;
    double up[3] = {sin(2 * DEG), cos(2 * DEG), 0};
    lh_tracker_level_world_up(t, up, LH_LEVEL_MOTION_S);
    assert_int_equal(lh_tracker_level_update(t, &T), 1);
    assert_int_equal(t->level.source, LH_UP_MOTION);
    assert_true(fabs(t->level.last_angle_rad - 2 * DEG) < 1e-6);
    double v[3];
    quat_rotate(T.q, up, v);
    assert_true(angle_to_y(v) < 1e-6);
    assert_int_equal(lh_tracker_level_update(t, &T), 0);
    tilted_tracker(t, 0, 0, LH_UP_REST);
    for (int s = 0; s < 2; s++)
        t->station[s].info.have_ootx = 0;
    lh_tracker_level_world_up(t, up, LH_LEVEL_MOTION_S);
    assert_int_equal(lh_tracker_level_update(t, &T), 0);
    assert_int_equal(t->level.source, LH_UP_REST);
    free(t);
}

/* The motion window's fit on a known path: a walk's 2 Hz bob and sway,
 * speeding up from 0.1 to 0.4 m/s, gravity 1.5 deg off the world's y, the light's positions 0.5 mm
 * noisy and 10 ms late, one a slot. The mean specific force alone is off by
 * the motion; the fit is not. */
static void test_motion_fit(void **state)
{
    (void)state;
    const double tilt = 1.5 * DEG, g = 9.80665, up[3] = {sin(tilt), cos(tilt), 0};
    lh_level_fit f;
    memset(&f, 0, sizeof f);
    double mean[3] = {0, 0, 0};
    uint32_t rng = 12345;
    int light_n = 0, n = 0;
    for (int i = 0; i <= 1000; i++) {
        double t = i * 1e-3, w = 2 * M_PI * 2.0;
        /* position: 0.1 m/s + 0.3 m/s^2 along x, 3 cm bob (y), 2 cm sway (z) */
        double a[3] = {0.3, -0.03 * w * w * sin(w * t), -0.02 * (w / 2) * (w / 2) * sin(w / 2 * t)};
        double fw[3];
        for (int k = 0; k < 3; k++) {
            fw[k] = a[k] + g * up[k];
            mean[k] += fw[k];
        }
        n++;
        uint64_t ticks = 1000000 + (uint64_t)i * 48000;
        lh_level_fit_imu(&f, ticks, fw);
        if (i % 8 == 0 && i >= 10) { /* the light of 10 ms ago */
            double tl = t - 0.010, p[3] = {0.1 * tl + 0.15 * tl * tl, 0.03 * sin(w * tl), 0.02 * sin(w / 2 * tl)};
            for (int k = 0; k < 3; k++) {
                rng = rng * 1103515245u + 12345u;
                p[k] += 0.5e-3 * (((rng >> 8) & 0xffff) / 32768.0 - 1.0);
            }
            light_n += lh_level_fit_light(&f, ticks - 480000, p);
        }
    }
    assert_int_equal(lh_level_fit_light(&f, 1000000, (double[3]){0, 0, 0}), 0); /* older than the kept samples */
    assert_true(fabs(lh_level_fit_seconds(&f) - 1.0) < 1e-9);
    double u[3];
    assert_int_equal(lh_level_fit_up(&f, u), 1);
    double err = acos(fmin(1.0, u[0] * up[0] + u[1] * up[1] + u[2] * up[2])) / DEG;
    double mn = sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]);
    double err_mean = acos(fmin(1.0, (mean[0] * up[0] + mean[1] * up[1] + mean[2] * up[2]) / mn)) / DEG;
    print_message("motion fit: %d light positions, up %.4f deg off (the mean specific force's: %.3f deg)\n", light_n,
                  err, err_mean);
    assert_true(light_n > 100);
    assert_true(err < 0.02);
    assert_true(err_mean > 0.3);
    /* a window whose gravity is not g (a bad window) gives no up */
    lh_level_fit bad = f;
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            bad.rhs[k][r] *= 2.0;
    assert_int_equal(lh_level_fit_up(&bad, u), 0);
    lh_level_fit empty;
    memset(&empty, 0, sizeof empty);
    assert_int_equal(lh_level_fit_up(&empty, u), 0);
}

/* A short window's up counts for less: a world levelled from one is
 * levelled again by a full window that disagrees. */
static void test_short_window_weighs_less(void **state)
{
    (void)state;
    lh_tracker *t = tilt_levelled_tracker();
    lh_pose T;
    double up[3] = {sin(1 * DEG), cos(1 * DEG), 0};
    lh_tracker_level_world_up(t, up, LH_LEVEL_FIRST_MOTION_S);
    assert_int_equal(lh_tracker_level_update(t, &T), 1);
    assert_true(t->level.sigma_rad > 0.3 * DEG);
    double up2[3] = {0, cos(0.3 * DEG), sin(0.3 * DEG)};
    lh_tracker_level_world_up(t, up2, LH_LEVEL_MOTION_S);
    assert_int_equal(lh_tracker_level_update(t, &T), 1);
    assert_true(fabs(t->level.sigma_rad - 0.3 * DEG) < 1e-9);
    /* a full window's world is not turned by a short window */
    lh_tracker_level_world_up(t, up, LH_LEVEL_FIRST_MOTION_S);
    assert_int_equal(lh_tracker_level_update(t, &T), 0);
    free(t);
}

/* ---- through the device, on a synthesised capture ---- */

/* The rotation truth_from_world at a light pose: q_true q_pose^-1. */
static quat truth_from_world(const synth_truth_q *tr, size_t nt, const lh_tracker_pose *p)
{
    size_t lo = 0, hi = nt;
    while (lo + 1 < hi) {
        size_t mid = (lo + hi) / 2;
        if (tr[mid].ticks <= p->ticks)
            lo = mid;
        else
            hi = mid;
    }
    return quat_mul(tr[lo].q, quat_conj(p->world_from_head.q));
}

typedef struct level_run {
    double tilt_deg;        /* the world's: truth_from_world averaged over the light poses from 2 s on */
    lh_tracker_level level;
    uint32_t gen_max, relevel_gens;
    double jump_max_m;      /* located position change across a re-level's generation */
    double first_relevel_s; /* after the first light pose; -1: none */
    double floor_err_m;     /* floor_y_m against the start's height less the nominal 1.65 m */
    double start_y_m;       /* the start's height at the end */
} level_run;

static void run_scene(synth_profile profile, level_run *out)
{
    synth_options o = {.seed = 1, .profile = profile, .light = 1};
    synth_capture *f = synth_capture_make(&o);
    assert_non_null(f);
    size_t nt;
    synth_truth_q *tr = synth_truth_read_q(f->truth, &nt);
    hmd_context *ctx;
    hmd_device *dev;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = f->path};
    assert_int_equal(hmd_device_open(ctx, &oi, &dev), HMD_SUCCESS);
    static lh_tracker_pose poses[4096];
    uint32_t np = 0;
    hmd_imu_sample s[4];
    uint32_t n;
    hmd_result res;
    memset(out, 0, sizeof *out);
    out->first_relevel_s = -1;
    double last_p[3] = {0, 0, 0}, start[3] = {0, 0, 0}; /* the headset's start, through each re-level */
    uint32_t last_gen = 0;
    do {
        /* a few samples a read: the head moves under a millimetre between locates */
        res = hmd_device_read_samples(dev, -1, 2, &n, s);
        uint32_t got = 0;
        assert_int_equal(api_light_read_poses(dev, 4096 - np, &got, poses + np), HMD_SUCCESS);
        np += got;
        if (!n)
            continue;
        hmd_pose p;
        hmd_pose_ext e = {.size = sizeof e};
        assert_int_equal(hmd_device_locate_ext(dev, s[n - 1].sample_ns, &p, &e), HMD_SUCCESS);
        if (e.world_generation != last_gen && last_gen > 0 && e.world_change_generation == e.world_generation) {
            double d2 = 0;
            for (int k = 0; k < 3; k++)
                d2 += pow(p.position_m[k] - last_p[k], 2);
            out->jump_max_m = fmax(out->jump_max_m, sqrt(d2));
            if (!out->relevel_gens++ && np)
                out->first_relevel_s = (double)(int64_t)(s[n - 1].ticks - poses[0].ticks) / 48e6;
            const double *cq = e.world_change_orientation;
            quat_rotate((quat){cq[0], cq[1], cq[2], cq[3]}, start, start);
            for (int k = 0; k < 3; k++)
                start[k] += e.world_change_position_m[k];
        }
        /* the nominal floor stays under the start as the world turns */
        if (e.world_generation > 0)
            out->floor_err_m = fmax(out->floor_err_m, fabs(e.floor_y_m - (start[1] - 1.65)));
        last_gen = e.world_generation;
        memcpy(last_p, p.position_m, sizeof last_p);
    } while (res == HMD_SUCCESS && n > 0);
    out->gen_max = last_gen;
    out->start_y_m = start[1];
    api_light_info li;
    assert_int_equal(api_light_get_info(dev, &li), HMD_SUCCESS);
    out->level = li.level;
    assert_true(np > 100);
    quat sum = {0, 0, 0, 0};
    for (uint32_t i = 0; i < np; i++) {
        if (poses[i].ticks - poses[0].ticks < 2 * 48000000ull)
            continue;
        quat q = truth_from_world(tr, nt, &poses[i]);
        if (q.w < 0)
            q = (quat){-q.w, -q.x, -q.y, -q.z};
        sum = (quat){sum.w + q.w, sum.x + q.x, sum.y + q.y, sum.z + q.z};
    }
    double y[3] = {0, 1, 0}, u[3];
    quat_rotate(quat_normalize(sum), y, u);
    out->tilt_deg = angle_to_y(u) / DEG;
    free(tr);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    synth_capture_free(f);
}

/* A start that moves: no rest before the world, so the world is levelled
 * from the orientation filter, then from the stations' OOTX (the synthesised
 * stations' gravity is exact up to its 8 bits) and the first window of
 * tracked motion. The light world used to be
 * levelled from the mean of the slow samples: 7.8 deg (walk) and 2.7 deg
 * (look-around) off. */
static void test_moving_start(void **state)
{
    (void)state;
    const synth_profile scenes[] = {SYNTH_PROFILE_WALK, SYNTH_PROFILE_LOOK_AROUND};
    for (int i = 0; i < 2; i++) {
        level_run r;
        run_scene(scenes[i], &r);
        print_message("%s: tilt %.3f deg, up from source %d, %u re-levels (the first %.2f s after the first pose, "
                      "last %.2f deg), jump at a re-level %.2f mm, the start (and floor) moved %.2f mm up\n",
                      synth_profile_name(scenes[i]), r.tilt_deg, (int)r.level.source, (unsigned)r.level.changes,
                      r.first_relevel_s, r.level.last_angle_rad / DEG, 1e3 * r.jump_max_m, 1e3 * r.start_y_m);
        /* levelled while the world is young, before the 2 s in which its
         * stations may still move in large steps are over (the OOTX, 3.5 s
         * in, and a 3 s motion window came after that: 2.55 s on the walk) */
        assert_true(r.first_relevel_s > 0 && r.first_relevel_s < 2.0);
        /* the stations' 8-bit gravity levels to a few tenths; what station
         * refinement from tracked poses later turns on a walk adds as much */
        assert_true(r.tilt_deg < 1.0);
        assert_true(r.level.source == LH_UP_OOTX || r.level.source == LH_UP_MOTION);
        assert_true(r.level.changes >= 1);
        /* each re-level reached the API as a generation with its transform */
        assert_true(r.relevel_gens >= 1);
        assert_true(r.gen_max >= 1 + r.relevel_gens);
        /* turned about the headset: the position moves as the head does
         * between two locates (under 1 mm), not by tilt x distance */
        assert_true(r.jump_max_m < 0.003);
        assert_true(r.floor_err_m < 1e-6);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rest_detect),
        cmocka_unit_test(test_ootx_relevel),
        cmocka_unit_test(test_rest_outranks_ootx),
        cmocka_unit_test(test_motion_levels),
        cmocka_unit_test(test_motion_fit),
        cmocka_unit_test(test_short_window_weighs_less),
        cmocka_unit_test(test_moving_start),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
