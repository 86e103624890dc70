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
#define PREDICT_MAX_FIT_WINDOW_S 1.0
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
    if (c->fit_window_s > PREDICT_MAX_FIT_WINDOW_S) /* the ring holds 32 samples anyway */
        c->fit_window_s = PREDICT_MAX_FIT_WINDOW_S;
    c->speed_low_rad_s = predict_pos_or(c->speed_low_rad_s, PREDICT_SPEED_LOW);
    if (!(c->speed_high_rad_s > c->speed_low_rad_s) || !isfinite(c->speed_high_rad_s))
        c->speed_high_rad_s = c->speed_low_rad_s > PREDICT_SPEED_HIGH ? 5.0 * c->speed_low_rad_s
                                                                     : PREDICT_SPEED_HIGH;
    c->des_tau_s = predict_pos_or(c->des_tau_s, PREDICT_DES_TAU_S);
    c->alpha_tau_s = predict_pos_or(c->alpha_tau_s, PREDICT_ALPHA_TAU_S);
    c->corr_tau_s = predict_pos_or(c->corr_tau_s, PREDICT_CORR_TAU_S);
    p->fit_span_ticks = (uint64_t)((c->fit_window_s + 1e-6) * FUSION_TICKS_PER_S);
    /* dt > fit_window_s as the ticks' double compares it, in integers. */
    uint64_t ft = (uint64_t)(c->fit_window_s * FUSION_TICKS_PER_S);
    while ((double)(ft + 1) / FUSION_TICKS_PER_S <= c->fit_window_s)
        ft++;
    while (ft > 0 && (double)ft / FUSION_TICKS_PER_S > c->fit_window_s)
        ft--;
    p->fresh_ticks = ft;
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
 *
 * The update only keeps the sums; the solve (predict_fit_solve: three
 * divisions and three square roots) runs when a prediction asks for it,
 * from the same sums. Samples arrive at 1 kHz and predictions at the frame
 * rate (90-144 Hz, a few per frame), so the divisions belong there: in the
 * update they were most of its cost. Each sample's t is kept with it
 * (hist_t_s, relative to the current base) so dropping it from the sums
 * re-uses the same double instead of dividing again.
 * Solving the same line from the ring at predict time instead (no sums,
 * two passes over the window) took 11 ns off the update but put 30 ns on
 * every prediction (98 ns on the 2-vCPU VM): not taken.
 */
static double predict_t(const predictor *p, unsigned idx)
{
    return (double)(int64_t)(p->hist_ticks[idx] - p->base_ticks) / FUSION_TICKS_PER_S;
}

static inline void predict_sums_add(predictor *p, unsigned idx)
{
    double t = p->hist_t_s[idx];
    p->s_t += t;
    p->s_tt += t * t;
    for (int i = 0; i < 3; i++) {
        double w = p->hist_omega[idx][i] - p->base_omega[i];
        p->s_w[i] += w;
        p->s_tw[i] += t * w;
        p->s_ww[i] += w * w;
    }
}

/* The exact negation of predict_sums_add's terms (-(t w) == (-t) w in
 * IEEE arithmetic), so add-then-drop leaves the same bits as before. */
static inline void predict_sums_drop(predictor *p, unsigned idx)
{
    double t = p->hist_t_s[idx];
    p->s_t -= t;
    p->s_tt -= t * t;
    for (int i = 0; i < 3; i++) {
        double w = p->hist_omega[idx][i] - p->base_omega[i];
        p->s_w[i] -= w;
        p->s_tw[i] -= t * w;
        p->s_ww[i] -= w * w;
    }
}

static void predict_sums_rebuild(predictor *p, unsigned newest)
{
    p->base_ticks = p->hist_ticks[newest];
    memcpy(p->base_omega, p->hist_omega[newest], sizeof p->base_omega);
    p->s_t = p->s_tt = 0.0;
    for (int i = 0; i < 3; i++)
        p->s_w[i] = p->s_tw[i] = p->s_ww[i] = 0.0;
    for (unsigned k = 0; k < p->win_count; k++) {
        unsigned idx = (p->win_tail + k) % PREDICT_HISTORY;
        p->hist_t_s[idx] = predict_t(p, idx);
        predict_sums_add(p, idx);
    }
}

