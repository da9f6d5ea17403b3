/* Gait generator on the default (reference) model: footprints reached exactly whatever the
 * micro parameters do, joint targets inside the limits and continuous, the stance sole
 * planted, rejection reasons (geometry and IK), stand-up / sit-down, stop, mixed sequences
 * without stopping, torso to the waist, the parameter table, placement feedback against a
 * synthetic plant whose swing leg lands off. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "stride_gait.h"

static stride_model model;
static stride_gait gait;   /* large: static, not on the stack */

static int setup(void **state)
{
    (void)state;
    stride_model_result r = stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len);
    return r.status == STRIDE_MODEL_OK ? 0 : -1;
}

typedef struct {
    int steps, rejected, cancelled, ik_hold, standing_ticks_while_busy;
    float max_pos_err, max_yaw_err, max_speed_ratio, max_dd;
    int prim_seen[STRIDE_PRIM_COUNT];
    uint32_t max_ik_per_tick;  /* leg IK solves in one tick during a step, checks ahead included */
} run_stats;

static float q_prev[STRIDE_MAX_JOINTS], q_prev2[STRIDE_MAX_JOINTS];

static void drain(stride_gait *g, run_stats *rs)
{
    stride_gait_event e;
    while (stride_gait_pop_event(g, &e)) {
        switch (e.kind) {
        case STRIDE_EV_STEP_DONE: {
            rs->steps++;
            float dx = e.achieved.x - e.requested.x, dy = e.achieved.y - e.requested.y;
            float pe = sqrtf(dx * dx + dy * dy), ye = fabsf(stride_wrap_angle(e.achieved.yaw - e.requested.yaw));
            if (pe > rs->max_pos_err) rs->max_pos_err = pe;
            if (ye > rs->max_yaw_err) rs->max_yaw_err = ye;
            if (e.primitive < STRIDE_PRIM_COUNT) rs->prim_seen[e.primitive]++;
            break;
        }
        case STRIDE_EV_REJECTED: rs->rejected++; break;
        case STRIDE_EV_CANCELLED: rs->cancelled++; break;
        case STRIDE_EV_IK_HOLD: rs->ik_hold++; break;
        default: break;
        }
    }
}

/* One tick with the per-tick invariants checked. */
static void tick_checked(stride_gait *g, const stride_gait_params *p, stride_gait_out *o, run_stats *rs, int first)
{
    const uint32_t ik0 = g->ik_solves;
    const int stepping = g->in_step;
    stride_gait_tick(&model, g, p, o);
    if (stepping && g->ik_solves - ik0 > rs->max_ik_per_tick) rs->max_ik_per_tick = g->ik_solves - ik0;
    float dt = 1.0f / model.gait.control_rate_hz;
    for (int j = 0; j < model.n_joints; j++) {
        const stride_joint *jt = &model.joints[j];
        assert_true(isfinite(o->q[j]));
        assert_true(o->q[j] >= jt->lower - 1e-6f && o->q[j] <= jt->upper + 1e-6f);
        if (!first) {
            float r = fabsf(o->q[j] - q_prev[j]) / (dt * jt->vel_limit);
            if (r > rs->max_speed_ratio) rs->max_speed_ratio = r;
            float dd = fabsf(o->q[j] - 2.0f * q_prev[j] + q_prev2[j]) / (dt * dt);
            if (dd > rs->max_dd) rs->max_dd = dd;
        }
    }
    memcpy(q_prev2, first ? o->q : q_prev, sizeof q_prev);
    memcpy(q_prev, o->q, sizeof q_prev);
    /* a supporting sole is on the floor, flat */
    stride_pose sole[2];
    stride_gait_soles(&model, o, sole);
    for (int s = 0; s < 2; s++) {
        if (o->support & (1 << s)) {
            assert_float_equal(sole[s].p.z, 0.0f, 1e-4f);
            assert_float_equal(sole[s].R.m[8], 1.0f, 1e-4f);
        } else {
            assert_true(sole[s].p.z > -1e-4f); /* a swing sole never goes under the floor */
        }
    }
    assert_true(o->support >= 1 && o->support <= 3);
    /* in single support the planned ZMP lies on the stance sole */
    if (o->support == STRIDE_SUPPORT_LEFT || o->support == STRIDE_SUPPORT_RIGHT) {
        int st = o->support == STRIDE_SUPPORT_LEFT ? STRIDE_LEFT : STRIDE_RIGHT;
        stride_vec3 d = stride_v3_sub(o->zmp, sole[st].p);
        stride_vec3 local = stride_m3_apply_t(&sole[st].R, d);
        assert_true(fabsf(local.x) <= 0.5f * model.sole[st].length + 1e-5f);
        assert_true(fabsf(local.y) <= 0.5f * model.sole[st].width + 1e-5f);
    }
    /* arms (and every joint that is neither leg nor waist) hold the rest pose */
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < STRIDE_MAX_ARM_JOINTS; k++) {
            int j = model.arm[s][k];
            if (j >= 0) assert_float_equal(o->q[j], model.joints[j].q_rest, 1e-6f);
        }
    assert_true(o->phase >= 0.0f && o->phase <= 1.0f);
}

