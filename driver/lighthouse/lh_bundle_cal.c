/* lh_bundle_cal: a station's phase and tilt fitted with the headset's poses
 * from a few windows (contract in lh_bundle.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "lighthouse/lh_bundle.h"
#include "lighthouse/lh_linalg.h"

#define NC 4                 /* phase of axis 0, 1; tilt of axis 0, 1 */
#define MAX_ITER 20
#define HALVINGS 8
#define CONVERGED_REL 1e-6
/* the prior's weight: a hit's noise over the prior's width, squared, per
 * phase (a hit is good to a few microradians) */
#define HIT_SIGMA_RAD 5e-6

typedef struct fit_state {
    int gen, station, terms;
    const lh_bundle_window *w;
    int nw;
    uint8_t in[LH_BUNDLE_WINDOWS]; /* the window has enough of the station's hits */
} fit_state;

static double prior_w2(int k)
{
    double w = HIT_SIGMA_RAD / (k < 2 ? LH_BUNDLE_PHASE_PRIOR_RAD : LH_BUNDLE_TILT_PRIOR_RAD);
    return w * w;
}

static float *term(lh_axis_cal cal[2], int k) { return k < 2 ? &cal[k].phase : &cal[k - 2].tilt; }
static double term_v(const lh_axis_cal cal[2], int k) { return k < 2 ? cal[k].phase : cal[k - 2].tilt; }

static double project(const fit_state *f, const lh_bundle_obs *o, const lh_axis_cal cal[2], const lh_pose *sfh,
                      double jac[6])
{
    static const lh_pose at_origin = {{1, 0, 0, 0}, {0, 0, 0}};
    return lh_project_sensor(f->gen, o->axis, &cal[o->axis], &at_origin, sfh, o->x_head, jac);
}

static int obs_ok(const fit_state *f, const lh_bundle_obs *o)
{
    return o->station == f->station && o->axis <= 1 && isfinite(o->angle_rad);
}

/* Per window: A (6x6), B (6 x NC), g (6); and the terms' C (NC x NC), gc (NC). */
typedef struct win_eq {
    double a[36], b[6 * NC], g[6];
} win_eq;

static int fitted(const fit_state *f, int k) { return f->terms & (k < 2 ? LH_BUNDLE_FIT_PHASE : LH_BUNDLE_FIT_TILT); }

/* One hit's derivatives (jh in its window's pose, jc in the terms) into
 * its window's equations and the terms'. */
static void add_hit(const fit_state *f, const lh_bundle_obs *o, const lh_axis_cal cal[2], const lh_pose *head,
                    double r, const double jh[6], win_eq *e, double *c, double *gc)
{
    /* the axis's own terms: phase o->axis, tilt 2 + o->axis (a held one's
     * column zero, its row the identity: evaluate) */
    double jc[NC] = {0}, p[3];
    lh_pose_apply(head, o->x_head, p);
    lh_project_axis_dterms(f->gen, o->axis, &cal[o->axis], p, &jc[o->axis], &jc[2 + o->axis]);
    for (int k = 0; k < NC; k++)
        if (!fitted(f, k))
            jc[k] = 0.0;
    for (int i = 0; i < 6; i++) {
        e->g[i] += jh[i] * r;
        for (int k = 0; k < NC; k++)
            e->b[i * NC + k] += jh[i] * jc[k];
        for (int q = 0; q < 6; q++)
            e->a[i * 6 + q] += jh[i] * jh[q];
    }
    for (int k = 0; k < NC; k++) {
        gc[k] += jc[k] * r;
        for (int m = 0; m < NC; m++)
            c[k * NC + m] += jc[k] * jc[m];
    }
}

/* The cost (squared residuals plus the priors; the hits in n_out) and,
 * with we not NULL, the normal equations: we per window, c and gc the
 * terms'. */
