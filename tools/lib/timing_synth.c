/* Seeded streams for the timing tests and bench (timing_synth.h). */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "timing_synth.h"

int64_t tsynth_host_ns(const tsynth_link *l, uint64_t ticks)
{
    uint64_t q = ticks / 6u, r = ticks % 6u;
    int64_t ns = (int64_t)(q * 125u + (r * 125u + 3u) / 6u);
    return l->offset_ns + ns + (int64_t)llround((double)ns * l->skew_ppm * 1e-6);
}

/* Delivery shared by both streams: delay, bursts, drops, ordering. */
static size_t tsynth_deliver(const tsynth_link *l, uint64_t stream, tsynth_sample *out, size_t n)
{
    synth_rng rng;
    synth_rng_seed(&rng, l->seed, stream);
    int64_t gap = l->order_gap_ns > 0 ? l->order_gap_ns : 25000;
    int64_t last = INT64_MIN / 2;
    size_t delivered = 0;
    size_t i = 0;
    while (i < n) {
        size_t k = 1;
        if (l->burst_p > 0 && synth_rng_uniform(&rng) < l->burst_p)
            k = (size_t)synth_rng_range(&rng, 2, l->burst_max > 2 ? l->burst_max : 2);
        if (i + k > n) k = n - i;
        /* A burst: held until its last report is due, then all at once. */
        int64_t release = out[i + k - 1].event_ns + l->delay_floor_ns +
                          (int64_t)synth_rng_exp(&rng, l->jitter_mean_ns);
        for (size_t j = i; j < i + k; j++) {
            int64_t a = k > 1 ? release : out[j].event_ns + l->delay_floor_ns +
                                              (int64_t)synth_rng_exp(&rng, l->jitter_mean_ns);
            if (a < last + gap) a = last + gap;
            if (l->drop_p > 0 && synth_rng_uniform(&rng) < l->drop_p) {
                out[j].arrival_ns = -1;
                continue;
            }
            out[j].arrival_ns = a;
            last = a;
            delivered++;
        }
        i += k;
    }
    return delivered;
}

size_t tsynth_imu(const tsynth_link *l, uint64_t tick0, double period_ticks, size_t n,
                  tsynth_sample *out)
{
    for (size_t i = 0; i < n; i++) {
        out[i].ticks = tick0 + (uint64_t)llround((double)i * period_ticks);
        out[i].event_ns = tsynth_host_ns(l, out[i].ticks);
    }
    return tsynth_deliver(l, 0x696d75 /* "imu" */, out, n);
}

size_t tsynth_vsync(const tsynth_link *l, uint64_t first_ticks, double period_ticks,
                    double jitter_ticks, size_t n, tsynth_sample *out)
{
    synth_rng rng;
    synth_rng_seed(&rng, l->seed, 0x6a6974 /* "jit" */);
    for (size_t i = 0; i < n; i++) {
        double j = jitter_ticks * (2.0 * synth_rng_uniform(&rng) - 1.0);
        out[i].ticks = first_ticks + (uint64_t)llround((double)i * period_ticks + j);
        out[i].event_ns = tsynth_host_ns(l, out[i].ticks);
    }
    return tsynth_deliver(l, 0x767379 /* "vsy" */, out, n);
}

static int tsynth_push(void **arr, size_t *cap, size_t n, size_t size)
{
    if (n < *cap) return 0;
    size_t nc = *cap ? *cap * 2 : 4096;
    void *p = realloc(*arr, nc * size);
    if (!p) return -1;
    *arr = p;
    *cap = nc;
    return 0;
}

int tsynth_read_truth(const char *path, tsynth_truth *t)
{
    memset(t, 0, sizeof *t);
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char line[2048];
    size_t cap_imu = 0, cap_vs = 0, cap_idx = 0;
    int rc = 0;
    while (fgets(line, sizeof line, f)) {
        if (!strncmp(line, "clock,", 6)) {
            if (sscanf(line + 6, "%" SCNd64 ",%lf", &t->link.offset_ns, &t->link.skew_ppm) != 2)
                rc = -1;
            else
                t->has_clock = 1;
        } else if (!strncmp(line, "imu,", 4)) {
            unsigned seq;
            uint64_t ticks;
            int64_t dev_ns, arrival;
            if (sscanf(line + 4, "%u,%" SCNu64 ",%" SCNd64 ",%" SCNd64, &seq, &ticks, &dev_ns,
                       &arrival) != 4) {
                rc = -1;
                break;
            }
            /* host_event_ns is field 30 (0-based) after "imu,"; more columns follow. */
            const char *last = line + 3;
            for (int field = 0; field < 30 && last; field++)
                last = strchr(last + 1, ',');
            if (!last) {
                rc = -1;
                break;
            }
            if (tsynth_push((void **)&t->imu, &cap_imu, t->n_imu, sizeof *t->imu)) {
                rc = -1;
                break;
            }
            t->imu[t->n_imu++] = (tsynth_sample){ticks, strtoll(last + 1, NULL, 10), arrival};
        } else if (!strncmp(line, "vsync,", 6)) {
            uint64_t idx, ticks;
            int64_t dev_ns, arrival;
            int delivered;
            if (sscanf(line + 6, "%" SCNu64 ",%" SCNu64 ",%" SCNd64 ",%d,%" SCNd64, &idx, &ticks,
                       &dev_ns, &delivered, &arrival) != 5) {
                rc = -1;
                break;
            }
            if (tsynth_push((void **)&t->vsync, &cap_vs, t->n_vsync, sizeof *t->vsync) ||
                tsynth_push((void **)&t->vsync_index, &cap_idx, t->n_vsync, sizeof *t->vsync_index)) {
                rc = -1;
                break;
            }
            t->vsync_index[t->n_vsync] = idx;
            t->vsync[t->n_vsync++] = (tsynth_sample){ticks, 0, delivered ? arrival : -1};
        }
    }
    fclose(f);
    for (size_t i = 0; i < t->n_vsync && t->has_clock; i++)
        t->vsync[i].event_ns = tsynth_host_ns(&t->link, t->vsync[i].ticks);
    if (rc) tsynth_truth_free(t);
    return rc;
}

void tsynth_truth_free(tsynth_truth *t)
{
    free(t->imu);
    free(t->vsync);
    free(t->vsync_index);
    memset(t, 0, sizeof *t);
}
