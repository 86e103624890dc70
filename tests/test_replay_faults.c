/*
 * Bad input, end to end through the public API: each broken capture gives
 * its own hmd_result and a message that names the file (and the record or
 * line), nothing crashes, and what was good before the fault is delivered.
 * Captures are built here byte by byte with the tools' pcap and usbmon
 * writers, so each test holds exactly one fault.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "hmd/hmd.h"
#include "pcap_writer.h"
#include "synth_config.h"
#include "usbmon.h"

typedef struct capb {
    char dir[64];
    char path[128];
    pcap_writer w;
    int64_t t_ns;
    uint64_t urb;
    uint32_t ticks;
    uint8_t seq;
    uint64_t records;
} capb;

static void capb_open(capb *b, const char *name, uint32_t linktype)
{
    memset(b, 0, sizeof *b);
    strcpy(b->dir, "/tmp/hmd-faults-XXXXXX");
    assert_non_null(mkdtemp(b->dir));
    snprintf(b->path, sizeof b->path, "%s/%s", b->dir, name);
    char err[256];
    assert_int_equal(pcap_writer_open(&b->w, b->path, linktype, 1, err, sizeof err), 0);
    b->t_ns = 1700000000000000000LL;
    b->urb = 0xffff888000000000ull;
    b->ticks = 1000000;
}

static void capb_record(capb *b, char type, uint8_t xfer, uint8_t ep, const uint8_t setup[8],
                        const uint8_t *data, uint32_t len, uint32_t claimed_len)
{
    usbmon_hdr h = {.urb_id = b->urb, .type = (uint8_t)type, .xfer = xfer, .endpoint = ep,
                    .devnum = 5, .busnum = 1, .flag_setup = setup ? 0 : '-',
                    .flag_data = data ? 0 : '<', .length = claimed_len, .len_cap = len};
    if (setup)
        memcpy(h.setup, setup, 8);
    usbmon_set_time(&h, b->t_ns);
    uint8_t rec[64 + 2048];
    size_t hl = usbmon_encode(&h, 220, rec);
    if (data)
        memcpy(rec + hl, data, len);
    char err[256];
    assert_int_equal(pcap_writer_write(&b->w, b->t_ns, rec, (uint32_t)(hl + (data ? len : 0)), err,
                                       sizeof err), 0);
    b->records++;
    b->t_ns += 1000;
}

/* A GET_REPORT control transfer: the 'S' with its setup, the 'C' with data. */
static void capb_feature(capb *b, uint8_t id, const uint8_t *reply, uint32_t len)
{
    uint8_t setup[8] = {0xa1, 0x01, id, 0x03, 0, 0, (uint8_t)len, 0};
    b->urb++;
    capb_record(b, 'S', 2, 0x80, setup, NULL, 0, len);
    capb_record(b, 'C', 2, 0x80, NULL, reply, len, len);
}

static void capb_config_stream(capb *b, const uint8_t *z, size_t zlen, int with_end)
{
    uint8_t r[64] = {0x10};
    capb_feature(b, 0x10, r, 64);
    for (size_t off = 0; off < zlen; off += 62) {
        size_t n = zlen - off < 62 ? zlen - off : 62;
        memset(r, 0, sizeof r);
        r[0] = 0x11;
        r[1] = (uint8_t)n;
        memcpy(r + 2, z + off, n);
        capb_feature(b, 0x11, r, 64);
    }
    if (with_end) {
        memset(r, 0, sizeof r);
        r[0] = 0x11;
        capb_feature(b, 0x11, r, 64);
    }
}

static void capb_config_json(capb *b, const char *json)
{
    uLongf zlen = compressBound((uLong)strlen(json));
    uint8_t *z = malloc(zlen);
    assert_int_equal(compress2(z, &zlen, (const Bytef *)json, (uLong)strlen(json), 9), Z_OK);
    capb_config_stream(b, z, zlen, 1);
    free(z);
}

static void capb_good_config(capb *b)
{
    char *json = synth_config_json(1);
    assert_non_null(json);
    capb_config_json(b, json);
    free(json);
}

