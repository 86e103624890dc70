/* api_light: light entries in, tracker poses out (contract in api_light.h). */
#include "api_light.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api_internal.h"
#include "lighthouse/lh_ootx.h"

/* The up direction (lh_tracker_level.h) handed on every few samples: a
 * rest's mean specific force, else (before the world) the orientation
 * filter's up. */
#define GRAVITY_EVERY 50

/* The sensor model's frame against the headset frame: the frame whose
 * front the sensors face. A real config's (Vive, Index) has its front
 * sensors' normals along +z, the headset's back: it is the headset frame
 * turned half a turn about y; a model whose normals lean to -z is in the
 * headset frame already. */
#define HMD_SAMPLE_GYRO_SATURATED_MASK \
    (HMD_SAMPLE_GYRO_SATURATED_X | HMD_SAMPLE_GYRO_SATURATED_Y | HMD_SAMPLE_GYRO_SATURATED_Z)

static quat model_from_head(const lh_sensor_model *m)
{
    double z = 0;
    for (int i = 0; i < m->count; i++)
        z += m->normal[i][2];
    return z > 0 ? (quat){0.0, 0.0, 1.0, 0.0} : quat_identity();
}

/* The tracker's world is levelled in the model frame; turning it as the
 * model is turned makes the start's forward the world's -z. */
static lh_pose to_head_frame(quat mh, const lh_pose *world_from_model)
{
    lh_pose w = {mh, {0, 0, 0}}, m = {mh, {0, 0, 0}};
    lh_pose a = lh_pose_compose(&w, world_from_model);
    return lh_pose_compose(&a, &m);
}

static lh_pose station_to_head_world(quat mh, const lh_pose *world_from_station)
{
    lh_pose w = {mh, {0, 0, 0}};
    return lh_pose_compose(&w, world_from_station);
}

struct api_light {
    lh_sensor_model model;  /* the decoders point here */
    lh1_decoder lh1;
    lh2_decoder lh2;            /* frames each channel's OOTX itself */
    uint32_t lh1_ootx_frames[2]; /* frames handed on, per LH1 station */
    quat model_from_head;
    lh_tracker tracker;
    api_queue poses;            /* lh_tracker_pose */
    lh_level_rest rest;
    uint64_t rest_t0;            /* ticks of the rest's first sample */
    uint32_t up_every;
    lh_pose world_change;        /* the last re-level, headset world after from before */
    /* the motion window (LH_UP_MOTION), in the 6-DoF filter's world */
    lh_level_fit mw_fit;
    uint64_t mw_ticks, mw_world_ticks; /* its newest sample; the filter's world's first */
    uint32_t mw_gen;
    uint32_t change_gen_t6, change_gen_ekf; /* the world generations it made (0: none) */
    uint64_t first_light_ticks;  /* 0: none yet */
    uint64_t clip_ticks;         /* the newest sample with a clipped axis; 0: none */
    int64_t tracker_cpu_ns;      /* CPU time inside lh_tracker_push */
};

/* The first light entry near the IMU's time (a capture's first report can
 * hold entries from long before it: PROTOCOL.md 5). Near: at most 0.1 s
 * before the newest IMU sample (a light report is never that late; on
 * index_lh2_cal one entry sits 0.998 s before the first sample) and less
 * than 1 s after it. */
static void note_light(api_device *dev, uint64_t ticks)
{
    struct api_light *l = dev->light;
    if (l->first_light_ticks || !dev->have_imu_ticks)
        return;
    uint64_t ref = dev->imu_ticks.value;
    if (ticks + 4800000u >= ref && ticks < ref + 48000000u)
        l->first_light_ticks = ticks;
}

int api_light_init(api_device *dev)
{
    api_light_free(dev);
    struct api_light *l = calloc(1, sizeof *l);
    if (!l || api_queue_init(&l->poses, sizeof(lh_tracker_pose), 256) != 0) {
        free(l);
        return -1;
    }
    l->model = dev->desc.lighthouse;
    l->model_from_head = model_from_head(&l->model);
    lh1_decoder_init(&l->lh1, &l->model);
    lh2_decoder_init(&l->lh2, l->model.count > 0 ? &l->model : NULL);
    lh_tracker_init(&l->tracker, NULL, &l->model);
    dev->light = l;
    return 0;
}

void api_light_free(api_device *dev)
{
    if (!dev->light)
        return;
    api_queue_free(&dev->light->poses);
    free(dev->light);
    dev->light = NULL;
}

/* A re-level of the tracker's world (lh_tracker_level.h) is a world
 * change for the filters downstream: they turn with it (the transform in
 * the headset's world: the model's conjugated by model_from_head), and
 * their world generation tells the API's users. */
