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

#define STM32F4_UART_RING 1024u /* power of two; a whole servo-bus reply burst fits */

typedef struct {
    uint32_t base;
    uint32_t baud;
    volatile uint32_t rx_head, rx_tail, tx_head, tx_tail; /* 32 bits: no narrowing in the interrupt */
    volatile uint32_t rx_overruns; /* bytes lost: ring full or the USART's own overrun */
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
/* Write with interrupts off, waiting on the register: only for the fault handler. */
void stm32f4_uart_write_polled(uint32_t base, const uint8_t *data, size_t len);
stride_hal_uart stm32f4_uart_hal(stm32f4_uart *u);

#endif
