/* WINDOW_MIN: the least offset over the last second. The window is eight
 * 125 ms sub-bucket minima rather than a per-sample deque: O(1) per sample,
 * a fixed 200-byte state, and the window edge is only 125 ms coarse. No skew:
 * under drift the minimum ages by up to a window, which the bench shows. */
#include <math.h>
#include <string.h>

#include "timing/clock_methods.h"

static void window_reset(clock_method_state *st) { memset(&st->window, 0, sizeof st->window); }

static void window_update(clock_method_state *st, double x_ns, double y_ns)
{
    clock_window_state *w = &st->window;
    if (!w->started) {
        w->started = 1;
        w->cur_start_ns = x_ns;
    }
    if (x_ns - w->cur_start_ns >= CLOCK_WIN_BUCKET_NS) {
        if (w->cur.n) {
            w->ring[w->head] = w->cur;
            w->head = (w->head + 1) % CLOCK_WIN_BUCKETS;
            if (w->count < CLOCK_WIN_BUCKETS) w->count++;
        }
        memset(&w->cur, 0, sizeof w->cur);
        /* Skip whole buckets over a gap so bucket edges stay on the grid. */
        w->cur_start_ns += CLOCK_WIN_BUCKET_NS * floor((x_ns - w->cur_start_ns) / CLOCK_WIN_BUCKET_NS);
    }
    clock_bucket_add(&w->cur, x_ns, y_ns, 0.0); /* this method has no skew */
}

static clock_line window_line(const clock_method_state *st)
{
    const clock_window_state *w = &st->window;
    clock_bucket best = w->cur;
    for (unsigned i = 0; i < w->count; i++) {
        const clock_bucket *b = &w->ring[i];
        /* The ring holds the last CLOCK_WIN_BUCKETS - 1 closed buckets plus
         * the current one: drop the oldest once full so the window is 1 s. */
        if (w->count == CLOCK_WIN_BUCKETS && i == w->head) continue;
        if (best.n == 0 || b->y_ns < best.y_ns) best = *b;
    }
    return (clock_line){best.x_ns, best.y_ns, 0.0};
}

const clock_method_ops clock_window_ops = {"window_min", window_reset, window_update, window_line};
