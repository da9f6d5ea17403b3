/* stride_hal_uart: the board's serial port as the servo bus driver uses it. Non-blocking
 * byte write and read, "transmission finished" (last stop bit left the line) and the
 * half-duplex direction switch (TTL Dynamixel: one wire; RS-485: the driver enable pin).
 * A port (ports/posix, ports/stm32f4) fills one of these per bus; the driver never
 * touches hardware or the OS itself. All functions must return at once. */
#ifndef STRIDE_HAL_UART_H
#define STRIDE_HAL_UART_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef enum {
    STRIDE_UART_RX = 0, /* line released: servos may answer */
    STRIDE_UART_TX = 1, /* we drive the line */
    /* release the line the moment every accepted byte has left the transmitter, from the
     * port's transmit-complete interrupt where it has one: a servo at Return Delay Time 0
     * answers some tens of microseconds after an instruction's last byte, sooner than the
     * main loop may poll again. A port without such an interrupt ignores it; the driver
     * still sends STRIDE_UART_RX once tx_done says the bytes are out. */
    STRIDE_UART_RX_AFTER_TX = 2
} stride_uart_dir;

typedef struct {
    /* Queue up to len bytes for sending; returns how many were accepted (may be fewer). */
    size_t (*write)(void *ctx, const uint8_t *data, size_t len);
    /* Copy up to cap received bytes into buf; returns how many (0 when none). */
    size_t (*read)(void *ctx, uint8_t *buf, size_t cap);
    /* True once every accepted byte has left the transmitter (safe to release the line). */
    bool (*tx_done)(void *ctx);
    /* Switch the half-duplex direction. May be NULL for full-duplex links. */
    void (*set_direction)(void *ctx, stride_uart_dir dir);
    void *ctx;
    uint32_t baud; /* bit rate the port runs at, for timeouts; 8N1 framing (10 bits per byte) */
    /* Optional (may be NULL): how many received bytes read would return now. With it the
     * driver leaves a fast read's reply (one packet of known length) in the port's buffer
     * until it has all landed or 512 bytes wait (a 32-servo reply is less), so a poll during
     * the reply is a count and a compare and the reply is read and decoded in one go; the
     * port's receive buffer must hold more than 512 bytes (the STM32F4 ring: 1024). */
    size_t (*rx_available)(void *ctx);
} stride_hal_uart;

#endif
