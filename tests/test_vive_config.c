/* Tests of the config path: JSON parse (Vive-like and Index-like shapes, and
 * every kind of bad input), inflate limits, the chunked read over a fake
 * transport, ranges, and calibration + axis remap + saturation. */
#include <ctype.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>
#include <zlib.h>

#include "optics_fixtures.h"
#include "vive/vive_config.h"
#include "vive/vive_reports.h"

#define G 9.80665

/* JSON is written with single quotes for legibility; this turns them into
 * double quotes (no test string needs a literal single quote). */
static char *js(const char *tmpl)
{
    char *s = strdup(tmpl);
    assert_non_null(s);
    for (char *p = s; *p; p++)
        if (*p == '\'')
            *p = '"';
    return s;
}

/* Replaces the first occurrence of from (which must be there) with to. */
static char *replace(const char *src, const char *from, const char *to)
{
    const char *at = strstr(src, from);
    if (!at)
        fail_msg("test bug: '%s' not in the template", from);
    size_t a = (size_t)(at - src), fl = strlen(from), tl = strlen(to), sl = strlen(src);
    char *out = malloc(sl - fl + tl + 1);
    assert_non_null(out);
    memcpy(out, src, a);
    memcpy(out + a, to, tl);
    memcpy(out + a + tl, at + fl, sl - a - fl + 1);
    return out;
}

#define VIVE_EYE(CX, TX)                                                                       \
    "{'distortion': {'type': 'DISTORT_DPOLY3', 'center_x': " #CX ", 'center_y': -0.006,"      \
    " 'coeffs': [-0.225, -0.027, -0.041, 0.5, 0, 0, 0, 0]},"                                   \
    " 'distortion_red': {'type': 'DISTORT_DPOLY3', 'center_x': " #CX ", 'center_y': -0.006,"  \
    " 'coeffs': [-0.19, -0.078, -0.014, 0, 0, 0, 0, 0]},"                                      \
    " 'distortion_blue': {'type': 'DISTORT_DPOLY3', 'center_x': " #CX ", 'center_y': -0.006," \
    " 'coeffs': [-0.267, 0.039, -0.079, 0, 0, 0, 0, 0]},"                                      \
    " 'grow_for_undistort': 0.6, 'undistort_r2_cutoff': 1.137,"                                \
    " 'intrinsics': [[1.2135, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, -1]],"                 \
    " 'extrinsics': [[1, 0, 0, " #TX "], [0, 1, 0, 0], [0, 0, 1, 0]]}"

static const char VIVE_JSON[] =
    "{'model_number': 'Vive MV', 'device_serial_number': 'LHR-TEST0001',"
    " 'mb_serial_number': 'MB-42', 'device_vid': 10462, 'device_pid': 8192,"
    " 'device_class': 'hmd',"
    " 'acc_bias': [0.1, -0.2, 0.3], 'acc_scale': [1.001, 0.999, 0.9986],"
    " 'gyro_bias': [0.01, -0.02, 0.03], 'gyro_scale': [1.0, 1.0, 1.0],"
    " 'device': {'eye_target_width_in_pixels': 1080, 'eye_target_height_in_pixels': 1200,"
    " 'physical_aspect_x_over_y': 0.9, 'persistence': 0.0111},"
    " 'lens_separation': 0.0622, 'display_edid': ['', ''],"
    " 'lighthouse_config': {'modelPoints': [[0.08, 0.01, 0.04], [-0.08, 0.01, 0.04]],"
    " 'modelNormals': [[1, 0, 0], [-0.6, 0, 0.8]]},"
    " 'tracking_to_eye_transform': [" VIVE_EYE(0.0888, 0.0311) ", " VIVE_EYE(-0.0931, -0.0311) "]}";

#define INDEX_EYE(CX, RY)                                                                      \
    "{'distortion': {'type': 'DISTORT_DPOLY3_SCALED', 'center_x': " #CX ", 'center_y': 0.0058," \
    " 'coeffs': [-0.2437, -0.0104, -0.0352, -0.0014]},"                                        \
    " 'distortion_red': {'type': 'DISTORT_DPOLY3_SCALED', 'center_x': 0.0197,"                 \
    " 'center_y': 0.0058, 'coeffs': [-0.2396, -0.0096, -0.0337, -0.0056]},"                    \
    " 'distortion_blue': {'type': 'DISTORT_DPOLY3_SCALED', 'center_x': 0.0188,"                \
    " 'center_y': 0.0058, 'coeffs': [-0.2564, -0.0015, -0.0436, 0.0057]},"                     \
    " 'eye_to_head': [[0.99619472, 0, " #RY "], [0, 1, 0], [-0.0871557444, 0, 0.99619472]],"   \
    " 'grow_for_undistort': 0.6, 'undistort_r2_cutoff': 1.34,"                                 \
    " 'intrinsics': [[1.2629, 0, -0.0193], [0, 1.1353, 0.0052], [0, 0, -1]]}"

static const char INDEX_JSON[] =
    "{'model_number': 'Utah MP', 'device_serial_number': 'LHR-IDX00001',"
    " 'device_vid': 10462, 'device_pid': 8960,"
    " 'imu': {'acc_bias': [0.0002, -0.067, 0.0405], 'acc_scale': [0.9993, 0.9986, 1.0004],"
    " 'gyro_bias': [-0.015, -0.0039, 0.0266], 'plus_x': [0, -1, 0], 'plus_z': [0, 0, 1],"
    " 'position': [-0.053, 0.037, 0.057]},"
    " 'head': {'plus_x': [-1, 0, 0], 'plus_z': [0, 0, -1], 'position': [0, 0, -0.011]},"
    " 'device': {'eye_target_width_in_pixels': 1440, 'eye_target_height_in_pixels': 1600},"
    " 'display_edid': ['', ''],"
    " 'tracking_to_eye_transform': [" INDEX_EYE(0.0193, 0.0871557444) ", "
    INDEX_EYE(-0.0141, -0.0871557444) "]}";

static hmd_result parse_str(const char *json, vive_device_desc *d, char *err, size_t cap)
{
    return vive_config_parse(json, strlen(json), d, err, cap);
}

