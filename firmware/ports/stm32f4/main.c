/* main: the STM32F405/407 firmware (the STM32F4 port of firmware/app). Loads the robot
 * model (the flash model slot when it holds a valid one, else the default linked in), brings
 * up the servo bus (USART1 at 2 Mbps, half duplex through the direction pin PA8), the host
 * link (USART2, 1 Mbps, COBS framing; and CAN1 at 500 kbit/s when a transceiver answers), the
 * text console (USART3, 115200) and the independent watchdog, then runs the control tick
 * from TIM3 at the model's rate. All I/O moves through interrupt-fed rings: the tick never
 * waits for a wire.
 *
 * Modes (the boot block's mode word, written only by an emulator; see stm32f4_port.h):
 *   real time (default): TIM3 paces the tick, the bus cycle runs between ticks.
 *   lockstep: as stride_fw --lockstep, the clock is virtual and each tick's bus exchange runs
 *     to its end before the next, so the simulator's servo replies set the pace. When no reply
 *     comes for 2 s of (emulator) time, the virtual clock moves on 0.5 ms at a time so the
 *     driver's timeouts run as on hardware.
 *   bench (the bench image stride_fw_bench.elf only, with lockstep, under QEMU -icount
 *     shift=0): TIM5 counts one per instruction; each walking tick's stages are timed inside
 *     the tick (firmware/bench/stride_tick_probe) and mean/max printed on the console every
 *     200 ticks ("BENCH ..." lines). The shipped image stride_fw.elf has no bench code and
 *     runs a bench request as plain lockstep.
 *   crash (test only): a division by zero once the bus is up, to exercise the fault report. */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>
#include "stm32f4_board.h"
#include "stm32f4_can.h"
#include "stm32f4_port.h"
#include "stm32f4_regs.h"
#include "stm32f4_uart.h"
#include "stride_app.h"
#include "stride_dxl.h"

#define NODE 1u
#define BUS_BAUD 2000000u
#define HOST_BAUD 1000000u
#define CONSOLE_BAUD 115200u
#define CAN_BITRATE 500000u
#define WATCHDOG_MS 100u
#define MODEL_SLOT_MAX 16384u
#define LOCKSTEP_WAIT_US 2000000u
#define LOCKSTEP_STEP_US 500u
#define BENCH_REPORT_TICKS 200u
#define BENCH_BUDGET 30000u /* instructions a whole tick (issue 9's target) */

__attribute__((section(".boot_block"))) stm32f4_boot_block stm32f4_boot;
extern const uint8_t _model_slot[];

static stride_model model;
static stride_app app;
static stm32f4_uart bus_uart, host_uart, con_uart;
static bool can_up;
static uint32_t vclock_us;

#ifdef STM32F4_BENCH
/* bench: the servo bus interrupt's instructions (with its two timer reads), part of bus I/O */
static volatile uint32_t bus_isr_ticks;
void USART1_IRQHandler(void)
{
    uint32_t t0 = stm32f4_ticks();
    stm32f4_uart_service(&bus_uart, USART1_BASE);
    bus_isr_ticks += stm32f4_ticks() - t0;
}
#else
static const uint32_t bus_isr_ticks = 0;
void USART1_IRQHandler(void) { stm32f4_uart_service(&bus_uart, USART1_BASE); }
#endif
void USART2_IRQHandler(void) { stm32f4_uart_service(&host_uart, USART2_BASE); }
void USART3_IRQHandler(void) { stm32f4_uart_service(&con_uart, USART3_BASE); }

/* ---- console: a few words of text, no printf (it would link double-precision code) ---- */

static void con_str(const char *s) { stm32f4_uart_write(&con_uart, (const uint8_t *)s, strlen(s)); }

