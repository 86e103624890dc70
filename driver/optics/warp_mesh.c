#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "optics/warp_internal.h"

void warp_vertex_uv(const lens_eye_model *m, int channel, double u, double v, double rt_uv[2])
{
    const lens_channel_model *c = &m->ch[channel];
    double tx = (2.0 * u - 1.0) - c->center[0], ty = (2.0 * v - 1.0) / m->aspect - c->center[1];
    double r2 = tx * tx + ty * ty, jac[2][2];
    if (r2 <= m->r2_cutoff && lens_forward_jacobian(m, channel, u, v, rt_uv, jac) >= 0)
        return;
    /* Past the cutoff the polynomial may fold or blow up: continue the
     * radial profile f(s) = s d(s^2) along its tangent at the cutoff. */
    double s = sqrt(r2), sc = sqrt(m->r2_cutoff);
    double f = c->q_cutoff + c->q_slope_cutoff * (s - sc);
    double k = 0.5 / (1.0 + m->grow);
    rt_uv[0] = 0.5 + (tx / s * f + c->center[0]) * k;
    rt_uv[1] = 0.5 + (ty / s * f + c->center[1]) * k * m->aspect;
}

static void grid_free(warp_grid *g)
{
    free(g->pos);
    free(g->uv);
    free(g->kept);
    memset(g, 0, sizeof *g);
}

static void grid_set_uv(const lens_eye_model *m, warp_grid *g, uint32_t k)
{
    for (int c = 0; c < 3; c++)
        warp_vertex_uv(m, c, g->pos[k][0], g->pos[k][1], g->uv[k][c]);
}

static int grid_init(warp_grid *g, const lens_eye_model *m, uint32_t n)
{
    memset(g, 0, sizeof *g);
    size_t nv = (size_t)(n + 1) * (n + 1);
    g->n = n;
    g->w = (int)m->panel_px[0];
    g->h = (int)m->panel_px[1];
    g->pos = malloc(sizeof *g->pos * nv);
    g->uv = malloc(sizeof *g->uv * nv);
    g->kept = malloc((size_t)n * n);
    if (!g->pos || !g->uv || !g->kept) {
        grid_free(g);
        return 0;
    }
    memset(g->kept, 1, (size_t)n * n);
    for (uint32_t j = 0; j <= n; j++)
        for (uint32_t i = 0; i <= n; i++) {
            uint32_t k = j * (n + 1) + i;
            g->pos[k][0] = (double)i / n;
            g->pos[k][1] = (double)j / n;
            grid_set_uv(m, g, k);
        }
    return 1;
}

/* Steps 1 and 2: per cell, the mask bits of the pixels whose centres lie in
 * it (pixel centre in [i/n, (i+1)/n), the last cell closed). */
static void cull_cells(warp_grid *g, const uint8_t *mask, warp_stats *st)
{
    uint32_t n = g->n;
    uint8_t *bits = calloc((size_t)n * n, 1);
    uint64_t *pix = calloc((size_t)n * n, sizeof *pix);
    if (!bits || !pix) {
        free(bits);
        free(pix);
        return; /* keep everything: never wrong, only slower */
    }
    for (int y = 0; y < g->h; y++) {
        uint32_t j = (uint32_t)((y + 0.5) / g->h * n);
        if (j >= n) j = n - 1;
        for (int x = 0; x < g->w; x++) {
            uint32_t i = (uint32_t)((x + 0.5) / g->w * n);
            if (i >= n) i = n - 1;
            bits[j * n + i] |= mask[(size_t)y * g->w + x];
            pix[j * n + i]++;
        }
    }
    uint64_t out = 0, hid = 0;
    for (uint32_t k = 0; k < n * n; k++) {
        if (!(bits[k] & WARP_MASK_ANY_IN_RT)) {
            g->kept[k] = 0;
            out += pix[k];
        } else if (!(bits[k] & WARP_MASK_ANY_VISIBLE)) {
            g->kept[k] = 0;
            hid += pix[k];
        }
    }
    st->culled_outside = (double)out / st->panel_pixels;
    st->culled_hidden = (double)hid / st->panel_pixels;
    free(bits);
    free(pix);
}

static int cell_kept(const warp_grid *g, int i, int j)
{
    return i >= 0 && j >= 0 && i < (int)g->n && j < (int)g->n && g->kept[j * g->n + i];
}

