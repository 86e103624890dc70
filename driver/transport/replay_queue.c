/*
 * FIFO of captured reports. The pcap replay fills it when get_feature has to
 * read ahead for a reply, so the input reports passed on the way are kept, in
 * order, for read_input; feature replies wait in one queue per report id.
 */
#include <stdlib.h>
#include <string.h>

#include "transport/replay_internal.h"

static int grow(void **p, size_t *cap, size_t need, size_t elem, size_t first)
{
    if (need <= *cap)
        return 0;
    size_t n = *cap ? *cap : first;
    while (n < need) {
        if (n > SIZE_MAX / 2 / elem)
            return -1;
        n *= 2;
    }
    void *q = realloc(*p, n * elem);
    if (!q)
        return -1;
    *p = q;
    *cap = n;
    return 0;
}

int transport_replay_queue_push(transport_replay_queue *q, const uint8_t *data, size_t len,
                                int64_t arrival_ns, uint64_t record)
{
    if (grow((void **)&q->entries, &q->entry_cap, q->count + 1, sizeof *q->entries, 64) ||
        grow((void **)&q->bytes, &q->bytes_cap, q->bytes_used + len, 1, 4096))
        return -1;
    transport_replay_entry *e = &q->entries[q->count++];
    e->arrival_ns = arrival_ns;
    e->record = record;
    e->off = q->bytes_used;
    e->len = len;
    if (len)
        memcpy(q->bytes + q->bytes_used, data, len);
    q->bytes_used += len;
    return 0;
}

const transport_replay_entry *transport_replay_queue_front(const transport_replay_queue *q,
                                                           const uint8_t **data)
{
    if (transport_replay_queue_empty(q))
        return NULL;
    const transport_replay_entry *e = &q->entries[q->head];
    *data = q->bytes + e->off;
    return e;
}

void transport_replay_queue_pop(transport_replay_queue *q)
{
    if (transport_replay_queue_empty(q))
        return;
    q->head++;
    /* Rewinding only when empty keeps offsets stable and costs nothing. */
    if (q->head == q->count)
        q->head = q->count = q->bytes_used = 0;
}

void transport_replay_queue_free(transport_replay_queue *q)
{
    free(q->entries);
    free(q->bytes);
    memset(q, 0, sizeof *q);
}
