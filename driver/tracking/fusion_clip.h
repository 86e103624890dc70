/*
 * fusion_clip: what a clipped reading did not report, estimated once the
 * clip is over.
 *
 * A reading at full scale says only that the true value was at least that.
 * Leaving such samples out of an average keeps a biased subset (the peaks of
 * one sign go, their opposites stay), and taking them at the clip level
 * still drops the part beyond it. Both tilt a gravity reference: on a fast
 * translation whose accelerometer clips at 4 g for 20-100 ms at a time, the
 * tilt error reached 28 deg with the clip level and 49 deg with the samples
 * left out. Once the clip has ended, the slopes measured on both sides of
 * it bound the curve between them: the cubic (Hermite) through the last
 * reading before the clip and the first after it, with the slope of the
 * last interval before and the first interval after, gives each clipped
 * sample's excess e(t) = h(t) - clip level. The caller then adds the
 * excesses it left out, each along the direction its sample had, to
 * whatever it averaged.
 *
 * Kept as moments: for clipped samples at times t_k (seconds since the last
 * reading before the clip) and directions u_k (any frame the caller
 * averages in), M_j = sum_k t_k^j u_k, j = 0..3. h is a cubic in t, so sum_k
 * e(t_k) u_k = sum_j c_j M_j: exact, O(1) memory, nothing stored per sample.
 * The sum is dropped when the curve's excess has the wrong sign (it would
 * take the reading below the clip) and its mean is bounded: by the clip
 * level for the accelerometer (a reading beyond twice the range is no
 * curve through these edges), by twice the level for the gyro (BROAD's
 * fast rotation trials turn at up to 2.7 times the gyro's range, 1350
 * deg/s against 500, and their clips' mean excess reaches the level).
 *
 * The gyro (fusion_clip_gyro, for the ESKF): a clipped rate is at least
 * the full scale, by an amount no sensor measured. While the clip lasts, the
 * rate integrated is the level plus the rate model's own extrapolation of
 * the slope it entered with, a0 tau (1 - exp(-t / tau)) (never below the
 * level: a slope pointing inwards counts as none). Once the clip is over,
 * the curve through its edges bounds what was missing: the same cubic as
 * above, from the rate and slope before the clip to the first reading after
 * it and that reading's slope, gives each clipped sample's excess, summed
 * along the axis's direction in the world frame at that sample (u = R(q)
 * e_i dt). What the extrapolation put in is taken out again, and the
 * difference is a world-frame rotation the caller applies on the left,
 * q = exp(c) q, once, one sample after the clip's end (the exit slope needs
 * two readings). On a 700 deg/s yank read by a 500 deg/s gyro the cubic
 * restores 18.5 of the 19.5 deg the clip hid, and the extrapolation keeps the
 * error during the clip below 4 deg; on BROAD's fast trial the six fills
 * (0.6-3.7 deg) agree with the optical truth's missing rotation to 0.0-0.5
 * deg (0.36 RMS), where the truth's own noise over such a window is 0.36
 * deg. The slopes: the filter's alpha before the clip, and after it one
 * interval's difference taken where it holds, at the interval's middle
 * with the mean of its two readings (the cubic then ends half an interval
 * after the first reading): 0.36 deg RMS against BROAD's truth, at its
 * noise floor; ending at the first reading with that slope (steeper than
 * there, past a peak) overfilled every clip, 0.46; one-interval slopes on
 * both sides 0.51, second-order differences 0.61-0.65 (noisier). The
 * accelerometer keeps its exit at the first reading: the middle gave a
 * larger tilt error on BROAD's fast trial. A fill
 * that is rejected (the curve's excess with the wrong sign, or no reading
 * before the clip) falls back to holding the level, and the caller is told
 * the clip's duration so that it can say how unsure the tilt is.
 *
 * Units: whatever the reading is in (m/s^2 for the accelerometer, rad/s for
 * the gyro); seconds; rotations in rad.
 * Cost: a copy of the reading per sample while nothing clips (the
 * accelerometer; the gyro needs none: the caller hands over its own rate
 * and slope when a clip starts); the moments (~20 flops) and, for the gyro,
 * one rotation and one exp() only on clipped samples. Thread rules: a plain value, one
 * thread at a time.
 */
