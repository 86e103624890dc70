/*
 * hmd-bench: measurements for `make bench`, one area at a time or all.
 * Each area writes CSV into --out (default build/bench); the charts are
 * drawn from those files by tools/charts/AREA.gp. Benchmarks measure and
 * report; they assert nothing (make check does).
 */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "bench.h"

typedef struct bench_area {
    const char *name;
    int (*run)(const bench_args *a);
    const char *what;
} bench_area;

/* Areas measured by another program: fmt gets --build's folder and --out. */
static int bench_run(const bench_args *a, const char *fmt)
{
    char cmd[2048];
    int n = snprintf(cmd, sizeof cmd, fmt, a->build_dir, a->out_dir);
    if (n < 0 || (size_t)n >= sizeof cmd) {
        fprintf(stderr, "hmd-bench: paths too long\n");
        return 1;
    }
    return system(cmd) == 0 ? 0 : 1;
}

/* The OpenXR runtime is measured from outside, by running hello_xr on it. */
static int bench_openxr(const bench_args *a)
{
    return bench_run(a, "sh layer/openxr/bench_openxr.sh '%s' '' '%s'");
}

/* The compositor's bench lives with the Vulkan code (layer/compositor/
 * bench_compositor.c); hmd-bench runs --build's hmd-composite for it, so this
 * tool needs no Vulkan. */
static int bench_compositor_tool(const bench_args *a)
{
    return bench_run(a, "'%s/hmd-composite' --bench '%s'");
}

static const bench_area areas[] = {
    {"predict", bench_predict, "fusion x predictor error against cost, horizons, noise, drops"},
    {"timing", bench_timing, "clock map and vsync estimators against jitter, drops, drift; pacer"},
    {"optics", bench_optics, "warp error against grid size, inverse map, mesh pictures"},
    {"lighthouse", bench_lighthouse,
     "pose from light: error per solver and calibration term on synthetic scenes, cost per solve; jitter, first pose and CPU on the real captures"},
    {"tracking6", bench_tracking6,
     "6-DoF light + IMU: position/orientation error per scene, fusion and predictor at 0/20/50 ms, light loss, cost; fused poses on the real captures"},
    {"compositor", bench_compositor_tool,
     "the distortion pass: ms per frame (GPU, wall, CPU) vs warp error, the blit floor"},
    {"openxr", bench_openxr, "hello_xr on the runtime, copy and distortion pass at two render scales: app and composited frames/s, drops, xrEndFrame p50/p99, app and compositor CPU"},
};

/* mkdir -p: the default build/bench from a fresh tree, or any --out. */
static int make_dirs(const char *path)
{
    char p[4096];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof p) {
        errno = n ? ENAMETOOLONG : ENOENT;
        return -1;
    }
    memcpy(p, path, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (p[i] != '/' && p[i] != '\0')
            continue;
        char keep = p[i];
        p[i] = '\0';
        if (mkdir(p, 0755) != 0 && errno != EEXIST)
            return -1;
        p[i] = keep;
    }
    return 0;
}

static void usage(FILE *f)
{
    fprintf(f, "usage: hmd-bench AREA|all [--out DIR] [--captures DIR] [--broad DIR] [--build DIR]\n"
               "       [--quick]\n"
               "(--broad: a folder of BROAD trials, default CAPTURES/broad)\n"
               "(run from the source tree: openxr runs layer/openxr/bench_openxr.sh on\n"
               "--build's runtime, default build)\n\nareas:\n");
    for (size_t i = 0; i < sizeof areas / sizeof areas[0]; i++)
        fprintf(f, "  %-10s %s\n", areas[i].name, areas[i].what);
    fprintf(f, "(compositor runs --build's hmd-composite --bench; make bench runs all)\n");
}

int main(int argc, char **argv)
{
    bench_args a = {.out_dir = "build/bench", .captures_dir = "../shared/captures", .build_dir = "build"};
    static const struct option opts[] = {{"out", required_argument, NULL, 'o'},
                                         {"captures", required_argument, NULL, 'c'},
                                         {"broad", required_argument, NULL, 'B'},
                                         {"quick", no_argument, NULL, 'q'},
                                         {"build", required_argument, NULL, 'b'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    int c;
    while ((c = getopt_long(argc, argv, "o:c:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': a.out_dir = optarg; break;
        case 'c': a.captures_dir = optarg; break;
        case 'B': a.broad_dir = optarg; break;
        case 'q': a.quick = 1; break;
        case 'b': a.build_dir = optarg; break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
    }
    if (optind != argc - 1) {
        usage(stderr);
        return 2;
    }
    const char *want = argv[optind];
    int known = !strcmp(want, "all");
    for (size_t i = 0; i < sizeof areas / sizeof areas[0]; i++)
        known |= !strcmp(want, areas[i].name);
    if (!known) {
        fprintf(stderr, "hmd-bench: unknown area '%s'\n", want);
        usage(stderr);
        return 2;
    }
    if (make_dirs(a.out_dir) != 0) {
        fprintf(stderr, "hmd-bench: %s: %s\n", a.out_dir, strerror(errno));
        return 1;
    }
    int rc = 0;
    for (size_t i = 0; i < sizeof areas / sizeof areas[0]; i++) {
        if (strcmp(want, "all") != 0 && strcmp(want, areas[i].name) != 0)
            continue;
        fprintf(stderr, "hmd-bench: %s\n", areas[i].name);
        if (areas[i].run(&a) != 0) {
            fprintf(stderr, "hmd-bench: %s failed\n", areas[i].name);
            rc = 1;
        }
    }
    return rc;
}
