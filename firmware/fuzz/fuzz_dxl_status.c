/* fuzz_dxl_status: the Dynamixel status packet decoder (stride_dxl_proto) on an arbitrary
 * byte stream pushed in arbitrary chunks, and the split of fast sync/bulk read replies.
 * Input: byte 0 = number of fast-read parts, byte 1 = data length of each part, byte 2 =
 * chunk size; the rest is the stream. Properties: no out-of-bounds access or UB; packets
 * fit the buffer; a valid fast part points inside its packet, and the split from the
 * decoder's running CRCs (the layout given, as the bus driver does) is the same; the decoder always makes
 * progress (never a full buffer it cannot drain: that would hang the bus). */
#include "fuzz_common.h"
#include "stride_dxl_proto.h"

#define MAX_PARTS 32

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in in = {data, size};
    size_t n_parts = fz_u8(&in) % (MAX_PARTS + 1);
    uint16_t part_len = fz_u8(&in);
    size_t chunk = 1u + fz_u8(&in);
    static stride_dxl_decoder d;
    static stride_dxl_packet p;
    stride_dxl_decoder_init(&d);
    uint16_t lengths[MAX_PARTS];
    for (size_t k = 0; k < n_parts; k++) lengths[k] = part_len;
    stride_dxl_decoder_expect_fast(&d, lengths, n_parts);
    while (in.left) {
        size_t n = chunk < in.left ? chunk : in.left;
        size_t off = 0;
        while (off < n) {
            size_t took = stride_dxl_decoder_push(&d, in.p + off, n - off);
            off += took;
            int progressed = took > 0;
            while (stride_dxl_decoder_next(&d, &p)) {
                progressed = 1;
                FUZZ_CHECK(p.n_params <= STRIDE_DXL_MAX_PARAMS);
                FUZZ_CHECK(p.id <= 0xFEu);
                if (p.id == STRIDE_DXL_BROADCAST_ID && p.inst == STRIDE_DXL_STATUS && n_parts) {
                    stride_dxl_fast_part parts[MAX_PARTS];
                    size_t ok = stride_dxl_fast_split(&p, lengths, n_parts, parts);
                    FUZZ_CHECK(ok <= n_parts);
                    for (size_t k = 0; k < ok; k++)
                        FUZZ_CHECK(parts[k].data >= p.params && parts[k].data + part_len <= p.params + p.n_params);
                    if (d.fast_have) { /* the decoder's running CRCs give the same split */
                        stride_dxl_fast_part again[MAX_PARTS];
                        FUZZ_CHECK(stride_dxl_fast_split_checked(&p, lengths, n_parts, again, d.fast_crc) == ok);
                        for (size_t k = 0; k < ok; k++)
                            FUZZ_CHECK(again[k].id == parts[k].id && again[k].error == parts[k].error &&
                                       again[k].data == parts[k].data);
                    }
                }
            }
            /* the decoder must make room by itself: a full buffer with nothing decodable is a hang */
            FUZZ_CHECK(progressed || off == n);
        }
        in.p += n;
        in.left -= n;
    }
    return 0;
}
