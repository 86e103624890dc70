/*
 * Tests of driver/transport: the replay backends, fed small captures built
 * here byte by byte (pcap and pcapng, both usbmon link types, both byte
 * orders, both timestamp precisions, gzip), hand-written libsurvive lines,
 * the real captures when HMD_CAPTURES points at them, and the live backend's
 * no-headset path.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <ftw.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <zlib.h>

#include "transport/replay_internal.h"
#include "transport/transport.h"

/* ---- byte buffers ------------------------------------------------------ */

typedef struct bytes {
    uint8_t *p;
    size_t n, cap;
} bytes;

static void put(bytes *b, const void *d, size_t n)
{
    if (b->n + n > b->cap) {
        b->cap = (b->n + n) * 2 + 256;
        b->p = realloc(b->p, b->cap);
        assert_non_null(b->p);
    }
    if (n)
        memcpy(b->p + b->n, d, n);
    b->n += n;
}

static void put_uint(bytes *b, uint64_t v, int n, int big)
{
    uint8_t t[8];
    for (int i = 0; i < n; i++)
        t[big ? n - 1 - i : i] = (uint8_t)(v >> (8 * i));
    put(b, t, (size_t)n);
}

static void put_zeros(bytes *b, size_t n)
{
    static const uint8_t z[64];
    while (n) {
        size_t k = n < sizeof z ? n : sizeof z;
        put(b, z, k);
        n -= k;
    }
}

/* ---- the temp dir ------------------------------------------------------ */

typedef struct fixture {
    char dir[64];
    char path[256];
} fixture;

static int group_setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    snprintf(f->dir, sizeof f->dir, "/tmp/test_transport.XXXXXX");
    if (!mkdtemp(f->dir))
        return -1;
    *state = f;
    return 0;
}

static int rm_entry(const char *p, const struct stat *st, int type, struct FTW *ftw)
{
    (void)st, (void)type, (void)ftw;
    return remove(p);
}

static int group_teardown(void **state)
{
    fixture *f = *state;
    nftw(f->dir, rm_entry, 8, FTW_DEPTH | FTW_PHYS);
    free(f);
    return 0;
}

static const char *write_file(void **state, const char *name, const void *d, size_t n)
{
    fixture *f = *state;
    snprintf(f->path, sizeof f->path, "%s/%s", f->dir, name);
    FILE *fp = fopen(f->path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(d, 1, n, fp), n);
    assert_int_equal(fclose(fp), 0);
    return f->path;
}

static const char *write_gz(void **state, const char *name, const void *d, size_t n)
{
    fixture *f = *state;
    snprintf(f->path, sizeof f->path, "%s/%s", f->dir, name);
    gzFile gz = gzopen(f->path, "wb");
    assert_non_null(gz);
    assert_int_equal(gzwrite(gz, d, (unsigned)n), (int)n);
    assert_int_equal(gzclose(gz), Z_OK);
    return f->path;
}

/* ---- building usbmon captures ----------------------------------------- */

typedef struct cap_opts {
    int link;           /* 189 or 220 */
    int file_big;       /* pcap file written big-endian */
    int hdr_swapped;    /* usbmon headers in the other order than the file */
    int nano;           /* ns timestamps */
    int pcapng;
    uint32_t snaplen;   /* 0 = 65535 */
} cap_opts;

typedef struct capture {
    bytes b;
    cap_opts o;
} capture;

static void cap_begin(capture *c, cap_opts o)
{
    memset(c, 0, sizeof *c);
    if (!o.link)
        o.link = 220;
    if (!o.snaplen)
        o.snaplen = 65535;
    c->o = o;
    int big = o.file_big;
    if (o.pcapng) {
        put_uint(&c->b, 0x0A0D0D0A, 4, 0); /* SHB */
        put_uint(&c->b, 28, 4, 0);
        put_uint(&c->b, 0x1A2B3C4D, 4, 0);
        put_uint(&c->b, 1, 2, 0);
        put_uint(&c->b, 0, 2, 0);
        put_uint(&c->b, UINT64_MAX, 8, 0);
        put_uint(&c->b, 28, 4, 0);
        uint32_t idb_len = 20 + (o.nano ? 8 : 0) + 4;
        put_uint(&c->b, 1, 4, 0); /* IDB */
        put_uint(&c->b, idb_len, 4, 0);
        put_uint(&c->b, (uint64_t)o.link, 2, 0);
        put_uint(&c->b, 0, 2, 0);
        put_uint(&c->b, o.snaplen, 4, 0);
        if (o.nano) { /* if_tsresol = 10^-9 */
            put_uint(&c->b, 9, 2, 0);
            put_uint(&c->b, 1, 2, 0);
            put_uint(&c->b, 9, 1, 0);
            put_zeros(&c->b, 3);
        }
        put_uint(&c->b, 0, 4, 0); /* opt_endofopt */
        put_uint(&c->b, idb_len, 4, 0);
        return;
    }
    put_uint(&c->b, o.nano ? 0xa1b23c4d : 0xa1b2c3d4, 4, big);
    put_uint(&c->b, 2, 2, big);
    put_uint(&c->b, 4, 2, big);
    put_uint(&c->b, 0, 4, big);
    put_uint(&c->b, 0, 4, big);
    put_uint(&c->b, o.snaplen, 4, big);
    put_uint(&c->b, (uint64_t)o.link, 4, big);
}

/* A pcapng block libpcap does not know: it must be skipped. */
static void cap_unknown_block(capture *c)
{
    put_uint(&c->b, 0x00000BAD, 4, 0);
    put_uint(&c->b, 20, 4, 0);
    put_uint(&c->b, 0xdeadbeef, 4, 0);
    put_uint(&c->b, 0x12345678, 4, 0);
    put_uint(&c->b, 20, 4, 0);
}

