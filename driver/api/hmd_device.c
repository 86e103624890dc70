/* Device: open (transport + config read), the report pump, and the reads. */
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api_internal.h"
#include "api_struct.h"
#include "api_light.h"
#include "api_poses6.h"

#define API_QUEUE_START 4096

void api_device_free(api_device *dev)
{
    api_handle_remove((uintptr_t)dev->handle, API_HANDLE_DEVICE); /* if still there */
    api_reader_stop(dev);
    api_optics_free(dev);
    api_light_free(dev);
    api_poses6_free(dev);
    transport_close(dev->transport);
    api_queue_free(&dev->samples);
    api_queue_free(&dev->vsyncs);
    pthread_cond_destroy(&dev->samples_ready);
    pthread_mutex_destroy(&dev->lock);
    free(dev);
}

static hmd_result api_device_open_transport(api_context *ctx, api_device *dev, hmd_device **out);

static api_device *api_device_alloc(api_context *ctx)
{
    api_device *dev = calloc(1, sizeof *dev);
    if (!dev)
        return NULL;
    if (pthread_mutex_init(&dev->lock, NULL) != 0) {
        free(dev);
        return NULL;
    }
    if (pthread_cond_init(&dev->samples_ready, NULL) != 0) {
        pthread_mutex_destroy(&dev->lock);
        free(dev);
        return NULL;
    }
    dev->ctx = ctx;
    dev->handle = (hmd_device *)api_handle_add(API_HANDLE_DEVICE, dev, &ctx->devices);
    if (!dev->handle || api_queue_init(&dev->samples, sizeof(hmd_imu_sample), API_QUEUE_START) != 0 ||
        api_queue_init(&dev->vsyncs, sizeof(hmd_vsync_event), 64) != 0) {
        api_device_free(dev);
        return NULL;
    }
    return dev;
}

hmd_result api_device_open_on(hmd_context *ctx_handle, transport *t, hmd_device **out)
{
    api_context *ctx = api_context_get(ctx_handle);
    if (!ctx) {
        transport_close(t);
        return HMD_ERROR_INVALID_HANDLE;
    }
    if (!out || !t) {
        transport_close(t);
        return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT, "api_device_open_on: NULL argument");
    }
    *out = NULL;
    api_device *dev = api_device_alloc(ctx);
    if (!dev) {
        transport_close(t);
        return api_fail(ctx, HMD_ERROR_OUT_OF_MEMORY, "api_device_open_on: out of memory");
    }
    dev->transport = t;
    return api_device_open_transport(ctx, dev, out);
}

static const api_struct_layout api_open_info_layout = API_STRUCT_LAYOUT(hmd_device_open_info, render_scale, "0.3");

hmd_result hmd_device_open(hmd_context *ctx_handle, const hmd_device_open_info *info, hmd_device **out)
{
    api_context *ctx = api_context_get(ctx_handle);
    if (!ctx)
        return HMD_ERROR_INVALID_HANDLE;
    if (!out)
        return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT, "hmd_device_open: out is NULL");
    *out = NULL;
    hmd_device_open_info taken = {.size = sizeof taken};
    if (info) {
        hmd_result r = api_struct_in(ctx, "hmd_device_open", &api_open_info_layout, info, &taken);
        if (r != HMD_SUCCESS)
            return r;
    }
    info = &taken;
    if (info->source == HMD_SOURCE_REPLAY && (!info->path || !info->path[0]))
        return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT, "hmd_device_open: replay needs a path");
    if (info->source != HMD_SOURCE_LIVE && info->source != HMD_SOURCE_REPLAY)
        return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT, "hmd_device_open: unknown source %d",
                        (int)info->source);
    if (info->pacing != HMD_PACING_FAST && info->pacing != HMD_PACING_REALTIME)
        return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "hmd_device_open: pacing %d is neither HMD_PACING_FAST (0) nor "
                        "HMD_PACING_REALTIME (1)",
                        (int)info->pacing);
    if (info->render_scale != 0 &&
        !(info->render_scale >= API_RENDER_SCALE_MIN && info->render_scale <= API_RENDER_SCALE_MAX))
        return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "hmd_device_open: render_scale %g is outside %g..%g (or 0 for 1)",
                        info->render_scale, API_RENDER_SCALE_MIN, API_RENDER_SCALE_MAX);
    if (info->usb_bus < 0 || info->usb_devnum < 0)
        return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "hmd_device_open: usb bus %d / device %d must be 0 (any) or more",
                        info->usb_bus, info->usb_devnum);

    api_device *dev = api_device_alloc(ctx);
    if (!dev)
        return api_fail(ctx, HMD_ERROR_OUT_OF_MEMORY, "hmd_device_open: out of memory");

    transport_open_info ti = {
        .path = info->path,
        .serial = info->serial,
        .pacing = info->pacing,
        .usb_bus = info->usb_bus,
        .usb_devnum = info->usb_devnum,
    };
    char err[TRANSPORT_ERROR_MAX] = "";
    hmd_result r = info->source == HMD_SOURCE_REPLAY ? transport_open_replay(&ti, &dev->transport, err)
                                                     : transport_open_live(&ti, &dev->transport, err);
    if (r != HMD_SUCCESS) {
        api_device_free(dev);
        return api_fail(ctx, r, "%s", err[0] ? err : hmd_result_string(r));
    }

    dev->pacing_live = info->source == HMD_SOURCE_LIVE || info->pacing == HMD_PACING_REALTIME;
    dev->render_scale = info->render_scale > 0 ? info->render_scale : 1.0;
    if (info->reader_thread && !dev->pacing_live) {
        api_device_free(dev);
        return api_fail(ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "hmd_device_open: a reader thread needs a live device or a real-time replay");
    }
    r = api_device_open_transport(ctx, dev, out);
    if (r == HMD_SUCCESS && info->reader_thread && (r = api_reader_start(dev)) != HMD_SUCCESS) {
        api_device_free(dev);
        *out = NULL;
    }
    return r;
}

