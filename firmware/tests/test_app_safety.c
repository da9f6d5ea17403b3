/* The application's last gate before the servos (stride_app): a non-finite joint target
 * from the controller is never sent (the last good targets go instead, the controller
 * faults with the numeric error), a target beyond its joint limit is clamped. The bus runs
 * on a fake UART that answers nothing, marked booted by hand. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "stride_app.h"

static uint32_t now_us;
static uint32_t clk(void *ctx) { (void)ctx; return now_us; }
static size_t u_write(void *ctx, const uint8_t *d, size_t n) { (void)ctx; (void)d; return n; }
static size_t u_read(void *ctx, uint8_t *b, size_t cap) { (void)ctx; (void)b; (void)cap; return 0; }
static bool u_done(void *ctx) { (void)ctx; return true; }

static stride_model model;
static stride_app app;

static void start(void)
{
    assert_int_equal(stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len).status,
                     STRIDE_MODEL_OK);
    stride_hal_uart uart = {u_write, u_read, u_done, NULL, NULL, 2000000u, NULL};
    stride_hal_clock clock = {clk, NULL};
    int bad = -1;
    assert_int_equal(stride_app_init(&app, &model, 1, &uart, &clock, 300, &bad), 0);
    /* as after a good boot (nothing answers this UART) */
    app.bus.job = STRIDE_DXL_JOB_NONE;
    app.bus.state = STRIDE_DXL_READY;
    stride_app_tick(&app, 0);
    assert_int_equal(app.ctl.state, STRIDE_CTL_IDLE);
}

static void finish_cycle(void)
{
    for (int k = 0; k < 100000 && stride_dxl_poll(&app.bus); k++) now_us += 10;
}

static int32_t ticks_of(int j, float q) { return stride_dxl_joint_to_ticks(&app.bus.cfg.servo[j], q); }

static void test_non_finite_target_is_never_sent(void **st)
{
    (void)st;
    start();
    finish_cycle();
    const float q3 = app.q_sent[3];
    app.ctl.q_target[3] = NAN;        /* a bug upstream */
    app.ctl.q_target[4] = INFINITY;
    stride_app_tick(&app, 5);
    assert_int_equal(app.bad_targets, 1);
    assert_int_equal(app.ctl.state, STRIDE_CTL_FAULT);
    assert_true(app.ctl.errors & STRIDE_ERR_NUMERIC);
    /* the goals of this tick's cycle are the last good ones */
    assert_int_equal(app.bus.goal_ticks[3], ticks_of(3, q3));
    assert_int_equal(app.bus.goal_ticks[4], ticks_of(4, model.joints[4].q_rest));
    assert_int_equal(app.bus.stats.bad_goals, 0);   /* the driver never even saw them */
    /* the host hears of it in the Heartbeat */
    stride_can_frame f;
    int seen = 0;
    for (int k = 0; k < 40; k++) {
        finish_cycle();
        stride_app_tick(&app, 10 + 5u * (uint32_t)k);
    }
    while (stride_link_tx_pop(&app.link, &f))
        if ((f.id >> 4) == STRIDE_MSG_HEARTBEAT && (f.data[2] | (f.data[3] << 8)) & STRIDE_ERR_NUMERIC) seen++;
    assert_true(seen > 0);
}

static void test_target_beyond_a_limit_is_clamped(void **st)
{
    (void)st;
    start();
    finish_cycle();
    app.ctl.q_target[5] = model.joints[5].upper + 0.5f;
    app.ctl.q_target[6] = model.joints[6].lower - 0.5f;
    stride_app_tick(&app, 5);
    assert_int_equal(app.clamped_targets, 2);
    assert_int_equal(app.bus.goal_ticks[5], ticks_of(5, model.joints[5].upper));
    assert_int_equal(app.bus.goal_ticks[6], ticks_of(6, model.joints[6].lower));
    assert_int_not_equal(app.ctl.state, STRIDE_CTL_FAULT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_non_finite_target_is_never_sent),
        cmocka_unit_test(test_target_beyond_a_limit_is_clamped),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
