/* api_queue: a ring buffer that grows by doubling, so a burst of reports
 * never drops samples while the caller is slow to read them. */
#include <stdlib.h>
#include <string.h>

#include "api_internal.h"

int api_queue_init(api_queue *q, size_t elem_size, size_t initial_capacity)
{
    memset(q, 0, sizeof *q);
    q->elem_size = elem_size;
    q->data = calloc(initial_capacity, elem_size);
    if (!q->data)
        return -1;
    q->capacity = initial_capacity;
    return 0;
}

void api_queue_free(api_queue *q)
{
    free(q->data);
    memset(q, 0, sizeof *q);
}

static int api_queue_grow(api_queue *q)
{
    size_t new_cap = q->capacity * 2;
    unsigned char *d = calloc(new_cap, q->elem_size);
    if (!d)
        return -1;
    /* Unroll the ring into the new buffer so head becomes 0. */
    size_t first = q->capacity - q->head;
    if (first > q->count)
        first = q->count;
    memcpy(d, q->data + q->head * q->elem_size, first * q->elem_size);
    memcpy(d + first * q->elem_size, q->data, (q->count - first) * q->elem_size);
    free(q->data);
    q->data = d;
    q->head = 0;
    q->capacity = new_cap;
    return 0;
}

int api_queue_push(api_queue *q, const void *elem)
{
    if (q->count == q->capacity && api_queue_grow(q) != 0)
        return -1;
    size_t tail = (q->head + q->count) % q->capacity;
    memcpy(q->data + tail * q->elem_size, elem, q->elem_size);
    q->count++;
    return 0;
}

size_t api_queue_pop(api_queue *q, void *out, size_t n)
{
    unsigned char *o = out;
    size_t done = 0;
    while (done < n && q->count > 0) {
        size_t run = q->capacity - q->head;
        if (run > q->count)
            run = q->count;
        if (run > n - done)
            run = n - done;
        memcpy(o + done * q->elem_size, q->data + q->head * q->elem_size, run * q->elem_size);
        q->head = (q->head + run) % q->capacity;
        q->count -= run;
        done += run;
    }
    return done;
}
