/* fusion_clip: see fusion_clip.h for the model. */
#include "tracking/fusion_clip.h"

#include <math.h>
#include <string.h>

void fusion_clip_init(fusion_clip *c) { memset(c, 0, sizeof *c); }

static void clip_begin(fusion_clip *c, double y0, double m0, double level, int valid)
{
    c->phase = 1;
    c->valid = valid;
    c->y0 = y0;
    c->m0 = m0;
    c->level = level;
    c->t = 0.0;
    c->n = c->s1 = c->s2 = c->s3 = 0.0;
    memset(c->mom, 0, sizeof c->mom);
}

static void clip_open(fusion_clip *c, double x)
{
    clip_begin(c, c->x1, c->dt1 > 0.0 ? (c->x1 - c->x2) / c->dt1 : 0.0, x, c->seen);
}

static void clip_add(fusion_clip *c, double dt, const double u[3])
{
    c->t += dt;
    double t = c->t, t2 = t * t, t3 = t2 * t;
    c->n += 1.0;
    c->s1 += t;
    c->s2 += t2;
    c->s3 += t3;
    for (int i = 0; i < 3; i++) {
        c->mom[0][i] += u[i];
        c->mom[1][i] += t * u[i];
        c->mom[2][i] += t2 * u[i];
        c->mom[3][i] += t3 * u[i];
    }
}

/* The Hermite cubic through (0, y0, m0) and (T, y1, m1), minus the level,
 * summed against the moments. Returns whether the curve was accepted. */
static int clip_close(fusion_clip *c, double T, double y1, double m1, double out[3])
{
    const double y0 = c->y0, m0 = c->m0;
    const double a0 = y0 - c->level;
    const double a2 = (3.0 * (y1 - y0) - T * (2.0 * m0 + m1)) / (T * T);
    const double a3 = (2.0 * (y0 - y1) + T * (m0 + m1)) / (T * T * T);
    double area = a0 * c->n + m0 * c->s1 + a2 * c->s2 + a3 * c->s3; /* sum of e(t_k) */
    int ok = c->valid && isfinite(area) && area * c->level > 0.0 &&
             fabs(area) <= (c->excess_max > 0.0 ? c->excess_max : 1.0) * fabs(c->level) * c->n;
    for (int i = 0; i < 3; i++)
        out[i] = ok ? a0 * c->mom[0][i] + m0 * c->mom[1][i] + a2 * c->mom[2][i] +
                          a3 * c->mom[3][i]
                    : 0.0;
    c->phase = 0;
    return ok;
}

/* fusion_clip_step, also saying whether a closed clip's curve was accepted. */
static int clip_step(fusion_clip *c, double x, double dt, int clipped, const double u[3],
                     double out[3], int *ok)
{
    switch (c->phase) {
    case 0:
        if (!clipped) {
            fusion_clip_track(c, x, dt);
            return 0;
        }
        clip_open(c, x);
        clip_add(c, dt, u);
        return 0;
    case 1:
        if (clipped) {
            clip_add(c, dt, u);
            return 0;
        }
        c->phase = 2;
        c->t_end = c->t + dt;
        c->y1 = x;
        c->x2 = c->x1 = x;
        c->dt1 = 0.0;
        return 0;
    default:
        if (clipped) {
            /* Clipped again after one reading: no exit slope; the curve is
             * taken symmetric about the clip (m1 = -m0), and a new clip
             * opens from that reading. */
            *ok = clip_close(c, c->t_end, c->y1, -c->m0, out);
            clip_open(c, x);
            clip_add(c, dt, u);
            return 1;
        }
        if (c->mid_exit) /* the difference's own point: the interval's middle */
            *ok = clip_close(c, c->t_end + 0.5 * dt, 0.5 * (c->y1 + x), (x - c->y1) / dt, out);
        else
            *ok = clip_close(c, c->t_end, c->y1, (x - c->y1) / dt, out);
        fusion_clip_track(c, x, dt);
        return 1;
    }
}

int fusion_clip_step(fusion_clip *c, double x, double dt, int clipped, const double u[3],
                     double out[3])
{
    int ok;
    return clip_step(c, x, dt, clipped, u, out, &ok);
}

void fusion_clip_gyro_init(fusion_clip_gyro *g) { memset(g, 0, sizeof *g); }

unsigned fusion_clip_gyro_step(fusion_clip_gyro *g, const double reading[3], unsigned clipped,
                               quat q, const double y0[3], const double m0[3], double tau,
                               double dt, double rate[3], double corr[3], double *unsure_s)
{
    unsigned closed = 0;
    corr[0] = corr[1] = corr[2] = 0.0;
    g->fill2_rad2 = 0.0;
    for (int i = 0; i < 3; i++) {
        fusion_clip *c = &g->ax[i];
        const unsigned bit = 1u << i;
        const int cl = (clipped & bit) != 0;
        if (!cl && !(g->open & bit))
            continue;
        double e[3] = {0.0, 0.0, 0.0}, u[3], out[3];
        e[i] = dt;
        quat_rotate_unit(q, e, u); /* the axis in the world frame, times dt */
        if (!(g->open & bit)) {
            /* The rate and slope before the clip are the caller's (filtered:
             * one interval's difference of readings is noisier). */
            const int known = isfinite(y0[i]) && isfinite(m0[i]);
            clip_begin(c, known ? y0[i] : reading[i], known ? m0[i] : 0.0, reading[i], known);
            clip_add(c, dt, u);
            c->seen = 1;
            c->mid_exit = 1;
            c->excess_max = FUSION_CLIP_GYRO_EXCESS_MAX;
            g->a0[i] = known && m0[i] * (reading[i] > 0.0 ? 1.0 : -1.0) > 0.0 ? m0[i] : 0.0;
            g->tin[i] = 0.0;
            g->open |= bit;
        } else {
            int ok = 1;
            if (clip_step(c, reading[i], dt, cl, u, out, &ok)) {
                /* Closed: the fill replaces what the extrapolation put in;
                 * a rejected fill (out = 0) leaves the level, held. */
                for (int j = 0; j < 3; j++)
                    corr[j] += out[j] - g->done[i][j];
                if (!ok)
                    *unsure_s += c->t_end;
                else
                    g->fill2_rad2 += out[0] * out[0] + out[2] * out[2];
                closed |= bit;
                memset(g->done[i], 0, sizeof g->done[i]);
                g->tin[i] = 0.0;
                if (c->phase == 0)
                    g->open &= ~bit;
                else
                    g->a0[i] = 0.0; /* clipped again after one reading: no slope into it */
            }
        }
        if (cl) {
            g->tin[i] += dt;
            double ex = g->a0[i] * tau * (1.0 - exp(-g->tin[i] / tau));
            rate[i] = reading[i] + ex;
            for (int j = 0; j < 3; j++)
                g->done[i][j] += ex * u[j];
        }
    }
    return closed;
}
