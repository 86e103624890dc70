/*
 * predict_des: LaViola's double exponential smoothing predictor on
 * orientation (J. LaViola, "Double exponential smoothing: an alternative to
 * Kalman filter-based predictive tracking", EGVE 2003), with slerp in place
 * of the weighted sums so the smoothed values stay rotations. The smoothing
 * weight follows the real dt (a = 1 - exp(-dt/T)) so dropped samples do not
 * change the filter's time constant.
 */
#include "tracking/predict_internal.h"

#include <math.h>

void predict_des_reset(predictor *p, quat q)
{
    p->des1 = p->des2 = q;
    p->des_gain = 1.0 / p->cfg.des_tau_s;
}

void predict_des_update(predictor *p, quat q, double dt_s)
{
    double a = 1.0 - exp(-dt_s / p->cfg.des_tau_s);
    p->des1 = quat_slerp(p->des1, q, a);
    p->des2 = quat_slerp(p->des2, p->des1, a);
    /* a / (1 - a) = exp(dt/T) - 1, written with expm1 for small dt/T. */
    p->des_gain = expm1(dt_s / p->cfg.des_tau_s) / dt_s;
}

quat predict_des_orientation(const predictor *p, double h)
{
    return quat_slerp(p->des2, p->des1, 2.0 + h * p->des_gain);
}
