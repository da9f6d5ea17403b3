/* stride_dxl_probe: drives the servo bus driver (stride_dxl) from the command line over a
 * serial port, PTY or TCP: the POSIX test bench of the firmware driver against
 * `stride mock-servos` or real servos. It is the control loop here: it polls the driver
 * and reads commands from stdin, one answer line each:
 *   boot | torque on|off | goal INDEX RAD | cycles N [AMPLITUDE_RAD] | status | stats |
 *   reboot INDEX | clear-stats | quit
 * Usage: stride_dxl_probe --port PATH|tcp:HOST:PORT [--baud B] [--margin-us US]
 *        [--retries N] [--missed N] [--read auto|fast-sync|sync|bulk|fast-bulk]
 *        [--feedback full|position] [--return-delay R] [--srl 1|2]
 *        (--model FILE|default | --servo ID:MODEL[:DIR[:OFFSET[:MODE]]] ...)
 * --model takes the servo list (IDs, models, directions, offsets, joint limits) from a
 * compiled robot model, as the firmware does. --feedback position reads what the firmware's
 * control loop reads (present position only); the default reads current, velocity too. */
#define _DEFAULT_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "posix_model_file.h"
#include "stride_dxl.h"
#include "stride_dxl_robot.h"
#include "stride_posix_hal.h"

static stride_dxl_bus bus;
static float goal[STRIDE_DXL_MAX_SERVOS];

static void nap_us(long us)
{
    struct timespec ts = {0, us * 1000L};
    nanosleep(&ts, NULL);
}

/* poll until the current job is done (the probe's control loop) */
static void run_job(void)
{
    while (stride_dxl_poll(&bus))
        nap_us(20);
}

static void print_faults(void)
{
    printf(" faults=0x%08x", (unsigned)stride_dxl_fault_mask(&bus));
    for (int i = 0; i < bus.cfg.n_servos; i++) {
        const stride_dxl_servo_status *s = stride_dxl_servo(&bus, i);
        if (s->fault)
            printf(" %u:%s%s%s%s%s", (unsigned)bus.cfg.servo[i].id,
                   (s->fault & STRIDE_DXL_FAULT_MISSING) ? "missing," : "",
                   (s->fault & STRIDE_DXL_FAULT_MODEL) ? "model," : "",
                   (s->fault & STRIDE_DXL_FAULT_CONFIG) ? "config," : "",
                   (s->fault & STRIDE_DXL_FAULT_NO_REPLY) ? "no-reply," : "",
                   (s->fault & STRIDE_DXL_FAULT_HARDWARE) ? "hardware," : "");
    }
}

static void print_stats(const char *tag)
{
    const stride_dxl_stats *st = stride_dxl_get_stats(&bus);
    uint32_t n = st->cycles + st->cycles_partial;
    printf("%s state=%s cycles=%u partial=%u tx=%u rx=%u tx_bytes=%u rx_bytes=%u crc=%u timeouts=%u retries=%u "
           "stray=%u stale=%u overruns=%u rtt_avg_us=%u rtt_max_us=%u",
           tag, stride_dxl_state_str(stride_dxl_get_state(&bus)), (unsigned)st->cycles, (unsigned)st->cycles_partial,
           (unsigned)st->tx_packets, (unsigned)st->rx_packets, (unsigned)st->tx_bytes, (unsigned)st->rx_bytes,
           (unsigned)st->crc_errors, (unsigned)st->timeouts, (unsigned)st->retries, (unsigned)st->stray_packets,
           (unsigned)st->stale_replies,
           (unsigned)st->overruns, (unsigned)(n ? st->rtt_sum_us / n : 0), (unsigned)st->rtt_max_us);
    print_faults();
    printf("\n");
}

static int parse_servo(const char *arg, stride_dxl_servo_config *s)
{
    memset(s, 0, sizeof *s);
    s->direction = 1;
    s->operating_mode = STRIDE_DXL_MODE_POSITION;
    unsigned id = 0, model = 0, mode = STRIDE_DXL_MODE_POSITION;
    int dir = 1;
    float off = 0.0f;
    int n = sscanf(arg, "%u:%u:%d:%f:%u", &id, &model, &dir, &off, &mode);
    if (n < 2 || id > STRIDE_DXL_MAX_ID || (dir != 1 && dir != -1))
        return -1;
    s->id = (uint8_t)id;
    s->model_number = (uint16_t)model;
    s->direction = (int8_t)dir;
    s->offset = off;
    s->operating_mode = (uint8_t)mode;
    return 0;
}

