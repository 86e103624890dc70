#include "xr_device.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "api/api_internal.h"
#include "synth.h"

int64_t xr_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

int64_t xr_thread_cpu_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* HMD_XR_RENDER_SCALE: the recommended eye size's scale (0 or unset: the
 * optics' recommendation); a value that is not a number is reported and
 * ignored (one out of range fails the open with libhmd's message). */
static double render_scale_from_env(void)
{
    const char *v = getenv("HMD_XR_RENDER_SCALE");
    if (!v || !*v) return 0;
    char *end;
    double s = strtod(v, &end);
    if (*end || s < 0) {
        fprintf(stderr, "libhmd openxr: HMD_XR_RENDER_SCALE=%s ignored (a number, e.g. 0.7)\n", v);
        return 0;
    }
    return s;
}

static int open_replay(xr_headset *h, const char *path, char *err, size_t cap)
{
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path, .pacing = HMD_PACING_REALTIME,
                               .reader_thread = 1, .render_scale = render_scale_from_env()};
    hmd_result r = hmd_device_open(h->ctx, &oi, &h->dev);
    if (r != HMD_SUCCESS) {
        snprintf(err, cap, "%s", hmd_context_last_error(h->ctx));
        h->dev = NULL;
        return -1;
    }
    return 0;
}

/* The default capture lives in a file without a name: a memfd, or where
 * memfd_create is missing an O_TMPFILE file in $XDG_RUNTIME_DIR (else
 * $TMPDIR, /tmp). Nothing is created in a shared directory, so there is no
 * name to plant a symlink at, and nothing is left behind on exit, a crash
 * or SIGKILL: the file goes with its last descriptor. The synthesiser and
 * the replay reach it as /proc/self/fd/N. */
static int synth_fd_open(char *err, size_t cap)
{
    int fd = memfd_create("libhmd-openxr-default.pcap", MFD_CLOEXEC);
    if (fd >= 0)
        return fd;
    const char *dirs[] = {getenv("XDG_RUNTIME_DIR"), getenv("TMPDIR"), "/tmp"};
    for (size_t i = 0; i < sizeof dirs / sizeof dirs[0]; i++) {
        if (!dirs[i] || !*dirs[i])
            continue;
        fd = open(dirs[i], O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
        if (fd >= 0)
            return fd;
    }
    snprintf(err, cap, "cannot create an unnamed file for the synthesised capture: %s",
             strerror(errno));
    return -1;
}

static int write_synth(xr_headset *h, char *err, size_t cap)
{
    h->synth_fd = synth_fd_open(err, cap);
    if (h->synth_fd < 0)
        return -1;
    snprintf(h->synth_path, sizeof h->synth_path, "/proc/self/fd/%d", h->synth_fd);
    synth_options so = {.seed = 1, .profile = SYNTH_PROFILE_LOOK_AROUND, .seconds = 60,
                        .out_path = h->synth_path, .truth_path = "", .no_sidecar = 1};
    char e[512] = "";
    if (synth_write_capture(&so, NULL, e, sizeof e)) {
        snprintf(err, cap, "synthesising the default capture: %s", e);
        return -1;
    }
    return 0;
}

int xr_headset_open(xr_headset *h, char *err, size_t cap)
{
    memset(h, 0, sizeof *h);
    if (hmd_context_create(NULL, &h->ctx) != HMD_SUCCESS) {
        snprintf(err, cap, "cannot create a libhmd context");
        return -1;
    }
    const char *capture = getenv("HMD_CAPTURE");
    if (capture && *capture) {
        snprintf(h->source, sizeof h->source, "replay of %s (HMD_CAPTURE)", capture);
        if (open_replay(h, capture, err, cap)) goto fail;
    } else {
        hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_LIVE, .reader_thread = 1,
                                   .render_scale = render_scale_from_env()};
        if (hmd_device_open(h->ctx, &oi, &h->dev) == HMD_SUCCESS) {
            snprintf(h->source, sizeof h->source, "live headset");
        } else {
            h->dev = NULL;
            if (write_synth(h, err, cap)) goto fail;
            snprintf(h->source, sizeof h->source,
                     "synthesised default capture (in memory, %s; no headset plugged in, no "
                     "HMD_CAPTURE)",
                     h->synth_path);
            h->loop = 1;
            if (open_replay(h, h->synth_path, err, cap)) goto fail;
        }
    }
    h->info.size = sizeof h->info;
    if (hmd_device_get_info(h->dev, &h->info) != HMD_SUCCESS) {
        snprintf(err, cap, "%s", hmd_context_last_error(h->ctx));
        goto fail;
    }
    return 0;
fail:
    xr_headset_close(h);
    return -1;
}

static void remove_synth(xr_headset *h)
{
    if (!h->synth_path[0]) return;
    close(h->synth_fd);
    h->synth_path[0] = 0;
}

void xr_headset_close(xr_headset *h)
{
    if (h->dev) hmd_device_close(h->dev);
    if (h->ctx) hmd_context_destroy(h->ctx);
    remove_synth(h);
    h->dev = NULL;
    h->ctx = NULL;
}

int xr_headset_poll(xr_headset *h)
{
    if (h->lost || !h->dev) return h->lost = 1;
    api_device *d = api_device_get(h->dev);
    pthread_mutex_lock(&d->lock);
    int gone = d->ended || d->pending_error != HMD_SUCCESS;
    pthread_mutex_unlock(&d->lock);
    if (!gone) return 0;
    if (h->loop) {
        char err[512];
        hmd_device_close(h->dev);
        h->dev = NULL;
        if (open_replay(h, h->synth_path, err, sizeof err) == 0) {
            h->reopens++;
            return 0;
        }
        fprintf(stderr, "libhmd openxr: reopening %s: %s\n", h->synth_path, err);
    }
    h->lost = 1;
    return 1;
}

const struct vive_device_desc *xr_headset_desc(const xr_headset *h)
{
    return &api_device_get(h->dev)->desc;
}

void xr_headset_timing(xr_headset *h, vsync_est *v, clock_est *c)
{
    api_device *d = api_device_get(h->dev);
    pthread_mutex_lock(&d->lock);
    *v = d->vsync;
    *c = d->clock;
    pthread_mutex_unlock(&d->lock);
}

double xr_headset_refresh_hz(xr_headset *h)
{
    hmd_timing_info ti = {.size = sizeof ti};
    if (h->dev && hmd_device_get_timing(h->dev, &ti) >= 0 && ti.refresh_hz > 1) return ti.refresh_hz;
    return h->info.refresh_hz > 1 ? h->info.refresh_hz : 90.0;
}
