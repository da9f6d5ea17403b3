/* Path planner: walk-to on a straight line gives evenly split steps; a Catmull-Rom path
 * through collinear points gives exactly the same footprints; curved paths stay feasible and
 * end side by side on the last point; velocity mode; bad requests. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "stride_path.h"

static stride_model model;
static stride_step_limits lim;
static stride_path_params pp;

static int setup(void **state)
{
    (void)state;
    stride_model_result r = stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len);
    if (r.status != STRIDE_MODEL_OK) return -1;
    stride_step_limits_from_model(&model, &lim);
    pp.step_length = model.gait.step_length;
    pp.step_width = model.gait.step_width;
    pp.step_duration = model.gait.step_duration;
    return 0;
}

static void standing(stride_floor_pose feet[2])
{
    float w = model.gait.step_width;
    feet[0] = (stride_floor_pose){0.0f, 0.5f * w, 0.0f};
    feet[1] = (stride_floor_pose){0.0f, -0.5f * w, 0.0f};
}

#define MAX_STEPS 400

/* Run the planner to the end as the generator does: a footprint the geometric check refuses
 * is asked for again smaller, at most STRIDE_PATH_MAX_SHRINK times. */
static int drive(stride_path *pl, stride_floor_pose feet[2], int *last, stride_footprint *out, int max)
{
    int n = 0, shrink = 0;
    stride_footprint fp;
    while (n < max && stride_path_next(&model, pl, &lim, &pp, feet, *last, shrink, &fp)) {
        stride_floor_pose to = {fp.x, fp.y, fp.yaw};
        assert_true(fp.foot == STRIDE_LEFT || fp.foot == STRIDE_RIGHT);
        if (stride_footprint_check(&model, &lim, fp.foot, &feet[1 - fp.foot], &feet[(int)fp.foot], &to) != STRIDE_FP_OK) {
            shrink++;
            assert_true(shrink <= STRIDE_PATH_MAX_SHRINK);
            continue;
        }
        shrink = 0;
        stride_path_commit(pl);
        feet[(int)fp.foot] = to;
        *last = fp.foot;
        out[n++] = fp;
    }
    assert_true(n < max);
    return n;
}

static void assert_side_by_side(const stride_floor_pose feet[2], float w)
{
    stride_floor_pose rel = stride_floor_relative(&feet[1], &feet[0]);
    assert_float_equal(rel.x, 0.0f, 1e-4f);
    assert_float_equal(rel.y, w, 1e-4f);
    assert_float_equal(rel.yaw, 0.0f, 1e-4f);
}

static void test_walk_to_straight(void **state)
{
    (void)state;
    stride_path pl;
    stride_floor_pose feet[2], start = {0, 0, 0}, goal = {0.53f, 0.0f, 0.0f};
    standing(feet);
    int last = -1;
    assert_int_equal(stride_path_walk_to(&pl, &start, &goal, pp.step_length), STRIDE_FP_OK);
    static stride_footprint fps[MAX_STEPS];
    int n = drive(&pl, feet, &last, fps, MAX_STEPS);
    int k = (int)ceilf(0.53f / pp.step_length); /* steps along the line, evenly split */
    assert_int_equal(n, k + 1);                 /* plus the closing step */
    for (int i = 0; i < k; i++) {
        assert_int_equal(fps[i].foot, i % 2 == 0 ? STRIDE_LEFT : STRIDE_RIGHT);
        assert_float_equal(fps[i].x, 0.53f * (float)(i + 1) / (float)k, 2e-6f);
        assert_float_equal(fps[i].y, (i % 2 == 0 ? 0.5f : -0.5f) * pp.step_width, 1e-6f);
        assert_float_equal(fps[i].yaw, 0.0f, 1e-6f);
    }
    assert_float_equal(fps[k].x, 0.53f, 2e-6f);
    assert_side_by_side(feet, pp.step_width);
    assert_false(stride_path_active(&pl));
}

