/* Tests of driver/timing/vsync: the vblank counter under lost reports, the
 * tick wrap, resets and suspends; vsync prediction over 1 s of lost reports;
 * OpenVR-style queries; the photon model; the phase-unknown fallback.
 *
 * Bound for prediction: 100 us p99 over a 90-frame (1 s) horizon (the
 * issue's target). Derivation: the fit's period error over 128 vsyncs with
 * +-2 us timestamp noise is ~3 ns/frame (sigma sqrt(12/N^3)), 0.3 us at 90
 * frames; the host mapping adds the clock's error (~10 us p99 at 1 ms jitter)
 * (~4 us p99 at 1 ms jitter) and its skew error over 1 s (< 1 us), and the
 * truth itself carries the +-2 us vsync timestamp noise. Measured p99:
 * 5-10 us, so the target holds with a 10x margin. The synthesiser-capture
 * test uses 20 us for one frame ahead on its gentler link.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "synth.h"
#include "synth_rng.h"
#include "timing/vsync.h"
#include "timing_synth.h"

#define VIVE_HZ 89.53
#define IMU_PERIOD_TICKS 47983.5

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

static tsynth_link link_of(uint64_t seed, double jitter_ns, double skew_ppm, double drop)
{
    return (tsynth_link){.seed = seed,
                         .offset_ns = 5000000000LL,
                         .skew_ppm = skew_ppm,
                         .delay_floor_ns = 100000,
                         .jitter_mean_ns = jitter_ns,
                         .drop_p = drop,
                         .burst_p = 0.01,
                         .burst_max = 4};
}

/* The true panel period in device ticks: the EDID's rate, off by `ppm`
 * (the panel's crystal against the 48 MHz one). */
static double panel_period(double ppm) { return 48e6 / VIVE_HZ * (1.0 + ppm * 1e-6); }

/* Unwraps u32 ticks by accumulating differences, as the report pump does. */
typedef struct unwrap {
    int started;
    uint32_t last;
    uint64_t value;
} unwrap;
static uint64_t unwrap_push(unwrap *u, uint32_t t)
{
    if (!u->started) {
        u->started = 1;
        u->value = t;
    } else {
        u->value += (uint32_t)(t - u->last);
    }
    u->last = t;
    return u->value;
}

/* Runs vsyncs (and optionally IMU samples into a clock) and checks every
 * delivered vsync gets its true index (minus the first delivered one). */
static void check_counter(vsync_estimator est, double drop, double ppm, uint64_t first_ticks,
                          int wrap32)
{
    const size_t n = 2000;
    tsynth_link l = link_of(21, 5e5, 50, drop);
    tsynth_sample *v = malloc(n * sizeof *v);
    assert_non_null(v);
    tsynth_vsync(&l, first_ticks, panel_period(ppm), 96, n, v);
    vsync_config cfg = {.refresh_hz = VIVE_HZ, .estimator = est};
    vsync_est e;
    vsync_init(&e, &cfg);
    unwrap u = {0};
    int64_t first = -1;
    uint64_t prev = 0, lost_true = 0;
    for (size_t i = 0; i < n; i++) {
        if (v[i].arrival_ns < 0) {
            if (first >= 0) lost_true++;
            continue;
        }
        uint64_t t = wrap32 ? unwrap_push(&u, (uint32_t)v[i].ticks) : v[i].ticks;
        if (first < 0) first = (int64_t)i;
        uint64_t id = vsync_update(&e, NULL, t, v[i].arrival_ns);
        assert_int_equal(id, (uint64_t)((int64_t)i - first));
        assert_true(id >= prev);
        prev = id;
    }
    /* Trailing losses are not seen yet. */
    size_t tail = 0;
    for (size_t i = n; i-- > 0 && v[i].arrival_ns < 0;) tail++;
    assert_int_equal(e.lost, lost_true - tail);
    assert_int_equal(e.resets + e.rephases, 0);
    free(v);
}

static void test_counter_exact_10pct_drop(void **state)
{
    (void)state;
    for (int est = VSYNC_EST_LAST; est < VSYNC_EST_COUNT; est++) {
        check_counter((vsync_estimator)est, 0.10, 80.0, 123456789ull, 0);
        check_counter((vsync_estimator)est, 0.10, -100.0, 987654321ull, 0);
    }
}

static void test_counter_across_wrap(void **state)
{
    (void)state;
    /* 2000 vblanks = 22 s, starting 3 s before the u32 wrap. */
    uint64_t first = (1ull << 32) - 3ull * 48000000ull;
    for (int est = VSYNC_EST_LAST; est < VSYNC_EST_COUNT; est++)
        check_counter((vsync_estimator)est, 0.10, 30.0, first, 1);
}