static void test_parse_vive(void **state)
{
    (void)state;
    char *j = js(VIVE_JSON);
    vive_device_desc d;
    char err[256] = "x";
    assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_SUCCESS);
    assert_string_equal(err, "");
    assert_string_equal(d.info.model, "Vive MV");
    assert_string_equal(d.info.serial, "LHR-TEST0001");
    assert_string_equal(d.info.mainboard_serial, "MB-42");
    assert_int_equal(d.info.variant, HMD_VARIANT_VIVE);
    assert_int_equal(d.info.usb_vid, 0x28de);
    assert_int_equal(d.info.usb_pid, 0x2000);
    assert_int_equal(d.info.eye_width_px, 1080);
    assert_int_equal(d.info.eye_height_px, 1200);
    assert_float_equal(d.info.aspect_x_over_y, 0.9, 1e-12);
    assert_float_equal(d.info.persistence_s, 0.0111, 1e-12);
    assert_float_equal(d.info.lens_separation_m, 0.0622, 1e-12);
    assert_float_equal(d.info.refresh_hz, 297e6 / (2266.0 * 1464.0), 1e-9);
    assert_int_equal(d.info.refresh_from_edid, 0);
    assert_int_equal(d.edid_len, 0);
    const hmd_imu_calibration *c = &d.info.imu;
    assert_float_equal(c->acc_bias[1], -0.2, 1e-12);
    assert_float_equal(c->acc_scale[2], 0.9986, 1e-12);
    assert_float_equal(c->gyro_bias[2], 0.03, 1e-12);
    assert_float_equal(c->gyro_scale[0], 1.0, 1e-12);
    assert_float_equal(c->acc_range_m_s2, 4 * G, 1e-12);
    assert_float_equal(c->gyro_range_rad_s, 500 * M_PI / 180, 1e-12);
    assert_int_equal(c->ranges_from_device, 0);
    /* Vive remap: (x, -y, -z). */
    assert_int_equal(d.remap.src[0], 0);
    assert_int_equal(d.remap.src[1], 1);
    assert_int_equal(d.remap.src[2], 2);
    assert_int_equal(d.remap.sign[0], 1);
    assert_int_equal(d.remap.sign[1], -1);
    assert_int_equal(d.remap.sign[2], -1);
    for (int e = 0; e < 2; e++) {
        const vive_eye *eye = &d.eye[e];
        assert_int_equal(eye->channel[VIVE_CHANNEL_GREEN].type, VIVE_DISTORT_DPOLY3);
        assert_float_equal(eye->channel[VIVE_CHANNEL_GREEN].coeffs[0], -0.225, 1e-12);
        /* DPOLY3: the 0.5 in the k4 slot is forced to 0 (PROTOCOL.md 4). */
        assert_true(eye->channel[VIVE_CHANNEL_GREEN].coeffs[3] == 0);
        assert_float_equal(eye->channel[VIVE_CHANNEL_RED].coeffs[1], -0.078, 1e-12);
        assert_float_equal(eye->channel[VIVE_CHANNEL_BLUE].coeffs[0], -0.267, 1e-12);
        assert_float_equal(eye->channel[VIVE_CHANNEL_RED].center[1], -0.006, 1e-12);
        assert_float_equal(eye->grow_for_undistort, 0.6, 1e-12);
        assert_float_equal(eye->undistort_r2_cutoff, 1.137, 1e-12);
        assert_float_equal(eye->intrinsics[0][0], 1.2135, 1e-12);
        assert_float_equal(eye->intrinsics[2][2], -1, 1e-12);
        assert_true(eye->eye_to_head[0][0] == 1 && eye->eye_to_head[1][1] == 1 &&
                    eye->eye_to_head[2][2] == 1 && eye->eye_to_head[0][1] == 0);
    }
    assert_float_equal(d.eye[0].channel[VIVE_CHANNEL_GREEN].center[0], 0.0888, 1e-12);
    assert_float_equal(d.eye[1].channel[VIVE_CHANNEL_GREEN].center[0], -0.0931, 1e-12);
    assert_float_equal(d.eye[0].eye_to_head[0][3], 0.0311, 1e-12);
    assert_float_equal(d.eye[1].eye_to_head[0][3], -0.0311, 1e-12);
    /* the sensor model: two sensors, no channelMap (identity, -1 past it);
     * no head block, so the Vive's tracking frame: x and z turned over */
    assert_int_equal(d.lighthouse.count, 2);
    assert_float_equal(d.lighthouse.pos_m[1][0], 0.08, 1e-12);
    assert_float_equal(d.lighthouse.pos_m[1][1], 0.01, 1e-12);
    assert_float_equal(d.lighthouse.pos_m[1][2], -0.04, 1e-12);
    assert_float_equal(d.lighthouse.normal[1][0], 0.6, 1e-12);
    assert_float_equal(d.lighthouse.normal[1][2], -0.8, 1e-12);
    assert_int_equal(d.lighthouse.channel_map[0], 0);
    assert_int_equal(d.lighthouse.channel_map[1], 1);
    assert_int_equal(d.lighthouse.channel_map[2], -1);
    assert_int_equal(d.lighthouse.channel_map[LH_MAX_SENSORS - 1], -1);
    free(j);
}

/* A head block moves the sensor model into the headset frame: axes and
 * origin as the block states them. */
static void test_lighthouse_head_block(void **state)
{
    (void)state;
    char *t = replace(VIVE_JSON, "'lighthouse_config': {",
                      "'head': {'plus_x': [0, 0, 1], 'plus_z': [-1, 0, 0], 'position': [0.01, 0.02, 0.03]}, "
                      "'lighthouse_config': {");
    char *j = js(t);
    vive_device_desc d;
    char err[256];
    assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_SUCCESS);
    /* sensor 1 at (-0.08, 0.01, 0.04), normal (-0.6, 0, 0.8) in the config's
     * frame; head x = config +z, head z = config -x, head y = config y */
    assert_float_equal(d.lighthouse.pos_m[1][0], 0.04 - 0.03, 1e-12);
    assert_float_equal(d.lighthouse.pos_m[1][1], 0.01 - 0.02, 1e-12);
    assert_float_equal(d.lighthouse.pos_m[1][2], 0.08 + 0.01, 1e-12);
    assert_float_equal(d.lighthouse.normal[1][0], 0.8, 1e-12);
    assert_float_equal(d.lighthouse.normal[1][1], 0.0, 1e-12);
    assert_float_equal(d.lighthouse.normal[1][2], 0.6, 1e-12);
    free(t);
    free(j);
}

static void test_parse_index(void **state)
{
    (void)state;
    char *j = js(INDEX_JSON);
    vive_device_desc d;
    char err[256];
    assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(d.info.variant, HMD_VARIANT_INDEX);
    assert_string_equal(d.info.mainboard_serial, "");
    assert_int_equal(d.info.usb_pid, 0x2300);
    assert_float_equal(d.info.imu.acc_bias[1], -0.067, 1e-12);
    assert_float_equal(d.info.imu.acc_scale[0], 0.9993, 1e-12);
    assert_float_equal(d.info.imu.gyro_bias[2], 0.0266, 1e-12);
    for (int i = 0; i < 3; i++) /* the Index has no gyro_scale */
        assert_true(d.info.imu.gyro_scale[i] == 1.0);
    /* No physical_aspect: width / height. */
    assert_float_equal(d.info.aspect_x_over_y, 1440.0 / 1600.0, 1e-12);
    assert_true(d.info.persistence_s == 0 && d.info.lens_separation_m == 0);
    assert_float_equal(d.info.refresh_hz, 90.0, 1e-12);
    /* Index remap: (-y, -x, -z). */
    assert_int_equal(d.remap.src[0], 1);
    assert_int_equal(d.remap.src[1], 0);
    assert_int_equal(d.remap.src[2], 2);
    assert_int_equal(d.remap.sign[0], -1);
    assert_int_equal(d.remap.sign[1], -1);
    assert_int_equal(d.remap.sign[2], -1);
    const vive_eye *l = &d.eye[0], *r = &d.eye[1];
    assert_int_equal(l->channel[VIVE_CHANNEL_GREEN].type, VIVE_DISTORT_DPOLY3_SCALED);
    /* SCALED keeps its 4th coefficient; missing slots 5..8 are 0. */
    assert_float_equal(l->channel[VIVE_CHANNEL_GREEN].coeffs[3], -0.0014, 1e-12);
    assert_float_equal(l->channel[VIVE_CHANNEL_BLUE].coeffs[3], 0.0057, 1e-12);
    assert_true(l->channel[VIVE_CHANNEL_GREEN].coeffs[4] == 0);
    /* eye_to_head 3x3: rotation read, translation 0. */
    assert_float_equal(l->eye_to_head[0][2], 0.0871557444, 1e-12);
    assert_float_equal(r->eye_to_head[0][2], -0.0871557444, 1e-12);
    assert_float_equal(l->eye_to_head[2][0], -0.0871557444, 1e-12);
    assert_true(l->eye_to_head[0][3] == 0 && l->eye_to_head[1][3] == 0 &&
                l->eye_to_head[2][3] == 0);
    free(j);
}

