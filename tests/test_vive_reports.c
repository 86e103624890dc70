/* Tests of the vive input-report decoders on hand-built byte arrays:
 * IMU ring de-duplication, seq wrap/gap/backwards, tick unwrap, light
 * capture, mainboard status, ranges, EDID refresh. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "vive/vive_config.h"
#include "vive/vive_reports.h"

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

/* A sample's fields derived from its seq, so a test can check that the
 * right bytes went with the right seq. */
static void put_slot(uint8_t *buf, int slot, uint8_t seq)
{
    uint8_t *p = buf + 1 + 17 * slot;
    for (int i = 0; i < 3; i++) {
        put16(p + 2 * i, (uint16_t)(int16_t)(seq * 10 + i - 1000));
        put16(p + 6 + 2 * i, (uint16_t)(int16_t)(-(seq * 10 + i)));
    }
    put32(p + 12, 48000u * seq + 7u);
    p[16] = seq;
}

static void imu_report(uint8_t buf[52], uint8_t s0, uint8_t s1, uint8_t s2)
{
    memset(buf, 0, 52);
    buf[0] = 0x20;
    put_slot(buf, 0, s0);
    put_slot(buf, 1, s1);
    put_slot(buf, 2, s2);
}

/* One 0x20 report with these three slot seqs through the decoder, which must
 * take it; returns how many new samples came out. */
static int decode_slots(vive_imu_state *st, uint8_t s0, uint8_t s1, uint8_t s2,
                        vive_raw_sample out[3])
{
    uint8_t b[52];
    int n = -1;
    imu_report(b, s0, s1, s2);
    assert_int_equal(vive_decode_imu(st, b, 52, out, &n), HMD_SUCCESS);
    return n;
}

static void check_sample(const vive_raw_sample *s, uint8_t seq)
{
    assert_int_equal(s->seq, seq);
    for (int i = 0; i < 3; i++) {
        assert_int_equal(s->acc[i], (int16_t)(seq * 10 + i - 1000));
        assert_int_equal(s->gyro[i], (int16_t)(-(seq * 10 + i)));
    }
    assert_int_equal(s->ticks, 48000u * seq + 7u);
}

static void test_imu_fields_little_endian(void **state)
{
    (void)state;
    uint8_t b[52] = {0x20};
    /* slot 0: acc = 0x1234, -2, 0x7fff; gyro = -32768, 1, -1; ticks 0xdeadbeef; seq 9 */
    uint8_t s[17] = {0x34, 0x12, 0xfe, 0xff, 0xff, 0x7f, 0x00, 0x80, 0x01, 0x00, 0xff, 0xff,
                     0xef, 0xbe, 0xad, 0xde, 9};
    memcpy(b + 1, s, 17);
    put_slot(b, 1, 7);
    put_slot(b, 2, 8);
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    int n = -1;
    assert_int_equal(vive_decode_imu(&st, b, 52, out, &n), HMD_SUCCESS);
    assert_int_equal(n, 3);
    check_sample(&out[0], 7);
    check_sample(&out[1], 8);
    assert_int_equal(out[2].seq, 9);
    assert_int_equal(out[2].acc[0], 0x1234);
    assert_int_equal(out[2].acc[1], -2);
    assert_int_equal(out[2].acc[2], 32767);
    assert_int_equal(out[2].gyro[0], -32768);
    assert_int_equal(out[2].gyro[1], 1);
    assert_int_equal(out[2].gyro[2], -1);
    assert_int_equal(out[2].ticks, 0xdeadbeefu);
}

static void test_imu_first_report_ordered(void **state)
{
    (void)state;
    uint8_t b[52];
    imu_report(b, 5, 3, 4);
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    int n = 0;
    assert_int_equal(vive_decode_imu(&st, b, 52, out, &n), HMD_SUCCESS);
    assert_int_equal(n, 3);
    check_sample(&out[0], 3);
    check_sample(&out[1], 4);
    check_sample(&out[2], 5);
    assert_int_equal(st.last_seq, 5);
    assert_int_equal(st.duplicates, 0);
    assert_int_equal(st.lost, 0);
}

/* A continuous stream whose ring rotates through every slot order: each
 * sample must come out exactly once, in seq order, across the 255 -> 0 wrap. */
