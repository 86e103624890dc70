/* fusion_eskf: see fusion_eskf.h for the model. Written out scalar by scalar
 * because the blocks are sparse (F has 3 non-trivial entries, H one 1): a
 * generic matrix routine would do many times the work. */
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
#define ESKF_P00_MAX 1e6 /* (rad/s)^2: an axis held for ever stops growing here */
#define ESKF_OMEGA_MAX 35.0      /* rad/s, 2000 deg/s: the largest gyro range */
#define ESKF_ALPHA_MAX 5000.0
#define ESKF_BIAS_MAX 0.2

static double eskf_clamp(double v, double lim)
{
    if (!(v == v))
        return 0.0;
    return v > lim ? lim : (v < -lim ? -lim : v);
}

/* min and limit in the forms x86 does in one instruction each (minsd,
 * maxsd); for finite inputs. */
static inline double eskf_min(double a, double b) { return a < b ? a : b; }
static inline double eskf_limit(double v, double lim)
{
    v = v < lim ? v : lim;
    return v > -lim ? v : -lim;
}

static void eskf_reset_axis(fusion_eskf *m, int i, double omega, double bias)
{
    m->om[i] = omega;
    m->al[i] = 0.0;
    m->b[i] = bias;
    m->p01[i] = 0.0;
    m->p00[i] = ESKF_P0_OMEGA;
    m->p11[i] = ESKF_P0_ALPHA;
}

void fusion_eskf_init(fusion_eskf *m, const double bias_seed_rad_s[3])
{
    for (int i = 0; i < 3; i++) {
        double b = bias_seed_rad_s ? eskf_clamp(bias_seed_rad_s[i], ESKF_BIAS_MAX) : 0.0;
        eskf_reset_axis(m, i, 0.0, b);
    }
    m->pb = ESKF_P0_BIAS;
    m->pq = ESKF_P0_THETA;
    m->started = 0;
    m->acc_lp[0] = m->acc_lp[1] = m->acc_lp[2] = 0.0;
    m->lp_n2 = m->lp_inv_n = 0.0;
    m->dtc[0].dt = m->dtc[1].dt = -1.0; /* no dt is negative: both empty */
    m->dtc_next = 0;
    m->cov_shared = 1; /* every axis starts from the same P */
}

/* The three axes' covariances are the same to the bit. */
static int eskf_cov_equal(const fusion_eskf *m)
{
    return m->p00[0] == m->p00[1] && m->p00[0] == m->p00[2] && m->p01[0] == m->p01[1] &&
           m->p01[0] == m->p01[2] && m->p11[0] == m->p11[1] && m->p11[0] == m->p11[2];
}

/* The next of the two slots (round robin) filled for dt. */
static const eskf_dt_terms *eskf_dt_terms_fill(fusion_eskf *m, double dt)
{
    eskf_dt_terms *c = &m->dtc[m->dtc_next];
    m->dtc_next ^= 1;
    double phi = exp(-dt / FUSION_ESKF_ALPHA_TAU_S);
    c->dt = dt;
    c->phi = phi;
    c->gk = FUSION_ESKF_ALPHA_TAU_S * (1.0 - phi);
    c->gk2 = 2.0 * c->gk;
    c->gkk = c->gk * c->gk;
    c->phi2 = phi * phi;
    c->qa = ESKF_P0_ALPHA * (1.0 - c->phi2);
    c->qw = ESKF_Q_OMEGA * dt;
    c->qb = ESKF_Q_BIAS * dt;
    return c;
}

