/* lh_tracker_level: the world's up and its re-levelling (contract in
 * lh_tracker_level.h). */
#include "lighthouse/lh_tracker_level.h"

#include <math.h>
#include <string.h>

#include "lighthouse/lh_tracker_internal.h"

#define DEG (M_PI / 180)
#define REST_GYRO_RAD_S 0.05
#define REST_ACC_DEV_M_S2 0.5
#define REST_G_DEV_M_S2 0.3
#define REST_G_M_S2 9.80665
#define REST_MIN_SAMPLES 20 /* before the steadiness test has a mean */
/* A rest's up is turned into the world by the newest pose: only when that
 * pose is this recent and the tracker sees no motion. */
#define REST_POSE_MAX_AGE_TICKS ((uint64_t)(0.1 * LH_TICKS_PER_S))

static double source_sigma(lh_up_source s, int n)
{
    switch (s) {
    case LH_UP_REST:
    case LH_UP_MOTION:
        return 0.3 * DEG;
    case LH_UP_OOTX:
        return 2.0 * DEG / sqrt(n > 0 ? n : 1);
    case LH_UP_TILT:
        return 3.0 * DEG;
    default:
        return 90.0 * DEG;
    }
}

static double norm3(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

uint32_t lh_level_rest_push(lh_level_rest *r, const double w[3], const double a[3], double mean[3])
{
    int still = norm3(w) < REST_GYRO_RAD_S && isfinite(a[0] + a[1] + a[2]);
    if (still && r->n >= REST_MIN_SAMPLES) {
        double d[3];
        for (int k = 0; k < 3; k++)
            d[k] = a[k] - r->sum[k] / r->n;
        still = norm3(d) < REST_ACC_DEV_M_S2;
    }
    if (!still) {
        memset(r, 0, sizeof *r);
        return 0;
    }
    for (int k = 0; k < 3; k++)
        r->sum[k] += a[k];
    r->n++;
    for (int k = 0; k < 3; k++)
        mean[k] = r->sum[k] / r->n;
    /* a slow steady push is not a rest: its mean is not g */
    return fabs(norm3(mean) - REST_G_M_S2) < REST_G_DEV_M_S2 ? r->n : 0;
}

void lh_level_fit_imu(lh_level_fit *f, uint64_t ticks, const double fw[3])
{
    if (!f->n) {
        memset(f, 0, sizeof *f);
        f->t0_ticks = ticks;
    } else {
        double dt = (double)(int64_t)(ticks - f->ticks) / LH_TICKS_PER_S;
        for (int k = 0; k < 3; k++) { /* exact for a force constant over dt */
            f->s[k] += f->v[k] * dt + 0.5 * fw[k] * dt * dt;
            f->v[k] += fw[k] * dt;
        }
    }
    f->n++;
    f->ticks = ticks;
    int at = (f->ring_head + f->ring_n) % LH_LEVEL_FIT_RING;
    if (f->ring_n == LH_LEVEL_FIT_RING)
        f->ring_head = (f->ring_head + 1) % LH_LEVEL_FIT_RING;
    else
        f->ring_n++;
    f->ring_ticks[at] = ticks;
    memcpy(f->ring_v[at], f->v, sizeof f->v);
    memcpy(f->ring_s[at], f->s, sizeof f->s);
}

int lh_level_fit_light(lh_level_fit *f, uint64_t ticks, const double p[3])
{
    if (!f->ring_n || ticks < f->ring_ticks[f->ring_head] || !isfinite(p[0] + p[1] + p[2]))
        return 0;
    int j = f->ring_n - 1; /* the newest sample at or before ticks */
    while (j > 0 && f->ring_ticks[(f->ring_head + j) % LH_LEVEL_FIT_RING] > ticks)
        j--;
    int at = (f->ring_head + j) % LH_LEVEL_FIT_RING;
    double dt = (double)(int64_t)(ticks - f->ring_ticks[at]) / LH_TICKS_PER_S;
    double tau = (double)(int64_t)(ticks - f->t0_ticks) / LH_TICKS_PER_S;
    double b[3] = {1.0, tau, -0.5 * tau * tau};
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++)
            f->nn[r][c] += b[r] * b[c];
        for (int k = 0; k < 3; k++)
            f->rhs[k][r] += b[r] * (p[k] - (f->ring_s[at][k] + f->ring_v[at][k] * dt));
    }
    f->poses++;
    return 1;
}

