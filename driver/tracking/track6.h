/*
 * track6: the 6-DoF pose, from the orientation fusion (fusion.h), the IMU's
 * linear acceleration and the poses solved from the lighthouses' light
 * (lh_tracker.h).
 *
 * Contract
 *   track6_init(), then track6_imu() after every fusion_update() with the
 *   fused orientation and the sample's specific force, and track6_light()
 *   with each pose from light (ticks of its newest hit, headset -> light
 *   world), in arrival order. track6_get() gives the pose h seconds after
 *   the newest IMU sample; it changes nothing. Every output is finite; bad
 *   input (non-finite, ticks going back) is counted and ignored.
 *
 * Method (the simplest that could serve):
 *   - Orientation: its own, in the light's world: the fusion's
 *     bias-corrected rate integrated, pulled toward each light pose's
 *     orientation (the error against its own orientation at the pose's
 *     ticks, from a ring of the last TRACK6_RING samples) with a time constant of
 *     offset_tau_s. Not the fusion's tilt: that one levels on the
 *     accelerometer averaged over ~1 s, and a walk's slow acceleration
 *     (0.3 m/s^2 at 0.1 Hz) tilts it by up to a degree, which as g sin(tilt)
 *     in the linear acceleration is 0.17 m/s^2: 0.45 m after 3 s without
 *     light (measured on the scene walk with the fusion's orientation). The
 *     first light pose sets it (the fusion's turned onto the light world);
 *     the predictor's rotation goes on top (off_q below).
 *     Gravity: the light world is levelled by the tracker
 *     (lh_tracker_level.h), and until a good source re-levels it (the
 *     stations' OOTX, a rest, tracked motion) it may be tilted by the
 *     orientation filter's error at the start, so its gravity is the mean
 *     specific force seen in it: the fusion's up turned into it at the
 *     first pose; what is left (the fusion's tilt error then) goes to the
 *     bias state. A re-level turns this filter with the world
 *     (track6_rebase). The output stays in the light's world, tilted as it
 *     is: levelling it here from the fusion's up at the first pose put that
 *     instant's tilt error (~1 deg mid-walk: 27 mm at 1.6 m from the
 *     origin) into every pose.
 *   - Position: per world axis a Kalman filter on (position, velocity,
 *     accelerometer bias), driven by the linear acceleration R(q) f - g_w
 *     (f the specific force, q the orientation above, g_w the gravity
 *     above); the axes are independent because the noise is modelled per
 *     world axis (one 3x3 covariance each: ~3x cheaper than a 9-state
 *     filter; the cross terms are what a tilt error couples, and the light
 *     holds the tilt). The process noise (acc_noise) is the white
 *     acceleration the IMU path leaves unexplained: lower smooths the
 *     light more and lets the IMU carry longer, at the price of trusting
 *     the orientation's tilt more (hmd-bench tracking6 charts it). The bias state is in the world frame: it absorbs a
 *     small tilt error and a scale error on gravity too, which a body-frame
 *     bias would not. A light pose is a position measurement at its ticks:
 *     H = [1, -lag, 0], lag the time from it to the newest IMU sample.
 *     Its noise is light_sigma_m plus light_smear_s times the speed, per
 *     axis (not while quiet, below): a solve spans a sweep's hits, and at
 *     speed the two stations' solves disagree by the motion between their
 *     sweeps (tens of mm in an Index yank); with the still noise alone such
 *     poses fail the gate and the IMU alone is left to carry the yank.
 *     The still noise itself is the larger of light_sigma_m and the poses'
 *     own scatter: half the squared difference of consecutive poses less
 *     the filter's motion between them, per axis, over 0.3 s, each term
 *     capped at 3 sigma of the noise so far (a lone reflection barely
 *     moves it), not after a clip. Two stations whose solves disagree
 *     while the head moves (an Index's by tens of mm) otherwise fail the
 *     gate in turn, and the re-anchor below, its velocity freed, reads
 *     the next pose's disagreement over a few ms as a velocity.
 *     A clipped accelerometer (HMD_SAMPLE_ACC_SATURATED_*: a yank past
 *     4 g) leaves the IMU path wrong by what was clipped: for 0.1 s after
 *     one, clip_noise joins acc_noise (the light then leads, with the
 *     velocity left free) and corrections are shown at once, not blended.
 *     A clipped gyro alone does not: the orientation filter fills its
 *     clips (fusion_clip.h), so the acceleration stays good, and the
 *     freed velocity would only stop the prediction in a fast turn (the
 *     shrink below), where the head moves fastest.
 *     Quiet: while the IMU is quiet (no rate over 0.03 rad/s, the specific
 *     force within 0.15 m/s^2 of its 50 ms mean and the linear
 *     acceleration below that, for 0.1 s) the IMU's acceleration is not
 *     integrated and the bias is left out of the model: the axis is
 *     constant-velocity with quiet_noise, so the position averages the
 *     light over seconds. Integrated, a still headset's acceleration is
 *     mostly gravity through the tilt noise the light's orientation pulls
 *     in (0.1 deg: 0.017 m/s^2), which the light then had to correct at a
 *     few Hz. A glide at constant velocity stays tracked (constant
 *     velocity is the model); any rate or acceleration ends quiet at once.
 *     Innovations beyond gate_sigma (5 sigma) are rejected and counted
 *     (a reflection's or a bad solve's pose); 12 of the last 32 rejected
 *     re-anchor the filter on the light (a station bumped or re-solved: a
 *     world that moved; not "in a row": the covariance grows while poses
 *     are rejected, and lets some through, each a partial step). Every
 *     correction beyond 1 mm is blended in as below, not shown at once.
 *     While the headset holds still (no rate over 0.2 rad/s for 0.2 s) a
 *     pose whose orientation is over 3 deg from the filter's is rejected
 *     the same way: the light world turned about the headset (the
 *     tracker re-solves its stations while they are refined; on an Index's
 *     LH2 start that turned it by 38 deg with the position nearly unmoved),
 *     which the orientation pull alone follows in seconds while gravity
 *     removed in the old world leaves g sin(angle) to integrate. A re-anchor
 *     while still, or light back turned by that much, also turns the
 *     orientation onto the light's and measures gravity again in it (the
 *     specific force's 50 ms mean, less the bias): right both for a turned
 *     world and for the filter's own drift. Moving, the light's orientation
 *     is off by the motion (10 deg in a yank) and is not used so.
 *   - Light lost: no pose for lost_s (0.1 s) clears tracked; the IMU
 *     carries the position and the covariance grows as the model says
 *     (position_sigma_m). After hold_s (5 s) lost the velocity decays
 *     (tau 1 s): beyond that an integrated double integral is no longer a
 *     position worth a head moving about a room.
 *   - Light back: the correction the first updates make is not shown at
 *     once: it goes into an offset that decays with blend_tau_s (0.3 s), so
 *     the shown position moves smoothly (per 1 ms sample by at most
 *     offset / 300) instead of jumping by what the error was.
 *   - Prediction: p + v h + a tau (h - tau (1 - exp(-h/tau))) with the
 *     last linear acceleration (EMA 10 ms) decaying with tau = 40 ms (as
 *     the orientation predictor's alpha: head acceleration does not last);
 *     each velocity component shrunk by v^2 / (v^2 + sigma_v^2), so a
 *     velocity the filter does not know is not extrapolated.
 *
 * Before the first light pose there is no light world: track6_get says so
 * (have_world 0) and the caller falls back to the neck model. world_gen
 * counts the world's (re)makes: the first light pose, each re-anchor.
 *
 * Units: ticks 48 MHz (the IMU's, unwrapped as lh_tracker's), metres,
 * seconds, radians; the world is the light's (lh_tracker.h: y its up).
 * Thread rules: a plain value; one thread at a time. No allocation.
 */
