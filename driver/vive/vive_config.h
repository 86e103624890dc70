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
#include "lighthouse/lh_types.h"
#include "transport/transport.h"
#include "vive/vive_reports.h"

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
    /* lighthouse_config: sensor points and normals in the headset frame
     * (the IMU samples' frame), moved there from the config's tracking
     * frame (front +z) by its head block or, without one, a half turn
     * about y; count 0 when absent. */
    lh_sensor_model lighthouse;
} vive_device_desc;

/* Writes a message to err (when err_cap > 0) and returns r, so error paths
 * read `return vive_fail(HMD_ERROR_..., err, cap, "...", ...)`. */
hmd_result vive_fail(hmd_result r, char *err, size_t err_cap, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* Parses config JSON (need not be NUL-terminated). On error returns
 * HMD_ERROR_CONFIG_INVALID and writes a message naming the key to err.
 * Keys (PROTOCOL.md 3): model_number (required; picks variant and remap),
 * device_serial_number / mb_serial_number (optional, ""), device_vid/pid
 * (optional, 0). IMU keys at top level (Vive) or under "imu" (the others):
 * acc_bias, gyro_bias required; acc_scale, gyro_scale optional (1,1,1; the
 * Index has no gyro_scale). device.eye_target_width/height_in_pixels
 * required; device.physical_aspect_x_over_y optional (else width/height);
 * device.persistence, lens_separation optional (0). display_edid: hex string
 * or array of hex strings, the first non-empty one decoded (first 256 bytes
 * kept). tracking_to_eye_transform: 2 eyes, each with distortion (green),
 * distortion_red, distortion_blue, grow_for_undistort, undistort_r2_cutoff,
 * intrinsics (required), extrinsics or eye_to_head (3x3 or 3x4, optional,
 * identity). DPOLY3 channels get k4 = coeffs[3] forced to 0.
 * Refresh: from the EDID when it gives 30..240 Hz (refresh_from_edid = 1),
 * else vive_default_refresh_hz(variant). Ranges: n = 1 defaults (+-500 deg/s,
 * +-4 g) until vive_config_apply_ranges. Numbers must be finite; JSON nested
 * deeper than VIVE_CONFIG_JSON_DEPTH is refused without recursion. Every
 * calibration and lens number has a physical range (vive_config_parse.c);
 * outside it the message names the key, the value and the range.
 * lighthouse_config optional: modelPoints and modelNormals (same count,
 * 1..LH_MAX_SENSORS, points within 1 m, normals unit to 1e-3), channelMap
 * optional (identity; entry i the report id of model sensor i, each id
 * 0..31 once; lh_sensor_model.channel_map is its inverse); head optional
 * (plus_x, plus_z unit and at right angles, position within 1 m: the
 * headset frame in the tracking frame; absent: a half turn about y, the
 * Vive's). */
hmd_result vive_config_parse(const char *json, size_t len, vive_device_desc *out,
                             char *err, size_t err_cap);

/* Inflates a zlib stream (<= VIVE_CONFIG_ZLIB_MAX in, <= VIVE_CONFIG_JSON_MAX out).
 * HMD_ERROR_CONFIG_CORRUPT on bad data, HMD_ERROR_CONFIG_INCOMPLETE on a cut stream. */
hmd_result vive_config_inflate(const uint8_t *z, size_t zlen, char *json, size_t json_cap,
                               size_t *json_len, char *err, size_t err_cap);

/* The whole config read over a transport: 0x10, 0x11..., inflate, parse, and
 * the 0x01 ranges (falls back to n = 1 when the device does not answer). */
hmd_result vive_config_read(transport *t, vive_device_desc *out, char *err, size_t err_cap);

/* Added. Variant from model_number, case-insensitive prefix: "Vive MV" Vive,
 * "Vive_Pro MV" Pro, "VIVE_Pro 2 MV"/"VIVE_Pro 2 PV" Pro 2, "Utah MP" Index;
 * anything else HMD_VARIANT_UNKNOWN. */
hmd_variant vive_variant_from_model(const char *model);
/* Added. Raw sensor -> headset frame: Vive (x, -y, -z); Index and every other
 * variant (the 28de:2300 sensor board: Pro, Pro 2, unknown) (-y, -x, -z). */
void vive_axis_remap_for_variant(hmd_variant v, vive_axis_remap *out);
/* Added. Nominal refresh when the EDID gives none: Vive 297 MHz /
 * (2266 x 1464) = 89.527 Hz (PROTOCOL.md 5); Pro, Pro 2, Index, unknown 90 Hz
 * (the Index also runs 80/120/144, which only its EDID or the host can tell). */
#define VIVE_REFRESH_HZ_VIVE (297e6 / (2266.0 * 1464.0))
#define VIVE_REFRESH_HZ_DEFAULT 90.0
double vive_default_refresh_hz(hmd_variant v);
/* Added. Sets acc_range_m_s2 = 2*2^accel_exp g and gyro_range_rad_s =
 * 250*2^gyro_exp deg/s (g = 9.80665) and ranges_from_device. */
void vive_config_apply_ranges(vive_device_desc *d, const vive_ranges *r, int from_device);

/* Applies calibration + remap: raw counts -> SI in the headset frame, and the
 * saturation flags (raw at +32767 or -32768 on an axis). Per raw axis
 * value = raw * full_scale / 32768 * scale - bias (PROTOCOL.md 2's formula;
 * libsurvive's (raw*fs/32768 - bias)*scale differs by < 0.2 %), then
 * out[i] = sign[i] * value[src[i]]. Flags name the OUTPUT (headset) axis. */
void vive_calibrate(const vive_device_desc *d, const int16_t acc[3], const int16_t gyro[3],
                    double acc_out[3], double gyro_out[3], uint32_t *flags_out);

/* Refresh rate from an EDID's first detailed timing descriptor; 0 when absent/bad. */
double vive_edid_refresh_hz(const uint8_t *edid, size_t len);

#endif
