/* stride_link_frame: serial framing of the host link. Each record is one CAN-style frame
 * (11-bit ID, DLC, up to 8 data bytes) followed by a CRC-16/CCITT-FALSE, COBS-encoded and
 * delimited by 0x00 on both sides, so a receiver resynchronises at the next zero byte
 * after noise. The streaming decoder counts bad CRCs and malformed records. */
#ifndef STRIDE_LINK_FRAME_H
#define STRIDE_LINK_FRAME_H

#include <stddef.h>
#include <stdint.h>

#define STRIDE_CAN_MAX_ID 0x7FFu          /* classic 11-bit identifiers */
#define STRIDE_LINK_RECORD_MAX 13         /* id 2 + dlc 1 + data 8 + crc 2 */
#define STRIDE_LINK_COBS_MAX (STRIDE_LINK_RECORD_MAX + 1)
#define STRIDE_LINK_FRAME_MAX_ENCODED (STRIDE_LINK_COBS_MAX + 2) /* both delimiters */

typedef struct {
    uint16_t id;   /* 11-bit arbitration ID: (message type << 4) | node */
    uint8_t dlc;   /* 0..8 */
    uint8_t data[8];
} stride_can_frame;

typedef struct {
    uint8_t buf[STRIDE_LINK_COBS_MAX];
    uint8_t len;
    uint8_t overflow;    /* more bytes than any record: dropped at the next delimiter */
    uint32_t frames_ok;  /* records decoded */
    uint32_t bad_crc;    /* well-formed records whose CRC did not match */
    uint32_t malformed;  /* bad COBS, bad length or DLC, ID beyond 11 bits, overlong */
} stride_link_deframer;

/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF); check("123456789") = 0x29B1. */
uint16_t stride_crc16_ccitt(const uint8_t *data, size_t n, uint16_t crc);

/* Encode one frame as 0x00, COBS(record), 0x00 into out; returns the byte count
 * (<= STRIDE_LINK_FRAME_MAX_ENCODED), or 0 if the frame is invalid (DLC > 8, ID > 11 bits). */
size_t stride_link_frame_encode(const stride_can_frame *f, uint8_t out[STRIDE_LINK_FRAME_MAX_ENCODED]);

void stride_link_deframer_init(stride_link_deframer *d);
/* Feed one received byte; returns 1 when it completed a valid frame, written to *out. */
int stride_link_deframer_push(stride_link_deframer *d, uint8_t byte, stride_can_frame *out);

#endif
