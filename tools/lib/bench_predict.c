/*
 * bench_predict: hmd-bench predict. Every fusion x predictor pair, at the
 * horizons below, on the real recordings of the captures folder and on
 * synthetic scenes with ground truth. Measures; asserts nothing.
 *
 * Method (predict_eval.h): after each sample the predictor, having seen
 * only the data up to t, predicts t + h. Real recordings: the reference is
 * the orientation the same full-data filter reaches at t + h. Synthetic
 * scenes: the error is the angle between the predicted body rotation
 * q(t)^-1 p(t+h) and the true one T(t)^-1 T(t+h). On synthetic scenes the
 * first 2 s (1 s with --quick) are not scored, so the filter converges to
 * the truth; the same on the still real recording (jitter is a
 * steady-state measure). The moving real recording is scored from the
 * first sample: its reference is the same filter, so convergence is not a
 * prediction error, and scored so, gyro + const-vel / const-acc reproduce
 * the reference numbers (0.22 / 2.2 and 0.12 / 1.2 deg at 20 ms);
 * with a 2 s warmup the recording loses its quiet start and every mean
 * rises (eskf + const-vel 0.228 -> 0.301 deg at 20 ms).
 *
 * Scenes
 *   real-index-yank  CAPTURES/index-yank-up-down.rec.gz (fast, saturating)
 *   real-vive-still  CAPTURES/vive_cal.pcap.gz (still: jitter)
 *   still, look-around, shake, fast-turn (600 deg/s, past the 500 deg/s
 *                    gyro range): hmd-synth captures (synth_write_capture,
 *                    seed 1, faults on), replayed through the driver
 *   turn-300         the fast-turn motion with a 300 deg/s peak, measured by
 *                    the synthesiser's sensor model in memory (no USB faults)
 *   high-noise       look-around with gyro/accel noise x10 (extra seeded
 *                    gaussian noise added to the replayed samples)
 *   drop-5           look-around with 5 % of the samples dropped at random
 *   wrap-mid-turn    fast-turn with a seed whose u32 tick wrap falls inside
 *                    a turn (every 10 s capture wraps at 4.5-5.5 s)
 *   BROAD trials     CAPTURES/broad, with optical truth: inclination and
 *                    cost only, in broad.csv (bench_broad.c)
 *   Sweeps on look-around (predict_sweep.csv): noise x1, x3, x10 (the
 *   synthesiser's 0.005 rad/s, 0.02 m/s^2 per sample scaled), drop 0, 1, 5,
 *   20 %.
 *
 * Output (in the output folder)
 *   predict.csv  fusion,predictor,scene,horizon_ms,mean_deg,p50_deg,p99_deg,
 *                max_deg,rms_deg,jitter_deg_rms_still,update_ns,predict_ns,
 *                fusion_update_ns,predictor_update_ns
 *                (jitter: the rms on still scenes, else empty; update_ns:
 *                fusion + predictor update per sample, run together as a
 *                driver runs them; predict_ns: one predict_orientation call,
 *                timed in batches of 32; fusion_update_ns: fusion_update
 *                alone (per fusion method and scene, so the same for all its
 *                predictors); predictor_update_ns: predict_update alone, fed the
 *                fusion states stored beforehand. Each the min of 5 passes,
 *                per pair and scene, the same at every horizon. The two
 *                parts need not add up to update_ns exactly: run together
 *                they share the pipeline and the caches.) The console
 *                prints the default pair's four numbers per scene.
 *   predict_sweep.csv  fusion,predictor,sweep,level,horizon_ms,mean_deg,
 *                p50_deg,p99_deg,max_deg,rms_deg
 *   fusion.csv   fusion,scene,incl_rms_deg,incl_p99_deg,update_ns: the angle
 *                between the fused and the true gravity direction in the
 *                headset frame (q^-1 (0,1,0) against T^-1 (0,1,0)), synthetic
 *                scenes only (empty on real ones); update_ns is fusion_update
 *                alone, the same number as predict.csv's fusion_update_ns
 *                (measured once per fusion method and scene). Rows "vqf" come from
 *                tools/charts/vqf_reference.py (VQF 6D, PyPI vqf) when
 *                python3 can import vqf; its inputs are vqf/SCENE.csv.
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "bench.h"
#include "bench_fusion.h"
#include "synth_truth.h"
#include "incl_eval.h"
#include "predict_eval.h"
#include "synth.h"
#include "synth_imu.h"
#include "synth_rng.h"

#define BP_TICK_HZ 48e6
#define BP_IMU_PERIOD_TICKS 47983.5
#define BP_GYRO_NOISE 0.005 /* synth_imu.c's white noise, per sample */
#define BP_ACC_NOISE 0.02

