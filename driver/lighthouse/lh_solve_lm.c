/* lh_solve_lm: the iterative solvers (Gauss-Newton, robust LM) and the
 * dispatcher (contract in lh_solve.h). */
#include <math.h>
#include <string.h>

#include "lighthouse/lh_linalg.h"
#include "lighthouse/lh_solve.h"

#define HUBER_DEFAULT 2e-4
#define GATE_DEFAULT 2e-3
#define MAX_RESIDUAL_DEFAULT 1e-3
#define MAX_ITER_DEFAULT 20

enum { HIT_OFF = LH_HIT_OFF, HIT_ON = LH_HIT_USED, HIT_GATED = LH_HIT_GATED, HIT_FACING = LH_HIT_FACING };

/* One solve's inputs, as the helpers below share them. */
typedef struct solve_ctx {
    const lh_scene *sc;
    const lh_hit *hits;
    int n;
    uint8_t *state;
    int nominal;
    const double *motion, *lever;
    const quat *turn_body;
    uint64_t ref_ticks;
    double *resid;  /* per hit, at the pose iterate() last accepted */
} solve_ctx;

/* The angle hit h should have at the (reference) pose, and its Jacobian. */
static double predict(const solve_ctx *c, const lh_hit *h, const lh_pose *pose, double J[6])
{
    static const lh_axis_cal zero;
    const lh_scene *sc = c->sc;
    lh_pose at = *pose;
    if (c->motion) {
        double dt = (double)(int64_t)(h->ticks - c->ref_ticks) / 48e6;
        double rv[3] = {c->motion[3] * dt, c->motion[4] * dt, c->motion[5] * dt};
        quat turn = quat_exp(rv);
        if (c->turn_body) /* pose.q * turn_body = (pose.q turn_body pose.q*) pose.q */
            turn = quat_mul(quat_mul(pose->q, c->turn_body[h - c->hits]), quat_conj(pose->q));
        double moved[3] = {0, 0, 0};
        if (c->lever) {
            quat_rotate(turn, c->lever, moved);
            for (int k = 0; k < 3; k++)
                moved[k] -= c->lever[k];
        }
        for (int k = 0; k < 3; k++)
            at.p[k] += c->motion[k] * dt + moved[k];
        at.q = quat_mul(turn, pose->q);
    }
    return lh_project_sensor(sc->gen, h->axis, c->nominal ? &zero : &sc->st[h->station].cal[h->axis],
                             &sc->st[h->station].world_from_station, &at, sc->model->pos_m[h->sensor], J);
}

/* Sum of weighted squares, the normal equations and each hit's residual
 * (into resid) at pose: one evaluation of the model per hit. */
static double accumulate(const solve_ctx *c, const lh_pose *pose, double huber, double *jtj, double *jtr,
                         double *resid)
{
    double cost = 0.0;
    memset(jtj, 0, 36 * sizeof *jtj);
    memset(jtr, 0, 6 * sizeof *jtr);
    for (int i = 0; i < c->n; i++) {
        if (c->state[i] != HIT_ON)
            continue;
        const lh_hit *h = &c->hits[i];
        double J[6];
        double r = h->angle_rad - predict(c, h, pose, J);
        resid[i] = r;
        double w = 1.0, ar = fabs(r);
        if (huber > 0 && ar > huber)
            w = huber / ar;
        cost += huber > 0 && ar > huber ? huber * (2.0 * ar - huber) : r * r;
        for (int p = 0; p < 6; p++) {
            jtr[p] += w * J[p] * r;
            for (int k = p; k < 6; k++)
                jtj[p * 6 + k] += w * J[p] * J[k];
        }
    }
    for (int p = 0; p < 6; p++)
        for (int k = 0; k < p; k++)
            jtj[p * 6 + k] = jtj[k * 6 + p];
    return cost;
}

/* Iterates from pose; returns iterations, -1 on a singular system. With
 * lm, damping adapts (Marquardt's diagonal scaling); without, plain GN. */
