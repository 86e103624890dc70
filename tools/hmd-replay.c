/*
 * hmd-replay: replays a capture through the same code path as a live headset
 * and prints what the stream holds: the device, its calibration, and the
 * sample timing (spacing, gaps, duplicates, saturation, vsyncs); on request
 * the optics, the timing estimates and the prediction error.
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
#include "predict_eval.h"
#include "replay_light.h"
#include "replay_pose6.h"
#include "replay_summary.h"
#include "timing_replay.h"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: hmd-replay CAPTURE [--device BUS:DEV] [--csv FILE] [--realtime]\n"
            "                  [--optics] [--timing [--truth FILE]]\n"
            "                  [--predict MS [--fusion NAME] [--predictor NAME]] [--poses FILE]\n"
            "                  [--light-poses FILE] [--position poses|hits]\n"
            "\n"
            "Replays a usbmon capture (pcap/pcapng, .gz ok) or a libsurvive .rec(.gz)\n"
            "through libhmd and prints a summary of the headset and its IMU stream.\n"
            "  --device BUS:DEV  choose the headset in a capture of several devices\n"
            "                    (default: the .usbdevs sidecar, else by its traffic)\n"
            "  --csv FILE        one row per sample: host_ns,ticks,seq,acc_x,acc_y,acc_z,\n"
            "                    gyro_x,gyro_y,gyro_z,flags (m/s^2, rad/s, headset frame);\n"
            "                    with --predict: t_ns,ticks,qw,qx,qy,qz,pw,px,py,pz,wx,wy,wz,\n"
            "                    flags,ppx,ppy,ppz: q fused at t, p predicted for t+MS from data\n"
            "                    up to t; pp the device's position predicted for t+MS (light +\n"
            "                    IMU, else the neck model; m)\n"
            "  --realtime        pace the replay at the captured rate (default: as fast\n"
            "                    as possible)\n"
            "  --optics          each eye's optics from the headset's config: FOV tangents,\n"
            "                    recommended size, hidden-area mesh, warp mesh\n"
            "  --timing          the device clock map, the refresh period and vblank counter;\n"
            "                    with --truth (default CAPTURE.truth.csv when present, as\n"
            "                    hmd-synth writes it) their error against the ground truth\n"
            "  --predict MS      prediction MS ahead: error against the orientation the\n"
            "                    full-data filter reaches at t+MS (the data after t is used\n"
            "                    only as that reference), mean/p50/p99/max in degrees\n"
            "  --fusion NAME     gyro, complementary, mahony, madgwick, eskf (default eskf)\n"
            "  --predictor NAME  hold, const-vel, const-acc, speed-scaled, des, kalman,\n"
            "                    adaptive (default adaptive)\n"
            "  --poses FILE      the fused pose (light + IMU) after every IMU sample once\n"
            "                    the light has made a world: t_ns,ticks,px,py,pz,qw,qx,qy,\n"
            "                    qz,flags,sigma (metres, headset to world; flags HMD_POSE_*)\n"
            "  --light-poses FILE one row per pose solved from the lighthouses' light:\n"
            "                    t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,residual (metres,\n"
            "                    headset to world, origin at the headset's start; rad)\n"
            "  --position M      how light makes the position: poses (default: each solved\n"
            "                    pose, track6) or hits (each sweep hit in an EKF, track6_ekf)\n");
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

typedef struct replay_opts {
    hmd_device_open_info open;
    const char *csv_path, *truth_path, *poses_path, *light_poses_path;
    int optics, timing, predict;
    hmd_position_method position;
    double predict_ms;
    fusion_method fusion;
    predict_method predictor;
} replay_opts;

static int parse_method(const char *arg, int count, const char *(*name)(int), int *out)
{
    for (int m = 1; m < count; m++) {
        if (strcmp(arg, name(m)) == 0) {
            *out = m;
            return 0;
        }
    }
    return -1;
}
static const char *fusion_name_i(int m) { return fusion_method_name((fusion_method)m); }
static const char *predict_name_i(int m) { return predict_method_name((predict_method)m); }

/* 0 to go on, else the exit code. */
static int parse_args(int argc, char **argv, replay_opts *o)
{
    static const struct option opts[] = {
        {"device", required_argument, NULL, 'd'}, {"csv", required_argument, NULL, 'c'},
        {"realtime", no_argument, NULL, 'r'},     {"help", no_argument, NULL, 'h'},
        {"optics", no_argument, NULL, 'o'},       {"timing", no_argument, NULL, 't'},
        {"truth", required_argument, NULL, 'T'},  {"predict", required_argument, NULL, 'p'},
        {"fusion", required_argument, NULL, 'f'}, {"predictor", required_argument, NULL, 'P'},
        {"poses", required_argument, NULL, 'L'},  {"light-poses", required_argument, NULL, 'G'},
        {"position", required_argument, NULL, 'Q'}, {NULL, 0, NULL, 0}};
    int c, m;
    char *end;
    while ((c = getopt_long(argc, argv, "d:c:rh", opts, NULL)) != -1) {
        switch (c) {
        case 'd':
            if (parse_device(optarg, &o->open.usb_bus, &o->open.usb_devnum) != 0) {
                fprintf(stderr, "hmd-replay: --device wants BUS:DEV (e.g. 1:62), not '%s'\n", optarg);
                return 2;
            }
            break;
        case 'c': o->csv_path = optarg; break;
        case 'L': o->poses_path = optarg; break;
        case 'G': o->light_poses_path = optarg; break;
        case 'r': o->open.pacing = HMD_PACING_REALTIME; break;
        case 'o': o->optics = 1; break;
        case 't': o->timing = 1; break;
        case 'T': o->truth_path = optarg; break;
        case 'p':
            o->predict = 1;
            o->predict_ms = strtod(optarg, &end);
            if (*end || !(o->predict_ms >= 0 && o->predict_ms <= 1000)) {
                fprintf(stderr, "hmd-replay: --predict wants milliseconds 0..1000, not '%s'\n", optarg);
                return 2;
            }
            break;
        case 'f':
            if (parse_method(optarg, FUSION_METHOD_COUNT, fusion_name_i, &m) != 0) {
                fprintf(stderr, "hmd-replay: unknown --fusion '%s'\n", optarg);
                return 2;
            }
            o->fusion = (fusion_method)m;
            break;
        case 'P':
            if (parse_method(optarg, PREDICT_METHOD_COUNT, predict_name_i, &m) != 0) {
                fprintf(stderr, "hmd-replay: unknown --predictor '%s'\n", optarg);
                return 2;
            }
            o->predictor = (predict_method)m;
            break;
        case 'Q':
            if (strcmp(optarg, "poses") && strcmp(optarg, "hits")) {
                fprintf(stderr, "hmd-replay: --position wants poses or hits, not '%s'\n", optarg);
                return 2;
            }
            o->position = optarg[0] == 'h' ? HMD_POSITION_HITS : HMD_POSITION_POSES;
            break;
        case 'h': usage(stdout); return -1;
        default: usage(stderr); return 2;
        }
    }
    if (optind != argc - 1) {
        usage(stderr);
        return 2;
    }
    o->open.path = argv[optind];
    return 0;
}

