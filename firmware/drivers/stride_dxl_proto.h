/* stride_dxl_proto: the Dynamixel Protocol 2.0 wire format (ROBOTIS e-manual, protocol2).
 * CRC-16/BUYPASS, instruction packet encoding with byte stuffing, and a streaming decoder
 * of status packets that checks LEN and CRC, unstuffs, and resynchronises after garbage,
 * truncated packets and checksum failures. Also splits the single reply of FAST_SYNC_READ /
 * FAST_BULK_READ, checking every servo's running CRC. No state outside its structs, no
 * allocation: buffers are sized by the maxima below. */
#ifndef STRIDE_DXL_PROTO_H
#define STRIDE_DXL_PROTO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define STRIDE_DXL_BROADCAST_ID 0xFEu
#define STRIDE_DXL_MAX_ID 252u
#define STRIDE_DXL_STATUS 0x55u
#define STRIDE_DXL_ALERT 0x80u
#define STRIDE_DXL_HEADER_LEN 7u      /* FF FF FD 00 ID LEN_L LEN_H */
#define STRIDE_DXL_RX_BUF 1024u       /* decoder buffer: the largest packet it can hold */
#define STRIDE_DXL_MAX_PARAMS (STRIDE_DXL_RX_BUF - 11u)

enum stride_dxl_inst {
    STRIDE_DXL_PING = 0x01, STRIDE_DXL_READ = 0x02, STRIDE_DXL_WRITE = 0x03,
    STRIDE_DXL_REG_WRITE = 0x04, STRIDE_DXL_ACTION = 0x05, STRIDE_DXL_FACTORY_RESET = 0x06,
    STRIDE_DXL_REBOOT = 0x08, STRIDE_DXL_CLEAR = 0x10,
    STRIDE_DXL_SYNC_READ = 0x82, STRIDE_DXL_SYNC_WRITE = 0x83, STRIDE_DXL_FAST_SYNC_READ = 0x8A,
    STRIDE_DXL_BULK_READ = 0x92, STRIDE_DXL_BULK_WRITE = 0x93, STRIDE_DXL_FAST_BULK_READ = 0x9A
};

/* Error numbers of a status packet's ERR byte (low 7 bits; bit 7 is the Alert bit). */
enum stride_dxl_err {
    STRIDE_DXL_ERR_NONE = 0, STRIDE_DXL_ERR_RESULT_FAIL = 1, STRIDE_DXL_ERR_INSTRUCTION = 2,
    STRIDE_DXL_ERR_CRC = 3, STRIDE_DXL_ERR_DATA_RANGE = 4, STRIDE_DXL_ERR_DATA_LENGTH = 5,
    STRIDE_DXL_ERR_DATA_LIMIT = 6, STRIDE_DXL_ERR_ACCESS = 7
};

/* CRC-16/BUYPASS, continuing from crc (0 to start); check("123456789") = 0xFEE8. */
uint16_t stride_dxl_crc16(uint16_t crc, const uint8_t *data, size_t n);

/* Encode an instruction packet (stuffed, with LEN and CRC) into out. Returns its length, or
 * 0 when it does not fit in cap (or id > 0xFE). params may be NULL when n is 0. */
size_t stride_dxl_encode(uint8_t *out, size_t cap, uint8_t id, uint8_t inst, const uint8_t *params, size_t n);

/* Bytes an encoded packet of n parameters takes, without stuffing (stuffing can only add). */
static inline size_t stride_dxl_packet_len(size_t n_params) { return STRIDE_DXL_HEADER_LEN + 1u + n_params + 2u; }

/* A decoded packet. For a status packet inst is 0x55, error is ERR and params follow it;
 * for an instruction packet (our own echo on a half-duplex line) error is 0. */
typedef struct {
    uint8_t id;
    uint8_t inst;
    uint8_t error;
    uint16_t n_params;
    uint8_t params[STRIDE_DXL_MAX_PARAMS];
} stride_dxl_packet;

#define STRIDE_DXL_MAX_CAND 8 /* later headers remembered inside an unfinished packet */
#define STRIDE_DXL_MAX_PARTS 32 /* servos in one fast-read reply (as the bus's servos) */

