/* vsync front end: the vblank counter, resets and re-phasing, host-time
 * queries and the photon model. Predictors: vsync_{last,fit,pll}.c. */
#include <math.h>
#include <string.h>

#include "timing/vsync.h"

static const vsync_method_ops *vsync_ops_of(vsync_estimator e)
{
    switch (e) {
    case VSYNC_EST_LAST: return &vsync_last_ops;
    case VSYNC_EST_PLL: return &vsync_pll_ops;
    case VSYNC_EST_FIT:
    case VSYNC_EST_DEFAULT:
    default: return &vsync_fit_ops;
    }
}

const char *vsync_estimator_name(vsync_estimator e)
{
    if (e == VSYNC_EST_DEFAULT) return "default";
    return vsync_ops_of(e)->name;
}

void vsync_init(vsync_est *v, const vsync_config *cfg)
{
    memset(v, 0, sizeof *v);
    if (cfg) v->cfg = *cfg;
    if (!(v->cfg.refresh_hz > 0) || !isfinite(v->cfg.refresh_hz) || v->cfg.refresh_hz > 1000)
        v->cfg.refresh_hz = VSYNC_DEFAULT_REFRESH_HZ;
    if (!(v->cfg.persistence_s > 0) || !isfinite(v->cfg.persistence_s)) v->cfg.persistence_s = 0;
    if (v->cfg.flash_ns <= 0) v->cfg.flash_ns = VSYNC_DEFAULT_FLASH_NS;
    if (v->cfg.stale_ns <= 0) v->cfg.stale_ns = VSYNC_DEFAULT_STALE_NS;
    if (v->cfg.estimator <= VSYNC_EST_DEFAULT || v->cfg.estimator >= VSYNC_EST_COUNT)
        v->cfg.estimator = VSYNC_EST_FIT;
    v->ops = vsync_ops_of(v->cfg.estimator);
    v->nominal_period_ticks = (double)CLOCK_TICK_HZ / v->cfg.refresh_hz;
    v->nominal_period_ns = (int64_t)llround(1e9 / v->cfg.refresh_hz);
    v->ops->reset(&v->st, v->nominal_period_ticks);
}

/* Predicted ticks of a frame, as a signed offset from a base tick, rounded. */
static uint64_t vsync_pred_ticks(const vsync_est *v, uint64_t frame_id)
{
    uint64_t base;
    double rel = v->ops->predict_rel(&v->st, frame_id, &base);
    if (!isfinite(rel)) rel = 0;
    int64_t r = (int64_t)llround(rel);
    if (r < 0 && (uint64_t)(-r) > base) return 0;
    return base + (uint64_t)r;
}

static int64_t vsync_floor_ns(const clock_est *clock)
{
    return clock ? clock->cfg.min_delay_ns : CLOCK_MIN_DELAY_DEFAULT_NS;
}

/* Host ns of a device tick: through the clock, or from the newest report's
 * arrival before the clock has a sample. */
static int64_t vsync_ticks_host(const vsync_est *v, const clock_est *clock, uint64_t ticks)
{
    int64_t h;
    if (clock && clock_to_host_ns(clock, ticks, &h) == 0) return h;
    return v->last_arrival_ns - vsync_floor_ns(clock) +
           clock_dticks_to_ns((int64_t)(ticks - v->last_ticks));
}

static uint64_t vsync_host_to_ticks(const vsync_est *v, const clock_est *clock, int64_t host_ns)
{
    uint64_t t;
    if (clock && clock_host_to_ticks(clock, host_ns, &t) == 0) return t;
    int64_t d = clock_dns_to_ticks(host_ns - (v->last_arrival_ns - vsync_floor_ns(clock)));
    if (d < 0 && (uint64_t)(-d) > v->last_ticks) return 0;
    return v->last_ticks + (uint64_t)d;
}

double vsync_period_host_ns(const vsync_est *v, const clock_est *clock)
{
    if (!v->started) return (double)v->nominal_period_ns;
    double p = v->ops->period(&v->st) * (1e9 / (double)CLOCK_TICK_HZ);
    if (clock && clock->started) p *= 1.0 + clock->line.skew;
    return isfinite(p) && p > 0 ? p : (double)v->nominal_period_ns;
}

