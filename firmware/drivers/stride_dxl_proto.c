/* stride_dxl_proto: Dynamixel Protocol 2.0 CRC, encoder, streaming decoder (see header). */
#include "stride_dxl_proto.h"

#include <string.h>

static const uint8_t HEADER[4] = {0xFF, 0xFF, 0xFD, 0x00};

uint16_t stride_dxl_crc16(uint16_t crc, const uint8_t *data, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        crc ^= (uint16_t)((uint16_t)data[i] << 8);
        for (int b = 0; b < 8; b++)
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x8005u) : (uint16_t)(crc << 1);
    }
    return crc;
}

size_t stride_dxl_encode(uint8_t *out, size_t cap, uint8_t id, uint8_t inst, const uint8_t *params, size_t n)
{
    if (id > STRIDE_DXL_BROADCAST_ID || cap < stride_dxl_packet_len(n))
        return 0;
    memcpy(out, HEADER, 4);
    out[4] = id;
    size_t k = STRIDE_DXL_HEADER_LEN;
    out[k++] = inst;
    for (size_t i = 0; i < n; i++) {
        if (k + 3 > cap) /* room for this byte, a stuffing byte and the CRC */
            return 0;
        out[k++] = params[i];
        if (params[i] == 0xFD && k >= STRIDE_DXL_HEADER_LEN + 3 && out[k - 2] == 0xFF && out[k - 3] == 0xFF) {
            if (k + 3 > cap)
                return 0;
            out[k++] = 0xFD;
        }
    }
    if (k + 2 > cap || k - STRIDE_DXL_HEADER_LEN + 2 > 0xFFFFu)
        return 0;
    stride_dxl_put16(&out[5], (uint16_t)(k - STRIDE_DXL_HEADER_LEN + 2));
    stride_dxl_put16(&out[k], stride_dxl_crc16(0, out, k));
    return k + 2;
}

void stride_dxl_decoder_init(stride_dxl_decoder *d)
{
    memset(d, 0, sizeof *d);
}

void stride_dxl_decoder_reset(stride_dxl_decoder *d)
{
    d->len = 0;
}

size_t stride_dxl_decoder_push(stride_dxl_decoder *d, const uint8_t *data, size_t n)
{
    size_t room = STRIDE_DXL_RX_BUF - d->len;
    if (n > room)
        n = room;
    memcpy(&d->buf[d->len], data, n);
    d->len = (uint16_t)(d->len + n);
    return n;
}

static void drop(stride_dxl_decoder *d, size_t n)
{
    if (n > d->len)
        n = d->len;
    memmove(d->buf, &d->buf[n], d->len - n);
    d->len = (uint16_t)(d->len - n);
    d->discarded += (uint32_t)n;
}

/* Offset of the first full header at or after start, or d->len when none. */
static size_t find_header(const stride_dxl_decoder *d, size_t start)
{
    for (size_t i = start; i + 4 <= d->len; i++)
        if (memcmp(&d->buf[i], HEADER, 4) == 0)
            return i;
    return d->len;
}

static uint16_t frame_len(const uint8_t *b) { return stride_dxl_get16(&b[5]); }

static bool len_ok(uint16_t len) { return len >= 3u && len <= STRIDE_DXL_RX_BUF - STRIDE_DXL_HEADER_LEN; }

static bool crc_ok(const uint8_t *b, size_t total)
{
    return stride_dxl_crc16(0, b, total - 2) == stride_dxl_get16(&b[total - 2]);
}

/* A complete CRC-valid packet starts at off. */
static bool complete_at(const stride_dxl_decoder *d, size_t off)
{
    if (off + STRIDE_DXL_HEADER_LEN > d->len)
        return false;
    uint16_t len = frame_len(&d->buf[off]);
    size_t total = STRIDE_DXL_HEADER_LEN + len;
    return len_ok(len) && off + total <= d->len && crc_ok(&d->buf[off], total);
}