/* Keeps every sample when --predict needs the whole stream. */
typedef struct sample_store {
    hmd_imu_sample *s;
    size_t n, cap;
} sample_store;

static int store_add(sample_store *st, const hmd_imu_sample *x, uint32_t n)
{
    if (st->n + n > st->cap) {
        size_t cap = st->cap ? st->cap * 2 : 1 << 14;
        while (cap < st->n + n)
            cap *= 2;
        hmd_imu_sample *bigger = realloc(st->s, cap * sizeof *bigger);
        if (!bigger)
            return -1;
        st->s = bigger;
        st->cap = cap;
    }
    memcpy(st->s + st->n, x, n * sizeof *x);
    st->n += n;
    return 0;
}

static int run_predict(const replay_opts *o, const sample_store *st, FILE *csv, const replay_pose6 *pose6)
{
    predict_eval_row *rows = csv ? calloc(st->n ? st->n : 1, sizeof *rows) : NULL;
    predict_eval_opts po = {.fusion = o->fusion, .predictor = o->predictor,
                            .horizon_s = o->predict_ms * 1e-3, .rows = rows};
    predict_eval_stats ps;
    if ((csv && !rows) || predict_eval_run(st->s, st->n, &po, &ps) != 0) {
        fprintf(stderr, "hmd-replay: out of memory for --predict\n");
        free(rows);
        return 1;
    }
    printf("predict      %.0f ms, fusion %s, predictor %s: error vs the full-data filter at t+h "
           "(%zu samples after 2 s): mean %.4f, p50 %.4f, p99 %.4f, max %.4f, rms %.4f deg\n",
           o->predict_ms, fusion_method_name(o->fusion ? o->fusion : FUSION_ESKF),
           predict_method_name(o->predictor ? o->predictor : PREDICT_ADAPTIVE), ps.scored,
           ps.mean_deg, ps.p50_deg, ps.p99_deg, ps.max_deg, ps.rms_deg);
    size_t cursor = 0;
    for (size_t k = 0; csv && k < st->n; k++) {
        const predict_eval_row *r = &rows[k];
        double pp[3] = {NAN, NAN, NAN};
        replay_pose6_predicted(pose6, &cursor, st->s[k].ticks, pp);
        fprintf(csv, "%lld,%llu,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.7f,%.7f,%.7f,%u,%.6f,%.6f,%.6f\n",
                (long long)st->s[k].sample_ns, (unsigned long long)st->s[k].ticks, r->q.w, r->q.x,
                r->q.y, r->q.z, r->p.w, r->p.x, r->p.y, r->p.z, r->omega_rad_s[0],
                r->omega_rad_s[1], r->omega_rad_s[2], r->fusion_flags, pp[0], pp[1], pp[2]);
    }
    free(rows);
    return 0;
}

