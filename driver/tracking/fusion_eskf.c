/* fusion_eskf: see fusion_eskf.h for the model. Written out scalar by scalar
 * because the blocks are sparse (F has 3 non-trivial entries, H one 1): a
 * generic matrix routine would do many times the work. */
#include "tracking/fusion_eskf.h"

#include <math.h>

#define ESKF_Q_OMEGA 1e-2        /* (rad/s)^2 per s: rate model error */
#define ESKF_Q_BIAS 1e-6 /* (rad/s)^2 per s: lets b track the front end in ~20 ms */
#define ESKF_R_ZARU (0.001 * 0.001)
#define ESKF_R_BIAS (0.0005 * 0.0005) /* the front end's bias estimate */
#define ESKF_R_GYRO (0.005 * 0.005)
#define ESKF_Q_THETA 1e-6 /* rad^2 per s, at rest */
#define ESKF_TILT_TAU_S 1.3 /* s: the tilt correction's steady time constant at rest */
#define ESKF_TILT_RATE_REF_RAD_S 0.4 /* rad/s: the rate at which Q_theta doubles */
#define ESKF_GRAVITY_TAU_S 2.5 /* s: the reference's second stage */
#define ESKF_SQRT2 1.4142135623730951
#define ESKF_CLIP_EXCESS_RAD_S 2.0 /* std of the unknown rate beyond a clip */
#define ESKF_FILL_REL 0.2 /* std of a gyro fill, relative to its size */
#define ESKF_FILL_REF_RAD (3.0 * 0.017453292519943295) /* the reference's own error in fast motion */
#define ESKF_TRUST_AGE_S 1.0       /* s: the reference's age at full trust */
#define ESKF_MOTION_BIAS_TAU_S 100.0 /* s */
#define ESKF_MOTION_BIAS_BATCH 16
/* s: the motion bias's observation, low-passed over the reference's lag
 * at rest (its second stage, then the correction's time constant) */
#define ESKF_MOTION_BIAS_H_TAU_S (ESKF_GRAVITY_TAU_S + ESKF_TILT_TAU_S)
#define ESKF_MEAN_TAU_S 0.1 /* s: the reference's first stage */
#define ESKF_REST_REF_RAD 0.005 /* 0.3 deg: the rest detector's own direction gate */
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
    m->wh2 = 0.0;
    m->started = 0;
    m->acc_lp[0] = m->acc_lp[1] = m->acc_lp[2] = 0.0;
    m->acc_lv[0] = m->acc_lv[1] = m->acc_lv[2] = 0.0;
    m->acc_m1[0] = m->acc_m1[1] = m->acc_m1[2] = 0.0;
    m->acc_young[0] = m->acc_young[1] = m->acc_young[2] = 0.0;
    m->mb_sum[0] = m->mb_sum[1] = m->mb_sum[2] = 0.0;
    m->mb_count = 0;
    m->mb_h_dt = -1.0;
    m->mb_h_count = 0;
    m->acc_clip_age_s = ESKF_GRAVITY_TAU_S;
    m->ref_age_s = 0.0;
    m->was_still = 0;
    for (int i = 0; i < 3; i++)
        fusion_clip_init(&m->acc_clip[i]);
    fusion_clip_gyro_init(&m->gyro_clip);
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
    c->qth = ESKF_Q_THETA * dt;
    double wn = ESKF_SQRT2 / ESKF_GRAVITY_TAU_S;
    c->wn2dt = wn * wn * dt;
    c->dampdt = ESKF_SQRT2 * wn * dt;
    c->ra = ESKF_Q_THETA * ESKF_TILT_TAU_S * ESKF_TILT_TAU_S / dt;
    return c;
}

/* The accelerometer's clips (fusion_clip.h): each clipped sample entered
 * the reference at the clip level, along its axis's direction in this
 * frame; once a clip is over, the excess its edges imply is added to the
 * reference's input, as those samples would have added it (through
 * omega_n^2 dt into its rate; their effect on the reference itself over
 * the clip's tens of ms is left out). */
