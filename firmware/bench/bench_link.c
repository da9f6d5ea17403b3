/* bench_link: ns per host link operation on the board side: a Footprint command from
 * serial bytes through deframing, validation, the FIFO and its Ack back out as serial
 * bytes; one telemetry frame (JointTorque) encoded and serialised. Usage:
 * bench_link [iterations]; prints "name ns_per_op" lines (a fixed workload for callgrind). */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "stride_link.h"
#include "stride_link_msgs.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static stride_link link_;
static stride_params params;

int main(int argc, char **argv)
{
    long iters = argc > 1 ? atol(argv[1]) : 200000;
    stride_params_init(&params, NULL);
    stride_link_init(&link_, 1, &params, 21, 22);
    struct stride_link_msgs_footprint_t fp = {.seq = 1, .foot = 2, .x = 100, .y = 50, .heading = 1000};
    stride_can_frame f = {.id = (STRIDE_MSG_FOOTPRINT << 4) | 1};
    f.dlc = (uint8_t)stride_link_msgs_footprint_pack(f.data, &fp, sizeof f.data);
    uint8_t wire[STRIDE_LINK_FRAME_MAX_ENCODED];
    size_t n = stride_link_frame_encode(&f, wire);
    volatile size_t sink = 0;
    const uint8_t *b;
    size_t len;

    double t0 = now_ns();
    for (long i = 0; i < iters; i++) {
        stride_link_rx_bytes(&link_, wire, n, (uint32_t)i);
        stride_link_cmd c;
        while (stride_link_pop(&link_, &c)) stride_link_ack(&link_, &c, STRIDE_RESULT_OK, 0);
        while ((len = stride_link_tx_serial_peek(&link_, &b)) > 0) {
            sink += b[0];
            stride_link_tx_serial_consume(&link_, len);
        }
    }
    double t1 = now_ns();
    for (long i = 0; i < iters; i++) {
        stride_link_send_joint_torque(&link_, (uint8_t)(i % 21), 0.001f * (float)(i & 1023), -0.5f, 0.3f);
        while ((len = stride_link_tx_serial_peek(&link_, &b)) > 0) {
            sink += b[0];
            stride_link_tx_serial_consume(&link_, len);
        }
    }
    double t2 = now_ns();
    printf("command_roundtrip_ns %.1f\n", (t1 - t0) / (double)iters);
    printf("telemetry_frame_ns %.1f\n", (t2 - t1) / (double)iters);
    (void)sink;
    return link_.count.frames_ok == (uint32_t)iters ? 0 : 1;
}
