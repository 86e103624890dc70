/* replay_pose6: the fused poses' CSV (contract in replay_pose6.h). */
#include "replay_pose6.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "api/api_poses6.h"

void replay_pose6_init(replay_pose6 *rp, FILE *csv, hmd_device *dev)
{
    *rp = (replay_pose6){.csv = csv};
    (void)api_poses6_record(dev, 1);
    if (csv)
        fprintf(csv, "t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,sigma\n");
}

void replay_pose6_drain(replay_pose6 *rp, hmd_device *dev)
{
    api_pose6 p[256];
    uint32_t n;
    while (api_poses6_read(dev, 256, &n, p) == HMD_SUCCESS && n > 0) {
        for (uint32_t i = 0; i < n; i++) {
            if (rp->keep && !rp->oom) {
                if (rp->n_pred == rp->cap_pred) {
                    size_t cap = rp->cap_pred ? 2 * rp->cap_pred : 4096;
                    replay_pose6_pred *np = realloc(rp->pred, cap * sizeof *np);
                    if (!np) {
                        rp->oom = 1;
                        continue;
                    }
                    rp->pred = np;
                    rp->cap_pred = cap;
                }
                replay_pose6_pred *d = &rp->pred[rp->n_pred++];
                d->ticks = p[i].ticks;
                memcpy(d->p, p[i].predicted_position_m, sizeof d->p);
            }
            if (!isfinite(p[i].position_sigma_m))
                continue; /* no light world yet: the neck model's */
            rp->rows++;
            rp->tracked += (p[i].flags & HMD_POSE_POSITION_TRACKED) != 0;
            rp->max_sigma_m = fmax(rp->max_sigma_m, p[i].position_sigma_m);
            if (rp->csv)
                fprintf(rp->csv, "%lld,%llu,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%.7f,%u,%.3e\n",
                        (long long)p[i].sample_ns, (unsigned long long)p[i].ticks, p[i].position_m[0],
                        p[i].position_m[1], p[i].position_m[2], p[i].orientation.w, p[i].orientation.x,
                        p[i].orientation.y, p[i].orientation.z, (unsigned)p[i].flags, p[i].position_sigma_m);
        }
    }
}

void replay_pose6_print(FILE *f, const replay_pose6 *rp)
{
    if (!rp->rows)
        return;
    fprintf(f, "pose 6-DoF   %llu fused poses (light + IMU), %.1f %% position-tracked, sigma max %.1f mm\n",
            (unsigned long long)rp->rows, 100.0 * (double)rp->tracked / (double)rp->rows, rp->max_sigma_m * 1e3);
}

void replay_pose6_keep_predicted(replay_pose6 *rp, hmd_device *dev, double horizon_s)
{
    rp->keep = 1;
    (void)api_poses6_set_horizon(dev, horizon_s);
}

int replay_pose6_predicted(const replay_pose6 *rp, size_t *cursor, uint64_t ticks, double p[3])
{
    while (*cursor < rp->n_pred && rp->pred[*cursor].ticks < ticks)
        (*cursor)++;
    if (*cursor >= rp->n_pred || rp->pred[*cursor].ticks != ticks)
        return 0;
    memcpy(p, rp->pred[*cursor].p, 3 * sizeof *p);
    return 1;
}

void replay_pose6_free(replay_pose6 *rp)
{
    free(rp->pred);
    rp->pred = NULL;
    rp->n_pred = rp->cap_pred = 0;
}
