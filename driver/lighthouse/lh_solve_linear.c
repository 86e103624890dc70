/* lh_solve_linear: the closed-form cold start, a DLT on the hits' planes
 * (contract in lh_solve.h). */
#include <math.h>
#include <string.h>

#include "lighthouse/lh_linalg.h"
#include "lighthouse/lh_solve.h"

int lh_hit_plane(int gen, int axis, double a, double n[3])
{
    if (axis != 0 && axis != 1)
        return -1;
    if (gen == LH_GEN1) {
        /* axis 0: tan a = x / z; axis 1: tan a = -y / z */
        if (axis == 0) {
            n[0] = cos(a), n[1] = 0.0, n[2] = -sin(a);
        } else {
            n[0] = 0.0, n[1] = cos(a), n[2] = sin(a);
        }
        return 0;
    }
    if (gen == LH_GEN2) {
        /* With th = a + pi/2 the nominal model says Z cos th - X sin th =
         * tan(A) Y, (X, Y, Z) = (x, y, -z). */
        double th = a + M_PI_2, ta = tan(axis ? -M_PI / 6.0 : M_PI / 6.0);
        double v[3] = {-sin(th), -ta, -cos(th)};
        double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        for (int i = 0; i < 3; i++)
            n[i] = v[i] / len;
        return 0;
    }
    return -1;
}

int lh_solve_linear_station(const lh_sensor_model *model, int gen, const lh_hit *hits, int n,
                            int station, const lh_axis_cal cal[2], lh_pose *station_from_head)
{
    if (!model || !hits || !station_from_head || n <= 0)
        return -1;
    if (n > LH_SOLVE_MAX_HITS)
        n = LH_SOLVE_MAX_HITS;
    /* Centre the sensors used (conditioning: the R and t columns then have
     * comparable scale and are decoupled). */
    double c[3] = {0, 0, 0};
    int m = 0, per_axis[2] = {0, 0};
    for (int i = 0; i < n; i++) {
        const lh_hit *h = &hits[i];
        if (h->station != station || h->sensor >= model->count || h->axis > 1)
            continue;
        for (int k = 0; k < 3; k++)
            c[k] += model->pos_m[h->sensor][k];
        m++;
        per_axis[h->axis]++;
    }
    /* LH1: each axis's planes leave one direction free: both are needed. */
    if (m < 11 || (gen == LH_GEN1 && (per_axis[0] < 3 || per_axis[1] < 3)))
        return -1;
    for (int k = 0; k < 3; k++)
        c[k] /= m;
    double ata[144];
    memset(ata, 0, sizeof ata);
    for (int i = 0; i < n; i++) {
        const lh_hit *h = &hits[i];
        if (h->station != station || h->sensor >= model->count || h->axis > 1)
            continue;
        double nv[3], row[12];
        double a = h->angle_rad + (cal ? cal[h->axis].phase : 0.0);
        if (lh_hit_plane(gen, h->axis, a, nv) != 0)
            return -1;
        const double *p = model->pos_m[h->sensor];
        double s[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        for (int r = 0; r < 3; r++) {
            for (int k = 0; k < 3; k++)
                row[r * 3 + k] = nv[r] * s[k];
            row[9 + r] = nv[r];
        }
        for (int r = 0; r < 12; r++)
            for (int k = r; k < 12; k++)
                ata[r * 12 + k] += row[r] * row[k];
    }
    for (int r = 0; r < 12; r++)
        for (int k = 0; k < r; k++)
            ata[r * 12 + k] = ata[k * 12 + r];
    double v[12];
    if (!isfinite(lh_sym_min_eigvec(12, ata, v)))
        return -1;
    double d = v[0] * (v[4] * v[8] - v[5] * v[7]) - v[1] * (v[3] * v[8] - v[5] * v[6]) +
               v[2] * (v[3] * v[7] - v[4] * v[6]);
    if (!(fabs(d) > 1e-300))
        return -1;
    double scale = cbrt(d); /* negative d: the sign flips with it */
    for (int i = 0; i < 12; i++)
        v[i] /= scale;
    quat q;
    if (lh_nearest_rotation(v, &q) != 0)
        return -1;
    /* t' = t + R c was solved for the centred sensors */
    double rc[3];
    quat_rotate_unit(q, c, rc);
    station_from_head->q = q;
    for (int k = 0; k < 3; k++)
        station_from_head->p[k] = v[9 + k] - rc[k];
    /* Planes through the station do not tell front from back; the headset
     * is in front (z < 0) or the geometry was degenerate. */
    return station_from_head->p[2] < 0.0 ? 0 : -1;
}