static const double k_horizons_ms[] = {0, 10, 20, 25, 33, 50, 100};
#define BP_NH (sizeof k_horizons_ms / sizeof k_horizons_ms[0])

typedef struct bp_scene {
    char name[48];
    hmd_imu_sample *s;
    quat *truth; /* NULL: real recording */
    size_t n;
    int still;
    double warmup_s; /* not scored before; 0: the run's synthetic warmup */
} bp_scene;

static void scene_free(bp_scene *sc)
{
    free(sc->s);
    free(sc->truth);
    memset(sc, 0, sizeof *sc);
}

/* ---- truth ------------------------------------------------------------ */

static int attach_truth(bp_scene *sc, const synth_truth_q *t, size_t nt)
{
    sc->truth = malloc((sc->n ? sc->n : 1) * sizeof *sc->truth);
    if (!sc->truth)
        return -1;
    size_t kept = 0;
    for (size_t k = 0; k < sc->n; k++) {
        size_t lo = 0, hi = nt;
        while (lo < hi) {
            size_t mid = lo + (hi - lo) / 2;
            if (t[mid].ticks < sc->s[k].ticks)
                lo = mid + 1;
            else
                hi = mid;
        }
        if (lo < nt && t[lo].ticks == sc->s[k].ticks) {
            sc->s[kept] = sc->s[k];
            sc->truth[kept++] = t[lo].q;
        }
    }
    if (kept < sc->n)
        fprintf(stderr, "hmd-bench predict: %s: %zu of %zu samples without truth, left out\n",
                sc->name, sc->n - kept, sc->n);
    sc->n = kept;
    return 0;
}

/* ---- scenes ----------------------------------------------------------- */

static int load_real(bp_scene *sc, const char *dir, const char *file, const char *name,
                     int still, double max_s)
{
    char path[1024], err[512];
    snprintf(path, sizeof path, "%s/%s", dir, file);
    memset(sc, 0, sizeof *sc);
    if (access(path, R_OK) != 0) {
        fprintf(stderr, "hmd-bench predict: %s: not found, scene %s skipped\n", path, name);
        return -1;
    }
    sc->s = predict_eval_load(path, &sc->n, err, sizeof err);
    if (!sc->s) {
        fprintf(stderr, "hmd-bench predict: %s: %s\n", path, err);
        return -1;
    }
    if (max_s > 0 && sc->n) {
        size_t k = 0;
        while (k < sc->n && (double)(sc->s[k].ticks - sc->s[0].ticks) / BP_TICK_HZ < max_s)
            k++;
        sc->n = k;
    }
    snprintf(sc->name, sizeof sc->name, "%s", name);
    sc->still = still;
    /* A moving recording is scored from the first sample: the reference is
     * the same filter, so its convergence does not show as prediction error
     * (and the target numbers score the whole recording). A still
     * one measures steady-state jitter: the first 2 s, where the filter's
     * tilt and bias settle, are left out as on synthetic scenes. */
    sc->warmup_s = still ? 0 : 1e-9;
    return 0;
}

/* The wrap moment synth_capture.c draws for a seed (its "clock" stream:
 * one u64, then uniform U, wrap at 4.5 + U s). Checked against the
 * summary after writing. */
static double predicted_wrap_s(uint64_t seed)
{
    synth_rng r;
    synth_rng_seed(&r, seed, 0x636c6f636bull);
    (void)synth_rng_u64(&r);
    return 4.5 + synth_rng_uniform(&r);
}