static void test_variants(void **state)
{
    (void)state;
    assert_int_equal(vive_variant_from_model("Vive MV"), HMD_VARIANT_VIVE);
    assert_int_equal(vive_variant_from_model("VIVE MV.2"), HMD_VARIANT_VIVE);
    assert_int_equal(vive_variant_from_model("Vive_Pro MV"), HMD_VARIANT_VIVE_PRO);
    assert_int_equal(vive_variant_from_model("VIVE_Pro MV"), HMD_VARIANT_VIVE_PRO);
    assert_int_equal(vive_variant_from_model("VIVE_Pro 2 MV"), HMD_VARIANT_VIVE_PRO2);
    assert_int_equal(vive_variant_from_model("VIVE_Pro 2 PV"), HMD_VARIANT_VIVE_PRO2);
    assert_int_equal(vive_variant_from_model("utah mp"), HMD_VARIANT_INDEX);
    assert_int_equal(vive_variant_from_model("Vive"), HMD_VARIANT_UNKNOWN);
    assert_int_equal(vive_variant_from_model(""), HMD_VARIANT_UNKNOWN);
    assert_int_equal(vive_variant_from_model(NULL), HMD_VARIANT_UNKNOWN);
    assert_float_equal(vive_default_refresh_hz(HMD_VARIANT_VIVE), 89.527, 1e-3);
    assert_float_equal(vive_default_refresh_hz(HMD_VARIANT_VIVE_PRO), 90, 0);
    assert_float_equal(vive_default_refresh_hz(HMD_VARIANT_UNKNOWN), 90, 0);

    /* An unknown model still parses, with the 2300-board remap. */
    char *t = replace(VIVE_JSON, "'Vive MV'", "'Foo HMD 3'");
    char *j = js(t);
    vive_device_desc d;
    char err[256];
    assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(d.info.variant, HMD_VARIANT_UNKNOWN);
    assert_string_equal(d.info.model, "Foo HMD 3");
    assert_int_equal(d.remap.src[0], 1);
    assert_float_equal(d.info.refresh_hz, 90, 0);
    free(t);
    free(j);
}

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void edid_hex(char *out, uint16_t clock_10khz, uint16_t htot_blank, uint16_t vblank)
{
    uint8_t e[128] = {0, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0};
    uint8_t *d = e + 54;
    put16(d, clock_10khz);
    uint16_t ha = 2160, va = 1200;
    d[2] = (uint8_t)ha;
    d[3] = (uint8_t)htot_blank;
    d[4] = (uint8_t)(((ha >> 8) << 4) | (htot_blank >> 8));
    d[5] = (uint8_t)va;
    d[6] = (uint8_t)vblank;
    d[7] = (uint8_t)(((va >> 8) << 4) | (vblank >> 8));
    for (int i = 0; i < 128; i++)
        sprintf(out + 2 * i, "%02X", e[i]);
}

static void test_edid_in_config(void **state)
{
    (void)state;
    char hex[300], repl[400];
    vive_device_desc d;
    char err[256];
    /* A hex string: 297 MHz over 2266 x 1464 = the Vive's 89.53 Hz, from EDID. */
    edid_hex(hex, 29700, 106, 264);
    snprintf(repl, sizeof repl, "'display_edid': '%s'", hex);
    char *t = replace(VIVE_JSON, "'display_edid': ['', '']", repl);
    char *j = js(t);
    assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(d.edid_len, 128);
    assert_int_equal(d.edid[1], 0xff);
    assert_int_equal(d.info.refresh_from_edid, 1);
    assert_float_equal(d.info.refresh_hz, 89.527, 1e-3);
    free(t);
    free(j);
    /* An array whose first entry is empty: the first non-empty one counts. A
     * 120 Hz timing on an Index: 2266 x 1464 x 120 = 398.07 MHz -> 39807. */
    edid_hex(hex, 39807, 106, 264);
    snprintf(repl, sizeof repl, "'display_edid': ['', '%s']", hex);
    t = replace(INDEX_JSON, "'display_edid': ['', '']", repl);
    j = js(t);
    assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(d.info.refresh_from_edid, 1);
    assert_float_equal(d.info.refresh_hz, 120.0, 0.01);
    free(t);
    free(j);
    /* A timing of 600 Hz is not a headset panel: the variant default wins. */
    edid_hex(hex, 65000, 0, 0);
    snprintf(repl, sizeof repl, "'display_edid': '%s'", hex);
    t = replace(VIVE_JSON, "'display_edid': ['', '']", repl);
    j = js(t);
    assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(d.info.refresh_from_edid, 0);
    assert_float_equal(d.info.refresh_hz, VIVE_REFRESH_HZ_VIVE, 1e-9);
    free(t);
    free(j);
    /* Not hex, odd length, wrong type: refused, naming the key. */
    static const char *const bad[] = {"'display_edid': 'zz00'", "'display_edid': '000'",
                                      "'display_edid': 5", "'display_edid': ['', 7]"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        t = replace(VIVE_JSON, "'display_edid': ['', '']", bad[i]);
        j = js(t);
        assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
        assert_non_null(strstr(err, "display_edid"));
        free(t);
        free(j);
    }
}

/* Bad inputs: each is one change to the Vive template, with the part of the
 * message that must name what is wrong. */
