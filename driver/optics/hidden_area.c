#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "optics/hidden_area.h"

#define TRACE_STEP_PX 8.0
#define TRACE_EPS_PX 1e-3
#define SUBDIV_SAMPLES 8

int hidden_area_rt_visible(const lens_eye_model *m, const double rt_uv[2])
{
    for (int c = 0; c < 3; c++) {
        double p[2];
        if (lens_inverse(m, c, rt_uv, p, NULL) == LENS_INVERSE_OK && p[0] >= 0.0 && p[0] <= 1.0 &&
            p[1] >= 0.0 && p[1] <= 1.0)
            return 1;
    }
    return 0;
}

/* Distance in px from the centre to the render target's edge along dir. */
static double ray_to_border(const double c[2], const double px[2], double dx, double dy)
{
    double s = INFINITY;
    /* position in px: c*px + s*(dx, dy); bounds 0..px */
    if (dx > 1e-15)
        s = fmin(s, (px[0] - c[0] * px[0]) / dx);
    else if (dx < -1e-15)
        s = fmin(s, (0.0 - c[0] * px[0]) / dx);
    if (dy > 1e-15)
        s = fmin(s, (px[1] - c[1] * px[1]) / dy);
    else if (dy < -1e-15)
        s = fmin(s, (0.0 - c[1] * px[1]) / dy);
    return s;
}

static void ray_point(const double c[2], const double px[2], double angle, double s,
                      double out[2])
{
    out[0] = c[0] + s * cos(angle) / px[0];
    out[1] = c[1] + s * sin(angle) / px[1];
}