/* Before the ring slot at head is overwritten: when the window fills the
 * whole ring (samples closer than fit_window_s / 32), that slot is the
 * window's tail, which must leave the sums with its own values. */
static void predict_fit_make_room(predictor *p)
{
    if (p->win_count == PREDICT_HISTORY) {
        predict_sums_drop(p, p->win_tail);
        p->win_tail = (p->win_tail + 1) % PREDICT_HISTORY;
        p->win_count--;
    }
}

/* The newest sample was just written at index `newest`. */
static void predict_fit_push(predictor *p, unsigned newest)
{
    if (p->win_count == 0) {
        p->win_tail = newest;
        p->win_count = 1;
        predict_sums_rebuild(p, newest);
    } else {
        p->win_count++;
        p->hist_t_s[newest] = predict_t(p, newest);
        predict_sums_add(p, newest);
    }
    uint64_t now = p->hist_ticks[newest];
    while (p->win_count > 1 && now - p->hist_ticks[p->win_tail] > p->fit_span_ticks) {
        predict_sums_drop(p, p->win_tail);
        p->win_tail = (p->win_tail + 1) % PREDICT_HISTORY;
        p->win_count--;
    }
    double dw = 0.0;
    for (int i = 0; i < 3; i++)
        dw += fabs(p->hist_omega[newest][i] - p->base_omega[i]);
    if (now - p->base_ticks > (uint64_t)(0.25 * FUSION_TICKS_PER_S) || dw > 1.0)
        predict_sums_rebuild(p, newest);
}

