/*
 * The whole API driven by a fuzzed capture and a fuzzed call script:
 * the reads, tracking (set_tracking with any method, any size and tail, locate and locate_ext
 * at any time, with any ext size), info, stats, timing and eye optics at any struct size,
 * timing (vsync and photon prediction, ticks to host at any frame and tick),
 * optics (size, projection, distortion, visibility mask and hidden-area mesh,
 * any eye, scale, kind and capacity; not the warp mesh, whose build measures
 * every panel pixel: 2.7 s per input under the sanitizers even on a fixed
 * grid, so tests/test_optics_warp.c and test_api_optics.c cover it),
 * and the light path (LH1 pulses and LH2 0x28 reports through the device's
 * decoders, OOTX, tracker and solver, on its config's sensor model).
 *
 * Input: capture bytes, script bytes, u16 LE script length (clamped to what
 * is there). The script sits after the capture, so a mutation of the capture
 * leaves the calls as they were. Each op byte picks a call (op % 8) and the
 * bytes after it its arguments (zeros once the script runs out): times,
 * frames and ticks near "now", near the ends of the 64-bit ranges, or any.
 * The script runs up to FUZZ_ROUNDS times, the stream moving on by one read
 * between passes, so calls interleave with samples arriving. What each call
 * returns is checked against its contract: a result the header allows, a
 * message on every error, unit quaternions, vsync and photon times that go
 * forward with the frame, host times ordered as the ticks are, sizes that
 * are not 0, two-call idioms that agree with themselves.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_common.h"
#include "hmd/hmd.h"
#include "api/api_light.h"
#include "vive/vive_lightcap_lh2.h"

#define FUZZ_ROUNDS 64    /* passes over the script; each pumps the stream */
#define FUZZ_MESH_MAX 65536
#define FUZZ_HIDDEN_RT_PX 16

typedef struct script {
    const uint8_t *p;
    size_t n, off;
} script;

static uint8_t s_u8(script *s) { return s->off < s->n ? s->p[s->off++] : 0; }

static uint64_t s_bytes(script *s, int k)
{
    uint64_t v = 0;
    for (int i = 0; i < k; i++)
        v |= (uint64_t)s_u8(s) << (8 * i);
    return v;
}

static double s_double(script *s)
{
    uint64_t b = s_bytes(s, 8);
    double d;
    memcpy(&d, &b, sizeof d);
    return d;
}

/* The ends of the 64-bit ranges, signed and unsigned (as int64): where the
 * overflows hide, and a random value almost never lands near one. */
static const int64_t fuzz_edges[] = {
    INT64_MIN, INT64_MIN / 2, -(INT64_C(1) << 62), -INT64_C(3600000000000), -1, 0, 1,
    INT64_C(3600000000000), INT64_C(1) << 52, INT64_C(1) << 62, INT64_MAX / 2, INT64_MAX,
};
#define FUZZ_EDGES (sizeof fuzz_edges / sizeof fuzz_edges[0])

/* A time or count: near `base` (most of the range the API accepts), near
 * one of the edges, or any 64-bit value at all. */
static int64_t s_near(script *s, int64_t base, int64_t unit)
{
    uint8_t mode = s_u8(s);
    if ((mode & 7) == 0)
        return (int64_t)s_bytes(s, 8);
    if ((mode & 7) == 1) {
        uint64_t e = (uint64_t)fuzz_edges[(mode >> 3) % FUZZ_EDGES];
        return (int64_t)(e + (uint64_t)(int64_t)(int8_t)s_u8(s)); /* wraps, as the API's callers may */
    }
    int64_t d = (int16_t)s_bytes(s, 2);
    if (base > INT64_MAX / 2 || base < INT64_MIN / 2)
        return base;
    return base + d * unit * ((mode >> 3) + 1);
}

static hmd_context *g_ctx;

/* Every call's result: a value the header defines; errors say why. A
 * broken contract is a crash, with the call named for the triage. */
static hmd_result check_result(hmd_result r, const char *call)
{
    if (r > HMD_PHASE_UNKNOWN || r < HMD_ERROR_BAD_LINE || (r < 0 && !hmd_context_last_error(g_ctx)[0])) {
        fprintf(stderr, "fuzz_api: %s returned %d, message '%s'\n", call, (int)r,
                hmd_context_last_error(g_ctx));
        abort();
    }
    return r;
}
#define check(call) check_result((call), #call)

