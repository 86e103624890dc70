/* lh_bundle: the stations' relative poses from many windows (contract in
 * lh_bundle.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "lighthouse/lh_bundle.h"
#include "lighthouse/lh_linalg.h"

#define FREE_DIM (6 * LH_BUNDLE_MAX_FREE)
#define DEFAULT_GATE_RAD 2e-3
#define DEFAULT_ITER 10
#define KNEE_MIN_RAD 5e-5
#define KNEE_SIGMAS 2.0
#define GATE_SIGMAS 8.0
#define LAMBDA0 1e-3
#define RETRIES 6
#define CONVERGED_REL 1e-6

/* One hit's residual (observed less predicted) and, with jh and js not
 * NULL, its derivative's negative in the window's pose and the station's
 * (both perturbed as p + dp, exp(dtheta) q in the frame). */
static double residual(const lh_scene *sc, const lh_pose *st, const lh_pose *head, const lh_bundle_obs *o,
                       double jh[6], double js[6])
{
    const lh_scene_station *ss = &sc->st[o->station];
    double a = lh_project_sensor(sc->gen, o->axis, &ss->cal[o->axis], st, head, o->x_head, jh);
    if (jh) {
        /* the station moved by (dp, dtheta) sees the point moved by
         * -(dp + dtheta x (x - p_station)) */
        double x[3], r[3];
        lh_pose_apply(head, o->x_head, x);
        for (int k = 0; k < 3; k++)
            r[k] = x[k] - st->p[k];
        const double *g = jh;
        js[0] = -g[0];
        js[1] = -g[1];
        js[2] = -g[2];
        js[3] = -(r[1] * g[2] - r[2] * g[1]);
        js[4] = -(r[2] * g[0] - r[0] * g[2]);
        js[5] = -(r[0] * g[1] - r[1] * g[0]);
    }
    return o->angle_rad - a;
}

static double huber_cost(double r, double knee, double gate)
{
    double a = fabs(r);
    if (a > gate)
        a = gate;
    return a <= knee ? 0.5 * a * a : knee * a - 0.5 * knee * knee;
}

static double huber_weight(double r, double knee, double gate)
{
    double a = fabs(r);
    if (!(a <= gate))
        return 0.0;
    return a <= knee ? 1.0 : knee / a;
}

#define SCALE_BINS 96
#define SCALE_LO_RAD 1e-7

/* The residuals' robust scale: 1.4826 x their median magnitude, from a
 * histogram in log bins (a factor 1.15 wide: a scale for a loss, not a
 * statistic). */
static double robust_scale(const double *hist, double n)
{
    double acc = 0.0;
    for (int i = 0; i < SCALE_BINS; i++) {
        acc += hist[i];
        if (acc >= 0.5 * n)
            return 1.4826 * SCALE_LO_RAD * pow(10.0, (i + 0.5) / 16.0);
    }
    return 1.4826 * SCALE_LO_RAD * pow(10.0, SCALE_BINS / 16.0);
}

typedef struct bundle_state {
    const lh_scene *sc;
    int anchor;
    lh_bundle_window *w;
    int nw;
    int fi[LH_MAX_STATIONS];      /* free index of each station, -1 fixed */
    int nf;
    lh_pose st[LH_MAX_STATIONS];  /* current */
    double knee, gate;
    double gate_min;
} bundle_state;

static int obs_ok(const bundle_state *b, const lh_bundle_obs *o)
{
    return o->station < LH_MAX_STATIONS && o->axis <= 1 && b->sc->st[o->station].known;
}