static void eskf_acc_clips(fusion_eskf *m, const fusion_step *in, quat q, double dt, double k)
{
    for (int i = 0; i < 3; i++) {
        fusion_clip *c = &m->acc_clip[i];
        int clipped = (in->acc_clipped >> i) & 1u;
        if (!clipped && fusion_clip_idle(c)) {
            fusion_clip_track(c, in->acc_m_s2[i], dt);
            continue;
        }
        double e[3] = {0.0, 0.0, 0.0}, u[3], out[3];
        e[i] = 1.0;
        quat_rotate_unit(q, e, u);
        if (fusion_clip_step(c, in->acc_m_s2[i], dt, clipped, u, out))
            for (int j = 0; j < 3; j++)
                m->acc_m1[j] += k * out[j];
    }
}

/* The gyro's clips (fusion_clip.h): the rate of each clipped axis (reading
 * units, into rate), and once a clip is over the world-frame rotation its
 * fill implies (corr). The rate and slope before a clip are this filter's
 * own omega + b and alpha, as of the previous sample; unknown (NAN: no
 * fill) while omega's variance is above (0.1 rad/s)^2, i.e. when the axis
 * has not been measured yet (the start, an axis clipped from its first
 * sample). */
static unsigned eskf_gyro_clips(fusion_eskf *m, const fusion_step *in, quat q, double rate[3],
                                double corr[3], double *unsure_s)
{
    double y0[3], m0[3];
    unsigned clipped = 0;
    for (int i = 0; i < 3; i++) {
        y0[i] = m->p00[i] < 0.01 ? m->om[i] + m->b[i] : NAN;
        m0[i] = m->al[i];
        if (!((in->gyro_trusted >> i) & 1u) && in->gyro_rad_s[i] != 0.0)
            clipped |= 1u << i;
    }
    return fusion_clip_gyro_step(&m->gyro_clip, in->gyro_rad_s, clipped, q, y0, m0,
                                 FUSION_ESKF_ALPHA_TAU_S, in->dt_s, rate, corr, unsure_s);
}

/* v' = R(c) v for the correction c = (1, h) / |(1, h)|, h = (hx, 0, hz):
 * v + s (h x v + h x (h x v)), s = 2 / (1 + |h|^2) to |h|^6. */
static inline void eskf_turn(double v[3], double hx, double hz)
{
    double h2 = hx * hx + hz * hz, sc = 2.0 * (1.0 - h2 * (1.0 - h2));
    double tx = -hz * v[1], ty = hz * v[0] - hx * v[2], tz = hx * v[1];
    v[0] += sc * (tx - hz * ty);
    v[1] += sc * (ty + hz * tx - hx * tz);
    v[2] += sc * (tz + hx * ty);
}

/* A gyro fill's own uncertainty fv (rad^2): the tilt's variance grows by
 * it, and where it is above the reference's own error in fast motion, the
 * reference's content (averaged in the frame before the fill) is worth
 * less: its age is cut to GRAVITY_TAU (R / sigma)^2, so that the samples
 * after the fill, in the frame it made, outweigh it (fusion_eskf.h). */
static void eskf_fill_unsure(fusion_eskf *m, double fv)
{
    const double r2 = ESKF_FILL_REF_RAD * ESKF_FILL_REF_RAD;
    m->pq += fv;
    if (!(fv > r2))
        return;
    double age = ESKF_GRAVITY_TAU_S * r2 / fv;
    if (m->ref_age_s <= age)
        return;
    if (m->ref_age_s >= ESKF_GRAVITY_TAU_S) /* the second stage: its value seeds the mean */
        for (int i = 0; i < 3; i++)
            m->acc_young[i] = m->acc_lp[i];
    m->ref_age_s = age;
}

/* The reference as a rest began (restarted then, below), kept for the
 * rest's end: a rest too short to age the new one beyond the old (a few
 * tenths of a second before motion) would hand the motion after it to a
 * mean weighted towards the newest sample, which takes it for gravity
 * (BROAD 32: 5 deg within 2 s of such a rest's end). Where the old one
 * is older and points within ESKF_REST_REF_RAD of the new one (the rest
 * found no turned frame), it is taken back. */
static void eskf_ref_keep(fusion_eskf *m)
{
    for (int i = 0; i < 3; i++) {
        m->kept_lp[i] = m->acc_lp[i];
        m->kept_lv[i] = m->acc_lv[i];
        m->kept_young[i] = m->acc_young[i];
    }
    m->kept_age_s = m->ref_age_s;
}