/* The kept triangles that use vertex k = (vi, vj): at most 6. */
static int incident(const warp_grid *g, uint32_t vi, uint32_t vj, uint32_t tris[6][3])
{
    int nt = 0;
    uint32_t k = vj * (g->n + 1) + vi;
    for (int dj = -1; dj <= 0; dj++)
        for (int di = -1; di <= 0; di++) {
            int ci = (int)vi + di, cj = (int)vj + dj;
            if (!cell_kept(g, ci, cj))
                continue;
            for (int t = 0; t < 2; t++) {
                uint32_t tri[3];
                warp_cell_tri(g->n, (uint32_t)ci, (uint32_t)cj, t, tri);
                if (tri[0] == k || tri[1] == k || tri[2] == k)
                    memcpy(tris[nt++], tri, sizeof tri);
            }
        }
    return nt;
}

static double area_px(const warp_grid *g, const double a[2], const double b[2], const double c[2])
{
    return ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])) * g->w * g->h;
}

typedef struct lost_ctx {
    const warp_grid *g;
    const uint8_t *mask;
    uint8_t *mark;     /* pixels of the old star, by bbox-local index */
    int x0, y0, bw;
    int lost;
    int pass;          /* 0: mark the old star, 1: clear the new, 2: look */
} lost_ctx;

static void lost_pixel(void *vctx, int x, int y, const double l[3])
{
    (void)l;
    lost_ctx *lc = vctx;
    size_t at = (size_t)(y - lc->y0) * lc->bw + (x - lc->x0);
    lc->mark[at] = lc->pass == 0;
}

/* Would moving vertex k to `to` uncover a visible pixel or flip a triangle? */
static int move_ok(const warp_grid *g, const uint8_t *mask, uint32_t k, const double to[2],
                   uint32_t tris[6][3], int nt, uint8_t *scratch, size_t scratch_cap)
{
    const double *pos_of[3];
    double x0 = to[0], x1 = to[0], y0 = to[1], y1 = to[1];
    for (int t = 0; t < nt; t++) {
        for (int q = 0; q < 3; q++) {
            const double *p = g->pos[tris[t][q]];
            pos_of[q] = tris[t][q] == k ? to : p;
            x0 = fmin(x0, p[0]);
            x1 = fmax(x1, p[0]);
            y0 = fmin(y0, p[1]);
            y1 = fmax(y1, p[1]);
        }
        double before = area_px(g, g->pos[tris[t][0]], g->pos[tris[t][1]], g->pos[tris[t][2]]);
        double after = area_px(g, pos_of[0], pos_of[1], pos_of[2]);
        if (before * after <= 0 || fabs(after) < 0.05 * fabs(before))
            return 0;
    }
    lost_ctx lc = {g, mask, scratch, 0, 0, 0, 0, 0};
    lc.x0 = (int)floor(x0 * g->w) - 1;
    lc.y0 = (int)floor(y0 * g->h) - 1;
    lc.bw = (int)ceil(x1 * g->w) + 2 - lc.x0;
    int bh = (int)ceil(y1 * g->h) + 2 - lc.y0;
    if ((size_t)lc.bw * bh > scratch_cap)
        return 0;
    memset(scratch, 0, (size_t)lc.bw * bh);
    for (lc.pass = 0; lc.pass < 2; lc.pass++)
        for (int t = 0; t < nt; t++) {
            for (int q = 0; q < 3; q++)
                pos_of[q] = lc.pass == 1 && tris[t][q] == k ? to : g->pos[tris[t][q]];
            warp_raster(g->w, g->h, pos_of[0], pos_of[1], pos_of[2], 1, lc.pass == 1, lost_pixel,
                        &lc);
        }
    for (int y = 0; y < bh; y++)
        for (int x = 0; x < lc.bw; x++) {
            if (!scratch[(size_t)y * lc.bw + x])
                continue;
            int px = x + lc.x0, py = y + lc.y0;
            if (px >= 0 && py >= 0 && px < g->w && py < g->h &&
                (mask[(size_t)py * g->w + px] & WARP_MASK_ANY_VISIBLE))
                return 0;
        }
    return 1;
}

