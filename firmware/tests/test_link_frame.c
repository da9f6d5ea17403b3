/* Serial framing of the host link: CRC check value, round trips of every DLC, refusal of
 * corrupted records, and resynchronisation: 10,000 random garbage bytes interleaved with
 * valid frames lose no valid frame and keep their order. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>
#include "stride_link_frame.h"

static uint32_t rng = 12345u;
static uint32_t next_rand(void)
{
    rng = rng * 1664525u + 1013904223u;
    return rng >> 8;
}

static stride_can_frame random_frame(void)
{
    stride_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = (uint16_t)(next_rand() % (STRIDE_CAN_MAX_ID + 1));
    f.dlc = (uint8_t)(next_rand() % 9);
    for (int i = 0; i < f.dlc; i++) f.data[i] = (next_rand() & 3) ? (uint8_t)next_rand() : 0; /* plenty of zeros */
    return f;
}

static int decode_all(stride_link_deframer *d, const uint8_t *b, size_t n, stride_can_frame *out, int max)
{
    int k = 0;
    for (size_t i = 0; i < n; i++) {
        stride_can_frame f;
        if (stride_link_deframer_push(d, b[i], &f)) {
            if (k < max) out[k] = f;
            k++;
        }
    }
    return k;
}

static void crc_check_value(void **state)
{
    (void)state;
    assert_int_equal(stride_crc16_ccitt((const uint8_t *)"123456789", 9, 0xFFFFu), 0x29B1);
}

/* The table-driven CRC against the bitwise definition: every single byte from every start
 * value's high byte, and pseudo-random records of every length a frame has, chained. */
