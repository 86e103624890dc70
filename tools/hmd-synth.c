/*
 * hmd-synth: writes a synthetic Vive capture (usbmon pcap) and its ground
 * truth, or adds panel vsyncs to a real capture. The work is in
 * tools/lib/synth*.c; this file is the command line.
 */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "synth.h"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: hmd-synth [--seed N] [--profile P] [--seconds S] -o OUT.pcap\n"
            "                 [--truth FILE | --no-truth] [--clean] [--noiseless]\n"
            "                 [--light [--reflections]]\n"
            "       hmd-synth --augment REAL.pcap[.gz] [--seed N] -o OUT.pcap [--truth FILE]\n"
            "\n"
            "Writes a synthetic HTC Vive capture (28de:2000, bus 1 dev 5) as usbmon pcap\n"
            "(link type 220, ns timestamps): the config read at 0.1 s, then IMU reports\n"
            "(0x20, 1 kHz) and panel vsync reports (0x25, 89.53 Hz), with USB delays,\n"
            "bursts, lost reports, the tick wrap at ~5 s and gyro saturation on fast\n"
            "turns. The same options always give the same bytes.\n"
            "\n"
            "  --seed N        seed of everything random (default 1)\n"
            "  --profile P     still | look-around | fast-turn | shake | walk (default\n"
            "                  look-around; walk moves the head over +-0.5 m)\n"
            "  --seconds S     seconds of IMU data (default 10)\n"
            "  -o OUT          the capture; OUT.usbdevs is written beside it\n"
            "  --truth FILE    ground truth CSV (default OUT.truth.csv; its '#' lines\n"
            "                  describe the columns)\n"
            "  --no-truth      write no truth CSV\n"
            "  --clean         no drops, bursts, jitter or light pulses; fixed USB delay\n"
            "  --noiseless     no sensor noise or bias drift\n"
            "  --light         two Lighthouse 1.0 base stations: sync flashes (with OOTX) and\n"
            "                  sweep hits as 0x25 light entries, the sensor model in the config;\n"
            "                  the truth gains station and hit rows\n"
            "  --reflections   with --light: extra pulses (reflections, strays)\n"
            "  --augment REAL  copy REAL (classic pcap, plain or .gz, link type 189/220)\n"
            "                  adding 0x25 vsync reports timed by its IMU ticks\n"
            "  -h, --help      this text\n");
}

static int parse_u64(const char *s, uint64_t *out)
{
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 0);
    if (errno || end == s || *end || s[0] == '-') return -1;
    *out = v;
    return 0;
}

int main(int argc, char **argv)
{
    synth_options opt = {0};
    opt.seed = 1;
    opt.profile = SYNTH_PROFILE_LOOK_AROUND;
    opt.seconds = 10;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        int takes = !strcmp(a, "--seed") || !strcmp(a, "--profile") || !strcmp(a, "--seconds") ||
                    !strcmp(a, "-o") || !strcmp(a, "--truth") || !strcmp(a, "--augment");
        if (takes && !v) {
            fprintf(stderr, "hmd-synth: %s needs a value\n", a);
            return 2;
        }
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--seed")) {
            if (parse_u64(v, &opt.seed)) {
                fprintf(stderr, "hmd-synth: --seed '%s' is not a non-negative integer\n", v);
                return 2;
            }
        } else if (!strcmp(a, "--profile")) {
            int p = synth_profile_from_name(v);
            if (p < 0) {
                fprintf(stderr,
                        "hmd-synth: unknown profile '%s' (still, look-around, fast-turn, shake, "
                        "walk)\n",
                        v);
                return 2;
            }
            opt.profile = (synth_profile)p;
        } else if (!strcmp(a, "--seconds")) {
            char *end;
            opt.seconds = strtod(v, &end);
            if (end == v || *end || !(opt.seconds > 0)) {
                fprintf(stderr, "hmd-synth: --seconds '%s' is not a positive number\n", v);
                return 2;
            }
        } else if (!strcmp(a, "-o")) {
            opt.out_path = v;
        } else if (!strcmp(a, "--truth")) {
            opt.truth_path = v;
        } else if (!strcmp(a, "--augment")) {
            opt.augment_path = v;
        } else if (!strcmp(a, "--no-truth")) {
            opt.truth_path = "";
        } else if (!strcmp(a, "--clean")) {
            opt.clean = 1;
        } else if (!strcmp(a, "--noiseless")) {
            opt.noiseless = 1;
        } else if (!strcmp(a, "--light")) {
            opt.light = 1;
        } else if (!strcmp(a, "--reflections")) {
            opt.reflections = 1;
        } else {
            fprintf(stderr, "hmd-synth: unknown argument '%s' (try --help)\n", a);
            return 2;
        }
        if (takes) i++;
    }
    if (!opt.out_path) {
        fprintf(stderr, "hmd-synth: no output file: give -o OUT.pcap (try --help)\n");
        return 2;
    }
    char err[1024] = "";
    synth_summary s;
    if (synth_write_capture(&opt, &s, err, sizeof err)) {
        fprintf(stderr, "hmd-synth: %s\n", err);
        return 1;
    }
    if (opt.augment_path)
        printf("%s: %" PRIu64 " records; %" PRIu64 " vsyncs added (%" PRIu64
               " left out as lost), timed by %" PRIu64 " IMU reports\n",
               opt.out_path, s.records, s.vsyncs - s.vsyncs_dropped, s.vsyncs_dropped,
               s.imu_reports);
    else
        printf("%s: %" PRIu64 " records; %" PRIu64 " IMU samples in %" PRIu64 " reports (%" PRIu64
               " lost, %" PRIu64 " gaps, %" PRIu64 " bursts); %" PRIu64 " vsyncs (%" PRIu64
               " lost); ticks wrap at %.3f s; clock skew %+.3f ppm\n",
               opt.out_path, s.records, s.imu_samples, s.imu_reports, s.imu_reports_dropped,
               s.imu_gaps, s.imu_bursts, s.vsyncs, s.vsyncs_dropped, s.wrap_at_s,
               s.clock_skew_ppm);
    if (opt.light)
        printf("light: %" PRIu64 " syncs, %" PRIu64 " sweep hits, %" PRIu64
               " extra pulses, in %" PRIu64 " reports (%" PRIu64 " lost)\n",
               s.light_syncs, s.light_hits, s.light_extra, s.light_reports,
               s.light_reports_dropped);
    return 0;
}
