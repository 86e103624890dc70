/*
 * vsync: the vblank counter, the panel period and phase, and predicted vsync
 * and photon times, from the 0xfe vsync entries (PROTOCOL.md 5).
 *
 * Counter
 *   frame_id 0 is the first vsync seen. Each later report advances it by the
 *   number of periods elapsed, round((ticks - last_ticks) / period), so
 *   vblanks whose report was lost are counted. A zero step is a duplicate
 *   (ignored). Exact while the period error times the gap stays under half a
 *   period: with the fitted period (error ~1e-6) that is hours of lost
 *   reports; with the nominal one (100 ppm) still ~55 s.
 *   When ticks go backwards (device reset) or disagree with the arrival
 *   times (a reset read as a forward jump, a host suspend), the count
 *   continues from host time instead,
 *   round(arrival gap / period), at least 1, and the predictor restarts: the
 *   counter never goes backwards. A step off the period grid by more than a
 *   quarter period (the panel re-synced) re-phases the same way.
 *   "Disagree" uses the reports' own lower envelope of arrival - ns(ticks)
 *   (minimum over the last 1-2 s): a report is consistent when it sits at
 *   most VSYNC_AHEAD_NS below it (a delay cannot be negative) and at most
 *   VSYNC_MAX_DELAY_NS above it (a burst may hold a report for tens of ms).
 *
 * Predictors (vsync_estimator), charted by hmd-bench timing:
 *   LAST   newest vsync + nominal periods (from refresh_hz)
 *   FIT    least squares of ticks vs frame id over the last 128 vsyncs
 *   PLL    alpha-beta loop on phase and period
 *   DEFAULT (0) is FIT: it measures the period instead of trusting the EDID,
 *   and has the lowest p99 over a 1 s horizon in the bench.
 *
 * Host time
 *   Predicted device ticks go to host ns through the clock (clock.h). Before
 *   the clock has a sample, the newest vsync's arrival stands in for its
 *   host time (less the clock's floor delay).
 *
 * Phase unknown
 *   With no vsync report (display off, the real captures) the period is the
 *   nominal one and the phase is unknown: frames are laid on a grid with
 *   vblank n at n * period_ns of host time (an arbitrary origin), and every
 *   query returns VSYNC_PHASE_UNKNOWN so callers can say so. The same holds
 *   for any time more than stale_ns past the newest report.
 *
 * Photon model (a low-persistence global panel, PROTOCOL.md 5)
 *   Frame n is scanned out after vsync n; when scan-out ends all pixels light
 *   together for flash_ns (about 2 ms). So
 *       photon_start(n) = vsync(n) + scanout_ns,  photon_mid = start + flash_ns/2,
 *   and the pose to render for frame n is the one at photon_mid.
 *   scanout_ns: the config's device.persistence when it is plausible (0 <
 *   persistence < 2 periods), else one period. device.persistence cannot be
 *   the flash (the Vive's 0.01111 s is a whole 90 Hz frame, not ~2 ms): we
 *   take it as the vsync-to-light time, which is what a frame-long value can
 *   mean on a panel that lights after scan-out. flash_ns: 2 ms by default
 *   (the doc's figure; no config key states it).
 *
 * Units: ticks (uint64_t), host ns (int64_t), seconds only where named _s.
 * Thread rules: one per device, the caller serialises; queries are const.
 * Cost: update O(1) (FIT: +O(128) every 128 updates); queries O(1).
 */
#ifndef HMD_TIMING_VSYNC_H
#define HMD_TIMING_VSYNC_H

#include <stdint.h>

#include "timing/clock.h"
#include "timing/vsync_methods.h"

typedef enum vsync_estimator {
    VSYNC_EST_DEFAULT = 0,
    VSYNC_EST_LAST,
    VSYNC_EST_FIT,
    VSYNC_EST_PLL,
    VSYNC_EST_COUNT
} vsync_estimator;

#define VSYNC_DEFAULT_REFRESH_HZ 90.0
#define VSYNC_DEFAULT_FLASH_NS 2000000LL
#define VSYNC_DEFAULT_STALE_NS 10000000000LL
#define VSYNC_AHEAD_NS 20000000LL     /* ticks ahead of arrivals by this: reset */
#define VSYNC_MAX_DELAY_NS 250000000LL /* a report later than this: reset */

