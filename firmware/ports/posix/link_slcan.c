/* link_slcan: the board as a Lawicel/slcan CAN adapter on a byte stream (pty or TCP), so
 * that python-can's unmodified "slcan" interface (and any slcan tool) exchanges CAN frames
 * with the link endpoint: "tIIILDD..\r" frames both ways; O/C/S/V/N commands answered as an
 * adapter does (CR for OK, BEL for error). Extended and remote frames are not part of the
 * protocol: acknowledged and ignored. */
#define _DEFAULT_SOURCE
#include "link_posix.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

static void reply(stride_posix_link *p, const char *s)
{
    size_t n = strlen(s);
    if (p->out_len + (int)n <= (int)sizeof p->out) {
        memcpy(&p->out[p->out_len], s, n);
        p->out_len += (int)n;
    }
}

/* Parse "tIIILDD..": returns 0 and fills f, or -1. */
static int parse_std(const char *s, int n, stride_can_frame *f)
{
    if (n < 5) return -1;
    int id = 0;
    for (int i = 1; i <= 3; i++) {
        int v = hexval(s[i]);
        if (v < 0) return -1;
        id = id * 16 + v;
    }
    int dlc = hexval(s[4]);
    if (dlc < 0 || dlc > 8 || id > (int)STRIDE_CAN_MAX_ID || n != 5 + 2 * dlc) return -1;
    f->id = (uint16_t)id;
    f->dlc = (uint8_t)dlc;
    memset(f->data, 0, sizeof f->data);
    for (int i = 0; i < dlc; i++) {
        int hi = hexval(s[5 + 2 * i]), lo = hexval(s[6 + 2 * i]);
        if (hi < 0 || lo < 0) return -1;
        f->data[i] = (uint8_t)(hi * 16 + lo);
    }
    return 0;
}

static void command(stride_posix_link *p, stride_link *l, uint32_t now_ms) /* l: the rx endpoint */
{
    const char *s = p->line;
    int n = p->line_len;
    if (n == 0) return;
    stride_can_frame f;
    switch (s[0]) {
    case 'O': case 'L': p->slcan_open = 1; reply(p, "\r"); break;
    case 'C': p->slcan_open = 0; reply(p, "\r"); break;
    case 'S': case 's': case 'X': case 'Z': case 'M': case 'm': reply(p, "\r"); break;
    case 'V': reply(p, "V0100\r"); break;
    case 'v': reply(p, "v0100\r"); break;
    case 'N': reply(p, "NSTRD\r"); break;
    case 'F': reply(p, "F00\r"); break;
    case 't':
        if (p->slcan_open && parse_std(s, n, &f) == 0) {
            stride_link_rx_frame(l, &f, now_ms);
            reply(p, "z\r");
        } else {
            l->rx.malformed++;
            reply(p, "\a");
        }
        break;
    case 'T': case 'r': case 'R': reply(p, "z\r"); break;
    default: reply(p, "\a"); break;
    }
}

static void format_frame(stride_posix_link *p, const stride_can_frame *f)
{
    static const char hex[] = "0123456789ABCDEF";
    char *o = &p->out[p->out_len];
    int k = 0;
    o[k++] = 't';
    o[k++] = hex[(f->id >> 8) & 0xF];
    o[k++] = hex[(f->id >> 4) & 0xF];
    o[k++] = hex[f->id & 0xF];
    o[k++] = hex[f->dlc & 0xF];
    for (int i = 0; i < f->dlc; i++) {
        o[k++] = hex[f->data[i] >> 4];
        o[k++] = hex[f->data[i] & 0xF];
    }
    o[k++] = '\r';
    p->out_len += k;
}

static void slcan_drain(stride_posix_link *p, stride_link *l);

int stride_posix_slcan_poll(stride_posix_link *p, stride_link *rx, stride_link *l, uint32_t now_ms)
{
    if (!stride_posix_stream_ready(p)) {
        stride_can_frame f;
        while (stride_link_tx_pop(l, &f)) {
        }
        return 0;
    }
    char buf[512];
    for (;;) {
        ssize_t n = read(p->fd, buf, sizeof buf);
        if (n > 0) {
            for (ssize_t i = 0; i < n; i++) {
                char c = buf[i];
                if (c == '\r') {
                    command(p, rx, now_ms);
                    p->line_len = 0;
                    slcan_drain(p, l); /* answer as we go: a burst cannot overrun the ring */
                } else if (c == '\n') {
                    continue;
                } else if (p->line_len < (int)sizeof p->line) {
                    p->line[p->line_len++] = c;
                } else {
                    p->line_len = 0; /* overlong: drop the line */
                    rx->rx.malformed++;
                }
            }
            continue;
        }
        if (n == 0 && p->listen_fd >= 0) {
            stride_posix_stream_drop(p);
            return 0;
        }
        if (n < 0 && errno == EINTR) continue;
        break;
    }
    slcan_drain(p, l);
    return 0;
}

static void slcan_drain(stride_posix_link *p, stride_link *l)
{
    for (;;) {
        if (p->out_pos >= p->out_len) {
            stride_can_frame f;
            p->out_len = p->out_pos = 0;
            if (!stride_link_tx_pop(l, &f)) break;
            if (!p->slcan_open) continue; /* a closed adapter sends nothing */
            format_frame(p, &f);
        }
        ssize_t w = write(p->fd, &p->out[p->out_pos], (size_t)(p->out_len - p->out_pos));
        if (w > 0) {
            p->out_pos += (int)w;
            continue;
        }
        if (w < 0 && errno == EINTR) continue;
        break;
    }
}