/* Record framing only: incl and orig as given, body as given. */
static void cap_raw(capture *c, int64_t ts_ns, const uint8_t *body, size_t body_len,
                    uint32_t incl, uint32_t orig)
{
    int big = c->o.file_big;
    if (c->o.pcapng) {
        uint64_t units = c->o.nano ? (uint64_t)ts_ns : (uint64_t)ts_ns / 1000;
        size_t pad = (4 - body_len % 4) % 4;
        uint32_t total = (uint32_t)(28 + body_len + pad + 4);
        put_uint(&c->b, 6, 4, 0);
        put_uint(&c->b, total, 4, 0);
        put_uint(&c->b, 0, 4, 0);
        put_uint(&c->b, units >> 32, 4, 0);
        put_uint(&c->b, units & 0xffffffffu, 4, 0);
        put_uint(&c->b, incl, 4, 0);
        put_uint(&c->b, orig, 4, 0);
        put(&c->b, body, body_len);
        put_zeros(&c->b, pad);
        put_uint(&c->b, total, 4, 0);
        return;
    }
    put_uint(&c->b, (uint64_t)(ts_ns / 1000000000), 4, big);
    put_uint(&c->b, (uint64_t)(c->o.nano ? ts_ns % 1000000000 : ts_ns % 1000000000 / 1000), 4,
             big);
    put_uint(&c->b, incl, 4, big);
    put_uint(&c->b, orig, 4, big);
    put(&c->b, body, body_len);
}

typedef struct urb_spec {
    int64_t ts_ns;
    uint64_t urb;
    char type;
    uint8_t xfer, ep, dev;
    uint16_t bus;
    int32_t status;
    const uint8_t *setup;  /* NULL: no setup (flag_setup '-') */
    const uint8_t *data;
    uint32_t data_len;     /* bytes in the header's len_cap */
    uint32_t length;       /* urb length; 0 = data_len */
    uint32_t captured;     /* bytes of data in the record; 0 = data_len */
} urb_spec;

static void cap_urb(capture *c, const urb_spec *u)
{
    size_t hlen = c->o.link == 189 ? 48 : 64;
    int big = c->o.file_big ^ c->o.hdr_swapped;
    bytes h = {0};
    put_uint(&h, u->urb, 8, big);
    uint8_t b4[4] = {(uint8_t)u->type, u->xfer, u->ep, u->dev};
    put(&h, b4, 4);
    put_uint(&h, u->bus, 2, big);
    uint8_t flags[2] = {u->setup ? 0 : '-', u->data_len ? 0 : '>'};
    put(&h, flags, 2);
    put_uint(&h, (uint64_t)(u->ts_ns / 1000000000), 8, big);
    put_uint(&h, (uint64_t)(u->ts_ns % 1000000000 / 1000), 4, big);
    put_uint(&h, (uint32_t)u->status, 4, big);
    put_uint(&h, u->length ? u->length : u->data_len, 4, big);
    put_uint(&h, u->data_len, 4, big);
    if (u->setup)
        put(&h, u->setup, 8);
    else
        put_zeros(&h, 8);
    if (hlen == 64)
        put_zeros(&h, 16);
    uint32_t captured = u->captured ? u->captured : u->data_len;
    put(&h, u->data, captured);
    cap_raw(c, u->ts_ns, h.p, h.n, (uint32_t)h.n, (uint32_t)(hlen + u->data_len));
    free(h.p);
}

static void imu_report(uint8_t r[52], uint8_t seq)
{
    memset(r, 0, 52);
    r[0] = 0x20;
    for (int s = 0; s < 3; s++)
        r[1 + 17 * s + 16] = (uint8_t)(seq - s);
}

static void cap_input(capture *c, int64_t ts_ns, uint16_t bus, uint8_t dev, uint8_t ep,
                      const uint8_t *d, uint32_t n)
{
    static uint64_t urb = 0x1000;
    urb_spec s = {.ts_ns = ts_ns, .urb = urb++, .type = 'C', .xfer = 1, .ep = ep, .dev = dev,
                  .bus = bus, .data = d, .data_len = n};
    cap_urb(c, &s);
}

static void cap_get_feature(capture *c, int64_t ts_ns, uint16_t bus, uint8_t dev, uint64_t urb,
                            uint8_t id, const uint8_t *reply, uint32_t n)
{
    uint8_t setup[8] = {0xa1, 0x01, id, 0x03, 0, 0, 64, 0};
    urb_spec s = {.ts_ns = ts_ns, .urb = urb, .type = 'S', .xfer = 2, .ep = 0x80, .dev = dev,
                  .bus = bus, .setup = setup, .length = 64};
    cap_urb(c, &s);
    urb_spec done = {.ts_ns = ts_ns + 100000, .urb = urb, .type = 'C', .xfer = 2, .ep = 0x80,
                     .dev = dev, .bus = bus, .data = reply, .data_len = n};
    cap_urb(c, &done);
}

static const char *cap_write(void **state, capture *c, const char *name)
{
    const char *p = write_file(state, name, c->b.p, c->b.n);
    free(c->b.p);
    c->b.p = NULL;
    return p;
}

static transport *open_ok(const char *path, int bus, int dev)
{
    transport_open_info info = {.path = path, .usb_bus = bus, .usb_devnum = dev};
    transport *t = NULL;
    char err[TRANSPORT_ERROR_MAX];
    hmd_result r = transport_open_replay(&info, &t, err);
    if (r != HMD_SUCCESS)
        print_error("open %s: %d %s\n", path, r, err);
    assert_int_equal(r, HMD_SUCCESS);
    assert_non_null(t);
    return t;
}

static hmd_result open_fails(const char *path, char *err)
{
    transport_open_info info = {.path = path};
    transport *t = (transport *)1;
    hmd_result r = transport_open_replay(&info, &t, err);
    assert_null(t);
    assert_true(r < 0);
    assert_true(strlen(err) > 0);
    return r;
}

/* ---- the table --------------------------------------------------------- */

static void test_usb_ids(void **state)
{
    (void)state;
    assert_int_equal(transport_usb_id_find(0x28de, 0x2000)->role, TRANSPORT_ROLE_SENSORS);
    assert_int_equal(transport_usb_id_find(0x28de, 0x2300)->role, TRANSPORT_ROLE_SENSORS);
    assert_int_equal(transport_usb_id_find(0x0bb4, 0x2c87)->role, TRANSPORT_ROLE_MAINBOARD);
    assert_int_equal(transport_usb_id_find(0x0bb4, 0x0309)->role, TRANSPORT_ROLE_MAINBOARD);
    assert_int_equal(transport_usb_id_find(0x28de, 0x2101)->role, TRANSPORT_ROLE_IGNORE);
    assert_int_equal(transport_usb_id_find(0x28de, 0x2102)->role, TRANSPORT_ROLE_IGNORE);
    assert_null(transport_usb_id_find(0x1234, 0x5678));
    assert_int_equal(transport_usb_id_count, 6);
}

