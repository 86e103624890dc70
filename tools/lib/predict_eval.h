/*
 * predict_eval: how well a fusion x predictor pair predicts, on a stream of
 * samples held in memory.
 *
 * Method. The filter runs over the samples in order; after sample k (time
 * t) the predictor, which has seen only samples 0..k, predicts the
 * orientation at t + h. Against what:
 *   - real recordings have no ground truth, so the reference is the
 *     orientation the same full-data filter reaches at t + h (the sample
 *     nearest t + h, within half a sample); the error is the angle between
 *     the prediction and that orientation. This measures prediction, not
 *     fusion: both sides share the filter's drift.
 *   - synthetic scenes (hmd-synth) carry the true orientation: the error is
 *     the angle between the predicted body rotation q(t)^-1 p(t) and the
 *     true one T(t)^-1 T(t + h), so a fusion error at t (e.g. yaw, which no
 *     IMU observes) does not count as a prediction error.
 *   Samples in the first `warmup_s` are not scored (the filter converges).
 *   Jitter is the RMS of the same error; on a still scene it is what the
 *   wearer sees as the world trembling.
 */
#ifndef HMD_TOOLS_PREDICT_EVAL_H
#define HMD_TOOLS_PREDICT_EVAL_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"
#include "tracking/fusion.h"
#include "tracking/predict.h"

typedef struct predict_eval_row {
    quat q;              /* fused at t */
    quat p;              /* predicted for t + h from data up to t */
    double omega_rad_s[3];
    uint32_t fusion_flags;
    double err_deg;      /* NAN when not scored */
} predict_eval_row;

typedef struct predict_eval_stats {
    size_t scored;
    double mean_deg, p50_deg, p99_deg, max_deg, rms_deg;
    double update_ns;    /* fusion + predictor update per sample */
    double predict_ns;   /* one predict_orientation call */
} predict_eval_stats;

typedef struct predict_eval_opts {
    fusion_method fusion;
    predict_method predictor;
    double horizon_s;
    double warmup_s;              /* 0: 2 s */
    const quat *truth;            /* per sample, or NULL: full-data reference */
    predict_eval_row *rows;       /* per sample output, or NULL */
} predict_eval_opts;

/* 0, or -1 when out of memory. */
int predict_eval_run(const hmd_imu_sample *s, size_t n, const predict_eval_opts *o,
                     predict_eval_stats *out);

/* Reads a whole replay into memory (malloc'd, caller frees). NULL with the
 * message in err on failure. */
hmd_imu_sample *predict_eval_load(const char *path, size_t *n_out, char *err, size_t errcap);

#endif
