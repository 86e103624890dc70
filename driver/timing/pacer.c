/* Running-start pacing (pacer.h): the plan, the precise wait, the stats. */
#include <errno.h>
#include <math.h>
#include <string.h>
#include <time.h>

#include "timing/pacer.h"

#define PACER_APP_GAIN (1.0 / 8.0)

static int64_t pacer_mono_now(void *user)
{
    (void)user;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void pacer_mono_sleep(void *user, int64_t until_ns)
{
    (void)user;
    struct timespec ts = {(time_t)(until_ns / 1000000000LL), (long)(until_ns % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

void pacer_init(pacer *p, const pacer_config *cfg)
{
    memset(p, 0, sizeof *p);
    if (cfg) p->cfg = *cfg;
    if (p->cfg.margin_ns <= 0) p->cfg.margin_ns = PACER_DEFAULT_MARGIN_NS;
    if (p->cfg.spin_ns == 0) p->cfg.spin_ns = PACER_DEFAULT_SPIN_NS;
    if (p->cfg.spin_ns < 0) p->cfg.spin_ns = 0;
    if (p->cfg.tolerance_ns <= 0) p->cfg.tolerance_ns = p->cfg.margin_ns / 2;
    if (!p->cfg.now) p->cfg.now = pacer_mono_now;
    if (!p->cfg.sleep_until) p->cfg.sleep_until = pacer_mono_sleep;
}

static void pacer_ewma(double *mean, double *dev, double x)
{
    double e = x - *mean;
    *mean += PACER_APP_GAIN * e;
    *dev += PACER_APP_GAIN * ((e < 0 ? -e : e) - *dev);
}

void pacer_report_app(pacer *p, int64_t cpu_ns, int64_t gpu_ns)
{
    if (cpu_ns < 0) cpu_ns = 0;
    if (gpu_ns < 0) gpu_ns = 0;
    if (!p->has_app) {
        p->has_app = 1;
        p->cpu_ns = (double)cpu_ns;
        p->gpu_ns = (double)gpu_ns;
        p->cpu_dev_ns = p->gpu_dev_ns = 0;
        return;
    }
    pacer_ewma(&p->cpu_ns, &p->cpu_dev_ns, (double)cpu_ns);
    pacer_ewma(&p->gpu_ns, &p->gpu_dev_ns, (double)gpu_ns);
}

int64_t pacer_need_ns(const pacer *p)
{
    double app = p->has_app ? p->cpu_ns + 2 * p->cpu_dev_ns + p->gpu_ns + 2 * p->gpu_dev_ns : 0;
    return (int64_t)app + p->cfg.margin_ns;
}

void pacer_plan(const pacer *p, const vsync_est *v, const clock_est *clock, int64_t now_ns,
                pacer_frame *f)
{
    memset(f, 0, sizeof *f);
    int64_t need = pacer_need_ns(p);
    /* The newest vblank whose wake would already be too late is at or
     * before now + need - tolerance; the target is the one after it. */
    uint64_t m;
    int64_t since;
    vsync_at_host_ns(v, clock, now_ns + need - p->cfg.tolerance_ns, &m, &since);
    uint64_t n = m + 1;
    int64_t vs;
    int rc = vsync_predict_host_ns(v, clock, n, &vs);
    /* Never the same vblank twice, judged by time, not by id: the vsync
     * estimator renumbers its frames when it first locks on or after a
     * reset, and an id-based rule would then aim minutes ahead. */
    double period = vsync_period_host_ns(v, clock);
    for (int guard = 0; p->has_target && (double)(vs - p->last_vsync_ns) < period / 2 && guard < 1000;
         guard++) {
        n++;
        rc = vsync_predict_host_ns(v, clock, n, &vs);
    }
    /* The grid and the mapping round apart by a few ns: never plan a frame
     * whose wake is already too late. */
    for (int guard = 0; vs - need + p->cfg.tolerance_ns < now_ns && guard < 1000; guard++) {
        n++;
        rc = vsync_predict_host_ns(v, clock, n, &vs);
    }
    f->frame_id = n;
    f->vsync_ns = vs;
    f->need_ns = need;
    f->wake_ns = vs - need;
    int rc2 = vsync_photon_host_ns(v, clock, n, &f->display_ns);
    f->phase_known = rc == VSYNC_OK && rc2 == VSYNC_OK;
    double gap = p->has_target ? (double)(vs - p->last_vsync_ns) / period : 1;
    f->skipped = gap > 1.5 ? (uint64_t)llround(gap) - 1 : 0;
}

static void pacer_record(pacer *p, int64_t late_ns)
{
    int64_t us = late_ns > 0 ? late_ns / 1000 : 0;
    if (us >= PACER_HIST_BINS) us = PACER_HIST_BINS - 1;
    p->hist[us]++;
    p->wakes++;
    p->late_sum_ns += (double)late_ns;
    if (p->wakes == 1 || late_ns > p->late_max_ns) p->late_max_ns = late_ns;
}

void pacer_wait(pacer *p, const vsync_est *v, const clock_est *clock, pacer_frame *f)
{
    int64_t now = p->cfg.now(p->cfg.user);
    pacer_plan(p, v, clock, now, f);
    int64_t late;
    for (;;) {
        if (f->wake_ns - now > p->cfg.spin_ns)
            p->cfg.sleep_until(p->cfg.user, f->wake_ns - p->cfg.spin_ns);
        while ((now = p->cfg.now(p->cfg.user)) < f->wake_ns) {
        }
        late = now - f->wake_ns;
        pacer_record(p, late);
        if (late <= p->cfg.tolerance_ns) break;
        /* Too late for this vblank: give it up cleanly and aim at the next
         * one that can still be made, from the time we actually woke. */
        p->late_wakes++;
        pacer_plan(p, v, clock, now, f);
    }
    f->woke_ns = now;
    f->late_ns = late;
    p->skipped += f->skipped;
    p->frames++;
    p->has_target = 1;
    p->last_target = f->frame_id;
    p->last_vsync_ns = f->vsync_ns;
}

static int64_t pacer_percentile(const pacer *p, double q)
{
    if (!p->wakes) return 0;
    uint64_t want = (uint64_t)(q * (double)p->wakes);
    if (want < 1) want = 1;
    uint64_t acc = 0;
    for (int i = 0; i < PACER_HIST_BINS; i++) {
        acc += p->hist[i];
        if (acc >= want) {
            if (i == PACER_HIST_BINS - 1) return p->late_max_ns;
            /* The bin's middle, capped by the largest seen. */
            int64_t mid = (int64_t)i * 1000 + 500;
            return mid < p->late_max_ns ? mid : p->late_max_ns;
        }
    }
    return p->late_max_ns;
}

void pacer_get_stats(const pacer *p, pacer_stats *out)
{
    memset(out, 0, sizeof *out);
    out->wakes = p->wakes;
    out->frames = p->frames;
    out->late_wakes = p->late_wakes;
    out->skipped = p->skipped;
    out->late_p50_ns = pacer_percentile(p, 0.50);
    out->late_p90_ns = pacer_percentile(p, 0.90);
    out->late_p99_ns = pacer_percentile(p, 0.99);
    out->late_max_ns = p->late_max_ns;
    out->late_mean_ns = p->wakes ? p->late_sum_ns / (double)p->wakes : 0;
}
