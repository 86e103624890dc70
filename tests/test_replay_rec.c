/*
 * The .rec reader's limits, end to end through the public API: lines with
 * non-finite numbers or times, times that go back, a file cut mid-line, a
 * line longer than any real one, a capture gap under real-time pacing, and
 * a config value outside its physical range. Each is counted or refused
 * with a message that says where.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>
#include <zlib.h>

#include "hmd/hmd.h"
#include "synth_config.h"

typedef struct rec_file {
    char dir[64], path[96];
    FILE *f;
} rec_file;

/* A .rec with the synthesised headset's CONFIG on line 1 (config_from ->
 * config_to replaced in it when given). */
static void rec_begin(rec_file *r, const char *config_from, const char *config_to)
{
    strcpy(r->dir, "/tmp/hmd-rec-XXXXXX");
    assert_non_null(mkdtemp(r->dir));
    snprintf(r->path, sizeof r->path, "%s/t.rec", r->dir);
    r->f = fopen(r->path, "w");
    assert_non_null(r->f);
    char *json = synth_config_json(1);
    assert_non_null(json);
    for (char *c = json; *c; c++)
        if (*c == '\n' || *c == '\r')
            *c = ' ';
    char *at = config_from ? strstr(json, config_from) : NULL;
    if (config_from && !at)
        fail_msg("test bug: '%s' is not in the config", config_from);
    if (at) {
        fprintf(r->f, "0.100 HMD CONFIG %.*s%s%s\n", (int)(at - json), json, config_to,
                at + strlen(config_from));
    } else {
        fprintf(r->f, "0.100 HMD CONFIG %s\n", json);
    }
    free(json);
}

/* One good IMU line for sample k. */
static void rec_imu(rec_file *r, double t_s, int k)
{
    fprintf(r->f, "%.6f HMD i 3 %u 0 -8192 0 1 2 3 0 0 0 %d\n", t_s, 1000000u + 48000u * (unsigned)k,
            (k + 1) & 255);
}

static void rec_end(rec_file *r)
{
    assert_int_equal(fclose(r->f), 0);
    r->f = NULL;
}

static void rec_remove(rec_file *r)
{
    unlink(r->path);
    rmdir(r->dir);
}

typedef struct replay {
    hmd_context *ctx;
    hmd_device *dev;
    uint64_t samples;
    hmd_result end;
    hmd_device_stats st;
} replay;

