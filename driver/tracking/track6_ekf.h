/*
 * track6_ekf: the 6-DoF pose from every sweep hit, an error-state extended
 * Kalman filter driven by the IMU (track6.h is the simple method: light
 * poses as position measurements; this one is its alternative).
 *
 * Contract
 *   track6_ekf_init(), then track6_ekf_imu() with every raw IMU sample
 *   (gyro and accelerometer, headset frame, biases and all), and
 *   track6_ekf_hit() with every sweep hit in arrival order, with the
 *   station's pose and factory calibration as the tracker has them
 *   (lh_tracker.h: station[].world_from_station, info.axis[]) and the
 *   sensor's position from the model. The filter has no pose of its own to
 *   start from: track6_ekf_seed() with a pose from light (lh_tracker's
 *   solve) starts it, and re-starts it when the hits disagree with it for
 *   long (a world re-solved, a station bumped); it is ignored otherwise.
 *   track6_ekf_get() gives the pose h seconds after the newest IMU sample
 *   and changes nothing. Every output is finite; bad input (non-finite,
 *   ticks going back, an unknown gen or axis) is counted and ignored.
 *
 * Method
 *   Nominal state p, v (light world), q (headset -> light world), b_g, b_a
 *   (headset frame); error state dp, dv, dtheta (world frame: q_true =
 *   exp(dtheta) q), db_g, db_a: 15 values, one 15x15 covariance.
 *   - IMU: p, v, q integrated with the bias-corrected sample (gravity the
 *     light world's -y times gravity_m_s2), the covariance propagated as
 *     F P F^T + Q, F = I + A dt, in place: A is sparse (four 3x3 blocks),
 *     so F touches only the p, v, theta rows of each column and then the
 *     columns of those rows; the bias rows are mirrored, not computed
 *     again; kept symmetric.
 *   - Hit: one scalar update per angle through lh_project_sensor (its
 *     Jacobian is d angle / d(dp, dtheta) in the world frame, the error
 *     state's own). A hit is older than the newest IMU sample by its lag
 *     (arrival order: up to a sweep and the transport), so it is predicted
 *     from the pose moved back by v lag and omega lag, and d / dv = -lag
 *     d / dp. Innovations beyond gate_sigma (Mahalanobis, y^2 / S) are
 *     rejected and counted (reflections, a wrong station pose); 24 of the
 *     last 32 rejected ask for a re-seed. The update is P - k k^T / S
 *     symmetrised, its diagonal floored: the covariance stays positive
 *     definite with 1 kHz propagation between updates.
 *   - A clipped accelerometer (past 4 g): for 0.1 s after one, clip_noise
 *     joins acc_noise, as in track6: the hits lead the velocity. A
 *     clipped gyro alone leaves the acceleration good and frees nothing.
 *   - A clipped gyro axis (past 500 deg/s): the true rate is at least the
 *     reading, by an unknown excess, much the same for the whole clip. The
 *     rate integrated is the reading plus the extrapolation of the slope
 *     the axis entered the clip with (a0 tau (1 - exp(-t / tau)), tau 40
 *     ms: what the orientation filter integrates while a clip lasts,
 *     fusion_clip.h; its cubic fill at the clip's end is not used, as by
 *     then the hits have taken most of what the clip hid). What that
 *     leaves is unknown: the orientation's std about the axis (headset
 *     axis i in the world, R e_i) grows by clip_rate_sigma dt a sample,
 *     in amplitude (P += ((s + sigma dt)^2 - s^2) u u^T), so the hits put
 *     the rest into dtheta, where it is, instead of into the gyro bias
 *     and the position (with the normal gyro_noise the hits were taken as
 *     sure, not gated, and the bias learnt the hidden turn: degrees off
 *     and tens of mm after a fast turn). The excess's std defaults to the
 *     full scale itself: a clip's mean excess reaches the level on BROAD's
 *     fast trials (fusion_clip.h).
 *   - Light lost: no hit accepted for lost_s clears tracked; the IMU
 *     carries the state and P grows as the model says (position_sigma_m).
 *     After hold_s the velocity decays (tau 1 s), as track6's.
 *   - Light back (after lost_s without an accepted hit): the corrections of
 *     the next blend_tau_s go into an offset that decays with blend_tau_s,
 *     so the shown position moves smoothly instead of jumping.
 *   - Prediction: p + v h + a tau (h - tau (1 - exp(-h/tau))) with the
 *     linear acceleration (EMA 10 ms) decaying with tau = 40 ms, as track6;
 *     the orientation moved on by the bias-corrected rate for h.
 *
 * Cost: an IMU update is the 15x15 propagation, a hit the projection with
 * its gradient and the 15-vector update; hmd-bench tracking6 measures both
 * (the IMU update's budget: 300 ns).
 *
 * Units: ticks 48 MHz (the IMU's, unwrapped), metres, seconds, radians,
 * world the light's (y up). Thread rules: a plain value; one thread at a
 * time. No allocation.
 */
