/* The STM32F4 port's bxCAN driver (ports/stm32f4/stm32f4_can.c) on the host: the port's own
 * code, its registers a block of ordinary memory mapped where CAN1 sits on the chip, the
 * receive interrupt called by hand as the NVIC would, one FIFO slot filled at a time. QEMU's
 * netduinoplus2 has no CAN model, so this is the only place the driver runs before a real
 * board: the bit timing and filter it writes (read against RM0090), the frames it takes in
 * and drops, its ring, and which mailbox a frame goes out in. */
#define _GNU_SOURCE /* mmap's MAP_ANONYMOUS and MAP_FIXED_NOREPLACE (stm32f4_fake_periph.h) */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "stm32f4_fake_periph.h"

#include "../ports/stm32f4/stm32f4_can.c"

static int irq_enabled = -1;
void stm32f4_irq_enable(int irq, uint8_t priority)
{
    (void)priority;
    irq_enabled = irq;
}

#define CAN_BLOCK 0x400u

static int setup(void **state)
{
    (void)state;
    memset((void *)(uintptr_t)CAN1_BASE, 0, CAN_BLOCK);
    head = tail = 0;
    overruns = 0;
    irq_enabled = -1;
    return 0;
}

/* What the receive interrupt finds: one frame in FIFO 0's output slot. */
static void land(uint32_t rir, uint8_t dlc, const uint8_t data[8])
{
    uint32_t lo = 0, hi = 0;
    for (int i = 0; i < 4; i++) {
        lo |= (uint32_t)data[i] << (8 * i);
        hi |= (uint32_t)data[4 + i] << (8 * i);
    }
    CAN_RI0R = rir;
    CAN_RDT0R = dlc;
    CAN_RDL0R = lo;
    CAN_RDH0R = hi;
    CAN_RF0R = 1u; /* FMP0: one pending; the driver's RFOM0 write (bit 5) leaves none */
    CAN1_RX0_IRQHandler();
}

static const uint8_t PAYLOAD[8] = {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88};

/* 500 kbit/s from APB1's 42 MHz: prescaler 6, 14 quanta (sync 1, BS1 11, BS2 2, SJW 1),
 * sampled at 86 %. The filter passes standard data frames only, to FIFO 0, and the FIFO 0
 * interrupt is on. The controller here never leaves initialisation mode (INAK stays set),
 * which init reports. */
static void test_init_writes_bit_timing_and_a_standard_frames_filter(void **state)
{
    (void)state;
    CAN_MSR = 1u; /* INAK: acknowledges initialisation mode at once, and never leaves it */
    assert_false(stm32f4_can_init(42000000u, 500000u));
    const uint32_t btr = CAN_BTR;
    assert_int_equal(btr & 0x3FFu, 6u - 1u);            /* BRP */
    assert_int_equal((btr >> 16) & 15u, 11u - 1u);      /* TS1 */
    assert_int_equal((btr >> 20) & 7u, 2u - 1u);        /* TS2 */
    assert_int_equal((btr >> 24) & 3u, 0u);             /* SJW 1 */
    assert_int_equal(btr & (3u << 30), 0u);             /* not loop-back, not silent */
    const uint32_t quanta = 1u + 11u + 2u;
    assert_int_equal(42000000u / (6u * quanta), 500000u);
    /* MCR: ABOM (bus-off recovery) and TXFP (mailboxes in request order); INRQ cleared to leave */
    assert_int_equal(CAN_MCR & ((1u << 6) | (1u << 2) | 1u), (1u << 6) | (1u << 2));
    assert_int_equal(CAN_FMR & 1u, 0u);                  /* filters out of init mode */
    assert_int_equal(CAN_FA1R & 1u, 1u);                 /* bank 0 active */
    assert_int_equal(CAN_FS1R & 1u, 1u);                 /* 32-bit */
    assert_int_equal(CAN_FM1R & 1u, 0u);                 /* mask mode */
    assert_int_equal(CAN_FFA1R & 1u, 0u);                /* FIFO 0 */
    assert_int_equal(CAN_FR1(0), 0u);                    /* IDE = RTR = 0 wanted ... */
    assert_int_equal(CAN_FR2(0), (1u << 2) | (1u << 1)); /* ... and only they compared */
    assert_int_equal(CAN_IER, 1u << 1);                  /* FMPIE0 */
    assert_int_equal(irq_enabled, -1);                   /* not while init failed */
}

/* No CAN clock (or QEMU): initialisation mode is never acknowledged, and init says so
 * before writing the bit timing. */
static void test_init_fails_when_never_acknowledged(void **state)
{
    (void)state;
    CAN_MSR = 0u;
    assert_false(stm32f4_can_init(42000000u, 500000u));
    assert_int_equal(CAN_BTR, 0u);
    assert_int_equal(CAN_IER, 0u);
    assert_int_equal(irq_enabled, -1);
}

/* A bit rate the APB clock cannot divide into 14 quanta is refused. */
static void test_init_refuses_an_impossible_rate(void **state)
{
    (void)state;
    CAN_MSR = 1u;
    assert_false(stm32f4_can_init(42000000u, 5000000u)); /* 42 MHz / 70 MHz: no prescaler */
    assert_int_equal(CAN_BTR, 0u);
}

