/* stride_link_frame: COBS + CRC-16 framing of link records, encoder and streaming decoder. */
#include "stride_link_frame.h"

#include <string.h>

/* CRC-16/CCITT (polynomial 0x1021, MSB first), one table lookup per byte: every frame sent
 * to the host (several a tick) runs through it, and bit by bit it cost some 40 instructions
 * a byte on the board. table[i] is the register after shifting i << 8 through 8 bits
 * (firmware/tests/test_link_frame.c checks it against the bitwise definition). */
static const uint16_t crc_table[256] = {
    0x0000u, 0x1021u, 0x2042u, 0x3063u, 0x4084u, 0x50A5u, 0x60C6u, 0x70E7u,
    0x8108u, 0x9129u, 0xA14Au, 0xB16Bu, 0xC18Cu, 0xD1ADu, 0xE1CEu, 0xF1EFu,
    0x1231u, 0x0210u, 0x3273u, 0x2252u, 0x52B5u, 0x4294u, 0x72F7u, 0x62D6u,
    0x9339u, 0x8318u, 0xB37Bu, 0xA35Au, 0xD3BDu, 0xC39Cu, 0xF3FFu, 0xE3DEu,
    0x2462u, 0x3443u, 0x0420u, 0x1401u, 0x64E6u, 0x74C7u, 0x44A4u, 0x5485u,
    0xA56Au, 0xB54Bu, 0x8528u, 0x9509u, 0xE5EEu, 0xF5CFu, 0xC5ACu, 0xD58Du,
    0x3653u, 0x2672u, 0x1611u, 0x0630u, 0x76D7u, 0x66F6u, 0x5695u, 0x46B4u,
    0xB75Bu, 0xA77Au, 0x9719u, 0x8738u, 0xF7DFu, 0xE7FEu, 0xD79Du, 0xC7BCu,
    0x48C4u, 0x58E5u, 0x6886u, 0x78A7u, 0x0840u, 0x1861u, 0x2802u, 0x3823u,
    0xC9CCu, 0xD9EDu, 0xE98Eu, 0xF9AFu, 0x8948u, 0x9969u, 0xA90Au, 0xB92Bu,
    0x5AF5u, 0x4AD4u, 0x7AB7u, 0x6A96u, 0x1A71u, 0x0A50u, 0x3A33u, 0x2A12u,
    0xDBFDu, 0xCBDCu, 0xFBBFu, 0xEB9Eu, 0x9B79u, 0x8B58u, 0xBB3Bu, 0xAB1Au,
    0x6CA6u, 0x7C87u, 0x4CE4u, 0x5CC5u, 0x2C22u, 0x3C03u, 0x0C60u, 0x1C41u,
    0xEDAEu, 0xFD8Fu, 0xCDECu, 0xDDCDu, 0xAD2Au, 0xBD0Bu, 0x8D68u, 0x9D49u,
    0x7E97u, 0x6EB6u, 0x5ED5u, 0x4EF4u, 0x3E13u, 0x2E32u, 0x1E51u, 0x0E70u,
    0xFF9Fu, 0xEFBEu, 0xDFDDu, 0xCFFCu, 0xBF1Bu, 0xAF3Au, 0x9F59u, 0x8F78u,
    0x9188u, 0x81A9u, 0xB1CAu, 0xA1EBu, 0xD10Cu, 0xC12Du, 0xF14Eu, 0xE16Fu,
    0x1080u, 0x00A1u, 0x30C2u, 0x20E3u, 0x5004u, 0x4025u, 0x7046u, 0x6067u,
    0x83B9u, 0x9398u, 0xA3FBu, 0xB3DAu, 0xC33Du, 0xD31Cu, 0xE37Fu, 0xF35Eu,
    0x02B1u, 0x1290u, 0x22F3u, 0x32D2u, 0x4235u, 0x5214u, 0x6277u, 0x7256u,
    0xB5EAu, 0xA5CBu, 0x95A8u, 0x8589u, 0xF56Eu, 0xE54Fu, 0xD52Cu, 0xC50Du,
    0x34E2u, 0x24C3u, 0x14A0u, 0x0481u, 0x7466u, 0x6447u, 0x5424u, 0x4405u,
    0xA7DBu, 0xB7FAu, 0x8799u, 0x97B8u, 0xE75Fu, 0xF77Eu, 0xC71Du, 0xD73Cu,
    0x26D3u, 0x36F2u, 0x0691u, 0x16B0u, 0x6657u, 0x7676u, 0x4615u, 0x5634u,
    0xD94Cu, 0xC96Du, 0xF90Eu, 0xE92Fu, 0x99C8u, 0x89E9u, 0xB98Au, 0xA9ABu,
    0x5844u, 0x4865u, 0x7806u, 0x6827u, 0x18C0u, 0x08E1u, 0x3882u, 0x28A3u,
    0xCB7Du, 0xDB5Cu, 0xEB3Fu, 0xFB1Eu, 0x8BF9u, 0x9BD8u, 0xABBBu, 0xBB9Au,
    0x4A75u, 0x5A54u, 0x6A37u, 0x7A16u, 0x0AF1u, 0x1AD0u, 0x2AB3u, 0x3A92u,
    0xFD2Eu, 0xED0Fu, 0xDD6Cu, 0xCD4Du, 0xBDAAu, 0xAD8Bu, 0x9DE8u, 0x8DC9u,
    0x7C26u, 0x6C07u, 0x5C64u, 0x4C45u, 0x3CA2u, 0x2C83u, 0x1CE0u, 0x0CC1u,
    0xEF1Fu, 0xFF3Eu, 0xCF5Du, 0xDF7Cu, 0xAF9Bu, 0xBFBAu, 0x8FD9u, 0x9FF8u,
    0x6E17u, 0x7E36u, 0x4E55u, 0x5E74u, 0x2E93u, 0x3EB2u, 0x0ED1u, 0x1EF0u,
};

uint16_t stride_crc16_ccitt(const uint8_t *data, size_t n, uint16_t crc)
{
    uint32_t c = crc; /* bits above 16 never reach the index (bits 8..15): no masking in the loop */
    for (const uint8_t *end = data + n; data < end; data++) c = (c << 8) ^ crc_table[((c >> 8) ^ *data) & 0xFFu];
    return (uint16_t)c;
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
