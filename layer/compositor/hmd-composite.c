/*
 * hmd-composite: the compositor's distortion pass on a test pattern.
 *
 * Reads the headset's config from a capture (through the public API), or
 * synthesises the default Vive's, renders the compositor's test pattern into
 * the eye images, runs the pass and writes the panel image as PNG.
 *
 * The public API does not expose the lens parameters yet, so this includes
 * api/api_internal.h and reads dev->desc.eye[] directly (the lead will swap
 * this for an hmd_device_get_lens-style call once optics lands).
 */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/api_internal.h"
#include "compositor.h"
#include "hmd/hmd.h"
#include "synth_config.h"
#include "vive/vive_config.h"

#define DEFAULT_GRID 96 /* the coarsest regular grid within 0.5 px (bench) */

static void usage(FILE *f)
{
    fprintf(f,
            "usage: hmd-composite [CAPTURE] [-o panel.png] [--reference|--mesh] [--diff diff.png]\n"
            "                     [--grid N] [--no-hidden] [--validate] [--bench DIR]\n"
            "\n"
            "Composites the test pattern (a grid with coloured lines and a marker at each\n"
            "channel's lens centre) through the headset's lens model onto the panel.\n"
            "  CAPTURE          take the config from this capture (default: the\n"
            "                   synthesised Vive's)\n"
            "  -o FILE          panel image (default panel.png)\n"
            "  --reference      draw with the per-pixel pipeline (the accuracy reference)\n"
            "  --mesh           draw with the warp mesh\n"
            "                   (default: the device's cheaper one, per-pixel on a CPU\n"
            "                   device such as lavapipe, the mesh on a GPU)\n"
            "  --diff FILE      also run the other pipeline; write |mesh - reference| x8\n"
            "                   and print the max and p99 difference (8-bit codes)\n"
            "  --grid N         the compositor's own uniform warp grid of N cells per side\n"
            "                   (e.g. %d); default: the driver's mesh (driver/optics: the\n"
            "                   coarsest grid within 0.5 px, culled)\n"
            "  --no-hidden      render the test pattern without the hidden-area stencil\n"
            "  --validate       enable VK_LAYER_KHRONOS_validation; exit 1 on any message\n"
            "  --bench DIR      run the compositor bench, write DIR/compositor.csv\n",
            DEFAULT_GRID);
}

static int load_desc(const char *capture, vive_device_desc *desc)
{
    char err[512];
    if (!capture) {
        char *json = synth_config_json(1);
        if (!json) {
            fprintf(stderr, "hmd-composite: out of memory\n");
            return -1;
        }
        hmd_result r = vive_config_parse(json, strlen(json), desc, err, sizeof err);
        free(json);
        if (r != HMD_SUCCESS) {
            fprintf(stderr, "hmd-composite: synthesised config: %s\n", err);
            return -1;
        }
        return 0;
    }
    hmd_context *ctx = NULL;
    hmd_device *dev = NULL;
    if (hmd_context_create(NULL, &ctx) != HMD_SUCCESS) {
        fprintf(stderr, "hmd-composite: cannot create a libhmd context\n");
        return -1;
    }
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = capture,
                               .pacing = HMD_PACING_FAST};
    hmd_result r = hmd_device_open(ctx, &oi, &dev);
    if (r != HMD_SUCCESS) {
        fprintf(stderr, "hmd-composite: %s\n", hmd_context_last_error(ctx));
        hmd_context_destroy(ctx);
        return -1;
    }
    /* Not public yet: the lens parameters (see the file comment). */
    *desc = api_device_get(dev)->desc;
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    return 0;
}

static int build_meshes(compositor *c, const compositor_lens lens[2], uint32_t grid,
                        uint32_t eye_w, uint32_t eye_h)
{
    compositor_owned_warp_mesh wm[2] = {{0}};
    compositor_owned_hidden_mesh hm[2] = {{0}};
    int rc = 0;
    for (int e = 0; e < 2 && !rc; e++) {
        rc = compositor_ref_warp_mesh_build(&lens[e], grid, &wm[e]);
        if (!rc) rc = compositor_ref_hidden_mesh_build(&lens[e], 256, eye_w, eye_h, 2.0f, &hm[e]);
    }
    if (rc) {
        fprintf(stderr, "hmd-composite: cannot build the meshes (grid %u)\n", grid);
    } else {
        compositor_warp_mesh w[2] = {compositor_warp_mesh_view(&wm[0]),
                                     compositor_warp_mesh_view(&wm[1])};
        compositor_hidden_mesh h[2] = {compositor_hidden_mesh_view(&hm[0]),
                                       compositor_hidden_mesh_view(&hm[1])};
        rc = compositor_set_warp_mesh(c, w);
        if (!rc) rc = compositor_set_hidden_mesh(c, h);
        if (rc) fprintf(stderr, "hmd-composite: %s\n", compositor_last_error(c));
    }
    for (int e = 0; e < 2; e++) {
        compositor_ref_warp_mesh_free(&wm[e]);
        compositor_ref_hidden_mesh_free(&hm[e]);
    }
    return rc;
}