static int run_until_idle(stride_gait *g, const stride_gait_params *p, run_stats *rs, int max_ticks)
{
    stride_gait_out o;
    int t = 0, first = 1;
    while (t < max_ticks) {
        tick_checked(g, p, &o, rs, first);
        first = 0;
        drain(g, rs);
        t++;
        if (stride_gait_idle(g)) break;
    }
    assert_true(t < max_ticks);
    return t;
}

static void assert_side_by_side(const stride_gait *g, float w)
{
    stride_floor_pose rel = stride_floor_relative(&g->feet[1], &g->feet[0]);
    assert_float_equal(rel.x, 0.0f, 1e-3f);
    assert_float_equal(rel.y, w, 1e-3f);
    assert_float_equal(rel.yaw, 0.0f, 1e-3f);
}

static const float DEG05 = 0.5f * 3.14159265f / 180.0f;

/* The default parameters in p, the robot standing at the origin, a walk to goal queued. */
static void walk_from_origin(stride_gait_params *p, const stride_floor_pose *goal)
{
    stride_gait_params_default(&model, p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, p, &o);
    assert_int_equal(stride_gait_walk_to(&model, &gait, p, goal, 100), STRIDE_FP_OK);
}

static void test_walk_to_exact(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_floor_pose goal = {0.6f, 0.2f, 0.5f};
    walk_from_origin(&p, &goal);
    run_stats rs = {0};
    run_until_idle(&gait, &p, &rs, 100000);
    assert_true(rs.steps > 10);
    assert_int_equal(rs.rejected + rs.ik_hold, 0);
    assert_true(rs.max_pos_err < 1e-3f);
    assert_true(rs.max_yaw_err < DEG05);
    assert_true(rs.max_speed_ratio <= 1.0f); /* steps were slowed to the servos' speed */
    /* every step was checked ahead, a few samples per tick: no tick did a whole check */
    assert_int_equal(gait.sync_checks, 0);
    /* and no check was thrown away: during a step the next step's check waits while the
     * planner checks the footprint after it, and samples from the tick after it starts, so a
     * tick holds its own two legs and one check's samples (14 when the planner and a check
     * to be thrown away both sampled, 10 with the planner's last samples and a check's first
     * in one tick; standing, the first step's check samples at once, as the step waits) */
    assert_true(rs.max_ik_per_tick <= 2u + 2u * STRIDE_GAIT_SAMPLES_PER_TICK);
    stride_floor_pose mid = stride_floor_mid(&gait.feet[0], &gait.feet[1]);
    assert_float_equal(mid.x, goal.x, 1e-3f);
    assert_float_equal(mid.y, goal.y, 1e-3f);
    assert_float_equal(stride_wrap_angle(mid.yaw - goal.yaw), 0.0f, DEG05);
    assert_side_by_side(&gait, p.v[STRIDE_GP_STEP_WIDTH]);
}

/* hold_start keeps a queued walk from beginning while the caller sets it (the controller
 * does while balance settles on a new load); once cleared the walk begins as it would have. */
static void test_hold_start(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_floor_pose goal = {0.2f, 0.0f, 0.0f};
    walk_from_origin(&p, &goal);
    stride_gait_out out;
    gait.hold_start = 1;
    for (int k = 0; k < 400; k++) {
        stride_gait_tick(&model, &gait, &p, &out);
        assert_int_equal(out.mode, STRIDE_GAIT_STANDING);
        assert_int_equal(gait.in_step, 0);
    }
    gait.hold_start = 0;
    int began = -1;
    for (int k = 0; k < 400 && began < 0; k++) {
        stride_gait_tick(&model, &gait, &p, &out);
        if (out.mode == STRIDE_GAIT_WALKING) began = k;
    }
    assert_true(began >= 0 && began < 2); /* planned and checked ahead while held */
    run_stats rs = {0};
    run_until_idle(&gait, &p, &rs, 100000);
    stride_floor_pose mid = stride_floor_mid(&gait.feet[0], &gait.feet[1]);
    assert_float_equal(mid.x, goal.x, 1e-3f);
}

