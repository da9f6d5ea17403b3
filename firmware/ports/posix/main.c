/* main: the POSIX firmware process (the POSIX port of firmware/app). Loads the robot model
 * (built-in or --model FILE), opens the servo bus (--bus: serial device, PTY or tcp:H:P)
 * and the host links (--link: pty, tcp, slcan-pty, slcan-tcp, socketcan), then runs the
 * control tick at the model's rate.
 *
 * Time. In real time (default) the tick follows CLOCK_MONOTONIC. With --lockstep the clock
 * is virtual: a tick lasts exactly one period, the bus exchange of each tick runs to its
 * end before the next tick, and the servos' replies (from a simulator that steps its
 * physics on each goal-position write) set the pace, so runs are deterministic and as fast
 * as the simulator. When no reply comes for LOCKSTEP_REAL_WAIT_MS (2 s; --lockstep-wait-ms) of
 * real time the virtual clock moves on, so the driver's own timeouts and retries run as on
 * hardware (fault-injection runs that drop replies on purpose pass a shorter wait).
 *
 * --lockstep-sync tcp:H:P: a second connection on which the simulator writes, after the
 * replies to each batch of instructions it handled, the count of instructions handled so
 * far (mod 256). When that count equals the instructions sent and no reply byte is waiting,
 * nothing more is coming (a reply dropped on purpose, a silent servo): the virtual clock
 * moves on at once instead of after the real-time wait, so faulted runs are fast and stay
 * deterministic (the wait can never expire while a slow simulator is still answering). A
 * cycle that writes goals and reads nothing waits for that count too. */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include "link_posix.h"
#include "posix_model_file.h"
#include "stride_app.h"
#include "stride_posix_hal.h"

#define MAX_LINKS 3
#define LOCKSTEP_REAL_WAIT_MS 2000 /* long enough that a busy machine never passes for a lost reply */
#define LOCKSTEP_STEP_US 500u

static stride_model model;
static stride_app app;
static stride_posix_uart bus_uart;
static stride_posix_link links[MAX_LINKS];
static stride_link link_tx[MAX_LINKS]; /* per-link transmit rings when serving several links */
static int n_links;
static volatile sig_atomic_t stop_flag;
static uint32_t vclock_us;
static int lockstep_wait_ms = LOCKSTEP_REAL_WAIT_MS;
static stride_posix_uart sync_uart;   /* --lockstep-sync: the simulator's instruction count */
static int have_sync;
static uint8_t sync_count;

static uint32_t virtual_now(void *ctx)
{
    (void)ctx;
    return vclock_us;
}

static void on_signal(int sig)
{
    (void)sig;
    stop_flag = 1;
}

static void usage(void)
{
    fprintf(stderr, "usage: stride_fw [--model FILE] [--info] [--bus PORT] [--baud B] [--link SPEC]... [--node N]\n"
                    "                 [--lockstep] [--lockstep-wait-ms MS] [--lockstep-sync tcp:H:P] [--ticks N]\n"
                    "                 [--reply-margin-us US]\n");
}

/* Commands from every link go into the app's endpoint. With one link its frames go straight
 * out; with several, each frame is copied to every link's own ring (every host sees all the
 * telemetry and every Ack; the host matches Acks by its own sequence numbers). */
static void poll_links(uint32_t now_ms)
{
    for (int pass = 0; pass < (n_links > 1 ? 2 : 1); pass++) {
        for (int i = 0; i < n_links; i++) {
            stride_link *tx = n_links > 1 ? &link_tx[i] : &app.link;
            if (stride_posix_link_poll(&links[i], &app.link, tx, now_ms) < 0) {
                fprintf(stderr, "stride_fw: link %s failed\n", links[i].name);
                stop_flag = 1;
            }
        }
        if (n_links > 1) stride_posix_link_fanout(&app.link, link_tx, n_links); /* sent on the next pass */
    }
}

static int wait_fd(int fd, int timeout_ms)
{
    struct pollfd pf = {fd, POLLIN, 0};
    int r = poll(&pf, 1, timeout_ms);
    return r > 0 && (pf.revents & POLLIN);
}

/* 1 when the simulator has handled every instruction sent (its count, the latest byte on
 * the sync connection, equals ours). */
static int sim_caught_up(void)
{
    uint8_t b[64];
    ssize_t n;
    while ((n = read(sync_uart.fd, b, sizeof b)) > 0) sync_count = b[n - 1];
    return sync_count == (uint8_t)app.bus.stats.tx_packets;
}

