#include "synth_motion.h"

#include <math.h>
#include <string.h>

#include "synth_rng.h"

static const double k_pi = 3.14159265358979323846;
static const double k_deg = 3.14159265358979323846 / 180.0;

static const char *const k_names[SYNTH_PROFILE_COUNT] = {"still", "look-around", "fast-turn",
                                                         "shake", "walk"};

const char *synth_profile_name(synth_profile p)
{
    return (unsigned)p < SYNTH_PROFILE_COUNT ? k_names[p] : "unknown";
}

int synth_profile_from_name(const char *name)
{
    for (int i = 0; i < SYNTH_PROFILE_COUNT; i++)
        if (strcmp(name, k_names[i]) == 0) return i;
    return -1;
}

static synth_wave wave(double amp_deg, double freq_hz, synth_rng *r)
{
    synth_wave w = {amp_deg * k_deg, freq_hz, 2.0 * k_pi * synth_rng_uniform(r)};
    return w;
}

void synth_motion_init(synth_motion *m, synth_profile p, uint64_t phase_seed)
{
    memset(m, 0, sizeof *m);
    m->profile = p;
    synth_rng r;
    synth_rng_seed(&r, phase_seed, 0x6d6f74696f6eull /* "motion" */);
    /* IMU 10 cm above and 9 cm in front of the neck pivot (front is -z). */
    m->lever_m[0] = 0.0;
    m->lever_m[1] = 0.10;
    m->lever_m[2] = -0.09;
    switch (p) {
    case SYNTH_PROFILE_STILL:
        break;
    case SYNTH_PROFILE_LOOK_AROUND:
        /* Peak rates: 50°·2π·0.15 + 4°·2π·0.41 ≈ 57 °/s yaw, 20°·2π·0.23 ≈ 29 °/s
         * pitch. */
        m->yaw[0] = wave(50, 0.15, &r);
        m->yaw[1] = wave(4, 0.41, &r);
        m->pitch[0] = wave(20, 0.23, &r);
        m->roll[0] = wave(5, 0.11, &r);
        break;
    case SYNTH_PROFILE_FAST_TURN:
        /* A 0.4 s turn peaking at 600 °/s sweeps 120° and spends ~0.1 s above
         * the 500 °/s full scale; turns alternate so the head comes back. */
        m->turn_peak_rad_s = 600 * k_deg;
        m->turn_len_s = 0.4;
        m->turn_every_s = 2.0;
        m->turn_first_s = 0.5;
        m->pitch[0] = wave(10, 0.3, &r);
        m->roll[0] = wave(3, 0.2, &r);
        break;
    case SYNTH_PROFILE_SHAKE:
        m->yaw[0] = wave(5, 4.0, &r);
        m->pitch[0] = wave(3, 3.0, &r);
        m->roll[0] = wave(2, 5.0, &r);
        break;
    case SYNTH_PROFILE_WALK:
        /* Pivot speed at most 0.5·2π·0.09 + 0.3·2π·0.06 ≈ 0.40 m/s, a 2 cm
         * step bob at 1.8 Hz; the head turns 25° at 0.1 Hz and looks up and
         * down 10°. Waves take degrees; the walk's amplitudes are metres. */
        m->walk[0][0] = wave(0.5 / k_deg, 0.09, &r);
        m->walk[2][0] = wave(0.3 / k_deg, 0.06, &r);
        m->walk[1][0] = wave(0.02 / k_deg, 1.8, &r);
        m->yaw[0] = wave(25, 0.1, &r);
        m->pitch[0] = wave(10, 0.17, &r);
        break;
    default:
        break;
    }
}

/* Angle, rate and second derivative of a sum of waves. */
static void waves(const synth_wave *w, int n, double t, double d[3])
{
    d[0] = d[1] = d[2] = 0;
    for (int i = 0; i < n; i++) {
        double om = 2.0 * k_pi * w[i].freq_hz, x = om * t + w[i].phase_rad;
        double s = sin(x), c = cos(x);
        d[0] += w[i].amp_rad * s;
        d[1] += w[i].amp_rad * om * c;
        d[2] -= w[i].amp_rad * om * om * s;
    }
}

/* Yaw from the turn pulses: rate = ±peak·sin²(π·u/T) during a turn. The
 * integral of sin² over one turn is T/2, so each turn sweeps peak·T/2. */
static void turns(const synth_motion *m, double t, double d[3])
{
    d[0] = d[1] = d[2] = 0;
    if (m->turn_peak_rad_s == 0 || t < m->turn_first_s) return;
    double T = m->turn_len_s, P = m->turn_every_s, A = m->turn_peak_rad_s;
    double rel = t - m->turn_first_s;
    long k = (long)floor(rel / P);
    double u = rel - (double)k * P;
    /* Turns 0, 2, 4… go left, 1, 3, 5… go right: after an even count of
     * whole turns the yaw is back at 0, after an odd count at A·T/2. */
    double base = (k % 2 == 1) ? A * T / 2 : 0.0;
    double sign = (k % 2 == 0) ? 1.0 : -1.0;
    if (u >= T) {
        d[0] = base + sign * A * T / 2;
        return;
    }
    double w = k_pi / T, s = sin(w * u), c = cos(w * u);
    d[0] = base + sign * A * (u / 2 - sin(2 * w * u) / (4 * w));
    d[1] = sign * A * s * s;
    d[2] = sign * A * 2 * s * c * w;
}

