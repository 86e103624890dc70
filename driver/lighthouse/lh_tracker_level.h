/*
 * lh_tracker_level: which way is up in the tracker's world, and turning the
 * world level when a better up arrives.
 *
 * Sources of up, each with the error it is taken to have (the weights):
 *   - LH_UP_REST: a detected rest (lh_level_rest below: gyro still, the
 *     specific force steady and near g, for LH_LEVEL_REST_MIN_S), its mean
 *     specific force. 0.3 deg: a calibrated accelerometer's residual bias
 *     is a few hundredths of a m/s^2 across g.
 *   - LH_UP_OOTX: each placed base station's OOTX gravity (what its own
 *     accelerometer reads: up, in its frame; the sign checked on vive_cal
 *     and index_lh2_cal, where a headset resting on a desk agrees with it),
 *     turned into the world by the station's pose; the stations averaged
 *     with equal weights, 2 deg each: on those captures the stations read
 *     0.3 to 3.6 deg from the resting headset's up (their 8-bit components
 *     and mounting), so a rest outranks them.
 *   - LH_UP_MOTION: a window of tracked motion (lh_level_fit below): the
 *     specific force turned into the world by the tracked orientation and
 *     integrated twice, against the light's positions over the window; what
 *     the light's path does not explain is gravity, to the accelerometer's
 *     bias as at rest: 0.3 deg. It levels a world whose start moved and
 *     whose stations send no OOTX. The first window is short
 *     (LH_LEVEL_FIRST_MOTION_S) and starts LH_LEVEL_MOTION_SETTLE_S after
 *     the world: a re-level turns the world about the headset, which moves
 *     every pose away from it, so it is worth most while the world is
 *     young. A window shorter than LH_LEVEL_MOTION_S is taken as that many
 *     times worse (the first one's up was 0.2-0.5 deg off on hmd-synth's
 *     walks, mostly the stations' nominal terms bending the young world),
 *     so the first full window re-levels again where it disagrees.
 *   - LH_UP_TILT: the orientation filter's up while the headset moves
 *     (fusion.h's tilt; linear acceleration pulls it), 3 deg.
 *   - LH_UP_NONE: nothing measured: the headset's own start orientation is
 *     the world's (90 deg).
 * Before the world exists the newest up given (rest if resting, else the
 * filter's tilt) is the start's (lh_tracker_set_gravity); the world's level
 * then carries that source's error.
 *
 * Re-level: after the world exists, lh_tracker_level_update weighs the
 * sources it has now (the stations' OOTX, the newest rest turned into the
 * world by the pose at its time, the newest motion window's up); when their error is under
 * LH_LEVEL_BETTER times the world's and their up is more than
 * LH_LEVEL_MIN_RAD from the world's y, the world is turned by the smallest
 * rotation taking that up onto y, about the headset's newest position (so
 * its position does not move and its heading does not turn: only its
 * tilt, which is the error being removed). Every station, the start pose,
 * the poses kept and the velocities turn with it; the transform is
 * returned for the filters downstream (track6_rebase) and counted. An up
 * under the threshold only lowers the world's error: a world levelled from
 * a rest is not turned by the stations, so a still start's world never
 * moves. At most one re-level per source improvement: a handful a session.
 *
 * Units: metres, radians; rest lengths in samples of the caller's IMU.
 * Thread rules: part of lh_tracker (one thread at a time); no allocation.
 */
#ifndef HMD_LH_TRACKER_LEVEL_H
#define HMD_LH_TRACKER_LEVEL_H

#include <stdint.h>

#include "lighthouse/lh_project.h"

typedef enum lh_up_source { LH_UP_NONE = 0, LH_UP_TILT, LH_UP_OOTX, LH_UP_REST, LH_UP_MOTION } lh_up_source;

#define LH_LEVEL_REST_MIN_S 0.25
#define LH_LEVEL_MOTION_S 3.0
#define LH_LEVEL_FIRST_MOTION_S 1.0
#define LH_LEVEL_MOTION_SETTLE_S 0.5 /* the filter's orientation pulled onto the light's */
#define LH_LEVEL_MIN_RAD 1.745e-3 /* 0.1 deg */
#define LH_LEVEL_BETTER 0.75

