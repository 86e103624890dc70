/* LAST: newest vsync + (id - newest id) nominal periods. The baseline: its
 * error grows with the horizon by the nominal period's error (the EDID's
 * rounding and the two crystals' drift, ~1 us per frame at 100 ppm). */
#include "timing/vsync_methods.h"

static void last_reset(vsync_method_state *st, double nominal_period_ticks)
{
    st->last = (vsync_last_state){0, 0, nominal_period_ticks};
}

static void last_update(vsync_method_state *st, uint64_t id, uint64_t ticks)
{
    st->last.id = id;
    st->last.ticks = ticks;
}

static double last_predict_rel(const vsync_method_state *st, uint64_t id, uint64_t *base)
{
    *base = st->last.ticks;
    return vsync_did(id, st->last.id) * st->last.period_ticks;
}

static double last_period(const vsync_method_state *st) { return st->last.period_ticks; }

const vsync_method_ops vsync_last_ops = {"last_nominal", last_reset, last_update,
                                         last_predict_rel, last_period};