typedef struct angles {
    double yaw[3], pitch[3], roll[3]; /* value, rate, acceleration */
} angles;

static void eval_angles(const synth_motion *m, double t, angles *a)
{
    double tt[3];
    waves(m->yaw, 2, t, a->yaw);
    turns(m, t, tt);
    for (int i = 0; i < 3; i++) a->yaw[i] += tt[i];
    waves(m->pitch, 2, t, a->pitch);
    waves(m->roll, 2, t, a->roll);
}

/* Body rate of R = Ry(ψ)Rx(θ)Rz(φ): ω = Rzᵀ(Rxᵀ(0,ψ̇,0) + (θ̇,0,0)) + (0,0,φ̇),
 * and its time derivative by the product rule. */
static void body_rate(const angles *a, double w[3], double dw[3])
{
    double st = sin(a->pitch[0]), ct = cos(a->pitch[0]);
    double sp = sin(a->roll[0]), cp = cos(a->roll[0]);
    double yd = a->yaw[1], td = a->pitch[1], pd = a->roll[1];
    double ydd = a->yaw[2], tdd = a->pitch[2], pdd = a->roll[2];
    double u0 = td, u1 = ct * yd, u2 = -st * yd;
    double du0 = tdd, du1 = -st * td * yd + ct * ydd, du2 = -ct * td * yd - st * ydd;
    w[0] = cp * u0 + sp * u1;
    w[1] = -sp * u0 + cp * u1;
    w[2] = u2 + pd;
    dw[0] = -sp * pd * u0 + cp * du0 + cp * pd * u1 + sp * du1;
    dw[1] = -cp * pd * u0 - sp * du0 - sp * pd * u1 + cp * du1;
    dw[2] = du2 + pdd;
}

static void quat_mul(const double a[4], const double b[4], double o[4])
{
    o[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    o[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    o[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    o[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

static void cross(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

void synth_quat_to_rot(const double q[4], double R[3][3])
{
    R[0][0] = 1 - 2 * (q[2] * q[2] + q[3] * q[3]);
    R[0][1] = 2 * (q[1] * q[2] - q[0] * q[3]);
    R[0][2] = 2 * (q[1] * q[3] + q[0] * q[2]);
    R[1][0] = 2 * (q[1] * q[2] + q[0] * q[3]);
    R[1][1] = 1 - 2 * (q[1] * q[1] + q[3] * q[3]);
    R[1][2] = 2 * (q[2] * q[3] - q[0] * q[1]);
    R[2][0] = 2 * (q[1] * q[3] - q[0] * q[2]);
    R[2][1] = 2 * (q[2] * q[3] + q[0] * q[1]);
    R[2][2] = 1 - 2 * (q[1] * q[1] + q[2] * q[2]);
}

void synth_motion_omega(const synth_motion *m, double t, double omega[3])
{
    angles a;
    double dw[3];
    eval_angles(m, t, &a);
    body_rate(&a, omega, dw);
}

void synth_motion_eval(const synth_motion *m, double t, synth_truth *out)
{
    angles a;
    double dw[3];
    eval_angles(m, t, &a);
    body_rate(&a, out->omega, dw);

    double hy = a.yaw[0] / 2, hp = a.pitch[0] / 2, hr = a.roll[0] / 2;
    double qy[4] = {cos(hy), 0, sin(hy), 0};
    double qx[4] = {cos(hp), sin(hp), 0, 0};
    double qz[4] = {cos(hr), 0, 0, sin(hr)};
    double tmp[4];
    quat_mul(qy, qx, tmp);
    quat_mul(tmp, qz, out->q);

    /* Up (world +y) seen in the headset frame: the second row of R, i.e.
     * Rᵀ·(0,1,0). A still headset feels +g along it. */
    const double *q = out->q;
    double up[3] = {2 * (q[1] * q[2] + q[0] * q[3]), 1 - 2 * (q[1] * q[1] + q[3] * q[3]),
                    2 * (q[2] * q[3] - q[0] * q[1])};
    /* Lever-arm acceleration in the headset frame: ω̇×r + ω×(ω×r). */
    double c1[3], c2[3], wr[3];
    cross(dw, m->lever_m, c1);
    cross(out->omega, m->lever_m, wr);
    cross(out->omega, wr, c2);
    for (int i = 0; i < 3; i++) out->force[i] = c1[i] + c2[i] + SYNTH_GRAVITY * up[i];

    /* Position: pivot (+ walk) + R·lever; the walk's acceleration, seen in
     * the headset frame (Rᵀ·a), adds to the force. */
    double R[3][3];
    synth_quat_to_rot(q, R);
    double walk[3][3];
    for (int i = 0; i < 3; i++)
        waves(m->walk[i], 2, t, walk[i]);
    for (int i = 0; i < 3; i++) {
        out->pos[i] = walk[i][0] + (i == 1 ? SYNTH_PIVOT_Y : 0.0);
        for (int k = 0; k < 3; k++)
            out->pos[i] += R[i][k] * m->lever_m[k];
    }
    if (m->profile == SYNTH_PROFILE_WALK)
        for (int i = 0; i < 3; i++)
            for (int k = 0; k < 3; k++)
                out->force[i] += R[k][i] * walk[k][2];
}