static int load_synth(bp_scene *sc, const char *tmpdir, synth_profile prof, uint64_t seed,
                      double seconds, const char *name, int still)
{
    char path[1024], tpath[1100], upath[1100], err[512];
    memset(sc, 0, sizeof *sc);
    snprintf(path, sizeof path, "%s/%s.pcap", tmpdir, name);
    snprintf(tpath, sizeof tpath, "%s.truth.csv", path);
    snprintf(upath, sizeof upath, "%s.usbdevs", path);
    synth_options o = {.seed = seed, .profile = prof, .seconds = seconds, .out_path = path,
                       .truth_path = tpath};
    synth_summary sum;
    if (synth_write_capture(&o, &sum, err, sizeof err) != 0) {
        fprintf(stderr, "hmd-bench predict: synth %s: %s\n", name, err);
        return -1;
    }
    snprintf(sc->name, sizeof sc->name, "%s", name);
    sc->still = still;
    sc->s = predict_eval_load(path, &sc->n, err, sizeof err);
    size_t nt = 0;
    synth_truth_q *t = synth_truth_read_q(tpath, &nt);
    int rc = 0;
    if (!sc->s || !t || attach_truth(sc, t, nt) != 0) {
        fprintf(stderr, "hmd-bench predict: synth %s: %s\n", name, sc->s ? "truth unreadable" : err);
        scene_free(sc);
        rc = -1;
    } else {
        fprintf(stderr, "hmd-bench predict: scene %s: %zu samples, tick wrap at %.3f s\n", name,
                sc->n, sum.wrap_at_s);
    }
    free(t);
    unlink(path);
    unlink(tpath);
    unlink(upath);
    return rc;
}

/* The fast-turn motion at a 300 deg/s peak through the synthesiser's sensor
 * model, in memory: the same noise and bias walk, no USB faults. */
static int make_turn300(bp_scene *sc, uint64_t seed, double seconds)
{
    memset(sc, 0, sizeof *sc);
    snprintf(sc->name, sizeof sc->name, "turn-300");
    size_t n = (size_t)(seconds * BP_TICK_HZ / BP_IMU_PERIOD_TICKS);
    sc->s = calloc(n ? n : 1, sizeof *sc->s);
    sc->truth = malloc((n ? n : 1) * sizeof *sc->truth);
    if (!sc->s || !sc->truth) {
        scene_free(sc);
        return -1;
    }
    synth_motion m;
    synth_motion_init(&m, SYNTH_PROFILE_FAST_TURN, seed);
    m.turn_peak_rad_s = 300.0 * M_PI / 180.0;
    synth_imu_model im;
    synth_imu_model_init(&im, seed, 1);
    const uint64_t tick0 = 1000000;
    for (size_t i = 0; i < n; i++) {
        double ti = (double)i * BP_IMU_PERIOD_TICKS / BP_TICK_HZ;
        synth_truth tr;
        synth_imu_meas me;
        synth_motion_eval(&m, ti, &tr);
        synth_imu_measure(&im, &tr, i ? BP_IMU_PERIOD_TICKS / BP_TICK_HZ : 0, &me);
        hmd_imu_sample *s = &sc->s[i];
        s->ticks = tick0 + (uint64_t)llround((double)i * BP_IMU_PERIOD_TICKS);
        s->sample_ns = (int64_t)llround((double)s->ticks * 1e9 / BP_TICK_HZ);
        s->host_ns = s->sample_ns + 1000000;
        memcpy(s->acc_m_s2, me.cal_acc, sizeof s->acc_m_s2);
        memcpy(s->gyro_rad_s, me.cal_gyro, sizeof s->gyro_rad_s);
        memcpy(s->raw_acc, me.raw_acc, sizeof s->raw_acc);
        memcpy(s->raw_gyro, me.raw_gyro, sizeof s->raw_gyro);
        s->seq = (uint8_t)i;
        s->flags = me.saturated;
        sc->truth[i] = quat_normalize((quat){tr.q[0], tr.q[1], tr.q[2], tr.q[3]});
    }
    sc->n = n;
    return 0;
}

/* A copy of src with the noise scaled to `noise_x` times the synthesiser's
 * (extra gaussian noise of std base*sqrt(x^2-1)) and a share `drop` of the
 * samples dropped at random. Seeded. */
static int derive(bp_scene *dst, const bp_scene *src, const char *name, double noise_x,
                  double drop, uint64_t seed)
{
    memset(dst, 0, sizeof *dst);
    snprintf(dst->name, sizeof dst->name, "%s", name);
    dst->still = src->still;
    dst->s = malloc((src->n ? src->n : 1) * sizeof *dst->s);
    dst->truth = src->truth ? malloc((src->n ? src->n : 1) * sizeof *dst->truth) : NULL;
    if (!dst->s || (src->truth && !dst->truth)) {
        scene_free(dst);
        return -1;
    }
    synth_rng r;
    synth_rng_seed(&r, seed, 0x6e6f697365ull /* "noise" */);
    synth_rng rd;
    synth_rng_seed(&rd, seed, 0x64726f70ull /* "drop" */);
    double extra = noise_x > 1 ? sqrt(noise_x * noise_x - 1) : 0;
    size_t n = 0;
    for (size_t k = 0; k < src->n; k++) {
        if (drop > 0 && synth_rng_uniform(&rd) < drop)
            continue;
        hmd_imu_sample s = src->s[k];
        if (extra > 0)
            for (int i = 0; i < 3; i++) {
                s.gyro_rad_s[i] += extra * BP_GYRO_NOISE * synth_rng_gauss(&r);
                s.acc_m_s2[i] += extra * BP_ACC_NOISE * synth_rng_gauss(&r);
            }
        dst->s[n] = s;
        if (src->truth)
            dst->truth[n] = src->truth[k];
        n++;
    }
    dst->n = n;
    return 0;
}

