/* hmd-bench lighthouse: pose from light, error against cost.
 *
 * Synthetic (lh_scene_run: hits from lh_project with a true factory
 * calibration, 1 s still then the scene's motion, errors from 1 s on): per
 * generation and scene, the LM solver told each level of the calibration
 * (nominal, + phase, + tilt, + curve, all: what each term buys; nominal
 * fits nothing), and at
 * full calibration the Gauss-Newton and linear solvers (what each solver
 * buys), and LM with the IMU's rate handed on ("lm+rate"). Time per solve is wall time in lh_tracker_push over its solves.
 *
 * On the wire (hmd-synth --light: LH1 pulses and OOTX in 0x25 reports,
 * decoded by lh1_decode, with the IMU): per motion profile, with and
 * without reflections, replayed through the device; errors against the
 * truth CSV's headset pose after the best rigid alignment of the two worlds
 * (lh_truth.h: by the mean rotation, which still and shake scenes define
 * and their positions do not), from 1 s on. The captures are removed after; their poses
 * stay (lighthouse_wire_PROFILE[_refl].pcap.poses.csv).
 *
 * The terms' fit (lh_bundle_fit_cal) on windows of three scenes, a
 * station with hmd-synth's terms and no OOTX: per set of terms fitted, the
 * headset's path seen by the station against the truth, the phase's
 * error and the time of one fit. (The scenes above hold still for their
 * first second, and the tracker fits only from views that differ, until
 * refine_s: they show no fit.)
 *
 * Real captures (the three in CAPTURES): each replayed through the device as
 * hmd-replay does; the poses go to lighthouse_poses_NAME.csv and
 * CAPTURES/../tools/pose_jitter.py judges them (still jitter, first light
 * to first pose), beside the device's own counts and tracker CPU.
 *
 * CSV (in a->out_dir):
 *   lighthouse_synth.csv  gen,scene,solver,cal,poses,first_pose_s,rms_mm,p99_mm,max_mm,
 *                         rms_deg,p99_deg,us_per_solve,switch_mm
 *   lighthouse_fit.csv    scene,terms,windows,ok,path_mm,phase_err_mrad,tilt_err_mrad,rms_rad,us_per_fit,
 *                         iterations
 *   lighthouse_wire.csv   profile,reflections,poses,first_pose_s,rms_mm,p99_mm,max_mm,rms_deg,
 *                         p99_deg,tracker_cpu_s_per_s
 *   lighthouse_real.csv   capture,poses,rate_hz,first_pose_s,jitter_rms_mm,jitter_p99_mm,
 *                         jitter_rms_deg,jitter_p99_deg,tracker_cpu_s_per_s,switch_mm,hits_used,
 *                         hits_rejected
 * Charts: tools/charts/lighthouse.gp. Nothing here asserts.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/api_light.h"
#include "bench.h"
#include "lh_scene_run.h"
#include "lh_truth.h"
#include "replay_light.h"
#include "synth.h"

static const char *const solver_names[LH_SOLVER_COUNT] = {"lm", "gn", "linear"};

static void synth_row(FILE *f, const lhs_run_opts *o, const lhs_run_result *r)
{
    fprintf(f, "%d,%s,%s,%s,%d,%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.2f,%.4f\n", o->gen, lhs_scene_name(o->scene),
            o->imu_rate ? "lm+rate" : solver_names[o->cfg.solver], lhs_cal_terms_name(o->cal_terms), r->poses,
            r->first_pose_s, r->rms_mm,
            r->p99_mm, r->max_mm, r->rms_deg, r->p99_deg, r->ns_per_solve / 1000.0, r->switch_jump_mm);
}

static int bench_synth(const bench_args *a)
{
    FILE *f = bench_open_csv(a, "lighthouse_synth.csv");
    if (!f)
        return 1;
    fprintf(f, "gen,scene,solver,cal,poses,first_pose_s,rms_mm,p99_mm,max_mm,rms_deg,p99_deg,us_per_solve,"
               "switch_mm\n");
    double seconds = a->quick ? 2.5 : 6.0;
    int scenes = a->quick ? 2 : LHS_COUNT;
    for (int gen = LH_GEN1; gen <= LH_GEN2; gen++)
        for (int s = 0; s < scenes; s++) {
            lhs_scene scene = a->quick && s == 1 ? LHS_FAST_TURN : (lhs_scene)s;
            lhs_run_opts o = {.gen = gen, .scene = scene, .seed = 21, .seconds = seconds, .ootx_s = 0.0,
                              .eval_from_s = 1.0, .hide = -1};
            lhs_run_result r;
            for (int c = 0; c < LHS_CAL_COUNT; c++) {
                o.cal_terms = (lhs_cal_terms)c;
                /* nominal: the model as it is, nothing fitted */
                o.cfg.fit_terms = c == LHS_CAL_NONE ? LH_TRACKER_FIT_NONE : 0;
                if (lhs_run(&o, &r) != 0)
                    goto oom;
                synth_row(f, &o, &r);
            }
            o.cfg.fit_terms = 0;
            o.cal_terms = LHS_CAL_ALL;
            for (int sv = LH_SOLVER_GN; sv < LH_SOLVER_COUNT; sv++) {
                o.cfg.solver = (lh_solver)sv;
                if (lhs_run(&o, &r) != 0)
                    goto oom;
                synth_row(f, &o, &r);
            }
            /* LM with the IMU's rate turning the hits (lh_tracker_set_rate) */
            o.cfg.solver = LH_SOLVER_LM;
            o.imu_rate = 1;
            if (lhs_run(&o, &r) != 0)
                goto oom;
            synth_row(f, &o, &r);
            fprintf(stderr, "hmd-bench lighthouse: LH%d %s done\n", gen, lhs_scene_name(scene));
        }
    fclose(f);
    return 0;
