/*
 * Live backend: hidapi on hidraw. The headset is several HID interfaces (and
 * on the Vive a second USB device, the mainboard); they are opened together
 * and their input reports merged into one stream, each stamped on arrival.
 *
 * hid_init() is idempotent and hidapi's state is process-wide, so close does
 * not call hid_exit(): another transport (or the application) may still have
 * devices open.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <wchar.h>

#include <hidapi/hidapi.h>

#include "transport/transport.h"

#define HANDLES_MAX 8
#define SLICE_MS 2 /* how long the IMU read blocks before the others are polled */

typedef struct live_transport {
    transport base;
    hid_device *h[HANDLES_MAX];
    int n;
    int imu;                 /* handle of interface 0: IMU and config */
    unsigned next;           /* round robin over the other handles */
} live_transport;

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* Serial numbers are ASCII in practice; anything else shows as '?'. */
static void narrow(const wchar_t *w, char *out, size_t cap)
{
    size_t i = 0;
    for (; w && w[i] && i + 1 < cap; i++)
        out[i] = w[i] > 0 && w[i] < 128 ? (char)w[i] : '?';
    out[i] = '\0';
}

static const char *hid_message(hid_device *h, char *buf, size_t cap)
{
    narrow(hid_error(h), buf, cap);
    if (!buf[0])
        snprintf(buf, cap, "unknown hidapi error");
    return buf;
}

static hmd_result lost(live_transport *l, hid_device *h)
{
    char m[200];
    snprintf(l->base.error, sizeof l->base.error, "%s: device lost (%s)", l->base.name,
             hid_message(h, m, sizeof m));
    return HMD_ERROR_DEVICE_LOST;
}

static hmd_result deliver(live_transport *l, const uint8_t *rep, int n, uint8_t *buf, size_t cap,
                          size_t *len_out, int64_t *arrival_ns)
{
    if ((size_t)n > cap) {
        snprintf(l->base.error, sizeof l->base.error,
                 "%s: report 0x%02x of %d bytes does not fit the %zu-byte buffer", l->base.name,
                 rep[0], n, cap);
        return HMD_ERROR_SIZE_INSUFFICIENT;
    }
    memcpy(buf, rep, (size_t)n);
    if (len_out)
        *len_out = (size_t)n;
    if (arrival_ns)
        *arrival_ns = now_ns();
    return HMD_SUCCESS;
}

static hmd_result live_read_input(transport *t, int timeout_ms, uint8_t *buf, size_t cap,
                                  size_t *len_out, int64_t *arrival_ns)
{
    live_transport *l = (live_transport *)t;
    /* One byte more than any report of interest, so a longer one is seen, not cut. */
    uint8_t rep[TRANSPORT_REPORT_MAX + 1];
    int64_t deadline = timeout_ms < 0 ? INT64_MAX : now_ns() + (int64_t)timeout_ms * 1000000;
    for (;;) {
        for (int k = 0; k < l->n; k++) {
            int i = (int)((l->next + (unsigned)k) % (unsigned)l->n);
            if (i == l->imu)
                continue;
            int n = hid_read(l->h[i], rep, sizeof rep);
            if (n < 0)
                return lost(l, l->h[i]);
            if (n > 0) {
                l->next = (unsigned)i + 1;
                return deliver(l, rep, n, buf, cap, len_out, arrival_ns);
            }
        }
        int64_t left_ms = (deadline - now_ns()) / 1000000;
        int slice = left_ms <= 0 ? 0 : left_ms < SLICE_MS ? (int)left_ms : SLICE_MS;
        int n = hid_read_timeout(l->h[l->imu], rep, sizeof rep, slice);
        if (n < 0)
            return lost(l, l->h[l->imu]);
        if (n > 0)
            return deliver(l, rep, n, buf, cap, len_out, arrival_ns);
        if (now_ns() >= deadline)
            return HMD_TIMEOUT;
    }
}

static hmd_result live_get_feature(transport *t, uint8_t id, uint8_t *buf, size_t cap,
                                   size_t *len_out)
{
    live_transport *l = (live_transport *)t;
    if (cap < 2)
        return HMD_ERROR_INVALID_ARGUMENT;
    buf[0] = id;
    int n = hid_get_feature_report(l->h[l->imu], buf, cap);
    if (n < 0) {
        char m[200];
        snprintf(t->error, sizeof t->error, "%s: GET_FEATURE 0x%02x failed (%s)", t->name, id,
                 hid_message(l->h[l->imu], m, sizeof m));
        return HMD_ERROR_IO;
    }
    *len_out = (size_t)n;
    return HMD_SUCCESS;
}

static hmd_result live_send_feature(transport *t, const uint8_t *buf, size_t len)
{
    live_transport *l = (live_transport *)t;
    if (hid_send_feature_report(l->h[l->imu], buf, len) < 0) {
        char m[200];
        snprintf(t->error, sizeof t->error, "%s: SET_FEATURE 0x%02x failed (%s)", t->name,
                 len ? buf[0] : 0, hid_message(l->h[l->imu], m, sizeof m));
        return HMD_ERROR_IO;
    }
    return HMD_SUCCESS;
}

