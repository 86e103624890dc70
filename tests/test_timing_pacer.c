/* Tests of driver/timing/pacer on a fake clock: targets, wake times,
 * display times, the precise wait, clean skips of late frames, honest
 * predictions after a late frame, and the lateness statistics. No test
 * sleeps or measures wall-clock time. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "timing/pacer.h"

#define PERIOD_TICKS 533333ull /* 90 Hz */

/* A fake CLOCK_MONOTONIC: every read advances by step_ns (a spin makes
 * progress); a sleep lands sleep_late_ns after its target. */
typedef struct fake_time {
    int64_t t;
    int64_t step_ns;
    int64_t sleep_late_ns;
    int64_t next_sleep_late_ns; /* >= 0: used once, for the next sleep */
    uint64_t sleeps, reads;
} fake_time;

static int64_t fake_now(void *user)
{
    fake_time *f = user;
    f->reads++;
    int64_t t = f->t;
    f->t += f->step_ns;
    return t;
}

static void fake_sleep(void *user, int64_t until_ns)
{
    fake_time *f = user;
    f->sleeps++;
    int64_t late = f->sleep_late_ns;
    if (f->next_sleep_late_ns >= 0) {
        late = f->next_sleep_late_ns;
        f->next_sleep_late_ns = -1;
    }
    if (until_ns + late > f->t) f->t = until_ns + late;
}

/* A vsync estimator fed 100 exact 90 Hz vsyncs with a clock whose host time
 * is 1 s + ns(ticks). */
static void setup_timing(vsync_est *v, clock_est *c)
{
    clock_init(c, NULL);
    vsync_config vc = {.refresh_hz = 90.0};
    vsync_init(v, &vc);
    for (uint64_t t = 0; t <= 100 * PERIOD_TICKS; t += 48000)
        clock_update(c, t, 1000000000LL + clock_ticks_to_ns(t) + 100000, NULL);
    for (uint64_t i = 0; i < 100; i++) {
        uint64_t t = i * PERIOD_TICKS;
        vsync_update(v, c, t, 1000000000LL + clock_ticks_to_ns(t) + 200000);
    }
}

static void init_pacer(pacer *p, fake_time *ft)
{
    pacer_config cfg = {.now = fake_now, .sleep_until = fake_sleep, .user = ft};
    pacer_init(p, &cfg);
}

static int64_t vsync_host(const vsync_est *v, const clock_est *c, uint64_t id)
{
    int64_t h;
    vsync_predict_host_ns(v, c, id, &h);
    return h;
}

static void test_steady_frames(void **state)
{
    (void)state;
    vsync_est v;
    clock_est c;
    setup_timing(&v, &c);
    fake_time ft = {.t = vsync_host(&v, &c, 99), .step_ns = 1000, .sleep_late_ns = 60000,
                    .next_sleep_late_ns = -1};
    pacer p;
    init_pacer(&p, &ft);
    pacer_report_app(&p, 3000000, 4000000);
    assert_int_equal(pacer_need_ns(&p), 9000000);
    uint64_t prev = 0;
    for (int i = 0; i < 100; i++) {
        pacer_frame f;
        pacer_wait(&p, &v, &c, &f);
        int64_t vs = vsync_host(&v, &c, f.frame_id);
        assert_int_equal(f.vsync_ns, vs);
        assert_int_equal(f.wake_ns, vs - 9000000);
        /* Slept to 200 us before, woke 60 us late into the spin, spun to
         * the wake: late by at most one clock step. */
        assert_true(f.late_ns >= 0 && f.late_ns <= 1000);
        assert_true(f.woke_ns >= f.wake_ns);
        int64_t mid;
        vsync_photon_host_ns(&v, &c, f.frame_id, &mid);
        assert_int_equal(f.display_ns, mid);
        assert_int_equal(f.display_ns - vs, 11111104 + 1000000);
        assert_int_equal(f.phase_known, 1);
        if (i) {
            assert_int_equal(f.frame_id, prev + 1);
            assert_int_equal(f.skipped, 0);
        }
        prev = f.frame_id;
        /* The app works 6 ms, well inside its budget. */
        ft.t += 6000000;
    }
    pacer_stats st;
    pacer_get_stats(&p, &st);
    assert_int_equal(st.frames, 100);
    assert_int_equal(st.wakes, 100);
    assert_int_equal(st.skipped, 0);
    assert_int_equal(st.late_wakes, 0);
    assert_true(st.late_p99_ns <= 1000);
}

