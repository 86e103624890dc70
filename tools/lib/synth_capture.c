/* synth_write_capture: sets up the clock and the three streams (config
 * read, IMU, vsync) and merges them into one time-ordered pcap. */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pcap_writer.h"
#include "synth.h"
#include "synth_config.h"
#include "synth_light.h"
#include "synth_stream.h"

#define CAPTURE_EPOCH_S 1700000000LL /* capture wall clock starts near here */
#define SUBMIT_AT_NS 1000000LL       /* the interrupt URBs are queued at 1 ms */
#define CONFIG_AT_NS 100000000LL     /* config read at 0.1 s */
#define IMU_AT_NS 150000000LL        /* first IMU sample at 0.15 s */

void synth_truth_header(FILE *f)
{
    /* Each kind's column list is one '#' line starting "# KIND," so a reader
     * can take the names from the file itself. */
    fputs("# hmd-synth ground truth. One row per line, first field the kind.\n"
          "# clock,offset_ns,skew_ppm\n"
          "# imu,seq,ticks_unwrapped,device_t_ns,host_arrival_ns,qw,qx,qy,qz,wx,wy,wz,"
          "acc_x,acc_y,acc_z,gyro_cal_x,gyro_cal_y,gyro_cal_z,acc_cal_x,acc_cal_y,acc_cal_z,"
          "gyro_bias_x,gyro_bias_y,gyro_bias_z,raw_acc_x,raw_acc_y,raw_acc_z,"
          "raw_gyro_x,raw_gyro_y,raw_gyro_z,saturated,host_event_ns,pos_x,pos_y,pos_z\n"
          "# vsync,index,ticks_unwrapped,device_t_ns,delivered,host_arrival_ns\n"
          "# station,index,id,px,py,pz,qw,qx,qy,qz,cal_applied,phase0,tilt0,curve0,gib_phase0,"
          "gib_mag0,phase1,tilt1,curve1,gib_phase1,gib_mag1\n"
          "# hit,station,axis,sensor,mid_ticks,angle_rad\n"
          "# reflection,station,axis,sensor,mid_ticks\n"
          "#\n"
          "# Frames: headset x right, y up, z back (OpenXR); world gravity is -y.\n"
          "# ticks_unwrapped: 48 MHz device ticks, unwrapped from the first IMU sample's u32\n"
          "#   value (sample 0 has ticks < 2^32); device_t_ns = ticks_unwrapped*1e9/48e6.\n"
          "# clock: host_ns = offset_ns + device_t_ns*(1 + skew_ppm*1e-6), exactly as\n"
          "#   synthesised; host_ns is the pcap timestamp clock (ns since the Unix epoch).\n"
          "# imu: q true orientation headset->world; w true angular velocity, headset frame,\n"
          "#   rad/s; acc true specific force, headset frame, m/s^2 (+9.80665 on +y when still);\n"
          "#   host_arrival_ns: pcap time of the first report that carried the sample, -1 if none;\n"
          "#   gyro_cal/acc_cal: what value = raw*full_scale/32768*scale - bias (then the\n"
          "#     headset remap) gives before rounding to counts: truth + residual bias + noise;\n"
          "#   gyro_bias: the residual gyro bias (random walk) inside gyro_cal, headset frame;\n"
          "#   raw_*: the counts on the wire, SENSOR frame (headset = (raw_x, -raw_y, -raw_z));\n"
          "#   saturated: HMD_SAMPLE_*_SATURATED bits (headset axes) where raw hit the int16 ends;\n"
          "#   host_event_ns: when the sample was taken, on the host clock (no USB delay);\n"
          "#   pos: the headset's position (its origin is the IMU) in the world, m; with q\n"
          "#     the headset->world pose. World: y up, origin on the floor under the neck pivot.\n"
          "# vsync: delivered 1 when a 0x25 report carried it (host_arrival_ns its pcap time),\n"
          "#   0 when that report was lost (host_arrival_ns -1).\n"
          "# station (with --light, before the rows of time): a Lighthouse 1.0 base station,\n"
          "#   index 0 the one whose sync comes first in each slot; pose station->world (the\n"
          "#   station looks along its -z, y up); id and factory calibration as its OOTX carries\n"
          "#   them; cal_applied 1: the angles follow lh_project with that calibration.\n"
          "# hit: a true sweep hit: mid_ticks = pulse start + length/2 (unwrapped ticks),\n"
          "#   angle_rad the true angle (lh_project's model and signs, calibration applied) of\n"
          "#   the sensor (index into the config's lighthouse_config) at that time.\n"
          "# reflection (with --reflections): a pulse on a sensor its sweep did not light, at\n"
          "#   an angle near a true hit's: no true angle; a solver has to refuse it.\n",
          f);
}

