/* The timing calls: the device's clock map and vsync estimate
 * (driver/timing) behind the public hmd_timing.h. */
#include <time.h>

#include "api_internal.h"
#include "api_struct.h"

void api_timing_init(api_device *dev)
{
    clock_init(&dev->clock, NULL);
    vsync_config vc = {.refresh_hz = dev->desc.info.refresh_hz,
                       .persistence_s = dev->desc.info.persistence_s};
    vsync_init(&dev->vsync, &vc);
}

void api_timing_on_vsync(api_device *dev, uint64_t ticks, int64_t arrival_ns)
{
    vsync_update(&dev->vsync, &dev->clock, ticks, arrival_ns);
}

int64_t api_device_now_ns(const api_device *dev)
{
    if (!dev->pacing_live)
        return dev->newest_arrival_ns;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* VSYNC_PHASE_UNKNOWN becomes the public HMD_PHASE_UNKNOWN; anything else
 * the estimator cannot answer (no clock yet) is HMD_ERROR_UNSUPPORTED. */
static hmd_result api_vsync_result(api_device *dev, int r, const char *what)
{
    if (r == VSYNC_OK)
        return HMD_SUCCESS;
    if (r == VSYNC_PHASE_UNKNOWN)
        return HMD_PHASE_UNKNOWN;
    return api_fail(dev->ctx, HMD_ERROR_UNSUPPORTED, "%s: no IMU sample yet to map the device clock",
                    what);
}

static hmd_result api_locked_device_time_since_last_vsync(api_device *dev, double *seconds, uint64_t *frame_id)
{
    if (!seconds || !frame_id)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "time_since_last_vsync: NULL output");
    api_device_pump_pending(dev);
    int64_t since_ns = 0;
    int r = vsync_at_host_ns(&dev->vsync, &dev->clock, api_device_now_ns(dev), frame_id, &since_ns);
    *seconds = (double)since_ns * 1e-9;
    return api_vsync_result(dev, r, "time_since_last_vsync");
}

hmd_result hmd_device_time_since_last_vsync(hmd_device *handle, double *seconds, uint64_t *frame_id)
{
    API_DEVICE_LOCKED(handle, api_locked_device_time_since_last_vsync(dev, seconds, frame_id));
}

/* The public range of a frame id: within API_FRAMES_RANGE of the frame at
 * "now" (hmd_timing.h), so the products and sums below stay far from
 * overflow. */
static hmd_result api_frame_in_range(api_device *dev, uint64_t frame_id, const char *what)
{
    uint64_t now_frame = 0;
    int64_t since_ns = 0;
    vsync_at_host_ns(&dev->vsync, &dev->clock, api_device_now_ns(dev), &now_frame, &since_ns);
    uint64_t lo = now_frame > API_FRAMES_RANGE ? now_frame - API_FRAMES_RANGE : 0;
    uint64_t hi = now_frame + API_FRAMES_RANGE;
    if (frame_id >= lo && frame_id <= hi)
        return HMD_SUCCESS;
    return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                    "%s: frame %llu is outside %llu..%llu (within %llu frames of the current frame %llu)",
                    what, (unsigned long long)frame_id, (unsigned long long)lo, (unsigned long long)hi,
                    (unsigned long long)API_FRAMES_RANGE, (unsigned long long)now_frame);
}

static hmd_result api_locked_device_predict_vsync(api_device *dev, uint64_t frame_id, int64_t *host_ns)
{
    if (!host_ns)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "predict_vsync: NULL output");
    hmd_result r = api_frame_in_range(dev, frame_id, "predict_vsync");
    if (r != HMD_SUCCESS)
        return r;
    return api_vsync_result(dev, vsync_predict_host_ns(&dev->vsync, &dev->clock, frame_id, host_ns),
                            "predict_vsync");
}

hmd_result hmd_device_predict_vsync(hmd_device *handle, uint64_t frame_id, int64_t *host_ns)
{
    API_DEVICE_LOCKED(handle, api_locked_device_predict_vsync(dev, frame_id, host_ns));
}

static hmd_result api_locked_device_photon_time(api_device *dev, uint64_t frame_id, int64_t *host_ns)
{
    if (!host_ns)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "photon_time: NULL output");
    hmd_result r = api_frame_in_range(dev, frame_id, "photon_time");
    if (r != HMD_SUCCESS)
        return r;
    return api_vsync_result(dev, vsync_photon_host_ns(&dev->vsync, &dev->clock, frame_id, host_ns),
                            "photon_time");
}

hmd_result hmd_device_photon_time(hmd_device *handle, uint64_t frame_id, int64_t *host_ns)
{
    API_DEVICE_LOCKED(handle, api_locked_device_photon_time(dev, frame_id, host_ns));
}

static hmd_result api_locked_device_ticks_to_host(api_device *dev, uint64_t ticks, int64_t *host_ns)
{
    if (!host_ns)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "ticks_to_host: NULL output");
    *host_ns = 0;
    if (!dev->clock.started)
        return api_fail(dev->ctx, HMD_ERROR_UNSUPPORTED, "ticks_to_host: no IMU sample yet");
    uint64_t ref = dev->clock.last_ticks;
    uint64_t lo = ref > API_TICKS_RANGE ? ref - API_TICKS_RANGE : 0;
    uint64_t hi = ref + API_TICKS_RANGE;
    if (ticks < lo || ticks > hi)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "ticks_to_host: ticks %llu are outside %llu..%llu (within an hour of the "
                        "newest sample's %llu)",
                        (unsigned long long)ticks, (unsigned long long)lo, (unsigned long long)hi,
                        (unsigned long long)ref);
    clock_to_host_ns(&dev->clock, ticks, host_ns);
    return HMD_SUCCESS;
}

hmd_result hmd_device_ticks_to_host(hmd_device *handle, uint64_t ticks, int64_t *host_ns)
{
    API_DEVICE_LOCKED(handle, api_locked_device_ticks_to_host(dev, ticks, host_ns));
}

static hmd_result api_locked_device_get_timing(api_device *dev, hmd_timing_info *out)
{
    if (!out)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "get_timing: NULL output");
    clock_status cs;
    vsync_status vs;
    clock_get_status(&dev->clock, &cs);
    vsync_get_status(&dev->vsync, &dev->clock, api_device_now_ns(dev), &vs);
    hmd_timing_info ti = {
        .refresh_hz = vs.refresh_hz,
        .nominal_refresh_hz = dev->desc.info.refresh_hz,
        .phase_known = vs.phase_known,
        .frame_id = vs.frame_id,
        .vsync_reports = vs.reports,
        .vsyncs_lost = vs.lost,
        .clock_skew_ppm = cs.skew_ppm,
        .clock_offset_ns = cs.offset_ns,
        .clock_epoch = cs.epoch,
        .clock_resets = cs.resets,
        .clock_suspends = cs.suspends,
    };
    int64_t v0 = 0, p0 = 0;
    if (vsync_predict_host_ns(&dev->vsync, &dev->clock, vs.frame_id, &v0) >= 0 &&
        vsync_photon_host_ns(&dev->vsync, &dev->clock, vs.frame_id, &p0) >= 0)
        ti.photon_offset_ns = p0 - v0;
    static const api_struct_layout layout = API_STRUCT_LAYOUT(hmd_timing_info, photon_offset_ns, "0.3");
    return api_struct_out(dev->ctx, "hmd_device_get_timing", &layout, out, &ti);
}

hmd_result hmd_device_get_timing(hmd_device *handle, hmd_timing_info *out)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_timing(dev, out));
}
