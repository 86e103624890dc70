/* hmd-bench timing: accuracy against cost of the clock methods and vsync
 * predictors on synthetic streams, and the pacer's wake lateness here.
 *
 * Streams (timing_synth.h): 1 kHz IMU samples and 89.53 Hz vsyncs over a
 * link with a 100 us floor plus an exponential delay of mean `jitter`,
 * 1 % bursts of 2-4 reports, `drop` of the reports lost, and a device clock
 * `drift` ppm fast against the host (the panel's period in device ticks
 * `drift` ppm short, so the nominal period is wrong by the same amount).
 * Errors are online (each sample mapped right after it is fed) from 2 s on.
 *
 * CSV (in a->out_dir):
 *   timing_clock.csv  method,jitter_us,drop_pct,drift_ppm,samples,bias_us,mean_us,p50_us,
 *                     p99_us,max_us,ns_per_update,ns_per_query
 *   timing_vsync.csv  estimator,jitter_us,drop_pct,drift_ppm,horizon_frames,predictions,
 *                     counter_errors,bias_us,mean_us,p50_us,p99_us,max_us,ns_per_update,
 *                     ns_per_query
 *   timing_pacer.csv  mode,wakes,period_ms,p50_us,p90_us,p99_us,max_us,mean_us,late_wakes
 * Charts: tools/charts/timing.gp. Costs are wall-clock on this machine
 * (best of 3 passes); they measure, nothing asserts on them.
 */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "timing/clock.h"
#include "timing/pacer.h"
#include "timing/vsync.h"
#include "timing_synth.h"

#define BT_IMU_PERIOD_TICKS 47983.5
#define BT_REFRESH_HZ 89.53
#define BT_WARMUP_NS 2000000000LL
#define BT_QUERIES 200000

static const double bt_jitter_us[] = {100, 500, 1000, 2000};
static const double bt_drop_pct[] = {0, 1, 10};
static const double bt_drift_ppm[] = {0, 20, 100};
#define BT_N(a) (sizeof(a) / sizeof((a)[0]))

typedef struct bt_err {
    size_t n;
    double bias_us, mean_us, p50_us, p99_us, max_us;
} bt_err;

