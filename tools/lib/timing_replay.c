/* `hmd-replay --timing`: the estimators over a replay, and their errors
 * against the synthesiser's truth (timing_replay.h). */
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

#include "timing_replay.h"

#define TR_WARMUP_NS 2000000000LL

int timing_replay_init(timing_replay *r, double refresh_hz, double persistence_s,
                       const char *truth_path, char *err, size_t errcap)
{
    memset(r, 0, sizeof *r);
    clock_init(&r->clock, NULL);
    vsync_config vc = {.refresh_hz = refresh_hz, .persistence_s = persistence_s};
    vsync_init(&r->vsync, &vc);
    r->pending_index = UINT64_MAX;
    r->index_base = -1;
    r->first_event_ns = INT64_MIN;
    if (err && errcap) err[0] = 0;
    if (truth_path) {
        if (tsynth_read_truth(truth_path, &r->truth) == 0)
            r->has_truth = 1;
        else if (err)
            snprintf(err, errcap, "%s: cannot read the truth CSV; timing is not compared", truth_path);
    }
    return 0;
}

static void tr_push(int64_t **a, size_t *n, size_t *cap, int64_t v)
{
    if (*n == *cap) {
        size_t nc = *cap ? 2 * *cap : 4096;
        int64_t *p = realloc(*a, nc * sizeof *p);
        if (!p) return; /* a report tool: drop the point rather than fail */
        *a = p;
        *cap = nc;
    }
    (*a)[(*n)++] = v;
}

/* Index of the truth row with these ticks (rows are in tick order), or -1. */
static ptrdiff_t tr_find(const tsynth_sample *rows, size_t n, uint64_t ticks)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (rows[mid].ticks < ticks)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo < n && rows[lo].ticks == ticks ? (ptrdiff_t)lo : -1;
}

void timing_replay_imu(timing_replay *r, uint64_t ticks, int64_t host_ns)
{
    clock_update(&r->clock, ticks, host_ns, NULL);
    r->imu_samples++;
    if (!r->has_truth || !r->truth.n_imu) return;
    ptrdiff_t k = tr_find(r->truth.imu, r->truth.n_imu, ticks);
    if (k < 0) {
        r->imu_unmatched++;
        return;
    }
    if (!r->has_shift && r->truth.imu[k].arrival_ns >= 0) {
        r->has_shift = 1;
        r->shift_ns = host_ns - r->truth.imu[k].arrival_ns;
    }
    if (!r->has_shift) return;
    int64_t ev = r->truth.imu[k].event_ns + r->shift_ns;
    if (r->first_event_ns == INT64_MIN) r->first_event_ns = ev;
    if (ev - r->first_event_ns < TR_WARMUP_NS) return;
    int64_t h;
    clock_to_host_ns(&r->clock, ticks, &h);
    tr_push(&r->clock_err, &r->n_clock_err, &r->cap_clock_err, h - ev);
}

void timing_replay_vsync(timing_replay *r, uint64_t ticks, int64_t host_ns)
{
    uint64_t id = vsync_update(&r->vsync, &r->clock, ticks, host_ns);
    if (!r->has_truth || !r->truth.n_vsync) return;
    ptrdiff_t k = tr_find(r->truth.vsync, r->truth.n_vsync, ticks);
    if (k < 0) {
        r->vsync_unmatched++;
        return;
    }
    uint64_t index = r->truth.vsync_index[k];
    if (r->index_base < 0) r->index_base = (int64_t)index;
    r->counter_checked++;
    if (id != index - (uint64_t)r->index_base) r->counter_wrong++;
    /* The previous report's prediction of the vblank after it (counted
     * whether or not that vblank's own report arrived). */
    if (r->truth.has_clock && r->has_shift && r->pending_index != UINT64_MAX) {
        ptrdiff_t j = (ptrdiff_t)r->pending_index - (ptrdiff_t)r->truth.vsync_index[0];
        if (j >= 0 && (size_t)j < r->truth.n_vsync) {
            int64_t ev = r->truth.vsync[j].event_ns + r->shift_ns;
            if (ev - r->first_event_ns >= TR_WARMUP_NS)
                tr_push(&r->vsync_err, &r->n_vsync_err, &r->cap_vsync_err, r->pending_pred_ns - ev);
        }
    }
    vsync_predict_host_ns(&r->vsync, &r->clock, id + 1, &r->pending_pred_ns);
    r->pending_index = index + 1;
}

