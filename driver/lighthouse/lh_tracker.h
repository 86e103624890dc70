/*
 * lh_tracker: sweep hits and base-station info in, headset poses from light
 * out. It calibrates the base stations from the data alone and keeps the
 * world frame fixed while it does.
 *
 * World frame: the origin is the headset's position at its start (the
 * boot window below), y up, the headset's start heading along -z. Chosen
 * over "under the first station" because it exists with any number of
 * stations, and because an error in a station's pose then turns the world
 * about the place where the headset is, so it moves the poses least there.
 * Up is the IMU's gravity at the start when the caller gives it
 * (lh_tracker_set_gravity), else the headset's own start orientation; a
 * better up later (the stations' OOTX gravity, a rest) re-levels the world
 * about the headset, announced to the caller (lh_tracker_level.h).
 *
 * Base stations. Boot: from the first hit on, per station, sensor and axis,
 * the mean angle while the headset holds still (a hit more than a gate off
 * its mean is a reflection; a sweep in which most hits are off means the
 * headset moved, and the boot starts again). After boot_s, every station
 * with enough means gets its pose from them (lh_solve in that station's
 * frame: station_from_head0), and the world exists. Until refine_s after
 * the first pose, while the headset stays still, the means keep growing and
 * the station poses are re-solved from them (refinement; flag
 * LH_POSE_REFINING). A headset that never holds still for boot_s within
 * its first second of light gets its world from the hits of one window (the
 * pose at that moment is the start). Light that jumps more than a second
 * ahead before the world exists restarts the boot (what came before was a
 * stale report's, and would end the boot at once from a few sweeps).
 *
 * After the boot (lh_tracker_refine.c) one station, the anchor (one with
 * OOTX terms when there is one, else the one seen most), holds the world.
 * A station first seen later is placed from one window's single-station
 * solve and the tracked pose, on probation: left out of the poses, it is
 * moved to where it sees the headset where the anchor does (per window,
 * the anchor's and its own single-station solves; the targets smoothed)
 * until LH_TRACKER_LATE_SOLVES targets are in. Then it joins the poses and
 * keeps being pulled toward its target, by what exceeds three standard
 * errors of the smoothed target and by at most 0.25 mm at the headset a
 * step after refine_s (5 mm before): the world is pulled, never jumped.
 * Stations placed from the boot's means (still, or one moving window) are
 * not moved by single-station solves: they agree at the boot's place, and
 * one window's single-station solve is noisier than those means and biased
 * by the motion model and by nominal LH2 terms. Instead, the bundle
 * adjustment (lh_bundle.h, lh_tracker_bundle.c) keeps slow windows from
 * places and orientations that differ in a ring in the anchor's frame;
 * once it has LH_BUNDLE_MIN_WINDOWS, a few warm-started LM steps every
 * 0.25 s (every second later, and only when the ring or the terms
 * changed) solve the windows with the stations together. Only the
 * stations' relative poses are the bundle's: the whole set, the anchor
 * included, is placed so that the window just solved keeps its pose (the
 * anchor alone fixed would move the world here by the old stations'
 * disagreement), and each station is pulled toward that target by the
 * same bounded steps, in place of the single-station target.
 *
 * Calibration: nominal (zero) until a station's OOTX arrives
 * (lh_tracker_set_station_info), then its factory terms. Until then, an
 * LH1 station's phase and tilt are fitted from slow windows of its hits
 * (lh_bundle_fit_cal: a nominal station sees the headset stretched and
 * sheared, so placed from one view it is millimetres off from another),
 * until refine_s after the first pose (a fit moves the poses by what it
 * corrects: no later than the world may still move). A station placed
 * from a still boot's means is placed again from them with the fitted
 * terms; any other keeps its view of the headset (as at an OOTX switch,
 * below). A fitted station switches to its OOTX terms keeping its view
 * too: re-placed from the boot's means, it would undo the fit's correction
 * of the headset's view there. A station placed
 * from the boot's means is re-solved from the same means with the new
 * terms: the world is still the headset's start, so it does not move (for
 * a still boot always; for one moving window's means only where that moves
 * the current pose by at most LH_TRACKER_SWITCH_MAX_M: far from that
 * window the re-solve can move the world by millimetres). Otherwise the
 * station keeps its own view of the headset: its pose is moved by the
 * difference of its single-station solves of one window under the old and
 * the new terms (the next window with enough of its hits, when the current
 * one has too few). The pose change at a switch is measured and kept
 * (stats.switch_jump_m).
 *
 * Poses: after each push that brings a new sweep (at most one solve per
 * half slot), the hits of the last window_s are solved together, with the
 * motion since each hit taken out: rotation from the IMU's rates when the
 * caller gives them (lh_tracker_set_rate), integrated to each hit's time
 * (a turn's rate changes inside a window; one rate for the whole window
 * where the kept rates have a gap), else the rate differenced from the
 * last poses; position by the IMU filter's velocity when the caller gives
 * it (lh_tracker_set_velocity; not within a fast turn or just after one,
 * below), else by the velocity differenced from the last poses.
 * A head turns about its neck, not about the model's origin, so the
 * origin's velocity turns with the head: from each differenced velocity
 * and rate over a fast turn the tracker learns the pivot (the lever from
 * it to the origin, model frame, smoothed); the velocity is then the
 * differenced one less the turn's part, and each hit is turned about the
 * pivot (lh_solve_opts lever, turn_body). LM starts from the last pose
 * moved on by that motion, its Huber knee at a few times the last
 * residual; a pose comes out only when the solve is ok (lh_solve.h):
 * enough hits, residual small.
 *
 * Units: ticks are unwrapped 48 MHz ticks; metres, radians.
 * Thread rules: one tracker per thread; no shared state, no allocation.
 */
