/* track6_scene: 6-DoF scenes against exact truth (contract in track6_scene.h). */
#include "track6_scene.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lh_synth_hits.h"
#include "synth_motion.h"
#include "synth_rng.h"
#include "tracking/config_default.h"

#define TICKS_PER_MS 48000u
#define GYRO_NOISE_RAD_S 0.002
#define ACC_NOISE_M_S2 0.02
#define GYRO_CLIP_RAD_S (2000.0 * M_PI / 180.0)
/* updown: the accelerometer's +-4 g (a Vive's and an Index's default range) */
#define ACC_CLIP_M_S2 (4 * SYNTH_GRAVITY)
/* updown: the walk with UPDOWN_M up and down at UPDOWN_HZ from UPDOWN_AT_S for
 * UPDOWN_S (the index-yank capture's 0.6 m moves: 4.8 g peak, past the clip) */
#define UPDOWN_M 0.3
#define UPDOWN_HZ 2.0
#define UPDOWN_AT_S 4.0
#define UPDOWN_S 4.0

const double track6_scene_horizons_s[TRACK6_SCENE_HORIZONS] = {0, 0.020, 0.050};

static const char *const names[TRACK6_SCENE_COUNT] = {"walk", "turns", "crouch", "yank", "updown"};

const char *track6_scene_name(track6_scene_kind k)
{
    return (unsigned)k < TRACK6_SCENE_COUNT ? names[k] : "?";
}


static void motion_for(track6_scene_kind k, uint64_t seed, synth_motion *m)
{
    static const synth_profile prof[TRACK6_SCENE_COUNT] = {SYNTH_PROFILE_WALK, SYNTH_PROFILE_LOOK_AROUND,
                                                         SYNTH_PROFILE_WALK, SYNTH_PROFILE_FAST_TURN,
                                                         SYNTH_PROFILE_WALK};
    synth_motion_init(m, prof[k], seed);
    if (k == TRACK6_SCENE_CROUCH)
        m->walk[1][1] = (synth_wave){0.25, 0.2, 0.5}; /* metres, read as the walk's */
}

/* The scene's truth at t: the profile's, with updown's moves on top (their
 * acceleration in the specific force, turned into the headset frame). */
