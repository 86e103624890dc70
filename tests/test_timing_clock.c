/* Tests of driver/timing/clock: tick arithmetic, the accuracy of the mapped
 * time against known truth, and survival of resets, suspends and steps.
 *
 * Bounds (errors are measured online: each sample is mapped right after it
 * is fed, as the report pump will do, from 2 s on):
 *   1 ms jitter, +-100 ppm: p99 < 50 us (the target). Derivation: a
 *     250 ms bucket holds ~250 samples; with exponential delays of mean m its
 *     minimum sits Exp(m/250) above the envelope (mean 4 us). The line takes
 *     its slope from the lower half of 8 (at 2 s) to 32 such minima spread
 *     over 2-8 s: slope error ~ 4 us * sqrt(12/N) / T, 2 ppm at 2 s, 0.1 ppm
 *     at 8 s; the mapping extrapolates at most ~0.5 s past the data's middle
 *     of mass, so ~1-4 us, and the intercept touches the lowest minimum
 *     (< 1 us above the floor). Measured worst p99 over the 24 runs below:
 *     8 us, so the target holds with a 6x margin.
 *   2 ms jitter, +-100 ppm: p99 < 100 us. With a mean delay of twice the
 *     sample period the link is a queue (a report cannot overtake the one
 *     before), so a sample reaches the floor only if those before it were
 *     fast too: bucket minima sit tens of us up and the early slope is worse.
 *     Measured worst p99: 56 us; the bound leaves ~2x.
 *   The delay floor (100 us here, as in the synthesiser) is configured, not
 *     learnt: it is unobservable from one-way timestamps (clock.h).
 */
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
#include "timing/clock.h"
#include "timing_synth.h"

#define IMU_PERIOD_TICKS 47983.5

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

typedef struct err_stats {
    int64_t p50, p99, max;
    size_t n;
} err_stats;

static err_stats stats_of(int64_t *abs_err, size_t n)
{
    err_stats s = {0, 0, 0, n};
    if (!n) return s;
    qsort(abs_err, n, sizeof *abs_err, cmp_i64);
    s.p50 = abs_err[n / 2];
    s.p99 = abs_err[(n * 99) / 100];
    s.max = abs_err[n - 1];
    return s;
}

/* Feeds a stream through a clock; errors of samples taken after warmup_ns
 * (from the first sample) go into the stats. Also checks monotonicity. */
static err_stats run_stream(clock_method m, const tsynth_sample *s, size_t n, int64_t warmup_ns)
{
    clock_config cfg = {.method = m};
    clock_est c;
    clock_init(&c, &cfg);
    int64_t *e = malloc(n * sizeof *e);
    assert_non_null(e);
    size_t k = 0;
    int64_t prev = INT64_MIN;
    for (size_t i = 0; i < n; i++) {
        if (s[i].arrival_ns < 0) continue;
        int64_t out = clock_update(&c, s[i].ticks, s[i].arrival_ns, NULL);
        assert_true(out >= prev);
        assert_true(out <= s[i].arrival_ns - c.cfg.min_delay_ns);
        prev = out;
        int64_t h;
        assert_int_equal(clock_to_host_ns(&c, s[i].ticks, &h), 0);
        if (s[i].event_ns - s[0].event_ns < warmup_ns) continue;
        int64_t d = h - s[i].event_ns;
        e[k++] = d < 0 ? -d : d;
    }
    err_stats st = stats_of(e, k);
    free(e);
    return st;
}

static tsynth_sample *make_stream(uint64_t seed, double jitter_ns, double skew_ppm, double drop,
                                  size_t n, uint64_t tick0, int64_t offset_ns)
{
    tsynth_sample *s = malloc(n * sizeof *s);
    assert_non_null(s);
    tsynth_link l = {.seed = seed,
                     .offset_ns = offset_ns,
                     .skew_ppm = skew_ppm,
                     .delay_floor_ns = 100000,
                     .jitter_mean_ns = jitter_ns,
                     .drop_p = drop,
                     .burst_p = 0.01,
                     .burst_max = 4};
    tsynth_imu(&l, tick0, IMU_PERIOD_TICKS, n, s);
    return s;
}

