/* lh_scene_run: a synthetic scene through the tracker (contract in lh_scene_run.h). */
#include "lh_scene_run.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define CAP 512
#define MAX_ERR 40000

static const char *const cal_names[LHS_CAL_COUNT] = {"nominal", "phase", "tilt", "curve", "all"};

const char *lhs_cal_terms_name(lhs_cal_terms c) { return (unsigned)c < LHS_CAL_COUNT ? cal_names[c] : "?"; }

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static lh_axis_cal masked(const lh_axis_cal *c, lhs_cal_terms t)
{
    lh_axis_cal m = {0};
    if (t >= LHS_CAL_PHASE)
        m.phase = c->phase;
    if (t >= LHS_CAL_TILT)
        m.tilt = c->tilt;
    if (t >= LHS_CAL_CURVE)
        m.curve = c->curve;
    if (t >= LHS_CAL_ALL)
        m = *c;
    return m;
}

/* RMS, p99 and max of v[0..n) (sorts v). */
static void stats(double *v, int n, double *rms, double *p99, double *max)
{
    double ss = 0;
    for (int i = 0; i < n; i++)
        ss += v[i] * v[i];
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    *rms = n ? sqrt(ss / n) : INFINITY;
    *p99 = n ? v[(int)(0.99 * (n - 1))] : INFINITY;
    *max = n ? v[n - 1] : INFINITY;
}

int lhs_run(const lhs_run_opts *o, lhs_run_result *res)
{
    lhs_world w;
    lhs_world_init(&w, o->gen, o->seed, 1);
    lh_tracker *t = malloc(sizeof *t);
    double *pe = malloc(2 * MAX_ERR * sizeof *pe);
    if (!t || !pe) {
        free(t);
        free(pe);
        return -1;
    }
    double *ae = pe + MAX_ERR;
    lh_tracker_init(t, &o->cfg, &w.model);
    lh_pose truth0;
    lhs_head_pose(o->scene, 0.0, &truth0);
    double up[3] = {0, 9.81, 0}, acc[3];
    quat_rotate(quat_conj(truth0.q), up, acc);
    lh_tracker_set_gravity(t, acc);
    synth_rng r;
    synth_rng_seed(&r, o->seed, 9);
    memset(res, 0, sizeof *res);
    res->first_pose_s = -1;
    int ne = 0, sent = o->cal_terms == LHS_CAL_NONE || o->ootx_s < 0;
    int64_t spent = 0;
    int perturbed = 0, have_prev = 0;
    double prev_err[3] = {0, 0, 0};
    double jump_from = o->jump_from_s > 0 ? o->jump_from_s : o->eval_from_s;
    /* a pose's error is measured from the first pose on; errors from eval_from_s */
    lh_pose st_then[2];
    int64_t slots = (int64_t)(o->seconds / LHS_SLOT_S);
    for (int64_t k = 0; k < slots; k++) {
        double ts = (double)k * LHS_SLOT_S;
        if (!sent && ts >= o->ootx_s) {
            for (int st = 0; st < 2; st++) {
                lh_station_info info = {.have_ootx = 1, .id = 0x100u + (unsigned)st};
                for (int ax = 0; ax < 2; ax++)
                    info.axis[ax] = masked(&w.cal[st][ax], o->cal_terms);
                lh_tracker_set_station_info(t, st, &info);
            }
            sent = 1;
        }
        if (o->perturb_s > 0 && !perturbed && ts >= o->perturb_s && t->world) {
            lh_tracker_station *ps = &t->station[o->perturb_station & 1];
            for (int q = 0; q < 3; q++)
                ps->world_from_station.p[q] += o->perturb_m[q];
            ps->from_boot = 0;
            perturbed = 1;
            for (int st = 0; st < 2; st++)
                st_then[st] = t->station[st].world_from_station;
        }
        lh_hit h[CAP];
        int n = lhs_slot_hits(&w, o->scene, &r, k, h, CAP);
        if (o->hide >= 0 && ts < o->hide_until_s) {
            int m = 0;
            for (int i = 0; i < n; i++)
                if (h[i].station != o->hide)
                    h[m++] = h[i];
            n = m;
        }
        if (o->imu_rate) {
            /* the body rate over 1 ms at the slot's centre, as a gyro reads it */
            double tc = ((double)k + 0.5) * LHS_SLOT_S, rv[3];
            lh_pose a, b;
            lhs_head_pose(o->scene, tc - 0.0005, &a);
            lhs_head_pose(o->scene, tc + 0.0005, &b);
            quat_log(quat_mul(quat_conj(a.q), b.q), rv);
            for (int q = 0; q < 3; q++)
                rv[q] /= 0.001;
            lh_tracker_set_rate(t, (uint64_t)(k * LHS_SLOT_TICKS + LHS_SLOT_TICKS / 2), rv);
        }
        lh_tracker_pose p[2];
        uint64_t solves = t->stats.solves;
        int64_t t0 = now_ns();
        int np = lh_tracker_push(t, h, n, p, 2);
        if (t->stats.solves != solves)
            spent += now_ns() - t0;
        for (int i = 0; i < np; i++) {
            res->poses++;
            double tp = (double)p[i].ticks / 48e6;
            if (res->first_pose_s < 0) {
                res->first_pose_s = tp - (double)t->stats.first_hit_ticks / 48e6;
                if (o->perturb_s <= 0)
                    for (int st = 0; st < 2; st++)
                        st_then[st] = t->station[st].world_from_station;
            }
            lh_pose tr, inv0 = lh_pose_inverse(&truth0), head0 = {t->world_from_head0.q, {0, 0, 0}};
            lhs_head_pose(o->scene, tp, &tr);
            lh_pose W = lh_pose_compose(&head0, &inv0), want = lh_pose_compose(&W, &tr);
            double d2 = 0, e[3], j2 = 0;
            for (int q = 0; q < 3; q++) {
                e[q] = p[i].world_from_head.p[q] - want.p[q];
                d2 += e[q] * e[q];
                j2 += pow(e[q] - prev_err[q], 2);
            }
            if (have_prev && tp >= jump_from && 1000 * sqrt(j2) > res->max_jump_mm)
                res->max_jump_mm = 1000 * sqrt(j2);
            memcpy(prev_err, e, sizeof prev_err);
            have_prev = 1;
            if (tp < o->eval_from_s || ne >= MAX_ERR)
                continue;
            pe[ne] = 1000 * sqrt(d2);
            ae[ne] = quat_angle_between(p[i].world_from_head.q, want.q) * 180 / M_PI;
            ne++;
        }
    }
    stats(pe, ne, &res->rms_mm, &res->p99_mm, &res->max_mm);
    stats(ae, ne, &res->rms_deg, &res->p99_deg, &res->max_deg);
    res->switch_jump_mm = 1000 * t->stats.switch_jump_m;
    res->solves = t->stats.solves;
    res->ns_per_solve = res->solves ? (double)spent / (double)res->solves : NAN;
    for (int st = 0; st < LH_MAX_STATIONS; st++)
        res->stations_placed += t->station[st].calibrated;
    for (int st = 0; st < 2 && res->first_pose_s >= 0; st++) {
        /* the station's move at the headset's start (the world's origin) */
        lh_pose a = st_then[st], b = t->station[st].world_from_station, ia = lh_pose_inverse(&a);
        lh_pose d = lh_pose_compose(&b, &ia);
        double x[3], origin[3] = {0, 0, 0};
        lh_pose_apply(&d, origin, x);
        res->station_moved_mm[st] = 1000 * sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    }
    free(t);
    free(pe);
    return 0;
}