static void test_counter_long_outage(void **state)
{
    (void)state;
    /* 1 s and 20 s without a report: counted exactly by elapsed periods. */
    vsync_config cfg = {.refresh_hz = VIVE_HZ};
    vsync_est e;
    vsync_init(&e, &cfg);
    double p = panel_period(70);
    uint64_t t0 = 1000000;
    int64_t h0 = 1000000000LL;
    uint64_t id = 0;
    for (int i = 0; i < 300; i++)
        id = vsync_update(&e, NULL, t0 + (uint64_t)llround(i * p), h0 + (int64_t)llround(i * p * 125 / 6));
    assert_int_equal(id, 299);
    int jumps[] = {90, 1790};
    int k = 299;
    for (int j = 0; j < 2; j++) {
        k += jumps[j];
        id = vsync_update(&e, NULL, t0 + (uint64_t)llround(k * p), h0 + (int64_t)llround(k * p * 125 / 6));
        assert_int_equal(id, (uint64_t)k);
    }
    assert_int_equal(e.lost, 90 - 1 + 1790 - 1);
}

/* The target: next-vsync prediction within 100 us p99 over 1 s of
 * lost reports, through the clock, under 1 ms USB jitter and 100 ppm. */
static void test_prediction_over_1s_outage(void **state)
{
    (void)state;
    const double skews[] = {100.0, -100.0};
    for (int si = 0; si < 2; si++) {
        tsynth_link l = link_of(31 + (uint64_t)si, 1e6, skews[si], 0.01);
        const size_t n_imu = 20000, n_vs = 1780;
        tsynth_sample *imu = malloc(n_imu * sizeof *imu), *vs = malloc(n_vs * sizeof *vs);
        assert_non_null(imu);
        assert_non_null(vs);
        tsynth_imu(&l, 4000000000ull, IMU_PERIOD_TICKS, n_imu, imu);
        tsynth_vsync(&l, 4000000000ull + 12345, panel_period(-60), 96, n_vs, vs);
        clock_est c;
        clock_init(&c, NULL);
        vsync_config cfg = {.refresh_hz = VIVE_HZ};
        vsync_est e;
        vsync_init(&e, &cfg);
        int64_t *err = malloc(n_vs * 90 * sizeof *err);
        assert_non_null(err);
        size_t ne = 0, ii = 0;
        int64_t first = -1;
        for (size_t k = 0; k < n_vs; k++) {
            if (vs[k].arrival_ns < 0) continue;
            /* The pump interleaves by arrival. */
            while (ii < n_imu && (imu[ii].arrival_ns < 0 || imu[ii].arrival_ns <= vs[k].arrival_ns)) {
                if (imu[ii].arrival_ns >= 0) clock_update(&c, imu[ii].ticks, imu[ii].arrival_ns, NULL);
                ii++;
            }
            if (first < 0) first = (int64_t)k;
            uint64_t id = vsync_update(&e, &c, vs[k].ticks, vs[k].arrival_ns);
            if (vs[k].event_ns - imu[0].event_ns < 3000000000LL) continue;
            /* Predict the next 90 vblanks as if every report were then lost. */
            for (size_t h = 1; h <= 90 && k + h < n_vs; h++) {
                int64_t pred;
                assert_int_equal(vsync_predict_host_ns(&e, &c, id + h, &pred), VSYNC_OK);
                int64_t d = pred - vs[k + h].event_ns;
                err[ne++] = d < 0 ? -d : d;
            }
        }
        qsort(err, ne, sizeof *err, cmp_i64);
        int64_t p99 = err[ne * 99 / 100];
        print_message("skew %g: 1..90-frame prediction p50 %lld p99 %lld max %lld ns (%zu)\n",
                      skews[si], (long long)err[ne / 2], (long long)p99, (long long)err[ne - 1], ne);
        assert_true(ne > 10000);
        assert_true(p99 < 100000);
        free(err);
        free(imu);
        free(vs);
    }
}