/* The second half of any open: the config read and the device info.
 * Frees dev on failure. */
static hmd_result api_device_open_transport(api_context *ctx, api_device *dev, hmd_device **out)
{
    char cerr[TRANSPORT_ERROR_MAX] = "";
    hmd_result r = vive_config_read(dev->transport, &dev->desc, cerr, sizeof cerr);
    if (r != HMD_SUCCESS) {
        hmd_result fail = api_fail(ctx, r, "%s: %s", dev->transport->name,
                                   cerr[0] ? cerr : hmd_result_string(r));
        api_device_free(dev);
        return fail;
    }
    hmd_device_info *di = &dev->desc.info;
    if (dev->transport->usb_vid) {
        di->usb_vid = dev->transport->usb_vid;
        di->usb_pid = dev->transport->usb_pid;
    }
    di->usb_bus = dev->transport->usb_bus;
    di->usb_devnum = dev->transport->usb_devnum;
    api_timing_init(dev);
    api_tracking_init(dev);
    if (api_light_init(dev) != 0) {
        api_device_free(dev);
        return api_fail(ctx, HMD_ERROR_OUT_OF_MEMORY, "hmd_device_open: out of memory for the light path");
    }
    *out = dev->handle;
    return HMD_SUCCESS;
}

hmd_result hmd_device_close(hmd_device *handle)
{
    api_device *dev = api_handle_remove((uintptr_t)handle, API_HANDLE_DEVICE);
    if (!dev)
        return HMD_ERROR_INVALID_HANDLE;
    api_device_free(dev);
    return HMD_SUCCESS;
}

static hmd_result api_locked_device_get_info(api_device *dev, hmd_device_info *out)
{
    if (!out)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "hmd_device_get_info: out is NULL");
    static const api_struct_layout layout = API_STRUCT_LAYOUT(hmd_device_info, imu, "0.3");
    return api_struct_out(dev->ctx, "hmd_device_get_info", &layout, out, &dev->desc.info);
}

hmd_result hmd_device_get_info(hmd_device *handle, hmd_device_info *out)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_info(dev, out));
}

static hmd_result api_locked_device_get_stats(api_device *dev, hmd_device_stats *out)
{
    if (!out)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "hmd_device_get_stats: out is NULL");
    static const api_struct_layout layout = API_STRUCT_LAYOUT(hmd_device_stats, stale_first_imu_reports, "0.3");
    hmd_device_stats st = dev->stats;
    st.duplicate_samples = dev->imu_state.duplicates;
    st.stale_samples = dev->imu_state.stale;
    st.lost_samples = dev->imu_state.lost;
    st.gaps = dev->imu_state.gaps;
    st.stale_first_imu_reports = dev->imu_state.stale_first;
    st.tick_wraps = dev->imu_ticks.wraps;
    st.replay_progress = dev->transport->progress;
    st.pacing_gaps_skipped = dev->transport->pacing_gaps_skipped;
    return api_struct_out(dev->ctx, "hmd_device_get_stats", &layout, out, &st);
}

hmd_result hmd_device_get_stats(hmd_device *handle, hmd_device_stats *out)
{
    API_DEVICE_LOCKED(handle, api_locked_device_get_stats(dev, out));
}

