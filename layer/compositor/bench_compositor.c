/*
 * bench_compositor: what the distortion pass costs on this device and how
 * accurate it is (issue 6). One Vive-sized compositor (the synthesised
 * config: panel 2160x1200, eye images 1080x1200), the test pattern rendered
 * once with the hidden-area stencil, then WARMUP + FRAMES rounds, each
 * running every configuration once (interleaved, so other load on the
 * machine falls on all alike); medians of the last FRAMES rounds:
 *   mesh grid 8 ... 128            warp-mesh pipeline, the compositor's own
 *                                  uniform grids
 *   driver                         the driver's optics mesh (driver/optics:
 *                                  coarsest grid within 0.5 px, culled): what
 *                                  hmd-composite and the OpenXR runtime use
 *   reference                      per-pixel pipeline (the accuracy reference)
 *   ref-0ch, ref-1ch               the same pass reading 0 and 1 of its three
 *                                  channels: where its time goes
 *   blit                           an equal-size vkCmdBlitImage of the panel
 *                                  image: the floor (issue 6)
 *   copy                           vkCmdCopyImage of the same bytes (a memcpy
 *                                  on lavapipe), for comparison
 * Error per mesh: the geometric warp error against the exact map (panel px,
 * max and p99, compositor_warp_mesh_error) and the image difference against
 * the reference pipeline's output (8-bit codes, and as edge displacement in
 * px, inside the cutoff).
 * Time per row: GPU (timestamp queries), wall, and the process's CPU time
 * (on lavapipe the pass's own cost, see the timing loop).
 * Writes OUT_DIR/compositor.csv; tools/charts/compositor.gp draws it.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "compositor.h"
#include "compositor_internal.h"
#include "optics/optics_eye.h"
#include "synth_config.h"
#include "vive/vive_config.h"

#define WARMUP 3
#define FRAMES 15
#define MAX_ROWS 16 /* the table: reference, the grids, driver, ref-0ch, ref-1ch, copy, blit */

typedef struct row {
    const char *pipeline;
    uint32_t grid;
    double gpu_ms, wall_ms, cpu_ms;
    double geom_max, geom_p99;
    int img_max, img_p99;
    double disp_max, disp_p99;
} row;

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* The next row of the table, zeroed, for `pipeline` (a string literal). */
static row *row_add(row *rows, int *nrows, const char *pipeline)
{
    row *r = &rows[(*nrows)++];
    memset(r, 0, sizeof *r);
    r->pipeline = pipeline;
    return r;
}

static int set_mesh(compositor *c, const compositor_lens lens[2], uint32_t grid,
                    compositor_owned_warp_mesh wm[2])
{
    for (int e = 0; e < 2; e++)
        if (compositor_ref_warp_mesh_build(&lens[e], grid, &wm[e])) return -1;
    compositor_warp_mesh v[2] = {compositor_warp_mesh_view(&wm[0]), compositor_warp_mesh_view(&wm[1])};
    return compositor_set_warp_mesh(c, v);
}

