/*
 * lh_solve: the headset's pose from one batch of sweep hits, given the base
 * stations' poses (a scene). Several solvers, as everywhere in libhmd:
 *
 *   LH_SOLVER_LINEAR  closed form, for a cold start: each hit puts its sensor
 *                     on a plane through the station (lh_hit_plane), which is
 *                     linear in the 12 entries of station_from_head = [R|t];
 *                     the smallest eigenvector of the normal matrix, scaled to
 *                     det R = 1 and orthonormalised (a DLT on planes, so it
 *                     serves LH1 rotors and LH2 planes alike). One station
 *                     (the one with most hits), nominal calibration but the
 *                     phase, no outlier rejection. Needs >= 11 hits on it.
 *   LH_SOLVER_GN      Gauss-Newton on the reprojected angles of every known
 *                     station (lh_project_sensor), plain least squares.
 *   LH_SOLVER_LM      the default: Levenberg-Marquardt with a Huber loss,
 *                     then residual gating (a hit off by more than gate_rad
 *                     is dropped and the solve repeated) and the facing test
 *                     (a hit on a sensor whose normal faces away from its
 *                     station cannot be light from that station: dropped).
 * GN and LM start from the guess when given, else from the linear solve.
 * LM without a guess has nothing to judge a hit by before the linear solve,
 * which a single reflection bends (or puts behind the station): where that
 * solve fails (or is not ok), each hit is left out in turn, and of the
 * solves whose pose puts the hit left out far past the gate (5 gates), the
 * one with the least residual is kept; that hit counts as gated. Up to n
 * more solves, on a failed cold start only.
 *
 * Quality: residual_rad is the RMS of the used hits' residuals; ok says the
 * solve converged with enough hits (>= LH_SOLVE_MIN_HITS used) and a residual
 * under max_residual_rad. A hit is "used" when it entered the final
 * iteration.
 *
 * Units: radians, metres; poses map own frame -> reference (lh_project.h).
 * Thread rules: pure functions on caller memory; no allocation.
 */
#ifndef HMD_LH_SOLVE_H
#define HMD_LH_SOLVE_H

#include "lighthouse/lh_project.h"

#define LH_SOLVE_MIN_HITS 8
#define LH_SOLVE_MAX_HITS 512

/* What a solve made of each hit (lh_solve_opts.verdict). */
enum { LH_HIT_OFF = 0, LH_HIT_USED = 1, LH_HIT_GATED = 2, LH_HIT_FACING = 3 };

typedef enum lh_solver { LH_SOLVER_LM = 0, LH_SOLVER_GN, LH_SOLVER_LINEAR, LH_SOLVER_COUNT } lh_solver;

/* What a solve knows about one base station. */
typedef struct lh_scene_station {
    int known;                  /* pose known: its hits take part */
    lh_pose world_from_station;
    lh_axis_cal cal[2];         /* per axis; all zero is nominal */
} lh_scene_station;

typedef struct lh_scene {
    int gen;                    /* lh_gen */
    const lh_sensor_model *model;
    lh_scene_station st[LH_MAX_STATIONS];
} lh_scene;

/* Zero is the default for every field. */
typedef struct lh_solve_opts {
    lh_solver solver;
    int nominal;                /* 1: ignore the stations' calibration */
    double huber_rad;           /* 0: 2e-4 (LM only) */
    double gate_rad;            /* 0: 2e-3 (LM only) */
    double max_residual_rad;    /* 0: 1e-3 */
    int max_iter;               /* 0: 20 */
    /* Motion within the batch: NULL, or velocity (m/s) then angular
     * velocity (rad/s), world frame; each hit is then seen from the pose
     * moved from ref_ticks to its own ticks, and the pose solved is the one
     * at ref_ticks. */
    const double *motion;
    /* NULL, or with motion: the origin's offset (world, m, at ref_ticks)
     * from the centre the rotation turns it about; the position then moves
     * by that turn plus velocity * dt. A head turns about the neck, not
     * about the model's origin: without the centre the turn's circle is
     * taken as its tangent. */
    const double *lever;
    /* NULL, or with motion: per hit (n entries), the headset's turn from
     * ref_ticks to the hit's time in its own frame (orientation at the hit
     * = at ref_ticks * turn_body[i]), in place of the constant angular
     * velocity: a gyro's integrated rate follows a turn's acceleration
     * inside the window, which one rate cannot. */
    const quat *turn_body;
    uint64_t ref_ticks;
    /* NULL, or an output of n entries: each hit's LH_HIT_* (OFF: an
     * unknown station or a bad id, or no pose came out) */
    uint8_t *verdict;
} lh_solve_opts;

typedef struct lh_solution {
    int ok;
    lh_pose world_from_head;
    double residual_rad;
    int used, rejected;         /* rejected: gated, facing away, bad id */
    int facing_away;            /* of rejected: by the facing test */
    int stations;               /* stations with a used hit */
    int iterations;
} lh_solution;

/* The nominal plane of a hit, in its station's frame: the sensor lies on
 * {x : n . x = 0}; n is unit. Exact for the nominal model of both
 * generations. Returns 0, -1 for a bad gen or axis. */
int lh_hit_plane(int gen, int axis, double angle_rad, double n_out[3]);

/* Solves the pose from hits[0..n) (n <= LH_SOLVE_MAX_HITS; the rest is
 * ignored). guess may be NULL. used_out, when not NULL, gets 1 per used hit.
 * Returns 0 when a pose came out (check ok for its quality), -1 when none
 * could (too few hits on known stations, degenerate geometry). */
int lh_solve(const lh_scene *sc, const lh_hit *hits, int n, const lh_pose *guess,
             const lh_solve_opts *opts, lh_solution *out, uint8_t *used_out);

/* The linear solve alone, in one station's frame: station_from_head from
 * that station's hits (others ignored). Returns 0, or -1. */
int lh_solve_linear_station(const lh_sensor_model *model, int gen, const lh_hit *hits, int n,
                            int station, const lh_axis_cal cal[2], lh_pose *station_from_head);

#endif
