/*
 * lh_bundle: bundle adjustment of the base stations' relative poses. Given
 * stored windows of hits, each with its headset pose, and the stations'
 * poses, it solves jointly for every window's headset pose and every
 * station's pose but the anchor's (held fixed: it holds the frame), by
 * Levenberg-Marquardt on the reprojected sweep angles (lh_project_sensor,
 * each station's calibration applied) with a Huber loss and a gate.
 *
 * Why: a station placed from one place's hits (the boot's means, one
 * window) is right where it was placed and off by millimetres elsewhere
 * (the headset's sensors span a few centimetres seen from metres: the
 * station's distance and its turn about the line of sight are poorly
 * seen from one place). Windows from many places and orientations see
 * those directions; and the poses' errors of one window average out over
 * many.
 *
 * Structure: a hit depends on one window's pose and one station's, so the
 * normal equations are block-sparse: a 6x6 block per window, a 6x6 block
 * per free station, a 6x6 coupling per window and station. Each step
 * eliminates the windows (Schur complement onto the stations' 6k unknowns),
 * solves that small system, and back-substitutes each window: the cost is
 * linear in the hits, milliseconds for ~50 windows of ~100 hits.
 *
 * Motion inside a window is taken out before a window is stored: each hit
 * keeps its sensor's position in the frame of the headset at the window's
 * time (lh_bundle_window.x_head), so the solve sees still windows.
 *
 * The ring (lh_bundle_ring) keeps the windows that differ most: a window
 * is taken when its pose is at least LH_BUNDLE_DIV_M / LH_BUNDLE_DIV_RAD
 * (summed as distances in those units) from every kept one, and once the
 * ring is full it replaces the most crowded kept window when it is less
 * crowded than that one, or the oldest when that is older than
 * LH_BUNDLE_MAX_AGE_S (a bumped station then ages out of the ring).
 *
 * Frames: any frame in which the anchor is fixed; lh_tracker passes the
 * anchor's own (anchor at identity), so a re-levelled world does not touch
 * the ring. Units: metres, radians, 48 MHz ticks.
 * Thread rules: pure functions on caller memory; no allocation. The solve
 * needs about 100 KB of stack (the windows' blocks).
 */
#ifndef HMD_LH_BUNDLE_H
#define HMD_LH_BUNDLE_H

#include "lighthouse/lh_solve.h"

#define LH_BUNDLE_WINDOWS 48     /* kept in the ring */
#define LH_BUNDLE_HITS 128       /* per window */
#define LH_BUNDLE_MIN_WINDOWS 8  /* fewer: refused */
#define LH_BUNDLE_MIN_HITS 12    /* a station's hits in a window for it to count there */
#define LH_BUNDLE_MAX_FREE 4     /* stations solved at once besides the anchor */
#define LH_BUNDLE_DIV_M 0.05
#define LH_BUNDLE_DIV_RAD 0.087  /* 5 degrees */
#define LH_BUNDLE_MAX_AGE_S 60.0

typedef struct lh_bundle_obs {
    double x_head[3];   /* the sensor, headset frame at the window's time, m */
    double angle_rad;
    uint8_t station, axis;
} lh_bundle_obs;

typedef struct lh_bundle_window {
    uint64_t ticks;
    lh_pose head;       /* frame_from_head at ticks: the start, then the solve's */
    int n;
    lh_bundle_obs obs[LH_BUNDLE_HITS];
} lh_bundle_window;

typedef struct lh_bundle_ring {
    int n;
    lh_bundle_window w[LH_BUNDLE_WINDOWS];
} lh_bundle_ring;

/* Zero is the default for every field. */
typedef struct lh_bundle_opts {
    double huber_rad;   /* 0: 2.5 x the RMS residual at the start, >= 5e-5 */
    double gate_rad;    /* 0: 2e-3; a hit off by more weighs nothing */
    int max_iter;       /* 0: 10 LM steps */
} lh_bundle_opts;

typedef struct lh_bundle_result {
    int ok;                       /* converged or improved, every free station seen */
    int converged;                /* no step lowers the cost further */
    int iterations;
    int windows, hits, gated;     /* windows and hits that took part; hits gated at the end */
    double rms_before_rad, rms_after_rad; /* of the hits inside the gate */
    int free_n;
    int free_station[LH_BUNDLE_MAX_FREE];
    /* per free station: the standard error of its position, m (from the
     * Schur system's inverse and the residual) */
    double se_m[LH_BUNDLE_MAX_FREE];
    char err[128];                /* why not, when -1 */
} lh_bundle_result;

/* What a tracker's bundle did, for a summary. */
typedef struct lh_bundle_stats {
    uint64_t solves, solves_failed;
    int windows;                  /* in the ring now */
    lh_bundle_result last;
    int64_t cpu_ns_total, cpu_ns_max; /* thread CPU time of the solves */
} lh_bundle_stats;

/* A tracker's bundle (lh_tracker.h says when it runs): its ring in its
 * anchor's frame, its schedule and the last solve. All zero to start. */
