/*
 * bench: the shared frame of `hmd-bench AREA ...` (make bench).
 * Each area writes CSV under its output folder (default build/bench) and
 * leaves the charts to tools/charts/AREA.gp (gnuplot), run by make bench.
 * Benchmarks measure; they assert nothing (make check does that).
 */
#ifndef HMD_TOOLS_BENCH_H
#define HMD_TOOLS_BENCH_H

#include <stdint.h>
#include <stdio.h>
#include <time.h>

typedef struct bench_args {
    const char *out_dir;      /* where CSVs go; exists */
    const char *captures_dir; /* real captures, may be missing */
    const char *broad_dir;    /* BROAD trials (NAME.rec.gz + NAME.truth.csv.gz); NULL: captures_dir/broad */
    const char *build_dir;    /* the build whose runtime/tools to run (openxr) */
    int quick;                /* 1: fewer/shorter runs (smoke test) */
} bench_args;

static inline int64_t bench_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* Opens OUT_DIR/NAME for writing; prints the reason and returns NULL on failure. */
FILE *bench_open_csv(const bench_args *a, const char *name);

/* One per area; each returns a process exit code. */
int bench_predict(const bench_args *a);
int bench_timing(const bench_args *a);
int bench_optics(const bench_args *a);
int bench_lighthouse(const bench_args *a);
int bench_tracking6(const bench_args *a);

#endif
