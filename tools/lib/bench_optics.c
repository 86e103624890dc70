/*
 * bench_optics: `hmd-bench optics`. Per headset (the synthetic Vive; the
 * Index from its capture when present, else the hand-written Index config):
 *   optics_warp.csv     warp error p50/p99/max (panel px) per channel and
 *                       pooled, vertex and triangle counts, build time,
 *                       against grid size, bare and culled
 *   optics_inverse.csv  inverse map error and Newton steps per channel, and
 *                       the share of render-target points it refuses
 *   optics_hidden.csv   boundary vertices, mesh size, fill saved and build
 *                       time against the boundary bound
 *   optics_summary.csv  what hmd-replay --optics prints, per eye
 *   optics_hidden_HS.dat, optics_boundary_HS.dat, optics_warp_HS.dat,
 *   optics_warp_chart_HS.dat
 *                       mesh outlines for tools/charts/optics.gp's pictures
 * Measures only; asserts nothing.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "optics/optics_eye.h"
#include "api/api_internal.h"
#include "optics_fixtures.h"
#include "optics_report.h"

static const uint32_t grids[] = {8, 12, 16, 24, 32, 48, 64, 96, 128};
static const uint32_t grids_quick[] = {8, 32, 128};

typedef struct headset {
    const char *name;
    const char *source;
    vive_device_desc desc;
} headset;

static int load_headsets(const bench_args *a, headset *hs)
{
    char err[512], path[1024];
    hs[0].name = "vive";
    hs[0].source = "synth_config_json(1)";
    if (optics_fixture_vive_synth(&hs[0].desc, err, sizeof err) != HMD_SUCCESS) {
        fprintf(stderr, "hmd-bench optics: synthetic Vive config: %s\n", err);
        return 0;
    }
    hs[1].name = "index";
    snprintf(path, sizeof path, "%s/index-yank-up-down.rec.gz",
             a->captures_dir ? a->captures_dir : "../shared/captures");
    if (optics_fixture_from_capture(path, &hs[1].desc, err, sizeof err) == HMD_SUCCESS) {
        hs[1].source = "index-yank-up-down.rec.gz";
    } else {
        fprintf(stderr, "hmd-bench optics: %s: using the built-in Index config\n", err);
        hs[1].source = "optics_fixture_index_json";
        if (optics_fixture_index_hand(&hs[1].desc, err, sizeof err) != HMD_SUCCESS) {
            fprintf(stderr, "hmd-bench optics: Index config: %s\n", err);
            return 1;
        }
    }
    return 2;
}

static void warp_rows(const bench_args *a, FILE *f, const headset *h, const lens_eye_model *m,
                      const hidden_area *ha, int quick)
{
    /* Chart file: one row per grid, bare and culled side by side (gnuplot
     * draws lines only through consecutive rows). */
    char name[128];
    snprintf(name, sizeof name, "optics_warp_chart_%s.dat", h->name);
    FILE *chart = bench_open_csv(a, name);
    if (chart)
        fprintf(chart, "# grid bare_vertices p50 p99 max culled_vertices culled_max (pooled, px)\n");
    const uint32_t *g = quick ? grids_quick : grids;
    size_t ng = quick ? 3 : sizeof grids / sizeof grids[0];
    static const char *ch[4] = {"red", "green", "blue", "all"};
    for (size_t i = 0; i < ng; i++)
        for (int culled = 0; culled < 2; culled++) {
            warp_params p = {.grid = g[i], .no_cull = !culled};
            warp_mesh wm;
            char err[256];
            int64_t t0 = bench_now_ns();
            if (warp_mesh_build(&wm, m, ha, &p, err, sizeof err) != HMD_SUCCESS) {
                fprintf(stderr, "hmd-bench optics: %s grid %u: %s\n", h->name, g[i], err);
                continue;
            }
            int64_t ns = bench_now_ns() - t0;
            if (chart && !culled)
                fprintf(chart, "%u %u %.5f %.5f %.5f", g[i], wm.vertex_count, wm.stats.all.p50_px,
                        wm.stats.all.p99_px, wm.stats.all.max_px);
            else if (chart)
                fprintf(chart, " %u %.5f\n", wm.vertex_count, wm.stats.all.max_px);
            for (int c = 0; c < 4; c++) {
                const warp_error *e = c < 3 ? &wm.stats.channel[c] : &wm.stats.all;
                fprintf(f, "%s,0,%u,%d,%s,%.5f,%.5f,%.5f,%u,%u,%.5f,%lld\n", h->name, g[i], culled,
                        ch[c], e->p50_px, e->p99_px, e->max_px, wm.vertex_count,
                        wm.index_count / 3, wm.stats.culled_total, (long long)ns);
            }
            warp_mesh_free(&wm);
        }
    if (chart)
        fclose(chart);
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void inverse_rows(FILE *f, const headset *h, const lens_eye_model *m, int quick)
{
    int n = quick ? 100 : 300;
    double *errs = malloc(sizeof *errs * (size_t)(n + 1) * (n + 1));
    if (!errs)
        return;
    static const char *ch[3] = {"red", "green", "blue"};
    for (int c = 0; c < 3; c++) {
        size_t k = 0;
        long steps = 0, maxsteps = 0, fails = 0;
        int64_t t0 = bench_now_ns();
        for (int j = 0; j <= n; j++)
            for (int i = 0; i <= n; i++) {
                double u = (double)i / n, v = (double)j / n, uv[2], back[2];
                if (!lens_forward(m, c, u, v, uv))
                    continue;
                int it;
                if (lens_inverse(m, c, uv, back, &it) != LENS_INVERSE_OK) {
                    fails++;
                    continue;
                }
                steps += it;
                if (it > maxsteps)
                    maxsteps = it;
                errs[k++] = hypot((back[0] - u) * m->panel_px[0], (back[1] - v) * m->panel_px[1]);
            }
        int64_t ns = bench_now_ns() - t0;
        qsort(errs, k, sizeof *errs, cmp_d);
        /* The failure region: render-target points it refuses (past the
         * cutoff's image), over a lattice of the whole target. */
        long refused = 0, total = 0;
        for (int j = 0; j <= n; j++)
            for (int i = 0; i <= n; i++) {
                double uv[2] = {(double)i / n, (double)j / n}, p[2];
                total++;
                refused += lens_inverse(m, c, uv, p, NULL) != LENS_INVERSE_OK;
            }
        fprintf(f, "%s,0,%s,%zu,%.3g,%.3g,%.3g,%.2f,%ld,%ld,%.5f,%.1f\n", h->name, ch[c], k,
                k ? errs[k / 2] : 0, k ? errs[(size_t)(0.99 * (k - 1))] : 0, k ? errs[k - 1] : 0,
                k ? (double)steps / k : 0, maxsteps, fails, (double)refused / total,
                k ? (double)ns / (double)(k + fails) : 0);
    }
    free(errs);
}

