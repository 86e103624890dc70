/*
 * api_light: the device's light path. The pump hands it every light entry
 * (0x25 pulses to lh1_decode; 0x28 reports and a .rec's light lines to
 * lh2_decode), the IMU samples (for the up direction: lh_tracker_level.h),
 * and the
 * decoded hits and OOTX go to the device's lh_tracker. A re-level of its
 * world turns the 6-DoF filters with it (track6_rebase: a new world
 * generation, hmd_pose_ext). Its poses wait in a
 * queue for the tools (api_light_read_poses); the public 6-DoF API is the
 * next tracking issue's.
 *
 * Frames. The tracker works in the sensor model's frame, which on the Vive
 * and the Index is the headset frame (x right, y up, z back) turned half a
 * turn about y (the front sensors' normals point along +z); a model whose
 * normals lean to -z (hmd-synth's) is taken as in the headset frame. Gravity
 * goes into it, poses come out of it: a pose here maps the headset frame to the world, whose origin is the
 * headset's start, y up, the start's forward along -z (lh_tracker.h says
 * why). Station poses: station frame (lh_project.h) to that world.
 *
 * Thread rules: called with the device lock held (the pump's hooks); the
 * two accessors below take it themselves.
 */
#ifndef HMD_API_LIGHT_H
#define HMD_API_LIGHT_H

#include "hmd/hmd.h"
#include "lighthouse/lh1_decode.h"
#include "lighthouse/lh2_decode.h"
#include "lighthouse/lh_tracker.h"

typedef struct api_device api_device;

/* What a tool may read of the light path. */
typedef struct api_light_info {
    lh_tracker_station station[LH_MAX_STATIONS];
    lh_tracker_stats tracker;
    lh1_counts lh1;
    lh2_stats lh2;
    int gen;                      /* lh_gen seen; 0 none */
    uint64_t first_light_ticks;   /* first light entry near the IMU's time; 0 none */
    double tracker_cpu_s;         /* thread CPU time spent in the tracker (not the decoders) */
    double up_ootx_angle_rad;     /* the world's up against the stations' OOTX gravity; NAN unknown */
    lh_tracker_level level;       /* the world's level: source, error, re-levels */
    lh_bundle_stats bundle;       /* the stations' bundle adjustment */
} api_light_info;

/* Set up at open, after the config read; 0, or -1 out of memory. */
int api_light_init(api_device *dev);
void api_light_free(api_device *dev);
void api_light_on_sample(api_device *dev, const hmd_imu_sample *s);
void api_light_on_pulse(api_device *dev, uint8_t sensor_id, uint16_t length_ticks, uint64_t start_ticks);
void api_light_on_lh2(api_device *dev, const lh2_event *ev);

/* The start's height in the world now (0 until the world exists; a
 * re-level turns the world about the headset, which moves it), and the
 * last re-level's transform and generation into e (api_tracking's
 * hmd_pose_ext). */
double api_light_start_y(const api_device *dev);
void api_light_world_change(const api_device *dev, hmd_pose_ext *e);

/* For libhmd's own tools (not installed): poses solved so far, oldest first
 * (up to cap; *count_out how many), and the light path's state. */
hmd_result api_light_read_poses(hmd_device *handle, uint32_t cap, uint32_t *count_out, lh_tracker_pose *out);
hmd_result api_light_get_info(hmd_device *handle, api_light_info *out);

#endif