static void unit_quat(const double q[4])
{
    double n = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if (!(fabs(n - 1.0) < 1e-6))
        abort();
}

static void op_tracking(hmd_device *dev, script *s)
{
    uint8_t b = s_u8(s);
    if (b & 1) {
        hmd_tracking_config c = {.size = sizeof c,
                                 .fusion = (hmd_fusion_method)(s_u8(s) % 8),
                                 .predictor = (hmd_predictor)(s_u8(s) % 10),
                                 .neck_model_disabled = (b >> 1) & 1};
        if (b & 4)
            c.eye_above_pivot_m = s_double(s);
        if (b & 8)
            c.eye_forward_m = s_double(s);
        /* The caller's struct is as large as any size it claims (a u8):
         * the tail past ours is zero unless the script sets a byte of it. */
        union {
            hmd_tracking_config c;
            unsigned char b[256];
        } u = {.b = {0}};
        if (b & 32)
            c.size = s_u8(s);
        if (b & 64)
            u.b[sizeof c + s_u8(s) % (sizeof u.b - sizeof c)] = s_u8(s);
        memcpy(u.b, &c, sizeof c);
        int tail_set = 0;
        for (size_t i = sizeof c; i < c.size; i++)
            tail_set |= u.b[i] != 0;
        /* A size below ours is refused; a larger one is read up to what it
         * says and refused when a byte this library does not know is set. */
        hmd_result r = check(hmd_device_set_tracking(dev, (b & 16) ? NULL : &u.c));
        if (!(b & 16) &&
            (c.fusion > HMD_FUSION_ESKF || c.predictor > HMD_PREDICTOR_ADAPTIVE || c.size < sizeof c || tail_set) &&
            r != HMD_ERROR_INVALID_ARGUMENT)
            abort();
        return;
    }
    hmd_pose p;
    hmd_device_info info = {.size = sizeof info};
    check(hmd_device_get_info(dev, &info));
    hmd_result r;
    if (b & 2) {
        double sec = (b & 4) ? s_double(s) : (int16_t)s_bytes(s, 2) * 1e-3;
        r = check(hmd_device_locate_from_now(dev, sec, &p));
    } else {
        hmd_pose now;
        check(hmd_device_locate_from_now(dev, 0.0, &now));
        int64_t at = s_near(s, now.time_ns, 1000000);
        if (b & 32) {
            /* Any ext size: below 0.1's layout refused, else what fits
             * written and size set to it (never past sizeof). */
            hmd_pose_ext ext;
            memset(&ext, 0xa5, sizeof ext);
            uint32_t asked = (uint32_t)(s_u8(s) % (sizeof ext + 8));
            ext.size = asked;
            r = check(hmd_device_locate_ext(dev, at, &p, (b & 64) ? NULL : &ext));
            const size_t v01 = offsetof(hmd_pose_ext, covered_max_xz_m) + sizeof ext.covered_max_xz_m;
            if (r == HMD_SUCCESS && !(b & 64) &&
                (asked < v01 || ext.size != (asked < sizeof ext ? asked : sizeof ext)))
                abort();
            if (r == HMD_SUCCESS && !(b & 64) && ext.size >= sizeof ext &&
                !(isnan(ext.position_sigma_m) || ext.position_sigma_m >= 0))
                abort();
        } else {
            r = check(hmd_device_locate(dev, at, &p));
        }
    }
    const uint32_t known = HMD_POSE_VALID | HMD_POSE_TRACKED | HMD_POSE_PREDICTED |
                           HMD_POSE_DEGRADED | HMD_POSE_POSITION_VALID | HMD_POSE_POSITION_TRACKED;
    if (r == HMD_SUCCESS && (p.flags & HMD_POSE_VALID))
        unit_quat(p.orientation);
    if (r == HMD_SUCCESS && (p.flags & HMD_POSE_POSITION_VALID) &&
        !(isfinite(p.position_m[0]) && isfinite(p.position_m[1]) && isfinite(p.position_m[2])))
        abort();
    if (r == HMD_SUCCESS && (p.flags & ~known))
        abort();
}

/* A library-filled struct (info, stats, timing, eye optics) of any size below 1024 the
 * script claims, in a buffer as large: below ours it is refused with
 * nothing written; else ours is written, size says so, and not a byte
 * after it changes. */
