/* stm32f4_uart: interrupt-driven USART with receive and transmit rings. The interrupt moves
 * bytes between the data register and the rings; the main loop only touches the rings, so a
 * write never waits for the wire and the control tick is never blocked. One instance per
 * USART: servo bus (USART1, half duplex through a direction pin, which the transmit-complete
 * interrupt releases at a packet's last stop bit when asked), host link (USART2),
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
    /* the rings first: the interrupt stores a byte at the ring's own address plus the index,
     * one instruction fewer a byte than an offset into the struct would take */
    uint8_t rx[STM32F4_UART_RING];
    uint8_t tx[STM32F4_UART_RING];
    uint32_t base;
    uint32_t baud;
    /* rx_head and rx_tail run free (the byte count so far; the ring index is the low bits):
     * head - tail is what waits, and more than the ring means the interrupt lapped the
     * reader. tx_head and tx_tail are ring indices. 32 bits: no narrowing in the interrupt. */
    volatile uint32_t rx_head, rx_tail, tx_head, tx_tail;
    volatile uint32_t rx_overruns; /* bytes the USART itself lost (its overrun flag): the interrupt's */
    uint32_t rx_lapped;            /* bytes the interrupt overwrote before they were read: the reader's */
    bool half_duplex;              /* drives the direction pin */
    volatile bool release_armed;   /* TCIE on: the interrupt releases the line at the last stop bit */
} stm32f4_uart;

void stm32f4_uart_init(stm32f4_uart *u, uint32_t base, int irq, uint32_t bus_hz, uint32_t baud, bool half_duplex);
size_t stm32f4_uart_write(stm32f4_uart *u, const uint8_t *data, size_t len);
size_t stm32f4_uart_read(stm32f4_uart *u, uint8_t *buf, size_t cap);
bool stm32f4_uart_tx_done(stm32f4_uart *u);
size_t stm32f4_uart_rx_count(const stm32f4_uart *u);
void stm32f4_uart_irq(stm32f4_uart *u);

/* The interrupt's rarer work: an overrun, an entry with nothing received, the transmit ring. */
void stm32f4_uart_service_rest(stm32f4_uart *u, uint32_t base, uint32_t sr);
/* Move what waits in the transmit ring into the data register while it takes bytes (with
 * the interrupt masked, or from it). */
void stm32f4_uart_tx_pump(stm32f4_uart *u, uint32_t base);

/* One received byte into the ring. The ring is never checked for room here: the reader
 * finds a lap from the free-running indices (stm32f4_uart_read) and counts it. */
static inline __attribute__((always_inline)) void stm32f4_uart_take(stm32f4_uart *u, const uint32_t base)
{
    const uint32_t b = USART_DR(base); /* SR then DR also clears an overrun */
    const uint32_t head = u->rx_head;
    u->rx[head & STM32F4_UART_MASK] = (uint8_t)b;
    u->rx_head = head + 1u;
}

/* The interrupt's work, inline so that a handler gets its USART's base as a constant and
 * no call: QEMU hands the servo bus's reply over a byte an interrupt (some 200 a tick), so
 * every instruction of the usual entry, a byte received and no overrun, counts 200 times.
 * That entry takes the byte and returns, without a register saved or the transmit side
 * looked at: one byte an entry, and a byte that lands meanwhile keeps RXNE set, so the
 * interrupt is pending again at once (on silicon a tail-chain; at 4 Mbps the next byte is
 * 2.5 us away, so this is rare). So is a transmit in progress: TXE with TXEIE holds the
 * interrupt line, and the next entry finds RXNE clear and sends. The indices are volatile
 * (shared with the main loop): this reads and stores each once; the main loop's side
 * copies with memcpy. */
static inline __attribute__((always_inline)) void stm32f4_uart_service(stm32f4_uart *u, const uint32_t base)
{
    const uint32_t sr = USART_SR(base);
    if (__builtin_expect((sr & (USART_SR_RXNE | USART_SR_ORE)) == USART_SR_RXNE, 1)) {
        stm32f4_uart_take(u, base);
        return;
    }
    stm32f4_uart_service_rest(u, base, sr);
}
/* Write with interrupts off, waiting on the register: only for the fault handler. */
void stm32f4_uart_write_polled(uint32_t base, const uint8_t *data, size_t len);
stride_hal_uart stm32f4_uart_hal(stm32f4_uart *u);

#endif
