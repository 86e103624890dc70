/*
 * transport: "a HID device", the only I/O in libhmd.
 *
 * One interface, several backends: live (hidapi on hidraw) and replay
 * (usbmon pcap/pcapng through libpcap, libsurvive .rec). The protocol code
 * above (driver/vive) cannot tell them apart: a replay answers GET_FEATURE
 * from the control transfers it captured, in capture order, exactly as the
 * headset answered them.
 *
 * A headset has several HID interfaces (IMU + config, light capture, and on
 * the Vive a separate mainboard device). A transport merges their input
 * reports into one stream; the report id (0x20, 0x25, 0x28, 0x03) tells them
 * apart. Feature reports go to the IMU/config interface.
 *
 * Units: arrival times are CLOCK_MONOTONIC ns. A replay maps capture time onto
 * host time: host_ns = base_ns + (capture_ns - first_capture_ns), base_ns taken
 * at open. With HMD_PACING_REALTIME the read sleeps until that host time.
 *
 * Errors: every call returns an hmd_result; on error `error` holds a message
 * that names the file and record ("f.pcap: record 12 is truncated ...").
 * Thread rules: one thread at a time per transport.
 */
#ifndef HMD_TRANSPORT_H
#define HMD_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"

#define TRANSPORT_ERROR_MAX 512
#define TRANSPORT_REPORT_MAX 1024 /* no HID report of interest is longer */

/* A libsurvive recording's light line (W raw hit, B decoded angle, Y sync),
 * as the .rec replay delivers it: an id no device sends, one line per
 * report, fields little-endian (vive_lightcap_lh2.h decodes it):
 *   0 u8 id   1 u8 op 'W' | 'B' | 'Y'   2 u8 channel   3 u8 sensor (W, B)
 *   4 u32 ticks (the device's 32-bit timecode)
 *   8 u8 flag (W: half-tick bit, B: plane, Y: OOTX bit)   9 u8 gen (Y)
 *   10 u16 0   12 f64 angle (B; IEEE 754 bits)
 * The replay turns its `i` lines into 0x20 reports; light has no HID form a
 * .rec could be turned back into (libsurvive records mapped sensor ids and
 * 32-bit times, the wire carries raw ids and 24-bit ones), hence this one. */
#define TRANSPORT_REPORT_REC_LIGHT 0xf1
#define TRANSPORT_REPORT_REC_LIGHT_LEN 20

typedef struct transport transport;

typedef struct transport_ops {
    /* Next input report: HMD_SUCCESS, HMD_TIMEOUT, HMD_END_OF_STREAM (replay)
     * or an error (HMD_ERROR_DEVICE_LOST for an unplugged live device).
     * *len_out is the report's length including its id byte; a report longer
     * than cap is an error, never a silent cut. */
    hmd_result (*read_input)(transport *t, int timeout_ms, uint8_t *buf, size_t cap,
                             size_t *len_out, int64_t *arrival_ns);
    /* GET_FEATURE: buf[0] = report id on return; *len_out bytes valid.
     * Replay: the next captured reply for that id; HMD_ERROR_CONFIG_INCOMPLETE
     * style callers see HMD_ERROR_UNSUPPORTED when none was captured. */
    hmd_result (*get_feature)(transport *t, uint8_t report_id, uint8_t *buf, size_t cap,
                              size_t *len_out);
    /* SET_FEATURE (buf[0] = report id). Replay accepts and discards. */
    hmd_result (*send_feature)(transport *t, const uint8_t *buf, size_t len);
    void (*close)(transport *t);
} transport_ops;

struct transport {
    const transport_ops *ops;
    char name[256];           /* path of the capture, or hidraw path */
    uint64_t record;          /* replay: 1-based index of the record last read */
    double progress;          /* replay: share of the file consumed, 0..1 (for progress bars) */
    uint16_t usb_vid, usb_pid;/* of the IMU interface, 0 when unknown */
    int usb_bus, usb_devnum;  /* 0 when unknown */
    char error[TRANSPORT_ERROR_MAX];
    /* replay, real-time pacing: capture gaps over TRANSPORT_REPLAY_GAP_MAX_NS
     * are not slept but skipped (the clock moves on by what was skipped). */
    uint64_t pacing_gaps_skipped;
    int64_t pacing_skipped_ns;
};

typedef struct transport_open_info {
    const char *path;         /* replay: capture; live: NULL */
    const void *data;         /* replay: not NULL = read these size bytes instead of */
    size_t size;              /* the file; path only names them (fuzzers, tests) */
    const char *serial;       /* live: NULL = first headset */
    hmd_pacing pacing;
    int usb_bus, usb_devnum;  /* 0 = auto (sidecar, then traffic) */
} transport_open_info;

/* Opens a capture by content (pcap, pcapng, .rec; gzip or plain).
 * On failure *out is NULL and err (TRANSPORT_ERROR_MAX) holds the message. */
hmd_result transport_open_replay(const transport_open_info *info, transport **out, char *err);
/* Opens the first headset of the VID:PID table (or the given serial) live. */
hmd_result transport_open_live(const transport_open_info *info, transport **out, char *err);

static inline hmd_result transport_read_input(transport *t, int timeout_ms, uint8_t *buf,
                                              size_t cap, size_t *len_out, int64_t *arrival_ns)
{
    return t->ops->read_input(t, timeout_ms, buf, cap, len_out, arrival_ns);
}
static inline hmd_result transport_get_feature(transport *t, uint8_t id, uint8_t *buf,
                                               size_t cap, size_t *len_out)
{
    return t->ops->get_feature(t, id, buf, cap, len_out);
}
static inline hmd_result transport_send_feature(transport *t, const uint8_t *buf, size_t len)
{
    return t->ops->send_feature(t, buf, len);
}
static inline void transport_close(transport *t)
{
    if (t)
        t->ops->close(t);
}

/* The VID:PID table of PROTOCOL.md section 1. */
typedef enum transport_role {
    TRANSPORT_ROLE_SENSORS,   /* IMU + config (+ light capture) */
    TRANSPORT_ROLE_MAINBOARD, /* status 0x03 */
    TRANSPORT_ROLE_IGNORE     /* watchman dongles */
} transport_role;

typedef struct transport_usb_id {
    uint16_t vid, pid;
    transport_role role;
    const char *what;
} transport_usb_id;

extern const transport_usb_id transport_usb_ids[];
extern const size_t transport_usb_id_count;
/* NULL when vid:pid is not in the table. */
const transport_usb_id *transport_usb_id_find(uint16_t vid, uint16_t pid);

#endif