typedef struct lh_tracker_level {
    lh_up_source start_source; /* of the up handed to lh_tracker_set_gravity */
    int made;                  /* the world exists and its level is known */
    lh_up_source source;       /* the world's level came from */
    double sigma_rad;          /* the world's level error (the source's) */
    int have_rest;
    uint64_t rest_ticks;
    double rest_up_model[3];   /* the newest rest's mean specific force, model frame */
    int have_motion;
    double motion_up[3];       /* the newest motion window's up, world (cleared by a re-level) */
    double motion_sigma_rad;   /* and its error */
    uint32_t changes;          /* re-levels made */
    lh_pose new_from_old;      /* the last re-level's transform */
    double last_angle_rad;     /* and its angle */
} lh_tracker_level;

/* Rest detection on raw samples: gyro under 0.05 rad/s, each specific
 * force within 0.5 m/s^2 of the rest's mean and the mean within 0.3 m/s^2
 * of g. Zero is the initial state. */
typedef struct lh_level_rest {
    double sum[3];
    uint32_t n;
} lh_level_rest;

/* One sample (headset or model frame, the caller's; m/s^2, rad/s): the
 * rest's length in samples so far (0: not resting) and its mean in mean. */
uint32_t lh_level_rest_push(lh_level_rest *r, const double gyro_rad_s[3], const double acc_m_s2[3],
                            double mean[3]);

/* The motion window's fit. Per world axis, the light's position p(tau) at
 * tau seconds into the window is p0 + v0 tau + S(tau) - g up tau^2 / 2,
 * with S the specific force (world) integrated twice from the window's
 * start: linear least squares in (p0, v0, g up), one 3x3 system shared by
 * the axes. Chosen over the mean specific force less the velocity's change
 * over the window (the filter's velocity at its two ends): that needs the
 * filter's velocity right at both ends, and a young filter's is off by
 * centimetres a second while its bias state converges (0.5 deg of up over a
 * 1 s window); the light's positions are millimetres off, and the fit uses
 * every one of them. Zero is the empty window. */
#define LH_LEVEL_FIT_RING 64 /* samples kept to put a late light pose on S */
typedef struct lh_level_fit {
    int n;                   /* samples integrated */
    uint64_t t0_ticks, ticks;/* the window's start, its newest sample */
    double v[3], s[3];       /* the specific force integrated once and twice */
    uint64_t ring_ticks[LH_LEVEL_FIT_RING];
    double ring_v[LH_LEVEL_FIT_RING][3], ring_s[LH_LEVEL_FIT_RING][3];
    int ring_n, ring_head;
    double nn[3][3], rhs[3][3]; /* normal equations: basis (1, tau, -tau^2/2); rhs per axis */
    int poses;
} lh_level_fit;

/* One IMU sample's specific force in the world (m/s^2) at ticks, after the
 * previous one (the first starts the window). */
void lh_level_fit_imu(lh_level_fit *f, uint64_t ticks, const double f_world[3]);
/* A light position (world, m) at ticks: 1 when taken (within the kept
 * samples' span). */
int lh_level_fit_light(lh_level_fit *f, uint64_t ticks, const double p_world[3]);
/* The window's length in seconds. */
double lh_level_fit_seconds(const lh_level_fit *f);
/* The up the window gives (unit, world): 1, else 0 (too few poses, or a
 * gravity far from g: not a window to trust). */
int lh_level_fit_up(const lh_level_fit *f, double up[3]);

struct lh_tracker;
/* An up measurement (a specific force, m/s^2, the sensor model's frame)
 * at ticks: before the world, the start's up; after, a REST one is kept for
 * the next lh_tracker_level_update. */
void lh_tracker_level_up(struct lh_tracker *t, uint64_t ticks, const double acc_model[3], lh_up_source src);
/* A motion window's up (LH_UP_MOTION), in the world as it is now, from a
 * window window_s long. */
void lh_tracker_level_world_up(struct lh_tracker *t, const double up_world[3], double window_s);
/* Weighs the sources and re-levels the world when a better one disagrees:
 * 1 and *new_from_old (world after from world before) when it turned. */
int lh_tracker_level_update(struct lh_tracker *t, lh_pose *new_from_old);
/* The up the stations' OOTX gravity gives in the world now; their count
 * (0: none placed with OOTX, up untouched). */
int lh_tracker_level_ootx_up(const struct lh_tracker *t, double up[3]);

#endif
