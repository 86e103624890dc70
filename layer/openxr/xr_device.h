/*
 * xr_device: which headset the runtime drives, and its pose and timing.
 *
 *   a headset plugged in      live (hidraw), read on libhmd's reader thread
 *   HMD_CAPTURE=path          that capture, replayed in real time; when it
 *                             ends the device is gone (sessions: LOSS_PENDING)
 *   neither                   the synthesised default capture (synth.h, seed
 *                             1, look-around, 60 s) in an unnamed file
 *                             (memfd; nothing on disk, nothing left), replayed
 *                             in real time and reopened when it ends, so a
 *                             session can run for as long as the app likes
 * Thread rules: the runtime's lock; the device's own lock is taken only to
 * copy the timing state (the reader thread updates it).
 */
#ifndef HMD_XR_DEVICE_H
#define HMD_XR_DEVICE_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"
#include "timing/clock.h"
#include "timing/vsync.h"

struct vive_device_desc;

typedef struct xr_headset {
    hmd_context *ctx;
    hmd_device *dev;
    hmd_device_info info;
    char source[600];          /* for messages: "live", "replay of PATH", … */
    char synth_path[256];      /* /proc/self/fd/N of the default capture; "" none */
    int synth_fd;              /* its unnamed file, closed at close */
    int loop;                  /* reopen when the replay ends */
    int lost;
    uint64_t reopens;
} xr_headset;

/* 0, or -1 with a message. */
int xr_headset_open(xr_headset *h, char *err, size_t cap);
void xr_headset_close(xr_headset *h);
/* Notices the end of a replay: reopens a looping one, else marks lost.
 * Returns h->lost. */
int xr_headset_poll(xr_headset *h);
const struct vive_device_desc *xr_headset_desc(const xr_headset *h);
/* Copies of the timing state, for the pacer (no locks held after). */
void xr_headset_timing(xr_headset *h, vsync_est *v, clock_est *c);
double xr_headset_refresh_hz(xr_headset *h);

int64_t xr_now_ns(void);
/* CPU time of the calling thread (the runtime's share of a frame). */
int64_t xr_thread_cpu_ns(void);

#endif
