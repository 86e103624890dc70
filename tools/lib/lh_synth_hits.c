/* lh_synth_hits: synthetic hits with known truth (contract in lh_synth_hits.h). */
#include "lh_synth_hits.h"

#include "lighthouse/lh_linalg.h"
#include "synth_light.h"

#include <math.h>
#include <string.h>

static const char *const names[LHS_COUNT] = {"still",         "slow-walk", "fast-turn", "one-hidden",
                                             "half-occluded", "reflections", "neck-turn"};

const char *lhs_scene_name(lhs_scene s) { return (unsigned)s < LHS_COUNT ? names[s] : "?"; }

static lh_pose looking_at(const double from[3], const double at[3])
{
    /* A station frame at `from` whose -z points at `at`, x level. */
    double f[3] = {at[0] - from[0], at[1] - from[1], at[2] - from[2]};
    double fl = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    double z[3] = {-f[0] / fl, -f[1] / fl, -f[2] / fl};
    double up[3] = {0, 1, 0}, x[3], y[3];
    x[0] = up[1] * z[2] - up[2] * z[1];
    x[1] = up[2] * z[0] - up[0] * z[2];
    x[2] = up[0] * z[1] - up[1] * z[0];
    double xl = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int i = 0; i < 3; i++)
        x[i] /= xl;
    y[0] = z[1] * x[2] - z[2] * x[1];
    y[1] = z[2] * x[0] - z[0] * x[2];
    y[2] = z[0] * x[1] - z[1] * x[0];
    double r[9] = {x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]}; /* columns x, y, z */
    return (lh_pose){lh_quat_from_matrix(r), {from[0], from[1], from[2]}};
}

static double urange(synth_rng *r, double lo, double hi) { return lo + (hi - lo) * synth_rng_uniform(r); }

void lhs_world_init(lhs_world *w, int gen, uint64_t seed, int calibrated)
{
    memset(w, 0, sizeof *w);
    w->gen = gen;
    w->sigma_rad = gen == LH_GEN1 ? 1.5e-5 : 2e-5;
    w->min_cos = 0.25;
    /* 32 sensors on the front half of an ellipsoid (the Vive's faceplate
     * wraps round to its sides and top): 8 azimuths x 4 elevations. */
    lh_sensor_model *m = &w->model;
    m->count = LH_MAX_SENSORS;
    for (int i = 0; i < LH_MAX_SENSORS; i++) {
        double az = (-105.0 + 30.0 * (i % 8)) * M_PI / 180.0, el = (-25.0 + 22.0 * (i / 8)) * M_PI / 180.0;
        double d[3] = {sin(az) * cos(el), sin(el), -cos(az) * cos(el)};
        double ax[3] = {0.09, 0.06, 0.07};
        for (int k = 0; k < 3; k++) {
            m->pos_m[i][k] = ax[k] * d[k] + (k == 2 ? -0.02 : 0.0);
            m->normal[i][k] = d[k] / (ax[k] * ax[k]); /* ellipsoid normal */
        }
        double nl = sqrt(m->normal[i][0] * m->normal[i][0] + m->normal[i][1] * m->normal[i][1] +
                         m->normal[i][2] * m->normal[i][2]);
        for (int k = 0; k < 3; k++)
            m->normal[i][k] /= nl;
        m->channel_map[i] = (int8_t)i;
    }
    double head[3] = {0, 0, 0};
    double a[3] = {-2.0, 1.0, -2.2}, b[3] = {2.3, 0.9, -1.6};
    w->world_from_station[0] = looking_at(a, head);
    w->world_from_station[1] = looking_at(b, head);
    if (!calibrated)
        return;
    synth_rng r;
    synth_rng_seed(&r, seed, 77);
    for (int s = 0; s < 2; s++)
        for (int ax = 0; ax < 2; ax++) {
            lh_axis_cal *c = &w->cal[s][ax];
            c->phase = (float)urange(&r, -0.05, 0.05);
            c->tilt = (float)urange(&r, -0.04, 0.04);
            c->curve = (float)urange(&r, -0.005, 0.005);
            c->gib_phase = (float)urange(&r, -M_PI, M_PI);
            c->gib_mag = (float)urange(&r, -0.005, 0.005);
            if (gen == LH_GEN2) {
                c->ogee_phase = (float)urange(&r, -M_PI, M_PI);
                c->ogee_mag = (float)urange(&r, -0.3, 0.3);
            }
        }
}