static int iterate(const solve_ctx *c, lh_pose *pose, double huber, int lm, int max_iter)
{
    double jtj[36], jtr[6], lambda = 1e-3;
    double cost = accumulate(c, pose, huber, jtj, jtr, c->resid);
    double scratch[LH_SOLVE_MAX_HITS];
    for (int it = 0; it < max_iter; it++) {
        double a[36], d[6];
        memcpy(a, jtj, sizeof a);
        memcpy(d, jtr, sizeof d);
        if (lm)
            for (int p = 0; p < 6; p++)
                a[p * 6 + p] *= 1.0 + lambda;
        if (lh_chol_solve(6, a, d) != 0)
            return -1;
        lh_pose cand = lh_pose_step(pose, d);
        double step = fabs(d[0]) + fabs(d[1]) + fabs(d[2]) + fabs(d[3]) + fabs(d[4]) + fabs(d[5]);
        /* the candidate's cost and its normal equations in one pass: an
         * accepted step (the common case) needs no second evaluation */
        double cj[36], cr[6];
        double c2 = accumulate(c, &cand, huber, cj, cr, scratch);
        if (lm && !(c2 <= cost)) {
            lambda *= 10.0;
            if (lambda > 1e8)
                return it + 1;
            continue;
        }
        if (lm)
            lambda = fmax(lambda * 0.1, 1e-9);
        *pose = cand;
        cost = c2;
        memcpy(jtj, cj, sizeof jtj);
        memcpy(jtr, cr, sizeof jtr);
        memcpy(c->resid, scratch, (size_t)c->n * sizeof *scratch);
        /* 1e-6 m and rad: a hundredth of the noise of one solve */
        if (step < 1e-6)
            return it + 1;
    }
    return max_iter;
}

static int cold_start(const solve_ctx *c, lh_pose *out)
{
    const lh_scene *sc = c->sc;
    int count[LH_MAX_STATIONS] = {0};
    for (int i = 0; i < c->n; i++)
        if (c->state[i] == HIT_ON)
            count[c->hits[i].station]++;
    /* Try the stations by falling hit count until one gives a pose. */
    for (int tries = 0; tries < LH_MAX_STATIONS; tries++) {
        int best = -1;
        for (int s = 0; s < LH_MAX_STATIONS; s++)
            if (count[s] > 0 && (best < 0 || count[s] > count[best]))
                best = s;
        if (best < 0)
            return -1;
        lh_pose sfh;
        static const lh_axis_cal zero[2];
        /* the hits on alone: one left out (cold_leave_one_out) stays out */
        lh_hit on[LH_SOLVE_MAX_HITS];
        int m = 0;
        for (int i = 0; i < c->n; i++)
            if (c->state[i] == HIT_ON && c->hits[i].station == best)
                on[m++] = c->hits[i];
        if (lh_solve_linear_station(sc->model, sc->gen, on, m, best, c->nominal ? zero : sc->st[best].cal, &sfh) ==
            0) {
            *out = lh_pose_compose(&sc->st[best].world_from_station, &sfh);
            return 0;
        }
        count[best] = 0;
    }
    return -1;
}

static void summarise(const solve_ctx *c, lh_solution *out)
{
    double ss = 0.0;
    int seen[LH_MAX_STATIONS] = {0};
    out->used = out->rejected = out->facing_away = out->stations = 0;
    for (int i = 0; i < c->n; i++) {
        if (c->state[i] != HIT_ON) {
            out->rejected++;
            out->facing_away += c->state[i] == HIT_FACING;
            continue;
        }
        const lh_hit *h = &c->hits[i];
        double r = c->resid[i];
        ss += r * r;
        out->used++;
        if (!seen[h->station]++)
            out->stations++;
    }
    out->residual_rad = out->used ? sqrt(ss / out->used) : INFINITY;
}

