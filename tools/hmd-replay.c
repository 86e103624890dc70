/*
 * hmd-replay: replays a capture through the same code path as a live headset
 * and prints what the stream holds: the device, its calibration, and the
 * sample timing (spacing, gaps, duplicates, saturation, vsyncs).
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "hmd/hmd.h"
#include "optics_report.h"
#include "replay_summary.h"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: hmd-replay CAPTURE [--device BUS:DEV] [--csv FILE] [--realtime] [--optics]\n"
            "\n"
            "Replays a usbmon capture (pcap/pcapng, .gz ok) or a libsurvive .rec(.gz)\n"
            "through libhmd and prints a summary of the headset and its IMU stream.\n"
            "  --device BUS:DEV  choose the headset in a capture of several devices\n"
            "                    (default: the .usbdevs sidecar, else by its traffic)\n"
            "  --csv FILE        one row per sample: host_ns,ticks,seq,acc_x,acc_y,acc_z,\n"
            "                    gyro_x,gyro_y,gyro_z,flags (m/s^2, rad/s, headset frame)\n"
            "  --realtime        pace the replay at the captured rate (default: as fast\n"
            "                    as possible)\n"
            "  --optics          also print each eye's optics from the headset's config:\n"
            "                    FOV tangents, recommended size, hidden-area mesh, warp mesh\n");
}

static int parse_device(const char *s, int *bus, int *dev)
{
    char *end = NULL;
    errno = 0;
    long b = strtol(s, &end, 10);
    if (errno || end == s || *end != ':')
        return -1;
    const char *d = end + 1;
    long n = strtol(d, &end, 10);
    if (errno || end == d || *end || b < 0 || b > 65535 || n <= 0 || n > 255)
        return -1;
    *bus = (int)b;
    *dev = (int)n;
    return 0;
}

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void progress_bar(double share)
{
    int width = 40, filled = (int)(share * width + 0.5);
    if (filled > width)
        filled = width;
    fprintf(stderr, "\r[%.*s%*s] %3d%%", filled, "########################################",
            width - filled, "", (int)(share * 100 + 0.5));
}

int main(int argc, char **argv)
{
    hmd_device_open_info oi = {.source = HMD_SOURCE_REPLAY, .pacing = HMD_PACING_FAST};
    const char *csv_path = NULL;
    int want_optics = 0;
    static const struct option opts[] = {
        {"device", required_argument, NULL, 'd'}, {"csv", required_argument, NULL, 'c'},
        {"realtime", no_argument, NULL, 'r'},     {"help", no_argument, NULL, 'h'},
        {"optics", no_argument, NULL, 'o'},
        {NULL, 0, NULL, 0}};
    int c;
    while ((c = getopt_long(argc, argv, "d:c:rh", opts, NULL)) != -1) {
        switch (c) {
        case 'd':
            if (parse_device(optarg, &oi.usb_bus, &oi.usb_devnum) != 0) {
                fprintf(stderr, "hmd-replay: --device wants BUS:DEV (e.g. 1:62), not '%s'\n", optarg);
                return 2;
            }
            break;
        case 'c': csv_path = optarg; break;
        case 'r': oi.pacing = HMD_PACING_REALTIME; break;
        case 'o': want_optics = 1; break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
    }
    if (optind != argc - 1) {
        usage(stderr);
        return 2;
    }
    oi.path = argv[optind];

    hmd_context *ctx = NULL;
    if (hmd_context_create(NULL, &ctx) != HMD_SUCCESS) {
        fprintf(stderr, "hmd-replay: cannot create a context\n");
        return 1;
    }
    hmd_device *dev = NULL;
    hmd_result r = hmd_device_open(ctx, &oi, &dev);
    if (r != HMD_SUCCESS) {
        fprintf(stderr, "hmd-replay: %s (%s)\n", hmd_context_last_error(ctx), hmd_result_string(r));
        hmd_context_destroy(ctx);
        return 1;
    }
    FILE *csv = NULL;
    if (csv_path) {
        csv = fopen(csv_path, "w");
        if (!csv) {
            fprintf(stderr, "hmd-replay: %s: %s\n", csv_path, strerror(errno));
            hmd_device_close(dev);
            hmd_context_destroy(ctx);
            return 1;
        }
        replay_csv_header(csv);
    }

    replay_summary sum;
    replay_summary_init(&sum);
    enum { CHUNK = 4096 };
    hmd_imu_sample *buf = malloc(CHUNK * sizeof *buf);
    int show_progress = isatty(STDERR_FILENO);
    double next_draw = wall_s();
    int rc = 0;
    for (;;) {
        uint32_t n = 0;
        r = hmd_device_read_samples(dev, -1, CHUNK, &n, buf);
        for (uint32_t i = 0; i < n; i++) {
            replay_summary_add(&sum, &buf[i]);
            if (csv)
                replay_csv_row(csv, &buf[i]);
        }
        if (show_progress && wall_s() >= next_draw) {
            hmd_device_stats st;
            hmd_device_get_stats(dev, &st);
            progress_bar(st.replay_progress);
            next_draw = wall_s() + 0.1;
        }
        if (r == HMD_END_OF_STREAM)
            break;
        if (r < 0) {
            fprintf(stderr, "%shmd-replay: %s (%s)\n", show_progress ? "\n" : "",
                    hmd_context_last_error(ctx), hmd_result_string(r));
            rc = 1;
            break;
        }
    }
    if (show_progress)
        fprintf(stderr, "\r%*s\r", 48, "");
    free(buf);
    uint32_t nv = 0;
    hmd_device_read_vsyncs(dev, 0, &nv, NULL);

    hmd_device_info info;
    hmd_device_stats st;
    hmd_device_get_info(dev, &info);
    hmd_device_get_stats(dev, &st);
    replay_summary_print(stdout, oi.path, &info, &st, &sum);
    if (st.bad_reports)
        printf("last problem: %s\n", hmd_context_last_error(ctx));
    for (int eye = 0; want_optics && eye < 2; eye++) {
        hmd_eye_optics eo;
        r = hmd_device_get_eye_optics(dev, (hmd_eye)eye, 1, &eo);
        if (r != HMD_SUCCESS) {
            fprintf(stderr, "hmd-replay: %s (%s)\n", hmd_context_last_error(ctx), hmd_result_string(r));
            rc = 1;
            break;
        }
        optics_report_print(stdout, "optics       ", eye, &eo);
    }
    if (csv && fclose(csv) != 0) {
        fprintf(stderr, "hmd-replay: %s: %s\n", csv_path, strerror(errno));
        rc = 1;
    }
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    return rc;
}
