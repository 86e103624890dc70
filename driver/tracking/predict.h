/*
 * predict: orientation at a future time from the fusion state and a short
 * history of it.
 *
 * Contract
 *   predict_init(), then predict_update() after every fusion_update() with
 *   the new fusion_state (SKIPPED states are ignored, so feeding every state
 *   is fine), then predict_orientation(p, horizon_s) as often as wanted: it
 *   does not change the predictor. horizon_s is clamped to [0, 1] s (NaN:
 *   0). The result is always a finite unit quaternion, headset -> world, the
 *   same frames as fusion.h; identity until a valid state has been seen.
 *
 * Models (omega, alpha in the headset frame; q(h) = q * exp(theta(h)), i.e.
 * the rotation vector theta is integrated in the body frame; the coning term
 * h^3 |omega x alpha| / 12 of a changing axis is neglected, 3e-5 rad at
 * 300 deg/s, 100 rad/s^2, 20 ms):
 *   HOLD          theta = 0
 *   CONST_VEL     theta = omega h
 *   CONST_ACC     theta = c h + alpha h^2 / 2, (c, alpha) a least-squares line
 *                 through the rates of the last fit_window_s (default 6 ms, 7
 *                 samples): c is the line at now, alpha its slope, sigma_alpha
 *                 its std from the residuals. The slope is the mean over the
 *                 window, i.e. alpha of W/2 ago: on index-yank-up-down a 20 ms
 *                 window gave 0.24 deg mean error at 20 ms, 8 ms 0.18, 6 ms
 *                 0.17, 4 ms 0.16; 6 ms keeps a fit after a dropped sample.
 *                 The fit starts again at a clip's end (the first state
 *                 no longer SATURATED): the rates before it were the
 *                 fusion's extrapolation (13.4 rad/s at index-yank-up-down's
 *                 long clip, measured 8.5 after it), and a line through
 *                 both is neither. ADAPTIVE, ESKF, 20 ms, mean / p99 deg:
 *                 index-yank-up-down 0.1097 / 1.061 -> 0.1089 / 1.057,
 *                 fast-turn 0.0785 / 1.96 -> 0.0775 / 1.90, wrap-mid-turn
 *                 0.0762 / 1.85 -> 0.0752 / 1.78 (better at 50 and 100 ms
 *                 too); scenes without a clip unchanged.
 *   SPEED_SCALED  theta = omega h s(|omega|): s ramps (smoothstep) from 0 at
 *                 speed_low (0.01 rad/s) to 1 at speed_high (0.05 rad/s), so a
 *                 still headset's gyro noise (~0.002 rad/s) is not extrapolated
 *                 into jitter while a real turn is.
 *   DES           LaViola 2003 double exponential smoothing on the orientation:
 *                 S1 = slerp(S1, q, a), S2 = slerp(S2, S1, a), a = 1-exp(-dt/T),
 *                 q(h) = slerp(S2, S1, 2 + (a / (1 - a)) h / dt), LaViola's
 *                 2 + a tau / (1 - a) with tau = h / dt in samples of the last
 *                 dt (-> 2 + h/T as dt -> 0), T = 10 ms. Exact on a constant
 *                 rate about a fixed axis once warmed up (~5 T).
 *   KALMAN        the ESKF's own process model (fusion_eskf.h) run forward:
 *                 theta = omega h + alpha tau (h - tau (1 - exp(-h/tau))),
 *                 tau = FUSION_ESKF_ALPHA_TAU_S; with another fusion method,
 *                 alpha is the front end's smoothed derivative.
 *   ADAPTIVE      (the default) the lowest-order model the motion needs, each
 *                 term entering continuously so the choice never jumps:
 *                 - order 0 (hold) below speed_low, order 1 above speed_high,
 *                   smoothstep between (as SPEED_SCALED, on c);
 *                 - order 2 only for the part of alpha that is significant:
 *                   alpha_eff = A max(0, 1 - 3 sigma_alpha / |alpha|)
 *                   (a soft 3-sigma threshold on the fit's slope alpha and
 *                   its std: noise-sized slopes give 0). A, the size, is
 *                   the fusion's alpha when it is a filter state
 *                   (FUSION_FLAG_ALPHA_FILTERED: the ESKF, whose alpha is
 *                   of now, the slope's of W/2 ago), else the slope;
 *                 - alpha_eff decays with tau_alpha = 40 ms (Gauss-Markov, as
 *                   KALMAN): theta = s (c h + alpha_eff tau (h - tau(1-e^(-h/tau))))
 *                                    + corr h;
 *                   s scales the alpha term too: below speed_low the head is
 *                   still and a slope is noise (on the still Vive, gyro-only
 *                   fusion, unscaled alpha doubled CV's error at 100 ms);
 *                   for h << tau this is CONST_ACC, for h >> tau it is CONST_VEL
 *                   with the rate reached after ~tau, which is why it does not
 *                   overshoot at 100 ms where plain CONST_ACC does. 40 ms is a
 *                   quarter period of 6 Hz, above the 1-4 Hz of head motion.
 *                 - corr: the filter's correction rate, how fast its q moves
 *                   beyond the trapezoid of omega that it integrates (the
 *                   ESKF's pull toward gravity, Mahony's feedback), an EMA
 *                   over corr_tau_s = 50 ms; a sample over 0.35 rad/s on an
 *                   axis is a step (first tilt, re-anchor) and counts as 0;
 *                   not after a GAP (dt clamped). Not speed-scaled: the
 *                   still Vive's pose drifts by it too. On index-yank-up-down
 *                   it reaches 6 deg/s after the yanks (0.12 deg in 20 ms).
 *                 Measured on index-yank-up-down (ESKF, deg mean / p99 at
 *                 20 ms; 100 ms mean) and the still Vive (jitter, deg RMS):
 *                   without corr             0.128 / 1.17; 3.93; 2.1e-4
 *                   corr, 10 ms EMA          0.115 / 1.18; 3.90; 5.5e-5
 *                   corr, 50 ms EMA          0.116 / 1.18; 3.90; 6.0e-5
 *                   and the ESKF's alpha as A 0.110 / 1.06; 3.81; 6.0e-5
 *                 (synthetic scenes at 20 ms against truth, before -> after:
 *                 turn-300 0.0242 -> 0.0251, high-noise 0.0719 -> 0.0703,
 *                 shake 0.160 -> 0.157, look-around and drop-5 0.0126 both,
 *                 fast-turn 0.078 -> 0.079). With gyro-only fusion the
 *                 front end's smoothed alpha as A gave 0.131 (slope: 0.111),
 *                 hence the flag.
 *                 50 ms, not 10: a fusion whose corrections are noise (the
 *                 tests' exact-truth feed: q exact, omega noisy) passes 2x
 *                 less of it into the prediction.
 *                 Tried and dropped (same numbers): windows of 3-8 ms (all
 *                 within 0.005), tau_alpha 20-60 ms (20 ms: 100 ms better,
 *                 20 ms worse; 60 ms the reverse), a quadratic fit with a
 *                 decaying jerk (0.15-0.25: a head's jerk does not last
 *                 20 ms), the ESKF model alone while clipped (no gain). A
 *                 Kalman tracker of (omega, alpha) with the ESKF's model,
 *                 whose alpha is of now where the fit's slope is of W/2
 *                 ago, gave 0.108 / 1.07 on the Index but 3x CV's error on
 *                 the 10x-noise synthetic scene (its alpha passes 4.4x more
 *                 white noise than the fit's slope, so the 3-sigma test on
 *                 the fit lets it through; a test scaled to it gave 0.138
 *                 on the Index). The ESKF's alpha gated by its own size
 *                 (not the fit's) did the same: 0.108 / 1.06 on the Index,
 *                 0.177 on high-noise; gated by the fit it is the rule above.
 *                 Why the 0.10 / 0.9 target is not met: of the 7004 scored
 *                 samples, the 99 whose 20 ms window touches a gyro clip
 *                 carry 15 % of the error (while clipped the reference is
 *                 the ESKF's extrapolation, 13.4 rad/s at the clip's end,
 *                 where the measured rate is 8.5: up to 7.5 deg), and a knock
 *                 at 6.08 s (accelerometer at its 29 m/s^2 clip, a 10 ms gyro
 *                 burst) makes most of the rest of the tail. Without those
 *                 99 samples the tracker variant scores 0.090 / 0.88; the
 *                 in-sample best linear predictor of the rates (L1 fit, 7-30
 *                 taps, whole recording) 0.106 / 0.95 (an L2 fit of 1-30
 *                 taps of the ESKF's rate to the 20 ms rotation, whole
 *                 recording: 0.13-0.24 / 1.05-2.2). With the fit's restart at
 *                 a clip's end (above), the default itself scores 0.093 /
 *                 0.89 on the samples whose 20 ms window touches no clip
 *                 (103 of 7085 do; hmd-replay --predict 20 --csv, all
 *                 samples: 0.108 / 1.06). A rate peak's height and length
 *                 under a clip could not be read from the samples before it
 *                 either: a quadratic fit over the last 6-15 ms gives the
 *                 jerk with either sign at the two clips (entry alpha 80-210
 *                 rad/s^2; they lasted 47 and 18 ms). The accelerometer
 *                 would be new information (the lever arm about the neck:
 *                 alpha x r + omega x (omega x r)), but on this recording
 *                 the headset is translated, not turned about a pivot: the
 *                 best lever arm explains 21 % of its linear acceleration
 *                 (numbers in fusion_eskf.h).
 *
 * Cost: update O(1): a history push, plus running sums for the fit of
 * CONST_ACC and ADAPTIVE (and one quaternion product for ADAPTIVE's corr),
 * two slerps for DES; predict: one exp and one product (DES: one slerp),
 * plus the fit's solve from the sums for CONST_ACC and ADAPTIVE (three
 * divisions, three square roots: it was in the update, 1000 times a
 * second, for predictions asked for ~100-300 times). Measured on the
 * 2-vCPU development VM (min of 60 runs), ns per update / per predict:
 * hold 8/34, const-vel 8/35, const-acc 36/36, speed-scaled 8/36, des 135/66,
 * kalman 8/38, adaptive 36/42 before corr; after it (min of 60 passes over
 * index-yank-up-down's ESKF states, a shared machine): const-vel 10/30,
 * const-acc 35/30, adaptive 51/37.
 * With the solve at predict time, the corr's gain and 1/dt cached for two
 * dt and no per-sample copy of the previous state, on another 2-vCPU VM
 * (AMD EPYC 2.45 GHz, slower: the ESKF's fusion_update is 126 ns there
 * against 78-88 above), predict_update alone over index-yank-up-down's
 * stored ESKF states, min of 60 passes, old -> new code back to back:
 * adaptive 86 -> 39 per update, 48 -> 67 per predict; const-acc 65 -> 24,
 * 40 -> 49; hold, const-vel, speed-scaled, kalman 13 -> 12 (35-43 per
 * predict, unchanged); des 166 (63). ESKF + adaptive fusion and predictor
 * update run together: 213 -> 170 ns per sample (fusion alone 126).
 * hmd-bench predict reports the three (fusion_update_ns,
 * predictor_update_ns, predict_ns) per pair and scene. The predictions are
 * the same to the bench's six digits (predict.csv's error columns, every
 * pair and scene; only two medians of 1e-16 deg, pure rounding, moved).
 * Thread rules: a predictor is a plain value; one thread at a time.
 */
