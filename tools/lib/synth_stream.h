/*
 * synth_stream: the pieces a synthetic capture is merged from.
 *
 * Each stream (config read, IMU endpoint, light-capture endpoint) yields
 * usbmon records in its own time order into a small FIFO; synth_capture
 * merges the FIFO heads by timestamp, so the file is in time order without
 * holding the capture in memory. Internal to the synthesiser.
 */
#ifndef HMD_TOOLS_SYNTH_STREAM_H
#define HMD_TOOLS_SYNTH_STREAM_H

#include <stdint.h>
#include <stdio.h>

#include "synth_imu.h"
#include "synth_motion.h"
#include "synth_rng.h"
#include "usbmon.h"

#define SYNTH_TICK_HZ 48000000.0
/* The real Vive's IMU period: consecutive samples are 47983 or 47984 ticks
 * apart in vive_cal.pcap (≈1000.34 Hz on the device clock), not 48000. */
#define SYNTH_IMU_PERIOD_TICKS 47983.5

typedef struct synth_record {
    int64_t t_ns;
    usbmon_hdr h;
    uint8_t data[64];
    uint32_t len;
} synth_record;

#define SYNTH_FIFO_CAP 16
typedef struct synth_fifo {
    synth_record r[SYNTH_FIFO_CAP];
    unsigned head, count;
} synth_fifo;

synth_record *synth_fifo_push(synth_fifo *f);
const synth_record *synth_fifo_peek(const synth_fifo *f);
void synth_fifo_pop(synth_fifo *f);

/* The device↔host clock relation, as the truth states it:
 * host_ns = offset_ns + ticks·1e9/48e6·(1 + skew_ppm·1e-6). */
typedef struct synth_clock {
    int64_t offset_ns;
    double skew_ppm;
} synth_clock;
int64_t synth_clock_host_ns(const synth_clock *c, uint64_t ticks);
/* ticks·1e9/48e6, rounded: the device clock in ns. */
int64_t synth_ticks_to_ns(uint64_t ticks);

/* Where on the bus the synthetic headset sits and how its URBs look. */
typedef struct synth_bus {
    uint16_t busnum;
    uint8_t devnum;
    uint64_t urb_ctrl, urb_imu, urb_lightcap;
} synth_bus;

/* Fills an interrupt-IN 'S' submission (no data) or 'C' completion. */
void synth_record_intr(synth_record *r, const synth_bus *b, uint8_t ep, uint64_t urb, char type,
                       int64_t t_ns, const uint8_t *data, uint32_t len);

/* The USB delay model of one endpoint. */
typedef struct synth_usb_delay {
    synth_rng rng;
    int clean;             /* 1: fixed small delay, no bursts or drops */
    int64_t last_arrival_ns;
} synth_usb_delay;
/* A delay of 0.1–2 ms, mostly near 0.2 ms (exponential tail, capped). */
int64_t synth_usb_delay_draw(synth_usb_delay *d);
/* Clamps an arrival so completions on one endpoint stay ordered, with room
 * for the resubmission record that follows each. */
int64_t synth_usb_delay_order(synth_usb_delay *d, int64_t arrival_ns);

/* The IMU endpoint. */
typedef struct synth_imu_stream {
    synth_motion motion;
    synth_imu_model model;
    synth_usb_delay usb;
    synth_rng fault_rng;
    synth_clock clock;
    synth_bus bus;
    uint64_t tick0;        /* unwrapped ticks of sample 0 (== its u32 value) */
    uint64_t n_samples;
    uint64_t next;         /* next sample index to generate */
    uint8_t seq0;
    unsigned slot0;
    int64_t host0_ns;
    /* Pending truth: the last three samples. */
    struct synth_imu_pending {
        uint64_t ticks;
        int64_t host_event_ns;
        int64_t arrival_ns; /* -1 until a delivered report carries it */
        synth_truth truth;
        synth_imu_meas meas;
        uint8_t seq;
        unsigned slot;
    } ring[3];
    /* Fault state. */
    int burst_left;        /* reports still held in a burst */
    int64_t burst_release_ns;
    int burst_pos;
    int drop_left;
    int forced_burst_done, forced_gap_done;
    uint64_t reports, dropped_reports, bursts, gaps;
    FILE *truth;
    synth_fifo fifo;
    int done;
} synth_imu_stream;

void synth_imu_stream_init(synth_imu_stream *s, uint64_t seed, synth_profile p, double seconds,
                           const synth_clock *clock, uint64_t tick0, const synth_bus *bus,
                           int clean, int noise, int64_t submit_ns, FILE *truth);
/* Generates one sample (and its report); sets done after the last. */
int synth_imu_stream_step(synth_imu_stream *s);

/* The light-capture endpoint: panel vsync, and light when `light` is set
 * (synth_light entries, up to 9 a report: a report goes when full or when
 * the next entry ends more than 1 ms after its first; a vsync entry keeps a
 * report of its own, as without light). */
struct synth_light;
typedef struct synth_vsync_stream {
    synth_usb_delay usb;
    synth_rng rng;
    synth_clock clock;
    synth_bus bus;
    double period_ticks;
    double first_ticks;    /* unwrapped ticks of vsync 0 */
    uint64_t end_ticks;    /* no vsync at or after this */
    uint64_t index;
    int clean;
    uint64_t delivered, dropped, pulses;
    uint64_t first_delivered, last_delivered; /* vsync indices; UINT64_MAX: none yet */
    FILE *truth;
    synth_fifo fifo;
    int done;
    struct synth_light *light;  /* NULL: vsync only (set after init) */
    int have_next, vsync_done;
    uint64_t next_ticks;        /* the next vsync's ticks, jitter drawn */
    uint64_t light_reports, light_entries, light_dropped;
} synth_vsync_stream;

void synth_vsync_stream_init(synth_vsync_stream *s, uint64_t seed, const synth_clock *clock,
                             const synth_bus *bus, uint64_t first_ticks, uint64_t end_ticks,
                             int clean, int64_t submit_ns, FILE *truth);
int synth_vsync_stream_step(synth_vsync_stream *s);

/* Encodes a 0x25 report: entries of {sensor, length, ticks}, rest empty. */
typedef struct synth_lightcap_entry {
    uint8_t sensor_id;
    uint16_t length;
    uint32_t ticks;
} synth_lightcap_entry;
void synth_lightcap_encode(const synth_lightcap_entry *e, int n, uint8_t out[64]);

#endif
