/*
 * fusion_eskf: error-state Kalman filter with orientation, angular velocity,
 * angular acceleration and gyro-bias states.
 *
 * State: nominal q (headset -> world); per headset axis i a linear state
 * x_i = [omega_i, alpha_i, b_i]; the orientation error dtheta (world frame,
 * q_true = exp(dtheta) * q). Covariance, in the block form it keeps exactly:
 *   (omega_i, alpha_i): a 2x2 P_i per axis (the axes differ once one
 *     saturates: an untrusted axis gets no gyro update);
 *   b_i: variance P_bb, one for the three axes. b enters the gyro update only
 *     as a consider state (below), so its cross-covariances with omega and
 *     alpha start at zero and stay zero, and every axis's P_bb sees the same
 *     prior, Q_b and bias updates: they are equal, so one is kept;
 *   dtheta: the tilt (world x and z) shares one variance Pq for the same
 *     reason (same prior, Q_theta and R_a on both); yaw is unobservable and
 *     not tracked.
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
 *   q' = q * exp(omega_bar dt),  Pq += Q_theta dt, Q_theta = 1e-6 rad^2/s.
 * Measurements:
 *   gyro, per trusted axis:  z_i - b_i = omega_i + n, R = (0.005 rad/s)^2 +
 *                            P_bb: b is a consider state (Schmidt) here, so
 *                            model error in a yank cannot leak into it
 *   zero rate while still:   0 = omega_i + n,  R = (0.001 rad/s)^2 (ZARU:
 *                            pins omega, hence no jitter, at rest). Same H
 *                            as the gyro and independent noise: applied as
 *                            one update with the information-weighted mean
 *                            (R = r1 r2 / (r1 + r2)), the same result as two
 *                            scalar updates for the work of one
 *   bias:                    z = the front end's stillness estimate of b
 *                            (fusion.h: an EMA with 0.25-1 s time constant
 *                            over still periods), H = (0,0,1), R = (5e-4)^2,
 *                            applied while still (only then does it move);
 *                            with no cross-covariance a scalar filter on b.
 *                            Letting ZARU learn b instead learns it in a few
 *                            samples, and a slow hand drift taken for
 *                            stillness becomes a 0.025 rad/s bias (seen on
 *                            index-yank-up-down); the slow average is robust.
 *   gravity, when w_a > 0:   from the gravity reference lp, the specific
 *                            force averaged in this filter's world frame
 *                            (below): r = lp/|lp| x up ~= horizontal part of
 *                            dtheta (H = diag(1,0,1) in world), R_a =
 *                            (sigma_a/g)^2 / w_a, sigma_a = 0.5 m/s^2
 *                            (typical head linear accel); K = Pq / (Pq +
 *                            R_a); q = (1, K r / 2) * q, normalised: exp(K
 *                            r) to first order (exact to 1e-7 relative for
 *                            the < 1e-3 rad steps of a converged filter; a
 *                            start-up step of 0.5 rad comes out 2 % short,
 *                            which the next samples make up). Yaw (world y)
 *                            is unobservable.
 * The gravity reference: the front end's average (fusion.h `accel`: the
 * specific force averaged in the strapdown frame, its age ramp and weight),
 * kept here in the world frame instead of the head frame: each sample
 * enters as u = R(q) a, and each tilt correction turns the average with the
 * frame (lp' = R(c) lp). That is the same vector as R(q) lp_head when the
 * strapdown rate is this filter's omega (the front end's own extrapolation
 * of a held axis decays faster, tau 20 ms; with this filter's 40 ms the
 * inclination on the synthetic scenes past the gyro range is 0.32 / 0.46
 * deg RMS instead of 0.25 / 0.35, fast-turn / wrap-mid-turn; VQF 0.99 /
 * 1.21; every other scene within 0.001 deg, still 0.0067 -> 0.0022). It
 * needs no quaternion exponential and no rotation of the average by the
 * rate. The correction of a sample uses the average, its weight and 1/|lp|
 * as of the previous sample, and the sample is blended in after it: a 1 s
 * average moves by ~1e-3 of itself per sample, and so neither u = R(q) a
 * nor a square root or division lies on the chain from one sample's q to
 * the next's. 1/|lp| is one Newton step from the previous one (relative
 * error 1.5 d^2 for a change d of |lp|, < 1e-5); a change over 1 % (the
 * start) takes the square root.
 * Saturated or non-finite axes get no gyro update: omega follows the process
 * model (extrapolation with a decaying alpha), bounded below by the clipped
 * reading since the true rate is at least that. Against truth on 20
 * synthetic fast turns past the range (550-1000 deg/s, 0.2 and 0.4 s, two
 * seeds) tau = 40 ms is the optimum of this family: body-rotation error at
 * the clip's end 4.6 deg mean, against 6.8 at tau 20 ms, 11.5 at 10 ms and
 * 17.6 when omega is held at the clip level; a peak-and-return model scored
 * 8.9-17. Holding or faster decay scores better on index-yank-up-down's
 * prediction error only because its reference is this same extrapolation.
 * Only the accelerometer's centripetal term (omega^2 r about the neck)
 * beat it (0.2 deg, with the synthetic lever arm known): not done, as the
 * fixed-pivot model it rests on (linear acceleration = alpha x r + omega x
 * (omega x r), r from the pivot to the IMU, linear in r) does not hold on
 * index-yank-up-down. Its linear acceleration (accel minus R^T g, R from
 * this filter; 0.21 m/s^2 RMS per axis while still, so g is removed well)
 * while moving (|omega| > 1 rad/s, nothing clipped, 785 samples) is 15.9
 * m/s^2 RMS per axis; the best single lever arm (least squares, alpha from
 * a 5-sample slope of the gyro: r = (0.035, 0.006, -0.130) m) leaves 14.1,
 * 21 % explained (19-38 % for |omega| over 0.5-4 rad/s; 6-23 % with an
 * 11-51 ms moving average taken off both sides, for a pivot that moves
 * slowly); a free r per 250 ms window explains 7-68 % and swings from
 * -0.45 to 1.17 m. The headset is translated (31-47 m/s^2 at rates under
 * 9 rad/s), not turned about a fixed pivot. The same fit on the synthetic
 * shake finds (0.001, 0.098, -0.085) m against the true (0, 0.10, -0.09),
 * 94 % explained. The signal
 * a clip would be read from, omega^2 |r| ~ 9-22 m/s^2 at 8.5-13 rad/s, is
 * below that residual, and so is the tangential alpha x r (10 m/s^2 of
 * residual is 75 rad/s^2 of alpha at 0.13 m): neither the clipped rate nor
 * an instant alpha can be read from the accelerometer on this recording.
 *
 * Approximation, on purpose: the cross-covariances between dtheta and the
 * rate states are dropped (a cascade: the rate filters feed the attitude
 * filter). With a 1 kHz gyro they carry almost nothing, and the block form
 * costs 3 x 2-state scalar updates plus 1 scalar attitude update instead of
 * a 12x12 Riccati step (~3000 flops): about 1/30 of the work.
 *
 * Always finite: the front end hands over finite, bounded input (|gyro| <=
 * 35 rad/s, |b| <= 0.2 rad/s, 0 < dt <= max_dt_s, |a| <= 2000 m/s^2, 0 <=
 * w_a, k <= 1). From it every state stays finite: omega, alpha and b are
 * limited each step (35 rad/s, 5000 rad/s^2, 0.2 rad/s); P's predict adds
 * Q > 0 and its update multiplies by R / (P + R) in (0, 1), with P_00
 * bounded at 1e6 for an axis that is never trusted; lp is a convex blend of
 * bounded vectors turned by rotations; q ends normalised (quat_normalize
 * returns the identity for anything non-finite). So the step has no
 * finiteness test and the front end no last line of defence for it
 * (test_garbage_inputs, test_accel_beyond_range).
 *
 * Shared covariance: the axes' (omega, alpha) covariances differ only by
 * the gyro updates an untrusted axis misses. While every axis is trusted
 * and the three are equal to the bit, one computation serves all three,
 * bit for bit what three would give; after a clip the recursion brings
 * them together again (25 samples after the yank's clip,
 * test_eskf_shared_covariance; 7007 of index-yank-up-down's 7105 samples
 * take the shared path).
 *
 * Cost: ~130 flops, two rotations (one quaternion product), one exp, two
 * divisions while moving (four while still: ZARU and bias), no sqrt or
 * exp() in the usual sample: everything that depends on dt alone is
 * cached for the last two dt (a period that is not a whole number of
 * ticks alternates it by one). What bounds the speed is not the flop
 * count but the latency of the dependency chains within a sample (a
 * 2-vCPU VM's out-of-order window holds a fraction of one update): the
 * changes that took chains apart gained, those that only cut instructions
 * did not (FMA, -O3, loop unrolling: 0 %).
 * Measured with hmd-bench predict's fusion_update_ns and, step by step,
 * the old and new code built into one process and timed alternately (min
 * of 40 passes over index-yank-up-down), on a 2-vCPU AMD EPYC VM at 2.45
 * GHz whose "fast phase" is the one to compare (the same binary runs 1.5x
 * slower for minutes at a time there):
 *   the form before, front end's head-frame average            123 ns
 *   average in this frame, front end's rate work skipped       117
 *   its weight and 1/|lp| from the previous sample             107
 *   no restart test (see Always finite), Newton 1/|lp|          98
 *   dt terms cached for two dt                                  94
 *   shared covariance (a flag, not six compares per sample)     90
 * (1244 -> 992 instructions per update.) The front end's part is now ~21
 * ns of the 90 (the ESKF step replaced by a trivial one). Over the bench's
 * scenes: 87.7-94.9 ns moving, 96.7-97.6 still: on the still Vive
 * recording, switching off this step's still-only work (ZARU, the bias
 * update) saves 3 ns and the front end's bias learning 5; folding ZARU's
 * division into the gain's (one division fewer on the chain) saved
 * nothing, and was not kept. On the first development
 * VM the form before measured 78-88 ns, where every loop ran 1.2-1.6x
 * faster.
 */
