/* lh_truth: a synthetic capture's truth and light poses scored against it
 * (contract in lh_truth.h). */
#include "lh_truth.h"

#include "lighthouse/lh_linalg.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int lh_truth_read(const char *path, lh_truth *out)
{
    memset(out, 0, sizeof *out);
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    size_t cap = 16384;
    lh_truth_row *t = malloc(cap * sizeof *t);
    char line[4096];
    size_t n = 0;
    while (t && fgets(line, sizeof line, f)) {
        if (strncmp(line, "imu,", 4) != 0)
            continue;
        double v[40];
        int k = 0;
        for (char *tok = strtok(line, ","); tok && k < 40; tok = strtok(NULL, ","))
            v[k++] = strtod(tok, NULL);
        if (k < 35) /* 35 fields in all, pos the last three */
            continue;
        if (n == cap) {
            lh_truth_row *g = realloc(t, 2 * cap * sizeof *t);
            if (!g)
                break;
            t = g;
            cap *= 2;
        }
        /* kind,seq,ticks_unwrapped,device_t_ns,host_arrival_ns,qw,qx,qy,qz, ... ,pos_x,pos_y,pos_z */
        t[n++] = (lh_truth_row){(uint64_t)v[2], {v[5], v[6], v[7], v[8]}, {v[k - 3], v[k - 2], v[k - 1]}};
    }
    fclose(f);
    if (!t || n == 0) {
        free(t);
        return -1;
    }
    out->row = t;
    out->n = n;
    return 0;
}

void lh_truth_free(lh_truth *t)
{
    free(t->row);
    memset(t, 0, sizeof *t);
}

int lh_truth_at(const lh_truth *tr, uint64_t ticks, lh_pose *out)
{
    const lh_truth_row *t = tr->row;
    size_t n = tr->n;
    if (n < 2 || ticks < t[0].ticks || ticks > t[n - 1].ticks)
        return -1;
    size_t lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (t[mid].ticks <= ticks)
            lo = mid;
        else
            hi = mid;
    }
    double u = t[hi].ticks > t[lo].ticks ? (double)(ticks - t[lo].ticks) / (double)(t[hi].ticks - t[lo].ticks) : 0;
    out->q = quat_slerp(t[lo].q, t[hi].q, u);
    for (int k = 0; k < 3; k++)
        out->p[k] = t[lo].p[k] + u * (t[hi].p[k] - t[lo].p[k]);
    return 0;
}

static int cmp_dbl(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void rms_p99_max(double *v, size_t n, double *rms, double *p99, double *max)
{
    double ss = 0;
    for (size_t i = 0; i < n; i++)
        ss += v[i] * v[i];
    qsort(v, n, sizeof *v, cmp_dbl);
    *rms = n ? sqrt(ss / (double)n) : NAN;
    *p99 = n ? v[(size_t)(0.99 * (double)(n - 1))] : NAN;
    *max = n ? v[n - 1] : NAN;
}

void lh_truth_score(const lh_truth *t, const lh_pose *poses, const uint64_t *ticks, size_t n, double skip_s,
                    int by_positions, lh_truth_errors *out)
{
    *out = (lh_truth_errors){0, NAN, NAN, NAN, NAN, NAN};
    lh_pose *mine = malloc((n ? n : 1) * sizeof *mine), *tru = malloc((n ? n : 1) * sizeof *tru);
    size_t m = 0;
    for (size_t i = 0; mine && tru && i < n; i++) {
        if (ticks[i] < ticks[0] + (uint64_t)(skip_s * 48e6) || lh_truth_at(t, ticks[i], &tru[m]) != 0)
            continue;
        mine[m++] = poses[i];
    }
    if (m > 10) {
        /* Kabsch: the rotation nearest to sum (truth - its mean)(pose - its
         * mean)^T; else, or where the track is too flat for one, the mean
         * rotation */
        double ct[3] = {0, 0, 0}, cm[3] = {0, 0, 0}, cov[9] = {0};
        for (size_t i = 0; i < m; i++)
            for (int k = 0; k < 3; k++) {
                ct[k] += tru[i].p[k] / (double)m;
                cm[k] += mine[i].p[k] / (double)m;
            }
        for (size_t i = 0; i < m; i++)
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++)
                    cov[a * 3 + b] += (tru[i].p[a] - ct[a]) * (mine[i].p[b] - cm[b]);
        lh_pose W = {{1, 0, 0, 0}, {0, 0, 0}};
        if (!by_positions || lh_nearest_rotation(cov, &W.q) != 0) {
            quat sum = {0, 0, 0, 0}, ref = quat_mul(tru[0].q, quat_conj(mine[0].q));
            for (size_t i = 0; i < m; i++) {
                quat d = quat_mul(tru[i].q, quat_conj(mine[i].q));
                if (d.w * ref.w + d.x * ref.x + d.y * ref.y + d.z * ref.z < 0)
                    d = (quat){-d.w, -d.x, -d.y, -d.z};
                sum = (quat){sum.w + d.w, sum.x + d.x, sum.y + d.y, sum.z + d.z};
            }
            W.q = quat_normalize(sum);
        }
        double off[3] = {0, 0, 0}, r[3];
        for (size_t i = 0; i < m; i++) {
            lh_pose_apply(&W, mine[i].p, r);
            for (int k = 0; k < 3; k++)
                off[k] += (tru[i].p[k] - r[k]) / (double)m;
        }
        memcpy(W.p, off, sizeof off);
        double *pe = malloc(2 * m * sizeof *pe), *ae = pe ? pe + m : NULL;
        for (size_t i = 0; pe && i < m; i++) {
            lh_pose a = lh_pose_compose(&W, &mine[i]);
            pe[i] = 1000 * sqrt(pow(a.p[0] - tru[i].p[0], 2) + pow(a.p[1] - tru[i].p[1], 2) +
                                pow(a.p[2] - tru[i].p[2], 2));
            ae[i] = quat_angle_between(a.q, tru[i].q) * 180 / M_PI;
        }
        if (pe) {
            double dmax;
            out->n = m;
            rms_p99_max(pe, m, &out->rms_mm, &out->p99_mm, &out->max_mm);
            rms_p99_max(ae, m, &out->rms_deg, &out->p99_deg, &dmax);
            free(pe);
        }
    }
    free(mine);
    free(tru);
}