static void test_imu_ring_every_slot_order(void **state)
{
    (void)state;
    static const int perm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (int pi = 0; pi < 6; pi++) {
        vive_imu_state st = {0};
        int expect = 200; /* the first report delivers seqs 200..202 */
        for (int k = 0; k < 120; k++) {
            uint8_t seqs[3] = {(uint8_t)(202 + k - 2), (uint8_t)(202 + k - 1), (uint8_t)(202 + k)};
            /* Slot order changes with every report: perm rotated by k. */
            const int *pm = perm[(pi + k) % 6];
            uint8_t b[52];
            imu_report(b, seqs[pm[0]], seqs[pm[1]], seqs[pm[2]]);
            vive_raw_sample out[3];
            int n = 0;
            assert_int_equal(vive_decode_imu(&st, b, 52, out, &n), HMD_SUCCESS);
            assert_int_equal(n, k == 0 ? 3 : 1);
            for (int i = 0; i < n; i++)
                check_sample(&out[i], (uint8_t)expect++);
        }
        assert_int_equal(st.duplicates, 2 * 119);
        assert_int_equal(st.lost, 0);
        assert_int_equal(st.gaps, 0);
        assert_int_equal(st.stale, 0);
        assert_int_equal(st.last_seq, (uint8_t)(202 + 119));
    }
}

static void test_imu_seq_wrap(void **state)
{
    (void)state;
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    int n = 0;
    n = decode_slots(&st, 0, 254, 255, out);
    assert_int_equal(n, 3);
    assert_int_equal(out[0].seq, 254);
    assert_int_equal(out[1].seq, 255);
    assert_int_equal(out[2].seq, 0);
    n = decode_slots(&st, 1, 255, 0, out);
    assert_int_equal(n, 1);
    check_sample(&out[0], 1);
    assert_int_equal(st.duplicates, 2);
    assert_int_equal(st.lost, 0);
}

static void test_imu_seq_gap(void **state)
{
    (void)state;
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    int n = 0;
    n = decode_slots(&st, 8, 9, 10, out);
    /* One report missed is no loss: the ring carries its samples again. */
    n = decode_slots(&st, 12, 10, 11, out);
    assert_int_equal(n, 2);
    assert_int_equal(out[0].seq, 11);
    assert_int_equal(out[1].seq, 12);
    assert_int_equal(st.lost, 0);
    /* Now 13..16 never arrive: 17, 18, 19 are all new, 4 lost in one gap. */
    n = decode_slots(&st, 19, 17, 18, out);
    assert_int_equal(n, 3);
    check_sample(&out[0], 17);
    check_sample(&out[1], 18);
    check_sample(&out[2], 19);
    assert_int_equal(st.lost, 4);
    assert_int_equal(st.gaps, 1);
    assert_int_equal(st.duplicates, 1);
    /* A gap inside one ring (a slot older than the others skipped) counts too. */
    n = decode_slots(&st, 20, 22, 23, out);
    assert_int_equal(n, 3);
    assert_int_equal(st.lost, 5);
    assert_int_equal(st.gaps, 2);
}

static void test_imu_seq_backwards(void **state)
{
    (void)state;
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    int n = 0;
    n = decode_slots(&st, 98, 99, 100, out);
    /* Newest one behind: within what the ring explains: duplicates. */
    n = decode_slots(&st, 97, 98, 99, out);
    assert_int_equal(n, 0);
    assert_int_equal(st.duplicates, 3);
    assert_int_equal(st.stale, 0);
    /* Newest 10 behind: the stream went backwards: stale, not duplicates. */
    n = decode_slots(&st, 88, 89, 90, out);
    assert_int_equal(n, 0);
    assert_int_equal(st.stale, 3);
    assert_int_equal(st.duplicates, 3);
    assert_int_equal(st.last_seq, 100);
    /* The stream resumes where it was: nothing lost, nothing stale. */
    n = decode_slots(&st, 101, 99, 100, out);
    assert_int_equal(n, 1);
    assert_int_equal(out[0].seq, 101);
    assert_int_equal(st.lost, 0);
    assert_int_equal(st.stale_run, 0);
}

/* The line between duplicate and stale: a newest seq 3 behind is still a
 * repeat, 4 behind is the stream going backwards. */