/* Explicit footprints, run once with the micro parameters still and once with them
 * moving: the same footprints are reached, the pelvis path differs. */
static void test_micro_parameters_do_not_move_footprints(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    float w = p.v[STRIDE_GP_STEP_WIDTH], L = p.v[STRIDE_GP_STEP_LENGTH];
    stride_floor_pose ach[2][8];
    float base_diff = 0.0f;
    stride_vec3 base0[4000];
    for (int pass = 0; pass < 2; pass++) {
        stride_floor_pose o = {0, 0, 0};
        stride_gait_init_standing(&model, &gait, &p, &o);
        for (int k = 0; k < 8; k++) {
            stride_footprint fp = {(uint32_t)k, STRIDE_FOOT_AUTO, L * (float)(k + 1), (k % 2 == 0 ? 0.5f : -0.5f) * w, 0, 0, 0};
            if (k == 7) fp.x = L * 7.0f;
            assert_int_equal(stride_gait_push(&model, &gait, &p, &fp), STRIDE_FP_OK);
        }
        int n = 0, t = 0;
        stride_gait_out out;
        while (!stride_gait_idle(&gait) && t < 4000) {
            stride_gait_params pt = p;
            if (pass == 1) { /* smooth, starting from zero, within the ranges */
                float s = sinf(2.0f * 3.14159265f * 0.7f * (float)t / model.gait.control_rate_hz);
                float lo, hi;
                for (int i = 0; i < STRIDE_GP_N_MICRO; i++) {
                    stride_gait_param_range(&model, i, &lo, &hi);
                    pt.v[i] = 0.3f * hi * s * (i % 2 ? 1.0f : -1.0f);
                }
            }
            stride_gait_tick(&model, &gait, &pt, &out);
            if (pass == 0) base0[t] = out.base.p;
            else base_diff = fmaxf(base_diff, stride_v3_norm(stride_v3_sub(out.base.p, base0[t])));
            for (int j = 0; j < model.n_joints; j++)
                assert_true(out.q[j] >= model.joints[j].lower - 1e-6f && out.q[j] <= model.joints[j].upper + 1e-6f);
            stride_gait_event e;
            while (stride_gait_pop_event(&gait, &e)) {
                assert_int_not_equal(e.kind, STRIDE_EV_IK_HOLD);
                if (e.kind == STRIDE_EV_STEP_DONE) {
                    assert_int_equal(e.seq, (uint32_t)n);
                    ach[pass][n++] = e.achieved;
                }
            }
            t++;
        }
        assert_int_equal(n, 8);
    }
    assert_true(base_diff > 0.005f); /* the micro parameters did act */
    for (int k = 0; k < 8; k++) {
        assert_float_equal(ach[1][k].x, ach[0][k].x, 1e-3f);
        assert_float_equal(ach[1][k].y, ach[0][k].y, 1e-3f);
        assert_float_equal(ach[1][k].yaw, ach[0][k].yaw, DEG05);
        assert_float_equal(ach[0][k].x, L * (float)(k == 7 ? 7 : k + 1), 1e-3f);
    }
}

