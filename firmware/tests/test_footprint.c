/* Footprint queue (FIFO order, refusal when full, no loss) and the geometric step checks
 * on the default (reference) model. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <math.h>
#include <cmocka.h>

#include "stride_footprint.h"

static stride_model model;

static int setup(void **state)
{
    (void)state;
    stride_model_result r = stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len);
    return r.status == STRIDE_MODEL_OK ? 0 : -1;
}

static void test_queue_fifo_and_full(void **state)
{
    (void)state;
    stride_fp_queue q;
    stride_fp_queue_clear(&q);
    assert_true(STRIDE_FP_QUEUE_DEPTH >= 16);
    /* wrap the ring a few times: order kept, nothing lost */
    uint32_t next_in = 0, next_out = 0;
    for (int round = 0; round < 5; round++) {
        while (1) {
            stride_footprint fp = {next_in, STRIDE_FOOT_AUTO, (float)next_in, 0, 0, 0, 0};
            stride_fp_status st = stride_fp_queue_push(&q, &fp);
            if (st == STRIDE_FP_QUEUE_FULL) break;
            assert_int_equal(st, STRIDE_FP_OK);
            next_in++;
        }
        assert_int_equal(q.count, STRIDE_FP_QUEUE_DEPTH);
        assert_int_equal(stride_fp_queue_free(&q), 0);
        /* a refused push changed nothing */
        assert_int_equal(stride_fp_queue_peek(&q, 0)->seq, next_out);
        assert_int_equal(stride_fp_queue_peek(&q, STRIDE_FP_QUEUE_DEPTH - 1)->seq, next_in - 1);
        assert_null(stride_fp_queue_peek(&q, STRIDE_FP_QUEUE_DEPTH));
        for (int k = 0; k < 7 + round; k++) {
            stride_footprint out;
            assert_true(stride_fp_queue_pop(&q, &out));
            assert_int_equal(out.seq, next_out);
            assert_float_equal(out.x, (float)next_out, 0.0f);
            next_out++;
        }
    }
    stride_footprint out;
    while (stride_fp_queue_pop(&q, &out)) assert_int_equal(out.seq, next_out++);
    assert_int_equal(next_out, next_in);
    assert_false(stride_fp_queue_pop(&q, NULL));
}

static void test_floor_compose_relative(void **state)
{
    (void)state;
    stride_floor_pose a = {0.3f, -0.2f, 2.9f}, rel = {0.05f, 0.07f, 0.6f};
    stride_floor_pose w = stride_floor_compose(&a, &rel);
    stride_floor_pose back = stride_floor_relative(&a, &w);
    assert_float_equal(back.x, rel.x, 1e-6f);
    assert_float_equal(back.y, rel.y, 1e-6f);
    assert_float_equal(back.yaw, rel.yaw, 1e-6f);
    assert_true(w.yaw <= 3.1416f && w.yaw >= -3.1416f); /* wrapped */
    assert_float_equal(stride_wrap_angle(7.0f), 7.0f - 6.2831853f, 1e-5f);
}

static stride_fp_status check(float dx, float dy, float dyaw, int side)
{
    stride_step_limits lim;
    stride_step_limits_from_model(&model, &lim);
    float w = model.gait.step_width;
    float sg = side == STRIDE_LEFT ? 1.0f : -1.0f;
    stride_floor_pose stance = {0.0f, 0.0f, 0.0f};
    stride_floor_pose from = {0.0f, sg * w, 0.0f};
    stride_floor_pose to = {dx, sg * dy, sg * dyaw};
    return stride_footprint_check(&model, &lim, side, &stance, &from, &to);
}

static void test_step_checks(void **state)
{
    (void)state;
    stride_step_limits lim;
    stride_step_limits_from_model(&model, &lim);
    float w = model.gait.step_width, L = model.gait.step_length;
    for (int side = 0; side < 2; side++) {
        assert_int_equal(check(L, w, 0.0f, side), STRIDE_FP_OK);
        assert_int_equal(check(-0.5f * lim.max_backward, w, 0.0f, side), STRIDE_FP_OK);
        assert_int_equal(check(lim.max_forward * 1.01f + 1e-3f, w, 0.0f, side), STRIDE_FP_TOO_FAR);
        assert_int_equal(check(-lim.max_backward * 1.01f - 1e-3f, w, 0.0f, side), STRIDE_FP_TOO_FAR);
        assert_int_equal(check(0.0f, lim.max_lateral + 1e-3f, 0.0f, side), STRIDE_FP_TOO_FAR);
        assert_int_equal(check(0.5f * L, w, lim.max_turn + 0.01f, side), STRIDE_FP_TOO_FAR);
        /* landing on the far side of the stance foot */
        assert_int_equal(check(0.5f * L, -0.02f, 0.0f, side), STRIDE_FP_CROSSING);
        /* beside it but closer than the soles allow */
        assert_int_equal(check(0.0f, 0.5f * model.sole[0].width, 0.0f, side), STRIDE_FP_COLLISION);
        /* narrow and ahead: the soles still overlap when the step is shorter than a foot */
        assert_int_equal(check(0.5f * model.sole[0].length, 0.01f, 0.0f, side), STRIDE_FP_COLLISION);
        /* toe-out turned about the sole centre swings the heel into the stance foot */
        assert_int_equal(check(0.0f, w, lim.max_turn * 0.95f, side), STRIDE_FP_COLLISION);
    }
    stride_floor_pose s = {0, 0, 0}, f = {0, 0.07f, 0}, t = {NAN, 0.07f, 0};
    assert_int_equal(stride_footprint_check(&model, &lim, STRIDE_LEFT, &s, &f, &t), STRIDE_FP_BAD_NUMBER);
    t.x = 0.0f;
    assert_int_equal(stride_footprint_check(&model, &lim, 5, &s, &f, &t), STRIDE_FP_BAD_NUMBER);
    /* limits come from the model */
    assert_float_equal(lim.max_forward, model.gait.max_step_length, 1e-7f);
    assert_float_equal(lim.max_turn, model.gait.max_step_turn, 1e-7f);
    assert_true(lim.min_lateral > model.sole[0].width);
}

static void test_soles_overlap(void **state)
{
    (void)state;
    stride_floor_pose a = {0, 0, 0}, b = {0, model.sole[0].width * 0.9f, 0};
    assert_true(stride_soles_overlap(&model, &a, &b, 0.0f));
    b.y = model.sole[0].width * 1.1f;
    assert_false(stride_soles_overlap(&model, &a, &b, 0.0f));
    assert_true(stride_soles_overlap(&model, &a, &b, 0.2f * model.sole[0].width));
    /* rotated by 90 degrees a foot reaches further sideways */
    b.y = 0.5f * (model.sole[0].width + model.sole[0].length) - 0.002f;
    b.yaw = 1.5707963f;
    assert_true(stride_soles_overlap(&model, &a, &b, 0.0f));
    b.y += 0.004f;
    assert_false(stride_soles_overlap(&model, &a, &b, 0.0f));
}

static void test_status_names(void **state)
{
    (void)state;
    for (int s = STRIDE_FP_OK; s <= STRIDE_FP_CANCELLED; s++) {
        assert_string_not_equal(stride_fp_status_name((stride_fp_status)s), "unknown");
        assert_string_not_equal(stride_fp_status_str((stride_fp_status)s), "unknown footprint status");
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_queue_fifo_and_full),
        cmocka_unit_test(test_floor_compose_relative),
        cmocka_unit_test(test_step_checks),
        cmocka_unit_test(test_soles_overlap),
        cmocka_unit_test(test_status_names),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
