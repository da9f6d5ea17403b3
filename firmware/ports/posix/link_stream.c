/* link_stream: pseudo-terminal and TCP byte streams for the host link, the framed (COBS)
 * codec over them, and the transport dispatch of link_posix.h. */
#define _DEFAULT_SOURCE
#define _XOPEN_SOURCE 700
#include "link_posix.h"

#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <arpa/inet.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

uint32_t stride_posix_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint32_t)((uint64_t)ts.tv_sec * 1000u + (uint64_t)ts.tv_nsec / 1000000u);
}

static int set_nonblock(int fd)
{
    int fl = fcntl(fd, F_GETFL);
    return (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0) ? -1 : 0;
}

static int open_pty(stride_posix_link *p, const char *link_path)
{
    int m = posix_openpt(O_RDWR | O_NOCTTY);
    if (m < 0 || grantpt(m) < 0 || unlockpt(m) < 0) {
        perror("link: pty");
        if (m >= 0) close(m);
        return -1;
    }
    const char *name = ptsname(m);
    if (!name) {
        close(m);
        return -1;
    }
    snprintf(p->name, sizeof p->name, "%s", name);
    p->slave_fd = open(p->name, O_RDWR | O_NOCTTY);
    if (p->slave_fd >= 0) {
        struct termios t;
        if (tcgetattr(p->slave_fd, &t) == 0) {
            cfmakeraw(&t); /* binary-clean: no echo, no line discipline */
            tcsetattr(p->slave_fd, TCSANOW, &t);
        }
    }
    if (set_nonblock(m) < 0) {
        close(m);
        return -1;
    }
    p->fd = m;
    if (link_path && *link_path) {
        unlink(link_path);
        if (symlink(p->name, link_path) < 0) {
            perror("link: symlink");
            return -1;
        }
        snprintf(p->link_path, sizeof p->link_path, "%s", link_path);
    }
    return 0;
}

static int open_tcp(stride_posix_link *p, const char *where)
{
    char host[64] = "127.0.0.1";
    const char *port_s = where;
    const char *colon = strrchr(where, ':');
    if (colon) {
        size_t n = (size_t)(colon - where);
        if (n >= sizeof host) return -1;
        memcpy(host, where, n);
        host[n] = 0;
        port_s = colon + 1;
    }
    char *end;
    long port = strtol(port_s, &end, 10);
    if (*port_s == 0 || *end != 0 || port < 0 || port > 65535) {
        fprintf(stderr, "link: bad TCP port '%s'\n", port_s);
        return -1;
    }
    int s = socket(AF_INET, SOCK_STREAM, 0);
    if (s < 0) return -1;
    int one = 1;
    setsockopt(s, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    if (inet_pton(AF_INET, host, &a.sin_addr) != 1 || bind(s, (struct sockaddr *)&a, sizeof a) < 0 ||
        listen(s, 1) < 0 || set_nonblock(s) < 0) {
        perror("link: tcp");
        close(s);
        return -1;
    }
    socklen_t len = sizeof a;
    getsockname(s, (struct sockaddr *)&a, &len); /* port 0 picks a free one */
    snprintf(p->name, sizeof p->name, "%s:%u", host, (unsigned)ntohs(a.sin_port));
    p->listen_fd = s;
    return 0;
}

int stride_posix_stream_open(stride_posix_link *p, const char *where, int pty)
{
    return pty ? open_pty(p, where) : open_tcp(p, where);
}

int stride_posix_stream_ready(stride_posix_link *p)
{
    if (p->fd < 0 && p->listen_fd >= 0) {
        int c = accept(p->listen_fd, NULL, NULL);
        if (c >= 0) {
            int one = 1;
            setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
            set_nonblock(c);
            p->fd = c;
            p->line_len = 0;
            p->out_len = p->out_pos = 0;
            p->slcan_open = 0;
        }
    }
    return p->fd >= 0;
}

void stride_posix_stream_drop(stride_posix_link *p)
{
    if (p->listen_fd >= 0 && p->fd >= 0) { /* TCP client left: listen again */
        close(p->fd);
        p->fd = -1;
    }
}

static void discard_tx(stride_link *l)
{
    stride_can_frame f;
    while (stride_link_tx_pop(l, &f)) {
    }
}

static void framed_drain(stride_posix_link *p, stride_link *l)
{
    const uint8_t *out;
    size_t len;
    while ((len = stride_link_tx_serial_peek(l, &out)) > 0) {
        ssize_t w = write(p->fd, out, len);
        if (w > 0) {
            stride_link_tx_serial_consume(l, (size_t)w);
            continue;
        }
        if (w < 0 && errno == EINTR) continue;
        if (w < 0 && (errno == EPIPE || errno == ECONNRESET) && p->listen_fd >= 0) stride_posix_stream_drop(p);
        break; /* the OS buffer is full: the ring holds the rest until the next poll */
    }
}

static int framed_poll(stride_posix_link *p, stride_link *rx, stride_link *l, uint32_t now_ms)
{
    if (!stride_posix_stream_ready(p)) {
        discard_tx(l); /* nobody to talk to */
        return 0;
    }
    uint8_t buf[256];
    for (;;) {
        ssize_t n = read(p->fd, buf, sizeof buf);
        if (n > 0) {
            stride_link_rx_bytes(rx, buf, (size_t)n, now_ms);
            framed_drain(p, l); /* answers go out as they are made: a burst cannot overrun the ring */
            continue;
        }
        if (n == 0 && p->listen_fd >= 0) {
            stride_posix_stream_drop(p);
            return 0;
        }
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EIO) {
            if (p->listen_fd >= 0) {
                stride_posix_stream_drop(p);
                return 0;
            }
            return -1;
        }
        break;
    }
    if (p->fd >= 0) framed_drain(p, l);
    return 0;
}

