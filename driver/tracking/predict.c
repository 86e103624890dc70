/*
 * predict: init, the rate history and its least-squares line, and dispatch
 * (see predict.h for the models and their numbers).
 */
#include "tracking/predict_internal.h"

#include <math.h>
#include <string.h>

#define PREDICT_FIT_WINDOW_S 0.006
#define PREDICT_SPEED_LOW 0.01
#define PREDICT_SPEED_HIGH 0.05
#define PREDICT_DES_TAU_S 0.01
#define PREDICT_ALPHA_TAU_S 0.04
#define PREDICT_CORR_TAU_S 0.05
/* A correction faster than this (per axis, rad/s: 20 deg/s) is a step of
 * the filter (its first tilt, a re-anchor), not a rate to extrapolate; the
 * ESKF's tilt pull on index-yank-up-down peaks near 6 deg/s. */
#define PREDICT_CORR_MAX 0.35

static const char *const predict_names[PREDICT_METHOD_COUNT] = {
    "default", "hold", "const-vel", "const-acc", "speed-scaled", "des", "kalman", "adaptive"};

const char *predict_method_name(predict_method m)
{
    return (m >= 0 && m < PREDICT_METHOD_COUNT) ? predict_names[m] : "?";
}

static double predict_pos_or(double v, double fallback)
{
    return (v > 0.0 && isfinite(v)) ? v : fallback;
}

void predict_init(predictor *p, const predict_config *cfg)
{
    if (!p)
        return;
    memset(p, 0, sizeof *p);
    if (cfg)
        p->cfg = *cfg;
    predict_config *c = &p->cfg;
    if (c->method <= PREDICT_DEFAULT || c->method >= PREDICT_METHOD_COUNT)
        c->method = PREDICT_ADAPTIVE;
    c->fit_window_s = predict_pos_or(c->fit_window_s, PREDICT_FIT_WINDOW_S);
    c->speed_low_rad_s = predict_pos_or(c->speed_low_rad_s, PREDICT_SPEED_LOW);
    if (!(c->speed_high_rad_s > c->speed_low_rad_s) || !isfinite(c->speed_high_rad_s))
        c->speed_high_rad_s = c->speed_low_rad_s > PREDICT_SPEED_HIGH ? 5.0 * c->speed_low_rad_s
                                                                     : PREDICT_SPEED_HIGH;
    c->des_tau_s = predict_pos_or(c->des_tau_s, PREDICT_DES_TAU_S);
    c->alpha_tau_s = predict_pos_or(c->alpha_tau_s, PREDICT_ALPHA_TAU_S);
    c->corr_tau_s = predict_pos_or(c->corr_tau_s, PREDICT_CORR_TAU_S);
    p->last.q = quat_identity();
    p->des1 = p->des2 = quat_identity();
}

/*
 * Least squares omega(t) = c + alpha (t - t_now) over the samples of the
 * last fit_window_s, per axis. Sums are kept incrementally (add the new
 * sample, drop the ones that left the window), so an update costs O(1):
 *   Sxx = Stt - St^2/n, Sxy = Stw - St Sw/n, alpha = Sxy/Sxx,
 *   c = Sw/n + alpha (t_now - St/n), RSS = Sww - Sw^2/n - alpha Sxy,
 *   sigma_alpha = sqrt(RSS / (n - 2) / Sxx).
 * t and omega are relative to a base sample, so the cancellations in Sxx and
 * RSS lose at most ~1e-11 relative (t within 0.25 s, omega within 1 rad/s of
 * the base; outside that the sums are rebuilt from the ring).
 * Fewer than 3 samples: c = newest rate, alpha = 0 (nothing to fit).
 */
static double predict_t(const predictor *p, unsigned idx)
{
    return (double)(int64_t)(p->hist_ticks[idx] - p->base_ticks) / FUSION_TICKS_PER_S;
}

static void predict_sums_add(predictor *p, unsigned idx, double sign)
{
    double t = predict_t(p, idx);
    p->s_t += sign * t;
    p->s_tt += sign * t * t;
    for (int i = 0; i < 3; i++) {
        double w = p->hist_omega[idx][i] - p->base_omega[i];
        p->s_w[i] += sign * w;
        p->s_tw[i] += sign * t * w;
        p->s_ww[i] += sign * w * w;
    }
}