static void level(api_device *dev)
{
    struct api_light *l = dev->light;
    lh_pose T;
    if (lh_tracker_level_update(&l->tracker, &T) != 1)
        return;
    lh_pose w = {l->model_from_head, {0, 0, 0}}, wi = lh_pose_inverse(&w), a = lh_pose_compose(&w, &T);
    l->world_change = lh_pose_compose(&a, &wi);
    l->mw_fit.n = 0; /* its poses were in the world before */
    l->change_gen_t6 = track6_rebase(&dev->track6, l->world_change.q, l->world_change.p) ? dev->track6.world_gen : 0;
    l->change_gen_ekf =
        track6_ekf_rebase(&dev->track6_ekf, l->world_change.q, l->world_change.p) ? dev->track6_ekf.world_gen : 0;
}

double api_light_start_y(const api_device *dev)
{
    return dev->light && dev->light->tracker.world ? dev->light->tracker.world_from_head0.p[1] : 0.0;
}

void api_light_world_change(const api_device *dev, hmd_pose_ext *e)
{
    const struct api_light *l = dev->light;
    e->world_change_generation = 0;
    if (!l)
        return;
    e->world_change_generation = dev->tracking_config.position == HMD_POSITION_HITS ? l->change_gen_ekf : l->change_gen_t6;
    const lh_pose *c = &l->world_change;
    double q[4] = {c->q.w, c->q.x, c->q.y, c->q.z};
    memcpy(e->world_change_orientation, q, sizeof q);
    memcpy(e->world_change_position_m, c->p, sizeof c->p);
}

/* The motion window (lh_level_fit): the specific force turned into the
 * 6-DoF filter's world (its orientation follows the light's) and the light's
 * positions, while the light tracks it in one world, unclipped, from
 * LH_LEVEL_MOTION_SETTLE_S after the world; after LH_LEVEL_MOTION_S (the
 * first, until a window has levelled the world: LH_LEVEL_FIRST_MOTION_S)
 * the fit's gravity is the world's up. */
#define MW_SETTLE_S 1.0 /* before the filter's velocity goes to the tracker */
#define MW_GAP_S 0.01
#define HMD_SAMPLE_ACC_SATURATED_MASK \
    (HMD_SAMPLE_ACC_SATURATED_X | HMD_SAMPLE_ACC_SATURATED_Y | HMD_SAMPLE_ACC_SATURATED_Z)

/* The 6-DoF filter's pose now (the one the position mode runs), in the
 * headset's world. */
static void filter_pose(const api_device *dev, track6_pose *p, quat *q)
{
    if (dev->tracking_config.position == HMD_POSITION_HITS) {
        track6_ekf_get(&dev->track6_ekf, 0, p, q);
    } else {
        track6_get(&dev->track6, 0, p);
        *q = dev->track6.q;
    }
}

/* The filter's velocity to the tracker (lh_tracker_set_velocity), turned
 * into its model-frame world, while the filter tracks the light: given
 * here, at the IMU sample, it is the filter's before the next light pose
 * corrects it. Not for TRACK6_CLIP_HOLD_S after a clipped sample: the
 * filter's IMU path is then wrong and its velocity follows the light's
 * poses, which it would move in turn (a loop that ran away on a fast turn
 * past the gyro's range). */
static void velocity_to_tracker(api_device *dev, const hmd_imu_sample *s, const track6_pose *p)
{
    struct api_light *l = dev->light;
    if (s->flags & (HMD_SAMPLE_GYRO_SATURATED_MASK | HMD_SAMPLE_ACC_SATURATED_MASK))
        l->clip_ticks = s->ticks;
    if (!p->have_world || !p->tracked || (double)(s->ticks - l->mw_world_ticks) / 48e6 < MW_SETTLE_S ||
        (l->clip_ticks && s->ticks - l->clip_ticks < (uint64_t)(TRACK6_CLIP_HOLD_S * 48e6)))
        return;
    double v[3];
    quat_rotate(quat_conj(l->model_from_head), p->velocity_m_s, v);
    lh_tracker_set_velocity(&l->tracker, s->ticks, v);
}