int bench_compositor(const char *out_dir)
{
    char err[512];
    char *json = synth_config_json(1);
    if (!json) return -1;
    vive_device_desc desc;
    memset(&desc, 0, sizeof desc);
    hmd_result hr = vive_config_parse(json, strlen(json), &desc, err, sizeof err);
    free(json);
    if (hr != HMD_SUCCESS) {
        fprintf(stderr, "bench compositor: %s\n", err);
        return -1;
    }
    compositor_create_info ci = {0};
    for (int e = 0; e < 2; e++)
        compositor_lens_from_vive(&desc.eye[e], desc.info.aspect_x_over_y, &ci.lens[e]);
    ci.eye_width = desc.info.eye_width_px;
    ci.eye_height = desc.info.eye_height_px;
    ci.panel_width = 2 * ci.eye_width;
    ci.panel_height = ci.eye_height;
    compositor *c = NULL;
    int rc = compositor_create(&ci, &c, err, sizeof err);
    if (rc) {
        fprintf(stderr, "bench compositor: %s\n", err);
        return rc;
    }
    size_t bytes = (size_t)ci.panel_width * ci.panel_height * 4;
    uint8_t *ref = malloc(bytes), *img = malloc(bytes);
    uint8_t *mask = compositor_valid_mask(ci.lens, ci.panel_width, ci.panel_height, 0.0f);
    char path[4096];
    snprintf(path, sizeof path, "%s/compositor.csv", out_dir);
    FILE *csv = fopen(path, "w");
    row rows[MAX_ROWS];
    optics_eye oe[2];
    memset(oe, 0, sizeof oe);
    int nrows = 0;
    static const uint32_t grids[] = {8, 16, 32, 64, 96, 128};
    enum { NG = sizeof grids / sizeof grids[0] };
    _Static_assert(1 + NG + 5 <= MAX_ROWS, "the table outgrew MAX_ROWS");
    compositor_owned_warp_mesh meshes[NG][2];
    memset(meshes, 0, sizeof meshes);
    compositor_owned_hidden_mesh hm[2] = {{0}};
    compositor_fill_stats fs = {0};
    rc = -1;
    if (!ref || !img || !mask || !csv) {
        fprintf(stderr, "bench compositor: %s\n", !csv ? path : "out of memory");
        goto done;
    }
    for (int e = 0; e < 2; e++)
        if (compositor_ref_hidden_mesh_build(&ci.lens[e], 256, ci.eye_width, ci.eye_height, 2.0f, &hm[e]))
            goto done;
    {
        compositor_hidden_mesh hv[2] = {compositor_hidden_mesh_view(&hm[0]), compositor_hidden_mesh_view(&hm[1])};
        if (compositor_set_hidden_mesh(c, hv) || compositor_render_test_pattern(c, 1, &fs)) goto vkfail;
    }
    printf("bench compositor: %s, panel %ux%u, %d frames after %d warm-up (medians)\n",
           compositor_device_name(c), ci.panel_width, ci.panel_height, FRAMES, WARMUP);
    printf("  test pattern fill: %.1f %% of eye pixels saved by the hidden-area stencil\n",
           100.0 * fs.saved);

    /* Accuracy, once per configuration. */
    row *r = row_add(rows, &nrows, "reference");
    if (compositor_submit(c, COMPOSITOR_PIPELINE_REFERENCE, 0, NULL) ||
        compositor_read_panel(c, ref, bytes))
        goto vkfail;
    for (size_t g = 0; g < NG; g++) {
        r = row_add(rows, &nrows, "mesh");
        r->grid = grids[g];
        if (set_mesh(c, ci.lens, grids[g], meshes[g])) goto vkfail;
        if (compositor_submit(c, COMPOSITOR_PIPELINE_MESH, 0, NULL) ||
            compositor_read_panel(c, img, bytes))
            goto vkfail;
        compositor_image_diff(img, ref, ci.panel_width, ci.panel_height, mask, 1, NULL, &r->img_max,
                              &r->img_p99);
        compositor_image_displacement(img, ref, ci.panel_width, ci.panel_height, mask, 64,
                                      &r->disp_max, &r->disp_p99);
        compositor_warp_mesh v = compositor_warp_mesh_view(&meshes[g][0]);
        compositor_warp_mesh_error(&ci.lens[0], &v, ci.panel_width / 2, ci.panel_height,
                                   ci.eye_width, ci.eye_height, &r->geom_max, &r->geom_p99);
    }
    /* The driver's mesh, built from the same config. */
    for (int e = 0; e < 2; e++) {
        optics_eye_params op = {0};
        if (optics_eye_build(&oe[e], &desc, e, &op, err, sizeof err) != HMD_SUCCESS) {
            fprintf(stderr, "bench compositor: optics: %s\n", err);
            goto done;
        }
    }
    compositor_warp_mesh driver_mesh[2];
    for (int e = 0; e < 2; e++)
        driver_mesh[e] = (compositor_warp_mesh){(const compositor_warp_vertex *)oe[e].warp.vertices,
                                                oe[e].warp.vertex_count, oe[e].warp.indices,
                                                oe[e].warp.index_count};
    r = row_add(rows, &nrows, "driver");
    r->grid = oe[0].warp.stats.grid;
    r->geom_max = oe[0].warp.stats.all.max_px;
    r->geom_p99 = oe[0].warp.stats.all.p99_px;
    if (compositor_set_warp_mesh(c, driver_mesh) || compositor_submit(c, COMPOSITOR_PIPELINE_MESH, 0, NULL) ||
        compositor_read_panel(c, img, bytes))
        goto vkfail;
    compositor_image_diff(img, ref, ci.panel_width, ci.panel_height, mask, 1, NULL, &r->img_max,
                          &r->img_p99);
    compositor_image_displacement(img, ref, ci.panel_width, ci.panel_height, mask, 64,
                                  &r->disp_max, &r->disp_p99);
    /* The per-pixel pass reading 0 and 1 of its 3 channels: what the
     * fetches cost (compositor_submit_ref_fetching). No error columns: these
     * panels are not images of anything. */
    row_add(rows, &nrows, "ref-0ch");
    row_add(rows, &nrows, "ref-1ch");
    row_add(rows, &nrows, "copy");
    row_add(rows, &nrows, "blit");
    /* Time, interleaved: every round runs every configuration once, so load
     * from other processes on this machine falls on all of them alike. */
    {
        static double gms[MAX_ROWS][WARMUP + FRAMES], wms[MAX_ROWS][WARMUP + FRAMES],
            cpu[MAX_ROWS][WARMUP + FRAMES];
        for (int round = 0; round < WARMUP + FRAMES; round++) {
            for (int k = 0; k < nrows; k++) {
                compositor_timing t;
                int e;
                /* The process's CPU time: on lavapipe the pass runs on this
                 * process's threads, so this is its cost whatever else the
                 * machine is doing (the wall and "GPU" times stretch with load,
                 * and the memory-bound blit stretches differently from the
                 * compute-bound passes, so their ratio moves too). */
                struct timespec c0, c1;
                clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
                if (!strcmp(rows[k].pipeline, "copy") || !strcmp(rows[k].pipeline, "blit")) {
                    e = compositor_copy_floor(c, !strcmp(rows[k].pipeline, "blit"), &t);
                } else if (!strcmp(rows[k].pipeline, "driver")) {
                    e = compositor_set_warp_mesh(c, driver_mesh);
                    if (!e) e = compositor_submit(c, COMPOSITOR_PIPELINE_MESH, (uint32_t)round, &t);
                } else if (!strncmp(rows[k].pipeline, "ref-", 4)) {
                    e = compositor_submit_ref_fetching(c, rows[k].pipeline[4] - '0', (uint32_t)round, &t);
                } else if (!strcmp(rows[k].pipeline, "reference")) {
                    e = compositor_submit(c, COMPOSITOR_PIPELINE_REFERENCE, (uint32_t)round, &t);
                } else {
                    compositor_warp_mesh v[2] = {compositor_warp_mesh_view(&meshes[k - 1][0]),
                                                 compositor_warp_mesh_view(&meshes[k - 1][1])};
                    e = compositor_set_warp_mesh(c, v);
                    if (!e) e = compositor_submit(c, COMPOSITOR_PIPELINE_MESH, (uint32_t)round, &t);
                }
                if (e) goto vkfail;
                clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
                cpu[k][round] = (c1.tv_sec - c0.tv_sec) * 1e3 + (c1.tv_nsec - c0.tv_nsec) * 1e-6;
                gms[k][round] = t.valid ? t.gpu_ms : t.wall_ms;
                wms[k][round] = t.wall_ms;
            }
        }
        for (int k = 0; k < nrows; k++) {
            rows[k].gpu_ms = median(gms[k] + WARMUP, FRAMES);
            rows[k].wall_ms = median(wms[k] + WARMUP, FRAMES);
            rows[k].cpu_ms = median(cpu[k] + WARMUP, FRAMES);
        }
    }
    /* Ratios against the blit, the floor issue 6 names. */
    double copy_gpu = rows[nrows - 1].gpu_ms, copy_wall = rows[nrows - 1].wall_ms,
           copy_cpu = rows[nrows - 1].cpu_ms;

    fprintf(csv, "pipeline,grid,gpu_ms,wall_ms,ratio_gpu_vs_copy,ratio_wall_vs_copy,"
                 "warp_err_max_px,warp_err_p99_px,img_diff_max,img_diff_p99,img_disp_max_px,img_disp_p99_px,"
                 "cpu_ms,ratio_cpu_vs_copy\n");
    printf("  %-9s %5s %9s %9s %8s %9s %8s %12s %12s %9s %9s\n", "pipeline", "grid", "gpu ms",
           "wall ms", "x blit", "cpu ms", "x blit", "warp max px", "warp p99 px", "diff max",
           "diff p99");
    for (int i = 0; i < nrows; i++) {
        r = &rows[i];
        double ratio = copy_gpu > 0 ? r->gpu_ms / copy_gpu : 0;
        double ratio_w = copy_wall > 0 ? r->wall_ms / copy_wall : 0;
        double ratio_c = copy_cpu > 0 ? r->cpu_ms / copy_cpu : 0;
        fprintf(csv, "%s,%u,%.4f,%.4f,%.3f,%.3f,%.5f,%.5f,%d,%d,%.4f,%.4f,%.4f,%.3f\n",
                r->pipeline, r->grid, r->gpu_ms, r->wall_ms, ratio, ratio_w, r->geom_max,
                r->geom_p99, r->img_max, r->img_p99, r->disp_max, r->disp_p99, r->cpu_ms, ratio_c);
        printf("  %-9s %5u %9.3f %9.3f %8.2f %9.3f %8.2f %12.4f %12.4f %9d %9d\n", r->pipeline,
               r->grid, r->gpu_ms, r->wall_ms, ratio, r->cpu_ms, ratio_c, r->geom_max, r->geom_p99,
               r->img_max, r->img_p99);
    }
    /* The figures: the driver's mesh and the per-pixel pass against
     * the blit, and which of them this device draws with by default. */
    const row *ref_row = &rows[0];
    int per_pixel_default = compositor_default_pipeline(c) == COMPOSITOR_PIPELINE_REFERENCE;
    for (int i = 0; i < nrows; i++)
        if (!strcmp(rows[i].pipeline, "driver")) {
            printf("  driver's mesh (grid %u): %.3f ms = %.2fx the blit (%.3f ms); CPU time %.2fx\n",
                   rows[i].grid, rows[i].gpu_ms, rows[i].gpu_ms / copy_gpu, copy_gpu,
                   rows[i].cpu_ms / copy_cpu);
            printf("  per-pixel: %.3f ms = %.2fx the blit; CPU time %.2fx; %.2fx the mesh\n",
                   ref_row->gpu_ms, ref_row->gpu_ms / copy_gpu, ref_row->cpu_ms / copy_cpu,
                   ref_row->gpu_ms / rows[i].gpu_ms);
            const row *def = per_pixel_default ? ref_row : &rows[i];
            printf("  target: the default pass on %s (%s) within 3x of the blit: %.2fx, %s; "
                   "vkCmdCopyImage %.3f ms\n",
                   compositor_device_name(c), per_pixel_default ? "per-pixel" : "mesh",
                   def->gpu_ms / copy_gpu, def->gpu_ms <= 3 * copy_gpu ? "met" : "missed",
                   rows[nrows - 2].gpu_ms);
        }
    /* Where the per-pixel pass's time goes: everything but the fetches
     * (raster, lens map, cutoff, encode, dither, store), then each channel's
     * bilinear fetch. */
    const row *f0 = NULL, *f1 = NULL;
    for (int i = 0; i < nrows; i++) {
        if (!strcmp(rows[i].pipeline, "ref-0ch")) f0 = &rows[i];
        if (!strcmp(rows[i].pipeline, "ref-1ch")) f1 = &rows[i];
    }
    if (f0 && f1)
        printf("  per-pixel split (CPU ms, x blit): without fetches %.1f (%.2fx); first channel's "
               "fetch +%.1f; the other two +%.1f (%.2fx); the fetches are %.0f %% of the pass\n",
               f0->cpu_ms, f0->cpu_ms / copy_cpu, f1->cpu_ms - f0->cpu_ms, ref_row->cpu_ms - f1->cpu_ms,
               (ref_row->cpu_ms - f0->cpu_ms) / copy_cpu,
               ref_row->cpu_ms > 0 ? 100.0 * (ref_row->cpu_ms - f0->cpu_ms) / ref_row->cpu_ms : 0.0);
    printf("  wrote %s\n", path);
    rc = 0;
    goto done;
vkfail:
    fprintf(stderr, "bench compositor: %s\n", compositor_last_error(c));
    rc = -1;
done:
    if (csv && fclose(csv) != 0) rc = -1;
    for (int e = 0; e < 2; e++) {
        optics_eye_free(&oe[e]);
        for (size_t g = 0; g < NG; g++) compositor_ref_warp_mesh_free(&meshes[g][e]);
        compositor_ref_hidden_mesh_free(&hm[e]);
    }
    free(ref);
    free(img);
    free(mask);
    compositor_destroy(c);
    return rc;
}