int main(int argc, char **argv)
{
    replay_opts o = {.open = {.size = sizeof(hmd_device_open_info), .source = HMD_SOURCE_REPLAY, .pacing = HMD_PACING_FAST}};
    int rc = parse_args(argc, argv, &o);
    if (rc)
        return rc < 0 ? 0 : rc;

    hmd_context *ctx = NULL;
    if (hmd_context_create(NULL, &ctx) != HMD_SUCCESS) {
        fprintf(stderr, "hmd-replay: cannot create a context\n");
        return 1;
    }
    hmd_device *dev = NULL;
    hmd_result r = hmd_device_open(ctx, &o.open, &dev);
    if (r != HMD_SUCCESS) {
        fprintf(stderr, "hmd-replay: %s (%s)\n", hmd_context_last_error(ctx), hmd_result_string(r));
        hmd_context_destroy(ctx);
        return 1;
    }
    hmd_tracking_config tc = {.size = sizeof tc, .position = o.position};
    if (o.position && hmd_device_set_tracking(dev, &tc) != HMD_SUCCESS)
        fprintf(stderr, "hmd-replay: %s\n", hmd_context_last_error(ctx));
    hmd_device_info info = {.size = sizeof info};
    hmd_device_get_info(dev, &info);
    FILE *csv = NULL;
    if (o.csv_path) {
        csv = fopen(o.csv_path, "w");
        if (!csv) {
            fprintf(stderr, "hmd-replay: %s: %s\n", o.csv_path, strerror(errno));
            hmd_device_close(dev);
            hmd_context_destroy(ctx);
            return 1;
        }
        if (o.predict)
            fprintf(csv, "t_ns,ticks,qw,qx,qy,qz,pw,px,py,pz,wx,wy,wz,flags,ppx,ppy,ppz\n");
        else
            replay_csv_header(csv);
    }
    timing_replay tr;
    if (o.timing) {
        char truth_buf[4096], err[512] = "";
        const char *truth = o.truth_path;
        if (!truth) {
            snprintf(truth_buf, sizeof truth_buf, "%s.truth.csv", o.open.path);
            truth = access(truth_buf, R_OK) == 0 ? truth_buf : NULL;
        }
        if (timing_replay_init(&tr, info.refresh_hz, info.persistence_s, truth, err, sizeof err) != 0) {
            fprintf(stderr, "hmd-replay: --timing: %s\n", err);
            o.timing = 0;
        } else if (err[0]) {
            fprintf(stderr, "hmd-replay: --timing: %s (no comparison)\n", err);
        }
    }

    replay_light light;
    FILE *poses = o.light_poses_path ? fopen(o.light_poses_path, "w") : NULL;
    if (o.light_poses_path && !poses) {
        fprintf(stderr, "hmd-replay: %s: %s\n", o.light_poses_path, strerror(errno));
        rc = 1;
    }
    replay_light_init(&light, poses);
    replay_pose6 pose6;
    FILE *poses6 = o.poses_path ? fopen(o.poses_path, "w") : NULL;
    if (o.poses_path && !poses6) {
        fprintf(stderr, "hmd-replay: %s: %s\n", o.poses_path, strerror(errno));
        rc = 1;
    }
    replay_pose6_init(&pose6, poses6, dev);
    if (o.predict && csv)
        replay_pose6_keep_predicted(&pose6, dev, o.predict_ms * 1e-3);
    replay_summary sum;
    replay_summary_init(&sum);
    sample_store store = {0};
    enum { CHUNK = 4096 };
    hmd_imu_sample *buf = malloc(CHUNK * sizeof *buf);
    hmd_vsync_event vs[256];
    int show_progress = isatty(STDERR_FILENO);
    double next_draw = wall_s();
    for (;;) {
        uint32_t n = 0, nv = 0;
        r = hmd_device_read_samples(dev, -1, CHUNK, &n, buf);
        for (uint32_t i = 0; i < n; i++) {
            replay_summary_add(&sum, &buf[i]);
            if (csv && !o.predict)
                replay_csv_row(csv, &buf[i]);
            if (o.timing)
                timing_replay_imu(&tr, buf[i].ticks, buf[i].host_ns);
        }
        replay_light_drain(&light, dev);
        replay_pose6_drain(&pose6, dev);
        if (o.predict && store_add(&store, buf, n) != 0) {
            fprintf(stderr, "hmd-replay: out of memory keeping samples for --predict\n");
            rc = 1;
            break;
        }
        while (o.timing && hmd_device_read_vsyncs(dev, 256, &nv, vs) == HMD_SUCCESS && nv > 0)
            for (uint32_t i = 0; i < nv; i++)
                timing_replay_vsync(&tr, vs[i].ticks, vs[i].host_ns);
        if (show_progress && wall_s() >= next_draw) {
            hmd_device_stats st = {.size = sizeof st};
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

    hmd_device_stats st = {.size = sizeof st};
    hmd_device_get_stats(dev, &st);
    replay_summary_print(stdout, o.open.path, &info, &st, &sum);
    replay_light_drain(&light, dev);
    replay_light_print(stdout, dev);
    replay_pose6_drain(&pose6, dev);
    replay_pose6_print(stdout, &pose6);
    if (poses6 && fclose(poses6) != 0) {
        fprintf(stderr, "hmd-replay: %s: %s\n", o.poses_path, strerror(errno));
        rc = 1;
    }
    if (poses && fclose(poses) != 0) {
        fprintf(stderr, "hmd-replay: %s: %s\n", o.light_poses_path, strerror(errno));
        rc = 1;
    }
    if (st.bad_reports)
        printf("last problem: %s\n", hmd_context_last_error(ctx));
    if (st.pacing_gaps_skipped)
        printf("paced gaps   %llu skipped (over 10 s in the capture)\n",
               (unsigned long long)st.pacing_gaps_skipped);
    if (rc == 0 && st.samples == 0) {
        /* A summary of nothing would read as a capture that worked. */
        fprintf(stderr, "hmd-replay: %s: no IMU sample in the capture (%llu reports, %llu bad%s%s)\n",
                o.open.path, (unsigned long long)st.reports, (unsigned long long)st.bad_reports,
                st.bad_reports ? "; last: " : "", st.bad_reports ? hmd_context_last_error(ctx) : "");
        rc = 1;
    }
    for (int eye = 0; o.optics && eye < 2; eye++) {
        hmd_eye_optics eo = {.size = sizeof eo};
        r = hmd_device_get_eye_optics(dev, (hmd_eye)eye, 1, &eo);
        if (r != HMD_SUCCESS) {
            fprintf(stderr, "hmd-replay: %s (%s)\n", hmd_context_last_error(ctx), hmd_result_string(r));
            rc = 1;
            break;
        }
        optics_report_print(stdout, "optics       ", eye, &eo);
    }
    if (o.timing) {
        timing_replay_print(&tr, stdout);
        timing_replay_free(&tr);
    }
    if (o.predict && rc == 0)
        rc = run_predict(&o, &store, csv, &pose6);
    free(store.s);
    replay_pose6_free(&pose6);
    if (csv && fclose(csv) != 0) {
        fprintf(stderr, "hmd-replay: %s: %s\n", o.csv_path, strerror(errno));
        rc = 1;
    }
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    return rc;
}
