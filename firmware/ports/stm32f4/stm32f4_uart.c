/* stm32f4_uart: interrupt-driven USART rings (see stm32f4_uart.h). Single producer, single
 * consumer per ring: the interrupt owns rx_head and tx_tail, the main loop rx_tail and
 * tx_head, so no lock is needed. */
#include "stm32f4_uart.h"
#include "stm32f4_board.h"
#include "stm32f4_regs.h"

#include <string.h>

void stm32f4_uart_init(stm32f4_uart *u, uint32_t base, int irq, uint32_t bus_hz, uint32_t baud, bool half_duplex)
{
    u->base = base;
    u->baud = baud;
    u->half_duplex = half_duplex;
    u->release_armed = false;
    u->rx_head = u->rx_tail = u->tx_head = u->tx_tail = 0;
    u->rx_overruns = u->rx_lapped = 0;
    USART_CR1(base) = 0;
    USART_BRR(base) = (bus_hz + baud / 2u) / baud; /* 16x oversampling: BRR = f / baud */
    USART_CR3(base) = 0;
    /* the receiver stays on while sending: a one-wire bus echoes our own bytes, which the
     * servo driver discards as stray packets */
    USART_CR1(base) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    if (half_duplex) stm32f4_bus_dir(false);
    stm32f4_irq_enable(irq, 0x20); /* above the tick: a byte must never wait for the controller */
}

void stm32f4_uart_irq(stm32f4_uart *u) { stm32f4_uart_service(u, u->base); }

void stm32f4_uart_service_rest(stm32f4_uart *u, const uint32_t base, const uint32_t sr)
{
    if (sr & (USART_SR_RXNE | USART_SR_ORE)) {
        stm32f4_uart_take(u, base);
        if (sr & USART_SR_ORE) u->rx_overruns++;
    }
    const uint32_t cr1 = USART_CR1(base);
    if (cr1 & USART_CR1_TXEIE) stm32f4_uart_tx_pump(u, base);
    /* half duplex, a release asked for (STRIDE_UART_RX_AFTER_TX): the last stop bit is out
     * once TC is set with nothing left in the ring (a byte the pump just wrote cleared TC) */
    if ((cr1 & USART_CR1_TCIE) && stm32f4_uart_tx_done(u)) {
        USART_CR1(base) &= ~USART_CR1_TCIE;
        u->release_armed = false;
        stm32f4_bus_dir(false);
    }
}

void stm32f4_uart_tx_pump(stm32f4_uart *u, const uint32_t base)
{
    uint32_t t = u->tx_tail;
    const uint32_t h = u->tx_head;
    while (t != h && (USART_SR(base) & USART_SR_TXE)) {
        USART_DR(base) = u->tx[t];
        t = (t + 1u) & STM32F4_UART_MASK;
    }
    u->tx_tail = t;
    if (t == h) USART_CR1(base) &= ~USART_CR1_TXEIE;
}

static size_t ring_write(stm32f4_uart *u, const uint8_t *data, size_t len);

size_t stm32f4_uart_write(stm32f4_uart *u, const uint8_t *data, size_t len)
{
    size_t direct = 0;
    if (len && u->tx_head == u->tx_tail) {
        /* nothing queued: hand the data register what it takes now, straight from the
         * caller's buffer, and queue only the rest (on silicon one or two bytes go at once;
         * QEMU's register takes every byte, so a servo-bus packet never touches the ring) */
        const uint32_t base = u->base;
        /* the interrupt only sends from the ring, which is empty, and the main loop is the
         * only writer: no lock needed, and the receive interrupt stays free to run */
        while (direct < len && (USART_SR(base) & USART_SR_TXE)) USART_DR(base) = data[direct++];
        if (direct == len) return len;
        data += direct;
        len -= direct;
    }
    return direct + ring_write(u, data, len);
}

/* Queue data behind what the ring holds and start the transmit interrupt. */
static size_t ring_write(stm32f4_uart *u, const uint8_t *data, size_t len)
{
    const uint32_t head = u->tx_head, tail = u->tx_tail; /* tail may move on meanwhile: that only frees room */
    size_t room = (size_t)((tail - head - 1u) & STM32F4_UART_MASK), n = len < room ? len : room;
    size_t first = STM32F4_UART_RING - head < n ? STM32F4_UART_RING - head : n; /* up to the ring's end */
    memcpy(&u->tx[head], data, first);
    memcpy(u->tx, data + first, n - first);
    u->tx_head = (head + n) & STM32F4_UART_MASK;
    if (n) {
        /* start at once, with the interrupt masked so the ring keeps one consumer; the TXE
         * interrupt takes the rest. (QEMU 7.2's USART raises no TXE interrupt, but its data
         * register takes every byte at once, so this call already sends all there.) */
        stm32f4_irq_off();
        USART_CR1(u->base) |= USART_CR1_TXEIE;
        stm32f4_uart_tx_pump(u, u->base);
        stm32f4_irq_on();
    }
    return n;
}