static void test_imu_stale_boundary(void **state)
{
    (void)state;
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    int n = 0;
    /* A first report and the one that confirms it (their ticks are near;
     * this file's ticks jump where seq wraps, so 255 cannot confirm 2). */
    n = decode_slots(&st, 1, 255, 0, out);
    n = decode_slots(&st, 2, 0, 1, out);
    assert_int_equal(st.confirmed, 1);
    assert_int_equal(st.duplicates, 2);
    n = decode_slots(&st, 255, 254, 253, out); /* newest 3 behind seq 2, across the wrap */
    assert_int_equal(n, 0);
    assert_int_equal(st.duplicates, 5);
    assert_int_equal(st.stale, 0);
    n = decode_slots(&st, 254, 253, 252, out); /* 4 behind */
    assert_int_equal(n, 0);
    assert_int_equal(st.duplicates, 5);
    assert_int_equal(st.stale, 3);
    assert_int_equal(st.last_seq, 2);
    /* About 100 behind: stale (the int8 difference is -98). */
    n = decode_slots(&st, 160, 159, 158, out);
    assert_int_equal(n, 0);
    assert_int_equal(st.stale, 6);
}

/* A device reset: seq restarts far behind. Two reports are dropped as stale,
 * the third resynchronises instead of waiting ~90 ms for the old seq. */
static void test_imu_reset_resync(void **state)
{
    (void)state;
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    int n = 0;
    n = decode_slots(&st, 98, 99, 100, out);
    n = decode_slots(&st, 99, 100, 101, out); /* confirms the first */
    n = decode_slots(&st, 0, 1, 2, out);
    assert_int_equal(n, 0);
    n = decode_slots(&st, 1, 2, 3, out);
    assert_int_equal(n, 0);
    assert_int_equal(st.stale, 6);
    n = decode_slots(&st, 2, 3, 4, out);
    assert_int_equal(n, 3);
    assert_int_equal(out[0].seq, 2);
    assert_int_equal(out[2].seq, 4);
    assert_int_equal(st.stale, 6);
    assert_int_equal(st.last_seq, 4);
    assert_int_equal(st.stale_first, 0); /* a restart mid-stream is not a candidate */
    n = decode_slots(&st, 3, 4, 5, out);
    assert_int_equal(n, 1);
    assert_int_equal(out[0].seq, 5);
}

/* One report with these slot seqs and ticks (newest in slot 2, each sample
 * 1 ms = 48000 ticks before the next). */
static int decode_at(vive_imu_state *st, uint8_t seq, uint32_t ticks, vive_raw_sample out[3])
{
    uint8_t b[52];
    int n = -1;
    imu_report(b, (uint8_t)(seq - 2), (uint8_t)(seq - 1), seq);
    for (int i = 0; i < 3; i++)
        put32(b + 1 + 17 * i + 12, ticks - 48000u * (uint32_t)(2 - i));
    assert_int_equal(vive_decode_imu(st, b, 52, out, &n), HMD_SUCCESS);
    return n;
}

/* A first report far from the next in ticks (index_lh2_cal's first two:
 * 19.25 s back, seq 104 on) is disowned: counted, and the next is decoded
 * as the first, whole, with nothing lost; the third confirms it. */
static void test_imu_stale_first_report(void **state)
{
    (void)state;
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    assert_int_equal(decode_at(&st, 126, 3592692399u, out), 3);
    assert_int_equal(st.confirmed, 0);
    assert_int_equal(decode_at(&st, 230, 2668901283u, out), 3);
    assert_int_equal(st.stale_first, 1);
    assert_int_equal(st.confirmed, 0);
    assert_int_equal(st.lost, 0);
    assert_int_equal(st.gaps, 0);
    assert_int_equal(out[0].seq, 228);
    assert_int_equal(out[2].ticks, 2668901283u);
    assert_int_equal(decode_at(&st, 231, 2668901283u + 48000u, out), 1);
    assert_int_equal(st.confirmed, 1);
    assert_int_equal(st.stale_first, 1);
    assert_int_equal(st.lost, 0);
    /* Far in seq alone (ticks near) disowns too; once confirmed, never again. */
    vive_imu_state s2 = {0};
    decode_at(&s2, 10, 1000000u, out);
    decode_at(&s2, 80, 1048000u, out);
    assert_int_equal(s2.stale_first, 1);
    decode_at(&s2, 81, 1096000u, out);
    assert_int_equal(s2.confirmed, 1);
    assert_int_equal(decode_at(&s2, 150, 2000000000u, out), 3); /* a gap, not a candidate */
    assert_int_equal(s2.stale_first, 1);
    assert_int_equal(s2.lost, 66);
}