static void test_bad_configs(void **state)
{
    (void)state;
    static const struct {
        const char *from, *to, *msg;
    } cases[] = {
        {"'acc_bias': [0.1, -0.2, 0.3], ", "", "'acc_bias' is missing"},
        {"'acc_bias': [0.1, -0.2, 0.3]", "'acc_bias': 'x'", "'acc_bias' must be an array of 3 numbers"},
        {"'acc_bias': [0.1, -0.2, 0.3]", "'acc_bias': [0.1, -0.2]", "'acc_bias' must be an array of 3"},
        {"'acc_bias': [0.1, -0.2, 0.3]", "'acc_bias': [0.1, 'a', 0.3]", "'acc_bias' must be an array"},
        {"'gyro_bias': [0.01, -0.02, 0.03]", "'gyro_bias': [NaN, 0, 0]", "'gyro_bias'"},
        {"'gyro_bias': [0.01, -0.02, 0.03]", "'gyro_bias': [0, -Infinity, 0]", "'gyro_bias'"},
        {"'gyro_bias': [0.01, -0.02, 0.03], ", "", "'gyro_bias' is missing"},
        {"'acc_scale': [1.001, 0.999, 0.9986]", "'acc_scale': {}", "'acc_scale'"},
        {"'lens_separation': 0.0622", "'lens_separation': '6cm'", "'lens_separation' must be a finite number"},
        {"'lens_separation': 0.0622", "'lens_separation': 1e999", "config: "},
        {"'model_number': 'Vive MV', ", "", "'model_number' is missing"},
        {"'model_number': 'Vive MV'", "'model_number': 3", "'model_number' must be a string"},
        {"'device_serial_number': 'LHR-TEST0001'", "'device_serial_number': []", "'device_serial_number'"},
        {"'device_vid': 10462", "'device_vid': 70000", "'device_vid'"},
        {"'eye_target_width_in_pixels': 1080, ", "", "'device.eye_target_width_in_pixels' is missing"},
        {"'eye_target_height_in_pixels': 1200", "'eye_target_height_in_pixels': '1200'", "'device.eye_target_height_in_pixels'"},
        {"'eye_target_width_in_pixels': 1080", "'eye_target_width_in_pixels': -5", "'device.eye_target_width_in_pixels'"},
        {"'physical_aspect_x_over_y': 0.9", "'physical_aspect_x_over_y': 0", "'device.physical_aspect_x_over_y'"},
        {"'persistence': 0.0111", "'persistence': true", "'device.persistence'"},
        {"'device': {", "'devicex': {", "'device' is missing"},
        {"'tracking_to_eye_transform': [", "'tracking_to_eye_transformx': [", "'tracking_to_eye_transform' is missing"},
        {"'tracking_to_eye_transform': [", "'tracking_to_eye_transform': [{}, ", "'tracking_to_eye_transform' must be an array of 2"},
        {"'tracking_to_eye_transform': [", "'tracking_to_eye_transform': [1, ", "must be an array of 2"},
        {"}]}", "}, 5]}", "must be an array of 2"},
        {"'distortion': {'type': 'DISTORT_DPOLY3', 'center_x': -0.0931", "'distortionx': {'type': 'DISTORT_DPOLY3', 'center_x': -0.0931",
         "'tracking_to_eye_transform[1].distortion' is missing"},
        {"'distortion_red': {'type': 'DISTORT_DPOLY3', 'center_x': 0.0888", "'distortion_red': {'type': 'DISTORT_FTHETA', 'center_x': 0.0888",
         "'tracking_to_eye_transform[0].distortion_red.type'"},
        {"'distortion_blue': {'type': 'DISTORT_DPOLY3', 'center_x': 0.0888", "'distortion_blue': {'type': 1, 'center_x': 0.0888",
         "'tracking_to_eye_transform[0].distortion_blue.type' must be a string"},
        {"'distortion_blue': {", "'distortion_blue': 3, 'x': {", "'tracking_to_eye_transform[0].distortion_blue' must be an object"},
        {"'center_x': 0.0888, 'center_y': -0.006,", "'center_x': 0.0888,", "'tracking_to_eye_transform[0].distortion.center_y' is missing"},
        {"'center_x': 0.0888", "'center_x': null", "'tracking_to_eye_transform[0].distortion.center_x' is missing"},
        {"[-0.225, -0.027, -0.041, 0.5, 0, 0, 0, 0]", "[-0.225, -0.027, -0.041, 0.5, 0, 0, 0, 0, 0]",
         "'tracking_to_eye_transform[0].distortion.coeffs' must be an array of up to 8"},
        {"[-0.225, -0.027, -0.041, 0.5, 0, 0, 0, 0]", "'k'", "'tracking_to_eye_transform[0].distortion.coeffs'"},
        {"[-0.19, -0.078, -0.014, 0, 0, 0, 0, 0]", "[-0.19, NaN]", "'tracking_to_eye_transform[0].distortion_red.coeffs'"},
        {"'grow_for_undistort': 0.6, ", "", "'tracking_to_eye_transform[0].grow_for_undistort' is missing"},
        {"'undistort_r2_cutoff': 1.137", "'undistort_r2_cutoff': '1'", "'tracking_to_eye_transform[0].undistort_r2_cutoff'"},
        {"'undistort_r2_cutoff': 1.137", "'undistort_r2_cutoff': -1", "'tracking_to_eye_transform[0].undistort_r2_cutoff' is -1, outside 0.05..100"},
        /* Finite but not physical: the message names the key, the value and the range. */
        {"'acc_bias': [0.1, -0.2, 0.3]", "'acc_bias': [0.1, 1e308, 0.3]", "'acc_bias[1]' is 1e+308, outside -3..3 m/s^2"},
        {"'acc_scale': [1.001, 0.999, 0.9986]", "'acc_scale': [1e-308, 1, 1]", "'acc_scale[0]' is 1e-308, outside 0.8..1.2"},
        {"'gyro_bias': [0.01, -0.02, 0.03]", "'gyro_bias': [0, 0, -2]", "'gyro_bias[2]' is -2, outside -1..1 rad/s"},
        {"'gyro_scale': [1.0, 1.0, 1.0]", "'gyro_scale': [1, 1.5, 1]", "'gyro_scale[1]' is 1.5, outside 0.8..1.2"},
        {"'physical_aspect_x_over_y': 0.9", "'physical_aspect_x_over_y': 1e308", "'device.physical_aspect_x_over_y' is 1e+308, outside"},
        {"'persistence': 0.0111", "'persistence': -0.01", "'device.persistence' is -0.01, outside 0..0.1 s"},
        {"'lens_separation': 0.0622", "'lens_separation': 6.22", "'lens_separation' is 6.22, outside 0..0.2 m"},
        {"'center_x': 0.0888, 'center_y': -0.006,", "'center_x': 0.0888, 'center_y': 1e308,", "'tracking_to_eye_transform[0].distortion.center_y' is 1e+308, outside -1..1"},
        {"[-0.225, -0.027, -0.041, 0.5, 0, 0, 0, 0]", "[-0.225, -0.027, 1e308]", "'tracking_to_eye_transform[0].distortion.coeffs[2]' is 1e+308, outside -10..10"},
        {"'grow_for_undistort': 0.6, ", "'grow_for_undistort': 1e308, ", "'tracking_to_eye_transform[0].grow_for_undistort' is 1e+308, outside -0.5..4"},
        {"'undistort_r2_cutoff': 1.137", "'undistort_r2_cutoff': 1e-308", "'tracking_to_eye_transform[0].undistort_r2_cutoff' is 1e-308, outside"},
        {"[[1.2135, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, -1]]", "[[1e-308, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, -1]]",
         "'tracking_to_eye_transform[0].intrinsics[0]' is 1e-308, outside 0.2..5"},
        {"[[1.2135, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, -1]]", "[[1.2135, 0, -0.0888], [0, 1.0917, 1e308], [0, 0, -1]]",
         "'tracking_to_eye_transform[0].intrinsics[5]' is 1e+308, outside -2..2"},
        {"[[1, 0, 0, 0.0311]", "[[1, 0, 0, 31.1]", "'tracking_to_eye_transform[0].extrinsics[3]' is 31.1, outside -0.2..0.2 m"},
        {"[[1, 0, 0, 0.0311]", "[[1e308, 0, 0, 0.0311]", "'tracking_to_eye_transform[0].extrinsics[0]' is 1e+308, outside"},
        {"'intrinsics': [[1.2135, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, -1]],", "",
         "'tracking_to_eye_transform[0].intrinsics' is missing"},
        {"[[1.2135, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, -1]]", "[[1.2135, 0, -0.0888], [0, 1.0917, -0.0052]]",
         "'tracking_to_eye_transform[0].intrinsics' must be a 3x3"},
        {"[[1.2135, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, -1]]", "[[1.2135, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, 'x']]",
         "'tracking_to_eye_transform[0].intrinsics'"},
        {"[[1, 0, 0, 0.0311]", "[[1, 0, 0, 0.0311, 9]", "'tracking_to_eye_transform[0].extrinsics' must be a 3x3 or 3x4"},
        {"[[1, 0, 0, 0.0311]", "[[1, 0]", "'tracking_to_eye_transform[0].extrinsics'"},
        {"[[1, 0, 0], [-0.6, 0, 0.8]]", "[[1, 0, 0], [-0.6, 0.1, 0.8]]",
         "'lighthouse_config.modelNormals[1]' has length 1.004988, not 1"},
        {"[[1, 0, 0], [-0.6, 0, 0.8]]", "[[0, 0, 0], [-0.6, 0, 0.8]]", "'lighthouse_config.modelNormals[0]' has length"},
        {"[-0.08, 0.01, 0.04]", "[-1.08, 0.01, 0.04]", "'lighthouse_config.modelPoints[1]' is 1.081 m from"},
        {"[-0.08, 0.01, 0.04]", "[-0.08, 0.01]", "'lighthouse_config.modelPoints[1]' must be an array of 3"},
        {"[[1, 0, 0], [-0.6, 0, 0.8]]", "[[1, 0, 0]]", "'lighthouse_config.modelNormals' must be an array of 2"},
        {"'modelPoints': [", "'modelPointz': [", "'lighthouse_config.modelPoints' must be an array"},
        {"[[1, 0, 0], [-0.6, 0, 0.8]]", "[[1, 0, 0], [-0.6, 0, 0.8]], 'channelMap': [0, 32]",
         "'lighthouse_config.channelMap[1]' must be a report id 0..31"},
        {"[[1, 0, 0], [-0.6, 0, 0.8]]", "[[1, 0, 0], [-0.6, 0, 0.8]], 'channelMap': [1, 1]",
         "'lighthouse_config.channelMap[1]' names report id 1 a second time"},
        {"[[1, 0, 0], [-0.6, 0, 0.8]]", "[[1, 0, 0], [-0.6, 0, 0.8]], 'channelMap': [0.5, 1]",
         "'lighthouse_config.channelMap[0]' must be a report id"},
        {"[[1, 0, 0], [-0.6, 0, 0.8]]", "[[1, 0, 0], [-0.6, 0, 0.8]], 'channelMap': [0, 1, 2]",
         "'lighthouse_config.channelMap' must be an array of at most 2 report ids"},
        {"[[1, 0, 0], [-0.6, 0, 0.8]]", "[[1, 0, 0], [-0.6, 0, 0.8]], 'channelMap': 3",
         "'lighthouse_config.channelMap' must be an array"},
        {"'lighthouse_config': {", "'head': {'plus_x': [1, 0, 0], 'plus_z': [0.6, 0, 0.8]}, 'lighthouse_config': {",
         "'head.plus_x' and 'head.plus_z' must be unit and at right angles"},
        {"'lighthouse_config': {", "'head': {'plus_x': [1, 0, 0], 'plus_z': [0, 0, 2]}, 'lighthouse_config': {",
         "'head.plus_z[2]' is 2, outside -1..1"},
        {"'lighthouse_config': {", "'head': {'plus_x': [1, 0], 'plus_z': [0, 0, 1]}, 'lighthouse_config': {",
         "'head.plus_x' must be an array of 3"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *t = replace(VIVE_JSON, cases[i].from, cases[i].to);
        char *j = js(t);
        vive_device_desc d;
        memset(&d, 0x5a, sizeof d);
        char err[256] = "";
        hmd_result r = parse_str(j, &d, err, sizeof err);
        if (r != HMD_ERROR_CONFIG_INVALID || !strstr(err, cases[i].msg))
            fail_msg("case %zu (%s -> %s): result %d, message \"%s\", wanted \"%s\"", i,
                     cases[i].from, cases[i].to, r, err, cases[i].msg);
        assert_int_equal(strncmp(err, "config: ", 8), 0);
        /* Nothing half-parsed is left behind. */
        assert_int_equal(d.info.model[0], 0);
        assert_true(d.info.imu.acc_scale[0] == 0);
        free(t);
        free(j);
    }
}

static void test_bad_json_syntax(void **state)
{
    (void)state;
    char err[256];
    vive_device_desc d;
    char *j = js(VIVE_JSON);
    size_t n = strlen(j);
    /* Cut anywhere: an error, never a crash, never success. */
    for (size_t cut = 0; cut < n; cut += 97) {
        assert_int_equal(vive_config_parse(j, cut, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
        assert_int_equal(strncmp(err, "config: ", 8), 0);
    }
    assert_int_equal(vive_config_parse(j, n - 1, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
    assert_non_null(strstr(err, "ends early"));
    /* A NUL terminator and trailing whitespace are fine; other trailing data is not. */
    assert_int_equal(vive_config_parse(j, n + 1, &d, err, sizeof err), HMD_SUCCESS);
    char *t = malloc(n + 8);
    memcpy(t, j, n);
    memcpy(t + n, " \n{}", 5);
    assert_int_equal(vive_config_parse(t, n + 4, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
    assert_non_null(strstr(err, "after the JSON"));
    assert_int_equal(vive_config_parse(t, n + 2, &d, err, sizeof err), HMD_SUCCESS);
    free(t);
    static const char *const junk[] = {"", "   ", "[1, 2]", "\"str\"", "{'a': }", "{,}", "nul", "{'model_number': 'Vive MV'}"};
    for (size_t i = 0; i < sizeof junk / sizeof junk[0]; i++) {
        char *k = js(junk[i]);
        assert_int_equal(parse_str(k, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
        assert_true(err[0] != 0);
        free(k);
    }
    /* A byte offset is reported for syntax errors. */
    char *k = js("{'model_number': 'Vive MV', 'x': [1, 2 3]}");
    assert_int_equal(parse_str(k, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
    assert_non_null(strstr(err, "at byte"));
    free(k);
    /* No err buffer: still a clean error. */
    assert_int_equal(vive_config_parse("[", 1, &d, NULL, 0), HMD_ERROR_CONFIG_INVALID);
    free(j);
}

/* Every number of a config set to one value (the template's integers, the
 * panel size and USB ids, kept): all 1e308 and all 1e-308 are refused by a
 * range, not accepted as an infinite bias or a zero-size lens. */
static char *all_numbers(const char *tmpl, const char *value)
{
    size_t cap = strlen(tmpl) * 8 + 64, n = 0;
    char *out = malloc(cap);
    assert_non_null(out);
    for (const char *p = tmpl; *p;) {
        int in_key = (p > tmpl && (p[-1] == ' ' || p[-1] == '[')) || p == tmpl;
        if (in_key && (isdigit((unsigned char)*p) || (*p == '-' && isdigit((unsigned char)p[1])))) {
            const char *e = p + 1;
            while (isdigit((unsigned char)*e) || *e == '.' || *e == 'e' || *e == '-')
                e++;
            int integer = memchr(p, '.', (size_t)(e - p)) == NULL;
            if (integer && (e - p) >= 3 && *p != '-' && *p != '0') {
                memcpy(out + n, p, (size_t)(e - p)); /* sizes and ids stay */
                n += (size_t)(e - p);
            } else {
                n += (size_t)sprintf(out + n, "%s", value);
            }
            p = e;
        } else {
            out[n++] = *p++;
        }
    }
    out[n] = '\0';
    return out;
}

static void test_all_numbers_out_of_range(void **state)
{
    (void)state;
    static const char *const values[] = {"1e308", "1e-308", "-1e308"};
    for (size_t v = 0; v < sizeof values / sizeof values[0]; v++) {
        char *t = all_numbers(VIVE_JSON, values[v]);
        char *j = js(t);
        vive_device_desc d;
        char err[256] = "";
        hmd_result r = parse_str(j, &d, err, sizeof err);
        if (r != HMD_ERROR_CONFIG_INVALID || !strstr(err, "outside") || !strstr(err, "' is "))
            fail_msg("all numbers %s: result %d, message \"%s\"", values[v], r, err);
        free(t);
        free(j);
    }
}

/* Every byte of the config overwritten in turn with bytes that matter to a
 * JSON parser: each result is success or a clean CONFIG_INVALID with a
 * message (run under ASan by `make check`). */
static void test_parse_mutations(void **state)
{
    (void)state;
    static const char subst[] = {'"', '[', ']', '{', '}', ',', ':', '0', '-', 'e', 'N', '\\', '\0', ' '};
    char *j = js(VIVE_JSON);
    size_t n = strlen(j);
    char *m = malloc(n);
    vive_device_desc d;
    char err[256];
    int ok = 0, bad = 0;
    for (size_t i = 0; i < n; i++) {
        for (size_t k = 0; k < sizeof subst; k++) {
            memcpy(m, j, n);
            m[i] = subst[k];
            err[0] = 0;
            hmd_result r = vive_config_parse(m, n, &d, err, sizeof err);
            if (r == HMD_SUCCESS) {
                ok++;
                assert_true(isfinite(d.info.imu.acc_bias[0]) && d.info.eye_width_px > 0);
            } else {
                assert_int_equal(r, HMD_ERROR_CONFIG_INVALID);
                assert_int_equal(strncmp(err, "config: ", 8), 0);
                bad++;
            }
        }
    }
    assert_true(ok > 0 && bad > 0);
    free(m);
    free(j);
}

/* 1 MB of '[' (and of '{"a":'): refused by depth, no recursion to overflow. */
static void test_deep_nesting(void **state)
{
    (void)state;
    size_t n = 1000000;
    char *b = malloc(n);
    assert_non_null(b);
    memset(b, '[', n);
    vive_device_desc d;
    char err[256];
    assert_int_equal(vive_config_parse(b, n, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
    assert_non_null(strstr(err, "nests deeper than 64"));
    for (size_t i = 0; i + 5 <= n; i += 5)
        memcpy(b + i, "{\"a\":", 5);
    assert_int_equal(vive_config_parse(b, n, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
    assert_non_null(strstr(err, "nests deeper"));
    free(b);
    /* Depth 60 of arrays inside an ignored key is fine. */
    char deep[200];
    memset(deep, 0, sizeof deep);
    for (int i = 0; i < 60; i++)
        deep[i] = '[';
    for (int i = 0; i < 60; i++)
        deep[60 + i] = ']';
    char repl[300];
    snprintf(repl, sizeof repl, "'deep': %s, 'device_class'", deep);
    char *t = replace(VIVE_JSON, "'device_class'", repl);
    char *j = js(t);
    assert_int_equal(parse_str(j, &d, err, sizeof err), HMD_SUCCESS);
    free(t);
    free(j);
}

/* ---- calibration ---- */

static void desc_for(vive_device_desc *d, hmd_variant v)
{
    memset(d, 0, sizeof *d);
    d->info.variant = v;
    vive_axis_remap_for_variant(v, &d->remap);
    for (int i = 0; i < 3; i++)
        d->info.imu.acc_scale[i] = d->info.imu.gyro_scale[i] = 1;
    vive_config_apply_ranges(d, &(vive_ranges){.gyro_exp = 1, .accel_exp = 1}, 0);
}

static void test_calibrate_vive_gravity(void **state)
{
    (void)state;
    vive_device_desc d;
    desc_for(&d, HMD_VARIANT_VIVE);
    /* A still Vive reads about -8192 on raw y at +-4 g: +g on headset +y. */
    int16_t acc[3] = {0, -8192, 0}, gyro[3] = {0, 0, 0};
    double a[3], g[3];
    uint32_t flags = 99;
    vive_calibrate(&d, acc, gyro, a, g, &flags);
    assert_float_equal(a[0], 0, 1e-12);
    assert_float_equal(a[1], G, 1e-12);
    assert_float_equal(a[2], 0, 1e-12);
    assert_int_equal(flags, 0);
    /* Raw z up = headset -z (the remap's z flip). */
    int16_t acc2[3] = {8192, 0, 8192};
    vive_calibrate(&d, acc2, gyro, a, g, &flags);
    assert_float_equal(a[0], G, 1e-12);
    assert_float_equal(a[2], -G, 1e-12);
}

/* value = raw * fs / 32768 * scale - bias per raw axis, then the remap. */
static void test_calibrate_formula(void **state)
{
    (void)state;
    vive_device_desc d;
    desc_for(&d, HMD_VARIANT_VIVE);
    const double ab[3] = {0.1, -0.2, 0.3}, as[3] = {1.001, 0.999, 0.9986};
    const double gb[3] = {0.01, -0.02, 0.03}, gs[3] = {1.01, 0.98, 1.0};
    memcpy(d.info.imu.acc_bias, ab, sizeof ab);
    memcpy(d.info.imu.acc_scale, as, sizeof as);
    memcpy(d.info.imu.gyro_bias, gb, sizeof gb);
    memcpy(d.info.imu.gyro_scale, gs, sizeof gs);
    int16_t acc[3] = {1000, -8192, 2000}, gyro[3] = {16384, -100, 3};
    double a[3], g[3];
    uint32_t flags;
    vive_calibrate(&d, acc, gyro, a, g, &flags);
    double fa = 4 * G, fg = 500 * M_PI / 180;
    double va[3], vg[3];
    for (int i = 0; i < 3; i++) {
        va[i] = acc[i] * fa / 32768 * as[i] - ab[i];
        vg[i] = gyro[i] * fg / 32768 * gs[i] - gb[i];
    }
    assert_float_equal(a[0], va[0], 1e-12);
    assert_float_equal(a[1], -va[1], 1e-12);
    assert_float_equal(a[2], -va[2], 1e-12);
    assert_float_equal(g[0], vg[0], 1e-12);
    assert_float_equal(g[1], -vg[1], 1e-12);
    assert_float_equal(g[2], -vg[2], 1e-12);
    /* Half scale on gyro x is 250 deg/s (times the scale, minus the bias). */
    assert_float_equal(g[0], 250 * M_PI / 180 * 1.01 - 0.01, 1e-12);
    /* Not libsurvive's (raw*fs/32768 - bias)*scale: differs here by bias*(scale-1). */
    assert_true(fabs(a[0] - (acc[0] * fa / 32768 - ab[0]) * as[0]) > 1e-5);
}

static void test_calibrate_index_and_saturation(void **state)
{
    (void)state;
    vive_device_desc d;
    desc_for(&d, HMD_VARIANT_INDEX);
    /* Index: raw x near -8192 when still: +g on headset +y. */
    int16_t acc[3] = {-8192, 0, 0}, gyro[3] = {0, 0, 0};
    double a[3], g[3];
    uint32_t flags;
    vive_calibrate(&d, acc, gyro, a, g, &flags);
    assert_float_equal(a[1], G, 1e-12);
    assert_float_equal(a[0], 0, 1e-12);
    int16_t acc_y[3] = {0, 8192, -8192};
    vive_calibrate(&d, acc_y, gyro, a, g, &flags);
    assert_float_equal(a[0], -G, 1e-12); /* headset x = -raw y */
    assert_float_equal(a[2], G, 1e-12);  /* headset z = -raw z */
    assert_int_equal(flags, 0);

    /* Saturation flags name the OUTPUT axis: raw acc x -> headset y. */
    int16_t acc_s[3] = {-32768, 0, 0}, gyro_s[3] = {0, 32767, -32768};
    vive_calibrate(&d, acc_s, gyro_s, a, g, &flags);
    assert_int_equal(flags, HMD_SAMPLE_ACC_SATURATED_Y | HMD_SAMPLE_GYRO_SATURATED_X |
                                HMD_SAMPLE_GYRO_SATURATED_Z);
    int16_t near[3] = {32766, -32767, 0};
    vive_calibrate(&d, near, near, a, g, &flags);
    assert_int_equal(flags, 0);

    desc_for(&d, HMD_VARIANT_VIVE);
    int16_t acc_v[3] = {0, 0, 32767}, gyro_v[3] = {-32768, 0, 0};
    vive_calibrate(&d, acc_v, gyro_v, a, g, &flags);
    assert_int_equal(flags, HMD_SAMPLE_ACC_SATURATED_Z | HMD_SAMPLE_GYRO_SATURATED_X);
    assert_true((flags & ~(uint32_t)HMD_SAMPLE_ANY_SATURATED) == 0);
}

static void test_apply_ranges(void **state)
{
    (void)state;
    vive_device_desc d;
    memset(&d, 0, sizeof d);
    vive_config_apply_ranges(&d, &(vive_ranges){.gyro_exp = 0, .accel_exp = 0}, 1);
    assert_float_equal(d.info.imu.acc_range_m_s2, 2 * G, 1e-12);
    assert_float_equal(d.info.imu.gyro_range_rad_s, 250 * M_PI / 180, 1e-12);
    assert_int_equal(d.info.imu.ranges_from_device, 1);
    vive_config_apply_ranges(&d, &(vive_ranges){.gyro_exp = 4, .accel_exp = 3}, 1);
    assert_float_equal(d.info.imu.acc_range_m_s2, 16 * G, 1e-12);
    assert_float_equal(d.info.imu.gyro_range_rad_s, 4000 * M_PI / 180, 1e-12);
}

/* ---- inflate ---- */

static uint8_t *deflate_buf(const void *src, size_t n, size_t *zlen)
{
    uLongf cap = compressBound((uLong)n);
    uint8_t *z = malloc(cap);
    assert_non_null(z);
    assert_int_equal(compress2(z, &cap, src, (uLong)n, 9), Z_OK);
    *zlen = cap;
    return z;
}

static void test_inflate(void **state)
{
    (void)state;
    char *j = js(VIVE_JSON);
    size_t n = strlen(j), zlen;
    uint8_t *z = deflate_buf(j, n, &zlen);
    char *out = malloc(VIVE_CONFIG_JSON_MAX + 1);
    size_t olen = 1;
    char err[256] = "";
    assert_int_equal(vive_config_inflate(z, zlen, out, VIVE_CONFIG_JSON_MAX + 1, &olen, err, sizeof err),
                     HMD_SUCCESS);
    assert_int_equal(olen, n);
    assert_memory_equal(out, j, n);
    assert_int_equal(out[n], 0);
    /* Trailing padding after the stream end is ignored. */
    uint8_t *zp = calloc(zlen + 40, 1);
    memcpy(zp, z, zlen);
    assert_int_equal(vive_config_inflate(zp, zlen + 40, out, VIVE_CONFIG_JSON_MAX, &olen, err, sizeof err),
                     HMD_SUCCESS);
    free(zp);

    /* Garbage: corrupt. */
    uint8_t garbage[300];
    for (size_t i = 0; i < sizeof garbage; i++)
        garbage[i] = (uint8_t)(i * 37 + 11);
    assert_int_equal(vive_config_inflate(garbage, sizeof garbage, out, VIVE_CONFIG_JSON_MAX, &olen, err,
                                         sizeof err),
                     HMD_ERROR_CONFIG_CORRUPT);
    assert_non_null(strstr(err, "config: zlib stream is corrupt ("));
    assert_int_equal(olen, 0);
    /* A valid header, then a flipped byte in the data. */
    uint8_t *zb = malloc(zlen);
    memcpy(zb, z, zlen);
    zb[zlen / 2] ^= 0xff;
    zb[zlen / 2 + 1] ^= 0x55;
    hmd_result r = vive_config_inflate(zb, zlen, out, VIVE_CONFIG_JSON_MAX, &olen, err, sizeof err);
    assert_true(r == HMD_ERROR_CONFIG_CORRUPT || r == HMD_ERROR_CONFIG_INCOMPLETE);
    free(zb);

    /* Cut streams: incomplete, at every cut length. */
    for (size_t cut = 1; cut < zlen; cut += 7) {
        r = vive_config_inflate(z, cut, out, VIVE_CONFIG_JSON_MAX, &olen, err, sizeof err);
        if (r != HMD_ERROR_CONFIG_INCOMPLETE)
            fail_msg("cut at %zu of %zu: %d (%s)", cut, zlen, r, err);
    }
    r = vive_config_inflate(z, zlen / 2, out, VIVE_CONFIG_JSON_MAX, &olen, err, sizeof err);
    assert_non_null(strstr(err, "ends early"));
    assert_int_equal(vive_config_inflate(z, 0, out, VIVE_CONFIG_JSON_MAX, &olen, err, sizeof err),
                     HMD_ERROR_CONFIG_INCOMPLETE);

    /* Too small a buffer for this JSON. */
    assert_int_equal(vive_config_inflate(z, zlen, out, 100, &olen, err, sizeof err),
                     HMD_ERROR_SIZE_INSUFFICIENT);
    free(z);

    /* Over 16 KiB in. */
    uint8_t *big = calloc(VIVE_CONFIG_ZLIB_MAX + 1, 1);
    assert_int_equal(vive_config_inflate(big, VIVE_CONFIG_ZLIB_MAX + 1, out, VIVE_CONFIG_JSON_MAX, &olen,
                                         err, sizeof err),
                     HMD_ERROR_CONFIG_CORRUPT);
    assert_non_null(strstr(err, "16384"));
    free(big);

    /* Over 64 KiB out (a zip bomb in miniature): refused. */
    size_t bn = 200000;
    char *spaces = malloc(bn);
    memset(spaces, ' ', bn);
    z = deflate_buf(spaces, bn, &zlen);
    assert_true(zlen < VIVE_CONFIG_ZLIB_MAX);
    assert_int_equal(vive_config_inflate(z, zlen, out, VIVE_CONFIG_JSON_MAX + 1, &olen, err, sizeof err),
                     HMD_ERROR_CONFIG_INVALID);
    assert_non_null(strstr(err, "65536"));
    /* Exactly 64 KiB is allowed. */
    free(z);
    z = deflate_buf(spaces, VIVE_CONFIG_JSON_MAX, &zlen);
    assert_int_equal(vive_config_inflate(z, zlen, out, VIVE_CONFIG_JSON_MAX + 1, &olen, err, sizeof err),
                     HMD_SUCCESS);
    assert_int_equal(olen, VIVE_CONFIG_JSON_MAX);
    free(z);
    free(spaces);
    free(out);
    free(j);
}

/* ---- the read over a fake transport ---- */

typedef struct fake_tp {
    transport base;        /* first: the ops get a transport * */
    const uint8_t *z;
    size_t zlen, pos;
    size_t chunk;          /* payload bytes per 0x11 reply */
    int fail_after;        /* serve this many 0x11 chunks, then fail (-1 never) */
    int bad_len_at;        /* 1-based chunk that claims 63 bytes */
    int short_at;          /* 1-based chunk whose reply is cut short */
    int wrong_id_at;       /* 1-based chunk answered with id 0x12 */
    int forever;           /* never answer len 0 */
    int start_fails;
    int ranges;            /* 1: answer 0x01 with rg */
    uint8_t rg[2];
    int starts, chunks, ranges_asked;
} fake_tp;

static hmd_result fake_read_input(transport *t, int timeout_ms, uint8_t *buf, size_t cap,
                                  size_t *len_out, int64_t *arrival_ns)
{
    (void)t, (void)timeout_ms, (void)buf, (void)cap, (void)arrival_ns;
    *len_out = 0;
    return HMD_END_OF_STREAM;
}

static hmd_result fake_get_feature(transport *t, uint8_t id, uint8_t *buf, size_t cap, size_t *len_out)
{
    fake_tp *f = (fake_tp *)t;
    assert_true(cap >= 64);
    memset(buf, 0, 64);
    buf[0] = id;
    *len_out = 64;
    if (id == VIVE_REPORT_CONFIG_START) {
        f->starts++;
        if (f->start_fails) {
            snprintf(t->error, sizeof t->error, "fake: no 0x10 reply");
            return HMD_ERROR_UNSUPPORTED;
        }
        return HMD_SUCCESS;
    }
    if (id == VIVE_REPORT_RANGES) {
        f->ranges_asked++;
        if (!f->ranges) {
            snprintf(t->error, sizeof t->error, "fake: no 0x01 reply");
            return HMD_ERROR_UNSUPPORTED;
        }
        buf[1] = f->rg[0];
        buf[2] = f->rg[1];
        return HMD_SUCCESS;
    }
    assert_int_equal(id, VIVE_REPORT_CONFIG_READ);
    if (f->fail_after >= 0 && f->chunks >= f->fail_after) {
        snprintf(t->error, sizeof t->error, "fake: replay has no more 0x11 replies");
        return HMD_ERROR_UNSUPPORTED;
    }
    f->chunks++;
    size_t n = f->zlen - f->pos < f->chunk ? f->zlen - f->pos : f->chunk;
    if (f->forever && n == 0)
        n = f->chunk; /* zeros, forever */
    else
        memcpy(buf + 2, f->z + f->pos, n);
    f->pos += f->forever && f->pos >= f->zlen ? 0 : n;
    buf[1] = (uint8_t)n;
    if (f->chunks == f->bad_len_at)
        buf[1] = 63;
    if (f->chunks == f->short_at)
        *len_out = 2 + n - 1;
    if (f->chunks == f->wrong_id_at)
        buf[0] = 0x12;
    return HMD_SUCCESS;
}

static hmd_result fake_send_feature(transport *t, const uint8_t *buf, size_t len)
{
    (void)t, (void)buf, (void)len;
    return HMD_SUCCESS;
}

static void fake_close(transport *t)
{
    (void)t;
}

static const transport_ops fake_ops = {fake_read_input, fake_get_feature, fake_send_feature, fake_close};

static void fake_init(fake_tp *f, const uint8_t *z, size_t zlen)
{
    memset(f, 0, sizeof *f);
    f->base.ops = &fake_ops;
    snprintf(f->base.name, sizeof f->base.name, "fake");
    f->z = z;
    f->zlen = zlen;
    f->chunk = 62;
    f->fail_after = -1;
}

static void test_read_happy(void **state)
{
    (void)state;
    char *j = js(VIVE_JSON);
    size_t zlen;
    uint8_t *z = deflate_buf(j, strlen(j), &zlen);
    fake_tp f;
    fake_init(&f, z, zlen);
    vive_device_desc d;
    char err[512] = "x";
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_SUCCESS);
    assert_string_equal(err, "");
    assert_int_equal(f.starts, 1);
    assert_int_equal(f.chunks, (int)((zlen + 61) / 62) + 1);
    assert_int_equal(f.ranges_asked, 1);
    assert_string_equal(d.info.model, "Vive MV");
    assert_int_equal(d.info.imu.ranges_from_device, 0); /* no 0x01: n = 1 defaults */
    assert_float_equal(d.info.imu.acc_range_m_s2, 4 * G, 1e-12);

    /* With a 0x01 reply, and short chunks. */
    fake_init(&f, z, zlen);
    f.ranges = 1;
    f.rg[0] = 2;
    f.rg[1] = 0;
    f.chunk = 17;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(d.info.imu.ranges_from_device, 1);
    assert_float_equal(d.info.imu.gyro_range_rad_s, 1000 * M_PI / 180, 1e-12);
    assert_float_equal(d.info.imu.acc_range_m_s2, 2 * G, 1e-12);

    /* A malformed 0x01 reply (n = 9) keeps the defaults. */
    fake_init(&f, z, zlen);
    f.ranges = 1;
    f.rg[0] = 9;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_SUCCESS);
    assert_int_equal(d.info.imu.ranges_from_device, 0);
    assert_float_equal(d.info.imu.gyro_range_rad_s, 500 * M_PI / 180, 1e-12);
    free(z);
    free(j);
}

static void test_read_failures(void **state)
{
    (void)state;
    char *j = js(VIVE_JSON);
    size_t zlen;
    uint8_t *z = deflate_buf(j, strlen(j), &zlen);
    assert_true(zlen > 5 * 62);
    fake_tp f;
    vive_device_desc d;
    char err[512];

    /* The replay runs out mid-way. */
    fake_init(&f, z, zlen);
    f.fail_after = 5;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_CONFIG_INCOMPLETE);
    assert_non_null(strstr(err, "config read never completed after 5 chunks"));
    assert_non_null(strstr(err, "replay has no more"));

    /* All data, but no len 0 end marker: also incomplete. */
    fake_init(&f, z, zlen);
    f.fail_after = (int)((zlen + 61) / 62);
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_CONFIG_INCOMPLETE);

    /* 0x10 fails. */
    fake_init(&f, z, zlen);
    f.start_fails = 1;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_CONFIG_INCOMPLETE);
    assert_non_null(strstr(err, "0x10"));
    assert_int_equal(f.chunks, 0);

    /* A chunk claiming 63 bytes. */
    fake_init(&f, z, zlen);
    f.bad_len_at = 3;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_BAD_REPORT);
    assert_non_null(strstr(err, "chunk 3"));
    assert_non_null(strstr(err, "63"));

    /* A reply shorter than 2 + len. */
    fake_init(&f, z, zlen);
    f.short_at = 2;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_BAD_REPORT);
    assert_non_null(strstr(err, "chunk 2"));

    /* A reply of another report id. */
    fake_init(&f, z, zlen);
    f.wrong_id_at = 4;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_BAD_REPORT);
    assert_non_null(strstr(err, "chunk 4 is not a 0x11 reply"));

    /* A device that never says len 0, in full chunks: the 16 KiB limit. */
    fake_init(&f, z, zlen);
    f.forever = 1;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_CONFIG_INCOMPLETE);
    assert_non_null(strstr(err, "16384"));
    assert_true(f.chunks <= 300);

    /* ... and in 1-byte chunks: the chunk cap. */
    fake_init(&f, z, zlen);
    f.forever = 1;
    f.chunk = 1;
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_CONFIG_INCOMPLETE);
    assert_non_null(strstr(err, "never completed after 300 chunks"));
    assert_int_equal(f.chunks, 300);

    /* Complete read of a cut stream. */
    fake_init(&f, z, zlen / 2);
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_CONFIG_INCOMPLETE);
    assert_non_null(strstr(err, "zlib stream ends early"));

    /* Complete read of garbage. */
    uint8_t garbage[200];
    for (size_t i = 0; i < sizeof garbage; i++)
        garbage[i] = (uint8_t)(i * 91 + 3);
    fake_init(&f, garbage, sizeof garbage);
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_CONFIG_CORRUPT);
    assert_non_null(strstr(err, "corrupt"));

    /* Inflates fine, JSON is wrong. */
    char *bad = js("{'model_number': 'Vive MV'}");
    uint8_t *zb = deflate_buf(bad, strlen(bad), &zlen);
    fake_init(&f, zb, zlen);
    assert_int_equal(vive_config_read(&f.base, &d, err, sizeof err), HMD_ERROR_CONFIG_INVALID);
    assert_non_null(strstr(err, "'acc_bias' is missing"));
    assert_int_equal(f.ranges_asked, 0);
    free(zb);
    free(bad);
    free(z);
    free(j);
}

/* ---- the real Index config, when the captures are there ---- */

static void test_real_index_capture(void **state)
{
    (void)state;
    const char *dir = getenv("HMD_CAPTURES");
    char path[1024];
    snprintf(path, sizeof path, "%s/index-yank-up-down.rec.gz", dir ? dir : "../shared/captures");
    gzFile gz = gzopen(path, "rb");
    if (!gz) {
        print_message("skipping: %s not found\n", path);
        skip();
        return;
    }
    static char line[1 << 17];
    vive_device_desc d;
    int have_config = 0, checked_gravity = 0;
    char err[512];
    while (gzgets(gz, line, sizeof line) && !checked_gravity) {
        char *op = strstr(line, " CONFIG ");
        if (!have_config && op) {
            char *json = op + 8;
            assert_int_equal(vive_config_parse(json, strlen(json), &d, err, sizeof err), HMD_SUCCESS);
            have_config = 1;
            continue;
        }
        double t, ax, ay, az, gx, gy, gz_;
        char dev[32];
        unsigned mask;
        unsigned long ticks;
        if (have_config && sscanf(line, "%lf %31s i %u %lu %lf %lf %lf %lf %lf %lf", &t, dev, &mask,
                                  &ticks, &ax, &ay, &az, &gx, &gy, &gz_) == 10) {
            int16_t acc[3] = {(int16_t)ax, (int16_t)ay, (int16_t)az}, gyro[3] = {0, 0, 0};
            double a[3], g[3];
            uint32_t flags;
            vive_calibrate(&d, acc, gyro, a, g, &flags);
            double norm = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
            assert_float_equal(norm, G, 0.5);
            assert_true(a[1] > 7.0); /* gravity mostly on +y at the start */
            checked_gravity = 1;
        }
    }
    gzclose(gz);
    assert_true(have_config);
    assert_true(checked_gravity);
    assert_int_equal(d.info.variant, HMD_VARIANT_INDEX);
    assert_string_equal(d.info.model, "Utah MP");
    assert_int_equal(d.info.eye_width_px, 1440);
    assert_int_equal(d.eye[0].channel[VIVE_CHANNEL_GREEN].type, VIVE_DISTORT_DPOLY3_SCALED);
    assert_true(d.info.imu.gyro_scale[0] == 1);
    /* the Index's sensor model: 32 sensors and a shuffled channel map, each
     * index once; the config lists report ids per model sensor (13, 14, 15,
     * 4, ...; report id 0 is model sensor 16), the map goes the other way */
    const lh_sensor_model *m = &d.lighthouse;
    assert_int_equal(m->count, 32);
    assert_int_equal(m->channel_map[13], 0);
    assert_int_equal(m->channel_map[0], 16);
    assert_int_equal(m->channel_map[31], 23);
    int seen[LH_MAX_SENSORS] = {0};
    double front = 0, ahead = 0;
    for (int i = 0; i < 32; i++) {
        seen[m->channel_map[i]]++;
        front += m->normal[i][2];
        ahead += m->pos_m[i][2];
    }
    for (int i = 0; i < 32; i++)
        assert_int_equal(seen[i], 1);
    /* through its head block (plus_x -x, plus_z -z, origin 11 mm behind the
     * config's): the sensors sit in front of the head's origin (-z) and
     * face forward on average */
    assert_true(ahead / 32 < -0.04);
    assert_true(front / 32 < -0.05);
}

/* The real Vive's sensor model, read through the device as a user opens it. */
static void test_real_vive_lighthouse(void **state)
{
    (void)state;
    char path[1024], err[512];
    vive_device_desc d;
    hmd_result r = optics_fixture_from_capture(
        optics_fixture_capture_path(path, sizeof path, "vive_cal.pcap.gz"), &d, err, sizeof err);
    if (r == HMD_ERROR_IO) {
        print_message("skipping: %s\n", err);
        skip();
    }
    assert_int_equal(r, HMD_SUCCESS);
    const lh_sensor_model *m = &d.lighthouse;
    assert_int_equal(m->count, 32);
    double front = 0;
    for (int i = 0; i < 32; i++) {
        assert_int_equal(m->channel_map[i], i); /* the Vive's map is the identity */
        double rr = 0, nn = 0;
        for (int k = 0; k < 3; k++) {
            rr += m->pos_m[i][k] * m->pos_m[i][k];
            nn += m->normal[i][k] * m->normal[i][k];
        }
        /* on a shell about 10 cm around the origin, unit normals */
        assert_true(sqrt(rr) > 0.05 && sqrt(rr) < 0.11);
        assert_float_equal(sqrt(nn), 1.0, 1e-5);
        front += m->normal[i][2];
    }
    /* the sensors sit on the front and sides: in the headset frame (z back)
     * their normals lean to -z on average */
    assert_true(front / 32 < -0.2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parse_vive),
        cmocka_unit_test(test_parse_index),
        cmocka_unit_test(test_lighthouse_head_block),
        cmocka_unit_test(test_variants),
        cmocka_unit_test(test_edid_in_config),
        cmocka_unit_test(test_bad_configs),
        cmocka_unit_test(test_all_numbers_out_of_range),
        cmocka_unit_test(test_bad_json_syntax),
        cmocka_unit_test(test_parse_mutations),
        cmocka_unit_test(test_deep_nesting),
        cmocka_unit_test(test_calibrate_vive_gravity),
        cmocka_unit_test(test_calibrate_formula),
        cmocka_unit_test(test_calibrate_index_and_saturation),
        cmocka_unit_test(test_apply_ranges),
        cmocka_unit_test(test_inflate),
        cmocka_unit_test(test_read_happy),
        cmocka_unit_test(test_read_failures),
        cmocka_unit_test(test_real_index_capture),
        cmocka_unit_test(test_real_vive_lighthouse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
