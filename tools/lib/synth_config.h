/*
 * synth_config: the synthetic Vive's configuration, as the device holds it.
 *
 * The JSON is written here (not copied from a real headset) with the real
 * Vive's calibration and lens values, so a capture exercises the same parse
 * and optics paths. The EDID is built field by field: its first detailed
 * timing is 297 MHz, 2160+106 x 1200+264, i.e. 89.527 Hz.
 */
#ifndef HMD_TOOLS_SYNTH_CONFIG_H
#define HMD_TOOLS_SYNTH_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#include "lighthouse/lh_types.h"

#define SYNTH_EDID_LEN 128
#define SYNTH_PIXEL_CLOCK_HZ 297000000.0
#define SYNTH_H_TOTAL (2160 + 106)
#define SYNTH_V_TOTAL (1200 + 264)
#define SYNTH_REFRESH_HZ (SYNTH_PIXEL_CLOCK_HZ / ((double)SYNTH_H_TOTAL * SYNTH_V_TOTAL))

/* Calibration the config states; the sensor model inverts exactly this. */
typedef struct synth_calibration {
    double acc_bias[3], acc_scale[3];    /* m/s^2, per raw sensor axis */
    double gyro_bias[3], gyro_scale[3];  /* rad/s */
    double acc_range_m_s2;               /* full scale (4 g) */
    double gyro_range_rad_s;             /* full scale (500 deg/s) */
} synth_calibration;

void synth_config_calibration(synth_calibration *c);

/* Fills the 128-byte EDID (checksum included). */
void synth_config_edid(uint8_t edid[SYNTH_EDID_LEN]);

/* The config JSON for a seed, NUL-terminated, malloc'd (caller frees).
 * NULL on allocation failure. */
char *synth_config_json(uint64_t seed);
/* The same with a lighthouse_config block for model (NULL: none, the same
 * bytes as synth_config_json). */
char *synth_config_json_lighthouse(uint64_t seed, const lh_sensor_model *model);

/* The 64-byte GET_REPORT 0x11 replies for the JSON: {0x11, len, payload[62]},
 * payloads concatenating to a zlib stream, the last reply with len 0.
 * *reports is malloc'd (count * 64 bytes). 0 on success, -1 with err. */
int synth_config_reports(const char *json, uint8_t **reports, size_t *count, char *err,
                         size_t errcap);

#endif