/* ---- one capture, every encoding --------------------------------------- */

/* Headset on bus 1 dev 5: a config read whose second 0x11 reply comes after
 * the first IMU reports, a stray completion, light capture on ep 0x82, an
 * interrupt submission ('S', ignored) and a cut report. */
static void build_basic(capture *c, cap_opts o)
{
    cap_begin(c, o);
    uint8_t f10[64] = {0x10, 0xaa}, c1[64] = {0x11, 3, 'a', 'b', 'c'}, c2[64] = {0x11, 0};
    uint8_t stray[64] = {0x11, 9};
    uint8_t r[52];
    const int64_t t0 = 1600000000LL * 1000000000 + 250000000; /* a real epoch, .25 s */
    cap_get_feature(c, t0, 1, 5, 0xffff8000a0000001ull, 0x10, f10, 64);
    cap_get_feature(c, t0 + 1000000, 1, 5, 0xffff8000a0000002ull, 0x11, c1, 64);
    urb_spec st = {.ts_ns = t0 + 1500000, .urb = 0x42, .type = 'C', .xfer = 2, .ep = 0x80,
                   .dev = 5, .bus = 1, .data = stray, .data_len = 64};
    cap_urb(c, &st);
    urb_spec sub = {.ts_ns = t0 + 1600000, .urb = 0x43, .type = 'S', .xfer = 1, .ep = 0x81,
                    .dev = 5, .bus = 1, .length = 64};
    cap_urb(c, &sub);
    /* ns captures get a sub-microsecond offset to prove the precision. */
    int64_t sub_us = o.nano ? 1500 : 0;
    imu_report(r, 10);
    cap_input(c, t0 + 2000000 + sub_us, 1, 5, 0x81, r, 52);
    uint8_t lc[64] = {0x25};
    cap_input(c, t0 + 2500000, 1, 5, 0x82, lc, 64);
    imu_report(r, 11);
    cap_input(c, t0 + 3000000, 1, 5, 0x81, r, 52);
    cap_get_feature(c, t0 + 3200000, 1, 5, 0xffff8000a0000003ull, 0x11, c2, 64);
    /* A cut report: the device sent 52 bytes, usbmon kept 30. */
    imu_report(r, 12);
    urb_spec cut = {.ts_ns = t0 + 4000000, .urb = 0x44, .type = 'C', .xfer = 1, .ep = 0x81,
                    .dev = 5, .bus = 1, .data = r, .data_len = 30, .length = 52};
    cap_urb(c, &cut);
    /* An OUT completion and a failed IN one: not input reports. */
    cap_input(c, t0 + 4500000, 1, 5, 0x01, r, 52);
    urb_spec fail = {.ts_ns = t0 + 4600000, .urb = 0x45, .type = 'C', .xfer = 1, .ep = 0x81,
                     .dev = 5, .bus = 1, .status = -71};
    cap_urb(c, &fail);
    imu_report(r, 13);
    cap_input(c, t0 + 5000000, 1, 5, 0x81, r, 52);
}

static void check_basic(transport *t, int nano)
{
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t n = 0;
    int64_t at = 0;
    assert_int_equal(t->usb_bus, 1);
    assert_int_equal(t->usb_devnum, 5);
    /* The config read first, as the protocol code does it. */
    assert_int_equal(transport_get_feature(t, 0x10, buf, sizeof buf, &n), HMD_SUCCESS);
    assert_int_equal(n, 64);
    assert_int_equal(buf[0], 0x10);
    assert_int_equal(buf[1], 0xaa);
    assert_int_equal(transport_get_feature(t, 0x11, buf, sizeof buf, &n), HMD_SUCCESS);
    assert_int_equal(buf[1], 3);
    assert_memory_equal(buf + 2, "abc", 3);
    /* The second chunk lies after two input reports: read ahead. The stray
     * completion (urb 0x42, no submission) must not be served. */
    assert_int_equal(transport_get_feature(t, 0x11, buf, sizeof buf, &n), HMD_SUCCESS);
    assert_int_equal(buf[1], 0);
    assert_int_equal(transport_get_feature(t, 0x11, buf, sizeof buf, &n), HMD_ERROR_UNSUPPORTED);
    assert_non_null(strstr(t->error, "0x11"));
    assert_int_equal(transport_get_feature(t, 0x01, buf, sizeof buf, &n), HMD_ERROR_UNSUPPORTED);

    /* Nothing read ahead was lost. */
    int64_t a0;
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &a0), HMD_SUCCESS);
    assert_int_equal(n, 52);
    assert_int_equal(buf[0], 0x20);
    assert_int_equal(buf[17], 10);
    uint64_t rec0 = t->record;
    assert_int_equal(rec0, 7); /* 2 feature reads (4) + stray + submission + this */
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(buf[0], 0x25);
    assert_int_equal(n, 64);
    assert_int_equal(at - a0, 500000 - (nano ? 1500 : 0));
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(buf[17], 11);
    assert_int_equal(at - a0, 1000000 - (nano ? 1500 : 0));
    assert_int_equal(t->record, rec0 + 2);
    /* Cut: delivered as captured. */
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(n, 30);
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(n, 52);
    assert_int_equal(buf[17], 13);
    assert_int_equal(at - a0, 3000000 - (nano ? 1500 : 0));
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_END_OF_STREAM);
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_END_OF_STREAM);
    assert_true(t->progress == 1.0);
    uint8_t set[2] = {0x04, 1};
    assert_int_equal(transport_send_feature(t, set, sizeof set), HMD_SUCCESS);
}

static void test_pcap_encodings(void **state)
{
    for (int link = 0; link < 2; link++)
        for (int file_big = 0; file_big < 2; file_big++)
            for (int swapped = 0; swapped < 2; swapped++)
                for (int nano = 0; nano < 2; nano++) {
                    cap_opts o = {.link = link ? 220 : 189, .file_big = file_big,
                                  .hdr_swapped = swapped, .nano = nano};
                    capture c;
                    build_basic(&c, o);
                    const char *p = cap_write(state, &c, "basic.pcap");
                    print_message("link %d, file %s-endian, headers %s, %s\n", o.link,
                                  file_big ? "big" : "little", swapped ? "swapped" : "as file",
                                  nano ? "ns" : "us");
                    transport *t = open_ok(p, 0, 0);
                    check_basic(t, nano);
                    transport_close(t);
                }
}