/* An IMU report of `len` bytes carrying the next sample (and the two before). */
static void capb_imu(capb *b, uint32_t len)
{
    uint8_t rep[64] = {0x20};
    for (int s = 0; s < 3; s++) {
        uint8_t *slot = rep + 1 + 17 * s;
        uint8_t seq = (uint8_t)(b->seq - (2 - s));
        uint32_t t = b->ticks - (uint32_t)(2 - s) * 48000u;
        int16_t acc_y = -8192; /* still: gravity */
        slot[2] = (uint8_t)acc_y;
        slot[3] = (uint8_t)((uint16_t)acc_y >> 8);
        slot[12] = (uint8_t)t;
        slot[13] = (uint8_t)(t >> 8);
        slot[14] = (uint8_t)(t >> 16);
        slot[15] = (uint8_t)(t >> 24);
        slot[16] = seq;
    }
    b->urb++;
    capb_record(b, 'C', 1, 0x81, NULL, rep, len, len);
    b->seq++;
    b->ticks += 48000;
}

static void capb_close(capb *b)
{
    char err[256];
    assert_int_equal(pcap_writer_close(&b->w, err, sizeof err), 0);
}

static void capb_cleanup(capb *b)
{
    unlink(b->path);
    rmdir(b->dir);
}

typedef struct opened {
    hmd_context *ctx;
    hmd_device *dev;
    hmd_result open_result;
} opened;