typedef struct lh_bundle_state {
    lh_bundle_ring ring;
    int anchor;                   /* the ring's frame, when ring.n */
    uint32_t cal_in_use;          /* the stations' calibration at the last solve, a bit each */
    int changed;                  /* windows taken since the last converged solve */
    uint64_t last_offer_ticks, last_solve_ticks;
    lh_bundle_stats stats;
} lh_bundle_state;

/* Solves windows w[0..nw) (their head poses are the start and are
 * overwritten) with the stations of sc (poses in the windows' frame; hits
 * of a station not sc->st[s].known are ignored). Every known station but
 * anchor with hits in at least LH_BUNDLE_MIN_WINDOWS / 2 windows is solved
 * (at most LH_BUNDLE_MAX_FREE, the most seen), written to
 * out_station[s] (the others copied from sc). Returns 0, or -1 with
 * res->err saying why (too few windows, no station to solve, a singular
 * system). */
int lh_bundle_solve(const lh_scene *sc, int anchor, lh_bundle_window *w, int nw, const lh_bundle_opts *opts,
                    lh_pose out_station[LH_MAX_STATIONS], lh_bundle_result *res);

/* Offers window c to the ring (rules above); 1 when it was kept. */
int lh_bundle_ring_offer(lh_bundle_ring *r, const lh_bundle_window *c);

/*
 * The phase and tilt of a station without OOTX, fitted with the headset's
 * poses from a few windows of its hits (lh_bundle_cal.c). LH1 only.
 *
 * Why: a station's phase (tens of milliradians on real stations) is mostly
 * a turn of the station, which its pose takes up: an LH1 rotor's angle is
 * the turn about its own axis, so phase k is that turn exactly for axis k.
 * But the turn also moves the other axis's angles, and that part the pose
 * cannot take up: a nominal station sees the headset stretched along one
 * axis. Tilt (milliradians) shears the sweep plane: the angle moves with
 * the other axis's. Placed from one view, a nominal station agrees with
 * that view; from a turned headset (other sensors, other shape) or another
 * place its pose is millimetres off. The stretch and the shear are what
 * the fit sees, tens of times over the hits' noise in each window. From
 * one place, only a mix of each pair shows (the two tilts' difference is a
 * roll of the headset, the phases' split a stretch either way): the priors
 * at zero hold the rest, which at that place does not matter, and windows
 * from other places add it. Windows, not the boot's means: a "still" head
 * turns by a few degrees during the boot, which the means smear into
 * errors the size of the stretch; a window's hits are turned to its time
 * by the IMU (lh_bundle_window.x_head). Gibbous and curve are left at
 * zero: a scale and a bend that the pose's distance takes up (the bench's
 * fit rows chart what phase and tilt buy). On LH2 the two planes' common
 * phase is exactly a turn about the rotor: nothing to fit.
 *
 * Unknowns: each window's station_from_head (6) and the terms asked for
 * (LH_BUNDLE_FIT_*: each axis's phase, each axis's tilt); Gauss-Newton
 * with the windows eliminated onto the terms (Schur), priors at zero and
 * step halving. The result is taken when the fit converged, lowered the
 * residual, each phase's standard error is under LH_BUNDLE_PHASE_MAX_SE_RAD
 * and its size under LH_BUNDLE_PHASE_MAX_RAD (past it, something else than
 * a phase); else ok is 0.
 */
#define LH_BUNDLE_FIT_PHASE 0x1
#define LH_BUNDLE_FIT_TILT 0x2
#define LH_BUNDLE_PHASE_WINDOWS 4     /* fewer (with enough hits): refused */
#define LH_BUNDLE_PHASE_HITS 16       /* the station's hits for a window to count */
#define LH_BUNDLE_PHASE_PRIOR_RAD 0.1
#define LH_BUNDLE_TILT_PRIOR_RAD 0.01
#define LH_BUNDLE_PHASE_MAX_SE_RAD 5e-3
#define LH_BUNDLE_PHASE_MAX_RAD 0.2

typedef struct lh_bundle_cal_fit {
    int ok;
    int iterations, windows, hits;
    double phase_rad[2], tilt_rad[2]; /* fitted (what cal holds when ok) */
    double se_rad[2];             /* the phases' standard errors */
    double rms_before_rad, rms_after_rad;
    char err[128];                /* why not, when ok is 0 */
} lh_bundle_cal_fit;

/* Windows w[0..nw) (nw <= LH_BUNDLE_WINDOWS), each head station_from_head
 * at its time (the start); only obs of `station` count. terms: which to
 * fit (LH_BUNDLE_FIT_*; 0: none, the windows' poses alone, what cal as it
 * stands gives); the others stay as cal has them. cal[2]: every
 * term's start. When res->ok, cal's fitted terms and the windows' heads
 * are the fit's; else cal is left as it came. Returns 0 when res->ok, -1
 * otherwise. */
int lh_bundle_fit_cal(int gen, int station, int terms, lh_bundle_window *w, int nw, lh_axis_cal cal[2],
                      lh_bundle_cal_fit *res);

#endif
