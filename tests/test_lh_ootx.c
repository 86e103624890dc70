/*
 * lh_ootx: framing round trip, a corrupted frame (CRC counted), truncated
 * frames (a lost bit, a broken stream), a length past the buffer, and the
 * LH1 payload decode on the info blocks of vive_cal's two base stations
 * (bytes as the capture carries them; the capture itself is decoded end to
 * end in test_lh1_decode).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lighthouse/lh2_decode.h"
#include "lighthouse/lh_ootx.h"
#include "optics_fixtures.h"
#include "transport/transport.h"
#include "vive/vive_lightcap_lh2.h"
#include "vive/vive_reports.h"

/* vive_cal.pcap.gz, station 0 (first sync of each slot) and station 1. */
static const uint8_t vive_cal_station0[33] = {
    0x06, 0x6d, 0x65, 0x4f, 0xa5, 0x0a, 0x81, 0x2b, 0xf5, 0x2b, 0x80, 0x15, 0x33, 0x05, 0x06, 0x09, 0xd3,
    0x97, 0x66, 0x9b, 0xf6, 0x7f, 0x35, 0xc8, 0x41, 0x25, 0x26, 0xd8, 0x1c, 0x1d, 0x9c, 0x01, 0x00};
static const uint8_t vive_cal_station1[33] = {
    0x06, 0x6d, 0xf3, 0x21, 0x7e, 0xf7, 0xd9, 0x25, 0x73, 0x27, 0xd7, 0xa0, 0x05, 0xa0, 0x08, 0x09, 0xbd,
    0x18, 0x35, 0x18, 0xfc, 0x7f, 0x2f, 0x3e, 0x3f, 0xb5, 0xbc, 0x47, 0x25, 0x49, 0xa2, 0x02, 0x00};

#define BITS_MAX 2048

/* Feeds bits; returns the number of LH_OOTX_FRAME events, and the last
 * non-MORE event in *last. */
static int feed(lh_ootx *o, const uint8_t *bits, size_t n, lh_ootx_event *last)
{
    int frames = 0;
    for (size_t i = 0; i < n; i++) {
        lh_ootx_event e = lh_ootx_push_bit(o, bits[i]);
        if (e != LH_OOTX_MORE && last)
            *last = e;
        frames += e == LH_OOTX_FRAME;
    }
    return frames;
}

static void test_round_trip(void **state)
{
    (void)state;
    uint8_t bits[BITS_MAX];
    /* odd and even lengths: the padding byte must not enter the CRC */
    for (uint16_t len = 1; len <= 40; len += 13) {
        uint8_t payload[40];
        for (int i = 0; i < len; i++)
            payload[i] = (uint8_t)(i * 37 + len);
        size_t n = lh_ootx_encode(payload, len, bits, BITS_MAX);
        size_t words = 1 + (len + 1u) / 2 + 2;
        assert_int_equal(n, 18 + 17 * words);
        lh_ootx o;
        lh_ootx_init(&o);
        /* leading noise, a frame, another frame straight after */
        const uint8_t noise[] = {1, 0, 1, 1, 0, 0, 0, 1};
        assert_int_equal(feed(&o, noise, sizeof noise, NULL), 0);
        assert_int_equal(feed(&o, bits, n, NULL), 1);
        assert_int_equal(o.payload_len, len);
        assert_memory_equal(o.payload, payload, len);
        assert_int_equal(feed(&o, bits, n, NULL), 1);
        assert_int_equal(o.counts.frames, 2);
        assert_int_equal(o.counts.bad_crc + o.counts.truncated + o.counts.too_long, 0);
    }
}

static void test_corrupt_crc(void **state)
{
    (void)state;
    uint8_t bits[BITS_MAX];
    size_t n = lh_ootx_encode(vive_cal_station0, 33, bits, BITS_MAX);
    lh_ootx o;
    lh_ootx_init(&o);
    /* flip one payload data bit (bit 40 is inside the 2nd payload word,
     * not a stuffing bit: those sit at 18 + 17k + 16) */
    bits[18 + 17 * 2 + 3] ^= 1;
    lh_ootx_event last = LH_OOTX_MORE;
    assert_int_equal(feed(&o, bits, n, &last), 0);
    assert_int_equal(last, LH_OOTX_BAD_CRC);
    assert_int_equal(o.counts.bad_crc, 1);
    assert_int_equal(o.counts.frames, 0);
    assert_int_equal(o.payload_len, 0);
    /* the next good frame still decodes */
    n = lh_ootx_encode(vive_cal_station0, 33, bits, BITS_MAX);
    assert_int_equal(feed(&o, bits, n, NULL), 1);
}