/* ---- fusion: inclination --------------------------------------------- */

static int cmp_double(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return a < b ? -1 : a > b;
}

typedef struct bp_incl {
    double rms, p99;
    int have;
} bp_incl;

static volatile double bp_sink;

double bench_fusion_update_ns(const hmd_imu_sample *s, size_t n, fusion_method fm, int passes)
{
    fusion_config fc = {.method = fm};
    fusion_filter f;
    double best = 0;
    for (int pass = 0; pass < passes && n; pass++) {
        fusion_init(&f, &fc);
        int64_t t0 = bench_now_ns();
        for (size_t k = 0; k < n; k++)
            fusion_update(&f, &s[k]);
        double ns = (double)(bench_now_ns() - t0) / (double)n;
        if (pass == 0 || ns < best)
            best = ns;
        bp_sink = fusion_get_state(&f)->q.w;
    }
    return best;
}

static bp_incl fusion_incl(const bp_scene *sc, fusion_method fm, double warmup_s)
{
    bp_incl r = {0};
    fusion_config fc = {.method = fm};
    fusion_filter f;
    if (!sc->truth || !sc->n)
        return r;
    double *e = malloc(sc->n * sizeof *e);
    if (!e)
        return r;
    size_t m = 0;
    double ss = 0;
    fusion_init(&f, &fc);
    for (size_t k = 0; k < sc->n; k++) {
        fusion_update(&f, &sc->s[k]);
        if ((double)(sc->s[k].ticks - sc->s[0].ticks) / BP_TICK_HZ < warmup_s)
            continue;
        double a = incl_angle_deg(fusion_get_state(&f)->q, sc->truth[k]);
        e[m++] = a;
        ss += a * a;
    }
    if (m) {
        qsort(e, m, sizeof *e, cmp_double);
        r.rms = sqrt(ss / (double)m);
        r.p99 = e[(size_t)(0.99 * (double)(m - 1))];
        r.have = 1;
    }
    free(e);
    return r;
}

/* VQF's input: t_s, gyro, accel (headset frame), truth, score (1: a real
 * sample after warmup). VQF wants a fixed rate: gaps are filled with
 * linearly interpolated rows that are not scored. */
static int write_vqf_csv(const bp_scene *sc, const char *dir, double warmup_s)
{
    char path[1400];
    if (snprintf(path, sizeof path, "%s/%s.csv", dir, sc->name) >= (int)sizeof path)
        return -1;
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fprintf(f, "t_s,gx,gy,gz,ax,ay,az,qw,qx,qy,qz,score\n");
    uint64_t t0 = sc->s[0].ticks;
    double per = BP_IMU_PERIOD_TICKS;
    const hmd_imu_sample *prev = NULL;
    for (size_t k = 0; k < sc->n; k++) {
        const hmd_imu_sample *s = &sc->s[k];
        if (prev && s->ticks <= prev->ticks)
            continue;
        if (prev) {
            double d = (double)(s->ticks - prev->ticks);
            long fill = lround(d / per) - 1;
            for (long i = 1; i <= fill; i++) {
                double u = (double)i / (double)(fill + 1);
                double g[3], a[3];
                for (int j = 0; j < 3; j++) {
                    g[j] = prev->gyro_rad_s[j] + u * (s->gyro_rad_s[j] - prev->gyro_rad_s[j]);
                    a[j] = prev->acc_m_s2[j] + u * (s->acc_m_s2[j] - prev->acc_m_s2[j]);
                }
                fprintf(f, "%.9f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,1,0,0,0,0\n",
                        ((double)(prev->ticks - t0) + u * d) / BP_TICK_HZ, g[0], g[1], g[2], a[0],
                        a[1], a[2]);
            }
        }
        double t = (double)(s->ticks - t0) / BP_TICK_HZ;
        quat q = sc->truth[k];
        fprintf(f, "%.9f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.12g,%.12g,%.12g,%.12g,%d\n", t,
                s->gyro_rad_s[0], s->gyro_rad_s[1], s->gyro_rad_s[2], s->acc_m_s2[0],
                s->acc_m_s2[1], s->acc_m_s2[2], q.w, q.x, q.y, q.z, t >= warmup_s);
        prev = s;
    }
    fclose(f);
    return 0;
}

