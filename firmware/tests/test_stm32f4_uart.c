/* The STM32F4 port's USART rings (ports/stm32f4/stm32f4_uart.c) on the host: the port's own
 * code, its registers a block of ordinary memory mapped where USART1 sits on the chip, the
 * interrupt called by hand a byte at a time as the NVIC would. What QEMU cannot show: the
 * receive ring going round, the interrupt lapping a slow reader, the USART's overrun flag,
 * the transmit ring drained by the TXE interrupt, both at once, and the half-duplex line
 * released by the transmit-complete interrupt. */
#define _GNU_SOURCE /* mmap's MAP_ANONYMOUS and MAP_FIXED_NOREPLACE (stm32f4_fake_periph.h) */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "stm32f4_fake_periph.h"

#include "../ports/stm32f4/stm32f4_uart.c"

/* the board calls the ring code makes (nothing to drive on the host) */
static int dir_tx;
void stm32f4_bus_dir(bool tx) { dir_tx = tx; }
void stm32f4_irq_enable(int irq, uint8_t priority)
{
    (void)irq;
    (void)priority;
}

static stm32f4_uart u;

static int setup(void **state)
{
    (void)state;
    memset((void *)(uintptr_t)USART1_BASE, 0, 0x20);
    memset(&u, 0, sizeof u);
    stm32f4_uart_init(&u, USART1_BASE, IRQ_USART1, 84000000u, 4000000u, true);
    USART_SR(USART1_BASE) = USART_SR_TXE | USART_SR_TC; /* transmitter idle */
    return 0;
}

/* One received byte: the data register and its flag set, the interrupt taken. */
static void land(uint8_t b, uint32_t extra_sr)
{
    USART_DR(USART1_BASE) = b;
    USART_SR(USART1_BASE) = USART_SR_RXNE | USART_SR_TXE | USART_SR_TC | extra_sr;
    stm32f4_uart_irq(&u);
    USART_SR(USART1_BASE) = USART_SR_TXE | USART_SR_TC;
}

static uint8_t byte_of(uint32_t k) { return (uint8_t)(k * 7u + 3u); }

/* Bytes come out in the order they landed, across the ring's end many times over, read in
 * pieces of every size. */
static void test_rx_in_order_round_the_ring(void **state)
{
    (void)state;
    uint32_t sent = 0, got = 0;
    uint8_t buf[300];
    for (int round = 0; round < 40; round++) {
        const uint32_t n = 1u + (uint32_t)(round * 37) % 290u;
        for (uint32_t k = 0; k < n; k++) land(byte_of(sent++), 0);
        assert_int_equal(stm32f4_uart_rx_count(&u), sent - got);
        while (got < sent) {
            const size_t cap = 1u + (size_t)(got % 97u);
            const size_t r = stm32f4_uart_read(&u, buf, cap);
            assert_true(r > 0 && r <= cap);
            for (size_t k = 0; k < r; k++) assert_int_equal(buf[k], byte_of(got + (uint32_t)k));
            got += (uint32_t)r;
        }
        assert_int_equal(stm32f4_uart_rx_count(&u), 0);
    }
    assert_true(sent > 3u * STM32F4_UART_RING);
    assert_int_equal(stm32f4_uart_read(&u, buf, sizeof buf), 0);
    assert_int_equal(u.rx_overruns, 0);
    assert_int_equal(u.rx_lapped, 0);
}

/* A reader too slow for the ring: what waits is never more than the ring, the oldest bytes
 * are the ones lost, they are counted, and the reading goes on in order after them. */
static void test_rx_lapped_reader_loses_the_oldest(void **state)
{
    (void)state;
    const uint32_t extra = 10u, total = STM32F4_UART_RING + extra;
    for (uint32_t k = 0; k < total; k++) land(byte_of(k), 0);
    assert_int_equal(stm32f4_uart_rx_count(&u), STM32F4_UART_RING);
    static uint8_t buf[STM32F4_UART_RING + 16];
    size_t r = stm32f4_uart_read(&u, buf, sizeof buf);
    assert_int_equal(r, STM32F4_UART_RING);
    for (size_t k = 0; k < r; k++) assert_int_equal(buf[k], byte_of(extra + (uint32_t)k));
    assert_int_equal(u.rx_lapped, extra);
    assert_int_equal(stm32f4_uart_rx_count(&u), 0);
    /* and on: the next bytes follow, nothing more counted lost */
    for (uint32_t k = 0; k < 5; k++) land(byte_of(total + k), 0);
    r = stm32f4_uart_read(&u, buf, sizeof buf);
    assert_int_equal(r, 5);
    for (size_t k = 0; k < r; k++) assert_int_equal(buf[k], byte_of(total + (uint32_t)k));
    assert_int_equal(u.rx_lapped, extra);
    assert_int_equal(u.rx_overruns, 0);
}