static void hidden_rows(FILE *f, const headset *h, const lens_eye_model *m, const optics_view *v)
{
    static const double tols[] = {0.25, 0.5, 1.0, 2.0, 4.0};
    hidden_area *ha = malloc(sizeof *ha);
    if (!ha)
        return;
    for (size_t i = 0; i < sizeof tols / sizeof tols[0]; i++) {
        hidden_area_params p = {.tol_px = tols[i]};
        char err[256];
        int64_t t0 = bench_now_ns();
        if (hidden_area_build(ha, m, &p, err, sizeof err) != HMD_SUCCESS)
            continue;
        int64_t ns = bench_now_ns() - t0;
        uint32_t nv, ni;
        hidden_area_mesh_get(ha, v, HIDDEN_AREA_HIDDEN, 0, &nv, NULL, 0, &ni, NULL);
        fprintf(f, "%s,0,%.2f,%u,%u,%u,%.5f,%u,%lld\n", h->name, tols[i], ha->count, nv, ni / 3,
                ha->fill_saved, ha->traces, (long long)ns);
    }
    free(ha);
}

/* Outlines for gnuplot: one block per triangle / loop, blank-line separated. */
static void picture_files(const bench_args *a, const headset *h, const optics_eye *oe)
{
    char name[128];
    snprintf(name, sizeof name, "optics_hidden_%s.dat", h->name);
    FILE *f = bench_open_csv(a, name);
    if (f) {
        uint32_t n = 0;
        hidden_area_openvr_get(oe->hidden, HIDDEN_AREA_HIDDEN, 0, &n, NULL);
        float(*v)[2] = malloc(sizeof(float[2]) * (n ? n : 1));
        if (v && hidden_area_openvr_get(oe->hidden, HIDDEN_AREA_HIDDEN, n, &n, v) == HMD_SUCCESS) {
            fprintf(f, "# hidden-area triangles, render-target UV (u, v), v down\n");
            for (uint32_t i = 0; i + 2 < n; i += 3)
                fprintf(f, "%.6f %.6f\n%.6f %.6f\n%.6f %.6f\n%.6f %.6f\n\n", v[i][0], v[i][1],
                        v[i + 1][0], v[i + 1][1], v[i + 2][0], v[i + 2][1], v[i][0], v[i][1]);
        }
        free(v);
        fclose(f);
    }
    snprintf(name, sizeof name, "optics_boundary_%s.dat", h->name);
    f = bench_open_csv(a, name);
    if (f) {
        fprintf(f, "# visible boundary (line loop), render-target UV\n");
        for (uint32_t i = 0; i <= oe->hidden->count; i++)
            fprintf(f, "%.6f %.6f\n", oe->hidden->rt_uv[i % oe->hidden->count][0],
                    oe->hidden->rt_uv[i % oe->hidden->count][1]);
        fclose(f);
    }
    snprintf(name, sizeof name, "optics_warp_%s.dat", h->name);
    f = bench_open_csv(a, name);
    if (f) {
        const warp_mesh *w = &oe->warp;
        fprintf(f, "# warp mesh triangles (grid %u), panel UV (u, v), v down; 3rd column: "
                   "green render-target u\n", w->stats.grid);
        for (uint32_t i = 0; i + 2 < w->index_count; i += 3) {
            for (int q = 0; q < 4; q++) {
                const warp_vertex *p = &w->vertices[w->indices[i + q % 3]];
                fprintf(f, "%.6f %.6f %.6f\n", (p->pos[0] + 1) * 0.5, (p->pos[1] + 1) * 0.5,
                        p->uv_g[0]);
            }
            fprintf(f, "\n");
        }
        fclose(f);
    }
}