oom:
    fclose(f);
    fprintf(stderr, "hmd-bench lighthouse: out of memory\n");
    return 1;
}

/* A station's terms fitted from windows (lh_bundle_fit_cal), no OOTX:
 * per scene and terms, how far the headset's path seen by the station is
 * from the truth (the windows' positions relative to the first's: what
 * the terms do to a path; nominal = the windows' poses alone), the phase's
 * error and the wall time of one fit (the same call repeated, A/B in this
 * process). */
static int bench_fit(const bench_args *a)
{
    FILE *f = bench_open_csv(a, "lighthouse_fit.csv");
    if (!f)
        return 1;
    fprintf(f, "scene,terms,windows,ok,path_mm,phase_err_mrad,tilt_err_mrad,rms_rad,us_per_fit,iterations\n");
    static const lhs_scene scenes[] = {LHS_FAST_TURN, LHS_SLOW_WALK, LHS_NECK_TURN};
    static const int terms[] = {0, LH_BUNDLE_FIT_PHASE, LH_BUNDLE_FIT_TILT, LH_BUNDLE_FIT_PHASE | LH_BUNDLE_FIT_TILT};
    static const char *const names[] = {"nominal", "phase", "tilt", "phase+tilt"};
    enum { NW = 12, REPEAT = 5 };
    lh_bundle_window *win = malloc(2 * NW * sizeof *win);
    if (!win) {
        fclose(f);
        return 1;
    }
    for (size_t k = 0; k < sizeof scenes / sizeof scenes[0]; k++) {
        lhs_world w;
        lhs_fit_windows(&w, scenes[k], 0, 11, 0.083, win, NW);
        for (size_t t = 0; t < sizeof terms / sizeof terms[0]; t++) {
            lh_axis_cal cal[2];
            lh_bundle_cal_fit res;
            int64_t spent = 0;
            for (int r = 0; r < REPEAT; r++) {
                memcpy(win + NW, win, NW * sizeof *win);
                memset(cal, 0, sizeof cal);
                struct timespec t0, t1;
                clock_gettime(CLOCK_MONOTONIC, &t0);
                lh_bundle_fit_cal(LH_GEN1, 0, terms[t], win + NW, NW, cal, &res);
                clock_gettime(CLOCK_MONOTONIC, &t1);
                spent += (int64_t)(t1.tv_sec - t0.tv_sec) * 1000000000 + (t1.tv_nsec - t0.tv_nsec);
            }
            double pe = 0, te = 0;
            for (int ax = 0; ax < 2; ax++) {
                pe = fmax(pe, fabs(cal[ax].phase - w.cal[0][ax].phase));
                te = fmax(te, fabs(cal[ax].tilt - w.cal[0][ax].tilt));
            }
            double path = lhs_path_error_mm(scenes[k], win + NW, NW);
            fprintf(f, "%s,%s,%d,%d,%.4f,%.3f,%.3f,%.3g,%.1f,%d\n", lhs_scene_name(scenes[k]), names[t], res.windows,
                    res.ok, path, 1000 * pe, 1000 * te, res.rms_after_rad, spent / 1000.0 / REPEAT, res.iterations);
            fprintf(stderr, "hmd-bench lighthouse: fit %s %s: path %.3f mm, phase off %.1f mrad, %.0f us\n",
                    lhs_scene_name(scenes[k]), names[t], path, 1000 * pe, spent / 1000.0 / REPEAT);
        }
    }
    free(win);
    fclose(f);
    return 0;
}

