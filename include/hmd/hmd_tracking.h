/*
 * libhmd tracking: the headset's orientation fused from its IMU, predicted
 * to any host time (the photon time of a frame). Included by hmd.h.
 *
 * Frames: the world is y up (gravity along -y), yaw 0 at the first sample;
 * the headset frame is x right, y up, z back (OpenXR). Orientation is the
 * rotation headset -> world, quaternion w, x, y, z. Until the lighthouses'
 * light gives a world (a Vive seen by a base station), position_m comes from
 * the neck model (the eyes swing about a pivot below and behind them), zero
 * in the neutral pose; after it, from light and IMU fused (driver/tracking/
 * track6.h) in the lighthouse world, orientation's yaw following the light.
 *
 * Every sample the device decodes (hmd_device_read_samples, or the calls
 * below) goes through fusion; hmd_device_locate predicts from the newest.
 * For a live headset or a real-time replay, hmd_device_locate first takes in
 * the reports already waiting (it never blocks); a fast replay advances only
 * through hmd_device_read_samples.
 * Thread rules: as hmd.h.
 */
#ifndef HMD_HMD_TRACKING_H
#define HMD_HMD_TRACKING_H

#include "hmd/hmd.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hmd_fusion_method {
    HMD_FUSION_DEFAULT = 0,       /* the error-state Kalman filter */
    HMD_FUSION_GYRO = 1,          /* gyro integration only (drifts) */
    HMD_FUSION_COMPLEMENTARY = 2, /* gyro + gravity tilt correction */
    HMD_FUSION_MAHONY = 3,
    HMD_FUSION_MADGWICK = 4,
    HMD_FUSION_ESKF = 5
} hmd_fusion_method;

typedef enum hmd_predictor {
    HMD_PREDICTOR_DEFAULT = 0,      /* adaptive */
    HMD_PREDICTOR_HOLD = 1,         /* no prediction */
    HMD_PREDICTOR_CONST_VEL = 2,
    HMD_PREDICTOR_CONST_ACC = 3,
    HMD_PREDICTOR_SPEED_SCALED = 4, /* velocity, horizon shrunk at low speed */
    HMD_PREDICTOR_DES = 5,          /* double exponential smoothing (LaViola 2003) */
    HMD_PREDICTOR_KALMAN = 6,       /* the Kalman filter's process model */
    HMD_PREDICTOR_ADAPTIVE = 7      /* the lowest order the motion needs */
} hmd_predictor;

/* How light makes the position (hmd-bench tracking6 compares them). */
typedef enum hmd_position_method {
    HMD_POSITION_DEFAULT = 0, /* light poses (track6) */
    HMD_POSITION_POSES = 1,   /* each pose the light solves, IMU between (track6) */
    HMD_POSITION_HITS = 2     /* each sweep hit in an EKF with the IMU (track6_ekf) */
} hmd_position_method;

/* Zero is the default for every field but size. The struct grows: size
 * tells the library which fields the caller has (hmd.h's Growth rule: a
 * size below 0.2's is refused with HMD_ERROR_INVALID_ARGUMENT, a newer
 * header's larger one taken when its unknown bytes are zero, nothing read
 * past the caller's struct). Before libhmd 0.2 the struct
 * had no size, so a caller built then is refused (its fusion method, 0..5,
 * lands in size) until rebuilt. New fields go at the end and grow sizeof. */
typedef struct hmd_tracking_config {
    uint32_t size;             /* sizeof(hmd_tracking_config): set by the caller */
    hmd_fusion_method fusion;
    hmd_predictor predictor;
    hmd_position_method position;
    int neck_model_disabled;
    double eye_above_pivot_m;  /* 0: 0.075 m */
    double eye_forward_m;      /* 0: 0.0805 m */
} hmd_tracking_config;