static void op_out_size(hmd_device *dev, script *s)
{
    static union {
        hmd_device_info info;
        hmd_device_stats st;
        hmd_timing_info ti;
        hmd_eye_optics eo;
        unsigned char b[1024 + 64];
    } u;
    uint8_t b = s_u8(s);
    uint32_t size = (uint32_t)(s_bytes(s, 2) % 1024);
    const size_t ours[4] = {sizeof u.info, sizeof u.st, sizeof u.ti, sizeof u.eo};
    memset(u.b, 0xa5, sizeof u.b);
    memcpy(u.b, &size, sizeof size);
    hmd_result r = check(b % 4 == 0   ? hmd_device_get_info(dev, &u.info)
                         : b % 4 == 1 ? hmd_device_get_stats(dev, &u.st)
                         : b % 4 == 2 ? hmd_device_get_timing(dev, &u.ti)
                                      : hmd_device_get_eye_optics(dev, (hmd_eye)((b >> 2) & 1), 0, &u.eo));
    size_t untouched = ours[b % 4];
    int may_fail = b % 4 == 3; /* the optics build can fail on a fuzzed config */
    if (r != HMD_SUCCESS) {
        if (r > 0 || (!may_fail && (r != HMD_ERROR_INVALID_ARGUMENT || size >= ours[b % 4])))
            abort();
        untouched = sizeof size;
    } else {
        uint32_t written;
        memcpy(&written, u.b, sizeof written);
        if (size < ours[b % 4] || written != ours[b % 4])
            abort();
    }
    for (size_t i = untouched; i < sizeof u.b; i++)
        if (u.b[i] != 0xa5)
            abort();
}

static void op_timing(hmd_device *dev, script *s)
{
    hmd_timing_info ti = {.size = sizeof ti};
    check(hmd_device_get_timing(dev, &ti));
    uint8_t b = s_u8(s);
    int64_t a = 0, c = 0;
    hmd_result r1, r2;
    switch (b % 4) {
    case 0: {
        uint64_t f = (uint64_t)s_near(s, (int64_t)(ti.frame_id & (UINT64_MAX >> 2)), 1);
        r1 = check(hmd_device_predict_vsync(dev, f, &a));
        r2 = check(hmd_device_predict_vsync(dev, f + 1, &c));
        break;
    }
    case 1: {
        uint64_t f = (uint64_t)s_near(s, (int64_t)(ti.frame_id & (UINT64_MAX >> 2)), 1);
        r1 = check(hmd_device_photon_time(dev, f, &a));
        r2 = check(hmd_device_photon_time(dev, f + 1, &c));
        break;
    }
    case 2: {
        /* Near the newest sample's ticks, and ordered as the ticks are
         * against that sample's own host time. */
        uint64_t ref = api_device_get(dev)->clock.last_ticks;
        uint64_t t = (uint64_t)s_near(s, (int64_t)(ref & (UINT64_MAX >> 2)), 480000);
        int64_t at_ref = 0;
        r1 = check(hmd_device_ticks_to_host(dev, t, &a));
        r2 = check(hmd_device_ticks_to_host(dev, t + 48000, &c));
        if (r1 >= 0 && check(hmd_device_ticks_to_host(dev, ref, &at_ref)) >= 0 &&
            (t >= ref ? a < at_ref : a > at_ref))
            abort();
        break;
    }
    default: {
        double sec;
        uint64_t id;
        check(hmd_device_time_since_last_vsync(dev, &sec, &id));
        return;
    }
    }
    /* The next frame, or a later tick, is never earlier. */
    if (r1 >= 0 && r2 >= 0 && c < a)
        abort();
}

static hmd_eye s_eye(script *s)
{
    uint8_t e = s_u8(s);
    return (hmd_eye)(e < 250 ? e & 1 : e); /* now and then an eye that does not exist */
}

