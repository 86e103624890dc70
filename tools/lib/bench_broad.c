/*
 * bench_broad: the BROAD trials of a folder (--broad DIR, default
 * CAPTURES/broad: every NAME.rec.gz beside a NAME.truth.csv.gz, in name
 * order; tools/broad_to_rec.py converts the rest of BROAD) as a scene set of
 * hmd-bench predict: every fusion method's inclination error against the
 * optical truth over each trial's moving samples (tools/lib/incl_eval.h,
 * the computation of ../shared/tools/inclination_score.py) and its cost per
 * update, with VQF's beside it (6D, PyPI vqf, fed the same clipped signal)
 * when python3 can import vqf.
 *
 * broad.csv: fusion,trial,incl_rms_deg,incl_p99_deg,update_ns,incl_mean_deg,
 * incl_max_deg (trial: the number the file name starts with; update_ns:
 * fusion_update alone, min of 10 passes; VQF's is its compiled updateBatch
 * per sample, seen from python). Drawn by tools/charts/broad.gp.
 *
 * broad_vs_vqf.csv: fusion,trials,wins,mean_ratio,worst_ratio,worst_trial:
 * per method, over the trials VQF scored, how many it scores at or below
 * VQF's RMS, the mean of its RMS / VQF's and the worst such ratio (what a
 * change to a filter is judged by on trials it was not tuned on; also
 * printed).
 */
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "bench_fusion.h"
#include "incl_eval.h"

#define BB_COST_PASSES 10
#define BB_TRIALS_MAX 64
#define BB_NAME_MAX 64
#define BB_METHODS 5

typedef struct bb_trials {
    char name[BB_TRIALS_MAX][BB_NAME_MAX];
    int n;
} bb_trials;

static int bb_name_cmp(const void *a, const void *b)
{
    return strcmp(a, b);
}

/* The trials in dir: NAME.truth.csv.gz with a readable NAME.rec.gz, sorted;
 * past BB_TRIALS_MAX (or a name too long) the rest are named and skipped. */
static void list_trials(const char *dir, bb_trials *out)
{
    static const char suffix[] = ".truth.csv.gz";
    const size_t ls = sizeof suffix - 1;
    out->n = 0;
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d))) {
        size_t len = strlen(e->d_name);
        if (len <= ls || strcmp(e->d_name + len - ls, suffix))
            continue;
        char rec[1400];
        snprintf(rec, sizeof rec, "%s/%.*s.rec.gz", dir, (int)(len - ls), e->d_name);
        if (access(rec, R_OK) != 0)
            continue;
        if (out->n == BB_TRIALS_MAX || len - ls >= BB_NAME_MAX) {
            fprintf(stderr, "hmd-bench predict: %s: skipped (at most %d trials of names under %d characters)\n",
                    rec, BB_TRIALS_MAX, BB_NAME_MAX);
            continue;
        }
        snprintf(out->name[out->n++], BB_NAME_MAX, "%.*s", (int)(len - ls), e->d_name);
    }
    closedir(d);
    qsort(out->name, (size_t)out->n, BB_NAME_MAX, bb_name_cmp);
}

/* VQF's input, as tools/charts/vqf_reference.py reads it: t_s, gyro,
 * accel, the truth (headset -> y-up world) and score = moving. */
static int write_vqf_input(const incl_trial *t, const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fprintf(f, "t_s,gx,gy,gz,ax,ay,az,qw,qx,qy,qz,score\n");
    for (size_t k = 0; k < t->n; k++) {
        const hmd_imu_sample *s = &t->s[k];
        quat q = t->truth[k];
        fprintf(f, "%.9f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.12g,%.12g,%.12g,%.12g,%d\n",
                (double)(s->ticks - t->s[0].ticks) / 48e6, s->gyro_rad_s[0], s->gyro_rad_s[1],
                s->gyro_rad_s[2], s->acc_m_s2[0], s->acc_m_s2[1], s->acc_m_s2[2], q.w, q.x, q.y,
                q.z, t->moving[k]);
    }
    return fclose(f) == 0 ? 0 : -1;
}

/* "11_undisturbed_slow_translation_B" -> "11". */
static void trial_id(const char *name, char *out, size_t cap)
{
    size_t i = 0;
    while (name[i] && name[i] != '_' && i + 1 < cap) {
        out[i] = name[i];
        i++;
    }
    out[i] = 0;
}

/* Each trial's inclination RMS per method (index into fms) and VQF's; < 0:
 * not scored. */
typedef struct bb_scores {
    double rms[BB_TRIALS_MAX][BB_METHODS], vqf[BB_TRIALS_MAX];
    char id[BB_TRIALS_MAX][16];
} bb_scores;

static void run_vqf(const bench_args *a, const char *vdir, const bb_trials *tr, const int *have,
                    FILE *csv, bb_scores *sc)
{
    const char *script = bench_vqf_script();
    if (!script || !bench_python_has_vqf()) {
        fprintf(stderr, "hmd-bench predict: %s: VQF's BROAD column skipped\n",
                script ? "python3 cannot import vqf (pip install vqf)" : "vqf_reference.py not found");
        return;
    }
    char out[1200];
    static char cmd[BB_TRIALS_MAX * (1100 + BB_NAME_MAX + 8) + 4096];
    snprintf(out, sizeof out, "%s/broad_vqf.csv", a->out_dir);
    int len = snprintf(cmd, sizeof cmd, "python3 '%s' --full --out '%s'", script, out);
    for (int i = 0; i < tr->n; i++)
        if (have[i])
            len += snprintf(cmd + len, sizeof cmd - (size_t)len, " '%s/%s.csv'", vdir, tr->name[i]);
    if (system(cmd) != 0) {
        fprintf(stderr, "hmd-bench predict: the VQF reference failed on BROAD\n");
        return;
    }
    FILE *f = fopen(out, "r");
    char line[512], id[16];
    while (f && fgets(line, sizeof line, f)) {
        char *comma = strchr(line, ',');
        if (!comma || !strncmp(line, "scene,", 6))
            continue;
        *comma = 0;
        trial_id(line, id, sizeof id);
        fprintf(csv, "vqf,%s,%s", id, comma + 1);
        for (int i = 0; i < tr->n; i++)
            if (!strcmp(sc->id[i], id))
                sc->vqf[i] = atof(comma + 1);
        if (!strchr(comma + 1, '\n'))
            fputc('\n', csv);
    }
    if (f)
        fclose(f);
}