static opened open_path(const char *path)
{
    opened o = {0};
    assert_int_equal(hmd_context_create(NULL, &o.ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    o.open_result = hmd_device_open(o.ctx, &oi, &o.dev);
    return o;
}

static void close_opened(opened *o)
{
    if (o->dev)
        assert_int_equal(hmd_device_close(o->dev), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(o->ctx), HMD_SUCCESS);
}

/* The open must fail with `want`, and the message must name the file and
 * contain `needle`. */
static void expect_open_fails(const char *path, hmd_result want, const char *needle)
{
    opened o = open_path(path);
    const char *msg = hmd_context_last_error(o.ctx);
    print_message("  %s -> %s: %s\n", strrchr(path, '/') + 1, hmd_result_string(o.open_result), msg);
    assert_int_equal(o.open_result, want);
    assert_null(o.dev);
    assert_non_null(strstr(msg, strrchr(path, '/') + 1));
    if (needle)
        assert_non_null(strstr(msg, needle));
    close_opened(&o);
}

/* Reads everything; returns the final result, counts samples. */
static hmd_result drain(hmd_device *dev, uint64_t *samples, uint64_t *last_ticks)
{
    hmd_imu_sample buf[64];
    hmd_result r;
    *samples = 0;
    for (;;) {
        uint32_t n = 0;
        r = hmd_device_read_samples(dev, -1, 64, &n, buf);
        for (uint32_t i = 0; i < n; i++) {
            if (*samples > 0)
                assert_true(buf[i].ticks > *last_ticks);
            *last_ticks = buf[i].ticks;
            (*samples)++;
        }
        if (r != HMD_SUCCESS)
            return r;
    }
}

static void write_file(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    if (len)
        assert_int_equal(fwrite(data, 1, len, f), len);
    fclose(f);
}

static void test_empty_file(void **state)
{
    (void)state;
    char dir[] = "/tmp/hmd-faults-XXXXXX", path[64];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/empty.pcap", dir);
    write_file(path, "", 0);
    expect_open_fails(path, HMD_ERROR_FILE_FORMAT, "empty");
    unlink(path);
    rmdir(dir);
}

static void test_wrong_magic(void **state)
{
    (void)state;
    char dir[] = "/tmp/hmd-faults-XXXXXX", path[64];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/magic.pcap", dir);
    uint8_t junk[64];
    for (size_t i = 0; i < sizeof junk; i++)
        junk[i] = (uint8_t)(0x80 + i * 7);
    write_file(path, junk, sizeof junk);
    expect_open_fails(path, HMD_ERROR_FILE_FORMAT, NULL);
    unlink(path);
    rmdir(dir);
}

static void test_unknown_link_type(void **state)
{
    (void)state;
    capb b;
    capb_open(&b, "ethernet.pcap", 1);
    uint8_t frame[60] = {0};
    char err[256];
    assert_int_equal(pcap_writer_write(&b.w, b.t_ns, frame, sizeof frame, err, sizeof err), 0);
    capb_close(&b);
    expect_open_fails(b.path, HMD_ERROR_UNSUPPORTED_LINK_TYPE, "1");
    capb_cleanup(&b);
}

static void test_no_headset(void **state)
{
    (void)state;
    capb b;
    capb_open(&b, "nohmd.pcap", 220);
    /* Only a controller's 30-byte reports on another endpoint. */
    uint8_t rep[30] = {0x23};
    for (int i = 0; i < 50; i++)
        capb_record(&b, 'C', 1, 0x81, NULL, rep, sizeof rep, sizeof rep);
    capb_close(&b);
    expect_open_fails(b.path, HMD_ERROR_NO_HEADSET, NULL);
    capb_cleanup(&b);
}

static void test_config_cut_short(void **state)
{
    (void)state;
    char *json = synth_config_json(1);
    uLongf zlen = compressBound((uLong)strlen(json));
    uint8_t *z = malloc(zlen);
    assert_int_equal(compress2(z, &zlen, (const Bytef *)json, (uLong)strlen(json), 9), Z_OK);
    capb b;
    capb_open(&b, "cut.pcap", 220);
    capb_config_stream(&b, z, zlen / 2, 0); /* half the chunks, no end marker */
    for (int i = 0; i < 20; i++)
        capb_imu(&b, 52);
    capb_close(&b);
    expect_open_fails(b.path, HMD_ERROR_CONFIG_INCOMPLETE, NULL);
    capb_cleanup(&b);

    /* All chunks but the stream itself stops early: the end marker comes
     * after half a zlib stream. */
    capb_open(&b, "cutz.pcap", 220);
    capb_config_stream(&b, z, zlen / 2, 1);
    capb_imu(&b, 52);
    capb_close(&b);
    expect_open_fails(b.path, HMD_ERROR_CONFIG_INCOMPLETE, NULL);
    capb_cleanup(&b);
    free(z);
    free(json);
}

static void test_zlib_garbage(void **state)
{
    (void)state;
    uint8_t garbage[300];
    for (size_t i = 0; i < sizeof garbage; i++)
        garbage[i] = (uint8_t)(i * 131 + 17);
    capb b;
    capb_open(&b, "garbage.pcap", 220);
    capb_config_stream(&b, garbage, sizeof garbage, 1);
    capb_imu(&b, 52);
    capb_close(&b);
    expect_open_fails(b.path, HMD_ERROR_CONFIG_CORRUPT, "zlib");
    capb_cleanup(&b);
}

static void config_fails(const char *name, const char *json, const char *needle)
{
    capb b;
    capb_open(&b, name, 220);
    capb_config_json(&b, json);
    capb_imu(&b, 52);
    capb_close(&b);
    expect_open_fails(b.path, HMD_ERROR_CONFIG_INVALID, needle);
    capb_cleanup(&b);
}

static void test_json_missing_key(void **state)
{
    (void)state;
    char *json = synth_config_json(1);
    char *k = strstr(json, "\"acc_bias\"");
    assert_non_null(k);
    memcpy(k, "\"acc_bia_\"", 10);
    config_fails("nokey.pcap", json, "acc_bias");
    free(json);
}

static void test_json_wrong_type(void **state)
{
    (void)state;
    char *json = synth_config_json(1);
    char *k = strstr(json, "\"model_number\"");
    assert_non_null(k);
    /* "model_number": "Vive MV" -> "model_number": 12345678 */
    char *v = strchr(k + 14, '"');
    char *e = strchr(v + 1, '"');
    memset(v, ' ', (size_t)(e - v + 1));
    memcpy(v, "1234", 4);
    config_fails("type.pcap", json, "model_number");
    free(json);
}

static void test_json_deep_nesting(void **state)
{
    (void)state;
    /* 60 000 '[': under the 64 KiB inflate limit, far over the depth limit. */
    size_t n = 60000;
    char *json = malloc(n + 1);
    memset(json, '[', n);
    json[n] = 0;
    config_fails("deep.pcap", json, NULL);
    free(json);
}

static void test_truncated_file_keeps_samples(void **state)
{
    (void)state;
    capb b;
    capb_open(&b, "trunc.pcap", 220);
    capb_good_config(&b);
    for (int i = 0; i < 100; i++)
        capb_imu(&b, 52);
    capb_close(&b);
    /* Cut the file in the middle of the last record. */
    FILE *f = fopen(b.path, "rb+");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fclose(f);
    assert_int_equal(truncate(b.path, size - 30), 0);

    opened o = open_path(b.path);
    assert_int_equal(o.open_result, HMD_SUCCESS);
    uint64_t n = 0, last = 0;
    hmd_result r = drain(o.dev, &n, &last);
    const char *msg = hmd_context_last_error(o.ctx);
    print_message("  trunc.pcap -> %s after %llu samples: %s\n", hmd_result_string(r),
                  (unsigned long long)n, msg);
    assert_int_equal(r, HMD_ERROR_TRUNCATED);
    /* 99 whole reports: their 99 samples plus the first report's two older slots. */
    assert_int_equal(n, 101);
    assert_non_null(strstr(msg, "trunc.pcap"));
    assert_non_null(strstr(msg, "record"));
    /* The error is sticky: the stream cannot go on. */
    uint32_t c = 0;
    hmd_imu_sample s;
    assert_int_equal(hmd_device_read_samples(o.dev, 0, 1, &c, &s), HMD_ERROR_TRUNCATED);
    close_opened(&o);
    capb_cleanup(&b);
}

static void test_short_imu_report(void **state)
{
    (void)state;
    capb b;
    capb_open(&b, "short.pcap", 220);
    capb_good_config(&b);
    for (int i = 0; i < 10; i++)
        capb_imu(&b, 52);
    uint64_t bad_record = b.records + 1;
    capb_imu(&b, 51);
    for (int i = 0; i < 10; i++)
        capb_imu(&b, 52);
    capb_close(&b);
    opened o = open_path(b.path);
    assert_int_equal(o.open_result, HMD_SUCCESS);
    uint64_t n = 0, last = 0;
    assert_int_equal(drain(o.dev, &n, &last), HMD_END_OF_STREAM);
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(o.dev, &st), HMD_SUCCESS);
    assert_int_equal(st.bad_reports, 1);
    /* Nothing lost: the ring's next report carries the short one's sample. */
    assert_int_equal(n, 2 + 21);
    assert_int_equal(st.gaps, 0);
    const char *msg = hmd_context_last_error(o.ctx);
    print_message("  short.pcap: %s\n", msg);
    char want[64];
    snprintf(want, sizeof want, "record %llu", (unsigned long long)bad_record);
    assert_non_null(strstr(msg, "short.pcap"));
    assert_non_null(strstr(msg, want));
    assert_non_null(strstr(msg, "51 bytes"));
    close_opened(&o);
    capb_cleanup(&b);
}

static void test_oversized_report_skipped(void **state)
{
    (void)state;
    capb b;
    capb_open(&b, "big.pcap", 220);
    capb_good_config(&b);
    for (int i = 0; i < 10; i++)
        capb_imu(&b, 52);
    uint8_t big[1500] = {0x20};
    b.urb++;
    capb_record(&b, 'C', 1, 0x81, NULL, big, sizeof big, sizeof big);
    for (int i = 0; i < 10; i++)
        capb_imu(&b, 52);
    capb_close(&b);
    opened o = open_path(b.path);
    assert_int_equal(o.open_result, HMD_SUCCESS);
    uint64_t n = 0, last = 0;
    /* Longer than any HID report we read: skipped and counted, the stream goes on. */
    assert_int_equal(drain(o.dev, &n, &last), HMD_END_OF_STREAM);
    assert_int_equal(n, 2 + 20);
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(o.dev, &st), HMD_SUCCESS);
    assert_int_equal(st.bad_reports, 1);
    close_opened(&o);
    capb_cleanup(&b);
}

