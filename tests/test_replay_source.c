/*
 * Tests of the replay's byte source (driver/transport/replay_source.c): a
 * capture replayed from a buffer gives, report for report, what the same
 * bytes give from a file: the same reports, times, record numbers, the same
 * final result and the same error text, for plain, gzip, multi-member,
 * trailing-garbage, cut and corrupt gzip data, pcap and .rec alike (the
 * fuzzers open their inputs this way, so they must test the file's code).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include "synth.h"
#include "transport/replay_internal.h"
#include "transport/transport.h"

typedef struct fixture {
    char dir[64];
    char pcap[128], rec[128], path[128];
    uint8_t *pcap_data, *rec_data;
    size_t pcap_len, rec_len;
} fixture;

static uint8_t *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    rewind(f);
    uint8_t *p = malloc(n > 0 ? (size_t)n : 1);
    *len = p && fread(p, 1, (size_t)n, f) == (size_t)n ? (size_t)n : 0;
    fclose(f);
    return p;
}

/* A .rec longer than zlib's 512 KiB output buffer, so lines cross window edges. */
static char *rec_text(size_t *len)
{
    size_t cap = 1 << 20, n = 0;
    char *t = malloc(cap);
    n += (size_t)snprintf(t + n, cap - n,
                          "0.100000 T20 CONFIG {\"device_class\":\"hmd\",\"model_number\":\"Vive MV\"}\n");
    for (int i = 0; n + 200 < cap && i < 9000; i++)
        n += (size_t)snprintf(t + n, cap - n,
                              "%.6f T20 i 3 %u %d 200 -8000 %d -5 3 0 0 0 %d\n%.6f T20 POSE 0 0 0 1 0 0 0\n",
                              1.0 + 0.001 * i, 48000u * (unsigned)i, i % 300, -i % 200, i & 255,
                              1.0005 + 0.001 * i);
    *len = n;
    return t;
}

static int group_setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    snprintf(f->dir, sizeof f->dir, "/tmp/test_replay_source.XXXXXX");
    if (!mkdtemp(f->dir))
        return -1;
    snprintf(f->pcap, sizeof f->pcap, "%s/synth.pcap", f->dir);
    snprintf(f->rec, sizeof f->rec, "%s/synth.rec", f->dir);
    synth_options o = {.seed = 3, .profile = SYNTH_PROFILE_LOOK_AROUND, .seconds = 0.4,
                       .out_path = f->pcap, .truth_path = ""};
    char err[256];
    if (synth_write_capture(&o, NULL, err, sizeof err) != 0)
        return -1;
    f->pcap_data = slurp(f->pcap, &f->pcap_len);
    f->rec_data = (uint8_t *)rec_text(&f->rec_len);
    *state = f;
    return f->pcap_data && f->pcap_len && f->rec_data ? 0 : -1;
}

static int group_teardown(void **state)
{
    fixture *f = *state;
    char side[160];
    snprintf(side, sizeof side, "%s.usbdevs", f->pcap);
    unlink(side);
    unlink(f->pcap);
    unlink(f->rec);
    unlink(f->path);
    rmdir(f->dir);
    free(f->pcap_data);
    free(f->rec_data);
    free(f);
    return 0;
}

/* gzip of d[0, n) as `members` members one after another. */
static uint8_t *gzip_of(const uint8_t *d, size_t n, int members, size_t *out_len)
{
    size_t cap = compressBound((uLong)n) + 64 * (size_t)members, len = 0;
    uint8_t *out = malloc(cap);
    for (int m = 0; m < members; m++) {
        size_t a = n * (size_t)m / (size_t)members, b = n * (size_t)(m + 1) / (size_t)members;
        z_stream zs = {0};
        assert_int_equal(deflateInit2(&zs, 6, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY),
                         Z_OK);
        zs.next_in = (Bytef *)d + a;
        zs.avail_in = (uInt)(b - a);
        zs.next_out = out + len;
        zs.avail_out = (uInt)(cap - len);
        assert_int_equal(deflate(&zs, Z_FINISH), Z_STREAM_END);
        len = cap - zs.avail_out;
        deflateEnd(&zs);
    }
    *out_len = len;
    return out;
}

/* What a replay hands out, in a form two replays can be compared by. */
typedef struct trace {
    hmd_result open, last;
    char error[TRANSPORT_ERROR_MAX];
    uint32_t reports, features;
    uint64_t hash;        /* of every report's bytes, length, record, relative arrival */
    double progress;
} trace;