/* Cost, RMS of the hits inside the gate, and how many were gated. */
static double total_cost(const bundle_state *b, const lh_pose *heads, const lh_pose *st, double *rms, int *gated,
                         double *scale)
{
    double c = 0.0, ss = 0.0, hist[SCALE_BINS] = {0}, all = 0.0;
    int n = 0, g = 0;
    for (int i = 0; i < b->nw; i++)
        for (int j = 0; j < b->w[i].n; j++) {
            const lh_bundle_obs *o = &b->w[i].obs[j];
            if (!obs_ok(b, o))
                continue;
            double r = residual(b->sc, &st[o->station], &heads[i], o, NULL, NULL);
            if (!isfinite(r))
                r = b->gate * 2.0;
            c += huber_cost(r, b->knee, b->gate);
            int bin = fabs(r) > SCALE_LO_RAD ? (int)(16.0 * log10(fabs(r) / SCALE_LO_RAD)) : 0;
            hist[bin < SCALE_BINS ? bin : SCALE_BINS - 1] += 1.0;
            all += 1.0;
            if (fabs(r) <= b->gate) {
                ss += r * r;
                n++;
            } else {
                g++;
            }
        }
    if (rms)
        *rms = n ? sqrt(ss / n) : 0.0;
    if (gated)
        *gated = g;
    if (scale)
        *scale = robust_scale(hist, all);
    return c;
}

/* Per window: the normal equations' blocks (A 6x6, B 6 x 6nf, g 6). */
typedef struct win_blocks {
    double a[36], b[6 * FREE_DIM], g[6];
} win_blocks;

/* The normal equations at the current state: windows' blocks into wb, the
 * stations' C (dim x dim) and gradient gs; the weighted residual square
 * sum and its count. */
static void build_normal(const bundle_state *b, const lh_pose *heads, win_blocks *wb, double *c, double *gs,
                         double *wss, int *nused)
{
    int dim = 6 * b->nf;
    memset(c, 0, sizeof(double) * (size_t)(dim * dim));
    memset(gs, 0, sizeof(double) * (size_t)dim);
    *wss = 0.0;
    *nused = 0;
    for (int i = 0; i < b->nw; i++) {
        win_blocks *k = &wb[i];
        memset(k, 0, sizeof *k);
        for (int j = 0; j < b->w[i].n; j++) {
            const lh_bundle_obs *o = &b->w[i].obs[j];
            if (!obs_ok(b, o))
                continue;
            double jh[6], js[6];
            double r = residual(b->sc, &b->st[o->station], &heads[i], o, jh, js);
            double wt = isfinite(r) ? huber_weight(r, b->knee, b->gate) : 0.0;
            if (!(wt > 0.0))
                continue;
            *wss += wt * r * r;
            (*nused)++;
            for (int p = 0; p < 6; p++) {
                k->g[p] += wt * jh[p] * r;
                for (int q = 0; q <= p; q++)
                    k->a[p * 6 + q] += wt * jh[p] * jh[q];
            }
            int f = b->fi[o->station];
            if (f < 0)
                continue;
            for (int p = 0; p < 6; p++) {
                gs[6 * f + p] += wt * js[p] * r;
                for (int q = 0; q < 6; q++)
                    k->b[p * dim + 6 * f + q] += wt * jh[p] * js[q];
                for (int q = 0; q <= p; q++)
                    c[(6 * f + p) * dim + 6 * f + q] += wt * js[p] * js[q];
            }
        }
        for (int p = 0; p < 6; p++)
            for (int q = 0; q < p; q++)
                k->a[q * 6 + p] = k->a[p * 6 + q];
    }
    for (int p = 0; p < dim; p++)
        for (int q = 0; q < p; q++)
            c[q * dim + p] = c[p * dim + q];
}

/* One damped step: dh (6 per window) and ds (6 per free station) from the
 * blocks, the stations' system reduced by the windows (Schur). s_out, when
 * not NULL, gets the undamped-or-damped reduced system's factor. -1 when
 * singular. */