void predict_fit_solve(const predictor *p, predict_fit *f)
{
    unsigned n = p->win_count;
    double inv_n = n >= 3 ? 1.0 / n : 0.0, tm = p->s_t * inv_n;
    double sxx = n >= 3 ? p->s_tt - p->s_t * tm : 0.0;
    if (n < 3 || !(sxx > 1e-12 * p->cfg.fit_window_s * p->cfg.fit_window_s)) {
        for (int i = 0; i < 3; i++) {
            f->c[i] = p->last.omega_rad_s[i];
            f->alpha[i] = f->alpha_std[i] = 0.0;
        }
        return;
    }
    /* Three divisions, not sixteen: multiplying by a reciprocal rounds
     * once more (an ulp of each term), far below the cancellation that
     * Sxx and RSS already carry (see above). */
    unsigned newest = (p->head + PREDICT_HISTORY - 1) % PREDICT_HISTORY;
    double inv_sxx = 1.0 / sxx, var_scale = inv_sxx / (n - 2);
    double dtn = p->hist_t_s[newest] - tm;
    for (int i = 0; i < 3; i++) {
        double mw = p->s_w[i] * inv_n;
        double sxy = p->s_tw[i] - tm * p->s_w[i];
        double a = sxy * inv_sxx;
        double rss = p->s_ww[i] - mw * p->s_w[i] - a * sxy;
        if (!(rss > 0.0))
            rss = 0.0;
        f->alpha[i] = a;
        f->c[i] = p->base_omega[i] + mw + a * dtn;
        f->alpha_std[i] = sqrt(rss * var_scale);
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
 * world-frame EMA rotated back at predict time scored the same. q_prev and
 * w_prev are the orientation and rate before p->last.
 */
static void predict_corr_step(predictor *p, quat q_prev, const double w_prev[3],
                              uint64_t dt_ticks)
{
    /* The EMA gain 1 - exp(-dt / tau) and 1 / dt, cached per dt in ticks.
     * dt is nearly always the same, but a period that is not a whole
     * number of ticks alternates it by a tick (48014/48015 on
     * index-yank-up-down, 47983/47984 on the Vive): one cached dt would
     * still run exp() and two divisions on most samples; two cover both. */
    unsigned slot = dt_ticks == p->corr_ticks[0] ? 0u : (dt_ticks == p->corr_ticks[1] ? 1u : 2u);
    if (slot == 2) {
        slot = p->corr_next;
        p->corr_next ^= 1u;
        double dt = (double)dt_ticks / FUSION_TICKS_PER_S;
        p->corr_ticks[slot] = dt_ticks;
        p->corr_gain[slot] = 1.0 - exp(-dt / p->cfg.corr_tau_s);
        p->corr_inv_dt[slot] = 1.0 / dt;
    }
    const double gain = p->corr_gain[slot], inv_dt = p->corr_inv_dt[slot];
    /* The step's rotation vector from the series of 2 asin|v| / |v| to
     * |v|^4, not quat_log (an atan2 and a sqrt, 15 ns): for one sample's
     * rotation (|v| <= 0.02 at 35 rad/s, 1 ms) the rest, 5|v|^6/112, is
     * below 3e-12 relative, so on exact input corr stays ~0 (tests). */
    quat d = quat_mul(quat_conj(q_prev), p->last.q);
    double n2 = d.x * d.x + d.y * d.y + d.z * d.z;
    double sg = (d.w < 0.0 ? -2.0 : 2.0) * (1.0 + n2 * (1.0 / 6.0 + n2 * (3.0 / 40.0)));
    double lg[3] = {sg * d.x, sg * d.y, sg * d.z};
    for (int i = 0; i < 3; i++) {
        /* x (1 / dt), not x / dt: they differ by an ulp (1e-15 rad/s at 13
         * rad/s), far below the 1e-13 rad/s that the rounding of the
         * quaternion difference already puts in lg / dt. */
        double x = lg[i] * inv_dt - 0.5 * (w_prev[i] + p->last.omega_rad_s[i]);
        if (!(fabs(x) <= PREDICT_CORR_MAX))
            x = 0.0; /* a step (or NaN): not a rate */
        p->corr_rad_s[i] += gain * (x - p->corr_rad_s[i]);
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
        p->win_count = 0;
    }
    /* A gap longer than the fit window makes the history meaningless
     * (compared in ticks: fresh_ticks is the longest dt that is not). */
    uint64_t dt_ticks = p->have ? s->ticks - p->last.ticks : 0;
    int fresh = !p->have || dt_ticks > p->fresh_ticks;
    /* A clip's end: the rates before it were the filter's extrapolation,
     * the new one is measured again, and a line through both is neither:
     * the fit starts again there (predict.h, CONST_ACC). */
    int clip_end = p->have && (p->last.flags & FUSION_FLAG_SATURATED) &&
                   !(s->flags & FUSION_FLAG_SATURATED);
    if (fresh || clip_end)
        p->win_count = 0;
    /* Only what the correction rate needs of the previous state, not a
     * copy of the whole state per sample. */
    quat q_prev = p->last.q;
    double w_prev[3] = {p->last.omega_rad_s[0], p->last.omega_rad_s[1], p->last.omega_rad_s[2]};
    p->last = *s;
    p->last.q = quat_normalize(s->q);
    for (int i = 0; i < 3; i++) {
        if (!isfinite(p->last.omega_rad_s[i]))
            p->last.omega_rad_s[i] = 0.0;
        if (!isfinite(p->last.alpha_rad_s2[i]))
            p->last.alpha_rad_s2[i] = 0.0;
    }
    int fit = p->cfg.method == PREDICT_CONST_ACC || p->cfg.method == PREDICT_ADAPTIVE;
    if (fit)
        predict_fit_make_room(p);
    unsigned newest = p->head;
    p->hist_ticks[newest] = s->ticks;
    memcpy(p->hist_omega[newest], p->last.omega_rad_s, sizeof p->hist_omega[0]);
    p->head = (p->head + 1) % PREDICT_HISTORY;
    if (fit)
        predict_fit_push(p, newest);
    switch (p->cfg.method) {
    case PREDICT_ADAPTIVE:
        if (fresh) {
            predict_corr_reset(p);
        } else if (!(s->flags & FUSION_FLAG_GAP)) {
            /* A clamped dt: the filter integrated less than the ticks say. */
            predict_corr_step(p, q_prev, w_prev, dt_ticks);
        }
        break;
    case PREDICT_DES:
        if (fresh)
            predict_des_reset(p, p->last.q);
        else
            predict_des_update(p, p->last.q, (double)dt_ticks / FUSION_TICKS_PER_S);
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
