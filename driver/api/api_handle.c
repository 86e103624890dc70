/* The handle table: public handles are tokens, (generation << INDEX_BITS) |
 * slot index, so a handle is checked by a lookup in memory that lives as long
 * as the library, never by reading the object, which may have been freed.
 *
 * A fixed array, no allocation: a table that grew would have to be freed at
 * exit (or look leaked), and 4096 live contexts and devices is far more than
 * any process opens. Slots are handed out round-robin, so a freed slot is the
 * last to be reused; its generation moves on at every removal, so even then
 * an old token for it stays stale. One mutex guards the table; it is held
 * only for the lookup, never while a device lock is taken.
 *
 * A device's slot is also a link in its context's list (api_handle_owner,
 * slot indices, guarded by the same mutex), so destroying a context visits
 * the devices it has open, not all the slots. */
#include <pthread.h>
#include <stdint.h>

#include "api_internal.h"

#define API_HANDLE_INDEX_BITS 12
#define API_HANDLE_SLOTS (1u << API_HANDLE_INDEX_BITS)
#define API_HANDLE_GEN_MAX (UINTPTR_MAX >> API_HANDLE_INDEX_BITS)

typedef struct api_handle_slot {
    void *obj;              /* NULL when free */
    api_handle_owner *owner; /* a device's context's list; NULL when in none */
    uint32_t prev, next;    /* neighbours in the owner's list: index + 1, 0 = none */
    uintptr_t gen;          /* 1..API_HANDLE_GEN_MAX; 0 = never used */
    api_handle_kind kind;
} api_handle_slot;

static pthread_mutex_t api_handle_lock = PTHREAD_MUTEX_INITIALIZER;
static api_handle_slot api_handle_slots[API_HANDLE_SLOTS];
static uint32_t api_handle_next;

/* Takes a slot out of its owner's list; call with the table locked. */
static void api_handle_unlink(api_handle_slot *s)
{
    api_handle_owner *o = s->owner;
    if (!o)
        return;
    if (s->prev)
        api_handle_slots[s->prev - 1].next = s->next;
    else
        o->first = s->next;
    if (s->next)
        api_handle_slots[s->next - 1].prev = s->prev;
    s->owner = NULL;
    s->prev = s->next = 0;
}

uintptr_t api_handle_add(api_handle_kind kind, void *obj, api_handle_owner *owner)
{
    uintptr_t token = 0;
    pthread_mutex_lock(&api_handle_lock);
    for (uint32_t n = 0; n < API_HANDLE_SLOTS; n++) {
        uint32_t i = (api_handle_next + n) % API_HANDLE_SLOTS;
        api_handle_slot *s = &api_handle_slots[i];
        if (s->obj)
            continue;
        s->gen = s->gen >= API_HANDLE_GEN_MAX ? 1 : s->gen + 1;
        s->obj = obj;
        s->kind = kind;
        if (owner) {
            s->owner = owner;
            s->prev = 0;
            s->next = owner->first;
            if (owner->first)
                api_handle_slots[owner->first - 1].prev = i + 1;
            owner->first = i + 1;
        }
        api_handle_next = (i + 1) % API_HANDLE_SLOTS;
        token = (s->gen << API_HANDLE_INDEX_BITS) | i;
        break;
    }
    pthread_mutex_unlock(&api_handle_lock);
    return token;
}

/* The slot token names, or NULL; call with the table locked. */
static api_handle_slot *api_handle_slot_of(uintptr_t token, api_handle_kind kind)
{
    api_handle_slot *s = &api_handle_slots[token & (API_HANDLE_SLOTS - 1)];
    if (!token || !s->obj || s->kind != kind || s->gen != token >> API_HANDLE_INDEX_BITS)
        return NULL;
    return s;
}

void *api_handle_get(uintptr_t token, api_handle_kind kind)
{
    pthread_mutex_lock(&api_handle_lock);
    api_handle_slot *s = api_handle_slot_of(token, kind);
    void *obj = s ? s->obj : NULL;
    pthread_mutex_unlock(&api_handle_lock);
    return obj;
}

void *api_handle_remove(uintptr_t token, api_handle_kind kind)
{
    pthread_mutex_lock(&api_handle_lock);
    api_handle_slot *s = api_handle_slot_of(token, kind);
    void *obj = NULL;
    if (s) {
        obj = s->obj;
        s->obj = NULL;
        api_handle_unlink(s);
    }
    pthread_mutex_unlock(&api_handle_lock);
    return obj;
}

size_t api_handle_take_owned(api_handle_owner *owner, void **out, size_t cap)
{
    size_t n = 0;
    pthread_mutex_lock(&api_handle_lock);
    while (n < cap && owner->first) {
        api_handle_slot *s = &api_handle_slots[owner->first - 1];
        out[n++] = s->obj;
        s->obj = NULL;
        api_handle_unlink(s);
    }
    pthread_mutex_unlock(&api_handle_lock);
    return n;
}

api_context *api_context_get(const hmd_context *handle)
{
    return api_handle_get((uintptr_t)handle, API_HANDLE_CONTEXT);
}

api_device *api_device_get(const hmd_device *handle)
{
    return api_handle_get((uintptr_t)handle, API_HANDLE_DEVICE);
}