static int solve_step(const bundle_state *b, const win_blocks *wb, const double *c, const double *gs,
                      double lambda, double *dh, double *ds, double *s_fac)
{
    int dim = 6 * b->nf;
    double s[FREE_DIM * FREE_DIM], rhs[FREE_DIM];
    memcpy(s, c, sizeof(double) * (size_t)(dim * dim));
    memcpy(rhs, gs, sizeof(double) * (size_t)dim);
    for (int p = 0; p < dim; p++)
        s[p * dim + p] += lambda * s[p * dim + p] + 1e-12;
    /* per window: L = chol(A), Y = A^-1 B, y = A^-1 g; S -= B^T Y, rhs -= B^T y */
    for (int i = 0; i < b->nw; i++) {
        const win_blocks *k = &wb[i];
        double l[36];
        memcpy(l, k->a, sizeof l);
        for (int p = 0; p < 6; p++)
            l[p * 6 + p] += lambda * l[p * 6 + p] + 1e-12;
        if (lh_chol_factor(6, l) != 0) {
            memset(dh + 6 * i, 0, 6 * sizeof *dh); /* a window with too few hits to solve: left out */
            continue;
        }
        double y[6];
        memcpy(y, k->g, sizeof y);
        lh_chol_subst(6, l, y);
        memcpy(dh + 6 * i, y, sizeof y);
        for (int col = 0; col < dim; col++) {
            double yc[6];
            for (int p = 0; p < 6; p++)
                yc[p] = k->b[p * dim + col];
            lh_chol_subst(6, l, yc);
            for (int row = 0; row < dim; row++) {
                double acc = 0.0;
                for (int p = 0; p < 6; p++)
                    acc += k->b[p * dim + row] * yc[p];
                s[row * dim + col] -= acc;
            }
            double acc = 0.0;
            for (int p = 0; p < 6; p++)
                acc += k->b[p * dim + col] * y[p];
            rhs[col] -= acc;
        }
    }
    if (lh_chol_factor(dim, s) != 0)
        return -1;
    memcpy(ds, rhs, sizeof(double) * (size_t)dim);
    lh_chol_subst(dim, s, ds);
    if (s_fac)
        memcpy(s_fac, s, sizeof(double) * (size_t)(dim * dim));
    /* back-substitution: dh = A^-1 (g - B ds) */
    for (int i = 0; i < b->nw; i++) {
        const win_blocks *k = &wb[i];
        double l[36], v[6];
        memcpy(l, k->a, sizeof l);
        for (int p = 0; p < 6; p++)
            l[p * 6 + p] += lambda * l[p * 6 + p] + 1e-12;
        if (lh_chol_factor(6, l) != 0)
            continue;
        for (int p = 0; p < 6; p++) {
            v[p] = k->g[p];
            for (int q = 0; q < dim; q++)
                v[p] -= k->b[p * dim + q] * ds[q];
        }
        lh_chol_subst(6, l, v);
        memcpy(dh + 6 * i, v, sizeof v);
    }
    return 0;
}

/* Picks the free stations: known, not the anchor, seen well in enough
 * windows; the most seen first. */
static void pick_free(bundle_state *b)
{
    int seen[LH_MAX_STATIONS] = {0};
    for (int i = 0; i < b->nw; i++) {
        int cnt[LH_MAX_STATIONS] = {0};
        for (int j = 0; j < b->w[i].n; j++)
            if (obs_ok(b, &b->w[i].obs[j]))
                cnt[b->w[i].obs[j].station]++;
        for (int s = 0; s < LH_MAX_STATIONS; s++)
            seen[s] += cnt[s] >= LH_BUNDLE_MIN_HITS;
    }
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        b->fi[s] = -1;
    b->nf = 0;
    int need = LH_BUNDLE_MIN_WINDOWS / 2;
    while (b->nf < LH_BUNDLE_MAX_FREE) {
        int best = -1;
        for (int s = 0; s < LH_MAX_STATIONS; s++)
            if (s != b->anchor && b->fi[s] < 0 && seen[s] >= need && (best < 0 || seen[s] > seen[best]))
                best = s;
        if (best < 0)
            break;
        b->fi[best] = b->nf++;
    }
}

/* Huber knee at KNEE_SIGMAS robust sigmas, the gate at GATE_SIGMAS (never
 * under the caller's gate). */
static int set_loss(bundle_state *b, double scale, double huber_rad)
{
    double knee = huber_rad > 0 ? huber_rad : KNEE_SIGMAS * scale;
    if (knee < KNEE_MIN_RAD)
        knee = KNEE_MIN_RAD;
    double gate = GATE_SIGMAS * scale;
    if (gate < b->gate_min)
        gate = b->gate_min;
    /* kept while within 20 %: each change costs a pass over the hits */
    if (knee > 0.8 * b->knee && knee < 1.25 * b->knee && gate > 0.8 * b->gate && gate < 1.25 * b->gate)
        return 0;
    b->knee = knee;
    b->gate = gate;
    return 1;
}