/* A standard data frame comes out as it went in: identifier, length, bytes. */
static void test_rx_standard_frame(void **state)
{
    (void)state;
    land(0x5A3u << 21, 6, PAYLOAD);
    stride_can_frame f;
    assert_true(stm32f4_can_recv(&f));
    assert_int_equal(f.id, 0x5A3u);
    assert_int_equal(f.dlc, 6);
    assert_memory_equal(f.data, PAYLOAD, 6);
    assert_false(stm32f4_can_recv(&f));
    assert_int_equal(CAN_RF0R, 1u << 5); /* the slot released */
}

/* Extended and remote frames are released and dropped: another device's 29-bit frame whose
 * top bits happen to read as the link's identifier must not reach the link. */
static void test_rx_drops_extended_and_remote_frames(void **state)
{
    (void)state;
    land((0x5A3u << 21) | (0x1234u << 3) | CAN_RIR_IDE, 8, PAYLOAD);
    land((0x123u << 21) | CAN_RIR_RTR, 0, PAYLOAD);
    stride_can_frame f;
    assert_false(stm32f4_can_recv(&f));
    assert_int_equal(CAN_RF0R, 1u << 5);
    land(0x123u << 21, 8, PAYLOAD);
    assert_true(stm32f4_can_recv(&f));
    assert_int_equal(f.id, 0x123u);
    assert_int_equal(overruns, 0u);
}

/* A length code over 8 (legal on the bus, meaning 8) reads as 8. */
static void test_rx_length_code_over_eight_reads_eight(void **state)
{
    (void)state;
    land(0x10u << 21, 15, PAYLOAD);
    stride_can_frame f;
    assert_true(stm32f4_can_recv(&f));
    assert_int_equal(f.dlc, 8);
    assert_memory_equal(f.data, PAYLOAD, 8);
}

/* The ring keeps the oldest frames when the reader falls behind and counts what it lost;
 * frames come out in order, across the ring's end. */
static void test_rx_ring_order_and_overrun(void **state)
{
    (void)state;
    uint8_t d[8] = {0};
    stride_can_frame f;
    uint16_t next_in = 0, next_out = 0;
    for (int round = 0; round < 5; round++) { /* round the ring several times */
        for (int k = 0; k < 20; k++, next_in++) {
            d[0] = (uint8_t)next_in;
            land((uint32_t)(next_in & 0x7FFu) << 21, 1, d);
        }
        while (stm32f4_can_recv(&f)) {
            assert_int_equal(f.id, next_out & 0x7FFu);
            assert_int_equal(f.data[0], (uint8_t)next_out);
            next_out++;
        }
    }
    assert_int_equal(next_out, next_in);
    assert_int_equal(overruns, 0u);
    for (unsigned k = 0; k < STM32F4_CAN_RX_RING + 4u; k++) land((0x100u + k) << 21, 0, d);
    unsigned got = 0;
    while (stm32f4_can_recv(&f)) {
        assert_int_equal(f.id, 0x100u + got);
        got++;
    }
    assert_int_equal(got, STM32F4_CAN_RX_RING - 1u); /* one slot tells full from empty */
    assert_int_equal(overruns, 5u);
}

/* A frame goes into the first empty mailbox (TMEx), identifier in STID with IDE = RTR = 0
 * and TXRQ set, length and bytes in order; with every mailbox busy, send says so and writes
 * nothing. */
static void test_tx_first_empty_mailbox(void **state)
{
    (void)state;
    stride_can_frame f = {.id = 0x2C5u, .dlc = 5};
    memcpy(f.data, PAYLOAD, 8);
    CAN_TSR = (1u << 27) | (1u << 28); /* mailbox 0 busy, 1 and 2 empty */
    assert_true(stm32f4_can_send(&f));
    assert_int_equal(CAN_TIR(1), (0x2C5u << 21) | 1u);
    assert_int_equal(CAN_TDTR(1) & 15u, 5u);
    assert_int_equal(CAN_TDTR(1) & (1u << 8), 0u); /* no time stamp in the data */
    assert_int_equal(CAN_TDLR(1), 0x44332211u);
    assert_int_equal(CAN_TDHR(1), 0x88776655u);
    assert_int_equal(CAN_TIR(0), 0u);
    assert_int_equal(CAN_TIR(2), 0u);
    CAN_TSR = 0u; /* all three busy */
    f.id = 0x111u;
    assert_false(stm32f4_can_send(&f));
    assert_int_equal(CAN_TIR(0) | CAN_TIR(2), 0u);
    assert_int_equal(CAN_TIR(1), (0x2C5u << 21) | 1u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_init_writes_bit_timing_and_a_standard_frames_filter, setup),
        cmocka_unit_test_setup(test_init_fails_when_never_acknowledged, setup),
        cmocka_unit_test_setup(test_init_refuses_an_impossible_rate, setup),
        cmocka_unit_test_setup(test_rx_standard_frame, setup),
        cmocka_unit_test_setup(test_rx_drops_extended_and_remote_frames, setup),
        cmocka_unit_test_setup(test_rx_length_code_over_eight_reads_eight, setup),
        cmocka_unit_test_setup(test_rx_ring_order_and_overrun, setup),
        cmocka_unit_test_setup(test_tx_first_empty_mailbox, setup),
    };
    return cmocka_run_group_tests(tests, stm32f4_fake_periph_map, NULL);
}
