/*
 * vive_config_parse: the config JSON -> vive_device_desc.
 *
 * json-c, because json_tokener_new_ex(depth) bounds nesting without
 * recursion (1 MB of '[' fails at depth 64, cleanly) and reports the byte
 * offset of a syntax error. Every key read here is checked for type and
 * finiteness, and every failure names the key's full path, so a user with a
 * broken or foreign config can see what is wrong without a debugger.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include <json-c/json.h>

#include "vive/vive_config.h"

typedef struct vive_parse {
    char *err;
    size_t err_cap;
} vive_parse;

static hmd_result vive_parse_fail(vive_parse *p, const char *fmt, ...)
{
    if (p->err && p->err_cap) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(p->err, p->err_cap, fmt, ap);
        va_end(ap);
    }
    return HMD_ERROR_CONFIG_INVALID;
}

/* Joins a key path for messages: "tracking_to_eye_transform[1].distortion". */
static void vive_path(char *out, size_t cap, const char *base, const char *key)
{
    if (base && base[0])
        snprintf(out, cap, "%s.%s", base, key);
    else
        snprintf(out, cap, "%s", key);
}

static json_object *vive_member(json_object *obj, const char *key)
{
    json_object *v = NULL;
    if (!obj || !json_object_is_type(obj, json_type_object))
        return NULL;
    if (!json_object_object_get_ex(obj, key, &v))
        return NULL;
    return v;
}

/* JSON null counts as absent: the configs use it for "not applicable". */
static int vive_present(json_object *v)
{
    return v != NULL && !json_object_is_type(v, json_type_null);
}

/* A finite number from a JSON int or double. 0 when v is not one. */
static int vive_number(json_object *v, double *out)
{
    if (!v || !(json_object_is_type(v, json_type_double) || json_object_is_type(v, json_type_int)))
        return 0;
    double d = json_object_get_double(v);
    if (!isfinite(d))
        return 0;
    *out = d;
    return 1;
}

/* The physical range of a calibration or lens value: finite is not enough
 * (a bias of 1e308 turns every sample into inf, a focal length of 1e-308 a
 * FOV tangent into 1e308). Each bound is several times what any headset's
 * config holds, so only numbers that cannot describe an IMU or a lens fail. */
typedef struct vive_range {
    double lo, hi;
    const char *unit;
} vive_range;

/* IMU: MEMS zero-g offsets are at most a few tenths of a g, zero-rate offsets
 * tens of deg/s, scale factors within a few percent of 1. */
static const vive_range vive_range_acc_bias = {-3, 3, " m/s^2"};
static const vive_range vive_range_gyro_bias = {-1, 1, " rad/s"};
static const vive_range vive_range_scale = {0.8, 1.2, ""};
/* Display: panel aspect, persistence (under a 10 Hz frame), the distance
 * between the lenses (adult IPDs are 5..8 cm). */
static const vive_range vive_range_aspect = {0.25, 4, ""};
static const vive_range vive_range_persistence = {0, 0.1, " s"};
static const vive_range vive_range_lens_separation = {0, 0.2, " m"};
/* Lens (PROTOCOL.md 4), in the normalised coordinates of an eye's half of
 * the panel: centres near the middle, polynomial terms of order 1, the
 * undistort growth and r^2 cutoff of a lens that covers the panel. */
static const vive_range vive_range_center = {-1, 1, ""};
static const vive_range vive_range_coeff = {-10, 10, ""};
static const vive_range vive_range_grow = {-0.5, 4, ""};
static const vive_range vive_range_r2_cutoff = {0.05, 100, ""};
/* Intrinsics: focal lengths give FOV tangents (1 -/+ centre) / f, so 0.2..5
 * keeps them between 0.2 and 10; every other entry is a centre or 0/-1. */
static const vive_range vive_range_focal = {0.2, 5, ""};
static const vive_range vive_range_intrinsic = {-2, 2, ""};
/* Eye to head: rotation entries within [-1, 1] (a little slack for
 * rounding), translations within 20 cm of the head's origin. */
