/*
 * fusion: the front end shared by every method (see fusion.h for the rules
 * and their numbers) and the dispatch to the method's step.
 */
#include "tracking/fusion.h"

#include <math.h>
#include <string.h>

#define FUSION_G 9.80665
#define FUSION_SAT_TAU_S 0.02      /* decay of the extrapolated acceleration */
#define FUSION_ALPHA_TAU_S 0.01    /* smoothing of d(omega)/dt */
#define FUSION_STILL_WIN_S 0.1
#define FUSION_STILL_HOLD_S 0.25
#define FUSION_STILL_GYRO_STD 0.01
#define FUSION_STILL_GYRO_MEAN 0.02
#define FUSION_STILL_GYRO_MEAN_START 0.05
#define FUSION_STILL_ACC_STD 0.2
#define FUSION_STILL_ACC_G 0.3
#define FUSION_STILL_VAR_CAP 100.0
#define FUSION_STILL_ACC_DIR_RAD 0.005 /* 0.3 deg */
#define FUSION_STILL_TURN_S 2.0
#define FUSION_STILL_REANCHOR_S 5.0
#define FUSION_STILL_GYRO_MEAN_SURE 0.005
#define FUSION_BIAS_SURE_S 10.0
#define FUSION_BIAS_FAST_S 2.0
#define FUSION_BIAS_TAU_FAST_S 0.25
#define FUSION_BIAS_TAU_MAX_S 5.0
#define FUSION_PERSISTENT_FLAGS (FUSION_FLAG_VALID | FUSION_FLAG_TILT | FUSION_FLAG_DEGRADED | \
                                 FUSION_FLAG_STILL)

static const char *const fusion_names[FUSION_METHOD_COUNT] = {
    "default", "gyro", "complementary", "mahony", "madgwick", "eskf"};

const char *fusion_method_name(fusion_method m)
{
    return (m >= 0 && m < FUSION_METHOD_COUNT) ? fusion_names[m] : "?";
}

static double fusion_finite_or(double v, double fallback) { return isfinite(v) ? v : fallback; }

static double fusion_clamp(double v, double lim)
{
    if (!isfinite(v))
        return 0.0;
    return v > lim ? lim : (v < -lim ? -lim : v);
}

/* fusion_clamp for a value known to be finite, in the form x86 does in two
 * instructions (minsd, maxsd) without branches. */
static inline double fusion_limit(double v, double lim)
{
    v = v < lim ? v : lim;
    return v > -lim ? v : -lim;
}

void fusion_init(fusion_filter *f, const fusion_config *cfg)
{
    if (!f)
        return;
    memset(f, 0, sizeof *f);
    if (cfg)
        f->cfg = *cfg;
    fusion_config *c = &f->cfg;
    if (c->method <= FUSION_DEFAULT || c->method >= FUSION_METHOD_COUNT)
        c->method = FUSION_ESKF;
    if (!(c->max_dt_s > 0.0) || !isfinite(c->max_dt_s))
        c->max_dt_s = FUSION_MAX_DT_S;
    if (!(c->gravity_m_s2 > 0.0) || !isfinite(c->gravity_m_s2))
        c->gravity_m_s2 = FUSION_G;
    if (c->acc_lowpass_tau_s == 0.0 || !isfinite(c->acc_lowpass_tau_s))
        c->acc_lowpass_tau_s = FUSION_ACC_LOWPASS_TAU_S;
    f->acc_lp_inv_tau = 1.0 / c->acc_lowpass_tau_s;
    for (int i = 0; i < 3; i++) {
        c->gyro_bias_seed_rad_s[i] = fusion_clamp(c->gyro_bias_seed_rad_s[i], 0.2);
        f->bias[i] = c->gyro_bias_seed_rad_s[i];
        f->untrusted_s[i] = -1.0;
    }
    double ki = c->gain_integral < 0.0 ? 0.0 : (c->gain_integral > 0.0 ? c->gain_integral : -1.0);
    switch (c->method) {
    case FUSION_GYRO: fusion_gyro_init(&f->m.gyro); break;
    case FUSION_COMPLEMENTARY: fusion_complementary_init(&f->m.complementary, c->gain); break;
    case FUSION_MAHONY: fusion_mahony_init(&f->m.mahony, c->gain, ki); break;
    case FUSION_MADGWICK: fusion_madgwick_init(&f->m.madgwick, c->gain); break;
    default: fusion_eskf_init(&f->m.eskf, f->bias); break;
    }
    f->st.q = quat_identity();
    memcpy(f->st.gyro_bias_rad_s, f->bias, sizeof f->bias);
}

