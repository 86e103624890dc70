/*
 * synth: writes a synthetic capture of a Vive headset (28de:2000) as
 * usbmon pcap, with its ground truth, so the whole stack can be tested
 * without a headset and against known answers.
 *
 * The capture (linktype 220, nanosecond pcap) holds, in time order: the
 * config read at t≈0.1 s (GET_REPORT 0x10, 0x11… until len 0, then 0x01
 * ranges), then from t≈0.15 s IMU reports 0x20 on ep 0x81 and panel vsync
 * reports 0x25 on ep 0x82. Faults a driver must survive are part of it:
 * USB delays and bursts, lost reports (singles, which the ring covers, and
 * runs that lose samples), the u32 tick wrap at ~5 s, gyro saturation on
 * fast turns, light pulses in 0x25 reports. Everything is a function of the
 * seed: the same options give the same bytes.
 *
 * Beside OUT it writes OUT.usbdevs ("10462 8192 1 5 HMD") and, unless
 * disabled, the truth CSV (format in the file's '#' header lines and in
 * synth_truth_header()).
 */
#ifndef HMD_TOOLS_SYNTH_H
#define HMD_TOOLS_SYNTH_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "synth_motion.h"

#define SYNTH_VID 0x28de
#define SYNTH_PID 0x2000
#define SYNTH_BUSNUM 1
#define SYNTH_DEVNUM 5

typedef struct synth_options {
    uint64_t seed;
    synth_profile profile;      /* zero: still */
    double seconds;             /* of IMU data; zero: 10 */
    const char *out_path;       /* required */
    const char *truth_path;     /* NULL: OUT.truth.csv; "": none */
    const char *augment_path;   /* non-NULL: add vsyncs to this real capture instead */
    int clean;                  /* 1: no drops, bursts, jitter, pulses; fixed delay */
    int noiseless;              /* 1: no sensor noise or bias walk (exact truth) */
    int no_sidecar;             /* 1: no OUT.usbdevs (OUT has no directory to put it in) */
    int light;                  /* 1: two LH1 base stations light the headset (synth_light.h);
                                 * the config gains its lighthouse_config */
    int reflections;            /* with light: extra pulses (reflections, strays) */
} synth_options;

/* What a synthesis did, for the CLI's summary and for tests. */
typedef struct synth_summary {
    uint64_t records;
    uint64_t imu_samples, imu_reports, imu_reports_dropped, imu_gaps, imu_bursts;
    uint64_t vsyncs, vsyncs_dropped, light_pulses;
    uint64_t vsync_first_delivered, vsync_last_delivered; /* indices of the first and last
                                                           vsyncs that reached the wire */
    double wrap_at_s;           /* when the u32 tick counter wraps, from sample 0 */
    int64_t clock_offset_ns;
    double clock_skew_ppm;
    uint64_t light_syncs, light_hits, light_extra, light_reports, light_reports_dropped;
} synth_summary;

/* Writes the capture (or the augmented copy). 0 on success; -1 with a
 * message in err. summary may be NULL. */
int synth_write_capture(const synth_options *opt, synth_summary *summary, char *err,
                        size_t errcap);

/* The '#' lines that open a truth CSV. */
void synth_truth_header(FILE *f);

/* Adds vsyncs to a real capture (synth_augment.c). */
int synth_augment_capture(const synth_options *opt, synth_summary *summary, char *err,
                          size_t errcap);

#endif