static const vive_range vive_range_rotation = {-1.001, 1.001, ""};
static const vive_range vive_range_translation = {-0.2, 0.2, " m"};

/* idx < 0: a scalar key; otherwise the element's index in the message. */
static hmd_result vive_check_range(vive_parse *p, const char *path, int idx, double v,
                                   const vive_range *r)
{
    if (v >= r->lo && v <= r->hi)
        return HMD_SUCCESS;
    char at[16] = "";
    if (idx >= 0)
        snprintf(at, sizeof at, "[%d]", idx);
    return vive_parse_fail(p, "config: '%s%s' is %g, outside %g..%g%s", path, at, v, r->lo, r->hi,
                           r->unit);
}

static hmd_result vive_get_number(vive_parse *p, json_object *obj, const char *base,
                                  const char *key, int required, double dflt,
                                  const vive_range *range, double *out)
{
    char path[160];
    vive_path(path, sizeof path, base, key);
    json_object *v = vive_member(obj, key);
    if (!vive_present(v)) {
        if (required)
            return vive_parse_fail(p, "config: '%s' is missing", path);
        *out = dflt;
        return HMD_SUCCESS;
    }
    if (!vive_number(v, out))
        return vive_parse_fail(p, "config: '%s' must be a finite number", path);
    return range ? vive_check_range(p, path, -1, *out, range) : HMD_SUCCESS;
}

/* An array of exactly n finite numbers. */
static hmd_result vive_get_vec(vive_parse *p, json_object *obj, const char *base, const char *key,
                               int required, size_t n, const double *dflt,
                               const vive_range *range, double *out)
{
    char path[160];
    vive_path(path, sizeof path, base, key);
    json_object *v = vive_member(obj, key);
    if (!vive_present(v)) {
        if (required)
            return vive_parse_fail(p, "config: '%s' is missing", path);
        for (size_t i = 0; i < n; i++)
            out[i] = dflt[i];
        return HMD_SUCCESS;
    }
    if (!json_object_is_type(v, json_type_array) || json_object_array_length(v) != n)
        return vive_parse_fail(p, "config: '%s' must be an array of %zu numbers", path, n);
    for (size_t i = 0; i < n; i++)
        if (!vive_number(json_object_array_get_idx(v, i), &out[i]))
            return vive_parse_fail(p, "config: '%s' must be an array of %zu finite numbers", path,
                                   n);
    for (size_t i = 0; i < n && range; i++)
        if (vive_check_range(p, path, (int)i, out[i], range))
            return HMD_ERROR_CONFIG_INVALID;
    return HMD_SUCCESS;
}

/* A string copied into buf; a value longer than cap - 1 is cut (the model and
 * serials are short; a cut one still identifies the device to a human). */
static hmd_result vive_get_string(vive_parse *p, json_object *obj, const char *key, int required,
                                  char *buf, size_t cap)
{
    json_object *v = vive_member(obj, key);
    buf[0] = '\0';
    if (!vive_present(v)) {
        if (required)
            return vive_parse_fail(p, "config: '%s' is missing", key);
        return HMD_SUCCESS;
    }
    if (!json_object_is_type(v, json_type_string))
        return vive_parse_fail(p, "config: '%s' must be a string", key);
    snprintf(buf, cap, "%s", json_object_get_string(v));
    return HMD_SUCCESS;
}

static hmd_result vive_get_u16(vive_parse *p, json_object *obj, const char *key, uint16_t *out)
{
    json_object *v = vive_member(obj, key);
    if (!vive_present(v))
        return HMD_SUCCESS;
    int64_t x = json_object_is_type(v, json_type_int) ? json_object_get_int64(v) : -1;
    if (x < 0 || x > 0xffff)
        return vive_parse_fail(p, "config: '%s' must be an integer 0..65535", key);
    *out = (uint16_t)x;
    return HMD_SUCCESS;
}