const fusion_state *fusion_get_state(const fusion_filter *f) { return &f->st; }

static void fusion_stillness(fusion_filter *f, const double g[3], const double a[3], double dt,
                             int usable)
{
    if (!usable) {
        f->still_s = 0.0;
        return;
    }
    double k = dt * (1.0 / FUSION_STILL_WIN_S);
    if (k > 1.0)
        k = 1.0;
    double gv = 0.0, av = 0.0, dev = 0.0, an = 0.0;
    /* Until the bias has been learned once, it may be off by more than the
     * steady-state gate (an uncalibrated gyro): accept a larger mean; once
     * it rests on FUSION_BIAS_SURE_S of stillness, a mean further from it
     * than FUSION_STILL_GYRO_MEAN_SURE is a slow turn, not a bias that
     * drifts over minutes. */
    double gate = f->still_total_s < FUSION_BIAS_FAST_S   ? FUSION_STILL_GYRO_MEAN_START
                  : f->still_total_s < FUSION_BIAS_SURE_S ? FUSION_STILL_GYRO_MEAN
                                                          : FUSION_STILL_GYRO_MEAN_SURE;
    for (int i = 0; i < 3; i++) {
        double d = g[i] - f->gyro_mean[i];
        f->gyro_mean[i] += k * d;
        gv += d * d;
        double e = a[i] - f->acc_mean[i];
        f->acc_mean[i] += k * e;
        av += e * e;
        double m = f->gyro_mean[i] - f->bias[i];
        dev += m * m;
        an += f->acc_mean[i] * f->acc_mean[i];
    }
    /* Exponentially weighted variance (West 1979 form), each sample's
     * share capped at FUSION_STILL_VAR_CAP times the threshold: beyond it
     * a sample says no more than "moving", and uncapped, a 10 rad/s yank
     * takes ln(1e6) windows (1.4 s) to be forgotten, not ln(100) (0.5 s). */
    const double gcap = FUSION_STILL_VAR_CAP * FUSION_STILL_GYRO_STD * FUSION_STILL_GYRO_STD;
    const double acap = FUSION_STILL_VAR_CAP * FUSION_STILL_ACC_STD * FUSION_STILL_ACC_STD;
    f->gyro_var = (1.0 - k) * (f->gyro_var + k * (gv < gcap ? gv : gcap));
    f->acc_var = (1.0 - k) * (f->acc_var + k * (av < acap ? av : acap));
    /* ||acc mean| - g| < d without the square root: the norm squared
     * between (g - d)^2 and (g + d)^2. */
    const double G = f->cfg.gravity_m_s2;
    int still = f->gyro_var < FUSION_STILL_GYRO_STD * FUSION_STILL_GYRO_STD &&
                dev < gate * gate &&
                f->acc_var < FUSION_STILL_ACC_STD * FUSION_STILL_ACC_STD &&
                an > (G - FUSION_STILL_ACC_G) * (G - FUSION_STILL_ACC_G) &&
                an < (G + FUSION_STILL_ACC_G) * (G + FUSION_STILL_ACC_G);
    if (still && f->still_s != 0.0) {
        /* The gravity direction must hold still too: a slow turn about a
         * horizontal axis below the gyro gate moves it (0.5 deg/s: past
         * FUSION_STILL_ACC_DIR_RAD, 0.3 deg, in 0.6 s, where the 0.1 s
         * mean's noise is ~0.05 deg). The anchor is the mean where the
         * stillness began, renewed every FUSION_STILL_REANCHOR_S: what
         * moves slower than 0.3 deg in that time is the accelerometer's
         * own drift at rest (fusion.h `still`), and a turn that slow is
         * below every gyro gate's bias error too. */
        const double *u = f->acc_mean, *v = f->still_acc_dir;
        double c0 = u[1] * v[2] - u[2] * v[1], c1 = u[2] * v[0] - u[0] * v[2],
               c2 = u[0] * v[1] - u[1] * v[0];
        double v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        if (!(c0 * c0 + c1 * c1 + c2 * c2 <
              FUSION_STILL_ACC_DIR_RAD * FUSION_STILL_ACC_DIR_RAD * an * v2)) {
            /* Turned: not still for FUSION_STILL_TURN_S at least, from a
             * new anchor, so that a turn slow enough to pass the hold
             * before it moves the direction this far is caught at its
             * next step and never flagged. */
            memcpy(f->still_acc_dir, f->acc_mean, sizeof f->still_acc_dir);
            f->still_anchor_s = 0.0;
            f->still_s = -FUSION_STILL_TURN_S;
            return;
        }
        f->still_anchor_s += dt;
    }
    if (still && (f->still_s == 0.0 || f->still_anchor_s >= FUSION_STILL_REANCHOR_S)) {
        memcpy(f->still_acc_dir, f->acc_mean, sizeof f->still_acc_dir);
        f->still_anchor_s = 0.0;
    }
    f->still_s = still ? f->still_s + dt : 0.0;
}