static void test_late_wake_skips_cleanly(void **state)
{
    (void)state;
    vsync_est v;
    clock_est c;
    setup_timing(&v, &c);
    fake_time ft = {.t = vsync_host(&v, &c, 99), .step_ns = 1000, .sleep_late_ns = 0,
                    .next_sleep_late_ns = -1};
    pacer p;
    init_pacer(&p, &ft);
    pacer_report_app(&p, 2000000, 2000000);
    pacer_frame f;
    pacer_wait(&p, &v, &c, &f);
    uint64_t first = f.frame_id;
    ft.t += 3000000;
    /* The scheduler oversleeps by 3 ms: past the 1 ms tolerance, so the
     * frame cannot make its vblank and is re-targeted one later. */
    ft.next_sleep_late_ns = 3000000;
    pacer_wait(&p, &v, &c, &f);
    assert_int_equal(f.frame_id, first + 2);
    assert_int_equal(f.skipped, 1);
    assert_int_equal(f.wake_ns, vsync_host(&v, &c, first + 2) - 6000000);
    assert_true(f.late_ns <= 1000);
    /* The display time belongs to the vblank it will make. */
    int64_t mid;
    vsync_photon_host_ns(&v, &c, first + 2, &mid);
    assert_int_equal(f.display_ns, mid);
    pacer_stats st;
    pacer_get_stats(&p, &st);
    assert_int_equal(st.late_wakes, 1);
    assert_int_equal(st.skipped, 1);
    assert_int_equal(st.wakes, 3);
    assert_true(st.late_max_ns >= 3000000 - 200000);
    /* Back on schedule: the next frame is the next vblank. */
    ft.t += 3000000;
    pacer_wait(&p, &v, &c, &f);
    assert_int_equal(f.frame_id, first + 3);
    assert_int_equal(f.skipped, 0);
}

static void test_late_app_keeps_prediction_honest(void **state)
{
    (void)state;
    vsync_est v;
    clock_est c;
    setup_timing(&v, &c);
    fake_time ft = {.t = vsync_host(&v, &c, 99), .step_ns = 1000, .next_sleep_late_ns = -1};
    pacer p;
    init_pacer(&p, &ft);
    pacer_report_app(&p, 2000000, 2000000);
    pacer_frame f;
    pacer_wait(&p, &v, &c, &f);
    uint64_t id = f.frame_id;
    /* The app overran: 25 ms after its wake it asks for the next frame. */
    ft.t = f.wake_ns + 25000000;
    pacer_frame g;
    pacer_plan(&p, &v, &c, ft.t, &g);
    /* The plan never hands out a frame it can no longer make: its wake is
     * at most the tolerance in the past, its vblank after now. */
    assert_true(g.wake_ns + p.cfg.tolerance_ns >= ft.t);
    assert_true(g.vsync_ns > ft.t);
    assert_true(g.frame_id >= id + 3);
    assert_int_equal(g.skipped, g.frame_id - id - 1);
    /* And the heavier frame raises the budget for the next ones. */
    int64_t before = pacer_need_ns(&p);
    pacer_report_app(&p, 15000000, 10000000);
    assert_true(pacer_need_ns(&p) > before);
}

