/* The tracking calls: every decoded sample goes through the device's fusion
 * filter and predictor (driver/tracking); hmd_device_locate predicts from
 * the newest to the asked time on the host clock (api_timing.c's map). */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"
#include "api_struct.h"
#include "api_light.h"
#include "api_poses6.h"

_Static_assert((int)HMD_FUSION_ESKF == (int)FUSION_ESKF && (int)HMD_FUSION_GYRO == (int)FUSION_GYRO &&
                   (int)HMD_FUSION_MADGWICK == (int)FUSION_MADGWICK,
               "public fusion methods mirror driver/tracking");
_Static_assert((int)HMD_PREDICTOR_ADAPTIVE == (int)PREDICT_ADAPTIVE &&
                   (int)HMD_PREDICTOR_HOLD == (int)PREDICT_HOLD &&
                   (int)HMD_PREDICTOR_KALMAN == (int)PREDICT_KALMAN,
               "public predictors mirror driver/tracking");

void api_tracking_init(api_device *dev)
{
    const hmd_tracking_config *c = &dev->tracking_config;
    fusion_config fc = {.method = (fusion_method)c->fusion};
    predict_config pc = {.method = (predict_method)c->predictor};
    fusion_init(&dev->fusion, &fc);
    predict_init(&dev->predict, &pc);
    dev->neck = (neck_model){.disabled = c->neck_model_disabled,
                             .eye_above_pivot_m = c->eye_above_pivot_m,
                             .eye_forward_m = c->eye_forward_m};
    track6_init(&dev->track6, NULL);
    track6_ekf_init(&dev->track6_ekf, NULL);
    dev->fused_sample_ns = 0;
}

void api_tracking_on_sample(api_device *dev, const hmd_imu_sample *s)
{
    fusion_update(&dev->fusion, s);
    const fusion_state *st = fusion_get_state(&dev->fusion);
    predict_update(&dev->predict, st);
    if ((st->flags & FUSION_FLAG_VALID) && !(st->flags & FUSION_FLAG_SKIPPED))
        track6_imu(&dev->track6, s->ticks, st->q, st->omega_rad_s, s->acc_m_s2, s->flags);
    if (dev->tracking_config.position == HMD_POSITION_HITS)
        track6_ekf_imu(&dev->track6_ekf, s->ticks, s->gyro_rad_s, s->acc_m_s2, s->flags);
    dev->fused_sample_ns = s->sample_ns;
    if (st->flags & FUSION_FLAG_VALID)
        api_poses6_on_sample(dev, s->ticks, s->sample_ns);
}

void api_tracking_on_light(api_device *dev, uint64_t ticks, const double p_m[3], quat q)
{
    if (dev->tracking_config.position == HMD_POSITION_HITS) {
        lh_pose wh = {q, {p_m[0], p_m[1], p_m[2]}};
        (void)track6_ekf_seed(&dev->track6_ekf, ticks, &wh);
    } else {
        (void)track6_light(&dev->track6, ticks, p_m, q);
    }
}

void api_tracking_on_hit(api_device *dev, const lh_hit *hit, const lh_axis_cal *cal,
                         const lh_pose *world_from_station, const double s_head[3])
{
    if (dev->tracking_config.position == HMD_POSITION_HITS)
        (void)track6_ekf_hit(&dev->track6_ekf, hit, cal, world_from_station, s_head);
}

void api_tracking_pose_at(api_device *dev, double horizon_s, hmd_pose *out, track6_pose *t6)
{
    const fusion_state *st = fusion_get_state(&dev->fusion);
    out->sample_ns = dev->fused_sample_ns;
    quat q = predict_orientation(&dev->predict, horizon_s), q_ekf;
    if (dev->tracking_config.position == HMD_POSITION_HITS) {
        track6_ekf_get(&dev->track6_ekf, horizon_s, t6, &q_ekf);
        if (t6->have_world)
            q = q_ekf; /* its own orientation in the light world */
    } else {
        track6_get(&dev->track6, horizon_s, t6);
        q = quat_mul(t6->off_q, q);
    }
    out->orientation[0] = q.w;
    out->orientation[1] = q.x;
    out->orientation[2] = q.y;
    out->orientation[3] = q.z;
    if (t6->have_world)
        memcpy(out->position_m, t6->position_m, sizeof out->position_m);
    else
        neck_position(&dev->neck, q, out->position_m);
    quat_rotate(q, st->omega_rad_s, out->angular_velocity_rad_s);
    out->flags = HMD_POSE_VALID | HMD_POSE_POSITION_VALID;
    if (t6->tracked)
        out->flags |= HMD_POSE_POSITION_TRACKED;
    if (st->flags & FUSION_FLAG_TILT)
        out->flags |= HMD_POSE_TRACKED;
    if (horizon_s > 0)
        out->flags |= HMD_POSE_PREDICTED;
    if (st->flags & FUSION_FLAG_DEGRADED)
        out->flags |= HMD_POSE_DEGRADED;
}

/* The standing start's eyes above the floor (hmd_pose_ext.floor_y_m): nominal,
 * as nothing in the data measures the floor (the stations hang at any
 * height); a re-level moves the start, and the floor with it. */
#define API_NOMINAL_EYE_HEIGHT_M 1.65

/* hmd_pose_ext got its size in 0.1, ending at covered_max_xz_m. */
static const api_struct_layout api_pose_ext_layout = API_STRUCT_LAYOUT(hmd_pose_ext, covered_max_xz_m, "0.1");

/* Writes ext by the library-filled rule (api_struct.h); its size was
 * checked before the pose was computed, so this cannot refuse. */
