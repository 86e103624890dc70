/*
 * lh2_decode: sync and sweep timing -> angles (the model is in lh2_decode.h).
 */
#include <math.h>
#include <string.h>

#include "lighthouse/lh2_decode.h"

#define LH2_TICK_HZ 48e6
#define LH2_RATE_TOLERANCE_HZ 1.0
#define LH2_MAX_TURNS 10
/* Half a turn +-10 %: where a plane-1 hit of one edge of the field of view
 * and a plane-0 hit of the other can both fall. */
#define LH2_BORDER 0.1
/* How the recent angles of a plane are followed (an exponential mean), and
 * how near one a borderline hit must be to take its plane (radians). */
#define LH2_MEAN_WEIGHT 0.05
#define LH2_NEAR_RAD 0.1

/* Rotor rates per channel (Hz): the base stations' own (libsurvive's table,
 * which the syncs of both shared captures match to within 0.01 Hz). */
static const double lh2_hz[LH2_CHANNELS] = {
    50.0521, 50.1567, 50.3673, 50.5796, 50.6864, 50.9014, 51.0096, 51.1182,
    51.2273, 51.6685, 52.2307, 52.6894, 52.9217, 53.2741, 53.7514, 54.1150,
};

double lh2_channel_hz(unsigned channel)
{
    return channel < LH2_CHANNELS ? lh2_hz[channel] : 0.0;
}

uint64_t lh2_unwrap(uint64_t ref_ticks, uint32_t ref_raw, uint32_t value, int bits)
{
    if (bits < 1 || bits > 32)
        bits = 32;
    uint64_t span = (uint64_t)1 << bits, mask = span - 1;
    uint64_t v = value & mask;
    if (ref_ticks == 0)
        return v;
    /* Signed distance from the reference, within half the span. */
    int64_t d = (int64_t)((v - ref_raw) & mask);
    if (d >= (int64_t)(span / 2))
        d -= (int64_t)span;
    if (d < 0 && (uint64_t)-d > ref_ticks)
        return 0;
    return (uint64_t)((int64_t)ref_ticks + d);
}

void lh2_decoder_init(lh2_decoder *d, const lh_sensor_model *model)
{
    memset(d, 0, sizeof *d);
    d->model = model;
    for (int c = 0; c < LH2_CHANNELS; c++)
        lh_ootx_init(&d->ootx[c]);
}

/* A taken sync's bit (after a break for each missed turn) into its station's
 * OOTX stream. */
static void ootx_feed(lh2_decoder *d, unsigned ch, int64_t missed, int bit)
{
    lh_ootx *o = &d->ootx[ch];
    if (missed > 0)
        lh_ootx_break(o);
    if (lh_ootx_push_bit(o, bit) != LH_OOTX_FRAME)
        return;
    lh_station_info info;
    if (lh2_ootx_decode(o->payload, o->payload_len, &info, NULL, 0) != HMD_SUCCESS) {
        d->stats.ootx_bad_payload++;
        return;
    }
    d->station[ch] = info;
    d->ootx_new |= (uint16_t)(1u << ch);
    d->stats.ootx_frames++;
}

/* Nominal turn in whole ticks, as the stations' spacing is judged. */
static uint64_t nominal_turn(unsigned ch)
{
    return (uint64_t)(LH2_TICK_HZ / lh2_hz[ch]);
}

static int push_sync(lh2_decoder *d, const lh2_event *ev, lh2_ootx_bits *bits)
{
    lh2_station_state *s = &d->st[ev->channel];
    int64_t skipped = 0;
    if (s->last_sync_ticks) {
        int64_t nominal = (int64_t)nominal_turn(ev->channel);
        int64_t delta = (int64_t)(ev->ticks - s->last_sync_ticks);
        skipped = (delta + nominal / 2) / nominal - 1;
        if (skipped > LH2_MAX_TURNS || skipped < -1) {
            /* Lost the station (or a stale sync before it): this sync
             * starts it over, its turn not yet measured. */
            d->stats.restarts++;
            s->turn_ticks = 0;
            skipped = 1; /* one unknown OOTX bit: the stream broke */
        } else {
            delta -= nominal * skipped;
            double hz = delta > 0 ? LH2_TICK_HZ / (double)delta : 0.0;
            if (!(fabs(hz - lh2_hz[ev->channel]) <= LH2_RATE_TOLERANCE_HZ)) {
                d->stats.syncs_off_rate++;
                return 0;
            }
            if (skipped < 0)
                skipped = 0;
            s->turn_ticks = (uint64_t)delta;
            d->stats.missed_turns += (uint64_t)skipped;
        }
    }
    s->last_sync_ticks = ev->ticks;
    s->turns += (uint64_t)skipped + 1;
    d->stats.syncs++;
    ootx_feed(d, ev->channel, skipped, ev->ootx & 1);
    if (bits) {
        bits->station = ev->channel;
        int n = 0;
        for (int64_t k = 0; k < skipped && n < LH2_OOTX_BITS_MAX - 1; k++)
            bits->bit[n++] = -1;
        bits->bit[n++] = (int8_t)(ev->ootx & 1);
        bits->count = n;
    }
    return 0;
}

