/* lh_tracker: hits in, poses out (contract in lh_tracker.h); the stations'
 * placement is in lh_tracker_stations.c. */
#include <math.h>
#include <string.h>

#include "lighthouse/lh_tracker_internal.h"

#define SOLVE_GAP_TICKS (LH_TRACKER_SLOT_TICKS / 2)
#define GUESS_MAX_AGE_TICKS ((uint64_t)(0.1 * LH_TICKS_PER_S))
/* Velocity from the pose two windows before: over a shorter baseline the
 * compensation feeds its own noise back (a velocity error moves the pose,
 * which moves the next velocity: the loop gain is about window / (2
 * baseline)). Below the dead band the headset is taken as still, since on
 * a still headset the difference is noise and would move every hit. */
#define VEL_BASE_WINDOWS 2
#define VEL_DEAD_M_S 0.03
#define VEL_DEAD_RAD_S 0.2
/* The pivot: learned only from turns faster than PIVOT_MIN (slower, the
 * differenced velocity is mostly translation and noise), kept when under
 * PIVOT_MAX from the origin (a neck's lever is about 0.15 m), each new
 * estimate weighed by PIVOT_GAIN (it sees only the lever across its turn's
 * axis). */
#define PIVOT_MIN_RAD_S 1.5
#define PIVOT_MAX_M 0.5
#define PIVOT_GAIN 0.1
/* The IMU's rate: taken when no older than this; its noise and residual
 * bias are far under a differenced pose's, so its dead band is lower. */
#define RATE_MAX_AGE_TICKS ((uint64_t)(0.05 * LH_TICKS_PER_S))
#define RATE_DEAD_RAD_S 0.05
#define RATE_GAP_TICKS ((uint64_t)(0.01 * LH_TICKS_PER_S))

/* The given velocity (lh_tracker_set_velocity) is taken only below this
 * rate: in a fast turn the filter's velocity is off by the turn (its
 * accelerometer sits off the origin, and past the gyro's range the IMU
 * path is wrong), and the differenced velocity with the pivot's turn
 * (above) serves better there. */
#define GIVEN_MAX_RAD_S PIVOT_MIN_RAD_S
/* and not until this long after such a turn: the filter's velocity takes
 * the light's corrections that long to settle. */
#define GIVEN_HOLD_TICKS ((uint64_t)(0.2 * LH_TICKS_PER_S))

static void vec3_cross(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

void lh_tracker_init(lh_tracker *t, const lh_tracker_config *cfg, const lh_sensor_model *model)
{
    memset(t, 0, sizeof *t);
    if (cfg)
        t->cfg = *cfg;
    if (!(t->cfg.boot_s > 0))
        t->cfg.boot_s = 0.3;
    if (!(t->cfg.refine_s > 0))
        t->cfg.refine_s = 2.0;
    if (!(t->cfg.window_s > 0))
        t->cfg.window_s = 4 * LH_TRACKER_SLOT_TICKS / LH_TICKS_PER_S;
    t->gen = t->cfg.gen;
    t->boot_min_n = LH_TRACKER_BOOT_MIN_N;
    t->world_from_head0 = lh_pose_identity();
    t->anchor = -1;
    lh_tracker_set_model(t, model);
}

void lh_tracker_set_model(lh_tracker *t, const lh_sensor_model *model)
{
    if (model && model->count > 0 && model->count <= LH_MAX_SENSORS)
        t->model = *model;
}

void lh_tracker_set_gravity(lh_tracker *t, const double acc_head[3])
{
    double n2 = acc_head[0] * acc_head[0] + acc_head[1] * acc_head[1] + acc_head[2] * acc_head[2];
    if (t->world || !(n2 > 1.0) || !isfinite(n2))
        return;
    memcpy(t->gravity_head, acc_head, sizeof t->gravity_head);
    t->have_gravity = 1;
}

void lh_tracker_set_rate(lh_tracker *t, uint64_t ticks, const double rate_model[3])
{
    if (!isfinite(rate_model[0]) || !isfinite(rate_model[1]) || !isfinite(rate_model[2]))
        return;
    memcpy(t->rate, rate_model, sizeof t->rate);
    t->rate_ticks = ticks ? ticks : 1;
    const double *w = rate_model;
    if (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] > GIVEN_MAX_RAD_S * GIVEN_MAX_RAD_S)
        t->fast_ticks = t->rate_ticks;
    if (t->rates_n && (int64_t)(ticks - t->rates_ticks[(t->rates_head + t->rates_n - 1) % LH_TRACKER_RATES]) <= 0)
        t->rates_n = 0; /* out of order: start again */
    int at = (t->rates_head + t->rates_n) % LH_TRACKER_RATES;
    if (t->rates_n == LH_TRACKER_RATES)
        t->rates_head = (t->rates_head + 1) % LH_TRACKER_RATES;
    else
        t->rates_n++;
    memcpy(t->rates[at], rate_model, sizeof t->rates[at]);
    t->rates_ticks[at] = ticks;
}

