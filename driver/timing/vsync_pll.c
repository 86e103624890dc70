/* PLL: an alpha-beta loop, the discrete second-order PLL. Each vsync's
 * phase error e = measured - predicted moves the phase by ALPHA*e and the
 * period by BETA*e/gap. ALPHA 0.1 and BETA = ALPHA^2/(2 - ALPHA) are the
 * critically damped pair: ~20 frames to settle, noise averaged over ~20. */
#include <math.h>

#include "timing/vsync_methods.h"

#define PLL_ALPHA 0.1
#define PLL_BETA (PLL_ALPHA * PLL_ALPHA / (2.0 - PLL_ALPHA))

static void pll_reset(vsync_method_state *st, double nominal_period_ticks)
{
    st->pll = (vsync_pll_state){0, 0, 0, 0.0, nominal_period_ticks, nominal_period_ticks};
}

static void pll_update(vsync_method_state *st, uint64_t id, uint64_t ticks)
{
    vsync_pll_state *p = &st->pll;
    if (!p->has) {
        p->has = 1;
        p->id = id;
        p->ticks = ticks;
        p->frac = 0;
        return;
    }
    double gap = vsync_did(id, p->id);
    if (gap <= 0) return;
    double pred = p->frac + gap * p->period_ticks;  /* relative to p->ticks */
    double meas = (double)(int64_t)(ticks - p->ticks);
    double e = meas - pred;
    double phase = pred + PLL_ALPHA * e;
    p->period_ticks += PLL_BETA * e / gap;
    /* A panel is within 0.1 % of its EDID rate; a loop outside 1 % has been
     * fed garbage (vsync.c restarts it on steps, this is the backstop). */
    if (!(fabs(p->period_ticks - p->nominal_ticks) <= 0.01 * p->nominal_ticks))
        p->period_ticks = p->nominal_ticks;
    /* Move the reference to this frame, keeping the integer part exact. */
    double whole = floor(phase);
    p->ticks += (uint64_t)(int64_t)whole;
    p->frac = phase - whole;
    p->id = id;
}

static double pll_predict_rel(const vsync_method_state *st, uint64_t id, uint64_t *base)
{
    *base = st->pll.ticks;
    return st->pll.frac + vsync_did(id, st->pll.id) * st->pll.period_ticks;
}

static double pll_period(const vsync_method_state *st) { return st->pll.period_ticks; }

const vsync_method_ops vsync_pll_ops = {"pll", pll_reset, pll_update, pll_predict_rel,
                                        pll_period};
