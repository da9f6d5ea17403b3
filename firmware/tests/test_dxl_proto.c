/* Tests of stride_dxl_proto against the ROBOTIS e-manual's example packets and CRC check
 * value, byte stuffing both ways, and the decoder's resynchronisation after garbage,
 * truncated packets, bad CRCs and split delivery. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "stride_dxl_proto.h"

static const uint8_t PING[] = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E};
static const uint8_t PING_REPLY[] = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D};

static stride_dxl_decoder dec;
static stride_dxl_packet pkt;

/* a status packet built the same way the servos do (stuffed body: 55 ERR params) */
static size_t status_packet(uint8_t *out, size_t cap, uint8_t id, uint8_t err, const uint8_t *params, size_t n)
{
    uint8_t body[300];
    body[0] = err;
    memcpy(&body[1], params, n);
    size_t len = stride_dxl_encode(out, cap, id, STRIDE_DXL_STATUS, body, n + 1);
    return len;
}

static void test_crc_check_value(void **s)
{
    (void)s;
    assert_int_equal(stride_dxl_crc16(0, (const uint8_t *)"123456789", 9), 0xFEE8);
    /* running CRC over pieces equals CRC over the whole */
    uint16_t c = stride_dxl_crc16(0, (const uint8_t *)"1234", 4);
    assert_int_equal(stride_dxl_crc16(c, (const uint8_t *)"56789", 5), 0xFEE8);
}

static void test_encode_ping_example(void **s)
{
    (void)s;
    uint8_t out[32];
    size_t n = stride_dxl_encode(out, sizeof out, 1, STRIDE_DXL_PING, NULL, 0);
    assert_int_equal(n, sizeof PING);
    assert_memory_equal(out, PING, sizeof PING);
    /* too small a buffer and a bad ID are refused */
    assert_int_equal(stride_dxl_encode(out, 9, 1, STRIDE_DXL_PING, NULL, 0), 0);
    assert_int_equal(stride_dxl_encode(out, sizeof out, 0xFF, STRIDE_DXL_PING, NULL, 0), 0);
}

static void test_decode_ping_reply_example(void **s)
{
    (void)s;
    stride_dxl_decoder_init(&dec);
    assert_int_equal(stride_dxl_decoder_push(&dec, PING_REPLY, sizeof PING_REPLY), sizeof PING_REPLY);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.id, 1);
    assert_int_equal(pkt.inst, STRIDE_DXL_STATUS);
    assert_int_equal(pkt.error, 0);
    assert_int_equal(pkt.n_params, 3);
    assert_int_equal(stride_dxl_get16(pkt.params), 1030); /* model number 0x0406 (XM430-W210) */
    assert_int_equal(pkt.params[2], 0x26);                /* firmware 38 */
    assert_false(stride_dxl_decoder_next(&dec, &pkt));
    /* the same reply built by our encoder is byte-identical */
    uint8_t out[32];
    const uint8_t p[] = {0x06, 0x04, 0x26};
    assert_int_equal(status_packet(out, sizeof out, 1, 0, p, 3), sizeof PING_REPLY);
    assert_memory_equal(out, PING_REPLY, sizeof PING_REPLY);
}

static void test_stuffing_encode_and_decode(void **s)
{
    (void)s;
    const uint8_t data[] = {0xE0, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x01}; /* WRITE addr 224: FF FF FD FD 01 */
    uint8_t out[64];
    size_t n = stride_dxl_encode(out, sizeof out, 3, STRIDE_DXL_WRITE, data, sizeof data);
    /* one stuffing byte after FF FF FD: FF FF FD FD FD 01 on the wire, LEN counts it */
    const uint8_t wire_body[] = {0x03, 0xE0, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0xFD, 0x01};
    assert_int_equal(n, 7 + sizeof wire_body + 2);
    assert_memory_equal(&out[7], wire_body, sizeof wire_body);
    assert_int_equal(stride_dxl_get16(&out[5]), sizeof wire_body + 2);
    stride_dxl_decoder_init(&dec);
    stride_dxl_decoder_push(&dec, out, n);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.inst, STRIDE_DXL_WRITE);
    assert_int_equal(pkt.n_params, sizeof data);
    assert_memory_equal(pkt.params, data, sizeof data);
    /* a status packet whose data holds the pattern twice */
    const uint8_t p2[] = {0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD, 0x00};
    n = status_packet(out, sizeof out, 9, 0, p2, sizeof p2);
    assert_int_equal(n, 11 + sizeof p2 + 2);
    stride_dxl_decoder_push(&dec, out, n);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.n_params, sizeof p2);
    assert_memory_equal(pkt.params, p2, sizeof p2);
}