static void eskf_ref_back(fusion_eskf *m)
{
    const double *a = m->kept_lp, *b = m->acc_lp;
    double c0 = a[1] * b[2] - a[2] * b[1], c1 = a[2] * b[0] - a[0] * b[2], c2 = a[0] * b[1] - a[1] * b[0];
    double na = a[0] * a[0] + a[1] * a[1] + a[2] * a[2], nb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    if (!(m->kept_age_s > m->ref_age_s) || !(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] > 0.0) ||
        !(c0 * c0 + c1 * c1 + c2 * c2 < ESKF_REST_REF_RAD * ESKF_REST_REF_RAD * na * nb))
        return;
    for (int i = 0; i < 3; i++) {
        m->acc_lp[i] = m->kept_lp[i];
        m->acc_lv[i] = m->kept_lv[i];
        m->acc_young[i] = m->kept_young[i];
    }
    m->ref_age_s = m->kept_age_s;
}

/* The motion bias's observation: a headset-frame bias b drifts the tilt
 * at R(q) b, and the reference answers with that drift averaged over its
 * lag; so the corrections are turned into the headset frame through the
 * rows of R(q) low-passed over that lag, not through this sample's R(q).
 * While the head turns within the lag the two differ, and in a turn
 * back and forth the averaged rows shrink, as what the corrections say
 * about b does. Blended every ESKF_MOTION_BIAS_BATCH samples, from the
 * first sample's rows. */