void lhs_head_pose(lhs_scene s, double t, lh_pose *out)
{
    double yaw = 0.0, pitch = 0.0, p[3] = {0, 0, 0};
    t = t > LHS_STILL_START_S ? t - LHS_STILL_START_S : 0.0;
    switch (s) {
    case LHS_STILL:
    case LHS_ONE_HIDDEN:
        yaw = 0.3, pitch = -0.1;
        break;
    case LHS_SLOW_WALK:
    case LHS_HALF_OCCLUDED:
    case LHS_REFLECTIONS: {
        double w = 0.6; /* rad/s round a 0.5 m circle: 0.3 m/s */
        p[0] = 0.5 * sin(w * t);
        p[2] = 0.5 * (1.0 - cos(w * t));
        p[1] = 0.03 * sin(2.1 * t);
        yaw = 0.6 * sin(0.5 * t);
        pitch = 0.2 * sin(0.7 * t);
        break;
    }
    case LHS_FAST_TURN:
        /* yaw = A sin(wt): peak rate A w = 300 deg/s, +-60 deg */
        yaw = (60.0 * M_PI / 180.0) * sin(5.0 * t);
        pitch = -0.1;
        break;
    case LHS_NECK_TURN: {
        /* as a head turns: about a neck 0.1 m behind and 0.1 m below the
         * origin, peak rate 600 deg/s (+-60 deg at 10 rad/s), so the
         * origin runs at up to 1 m/s on a circle */
        yaw = (60.0 * M_PI / 180.0) * sin(10.0 * t);
        pitch = -0.1;
        double arm[3] = {0, 0.1, -0.1}, r[3];
        quat_rotate(quat_exp((double[3]){0, yaw, 0}), arm, r);
        for (int k = 0; k < 3; k++)
            p[k] = r[k] - arm[k];
        break;
    }
    default:
        break;
    }
    double ry[3] = {0, yaw, 0}, rx[3] = {pitch, 0, 0};
    out->q = quat_normalize(quat_mul(quat_exp(ry), quat_exp(rx)));
    memcpy(out->p, p, sizeof p);
}

/* The angle a sensor sees in slot k, and its ticks: the pose at the hit's
 * own time (two passes: the time follows from the angle). */
static double slot_angle(const lhs_world *w, lhs_scene s, int64_t k, int st, int ax, int i, lh_pose *head,
                         uint64_t *ticks)
{
    double a = 0.0;
    for (int pass = 0; pass < 2; pass++) {
        *ticks = (uint64_t)(k * LHS_SLOT_TICKS + LHS_SLOT_TICKS / 2) + (uint64_t)llround(a / M_PI * 400000.0);
        lhs_head_pose(s, (double)*ticks / 48e6, head);
        a = lh_project_sensor(w->gen, ax, &w->cal[st][ax], &w->world_from_station[st], head, w->model.pos_m[i],
                              NULL);
    }
    return a;
}

int lhs_slot_hits(const lhs_world *w, lhs_scene s, synth_rng *rng, int64_t k, lh_hit *out, int cap)
{
    int st = (int)(k % 2), n = 0;
    if (s == LHS_ONE_HIDDEN && st == 1)
        return 0;
    int ax0 = w->gen == LH_GEN1 ? (int)((k / 2) % 2) : 0, ax1 = w->gen == LH_GEN1 ? ax0 : 1;
    for (int ax = ax0; ax <= ax1; ax++)
        for (int i = 0; i < w->model.count; i++) {
            if (s == LHS_HALF_OCCLUDED && (i & 1))
                continue;
            lh_pose head;
            uint64_t ticks;
            double a = slot_angle(w, s, k, st, ax, i, &head, &ticks);
            if (!lh_visible(&w->world_from_station[st], &head, w->model.pos_m[i], w->model.normal[i], w->min_cos))
                continue;
            a += w->sigma_rad * synth_rng_gauss(rng);
            if (!(fabs(a) < 1.0) || n >= cap) /* outside the sweep's field */
                continue;
            lh_hit h = {0};
            h.ticks = ticks;
            h.angle_rad = a;
            h.gen = (uint8_t)w->gen;
            h.station = (uint8_t)st;
            h.axis = (uint8_t)ax;
            h.sensor = (uint8_t)i;
            out[n++] = h;
            if (s == LHS_REFLECTIONS && synth_rng_uniform(rng) < 0.05 && n < cap) {
                /* a reflection off a wall: the same sweep, seen later */
                h.angle_rad = a + urange(rng, 0.02, 0.3);
                h.sensor = (uint8_t)synth_rng_range(rng, 0, w->model.count - 1);
                out[n++] = h;
            }
        }
    /* in time order, as a decoder emits them */
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && out[j].ticks < out[j - 1].ticks; j--) {
            lh_hit tmp = out[j];
            out[j] = out[j - 1];
            out[j - 1] = tmp;
        }
    return n;
}

