/*
 * track6_scene: a 6-DoF scene with exact truth for the fusion's tests and
 * hmd-bench tracking6. synth_motion gives the head's pose and the specific
 * force at its IMU (so the accelerometer carries the trajectory's linear
 * acceleration); the IMU at 1 kHz with noise goes through the orientation
 * fusion and track6 as in the driver, and the light is a pose at light_hz
 * from the truth with noise, lag and the occlusions asked for. The light's
 * world is the truth's world, so errors are in mm against truth, no
 * alignment. Pure computation, seeded: every run is the same.
 *
 * Scenes: walk, turns (look-around: the pivot still, the IMU swinging on
 * its lever arm), crouch (the walk with a 0.25 m knee bend at 0.2 Hz),
 * yank (fast-turn: 600 deg/s turns that clip the gyro), updown (the walk
 * with 4 s of 0.3 m up-down moves at 2 Hz, 4.8 g: the accelerometer clips
 * at 4 g as on the index-yank capture).
 * With ekf, the same scenes feed track6_ekf hit by hit (the same IMU).
 */
#ifndef HMD_TOOLS_TRACK6_SCENE_H
#define HMD_TOOLS_TRACK6_SCENE_H

#include <stdint.h>

#include "tracking/fusion.h"
#include "tracking/predict.h"
#include "tracking/track6.h"
#include "tracking/track6_ekf.h"

typedef enum track6_scene_kind {
    TRACK6_SCENE_WALK,
    TRACK6_SCENE_TURNS,
    TRACK6_SCENE_CROUCH,
    TRACK6_SCENE_YANK,
    TRACK6_SCENE_UPDOWN,
    TRACK6_SCENE_COUNT
} track6_scene_kind;

#define TRACK6_SCENE_HORIZONS 3 /* 0, 20, 50 ms */

/* Zero is the default for every field but kind. */
typedef struct track6_scene_opts {
    track6_scene_kind kind;
    uint64_t seed;
    double seconds;          /* 0: 12 */
    double skip_s;           /* not scored before; 0: 2 */
    double light_hz;         /* 0: 120 */
    double light_sigma_m;    /* 0: 0.0005 */
    double light_sigma_rad;  /* 0: 0.002 */
    double light_lag_s;      /* light pose delivered this late; 0: 0.004 */
    double lost_at_s, lost_s;/* all light lost from lost_at_s for lost_s (0: none) */
    double jump_at_s;        /* from then on the light is moved by jump_m along x (a */
    double jump_m;           /* world re-solved, a station bumped); 0: none */
    double reflect_frac;     /* this fraction of light poses are 5-50 cm off */
    fusion_method fusion;
    predict_method predictor;
    track6_config track;
    int light_hold;          /* 1: the baseline: position = the newest light pose
                                moved on by the velocity of the last two (no IMU);
                                orientation still track6's */
    int ekf;                 /* 1: track6_ekf on the sweep hits instead: two LH1
                                stations (lh_synth_hits' world, raised to the
                                head), one axis per 8.33 ms slot, angle noise
                                hit_sigma_rad, the light poses only to seed it;
                                reflect_frac of the hits 0.01-0.1 rad off */
    double hit_sigma_rad;    /* 0: 1.5e-5 */
    int one_station;         /* with ekf: station 1's hits never arrive */
    track6_ekf_config ekf_cfg;
} track6_scene_opts;

typedef struct track6_scene_result {
    uint64_t scored;
    double pos_rms_mm[TRACK6_SCENE_HORIZONS], pos_p99_mm[TRACK6_SCENE_HORIZONS];
    double ori_rms_deg[TRACK6_SCENE_HORIZONS], ori_p99_deg[TRACK6_SCENE_HORIZONS];
    /* light loss (lost_s > 0) */
    double lost_err_end_mm;   /* position error at the end of the loss */
    double lost_err_max_mm;   /* largest during it */
    double lost_sigma_end_mm; /* what the filter said at its end */
    int lost_untracked;       /* POSITION_TRACKED was off at its end */
    double return_step_mm;    /* largest one-sample move of the shown position
                                 beyond the truth's, in the 1 s after light returns
                                 (or after jump_at_s) */
    double err_after_return_mm; /* error 1 s after the light returned */
    track6_stats stats;
    track6_ekf_stats ekf_stats; /* with ekf */
} track6_scene_result;

extern const double track6_scene_horizons_s[TRACK6_SCENE_HORIZONS];
const char *track6_scene_name(track6_scene_kind k);

/* 0, or -1 out of memory. */
int track6_scene_run(const track6_scene_opts *o, track6_scene_result *r);

#endif
