/*
 * libhmd public C API, version 0.
 *
 * Contract
 *   Every call returns an hmd_result. HMD_SUCCESS is 0, non-fatal outcomes
 *   (timeout, end of a replayed capture) are positive, errors are negative.
 *   After an error, hmd_context_last_error() holds a message a user can act on
 *   ("capture.pcap: record 1021 is truncated (12 of 64 bytes)").
 *   Arrays use OpenXR's two-call idiom: pass capacity 0 to learn the count,
 *   then a buffer of at least that many elements. Structs are caller-allocated;
 *   an open-info struct zero but for its size is a sensible default (first
 *   live headset).
 *
 * Units
 *   Host time is int64_t nanoseconds of CLOCK_MONOTONIC ("_ns").
 *   Device time is the headset's 48 MHz clock, unwrapped to uint64_t ticks.
 *   Acceleration in m/s^2, angular rate in rad/s, lengths in metres.
 *   Headset frame as OpenXR: x right, y up, z back (towards the wearer).
 *
 * Thread rules
 *   Any call may come from any thread: each device serialises the calls on it
 *   with a lock of its own, held for the whole call (an optics build holds it
 *   for about a second). With reader_thread set, the library reads reports on
 *   a thread of its own; otherwise reports are read inside
 *   hmd_device_read_samples (and, live or in real time, inside the locate and
 *   vsync calls, without blocking). Destroying a context, or closing a device,
 *   while another thread is inside a call on it is the caller's bug; any call
 *   after it, from any thread, gets HMD_ERROR_INVALID_HANDLE. Destroying a
 *   context closes the devices still open on it. The last-error text is
 *   per context: with several threads, read it with
 *   hmd_context_copy_last_error(). hmd_result_string() is safe anywhere.
 *   The library's only global state is its table of live handles (a mutex
 *   and a fixed array: handles are looked up there, never dereferenced, so a
 *   stale one is refused safely); hidapi's own init aside.
 *
 * Growth
 *   Later versions add calls; a struct only grows at its end. The structs
 *   that may grow begin with `uint32_t size`, which the caller sets to
 *   sizeof the struct it was built with (hmd_context_create_info,
 *   hmd_device_open_info, hmd_device_info, hmd_device_stats,
 *   hmd_timing_info, hmd_tracking_config, hmd_pose_ext, hmd_eye_optics);
 *   the array elements (samples, vsync events, vertices) and the small
 *   fixed values (hmd_pose, hmd_fov_tan, hmd_distortion_uv) do not grow:
 *   more comes as a new call or struct, as hmd_pose_ext beside hmd_pose.
 *   - one the caller fills (create/open info, tracking config): a size
 *     below the struct's first sized layout, zero included, is refused with
 *     HMD_ERROR_INVALID_ARGUMENT and a message naming the sizeof to set;
 *     fields past a smaller known size take their defaults; a larger size
 *     (a newer header) is accepted when the bytes this library does not
 *     know are zero, refused otherwise;
 *   - one the library fills (device info, stats, timing, eye optics,
 *     hmd_pose_ext): a size below the first sized
 *     layout is refused with nothing written; otherwise min(size, sizeof
 *     here) bytes are written and `size` is set to that count, never a byte
 *     past the caller's struct.
 *   Before 0.3 the create/open info, device info, stats, timing and eye
 *   optics had no size: a caller built then is refused at create or open
 *   with a message (its first field lands in size), not misread. Sizes of
 *   4096 or more are refused unread.
 */
#ifndef HMD_HMD_H
#define HMD_HMD_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HMD_VERSION_MAJOR 0
#define HMD_VERSION_MINOR 3
#define HMD_VERSION_PATCH 0
#define HMD_MAKE_VERSION(major, minor, patch) \
    (((uint32_t)(major) << 22) | ((uint32_t)(minor) << 12) | (uint32_t)(patch))
#define HMD_VERSION HMD_MAKE_VERSION(HMD_VERSION_MAJOR, HMD_VERSION_MINOR, HMD_VERSION_PATCH)

#if defined(__GNUC__)
#define HMD_API __attribute__((visibility("default")))
#else
#define HMD_API
#endif