/* The reports' lower envelope of arrival - ns(ticks), a min over the
 * current and the previous second (so 100 ppm of skew moves it < 0.2 ms). */
static void vsync_env_reset(vsync_est *v, uint64_t ticks, int64_t arrival_ns)
{
    v->env_cur_ns = v->env_prev_ns = arrival_ns - clock_ticks_to_ns(ticks);
    v->env_start_ns = arrival_ns;
}

static void vsync_env_add(vsync_est *v, uint64_t ticks, int64_t arrival_ns)
{
    int64_t o = arrival_ns - clock_ticks_to_ns(ticks);
    if (arrival_ns - v->env_start_ns >= 1000000000LL) {
        v->env_prev_ns = v->env_cur_ns;
        v->env_cur_ns = o;
        v->env_start_ns = arrival_ns;
    } else if (o < v->env_cur_ns) {
        v->env_cur_ns = o;
    }
}

static int vsync_consistent(const vsync_est *v, uint64_t ticks, int64_t arrival_ns)
{
    int64_t env = v->env_cur_ns < v->env_prev_ns ? v->env_cur_ns : v->env_prev_ns;
    int64_t r = arrival_ns - clock_ticks_to_ns(ticks) - env;
    return r >= -VSYNC_AHEAD_NS && r <= VSYNC_MAX_DELAY_NS;
}

static void vsync_restart(vsync_est *v, uint64_t ticks)
{
    v->ops->reset(&v->st, v->nominal_period_ticks);
    v->ops->update(&v->st, v->frame_id, ticks);
}

uint64_t vsync_update(vsync_est *v, const clock_est *clock, uint64_t ticks, int64_t arrival_ns)
{
    v->events = 0;
    v->reports++;
    if (!v->started) {
        v->started = 1;
        v->frame_id = 0;
        v->last_ticks = ticks;
        v->last_arrival_ns = arrival_ns;
        vsync_restart(v, ticks);
        vsync_env_reset(v, ticks, arrival_ns);
        v->events = VSYNC_EVENT_FIRST;
        return 0;
    }
    int64_t host_gap = arrival_ns - v->last_arrival_ns;
    int by_host = ticks < v->last_ticks || !vsync_consistent(v, ticks, arrival_ns);
    double period = v->ops->period(&v->st);
    if (by_host) {
        /* The tick domain changed: count by host time, never backwards. */
        double n = host_gap > 0 ? floor((double)host_gap / vsync_period_host_ns(v, clock) + 0.5) : 1;
        uint64_t step = n >= 1 ? (uint64_t)n : 1;
        v->frame_id += step;
        v->lost += step - 1;
        v->resets++;
        v->events |= VSYNC_EVENT_RESET;
        vsync_restart(v, ticks);
        vsync_env_reset(v, ticks, arrival_ns);
    } else {
        vsync_env_add(v, ticks, arrival_ns);
        uint64_t pred_last = vsync_pred_ticks(v, v->frame_id);
        double d = ticks >= pred_last ? (double)(ticks - pred_last) : -(double)(pred_last - ticks);
        double n = floor(d / period + 0.5);
        double res = d - n * period;
        if (fabs(res) > period / 4) {
            /* Off the grid: the panel re-synced. Count by the raw gap. */
            double m = floor((double)(ticks - v->last_ticks) / period + 0.5);
            uint64_t step = m >= 1 ? (uint64_t)m : 1;
            v->frame_id += step;
            v->lost += step - 1;
            v->rephases++;
            v->events |= VSYNC_EVENT_REPHASE;
            vsync_restart(v, ticks);
        } else if (n < 1) {
            v->duplicates++;
            v->events |= VSYNC_EVENT_DUPLICATE;
            return v->frame_id;
        } else {
            uint64_t step = (uint64_t)n;
            if (step > 1) {
                v->lost += step - 1;
                v->events |= VSYNC_EVENT_LOST;
            }
            v->frame_id += step;
            v->ops->update(&v->st, v->frame_id, ticks);
        }
    }
    v->last_ticks = ticks;
    v->last_arrival_ns = arrival_ns;
    return v->frame_id;
}

