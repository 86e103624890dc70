/* The IMU endpoint: one sample per period, one 0x20 report per sample
 * carrying the newest three, with USB delays, bursts and drops. */
#include <inttypes.h>
#include <math.h>
#include <string.h>

#include "synth_stream.h"

/* Fault rates per report (when not clean). */
#define IMU_P_DROP 0.001      /* a lone lost report: the ring covers it */
#define IMU_P_GAP 0.0001      /* 3-5 lost in a row: samples really go missing */
#define IMU_P_BURST 0.002     /* 2-4 reports held and delivered together */
#define IMU_FORCED_BURST_S 1.5 /* one of each at a known time, so every */
#define IMU_FORCED_GAP_S 2.5   /* capture of a few seconds exercises them */

static uint64_t sample_ticks(const synth_imu_stream *s, uint64_t i)
{
    return s->tick0 + (uint64_t)llround((double)i * SYNTH_IMU_PERIOD_TICKS);
}

void synth_imu_stream_init(synth_imu_stream *s, uint64_t seed, synth_profile p, double seconds,
                           const synth_clock *clock, uint64_t tick0, const synth_bus *bus,
                           int clean, int noise, int64_t submit_ns, FILE *truth)
{
    memset(s, 0, sizeof *s);
    synth_motion_init(&s->motion, p, seed);
    synth_imu_model_init(&s->model, seed, noise);
    synth_rng_seed(&s->usb.rng, seed, 0x757362696d75ull /* "usbimu" */);
    s->usb.clean = clean;
    synth_rng_seed(&s->fault_rng, seed, 0x6661756c74ull /* "fault" */);
    s->clock = *clock;
    s->bus = *bus;
    s->tick0 = tick0;
    s->n_samples = (uint64_t)llround(seconds * SYNTH_TICK_HZ / SYNTH_IMU_PERIOD_TICKS);
    if (s->n_samples < 3) s->n_samples = 3;
    synth_rng seq_rng;
    synth_rng_seed(&seq_rng, seed, 0x736571ull /* "seq" */);
    s->seq0 = (uint8_t)synth_rng_u64(&seq_rng);
    s->slot0 = (unsigned)(synth_rng_u64(&seq_rng) % 3);
    s->host0_ns = synth_clock_host_ns(clock, tick0);
    s->truth = truth;
    s->forced_burst_done = clean;
    s->forced_gap_done = clean;
    /* The endpoint's URB is queued before anything arrives. */
    synth_record_intr(synth_fifo_push(&s->fifo), bus, 0x81, bus->urb_imu, 'S', submit_ns, NULL,
                      0);
}

static void write_truth(const synth_imu_stream *s, const struct synth_imu_pending *p)
{
    if (!s->truth) return;
    const synth_truth *t = &p->truth;
    const synth_imu_meas *m = &p->meas;
    fprintf(s->truth,
            "imu,%u,%" PRIu64 ",%" PRId64 ",%" PRId64
            ",%.12f,%.12f,%.12f,%.12f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g"
            ",%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g"
            ",%d,%d,%d,%d,%d,%d,%u,%" PRId64 ",%.9f,%.9f,%.9f\n",
            p->seq, p->ticks, synth_ticks_to_ns(p->ticks), p->arrival_ns, t->q[0], t->q[1],
            t->q[2], t->q[3], t->omega[0], t->omega[1], t->omega[2], t->force[0], t->force[1],
            t->force[2], m->cal_gyro[0], m->cal_gyro[1], m->cal_gyro[2], m->cal_acc[0],
            m->cal_acc[1], m->cal_acc[2], m->gyro_resid[0], m->gyro_resid[1], m->gyro_resid[2],
            m->raw_acc[0], m->raw_acc[1], m->raw_acc[2], m->raw_gyro[0], m->raw_gyro[1],
            m->raw_gyro[2], m->saturated, p->host_event_ns, t->pos[0], t->pos[1], t->pos[2]);
}