/* ---- the run ----------------------------------------------------------- */

static void csv_num(FILE *f, double v) { fprintf(f, ",%.6g", v); }

/* The cost of a pair on a scene, apart from the error passes (whose
 * per-call clock reads would be most of a predict call), each the min over
 * BP_COST_PASSES passes (on a shared machine the minimum is the run least
 * disturbed): update = fusion + predictor update per sample, run together;
 * fusion = fusion_update alone (bench_fusion_update_ns, once per fusion
 * method and scene, by the caller of run_pairs); predictor = predict_update alone over the
 * fusion states stored beforehand (`states`, also once per fusion method,
 * so that loop holds no fusion work); predict = one predict_orientation
 * call, timed in batches of 32 at every 64th sample (the motion state
 * varies). */
#define BP_COST_PASSES 5

typedef struct bp_cost {
    double update_ns, predict_ns, fusion_ns, predictor_ns;
} bp_cost;

static double bp_min_or_0(double v) { return isfinite(v) ? v : 0; }

/* fusion_update's state after every sample of the scene, malloc'd (NULL
 * when out of memory). */
static fusion_state *fusion_states(const bp_scene *sc, fusion_method fm)
{
    fusion_config fc = {.method = fm};
    fusion_filter f;
    fusion_state *states = malloc((sc->n ? sc->n : 1) * sizeof *states);
    if (!states)
        return NULL;
    fusion_init(&f, &fc);
    for (size_t k = 0; k < sc->n; k++) {
        fusion_update(&f, &sc->s[k]);
        states[k] = *fusion_get_state(&f);
    }
    return states;
}

static bp_cost pair_cost(const bp_scene *sc, fusion_method fm, predict_method pm,
                         const fusion_state *states)
{
    bp_cost c = {INFINITY, INFINITY, 0, INFINITY};
    fusion_config fc = {.method = fm};
    predict_config pc = {.method = pm};
    fusion_filter f;
    predictor p;
    for (int pass = 0; pass < BP_COST_PASSES && sc->n; pass++) {
        fusion_init(&f, &fc);
        predict_init(&p, &pc);
        int64_t t0 = bench_now_ns();
        for (size_t k = 0; k < sc->n; k++) {
            fusion_update(&f, &sc->s[k]);
            predict_update(&p, fusion_get_state(&f));
        }
        double u = (double)(bench_now_ns() - t0) / (double)sc->n;
        if (u < c.update_ns)
            c.update_ns = u;

        if (states) {
            predict_init(&p, &pc);
            t0 = bench_now_ns();
            for (size_t k = 0; k < sc->n; k++)
                predict_update(&p, &states[k]);
            u = (double)(bench_now_ns() - t0) / (double)sc->n;
            if (u < c.predictor_ns)
                c.predictor_ns = u;
            bp_sink = predict_orientation(&p, 0.02).w;
        }

        fusion_init(&f, &fc);
        predict_init(&p, &pc);
        int64_t pt = 0;
        size_t calls = 0;
        double acc = 0;
        for (size_t k = 0; k < sc->n; k++) {
            fusion_update(&f, &sc->s[k]);
            predict_update(&p, fusion_get_state(&f));
            if (k % 64 != 63)
                continue;
            int64_t a0 = bench_now_ns();
            for (int i = 0; i < 32; i++)
                acc += predict_orientation(&p, 0.020 + 1e-4 * i).w;
            pt += bench_now_ns() - a0;
            calls += 32;
        }
        bp_sink = acc;
        if (calls && (double)pt / (double)calls < c.predict_ns)
            c.predict_ns = (double)pt / (double)calls;
    }
    c.update_ns = bp_min_or_0(c.update_ns);
    c.predict_ns = bp_min_or_0(c.predict_ns);
    c.predictor_ns = bp_min_or_0(c.predictor_ns);
    return c;
}

/* fusion_ns[i]: fms[i]'s fusion_update cost on the scene (NULL for the
 * sweeps, which measure no cost). */