/* A config-read stream: all its records are built up front (a few dozen). */
typedef struct config_stream {
    synth_record *r;
    size_t count, next;
} config_stream;

static synth_record *config_add(config_stream *c) { return &c->r[c->count++]; }

/* GET_REPORT for report `id` as usbmon shows it: 'S' with the setup packet,
 * then 'C' with the same urb_id and the reply. */
static void config_get_report(config_stream *c, const synth_bus *b, int64_t *t_ns, uint8_t id,
                              const uint8_t reply[64])
{
    synth_record *s = config_add(c);
    memset(s, 0, sizeof *s);
    s->t_ns = *t_ns;
    s->h.urb_id = b->urb_ctrl;
    s->h.type = 'S';
    s->h.xfer = USBMON_XFER_CTRL;
    s->h.endpoint = 0x80;
    s->h.devnum = b->devnum;
    s->h.busnum = b->busnum;
    s->h.flag_setup = 0;
    s->h.flag_data = USBMON_FLAG_DATA_IN;
    s->h.status = USBMON_STATUS_INPROGRESS;
    s->h.length = 64;
    s->h.xfer_flags = USBMON_URB_DIR_IN;
    /* bmRequestType 0xa1 (class, interface, IN), GET_REPORT, wValue 0x03NN
     * (feature report NN), wIndex 0, wLength 64. */
    const uint8_t setup[8] = {0xa1, 0x01, id, 0x03, 0x00, 0x00, 0x40, 0x00};
    memcpy(s->h.setup, setup, 8);
    usbmon_set_time(&s->h, s->t_ns);

    synth_record *r = config_add(c);
    *r = *s;
    r->t_ns = *t_ns + 250000;
    memset(r->h.setup, 0, 8);
    r->h.type = 'C';
    r->h.flag_setup = USBMON_FLAG_SETUP_NONE;
    r->h.flag_data = 0;
    r->h.status = 0;
    r->h.len_cap = 64;
    memcpy(r->data, reply, 64);
    r->len = 64;
    usbmon_set_time(&r->h, r->t_ns);
    *t_ns = r->t_ns + 60000;
}

static int build_config(config_stream *c, uint64_t seed, const lh_sensor_model *model,
                        const synth_bus *b, int64_t t_ns, char *err, size_t errcap)
{
    char *json = synth_config_json_lighthouse(seed, model);
    if (!json) {
        snprintf(err, errcap, "config: out of memory");
        return -1;
    }
    uint8_t *reps = NULL;
    size_t n = 0;
    int rc = synth_config_reports(json, &reps, &n, err, errcap);
    free(json);
    if (rc) return -1;
    c->r = calloc(2 * (n + 2), sizeof *c->r);
    if (!c->r) {
        free(reps);
        snprintf(err, errcap, "config: out of memory");
        return -1;
    }
    uint8_t start[64] = {0x10};
    config_get_report(c, b, &t_ns, 0x10, start);
    for (size_t i = 0; i < n; i++) config_get_report(c, b, &t_ns, 0x11, reps + 64 * i);
    /* Ranges: gyro 250·2^1 = 500 °/s, accel 2·2^1 = 4 g. */
    uint8_t ranges[64] = {0x01, 1, 1};
    config_get_report(c, b, &t_ns, 0x01, ranges);
    free(reps);
    return 0;
}

static int write_record(pcap_writer *w, const synth_record *r, char *err, size_t errcap)
{
    uint8_t buf[USBMON_HDR_LEN_220 + 64];
    size_t n = usbmon_encode(&r->h, PCAP_LINKTYPE_USB_LINUX_MMAPPED, buf);
    memcpy(buf + n, r->data, r->len);
    return pcap_writer_write(w, r->t_ns, buf, (uint32_t)(n + r->len), err, errcap);
}

