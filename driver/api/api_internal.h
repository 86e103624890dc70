/*
 * api: the glue between the public handles (include/hmd/hmd.h) and the
 * stages below. A device owns its transport, its decoded description and the
 * queues of decoded samples and vsyncs; the context owns the last-error text.
 *
 * Handles carry a magic number that close/destroy clears, so a NULL, foreign
 * or already-closed handle is refused with HMD_ERROR_INVALID_HANDLE instead
 * of being used (a freed handle is still undefined behaviour, as in OpenXR).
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
#include "transport/transport.h"
#include "vive/vive_config.h"
#include "vive/vive_reports.h"

#define API_CONTEXT_MAGIC 0x484d4443u /* "HMDC" */
#define API_DEVICE_MAGIC 0x484d4444u  /* "HMDD" */
#define API_ERROR_MAX 1024
#define API_SAMPLES_UNREAD_MAX 65536 /* about a minute at 1 kHz */
#define API_VSYNCS_UNREAD_MAX 8192   /* about 90 s at 90 Hz */

struct hmd_context {
    uint32_t magic;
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

struct hmd_device {
    uint32_t magic;
    hmd_context *ctx;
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
    vive_tick_unwrap imu_ticks;
    vive_tick_unwrap vsync_ticks;  /* only until the first IMU sample arrives */
    int have_imu_ticks;
    int64_t last_imu_arrival_ns;   /* of the newest IMU sample: tells a reset from a wrap */
    api_queue samples;             /* hmd_imu_sample */
    api_queue vsyncs;              /* hmd_vsync_event */
    hmd_device_stats stats;
    int ended;                     /* replay drained */
    hmd_result pending_error;      /* fatal error held back until queued samples are read */
    optics_eye *optics[2];         /* built on first use (api_optics.c) */
    int pacing_live;               /* live or real-time: "now" is the host clock */
    int64_t newest_arrival_ns;     /* of the newest report read */
    clock_est clock;               /* device ticks -> host ns (api_timing.c) */
    vsync_est vsync;
    fusion_filter fusion;          /* api_tracking.c */
    predictor predict;
    neck_model neck;
    hmd_tracking_config tracking_config;
    int64_t fused_sample_ns;       /* host time of the newest fused sample */
    int optics_warp_built[2];
};

/* Sets up (or restarts) the timing and tracking state from dev->desc. */
void api_timing_init(hmd_device *dev);
void api_tracking_init(hmd_device *dev);
/* The pump's hooks: every new sample, every vsync. */
void api_timing_on_vsync(hmd_device *dev, uint64_t ticks, int64_t arrival_ns);
void api_tracking_on_sample(hmd_device *dev, const hmd_imu_sample *s);
/* Takes in the reports already waiting, without blocking (live, real time). */
void api_device_pump_pending(hmd_device *dev);
/* "Now": the host clock when live or real-time, else the newest arrival. */
int64_t api_device_now_ns(const hmd_device *dev);

/* An optics summary in its public form (warp fields 0 unless with_warp). */
void api_optics_export(const optics_eye_summary *s, int with_warp, hmd_eye_optics *out);
/* Frees what api_optics.c built. */
void api_optics_free(hmd_device *dev);

/* Opens a device on a transport the caller built (tests, fuzzers, fault
 * injection): the same config read and pump as hmd_device_open. The device
 * owns t from here on, also when this fails. */
hmd_result api_device_open_on(hmd_context *ctx, transport *t, hmd_device **out);

/* printf into ctx->last_error; returns `result` so callers can `return api_fail(...)`. */
hmd_result api_fail(hmd_context *ctx, hmd_result result, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

int api_context_valid(const hmd_context *ctx);

/* The body of every public device call: validate, lock, run, unlock. */
#define API_DEVICE_LOCKED(dev, call)                                                              \
    do {                                                                                          \
        if (!api_device_valid(dev))                                                               \
            return HMD_ERROR_INVALID_HANDLE;                                                      \
        pthread_mutex_lock(&(dev)->lock);                                                         \
        hmd_result api_result_ = (call);                                                          \
        pthread_mutex_unlock(&(dev)->lock);                                                       \
        return api_result_;                                                                       \
    } while (0)
int api_device_valid(const hmd_device *dev);

/* Reads one input report and dispatches it by id. Non-fatal problems (a report
 * of the wrong length, a bad .rec line) are counted and noted in last_error and
 * return HMD_SUCCESS; transport errors are returned as they are. */
hmd_result api_device_pump_one(hmd_device *dev, int timeout_ms);
/* The decoding half of the pump, for a report already read (read_result is
 * what transport_read_input returned). Called with the device lock held. */
hmd_result api_device_dispatch(hmd_device *dev, hmd_result read_result, const uint8_t *buf,
                               size_t len, int64_t arrival_ns);
/* The reader thread (api_reader.c): started at open when asked for, stopped
 * and joined at close. */
hmd_result api_reader_start(hmd_device *dev);
void api_reader_stop(hmd_device *dev);

#endif