typedef enum hmd_result {
    HMD_SUCCESS = 0,
    HMD_TIMEOUT = 1,             /* nothing arrived within the timeout */
    HMD_END_OF_STREAM = 2,       /* a replayed capture has no more reports */
    HMD_PHASE_UNKNOWN = 3,       /* answered from the nominal period: no vsync seen */

    HMD_ERROR_INVALID_ARGUMENT = -1,
    HMD_ERROR_INVALID_HANDLE = -2,   /* NULL, closed, destroyed or foreign handle */
    HMD_ERROR_OUT_OF_MEMORY = -3,
    HMD_ERROR_IO = -4,               /* open/read failed (errno in the message) */
    HMD_ERROR_FILE_FORMAT = -5,      /* empty file, wrong magic, not a capture */
    HMD_ERROR_UNSUPPORTED_LINK_TYPE = -6,
    HMD_ERROR_TRUNCATED = -7,        /* a record or file ends early */
    HMD_ERROR_RECORD_TOO_LONG = -8,  /* a record longer than the snap length */
    HMD_ERROR_BAD_REPORT = -9,       /* a report of the wrong length or id */
    HMD_ERROR_NO_HEADSET = -10,      /* no headset plugged in / in the capture */
    HMD_ERROR_DEVICE_LOST = -11,     /* the device went away mid-session */
    HMD_ERROR_CONFIG_INCOMPLETE = -12, /* the config read never finished */
    HMD_ERROR_CONFIG_CORRUPT = -13,  /* the zlib stream does not inflate */
    HMD_ERROR_CONFIG_INVALID = -14,  /* JSON syntax, missing keys, wrong types */
    HMD_ERROR_SIZE_INSUFFICIENT = -15, /* two-call idiom: capacity too small */
    HMD_ERROR_UNSUPPORTED = -16,     /* not available on this device/backend */
    HMD_ERROR_BAD_LINE = -17         /* a .rec line with missing fields */
} hmd_result;

typedef struct hmd_context hmd_context;
typedef struct hmd_device hmd_device;

typedef enum hmd_source {
    HMD_SOURCE_LIVE = 0,   /* a plugged-in headset through hidraw */
    HMD_SOURCE_REPLAY = 1  /* a capture file: pcap, pcapng, .rec (optionally .gz) */
} hmd_source;

typedef enum hmd_pacing {
    HMD_PACING_FAST = 0,     /* deliver reports as fast as they can be read */
    HMD_PACING_REALTIME = 1  /* deliver each report at its captured time; a gap over
                                10 s in the capture is skipped, not slept (noted) */
} hmd_pacing;

typedef enum hmd_variant {
    HMD_VARIANT_UNKNOWN = 0,
    HMD_VARIANT_VIVE = 1,
    HMD_VARIANT_VIVE_PRO = 2,
    HMD_VARIANT_VIVE_PRO2 = 3,
    HMD_VARIANT_INDEX = 4
} hmd_variant;

typedef struct hmd_context_create_info {
    uint32_t size;        /* sizeof(hmd_context_create_info): set by the caller */
    uint32_t api_version; /* HMD_VERSION the caller was built with; 0 = current */
} hmd_context_create_info;

typedef struct hmd_device_open_info {
    uint32_t size;            /* sizeof(hmd_device_open_info): set by the caller */
    hmd_source source;
    const char *serial;       /* live: open this serial; NULL = first headset */
    const char *path;         /* replay: capture file */
    hmd_pacing pacing;        /* replay only; another value: HMD_ERROR_INVALID_ARGUMENT */
    int usb_bus;              /* 0 = find the headset by traffic or sidecar */
    int usb_devnum;
    int reader_thread;        /* 1: a library thread reads reports as they come
                                 (live or HMD_PACING_REALTIME only) */
    double render_scale;      /* the scale hmd_device_get_recommended_size uses when
                                 passed 0: 0 = 1, the optics' recommendation (1:1
                                 pixels at the lens centre); lower trades sharpness
                                 for frame rate, as SteamVR's supersampling. 0.05..16 */
} hmd_device_open_info;

/* Per raw-axis calibration, applied as value = raw*full_scale/32768*scale - bias. */
typedef struct hmd_imu_calibration {
    double acc_bias[3];       /* m/s^2 */
    double acc_scale[3];
    double gyro_bias[3];      /* rad/s */
    double gyro_scale[3];
    double acc_range_m_s2;    /* full scale, m/s^2 */
    double gyro_range_rad_s;  /* full scale, rad/s */
    int ranges_from_device;   /* 1 when feature report 0x01 was read */
} hmd_imu_calibration;

typedef struct hmd_device_info {
    uint32_t size;            /* in: sizeof(hmd_device_info); out: the bytes written */
    char model[64];           /* config model_number, e.g. "Vive MV" */
    char serial[64];          /* device_serial_number */
    char mainboard_serial[64];/* mb_serial_number, "" when absent */
    hmd_variant variant;
    uint16_t usb_vid, usb_pid;
    int usb_bus, usb_devnum;  /* 0 when unknown */
    uint32_t eye_width_px, eye_height_px;   /* per eye render target hint */
    double aspect_x_over_y;   /* per eye physical aspect */
    double refresh_hz;        /* nominal panel refresh */
    int refresh_from_edid;    /* 1 from EDID, 0 per-variant default */
    double persistence_s;     /* config device.persistence, 0 when absent */
    double lens_separation_m;
    hmd_imu_calibration imu;
} hmd_device_info;

enum {
    HMD_SAMPLE_ACC_SATURATED_X = 1u << 0, /* in the headset frame */
    HMD_SAMPLE_ACC_SATURATED_Y = 1u << 1,
    HMD_SAMPLE_ACC_SATURATED_Z = 1u << 2,
    HMD_SAMPLE_GYRO_SATURATED_X = 1u << 3,
    HMD_SAMPLE_GYRO_SATURATED_Y = 1u << 4,
    HMD_SAMPLE_GYRO_SATURATED_Z = 1u << 5,
    HMD_SAMPLE_ANY_SATURATED = 0x3fu
};