static void con_u32(uint32_t v)
{
    char b[11];
    int i = 10;
    b[i] = 0;
    do {
        b[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v && i > 0);
    con_str(&b[i]);
}

static void con_hex(uint32_t v)
{
    char b[11] = "0x";
    for (int i = 0; i < 8; i++) b[2 + i] = "0123456789abcdef"[(v >> (28 - 4 * i)) & 15u];
    b[10] = 0;
    con_str(b);
}

static void con_kv(const char *k, uint32_t v)
{
    con_str(" ");
    con_str(k);
    con_str("=");
    con_u32(v);
}

static void con_flush(void)
{
    for (uint32_t i = 0; i < 10000000u && !stm32f4_uart_tx_done(&con_uart); i++) {
    }
}

/* ---- host link: bytes and frames between the rings and the endpoint ---------------------- */

/* With CAN up, each frame from the endpoint goes to both: encoded into the serial pending
 * buffer and queued for the CAN mailboxes (every host sees all telemetry and every Ack, as
 * with the POSIX port's several links). */
#define CAN_TX_RING 32u
static stride_can_frame can_tx[CAN_TX_RING];
static uint8_t can_tx_head, can_tx_len;
static uint8_t ser_buf[STRIDE_LINK_FRAME_MAX_ENCODED];
static size_t ser_len, ser_pos;

static void serial_out(void)
{
    const uint8_t *p;
    size_t len;
    while ((len = stride_link_tx_serial_peek(&app.link, &p)) > 0) {
        size_t w = stm32f4_uart_write(&host_uart, p, len);
        if (w == 0) break;
        stride_link_tx_serial_consume(&app.link, w);
    }
}

static void both_out(void)
{
    for (;;) {
        while (ser_pos < ser_len) {
            size_t w = stm32f4_uart_write(&host_uart, ser_buf + ser_pos, ser_len - ser_pos);
            if (w == 0) break;
            ser_pos += w;
        }
        if (ser_pos < ser_len) break;
        stride_can_frame f;
        if (!stride_link_tx_pop(&app.link, &f)) break;
        ser_len = stride_link_frame_encode(&f, ser_buf);
        ser_pos = 0;
        if (can_tx_len == CAN_TX_RING) {
            app.link.count.tx_overruns++; /* the host sees it in LinkStats2, as the link's own drops */
        } else {
            can_tx[(can_tx_head + can_tx_len) % CAN_TX_RING] = f;
            can_tx_len++;
        }
    }
    while (can_tx_len && stm32f4_can_send(&can_tx[can_tx_head])) {
        can_tx_head = (uint8_t)((can_tx_head + 1u) % CAN_TX_RING);
        can_tx_len--;
    }
}

/* Every STACK_EVERY ticks, between ticks: "STACK peak=N of=M" on the console whenever the
 * stack's high-water mark has grown (a board on the bench, and the QEMU tests, see how much
 * of the 8 KiB the walk has needed). */
#define STACK_EVERY 200u
static uint32_t stack_reported;
static void stack_report(uint32_t tick)
{
    if (tick % STACK_EVERY != 0u) return;
    const uint32_t peak = stm32f4_stack_peak();
    if (peak <= stack_reported) return;
    stack_reported = peak;
    con_str("STACK");
    con_kv("peak", peak);
    con_kv("of", stm32f4_stack_size());
    con_str("\r\n");
}

static void service_links(uint32_t now_ms)
{
    uint8_t buf[64];
    size_t n;
    while ((n = stm32f4_uart_read(&host_uart, buf, sizeof buf)) > 0) stride_link_rx_bytes(&app.link, buf, n, now_ms);
    if (!can_up) {
        serial_out();
        return;
    }
    stride_can_frame f;
    while (stm32f4_can_recv(&f)) stride_link_rx_frame(&app.link, &f, now_ms);
    both_out();
}

/* Until everything queued for the host has left (lockstep: the simulator reads up to the mark). */
static void flush_links(uint32_t now_ms)
{
    for (uint32_t i = 0; i < 1000000u; i++) {
        service_links(now_ms);
        const uint8_t *p;
        bool idle = can_up ? (ser_pos == ser_len && app.link.tx_len == 0)
                           : (stride_link_tx_serial_peek(&app.link, &p) == 0 && app.link.tx_len == 0);
        if (idle && host_uart.tx_head == host_uart.tx_tail) return;
    }
}

void stm32f4_report_crash(uint8_t cause, uint32_t fsr, uint32_t pc)
{
    stm32f4_boot.crash_magic = STM32F4_CRASH_MAGIC;
    stm32f4_boot.crash_cause = cause;
    stm32f4_boot.crash_fsr = fsr;
    stm32f4_boot.crash_pc = pc;
    stride_can_frame f;
    stride_link_encode_crash_report(NODE, cause, 0, fsr, pc, &f);
    uint8_t enc[1 + STRIDE_LINK_FRAME_MAX_ENCODED];
    enc[0] = 0; /* a delimiter first: the interrupted frame, if any, is dropped, not merged */
    size_t n = stride_link_frame_encode(&f, enc + 1);
    stm32f4_uart_write_polled(USART2_BASE, enc, n + 1);
    if (can_up) {
        stm32f4_can_send(&f);
        for (uint32_t i = 0; i < 1000000u && (CAN_TSR & (7u << 26)) != (7u << 26); i++) {
        }
    }
    static const char msg[] = "CRASH cause=";
    stm32f4_uart_write_polled(USART3_BASE, (const uint8_t *)msg, sizeof msg - 1);
    uint8_t d = (uint8_t)('0' + cause);
    stm32f4_uart_write_polled(USART3_BASE, &d, 1);
    stm32f4_uart_write_polled(USART3_BASE, (const uint8_t *)"\r\n", 2);
}

/* ---- model ------------------------------------------------------------------------------ */

static const char *load_model(void)
{
    uint32_t len;
    memcpy(&len, _model_slot, sizeof len);
    if (len > 0 && len <= MODEL_SLOT_MAX) {
        if (stride_model_load(&model, _model_slot + 4, len).status == STRIDE_MODEL_OK) return "slot";
        con_str("MODEL slot invalid, using the built-in model\r\n");
    }
    stride_model_result r = stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len);
    return r.status == STRIDE_MODEL_OK ? "built-in" : NULL;
}

