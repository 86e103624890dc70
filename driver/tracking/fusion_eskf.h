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
 *   std FUSION_ESKF_ALPHA_STD (50 rad/s^2, a brisk head turn).
 *   Q_omega = 1e-2 dt (rad/s)^2, Q_alpha = std^2 (1 - phi^2), Q_b = 1e-6 dt.
 *   q' = q * exp(omega dt),  Pq += Q_theta dt, Q_theta = 1e-6 (1 +
 *   |omega_h|^2 / omega_r^2) rad^2/s, omega_r = 0.4 rad/s, omega_h the
 *   rate about the horizontal axes (omega less its part along world up,
 *   the second row of R(q)): a gyro's scale and axis-alignment errors
 *   turn the attitude in proportion to the rate, and what turns about a
 *   horizontal axis turns the tilt (a turn about the vertical turns the
 *   heading). So the tilt is less certain the faster the head pitches or
 *   rolls, and the accelerometer's pull is quicker then (gain ~ sqrt(
 *   Q_theta / S_a): its time constant 1.3 s at rest, 0.5 s at 1 rad/s,
 *   0.13 s at 4 rad/s), while a fast yaw, whose lever arm puts centripetal
 *   acceleration into the reference, keeps the slow gain. The trade-off
 *   it resolves is measured on BROAD: a fixed time constant short enough
 *   for the tapping trial's fast turns (0.1-0.3 s) passes the slow
 *   trials' translation (their tilt error +20-40 %); one long enough for
 *   those lets the fast turns' gyro error stand (bench: broad.csv).
 *   A reported rate is the mean over the interval that it ends (what a
 *   sensor's averaging or decimation filter hands out), so the interval
 *   is integrated with this sample's rate, not the trapezoid of two: on
 *   BROAD's tapping trial the trapezoid's half-sample lag between the
 *   attitude and the accelerometer sample it turns into the world frame
 *   costs a third of the inclination error (bench: broad.csv).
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
 *   bias, while still:       z = the front end's stillness estimate of b
 *                            (fusion.h `still`: the mean over the stillness
 *                            seen), H = (0,0,1), R = (5e-4)^2; with no
 *                            cross-covariance a scalar filter on b. Letting
 *                            ZARU learn b instead learns it in a few samples,
 *                            and a slow hand drift taken for stillness
 *                            becomes a bias; the long mean is robust.
 *   bias, while moving:      once the tilt has settled (Pq below twice its
 *                            steady state at the current rate, sqrt(Q_theta
 *                            S_a); the reference a second old; no
 *                            accelerometer clip within the reference's
 *                            second-stage tau), the tilt corrections are on
 *                            average the drift the bias error makes, R(q) b
 *                            as the reference averaged it: b -= H^T
 *                            theta_c / tau_b, tau_b = 100 s, H = R(q)
 *                            low-passed over the reference's lag at rest
 *                            (its second stage plus the correction's time
 *                            constant); the heading axis gets nothing
 *                            (unobservable). Against the steady state at
 *                            rest, the gate would shut whenever the head
 *                            pitches or rolls faster than ~omega_r, most
 *                            motion; through this sample's R(q), a drift
 *                            averaged while the head turned would go to the
 *                            axes the head has now. Not while Pq is high
 *                            (the start, after a gyro clip) nor after an
 *                            accelerometer clip: those corrections remove
 *                            a tilt error, or the error of the clip's
 *                            excess (a guess) that the reference holds, not
 *                            a drift.
 *   gravity, when w_a > 0:   from the gravity reference lp (below): r =
 *                            lp/|lp| x up ~= horizontal part of dtheta
 *                            (H = diag(1,0,1) in world), R_a = S_a / (dt
 *                            w_a), S_a = Q_theta tau_c^2: a noise density,
 *                            so that the steady gain is dt / tau_c at any
 *                            sample rate (tau_c = 1.3 s at rest, shorter
 *                            while turning, see Q_theta; a per-sample R made
 *                            the correction 1.6 s at 1 kHz and 3 s at 286
 *                            Hz); K = Pq / (Pq + R_a); q = (1, K r / 2) * q,
 *                            normalised: exp(K r) to first order (exact to
 *                            1e-7 relative for the < 1e-3 rad steps of a
 *                            converged filter). w_a = the front end's weight
 *                            of |lp| (fusion.h `accel`) times the
 *                            reference's trust, its age / 1 s.
 * The gravity reference: the specific force, u = R(q) a, low-passed in this
 * filter's world frame; each tilt correction turns its states with the
 * frame, so it stays the strapdown-frame average (VQF's idea, Laidig & Seel
 * 2023). Two stages, time constants in seconds:
 *   1. a mean weighted by age (weights 1, 2, 3, ...) for its first 0.2 s,
 *      then exponential, 0.1 s: at the start its error from a bounded motion
 *      falls as swing / t^2 (a plain mean's hard edge costs v(0) / t). It
 *      takes out what is fast (taps, a 2 Hz shake at 4 g) before stage 2;
 *      its lag adds to the reference's, so it is no longer than that;
 *   2. a second-order Butterworth low-pass (omega_n = sqrt 2 / 2.5 s, VQF's
 *      form), semi-implicit Euler. Against a cascade of two first-order
 *      stages of the same lag it attenuates linear acceleration (the second
 *      derivative of a bounded position, so ~omega^2 in spectrum) about 1.5
 *      times better, and it keeps the gyro's ramp error (bias) as small:
 *      on BROAD's slow trials it is most of the gain over the 1 s average.
 *      Until the reference is 2.5 s old it is a mean weighted by age over
 *      its whole life (error from a bounded motion ~ swing / t^2); then
 *      stage 2 starts, at rest, from world up at that mean's length, the
 *      tilt the filter holds then (from the mean itself it keeps that
 *      instant's residue for seconds).
 * The reference restarts (young) when stillness begins: the accelerometer
 * then reads gravity alone, and what the reference held was averaged in a
 * frame that a clip may have turned. The old reference is kept: when the
 * rest ends before the new one is as old, and the two agree within 0.3
 * deg (no turned frame found), the old one is taken back, since a young
 * mean weighted towards the newest sample takes the motion after a short
 * rest for gravity (BROAD 32: 5 deg within 2 s). While still, the reference's tilt
 * from up is the tilt error itself, and Pq is raised to its square when
 * below: a clip's turn beyond its bound goes at once (test_tracking_clip).
 * Clips. A clipped accelerometer axis enters the reference at its clip
 * level and, once the clip is over, with the excess its edge slopes imply
 * (fusion_clip.h): on BROAD's fast trial the tilt error fell from 49 deg
 * (clipped samples left out) to 6. A clipped gyro axis gets no gyro update;
 * its rate is the reading, the bound the true rate is known to exceed, plus
 * this model's own extrapolation of the slope it entered with (alpha,
 * decaying with tau), and once the clip is over fusion_clip's cubic through
 * its edges replaces that guess: q turns by the difference, one sample
 * after the clip's end, and the accelerometer waits for it (no gravity
 * update on that sample). A fill is a guess with an error of its own,
 * sigma_f = 20 % of its part about the horizontal axes (the tilt; what
 * turns about the vertical turns the heading only): the cubic is flatter
 * than a peak that reaches 2-3 times the range, as BROAD's fast rotation
 * trials do (0.15-0.3 s clips hiding 60-80 deg each). The tilt variance
 * grows by sigma_f^2. That alone does not bring the tilt back: the
 * reference was averaged in the frame before the fill and agrees with it.
 * So where sigma_f is above the reference's own error in fast motion (3
 * deg), the reference's content is worth less, and its age is cut to
 * 2.5 s (3 deg / sigma_f)^2: it becomes a mean weighted by age again,
 * seeded with what it held, and the samples after the fill outweigh it
 * within a fraction of a second (at 60 deg, sigma_f 12 deg: 0.16 s). A
 * small fill (BROAD's fast translation: 0.6-3.7 deg) changes nothing. A
 * rejected fill (held) grows the variance as (sigma_x T)^2 over the
 * clip's duration T, sigma_x = 2 rad/s, so that the accelerometer takes
 * the tilt back at once.
 * Holding the reading instead, with the accelerometer snapping the tilt
 * back at the clip's end, loses what the clip hides until the reference
 * brings it back (19 deg on a synthetic 700 deg/s yank read by a 500 deg/s
 * gyro, against 3.7 at worst here), yet scores better on BROAD's fast
 * trial (about 1.0 against 1.4 deg RMS, max 5 against 7) although the
 * fills match its optical truth's missing rotation (fusion_clip.h). The
 * reason is a cancellation: against the truth (taken 0.75 samples earlier,
 * where it agrees with the gyro outside the clips to 0.2 deg per 100 ms),
 * the tilt error changes across each clip by the fill's residual, -0.2 to
 * +0.4 deg, held by the hidden rotation, -0.1 to -2.6 deg; between the
 * clips both drift the other way, +0.3 to +2.6 deg per interval (the gyro
 * in that second of fast motion, not the clips), and the held losses
 * happen to cancel that drift.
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
 * bounded at 1e6 for an axis that is never trusted and Pq at 10; the
 * reference is a convex blend (stage 1, and a clip's excess bounded by its
 * level) followed by a damped second-order filter far inside its
 * stability bound, of bounded vectors turned by rotations; q ends normalised (quat_normalize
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
 * The gravity reference's second stage, the clip trackers' history and
 * the motion bias add ~20 flops, two rows of R(q) every 16 samples and no
 * division to the usual sample; the rate-dependent Q_theta ~15 flops,
 * kept off the chain by taking the previous sample's rate. Measured with
 * hmd-bench predict's fusion_update_ns and, for a change, the old and new code built into one
 * process and timed alternately (min of 40 passes; the VM has slow and
 * fast phases, so only such A/B pairs compare): the numbers are in the
 * commit messages.
 */
#ifndef HMD_TRACKING_FUSION_ESKF_H
#define HMD_TRACKING_FUSION_ESKF_H

#include "tracking/fusion_clip.h"
#include "tracking/fusion_types.h"

#define FUSION_ESKF_ALPHA_TAU_S 0.04
#define FUSION_ESKF_ALPHA_STD 50.0

/* What the step needs of dt alone: phi = exp(-dt / tau), gk = tau (1 - phi),
 * 2 gk, gk^2, phi^2, Q_alpha, Q_omega and Q_b for that dt. */
typedef struct eskf_dt_terms {
    double dt, phi, gk, gk2, gkk, phi2, qa, qw, qb, qth;
    double wn2dt, dampdt; /* the gravity reference's omega_n^2 dt and 2 zeta omega_n dt */
    double ra;            /* R_a at w_a = 1 for this dt: S_a / dt */
} eskf_dt_terms;

/* Structure of arrays, index = headset axis: one loop runs the three axis
 * filters side by side. */
typedef struct fusion_eskf {
    double om[3], al[3], b[3];  /* omega, alpha, bias per axis */
    double p00[3], p01[3], p11[3]; /* covariance of (omega, alpha), per axis */
    double pb;                     /* variance of b, the same on every axis */
    double pq;         /* tilt error variance (world x and z), rad^2; see above */
    double wh2;        /* the last |omega|^2 about the horizontal axes, (rad/s)^2 */
    int started;
    eskf_dt_terms dtc[2]; /* for the last two dt seen, see fusion_eskf.c */
    int dtc_next;
    int cov_shared; /* the axes' (omega, alpha) covariances are equal (fusion_eskf.c) */
    double acc_lp[3]; /* the gravity reference: specific force low-passed in this
                         filter's world frame, m/s^2 (fusion_eskf.c) */
    double acc_lv[3]; /* its rate of change, m/s^3 (the filter is second order) */
    double acc_m1[3]; /* the first stage: a 0.1 s running mean */
    double acc_young[3]; /* the reference while young: a mean weighted by age */
    double mb_sum[3];    /* tilt corrections summed for the motion bias (world) */
    int mb_count;
    double mb_h[2][3];   /* world x and z seen from the headset (rows 0 and 2 of
                            R(q)), low-passed: the motion bias's observation */
    double mb_h_dt;      /* since mb_h was last blended, s; < 0: not yet taken */
    int mb_h_count;      /* samples since then */
    double acc_clip_age_s; /* since an accelerometer axis was last clipped, s,
                              capped at the reference's second stage's tau */
    double ref_age_s; /* since the reference (re)started */
    double kept_lp[3], kept_lv[3], kept_young[3], kept_age_s; /* the reference as the
                         last rest began (fusion_eskf.c) */
    int was_still;    /* the previous sample was still */
    fusion_clip acc_clip[3]; /* per headset axis: the accelerometer's clips */
    fusion_clip_gyro gyro_clip; /* the gyro's clips (fusion_clip.h) */
    double lp_n2, lp_inv_n; /* |acc_lp|^2 and 1 / |acc_lp| after the last sample */
} fusion_eskf;

/* bias_seed: initial b (rad/s), may be NULL for zero. */
void fusion_eskf_init(fusion_eskf *m, const double bias_seed_rad_s[3]);
void fusion_eskf_step(fusion_eskf *m, const fusion_step *in, fusion_state *st);

#endif