static void test_rejections(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    float w = p.v[STRIDE_GP_STEP_WIDTH];
    stride_footprint far = {1, STRIDE_FOOT_LEFT, 0.5f, 0.5f * w, 0, 0, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &p, &far), STRIDE_FP_TOO_FAR);
    stride_footprint cross = {2, STRIDE_FOOT_LEFT, 0.03f, -0.06f, 0, 0, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &p, &cross), STRIDE_FP_CROSSING);
    stride_footprint nan = {3, STRIDE_FOOT_LEFT, NAN, 0, 0, 0, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &p, &nan), STRIDE_FP_BAD_NUMBER);
    stride_footprint badfoot = {3, 7, 0.0f, 0.5f * w, 0, 0, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &p, &badfoot), STRIDE_FP_BAD_NUMBER);
    stride_footprint baddur = {3, STRIDE_FOOT_LEFT, 0.02f, 0.5f * w, 0, 0.01f, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &p, &baddur), STRIDE_FP_BAD_NUMBER);
    /* geometrically fine, but the leg cannot reach the longest step with the pelvis held high */
    stride_gait_params hi = p;
    float lo_h, hi_h;
    stride_gait_param_range(&model, STRIDE_GP_PELVIS_HEIGHT, &lo_h, &hi_h);
    hi.v[STRIDE_GP_PELVIS_HEIGHT] = hi_h * 0.997f;
    stride_footprint longstep = {4, STRIDE_FOOT_LEFT, model.gait.max_step_length, 0.5f * w, 0, 0, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &hi, &longstep), STRIDE_FP_UNREACHABLE);
    /* deep crouch: the knee would have to bend past its limit */
    stride_gait_params low = p;
    low.v[STRIDE_GP_PELVIS_HEIGHT] = lo_h * 1.05f;
    stride_footprint small = {5, STRIDE_FOOT_LEFT, 0.02f, 0.5f * w, 0, 0, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &low, &small), STRIDE_FP_LIMITS);
    assert_int_equal(gait.queue.count, 0); /* nothing refused was queued */
    /* the queue refuses when full and keeps what it has */
    int accepted = 0;
    for (int k = 0; k < STRIDE_FP_QUEUE_DEPTH + 4; k++) {
        stride_footprint fp = {(uint32_t)(10 + k), STRIDE_FOOT_AUTO, 0.0f, (k % 2 == 0 ? 0.5f : -0.5f) * w, 0, 0, 0};
        stride_fp_status st = stride_gait_push(&model, &gait, &p, &fp);
        if (k < STRIDE_FP_QUEUE_DEPTH) assert_int_equal(st, STRIDE_FP_OK), accepted++;
        else assert_int_equal(st, STRIDE_FP_QUEUE_FULL);
    }
    assert_int_equal(gait.queue.count, accepted);
    run_stats rs = {0};
    run_until_idle(&gait, &p, &rs, 100000);
    assert_int_equal(rs.steps, accepted);
}

static void test_stand_up_and_sit_down(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0.1f, -0.2f, 0.3f};
    stride_gait_init(&model, &gait, &p, &o);
    stride_gait_out out;
    run_stats rs = {0};
    tick_checked(&gait, &p, &out, &rs, 1);
    for (int j = 0; j < model.n_joints; j++) assert_float_equal(out.q[j], model.joints[j].q_rest, 1e-6f);
    assert_int_equal(out.mode, STRIDE_GAIT_REST);
    assert_true(stride_gait_stand_up(&model, &gait, &p));
    int t = 0;
    while (gait.mode != STRIDE_GAIT_STANDING && t < 20000) {
        tick_checked(&gait, &p, &out, &rs, 0);
        t++;
    }
    assert_int_equal(gait.mode, STRIDE_GAIT_STANDING);
    assert_true(rs.max_speed_ratio < 0.5f); /* a gentle transition */
    assert_true(out.base.p.z > 0.9f * p.v[STRIDE_GP_PELVIS_HEIGHT]);
    /* walk a little, then sit back down to exactly the rest pose */
    stride_floor_pose goal = {0.2f, -0.2f, 0.3f};
    assert_int_equal(stride_gait_walk_to(&model, &gait, &p, &goal, 0), STRIDE_FP_OK);
    run_until_idle(&gait, &p, &rs, 100000);
    assert_true(stride_gait_sit_down(&model, &gait));
    t = 0;
    while (gait.mode != STRIDE_GAIT_REST && t < 20000) {
        tick_checked(&gait, &p, &out, &rs, 0);
        t++;
    }
    for (int j = 0; j < model.n_joints; j++) assert_float_equal(out.q[j], model.joints[j].q_rest, 1e-5f);
    assert_true(rs.max_speed_ratio <= 1.0f);
    drain(&gait, &rs);
}

static void test_stop_ends_side_by_side(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    assert_int_equal(stride_gait_walk_velocity(&model, &gait, &p, 0.08f, 0.01f, 0.3f, 0), STRIDE_FP_OK);
    stride_gait_out out;
    run_stats rs = {0};
    for (int t = 0; t < 730; t++) { /* mid-step */
        tick_checked(&gait, &p, &out, &rs, t == 0);
        drain(&gait, &rs);
    }
    assert_int_equal(gait.mode, STRIDE_GAIT_WALKING);
    assert_true(gait.in_step);
    stride_gait_stop(&gait);
    run_until_idle(&gait, &p, &rs, 100000);
    assert_true(rs.cancelled >= 1);
    assert_side_by_side(&gait, p.v[STRIDE_GP_STEP_WIDTH]);
    assert_int_equal(gait.mode, STRIDE_GAIT_STANDING);
}

