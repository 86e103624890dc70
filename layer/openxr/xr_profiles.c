/*
 * xr_profiles: lookups in the generated interaction-profile table.
 */
#include <string.h>

#include "xr_profiles.h"

const xr_profile *xr_profile_find(const char *path)
{
    for (uint32_t i = 0; i < xr_profile_count; i++)
        if (!strcmp(xr_profiles[i].path, path)) return &xr_profiles[i];
    return NULL;
}

/* rest names c: c itself, or an identifier above it of at least two
 * segments ("/input/trigger"; "/input" alone names nothing). */
static int names_component(const char *rest, const char *c)
{
    size_t n = strlen(rest);
    if (strncmp(rest, c, n) || (c[n] != 0 && c[n] != '/')) return 0;
    const char *second = strchr(rest + 1, '/');
    return second && second[1];
}

int xr_profile_binding_ok(const xr_profile *p, const char *binding, int (*has)(const char *requires, void *ctx),
                          void *ctx)
{
    for (uint32_t u = 0; u < p->n_user_paths; u++) {
        const char *user = p->user_paths[u];
        size_t n = strlen(user);
        if (strncmp(binding, user, n) || binding[n] != '/') continue;
        for (uint32_t i = 0; i < p->n_components; i++) {
            const xr_profile_component *c = &p->components[i];
            if (c->user_path && strcmp(c->user_path, user)) continue;
            if (c->requires && !has(c->requires, ctx)) continue;
            if (names_component(binding + n, c->subpath)) return 1;
        }
    }
    return 0;
}