static double evaluate(const fit_state *f, const lh_pose *heads, const lh_axis_cal cal[2], win_eq *we, double *c,
                       double *gc, int *n_out)
{
    double cost = 0.0;
    int n = 0;
    if (we) {
        memset(c, 0, NC * NC * sizeof *c);
        memset(gc, 0, NC * sizeof *gc);
        memset(we, 0, (size_t)f->nw * sizeof *we);
    }
    for (int i = 0; i < f->nw; i++) {
        if (!f->in[i])
            continue;
        for (int j = 0; j < f->w[i].n; j++) {
            const lh_bundle_obs *o = &f->w[i].obs[j];
            if (!obs_ok(f, o))
                continue;
            double jh[6];
            double r = o->angle_rad - project(f, o, cal, &heads[i], we ? jh : NULL);
            cost += r * r;
            n++;
            if (we)
                add_hit(f, o, cal, &heads[i], r, jh, &we[i], c, gc);
        }
    }
    for (int k = 0; k < NC; k++) {
        if (!fitted(f, k)) {
            if (we)
                c[k * NC + k] = 1.0;
            continue;
        }
        cost += prior_w2(k) * term_v(cal, k) * term_v(cal, k);
        if (we) {
            c[k * NC + k] += prior_w2(k);
            gc[k] -= prior_w2(k) * term_v(cal, k);
        }
    }
    if (n_out)
        *n_out = n;
    return cost;
}

/* The Gauss-Newton step: dc (NC) and dh (6 per window) from the windows'
 * equations reduced onto the terms; s_out (NC x NC, factored) for the
 * standard errors. -1 when singular. */
static int solve_step(const fit_state *f, const win_eq *we, const double *c, const double *gc, double *dc,
                      double *dh, double *s_out)
{
    double s[NC * NC], rhs[NC];
    memcpy(s, c, sizeof s);
    memcpy(rhs, gc, sizeof rhs);
    for (int i = 0; i < f->nw; i++) {
        if (!f->in[i])
            continue;
        const win_eq *e = &we[i];
        double l[36], y[6], yb[NC][6];
        memcpy(l, e->a, sizeof l);
        if (lh_chol_factor(6, l) != 0)
            return -1;
        memcpy(y, e->g, sizeof y);
        lh_chol_subst(6, l, y);
        for (int k = 0; k < NC; k++) {
            for (int p = 0; p < 6; p++)
                yb[k][p] = e->b[p * NC + k];
            lh_chol_subst(6, l, yb[k]);
        }
        for (int k = 0; k < NC; k++) {
            for (int m = 0; m < NC; m++)
                for (int p = 0; p < 6; p++)
                    s[k * NC + m] -= e->b[p * NC + k] * yb[m][p];
            for (int p = 0; p < 6; p++)
                rhs[k] -= e->b[p * NC + k] * y[p];
        }
    }
    if (lh_chol_factor(NC, s) != 0)
        return -1;
    memcpy(dc, rhs, sizeof rhs);
    lh_chol_subst(NC, s, dc);
    if (s_out)
        memcpy(s_out, s, sizeof s);
    for (int i = 0; i < f->nw; i++) {
        double *d = dh + 6 * i;
        memset(d, 0, 6 * sizeof *d);
        if (!f->in[i])
            continue;
        const win_eq *e = &we[i];
        double l[36];
        memcpy(l, e->a, sizeof l);
        lh_chol_factor(6, l);
        for (int p = 0; p < 6; p++) {
            d[p] = e->g[p];
            for (int k = 0; k < NC; k++)
                d[p] -= e->b[p * NC + k] * dc[k];
        }
        lh_chol_subst(6, l, d);
    }
    return 0;
}

static void take_step(const fit_state *f, const lh_pose *heads, const lh_axis_cal cal[2], const double dc[2],
                      const double *dh, double k, lh_pose *heads_out, lh_axis_cal cal_out[2])
{
    for (int i = 0; i < f->nw; i++) {
        double d[6];
        for (int m = 0; m < 6; m++)
            d[m] = k * dh[6 * i + m];
        heads_out[i] = lh_pose_step(&heads[i], d);
    }
    memcpy(cal_out, cal, 2 * sizeof *cal);
    for (int m = 0; m < NC; m++)
        *term(cal_out, m) = (float)(term_v(cal, m) + k * dc[m]);
}

static int verdict(lh_bundle_cal_fit *res, int station, int converged)
{
    if (!converged)
        snprintf(res->err, sizeof res->err, "station %d: the phase fit did not converge in %d steps", station,
                 MAX_ITER);
    else if (!(res->rms_after_rad < res->rms_before_rad))
        snprintf(res->err, sizeof res->err, "station %d: a phase does not lower the residual (%.2g rad)", station,
                 res->rms_before_rad);
    else if (!(res->se_rad[0] < LH_BUNDLE_PHASE_MAX_SE_RAD && res->se_rad[1] < LH_BUNDLE_PHASE_MAX_SE_RAD))
        snprintf(res->err, sizeof res->err, "station %d: its phase is seen too poorly (se %.2g/%.2g rad)", station,
                 res->se_rad[0], res->se_rad[1]);
    else if (!(fabs(res->phase_rad[0]) < LH_BUNDLE_PHASE_MAX_RAD && fabs(res->phase_rad[1]) < LH_BUNDLE_PHASE_MAX_RAD))
        snprintf(res->err, sizeof res->err, "station %d: a phase of %.3g/%.3g rad is no station's", station,
                 res->phase_rad[0], res->phase_rad[1]);
    else
        res->ok = 1;
    return res->ok ? 0 : -1;
}

