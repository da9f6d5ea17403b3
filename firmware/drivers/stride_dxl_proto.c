/* stride_dxl_proto: Dynamixel Protocol 2.0 CRC, encoder, streaming decoder (see header). */
#include "stride_dxl_proto.h"

#include <string.h>

static const uint8_t HEADER[4] = {0xFF, 0xFF, 0xFD, 0x00};

/* CRC-16 (polynomial 0x8005, MSB first, no reflection), one table lookup per byte: the bus
 * driver runs it over every byte sent and received, and bit by bit it was the largest cost
 * of a tick's bus I/O on the board. Generated from the polynomial (host/tests checks it
 * against the bitwise definition). */
static const uint16_t crc_table[256] = {
    0x0000u, 0x8005u, 0x800Fu, 0x000Au, 0x801Bu, 0x001Eu, 0x0014u, 0x8011u,
    0x8033u, 0x0036u, 0x003Cu, 0x8039u, 0x0028u, 0x802Du, 0x8027u, 0x0022u,
    0x8063u, 0x0066u, 0x006Cu, 0x8069u, 0x0078u, 0x807Du, 0x8077u, 0x0072u,
    0x0050u, 0x8055u, 0x805Fu, 0x005Au, 0x804Bu, 0x004Eu, 0x0044u, 0x8041u,
    0x80C3u, 0x00C6u, 0x00CCu, 0x80C9u, 0x00D8u, 0x80DDu, 0x80D7u, 0x00D2u,
    0x00F0u, 0x80F5u, 0x80FFu, 0x00FAu, 0x80EBu, 0x00EEu, 0x00E4u, 0x80E1u,
    0x00A0u, 0x80A5u, 0x80AFu, 0x00AAu, 0x80BBu, 0x00BEu, 0x00B4u, 0x80B1u,
    0x8093u, 0x0096u, 0x009Cu, 0x8099u, 0x0088u, 0x808Du, 0x8087u, 0x0082u,
    0x8183u, 0x0186u, 0x018Cu, 0x8189u, 0x0198u, 0x819Du, 0x8197u, 0x0192u,
    0x01B0u, 0x81B5u, 0x81BFu, 0x01BAu, 0x81ABu, 0x01AEu, 0x01A4u, 0x81A1u,
    0x01E0u, 0x81E5u, 0x81EFu, 0x01EAu, 0x81FBu, 0x01FEu, 0x01F4u, 0x81F1u,
    0x81D3u, 0x01D6u, 0x01DCu, 0x81D9u, 0x01C8u, 0x81CDu, 0x81C7u, 0x01C2u,
    0x0140u, 0x8145u, 0x814Fu, 0x014Au, 0x815Bu, 0x015Eu, 0x0154u, 0x8151u,
    0x8173u, 0x0176u, 0x017Cu, 0x8179u, 0x0168u, 0x816Du, 0x8167u, 0x0162u,
    0x8123u, 0x0126u, 0x012Cu, 0x8129u, 0x0138u, 0x813Du, 0x8137u, 0x0132u,
    0x0110u, 0x8115u, 0x811Fu, 0x011Au, 0x810Bu, 0x010Eu, 0x0104u, 0x8101u,
    0x8303u, 0x0306u, 0x030Cu, 0x8309u, 0x0318u, 0x831Du, 0x8317u, 0x0312u,
    0x0330u, 0x8335u, 0x833Fu, 0x033Au, 0x832Bu, 0x032Eu, 0x0324u, 0x8321u,
    0x0360u, 0x8365u, 0x836Fu, 0x036Au, 0x837Bu, 0x037Eu, 0x0374u, 0x8371u,
    0x8353u, 0x0356u, 0x035Cu, 0x8359u, 0x0348u, 0x834Du, 0x8347u, 0x0342u,
    0x03C0u, 0x83C5u, 0x83CFu, 0x03CAu, 0x83DBu, 0x03DEu, 0x03D4u, 0x83D1u,
    0x83F3u, 0x03F6u, 0x03FCu, 0x83F9u, 0x03E8u, 0x83EDu, 0x83E7u, 0x03E2u,
    0x83A3u, 0x03A6u, 0x03ACu, 0x83A9u, 0x03B8u, 0x83BDu, 0x83B7u, 0x03B2u,
    0x0390u, 0x8395u, 0x839Fu, 0x039Au, 0x838Bu, 0x038Eu, 0x0384u, 0x8381u,
    0x0280u, 0x8285u, 0x828Fu, 0x028Au, 0x829Bu, 0x029Eu, 0x0294u, 0x8291u,
    0x82B3u, 0x02B6u, 0x02BCu, 0x82B9u, 0x02A8u, 0x82ADu, 0x82A7u, 0x02A2u,
    0x82E3u, 0x02E6u, 0x02ECu, 0x82E9u, 0x02F8u, 0x82FDu, 0x82F7u, 0x02F2u,
    0x02D0u, 0x82D5u, 0x82DFu, 0x02DAu, 0x82CBu, 0x02CEu, 0x02C4u, 0x82C1u,
    0x8243u, 0x0246u, 0x024Cu, 0x8249u, 0x0258u, 0x825Du, 0x8257u, 0x0252u,
    0x0270u, 0x8275u, 0x827Fu, 0x027Au, 0x826Bu, 0x026Eu, 0x0264u, 0x8261u,
    0x0220u, 0x8225u, 0x822Fu, 0x022Au, 0x823Bu, 0x023Eu, 0x0234u, 0x8231u,
    0x8213u, 0x0216u, 0x021Cu, 0x8219u, 0x0208u, 0x820Du, 0x8207u, 0x0202u,
};

