/* lh_tracker_stations: where the tracker's base stations come from: the boot
 * means, late placement from tracked poses, and the switch to OOTX terms
 * (contract in lh_tracker.h). */
#include <math.h>
#include <string.h>

#include "lighthouse/lh_tracker_internal.h"

void lh_tracker_boot_reset(lh_tracker *t) { memset(t->boot, 0, sizeof t->boot); }

int lh_tracker_boot_add(lh_tracker *t, const lh_hit *h)
{
    lh_boot_mean *m = &t->boot[h->station][h->sensor][h->axis];
    if (m->n >= LH_TRACKER_BOOT_MIN_N && fabs(h->angle_rad - m->sum / m->n) > LH_TRACKER_BOOT_GATE_RAD)
        return 1;
    m->n++;
    m->sum += h->angle_rad;
    m->sumsq += h->angle_rad * h->angle_rad;
    return 0;
}

const lh_axis_cal *lh_tracker_station_cal(const lh_tracker_station *st)
{
    return st->cal_in_use ? st->info.axis : st->fit;
}

/* Solves station_from_head from hits of station s alone (in its frame),
 * with the terms it has now (cal: those; NULL: lh_tracker_station_cal's). */
static int solve_in_station(const lh_tracker *t, int s, const lh_hit *hits, int n, const lh_axis_cal *cal,
                            lh_pose *station_from_head)
{
    lh_scene sc;
    memset(&sc, 0, sizeof sc);
    sc.gen = t->gen;
    sc.model = &t->model;
    sc.st[s].known = 1;
    sc.st[s].world_from_station = lh_pose_identity();
    memcpy(sc.st[s].cal, cal ? cal : lh_tracker_station_cal(&t->station[s]), sizeof sc.st[s].cal);
    lh_solve_opts o = {.max_residual_rad = LH_TRACKER_MAX_RESIDUAL_RAD};
    lh_solution sol;
    if (lh_solve(&sc, hits, n, NULL, &o, &sol, NULL) != 0 || !sol.ok)
        return -1;
    *station_from_head = sol.world_from_head;
    return 0;
}

int lh_tracker_place_from_boot(lh_tracker *t, int s)
{
    lh_hit v[LH_MAX_SENSORS * 2];
    int n = 0;
    for (int i = 0; i < t->model.count; i++)
        for (int ax = 0; ax < 2; ax++) {
            const lh_boot_mean *m = &t->boot[s][i][ax];
            if (m->n < (uint32_t)t->boot_min_n || m->n == 0)
                continue;
            v[n] = (lh_hit){.angle_rad = m->sum / m->n, .gen = (uint8_t)t->gen, .station = (uint8_t)s,
                            .axis = (uint8_t)ax, .sensor = (uint8_t)i};
            n++;
        }
    lh_pose sfh;
    if (n < 11 || solve_in_station(t, s, v, n, NULL, &sfh) != 0)
        return -1;
    /* the world is where the headset was: world_from_station =
     * world_from_head0 * head0_from_station */
    if (!t->world && t->have_gravity) {
        double up[3] = {0, 1, 0};
        t->world_from_head0 = (lh_pose){quat_from_to(t->gravity_head, up), {0, 0, 0}};
    }
    lh_pose hfs = lh_pose_inverse(&sfh);
    lh_tracker_station *st = &t->station[s];
    st->world_from_station = lh_pose_compose(&t->world_from_head0, &hfs);
    st->calibrated = st->from_boot = 1;
    return 0;
}

void lh_tracker_place_late(lh_tracker *t, const lh_tracker_pose *pose)
{
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        lh_tracker_station *st = &t->station[s];
        lh_pose sfh;
        if (st->calibrated || !st->hits || lh_tracker_window_hits(t, s) < 11 ||
            solve_in_station(t, s, t->win, t->win_n, NULL, &sfh) != 0)
            continue;
        /* a first guess (the solve ignores motion): refined against the
         * anchor before its hits count (lh_tracker_refine) */
        lh_pose hfs = lh_pose_inverse(&sfh);
        st->world_from_station = lh_pose_compose(&pose->world_from_head, &hfs);
        st->calibrated = st->probation = 1;
        st->ref_n = 0;
    }
}

