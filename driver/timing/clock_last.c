/* LAST: the offset of the newest sample. Its error is that sample's whole
 * queueing delay; it is the baseline the other methods are charted against. */
#include <string.h>

#include "timing/clock_methods.h"

static void last_reset(clock_method_state *st) { memset(&st->last, 0, sizeof st->last); }

static void last_update(clock_method_state *st, double x_ns, double y_ns)
{
    st->last.x_ns = x_ns;
    st->last.y_ns = y_ns;
    st->last.has = 1;
}

static clock_line last_line(const clock_method_state *st)
{
    return (clock_line){st->last.x_ns, st->last.y_ns, 0.0};
}

const clock_method_ops clock_last_ops = {"last", last_reset, last_update, last_line};