static void test_seq_backwards_and_wrap(void **state)
{
    (void)state;
    capb b;
    capb_open(&b, "seq.pcap", 220);
    capb_good_config(&b);
    b.ticks = 0xffffffffu - 20 * 48000u; /* wraps after 20 samples */
    for (int i = 0; i < 30; i++)
        capb_imu(&b, 52);
    /* Replay an old report: seq and ticks go backwards. */
    b.seq = (uint8_t)(b.seq - 10);
    b.ticks -= 10 * 48000u;
    capb_imu(&b, 52);
    b.seq = (uint8_t)(b.seq + 9);
    b.ticks += 9 * 48000u;
    for (int i = 0; i < 10; i++)
        capb_imu(&b, 52);
    capb_close(&b);
    opened o = open_path(b.path);
    assert_int_equal(o.open_result, HMD_SUCCESS);
    uint64_t n = 0, last = 0;
    assert_int_equal(drain(o.dev, &n, &last), HMD_END_OF_STREAM); /* ticks strictly increase */
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(o.dev, &st), HMD_SUCCESS);
    assert_int_equal(n, 2 + 30 + 10);
    assert_int_equal(st.stale_samples, 3);
    assert_int_equal(st.tick_wraps, 1);
    close_opened(&o);
    capb_cleanup(&b);
}