/* Replays one capture; the poses to csv_path. Returns 0, 1 when it cannot
 * be opened. */
static int replay_capture(const char *path, const char *csv_path, api_light_info *info, uint64_t *poses)
{
    hmd_context *ctx = NULL;
    hmd_device *dev = NULL;
    if (hmd_context_create(NULL, &ctx) != HMD_SUCCESS)
        return 1;
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    if (hmd_device_open(ctx, &oi, &dev) != HMD_SUCCESS) {
        fprintf(stderr, "hmd-bench lighthouse: %s\n", hmd_context_last_error(ctx));
        hmd_context_destroy(ctx);
        return 1;
    }
    FILE *csv = fopen(csv_path, "w");
    replay_light rl;
    replay_light_init(&rl, csv);
    hmd_imu_sample s[1024];
    uint32_t n;
    hmd_result r;
    do {
        r = hmd_device_read_samples(dev, -1, 1024, &n, s);
        replay_light_drain(&rl, dev);
    } while (r == HMD_SUCCESS || r == HMD_TIMEOUT);
    *poses = rl.poses;
    api_light_get_info(dev, info);
    if (csv)
        fclose(csv);
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    return 0;
}

/* The poses of a --light-poses CSV against the truth (lh_truth_score, from
 * 1 s on). */
static void wire_errors(const char *csv, const lh_truth *t, double out[6])
{
    for (int k = 0; k < 6; k++)
        out[k] = NAN;
    FILE *f = fopen(csv, "r");
    if (!f)
        return;
    size_t cap = 8192, n = 0;
    lh_pose *mine = malloc(cap * sizeof *mine);
    uint64_t *at = malloc(cap * sizeof *at);
    char line[1024];
    while (mine && at && n < cap && fgets(line, sizeof line, f)) {
        long long t_ns;
        unsigned long long ticks;
        lh_pose p;
        if (sscanf(line, "%lld,%llu,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &t_ns, &ticks, &p.p[0], &p.p[1], &p.p[2], &p.q.w,
                   &p.q.x, &p.q.y, &p.q.z) != 9)
            continue;
        at[n] = ticks;
        mine[n++] = p;
    }
    fclose(f);
    lh_truth_errors e;
    lh_truth_score(t, mine, at, mine && at ? n : 0, 1.0, 0, &e);
    out[0] = e.rms_mm;
    out[1] = e.p99_mm;
    out[2] = e.max_mm;
    out[3] = e.rms_deg;
    out[4] = e.p99_deg;
    free(mine);
    free(at);
}

static int bench_wire(const bench_args *a)
{
    static const synth_profile profiles[] = {SYNTH_PROFILE_STILL, SYNTH_PROFILE_LOOK_AROUND,
                                             SYNTH_PROFILE_FAST_TURN, SYNTH_PROFILE_SHAKE};
    FILE *f = bench_open_csv(a, "lighthouse_wire.csv");
    if (!f)
        return 1;
    fprintf(f, "profile,reflections,poses,first_pose_s,rms_mm,p99_mm,max_mm,rms_deg,p99_deg,tracker_cpu_s_per_s\n");
    for (size_t k = 0; k < sizeof profiles / sizeof profiles[0]; k++)
        for (int refl = 0; refl <= 1; refl++) {
            if (a->quick && (k > 1 || refl))
                continue;
            char pcap[2048], truth[2100], csv[2100], err[512];
            snprintf(pcap, sizeof pcap, "%s/lighthouse_wire_%s%s.pcap", a->out_dir,
                     synth_profile_name(profiles[k]), refl ? "_refl" : "");
            snprintf(truth, sizeof truth, "%s.truth.csv", pcap);
            snprintf(csv, sizeof csv, "%s.poses.csv", pcap);
            synth_options so = {.seed = 3, .profile = profiles[k], .seconds = a->quick ? 4 : 10, .out_path = pcap,
                                .light = 1, .reflections = refl};
            synth_summary sum;
            if (synth_write_capture(&so, &sum, err, sizeof err) != 0) {
                fprintf(stderr, "hmd-bench lighthouse: %s: %s\n", pcap, err);
                continue;
            }
            api_light_info li;
            uint64_t poses;
            lh_truth tr;
            if (lh_truth_read(truth, &tr) != 0)
                continue;
            if (replay_capture(pcap, csv, &li, &poses) != 0) {
                lh_truth_free(&tr);
                continue;
            }
            double e[6];
            wire_errors(csv, &tr, e);
            lh_truth_free(&tr);
            /* the capture and its truth are 8-10 MB a profile: the poses stay */
            char side[2100];
            snprintf(side, sizeof side, "%s.usbdevs", pcap);
            remove(pcap);
            remove(truth);
            remove(side);
            const lh_tracker_stats *st = &li.tracker;
            double span = st->have_first_pose ? (double)(st->last_pose_ticks - st->first_pose_ticks) / 48e6 : 0;
            double first = st->have_first_pose && li.first_light_ticks
                               ? ((double)st->first_pose_ticks - (double)li.first_light_ticks) / 48e6
                               : NAN;
            fprintf(f, "%s,%d,%llu,%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", synth_profile_name(profiles[k]), refl,
                    (unsigned long long)poses, first, e[0], e[1], e[2], e[3], e[4],
                    span > 0 ? li.tracker_cpu_s / span : NAN);
            fprintf(stderr, "hmd-bench lighthouse: wire %s%s: %.3f/%.3f mm %.3f/%.3f deg\n",
                    synth_profile_name(profiles[k]), refl ? " +reflections" : "", e[0], e[1], e[3], e[4]);
        }
    fclose(f);
    return 0;
}