uint16_t stride_dxl_crc16(uint16_t crc, const uint8_t *data, size_t n)
{
    /* bits above 16 of c collect garbage that never reaches bits 8..15, the only ones read:
     * no masking in the loop (it runs over every byte of a reply, twice for a fast read) */
    uint32_t c = crc;
    for (const uint8_t *end = data + n; data < end; data++) c = (c << 8) ^ crc_table[((c >> 8) ^ *data) & 0xFFu];
    return (uint16_t)c;
}

/* Whether a 0xFD byte is among data[0..n): stuffing can only follow one. A word at a time
 * (the per-tick SYNC_WRITE has some 130 parameter bytes): a byte of w ^ 0xFDFDFDFD is
 * zero exactly where w has 0xFD, and (x - 0x01..) & ~x & 0x80.. is non-zero exactly when
 * a byte of x is zero. */
static bool has_fd(const uint8_t *data, size_t n)
{
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        uint32_t w;
        memcpy(&w, &data[i], 4);
        w ^= 0xFDFDFDFDu;
        if ((w - 0x01010101u) & ~w & 0x80808080u)
            return true;
    }
    for (; i < n; i++)
        if (data[i] == 0xFD)
            return true;
    return false;
}

size_t stride_dxl_encode(uint8_t *out, size_t cap, uint8_t id, uint8_t inst, const uint8_t *params, size_t n)
{
    if (id > STRIDE_DXL_BROADCAST_ID || cap < stride_dxl_packet_len(n))
        return 0;
    memcpy(out, HEADER, 4);
    out[4] = id;
    size_t k = STRIDE_DXL_HEADER_LEN;
    out[k++] = inst;
    if (!has_fd(params, n)) { /* nothing to stuff (the usual case): one copy */
        if (n)
            memcpy(&out[k], params, n);
        k += n;
    } else {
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

static void forget_scan(stride_dxl_decoder *d)
{
    d->scan = 0;
    d->need = 0;
    d->n_cand = d->cand_overflow = 0;
}

void stride_dxl_decoder_reset(stride_dxl_decoder *d)
{
    d->len = 0;
    forget_scan(d);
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

void stride_dxl_decoder_commit(stride_dxl_decoder *d, size_t n)
{
    size_t room = STRIDE_DXL_RX_BUF - d->len;
    d->len = (uint16_t)(d->len + (n < room ? n : room));
}

static void drop(stride_dxl_decoder *d, size_t n)
{
    if (n > d->len)
        n = d->len;
    memmove(d->buf, &d->buf[n], d->len - n);
    d->len = (uint16_t)(d->len - n);
    d->discarded += (uint32_t)n;
    forget_scan(d);
}

static bool header_at(const uint8_t *b) { return b[0] == 0xFF && b[1] == 0xFF && b[2] == 0xFD && b[3] == 0x00; }

/* Offset of the first full header at or after start, or d->len when none. (Byte compares,
 * not memcmp: this runs over every byte of a reply, a few bytes a call.) */
static size_t find_header(const stride_dxl_decoder *d, size_t start)
{
    for (size_t i = start; i + 4 <= d->len; i++)
        if (d->buf[i] == 0xFF && header_at(&d->buf[i]))
            return i;
    return d->len;
}

static uint16_t frame_len(const uint8_t *b) { return stride_dxl_get16(&b[5]); }

static bool len_ok(uint16_t len) { return len >= 3u && len <= STRIDE_DXL_RX_BUF - STRIDE_DXL_HEADER_LEN; }

static bool crc_ok(const uint8_t *b, size_t total)
{
    return stride_dxl_crc16(0, b, total - 2) == stride_dxl_get16(&b[total - 2]);
}

void stride_dxl_decoder_expect_fast(stride_dxl_decoder *d, const uint16_t *lengths, size_t n)
{
    d->fast_total = 0;
    d->fast_n = 0;
    d->fast_have = 0;
    if (n == 0 || n > STRIDE_DXL_MAX_PARTS)
        return;
    /* header, INST, then ERR ID data CRC per servo: servo k's CRC follows its data */
    size_t at = 9; /* the first servo's ID */
    for (size_t k = 0; k < n; k++) {
        at += 1u + lengths[k];
        if (k + 1 < n)
            d->fast_at[k] = (uint16_t)at;
        at += 2u + 1u; /* CRC, the next ERR */
    }
    size_t total = at - 1u; /* no ERR after the last CRC */
    if (total > STRIDE_DXL_RX_BUF)
        return;
    d->fast_total = (uint16_t)total;
    d->fast_n = (uint8_t)(n - 1u);
}

/* crc_ok for the expected fast reply: the same check in segments, keeping the running CRC
 * at each servo's check point. */
static bool crc_ok_fast(stride_dxl_decoder *d, const uint8_t *b, size_t total)
{
    uint16_t crc = 0;
    size_t pos = 0;
    for (int k = 0; k < d->fast_n; k++) {
        crc = stride_dxl_crc16(crc, &b[pos], d->fast_at[k] - pos);
        d->fast_crc[k] = crc;
        pos = d->fast_at[k];
    }
    crc = stride_dxl_crc16(crc, &b[pos], total - 2 - pos);
    return crc == stride_dxl_get16(&b[total - 2]);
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
    d->fast_have = 0;
    /* The common call while a long reply trickles in: its header is known, it is not complete
     * yet, no later header was seen inside it and none is among the new bytes. Nothing would
     * change but the searched mark, so only that moves (the full path below gives the same
     * result, at several times the cost). */
    if (d->need && d->len < d->need && d->n_cand == 0 && !d->cand_overflow && d->len < STRIDE_DXL_RX_BUF) {
        size_t c = find_header(d, d->scan > 1 ? d->scan : 1);
        if (c == d->len) {
            d->scan = (uint16_t)(d->len - 3); /* need > 0 means len >= the header's 7 bytes */
            return false;
        }
    }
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
            size_t nx = d->len;
            bool later = false;
            if (d->cand_overflow) {
                /* too many to remember: search it all again */
                for (nx = find_header(d, 1); nx < d->len; nx = find_header(d, nx + 1))
                    if (complete_at(d, nx)) {
                        later = true;
                        break;
                    }
            } else {
                /* the ones seen before, in order (they may have completed since), then the
                 * new bytes: the first complete one by position, as a full search finds */
                for (int k = 0; k < d->n_cand && !later; k++)
                    if (complete_at(d, d->cand[k])) {
                        later = true;
                        nx = d->cand[k];
                    }
                for (size_t c = find_header(d, d->scan > 1 ? d->scan : 1); !later && c < d->len;
                     c = find_header(d, c + 1)) {
                    if (complete_at(d, c)) {
                        later = true;
                        nx = c;
                    } else if (d->n_cand < STRIDE_DXL_MAX_CAND) {
                        d->cand[d->n_cand++] = (uint16_t)c;
                    } else {
                        d->cand_overflow = 1;
                    }
                }
                if (!later) d->scan = (uint16_t)(d->len >= 4 ? d->len - 3 : 1);
            }
            if (!later) d->need = (uint16_t)total;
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
        const bool layout = total == d->fast_total && d->buf[4] == STRIDE_DXL_BROADCAST_ID &&
                            d->buf[7] == STRIDE_DXL_STATUS;
        if (!(layout ? crc_ok_fast(d, d->buf, total) : crc_ok(d->buf, total))) {
            d->crc_errors++;
            drop(d, 1);
            continue;
        }
        d->fast_have = layout;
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
        if (fast) { /* no stuffing to remove: one copy (a fast-read reply is the long one) */
            memcpy(out->params, &b[start], end - start);
            m = end - STRIDE_DXL_HEADER_LEN;
        } else {
            uint8_t p1 = 0, p2 = 0; /* the two output bytes before the current one */
            for (size_t i = STRIDE_DXL_HEADER_LEN; i < end; i++) {
                uint8_t c = b[i];
                if (m >= pre)
                    out->params[m - pre] = c;
                m++;
                if (c == 0xFD && p1 == 0xFF && p2 == 0xFF && i + 1 < end && b[i + 1] == 0xFD)
                    i++; /* the stuffing byte */
                p2 = p1;
                p1 = c;
            }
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
    return stride_dxl_fast_split_checked(p, lengths, n, out, NULL);
}

size_t stride_dxl_fast_split_checked(const stride_dxl_packet *p, const uint16_t *lengths, size_t n,
                                     stride_dxl_fast_part *out, const uint16_t *running)
{
    if (p->inst != STRIDE_DXL_STATUS || p->id != STRIDE_DXL_BROADCAST_ID || n == 0)
        return 0;
    /* rebuild the running CRC: header, LEN, INST, then ERR ID data CRC per servo */
    size_t total_len = 1; /* INST */
    for (size_t k = 0; k < n; k++)
        total_len += (size_t)lengths[k] + 4u;
    if (total_len != (size_t)p->n_params + 1u + 1u + 2u) /* INST + ERR + params + final CRC */
        return 0;
    uint16_t crc = 0;
    if (!running) {
        uint8_t head[8] = {0xFF, 0xFF, 0xFD, 0x00, STRIDE_DXL_BROADCAST_ID, 0, 0, STRIDE_DXL_STATUS};
        stride_dxl_put16(&head[5], (uint16_t)total_len);
        crc = stride_dxl_crc16(0, head, sizeof head);
        /* the packet's params start after the first ERR byte; treat ERR as params[-1]. From
         * there the running CRC covers the params as they lie (a part's CRC, then the next
         * part's ERR, ID and data), so each part takes one CRC call up to its check point */
        crc = stride_dxl_crc16(crc, &p->error, 1);
    }
    size_t i = 0;    /* index into params of the current part's ID byte */
    size_t done = 0; /* params covered by crc */
    for (size_t k = 0; k < n; k++) {
        bool last = k + 1 == n;
        size_t need = 1u + lengths[k] + (last ? 0u : 2u + 1u); /* ID data [CRC ERR_next] */
        if (i + need > p->n_params)
            return k;
        size_t c = i + 1u + lengths[k]; /* this part's CRC */
        if (!running && !last) {
            crc = stride_dxl_crc16(crc, &p->params[done], c - done);
            done = c;
        } else if (!last) {
            crc = running[k];
        }
        out[k].id = p->params[i];
        out[k].error = i ? p->params[i - 1] : p->error;
        out[k].data = &p->params[i + 1];
        if (!last) {
            if (stride_dxl_get16(&p->params[c]) != crc)
                return k;
            i = c + 3;
        }
    }
    return n; /* the last CRC is the packet CRC, checked by the decoder */
}
