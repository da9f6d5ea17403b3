/* stm32f4_uart: interrupt-driven USART with receive and transmit rings. The interrupt moves
 * bytes between the data register and the rings; the main loop only touches the rings, so a
 * write never waits for the wire and the control tick is never blocked. One instance per
 * USART: servo bus (USART1, half duplex through a direction pin), host link (USART2),
 * console (USART3). stm32f4_uart_hal() gives the servo bus driver its stride_hal_uart. */
#ifndef STM32F4_UART_H
#define STM32F4_UART_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "stride_hal_uart.h"
#include "stm32f4_regs.h"

#define STM32F4_UART_RING 1024u /* power of two; a whole servo-bus reply burst fits */
#define STM32F4_UART_MASK (STM32F4_UART_RING - 1u)

typedef struct {
    uint32_t base;
    uint32_t baud;
    /* rx_head and rx_tail run free (the byte count so far; the ring index is the low bits):
     * head - tail is what waits, and more than the ring means the interrupt lapped the
     * reader. tx_head and tx_tail are ring indices. 32 bits: no narrowing in the interrupt. */
    volatile uint32_t rx_head, rx_tail, tx_head, tx_tail;
    volatile uint32_t rx_overruns; /* bytes the USART itself lost (its overrun flag): the interrupt's */
    uint32_t rx_lapped;            /* bytes the interrupt overwrote before they were read: the reader's */
    bool half_duplex;              /* drives the direction pin */
    uint8_t rx[STM32F4_UART_RING];
    uint8_t tx[STM32F4_UART_RING];
} stm32f4_uart;

void stm32f4_uart_init(stm32f4_uart *u, uint32_t base, int irq, uint32_t bus_hz, uint32_t baud, bool half_duplex);
size_t stm32f4_uart_write(stm32f4_uart *u, const uint8_t *data, size_t len);
size_t stm32f4_uart_read(stm32f4_uart *u, uint8_t *buf, size_t cap);
bool stm32f4_uart_tx_done(stm32f4_uart *u);
size_t stm32f4_uart_rx_count(const stm32f4_uart *u);
void stm32f4_uart_irq(stm32f4_uart *u);

/* The interrupt's work, inline so that a handler gets its USART's base as a constant and
 * no call: QEMU hands the servo bus's reply over a byte an interrupt (some 200 a tick), so
 * every instruction here counts 200 times. The indices are volatile (shared with the main
 * loop): this reads and stores each once; the main loop's side copies with memcpy. */
static inline __attribute__((always_inline)) void stm32f4_uart_service(stm32f4_uart *u, const uint32_t base)
{
    const uint32_t sr = USART_SR(base);
    if (sr & (USART_SR_RXNE | USART_SR_ORE)) {
        /* one byte an entry: one that lands meanwhile keeps RXNE set, so the interrupt is
         * pending again at once (on silicon a tail-chain; at 4 Mbps the next byte is 2.5 us
         * away, so this is rare). The ring is never checked for room here: the reader
         * finds a lap from the free-running indices (stm32f4_uart_read) and counts it. */
        const uint32_t b = USART_DR(base); /* SR then DR also clears an overrun */
        const uint32_t head = u->rx_head;
        u->rx[head & STM32F4_UART_MASK] = (uint8_t)b;
        u->rx_head = head + 1u;
        if (__builtin_expect((sr & USART_SR_ORE) != 0u, 0)) u->rx_overruns++;
    }
    if (USART_CR1(base) & USART_CR1_TXEIE) {
        uint32_t t = u->tx_tail;
        const uint32_t h = u->tx_head;
        while (t != h && (USART_SR(base) & USART_SR_TXE)) {
            USART_DR(base) = u->tx[t];
            t = (t + 1u) & STM32F4_UART_MASK;
        }
        u->tx_tail = t;
        if (t == h) USART_CR1(base) &= ~USART_CR1_TXEIE;
    }
}
/* Write with interrupts off, waiting on the register: only for the fault handler. */
void stm32f4_uart_write_polled(uint32_t base, const uint8_t *data, size_t len);
stride_hal_uart stm32f4_uart_hal(stm32f4_uart *u);

#endif
