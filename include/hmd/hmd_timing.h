/*
 * libhmd timing: the headset's clock on the host's, the vblank counter and
 * the photon time of a frame. Included by hmd.h.
 *
 * The headset stamps IMU samples and panel vsyncs in its own 48 MHz ticks;
 * the device maps them to host CLOCK_MONOTONIC ns online (offset and skew
 * from the lower envelope of the arrival delays). Frame ids count every
 * vblank since the first one seen, also those whose report was lost.
 *
 * Without vsync reports (the real captures were made with the display off)
 * the period is the nominal one and the phase is unknown: the calls still
 * answer, on an arbitrary grid, and return HMD_PHASE_UNKNOWN so no caller
 * mistakes it for a measurement.
 *
 * Photon model (low-persistence global display): the panel scans out for
 * `scanout` after vsync, then lights every pixel together for ~2 ms; the
 * pose to render is the one at the middle of that flash:
 *   photon_ns = vsync_ns + scanout + 1 ms
 * scanout is the config's device.persistence when it lies within two periods
 * (the Vive's 11.1 ms), else one period.
 * Thread rules: as hmd.h.
 */
#ifndef HMD_HMD_TIMING_H
#define HMD_HMD_TIMING_H

#include "hmd/hmd.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hmd_timing_info {
    uint32_t size;              /* in: sizeof(hmd_timing_info); out: the bytes written */
    double refresh_hz;          /* measured from vsyncs, else nominal */
    double nominal_refresh_hz;  /* EDID or model default */
    int phase_known;            /* 0: no (recent) vsync reports */
    uint64_t frame_id;          /* vblank counter at the newest report */
    uint64_t vsync_reports, vsyncs_lost;
    double clock_skew_ppm;      /* device clock vs host clock */
    int64_t clock_offset_ns;    /* host ns at device tick 0 of this epoch */
    uint32_t clock_epoch;       /* re-anchors: resets, suspends */
    uint64_t clock_resets, clock_suspends;
    int64_t photon_offset_ns;   /* photon_ns - vsync_ns */
} hmd_timing_info;

/* OpenVR GetTimeSinceLastVsync: seconds since the last vblank at "now"
 * (live: CLOCK_MONOTONIC; a replay: the newest report's arrival) and its id. */
HMD_API hmd_result hmd_device_time_since_last_vsync(hmd_device *dev, double *seconds,
                                                    uint64_t *frame_id);
/* Ranges: frame_id within 2^20 frames (3 h at 90 Hz) of the frame at "now";
 * ticks within an hour (3600 * 48e6 ticks) of the newest IMU sample's.
 * Outside, HMD_ERROR_INVALID_ARGUMENT with the range in the message. */
/* Host time of vblank frame_id (past or future). */
HMD_API hmd_result hmd_device_predict_vsync(hmd_device *dev, uint64_t frame_id, int64_t *host_ns);
/* Host time at the middle of frame_id's light flash: where to predict the pose to. */
HMD_API hmd_result hmd_device_photon_time(hmd_device *dev, uint64_t frame_id, int64_t *host_ns);
/* Device ticks to host ns on the current clock map. */
HMD_API hmd_result hmd_device_ticks_to_host(hmd_device *dev, uint64_t ticks, int64_t *host_ns);
HMD_API hmd_result hmd_device_get_timing(hmd_device *dev, hmd_timing_info *out);

#ifdef __cplusplus
}
#endif
#endif
