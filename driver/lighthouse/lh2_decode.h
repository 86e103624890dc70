/*
 * lh2_decode: Lighthouse 2.0 syncs and sweep hits -> lh_hit angles.
 *
 * Input is a stream of lh2_event, from either source of LH2 light:
 *  - the Index's 0x28 lightcap report (vive_lightcap_lh2.h parses the bytes:
 *    24-bit times, report sensor ids), or
 *  - a libsurvive recording's W / Y lines (the transport's rec-light report:
 *    32-bit times, sensor ids already through the model's channel map, since
 *    libsurvive maps them before it records), and its B lines (its decoded
 *    angle), used as hits only when a recording holds no raw W hits; with
 *    raw hits, a B line is compared with the hit of the W line before it.
 * Push events in arrival order: lh2_decoder_push() returns the hit a sweep
 * event gives (0 or 1). The decoder is pure: no I/O, no allocation, no clock.
 *
 *     lh2_decoder d;
 *     lh2_decoder_init(&d, &desc.lighthouse);       // the config's sensor model
 *     // per 0x28 report (imu: the device's IMU tick unwrapper):
 *     vive_lh2_report rep;
 *     if (vive_decode_lightcap_lh2(buf, len, &imu, &rep) == HMD_SUCCESS)
 *         for (int i = 0; i < rep.count; i++)
 *             if (lh2_decoder_push(&d, &rep.ev[i], &hit, NULL))
 *                 ... hit ...
 *     // a station's calibration arrived: bit c of d.ootx_new, d.station[c]
 *     if (d.ootx_new) { ...; d.ootx_new = 0; }
 *
 * The model (facts from the base stations' behaviour, checked against
 * libsurvive's B lines in tests/test_lh2_decode.c):
 *  - A station on channel c (the wire's 4-bit field, 0..15, the number
 *    libsurvive and the station's own OOTX mode give it) spins one rotor
 *    at a channel-specific rate near 50-54 Hz and flashes a sync once per
 *    turn; each sync carries one OOTX bit. A sync is taken when its spacing
 *    from the last taken sync, after removing whole missed turns, is within
 *    1 Hz of the channel's rate. A sync more than 10 turns after the last
 *    (or before it) starts the station over: no rate can be judged across
 *    such a gap, and a stale sync left in the device's first report would
 *    otherwise pass as thousands of missed turns.
 *  - A sweep hit's rotor phase is its time since the station's last taken
 *    sync (plus half a tick where the receiver flags its 96 MHz bit), modulo
 *    the measured turn (the nominal one while the measurement is off by
 *    more than 1 Hz), times 2 pi per turn. Hits more than 10 turns after
 *    the sync are dropped as stale.
 *  - Two laser planes per turn: plane 0 hits before half a turn, plane 1
 *    after. Near half a turn (within 10 %), where an edge of one plane's
 *    field of view meets the other's: plane 1 when the sensor was hit in
 *    this turn already (plane 0 sweeps first), else the plane whose recent
 *    angles the hit lies within 0.1 rad of, else by the half turn.
 *  - The angle (lh_hit.angle_rad) is the phase minus the plane's centre:
 *    2 pi / 3 for plane 0, 4 pi / 3 for plane 1 (libsurvive's convention).
 *
 * Slots: lh_hit.station = the channel (0..15), so both stations of a room
 * keep their slot whatever order they are first seen in.
 *
 * Bad input is counted and rejected, never turned into a hit: a channel past
 * 15, a sensor id the model does not know (past model->count, or unmapped by
 * the channel map), a hit before its station's first sync, a stale hit.
 *
 * OOTX: each taken sync's data bit feeds its station's lh_ootx. A missed
 * turn or a restart breaks the stream and the frame in progress is dropped
 * (libsurvive guesses the lost bit instead, right half the time); the
 * station sends its frame again and again. A frame with a good CRC is
 * decoded (lh2_ootx_decode) into station[channel], and the channel's bit is
 * set in ootx_new for the caller to see and clear.
 *
 * Units: ticks are unwrapped 48 MHz device ticks; angles radians.
 * Thread rules: one thread at a time per decoder.
 */
#ifndef HMD_LH2_DECODE_H
#define HMD_LH2_DECODE_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"
#include "lighthouse/lh_ootx.h"
#include "lighthouse/lh_types.h"

#define LH2_CHANNELS 16

typedef enum lh2_event_kind {
    LH2_EVENT_SYNC = 1,  /* once per rotor turn: ootx bit */
    LH2_EVENT_SWEEP,     /* a sensor crossed by a laser plane: raw time */
    LH2_EVENT_ANGLE      /* an angle decoded elsewhere (a .rec's B line) */
} lh2_event_kind;

typedef struct lh2_event {
    uint64_t ticks;        /* unwrapped (lh2_unwrap) */
    double angle_rad;      /* ANGLE only */
    uint8_t kind;          /* lh2_event_kind */
    uint8_t channel;       /* 0..15 */
    uint8_t sensor;        /* SWEEP/ANGLE: report id, or model index when sensor_mapped */
    uint8_t sensor_mapped; /* 1: sensor is a model index already */
    uint8_t half_tick;     /* SWEEP: the hit is half a tick later (96 MHz bit) */
    uint8_t plane;         /* ANGLE only: 0 or 1 */
    uint8_t ootx;          /* SYNC: the OOTX data bit */
    uint8_t gen;           /* SYNC: the 'g' bit (meaning unknown; kept) */
} lh2_event;