static void fusion_start(fusion_filter *f, const double a[3], double acc_weight)
{
    static const double up[3] = {0.0, 1.0, 0.0};
    if (acc_weight > 0.0) {
        f->st.q = quat_from_to(a, up);
        f->st.flags |= FUSION_FLAG_TILT;
    }
}

/* See `accel` in fusion.h: the gravity reference's gain for this sample
 * (in->acc_blend_k, 0 when the sample is not usable) and its trust
 * (in->acc_trust: the average's age, 0 while a gyro axis is held), and the
 * average's age bookkeeping. Shared by both forms of the average below.
 *
 * Until 2 tau of age, a mean weighted by each sample's age (weights 1, 2,
 * 3, ...: k = 2 dt / (age + dt)); exponential with tau after, where the two
 * gains meet. A plain running mean has a hard edge at the start: its error
 * from motion is (v(t) - v(0)) / t, and a start mid-shake (v(0) large) left
 * 2 deg in the first second that the filters then needed seconds to forget
 * (4 Hz shake: 0.44 deg RMS over 2-10 s). With the linear ramp the start
 * edge is gone, what is left falls as position / t^2 (0.06 deg). */
static void fusion_gravity_gain(fusion_filter *f, fusion_step *in, int acc_ok, int gyro_trusted)
{
    in->acc_blend_k = 0.0;
    in->acc_trust = 0.0;
    if (!acc_ok)
        return;
    if (f->cfg.acc_lowpass_tau_s < 0) {
        in->acc_blend_k = 1.0; /* raw samples, as chosen */
        in->acc_trust = gyro_trusted ? 1.0 : 0.0;
        return;
    }
    if (!f->acc_lp_started)
        f->acc_lp_age_s = 0.0;
    f->acc_lp_age_s += in->dt_s;
    double k = f->acc_lp_age_s < 2.0 * f->cfg.acc_lowpass_tau_s
                   ? 2.0 * in->dt_s / (f->acc_lp_age_s + in->dt_s)
                   : in->dt_s * f->acc_lp_inv_tau;
    if (k > 1.0 || !f->acc_lp_started)
        k = 1.0; /* the first sample; or a gap longer than a tiny chosen tau */
    f->acc_lp_started = 1;
    in->acc_blend_k = k;
    /* While a gyro axis is held (saturated), the average goes on in the
     * extrapolated frame but the methods do not correct from it. Trust
     * grows with the average's age: one sample taken mid-motion is not
     * gravity yet. */
    if (gyro_trusted) {
        double age = f->acc_lp_age_s * f->acc_lp_inv_tau;
        in->acc_trust = age < 1.0 ? age : 1.0;
    }
}

/* The average in the head frame, for the methods that take a gravity
 * reference as a vector (all but the ESKF, which keeps its own in its world
 * frame): replaces in->acc_m_s2 and in->acc_weight with it.
 *
 * The average lives in the strapdown world frame, but it is kept as that
 * vector seen from the head: lp_head = R(q_strap)^T lp_world. Since
 * q_strap' = q_strap exp(rv), lp_head' = R(exp(rv))^T lp_head, and the
 * blend with a new sample is linear, so both forms give the same numbers;
 * this one costs one small rotation per sample instead of a quaternion
 * product, a normalisation and two rotations (and needs no q_strap). */
