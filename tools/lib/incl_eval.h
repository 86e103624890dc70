/*
 * incl_eval: a fusion method's inclination error against optical truth, on
 * the BROAD trials of the captures folder (captures/broad/README.md).
 *
 * A trial is NAME.rec.gz (an Index recording, replayed as it is) and
 * NAME.truth.csv.gz (ticks,qw,qx,qy,qz,moving per IMU sample: IMU -> z-up
 * world, ticks as u32). Loading matches each truth row to its sample (the
 * sample's unwrapped ticks modulo 2^32, both in time order), turns the truth
 * into libhmd's y-up world (a -90 deg turn about x: z-up becomes y-up) and
 * marks the samples the trial calls moving; only those are scored.
 *
 * Inclination error: the angle between the gravity direction in the headset
 * frame of the estimate and of the truth, q^-1 (0,1,0) against T^-1
 * (0,1,0), so heading (unobservable without a magnetometer) does not count.
 * The same computation as ../shared/tools/inclination_score.py (atan2 of
 * the cross and dot products here, arccos of the dot there: the same to
 * 1e-6 deg at these angles).
 *
 * Errors carry a message naming the file and what is wrong. Thread rules:
 * plain values, no global state.
 */
#ifndef HMD_TOOLS_INCL_EVAL_H
#define HMD_TOOLS_INCL_EVAL_H

#include <stddef.h>

#include "hmd/hmd.h"
#include "tracking/fusion.h"

#define INCL_TRIAL_COUNT 4
/* The four trials of captures/broad, in order (file names without suffix). */
extern const char *const incl_trial_names[INCL_TRIAL_COUNT];

typedef struct incl_trial {
    char name[64];
    hmd_imu_sample *s;       /* every sample of the recording */
    quat *truth;             /* per sample, headset -> y-up world; identity without truth */
    unsigned char *moving;   /* per sample: 1 scored (truth marks it moving) */
    size_t n, n_moving;
} incl_trial;

typedef struct incl_score {
    size_t scored;
    double rms_deg, mean_deg, p99_deg, max_deg;
} incl_score;

/* The angle (deg) between the gravity directions seen from the headset of
 * two headset -> y-up world orientations. */
double incl_angle_deg(quat est, quat truth);

/* dir/name.rec.gz and dir/name.truth.csv.gz. 0, or -1 with the message in
 * err (a missing file, a truth row with no sample, out of memory). */
int incl_trial_load(incl_trial *t, const char *dir, const char *name, char *err, size_t errcap);
void incl_trial_free(incl_trial *t);

/* The trials' folder, HMD_CAPTURES/broad (../shared/captures/broad when
 * unset), into dir. 1 when its first trial's recording can be opened, 0
 * otherwise (callers skip, naming dir). */
int incl_trials_dir(char *dir, size_t cap);

/* Runs method m (default config) over every sample and scores the moving
 * ones. 0, or -1 when out of memory or nothing is scored. */
int incl_trial_score(const incl_trial *t, fusion_method m, incl_score *out);

#endif