/* broad_vs_vqf.csv (see the top). */
static int write_vs_vqf(const bench_args *a, const bb_trials *tr, const bb_scores *sc,
                        const fusion_method *fms, size_t nf)
{
    FILE *f = bench_open_csv(a, "broad_vs_vqf.csv");
    if (!f)
        return 1;
    fprintf(f, "fusion,trials,wins,mean_ratio,worst_ratio,worst_trial\n");
    for (size_t j = 0; j < nf; j++) {
        int n = 0, wins = 0, worst = -1;
        double sum = 0.0, wr = 0.0;
        for (int i = 0; i < tr->n; i++) {
            if (!(sc->vqf[i] > 0.0) || !(sc->rms[i][j] >= 0.0))
                continue;
            double r = sc->rms[i][j] / sc->vqf[i];
            n++;
            wins += sc->rms[i][j] <= sc->vqf[i];
            sum += r;
            if (r > wr) {
                wr = r;
                worst = i;
            }
        }
        if (n == 0)
            continue;
        fprintf(f, "%s,%d,%d,%.4f,%.4f,%s\n", fusion_method_name(fms[j]), n, wins, sum / n, wr,
                sc->id[worst]);
        fprintf(stderr, "hmd-bench predict: BROAD %-13s against VQF on %d trials: %d wins, mean ratio %.3f, worst %.3f (trial %s)\n",
                fusion_method_name(fms[j]), n, wins, sum / n, wr, sc->id[worst]);
    }
    return fclose(f) == 0 ? 0 : 1;
}

int bench_broad(const bench_args *a)
{
    static const fusion_method fms[BB_METHODS] = {FUSION_GYRO, FUSION_COMPLEMENTARY, FUSION_MAHONY,
                                                  FUSION_MADGWICK, FUSION_ESKF};
    static bb_scores sc;
    char dir[1024];
    if (a->broad_dir)
        snprintf(dir, sizeof dir, "%s", a->broad_dir);
    else
        snprintf(dir, sizeof dir, "%s/broad", a->captures_dir ? a->captures_dir : "../shared/captures");
    static bb_trials tr;
    list_trials(dir, &tr);
    if (tr.n == 0) {
        fprintf(stderr, "hmd-bench predict: %s: no BROAD trial (NAME.rec.gz + NAME.truth.csv.gz): "
                        "the BROAD trials are skipped\n", dir);
        return 0;
    }
    FILE *csv = bench_open_csv(a, "broad.csv");
    if (!csv)
        return 1;
    fprintf(csv, "fusion,trial,incl_rms_deg,incl_p99_deg,update_ns,incl_mean_deg,incl_max_deg\n");
    char vdir[1100];
    snprintf(vdir, sizeof vdir, "%s/vqf-broad", a->out_dir);
    int vqf_ok = mkdir(vdir, 0777) == 0 || errno == EEXIST;
    int have[BB_TRIALS_MAX] = {0};
    for (int i = 0; i < tr.n; i++) {
        sc.vqf[i] = -1.0;
        for (int j = 0; j < BB_METHODS; j++)
            sc.rms[i][j] = -1.0;
        trial_id(tr.name[i], sc.id[i], sizeof sc.id[i]);
    }
    for (int i = 0; i < tr.n; i++) {
        incl_trial t;
        char err[1400], id[16], path[1300];
        if (incl_trial_load(&t, dir, tr.name[i], err, sizeof err) != 0) {
            fprintf(stderr, "hmd-bench predict: %s: trial skipped\n", err);
            continue;
        }
        trial_id(t.name, id, sizeof id);
        for (size_t j = 0; j < BB_METHODS; j++) {
            incl_score s1;
            if (incl_trial_score(&t, fms[j], &s1) != 0)
                continue;
            sc.rms[i][j] = s1.rms_deg;
            double ns = bench_fusion_update_ns(t.s, t.n, fms[j], BB_COST_PASSES);
            fprintf(csv, "%s,%s,%.6g,%.6g,%.1f,%.6g,%.6g\n", fusion_method_name(fms[j]), id,
                    s1.rms_deg, s1.p99_deg, ns, s1.mean_deg, s1.max_deg);
            fprintf(stderr, "hmd-bench predict: BROAD %-2s %-13s inclination %.3f deg RMS, max %.2f, %.1f ns/update\n",
                    id, fusion_method_name(fms[j]), s1.rms_deg, s1.max_deg, ns);
        }
        snprintf(path, sizeof path, "%s/%s.csv", vdir, t.name);
        have[i] = vqf_ok && write_vqf_input(&t, path) == 0;
        incl_trial_free(&t);
    }
    run_vqf(a, vdir, &tr, have, csv, &sc);
    int rc = fclose(csv) == 0 ? 0 : 1;
    return write_vs_vqf(a, &tr, &sc, fms, BB_METHODS) | rc;
}
