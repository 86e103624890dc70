/* predict_internal: the split of predict.h's work between its files. Not for
 * callers. predict.c: init, history, fit, dispatch. predict_models.c: the
 * closed-form models. predict_des.c: LaViola's double exponential smoothing. */
#ifndef HMD_TRACKING_PREDICT_INTERNAL_H
#define HMD_TRACKING_PREDICT_INTERNAL_H

#include "tracking/predict.h"

/* theta(h) of the closed-form models, h already clamped. */
void predict_theta_const_vel(const predictor *p, double h, double th[3]);
void predict_theta_const_acc(const predictor *p, double h, double th[3]);
void predict_theta_speed_scaled(const predictor *p, double h, double th[3]);
void predict_theta_kalman(const predictor *p, double h, double th[3]);
void predict_theta_adaptive(const predictor *p, double h, double th[3]);
/* The least-squares line of predict.c over the fit window, from the
 * running sums (CONST_ACC, ADAPTIVE): c the line at the newest sample,
 * alpha its slope, alpha_std the slope's std from the residuals. */
typedef struct predict_fit {
    double c[3], alpha[3], alpha_std[3];
} predict_fit;
void predict_fit_solve(const predictor *p, predict_fit *f);
/* 0 at x <= lo, 1 at x >= hi, C1-smooth between. */
double predict_smoothstep(double x, double lo, double hi);

void predict_des_reset(predictor *p, quat q);
void predict_des_update(predictor *p, quat q, double dt_s);
quat predict_des_orientation(const predictor *p, double h);

#endif
