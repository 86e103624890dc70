/*
 * synth_capture: a synthesised capture in a fresh temp folder, and its
 * removal (the capture, its truth CSV and sidecar, the folder), for the tests
 * that replay one through the public API. Header-only (static inline)
 * because the tests are separate binaries and the build compiles only
 * tests/test_*.c.
 */
#ifndef HMD_TESTS_SYNTH_CAPTURE_H
#define HMD_TESTS_SYNTH_CAPTURE_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hmd/hmd.h"
#include "synth.h"

typedef struct synth_capture {
    char dir[64], path[128], truth[160], sidecar[160];
} synth_capture;

/* NULL when the folder or the capture cannot be written. */
static inline synth_capture *synth_capture_make(const synth_options *opt)
{
    synth_capture *f = calloc(1, sizeof *f);
    if (!f)
        return NULL;
    strcpy(f->dir, "/tmp/hmd-test-XXXXXX");
    if (!mkdtemp(f->dir)) {
        free(f);
        return NULL;
    }
    snprintf(f->path, sizeof f->path, "%s/t.pcap", f->dir);
    snprintf(f->truth, sizeof f->truth, "%s.truth.csv", f->path);
    snprintf(f->sidecar, sizeof f->sidecar, "%s.usbdevs", f->path);
    synth_options o = *opt;
    o.out_path = f->path;
    char err[256];
    if (synth_write_capture(&o, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "synth_capture_make: %s\n", err);
        rmdir(f->dir);
        free(f);
        return NULL;
    }
    return f;
}

/* The capture opened for replay on a fresh context: HMD_SUCCESS, else the
 * failing call's result with nothing left open. */
static inline hmd_result synth_capture_open(const synth_capture *f, hmd_context **ctx, hmd_device **dev)
{
    hmd_result r = hmd_context_create(NULL, ctx);
    if (r != HMD_SUCCESS)
        return r;
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = f->path};
    r = hmd_device_open(*ctx, &oi, dev);
    if (r != HMD_SUCCESS)
        hmd_context_destroy(*ctx);
    return r;
}

static inline void synth_capture_free(synth_capture *f)
{
    if (!f)
        return;
    unlink(f->path);
    unlink(f->truth);
    unlink(f->sidecar);
    rmdir(f->dir);
    free(f);
}

#endif
