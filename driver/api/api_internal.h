/*
 * api: the glue between the public handles (include/hmd/hmd.h) and the
 * stages below. A device owns its transport, its decoded description and the
 * queues of decoded samples and vsyncs; the context owns the last-error text.
 *
 * The public handles are not pointers to these structs but tokens of the
 * handle table (api_handle.c): a slot index and the slot's generation. Every
 * call looks its handle up there before touching anything, so a NULL,
 * foreign, closed or destroyed handle is refused with
 * HMD_ERROR_INVALID_HANDLE without reading freed memory, and a handle whose
 * slot was reused by a later open is still stale (the generation differs).
 * Thread rules: as the public header (one thread per context at a time).
 */
#ifndef HMD_API_INTERNAL_H
#define HMD_API_INTERNAL_H

#include <pthread.h>
#include <stdarg.h>

#include "hmd/hmd.h"
#include "optics/optics_eye.h"
#include "timing/clock.h"
#include "timing/vsync.h"
#include "tracking/fusion.h"
#include "tracking/neck.h"
#include "tracking/predict.h"
#include "tracking/track6.h"
#include "tracking/track6_ekf.h"
#include "transport/transport.h"
#include "vive/vive_config.h"
#include "vive/vive_reports.h"

#define API_ERROR_MAX 1024
#define API_SAMPLES_UNREAD_MAX 65536 /* about a minute at 1 kHz */
#define API_VSYNCS_UNREAD_MAX 8192   /* about 90 s at 90 Hz */
/* The ranges of the public time and frame arguments (hmd_tracking.h,
 * hmd_timing.h): an hour either side of the newest data, wide for any real
 * use and far from int64 overflow in every sum and product below. */
#define API_TIME_RANGE_NS 3600000000000LL       /* locate: at_ns */
#define API_TICKS_RANGE (3600ull * 48000000ull) /* ticks_to_host: an hour of 48 MHz ticks */
#define API_FRAMES_RANGE (1ull << 20)           /* predict_vsync, photon_time: 3 h at 90 Hz */
/* get_recommended_size: a twentieth of the panel still gives tens of pixels;
 * 16 times it is past any GPU's texture limit. */
#define API_RENDER_SCALE_MIN 0.05
#define API_RENDER_SCALE_MAX 16.0

typedef struct api_context api_context;
typedef struct api_device api_device;

/* A context's open devices, a list through their handle-table slots; only
 * the table (api_handle.c) reads or writes it, under its lock. Zero: empty. */
typedef struct api_handle_owner {
    uint32_t first; /* slot index + 1 of the newest device; 0 = none */
} api_handle_owner;

struct api_context {
    hmd_context *handle;           /* this context's token in the handle table */
    api_handle_owner devices;      /* the devices open on it (the table's lock) */
    uint32_t api_version;
    pthread_mutex_t lock;          /* guards last_error: devices on several threads write it */
    char last_error[API_ERROR_MAX];
};

/* A growable FIFO of fixed-size elements. */
typedef struct api_queue {
    unsigned char *data;
    size_t elem_size;
    size_t head;     /* index of the oldest element */
    size_t count;
    size_t capacity; /* in elements */
} api_queue;

int api_queue_init(api_queue *q, size_t elem_size, size_t initial_capacity);
void api_queue_free(api_queue *q);
int api_queue_push(api_queue *q, const void *elem);
/* Pops up to n elements into out; returns how many. */
size_t api_queue_pop(api_queue *q, void *out, size_t n);

struct api_device {
    hmd_device *handle;            /* this device's token in the handle table */
    api_context *ctx;
    /* Every public call holds `lock` for its whole body (API_DEVICE_LOCKED);
     * the reader thread takes it only to dispatch a report it has read, so a
     * blocking transport read never holds up a caller. Order: device lock,
     * then the context's. */
    pthread_mutex_t lock;
    pthread_cond_t samples_ready;  /* signalled by the reader after each report */
    pthread_t reader;
    int reader_running;
    int reader_stop;
    transport *transport;
    vive_device_desc desc;
    vive_imu_state imu_state;
    /* The first IMU report's samples, held until the next report confirms
     * them (vive_decode_imu): a stale one never reaches the unwrap. */
    vive_raw_sample imu_held[3];
    int imu_held_n;
    int64_t imu_held_arrival_ns;
    vive_tick_unwrap imu_ticks;
    vive_tick_unwrap vsync_ticks;  /* only until the first IMU sample arrives */
    int have_imu_ticks;
    int lh2_raw_requested;          /* the 0x28 mode was asked for (vive_lightcap_lh2.h) */
    int64_t last_imu_arrival_ns;   /* of the newest IMU sample: tells a reset from a wrap */
    api_queue samples;             /* hmd_imu_sample */
    api_queue vsyncs;              /* hmd_vsync_event */
    hmd_device_stats stats;
    int ended;                     /* replay drained */
    hmd_result pending_error;      /* fatal error held back until queued samples are read */
    optics_eye *optics[2];         /* built on first use (api_optics.c) */
    optics_eye_params optics_params; /* zero: the defaults; fuzzers ask for coarse, cheap builds */
    int pacing_live;               /* live or real-time: "now" is the host clock */
    int64_t newest_arrival_ns;     /* of the newest report read */
    clock_est clock;               /* device ticks -> host ns (api_timing.c) */
    vsync_est vsync;
    fusion_filter fusion;          /* api_tracking.c */
    predictor predict;
    neck_model neck;
    track6 track6;                 /* position from IMU + light (api_tracking.c) */
    track6_ekf track6_ekf;         /* the same from every hit (HMD_POSITION_HITS) */
    hmd_tracking_config tracking_config;
    int64_t fused_sample_ns;       /* host time of the newest fused sample */
    int optics_warp_built[2];
    struct api_light *light;       /* the light path (api_light.c) */
    api_queue *poses6;             /* api_pose6, when a tool records them (api_poses6.c) */
    double poses6_horizon_s;
    double render_scale;           /* hmd_device_open_info.render_scale, 1 when 0 */
};

