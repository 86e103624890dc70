/* track6_ekf: error-state EKF on sweep hits (contract in track6_ekf.h). */
#include "tracking/track6_ekf.h"

#include <math.h>
#include <string.h>

#include "hmd/hmd.h"
#include "tracking/config_default.h"

#define N TRACK6_EKF_N
#define IP 0
#define IV 3
#define ITH 6
#define IBG 9
#define IBA 12
#define TICKS_PER_S 48e6
#define MAX_DT_S 0.05
#define MAX_LAG_S 0.05
#define ACC_EMA_TAU_S 0.01
#define PREDICT_ACC_TAU_S 0.04
#define HOLD_VEL_TAU_S 1.0
#define SLOPE_TAU_S 0.005
#define CLIP_RATE_TAU_S 0.04 /* the orientation filter's rate model's (FUSION_ESKF_ALPHA_TAU_S) */
#define MAX_IN 1e4
#define P_FLOOR 1e-12
#define REJECT_RESEED 24
#define ACC_CLIP_BITS (HMD_SAMPLE_ACC_SATURATED_X | HMD_SAMPLE_ACC_SATURATED_Y | HMD_SAMPLE_ACC_SATURATED_Z)


void track6_ekf_init(track6_ekf *e, const track6_ekf_config *cfg)
{
    memset(e, 0, sizeof *e);
    track6_ekf_config c = cfg ? *cfg : (track6_ekf_config){0};
    c.acc_noise = config_default(c.acc_noise, 1e-5);
    c.clip_noise = config_default(c.clip_noise, 300);
    c.gyro_noise = config_default(c.gyro_noise, 1e-7);
    c.acc_walk = config_default(c.acc_walk, 1e-5);
    c.gyro_walk = config_default(c.gyro_walk, 1e-9);
    c.angle_sigma = config_default(c.angle_sigma, 1e-3);
    c.gate_sigma = config_default(c.gate_sigma, 4);
    c.lost_s = config_default(c.lost_s, 0.1);
    c.hold_s = config_default(c.hold_s, 5);
    c.blend_tau_s = config_default(c.blend_tau_s, 0.3);
    c.gravity_m_s2 = config_default(c.gravity_m_s2, 9.80665);
    e->cfg = c;
    e->q = quat_identity();
}

static void rot(quat q, double R[3][3])
{
    double w = q.w, x = q.x, y = q.y, z = q.z;
    R[0][0] = 1 - 2 * (y * y + z * z), R[0][1] = 2 * (x * y - w * z), R[0][2] = 2 * (x * z + w * y);
    R[1][0] = 2 * (x * y + w * z), R[1][1] = 1 - 2 * (x * x + z * z), R[1][2] = 2 * (y * z - w * x);
    R[2][0] = 2 * (x * z - w * y), R[2][1] = 2 * (y * z + w * x), R[2][2] = 1 - 2 * (x * x + y * y);
}

/* x = F x for F = I + A dt, the error state's transition, on the 15-vector
 * x[k * stride]: p += dt v; v -= dt ([f]x theta + R b_a); theta -= dt R b_g;
 * the biases stay. Every value read is the old one. */
static inline void apply_F(double *x, int stride, const double R[3][3], const double f[3], double dt)
{
    double v[3], t[3], ba[3], bg[3];
    for (int i = 0; i < 3; i++) {
        v[i] = x[(IV + i) * stride];
        t[i] = x[(ITH + i) * stride];
        ba[i] = x[(IBA + i) * stride];
        bg[i] = x[(IBG + i) * stride];
    }
    /* [f]x t = f x t */
    double fx[3] = {f[1] * t[2] - f[2] * t[1], f[2] * t[0] - f[0] * t[2], f[0] * t[1] - f[1] * t[0]};
    for (int i = 0; i < 3; i++) {
        x[(IP + i) * stride] += dt * v[i];
        x[(IV + i) * stride] = v[i] - dt * (fx[i] + R[i][0] * ba[0] + R[i][1] * ba[1] + R[i][2] * ba[2]);
        x[(ITH + i) * stride] = t[i] - dt * (R[i][0] * bg[0] + R[i][1] * bg[1] + R[i][2] * bg[2]);
    }
}