/* The two-call idiom: count, then fill with exactly that capacity. */
static void op_optics(hmd_device *dev, script *s)
{
    static hmd_vec2f v[FUZZ_MESH_MAX];
    static uint32_t idx[FUZZ_MESH_MAX * 3];
    uint8_t b = s_u8(s);
    hmd_eye eye = s_eye(s);
    uint32_t nv = 0, ni = 0, nv2 = 0, ni2 = 0;
    hmd_result r;
    switch (b % 6) {
    case 0: {
        hmd_distortion_uv d;
        float u, w;
        uint32_t bu = (uint32_t)s_bytes(s, 4), bw = (uint32_t)s_bytes(s, 4);
        memcpy(&u, &bu, 4);
        memcpy(&w, &bw, 4);
        if (b & 8) { /* mostly the panel's own range */
            u = (float)(bu % 1201) / 1000.0f - 0.1f;
            w = (float)(bw % 1201) / 1000.0f - 0.1f;
        }
        r = check(hmd_device_compute_distortion(dev, eye, u, w, &d));
        if (r == HMD_SUCCESS && d.valid && !(isfinite(d.green[0]) && isfinite(d.green[1])))
            abort();
        return;
    }
    case 1: {
        hmd_fov_tan f;
        r = check(hmd_device_get_projection_raw(dev, eye, &f));
        if (r == HMD_SUCCESS && !(f.left < f.right && f.top < f.bottom)) /* v down: top < bottom */
            abort();
        return;
    }
    case 2: {
        uint32_t wpx = 0, hpx = 0;
        double scale = (b & 8) ? s_double(s) : s_u8(s) / 16.0;
        r = check(hmd_device_get_recommended_size(dev, eye, scale, &wpx, &hpx));
        if (r == HMD_SUCCESS && (wpx == 0 || hpx == 0 || wpx > 65536 || hpx > 65536))
            abort();
        return;
    }
    case 3: {
        hmd_visibility_mask_kind k = (hmd_visibility_mask_kind)(s_u8(s) % 5);
        r = check(hmd_device_get_visibility_mask(dev, eye, k, 0, &nv, NULL, 0, &ni, NULL));
        if (r != HMD_SUCCESS || nv > FUZZ_MESH_MAX || ni > 3 * FUZZ_MESH_MAX)
            return;
        r = check(hmd_device_get_visibility_mask(dev, eye, k, nv, &nv2, v, ni, &ni2, idx));
        if (r != HMD_SUCCESS || nv2 != nv || ni2 != ni)
            abort();
        for (uint32_t i = 0; i < ni; i++)
            if (idx[i] >= nv)
                abort();
        if (nv && ni && (b & 8)) /* one short: refused, never cut */
            if (hmd_device_get_visibility_mask(dev, eye, k, nv - 1, &nv2, v, ni, &ni2, idx) !=
                HMD_ERROR_SIZE_INSUFFICIENT)
                abort();
        return;
    }
    case 4: {
        hmd_visibility_mask_kind k = (hmd_visibility_mask_kind)(s_u8(s) % 5);
        r = check(hmd_device_get_hidden_area_mesh(dev, eye, k, 0, &nv, NULL));
        if (r != HMD_SUCCESS || nv > FUZZ_MESH_MAX)
            return;
        r = check(hmd_device_get_hidden_area_mesh(dev, eye, k, nv, &nv2, v));
        if (r != HMD_SUCCESS || nv2 != nv)
            abort();
        return;
    }
    default: {
        hmd_eye_optics o = {.size = sizeof o};
        check(hmd_device_get_eye_optics(dev, eye, 0, &o)); /* no warp mesh: see the top */
        return;
    }
    }
}

/* The device's light path (api_light.h: decoders, OOTX, tracker, solver)
 * fed from the script: LH1 pulses (sensor, length, start step) as 0x25
 * reports hand them over, or one LH2 0x28 report; then what it solved. */
static void op_lighthouse(hmd_device *dev, script *s, uint64_t *ticks)
{
    api_device *ad = api_device_get(dev);
    uint8_t b = s_u8(s);
    if ((b & 3) == 3) {
        static lh_tracker_pose poses[64];
        uint32_t cap = b >> 2 & 63, n = 0;
        api_light_info li;
        check(api_light_get_info(dev, &li));
        if (check(api_light_read_poses(dev, cap, &n, poses)) != HMD_SUCCESS || n > cap)
            abort();
        for (uint32_t i = 0; i < n; i++) {
            const quat *q = &poses[i].world_from_head.q;
            double qq[4] = {q->w, q->x, q->y, q->z};
            unit_quat(qq);
        }
        return;
    }
    pthread_mutex_lock(&ad->lock);
    if (b & 1) {
        for (int i = 0, n = 1 + (b >> 2) % 32; i < n; i++) {
            uint8_t sensor = s_u8(s);
            uint16_t len = (uint16_t)s_bytes(s, 2);
            *ticks += s_bytes(s, 2) * ((b & 128) ? 64 : 1);
            api_light_on_pulse(ad, sensor, len, *ticks);
        }
    } else {
        uint8_t rep[VIVE_LH2_REPORT_LEN] = {0x28};
        for (int i = 1; i < VIVE_LH2_REPORT_LEN; i++)
            rep[i] = s_u8(s);
        vive_lh2_report out;
        *ticks += 48000;
        /* The decoder unwraps against the IMU's newest sample: here, *ticks. */
        vive_tick_unwrap imu = {.started = 1, .last = (uint32_t)*ticks, .value = *ticks};
        if (vive_decode_lightcap_lh2(rep, sizeof rep, &imu, &out) == HMD_SUCCESS) {
            if (out.count < 0 || out.count > VIVE_LH2_EVENTS_MAX)
                abort();
            for (int i = 0; i < out.count; i++)
                api_light_on_lh2(ad, &out.ev[i]);
        }
    }
    pthread_mutex_unlock(&ad->lock);
}

