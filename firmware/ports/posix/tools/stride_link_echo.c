/* stride_link_echo: a minimal board for testing the host link end to end. It runs the real
 * link endpoint (validation, result codes, parameter table, watchdog, telemetry rates) over
 * the POSIX transports, and stands in for the controller with a small state machine:
 * torque, stand/sit, a footprint queue completed one step per step_duration, stop, estop,
 * loads and forces stored, host loss stopping the walk. Telemetry values are synthetic.
 * The firmware's controller replaces the stand-in; the link calls stay the same.
 *
 *   stride_link_echo --link SPEC [--link SPEC ...] [--node N] [--tick-ms MS]
 *                    [--joints N] [--bodies N] [--protocol V] [--verbose]
 * Prints "LINK SPEC NAME" per transport (NAME: pty path or host:port), then "READY". */
#define _DEFAULT_SOURCE
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

#include "link_posix.h"
#include "stride_link.h"
#include "stride_params.h"

#define MAX_LINKS 4
#define FOOT_QUEUE 16

static volatile sig_atomic_t quit;
static void on_signal(int s) { (void)s; quit = 1; }

typedef struct { uint8_t seq, foot; float x, y, heading, duration; } footprint;

static struct {
    uint8_t state, torque_on;
    uint16_t errors, steps;
    footprint fq[FOOT_QUEUE];
    int fq_len;
    uint8_t next_foot;
    int step_active;
    uint32_t step_end_ms;
    int motion;            /* 0 footprints, 1 walk-to/path/velocity (timed) */
    uint32_t motion_end_ms;
    float load_mass[STRIDE_LINK_LOAD_SLOTS];
    float worst_ratio;
    int verbose;
    uint32_t tick;
} bot;

static stride_params params;
static stride_link links[MAX_LINKS];
static stride_posix_link ports[MAX_LINKS];
static int n_links;
static uint8_t n_joints = 21, n_bodies = 22;

static float total_load(void)
{
    float m = 0.0f;
    for (int i = 0; i < STRIDE_LINK_LOAD_SLOTS; i++) m += bot.load_mass[i];
    return m;
}

static int active(void) { return bot.state == STRIDE_STATE_WALKING || bot.state == STRIDE_STATE_STOPPING; }

static stride_link_result can_move(void)
{
    if (bot.state == STRIDE_STATE_FAULT) return STRIDE_RESULT_FAULT;
    if (!bot.torque_on) return STRIDE_RESULT_TORQUE_OFF;
    if (bot.state != STRIDE_STATE_STANDING && bot.state != STRIDE_STATE_WALKING) return STRIDE_RESULT_WRONG_STATE;
    return STRIDE_RESULT_OK;
}

static void start_walking(uint32_t now)
{
    bot.state = STRIDE_STATE_WALKING;
    if (!bot.step_active) {
        bot.step_active = 1;
        bot.step_end_ms = now + (uint32_t)(params.v[STRIDE_P_STEP_DURATION] * 1000.0f);
    }
}