static hmd_result locate_ext(api_device *dev, hmd_pose_ext *ext, const track6_pose *t6)
{
    if (!ext)
        return HMD_SUCCESS;
    hmd_pose_ext e = {.size = sizeof e, .world_generation = t6->world_gen, .position_sigma_m = NAN,
                      .floor_y_m = NAN, .world_change_orientation = {1, 0, 0, 0}};
    if (t6->have_world) {
        e.position_sigma_m = t6->position_sigma_m;
        memcpy(e.velocity_m_s, t6->velocity_m_s, sizeof e.velocity_m_s);
        e.floor_y_m = api_light_start_y(dev) - API_NOMINAL_EYE_HEIGHT_M;
        api_light_world_change(dev, &e);
        memcpy(e.covered_min_xz_m, t6->min_xz, sizeof e.covered_min_xz_m);
        memcpy(e.covered_max_xz_m, t6->max_xz, sizeof e.covered_max_xz_m);
    }
    return api_struct_out(dev->ctx, "hmd_device_locate_ext", &api_pose_ext_layout, ext, &e);
}

static const api_struct_layout api_tracking_config_layout = API_STRUCT_LAYOUT(hmd_tracking_config, eye_forward_m, "0.2");

static hmd_result api_locked_device_set_tracking(api_device *dev, const hmd_tracking_config *config)
{
    hmd_tracking_config c = {.size = sizeof c};
    if (config) {
        hmd_result r = api_struct_in(dev->ctx, "set_tracking", &api_tracking_config_layout, config, &c);
        if (r != HMD_SUCCESS)
            return r;
    }
    if ((unsigned)c.fusion > (unsigned)HMD_FUSION_ESKF ||
        (unsigned)c.predictor > (unsigned)HMD_PREDICTOR_ADAPTIVE || (unsigned)c.position > (unsigned)HMD_POSITION_HITS)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "set_tracking: unknown fusion method %d, predictor %d or position method %d", (int)c.fusion,
                        (int)c.predictor, (int)c.position);
    if (!isfinite(c.eye_above_pivot_m) || !isfinite(c.eye_forward_m) ||
        fabs(c.eye_above_pivot_m) > 1 || fabs(c.eye_forward_m) > 1)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "set_tracking: neck offsets must be finite and within 1 m");
    dev->tracking_config = c;
    api_tracking_init(dev);
    return HMD_SUCCESS;
}

hmd_result hmd_device_set_tracking(hmd_device *handle, const hmd_tracking_config *config)
{
    API_DEVICE_LOCKED(handle, api_locked_device_set_tracking(dev, config));
}

static hmd_result api_locked_device_locate(api_device *dev, int64_t at_ns, hmd_pose *out, hmd_pose_ext *ext)
{
    if (!out)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "locate: NULL output");
    if (ext) { /* a refused size is refused before anything is written */
        hmd_pose_ext blank = {.size = sizeof blank};
        hmd_result r = api_struct_out(dev->ctx, "hmd_device_locate_ext", &api_pose_ext_layout, ext, &blank);
        if (r != HMD_SUCCESS)
            return r;
    }
    api_device_pump_pending(dev);
    memset(out, 0, sizeof *out);
    const fusion_state *st = fusion_get_state(&dev->fusion);
    int have = (st->flags & FUSION_FLAG_VALID) != 0;
    /* Both are >= 0 here, so the difference cannot overflow. */
    int64_t ref = have && dev->fused_sample_ns > 0 ? dev->fused_sample_ns : 0;
    if (at_ns < 0 || (have && llabs(at_ns - ref) > API_TIME_RANGE_NS))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "locate: at_ns %lld is outside %lld..%lld (0 or more, and within an hour of "
                        "the newest sample)",
                        (long long)at_ns, (long long)(have && ref > API_TIME_RANGE_NS ? ref - API_TIME_RANGE_NS : 0),
                        (long long)(have ? ref + API_TIME_RANGE_NS : INT64_MAX));
    out->time_ns = at_ns;
    out->orientation[0] = 1;
    track6_pose t6 = {0};
    if (!have)
        return locate_ext(dev, ext, &t6);
    /* The predictor clamps to [0, 1] s: a pose asked for before the newest
     * sample is that sample's (we do not keep history to look back). */
    api_tracking_pose_at(dev, (double)(at_ns - dev->fused_sample_ns) * 1e-9, out, &t6);
    return locate_ext(dev, ext, &t6);
}

hmd_result hmd_device_locate(hmd_device *handle, int64_t at_ns, hmd_pose *out)
{
    API_DEVICE_LOCKED(handle, api_locked_device_locate(dev, at_ns, out, NULL));
}

hmd_result hmd_device_locate_ext(hmd_device *handle, int64_t at_ns, hmd_pose *out, hmd_pose_ext *ext)
{
    API_DEVICE_LOCKED(handle, api_locked_device_locate(dev, at_ns, out, ext));
}

static hmd_result api_locked_device_locate_from_now(api_device *dev, double seconds, hmd_pose *out)
{
    if (!isfinite(seconds) || fabs(seconds) > 10)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "locate_from_now: %g s is not within 10 s of now", seconds);
    api_device_pump_pending(dev);
    return api_locked_device_locate(dev, api_device_now_ns(dev) + (int64_t)llround(seconds * 1e9), out, NULL);
}

hmd_result hmd_device_locate_from_now(hmd_device *handle, double seconds, hmd_pose *out)
{
    API_DEVICE_LOCKED(handle, api_locked_device_locate_from_now(dev, seconds, out));
}
