/* track6: IMU + light position filter (contract in track6.h). */
#include "tracking/track6.h"

#include <math.h>
#include <string.h>

#include "hmd/hmd.h"
#include "tracking/config_default.h"

#define TICKS_PER_S 48e6
#define MAX_DT_S 0.05
#define ACC_EMA_TAU_S 0.01
#define PREDICT_ACC_TAU_S 0.04
#define HOLD_VEL_TAU_S 1.0
#define MAX_ACC_M_S2 2000.0
#define MAX_POS_M 1000.0
/* The bias's variance at the start, (m/s^2)^2: its std, 0.3 m/s^2, covers the
 * fusion's tilt error at the first pose (1 deg: 0.17 m/s^2) with room. */
#define BIAS_VAR0 0.1
/* A correction larger than this is blended in (blend_tau_s), not shown at once. */
#define BLEND_MIN_M 0.001
/* Rejected light poses among the last 32 that re-anchor the filter. */
#define REJECT_RESET 12
/* The velocity variance a re-anchor leaves at least, (m/s)^2: rejected poses
 * mean the filter was wrong, and its velocity may be what was wrong (a
 * clipped accelerometer in a yank leaves it metres a second off). */
#define VEL_VAR_REANCHOR 0.25
/* A light pose whose orientation is this far from the filter's at its ticks
 * is rejected like a position outlier while the headset holds still (a
 * still LH2 headset's poses stay within 1.8 deg, a Vive's within 0.25 deg;
 * in a fast yank the light's own orientation is off by 10 deg, and turning
 * the world by that is what must not happen). Still: no rate above
 * STILL_RAD_S for STILL_S. */
#define ORIENT_GATE_RAD (3.0 * M_PI / 180.0)
#define STILL_RAD_S 0.2
#define STILL_S 0.2
/* The specific force's EMA, headset frame, that measures gravity at a turn. */
#define STILL_ACC_TAU_S 0.05
/* Quiet: no rate above QUIET_RAD_S, and the specific force within
 * QUIET_ACC_M_S2 of its 50 ms mean and the linear acceleration below it,
 * for QUIET_S. */
#define QUIET_RAD_S 0.03
#define QUIET_ACC_M_S2 0.15
#define QUIET_S 0.1
#define TINY 1e-200
/* The light's pose-to-pose scatter: its EMA's time constant, and the
 * longest gap between two poses that still measures it. */
#define SCATTER_TAU_S 0.3
#define SCATTER_GAP_S 0.05
#define SCATTER_CAP 3.0 /* sigmas: the most one difference adds */


/* The light world's gravity to start from: the fusion's up turned into it. */
static void set_offset(track6 *t, quat off)
{
    double up[3] = {0, t->cfg.gravity_m_s2, 0};
    quat_rotate(quat_normalize(off), up, t->gravity_world);
}

void track6_init(track6 *t, const track6_config *cfg)
{
    memset(t, 0, sizeof *t);
    track6_config c = cfg ? *cfg : (track6_config){0};
    c.acc_noise = config_default(c.acc_noise, 1e-5);
    c.bias_walk = config_default(c.bias_walk, 1e-4);
    c.clip_noise = config_default(c.clip_noise, 300);
    c.quiet_noise = config_default(c.quiet_noise, 1e-6);
    c.light_smear_s = c.light_smear_s < 0 ? 0 : config_default(c.light_smear_s, 0.004);
    c.light_sigma_m = config_default(c.light_sigma_m, 0.001);
    c.gate_sigma = config_default(c.gate_sigma, 5);
    c.offset_tau_s = config_default(c.offset_tau_s, 0.5);
    c.lost_s = config_default(c.lost_s, 0.1);
    c.hold_s = config_default(c.hold_s, 5);
    c.blend_tau_s = config_default(c.blend_tau_s, 0.3);
    c.gravity_m_s2 = config_default(c.gravity_m_s2, 9.80665);
    t->cfg = c;
    t->q = t->q_fusion = quat_identity();
    set_offset(t, quat_identity());
}