void lhs_world_scene(const lhs_world *w, lh_scene *sc)
{
    memset(sc, 0, sizeof *sc);
    sc->gen = w->gen;
    sc->model = &w->model;
    for (int s = 0; s < 2; s++) {
        sc->st[s].known = 1;
        sc->st[s].world_from_station = w->world_from_station[s];
        memcpy(sc->st[s].cal, w->cal[s], sizeof sc->st[s].cal);
    }
}

int lhs_window(const lhs_world *w, lhs_scene s, synth_rng *rng, int64_t k0, lh_bundle_window *out)
{
    lh_hit h[4 * 2 * LH_MAX_SENSORS];
    int n = 0;
    for (int k = 0; k < 4; k++)
        n += lhs_slot_hits(w, s, rng, k0 + k, h + n, (int)(sizeof h / sizeof h[0]) - n);
    memset(out, 0, sizeof *out);
    if (!n)
        return 0;
    out->ticks = h[n - 1].ticks;
    lh_pose ref;
    lhs_head_pose(s, (double)out->ticks / 48e6, &ref);
    lh_pose inv = lh_pose_inverse(&ref);
    for (int i = 0; i < n && out->n < LH_BUNDLE_HITS; i++) {
        lh_pose at, rel;
        lhs_head_pose(s, (double)h[i].ticks / 48e6, &at);
        rel = lh_pose_compose(&inv, &at);
        lh_bundle_obs *o = &out->obs[out->n++];
        lh_pose_apply(&rel, w->model.pos_m[h[i].sensor], o->x_head);
        o->angle_rad = h[i].angle_rad;
        o->station = h[i].station;
        o->axis = h[i].axis;
    }
    out->head = ref;
    return out->n;
}

void lhs_fit_windows(lhs_world *w, lhs_scene s, int station, uint64_t seed, double dt_s, lh_bundle_window *out,
                     int nw)
{
    lhs_world_init(w, LH_GEN1, seed, 1);
    memcpy(w->cal[station], synth_light_station_cal(0), sizeof w->cal[station]);
    w->sigma_rad = 5e-6; /* hmd-synth's hit noise (0.6 ticks) */
    synth_rng r;
    synth_rng_seed(&r, seed, 3);
    lh_pose station_from_world = lh_pose_inverse(&w->world_from_station[station]);
    for (int i = 0; i < nw; i++) {
        int64_t k0 = (int64_t)((LHS_STILL_START_S + dt_s * i) / LHS_SLOT_S) & ~(int64_t)3;
        lhs_window(w, s, &r, k0, &out[i]);
        out[i].head = lh_pose_compose(&station_from_world, &out[i].head);
    }
}

double lhs_path_error_mm(lhs_scene s, const lh_bundle_window *win, int nw)
{
    lh_pose a0, ai;
    lhs_head_pose(s, (double)win[0].ticks / 48e6, &a0);
    lh_pose a0inv = lh_pose_inverse(&a0), f0inv = lh_pose_inverse(&win[0].head);
    double worst = 0;
    for (int i = 1; i < nw; i++) {
        lhs_head_pose(s, (double)win[i].ticks / 48e6, &ai);
        lh_pose rt = lh_pose_compose(&a0inv, &ai), rf = lh_pose_compose(&f0inv, &win[i].head);
        double d = 0;
        for (int k = 0; k < 3; k++)
            d += (rt.p[k] - rf.p[k]) * (rt.p[k] - rf.p[k]);
        worst = fmax(worst, 1000 * sqrt(d));
    }
    return worst;
}