/* What waits in the receive ring from tail on, never more than the ring: beyond that the
 * interrupt has lapped the reader and the oldest bytes are gone. */
static uint32_t rx_waiting(const stm32f4_uart *u, uint32_t tail)
{
    const uint32_t have = u->rx_head - tail;
    return have < STM32F4_UART_RING ? have : STM32F4_UART_RING;
}

size_t stm32f4_uart_read(stm32f4_uart *u, uint8_t *buf, size_t cap)
{
    uint32_t tail = u->rx_tail;
    uint32_t lapped = u->rx_head - tail;
    if (__builtin_expect(lapped > STM32F4_UART_RING, 0)) { /* skip what was overwritten */
        lapped -= STM32F4_UART_RING;
        u->rx_lapped += lapped;
        tail += lapped;
    }
    const uint32_t have = rx_waiting(u, tail);
    size_t n = cap < have ? cap : have;
    if (n == 0) { /* the usual poll of an idle line: no copy calls */
        u->rx_tail = tail;
        return 0;
    }
    const uint32_t at = tail & STM32F4_UART_MASK;
    size_t first = STM32F4_UART_RING - at < n ? STM32F4_UART_RING - at : n; /* up to the ring's end */
    memcpy(buf, &u->rx[at], first);
    if (n > first) memcpy(buf + first, u->rx, n - first);
    /* bytes the interrupt overwrote while they were copied (it went round once more):
     * the front of the copy is not what arrived then, so it is dropped */
    const uint32_t after = u->rx_head - tail;
    if (__builtin_expect(after > STM32F4_UART_RING, 0)) {
        size_t bad = after - STM32F4_UART_RING;
        bad = bad < n ? bad : n;
        memmove(buf, buf + bad, n - bad);
        u->rx_lapped += (uint32_t)bad;
        tail += (uint32_t)bad;
        n -= bad;
    }
    u->rx_tail = tail + (uint32_t)n; /* bytes landing after the copy are read next time */
    return n;
}

size_t stm32f4_uart_rx_count(const stm32f4_uart *u) { return rx_waiting(u, u->rx_tail); }

bool stm32f4_uart_tx_done(stm32f4_uart *u)
{
    return u->tx_tail == u->tx_head && (USART_SR(u->base) & USART_SR_TC);
}

void stm32f4_uart_write_polled(uint32_t base, const uint8_t *data, size_t len)
{
    USART_CR1(base) &= ~USART_CR1_TXEIE;
    for (size_t i = 0; i < len; i++) {
        for (uint32_t w = 0; w < 1000000u && !(USART_SR(base) & USART_SR_TXE); w++) {
        }
        USART_DR(base) = data[i];
    }
    for (uint32_t w = 0; w < 1000000u && !(USART_SR(base) & USART_SR_TC); w++) {
    }
}

/* stride_hal_uart adapters for the servo bus driver */
static size_t hal_write(void *ctx, const uint8_t *d, size_t n) { return stm32f4_uart_write(ctx, d, n); }
static size_t hal_read(void *ctx, uint8_t *b, size_t n) { return stm32f4_uart_read(ctx, b, n); }
static bool hal_tx_done(void *ctx) { return stm32f4_uart_tx_done(ctx); }
static size_t hal_rx_available(void *ctx) { return stm32f4_uart_rx_count(ctx); }
/* The direction pin. STRIDE_UART_RX_AFTER_TX with bytes still going out arms the TC
 * interrupt, which releases the line at the last stop bit; any other switch disarms it
 * first, so a transmit-complete of an earlier packet never releases the next one. */
static void hal_dir(void *ctx, stride_uart_dir dir)
{
    stm32f4_uart *u = ctx;
    if (!u->half_duplex) return;
    if (dir == STRIDE_UART_RX_AFTER_TX) {
        if (stm32f4_uart_tx_done(u)) { /* out already (QEMU's register sends at once) */
            stm32f4_bus_dir(false);
            return;
        }
        /* TC setting meanwhile is no race: TCIE then raises the interrupt at once */
        u->release_armed = true;
        stm32f4_irq_off(); /* CR1 is also changed by the interrupt (TXEIE) */
        USART_CR1(u->base) |= USART_CR1_TCIE;
        stm32f4_irq_on();
        return;
    }
    if (u->release_armed) { /* only this function sets it: clear means TCIE is off */
        stm32f4_irq_off();
        USART_CR1(u->base) &= ~USART_CR1_TCIE;
        u->release_armed = false;
        stm32f4_irq_on();
    }
    stm32f4_bus_dir(dir == STRIDE_UART_TX);
}

stride_hal_uart stm32f4_uart_hal(stm32f4_uart *u)
{
    stride_hal_uart h = {hal_write, hal_read, hal_tx_done, hal_dir, u, u->baud, hal_rx_available};
    return h;
}
