/* link_posix: host link transports of the POSIX port. One endpoint (stride_link) per
 * transport; this layer only moves bytes or frames between the OS and the endpoint:
 *   pty[:PATH]         serial framing on a pseudo-terminal (slave symlinked to PATH)
 *   tcp:[HOST:]PORT    serial framing on a TCP listen socket (one client at a time)
 *   slcan-pty[:PATH]   Lawicel/slcan ASCII on a pseudo-terminal: python-can's "slcan"
 *   slcan-tcp:[HOST:]PORT  the same on TCP (python-can slcan with socket://HOST:PORT)
 *   socketcan:IFACE    Linux SocketCAN raw socket (built where <linux/can.h> exists)
 * All I/O is non-blocking: stride_posix_link_poll never waits. Received frames go into the
 * rx endpoint, frames to send come out of the tx endpoint: the same one for a single link;
 * a board serving several links at once gives each its own tx ring and copies every frame
 * into each (stride_posix_link_fanout), so each host gets all the telemetry. */
#ifndef LINK_POSIX_H
#define LINK_POSIX_H

#include <stdint.h>

#include "stride_link.h"

typedef enum { STRIDE_POSIX_CODEC_FRAMED = 0, STRIDE_POSIX_CODEC_SLCAN, STRIDE_POSIX_CODEC_SOCKETCAN } stride_posix_codec;

typedef struct {
    stride_posix_codec codec;
    int fd;          /* data: pty master, accepted socket or CAN socket; -1 if none */
    int listen_fd;   /* TCP listen socket or -1 */
    int slave_fd;    /* pty slave kept open, so the master never sees a hang-up */
    char name[160];  /* pty slave path, or host:port */
    char link_path[160]; /* symlink made to the pty slave ("" none) */
    /* slcan */
    char line[40];
    int line_len;
    int slcan_open;
    char out[64];
    int out_len, out_pos;
} stride_posix_link;

int stride_posix_link_open(stride_posix_link *p, const char *spec);
/* Read what is there into rx, write what the OS takes from tx; -1 on a fatal error. */
int stride_posix_link_poll(stride_posix_link *p, stride_link *rx, stride_link *tx, uint32_t now_ms);
/* Move every frame waiting in src's transmit ring into each of the n tx rings. */
void stride_posix_link_fanout(stride_link *src, stride_link *tx, int n);
void stride_posix_link_close(stride_posix_link *p);
uint32_t stride_posix_now_ms(void);

/* byte-stream helpers (link_stream.c) used by the codecs */
int stride_posix_stream_open(stride_posix_link *p, const char *where, int pty);
int stride_posix_stream_ready(stride_posix_link *p); /* accepts a client when listening; 1 if fd usable */
void stride_posix_stream_drop(stride_posix_link *p); /* client gone */
/* slcan (link_slcan.c) */
int stride_posix_slcan_poll(stride_posix_link *p, stride_link *rx, stride_link *tx, uint32_t now_ms);
/* socketcan (link_socketcan.c) */
int stride_posix_socketcan_open(stride_posix_link *p, const char *iface);
int stride_posix_socketcan_poll(stride_posix_link *p, stride_link *rx, stride_link *tx, uint32_t now_ms);

#endif
