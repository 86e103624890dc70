/* The report pump: one input report in, decoded samples and events out.
 * This is where a HID byte becomes an hmd_imu_sample. */
#include <string.h>

#include "api_internal.h"
#include "api_light.h"
#include "vive/vive_lightcap_lh2.h"

/* Vsync ticks share the IMU's 48 MHz clock, so they are unwrapped against the
 * IMU's 64-bit count (they are never far from the newest IMU sample); a
 * separate unwrapper is only used before the first IMU sample arrives. */
static uint64_t api_unwrap_vsync(api_device *dev, uint32_t ticks)
{
    if (!dev->have_imu_ticks)
        return vive_tick_unwrap_push(&dev->vsync_ticks, ticks);
    /* Relative to the newest IMU sample's raw value, not the low bits of the
     * count: a re-based count (api_unwrap_imu) no longer matches them. */
    uint64_t ref = dev->imu_ticks.value;
    int32_t delta = (int32_t)(ticks - dev->imu_ticks.last);
    if (delta < 0 && (uint64_t)(-(int64_t)delta) > ref)
        return 0;
    return (uint64_t)((int64_t)ref + delta);
}

/* A device reset sends the u32 tick counter back towards 0; unwrapping by
 * unsigned differences reads that as a forward jump of up to 89 s (and a
 * spurious wrap). The host clock tells the two apart: ticks that run more
 * than a second ahead of the time the host saw pass cannot be real. Then
 * the count is re-based to go on from the host's elapsed time, so ticks keep
 * increasing, the clock map sees no jump, and the reset is counted. A stale
 * first report, which would look the same, never gets here (api_on_imu). */
static uint64_t api_unwrap_imu(api_device *dev, uint32_t raw, int64_t arrival_ns)
{
    vive_tick_unwrap *u = &dev->imu_ticks;
    if (u->started) {
        uint32_t step = raw - u->last;
        int64_t host_dt = arrival_ns - dev->last_imu_arrival_ns;
        double host_ticks = host_dt > 0 ? (double)host_dt * 0.048 : 0.0; /* 48 MHz */
        if (step > 48000000u && (double)step > host_ticks + 48e6) {
            u->value += host_ticks > 48000.0 ? (uint64_t)host_ticks : 48000u;
            u->last = raw;
            dev->stats.device_resets++;
            dev->last_imu_arrival_ns = arrival_ns;
            return u->value;
        }
    }
    dev->last_imu_arrival_ns = arrival_ns;
    return vive_tick_unwrap_push(u, raw);
}

static hmd_result api_note_bad_report(api_device *dev, hmd_result r, const uint8_t *buf, size_t len,
                                      size_t expected)
{
    dev->stats.bad_reports++;
    if (expected)
        api_fail(dev->ctx, r, "%s: record %llu: report 0x%02x is %zu bytes, expected %zu",
                 dev->transport->name, (unsigned long long)dev->transport->record, buf[0], len,
                 expected);
    else
        api_fail(dev->ctx, r, "%s: record %llu: report 0x%02x (%zu bytes) could not be decoded",
                 dev->transport->name, (unsigned long long)dev->transport->record, buf[0], len);
    return HMD_SUCCESS; /* counted, the stream goes on */
}

static hmd_result api_on_imu_samples(api_device *dev, const vive_raw_sample *raw, int n,
                                     int64_t arrival_ns)
{
    for (int i = 0; i < n; i++) {
        hmd_imu_sample s;
        memset(&s, 0, sizeof s);
        s.host_ns = arrival_ns;
        s.ticks = api_unwrap_imu(dev, raw[i].ticks, arrival_ns);
        dev->have_imu_ticks = 1;
        s.seq = raw[i].seq;
        memcpy(s.raw_acc, raw[i].acc, sizeof s.raw_acc);
        memcpy(s.raw_gyro, raw[i].gyro, sizeof s.raw_gyro);
        vive_calibrate(&dev->desc, raw[i].acc, raw[i].gyro, s.acc_m_s2, s.gyro_rad_s, &s.flags);
        if (s.flags & HMD_SAMPLE_ANY_SATURATED)
            dev->stats.saturated_samples++;
        s.sample_ns = clock_update(&dev->clock, s.ticks, s.host_ns, NULL);
        api_tracking_on_sample(dev, &s);
        api_light_on_sample(dev, &s);
        if (dev->samples.count >= API_SAMPLES_UNREAD_MAX) {
            /* Nobody reads samples (an app that only locates): keep the
             * newest minute rather than grow without bound. */
            hmd_imu_sample old;
            api_queue_pop(&dev->samples, &old, 1);
            dev->stats.unread_dropped++;
        }
        if (api_queue_push(&dev->samples, &s) != 0)
            return api_fail(dev->ctx, HMD_ERROR_OUT_OF_MEMORY, "%s: out of memory queueing samples",
                            dev->transport->name);
        dev->stats.samples++;
    }
    return HMD_SUCCESS;
}