static void test_need_longer_than_period(void **state)
{
    (void)state;
    vsync_est v;
    clock_est c;
    setup_timing(&v, &c);
    fake_time ft = {.t = vsync_host(&v, &c, 99), .step_ns = 500, .next_sleep_late_ns = -1};
    pacer p;
    init_pacer(&p, &ft);
    pacer_report_app(&p, 8000000, 9000000); /* 19 ms with the margin */
    pacer_frame f;
    uint64_t prev = 0;
    for (int i = 0; i < 20; i++) {
        pacer_wait(&p, &v, &c, &f);
        assert_true(f.vsync_ns - f.woke_ns >= 19000000 - p.cfg.tolerance_ns);
        if (i) assert_int_equal(f.frame_id, prev + 1);
        prev = f.frame_id;
        ft.t += 1000000; /* pipelined: the app hands off quickly */
    }
}

static void test_phase_unknown(void **state)
{
    (void)state;
    vsync_est v;
    vsync_init(&v, NULL);
    fake_time ft = {.t = 5000000000LL, .step_ns = 1000, .next_sleep_late_ns = -1};
    pacer p;
    init_pacer(&p, &ft);
    pacer_frame f;
    pacer_wait(&p, &v, NULL, &f);
    assert_int_equal(f.phase_known, 0);
    assert_int_equal(f.vsync_ns, (int64_t)f.frame_id * v.nominal_period_ns);
    assert_true(f.woke_ns >= f.wake_ns);
}

static void test_stats_percentiles(void **state)
{
    (void)state;
    pacer p;
    fake_time ft = {.next_sleep_late_ns = -1};
    /* No spin, so each wake is exactly as late as its sleep; a 40 ms margin
     * and a 1 ms tolerance keep every wake in the future and none re-targeted
     * (on the nominal 90 Hz grid, from t = 1 s). */
    pacer_config cfg = {.now = fake_now, .sleep_until = fake_sleep, .user = &ft, .spin_ns = -1,
                        .margin_ns = 40000000, .tolerance_ns = 1000000};
    pacer_init(&p, &cfg);
    vsync_est v;
    vsync_init(&v, NULL);
    ft.t = 1000000000LL;
    ft.step_ns = 1;
    for (int i = 0; i < 100; i++) {
        ft.sleep_late_ns = i < 98 ? 10000 : 900000; /* 98 x 10 us, 2 x 900 us */
        pacer_frame f;
        pacer_wait(&p, &v, NULL, &f);
        ft.t += 1000000;
    }
    pacer_stats st;
    pacer_get_stats(&p, &st);
    assert_int_equal(st.wakes, 100);
    assert_true(st.late_p50_ns >= 10000 && st.late_p50_ns < 11000);
    assert_true(st.late_p99_ns >= 900000 && st.late_p99_ns < 901000);
    assert_true(st.late_max_ns >= 900000 && st.late_max_ns < 901000);
}

/* The vsync estimator renumbers its frames when it locks on (nominal grid to
 * measured vsyncs) or after a reset: a target id from before must not make
 * the pacer aim at that id again (it once slept minutes in hello_xr). */
static void test_renumbered_frames(void **state)
{
    (void)state;
    vsync_est v;
    clock_est c;
    setup_timing(&v, &c);
    fake_time ft = {.step_ns = 1000, .next_sleep_late_ns = -1};
    ft.t = vsync_host(&v, &c, 99) + 1000000;
    pacer p;
    init_pacer(&p, &ft);
    pacer_frame f;
    pacer_wait(&p, &v, &c, &f);
    uint64_t first = f.frame_id;
    /* Pretend the ids moved on by a million (old numbering). */
    p.last_target = first + 1000000;
    pacer_wait(&p, &v, &c, &f);
    assert_int_equal(f.frame_id, first + 1);
    assert_int_equal(f.skipped, 0);
    assert_true(f.wake_ns - ft.t < 12000000); /* within a period, not minutes */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_renumbered_frames),
        cmocka_unit_test(test_steady_frames),
        cmocka_unit_test(test_late_wake_skips_cleanly),
        cmocka_unit_test(test_late_app_keeps_prediction_honest),
        cmocka_unit_test(test_need_longer_than_period),
        cmocka_unit_test(test_phase_unknown),
        cmocka_unit_test(test_stats_percentiles),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
