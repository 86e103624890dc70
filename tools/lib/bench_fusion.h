/*
 * bench_fusion: what hmd-bench predict's parts share (bench_predict.c, the
 * synthetic scenes and the real recordings; bench_broad.c, the BROAD trials
 * with optical truth).
 */
#ifndef HMD_TOOLS_BENCH_FUSION_H
#define HMD_TOOLS_BENCH_FUSION_H

#include <stddef.h>

#include "bench.h"
#include "hmd/hmd.h"
#include "tracking/fusion.h"

/* fusion_update alone, ns per sample: the min over `passes` passes over the
 * samples (on a shared machine the minimum is the run least disturbed); 0
 * when n is 0. */
double bench_fusion_update_ns(const hmd_imu_sample *s, size_t n, fusion_method fm, int passes);

/* tools/charts/vqf_reference.py (or $HMD_VQF_SCRIPT), NULL when absent. */
const char *bench_vqf_script(void);
/* python3 can import vqf (and so numpy). */
int bench_python_has_vqf(void);

/* The BROAD trials (bench_broad.c) of a->broad_dir, else CAPTURES/broad:
 * broad.csv in the output folder; skipped with a message without any. Returns 0, or 1 when a
 * file cannot be written. */
int bench_broad(const bench_args *a);

#endif
