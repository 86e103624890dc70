/* ENVELOPE_FIT: a straight line along the lower envelope.
 *
 * Each 250 ms bucket keeps its lowest point (detrended by the current skew,
 * clock_methods.h); the last 32 bucket minima (8 s) make the line in three
 * steps, each for a reason:
 *   1. least squares over all minima: a first slope;
 *   2. least squares again over the lower half (residual <= median): the
 *      delay is one-sided, so the low minima are the accurate ones, while
 *      the high ones come from buckets that a burst or a queue of in-order
 *      reports kept above the floor;
 *   3. the intercept: the line is lowered until it touches the lowest
 *      minimum, since no sample can lie below the envelope (a delay is never
 *      negative); a mean would carry the minima's bias (~m/n each).
 * The skew has a ridge prior towards 0 with a 100 ppm scale, so two early
 * points 250 ms apart cannot produce a wild slope. Steps 1-2 are the Moon /
 * Skelly / Towsley one-way-delay idea (fit the lower envelope, not the
 * cloud) done with two small least-squares passes instead of an LP.
 * Refits only when a bucket closes or the open bucket's minimum moves
 * (about log n times per bucket): the amortised cost is tens of ns. */
#include <math.h>
#include <string.h>

#include "timing/clock_methods.h"

#define FIT_EXCESS_GAIN (1.0 / 256.0)
#define FIT_EXCESS_CAP_NS 10.0e6
#define FIT_SKEW_PRIOR 100e-6
#define FIT_MIN_SIGMA_NS 1000.0
#define FIT_HALF_MIN_POINTS 6

static void fit_reset(clock_method_state *st) { memset(&st->fit, 0, sizeof st->fit); }

typedef struct fit_point {
    double x, y;
    int keep;
} fit_point;

static double fit_resid(const clock_line *l, const fit_point *p)
{
    return p->y - (l->y_ref_ns + l->skew * (p->x - l->x_ref_ns));
}

static clock_line fit_solve(const fit_point *p, int n, double sigma_ns, clock_line prev)
{
    double sw = 0, sx = 0, sy = 0;
    for (int i = 0; i < n; i++) {
        if (!p[i].keep) continue;
        sw += 1;
        sx += p[i].x;
        sy += p[i].y;
    }
    if (sw < 1) return prev;
    double xm = sx / sw, ym = sy / sw, sxx = 0, sxy = 0;
    for (int i = 0; i < n; i++) {
        if (!p[i].keep) continue;
        sxx += (p[i].x - xm) * (p[i].x - xm);
        sxy += (p[i].x - xm) * (p[i].y - ym);
    }
    double lambda = (sigma_ns / FIT_SKEW_PRIOR) * (sigma_ns / FIT_SKEW_PRIOR);
    double s = sxy / (sxx + lambda);
    if (!isfinite(s) || fabs(s) > 10 * FIT_SKEW_PRIOR) s = 0.0;
    return (clock_line){xm, ym, s};
}

static void fit_refit(clock_fit_state *f)
{
    fit_point p[CLOCK_FIT_BUCKETS + 1];
    int n = 0;
    double nsum = 0;
    for (unsigned i = 0; i < f->count; i++) {
        p[n++] = (fit_point){f->ring[i].x_ns, f->ring[i].y_ns, 1};
        nsum += f->ring[i].n;
    }
    /* The open bucket joins while history is short, or once it holds as
     * many samples as a closed one: a young bucket's minimum is still high,
     * and step 3 is fine with that but step 2 would waste a slot on it. */
    const clock_bucket *prev = &f->ring[(f->head + CLOCK_FIT_BUCKETS - 1) % CLOCK_FIT_BUCKETS];
    if (f->cur.n && (f->count < 2 || f->cur.n >= prev->n)) {
        p[n++] = (fit_point){f->cur.x_ns, f->cur.y_ns, 1};
        nsum += f->cur.n;
    }
    if (n == 0) return;
    /* Scatter of a bucket minimum: about the mean delay over its samples. */
    double sigma = f->excess_ns / (nsum / n);
    if (sigma < FIT_MIN_SIGMA_NS) sigma = FIT_MIN_SIGMA_NS;
    clock_line l = fit_solve(p, n, sigma, f->line);
    if (n >= FIT_HALF_MIN_POINTS) {
        double r[CLOCK_FIT_BUCKETS + 1], sorted[CLOCK_FIT_BUCKETS + 1];
        for (int i = 0; i < n; i++) sorted[i] = r[i] = fit_resid(&l, &p[i]);
        for (int i = 1; i < n; i++) { /* insertion sort: n <= 33 */
            double v = sorted[i];
            int j = i - 1;
            for (; j >= 0 && sorted[j] > v; j--) sorted[j + 1] = sorted[j];
            sorted[j + 1] = v;
        }
        double median = sorted[n / 2];
        for (int i = 0; i < n; i++) p[i].keep = r[i] <= median;
        l = fit_solve(p, n, sigma, l);
    }
    double lowest = INFINITY;
    for (int i = 0; i < n; i++) {
        double r = fit_resid(&l, &p[i]);
        if (r < lowest) lowest = r;
    }
    if (isfinite(lowest)) l.y_ref_ns += lowest;
    f->line = l;
}

static void fit_update(clock_method_state *st, double x_ns, double y_ns)
{
    clock_fit_state *f = &st->fit;
    int dirty = 0;
    if (!f->started) {
        f->started = 1;
        f->cur_start_ns = x_ns;
    }
    if (x_ns - f->cur_start_ns >= CLOCK_FIT_BUCKET_NS) {
        if (f->cur.n) {
            f->ring[f->head] = f->cur;
            f->head = (f->head + 1) % CLOCK_FIT_BUCKETS;
            if (f->count < CLOCK_FIT_BUCKETS) f->count++;
        }
        memset(&f->cur, 0, sizeof f->cur);
        f->cur_start_ns += CLOCK_FIT_BUCKET_NS * floor((x_ns - f->cur_start_ns) / CLOCK_FIT_BUCKET_NS);
        dirty = 1;
    }
    uint32_t n_before = f->cur.n;
    double x_before = f->cur.x_ns;
    clock_bucket_add(&f->cur, x_ns, y_ns, f->line.skew);
    if (n_before == 0 || f->cur.x_ns != x_before) dirty = 1;
    if (dirty) fit_refit(f);

    /* The delay scale above the envelope: sets the skew prior's weight. */
    double r = y_ns - (f->line.y_ref_ns + f->line.skew * (x_ns - f->line.x_ref_ns));
    if (r < 0) r = 0;
    if (r > FIT_EXCESS_CAP_NS) r = FIT_EXCESS_CAP_NS;
    f->excess_ns += (r - f->excess_ns) * FIT_EXCESS_GAIN;
}

static clock_line fit_line(const clock_method_state *st) { return st->fit.line; }

const clock_method_ops clock_fit_ops = {"envelope_fit", fit_reset, fit_update, fit_line};