#ifndef HMD_LH_TRACKER_H
#define HMD_LH_TRACKER_H

#include "lighthouse/lh_bundle.h"
#include "lighthouse/lh_solve.h"
#include "lighthouse/lh_tracker_level.h"

#define LH_TRACKER_WINDOW_HITS 256
#define LH_TRACKER_LATE_SOLVES 30
#define LH_TRACKER_HISTORY 32
#define LH_TRACKER_RATES 128 /* IMU rates kept: 128 ms at 1 kHz */

#define LH_TRACKER_FIT_NONE 0x100

/* lh_tracker_pose.flags */
#define LH_POSE_CALIBRATED 0x1 /* every station used had its OOTX terms applied */
#define LH_POSE_REFINING 0x2   /* station poses still being refined */
#define LH_POSE_COLD 0x4       /* no previous pose to start from: linear start */

/* Zero is the default for every field. */
typedef struct lh_tracker_config {
    int gen;           /* lh_gen; 0: the first hit's */
    lh_solver solver;  /* per-pose solver; 0: LM */
    int nominal;       /* 1: never apply OOTX calibration (nor fit terms) */
    int fit_terms;     /* fitted while a station has no OOTX (LH_BUNDLE_FIT_*); 0: phase and
                        * tilt; LH_TRACKER_FIT_NONE: none */
    int no_motion;     /* 1: no motion compensation */
    double boot_s;     /* 0: 0.3 */
    double refine_s;   /* 0: 2.0 */
    double window_s;   /* 0: 4 slots, 33.3 ms */
} lh_tracker_config;

typedef struct lh_tracker_pose {
    uint64_t ticks;
    lh_pose world_from_head;
    uint32_t flags;
    double residual_rad;
    int used, rejected, stations;
} lh_tracker_pose;

typedef struct lh_tracker_station {
    uint64_t hits;       /* seen */
    int calibrated;      /* pose known */
    int from_boot;       /* placed from the boot means */
    lh_pose world_from_station;
    lh_station_info info;/* last OOTX (info.have_ootx) */
    int cal_in_use;      /* its OOTX terms are applied */
    int fitted;          /* fit holds terms fitted from the data (lh_bundle_fit_cal) */
    lh_axis_cal fit[2];  /* the terms used while cal_in_use is 0 (zero: nominal) */
    /* private: refinement after the boot */
    int probation;       /* placed late: refined, not in the poses yet */
    int cal_pending;     /* OOTX terms waiting for a window to switch in */
    int ref_n;           /* targets seen */
    lh_pose ref_target;  /* the smoothed pose that agrees with the anchor */
    double ref_var;      /* the targets' spread at the headset, m^2 */
    int bundle_target;   /* ref_target is the bundle adjustment's */
} lh_tracker_station;

typedef struct lh_tracker_stats {
    uint64_t hits_in, hits_used, hits_rejected;
    uint64_t hits_facing, hits_gated; /* of rejected: by the facing test, by the gate */
    uint64_t hits_bad;        /* bad station, sensor, axis or angle */
    uint64_t solves, solves_failed, poses;
    uint64_t iterations, hits_solved; /* LM steps and hits over all solves */
    uint64_t boot_restarts;   /* the headset moved during the boot */
    uint64_t cal_switches;
    double switch_jump_m;     /* largest pose change at a calibration switch */
    uint64_t station_steps;   /* refinement steps after the boot */
    double step_max_m;        /* the largest a step after refine_s moved a pose by */
    int have_first_hit, have_first_pose;
    uint64_t first_hit_ticks, first_pose_ticks, last_pose_ticks;
} lh_tracker_stats;

/* A station's terms fit while it has no OOTX (lh_tracker_stations.c):
 * its windows, in its own frame, and the last fit. LH1's two slots. */
#define LH_TRACKER_FIT_STATIONS 2
#define LH_TRACKER_FIT_WINDOWS 12
typedef struct lh_tracker_phase {
    int n;
    uint64_t last_ticks;
    lh_bundle_window w[LH_TRACKER_FIT_WINDOWS];
    lh_bundle_cal_fit last;
} lh_tracker_phase;

