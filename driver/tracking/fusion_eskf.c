/* fusion_eskf: see fusion_eskf.h for the model. Written out scalar by scalar
 * because the 3x3 blocks are sparse (F has 5 non-trivial entries, H one or
 * two ones): a generic matrix routine would do four times the work. */
#include "tracking/fusion_eskf.h"

#include <math.h>

#define ESKF_Q_OMEGA 1e-2        /* (rad/s)^2 per s: rate model error */
#define ESKF_Q_BIAS 1e-6 /* (rad/s)^2 per s: lets b track the front end in ~20 ms */
#define ESKF_R_GYRO (0.005 * 0.005)
#define ESKF_R_ZARU (0.001 * 0.001)
#define ESKF_R_BIAS (0.0005 * 0.0005) /* the front end's bias estimate */
#define ESKF_Q_THETA 1e-6        /* rad^2 per s */
#define ESKF_SIGMA_ACC 0.5       /* m/s^2 */
#define ESKF_P0_OMEGA 1.0
#define ESKF_P0_ALPHA (FUSION_ESKF_ALPHA_STD * FUSION_ESKF_ALPHA_STD)
#define ESKF_P0_BIAS 1e-4        /* (0.01 rad/s)^2: residual after calibration */
#define ESKF_P0_THETA 2.5e-3     /* (0.05 rad)^2 after the gravity init */
#define ESKF_PQ_MAX 10.0
#define ESKF_OMEGA_MAX 35.0      /* rad/s, 2000 deg/s: the largest gyro range */
#define ESKF_ALPHA_MAX 5000.0
#define ESKF_BIAS_MAX 0.2

static double eskf_clamp(double v, double lim)
{
    if (!(v == v))
        return 0.0;
    return v > lim ? lim : (v < -lim ? -lim : v);
}

static void eskf_reset_axis(fusion_eskf *m, int i, double omega, double bias)
{
    m->om[i] = omega;
    m->al[i] = 0.0;
    m->b[i] = bias;
    m->p01[i] = m->p02[i] = m->p12[i] = 0.0;
    m->p00[i] = ESKF_P0_OMEGA;
    m->p11[i] = ESKF_P0_ALPHA;
    m->p22[i] = ESKF_P0_BIAS;
}

void fusion_eskf_init(fusion_eskf *m, const double bias_seed_rad_s[3])
{
    for (int i = 0; i < 3; i++) {
        double b = bias_seed_rad_s ? eskf_clamp(bias_seed_rad_s[i], ESKF_BIAS_MAX) : 0.0;
        eskf_reset_axis(m, i, 0.0, b);
        m->pq[i] = ESKF_P0_THETA;
    }
    m->started = 0;
    m->dt_cached = -1.0;
}

/* Scalar measurement z = omega + hb * b + noise r, on the axes where
 * use[i] is 1 (0: the update is computed but has no effect, which keeps the
 * loop branch-free). P -= K S K^T, fine for a scalar update with S > 0.
 * learn_b = 0: b is a "consider" state: the measurement becomes z - b =
 * omega + noise (r + P_bb) and b, P_bb stay as they are. Otherwise a yank,
 * whose rate the model cannot follow, or a slow turn taken for stillness,
 * pours its innovation into b through the omega-b correlation: with ZARU
 * learning b, the first 0.26 s of index-yank-up-down (a 1.7 deg/s drift of
 * the hand) set b to 0.025 rad/s in 12 samples. */
static inline void eskf_update(fusion_eskf *m, const double z[3], double hb, double r,
                               const double use[3], int learn_b)
{
    for (int i = 0; i < 3; i++) {
        double h = hb, zi = z[i], ri = r;
        if (!learn_b && hb != 0.0) {
            zi -= m->b[i];
            ri += m->p22[i];
            h = 0.0;
        }
        double ph0 = m->p00[i] + h * m->p02[i];
        double ph1 = m->p01[i] + h * m->p12[i];
        double ph2 = m->p02[i] + h * m->p22[i];
        double g = use[i] / (ph0 + h * ph2 + ri);
        double y = zi - (m->om[i] + h * m->b[i]);
        double k0 = ph0 * g, k1 = ph1 * g, k2 = learn_b ? ph2 * g : 0.0;
        m->om[i] += k0 * y;
        m->al[i] += k1 * y;
        m->b[i] += k2 * y;
        m->p00[i] -= k0 * ph0;
        m->p01[i] -= k0 * ph1;
        m->p02[i] -= k0 * ph2;
        m->p11[i] -= k1 * ph1;
        m->p12[i] -= k1 * ph2;
        m->p22[i] -= k2 * ph2;
    }
}