/* The confirm window's edges: 32 seqs and 0.1 s of ticks on. */
static void test_imu_first_report_window(void **state)
{
    (void)state;
    vive_raw_sample out[3];
    vive_imu_state a = {0}, b = {0}, c = {0}, d = {0};
    decode_at(&a, 10, 5000000u, out);
    assert_int_equal(decode_at(&a, 42, 5000000u + 4800000u, out), 3); /* 32 on, 0.1 s: kept */
    assert_int_equal(a.confirmed, 1);
    assert_int_equal(a.stale_first, 0);
    assert_int_equal(a.lost, 29);
    decode_at(&b, 10, 5000000u, out);
    decode_at(&b, 43, 5000000u + 48000u, out); /* 33 on */
    assert_int_equal(b.stale_first, 1);
    decode_at(&c, 10, 5000000u, out);
    decode_at(&c, 11, 5000000u + 4800001u, out); /* 1 tick past 0.1 s */
    assert_int_equal(c.stale_first, 1);
    decode_at(&d, 10, 5000000u, out);
    assert_int_equal(decode_at(&d, 9, 5000000u - 48000u, out), 0); /* a ring repeat trails */
    assert_int_equal(d.confirmed, 1);
    assert_int_equal(d.stale_first, 0);
}

static void test_imu_bad_reports(void **state)
{
    (void)state;
    uint8_t b[53];
    imu_report(b, 1, 2, 3);
    b[52] = 0;
    vive_imu_state st = {0};
    vive_raw_sample out[3];
    int n = 7;
    assert_int_equal(vive_decode_imu(&st, b, 51, out, &n), HMD_ERROR_BAD_REPORT);
    assert_int_equal(n, 0);
    assert_int_equal(vive_decode_imu(&st, b, 53, out, &n), HMD_ERROR_BAD_REPORT);
    assert_int_equal(vive_decode_imu(&st, b, 0, out, &n), HMD_ERROR_BAD_REPORT);
    assert_int_equal(vive_decode_imu(&st, NULL, 52, out, &n), HMD_ERROR_BAD_REPORT);
    assert_int_equal(vive_decode_imu(&st, b, 52, out, NULL), HMD_ERROR_INVALID_ARGUMENT);
    b[0] = 0x21;
    assert_int_equal(vive_decode_imu(&st, b, 52, out, &n), HMD_ERROR_BAD_REPORT);
    assert_int_equal(st.started, 0); /* a refused report leaves the state alone */
    b[0] = 0x20;
    assert_int_equal(vive_decode_imu(&st, b, 52, out, &n), HMD_SUCCESS);
    assert_int_equal(n, 3);
}

static void test_tick_unwrap(void **state)
{
    (void)state;
    vive_tick_unwrap u = {0};
    assert_true(vive_tick_unwrap_push(&u, 0xffff0000u) == 0xffff0000u);
    assert_true(vive_tick_unwrap_push(&u, 0xffffbb80u) == 0xffffbb80u);
    /* Past 2^32: the u32 value drops, the 64-bit count keeps going. */
    assert_true(vive_tick_unwrap_push(&u, 0x00007700u) == 0x100007700ull);
    assert_int_equal(u.wraps, 1);
    assert_true(vive_tick_unwrap_push(&u, 0x0000c280u) == 0x10000c280ull);
    /* Three more wraps in 48 000-tick steps: ~268 000 steps; jump in big ones
     * (each step < 2^31 is unambiguous). */
    uint64_t expect = 0x10000c280ull;
    uint32_t t = 0x0000c280u;
    for (int i = 0; i < 6; i++) {
        t += 0x7fffffffu;
        expect += 0x7fffffffu;
        assert_true(vive_tick_unwrap_push(&u, t) == expect);
    }
    assert_int_equal(u.wraps, 4);
    assert_true(u.value == expect);
    assert_true(expect > 4 * 0x100000000ull);
    /* A repeated value is a zero step, not a wrap. */
    assert_true(vive_tick_unwrap_push(&u, t) == expect);
    assert_int_equal(u.wraps, 4);
}

/* Documented limitation: a backwards step (device reset) reads as a forward
 * step modulo 2^32, and counts as a wrap. */