#ifndef HMD_TRACKING_PREDICT_H
#define HMD_TRACKING_PREDICT_H

#include <stdint.h>

#include "tracking/fusion_types.h"
#include "tracking/quat.h"

typedef enum predict_method {
    PREDICT_DEFAULT = 0, /* PREDICT_ADAPTIVE */
    PREDICT_HOLD,
    PREDICT_CONST_VEL,
    PREDICT_CONST_ACC,
    PREDICT_SPEED_SCALED,
    PREDICT_DES,
    PREDICT_KALMAN,
    PREDICT_ADAPTIVE,
    PREDICT_METHOD_COUNT
} predict_method;

#define PREDICT_HISTORY 32
#define PREDICT_MAX_HORIZON_S 1.0

/* Zero is the default for every field. */
typedef struct predict_config {
    predict_method method;
    double fit_window_s;     /* <= 0: 0.006 s; at most 1 s (and PREDICT_HISTORY
                                samples) */
    double speed_low_rad_s;  /* <= 0: 0.01 */
    double speed_high_rad_s; /* <= speed_low: 0.05 */
    double des_tau_s;        /* <= 0: 0.01 */
    double alpha_tau_s;      /* ADAPTIVE's decay of alpha, <= 0: 0.04 */
    double corr_tau_s;       /* ADAPTIVE's smoothing of the filter's correction
                                rate, <= 0: 0.05 */
} predict_config;

