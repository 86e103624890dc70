/*
 * vive_lightcap_lh2: the bytes of Lighthouse 2.0 light -> lh2_event.
 *
 * Two sources, one event form (lighthouse/lh2_decode.h turns events into
 * angles):
 *
 * 1. The Index's report 0x28 on its lightcap endpoint (64 bytes; layout
 *    worked out from index_lh2_cal.pcap.gz and libsurvive's driver_vive.c,
 *    and checked against libsurvive's decode of that file):
 *      0 u8 id 0x28   1 u8 n (bytes used)   2.. n bytes of entries, in order:
 *      - a channel byte, bit 0 set: cccc_0k01 (c: channel of the entries
 *        that follow, k: the receiver saw two stations on one channel).
 *        With bit 1 or 3 set it is an entry of unknown meaning: the rest of
 *        the report is skipped, counted. (index_lh2_cal holds 4,918 channel
 *        bytes, all cccc_0001, and 1,978 syncs, all with xxxx = 0.)
 *      - a 32-bit little-endian word, bit 0 clear:
 *        bit 1 clear, a sync:  xxxx g o t24 00  (t24: 24-bit 48 MHz time,
 *                              o: OOTX data bit, g: the 'gen' bit)
 *        bit 1 set, a sweep:   sssss t24 h 10   (s: report sensor id,
 *                              h: the hit is half a tick later, 96 MHz)
 *    A 24-bit time wraps every 0.35 s: it is unwrapped against the device's
 *    newest IMU sample (its tick unwrapper), as the two share one clock.
 * 2. A libsurvive recording's W / B / Y line, as the .rec replay delivers it
 *    (TRANSPORT_REPORT_REC_LIGHT, transport.h): 32-bit times, sensors
 *    already model indices.
 *
 * Errors: HMD_ERROR_BAD_REPORT for a wrong id or length, a used-byte count
 * past the report, or a word cut by it; the whole report is then rejected
 * (no events), so a damaged report never yields half its hits. A word
 * before any channel byte is skipped and counted.
 * Thread rules: none (pure functions over caller-owned buffers).
 */
#ifndef HMD_VIVE_LIGHTCAP_LH2_H
#define HMD_VIVE_LIGHTCAP_LH2_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"
#include "lighthouse/lh2_decode.h"
#include "transport/transport.h"
#include "vive/vive_reports.h"

#define VIVE_LH2_REPORT_LEN 64

/* Until the host asks for it, an Index among LH2 stations sends its light as
 * 0x27 (a layout neither libsurvive nor libhmd decodes), not 0x28. The
 * request is two feature reports, 0x04 {04 01 00 00 00} (raw mode 1) and
 * 0x07 {07 03 00 00 00}: what libsurvive sends on the first 0x27, and what
 * index_lh2_cal's host sent 0.2 s in, after which only 0x28 came. Sent on a
 * replay they are accepted and dropped. Returns the first failure. */
#define VIVE_REPORT_LIGHTCAP_LH2_DEFAULT 0x27
hmd_result vive_lh2_request_raw_mode(transport *t);
#define VIVE_LH2_EVENTS_MAX 16 /* 62 bytes hold at most 15 words */

typedef struct vive_lh2_report {
    lh2_event ev[VIVE_LH2_EVENTS_MAX];
    int count;
    int unknown;      /* 1: an entry of unknown meaning ended the parse */
    int no_channel;   /* words before any channel byte, skipped */
    int conflict;     /* channel bytes with the two-stations flag */
    const char *why;  /* on HMD_ERROR_BAD_REPORT: what was wrong */
} vive_lh2_report;

/* imu: the device's IMU tick unwrapper (its newest sample: raw and
 * unwrapped ticks); NULL or not started: times are taken as they are. */
hmd_result vive_decode_lightcap_lh2(const uint8_t *buf, size_t len, const vive_tick_unwrap *imu,
                                    vive_lh2_report *out);

/* One TRANSPORT_REPORT_REC_LIGHT report -> one event (B lines become ANGLE
 * events). HMD_ERROR_BAD_REPORT for a wrong id, length or op. */
hmd_result vive_decode_rec_light(const uint8_t *buf, size_t len, const vive_tick_unwrap *imu,
                                 lh2_event *out);

#endif
