/*
 * hmd-bench tracking6: the 6-DoF fusion (driver/tracking/track6.h).
 *   tracking6.csv       per scene, orientation fusion and predictor: position
 *                       error (mm) and orientation error (deg), RMS and p99, at
 *                       0, 20 and 50 ms, against the exact truth (track6_scene.h)
 *   tracking6_loss.csv  light lost 0.5 s and 3 s, one station's worth of light
 *                       (3x noise, 60 Hz), the light's world moved 50 mm (a
 *                       station bumped, a re-solve), 5 % reflections: error at
 *                       the end of the loss, what the filter said (sigma),
 *                       whether tracked dropped, the largest one-sample step
 *                       after the light returns
 *   tracking6_cost.csv  ns per IMU update, per light update, per predict
 *                       (A/B in one process: an IMU-only pass against one with
 *                       light every 8 samples, min of several passes)
 *   tracking6_real.csv  per real capture: the fused poses' CSV, CPU per
 *                       capture second, the time from first light to the first
 *                       fused pose; pose_jitter.py's line when python3 runs it;
 *                       on a .rec, agreement with libsurvive's POSE lines before
 *                       the yank (tools/pose_agree.py, rigid alignment)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/api_light.h"
#include "api/api_poses6.h"
#include "bench.h"
#include "track6_scene.h"

static const fusion_method fusions[] = {FUSION_ESKF, FUSION_MAHONY};
static const predict_method predictors[] = {PREDICT_ADAPTIVE, PREDICT_CONST_VEL, PREDICT_HOLD};

static void write_row(FILE *f, const char *method, const char *scene, const char *fusion, const char *pred,
                      const track6_scene_result *r)
{
    fprintf(f, "%s,%s,%s,%s,%llu", method, scene, fusion, pred, (unsigned long long)r->scored);
    for (int h = 0; h < TRACK6_SCENE_HORIZONS; h++)
        fprintf(f, ",%.4f,%.4f,%.4f,%.4f", r->pos_rms_mm[h], r->pos_p99_mm[h], r->ori_rms_deg[h],
                r->ori_p99_deg[h]);
    fprintf(f, "\n");
}

static int scenes(const bench_args *a)
{
    FILE *f = bench_open_csv(a, "tracking6.csv");
    if (!f)
        return 1;
    fprintf(f, "method,scene,fusion,predictor,scored");
    for (int h = 0; h < TRACK6_SCENE_HORIZONS; h++) {
        int ms = (int)lround(track6_scene_horizons_s[h] * 1e3);
        fprintf(f, ",pos_rms_mm_%d,pos_p99_mm_%d,ori_rms_deg_%d,ori_p99_deg_%d", ms, ms, ms, ms);
    }
    fprintf(f, "\n");
    printf("tracking6: method scene fusion predictor: position RMS/p99 mm and orientation RMS deg at 0 / 20 / 50 ms\n");
    for (int hold = 0; hold < 2; hold++)
    for (int s = 0; s < TRACK6_SCENE_COUNT; s++)
        for (size_t fi = 0; fi < (hold ? 1 : sizeof fusions / sizeof fusions[0]); fi++)
            for (size_t pi = 0; pi < (hold ? 1 : sizeof predictors / sizeof predictors[0]); pi++) {
                track6_scene_opts o = {.kind = (track6_scene_kind)s, .seed = 1, .seconds = a->quick ? 6 : 20,
                                       .fusion = fusions[fi], .predictor = predictors[pi], .light_hold = hold};
                const char *method = hold ? "light-hold" : "track6";
                track6_scene_result r;
                if (track6_scene_run(&o, &r) != 0) {
                    fclose(f);
                    return 1;
                }
                write_row(f, method, track6_scene_name(o.kind), fusion_method_name(o.fusion),
                          predict_method_name(o.predictor), &r);
                printf("  %-10s %-6s %-8s %-12s %6.3f/%6.3f %6.3f/%6.3f %6.3f/%6.3f mm  %.3f %.3f %.3f deg\n",
                       method, track6_scene_name(o.kind), fusion_method_name(o.fusion),
                       predict_method_name(o.predictor), r.pos_rms_mm[0], r.pos_p99_mm[0], r.pos_rms_mm[1], r.pos_p99_mm[1], r.pos_rms_mm[2],
                       r.pos_p99_mm[2], r.ori_rms_deg[0], r.ori_rms_deg[1], r.ori_rms_deg[2]);
            }
    return fclose(f) != 0;
}

typedef struct loss_case {
    const char *name;
    track6_scene_opts o;
} loss_case;

static int losses(const bench_args *a)
{
    const loss_case cases[] = {
        {"lost-0.5s", {.lost_at_s = 5, .lost_s = 0.5}},
        {"lost-3s", {.lost_at_s = 5, .lost_s = 3}},
        {"one-station", {.light_hz = 60, .light_sigma_m = 0.0015, .light_sigma_rad = 0.006}},
        {"bumped-50mm", {.jump_at_s = 6, .jump_m = 0.05}},
        {"reflections-5%", {.reflect_frac = 0.05}},
    };
    FILE *f = bench_open_csv(a, "tracking6_loss.csv");
    if (!f)
        return 1;
    fprintf(f, "scene,case,lost_err_end_mm,lost_err_max_mm,lost_sigma_end_mm,lost_untracked,return_step_mm,"
               "err_1s_after_mm,pos_rms_mm_20,pos_p99_mm_20,light_rejected,resets\n");
    printf("tracking6 light loss (walk, crouch): error at the end / max, sigma, untracked, step on return, "
           "error 1 s after, RMS at 20 ms\n");
    for (int s = 0; s < 2; s++)
        for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
            track6_scene_opts o = cases[i].o;
            o.kind = s ? TRACK6_SCENE_CROUCH : TRACK6_SCENE_WALK;
            o.seed = 2;
            o.seconds = 12;
            track6_scene_result r;
            if (track6_scene_run(&o, &r) != 0) {
                fclose(f);
                return 1;
            }
            fprintf(f, "%s,%s,%.3f,%.3f,%.3f,%d,%.4f,%.3f,%.4f,%.4f,%llu,%llu\n", track6_scene_name(o.kind),
                    cases[i].name, r.lost_err_end_mm, r.lost_err_max_mm, r.lost_sigma_end_mm, r.lost_untracked,
                    r.return_step_mm, r.err_after_return_mm, r.pos_rms_mm[1], r.pos_p99_mm[1],
                    (unsigned long long)r.stats.light_rejected, (unsigned long long)r.stats.resets);
            printf("  %-6s %-15s %7.2f / %7.2f mm, sigma %7.2f mm, untracked %d, step %.3f mm, after %.2f mm, "
                   "%.3f mm RMS (%llu rejected, %llu resets)\n",
                   track6_scene_name(o.kind), cases[i].name, r.lost_err_end_mm, r.lost_err_max_mm,
                   r.lost_sigma_end_mm, r.lost_untracked, r.return_step_mm, r.err_after_return_mm,
                   r.pos_rms_mm[1], (unsigned long long)r.stats.light_rejected,
                   (unsigned long long)r.stats.resets);
        }
    return fclose(f) != 0;
}

/* A/B in one process: the IMU-only pass against the pass with light. */
static double pass_ns(int light_every, int n, double *predict_ns)
{
    track6 *t = malloc(sizeof *t);
    if (!t)
        return NAN;
    track6_init(t, NULL);
    double p0[3] = {0, 1.6, 0}, acc[3] = {0.01, 9.80665, -0.02}, w[3] = {0.001, -0.002, 0.003};
    quat q = {1, 0, 0, 0};
    track6_light(t, 0, p0, q); /* fails: no IMU yet */
    track6_imu(t, 48000, q, w, acc);
    track6_light(t, 48000, p0, q);
    volatile double sink = 0;
    int64_t t0 = bench_now_ns();
    for (int i = 2; i < n; i++) {
        uint64_t ticks = (uint64_t)i * 48000;
        acc[0] = 0.01 * (double)(i & 7);
        track6_imu(t, ticks, q, w, acc);
        if (light_every && i % light_every == 0) {
            p0[0] = 1e-6 * (double)(i & 15);
            track6_light(t, ticks - 48000, p0, q);
        }
    }
    double ns = (double)(bench_now_ns() - t0) / (n - 2);
    if (predict_ns) {
        track6_pose o;
        int64_t t1 = bench_now_ns();
        for (int i = 0; i < n; i++) {
            track6_get(t, 0.001 * (i & 63), &o);
            sink += o.position_m[0];
        }
        *predict_ns = (double)(bench_now_ns() - t1) / n;
    }
    (void)sink;
    free(t);
    return ns;
}