/* Zero is the default for every field. */
typedef struct vsync_config {
    double refresh_hz;        /* nominal, from EDID or the variant; <= 0: 90 Hz */
    double persistence_s;     /* config device.persistence; 0: absent */
    int64_t flash_ns;         /* 0: 2 ms */
    int64_t stale_ns;         /* 0: 10 s */
    vsync_estimator estimator;
} vsync_config;

/* Query results. */
enum {
    VSYNC_OK = 0,
    VSYNC_PHASE_UNKNOWN = 1   /* answered from the nominal grid or a stale model */
};

/* What the last vsync_update() did (bits). */
enum {
    VSYNC_EVENT_FIRST = 1u << 0,
    VSYNC_EVENT_LOST = 1u << 1,      /* vblanks were counted without a report */
    VSYNC_EVENT_DUPLICATE = 1u << 2, /* same vblank again: ignored */
    VSYNC_EVENT_RESET = 1u << 3,     /* ticks went back or disagreed with arrival */
    VSYNC_EVENT_REPHASE = 1u << 4    /* off the period grid: predictor restarted */
};

typedef struct vsync_est {
    vsync_config cfg;                /* resolved */
    const vsync_method_ops *ops;
    vsync_method_state st;
    double nominal_period_ticks;
    int64_t nominal_period_ns;
    int started;
    uint64_t frame_id;               /* of the newest vsync */
    uint64_t last_ticks;
    int64_t last_arrival_ns;
    uint32_t events;                 /* VSYNC_EVENT_* of the last update */
    int64_t env_cur_ns, env_prev_ns; /* min of arrival - ns(ticks): this and the last second */
    int64_t env_start_ns;            /* arrival that opened env_cur_ns */
    uint64_t reports, lost, duplicates, resets, rephases;
} vsync_est;

typedef struct vsync_status {
    int phase_known;                 /* 0: nominal grid, arbitrary phase */
    uint64_t frame_id;               /* newest counted vblank */
    double period_ticks;             /* estimated, device ticks */
    double refresh_hz;               /* estimated, in host time when the clock is ready */
    uint64_t reports, lost, duplicates, resets, rephases;
} vsync_status;

void vsync_init(vsync_est *v, const vsync_config *cfg); /* cfg NULL: defaults */
const char *vsync_estimator_name(vsync_estimator e);

/* One vsync report: its unwrapped ticks and the arrival of its report.
 * clock may be NULL. Returns the frame id given to it. */
uint64_t vsync_update(vsync_est *v, const clock_est *clock, uint64_t ticks, int64_t arrival_ns);

/* Device ticks of vblank frame_id (VSYNC_PHASE_UNKNOWN and *ticks 0 before
 * any report). */
int vsync_predict_ticks(const vsync_est *v, uint64_t frame_id, uint64_t *ticks);
/* Host ns of vblank frame_id. */
int vsync_predict_host_ns(const vsync_est *v, const clock_est *clock, uint64_t frame_id,
                          int64_t *host_ns);
/* The newest vblank at or before host_ns and the time since it (>= 0;
 * OpenVR's GetTimeSinceLastVsync). Times before vblank 0 give frame 0 and a
 * negative *since_ns. */
int vsync_at_host_ns(const vsync_est *v, const clock_est *clock, int64_t host_ns,
                     uint64_t *frame_id, int64_t *since_ns);
/* Photon model: the middle of frame_id's flash, and the model's offsets. */
int vsync_photon_host_ns(const vsync_est *v, const clock_est *clock, uint64_t frame_id,
                         int64_t *mid_ns);
int64_t vsync_scanout_ns(const vsync_est *v, const clock_est *clock);
/* Estimated period in host ns (nominal until a report and a clock). */
double vsync_period_host_ns(const vsync_est *v, const clock_est *clock);

/* now_ns decides staleness. */
void vsync_get_status(const vsync_est *v, const clock_est *clock, int64_t now_ns,
                      vsync_status *out);

#endif
