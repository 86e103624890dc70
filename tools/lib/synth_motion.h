/*
 * synth_motion: analytic head motion, the ground truth of a capture.
 *
 * Orientation is given in closed form as yaw (about world y), pitch (about
 * x), roll (about z): R = Ry(yaw)·Rx(pitch)·Rz(roll), headset→world, frames
 * as OpenXR (x right, y up, z back; gravity −y in world). The angular
 * velocity in the headset frame follows exactly from the angle rates, so the
 * quaternion *is* the exact integral of the reported rate (no numeric drift).
 * Specific force adds a neck model: the IMU sits at a fixed lever arm from a
 * pivot at SYNTH_PIVOT_Y above the world origin, which stays put except in
 * the walk profile, where it moves (its acceleration is in the force too).
 * Position: the headset frame's origin is the IMU; pos is where it is in
 * the world (pivot + R·lever), metres.
 *
 * Time t is physical seconds since the first IMU sample. Pure functions.
 */
#ifndef HMD_TOOLS_SYNTH_MOTION_H
#define HMD_TOOLS_SYNTH_MOTION_H

#include <stdint.h>

typedef enum synth_profile {
    SYNTH_PROFILE_STILL = 0,
    SYNTH_PROFILE_LOOK_AROUND = 1, /* slow yaw/pitch sinusoids, ~30-50 deg/s */
    SYNTH_PROFILE_FAST_TURN = 2,   /* yaw turns peaking at 600 deg/s: gyro saturates */
    SYNTH_PROFILE_SHAKE = 3,       /* small oscillations at 3-5 Hz */
    SYNTH_PROFILE_WALK = 4,        /* slow walk: pivot over +-0.5 m at <0.35 m/s, head turns */
    SYNTH_PROFILE_COUNT
} synth_profile;

/* "still", "look-around", "fast-turn", "shake", "walk". */
const char *synth_profile_name(synth_profile p);
/* -1 when the name is unknown. */
int synth_profile_from_name(const char *name);

/* One sinusoid term of an angle: amp·sin(2π·freq·t + phase). */
typedef struct synth_wave {
    double amp_rad, freq_hz, phase_rad;
} synth_wave;

typedef struct synth_motion {
    synth_profile profile;
    synth_wave yaw[2], pitch[2], roll[2];
    /* fast-turn: sin² rate pulses on yaw, alternating in sign. */
    double turn_peak_rad_s, turn_len_s, turn_every_s, turn_first_s;
    double lever_m[3];  /* IMU position from the neck pivot, headset frame */
    synth_wave walk[3][2]; /* pivot displacement per world axis (amp_rad read as metres) */
} synth_motion;

typedef struct synth_truth {
    double q[4];        /* w, x, y, z: headset→world */
    double omega[3];    /* rad/s, headset frame */
    double force[3];    /* specific force, m/s^2, headset frame */
    double pos[3];      /* headset (IMU) position in the world, m */
} synth_truth;

#define SYNTH_GRAVITY 9.80665
#define SYNTH_PIVOT_Y 1.5   /* neck pivot height over the world origin, m */

/* Sets up a profile; `phase_seed` varies the phases between seeds. */
void synth_motion_init(synth_motion *m, synth_profile p, uint64_t phase_seed);
void synth_motion_eval(const synth_motion *m, double t, synth_truth *out);
/* The rotation matrix of a unit quaternion (w, x, y, z). */
void synth_quat_to_rot(const double q[4], double R[3][3]);
/* Angular velocity only (rad/s, headset frame). */
void synth_motion_omega(const synth_motion *m, double t, double omega[3]);

#endif
