/*
 * lh1_decode: LH1 syncs, sweeps and OOTX bits from light pulses (contract
 * in lh1_decode.h).
 */
#include <math.h>
#include <string.h>

#include "lighthouse/lh1_decode.h"

#define LH1_SYNC_BASE_TICKS 2750   /* k = (length - base) / step */
#define LH1_SYNC_STEP_TICKS 500
#define LH1_SYNC_CODES 8
#define LH1_SLOT_SLACK_TICKS 20000 /* a station's syncs one slot apart, +- this */
#define LH1_PHASE_MEMORY_TICKS 48000000ull /* trust a station-0 phase for 1 s */
#define LH1_FLASH_OFF_RATE (1.0 / 32)      /* running mean of a sensor's flash offset */
#define LH1_FLASH_SPAN_TICKS 7000          /* a flash and its late pieces: no hit comes this early */

void lh1_decoder_init(lh1_decoder *d, const lh_sensor_model *model)
{
    memset(d, 0, sizeof *d);
    for (int i = 0; i < LH_MAX_SENSORS; i++) {
        if (!model || model->count <= 0) {
            d->map[i] = (int8_t)i;
            continue;
        }
        int m = model->channel_map[i];
        d->map[i] = (int8_t)(m >= 0 && m < model->count ? m : -1);
    }
    d->sweeper = -1;
    d->prev_station = -1;
    lh_ootx_init(&d->ootx[0]);
    lh_ootx_init(&d->ootx[1]);
}

static void lh1_emit(lh1_decoder *d, const lh_hit *h, lh_hit *out, size_t capacity, size_t *n)
{
    if (*n >= capacity) {
        d->counts.dropped_capacity++;
        return;
    }
    out[(*n)++] = *h;
    d->counts.hits++;
    d->counts.per_axis[h->station & 1][h->axis & 1]++;
}

/* The sweep is over: every sensor hit exactly once goes out. */
static size_t lh1_finish_sweep(lh1_decoder *d, lh_hit *out, size_t capacity)
{
    size_t n = 0;
    for (int i = 0; i < d->pend_n; i++) {
        const lh_hit *h = &d->pend[i];
        if (d->sensor_hits[h->sensor] > 1)
            d->counts.multi_hit++;
        else
            lh1_emit(d, h, out, capacity, &n);
    }
    d->pend_n = 0;
    memset(d->sensor_hits, 0, sizeof d->sensor_hits);
    d->sweeper = -1;
    return n;
}

/* The median of n values (n >= 1), sorting them in place (n <= 32). */
static double lh1_median(double *v, int n)
{
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && v[j - 1] > v[j]; j--) {
            double t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    return v[n / 2];
}

/* The flash's time on the station's own reference: each start less the
 * sensor's learned offset (a sensor seen for the first time counts at the
 * raw median, and learns its offset from it); then the offsets learn. */
static double lh1_flash_time(lh1_decoder *d, int station, double t_raw)
{
    int n = d->acc_n;
    double c[LH_MAX_SENSORS];
    for (int i = 0; i < n; i++) {
        int s = d->acc_sensor[i];
        c[i] = d->flash_seen[station][s] ? (double)d->acc_start[i] - d->flash_off[station][s] : t_raw;
    }
    double t = lh1_median(c, n);
    for (int i = 0; i < n; i++) {
        int s = d->acc_sensor[i];
        double off = (double)d->acc_start[i] - t;
        if (!d->flash_seen[station][s]) {
            d->flash_off[station][s] = off;
            d->flash_seen[station][s] = 1;
        } else {
            d->flash_off[station][s] += LH1_FLASH_OFF_RATE * (off - d->flash_off[station][s]);
        }
    }
    return t;
}

static int lh1_in_pair_range(uint64_t dt)
{
    return dt >= LH1_PAIR_MIN_TICKS && dt <= LH1_PAIR_MAX_TICKS;
}

/* The sync's data bit into its station's OOTX stream. */
static void lh1_ootx_bit(lh1_decoder *d, int station, uint64_t t, int bit)
{
    if (d->have_sync[station]) {
        uint64_t dt = t - d->last_sync_t[station];
        if (dt + LH1_SLOT_SLACK_TICKS < LH1_SLOT_TICKS || dt > LH1_SLOT_TICKS + LH1_SLOT_SLACK_TICKS)
            lh_ootx_break(&d->ootx[station]);
    }
    if (lh_ootx_push_bit(&d->ootx[station], bit) == LH_OOTX_FRAME) {
        lh_station_info info;
        if (lh_ootx_decode_lh1(d->ootx[station].payload, d->ootx[station].payload_len, &info, NULL,
                               0) == HMD_SUCCESS)
            d->station[station] = info;
    }
}