static void test_rec_missing_fields(void **state)
{
    (void)state;
    char dir[] = "/tmp/hmd-faults-XXXXXX", path[64];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/bad.rec", dir);
    char *json = synth_config_json(1);
    for (char *c = json; *c; c++)
        if (*c == '\n' || *c == '\r')
            *c = ' '; /* a .rec holds the config on one line */
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "0.100 HMD CONFIG %s\n", json);
    for (int i = 0; i < 5; i++)
        fprintf(f, "%.3f HMD i 3 %u 0 -8192 0 1 2 3 0 0 0 %d\n", 0.2 + i * 0.001, 1000000u + 48000u * (unsigned)i, i + 1);
    fprintf(f, "0.206 HMD i 3 1288000 0 -8192\n"); /* line 7: cut short */
    for (int i = 6; i < 10; i++)
        fprintf(f, "%.3f HMD i 3 %u 0 -8192 0 1 2 3 0 0 0 %d\n", 0.2 + i * 0.001, 1000000u + 48000u * (unsigned)i, i + 1);
    fclose(f);
    free(json);
    opened o = open_path(path);
    if (o.open_result != HMD_SUCCESS)
        print_error("%s\n", hmd_context_last_error(o.ctx));
    assert_int_equal(o.open_result, HMD_SUCCESS);
    uint64_t n = 0, last = 0;
    assert_int_equal(drain(o.dev, &n, &last), HMD_END_OF_STREAM);
    assert_int_equal(n, 9);
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(o.dev, &st), HMD_SUCCESS);
    assert_int_equal(st.bad_reports, 1);
    const char *msg = hmd_context_last_error(o.ctx);
    print_message("  bad.rec: %s\n", msg);
    assert_non_null(strstr(msg, "bad.rec"));
    assert_non_null(strstr(msg, "line 7"));
    close_opened(&o);
    unlink(path);
    rmdir(dir);
}

/* A record whose usbmon header claims 0xFFFFFFF0 data bytes: skipped, and
 * counted as a bad report with its record number. */
static void test_data_len_lie_counted(void **state)
{
    (void)state;
    capb b;
    capb_open(&b, "datalen.pcap", 220);
    capb_good_config(&b);
    for (int i = 0; i < 10; i++)
        capb_imu(&b, 52);
    usbmon_hdr h = {.urb_id = ++b.urb, .type = 'C', .xfer = 1, .endpoint = 0x81, .devnum = 5,
                    .busnum = 1, .flag_setup = '-', .length = 52, .len_cap = 0xFFFFFFF0u};
    usbmon_set_time(&h, b.t_ns);
    uint8_t rec[64 + 12] = {0};
    size_t hl = usbmon_encode(&h, 220, rec);
    char err[256];
    assert_int_equal(pcap_writer_write(&b.w, b.t_ns, rec, (uint32_t)(hl + 12), err, sizeof err), 0);
    uint64_t lie_record = ++b.records;
    for (int i = 0; i < 10; i++)
        capb_imu(&b, 52);
    capb_close(&b);

    opened o = open_path(b.path);
    assert_int_equal(o.open_result, HMD_SUCCESS);
    uint64_t n = 0, last = 0;
    assert_int_equal(drain(o.dev, &n, &last), HMD_END_OF_STREAM);
    assert_int_equal(n, 22); /* 20 reports, the first one's two older slots */
    hmd_device_stats st = {.size = sizeof st};
    assert_int_equal(hmd_device_get_stats(o.dev, &st), HMD_SUCCESS);
    assert_int_equal(st.bad_reports, 1);
    char want[64];
    snprintf(want, sizeof want, "record %llu is not a usbmon record", (unsigned long long)lie_record);
    const char *msg = hmd_context_last_error(o.ctx);
    print_message("  datalen.pcap: %s\n", msg);
    assert_non_null(strstr(msg, want));
    assert_non_null(strstr(msg, "4294967280"));
    close_opened(&o);
    capb_cleanup(&b);
}

/* A gzip'd capture with bytes overwritten in the middle of its deflate
 * stream: the message names the decompression error, not what libpcap
 * makes of the garbage. */