static void motion_window(api_device *dev, const hmd_imu_sample *s, const track6_pose *pp, quat q)
{
    struct api_light *l = dev->light;
    track6_pose p = *pp;
    if (!p.have_world) {
        l->mw_world_ticks = 0;
        return;
    }
    if (!l->mw_world_ticks)
        l->mw_world_ticks = s->ticks;
    double dt = (double)(int64_t)(s->ticks - l->mw_ticks) / 48e6;
    l->mw_ticks = s->ticks;
    if (!p.tracked || p.world_gen != l->mw_gen || !(dt > 0 && dt < MW_GAP_S) ||
        (s->flags & HMD_SAMPLE_ACC_SATURATED_MASK) ||
        (double)(s->ticks - l->mw_world_ticks) / 48e6 < LH_LEVEL_MOTION_SETTLE_S) {
        l->mw_fit.n = 0;
        l->mw_gen = p.world_gen;
        return;
    }
    double f[3];
    quat_rotate(q, s->acc_m_s2, f);
    lh_level_fit_imu(&l->mw_fit, s->ticks, f);
    double len = l->tracker.level.source == LH_UP_MOTION ? LH_LEVEL_MOTION_S : LH_LEVEL_FIRST_MOTION_S;
    if (lh_level_fit_seconds(&l->mw_fit) < len)
        return;
    double up[3], up_model[3], window_s = lh_level_fit_seconds(&l->mw_fit);
    int ok = lh_level_fit_up(&l->mw_fit, up);
    l->mw_fit.n = 0; /* the next window starts with the next sample */
    if (!ok)
        return;
    quat_rotate_unit(quat_conj(l->model_from_head), up, up_model);
    lh_tracker_level_world_up(&l->tracker, up_model, window_s);
    level(dev);
}

void api_light_on_sample(api_device *dev, const hmd_imu_sample *s)
{
    struct api_light *l = dev->light;
    if (!l)
        return;
    double rate[3], head[3], light[3];
    memcpy(head, s->gyro_rad_s, sizeof head);
    if ((s->flags & HMD_SAMPLE_GYRO_SATURATED_MASK) && lh_tracker_light_rate(&l->tracker, s->ticks, light)) {
        /* a clipped axis reads its full scale: past it, the light's rate
         * (differenced, a window late, but not capped) */
        quat_rotate_unit(quat_conj(l->model_from_head), light, rate);
        for (int k = 0; k < 3; k++)
            if ((s->flags & ((uint32_t)HMD_SAMPLE_GYRO_SATURATED_X << k)) && fabs(rate[k]) > fabs(head[k]) &&
                rate[k] * head[k] > 0)
                head[k] = rate[k];
    }
    quat_rotate_unit(l->model_from_head, head, rate);
    lh_tracker_set_rate(&l->tracker, s->ticks, rate);
    double mean[3], up[3];
    if (l->tracker.world) {
        track6_pose p;
        quat q;
        filter_pose(dev, &p, &q);
        motion_window(dev, s, &p, q);
        velocity_to_tracker(dev, s, &p);
    }
    uint32_t rn = lh_level_rest_push(&l->rest, s->gyro_rad_s, s->acc_m_s2, mean);
    if (rn == 1)
        l->rest_t0 = s->ticks;
    if (++l->up_every % GRAVITY_EVERY)
        return;
    if (rn && (double)(s->ticks - l->rest_t0) / 48e6 >= LH_LEVEL_REST_MIN_S) {
        quat_rotate_unit(l->model_from_head, mean, up);
        lh_tracker_level_up(&l->tracker, s->ticks, up, LH_UP_REST);
        level(dev);
    } else if (!l->tracker.world) {
        const fusion_state *st = fusion_get_state(&dev->fusion);
        if (!(st->flags & FUSION_FLAG_VALID))
            return;
        double y[3] = {0, 9.80665, 0}, h[3];
        quat_rotate_unit(quat_conj(st->q), y, h);
        quat_rotate_unit(l->model_from_head, h, up);
        lh_tracker_level_up(&l->tracker, s->ticks, up, LH_UP_TILT);
    }
}