static void test_pcapng(void **state)
{
    for (int nano = 0; nano < 2; nano++)
        for (int link = 0; link < 2; link++) {
            cap_opts o = {.link = link ? 220 : 189, .nano = nano, .pcapng = 1};
            capture c;
            build_basic(&c, o);
            cap_unknown_block(&c);
            uint8_t r[52];
            imu_report(r, 14);
            cap_input(&c, 1600000000LL * 1000000000 + 256000000, 1, 5, 0x81, r, 52);
            const char *p = cap_write(state, &c, "basic.pcapng");
            transport *t = open_ok(p, 0, 0);
            uint8_t buf[64];
            size_t n;
            int64_t at;
            int count = 0, last = 0;
            while (transport_read_input(t, 0, buf, sizeof buf, &n, &at) == HMD_SUCCESS)
                if (buf[0] == 0x20 && n == 52)
                    count++, last = buf[17];
            assert_int_equal(count, 4);
            assert_int_equal(last, 14);
            transport_close(t);
            /* The same checks as pcap, without the trailing record. */
            build_basic(&c, o);
            p = cap_write(state, &c, "basic2.pcapng");
            t = open_ok(p, 0, 0);
            check_basic(t, nano);
            transport_close(t);
        }
}

static void test_gzip(void **state)
{
    capture c;
    build_basic(&c, (cap_opts){.link = 220});
    const char *p = write_gz(state, "basic.pcap.gz", c.b.p, c.b.n);
    transport *t = open_ok(p, 0, 0);
    check_basic(t, 0);
    transport_close(t);

    /* Cut the compressed file short: an error, never a crash or a hang. */
    bytes z = {0};
    FILE *fp = fopen(p, "rb");
    assert_non_null(fp);
    uint8_t tmp[4096];
    size_t k;
    while ((k = fread(tmp, 1, sizeof tmp, fp)) > 0)
        put(&z, tmp, k);
    fclose(fp);
    p = write_file(state, "cut.pcap.gz", z.p, z.n * 2 / 3);
    transport_open_info info = {.path = p, .usb_bus = 1, .usb_devnum = 5};
    transport *tc = NULL;
    char err[TRANSPORT_ERROR_MAX];
    hmd_result r = transport_open_replay(&info, &tc, err);
    if (r == HMD_SUCCESS) {
        uint8_t buf[64];
        size_t n;
        int64_t at;
        while ((r = transport_read_input(tc, 0, buf, sizeof buf, &n, &at)) == HMD_SUCCESS)
            ;
        print_message("cut gzip: %d %s\n", r, tc->error);
        assert_int_equal(r, HMD_ERROR_TRUNCATED);
        assert_non_null(strstr(tc->error, "record"));
        assert_non_null(strstr(tc->error, "compressed data ends early"));
        transport_close(tc);
    } else {
        assert_true(r == HMD_ERROR_TRUNCATED || r == HMD_ERROR_IO);
    }
    free(z.p);
    free(c.b.p);
}

/* ---- bad files ---------------------------------------------------------- */

static void test_bad_files(void **state)
{
    char err[TRANSPORT_ERROR_MAX];
    fixture *f = *state;
    char missing[300];
    snprintf(missing, sizeof missing, "%s/does-not-exist.pcap", f->dir);
    assert_int_equal(open_fails(missing, err), HMD_ERROR_IO);
    assert_non_null(strstr(err, "No such file"));

    assert_int_equal(open_fails(write_file(state, "empty.pcap", "", 0), err),
                     HMD_ERROR_FILE_FORMAT);
    assert_non_null(strstr(err, "empty file"));

    static const uint8_t junk[] = {0xde, 0xad, 0xbe, 0xef, 1, 2, 3, 4, 5, 6, 7, 8};
    assert_int_equal(open_fails(write_file(state, "junk.pcap", junk, sizeof junk), err),
                     HMD_ERROR_FILE_FORMAT);
    assert_int_equal(open_fails(write_gz(state, "junk.pcap.gz", junk, sizeof junk), err),
                     HMD_ERROR_FILE_FORMAT);
    assert_non_null(strstr(err, "gunzip"));

    /* A pcap header alone, cut in the middle. */
    capture c;
    cap_begin(&c, (cap_opts){.link = 220});
    assert_true(open_fails(write_file(state, "half.pcap", c.b.p, 12), err) < 0);
    free(c.b.p);

    /* Ethernet is not usbmon. */
    cap_begin(&c, (cap_opts){.link = 1});
    c.o.link = 220;
    uint8_t r[52];
    imu_report(r, 1);
    cap_input(&c, 0, 1, 5, 0x81, r, 52);
    assert_int_equal(open_fails(cap_write(state, &c, "ether.pcap"), err),
                     HMD_ERROR_UNSUPPORTED_LINK_TYPE);
    assert_non_null(strstr(err, "link type 1"));
}

static void drain(transport *t, hmd_result *last, int *reports)
{
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t n;
    int64_t at;
    *reports = 0;
    while ((*last = transport_read_input(t, 0, buf, sizeof buf, &n, &at)) == HMD_SUCCESS)
        (*reports)++;
}

static void test_truncated_file(void **state)
{
    capture c;
    build_basic(&c, (cap_opts){.link = 220});
    size_t whole = c.b.n;
    /* Cut 20 bytes into the last record's 64 + 52 bytes. */
    const char *p = write_file(state, "cut.pcap", c.b.p, whole - 96);
    free(c.b.p);
    transport *t = open_ok(p, 1, 5);
    hmd_result last;
    int reports;
    drain(t, &last, &reports);
    assert_int_equal(reports, 4); /* all before the cut */
    assert_int_equal(last, HMD_ERROR_TRUNCATED);
    print_message("%s\n", t->error);
    assert_non_null(strstr(t->error, "record 15 is truncated"));
    assert_int_equal(t->record, 15);
    transport_close(t);
}