/* The loss and its limits, as lh_solve_opts gives them (defaults filled). */
typedef struct tuning {
    lh_solver solver;
    double huber, gate, max_res;
    int max_iter;
} tuning;

/* One solve of the hits on (state HIT_ON) from guess, else from the linear
 * cold start; LM: then the gate and the facing test, and one more solve on
 * what is left. 0 and *pose (*iters: LM steps), or -1. */
static int solve_once(const solve_ctx *c, const lh_pose *guess, const tuning *tu, lh_pose *pose, int *iters)
{
    const lh_scene *sc = c->sc;
    *iters = 0;
    if (guess && tu->solver != LH_SOLVER_LINEAR)
        *pose = *guess;
    else if (cold_start(c, pose) != 0)
        return -1;
    if (tu->solver == LH_SOLVER_LINEAR)
        return 0;
    int lm = tu->solver == LH_SOLVER_LM;
    int it = iterate(c, pose, lm ? tu->huber : 0.0, lm, tu->max_iter);
    if (it < 0)
        return -1;
    *iters = it;
    int dropped = 0;
    for (int i = 0; lm && i < c->n; i++) {
        if (c->state[i] != HIT_ON)
            continue;
        const lh_hit *h = &c->hits[i];
        if (!lh_visible(&sc->st[h->station].world_from_station, pose, sc->model->pos_m[h->sensor],
                        sc->model->normal[h->sensor], 0.0))
            c->state[i] = HIT_FACING;
        else if (fabs(c->resid[i]) > tu->gate)
            c->state[i] = HIT_GATED;
        dropped += c->state[i] != HIT_ON;
    }
    if (!dropped)
        return 0;
    int left = 0;
    for (int i = 0; i < c->n; i++)
        left += c->state[i] == HIT_ON;
    it = left >= LH_SOLVE_MIN_HITS ? iterate(c, pose, tu->huber, 1, tu->max_iter) : -1;
    if (it < 0)
        return -1;
    *iters += it;
    return 0;
}

/* The cold start's leave-one-out (lh_solve.h): rc is the full solve's,
 * whose state, resid and *pose are kept unless it failed (or would not be
 * ok) and a solve without one hit comes out with that hit more than
 * LOO_OUTLIER_GATES gates off; of those, the one with the least residual.
 * Returns the kept one's rc. The bar is far past the gate: a reflection is
 * off by centiradians, while an LH2 hit near grazing is off by a few
 * milliradians and is no reason to boot from the others alone. */
#define LOO_OUTLIER_GATES 5.0
static int cold_leave_one_out(const solve_ctx *c, const tuning *tu, int rc, lh_pose *pose, int *iters)
{
    lh_solution s;
    if (rc == 0) {
        summarise(c, &s);
        if (s.used >= LH_SOLVE_MIN_HITS && s.residual_rad <= tu->max_res)
            return 0;
    }
    uint8_t start[LH_SOLVE_MAX_HITS], best_state[LH_SOLVE_MAX_HITS];
    double best_resid[LH_SOLVE_MAX_HITS];
    /* the hits as they came in: what the full solve dropped is on again */
    for (int i = 0; i < c->n; i++)
        start[i] = c->state[i] == HIT_OFF ? HIT_OFF : HIT_ON;
    memcpy(best_state, c->state, (size_t)c->n);
    memcpy(best_resid, c->resid, (size_t)c->n * sizeof *best_resid);
    double best = INFINITY;
    int found = 0, best_it = 0;
    for (int k = 0; k < c->n; k++) {
        if (start[k] != HIT_ON)
            continue;
        memcpy(c->state, start, (size_t)c->n);
        c->state[k] = HIT_GATED;
        lh_pose p;
        int it;
        const lh_hit *h = &c->hits[k];
        if (solve_once(c, NULL, tu, &p, &it) != 0 ||
            fabs(h->angle_rad - predict(c, h, &p, NULL)) <= LOO_OUTLIER_GATES * tu->gate)
            continue;
        summarise(c, &s);
        if (s.used < LH_SOLVE_MIN_HITS || !(s.residual_rad < best))
            continue;
        best = s.residual_rad;
        *pose = p;
        best_it = it;
        found = 1;
        memcpy(best_state, c->state, (size_t)c->n);
        memcpy(best_resid, c->resid, (size_t)c->n * sizeof *best_resid);
    }
    memcpy(c->state, best_state, (size_t)c->n);
    memcpy(c->resid, best_resid, (size_t)c->n * sizeof *best_resid);
    *iters += best_it;
    return found || rc == 0 ? 0 : -1;
}