/* The USART's own overrun (a byte lost in the shift register): counted, and the byte the
 * data register holds is still taken. */
static void test_rx_overrun_flag_counted(void **state)
{
    (void)state;
    land(0x11, 0);
    land(0x22, USART_SR_ORE);
    land(0x33, 0);
    uint8_t buf[8];
    assert_int_equal(stm32f4_uart_read(&u, buf, sizeof buf), 3);
    assert_int_equal(buf[0], 0x11);
    assert_int_equal(buf[1], 0x22);
    assert_int_equal(buf[2], 0x33);
    assert_int_equal(u.rx_overruns, 1);
    assert_int_equal(u.rx_lapped, 0);
}

/* An interrupt with nothing received (the transmitter's) leaves the receive ring alone. */
static void test_rx_no_byte_no_change(void **state)
{
    (void)state;
    USART_DR(USART1_BASE) = 0x5A;
    stm32f4_uart_irq(&u); /* RXNE clear */
    assert_int_equal(stm32f4_uart_rx_count(&u), 0);
}

/* A write the data register cannot take now waits in the transmit ring with the TXE
 * interrupt on; the interrupt sends it all once the register is free, last byte last, and
 * turns itself off. */
static void test_tx_queued_then_drained_by_interrupt(void **state)
{
    (void)state;
    uint8_t msg[40];
    for (size_t k = 0; k < sizeof msg; k++) msg[k] = (uint8_t)(0xA0u + k);
    USART_SR(USART1_BASE) = 0; /* busy: TXE clear */
    assert_int_equal(stm32f4_uart_write(&u, msg, sizeof msg), sizeof msg);
    assert_true(USART_CR1(USART1_BASE) & USART_CR1_TXEIE);
    assert_false(stm32f4_uart_tx_done(&u));
    USART_SR(USART1_BASE) = USART_SR_TXE | USART_SR_TC;
    stm32f4_uart_irq(&u);
    assert_int_equal(USART_DR(USART1_BASE), msg[sizeof msg - 1]);
    assert_false(USART_CR1(USART1_BASE) & USART_CR1_TXEIE);
    assert_true(stm32f4_uart_tx_done(&u));
    assert_int_equal(stm32f4_uart_rx_count(&u), 0);
}

/* A byte landing while the transmit ring waits: that entry only takes the byte (the usual
 * entry, no transmit work), and the TXE interrupt, still pending, sends the ring on the next
 * entry. Nothing is lost either way. */
static void test_rx_entry_leaves_tx_to_the_next(void **state)
{
    (void)state;
    uint8_t msg[12];
    for (size_t k = 0; k < sizeof msg; k++) msg[k] = (uint8_t)(0x40u + k);
    USART_SR(USART1_BASE) = 0; /* busy: TXE clear */
    assert_int_equal(stm32f4_uart_write(&u, msg, sizeof msg), sizeof msg);
    land(0x77, 0); /* TXE set by now too */
    assert_true(USART_CR1(USART1_BASE) & USART_CR1_TXEIE);
    assert_false(stm32f4_uart_tx_done(&u));
    assert_int_equal(stm32f4_uart_rx_count(&u), 1);
    stm32f4_uart_irq(&u); /* TXE with TXEIE: pending again at once */
    assert_int_equal(USART_DR(USART1_BASE), msg[sizeof msg - 1]);
    assert_false(USART_CR1(USART1_BASE) & USART_CR1_TXEIE);
    assert_true(stm32f4_uart_tx_done(&u));
    uint8_t b = 0;
    assert_int_equal(stm32f4_uart_read(&u, &b, 1), 1);
    assert_int_equal(b, 0x77);
}

/* Half duplex: asked to release the line after a packet (STRIDE_UART_RX_AFTER_TX) while its
 * bytes still go out, the port keeps driving the line through the ring's drain and the last
 * byte's shift (TXE set, TC not yet), and the TC interrupt releases it at the last stop bit,
 * not the main loop's next poll: a servo at Return Delay Time 0 answers sooner than that. */
