/*
 * vive_reports: decoding of the headset's HID input reports, byte by byte.
 *
 * Wire formats are PROTOCOL.md sections 2 and 5, decoded with explicit
 * little-endian reads (no struct casts). Decoders are pure functions over a
 * buffer and a small caller-owned state; they never read past `len`.
 *
 * Units: ticks are raw 48 MHz device ticks; the unwrap to 64 bits is
 * vive_tick_unwrap's job. Thread rules: none (no shared state).
 */
#ifndef HMD_VIVE_REPORTS_H
#define HMD_VIVE_REPORTS_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"

#define VIVE_REPORT_IMU 0x20
#define VIVE_REPORT_IMU_LEN 52
#define VIVE_REPORT_LIGHTCAP 0x25
#define VIVE_REPORT_LIGHTCAP_LEN 64
#define VIVE_REPORT_LIGHTCAP_INDEX 0x28
#define VIVE_REPORT_STATUS 0x03
#define VIVE_REPORT_RANGES 0x01
#define VIVE_REPORT_CONFIG_START 0x10
#define VIVE_REPORT_CONFIG_READ 0x11

#define VIVE_LIGHT_SENSOR_EMPTY 0xff
#define VIVE_LIGHT_SENSOR_VSYNC 0xfe
#define VIVE_LIGHT_SENSOR_CAMERA 0xfd

static inline uint16_t vive_le16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline uint32_t vive_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* One raw IMU sample as it sits in a 0x20 slot (sensor frame, counts). */
typedef struct vive_raw_sample {
    int16_t acc[3];
    int16_t gyro[3];
    uint32_t ticks;
    uint8_t seq;
} vive_raw_sample;

/* Unwraps the u32 tick counter by accumulating unsigned 32-bit differences.
 * The first push returns the value itself. A step to a numerically smaller
 * value counts one wrap. Every step is taken as forward modulo 2^32, so a
 * device reset (ticks jumping back) reads as a forward jump of up to 89 s:
 * telling the two apart needs host time, which the caller has. */
typedef struct vive_tick_unwrap {
    int started;
    uint32_t last;
    uint64_t value;
    uint64_t wraps;
} vive_tick_unwrap;
uint64_t vive_tick_unwrap_push(vive_tick_unwrap *u, uint32_t ticks);

/* De-duplicates the three-sample ring by seq: a sample is new when
 * (int8_t)(seq - last_seq) > 0. */
typedef struct vive_imu_state {
    int started;
    uint8_t last_seq;
    uint64_t duplicates;   /* slots already seen */
    uint64_t stale;        /* seq went backwards (by more than the ring) */
    uint64_t lost;         /* samples skipped over by a seq gap */
    uint64_t gaps;
    /* Added: stale reports in a row; the third in a row is taken as a restart
     * of the sequence (device reset) and decoded as a first report. */
    uint32_t stale_run;
    /* The first report of a stream is a candidate until the next one confirms
     * it (see vive_decode_imu); stale_first counts the candidates disowned. */
    int confirmed;
    uint32_t first_ticks;  /* the candidate's newest ticks */
    uint64_t stale_first;  /* first reports disowned (left from before the stream) */
} vive_imu_state;

/* Decodes a 0x20 report into its new samples, oldest first (up to 3).
 * HMD_ERROR_BAD_REPORT when len != 52 or the id is wrong (state untouched).
 * Counting, per slot: new ((int8_t)(seq - last_seq) > 0) is delivered, and a
 * jump of d > 1 past the previous sample adds d - 1 to lost and 1 to gaps;
 * a slot at or behind last_seq is a duplicate, unless the report's newest seq
 * trails last_seq by more than 3 (more than the ring explains): then all three
 * are stale. The third stale report in a row is taken as a restart of the
 * sequence (device reset) and decoded as a first report. The first report
 * delivers all three slots, ordered.
 * The very first report of a stream may be one the device left queued from
 * before (a stale report: PROTOCOL.md 5 says the same of light), so it is
 * only a candidate, and confirmed stays 0, until the next report shows it
 * belongs to the same stream: that report's newest sample is -3..32 seqs
 * (a ring repeat may trail, as above) and within 0.1 s of ticks of the
 * candidate's newest. A report that does not
 * confirm it disowns it instead: stale_first++, and that report is decoded
 * as a new first report and candidate (nothing counted lost or stale). So a
 * caller that must not act on a stale report holds the first report's
 * samples until confirmed is 1 (the api pump does), and drops the held ones
 * when stale_first grows. A restart after three stale reports mid-stream is
 * not a candidate again: it is confirmed by the stream it interrupts.
 * Why here and not in the api's tick unwrap: whether a report belongs to the
 * stream is a fact about the samples that seq and ticks decide together,
 * without host time (one HID endpoint delivers reports about 1 ms apart, so
 * the next report's newest sample is a few seqs and ms on; a stale report can
 * sit tens of seconds away with any seq). The unwrap sees only ticks and
 * arrival times, so it reads that step as a device reset and re-bases every
 * later tick, which is right only mid-stream. The window is wide enough that
 * queue delay or a few samples lost at the start do not disown a good first
 * report; a wrong disown would cost one report (3 ms of samples). */
hmd_result vive_decode_imu(vive_imu_state *st, const uint8_t *buf, size_t len,
                           vive_raw_sample out[3], int *count_out);

/* Light capture 0x25 (Vive 28de:2000 interface 1 on ep 0x82; Vive Pro /
 * Index 28de:2300 on ep 0x83; the Index's 0x28 is not this layout:
 * vive_lightcap_lh2.h): vsync entries, and every light pulse as the wire
 * gives it (sensor id as sent, before any channel map; length and start in
 * raw u32 ticks, not unwrapped; report order, which is not time order:
 * entries of one sync flash come in sensor order). */
typedef struct vive_light_pulse {
    uint8_t sensor;
    uint16_t length_ticks;
    uint32_t ticks;        /* pulse start */
} vive_light_pulse;
typedef struct vive_lightcap_result {
    uint32_t vsync_ticks[9];
    int vsync_count;
    int pulse_count;       /* light pulses (sensor id < 0xfd), in pulses[] */
    int camera_count;      /* 0xfd entries */
    vive_light_pulse pulses[9];
} vive_lightcap_result;
hmd_result vive_decode_lightcap(const uint8_t *buf, size_t len, vive_lightcap_result *out);

/* Mainboard status 0x03 (Vive 0bb4:2c87), 64 bytes. Layout as public drivers
 * (OpenHMD, Monado) read it; PROTOCOL.md names the fields but not offsets:
 *   0 id, 1 u16 ?, 3 u8 len, 4 u16 lens_separation, 6 u16 ?, 8 u8 buttons,
 *   9..11 ?, 12 u8 proximity_change, 13 ?, 14 u16 proximity, 16 u16 ipd. */
typedef struct vive_status {
    uint16_t lens_separation_raw;
    uint8_t buttons;
    uint8_t proximity_change;
    uint16_t proximity;          /* face sensor */
    uint16_t ipd_raw;            /* IPD knob, device units */
} vive_status;
hmd_result vive_decode_status(const uint8_t *buf, size_t len, vive_status *out);

/* Feature report 0x01: the ranges exponent n (gyro 250*2^n deg/s, accel 2*2^n g). */
typedef struct vive_ranges {
    uint8_t gyro_exp, accel_exp;
} vive_ranges;
hmd_result vive_decode_ranges(const uint8_t *buf, size_t len, vive_ranges *out);

#endif
