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
 *                       and the EKF's per IMU update, per hit, per predict
 *   tracking6_error_cost.csv  per method and scene: CPU per second of
 *                       tracking against position error at 20 ms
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

/* track6-ekf rows: the filter's own orientation, no fusion or predictor */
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
    /* m: 0 track6, 1 the light-hold baseline, 2 track6_ekf (its own orientation: one row) */
    for (int m = 0; m < 3; m++)
    for (int s = 0; s < TRACK6_SCENE_COUNT; s++)
        for (size_t fi = 0; fi < (m ? 1 : sizeof fusions / sizeof fusions[0]); fi++)
            for (size_t pi = 0; pi < (m ? 1 : sizeof predictors / sizeof predictors[0]); pi++) {
                int hold = m == 1;
                track6_scene_opts o = {.kind = (track6_scene_kind)s, .seed = 1, .seconds = a->quick ? 6 : 20,
                                       .fusion = fusions[fi], .predictor = predictors[pi], .light_hold = hold,
                                       .ekf = m == 2};
                const char *method = m == 2 ? "track6-ekf" : hold ? "light-hold" : "track6";
                track6_scene_result r;
                if (track6_scene_run(&o, &r) != 0) {
                    fclose(f);
                    return 1;
                }
                const char *fn = m == 2 ? "own" : fusion_method_name(o.fusion),
                           *pn = m == 2 ? "own" : predict_method_name(o.predictor);
                write_row(f, method, track6_scene_name(o.kind), fn, pn, &r);
                printf("  %-10s %-6s %-8s %-12s %6.3f/%6.3f %6.3f/%6.3f %6.3f/%6.3f mm  %.3f %.3f %.3f deg\n",
                       method, track6_scene_name(o.kind), fn, pn, r.pos_rms_mm[0], r.pos_p99_mm[0], r.pos_rms_mm[1], r.pos_p99_mm[1], r.pos_rms_mm[2],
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
               "err_1s_after_mm,pos_rms_mm_20,pos_p99_mm_20,light_rejected,resets,method\n");
    printf("tracking6 light loss (walk, crouch): error at the end / max, sigma, untracked, step on return, "
           "error 1 s after, RMS at 20 ms\n");
    for (int ekf = 0; ekf < 2; ekf++)
    for (int s = 0; s < 2; s++)
        for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
            track6_scene_opts o = cases[i].o;
            o.ekf = ekf;
            if (ekf && o.light_hz == 60) /* one station: its hits only, 3x noise */
                o.one_station = 1, o.hit_sigma_rad = 4.5e-5;
            o.kind = s ? TRACK6_SCENE_CROUCH : TRACK6_SCENE_WALK;
            o.seed = 2;
            o.seconds = 12;
            track6_scene_result r;
            if (track6_scene_run(&o, &r) != 0) {
                fclose(f);
                return 1;
            }
            /* for the EKF: hits rejected, seeds beyond the first */
            unsigned long long rej = ekf ? r.ekf_stats.hits_rejected : r.stats.light_rejected,
                               resets = ekf ? (r.ekf_stats.seeds ? r.ekf_stats.seeds - 1 : 0) : r.stats.resets;
            const char *method = ekf ? "track6-ekf" : "track6";
            fprintf(f, "%s,%s,%.3f,%.3f,%.3f,%d,%.4f,%.3f,%.4f,%.4f,%llu,%llu,%s\n", track6_scene_name(o.kind),
                    cases[i].name, r.lost_err_end_mm, r.lost_err_max_mm, r.lost_sigma_end_mm, r.lost_untracked,
                    r.return_step_mm, r.err_after_return_mm, r.pos_rms_mm[1], r.pos_p99_mm[1], rej, resets, method);
            printf("  %-10s %-6s %-15s %7.2f / %7.2f mm, sigma %7.2f mm, untracked %d, step %.3f mm, after %.2f mm, "
                   "%.3f mm RMS (%llu rejected, %llu resets)\n",
                   method, track6_scene_name(o.kind), cases[i].name, r.lost_err_end_mm, r.lost_err_max_mm,
                   r.lost_sigma_end_mm, r.lost_untracked, r.return_step_mm, r.err_after_return_mm,
                   r.pos_rms_mm[1], rej, resets);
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
    track6_imu(t, 48000, q, w, acc, 0);
    track6_light(t, 48000, p0, q);
    volatile double sink = 0;
    int64_t t0 = bench_now_ns();
    for (int i = 2; i < n; i++) {
        uint64_t ticks = (uint64_t)i * 48000;
        acc[0] = 0.01 * (double)(i & 7);
        track6_imu(t, ticks, q, w, acc, 0);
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

/* The EKF's passes: IMU only, or hits_per_imu hits after each sample (the
 * scenes deliver ~2 per ms), from a station 3 m in front. */
static double ekf_pass_ns(int hits_per_imu, int n, double *predict_ns)
{
    track6_ekf *e = malloc(sizeof *e);
    if (!e)
        return NAN;
    track6_ekf_init(e, NULL);
    double acc[3] = {0.01, 9.80665, -0.02}, w[3] = {0.001, -0.002, 0.003};
    lh_pose head = {{1, 0, 0, 0}, {0, 1.6, 0}}, st = {{1, 0, 0, 0}, {0, 1.6, 3}};
    lh_axis_cal cal = {0};
    const double sensors[4][3] = {{0.05, 0.02, -0.06}, {-0.05, 0.02, -0.06}, {0, -0.03, -0.07}, {0, 0.05, -0.05}};
    double ang[4][2];
    for (int i = 0; i < 4; i++)
        for (int ax = 0; ax < 2; ax++)
            ang[i][ax] = lh_project_sensor(LH_GEN1, ax, &cal, &st, &head, sensors[i], NULL);
    track6_ekf_imu(e, 48000, w, acc, 0);
    track6_ekf_seed(e, 48000, &head);
    volatile double sink = 0;
    int64_t t0 = bench_now_ns();
    for (int i = 2; i < n; i++) {
        uint64_t ticks = (uint64_t)i * 48000;
        acc[0] = 0.01 * (double)(i & 7);
        track6_ekf_imu(e, ticks, w, acc, 0);
        for (int k = 0; k < hits_per_imu; k++) {
            int si = (i + k) & 3, ax = (i >> 2) & 1;
            lh_hit h = {.ticks = ticks - 48000, .gen = LH_GEN1, .axis = (uint8_t)ax,
                        .angle_rad = ang[si][ax] + 1e-6 * (double)(i & 15)};
            track6_ekf_hit(e, &h, &cal, &st, sensors[si]);
        }
    }
    double ns = (double)(bench_now_ns() - t0) / (n - 2);
    if (predict_ns) {
        track6_pose o;
        quat q;
        int64_t t1 = bench_now_ns();
        for (int i = 0; i < n; i++) {
            track6_ekf_get(e, 0.001 * (i & 63), &o, &q);
            sink += o.position_m[0] + q.w;
        }
        *predict_ns = (double)(bench_now_ns() - t1) / n;
    }
    (void)sink;
    free(e);
    return ns;
}

/* Position error at 20 ms on the walk against the CPU one second of it
 * costs (1000 IMU updates and the light the scene delivers): the chart's
 * error-against-cost points. */
static int error_cost(const bench_args *a, const double cost_us_s[2])
{
    FILE *f = bench_open_csv(a, "tracking6_error_cost.csv");
    if (!f)
        return 1;
    fprintf(f, "method,scene,cpu_us_per_s,pos_rms_mm_20,pos_p99_mm_20\n");
    for (int ekf = 0; ekf < 2; ekf++)
        for (int s = 0; s < TRACK6_SCENE_COUNT; s++) {
            track6_scene_opts o = {.kind = (track6_scene_kind)s, .seed = 1, .seconds = a->quick ? 6 : 20, .ekf = ekf};
            track6_scene_result r;
            if (track6_scene_run(&o, &r) != 0) {
                fclose(f);
                return 1;
            }
            fprintf(f, "%s,%s,%.2f,%.4f,%.4f\n", ekf ? "track6-ekf" : "track6", track6_scene_name(o.kind),
                    cost_us_s[ekf], r.pos_rms_mm[1], r.pos_p99_mm[1]);
        }
    return fclose(f) != 0;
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
    /* the EKF, in the same process, alternating with the passes above */
    int hits = 2;
    double e_imu = INFINITY, e_mixed = INFINITY, e_pred = INFINITY;
    for (int rep = 0; rep < (a->quick ? 3 : 9); rep++) {
        double p;
        e_imu = fmin(e_imu, ekf_pass_ns(0, n / 4, &p));
        e_pred = fmin(e_pred, p);
        e_mixed = fmin(e_mixed, ekf_pass_ns(hits, n / 4, NULL));
    }
    double e_hit = (e_mixed - e_imu) / hits;
    FILE *f = bench_open_csv(a, "tracking6_cost.csv");
    if (!f)
        return 1;
    fprintf(f, "what,ns\nimu_update,%.1f\nlight_update,%.1f\npredict,%.1f\n", imu, light, pred);
    fprintf(f, "ekf_imu_update,%.1f\nekf_hit_update,%.1f\nekf_predict,%.1f\n", e_imu, e_hit, e_pred);
    printf("tracking6 cost: IMU update %.1f ns, light update %.1f ns, predict %.1f ns (min of passes)\n", imu, light,
           pred);
    printf("tracking6-ekf cost: IMU update %.1f ns, hit update %.1f ns, predict %.1f ns (min of passes)\n", e_imu,
           e_hit, e_pred);
    /* one second of the scenes: 1000 IMU samples; 120 light poses, or ~2200 hits (two LH1 stations) */
    double us_s[2] = {(1000 * imu + 120 * light) * 1e-3, (1000 * e_imu + 2200 * e_hit) * 1e-3};
    printf("  per second of tracking: track6 %.1f us, track6-ekf %.1f us\n", us_s[0], us_s[1]);
    return (fclose(f) != 0) | error_cost(a, us_s);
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
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path, .pacing = HMD_PACING_FAST};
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