/* Run the bus until its current job is done (lockstep). */
static void lockstep_bus(void)
{
    uint32_t sent = app.bus.stats.tx_packets;
    int waited = 0;
    while (!stop_flag && !bus_uart.closed && stride_dxl_poll(&app.bus)) {
        if (app.bus.stats.tx_packets != sent) {  /* a new request went out: its reply may come */
            sent = app.bus.stats.tx_packets;
            waited = 0;
        }
        if (have_sync && !waited) {
            /* replies before the count: data waiting is read first; once caught up with none
             * waiting, no more is coming */
            if (wait_fd(bus_uart.fd, 0)) continue;
            if (sim_caught_up()) {
                waited = 1;
            } else {
                struct pollfd pf[2] = {{bus_uart.fd, POLLIN, 0}, {sync_uart.fd, POLLIN, 0}};
                if (poll(pf, 2, lockstep_wait_ms) > 0) continue;
                waited = 1;
            }
            vclock_us += LOCKSTEP_STEP_US;
            continue;
        }
        if (wait_fd(bus_uart.fd, waited ? 0 : lockstep_wait_ms)) continue;
        waited = 1;
        vclock_us += LOCKSTEP_STEP_US;  /* nothing is coming: let the driver's timeout run */
    }
    /* A cycle that only wrote (the app reads at its feedback rate) has no reply to pace it:
     * the simulator's count says when it has handled the write, and it sends that only once
     * the host has had its say, as it holds a read's replies. Without the sync connection
     * the next read's reply paces the run, a few ticks later at most. */
    while (have_sync && !stop_flag && !bus_uart.closed && !sim_caught_up())
        if (!wait_fd(sync_uart.fd, lockstep_wait_ms)) break;
}

static void sleep_until_us(uint64_t t_us)
{
    struct timespec ts = {(time_t)(t_us / 1000000u), (long)(t_us % 1000000u) * 1000L};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR && !stop_flag) {
    }
}

static uint64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