/* The diagonal floored; the leading n x n block made symmetric (the rest
 * already is: the caller says how much rounding may have touched). */
static void symmetrise(double P[N][N], int n)
{
    for (int i = 0; i < N; i++) {
        if (!(P[i][i] > P_FLOOR))
            P[i][i] = P_FLOOR;
        for (int j = i + 1; j < n; j++)
            P[i][j] = P[j][i] = 0.5 * (P[i][j] + P[j][i]);
    }
}

/* P = F P F^T + Q in place: F P (F's rows combine P's rows), then F on
 * each row of the p, v, theta block ((F P) F^T); the bias rows' first nine columns
 * are the mirror of what that wrote (the result is symmetric), the bias
 * block itself F leaves alone. */
static void propagate_P(track6_ekf *e, const double R[3][3], const double f[3], double dt, double acc_noise)
{
    /* F P on whole rows (contiguous, so they vectorise): p first (it reads
     * the old v), then v (the old theta), then theta */
    double (*P)[N] = e->P;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < N; j++)
            P[IP + i][j] += dt * P[IV + i][j];
    for (int i = 0; i < 3; i++) {
        /* (f x theta)_i = f_(i+1) theta_(i+2) - f_(i+2) theta_(i+1) */
        const int a = ITH + (i + 1) % 3, b = ITH + (i + 2) % 3;
        const double fa = dt * f[(i + 1) % 3], fb = dt * f[(i + 2) % 3];
        const double r0 = dt * R[i][0], r1 = dt * R[i][1], r2 = dt * R[i][2];
        for (int j = 0; j < N; j++)
            P[IV + i][j] -= fa * P[b][j] - fb * P[a][j] + r0 * P[IBA][j] + r1 * P[IBA + 1][j] + r2 * P[IBA + 2][j];
    }
    for (int i = 0; i < 3; i++) {
        const double r0 = dt * R[i][0], r1 = dt * R[i][1], r2 = dt * R[i][2];
        for (int j = 0; j < N; j++)
            P[ITH + i][j] -= r0 * P[IBG][j] + r1 * P[IBG + 1][j] + r2 * P[IBG + 2][j];
    }
    for (int i = 0; i < IBG; i++)
        apply_F(e->P[i], 1, R, f, dt);
    for (int i = IBG; i < N; i++)
        for (int j = 0; j < IBG; j++)
            e->P[i][j] = e->P[j][i];
    const track6_ekf_config *c = &e->cfg;
    for (int i = 0; i < 3; i++) {
        e->P[IP + i][IP + i] += acc_noise * dt * dt * dt / 3;
        e->P[IP + i][IV + i] += acc_noise * dt * dt / 2;
        e->P[IV + i][IP + i] += acc_noise * dt * dt / 2;
        e->P[IV + i][IV + i] += acc_noise * dt;
        e->P[ITH + i][ITH + i] += c->gyro_noise * dt;
        e->P[IBG + i][IBG + i] += c->gyro_walk * dt;
        e->P[IBA + i][IBA + i] += c->acc_walk * dt;
    }
    symmetrise(e->P, IBG); /* the mirror and the untouched bias block are exact */
}

/* P's orientation block widened along the unit vector u (world) so that
 * the std along u grows by ds: the clipped rate's excess is one unknown
 * for the whole clip, so its errors add up in amplitude, not in variance. */
static void widen_theta(double P[N][N], const double u[3], double ds)
{
    double s2 = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            s2 += u[i] * P[ITH + i][ITH + j] * u[j];
    double s = sqrt(fmax(s2, 0)), d = (s + ds) * (s + ds) - s * s;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            P[ITH + i][ITH + j] += d * u[i] * u[j];
}

/* e->omega from the sample: the reading less the bias; on a clipped axis
 * the reading (the full scale) plus the extrapolation of the slope it
 * entered with, a0 tau (1 - exp(-t / tau)) t into the clip, as the
 * orientation filter's clip fill does while a clip lasts (fusion_clip.h;
 * a slope pointing inwards counts as none). The slope: the readings'
 * differences through an EMA of SLOPE_TAU_S, restarted after a clip. */