/* Decides report r's fate: 0 dropped, else its arrival time in *arrival. */
static int decide_report(synth_imu_stream *s, uint64_t r, int64_t *arrival)
{
    int64_t event = s->ring[r % 3].host_event_ns;
    double t = (double)(event - s->host0_ns) * 1e-9;
    if (!s->usb.clean && s->burst_left == 0 && s->drop_left == 0) {
        synth_rng *fr = &s->fault_rng;
        double u = synth_rng_uniform(fr);
        int forced_gap = !s->forced_gap_done && t >= IMU_FORCED_GAP_S;
        int forced_burst = !s->forced_burst_done && t >= IMU_FORCED_BURST_S;
        if (forced_gap || u < IMU_P_GAP) {
            s->drop_left = forced_gap ? 4 : (int)synth_rng_range(fr, 3, 5);
            if (forced_gap) s->forced_gap_done = 1;
            s->gaps++;
        } else if (u < IMU_P_GAP + IMU_P_DROP) {
            s->drop_left = 1;
        } else if (forced_burst || u < IMU_P_GAP + IMU_P_DROP + IMU_P_BURST) {
            int n = forced_burst ? 3 : (int)synth_rng_range(fr, 2, 4);
            if (forced_burst) s->forced_burst_done = 1;
            /* Held until the last of the burst is ready, then all at once. */
            uint64_t last = r + (uint64_t)n - 1;
            if (last >= s->n_samples) last = s->n_samples - 1;
            s->burst_left = (int)(last - r) + 1;
            s->burst_pos = 0;
            s->burst_release_ns =
                synth_clock_host_ns(&s->clock, sample_ticks(s, last)) + synth_usb_delay_draw(&s->usb);
            s->bursts++;
        }
    }
    if (s->drop_left > 0) {
        s->drop_left--;
        s->dropped_reports++;
        return 0;
    }
    int64_t a;
    if (s->burst_left > 0) {
        a = s->burst_release_ns + (int64_t)s->burst_pos * 25000;
        s->burst_pos++;
        s->burst_left--;
    } else {
        a = event + synth_usb_delay_draw(&s->usb);
    }
    *arrival = synth_usb_delay_order(&s->usb, a);
    return 1;
}

int synth_imu_stream_step(synth_imu_stream *s)
{
    if (s->done) return 0;
    uint64_t i = s->next++;
    struct synth_imu_pending *p = &s->ring[i % 3];
    p->ticks = sample_ticks(s, i);
    p->host_event_ns = synth_clock_host_ns(&s->clock, p->ticks);
    p->arrival_ns = -1;
    p->seq = (uint8_t)(s->seq0 + i);
    p->slot = (unsigned)((s->slot0 + i) % 3);
    double t = (double)(p->host_event_ns - s->host0_ns) * 1e-9;
    synth_motion_eval(&s->motion, t, &p->truth);
    synth_imu_measure(&s->model, &p->truth, i ? SYNTH_IMU_PERIOD_TICKS / SYNTH_TICK_HZ : 0,
                      &p->meas);

    /* The first report goes out once three samples exist, so every sample
     * is carried by up to three reports: i-2, i-1, i. */
    if (i >= 2) {
        int64_t arrival;
        s->reports++;
        if (decide_report(s, i, &arrival)) {
            synth_imu_slot slots[3];
            for (uint64_t k = i - 2; k <= i; k++) {
                struct synth_imu_pending *q = &s->ring[k % 3];
                synth_imu_slot *sl = &slots[q->slot];
                memcpy(sl->acc, q->meas.raw_acc, sizeof sl->acc);
                memcpy(sl->gyro, q->meas.raw_gyro, sizeof sl->gyro);
                sl->ticks = (uint32_t)q->ticks;
                sl->seq = q->seq;
                if (q->arrival_ns < 0) q->arrival_ns = arrival;
            }
            uint8_t rep[SYNTH_IMU_REPORT_LEN];
            synth_imu_encode(slots, rep);
            synth_record_intr(synth_fifo_push(&s->fifo), &s->bus, 0x81, s->bus.urb_imu, 'C',
                              arrival, rep, sizeof rep);
            synth_record_intr(synth_fifo_push(&s->fifo), &s->bus, 0x81, s->bus.urb_imu, 'S',
                              arrival + 15000, NULL, 0);
        }
        write_truth(s, &s->ring[(i - 2) % 3]);
    }
    if (s->next == s->n_samples) {
        for (uint64_t k = s->n_samples - 2; k < s->n_samples; k++) write_truth(s, &s->ring[k % 3]);
        s->done = 1;
    }
    return 0;
}
