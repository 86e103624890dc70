/*
 * lh_types: the values the lighthouse stage passes between its parts.
 *
 * Light enters as generation-specific wire data (LH1 0x25 pulses, LH2 0x28
 * reports, libsurvive .rec lines); each decoder turns it into lh_hit angles
 * and lh_station_info calibration. Everything downstream (base-station
 * calibration, solvers, the tracker) sees only these types, so a solver does
 * not care which generation it is fed.
 *
 * Units: ticks are unwrapped 48 MHz device ticks (the IMU's clock); angles
 * in radians; positions in metres, headset frame (x right, y up, z back).
 * Thread rules: plain values, no shared state.
 */
#ifndef HMD_LH_TYPES_H
#define HMD_LH_TYPES_H

#include <stdint.h>

#define LH_MAX_SENSORS 32   /* Vive and Index both carry 32 */
#define LH_MAX_STATIONS 16  /* LH2 channels 0..15; LH1 uses slots 0 and 1 */

typedef enum lh_gen { LH_GEN1 = 1, LH_GEN2 = 2 } lh_gen;

/* One sweep hit turned into an angle: what every solver consumes.
 * LH1: axis 0 is the first rotor (sync axis bit 0), axis 1 the second;
 *      angle 0 at the centre of the sweep slot, pi per 400,000 ticks.
 * LH2: axis is the laser plane (0 or 1), angle as libsurvive's B lines
 *      define it (checked against them in the tests). */
typedef struct lh_hit {
    uint64_t ticks;        /* of the hit (pulse start + length / 2 for LH1) */
    double angle_rad;
    uint16_t length_ticks; /* pulse length where the wire gives one, else 0 */
    uint8_t gen;           /* lh_gen */
    uint8_t station;       /* slot < LH_MAX_STATIONS: LH1 0/1, LH2 the channel */
    uint8_t axis;          /* 0 or 1 */
    uint8_t sensor;        /* model index (after the channel map) */
} lh_hit;

/* A station's factory calibration for one axis (OOTX). All zero is the
 * nominal model: a cold start uses it until OOTX arrives. LH1 uses the
 * first five; ogee terms are LH2 only. */
typedef struct lh_axis_cal {
    float phase, tilt, curve, gib_phase, gib_mag, ogee_phase, ogee_mag;
} lh_axis_cal;

/* What OOTX says of one base station. */
typedef struct lh_station_info {
    int have_ootx;         /* 0 until a frame with a good CRC decoded */
    uint32_t id;           /* serial id from OOTX */
    uint16_t fw_version;
    uint8_t channel;       /* LH2 channel (0..15, OOTX mode & 0x7f); LH1 0 */
    uint8_t mode;
    uint8_t faults;
    float gravity[3];      /* station's gravity direction, its own frame */
    lh_axis_cal axis[2];
} lh_station_info;

/* The headset's sensors, from the config's lighthouse_config block. */
typedef struct lh_sensor_model {
    int count;                          /* 0: no model (no lighthouse_config) */
    double pos_m[LH_MAX_SENSORS][3];    /* headset frame */
    double normal[LH_MAX_SENSORS][3];   /* unit */
    /* report sensor id -> model index (Index channelMap); identity where the
     * config has none; -1 for an id no model index answers. */
    int8_t channel_map[LH_MAX_SENSORS];
} lh_sensor_model;

#endif
