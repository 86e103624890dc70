/* api_poses6: the fused pose per IMU sample for the tools (contract in
 * api_poses6.h). */
#include "api_poses6.h"

#include <math.h>
#include <stdlib.h>

#include "api_internal.h"

void api_poses6_free(api_device *dev)
{
    if (!dev->poses6)
        return;
    api_queue_free(dev->poses6);
    free(dev->poses6);
    dev->poses6 = NULL;
}

void api_poses6_on_sample(api_device *dev, uint64_t ticks, int64_t sample_ns)
{
    if (!dev->poses6)
        return;
    hmd_pose p = {0};
    track6_pose t6;
    api_tracking_pose_at(dev, 0, &p, &t6);
    api_pose6 e = {.ticks = ticks, .sample_ns = sample_ns, .flags = p.flags,
                   .orientation = {p.orientation[0], p.orientation[1], p.orientation[2], p.orientation[3]},
                   .position_sigma_m = t6.have_world ? t6.position_sigma_m : NAN};
    for (int k = 0; k < 3; k++)
        e.position_m[k] = e.predicted_position_m[k] = p.position_m[k];
    if (dev->poses6_horizon_s > 0) {
        api_tracking_pose_at(dev, dev->poses6_horizon_s, &p, &t6);
        for (int k = 0; k < 3; k++)
            e.predicted_position_m[k] = p.position_m[k];
    }
    (void)api_queue_push(dev->poses6, &e); /* out of memory: the row is lost */
}

static hmd_result locked_record(api_device *dev, int on)
{
    if (!on) {
        api_poses6_free(dev);
        return HMD_SUCCESS;
    }
    if (dev->poses6)
        return HMD_SUCCESS;
    dev->poses6 = malloc(sizeof *dev->poses6);
    if (!dev->poses6 || api_queue_init(dev->poses6, sizeof(api_pose6), 4096) != 0) {
        free(dev->poses6);
        dev->poses6 = NULL;
        return api_fail(dev->ctx, HMD_ERROR_OUT_OF_MEMORY, "api_poses6_record: out of memory");
    }
    return HMD_SUCCESS;
}

hmd_result api_poses6_record(hmd_device *handle, int on)
{
    API_DEVICE_LOCKED(handle, locked_record(dev, on));
}

static hmd_result locked_set_horizon(api_device *dev, double h)
{
    if (!(h >= 0 && h <= 1))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "api_poses6_set_horizon: %g s is not within 0..1 s", h);
    dev->poses6_horizon_s = h;
    return HMD_SUCCESS;
}

hmd_result api_poses6_set_horizon(hmd_device *handle, double horizon_s)
{
    API_DEVICE_LOCKED(handle, locked_set_horizon(dev, horizon_s));
}

static hmd_result locked_read(api_device *dev, uint32_t cap, uint32_t *count_out, api_pose6 *out)
{
    if (!count_out || (cap && !out))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "api_poses6_read: NULL argument");
    *count_out = dev->poses6 ? (uint32_t)api_queue_pop(dev->poses6, out, cap) : 0;
    return HMD_SUCCESS;
}

hmd_result api_poses6_read(hmd_device *handle, uint32_t cap, uint32_t *count_out, api_pose6 *out)
{
    API_DEVICE_LOCKED(handle, locked_read(dev, cap, count_out, out));
}