double lh_tracker_window_moved(lh_tracker *t, const lh_tracker_pose *before)
{
    lh_tracker_pose after;
    if (lh_tracker_solve_window(t, -1, &after, NULL) != 0)
        return -1.0;
    double d2 = 0;
    for (int k = 0; k < 3; k++)
        d2 += pow(after.world_from_head.p[k] - before->world_from_head.p[k], 2);
    return sqrt(d2);
}

void lh_tracker_note_switch(lh_tracker *t, double moved_m)
{
    if (moved_m > t->stats.switch_jump_m)
        t->stats.switch_jump_m = moved_m;
}

void lh_tracker_set_station_info(lh_tracker *t, int s, const lh_station_info *info)
{
    if (s < 0 || s >= LH_MAX_STATIONS || !info)
        return;
    lh_tracker_station *st = &t->station[s];
    int same = st->info.have_ootx && !memcmp(&st->info.axis, &info->axis, sizeof info->axis);
    st->info = *info;
    if (t->cfg.nominal || !info->have_ootx || (same && (st->cal_in_use || st->cal_pending)))
        return;
    t->stats.cal_switches++;
    if (st->calibrated && st->from_boot && !st->fitted) {
        /* Re-solved from the boot means with the new terms: the world is
         * the headset there, so it stays; the pose just before and just
         * after, from the same hits, say how far the switch moved the
         * headset in the world. */
        lh_pose kept = st->world_from_station;
        lh_tracker_pose before;
        int had = t->world && lh_tracker_solve_window(t, -1, &before, NULL) == 0;
        st->cal_in_use = 1;
        int placed = lh_tracker_place_from_boot(t, s) == 0;
        double moved = placed && had ? lh_tracker_window_moved(t, &before) : -1.0;
        /* A still boot's means, or one moving window's where the re-solve
         * hardly moves the pose (far from that window it can move the
         * world by millimetres). Else, or when the means no longer solve
         * (a reflection in one of them), the station keeps its view
         * instead (below). */
        if (placed && (t->boot_min_n > 1 || (moved >= 0 && moved <= LH_TRACKER_SWITCH_MAX_M))) {
            lh_tracker_note_switch(t, moved);
            return;
        }
        st->world_from_station = kept;
    }
    /* placed from one window or from tracked poses, or its terms fitted:
     * the station keeps its view of the headset (lh_tracker_switch_cal,
     * now or with the next window that can) */
    st->cal_in_use = 0;
    st->cal_pending = 1;
    lh_tracker_switch_cal(t, s);
}

/* The terms' fit (lh_tracker.h, lh_bundle_fit_cal): until refine_s after
 * the first pose, while a station has no OOTX terms, a window of its hits
 * at most every FIT_GAP (two windows' span: no hit in two), slow windows
 * only (lh_tracker_window_turned), and only one that differs from every
 * kept one (what the terms do shows between views: a still head's windows
 * add only noise), in the station's own frame (its moves in the world do
 * not touch them); a fit from FIT_MIN windows on, again with each new one
 * until LH_TRACKER_FIT_WINDOWS; then the terms are kept. */
#define FIT_GAP_TICKS ((uint64_t)(0.066 * LH_TICKS_PER_S))
#define FIT_MIN 6
#define FIT_DIV_RAD 0.01 /* a window this much turned from every kept one, or */
#define FIT_DIV_M 0.005  /* this far from it */
#define FIT_SWITCH_HITS 24

void lh_tracker_keep_view(lh_tracker_station *st, const lh_tracker_pose *old_own, const lh_tracker_pose *new_own)
{
    /* world_from_station so that the station sees the headset where it saw
     * it before: old_own * new_own^-1 * world_from_station */
    lh_pose inv = lh_pose_inverse(&new_own->world_from_head);
    lh_pose d = lh_pose_compose(&old_own->world_from_head, &inv);
    st->world_from_station = lh_pose_compose(&d, &st->world_from_station);
    st->ref_n = 0;
    st->bundle_target = 0;
}

/* Station s's terms set to cal, its pose moved so that it sees the
 * window's headset where it saw it (as an OOTX switch of a station placed
 * from tracked poses): 0, or -1 when the window cannot show it (nothing
 * changed). */
