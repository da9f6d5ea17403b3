/* stride_posix_uart: the HAL UART over a POSIX serial device, PTY or TCP socket (see
 * stride_posix_hal.h). */
#define _DEFAULT_SOURCE
#include "stride_posix_hal.h"

#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

static speed_t speed_of(uint32_t baud)
{
    switch (baud) {
    case 9600: return B9600;
    case 57600: return B57600;
    case 115200: return B115200;
    case 1000000: return B1000000;
    case 2000000: return B2000000;
    case 3000000: return B3000000;
    case 4000000: return B4000000;
    default: return 0;
    }
}

static bool open_tcp(stride_posix_uart *u, const char *hostport, char *err, size_t err_len)
{
    char host[128];
    const char *colon = strrchr(hostport, ':');
    if (!colon || colon == hostport || (size_t)(colon - hostport) >= sizeof host || !colon[1]) {
        snprintf(err, err_len, "bad TCP address '%s' (want tcp:HOST:PORT)", hostport);
        return false;
    }
    memcpy(host, hostport, (size_t)(colon - hostport));
    host[colon - hostport] = 0;
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    int rc = getaddrinfo(host, colon + 1, &hints, &res);
    if (rc != 0) {
        snprintf(err, err_len, "cannot resolve '%s': %s", hostport, gai_strerror(rc));
        return false;
    }
    int fd = socket(res->ai_family, res->ai_socktype, res->ai_protocol);
    if (fd < 0 || connect(fd, res->ai_addr, res->ai_addrlen) != 0) {
        snprintf(err, err_len, "cannot connect to %s: %s", hostport, strerror(errno));
        if (fd >= 0)
            close(fd);
        freeaddrinfo(res);
        return false;
    }
    freeaddrinfo(res);
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    u->fd = fd;
    u->is_socket = true;
    return true;
}

bool stride_posix_uart_open(stride_posix_uart *u, const char *where, uint32_t baud, char *err, size_t err_len)
{
    memset(u, 0, sizeof *u);
    u->fd = -1;
    u->baud = baud;
    speed_t sp = speed_of(baud);
    if (!sp) {
        snprintf(err, err_len, "unsupported baud rate %u (use 9600, 57600, 115200, 1000000, 2000000, 3000000 or 4000000)",
                 (unsigned)baud);
        return false;
    }
    if (strncmp(where, "tcp:", 4) == 0)
        return open_tcp(u, where + 4, err, err_len);
    int fd = open(where, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        snprintf(err, err_len, "cannot open serial port '%s': %s", where, strerror(errno));
        return false;
    }
    struct termios tio;
    if (tcgetattr(fd, &tio) != 0) {
        snprintf(err, err_len, "'%s' is not a serial port: %s", where, strerror(errno));
        close(fd);
        return false;
    }
    cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= ~(CSTOPB | PARENB | CRTSCTS);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    cfsetispeed(&tio, sp);
    cfsetospeed(&tio, sp);
    if (tcsetattr(fd, TCSANOW, &tio) != 0) {
        snprintf(err, err_len, "cannot set %u baud on '%s': %s", (unsigned)baud, where, strerror(errno));
        close(fd);
        return false;
    }
    tcflush(fd, TCIOFLUSH);
    u->fd = fd;
    return true;
}

void stride_posix_uart_close(stride_posix_uart *u)
{
    if (u->fd >= 0)
        close(u->fd);
    u->fd = -1;
}

static size_t uart_write(void *ctx, const uint8_t *data, size_t len)
{
    stride_posix_uart *u = ctx;
    ssize_t n = u->is_socket ? send(u->fd, data, len, MSG_NOSIGNAL) : write(u->fd, data, len);
    return n > 0 ? (size_t)n : 0;
}

static size_t uart_read(void *ctx, uint8_t *buf, size_t cap)
{
    stride_posix_uart *u = ctx;
    ssize_t n = u->is_socket ? recv(u->fd, buf, cap, 0) : read(u->fd, buf, cap);
    if (n == 0 && u->is_socket && cap > 0) u->closed = true; /* orderly shutdown by the peer */
    return n > 0 ? (size_t)n : 0;
}

static bool uart_tx_done(void *ctx)
{
    stride_posix_uart *u = ctx;
    if (u->is_socket)
        return true;
    int queued = 0;
    if (ioctl(u->fd, TIOCOUTQ, &queued) != 0)
        return true;
    return queued == 0;
}

static void uart_set_direction(void *ctx, stride_uart_dir dir)
{
    stride_posix_uart *u = ctx;
    if (dir == STRIDE_UART_RX_AFTER_TX) /* no transmit-complete event here: RX follows tx_done */
        return;
    if (u->dir != dir)
        u->direction_switches++;
    u->dir = dir;
}

stride_hal_uart stride_posix_uart_hal(stride_posix_uart *u)
{
    stride_hal_uart h = {uart_write, uart_read, uart_tx_done, uart_set_direction, u, u->baud, NULL};
    return h;
}
