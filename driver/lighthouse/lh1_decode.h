/*
 * lh1_decode: Lighthouse 1.0 light pulses in, sweep angles (lh_hit) and
 * base-station OOTX out. Pure: caller-allocated state, no I/O, no
 * allocation, no clock but the pulses' own ticks.
 *
 * Use (the API pump, a test, a tool):
 *     lh1_decoder d;
 *     lh1_decoder_init(&d, &model);            // model may be empty: see below
 *     for each 0x25 light entry (vive_lightcap_result.pulses[]):
 *         lh_hit hits[LH1_HITS_PER_PUSH];
 *         size_t n = lh1_decoder_push(&d, e.sensor, e.length_ticks, unwrapped_start, hits, LH1_HITS_PER_PUSH);
 *         ... hand hits[0..n) to the solver ...
 *         if (d.station[s].have_ootx) ... calibration of station s ...
 *     at the end: n = lh1_decoder_finish(&d, hits, LH1_HITS_PER_PUSH);
 * A capacity of LH1_HITS_PER_PUSH never drops a hit (one push closes at
 * most one sweep, one hit per sensor); a smaller one drops the excess and
 * counts it in counts.dropped_capacity. Ticks are unwrapped 48 MHz ticks of
 * the pulse's start (the IMU's clock: unwrap relative to the IMU, as the
 * vsync entries are, since the report's entries are not in time order).
 *
 * What the wire carries (PROTOCOL.md 8, checked on vive_cal.pcap.gz):
 * - A slot is 400,000 ticks (8.33 ms). In each, station 0 (the master, mode
 *   B on vive_cal) flashes a sync seen by every sensor, station 1 (the
 *   slave) flashes ~19,600 ticks (408 us) later, and one rotor of one of
 *   them sweeps (vive_cal's cycle: 1/axis 0, 1/1, 0/0, 0/1). lh_hit.station is that order: 0 first, 1 second; a sync
 *   alone is placed by its phase against the last station-0 sync, so a
 *   hidden master does not swap the two.
 * - The sensors of one flash report starts spread over ~170 ticks (p99
 *   700) and lengths over ~200: a flash is every long pulse within
 *   LH1_SYNC_MERGE_TICKS of the first, merged into one sync event. Each
 *   sensor sees a station's flash at its own steady offset (0.3-2 ticks of
 *   noise, offsets from -10 to +600), so the sync time is the median of
 *   the starts less each sensor's learned offset (a running mean, per
 *   station): it does not move when a sensor comes into or out of view, as
 *   the plain median does. The median length is 2950 + 500 k
 *   (k = 4 skip + 2 data + axis), so k = (length - 2750) / 500; a merged
 *   length outside [2750, 6750) is an impossible sync: counted, dropped.
 * - Sweep hits last 50-250 ticks. Angle = (t_mid - t_sync - 200,000) *
 *   pi / 400,000 with t_mid the pulse's centre and t_sync the sweeping
 *   station's merged sync: on vive_cal, a headset in front of both stations,
 *   the angles lie within +-21 degrees of 0. The hits of one sweep agree
 *   with each other far better than a sweep agrees with its flash: the
 *   angle noise is a common shift of each whole sweep, which the
 *   decoder cannot see (a reference smoothed over several flashes is worse).
 * Hits are held until the sweep ends (the next slot's sync) so that a
 * sensor hit twice in one sweep (a reflection) is seen: all its hits in that
 * sweep are dropped, since which one is direct cannot be told. Rejected and
 * counted, never emitted: a sensor id the model does not map, a pulse too
 * long for a hit and too short for a sync, a hit outside the sweep window
 * (a field of view of +-65 degrees), a hit in a slot nobody sweeps (both
 * skip, or no sync seen yet), a short pulse inside a sync flash (a weakly
 * lit sensor sees a flash late and in pieces: on vive_cal, sensors 19 and
 * 31, 1-1000 ticks long, up to 6,000 ticks into the flash; no sweep hit
 * comes within 7,000 ticks of a flash), several hits of one sensor in one
 * sweep, a sync of impossible length.
 *
 * Sensor ids: id -> model index by model->channel_map (identity on the
 * Vive, the config's channelMap on the Index); an id >= LH_MAX_SENSORS, one
 * whose map is -1, or an index >= model->count is rejected. An empty model
 * (count 0: no lighthouse_config) takes every id < LH_MAX_SENSORS as its
 * own index, so light decodes before the config is read.
 *
 * OOTX: each station's sync data bits feed its own lh_ootx; a slot in which
 * a station's sync is missing breaks its stream (the frame in progress is
 * counted truncated). station[s] holds the last good frame's decode.
 *
 * Latency: a hit comes out when its sweep ends, 1-2 slots (8-17 ms) after
 * it. Thread rules: one decoder per thread; no shared state.
 */