static void test_tick_unwrap_backwards_is_forward(void **state)
{
    (void)state;
    vive_tick_unwrap u = {0};
    vive_tick_unwrap_push(&u, 1000000);
    assert_true(vive_tick_unwrap_push(&u, 1000) == 1000000ull + (uint32_t)(1000u - 1000000u));
    assert_int_equal(u.wraps, 1);
}

static void lc_slot(uint8_t *buf, int slot, uint8_t sensor, uint16_t length, uint32_t ticks)
{
    uint8_t *p = buf + 1 + 7 * slot;
    p[0] = sensor;
    put16(p + 1, length);
    put32(p + 3, ticks);
}

static void test_lightcap(void **state)
{
    (void)state;
    uint8_t b[64];
    memset(b, 0xff, sizeof b);
    b[0] = 0x25;
    lc_slot(b, 0, 3, 120, 1000);
    lc_slot(b, 1, 0xfe, 0, 0x89abcdefu);
    lc_slot(b, 2, 0xff, 0xffff, 0xffffffffu);
    lc_slot(b, 3, 0xfd, 0, 5);
    lc_slot(b, 4, 0, 30, 2000);
    lc_slot(b, 8, 0xfe, 0, 0x00000102u);
    vive_lightcap_result r;
    assert_int_equal(vive_decode_lightcap(b, 64, &r), HMD_SUCCESS);
    assert_int_equal(r.vsync_count, 2);
    assert_true(r.vsync_ticks[0] == 0x89abcdefu);
    assert_true(r.vsync_ticks[1] == 0x102u);
    assert_int_equal(r.pulse_count, 2);
    assert_int_equal(r.camera_count, 1);
    /* the pulses themselves, in report order */
    assert_int_equal(r.pulses[0].sensor, 3);
    assert_int_equal(r.pulses[0].length_ticks, 120);
    assert_true(r.pulses[0].ticks == 1000);
    assert_int_equal(r.pulses[1].sensor, 0);
    assert_int_equal(r.pulses[1].length_ticks, 30);
    assert_true(r.pulses[1].ticks == 2000);

    memset(b + 1, 0xff, 63);
    assert_int_equal(vive_decode_lightcap(b, 64, &r), HMD_SUCCESS);
    assert_int_equal(r.vsync_count + r.pulse_count + r.camera_count, 0);

    lc_slot(b, 5, 0xfe, 0, 77);
    assert_int_equal(vive_decode_lightcap(b, 64, &r), HMD_SUCCESS);
    assert_int_equal(r.vsync_count, 1);
    assert_true(r.vsync_ticks[0] == 77);
    b[0] = 0x28; /* the Index's LH2 report has another layout (vive_lightcap_lh2) */
    assert_int_equal(vive_decode_lightcap(b, 64, &r), HMD_ERROR_BAD_REPORT);
    b[0] = 0x25;

    assert_int_equal(vive_decode_lightcap(b, 63, &r), HMD_ERROR_BAD_REPORT);
    assert_int_equal(vive_decode_lightcap(b, 0, &r), HMD_ERROR_BAD_REPORT);
    uint8_t big[65] = {0x25};
    assert_int_equal(vive_decode_lightcap(big, 65, &r), HMD_ERROR_BAD_REPORT);
    b[0] = 0x20;
    assert_int_equal(vive_decode_lightcap(b, 64, &r), HMD_ERROR_BAD_REPORT);
}

static void test_status(void **state)
{
    (void)state;
    uint8_t b[64] = {0x03};
    put16(b + 4, 0x1234);
    b[8] = 0x05;
    b[12] = 1;
    put16(b + 14, 0xbeef);
    put16(b + 16, 0x0a0b);
    vive_status s;
    assert_int_equal(vive_decode_status(b, 64, &s), HMD_SUCCESS);
    assert_int_equal(s.lens_separation_raw, 0x1234);
    assert_int_equal(s.buttons, 5);
    assert_int_equal(s.proximity_change, 1);
    assert_int_equal(s.proximity, 0xbeef);
    assert_int_equal(s.ipd_raw, 0x0a0b);
    assert_int_equal(vive_decode_status(b, 18, &s), HMD_SUCCESS);
    assert_int_equal(s.ipd_raw, 0x0a0b);
    assert_int_equal(vive_decode_status(b, 17, &s), HMD_ERROR_BAD_REPORT);
    b[0] = 0x04;
    assert_int_equal(vive_decode_status(b, 64, &s), HMD_ERROR_BAD_REPORT);
}