/* Step 3. Two sweeps, since a moved vertex can free its neighbours. */
static void shrink_wrap(const lens_eye_model *m, warp_grid *g, const uint8_t *mask,
                        warp_stats *st)
{
    uint32_t n = g->n;
    double cu = (m->ch[VIVE_CHANNEL_GREEN].center[0] + 1.0) * 0.5;
    double cv = (m->ch[VIVE_CHANNEL_GREEN].center[1] * m->aspect + 1.0) * 0.5;
    double cell_px = fmax(g->w, g->h) / (double)n;
    size_t cap = (size_t)(8 * cell_px + 8) * (size_t)(8 * cell_px + 8);
    uint8_t *scratch = malloc(cap);
    if (!scratch)
        return;
    uint8_t *moved = calloc((size_t)(n + 1) * (n + 1), 1);
    for (int sweep = 0; sweep < 2 && moved; sweep++)
        for (uint32_t vj = 0; vj <= n; vj++)
            for (uint32_t vi = 0; vi <= n; vi++) {
                int around = cell_kept(g, (int)vi - 1, (int)vj - 1) + cell_kept(g, (int)vi, (int)vj - 1) +
                             cell_kept(g, (int)vi - 1, (int)vj) + cell_kept(g, (int)vi, (int)vj);
                if (around == 0 || around == 4)
                    continue; /* unused, or inside: moving it uncovers nothing */
                uint32_t k = vj * (n + 1) + vi, tris[6][3];
                int nt = incident(g, vi, vj, tris);
                double *p = g->pos[k];
                double dx = cu - p[0], dy = cv - p[1];
                double dist = hypot(dx * g->w, dy * g->h);
                if (dist < 1e-9)
                    continue;
                double reach = fmin(1.0, 1.5 * cell_px / dist), lo = 0.0, hi = reach;
                double to[2] = {p[0] + dx * hi, p[1] + dy * hi};
                if (move_ok(g, mask, k, to, tris, nt, scratch, cap)) {
                    lo = hi;
                } else {
                    for (int it = 0; it < 10; it++) {
                        double mid = 0.5 * (lo + hi);
                        to[0] = p[0] + dx * mid;
                        to[1] = p[1] + dy * mid;
                        if (move_ok(g, mask, k, to, tris, nt, scratch, cap))
                            lo = mid;
                        else
                            hi = mid;
                    }
                }
                if (lo * dist < 0.25)
                    continue; /* less than a quarter pixel: not worth a new UV */
                p[0] += dx * lo;
                p[1] += dy * lo;
                grid_set_uv(m, g, k);
                if (!moved[k]) {
                    moved[k] = 1;
                    st->vertices_moved++;
                }
            }
    free(moved);
    free(scratch);
}

/* Error of the bare grid on every 4th pixel: the grid search's estimate. */
static double estimate(const lens_eye_model *m, uint32_t n, const uint8_t *mask, int *fail)
{
    warp_grid g;
    if (!grid_init(&g, m, n)) {
        *fail = 1;
        return INFINITY;
    }
    warp_stats st = {0};
    warp_measure(m, &g, mask, 4, &st, NULL);
    grid_free(&g);
    return st.all.max_px;
}