static stride_link_result handle(stride_link *l, const stride_link_cmd *c, uint32_t now)
{
    stride_link_result r = STRIDE_RESULT_OK;
    switch (c->kind) {
    case STRIDE_CMD_ESTOP:
        bot.torque_on = 0;
        bot.state = STRIDE_STATE_FAULT;
        bot.errors |= STRIDE_ERR_ESTOP;
        bot.fq_len = 0;
        bot.step_active = 0;
        for (int i = 0; i < n_links; i++) stride_link_flush(&links[i], STRIDE_RESULT_FAULT);
        printf("ESTOP seq=%u tick=%u torque=0\n", c->seq, bot.tick);
        break;
    case STRIDE_CMD_STOP:
        bot.fq_len = bot.step_active ? 1 : 0; /* finish the step under way */
        bot.motion = 0;
        if (active()) bot.state = STRIDE_STATE_STOPPING;
        break;
    case STRIDE_CMD_TORQUE:
        if (c->u.torque.enable && bot.state == STRIDE_STATE_FAULT) r = STRIDE_RESULT_FAULT;
        else if (!c->u.torque.enable && active()) r = STRIDE_RESULT_WRONG_STATE; /* stop first */
        else {
            bot.torque_on = c->u.torque.enable;
            if (!bot.torque_on && bot.state == STRIDE_STATE_STANDING) bot.state = STRIDE_STATE_IDLE;
        }
        break;
    case STRIDE_CMD_CLEAR_ERRORS:
        bot.errors &= (uint16_t)~c->u.clear_errors.mask;
        if (bot.state == STRIDE_STATE_FAULT && !(bot.errors & STRIDE_ERR_ESTOP)) bot.state = STRIDE_STATE_IDLE;
        break;
    case STRIDE_CMD_POSTURE:
        if (bot.state == STRIDE_STATE_FAULT) r = STRIDE_RESULT_FAULT;
        else if (!bot.torque_on) r = STRIDE_RESULT_TORQUE_OFF;
        else if (active()) r = STRIDE_RESULT_WRONG_STATE;
        else bot.state = c->u.posture.stand ? STRIDE_STATE_STANDING : STRIDE_STATE_IDLE;
        break;
    case STRIDE_CMD_FOOTPRINT:
        if ((r = can_move()) != STRIDE_RESULT_OK) break;
        if (bot.fq_len == FOOT_QUEUE) {
            r = STRIDE_RESULT_QUEUE_FULL;
            break;
        }
        {
            footprint *f = &bot.fq[bot.fq_len++];
            f->seq = c->seq;
            f->foot = c->u.footprint.foot == STRIDE_FOOT_AUTO ? bot.next_foot : c->u.footprint.foot;
            bot.next_foot = (uint8_t)!f->foot;
            f->x = c->u.footprint.x;
            f->y = c->u.footprint.y;
            f->heading = c->u.footprint.heading;
            f->duration = c->u.footprint.duration;
        }
        bot.motion = 0;
        start_walking(now);
        break;
    case STRIDE_CMD_WALK_TO:
    case STRIDE_CMD_PATH:
    case STRIDE_CMD_WALK_VELOCITY:
        if ((r = can_move()) != STRIDE_RESULT_OK) break;
        if (c->kind == STRIDE_CMD_WALK_VELOCITY && c->u.walk_velocity.vx == 0.0f && c->u.walk_velocity.vy == 0.0f &&
            c->u.walk_velocity.wz == 0.0f) {
            if (active()) bot.state = STRIDE_STATE_STOPPING;
            break;
        }
        bot.motion = 1;
        bot.motion_end_ms = now + 2000u;
        start_walking(now);
        break;
    case STRIDE_CMD_LOAD:
        bot.load_mass[c->u.load.slot] = c->u.load.attach ? c->u.load.mass : 0.0f;
        break;
    case STRIDE_CMD_FORCE:
        break;
    default:
        r = STRIDE_RESULT_UNKNOWN_MESSAGE;
        break;
    }
    if (bot.verbose) printf("CMD kind=%d seq=%u result=%d\n", (int)c->kind, c->seq, (int)r);
    stride_link_ack(l, c, r, 0);
    return r;
}

static void step_done(uint32_t now)
{
    bot.step_active = 0;
    bot.steps++;
    float load = total_load();
    bot.worst_ratio = 0.4f + 0.15f * load;
    if (bot.fq_len > 0) {
        footprint f = bot.fq[0];
        memmove(&bot.fq[0], &bot.fq[1], sizeof bot.fq[0] * (size_t)(bot.fq_len - 1));
        bot.fq_len--;
        for (int i = 0; i < n_links; i++) {
            stride_link_send_footprint_done(&links[i], f.seq, f.foot, 0, f.x, f.y, f.heading);
            if (load > 2.0f) stride_link_send_violation(&links[i], 3, bot.steps, 0.5f * (load - 2.0f), 5);
        }
    }
    int more = bot.state == STRIDE_STATE_WALKING && (bot.fq_len > 0 || (bot.motion && (int32_t)(now - bot.motion_end_ms) < 0));
    if (more) start_walking(now);
    else {
        bot.motion = 0;
        bot.state = STRIDE_STATE_STANDING;
    }
}

static void telemetry(stride_link *l, uint32_t now, uint32_t compute_us)
{
    float t = (float)now * 0.001f;
    if (stride_link_due(l, STRIDE_TLM_HEARTBEAT, now)) {
        stride_link_heartbeat hb = {
            .state = bot.state, .torque_on = bot.torque_on, .errors = bot.errors,
            .queue_depth = (uint8_t)bot.fq_len, .step_count = bot.steps, .worst_ratio = bot.worst_ratio,
        };
        stride_link_send_heartbeat(l, &hb, now);
    }
    if (stride_link_due(l, STRIDE_TLM_BALANCE, now)) {
        for (uint8_t leg = 0; leg < 2; leg++) {
            float b[3] = {0.2f * sinf(t + (float)leg), 0.1f * cosf(t), 0.01f * (float)leg};
            float f[3] = {0.5f * sinf(t), -0.3f * (float)leg, 9.81f * (3.5f + total_load()) * 0.5f};
            stride_link_send_balance(l, leg, 1, b);
            stride_link_send_reaction(l, leg, f);
        }
    }
    if (stride_link_due(l, STRIDE_TLM_TORQUE, now)) {
        for (uint8_t j = 0; j < n_joints; j++) {
            float avail = 1.5f * params.v[STRIDE_P_STRENGTH_SCALE];
            float dyn = 0.3f * sinf(t + 0.3f * (float)j), stat = 0.25f * sinf(0.3f * (float)j);
            stride_link_send_joint_torque(l, j, dyn, stat, fabsf(dyn) / avail);
            stride_link_send_joint_strength(l, j, avail, -avail);
        }
    }
    if (stride_link_due(l, STRIDE_TLM_SERVO, now)) {
        for (uint8_t j = 0; j < n_joints; j++)
            stride_link_send_servo_status(l, j, (uint8_t)(j + 1), 0, 38.0f, 12.1f, 0.1f * sinf(t + (float)j), 0);
    }
    if (stride_link_due(l, STRIDE_TLM_STATS, now)) {
        stride_link_send_bus_stats(l, bot.tick, bot.tick, 0, 0);
        stride_link_send_link_stats(l);
        stride_link_send_tick_stats(l, compute_us, compute_us, 0);
    }
}