#ifndef HMD_TRACKING_TRACK6_H
#define HMD_TRACKING_TRACK6_H

#include <stdint.h>

#include "tracking/quat.h"

/* Past orientations kept to meet a light pose at its own ticks: 128 ms (a
 * capture's first light arrives up to 85 ms behind the IMU). */
#define TRACK6_RING 128
/* After a clipped sample the IMU path stays suspect this long: the
 * orientation it left off carries gravity into the linear acceleration
 * (track6_ekf's too). */
#define TRACK6_CLIP_HOLD_S 0.1

/* Zero is the default for every field. */
typedef struct track6_config {
    double acc_noise;    /* white acceleration spectral density, (m/s^2)^2 s; 0: 1e-5 */
    double bias_walk;    /* bias random walk, (m/s^2)^2 / s; 0: 1e-4 */
    double quiet_noise;  /* acc_noise while the IMU is quiet; 0: 1e-6 */
    double clip_noise;   /* added to acc_noise after a clipped accelerometer sample; 0: 300 */
    double light_sigma_m;/* a light pose's position noise; 0: 0.001 */
    double light_smear_s;/* its time uncertainty, times the speed added to it; 0: 0.004, < 0: none */
    double gate_sigma;   /* 0: 5 */
    double offset_tau_s; /* orientation pull toward the light; 0: 0.5 */
    double lost_s;       /* 0: 0.1 */
    double hold_s;       /* 0: 5 */
    double blend_tau_s;  /* 0: 0.3 */
    double gravity_m_s2; /* 0: 9.80665 */
} track6_config;