static void summary_row(FILE *f, const headset *h, int eye, const optics_eye *oe)
{
    optics_eye_summary s;
    optics_eye_summarize(oe, &s);
    fprintf(f, "%s,%s,%d,%.5f,%.5f,%.5f,%.5f,%u,%u,%.5f,%u,%u,%.5f,%u,%u,%.4f,%.4f,%.5f,%.5f,"
               "%.5f,%.5f,%lld,%lld\n", h->name, h->source, eye, s.fov.left, s.fov.right,
            s.fov.top, s.fov.bottom, s.recommended_width_px, s.recommended_height_px,
            s.recommended_scalar, s.hidden_boundary_vertices, s.hidden_mesh_vertices,
            s.fill_saved, s.warp_grid, s.warp_vertices, s.warp_error_max_px,
            s.warp_error_p99_px, s.culled_outside, s.culled_hidden, s.culled_wrap,
            s.culled_total, (long long)s.hidden_build_ns, (long long)s.warp_build_ns);
    char prefix[64];
    snprintf(prefix, sizeof prefix, "hmd-bench optics: %s ", h->name);
    hmd_eye_optics pub;
    api_optics_export(&s, s.warp_grid > 0, &pub);
    optics_report_print(stderr, prefix, eye, &pub);
}

int bench_optics(const bench_args *a)
{
    headset *hs = calloc(2, sizeof *hs);
    if (!hs)
        return 1;
    int n = load_headsets(a, hs);
    FILE *fw = bench_open_csv(a, "optics_warp.csv");
    FILE *fi = bench_open_csv(a, "optics_inverse.csv");
    FILE *fh = bench_open_csv(a, "optics_hidden.csv");
    FILE *fs = bench_open_csv(a, "optics_summary.csv");
    int rc = n > 0 && fw && fi && fh && fs ? 0 : 1;
    if (rc == 0) {
        fprintf(fw, "headset,eye,grid,culled,channel,p50_px,p99_px,max_px,vertices,triangles,"
                    "culled_share,build_ns\n");
        fprintf(fi, "headset,eye,channel,samples,p50_px,p99_px,max_px,mean_steps,max_steps,"
                    "failures_inside,rt_refused_share,ns_per_inverse\n");
        fprintf(fh, "headset,eye,tol_px,boundary_vertices,mesh_vertices,mesh_triangles,"
                    "fill_saved,traces,build_ns\n");
        fprintf(fs, "headset,source,eye,tan_left,tan_right,tan_top,tan_bottom,rec_width_px,"
                    "rec_height_px,rec_scalar,hidden_boundary_vertices,hidden_mesh_vertices,"
                    "fill_saved,warp_grid,warp_vertices,warp_max_px,warp_p99_px,culled_outside,"
                    "culled_hidden,culled_wrap,culled_total,hidden_build_ns,warp_build_ns\n");
    }
    for (int i = 0; i < n && rc == 0; i++) {
        for (int eye = 0; eye < 2; eye++) {
            optics_eye oe;
            char err[256];
            if (optics_eye_build(&oe, &hs[i].desc, eye, NULL, err, sizeof err) != HMD_SUCCESS) {
                fprintf(stderr, "hmd-bench optics: %s eye %d: %s\n", hs[i].name, eye, err);
                rc = 1;
                break;
            }
            summary_row(fs, &hs[i], eye, &oe);
            if (eye == 0) {
                picture_files(a, &hs[i], &oe);
                warp_rows(a, fw, &hs[i], &oe.lens, oe.hidden, a->quick);
                inverse_rows(fi, &hs[i], &oe.lens, a->quick);
                hidden_rows(fh, &hs[i], &oe.lens, &oe.view);
            }
            optics_eye_free(&oe);
        }
    }
    if (fw) fclose(fw);
    if (fi) fclose(fi);
    if (fh) fclose(fh);
    if (fs) fclose(fs);
    free(hs);
    return rc;
}