static void test_device_reset_counter_monotone(void **state)
{
    (void)state;
    vsync_config cfg = {.refresh_hz = VIVE_HZ};
    vsync_est e;
    vsync_init(&e, &cfg);
    double p = panel_period(0);
    int64_t pns = (int64_t)llround(p * 125 / 6);
    uint64_t t0 = 3000000000ull, id = 0;
    int64_t h = 1000000000LL;
    for (int i = 0; i < 200; i++, h += pns) id = vsync_update(&e, NULL, t0 + (uint64_t)llround(i * p), h);
    /* Reset: ticks restart near 0, 500 ms later on the host (~44.8 vblanks). */
    h += 500000000LL - pns;
    uint64_t before = id;
    for (int i = 0; i < 200; i++, h += pns) {
        uint64_t nid = vsync_update(&e, NULL, 5000 + (uint64_t)llround(i * p), h);
        assert_true(nid > id);
        assert_true(nid == id + 1 || i == 0);
        id = nid;
    }
    assert_int_equal(e.resets, 1);
    /* The gap was counted by host time: 500 ms / 11.17 ms = 44.8 -> 45. */
    assert_int_equal(id - before - 199, 45);
    /* A reset read as a forward jump (a modular unwrap) also counts by host time. */
    uint64_t last_t = 5000 + (uint64_t)llround(199 * p);
    uint64_t nid = vsync_update(&e, NULL, last_t + 48000000ull * 60, h + 4 * pns);
    assert_true(nid == id + 5);
    assert_int_equal(e.resets, 2);
}

static void test_suspend_consistent_gap(void **state)
{
    (void)state;
    vsync_config cfg = {.refresh_hz = VIVE_HZ};
    vsync_est e;
    vsync_init(&e, &cfg);
    double p = panel_period(20);
    uint64_t t0 = 100000;
    int64_t h0 = 7000000000LL;
    for (int i = 0; i < 200; i++)
        vsync_update(&e, NULL, t0 + (uint64_t)llround(i * p), h0 + (int64_t)llround(i * p * 125 / 6));
    int k = 199 + 447; /* 5 s */
    uint64_t id =
        vsync_update(&e, NULL, t0 + (uint64_t)llround(k * p), h0 + (int64_t)llround(k * p * 125 / 6));
    assert_int_equal(id, (uint64_t)k);
    assert_int_equal(e.resets, 0);
}

static void test_duplicate_ignored(void **state)
{
    (void)state;
    vsync_est e;
    vsync_init(&e, NULL);
    double p = 48e6 / 90.0;
    assert_int_equal(vsync_update(&e, NULL, 1000000, 1000000), 0);
    assert_int_equal(vsync_update(&e, NULL, 1000000 + (uint64_t)p, 1000000 + 11111111), 1);
    assert_int_equal(vsync_update(&e, NULL, 1000000 + (uint64_t)p + 5, 1000000 + 11200000), 1);
    assert_int_equal(e.duplicates, 1);
}

static void test_no_vsync_phase_unknown(void **state)
{
    (void)state;
    vsync_config cfg = {.refresh_hz = VIVE_HZ};
    vsync_est e;
    vsync_init(&e, &cfg);
    clock_est c;
    clock_init(&c, NULL);
    clock_update(&c, 1000, 5000000000LL, NULL);
    vsync_status st;
    vsync_get_status(&e, &c, 5000000000LL, &st);
    assert_int_equal(st.phase_known, 0);
    assert_true(fabs(st.refresh_hz - VIVE_HZ) < 1e-3);
    uint64_t id;
    int64_t since, h;
    assert_int_equal(vsync_at_host_ns(&e, &c, 5000000000LL, &id, &since), VSYNC_PHASE_UNKNOWN);
    assert_true(since >= 0 && since < e.nominal_period_ns);
    assert_int_equal(vsync_predict_host_ns(&e, &c, id + 1, &h), VSYNC_PHASE_UNKNOWN);
    assert_int_equal(h - (5000000000LL - since), e.nominal_period_ns);
    assert_int_equal(vsync_photon_host_ns(&e, &c, id, &h), VSYNC_PHASE_UNKNOWN);
}

static void test_time_since_last_vsync(void **state)
{
    (void)state;
    vsync_config cfg = {.refresh_hz = 90.0};
    vsync_est e;
    vsync_init(&e, &cfg);
    clock_est c;
    clock_init(&c, NULL);
    /* An exact clock: arrival = 1e9 + ns(ticks) + 100 us floor. */
    for (uint64_t t = 0; t < 48000000ull * 3; t += 48000)
        clock_update(&c, t, 1000000000LL + clock_ticks_to_ns(t) + 100000, NULL);
    for (int i = 0; i < 250; i++) {
        uint64_t t = 1000000 + (uint64_t)i * 533333;
        vsync_update(&e, &c, t, 1000000000LL + clock_ticks_to_ns(t) + 300000);
    }
    int64_t v249 = 1000000000LL + clock_ticks_to_ns(1000000 + 249ull * 533333);
    uint64_t id;
    int64_t since;
    assert_int_equal(vsync_at_host_ns(&e, &c, v249 + 3000000, &id, &since), VSYNC_OK);
    assert_int_equal(id, 249);
    assert_true(llabs(since - 3000000) < 100);
    /* 2.5 frames later: frame 251, half a frame in. */
    assert_int_equal(vsync_at_host_ns(&e, &c, v249 + 27777777, &id, &since), VSYNC_OK);
    assert_int_equal(id, 251);
    assert_true(llabs(since - 5555555) < 200);
    /* Stale after 10 s without a report. */
    assert_int_equal(vsync_at_host_ns(&e, &c, v249 + 11000000000LL, &id, &since), VSYNC_PHASE_UNKNOWN);
    vsync_status st;
    vsync_get_status(&e, &c, v249 + 11000000000LL, &st);
    assert_int_equal(st.phase_known, 0);
    vsync_get_status(&e, &c, v249, &st);
    assert_int_equal(st.phase_known, 1);
    assert_true(fabs(st.refresh_hz - 90.0) < 0.01);
}