enum {
    HMD_POSE_VALID = 1u << 0,     /* an orientation exists (a sample was fused) */
    HMD_POSE_TRACKED = 1u << 1,   /* tilt is from gravity (not yet: identity start) */
    HMD_POSE_PREDICTED = 1u << 2, /* at_ns is after the newest sample */
    HMD_POSE_DEGRADED = 1u << 3,  /* saturated gyro, a gap or bad input lately */
    /* Position (OpenXR's other two flags; VALID and TRACKED above are the
     * orientation's). Valid once an orientation is: from the neck model
     * until a base station's light gives a world, from light + IMU after.
     * Tracked while light poses arrive (within 0.1 s); without light the
     * IMU carries the position and position_sigma_m says what it is worth. */
    HMD_POSE_POSITION_VALID = 1u << 4,
    HMD_POSE_POSITION_TRACKED = 1u << 5
};

typedef struct hmd_pose {
    int64_t time_ns;                   /* host time the pose is for */
    int64_t sample_ns;                 /* host time of the newest sample used */
    double orientation[4];             /* w, x, y, z; headset -> world */
    double position_m[3];              /* world frame: light + IMU, else the neck model */
    double angular_velocity_rad_s[3];  /* world frame, as OpenXR */
    uint32_t flags;                    /* HMD_POSE_* */
} hmd_pose;

/* What hmd_device_locate_ext adds: the pose's error and the world frame.
 * With light, the world is the lighthouse world: origin at the headset's
 * start, y up, the start's forward along -z; before it, the orientation's
 * world (yaw 0 at the first sample) with the neck model's position. */
typedef struct hmd_pose_ext {
    uint32_t size;              /* sizeof(hmd_pose_ext): set by the caller */
    uint32_t world_generation;  /* 0: no light world yet; grows each time the
                                   world frame is made or re-anchored (OpenXR's
                                   reference space change) */
    double position_sigma_m;    /* largest per-axis std of the position at
                                   time_ns; NAN without a light world */
    double velocity_m_s[3];     /* world frame; 0 without a light world */
    double floor_y_m;           /* floor height in the world: the standing start's
                                   eyes 1.65 m above it (a nominal height: the
                                   lighthouses do not see the floor; it follows
                                   the start through a re-level); NAN without
                                   a light world */
    double covered_min_xz_m[2]; /* the floor area the headset has covered (x, z) */
    double covered_max_xz_m[2];
    /* The last world change whose transform is known (a re-level: the
     * world turned level about the headset): world_change_generation is the
     * world_generation it made; a point's new coordinates are
     * R(world_change_orientation) p_old + world_change_position_m. 0: none. */
    uint32_t world_change_generation;
    double world_change_orientation[4]; /* w, x, y, z */
    double world_change_position_m[3];
} hmd_pose_ext;

/* Chooses the methods; the filter restarts (it re-converges in well under
 * a second). NULL restores the defaults; config->size as above. */
HMD_API hmd_result hmd_device_set_tracking(hmd_device *dev, const hmd_tracking_config *config);
/* The pose at host time at_ns (CLOCK_MONOTONIC), predicted from the newest
 * sample by at most 1 s. Before any sample: HMD_SUCCESS with flags 0.
 * Range: at_ns >= 0 and, once a sample was fused, within an hour of it;
 * outside, HMD_ERROR_INVALID_ARGUMENT with the range in the message. */
HMD_API hmd_result hmd_device_locate(hmd_device *dev, int64_t at_ns, hmd_pose *out);
/* hmd_device_locate plus the error and world frame; ext may be NULL.
 * ext is library-filled (hmd.h's Growth rule): a size below 0.1's layout
 * (up to covered_max_xz_m) is refused before anything is written; else
 * min(size, sizeof) bytes are written and ext->size is set to that. */
HMD_API hmd_result hmd_device_locate_ext(hmd_device *dev, int64_t at_ns, hmd_pose *out, hmd_pose_ext *ext);
/* OpenVR's habit: the pose `seconds` from now (live: CLOCK_MONOTONIC; a
 * replay: the arrival time of the newest report). */
HMD_API hmd_result hmd_device_locate_from_now(hmd_device *dev, double seconds, hmd_pose *out);

#ifdef __cplusplus
}
#endif
#endif