static void scene_eval(track6_scene_kind k, const synth_motion *m, double t, synth_truth *tr)
{
    synth_motion_eval(m, t, tr);
    if (k != TRACK6_SCENE_UPDOWN || t < UPDOWN_AT_S || t >= UPDOWN_AT_S + UPDOWN_S)
        return;
    double w = 2 * M_PI * UPDOWN_HZ, ph = w * (t - UPDOWN_AT_S), a_world[3] = {0, UPDOWN_M * w * w * cos(ph), 0}, a[3];
    tr->pos[1] += UPDOWN_M * (1 - cos(ph));
    quat_rotate(quat_conj((quat){tr->q[0], tr->q[1], tr->q[2], tr->q[3]}), a_world, a);
    for (int i = 0; i < 3; i++)
        tr->force[i] += a[i];
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void rms_p99(double *v, uint64_t n, double *rms, double *p99)
{
    double s = 0;
    for (uint64_t i = 0; i < n; i++)
        s += v[i] * v[i];
    *rms = n ? sqrt(s / (double)n) : 0;
    qsort(v, n, sizeof *v, cmp_double);
    *p99 = n ? v[(uint64_t)(0.99 * (double)(n - 1))] : 0;
}

static quat to_quat(const double q[4]) { return (quat){q[0], q[1], q[2], q[3]}; }

static double dist_mm(const double a[3], const double b[3])
{
    return 1e3 * sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

/* The light pose measured at time t: the truth then, with noise, moved. */
static void light_pose(const track6_scene_opts *o, const synth_motion *m, double t, synth_rng *rng, double p[3],
                       quat *q)
{
    synth_truth tr;
    scene_eval(o->kind, m, t, &tr);
    double rv[3];
    for (int k = 0; k < 3; k++) {
        p[k] = tr.pos[k] + o->light_sigma_m * synth_rng_gauss(rng);
        rv[k] = o->light_sigma_rad * synth_rng_gauss(rng);
    }
    if (o->jump_m != 0 && t >= o->jump_at_s)
        p[0] += o->jump_m;
    if (o->reflect_frac > 0 && synth_rng_uniform(rng) < o->reflect_frac)
        for (int k = 0; k < 3; k++)
            p[k] += (0.05 + 0.45 * synth_rng_uniform(rng)) * (synth_rng_uniform(rng) < 0.5 ? -1 : 1);
    *q = quat_normalize(quat_mul(to_quat(tr.q), quat_exp(rv)));
}

/* The hits of LH1 slot k (station k % 2, axis (k / 2) % 2) at time t, fed
 * to the EKF as they would arrive (lag later, in one batch). */
static void slot_hits(const track6_scene_opts *o, const lhs_world *w, const synth_motion *m, int64_t k, double t,
                      synth_rng *rng, track6_ekf *ek)
{
    synth_truth tr;
    scene_eval(o->kind, m, t, &tr);
    lh_pose head = {to_quat(tr.q), {tr.pos[0], tr.pos[1], tr.pos[2]}};
    if (o->jump_m != 0 && t >= o->jump_at_s)
        head.p[0] += o->jump_m;
    int st = (int)(k % 2), ax = (int)((k / 2) % 2);
    if (o->one_station && st == 1)
        return;
    for (int i = 0; i < w->model.count; i++) {
        if (!lh_visible(&w->world_from_station[st], &head, w->model.pos_m[i], w->model.normal[i], w->min_cos))
            continue;
        lh_hit h = {.ticks = (uint64_t)llround(t * 48e6), .gen = LH_GEN1, .station = (uint8_t)st,
                    .axis = (uint8_t)ax, .sensor = (uint8_t)i};
        h.angle_rad = lh_project_sensor(LH_GEN1, ax, &w->cal[st][ax], &w->world_from_station[st], &head,
                                        w->model.pos_m[i], NULL) +
                      o->hit_sigma_rad * synth_rng_gauss(rng);
        if (o->reflect_frac > 0 && synth_rng_uniform(rng) < o->reflect_frac)
            h.angle_rad += (0.01 + 0.09 * synth_rng_uniform(rng)) * (synth_rng_uniform(rng) < 0.5 ? -1 : 1);
        track6_ekf_hit(ek, &h, &w->cal[st][ax], &w->world_from_station[st], w->model.pos_m[i]);
    }
}

/* The baseline: the newest light position moved on to t by the velocity of
 * the last two. */
static void hold_position(double lp[2][3], const double lt[2], int n, double t, double out[3])
{
    double dt = lt[1] - lt[0];
    for (int k = 0; k < 3; k++)
        out[k] = lp[1][k] + (n >= 2 && dt > 0 ? (lp[1][k] - lp[0][k]) / dt * (t - lt[1]) : 0);
}

int track6_scene_run(const track6_scene_opts *oin, track6_scene_result *r)
{
    track6_scene_opts o = *oin;
    o.seconds = config_default(o.seconds, 12);
    o.skip_s = config_default(o.skip_s, 2);
    o.light_hz = config_default(o.light_hz, 120);
    o.light_sigma_m = config_default(o.light_sigma_m, 0.0005);
    o.light_sigma_rad = config_default(o.light_sigma_rad, 0.002);
    o.light_lag_s = config_default(o.light_lag_s, 0.004);
    o.hit_sigma_rad = config_default(o.hit_sigma_rad, 1.5e-5);
    memset(r, 0, sizeof *r);
    uint64_t n = (uint64_t)(o.seconds * 1000);
    double *pe = malloc(sizeof(double) * n * TRACK6_SCENE_HORIZONS * 2);
    if (!pe)
        return -1;
    double *oe = pe + n * TRACK6_SCENE_HORIZONS;
    synth_motion m;
    motion_for(o.kind, o.seed, &m);
    synth_rng rng;
    synth_rng_seed(&rng, o.seed, 6);
    fusion_config fc = {.method = o.fusion};
    predict_config pc = {.method = o.predictor};
    fusion_filter *f = malloc(sizeof *f);
    predictor *pr = malloc(sizeof *pr);
    track6 *t6 = malloc(sizeof *t6);
    track6_ekf *ek = o.ekf ? malloc(sizeof *ek) : NULL;
    lhs_world *lw = o.ekf ? malloc(sizeof *lw) : NULL;
    if (!f || !pr || !t6 || (o.ekf && (!ek || !lw))) {
        free(pe), free(f), free(pr), free(t6), free(ek), free(lw);
        return -1;
    }
    if (o.ekf) {
        track6_ekf_init(ek, &o.ekf_cfg);
        lhs_world_init(lw, LH_GEN1, o.seed, 1);
        for (int k = 0; k < 2; k++)
            lw->world_from_station[k].p[1] += SYNTH_PIVOT_Y;
    }
    int64_t slot = 1;
    fusion_init(f, &fc);
    predict_init(pr, &pc);
    track6_init(t6, &o.track);
    double light_dt = 1.0 / o.light_hz, next_light = light_dt, return_at = -1, prev_shown[3] = {0},
           prev_true[3] = {0};
    int have_prev = 0, n_light = 0;
    double light_p[2][3] = {{0}}, light_t[2] = {0};
    uint64_t scored[TRACK6_SCENE_HORIZONS] = {0};
    double lost_end = o.lost_at_s + o.lost_s;
    if (o.lost_s > 0)
        return_at = lost_end;
    else if (o.jump_m != 0)
        return_at = o.jump_at_s;
    for (uint64_t i = 1; i <= n; i++) {
        double t = (double)i * 1e-3;
        synth_truth tr;
        scene_eval(o.kind, &m, t, &tr);
        hmd_imu_sample s = {.ticks = i * TICKS_PER_MS, .sample_ns = (int64_t)i * 1000000};
        for (int k = 0; k < 3; k++) {
            s.acc_m_s2[k] = tr.force[k] + ACC_NOISE_M_S2 * synth_rng_gauss(&rng);
            if (fabs(s.acc_m_s2[k]) > ACC_CLIP_M_S2) {
                s.acc_m_s2[k] = copysign(ACC_CLIP_M_S2, s.acc_m_s2[k]);
                s.flags |= HMD_SAMPLE_ACC_SATURATED_X << k;
            }
            double w = tr.omega[k] + GYRO_NOISE_RAD_S * synth_rng_gauss(&rng);
            if (fabs(w) > GYRO_CLIP_RAD_S) {
                w = copysign(GYRO_CLIP_RAD_S, w);
                s.flags |= HMD_SAMPLE_GYRO_SATURATED_X << k;
            }
            s.gyro_rad_s[k] = w;
        }
        fusion_update(f, &s);
        const fusion_state *st = fusion_get_state(f);
        predict_update(pr, st);
        track6_imu(t6, s.ticks, st->q, st->omega_rad_s, s.acc_m_s2, s.flags);
        if (ek)
            track6_ekf_imu(ek, s.ticks, s.gyro_rad_s, s.acc_m_s2, s.flags);
        for (; ek && (double)slot * LHS_SLOT_S <= t - o.light_lag_s; slot++) {
            double ts = (double)slot * LHS_SLOT_S;
            if (!(o.lost_s > 0 && ts >= o.lost_at_s && ts < lost_end))
                slot_hits(&o, lw, &m, slot, ts, &rng, ek);
        }
        /* the light measured at t - lag arrives now */
        while (next_light <= t - o.light_lag_s) {
            int lost = o.lost_s > 0 && next_light >= o.lost_at_s && next_light < lost_end;
            if (!lost) {
                double p[3];
                quat q;
                light_pose(&o, &m, next_light, &rng, p, &q);
                lh_pose lp = {q, {p[0], p[1], p[2]}};
                if (ek)
                    track6_ekf_seed(ek, (uint64_t)llround(next_light * 48e6), &lp);
                else if (track6_light(t6, (uint64_t)llround(next_light * 48e6), p, q)) {
                    memcpy(light_p[0], light_p[1], sizeof light_p[0]);
                    light_t[0] = light_t[1];
                    memcpy(light_p[1], p, sizeof light_p[1]);
                    light_t[1] = next_light;
                    n_light++;
                }
            }
            next_light += light_dt;
        }
        track6_pose tp;
        quat q_ekf;
        if (ek)
            track6_ekf_get(ek, 0, &tp, &q_ekf);
        else
            track6_get(t6, 0, &tp);
        if (o.light_hold)
            hold_position(light_p, light_t, n_light, t, tp.position_m);
        double truth_p[3] = {tr.pos[0], tr.pos[1], tr.pos[2]};
        if (o.lost_s > 0 && t >= o.lost_at_s && t < lost_end) {
            double e = dist_mm(tp.position_m, truth_p);
            r->lost_err_max_mm = fmax(r->lost_err_max_mm, e);
            r->lost_err_end_mm = e;
            r->lost_sigma_end_mm = tp.position_sigma_m * 1e3;
            r->lost_untracked = !tp.tracked;
        }
        if (have_prev && return_at >= 0 && t >= return_at && t < return_at + 1) {
            double step[3];
            for (int k = 0; k < 3; k++)
                step[k] = (tp.position_m[k] - prev_shown[k]) - (truth_p[k] - prev_true[k]);
            double z[3] = {0, 0, 0};
            r->return_step_mm = fmax(r->return_step_mm, dist_mm(step, z));
        }
        if (return_at >= 0 && fabs(t - (return_at + 1)) < 0.5e-3)
            r->err_after_return_mm = dist_mm(tp.position_m, truth_p);
        memcpy(prev_shown, tp.position_m, sizeof prev_shown);
        memcpy(prev_true, truth_p, sizeof prev_true);
        have_prev = tp.have_world;
        int in_loss = o.lost_s > 0 && t >= o.lost_at_s && t < lost_end + 1;
        if (t < o.skip_s || !tp.have_world || in_loss || (o.jump_m != 0 && t >= o.jump_at_s))
            continue;
        for (int h = 0; h < TRACK6_SCENE_HORIZONS; h++) {
            double hs = track6_scene_horizons_s[h];
            if (t + hs > o.seconds)
                continue;
            synth_truth th;
            scene_eval(o.kind, &m, t + hs, &th);
            if (ek)
                track6_ekf_get(ek, hs, &tp, &q_ekf);
            else
                track6_get(t6, hs, &tp);
            if (o.light_hold)
                hold_position(light_p, light_t, n_light, t + hs, tp.position_m);
            quat q = ek ? q_ekf : quat_mul(tp.off_q, predict_orientation(pr, hs));
            pe[h * n + scored[h]] = dist_mm(tp.position_m, th.pos);
            oe[h * n + scored[h]] = quat_angle_between(q, to_quat(th.q)) * 180 / M_PI;
            scored[h]++;
        }
    }
    for (int h = 0; h < TRACK6_SCENE_HORIZONS; h++) {
        rms_p99(pe + h * n, scored[h], &r->pos_rms_mm[h], &r->pos_p99_mm[h]);
        rms_p99(oe + h * n, scored[h], &r->ori_rms_deg[h], &r->ori_p99_deg[h]);
    }
    r->scored = scored[0];
    r->stats = t6->stats;
    if (ek)
        r->ekf_stats = ek->stats;
    free(pe), free(f), free(pr), free(t6), free(ek), free(lw);
    return 0;
}
