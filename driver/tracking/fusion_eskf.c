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
    m->dt_cached = -1.0;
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
    /* dt is nearly always the same ~48000 ticks, but a period that is not a
     * whole number of ticks (47983.5 on the synthetic captures) alternates
     * it by a tick: exp() would run every sample. Within 4 us of the cached
     * dt (x = (dt - dt_c) / tau <= 1e-4), exp(-x) = 1 - x + x^2/2 exact to
     * x^3/6 < 2e-13; the anchor stays the exactly computed dt_c. */
    double phi;
    double ddt = dt - m->dt_cached;
    if (ddt > -4e-6 && ddt < 4e-6) {
        double x = ddt * (1.0 / FUSION_ESKF_ALPHA_TAU_S);
        phi = m->phi_cached * (1.0 - x + 0.5 * x * x);
    } else {
        phi = exp(-dt / FUSION_ESKF_ALPHA_TAU_S);
        m->dt_cached = dt;
        m->phi_cached = phi;
    }
    const double gk = FUSION_ESKF_ALPHA_TAU_S * (1.0 - phi), gk2 = 2.0 * gk, gkk = gk * gk;
    const double phi2 = phi * phi, qa = ESKF_P0_ALPHA * (1.0 - phi2);
    const double qw = ESKF_Q_OMEGA * dt, qb = ESKF_Q_BIAS * dt;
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
    double rv[3], chk = pb, pmin = pb;
    for (int i = 0; i < 3; i++) {
        /* Predict. */
        double om0 = m->om[i];
        double om = om0 + gk * m->al[i], al = m->al[i] * phi, b = m->b[i];
        double p01 = m->p01[i], p11 = m->p11[i];
        double p00 = m->p00[i] + gk2 * p01 + gkk * p11 + qw;
        p01 = phi * (p01 + gk * p11);
        p11 = phi2 * p11 + qa;
        /* Gyro, b as a consider state: z - b = omega + n, R + P_bb. */
        double z = (in->gyro_rad_s[i] - b) * f_zaru;
        double g = (double)((in->gyro_trusted >> i) & 1u) / (p00 + r);
        double y = z - om, k0 = p00 * g, k1 = p01 * g;
        om += k0 * y;
        al += k1 * y;
        p11 -= k1 * p01;
        p00 -= k0 * p00;
        p01 -= k0 * p01;
        b += kb * (in->gyro_bias_rad_s[i] - b);
        if (!((in->gyro_trusted >> i) & 1u) && in->gyro_rad_s[i] != 0.0) {
            /* Clipped: the true rate is at least the reading, same sign. */
            double lb = in->gyro_rad_s[i] - b;
            if ((lb > 0.0 && om < lb) || (lb < 0.0 && om > lb))
                om = lb;
        }
        chk += om + al + b + p00 + p01 + p11;
        pmin = eskf_min(pmin, eskf_min(p00, p11));
        /* Branch-free limits (a NaN here becomes a limit, but the sum
         * above has caught it). */
        om = eskf_limit(om, ESKF_OMEGA_MAX);
        al = eskf_limit(al, ESKF_ALPHA_MAX);
        b = eskf_limit(b, ESKF_BIAS_MAX);
        st->omega_rad_s[i] = om;
        st->alpha_rad_s2[i] = al;
        st->gyro_bias_rad_s[i] = b;
        m->om[i] = om;
        m->al[i] = al;
        m->b[i] = b;
        m->p00[i] = p00;
        m->p01[i] = p01;
        m->p11[i] = p11;
        rv[i] = 0.5 * (om0 + om) * dt;
    }
    /* A state or covariance that lost finiteness or positivity (it cannot
     * with these numbers, but inputs are untrusted) restarts the filter:
     * one test on a sum (finite only if every term is) and a minimum
     * instead of twenty. */
    if (!isfinite(chk) || !(pmin > 0.0)) {
        m->pb = ESKF_P0_BIAS;
        for (int i = 0; i < 3; i++) {
            /* The limits above turned a NaN into a limit: restart from
             * rest and the front end's bias instead. */
            double om = isfinite(chk) ? m->om[i] : 0.0;
            double b = isfinite(chk) ? m->b[i] : eskf_clamp(in->gyro_bias_rad_s[i], ESKF_BIAS_MAX);
            eskf_reset_axis(m, i, om, b);
            st->omega_rad_s[i] = om;
            st->alpha_rad_s2[i] = 0.0;
            st->gyro_bias_rad_s[i] = b;
            rv[i] = om * dt;
        }
    }
    st->flags |= FUSION_FLAG_ALPHA_FILTERED;
    /* Unit times unit: renormalised once, after the correction. */
    quat q = quat_mul(st->q, quat_exp(rv));
    m->pq += ESKF_Q_THETA * dt;
    if (!(m->pq < ESKF_PQ_MAX))
        m->pq = ESKF_PQ_MAX;
    if (in->acc_weight > 0.0) {
        /* |u| = |a|: the norm comes from the input, so the square root and
         * the division stay off the chain from one sample's q to the
         * next's, which is what bounds the speed of this step. */
        const double *a = in->acc_m_s2;
        double n2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        if (n2 > 0.0) {
            /* K = P / (P + R_a), R_a = sa2 / w_a, written without dividing
             * by w_a: K = P w_a / (P w_a + sa2); P' = (1 - K) P. One
             * division serves K / |u| and P'. */
            double pw = m->pq * in->acc_weight, n = sqrt(n2);
            double inv = 1.0 / ((pw + m->sa2) * n);
            double kn = pw * inv; /* K / |u| */
            m->pq *= m->sa2 * n * inv;
            /* u = R(q) a, its x and z only (y is not needed): r = u x up =
             * (-u_z, 0, u_x) is the horizontal tilt error. */
            double tx = 2.0 * (q.y * a[2] - q.z * a[1]);
            double ty = 2.0 * (q.z * a[0] - q.x * a[2]);
            double tz = 2.0 * (q.x * a[1] - q.y * a[0]);
            double ux = a[0] + q.w * tx + (q.y * tz - q.z * ty);
            double uz = a[2] + q.w * tz + (q.x * ty - q.y * tx);
            /* q = exp(K r) q with the exponential to first order, (1, K r / 2),
             * and the normalisation below. K r is below 1e-3 rad once
             * converged, where that is exact to 1e-7 relative; a large
             * start-up correction comes out shorter by |K r|^2 / 12 (2 % at
             * 0.5 rad), which the next samples make up. */
            double hx = -0.5 * kn * uz, hz = 0.5 * kn * ux;
            q = (quat){q.w - hx * q.x - hz * q.z, q.x + hx * q.w - hz * q.y,
                       q.y - hx * q.z + hz * q.x, q.z + hx * q.y + hz * q.w};
        }
    }
    st->q = quat_normalize(q);
}
