#include "synth_stream.h"

#include <math.h>
#include <string.h>

#include "le.h"

synth_record *synth_fifo_push(synth_fifo *f)
{
    if (f->count == SYNTH_FIFO_CAP) return NULL;
    synth_record *r = &f->r[(f->head + f->count) % SYNTH_FIFO_CAP];
    f->count++;
    memset(r, 0, sizeof *r);
    return r;
}

const synth_record *synth_fifo_peek(const synth_fifo *f)
{
    return f->count ? &f->r[f->head] : NULL;
}

void synth_fifo_pop(synth_fifo *f)
{
    if (!f->count) return;
    f->head = (f->head + 1) % SYNTH_FIFO_CAP;
    f->count--;
}

int64_t synth_ticks_to_ns(uint64_t ticks)
{
    /* 1e9/48e6 = 125/6 exactly: integer arithmetic, no drift over hours. */
    return (int64_t)((ticks * 125 + 3) / 6);
}

int64_t synth_clock_host_ns(const synth_clock *c, uint64_t ticks)
{
    /* Split so the large offset never passes through a double. */
    double dev_ns = (double)ticks * (1e9 / SYNTH_TICK_HZ);
    return c->offset_ns + (int64_t)llround(dev_ns * (1.0 + c->skew_ppm * 1e-6));
}

void synth_record_intr(synth_record *r, const synth_bus *b, uint8_t ep, uint64_t urb, char type,
                       int64_t t_ns, const uint8_t *data, uint32_t len)
{
    usbmon_hdr *h = &r->h;
    r->t_ns = t_ns;
    h->urb_id = urb;
    h->type = (uint8_t)type;
    h->xfer = USBMON_XFER_INTR;
    h->endpoint = ep;
    h->devnum = b->devnum;
    h->busnum = b->busnum;
    h->flag_setup = USBMON_FLAG_SETUP_NONE;
    h->interval = 1;
    h->xfer_flags = USBMON_URB_DIR_IN;
    usbmon_set_time(h, t_ns);
    if (type == 'S') {
        /* A submission asks for a whole 64-byte packet and carries nothing. */
        h->flag_data = USBMON_FLAG_DATA_IN;
        h->status = USBMON_STATUS_INPROGRESS;
        h->length = 64;
        h->len_cap = 0;
        r->len = 0;
    } else {
        h->flag_data = 0;
        h->status = 0;
        h->length = len;
        h->len_cap = len;
        memcpy(r->data, data, len);
        r->len = len;
    }
}

int64_t synth_usb_delay_draw(synth_usb_delay *d)
{
    if (d->clean) return 150000;
    double us = 100.0 + synth_rng_exp(&d->rng, 120.0);
    if (us > 2000.0) us = 2000.0;
    return (int64_t)(us * 1000.0);
}

int64_t synth_usb_delay_order(synth_usb_delay *d, int64_t arrival_ns)
{
    /* The resubmission 'S' lands 15 µs after each completion; keep the next
     * completion 25 µs after the previous so S and C never swap. */
    if (arrival_ns < d->last_arrival_ns + 25000) arrival_ns = d->last_arrival_ns + 25000;
    d->last_arrival_ns = arrival_ns;
    return arrival_ns;
}

void synth_lightcap_encode(const synth_lightcap_entry *e, int n, uint8_t out[64])
{
    /* Empty slots are all 0xff, as the real device sends them. */
    memset(out, 0xff, 64);
    out[0] = 0x25;
    for (int i = 0; i < 9; i++) {
        uint8_t *p = out + 1 + 7 * i;
        if (i < n) {
            p[0] = e[i].sensor_id;
            le_put16(p + 1, e[i].length);
            le_put32(p + 3, e[i].ticks);
        }
    }
}