static void test_resync_after_garbage_partial_and_bad_crc(void **s)
{
    (void)s;
    stride_dxl_decoder_init(&dec);
    const uint8_t garbage[] = {0x00, 0xFF, 0x13, 0xFF, 0xFF, 0xFD, 0x07, 0xFF, 0xFF};
    uint8_t good[32], other[32], bad[32];
    const uint8_t p[] = {0x10, 0x20, 0x30, 0x40};
    size_t ng = status_packet(good, sizeof good, 5, 0, p, 4);
    size_t no = status_packet(other, sizeof other, 6, 0x80, p, 4);
    size_t nb = status_packet(bad, sizeof bad, 7, 0, p, 4);
    bad[nb - 1] ^= 0x5A;
    stride_dxl_decoder_push(&dec, garbage, sizeof garbage);
    stride_dxl_decoder_push(&dec, other, 9);          /* truncated: only 9 bytes of it */
    stride_dxl_decoder_push(&dec, bad, nb);           /* CRC fails */
    stride_dxl_decoder_push(&dec, good, 6);           /* the good one in two pieces */
    assert_false(stride_dxl_decoder_next(&dec, &pkt));
    stride_dxl_decoder_push(&dec, &good[6], ng - 6);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.id, 5);
    assert_memory_equal(pkt.params, p, 4);
    /* two checksum failures: the truncated packet (its LEN reached into the next one) and the bad one */
    assert_int_equal(dec.crc_errors, 2);
    assert_false(stride_dxl_decoder_next(&dec, &pkt));
    /* then a full packet from another ID decodes too (the driver filters IDs) */
    stride_dxl_decoder_push(&dec, other, no);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.id, 6);
    assert_int_equal(pkt.error, 0x80);
}

static void test_bad_length_and_overflow(void **s)
{
    (void)s;
    stride_dxl_decoder_init(&dec);
    /* LEN = 2 (too short) and LEN = 0xFFFF (too long) are skipped */
    const uint8_t junk[] = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x02, 0x00, 0xFF, 0xFF, 0xFD, 0x00, 0x01, 0xFF, 0xFF};
    stride_dxl_decoder_push(&dec, junk, sizeof junk);
    assert_false(stride_dxl_decoder_next(&dec, &pkt));
    stride_dxl_decoder_push(&dec, PING_REPLY, sizeof PING_REPLY);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.id, 1);
    /* a header claiming 1000 bytes that never come, then a full buffer of noise: progress */
    const uint8_t big[] = {0xFF, 0xFF, 0xFD, 0x00, 0x02, 0xE8, 0x03};
    stride_dxl_decoder_push(&dec, big, sizeof big);
    uint8_t noise[64];
    memset(noise, 0x11, sizeof noise);
    for (int k = 0; k < 40; k++) {
        size_t off = 0;
        while (off < sizeof noise) {
            off += stride_dxl_decoder_push(&dec, &noise[off], sizeof noise - off);
            (void)stride_dxl_decoder_next(&dec, &pkt);
        }
    }
    stride_dxl_decoder_push(&dec, PING_REPLY, sizeof PING_REPLY);
    bool found = false;
    for (int k = 0; k < 4 && !found; k++)
        found = stride_dxl_decoder_next(&dec, &pkt);
    /* the 1000-byte claim may have swallowed the reply; a second copy must decode */
    if (!found) {
        stride_dxl_decoder_push(&dec, PING_REPLY, sizeof PING_REPLY);
        found = stride_dxl_decoder_next(&dec, &pkt);
    }
    assert_true(found);
    assert_int_equal(pkt.id, 1);
}

static void test_echo_of_instruction_is_decoded_as_instruction(void **s)
{
    (void)s;
    stride_dxl_decoder_init(&dec);
    stride_dxl_decoder_push(&dec, PING, sizeof PING);
    stride_dxl_decoder_push(&dec, PING_REPLY, sizeof PING_REPLY);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.inst, STRIDE_DXL_PING);
    assert_int_equal(pkt.n_params, 0);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.inst, STRIDE_DXL_STATUS);
}