static void gyro_rates(track6_ekf *e, const double g[3], uint32_t sample_flags, double dt)
{
    for (int k = 0; k < 3; k++) {
        double w = g[k];
        if (!(sample_flags & (HMD_SAMPLE_GYRO_SATURATED_X << k))) {
            if (dt > 0 && e->clip_t[k] == 0)
                e->slope[k] += e->decay_slope * ((g[k] - e->g_prev[k]) / dt - e->slope[k]);
            else
                e->slope[k] = 0;
            e->clip_t[k] = 0;
        } else if (dt > 0) {
            if (e->clip_t[k] == 0)
                e->clip_a0[k] = e->slope[k] * g[k] > 0 ? e->slope[k] : 0;
            e->clip_t[k] += dt;
            w += e->clip_a0[k] * CLIP_RATE_TAU_S * (1 - exp(-e->clip_t[k] / CLIP_RATE_TAU_S));
        }
        e->g_prev[k] = g[k];
        e->omega[k] = w - e->bg[k];
    }
}

void track6_ekf_imu(track6_ekf *e, uint64_t ticks, const double gyro_rad_s[3], const double acc_m_s2[3],
                    uint32_t sample_flags)
{
    if (!quat_vec3_is_finite(gyro_rad_s) || !quat_vec3_is_finite(acc_m_s2) ||
        fabs(gyro_rad_s[0]) + fabs(gyro_rad_s[1]) + fabs(gyro_rad_s[2]) > MAX_IN ||
        fabs(acc_m_s2[0]) + fabs(acc_m_s2[1]) + fabs(acc_m_s2[2]) > MAX_IN ||
        (e->have_imu && ticks <= e->ticks)) {
        e->stats.imu_bad++;
        return;
    }
    e->stats.imu++;
    double dt = e->have_imu ? (double)(ticks - e->ticks) / TICKS_PER_S : 0;
    if (dt > MAX_DT_S)
        dt = MAX_DT_S;
    e->have_imu = 1;
    e->ticks = ticks;
    if (dt > 0 && dt != e->decay_dt) { /* the IMU's period nearly always: the exp() saved */
        e->decay_dt = dt;
        e->decay_ema = 1 - exp(-dt / ACC_EMA_TAU_S);
        e->decay_blend = exp(-dt / e->cfg.blend_tau_s);
        e->decay_slope = 1 - exp(-dt / SLOPE_TAU_S);
    }
    gyro_rates(e, gyro_rad_s, sample_flags, dt);
    if (!e->seeded || dt <= 0)
        return;
    double R[3][3], ab[3], f[3], a[3];
    rot(e->q, R);
    for (int k = 0; k < 3; k++)
        ab[k] = acc_m_s2[k] - e->ba[k];
    for (int k = 0; k < 3; k++)
        f[k] = R[k][0] * ab[0] + R[k][1] * ab[1] + R[k][2] * ab[2];
    for (int k = 0; k < 3; k++)
        a[k] = f[k] - (k == 1 ? e->cfg.gravity_m_s2 : 0);
    if (sample_flags & ACC_CLIP_BITS)
        e->clip_ticks = ticks;
    int clipped = e->clip_ticks && ticks - e->clip_ticks < (uint64_t)(TRACK6_CLIP_HOLD_S * TICKS_PER_S);
    propagate_P(e, R, f, dt, e->cfg.acc_noise + (clipped ? e->cfg.clip_noise : 0));
    for (int i = 0; i < 3; i++)
        if (sample_flags & (HMD_SAMPLE_GYRO_SATURATED_X << i)) {
            double u[3] = {R[0][i], R[1][i], R[2][i]};
            double sig = e->cfg.clip_rate_sigma > 0 ? e->cfg.clip_rate_sigma : fabs(gyro_rad_s[i]);
            widen_theta(e->P, u, sig * dt);
        }
    double lost = (double)(ticks - e->hit_ticks) / TICKS_PER_S, decay_v = 1;
    if (lost > e->cfg.hold_s)
        decay_v = exp(-dt / HOLD_VEL_TAU_S);
    double ema = e->decay_ema, decay_b = e->decay_blend;
    for (int k = 0; k < 3; k++) {
        e->p[k] += e->v[k] * dt + 0.5 * a[k] * dt * dt;
        e->v[k] = (e->v[k] + a[k] * dt) * decay_v;
        e->acc_lin[k] += ema * (a[k] - e->acc_lin[k]);
        e->blend[k] *= decay_b;
    }
    double rv[3] = {e->omega[0] * dt, e->omega[1] * dt, e->omega[2] * dt};
    e->q = quat_normalize(quat_mul(e->q, quat_exp(rv)));
}