void fusion_eskf_step(fusion_eskf *m, const fusion_step *in, fusion_state *st)
{
    double dt = in->dt_s;
    if (!m->started) {
        m->started = 1;
        double sa = ESKF_SIGMA_ACC / in->gravity_m_s2;
        m->sa2 = sa * sa; /* R_a at w_a = 1, rad^2 */
        for (int i = 0; i < 3; i++)
            if (in->gyro_trusted & (1u << i))
                m->om[i] = in->gyro_rad_s[i] - m->b[i];
    }
    /* dt is nearly always one of two values: a period that is not a whole
     * number of ticks alternates it by a tick (48014/48015 on
     * index-yank-up-down, 47983/47984 on the synthetic captures). Two
     * cached sets of everything that depends on dt alone (one exp()) take
     * its computation off the path from a sample to its q. */
    const eskf_dt_terms *c = dt == m->dtc[0].dt ? &m->dtc[0]
                             : dt == m->dtc[1].dt ? &m->dtc[1]
                                                  : eskf_dt_terms_fill(m, dt);
    const double phi = c->phi, gk = c->gk, gk2 = c->gk2, gkk = c->gkk;
    const double phi2 = c->phi2, qa = c->qa, qw = c->qw, qb = c->qb;
    const int still = in->still;
    /* P_bb: shared by the axes (see fusion_eskf.h), so the two gains that
     * depend on it alone are one division each, not three. */
    double pb = m->pb + qb;
    const double r_gyro = ESKF_R_GYRO + pb;
    double f_zaru = 1.0, kb = 0.0;
    if (still) {
        /* Gyro and ZARU (0 = omega + n, R_zaru) measure the same omega
         * with independent noise: one measurement of their
         * information-weighted mean, R = r1 r2 / (r1 + r2), z = z1 r2 /
         * (r1 + r2), gives the same result as two scalar updates, for the
         * work of one. */
        f_zaru = ESKF_R_ZARU / (r_gyro + ESKF_R_ZARU);
        /* Bias, H = (0, 0, 1): with no cross-covariance, a scalar filter
         * on b. The front end's bias only moves while still; otherwise b
         * already equals it and the update would only shrink P_bb (which
         * Q_b regrows): skipped while moving. */
        kb = pb / (pb + ESKF_R_BIAS);
        pb -= kb * pb;
    }
    m->pb = pb;
    const double r = r_gyro * f_zaru;
    /* The covariance and the gains. The axes' covariances differ only by
     * the gyro updates an untrusted axis misses: while every axis is
     * trusted and the three are equal (always, except in the samples after
     * a clip until the recursion has brought them together again, to the
     * bit), one computation serves all three, with the same bits as
     * three. */
    const unsigned trusted = in->gyro_trusted;
    const int shared = trusted == 7u && (m->cov_shared || eskf_cov_equal(m));
    m->cov_shared = shared; /* kept equal below while it holds */
    double k0[3], k1[3];
    for (int i = 0; i < (shared ? 1 : 3); i++) {
        /* Predict. */
        double p01 = m->p01[i], p11 = m->p11[i];
        double p00 = m->p00[i] + gk2 * p01 + gkk * p11 + qw;
        p01 = phi * (p01 + gk * p11);
        p11 = phi2 * p11 + qa;
        /* Gyro, b as a consider state: z - b = omega + n, R + P_bb. */
        double g = (double)((trusted >> i) & 1u) / (p00 + r);
        k0[i] = p00 * g;
        k1[i] = p01 * g;
        p11 -= k1[i] * p01;
        p00 -= k0[i] * p00;
        p01 -= k0[i] * p01;
        /* With the front end's inputs (finite, 0 < dt <= max_dt_s) P
         * stays finite and positive: see "Always finite" in fusion_eskf.h;
         * the bound stops an axis held for ever from growing without end. */
        m->p00[i] = eskf_min(p00, ESKF_P00_MAX);
        m->p01[i] = p01;
        m->p11[i] = p11;
    }
    if (shared)
        for (int i = 1; i < 3; i++) {
            k0[i] = k0[0];
            k1[i] = k1[0];
            m->p00[i] = m->p00[0];
            m->p01[i] = m->p01[0];
            m->p11[i] = m->p11[0];
        }
    double rv[3];
    for (int i = 0; i < 3; i++) {
        double om0 = m->om[i];
        double om = om0 + gk * m->al[i], al = m->al[i] * phi, b = m->b[i];
        double y = (in->gyro_rad_s[i] - b) * f_zaru - om;
        om += k0[i] * y;
        al += k1[i] * y;
        b += kb * (in->gyro_bias_rad_s[i] - b);
        if (!((trusted >> i) & 1u) && in->gyro_rad_s[i] != 0.0) {
            /* Clipped: the true rate is at least the reading, same sign. */
            double lb = in->gyro_rad_s[i] - b;
            if ((lb > 0.0 && om < lb) || (lb < 0.0 && om > lb))
                om = lb;
        }
        /* Branch-free limits; every input is finite (see above). */
        om = eskf_limit(om, ESKF_OMEGA_MAX);
        al = eskf_limit(al, ESKF_ALPHA_MAX);
        b = eskf_limit(b, ESKF_BIAS_MAX);
        st->omega_rad_s[i] = om;
        st->alpha_rad_s2[i] = al;
        st->gyro_bias_rad_s[i] = b;
        m->om[i] = om;
        m->al[i] = al;
        m->b[i] = b;
        rv[i] = 0.5 * (om0 + om) * dt;
    }
    st->flags |= FUSION_FLAG_ALPHA_FILTERED;
    /* Unit times unit: renormalised once, after the correction. */
    quat q = quat_mul(st->q, quat_exp(rv));
    m->pq += ESKF_Q_THETA * dt;
    if (!(m->pq < ESKF_PQ_MAX))
        m->pq = ESKF_PQ_MAX;
    /* The gravity reference (fusion.h `accel`): the specific force averaged
     * in this filter's world frame, acc_lp. u = R(q) a puts a sample there,
     * and each tilt correction rotates the average with the frame, so it
     * stays the strapdown average that the front end keeps for the other
     * methods (seen from here, not from the head) for one rotation per
     * sample and no quaternion exponential.
     * The correction uses the average, its weight and its norm as of the
     * previous sample, blended after: a 1 s average moves by ~1e-3 of
     * itself per sample, and this keeps u = R(q) a, the square root and the
     * division off the chain from one sample's q to the next's, which is
     * what bounds this step's speed (fusion_eskf.h). */
    double *lp = m->acc_lp;
    const double k = in->acc_blend_k;
    double w = k > 0.0 && in->acc_trust > 0.0 && m->lp_n2 > 0.0
                   ? fusion_gravity_weight(m->lp_n2, in->gravity_m_s2) * in->acc_trust
                   : 0.0;
    if (w > 0.0) {
        /* K = P / (P + R_a), R_a = sa2 / w_a, written without dividing by
         * w_a: K = P w_a / (P w_a + sa2); P' = (1 - K) P. One division
         * serves K / |lp| and P'. */
        double pw = m->pq * w, den = 1.0 / (pw + m->sa2);
        double kn = pw * den * m->lp_inv_n; /* K / |lp| */
        m->pq *= m->sa2 * den;
        /* r = lp x up = (-lp_z, 0, lp_x) is the horizontal tilt error;
         * q = exp(K r) q with the exponential to first order, (1, K r / 2)
         * = (1, h), and the normalisation below. K r is below 1e-3 rad once
         * converged, where that is exact to 1e-7 relative; a large start-up
         * correction comes out shorter by |K r|^2 / 12 (2 % at 0.5 rad),
         * which the next samples make up. */
        double hx = -0.5 * kn * lp[2], hz = 0.5 * kn * lp[0];
        q = (quat){q.w - hx * q.x - hz * q.z, q.x + hx * q.w - hz * q.y,
                   q.y - hx * q.z + hz * q.x, q.z + hx * q.y + hz * q.w};
        /* The average turns with the frame: lp' = R(c) lp, c = (1, h) /
         * |(1, h)|, h = (hx, 0, hz): lp + s (h x lp + h x (h x lp)),
         * s = 2 / (1 + |h|^2) to |h|^6. */
        double h2 = hx * hx + hz * hz, sc = 2.0 * (1.0 - h2 * (1.0 - h2));
        double tx = -hz * lp[1], ty = hz * lp[0] - hx * lp[2], tz = hx * lp[1];
        lp[0] += sc * (tx - hz * ty);
        lp[1] += sc * (ty + hz * tx - hx * tz);
        lp[2] += sc * (tz + hx * ty);
    }
    if (k > 0.0) {
        double u[3];
        quat_rotate_unit(q, in->acc_m_s2, u);
        for (int i = 0; i < 3; i++)
            lp[i] += k * (u[i] - lp[i]);
        /* 1 / |lp| by one Newton step from the previous sample's: relative
         * error 1.5 d^2 for a change d of |lp|, which a 1 s average keeps
         * below ~2e-3 per sample (error < 1e-5 of a gain); a larger change
         * (the start, a restart of the average) takes the square root. */
        double n2 = lp[0] * lp[0] + lp[1] * lp[1] + lp[2] * lp[2];
        double ri = m->lp_inv_n, e = n2 * ri * ri;
        m->lp_inv_n = e > 0.99 && e < 1.01 ? ri * (1.5 - 0.5 * e) : (n2 > 0.0 ? 1.0 / sqrt(n2) : 0.0);
        m->lp_n2 = n2;
    }
    st->q = quat_normalize(q);
}