static void usage(void)
{
    fprintf(stderr, "usage: stride_link_echo --link SPEC [--link SPEC ...] [--node N] [--tick-ms MS] "
                    "[--joints N] [--bodies N] [--protocol V] [--verbose]\n");
}

int main(int argc, char **argv)
{
    const char *specs[MAX_LINKS];
    int n_specs = 0, node = 1, tick_ms = 10, protocol = STRIDE_LINK_PROTOCOL_VERSION;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--link") && i + 1 < argc && n_specs < MAX_LINKS) specs[n_specs++] = argv[++i];
        else if (!strcmp(argv[i], "--node") && i + 1 < argc) node = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--tick-ms") && i + 1 < argc) tick_ms = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--joints") && i + 1 < argc) n_joints = (uint8_t)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--bodies") && i + 1 < argc) n_bodies = (uint8_t)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--protocol") && i + 1 < argc) protocol = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--verbose")) bot.verbose = 1;
        else {
            usage();
            return 2;
        }
    }
    if (n_specs == 0 || node < 1 || node > 15 || tick_ms < 1) {
        usage();
        return 2;
    }
#ifdef __linux__
    prctl(PR_SET_PDEATHSIG, SIGTERM); /* never outlive the test that started us */
#endif
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    stride_params_init(&params, NULL);
    for (int i = 0; i < n_specs; i++) {
        if (stride_posix_link_open(&ports[i], specs[i]) != 0) {
            fprintf(stderr, "stride_link_echo: cannot open link '%s'\n", specs[i]);
            for (int k = 0; k < i; k++) stride_posix_link_close(&ports[k]);
            return 1;
        }
        stride_link_init(&links[i], (uint8_t)node, &params, n_joints, n_bodies);
        links[i].protocol = (uint8_t)protocol;
        printf("LINK %s %s\n", specs[i], ports[i].name);
        n_links++;
    }
    bot.state = STRIDE_STATE_IDLE;
    printf("READY\n");
    fflush(stdout);

    uint32_t next = stride_posix_now_ms();
    int was_lost = 1;
    while (!quit) {
        uint32_t now = stride_posix_now_ms();
        for (int i = 0; i < n_links; i++) stride_posix_link_poll(&ports[i], &links[i], &links[i], now);
        if ((int32_t)(now - next) >= 0) {
            next += (uint32_t)tick_ms;
            if ((int32_t)(now - next) >= 0) next = now + (uint32_t)tick_ms;
            bot.tick++;
            /* per tick, as the controller will: commands, watchdog, motion, telemetry */
            for (int i = 0; i < n_links; i++) {
                stride_link_cmd c;
                while (stride_link_pop(&links[i], &c)) handle(&links[i], &c, now);
            }
            int lost = 1;
            for (int i = 0; i < n_links; i++) lost &= stride_link_host_lost(&links[i], now);
            if (lost && !was_lost && active()) {
                bot.errors |= STRIDE_ERR_HOST_LOST;
                bot.fq_len = bot.step_active ? 1 : 0;
                bot.motion = 0;
                bot.state = STRIDE_STATE_STOPPING;
                printf("HOST_LOST tick=%u\n", bot.tick);
            }
            was_lost = lost;
            if (bot.step_active && (int32_t)(now - bot.step_end_ms) >= 0) step_done(now);
            if (bot.state == STRIDE_STATE_STOPPING && !bot.step_active) bot.state = STRIDE_STATE_STANDING;
            uint32_t compute = stride_posix_now_ms() - now;
            for (int i = 0; i < n_links; i++) {
                telemetry(&links[i], now, compute * 1000u);
                stride_posix_link_poll(&ports[i], &links[i], &links[i], now);
            }
            fflush(stdout);
        }
        struct pollfd pf[MAX_LINKS * 2];
        int np = 0;
        for (int i = 0; i < n_links; i++) {
            if (ports[i].fd >= 0) pf[np++] = (struct pollfd){.fd = ports[i].fd, .events = POLLIN};
            if (ports[i].listen_fd >= 0 && ports[i].fd < 0) pf[np++] = (struct pollfd){.fd = ports[i].listen_fd, .events = POLLIN};
        }
        int wait = (int)(int32_t)(next - stride_posix_now_ms());
        if (wait > 0) poll(pf, (nfds_t)np, wait);
    }
    for (int i = 0; i < n_links; i++) stride_posix_link_close(&ports[i]);
    return 0;
}
