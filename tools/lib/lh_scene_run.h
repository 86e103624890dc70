/*
 * lh_scene_run: one synthetic scene (lh_synth_hits) through an lh_tracker,
 * scored against the truth: what test_lh_tracker asserts on and what
 * hmd-bench lighthouse charts.
 *
 * The tracker's world is the headset's levelled start; the scene's world
 * is compared after turning it by W = tracker_start * truth(0)^-1 (every
 * scene holds still at its start, so the truth's start pose is the one the
 * tracker made its world from). OOTX arrives at ootx_s (< 0: never; 0:
 * before the first hit) with only the calibration terms cal_terms names.
 *
 * Thread rules: pure on caller state (allocates the tracker, frees it).
 */
#ifndef HMD_TOOLS_LH_SCENE_RUN_H
#define HMD_TOOLS_LH_SCENE_RUN_H

#include "lh_synth_hits.h"
#include "lighthouse/lh_tracker.h"

/* Which factory terms the tracker is told: each level adds to the last. */
typedef enum lhs_cal_terms {
    LHS_CAL_NONE = 0,  /* no OOTX: nominal model throughout */
    LHS_CAL_PHASE,
    LHS_CAL_TILT,      /* + tilt */
    LHS_CAL_CURVE,     /* + curve */
    LHS_CAL_ALL,       /* + gibbous (and LH2 ogee): what OOTX carries */
    LHS_CAL_COUNT
} lhs_cal_terms;

typedef struct lhs_run_opts {
    int gen;
    lhs_scene scene;
    uint64_t seed;
    double seconds;
    double ootx_s;
    lhs_cal_terms cal_terms;
    double eval_from_s;        /* errors from this time of the scene on */
    int hide;                  /* a station hidden before hide_until_s, or -1 */
    double hide_until_s;
    int imu_rate;              /* 1: the true body rate handed on every slot (lh_tracker_set_rate) */
    /* At perturb_s (> 0), station perturb_station's pose in the tracker
     * is moved by perturb_m (world, m) and marked as placed from tracked
     * poses (not from the boot means), as a late station is: what the
     * refinement after the boot must take out. */
    double perturb_s;
    int perturb_station;
    double perturb_m[3];
    double jump_from_s;        /* max_jump_mm over poses from this time on (0: eval_from_s) */
    lh_tracker_config cfg;
} lhs_run_opts;

typedef struct lhs_run_result {
    int poses, stations_placed;
    double first_pose_s;       /* after the first hit; -1 none */
    double rms_mm, p99_mm, max_mm, rms_deg, p99_deg, max_deg;
    double switch_jump_mm;
    /* the largest change of the pose error between consecutive poses (a
     * jump of the world; noise on a still headset) */
    double max_jump_mm;
    /* how far each station moved in the tracker from perturb_s (or the
     * first pose) to the end, at the headset's start */
    double station_moved_mm[2];
    uint64_t solves;
    double ns_per_solve;       /* wall time in lh_tracker_push over its solves */
} lhs_run_result;

const char *lhs_cal_terms_name(lhs_cal_terms c);
/* Returns 0, -1 out of memory. */
int lhs_run(const lhs_run_opts *o, lhs_run_result *out);

#endif