static void live_close(transport *t)
{
    live_transport *l = (live_transport *)t;
    for (int i = 0; i < l->n; i++)
        hid_close(l->h[i]);
    free(l);
}

static const transport_ops live_ops = {
    .read_input = live_read_input,
    .get_feature = live_get_feature,
    .send_feature = live_send_feature,
    .close = live_close,
};

static int add_handle(live_transport *l, const char *path)
{
    if (l->n == HANDLES_MAX)
        return 0;
    hid_device *h = hid_open_path(path);
    if (!h)
        return -1;
    hid_set_nonblocking(h, 1);
    l->h[l->n++] = h;
    return 0;
}

/* All interfaces of the first sensors device (of that serial, if given). */
static hmd_result open_sensors(live_transport *l, const char *serial, char *err)
{
    for (size_t k = 0; k < transport_usb_id_count; k++) {
        const transport_usb_id *id = &transport_usb_ids[k];
        if (id->role != TRANSPORT_ROLE_SENSORS)
            continue;
        struct hid_device_info *list = hid_enumerate(id->vid, id->pid);
        char want[128] = "";
        for (struct hid_device_info *d = list; d && !want[0]; d = d->next) {
            char s[128];
            narrow(d->serial_number, s, sizeof s);
            if (!serial || !strcmp(s, serial))
                snprintf(want, sizeof want, "%s", s[0] ? s : "(none)");
        }
        for (struct hid_device_info *d = list; d && want[0]; d = d->next) {
            char s[128];
            narrow(d->serial_number, s, sizeof s);
            if (strcmp(s[0] ? s : "(none)", want))
                continue;
            if (add_handle(l, d->path)) {
                snprintf(err, TRANSPORT_ERROR_MAX,
                         "%s: cannot open %04x:%04x (permissions? see tools/70-hmd.rules)",
                         d->path, id->vid, id->pid);
                hid_free_enumeration(list);
                return HMD_ERROR_IO;
            }
            if (d->interface_number == 0 || l->n == 1) {
                l->imu = l->n - 1;
                snprintf(l->base.name, sizeof l->base.name, "%s", d->path);
            }
            l->base.usb_vid = id->vid;
            l->base.usb_pid = id->pid;
        }
        hid_free_enumeration(list);
        if (l->n)
            return HMD_SUCCESS;
    }
    size_t o = (size_t)snprintf(err, TRANSPORT_ERROR_MAX, "no headset found (looked for");
    const char *sep = " ";
    for (size_t k = 0; k < transport_usb_id_count && o < TRANSPORT_ERROR_MAX; k++) {
        if (transport_usb_ids[k].role != TRANSPORT_ROLE_SENSORS)
            continue;
        o += (size_t)snprintf(err + o, TRANSPORT_ERROR_MAX - o, "%s%04x:%04x", sep,
                              transport_usb_ids[k].vid, transport_usb_ids[k].pid);
        sep = ", ";
    }
    if (o < TRANSPORT_ERROR_MAX)
        snprintf(err + o, TRANSPORT_ERROR_MAX - o, "%s%s)", serial ? " with serial " : "",
                 serial ? serial : "");
    return HMD_ERROR_NO_HEADSET;
}

/* The mainboard is optional (the Index has none); its status reports join
 * the stream when it is there. */
static void open_mainboard(live_transport *l)
{
    for (size_t k = 0; k < transport_usb_id_count; k++) {
        const transport_usb_id *id = &transport_usb_ids[k];
        if (id->role != TRANSPORT_ROLE_MAINBOARD)
            continue;
        struct hid_device_info *list = hid_enumerate(id->vid, id->pid);
        int opened = 0;
        for (struct hid_device_info *d = list; d; d = d->next)
            opened |= add_handle(l, d->path) == 0;
        hid_free_enumeration(list);
        if (opened)
            return;
    }
}

hmd_result transport_open_live(const transport_open_info *info, transport **out, char *err)
{
    if (!out || !err)
        return HMD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    err[0] = '\0';
    /* Without hidraw/udev (a container, a build machine) there is simply no
     * headset to be had: say so rather than report an I/O failure. */
    if (hid_init() != 0) {
        char m[200];
        snprintf(err, TRANSPORT_ERROR_MAX, "no headset found (hidapi cannot start: %s)",
                 hid_message(NULL, m, sizeof m));
        return HMD_ERROR_NO_HEADSET;
    }
    live_transport *l = calloc(1, sizeof *l);
    if (!l) {
        snprintf(err, TRANSPORT_ERROR_MAX, "live: out of memory");
        return HMD_ERROR_OUT_OF_MEMORY;
    }
    l->base.ops = &live_ops;
    hmd_result res = open_sensors(l, info ? info->serial : NULL, err);
    if (res) {
        live_close(&l->base);
        return res;
    }
    open_mainboard(l);
    *out = &l->base;
    return HMD_SUCCESS;
}
