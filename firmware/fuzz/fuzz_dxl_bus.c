/* fuzz_dxl_bus: the Dynamixel bus driver (stride_dxl) with the reference robot's servos
 * behind a fake UART whose replies are the fuzzer's bytes: status packets, fast sync read
 * replies, garbage, silences. Byte 0: bit 0 = run the real boot first (its replies come
 * from the input too), else the harness marks the bus booted; bit 1 = every fourth cycle
 * asks for non-finite goals; bit 2 = efforts too; bit 3 = position-only feedback; bit 4 =
 * three cycles in four write only (stride_dxl_cycle_write). The rest: a stream of reply chunks, each
 * a length byte L then L bytes handed to the driver's next read (L = 0: nothing comes
 * now, time passes). Properties: no out-of-bounds access or UB; every goal position the
 * driver writes (SYNC_WRITE, decoded from what it sent) is the goal it was given, clamped
 * to the joint's limits, and where that goal was not finite the servo's previous goal (a
 * NaN must not become a position: on x86 it would turn into the centre tick, 0 rad);
 * feedback taken is finite. */
#include "fuzz_common.h"
#include "stride_dxl.h"
#include "stride_dxl_robot.h"

static stride_model model;
static stride_dxl_config cfg;
static stride_dxl_bus bus;
static fuzz_in in;
static uint32_t clock_us;
static stride_dxl_decoder wdec;
static stride_dxl_packet wpkt;
static float given[STRIDE_DXL_MAX_SERVOS];        /* goals of the cycle in flight */
static int32_t last_ticks[STRIDE_DXL_MAX_SERVOS];
static uint32_t have_last;

static void check_goal_write(const stride_dxl_packet *p)
{
    if (p->inst != STRIDE_DXL_SYNC_WRITE || p->n_params < 4) return;
    uint16_t addr = stride_dxl_get16(&p->params[0]), len = stride_dxl_get16(&p->params[2]);
    if (addr != STRIDE_DXL_INDIRECT_DATA && addr != STRIDE_DXL_ADDR_GOAL_POSITION) return;
    FUZZ_CHECK(len >= 4);
    for (size_t k = 4; k + 1u + len <= p->n_params; k += 1u + len) {
        uint8_t id = p->params[k];
        int i = -1;
        for (int s = 0; s < cfg.n_servos; s++)
            if (cfg.servo[s].id == id) i = s;
        FUZZ_CHECK(i >= 0);
        int32_t ticks = (int32_t)stride_dxl_get32(&p->params[k + 1]);
        float q = stride_dxl_ticks_to_joint(&cfg.servo[i], ticks);
        FUZZ_CHECK(q >= cfg.servo[i].q_min - 0.002f && q <= cfg.servo[i].q_max + 0.002f);
        float g = given[i];
        if (isfinite(g)) {
            g = g < cfg.servo[i].q_min ? cfg.servo[i].q_min : (g > cfg.servo[i].q_max ? cfg.servo[i].q_max : g);
            FUZZ_CHECK(ticks == stride_dxl_joint_to_ticks(&cfg.servo[i], g));
        } else if (have_last & (1u << i)) {
            FUZZ_CHECK(ticks == last_ticks[i]);
        }
        last_ticks[i] = ticks;
        have_last |= 1u << i;
    }
}

static size_t uart_write(void *ctx, const uint8_t *data, size_t len)
{
    (void)ctx;
    size_t off = 0;
    while (off < len) {
        off += stride_dxl_decoder_push(&wdec, data + off, len - off);
        while (stride_dxl_decoder_next(&wdec, &wpkt)) check_goal_write(&wpkt);
    }
    return len;
}

static size_t uart_read(void *ctx, uint8_t *buf, size_t cap)
{
    (void)ctx;
    size_t want = fz_u8(&in);
    if (want == 0) {
        clock_us += 1000u;
        return 0;
    }
    return fz_bytes(&in, buf, want < cap ? want : cap);
}

static bool uart_tx_done(void *ctx)
{
    (void)ctx;
    return true;
}

static uint32_t now(void *ctx)
{
    (void)ctx;
    return clock_us += 20u;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (model.n_joints == 0) {
        if (stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len).status != STRIDE_MODEL_OK)
            abort();
        stride_dxl_config_defaults(&cfg);
        if (stride_dxl_config_from_model(&cfg, &model) >= 0) abort();
    }
    in = (fuzz_in){data, size};
    uint8_t mode = fz_u8(&in);
    /* bit 3: the firmware's position-only feedback (else the driver's full default) */
    cfg.feedback = (mode & 8u) ? STRIDE_DXL_FEEDBACK_POSITION : STRIDE_DXL_FEEDBACK_FULL;
    clock_us = 0;
    have_last = 0;
    stride_dxl_decoder_init(&wdec);
    stride_hal_uart uart = {uart_write, uart_read, uart_tx_done, NULL, NULL, STRIDE_DXL_DEFAULT_BAUD, NULL};
    stride_hal_clock clk = {now, NULL};
    int bad = -1;
    if (!stride_dxl_init(&bus, &cfg, &uart, &clk, &bad)) abort();
    stride_dxl_boot(&bus);
    if (!(mode & 1u)) {
        /* as after a good boot: every servo configured, status replies on, no return delay */
        bus.job = STRIDE_DXL_JOB_NONE;
        bus.state = STRIDE_DXL_READY;
        for (int i = 0; i < cfg.n_servos; i++) {
            bus.srl[i] = cfg.status_return_level;
            bus.rdt[i] = cfg.return_delay;
            bus.servo[i].model_number = cfg.servo[i].model_number;
        }
    }
    float goal[STRIDE_DXL_MAX_SERVOS], effort[STRIDE_DXL_MAX_SERVOS];
    int polls = 0;
    for (int cycle = 0; cycle < 64 && in.left && polls < 100000; cycle++) {
        while (stride_dxl_poll(&bus) && polls < 100000) polls++;
        stride_dxl_state st = stride_dxl_get_state(&bus);
        if (st != STRIDE_DXL_READY && st != STRIDE_DXL_FAULT) continue;
        int bad_goal = (mode & 2u) && cycle % 4 == 3;
        for (int i = 0; i < cfg.n_servos; i++) {
            const stride_joint *jt = &model.joints[i];
            goal[i] = bad_goal ? (i % 3 == 0 ? NAN : (i % 3 == 1 ? INFINITY : -INFINITY)) : jt->q_rest + 0.01f * (float)cycle;
            effort[i] = bad_goal ? NAN : 0.1f;
        }
        if (cycle == 10) stride_dxl_set_torque(&bus, true);
        if (cycle == 20) (void)stride_dxl_reboot(&bus, 3);
        if (stride_dxl_get_state(&bus) == STRIDE_DXL_READY || stride_dxl_get_state(&bus) == STRIDE_DXL_FAULT) {
            if (!stride_dxl_busy(&bus)) memcpy(given, goal, sizeof given);
        }
        /* bit 4: three cycles in four write only, as the firmware's feedback rate has them */
        if ((mode & 16u) && cycle % 4 != 0)
            (void)stride_dxl_cycle_write(&bus, goal, (mode & 4u) ? effort : NULL);
        else
            (void)stride_dxl_cycle_start(&bus, goal, (mode & 4u) ? effort : NULL);
        for (int i = 0; i < cfg.n_servos; i++) {
            const stride_dxl_servo_status *s = stride_dxl_servo(&bus, i);
            if (s->valid) FUZZ_CHECK(isfinite(s->q) && ((mode & 8u) ? isnan(s->qd) : isfinite(s->qd)));
        }
    }
    return 0;
}