/* rows x (3 or 4) numbers; a 4th column is a translation, absent = 0. */
static hmd_result vive_get_matrix(vive_parse *p, json_object *v, const char *path, int rows,
                                  int min_cols, int max_cols, double *out, int out_cols)
{
    if (!json_object_is_type(v, json_type_array) || json_object_array_length(v) != (size_t)rows)
        goto bad;
    for (int r = 0; r < rows; r++) {
        json_object *row = json_object_array_get_idx(v, (size_t)r);
        if (!json_object_is_type(row, json_type_array))
            goto bad;
        size_t cols = json_object_array_length(row);
        if (cols < (size_t)min_cols || cols > (size_t)max_cols)
            goto bad;
        for (int c = 0; c < out_cols; c++) {
            double x = 0;
            if ((size_t)c < cols && !vive_number(json_object_array_get_idx(row, (size_t)c), &x))
                goto bad;
            out[r * out_cols + c] = x;
        }
    }
    return HMD_SUCCESS;
bad:
    if (min_cols == max_cols)
        return vive_parse_fail(p, "config: '%s' must be a %dx%d array of finite numbers", path,
                               rows, min_cols);
    return vive_parse_fail(p, "config: '%s' must be a %dx%d or %dx%d array of finite numbers",
                           path, rows, min_cols, rows, max_cols);
}

static hmd_result vive_parse_channel(vive_parse *p, json_object *eye, const char *base,
                                     const char *key, vive_lens_channel *ch)
{
    char path[160], sub[192];
    vive_path(path, sizeof path, base, key);
    json_object *o = vive_member(eye, key);
    if (!vive_present(o))
        return vive_parse_fail(p, "config: '%s' is missing", path);
    if (!json_object_is_type(o, json_type_object))
        return vive_parse_fail(p, "config: '%s' must be an object", path);

    json_object *t = vive_member(o, "type");
    if (!vive_present(t) || !json_object_is_type(t, json_type_string))
        return vive_parse_fail(p, "config: '%s.type' must be a string", path);
    const char *ts = json_object_get_string(t);
    if (strcmp(ts, "DISTORT_DPOLY3") == 0)
        ch->type = VIVE_DISTORT_DPOLY3;
    else if (strcmp(ts, "DISTORT_DPOLY3_SCALED") == 0)
        ch->type = VIVE_DISTORT_DPOLY3_SCALED;
    else
        return vive_parse_fail(p, "config: '%s.type' is \"%.40s\", not DISTORT_DPOLY3 or "
                               "DISTORT_DPOLY3_SCALED", path, ts);

    hmd_result r;
    if ((r = vive_get_number(p, o, path, "center_x", 1, 0, &vive_range_center, &ch->center[0])) ||
        (r = vive_get_number(p, o, path, "center_y", 1, 0, &vive_range_center, &ch->center[1])))
        return r;

    json_object *c = vive_member(o, "coeffs");
    snprintf(sub, sizeof sub, "%s.coeffs", path);
    if (!vive_present(c))
        return vive_parse_fail(p, "config: '%s' is missing", sub);
    if (!json_object_is_type(c, json_type_array) || json_object_array_length(c) > 8)
        return vive_parse_fail(p, "config: '%s' must be an array of up to 8 numbers", sub);
    size_t n = json_object_array_length(c);
    memset(ch->coeffs, 0, sizeof ch->coeffs);
    for (size_t i = 0; i < n; i++)
        if (!vive_number(json_object_array_get_idx(c, i), &ch->coeffs[i]))
            return vive_parse_fail(p, "config: '%s' must be an array of up to 8 finite numbers",
                                   sub);
    for (size_t i = 0; i < n; i++)
        if ((r = vive_check_range(p, sub, (int)i, ch->coeffs[i], &vive_range_coeff)))
            return r;
    /* PROTOCOL.md 4: plain DPOLY3 has no 4th term, whatever the slot holds. */
    if (ch->type == VIVE_DISTORT_DPOLY3)
        ch->coeffs[3] = 0;
    return HMD_SUCCESS;
}