static void predict_sums_rebuild(predictor *p, unsigned newest)
{
    p->base_ticks = p->hist_ticks[newest];
    memcpy(p->base_omega, p->hist_omega[newest], sizeof p->base_omega);
    p->s_t = p->s_tt = 0.0;
    for (int i = 0; i < 3; i++)
        p->s_w[i] = p->s_tw[i] = p->s_ww[i] = 0.0;
    for (unsigned k = 0; k < p->win_count; k++)
        predict_sums_add(p, (p->win_tail + k) % PREDICT_HISTORY, 1.0);
}

/* The newest sample was just written at index `newest` (count updated). */
static void predict_fit_push(predictor *p, unsigned newest)
{
    if (p->win_count == 0) {
        p->win_tail = newest;
        p->win_count = 1;
        predict_sums_rebuild(p, newest);
    } else {
        if (p->win_count == PREDICT_HISTORY) { /* ring full: the tail is overwritten */
            predict_sums_add(p, p->win_tail, -1.0);
            p->win_tail = (p->win_tail + 1) % PREDICT_HISTORY;
            p->win_count--;
        }
        p->win_count++;
        predict_sums_add(p, newest, 1.0);
    }
    uint64_t now = p->hist_ticks[newest];
    uint64_t span = (uint64_t)((p->cfg.fit_window_s + 1e-6) * FUSION_TICKS_PER_S);
    while (p->win_count > 1 && now - p->hist_ticks[p->win_tail] > span) {
        predict_sums_add(p, p->win_tail, -1.0);
        p->win_tail = (p->win_tail + 1) % PREDICT_HISTORY;
        p->win_count--;
    }
    double dw = 0.0;
    for (int i = 0; i < 3; i++)
        dw += fabs(p->hist_omega[newest][i] - p->base_omega[i]);
    if (now - p->base_ticks > (uint64_t)(0.25 * FUSION_TICKS_PER_S) || dw > 1.0)
        predict_sums_rebuild(p, newest);

    unsigned n = p->win_count;
    double sxx = n >= 3 ? p->s_tt - p->s_t * p->s_t / n : 0.0;
    if (n < 3 || !(sxx > 1e-12 * p->cfg.fit_window_s * p->cfg.fit_window_s)) {
        for (int i = 0; i < 3; i++) {
            p->fit_c[i] = p->last.omega_rad_s[i];
            p->fit_alpha[i] = p->fit_alpha_std[i] = 0.0;
        }
        return;
    }
    double tnow = predict_t(p, newest), tm = p->s_t / n;
    for (int i = 0; i < 3; i++) {
        double sxy = p->s_tw[i] - p->s_t * p->s_w[i] / n;
        double a = sxy / sxx;
        double rss = p->s_ww[i] - p->s_w[i] * p->s_w[i] / n - a * sxy;
        if (!(rss > 0.0))
            rss = 0.0;
        p->fit_alpha[i] = a;
        p->fit_c[i] = p->base_omega[i] + p->s_w[i] / n + a * (tnow - tm);
        p->fit_alpha_std[i] = sqrt(rss / (n - 2) / sxx);
    }
}

static void predict_corr_reset(predictor *p)
{
    for (int i = 0; i < 3; i++)
        p->corr_rad_s[i] = 0.0;
}

/*
 * The filter's correction rate: how fast its orientation moves beyond the
 * rate it integrates (the trapezoid of omega), e.g. the ESKF's pull toward
 * gravity, Mahony's feedback. The pose a caller will be shown moves with
 * it, and it changes slowly (it follows the tilt error), so ADAPTIVE
 * extrapolates its EMA (corr_tau_s; numbers in predict.h). Body frame: a
 * world-frame EMA rotated back at predict time scored the same. `prev` is
 * the state before p->last.
 */
static void predict_corr_step(predictor *p, const fusion_state *prev, double dt)
{
    /* The step's rotation vector from the series of 2 asin|v| / |v| to
     * |v|^4, not quat_log (an atan2 and a sqrt, 15 ns): for one sample's
     * rotation (|v| <= 0.02 at 35 rad/s, 1 ms) the rest, 5|v|^6/112, is
     * below 3e-12 relative, so on exact input corr stays ~0 (tests). */
    quat d = quat_mul(quat_conj(prev->q), p->last.q);
    double n2 = d.x * d.x + d.y * d.y + d.z * d.z;
    double sg = (d.w < 0.0 ? -2.0 : 2.0) * (1.0 + n2 * (1.0 / 6.0 + n2 * (3.0 / 40.0)));
    double lg[3] = {sg * d.x, sg * d.y, sg * d.z};
    for (int i = 0; i < 3; i++) {
        double x = lg[i] / dt - 0.5 * (prev->omega_rad_s[i] + p->last.omega_rad_s[i]);
        if (!(fabs(x) <= PREDICT_CORR_MAX))
            x = 0.0; /* a step (or NaN): not a rate */
        p->corr_rad_s[i] += p->corr_gain * (x - p->corr_rad_s[i]);
    }
}

