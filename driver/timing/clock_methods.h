/*
 * clock_methods: the estimators behind clock.h, one file each.
 *
 * Callers use clock.h. This header exists so clock.h can embed the methods'
 * state (caller-allocated, no malloc) and so each method file sees only the
 * interface it implements.
 *
 * Coordinates: the front end (clock.c) hands a method points relative to its
 * anchor (the first sample after a (re)start):
 *   x_ns = device time since the anchor on the nominal 48 MHz clock,
 *   y_ns = (arrival - anchor arrival) - x_ns,
 * so y = c + s*x + delay, with delay >= 0 (one-sided USB latency), c the offset
 * change since the anchor and s the skew (1e-6 = 1 ppm). Every method gives a
 * line for the lower envelope: y_hat(x) = y_ref + s*(x - x_ref). Keeping the
 * reference near the data keeps doubles exact to well under a ns for days.
 *
 * Thread rules: none (plain state). Units: ns, dimensionless skew.
 */
#ifndef HMD_TIMING_CLOCK_METHODS_H
#define HMD_TIMING_CLOCK_METHODS_H

#include <stdint.h>

/* The envelope line a method currently believes in. */
typedef struct clock_line {
    double x_ref_ns, y_ref_ns;
    double skew;    /* dimensionless: host runs (1 + skew) ns per device ns */
} clock_line;

/* A running minimum over a span of device time: the lower envelope's raw material. */
typedef struct clock_bucket {
    double x_ns, y_ns;   /* the point of the minimum */
    uint32_t n;          /* samples seen in the bucket */
} clock_bucket;

/* Last sample: y_hat = y_last, no skew. */
typedef struct clock_last_state {
    double x_ns, y_ns;
    int has;
} clock_last_state;

/* Sliding-window minimum: min over CLOCK_WIN_BUCKETS sub-buckets, no skew. */
#define CLOCK_WIN_BUCKETS 8
#define CLOCK_WIN_BUCKET_NS 125000000.0 /* 8 x 125 ms = a 1 s window */
typedef struct clock_window_state {
    clock_bucket ring[CLOCK_WIN_BUCKETS];
    unsigned head, count;
    clock_bucket cur;
    double cur_start_ns;
    int started;
} clock_window_state;

/* Linear fit on the lower envelope: least squares over per-bucket minima. */
#define CLOCK_FIT_BUCKETS 32
#define CLOCK_FIT_BUCKET_NS 250000000.0 /* 32 x 250 ms = 8 s of history */
typedef struct clock_fit_state {
    clock_bucket ring[CLOCK_FIT_BUCKETS];
    unsigned head, count;
    clock_bucket cur;
    double cur_start_ns;
    int started;
    double excess_ns;    /* running mean of y - y_hat: the delay scale (sets the skew prior) */
    clock_line line;
} clock_fit_state;

/* Kalman filter on (offset, skew) fed by 100 ms bucket minima. */
#define CLOCK_KF_BUCKET_NS 100000000.0
typedef struct clock_kalman_state {
    clock_bucket cur;
    double cur_start_ns;
    int started, has_state;
    double x_ns;         /* where the state is */
    double o_ns, s;      /* envelope offset at x_ns, skew */
    double p[2][2];      /* covariance of (o, s) */
    double excess_ns;
    uint64_t rejected;   /* measurements gated out */
} clock_kalman_state;

typedef union clock_method_state {
    clock_last_state last;
    clock_window_state window;
    clock_fit_state fit;
    clock_kalman_state kalman;
} clock_method_state;

/* One estimator. update() sees every sample; line() must be cheap enough to
 * call after each update (clock.c caches its answer for queries). */
typedef struct clock_method_ops {
    const char *name;
    void (*reset)(clock_method_state *st);
    void (*update)(clock_method_state *st, double x_ns, double y_ns);
    clock_line (*line)(const clock_method_state *st);
} clock_method_ops;

extern const clock_method_ops clock_last_ops;
extern const clock_method_ops clock_window_ops;
extern const clock_method_ops clock_fit_ops;
extern const clock_method_ops clock_kalman_ops;

/* Shared by the bucketed methods: folds (x, y) into a running minimum of
 * y - skew*x. Detrending by the current skew estimate matters: at 100 ppm
 * the envelope rises 25 us across a 250 ms bucket, so a plain minimum of y
 * would pick early samples with larger delays over later, truer ones. */
static inline void clock_bucket_add(clock_bucket *b, double x_ns, double y_ns, double skew)
{
    if (b->n == 0 || y_ns - skew * x_ns < b->y_ns - skew * b->x_ns) {
        b->x_ns = x_ns;
        b->y_ns = y_ns;
    }
    b->n++;
}

#endif