typedef struct hmd_imu_sample {
    int64_t host_ns;          /* arrival of the report that first carried it */
    int64_t sample_ns;        /* when it was measured, on the host clock (the
                                 device clock mapped; never decreasing) */
    uint64_t ticks;           /* unwrapped device ticks (48 MHz) */
    double acc_m_s2[3];       /* calibrated, headset frame */
    double gyro_rad_s[3];     /* calibrated, headset frame */
    int16_t raw_acc[3];       /* raw counts, sensor frame (for debugging) */
    int16_t raw_gyro[3];
    uint8_t seq;
    uint32_t flags;           /* HMD_SAMPLE_* */
} hmd_imu_sample;

typedef struct hmd_vsync_event {
    int64_t host_ns;          /* arrival of the 0x25 report carrying it */
    uint64_t ticks;           /* unwrapped device ticks of the vsync */
} hmd_vsync_event;

/* Counters since open; they explain what the stream did. */
typedef struct hmd_device_stats {
    uint32_t size;             /* in: sizeof(hmd_device_stats); out: the bytes written */
    uint64_t reports;          /* input reports read */
    uint64_t imu_reports;
    uint64_t samples;          /* unique IMU samples delivered */
    uint64_t duplicate_samples;/* ring repeats dropped */
    uint64_t stale_samples;    /* seq went backwards: dropped, counted */
    uint64_t lost_samples;     /* seq gaps: samples never seen */
    uint64_t gaps;             /* places where samples were lost */
    uint64_t saturated_samples;
    uint64_t vsync_events;
    uint64_t light_pulses;     /* light entries (LH1 pulses, LH2 syncs, hits) decoded */
    uint64_t status_reports;   /* 0x03 mainboard */
    uint64_t bad_reports;      /* wrong length, undecodable, or too long to read */
    uint64_t other_reports;    /* ids libhmd does not use (not errors) */
    uint64_t tick_wraps;
    uint64_t device_resets;    /* ticks jumped back (the headset restarted): count re-based */
    uint64_t unread_dropped;   /* oldest samples dropped: over 65536 were never read */
    uint64_t vsyncs_unread_dropped; /* the same for vsync events (over 8192) */
    double replay_progress;    /* share of the capture file consumed, 0..1; 0 live */
    uint64_t pacing_gaps_skipped; /* real-time replay: capture gaps over 10 s not slept */
    uint64_t stale_first_imu_reports; /* a first IMU report the next one disowned (left from
                                         before the stream): dropped, not a device reset */
} hmd_device_stats;

HMD_API const char *hmd_result_string(hmd_result result);
HMD_API uint32_t hmd_version(void);

/* info NULL: the defaults. A refused info (its size, or another major
 * version) still hands out a context in *out, as SQLite's open does, whose
 * last error says why: destroy it. *out is NULL only when out of memory. */
HMD_API hmd_result hmd_context_create(const hmd_context_create_info *info, hmd_context **out);
HMD_API hmd_result hmd_context_destroy(hmd_context *ctx);
/* The message of the last error on this context (or on any of its devices). */
HMD_API const char *hmd_context_last_error(const hmd_context *ctx);
/* The same, copied under the context's lock (for multi-threaded callers). */
HMD_API hmd_result hmd_context_copy_last_error(hmd_context *ctx, char *buf, size_t cap);

/* info NULL: the defaults (the first live headset). */
HMD_API hmd_result hmd_device_open(hmd_context *ctx, const hmd_device_open_info *info,
                                   hmd_device **out);
HMD_API hmd_result hmd_device_close(hmd_device *dev);
HMD_API hmd_result hmd_device_get_info(hmd_device *dev, hmd_device_info *out);
HMD_API hmd_result hmd_device_get_stats(hmd_device *dev, hmd_device_stats *out);

/*
 * Reads decoded samples. With capacity 0, *count_out is the number already
 * decoded and waiting (no I/O). Otherwise, when none is waiting, it reads
 * reports for up to timeout_ms (0 = poll, -1 = block; below -1 is
 * HMD_ERROR_INVALID_ARGUMENT) and returns up to
 * capacity samples, oldest first. HMD_END_OF_STREAM once a replay is drained.
 */
HMD_API hmd_result hmd_device_read_samples(hmd_device *dev, int timeout_ms, uint32_t capacity,
                                           uint32_t *count_out, hmd_imu_sample *samples);
/* Vsync events decoded so far (0xfe light-capture entries), same idiom, no I/O. */
HMD_API hmd_result hmd_device_read_vsyncs(hmd_device *dev, uint32_t capacity,
                                          uint32_t *count_out, hmd_vsync_event *events);

#ifdef __cplusplus
}
#endif

/* The areas built on the device: each its own header, all included here. */
#include "hmd/hmd_optics.h"
#include "hmd/hmd_timing.h"
#include "hmd/hmd_tracking.h"

#endif