static void test_tick_arithmetic(void **state)
{
    (void)state;
    assert_int_equal(clock_ticks_to_ns(0), 0);
    assert_int_equal(clock_ticks_to_ns(48000000), 1000000000);
    assert_int_equal(clock_ticks_to_ns(6), 125);
    assert_int_equal(clock_ticks_to_ns(1), 21); /* 20.83 rounds up */
    /* Past the naive overflow (ticks * 1e9 > 2^63 after 192 s) and for years. */
    uint64_t day = 48000000ull * 86400ull;
    assert_int_equal(clock_ticks_to_ns(day), 86400LL * 1000000000LL);
    assert_int_equal(clock_ticks_to_ns(365 * day), 365LL * 86400LL * 1000000000LL);
    assert_int_equal(clock_ns_to_ticks(86400LL * 1000000000LL), day);
    for (uint64_t t = 0; t < 100000; t += 7) {
        assert_int_equal(clock_ns_to_ticks(clock_ticks_to_ns(t)), t);
        assert_int_equal(clock_dticks_to_ns(-(int64_t)t), -clock_ticks_to_ns(t));
    }
    assert_int_equal(clock_dns_to_ticks(-1000000000LL), -48000000LL);
}

static void test_not_ready(void **state)
{
    (void)state;
    clock_est c;
    clock_init(&c, NULL);
    int64_t h = 1;
    uint64_t t = 1;
    assert_int_equal(clock_to_host_ns(&c, 123, &h), -1);
    assert_int_equal(h, 0);
    assert_int_equal(clock_host_to_ticks(&c, 123, &t), -1);
    clock_status st;
    clock_get_status(&c, &st);
    assert_int_equal(st.ready, 0);
    assert_true(st.skew_ppm == 0.0);
    assert_string_equal(clock_method_name(CLOCK_METHOD_DEFAULT), "default");
    assert_int_equal(c.cfg.method, CLOCK_METHOD_ENVELOPE_FIT);
}

/* The target for the default method, both skew signs, a CLOCK_MONOTONIC-like
 * offset and an epoch-like one (1.7e18 ns: overflow check), several seeds. */
static void test_default_meets_target_1ms(void **state)
{
    (void)state;
    const size_t n = 15000;
    const double skews[] = {100.0, -100.0, 0.0, 37.5};
    const int64_t offsets[] = {123456789012LL, 1700000000000000000LL};
    int64_t worst = 0;
    for (int si = 0; si < 4; si++) {
        for (int oi = 0; oi < 2; oi++) {
            for (uint64_t seed = 1; seed <= 3; seed++) {
                tsynth_sample *s =
                    make_stream(seed, 1e6, skews[si], 0.01, n, 4000000000ull, offsets[oi]);
                err_stats e = run_stream(CLOCK_METHOD_DEFAULT, s, n, 2000000000LL);
                if (e.p99 >= 50000)
                    print_message("skew %g offset %lld seed %llu: p50 %lld p99 %lld max %lld ns\n",
                                  skews[si], (long long)offsets[oi], (unsigned long long)seed,
                                  (long long)e.p50, (long long)e.p99, (long long)e.max);
                assert_true(e.n > 10000);
                assert_true(e.p99 < 50000);
                if (e.p99 > worst) worst = e.p99;
                free(s);
            }
        }
    }
    print_message("1 ms jitter, |skew| <= 100 ppm: worst p99 %lld ns (bound 50 us)\n", (long long)worst);
}

static void test_bound_2ms_jitter(void **state)
{
    (void)state;
    const size_t n = 15000;
    int64_t worst = 0;
    for (uint64_t seed = 1; seed <= 3; seed++) {
        for (int sign = -1; sign <= 1; sign += 2) {
            tsynth_sample *s = make_stream(seed, 2e6, 100.0 * sign, 0.01, n, 1000, 5000000000LL);
            err_stats e = run_stream(CLOCK_METHOD_DEFAULT, s, n, 2000000000LL);
            assert_true(e.p99 < 100000);
            if (e.p99 > worst) worst = e.p99;
            free(s);
        }
    }
    print_message("2 ms jitter, |skew| = 100 ppm: worst p99 %lld ns (bound 100 us)\n", (long long)worst);
}