static uint16_t crc_bitwise(const uint8_t *data, size_t n, uint16_t crc)
{
    for (size_t i = 0; i < n; i++) {
        crc ^= (uint16_t)((uint16_t)data[i] << 8);
        for (int b = 0; b < 8; b++)
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

static void crc_matches_bitwise(void **state)
{
    (void)state;
    for (unsigned b = 0; b < 256; b++)
        for (unsigned hi = 0; hi < 256; hi++) {
            uint8_t d = (uint8_t)b;
            uint16_t init = (uint16_t)(hi << 8 | (b ^ 0x5Au));
            assert_int_equal(stride_crc16_ccitt(&d, 1, init), crc_bitwise(&d, 1, init));
        }
    uint8_t buf[64];
    uint32_t x = 12345u;
    uint16_t a = 0xFFFFu, c = 0xFFFFu;
    for (size_t n = 0; n <= sizeof buf; n++) {
        for (size_t i = 0; i < n; i++) {
            x = x * 1103515245u + 12345u;
            buf[i] = (uint8_t)(x >> 16);
        }
        a = stride_crc16_ccitt(buf, n, a);
        c = crc_bitwise(buf, n, c);
        assert_int_equal(a, c);
    }
}

static void round_trip_every_dlc(void **state)
{
    (void)state;
    stride_link_deframer d;
    stride_link_deframer_init(&d);
    for (int n = 0; n < 2000; n++) {
        stride_can_frame f = random_frame();
        if (n < 9) f.dlc = (uint8_t)n;
        if (n == 9) f.id = STRIDE_CAN_MAX_ID;
        uint8_t enc[STRIDE_LINK_FRAME_MAX_ENCODED];
        size_t len = stride_link_frame_encode(&f, enc);
        assert_true(len >= 7 && len <= STRIDE_LINK_FRAME_MAX_ENCODED);
        assert_int_equal(enc[0], 0);
        assert_int_equal(enc[len - 1], 0);
        for (size_t i = 1; i + 1 < len; i++) assert_int_not_equal(enc[i], 0);
        stride_can_frame g;
        assert_int_equal(decode_all(&d, enc, len, &g, 1), 1);
        assert_int_equal(g.id, f.id);
        assert_int_equal(g.dlc, f.dlc);
        assert_memory_equal(g.data, f.data, f.dlc);
    }
    assert_int_equal(d.frames_ok, 2000);
    assert_int_equal(d.bad_crc + d.malformed, 0);
}

static void encoder_refuses_invalid(void **state)
{
    (void)state;
    uint8_t enc[STRIDE_LINK_FRAME_MAX_ENCODED];
    stride_can_frame f = {.id = 0x800, .dlc = 1};
    assert_int_equal(stride_link_frame_encode(&f, enc), 0);
    f.id = 1;
    f.dlc = 9;
    assert_int_equal(stride_link_frame_encode(&f, enc), 0);
}

static void corruption_is_counted_not_accepted(void **state)
{
    (void)state;
    stride_link_deframer d;
    stride_link_deframer_init(&d);
    int rejected = 0;
    for (int n = 0; n < 500; n++) {
        stride_can_frame f = random_frame();
        uint8_t enc[STRIDE_LINK_FRAME_MAX_ENCODED];
        size_t len = stride_link_frame_encode(&f, enc);
        size_t at = 1 + next_rand() % (len - 2);
        uint8_t flip = (uint8_t)(1u << (next_rand() % 8));
        if (enc[at] == flip) flip = (uint8_t)(flip == 0x80u ? 0x40u : (unsigned)flip << 1); /* keep the byte non-zero */
        enc[at] ^= flip;
        stride_can_frame g;
        int got = decode_all(&d, enc, len, &g, 1);
        if (got == 0) rejected++;
    }
    /* CRC-16 catches every single-bit error in records this short */
    assert_int_equal(rejected, 500);
    assert_int_equal(d.bad_crc + d.malformed, 500);
}

static void overlong_and_truncated_records(void **state)
{
    (void)state;
    stride_link_deframer d;
    stride_link_deframer_init(&d);
    uint8_t junk[40];
    memset(junk, 0x55, sizeof junk);
    stride_can_frame g, f = {.id = 0x123, .dlc = 3, .data = {1, 0, 2}};
    assert_int_equal(decode_all(&d, junk, sizeof junk, &g, 1), 0);
    uint8_t enc[STRIDE_LINK_FRAME_MAX_ENCODED];
    size_t len = stride_link_frame_encode(&f, enc);
    assert_int_equal(decode_all(&d, enc, len, &g, 1), 1); /* its leading zero ended the junk */
    assert_int_equal(d.malformed, 1);
    assert_int_equal(decode_all(&d, enc, len - 4, &g, 1), 0); /* cut short ... */
    assert_int_equal(decode_all(&d, enc, len, &g, 1), 1);     /* ... the next one is whole */
    assert_int_equal(g.id, 0x123);
    assert_int_equal(d.bad_crc + d.malformed, 2);
}

static void garbage_interleaved_loses_nothing(void **state)
{
    (void)state;
    enum { N_FRAMES = 600, GARBAGE = 10000 };
    static uint8_t stream[GARBAGE + N_FRAMES * STRIDE_LINK_FRAME_MAX_ENCODED];
    static stride_can_frame sent[N_FRAMES], got[N_FRAMES + 8];
    size_t n = 0;
    int garbage_left = GARBAGE;
    rng = 777u;
    for (int k = 0; k < N_FRAMES; k++) {
        int chunk = (k == N_FRAMES - 1) ? garbage_left : (int)(next_rand() % 34);
        if (chunk > garbage_left) chunk = garbage_left;
        for (int i = 0; i < chunk; i++) stream[n++] = (uint8_t)next_rand();
        garbage_left -= chunk;
        sent[k] = random_frame();
        n += stride_link_frame_encode(&sent[k], &stream[n]);
    }
    assert_int_equal(garbage_left, 0);
    stride_link_deframer d;
    stride_link_deframer_init(&d);
    int k = decode_all(&d, stream, n, got, N_FRAMES + 8);
    assert_int_equal(k, N_FRAMES);
    for (int i = 0; i < N_FRAMES; i++) {
        assert_int_equal(got[i].id, sent[i].id);
        assert_int_equal(got[i].dlc, sent[i].dlc);
        assert_memory_equal(got[i].data, sent[i].data, sent[i].dlc);
    }
    assert_true(d.bad_crc + d.malformed > 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(crc_check_value),
        cmocka_unit_test(crc_matches_bitwise),
        cmocka_unit_test(round_trip_every_dlc),
        cmocka_unit_test(encoder_refuses_invalid),
        cmocka_unit_test(corruption_is_counted_not_accepted),
        cmocka_unit_test(overlong_and_truncated_records),
        cmocka_unit_test(garbage_interleaved_loses_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