#ifndef HMD_TRACKING_TRACK6_EKF_H
#define HMD_TRACKING_TRACK6_EKF_H

#include <stdint.h>

#include "lighthouse/lh_project.h"
#include "tracking/track6.h"

#define TRACK6_EKF_N 15

/* Zero is the default for every field. */
typedef struct track6_ekf_config {
    double acc_noise;    /* accelerometer white noise, (m/s^2)^2 s; 0: 1e-5 */
    double gyro_noise;   /* gyro white noise, (rad/s)^2 s; 0: 1e-7 */
    double acc_walk;     /* accelerometer bias walk, (m/s^2)^2 / s; 0: 1e-5 */
    double gyro_walk;    /* gyro bias walk, (rad/s)^2 / s; 0: 1e-9 */
    double angle_sigma;  /* a hit's angle noise, rad; 0: 1e-3 (what the model
                            leaves unexplained: a sensor's flash offset on
                            LH1, the residual of LH2 solves; smaller gates
                            real hits out) */
    double gate_sigma;   /* 0: 4 */
    double lost_s;       /* 0: 0.1 */
    double hold_s;       /* 0: 5 */
    double blend_tau_s;  /* 0: 0.3 */
    double gravity_m_s2; /* 0: 9.80665 */
    double clip_noise;   /* added to acc_noise for 0.1 s after a clipped sample, as track6's; 0: 300 */
    double clip_rate_sigma; /* rad/s, the std of a clipped gyro axis's excess;
                               0: the clipped reading (the full scale) */
} track6_ekf_config;

typedef struct track6_ekf_stats {
    uint64_t imu, imu_bad;
    uint64_t hits, hits_used, hits_rejected, hits_bad, seeds;
} track6_ekf_stats;

typedef struct track6_ekf {
    track6_ekf_config cfg; /* resolved */
    int have_imu, seeded, want_seed;
    uint32_t world_gen;
    uint64_t ticks;       /* newest IMU sample */
    uint64_t hit_ticks;   /* newest accepted hit */
    uint64_t clip_ticks;  /* newest IMU sample with a clipped axis */
    uint64_t blend_until; /* corrections go into blend before this */
    double p[3], v[3], bg[3], ba[3];
    quat q;
    double omega[3];      /* newest bias-corrected rate, headset frame */
    double acc_lin[3];    /* world linear acceleration, EMA */
    double blend[3];
    double g_prev[3], slope[3];  /* the previous reading; its slope (EMA), rad/s^2 */
    double clip_t[3], clip_a0[3]; /* per gyro axis: time into its clip, the slope it entered with */
    double decay_dt, decay_ema, decay_blend, decay_slope; /* the EMAs' and blend's factors for dt = decay_dt */
    double P[TRACK6_EKF_N][TRACK6_EKF_N];
    uint32_t reject_bits;
    track6_ekf_stats stats;
} track6_ekf;

void track6_ekf_init(track6_ekf *e, const track6_ekf_config *cfg);
/* A raw sample: rad/s and m/s^2, headset frame. */
/* sample_flags: HMD_SAMPLE_* (a clipped axis). */
void track6_ekf_imu(track6_ekf *e, uint64_t ticks, const double gyro_rad_s[3], const double acc_m_s2[3],
                    uint32_t sample_flags);
/* A pose from light (headset -> light world at ticks). Returns 1 when it
 * (re)started the filter, 0 when ignored. */
int track6_ekf_seed(track6_ekf *e, uint64_t ticks, const lh_pose *world_from_head);
/* One hit; s_head the sensor's position (headset frame). Returns 1 used,
 * 0 rejected or ignored. */
int track6_ekf_hit(track6_ekf *e, const lh_hit *hit, const lh_axis_cal *cal, const lh_pose *world_from_station,
                   const double s_head[3]);
/* The pose h seconds ahead; off_q is the identity (this filter's
 * orientation is its own: *orientation, headset -> light world). */
void track6_ekf_get(const track6_ekf *e, double horizon_s, track6_pose *out, quat *orientation);
/* The light world was turned (lh_tracker_level.h): p' = r p + tr, the
 * velocity and orientation through r; the covariance is kept (a turn of a
 * few degrees); world_gen grows. 1 when applied (0: not seeded). */
int track6_ekf_rebase(track6_ekf *e, quat r, const double tr[3]);

#endif