/* ---- bench (the bench image only, STM32F4_BENCH): instructions per stage. TIM5 counts one
 * per instruction under QEMU -icount shift=0 (on silicon: timer-clock ticks, two CPU cycles
 * each). The stages are timed inside the real tick by stride_tick_probe (link-time wrappers
 * around the stage functions stride_ctl_tick calls), on the controller's own data. -------- */

typedef struct {
    uint32_t n, max;
    uint64_t sum;
} stat;

static stat st_app, st_bus, st_bus_isr, st_bus_polls, st_bus_bytes, st_bus_wait, st_bus_wait_polls, st_link;
/* bench: each walking tick whole (its app tick and its bus I/O), and how many went over the
 * budget: the mean is held against it, these say how the ticks spread around it */
static stat st_whole;
static uint32_t st_over, app_last;

static void stat_add(stat *s, uint32_t v)
{
    s->n++;
    s->sum += v;
    if (v > s->max) s->max = v;
}

/* Only walking ticks are counted: the figures are those of the gait, not of standing still. */
static bool ctl_walks(const stride_controller *c)
{
    return c->state != STRIDE_CTL_BOOTING && !c->hold && c->torque_on && c->out.mode == STRIDE_GAIT_WALKING;
}

#ifdef STM32F4_BENCH
#include "stride_tick_probe.h"
static void stat_print(const char *name, const stat *s)
{
    con_str(" ");
    con_str(name);
    con_str("=");
    con_u32(s->n ? (uint32_t)(s->sum / s->n) : 0u);
    con_str("/");
    con_u32(s->max);
}

static stat st_stage[STRIDE_PROBE_N];
static uint32_t probe_seen;
/* the walking ticks of the last report window, for a median beside mean and max (a step's
 * first tick plans the whole step through the leg IK and lifts the mean) */
static uint32_t win[STRIDE_PROBE_N][BENCH_REPORT_TICKS], win_whole[BENCH_REPORT_TICKS], win_len;

