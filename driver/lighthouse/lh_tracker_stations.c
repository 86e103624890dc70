/* lh_tracker_stations: where the tracker's base stations come from: the boot
 * means, late placement from tracked poses, and the switch to OOTX terms
 * (contract in lh_tracker.h). */
#include <math.h>
#include <string.h>

#include "lighthouse/lh_tracker_internal.h"

/* Late placement only while the headset is nearly still: the station's
 * single-station solve ignores motion. */
#define LATE_MAX_M_S 0.05
#define LATE_MAX_RAD_S 0.1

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

/* Solves station_from_head from hits of station s alone (in its frame). */
static int solve_in_station(const lh_tracker *t, int s, const lh_hit *hits, int n, lh_pose *station_from_head)
{
    lh_scene sc;
    memset(&sc, 0, sizeof sc);
    sc.gen = t->gen;
    sc.model = &t->model;
    sc.st[s].known = 1;
    sc.st[s].world_from_station = lh_pose_identity();
    if (t->station[s].cal_in_use)
        memcpy(sc.st[s].cal, t->station[s].info.axis, sizeof sc.st[s].cal);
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
    if (n < 11 || solve_in_station(t, s, v, n, &sfh) != 0)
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
    double sp = sqrt(t->vel[0] * t->vel[0] + t->vel[1] * t->vel[1] + t->vel[2] * t->vel[2]);
    double sw = sqrt(t->vel[3] * t->vel[3] + t->vel[4] * t->vel[4] + t->vel[5] * t->vel[5]);
    if (sp > LATE_MAX_M_S || sw > LATE_MAX_RAD_S)
        return;
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        lh_tracker_station *st = &t->station[s];
        if (st->calibrated || !st->hits)
            continue;
        int count = 0;
        for (int i = 0; i < t->win_n; i++)
            count += t->win[i].station == s;
        lh_pose sfh;
        if (count < 11 || solve_in_station(t, s, t->win, t->win_n, &sfh) != 0)
            continue;
        lh_pose hfs = lh_pose_inverse(&sfh);
        lh_pose est = lh_pose_compose(&pose->world_from_head, &hfs);
        if (st->late_n == 0) {
            memset(st->late_p, 0, sizeof st->late_p);
            st->late_q_sum = (quat){0, 0, 0, 0};
        }
        quat q = est.q;
        quat ref = st->late_n ? st->late_q_sum : q;
        if (q.w * ref.w + q.x * ref.x + q.y * ref.y + q.z * ref.z < 0)
            q = (quat){-q.w, -q.x, -q.y, -q.z};
        st->late_q_sum = (quat){st->late_q_sum.w + q.w, st->late_q_sum.x + q.x, st->late_q_sum.y + q.y,
                                st->late_q_sum.z + q.z};
        for (int k = 0; k < 3; k++)
            st->late_p[k] += est.p[k];
        if (++st->late_n < LH_TRACKER_LATE_SOLVES)
            continue;
        st->world_from_station.q = quat_normalize(st->late_q_sum);
        for (int k = 0; k < 3; k++)
            st->world_from_station.p[k] = st->late_p[k] / st->late_n;
        st->calibrated = 1;
        st->late_n = 0;
    }
}

void lh_tracker_set_station_info(lh_tracker *t, int s, const lh_station_info *info)
{
    if (s < 0 || s >= LH_MAX_STATIONS || !info)
        return;
    lh_tracker_station *st = &t->station[s];
    int same = st->info.have_ootx && !memcmp(&st->info.axis, &info->axis, sizeof info->axis);
    st->info = *info;
    if (t->cfg.nominal || !info->have_ootx || (same && st->cal_in_use))
        return;
    /* The pose just before and just after the switch, from the same hits:
     * how far the switch moves the headset in the world. */
    lh_tracker_pose before, after;
    int had = t->world && st->calibrated && lh_tracker_solve_window(t, &before, NULL) == 0;
    st->cal_in_use = 1;
    t->stats.cal_switches++;
    if (!st->calibrated)
        return;
    if (st->from_boot) {
        if (lh_tracker_place_from_boot(t, s) != 0)
            st->calibrated = 0; /* placed again from tracked poses */
    } else {
        st->calibrated = 0;
        st->late_n = 0;
    }
    if (had && lh_tracker_solve_window(t, &after, NULL) == 0) {
        double d2 = 0;
        for (int k = 0; k < 3; k++)
            d2 += pow(after.world_from_head.p[k] - before.world_from_head.p[k], 2);
        if (sqrt(d2) > t->stats.switch_jump_m)
            t->stats.switch_jump_m = sqrt(d2);
    }
}
