/*
 * replay_pose6: hmd-replay --poses: the fused 6-DoF pose (light + IMU,
 * driver/tracking/track6.h) after every IMU sample once the light has made
 * a world: t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,sigma (metres, headset to
 * the lighthouse world; flags HMD_POSE_*; sigma the position's std in
 * metres). The same first ten columns as --light-poses, so the scorers read
 * either. Plus a summary line: rows, rows tracked, largest sigma.
 */
#ifndef HMD_REPLAY_POSE6_H
#define HMD_REPLAY_POSE6_H

#include <stdint.h>
#include <stdio.h>

#include "hmd/hmd.h"

typedef struct replay_pose6 {
    FILE *csv; /* NULL: no rows written, the summary still counts */
    uint64_t rows, tracked;
    double max_sigma_m;
} replay_pose6;

/* Starts the device's recording; writes the header when csv is not NULL. */
void replay_pose6_init(replay_pose6 *rp, FILE *csv, hmd_device *dev);
void replay_pose6_drain(replay_pose6 *rp, hmd_device *dev);
void replay_pose6_print(FILE *f, const replay_pose6 *rp);

#endif