#ifndef HMD_LH1_DECODE_H
#define HMD_LH1_DECODE_H

#include <stddef.h>
#include <stdint.h>

#include "lighthouse/lh_ootx.h"
#include "lighthouse/lh_types.h"

#define LH1_HITS_PER_PUSH LH_MAX_SENSORS
#define LH1_SLOT_TICKS 400000
#define LH1_SYNC_MIN_TICKS 2500      /* a pulse this long is (part of) a sync */
#define LH1_HIT_MAX_TICKS 1000       /* a hit is shorter than this */
#define LH1_SYNC_MERGE_TICKS 2000    /* one flash: starts within this of the first */
#define LH1_PAIR_MIN_TICKS 15000     /* station 1's sync after station 0's */
#define LH1_PAIR_MAX_TICKS 25000
#define LH1_WINDOW_HALF_TICKS 144444 /* +-65 degrees about the slot's centre */
#define LH1_PENDING_MAX 64           /* hits held per sweep (32 sensors, and reflections) */

typedef struct lh1_counts {
    uint64_t pulses;          /* everything pushed */
    uint64_t syncs;           /* merged sync events with a valid length */
    uint64_t hits;            /* emitted */
    uint64_t sync_bad_length; /* merged sync of impossible length */
    uint64_t sensor_unknown;  /* id the model does not map */
    uint64_t bad_length;      /* between a hit and a sync, or zero */
    uint64_t outside_window;  /* hit outside the sweep window */
    uint64_t no_sweep;        /* hit in a slot no station sweeps, or before any sync */
    uint64_t in_sync;         /* short pulse inside a sync flash (a piece of it) */
    uint64_t multi_hit;       /* hits dropped: their sensor was hit twice in one sweep */
    uint64_t sync_conflict;   /* both stations claimed one slot's sweep: its hits dropped */
    uint64_t dropped_capacity;/* hits the caller's array had no room for */
    uint64_t per_axis[2][2];  /* hits emitted per [station][axis] */
} lh1_counts;

typedef struct lh1_decoder {
    /* private */
    int8_t map[LH_MAX_SENSORS];
    /* the flash being merged */
    int acc_n;
    uint64_t acc_t0;
    uint64_t acc_start[LH_MAX_SENSORS];
    uint16_t acc_len[LH_MAX_SENSORS];
    uint8_t acc_sensor[LH_MAX_SENSORS];
    /* each sensor's flash start, relative to the flash, per station */
    double flash_off[2][LH_MAX_SENSORS];
    uint8_t flash_seen[2][LH_MAX_SENSORS];
    /* the last sync events */
    int have_prev;
    uint64_t prev_t;
    int prev_station;
    int have_sync[2];
    uint64_t last_sync_t[2];
    uint64_t flash_end;       /* pieces of the last flash start before this */
    /* the sweep being collected */
    int sweeper;              /* -1: none */
    int sweep_axis;
    double sweep_t0;          /* the sweeping station's sync, ticks */
    int pend_n;
    lh_hit pend[LH1_PENDING_MAX];
    uint8_t sensor_hits[LH_MAX_SENSORS];
    /* public, read-only */
    lh_ootx ootx[2];
    lh_station_info station[2];
    lh1_counts counts;
} lh1_decoder;

/* model may be NULL (same as an empty model); it is copied. */
void lh1_decoder_init(lh1_decoder *d, const lh_sensor_model *model);

/* One light entry (sensor id as on the wire, pulse length in ticks, start
 * in unwrapped ticks). Writes the hits this push completed into out (up to
 * capacity) and returns how many it wrote. */
size_t lh1_decoder_push(lh1_decoder *d, uint8_t sensor_id, uint16_t length_ticks,
                        uint64_t start_ticks, lh_hit *out, size_t capacity);

/* End of stream: closes the open flash and sweep, breaks the OOTX streams. */
size_t lh1_decoder_finish(lh1_decoder *d, lh_hit *out, size_t capacity);

#endif
