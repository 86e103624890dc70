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
 * take the reading below the clip) and its mean is bounded by the clip
 * level (a reading beyond twice the range is no curve through these edges).
 *
 * Units: whatever the reading is in (m/s^2 for the accelerometer); seconds.
 * Cost: a copy of the reading per sample while nothing clips; the moments
 * (~20 flops) only on clipped samples. Thread rules: a plain value, one
 * thread at a time.
 */
#ifndef HMD_TRACKING_FUSION_CLIP_H
#define HMD_TRACKING_FUSION_CLIP_H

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

#endif