static int set_fit_keep_view(lh_tracker *t, int s, const lh_axis_cal cal[2])
{
    lh_tracker_station *st = &t->station[s];
    if (lh_tracker_window_hits(t, s) < FIT_SWITCH_HITS)
        return -1;
    lh_tracker_stats keep = t->stats;
    lh_tracker_pose before, old_own, new_own;
    int had = lh_tracker_solve_window(t, -1, &before, NULL) == 0;
    lh_axis_cal old[2];
    memcpy(old, st->fit, sizeof old);
    int ok = lh_tracker_solve_window(t, s, &old_own, NULL) == 0;
    memcpy(st->fit, cal, sizeof st->fit);
    ok = ok && lh_tracker_solve_window(t, s, &new_own, NULL) == 0;
    t->stats = keep;
    if (!ok) {
        memcpy(st->fit, old, sizeof st->fit);
        return -1;
    }
    lh_tracker_keep_view(st, &old_own, &new_own);
    double moved = had ? lh_tracker_window_moved(t, &before) : -1.0;
    t->stats = keep;
    lh_tracker_note_switch(t, moved);
    return 0;
}

/* A station placed from a still boot's means is placed again from them
 * with the new terms (the world stays the headset's start, where the boot
 * saw it: the pose now moves by what the fit corrects, so only before
 * refine_s); any other keeps its view. */
static int apply_fit(lh_tracker *t, int s, const lh_axis_cal cal[2])
{
    lh_tracker_station *st = &t->station[s];
    if (!st->from_boot || t->boot_min_n <= 1)
        return set_fit_keep_view(t, s, cal);
    lh_axis_cal old[2];
    lh_pose kept = st->world_from_station;
    memcpy(old, st->fit, sizeof old);
    memcpy(st->fit, cal, sizeof st->fit);
    if (lh_tracker_place_from_boot(t, s) == 0)
        return 0;
    memcpy(st->fit, old, sizeof st->fit);
    st->world_from_station = kept;
    return -1;
}

void lh_tracker_fit_cal(lh_tracker *t, const lh_tracker_pose *pose, const uint8_t *used)
{
    int terms = t->cfg.fit_terms ? t->cfg.fit_terms : LH_BUNDLE_FIT_PHASE | LH_BUNDLE_FIT_TILT;
    if (t->gen != LH_GEN1 || t->cfg.nominal || (terms & LH_TRACKER_FIT_NONE) || !t->stats.have_first_pose ||
        pose->ticks - t->stats.first_pose_ticks >= (uint64_t)(t->cfg.refine_s * LH_TICKS_PER_S))
        return;
    for (int s = 0; s < LH_TRACKER_FIT_STATIONS; s++) {
        lh_tracker_station *st = &t->station[s];
        lh_tracker_phase *ph = &t->phase[s];
        if (!st->calibrated || st->probation || st->cal_in_use || st->cal_pending || ph->n >= LH_TRACKER_FIT_WINDOWS ||
            (ph->n && pose->ticks - ph->last_ticks < FIT_GAP_TICKS))
            continue;
        lh_bundle_window *w = &ph->w[ph->n];
        int cnt[LH_MAX_STATIONS];
        if (!lh_tracker_window_turned(t, pose, used, s, w, cnt) || cnt[s] < LH_BUNDLE_PHASE_HITS)
            continue;
        lh_pose station_from_world = lh_pose_inverse(&st->world_from_station);
        w->head = lh_pose_compose(&station_from_world, &pose->world_from_head);
        ph->last_ticks = pose->ticks;
        int differs = 1;
        for (int i = 0; i < ph->n && differs; i++) {
            double d2 = 0;
            for (int k = 0; k < 3; k++)
                d2 += pow(w->head.p[k] - ph->w[i].head.p[k], 2);
            differs = quat_angle_between(w->head.q, ph->w[i].head.q) >= FIT_DIV_RAD || d2 >= FIT_DIV_M * FIT_DIV_M;
        }
        if (!differs)
            continue;
        if (++ph->n < FIT_MIN)
            continue;
        lh_axis_cal c[2];
        memcpy(c, st->fit, sizeof c);
        if (lh_bundle_fit_cal(t->gen, s, terms, ph->w, ph->n, c, &ph->last) == 0 && apply_fit(t, s, c) == 0)
            st->fitted = 1;
    }
}
