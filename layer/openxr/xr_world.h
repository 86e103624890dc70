/*
 * xr_world: LOCAL and STAGE against the device's world (hmd_pose_ext).
 *
 * Without light the device's world is the orientation's (yaw 0 at the first
 * sample, the neck model's position near 0): LOCAL is that world and STAGE
 * lies XR_WORLD_EYE_HEIGHT_M below it, as before. Once the lighthouses give
 * a world (world_generation > 0), and each time it is re-made, LOCAL is set
 * where the head is then (its position, its yaw; gravity-aligned, as the
 * spec asks of LOCAL at a session's start), STAGE is the lighthouse world's
 * floor (origin below the world's origin, the headset's start, at the
 * device's floor height) and a XrEventDataReferenceSpaceChangePending goes
 * out for each. A change whose transform the device gives (a re-level:
 * hmd_pose_ext.world_change_*) instead carries LOCAL and STAGE through it,
 * gravity-aligned again: they stay where they were in the room, so the
 * head does not jump in them (only its tilt, the error removed, changes). STAGE's bounds are the floor area the headset has covered
 * (xrGetReferenceSpaceBoundsRect), unavailable until it spans 0.1 m.
 * Thread rules: the app's calls (under XR_GUARD).
 */
#ifndef HMD_XR_WORLD_H
#define HMD_XR_WORLD_H

#include <stdint.h>

#include <openxr/openxr.h>

#include "hmd/hmd.h"

typedef struct xr_instance xr_instance;

#define XR_WORLD_EYE_HEIGHT_M 1.6f /* LOCAL's origin above STAGE's floor without light */

typedef struct xr_world {
    uint32_t gen;            /* the device's world_generation last seen */
    XrPosef local_in_world;  /* LOCAL's origin in the device's world */
    XrPosef stage_in_world;
    float bounds_x, bounds_z;/* covered extent, m */
    double head_min[3], head_max[3]; /* the head's range in LOCAL (stats) */
    int have_head;
} xr_world;

void xr_world_init(xr_world *w);
/* After each hmd_device_locate_ext: re-anchors LOCAL and STAGE when the
 * world changed (queuing the events on inst); converts the head pose from
 * the device's world into LOCAL. */
void xr_world_update(xr_world *w, xr_instance *inst, XrSession session, XrTime t, const hmd_pose_ext *ext,
                     XrPosef *head);
XrPosef xr_world_stage_in_local(const xr_world *w);
/* XR_SUCCESS or XR_SPACE_BOUNDS_UNAVAILABLE. */
XrResult xr_world_bounds(const xr_world *w, XrExtent2Df *bounds);

#endif
