/*
 * lh_project: the forward model of a base station. A point in the world, the
 * station's pose and its per-axis factory calibration give the angle each
 * axis (LH1 rotor, LH2 laser plane) reports for that point; with the
 * derivative, for the solvers.
 *
 * Frames. A pose maps points from its own frame into its reference frame:
 * x_ref = q x + p (q as in tracking/quat.h). A station's frame: it looks
 * along its -z, y up, x to the right as seen from behind it. The headset's
 * frame is lh_types.h's (x right, y up, z back).
 *
 * Angles, with (X, Y, Z) = (x, y, -z) a point in the station frame, Z > 0 in
 * front of it. Nominal calibration (all terms zero) first:
 *   LH1 axis 0 (first rotor, sweeps along x):   a0 = atan2(-X, Z)
 *   LH1 axis 1 (second rotor, sweeps along y):  a1 = atan2( Y, Z)
 *   LH2 plane p, tilted by A = pi/6 (p = 0) or -pi/6 (p = 1) from vertical:
 *       a = atan2(Z, X) - asin(tan(A) Y / sqrt(X^2 + Z^2)) - pi/2
 *     (the angle the rotor has turned from pointing at the station's axis
 *     when its plane crosses the point; 0 at X = Y = 0).
 * LH1 angle 0 is the centre of the sweep slot, pi per 400,000 ticks from the
 * sync's start: a = (hit - sync) pi / 400000 - pi/2. These are libsurvive's
 * conventions (src/survive_reproject*.c), so its angles, poses and OOTX terms
 * mean the same here and an LH1 decode or a synthetic pulse can be checked
 * against it.
 *
 * Calibration (lh_axis_cal, radians, as OOTX gives them). LH1, for the axis
 * with u its own coordinate (-X for axis 0, Y for axis 1) and v the other
 * (Y for axis 0, X for axis 1):
 *   b = atan2(u, Z) - phase - asin(tilt v / sqrt(u^2 + Z^2))
 *   a = b + gib_mag sin(b + gib_phase) + curve atan2(v, Z)^2.
 * LH2: tilt adds to A; curve and the
 * ogee wave (ogee_mag sin(. + ogee_phase)) bend the plane through
 * libsurvive's fixed power series in the elevation; gib_mag, gib_phase and
 * phase act on the rotor angle as for LH1.
 *
 * Every asin argument is clamped to [-1, 1] (its derivative then zero), so a
 * point anywhere gives a finite angle; a point behind the station (Z <= 0)
 * gives an angle too but lh_visible says it cannot be seen.
 *
 * Thread rules: pure functions. Cost: one axis with its gradient is a few
 * dozen transcendental calls carried as value + 3 partials (forward-mode
 * dual numbers), so the model is written once and its derivative cannot
 * drift from it.
 */
#ifndef HMD_LH_PROJECT_H
#define HMD_LH_PROJECT_H

#include "lighthouse/lh_types.h"
#include "tracking/quat.h"

typedef struct lh_pose {
    quat q;      /* rotation, own frame -> reference frame */
    double p[3]; /* own origin in the reference frame, metres */
} lh_pose;

static inline lh_pose lh_pose_identity(void) { return (lh_pose){{1, 0, 0, 0}, {0, 0, 0}}; }
/* out = pose(in); out may alias in. */
void lh_pose_apply(const lh_pose *pose, const double in[3], double out[3]);
/* The inverse pose: maps the reference frame back into the own frame. */
lh_pose lh_pose_inverse(const lh_pose *pose);
/* a_from_c = a_from_b * b_from_c. */
lh_pose lh_pose_compose(const lh_pose *a_from_b, const lh_pose *b_from_c);
/* The solvers' update: d[0..2] added to the position (metres), the
 * rotation exp(d[3..5]) applied on the reference side (radians). */
lh_pose lh_pose_step(const lh_pose *pose, const double d[6]);

/* Angle of one axis for a point in the station's own frame; with grad not
 * NULL, d angle / d point (station frame) in grad[3]. gen is lh_gen; axis 0
 * or 1. An unknown gen or axis gives NAN. */
double lh_project_axis(int gen, int axis, const lh_axis_cal *cal, const double p_station[3],
                       double grad[3]);

/* For LH1: d angle / d phase and d angle / d tilt of one axis (cal, a point
 * in the station's frame, as lh_project_axis), in closed form: what a fit
 * of those terms needs (lh_bundle_fit_cal). Returns 0, -1 for LH2 or a bad
 * axis (both then 0). */
int lh_project_axis_dterms(int gen, int axis, const lh_axis_cal *cal, const double p_station[3], double *d_phase,
                           double *d_tilt);

/* Angle of one axis for a sensor at s_head (headset frame) on a headset at
 * world_from_head seen by a station at world_from_station. With jac not
 * NULL, jac[6] = d angle / d (dp, dtheta) of the headset pose perturbed as
 * p' = p + dp, q' = exp(dtheta) q (both in the world frame). */
double lh_project_sensor(int gen, int axis, const lh_axis_cal *cal,
                         const lh_pose *world_from_station, const lh_pose *world_from_head,
                         const double s_head[3], double jac[6]);

/* Whether a sensor (position and unit normal in the headset frame) can see a
 * station: in front of it (Z > 0) and its normal within acos(min_cos) of the
 * direction to the station (min_cos 0: facing it at all). */
int lh_visible(const lh_pose *world_from_station, const lh_pose *world_from_head,
               const double s_head[3], const double n_head[3], double min_cos);

#endif