/* stopping while moving with the feet already side by side: the pelvis settles over both
 * feet (no foot moves), continuously, then stands */
static void test_stop_with_feet_together_settles(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    float w = p.v[STRIDE_GP_STEP_WIDTH], L = p.v[STRIDE_GP_STEP_LENGTH];
    stride_footprint f[3] = {{0, STRIDE_FOOT_LEFT, L, 0.5f * w, 0, 0, 0},
                             {1, STRIDE_FOOT_RIGHT, L, -0.5f * w, 0, 0, 0},
                             {2, STRIDE_FOOT_LEFT, 2.0f * L, 0.5f * w, 0, 0, 0}};
    for (int k = 0; k < 3; k++) assert_int_equal(stride_gait_push(&model, &gait, &p, &f[k]), STRIDE_FP_OK);
    stride_gait_out out;
    run_stats rs = {0};
    int t = 0, settle_ticks = 0;
    while (rs.steps < 1 || !gait.in_step) { /* into the second step */
        tick_checked(&gait, &p, &out, &rs, t == 0);
        drain(&gait, &rs);
        t++;
    }
    stride_gait_stop(&gait);
    while (!stride_gait_idle(&gait) && t < 20000) {
        tick_checked(&gait, &p, &out, &rs, 0);
        drain(&gait, &rs);
        if (out.primitive == STRIDE_PRIM_SETTLE) {
            settle_ticks++;
            assert_int_equal(out.support, STRIDE_SUPPORT_BOTH);
        }
        t++;
    }
    assert_int_equal(rs.steps, 2);
    assert_int_equal(rs.cancelled, 1);
    assert_int_equal(rs.ik_hold, 0);
    assert_true(settle_ticks > 0);
    assert_true(rs.max_speed_ratio <= 1.0f);
    assert_side_by_side(&gait, w);
    assert_float_equal(out.base.p.x, L, 1e-4f); /* at rest over the middle of the feet */
}

/* A footprint accepted with one set of parameters but infeasible with the ones in force when
 * it is due is refused then (REJECTED with the reason), and the walk settles safely. */
static void test_rejected_when_due(void **state)
{
    (void)state;
    stride_gait_params p, high;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    float w = p.v[STRIDE_GP_STEP_WIDTH], Lmax = model.gait.max_step_length;
    stride_footprint a = {0, STRIDE_FOOT_LEFT, 0.01f, 0.5f * w, 0, 0, 0};
    stride_footprint b = {1, STRIDE_FOOT_RIGHT, 0.01f + Lmax, -0.5f * w, 0, 0, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &p, &a), STRIDE_FP_OK);
    assert_int_equal(stride_gait_push(&model, &gait, &p, &b), STRIDE_FP_OK);
    high = p;
    float lo, hi;
    stride_gait_param_range(&model, STRIDE_GP_PELVIS_HEIGHT, &lo, &hi);
    high.v[STRIDE_GP_PELVIS_HEIGHT] = hi * 0.997f; /* the long step is out of reach this high */
    stride_gait_event e;
    stride_gait_out out;
    int t = 0, done = 0, rejected = 0, settle = 0;
    run_stats rs = {0};
    while (t < 20000 && !(t > 10 && stride_gait_idle(&gait))) {
        tick_checked(&gait, &high, &out, &rs, t == 0);
        if (out.primitive == STRIDE_PRIM_SETTLE) settle++;
        while (stride_gait_pop_event(&gait, &e)) {
            assert_int_not_equal(e.kind, STRIDE_EV_IK_HOLD);
            if (e.kind == STRIDE_EV_STEP_DONE) { assert_int_equal(e.seq, 0); done++; }
            if (e.kind == STRIDE_EV_REJECTED) {
                assert_int_equal(e.seq, 1);
                assert_int_equal(e.status, STRIDE_FP_UNREACHABLE);
                rejected++;
            }
        }
        t++;
    }
    assert_int_equal(done, 1);
    assert_int_equal(rejected, 1);
    assert_true(rs.max_speed_ratio <= 1.0f);
    assert_true(settle > 0); /* it was moving into the refused step */
    /* the chain was re-planned from the real feet: a new footprint is checked against them */
    stride_footprint c = {2, STRIDE_FOOT_AUTO, 0.01f, -0.5f * w, 0, 0, 0};
    assert_int_equal(stride_gait_push(&model, &gait, &p, &c), STRIDE_FP_OK);
    assert_int_equal(gait.queue.item[gait.queue.head].foot, STRIDE_RIGHT);
}

