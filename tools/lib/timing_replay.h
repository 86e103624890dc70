/*
 * timing_replay: what `hmd-replay CAPTURE --timing` prints. Feed it every
 * IMU sample and vsync event a replay delivers (in delivery order); it runs
 * the default clock and vsync estimators over them and prints the estimated
 * skew, offset, period and vblank counter, and, given the capture's truth
 * CSV (hmd-synth writes CAPTURE.truth.csv), the errors against it:
 *   - mapped IMU time against host_event_ns (p50/p99/max, from 2 s on);
 *   - the vblank counter against the truth's vsync index;
 *   - each next-vsync prediction (made at a vsync report) against the
 *     truth's host time of that vblank.
 * A replay delivers host times shifted from the capture's clock (the
 * transport starts the capture at CLOCK_MONOTONIC now); the shift is taken
 * exactly from the first sample's arrival against its truth row.
 * An augmented real capture's truth has no clock row: then only the
 * counter and the period are checked.
 *
 * Units: ticks, host ns (the capture's clock). Thread rules: none.
 * Memory: grows with the number of samples (one int64 each).
 */
#ifndef HMD_TOOLS_TIMING_REPLAY_H
#define HMD_TOOLS_TIMING_REPLAY_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "timing/clock.h"
#include "timing/vsync.h"
#include "timing_synth.h"

typedef struct timing_replay {
    clock_est clock;
    vsync_est vsync;
    int has_truth;
    tsynth_truth truth;
    int64_t first_event_ns;     /* of the first IMU sample with truth */
    int has_shift;
    int64_t shift_ns;           /* replay host ns - capture (truth) ns */
    int64_t *clock_err;
    size_t n_clock_err, cap_clock_err;
    int64_t *vsync_err;
    size_t n_vsync_err, cap_vsync_err;
    int64_t pending_pred_ns;    /* prediction for the vblank after the last report */
    uint64_t pending_index;     /* its truth index; UINT64_MAX: none */
    int64_t index_base;         /* truth index of frame 0; -1 until known */
    uint64_t counter_checked, counter_wrong, imu_unmatched, vsync_unmatched;
    uint64_t imu_samples;
} timing_replay;

/* truth_path NULL or unreadable: no comparison (err says why when it was
 * given but could not be read; that is not fatal). */
int timing_replay_init(timing_replay *r, double refresh_hz, double persistence_s,
                       const char *truth_path, char *err, size_t errcap);
void timing_replay_imu(timing_replay *r, uint64_t ticks, int64_t host_ns);
void timing_replay_vsync(timing_replay *r, uint64_t ticks, int64_t host_ns);
void timing_replay_print(timing_replay *r, FILE *out);
void timing_replay_free(timing_replay *r);

#endif
