/*
 * api_struct: the size check of every public struct that carries a `size`
 * first field (hmd.h's Growth rule), so that a struct can grow at its end
 * without an older or newer caller being misread or written past.
 *
 * Units: sizes in bytes. `first` is the struct's size in the first libhmd
 * that gave it a size field (offsetof of its last field then, plus that
 * field's size), `ours` this library's sizeof. The caller's size is read
 * with memcpy from its first four bytes, never by trusting the struct.
 *
 * In (caller-filled: create/open info, tracking config): a size below
 * `first` (zero included: a struct built before it had a size) is refused;
 * up to `ours` the fields past it keep the defaults in `dst`; above, the
 * bytes this library does not know must be zero (a newer caller asking for
 * nothing new), else refused: a nonzero one asks for something it cannot do.
 * Out (library-filled: info, stats, timing): a size below `first` is
 * refused with nothing written; else min(size, ours) bytes are written and
 * `size` is set to that count, so a newer caller knows where ours stop.
 * Either way a size of API_STRUCT_SIZE_MAX or more is refused unread: no
 * struct comes near it, and before libhmd 0.3 hmd_context_create_info began
 * with api_version (HMD_MAKE_VERSION(0, 1..., 0) >= 4096), whose value must
 * not be taken for the length of a buffer that has four bytes.
 * Thread rules: none of its own (the caller holds what guards ctx).
 */
#ifndef HMD_API_STRUCT_H
#define HMD_API_STRUCT_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"

typedef struct api_context api_context;

#define API_STRUCT_SIZE_MAX 4096u

/* One public struct's name, its first sized layout and the version that
 * gave it a size (for the message). */
typedef struct api_struct_layout {
    const char *name;  /* "hmd_device_open_info" */
    size_t first;      /* bytes in the first sized layout */
    size_t ours;       /* sizeof in this library */
    const char *since; /* "0.3" */
} api_struct_layout;

/* The layout of public struct `type` whose first sized layout ended with
 * field `last`, in libhmd `since`. */
#define API_STRUCT_LAYOUT(type, last, since_)                                                  \
    {.name = #type, .first = offsetof(type, last) + sizeof(((type *)0)->last), .ours = sizeof(type), \
     .since = since_}

/* Copies the caller's src (whose size field is checked as above) over dst,
 * which holds the defaults; dst->size becomes ours. `call` names the public
 * call in the message ("hmd_device_open"). A refusal leaves dst unchanged,
 * writes the message to ctx (when ctx is not NULL) and returns
 * HMD_ERROR_INVALID_ARGUMENT. */
hmd_result api_struct_in(api_context *ctx, const char *call, const api_struct_layout *l,
                         const void *src, void *dst);
/* Writes min(dst's size, ours) bytes of src into dst and sets its size to
 * that; a refusal writes nothing into dst. */
hmd_result api_struct_out(api_context *ctx, const char *call, const api_struct_layout *l,
                          void *dst, const void *src);
#endif
