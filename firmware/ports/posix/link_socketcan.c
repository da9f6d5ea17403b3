/* link_socketcan: the host link on a Linux SocketCAN interface (a Linux board with a CAN
 * controller). Built where <linux/can.h> exists; elsewhere opening it reports that it is
 * unavailable. Not exercised by the tests here (the CI kernel has no AF_CAN). */
#define _DEFAULT_SOURCE
#include "link_posix.h"

#include <stdio.h>

#if defined(__linux__) && defined(__has_include)
#if __has_include(<linux/can.h>)
#define STRIDE_HAVE_SOCKETCAN 1
#endif
#endif

#ifdef STRIDE_HAVE_SOCKETCAN
#include <errno.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

int stride_posix_socketcan_open(stride_posix_link *p, const char *iface)
{
    int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (s < 0) {
        perror("link: socketcan");
        return -1;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", iface);
    struct sockaddr_can a;
    memset(&a, 0, sizeof a);
    a.can_family = AF_CAN;
    if (ioctl(s, SIOCGIFINDEX, &ifr) < 0 || (a.can_ifindex = ifr.ifr_ifindex, bind(s, (struct sockaddr *)&a, sizeof a)) < 0) {
        perror("link: socketcan bind");
        close(s);
        return -1;
    }
    fcntl(s, F_SETFL, fcntl(s, F_GETFL) | O_NONBLOCK);
    p->fd = s;
    snprintf(p->name, sizeof p->name, "%s", iface);
    return 0;
}

int stride_posix_socketcan_poll(stride_posix_link *p, stride_link *rx, stride_link *l, uint32_t now_ms)
{
    struct can_frame cf;
    while (read(p->fd, &cf, sizeof cf) == (ssize_t)sizeof cf) {
        if (cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) continue;
        stride_can_frame f = {.id = (uint16_t)(cf.can_id & CAN_SFF_MASK), .dlc = cf.can_dlc > 8 ? 8 : cf.can_dlc};
        memcpy(f.data, cf.data, f.dlc);
        stride_link_rx_frame(rx, &f, now_ms);
    }
    stride_can_frame f;
    while (l->tx_len > 0) {
        f = l->tx[l->tx_head];
        memset(&cf, 0, sizeof cf);
        cf.can_id = f.id;
        cf.can_dlc = f.dlc;
        memcpy(cf.data, f.data, f.dlc);
        if (write(p->fd, &cf, sizeof cf) != (ssize_t)sizeof cf) break; /* controller queue full: retry next tick */
        stride_link_tx_pop(l, &f);
    }
    return 0;
}
#else
int stride_posix_socketcan_open(stride_posix_link *p, const char *iface)
{
    (void)p;
    fprintf(stderr, "link: socketcan:%s: this build has no SocketCAN (<linux/can.h> missing)\n", iface);
    return -1;
}

int stride_posix_socketcan_poll(stride_posix_link *p, stride_link *rx, stride_link *l, uint32_t now_ms)
{
    (void)p, (void)rx, (void)l, (void)now_ms;
    return -1;
}
#endif