static int cost(const bench_args *a)
{
    int n = a->quick ? 100000 : 1000000, every = 8;
    double imu = INFINITY, mixed = INFINITY, pred = INFINITY;
    for (int rep = 0; rep < (a->quick ? 3 : 9); rep++) {
        double p;
        imu = fmin(imu, pass_ns(0, n, &p));
        pred = fmin(pred, p);
        mixed = fmin(mixed, pass_ns(every, n, NULL));
    }
    double light = (mixed - imu) * every;
    FILE *f = bench_open_csv(a, "tracking6_cost.csv");
    if (!f)
        return 1;
    fprintf(f, "what,ns\nimu_update,%.1f\nlight_update,%.1f\npredict,%.1f\n", imu, light, pred);
    printf("tracking6 cost: IMU update %.1f ns, light update %.1f ns, predict %.1f ns (min of passes)\n", imu, light,
           pred);
    return fclose(f) != 0;
}

static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int real_one(const bench_args *a, FILE *f, const char *name)
{
    char path[4096], out[4096];
    snprintf(path, sizeof path, "%s/%s", a->captures_dir, name);
    FILE *probe = fopen(path, "rb");
    if (!probe) {
        printf("  %s: not found under %s, skipped\n", name, a->captures_dir);
        return 0;
    }
    fclose(probe);
    snprintf(out, sizeof out, "%s/tracking6_%s.poses.csv", a->out_dir, name);
    FILE *pc = fopen(out, "w");
    hmd_context *ctx = NULL;
    hmd_device *dev = NULL;
    hmd_device_open_info oi = {.source = HMD_SOURCE_REPLAY, .path = path, .pacing = HMD_PACING_FAST};
    if (!pc || hmd_context_create(NULL, &ctx) != HMD_SUCCESS || hmd_device_open(ctx, &oi, &dev) != HMD_SUCCESS) {
        printf("  %s: cannot open (%s)\n", name, ctx ? hmd_context_last_error(ctx) : "no context");
        if (pc)
            fclose(pc);
        hmd_context_destroy(ctx);
        return 1;
    }
    api_poses6_record(dev, 1);
    fprintf(pc, "t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,sigma\n");
    enum { CHUNK = 4096 };
    static hmd_imu_sample buf[CHUNK];
    static api_pose6 p6[CHUNK];
    uint64_t first_ticks = 0, last_ticks = 0, first_pose_ticks = 0;
    double c0 = cpu_s();
    for (;;) {
        uint32_t n = 0, np = 0;
        hmd_result r = hmd_device_read_samples(dev, -1, CHUNK, &n, buf);
        if (n && !first_ticks)
            first_ticks = buf[0].ticks;
        if (n)
            last_ticks = buf[n - 1].ticks;
        while (api_poses6_read(dev, CHUNK, &np, p6) == HMD_SUCCESS && np > 0)
            for (uint32_t i = 0; i < np; i++) {
                if (!isfinite(p6[i].position_sigma_m))
                    continue;
                if (!first_pose_ticks)
                    first_pose_ticks = p6[i].ticks;
                fprintf(pc, "%lld,%llu,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%.7f,%u,%.3e\n", (long long)p6[i].sample_ns,
                        (unsigned long long)p6[i].ticks, p6[i].position_m[0], p6[i].position_m[1],
                        p6[i].position_m[2], p6[i].orientation.w, p6[i].orientation.x, p6[i].orientation.y,
                        p6[i].orientation.z, (unsigned)p6[i].flags, p6[i].position_sigma_m);
            }
        if (r == HMD_END_OF_STREAM || r < 0)
            break;
    }
    double cpu = cpu_s() - c0, dur = (double)(last_ticks - first_ticks) / 48e6;
    api_light_info li;
    api_light_get_info(dev, &li);
    double first_s = li.first_light_ticks && first_pose_ticks
                         ? (double)(int64_t)(first_pose_ticks - li.first_light_ticks) / 48e6
                         : NAN;
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    fclose(pc);
    fprintf(f, "%s,%.2f,%.4f,%.3f\n", name, dur, dur > 0 ? cpu / dur : NAN, first_s);
    printf("  %-28s %.1f s, %.4f CPU s per capture s (whole replay), first light to first fused pose %.3f s\n",
           name, dur, dur > 0 ? cpu / dur : NAN, first_s);
    fflush(stdout);
    char cmd[9000];
    snprintf(cmd, sizeof cmd, "python3 ../shared/tools/pose_jitter.py '%s' '%s' 2>&1 | sed 's/^/    jitter: /'", path,
             out);
    if (system(cmd) != 0)
        printf("    (pose_jitter.py did not run)\n");
    if (strstr(name, ".rec")) {
        /* libsurvive's own POSE lines, before the yank: a cross-check */
        snprintf(cmd, sizeof cmd, "python3 tools/pose_agree.py '%s' '%s' 2>&1 | sed 's/^/    libsurvive: /'", path,
                 out);
        if (system(cmd) != 0)
            printf("    (pose_agree.py did not run)\n");
    }
    return 0;
}

static int real(const bench_args *a)
{
    FILE *f = bench_open_csv(a, "tracking6_real.csv");
    if (!f)
        return 1;
    fprintf(f, "capture,seconds,cpu_per_s,first_light_to_pose_s\n");
    printf("tracking6 real captures (fused poses in %s/tracking6_*.poses.csv):\n", a->out_dir);
    static const char *const caps[] = {"vive_cal.pcap.gz", "index_lh2_cal.pcap.gz", "index-yank-up-down.rec.gz"};
    int rc = 0;
    for (size_t i = 0; i < sizeof caps / sizeof caps[0]; i++)
        rc |= real_one(a, f, caps[i]);
    return (fclose(f) != 0) | rc;
}

int bench_tracking6(const bench_args *a)
{
    int rc = scenes(a);
    rc |= losses(a);
    rc |= cost(a);
    rc |= real(a);
    return rc;
}