static void test_collinear_path_equals_straight_walk(void **state)
{
    (void)state;
    /* 8 control points, unevenly spaced, on a line at 30 degrees */
    const float t[8] = {0.0f, 0.04f, 0.11f, 0.2f, 0.26f, 0.34f, 0.43f, 0.5f};
    float pts[8][2];
    float c = cosf(0.5236f), s = sinf(0.5236f);
    for (int i = 0; i < 8; i++) {
        pts[i][0] = c * t[i];
        pts[i][1] = s * t[i];
    }
    stride_floor_pose start = {0, 0, 0.5236f};
    stride_floor_pose goal = {pts[7][0], pts[7][1], 0.5236f};
    stride_floor_pose fa[2], fb[2];
    stride_floor_pose off = {0.0f, 0.5f * pp.step_width, 0.0f}, offr = {0.0f, -0.5f * pp.step_width, 0.0f};
    fa[0] = fb[0] = stride_floor_compose(&start, &off);
    fa[1] = fb[1] = stride_floor_compose(&start, &offr);
    stride_path pa, pb;
    int la = -1, lb = -1;
    assert_int_equal(stride_path_walk_to(&pa, &start, &goal, pp.step_length), STRIDE_FP_OK);
    assert_int_equal(stride_path_spline(&pb, &start, (const float(*)[2])pts, 8), STRIDE_FP_OK);
    static stride_footprint A[MAX_STEPS], B[MAX_STEPS];
    int na = drive(&pa, fa, &la, A, MAX_STEPS), nb = drive(&pb, fb, &lb, B, MAX_STEPS);
    assert_int_equal(na, nb);
    for (int i = 0; i < na; i++) {
        assert_int_equal(A[i].foot, B[i].foot);
        assert_float_equal(A[i].x, B[i].x, 2e-6f);
        assert_float_equal(A[i].y, B[i].y, 2e-6f);
        assert_float_equal(A[i].yaw, B[i].yaw, 2e-6f);
    }
}

static void test_curved_path(void **state)
{
    (void)state;
    /* quarter circle of radius 0.4 m through 9 points, then the robot ends on its end */
    float pts[9][2];
    for (int i = 0; i < 9; i++) {
        float a = 1.5707963f * (float)i / 8.0f;
        pts[i][0] = 0.4f * sinf(a);
        pts[i][1] = 0.4f - 0.4f * cosf(a);
    }
    stride_path pl;
    stride_floor_pose feet[2], start = {0, 0, 0};
    standing(feet);
    assert_int_equal(stride_path_spline(&pl, &start, (const float(*)[2])pts, 9), STRIDE_FP_OK);
    /* the arc-length table is monotonic and spans the curve (about pi/2 * 0.4) */
    for (int i = 1; i < pl.n_table; i++) assert_true(pl.ts[i] > pl.ts[i - 1]);
    assert_float_equal(pl.s_total, 1.5707963f * 0.4f, 0.003f);
    stride_floor_pose e = stride_path_curve_at(&pl, pl.s_total);
    assert_float_equal(e.x, 0.4f, 1e-5f);
    assert_float_equal(e.y, 0.4f, 1e-5f);
    /* Catmull-Rom with a reflected end point: the end tangent is the last chord's direction */
    assert_float_equal(e.yaw, atan2f(pts[8][1] - pts[7][1], pts[8][0] - pts[7][0]), 1e-4f);
    int last = -1;
    static stride_footprint fps[MAX_STEPS];
    int n = drive(&pl, feet, &last, fps, MAX_STEPS);
    assert_true(n >= (int)(pl.s_total / pp.step_length));
    stride_floor_pose mid = stride_floor_mid(&feet[0], &feet[1]);
    assert_float_equal(mid.x, 0.4f, 1e-4f);
    assert_float_equal(mid.y, 0.4f, 1e-4f);
    assert_float_equal(mid.yaw, pl.goal.yaw, 1e-4f);
    assert_side_by_side(feet, pp.step_width);
    /* every foot lies beside the curve: no farther than the half width plus a little */
    for (int i = 0; i < n; i++) {
        float r = sqrtf(fps[i].x * fps[i].x + (fps[i].y - 0.4f) * (fps[i].y - 0.4f));
        assert_true(fabsf(r - 0.4f) < 0.5f * pp.step_width + 0.01f);
    }
}