static const uint32_t fuzz_caps[8] = {0, 1, 2, 3, 7, 64, 4096, 5};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 2)
        return 0;
    size_t slen = (size_t)data[size - 2] | (size_t)data[size - 1] << 8;
    if (slen > size - 2)
        slen = size - 2;
    size_t clen = size - 2 - slen;
    script sc = {.p = data + clen, .n = slen};

    if (hmd_context_create(NULL, &g_ctx) != HMD_SUCCESS)
        abort();
    hmd_device *dev = NULL;
    if (fuzz_open_buffer(g_ctx, data, clen, "input.cap", &dev) != HMD_SUCCESS) {
        hmd_context_destroy(g_ctx);
        return 0;
    }
    static hmd_imu_sample smp[4096];
    static hmd_vsync_event vs[4096];
    api_device *ad = api_device_get(dev);
    if (!ad)
        abort();
    /* A coarse hidden-area boundary: traced to 1 px of the full render target
     * (the default) it costs 330 ms per input under the sanitizers; on a
     * FUZZ_HIDDEN_RT_PX square target to 2 px, a few ms. The code run is the
     * same, with fewer march steps and subdivisions. */
    ad->optics_params = (optics_eye_params){
        .hidden = {.tol_px = 2, .rt_width_px = FUZZ_HIDDEN_RT_PX, .rt_height_px = FUZZ_HIDDEN_RT_PX}};
    uint64_t lh_ticks = 0, delivered = 0;
    int ended = 0;
    for (int round = 0; round < FUZZ_ROUNDS && (!ended || round == 0); round++) {
        sc.off = 0;
        do {
            uint8_t op = s_u8(&sc);
            uint32_t n = 0, cap = fuzz_caps[(op >> 3) & 7];
            hmd_result r;
            switch (op & 7) {
            case 0:
                r = check(hmd_device_read_samples(dev, 0, cap, &n, smp));
                if (cap && n > cap)
                    abort();
                delivered += cap ? n : 0;
                break;
            case 1:
                r = check(hmd_device_read_vsyncs(dev, cap, &n, vs));
                if (r != HMD_SUCCESS || (cap && n > cap))
                    abort();
                break;
            case 2: {
                if (op & 0x80) {
                    op_out_size(dev, &sc);
                    break;
                }
                hmd_device_stats st = {.size = sizeof st};
                check(hmd_device_get_stats(dev, &st));
                if (st.samples < delivered || !(st.replay_progress >= 0 && st.replay_progress <= 1))
                    abort();
                break;
            }
            case 3:
            case 4:
                op_tracking(dev, &sc);
                break;
            case 5:
                op_timing(dev, &sc);
                break;
            case 6:
                op_optics(dev, &sc);
                break;
            default:
                op_lighthouse(dev, &sc, &lh_ticks);
                break;
            }
        } while (sc.off < sc.n);
        /* Between passes the stream moves on by one read. */
        uint32_t n = 0;
        hmd_result r = check(hmd_device_read_samples(dev, 0, 64, &n, smp));
        delivered += n;
        ended = r != HMD_SUCCESS && r != HMD_TIMEOUT;
    }
    if (hmd_device_close(dev) != HMD_SUCCESS)
        abort();
    /* A closed handle is refused, never used. */
    if (hmd_device_get_stats(dev, &(hmd_device_stats){.size = sizeof(hmd_device_stats)}) != HMD_ERROR_INVALID_HANDLE)
        abort();
    hmd_context_destroy(g_ctx);
    return 0;
}
