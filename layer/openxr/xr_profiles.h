/*
 * xr_profiles: the interaction profiles the runtime accepts bindings for and
 * the component paths each one has, as the spec lists them.
 *
 * The table (xr_profile_table.c) is generated from the OpenXR registry xr.xml by
 * gen_profiles.py, not written by hand: the spec's per-profile lists are long
 * and the CTS checks every entry, both ways. A component added by OpenXR 1.1
 * or by an extension carries that requirement and is a valid binding only
 * when the instance has it (xr_profile_binding_ok's `has` callback).
 * Constant data; any thread.
 */
#ifndef HMD_XR_PROFILES_H
#define HMD_XR_PROFILES_H

#include <stddef.h>
#include <stdint.h>

typedef struct xr_profile_component {
    const char *subpath;   /* "/input/trigger/value", below a user path */
    const char *user_path; /* only under this user path; NULL: under all of the profile's */
    const char *requires;  /* NULL: core 1.0; else "XR_VERSION_1_1" or an extension name */
} xr_profile_component;

typedef struct xr_profile {
    const char *path; /* "/interaction_profiles/htc/vive_controller" */
    const char *const *user_paths;
    uint32_t n_user_paths;
    const xr_profile_component *components;
    uint32_t n_components;
} xr_profile;

extern const xr_profile xr_profiles[];
extern const uint32_t xr_profile_count;

/* The profile named path, or NULL. */
const xr_profile *xr_profile_find(const char *path);

/* 1 when binding (a full path: user path + component) is valid for p: it is
 * a listed component under one of the profile's user paths, or the
 * identifier above one ("/user/hand/left/input/trigger" for
 * ".../input/trigger/value"; the runtime picks the component), and every
 * requirement on the way is met: has(requirement, ctx) returns nonzero. */
int xr_profile_binding_ok(const xr_profile *p, const char *binding, int (*has)(const char *requires, void *ctx),
                          void *ctx);

#endif