static void eskf_motion_bias_h(fusion_eskf *m, quat q, double dt)
{
    if (m->mb_h_dt >= 0.0) {
        m->mb_h_dt += dt;
        if (++m->mb_h_count < ESKF_MOTION_BIAS_BATCH)
            return;
    }
    double rx[3], rz[3];
    quat_row(q, 0, rx);
    quat_row(q, 2, rz);
    double k = m->mb_h_dt < 0.0 ? 1.0 : eskf_min(m->mb_h_dt * (1.0 / ESKF_MOTION_BIAS_H_TAU_S), 1.0);
    for (int i = 0; i < 3; i++) {
        m->mb_h[0][i] += k * (rx[i] - m->mb_h[0][i]);
        m->mb_h[1][i] += k * (rz[i] - m->mb_h[1][i]);
    }
    m->mb_h_dt = 0.0;
    m->mb_h_count = 0;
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
    double rv[3], w2 = 0.0, grate[3] = {0.0, 0.0, 0.0}, gcorr[3], unsure_s = 0.0;
    /* World up in the headset frame (the second row of R(q)): the rate
     * about it turns the heading only. */
    const quat q0 = st->q;
    double up[3];
    quat_row(q0, 1, up);
    double wup = 0.0;
    fusion_clip_gyro *gc = &m->gyro_clip;
    const unsigned gclosed = trusted != 7u || gc->open ? eskf_gyro_clips(m, in, st->q, grate, gcorr, &unsure_s) : 0u;
    for (int i = 0; i < 3; i++) {
        double om0 = m->om[i];
        double om = om0 + gk * m->al[i], al = m->al[i] * phi, b = m->b[i];
        double y = (in->gyro_rad_s[i] - b) * f_zaru - om;
        om += k0[i] * y;
        al += k1[i] * y;
        b += kb * (in->gyro_bias_rad_s[i] - b);
        if (!((trusted >> i) & 1u) && in->gyro_rad_s[i] != 0.0)
            om = grate[i] - b; /* clipped: the bound and the guess beyond it */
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
        rv[i] = om * dt;
        w2 += om * om;
        wup += om * up[i];
    }
    st->flags |= FUSION_FLAG_ALPHA_FILTERED;
    /* Unit times unit: renormalised once, after the correction. */
    quat q = quat_mul(st->q, quat_exp(rv));
    /* The gyro's scale and axis errors turn the tilt in proportion to the
     * rate about the horizontal axes: Q_theta grows with its square
     * (fusion_eskf.h). The previous sample's rate: one sample late, and
     * off the chain from this sample's rate to its q. */
    const double qrate = 1.0 + m->wh2 * (1.0 / (ESKF_TILT_RATE_REF_RAD_S * ESKF_TILT_RATE_REF_RAD_S));
    m->pq += c->qth * qrate;
    m->wh2 = w2 - wup * wup;
    if (gclosed) {
        /* A clip is over: its fill, and for a rejected one (held) the tilt
         * it may have turned, (sigma_x T)^2. */
        q = quat_mul(quat_exp(gcorr), q);
        m->pq += ESKF_CLIP_EXCESS_RAD_S * ESKF_CLIP_EXCESS_RAD_S * unsure_s * unsure_s;
        eskf_fill_unsure(m, ESKF_FILL_REL * ESKF_FILL_REL * gc->fill2_rad2);
    }
    if (in->still && !m->was_still) {
        /* Stillness began: the accelerometer now reads gravity alone, so
         * the reference, whose time constants exist to average out
         * linear acceleration, starts again young, from what it reads
         * now. What it held was averaged in a frame that a clip or a
         * drift may have turned; with the variance a clip left, the tilt
         * comes back within the stillness hold's time and the
         * reference's first second. */
        eskf_ref_keep(m);
        m->ref_age_s = 0.0;
    } else if (!in->still && m->was_still) {
        eskf_ref_back(m);
    }
    m->was_still = in->still;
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
    /* Trust grows with the reference's age: one sample taken mid-motion
     * is not gravity yet (in->acc_trust is 0 while a gyro axis is held). */
    double trust = m->ref_age_s < ESKF_TRUST_AGE_S ? m->ref_age_s * (1.0 / ESKF_TRUST_AGE_S) : 1.0;
    double w = k > 0.0 && in->acc_trust > 0.0 && m->lp_n2 > 0.0 && !gc->open
                   ? fusion_gravity_weight(m->lp_n2, in->gravity_m_s2) * trust
                   : 0.0;
    if (w > 0.0) {
        /* K = P / (P + R_a), R_a = ra / w_a, written without dividing by
         * w_a: K = P w_a / (P w_a + ra); P' = (1 - K) P. One division
         * serves K / |lp| and P'. */
        if (in->still) {
            /* At rest the reference is gravity alone, and its tilt from up,
             * |r| = |lp x up| / |lp|, is the tilt error itself: a variance
             * below its square is wrong (a clip's turn beyond its bound, a
             * start mid-motion), so it is raised to it and the error goes
             * at the reference's pace, not at the settled gain's. */
            double r2 = (lp[0] * lp[0] + lp[2] * lp[2]) * m->lp_inv_n * m->lp_inv_n;
            if (m->pq < r2)
                m->pq = r2;
        }
        /* Settled: Pq below twice its steady state at this rate, sqrt(Q_theta
         * S_a) = Q_theta(0) tau_c sqrt(qrate), compared squared; and no
         * accelerometer clip within the reference's time constant (its
         * excess is a guess the reference still holds). */
        const double pss = 2.0 * ESKF_Q_THETA * ESKF_TILT_TAU_S;
        const int pq_settled = trust == 1.0 && m->acc_clip_age_s >= ESKF_GRAVITY_TAU_S &&
                               m->pq * m->pq < pss * pss * qrate;
        double pw = m->pq * w, den = 1.0 / (pw + c->ra);
        double kn = pw * den * m->lp_inv_n; /* K / |lp| */
        m->pq *= c->ra * den;
        /* r = lp x up = (-lp_z, 0, lp_x) is the horizontal tilt error;
         * q = exp(K r) q with the exponential to first order, (1, K r / 2)
         * = (1, h), and the normalisation below. K r is below 1e-3 rad once
         * converged, where that is exact to 1e-7 relative; a large start-up
         * correction comes out shorter by |K r|^2 / 12 (2 % at 0.5 rad),
         * which the next samples make up. */
        double hx = -0.5 * kn * lp[2], hz = 0.5 * kn * lp[0];
        q = (quat){q.w - hx * q.x - hz * q.z, q.x + hx * q.w - hz * q.y,
                   q.y - hx * q.z + hz * q.x, q.z + hx * q.y + hz * q.w};
        /* The reference turns with the frame: v' = R(c) v for each of
         * its vectors, c = (1, h) / |(1, h)|. */
        if (pq_settled && in->learn_bias) {
            /* Settled, the tilt corrections are, on average, the drift
             * that the bias error makes: b -= H^T theta_c / tau_b (the
             * heading part is unobservable and gets nothing). Not while
             * P is above its steady state (the start, after a clip): the
             * corrections then remove a tilt error, not a drift. */
            /* Summed in the world frame and turned into the headset's
             * every ESKF_MOTION_BIAS_BATCH corrections: b moves by 1e-5
             * of its error per sample, so one turn per batch does what
             * one per sample would, for a 16th of the work. */
            m->mb_sum[0] += 2.0 * hx;
            m->mb_sum[2] += 2.0 * hz;
            if (++m->mb_count == ESKF_MOTION_BIAS_BATCH) {
                /* Into the headset frame through the low-passed rows of
                 * R(q): the corrections answer the reference, which holds
                 * the drift R b averaged over its lag. */
                double tb[3];
                for (int i = 0; i < 3; i++)
                    tb[i] = m->mb_sum[0] * m->mb_h[0][i] + m->mb_sum[2] * m->mb_h[1][i];
                for (int i = 0; i < 3; i++)
                    m->b[i] = eskf_limit(m->b[i] - tb[i] * (1.0 / ESKF_MOTION_BIAS_TAU_S),
                                         ESKF_BIAS_MAX);
                m->mb_sum[0] = m->mb_sum[2] = 0.0;
                m->mb_count = 0;
            }
        }
        eskf_turn(lp, hx, hz);
        eskf_turn(m->acc_m1, hx, hz);
        eskf_turn(m->acc_lv, hx, hz);
        if (m->ref_age_s < ESKF_GRAVITY_TAU_S)
            eskf_turn(m->acc_young, hx, hz);
    }
    if (k > 0.0) {
        double u[3], *lv = m->acc_lv, *m1 = m->acc_m1;
        quat_rotate_unit(q, in->acc_m_s2, u);
        m->ref_age_s += dt;
        if (k >= 1.0) {
            /* The first sample, or raw samples as chosen. */
            for (int i = 0; i < 3; i++) {
                lp[i] = m1[i] = m->acc_young[i] = u[i];
                lv[i] = 0.0;
            }
        } else {
            /* The first stage: a mean weighted by age (weights 1, 2, 3,
             * ...) until twice its time constant, exponential after
             * (fusion.h `accel`). */
            double km = m->ref_age_s < 2.0 * ESKF_MEAN_TAU_S ? 2.0 * dt / (m->ref_age_s + dt)
                                                            : dt * (1.0 / ESKF_MEAN_TAU_S);
            for (int i = 0; i < 3; i++)
                m1[i] += km * (u[i] - m1[i]);
            eskf_acc_clips(m, in, q, dt, km);
            if (m->ref_age_s < ESKF_GRAVITY_TAU_S) {
                /* Young: the reference is a mean weighted by age over all
                 * of its life (weights 1, 2, 3, ...), whose error from a
                 * bounded motion falls as swing / t^2 (stage 1 alone, at
                 * 0.2 s, would pass a 2 Hz shake's ripple). The second
                 * stage starts once it is as old as the second stage's
                 * time constant, at rest, from the tilt the filter holds
                 * then: world up, at the mean's length. (From the mean
                 * itself it would keep that instant's residue for seconds,
                 * 0.8 deg in a 4 Hz shake on a lever arm; started earlier,
                 * at a shorter time constant, its rate state keeps what it
                 * took from the start.) */
                double ky = 2.0 * dt / (m->ref_age_s + dt), *y = m->acc_young;
                for (int i = 0; i < 3; i++)
                    y[i] += ky * (u[i] - y[i]);
                int handover = m->ref_age_s + dt >= ESKF_GRAVITY_TAU_S;
                double n = handover ? sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]) : 0.0;
                for (int i = 0; i < 3; i++) {
                    lp[i] = handover ? (i == 1 ? n : 0.0) : y[i];
                    lv[i] = 0.0;
                }
            } else {
                for (int i = 0; i < 3; i++) {
                    lv[i] += c->wn2dt * (m1[i] - lp[i]) - c->dampdt * lv[i];
                    lp[i] += dt * lv[i];
                }
            }
        }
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
    m->acc_clip_age_s = in->acc_clipped ? 0.0 : eskf_min(m->acc_clip_age_s + dt, ESKF_GRAVITY_TAU_S);
    eskf_motion_bias_h(m, st->q, dt);
}
