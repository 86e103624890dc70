/*
 * replay_summary: what hmd-replay reports about a stream of samples.
 * Sample spacing is measured in device ticks (48 MHz), not host arrival
 * time, because USB batching makes arrival spacing meaningless per sample.
 * Memory is constant: spacing goes into a 1 us histogram up to 20 ms.
 */
#ifndef HMD_REPLAY_SUMMARY_H
#define HMD_REPLAY_SUMMARY_H

#include <stdint.h>
#include <stdio.h>

#include "hmd/hmd.h"

#define REPLAY_DT_BINS 20000 /* 1 us bins: 0 .. 20 ms */

typedef struct replay_summary {
    uint64_t samples;
    uint64_t first_ticks, last_ticks;
    int64_t first_host_ns, last_host_ns;
    uint64_t dt_count;
    uint64_t dt_over;           /* spacing >= 20 ms (a stall or gap) */
    double dt_sum_ms, dt_min_ms, dt_max_ms;
    uint32_t dt_hist[REPLAY_DT_BINS];
    uint64_t time_gaps;         /* spacing > 1.5x the nominal 1 ms */
    double acc_sum[3];
    double acc_norm_sum;
} replay_summary;

void replay_summary_init(replay_summary *s);
void replay_summary_add(replay_summary *s, const hmd_imu_sample *x);
/* Spacing quantile q (0..1) in ms from the histogram; NAN when empty. */
double replay_summary_dt_quantile_ms(const replay_summary *s, double q);
void replay_summary_print(FILE *f, const char *path, const hmd_device_info *info,
                          const hmd_device_stats *st, const replay_summary *s);

void replay_csv_header(FILE *f);
void replay_csv_row(FILE *f, const hmd_imu_sample *x);

const char *replay_variant_name(hmd_variant v);

#endif
