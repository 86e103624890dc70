/*
 * lh_synth_hits: in-process synthetic lighthouse hits with known truth, for
 * the solver tests and the lighthouse bench. Hits are made by lh_project
 * itself (the model under test) from true station poses and a true factory
 * calibration, with Gaussian angle noise, occlusion by sensor normal and the
 * scene's faults (a hidden station, half the sensors covered, reflections).
 * hmd-synth's light on the wire is the end-to-end check; this is the model
 * check, without the decoder in the loop.
 *
 * World frame of the scenes: y up, the headset near the origin at 1.7 m
 * below nothing in particular (stations 2 m up, 2.5-3.5 m away, looking down
 * at it). Sweep slots follow the hardware's order: LH1 slot k is station
 * k % 2, axis (k / 2) % 2, 8.33 ms each (400,000 ticks); LH2 slot k is
 * station k % 2 with both planes, 8.33 ms each. Every scene holds still
 * for its first LHS_STILL_START_S (the start pose a tracker's world is made
 * from), then moves.
 *
 * Thread rules: pure functions on caller state.
 */
#ifndef HMD_TOOLS_LH_SYNTH_HITS_H
#define HMD_TOOLS_LH_SYNTH_HITS_H

#include "lighthouse/lh_bundle.h"
#include "lighthouse/lh_solve.h"
#include "synth_rng.h"

typedef enum lhs_scene {
    LHS_STILL = 0,
    LHS_SLOW_WALK,     /* 0.3 m/s circle of 0.5 m, slow look-around */
    LHS_FAST_TURN,     /* yaw swings peaking at 300 deg/s */
    LHS_ONE_HIDDEN,    /* still, station 1 never seen */
    LHS_HALF_OCCLUDED, /* slow walk, every odd sensor covered */
    LHS_REFLECTIONS,   /* slow walk, 5 % of hits joined by a reflection */
    LHS_NECK_TURN,     /* yaw swings peaking at 600 deg/s about a neck behind the origin */
    LHS_COUNT
} lhs_scene;

#define LHS_SLOT_TICKS 400000
#define LHS_SLOT_S (LHS_SLOT_TICKS / 48e6)
#define LHS_STILL_START_S 1.0

typedef struct lhs_world {
    int gen;                 /* lh_gen */
    lh_sensor_model model;
    lh_pose world_from_station[2];
    lh_axis_cal cal[2][2];   /* the true factory calibration */
    double sigma_rad;        /* angle noise, 1 sigma */
    double min_cos;          /* a sensor sees a station within acos(min_cos) */
} lhs_world;

const char *lhs_scene_name(lhs_scene s);
/* A Vive-like 32-sensor headset, two stations, a random calibration of
 * realistic size from seed (calibrated = 0: all zero). */
void lhs_world_init(lhs_world *w, int gen, uint64_t seed, int calibrated);
/* The scene a solver gets from w: both stations known at their true
 * poses, with their true calibration. */
void lhs_world_scene(const lhs_world *w, lh_scene *sc);
/* The true headset pose of a scene at t seconds. */
void lhs_head_pose(lhs_scene s, double t, lh_pose *out);
/* The hits of sweep slot k (at t = k * LHS_SLOT_S) into out (cap entries);
 * returns how many. */
int lhs_slot_hits(const lhs_world *w, lhs_scene s, synth_rng *rng, int64_t k, lh_hit *out, int cap);

/* One bundle window: a cycle of hits (4 slots) from slot k0 on, each
 * sensor taken into the frame of the headset at the window's last hit (the
 * true motion), head the true pose then (world). Returns its hits. */
int lhs_window(const lhs_world *w, lhs_scene s, synth_rng *rng, int64_t k0, lh_bundle_window *out);
/* For a station's terms fit (lh_bundle_fit_cal): w with hmd-synth's
 * station 0 terms on station `station` and hmd-synth's hit noise, and nw
 * windows of scene s every dt_s from its still start, heads in that
 * station's frame (the truth). */
void lhs_fit_windows(lhs_world *w, lhs_scene s, int station, uint64_t seed, double dt_s, lh_bundle_window *out,
                     int nw);
/* The largest error (mm) of windows' positions relative to the first's
 * (their heads in any one frame, as a fit leaves them) against scene s's
 * truth: what a station's terms do to the headset's path. */
double lhs_path_error_mm(lhs_scene s, const lh_bundle_window *win, int nw);

#endif