/* a fast sync read reply for ids 1, 2 with 2 data bytes each, built per the e-manual */
static size_t fast_reply(uint8_t *out, uint8_t err2)
{
    const uint8_t ids[2] = {1, 2};
    const uint8_t data[2][2] = {{0xFF, 0xFF}, {0xFD, 0x34}};
    size_t k = 0;
    const uint8_t head[] = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0, 0, 0x55};
    memcpy(out, head, sizeof head);
    stride_dxl_put16(&out[5], (uint16_t)(1 + 2 * (2 + 4)));
    k = sizeof head;
    for (int i = 0; i < 2; i++) {
        out[k++] = i ? err2 : 0;
        out[k++] = ids[i];
        out[k++] = data[i][0];
        out[k++] = data[i][1];
        stride_dxl_put16(&out[k], stride_dxl_crc16(0, out, k));
        k += 2;
    }
    return k;
}

static void test_fast_reply_split(void **s)
{
    (void)s;
    uint8_t out[64];
    size_t n = fast_reply(out, 0x80);
    stride_dxl_decoder_init(&dec);
    stride_dxl_decoder_push(&dec, out, n);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(pkt.id, 0xFE);
    const uint16_t lens[2] = {2, 2};
    stride_dxl_fast_part parts[2];
    assert_int_equal(stride_dxl_fast_split(&pkt, lens, 2, parts), 2);
    assert_int_equal(parts[0].id, 1);
    assert_int_equal(parts[1].id, 2);
    assert_int_equal(parts[1].error, 0x80);
    /* FF FF then FD: not stuffed in a fast reply, so not unstuffed either */
    assert_int_equal(stride_dxl_get16(parts[0].data), 0xFFFF);
    assert_int_equal(stride_dxl_get16(parts[1].data), 0x34FD);
    /* wrong lengths are refused */
    const uint16_t wrong[2] = {2, 3};
    assert_int_equal(stride_dxl_fast_split(&pkt, wrong, 2, parts), 0);
    /* a corrupted intermediate CRC (packet CRC recomputed) stops the split at that servo */
    out[8 + 4] ^= 0x01;
    stride_dxl_put16(&out[n - 2], stride_dxl_crc16(0, out, n - 2));
    stride_dxl_decoder_push(&dec, out, n);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_int_equal(stride_dxl_fast_split(&pkt, lens, 2, parts), 0);
}

/* With the reply's layout given (as the bus driver does), the decoder keeps the running CRC
 * at each servo's check point and the split from it is the split from scratch: both parts
 * of a good reply, and the stop at a corrupted intermediate CRC. */
static void test_fast_reply_checkpoints(void **s)
{
    (void)s;
    uint8_t out[64];
    const uint16_t lens[2] = {2, 2};
    stride_dxl_fast_part parts[2], again[2];
    for (int corrupt = 0; corrupt < 2; corrupt++) {
        size_t n = fast_reply(out, 0x80);
        if (corrupt) {
            out[8 + 4] ^= 0x01;
            stride_dxl_put16(&out[n - 2], stride_dxl_crc16(0, out, n - 2));
        }
        stride_dxl_decoder_init(&dec);
        stride_dxl_decoder_expect_fast(&dec, lens, 2);
        stride_dxl_decoder_reset(&dec); /* keeps the layout */
        stride_dxl_decoder_push(&dec, out, n);
        assert_true(stride_dxl_decoder_next(&dec, &pkt));
        assert_true(dec.fast_have);
        size_t ok = stride_dxl_fast_split(&pkt, lens, 2, parts);
        assert_int_equal(ok, corrupt ? 0 : 2);
        assert_int_equal(stride_dxl_fast_split_checked(&pkt, lens, 2, again, dec.fast_crc), ok);
        for (size_t k = 0; k < ok; k++) {
            assert_int_equal(again[k].id, parts[k].id);
            assert_int_equal(again[k].error, parts[k].error);
            assert_ptr_equal(again[k].data, parts[k].data);
        }
        /* a bad packet CRC is still a CRC error, the layout given or not */
        out[n - 1] ^= 0x01;
        uint32_t errs = dec.crc_errors;
        stride_dxl_decoder_push(&dec, out, n);
        assert_false(stride_dxl_decoder_next(&dec, &pkt));
        assert_false(dec.fast_have);
        assert_int_equal(dec.crc_errors, errs + 1);
    }
    /* a layout of another length: the reply is checked whole, as without one */
    const uint16_t other[2] = {2, 3};
    size_t n = fast_reply(out, 0);
    stride_dxl_decoder_init(&dec);
    stride_dxl_decoder_expect_fast(&dec, other, 2);
    stride_dxl_decoder_push(&dec, out, n);
    assert_true(stride_dxl_decoder_next(&dec, &pkt));
    assert_false(dec.fast_have);
}