int vsync_predict_ticks(const vsync_est *v, uint64_t frame_id, uint64_t *ticks)
{
    if (!v->started) {
        *ticks = 0;
        return VSYNC_PHASE_UNKNOWN;
    }
    *ticks = vsync_pred_ticks(v, frame_id);
    return VSYNC_OK;
}

static int vsync_fresh(const vsync_est *v, int64_t host_ns)
{
    return host_ns - v->last_arrival_ns <= v->cfg.stale_ns ? VSYNC_OK : VSYNC_PHASE_UNKNOWN;
}

int vsync_predict_host_ns(const vsync_est *v, const clock_est *clock, uint64_t frame_id,
                          int64_t *host_ns)
{
    if (!v->started) {
        /* Nominal grid, arbitrary origin: host 0 is a vblank. */
        *host_ns = (int64_t)frame_id * v->nominal_period_ns;
        return VSYNC_PHASE_UNKNOWN;
    }
    *host_ns = vsync_ticks_host(v, clock, vsync_pred_ticks(v, frame_id));
    return vsync_fresh(v, *host_ns);
}

int vsync_at_host_ns(const vsync_est *v, const clock_est *clock, int64_t host_ns,
                     uint64_t *frame_id, int64_t *since_ns)
{
    if (!v->started) {
        int64_t p = v->nominal_period_ns;
        int64_t n = host_ns >= 0 ? host_ns / p : 0;
        *frame_id = (uint64_t)n;
        *since_ns = host_ns - n * p;
        return VSYNC_PHASE_UNKNOWN;
    }
    uint64_t t = vsync_host_to_ticks(v, clock, host_ns);
    uint64_t base = vsync_pred_ticks(v, v->frame_id);
    double d = t >= base ? (double)(t - base) : -(double)(base - t);
    double k = floor(d / v->ops->period(&v->st));
    uint64_t n;
    if (k < 0 && -k > (double)v->frame_id)
        n = 0;
    else
        n = k < 0 ? v->frame_id - (uint64_t)(-k) : v->frame_id + (uint64_t)k;
    /* The tick grid and the host mapping round differently: settle on the
     * frame whose host time is the newest at or before host_ns. */
    int64_t h = vsync_ticks_host(v, clock, vsync_pred_ticks(v, n));
    if (h > host_ns && n > 0) {
        n--;
        h = vsync_ticks_host(v, clock, vsync_pred_ticks(v, n));
    } else {
        int64_t h1 = vsync_ticks_host(v, clock, vsync_pred_ticks(v, n + 1));
        if (h1 <= host_ns) {
            n++;
            h = h1;
        }
    }
    *frame_id = n;
    *since_ns = host_ns - h;
    return vsync_fresh(v, host_ns);
}

int64_t vsync_scanout_ns(const vsync_est *v, const clock_est *clock)
{
    double period = vsync_period_host_ns(v, clock);
    double p = v->cfg.persistence_s * 1e9;
    return (int64_t)llround(p > 0 && p < 2 * period ? p : period);
}

int vsync_photon_host_ns(const vsync_est *v, const clock_est *clock, uint64_t frame_id,
                         int64_t *mid_ns)
{
    int64_t h;
    int rc = vsync_predict_host_ns(v, clock, frame_id, &h);
    *mid_ns = h + vsync_scanout_ns(v, clock) + v->cfg.flash_ns / 2;
    return rc;
}

void vsync_get_status(const vsync_est *v, const clock_est *clock, int64_t now_ns,
                      vsync_status *out)
{
    memset(out, 0, sizeof *out);
    out->phase_known = v->started && vsync_fresh(v, now_ns) == VSYNC_OK;
    out->frame_id = v->frame_id;
    out->period_ticks = v->started ? v->ops->period(&v->st) : v->nominal_period_ticks;
    out->refresh_hz = 1e9 / vsync_period_host_ns(v, clock);
    out->reports = v->reports;
    out->lost = v->lost;
    out->duplicates = v->duplicates;
    out->resets = v->resets;
    out->rephases = v->rephases;
}
