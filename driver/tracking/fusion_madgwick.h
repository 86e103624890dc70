/*
 * fusion_madgwick: Madgwick's gradient-descent orientation filter, IMU form
 * (Madgwick, Harrison, Vaidyanathan, ICORR 2011), rewritten for world y up.
 *
 * Equations (q = (w,x,y,z), headset -> world):
 *   f(q) = R(q)^T up - a/|a|
 *        = [2(xy + wz) - ax, 1 - 2(x^2 + z^2) - ay, 2(yz - wx) - az]
 *   grad = J^T f,  J = d f / d(w,x,y,z) =
 *          [ 2z   2y   2x   2w ]
 *          [ 0   -4x   0   -4z ]
 *          [-2x  -2w   2z   2y ]
 *   s = min(w_a * beta * dt, |f| / 2)
 *   q = normalise(q * exp(omega_bar dt) - s * grad / |grad|)
 * beta (default 0.05 rad/s) is the fixed step of the gradient descent: it
 * removes a tilt error at up to 2 beta rad/s = 5.7 deg/s. The cap |f|/2 is
 * ours, not Madgwick's: |f| ~ the tilt error in rad and a quaternion step s
 * turns by 2 s, so the step never jumps past the measurement. Without it the
 * filter dithers by 2 beta dt per sample at rest and jumps 2 beta max_dt =
 * 0.3 deg after a 50 ms gap. The accelerometer weight w_a scales beta.
 *
 * Cost: gyro step + ~50 flops + two sqrt; measured 70-95 ns per
 * fusion_update with the front end (development VM, see fusion_gyro.h).
 */
#ifndef HMD_TRACKING_FUSION_MADGWICK_H
#define HMD_TRACKING_FUSION_MADGWICK_H

#include "tracking/fusion_types.h"

#define FUSION_MADGWICK_BETA 0.05

typedef struct fusion_madgwick {
    double beta;
} fusion_madgwick;

void fusion_madgwick_init(fusion_madgwick *m, double beta);
void fusion_madgwick_step(fusion_madgwick *m, const fusion_step *in, fusion_state *st);

#endif