static void fusion_gravity_reference(fusion_filter *f, fusion_step *in, const double a[3])
{
    if (f->cfg.acc_lowpass_tau_s < 0)
        return; /* raw samples, as chosen: acc_weight is the sample's own */
    if (f->acc_lp_started) {
        double rv[3];
        for (int i = 0; i < 3; i++)
            rv[i] = -in->omega_mean_rad_s[i] * in->dt_s;
        quat_rotate_unit(quat_exp(rv), f->acc_lp, f->acc_lp);
    }
    const double k = in->acc_blend_k;
    if (k == 0.0) {
        in->acc_weight = 0.0;
        return;
    }
    double n2 = 0.0;
    for (int i = 0; i < 3; i++) {
        f->acc_lp[i] += k * (a[i] - f->acc_lp[i]);
        n2 += f->acc_lp[i] * f->acc_lp[i];
        in->acc_m_s2[i] = f->acc_lp[i];
    }
    in->acc_weight = in->acc_trust == 0.0 ? 0.0
                                          : fusion_gravity_weight(n2, in->gravity_m_s2) * in->acc_trust;
}

/* The rates the methods other than the ESKF integrate: bias-corrected,
 * held axes extrapolated (see `trust` in fusion.h), and the front end's
 * smoothed alpha. */
static void fusion_rates(fusion_filter *f, fusion_step *in, const double g[3], unsigned trusted,
                         unsigned clipped)
{
    const double dt = in->dt_s;
    /* alpha += ka (slope - alpha), slope = (w - w_last) / dt, ka = dt / tau:
     * = alpha + (w - w_last) / tau - ka alpha, no division unless a gap
     * makes dt > tau (then ka = 1: alpha = slope). */
    double ka = dt * (1.0 / FUSION_ALPHA_TAU_S), ka_dt = 1.0 / FUSION_ALPHA_TAU_S;
    if (ka > 1.0) {
        ka = 1.0;
        ka_dt = 1.0 / dt;
    }
    for (int i = 0; i < 3; i++) {
        double w;
        if (trusted & (1u << i)) {
            w = g[i] - f->bias[i];
            if (f->untrusted_s[i] < 0.0)
                f->alpha_est[i] += ka_dt * (w - f->omega_trusted[i]) - ka * f->alpha_est[i];
            f->omega_trusted[i] = w;
            f->untrusted_s[i] = -1.0;
        } else {
            if (f->untrusted_s[i] < 0.0) {
                f->untrusted_s[i] = 0.0;
                f->sat_omega0[i] = f->omega_trusted[i];
                f->sat_alpha0[i] = f->alpha_est[i];
            }
            f->untrusted_s[i] += dt;
            w = f->sat_omega0[i] + f->sat_alpha0[i] * FUSION_SAT_TAU_S *
                                       (1.0 - exp(-f->untrusted_s[i] / FUSION_SAT_TAU_S));
            if (clipped & (1u << i)) {
                double lb = g[i] - f->bias[i];
                if ((lb > 0.0 && w < lb) || (lb < 0.0 && w > lb))
                    w = lb;
            }
            w = fusion_clamp(w, FUSION_MAX_RATE_RAD_S);
            /* Held rates feed the alpha estimate no more: restart it from
             * zero so a recovered axis does not inherit a stale slope. */
            f->alpha_est[i] = 0.0;
        }
        in->omega_rad_s[i] = w;
        in->omega_mean_rad_s[i] = 0.5 * (f->omega_prev[i] + w);
        f->omega_prev[i] = w;
    }
}

/* A method other than the ESKF, and the last line of defence on its
 * result. */