void predict_update(predictor *p, const fusion_state *s)
{
    if (!p || !s || !(s->flags & FUSION_FLAG_VALID) || (s->flags & FUSION_FLAG_SKIPPED))
        return;
    if (p->have && s->ticks <= p->last.ticks) {
        /* Far backwards is the fusion front end re-anchoring after a clock
         * restart (FUSION_RESYNC_S): start over. Near is a stale repeat. */
        if (p->last.ticks - s->ticks <= (uint64_t)FUSION_TICKS_PER_S)
            return;
        p->have = 0;
        p->count = p->win_count = 0;
    }
    double dt = p->have ? (double)(s->ticks - p->last.ticks) / FUSION_TICKS_PER_S : 0.0;
    /* A gap longer than the fit window makes the history meaningless. */
    int fresh = !p->have || dt > p->cfg.fit_window_s;
    if (fresh)
        p->count = p->win_count = 0;
    fusion_state prev = p->last;
    p->last = *s;
    p->last.q = quat_normalize(s->q);
    for (int i = 0; i < 3; i++) {
        if (!isfinite(p->last.omega_rad_s[i]))
            p->last.omega_rad_s[i] = 0.0;
        if (!isfinite(p->last.alpha_rad_s2[i]))
            p->last.alpha_rad_s2[i] = 0.0;
    }
    unsigned newest = p->head;
    p->hist_ticks[newest] = s->ticks;
    memcpy(p->hist_omega[newest], p->last.omega_rad_s, sizeof p->hist_omega[0]);
    p->head = (p->head + 1) % PREDICT_HISTORY;
    if (p->count < PREDICT_HISTORY)
        p->count++;
    switch (p->cfg.method) {
    case PREDICT_CONST_ACC: predict_fit_push(p, newest); break;
    case PREDICT_ADAPTIVE:
        predict_fit_push(p, newest);
        if (fresh) {
            predict_corr_reset(p);
        } else if (!(s->flags & FUSION_FLAG_GAP)) {
            /* A clamped dt: the filter integrated less than the ticks say. */
            if (dt != p->corr_dt) { /* nearly always the same dt: reuse the exp */
                p->corr_dt = dt;
                p->corr_gain = 1.0 - exp(-dt / p->cfg.corr_tau_s);
            }
            predict_corr_step(p, &prev, dt);
        }
        break;
    case PREDICT_DES:
        if (!p->have || dt > p->cfg.fit_window_s)
            predict_des_reset(p, p->last.q);
        else
            predict_des_update(p, p->last.q, dt);
        break;
    default: break;
    }
    p->have = 1;
}

static double predict_clamp_horizon(double h)
{
    if (!(h > 0.0))
        return 0.0; /* also NaN */
    return h > PREDICT_MAX_HORIZON_S ? PREDICT_MAX_HORIZON_S : h;
}

void predict_rotation(const predictor *p, double horizon_s, double th[3])
{
    th[0] = th[1] = th[2] = 0.0;
    if (!p || !p->have)
        return;
    double h = predict_clamp_horizon(horizon_s);
    switch (p->cfg.method) {
    case PREDICT_HOLD: break;
    case PREDICT_CONST_VEL: predict_theta_const_vel(p, h, th); break;
    case PREDICT_CONST_ACC: predict_theta_const_acc(p, h, th); break;
    case PREDICT_SPEED_SCALED: predict_theta_speed_scaled(p, h, th); break;
    case PREDICT_KALMAN: predict_theta_kalman(p, h, th); break;
    case PREDICT_DES:
        quat_log(quat_mul(quat_conj(p->last.q), predict_des_orientation(p, h)), th);
        break;
    default: predict_theta_adaptive(p, h, th); break;
    }
    for (int i = 0; i < 3; i++)
        if (!isfinite(th[i]))
            th[0] = th[1] = th[2] = 0.0;
}

quat predict_orientation(const predictor *p, double horizon_s)
{
    if (!p || !p->have)
        return quat_identity();
    if (p->cfg.method == PREDICT_DES)
        return predict_des_orientation(p, predict_clamp_horizon(horizon_s));
    double th[3];
    predict_rotation(p, horizon_s, th);
    return quat_normalize(quat_mul(p->last.q, quat_exp(th)));
}
