/*
 * config_default: the rule every tracking config follows (track6, track6_ekf
 * and the bench's track6 scenes): a field that is zero takes its default, so
 * a caller writes only what differs (DESIGN.md, sokol's descriptors).
 *
 * The fields this serves are positive by nature (noises, sigmas, times,
 * gravity), so a negative, NaN or infinite value takes the default too: a
 * NaN noise or an infinite time would poison the filter or a loop bound,
 * where the default keeps it working. Pure; any thread.
 */
#ifndef HMD_TRACKING_CONFIG_DEFAULT_H
#define HMD_TRACKING_CONFIG_DEFAULT_H

#include <math.h>

/* v when it is positive and finite, else d. */
static inline double config_default(double v, double d) { return v > 0 && isfinite(v) ? v : d; }

#endif