static int bench_real(const bench_args *a)
{
    static const char *const names[] = {"vive_cal.pcap.gz", "index_lh2_cal.pcap.gz", "index-yank-up-down.rec.gz"};
    FILE *f = bench_open_csv(a, "lighthouse_real.csv");
    if (!f)
        return 1;
    fprintf(f, "capture,poses,rate_hz,first_pose_s,jitter_rms_mm,jitter_p99_mm,jitter_rms_deg,jitter_p99_deg,"
               "tracker_cpu_s_per_s,switch_mm,hits_used,hits_rejected\n");
    for (size_t k = 0; a->captures_dir && k < sizeof names / sizeof names[0]; k++) {
        char path[2048], csv[2048], cmd[6144];
        snprintf(path, sizeof path, "%s/%s", a->captures_dir, names[k]);
        FILE *probe = fopen(path, "rb");
        if (!probe) {
            fprintf(stderr, "hmd-bench lighthouse: %s absent, skipped\n", path);
            continue;
        }
        fclose(probe);
        snprintf(csv, sizeof csv, "%s/lighthouse_poses_%s.csv", a->out_dir, names[k]);
        api_light_info li;
        uint64_t poses;
        if (replay_capture(path, csv, &li, &poses) != 0)
            continue;
        const lh_tracker_stats *st = &li.tracker;
        double span = st->have_first_pose ? (double)(st->last_pose_ticks - st->first_pose_ticks) / 48e6 : 0;
        double first = st->have_first_pose && li.first_light_ticks
                           ? ((double)st->first_pose_ticks - (double)li.first_light_ticks) / 48e6
                           : NAN;
        /* the outside judge: still windows from the raw gyro */
        double jr = NAN, jp = NAN, dr = NAN, dp = NAN;
        snprintf(cmd, sizeof cmd, "python3 '%s/../tools/pose_jitter.py' '%s' '%s' 2>/dev/null", a->captures_dir,
                 path, csv);
        FILE *pj = popen(cmd, "r");
        char line[1024] = "";
        if (pj) {
            if (!fgets(line, sizeof line, pj))
                line[0] = '\0';
            pclose(pj);
        }
        const char *j = strstr(line, "jitter ");
        if (j && sscanf(j, "jitter %lf / %lf mm %lf / %lf deg", &jr, &jp, &dr, &dp) != 4)
            jr = jp = dr = dp = NAN;
        fprintf(stderr, "hmd-bench lighthouse: %s: %s", names[k], line[0] ? line : "(no pose_jitter.py)\n");
        fprintf(f, "%s,%llu,%.1f,%.3f,%.3f,%.3f,%.4f,%.4f,%.4f,%.4f,%llu,%llu\n", names[k], (unsigned long long)poses,
                span > 0 ? (double)(poses - 1) / span : 0.0, first, jr, jp, dr, dp,
                span > 0 ? li.tracker_cpu_s / span : NAN, 1000 * st->switch_jump_m,
                (unsigned long long)st->hits_used, (unsigned long long)st->hits_rejected);
    }
    fclose(f);
    return 0;
}

int bench_lighthouse(const bench_args *a)
{
    int rc = bench_synth(a);
    rc = bench_fit(a) || rc;
    rc = bench_wire(a) || rc;
    return bench_real(a) || rc;
}
