/*
 * fusion_complementary: gyro integration plus a first-order pull of the tilt
 * towards the accelerometer's gravity direction.
 *
 * Equations (world frame, up = (0,1,0)):
 *   q' = q * exp(omega_bar * dt)                    (as fusion_gyro)
 *   u  = R(q') a / |a|                               (measured "up" in world)
 *   e  = u x up,  |e| = sin(tilt error)             (world, horizontal axis)
 *   q  = exp(k * e) * q',  k = w_a * dt / tau        (left: world-frame fix)
 * e is horizontal, so the correction never touches yaw. tau (default 1 s)
 * is the crossover: below 1/(2 pi tau) ~ 0.16 Hz the accelerometer wins
 * (bias/drift removed), above it the gyro (linear acceleration rejected).
 * w_a in 0..1 is the front end's accelerometer weight (0 while saturated or
 * far from 1 g). A tilt error decays as exp(-t/tau) while still.
 *
 * Cost: gyro step + one rotate + one sqrt + one exp + product; measured
 * 62-83 ns per fusion_update with the front end (development VM, see
 * fusion_gyro.h).
 */
#ifndef HMD_TRACKING_FUSION_COMPLEMENTARY_H
#define HMD_TRACKING_FUSION_COMPLEMENTARY_H

#include "tracking/fusion_types.h"

#define FUSION_COMPLEMENTARY_TAU_S 1.0

typedef struct fusion_complementary {
    double tau_s, inv_tau;
} fusion_complementary;

/* tau_s <= 0 or non-finite: FUSION_COMPLEMENTARY_TAU_S. */
void fusion_complementary_init(fusion_complementary *m, double tau_s);
void fusion_complementary_step(fusion_complementary *m, const fusion_step *in, fusion_state *st);

#endif
