/*
 * lh_ootx: a base station's OOTX frames, reassembled from its data bits,
 * and the Lighthouse 1.0 payload decoded into lh_station_info.
 *
 * Framing (PROTOCOL.md 8; the same for LH1 and LH2, so lh_ootx_push_bit is
 * generation-neutral: an LH2 decoder feeds its bits here exactly as the LH1
 * decoder feeds one bit per sync):
 *   preamble   17 zeros, then a one
 *   length     16 bits: payload bytes, little-endian (first byte sent is
 *              the low byte), then a stuffing 1
 *   payload    length bytes padded to an even count, sent as 16-bit words,
 *              most significant bit first, a stuffing 1 after every word
 *   crc        CRC-32 (zlib's) of the payload bytes (not the padding), 4
 *              bytes little-endian in stream order, stuffing after each word
 * The stuffing bit is what makes the preamble unique: inside a frame no more
 * than 16 zeros can follow each other. A stuffing bit that reads 0 means a
 * bit was lost: the frame is counted truncated and the hunt for a preamble
 * starts again (the zeros just read count towards it).
 *
 * Units: none (bits in, bytes out). Thread rules: caller-owned state, no
 * shared state, no I/O, no allocation.
 */
#ifndef HMD_LH_OOTX_H
#define HMD_LH_OOTX_H

#include <stddef.h>
#include <stdint.h>

#include "hmd/hmd.h"
#include "lighthouse/lh_types.h"

/* LH1 sends 33 bytes, LH2 about 40; a longer length field is taken as a
 * corrupt frame, not trusted to size a buffer. */
#define LH_OOTX_PAYLOAD_MAX 64
#define LH1_OOTX_PAYLOAD_LEN 33

/* What one bit completed. */
typedef enum lh_ootx_event {
    LH_OOTX_MORE = 0,       /* nothing finished */
    LH_OOTX_FRAME = 1,      /* a frame with a good CRC: read o->payload */
    LH_OOTX_BAD_CRC = -1,   /* a complete frame whose CRC failed: discarded */
    LH_OOTX_TRUNCATED = -2, /* a stuffing bit read 0 (a bit was lost), or the
                             * stream broke mid-frame (lh_ootx_break) */
    LH_OOTX_TOO_LONG = -3,  /* length field past LH_OOTX_PAYLOAD_MAX */
} lh_ootx_event;

typedef struct lh_ootx_counts {
    uint64_t bits;
    uint64_t frames;        /* good CRC */
    uint64_t bad_crc;
    uint64_t truncated;
    uint64_t too_long;
} lh_ootx_counts;

typedef struct lh_ootx {
    /* framing state (private) */
    int phase;              /* 0 hunting the preamble, 1 length, 2 payload+crc */
    uint32_t zeros;         /* zeros in a row so far */
    uint16_t word;
    int word_bits;          /* 0..16; 16 means the stuffing bit is next */
    uint16_t length;
    size_t need, have;      /* bytes of payload+padding+crc expected, read */
    uint8_t buf[LH_OOTX_PAYLOAD_MAX + 4];
    /* the last good frame */
    uint8_t payload[LH_OOTX_PAYLOAD_MAX];
    uint16_t payload_len;
    lh_ootx_counts counts;
} lh_ootx;

void lh_ootx_init(lh_ootx *o);

/* Feeds one bit (0 or 1; any other value is taken as 1). Returns what it
 * completed; on LH_OOTX_FRAME the frame's payload is in o->payload. */
lh_ootx_event lh_ootx_push_bit(lh_ootx *o, int bit);

/* The bit stream broke (a sync was missed, or the stream ended): a frame in
 * progress is counted truncated and dropped (LH_OOTX_TRUNCATED), and the
 * preamble hunt starts from nothing. LH_OOTX_MORE where no frame was open. */
lh_ootx_event lh_ootx_break(lh_ootx *o);

/* The LH1 payload (33 bytes, little-endian, half floats), field order as the
 * public descriptions of the base-station info block give it and checked on
 * vive_cal's two stations: u16 fw_version (protocol in the low 6 bits),
 * u32 id, f16 phase[2], f16 tilt[2], u8 unlock count, u8 hw version,
 * f16 curve[2], i8 gravity[3], f16 gib_phase[2], f16 gib_mag[2], u8 mode,
 * u8 faults. gravity is normalised (zero stays zero); channel is 0.
 * HMD_ERROR_BAD_REPORT with a message in err when len is short or a value is
 * not finite. */
hmd_result lh_ootx_decode_lh1(const uint8_t *payload, size_t len, lh_station_info *out,
                              char *err, size_t err_len);

/* IEEE 754 binary16 to float (subnormals, infinities and NaN included). */
float lh_half_to_float(uint16_t h);

/* Builds a frame's bit stream (preamble, length, payload, crc, stuffing) for
 * payload[len]: what a base station sends, for the synthesiser and tests.
 * Writes up to cap bits (0/1 bytes) and returns how many the frame needs. */
size_t lh_ootx_encode(const uint8_t *payload, uint16_t len, uint8_t *bits, size_t cap);

#endif