double lh_level_fit_seconds(const lh_level_fit *f)
{
    return f->n ? (double)(f->ticks - f->t0_ticks) / LH_TICKS_PER_S : 0.0;
}

int lh_level_fit_up(const lh_level_fit *f, double up[3])
{
    if (f->poses < 20)
        return 0;
    /* the third coefficient, g up, by Cramer's rule on the shared matrix */
    const double(*a)[3] = f->nn;
    double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                 a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    if (!(fabs(det) > 0))
        return 0;
    double g[3];
    for (int k = 0; k < 3; k++) {
        const double *y = f->rhs[k];
        g[k] = (a[0][0] * (a[1][1] * y[2] - y[1] * a[2][1]) - a[0][1] * (a[1][0] * y[2] - y[1] * a[2][0]) +
                y[0] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])) /
               det;
    }
    double n = norm3(g);
    if (!(fabs(n - REST_G_M_S2) < 1.0))
        return 0;
    for (int k = 0; k < 3; k++)
        up[k] = g[k] / n;
    return 1;
}

void lh_tracker_level_up(lh_tracker *t, uint64_t ticks, const double acc[3], lh_up_source src)
{
    if (!isfinite(acc[0] + acc[1] + acc[2]) || !(norm3(acc) > 1.0))
        return;
    if (!t->world) {
        lh_tracker_set_gravity(t, acc);
        t->level.start_source = src;
        return;
    }
    if (src != LH_UP_REST)
        return;
    memcpy(t->level.rest_up_model, acc, sizeof t->level.rest_up_model);
    t->level.rest_ticks = ticks;
    t->level.have_rest = 1;
}

void lh_tracker_level_world_up(lh_tracker *t, const double up[3], double window_s)
{
    double n = norm3(up);
    if (!t->world || !(n > 0) || !isfinite(n) || !(window_s > 0))
        return;
    for (int k = 0; k < 3; k++)
        t->level.motion_up[k] = up[k] / n;
    t->level.motion_sigma_rad = source_sigma(LH_UP_MOTION, 1) * fmax(1.0, LH_LEVEL_MOTION_S / window_s);
    t->level.have_motion = 1;
}

int lh_tracker_level_ootx_up(const lh_tracker *t, double up[3])
{
    double sum[3] = {0, 0, 0};
    int n = 0;
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        const lh_tracker_station *st = &t->station[s];
        double g[3] = {st->info.gravity[0], st->info.gravity[1], st->info.gravity[2]}, w[3];
        double gn = norm3(g);
        if (!st->calibrated || !st->info.have_ootx || !(gn > 0.5))
            continue;
        quat_rotate(st->world_from_station.q, g, w);
        for (int k = 0; k < 3; k++)
            sum[k] += w[k] / gn;
        n++;
    }
    double sn = norm3(sum);
    if (!n || !(sn > 0))
        return 0;
    for (int k = 0; k < 3; k++)
        up[k] = sum[k] / sn;
    return n;
}

/* The newest rest's up in the world: 1 when the newest pose is at its time
 * and the tracker sees the headset still. */
static int rest_up_world(const lh_tracker *t, double up[3])
{
    if (!t->level.have_rest || !t->hist_n)
        return 0;
    const lh_tracker_pose *p = &t->hist[t->hist_n - 1];
    uint64_t d = p->ticks > t->level.rest_ticks ? p->ticks - t->level.rest_ticks : t->level.rest_ticks - p->ticks;
    if (d > REST_POSE_MAX_AGE_TICKS || norm3(t->vel) > 0 || norm3(t->vel + 3) > 0)
        return 0;
    quat_rotate(p->world_from_head.q, t->level.rest_up_model, up);
    double n = norm3(up);
    for (int k = 0; k < 3; k++)
        up[k] /= n;
    return 1;
}