static int run_pairs(const bp_scene *sc, const fusion_method *fms, const double *fusion_ns,
                     size_t nf, const predict_method *pms, size_t np, double warmup_s, FILE *csv,
                     FILE *sweep, const char *sweep_kind, double level)
{
    for (size_t i = 0; i < nf; i++) {
        /* What depends on the fusion alone, once for all its predictors. */
        fusion_state *states = sweep ? NULL : fusion_states(sc, fms[i]);
        for (size_t j = 0; j < np; j++) {
            bp_cost cost = {0, 0, 0, 0};
            if (!sweep) {
                cost = pair_cost(sc, fms[i], pms[j], states);
                cost.fusion_ns = fusion_ns[i];
            }
            if (!sweep && fms[i] == FUSION_ESKF && pms[j] == PREDICT_ADAPTIVE)
                fprintf(stderr,
                        "hmd-bench predict: %-16s eskf+adaptive: fusion update %.1f ns, "
                        "predictor update %.1f ns (together %.1f), predict %.1f ns\n",
                        sc->name, cost.fusion_ns, cost.predictor_ns, cost.update_ns,
                        cost.predict_ns);
            for (size_t h = 0; h < BP_NH; h++) {
                predict_eval_opts o = {.fusion = fms[i], .predictor = pms[j],
                                       .horizon_s = k_horizons_ms[h] / 1e3,
                                       .warmup_s = sc->warmup_s > 0 ? sc->warmup_s : warmup_s,
                                       .truth = sc->truth};
                predict_eval_stats st;
                if (predict_eval_run(sc->s, sc->n, &o, &st) != 0) {
                    free(states);
                    return -1;
                }
                if (!st.scored)
                    continue;
                FILE *f = sweep ? sweep : csv;
                fprintf(f, "%s,%s,", fusion_method_name(fms[i]), predict_method_name(pms[j]));
                if (sweep)
                    fprintf(f, "%s,%g", sweep_kind, level);
                else
                    fprintf(f, "%s", sc->name);
                fprintf(f, ",%g", k_horizons_ms[h]);
                csv_num(f, st.mean_deg);
                csv_num(f, st.p50_deg);
                csv_num(f, st.p99_deg);
                csv_num(f, st.max_deg);
                csv_num(f, st.rms_deg);
                if (!sweep) {
                    if (sc->still)
                        csv_num(f, st.rms_deg);
                    else
                        fputc(',', f);
                    fprintf(f, ",%.1f,%.1f,%.1f,%.1f", cost.update_ns, cost.predict_ns,
                            cost.fusion_ns, cost.predictor_ns);
                }
                fputc('\n', f);
            }
        }
        free(states);
    }
    return 0;
}

int bench_python_has_vqf(void)
{
    return system("python3 -c 'import vqf' >/dev/null 2>&1") == 0;
}

const char *bench_vqf_script(void)
{
    const char *e = getenv("HMD_VQF_SCRIPT");
    if (e && *e)
        return e;
    return access("tools/charts/vqf_reference.py", R_OK) == 0 ? "tools/charts/vqf_reference.py"
                                                               : NULL;
}

/* Runs VQF on the scenes' CSVs; appends its rows to fusion.csv. */
static void run_vqf(const bench_args *a, const char *vdir, const bp_scene *sc, size_t ns,
                    FILE *fcsv)
{
    const char *script = bench_vqf_script();
    if (!script) {
        fprintf(stderr, "hmd-bench predict: tools/charts/vqf_reference.py not found (run from "
                        "the source tree or set HMD_VQF_SCRIPT): VQF reference skipped\n");
        return;
    }
    if (!bench_python_has_vqf()) {
        fprintf(stderr, "hmd-bench predict: python3 cannot import vqf (pip install vqf): VQF "
                        "reference skipped\n");
        return;
    }
    char out[1200], cmd[16384];
    snprintf(out, sizeof out, "%s/vqf_result.csv", a->out_dir);
    int len = snprintf(cmd, sizeof cmd, "python3 '%s' --out '%s'", script, out);
    for (size_t i = 0; i < ns && len < (int)sizeof cmd - 1200; i++)
        if (sc[i].truth)
            len += snprintf(cmd + len, sizeof cmd - (size_t)len, " '%s/%s.csv'", vdir, sc[i].name);
    fprintf(stderr, "hmd-bench predict: %s\n", cmd);
    int rc = system(cmd);
    if (rc != 0) {
        fprintf(stderr, "hmd-bench predict: the VQF reference failed (status %d)\n", rc);
        return;
    }
    FILE *f = fopen(out, "r");
    if (!f)
        return;
    char line[512];
    while (fgets(line, sizeof line, f)) {
        if (!strncmp(line, "scene,", 6))
            continue;
        fprintf(fcsv, "vqf,%s", line);
        if (!strchr(line, '\n'))
            fputc('\n', fcsv);
    }
    fclose(f);
}

