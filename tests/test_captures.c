/*
 * The real captures in $HMD_CAPTURES (../shared/captures), replayed through
 * the public API exactly as a user would. Each count is cross-checked by an
 * independent reading of the file written here from PROTOCOL.md alone
 * (distinct tick values, not the driver's seq logic).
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
#include <zlib.h>

#include "hmd/hmd.h"

static const char *captures_dir(void)
{
    const char *d = getenv("HMD_CAPTURES");
    return d && d[0] ? d : "../shared/captures";
}

/* Path of a capture, or NULL (and a skip message) when it is absent. */
static const char *capture_path(char *buf, size_t cap, const char *name)
{
    snprintf(buf, cap, "%s/%s", captures_dir(), name);
    FILE *f = fopen(buf, "rb");
    if (!f) {
        print_message("captures not found at %s: skipping (set CAPTURES=DIR)\n", buf);
        return NULL;
    }
    fclose(f);
    return buf;
}

static unsigned char *read_gz(const char *path, size_t *len)
{
    gzFile g = gzopen(path, "rb");
    if (!g)
        return NULL;
    size_t cap = 1 << 20, n = 0;
    unsigned char *d = malloc(cap);
    for (;;) {
        if (n == cap) {
            cap *= 2;
            d = realloc(d, cap);
        }
        int r = gzread(g, d + n, (unsigned)(cap - n));
        if (r <= 0)
            break;
        n += (size_t)r;
    }
    gzclose(g);
    *len = n;
    return d;
}

typedef struct tick_seq {
    uint32_t ticks;
    uint8_t seq;
} tick_seq;

static int cmp_ticks(const void *a, const void *b)
{
    uint32_t x = ((const tick_seq *)a)->ticks, y = ((const tick_seq *)b)->ticks;
    return x < y ? -1 : x > y;
}

typedef struct independent_count {
    size_t unique;       /* distinct tick values across all ring slots */
    size_t tick_gaps;    /* consecutive distinct ticks more than 1.5 ms apart */
    size_t seq_gaps;     /* consecutive samples whose seq does not step by 1 */
    uint32_t seq_lost;   /* samples the seq steps skip over */
} independent_count;

/* Walks the pcap (link type 220, little-endian host) for devnum 62's 52-byte
 * interrupt-IN 0x20 reports. The 22.7 s capture does not wrap the u32 tick
 * counter (checked: the driver reports 0 wraps), so sorting by raw ticks
 * orders the samples. */
static independent_count count_vive_cal(const unsigned char *d, size_t len)
{
    independent_count c = {0};
    size_t cap = 1 << 16, n = 0;
    tick_seq *all = malloc(cap * sizeof *all);
    size_t off = 24;
    while (off + 16 <= len) {
        uint32_t incl;
        memcpy(&incl, d + off + 8, 4);
        const unsigned char *rec = d + off + 16;
        off += 16 + incl;
        if (off > len || incl != 64 + 52)
            continue;
        if (rec[8] != 'C' || rec[9] != 1 || rec[10] != 0x81 || rec[11] != 62)
            continue;
        const unsigned char *rep = rec + 64;
        if (rep[0] != 0x20)
            continue;
        for (int s = 0; s < 3; s++) {
            const unsigned char *slot = rep + 1 + 17 * s;
            if (n == cap) {
                cap *= 2;
                all = realloc(all, cap * sizeof *all);
            }
            all[n].ticks = (uint32_t)slot[12] | (uint32_t)slot[13] << 8 |
                           (uint32_t)slot[14] << 16 | (uint32_t)slot[15] << 24;
            all[n].seq = slot[16];
            n++;
        }
    }
    qsort(all, n, sizeof *all, cmp_ticks);
    size_t prev = 0;
    for (size_t i = 0; i < n; i++) {
        if (i > 0 && all[i].ticks == all[i - 1].ticks)
            continue;
        if (c.unique > 0) {
            if (all[i].ticks - all[prev].ticks > 72000)
                c.tick_gaps++;
            uint8_t step = (uint8_t)(all[i].seq - all[prev].seq);
            if (step != 1) {
                c.seq_gaps++;
                c.seq_lost += (uint32_t)step - 1;
            }
        }
        prev = i;
        c.unique++;
    }
    free(all);
    return c;
}

typedef struct replay_totals {
    hmd_device_info info;
    hmd_device_stats stats;
    uint64_t samples, saturated, time_gaps;
    double acc_sum[3], norm_sum;
    uint32_t dt_hist[4000]; /* 1 us bins */
    uint64_t dt_count;
    hmd_result end;
} replay_totals;