/* Within TRACK6_CLIP_HOLD_S of the newest clipped sample. */
static int clip_recent(const track6 *t)
{
    return t->clip_ticks && t->ticks - t->clip_ticks < (uint64_t)(TRACK6_CLIP_HOLD_S * TICKS_PER_S);
}

/* The IMU quiet for QUIET_S up to the newest sample. */
static int is_quiet(const track6 *t) { return t->ticks - t->stirred_ticks > (uint64_t)(QUIET_S * TICKS_PER_S); }


/* x' = F x + G a, P' = F P F^T + Q for one axis; F = [1 dt -h; 0 1 -dt;
 * 0 0 1], h = dt^2 / 2, written out (F is sparse: a third of the flops of
 * the two products). quiet: no acceleration and the bias left out (F's
 * bias column zero, no walk): nothing drives or observes it then. */
static void axis_predict(double x[3], double P[3][3], double a, double dt, double q, int quiet,
                         const track6_config *c)
{
    double h = 0.5 * dt * dt, bh = quiet ? 0 : h, bd = quiet ? 0 : dt, u = quiet ? 0 : a - x[2];
    x[0] += x[1] * dt + u * h;
    x[1] += u * dt;
    double A[3][3];
    for (int j = 0; j < 3; j++) {
        A[0][j] = P[0][j] + dt * P[1][j] - bh * P[2][j];
        A[1][j] = P[1][j] - bd * P[2][j];
        A[2][j] = P[2][j];
    }
    for (int i = 0; i < 3; i++) {
        double r0 = A[i][0] + dt * A[i][1] - bh * A[i][2], r1 = A[i][1] - bd * A[i][2];
        P[i][0] = r0;
        P[i][1] = r1;
        P[i][2] = A[i][2];
    }
    P[0][0] += q * h * dt * (2.0 / 3.0);
    P[0][1] += q * h;
    P[1][0] = P[0][1];
    P[1][1] += q * dt;
    P[2][2] += quiet ? 0 : c->bias_walk * dt;
    if (quiet) /* the bias out of the model: uncorrelated (left to decay, they end denormal) */
        P[0][2] = P[2][0] = P[1][2] = P[2][1] = 0;
}

/* exp(-dt / tau) for the filter's two time constants, cached for the last
 * dt (the IMU's is nearly always the same). */
static void decays(track6 *t, double dt, double *ema, double *blend)
{
    if (dt != t->decay_dt) {
        t->decay_dt = dt;
        t->decay_ema = 1 - exp(-dt / ACC_EMA_TAU_S);
        t->decay_blend = exp(-dt / t->cfg.blend_tau_s);
    }
    *ema = t->decay_ema;
    *blend = t->decay_blend;
}

