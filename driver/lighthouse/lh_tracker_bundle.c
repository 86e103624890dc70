/* lh_tracker_bundle: the tracker's windows into lh_bundle's ring and the
 * bundle's station poses handed to the refinement as targets (contract in
 * lh_tracker.h; the solve in lh_bundle.h). */
#include <math.h>
#include <string.h>
#include <time.h>

#include "lighthouse/lh_tracker_internal.h"

/* A window offered every OFFER_GAP (the ring takes few: only new places);
 * one bounded solve every SOLVE_GAP, warm from the last (ITER steps at
 * most: about a millisecond a step on ~50 windows). Windows faster than
 * SLOW_* are not offered: their motion, taken out by one velocity, would
 * bias the stations more than their place adds. */
#define OFFER_GAP_TICKS ((uint64_t)(0.05 * LH_TICKS_PER_S))
#define SOLVE_GAP_TICKS ((uint64_t)(1.0 * LH_TICKS_PER_S))
#define EARLY_SOLVES 20
#define EARLY_GAP_TICKS ((uint64_t)(0.25 * LH_TICKS_PER_S))
#define ITER 4
#define ITER_NEW_CAL 12 /* after a station's OOTX terms switch in: the ring's poses are off by degrees */
#define SLOW_M_S 0.5
#define SLOW_RAD_S 1.0
#define RATE_MAX_AGE_S 0.05

static int64_t cpu_ns(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0)
        return 0;
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int station_in(const lh_tracker *t, int s)
{
    const lh_tracker_station *st = &t->station[s];
    return st->calibrated && !st->probation;
}

int lh_tracker_window_turned(const lh_tracker *t, const lh_tracker_pose *pose, const uint8_t *used, int only,
                             lh_bundle_window *w, int cnt[LH_MAX_STATIONS])
{
    const lh_pose *head = &pose->world_from_head;
    double wb[3], v[3] = {t->vel[0], t->vel[1], t->vel[2]};
    double age = fabs((double)(int64_t)(pose->ticks - t->rate_ticks)) / LH_TICKS_PER_S;
    if (t->rate_ticks && age < RATE_MAX_AGE_S)
        memcpy(wb, t->rate, sizeof wb);
    else
        quat_rotate(quat_conj(head->q), t->vel + 3, wb);
    if (sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > SLOW_M_S ||
        sqrt(wb[0] * wb[0] + wb[1] * wb[1] + wb[2] * wb[2]) > SLOW_RAD_S)
        return 0;
    double vb[3];
    quat_rotate(quat_conj(head->q), v, vb);
    /* one station's: its newest sweep of each axis only (a sweep's timing
     * jitter is one offset of all its hits, which the pose takes up) */
    uint64_t newest[2] = {0, 0};
    for (int i = 0; only >= 0 && i < t->win_n; i++)
        if (used[i] && t->win[i].station == only && t->win[i].ticks > newest[t->win[i].axis])
            newest[t->win[i].axis] = t->win[i].ticks;
    memset(cnt, 0, sizeof(int) * LH_MAX_STATIONS);
    w->n = 0;
    for (int i = 0; i < t->win_n && w->n < LH_BUNDLE_HITS; i++) {
        const lh_hit *h = &t->win[i];
        if (!used[i] || !station_in(t, h->station) || (only >= 0 && h->station != only))
            continue;
        if (only >= 0 && h->ticks + 2 * LH_TRACKER_SLOT_TICKS <= newest[h->axis])
            continue;
        /* at the hit: exp(wb dt) from the pose's frame, moved by vb dt */
        double dt = (double)(int64_t)(h->ticks - pose->ticks) / LH_TICKS_PER_S;
        double rv[3] = {wb[0] * dt, wb[1] * dt, wb[2] * dt};
        lh_bundle_obs *o = &w->obs[w->n++];
        quat_rotate(quat_exp(rv), t->model.pos_m[h->sensor], o->x_head);
        for (int k = 0; k < 3; k++)
            o->x_head[k] += vb[k] * dt;
        o->angle_rad = h->angle_rad;
        o->station = h->station;
        o->axis = h->axis;
        cnt[h->station]++;
    }
    w->head = *head;
    w->ticks = pose->ticks;
    return 1;
}

/* The window just solved, in the anchor's frame (lh_tracker_window_turned);
 * 0 when not worth offering. */