void lh_tracker_set_velocity(lh_tracker *t, uint64_t ticks, const double v_world[3])
{
    if (!isfinite(v_world[0]) || !isfinite(v_world[1]) || !isfinite(v_world[2]))
        return;
    memcpy(t->vel_given, v_world, sizeof t->vel_given);
    t->vel_given_ticks = ticks ? ticks : 1;
}

/* The given velocity when recent at ticks (as the rate: the light comes a
 * slot or two after the IMU's samples) and no rate over GIVEN_MAX_RAD_S
 * came within GIVEN_HOLD before; NULL: use the differenced one. */
static const double *velocity_at(const lh_tracker *t, uint64_t ticks)
{
    int64_t d = (int64_t)(ticks - t->vel_given_ticks);
    if (!t->vel_given_ticks || d >= (int64_t)RATE_MAX_AGE_TICKS || d <= -(int64_t)RATE_MAX_AGE_TICKS)
        return NULL;
    if (t->fast_ticks && (int64_t)(ticks - t->fast_ticks) < (int64_t)GIVEN_HOLD_TICKS)
        return NULL;
    return t->vel_given;
}

/* Each window hit's turn from ref to its time (head frame), from the kept
 * rates integrated between them; 0 when they do not cover the window (a
 * rate gap over RATE_GAP_TICKS, or none before the oldest hit). */
static int window_turns(const lh_tracker *t, uint64_t ref, quat *turn)
{
    int n = t->rates_n;
    if (n < 2 || !t->win_n)
        return 0;
#define RATE_AT(i) ((t->rates_head + (i)) % LH_TRACKER_RATES)
    uint64_t first = t->rates_ticks[RATE_AT(0)], last = t->rates_ticks[RATE_AT(n - 1)];
    if (first > t->win[0].ticks || (int64_t)(ref - last) > (int64_t)RATE_GAP_TICKS)
        return 0;
    /* cum[j]: the turn from sample 0 to sample j (each rate held to the next) */
    quat cum[LH_TRACKER_RATES];
    cum[0] = quat_identity();
    for (int j = 1; j < n; j++) {
        uint64_t d = t->rates_ticks[RATE_AT(j)] - t->rates_ticks[RATE_AT(j - 1)];
        if (d > RATE_GAP_TICKS)
            return 0;
        const double *w = t->rates[RATE_AT(j - 1)];
        double dt = (double)d / LH_TICKS_PER_S, rv[3] = {w[0] * dt, w[1] * dt, w[2] * dt};
        cum[j] = quat_mul(cum[j - 1], quat_exp(rv));
    }
    quat at_ref = quat_identity();
    for (int i = -1, j = 0; i < t->win_n; i++) {
        uint64_t tk = i < 0 ? ref : t->win[i].ticks;
        if (i == 0)
            j = 0;
        while (j + 1 < n && t->rates_ticks[RATE_AT(j + 1)] <= tk)
            j++;
        const double *w = t->rates[RATE_AT(j)];
        double dt = (double)(int64_t)(tk - t->rates_ticks[RATE_AT(j)]) / LH_TICKS_PER_S;
        double rv[3] = {w[0] * dt, w[1] * dt, w[2] * dt};
        quat c = quat_mul(cum[j], quat_exp(rv));
        if (i < 0)
            at_ref = quat_conj(c);
        else
            turn[i] = quat_normalize(quat_mul(at_ref, c));
    }
#undef RATE_AT
    return 1;
}