int lh_bundle_fit_cal(int gen, int station, int terms, lh_bundle_window *w, int nw, lh_axis_cal cal[2],
                      lh_bundle_cal_fit *res)
{
    memset(res, 0, sizeof *res);
    if (gen != LH_GEN1) {
        snprintf(res->err, sizeof res->err, "LH%d: a common phase of the two planes is a turn of the station", gen);
        return -1;
    }
    if (nw > LH_BUNDLE_WINDOWS)
        nw = LH_BUNDLE_WINDOWS;
    fit_state f = {.gen = gen, .station = station, .terms = terms, .w = w, .nw = nw > 0 ? nw : 0};
    for (int i = 0; i < f.nw; i++) {
        int k = 0;
        for (int j = 0; j < w[i].n; j++)
            k += obs_ok(&f, &w[i].obs[j]);
        f.in[i] = k >= LH_BUNDLE_PHASE_HITS;
        res->windows += f.in[i];
    }
    if (res->windows < LH_BUNDLE_PHASE_WINDOWS) {
        snprintf(res->err, sizeof res->err, "%d windows with %d hits of station %d: the fit needs %d",
                 res->windows, LH_BUNDLE_PHASE_HITS, station, LH_BUNDLE_PHASE_WINDOWS);
        return -1;
    }
    lh_pose heads[LH_BUNDLE_WINDOWS], try_heads[LH_BUNDLE_WINDOWS];
    for (int i = 0; i < f.nw; i++)
        heads[i] = w[i].head;
    lh_axis_cal c[2], try_c[2];
    memcpy(c, cal, sizeof c);
    double fc = evaluate(&f, heads, c, NULL, NULL, NULL, &res->hits);
    res->rms_before_rad = sqrt(fc / res->hits);
    win_eq we[LH_BUNDLE_WINDOWS];
    double cc[NC * NC], gc[NC], dc[NC], dh[6 * LH_BUNDLE_WINDOWS], s[NC * NC];
    int converged = 0;
    for (int it = 0; it < MAX_ITER && !converged; it++) {
        res->iterations++;
        evaluate(&f, heads, c, we, cc, gc, NULL);
        if (solve_step(&f, we, cc, gc, dc, dh, NULL) != 0)
            break;
        int took = 0;
        for (int h = 0; h < HALVINGS && !took; h++) {
            take_step(&f, heads, c, dc, dh, ldexp(1.0, -h), try_heads, try_c);
            double nc = evaluate(&f, try_heads, try_c, NULL, NULL, NULL, NULL);
            if (nc <= fc) {
                converged = fc - nc <= CONVERGED_REL * fc;
                memcpy(heads, try_heads, sizeof(lh_pose) * (size_t)f.nw);
                memcpy(c, try_c, sizeof c);
                fc = nc;
                took = 1;
            }
        }
        if (!took)
            converged = 1; /* no step lowers it: at the minimum to working precision */
    }
    res->rms_after_rad = sqrt(fc / res->hits);
    evaluate(&f, heads, c, we, cc, gc, NULL);
    if (solve_step(&f, we, cc, gc, dc, dh, s) != 0) {
        snprintf(res->err, sizeof res->err, "station %d: the windows do not show its phase (singular)", station);
        return -1;
    }
    int dof = res->hits - 6 * res->windows - NC;
    double var = dof > 0 ? fc / dof : 0.0;
    for (int k = 0; k < 2; k++) {
        double e[NC] = {0};
        e[k] = 1.0;
        lh_chol_subst(NC, s, e);
        res->se_rad[k] = sqrt(var * e[k]);
        res->phase_rad[k] = c[k].phase;
        res->tilt_rad[k] = c[k].tilt;
    }
    if (verdict(res, station, converged) != 0)
        return -1;
    memcpy(cal, c, sizeof c);
    for (int i = 0; i < f.nw; i++)
        w[i].head = heads[i];
    return 0;
}