typedef struct {
    uint8_t buf[STRIDE_DXL_RX_BUF];
    uint16_t len;
    /* while a packet is unfinished: positions 1..scan-1 have been searched for a later header
     * (a truncated packet followed by a good one), and these are the ones found, so each
     * call looks only at the new bytes (a long reply arrives a few bytes at a time) */
    uint16_t scan;
    /* the unfinished packet's total length, once its header has been read (0: none known),
     * so that a call with only a few more of its bytes can return after a short look */
    uint16_t need;
    uint8_t n_cand, cand_overflow;
    uint16_t cand[STRIDE_DXL_MAX_CAND];
    /* a fast reply's layout, when the caller knows it (stride_dxl_decoder_expect_fast): the
     * packet's CRC check then keeps the running CRC at each servo's check point, so the
     * split needs no second pass over the reply */
    uint16_t fast_total;   /* its total length; 0: no layout */
    uint8_t fast_n;
    uint8_t fast_have;     /* the packet just returned is that reply: fast_crc holds its values */
    uint8_t fast_seg;      /* the check points' spacing when it is one (every servo reads one
                            * length, as a fast sync read's do); 0: they differ */
    uint16_t fast_at[STRIDE_DXL_MAX_PARTS];  /* packet offsets of the servos' CRCs but the last
                                              * (with fast_seg, only the first is set) */
    uint16_t fast_crc[STRIDE_DXL_MAX_PARTS]; /* running CRC over the bytes before each */
    uint32_t crc_errors;   /* packets dropped for a bad CRC */
    uint32_t discarded;    /* bytes skipped while hunting for a header */
    uint32_t packets;      /* packets decoded */
} stride_dxl_decoder;

void stride_dxl_decoder_init(stride_dxl_decoder *d);
/* Forget buffered bytes (a new transaction starts); counters are kept. */
void stride_dxl_decoder_reset(stride_dxl_decoder *d);
/* Append received bytes; returns how many fit (call _next to make room, then push the rest). */
size_t stride_dxl_decoder_push(stride_dxl_decoder *d, const uint8_t *data, size_t n);
/* Or receive straight into the buffer: up to stride_dxl_decoder_room bytes at
 * stride_dxl_decoder_tail, then stride_dxl_decoder_commit how many came (no copy; the bus
 * driver reads its UART this way). Room is 0 only when the buffer is full: _next makes room. */
static inline size_t stride_dxl_decoder_room(const stride_dxl_decoder *d) { return STRIDE_DXL_RX_BUF - d->len; }
static inline uint8_t *stride_dxl_decoder_tail(stride_dxl_decoder *d) { return &d->buf[d->len]; }
void stride_dxl_decoder_commit(stride_dxl_decoder *d, size_t n);
/* Take the next complete, CRC-valid packet; false when none is complete yet. A status
 * packet from the broadcast ID (a fast-read reply) is not unstuffed, per the e-manual. */
bool stride_dxl_decoder_next(stride_dxl_decoder *d, stride_dxl_packet *out);

/* The layout of the fast-read reply the next packets may be (n servos' data lengths, n <=
 * STRIDE_DXL_MAX_PARTS; n = 0 forgets it): a packet from ID 0xFE of exactly that length is
 * then CRC-checked in segments, keeping the running CRC at each servo's check point for
 * stride_dxl_fast_split_checked (decoder.fast_have says so). Kept by _reset. */
void stride_dxl_decoder_expect_fast(stride_dxl_decoder *d, const uint16_t *lengths, size_t n);

/* One servo's part of a fast-read reply. */
typedef struct {
    uint8_t id;
    uint8_t error;
    const uint8_t *data;   /* points into the packet's params */
} stride_dxl_fast_part;

/* Split a FAST_SYNC_READ / FAST_BULK_READ reply (decoded packet from ID 0xFE) into n parts
 * of the given data lengths, checking each intermediate running CRC and that the lengths add
 * up to the packet. Returns the number of parts that are valid, in order (n when all are). */
size_t stride_dxl_fast_split(const stride_dxl_packet *p, const uint16_t *lengths, size_t n,
                             stride_dxl_fast_part *out);
/* The same with the running CRCs the decoder kept for this packet (d->fast_crc when
 * d->fast_have, the layout given to stride_dxl_decoder_expect_fast being these lengths):
 * the same result without a second CRC pass. running may be NULL: then as _fast_split. */
size_t stride_dxl_fast_split_checked(const stride_dxl_packet *p, const uint16_t *lengths, size_t n,
                                     stride_dxl_fast_part *out, const uint16_t *running);

/* Little-endian helpers. On a little-endian target (the Cortex-M4, x86-64) a 32-bit value
 * is one word access (unaligned is allowed on both): the per-tick goals and feedback are 21
 * of them each way. Elsewhere, byte by byte. */
static inline void stride_dxl_put16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static inline void stride_dxl_put32(uint8_t *p, uint32_t v) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    memcpy(p, &v, 4);
#else
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
#endif
}
static inline uint16_t stride_dxl_get16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline uint32_t stride_dxl_get32(const uint8_t *p) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
#else
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
#endif
}

#endif