static void rmtree_flat(const char *dir)
{
    /* Only what this file put there: every scene file is unlinked after
     * loading, so the folder is empty. */
    if (rmdir(dir) != 0)
        fprintf(stderr, "hmd-bench predict: %s: %s\n", dir, strerror(errno));
}

int bench_predict(const bench_args *a)
{
    int64_t t_start = bench_now_ns();
    const int quick = a->quick;
    const double seconds = quick ? 3.0 : 10.0;
    const double warmup_s = quick ? 1.0 : 2.0;

    static const fusion_method all_f[] = {FUSION_GYRO, FUSION_COMPLEMENTARY, FUSION_MAHONY,
                                          FUSION_MADGWICK, FUSION_ESKF};
    static const predict_method all_p[] = {PREDICT_HOLD,         PREDICT_CONST_VEL, PREDICT_CONST_ACC,
                                           PREDICT_SPEED_SCALED, PREDICT_DES,       PREDICT_KALMAN,
                                           PREDICT_ADAPTIVE};
    static const fusion_method quick_f[] = {FUSION_GYRO, FUSION_ESKF};
    static const predict_method quick_p[] = {PREDICT_CONST_VEL, PREDICT_CONST_ACC, PREDICT_ADAPTIVE};
    const fusion_method *fms = quick ? quick_f : all_f;
    const predict_method *pms = quick ? quick_p : all_p;
    size_t nf = quick ? 2 : 5, np = quick ? 3 : 7;

    char tmpdir[] = "/tmp/hmd-bench-predict-XXXXXX";
    if (!mkdtemp(tmpdir)) {
        fprintf(stderr, "hmd-bench predict: mkdtemp: %s\n", strerror(errno));
        return 1;
    }

    bp_scene sc[16];
    size_t ns = 0;
    const char *cap = a->captures_dir;
    if (cap) {
        if (load_real(&sc[ns], cap, "index-yank-up-down.rec.gz", "real-index-yank", 0,
                      quick ? seconds : 0) == 0)
            ns++;
        if (load_real(&sc[ns], cap, "vive_cal.pcap.gz", "real-vive-still", 1, quick ? seconds : 0) == 0)
            ns++;
    } else {
        fprintf(stderr, "hmd-bench predict: no captures folder: real recordings skipped\n");
    }
    size_t first_synth = ns;
    if (load_synth(&sc[ns], tmpdir, SYNTH_PROFILE_STILL, 1, seconds, "still", 1) == 0)
        ns++;
    size_t look = ns;
    if (load_synth(&sc[ns], tmpdir, SYNTH_PROFILE_LOOK_AROUND, 1, seconds, "look-around", 0) == 0)
        ns++;
    else
        look = (size_t)-1;
    if (!quick && make_turn300(&sc[ns], 1, seconds) == 0)
        ns++;
    if (!quick && load_synth(&sc[ns], tmpdir, SYNTH_PROFILE_SHAKE, 1, seconds, "shake", 0) == 0)
        ns++;
    if (load_synth(&sc[ns], tmpdir, SYNTH_PROFILE_FAST_TURN, 1, seconds, "fast-turn", 0) == 0)
        ns++;
    if (!quick && look != (size_t)-1) {
        if (derive(&sc[ns], &sc[look], "high-noise", 10.0, 0.0, 2) == 0)
            ns++;
        if (derive(&sc[ns], &sc[look], "drop-5", 1.0, 0.05, 3) == 0)
            ns++;
    }
    if (!quick) {
        /* A seed whose wrap lands inside the turn at 4.5-4.9 s. */
        uint64_t seed = 0;
        for (uint64_t s = 2; s < 200 && !seed; s++) {
            double w = predicted_wrap_s(s);
            if (w > 4.55 && w < 4.85)
                seed = s;
        }
        if (seed &&
            load_synth(&sc[ns], tmpdir, SYNTH_PROFILE_FAST_TURN, seed, seconds, "wrap-mid-turn", 0) == 0)
            ns++;
    }

    FILE *csv = bench_open_csv(a, "predict.csv");
    FILE *fcsv = bench_open_csv(a, "fusion.csv");
    FILE *scsv = bench_open_csv(a, "predict_sweep.csv");
    int rc = 0;
    if (!csv || !fcsv || !scsv) {
        rc = 1;
        goto done;
    }
    fprintf(csv, "fusion,predictor,scene,horizon_ms,mean_deg,p50_deg,p99_deg,max_deg,rms_deg,"
                 "jitter_deg_rms_still,update_ns,predict_ns,fusion_update_ns,"
                 "predictor_update_ns\n");
    fprintf(fcsv, "fusion,scene,incl_rms_deg,incl_p99_deg,update_ns\n");
    fprintf(scsv, "fusion,predictor,sweep,level,horizon_ms,mean_deg,p50_deg,p99_deg,max_deg,"
                  "rms_deg\n");

    char vdir[1100];
    snprintf(vdir, sizeof vdir, "%s/vqf", a->out_dir);
    int vqf_ok = mkdir(vdir, 0777) == 0 || errno == EEXIST;

    for (size_t i = 0; i < ns; i++) {
        int64_t t0 = bench_now_ns();
        double fusion_ns[FUSION_METHOD_COUNT];
        for (size_t j = 0; j < nf; j++)
            fusion_ns[j] = bench_fusion_update_ns(sc[i].s, sc[i].n, fms[j], BP_COST_PASSES);
        if (run_pairs(&sc[i], fms, fusion_ns, nf, pms, np, warmup_s, csv, NULL, NULL, 0) != 0) {
            fprintf(stderr, "hmd-bench predict: out of memory\n");
            rc = 1;
            goto done;
        }
        for (size_t j = 0; j < nf; j++) {
            bp_incl r = fusion_incl(&sc[i], fms[j], warmup_s);
            if (r.have)
                fprintf(fcsv, "%s,%s,%.6g,%.6g,%.1f\n", fusion_method_name(fms[j]), sc[i].name,
                        r.rms, r.p99, fusion_ns[j]);
            else
                fprintf(fcsv, "%s,%s,,,%.1f\n", fusion_method_name(fms[j]), sc[i].name, fusion_ns[j]);
        }
        if (sc[i].truth && vqf_ok && write_vqf_csv(&sc[i], vdir, warmup_s) != 0)
            vqf_ok = 0;
        fprintf(stderr, "hmd-bench predict: %-16s %6zu samples, %.2f s\n", sc[i].name, sc[i].n,
                (double)(bench_now_ns() - t0) / 1e9);
    }
    fflush(csv);

    /* Sweeps on look-around: noise, then drop rate. */
    if (look != (size_t)-1) {
        static const double noise_full[] = {1, 3, 10}, drop_full[] = {0, 0.01, 0.05, 0.20};
        static const double noise_quick[] = {1, 10}, drop_quick[] = {0, 0.20};
        const double *nl = quick ? noise_quick : noise_full, *dl = quick ? drop_quick : drop_full;
        size_t nn = quick ? 2 : 3, nd = quick ? 2 : 4;
        int64_t t0 = bench_now_ns();
        for (size_t k = 0; k < nn + nd && rc == 0; k++) {
            int is_noise = k < nn;
            double lv = is_noise ? nl[k] : dl[k - nn];
            bp_scene d;
            if (derive(&d, &sc[look], "sweep", is_noise ? lv : 1.0, is_noise ? 0.0 : lv,
                       100 + k) != 0 ||
                run_pairs(&d, fms, NULL, nf, pms, np, warmup_s, NULL, scsv, is_noise ? "noise" : "drop",
                          is_noise ? lv : lv * 100.0) != 0)
                rc = 1;
            scene_free(&d);
        }
        fprintf(stderr, "hmd-bench predict: sweeps %.2f s\n", (double)(bench_now_ns() - t0) / 1e9);
    }

    if (vqf_ok && ns > first_synth)
        run_vqf(a, vdir, sc, ns, fcsv);
    if (bench_broad(a) != 0)
        rc = 1;

done:
    if (csv)
        fclose(csv);
    if (fcsv)
        fclose(fcsv);
    if (scsv)
        fclose(scsv);
    for (size_t i = 0; i < ns; i++)
        scene_free(&sc[i]);
    rmtree_flat(tmpdir);
    fprintf(stderr, "hmd-bench predict: done in %.1f s\n", (double)(bench_now_ns() - t_start) / 1e9);
    return rc;
}