static hmd_result emit(warp_mesh *wm, const warp_grid *g)
{
    uint32_t n = g->n, nv = (n + 1) * (n + 1);
    uint32_t *remap = malloc(sizeof *remap * nv);
    if (!remap)
        return HMD_ERROR_OUT_OF_MEMORY;
    for (uint32_t k = 0; k < nv; k++)
        remap[k] = UINT32_MAX;
    uint32_t kept = 0;
    for (uint32_t c = 0; c < n * n; c++)
        kept += g->kept[c];
    wm->indices = malloc(sizeof *wm->indices * (size_t)kept * 6);
    wm->vertices = malloc(sizeof *wm->vertices * (size_t)nv);
    if (!wm->indices || !wm->vertices) {
        free(remap);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    for (uint32_t j = 0; j < n; j++)
        for (uint32_t i = 0; i < n; i++) {
            if (!g->kept[j * n + i])
                continue;
            for (int t = 0; t < 2; t++) {
                uint32_t tri[3];
                warp_cell_tri(n, i, j, t, tri);
                for (int q = 0; q < 3; q++) {
                    uint32_t k = tri[q];
                    if (remap[k] == UINT32_MAX) {
                        warp_vertex *v = &wm->vertices[wm->vertex_count];
                        v->pos[0] = (float)(2.0 * g->pos[k][0] - 1.0);
                        v->pos[1] = (float)(2.0 * g->pos[k][1] - 1.0);
                        float *dst[3] = {v->uv_r, v->uv_g, v->uv_b};
                        for (int c = 0; c < 3; c++) {
                            dst[c][0] = (float)g->uv[k][c][0];
                            dst[c][1] = (float)g->uv[k][c][1];
                        }
                        remap[k] = wm->vertex_count++;
                    }
                    wm->indices[wm->index_count++] = remap[k];
                }
            }
        }
    free(remap);
    return HMD_SUCCESS;
}

static hmd_result build_at(warp_mesh *wm, const lens_eye_model *m, const uint8_t *mask,
                           uint32_t n, const warp_params *p)
{
    warp_grid g;
    if (!grid_init(&g, m, n))
        return HMD_ERROR_OUT_OF_MEMORY;
    warp_stats *st = &wm->stats;
    uint32_t tried = st->grids_tried;
    memset(st, 0, sizeof *st);
    st->grids_tried = tried;
    st->grid = n;
    st->cells = n * n;
    st->panel_pixels = (uint64_t)g.w * g.h;
    for (size_t i = 0; i < st->panel_pixels; i++)
        st->visible_pixels += (mask[i] & WARP_MASK_ANY_VISIBLE) != 0;
    if (!p->no_cull) {
        cull_cells(&g, mask, st);
        if (!p->no_shrink_wrap)
            shrink_wrap(m, &g, mask, st);
    }
    for (uint32_t c = 0; c < n * n; c++)
        st->cells_kept += g.kept[c];
    uint8_t *covered = calloc(st->panel_pixels, 1);
    if (!covered) {
        grid_free(&g);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    warp_measure(m, &g, mask, 1, st, covered);
    uint64_t cov = 0;
    for (size_t i = 0; i < st->panel_pixels; i++)
        cov += covered[i];
    free(covered);
    st->culled_total = 1.0 - (double)cov / st->panel_pixels;
    st->culled_wrap = st->culled_total - st->culled_outside - st->culled_hidden;
    if (st->culled_wrap < 0)
        st->culled_wrap = 0;
    hmd_result r = emit(wm, &g);
    grid_free(&g);
    return r;
}

hmd_result warp_mesh_build(warp_mesh *wm, const lens_eye_model *m, const hidden_area *ha,
                           const warp_params *params, char *err, size_t err_cap)
{
    memset(wm, 0, sizeof *wm);
    warp_params p = params ? *params : (warp_params){0};
    if (p.target_px <= 0)
        p.target_px = 0.5;
    if (p.max_grid == 0 || p.max_grid > WARP_MAX_GRID)
        p.max_grid = WARP_MAX_GRID;
    if (p.grid > WARP_MAX_GRID || !(m->panel_px[0] >= 1) || !(m->panel_px[1] >= 1))
        return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap,
                         "warp mesh: grid %u (1..%d) or panel %gx%g px invalid", p.grid,
                         WARP_MAX_GRID, m->panel_px[0], m->panel_px[1]);
    uint8_t *mask = warp_mask_build(m, ha);
    if (!mask)
        return vive_fail(HMD_ERROR_OUT_OF_MEMORY, err, err_cap, "warp mesh: out of memory");
    uint32_t n = p.grid;
    int fail = 0;
    if (n == 0) {
        /* Smallest n whose estimate meets the target; the error falls
         * roughly as 1/n^2, so bisection on n is sound. */
        uint32_t lo = 1, hi = p.max_grid;
        while (hi - lo > 1 && !fail) {
            uint32_t mid = (lo + hi) / 2;
            wm->stats.grids_tried++;
            if (estimate(m, mid, mask, &fail) <= p.target_px)
                hi = mid;
            else
                lo = mid;
        }
        n = hi;
    }
    hmd_result r = fail ? HMD_ERROR_OUT_OF_MEMORY : HMD_SUCCESS;
    for (;;) {
        if (r != HMD_SUCCESS)
            break;
        r = build_at(wm, m, mask, n, &p);
        /* The estimate skips pixels: confirm on all of them, one size up
         * at a time when it missed. */
        if (r != HMD_SUCCESS || p.grid || wm->stats.all.max_px <= p.target_px ||
            n >= p.max_grid)
            break;
        warp_mesh_free(wm);
        wm->stats.grids_tried++;
        n++;
    }
    free(mask);
    if (r != HMD_SUCCESS) {
        warp_mesh_free(wm);
        return vive_fail(r, err, err_cap, "warp mesh: out of memory");
    }
    return HMD_SUCCESS;
}

void warp_mesh_free(warp_mesh *wm)
{
    free(wm->vertices);
    free(wm->indices);
    wm->vertices = NULL;
    wm->indices = NULL;
    wm->vertex_count = wm->index_count = 0;
}

hmd_result warp_mesh_get(const warp_mesh *wm, uint32_t vertex_capacity, uint32_t *vertex_count,
                         warp_vertex *vertices, uint32_t index_capacity, uint32_t *index_count,
                         uint32_t *indices)
{
    if (!wm || !vertex_count || !index_count)
        return HMD_ERROR_INVALID_ARGUMENT;
    *vertex_count = wm->vertex_count;
    *index_count = wm->index_count;
    if (vertex_capacity == 0 || index_capacity == 0)
        return HMD_SUCCESS;
    if (vertex_capacity < wm->vertex_count || index_capacity < wm->index_count)
        return HMD_ERROR_SIZE_INSUFFICIENT;
    if (!vertices || !indices)
        return HMD_ERROR_INVALID_ARGUMENT;
    memcpy(vertices, wm->vertices, sizeof *vertices * wm->vertex_count);
    memcpy(indices, wm->indices, sizeof *indices * wm->index_count);
    return HMD_SUCCESS;
}