/* forward, lateral, turn, backward in one queue: no standing still in between */
static void test_mixed_sequence_without_stopping(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    float w = p.v[STRIDE_GP_STEP_WIDTH], L = p.v[STRIDE_GP_STEP_LENGTH];
    stride_floor_pose mids[] = {{L, 0, 0}, {L, 0.4f * w, 0}, {L, 0.4f * w, 0.15f}, {0.3f * L, 0.4f * w, 0.15f}};
    uint32_t seq = 0;
    for (int k = 0; k < 4; k++)
        for (int f = 0; f < 2; f++) {
            stride_floor_pose off = {0, (f == 0 ? 0.5f : -0.5f) * w, 0};
            stride_floor_pose t = stride_floor_compose(&mids[k], &off);
            stride_footprint fp = {seq++, (int8_t)f, t.x, t.y, t.yaw, 0, 0};
            if (k == 1) fp.foot = (int8_t)f; /* sideways left: the left foot leads */
            assert_int_equal(stride_gait_push(&model, &gait, &p, &fp), STRIDE_FP_OK);
        }
    run_stats rs = {0};
    stride_gait_out out;
    int t = 0, busy = 1, standing_mid = 0;
    while (busy && t < 100000) {
        tick_checked(&gait, &p, &out, &rs, t == 0);
        drain(&gait, &rs);
        if (rs.steps > 0 && rs.steps < 8 && out.mode == STRIDE_GAIT_STANDING) standing_mid++;
        busy = !stride_gait_idle(&gait);
        t++;
    }
    assert_int_equal(rs.steps, 8);
    assert_int_equal(standing_mid, 0);
    assert_true(rs.max_pos_err < 1e-3f);
    assert_true(rs.prim_seen[STRIDE_PRIM_CURVED_FIRST] + rs.prim_seen[STRIDE_PRIM_FORWARD] >= 1);
    assert_true(rs.prim_seen[STRIDE_PRIM_LATERAL_LEFT] >= 1);
    assert_true(rs.prim_seen[STRIDE_PRIM_TURN] >= 1);
    assert_true(rs.prim_seen[STRIDE_PRIM_BACKWARD] >= 1);
}

static void test_torso_to_waist_and_crouch(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    stride_gait_out out;
    p.v[STRIDE_GP_TORSO_PITCH] = 0.2f;
    p.v[STRIDE_GP_TORSO_YAW] = -0.1f;
    stride_gait_tick(&model, &gait, &p, &out);
    assert_true(model.waist[STRIDE_WAIST_PITCH] >= 0);
    assert_float_equal(out.q[model.waist[STRIDE_WAIST_PITCH]], 0.2f, 1e-6f);
    assert_float_equal(out.q[model.waist[STRIDE_WAIST_YAW]], -0.1f, 1e-6f);
    assert_float_equal(out.base.R.m[8], 1.0f, 1e-6f); /* the pelvis stays level: the waist took it */
    /* crouched walk: pelvis lowered and back, torso bent 30 degrees */
    stride_gait_params c;
    stride_gait_params_default(&model, &c);
    float H = -model.leg_geom[0].sole0.p.z;
    c.v[STRIDE_GP_PELVIS_HEIGHT] = 0.8f * H;
    c.v[STRIDE_GP_STYLE_PELVIS_X] = -0.1f * H;
    c.v[STRIDE_GP_STYLE_TORSO_PITCH] = 0.5236f;
    stride_gait_init_standing(&model, &gait, &p, &o);
    stride_floor_pose goal = {0.3f, 0, 0};
    assert_int_equal(stride_gait_walk_to(&model, &gait, &c, &goal, 0), STRIDE_FP_OK);
    run_stats rs = {0};
    run_until_idle(&gait, &c, &rs, 100000);
    assert_true(rs.steps >= 6);
    assert_int_equal(rs.rejected + rs.ik_hold, 0);
    stride_gait_tick(&model, &gait, &c, &out);
    assert_float_equal(out.q[model.waist[STRIDE_WAIST_PITCH]], 0.5236f, 1e-5f);
    assert_float_equal(out.base.p.z, 0.8f * H, 1e-5f);
}