void fusion_eskf_step(fusion_eskf *m, const fusion_step *in, fusion_state *st)
{
    double dt = in->dt_s;
    if (!m->started) {
        m->started = 1;
        for (int i = 0; i < 3; i++)
            if (in->gyro_trusted & (1u << i))
                m->om[i] = in->gyro_rad_s[i] - m->b[i];
    }
    /* dt is nearly always the same 48000 ticks: reuse the discretisation. */
    if (dt != m->dt_cached) {
        double phi = exp(-dt / FUSION_ESKF_ALPHA_TAU_S);
        m->dt_cached = dt;
        m->phi = phi;
        m->gk = FUSION_ESKF_ALPHA_TAU_S * (1.0 - phi);
        m->qa = ESKF_P0_ALPHA * (1.0 - phi * phi);
    }
    const double phi = m->phi, gk = m->gk, qa = m->qa;
    const double qw = ESKF_Q_OMEGA * dt, qb = ESKF_Q_BIAS * dt;
    double omega_prev[3], use[3], zero[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < 3; i++) {
        omega_prev[i] = m->om[i];
        m->om[i] += gk * m->al[i];
        m->al[i] *= phi;
        double p11 = m->p11[i];
        m->p00[i] += 2.0 * gk * m->p01[i] + gk * gk * p11 + qw;
        m->p01[i] = phi * (m->p01[i] + gk * p11);
        m->p02[i] += gk * m->p12[i];
        m->p11[i] = phi * phi * p11 + qa;
        m->p12[i] *= phi;
        m->p22[i] += qb;
        use[i] = (in->gyro_trusted >> i) & 1u ? 1.0 : 0.0;
    }
    eskf_update(m, in->gyro_rad_s, 1.0, ESKF_R_GYRO, use, 0);
    if (in->still)
        eskf_update(m, zero, 0.0, ESKF_R_ZARU, use, 0);
    /* The front end's bias only moves while still; otherwise b already
     * equals it and the update would only shrink P_bb (which Q_b regrows):
     * skip it while moving. */
    for (int i = 0; in->still && i < 3; i++) {
        /* b measured directly: z = front-end bias, H = (0, 0, 1). */
        double inv_s = 1.0 / (m->p22[i] + ESKF_R_BIAS);
        double k0 = m->p02[i] * inv_s, k1 = m->p12[i] * inv_s, k2 = m->p22[i] * inv_s;
        double y = in->gyro_bias_rad_s[i] - m->b[i];
        double p02 = m->p02[i], p12 = m->p12[i], p22 = m->p22[i];
        m->om[i] += k0 * y;
        m->al[i] += k1 * y;
        m->b[i] += k2 * y;
        m->p00[i] -= k0 * p02;
        m->p01[i] -= k0 * p12;
        m->p02[i] -= k0 * p22;
        m->p11[i] -= k1 * p12;
        m->p12[i] -= k1 * p22;
        m->p22[i] -= k2 * p22;
    }
    for (int i = 0; i < 3; i++) {
        if (!(in->gyro_trusted & (1u << i)) && in->gyro_rad_s[i] != 0.0) {
            /* Clipped: the true rate is at least the reading, same sign. */
            double lb = in->gyro_rad_s[i] - m->b[i];
            if ((lb > 0.0 && m->om[i] < lb) || (lb < 0.0 && m->om[i] > lb))
                m->om[i] = lb;
        }
        m->om[i] = eskf_clamp(m->om[i], ESKF_OMEGA_MAX);
        m->al[i] = eskf_clamp(m->al[i], ESKF_ALPHA_MAX);
        m->b[i] = eskf_clamp(m->b[i], ESKF_BIAS_MAX);
        /* A covariance that lost finiteness or positivity (it cannot with
         * these numbers, but inputs are untrusted) restarts the axis. */
        if (!(m->p00[i] > 0.0 && m->p11[i] > 0.0 && m->p22[i] > 0.0) ||
            !isfinite(m->p00[i] + m->p01[i] + m->p02[i] + m->p11[i] + m->p12[i] + m->p22[i]))
            eskf_reset_axis(m, i, m->om[i], m->b[i]);
        st->omega_rad_s[i] = m->om[i];
        st->alpha_rad_s2[i] = m->al[i];
        st->gyro_bias_rad_s[i] = m->b[i];
    }
    double rv[3];
    for (int i = 0; i < 3; i++)
        rv[i] = 0.5 * (omega_prev[i] + m->om[i]) * dt;
    /* Unit times unit: renormalised once, after the correction. */
    quat q = quat_mul(st->q, quat_exp(rv));
    for (int i = 0; i < 3; i++) {
        m->pq[i] += ESKF_Q_THETA * dt;
        if (!(m->pq[i] < ESKF_PQ_MAX))
            m->pq[i] = ESKF_PQ_MAX;
    }
    if (in->acc_weight > 0.0) {
        double u[3];
        quat_rotate_unit(q, in->acc_m_s2, u);
        double n2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        if (n2 > 0.0) {
            double inv_n = 1.0 / sqrt(n2);
            double sa = ESKF_SIGMA_ACC / in->gravity_m_s2;
            double ra = sa * sa / in->acc_weight;
            double kx = m->pq[0] / (m->pq[0] + ra), kz = m->pq[2] / (m->pq[2] + ra);
            /* r = u x up = (-u_z, 0, u_x): the horizontal tilt error. */
            double d[3] = {-kx * u[2] * inv_n, 0.0, kz * u[0] * inv_n};
            q = quat_mul(quat_exp(d), q);
            m->pq[0] *= 1.0 - kx;
            m->pq[2] *= 1.0 - kz;
        }
    }
    st->q = quat_normalize(q);
}