static hmd_result vive_parse_eye(vive_parse *p, json_object *eye, int index, vive_eye *e)
{
    char base[64], path[160];
    snprintf(base, sizeof base, "tracking_to_eye_transform[%d]", index);
    if (!json_object_is_type(eye, json_type_object))
        return vive_parse_fail(p, "config: '%s' must be an object", base);

    hmd_result r;
    if ((r = vive_parse_channel(p, eye, base, "distortion_red", &e->channel[VIVE_CHANNEL_RED])) ||
        (r = vive_parse_channel(p, eye, base, "distortion", &e->channel[VIVE_CHANNEL_GREEN])) ||
        (r = vive_parse_channel(p, eye, base, "distortion_blue", &e->channel[VIVE_CHANNEL_BLUE])) ||
        (r = vive_get_number(p, eye, base, "grow_for_undistort", 1, 0, &vive_range_grow,
                             &e->grow_for_undistort)) ||
        (r = vive_get_number(p, eye, base, "undistort_r2_cutoff", 1, 0, &vive_range_r2_cutoff,
                             &e->undistort_r2_cutoff)))
        return r;

    vive_path(path, sizeof path, base, "intrinsics");
    json_object *in = vive_member(eye, "intrinsics");
    if (!vive_present(in))
        return vive_parse_fail(p, "config: '%s' is missing", path);
    if ((r = vive_get_matrix(p, in, path, 3, 3, 3, &e->intrinsics[0][0], 3)))
        return r;
    for (int i = 0; i < 9; i++)
        if ((r = vive_check_range(p, path, i, e->intrinsics[i / 3][i % 3],
                                  i == 0 || i == 4 ? &vive_range_focal : &vive_range_intrinsic)))
            return r;

    /* Vive: extrinsics 3x4 (rotation | translation). Index: eye_to_head 3x3
     * (rotation only, translation 0). Either shape is accepted for either. */
    memset(e->eye_to_head, 0, sizeof e->eye_to_head);
    for (int i = 0; i < 3; i++)
        e->eye_to_head[i][i] = 1;
    const char *xkey = vive_present(vive_member(eye, "extrinsics")) ? "extrinsics" : "eye_to_head";
    json_object *x = vive_member(eye, xkey);
    if (vive_present(x)) {
        vive_path(path, sizeof path, base, xkey);
        if ((r = vive_get_matrix(p, x, path, 3, 3, 4, &e->eye_to_head[0][0], 4)))
            return r;
        for (int i = 0; i < 12; i++)
            if ((r = vive_check_range(p, path, i, e->eye_to_head[i / 4][i % 4],
                                      i % 4 == 3 ? &vive_range_translation : &vive_range_rotation)))
                return r;
    }
    return HMD_SUCCESS;
}