void track6_imu(track6 *t, uint64_t ticks, quat q, const double omega_rad_s[3], const double acc_m_s2[3],
                uint32_t sample_flags)
{
    if (!quat_vec3_is_finite(acc_m_s2) || !quat_vec3_is_finite(omega_rad_s) || !quat_is_finite(q) ||
        (t->have_imu && ticks <= t->ticks)) {
        t->stats.imu_bad++;
        return;
    }
    t->stats.imu++;
    double dt = t->have_imu ? (double)(ticks - t->ticks) / TICKS_PER_S : 0;
    if (dt > MAX_DT_S)
        dt = MAX_DT_S;
    t->have_imu = 1;
    t->ticks = ticks;
    t->q_fusion = q;
    if (!t->have_world) {
        t->q = q; /* the fusion's world until the light makes one */
    } else {
        double rv[3] = {omega_rad_s[0] * dt, omega_rad_s[1] * dt, omega_rad_s[2] * dt};
        t->q = quat_normalize(quat_mul(t->q, quat_exp(rv)));
    }
    if (omega_rad_s[0] * omega_rad_s[0] + omega_rad_s[1] * omega_rad_s[1] + omega_rad_s[2] * omega_rad_s[2] >
        STILL_RAD_S * STILL_RAD_S)
        t->moving_ticks = ticks;
    double ema_still = 1 - exp(-dt / STILL_ACC_TAU_S), dev2 = 0;
    for (int k = 0; k < 3; k++) {
        double d = acc_m_s2[k] - t->acc_head[k];
        dev2 += d * d;
        t->acc_head[k] += (t->have_acc_head ? ema_still : 1) * d;
    }
    if (omega_rad_s[0] * omega_rad_s[0] + omega_rad_s[1] * omega_rad_s[1] + omega_rad_s[2] * omega_rad_s[2] >
            QUIET_RAD_S * QUIET_RAD_S ||
        dev2 > QUIET_ACC_M_S2 * QUIET_ACC_M_S2 || !t->have_acc_head)
        t->stirred_ticks = ticks;
    t->have_acc_head = 1;
    t->ring_ticks[t->ring_head % TRACK6_RING] = ticks;
    t->ring_q[t->ring_head % TRACK6_RING] = t->q;
    t->ring_head++;
    if (!t->have_world)
        return;
    double f[3], a[3], lin2 = 0;
    quat_rotate(t->q, acc_m_s2, f);
    for (int k = 0; k < 3; k++) {
        f[k] -= t->gravity_world[k];
        a[k] = fabs(f[k]) < MAX_ACC_M_S2 ? f[k] : 0;
        lin2 += (a[k] - t->x[k][2]) * (a[k] - t->x[k][2]);
    }
    if (lin2 > QUIET_ACC_M_S2 * QUIET_ACC_M_S2)
        t->stirred_ticks = ticks;
    double lost = (double)(ticks - t->light_ticks) / TICKS_PER_S;
    double ema, decay_b, decay_v = 1;
    decays(t, dt, &ema, &decay_b);
    if (lost > t->cfg.hold_s)
        decay_v = exp(-dt / HOLD_VEL_TAU_S);
    if (sample_flags & (HMD_SAMPLE_ACC_SATURATED_X | HMD_SAMPLE_ACC_SATURATED_Y | HMD_SAMPLE_ACC_SATURATED_Z))
        t->clip_ticks = ticks;
    double qn = t->cfg.acc_noise + (clip_recent(t) ? t->cfg.clip_noise : 0);
    int quiet = is_quiet(t);
    if (quiet)
        qn = t->cfg.quiet_noise;
    for (int k = 0; k < 3; k++) {
        axis_predict(t->x[k], t->P[k], a[k], dt, qn, quiet, &t->cfg);
        t->x[k][1] *= decay_v;
        /* quiet: none (already under QUIET_ACC_M_S2) */
        t->acc_lin[k] = quiet ? 0 : t->acc_lin[k] + ema * (a[k] - t->x[k][2] - t->acc_lin[k]);
        /* a quiet axis at exactly 0 converges geometrically on it: below
         * TINY the state ends denormal and every step ~50x slower */
        for (int i = 0; i < 2; i++)
            if (fabs(t->x[k][i]) < TINY)
                t->x[k][i] = 0;
        t->blend[k] *= decay_b;
    }
}

/* The fused orientation at ticks (the nearest in the ring); 0 if none. */
static int ring_at(const track6 *t, uint64_t ticks, quat *q)
{
    unsigned n = t->ring_head < TRACK6_RING ? t->ring_head : TRACK6_RING;
    uint64_t best = UINT64_MAX;
    for (unsigned i = 0; i < n; i++) {
        unsigned j = (t->ring_head - 1 - i) % TRACK6_RING;
        uint64_t d = t->ring_ticks[j] > ticks ? t->ring_ticks[j] - ticks : ticks - t->ring_ticks[j];
        if (d < best) {
            best = d;
            *q = t->ring_q[j];
        }
        if (t->ring_ticks[j] <= ticks)
            break;
    }
    return best < (uint64_t)(0.02 * TICKS_PER_S);
}


