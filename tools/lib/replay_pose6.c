/* replay_pose6: the fused poses' CSV (contract in replay_pose6.h). */
#include "replay_pose6.h"

#include <math.h>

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
