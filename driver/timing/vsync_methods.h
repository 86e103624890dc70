/*
 * vsync_methods: the vsync predictors behind vsync.h, one file each
 * (vsync_last.c, vsync_fit.c, vsync_pll.c). Callers use vsync.h; this header
 * lets vsync.h embed their state.
 *
 * A predictor sees (frame id, device ticks) of every vsync report that
 * arrived, ids already counted by vsync.c (gaps where reports were lost), and
 * answers the device tick of any frame id and its current period.
 * Coordinates are relative to a reference point near the data, so doubles
 * stay exact. Units: ticks (48 MHz), frames. Thread rules: none.
 */
#ifndef HMD_TIMING_VSYNC_METHODS_H
#define HMD_TIMING_VSYNC_METHODS_H

#include <stdint.h>

/* LAST: the newest vsync plus whole nominal periods. */
typedef struct vsync_last_state {
    uint64_t id, ticks;
    double period_ticks;
} vsync_last_state;

/* FIT: least squares of ticks against frame id over the last 128 vsyncs
 * (1.4 s at 90 Hz), with a weak prior on the nominal period. */
#define VSYNC_FIT_POINTS 128
typedef struct vsync_fit_state {
    uint64_t ref_id, ref_ticks;          /* coordinates origin */
    double xs[VSYNC_FIT_POINTS], ys[VSYNC_FIT_POINTS]; /* id - ref_id, ticks - ref_ticks */
    unsigned head, count, since_rebase;
    double s0, sx, sy, sxx, sxy;         /* running sums over the ring */
    double prior_period_ticks;
    double a, period_ticks;              /* ticks(id) = ref_ticks + a + period*(id - ref_id) */
} vsync_fit_state;

/* PLL: a second-order (alpha-beta) loop on phase and period. */
typedef struct vsync_pll_state {
    int has;
    uint64_t id, ticks;                  /* reference: frame id and its tick, integer part */
    double frac;                         /* fractional tick of the reference */
    double period_ticks;
    double nominal_ticks;                /* the loop never leaves +-1 % of it */
} vsync_pll_state;

typedef union vsync_method_state {
    vsync_last_state last;
    vsync_fit_state fit;
    vsync_pll_state pll;
} vsync_method_state;

typedef struct vsync_method_ops {
    const char *name;
    void (*reset)(vsync_method_state *st, double nominal_period_ticks);
    void (*update)(vsync_method_state *st, uint64_t id, uint64_t ticks);
    /* Device ticks of frame id (any id: before or after the data). */
    double (*predict_rel)(const vsync_method_state *st, uint64_t id, uint64_t *base_ticks);
    double (*period)(const vsync_method_state *st);
} vsync_method_ops;

extern const vsync_method_ops vsync_last_ops;
extern const vsync_method_ops vsync_fit_ops;
extern const vsync_method_ops vsync_pll_ops;

/* Signed difference of two frame ids as a double. */
static inline double vsync_did(uint64_t a, uint64_t b)
{
    return a >= b ? (double)(a - b) : -(double)(b - a);
}

#endif