/* rhythmic torso flexion twice per stride, twist once per stride, on the waist joints */
static void test_rhythmic_torso(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    p.v[STRIDE_GP_TORSO_FLEX] = 0.1f;
    p.v[STRIDE_GP_TORSO_TWIST] = 0.08f;
    stride_floor_pose o = {0, 0, 0}, goal = {0.8f, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    assert_int_equal(stride_gait_walk_to(&model, &gait, &p, &goal, 0), STRIDE_FP_OK);
    int jp = model.waist[STRIDE_WAIST_PITCH], jy = model.waist[STRIDE_WAIST_YAW];
    float pmax = 0.0f, ymin = 0.0f, ymax = 0.0f;
    int t = 0, flex_peaks = 0, steps_rhythmic = 0;
    stride_gait_out out;
    run_stats rs = {0};
    while (!stride_gait_idle(&gait) && t < 100000) {
        tick_checked(&gait, &p, &out, &rs, t == 0);
        drain(&gait, &rs);
        float pitch = out.q[jp];
        if (out.primitive == STRIDE_PRIM_CURVED_LATER) {
            if (pitch > pmax) pmax = pitch;
            if (out.q[jy] < ymin) ymin = out.q[jy];
            if (out.q[jy] > ymax) ymax = out.q[jy];
            if (fabsf(out.phase - 0.5f) < 0.5f / (float)gait.step.n_ticks + 1e-6f) {
                flex_peaks++; /* mid-step: flexion at its peak, twist at its extreme */
                assert_float_equal(pitch, 0.1f, 2e-3f);
                assert_float_equal(fabsf(out.q[jy]), 0.08f, 2e-3f);
            }
            if (out.phase >= 1.0f) steps_rhythmic++;
        }
        t++;
    }
    assert_true(steps_rhythmic >= 6);
    assert_true(flex_peaks >= 6);
    assert_float_equal(pmax, 0.1f, 2e-3f);
    assert_float_equal(ymax, 0.08f, 2e-3f);  /* once each way per stride */
    assert_float_equal(ymin, -0.08f, 2e-3f);
    assert_float_equal(out.q[jp], 0.0f, 1e-6f); /* standing again: no rhythm */
}

static void test_param_table(void **state)
{
    (void)state;
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    for (int i = 0; i < STRIDE_GP_COUNT; i++) {
        float lo, hi;
        stride_gait_param_range(&model, i, &lo, &hi);
        assert_true(lo < hi);
        assert_true(p.v[i] >= lo && p.v[i] <= hi);
        assert_non_null(stride_gait_param_table[i].name);
        assert_int_equal(stride_gait_param_find(stride_gait_param_table[i].name), i);
        assert_int_equal(stride_gait_param_set(&model, &p, i, hi + 1.0f), -3);
        assert_int_equal(stride_gait_param_set(&model, &p, i, NAN), -2);
        assert_int_equal(stride_gait_param_set(&model, &p, i, 0.5f * (lo + hi)), 0);
    }
    int micro = 0, meta = 0;
    for (int i = 0; i < STRIDE_GP_COUNT; i++) {
        micro += stride_gait_param_table[i].kind == STRIDE_GP_KIND_MICRO;
        meta += stride_gait_param_table[i].kind == STRIDE_GP_KIND_META;
    }
    assert_int_equal(micro, 9); /* the paper's 12: 9 micro + 3 meta */
    assert_int_equal(meta, 3);
    assert_int_equal(stride_gait_param_set(&model, &p, STRIDE_GP_COUNT, 0.0f), -1);
    assert_int_equal(stride_gait_param_find("no_such"), -1);
}

/* Placement feedback against a synthetic plant whose swing leg lands with its hip pitch off by
 * `bias` (the foot lands short): measured = the targets, plus the bias on the leg that swung.
 * Returns the largest error, over the walk's landings, between the requested footprint and the
 * landing as kinematic odometry (each landing measured from the foot that stood) sees it. */
static float walk_with_plant(float gain, float bias, int *steps, int *rejected)
{
    stride_gait_params p;
    stride_floor_pose goal = {0.5f, 0.0f, 0.0f};
    walk_from_origin(&p, &goal);
    run_stats rs = {0};
    stride_gait_out out;
    float meas[STRIDE_MAX_JOINTS];
    float worst = 0.0f;
    int t = 0, swing = -1;
    /* the kinematic odometry, kept here: each landing from the foot that stood */
    stride_floor_pose odo[2] = {gait.feet[0], gait.feet[1]};
    while (t < 100000) {
        memcpy(meas, gait.q, sizeof meas);
        if (swing >= 0) meas[model.leg[swing][STRIDE_HIP_PITCH]] += bias;
        stride_gait_measured(&gait, meas, model.n_joints, 1, gain);
        stride_gait_tick(&model, &gait, &p, &out);
        stride_gait_event e;
        while (stride_gait_pop_event(&gait, &e)) {
            if (e.kind == STRIDE_EV_REJECTED) rs.rejected++;
            if (e.kind != STRIDE_EV_STEP_DONE) continue;
            rs.steps++;
            /* FootprintDone's pose stays the requested one */
            assert_float_equal(e.achieved.x, e.requested.x, 1e-3f);
            assert_float_equal(e.achieved.y, e.requested.y, 1e-3f);
            /* the landing by odometry: stance where the generator has it, swing from the FK of the measured legs */
            int sw = e.foot;
            float qs[STRIDE_LEG_DOF], qt[STRIDE_LEG_DOF];
            for (int k = 0; k < STRIDE_LEG_DOF; k++) {
                qs[k] = meas[model.leg[sw][k]];
                qt[k] = meas[model.leg[1 - sw][k]];
            }
            stride_pose ps = stride_leg_fk(&model, sw, qs), pt = stride_leg_fk(&model, 1 - sw, qt);
            stride_pose ipt = stride_pose_inv(&pt), rel3 = stride_pose_mul(&ipt, &ps);
            stride_floor_pose rel = stride_floor_of_pose(&rel3);
            odo[sw] = stride_floor_compose(&odo[1 - sw], &rel);
            stride_floor_pose est = odo[sw];
            float d = hypotf(est.x - e.requested.x, est.y - e.requested.y);
            if (d > worst) worst = d;
        }
        swing = out.swing;
        t++;
        if (stride_gait_idle(&gait)) break;
    }
    assert_true(t < 100000);
    *steps = rs.steps;
    *rejected = rs.rejected;
    return worst;
}

static void test_placement_feedback(void **state)
{
    (void)state;
    int n0, n1, r0, r1;
    /* no bias: nothing to correct, the walk is the same as open loop */
    float e_ideal = walk_with_plant(1.0f, 0.0f, &n0, &r0);
    assert_true(e_ideal < 1e-3f);
    float e_open = walk_with_plant(0.0f, 0.01f, &n0, &r0);
    float e_fb = walk_with_plant(1.0f, 0.01f, &n1, &r1);
    assert_int_equal(r0 + r1, 0);
    assert_true(n0 > 8);
    assert_int_equal(n1, n0); /* the planner plans the same walk against the corrected feet */
    /* open loop each landing's few mm add up; with the feedback they do not */
    assert_true(e_open > 0.01f);
    assert_true(e_fb < 0.3f * e_open);
}

/* A measurement is taken whole or not at all: any angle not finite (NaN, either infinity, at
 * any joint) leaves it invalid; a finite one is copied as it is. */
static void test_measured_angles_all_finite_or_refused(void **state)
{
    (void)state;
    const int n = model.n_joints;
    float meas[STRIDE_MAX_JOINTS] = {0};
    for (int j = 0; j < n; j++) meas[j] = 0.01f * (float)(j + 1);
    stride_gait_measured(&gait, meas, n, 1, 0.5f);
    assert_int_equal(gait.meas_valid, 1);
    for (int j = 0; j < n; j++) assert_true(gait.q_meas[j] == meas[j]);
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    for (int j = 0; j < n; j++)
        for (int b = 0; b < 3; b++) {
            float q[STRIDE_MAX_JOINTS];
            memcpy(q, meas, sizeof q);
            q[j] = bad[b];
            stride_gait_measured(&gait, q, n, 1, 0.5f);
            assert_int_equal(gait.meas_valid, 0);
        }
    stride_gait_measured(&gait, meas, n, 0, 0.5f); /* the caller says invalid */
    assert_int_equal(gait.meas_valid, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_walk_to_exact),
        cmocka_unit_test(test_hold_start),
        cmocka_unit_test(test_micro_parameters_do_not_move_footprints),
        cmocka_unit_test(test_rejections),
        cmocka_unit_test(test_stand_up_and_sit_down),
        cmocka_unit_test(test_stop_ends_side_by_side),
        cmocka_unit_test(test_stop_with_feet_together_settles),
        cmocka_unit_test(test_rejected_when_due),
        cmocka_unit_test(test_mixed_sequence_without_stopping),
        cmocka_unit_test(test_torso_to_waist_and_crouch),
        cmocka_unit_test(test_rhythmic_torso),
        cmocka_unit_test(test_param_table),
        cmocka_unit_test(test_placement_feedback),
        cmocka_unit_test(test_measured_angles_all_finite_or_refused),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