/* cpu_device: lavapipe, whose timestamps inside a render pass do not split
 * the pass (compositor.h), so only the total is printed there. */
static void print_timing(const char *what, const compositor_timing *t, int cpu_device)
{
    if (t->valid && cpu_device)
        printf("%-10s gpu %.3f ms, wall %.3f ms (a CPU device: its timestamps do not split the "
               "pass into draws and idle gaps)\n",
               what, t->gpu_ms, t->wall_ms);
    else if (t->valid)
        printf("%-10s gpu %.3f ms (draws %.3f ms, idle before first draw %.3f ms, after last "
               "%.3f ms), wall %.3f ms\n",
               what, t->gpu_ms, t->pass_ms, t->idle_before_ms, t->idle_after_ms, t->wall_ms);
    else
        printf("%-10s wall %.3f ms (no GPU timestamps on this queue)\n", what, t->wall_ms);
}

int main(int argc, char **argv)
{
    const char *out = "panel.png", *diff = NULL, *bench = NULL;
    int reference = -1, hidden = 1, validate = 0; /* -1: the device's default */
    long grid = 0; /* 0: the driver's optics mesh */
    enum { OPT_REF = 256, OPT_MESH, OPT_DIFF, OPT_GRID, OPT_NOHID, OPT_VAL, OPT_BENCH };
    static const struct option opts[] = {
        {"reference", no_argument, NULL, OPT_REF}, {"mesh", no_argument, NULL, OPT_MESH},
        {"diff", required_argument, NULL, OPT_DIFF},
        {"grid", required_argument, NULL, OPT_GRID}, {"no-hidden", no_argument, NULL, OPT_NOHID},
        {"validate", no_argument, NULL, OPT_VAL}, {"bench", required_argument, NULL, OPT_BENCH},
        {"help", no_argument, NULL, 'h'}, {NULL, 0, NULL, 0}};
    int o;
    while ((o = getopt_long(argc, argv, "o:h", opts, NULL)) != -1) {
        switch (o) {
        case 'o': out = optarg; break;
        case OPT_REF: reference = 1; break;
        case OPT_MESH: reference = 0; break;
        case OPT_DIFF: diff = optarg; break;
        case OPT_GRID: {
            char *end;
            grid = strtol(optarg, &end, 10);
            if (*end || grid < 1 || grid > 1024) {
                fprintf(stderr, "hmd-composite: --grid wants 1..1024, not '%s'\n", optarg);
                usage(stderr);
                return 2;
            }
            break;
        }
        case OPT_NOHID: hidden = 0; break;
        case OPT_VAL: validate = 1; break;
        case OPT_BENCH: bench = optarg; break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
    }
    if (argc - optind > 1) {
        usage(stderr);
        return 2;
    }
    if (bench) return bench_compositor(bench) ? 1 : 0;
    const char *capture = optind < argc ? argv[optind] : NULL;

    vive_device_desc desc;
    memset(&desc, 0, sizeof desc);
    if (load_desc(capture, &desc)) return 1;
    const hmd_device_info *hi = &desc.info;
    compositor_create_info ci = {0};
    for (int e = 0; e < 2; e++) compositor_lens_from_vive(&desc.eye[e], hi->aspect_x_over_y, &ci.lens[e]);
    ci.eye_width = hi->eye_width_px;
    ci.eye_height = hi->eye_height_px;
    ci.panel_width = 2 * hi->eye_width_px;
    ci.panel_height = hi->eye_height_px;
    ci.enable_validation = validate;
    compositor *c = NULL;
    char err[512];
    int rc = compositor_create(&ci, &c, err, sizeof err);
    if (rc) {
        fprintf(stderr, "hmd-composite: %s\n", err);
        return 1;
    }
    printf("device     %s (%s)\n", hi->model, capture ? capture : "synthesised config");
    printf("vulkan     %s\n", compositor_device_name(c));
    printf("panel      %ux%u, eye images %ux%u\n", ci.panel_width, ci.panel_height,
           ci.eye_width, ci.eye_height);
    int status = 1;
    uint8_t *a = NULL, *b = NULL, *d = NULL, *mask = NULL;
    size_t bytes = (size_t)ci.panel_width * ci.panel_height * 4;
    /* The per-pixel pass is the default exactly on CPU devices (compositor.h). */
    int cpu_device = compositor_default_pipeline(c) == COMPOSITOR_PIPELINE_REFERENCE;
    if (reference < 0) reference = cpu_device;
    printf("pipeline   %s%s\n", reference ? "per-pixel" : "mesh",
           reference ? " (the lens polynomial per pixel and channel)" : "");
    int optics_mesh = grid == 0;
    int need_warp = !reference || diff; /* else the hidden-area mesh is all it needs */
    if (optics_mesh || !need_warp) {
        uint32_t g = 0;
        char merr[256];
        if (compositor_set_driver_meshes(c, &desc, need_warp ? &g : NULL, merr, sizeof merr)) {
            fprintf(stderr, "hmd-composite: %s\n", merr);
            goto done;
        }
        if (need_warp) {
            printf("mesh       the driver's optics mesh, grid %u (culled)\n", g);
            grid = g;
        }
    } else if (build_meshes(c, ci.lens, (uint32_t)grid, ci.eye_width, ci.eye_height)) {
        goto done;
    } else {
        printf("mesh       the compositor's uniform grid %ld\n", grid);
    }
    compositor_fill_stats fs;
    if (compositor_render_test_pattern(c, hidden, &fs)) goto vkfail;
    printf("fill       %llu of %llu eye pixels shaded: %.1f %% saved by the hidden-area mesh\n",
           (unsigned long long)fs.fragments_shaded, (unsigned long long)fs.fragments_total,
           100.0 * fs.saved);
    compositor_pipeline pipe = reference ? COMPOSITOR_PIPELINE_REFERENCE : COMPOSITOR_PIPELINE_MESH;
    compositor_timing t;
    /* The first submit pays for first-use costs; report the second. */
    if (compositor_submit(c, pipe, 0, &t) || compositor_submit(c, pipe, 0, &t)) goto vkfail;
    print_timing(reference ? "per-pixel" : "mesh", &t, cpu_device);
    a = malloc(bytes);
    if (!a) goto done;
    if (compositor_read_panel(c, a, bytes)) goto vkfail;
    if (compositor_write_png(out, a, ci.panel_width, ci.panel_height, err, sizeof err)) {
        fprintf(stderr, "hmd-composite: %s\n", err);
        goto done;
    }
    printf("wrote      %s\n", out);
    if (diff) {
        compositor_pipeline other = reference ? COMPOSITOR_PIPELINE_MESH : COMPOSITOR_PIPELINE_REFERENCE;
        b = malloc(bytes);
        d = malloc(bytes);
        mask = compositor_valid_mask(ci.lens, ci.panel_width, ci.panel_height, 0.0f);
        if (!b || !d || !mask) goto done;
        if (compositor_submit(c, other, 0, &t) || compositor_submit(c, other, 0, &t)) goto vkfail;
        print_timing(reference ? "mesh" : "per-pixel", &t, cpu_device);
        if (compositor_read_panel(c, b, bytes)) goto vkfail;
        int mx, p99, mx_all, p99_all;
        compositor_image_diff(a, b, ci.panel_width, ci.panel_height, mask, 8, d, &mx, &p99);
        compositor_image_diff(a, b, ci.panel_width, ci.panel_height, NULL, 1, NULL, &mx_all, &p99_all);
        if (compositor_write_png(diff, d, ci.panel_width, ci.panel_height, err, sizeof err)) {
            fprintf(stderr, "hmd-composite: %s\n", err);
            goto done;
        }
        double gmax = 0, gp99 = 0;
        compositor_owned_warp_mesh wm;
        if (!optics_mesh && !compositor_ref_warp_mesh_build(&ci.lens[0], (uint32_t)grid, &wm)) {
            compositor_warp_mesh v = compositor_warp_mesh_view(&wm);
            compositor_warp_mesh_error(&ci.lens[0], &v, ci.panel_width / 2, ci.panel_height,
                                       ci.eye_width, ci.eye_height, &gmax, &gp99);
            compositor_ref_warp_mesh_free(&wm);
        }
        printf("difference max %d, p99 %d (8-bit codes, inside the cutoff); whole panel max %d, "
               "p99 %d\n", mx, p99, mx_all, p99_all);
        if (!optics_mesh)
            printf("warp error max %.4f, p99 %.4f panel px (grid %ld, left eye, vs the exact map)\n",
                   gmax, gp99, grid);
        printf("wrote      %s (|mesh - reference| x 8)\n", diff);
    }
    status = 0;
    goto done;
vkfail:
    fprintf(stderr, "hmd-composite: %s\n", compositor_last_error(c));
done:
    free(a);
    free(b);
    free(d);
    free(mask);
    {
        uint32_t msgs = compositor_destroy(c);
        if (validate) {
            printf("validation %u messages\n", msgs);
            if (msgs) status = 1;
        }
    }
    return status;
}