int lh_tracker_light_rate(const lh_tracker *t, uint64_t ticks, double rate_model[3])
{
    if (t->hist_n < 2)
        return 0;
    const lh_tracker_pose *p = &t->hist[t->hist_n - 1], *old = NULL;
    uint64_t base = (uint64_t)(t->cfg.window_s * LH_TICKS_PER_S);
    for (int i = t->hist_n - 2; i >= 0 && !old; i--)
        if (p->ticks - t->hist[i].ticks >= base)
            old = &t->hist[i];
    if (!old || p->ticks - old->ticks > 3 * base || (int64_t)(ticks - p->ticks) > (int64_t)GUESS_MAX_AGE_TICKS)
        return 0;
    double dt = (double)(p->ticks - old->ticks) / LH_TICKS_PER_S, rv[3];
    /* body rate: q_old^-1 q_new over the baseline */
    quat_log(quat_mul(quat_conj(old->world_from_head.q), p->world_from_head.q), rv);
    for (int k = 0; k < 3; k++)
        rate_model[k] = rv[k] / dt;
    return 1;
}

/* The light comes a slot or two after the IMU's samples of its time:
 * "recent" either way. */
static int rate_recent(const lh_tracker *t, uint64_t ticks)
{
    int64_t d = (int64_t)(ticks - t->rate_ticks);
    return t->rate_ticks && d < (int64_t)RATE_MAX_AGE_TICKS && d > -(int64_t)RATE_MAX_AGE_TICKS;
}

/* The IMU's rate in the world (through the guess's orientation) when a
 * recent one is known and above the dead band; 0 and vel untouched else. */
static int imu_rate_world(const lh_tracker *t, const lh_pose *g, double w[3])
{
    if (!rate_recent(t, t->newest_ticks))
        return 0;
    quat_rotate(g->q, t->rate, w);
    if (!(w[0] * w[0] + w[1] * w[1] + w[2] * w[2] > RATE_DEAD_RAD_S * RATE_DEAD_RAD_S))
        w[0] = w[1] = w[2] = 0.0;
    return 1;
}

void lh_tracker_scene(const lh_tracker *t, lh_scene *sc)
{
    memset(sc, 0, sizeof *sc);
    sc->gen = t->gen;
    sc->model = &t->model;
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        const lh_tracker_station *st = &t->station[s];
        sc->st[s].known = st->calibrated && !st->probation;
        sc->st[s].world_from_station = st->world_from_station;
        memcpy(sc->st[s].cal, lh_tracker_station_cal(st), sizeof sc->st[s].cal);
    }
}

static int hit_ok(const lh_tracker *t, const lh_hit *h)
{
    return h->station < LH_MAX_STATIONS && h->axis <= 1 && h->sensor < t->model.count &&
           isfinite(h->angle_rad) && fabs(h->angle_rad) < M_PI_2 && (h->gen == LH_GEN1 || h->gen == LH_GEN2);
}

static void window_add(lh_tracker *t, const lh_hit *h)
{
    if (t->win_n == LH_TRACKER_WINDOW_HITS) {
        memmove(t->win, t->win + 1, (size_t)(t->win_n - 1) * sizeof *t->win);
        memmove(t->win_counted, t->win_counted + 1, (size_t)(t->win_n - 1));
        t->win_n--;
    }
    t->win[t->win_n] = *h;
    t->win_counted[t->win_n] = 0;
    t->win_n++;
}

static void window_trim(lh_tracker *t)
{
    uint64_t span = (uint64_t)(t->cfg.window_s * LH_TICKS_PER_S);
    int drop = 0;
    while (drop < t->win_n && t->newest_ticks - t->win[drop].ticks > span)
        drop++;
    if (!drop)
        return;
    memmove(t->win, t->win + drop, (size_t)(t->win_n - drop) * sizeof *t->win);
    memmove(t->win_counted, t->win_counted + drop, (size_t)(t->win_n - drop));
    t->win_n -= drop;
}

/* The last pose moved to ticks by the velocity: the solve's start. */
static int guess_at(const lh_tracker *t, uint64_t ticks, lh_pose *g)
{
    if (!t->hist_n)
        return 0;
    const lh_tracker_pose *last = &t->hist[t->hist_n - 1];
    if (ticks - last->ticks > GUESS_MAX_AGE_TICKS)
        return 0;
    double dt = (double)(int64_t)(ticks - last->ticks) / LH_TICKS_PER_S;
    double w[3] = {t->vel[3], t->vel[4], t->vel[5]};
    if (rate_recent(t, ticks))
        quat_rotate(last->world_from_head.q, t->rate, w);
    double rv[3] = {w[0] * dt, w[1] * dt, w[2] * dt};
    const double *v = velocity_at(t, ticks);
    *g = last->world_from_head;
    for (int k = 0; k < 3; k++)
        g->p[k] += (v ? v[k] : t->vel[k]) * dt;
    g->q = quat_normalize(quat_mul(quat_exp(rv), g->q));
    return 1;
}