static void test_walk_to_turn_and_sideways(void **state)
{
    (void)state;
    stride_path pl;
    stride_floor_pose feet[2], start = {0, 0, 0};
    static stride_footprint fps[MAX_STEPS];
    const stride_floor_pose goals[3] = {{0.0f, 0.0f, 2.5f}, {0.0f, -0.15f, 0.0f}, {-0.6f, 0.3f, -1.0f}};
    for (int gi = 0; gi < 3; gi++) {
        standing(feet);
        int last = -1;
        assert_int_equal(stride_path_walk_to(&pl, &start, &goals[gi], pp.step_length), STRIDE_FP_OK);
        drive(&pl, feet, &last, fps, MAX_STEPS);
        stride_floor_pose mid = stride_floor_mid(&feet[0], &feet[1]);
        assert_float_equal(mid.x, goals[gi].x, 1e-4f);
        assert_float_equal(mid.y, goals[gi].y, 1e-4f);
        assert_float_equal(stride_wrap_angle(mid.yaw - goals[gi].yaw), 0.0f, 1e-4f);
        assert_side_by_side(feet, pp.step_width);
    }
}

static void test_velocity_and_stop(void **state)
{
    (void)state;
    stride_path pl;
    stride_floor_pose feet[2];
    standing(feet);
    float vx = 0.06f;
    assert_int_equal(stride_path_velocity(&pl, vx, 0.0f, 0.0f), STRIDE_FP_OK);
    int last = -1;
    for (int i = 0; i < 6; i++) {
        stride_footprint fp;
        assert_true(stride_path_next(&model, &pl, &lim, &pp, feet, last, 0, &fp));
        stride_floor_pose to = {fp.x, fp.y, fp.yaw};
        stride_floor_pose rel = stride_floor_relative(&feet[1 - fp.foot], &to);
        assert_float_equal(rel.x, vx * pp.step_duration, 1e-6f); /* step length = speed x duration */
        stride_path_commit(&pl);
        feet[(int)fp.foot] = to;
        last = fp.foot;
    }
    assert_true(stride_path_active(&pl));
    stride_path_stop(&pl);
    static stride_footprint fps[8];
    int n = drive(&pl, feet, &last, fps, 8);
    assert_int_equal(n, 1); /* one closing step */
    assert_side_by_side(feet, pp.step_width);
    /* an absurd speed is clamped to what a step can do */
    standing(feet);
    stride_path_velocity(&pl, 5.0f, 0.0f, 3.0f);
    stride_footprint fp;
    assert_true(stride_path_next(&model, &pl, &lim, &pp, feet, -1, 0, &fp));
    stride_floor_pose to = {fp.x, fp.y, fp.yaw};
    stride_floor_pose rel = stride_floor_relative(&feet[1 - fp.foot], &to);
    assert_true(rel.x <= lim.max_forward + 1e-6f);
    assert_true(fabsf(rel.yaw) <= lim.max_turn + 1e-6f);
}

static void test_bad_requests(void **state)
{
    (void)state;
    stride_path pl;
    stride_floor_pose start = {0, 0, 0}, bad = {NAN, 0, 0};
    float pts[3][2] = {{0, 0}, {0.1f, 0}, {0.1f, 0}};
    assert_int_equal(stride_path_walk_to(&pl, &start, &bad, 0.05f), STRIDE_FP_BAD_NUMBER);
    assert_int_equal(stride_path_spline(&pl, &start, (const float(*)[2])pts, 1), STRIDE_FP_BAD_NUMBER);
    assert_int_equal(stride_path_spline(&pl, &start, (const float(*)[2])pts, 3), STRIDE_FP_BAD_NUMBER); /* repeated point */
    pts[1][0] = INFINITY;
    assert_int_equal(stride_path_spline(&pl, &start, (const float(*)[2])pts, 2), STRIDE_FP_BAD_NUMBER);
    assert_int_equal(stride_path_spline(&pl, &start, (const float(*)[2])pts, STRIDE_PATH_MAX_POINTS + 1), STRIDE_FP_BAD_NUMBER);
    assert_int_equal(stride_path_velocity(&pl, NAN, 0, 0), STRIDE_FP_BAD_NUMBER);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_walk_to_straight),
        cmocka_unit_test(test_collinear_path_equals_straight_walk),
        cmocka_unit_test(test_curved_path),
        cmocka_unit_test(test_walk_to_turn_and_sideways),
        cmocka_unit_test(test_velocity_and_stop),
        cmocka_unit_test(test_bad_requests),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