static void test_record_too_long(void **state)
{
    capture c;
    cap_begin(&c, (cap_opts){.link = 220, .snaplen = 256});
    uint8_t r[52];
    imu_report(r, 1);
    cap_input(&c, 0, 1, 5, 0x81, r, 52);
    /* libpcap refuses a record longer than its maximum before reading it. */
    uint8_t body[64] = {0};
    cap_raw(&c, 1000, body, sizeof body, 300000, 300000);
    const char *p = cap_write(state, &c, "long.pcap");
    transport *t = open_ok(p, 1, 5);
    hmd_result last;
    int reports;
    drain(t, &last, &reports);
    assert_int_equal(reports, 1);
    assert_int_equal(last, HMD_ERROR_RECORD_TOO_LONG);
    assert_non_null(strstr(t->error, "record 2"));
    transport_close(t);
}

/* incl_len < orig_len (snap length reached): the report is delivered cut,
 * and the usbmon header claiming more than was captured is not trusted. */
static void test_snaplen_cut(void **state)
{
    capture c;
    cap_begin(&c, (cap_opts){.link = 220, .snaplen = 64 + 40});
    uint8_t r[52];
    imu_report(r, 1);
    urb_spec s = {.ts_ns = 0, .urb = 1, .type = 'C', .xfer = 1, .ep = 0x81, .dev = 5, .bus = 1,
                  .data = r, .data_len = 52, .captured = 40};
    cap_urb(&c, &s);
    const char *p = cap_write(state, &c, "snap.pcap");
    transport *t = open_ok(p, 1, 5);
    uint8_t buf[64];
    size_t n;
    int64_t at;
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(n, 40);
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_END_OF_STREAM);
    transport_close(t);
}

static void test_small_buffer(void **state)
{
    capture c;
    build_basic(&c, (cap_opts){.link = 189});
    transport *t = open_ok(cap_write(state, &c, "small.pcap"), 0, 0);
    uint8_t buf[52];
    size_t n;
    int64_t at;
    assert_int_equal(transport_read_input(t, 0, buf, 51, &n, &at), HMD_ERROR_SIZE_INSUFFICIENT);
    assert_non_null(strstr(t->error, "52 bytes"));
    assert_int_equal(transport_get_feature(t, 0x10, buf, 10, &n), HMD_ERROR_SIZE_INSUFFICIENT);
    transport_close(t);
}

/* ---- several devices --------------------------------------------------- */

/* bus 1: dev 3 a watchman (config read, 0x23 reports), dev 7 the headset,
 * dev 9 a second headset-like device that only a sidecar can pick; bus 2:
 * dev 7 again (a different device with the same number). */
static void build_multi(capture *c)
{
    cap_begin(c, (cap_opts){.link = 220});
    uint8_t f10[64] = {0x10}, r[52], w[30] = {0x23};
    cap_get_feature(c, 0, 1, 3, 0x100, 0x10, f10, 64);
    for (int i = 0; i < 5; i++) {
        int64_t ts = 1000000 * (i + 1);
        cap_input(c, ts, 1, 3, 0x81, w, 30);
        imu_report(r, (uint8_t)(70 + i));
        cap_input(c, ts + 10, 1, 7, 0x81, r, 52);
        imu_report(r, (uint8_t)(90 + i));
        cap_input(c, ts + 20, 1, 9, 0x81, r, 52);
        imu_report(r, (uint8_t)(20 + i));
        cap_input(c, ts + 30, 2, 7, 0x81, r, 52);
        if (i == 2) {
            f10[1] = 7;
            cap_get_feature(c, ts + 40, 1, 7, 0x200, 0x10, f10, 64);
        }
    }
}

static int first_seq(transport *t, int *count)
{
    uint8_t buf[64];
    size_t n;
    int64_t at;
    int first = -1;
    *count = 0;
    while (transport_read_input(t, 0, buf, sizeof buf, &n, &at) == HMD_SUCCESS) {
        if (first < 0)
            first = n == 52 ? buf[17] : 1000 + buf[0];
        (*count)++;
    }
    return first;
}

static void test_multi_device(void **state)
{
    capture c;
    build_multi(&c);
    const char *p = cap_write(state, &c, "multi.pcap");
    int count;
    transport *t = open_ok(p, 0, 0); /* by traffic */
    assert_int_equal(t->usb_bus, 1);
    assert_int_equal(t->usb_devnum, 7);
    assert_int_equal(t->usb_vid, 0);
    assert_int_equal(first_seq(t, &count), 70);
    assert_int_equal(count, 5);
    transport_close(t);

    t = open_ok(p, 2, 7); /* by bus:dev */
    assert_int_equal(first_seq(t, &count), 20);
    assert_int_equal(count, 5);
    transport_close(t);

    t = open_ok(p, 1, 3); /* the watchman, asked for by number */
    assert_int_equal(first_seq(t, &count), 1000 + 0x23);
    transport_close(t);

    t = open_ok(p, 0, 7); /* bus 0: dev 7 on any bus */
    assert_int_equal(first_seq(t, &count), 70);
    assert_int_equal(count, 10);
    assert_int_equal(t->usb_bus, 1);
    transport_close(t);

    /* A sidecar names the headset; watchman lines and junk do not count. */
    fixture *f = *state;
    char side[300];
    snprintf(side, sizeof side, "%s.usbdevs", p);
    FILE *fp = fopen(side, "w");
    assert_non_null(fp);
    fputs("10462 8449 1 3 WM\nnot a line\n10462 8192 1 9 HMD\n", fp);
    fclose(fp);
    t = open_ok(p, 0, 0);
    assert_int_equal(t->usb_devnum, 9);
    assert_int_equal(t->usb_vid, 0x28de);
    assert_int_equal(t->usb_pid, 0x2000);
    assert_int_equal(first_seq(t, &count), 90);
    transport_close(t);
    /* Given bus:dev wins over the sidecar, which still names its ids. */
    t = open_ok(p, 1, 3);
    assert_int_equal(t->usb_vid, 0x28de);
    assert_int_equal(t->usb_pid, 0x2101);
    transport_close(t);
    unlink(side);
    (void)f;
}

static void test_no_headset(void **state)
{
    capture c;
    cap_begin(&c, (cap_opts){.link = 220});
    uint8_t f10[64] = {0x10}, w[30] = {0x23}, r[52];
    cap_get_feature(&c, 0, 1, 3, 0x100, 0x10, f10, 64);
    for (int i = 0; i < 5; i++)
        cap_input(&c, 1000 * i, 1, 3, 0x81, w, 30);
    /* IMU reports without a config read do not make a headset either. */
    imu_report(r, 1);
    cap_input(&c, 9000, 1, 4, 0x81, r, 52);
    char err[TRANSPORT_ERROR_MAX];
    assert_int_equal(open_fails(cap_write(state, &c, "nohmd.pcap"), err), HMD_ERROR_NO_HEADSET);
    assert_non_null(strstr(err, "no headset found"));
    /* A header and nothing else. */
    cap_begin(&c, (cap_opts){.link = 189, .nano = 1});
    assert_int_equal(open_fails(cap_write(state, &c, "bare.pcap"), err), HMD_ERROR_NO_HEADSET);
}