static void fusion_other_step(fusion_filter *f, const fusion_step *in, fusion_state *st)
{
    const quat q_before = st->q;
    for (int i = 0; i < 3; i++) {
        st->omega_rad_s[i] = in->omega_rad_s[i];
        st->alpha_rad_s2[i] = f->alpha_est[i];
        st->gyro_bias_rad_s[i] = f->bias[i];
    }
    switch (f->cfg.method) {
    case FUSION_GYRO: fusion_gyro_step(&f->m.gyro, in, st); break;
    case FUSION_COMPLEMENTARY: fusion_complementary_step(&f->m.complementary, in, st); break;
    case FUSION_MAHONY: fusion_mahony_step(&f->m.mahony, in, st); break;
    case FUSION_MADGWICK: fusion_madgwick_step(&f->m.madgwick, in, st); break;
    default: break;
    }
    /* Last line of defence: nothing non-finite leaves. One test for all
     * thirteen numbers (a sum is finite only if every term is; the terms are
     * far below overflow), the repair only when it fails. Every method ends
     * with quat_normalize, so a finite q is unit. */
    double chk = st->q.w + st->q.x + st->q.y + st->q.z;
    for (int i = 0; i < 3; i++)
        chk += st->omega_rad_s[i] + st->alpha_rad_s2[i] + st->gyro_bias_rad_s[i];
    if (!isfinite(chk)) {
        if (!isfinite(st->q.w + st->q.x + st->q.y + st->q.z))
            st->q = q_before;
        for (int i = 0; i < 3; i++) {
            st->omega_rad_s[i] = fusion_finite_or(st->omega_rad_s[i], 0.0);
            st->alpha_rad_s2[i] = fusion_finite_or(st->alpha_rad_s2[i], 0.0);
            st->gyro_bias_rad_s[i] = fusion_finite_or(st->gyro_bias_rad_s[i], 0.0);
        }
    }
    for (int i = 0; i < 3; i++) {
        st->omega_rad_s[i] = fusion_limit(st->omega_rad_s[i], FUSION_MAX_RATE_RAD_S);
        st->alpha_rad_s2[i] = fusion_limit(st->alpha_rad_s2[i], 1e4);
    }
}

