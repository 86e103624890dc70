/*
 * compositor_mesh: the lens forward map on the CPU, and the compositor's own
 * REFERENCE warp and hidden-area mesh builders.
 *
 * TEMPORARY: compositor_ref_warp_mesh_build and compositor_ref_hidden_mesh_build
 * exist only until driver/optics provides the warp mesh (three UV sets) and
 * the hidden-area mesh; the lead swaps them. They are deliberately plain: a
 * regular grid through the PROTOCOL.md 4 forward map, and a ring outside a
 * traced boundary. compositor_warp_mesh_error works on any triangle mesh, so
 * it measures the optics module's mesh as well.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "compositor.h"
#include "vive/vive_config.h"

void compositor_lens_from_vive(const struct vive_eye *eye, double aspect_x_over_y,
                               compositor_lens *out)
{
    memset(out, 0, sizeof *out);
    for (int ch = 0; ch < 3; ch++) {
        const vive_lens_channel *src = &eye->channel[ch];
        out->channel[ch].center[0] = (float)src->center[0];
        out->channel[ch].center[1] = (float)src->center[1];
        for (int k = 0; k < 4; k++) out->channel[ch].k[k] = (float)src->coeffs[k];
        if (src->type == VIVE_DISTORT_DPOLY3) out->channel[ch].k[3] = 0.0f;
    }
    out->grow_for_undistort = (float)eye->grow_for_undistort;
    out->r2_cutoff = (float)eye->undistort_r2_cutoff;
    out->aspect = (float)(aspect_x_over_y > 0 ? aspect_x_over_y : 1.0);
}

/* In double: the reference the float mesh and shaders are measured against. */
static void forward_d(const compositor_lens *lens, int ch, double px, double py, double uv[2],
                      int *inside)
{
    const compositor_lens_channel *c = &lens->channel[ch];
    double tx = px - c->center[0], ty = py - c->center[1];
    double r2 = tx * tx + ty * ty;
    if (inside) *inside = r2 <= lens->r2_cutoff;
    const double k[4] = {c->k[0], c->k[1], c->k[2], c->k[3]};
    double d;
    if (r2 <= lens->r2_cutoff) {
        d = 1.0 / (1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[2]))) + k[3];
    } else {
        /* Past the cutoff: d continued along its tangent in r^2 (C1), so the
         * mesh cells that straddle the cutoff interpolate a smooth map. */
        double rc = lens->r2_cutoff;
        double P = 1.0 + rc * (k[0] + rc * (k[1] + rc * k[2]));
        double dP = k[0] + rc * (2.0 * k[1] + 3.0 * rc * k[2]);
        d = 1.0 / P + k[3] - dP / (P * P) * (r2 - rc);
    }
    double s = 0.5 / (1.0 + lens->grow_for_undistort);
    uv[0] = 0.5 + (tx * d + c->center[0]) * s;
    uv[1] = 0.5 + (ty * d + c->center[1]) * s * lens->aspect;
}

void compositor_lens_forward(const compositor_lens *lens, int channel, const float p[2],
                             float uv[2], int *inside)
{
    double u[2];
    forward_d(lens, channel, p[0], p[1], u, inside);
    uv[0] = (float)u[0];
    uv[1] = (float)u[1];
}