static int make_window(const lh_tracker *t, const lh_tracker_pose *pose, const uint8_t *used, lh_bundle_window *w)
{
    int cnt[LH_MAX_STATIONS];
    if (!lh_tracker_window_turned(t, pose, used, -1, w, cnt))
        return 0;
    int a = t->anchor, others = 0;
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        others += s != a && cnt[s] >= LH_BUNDLE_MIN_HITS;
    if (cnt[a] < LH_BUNDLE_MIN_HITS || !others)
        return 0;
    lh_pose anchor_from_world = lh_pose_inverse(&t->station[a].world_from_station);
    w->head = lh_pose_compose(&anchor_from_world, &pose->world_from_head);
    return 1;
}

static void solve(lh_tracker *t, uint32_t cal)
{
    lh_bundle_state *b = &t->bundle;
    int a = b->anchor;
    const lh_pose *wa = &t->station[a].world_from_station;
    lh_pose anchor_from_world = lh_pose_inverse(wa);
    lh_scene sc;
    lh_tracker_scene(t, &sc);
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        sc.st[s].world_from_station = lh_pose_compose(&anchor_from_world, &t->station[s].world_from_station);
    lh_bundle_opts o = {.max_iter = cal != b->cal_in_use ? ITER_NEW_CAL : ITER};
    b->cal_in_use = cal;
    b->changed = 0;
    lh_pose out[LH_MAX_STATIONS];
    int64_t c0 = cpu_ns();
    int rc = lh_bundle_solve(&sc, a, b->ring.w, b->ring.n, &o, out, &b->stats.last);
    int64_t dc = cpu_ns() - c0;
    lh_bundle_stats *bs = &b->stats;
    bs->cpu_ns_total += dc;
    bs->cpu_ns_max = dc > bs->cpu_ns_max ? dc : bs->cpu_ns_max;
    bs->solves++;
    if (rc != 0 || !b->stats.last.ok) {
        bs->solves_failed++;
        return;
    }
    /* The bundle's stations in the world (the anchor where it is now),
     * then the whole set moved so that the window just solved gives the
     * pose it gave: only the stations' relative poses are the bundle's,
     * and the headset's pose here is the world's best guess. Moving the
     * anchor alone would move the world by the old stations' disagreement. */
    lh_pose target[LH_MAX_STATIONS], now[LH_MAX_STATIONS];
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        now[s] = t->station[s].world_from_station;
        target[s] = lh_pose_compose(wa, &out[s]);
    }
    lh_tracker_stats keep = t->stats;
    lh_tracker_pose p_now, p_ba;
    int ok = lh_tracker_solve_window(t, -1, &p_now, NULL) == 0;
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        t->station[s].world_from_station = target[s];
    ok = ok && lh_tracker_solve_window(t, -1, &p_ba, NULL) == 0;
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        t->station[s].world_from_station = now[s];
    t->stats = keep;
    if (!ok)
        return;
    lh_pose inv = lh_pose_inverse(&p_ba.world_from_head);
    lh_pose g = lh_pose_compose(&p_now.world_from_head, &inv);
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        lh_tracker_station *st = &t->station[s];
        if (!station_in(t, s) || st->cal_pending)
            continue;
        st->ref_target = lh_pose_compose(&g, &target[s]);
        st->bundle_target = 1;
    }
}

void lh_tracker_bundle(lh_tracker *t, const lh_tracker_pose *pose, const uint8_t *used)
{
    lh_bundle_state *b = &t->bundle;
    int a = t->anchor;
    if (!t->world || t->refining || a < 0 || !station_in(t, a))
        return;
    if (b->ring.n && a != b->anchor) {
        /* a new anchor, a new frame: the ring starts again */
        b->ring.n = 0;
        for (int s = 0; s < LH_MAX_STATIONS; s++)
            t->station[s].bundle_target = 0;
    }
    b->anchor = a;
    if (pose->ticks - b->last_offer_ticks >= OFFER_GAP_TICKS) {
        b->last_offer_ticks = pose->ticks;
        lh_bundle_window w;
        if (make_window(t, pose, used, &w) && lh_bundle_ring_offer(&b->ring, &w))
            b->changed = 1;
    }
    uint32_t cal = 0;
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        cal |= (uint32_t)(t->station[s].cal_in_use != 0) << s;
    if (cal != b->cal_in_use)
        for (int s = 0; s < LH_MAX_STATIONS; s++)
            t->station[s].bundle_target = 0; /* solved under the old terms */
    /* a converged solve of the same windows and terms would say the same */
    int stale = b->changed || cal != b->cal_in_use || !b->stats.last.converged;
    if (stale && b->ring.n >= LH_BUNDLE_MIN_WINDOWS &&
        pose->ticks - b->last_solve_ticks >= (b->stats.solves < EARLY_SOLVES ? EARLY_GAP_TICKS : SOLVE_GAP_TICKS)) {
        b->last_solve_ticks = pose->ticks;
        solve(t, cal);
    }
}