/* The flash being merged is complete: one sync event. */
static size_t lh1_close_flash(lh1_decoder *d, lh_hit *out, size_t capacity)
{
    int n = d->acc_n;
    double lens[LH_MAX_SENSORS], starts[LH_MAX_SENSORS];
    for (int i = 0; i < n; i++) {
        lens[i] = d->acc_len[i];
        starts[i] = (double)d->acc_start[i];
    }
    uint64_t t = (uint64_t)lh1_median(starts, n);
    int len = (int)lh1_median(lens, n);
    d->flash_end = t + LH1_FLASH_SPAN_TICKS;
    if (len < LH1_SYNC_BASE_TICKS ||
        len >= LH1_SYNC_BASE_TICKS + LH1_SYNC_CODES * LH1_SYNC_STEP_TICKS) {
        d->acc_n = 0;
        d->counts.sync_bad_length++;
        return 0;
    }
    int k = (len - LH1_SYNC_BASE_TICKS) / LH1_SYNC_STEP_TICKS;
    int skip = (k >> 2) & 1, data = (k >> 1) & 1, axis = k & 1;
    d->counts.syncs++;

    int paired = d->have_prev && d->prev_station == 0 && t > d->prev_t &&
                 lh1_in_pair_range(t - d->prev_t);
    int station = 0;
    if (paired)
        station = 1;
    else if (d->have_sync[0] && t > d->last_sync_t[0] &&
             t - d->last_sync_t[0] < LH1_PHASE_MEMORY_TICKS &&
             lh1_in_pair_range((t - d->last_sync_t[0]) % LH1_SLOT_TICKS))
        station = 1; /* station 0's flash was missed: its phase says so */

    double t_sync = lh1_flash_time(d, station, (double)t);
    d->acc_n = 0;
    size_t emitted = 0;
    int conflict = 0;
    if (!paired) {
        emitted = lh1_finish_sweep(d, out, capacity);
    } else if (!skip && d->sweeper >= 0) {
        d->counts.sync_conflict++;
        d->sweeper = -1;
        conflict = 1;
    }
    if (!skip && !conflict) {
        d->sweeper = station;
        d->sweep_axis = axis;
        d->sweep_t0 = t_sync;
    }
    lh1_ootx_bit(d, station, t, data);
    d->have_sync[station] = 1;
    d->last_sync_t[station] = t;
    d->have_prev = 1;
    d->prev_t = t;
    d->prev_station = station;
    return emitted;
}

static void lh1_place_hit(lh1_decoder *d, int sensor, uint16_t len, uint64_t start)
{
    if (d->sweeper < 0) {
        d->counts.no_sweep++;
        return;
    }
    uint64_t mid = start + len / 2;
    double off = ((double)mid - d->sweep_t0) - LH1_SLOT_TICKS / 2;
    if (!(off >= -LH1_WINDOW_HALF_TICKS && off <= LH1_WINDOW_HALF_TICKS)) {
        d->counts.outside_window++;
        return;
    }
    if (d->pend_n >= LH1_PENDING_MAX) {
        d->counts.multi_hit++;
        return;
    }
    lh_hit *h = &d->pend[d->pend_n++];
    h->ticks = mid;
    h->angle_rad = off * M_PI / LH1_SLOT_TICKS;
    h->length_ticks = len;
    h->gen = LH_GEN1;
    h->station = (uint8_t)d->sweeper;
    h->axis = (uint8_t)d->sweep_axis;
    h->sensor = (uint8_t)sensor;
    if (d->sensor_hits[sensor] < UINT8_MAX)
        d->sensor_hits[sensor]++;
}

size_t lh1_decoder_push(lh1_decoder *d, uint8_t sensor_id, uint16_t length_ticks,
                        uint64_t start_ticks, lh_hit *out, size_t capacity)
{
    d->counts.pulses++;
    if (sensor_id >= LH_MAX_SENSORS || d->map[sensor_id] < 0) {
        d->counts.sensor_unknown++;
        return 0;
    }
    int sensor = d->map[sensor_id];
    int in_flash = d->acc_n > 0 && start_ticks + LH1_SYNC_MERGE_TICKS >= d->acc_t0 &&
                   start_ticks <= d->acc_t0 + LH1_SYNC_MERGE_TICKS;
    size_t n = 0;
    if (length_ticks >= LH1_SYNC_MIN_TICKS) {
        if (in_flash) {
            if (d->acc_n < LH_MAX_SENSORS) {
                d->acc_start[d->acc_n] = start_ticks;
                d->acc_len[d->acc_n] = length_ticks;
                d->acc_sensor[d->acc_n] = (uint8_t)sensor;
                d->acc_n++;
            }
            return 0;
        }
        if (d->acc_n > 0)
            n = lh1_close_flash(d, out, capacity);
        d->acc_t0 = start_ticks;
        d->acc_start[0] = start_ticks;
        d->acc_len[0] = length_ticks;
        d->acc_sensor[0] = (uint8_t)sensor;
        d->acc_n = 1;
        return n;
    }
    if (length_ticks == 0 || length_ticks > LH1_HIT_MAX_TICKS) {
        d->counts.bad_length++;
        return 0;
    }
    if (in_flash) {
        d->counts.in_sync++;
        return 0;
    }
    if (d->acc_n > 0)
        n = lh1_close_flash(d, out, capacity);
    if (start_ticks < d->flash_end && start_ticks + LH1_SLOT_TICKS > d->flash_end)
        d->counts.in_sync++;
    else
        lh1_place_hit(d, sensor, length_ticks, start_ticks);
    return n;
}

size_t lh1_decoder_finish(lh1_decoder *d, lh_hit *out, size_t capacity)
{
    size_t n = 0;
    if (d->acc_n > 0)
        n = lh1_close_flash(d, out, capacity);
    n += lh1_finish_sweep(d, out + n, capacity > n ? capacity - n : 0);
    lh_ootx_break(&d->ootx[0]);
    lh_ootx_break(&d->ootx[1]);
    return n;
}