static void test_truncated(void **state)
{
    (void)state;
    uint8_t bits[BITS_MAX];
    size_t n = lh_ootx_encode(vive_cal_station1, 33, bits, BITS_MAX);
    lh_ootx o;
    lh_ootx_init(&o);
    /* a bit lost in the middle: a stuffing bit reads a data bit */
    uint8_t lost[BITS_MAX];
    size_t drop = 18 + 17 * 5 + 4;
    memcpy(lost, bits, drop);
    memcpy(lost + drop, bits + drop + 1, n - drop - 1);
    lh_ootx_event last = LH_OOTX_MORE;
    int frames = feed(&o, lost, n - 1, &last);
    assert_int_equal(frames, 0);
    assert_int_equal(o.counts.frames, 0);
    /* a lost bit shows as a bad stuffing bit or, where the shifted bits
     * happen to keep every stuffing bit 1, as a CRC failure */
    assert_true(o.counts.truncated + o.counts.bad_crc >= 1);

    /* a stuffing bit cleared: truncated, exactly */
    lh_ootx_init(&o);
    memcpy(lost, bits, n);
    lost[18 + 17 * 3 + 16] = 0;
    last = LH_OOTX_MORE;
    assert_int_equal(feed(&o, lost, n, &last), 0);
    assert_int_equal(o.counts.truncated, 1);
    assert_int_equal(o.counts.bad_crc, 0);

    /* the stream ends mid-frame */
    lh_ootx_init(&o);
    assert_int_equal(feed(&o, bits, n / 2, NULL), 0);
    assert_int_equal(lh_ootx_break(&o), LH_OOTX_TRUNCATED);
    assert_int_equal(o.counts.truncated, 1);
    assert_int_equal(lh_ootx_break(&o), LH_OOTX_MORE); /* nothing open now */
    /* and after the break the rest of the old frame does not complete one */
    assert_int_equal(feed(&o, bits + n / 2, n - n / 2, NULL), 0);
    assert_int_equal(feed(&o, bits, n, NULL), 1);
}

static void test_too_long(void **state)
{
    (void)state;
    uint8_t payload[LH_OOTX_PAYLOAD_MAX + 2] = {0};
    uint8_t bits[BITS_MAX];
    size_t n = lh_ootx_encode(payload, LH_OOTX_PAYLOAD_MAX + 2, bits, BITS_MAX);
    assert_true(n <= BITS_MAX);
    lh_ootx o;
    lh_ootx_init(&o);
    lh_ootx_event last = LH_OOTX_MORE;
    assert_int_equal(feed(&o, bits, n, &last), 0);
    assert_int_equal(o.counts.too_long, 1);
    /* a short cap: the count needed is still returned */
    assert_int_equal(lh_ootx_encode(payload, 10, bits, 5), 18 + 17 * (1 + 5 + 2));
}

static void test_half(void **state)
{
    (void)state;
    assert_true(lh_half_to_float(0x3c00) == 1.0f);
    assert_true(lh_half_to_float(0xc000) == -2.0f);
    assert_true(lh_half_to_float(0x3555) > 0.3332f && lh_half_to_float(0x3555) < 0.3334f);
    assert_true(lh_half_to_float(0x0001) == ldexpf(1.0f, -24));
    assert_true(lh_half_to_float(0x7bff) == 65504.0f);
    assert_true(isinf(lh_half_to_float(0x7c00)));
    assert_true(isnan(lh_half_to_float(0x7e00)));
    assert_true(lh_half_to_float(0x8000) == 0.0f);
}

static void test_decode_lh1(void **state)
{
    (void)state;
    lh_station_info s[2];
    char err[160];
    assert_int_equal(lh_ootx_decode_lh1(vive_cal_station0, 33, &s[0], err, sizeof err), HMD_SUCCESS);
    assert_int_equal(lh_ootx_decode_lh1(vive_cal_station1, 33, &s[1], err, sizeof err), HMD_SUCCESS);
    assert_true(s[0].id == 0x0aa54f65u);
    assert_true(s[1].id == 0xf77e21f3u);
    for (int i = 0; i < 2; i++) {
        assert_int_equal(s[i].have_ootx, 1);
        assert_int_equal(s[i].fw_version & 0x3f, 6); /* protocol version */
        assert_int_equal(s[i].mode, i + 1);          /* B then C: the pair */
        assert_int_equal(s[i].faults, 0);
        /* factory terms are small corrections: phase and tilt a few
         * hundredths of a radian, gibbous magnitude below a few percent */
        for (int a = 0; a < 2; a++) {
            assert_true(fabsf(s[i].axis[a].phase) < 0.2f);
            assert_true(fabsf(s[i].axis[a].tilt) < 0.2f);
            assert_true(fabsf(s[i].axis[a].curve) < 0.2f);
            assert_true(fabsf(s[i].axis[a].gib_mag) < 0.1f);
            assert_true(fabsf(s[i].axis[a].gib_phase) < 7.0f);
        }
        /* gravity: unit, and mostly along the station's +y (upright) */
        float g2 = 0;
        for (int k = 0; k < 3; k++)
            g2 += s[i].gravity[k] * s[i].gravity[k];
        assert_true(fabsf(g2 - 1.0f) < 1e-5f);
        assert_true(s[i].gravity[1] > 0.9f);
    }
    /* too short */
    assert_int_equal(lh_ootx_decode_lh1(vive_cal_station0, 32, &s[0], err, sizeof err),
                     HMD_ERROR_BAD_REPORT);
    assert_non_null(strstr(err, "too short"));
    /* a NaN term */
    uint8_t bad[33];
    memcpy(bad, vive_cal_station0, 33);
    bad[6] = 0x00;
    bad[7] = 0x7e;
    assert_int_equal(lh_ootx_decode_lh1(bad, 33, &s[0], err, sizeof err), HMD_ERROR_BAD_REPORT);
    assert_non_null(strstr(err, "not finite"));
}