static void test_photon_model(void **state)
{
    (void)state;
    for (int with_persistence = 0; with_persistence < 2; with_persistence++) {
        vsync_config cfg = {.refresh_hz = 90.0, .persistence_s = with_persistence ? 0.01111 : 0};
        vsync_est e;
        vsync_init(&e, &cfg);
        for (int i = 0; i < 10; i++)
            vsync_update(&e, NULL, 1000000 + (uint64_t)i * 533333, 1000000000LL + i * 11111104LL);
        int64_t v, mid;
        vsync_predict_host_ns(&e, NULL, 12, &v);
        vsync_photon_host_ns(&e, NULL, 12, &mid);
        int64_t scan = with_persistence ? 11110000 : 11111104;
        assert_true(llabs(mid - v - scan - 1000000) < 50);
    }
    /* A persistence that cannot be a scan-out (2 s) is ignored. */
    vsync_config cfg = {.refresh_hz = 90.0, .persistence_s = 2.0};
    vsync_est e;
    vsync_init(&e, &cfg);
    assert_true(llabs(vsync_scanout_ns(&e, NULL) - 11111111) < 2);
}

/* The synthesiser's capture: its vsync indices are the truth for the counter. */
static void test_synth_capture_counter(void **state)
{
    (void)state;
    char dir[] = "/tmp/test_timing_vsync.XXXXXX";
    assert_non_null(mkdtemp(dir));
    char out[256], truth[300], side[300], err[256];
    snprintf(out, sizeof out, "%s/v.pcap", dir);
    snprintf(truth, sizeof truth, "%s.truth.csv", out);
    snprintf(side, sizeof side, "%s.usbdevs", out);
    synth_options o = {.seed = 5, .seconds = 12, .out_path = out};
    assert_int_equal(synth_write_capture(&o, NULL, err, sizeof err), 0);
    tsynth_truth t;
    assert_int_equal(tsynth_read_truth(truth, &t), 0);
    assert_true(t.n_vsync > 900);
    vsync_config cfg = {.refresh_hz = 89.53};
    vsync_est e;
    vsync_init(&e, &cfg);
    clock_est c;
    clock_init(&c, NULL);
    size_t ii = 0;
    int64_t first = -1;
    for (size_t k = 0; k < t.n_vsync; k++) {
        if (t.vsync[k].arrival_ns < 0) continue;
        while (ii < t.n_imu && t.imu[ii].arrival_ns <= t.vsync[k].arrival_ns) {
            if (t.imu[ii].arrival_ns >= 0) clock_update(&c, t.imu[ii].ticks, t.imu[ii].arrival_ns, NULL);
            ii++;
        }
        if (first < 0) first = (int64_t)t.vsync_index[k];
        uint64_t id = vsync_update(&e, &c, t.vsync[k].ticks, t.vsync[k].arrival_ns);
        assert_int_equal(id, t.vsync_index[k] - (uint64_t)first);
        if (k + 1 < t.n_vsync && t.vsync[k].event_ns - t.imu[0].event_ns > 2000000000LL) {
            int64_t pred;
            vsync_predict_host_ns(&e, &c, id + 1, &pred);
            assert_true(llabs(pred - t.vsync[k + 1].event_ns) < 20000);
        }
    }
    tsynth_truth_free(&t);
    unlink(truth);
    unlink(out);
    unlink(side);
    rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_counter_exact_10pct_drop),
        cmocka_unit_test(test_counter_across_wrap),
        cmocka_unit_test(test_counter_long_outage),
        cmocka_unit_test(test_prediction_over_1s_outage),
        cmocka_unit_test(test_device_reset_counter_monotone),
        cmocka_unit_test(test_suspend_consistent_gap),
        cmocka_unit_test(test_duplicate_ignored),
        cmocka_unit_test(test_no_vsync_phase_unknown),
        cmocka_unit_test(test_time_since_last_vsync),
        cmocka_unit_test(test_photon_model),
        cmocka_unit_test(test_synth_capture_counter),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