#ifndef HMD_TRACKING_FUSION_CLIP_H
#define HMD_TRACKING_FUSION_CLIP_H

#include "tracking/quat.h"

typedef struct fusion_clip {
    double x1, x2;     /* the last two unclipped readings (x1 newest) */
    double dt1;        /* the interval between them; 0: no slope yet */
    int seen;          /* an unclipped reading has been seen */
    int valid;         /* the open clip has a reading before it */
    int phase;         /* 0 idle, 1 clipped, 2 clip over, waiting for the exit slope */
    double t;          /* since the last reading before the clip */
    double y0, m0;     /* that reading and the slope into it */
    double level;      /* the clipped reading */
    double y1, t_end;  /* the first reading after the clip and its time */
    double n, s1, s2, s3; /* sum_k t_k^j, j = 0..3 */
    double mom[4][3];  /* sum_k t_k^j u_k */
    int mid_exit;      /* the exit slope at its interval's middle (fusion_clip.c) */
    double excess_max; /* the largest mean excess accepted, in levels; 0: 1 */
} fusion_clip;

void fusion_clip_init(fusion_clip *c);

/* One sample of one axis: its reading x, the interval dt (> 0) since the
 * previous sample, whether it is clipped, and (read only when clipped) the
 * direction u its value would be averaged along. Returns 1 when a clip has
 * just been closed and writes sum_k e(t_k) u_k to out (the zero vector when
 * the curve is rejected); 0 otherwise. */
int fusion_clip_step(fusion_clip *c, double x, double dt, int clipped, const double u[3],
                     double out[3]);

/* The usual sample: nothing clipped now and no clip open. */
static inline int fusion_clip_idle(const fusion_clip *c) { return c->phase == 0; }
static inline void fusion_clip_track(fusion_clip *c, double x, double dt)
{
    c->x2 = c->x1;
    c->x1 = x;
    c->dt1 = dt;
    c->seen = 1;
}

/* The gyro's fills accept a mean excess up to twice the level (a peak of
 * about three to four times the range); the accelerometer's, the level. */
#define FUSION_CLIP_GYRO_EXCESS_MAX 2.0

/* The three gyro axes' clips. */
typedef struct fusion_clip_gyro {
    fusion_clip ax[3];
    double done[3][3]; /* per axis: the extrapolation's rotation beyond the level so far (world) */
    double a0[3];      /* per axis: the slope the clip entered with, rad/s^2; 0: held */
    double tin[3];     /* per axis: time into its clip, s */
    unsigned open;     /* axes whose clip is open or waits for its exit slope */
    double fill2_rad2; /* the last step's accepted fills: sum of the squares of their
                          parts about the horizontal axes (world x, z: the tilt), rad^2 */
} fusion_clip_gyro;

void fusion_clip_gyro_init(fusion_clip_gyro *g);

/* One sample while an axis clips or a clip waits to close (call it when
 * `clipped` or g->open is non-zero). reading: the calibrated rates;
 * clipped: the axes at full scale now; q: the orientation before this
 * sample (headset -> world); y0, m0: the rate (reading units) and its slope
 * as of the previous sample, read on an axis whose clip starts now (not
 * finite: unknown, the level is held and the fill rejected); tau: the
 * extrapolation's time constant (s, > 0); dt > 0.
 * Writes rate[i] for each clipped axis (the rate to integrate, reading
 * units; other entries untouched) and corr (the world-frame rotation, rad,
 * to apply on the left now; zero when no clip closed). Returns the axes whose
 * clip closed now; *unsure_s accumulates the duration of each closed clip
 * whose fill was rejected (held), 0 otherwise. */
unsigned fusion_clip_gyro_step(fusion_clip_gyro *g, const double reading[3], unsigned clipped,
                               quat q, const double y0[3], const double m0[3], double tau,
                               double dt, double rate[3], double corr[3], double *unsure_s);

#endif