/* The framing is the LH2 one too: index_lh2_cal's 0x28 syncs (lh2_decode's
 * OOTX bits, a missed turn breaking the stream) frame into good-CRC info
 * blocks for both channels, which lh2_ootx_decode reads with the mode
 * naming the channel (PROTOCOL.md 7: OOTX completes after about 14 s). */
static void test_lh2_capture_frames(void **state)
{
    (void)state;
    char path[512];
    FILE *f = fopen(optics_fixture_capture_path(path, sizeof path, "index_lh2_cal.pcap.gz"), "rb");
    if (!f) {
        print_message("captures not found at %s: skipping (set CAPTURES=DIR)\n", path);
        skip();
    }
    fclose(f);
    transport_open_info oi = {.path = path, .pacing = HMD_PACING_FAST};
    transport *t = NULL;
    char terr[TRANSPORT_ERROR_MAX];
    assert_int_equal(transport_open_replay(&oi, &t, terr), HMD_SUCCESS);
    lh2_decoder d;
    lh2_decoder_init(&d, NULL);
    lh_ootx o[LH2_CHANNELS];
    lh_station_info info[LH2_CHANNELS];
    double first_frame_s[LH2_CHANNELS];
    for (int c = 0; c < LH2_CHANNELS; c++) {
        lh_ootx_init(&o[c]);
        info[c].have_ootx = 0;
        first_frame_s[c] = -1;
    }
    vive_tick_unwrap u = {0};
    int64_t first_at = 0;
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t len;
    int64_t at;
    while (transport_read_input(t, 0, buf, sizeof buf, &len, &at) == HMD_SUCCESS) {
        first_at = first_at ? first_at : at;
        if (len == VIVE_REPORT_IMU_LEN && buf[0] == VIVE_REPORT_IMU)
            (void)vive_tick_unwrap_push(&u, vive_le32(buf + 1 + 12));
        vive_lh2_report rep;
        if (len < 1 || buf[0] != VIVE_REPORT_LIGHTCAP_INDEX ||
            vive_decode_lightcap_lh2(buf, len, &u, &rep) != HMD_SUCCESS)
            continue;
        for (int i = 0; i < rep.count; i++) {
            lh_hit h;
            lh2_ootx_bits bits;
            lh2_decoder_push(&d, &rep.ev[i], &h, &bits);
            for (int k = 0; k < bits.count; k++) {
                lh_ootx *s = &o[bits.station];
                if (bits.bit[k] < 0) {
                    lh_ootx_break(s);
                    continue;
                }
                if (lh_ootx_push_bit(s, bits.bit[k]) == LH_OOTX_FRAME &&
                    lh2_ootx_decode(s->payload, s->payload_len, &info[bits.station], NULL, 0) ==
                        HMD_SUCCESS &&
                    first_frame_s[bits.station] < 0)
                    first_frame_s[bits.station] = (double)(at - first_at) / 1e9;
            }
        }
    }
    transport_close(t);
    int stations = 0;
    for (int c = 0; c < LH2_CHANNELS; c++) {
        if (!o[c].counts.bits)
            continue;
        print_message("LH2 channel %d: %llu bits, %llu frames (first %.2f s into the capture), "
                      "%llu bad CRC, %llu truncated; id %08x mode %u\n",
                      c, (unsigned long long)o[c].counts.bits, (unsigned long long)o[c].counts.frames,
                      first_frame_s[c], (unsigned long long)o[c].counts.bad_crc,
                      (unsigned long long)o[c].counts.truncated, (unsigned)info[c].id, info[c].mode);
        if (o[c].counts.frames) {
            stations++;
            assert_int_equal(o[c].counts.bad_crc, 0);
            assert_int_equal(info[c].have_ootx, 1);
            assert_int_equal(info[c].channel, c);
            assert_true(first_frame_s[c] > 5 && first_frame_s[c] < 19.6);
        }
    }
    assert_int_equal(stations, 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_corrupt_crc),
        cmocka_unit_test(test_truncated),
        cmocka_unit_test(test_too_long),
        cmocka_unit_test(test_half),
        cmocka_unit_test(test_decode_lh1),
        cmocka_unit_test(test_lh2_capture_frames),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
