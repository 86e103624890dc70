/* incl_eval: see incl_eval.h. */
#include "incl_eval.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "predict_eval.h"

const char *const incl_trial_names[INCL_TRIAL_COUNT] = {
    "11_undisturbed_slow_translation_B", "12_undisturbed_slow_translation_C",
    "16_undisturbed_fast_translation_B", "24_disturbed_tapping_A"};

double incl_angle_deg(quat est, quat truth)
{
    static const double up[3] = {0, 1, 0};
    double a[3], b[3];
    quat_rotate_unit(quat_conj(est), up, a);
    quat_rotate_unit(quat_conj(truth), up, b);
    double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    return atan2(sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), d) * 180.0 / M_PI;
}

void incl_trial_free(incl_trial *t)
{
    free(t->s);
    free(t->truth);
    free(t->moving);
    memset(t, 0, sizeof *t);
}

/* Reads the truth rows in order, matching each to the next sample whose
 * ticks modulo 2^32 equal its ticks. */
static int read_truth(incl_trial *t, const char *path, char *err, size_t errcap)
{
    gzFile f = gzopen(path, "rb");
    if (!f) {
        snprintf(err, errcap, "%s: cannot open", path);
        return -1;
    }
    /* z-up world -> y-up world: -90 deg about x. */
    const quat zy = {M_SQRT1_2, -M_SQRT1_2, 0.0, 0.0};
    char line[512];
    size_t k = 0, rows = 0;
    int rc = 0;
    while (gzgets(f, line, sizeof line)) {
        uint64_t ticks;
        double w, x, y, z;
        int moving;
        if (sscanf(line, "%" SCNu64 ",%lf,%lf,%lf,%lf,%d", &ticks, &w, &x, &y, &z, &moving) != 6)
            continue; /* the header */
        while (k < t->n && (t->s[k].ticks & 0xffffffffu) != ticks)
            k++;
        if (k == t->n) {
            snprintf(err, errcap, "%s: truth row %zu (ticks %" PRIu64 ") matches no sample of the recording",
                     path, rows + 1, ticks);
            rc = -1;
            break;
        }
        t->truth[k] = quat_mul(zy, quat_normalize((quat){w, x, y, z}));
        t->moving[k] = moving != 0;
        t->n_moving += moving != 0;
        rows++;
        k++;
    }
    gzclose(f);
    if (rc == 0 && rows == 0) {
        snprintf(err, errcap, "%s: no truth rows", path);
        rc = -1;
    }
    return rc;
}

int incl_trials_dir(char *dir, size_t cap)
{
    const char *c = getenv("HMD_CAPTURES");
    char probe[1200];
    snprintf(dir, cap, "%s/broad", c && *c ? c : "../shared/captures");
    snprintf(probe, sizeof probe, "%s/%s.rec.gz", dir, incl_trial_names[0]);
    FILE *f = fopen(probe, "rb");
    if (f)
        fclose(f);
    return f != NULL;
}

int incl_trial_load(incl_trial *t, const char *dir, const char *name, char *err, size_t errcap)
{
    char path[1024];
    memset(t, 0, sizeof *t);
    snprintf(t->name, sizeof t->name, "%s", name);
    snprintf(path, sizeof path, "%s/%s.rec.gz", dir, name);
    t->s = predict_eval_load(path, &t->n, err, errcap);
    if (!t->s)
        return -1;
    t->truth = malloc((t->n ? t->n : 1) * sizeof *t->truth);
    t->moving = calloc(t->n ? t->n : 1, 1);
    if (!t->truth || !t->moving) {
        snprintf(err, errcap, "%s: out of memory", path);
        incl_trial_free(t);
        return -1;
    }
    for (size_t k = 0; k < t->n; k++)
        t->truth[k] = quat_identity();
    snprintf(path, sizeof path, "%s/%s.truth.csv.gz", dir, name);
    if (read_truth(t, path, err, errcap) != 0) {
        incl_trial_free(t);
        return -1;
    }
    return 0;
}

static int incl_cmp(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return a < b ? -1 : a > b;
}

int incl_trial_score(const incl_trial *t, fusion_method m, incl_score *out)
{
    memset(out, 0, sizeof *out);
    double *e = malloc((t->n_moving ? t->n_moving : 1) * sizeof *e);
    if (!e)
        return -1;
    fusion_filter f;
    fusion_init(&f, &(fusion_config){.method = m});
    size_t n = 0;
    double ss = 0.0, sum = 0.0;
    for (size_t k = 0; k < t->n; k++) {
        fusion_update(&f, &t->s[k]);
        if (!t->moving[k])
            continue;
        double a = incl_angle_deg(fusion_get_state(&f)->q, t->truth[k]);
        e[n++] = a;
        ss += a * a;
        sum += a;
    }
    if (n) {
        qsort(e, n, sizeof *e, incl_cmp);
        out->scored = n;
        out->rms_deg = sqrt(ss / (double)n);
        out->mean_deg = sum / (double)n;
        out->p99_deg = e[(size_t)(0.99 * (double)(n - 1))];
        out->max_deg = e[n - 1];
    }
    free(e);
    return n ? 0 : -1;
}