typedef struct predictor {
    predict_config cfg; /* resolved */
    fusion_state last;
    int have;
    /* Rate history, a ring, newest at (head - 1). */
    uint64_t hist_ticks[PREDICT_HISTORY];
    double hist_omega[PREDICT_HISTORY][3];
    unsigned head;
    /* Least-squares line over the fit window (CONST_ACC, ADAPTIVE), kept as
     * running sums over the window's samples [win_tail, head) of t and
     * omega relative to a base (rebased from the ring every 0.25 s or when
     * omega moved 1 rad/s from it, so the sums never cancel badly); solved
     * at predict time. hist_t_s: each window sample's t from the base. */
    unsigned win_tail, win_count;
    uint64_t base_ticks, fit_span_ticks;
    double base_omega[3];
    double hist_t_s[PREDICT_HISTORY];
    double s_t, s_tt, s_w[3], s_tw[3], s_ww[3];
    uint64_t fresh_ticks; /* the longest dt within fit_window_s */
    /* ADAPTIVE: the smoothed correction rate (headset frame, rad/s); the
     * EMA gain and 1 / dt cached for the last two dt (ticks; 0: none). */
    double corr_rad_s[3];
    uint64_t corr_ticks[2];
    double corr_gain[2], corr_inv_dt[2];
    unsigned corr_next;
    /* DES state. */
    quat des1, des2;
    double des_gain; /* a / (1 - a) / dt of the last update, 1/s */
} predictor;

void predict_init(predictor *p, const predict_config *cfg);
void predict_update(predictor *p, const fusion_state *s);
quat predict_orientation(const predictor *p, double horizon_s);
/* The rotation vector theta(h) (headset frame, rad) that the model applies;
 * for DES the equivalent body rotation. Same clamping as above. */
void predict_rotation(const predictor *p, double horizon_s, double theta_out[3]);
/* "hold", "const-vel", "const-acc", "speed-scaled", "des", "kalman",
 * "adaptive"; "default" for 0; "?" out of range. */
const char *predict_method_name(predict_method m);

#endif
