/* lh_tracker_refine: the stations after the boot (contract in
 * lh_tracker.h): a station placed late stepped toward agreeing with the
 * anchor's view of the headset, and OOTX terms switched in without moving
 * a station's own view of it. */
#include <math.h>
#include <string.h>

#include "lighthouse/lh_tracker_internal.h"

/* A step every REFINE_GAP (a sweep of each axis and station at least), from
 * windows with REFINE_MIN_HITS of the anchor and of the station. Each
 * target comes from one window's single-station solves: millimetres of
 * noise, so it is smoothed (REFINE_GAIN a step, a time constant of about
 * 1 s) and the station moves toward the smoothed target by at most STEP_M
 * at the headset a step (EARLY_STEP_M until refine_s after the first
 * pose): the world never jumps, it is pulled. */
#define REFINE_GAP_TICKS ((uint64_t)(0.033 * LH_TICKS_PER_S))
#define REFINE_MIN_HITS 24
#define REFINE_GAIN 0.03
#define STEP_M 0.25e-3
#define EARLY_STEP_M 5e-3
#define REFINE_SIGMAS 3.0

int lh_tracker_window_hits(const lh_tracker *t, int s)
{
    int n = 0;
    for (int i = 0; i < t->win_n; i++)
        n += t->win[i].station == s;
    return n;
}

/* The anchor: a station with its OOTX terms when there is one (its view
 * is the unbiased one), else the one seen most; kept while it stays the
 * best kind. */
static int pick_anchor(const lh_tracker *t)
{
    int best = -1;
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        const lh_tracker_station *st = &t->station[s];
        if (!st->calibrated || st->probation)
            continue;
        if (best < 0 || st->cal_in_use > t->station[best].cal_in_use ||
            (st->cal_in_use == t->station[best].cal_in_use && st->hits > t->station[best].hits))
            best = s;
    }
    int a = t->anchor;
    int keep = a >= 0 && t->station[a].calibrated && !t->station[a].probation;
    if (keep && (best < 0 || t->station[a].cal_in_use >= t->station[best].cal_in_use))
        return a;
    return best;
}

int lh_tracker_switch_cal(lh_tracker *t, int s)
{
    lh_tracker_station *st = &t->station[s];
    if (!st->cal_pending)
        return 0;
    if (!st->calibrated) {
        st->cal_pending = 0;
        st->cal_in_use = 1;
        return 0;
    }
    if (lh_tracker_window_hits(t, s) < REFINE_MIN_HITS)
        return -1;
    lh_tracker_pose old_own, new_own, before;
    int had = lh_tracker_solve_window(t, -1, &before, NULL) == 0;
    if (lh_tracker_solve_window(t, s, &old_own, NULL) != 0)
        return -1;
    st->cal_in_use = 1;
    if (lh_tracker_solve_window(t, s, &new_own, NULL) != 0) {
        st->cal_in_use = 0;
        return -1;
    }
    lh_tracker_keep_view(st, &old_own, &new_own);
    st->cal_pending = 0;
    if (had)
        lh_tracker_note_switch(t, lh_tracker_window_moved(t, &before));
    return 0;
}

/* How far the headset's point (head, world) moves when the station moves
 * from `from` to `to` (dr and dp, world, returned). */
static double head_move(const lh_pose *from, const lh_pose *to, const double head[3], double dr[3], double dp[3])
{
    double lever[3];
    for (int k = 0; k < 3; k++) {
        dp[k] = to->p[k] - from->p[k];
        lever[k] = head[k] - from->p[k];
    }
    quat_log(quat_mul(to->q, quat_conj(from->q)), dr);
    /* turned by dr about its centre and moved by dp: dr x lever + dp */
    double mv[3] = {dr[1] * lever[2] - dr[2] * lever[1] + dp[0], dr[2] * lever[0] - dr[0] * lever[2] + dp[1],
                    dr[0] * lever[1] - dr[1] * lever[0] + dp[2]};
    return sqrt(mv[0] * mv[0] + mv[1] * mv[1] + mv[2] * mv[2]);
}

/* Moves station s toward its target, by the part of the way that is over
 * REFINE_SIGMAS standard errors of the smoothed target (noise alone moves
 * nothing) and at most cap at the headset: returns the move there. */
