/*
 * synth_truth: the true orientations of a synthesised capture's truth CSV
 * (its imu rows: ticks and q, synth_capture.c's header), for the benches
 * and the tests that score against them.
 * Thread rules: plain functions; the caller frees the array.
 */
#ifndef HMD_SYNTH_TRUTH_H
#define HMD_SYNTH_TRUTH_H

#include <stddef.h>
#include <stdint.h>

#include "tracking/quat.h"

typedef struct synth_truth_q {
    uint64_t ticks; /* unwrapped device ticks */
    quat q;         /* headset -> world, normalised */
} synth_truth_q;

/* The rows in file order; NULL (and *n_out 0) when the file cannot be
 * read or memory runs out. */
synth_truth_q *synth_truth_read_q(const char *path, size_t *n_out);

#endif
