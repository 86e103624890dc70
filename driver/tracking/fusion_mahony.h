/*
 * fusion_mahony: Mahony's explicit complementary filter on SO(3) (Mahony,
 * Hamel, Pflimlin, IEEE TAC 2008), IMU form, with the integral term.
 *
 * Equations (body frame):
 *   v  = R(q)^T up                     (predicted up in the headset frame)
 *   e  = (a / |a|) x v                 (|e| = sin(tilt error), body frame)
 *   I += w_a * e * dt   only while |e| < 2 deg (conditional integration:
 *                       a big error is a wrong start, not bias),
 *                       |Ki I_i| clamped to FUSION_MAHONY_I_MAX_RAD_S
 *   omega' = omega + w_a * Kp * e + Ki * I
 *   q  = q * exp(omega'_bar * dt)
 * Kp (default 1 rad/s) sets the tilt time constant 1/Kp = 1 s; Ki (default
 * 0.02 /s^2) lets I absorb a constant gyro bias on the two tilt axes (yaw is
 * unobservable from gravity, so I_yaw-in-world stays ~0). The loop is second
 * order: natural frequency sqrt(Ki) = 0.14 rad/s, damping Kp/(2 sqrt(Ki)) =
 * 3.5 (overdamped, no ringing). I is frozen while a gyro axis is saturated
 * (w_a is 0 then) so a yank cannot wind it up.
 *
 * The reported gyro bias is the front end's estimate minus Ki * I.
 * Cost: ~40 flops, one sqrt, one exp, one product; measured 80-96 ns per
 * fusion_update with the front end (development VM, see fusion_gyro.h).
 */
#ifndef HMD_TRACKING_FUSION_MAHONY_H
#define HMD_TRACKING_FUSION_MAHONY_H

#include "tracking/fusion_types.h"

#define FUSION_MAHONY_KP 1.0
#define FUSION_MAHONY_KI 0.02
#define FUSION_MAHONY_I_MAX_RAD_S 0.1
#define FUSION_MAHONY_I_BAND_RAD 0.035

typedef struct fusion_mahony {
    double kp, ki, i_max;
    double integral[3]; /* rad*s; Ki*integral is rad/s */
} fusion_mahony;

/* Non-positive or non-finite gains take the defaults (ki < 0 only: 0 is allowed). */
void fusion_mahony_init(fusion_mahony *m, double kp, double ki);
void fusion_mahony_step(fusion_mahony *m, const fusion_step *in, fusion_state *st);

#endif