int lh_solve(const lh_scene *sc, const lh_hit *hits, int n, const lh_pose *guess,
             const lh_solve_opts *opts, lh_solution *out, uint8_t *used_out)
{
    static const lh_solve_opts defaults;
    if (!opts)
        opts = &defaults;
    if (!sc || !sc->model || !out || (!hits && n > 0))
        return -1;
    memset(out, 0, sizeof *out);
    if (n > LH_SOLVE_MAX_HITS)
        n = LH_SOLVE_MAX_HITS;
    if (n < 0)
        n = 0;
    tuning tun = {opts->solver, opts->huber_rad > 0 ? opts->huber_rad : HUBER_DEFAULT,
                  opts->gate_rad > 0 ? opts->gate_rad : GATE_DEFAULT,
                  opts->max_residual_rad > 0 ? opts->max_residual_rad : MAX_RESIDUAL_DEFAULT,
                  opts->max_iter > 0 ? opts->max_iter : MAX_ITER_DEFAULT};
    uint8_t state[LH_SOLVE_MAX_HITS];
    double resid[LH_SOLVE_MAX_HITS];
    solve_ctx c = {sc, hits, n, state, opts->nominal, opts->motion, opts->motion ? opts->lever : NULL,
                   opts->motion ? opts->turn_body : NULL, opts->ref_ticks, resid};
    int on = 0;
    for (int i = 0; i < n; i++) {
        const lh_hit *h = &hits[i];
        int good = h->station < LH_MAX_STATIONS && sc->st[h->station].known && h->sensor < sc->model->count &&
                   h->axis <= 1 && h->gen == sc->gen && isfinite(h->angle_rad) && fabs(h->angle_rad) < M_PI_2;
        state[i] = good ? HIT_ON : HIT_OFF;
        on += good;
    }
    lh_pose pose = lh_pose_identity();
    int rc = on < LH_SOLVE_MIN_HITS ? -1 : solve_once(&c, guess, &tun, &pose, &out->iterations);
    if (on >= LH_SOLVE_MIN_HITS && !guess && opts->solver == LH_SOLVER_LM)
        rc = cold_leave_one_out(&c, &tun, rc, &pose, &out->iterations);
    if (rc != 0) {
        out->used = 0;
        out->rejected = n;
        out->residual_rad = INFINITY;
        if (used_out)
            memset(used_out, 0, (size_t)n);
        if (opts->verdict)
            memset(opts->verdict, LH_HIT_OFF, (size_t)n);
        return -1;
    }
    out->world_from_head = pose;
    if (opts->solver == LH_SOLVER_LINEAR) /* no iteration filled them */
        for (int i = 0; i < n; i++)
            if (state[i] == HIT_ON)
                resid[i] = hits[i].angle_rad - predict(&c, &hits[i], &pose, NULL);
    summarise(&c, out);
    out->ok = out->used >= LH_SOLVE_MIN_HITS && out->residual_rad <= tun.max_res && quat_is_finite(pose.q) &&
              isfinite(pose.p[0]) && isfinite(pose.p[1]) && isfinite(pose.p[2]);
    if (used_out)
        for (int i = 0; i < n; i++)
            used_out[i] = state[i] == HIT_ON;
    if (opts->verdict)
        memcpy(opts->verdict, state, (size_t)n);
    return 0;
}