static uint32_t median(uint32_t *v, uint32_t n)
{
    for (uint32_t i = 1; i < n; i++) /* insertion sort: 200 values, outside the measurement */
        for (uint32_t j = i; j > 0 && v[j - 1] > v[j]; j--) {
            uint32_t t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    return n ? v[n / 2] : 0u;
}

static void bench_start(void)
{
    stride_probe.now = stm32f4_ticks;
    stride_probe.enabled = 1;
}

/* After stride_app_tick: the stages of the controller tick it ran. */
static void bench_collect(void)
{
    if (stride_probe.ticks == probe_seen) return;
    probe_seen = stride_probe.ticks;
    for (int s = 0; s < STRIDE_PROBE_N; s++) {
        stat_add(&st_stage[s], stride_probe.stage[s]);
        if (win_len < BENCH_REPORT_TICKS) win[s][win_len] = stride_probe.stage[s];
    }
    if (win_len < BENCH_REPORT_TICKS) win_len++;
}

/* After the tick's bus I/O: the tick whole, into the window beside its stages. */
static void bench_whole(uint32_t whole)
{
    if (win_len > 0) win_whole[win_len - 1] = whole;
}

static void bench_report(void)
{
    con_str("BENCH");
    con_kv("ticks", app.ticks);
    con_kv("walked", st_app.n);
    stat_print("app", &st_app);
    stat_print("ctl", &st_stage[STRIDE_PROBE_TICK]);
    for (int s = 0; s < STRIDE_PROBE_TICK; s++) stat_print(stride_probe_stage_name[s], &st_stage[s]);
    stat_print("bus", &st_bus);
    stat_print("buspolls", &st_bus_polls);
    stat_print("busisr", &st_bus_isr);
    stat_print("busbytes", &st_bus_bytes);
    stat_print("buswait", &st_bus_wait);
    stat_print("buswaitpolls", &st_bus_wait_polls);
    stat_print("link", &st_link);
    stat_print("whole", &st_whole);
    con_kv("over", st_over);
    con_str("\r\n");
    if (win_len > 0) { /* medians of the window: "BENCHMED stage=median ..." */
        con_str("BENCHMED");
        con_kv("n", win_len);
        con_kv("ctl", median(win[STRIDE_PROBE_TICK], win_len));
        for (int s = 0; s < STRIDE_PROBE_TICK; s++) con_kv(stride_probe_stage_name[s], median(win[s], win_len));
        con_kv("whole", median(win_whole, win_len));
        con_str("\r\n");
    }
    win_len = 0;
}
#else
static void bench_start(void) {}
static void bench_collect(void) {}
static void bench_whole(uint32_t whole) { (void)whole; }
static void bench_report(void) {}
#endif

/* ---- clocks for the app and the bus driver ----------------------------------------------- */

static uint32_t real_now(void *ctx)
{
    (void)ctx;
    return stm32f4_now_us();
}

static uint32_t virtual_now(void *ctx)
{
    (void)ctx;
    return vclock_us;
}

static void wait_for_interrupt(bool (*work)(void))
{
    /* with interrupts masked, an interrupt that comes after the check still ends the WFI */
    stm32f4_irq_off();
    if (!work()) __asm volatile("wfi");
    stm32f4_irq_on();
}

static bool bus_bytes(void) { return stm32f4_uart_rx_count(&bus_uart) > 0; }
static bool loop_work(void)
{
    return stm32f4_tick_pending || bus_bytes() || stm32f4_uart_rx_count(&host_uart) > 0;
}

/* Run the bus until its job is done (lockstep). */
static void lockstep_bus(bool bench)
{
    uint32_t sent = app.bus.stats.tx_packets, since = stm32f4_now_us(), rx0 = app.bus.stats.rx_bytes;
    bool waited = false, first = true;
    uint32_t bus_ticks = 0, polls = 0, wait_ticks = 0, wait_polls = 0, isr0 = bus_isr_ticks;
    for (;;) {
        /* bench: the polls that moved bytes (sent, or took some from the ring) count as bus
         * work, the others (an empty ring, or a fast read's reply left there until it has all
         * landed: a count and a compare) as waiting, apart; each without the USART interrupts
         * that fell in it, which are counted whole below wherever they fell */
        uint32_t rx = app.bus.stats.rx_bytes, tx = app.bus.stats.tx_packets;
        /* the interrupt count and the clock read together (masked): an interrupt between the
         * two reads would be subtracted without having been timed, and a short poll's
         * difference would wrap */
        stm32f4_irq_off();
        const uint32_t in_isr = bus_isr_ticks, t0 = stm32f4_ticks();
        stm32f4_irq_on();
        bool busy = stride_dxl_poll(&app.bus);
        stm32f4_irq_off();
        const uint32_t t1 = stm32f4_ticks(), isr_in_poll = bus_isr_ticks - in_isr;
        stm32f4_irq_on();
        uint32_t dt = t1 - t0 - isr_in_poll;
        if (first || app.bus.stats.rx_bytes != rx || app.bus.stats.tx_packets != tx) {
            bus_ticks += dt;
            polls++;
        } else {
            wait_ticks += dt;
            wait_polls++;
        }
        first = false;
        if (!busy) break;
        if (app.bus.stats.tx_packets != sent) {
            sent = app.bus.stats.tx_packets;
            since = stm32f4_now_us();
            waited = false;
        }
        if (bus_bytes() || !stm32f4_uart_tx_done(&bus_uart)) continue;
        if (!waited && stm32f4_now_us() - since < LOCKSTEP_WAIT_US) {
            /* bench (QEMU -icount): spin, no WFI, TIM3 is off (its interrupts would count);
             * the emulator hands over the reply bytes between its instruction slices */
            if (!bench) wait_for_interrupt(bus_bytes); /* a byte, or TIM3's 1 ms wake-up */
            continue;
        }
        /* nothing is coming: let the driver's timeout run (bench mode too, so a servo that
         * does not answer cannot hang the measurement) */
        waited = true;
        vclock_us += LOCKSTEP_STEP_US;
    }
    if (bench && ctl_walks(&app.ctl)) {
        uint32_t isr = bus_isr_ticks - isr0;
        stat_add(&st_bus, bus_ticks + isr);
        stat_add(&st_bus_isr, isr);
        stat_add(&st_bus_polls, polls);
        stat_add(&st_bus_bytes, app.bus.stats.rx_bytes - rx0);
        const uint32_t whole = app_last + bus_ticks + isr;
        stat_add(&st_whole, whole);
        st_over += whole > BENCH_BUDGET;
        bench_whole(whole);
        stat_add(&st_bus_wait, wait_ticks);
        stat_add(&st_bus_wait_polls, wait_polls);
    }
}

static void report_last_reset(void)
{
    if (stm32f4_boot.crash_magic == STM32F4_CRASH_MAGIC) {
        stride_link_send_crash_report(&app.link, (uint8_t)stm32f4_boot.crash_cause, 1, stm32f4_boot.crash_fsr,
                                      stm32f4_boot.crash_pc);
        con_str("LAST RESET crash cause=");
        con_u32(stm32f4_boot.crash_cause);
        con_str(" pc=");
        con_hex(stm32f4_boot.crash_pc);
        con_str("\r\n");
    } else if (stm32f4_clk.reset_flags & (1u << 29)) {
        stride_link_send_crash_report(&app.link, STRIDE_CRASH_WATCHDOG, 1, 0, 0);
        con_str("LAST RESET watchdog\r\n");
    }
    stm32f4_boot.crash_magic = 0;
}

/* test only (STM32F4_MODE_STACK): the stack pointer walked down by hand (the firmware has
 * no recursion to overflow it with), a store each 64 bytes, until the guard faults */
static void __attribute__((noinline, noreturn)) overflow_now(void)
{
    for (;;) __asm volatile("sub sp, sp, #64\n str r0, [sp]" ::: "memory");
}

static void crash_now(void)
{
    REG32(0xE000ED14u) |= 1u << 4; /* CCR.DIV_0_TRP: integer division by zero faults */
    volatile uint32_t zero = 0, one = 1;
    volatile uint32_t q = one / zero;
    (void)q;
}

int main(void)
{
    stm32f4_board_init();
    uint32_t mode = (stm32f4_boot.mode & 0xFFFF0000u) == STM32F4_MODE_MAGIC ? stm32f4_boot.mode & 0xFFFFu : 0u;
    bool lockstep = (mode & (STM32F4_MODE_LOCKSTEP | STM32F4_MODE_BENCH)) != 0;
#ifdef STM32F4_BENCH
    bool bench = (mode & STM32F4_MODE_BENCH) != 0;
#else
    bool bench = false; /* bench mode is the bench image's (stride_fw_bench.elf): lockstep here */
#endif
    stm32f4_uart_init(&con_uart, USART3_BASE, IRQ_USART3, stm32f4_clk.apb1_hz, CONSOLE_BAUD, false);
    stm32f4_uart_init(&host_uart, USART2_BASE, IRQ_USART2, stm32f4_clk.apb1_hz, HOST_BAUD, false);
    stm32f4_uart_init(&bus_uart, USART1_BASE, IRQ_USART1, stm32f4_clk.apb2_hz, BUS_BAUD, true);
    con_str("STRIDE stm32f4");
    con_kv("sysclk", stm32f4_clk.sysclk_hz);
    con_str(stm32f4_clk.emulated ? " emulated" : (stm32f4_clk.hse_ok ? " hse" : " hsi"));
    con_str(lockstep ? (bench ? " bench" : " lockstep") : " realtime");
    con_str("\r\n");

    const char *src = load_model();
    if (!src) {
        con_str("FATAL no valid model\r\n");
        con_flush();
        for (;;) __asm volatile("wfi");
    }
    con_str("MODEL ");
    con_str(model.name);
    con_str(" ");
    con_str(src);
    con_kv("joints", (uint32_t)model.n_joints);
    con_kv("rate", (uint32_t)model.gait.control_rate_hz);
    con_str("\r\n");

    can_up = stm32f4_can_init(stm32f4_clk.apb1_hz, CAN_BITRATE);
    con_str(can_up ? "CAN up\r\n" : "CAN none (no controller answered)\r\n");

    stride_hal_uart bus_hal = stm32f4_uart_hal(&bus_uart);
    stride_hal_clock clock = {lockstep ? virtual_now : real_now, NULL};
    /* an emulated bus reaches a host process through sockets, a byte per emulator loop: allow for it */
    uint32_t margin = stm32f4_clk.emulated ? 200000u : 300u;
    int bad = -1;
    if (stride_app_init(&app, &model, NODE, &bus_hal, &clock, margin, &bad) != 0) {
        con_str("FATAL servo bus configuration refused, joint ");
        con_u32((uint32_t)bad);
        con_str("\r\n");
        con_flush();
        for (;;) __asm volatile("wfi");
    }
    report_last_reset();
    con_str("READY\r\n");
    if (mode & STM32F4_MODE_STACK) {
        con_flush();
        overflow_now();
    }

    const uint32_t period_us = (uint32_t)(1e6f / model.gait.control_rate_hz);
    if (bench) bench_start();
    if (lockstep) {
        if (!bench) stm32f4_tick_start(1000u); /* only wakes the bus wait: the clock is virtual */
        for (uint32_t t = 0;; t++) {
            uint32_t tick_start = vclock_us;
            const uint32_t l0 = stm32f4_ticks();
            service_links(tick_start / 1000u);
            const uint32_t t0 = stm32f4_ticks();
            stride_app_tick(&app, tick_start / 1000u);
            const uint32_t t1 = stm32f4_ticks();
            stride_link_send_tick_mark(&app.link, t + 1u, app.cycles_started);
            flush_links(tick_start / 1000u);
            if (bench && ctl_walks(&app.ctl)) {
                stat_add(&st_app, t1 - t0);
                app_last = t1 - t0;
                /* bench: the host link's own I/O (commands in; telemetry and the lockstep
                 * tick mark framed and written out): work between ticks, printed apart */
                stat_add(&st_link, (t0 - l0) + (stm32f4_ticks() - t1));
                bench_collect();
            }
            lockstep_bus(bench);
            stack_report(t); /* outside every measured span */
            vclock_us = tick_start + period_us;
            /* every BENCH_REPORT_TICKS walking ticks: a run that walks as far reports the same */
            if (bench && ctl_walks(&app.ctl) && st_app.n % BENCH_REPORT_TICKS == 0u) bench_report();
            if ((mode & STM32F4_MODE_CRASH) && app.cycles_started > 20u) crash_now();
        }
    }

    stm32f4_iwdg_start(WATCHDOG_MS);
    stm32f4_tick_start(period_us);
    for (;;) {
        uint32_t now_ms = stm32f4_now_us() / 1000u;
        service_links(now_ms);
        bool busy = stride_dxl_poll(&app.bus);
        if (stm32f4_tick_pending) {
            stm32f4_tick_pending = 0;
            stride_app_tick(&app, now_ms);
            service_links(now_ms);
            stm32f4_iwdg_kick();
            stack_report(app.ticks);
            if ((mode & STM32F4_MODE_CRASH) && app.cycles_started > 20u) crash_now();
        } else if (!busy) {
            wait_for_interrupt(loop_work); /* the bus driver polls its timeouts while busy */
        }
    }
}
