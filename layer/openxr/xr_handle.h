/*
 * xr_handle: the table behind every OpenXR handle this runtime gives out.
 *
 * A handle is not a pointer: it is (generation << 32) | (type << 24) | slot+1.
 * Destroying a handle bumps its slot's generation, so a destroyed handle, a
 * handle of another type, a made-up value or XR_NULL_HANDLE all look up to
 * NULL (XR_ERROR_HANDLE_INVALID) instead of to freed memory, also after the
 * slot is reused. Slot 0 is never used, so no valid handle is 0.
 * Thread rules: none of its own; the runtime calls it under its lock.
 */
#ifndef HMD_XR_HANDLE_H
#define HMD_XR_HANDLE_H

#include <stdint.h>

typedef enum xr_handle_type {
    XR_HT_NONE = 0,
    XR_HT_INSTANCE = 1,
    XR_HT_SESSION = 2,
    XR_HT_SPACE = 3,
    XR_HT_SWAPCHAIN = 4,
    XR_HT_ACTION_SET = 5,
    XR_HT_ACTION = 6,
    XR_HT_COUNT
} xr_handle_type;

#define XR_HANDLE_SLOTS_MAX (1u << 20)

typedef struct xr_handle_slot {
    void *obj;
    uint32_t generation;
    uint8_t type;
} xr_handle_slot;

typedef struct xr_handle_table {
    xr_handle_slot *slots;
    uint32_t count, capacity;   /* slots used so far (high-water), allocated */
    uint32_t free_head;         /* 1-based index of a free slot, 0 = none */
    uint32_t *next_free;        /* per slot */
    uint32_t live;
} xr_handle_table;

void xr_handle_table_init(xr_handle_table *t);
void xr_handle_table_free(xr_handle_table *t);
/* 0 when out of memory or slots. */
uint64_t xr_handle_new(xr_handle_table *t, xr_handle_type type, void *obj);
/* The object, or NULL when h is not a live handle of that type. */
void *xr_handle_get(const xr_handle_table *t, uint64_t h, xr_handle_type type);
/* Returns the object it held (NULL: was not live). */
void *xr_handle_release(xr_handle_table *t, uint64_t h, xr_handle_type type);

#endif
