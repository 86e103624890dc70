/*
 * clock: maps the headset's unwrapped 48 MHz ticks to host CLOCK_MONOTONIC ns,
 * online, from (ticks, arrival_ns) pairs.
 *
 * Model
 *   A sample taken at device ticks t reaches the host at
 *       arrival = host(t) + d,   d = d_min + q,  q >= 0 (USB queueing, bursts)
 *       host(t) = offset + ns(t)*(1 + skew),     ns(t) = t*125/6
 *   The delay is one-sided, so the truth is the lower envelope of the
 *   (ns(t), arrival - ns(t)) cloud, a straight line whose slope is the skew.
 *   The floor d_min is not observable from one-way timestamps: any constant
 *   in it is indistinguishable from the offset. clock_config.min_delay_ns
 *   states it (default 100 us, the shortest report latency of a full-speed
 *   interrupt endpoint that we model, and the synthesiser's floor); an error
 *   in it is a constant bias of the mapped time, not noise.
 *
 * Methods (clock_method), charted by hmd-bench timing:
 *   LAST         offset of the last sample (error = that sample's delay)
 *   WINDOW_MIN   minimum over a 1 s sliding window, no skew (error grows with
 *                drift: up to skew x 1 s)
 *   ENVELOPE_FIT 32 per-250 ms minima (8 s): least squares, again over the
 *                lower half, then lowered to touch the lowest minimum
 *                (clock_fit.c says why each step)
 *   KALMAN       (offset, skew) Kalman filter fed by 100 ms minima lowered
 *                by their expected bias (exponential delays), with a gate
 *                against minima above the envelope; its bias correction is
 *                wrong for a queueing link, which the 2 ms runs show
 *   DEFAULT (0) is ENVELOPE_FIT: the best p99 in hmd-bench timing at every
 *   jitter, at ~20 ns per sample, and no noise variances to tune that a real
 *   link would break.
 *
 * Robustness (handled here, for every method)
 *   - ticks going backwards (a device reset, when the caller unwraps so), an
 *     arrival gap over suspend_gap_ns (host suspend), or a sample far off the
 *     current line (a reset read as a forward jump by a modular unwrap, or a
 *     step of the host clock) re-anchor the estimate: the method restarts at
 *     the new sample and `epoch` counts up. CLOCK_EVENT_* says which.
 *   - clock_update() returns the sample's host time, never after
 *     arrival - min_delay and never before the previous returned time, so
 *     dt between samples is never negative, even across a re-anchor.
 *   - Bursts, drops and duplicates only add delay or remove points: the
 *     envelope ignores them.
 *
 * Units: ticks (uint64_t, unwrapped), host ns (int64_t CLOCK_MONOTONIC or any
 * host clock), skew in ppm where named _ppm. Nothing returns NaN.
 * Thread rules: one clock_est per device; the caller serialises. Queries are
 * const and may run concurrently with each other (not with an update).
 * Cost: update O(1) amortised (fit: a 33-point refit when a bucket closes or
 * its minimum drops); queries a few multiplies.
 */
#ifndef HMD_TIMING_CLOCK_H
#define HMD_TIMING_CLOCK_H

#include <stdint.h>

#include "timing/clock_methods.h"
#include "timing/clock_ticks.h"

typedef enum clock_method {
    CLOCK_METHOD_DEFAULT = 0,
    CLOCK_METHOD_LAST,
    CLOCK_METHOD_WINDOW_MIN,
    CLOCK_METHOD_ENVELOPE_FIT,
    CLOCK_METHOD_KALMAN,
    CLOCK_METHOD_COUNT
} clock_method;

#define CLOCK_MIN_DELAY_DEFAULT_NS 100000LL
#define CLOCK_MIN_DELAY_NONE (-1) /* min_delay_ns value meaning "0 ns" */
#define CLOCK_SUSPEND_GAP_DEFAULT_NS 500000000LL
#define CLOCK_STEP_DEFAULT_NS 20000000LL
#define CLOCK_STEP_RUN 64 /* samples in a row above the line by step_ns */

/* Zero is the default for every field. */
typedef struct clock_config {
    clock_method method;
    int64_t min_delay_ns;    /* 0: CLOCK_MIN_DELAY_DEFAULT_NS; CLOCK_MIN_DELAY_NONE: 0 */
    int64_t suspend_gap_ns;  /* arrival gap that re-anchors; 0: 500 ms */
    int64_t step_ns;         /* off-line distance that re-anchors; 0: 20 ms */
} clock_config;

/* What the last clock_update() did (bits). */
enum {
    CLOCK_EVENT_ANCHOR = 1u << 0,  /* (re)started at this sample */
    CLOCK_EVENT_RESET = 1u << 1,   /* ticks went backwards: device reset */
    CLOCK_EVENT_SUSPEND = 1u << 2, /* arrival gap over suspend_gap_ns */
    CLOCK_EVENT_STEP = 1u << 3,    /* sample far off the line: relation changed */
    CLOCK_EVENT_CLAMPED = 1u << 4  /* the returned time was clamped (monotone / causal) */
};

typedef struct clock_est {
    clock_config cfg;            /* resolved: no zero defaults left */
    const clock_method_ops *ops;
    clock_method_state st;
    int started;
    uint64_t anchor_ticks;
    int64_t anchor_host_ns;
    clock_line line;             /* cached ops->line() */
    uint64_t last_ticks;
    int64_t last_arrival_ns;
    int64_t last_out_ns;         /* last value clock_update() returned */
    uint32_t high_run;           /* samples in a row above the line by step_ns */
    uint32_t events;             /* CLOCK_EVENT_* of the last update */
    uint32_t epoch;              /* re-anchors so far (0 before the first sample) */
    uint64_t samples, resets, suspends, steps, clamped;
} clock_est;

/* A snapshot for diagnostics and the public API. */
typedef struct clock_status {
    int ready;                   /* at least one sample */
    uint32_t epoch;
    double skew_ppm;             /* estimated (host ns per device ns - 1) * 1e6 */
    int64_t offset_ns;           /* host ns at device tick 0 of the current epoch */
    uint64_t samples, resets, suspends, steps, clamped;
} clock_status;

void clock_init(clock_est *c, const clock_config *cfg); /* cfg NULL: defaults */
const char *clock_method_name(clock_method m);

/* Feeds one sample (its first arrival). Returns its host time (see the
 * monotone/causal rule above); *events (may be NULL) gets CLOCK_EVENT_*. */
int64_t clock_update(clock_est *c, uint64_t ticks, int64_t arrival_ns, uint32_t *events);

/* Host ns of any device tick on the current line (extrapolated outside the
 * data; unclamped). Returns 0 on success, -1 before the first sample (then
 * *host_ns = 0). */
int clock_to_host_ns(const clock_est *c, uint64_t ticks, int64_t *host_ns);
/* Inverse: the device tick (current epoch) at host_ns; 0 or -1 as above.
 * Host times before the epoch's tick 0 give tick 0. */
int clock_host_to_ticks(const clock_est *c, int64_t host_ns, uint64_t *ticks);

void clock_get_status(const clock_est *c, clock_status *out);

#endif