static hmd_result replay_open(replay *p, const char *path, hmd_pacing pacing)
{
    memset(p, 0, sizeof *p);
    assert_int_equal(hmd_context_create(NULL, &p->ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path, .pacing = pacing};
    return hmd_device_open(p->ctx, &oi, &p->dev);
}

/* Reads to the end (timeout_ms per read), then the stats. */
static void replay_drain(replay *p, int timeout_ms)
{
    hmd_imu_sample s[64];
    for (;;) {
        uint32_t n = 0;
        p->end = hmd_device_read_samples(p->dev, timeout_ms, 64, &n, s);
        p->samples += n;
        if (p->end != HMD_SUCCESS)
            break;
    }
    p->st.size = sizeof p->st;
    assert_int_equal(hmd_device_get_stats(p->dev, &p->st), HMD_SUCCESS);
}

static void replay_close(replay *p)
{
    if (p->dev)
        assert_int_equal(hmd_device_close(p->dev), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(p->ctx), HMD_SUCCESS);
}

static void assert_msg(const replay *p, const char *a, const char *b)
{
    const char *msg = hmd_context_last_error(p->ctx);
    if (!strstr(msg, a) || (b && !strstr(msg, b)))
        fail_msg("message \"%s\" lacks \"%s\" / \"%s\"", msg, a, b ? b : "");
}

/* Every 'i' line's numbers nan, inf or 1e400: no sample at all, every line
 * counted, the message names the line, the field and its text. */
static void test_non_finite_fields(void **state)
{
    (void)state;
    static const char *const bad[] = {"nan", "inf", "1e400", "-inf"};
    rec_file r;
    rec_begin(&r, NULL, NULL);
    for (int k = 0; k < 40; k++)
        fprintf(r.f, "%.6f HMD i 3 %u 0 %s 0 1 2 3 0 0 0 %d\n", 0.2 + k * 0.001,
                1000000u + 48000u * (unsigned)k, bad[k % 4], k + 1);
    rec_end(&r);
    replay p;
    assert_int_equal(replay_open(&p, r.path, HMD_PACING_FAST), HMD_SUCCESS);
    replay_drain(&p, 0);
    assert_int_equal(p.end, HMD_END_OF_STREAM);
    assert_int_equal(p.samples, 0);
    assert_int_equal(p.st.bad_reports, 40);
    assert_msg(&p, "line 41: 'i' field 4 of 12 ('-inf') is not a finite number", NULL);
    replay_close(&p);
    rec_remove(&r);
}

/* Lines whose time is nan or inf, or goes back: skipped, counted, located;
 * the good lines around them all come out. */
static void test_bad_and_backward_times(void **state)
{
    (void)state;
    rec_file r;
    rec_begin(&r, NULL, NULL);
    for (int k = 0; k < 5; k++)
        rec_imu(&r, 0.2 + k * 0.001, k);
    fprintf(r.f, "nan HMD i 3 1240000 0 -8192 0 1 2 3 0 0 0 6\n");  /* line 7 */
    fprintf(r.f, "inf HMD i 3 1240000 0 -8192 0 1 2 3 0 0 0 6\n");  /* line 8 */
    fprintf(r.f, "0.150 HMD i 3 1240000 0 -8192 0 1 2 3 0 0 0 6\n"); /* line 9: back */
    for (int k = 5; k < 10; k++)
        rec_imu(&r, 0.2 + k * 0.001, k);
    rec_end(&r);
    replay p;
    assert_int_equal(replay_open(&p, r.path, HMD_PACING_FAST), HMD_SUCCESS);
    hmd_imu_sample s[64];
    uint32_t n = 0;
    /* The first bad lines' messages, one read at a time. */
    assert_int_equal(hmd_device_read_samples(p.dev, 0, 64, &n, s), HMD_SUCCESS);
    replay_drain(&p, 0);
    p.samples += n;
    assert_int_equal(p.end, HMD_END_OF_STREAM);
    assert_int_equal(p.samples, 10);
    assert_int_equal(p.st.bad_reports, 3);
    assert_msg(&p, "line 9: time 0.150000 s goes back from 0.204000 s (line 6)", NULL);
    replay_close(&p);
    rec_remove(&r);

    /* The nan one alone, to see its message. */
    rec_begin(&r, NULL, NULL);
    rec_imu(&r, 0.2, 0);
    fprintf(r.f, "nan HMD i 3 1240000 0 -8192 0 1 2 3 0 0 0 6\n");
    rec_end(&r);
    assert_int_equal(replay_open(&p, r.path, HMD_PACING_FAST), HMD_SUCCESS);
    replay_drain(&p, 0);
    assert_int_equal(p.st.bad_reports, 1);
    assert_msg(&p, "line 3: time 'nan' is not a finite number of seconds", NULL);
    replay_close(&p);
    rec_remove(&r);
}

/* Cut mid-line: the samples before it come out, then HMD_ERROR_TRUNCATED. */
static void test_truncated_rec(void **state)
{
    (void)state;
    rec_file r;
    rec_begin(&r, NULL, NULL);
    for (int k = 0; k < 20; k++)
        rec_imu(&r, 0.2 + k * 0.001, k);
    fprintf(r.f, "0.221000 HMD i 3 1960000 0 -81"); /* line 22, no end of line */
    rec_end(&r);
    replay p;
    assert_int_equal(replay_open(&p, r.path, HMD_PACING_FAST), HMD_SUCCESS);
    replay_drain(&p, 0);
    assert_int_equal(p.end, HMD_ERROR_TRUNCATED);
    assert_int_equal(p.samples, 20);
    assert_msg(&p, "t.rec: line 22 is truncated", NULL);
    replay_close(&p);
    rec_remove(&r);
}

/* A 4 MB line: refused at the cap with its line number, not read whole. */
static void test_line_too_long(void **state)
{
    (void)state;
    rec_file r;
    rec_begin(&r, NULL, NULL);
    for (int k = 0; k < 5; k++)
        rec_imu(&r, 0.2 + k * 0.001, k);
    fprintf(r.f, "0.300 HMD i 3 ");
    for (int k = 0; k < 4 << 20; k += 8)
        fputs("1234567 ", r.f);
    fputc('\n', r.f);
    rec_imu(&r, 0.4, 6);
    rec_end(&r);
    replay p;
    assert_int_equal(replay_open(&p, r.path, HMD_PACING_FAST), HMD_SUCCESS);
    replay_drain(&p, 0);
    assert_int_equal(p.end, HMD_ERROR_RECORD_TOO_LONG);
    assert_int_equal(p.samples, 5);
    assert_msg(&p, "line 7 is longer than", "bytes");
    replay_close(&p);

    /* Before the headset's CONFIG, the open itself stops there. */
    r.f = fopen(r.path, "w");
    assert_non_null(r.f);
    fprintf(r.f, "0.050 X ");
    for (int k = 0; k < 1 << 20; k += 8)
        fputs("1234567 ", r.f);
    fputc('\n', r.f);
    rec_end(&r);
    assert_int_equal(replay_open(&p, r.path, HMD_PACING_FAST), HMD_ERROR_RECORD_TOO_LONG);
    assert_msg(&p, "line 1 is longer than", NULL);
    assert_null(p.dev);
    replay_close(&p);
    rec_remove(&r);
}

/* A 1 MB gzip whose second line inflates to 256 MB: refused at the cap, and
 * the peak memory of the process grows by far less than the line. */
static void test_inflated_line_bounded(void **state)
{
    (void)state;
    rec_file r;
    rec_begin(&r, NULL, NULL);
    rec_end(&r);
    char gzpath[128];
    snprintf(gzpath, sizeof gzpath, "%s.gz", r.path);
    FILE *plain = fopen(r.path, "r");
    assert_non_null(plain);
    gzFile gz = gzopen(gzpath, "wb9");
    assert_non_null(gz);
    char buf[1 << 16];
    size_t k;
    while ((k = fread(buf, 1, sizeof buf, plain)) > 0)
        assert_int_equal(gzwrite(gz, buf, (unsigned)k), (int)k);
    fclose(plain);
    gzputs(gz, "0.300 HMD i 3 ");
    memset(buf, '7', sizeof buf);
    for (int i = 0; i < 4096; i++)
        assert_int_equal(gzwrite(gz, buf, sizeof buf), (int)sizeof buf);
    gzputs(gz, "\n");
    assert_int_equal(gzclose(gz), Z_OK);
    struct rusage before, after;
    getrusage(RUSAGE_SELF, &before);
    replay p;
    assert_int_equal(replay_open(&p, gzpath, HMD_PACING_FAST), HMD_SUCCESS);
    replay_drain(&p, 0);
    assert_int_equal(p.end, HMD_ERROR_RECORD_TOO_LONG);
    assert_msg(&p, "line 2 is longer than", NULL);
    replay_close(&p);
    getrusage(RUSAGE_SELF, &after);
    long grew_kb = after.ru_maxrss - before.ru_maxrss;
    print_message("  256 MB line: peak RSS grew by %ld KB\n", grew_kb);
    assert_true(grew_kb < 32 * 1024);
    unlink(gzpath);
    rec_remove(&r);
}

/* A jump of 1e9 s under real-time pacing: skipped with a note, not slept.
 * Without the bound the read after the jump would time out for ever. */
static void test_realtime_gap_skipped(void **state)
{
    (void)state;
    rec_file r;
    rec_begin(&r, NULL, NULL);
    for (int k = 0; k < 5; k++)
        rec_imu(&r, 0.2 + k * 0.001, k);
    for (int k = 5; k < 10; k++)
        rec_imu(&r, 1e9 + k * 0.001, k);
    rec_end(&r);
    replay p;
    assert_int_equal(replay_open(&p, r.path, HMD_PACING_REALTIME), HMD_SUCCESS);
    replay_drain(&p, 5000);
    assert_int_equal(p.end, HMD_END_OF_STREAM);
    assert_int_equal(p.samples, 10);
    assert_int_equal(p.st.pacing_gaps_skipped, 1);
    assert_msg(&p, "skipped in real-time pacing", "over 10 s");
    replay_close(&p);
    rec_remove(&r);
}

/* A calibration value outside its physical range fails the open. */
static void test_config_out_of_range(void **state)
{
    (void)state;
    rec_file r;
    rec_begin(&r, "\"acc_bias\": [", "\"acc_bias\": [1e308, 0, 0], \"x\": [");
    for (int k = 0; k < 5; k++)
        rec_imu(&r, 0.2 + k * 0.001, k);
    rec_end(&r);
    replay p;
    assert_int_equal(replay_open(&p, r.path, HMD_PACING_FAST), HMD_ERROR_CONFIG_INVALID);
    assert_msg(&p, "'acc_bias[0]' is 1e+308, outside", NULL);
    replay_close(&p);
    rec_remove(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_non_finite_fields),
        cmocka_unit_test(test_bad_and_backward_times),
        cmocka_unit_test(test_truncated_rec),
        cmocka_unit_test(test_line_too_long),
        cmocka_unit_test(test_inflated_line_bounded),
        cmocka_unit_test(test_realtime_gap_skipped),
        cmocka_unit_test(test_config_out_of_range),
    };
    return cmocka_run_group_tests_name("rec reader", tests, NULL, NULL);
}
