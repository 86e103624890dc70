/* predict_models: the closed-form models of predict.h. Each writes the
 * body-frame rotation vector theta(h); the caller applies q * exp(theta). */
#include "tracking/predict_internal.h"

#include <math.h>

#include "tracking/fusion_eskf.h"

double predict_smoothstep(double x, double lo, double hi)
{
    if (!(x > lo))
        return 0.0;
    if (x >= hi)
        return 1.0;
    double u = (x - lo) / (hi - lo);
    return u * u * (3.0 - 2.0 * u);
}

static double predict_norm(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

/* Integral over [0,h] of alpha tau (1 - exp(-t/tau)) dt, per unit alpha:
 * tau (h - tau (1 - exp(-h/tau))). Series below h/tau = 1e-3, where the
 * closed form cancels: h^2/2 - h^3/(6 tau). */
static double predict_decayed_acc(double h, double tau)
{
    double r = h / tau;
    if (r < 1e-3)
        return h * h * (0.5 - r / 6.0);
    return tau * (h - tau * (1.0 - exp(-r)));
}

void predict_theta_const_vel(const predictor *p, double h, double th[3])
{
    for (int i = 0; i < 3; i++)
        th[i] = p->last.omega_rad_s[i] * h;
}

void predict_theta_const_acc(const predictor *p, double h, double th[3])
{
    predict_fit f;
    predict_fit_solve(p, &f);
    for (int i = 0; i < 3; i++)
        th[i] = f.c[i] * h + 0.5 * f.alpha[i] * h * h;
}

void predict_theta_speed_scaled(const predictor *p, double h, double th[3])
{
    double s = predict_smoothstep(predict_norm(p->last.omega_rad_s), p->cfg.speed_low_rad_s,
                                  p->cfg.speed_high_rad_s);
    for (int i = 0; i < 3; i++)
        th[i] = p->last.omega_rad_s[i] * h * s;
}

void predict_theta_kalman(const predictor *p, double h, double th[3])
{
    double k = predict_decayed_acc(h, FUSION_ESKF_ALPHA_TAU_S);
    for (int i = 0; i < 3; i++)
        th[i] = p->last.omega_rad_s[i] * h + p->last.alpha_rad_s2[i] * k;
}

void predict_theta_adaptive(const predictor *p, double h, double th[3])
{
    predict_fit f;
    predict_fit_solve(p, &f);
    double s = predict_smoothstep(predict_norm(f.c), p->cfg.speed_low_rad_s,
                                  p->cfg.speed_high_rad_s);
    double k = predict_decayed_acc(h, p->cfg.alpha_tau_s);
    for (int i = 0; i < 3; i++) {
        double a = f.alpha[i], mag = fabs(a), shrink = 0.0;
        if (mag > 0.0) {
            shrink = 1.0 - 3.0 * f.alpha_std[i] / mag;
            if (shrink < 0.0)
                shrink = 0.0;
        }
        /* Whether there is an acceleration is the fit's call (its slope
         * against its own noise); how large, the filter's when it has one
         * (see predict.h). */
        if (p->last.flags & FUSION_FLAG_ALPHA_FILTERED)
            a = p->last.alpha_rad_s2[i];
        th[i] = s * (f.c[i] * h + shrink * a * k) + p->corr_rad_s[i] * h;
    }
}
