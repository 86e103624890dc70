/*
 * fusion_types: the values that flow between the fusion front end (fusion.c)
 * and the methods (fusion_gyro.c, fusion_complementary.c, fusion_mahony.c,
 * fusion_madgwick.c, fusion_eskf.c). Callers use fusion.h; this header only
 * exists so each method's header can name its inputs without including the
 * others.
 *
 * Frames and units: headset frame x right, y up, z back (PROTOCOL.md 2);
 * world frame y up, gravity along -y, so a still headset's accelerometer reads
 * +g on the world +y axis. q maps headset to world. rad, rad/s, rad/s^2, m/s^2,
 * seconds of device time (48 MHz ticks / 48e6).
 */
#ifndef HMD_TRACKING_FUSION_TYPES_H
#define HMD_TRACKING_FUSION_TYPES_H

#include <math.h>
#include <stdint.h>

#include "tracking/quat.h"

#define FUSION_TICKS_PER_S 48e6

/* Flags of a fusion_state (fusion_state.flags). */
enum {
    FUSION_FLAG_VALID = 1u << 0,     /* has an orientation (one sample seen) */
    FUSION_FLAG_TILT = 1u << 1,      /* tilt came from gravity, not the identity */
    FUSION_FLAG_DEGRADED = 1u << 2,  /* saturated, gap or bad input within the
                                        last FUSION_RECOVER_SAMPLES samples */
    FUSION_FLAG_SATURATED = 1u << 3, /* this sample had an untrusted gyro axis */
    FUSION_FLAG_GAP = 1u << 4,       /* this sample's dt was clamped */
    FUSION_FLAG_STILL = 1u << 5,     /* stillness detected (bias is learning) */
    FUSION_FLAG_BAD_INPUT = 1u << 6, /* this sample had NaN/inf values */
    FUSION_FLAG_SKIPPED = 1u << 7,   /* dt <= 0: this sample was not integrated */
    FUSION_FLAG_ALPHA_FILTERED = 1u << 8 /* alpha_rad_s2 is a filter state fed by
                                        every sample (ESKF), not the front end's
                                        smoothed derivative */
};

/* What the filter knows after a sample. Every field is always finite; q is
 * unit with w >= 0. */
typedef struct fusion_state {
    quat q;                    /* headset -> world */
    double omega_rad_s[3];     /* angular velocity, bias-corrected, headset frame */
    double alpha_rad_s2[3];    /* angular acceleration, headset frame (estimate) */
    double gyro_bias_rad_s[3]; /* estimated gyro bias, headset frame */
    uint64_t ticks;            /* device time of the newest integrated sample */
    uint32_t flags;            /* FUSION_FLAG_* */
} fusion_state;

/* One cleaned-up sample, as the front end hands it to a method. */
typedef struct fusion_step {
    double dt_s;              /* > 0 and <= max_dt_s: integrate over this */
    double omega_rad_s[3];    /* bias-corrected rate at this sample; untrusted axes
                                 replaced by the front end's extrapolation */
    double omega_mean_rad_s[3]; /* mean rate over the interval (trapezoid of the
                                   previous and this omega): what to integrate */
    double gyro_rad_s[3];     /* the raw calibrated reading (finite; 0 where not) */
    unsigned gyro_trusted;    /* bit i: axis i measured, not clipped, finite */
    double acc_m_s2[3];       /* finite (0 where not); a clipped axis at its clip level */
    unsigned acc_clipped;     /* bit i: accelerometer axis i at full scale */
    double acc_weight;        /* 0..1: how far the accelerometer is a gravity
                                 reference now (0 = saturated/non-finite/far
                                 from g) */
    /* For a method that keeps the gravity reference's average itself (the
     * ESKF, in its world frame; fusion.h `accel`): acc_m_s2 is then the raw
     * sample, acc_blend_k its gain into the average (0: not usable, do not
     * blend) and acc_trust the factor of the average's age and the gyro's
     * trust (0 while an axis is held) that multiplies
     * fusion_gravity_weight(). */
    double acc_blend_k;
    double acc_trust;
    double gravity_m_s2;
    int still;                /* stillness detector says still */
    int learn_bias;           /* 0: fusion_config.no_bias_learning: keep the seed,
                                 learn no bias, still or moving */
    double gyro_bias_rad_s[3]; /* the front end's bias estimate (stillness EMA) */
} fusion_step;

/* The weight of a gravity reference of norm `norm` (m/s^2): 1 within 5 % of
 * g, falling linearly to 0 at 25 % off (fusion.h `accel`). */
static inline double fusion_acc_weight(double norm, double g)
{
    double w = (0.25 * g - fabs(norm - g)) * (5.0 / g);
    return w > 1.0 ? 1.0 : (w > 0.0 ? w : 0.0);
}

/* The same from the squared norm n2: within the band, the usual case,
 * without a square root. */
static inline double fusion_gravity_weight(double n2, double g)
{
    double g2 = g * g;
    if (n2 > 0.9025 * g2 && n2 < 1.1025 * g2)
        return 1.0;
    return fusion_acc_weight(sqrt(n2), g);
}

#endif