static double step_toward(lh_tracker_station *st, const double head[3], double se, double cap)
{
    lh_pose *w = &st->world_from_station;
    double dp[3], dr[3];
    double m = head_move(w, &st->ref_target, head, dr, dp);
    double go = m - REFINE_SIGMAS * se;
    if (!(go > 0))
        return 0.0;
    double k = (go < cap ? go : cap) / m;
    for (int i = 0; i < 3; i++) {
        w->p[i] += k * dp[i];
        dr[i] *= k;
    }
    w->q = quat_normalize(quat_mul(quat_exp(dr), w->q));
    return k * m;
}

/* One bounded step of st toward its target, counted. */
static void pull(lh_tracker *t, lh_tracker_station *st, const double head[3], double se, int settled)
{
    double moved = step_toward(st, head, se, settled ? STEP_M : EARLY_STEP_M);
    t->stats.station_steps++;
    if (settled && moved > t->stats.step_max_m)
        t->stats.step_max_m = moved;
}

void lh_tracker_refine(lh_tracker *t, const lh_tracker_pose *pose)
{
    if (!t->world || t->refining)
        return;
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        if (t->station[s].cal_pending)
            lh_tracker_switch_cal(t, s);
    if (pose->ticks - t->last_step_ticks < REFINE_GAP_TICKS)
        return;
    t->anchor = pick_anchor(t);
    int a = t->anchor;
    if (a < 0 || lh_tracker_window_hits(t, a) < REFINE_MIN_HITS)
        return;
    t->last_step_ticks = pose->ticks;
    lh_tracker_pose pa;
    int have_pa = 0;
    int settled = t->stats.have_first_pose &&
                  pose->ticks - t->stats.first_pose_ticks >= (uint64_t)(t->cfg.refine_s * LH_TICKS_PER_S);
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        lh_tracker_station *st = &t->station[s];
        /* Only stations placed late, from tracked poses: those placed
         * from the boot's means (still, or one moving window) agree at the
         * boot's place, and one window's single-station solve is noisier
         * than those means and biased by the motion model and by nominal
         * LH2 terms: refining them drags a still pose by millimetres. */
        if (st->bundle_target && !st->probation && st->calibrated && !st->cal_pending) {
            /* the bundle adjustment's target (lh_tracker_bundle.c), the
             * anchor's too: the set moves so as to keep the pose here */
            pull(t, st, pose->world_from_head.p, 0.0, settled);
            continue;
        }
        int rough = st->probation || !st->from_boot;
        if (s == a || !rough || !st->calibrated || st->cal_pending || lh_tracker_window_hits(t, s) < REFINE_MIN_HITS)
            continue;
        if (!have_pa && lh_tracker_solve_window(t, a, &pa, NULL) != 0)
            return;
        have_pa = 1;
        lh_tracker_pose ps;
        if (lh_tracker_solve_window(t, s, &ps, NULL) != 0)
            continue;
        /* the station where it sees the headset where the anchor does:
         * pa * ps^-1 * world_from_station */
        lh_pose inv = lh_pose_inverse(&ps.world_from_head);
        lh_pose hs = lh_pose_compose(&inv, &st->world_from_station);
        lh_pose target = lh_pose_compose(&pa.world_from_head, &hs);
        /* a running mean of the first targets, then the smoothing; the
         * targets' spread at the headset beside it */
        double g = 1.0 / (st->ref_n + 1), dr[3], dp[3];
        g = g > REFINE_GAIN ? g : REFINE_GAIN;
        if (!st->ref_n) {
            st->ref_target = target;
            st->ref_var = 0.0;
        }
        double e = head_move(&st->ref_target, &target, pa.world_from_head.p, dr, dp);
        st->ref_var += (st->ref_n ? g : 1.0) * (e * e - st->ref_var);
        for (int k = 0; k < 3; k++)
            st->ref_target.p[k] += g * (target.p[k] - st->ref_target.p[k]);
        st->ref_target.q = quat_slerp(st->ref_target.q, target.q, g);
        st->ref_n++;
        /* the smoothed target's standard error: var g / (2 - g) for the
         * exponential mean (var / n for the running one) */
        double se = sqrt(st->ref_var * g / (2.0 - g));
        if (st->probation) {
            /* not in the poses yet: it goes where the targets say */
            st->world_from_station = st->ref_target;
            st->probation = st->ref_n < LH_TRACKER_LATE_SOLVES;
            continue;
        }
        pull(t, st, pa.world_from_head.p, se, settled);
    }
}