/* ---- read-ahead that has to give up buffering -------------------------- */

static void test_readahead_cap(void **state)
{
    capture c;
    cap_begin(&c, (cap_opts){.link = 220});
    uint8_t f10[64] = {0x10}, late[64] = {0x05, 0x55}, r[52];
    cap_get_feature(&c, 0, 1, 5, 1, 0x10, f10, 64);
    for (int i = 0; i < 200; i++) {
        imu_report(r, (uint8_t)i);
        cap_input(&c, 1000000 * (i + 1), 1, 5, 0x81, r, 52);
        if (i == 150)
            cap_get_feature(&c, 1000000 * (i + 1) + 10, 1, 5, 2, 0x05, late, 64);
    }
    const char *p = cap_write(state, &c, "ahead.pcap");
    for (int variant = 0; variant < 2; variant++) {
        transport *t = open_ok(p, 0, 0);
        transport_replay_pcap_set_readahead_max(t, 1000); /* a dozen reports */
        uint8_t buf[64];
        size_t n;
        int64_t at, prev = -1;
        int got = 0;
        if (variant == 0) {
            /* Never captured: scans to the end, then the inputs come back. */
            assert_int_equal(transport_get_feature(t, 0x01, buf, sizeof buf, &n),
                             HMD_ERROR_UNSUPPORTED);
        }
        for (;;) {
            hmd_result res = transport_read_input(t, 0, buf, sizeof buf, &n, &at);
            if (res != HMD_SUCCESS) {
                assert_int_equal(res, HMD_END_OF_STREAM);
                break;
            }
            assert_int_equal(buf[17], (uint8_t)got);
            assert_true(at > prev);
            prev = at;
            got++;
            if (variant == 1 && got == 3) {
                assert_int_equal(transport_get_feature(t, 0x05, buf, sizeof buf, &n),
                                 HMD_SUCCESS);
                assert_int_equal(buf[1], 0x55);
                assert_int_equal(transport_get_feature(t, 0x05, buf, sizeof buf, &n),
                                 HMD_ERROR_UNSUPPORTED);
                assert_non_null(strstr(t->error, "no further reply"));
            }
        }
        assert_int_equal(got, 200);
        transport_close(t);
    }
}