static void test_half_duplex_released_by_the_tc_interrupt(void **state)
{
    (void)state;
    stride_hal_uart h = stm32f4_uart_hal(&u);
    uint8_t msg[40];
    for (size_t k = 0; k < sizeof msg; k++) msg[k] = (uint8_t)(0x10u + k);
    h.set_direction(h.ctx, STRIDE_UART_TX);
    assert_int_equal(dir_tx, 1);
    USART_SR(USART1_BASE) = 0; /* busy */
    assert_int_equal(h.write(h.ctx, msg, sizeof msg), sizeof msg);
    h.set_direction(h.ctx, STRIDE_UART_RX_AFTER_TX);
    assert_int_equal(dir_tx, 1);
    assert_true(USART_CR1(USART1_BASE) & USART_CR1_TCIE);
    USART_SR(USART1_BASE) = USART_SR_TXE; /* the ring drains; the last byte still shifting */
    stm32f4_uart_irq(&u);
    assert_int_equal(USART_DR(USART1_BASE), msg[sizeof msg - 1]);
    assert_int_equal(dir_tx, 1);
    land(0x5A, 0); /* an echo byte meanwhile: taken, the line kept */
    USART_SR(USART1_BASE) = USART_SR_TXE;
    assert_int_equal(dir_tx, 1);
    USART_SR(USART1_BASE) = USART_SR_TXE | USART_SR_TC; /* the last stop bit is out */
    stm32f4_uart_irq(&u);
    assert_int_equal(dir_tx, 0);
    assert_false(USART_CR1(USART1_BASE) & USART_CR1_TCIE);
    assert_false(u.release_armed);
    h.set_direction(h.ctx, STRIDE_UART_RX); /* the driver's own release after tx_done: no change */
    assert_int_equal(dir_tx, 0);
    assert_int_equal(stm32f4_uart_rx_count(&u), 1);
}

/* Asked once every byte is out already (QEMU's register sends at once): released there and
 * then, the TC interrupt left off. */
static void test_half_duplex_released_at_once_when_sent(void **state)
{
    (void)state;
    stride_hal_uart h = stm32f4_uart_hal(&u);
    const uint8_t msg[5] = {1, 2, 3, 4, 5};
    h.set_direction(h.ctx, STRIDE_UART_TX);
    assert_int_equal(h.write(h.ctx, msg, sizeof msg), sizeof msg); /* the register takes all */
    h.set_direction(h.ctx, STRIDE_UART_RX_AFTER_TX);
    assert_int_equal(dir_tx, 0);
    assert_false(USART_CR1(USART1_BASE) & USART_CR1_TCIE);
}

/* A release asked for and then overtaken (the driver's own RX, then the next packet's TX)
 * is disarmed: the earlier packet's transmit-complete never releases the next packet. */
static void test_half_duplex_next_packet_not_released_by_an_earlier_tc(void **state)
{
    (void)state;
    stride_hal_uart h = stm32f4_uart_hal(&u);
    const uint8_t msg[24] = {0};
    h.set_direction(h.ctx, STRIDE_UART_TX);
    USART_SR(USART1_BASE) = 0;
    assert_int_equal(h.write(h.ctx, msg, sizeof msg), sizeof msg);
    h.set_direction(h.ctx, STRIDE_UART_RX_AFTER_TX);
    assert_true(u.release_armed);
    h.set_direction(h.ctx, STRIDE_UART_TX); /* e.g. the transaction timed out and a retry starts */
    assert_false(USART_CR1(USART1_BASE) & USART_CR1_TCIE);
    assert_false(u.release_armed);
    USART_SR(USART1_BASE) = USART_SR_TXE | USART_SR_TC;
    stm32f4_uart_irq(&u);
    assert_int_equal(dir_tx, 1);
}

/* A full-duplex USART (the host link) has no direction pin: the ask changes nothing. */
static void test_full_duplex_ignores_the_release(void **state)
{
    (void)state;
    stm32f4_uart_init(&u, USART1_BASE, IRQ_USART1, 84000000u, 1000000u, false);
    stride_hal_uart h = stm32f4_uart_hal(&u);
    dir_tx = 7;
    USART_SR(USART1_BASE) = 0;
    const uint8_t msg[8] = {0};
    assert_int_equal(h.write(h.ctx, msg, sizeof msg), sizeof msg);
    h.set_direction(h.ctx, STRIDE_UART_RX_AFTER_TX);
    assert_int_equal(dir_tx, 7);
    assert_false(USART_CR1(USART1_BASE) & USART_CR1_TCIE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_rx_in_order_round_the_ring, setup),
        cmocka_unit_test_setup(test_rx_lapped_reader_loses_the_oldest, setup),
        cmocka_unit_test_setup(test_rx_overrun_flag_counted, setup),
        cmocka_unit_test_setup(test_rx_no_byte_no_change, setup),
        cmocka_unit_test_setup(test_tx_queued_then_drained_by_interrupt, setup),
        cmocka_unit_test_setup(test_half_duplex_released_by_the_tc_interrupt, setup),
        cmocka_unit_test_setup(test_half_duplex_released_at_once_when_sent, setup),
        cmocka_unit_test_setup(test_half_duplex_next_packet_not_released_by_an_earlier_tc, setup),
        cmocka_unit_test_setup(test_full_duplex_ignores_the_release, setup),
        cmocka_unit_test_setup(test_rx_entry_leaves_tx_to_the_next, setup),
    };
    return cmocka_run_group_tests(tests, stm32f4_fake_periph_map, NULL);
}