static void mix(uint64_t *h, const void *p, size_t n)
{
    const uint8_t *b = p;
    for (size_t i = 0; i < n; i++)
        *h = (*h ^ b[i]) * 1099511628211ull;
}

static trace run(const char *path, const void *data, size_t size)
{
    trace tr = {.hash = 14695981039346656037ull};
    transport_open_info info = {.path = path, .data = data, .size = size, .usb_bus = 1,
                                .usb_devnum = 5, .pacing = HMD_PACING_FAST};
    transport *t = NULL;
    tr.open = transport_open_replay(&info, &t, tr.error);
    if (tr.open != HMD_SUCCESS) {
        assert_null(t);
        return tr;
    }
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t n;
    for (uint8_t id = 0x10;; id = 0x11) { /* the config read, as vive_config_read starts it */
        if (transport_get_feature(t, id, buf, sizeof buf, &n) != HMD_SUCCESS || n < 2 ||
            (id == 0x11 && buf[1] == 0) || ++tr.features > 400)
            break;
        mix(&tr.hash, buf, n);
    }
    int64_t at, a0 = 0;
    while ((tr.last = transport_read_input(t, 0, buf, sizeof buf, &n, &at)) >= 0 ||
           tr.last == HMD_ERROR_BAD_LINE) {
        if (tr.last == HMD_END_OF_STREAM)
            break;
        if (tr.last != HMD_SUCCESS)
            continue;
        if (!tr.reports++)
            a0 = at;
        int64_t rel = at - a0;
        mix(&tr.hash, buf, n);
        mix(&tr.hash, &rel, sizeof rel);
        mix(&tr.hash, &t->record, sizeof t->record);
    }
    if (tr.last < 0)
        snprintf(tr.error, sizeof tr.error, "%s", t->error);
    tr.progress = t->progress;
    transport_close(t);
    return tr;
}

/* The same bytes from a file and from a buffer: the same trace. */
static trace same_both_ways(fixture *f, const char *name, const uint8_t *d, size_t n)
{
    snprintf(f->path, sizeof f->path, "%s/%s", f->dir, name);
    FILE *fp = fopen(f->path, "wb");
    assert_non_null(fp);
    assert_int_equal(n ? fwrite(d, 1, n, fp) : 0, n);
    assert_int_equal(fclose(fp), 0);
    trace a = run(f->path, NULL, 0), b = run(f->path, n ? d : (const uint8_t *)"", n);
    if (a.open != b.open || a.last != b.last || a.hash != b.hash || strcmp(a.error, b.error))
        print_error("%s: file open %d last %d %u reports '%s'; buffer open %d last %d %u "
                    "reports '%s'\n",
                    name, a.open, a.last, a.reports, a.error, b.open, b.last, b.reports, b.error);
    assert_int_equal(a.open, b.open);
    assert_int_equal(a.last, b.last);
    assert_int_equal(a.reports, b.reports);
    assert_int_equal(a.features, b.features);
    assert_true(a.hash == b.hash);
    assert_string_equal(a.error, b.error);
    if (a.open == HMD_SUCCESS && a.last == HMD_END_OF_STREAM) {
        assert_true(a.progress == 1.0);
        assert_true(b.progress == 1.0);
    }
    unlink(f->path);
    return a;
}

static void check_variants(fixture *f, const char *stem, const uint8_t *d, size_t n,
                           uint32_t min_reports)
{
    char name[64];
    snprintf(name, sizeof name, "%s.plain", stem);
    trace plain = same_both_ways(f, name, d, n);
    assert_int_equal(plain.open, HMD_SUCCESS);
    assert_int_equal(plain.last, HMD_END_OF_STREAM);
    assert_true(plain.reports >= min_reports);

    size_t zn;
    uint8_t *z = gzip_of(d, n, 1, &zn);
    snprintf(name, sizeof name, "%s.gz", stem);
    trace gz = same_both_ways(f, name, z, zn);
    assert_int_equal(gz.last, HMD_END_OF_STREAM);
    assert_true(gz.hash == plain.hash);
    free(z);

    /* Three members are one stream; bytes after the last are ignored. */
    z = gzip_of(d, n, 3, &zn);
    uint8_t *zt = realloc(z, zn + 5);
    assert_non_null(zt);
    z = zt;
    snprintf(name, sizeof name, "%s.3.gz", stem);
    assert_true(same_both_ways(f, name, z, zn).hash == plain.hash);
    memcpy(z + zn, "junk\n", 5);
    snprintf(name, sizeof name, "%s.junk.gz", stem);
    assert_true(same_both_ways(f, name, z, zn + 5).hash == plain.hash);

    /* Cut short: fewer reports, then TRUNCATED (both say where). */
    snprintf(name, sizeof name, "%s.cut.gz", stem);
    trace cut = same_both_ways(f, name, z, zn - 40);
    assert_int_equal(cut.last, HMD_ERROR_TRUNCATED);
    assert_non_null(strstr(cut.error, "ends early"));
    assert_true(cut.reports < plain.reports);

    /* A flipped byte in the middle of the deflate data: an error, the same. */
    z[zn / 2] ^= 0x5a;
    snprintf(name, sizeof name, "%s.bad.gz", stem);
    trace bad = same_both_ways(f, name, z, zn);
    assert_true(bad.open < 0 || bad.last < 0 || bad.hash != plain.hash);
    free(z);
}

