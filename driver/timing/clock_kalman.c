/* KALMAN: a two-state (envelope offset, skew) Kalman filter whose
 * measurements are 100 ms bucket minima, lowered by their expected bias
 * (excess/n: the mean of the least of n exponential delays of mean excess).
 *   Process noise: offset random walk (1 us)^2/s (crystal phase noise and
 *   USB frame jitter the envelope cannot see), skew random walk
 *   (0.01 ppm)^2/s (temperature drift of the crystal).
 *   Measurement noise: (excess/n)^2 + (1 us)^2.
 *   Gate: a minimum more than 5 sigma + 20 us above the prediction is a
 *   bucket filled by a burst and is skipped (counted in `rejected`); one below
 *   is always taken, since a delay cannot be negative. */
#include <math.h>
#include <string.h>

#include "timing/clock_methods.h"

#define KF_Q_OFFSET (1e6 / 1e9)           /* ns^2 per ns: (1 us)^2 per s */
#define KF_Q_SKEW (1e-16 / 1e9)           /* per ns: (0.01 ppm)^2 per s */
#define KF_P0_SKEW (100e-6 * 100e-6)      /* 100 ppm prior */
#define KF_R_FLOOR_NS 1000.0
#define KF_GATE_SIGMA 5.0
#define KF_GATE_FLOOR_NS 20000.0
#define KF_EXCESS_GAIN (1.0 / 256.0)
#define KF_EXCESS_CAP_NS 10.0e6

static void kf_reset(clock_method_state *st) { memset(&st->kalman, 0, sizeof st->kalman); }

static void kf_measure(clock_kalman_state *k, const clock_bucket *b)
{
    double sig = k->excess_ns / b->n;
    double r = sig * sig + KF_R_FLOOR_NS * KF_R_FLOOR_NS;
    double z = b->y_ns - k->excess_ns / b->n;
    if (!k->has_state) {
        k->has_state = 1;
        k->x_ns = b->x_ns;
        k->o_ns = z;
        k->s = 0;
        k->p[0][0] = r;
        k->p[0][1] = k->p[1][0] = 0;
        k->p[1][1] = KF_P0_SKEW;
        return;
    }
    double dx = b->x_ns - k->x_ns;
    /* Predict: o += s dx; P = F P F' + Q with F = [1 dx; 0 1]. */
    double p00 = k->p[0][0] + dx * (k->p[0][1] + k->p[1][0]) + dx * dx * k->p[1][1];
    double p01 = k->p[0][1] + dx * k->p[1][1];
    double p11 = k->p[1][1];
    double adx = fabs(dx);
    p00 += KF_Q_OFFSET * adx;
    p11 += KF_Q_SKEW * adx;
    double o = k->o_ns + k->s * dx;
    k->x_ns = b->x_ns;
    k->o_ns = o;
    double v = z - o, s = p00 + r;
    if (v > KF_GATE_SIGMA * sqrt(s) + KF_GATE_FLOOR_NS) {
        k->rejected++;
        k->p[0][0] = p00;
        k->p[0][1] = k->p[1][0] = p01;
        k->p[1][1] = p11;
        return;
    }
    double k0 = p00 / s, k1 = p01 / s;
    k->o_ns = o + k0 * v;
    k->s += k1 * v;
    k->p[0][0] = (1 - k0) * p00;
    k->p[0][1] = k->p[1][0] = (1 - k0) * p01;
    k->p[1][1] = p11 - k1 * p01;
    if (!isfinite(k->o_ns) || !isfinite(k->s) || fabs(k->s) > 1e-3) {
        /* Cannot happen with finite inputs; restart rather than emit NaN. */
        k->has_state = 0;
        kf_measure(k, b);
    }
}

static clock_line kf_line_of(const clock_kalman_state *k)
{
    if (!k->has_state) return (clock_line){k->cur.x_ns, k->cur.y_ns, 0.0};
    return (clock_line){k->x_ns, k->o_ns, k->s};
}

static void kf_update(clock_method_state *st, double x_ns, double y_ns)
{
    clock_kalman_state *k = &st->kalman;
    if (!k->started) {
        k->started = 1;
        k->cur_start_ns = x_ns;
    }
    if (x_ns - k->cur_start_ns >= CLOCK_KF_BUCKET_NS) {
        if (k->cur.n) kf_measure(k, &k->cur);
        memset(&k->cur, 0, sizeof k->cur);
        k->cur_start_ns += CLOCK_KF_BUCKET_NS * floor((x_ns - k->cur_start_ns) / CLOCK_KF_BUCKET_NS);
    }
    clock_bucket_add(&k->cur, x_ns, y_ns, k->has_state ? k->s : 0.0);
    clock_line l = kf_line_of(k);
    double r = y_ns - (l.y_ref_ns + l.skew * (x_ns - l.x_ref_ns));
    if (r < 0) r = 0;
    if (r > KF_EXCESS_CAP_NS) r = KF_EXCESS_CAP_NS;
    k->excess_ns += (r - k->excess_ns) * KF_EXCESS_GAIN;
}

static clock_line kf_line(const clock_method_state *st) { return kf_line_of(&st->kalman); }

const clock_method_ops clock_kalman_ops = {"kalman", kf_reset, kf_update, kf_line};
