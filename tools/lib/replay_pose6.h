/*
 * replay_pose6: hmd-replay --poses: the fused 6-DoF pose (light + IMU,
 * driver/tracking/track6.h) after every IMU sample once the light has made
 * a world: t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,sigma (metres, headset to
 * the lighthouse world; flags HMD_POSE_*; sigma the position's std in
 * metres). The same first ten columns as --light-poses, so the scorers read
 * either. Plus a summary line: rows, rows tracked, largest sigma. For
 * --predict --csv it keeps each sample's predicted position.
 */
#ifndef HMD_REPLAY_POSE6_H
#define HMD_REPLAY_POSE6_H

#include <stdint.h>
#include <stdio.h>

#include "hmd/hmd.h"

typedef struct replay_pose6_pred {
    uint64_t ticks;
    double p[3];
} replay_pose6_pred;

typedef struct replay_pose6 {
    FILE *csv; /* NULL: no rows written, the summary still counts */
    uint64_t rows, tracked;
    double max_sigma_m;
    /* with a horizon: every sample's predicted position, for --predict --csv */
    replay_pose6_pred *pred;
    size_t n_pred, cap_pred;
    int keep, oom;
} replay_pose6;

/* Starts the device's recording; writes the header when csv is not NULL. */
void replay_pose6_init(replay_pose6 *rp, FILE *csv, hmd_device *dev);
void replay_pose6_drain(replay_pose6 *rp, hmd_device *dev);
/* Keep every sample's position predicted horizon_s ahead (call after init). */
void replay_pose6_keep_predicted(replay_pose6 *rp, hmd_device *dev, double horizon_s);
/* The predicted position of the sample at ticks (samples asked in order);
 * 0 when there is none. */
int replay_pose6_predicted(const replay_pose6 *rp, size_t *cursor, uint64_t ticks, double p[3]);
void replay_pose6_free(replay_pose6 *rp);
void replay_pose6_print(FILE *f, const replay_pose6 *rp);

#endif