int compositor_ref_warp_mesh_build(const compositor_lens *lens, uint32_t grid,
                                   compositor_owned_warp_mesh *out)
{
    memset(out, 0, sizeof *out);
    if (!lens || grid < 1 || grid > 4096) return -1;
    uint32_t n = grid + 1;
    out->vertices = malloc((size_t)n * n * sizeof *out->vertices);
    out->indices = malloc((size_t)grid * grid * 6 * sizeof *out->indices);
    if (!out->vertices || !out->indices) {
        compositor_ref_warp_mesh_free(out);
        return -1;
    }
    for (uint32_t j = 0; j < n; j++) {
        for (uint32_t i = 0; i < n; i++) {
            compositor_warp_vertex *v = &out->vertices[j * n + i];
            v->pos_ndc[0] = -1.0f + 2.0f * (float)i / (float)grid;
            v->pos_ndc[1] = -1.0f + 2.0f * (float)j / (float)grid;
            double p[2] = {v->pos_ndc[0], v->pos_ndc[1] / lens->aspect};
            float *dst[3] = {v->uv_r, v->uv_g, v->uv_b};
            for (int ch = 0; ch < 3; ch++) {
                double uv[2];
                forward_d(lens, ch, p[0], p[1], uv, NULL);
                dst[ch][0] = (float)uv[0];
                dst[ch][1] = (float)uv[1];
            }
        }
    }
    /* Cells wholly past the cutoff for every channel draw only black: left
     * out (the panel is cleared to black). The test is exact: the nearest
     * point of the cell to each channel's centre is outside the cutoff disc. */
    uint32_t *ix = out->indices;
    double rc2 = lens->r2_cutoff;
    for (uint32_t j = 0; j < grid; j++) {
        for (uint32_t i = 0; i < grid; i++) {
            double x0 = -1.0 + 2.0 * i / grid, x1 = -1.0 + 2.0 * (i + 1) / grid;
            double y0 = (-1.0 + 2.0 * j / grid) / lens->aspect;
            double y1 = (-1.0 + 2.0 * (j + 1) / grid) / lens->aspect;
            int needed = 0;
            for (int ch = 0; ch < 3 && !needed; ch++) {
                double cx = lens->channel[ch].center[0], cy = lens->channel[ch].center[1];
                double nx = cx < x0 ? x0 : cx > x1 ? x1 : cx;
                double ny = cy < y0 ? y0 : cy > y1 ? y1 : cy;
                needed = (nx - cx) * (nx - cx) + (ny - cy) * (ny - cy) <= rc2;
            }
            if (!needed) continue;
            uint32_t a = j * n + i, b = a + 1, c = a + n, d = c + 1;
            *ix++ = a; *ix++ = b; *ix++ = c;
            *ix++ = b; *ix++ = d; *ix++ = c;
        }
    }
    out->vertex_count = n * n;
    out->index_count = (uint32_t)(ix - out->indices);
    if (out->index_count == 0) {
        compositor_ref_warp_mesh_free(out);
        return -1;
    }
    return 0;
}

void compositor_ref_warp_mesh_free(compositor_owned_warp_mesh *m)
{
    free(m->vertices);
    free(m->indices);
    memset(m, 0, sizeof *m);
}

int compositor_ref_hidden_mesh_build(const compositor_lens *lens, uint32_t rays,
                                     uint32_t eye_w, uint32_t eye_h, float margin_px,
                                     compositor_owned_hidden_mesh *out)
{
    memset(out, 0, sizeof *out);
    if (!lens || rays < 8 || eye_w == 0 || eye_h == 0) return -1;
    out->pos_ndc = malloc((size_t)rays * 2 * sizeof *out->pos_ndc);
    out->indices = malloc((size_t)rays * 6 * sizeof *out->indices);
    if (!out->pos_ndc || !out->indices) {
        compositor_ref_hidden_mesh_free(out);
        return -1;
    }
    const double pi = 3.14159265358979323846;
    double ymax = 1.0 / lens->aspect, rcut = sqrt(lens->r2_cutoff);
    /* The polygon's centre: where green's lens centre lands in the texture. */
    double o[2];
    forward_d(lens, 1, lens->channel[1].center[0], lens->channel[1].center[1], o, NULL);
    double ox = o[0] * eye_w, oy = o[1] * eye_h;
    for (uint32_t i = 0; i < rays; i++) {
        double th = 2.0 * pi * i / rays, dx = cos(th), dy = sin(th);
        double best_r = 0, bx = ox, by = oy;
        for (int ch = 0; ch < 3; ch++) {
            const float *c = lens->channel[ch].center;
            /* Farthest s along dir from c inside the eye's panel rectangle and the cutoff. */
            double s = rcut;
            if (dx > 1e-9) s = fmin(s, (1.0 - c[0]) / dx);
            if (dx < -1e-9) s = fmin(s, (-1.0 - c[0]) / dx);
            if (dy > 1e-9) s = fmin(s, (ymax - c[1]) / dy);
            if (dy < -1e-9) s = fmin(s, (-ymax - c[1]) / dy);
            if (s < 0) s = 0;
            double uv[2];
            forward_d(lens, ch, c[0] + s * dx, c[1] + s * dy, uv, NULL);
            double x = uv[0] * eye_w, y = uv[1] * eye_h;
            double r = hypot(x - ox, y - oy);
            if (r > best_r) { best_r = r; bx = x; by = y; }
        }
        double ex = bx - ox, ey = by - oy, len = hypot(ex, ey);
        if (len < 1e-6) { ex = dx; ey = dy; len = 1; }
        ex /= len; ey /= len;
        double ix = bx + margin_px * ex, iy = by + margin_px * ey;
        /* Far outside: the viewport clips it. */
        double far = 4.0 * (eye_w + eye_h);
        double fx = ox + far * ex, fy = oy + far * ey;
        out->pos_ndc[2 * i][0] = (float)(2.0 * ix / eye_w - 1.0);
        out->pos_ndc[2 * i][1] = (float)(2.0 * iy / eye_h - 1.0);
        out->pos_ndc[2 * i + 1][0] = (float)(2.0 * fx / eye_w - 1.0);
        out->pos_ndc[2 * i + 1][1] = (float)(2.0 * fy / eye_h - 1.0);
    }
    uint32_t *ix = out->indices;
    for (uint32_t i = 0; i < rays; i++) {
        uint32_t in0 = 2 * i, out0 = in0 + 1, in1 = 2 * ((i + 1) % rays), out1 = in1 + 1;
        *ix++ = in0; *ix++ = out0; *ix++ = out1;
        *ix++ = in0; *ix++ = out1; *ix++ = in1;
    }
    out->vertex_count = rays * 2;
    out->index_count = rays * 6;
    return 0;
}