int lh_tracker_solve_window(lh_tracker *t, int only, lh_tracker_pose *out, uint8_t *used)
{
    return lh_tracker_solve_window_why(t, only, out, used, NULL);
}

int lh_tracker_solve_window_why(lh_tracker *t, int only, lh_tracker_pose *out, uint8_t *used, uint8_t *verdict)
{
    lh_scene sc;
    lh_tracker_scene(t, &sc);
    for (int s = 0; only >= 0 && s < LH_MAX_STATIONS; s++)
        sc.st[s].known = s == only && t->station[s].calibrated;
    lh_pose g;
    int have_guess = guess_at(t, t->newest_ticks, &g);
    double motion[6];
    memcpy(motion, t->vel, sizeof motion);
    if (have_guess)
        imu_rate_world(t, &g, motion + 3);
    quat turns[LH_TRACKER_WINDOW_HITS];
    int turns_ok = have_guess && rate_recent(t, t->newest_ticks) && window_turns(t, t->newest_ticks, turns);
    const double *given = velocity_at(t, t->newest_ticks);
    if (given)
        memcpy(motion, given, 3 * sizeof *motion);
    double lever[3];
    int pivot = have_guess && t->have_lever && (motion[0] != 0 || motion[3] != 0 || motion[4] != 0 || motion[5] != 0);
    if (pivot) {
        /* the origin turns about the pivot at the IMU's rate now: the
         * translation is the origin's velocity less the turn's part */
        quat_rotate(g.q, t->lever_body, lever);
        if (given) {
            double wr[3];
            vec3_cross(motion + 3, lever, wr);
            for (int k = 0; k < 3; k++)
                motion[k] = given[k] - wr[k];
        } else {
            memcpy(motion, t->vel_trans, 3 * sizeof *motion);
        }
    }
    int moving = motion[0] != 0 || motion[1] != 0 || motion[2] != 0 || motion[3] != 0 || motion[4] != 0 ||
                 motion[5] != 0;
    /* The Huber knee at a few times the residual the model reaches here
     * (LH2's is several times LH1's): below it the loss is quadratic and LM
     * converges in a few steps; a reflection (0.02 rad and more) still
     * weighs little and is gated. */
    double knee = t->hist_n ? 3.0 * t->hist[t->hist_n - 1].residual_rad : 0.0;
    lh_solve_opts o = {.solver = t->cfg.solver,
                       .huber_rad = knee > 2e-4 ? knee : 2e-4,
                       .max_iter = have_guess ? 8 : 0, /* from the last pose: a few steps reach the noise */
                       .max_residual_rad = LH_TRACKER_MAX_RESIDUAL_RAD,
                       .motion = have_guess && moving && !t->cfg.no_motion ? motion : NULL,
                       .lever = pivot ? lever : NULL,
                       .turn_body = turns_ok ? turns : NULL,
                       .ref_ticks = t->newest_ticks,
                       .verdict = verdict};
    lh_solution sol;
    t->stats.solves++;
    int rc = lh_solve(&sc, t->win, t->win_n, have_guess ? &g : NULL, &o, &sol, used);
    t->stats.iterations += (uint64_t)sol.iterations;
    t->stats.hits_solved += (uint64_t)t->win_n;
    if (rc != 0 || !sol.ok) {
        t->stats.solves_failed++;
        return -1;
    }
    memset(out, 0, sizeof *out);
    out->ticks = t->newest_ticks;
    out->world_from_head = sol.world_from_head;
    out->residual_rad = sol.residual_rad;
    out->used = sol.used;
    out->rejected = sol.rejected;
    out->stations = sol.stations;
    int calibrated = 1;
    for (int i = 0; i < t->win_n; i++)
        if (sc.st[t->win[i].station].known && !t->station[t->win[i].station].cal_in_use)
            calibrated = 0;
    out->flags = (calibrated ? LH_POSE_CALIBRATED : 0) | (t->refining ? LH_POSE_REFINING : 0) |
                 (have_guess ? 0 : LH_POSE_COLD);
    return 0;
}

