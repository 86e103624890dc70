/*
 * neck: a position for a 3-DoF headset from its orientation alone.
 *
 * The head turns about a pivot near the top of the spine; the eyes sit above
 * and in front of it, so turning the head moves them. With o the pivot->eyes
 * offset in the headset frame (x right, y up, z back):
 *   o = (0, eye_above_pivot_m, -eye_forward_m)
 *   position = R(q) o - o        (metres, world frame)
 * so the eyes are at the origin in the neutral pose (q = identity) and the
 * position is the eyes' displacement caused by the head's rotation.
 *
 * Defaults: 0.075 m up and 0.0805 m forward, the values of the Oculus SDK's
 * head model (OVR_DEFAULT_NECK_TO_EYE_VERTICAL / _HORIZONTAL), which came from
 * average adult anthropometry; they move the eyes ~2 cm for a 10 deg nod,
 * which is what makes small nods look right. Zero fields mean the defaults;
 * `disabled` gives position 0 (the pure-rotation pose).
 *
 * Cost: one rotate, ~5 ns. Pure, thread-safe. Non-finite input: position 0.
 */
#ifndef HMD_TRACKING_NECK_H
#define HMD_TRACKING_NECK_H

#include "tracking/quat.h"

#define NECK_EYE_ABOVE_PIVOT_M 0.075
#define NECK_EYE_FORWARD_M 0.0805

typedef struct neck_model {
    int disabled;
    double eye_above_pivot_m; /* 0: NECK_EYE_ABOVE_PIVOT_M; < 0 allowed */
    double eye_forward_m;     /* 0: NECK_EYE_FORWARD_M; < 0 allowed */
} neck_model;

/* m may be NULL (defaults). */
void neck_position(const neck_model *m, quat q, double position_m_out[3]);

#endif