void fusion_update(fusion_filter *f, const hmd_imu_sample *s)
{
    if (!f || !s)
        return;
    const double G = f->cfg.gravity_m_s2;
    double g[3], a[3];
    unsigned trusted = 7u, clipped = 0u;
    int bad = 0, acc_ok = 1;
    for (int i = 0; i < 3; i++) {
        g[i] = s->gyro_rad_s[i];
        if (!(fabs(g[i]) <= FUSION_MAX_RATE_RAD_S)) { /* also NaN and inf */
            /* Beyond every gyro's range is not a clip but garbage: no
             * lower bound can be read from it. */
            g[i] = 0.0;
            bad = 1;
            trusted &= ~(1u << i);
        } else if (s->flags & (HMD_SAMPLE_GYRO_SATURATED_X << i)) {
            trusted &= ~(1u << i);
            clipped |= 1u << i;
        }
        a[i] = s->acc_m_s2[i];
        if (!(fabs(a[i]) <= FUSION_MAX_ACC_M_S2)) { /* also NaN and inf */
            a[i] = 0.0;
            bad = 1;
            acc_ok = 0;
        }
    }
    /* A clipped accelerometer axis still goes into the gravity reference,
     * at its clip level (fusion_clip.h: leaving it out keeps a biased
     * subset); it sets no start tilt and is no sign of stillness. */
    const unsigned acc_clipped = (s->flags / HMD_SAMPLE_ACC_SATURATED_X) & 7u;
    /* The raw sample's weight is needed only to set the start tilt and by
     * the raw-sample mode; otherwise the gravity reference replaces it. */
    double acc_w = 0.0;
    if (acc_ok && !acc_clipped && (!f->started || !(f->st.flags & FUSION_FLAG_TILT) ||
                   f->cfg.acc_lowpass_tau_s < 0))
        acc_w = fusion_acc_weight(sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), G);
    uint32_t now = bad ? FUSION_FLAG_BAD_INPUT : 0u;

    if (!f->started) {
        f->started = 1;
        f->last_ticks = s->ticks;
        f->st.ticks = s->ticks;
        fusion_start(f, a, acc_w);
        for (int i = 0; i < 3; i++) {
            double w = (trusted & (1u << i)) ? g[i] - f->bias[i] : 0.0;
            f->omega_prev[i] = f->omega_trusted[i] = w;
            f->gyro_mean[i] = g[i];
            f->acc_mean[i] = a[i];
            f->st.omega_rad_s[i] = w;
        }
        if (trusted != 7u || bad)
            f->recover_left = FUSION_RECOVER_SAMPLES;
        f->st.flags |= FUSION_FLAG_VALID | now |
                       (f->recover_left ? FUSION_FLAG_DEGRADED : 0u) |
                       (trusted != 7u ? FUSION_FLAG_SATURATED : 0u);
        return;
    }
    if (!(f->st.flags & FUSION_FLAG_TILT))
        fusion_start(f, a, acc_w);
    if (s->ticks <= f->last_ticks) {
        if (f->last_ticks - s->ticks > (uint64_t)(FUSION_RESYNC_S * FUSION_TICKS_PER_S)) {
            /* Far backwards: the device clock restarted (or one garbage
             * timestamp jumped ahead and this is the real clock again).
             * Re-anchor; skipping until the clock caught up would lose
             * everything until then. */
            f->last_ticks = s->ticks;
            f->recover_left = FUSION_RECOVER_SAMPLES;
            f->st.flags = (f->st.flags & FUSION_PERSISTENT_FLAGS) | now | FUSION_FLAG_SKIPPED |
                          FUSION_FLAG_GAP | FUSION_FLAG_DEGRADED;
            return;
        }
        f->st.flags = (f->st.flags & FUSION_PERSISTENT_FLAGS) | now | FUSION_FLAG_SKIPPED;
        return;
    }
    double dt = (double)(s->ticks - f->last_ticks) * (1.0 / FUSION_TICKS_PER_S);
    f->last_ticks = s->ticks;
    if (dt > f->cfg.max_dt_s) {
        dt = f->cfg.max_dt_s;
        now |= FUSION_FLAG_GAP;
    }

    fusion_stillness(f, g, a, dt, trusted == 7u && acc_ok && !acc_clipped);
    int still = f->still_s >= FUSION_STILL_HOLD_S;
    if (still && !f->cfg.no_bias_learning) {
        /* The mean over all the stillness seen, the latest
         * FUSION_BIAS_TAU_MAX_S of it once there is more (the bias drifts
         * with temperature); from FUSION_BIAS_TAU_FAST_S at the start. */
        double tau = f->still_total_s < FUSION_BIAS_TAU_FAST_S ? FUSION_BIAS_TAU_FAST_S
                     : f->still_total_s > FUSION_BIAS_TAU_MAX_S ? FUSION_BIAS_TAU_MAX_S
                                                                 : f->still_total_s;
        double k = dt * (1.0 / tau);
        for (int i = 0; i < 3; i++)
            f->bias[i] = fusion_limit(f->bias[i] + k * (f->gyro_mean[i] - f->bias[i]), 0.2);
        f->still_total_s += dt;
    }

    fusion_step in;
    in.dt_s = dt;
    in.gyro_trusted = trusted;
    in.acc_clipped = acc_ok ? acc_clipped : 0u;
    in.acc_weight = trusted == 7u ? acc_w : 0.0;
    in.gravity_m_s2 = G;
    in.still = still;
    in.learn_bias = !f->cfg.no_bias_learning;
    fusion_gravity_gain(f, &in, acc_ok, trusted == 7u);
    if (trusted != 7u || (now & (FUSION_FLAG_GAP | FUSION_FLAG_BAD_INPUT)))
        f->recover_left = FUSION_RECOVER_SAMPLES;
    else if (f->recover_left > 0)
        f->recover_left--;

    for (int i = 0; i < 3; i++) {
        in.gyro_rad_s[i] = g[i]; /* 0 already where neither trusted nor clipped */
        in.acc_m_s2[i] = a[i];
        in.gyro_bias_rad_s[i] = f->bias[i];
    }

    fusion_state *st = &f->st; /* in place: the methods update it */
    if (f->cfg.method == FUSION_ESKF) {
        /* The ESKF keeps its own rate, alpha and bias states (held axes
         * included) and its own gravity average, and every output it
         * writes is finite and bounded (fusion_eskf.h): the front end's
         * extrapolation, head-frame average and last line of defence
         * would only be overwritten. */
        fusion_eskf_step(&f->m.eskf, &in, st);
    } else {
        fusion_rates(f, &in, g, trusted, clipped);
        fusion_gravity_reference(f, &in, a);
        fusion_other_step(f, &in, st);
    }
    st->ticks = s->ticks;
    st->flags = (st->flags & (FUSION_FLAG_VALID | FUSION_FLAG_TILT | FUSION_FLAG_ALPHA_FILTERED)) | now |
                (trusted != 7u ? FUSION_FLAG_SATURATED : 0u) |
                (f->recover_left ? FUSION_FLAG_DEGRADED : 0u) | (still ? FUSION_FLAG_STILL : 0u);
}