/* The decoder judges whether the first report belongs to the stream
 * (vive_reports.h); until it says so, the first report's samples wait here,
 * so a stale one is dropped before it can set the tick count, the clock map
 * or the filter. The cost is one report (about 1 ms) of delay, once; a
 * stream of a single IMU report delivers nothing. */
static hmd_result api_on_imu(api_device *dev, const uint8_t *buf, size_t len, int64_t arrival_ns)
{
    vive_raw_sample raw[3];
    int n = 0;
    hmd_result r = vive_decode_imu(&dev->imu_state, buf, len, raw, &n);
    if (r != HMD_SUCCESS)
        return api_note_bad_report(dev, r, buf, len, VIVE_REPORT_IMU_LEN);
    dev->stats.imu_reports++;
    if (!dev->imu_state.confirmed) {
        /* A candidate first report (the one held before it, if any, was
         * disowned: counted in imu_state.stale_first). */
        memcpy(dev->imu_held, raw, sizeof raw);
        dev->imu_held_n = n;
        dev->imu_held_arrival_ns = arrival_ns;
        return HMD_SUCCESS;
    }
    if (dev->imu_held_n) {
        int held = dev->imu_held_n;
        dev->imu_held_n = 0;
        r = api_on_imu_samples(dev, dev->imu_held, held, dev->imu_held_arrival_ns);
        if (r != HMD_SUCCESS)
            return r;
    }
    return api_on_imu_samples(dev, raw, n, arrival_ns);
}

static hmd_result api_on_lightcap(api_device *dev, const uint8_t *buf, size_t len,
                                  int64_t arrival_ns)
{
    vive_lightcap_result lc;
    hmd_result r = vive_decode_lightcap(buf, len, &lc);
    if (r != HMD_SUCCESS)
        return api_note_bad_report(dev, r, buf, len, VIVE_REPORT_LIGHTCAP_LEN);
    dev->stats.light_pulses += (uint64_t)lc.pulse_count;
    for (int i = 0; i < lc.pulse_count; i++)
        api_light_on_pulse(dev, lc.pulses[i].sensor, lc.pulses[i].length_ticks,
                           api_unwrap_vsync(dev, lc.pulses[i].ticks));
    for (int i = 0; i < lc.vsync_count; i++) {
        hmd_vsync_event ev = {.host_ns = arrival_ns, .ticks = api_unwrap_vsync(dev, lc.vsync_ticks[i])};
        api_timing_on_vsync(dev, ev.ticks, arrival_ns);
        if (dev->vsyncs.count >= API_VSYNCS_UNREAD_MAX) {
            /* The timing state has counted it already; the queue is only
             * for callers who want the raw events. */
            hmd_vsync_event old;
            api_queue_pop(&dev->vsyncs, &old, 1);
            dev->stats.vsyncs_unread_dropped++;
        }
        if (api_queue_push(&dev->vsyncs, &ev) != 0)
            return api_fail(dev->ctx, HMD_ERROR_OUT_OF_MEMORY, "%s: out of memory queueing vsyncs",
                            dev->transport->name);
        dev->stats.vsync_events++;
    }
    return HMD_SUCCESS;
}

/* Index 0x28: LH2 syncs and sweeps (vive_lightcap_lh2.h). */
static hmd_result api_on_lightcap_lh2(api_device *dev, const uint8_t *buf, size_t len)
{
    vive_lh2_report rep;
    if (vive_decode_lightcap_lh2(buf, len, &dev->imu_ticks, &rep) != HMD_SUCCESS) {
        dev->stats.bad_reports++;
        api_fail(dev->ctx, HMD_ERROR_BAD_REPORT, "%s: record %llu: %s (%zu bytes)",
                 dev->transport->name, (unsigned long long)dev->transport->record, rep.why, len);
        return HMD_SUCCESS; /* counted, the stream goes on */
    }
    dev->stats.light_pulses += (uint64_t)rep.count;
    for (int i = 0; i < rep.count; i++)
        api_light_on_lh2(dev, &rep.ev[i]);
    return HMD_SUCCESS;
}