int track6_ekf_seed(track6_ekf *e, uint64_t ticks, const lh_pose *wh)
{
    if (!wh || !quat_vec3_is_finite(wh->p) || !quat_is_finite(wh->q) ||
        fabs(wh->p[0]) + fabs(wh->p[1]) + fabs(wh->p[2]) > MAX_IN ||
        !e->have_imu || (e->seeded && !e->want_seed)) {
        if (!wh || !quat_vec3_is_finite(wh->p) || !quat_is_finite(wh->q))
            e->stats.hits_bad++;
        return 0;
    }
    double lag = ticks < e->ticks ? fmin((double)(e->ticks - ticks) / TICKS_PER_S, MAX_LAG_S) : 0;
    double shown[3];
    for (int k = 0; k < 3; k++)
        shown[k] = e->p[k] + e->blend[k];
    /* the pose's velocity is unknown: held, the state's if re-seeding */
    for (int k = 0; k < 3; k++)
        e->p[k] = wh->p[k] + e->v[k] * lag;
    e->q = quat_normalize(wh->q);
    memset(e->P, 0, sizeof e->P);
    for (int i = 0; i < 3; i++) {
        e->P[IP + i][IP + i] = 1e-4;
        e->P[IV + i][IV + i] = 0.25;
        e->P[ITH + i][ITH + i] = 1e-3;
        e->P[IBG + i][IBG + i] = 1e-4;
        e->P[IBA + i][IBA + i] = 0.04;
        e->blend[i] = e->seeded ? shown[i] - e->p[i] : 0;
    }
    e->seeded = 1;
    e->want_seed = 0;
    e->reject_bits = 0;
    e->hit_ticks = e->ticks;
    e->world_gen++;
    e->stats.seeds++;
    return 1;
}

static double wrap(double a)
{
    while (a > M_PI)
        a -= 2 * M_PI;
    while (a < -M_PI)
        a += 2 * M_PI;
    return a;
}