/* Fills the queue until it holds `want` samples, the stream pauses or ends.
 * Only the first read may wait: after one sample is in, we take what is
 * already there and return, so a live caller is never held back. */
/* With a reader thread the queue fills by itself: wait (the device lock is
 * released while waiting) until a sample is in, the stream ends, or the
 * timeout passes. */
static hmd_result api_device_wait(api_device *dev, int timeout_ms)
{
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until); /* pthread_cond_timedwait's clock */
    if (timeout_ms > 0) {
        until.tv_sec += timeout_ms / 1000;
        until.tv_nsec += (long)(timeout_ms % 1000) * 1000000L;
        if (until.tv_nsec >= 1000000000L) {
            until.tv_sec++;
            until.tv_nsec -= 1000000000L;
        }
    }
    while (dev->samples.count == 0 && !dev->ended && dev->pending_error == HMD_SUCCESS &&
           dev->reader_running) {
        if (timeout_ms == 0)
            return HMD_TIMEOUT;
        if (timeout_ms < 0)
            pthread_cond_wait(&dev->samples_ready, &dev->lock);
        else if (pthread_cond_timedwait(&dev->samples_ready, &dev->lock, &until) == ETIMEDOUT)
            return dev->samples.count ? HMD_SUCCESS : HMD_TIMEOUT;
    }
    return HMD_SUCCESS;
}

static hmd_result api_device_fill(api_device *dev, int timeout_ms, size_t want)
{
    if (dev->reader_running)
        return api_device_wait(dev, timeout_ms);
    while (dev->samples.count < want && !dev->ended && dev->pending_error == HMD_SUCCESS) {
        hmd_result r = api_device_pump_one(dev, dev->samples.count ? 0 : timeout_ms);
        if (r == HMD_SUCCESS)
            continue;
        if (r == HMD_TIMEOUT)
            return HMD_TIMEOUT;
        if (r == HMD_END_OF_STREAM) {
            dev->ended = 1;
            break;
        }
        dev->pending_error = r; /* already described in last_error */
    }
    return HMD_SUCCESS;
}

static hmd_result api_locked_device_read_samples(api_device *dev, int timeout_ms, uint32_t capacity,
                                   uint32_t *count_out, hmd_imu_sample *samples)
{
    if (!count_out || (capacity > 0 && !samples))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "hmd_device_read_samples: count_out or samples is NULL");
    if (timeout_ms < -1)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "hmd_device_read_samples: timeout_ms %d is outside -1 (block) .. %d",
                        timeout_ms, INT32_MAX);
    *count_out = 0;
    if (capacity == 0) {
        *count_out = (uint32_t)(dev->samples.count > UINT32_MAX ? UINT32_MAX : dev->samples.count);
        return HMD_SUCCESS;
    }
    hmd_result r = api_device_fill(dev, timeout_ms, capacity);
    *count_out = (uint32_t)api_queue_pop(&dev->samples, samples, capacity);
    if (*count_out > 0)
        return HMD_SUCCESS;
    if (dev->pending_error != HMD_SUCCESS)
        return dev->pending_error; /* sticky: the stream cannot go on */
    if (dev->ended)
        return HMD_END_OF_STREAM;
    return r == HMD_TIMEOUT ? HMD_TIMEOUT : HMD_SUCCESS;
}

hmd_result hmd_device_read_samples(hmd_device *handle, int timeout_ms, uint32_t capacity,
                                   uint32_t *count_out, hmd_imu_sample *samples)
{
    API_DEVICE_LOCKED(handle, api_locked_device_read_samples(dev, timeout_ms, capacity, count_out, samples));
}

static hmd_result api_locked_device_read_vsyncs(api_device *dev, uint32_t capacity, uint32_t *count_out,
                                  hmd_vsync_event *events)
{
    if (!count_out || (capacity > 0 && !events))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT,
                        "hmd_device_read_vsyncs: count_out or events is NULL");
    if (capacity == 0) {
        *count_out = (uint32_t)(dev->vsyncs.count > UINT32_MAX ? UINT32_MAX : dev->vsyncs.count);
        return HMD_SUCCESS;
    }
    *count_out = (uint32_t)api_queue_pop(&dev->vsyncs, events, capacity);
    return HMD_SUCCESS;
}

hmd_result hmd_device_read_vsyncs(hmd_device *handle, uint32_t capacity, uint32_t *count_out,
                                  hmd_vsync_event *events)
{
    API_DEVICE_LOCKED(handle, api_locked_device_read_vsyncs(dev, capacity, count_out, events));
}
