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

#endif