void compositor_ref_hidden_mesh_free(compositor_owned_hidden_mesh *m)
{
    free(m->pos_ndc);
    free(m->indices);
    memset(m, 0, sizeof *m);
}

/* Histogram for the p99: 0.0005 px bins up to 8 px, the max kept exactly. */
#define ERR_BINS 16000
#define ERR_BIN_PX 0.0005

int compositor_warp_mesh_error(const compositor_lens *lens, const compositor_warp_mesh *mesh,
                               uint32_t eye_w_px, uint32_t eye_h_px, uint32_t eye_tex_w,
                               uint32_t eye_tex_h, double *max_px, double *p99_px)
{
    *max_px = 0;
    *p99_px = 0;
    if (!mesh->vertices || mesh->index_count % 3 || eye_w_px == 0 || eye_h_px == 0) return -1;
    uint64_t *hist = calloc(ERR_BINS + 1, sizeof *hist);
    if (!hist) return -1;
    uint64_t n = 0;
    double mx = 0;
    /* Texture px per panel px scale: uv is [0,1] over eye_tex, pos over eye_px. */
    for (uint32_t t = 0; t < mesh->index_count; t += 3) {
        const compositor_warp_vertex *v[3];
        for (int k = 0; k < 3; k++) {
            uint32_t ix = mesh->indices[t + k];
            if (ix >= mesh->vertex_count) { free(hist); return -1; }
            v[k] = &mesh->vertices[ix];
        }
        /* Vertices in panel pixels of this eye. */
        double X[3], Y[3];
        for (int k = 0; k < 3; k++) {
            X[k] = (v[k]->pos_ndc[0] + 1.0) * 0.5 * eye_w_px;
            Y[k] = (v[k]->pos_ndc[1] + 1.0) * 0.5 * eye_h_px;
        }
        double area = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0]);
        if (fabs(area) < 1e-12) continue;
        int x0 = (int)floor(fmin(X[0], fmin(X[1], X[2]))), x1 = (int)ceil(fmax(X[0], fmax(X[1], X[2])));
        int y0 = (int)floor(fmin(Y[0], fmin(Y[1], Y[2]))), y1 = (int)ceil(fmax(Y[0], fmax(Y[1], Y[2])));
        if (x0 < 0) x0 = 0;
        if (y0 < 0) y0 = 0;
        if (x1 > (int)eye_w_px) x1 = (int)eye_w_px;
        if (y1 > (int)eye_h_px) y1 = (int)eye_h_px;
        for (int py = y0; py < y1; py++) {
            for (int px = x0; px < x1; px++) {
                double sx = px + 0.5, sy = py + 0.5;
                double w0 = ((X[1] - sx) * (Y[2] - sy) - (X[2] - sx) * (Y[1] - sy)) / area;
                double w1 = ((X[2] - sx) * (Y[0] - sy) - (X[0] - sx) * (Y[2] - sy)) / area;
                double w2 = 1.0 - w0 - w1;
                /* Half-open on one side so shared edges count once (roughly). */
                if (w0 < 0 || w1 < 0 || w2 < 0) continue;
                double p[2] = {2.0 * sx / eye_w_px - 1.0, (2.0 * sy / eye_h_px - 1.0) / lens->aspect};
                int all_in = 1;
                for (int ch = 0; ch < 3 && all_in; ch++) {
                    int in;
                    double uv[2];
                    forward_d(lens, ch, p[0], p[1], uv, &in);
                    all_in = in;
                }
                if (!all_in) continue;
                for (int ch = 0; ch < 3; ch++) {
                    const float *a = ch == 0 ? v[0]->uv_r : ch == 1 ? v[0]->uv_g : v[0]->uv_b;
                    const float *b = ch == 0 ? v[1]->uv_r : ch == 1 ? v[1]->uv_g : v[1]->uv_b;
                    const float *c = ch == 0 ? v[2]->uv_r : ch == 1 ? v[2]->uv_g : v[2]->uv_b;
                    double mu = w0 * a[0] + w1 * b[0] + w2 * c[0];
                    double mv = w0 * a[1] + w1 * b[1] + w2 * c[1];
                    double uv[2], ux[2], uy[2];
                    forward_d(lens, ch, p[0], p[1], uv, NULL);
                    /* Jacobian (texture px per panel px) by central differences. */
                    double h = 0.5, dpx = 2.0 * h / eye_w_px, dpy = 2.0 * h / eye_h_px / lens->aspect;
                    double a0[2], a1[2];
                    forward_d(lens, ch, p[0] - dpx, p[1], a0, NULL);
                    forward_d(lens, ch, p[0] + dpx, p[1], a1, NULL);
                    ux[0] = (a1[0] - a0[0]) * eye_tex_w / (2 * h);
                    ux[1] = (a1[1] - a0[1]) * eye_tex_h / (2 * h);
                    forward_d(lens, ch, p[0], p[1] - dpy, a0, NULL);
                    forward_d(lens, ch, p[0], p[1] + dpy, a1, NULL);
                    uy[0] = (a1[0] - a0[0]) * eye_tex_w / (2 * h);
                    uy[1] = (a1[1] - a0[1]) * eye_tex_h / (2 * h);
                    double ex = (mu - uv[0]) * eye_tex_w, ey = (mv - uv[1]) * eye_tex_h;
                    double det = ux[0] * uy[1] - uy[0] * ux[1];
                    if (fabs(det) < 1e-12) continue;
                    /* Solve J * d = e for the panel-pixel displacement d. */
                    double ddx = (ex * uy[1] - uy[0] * ey) / det;
                    double ddy = (ux[0] * ey - ex * ux[1]) / det;
                    double e = hypot(ddx, ddy);
                    if (e > mx) mx = e;
                    size_t bin = (size_t)(e / ERR_BIN_PX);
                    hist[bin < ERR_BINS ? bin : ERR_BINS]++;
                    n++;
                }
            }
        }
    }
    if (n) {
        uint64_t want = (uint64_t)ceil(0.99 * (double)n), acc = 0;
        for (size_t b = 0; b <= ERR_BINS; b++) {
            acc += hist[b];
            if (acc >= want) {
                *p99_px = b < ERR_BINS ? (b + 1) * ERR_BIN_PX : mx;
                break;
            }
        }
    }
    *max_px = mx;
    free(hist);
    return n ? 0 : -1;
}

uint8_t *compositor_valid_mask(const compositor_lens lens[2], uint32_t panel_w,
                               uint32_t panel_h, float margin_px)
{
    uint8_t *m = malloc((size_t)panel_w * panel_h);
    if (!m) return NULL;
    uint32_t ew = panel_w / 2;
    for (uint32_t y = 0; y < panel_h; y++) {
        for (uint32_t x = 0; x < panel_w; x++) {
            int eye = x >= ew;
            const compositor_lens *l = &lens[eye];
            double u = (x - eye * ew + 0.5) / ew, v = (y + 0.5) / panel_h;
            double p[2] = {2 * u - 1, (2 * v - 1) / l->aspect};
            double rm = sqrt(l->r2_cutoff) - margin_px * 2.0 / ew;
            int ok = rm > 0;
            for (int ch = 0; ch < 3 && ok; ch++) {
                double tx = p[0] - l->channel[ch].center[0], ty = p[1] - l->channel[ch].center[1];
                ok = tx * tx + ty * ty <= rm * rm;
            }
            m[(size_t)y * panel_w + x] = (uint8_t)ok;
        }
    }
    return m;
}