int track6_ekf_hit(track6_ekf *e, const lh_hit *h, const lh_axis_cal *cal, const lh_pose *ws, const double s_head[3])
{
    e->stats.hits++;
    if (!h || !cal || !ws || !s_head || !isfinite(h->angle_rad) || fabs(h->angle_rad) > 2 * M_PI || h->axis > 1 ||
        (h->gen != LH_GEN1 && h->gen != LH_GEN2) || !quat_vec3_is_finite(s_head) || !quat_vec3_is_finite(ws->p) ||
        !quat_is_finite(ws->q) || (e->have_imu && h->ticks > e->ticks + (uint64_t)(MAX_LAG_S * TICKS_PER_S))) {
        e->stats.hits_bad++;
        return 0;
    }
    if (!e->seeded)
        return 0;
    double lag = h->ticks < e->ticks ? fmin((double)(e->ticks - h->ticks) / TICKS_PER_S, MAX_LAG_S) : 0;
    /* the headset's pose at the hit */
    double R[3][3], wv[3], rv[3];
    rot(e->q, R);
    for (int k = 0; k < 3; k++)
        wv[k] = R[k][0] * e->omega[0] + R[k][1] * e->omega[1] + R[k][2] * e->omega[2];
    lh_pose at;
    for (int k = 0; k < 3; k++) {
        at.p[k] = e->p[k] - e->v[k] * lag;
        rv[k] = -wv[k] * lag;
    }
    at.q = quat_normalize(quat_mul(quat_exp(rv), e->q));
    double jac[6];
    double pred = lh_project_sensor(h->gen, h->axis, cal, ws, &at, s_head, jac);
    if (!isfinite(pred) || !quat_vec3_is_finite(jac) || !quat_vec3_is_finite(jac + 3)) {
        e->stats.hits_bad++;
        return 0;
    }
    double H[N] = {0};
    for (int k = 0; k < 3; k++) {
        H[IP + k] = jac[k];
        H[IV + k] = -lag * jac[k];
        H[ITH + k] = jac[3 + k];
    }
    double PH[N], S = e->cfg.angle_sigma * e->cfg.angle_sigma;
    for (int i = 0; i < N; i++) {
        double s = 0;
        for (int j = 0; j < 9; j++) /* H is zero on the biases */
            s += e->P[i][j] * H[j];
        PH[i] = s;
    }
    for (int j = 0; j < 9; j++)
        S += H[j] * PH[j];
    double y = wrap(h->angle_rad - pred);
    uint64_t since = e->ticks - (e->hit_ticks < e->ticks ? e->hit_ticks : e->ticks);
    int was_lost = (double)since / TICKS_PER_S > e->cfg.lost_s;
    if (!(S > 0) || y * y > e->cfg.gate_sigma * e->cfg.gate_sigma * S) {
        e->stats.hits_rejected++;
        e->reject_bits = e->reject_bits << 1 | 1u;
        if (__builtin_popcount(e->reject_bits) >= REJECT_RESEED)
            e->want_seed = 1;
        return 0;
    }
    e->reject_bits <<= 1;
    if (was_lost)
        e->blend_until = e->ticks + (uint64_t)(e->cfg.blend_tau_s * TICKS_PER_S);
    double dx[N];
    for (int i = 0; i < N; i++)
        dx[i] = PH[i] / S * y;
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++)
            e->P[i][j] -= PH[i] * PH[j] / S;
    symmetrise(e->P, N);
    int blend = e->ticks < e->blend_until;
    for (int k = 0; k < 3; k++) {
        e->p[k] += dx[IP + k];
        if (blend)
            e->blend[k] -= dx[IP + k];
        e->v[k] += dx[IV + k];
        e->bg[k] += dx[IBG + k];
        e->ba[k] += dx[IBA + k];
    }
    e->q = quat_normalize(quat_mul(quat_exp(dx + ITH), e->q));
    if (h->ticks > e->hit_ticks)
        e->hit_ticks = h->ticks;
    e->stats.hits_used++;
    return 1;
}

void track6_ekf_get(const track6_ekf *e, double horizon_s, track6_pose *o, quat *orientation)
{
    memset(o, 0, sizeof *o);
    o->off_q = quat_identity();
    o->world_gen = e->world_gen;
    double h = isfinite(horizon_s) ? fmin(fmax(horizon_s, 0), 1) : 0, tau = PREDICT_ACC_TAU_S;
    double rv[3] = {e->omega[0] * h, e->omega[1] * h, e->omega[2] * h};
    if (orientation)
        *orientation = quat_normalize(quat_mul(e->q, quat_exp(rv)));
    if (!e->seeded)
        return;
    double ga = tau * (h - tau * (1 - exp(-h / tau))), s_max = 0;
    o->have_world = 1;
    o->tracked = e->ticks >= e->hit_ticks && (double)(e->ticks - e->hit_ticks) / TICKS_PER_S <= e->cfg.lost_s;
    for (int k = 0; k < 3; k++) {
        o->position_m[k] = e->p[k] + e->blend[k] + e->v[k] * h + e->acc_lin[k] * ga;
        o->velocity_m_s[k] = e->v[k];
        double s2 = e->P[IP + k][IP + k] + 2 * h * e->P[IP + k][IV + k] + h * h * e->P[IV + k][IV + k] +
                    e->cfg.acc_noise * h * h * h / 3;
        s_max = fmax(s_max, s2);
    }
    o->position_sigma_m = sqrt(fmax(s_max, 0));
}

int track6_ekf_rebase(track6_ekf *e, quat r, const double tr[3])
{
    if (!e->seeded || !quat_is_finite(r) || !quat_vec3_is_finite(tr))
        return 0;
    quat_rotate(r, e->p, e->p);
    for (int k = 0; k < 3; k++)
        e->p[k] += tr[k];
    quat_rotate(r, e->v, e->v);
    quat_rotate(r, e->blend, e->blend);
    quat_rotate(r, e->acc_lin, e->acc_lin);
    e->q = quat_normalize(quat_mul(r, e->q));
    e->world_gen++;
    return 1;
}
