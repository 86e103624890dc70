/*
 * api_poses6: for libhmd's own tools (not installed): the fused 6-DoF pose
 * after every IMU sample, kept in a queue once a tool asks for it (the
 * public hmd_device_locate gives only the newest). hmd-replay --poses and
 * hmd-bench tracking6 read it.
 *
 * Thread rules: the accessors take the device lock; api_poses6_on_sample
 * is called with it held (the pump's hook).
 */
#ifndef HMD_API_POSES6_H
#define HMD_API_POSES6_H

#include "hmd/hmd.h"
#include "tracking/quat.h"

typedef struct api_device api_device;

typedef struct api_pose6 {
    uint64_t ticks;
    int64_t sample_ns;
    double position_m[3];  /* as hmd_pose */
    quat orientation;
    uint32_t flags;        /* HMD_POSE_* */
    double position_sigma_m; /* NAN without a light world */
    double predicted_position_m[3]; /* for sample_ns + the horizon (api_poses6_set_horizon) */
} api_pose6;

/* on 1: start keeping poses (from the next sample); 0: stop, drop them. */
hmd_result api_poses6_record(hmd_device *handle, int on);
/* The horizon of predicted_position_m, 0..1 s (default 0). */
hmd_result api_poses6_set_horizon(hmd_device *handle, double horizon_s);
hmd_result api_poses6_read(hmd_device *handle, uint32_t cap, uint32_t *count_out, api_pose6 *out);
void api_poses6_on_sample(api_device *dev, uint64_t ticks, int64_t sample_ns);
void api_poses6_free(api_device *dev);

#endif