static int tr_cmp(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

static void tr_print_err(FILE *out, const char *what, int64_t *e, size_t n)
{
    if (!n) {
        fprintf(out, "timing: truth: %s: no points (shorter than the 2 s warm-up?)\n", what);
        return;
    }
    for (size_t i = 0; i < n; i++)
        if (e[i] < 0) e[i] = -e[i];
    qsort(e, n, sizeof *e, tr_cmp);
    fprintf(out, "timing: truth: %s error p50 %.2f us, p99 %.2f us, max %.2f us (%zu points)\n",
            what, (double)e[n / 2] / 1e3, (double)e[(n * 99) / 100] / 1e3, (double)e[n - 1] / 1e3, n);
}

void timing_replay_print(timing_replay *r, FILE *out)
{
    clock_status cs;
    clock_get_status(&r->clock, &cs);
    int64_t now = r->clock.started ? r->clock.last_arrival_ns : r->vsync.last_arrival_ns;
    vsync_status vs;
    vsync_get_status(&r->vsync, &r->clock, now, &vs);
    if (cs.ready)
        fprintf(out,
                "timing: clock %s: skew %+.3f ppm, offset %" PRId64 " ns (host ns at tick 0), "
                "%" PRIu64 " samples, %" PRIu64 " resets, %" PRIu64 " suspends, %" PRIu64 " steps\n",
                clock_method_name(r->clock.cfg.method), cs.skew_ppm, cs.offset_ns, cs.samples,
                cs.resets, cs.suspends, cs.steps);
    else
        fprintf(out, "timing: clock: no IMU samples\n");
    if (vs.phase_known || r->vsync.started)
        fprintf(out,
                "timing: vsync %s: period %.2f ticks (%.4f Hz), frame %" PRIu64 ", %" PRIu64
                " reports, %" PRIu64 " vblanks counted without a report, %" PRIu64 " resets, "
                "phase %s\n",
                vsync_estimator_name(r->vsync.cfg.estimator), vs.period_ticks, vs.refresh_hz,
                vs.frame_id, vs.reports, vs.lost, vs.resets, vs.phase_known ? "known" : "stale");
    else
        fprintf(out, "timing: vsync: no reports: nominal %.4f Hz, phase unknown\n", vs.refresh_hz);
    int64_t photon = vsync_scanout_ns(&r->vsync, &r->clock) + r->vsync.cfg.flash_ns / 2;
    fprintf(out,
            "timing: photon: vsync + %.3f ms scan-out + %.3f ms (half the %.1f ms flash) = +%.3f ms\n",
            (double)vsync_scanout_ns(&r->vsync, &r->clock) / 1e6,
            (double)r->vsync.cfg.flash_ns / 2e6, (double)r->vsync.cfg.flash_ns / 1e6,
            (double)photon / 1e6);
    if (!r->has_truth) return;
    if (r->truth.has_clock) {
        fprintf(out, "timing: truth: skew %+.3f ppm (estimate off by %+.3f ppm)\n",
                r->truth.link.skew_ppm, cs.skew_ppm - r->truth.link.skew_ppm);
        tr_print_err(out, "mapped IMU time", r->clock_err, r->n_clock_err);
        tr_print_err(out, "next-vsync prediction", r->vsync_err, r->n_vsync_err);
    }
    if (r->counter_checked)
        fprintf(out, "timing: truth: vblank counter %s (%" PRIu64 " of %" PRIu64 " reports right)\n",
                r->counter_wrong ? "WRONG" : "exact", r->counter_checked - r->counter_wrong,
                r->counter_checked);
    if (r->truth.n_vsync >= 2) {
        double p = (double)(r->truth.vsync[r->truth.n_vsync - 1].ticks - r->truth.vsync[0].ticks) /
                   (double)(r->truth.vsync_index[r->truth.n_vsync - 1] - r->truth.vsync_index[0]);
        fprintf(out, "timing: truth: period %.2f ticks (estimate off by %+.3f ticks)\n", p,
                vs.period_ticks - p);
    }
    if (r->imu_unmatched || r->vsync_unmatched)
        fprintf(out, "timing: truth: %" PRIu64 " samples and %" PRIu64 " vsyncs had no truth row\n",
                r->imu_unmatched, r->vsync_unmatched);
}

void timing_replay_free(timing_replay *r)
{
    free(r->clock_err);
    free(r->vsync_err);
    if (r->has_truth) tsynth_truth_free(&r->truth);
    memset(r, 0, sizeof *r);
}
