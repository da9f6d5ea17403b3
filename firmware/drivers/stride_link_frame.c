/* stride_link_frame: COBS + CRC-16 framing of link records, encoder and streaming decoder. */
#include "stride_link_frame.h"

#include <string.h>

uint16_t stride_crc16_ccitt(const uint8_t *data, size_t n, uint16_t crc)
{
    for (size_t i = 0; i < n; i++) {
        crc ^= (uint16_t)((uint16_t)data[i] << 8);
        for (int b = 0; b < 8; b++)
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

size_t stride_link_frame_encode(const stride_can_frame *f, uint8_t out[STRIDE_LINK_FRAME_MAX_ENCODED])
{
    if (f->dlc > 8 || f->id > STRIDE_CAN_MAX_ID) return 0;
    uint8_t rec[STRIDE_LINK_RECORD_MAX];
    size_t n = 0;
    rec[n++] = (uint8_t)(f->id & 0xFFu);
    rec[n++] = (uint8_t)(f->id >> 8);
    rec[n++] = f->dlc;
    memcpy(&rec[n], f->data, f->dlc);
    n += f->dlc;
    uint16_t crc = stride_crc16_ccitt(rec, n, 0xFFFFu);
    rec[n++] = (uint8_t)(crc & 0xFFu);
    rec[n++] = (uint8_t)(crc >> 8);

    /* COBS: each zero is replaced by the distance to the next; records are < 254 bytes. */
    size_t o = 0;
    out[o++] = 0x00;
    size_t code_at = o++;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (rec[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = rec[i];
            code++;
        }
    }
    out[code_at] = code;
    out[o++] = 0x00;
    return o;
}

void stride_link_deframer_init(stride_link_deframer *d)
{
    memset(d, 0, sizeof *d);
}

/* Decode the COBS record in d->buf; returns 1 and fills *out when it is a valid frame. */
static int finish(stride_link_deframer *d, stride_can_frame *out)
{
    uint8_t rec[STRIDE_LINK_COBS_MAX];
    size_t n = 0, i = 0;
    while (i < d->len) {
        uint8_t code = d->buf[i++];
        if (code == 0 || i + (size_t)code - 1 > d->len) {
            d->malformed++;
            return 0;
        }
        for (uint8_t k = 1; k < code; k++) rec[n++] = d->buf[i++];
        if (code < 0xFF && i < d->len) rec[n++] = 0;
    }
    if (n < 5 || rec[2] > 8 || n != (size_t)rec[2] + 5u) {
        d->malformed++;
        return 0;
    }
    uint16_t crc = (uint16_t)(rec[n - 2] | (rec[n - 1] << 8));
    if (stride_crc16_ccitt(rec, n - 2, 0xFFFFu) != crc) {
        d->bad_crc++;
        return 0;
    }
    uint16_t id = (uint16_t)(rec[0] | (rec[1] << 8));
    if (id > STRIDE_CAN_MAX_ID) {
        d->malformed++;
        return 0;
    }
    out->id = id;
    out->dlc = rec[2];
    memset(out->data, 0, sizeof out->data);
    memcpy(out->data, &rec[3], rec[2]);
    d->frames_ok++;
    return 1;
}

int stride_link_deframer_push(stride_link_deframer *d, uint8_t byte, stride_can_frame *out)
{
    if (byte != 0) {
        if (d->len < sizeof d->buf) d->buf[d->len++] = byte;
        else d->overflow = 1;
        return 0;
    }
    int ok = 0;
    if (d->overflow) d->malformed++;
    else if (d->len > 0) ok = finish(d, out); /* empty records are idle fill */
    d->len = 0;
    d->overflow = 0;
    return ok;
}
