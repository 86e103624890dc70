/*
 * vive_imu: the 0x20 IMU report and the 48 MHz tick counter (PROTOCOL.md 2).
 *
 * Each report carries a ring of three samples: the newest and the two before
 * it, in slot order that rotates. Most samples therefore arrive three times;
 * this file turns the stream of rings back into a stream of unique samples,
 * oldest first, and counts what it could not deliver.
 */
#include "vive/vive_reports.h"

#define VIVE_IMU_SLOTS 3
#define VIVE_IMU_SLOT_LEN 17
/* A report whose newest seq trails last_seq by more than this is not a ring
 * repeat (the ring only ever reaches two samples back) but the stream going
 * backwards: its samples count as stale, not duplicates. One sample of slack
 * beyond the ring tolerates a report delivered slightly out of order. */
#define VIVE_IMU_STALE_AFTER 3
/* This many stale reports in a row means the sequence restarted (device
 * reset): the next report is taken as a fresh start instead of dropping data
 * until the counter catches up with the old last_seq (up to 127 ms). */
#define VIVE_IMU_RESYNC_REPORTS 3
/* The window in which the next report confirms the first (vive_reports.h). */
#define VIVE_IMU_CONFIRM_SEQ 32
#define VIVE_IMU_CONFIRM_TICKS 4800000u /* 0.1 s at 48 MHz */

/*
 * Every step is taken as forward, modulo 2^32: (uint32_t)(ticks - last) is
 * added to the 64-bit count, and a numerically smaller value than the last is
 * counted as one wrap. This is right for the counter's natural wrap every
 * 89.48 s. It cannot tell a wrap from a device reset (ticks jumping back to
 * near 0): a reset reads as a forward jump of up to 89 s. Detecting resets
 * needs context this function lacks (host arrival time, seq), so it is the
 * caller's job; a reordered report would look the same and never happens on
 * one HID interrupt endpoint.
 */
uint64_t vive_tick_unwrap_push(vive_tick_unwrap *u, uint32_t ticks)
{
    if (!u->started) {
        u->started = 1;
        u->last = ticks;
        u->value = ticks;
        return u->value;
    }
    if (ticks < u->last)
        u->wraps++;
    u->value += (uint32_t)(ticks - u->last);
    u->last = ticks;
    return u->value;
}

static void vive_imu_read_slot(const uint8_t *p, vive_raw_sample *s)
{
    for (int i = 0; i < 3; i++) {
        s->acc[i] = (int16_t)vive_le16(p + 2 * i);
        s->gyro[i] = (int16_t)vive_le16(p + 6 + 2 * i);
    }
    s->ticks = vive_le32(p + 12);
    s->seq = p[16];
}

/* Position of seq relative to ref on the 8-bit circle: -128..127. */
static int vive_seq_diff(uint8_t seq, uint8_t ref)
{
    return (int8_t)(uint8_t)(seq - ref);
}

/* Sorts the ring oldest first by seq relative to ref, so the order is a total
 * order on plain ints (a pairwise int8 comparison is not transitive); key[i]
 * is then slot[i]'s position relative to ref. */
static void vive_imu_order(vive_raw_sample slot[VIVE_IMU_SLOTS], int key[VIVE_IMU_SLOTS], uint8_t ref)
{
    for (int i = 0; i < VIVE_IMU_SLOTS; i++)
        key[i] = vive_seq_diff(slot[i].seq, ref);
    for (int i = 1; i < VIVE_IMU_SLOTS; i++) { /* insertion sort */
        vive_raw_sample s = slot[i];
        int k = key[i], j = i - 1;
        for (; j >= 0 && key[j] > k; j--) {
            slot[j + 1] = slot[j];
            key[j + 1] = key[j];
        }
        slot[j + 1] = s;
        key[j + 1] = k;
    }
}

hmd_result vive_decode_imu(vive_imu_state *st, const uint8_t *buf, size_t len,
                           vive_raw_sample out[3], int *count_out)
{
    if (!st || !out || !count_out)
        return HMD_ERROR_INVALID_ARGUMENT;
    *count_out = 0;
    if (!buf || len != VIVE_REPORT_IMU_LEN || buf[0] != VIVE_REPORT_IMU)
        return HMD_ERROR_BAD_REPORT;

    vive_raw_sample slot[VIVE_IMU_SLOTS];
    for (int i = 0; i < VIVE_IMU_SLOTS; i++)
        vive_imu_read_slot(buf + 1 + VIVE_IMU_SLOT_LEN * i, &slot[i]);

    /* Before the first report the reference is slot 0. */
    int key[VIVE_IMU_SLOTS];
    vive_imu_order(slot, key, st->started ? st->last_seq : slot[0].seq);

    if (st->started && !st->confirmed) {
        const vive_raw_sample *newest = &slot[VIVE_IMU_SLOTS - 1];
        int d = key[VIVE_IMU_SLOTS - 1];
        int64_t step = (int32_t)(newest->ticks - st->first_ticks);
        if (d >= -VIVE_IMU_STALE_AFTER && d <= VIVE_IMU_CONFIRM_SEQ &&
            step >= -(int64_t)VIVE_IMU_CONFIRM_TICKS && step <= VIVE_IMU_CONFIRM_TICKS) {
            st->confirmed = 1;
        } else {
            st->stale_first++; /* disowned: this report is the candidate now */
            st->started = 0;
            vive_imu_order(slot, key, slot[0].seq);
        }
    }
    if (st->started && key[VIVE_IMU_SLOTS - 1] < -VIVE_IMU_STALE_AFTER) {
        if (++st->stale_run < VIVE_IMU_RESYNC_REPORTS) {
            st->stale += VIVE_IMU_SLOTS;
            return HMD_SUCCESS;
        }
        st->started = 0; /* sequence restarted: take this report as the first */
        vive_imu_order(slot, key, slot[0].seq);
    }
    st->stale_run = 0;
    if (!st->started && !st->confirmed)
        st->first_ticks = slot[VIVE_IMU_SLOTS - 1].ticks; /* a candidate */

    int n = 0;
    int have_cur = st->started;
    uint8_t cur = st->last_seq;
    for (int i = 0; i < VIVE_IMU_SLOTS; i++) {
        if (have_cur) {
            int d = vive_seq_diff(slot[i].seq, cur);
            if (d <= 0) { /* already delivered (or a repeat inside this ring) */
                st->duplicates++;
                continue;
            }
            if (d > 1) { /* samples between cur and this one never arrived */
                st->lost += (uint64_t)(d - 1);
                st->gaps++;
            }
        }
        out[n++] = slot[i];
        cur = slot[i].seq;
        have_cur = 1;
    }
    st->started = 1;
    st->last_seq = cur;
    *count_out = n;
    return HMD_SUCCESS;
}
