/*
 * fusion_gyro: gyro-only integration, the reference every other method is
 * a correction of.
 *
 * Equation (per sample k, device dt_k from ticks):
 *   omega_bar = (omega_{k-1} + omega_k) / 2        (interval mean, trapezoid)
 *   q_k = q_{k-1} * exp(omega_bar * dt_k)          (exact exponential map)
 * exp is the exact quaternion exponential (quat_exp), so a constant rate is
 * integrated without error whatever dt is; the trapezoid makes a linearly
 * changing rate exact to second order (error ~ dt^3 * |d2omega/dt2| / 12 plus
 * the coning term dt^3 |omega x alpha| / 12).
 * Tilt and yaw drift with the gyro bias error: |drift(t)| = |b_err| * t.
 *
 * Cost: one quat_exp (a polynomial below 0.1 rad) + one product + normalise;
 * measured 53-57 ns per fusion_update including the front end (~50 ns) on
 * the 2-vCPU development VM (hmd-bench predict's update_ns: min of 3 passes
 * over each scene, lowest to highest scene; every method's header quotes
 * the same measurement).
 * State: none beyond the front end's. Thread rules: none (caller-owned).
 */
#ifndef HMD_TRACKING_FUSION_GYRO_H
#define HMD_TRACKING_FUSION_GYRO_H

#include "tracking/fusion_types.h"

typedef struct fusion_gyro {
    int unused;
} fusion_gyro;

void fusion_gyro_init(fusion_gyro *m);
void fusion_gyro_step(fusion_gyro *m, const fusion_step *in, fusion_state *st);

#endif
