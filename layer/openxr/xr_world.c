/* xr_world: LOCAL and STAGE against the device's world (contract in xr_world.h). */
#include "xr_world.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "xr_internal.h"
#include "xr_math.h"

#define BOUNDS_MIN_M 0.1f

void xr_world_init(xr_world *w)
{
    memset(w, 0, sizeof *w);
    w->local_in_world = xr_pose_identity();
    w->stage_in_world = xr_pose_identity();
    w->stage_in_world.position.y = -XR_WORLD_EYE_HEIGHT_M;
}

static void change_pending(xr_instance *inst, XrSession session, XrReferenceSpaceType type, XrTime t,
                           XrPosef prev_in_new)
{
    XrEventDataReferenceSpaceChangePending e = {.type = XR_TYPE_EVENT_DATA_REFERENCE_SPACE_CHANGE_PENDING,
                                                .session = session,
                                                .referenceSpaceType = type,
                                                .changeTime = t,
                                                .poseValid = XR_TRUE,
                                                .poseInPreviousSpace = prev_in_new};
    xr_push_event(inst, &e, sizeof e);
}

/* pose with its orientation reduced to its yaw (gravity-aligned) */
static XrPosef yaw_only(XrPosef p)
{
    XrQuaternionf q = p.orientation;
    float yaw = atan2f(2.0f * (q.w * q.y + q.x * q.z), 1.0f - 2.0f * (q.x * q.x + q.y * q.y));
    p.orientation = (XrQuaternionf){0, sinf(yaw / 2), 0, cosf(yaw / 2)};
    return p;
}

/* The transform of the change to ext's generation when the device knows it
 * (a re-level), new world from old; 0 when it does not. */
static int known_change(const hmd_pose_ext *ext, XrPosef *T)
{
    if (ext->size < offsetof(hmd_pose_ext, world_change_position_m) + sizeof ext->world_change_position_m ||
        ext->world_change_generation != ext->world_generation)
        return 0;
    const double *q = ext->world_change_orientation, *p = ext->world_change_position_m;
    *T = (XrPosef){{(float)q[1], (float)q[2], (float)q[3], (float)q[0]}, {(float)p[0], (float)p[1], (float)p[2]}};
    return 1;
}

void xr_world_update(xr_world *w, xr_instance *inst, XrSession session, XrTime t, const hmd_pose_ext *ext,
                     XrPosef *head)
{
    if (ext->world_generation != w->gen && ext->world_generation > 0) {
        XrPosef old_local = w->local_in_world, old_stage = w->stage_in_world, T, old_from_new = xr_pose_identity();
        int carried = w->gen > 0 && known_change(ext, &T);
        if (carried) {
            old_from_new = xr_pose_inv(T);
            /* the world turned level about the head: LOCAL and STAGE stay
             * where they are in the room, gravity-aligned in the new world */
            w->local_in_world = yaw_only(xr_pose_mul(T, old_local));
            w->stage_in_world = yaw_only(xr_pose_mul(T, old_stage));
        } else {
            /* LOCAL: the head's position and yaw, gravity-aligned */
            w->local_in_world = yaw_only(*head);
            w->stage_in_world = xr_pose_identity();
            w->stage_in_world.position.y =
                isfinite(ext->floor_y_m) ? (float)ext->floor_y_m : -XR_WORLD_EYE_HEIGHT_M;
        }
        /* the new space's origin seen from the old one (through the
         * change where it is known; else the device's world itself moved,
         * and this is the best the runtime knows) */
        change_pending(inst, session, XR_REFERENCE_SPACE_TYPE_LOCAL, t,
                       xr_pose_mul(xr_pose_inv(old_local), xr_pose_mul(old_from_new, w->local_in_world)));
        change_pending(inst, session, XR_REFERENCE_SPACE_TYPE_STAGE, t,
                       xr_pose_mul(xr_pose_inv(old_stage), xr_pose_mul(old_from_new, w->stage_in_world)));
        w->gen = ext->world_generation;
        w->have_head = w->have_head && carried; /* the head's range in LOCAL holds where LOCAL stayed */
    }
    if (ext->world_generation > 0) {
        w->bounds_x = (float)(ext->covered_max_xz_m[0] - ext->covered_min_xz_m[0]);
        w->bounds_z = (float)(ext->covered_max_xz_m[1] - ext->covered_min_xz_m[1]);
    }
    *head = xr_pose_mul(xr_pose_inv(w->local_in_world), *head);
    const float p[3] = {head->position.x, head->position.y, head->position.z};
    for (int k = 0; k < 3; k++) {
        if (!w->have_head || p[k] < w->head_min[k])
            w->head_min[k] = p[k];
        if (!w->have_head || p[k] > w->head_max[k])
            w->head_max[k] = p[k];
    }
    w->have_head = 1;
}

XrPosef xr_world_stage_in_local(const xr_world *w)
{
    return xr_pose_mul(xr_pose_inv(w->local_in_world), w->stage_in_world);
}

XrResult xr_world_bounds(const xr_world *w, XrExtent2Df *bounds)
{
    bounds->width = 0;
    bounds->height = 0;
    if (w->gen == 0 || !(w->bounds_x >= BOUNDS_MIN_M && w->bounds_z >= BOUNDS_MIN_M))
        return XR_SPACE_BOUNDS_UNAVAILABLE;
    bounds->width = w->bounds_x;
    bounds->height = w->bounds_z;
    return XR_SUCCESS;
}
