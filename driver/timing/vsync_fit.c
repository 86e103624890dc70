/* FIT: ticks = a + period * id by least squares over the last 128 vsyncs.
 * Lost reports just leave holes in the ids. Sums are kept incrementally and
 * recomputed from the ring at every full turn (and re-based on its oldest
 * point), so rounding never accumulates and coordinates stay small.
 * The prior pulls the period towards nominal with the weight of one frame^2
 * of spread: it only matters for the first two or three vsyncs.
 * Cost: O(1) per update, O(128) once per 128 updates. */
#include <math.h>
#include <string.h>

#include "timing/vsync_methods.h"

#define FIT_PRIOR_WEIGHT 1.0

static void fit_solve(vsync_fit_state *f)
{
    if (f->s0 < 1) return;
    double xm = f->sx / f->s0, ym = f->sy / f->s0;
    double sxx = f->sxx - f->s0 * xm * xm, sxy = f->sxy - f->s0 * xm * ym;
    double p = (sxy + FIT_PRIOR_WEIGHT * f->prior_period_ticks) / (sxx + FIT_PRIOR_WEIGHT);
    if (!isfinite(p) || p <= 0) p = f->prior_period_ticks;
    f->period_ticks = p;
    f->a = ym - p * xm;
}

static void fit_reset(vsync_method_state *st, double nominal_period_ticks)
{
    memset(&st->fit, 0, sizeof st->fit);
    st->fit.prior_period_ticks = nominal_period_ticks;
    st->fit.period_ticks = nominal_period_ticks;
}

static void fit_rebase(vsync_fit_state *f)
{
    /* New origin: the oldest point in the ring. */
    unsigned oldest = (f->head + VSYNC_FIT_POINTS - f->count) % VSYNC_FIT_POINTS;
    double dx = f->xs[oldest], dy = f->ys[oldest];
    f->ref_id += (uint64_t)(int64_t)dx;
    f->ref_ticks += (uint64_t)(int64_t)dy;
    f->s0 = f->sx = f->sy = f->sxx = f->sxy = 0;
    for (unsigned i = 0; i < f->count; i++) {
        unsigned k = (oldest + i) % VSYNC_FIT_POINTS;
        f->xs[k] -= dx;
        f->ys[k] -= dy;
        f->s0 += 1;
        f->sx += f->xs[k];
        f->sy += f->ys[k];
        f->sxx += f->xs[k] * f->xs[k];
        f->sxy += f->xs[k] * f->ys[k];
    }
    f->since_rebase = 0;
}

static void fit_update(vsync_method_state *st, uint64_t id, uint64_t ticks)
{
    vsync_fit_state *f = &st->fit;
    if (f->count == 0) {
        f->ref_id = id;
        f->ref_ticks = ticks;
        f->head = 0;
    }
    double x = vsync_did(id, f->ref_id);
    double y = ticks >= f->ref_ticks ? (double)(ticks - f->ref_ticks) : -(double)(f->ref_ticks - ticks);
    if (f->count == VSYNC_FIT_POINTS) {
        unsigned k = f->head; /* the oldest, about to be overwritten */
        f->s0 -= 1;
        f->sx -= f->xs[k];
        f->sy -= f->ys[k];
        f->sxx -= f->xs[k] * f->xs[k];
        f->sxy -= f->xs[k] * f->ys[k];
    } else {
        f->count++;
    }
    f->xs[f->head] = x;
    f->ys[f->head] = y;
    f->head = (f->head + 1) % VSYNC_FIT_POINTS;
    f->s0 += 1;
    f->sx += x;
    f->sy += y;
    f->sxx += x * x;
    f->sxy += x * y;
    if (++f->since_rebase >= VSYNC_FIT_POINTS) fit_rebase(f);
    fit_solve(f);
}

static double fit_predict_rel(const vsync_method_state *st, uint64_t id, uint64_t *base)
{
    *base = st->fit.ref_ticks;
    return st->fit.a + st->fit.period_ticks * vsync_did(id, st->fit.ref_id);
}

static double fit_period(const vsync_method_state *st) { return st->fit.period_ticks; }

const vsync_method_ops vsync_fit_ops = {"fit", fit_reset, fit_update, fit_predict_rel,
                                        fit_period};
