/* synth_light: LH1 base stations and their pulses (contract in synth_light.h). */
#include "synth_light.h"

#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lighthouse/lh_ootx.h"
#include "lighthouse/lh_project.h"

#define SYNC_OFFSET_TICKS 10   /* a sensor's flash start: a fixed offset of +- this, */
#define SYNC_LATE_P 0.2        /* or, for one sensor-station pair in five, 20-170 late, */
#define SYNC_NOISE_TICKS 1.0   /* and noise of this sigma (vive_cal: 0.3-2 per pair) */
#define SYNC_LEN_SPREAD 100    /* flash lengths: +- this about 2950 + 500 k */
#define HIT_NOISE_TICKS 0.6    /* a hit's own timing noise, sigma (vive_cal: 0.5-0.7) */
#define SWEEP_JITTER_TICKS 5.4 /* the whole sweep against its flash, sigma (vive_cal) */
#define FOV_RAD (60.0 * M_PI / 180.0)
#define P_REFLECTION 0.3       /* per slot, with reflections on */
#define P_STRAY 0.1
#define P_LONE 0.1             /* a reflection on a sensor the sweep did not light */

static void norm3(double v[3])
{
    double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; i++)
        v[i] /= n;
}

static void cross3(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

void synth_light_model(lh_sensor_model *m)
{
    memset(m, 0, sizeof *m);
    int n = 0;
#define SENSOR(X, Y, Z, NX, NY, NZ)                                                            \
    do {                                                                                       \
        double nv[3] = {NX, NY, NZ};                                                           \
        norm3(nv);                                                                             \
        m->pos_m[n][0] = X, m->pos_m[n][1] = Y, m->pos_m[n][2] = Z;                            \
        memcpy(m->normal[n], nv, sizeof nv);                                                   \
        n++;                                                                                   \
    } while (0)
    /* front face: 8, tilted outwards with their position */
    for (int iy = 0; iy < 2; iy++)
        for (int ix = 0; ix < 4; ix++) {
            double x = -0.06 + 0.04 * ix, y = -0.025 + 0.05 * iy;
            SENSOR(x, y, -0.07, 3 * x, 3 * y, -1);
        }
    /* sides: 6 each, facing out and a little forward */
    for (int side = -1; side <= 1; side += 2)
        for (int iy = 0; iy < 3; iy++)
            for (int iz = 0; iz < 2; iz++)
                SENSOR(0.09 * side, -0.03 + 0.03 * iy, -0.045 + 0.03 * iz, side, 0, -0.35);
    /* top and bottom: 6 each */
    for (int tb = -1; tb <= 1; tb += 2)
        for (int ix = 0; ix < 3; ix++)
            for (int iz = 0; iz < 2; iz++)
                SENSOR(-0.05 + 0.05 * ix, 0.05 * tb, -0.05 + 0.03 * iz, 0, tb, -0.35);
#undef SENSOR
    m->count = n;
    for (int i = 0; i < LH_MAX_SENSORS; i++)
        m->channel_map[i] = (int8_t)(i < n ? i : -1);
}

uint16_t synth_half_from_float(float f)
{
    if (f == 0)
        return signbit(f) ? 0x8000 : 0;
    uint16_t sign = signbit(f) ? 0x8000 : 0;
    double a = fabs((double)f);
    if (a >= 65520.0)
        return sign | 0x7c00;
    int e;
    double m = frexp(a, &e); /* a = m * 2^e, m in [0.5, 1) */
    int be = e - 1 + 15;     /* biased exponent of 1.xxx form */
    if (be <= 0) /* subnormal: units of 2^-24 */
        return sign | (uint16_t)lrint(a / ldexp(1.0, -24));
    long mant = lrint((m * 2.0 - 1.0) * 1024.0);
    if (mant == 1024) {
        mant = 0;
        be++;
    }
    if (be >= 31)
        return sign | 0x7c00;
    return sign | (uint16_t)(be << 10) | (uint16_t)mant;
}

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

/* The 33-byte LH1 info block (lh_ootx_decode_lh1's layout) for a station. */
static void info_block(const lh_station_info *s, uint8_t out[LH1_OOTX_PAYLOAD_LEN])
{
    memset(out, 0, LH1_OOTX_PAYLOAD_LEN);
    put16(out + 0, s->fw_version);
    for (int i = 0; i < 4; i++)
        out[2 + i] = (uint8_t)(s->id >> (8 * i));
    for (int a = 0; a < 2; a++) {
        put16(out + 6 + 2 * a, synth_half_from_float(s->axis[a].phase));
        put16(out + 10 + 2 * a, synth_half_from_float(s->axis[a].tilt));
        put16(out + 16 + 2 * a, synth_half_from_float(s->axis[a].curve));
        put16(out + 23 + 2 * a, synth_half_from_float(s->axis[a].gib_phase));
        put16(out + 27 + 2 * a, synth_half_from_float(s->axis[a].gib_mag));
    }
    for (int i = 0; i < 3; i++)
        out[20 + i] = (uint8_t)(int8_t)lrint(127.0 * s->gravity[i]);
    out[31] = s->mode;
    out[32] = s->faults;
}

/* A station at pos looking at target (its -z towards it), y as up as can be. */
static void look_at(synth_lh_station *st, const double pos[3], const double target[3])
{
    double z[3], x[3], y[3], up[3] = {0, 1, 0};
    for (int i = 0; i < 3; i++)
        z[i] = pos[i] - target[i]; /* -z looks at the target */
    norm3(z);
    cross3(up, z, x);
    norm3(x);
    cross3(z, x, y);
    memcpy(st->pos, pos, sizeof st->pos);
    for (int i = 0; i < 3; i++) {
        st->rot[i][0] = x[i];
        st->rot[i][1] = y[i];
        st->rot[i][2] = z[i];
    }
}

static void rot_to_quat(const double r[3][3], double q[4])
{
    double tr = r[0][0] + r[1][1] + r[2][2];
    if (tr > 0) {
        double s = sqrt(tr + 1.0) * 2;
        q[0] = s / 4, q[1] = (r[2][1] - r[1][2]) / s, q[2] = (r[0][2] - r[2][0]) / s,
        q[3] = (r[1][0] - r[0][1]) / s;
    } else if (r[0][0] > r[1][1] && r[0][0] > r[2][2]) {
        double s = sqrt(1.0 + r[0][0] - r[1][1] - r[2][2]) * 2;
        q[0] = (r[2][1] - r[1][2]) / s, q[1] = s / 4, q[2] = (r[0][1] + r[1][0]) / s,
        q[3] = (r[0][2] + r[2][0]) / s;
    } else if (r[1][1] > r[2][2]) {
        double s = sqrt(1.0 + r[1][1] - r[0][0] - r[2][2]) * 2;
        q[0] = (r[0][2] - r[2][0]) / s, q[1] = (r[0][1] + r[1][0]) / s, q[2] = s / 4,
        q[3] = (r[1][2] + r[2][1]) / s;
    } else {
        double s = sqrt(1.0 + r[2][2] - r[0][0] - r[1][1]) * 2;
        q[0] = (r[1][0] - r[0][1]) / s, q[1] = (r[0][2] + r[2][0]) / s,
        q[2] = (r[1][2] + r[2][1]) / s, q[3] = s / 4;
    }
}

const lh_axis_cal *synth_light_station_cal(int s)
{
    /* Factory terms of the size the real stations carry. */
    static const lh_axis_cal cal[SYNTH_LH_STATIONS][2] = {
        {{0.0586f, 0.0013f, 0.0021f, 1.12f, 0.0042f, 0, 0}, {0.0622f, 0.0001f, -0.0013f, 2.31f, -0.0031f, 0, 0}},
        {{0.0228f, -0.0095f, 0.0008f, -0.52f, 0.0051f, 0, 0}, {0.0291f, -0.0079f, 0.0017f, 1.71f, 0.0022f, 0, 0}}};
    return cal[s & 1];
}

void synth_light_init(synth_light *l, uint64_t seed, synth_profile profile, uint64_t tick0,
                      uint64_t first_ticks, uint64_t end_ticks, int clean, int reflections,
                      FILE *truth)
{
    memset(l, 0, sizeof *l);
    synth_light_model(&l->model);
    synth_motion_init(&l->motion, profile, seed);
    synth_rng_seed(&l->rng, seed, 0x6c69676874ull /* "light" */);
    l->tick0 = tick0;
    l->slot0 = first_ticks;
    l->end_ticks = end_ticks;
    l->clean = clean;
    l->reflections = reflections;
    l->truth = truth;
    /* Two stations high in the front corners, both aimed at the head. */
    static const double pos[2][3] = {{-1.6, 2.3, -2.2}, {1.7, 2.2, -2.0}};
    static const double target[3] = {0, SYNTH_PIVOT_Y, 0};
    for (int s = 0; s < SYNTH_LH_STATIONS; s++) {
        const lh_axis_cal *cal = synth_light_station_cal(s);
        synth_lh_station *st = &l->st[s];
        look_at(st, pos[s], target);
        lh_station_info *in = &st->info;
        in->have_ootx = 1;
        in->id = 0x5e7e0000u + (uint32_t)(seed & 0xfff) * 2 + (uint32_t)s;
        in->fw_version = 0x6d06;
        in->mode = (uint8_t)(s + 1);
        in->axis[0] = cal[0];
        in->axis[1] = cal[1];
        /* what its accelerometer reads: world up in the station's frame */
        for (int i = 0; i < 3; i++)
            in->gravity[i] = (float)st->rot[1][i];
        uint8_t block[LH1_OOTX_PAYLOAD_LEN];
        info_block(in, block);
        st->ootx_len = lh_ootx_encode(block, LH1_OOTX_PAYLOAD_LEN, st->ootx_bits,
                                      SYNTH_LH_OOTX_BITS_MAX);
        /* start each station's stream somewhere in its frame, as a real
         * capture does */
        st->ootx_pos = (size_t)synth_rng_range(&l->rng, 0, (int64_t)st->ootx_len - 1);
        for (int i = 0; i < l->model.count; i++) {
            double off = synth_rng_range(&l->rng, -SYNC_OFFSET_TICKS, SYNC_OFFSET_TICKS);
            if (synth_rng_uniform(&l->rng) < SYNC_LATE_P)
                off += (double)synth_rng_range(&l->rng, 20, 170);
            l->flash_offset[s][i] = off;
        }
        if (truth) {
            double q[4];
            rot_to_quat(st->rot, q);
            fprintf(truth, "station,%d,%08x,%.9f,%.9f,%.9f,%.12f,%.12f,%.12f,%.12f,1", s,
                    (unsigned)in->id, st->pos[0], st->pos[1], st->pos[2], q[0], q[1], q[2], q[3]);
            for (int a = 0; a < 2; a++)
                fprintf(truth, ",%.6g,%.6g,%.6g,%.6g,%.6g", in->axis[a].phase, in->axis[a].tilt,
                        in->axis[a].curve, in->axis[a].gib_phase, in->axis[a].gib_mag);
            fprintf(truth, "\n");
        }
    }
}

/* The headset's pose at device ticks t. */
static void pose_at(const synth_light *l, double ticks, synth_truth *tr)
{
    synth_motion_eval(&l->motion, (ticks - (double)l->tick0) / 48e6, tr);
}

static lh_pose station_pose(const synth_lh_station *st)
{
    double q[4];
    rot_to_quat(st->rot, q);
    return (lh_pose){{q[0], q[1], q[2], q[3]}, {st->pos[0], st->pos[1], st->pos[2]}};
}

/* Sensor i seen by station s on a headset at tr: the axis's angle (the
 * shared forward model, lh_project, with the station's calibration), and
 * whether the sensor faces the station and lies within the field of view. */
static int sensor_angle(const synth_light *l, const synth_truth *tr, int i, int s, int axis,
                        double *angle)
{
    lh_pose head = {{tr->q[0], tr->q[1], tr->q[2], tr->q[3]}, {tr->pos[0], tr->pos[1], tr->pos[2]}};
    lh_pose sta = station_pose(&l->st[s]);
    if (!lh_visible(&sta, &head, l->model.pos_m[i], l->model.normal[i], 0.0))
        return 0;
    double a[2];
    for (int k = 0; k < 2; k++)
        a[k] = lh_project_sensor(LH_GEN1, k, &l->st[s].info.axis[k], &sta, &head, l->model.pos_m[i],
                                 NULL);
    *angle = a[axis];
    return fabs(a[0]) < FOV_RAD && fabs(a[1]) < FOV_RAD;
}

static void push_entry(synth_light *l, int sensor, int length, double start)
{
    if (l->qn >= SYNTH_LH_QUEUE_MAX)
        return;
    l->q[l->qn++] = (synth_light_entry){(uint8_t)sensor, (uint16_t)length, (uint64_t)llround(start)};
}

static int entry_end_cmp(const void *a, const void *b)
{
    const synth_light_entry *x = a, *y = b;
    uint64_t ex = x->start + x->length, ey = y->start + y->length;
    if (ex != ey)
        return ex < ey ? -1 : 1;
    return (int)x->sensor - (int)y->sensor;
}

static void gen_slot(synth_light *l)
{
    uint64_t k = l->slot++;
    double t0 = (double)l->slot0 + (double)k * SYNTH_LH_SLOT_TICKS;
    int sweeper = (int)((k >> 1) & 1), axis = (int)(k & 1);
    l->qn = l->qpos = 0;
    double t_sync[2] = {t0, t0 + SYNTH_LH_PAIR_TICKS};
    for (int s = 0; s < SYNTH_LH_STATIONS; s++) {
        synth_lh_station *st = &l->st[s];
        int bit = st->ootx_bits[st->ootx_pos];
        st->ootx_pos = (st->ootx_pos + 1) % st->ootx_len;
        int code = 4 * (s != sweeper) + 2 * bit + axis;
        synth_truth tr;
        pose_at(l, t_sync[s], &tr);
        for (int i = 0; i < l->model.count; i++) {
            double ang;
            if (!sensor_angle(l, &tr, i, s, axis, &ang))
                continue;
            double ds = l->clean ? 0 : l->flash_offset[s][i] + SYNC_NOISE_TICKS * synth_rng_gauss(&l->rng);
            int dl = l->clean ? 0 : (int)synth_rng_range(&l->rng, -SYNC_LEN_SPREAD, SYNC_LEN_SPREAD);
            push_entry(l, i, 2950 + 500 * code + dl, t_sync[s] + ds);
        }
        l->syncs++;
    }
    /* the sweep: each sensor the sweeping station sees, at its own time,
     * all of them shifted by the sweep's jitter against its flash */
    int hit_sensor[LH_MAX_SENSORS], nh = 0;
    double hit_angle[LH_MAX_SENSORS];
    double jitter = l->clean ? 0 : SWEEP_JITTER_TICKS * synth_rng_gauss(&l->rng);
    for (int i = 0; i < l->model.count; i++) {
        double t_hit = t_sync[sweeper] + SYNTH_LH_SLOT_TICKS / 2, ang = 0;
        int seen = 0;
        for (int it = 0; it < 3; it++) {
            synth_truth tr;
            pose_at(l, t_hit, &tr);
            seen = sensor_angle(l, &tr, i, sweeper, axis, &ang);
            if (!seen)
                break;
            t_hit = t_sync[sweeper] + SYNTH_LH_SLOT_TICKS / 2 + ang * SYNTH_LH_SLOT_TICKS / M_PI;
        }
        if (!seen) {
            l->occluded++;
            continue;
        }
        double noise = l->clean ? 0 : HIT_NOISE_TICKS * synth_rng_gauss(&l->rng);
        int len = l->clean ? 150 : (int)synth_rng_range(&l->rng, 80, 240);
        double start = t_hit + jitter + noise - len / 2.0;
        push_entry(l, i, len, start);
        hit_angle[nh] = ang;
        hit_sensor[nh++] = i;
        l->hits++;
        if (l->truth)
            fprintf(l->truth, "hit,%d,%d,%d,%" PRIu64 ",%.12f\n", sweeper, axis, i,
                    (uint64_t)llround(start) + (uint64_t)len / 2, ang);
    }
    if (l->reflections && nh > 0 && synth_rng_uniform(&l->rng) < P_REFLECTION) {
        /* a second hit on a sensor the sweep already hit */
        int i = hit_sensor[synth_rng_range(&l->rng, 0, nh - 1)];
        double a = (synth_rng_uniform(&l->rng) - 0.5) * 1.2;
        push_entry(l, i, (int)synth_rng_range(&l->rng, 60, 200),
                   t_sync[sweeper] + SYNTH_LH_SLOT_TICKS / 2 + a * SYNTH_LH_SLOT_TICKS / M_PI);
        l->extra_pulses++;
    }
    if (l->reflections && synth_rng_uniform(&l->rng) < P_STRAY) {
        /* a stray pulse between the syncs and the sweep window */
        push_entry(l, (int)synth_rng_range(&l->rng, 0, l->model.count - 1),
                   (int)synth_rng_range(&l->rng, 40, 300),
                   t0 + SYNTH_LH_PAIR_TICKS + 8000 + synth_rng_range(&l->rng, 0, 20000));
        l->extra_pulses++;
    }
    if (l->reflections && nh > 0 && nh < l->model.count && synth_rng_uniform(&l->rng) < P_LONE) {
        /* light that reached a sensor the sweep did not light (facing away
         * or covered) off a surface near the direct path: an angle near a
         * direct hit's. Nothing in the pulse tells it apart: the solver must */
        int i = (int)synth_rng_range(&l->rng, 0, l->model.count - 1);
        for (int tries = 0; tries < l->model.count; tries++, i = (i + 1) % l->model.count) {
            int lit = 0;
            for (int h = 0; h < nh; h++)
                lit |= hit_sensor[h] == i;
            if (!lit)
                break;
        }
        double a = hit_angle[synth_rng_range(&l->rng, 0, nh - 1)] +
                   (synth_rng_uniform(&l->rng) - 0.5) * 0.4;
        int len = (int)synth_rng_range(&l->rng, 60, 200);
        double start = t_sync[sweeper] + SYNTH_LH_SLOT_TICKS / 2 + a * SYNTH_LH_SLOT_TICKS / M_PI - len / 2.0;
        push_entry(l, i, len, start);
        l->extra_pulses++;
        if (l->truth)
            fprintf(l->truth, "reflection,%d,%d,%d,%" PRIu64 "\n", sweeper, axis, i,
                    (uint64_t)llround(start) + (uint64_t)len / 2);
    }
    qsort(l->q, (size_t)l->qn, sizeof l->q[0], entry_end_cmp);
}

const synth_light_entry *synth_light_peek(synth_light *l, int i)
{
    /* keep at least i + 1 entries queued: carry the rest over a new slot */
    while (l->qpos + i >= l->qn) {
        uint64_t next = l->slot0 + l->slot * (uint64_t)SYNTH_LH_SLOT_TICKS;
        if (next >= l->end_ticks)
            return NULL;
        synth_light_entry keep[SYNTH_LH_QUEUE_MAX];
        int nk = l->qn - l->qpos;
        memcpy(keep, l->q + l->qpos, (size_t)nk * sizeof keep[0]);
        gen_slot(l);
        int ng = l->qn;
        if (nk + ng > SYNTH_LH_QUEUE_MAX)
            ng = SYNTH_LH_QUEUE_MAX - nk;
        memmove(l->q + nk, l->q, (size_t)ng * sizeof l->q[0]);
        memcpy(l->q, keep, (size_t)nk * sizeof keep[0]);
        l->qn = nk + ng;
        l->qpos = 0;
    }
    return &l->q[l->qpos + i];
}

void synth_light_pop(synth_light *l)
{
    if (l->qpos < l->qn)
        l->qpos++;
}
