/* Pose algebra on XrPosef (quaternion x, y, z, w; metres). */
#ifndef HMD_XR_MATH_H
#define HMD_XR_MATH_H

#include <math.h>

#include <openxr/openxr.h>

static inline XrQuaternionf xr_quat_mul(XrQuaternionf a, XrQuaternionf b)
{
    XrQuaternionf r = {
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    };
    return r;
}

static inline XrVector3f xr_quat_rotate(XrQuaternionf q, XrVector3f v)
{
    XrQuaternionf p = {v.x, v.y, v.z, 0}, c = {-q.x, -q.y, -q.z, q.w};
    XrQuaternionf r = xr_quat_mul(xr_quat_mul(q, p), c);
    XrVector3f o = {r.x, r.y, r.z};
    return o;
}

/* a then b: the pose b (given in a's frame) in a's parent frame. */
static inline XrPosef xr_pose_mul(XrPosef a, XrPosef b)
{
    XrPosef r;
    r.orientation = xr_quat_mul(a.orientation, b.orientation);
    XrVector3f t = xr_quat_rotate(a.orientation, b.position);
    r.position.x = a.position.x + t.x;
    r.position.y = a.position.y + t.y;
    r.position.z = a.position.z + t.z;
    return r;
}

static inline XrPosef xr_pose_inv(XrPosef a)
{
    XrPosef r;
    r.orientation.x = -a.orientation.x;
    r.orientation.y = -a.orientation.y;
    r.orientation.z = -a.orientation.z;
    r.orientation.w = a.orientation.w;
    XrVector3f t = xr_quat_rotate(r.orientation, a.position);
    r.position.x = -t.x;
    r.position.y = -t.y;
    r.position.z = -t.z;
    return r;
}

static inline XrPosef xr_pose_identity(void)
{
    XrPosef p = {{0, 0, 0, 1}, {0, 0, 0}};
    return p;
}

/* Unit length within tolerance (the spec's XR_ERROR_POSE_INVALID test). */
static inline int xr_quat_valid(XrQuaternionf q)
{
    float n = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    return isfinite(n) && fabsf(n - 1.0f) < 0.01f;
}

/* Rotation matrix (row-major 3x3) -> quaternion. */
static inline XrQuaternionf xr_quat_from_matrix(const double m[3][4])
{
    double tr = m[0][0] + m[1][1] + m[2][2], x, y, z, w;
    if (tr > 0) {
        double s = sqrt(tr + 1.0) * 2;
        w = 0.25 * s;
        x = (m[2][1] - m[1][2]) / s;
        y = (m[0][2] - m[2][0]) / s;
        z = (m[1][0] - m[0][1]) / s;
    } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
        double s = sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2;
        w = (m[2][1] - m[1][2]) / s;
        x = 0.25 * s;
        y = (m[0][1] + m[1][0]) / s;
        z = (m[0][2] + m[2][0]) / s;
    } else if (m[1][1] > m[2][2]) {
        double s = sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2;
        w = (m[0][2] - m[2][0]) / s;
        x = (m[0][1] + m[1][0]) / s;
        y = 0.25 * s;
        z = (m[1][2] + m[2][1]) / s;
    } else {
        double s = sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2;
        w = (m[1][0] - m[0][1]) / s;
        x = (m[0][2] + m[2][0]) / s;
        y = (m[1][2] + m[2][1]) / s;
        z = 0.25 * s;
    }
    double n = sqrt(x * x + y * y + z * z + w * w);
    XrQuaternionf q = {(float)(x / n), (float)(y / n), (float)(z / n), (float)(w / n)};
    return q;
}

#endif