static void replay_all(const char *path, replay_totals *t)
{
    memset(t, 0, sizeof *t);
    hmd_context *ctx;
    assert_int_equal(hmd_context_create(NULL, &ctx), HMD_SUCCESS);
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    hmd_device *dev = NULL;
    hmd_result r = hmd_device_open(ctx, &oi, &dev);
    if (r != HMD_SUCCESS)
        print_error("open %s: %s\n", path, hmd_context_last_error(ctx));
    assert_int_equal(r, HMD_SUCCESS);
    hmd_imu_sample buf[1000];
    uint64_t last_ticks = 0;
    for (;;) {
        uint32_t n = 0;
        r = hmd_device_read_samples(dev, -1, 1000, &n, buf);
        for (uint32_t i = 0; i < n; i++) {
            const hmd_imu_sample *s = &buf[i];
            if (t->samples > 0) {
                assert_true(s->ticks > last_ticks);
                uint64_t dt = s->ticks - last_ticks;
                if (dt > 72000)
                    t->time_gaps++;
                uint64_t bin = (dt + 24) / 48;
                if (bin < 4000)
                    t->dt_hist[bin]++;
                t->dt_count++;
            }
            last_ticks = s->ticks;
            double n2 = 0;
            for (int k = 0; k < 3; k++) {
                t->acc_sum[k] += s->acc_m_s2[k];
                n2 += s->acc_m_s2[k] * s->acc_m_s2[k];
                assert_true(isfinite(s->gyro_rad_s[k]));
            }
            t->norm_sum += sqrt(n2);
            if (s->flags & HMD_SAMPLE_ANY_SATURATED)
                t->saturated++;
            t->samples++;
        }
        if (r != HMD_SUCCESS)
            break;
    }
    t->end = r;
    t->info.size = sizeof t->info;
    t->stats.size = sizeof t->stats;
    assert_int_equal(hmd_device_get_info(dev, &t->info), HMD_SUCCESS);
    assert_int_equal(hmd_device_get_stats(dev, &t->stats), HMD_SUCCESS);
    assert_int_equal(hmd_device_close(dev), HMD_SUCCESS);
    assert_int_equal(hmd_context_destroy(ctx), HMD_SUCCESS);
}

static double median_dt_ms(const replay_totals *t)
{
    uint64_t seen = 0;
    for (int i = 0; i < 4000; i++) {
        seen += t->dt_hist[i];
        if (seen * 2 >= t->dt_count)
            return i / 1000.0;
    }
    return NAN;
}

static void test_vive_cal(void **state)
{
    (void)state;
    char path[4096];
    if (!capture_path(path, sizeof path, "vive_cal.pcap.gz")) {
        skip();
        return;
    }
    size_t len = 0;
    unsigned char *raw = read_gz(path, &len);
    assert_non_null(raw);
    independent_count want = count_vive_cal(raw, len);
    free(raw);

    replay_totals t;
    replay_all(path, &t);
    assert_int_equal(t.end, HMD_END_OF_STREAM);
    assert_string_equal(t.info.model, "Vive MV");
    assert_int_equal(t.info.variant, HMD_VARIANT_VIVE);
    assert_int_equal(t.info.usb_bus, 1);
    assert_int_equal(t.info.usb_devnum, 62);
    assert_float_equal(t.info.imu.acc_bias[0], 0.04207, 1e-9);
    assert_float_equal(t.info.imu.acc_bias[1], 0.03442, 1e-9);
    assert_float_equal(t.info.imu.acc_bias[2], -0.08301, 1e-9);
    print_message("vive_cal: %llu samples (independent %zu), %llu seq gaps (%zu), "
                  "%llu spacings > 1.5 ms (%zu)\n",
                  (unsigned long long)t.samples, want.unique, (unsigned long long)t.stats.gaps,
                  want.seq_gaps, (unsigned long long)t.time_gaps, want.tick_gaps);
    assert_int_equal(t.samples, want.unique);
    assert_int_equal(t.samples, 22075);
    assert_int_equal(t.stats.gaps, want.seq_gaps);
    assert_int_equal(t.stats.lost_samples, want.seq_lost);
    /* One tick gap (120 ms, 0.15 s into the stream) has consecutive seqs:
     * the IMU paused without dropping a sample number. */
    assert_int_equal(t.time_gaps, want.tick_gaps);
    assert_int_equal(t.stats.tick_wraps, 0);
    assert_float_equal(median_dt_ms(&t), 1.000, 1e-9);
    double mean_norm = t.norm_sum / (double)t.samples;
    assert_true(fabs(mean_norm - 9.80665) < 0.01 * 9.80665);
    /* Gravity reads on +y: the headset sat on a desk tilted ~13 degrees. */
    double mx = t.acc_sum[0] / (double)t.samples, my = t.acc_sum[1] / (double)t.samples,
           mz = t.acc_sum[2] / (double)t.samples;
    assert_true(my > 0.95 * mean_norm);
    assert_true(my > fabs(mx) && my > fabs(mz));
    assert_int_equal(t.stats.bad_reports, 0);
}

static void test_index_yank(void **state)
{
    (void)state;
    char path[4096];
    if (!capture_path(path, sizeof path, "index-yank-up-down.rec.gz")) {
        skip();
        return;
    }
    replay_totals t;
    replay_all(path, &t);
    assert_int_equal(t.end, HMD_END_OF_STREAM);
    assert_string_equal(t.info.model, "Utah MP");
    assert_int_equal(t.info.variant, HMD_VARIANT_INDEX);
    assert_int_equal(t.samples, 7105);
    print_message("index-yank: %llu samples, %llu saturated\n", (unsigned long long)t.samples,
                  (unsigned long long)t.saturated);
    assert_true(t.saturated > 0);
    assert_int_equal(t.stats.saturated_samples, t.saturated);
    assert_float_equal(median_dt_ms(&t), 1.000, 0.0011);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vive_cal),
        cmocka_unit_test(test_index_yank),
    };
    return cmocka_run_group_tests_name("captures", tests, NULL, NULL);
}
