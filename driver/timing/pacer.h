/*
 * pacer: running-start frame pacing for the compositor and the OpenXR layer
 * (xrWaitFrame): when to wake the app for a frame, which vblank the frame
 * targets, and when its photons will show.
 *
 * Model
 *   need = cpu + gpu + margin, with cpu and gpu the app's recent times made
 *   pessimistic (EWMA mean + 2 x EWMA absolute deviation, gain 1/8) and
 *   margin the running-start margin (default 2 ms: room for the compositor's
 *   own pass and for a late wake). The frame for vblank n must start by
 *       wake(n) = vsync(n) - need.
 *   The target is the first vblank n after the previous target with
 *   wake(n) + tolerance >= now: a wake late by less than `tolerance`
 *   (default margin/2) still makes its vblank out of the margin.
 *   The frame's display time is vsync_photon_host_ns(n): the middle of its
 *   flash (vsync.h). A late frame is never given a display time it can no
 *   longer make: it is re-targeted (the next frame stays on the right side
 *   of vsync) and the vblanks given up are counted, instead of the schedule
 *   drifting by the lateness.
 *
 * Waiting
 *   clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to spin_ns (200 us)
 *   before the wake, then a spin on the clock: the sleep's wake-up latency
 *   (tens of us, sometimes ms) lands in the spin instead of in the frame.
 *   Every wake's lateness (woke - wake) goes into a 1 us histogram.
 *   Time is injectable (now and sleep_until): tests run a fake clock.
 *
 * Units: host ns (int64_t). Thread rules: one pacer per frame loop, used
 * from one thread; vsync and clock are read, not written, so the caller
 * serialises them against their updates. Cost: a plan is O(1); a wait
 * costs its sleep plus at most spin_ns of CPU.
 */
#ifndef HMD_TIMING_PACER_H
#define HMD_TIMING_PACER_H

#include <stdint.h>

#include "timing/clock.h"
#include "timing/vsync.h"

typedef int64_t (*pacer_now_fn)(void *user);
typedef void (*pacer_sleep_fn)(void *user, int64_t until_ns);

#define PACER_DEFAULT_MARGIN_NS 2000000LL
#define PACER_DEFAULT_SPIN_NS 200000LL
#define PACER_HIST_BINS 8192 /* 1 us each; later wakes go to the last */

/* Zero is the default for every field. */
typedef struct pacer_config {
    int64_t margin_ns;           /* running-start margin; 0: 2 ms */
    int64_t spin_ns;             /* spin before a wake; 0: 200 us; < 0: no spin */
    int64_t tolerance_ns;        /* lateness that still makes the vblank; 0: margin/2 */
    pacer_now_fn now;            /* NULL: CLOCK_MONOTONIC */
    pacer_sleep_fn sleep_until;  /* NULL: clock_nanosleep TIMER_ABSTIME */
    void *user;
} pacer_config;

typedef struct pacer_frame {
    uint64_t frame_id;           /* the target vblank */
    int64_t vsync_ns;            /* its predicted host time */
    int64_t display_ns;          /* photon middle of the frame */
    int64_t wake_ns;             /* when the app starts the frame */
    int64_t woke_ns;             /* when pacer_wait returned (0 from pacer_plan) */
    int64_t late_ns;             /* woke - wake of the final wake */
    int64_t need_ns;             /* cpu + gpu + margin used */
    uint64_t skipped;            /* vblanks between the previous target and this one */
    int phase_known;             /* 0: nominal grid, see vsync.h */
} pacer_frame;

typedef struct pacer_stats {
    uint64_t wakes;              /* including re-targeted ones */
    uint64_t frames;             /* pacer_wait calls */
    uint64_t late_wakes;         /* later than tolerance: re-targeted */
    uint64_t skipped;            /* vblanks given up */
    int64_t late_p50_ns, late_p90_ns, late_p99_ns, late_max_ns;
    double late_mean_ns;
} pacer_stats;

typedef struct pacer {
    pacer_config cfg;            /* resolved */
    int has_target;
    uint64_t last_target;
    int64_t last_vsync_ns;   /* host time of the last target's vblank */
    int has_app;
    double cpu_ns, cpu_dev_ns, gpu_ns, gpu_dev_ns;
    uint64_t wakes, frames, late_wakes, skipped;
    int64_t late_max_ns;
    double late_sum_ns;
    uint32_t hist[PACER_HIST_BINS];
} pacer;

void pacer_init(pacer *p, const pacer_config *cfg);
/* The app's measured times of its last frame (CPU submit, GPU execution). */
void pacer_report_app(pacer *p, int64_t cpu_ns, int64_t gpu_ns);
int64_t pacer_need_ns(const pacer *p);
/* Plans the next frame as of now_ns without waiting or committing. */
void pacer_plan(const pacer *p, const vsync_est *v, const clock_est *clock, int64_t now_ns,
                pacer_frame *f);
/* Plans, waits until the wake, re-targets when the wake came too late,
 * commits the target and records the lateness. */
void pacer_wait(pacer *p, const vsync_est *v, const clock_est *clock, pacer_frame *f);
void pacer_get_stats(const pacer *p, pacer_stats *out);

#endif
