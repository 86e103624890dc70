#include "xr_handle.h"

#include <stdlib.h>
#include <string.h>

void xr_handle_table_init(xr_handle_table *t)
{
    memset(t, 0, sizeof *t);
}

void xr_handle_table_free(xr_handle_table *t)
{
    free(t->slots);
    free(t->next_free);
    memset(t, 0, sizeof *t);
}

static int decode(const xr_handle_table *t, uint64_t h, xr_handle_type type, uint32_t *idx)
{
    uint32_t slot = (uint32_t)(h & 0xffffffu);
    uint32_t ty = (uint32_t)((h >> 24) & 0xffu);
    uint32_t gen = (uint32_t)(h >> 32);
    if (slot == 0 || slot > t->count || ty != (uint32_t)type) return 0;
    const xr_handle_slot *s = &t->slots[slot - 1];
    if (!s->obj || s->type != type || s->generation != gen) return 0;
    *idx = slot - 1;
    return 1;
}

uint64_t xr_handle_new(xr_handle_table *t, xr_handle_type type, void *obj)
{
    if (!obj || type <= XR_HT_NONE || type >= XR_HT_COUNT) return 0;
    uint32_t idx;
    if (t->free_head) {
        idx = t->free_head - 1;
        t->free_head = t->next_free[idx];
    } else {
        if (t->count == t->capacity) {
            uint32_t cap = t->capacity ? t->capacity * 2 : 64;
            if (cap > XR_HANDLE_SLOTS_MAX) cap = XR_HANDLE_SLOTS_MAX;
            if (cap <= t->count) return 0;
            xr_handle_slot *s = realloc(t->slots, cap * sizeof *s);
            if (!s) return 0;
            t->slots = s;
            uint32_t *n = realloc(t->next_free, cap * sizeof *n);
            if (!n) return 0;
            t->next_free = n;
            memset(t->slots + t->capacity, 0, (cap - t->capacity) * sizeof *s);
            t->capacity = cap;
        }
        idx = t->count++;
        /* Start generations away from 0 so that small integers never decode. */
        t->slots[idx].generation = 0x1000u + idx * 7u;
    }
    xr_handle_slot *s = &t->slots[idx];
    s->obj = obj;
    s->type = (uint8_t)type;
    t->live++;
    return ((uint64_t)s->generation << 32) | ((uint64_t)type << 24) | (uint64_t)(idx + 1);
}

void *xr_handle_get(const xr_handle_table *t, uint64_t h, xr_handle_type type)
{
    uint32_t idx;
    return decode(t, h, type, &idx) ? t->slots[idx].obj : NULL;
}

void *xr_handle_release(xr_handle_table *t, uint64_t h, xr_handle_type type)
{
    uint32_t idx;
    if (!decode(t, h, type, &idx)) return NULL;
    xr_handle_slot *s = &t->slots[idx];
    void *obj = s->obj;
    s->obj = NULL;
    s->type = XR_HT_NONE;
    if (++s->generation == 0) s->generation = 1;
    t->next_free[idx] = t->free_head;
    t->free_head = idx + 1;
    t->live--;
    return obj;
}