/* Model index of an event's sensor, or -1. */
static int model_sensor(const lh2_decoder *d, const lh2_event *ev)
{
    int id = ev->sensor;
    if (id >= LH_MAX_SENSORS)
        return -1;
    const lh_sensor_model *m = d->model;
    if (!m)
        return id;
    if (!ev->sensor_mapped)
        id = m->channel_map[id];
    return id >= 0 && id < m->count ? id : -1;
}

/* The plane of a hit near half a turn: plane 1 if the sensor was hit in this
 * turn already (plane 0 sweeps first); else the plane whose recent angles
 * (of any sensor) the hit is nearer, when it is near one; else by phase. */
static int border_plane(const lh2_station_state *s, int sensor, uint64_t turn, double phase,
                        int naive)
{
    if (s->sensor_turn[sensor] == turn + 1)
        return 1;
    double e[2];
    for (int p = 0; p < 2; p++)
        e[p] = s->plane_seen[p] ? fabs(phase - (p ? 4.0 : 2.0) * M_PI / 3.0 - s->plane_mean[p])
                                : INFINITY;
    if (e[0] <= LH2_NEAR_RAD || e[1] <= LH2_NEAR_RAD)
        return e[1] < e[0];
    return naive;
}

static int push_sweep(lh2_decoder *d, const lh2_event *ev, int sensor, lh_hit *hit)
{
    d->have_raw = 1;
    lh2_station_state *s = &d->st[ev->channel];
    if (!s->last_sync_ticks) {
        d->stats.no_sync++;
        return 0;
    }
    double hz_nominal = lh2_hz[ev->channel];
    double hz = s->turn_ticks ? LH2_TICK_HZ / (double)s->turn_ticks : hz_nominal;
    if (!(fabs(hz - hz_nominal) <= LH2_RATE_TOLERANCE_HZ))
        hz = hz_nominal;
    uint64_t delta = ev->ticks - s->last_sync_ticks; /* modular, like the wire */
    uint64_t turns = delta / nominal_turn(ev->channel);
    if (turns > LH2_MAX_TURNS) {
        d->stats.stale++;
        return 0;
    }
    double t_s = (double)delta / LH2_TICK_HZ + (ev->half_tick ? 0.5 / LH2_TICK_HZ : 0.0);
    t_s -= (double)turns / hz;
    double phase = t_s * hz * 2.0 * M_PI;
    uint64_t turn = s->turns + turns;
    int plane = phase > M_PI;
    if (fabs(phase - M_PI) < LH2_BORDER * M_PI) {
        plane = border_plane(s, sensor, turn, phase, plane);
        d->stats.plane_border++;
    }
    s->sensor_turn[sensor] = turn + 1;
    double angle = phase - (plane ? 4.0 : 2.0) * M_PI / 3.0;
    double *mean = &s->plane_mean[plane];
    *mean = s->plane_seen[plane] ? *mean + LH2_MEAN_WEIGHT * (angle - *mean) : angle;
    s->plane_seen[plane] = 1;
    *hit = (lh_hit){.ticks = ev->ticks,
                    .angle_rad = angle,
                    .gen = LH_GEN2,
                    .station = ev->channel,
                    .axis = (uint8_t)plane,
                    .sensor = (uint8_t)sensor};
    d->stats.hits++;
    return 1;
}

static int push_angle(lh2_decoder *d, const lh2_event *ev, int sensor, lh_hit *hit)
{
    if (!(fabs(ev->angle_rad) <= M_PI) || ev->plane > 1) { /* NaN fails too */
        d->stats.bad_value++;
        return 0;
    }
    if (d->have_raw) {
        const lh_hit *l = &d->last;
        if (!d->have_last || l->station != ev->channel || l->sensor != sensor ||
            l->ticks != ev->ticks) {
            d->stats.angles_ignored++;
            return 0;
        }
        d->stats.angles_compared++;
        double e = fabs(l->angle_rad - ev->angle_rad);
        if (l->axis != ev->plane)
            d->stats.angles_plane_differs++;
        else if (e > d->stats.angles_max_err_rad)
            d->stats.angles_max_err_rad = e;
        return 0;
    }
    *hit = (lh_hit){.ticks = ev->ticks,
                    .angle_rad = ev->angle_rad,
                    .gen = LH_GEN2,
                    .station = ev->channel,
                    .axis = ev->plane,
                    .sensor = (uint8_t)sensor};
    d->stats.angles++;
    return 1;
}

static int push_one(lh2_decoder *d, const lh2_event *ev, lh_hit *hit, lh2_ootx_bits *bits)
{
    if (bits)
        bits->count = 0;
    if (ev->channel >= LH2_CHANNELS) {
        d->stats.bad_channel++;
        return 0;
    }
    if (ev->kind == LH2_EVENT_SYNC)
        return push_sync(d, ev, bits);
    int sensor = model_sensor(d, ev);
    if (sensor < 0) {
        d->stats.bad_sensor++;
        return 0;
    }
    if (ev->kind == LH2_EVENT_SWEEP)
        return push_sweep(d, ev, sensor, hit);
    if (ev->kind == LH2_EVENT_ANGLE)
        return push_angle(d, ev, sensor, hit);
    d->stats.bad_value++;
    return 0;
}

int lh2_decoder_push(lh2_decoder *d, const lh2_event *ev, lh_hit *hit, lh2_ootx_bits *bits)
{
    int got = push_one(d, ev, hit, bits);
    d->have_last = got && ev->kind == LH2_EVENT_SWEEP;
    if (d->have_last)
        d->last = *hit;
    return got;
}