static int64_t thread_cpu_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* Each hit of a placed station to the hit-by-hit filter, in the frames its
 * poses are given in (the headset's, the world turned by model_from_head). */
static void hits_to_tracking(api_device *dev, const lh_hit *hits, int n)
{
    struct api_light *l = dev->light;
    for (int i = 0; i < n; i++) {
        const lh_hit *h = &hits[i];
        if (h->station >= LH_MAX_STATIONS || h->sensor >= l->model.count || h->axis > 1)
            continue;
        const lh_tracker_station *st = &l->tracker.station[h->station];
        if (!st->calibrated)
            continue;
        lh_pose ws = station_to_head_world(l->model_from_head, &st->world_from_station);
        double s_head[3];
        quat_rotate_unit(quat_conj(l->model_from_head), l->model.pos_m[h->sensor], s_head);
        api_tracking_on_hit(dev, h, &lh_tracker_station_cal(st)[h->axis], &ws, s_head);
    }
}

static void push_hits(api_device *dev, const lh_hit *hits, int n)
{
    struct api_light *l = dev->light;
    lh_tracker_pose p[2];
    int64_t t0 = thread_cpu_ns();
    int np = lh_tracker_push(&l->tracker, hits, n, p, 2);
    l->tracker_cpu_ns += thread_cpu_ns() - t0;
    if (l->tracker.world && !l->tracker.level.made)
        level(dev);
    for (int i = 0; i < np; i++) {
        p[i].world_from_head = to_head_frame(l->model_from_head, &p[i].world_from_head);
        (void)api_queue_push(&l->poses, &p[i]); /* out of memory: the pose is lost, tracking goes on */
        api_tracking_on_light(dev, p[i].ticks, p[i].world_from_head.p, p[i].world_from_head.q);
        if (l->mw_fit.n)
            lh_level_fit_light(&l->mw_fit, p[i].ticks, p[i].world_from_head.p);
    }
    if (dev->tracking_config.position == HMD_POSITION_HITS)
        hits_to_tracking(dev, hits, n);
}

void api_light_on_pulse(api_device *dev, uint8_t sensor_id, uint16_t length_ticks, uint64_t start_ticks)
{
    struct api_light *l = dev->light;
    if (!l)
        return;
    note_light(dev, start_ticks);
    lh_hit hits[LH1_HITS_PER_PUSH];
    size_t n = lh1_decoder_push(&l->lh1, sensor_id, length_ticks, start_ticks, hits, LH1_HITS_PER_PUSH);
    for (int s = 0; s < 2; s++) {
        uint32_t frames = (uint32_t)l->lh1.ootx[s].counts.frames;
        if (frames != l->lh1_ootx_frames[s] && l->lh1.station[s].have_ootx) {
            l->lh1_ootx_frames[s] = frames;
            lh_tracker_set_station_info(&l->tracker, s, &l->lh1.station[s]);
            level(dev);
        }
    }
    if (n)
        push_hits(dev, hits, (int)n);
}

void api_light_on_lh2(api_device *dev, const lh2_event *ev)
{
    struct api_light *l = dev->light;
    if (!l)
        return;
    note_light(dev, ev->ticks);
    lh_hit hit;
    int got = lh2_decoder_push(&l->lh2, ev, &hit, NULL);
    for (int c = 0; l->lh2.ootx_new && c < LH2_CHANNELS; c++)
        if (l->lh2.ootx_new & (1u << c)) {
            lh_tracker_set_station_info(&l->tracker, c, &l->lh2.station[c]);
            level(dev);
        }
    l->lh2.ootx_new = 0;
    if (got == 1)
        push_hits(dev, &hit, 1);
}

static hmd_result locked_read_poses(api_device *dev, uint32_t cap, uint32_t *count_out, lh_tracker_pose *out)
{
    if (!count_out || (cap && !out))
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "api_light_read_poses: NULL argument");
    *count_out = dev->light ? (uint32_t)api_queue_pop(&dev->light->poses, out, cap) : 0;
    return HMD_SUCCESS;
}

hmd_result api_light_read_poses(hmd_device *handle, uint32_t cap, uint32_t *count_out, lh_tracker_pose *out)
{
    API_DEVICE_LOCKED(handle, locked_read_poses(dev, cap, count_out, out));
}

static double up_against_ootx(const lh_tracker *t)
{
    double up[3];
    if (!t->world || !lh_tracker_level_ootx_up(t, up))
        return NAN;
    return acos(fmin(1.0, fmax(-1.0, up[1])));
}

static hmd_result locked_get_info(api_device *dev, api_light_info *out)
{
    if (!out)
        return api_fail(dev->ctx, HMD_ERROR_INVALID_ARGUMENT, "api_light_get_info: out is NULL");
    memset(out, 0, sizeof *out);
    out->up_ootx_angle_rad = NAN;
    const struct api_light *l = dev->light;
    if (!l)
        return HMD_SUCCESS;
    memcpy(out->station, l->tracker.station, sizeof out->station);
    for (int s = 0; s < LH_MAX_STATIONS; s++)
        out->station[s].world_from_station =
            station_to_head_world(l->model_from_head, &out->station[s].world_from_station);
    out->tracker = l->tracker.stats;
    out->lh1 = l->lh1.counts;
    out->lh2 = l->lh2.stats;
    out->gen = l->tracker.gen;
    out->first_light_ticks = l->first_light_ticks;
    out->tracker_cpu_s = (double)l->tracker_cpu_ns * 1e-9;
    out->up_ootx_angle_rad = up_against_ootx(&l->tracker);
    out->level = l->tracker.level;
    out->bundle = l->tracker.bundle.stats;
    out->bundle.windows = l->tracker.bundle.ring.n;
    return HMD_SUCCESS;
}

hmd_result api_light_get_info(hmd_device *handle, api_light_info *out)
{
    API_DEVICE_LOCKED(handle, locked_get_info(dev, out));
}