static int vive_hex_digit(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

/* display_edid: one hex string, or an array of them (the real configs hold
 * ["", ""]); the first non-empty one is the EDID. Only the first 256 bytes
 * (base block + one extension) are kept: the refresh is in the base block. */
static hmd_result vive_parse_edid(vive_parse *p, json_object *root, vive_device_desc *d)
{
    json_object *v = vive_member(root, "display_edid");
    d->edid_len = 0;
    if (!vive_present(v))
        return HMD_SUCCESS;
    json_object *str = NULL;
    if (json_object_is_type(v, json_type_string)) {
        str = v;
    } else if (json_object_is_type(v, json_type_array)) {
        size_t n = json_object_array_length(v);
        for (size_t i = 0; i < n; i++) {
            json_object *e = json_object_array_get_idx(v, i);
            if (!json_object_is_type(e, json_type_string))
                return vive_parse_fail(p, "config: 'display_edid[%zu]' must be a hex string", i);
            if (!str && json_object_get_string_len(e) > 0)
                str = e;
        }
    } else {
        return vive_parse_fail(p, "config: 'display_edid' must be a hex string or an array of "
                               "them");
    }
    if (!str)
        return HMD_SUCCESS;
    const char *s = json_object_get_string(str);
    size_t n = (size_t)json_object_get_string_len(str);
    if (n % 2)
        return vive_parse_fail(p, "config: 'display_edid' has an odd number of hex digits (%zu)",
                               n);
    for (size_t i = 0; i + 1 < n; i += 2) {
        int hi = vive_hex_digit(s[i]), lo = vive_hex_digit(s[i + 1]);
        if (hi < 0 || lo < 0)
            return vive_parse_fail(p, "config: 'display_edid' has a non-hex character at %zu",
                                   hi < 0 ? i : i + 1);
        if (d->edid_len < sizeof d->edid)
            d->edid[d->edid_len++] = (uint8_t)(hi << 4 | lo);
    }
    return HMD_SUCCESS;
}

static hmd_result vive_parse_imu(vive_parse *p, json_object *root, vive_device_desc *d)
{
    static const double ones[3] = {1, 1, 1};
    /* Vive: keys at top level; Pro, Pro 2, Index: under "imu". Where to look
     * is decided by where acc_bias is, not by the variant, so an unknown
     * model still parses. */
    json_object *imu = vive_member(root, "imu");
    json_object *src = root;
    const char *base = "";
    if (!vive_present(vive_member(root, "acc_bias")) && vive_present(imu)) {
        if (!json_object_is_type(imu, json_type_object))
            return vive_parse_fail(p, "config: 'imu' must be an object");
        src = imu;
        base = "imu";
    }
    hmd_imu_calibration *c = &d->info.imu;
    hmd_result r;
    if ((r = vive_get_vec(p, src, base, "acc_bias", 1, 3, NULL, &vive_range_acc_bias, c->acc_bias)) ||
        (r = vive_get_vec(p, src, base, "acc_scale", 0, 3, ones, &vive_range_scale, c->acc_scale)) ||
        (r = vive_get_vec(p, src, base, "gyro_bias", 1, 3, NULL, &vive_range_gyro_bias,
                          c->gyro_bias)) ||
        (r = vive_get_vec(p, src, base, "gyro_scale", 0, 3, ones, &vive_range_scale, c->gyro_scale)))
        return r;
    /* Default ranges until the device's 0x01 reply says otherwise. */
    vive_config_apply_ranges(d, &(vive_ranges){.gyro_exp = 1, .accel_exp = 1}, 0);
    return HMD_SUCCESS;
}

static hmd_result vive_parse_display(vive_parse *p, json_object *root, vive_device_desc *d)
{
    hmd_device_info *info = &d->info;
    json_object *dev = vive_member(root, "device");
    if (!vive_present(dev))
        return vive_parse_fail(p, "config: 'device' is missing");
    if (!json_object_is_type(dev, json_type_object))
        return vive_parse_fail(p, "config: 'device' must be an object");

    static const char *const size_keys[2] = {"eye_target_width_in_pixels",
                                             "eye_target_height_in_pixels"};
    uint32_t size[2];
    for (int i = 0; i < 2; i++) {
        json_object *v = vive_member(dev, size_keys[i]);
        if (!vive_present(v))
            return vive_parse_fail(p, "config: 'device.%s' is missing", size_keys[i]);
        int64_t x = json_object_is_type(v, json_type_int) ? json_object_get_int64(v) : 0;
        if (x < 1 || x > 16384)
            return vive_parse_fail(p, "config: 'device.%s' must be an integer 1..16384",
                                   size_keys[i]);
        size[i] = (uint32_t)x;
    }
    info->eye_width_px = size[0];
    info->eye_height_px = size[1];

    hmd_result r;
    if ((r = vive_get_number(p, dev, "device", "physical_aspect_x_over_y", 0,
                             (double)size[0] / size[1], &vive_range_aspect, &info->aspect_x_over_y)) ||
        (r = vive_get_number(p, dev, "device", "persistence", 0, 0, &vive_range_persistence,
                             &info->persistence_s)) ||
        (r = vive_get_number(p, root, "", "lens_separation", 0, 0, &vive_range_lens_separation,
                             &info->lens_separation_m)))
        return r;

    if ((r = vive_parse_edid(p, root, d)))
        return r;
    /* An EDID timing outside 30..240 Hz is a misparse or a placeholder, not
     * a panel a headset ships with: fall back to the variant's nominal rate. */
    double hz = vive_edid_refresh_hz(d->edid, d->edid_len);
    if (hz >= 30 && hz <= 240) {
        info->refresh_hz = hz;
        info->refresh_from_edid = 1;
    } else {
        info->refresh_hz = vive_default_refresh_hz(info->variant);
        info->refresh_from_edid = 0;
    }

    json_object *eyes = vive_member(root, "tracking_to_eye_transform");
    if (!vive_present(eyes))
        return vive_parse_fail(p, "config: 'tracking_to_eye_transform' is missing");
    if (!json_object_is_type(eyes, json_type_array) || json_object_array_length(eyes) != 2)
        return vive_parse_fail(p, "config: 'tracking_to_eye_transform' must be an array of 2 "
                               "eyes");
    for (int i = 0; i < 2; i++)
        if ((r = vive_parse_eye(p, json_object_array_get_idx(eyes, (size_t)i), i, &d->eye[i])))
            return r;
    return HMD_SUCCESS;
}

/* Element i of a JSON array as 3 finite numbers. */
static hmd_result vive_vec3_at(vive_parse *p, json_object *arr, size_t i, const char *path,
                               double out[3])
{
    json_object *v = json_object_array_get_idx(arr, i);
    if (!v || !json_object_is_type(v, json_type_array) || json_object_array_length(v) != 3)
        return vive_parse_fail(p, "config: '%s[%zu]' must be an array of 3 numbers", path, i);
    for (size_t k = 0; k < 3; k++)
        if (!vive_number(json_object_array_get_idx(v, k), &out[k]))
            return vive_parse_fail(p, "config: '%s[%zu]' must be an array of 3 finite numbers",
                                   path, i);
    return HMD_SUCCESS;
}

/* The sensor model comes in the config's tracking-reference frame; the
 * headset frame (x right, y up, z back: the IMU samples' frame) is, in it,
 * the config's "head" block (plus_x, plus_z, position: the Index) or, where
 * there is none (the Vive), x and z turned over: a half turn about y, as
 * the Index's head block states it. Checked on vive_cal: with the half
 * turn, the IMU's gravity and the stations' OOTX gravity agree to 1.7
 * degrees; without it, to 24.5 (twice the headset's pitch). */
static hmd_result vive_lighthouse_to_head(vive_parse *p, json_object *root, lh_sensor_model *m,
                                          size_t n)
{
    static const double half_x[3] = {-1, 0, 0}, half_z[3] = {0, 0, -1}, zero[3] = {0, 0, 0};
    double ax[3][3], pos[3];
    json_object *head = vive_member(root, "head");
    hmd_result r;
    /* position: the head's origin within the sensors' 1 m */
    static const vive_range axis_range = {-1, 1, ""}, pos_range = {-1, 1, " m"};
    if ((r = vive_get_vec(p, head, "head", "plus_x", 0, 3, half_x, &axis_range, ax[0])) ||
        (r = vive_get_vec(p, head, "head", "plus_z", 0, 3, half_z, &axis_range, ax[2])) ||
        (r = vive_get_vec(p, head, "head", "position", 0, 3, zero, &pos_range, pos)))
        return r;
    double lx = sqrt(ax[0][0] * ax[0][0] + ax[0][1] * ax[0][1] + ax[0][2] * ax[0][2]);
    double lz = sqrt(ax[2][0] * ax[2][0] + ax[2][1] * ax[2][1] + ax[2][2] * ax[2][2]);
    double dot = ax[0][0] * ax[2][0] + ax[0][1] * ax[2][1] + ax[0][2] * ax[2][2];
    if (fabs(lx - 1) > 1e-3 || fabs(lz - 1) > 1e-3 || fabs(dot) > 1e-3)
        return vive_parse_fail(p, "config: 'head.plus_x' and 'head.plus_z' must be unit and "
                               "at right angles (lengths %.6f, %.6f, dot %.6f)", lx, lz, dot);
    /* y = z x x */
    ax[1][0] = ax[2][1] * ax[0][2] - ax[2][2] * ax[0][1];
    ax[1][1] = ax[2][2] * ax[0][0] - ax[2][0] * ax[0][2];
    ax[1][2] = ax[2][0] * ax[0][1] - ax[2][1] * ax[0][0];
    for (size_t i = 0; i < n; i++) {
        double q[3], v[3];
        for (int k = 0; k < 3; k++) {
            q[k] = m->pos_m[i][k] - pos[k];
            v[k] = m->normal[i][k];
        }
        for (int a = 0; a < 3; a++) {
            m->pos_m[i][a] = ax[a][0] * q[0] + ax[a][1] * q[1] + ax[a][2] * q[2];
            m->normal[i][a] = ax[a][0] * v[0] + ax[a][1] * v[1] + ax[a][2] * v[2];
        }
    }
    return HMD_SUCCESS;
}

/* lighthouse_config (optional: absent leaves count 0). Ranges: a sensor sits
 * on the headset, so within 1 m of its origin; a normal is unit length to
 * 1e-3 (the real configs' are to 1e-6); the channel map is a one-to-one map
 * into the model (a duplicate would merge two sensors' hits). */
static hmd_result vive_parse_lighthouse(vive_parse *p, json_object *root, lh_sensor_model *m)
{
    static const char *const pts_key = "lighthouse_config.modelPoints";
    static const char *const nrm_key = "lighthouse_config.modelNormals";
    static const char *const map_key = "lighthouse_config.channelMap";
    json_object *lc = vive_member(root, "lighthouse_config");
    if (!vive_present(lc))
        return HMD_SUCCESS;
    json_object *pts = vive_member(lc, "modelPoints"), *nrm = vive_member(lc, "modelNormals");
    json_object *map = vive_member(lc, "channelMap");
    if (!vive_present(pts) || !json_object_is_type(pts, json_type_array))
        return vive_parse_fail(p, "config: '%s' must be an array of [x, y, z] points", pts_key);
    size_t n = json_object_array_length(pts);
    if (n == 0 || n > LH_MAX_SENSORS)
        return vive_parse_fail(p, "config: '%s' has %zu sensors (1 to %d supported)", pts_key, n,
                               LH_MAX_SENSORS);
    if (!vive_present(nrm) || !json_object_is_type(nrm, json_type_array) ||
        json_object_array_length(nrm) != n)
        return vive_parse_fail(p, "config: '%s' must be an array of %zu normals, one per point",
                               nrm_key, n);
    hmd_result r;
    for (size_t i = 0; i < n; i++) {
        if ((r = vive_vec3_at(p, pts, i, pts_key, m->pos_m[i])) ||
            (r = vive_vec3_at(p, nrm, i, nrm_key, m->normal[i])))
            return r;
        const double *q = m->pos_m[i], *v = m->normal[i];
        double dist = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
        double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        if (dist > 1.0)
            return vive_parse_fail(p, "config: '%s[%zu]' is %.3f m from the headset's origin "
                                   "(at most 1 m)", pts_key, i, dist);
        if (fabs(len - 1.0) > 1e-3)
            return vive_parse_fail(p, "config: '%s[%zu]' has length %.6f, not 1", nrm_key, i, len);
    }
    if ((r = vive_lighthouse_to_head(p, root, m, n)))
        return r;
    for (int i = 0; i < LH_MAX_SENSORS; i++)
        m->channel_map[i] = (int8_t)(i < (int)n ? i : -1);
    if (vive_present(map)) {
        /* channelMap[i] is the report id of model sensor i (libsurvive reads
         * it so, and with that reading its decode of index_lh2_cal and ours
         * name the same sensor for every hit); channel_map is the inverse. */
        if (!json_object_is_type(map, json_type_array) || json_object_array_length(map) > n)
            return vive_parse_fail(p, "config: '%s' must be an array of at most %zu report ids "
                                   "(one per model sensor)", map_key, n);
        size_t mn = json_object_array_length(map);
        int used[LH_MAX_SENSORS] = {0};
        for (size_t i = 0; i < LH_MAX_SENSORS; i++)
            m->channel_map[i] = -1;
        for (size_t i = 0; i < mn; i++) {
            double v;
            if (!vive_number(json_object_array_get_idx(map, i), &v) || v != floor(v) || v < 0 ||
                v >= LH_MAX_SENSORS)
                return vive_parse_fail(p, "config: '%s[%zu]' must be a report id 0..%d", map_key,
                                       i, LH_MAX_SENSORS - 1);
            if (used[(int)v]++)
                return vive_parse_fail(p, "config: '%s[%zu]' names report id %d a second time",
                                       map_key, i, (int)v);
            m->channel_map[(int)v] = (int8_t)i;
        }
    }
    m->count = (int)n;
    return HMD_SUCCESS;
}

static hmd_result vive_parse_root(vive_parse *p, json_object *root, vive_device_desc *d)
{
    hmd_device_info *info = &d->info;
    if (!json_object_is_type(root, json_type_object))
        return vive_parse_fail(p, "config: the JSON is not an object");
    hmd_result r;
    if ((r = vive_get_string(p, root, "model_number", 1, info->model, sizeof info->model)) ||
        (r = vive_get_string(p, root, "device_serial_number", 0, info->serial,
                             sizeof info->serial)) ||
        (r = vive_get_string(p, root, "mb_serial_number", 0, info->mainboard_serial,
                             sizeof info->mainboard_serial)) ||
        (r = vive_get_u16(p, root, "device_vid", &info->usb_vid)) ||
        (r = vive_get_u16(p, root, "device_pid", &info->usb_pid)))
        return r;
    info->variant = vive_variant_from_model(info->model);
    vive_axis_remap_for_variant(info->variant, &d->remap);
    if ((r = vive_parse_imu(p, root, d)) || (r = vive_parse_display(p, root, d)) ||
        (r = vive_parse_lighthouse(p, root, &d->lighthouse)))
        return r;
    return HMD_SUCCESS;
}

hmd_result vive_config_parse(const char *json, size_t len, vive_device_desc *out, char *err,
                             size_t err_cap)
{
    vive_parse p = {err, err_cap};
    if (err && err_cap)
        err[0] = '\0';
    if (!out)
        return HMD_ERROR_INVALID_ARGUMENT;
    memset(out, 0, sizeof *out);
    if (!json)
        return vive_parse_fail(&p, "config: no JSON");
    /* json-c takes an int length; a config is at most 64 KiB, and a caller
     * handing us more than 1 GiB has not got a config. */
    if (len > (1u << 30))
        return vive_parse_fail(&p, "config: JSON of %zu bytes is too large", len);
    /* Trailing NULs or whitespace (a C string, padding) are not content. */
    while (len > 0 && (json[len - 1] == '\0' || json[len - 1] == ' ' || json[len - 1] == '\n' ||
                       json[len - 1] == '\r' || json[len - 1] == '\t'))
        len--;
    if (len == 0)
        return vive_parse_fail(&p, "config: JSON is empty");

    struct json_tokener *tok = json_tokener_new_ex(VIVE_CONFIG_JSON_DEPTH);
    if (!tok)
        return vive_parse_fail(&p, "config: out of memory starting the JSON parser");
    json_object *root = json_tokener_parse_ex(tok, json, (int)len);
    enum json_tokener_error jerr = json_tokener_get_error(tok);
    size_t end = json_tokener_get_parse_end(tok);
    hmd_result r = HMD_SUCCESS;
    if (!root) {
        if (jerr == json_tokener_continue)
            r = vive_parse_fail(&p, "config: JSON ends early (after %zu bytes)", len);
        else if (jerr == json_tokener_error_depth)
            r = vive_parse_fail(&p, "config: JSON nests deeper than %d levels (at byte %zu)",
                                VIVE_CONFIG_JSON_DEPTH, end);
        else
            r = vive_parse_fail(&p, "config: JSON syntax error at byte %zu: %s", end,
                                json_tokener_error_desc(jerr));
    } else if (end < len) {
        r = vive_parse_fail(&p, "config: unexpected data after the JSON at byte %zu", end);
    } else {
        r = vive_parse_root(&p, root, out);
    }
    json_object_put(root);
    json_tokener_free(tok);
    if (r != HMD_SUCCESS)
        memset(out, 0, sizeof *out); /* no half-filled description escapes */
    return r;
}