/* The velocity between two stored poses a baseline apart (from the newest
 * one at least base older than p); 0 when none is. */
static int diff_velocity(const lh_tracker *t, const lh_tracker_pose *p, uint64_t base, double v[6],
                         const lh_tracker_pose **from)
{
    const lh_tracker_pose *old = NULL;
    for (int i = t->hist_n - 1; i >= 0; i--)
        if (t->hist[i].ticks < p->ticks && p->ticks - t->hist[i].ticks >= base) {
            old = &t->hist[i];
            break;
        }
    if (!old || p->ticks - old->ticks > 2 * base)
        return 0;
    double dt = (double)(p->ticks - old->ticks) / LH_TICKS_PER_S, rv[3];
    for (int k = 0; k < 3; k++)
        v[k] = (p->world_from_head.p[k] - old->world_from_head.p[k]) / dt;
    quat_log(quat_mul(p->world_from_head.q, quat_conj(old->world_from_head.q)), rv);
    for (int k = 0; k < 3; k++)
        v[3 + k] = rv[k] / dt;
    *from = old;
    return 1;
}

static void update_velocity(lh_tracker *t, const lh_tracker_pose *p)
{
    uint64_t base = (uint64_t)(VEL_BASE_WINDOWS * t->cfg.window_s * LH_TICKS_PER_S);
    const lh_tracker_pose *old;
    double v[6];
    memset(t->vel, 0, sizeof t->vel);
    memset(t->vel_trans, 0, sizeof t->vel_trans);
    if (!diff_velocity(t, p, base, v, &old))
        return;
    double sp = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), sw = sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5]);
    if (!(sp > VEL_DEAD_M_S || sw > VEL_DEAD_RAD_S))
        return;
    memcpy(t->vel, v, sizeof v);
    /* the orientation half way along the baseline, where v and w are */
    double half[3];
    for (int k = 0; k < 3; k++)
        half[k] = -0.5 * v[3 + k] * (double)(p->ticks - old->ticks) / LH_TICKS_PER_S;
    quat qm = quat_mul(quat_exp(half), p->world_from_head.q);
    if (sw > PIVOT_MIN_RAD_S) {
        /* v = w x r + v_par: r, the origin from the pivot, across w */
        double r[3], wv[3], rb[3];
        vec3_cross(v + 3, v, wv);
        for (int k = 0; k < 3; k++)
            r[k] = -wv[k] / (sw * sw);
        quat_rotate(quat_conj(qm), r, rb);
        if (sqrt(rb[0] * rb[0] + rb[1] * rb[1] + rb[2] * rb[2]) < PIVOT_MAX_M) {
            for (int k = 0; k < 3; k++)
                t->lever_body[k] = t->have_lever ? t->lever_body[k] + PIVOT_GAIN * (rb[k] - t->lever_body[k]) : rb[k];
            t->have_lever = 1;
        }
    }
    if (t->have_lever) {
        double r[3], wr[3];
        quat_rotate(qm, t->lever_body, r);
        vec3_cross(v + 3, r, wr);
        for (int k = 0; k < 3; k++)
            t->vel_trans[k] = v[k] - wr[k];
    }
}

static void history_add(lh_tracker *t, const lh_tracker_pose *p)
{
    update_velocity(t, p);
    if (t->hist_n == LH_TRACKER_HISTORY) {
        memmove(t->hist, t->hist + 1, (LH_TRACKER_HISTORY - 1) * sizeof *t->hist);
        t->hist_n--;
    }
    t->hist[t->hist_n++] = *p;
}