static void test_gzip_corrupt_in_the_middle(void **state)
{
    (void)state;
    capb b;
    capb_open(&b, "plain.pcap", 220);
    capb_good_config(&b);
    for (int i = 0; i < 4000; i++)
        capb_imu(&b, 52);
    capb_close(&b);
    FILE *in = fopen(b.path, "rb");
    assert_non_null(in);
    char gzpath[160];
    snprintf(gzpath, sizeof gzpath, "%s/mid.pcap.gz", b.dir);
    gzFile gz = gzopen(gzpath, "wb6");
    assert_non_null(gz);
    char buf[4096];
    size_t k;
    while ((k = fread(buf, 1, sizeof buf, in)) > 0)
        assert_int_equal(gzwrite(gz, buf, (unsigned)k), (int)k);
    fclose(in);
    assert_int_equal(gzclose(gz), Z_OK);
    FILE *f = fopen(gzpath, "rb+");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, size / 2, SEEK_SET);
    for (int i = 0; i < 256; i++)
        fputc((i * 37 + 11) & 0xff, f);
    fclose(f);

    opened o = open_path(gzpath);
    hmd_result r = o.open_result;
    uint64_t n = 0, last = 0;
    if (r == HMD_SUCCESS)
        r = drain(o.dev, &n, &last);
    const char *msg = hmd_context_last_error(o.ctx);
    print_message("  mid.pcap.gz -> %s after %llu samples: %s\n", hmd_result_string(r),
                  (unsigned long long)n, msg);
    assert_true(r < 0);
    assert_non_null(strstr(msg, "mid.pcap.gz"));
    assert_non_null(strstr(msg, "compressed data is corrupt (zlib: "));
    assert_null(strstr(msg, "snap length"));
    close_opened(&o);
    unlink(gzpath);
    capb_cleanup(&b);
}

/* A directory is named as one, not as an empty file. */
static void test_directory(void **state)
{
    (void)state;
    char dir[] = "/tmp/hmd-faults-XXXXXX";
    assert_non_null(mkdtemp(dir));
    expect_open_fails(dir, HMD_ERROR_IO, "is a directory");
    rmdir(dir);
}

/* A path of over 600 bytes: the message keeps the file name and the reason. */
static void test_long_path_keeps_reason(void **state)
{
    (void)state;
    char path[1024];
    char dir[] = "/tmp/hmd-faults-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char part[201];
    memset(part, 'd', 200);
    part[200] = '\0';
    snprintf(path, sizeof path, "%s", dir);
    for (int i = 0; i < 3; i++) {
        size_t n = strlen(path);
        snprintf(path + n, sizeof path - n, "/%s", part);
        assert_int_equal(mkdir(path, 0700), 0);
    }
    size_t n = strlen(path);
    snprintf(path + n, sizeof path - n, "/junk.pcap");
    assert_true(strlen(path) > 600);
    uint8_t junk[64];
    memset(junk, 0x77, sizeof junk);
    write_file(path, junk, sizeof junk);
    opened o = open_path(path);
    const char *msg = hmd_context_last_error(o.ctx);
    print_message("  long path -> %s\n", msg);
    assert_int_equal(o.open_result, HMD_ERROR_FILE_FORMAT);
    assert_non_null(strstr(msg, "/junk.pcap: not a capture (magic 77 77 77 77"));
    assert_non_null(strstr(msg, "libsurvive recording)"));
    close_opened(&o);
    unlink(path);
    for (int i = 0; i < 3; i++) {
        *strrchr(path, '/') = '\0';
        rmdir(path);
    }
    rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_empty_file),
        cmocka_unit_test(test_wrong_magic),
        cmocka_unit_test(test_unknown_link_type),
        cmocka_unit_test(test_no_headset),
        cmocka_unit_test(test_config_cut_short),
        cmocka_unit_test(test_zlib_garbage),
        cmocka_unit_test(test_json_missing_key),
        cmocka_unit_test(test_json_wrong_type),
        cmocka_unit_test(test_json_deep_nesting),
        cmocka_unit_test(test_truncated_file_keeps_samples),
        cmocka_unit_test(test_short_imu_report),
        cmocka_unit_test(test_oversized_report_skipped),
        cmocka_unit_test(test_seq_backwards_and_wrap),
        cmocka_unit_test(test_rec_missing_fields),
        cmocka_unit_test(test_data_len_lie_counted),
        cmocka_unit_test(test_gzip_corrupt_in_the_middle),
        cmocka_unit_test(test_directory),
        cmocka_unit_test(test_long_path_keeps_reason),
    };
    return cmocka_run_group_tests_name("replay faults", tests, NULL, NULL);
}