int stride_posix_link_open(stride_posix_link *p, const char *spec)
{
    memset(p, 0, sizeof *p);
    p->fd = p->listen_fd = p->slave_fd = -1;
    const char *arg = strchr(spec, ':');
    size_t kind_len = arg ? (size_t)(arg - spec) : strlen(spec);
    arg = arg ? arg + 1 : "";
#define IS(k) (kind_len == strlen(k) && strncmp(spec, k, kind_len) == 0)
    if (IS("pty")) return stride_posix_stream_open(p, arg, 1);
    if (IS("tcp")) return stride_posix_stream_open(p, arg, 0);
    if (IS("slcan-pty")) {
        p->codec = STRIDE_POSIX_CODEC_SLCAN;
        return stride_posix_stream_open(p, arg, 1);
    }
    if (IS("slcan-tcp")) {
        p->codec = STRIDE_POSIX_CODEC_SLCAN;
        return stride_posix_stream_open(p, arg, 0);
    }
    if (IS("socketcan")) {
        p->codec = STRIDE_POSIX_CODEC_SOCKETCAN;
        return stride_posix_socketcan_open(p, arg);
    }
#undef IS
    fprintf(stderr, "link: unknown transport '%s' (pty[:PATH], tcp:[HOST:]PORT, slcan-pty[:PATH], "
                    "slcan-tcp:[HOST:]PORT, socketcan:IFACE)\n", spec);
    return -1;
}

int stride_posix_link_poll(stride_posix_link *p, stride_link *rx, stride_link *tx, uint32_t now_ms)
{
    switch (p->codec) {
    case STRIDE_POSIX_CODEC_SLCAN: return stride_posix_slcan_poll(p, rx, tx, now_ms);
    case STRIDE_POSIX_CODEC_SOCKETCAN: return stride_posix_socketcan_poll(p, rx, tx, now_ms);
    default: return framed_poll(p, rx, tx, now_ms);
    }
}

void stride_posix_link_fanout(stride_link *src, stride_link *tx, int n)
{
    stride_can_frame f;
    while (stride_link_tx_pop(src, &f))
        for (int i = 0; i < n; i++) stride_link_tx_push(&tx[i], &f); /* a full ring counts its overrun */
}

void stride_posix_link_close(stride_posix_link *p)
{
    if (p->fd >= 0) close(p->fd);
    if (p->listen_fd >= 0) close(p->listen_fd);
    if (p->slave_fd >= 0) close(p->slave_fd);
    if (p->link_path[0]) unlink(p->link_path);
    p->fd = p->listen_fd = p->slave_fd = -1;
}