int main(int argc, char **argv)
{
    const char *model_path = NULL, *bus_path = NULL, *sync_path = NULL;
    const char *link_specs[MAX_LINKS];
    int info = 0, lockstep = 0, node = 1;
    long max_ticks = -1;
    uint32_t baud = 2000000u, reply_margin_us = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int more = i + 1 < argc;
        if (!strcmp(a, "--model") && more) model_path = argv[++i];
        else if (!strcmp(a, "--info")) info = 1;
        else if (!strcmp(a, "--bus") && more) bus_path = argv[++i];
        else if (!strcmp(a, "--baud") && more) baud = (uint32_t)strtoul(argv[++i], NULL, 10);
        else if (!strcmp(a, "--link") && more && n_links < MAX_LINKS) link_specs[n_links++] = argv[++i];
        else if (!strcmp(a, "--node") && more) node = atoi(argv[++i]);
        else if (!strcmp(a, "--lockstep")) lockstep = 1;
        else if (!strcmp(a, "--lockstep-wait-ms") && more) lockstep_wait_ms = atoi(argv[++i]);
        else if (!strcmp(a, "--lockstep-sync") && more) sync_path = argv[++i];
        else if (!strcmp(a, "--ticks") && more) max_ticks = atol(argv[++i]);
        else if (!strcmp(a, "--reply-margin-us") && more) reply_margin_us = (uint32_t)strtoul(argv[++i], NULL, 10);
        else {
            fprintf(stderr, "stride_fw: unknown or incomplete argument '%s'\n", a);
            usage();
            return 2;
        }
    }
    if (lockstep_wait_ms < 1 || lockstep_wait_ms > 60000) {
        fprintf(stderr, "stride_fw: --lockstep-wait-ms %d outside 1..60000\n", lockstep_wait_ms);
        return 2;
    }
    if (node < 1 || node > 15) {
        fprintf(stderr, "stride_fw: --node %d outside 1..15\n", node);
        return 2;
    }
    if (stride_posix_load_model(&model, model_path) != 0) return 1;
    printf("MODEL %s joints=%d bodies=%d mass=%.3f rate=%.0f\n", model.name, model.n_joints, model.n_bodies,
           (double)model.total_mass, (double)model.gait.control_rate_hz);
    if (info) {
        for (int j = 0; j < model.n_joints; j++)
            printf("JOINT %d %s id=%d limits=[%.3f,%.3f]\n", j, model.joints[j].name, model.joints[j].servo_id,
                   (double)model.joints[j].lower, (double)model.joints[j].upper);
        return 0;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);

    stride_hal_uart uart_hal;
    stride_hal_clock clock_hal = lockstep ? (stride_hal_clock){virtual_now, NULL} : stride_posix_clock_hal();
    if (bus_path) {
        char err[200];
        if (!stride_posix_uart_open(&bus_uart, bus_path, baud, err, sizeof err)) {
            fprintf(stderr, "stride_fw: servo bus: %s\n", err);
            return 1;
        }
        uart_hal = stride_posix_uart_hal(&bus_uart);
        if (sync_path) {
            if (!lockstep || strncmp(sync_path, "tcp:", 4) != 0 ||
                !stride_posix_uart_open(&sync_uart, sync_path, baud, err, sizeof err)) {
                fprintf(stderr, "stride_fw: --lockstep-sync %s: %s\n", sync_path,
                        lockstep ? (strncmp(sync_path, "tcp:", 4) ? "want tcp:HOST:PORT" : err) : "needs --lockstep");
                return 1;
            }
            have_sync = 1;
        }
    }
    /* a PTY to a host process adds scheduling delay the wire does not have */
    if (reply_margin_us == 0) reply_margin_us = bus_path ? 20000u : 300u;
    int bad = -1;
    if (stride_app_init(&app, &model, (uint8_t)node, bus_path ? &uart_hal : NULL, &clock_hal, reply_margin_us, &bad) != 0) {
        fprintf(stderr, "stride_fw: servo bus configuration refused (joint %d)\n", bad);
        return 1;
    }
    for (int i = 0; i < n_links; i++) {
        if (stride_posix_link_open(&links[i], link_specs[i]) != 0) {
            fprintf(stderr, "stride_fw: cannot open link '%s'\n", link_specs[i]);
            return 1;
        }
        stride_link_init(&link_tx[i], (uint8_t)node, NULL, 0, 0);
        printf("LINK %s %s\n", link_specs[i], links[i].name);
    }
    printf("READY\n");
    fflush(stdout);

    /* In lockstep the run starts when the host is there: otherwise how much of the first
     * ticks' output it sees would depend on when it connected. */
    for (int i = 0; lockstep && i < n_links && !stop_flag; i++) {
        while (links[i].listen_fd >= 0 && !stride_posix_stream_ready(&links[i]) && !stop_flag) {
            struct pollfd pf = {links[i].listen_fd, POLLIN, 0};
            poll(&pf, 1, 100);
        }
    }

    const uint32_t period_us = (uint32_t)(1e6f / model.gait.control_rate_hz);
    uint64_t next_us = mono_us();
    for (long t = 0; !stop_flag && (max_ticks < 0 || t < max_ticks); t++) {
        if (bus_uart.closed) {
            /* the servo bus over TCP is a simulator or a mock: without it there is nothing to
             * drive, and spinning on a dead socket would outlive the run */
            fprintf(stderr, "stride_fw: the servo bus %s closed: exiting\n", bus_path);
            break;
        }
        uint32_t tick_start = lockstep ? vclock_us : (uint32_t)mono_us();
        poll_links(tick_start / 1000u);
        stride_app_tick(&app, tick_start / 1000u);
        /* the simulator reads this tick's output up to the mark before it steps the physics */
        if (lockstep) stride_link_send_tick_mark(&app.link, (uint32_t)(t + 1), app.cycles_started);
        poll_links(tick_start / 1000u);
        if (lockstep) {
            if (app.have_bus) lockstep_bus();
            vclock_us = tick_start + period_us;
        } else {
            next_us += period_us;
            uint64_t now = mono_us();
            if (now > next_us + 10u * period_us) next_us = now; /* fell far behind: do not burst */
            /* A tick that ran past its slot (a slow machine, a sanitizer build) still lets the
             * bus finish its cycle, for up to one more period: not polling it would time every
             * servo out and fault the bus. The loop then runs slower (overruns are counted). */
            uint64_t bus_deadline = next_us > now ? next_us : now + period_us;
            for (;;) {
                uint64_t tn = mono_us();
                int busy = app.have_bus && stride_dxl_busy(&app.bus);
                if (stop_flag || (tn >= next_us && (!busy || tn >= bus_deadline))) break;
                if (app.have_bus) stride_dxl_poll(&app.bus);
                uint64_t until = tn < next_us ? next_us : bus_deadline;
                if (app.have_bus && stride_dxl_busy(&app.bus)) {
                    wait_fd(bus_uart.fd, until - tn > 1000 ? 1 : 0);
                } else if (tn < next_us) {
                    sleep_until_us(next_us);
                }
            }
        }
    }
    for (int i = 0; i < n_links; i++) stride_posix_link_close(&links[i]);
    if (bus_path) stride_posix_uart_close(&bus_uart);
    if (have_sync) stride_posix_uart_close(&sync_uart);
    return 0;
}
