#include "predict_eval.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Index of the sample nearest `target` ticks at or after k, or n. */
static size_t nearest(const hmd_imu_sample *s, size_t n, size_t k, uint64_t target)
{
    size_t j = k;
    while (j < n && s[j].ticks < target)
        j++;
    if (j > k && (j == n || target - s[j - 1].ticks < s[j].ticks - target))
        j--;
    if (j >= n)
        return n;
    uint64_t d = s[j].ticks > target ? s[j].ticks - target : target - s[j].ticks;
    return d <= 24000 ? j : n; /* within half a 1 ms sample, else a gap */
}

int predict_eval_run(const hmd_imu_sample *s, size_t n, const predict_eval_opts *o,
                     predict_eval_stats *out)
{
    memset(out, 0, sizeof *out);
    quat *fused = malloc((n ? n : 1) * sizeof *fused);
    double *err = malloc((n ? n : 1) * sizeof *err);
    if (!fused || !err) {
        free(fused);
        free(err);
        return -1;
    }
    fusion_filter f;
    predictor p;
    fusion_config fc = {.method = o->fusion};
    predict_config pc = {.method = o->predictor};
    fusion_init(&f, &fc);
    predict_init(&p, &pc);
    /* Pass 1: the full-data filter (the reference) and the update cost. */
    int64_t t0 = bench_now_ns();
    for (size_t k = 0; k < n; k++) {
        fusion_update(&f, &s[k]);
        predict_update(&p, fusion_get_state(&f));
        fused[k] = fusion_get_state(&f)->q;
    }
    out->update_ns = n ? (double)(bench_now_ns() - t0) / (double)n : 0;

    /* Pass 2: again, predicting after each sample. */
    fusion_init(&f, &fc);
    predict_init(&p, &pc);
    double warmup = o->warmup_s > 0 ? o->warmup_s : 2.0;
    uint64_t h_ticks = (uint64_t)llround(o->horizon_s * 48e6);
    size_t scored = 0;
    int64_t predict_total = 0;
    double sum = 0, ss = 0;
    for (size_t k = 0; k < n; k++) {
        fusion_update(&f, &s[k]);
        const fusion_state *st = fusion_get_state(&f);
        predict_update(&p, st);
        int64_t a = bench_now_ns();
        quat pred = predict_orientation(&p, o->horizon_s);
        predict_total += bench_now_ns() - a;
        double e = NAN;
        size_t j = nearest(s, n, k, s[k].ticks + h_ticks);
        if (j < n && (double)(s[k].ticks - s[0].ticks) / 48e6 >= warmup) {
            /* Off by up to half a sample from t + h: predict to the sample. */
            double dt = ((double)s[j].ticks - (double)(s[k].ticks + h_ticks)) / 48e6;
            quat pj = dt == 0 ? pred : predict_orientation(&p, o->horizon_s + dt);
            if (o->truth) {
                quat body_pred = quat_mul(quat_conj(st->q), pj);
                quat body_true = quat_mul(quat_conj(o->truth[k]), o->truth[j]);
                e = quat_angle_between(body_pred, body_true) * 180.0 / M_PI;
            } else {
                e = quat_angle_between(pj, fused[j]) * 180.0 / M_PI;
            }
            err[scored++] = e;
            sum += e;
            ss += e * e;
        }
        if (o->rows) {
            predict_eval_row *r = &o->rows[k];
            r->q = st->q;
            r->p = pred;
            memcpy(r->omega_rad_s, st->omega_rad_s, sizeof r->omega_rad_s);
            r->fusion_flags = st->flags;
            r->err_deg = e;
        }
    }
    out->predict_ns = n ? (double)predict_total / (double)n : 0;
    out->scored = scored;
    if (scored) {
        qsort(err, scored, sizeof *err, cmp_double);
        out->mean_deg = sum / (double)scored;
        out->rms_deg = sqrt(ss / (double)scored);
        out->p50_deg = err[scored / 2];
        out->p99_deg = err[(size_t)(0.99 * (double)(scored - 1))];
        out->max_deg = err[scored - 1];
    }
    free(fused);
    free(err);
    return 0;
}

hmd_imu_sample *predict_eval_load(const char *path, size_t *n_out, char *err, size_t errcap)
{
    *n_out = 0;
    err[0] = '\0';
    hmd_context *ctx;
    if (hmd_context_create(NULL, &ctx) != HMD_SUCCESS) {
        snprintf(err, errcap, "cannot create a context");
        return NULL;
    }
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    hmd_device *dev;
    hmd_result r = hmd_device_open(ctx, &oi, &dev);
    if (r != HMD_SUCCESS) {
        snprintf(err, errcap, "%s", hmd_context_last_error(ctx));
        hmd_context_destroy(ctx);
        return NULL;
    }
    size_t cap = 1 << 14, n = 0;
    hmd_imu_sample *s = malloc(cap * sizeof *s);
    while (s) {
        if (cap - n < 4096) {
            hmd_imu_sample *bigger = realloc(s, 2 * cap * sizeof *s);
            if (!bigger) {
                free(s);
                s = NULL;
                break;
            }
            s = bigger;
            cap *= 2;
        }
        uint32_t got = 0;
        r = hmd_device_read_samples(dev, -1, 4096, &got, s + n);
        n += got;
        if (r == HMD_END_OF_STREAM)
            break;
        if (r < 0) {
            snprintf(err, errcap, "%s", hmd_context_last_error(ctx));
            free(s);
            s = NULL;
        }
    }
    if (!s && !err[0])
        snprintf(err, errcap, "out of memory");
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    *n_out = s ? n : 0;
    return s;
}