static int write_sidecar(const char *out_path, char *err, size_t errcap)
{
    char path[4096];
    snprintf(path, sizeof path, "%s.usbdevs", out_path);
    FILE *f = fopen(path, "w");
    if (!f) {
        snprintf(err, errcap, "%s: cannot create: %s", path, strerror(errno));
        return -1;
    }
    fprintf(f, "%d %d %d %d HMD\n", SYNTH_VID, SYNTH_PID, SYNTH_BUSNUM, SYNTH_DEVNUM);
    if (fclose(f)) {
        snprintf(err, errcap, "%s: write failed: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

/* Opens the truth CSV (NULL result with *f NULL when disabled). */
static int open_truth(const synth_options *opt, FILE **f, char **buf, char *err, size_t errcap)
{
    *f = NULL;
    *buf = NULL;
    char path[4096];
    if (opt->truth_path && !opt->truth_path[0]) return 0;
    if (opt->truth_path)
        snprintf(path, sizeof path, "%s", opt->truth_path);
    else
        snprintf(path, sizeof path, "%s.truth.csv", opt->out_path);
    *f = fopen(path, "w");
    if (!*f) {
        snprintf(err, errcap, "%s: cannot create: %s", path, strerror(errno));
        return -1;
    }
    *buf = malloc(1u << 20);
    if (*buf) setvbuf(*f, *buf, _IOFBF, 1u << 20);
    synth_truth_header(*f);
    return 0;
}

int synth_write_capture(const synth_options *opt, synth_summary *summary, char *err,
                        size_t errcap)
{
    if (!opt || !opt->out_path || !opt->out_path[0]) {
        snprintf(err, errcap, "no output file given");
        return -1;
    }
    if (opt->augment_path) return synth_augment_capture(opt, summary, err, errcap);
    double seconds = opt->seconds > 0 ? opt->seconds : 10.0;
    if (seconds > 86400.0) {
        snprintf(err, errcap, "--seconds %g is more than a day", seconds);
        return -1;
    }
    if ((unsigned)opt->profile >= SYNTH_PROFILE_COUNT) {
        snprintf(err, errcap, "unknown profile %d", (int)opt->profile);
        return -1;
    }

    /* Clock: seeded start, tick counter that wraps 4.5-5.5 s after the first
     * sample, a device clock 15-25 ppm off the host's. */
    synth_rng crng;
    synth_rng_seed(&crng, opt->seed, 0x636c6f636bull /* "clock" */);
    int64_t t0_ns = CAPTURE_EPOCH_S * 1000000000LL +
                    (int64_t)(synth_rng_u64(&crng) % (1000000ull * 1000000000ull));
    uint64_t tick0 =
        (1ull << 32) - (uint64_t)llround((4.5 + synth_rng_uniform(&crng)) * SYNTH_TICK_HZ);
    synth_clock clock;
    clock.skew_ppm = 15.0 + 10.0 * synth_rng_uniform(&crng);
    clock.offset_ns = 0;
    clock.offset_ns = t0_ns + IMU_AT_NS - synth_clock_host_ns(&clock, tick0);
    uint64_t vsync_phase = (uint64_t)(synth_rng_uniform(&crng) * SYNTH_TICK_HZ / SYNTH_REFRESH_HZ);

    synth_bus bus = {SYNTH_BUSNUM, SYNTH_DEVNUM, 0xffff8cd59edb3140ull, 0xffff8cd59edb3680ull,
                     0xffff8cd59edb3c80ull};

    config_stream cfg = {0};
    synth_imu_stream *imu = NULL;
    synth_vsync_stream *vs = NULL;
    synth_light *light = NULL;
    lh_sensor_model model;
    synth_light_model(&model);
    FILE *truth = NULL;
    char *truth_buf = NULL;
    pcap_writer w = {0};
    int rc = -1;

    if (build_config(&cfg, opt->seed, opt->light ? &model : NULL, &bus, t0_ns + CONFIG_AT_NS, err,
                     errcap))
        goto out;
    if (open_truth(opt, &truth, &truth_buf, err, errcap)) goto out;
    if (truth) fprintf(truth, "clock,%" PRId64 ",%.9f\n", clock.offset_ns, clock.skew_ppm);
    imu = malloc(sizeof *imu);
    vs = malloc(sizeof *vs);
    if (!imu || !vs) {
        snprintf(err, errcap, "out of memory");
        goto out;
    }
    synth_imu_stream_init(imu, opt->seed, opt->profile, seconds, &clock, tick0, &bus, opt->clean,
                          !opt->noiseless, t0_ns + SUBMIT_AT_NS, truth);
    uint64_t last_ticks =
        tick0 + (uint64_t)llround((double)(imu->n_samples - 1) * SYNTH_IMU_PERIOD_TICKS);
    synth_vsync_stream_init(vs, opt->seed, &clock, &bus, tick0 + vsync_phase, last_ticks,
                            opt->clean, t0_ns + SUBMIT_AT_NS + 8000, truth);
    if (opt->light) {
        light = malloc(sizeof *light);
        if (!light) {
            snprintf(err, errcap, "out of memory");
            goto out;
        }
        /* light from 50 ms after the first IMU sample, at a seeded phase */
        uint64_t first = tick0 + 2400000 + (uint64_t)(synth_rng_uniform(&crng) * SYNTH_LH_SLOT_TICKS);
        synth_light_init(light, opt->seed, opt->profile, tick0, first, last_ticks, opt->clean,
                         opt->reflections, truth);
        vs->light = light;
    }
    if (pcap_writer_open(&w, opt->out_path, PCAP_LINKTYPE_USB_LINUX_MMAPPED, 1, err, errcap))
        goto out;

    for (;;) {
        while (!imu->fifo.count && !imu->done) synth_imu_stream_step(imu);
        while (!vs->fifo.count && !vs->done) synth_vsync_stream_step(vs);
        const synth_record *a = cfg.next < cfg.count ? &cfg.r[cfg.next] : NULL;
        const synth_record *b = synth_fifo_peek(&imu->fifo);
        const synth_record *c = synth_fifo_peek(&vs->fifo);
        /* Ties go config, IMU, vsync: a fixed order keeps output stable. */
        const synth_record *best = a;
        if (b && (!best || b->t_ns < best->t_ns)) best = b;
        if (c && (!best || c->t_ns < best->t_ns)) best = c;
        if (!best) break;
        if (write_record(&w, best, err, errcap)) goto out;
        if (best == a)
            cfg.next++;
        else if (best == b)
            synth_fifo_pop(&imu->fifo);
        else
            synth_fifo_pop(&vs->fifo);
    }
    if (summary) {
        memset(summary, 0, sizeof *summary);
        summary->records = w.records;
        summary->imu_samples = imu->n_samples;
        summary->imu_reports = imu->reports;
        summary->imu_reports_dropped = imu->dropped_reports;
        summary->imu_gaps = imu->gaps;
        summary->imu_bursts = imu->bursts;
        summary->vsyncs = vs->index;
        summary->vsyncs_dropped = vs->dropped;
        summary->vsync_first_delivered = vs->first_delivered;
        summary->vsync_last_delivered = vs->last_delivered;
        summary->light_pulses = vs->pulses;
        summary->wrap_at_s = (double)((1ull << 32) - tick0) / SYNTH_TICK_HZ;
        summary->clock_offset_ns = clock.offset_ns;
        summary->clock_skew_ppm = clock.skew_ppm;
        if (light) {
            summary->light_syncs = light->syncs;
            summary->light_hits = light->hits;
            summary->light_extra = light->extra_pulses;
            summary->light_reports = vs->light_reports;
            summary->light_reports_dropped = vs->light_dropped;
        }
    }
    rc = 0;
out:
    char cerr[512];
    if (pcap_writer_close(&w, cerr, sizeof cerr) && rc == 0) {
        snprintf(err, errcap, "%s", cerr);
        rc = -1;
    }
    if (truth && fclose(truth) && rc == 0) {
        snprintf(err, errcap, "truth: write failed: %s", strerror(errno));
        rc = -1;
    }
    free(truth_buf);
    free(cfg.r);
    free(imu);
    free(vs);
    free(light);
    if (rc == 0 && !opt->no_sidecar) rc = write_sidecar(opt->out_path, err, errcap);
    return rc;
}