typedef struct track6_stats {
    uint64_t imu, imu_bad;
    uint64_t light, light_used, light_rejected, light_bad, resets;
} track6_stats;

typedef struct track6 {
    track6_config cfg; /* resolved */
    int have_imu, have_world;
    uint32_t world_gen;
    uint64_t ticks;          /* newest IMU sample */
    uint64_t light_ticks;    /* newest accepted light pose */
    uint64_t moving_ticks;   /* newest IMU sample turning faster than still */
    uint64_t clip_ticks;     /* newest IMU sample with a clipped axis */
    uint64_t stirred_ticks;  /* newest IMU sample that was not quiet */
    double x[3][3];          /* per world axis: position, velocity, bias */
    double P[3][3][3];       /* per axis covariance */
    double acc_lin[3];       /* linear acceleration, bias removed, EMA */
    double blend[3];         /* shown = state + blend, decaying */
    quat q;                  /* headset -> light world (the fusion's world before) */
    quat q_fusion;           /* the newest fused orientation */
    double gravity_world[3]; /* the specific force of rest in the light world */
    double acc_head[3];      /* the specific force, headset frame, EMA */
    int have_acc_head;
    uint32_t reject_bits;    /* the last 32 light poses, 1: rejected */
    double decay_dt, decay_ema, decay_blend;
    /* fused orientations of the last TRACK6_RING samples */
    uint64_t ring_ticks[TRACK6_RING];
    quat ring_q[TRACK6_RING];
    unsigned ring_head;
    double min_xz[2], max_xz[2]; /* the area the headset has covered */
    double scatter[3];       /* per axis the light's pose-to-pose scatter, m^2 (EMA) */
    double light_prev[3];    /* the previous light pose's position */
    uint64_t light_prev_ticks;
    track6_stats stats;
} track6;

typedef struct track6_pose {
    int have_world;
    int tracked;             /* a light pose within lost_s */
    double position_m[3];    /* light world */
    double velocity_m_s[3];
    double position_sigma_m; /* largest per-axis std at the horizon */
    quat off_q;              /* light world from fusion world: multiply the fused
                                orientation by it (on the left) */
    uint32_t world_gen;
    double min_xz[2], max_xz[2]; /* the area light poses have covered */
} track6_pose;

void track6_init(track6 *t, const track6_config *cfg);
/* q: the fused orientation (headset -> fusion world) after this sample,
 * omega its bias-corrected rate (headset frame, rad/s); acc: the specific
 * force, headset frame, m/s^2. */
void track6_imu(track6 *t, uint64_t ticks, quat q, const double omega_rad_s[3], const double acc_m_s2[3],
                uint32_t sample_flags);
/* A pose from light: headset -> light world. Returns 1 used, 0 rejected
 * or ignored. */
int track6_light(track6 *t, uint64_t ticks, const double p_m[3], quat q);
void track6_get(const track6 *t, double horizon_s, track6_pose *out);
/* The light world was turned (a re-level, lh_tracker_level.h): every
 * world quantity goes through x' = r x + tr (vectors through r), the
 * covariance is kept (a turn of a few degrees), world_gen grows. 1 when
 * applied (0: no world yet, or a non-finite transform). */
int track6_rebase(track6 *t, quat r, const double tr[3]);

#endif
