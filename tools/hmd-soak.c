/*
 * hmd-soak: a long synthesised capture replayed as fast as possible through
 * the whole driver (decode, clock map, vblank counter, fusion, prediction),
 * sampling the process's resident memory as it goes. It checks what a long
 * session breaks: memory that grows, a clock map that drifts, a vblank
 * counter that slips, a pose that stops being finite. `make soak` runs an
 * hour; not part of `make check`.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hmd/hmd.h"
#include "synth.h"

static long rss_kib(void)
{
    FILE *f = fopen("/proc/self/statm", "r");
    long pages_total = 0, pages_resident = 0;
    if (!f)
        return -1;
    if (fscanf(f, "%ld %ld", &pages_total, &pages_resident) != 2)
        pages_resident = -1;
    fclose(f);
    return pages_resident < 0 ? -1 : pages_resident * (sysconf(_SC_PAGESIZE) / 1024);
}

int main(int argc, char **argv)
{
    double seconds = 3600;
    const char *dir = "build";
    static const struct option opts[] = {{"seconds", required_argument, NULL, 's'},
                                         {"dir", required_argument, NULL, 'd'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    int c;
    while ((c = getopt_long(argc, argv, "s:d:h", opts, NULL)) != -1) {
        if (c == 's')
            seconds = atof(optarg);
        else if (c == 'd')
            dir = optarg;
        else {
            printf("usage: hmd-soak [--seconds S (3600)] [--dir DIR (build)]\n");
            return c == 'h' ? 0 : 2;
        }
    }
    if (!(seconds >= 60)) {
        fprintf(stderr, "hmd-soak: --seconds must be at least 60\n");
        return 2;
    }
    char path[1024], side[1100];
    snprintf(path, sizeof path, "%s/soak.pcap", dir);
    snprintf(side, sizeof side, "%s.usbdevs", path);
    synth_options so = {.seed = 1, .profile = SYNTH_PROFILE_LOOK_AROUND, .seconds = seconds,
                        .out_path = path, .truth_path = ""};
    synth_summary sum;
    char err[512];
    printf("soak: synthesising %.0f s into %s\n", seconds, path);
    fflush(stdout);
    if (synth_write_capture(&so, &sum, err, sizeof err) != 0) {
        fprintf(stderr, "hmd-soak: %s\n", err);
        return 1;
    }

    hmd_context *ctx;
    hmd_device *dev;
    hmd_context_create(NULL, &ctx);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    if (hmd_device_open(ctx, &oi, &dev) != HMD_SUCCESS) {
        fprintf(stderr, "hmd-soak: %s\n", hmd_context_last_error(ctx));
        return 1;
    }
    enum { CHUNK = 4096 };
    static hmd_imu_sample buf[CHUNK];
    long rss_first = -1, rss_warm = -1, rss_last = -1, rss_max = 0;
    uint64_t samples = 0, bad_poses = 0, t0_ticks = 0, next_check_ticks = 0, checks = 0;
    int64_t ref_ns = 0;
    uint64_t ref_ticks = 0;
    double worst_drift_us = 0;
    hmd_result r;
    for (;;) {
        uint32_t n = 0;
        r = hmd_device_read_samples(dev, -1, CHUNK, &n, buf);
        if (n == 0 && r != HMD_SUCCESS)
            break;
        const hmd_imu_sample *last = &buf[n - 1];
        if (samples == 0) {
            t0_ticks = buf[0].ticks;
            next_check_ticks = t0_ticks + 10ull * 48000000ull; /* the clock settles */
        }
        samples += n;
        hmd_pose p;
        hmd_device_locate(dev, last->sample_ns + 20000000, &p);
        for (int k = 0; k < 4; k++)
            bad_poses += !isfinite(p.orientation[k]);
        if (last->ticks >= next_check_ticks) {
            /* Once a minute of device time: memory, and the mapped clock's
             * drift from the synthesiser's line since the first check. */
            long kib = rss_kib();
            if (rss_first < 0)
                rss_first = kib;
            /* The queues reach their caps within the first minutes (8192
             * vsyncs are 90 s); from 5 min on memory must stay flat. */
            if (rss_warm < 0 && (last->ticks - t0_ticks >= 300ull * 48000000ull || seconds < 600))
                rss_warm = kib;
            rss_last = kib;
            if (kib > rss_max)
                rss_max = kib;
            if (checks == 0) {
                ref_ns = last->sample_ns;
                ref_ticks = last->ticks;
            } else {
                double dev_ns = (double)(last->ticks - ref_ticks) * 125.0 / 6.0;
                double truth_ns = dev_ns * (1.0 + sum.clock_skew_ppm * 1e-6);
                double drift_us = ((double)(last->sample_ns - ref_ns) - truth_ns) * 1e-3;
                if (fabs(drift_us) > fabs(worst_drift_us))
                    worst_drift_us = drift_us;
            }
            checks++;
            next_check_ticks = last->ticks + 60ull * 48000000ull;
        }
        if (r != HMD_SUCCESS)
            break;
    }
    hmd_timing_info ti = {.size = sizeof ti};
    hmd_device_stats st = {.size = sizeof st};
    hmd_device_get_timing(dev, &ti);
    hmd_device_get_stats(dev, &st);
    uint64_t want_frame = sum.vsync_last_delivered - sum.vsync_first_delivered;
    printf("soak: %.0f s of capture, %llu samples (%llu synthesised), %llu vsync reports\n",
           (double)(buf[0].ticks - t0_ticks) / 48e6, (unsigned long long)samples,
           (unsigned long long)sum.imu_samples, (unsigned long long)ti.vsync_reports);
    printf("soak: RSS %ld KiB after 10 s, %ld KiB after 5 min, %ld KiB at the end, %ld KiB at most "
           "(%llu checks)\n", rss_first, rss_warm, rss_last, rss_max, (unsigned long long)checks);
    printf("soak: clock map drift from the true line, worst %.2f us (bound 50 us); skew %.4f ppm "
           "(true %.4f)\n", worst_drift_us, ti.clock_skew_ppm, sum.clock_skew_ppm);
    printf("soak: vblank counter %llu, expected %llu; %llu non-finite poses\n",
           (unsigned long long)ti.frame_id, (unsigned long long)want_frame,
           (unsigned long long)bad_poses);
    int ok = r == HMD_END_OF_STREAM && bad_poses == 0 && fabs(worst_drift_us) < 50 &&
             ti.frame_id == want_frame && rss_last <= rss_warm + 256;
    printf("soak: %s\n", ok ? "passed" : "FAILED");
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    unlink(path);
    unlink(side);
    return ok ? 0 : 1;
}
