/*
 * fusion_eskf: error-state Kalman filter with orientation, angular velocity,
 * angular acceleration and gyro-bias states.
 *
 * State: nominal q (headset -> world); per headset axis i a linear state
 * x_i = [omega_i, alpha_i, b_i] with covariance P_i (3x3); the orientation
 * error dtheta (world frame, q_true = exp(dtheta) * q) with diagonal
 * covariance Pq (world x, y, z).
 *
 * Process model (per sample, dt from ticks):
 *   omega' = omega + tau (1 - phi) alpha,  alpha' = phi alpha,  b' = b
 *   phi = exp(-dt / tau): alpha is a first-order Gauss-Markov process with
 *   correlation time tau = FUSION_ESKF_ALPHA_TAU_S (0.04 s) and stationary
 *   std FUSION_ESKF_ALPHA_STD (50 rad/s^2, a brisk head turn); it is what
 *   makes alpha decay instead of growing without bound while a saturated axis
 *   has no measurement.
 *   Q_omega = 1e-2 dt (rad/s)^2, Q_alpha = std^2 (1 - phi^2), Q_b = 1e-6 dt
 *   (b then tracks its measurement below within ~20 ms).
 *   q' = q * exp(omega_bar dt),  Pq += (Q_theta dt) I, Q_theta = 1e-6 rad^2/s.
 * Measurements:
 *   gyro, per trusted axis:  z_i - b_i = omega_i + n, R = (0.005 rad/s)^2 +
 *                            P_bb: b is a consider state (Schmidt) here, so
 *                            model error in a yank cannot leak into it
 *   zero rate while still:   0 = omega_i + n,  R = (0.001 rad/s)^2 (ZARU:
 *                            pins omega, hence no jitter, at rest)
 *   bias:                    z = the front end's stillness estimate of b
 *                            (fusion.h: an EMA with 0.25-1 s time constant
 *                            over still periods), H = (0,0,1), R = (5e-4)^2,
 *                            applied while still (only then does it move).
 *                            Letting ZARU learn b instead learns it in a few
 *                            samples, and a slow hand drift taken for
 *                            stillness becomes a 0.025 rad/s bias (seen on
 *                            index-yank-up-down); the slow average is robust.
 *   gravity, when w_a > 0:   r = R(q) a/|a| x up ~= horizontal part of dtheta
 *                            (H = diag(1,0,1) in world), R_a = (sigma_a/g)^2 / w_a,
 *                            sigma_a = 0.5 m/s^2 (typical head linear accel);
 *                            q = exp(K r) * q, yaw (world y) is unobservable.
 * Saturated or non-finite axes get no gyro update: omega follows the process
 * model (extrapolation with a decaying alpha), bounded below by the clipped
 * reading since the true rate is at least that.
 *
 * Approximation, on purpose: the cross-covariances between dtheta and the
 * rate states are dropped (a cascade: the rate filters feed the attitude
 * filter). With a 1 kHz gyro they carry almost nothing, and the block form
 * costs 3 x 3-state scalar updates plus 2 scalar attitude updates instead of
 * a 12x12 Riccati step (~3000 flops): about 1/20 of the work.
 *
 * Cost: ~200 flops (the three axes side by side), one rotate, one exp;
 * exp(-dt/tau) only when dt changes. Measured 112-119 ns per fusion_update with
 * the front end (development VM, see fusion_gyro.h): over the 100 ns target
 * on that machine, where one dependent quaternion product takes 17 ns.
 */
#ifndef HMD_TRACKING_FUSION_ESKF_H
#define HMD_TRACKING_FUSION_ESKF_H

#include "tracking/fusion_types.h"

#define FUSION_ESKF_ALPHA_TAU_S 0.04
#define FUSION_ESKF_ALPHA_STD 50.0

/* Structure of arrays, index = headset axis: the three axis filters run
 * side by side, which the compiler turns into vector arithmetic. */
typedef struct fusion_eskf {
    double om[3], al[3], b[3];  /* omega, alpha, bias per axis */
    double p00[3], p01[3], p02[3], p11[3], p12[3], p22[3]; /* covariance
                                   (omega, alpha, b), symmetric, per axis */
    double pq[3];      /* world-frame attitude error variance, rad^2 */
    int started;
    double dt_cached, phi, gk, qa; /* discretisation for dt_cached */
} fusion_eskf;

/* bias_seed: initial b (rad/s), may be NULL for zero. */
void fusion_eskf_init(fusion_eskf *m, const double bias_seed_rad_s[3]);
void fusion_eskf_step(fusion_eskf *m, const fusion_step *in, fusion_state *st);

#endif