static void test_ranges(void **state)
{
    (void)state;
    uint8_t b[64] = {0x01, 2, 3};
    vive_ranges r;
    assert_int_equal(vive_decode_ranges(b, 64, &r), HMD_SUCCESS);
    assert_int_equal(r.gyro_exp, 2);
    assert_int_equal(r.accel_exp, 3);
    assert_int_equal(vive_decode_ranges(b, 3, &r), HMD_SUCCESS);
    assert_int_equal(vive_decode_ranges(b, 2, &r), HMD_ERROR_BAD_REPORT);
    b[1] = 4;
    b[2] = 4;
    assert_int_equal(vive_decode_ranges(b, 3, &r), HMD_SUCCESS);
    b[2] = 5;
    assert_int_equal(vive_decode_ranges(b, 3, &r), HMD_ERROR_BAD_REPORT);
    b[2] = 0;
    b[1] = 5;
    assert_int_equal(vive_decode_ranges(b, 3, &r), HMD_ERROR_BAD_REPORT);
    b[1] = 0;
    b[0] = 0x02;
    assert_int_equal(vive_decode_ranges(b, 3, &r), HMD_ERROR_BAD_REPORT);
}

/* An EDID base block whose first timing is pixel clock / hA+hB / vA+vB. */
static void make_edid(uint8_t e[128], uint16_t clock_10khz, uint16_t ha, uint16_t hb, uint16_t va,
                      uint16_t vb)
{
    static const uint8_t hdr[8] = {0, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0};
    memset(e, 0, 128);
    memcpy(e, hdr, 8);
    uint8_t *d = e + 54;
    put16(d, clock_10khz);
    d[2] = (uint8_t)ha;
    d[3] = (uint8_t)hb;
    d[4] = (uint8_t)(((ha >> 8) << 4) | (hb >> 8));
    d[5] = (uint8_t)va;
    d[6] = (uint8_t)vb;
    d[7] = (uint8_t)(((va >> 8) << 4) | (vb >> 8));
}

static void test_edid_refresh(void **state)
{
    (void)state;
    uint8_t e[128];
    /* The Vive: 297 MHz, 2160 + 106 by 1200 + 264 = 2266 x 1464. */
    make_edid(e, 29700, 2160, 106, 1200, 264);
    assert_float_equal(vive_edid_refresh_hz(e, 128), 297e6 / (2266.0 * 1464.0), 1e-9);
    assert_float_equal(vive_edid_refresh_hz(e, 128), VIVE_REFRESH_HZ_VIVE, 1e-9);
    assert_float_equal(vive_edid_refresh_hz(e, 128), 89.527, 1e-3);
    assert_true(vive_edid_refresh_hz(e, 127) == 0);
    assert_true(vive_edid_refresh_hz(NULL, 128) == 0);
    e[1] = 0xfe; /* header broken */
    assert_true(vive_edid_refresh_hz(e, 128) == 0);
    make_edid(e, 0, 2160, 106, 1200, 264); /* a display descriptor, not a timing */
    assert_true(vive_edid_refresh_hz(e, 128) == 0);
    make_edid(e, 100, 0, 0, 0, 0);
    assert_true(vive_edid_refresh_hz(e, 128) == 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_imu_fields_little_endian),
        cmocka_unit_test(test_imu_first_report_ordered),
        cmocka_unit_test(test_imu_ring_every_slot_order),
        cmocka_unit_test(test_imu_seq_wrap),
        cmocka_unit_test(test_imu_seq_gap),
        cmocka_unit_test(test_imu_seq_backwards),
        cmocka_unit_test(test_imu_stale_boundary),
        cmocka_unit_test(test_imu_reset_resync),
        cmocka_unit_test(test_imu_stale_first_report),
        cmocka_unit_test(test_imu_first_report_window),
        cmocka_unit_test(test_imu_bad_reports),
        cmocka_unit_test(test_tick_unwrap),
        cmocka_unit_test(test_tick_unwrap_backwards_is_forward),
        cmocka_unit_test(test_lightcap),
        cmocka_unit_test(test_status),
        cmocka_unit_test(test_ranges),
        cmocka_unit_test(test_edid_refresh),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
