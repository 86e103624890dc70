/* clock front end: anchoring, re-anchoring on resets and suspends, the
 * monotone/causal output rule and the queries. The estimators live in
 * clock_{last,window,fit,kalman}.c behind clock_method_ops. */
#include <math.h>
#include <string.h>

#include "timing/clock.h"

static const clock_method_ops *clock_ops_of(clock_method m)
{
    switch (m) {
    case CLOCK_METHOD_LAST: return &clock_last_ops;
    case CLOCK_METHOD_WINDOW_MIN: return &clock_window_ops;
    case CLOCK_METHOD_KALMAN: return &clock_kalman_ops;
    case CLOCK_METHOD_ENVELOPE_FIT:
    case CLOCK_METHOD_DEFAULT:
    default: return &clock_fit_ops;
    }
}

const char *clock_method_name(clock_method m)
{
    if (m == CLOCK_METHOD_DEFAULT) return "default";
    return clock_ops_of(m)->name;
}

void clock_init(clock_est *c, const clock_config *cfg)
{
    memset(c, 0, sizeof *c);
    if (cfg) c->cfg = *cfg;
    if (c->cfg.method <= CLOCK_METHOD_DEFAULT || c->cfg.method >= CLOCK_METHOD_COUNT)
        c->cfg.method = CLOCK_METHOD_ENVELOPE_FIT;
    if (c->cfg.min_delay_ns == 0)
        c->cfg.min_delay_ns = CLOCK_MIN_DELAY_DEFAULT_NS;
    else if (c->cfg.min_delay_ns < 0)
        c->cfg.min_delay_ns = 0;
    if (c->cfg.suspend_gap_ns <= 0) c->cfg.suspend_gap_ns = CLOCK_SUSPEND_GAP_DEFAULT_NS;
    if (c->cfg.step_ns <= 0) c->cfg.step_ns = CLOCK_STEP_DEFAULT_NS;
    c->ops = clock_ops_of(c->cfg.method);
    c->ops->reset(&c->st);
}

/* Device ns since the anchor, signed (ticks before the anchor are negative). */
static int64_t clock_x_ns(const clock_est *c, uint64_t ticks)
{
    return clock_dticks_to_ns((int64_t)(ticks - c->anchor_ticks));
}

/* The envelope's y at x, finite by construction (a method's line is built
 * from finite inputs; a non-finite one falls back to the reference). */
static double clock_yhat(const clock_line *l, double x_ns)
{
    double y = l->y_ref_ns + l->skew * (x_ns - l->x_ref_ns);
    return isfinite(y) ? y : (isfinite(l->y_ref_ns) ? l->y_ref_ns : 0.0);
}

static int64_t clock_map(const clock_est *c, int64_t x_ns)
{
    return c->anchor_host_ns + x_ns + (int64_t)llround(clock_yhat(&c->line, (double)x_ns)) -
           c->cfg.min_delay_ns;
}

static void clock_anchor(clock_est *c, uint64_t ticks, int64_t arrival_ns)
{
    c->anchor_ticks = ticks;
    c->anchor_host_ns = arrival_ns;
    c->ops->reset(&c->st);
    c->high_run = 0;
    c->epoch++;
    c->events |= CLOCK_EVENT_ANCHOR;
}

int64_t clock_update(clock_est *c, uint64_t ticks, int64_t arrival_ns, uint32_t *events)
{
    c->events = 0;
    if (!c->started) {
        clock_anchor(c, ticks, arrival_ns);
    } else if (ticks < c->last_ticks) {
        c->resets++;
        c->events |= CLOCK_EVENT_RESET;
        clock_anchor(c, ticks, arrival_ns);
    } else if (arrival_ns - c->last_arrival_ns > c->cfg.suspend_gap_ns) {
        c->suspends++;
        c->events |= CLOCK_EVENT_SUSPEND;
        clock_anchor(c, ticks, arrival_ns);
    } else {
        /* Below the line by more than step_ns is impossible for a delay
         * (the line is the least delay seen); far above it for a long run
         * means the host clock moved ahead of the device's. Either way the
         * old relation no longer holds. */
        double x = (double)clock_x_ns(c, ticks);
        double r = (double)(arrival_ns - c->anchor_host_ns) - x - clock_yhat(&c->line, x);
        int step = 0;
        if (r < -(double)c->cfg.step_ns) {
            step = 1;
        } else if (r > (double)c->cfg.step_ns) {
            step = ++c->high_run >= CLOCK_STEP_RUN;
        } else {
            c->high_run = 0;
        }
        if (step) {
            c->steps++;
            c->events |= CLOCK_EVENT_STEP;
            clock_anchor(c, ticks, arrival_ns);
        }
    }
    c->started = 1;
    c->samples++;
    c->last_ticks = ticks;
    c->last_arrival_ns = arrival_ns;

    int64_t x_ns = clock_x_ns(c, ticks);
    c->ops->update(&c->st, (double)x_ns, (double)(arrival_ns - c->anchor_host_ns - x_ns));
    c->line = c->ops->line(&c->st);

    /* A sample cannot be taken after it arrived (less the floor), and the
     * caller integrates dt between samples: never hand back an earlier time
     * than last time. arrival is monotone, so the two bounds never cross. */
    int64_t out = clock_map(c, x_ns);
    int64_t latest = arrival_ns - c->cfg.min_delay_ns;
    if (out > latest) {
        out = latest;
        c->events |= CLOCK_EVENT_CLAMPED;
    }
    if (c->samples > 1 && out < c->last_out_ns) {
        out = c->last_out_ns;
        c->events |= CLOCK_EVENT_CLAMPED;
    }
    if (c->events & CLOCK_EVENT_CLAMPED) c->clamped++;
    c->last_out_ns = out;
    if (events) *events = c->events;
    return out;
}

int clock_to_host_ns(const clock_est *c, uint64_t ticks, int64_t *host_ns)
{
    if (!c->started) {
        *host_ns = 0;
        return -1;
    }
    *host_ns = clock_map(c, clock_x_ns(c, ticks));
    return 0;
}

int clock_host_to_ticks(const clock_est *c, int64_t host_ns, uint64_t *ticks)
{
    if (!c->started) {
        *ticks = 0;
        return -1;
    }
    /* host - anchor + d_min = x + y_ref + s (x - x_ref)  =>  solve for x. */
    const clock_line *l = &c->line;
    double h = (double)(host_ns - c->anchor_host_ns + c->cfg.min_delay_ns);
    double x = (h - l->y_ref_ns + l->skew * l->x_ref_ns) / (1.0 + l->skew);
    if (!isfinite(x)) x = h;
    if (x > 9.0e18) x = 9.0e18;
    if (x < -9.0e18) x = -9.0e18;
    int64_t dt = clock_dns_to_ticks((int64_t)llround(x));
    if (dt < 0 && (uint64_t)(-dt) > c->anchor_ticks)
        *ticks = 0;
    else
        *ticks = c->anchor_ticks + (uint64_t)dt;
    return 0;
}

void clock_get_status(const clock_est *c, clock_status *out)
{
    memset(out, 0, sizeof *out);
    out->ready = c->started;
    out->epoch = c->epoch;
    out->skew_ppm = c->started ? c->line.skew * 1e6 : 0.0;
    if (c->started) out->offset_ns = clock_map(c, -clock_ticks_to_ns(c->anchor_ticks));
    out->samples = c->samples;
    out->resets = c->resets;
    out->suspends = c->suspends;
    out->steps = c->steps;
    out->clamped = c->clamped;
}
