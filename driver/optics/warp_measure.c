#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "optics/warp_internal.h"

uint8_t *warp_mask_build(const lens_eye_model *m, const hidden_area *ha)
{
    int w = (int)m->panel_px[0], h = (int)m->panel_px[1];
    uint8_t *mask = calloc((size_t)w * h, 1);
    if (!mask)
        return NULL;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double u = (x + 0.5) / w, v = (y + 0.5) / h;
            uint8_t bits = 0;
            for (int c = 0; c < 3; c++) {
                double uv[2];
                if (!lens_forward(m, c, u, v, uv) || uv[0] < 0 || uv[0] > 1 || uv[1] < 0 ||
                    uv[1] > 1)
                    continue;
                bits |= WARP_MASK_IN_RT(c);
                if (hidden_area_polygon_contains(ha, uv))
                    bits |= WARP_MASK_VISIBLE(c);
            }
            mask[(size_t)y * w + x] = bits;
        }
    return mask;
}

void warp_raster(int w, int h, const double a[2], const double b[2], const double c[2], int step,
                 int strict, warp_pixel_fn fn, void *ctx)
{
    double ax = a[0] * w, ay = a[1] * h, bx = b[0] * w, by = b[1] * h, cx = c[0] * w, cy = c[1] * h;
    double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    if (fabs(area) < 1e-12)
        return;
    int x0 = (int)floor(fmin(ax, fmin(bx, cx)) - 0.5), x1 = (int)ceil(fmax(ax, fmax(bx, cx)) - 0.5);
    int y0 = (int)floor(fmin(ay, fmin(by, cy)) - 0.5), y1 = (int)ceil(fmax(ay, fmax(by, cy)) - 0.5);
    if (x0 < 0) x0 = 0;
    if (y0 < 0) y0 = 0;
    if (x1 > w - 1) x1 = w - 1;
    if (y1 > h - 1) y1 = h - 1;
    if (step > 1) {
        x0 = (x0 + step - 1) / step * step;
        y0 = (y0 + step - 1) / step * step;
    }
    const double eps = strict ? 1e-4 : -1e-9;
    for (int y = y0; y <= y1; y += step)
        for (int x = x0; x <= x1; x += step) {
            double px = x + 0.5, py = y + 0.5, l[3];
            l[0] = ((bx - px) * (cy - py) - (by - py) * (cx - px)) / area;
            l[1] = ((cx - px) * (ay - py) - (cy - py) * (ax - px)) / area;
            l[2] = 1.0 - l[0] - l[1];
            if (l[0] >= eps && l[1] >= eps && l[2] >= eps)
                fn(ctx, x, y, l);
        }
}

/* Error histogram: 1/1024 px bins up to 64 px, beyond that the last bin
 * (p50/p99 only; the max is kept exactly). */
#define HIST_BINS 65536
#define HIST_SCALE 1024.0

typedef struct measure_ctx {
    const lens_eye_model *m;
    const warp_grid *g;
    const uint8_t *mask;
    uint8_t *covered;
    const uint32_t *tri;
    uint32_t *hist[4];
    double max[4];
    uint64_t n[4];
} measure_ctx;

static void measure_pixel(void *vctx, int x, int y, const double l[3])
{
    measure_ctx *mc = vctx;
    const warp_grid *g = mc->g;
    size_t at = (size_t)y * g->w + x;
    if (mc->covered)
        mc->covered[at] = 1;
    uint8_t bits = mc->mask[at];
    if (!(bits & WARP_MASK_ANY_VISIBLE))
        return;
    double u = (x + 0.5) / g->w, v = (y + 0.5) / g->h;
    for (int c = 0; c < 3; c++) {
        if (!(bits & WARP_MASK_VISIBLE(c)))
            continue;
        double ex[2], j[2][2];
        lens_forward_jacobian(mc->m, c, u, v, ex, j);
        double e[2] = {-ex[0], -ex[1]};
        for (int k = 0; k < 3; k++) {
            e[0] += l[k] * g->uv[mc->tri[k]][c][0];
            e[1] += l[k] * g->uv[mc->tri[k]][c][1];
        }
        double det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        double du = (j[1][1] * e[0] - j[0][1] * e[1]) / det;
        double dv = (-j[1][0] * e[0] + j[0][0] * e[1]) / det;
        double px = hypot(du * g->w, dv * g->h);
        size_t bin = (size_t)(px * HIST_SCALE);
        if (bin >= HIST_BINS)
            bin = HIST_BINS - 1;
        int sets[2] = {c, 3}; /* this channel, and the three pooled */
        for (int k = 0; k < 2; k++) {
            int s = sets[k];
            mc->hist[s][bin]++;
            mc->n[s]++;
            if (px > mc->max[s])
                mc->max[s] = px;
        }
    }
}

static double hist_quantile(const uint32_t *hist, uint64_t n, double q)
{
    if (n == 0)
        return 0.0;
    uint64_t want = (uint64_t)ceil(q * (double)n), acc = 0;
    for (size_t i = 0; i < HIST_BINS; i++) {
        acc += hist[i];
        if (acc >= want && acc > 0)
            return (i + 0.5) / HIST_SCALE;
    }
    return (HIST_BINS - 0.5) / HIST_SCALE;
}

void warp_measure(const lens_eye_model *m, const warp_grid *g, const uint8_t *mask, int step,
                  warp_stats *st, uint8_t *covered)
{
    measure_ctx mc = {.m = m, .g = g, .mask = mask, .covered = covered};
    uint32_t *hist = calloc((size_t)4 * HIST_BINS, sizeof *hist);
    if (!hist) {
        for (int c = 0; c < 3; c++)
            st->channel[c].max_px = INFINITY;
        st->all.max_px = INFINITY;
        return;
    }
    for (int s = 0; s < 4; s++)
        mc.hist[s] = hist + (size_t)s * HIST_BINS;
    uint32_t n = g->n;
    for (uint32_t j = 0; j < n; j++)
        for (uint32_t i = 0; i < n; i++) {
            if (!g->kept[j * n + i])
                continue;
            for (int t = 0; t < 2; t++) {
                uint32_t tri[3];
                warp_cell_tri(n, i, j, t, tri);
                mc.tri = tri;
                warp_raster(g->w, g->h, g->pos[tri[0]], g->pos[tri[1]], g->pos[tri[2]], step, 0,
                            measure_pixel, &mc);
            }
        }
    for (int s = 0; s < 4; s++) {
        warp_error *e = s < 3 ? &st->channel[s] : &st->all;
        e->max_px = mc.max[s];
        e->p50_px = hist_quantile(mc.hist[s], mc.n[s], 0.5);
        e->p99_px = hist_quantile(mc.hist[s], mc.n[s], 0.99);
        e->samples = mc.n[s];
    }
    free(hist);
}