int lh_tracker_push(lh_tracker *t, const lh_hit *hits, int n, lh_tracker_pose *out, int cap)
{
    int off = 0, on = 0, fresh = 0;
    for (int i = 0; i < n; i++) {
        const lh_hit *h = &hits[i];
        if (t->gen == 0 && (h->gen == LH_GEN1 || h->gen == LH_GEN2))
            t->gen = h->gen;
        if (!hit_ok(t, h) || h->gen != t->gen) {
            t->stats.hits_bad++;
            continue;
        }
        t->stats.hits_in++;
        if (!t->stats.have_first_hit) {
            t->stats.have_first_hit = 1;
            t->stats.first_hit_ticks = h->ticks;
            t->boot_t0 = h->ticks;
        }
        if (!t->world && t->newest_ticks &&
            (int64_t)(h->ticks - t->newest_ticks) > (int64_t)(LH_TRACKER_BOOT_GAP_S * LH_TICKS_PER_S)) {
            /* light long before this hit (a stale report's): the boot starts here */
            lh_tracker_boot_reset(t);
            t->boot_t0 = t->stats.first_hit_ticks = h->ticks;
            t->stats.boot_restarts++;
        }
        if (h->ticks > t->newest_ticks)
            t->newest_ticks = h->ticks;
        t->station[h->station].hits++;
        if (!t->world || t->refining) {
            if (lh_tracker_boot_add(t, h))
                off++;
            else
                on++;
        }
        window_add(t, h);
        fresh++;
    }
    if (!fresh)
        return 0;
    window_trim(t);
    /* Most of a push's hits off their means: the headset moved. */
    if (off >= 4 && off > on) {
        if (!t->world) {
            lh_tracker_boot_reset(t);
            t->boot_t0 = t->newest_ticks;
            t->stats.boot_restarts++;
        } else {
            t->refining = 0;
        }
    }
    uint64_t now = t->newest_ticks;
    if (!t->world && now - t->stats.first_hit_ticks >= (uint64_t)(LH_TRACKER_BOOT_FALLBACK_S * LH_TICKS_PER_S) &&
        now - t->boot_t0 < (uint64_t)(t->cfg.boot_s * LH_TICKS_PER_S)) {
        /* never still long enough: the window's hits are the means */
        lh_tracker_boot_reset(t);
        for (int i = 0; i < t->win_n; i++)
            lh_tracker_boot_add(t, &t->win[i]);
        t->boot_min_n = 1;
        t->boot_t0 = 0;
    }
    if (!t->world && now - t->boot_t0 >= (uint64_t)(t->cfg.boot_s * LH_TICKS_PER_S)) {
        for (int s = 0; s < LH_MAX_STATIONS; s++)
            if (lh_tracker_place_from_boot(t, s) == 0)
                t->world = t->refining = 1;
        t->refining = t->refining && t->boot_min_n > 1;
        t->last_refine_ticks = now;
    } else if (t->refining && t->stats.have_first_pose &&
               now - t->stats.first_pose_ticks >= (uint64_t)(t->cfg.refine_s * LH_TICKS_PER_S)) {
        t->refining = 0;
    } else if (t->refining && now - t->last_refine_ticks >= (uint64_t)(0.25 * LH_TICKS_PER_S)) {
        for (int s = 0; s < LH_MAX_STATIONS; s++)
            lh_tracker_place_from_boot(t, s);
        t->last_refine_ticks = now;
    }
    if (!t->world || (t->hist_n && now - t->last_solve_ticks < SOLVE_GAP_TICKS))
        return 0;
    t->last_solve_ticks = now;
    lh_tracker_pose p;
    uint8_t used[LH_TRACKER_WINDOW_HITS], why[LH_TRACKER_WINDOW_HITS];
    int rc = lh_tracker_solve_window_why(t, -1, &p, used, why);
    for (int i = 0; i < t->win_n; i++) {
        if (t->win_counted[i])
            continue;
        t->win_counted[i] = 1;
        if (rc == 0 && used[i]) {
            t->stats.hits_used++;
            continue;
        }
        t->stats.hits_rejected++;
        t->stats.hits_facing += why[i] == LH_HIT_FACING;
        t->stats.hits_gated += why[i] == LH_HIT_GATED;
    }
    if (rc != 0)
        return 0;
    if (!t->stats.have_first_pose) {
        t->stats.have_first_pose = 1;
        t->stats.first_pose_ticks = p.ticks;
    }
    t->stats.last_pose_ticks = p.ticks;
    t->stats.poses++;
    history_add(t, &p);
    lh_tracker_fit_cal(t, &p, used);
    if (!t->refining) {
        lh_tracker_place_late(t, &p);
        lh_tracker_refine(t, &p);
        lh_tracker_bundle(t, &p, used);
    }
    if (cap < 1 || !out)
        return 0;
    out[0] = p;
    return 1;
}