static void turn_pose(const lh_pose *T, lh_pose *p) { *p = lh_pose_compose(T, p); }

/* Everything the tracker keeps in world coordinates, through T. */
static void rebase(lh_tracker *t, const lh_pose *T)
{
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        lh_tracker_station *st = &t->station[s];
        if (st->calibrated)
            turn_pose(T, &st->world_from_station);
        if (st->ref_n > 0 || st->bundle_target)
            turn_pose(T, &st->ref_target); /* the refinement's smoothed target */
    }
    turn_pose(T, &t->world_from_head0);
    for (int i = 0; i < t->hist_n; i++)
        turn_pose(T, &t->hist[i].world_from_head);
    double v[3];
    quat_rotate(T->q, t->vel, v);
    memcpy(t->vel, v, sizeof v);
    quat_rotate(T->q, t->vel + 3, v);
    memcpy(t->vel + 3, v, sizeof v);
    quat_rotate(T->q, t->vel_trans, v);
    memcpy(t->vel_trans, v, sizeof v);
}

int lh_tracker_level_update(lh_tracker *t, lh_pose *new_from_old)
{
    lh_tracker_level *L = &t->level;
    if (!t->world)
        return 0;
    if (!L->made) { /* the world was just made, levelled from the start's up */
        L->made = 1;
        L->source = t->have_gravity ? (L->start_source != LH_UP_NONE ? L->start_source : LH_UP_TILT) : LH_UP_NONE;
        L->sigma_rad = source_sigma(L->source, 1);
    }
    double up[3], best_sigma = L->sigma_rad;
    lh_up_source best = LH_UP_NONE;
    double o[3];
    int n = lh_tracker_level_ootx_up(t, o);
    if (n && source_sigma(LH_UP_OOTX, n) < best_sigma) {
        best = LH_UP_OOTX;
        best_sigma = source_sigma(LH_UP_OOTX, n);
        memcpy(up, o, sizeof up);
    }
    double r[3];
    if (rest_up_world(t, r) && source_sigma(LH_UP_REST, 1) < best_sigma) {
        best = LH_UP_REST;
        best_sigma = source_sigma(LH_UP_REST, 1);
        memcpy(up, r, sizeof up);
    }
    if (L->have_motion && L->motion_sigma_rad < best_sigma) {
        best = LH_UP_MOTION;
        best_sigma = L->motion_sigma_rad;
        memcpy(up, L->motion_up, sizeof up);
    }
    L->have_motion = 0; /* weighed once: the next window brings the next */
    if (best == LH_UP_NONE)
        return 0;
    double angle = acos(fmin(1.0, fmax(-1.0, up[1])));
    if (angle <= LH_LEVEL_MIN_RAD || best_sigma > LH_LEVEL_BETTER * L->sigma_rad) {
        if (angle <= LH_LEVEL_MIN_RAD) { /* agrees: the world is that good */
            L->sigma_rad = best_sigma;
            L->source = best;
        }
        return 0;
    }
    const double y[3] = {0, 1, 0};
    lh_pose T = {quat_from_to(up, y), {0, 0, 0}};
    if (t->hist_n) { /* about the newest position: p' = R (p - c) + c */
        const double *c = t->hist[t->hist_n - 1].world_from_head.p;
        double rc[3];
        quat_rotate(T.q, c, rc);
        for (int k = 0; k < 3; k++)
            T.p[k] = c[k] - rc[k];
    }
    rebase(t, &T);
    L->source = best;
    L->sigma_rad = best_sigma;
    L->changes++;
    L->new_from_old = T;
    L->last_angle_rad = angle;
    if (new_from_old)
        *new_from_old = T;
    return 1;
}