/* The light world turned by c (light from the filter's world), or the
 * filter's orientation drifted (a gyro clipped in a yank): either way the
 * orientation and its ring turn onto the light's, and gravity is measured
 * again in it (the specific force of rest, less the bias), which tells the
 * two apart by itself: a turned world turns it, a drift leaves it. */
static void turn_world(track6 *t, quat c)
{
    t->q = quat_normalize(quat_mul(c, t->q));
    for (unsigned i = 0; i < TRACK6_RING; i++)
        t->ring_q[i] = quat_normalize(quat_mul(c, t->ring_q[i]));
    double g[3], v[3] = {t->x[0][1], t->x[1][1], t->x[2][1]};
    quat_rotate(t->q, t->acc_head, g);
    quat_rotate(c, v, v);
    for (int k = 0; k < 3; k++) {
        t->gravity_world[k] = g[k] - t->x[k][2];
        t->x[k][1] = v[k];
    }
}

/* Re-anchor on the light: position there, velocity and bias kept, the
 * covariance reset; the shown position blends from where it was. */
static void anchor(track6 *t, const double p[3], double lag, int blend)
{
    for (int k = 0; k < 3; k++) {
        double shown = t->x[k][0] + t->blend[k];
        t->x[k][0] = p[k] + t->x[k][1] * lag;
        t->blend[k] = blend ? shown - t->x[k][0] : 0;
        double s2 = t->cfg.light_sigma_m * t->cfg.light_sigma_m;
        double P[3][3] = {{s2, 0, 0},
                          {0, blend ? fmax(t->P[k][1][1], VEL_VAR_REANCHOR) : 0.25, 0},
                          {0, 0, blend ? t->P[k][2][2] : BIAS_VAR0}};
        memcpy(t->P[k], P, sizeof P);
    }
    t->world_gen++;
    t->reject_bits = 0;
}

/* The light world moved (err: light from the filter's world): re-anchored
 * on the pose, and turned with it when still (moving, the light's
 * orientation error is the motion's). */
static void remake(track6 *t, quat err, uint64_t ticks, const double p_m[3], double lag, int still)
{
    t->stats.resets++;
    if (still)
        turn_world(t, err.w < 0 ? (quat){-err.w, -err.x, -err.y, -err.z} : err);
    anchor(t, p_m, lag, 1);
    t->light_ticks = ticks;
}

/* The scatter of consecutive light poses about the filter's motion between
 * them, per axis (half the squared difference: one pose's share), over
 * SCATTER_TAU_S; not after a clip, where the filter's velocity is what
 * is off. */
static void light_scatter(track6 *t, uint64_t ticks, const double p_m[3], int clipped)
{
    if (t->light_prev_ticks && ticks > t->light_prev_ticks && !clipped &&
        ticks - t->light_prev_ticks < (uint64_t)(SCATTER_GAP_S * TICKS_PER_S)) {
        double dt = (double)(ticks - t->light_prev_ticks) / TICKS_PER_S, a = 1 - exp(-dt / SCATTER_TAU_S);
        for (int k = 0; k < 3; k++) {
            double d = p_m[k] - t->light_prev[k] - t->x[k][1] * dt;
            double r2 = fmax(t->cfg.light_sigma_m * t->cfg.light_sigma_m, t->scatter[k]);
            t->scatter[k] += a * (fmin(0.5 * d * d, SCATTER_CAP * SCATTER_CAP * r2) - t->scatter[k]);
        }
    }
    memcpy(t->light_prev, p_m, sizeof t->light_prev);
    t->light_prev_ticks = ticks;
}

