/* stride_posix_hal: the POSIX implementations of the HAL interfaces the drivers use. A
 * UART over a serial device or pseudo-terminal (raw 8N1 at the requested baud; a PTY
 * ignores the rate) or a TCP connection ("tcp:HOST:PORT"), all non-blocking; and a
 * monotonic microsecond clock. Half-duplex direction is recorded (and counted) only: USB
 * adapters such as the U2D2 switch direction themselves. */
#ifndef STRIDE_POSIX_HAL_H
#define STRIDE_POSIX_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "stride_hal_clock.h"
#include "stride_hal_uart.h"

typedef struct {
    int fd;
    bool is_socket;
    uint32_t baud;
    stride_uart_dir dir;
    uint32_t direction_switches;
    bool closed;            /* a socket whose peer hung up (the simulator or mock went away) */
} stride_posix_uart;

/* Open a serial path (/dev/ttyUSB0, /dev/pts/N) or "tcp:HOST:PORT". On failure returns false
 * and writes a one-line reason naming what was wrong into err. */
bool stride_posix_uart_open(stride_posix_uart *u, const char *where, uint32_t baud, char *err, size_t err_len);
void stride_posix_uart_close(stride_posix_uart *u);
/* The HAL view of an open port (valid while u lives). */
stride_hal_uart stride_posix_uart_hal(stride_posix_uart *u);
/* CLOCK_MONOTONIC in microseconds, wrapping at 2^32. */
stride_hal_clock stride_posix_clock_hal(void);
uint32_t stride_posix_now_us(void);

#endif