static int bt_cmp(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

/* signed errors in, stats out (sorts a copy of the magnitudes in place). */
static bt_err bt_stats(int64_t *err, size_t n)
{
    bt_err s = {n, 0, 0, 0, 0, 0};
    if (!n) return s;
    double sum = 0, asum = 0;
    for (size_t i = 0; i < n; i++) {
        sum += (double)err[i];
        if (err[i] < 0) err[i] = -err[i];
        asum += (double)err[i];
    }
    qsort(err, n, sizeof *err, bt_cmp);
    s.bias_us = sum / (double)n / 1e3;
    s.mean_us = asum / (double)n / 1e3;
    s.p50_us = (double)err[n / 2] / 1e3;
    s.p99_us = (double)err[(n * 99) / 100] / 1e3;
    s.max_us = (double)err[n - 1] / 1e3;
    return s;
}

typedef struct bt_stream {
    tsynth_link link;
    tsynth_sample *imu, *vs;
    size_t n_imu, n_vs;
} bt_stream;

static int bt_make(bt_stream *s, double seconds, double jitter_us, double drop_pct,
                   double drift_ppm, uint64_t seed)
{
    memset(s, 0, sizeof *s);
    s->link = (tsynth_link){.seed = seed,
                            .offset_ns = 1234567890123LL,
                            .skew_ppm = drift_ppm,
                            .delay_floor_ns = 100000,
                            .jitter_mean_ns = jitter_us * 1e3,
                            .drop_p = drop_pct / 100.0,
                            .burst_p = 0.01,
                            .burst_max = 4};
    s->n_imu = (size_t)(seconds * 1000.34);
    s->n_vs = (size_t)(seconds * BT_REFRESH_HZ);
    s->imu = malloc(s->n_imu * sizeof *s->imu);
    s->vs = malloc(s->n_vs * sizeof *s->vs);
    if (!s->imu || !s->vs) return -1;
    /* Start 3 s before the u32 wrap so every run crosses it. */
    uint64_t tick0 = (1ull << 32) - 3ull * 48000000ull;
    tsynth_imu(&s->link, tick0, BT_IMU_PERIOD_TICKS, s->n_imu, s->imu);
    double period = 48e6 / BT_REFRESH_HZ * (1.0 - drift_ppm * 1e-6);
    tsynth_vsync(&s->link, tick0 + 250000, period, 96, s->n_vs, s->vs);
    return 0;
}

static void bt_free(bt_stream *s)
{
    free(s->imu);
    free(s->vs);
}

/* Keeps timed results live. Unsigned: the sums of host times wrap, and a
 * signed overflow would be undefined. */
static volatile uint64_t bt_sink;

static double bt_clock_update_cost(clock_method m, const bt_stream *s)
{
    double best = INFINITY;
    for (int pass = 0; pass < 3; pass++) {
        clock_config cfg = {.method = m};
        clock_est c;
        clock_init(&c, &cfg);
        size_t k = 0;
        int64_t t0 = bench_now_ns();
        for (size_t i = 0; i < s->n_imu; i++) {
            if (s->imu[i].arrival_ns < 0) continue;
            bt_sink += (uint64_t)clock_update(&c, s->imu[i].ticks, s->imu[i].arrival_ns, NULL);
            k++;
        }
        double per = (double)(bench_now_ns() - t0) / (double)(k ? k : 1);
        if (per < best) best = per;
    }
    return best;
}

static double bt_clock_query_cost(const clock_est *c, uint64_t tick0)
{
    double best = INFINITY;
    for (int pass = 0; pass < 3; pass++) {
        int64_t t0 = bench_now_ns();
        for (int i = 0; i < BT_QUERIES; i++) {
            int64_t h;
            clock_to_host_ns(c, tick0 + (uint64_t)i * 4801u, &h);
            bt_sink += (uint64_t)h;
        }
        double per = (double)(bench_now_ns() - t0) / BT_QUERIES;
        if (per < best) best = per;
    }
    return best;
}

static int bt_clock_row(FILE *f, clock_method m, const bt_stream *s, double jit, double drop,
                        double drift)
{
    clock_config cfg = {.method = m};
    clock_est c;
    clock_init(&c, &cfg);
    int64_t *err = malloc(s->n_imu * sizeof *err);
    if (!err) return -1;
    size_t k = 0;
    for (size_t i = 0; i < s->n_imu; i++) {
        if (s->imu[i].arrival_ns < 0) continue;
        clock_update(&c, s->imu[i].ticks, s->imu[i].arrival_ns, NULL);
        if (s->imu[i].event_ns - s->imu[0].event_ns < BT_WARMUP_NS) continue;
        int64_t h;
        clock_to_host_ns(&c, s->imu[i].ticks, &h);
        err[k++] = h - s->imu[i].event_ns;
    }
    bt_err e = bt_stats(err, k);
    free(err);
    double up = bt_clock_update_cost(m, s);
    double q = bt_clock_query_cost(&c, s->imu[s->n_imu - 1].ticks);
    fprintf(f, "%s,%g,%g,%g,%zu,%.3f,%.3f,%.3f,%.3f,%.3f,%.1f,%.1f\n", clock_method_name(m), jit,
            drop, drift, e.n, e.bias_us, e.mean_us, e.p50_us, e.p99_us, e.max_us, up, q);
    return 0;
}

/* One estimator on one stream: counter errors and the error of predictions
 * `horizon` frames ahead, made at each delivered vsync after warm-up. */
static int bt_vsync_rows(FILE *f, vsync_estimator est, const bt_stream *s, double jit,
                         double drop, double drift)
{
    static const size_t horizons[] = {1, 90};
    int64_t *err[2];
    size_t ne[2] = {0, 0};
    for (int h = 0; h < 2; h++) {
        err[h] = malloc(s->n_vs * sizeof *err[h]);
        if (!err[h]) {
            free(err[0]);
            return -1;
        }
    }
    clock_est c;
    clock_init(&c, NULL);
    vsync_config vc = {.refresh_hz = BT_REFRESH_HZ, .estimator = est};
    vsync_est v;
    vsync_init(&v, &vc);
    size_t ii = 0, counter_errors = 0;
    int64_t first = -1;
    for (size_t k = 0; k < s->n_vs; k++) {
        if (s->vs[k].arrival_ns < 0) continue;
        while (ii < s->n_imu &&
               (s->imu[ii].arrival_ns < 0 || s->imu[ii].arrival_ns <= s->vs[k].arrival_ns)) {
            if (s->imu[ii].arrival_ns >= 0)
                clock_update(&c, s->imu[ii].ticks, s->imu[ii].arrival_ns, NULL);
            ii++;
        }
        if (first < 0) first = (int64_t)k;
        uint64_t id = vsync_update(&v, &c, s->vs[k].ticks, s->vs[k].arrival_ns);
        if (id != (uint64_t)((int64_t)k - first)) counter_errors++;
        if (s->vs[k].event_ns - s->imu[0].event_ns < BT_WARMUP_NS) continue;
        for (int h = 0; h < 2; h++) {
            if (k + horizons[h] >= s->n_vs) continue;
            int64_t pred;
            vsync_predict_host_ns(&v, &c, id + horizons[h], &pred);
            err[h][ne[h]++] = pred - s->vs[k + horizons[h]].event_ns;
        }
    }
    /* Query cost: predict the host time of the next vblank. */
    double q = INFINITY;
    for (int pass = 0; pass < 3; pass++) {
        int64_t t0 = bench_now_ns();
        for (int i = 0; i < BT_QUERIES; i++) {
            int64_t pred;
            vsync_predict_host_ns(&v, &c, v.frame_id + 1 + (uint64_t)(i & 127), &pred);
            bt_sink += (uint64_t)pred;
        }
        double per = (double)(bench_now_ns() - t0) / BT_QUERIES;
        if (per < q) q = per;
    }
    /* Update cost: the vsync reports alone, replayed through a fresh
     * estimator (the clock as it ended), best of 3 whole passes. */
    double up = INFINITY;
    for (int pass = 0; pass < 3; pass++) {
        vsync_est w;
        vsync_init(&w, &vc);
        size_t n = 0;
        int64_t t0 = bench_now_ns();
        for (size_t k = 0; k < s->n_vs; k++) {
            if (s->vs[k].arrival_ns < 0) continue;
            bt_sink += vsync_update(&w, &c, s->vs[k].ticks, s->vs[k].arrival_ns);
            n++;
        }
        double per = (double)(bench_now_ns() - t0) / (double)(n ? n : 1);
        if (per < up) up = per;
    }
    for (int h = 0; h < 2; h++) {
        bt_err e = bt_stats(err[h], ne[h]);
        fprintf(f, "%s,%g,%g,%g,%zu,%zu,%zu,%.3f,%.3f,%.3f,%.3f,%.3f,%.1f,%.1f\n",
                vsync_estimator_name(est), jit, drop, drift, horizons[h], e.n, counter_errors,
                e.bias_us, e.mean_us, e.p50_us, e.p99_us, e.max_us, up, q);
        free(err[h]);
    }
    return 0;
}

static int bt_pacer_row(FILE *f, const char *mode, int64_t spin_ns, int wakes)
{
    pacer_config cfg = {.spin_ns = spin_ns};
    pacer p;
    pacer_init(&p, &cfg);
    vsync_config vc = {.refresh_hz = 90.0};
    vsync_est v;
    vsync_init(&v, &vc); /* no reports: the nominal 11.1 ms grid */
    for (int i = 0; i < wakes; i++) {
        pacer_frame fr;
        pacer_wait(&p, &v, NULL, &fr);
    }
    pacer_stats st;
    pacer_get_stats(&p, &st);
    fprintf(f, "%s,%" PRIu64 ",%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%" PRIu64 "\n", mode, st.wakes,
            (double)v.nominal_period_ns / 1e6, (double)st.late_p50_ns / 1e3,
            (double)st.late_p90_ns / 1e3, (double)st.late_p99_ns / 1e3,
            (double)st.late_max_ns / 1e3, st.late_mean_ns / 1e3, st.late_wakes);
    fprintf(stderr,
            "hmd-bench timing: pacer %s: %" PRIu64 " wakes, late p50 %.1f us, p90 %.1f us, "
            "p99 %.1f us, max %.1f us\n",
            mode, st.wakes, (double)st.late_p50_ns / 1e3, (double)st.late_p90_ns / 1e3,
            (double)st.late_p99_ns / 1e3, (double)st.late_max_ns / 1e3);
    return 0;
}

int bench_timing(const bench_args *a)
{
    double seconds = a->quick ? 6.0 : 30.0;
    int wakes = a->quick ? 50 : 500;
    FILE *fc = bench_open_csv(a, "timing_clock.csv");
    FILE *fv = bench_open_csv(a, "timing_vsync.csv");
    FILE *fp = bench_open_csv(a, "timing_pacer.csv");
    int rc = 1;
    if (!fc || !fv || !fp) goto out;
    fprintf(fc, "method,jitter_us,drop_pct,drift_ppm,samples,bias_us,mean_us,p50_us,p99_us,"
                "max_us,ns_per_update,ns_per_query\n");
    fprintf(fv, "estimator,jitter_us,drop_pct,drift_ppm,horizon_frames,predictions,"
                "counter_errors,bias_us,mean_us,p50_us,p99_us,max_us,ns_per_update,"
                "ns_per_query\n");
    fprintf(fp, "mode,wakes,period_ms,p50_us,p90_us,p99_us,max_us,mean_us,late_wakes\n");
    uint64_t seed = 1;
    for (size_t j = 0; j < BT_N(bt_jitter_us); j++) {
        for (size_t d = 0; d < BT_N(bt_drop_pct); d++) {
            for (size_t k = 0; k < BT_N(bt_drift_ppm); k++) {
                bt_stream s;
                if (bt_make(&s, seconds, bt_jitter_us[j], bt_drop_pct[d], bt_drift_ppm[k], seed++)) {
                    bt_free(&s);
                    fprintf(stderr, "hmd-bench timing: out of memory\n");
                    goto out;
                }
                for (int m = CLOCK_METHOD_LAST; m < CLOCK_METHOD_COUNT; m++)
                    if (bt_clock_row(fc, (clock_method)m, &s, bt_jitter_us[j], bt_drop_pct[d],
                                     bt_drift_ppm[k]))
                        goto oom;
                for (int e = VSYNC_EST_LAST; e < VSYNC_EST_COUNT; e++)
                    if (bt_vsync_rows(fv, (vsync_estimator)e, &s, bt_jitter_us[j],
                                      bt_drop_pct[d], bt_drift_ppm[k]))
                        goto oom;
                bt_free(&s);
                continue;
            oom:
                bt_free(&s);
                fprintf(stderr, "hmd-bench timing: out of memory\n");
                goto out;
            }
        }
    }
    fflush(fc);
    fflush(fv);
    bt_pacer_row(fp, "sleep_spin", 0, wakes);
    bt_pacer_row(fp, "sleep_only", -1, wakes);
    rc = 0;
out:
    if (fc) fclose(fc);
    if (fv) fclose(fv);
    if (fp) fclose(fp);
    return rc;
}