int track6_light(track6 *t, uint64_t ticks, const double p_m[3], quat q)
{
    t->stats.light++;
    quat qf;
    if (!quat_vec3_is_finite(p_m) || !quat_is_finite(q) || fabs(p_m[0]) + fabs(p_m[1]) + fabs(p_m[2]) > MAX_POS_M ||
        !t->have_imu || ticks > t->ticks + (uint64_t)(0.05 * TICKS_PER_S) || !ring_at(t, ticks, &qf)) {
        t->stats.light_bad++;
        return 0;
    }
    double lag = ticks < t->ticks ? (double)(t->ticks - ticks) / TICKS_PER_S : 0;
    quat off_meas = quat_mul(q, quat_conj(qf)); /* before the world: light from fusion world */
    if (off_meas.w < 0)
        off_meas = (quat){-off_meas.w, -off_meas.x, -off_meas.y, -off_meas.z};
    if (!t->have_world) {
        t->have_world = 1;
        set_offset(t, off_meas);
        t->q = quat_normalize(quat_mul(off_meas, t->q));
        for (unsigned i = 0; i < TRACK6_RING; i++)
            t->ring_q[i] = quat_normalize(quat_mul(off_meas, t->ring_q[i]));
        anchor(t, p_m, lag, 0);
        t->light_ticks = ticks;
        for (int k = 0; k < 2; k++)
            t->min_xz[k] = t->max_xz[k] = p_m[2 * k];
        t->stats.light_used++;
        return 1;
    }
    int was_lost = (double)(t->ticks - t->light_ticks) / TICKS_PER_S > t->cfg.lost_s;
    /* after a clip the IMU path was wrong, not the light: its corrections shown at once */
    int clipped = clip_recent(t), quiet = is_quiet(t);
    double y[3], S[3], gate = 0;
    light_scatter(t, ticks, p_m, clipped);
    for (int k = 0; k < 3; k++) {
        /* quiet, the velocity is no motion's (a world turning while refined
         * moves the light tens of mm and the filter's velocity with it) */
        double smear = quiet ? 0 : t->cfg.light_smear_s * t->x[k][1];
        double r2 = fmax(t->cfg.light_sigma_m * t->cfg.light_sigma_m, t->scatter[k]) + smear * smear;
        const double(*P)[3] = t->P[k];
        /* H = [1, -lag, 0] */
        double HP0 = P[0][0] - lag * P[1][0], HP1 = P[0][1] - lag * P[1][1];
        S[k] = HP0 - lag * HP1 + r2;
        y[k] = p_m[k] - (t->x[k][0] - lag * t->x[k][1]);
        gate = fmax(gate, y[k] * y[k] / S[k]);
    }
    quat err = quat_mul(q, quat_conj(qf)); /* light from the filter's world */
    int still = t->ticks - t->moving_ticks > (uint64_t)(STILL_S * TICKS_PER_S);
    int turned = still && 2 * acos(fmin(1.0, fabs(err.w))) > ORIENT_GATE_RAD;
    if ((gate > t->cfg.gate_sigma * t->cfg.gate_sigma || turned) && !was_lost) {
        t->stats.light_rejected++;
        t->reject_bits = t->reject_bits << 1 | 1u;
        if (__builtin_popcount(t->reject_bits) >= REJECT_RESET)
            remake(t, err, ticks, p_m, lag, still);
        return 0;
    }
    if (turned) { /* light back in a turned world: the IMU has not drifted that far */
        remake(t, err, ticks, p_m, lag, still);
        t->stats.light_used++;
        return 1;
    }
    t->reject_bits <<= 1;
    for (int k = 0; k < 3; k++) {
        double(*P)[3] = t->P[k];
        double PH[3], K[3];
        for (int i = 0; i < 3; i++)
            PH[i] = P[i][0] - lag * P[i][1];
        for (int i = 0; i < 3; i++)
            K[i] = PH[i] / S[k];
        double before = t->x[k][0];
        for (int i = 0; i < 3; i++)
            t->x[k][i] += K[i] * y[k];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                P[i][j] -= K[i] * PH[j];
        if (was_lost || (!clipped && fabs(t->x[k][0] - before) > BLEND_MIN_M))
            t->blend[k] += before - t->x[k][0];
    }
    /* the orientation pulled toward the light's, by the error at the pose's ticks */
    double k_q = 1 - exp(-(double)(ticks - t->light_ticks) / TICKS_PER_S / t->cfg.offset_tau_s), rv[3];
    if (ticks > t->light_ticks) {
        quat_log(quat_mul(q, quat_conj(qf)), rv);
        for (int k = 0; k < 3; k++)
            rv[k] *= k_q;
        t->q = quat_normalize(quat_mul(quat_exp(rv), t->q));
    }
    if (ticks > t->light_ticks)
        t->light_ticks = ticks;
    for (int k = 0; k < 2; k++) {
        t->min_xz[k] = fmin(t->min_xz[k], p_m[2 * k]);
        t->max_xz[k] = fmax(t->max_xz[k], p_m[2 * k]);
    }
    t->stats.light_used++;
    return 1;
}