double hidden_area_trace(const lens_eye_model *m, const double center_rt_uv[2],
                         const double rt_px[2], double angle)
{
    double smax = ray_to_border(center_rt_uv, rt_px, cos(angle), sin(angle));
    double lo = 0.0, hi = -1.0, x[2];
    /* March out until the first invisible sample; the region is star-shaped
     * about the centre, so the edge lies between it and the one before. */
    for (double s = TRACE_STEP_PX;; s += TRACE_STEP_PX) {
        double at = s < smax ? s : smax;
        ray_point(center_rt_uv, rt_px, angle, at, x);
        if (!hidden_area_rt_visible(m, x)) {
            hi = at;
            break;
        }
        lo = at;
        if (at >= smax)
            return smax;
    }
    while (hi - lo > TRACE_EPS_PX) {
        double mid = 0.5 * (lo + hi);
        ray_point(center_rt_uv, rt_px, angle, mid, x);
        if (hidden_area_rt_visible(m, x))
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

/* Point-to-segment distance, all in px. */
static double seg_dist(const double p[2], const double a[2], const double b[2])
{
    double vx = b[0] - a[0], vy = b[1] - a[1], wx = p[0] - a[0], wy = p[1] - a[1];
    double l2 = vx * vx + vy * vy, t = l2 > 0 ? (wx * vx + wy * vy) / l2 : 0.0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return hypot(wx - t * vx, wy - t * vy);
}

typedef struct build_state {
    const lens_eye_model *m;
    hidden_area *ha;
    int overflow;
} build_state;

static void point_px(const hidden_area *ha, double angle, double s, double out[2])
{
    out[0] = ha->center_rt_uv[0] * ha->rt_px[0] + s * cos(angle);
    out[1] = ha->center_rt_uv[1] * ha->rt_px[1] + s * sin(angle);
}

static void push_vertex(build_state *b, double angle, double s)
{
    hidden_area *ha = b->ha;
    if (ha->count >= HIDDEN_AREA_MAX_VERTICES) {
        b->overflow = 1;
        return;
    }
    ray_point(ha->center_rt_uv, ha->rt_px, angle, s, ha->rt_uv[ha->count]);
    ha->angle[ha->count] = angle;
    ha->count++;
}

/* Emits the vertices strictly between angles a and b (both already traced
 * at radii sa, sb): splits at the worst interior sample until every sample
 * is within tol of the chord. */
static void subdivide(build_state *b, double a, double sa, double bb, double sb, int depth)
{
    hidden_area *ha = b->ha;
    double pa[2], pb[2], worst = -1.0, worst_ang = 0.0, worst_s = 0.0;
    point_px(ha, a, sa, pa);
    point_px(ha, bb, sb, pb);
    for (int i = 1; i <= SUBDIV_SAMPLES; i++) {
        double ang = a + (bb - a) * i / (SUBDIV_SAMPLES + 1.0);
        double s = hidden_area_trace(b->m, ha->center_rt_uv, ha->rt_px, ang), q[2];
        ha->traces++;
        point_px(ha, ang, s, q);
        double d = seg_dist(q, pa, pb);
        if (d > worst) {
            worst = d;
            worst_ang = ang;
            worst_s = s;
        }
    }
    /* 5 % margin: the samples can straddle an edge's true worst point. */
    if (worst <= 0.95 * ha->tol_px || depth > 40 || b->overflow)
        return;
    subdivide(b, a, sa, worst_ang, worst_s, depth + 1);
    push_vertex(b, worst_ang, worst_s);
    subdivide(b, worst_ang, worst_s, bb, sb, depth + 1);
}

static int cmp_double(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return a < b ? -1 : a > b;
}

hmd_result hidden_area_build(hidden_area *ha, const lens_eye_model *m,
                             const hidden_area_params *params, char *err, size_t err_cap)
{
    memset(ha, 0, sizeof *ha);
    const lens_channel_model *g = &m->ch[VIVE_CHANNEL_GREEN];
    ha->center_rt_uv[0] = 0.5 + g->center[0] * 0.5 / (1.0 + m->grow);
    ha->center_rt_uv[1] = 0.5 + g->center[1] * 0.5 / (1.0 + m->grow) * m->aspect;
    ha->tol_px = params && params->tol_px > 0 ? params->tol_px : 1.0;
    if (params && params->rt_width_px && params->rt_height_px) {
        ha->rt_px[0] = params->rt_width_px;
        ha->rt_px[1] = params->rt_height_px;
    } else {
        optics_recommended_size rs;
        optics_recommended_size_get(m, 1.0, &rs);
        ha->rt_px[0] = rs.width_px;
        ha->rt_px[1] = rs.height_px;
    }
    if (!hidden_area_rt_visible(m, ha->center_rt_uv))
        return vive_fail(HMD_ERROR_INVALID_ARGUMENT, err, err_cap,
                         "hidden area: the lens centre (%g, %g) is not visible", ha->center_rt_uv[0],
                         ha->center_rt_uv[1]);
    /* Seed angles: 16 even ones and the four corner rays, sorted. */
    double seed[20];
    int n = 0;
    for (int i = 0; i < 16; i++)
        seed[n++] = -M_PI + i * (2 * M_PI / 16);
    for (int cy = 0; cy < 2; cy++)
        for (int cx = 0; cx < 2; cx++)
            seed[n++] = atan2((cy - ha->center_rt_uv[1]) * ha->rt_px[1],
                              (cx - ha->center_rt_uv[0]) * ha->rt_px[0]);
    qsort(seed, (size_t)n, sizeof seed[0], cmp_double);
    double rad[20];
    for (int i = 0; i < n; i++) {
        rad[i] = hidden_area_trace(m, ha->center_rt_uv, ha->rt_px, seed[i]);
        ha->traces++;
    }
    build_state b = {m, ha, 0};
    for (int i = 0; i < n; i++) {
        /* Skip a seed that duplicates the next one (a corner on an even angle). */
        if (i + 1 < n && seed[i + 1] - seed[i] < 1e-12)
            continue;
        push_vertex(&b, seed[i], rad[i]);
        double next = i + 1 < n ? seed[i + 1] : seed[0] + 2 * M_PI;
        double snext = i + 1 < n ? rad[i + 1] : rad[0];
        subdivide(&b, seed[i], rad[i], next, snext, 0);
    }
    if (b.overflow)
        return vive_fail(HMD_ERROR_SIZE_INSUFFICIENT, err, err_cap,
                         "hidden area: more than %d vertices for a %g px bound",
                         HIDDEN_AREA_MAX_VERTICES, ha->tol_px);
    /* Angles past pi (from the wrap-around edge) come back into [-pi, pi). */
    for (uint32_t i = 0; i < ha->count; i++)
        if (ha->angle[i] >= M_PI)
            ha->angle[i] -= 2 * M_PI;
    /* The wrap-around edge's vertices were appended last but have the
     * smallest angles: rotate them to the front to keep the order sorted. */
    uint32_t k = 0;
    while (k + 1 < ha->count && ha->angle[k + 1] > ha->angle[k])
        k++;
    if (k + 1 < ha->count) {
        uint32_t rot = k + 1, cnt = ha->count;
        double(*tmp)[2] = malloc(sizeof(double[2]) * cnt);
        double *ta = malloc(sizeof(double) * cnt);
        if (!tmp || !ta) {
            free(tmp);
            free(ta);
            return vive_fail(HMD_ERROR_OUT_OF_MEMORY, err, err_cap, "hidden area: out of memory");
        }
        for (uint32_t i = 0; i < cnt; i++) {
            uint32_t j = (i + rot) % cnt;
            tmp[i][0] = ha->rt_uv[j][0];
            tmp[i][1] = ha->rt_uv[j][1];
            ta[i] = ha->angle[j];
        }
        memcpy(ha->rt_uv, tmp, sizeof(double[2]) * cnt);
        memcpy(ha->angle, ta, sizeof(double) * cnt);
        free(tmp);
        free(ta);
    }
    /* Shoelace in px: the polygon's share of the render target. */
    double area = 0;
    for (uint32_t i = 0; i < ha->count; i++) {
        const double *p = ha->rt_uv[i], *q = ha->rt_uv[(i + 1) % ha->count];
        area += p[0] * q[1] - q[0] * p[1];
    }
    ha->fill_saved = 1.0 - fabs(area) * 0.5;
    return HMD_SUCCESS;
}

static double cross3(const double a[2], const double b[2], const double c[2])
{
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

int hidden_area_polygon_contains(const hidden_area *ha, const double rt_uv[2])
{
    uint32_t n = ha->count;
    if (n < 3)
        return 0;
    double ang = atan2((rt_uv[1] - ha->center_rt_uv[1]) * ha->rt_px[1],
                       (rt_uv[0] - ha->center_rt_uv[0]) * ha->rt_px[0]);
    /* The wedge [angle[i], angle[i+1]) holding ang; before the first or past
     * the last it is the wrap-around wedge (n-1, 0). */
    uint32_t i;
    if (ang < ha->angle[0] || ang >= ha->angle[n - 1]) {
        i = n - 1;
    } else {
        uint32_t lo = 0, hi = n - 1;
        while (hi - lo > 1) {
            uint32_t mid = (lo + hi) / 2;
            if (ha->angle[mid] <= ang)
                lo = mid;
            else
                hi = mid;
        }
        i = lo;
    }
    const double *a = ha->rt_uv[i], *b = ha->rt_uv[(i + 1) % n];
    /* Vertices are in increasing angle with v down: the centre and the
     * inside are on the same side of a->b. In UV with pixel scaling the
     * sign is the same (positive scale factors). */
    double sc = cross3(a, b, ha->center_rt_uv), sp = cross3(a, b, rt_uv);
    return sc > 0 ? sp >= -1e-15 : sp <= 1e-15;
}

/* A mesh in render-target UV before conversion. */
typedef struct mesh_uv {
    double (*v)[2];
    uint32_t nv;
    uint32_t *idx;
    uint32_t ni;
} mesh_uv;

static void mesh_free(mesh_uv *m)
{
    free(m->v);
    free(m->idx);
}

/* Signed area with y up (tangent space flips v): positive = CCW there. */
static double area_y_up(const double a[2], const double b[2], const double c[2])
{
    return -cross3(a, b, c);
}

static void push_tri(mesh_uv *mu, uint32_t a, uint32_t b, uint32_t c)
{
    double ar = area_y_up(mu->v[a], mu->v[b], mu->v[c]);
    if (fabs(ar) < 1e-14)
        return; /* a polygon vertex on the render target's edge: nothing there */
    if (ar < 0) {
        uint32_t t = b;
        b = c;
        c = t;
    }
    mu->idx[mu->ni++] = a;
    mu->idx[mu->ni++] = b;
    mu->idx[mu->ni++] = c;
}

static hmd_result mesh_build(const hidden_area *ha, hidden_area_kind kind, mesh_uv *mu)
{
    uint32_t n = ha->count;
    memset(mu, 0, sizeof *mu);
    mu->v = malloc(sizeof(double[2]) * (2 * n + 1));
    mu->idx = malloc(sizeof(uint32_t) * (6 * n + 3));
    if (!mu->v || !mu->idx) {
        mesh_free(mu);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    if (kind == HIDDEN_AREA_LINE_LOOP) {
        /* Reverse angle order = counter-clockwise with y up. */
        for (uint32_t i = 0; i < n; i++) {
            memcpy(mu->v[i], ha->rt_uv[n - 1 - i], sizeof(double[2]));
            mu->idx[i] = i;
        }
        mu->nv = mu->ni = n;
        return HMD_SUCCESS;
    }
    for (uint32_t i = 0; i < n; i++)
        memcpy(mu->v[i], ha->rt_uv[i], sizeof(double[2]));
    mu->nv = n;
    if (kind == HIDDEN_AREA_VISIBLE) {
        memcpy(mu->v[n], ha->center_rt_uv, sizeof(double[2]));
        mu->nv = n + 1;
        for (uint32_t i = 0; i < n; i++)
            push_tri(mu, n, i, (i + 1) % n);
        return HMD_SUCCESS;
    }
    /* Hidden: each wedge between consecutive rays is the quad from the
     * polygon edge out to the render target's edge (the corner rays are
     * vertices, so no wedge holds a corner). */
    uint32_t *q = malloc(sizeof(uint32_t) * n);
    if (!q) {
        mesh_free(mu);
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    for (uint32_t i = 0; i < n; i++) {
        double c = cos(ha->angle[i]), s = sin(ha->angle[i]);
        double sm = ray_to_border(ha->center_rt_uv, ha->rt_px, c, s), e[2];
        ray_point(ha->center_rt_uv, ha->rt_px, ha->angle[i], sm, e);
        double dpx = hypot((e[0] - ha->rt_uv[i][0]) * ha->rt_px[0],
                           (e[1] - ha->rt_uv[i][1]) * ha->rt_px[1]);
        if (dpx < 1e-6) {
            q[i] = i;
        } else {
            e[0] = fmin(1.0, fmax(0.0, e[0]));
            e[1] = fmin(1.0, fmax(0.0, e[1]));
            memcpy(mu->v[mu->nv], e, sizeof e);
            q[i] = mu->nv++;
        }
    }
    for (uint32_t i = 0; i < n; i++) {
        uint32_t j = (i + 1) % n, A = i, B = q[i], C = q[j], D = j;
        /* Either diagonal of a simple quad; pick one that leaves both
         * triangles the same way round as the quad. */
        double s1 = cross3(mu->v[A], mu->v[B], mu->v[C]), s2 = cross3(mu->v[A], mu->v[C], mu->v[D]);
        if ((s1 >= 0 && s2 >= 0) || (s1 <= 0 && s2 <= 0)) {
            push_tri(mu, A, B, C);
            push_tri(mu, A, C, D);
        } else {
            push_tri(mu, A, B, D);
            push_tri(mu, B, C, D);
        }
    }
    free(q);
    return HMD_SUCCESS;
}

hmd_result hidden_area_mesh_get(const hidden_area *ha, const optics_view *view,
                                hidden_area_kind kind, uint32_t vertex_capacity,
                                uint32_t *vertex_count, float (*vertices_tan)[2],
                                uint32_t index_capacity, uint32_t *index_count,
                                uint32_t *indices)
{
    if (!ha || !view || !vertex_count || !index_count || kind < HIDDEN_AREA_HIDDEN ||
        kind > HIDDEN_AREA_LINE_LOOP)
        return HMD_ERROR_INVALID_ARGUMENT;
    mesh_uv mu;
    hmd_result r = mesh_build(ha, kind, &mu);
    if (r != HMD_SUCCESS)
        return r;
    *vertex_count = mu.nv;
    *index_count = mu.ni;
    if (vertex_capacity == 0 || index_capacity == 0) {
        mesh_free(&mu);
        return HMD_SUCCESS;
    }
    if (vertex_capacity < mu.nv || index_capacity < mu.ni) {
        mesh_free(&mu);
        return HMD_ERROR_SIZE_INSUFFICIENT;
    }
    if (!vertices_tan || !indices) {
        mesh_free(&mu);
        return HMD_ERROR_INVALID_ARGUMENT;
    }
    for (uint32_t i = 0; i < mu.nv; i++) {
        double t[2];
        optics_rt_uv_to_tan(view, mu.v[i], t);
        vertices_tan[i][0] = (float)t[0];
        vertices_tan[i][1] = (float)t[1];
    }
    memcpy(indices, mu.idx, sizeof(uint32_t) * mu.ni);
    mesh_free(&mu);
    return HMD_SUCCESS;
}

hmd_result hidden_area_openvr_get(const hidden_area *ha, hidden_area_kind kind,
                                  uint32_t vertex_capacity, uint32_t *vertex_count,
                                  float (*vertices_rt_uv)[2])
{
    if (!ha || !vertex_count || kind < HIDDEN_AREA_HIDDEN || kind > HIDDEN_AREA_LINE_LOOP)
        return HMD_ERROR_INVALID_ARGUMENT;
    mesh_uv mu;
    hmd_result r = mesh_build(ha, kind, &mu);
    if (r != HMD_SUCCESS)
        return r;
    *vertex_count = mu.ni; /* unindexed: one vertex per index */
    if (vertex_capacity == 0) {
        mesh_free(&mu);
        return HMD_SUCCESS;
    }
    if (vertex_capacity < mu.ni) {
        mesh_free(&mu);
        return HMD_ERROR_SIZE_INSUFFICIENT;
    }
    if (!vertices_rt_uv) {
        mesh_free(&mu);
        return HMD_ERROR_INVALID_ARGUMENT;
    }
    for (uint32_t i = 0; i < mu.ni; i++) {
        vertices_rt_uv[i][0] = (float)mu.v[mu.idx[i]][0];
        vertices_rt_uv[i][1] = (float)mu.v[mu.idx[i]][1];
    }
    mesh_free(&mu);
    return HMD_SUCCESS;
}
