/* The light-capture endpoint: one 0x25 report per panel vblank holding a
 * 0xfe vsync entry, sometimes with light pulses, sometimes lost. */
#include <inttypes.h>
#include <math.h>
#include <string.h>

#include "synth_config.h"
#include "synth_light.h"
#include "synth_stream.h"

#define VSYNC_P_DROP 0.005
#define VSYNC_P_PULSES 0.05
#define VSYNC_JITTER_TICKS 96.0 /* ±2 µs */
#define LIGHT_REPORT_SPAN_TICKS 48000 /* a light report waits at most 1 ms to fill */
#define LIGHT_P_DROP 0.002

void synth_vsync_stream_init(synth_vsync_stream *s, uint64_t seed, const synth_clock *clock,
                             const synth_bus *bus, uint64_t first_ticks, uint64_t end_ticks,
                             int clean, int64_t submit_ns, FILE *truth)
{
    memset(s, 0, sizeof *s);
    synth_rng_seed(&s->usb.rng, seed, 0x7573626c6370ull /* "usblcp" */);
    s->usb.clean = clean;
    synth_rng_seed(&s->rng, seed, 0x7673796e63ull /* "vsync" */);
    s->clock = *clock;
    s->bus = *bus;
    /* The panel's rate as its EDID states it, in device ticks. */
    s->period_ticks = SYNTH_TICK_HZ / SYNTH_REFRESH_HZ;
    s->first_ticks = (double)first_ticks;
    s->end_ticks = end_ticks;
    s->clean = clean;
    s->truth = truth;
    synth_record_intr(synth_fifo_push(&s->fifo), bus, 0x82, bus->urb_lightcap, 'S', submit_ns,
                      NULL, 0);
}

/* Entries of the next light report (up to 9); 0 when the light is over. */
static int light_report(synth_vsync_stream *s, synth_lightcap_entry e[9], uint64_t *last_end)
{
    int n = 0;
    const synth_light_entry *first = synth_light_peek(s->light, 0);
    if (!first)
        return 0;
    uint64_t first_end = first->start + first->length;
    for (; n < 9; n++) {
        const synth_light_entry *x = synth_light_peek(s->light, n);
        if (!x || x->start + x->length > first_end + LIGHT_REPORT_SPAN_TICKS)
            break;
        e[n] = (synth_lightcap_entry){x->sensor, x->length, (uint32_t)x->start};
        *last_end = x->start + x->length;
    }
    return n;
}

static void emit_light(synth_vsync_stream *s, const synth_lightcap_entry *e, int n,
                       uint64_t last_end)
{
    for (int i = 0; i < n; i++)
        synth_light_pop(s->light);
    s->light_entries += (uint64_t)n;
    if (!s->clean && synth_rng_uniform(&s->light->rng) < LIGHT_P_DROP) {
        s->light_dropped++;
        return;
    }
    int64_t arrival = synth_usb_delay_order(
        &s->usb, synth_clock_host_ns(&s->clock, last_end) + synth_usb_delay_draw(&s->usb));
    uint8_t rep[64];
    synth_lightcap_encode(e, n, rep);
    synth_record_intr(synth_fifo_push(&s->fifo), &s->bus, 0x82, s->bus.urb_lightcap, 'C', arrival,
                      rep, sizeof rep);
    synth_record_intr(synth_fifo_push(&s->fifo), &s->bus, 0x82, s->bus.urb_lightcap, 'S',
                      arrival + 15000, NULL, 0);
    s->light_reports++;
}

int synth_vsync_stream_step(synth_vsync_stream *s)
{
    if (s->done) return 0;
    if (!s->have_next && !s->vsync_done) {
        double jitter =
            s->clean ? 0.0 : (2.0 * synth_rng_uniform(&s->rng) - 1.0) * VSYNC_JITTER_TICKS;
        s->next_ticks =
            (uint64_t)llround(s->first_ticks + (double)s->index * s->period_ticks + jitter);
        s->have_next = 1;
        s->vsync_done = s->next_ticks >= s->end_ticks;
    }
    if (s->light) {
        synth_lightcap_entry le[9];
        uint64_t last_end = 0;
        int n = light_report(s, le, &last_end);
        if (n > 0 && (s->vsync_done || last_end <= s->next_ticks)) {
            emit_light(s, le, n, last_end);
            return 0;
        }
    }
    if (s->vsync_done) {
        s->done = 1;
        return 0;
    }
    s->have_next = 0;
    uint64_t ticks = s->next_ticks;
    synth_lightcap_entry e[9];
    int n = 0;
    e[n++] = (synth_lightcap_entry){0xfe, 0, (uint32_t)ticks};
    if (!s->clean && synth_rng_uniform(&s->rng) < VSYNC_P_PULSES) {
        /* Light pulses after the vsync: the driver must skip them. */
        int k = (int)synth_rng_range(&s->rng, 1, 4);
        uint32_t at = (uint32_t)ticks;
        for (int j = 0; j < k; j++) {
            at += (uint32_t)synth_rng_range(&s->rng, 100, 20000);
            e[n++] = (synth_lightcap_entry){(uint8_t)synth_rng_range(&s->rng, 0, 31),
                                            (uint16_t)synth_rng_range(&s->rng, 50, 2000), at};
        }
        s->pulses += (uint64_t)k;
    }
    /* The report leaves once its last entry is in. */
    uint64_t last_ticks = ticks + (e[n - 1].ticks - (uint32_t)ticks);
    int dropped = !s->clean && synth_rng_uniform(&s->rng) < VSYNC_P_DROP;
    int64_t arrival = -1;
    if (!dropped) {
        arrival = synth_usb_delay_order(
            &s->usb, synth_clock_host_ns(&s->clock, last_ticks) + synth_usb_delay_draw(&s->usb));
        uint8_t rep[64];
        synth_lightcap_encode(e, n, rep);
        synth_record_intr(synth_fifo_push(&s->fifo), &s->bus, 0x82, s->bus.urb_lightcap, 'C',
                          arrival, rep, sizeof rep);
        synth_record_intr(synth_fifo_push(&s->fifo), &s->bus, 0x82, s->bus.urb_lightcap, 'S',
                          arrival + 15000, NULL, 0);
        if (s->delivered == 0)
            s->first_delivered = s->index;
        s->last_delivered = s->index;
        s->delivered++;
    } else {
        s->dropped++;
    }
    if (s->truth)
        fprintf(s->truth, "vsync,%" PRIu64 ",%" PRIu64 ",%" PRId64 ",%d,%" PRId64 "\n", s->index,
                ticks, synth_ticks_to_ns(ticks), !dropped, arrival);
    s->index++;
    return 0;
}