void track6_get(const track6 *t, double horizon_s, track6_pose *o)
{
    memset(o, 0, sizeof *o);
    o->off_q = t->have_world ? quat_normalize(quat_mul(t->q, quat_conj(t->q_fusion))) : quat_identity();
    o->world_gen = t->world_gen;
    if (!t->have_world)
        return;
    double h = isfinite(horizon_s) ? fmin(fmax(horizon_s, 0), 1) : 0, tau = PREDICT_ACC_TAU_S;
    double ga = tau * (h - tau * (1 - exp(-h / tau))), s_max = 0;
    o->have_world = 1;
    memcpy(o->min_xz, t->min_xz, sizeof o->min_xz);
    memcpy(o->max_xz, t->max_xz, sizeof o->max_xz);
    o->tracked = (double)(t->ticks - t->light_ticks) / TICKS_PER_S <= t->cfg.lost_s;
    for (int k = 0; k < 3; k++) {
        const double(*P)[3] = t->P[k];
        double v = t->x[k][1], shrink = v * v / (v * v + P[1][1] + 1e-12);
        o->position_m[k] = t->x[k][0] + t->blend[k] + shrink * v * h + t->acc_lin[k] * ga;
        o->velocity_m_s[k] = v;
        double s2 = P[0][0] + 2 * h * P[0][1] + h * h * P[1][1] + t->cfg.acc_noise * h * h * h / 3;
        s_max = fmax(s_max, s2);
    }
    o->position_sigma_m = sqrt(fmax(s_max, 0));
}

int track6_rebase(track6 *t, quat r, const double tr[3])
{
    if (!t->have_world || !quat_is_finite(r) || !quat_vec3_is_finite(tr))
        return 0;
    double p[3] = {t->x[0][0], t->x[1][0], t->x[2][0]}, v[3] = {t->x[0][1], t->x[1][1], t->x[2][1]};
    double b[3] = {t->x[0][2], t->x[1][2], t->x[2][2]};
    quat_rotate(r, p, p);
    quat_rotate(r, v, v);
    quat_rotate(r, b, b);
    quat_rotate(r, t->blend, t->blend);
    quat_rotate(r, t->acc_lin, t->acc_lin);
    quat_rotate(r, t->gravity_world, t->gravity_world);
    quat_rotate(r, t->light_prev, t->light_prev);
    for (int k = 0; k < 3; k++) {
        t->light_prev[k] += tr[k];
        t->x[k][0] = p[k] + tr[k];
        t->x[k][1] = v[k];
        t->x[k][2] = b[k];
    }
    t->q = quat_normalize(quat_mul(r, t->q));
    for (unsigned i = 0; i < TRACK6_RING; i++)
        t->ring_q[i] = quat_normalize(quat_mul(r, t->ring_q[i]));
    t->world_gen++;
    return 1;
}