static int usage(const char *why)
{
    fprintf(stderr, "stride_dxl_probe: %s\n"
                    "usage: stride_dxl_probe --port PATH|tcp:HOST:PORT [--baud B] [--margin-us US] [--retries N]\n"
                    "       [--missed N] [--read auto|fast-sync|sync|bulk|fast-bulk] [--feedback full|position]\n"
                    "       [--return-delay R] [--srl 1|2]\n"
                    "       (--model FILE|default | --servo ID:MODEL[:DIR[:OFFSET[:MODE]]] ...)\n", why);
    return 2;
}

int main(int argc, char **argv)
{
    stride_dxl_config cfg;
    stride_dxl_config_defaults(&cfg);
    const char *port = NULL;
    unsigned long baud = 2000000;
    for (int a = 1; a < argc; a++) {
        const char *k = argv[a];
        const char *v = a + 1 < argc ? argv[a + 1] : NULL;
        if (!v)
            return usage("missing value after the last option");
        a++;
        if (!strcmp(k, "--port"))
            port = v;
        else if (!strcmp(k, "--baud"))
            baud = strtoul(v, NULL, 10);
        else if (!strcmp(k, "--margin-us"))
            cfg.reply_margin_us = (uint32_t)strtoul(v, NULL, 10);
        else if (!strcmp(k, "--retries"))
            cfg.max_retries = (uint8_t)atoi(v);
        else if (!strcmp(k, "--missed"))
            cfg.max_missed_cycles = (uint8_t)atoi(v);
        else if (!strcmp(k, "--return-delay"))
            cfg.return_delay = (uint8_t)atoi(v);
        else if (!strcmp(k, "--srl"))
            cfg.status_return_level = (uint8_t)atoi(v);
        else if (!strcmp(k, "--read")) {
            if (!strcmp(v, "auto")) cfg.read_mode = STRIDE_DXL_READ_AUTO;
            else if (!strcmp(v, "fast-sync")) cfg.read_mode = STRIDE_DXL_READ_FAST_SYNC;
            else if (!strcmp(v, "sync")) cfg.read_mode = STRIDE_DXL_READ_SYNC;
            else if (!strcmp(v, "bulk")) cfg.read_mode = STRIDE_DXL_READ_BULK;
            else if (!strcmp(v, "fast-bulk")) cfg.read_mode = STRIDE_DXL_READ_FAST_BULK;
            else return usage("--read must be auto, fast-sync, sync, bulk or fast-bulk");
        } else if (!strcmp(k, "--feedback")) {
            if (!strcmp(v, "full")) cfg.feedback = STRIDE_DXL_FEEDBACK_FULL;
            else if (!strcmp(v, "position")) cfg.feedback = STRIDE_DXL_FEEDBACK_POSITION;
            else return usage("--feedback must be full or position");
        } else if (!strcmp(k, "--model")) {
            static stride_model model;
            if (stride_posix_load_model(&model, strcmp(v, "default") ? v : NULL) != 0)
                return 1;
            int bad = stride_dxl_config_from_model(&cfg, &model);
            if (bad >= 0) {
                fprintf(stderr, "stride_dxl_probe: joint %d (%s) of the model cannot be put on the bus\n", bad,
                        model.joints[bad].name);
                return 2;
            }
        } else if (!strcmp(k, "--servo")) {
            stride_dxl_servo_config s;
            if (parse_servo(v, &s) != 0 || !stride_dxl_config_add(&cfg, &s)) {
                fprintf(stderr, "stride_dxl_probe: bad or duplicate --servo '%s' (ID:MODEL[:DIR[:OFFSET[:MODE]]])\n", v);
                return 2;
            }
        } else {
            fprintf(stderr, "stride_dxl_probe: unknown option '%s'\n", k);
            return 2;
        }
    }
    if (!port)
        return usage("--port is required");
    stride_posix_uart uart;
    char err[256];
    if (!stride_posix_uart_open(&uart, port, (uint32_t)baud, err, sizeof err)) {
        fprintf(stderr, "stride_dxl_probe: %s\n", err);
        return 1;
    }
    stride_hal_uart hal = stride_posix_uart_hal(&uart);
    stride_hal_clock clk = stride_posix_clock_hal();
    int bad = -1;
    if (!stride_dxl_init(&bus, &cfg, &hal, &clk, &bad)) {
        fprintf(stderr, "stride_dxl_probe: invalid configuration (servo index %d: unknown model, mode or ID)\n", bad);
        return 2;
    }
    setvbuf(stdout, NULL, _IOLBF, 0);
    printf("READY servos=%u baud=%lu cycle_bytes=%u\n", (unsigned)cfg.n_servos, baud,
           (unsigned)stride_dxl_cycle_bytes(&cfg));
    char line[256];
    while (fgets(line, sizeof line, stdin)) {
        char cmd[32] = "";
        if (sscanf(line, "%31s", cmd) != 1)
            continue;
        if (!strcmp(cmd, "quit")) {
            break;
        } else if (!strcmp(cmd, "boot")) {
            stride_dxl_boot(&bus);
            run_job();
            for (int i = 0; i < cfg.n_servos; i++) {
                const stride_dxl_servo_status *s = stride_dxl_servo(&bus, i);
                goal[i] = 0.0f;
                (void)s;
            }
            printf("BOOT %s", stride_dxl_state_str(stride_dxl_get_state(&bus)));
            print_faults();
            printf("\n");
        } else if (!strcmp(cmd, "torque")) {
            char onoff[8] = "";
            sscanf(line, "%*s %7s", onoff);
            stride_dxl_set_torque(&bus, !strcmp(onoff, "on"));
            run_job();
            printf("TORQUE %s\n", onoff);
        } else if (!strcmp(cmd, "goal")) {
            int i = -1;
            float q = 0.0f;
            if (sscanf(line, "%*s %d %f", &i, &q) != 2 || i < 0 || i >= cfg.n_servos) {
                printf("ERR goal INDEX RAD (index 0..%d)\n", cfg.n_servos - 1);
                continue;
            }
            goal[i] = q;
            printf("GOAL %d %.4f\n", i, (double)q);
        } else if (!strcmp(cmd, "cycles")) {
            long n = 0;
            float amp = 0.0f;
            if (sscanf(line, "%*s %ld %f", &n, &amp) < 1 || n < 0) {
                printf("ERR cycles N [AMPLITUDE]\n");
                continue;
            }
            float g[STRIDE_DXL_MAX_SERVOS];
            uint32_t t0 = stride_posix_now_us();
            long refused = 0;
            for (long c = 0; c < n; c++) {
                for (int i = 0; i < cfg.n_servos; i++)
                    g[i] = goal[i] + amp * sinf(0.01f * (float)c + 0.3f * (float)i);
                if (!stride_dxl_cycle_start(&bus, g, NULL)) {
                    refused++;
                    if (stride_dxl_get_state(&bus) != STRIDE_DXL_READY && stride_dxl_get_state(&bus) != STRIDE_DXL_FAULT)
                        break;
                }
                run_job();
            }
            uint32_t dt = stride_posix_now_us() - t0;
            char tag[64];
            snprintf(tag, sizeof tag, "CYCLES n=%ld refused=%ld wall_us=%u", n, refused, (unsigned)dt);
            print_stats(tag);
        } else if (!strcmp(cmd, "status")) {
            for (int i = 0; i < cfg.n_servos; i++) {
                const stride_dxl_servo_status *s = stride_dxl_servo(&bus, i);
                printf("SERVO %d id=%u model=%u q=%.5f qd=%.4f current=%.4f load=%.4f raw=%d valid=%d fault=0x%02x "
                       "hw=0x%02x err=0x%02x missed=%u replies=%u timeouts=%u crc=%u errors=%u\n",
                       i, (unsigned)cfg.servo[i].id, (unsigned)s->model_number, (double)s->q, (double)s->qd,
                       (double)s->current, (double)s->load, (int)s->raw_position, (int)s->valid, (unsigned)s->fault,
                       (unsigned)s->hw_error, (unsigned)s->last_error, (unsigned)s->missed, (unsigned)s->replies,
                       (unsigned)s->timeouts, (unsigned)s->crc_errors, (unsigned)s->error_replies);
            }
            printf("END\n");
        } else if (!strcmp(cmd, "stats")) {
            print_stats("STATS");
        } else if (!strcmp(cmd, "clear-stats")) {
            memset(&bus.stats, 0, sizeof bus.stats);
            printf("CLEARED\n");
        } else if (!strcmp(cmd, "reboot")) {
            int i = -1;
            if (sscanf(line, "%*s %d", &i) != 1 || !stride_dxl_reboot(&bus, i)) {
                printf("ERR reboot INDEX (0..%d)\n", cfg.n_servos - 1);
                continue;
            }
            /* the reboot runs between cycles: poll until it has been done */
            do {
                run_job();
            } while (bus.reboot_mask);
            printf("REBOOT %d %s", i, stride_dxl_state_str(stride_dxl_get_state(&bus)));
            print_faults();
            printf("\n");
        } else {
            printf("ERR unknown command '%s'\n", cmd);
        }
    }
    stride_posix_uart_close(&uart);
    return 0;
}