/* Every method runs on a hostile stream without producing garbage; the
 * envelope methods beat the last-sample baseline. */
static void test_all_methods_sane(void **state)
{
    (void)state;
    const size_t n = 10000;
    tsynth_sample *s = make_stream(9, 1e6, 100.0, 0.10, n, 4294000000ull, 1000000000LL);
    err_stats last = run_stream(CLOCK_METHOD_LAST, s, n, 2000000000LL);
    for (int m = CLOCK_METHOD_LAST; m < CLOCK_METHOD_COUNT; m++) {
        err_stats e = run_stream((clock_method)m, s, n, 2000000000LL);
        /* LAST is off by a whole delay (mean 1 ms, in-order tail a few ms);
         * WINDOW_MIN by up to 100 ppm x 1 s; the fits by microseconds. */
        assert_true(e.max < 20000000);
        if (m == CLOCK_METHOD_WINDOW_MIN) assert_true(e.p99 < 100000);
        if (m == CLOCK_METHOD_ENVELOPE_FIT || m == CLOCK_METHOD_KALMAN) {
            assert_true(e.p99 < 50000);
            assert_true(e.p99 < last.p99 / 10);
        }
    }
    free(s);
}

static void test_skew_estimate(void **state)
{
    (void)state;
    const size_t n = 15000;
    tsynth_sample *s = make_stream(4, 5e5, -73.0, 0.0, n, 1000000, 0);
    clock_est c;
    clock_init(&c, NULL);
    for (size_t i = 0; i < n; i++)
        if (s[i].arrival_ns >= 0) clock_update(&c, s[i].ticks, s[i].arrival_ns, NULL);
    clock_status st;
    clock_get_status(&c, &st);
    assert_true(st.skew_ppm > -73.0 - 2.0 && st.skew_ppm < -73.0 + 2.0);
    /* Inverse within a tick at the newest sample and 1 s past it. */
    for (int k = 0; k < 2; k++) {
        uint64_t t = s[n - 1].ticks + (uint64_t)k * 48000000u, back;
        int64_t h;
        clock_to_host_ns(&c, t, &h);
        clock_host_to_ticks(&c, h, &back);
        assert_true(back + 1 >= t && back <= t + 1);
    }
    free(s);
}

/* Feeds stream b after stream a (b's ticks/arrivals as given); checks the
 * output never goes back and b's later samples are accurate again. */
static void run_two(const tsynth_sample *a, size_t na, const tsynth_sample *b, size_t nb,
                    uint32_t expect_event, clock_est *c)
{
    clock_init(c, NULL);
    int64_t prev = INT64_MIN;
    uint32_t seen = 0;
    for (size_t i = 0; i < na + nb; i++) {
        const tsynth_sample *s = i < na ? &a[i] : &b[i - na];
        if (s->arrival_ns < 0) continue;
        uint32_t ev;
        int64_t out = clock_update(c, s->ticks, s->arrival_ns, &ev);
        assert_true(out >= prev);
        prev = out;
        if (i >= na) seen |= ev;
        if (i >= na + 3000) {
            int64_t h;
            clock_to_host_ns(c, s->ticks, &h);
            int64_t d = h - s->event_ns;
            assert_true(d < 200000 && d > -200000);
        }
    }
    assert_true(seen & expect_event);
    assert_true(seen & CLOCK_EVENT_ANCHOR);
}

static void test_device_reset(void **state)
{
    (void)state;
    const size_t n = 6000;
    /* Before: ticks near 2^33. After: the device restarted at tick 1000,
     * 80 ms later on the host (new offset). */
    tsynth_sample *a = make_stream(5, 5e5, 60.0, 0.01, n, 8000000000ull, 1000000000LL);
    int64_t t_reset = a[n - 1].event_ns + 80000000LL;
    tsynth_sample *b = make_stream(6, 5e5, 60.0, 0.01, n, 1000, t_reset);
    clock_est c;
    run_two(a, n, b, n, CLOCK_EVENT_RESET, &c);
    assert_int_equal(c.resets, 1);
    assert_int_equal(c.epoch, 2);
    free(a);
    free(b);
}