/* A fast reply of n servos with data lengths len[] (data bytes kept below 0xFD: no
 * stuffing), each servo's CRC over everything before it; returns its length. */
static size_t fast_reply_of(uint8_t *out, const uint16_t *len, size_t n, uint8_t seed)
{
    const uint8_t head[] = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0, 0, 0x55};
    memcpy(out, head, sizeof head);
    size_t total = sizeof head;
    for (size_t i = 0; i < n; i++) total += 4u + len[i];
    stride_dxl_put16(&out[5], (uint16_t)(total - 7)); /* INST, then everything to the end */
    size_t k = sizeof head;
    for (size_t i = 0; i < n; i++) {
        out[k++] = 0;
        out[k++] = (uint8_t)(1 + i);
        for (size_t b = 0; b < len[i]; b++) out[k++] = (uint8_t)((seed + 37u * i + 11u * b) % 0xFDu);
        stride_dxl_put16(&out[k], stride_dxl_crc16(0, out, k));
        k += 2;
    }
    return k;
}

/* The running CRC at every check point is the CRC from scratch over the bytes before it,
 * for every servo count and data length (one length for all, as a fast sync read, and
 * lengths that differ, as a fast bulk read: the decoder counts the two apart), and the
 * split from it takes every part. */
static void test_fast_reply_running_crcs(void **s)
{
    (void)s;
    static uint8_t out[STRIDE_DXL_RX_BUF];
    uint16_t len[STRIDE_DXL_MAX_PARTS];
    stride_dxl_fast_part parts[STRIDE_DXL_MAX_PARTS];
    int runs = 0;
    for (size_t n = 1; n <= 12; n++) {
        for (int mixed = 0; mixed < 2; mixed++) {
            /* 0 to 12 bytes of data: the driver's reads (4 and 10, 5 and 11 with the tag) run
             * with their counts constants, the other lengths through the general loops */
            for (uint16_t l0 = 0; l0 <= 12; l0++) {
                for (size_t i = 0; i < n; i++) len[i] = mixed ? (uint16_t)((l0 + 3u * i) % 13u) : l0;
                const size_t total = fast_reply_of(out, len, n, (uint8_t)(n + l0));
                stride_dxl_decoder_init(&dec);
                stride_dxl_decoder_expect_fast(&dec, len, n);
                stride_dxl_decoder_push(&dec, out, total);
                assert_true(stride_dxl_decoder_next(&dec, &pkt));
                assert_true(dec.fast_have);
                size_t at = 8;
                for (size_t k = 0; k + 1 < n; k++) {
                    at += 2u + len[k];
                    assert_int_equal(dec.fast_crc[k], stride_dxl_crc16(0, out, at));
                    assert_int_equal(dec.fast_crc[k], stride_dxl_get16(&out[at]));
                    at += 2;
                }
                assert_int_equal(stride_dxl_fast_split_checked(&pkt, len, n, parts, dec.fast_crc), n);
                for (size_t k = 0; k < n; k++) assert_int_equal(parts[k].id, 1 + k);
                runs++;
            }
        }
    }
    assert_int_equal(runs, 12 * 2 * 13);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc_check_value),
        cmocka_unit_test(test_fast_reply_checkpoints),
        cmocka_unit_test(test_fast_reply_running_crcs),
        cmocka_unit_test(test_encode_ping_example),
        cmocka_unit_test(test_decode_ping_reply_example),
        cmocka_unit_test(test_stuffing_encode_and_decode),
        cmocka_unit_test(test_resync_after_garbage_partial_and_bad_crc),
        cmocka_unit_test(test_bad_length_and_overflow),
        cmocka_unit_test(test_echo_of_instruction_is_decoded_as_instruction),
        cmocka_unit_test(test_fast_reply_split),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