hmd_result api_device_pump_one(api_device *dev, int timeout_ms)
{
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t len = 0;
    int64_t arrival_ns = 0;
    hmd_result r = transport_read_input(dev->transport, timeout_ms, buf, sizeof buf, &len, &arrival_ns);
    return api_device_dispatch(dev, r, buf, len, arrival_ns);
}

hmd_result api_device_dispatch(api_device *dev, hmd_result r, const uint8_t *buf, size_t len,
                               int64_t arrival_ns)
{
    if (r == HMD_ERROR_BAD_LINE || r == HMD_ERROR_SIZE_INSUFFICIENT) {
        /* A broken line in a .rec, or a report longer than any we know: the
         * transport has skipped it; count it and go on. */
        dev->stats.bad_reports++;
        api_fail(dev->ctx, r, "%s", dev->transport->error);
        return HMD_SUCCESS;
    }
    if (dev->transport->pacing_gaps_skipped != dev->stats.pacing_gaps_skipped) {
        /* Noted, not failed: the replay goes on after the gap. */
        dev->stats.pacing_gaps_skipped = dev->transport->pacing_gaps_skipped;
        api_fail(dev->ctx, HMD_SUCCESS, "%s", dev->transport->error);
    }
    if (r != HMD_SUCCESS) {
        if (r < 0)
            api_fail(dev->ctx, r, "%s", dev->transport->error[0] ? dev->transport->error
                                                                 : hmd_result_string(r));
        return r;
    }
    if (len == 0) {
        dev->stats.bad_reports++;
        return HMD_SUCCESS;
    }
    dev->stats.reports++;
    dev->newest_arrival_ns = arrival_ns;
    switch (buf[0]) {
    case VIVE_REPORT_IMU:
        return api_on_imu(dev, buf, len, arrival_ns);
    case VIVE_REPORT_LIGHTCAP:
        return api_on_lightcap(dev, buf, len, arrival_ns);
    case VIVE_REPORT_LIGHTCAP_INDEX:
        return api_on_lightcap_lh2(dev, buf, len);
    case VIVE_REPORT_LIGHTCAP_LH2_DEFAULT:
        /* LH2 light in the default layout: ask once for 0x28 instead. */
        dev->stats.other_reports++;
        if (!dev->lh2_raw_requested) {
            dev->lh2_raw_requested = 1;
            hmd_result sent = vive_lh2_request_raw_mode(dev->transport);
            if (sent != HMD_SUCCESS)
                api_fail(dev->ctx, sent, "%s: asking the headset for its 0x28 light reports failed: %s",
                         dev->transport->name, dev->transport->error);
        }
        return HMD_SUCCESS;
    case TRANSPORT_REPORT_REC_LIGHT: {
        lh2_event ev;
        if (vive_decode_rec_light(buf, len, &dev->imu_ticks, &ev) != HMD_SUCCESS)
            return api_note_bad_report(dev, HMD_ERROR_BAD_REPORT, buf, len, TRANSPORT_REPORT_REC_LIGHT_LEN);
        dev->stats.light_pulses++;
        api_light_on_lh2(dev, &ev);
        return HMD_SUCCESS;
    }
    case VIVE_REPORT_STATUS: {
        vive_status st;
        if (vive_decode_status(buf, len, &st) != HMD_SUCCESS)
            return api_note_bad_report(dev, HMD_ERROR_BAD_REPORT, buf, len, 0);
        dev->stats.status_reports++;
        return HMD_SUCCESS;
    }
    default:
        /* Reports we do not use (the Vive's IMU endpoint also sends a 1-byte
         * id 0x00 report) are not errors: counted apart. */
        dev->stats.other_reports++;
        return HMD_SUCCESS;
    }
}

void api_device_pump_pending(api_device *dev)
{
    if (!dev->pacing_live || dev->reader_running)
        return; /* a fast replay moves only when samples are read; a reader thread by itself */
    /* Bounded, so a device that floods us cannot hold the caller forever:
     * 256 reports are a quarter second of IMU traffic. */
    for (int i = 0; i < 256 && !dev->ended && dev->pending_error == HMD_SUCCESS; i++) {
        hmd_result r = api_device_pump_one(dev, 0);
        if (r == HMD_TIMEOUT)
            break;
        if (r == HMD_END_OF_STREAM)
            dev->ended = 1;
        else if (r < 0)
            dev->pending_error = r;
    }
}