#ifndef HMD_TRACKING_FUSION_ESKF_H
#define HMD_TRACKING_FUSION_ESKF_H

#include "tracking/fusion_types.h"

#define FUSION_ESKF_ALPHA_TAU_S 0.04
#define FUSION_ESKF_ALPHA_STD 50.0

/* What the step needs of dt alone: phi = exp(-dt / tau), gk = tau (1 - phi),
 * 2 gk, gk^2, phi^2, Q_alpha, Q_omega and Q_b for that dt. */
typedef struct eskf_dt_terms {
    double dt, phi, gk, gk2, gkk, phi2, qa, qw, qb;
} eskf_dt_terms;

/* Structure of arrays, index = headset axis: one loop runs the three axis
 * filters side by side. */
typedef struct fusion_eskf {
    double om[3], al[3], b[3];  /* omega, alpha, bias per axis */
    double p00[3], p01[3], p11[3]; /* covariance of (omega, alpha), per axis */
    double pb;                     /* variance of b, the same on every axis */
    double pq;         /* tilt error variance (world x and z), rad^2; see above */
    double sa2;        /* (sigma_a / g)^2, set on the first step */
    int started;
    eskf_dt_terms dtc[2]; /* for the last two dt seen, see fusion_eskf.c */
    int dtc_next;
    int cov_shared; /* the axes' (omega, alpha) covariances are equal (fusion_eskf.c) */
    double acc_lp[3]; /* the gravity reference: specific force averaged in this
                         filter's world frame, m/s^2 (fusion_eskf.c) */
    double lp_n2, lp_inv_n; /* |acc_lp|^2 and 1 / |acc_lp| after the last sample */
} fusion_eskf;

/* bias_seed: initial b (rad/s), may be NULL for zero. */
void fusion_eskf_init(fusion_eskf *m, const double bias_seed_rad_s[3]);
void fusion_eskf_step(fusion_eskf *m, const fusion_step *in, fusion_state *st);

#endif