typedef struct lh_boot_mean {
    uint32_t n;
    double sum, sumsq;
} lh_boot_mean;

typedef struct lh_tracker {
    /* private */
    lh_tracker_config cfg;
    lh_sensor_model model;
    int gen;
    int world;                 /* the world frame exists */
    int refining;
    uint64_t boot_t0, last_refine_ticks;
    int anchor;                /* the station that holds the world after the boot; -1 none yet */
    uint64_t last_step_ticks;
    int boot_min_n;            /* samples a boot mean needs */
    lh_boot_mean boot[LH_MAX_STATIONS][LH_MAX_SENSORS][2];
    int have_gravity;
    double gravity_head[3];
    lh_pose world_from_head0;
    lh_hit win[LH_TRACKER_WINDOW_HITS];
    uint8_t win_counted[LH_TRACKER_WINDOW_HITS];
    int win_n;
    uint64_t newest_ticks, last_solve_ticks;
    lh_tracker_pose hist[LH_TRACKER_HISTORY]; /* last poses, newest last */
    int hist_n;
    double vel[6];             /* world: m/s, rad/s; zero when still */
    double rate[3];            /* the IMU's, model frame */
    int have_lever;            /* the pivot is known */
    double lever_body[3];      /* pivot -> origin, model frame, m */
    double vel_trans[3];       /* world m/s: the velocity less the turn's part */
    uint64_t rate_ticks;       /* 0: none */
    double vel_given[3];       /* lh_tracker_set_velocity's, world m/s */
    uint64_t vel_given_ticks;  /* 0: none */
    uint64_t fast_ticks;       /* the newest rate of a fast turn; 0: none */
    double rates[LH_TRACKER_RATES][3]; /* the last rates, a ring, oldest at rates_head */
    uint64_t rates_ticks[LH_TRACKER_RATES];
    int rates_n, rates_head;
    lh_tracker_level level;    /* lh_tracker_level.h */
    lh_bundle_state bundle;    /* lh_tracker_bundle.c; read-only outside */
    lh_tracker_phase phase[LH_TRACKER_FIT_STATIONS]; /* lh_tracker_stations.c; read-only outside */
    /* public, read-only */
    lh_tracker_station station[LH_MAX_STATIONS];
    lh_tracker_stats stats;
} lh_tracker;

/* model is copied; may be NULL or empty until the config is read
 * (lh_tracker_set_model), hits are then counted bad. */
void lh_tracker_init(lh_tracker *t, const lh_tracker_config *cfg, const lh_sensor_model *model);
void lh_tracker_set_model(lh_tracker *t, const lh_sensor_model *model);
/* Mean specific force (m/s^2, headset frame) of the IMU while still: the
 * up direction at the start. Used when the world is made; later calls are
 * ignored. */
void lh_tracker_set_gravity(lh_tracker *t, const double acc_head[3]);
/* The IMU's angular rate (rad/s, the sensor model's frame, body) at ticks,
 * every sample in time order (the last LH_TRACKER_RATES are kept; one out
 * of order starts them again). When recent ones are given, they turn each
 * hit of the window to its own time instead of the rate differenced from
 * the last poses (which lags a fast turn by a window). */
void lh_tracker_set_rate(lh_tracker *t, uint64_t ticks, const double rate_model[3]);
/* The origin's velocity (m/s, the tracker's world) at ticks from a filter
 * that integrates the IMU (track6): when a recent one is given it takes
 * out the window's translation in place of the velocity differenced from
 * the last poses, which lags an accelerating head by about a window (a
 * walk's bob came out too large, in phase). The caller gives the filter's
 * velocity as of before the pose it will correct (this push's), so a
 * pose's error reaches the next window's motion only through the filter's
 * gain, not one to one. */
void lh_tracker_set_velocity(lh_tracker *t, uint64_t ticks, const double v_world[3]);
/* The body rate (rad/s, model frame) differenced from the last light
 * poses a window or more apart, when they are recent at ticks: 1, else 0.
 * For a caller whose gyro clipped (a rate over its full scale reads as the
 * full scale), to fill the clipped axes before lh_tracker_set_rate. */
int lh_tracker_light_rate(const lh_tracker *t, uint64_t ticks, double rate_model[3]);
/* The terms a station's hits are seen with now: its OOTX terms when
 * applied, else the fitted ones (zero when none). */
const lh_axis_cal *lh_tracker_station_cal(const lh_tracker_station *st);
/* A station's OOTX decode (slot as lh_hit.station). */
void lh_tracker_set_station_info(lh_tracker *t, int station, const lh_station_info *info);
/* Hits in (in time order, as a decoder emits them); writes the poses this
 * push produced into out (up to cap) and returns how many. */
int lh_tracker_push(lh_tracker *t, const lh_hit *hits, int n, lh_tracker_pose *out, int cap);

#endif