/* Counted outcomes. Every pushed event lands in exactly one of syncs,
 * syncs_off_rate, hits, angles, angles_compared, angles_ignored, no_sync,
 * stale, bad_channel, bad_sensor, bad_value; the others count within those. */
typedef struct lh2_stats {
    uint64_t syncs;            /* taken */
    uint64_t syncs_off_rate;   /* spacing not within 1 Hz of the channel's rate */
    uint64_t hits;             /* sweeps that became an lh_hit */
    uint64_t angles;           /* ANGLE events that became an lh_hit */
    uint64_t angles_compared;  /* ANGLE events that follow the hit of their raw sweep */
    uint64_t angles_ignored;   /* ANGLE events while raw sweeps are present, no such hit */
    uint64_t no_sync;          /* sweep before its station's first sync */
    uint64_t stale;            /* sweep more than 10 turns after its sync */
    uint64_t bad_channel;      /* channel past 15 */
    uint64_t bad_sensor;       /* sensor id the model does not know */
    uint64_t bad_value;        /* ANGLE not within +-pi or plane past 1; unknown kind */
    uint64_t missed_turns;     /* turns without a sync between two taken ones */
    uint64_t restarts;         /* syncs taken as a station's first again */
    uint64_t plane_border;     /* hits near half a turn (plane judged, see above) */
    uint64_t ootx_frames;      /* good CRC and a payload that decoded */
    uint64_t ootx_bad_payload; /* good CRC, payload refused by lh2_ootx_decode */
    uint64_t angles_plane_differs; /* compared, and the recorded plane is not ours */
    double angles_max_err_rad;     /* largest |ours - recorded| of the others */
} lh2_stats;

/* OOTX bits of one station, oldest first, as its syncs are taken: -1 for a
 * turn whose sync was missed (a framer must not trust it), else 0 or 1. */
#define LH2_OOTX_BITS_MAX 12
typedef struct lh2_ootx_bits {
    int count;
    uint8_t station;
    int8_t bit[LH2_OOTX_BITS_MAX];
} lh2_ootx_bits;

typedef struct lh2_station_state {
    uint64_t last_sync_ticks;  /* 0: no sync taken yet */
    uint64_t turn_ticks;       /* measured spacing of the last two taken syncs */
    uint64_t turns;            /* taken syncs + missed turns */
    uint64_t sensor_turn[LH_MAX_SENSORS]; /* turn of each sensor's last hit, + 1 */
    double plane_mean[2];      /* recent angles of each plane (exponential mean) */
    int plane_seen[2];
} lh2_station_state;

typedef struct lh2_decoder {
    const lh_sensor_model *model; /* NULL: sensor ids taken as model indices < 32 */
    int have_raw;                 /* a SWEEP was seen: ANGLE events only compare */
    int have_last;                /* last: the hit of the event before, if it made one */
    lh_hit last;
    lh2_station_state st[LH2_CHANNELS];
    lh_ootx ootx[LH2_CHANNELS];   /* framing counts: ootx[c].counts */
    lh_station_info station[LH2_CHANNELS]; /* have_ootx 0 until a frame decodes */
    uint16_t ootx_new;            /* bit c: station[c] decoded since the caller cleared it */
    lh2_stats stats;
} lh2_decoder;

/* The model must outlive the decoder (NULL allowed, see above). */
void lh2_decoder_init(lh2_decoder *d, const lh_sensor_model *model);

/* One event. Returns 1 and fills *hit for a sweep (or angle) that became a
 * hit, 0 otherwise (a sync, or a rejected event: see d->stats). A taken sync
 * fills *bits (when non-NULL) with the OOTX bits it adds: -1 first for each
 * missed turn (one -1 for a restart), then its own; bits->count is 0 for
 * any other event. */
int lh2_decoder_push(lh2_decoder *d, const lh2_event *ev, lh_hit *hit, lh2_ootx_bits *bits);

/* The channel's nominal rotor rate (Hz), 0 past 15. */
double lh2_channel_hz(unsigned channel);

/* A device time of `bits` bits (1..32: the wire's 24, a .rec's 32) as
 * unwrapped ticks, by its signed distance from the newest IMU sample:
 * ref_raw is that sample's raw 32-bit ticks, ref_ticks its unwrapped count.
 * The two differ by more than the wraps when the device count was re-based
 * (a reset, or a stale first report), so the low bits of ref_ticks must not
 * be trusted. ref_ticks 0 (no IMU yet) gives value itself. */
uint64_t lh2_unwrap(uint64_t ref_ticks, uint32_t ref_raw, uint32_t value, int bits);

/* The LH2 OOTX payload (43 bytes at least; little-endian, half floats):
 * fw_version u16, id u32, phase[2], tilt[2], unlock_count u8, model u8,
 * curve[2], accel_dir i8[3], gib_phase[2], gib_mag[2], mode u8, faults u8,
 * ogee_phase[2], ogee_mag[2], nonce u16. Fills *out (have_ootx = 1,
 * gravity normalised, channel = mode & 0x7f: on index_lh2_cal both
 * stations' modes name the channel their syncs came on).
 * HMD_ERROR_BAD_REPORT (message in err when err_len > 0, out untouched)
 * when len is short or a value is not finite. */
#define LH2_OOTX_PAYLOAD_LEN 43
hmd_result lh2_ootx_decode(const uint8_t *payload, size_t len, lh_station_info *out,
                           char *err, size_t err_len);

#endif
