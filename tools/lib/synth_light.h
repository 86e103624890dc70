/*
 * synth_light: two Lighthouse 1.0 base stations lighting the synthetic
 * headset, as light entries (sensor id, pulse length, start ticks) in time
 * order, for the light-capture endpoint (synth_stream_vsync.c packs them
 * into 0x25 reports beside the vsync entries).
 *
 * What it models (the numbers PROTOCOL.md 8 gives, as measured on
 * vive_cal.pcap.gz):
 * - slots of 400,000 ticks; station 0 flashes at the slot's start, station 1
 *   SYNTH_LH_PAIR_TICKS later; the sweeping rotor cycles station 0 axis 0,
 *   0/1, 1/0, 1/1 over four slots; each sync's length is 2950 + 500 k
 *   ticks, k = 4 skip + 2 data + axis, the data bit the station's next OOTX
 *   bit (its info block, repeated frame after frame);
 * - a sensor sees a station (flash and sweep) only when its normal faces
 *   it and both axes' angles are within +-60 degrees;
 * - a hit's centre is at sync + 200,000 + angle * 400,000 / pi ticks, the
 *   angle that of the headset's pose at the hit's own time (iterated), with
 *   timing noise as vive_cal shows it: a small one per hit and a larger
 *   one shared by every hit of a sweep; each sensor sees a station's flash
 *   start at its own
 *   fixed offset (as on vive_cal, where one sensor's offset from the
 *   flash's median varies by 0.3-2 ticks while the offsets spread over
 *   -10..+170), and lengths +-100 around their nominal values (none of it
 *   when clean);
 * - optional reflections: a second hit on a sensor already hit in a sweep
 *   (the decoder drops both), stray short pulses between sweeps (outside
 *   any sweep window), and a lone reflection on a sensor the sweep did not
 *   light, at an angle near a direct hit's (only the solver can refuse it).
 * Angles: lh_project's forward model (driver/lighthouse/lh_project.h: its
 * frames and signs) with each station's factory calibration applied, the
 * same terms its OOTX carries (the truth's station rows say cal_applied 1);
 * a sensor lights when lh_visible says its normal faces the station.
 *
 * Truth (rows in the capture's truth CSV, kinds in synth_truth_header):
 * "station" rows (once, at the start: pose station->world and the info
 * block), "hit" rows (each true sweep hit: its centre ticks and true angle),
 * "reflection" rows (each lone reflection: its centre ticks).
 * Thread rules: one generator per thread. Deterministic for a seed.
 */
#ifndef HMD_TOOLS_SYNTH_LIGHT_H
#define HMD_TOOLS_SYNTH_LIGHT_H

#include <stdint.h>
#include <stdio.h>

#include "lighthouse/lh_types.h"
#include "synth_motion.h"
#include "synth_rng.h"

#define SYNTH_LH_STATIONS 2
#define SYNTH_LH_SLOT_TICKS 400000
#define SYNTH_LH_PAIR_TICKS 19580
#define SYNTH_LH_OOTX_BITS_MAX 1024
#define SYNTH_LH_QUEUE_MAX 256

typedef struct synth_lh_station {
    double pos[3];        /* world, m */
    double rot[3][3];     /* station -> world (columns: the station's axes) */
    lh_station_info info; /* what its OOTX carries */
    uint8_t ootx_bits[SYNTH_LH_OOTX_BITS_MAX];
    size_t ootx_len, ootx_pos;
} synth_lh_station;

typedef struct synth_light_entry {
    uint8_t sensor;       /* as on the wire (the synthetic model's map is the identity) */
    uint16_t length;
    uint64_t start;       /* unwrapped ticks */
} synth_light_entry;

typedef struct synth_light {
    synth_lh_station st[SYNTH_LH_STATIONS];
    lh_sensor_model model;
    synth_motion motion;
    uint64_t tick0;       /* ticks of motion time 0 (the first IMU sample) */
    uint64_t slot0;       /* ticks of slot 0's station-0 flash */
    uint64_t end_ticks;   /* no slot starts at or after this */
    uint64_t slot;        /* next slot to generate */
    int clean, reflections;
    synth_rng rng;
    synth_light_entry q[SYNTH_LH_QUEUE_MAX];
    int qn, qpos;
    FILE *truth;
    uint64_t syncs, hits, extra_pulses, occluded;
    double flash_offset[SYNTH_LH_STATIONS][LH_MAX_SENSORS]; /* ticks */
} synth_light;

/* The synthetic headset's 32 sensors: points on the front, sides, top and
 * bottom of a 18 x 10 x 14 cm box around the IMU, normals outward (headset
 * frame, front is -z), identity channel map. */
void synth_light_model(lh_sensor_model *m);
/* Station s's factory terms (s = 0, 1), what its OOTX carries: two axes. */
const lh_axis_cal *synth_light_station_cal(int s);

/* Sets up the stations (fixed poses in front of the headset, factory
 * calibration, OOTX bits), writes the station truth rows. Light runs from
 * first_ticks to end_ticks. */
void synth_light_init(synth_light *l, uint64_t seed, synth_profile profile, uint64_t tick0,
                      uint64_t first_ticks, uint64_t end_ticks, int clean, int reflections,
                      FILE *truth);

/* The i-th upcoming entry (ordered by pulse end), generating slots as
 * needed; NULL past the end. */
const synth_light_entry *synth_light_peek(synth_light *l, int i);
/* Consumes the next entry. */
void synth_light_pop(synth_light *l);

/* IEEE binary16, round to nearest (what the OOTX block stores). */
uint16_t synth_half_from_float(float f);

#endif
