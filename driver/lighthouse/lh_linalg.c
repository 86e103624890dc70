/* lh_linalg: small dense matrices for the solvers (contract in lh_linalg.h). */
#include "lighthouse/lh_linalg.h"

#include <math.h>
#include <string.h>

double lh_sym_min_eigvec(int n, double *a, double *v_out)
{
    if (n < 1 || n > LH_LINALG_MAX)
        return NAN;
    for (int i = 0; i < n * n; i++)
        if (!isfinite(a[i]))
            return NAN;
    double v[LH_LINALG_MAX * LH_LINALG_MAX];
    memset(v, 0, sizeof v);
    for (int i = 0; i < n; i++)
        v[i * n + i] = 1.0;
    for (int sweep = 0; sweep < 60; sweep++) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < n; i++) {
            diag += a[i * n + i] * a[i * n + i];
            for (int j = i + 1; j < n; j++)
                off += a[i * n + j] * a[i * n + j];
        }
        if (off <= 1e-30 * diag || off == 0.0)
            break;
        for (int p = 0; p < n; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = a[p * n + q];
                if (apq == 0.0)
                    continue;
                double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < n; k++) { /* columns p, q */
                    double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) { /* rows p, q */
                    double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for (int k = 0; k < n; k++) {
                    double vkp = v[k * n + p], vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
    }
    int best = 0;
    for (int i = 1; i < n; i++)
        if (a[i * n + i] < a[best * n + best])
            best = i;
    for (int k = 0; k < n; k++)
        v_out[k] = v[k * n + best];
    return a[best * n + best];
}

int lh_chol_factor(int n, double *a)
{
    for (int j = 0; j < n; j++) {
        double d = a[j * n + j];
        for (int k = 0; k < j; k++)
            d -= a[j * n + k] * a[j * n + k];
        if (!(d > 1e-300))
            return -1;
        d = sqrt(d);
        a[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double s = a[i * n + j];
            for (int k = 0; k < j; k++)
                s -= a[i * n + k] * a[j * n + k];
            a[i * n + j] = s / d;
        }
    }
    return 0;
}

void lh_chol_subst(int n, const double *l, double *b)
{
    for (int i = 0; i < n; i++) { /* L y = b */
        double s = b[i];
        for (int k = 0; k < i; k++)
            s -= l[i * n + k] * b[k];
        b[i] = s / l[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) { /* L^T x = y */
        double s = b[i];
        for (int k = i + 1; k < n; k++)
            s -= l[k * n + i] * b[k];
        b[i] = s / l[i * n + i];
    }
}

int lh_chol_solve(int n, double *a, double *b)
{
    if (n < 1 || n > LH_LINALG_MAX || lh_chol_factor(n, a) != 0)
        return -1;
    lh_chol_subst(n, a, b);
    return 0;
}

static double det3(const double m[9])
{
    return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
           m[2] * (m[3] * m[7] - m[4] * m[6]);
}

quat lh_quat_from_matrix(const double r[9])
{
    /* Shepperd: branch on the largest diagonal term for precision. */
    double tr = r[0] + r[4] + r[8];
    quat q;
    if (tr > 0) {
        double s = 2.0 * sqrt(1.0 + tr);
        q = (quat){0.25 * s, (r[7] - r[5]) / s, (r[2] - r[6]) / s, (r[3] - r[1]) / s};
    } else if (r[0] > r[4] && r[0] > r[8]) {
        double s = 2.0 * sqrt(1.0 + r[0] - r[4] - r[8]);
        q = (quat){(r[7] - r[5]) / s, 0.25 * s, (r[1] + r[3]) / s, (r[2] + r[6]) / s};
    } else if (r[4] > r[8]) {
        double s = 2.0 * sqrt(1.0 + r[4] - r[0] - r[8]);
        q = (quat){(r[2] - r[6]) / s, (r[1] + r[3]) / s, 0.25 * s, (r[5] + r[7]) / s};
    } else {
        double s = 2.0 * sqrt(1.0 + r[8] - r[0] - r[4]);
        q = (quat){(r[3] - r[1]) / s, (r[2] + r[6]) / s, (r[5] + r[7]) / s, 0.25 * s};
    }
    return quat_normalize(q);
}

int lh_nearest_rotation(const double m[9], quat *q_out)
{
    double x[9];
    memcpy(x, m, sizeof x);
    double d = det3(x);
    if (!(d > 0) || !isfinite(d))
        return -1;
    for (int it = 0; it < 30; it++) {
        /* x <- (x + x^-T) / 2; x^-T = cofactor(x) / det */
        d = det3(x);
        if (!(fabs(d) > 1e-300))
            return -1;
        double c[9] = {x[4] * x[8] - x[5] * x[7], x[5] * x[6] - x[3] * x[8], x[3] * x[7] - x[4] * x[6],
                       x[2] * x[7] - x[1] * x[8], x[0] * x[8] - x[2] * x[6], x[1] * x[6] - x[0] * x[7],
                       x[1] * x[5] - x[2] * x[4], x[2] * x[3] - x[0] * x[5], x[0] * x[4] - x[1] * x[3]};
        double change = 0.0;
        for (int i = 0; i < 9; i++) {
            double nx = 0.5 * (x[i] + c[i] / d);
            change += fabs(nx - x[i]);
            x[i] = nx;
        }
        if (change < 1e-15)
            break;
    }
    *q_out = lh_quat_from_matrix(x);
    return 0;
}