/* Sets up (or restarts) the timing and tracking state from dev->desc. */
void api_timing_init(api_device *dev);
void api_tracking_init(api_device *dev);
/* The pump's hooks: every new sample, every vsync. */
void api_timing_on_vsync(api_device *dev, uint64_t ticks, int64_t arrival_ns);
void api_tracking_on_sample(api_device *dev, const hmd_imu_sample *s);
/* The pose horizon_s after the newest fused sample (a sample was fused);
 * t6: the 6-DoF filter's part. */
void api_tracking_pose_at(api_device *dev, double horizon_s, hmd_pose *out, track6_pose *t6);
/* A pose from light (headset -> light world) into the 6-DoF filter. */
void api_tracking_on_light(api_device *dev, uint64_t ticks, const double p_m[3], quat q);
/* One hit for HMD_POSITION_HITS (headset frame and the light world turned
 * into it, as the poses are); ignored for the other methods. */
void api_tracking_on_hit(api_device *dev, const lh_hit *hit, const lh_axis_cal *cal,
                         const lh_pose *world_from_station, const double s_head[3]);
/* Takes in the reports already waiting, without blocking (live, real time). */
void api_device_pump_pending(api_device *dev);
/* "Now": the host clock when live or real-time, else the newest arrival. */
int64_t api_device_now_ns(const api_device *dev);

/* An optics summary in its public form (warp fields 0 unless with_warp). */
void api_optics_export(const optics_eye_summary *s, int with_warp, hmd_eye_optics *out);
/* Frees what api_optics.c built. */
void api_optics_free(api_device *dev);

/* Opens a device on a transport the caller built (tests, fuzzers, fault
 * injection): the same config read and pump as hmd_device_open. The device
 * owns t from here on, also when this fails. */
hmd_result api_device_open_on(hmd_context *ctx, transport *t, hmd_device **out);

/* Stops, closes and frees a device (and drops its handle if still live). */
void api_device_free(api_device *dev);

/* printf into ctx->last_error; returns `result` so callers can `return api_fail(...)`. */
hmd_result api_fail(api_context *ctx, hmd_result result, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* The handle table (api_handle.c): the library's only global state, one
 * mutex-guarded array of slots, so that validity is a lookup and never a read
 * of the object itself. A device's slot is in its context's list, so
 * destroying the context closes the devices still open on it. */
typedef enum api_handle_kind { API_HANDLE_CONTEXT = 1, API_HANDLE_DEVICE = 2 } api_handle_kind;
/* A new token for obj (0 when the table is full). */
uintptr_t api_handle_add(api_handle_kind kind, void *obj, api_handle_owner *owner);
/* The live object behind token, or NULL: stale, foreign, NULL or of another kind. */
void *api_handle_get(uintptr_t token, api_handle_kind kind);
/* Removes token from the table and returns its object; only one of several
 * removals of the same token gets it (a double close frees nothing twice). */
void *api_handle_remove(uintptr_t token, api_handle_kind kind);
/* Removes up to cap devices owned by owner, writing their objects to out;
 * returns how many. */
size_t api_handle_take_owned(api_handle_owner *owner, void **out, size_t cap);

/* The object behind a public handle, or NULL when the handle is not live. */
api_context *api_context_get(const hmd_context *handle);
api_device *api_device_get(const hmd_device *handle);

/* The body of every public device call: look the public `handle` up, lock,
 * run `call` (which names the resolved object `dev`), unlock. */
#define API_DEVICE_LOCKED(handle, call)                                                           \
    do {                                                                                          \
        api_device *dev = api_device_get(handle);                                                 \
        if (!dev)                                                                                 \
            return HMD_ERROR_INVALID_HANDLE;                                                      \
        pthread_mutex_lock(&dev->lock);                                                           \
        hmd_result api_result_ = (call);                                                          \
        pthread_mutex_unlock(&dev->lock);                                                         \
        return api_result_;                                                                       \
    } while (0)

/* Reads one input report and dispatches it by id. Non-fatal problems (a report
 * of the wrong length, a bad .rec line) are counted and noted in last_error and
 * return HMD_SUCCESS; transport errors are returned as they are. */
hmd_result api_device_pump_one(api_device *dev, int timeout_ms);
/* The decoding half of the pump, for a report already read (read_result is
 * what transport_read_input returned). Called with the device lock held. */
hmd_result api_device_dispatch(api_device *dev, hmd_result read_result, const uint8_t *buf,
                               size_t len, int64_t arrival_ns);
/* The reader thread (api_reader.c): started at open when asked for, stopped
 * and joined at close. */
hmd_result api_reader_start(api_device *dev);
void api_reader_stop(api_device *dev);

#endif