int lh_bundle_solve(const lh_scene *sc, int anchor, lh_bundle_window *w, int nw, const lh_bundle_opts *opts,
                    lh_pose out_station[LH_MAX_STATIONS], lh_bundle_result *res)
{
    memset(res, 0, sizeof *res);
    lh_bundle_opts o = opts ? *opts : (lh_bundle_opts){0};
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        out_station[s] = sc->st[s].world_from_station;
    if (nw < LH_BUNDLE_MIN_WINDOWS || nw > LH_BUNDLE_WINDOWS) {
        snprintf(res->err, sizeof res->err, "%d windows: the bundle needs %d to %d", nw, LH_BUNDLE_MIN_WINDOWS,
                 LH_BUNDLE_WINDOWS);
        return -1;
    }
    if (anchor < 0 || anchor >= LH_MAX_STATIONS || !sc->st[anchor].known) {
        snprintf(res->err, sizeof res->err, "anchor station %d is not known: nothing holds the frame", anchor);
        return -1;
    }
    bundle_state b = {.sc = sc, .anchor = anchor, .w = w, .nw = nw};
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        b.st[s] = sc->st[s].world_from_station;
    pick_free(&b);
    if (!b.nf) {
        snprintf(res->err, sizeof res->err,
                 "no station besides the anchor (%d) has %d hits in %d of the %d windows", anchor,
                 LH_BUNDLE_MIN_HITS, LH_BUNDLE_MIN_WINDOWS / 2, nw);
        return -1;
    }
    lh_pose heads[LH_BUNDLE_WINDOWS], try_heads[LH_BUNDLE_WINDOWS], try_st[LH_MAX_STATIONS];
    for (int i = 0; i < nw; i++)
        heads[i] = w[i].head;
    b.gate_min = o.gate_rad > 0 ? o.gate_rad : DEFAULT_GATE_RAD;
    b.gate = b.knee = INFINITY;
    double scale;
    total_cost(&b, heads, b.st, &res->rms_before_rad, NULL, &scale);
    int max_iter = o.max_iter > 0 ? o.max_iter : DEFAULT_ITER;
    int dim = 6 * b.nf;
    win_blocks wb[LH_BUNDLE_WINDOWS];
    double c[FREE_DIM * FREE_DIM], gs[FREE_DIM], dh[6 * LH_BUNDLE_WINDOWS], ds[FREE_DIM], wss = 0.0;
    double lambda = LAMBDA0, try_scale = scale, cost = 0.0;
    int nused = 0, improved = 0, converged = 0;
    for (int it = 0; it < max_iter && !converged; it++) {
        /* the loss follows the residuals' scale down as the poses come in:
         * from a start millimetres off, the true hits are far out of a
         * gate set for the noise */
        if (set_loss(&b, scale, o.huber_rad) || it == 0)
            cost = total_cost(&b, heads, b.st, NULL, NULL, NULL);
        build_normal(&b, heads, wb, c, gs, &wss, &nused);
        res->iterations++;
        int took = 0;
        for (int r = 0; r < RETRIES && !took; r++) {
            if (solve_step(&b, wb, c, gs, lambda, dh, ds, NULL) != 0) {
                lambda *= 10.0;
                continue;
            }
            memcpy(try_st, b.st, sizeof try_st);
            for (int i = 0; i < nw; i++) {
                try_heads[i] = heads[i];
                try_heads[i] = lh_pose_step(&try_heads[i], dh + 6 * i);
            }
            for (int s = 0; s < LH_MAX_STATIONS; s++)
                if (b.fi[s] >= 0)
                    try_st[s] = lh_pose_step(&try_st[s], ds + 6 * b.fi[s]);
            double nc = total_cost(&b, try_heads, try_st, NULL, NULL, &try_scale);
            if (nc <= cost) {
                double step = 0.0;
                for (int k = 0; k < dim; k++)
                    step += ds[k] * ds[k];
                converged = (cost - nc <= CONVERGED_REL * cost || step < 1e-14) && try_scale > 0.8 * scale;
                scale = try_scale;
                cost = nc;
                memcpy(heads, try_heads, sizeof(lh_pose) * (size_t)nw);
                memcpy(b.st, try_st, sizeof b.st);
                lambda = lambda / 3.0 > 1e-7 ? lambda / 3.0 : 1e-7;
                took = improved = 1;
            } else {
                lambda *= 4.0;
            }
        }
        if (!took)
            converged = 1; /* no step lowers the cost: at the minimum to working precision */
    }
    set_loss(&b, scale, o.huber_rad);
    total_cost(&b, heads, b.st, &res->rms_after_rad, &res->gated, NULL);
    /* the stations' standard errors from the reduced system at the end */
    build_normal(&b, heads, wb, c, gs, &wss, &nused);
    double sfac[FREE_DIM * FREE_DIM];
    if (solve_step(&b, wb, c, gs, 0.0, dh, ds, sfac) != 0) {
        snprintf(res->err, sizeof res->err,
                 "the stations' system is singular: the windows do not show the free stations' poses");
        return -1;
    }
    int dof = nused - dim - 6 * nw;
    double var = dof > 0 ? wss / dof : 0.0;
    res->free_n = b.nf;
    for (int s = 0; s < LH_MAX_STATIONS; s++) {
        int f = b.fi[s];
        if (f < 0)
            continue;
        res->free_station[f] = s;
        double sum = 0.0;
        for (int k = 0; k < 3; k++) {
            double e[FREE_DIM] = {0};
            e[6 * f + k] = 1.0;
            lh_chol_subst(dim, sfac, e);
            sum += e[6 * f + k];
        }
        res->se_m[f] = sqrt(var * sum);
        out_station[s] = b.st[s];
    }
    for (int i = 0; i < nw; i++)
        w[i].head = heads[i];
    res->windows = nw;
    res->hits = nused;
    res->ok = improved || converged;
    res->converged = converged;
    return 0;
}

