/*
 * replay_light: hmd-replay's light part: the --light-poses CSV (one row per pose
 * the device's lighthouse tracker solved: t_ns,ticks,px,py,pz,qw,qx,qy,qz,
 * flags,residual; metres, headset to world; residual in radians) and the
 * summary lines (the base stations found, hits used and rejected, the pose
 * rate, first light to first pose).
 */
#ifndef HMD_REPLAY_LIGHT_H
#define HMD_REPLAY_LIGHT_H

#include <stdint.h>
#include <stdio.h>

#include "hmd/hmd.h"

typedef struct replay_light {
    FILE *csv;        /* NULL: no --light-poses */
    uint64_t poses;
} replay_light;

/* Writes the header when csv is not NULL. */
void replay_light_init(replay_light *rl, FILE *csv);
/* Takes the poses solved so far (writing them when there is a CSV). */
void replay_light_drain(replay_light *rl, hmd_device *dev);
void replay_light_print(FILE *f, hmd_device *dev);

#endif