static void test_reset_read_as_forward_jump(void **state)
{
    (void)state;
    /* A modular unwrap turns a reset into a jump forward of up to 89 s:
     * ticks far ahead of the host's elapsed time. */
    const size_t n = 6000;
    tsynth_sample *a = make_stream(7, 5e5, -40.0, 0.0, n, 100000, 2000000000LL);
    uint64_t t1 = a[n - 1].ticks + 48000000ull * 37; /* +37 s of ticks */
    int64_t off = a[n - 1].event_ns + 2000000LL - clock_ticks_to_ns(t1);
    tsynth_sample *b = make_stream(8, 5e5, -40.0, 0.0, n, t1, off);
    clock_est c;
    run_two(a, n, b, n, CLOCK_EVENT_STEP, &c);
    assert_int_equal(c.steps, 1);
    free(a);
    free(b);
}

static void test_host_suspend(void **state)
{
    (void)state;
    const size_t n = 6000;
    /* The host sleeps 5 s: no reports, then the device's ticks and the
     * host's arrivals resume with a new relation (CLOCK_MONOTONIC did not
     * count the suspend: ticks advanced 5 s more than the host clock). */
    tsynth_sample *a = make_stream(10, 1e6, 100.0, 0.01, n, 3000000000ull, 1000000000LL);
    uint64_t t1 = a[n - 1].ticks + 48000000ull * 5;
    int64_t off_susp = a[n - 1].event_ns + 600000000LL - clock_ticks_to_ns(t1);
    tsynth_sample *b = make_stream(11, 1e6, 100.0, 0.01, n, t1, off_susp);
    clock_est c;
    run_two(a, n, b, n, CLOCK_EVENT_SUSPEND, &c);
    assert_int_equal(c.suspends, 1);
    free(a);
    free(b);
}

/* The synthesiser's own capture (its delay model, bursts, gaps and the tick
 * wrap at ~5 s), read from its truth CSV as the report pump would see it. */
static void test_synth_capture(void **state)
{
    (void)state;
    char dir[] = "/tmp/test_timing_clock.XXXXXX";
    assert_non_null(mkdtemp(dir));
    char out[256], truth[300], err[256];
    snprintf(out, sizeof out, "%s/c.pcap", dir);
    snprintf(truth, sizeof truth, "%s.truth.csv", out);
    synth_options o = {.seed = 3, .seconds = 12, .out_path = out};
    synth_summary sum;
    assert_int_equal(synth_write_capture(&o, &sum, err, sizeof err), 0);
    tsynth_truth t;
    assert_int_equal(tsynth_read_truth(truth, &t), 0);
    assert_true(t.n_imu > 10000);
    assert_true(t.imu[t.n_imu - 1].ticks > (1ull << 32)); /* crossed the wrap */
    err_stats e = run_stream(CLOCK_METHOD_DEFAULT, t.imu, t.n_imu, 2000000000LL);
    print_message("synth capture: p50 %lld p99 %lld max %lld ns over %zu samples\n",
                  (long long)e.p50, (long long)e.p99, (long long)e.max, e.n);
    assert_true(e.p99 < 50000);
    tsynth_truth_free(&t);
    unlink(truth);
    unlink(out);
    char side[300];
    snprintf(side, sizeof side, "%s.usbdevs", out);
    unlink(side);
    rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tick_arithmetic),
        cmocka_unit_test(test_not_ready),
        cmocka_unit_test(test_default_meets_target_1ms),
        cmocka_unit_test(test_bound_2ms_jitter),
        cmocka_unit_test(test_all_methods_sane),
        cmocka_unit_test(test_skew_estimate),
        cmocka_unit_test(test_device_reset),
        cmocka_unit_test(test_reset_read_as_forward_jump),
        cmocka_unit_test(test_host_suspend),
        cmocka_unit_test(test_synth_capture),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