static void test_pcap_file_and_buffer_agree(void **state)
{
    fixture *f = *state;
    check_variants(f, "synth.pcap", f->pcap_data, f->pcap_len, 300);
}

static void test_rec_file_and_buffer_agree(void **state)
{
    fixture *f = *state;
    check_variants(f, "synth.rec", f->rec_data, f->rec_len, 2000);
}

static void test_open_errors_agree(void **state)
{
    fixture *f = *state;
    assert_int_equal(same_both_ways(f, "empty", NULL, 0).open, HMD_ERROR_FILE_FORMAT);
    static const uint8_t junk[] = "GIF89a, not a capture";
    assert_int_equal(same_both_ways(f, "junk", junk, sizeof junk).open, HMD_ERROR_FILE_FORMAT);
    /* The pcap header alone (bus:dev given: it opens, then ends), then the header cut. */
    assert_int_equal(same_both_ways(f, "header", f->pcap_data, 24).last, HMD_END_OF_STREAM);
    assert_true(same_both_ways(f, "cut-header", f->pcap_data, 10).open < 0);
    static const uint8_t gz_magic_only[] = {0x1f, 0x8b, 0x08};
    assert_true(same_both_ways(f, "gz-head", gz_magic_only, sizeof gz_magic_only).open < 0);
}

/* The source itself: gets splits lines at the buffer's size and across the
 * inflate windows exactly as gzgets does; rewind starts again. */
static void test_source_gets_and_rewind(void **state)
{
    fixture *f = *state;
    size_t zn;
    uint8_t *z = gzip_of(f->rec_data, f->rec_len, 2, &zn);
    snprintf(f->path, sizeof f->path, "%s/lines.gz", f->dir);
    FILE *fp = fopen(f->path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(z, 1, zn, fp), zn);
    assert_int_equal(fclose(fp), 0);
    char err[TRANSPORT_ERROR_MAX];
    transport_replay_src *a = transport_replay_src_open(f->path, NULL, 0, err);
    transport_replay_src *b = transport_replay_src_open(f->path, z, zn, err);
    assert_non_null(a);
    assert_non_null(b);
    for (int pass = 0; pass < 2; pass++) {
        char la[40], lb[40];
        size_t total = 0;
        for (int i = 0;; i++) {
            int cap = 2 + i % 37; /* short buffers cut lines anywhere */
            char *ra = transport_replay_src_gets(a, la, cap);
            char *rb = transport_replay_src_gets(b, lb, cap);
            assert_true((ra == NULL) == (rb == NULL));
            if (!ra)
                break;
            assert_string_equal(la, lb);
            total += strlen(la);
        }
        assert_int_equal(total, f->rec_len);
        int zerr = -1;
        transport_replay_src_error(b, &zerr);
        assert_int_equal(zerr, Z_OK);
        assert_true(transport_replay_src_progress(b) == 1.0);
        assert_int_equal(transport_replay_src_rewind(a), 0);
        assert_int_equal(transport_replay_src_rewind(b), 0);
        assert_true(transport_replay_src_progress(b) == 0.0);
    }
    transport_replay_src_close(a);
    transport_replay_src_close(b);
    unlink(f->path);
    free(z);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pcap_file_and_buffer_agree),
        cmocka_unit_test(test_rec_file_and_buffer_agree),
        cmocka_unit_test(test_open_errors_agree),
        cmocka_unit_test(test_source_gets_and_rewind),
    };
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
