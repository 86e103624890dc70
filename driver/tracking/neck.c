/* neck: see neck.h. */
#include "tracking/neck.h"

#include <math.h>

void neck_position(const neck_model *m, quat q, double out[3])
{
    out[0] = out[1] = out[2] = 0.0;
    if (m && m->disabled)
        return;
    double up = (m && m->eye_above_pivot_m != 0.0) ? m->eye_above_pivot_m : NECK_EYE_ABOVE_PIVOT_M;
    double fw = (m && m->eye_forward_m != 0.0) ? m->eye_forward_m : NECK_EYE_FORWARD_M;
    /* Lengths beyond a metre are not a neck; non-finite ones are garbage. */
    if (!(fabs(up) <= 1.0) || !(fabs(fw) <= 1.0) || !quat_is_finite(q))
        return;
    double o[3] = {0.0, up, -fw}, r[3];
    quat_rotate(q, o, r);
    for (int i = 0; i < 3; i++)
        out[i] = r[i] - o[i];
}
