/*
 * vive_config: the headset's JSON config -> a device description.
 *
 * The config is read with feature reports 0x10 (start) and 0x11 (chunks
 * `{id, len, payload[62]}` until len == 0); the payload is a zlib stream of
 * at most 16 KiB that inflates to at most 64 KiB of JSON (PROTOCOL.md 3).
 * Parsed with json-c with a bounded nesting depth.
 *
 * Everything downstream (calibration, optics, timing) reads the description,
 * never the JSON. Units: SI (m, m/s^2, rad/s, Hz, s).
 * Thread rules: none.
 */
#ifndef HMD_VIVE_CONFIG_H
#define HMD_VIVE_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"
#include "transport/transport.h"

#define VIVE_CONFIG_ZLIB_MAX (16 * 1024)
#define VIVE_CONFIG_JSON_MAX (64 * 1024)
#define VIVE_CONFIG_JSON_DEPTH 64

typedef enum vive_distortion_type {
    VIVE_DISTORT_DPOLY3 = 0,
    VIVE_DISTORT_DPOLY3_SCALED = 1
} vive_distortion_type;

/* One colour channel's lens map (PROTOCOL.md 4). coeffs[3] (k4) is 0 for DPOLY3. */
typedef struct vive_lens_channel {
    vive_distortion_type type;
    double center[2];
    double coeffs[8];
} vive_lens_channel;

enum { VIVE_CHANNEL_RED = 0, VIVE_CHANNEL_GREEN = 1, VIVE_CHANNEL_BLUE = 2 };

typedef struct vive_eye {
    vive_lens_channel channel[3];  /* red, green, blue */
    double grow_for_undistort;
    double undistort_r2_cutoff;
    double intrinsics[3][3];
    double eye_to_head[3][4];      /* rotation | translation (m); identity when absent */
} vive_eye;

/* Axis remap raw sensor -> headset frame: out[i] = sign[i] * raw[src[i]]. */
typedef struct vive_axis_remap {
    int src[3];
    int sign[3];
} vive_axis_remap;

typedef struct vive_device_desc {
    hmd_device_info info;        /* model, serials, variant, sizes, IMU calibration */
    vive_axis_remap remap;
    vive_eye eye[2];             /* 0 left, 1 right */
    uint8_t edid[256];
    size_t edid_len;             /* 0 when the config has none */
} vive_device_desc;

/* Parses config JSON (need not be NUL-terminated). On error returns
 * HMD_ERROR_CONFIG_INVALID and writes a message naming the key to err. */
hmd_result vive_config_parse(const char *json, size_t len, vive_device_desc *out,
                             char *err, size_t err_cap);

/* Inflates a zlib stream (<= VIVE_CONFIG_ZLIB_MAX in, <= VIVE_CONFIG_JSON_MAX out).
 * HMD_ERROR_CONFIG_CORRUPT on bad data, HMD_ERROR_CONFIG_INCOMPLETE on a cut stream. */
hmd_result vive_config_inflate(const uint8_t *z, size_t zlen, char *json, size_t json_cap,
                               size_t *json_len, char *err, size_t err_cap);

/* The whole config read over a transport: 0x10, 0x11..., inflate, parse, and
 * the 0x01 ranges (falls back to n = 1 when the device does not answer). */
hmd_result vive_config_read(transport *t, vive_device_desc *out, char *err, size_t err_cap);

/* Applies calibration + remap: raw counts -> SI in the headset frame, and the
 * saturation flags (raw at +32767 or -32768 on an axis). */
void vive_calibrate(const vive_device_desc *d, const int16_t acc[3], const int16_t gyro[3],
                    double acc_out[3], double gyro_out[3], uint32_t *flags_out);

/* Refresh rate from an EDID's first detailed timing descriptor; 0 when absent/bad. */
double vive_edid_refresh_hz(const uint8_t *edid, size_t len);

#endif
