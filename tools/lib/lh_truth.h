/*
 * lh_truth: an hmd-synth capture's truth CSV (its imu rows: ticks, the
 * headset's orientation and position) and a track of light poses scored
 * against it, for hmd-bench lighthouse's wire rows and the light tests.
 *
 * Scoring: the poses from skip_s after the first on, each against the truth
 * interpolated at its ticks, after a rigid alignment of the two worlds:
 * by_positions 1, Kabsch on the positions (rotation and translation, no
 * scale; as tools/pose_truth.py aligns them), else the rotation as the
 * mean of truth * pose^-1 over the poses (well defined on a track that
 * hardly moves, where Kabsch's rotation is noise) and the translation as
 * the mean offset. The tracker's world is the headset's start, the truth's
 * is the synthesiser's: only their relation is arbitrary, so only it is
 * taken out.
 *
 * Units: metres and quaternions in; millimetres and degrees out.
 * Thread rules: pure on caller memory (the truth is allocated by read).
 */
#ifndef HMD_TOOLS_LH_TRUTH_H
#define HMD_TOOLS_LH_TRUTH_H

#include <stddef.h>
#include <stdint.h>

#include "lighthouse/lh_project.h"

typedef struct lh_truth_row {
    uint64_t ticks;
    quat q;
    double p[3];
} lh_truth_row;

typedef struct lh_truth {
    lh_truth_row *row;
    size_t n;
} lh_truth;

typedef struct lh_truth_errors {
    size_t n;                   /* poses scored */
    double rms_mm, p99_mm, max_mm;
    double rms_deg, p99_deg;
} lh_truth_errors;

/* 0, or -1 when the file cannot be read or holds no imu row. */
int lh_truth_read(const char *path, lh_truth *out);
void lh_truth_free(lh_truth *t);
/* The truth at ticks, interpolated between its rows; -1 outside them. */
int lh_truth_at(const lh_truth *t, uint64_t ticks, lh_pose *out);
/* poses[i] at ticks[i] (n of them, in time order); errors NAN when fewer
 * than 10 could be scored. */
void lh_truth_score(const lh_truth *t, const lh_pose *poses, const uint64_t *ticks, size_t n, double skip_s,
                    int by_positions, lh_truth_errors *out);

#endif