static double pose_dist(const lh_pose *a, const lh_pose *b)
{
    double d = 0.0;
    for (int k = 0; k < 3; k++)
        d += (a->p[k] - b->p[k]) * (a->p[k] - b->p[k]);
    return sqrt(d) / LH_BUNDLE_DIV_M + quat_angle_between(a->q, b->q) / LH_BUNDLE_DIV_RAD;
}

/* The distance from window i (or c when i < 0) to the nearest other kept one. */
static double crowd(const lh_bundle_ring *r, const lh_bundle_window *c, int skip)
{
    double best = INFINITY;
    for (int j = 0; j < r->n; j++)
        if (j != skip) {
            double d = pose_dist(&c->head, &r->w[j].head);
            best = d < best ? d : best;
        }
    return best;
}

int lh_bundle_ring_offer(lh_bundle_ring *r, const lh_bundle_window *c)
{
    if (c->n < LH_SOLVE_MIN_HITS || c->n > LH_BUNDLE_HITS)
        return 0;
    double dc = crowd(r, c, -1);
    if (r->n && !(dc >= 1.0))
        return 0;
    if (r->n < LH_BUNDLE_WINDOWS) {
        r->w[r->n++] = *c;
        return 1;
    }
    int oldest = 0, most = -1;
    double most_d = INFINITY;
    for (int j = 0; j < r->n; j++) {
        if (r->w[j].ticks < r->w[oldest].ticks)
            oldest = j;
        double d = crowd(r, &r->w[j], j);
        if (d < most_d) {
            most_d = d;
            most = j;
        }
    }
    int at = -1;
    if ((double)(c->ticks - r->w[oldest].ticks) > LH_BUNDLE_MAX_AGE_S * 48e6)
        at = oldest;
    else if (dc > most_d)
        at = most;
    if (at < 0)
        return 0;
    r->w[at] = *c;
    return 1;
}
