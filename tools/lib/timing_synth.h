/*
 * timing_synth: seeded synthetic streams for the timing tests and
 * hmd-bench timing: IMU samples and panel vsyncs stamped by a device clock
 * with a known offset and skew, delivered over a USB link with a one-sided
 * delay (floor + exponential tail), bursts and drops.
 *
 * Truth: host_event_ns = offset_ns + ns(ticks)*(1 + skew_ppm*1e-6), where
 * ns(ticks) = ticks*125/6 (the synthesiser's relation, synth.h).
 * Arrival: host_event_ns + floor + Exp(jitter_mean), then held for bursts,
 * then pushed later to keep arrivals ordered order_gap_ns apart (a USB
 * endpoint completes in order).
 *
 * Units: ticks, ns, ppm. Thread rules: none. Everything is a function of the
 * seed. Memory: the caller's arrays.
 */
#ifndef HMD_TOOLS_TIMING_SYNTH_H
#define HMD_TOOLS_TIMING_SYNTH_H

#include <stddef.h>
#include <stdint.h>

#include "synth_rng.h"

typedef struct tsynth_link {
    uint64_t seed;
    int64_t offset_ns;        /* host ns at device tick 0 */
    double skew_ppm;
    int64_t delay_floor_ns;   /* least USB delay */
    double jitter_mean_ns;    /* mean of the exponential tail */
    double drop_p;            /* probability a report is lost */
    double burst_p;           /* probability a burst starts at a report */
    int burst_max;            /* reports held per burst (2..burst_max) */
    int64_t order_gap_ns;     /* least spacing of arrivals; 0: 25 us */
} tsynth_link;

typedef struct tsynth_sample {
    uint64_t ticks;
    int64_t event_ns;         /* truth: when it happened on the host clock */
    int64_t arrival_ns;       /* -1: lost */
} tsynth_sample;

/* The true host time of a device tick on this link. */
int64_t tsynth_host_ns(const tsynth_link *l, uint64_t ticks);

/* n IMU samples from tick0, period_ticks apart (47983.5 on a Vive).
 * Returns how many were delivered (lost ones keep arrival_ns = -1). */
size_t tsynth_imu(const tsynth_link *l, uint64_t tick0, double period_ticks, size_t n,
                  tsynth_sample *out);

/* n vsyncs from first_ticks, period_ticks apart in device ticks, with
 * uniform +-jitter_ticks of timestamp noise. Same delivery rule. */
size_t tsynth_vsync(const tsynth_link *l, uint64_t first_ticks, double period_ticks,
                    double jitter_ticks, size_t n, tsynth_sample *out);

/* A synthesised capture's ground truth (synth.h's truth CSV), in the form
 * the timing code sees it: IMU samples (ticks, first arrival or -1, the
 * host time they were taken) and vsyncs (ticks, arrival or -1, true host
 * time, and their index, which counts every vblank). */
typedef struct tsynth_truth {
    tsynth_link link;        /* offset_ns and skew_ppm from the "clock" row */
    int has_clock;           /* 0: no "clock" row (an augmented real capture):
                                vsync event_ns is then 0, unknown */
    tsynth_sample *imu;
    size_t n_imu;
    tsynth_sample *vsync;
    uint64_t *vsync_index;
    size_t n_vsync;
} tsynth_truth;

/* 0 on success; -1 (with errno or a malformed file) otherwise. */
int tsynth_read_truth(const char *path, tsynth_truth *t);
void tsynth_truth_free(tsynth_truth *t);

#endif