/* ---- pacing ------------------------------------------------------------- */

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void test_realtime(void **state)
{
    capture c;
    cap_begin(&c, (cap_opts){.link = 220});
    uint8_t r[52];
    imu_report(r, 1);
    cap_input(&c, 5000000000, 1, 5, 0x81, r, 52);
    imu_report(r, 2);
    cap_input(&c, 5030000000, 1, 5, 0x81, r, 52);
    const char *p = cap_write(state, &c, "rt.pcap");
    transport_open_info info = {.path = p, .usb_bus = 1, .usb_devnum = 5,
                                .pacing = HMD_PACING_REALTIME};
    transport *t = NULL;
    char err[TRANSPORT_ERROR_MAX];
    int64_t before = now_ns();
    assert_int_equal(transport_open_replay(&info, &t, err), HMD_SUCCESS);
    uint8_t buf[64];
    size_t n;
    int64_t at;
    assert_int_equal(transport_read_input(t, 100, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_true(at >= before && at <= now_ns());
    int64_t t1 = now_ns();
    assert_int_equal(transport_read_input(t, 5, buf, sizeof buf, &n, &at), HMD_TIMEOUT);
    assert_true(now_ns() - t1 >= 5000000);
    assert_int_equal(transport_read_input(t, -1, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(buf[17], 2);
    assert_true(now_ns() >= at);
    assert_true(now_ns() - before >= 30000000);
    transport_close(t);
}

/* ---- libsurvive recordings --------------------------------------------- */

static const char hmd_json[] =
    "{ \"device_class\" : \"hmd\", \"device_vid\" : 10462, \"device_pid\" : 8960, "
    "\"model_number\" : \"Utah MP\", \"imu\" : { \"acc_bias\" : [ 0, 0, 0 ] } }";

static void rec_text(bytes *b, int with_hmd)
{
    char line[512];
#define L(...) (snprintf(line, sizeof line, __VA_ARGS__), put(b, line, strlen(line)))
    L("0.001000 INFO LOG Recording\r\n");
    L("0.002000 OPTION v i 100\n");
    L("0.100000 WM0 CONFIG {\"device_class\" : \"controller\", \"model_number\" : \"W\"}\n");
    if (with_hmd)
        L("0.200000 T20 CONFIG  %s \r\n", hmd_json);
    L("0.300000 WM0 i 3 100 1 2 3 4 5 6 0 0 0 7\n");
    for (int i = 0; i < 5; i++) {
        /* line 6 + 2i; the bad line is 9 */
        L("%.6f T20 i 3 %u %d.000000 -2.000000 3.500000 40000 -40000 6 0 0 0 %d\n",
          1.0 + 0.001 * i, 4294967000u + 48000u * (unsigned)i, 100 + i, 254 + i);
        if (i == 1)
            L("1.001500 T20 i 3 1 2 3 4 5 6\n");
        else
            L("%.6f T20 POSE 0 0 0 1 0 0 0\n", 1.0005 + 0.001 * i);
    }
    L("1.010000 T20 DISCONNECT\n");
#undef L
}

static void check_rec(transport *t)
{
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t n;
    int64_t at, a0 = 0;
    assert_int_equal(t->usb_vid, 0x28de);
    assert_int_equal(t->usb_pid, 0x2300);
    /* The config read, synthesised. */
    assert_int_equal(transport_get_feature(t, 0x01, buf, sizeof buf, &n), HMD_ERROR_UNSUPPORTED);
    assert_int_equal(transport_get_feature(t, 0x10, buf, sizeof buf, &n), HMD_SUCCESS);
    assert_int_equal(n, 64);
    assert_int_equal(buf[0], 0x10);
    uint8_t z[16384];
    size_t zl = 0;
    for (;;) {
        assert_int_equal(transport_get_feature(t, 0x11, buf, sizeof buf, &n), HMD_SUCCESS);
        assert_int_equal(n, 64);
        assert_int_equal(buf[0], 0x11);
        assert_true(buf[1] <= 62);
        if (buf[1] == 0)
            break;
        assert_true(zl + buf[1] <= sizeof z);
        memcpy(z + zl, buf + 2, buf[1]);
        zl += buf[1];
    }
    assert_int_equal(transport_get_feature(t, 0x11, buf, sizeof buf, &n), HMD_ERROR_UNSUPPORTED);
    char json[4096];
    uLongf jl = sizeof json - 1;
    assert_int_equal(uncompress((Bytef *)json, &jl, z, zl), Z_OK);
    json[jl] = '\0';
    assert_string_equal(json, hmd_json);

    int good = 0, bad = 0;
    hmd_result r;
    while ((r = transport_read_input(t, 0, buf, sizeof buf, &n, &at)) != HMD_END_OF_STREAM) {
        if (r == HMD_ERROR_BAD_LINE) {
            bad++;
            assert_non_null(strstr(t->error, "small.rec"));
            assert_non_null(strstr(t->error, ": line 9: 'i' has 7 of 12 fields"));
            assert_int_equal(t->record, 9);
            continue;
        }
        assert_int_equal(r, HMD_SUCCESS);
        assert_int_equal(n, 52);
        assert_int_equal(buf[0], 0x20);
        if (!good)
            a0 = at;
        assert_int_equal((at - a0 + 500) / 1000, good * 1000);
        /* slot 0 newest: acc x, acc z rounded, gyro clamped, ticks, seq */
        int16_t ax = (int16_t)(buf[1] | buf[2] << 8), az = (int16_t)(buf[5] | buf[6] << 8);
        int16_t gx = (int16_t)(buf[7] | buf[8] << 8), gy = (int16_t)(buf[9] | buf[10] << 8);
        uint32_t ticks = (uint32_t)buf[13] | (uint32_t)buf[14] << 8 | (uint32_t)buf[15] << 16 |
                         (uint32_t)buf[16] << 24;
        assert_int_equal(ax, 100 + good);
        assert_int_equal(az, 4); /* 3.5 rounds to even */
        assert_int_equal(gx, 32767);
        assert_int_equal(gy, -32768);
        assert_int_equal(ticks, (uint32_t)(4294967000u + 48000u * (unsigned)good));
        assert_int_equal(buf[17], (uint8_t)(254 + good));
        /* slots 1, 2: the samples before (the first report repeats its own). */
        int s1 = good >= 1 ? good - 1 : good, s2 = good >= 2 ? good - 2 : good;
        assert_int_equal(buf[17 + 17], (uint8_t)(254 + s1));
        assert_int_equal(buf[17 + 34], (uint8_t)(254 + s2));
        good++;
    }
    assert_int_equal(good, 5);
    assert_int_equal(bad, 1);
}

static void test_rec(void **state)
{
    bytes b = {0};
    rec_text(&b, 1);
    transport *t = open_ok(write_file(state, "small.rec", b.p, b.n), 0, 0);
    check_rec(t);
    transport_close(t);
    const char *gzp = write_gz(state, "small.rec.gz", b.p, b.n);
    t = open_ok(gzp, 0, 0);
    check_rec(t);
    transport_close(t);
    free(b.p);

    /* A cut .rec.gz: said, at open or while reading, never a silent end. */
    FILE *fp = fopen(gzp, "rb");
    assert_non_null(fp);
    uint8_t zb[4096];
    size_t zn = fread(zb, 1, sizeof zb, fp);
    fclose(fp);
    transport_open_info cinfo = {.path = write_file(state, "cut.rec.gz", zb, zn - 20)};
    char cerr[TRANSPORT_ERROR_MAX];
    hmd_result cr = transport_open_replay(&cinfo, &t, cerr);
    if (cr == HMD_SUCCESS) {
        int reports;
        drain(t, &cr, &reports);
        while (cr == HMD_ERROR_BAD_LINE)
            drain(t, &cr, &reports);
        snprintf(cerr, sizeof cerr, "%s", t->error);
        transport_close(t);
    }
    print_message("cut rec: %d %s\n", cr, cerr);
    assert_int_equal(cr, HMD_ERROR_TRUNCATED);
    assert_non_null(strstr(cerr, "compressed data ends early"));

    /* No hmd class: the first device with CONFIG and IMU lines. */
    b = (bytes){0};
    rec_text(&b, 0);
    t = open_ok(write_file(state, "nohmdclass.rec", b.p, b.n), 0, 0);
    uint8_t buf[64];
    size_t n;
    int64_t at;
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(buf[17], 7);
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_END_OF_STREAM);
    transport_close(t);
    free(b.p);

    /* IMU lines before the CONFIG still count for the fallback. */
    static const char late[] = "0.1 X1 i 3 1 2 3 4 5 6 7 8 9 10 11\n"
                               "0.2 X1 CONFIG {\"model_number\" : \"late\"}\n"
                               "0.3 X1 i 3 1 2 3 4 5 6 7 8 9 10 12\n";
    t = open_ok(write_file(state, "late.rec", late, sizeof late - 1), 0, 0);
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(buf[17], 11);
    assert_int_equal(t->record, 1);
    assert_int_equal(transport_read_input(t, 0, buf, sizeof buf, &n, &at), HMD_SUCCESS);
    assert_int_equal(buf[17], 12);
    assert_int_equal(buf[34], 11);
    assert_int_equal(t->usb_vid, 0);
    transport_close(t);

    /* A fallback's USB ids come from its CONFIG, read when the line was
     * first seen (the JSON is parsed once). */
    static const char ids[] = "0.1 X2 CONFIG {\"device_vid\" : 10462, \"device_pid\" : 8963}\n"
                              "0.2 X2 i 3 1 2 3 4 5 6 7 8 9 10 11\n";
    t = open_ok(write_file(state, "ids.rec", ids, sizeof ids - 1), 0, 0);
    assert_int_equal(t->usb_vid, 0x28de);
    assert_int_equal(t->usb_pid, 0x2303);
    transport_close(t);

    static const char none[] = "0.1 INFO LOG hello\n0.2 WM0 i 3 1 2 3 4 5 6 7 8 9 10\n";
    char err[TRANSPORT_ERROR_MAX];
    assert_int_equal(open_fails(write_file(state, "none.rec", none, sizeof none - 1), err),
                     HMD_ERROR_NO_HEADSET);
    assert_non_null(strstr(err, "no headset found"));
}

/* ---- real captures ------------------------------------------------------ */

static const char *capture_path(char *buf, size_t cap, const char *name)
{
    const char *dir = getenv("HMD_CAPTURES");
    if (!dir || !*dir)
        dir = "../shared/captures";
    snprintf(buf, cap, "%s/%s", dir, name);
    if (access(buf, R_OK) != 0) {
        print_message("captures not found at %s: skipping\n", buf);
        return NULL;
    }
    return buf;
}

static void config_read(transport *t, const char *want)
{
    uint8_t buf[64], z[16384];
    size_t n, zl = 0;
    assert_int_equal(transport_get_feature(t, 0x10, buf, sizeof buf, &n), HMD_SUCCESS);
    assert_int_equal(buf[0], 0x10);
    for (;;) {
        assert_int_equal(transport_get_feature(t, 0x11, buf, sizeof buf, &n), HMD_SUCCESS);
        assert_int_equal(buf[0], 0x11);
        assert_true(n >= 2 && buf[1] <= 62 && (size_t)buf[1] + 2 <= n);
        if (buf[1] == 0)
            break;
        assert_true(zl + buf[1] <= sizeof z);
        memcpy(z + zl, buf + 2, buf[1]);
        zl += buf[1];
    }
    static char json[65537];
    uLongf jl = sizeof json - 1;
    assert_int_equal(uncompress((Bytef *)json, &jl, z, zl), Z_OK);
    json[jl] = '\0';
    assert_non_null(strstr(json, want));
}

static void test_real_vive(void **state)
{
    char p[512];
    if (!capture_path(p, sizeof p, "vive_cal.pcap.gz")) {
        skip();
        return;
    }
    transport *t = open_ok(p, 0, 0);
    assert_int_equal(t->usb_bus, 1);
    assert_int_equal(t->usb_devnum, 62);
    assert_int_equal(t->usb_vid, 0x28de);
    assert_int_equal(t->usb_pid, 0x2000);
    config_read(t, "\"Vive MV\"");
    uint8_t buf[TRANSPORT_REPORT_MAX];
    size_t n;
    int64_t at, first = 0, last = 0;
    long imu = 0, all = 0, middle = 0;
    double progress = 0;
    hmd_result r;
    while ((r = transport_read_input(t, 0, buf, sizeof buf, &n, &at)) == HMD_SUCCESS) {
        assert_true(t->progress >= progress && t->progress <= 1.0);
        progress = t->progress;
        middle += progress > 0.3 && progress < 0.7;
        if (!all)
            first = at;
        last = at;
        all++;
        imu += buf[0] == 0x20 && n == 52;
    }
    assert_int_equal(r, HMD_END_OF_STREAM);
    print_message("vive_cal: %ld reports, %ld IMU, %.3f s\n", all, imu, (last - first) / 1e9);
    assert_int_equal(imu, 20569);
    assert_true(middle > 1000); /* progress moves along, not in one jump */
    assert_true(t->progress == 1.0);
    assert_true(last - first > 20000000000LL && last - first < 23000000000LL);
    transport_close(t);

    /* Without its sidecar (a link elsewhere), the traffic scan finds it. */
    fixture *f = *state;
    char link[300];
    snprintf(link, sizeof link, "%s/vive_cal_nosidecar.pcap.gz", f->dir);
    char *abs = realpath(p, NULL);
    assert_non_null(abs);
    assert_int_equal(symlink(abs, link), 0);
    free(abs);
    t = open_ok(link, 0, 0);
    assert_int_equal(t->usb_bus, 1);
    assert_int_equal(t->usb_devnum, 62);
    assert_int_equal(t->usb_vid, 0);
    config_read(t, "\"Vive MV\"");
    transport_close(t);
}

static void test_real_index(void **state)
{
    (void)state;
    char p[512];
    if (!capture_path(p, sizeof p, "index-yank-up-down.rec.gz")) {
        skip();
        return;
    }
    transport *t = open_ok(p, 0, 0);
    config_read(t, "\"Utah MP\"");
    uint8_t buf[64];
    size_t n;
    int64_t at;
    long imu = 0;
    hmd_result r;
    while ((r = transport_read_input(t, 0, buf, sizeof buf, &n, &at)) == HMD_SUCCESS)
        imu += buf[0] == 0x20 && n == 52;
    assert_int_equal(r, HMD_END_OF_STREAM);
    assert_int_equal(imu, 7105);
    transport_close(t);
}

/* ---- live --------------------------------------------------------------- */

static void test_live_no_headset(void **state)
{
    (void)state;
    transport_open_info info = {.serial = "no-such-serial-0000"};
    transport *t = (transport *)1;
    char err[TRANSPORT_ERROR_MAX];
    hmd_result r = transport_open_live(&info, &t, err);
    assert_int_equal(r, HMD_ERROR_NO_HEADSET);
    assert_null(t);
    print_message("%s\n", err);
    assert_non_null(strstr(err, "no headset found"));
    /* And without a serial: a headset may really be plugged in here. */
    info.serial = NULL;
    r = transport_open_live(&info, &t, err);
    if (r == HMD_SUCCESS)
        transport_close(t);
    else
        assert_true(r == HMD_ERROR_NO_HEADSET || r == HMD_ERROR_IO);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_usb_ids),
        cmocka_unit_test(test_pcap_encodings),
        cmocka_unit_test(test_pcapng),
        cmocka_unit_test(test_gzip),
        cmocka_unit_test(test_bad_files),
        cmocka_unit_test(test_truncated_file),
        cmocka_unit_test(test_record_too_long),
        cmocka_unit_test(test_snaplen_cut),
        cmocka_unit_test(test_small_buffer),
        cmocka_unit_test(test_multi_device),
        cmocka_unit_test(test_no_headset),
        cmocka_unit_test(test_readahead_cap),
        cmocka_unit_test(test_realtime),
        cmocka_unit_test(test_rec),
        cmocka_unit_test(test_real_vive),
        cmocka_unit_test(test_real_index),
        cmocka_unit_test(test_live_no_headset),
    };
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