bool stride_dxl_decoder_next(stride_dxl_decoder *d, stride_dxl_packet *out)
{
    for (;;) {
        size_t h = find_header(d, 0);
        if (h == d->len) {
            /* keep a possible header prefix at the end */
            size_t keep = 0;
            for (size_t k = 3; k > 0; k--)
                if (d->len >= k && memcmp(&d->buf[d->len - k], HEADER, k) == 0) {
                    keep = k;
                    break;
                }
            drop(d, d->len - keep);
            return false;
        }
        if (h)
            drop(d, h);
        if (d->len < STRIDE_DXL_HEADER_LEN)
            return false;
        uint16_t len = frame_len(d->buf);
        if (!len_ok(len)) {
            drop(d, 1);
            continue;
        }
        size_t total = STRIDE_DXL_HEADER_LEN + len;
        if (d->len < total) {
            /* unfinished: give it up only when a complete packet after it proves it truncated,
             * or when it can never finish because the buffer is full */
            size_t nx = find_header(d, 1);
            bool later = false;
            for (; nx < d->len; nx = find_header(d, nx + 1))
                if (complete_at(d, nx)) {
                    later = true;
                    break;
                }
            if (later) {
                drop(d, nx);
                continue;
            }
            if (d->len == STRIDE_DXL_RX_BUF) {
                drop(d, 1);
                continue;
            }
            return false;
        }
        if (!crc_ok(d->buf, total)) {
            d->crc_errors++;
            drop(d, 1);
            continue;
        }
        /* valid frame: body = buf[7 .. total-2) = INST [ERR] params (stuffed) */
        const uint8_t *b = d->buf;
        uint8_t id = b[4], inst = b[7];
        bool fast = inst == STRIDE_DXL_STATUS && id == STRIDE_DXL_BROADCAST_ID;
        size_t start = (inst == STRIDE_DXL_STATUS) ? 9 : 8;
        if (inst == STRIDE_DXL_STATUS && total < 11) { /* status without its ERR byte */
            drop(d, total);
            continue;
        }
        out->id = id;
        out->inst = inst;
        out->error = (inst == STRIDE_DXL_STATUS) ? b[8] : 0;
        /* copy INST [ERR] params, removing stuffing (FF FF FD FD -> FF FF FD) unless fast */
        size_t pre = start - STRIDE_DXL_HEADER_LEN, m = 0, end = total - 2;
        uint8_t p1 = 0, p2 = 0; /* the two output bytes before the current one */
        for (size_t i = STRIDE_DXL_HEADER_LEN; i < end; i++) {
            uint8_t c = b[i];
            if (m >= pre)
                out->params[m - pre] = c;
            m++;
            if (!fast && c == 0xFD && p1 == 0xFF && p2 == 0xFF && i + 1 < end && b[i + 1] == 0xFD)
                i++; /* the stuffing byte */
            p2 = p1;
            p1 = c;
        }
        out->n_params = (uint16_t)(m - pre);
        drop(d, total);
        d->discarded -= (uint32_t)total; /* consumed, not discarded */
        d->packets++;
        return true;
    }
}

size_t stride_dxl_fast_split(const stride_dxl_packet *p, const uint16_t *lengths, size_t n, stride_dxl_fast_part *out)
{
    if (p->inst != STRIDE_DXL_STATUS || p->id != STRIDE_DXL_BROADCAST_ID || n == 0)
        return 0;
    /* rebuild the running CRC: header, LEN, INST, then ERR ID data CRC per servo */
    size_t total_len = 1; /* INST */
    for (size_t k = 0; k < n; k++)
        total_len += (size_t)lengths[k] + 4u;
    if (total_len != (size_t)p->n_params + 1u + 1u + 2u) /* INST + ERR + params + final CRC */
        return 0;
    uint8_t head[8] = {0xFF, 0xFF, 0xFD, 0x00, STRIDE_DXL_BROADCAST_ID, 0, 0, STRIDE_DXL_STATUS};
    stride_dxl_put16(&head[5], (uint16_t)total_len);
    uint16_t crc = stride_dxl_crc16(0, head, sizeof head);
    /* the packet's params start after the first ERR byte; treat ERR as params[-1] */
    size_t i = 0; /* index into params of the current part's ID byte */
    uint8_t err = p->error;
    for (size_t k = 0; k < n; k++) {
        bool last = k + 1 == n;
        size_t need = 1u + lengths[k] + (last ? 0u : 2u + 1u); /* ID data [CRC ERR_next] */
        if (i + need > p->n_params)
            return k;
        crc = stride_dxl_crc16(crc, &err, 1);
        crc = stride_dxl_crc16(crc, &p->params[i], 1u + lengths[k]);
        out[k].id = p->params[i];
        out[k].error = err;
        out[k].data = &p->params[i + 1];
        if (!last) {
            size_t c = i + 1u + lengths[k];
            if (stride_dxl_get16(&p->params[c]) != crc)
                return k;
            crc = stride_dxl_crc16(crc, &p->params[c], 2);
            err = p->params[c + 2];
            i = c + 3;
        }
    }
    return n; /* the last CRC is the packet CRC, checked by the decoder */
}
