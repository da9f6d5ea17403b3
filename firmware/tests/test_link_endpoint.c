/* The host link endpoint: typed commands out of valid frames, every refusal path with its
 * result code (unknown message, bad length, out of range per field, queue full, unknown
 * parameter, incomplete, bad index), estop ahead of a full queue, nothing queued lost or
 * reordered, parameter get/set against the table, the watchdog as a function of time,
 * telemetry rates, the transmit ring (overrun, serial byte path) and saturation. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "stride_link.h"
#include "stride_link_msgs.h"
#include "stride_controller.h"

static stride_link L;
static stride_params P;
#define NODE 3

static int setup(void **state)
{
    (void)state;
    stride_params_init(&P, NULL);
    stride_link_init(&L, NODE, &P, 21, 22);
    return 0;
}

static stride_can_frame frame(uint8_t type, uint8_t node, const uint8_t *d, int len)
{
    stride_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = (uint16_t)((type << 4) | node);
    f.dlc = (uint8_t)len;
    memcpy(f.data, d, (size_t)len);
    return f;
}

#define SEND(msg, type, ...)                                                   \
    do {                                                                       \
        struct stride_link_msgs_##msg##_t m_ = {__VA_ARGS__};                  \
        uint8_t d_[8];                                                         \
        int n_ = stride_link_msgs_##msg##_pack(d_, &m_, sizeof d_);            \
        stride_can_frame f_ = frame(type, NODE, d_, n_);                       \
        stride_link_rx_frame(&L, &f_, 1000);                                   \
    } while (0)

/* Next Ack in the transmit ring (skipping other telemetry); 0 if none. */
static int next_ack(struct stride_link_msgs_ack_t *a)
{
    stride_can_frame f;
    while (stride_link_tx_pop(&L, &f)) {
        if ((f.id >> 4) == STRIDE_MSG_ACK) {
            assert_int_equal(f.id & 0xF, NODE);
            stride_link_msgs_ack_unpack(a, f.data, f.dlc);
            return 1;
        }
    }
    return 0;
}

static void expect_ack(uint8_t type, uint8_t seq, stride_link_result r, uint16_t detail)
{
    struct stride_link_msgs_ack_t a;
    assert_true(next_ack(&a));
    assert_int_equal(a.cmd, type);
    assert_int_equal(a.seq, seq);
    assert_int_equal(a.result, r);
    assert_int_equal(a.detail, detail);
}

static void expect_no_ack(void)
{
    struct stride_link_msgs_ack_t a;
    assert_false(next_ack(&a));
}

static void footprint_typed_and_acked(void **state)
{
    (void)state;
    SEND(footprint_timing, STRIDE_MSG_FOOTPRINT_TIMING, .seq = 6, .duration = 900, .clearance = 250, .double_support = 150);
    expect_ack(STRIDE_MSG_FOOTPRINT_TIMING, 6, STRIDE_RESULT_OK, 0);
    SEND(footprint, STRIDE_MSG_FOOTPRINT, .seq = 7, .foot = 1, .frame = 1, .x = 123, .y = -45, .heading = -15708);
    expect_no_ack(); /* accepted commands are acknowledged by the controller */
    stride_link_cmd c;
    assert_true(stride_link_pop(&L, &c));
    assert_int_equal(c.kind, STRIDE_CMD_FOOTPRINT);
    assert_int_equal(c.seq, 7);
    assert_int_equal(c.u.footprint.foot, STRIDE_FOOT_RIGHT);
    assert_int_equal(c.u.footprint.relative, 1);
    assert_float_equal(c.u.footprint.x, 0.123f, 1e-6f);
    assert_float_equal(c.u.footprint.y, -0.045f, 1e-6f);
    assert_float_equal(c.u.footprint.heading, -1.5708f, 1e-6f);
    assert_float_equal(c.u.footprint.duration, 0.9f, 1e-6f);
    assert_float_equal(c.u.footprint.clearance, 0.025f, 1e-6f);
    assert_float_equal(c.u.footprint.double_support, 0.15f, 1e-6f);
    stride_link_ack(&L, &c, STRIDE_RESULT_UNREACHABLE, 0);
    expect_ack(STRIDE_MSG_FOOTPRINT, 7, STRIDE_RESULT_UNREACHABLE, 0);
    /* the timing was consumed: the next footprint has defaults */
    SEND(footprint, STRIDE_MSG_FOOTPRINT, .seq = 8, .foot = 2);
    assert_true(stride_link_pop(&L, &c));
    assert_float_equal(c.u.footprint.duration, 0.0f, 0.0f);
    assert_int_equal(L.count.refused, 1);
}

static void out_of_range_names_the_field(void **state)
{
    (void)state;
    SEND(footprint, STRIDE_MSG_FOOTPRINT, .seq = 1, .foot = 3);
    expect_ack(STRIDE_MSG_FOOTPRINT, 1, STRIDE_RESULT_OUT_OF_RANGE, 2);
    SEND(footprint, STRIDE_MSG_FOOTPRINT, .seq = 2, .foot = 0, .heading = 31417); /* > pi */
    expect_ack(STRIDE_MSG_FOOTPRINT, 2, STRIDE_RESULT_OUT_OF_RANGE, 6);
    SEND(walk_velocity, STRIDE_MSG_WALK_VELOCITY, .seq = 3, .vx = 5000, .vy = 0, .wz = 20001);
    expect_ack(STRIDE_MSG_WALK_VELOCITY, 3, STRIDE_RESULT_OUT_OF_RANGE, 4);
    SEND(load, STRIDE_MSG_LOAD, .seq = 4, .slot = 4, .mass = 10);
    expect_ack(STRIDE_MSG_LOAD, 4, STRIDE_RESULT_OUT_OF_RANGE, 2);
    SEND(load, STRIDE_MSG_LOAD, .seq = 5, .slot = 1, .mass = 50001);
    expect_ack(STRIDE_MSG_LOAD, 5, STRIDE_RESULT_OUT_OF_RANGE, 5);
    SEND(posture, STRIDE_MSG_POSTURE, .seq = 6, .posture = 2);
    expect_ack(STRIDE_MSG_POSTURE, 6, STRIDE_RESULT_OUT_OF_RANGE, 2);
    SEND(path_begin, STRIDE_MSG_PATH_BEGIN, .seq = 7, .count = 33);
    expect_ack(STRIDE_MSG_PATH_BEGIN, 7, STRIDE_RESULT_OUT_OF_RANGE, 2);
    SEND(footprint_timing, STRIDE_MSG_FOOTPRINT_TIMING, .seq = 8, .duration = 10001);
    expect_ack(STRIDE_MSG_FOOTPRINT_TIMING, 8, STRIDE_RESULT_OUT_OF_RANGE, 2);
    stride_link_cmd c;
    assert_false(stride_link_pop(&L, &c));
    assert_int_equal(L.count.out_of_range, 8);
}

static void unknown_length_and_node(void **state)
{
    (void)state;
    uint8_t d[8] = {42, 0, 0, 0, 0, 0, 0, 0};
    stride_can_frame f = frame(0x07, NODE, d, 1); /* a command type nobody defined */
    stride_link_rx_frame(&L, &f, 0);
    expect_ack(0x07, 42, STRIDE_RESULT_UNKNOWN_MESSAGE, 0);
    f = frame(0x1F, 0, d, 8);
    stride_link_rx_frame(&L, &f, 0);
    expect_ack(0x1F, 42, STRIDE_RESULT_UNKNOWN_MESSAGE, 0);
    f = frame(0x3F, NODE, d, 8); /* board-to-host range: counted, never answered */
    stride_link_rx_frame(&L, &f, 0);
    f = frame(STRIDE_MSG_HEARTBEAT, NODE, d, 8); /* another board's echo on a shared bus */
    stride_link_rx_frame(&L, &f, 0);
    expect_no_ack();
    assert_int_equal(L.count.unknown_id, 4);
    f = frame(STRIDE_MSG_FOOTPRINT, NODE, d, 7);
    stride_link_rx_frame(&L, &f, 0);
    expect_ack(STRIDE_MSG_FOOTPRINT, 42, STRIDE_RESULT_BAD_LENGTH, 7);
    f = frame(STRIDE_MSG_ESTOP, NODE, d, 0);
    stride_link_rx_frame(&L, &f, 0);
    expect_ack(STRIDE_MSG_ESTOP, 0, STRIDE_RESULT_BAD_LENGTH, 0);
    assert_int_equal(L.count.bad_length, 2);
    f = frame(STRIDE_MSG_STOP, NODE + 1, d, 1); /* for another board */
    stride_link_rx_frame(&L, &f, 0);
    expect_no_ack();
    assert_int_equal(L.count.other_node, 1);
    stride_link_cmd c;
    assert_false(stride_link_pop(&L, &c));
    assert_false(L.host_seen); /* none of these was a valid command */
    f = frame(STRIDE_MSG_STOP, STRIDE_LINK_NODE_BROADCAST, d, 1);
    stride_link_rx_frame(&L, &f, 0);
    assert_true(stride_link_pop(&L, &c));
    assert_int_equal(c.kind, STRIDE_CMD_STOP);
}

static void queue_full_keeps_order_estop_first(void **state)
{
    (void)state;
    for (int i = 0; i < STRIDE_LINK_CMD_QUEUE; i++)
        SEND(footprint, STRIDE_MSG_FOOTPRINT, .seq = (uint8_t)(10 + i), .foot = 2, .x = (int16_t)(100 * i));
    expect_no_ack();
    SEND(footprint, STRIDE_MSG_FOOTPRINT, .seq = 99, .foot = 2);
    struct stride_link_msgs_ack_t a;
    assert_true(next_ack(&a));
    assert_int_equal(a.result, STRIDE_RESULT_QUEUE_FULL);
    assert_int_equal(a.seq, 99);
    assert_int_equal(a.queue_free, 0);
    SEND(stop, STRIDE_MSG_STOP, .seq = 50);
    SEND(estop, STRIDE_MSG_ESTOP, .seq = 51);
    expect_no_ack(); /* estop and stop are never refused for a full queue */
    assert_int_equal(stride_link_queue_depth(&L), STRIDE_LINK_CMD_QUEUE + 2);
    stride_link_cmd c;
    assert_true(stride_link_pop(&L, &c));
    assert_int_equal(c.kind, STRIDE_CMD_ESTOP);
    assert_int_equal(c.seq, 51);
    assert_true(stride_link_pop(&L, &c));
    assert_int_equal(c.kind, STRIDE_CMD_STOP);
    for (int i = 0; i < STRIDE_LINK_CMD_QUEUE; i++) {
        assert_true(stride_link_pop(&L, &c));
        assert_int_equal(c.seq, 10 + i);
        assert_float_equal(c.u.footprint.x, 0.1f * (float)i, 1e-6f);
    }
    assert_false(stride_link_pop(&L, &c));
    assert_int_equal(L.count.queue_full, 1);
}

static void flush_answers_every_queued_command(void **state)
{
    (void)state;
    SEND(walk_to, STRIDE_MSG_WALK_TO, .seq = 1, .x = 1000);
    SEND(torque, STRIDE_MSG_TORQUE, .seq = 2, .enable = 1);
    stride_link_flush(&L, STRIDE_RESULT_FAULT);
    expect_ack(STRIDE_MSG_WALK_TO, 1, STRIDE_RESULT_FAULT, 0);
    expect_ack(STRIDE_MSG_TORQUE, 2, STRIDE_RESULT_FAULT, 0);
    stride_link_cmd c;
    assert_false(stride_link_pop(&L, &c));
}

static void param_value_of(uint16_t id, float *v, uint8_t seq)
{
    stride_can_frame f;
    while (stride_link_tx_pop(&L, &f)) {
        if ((f.id >> 4) == STRIDE_MSG_PARAM_VALUE) {
            struct stride_link_msgs_param_value_t m;
            stride_link_msgs_param_value_unpack(&m, f.data, f.dlc);
            assert_int_equal(m.id, id);
            assert_int_equal(m.seq, seq);
            *v = m.value;
            return;
        }
    }
    fail_msg("no ParamValue");
}

static void parameters_get_set_refuse(void **state)
{
    (void)state;
    float v = -1.0f;
    SEND(param_get, STRIDE_MSG_PARAM_GET, .seq = 1, .id = 20);
    param_value_of(20, &v, 1);
    expect_ack(STRIDE_MSG_PARAM_GET, 1, STRIDE_RESULT_OK, 20);
    assert_float_equal(v, stride_param_table[STRIDE_P_ALPHA].def, 0.0f);
    SEND(param_set, STRIDE_MSG_PARAM_SET, .seq = 2, .id = 20, .value = 0.004f);
    param_value_of(20, &v, 2);
    expect_ack(STRIDE_MSG_PARAM_SET, 2, STRIDE_RESULT_OK, 20);
    assert_float_equal(v, 0.004f, 0.0f);
    assert_float_equal(P.v[STRIDE_P_ALPHA], 0.004f, 0.0f);
    SEND(param_set, STRIDE_MSG_PARAM_SET, .seq = 3, .id = 20, .value = 60.0f);
    expect_ack(STRIDE_MSG_PARAM_SET, 3, STRIDE_RESULT_OUT_OF_RANGE, 20);
    SEND(param_set, STRIDE_MSG_PARAM_SET, .seq = 4, .id = 20, .value = NAN);
    expect_ack(STRIDE_MSG_PARAM_SET, 4, STRIDE_RESULT_OUT_OF_RANGE, 20);
    assert_float_equal(P.v[STRIDE_P_ALPHA], 0.004f, 0.0f);
    SEND(param_get, STRIDE_MSG_PARAM_GET, .seq = 5, .id = 999);
    expect_ack(STRIDE_MSG_PARAM_GET, 5, STRIDE_RESULT_UNKNOWN_PARAMETER, 999);
    SEND(param_set, STRIDE_MSG_PARAM_SET, .seq = 6, .id = 13, .value = 0.0f);
    expect_ack(STRIDE_MSG_PARAM_SET, 6, STRIDE_RESULT_UNKNOWN_PARAMETER, 13);
    /* every table entry: min and max accepted, beyond refused */
    for (int i = 0; i < STRIDE_PARAM_COUNT; i++) {
        const stride_param_info *p = &stride_param_table[i];
        assert_true(p->min <= p->def && p->def <= p->max);
        assert_int_equal(stride_params_set(&P, p->id, p->min), STRIDE_PARAM_OK);
        assert_int_equal(stride_params_set(&P, p->id, p->max), STRIDE_PARAM_OK);
        assert_int_equal(stride_params_set(&P, p->id, p->max + 1.0f), STRIDE_PARAM_RANGE);
        assert_int_equal(stride_params_set(&P, p->id, p->min - 1.0f), STRIDE_PARAM_RANGE);
        for (int k = 0; k < i; k++) assert_int_not_equal(stride_param_table[k].id, p->id);
    }
}

static void params_from_model_gait(void **state)
{
    (void)state;
    stride_model m;
    stride_model_result r = stride_model_load(&m, stride_model_default_blob, stride_model_default_blob_len);
    assert_int_equal(r.status, STRIDE_MODEL_OK);
    stride_params p;
    stride_params_init(&p, &m);
    assert_float_equal(p.v[STRIDE_P_LATERAL_WIDTH], m.gait.step_width, 1e-6f);
    assert_float_equal(p.v[STRIDE_P_PELVIS_HEIGHT], m.gait.pelvis_height, 1e-6f);
    assert_float_equal(p.v[STRIDE_P_ALPHA], stride_param_table[STRIDE_P_ALPHA].def, 0.0f);
}

static int ctl_check(void *ctx, int index, float value)
{
    return stride_ctl_param_ok((const stride_controller *)ctx, index, value);
}

/* A ParamSet inside the table's range but outside the robot's own (the model's maximum step
 * length) is refused and leaves the value; inside both it is taken. */
static void parameters_refused_by_the_robot(void **state)
{
    (void)state;
    static stride_model m;
    static stride_controller c;
    stride_model_result r = stride_model_load(&m, stride_model_default_blob, stride_model_default_blob_len);
    assert_int_equal(r.status, STRIDE_MODEL_OK);
    stride_params_init(&P, &m);
    stride_ctl_init(&c, &m, &P);
    L.param_check = ctl_check;
    L.param_ctx = &c;
    float before = P.v[STRIDE_P_STEP_LENGTH];
    float too_long = 0.5f * (m.gait.max_step_length + 0.30f); /* table max 0.30 m */
    SEND(param_set, STRIDE_MSG_PARAM_SET, .seq = 1, .id = 10, .value = too_long);
    expect_ack(STRIDE_MSG_PARAM_SET, 1, STRIDE_RESULT_OUT_OF_RANGE, 10);
    assert_float_equal(P.v[STRIDE_P_STEP_LENGTH], before, 0.0f);
    float v = -1.0f;
    SEND(param_set, STRIDE_MSG_PARAM_SET, .seq = 2, .id = 10, .value = 0.5f * m.gait.max_step_length);
    param_value_of(10, &v, 2);
    expect_ack(STRIDE_MSG_PARAM_SET, 2, STRIDE_RESULT_OK, 10);
    assert_float_equal(v, 0.5f * m.gait.max_step_length, 0.0f);
    stride_ctl_params(&c, &P);
    assert_float_equal(c.gp.v[STRIDE_GP_STEP_LENGTH], 0.5f * m.gait.max_step_length, 0.0f);
    /* a parameter the gait does not own is checked by the table alone */
    SEND(param_set, STRIDE_MSG_PARAM_SET, .seq = 3, .id = 20, .value = 0.004f);
    param_value_of(20, &v, 3);
    expect_ack(STRIDE_MSG_PARAM_SET, 3, STRIDE_RESULT_OK, 20);
    L.param_check = NULL;
}

static void path_begin_points_commit(void **state)
{
    (void)state;
    SEND(path_point, STRIDE_MSG_PATH_POINT, .seq = 1, .index = 0);
    expect_ack(STRIDE_MSG_PATH_POINT, 1, STRIDE_RESULT_WRONG_STATE, 0);
    SEND(path_begin, STRIDE_MSG_PATH_BEGIN, .seq = 2, .count = 10, .has_yaw = 1, .yaw = 7854);
    expect_ack(STRIDE_MSG_PATH_BEGIN, 2, STRIDE_RESULT_OK, 0);
    for (int k = 9; k >= 0; k--) {
        if (k == 4) continue;
        SEND(path_point, STRIDE_MSG_PATH_POINT, .seq = (uint8_t)(10 + k), .index = (uint8_t)k, .x = (int16_t)(100 * k), .y = (int16_t)(-k));
        expect_ack(STRIDE_MSG_PATH_POINT, (uint8_t)(10 + k), STRIDE_RESULT_OK, 0);
    }
    SEND(path_point, STRIDE_MSG_PATH_POINT, .seq = 30, .index = 10);
    expect_ack(STRIDE_MSG_PATH_POINT, 30, STRIDE_RESULT_OUT_OF_RANGE, 2);
    SEND(path_commit, STRIDE_MSG_PATH_COMMIT, .seq = 31, .count = 9);
    expect_ack(STRIDE_MSG_PATH_COMMIT, 31, STRIDE_RESULT_OUT_OF_RANGE, 2);
    SEND(path_commit, STRIDE_MSG_PATH_COMMIT, .seq = 32, .count = 10);
    expect_ack(STRIDE_MSG_PATH_COMMIT, 32, STRIDE_RESULT_INCOMPLETE, 1);
    SEND(path_point, STRIDE_MSG_PATH_POINT, .seq = 14, .index = 4, .x = 400, .y = -4);
    expect_ack(STRIDE_MSG_PATH_POINT, 14, STRIDE_RESULT_OK, 0);
    SEND(path_commit, STRIDE_MSG_PATH_COMMIT, .seq = 33, .count = 10);
    stride_link_cmd c;
    assert_true(stride_link_pop(&L, &c));
    assert_int_equal(c.kind, STRIDE_CMD_PATH);
    assert_int_equal(c.seq, 33);
    assert_int_equal(c.u.path.count, 10);
    assert_int_equal(c.u.path.has_yaw, 1);
    assert_float_equal(c.u.path.yaw, 0.7854f, 1e-6f);
    for (int k = 0; k < 10; k++) {
        assert_float_equal(c.u.path.x[k], 0.1f * (float)k, 1e-6f);
        assert_float_equal(c.u.path.y[k], -0.001f * (float)k, 1e-6f);
    }
    SEND(path_commit, STRIDE_MSG_PATH_COMMIT, .seq = 34, .count = 10); /* the path was taken */
    expect_ack(STRIDE_MSG_PATH_COMMIT, 34, STRIDE_RESULT_WRONG_STATE, 0);
}

static void loads_and_forces(void **state)
{
    (void)state;
    SEND(load_offset, STRIDE_MSG_LOAD_OFFSET, .seq = 1, .slot = 2, .x = 100, .y = -200, .z = 300);
    expect_ack(STRIDE_MSG_LOAD_OFFSET, 1, STRIDE_RESULT_OK, 0);
    SEND(load, STRIDE_MSG_LOAD, .seq = 2, .slot = 2, .attach = 1, .link = 22, .mass = 1500);
    expect_ack(STRIDE_MSG_LOAD, 2, STRIDE_RESULT_BAD_INDEX, 4);
    SEND(load, STRIDE_MSG_LOAD, .seq = 3, .slot = 2, .attach = 1, .link = 5, .mass = 1500);
    stride_link_cmd c;
    assert_true(stride_link_pop(&L, &c));
    assert_int_equal(c.kind, STRIDE_CMD_LOAD);
    assert_int_equal(c.u.load.link, 5);
    assert_float_equal(c.u.load.mass, 1.5f, 1e-6f);
    assert_float_equal(c.u.load.offset[0], 0.01f, 1e-6f);
    assert_float_equal(c.u.load.offset[1], -0.02f, 1e-6f);
    assert_float_equal(c.u.load.offset[2], 0.03f, 1e-6f);
    SEND(force, STRIDE_MSG_FORCE, .seq = 4, .slot = 1, .set = 1, .fx = 1000);
    expect_ack(STRIDE_MSG_FORCE, 4, STRIDE_RESULT_INCOMPLETE, 1);
    SEND(force_point, STRIDE_MSG_FORCE_POINT, .seq = 5, .slot = 1, .link = 40);
    expect_ack(STRIDE_MSG_FORCE_POINT, 5, STRIDE_RESULT_BAD_INDEX, 3);
    SEND(force_point, STRIDE_MSG_FORCE_POINT, .seq = 6, .slot = 1, .link = 1, .px = 10, .py = 20, .pz = -30);
    expect_ack(STRIDE_MSG_FORCE_POINT, 6, STRIDE_RESULT_OK, 0);
    SEND(force, STRIDE_MSG_FORCE, .seq = 7, .slot = 1, .set = 1, .fx = 1000, .fy = -250, .fz = 5);
    assert_true(stride_link_pop(&L, &c));
    assert_int_equal(c.kind, STRIDE_CMD_FORCE);
    assert_int_equal(c.u.force.link, 1);
    assert_float_equal(c.u.force.force[0], 10.0f, 1e-5f);
    assert_float_equal(c.u.force.force[1], -2.5f, 1e-6f);
    assert_float_equal(c.u.force.point[2], -0.003f, 1e-6f);
}

static void watchdog_is_a_function_of_time(void **state)
{
    (void)state;
    assert_true(stride_link_watchdog_expired(0, 0, 0, 500));       /* never heard */
    assert_false(stride_link_watchdog_expired(1, 1000, 1500, 500));
    assert_true(stride_link_watchdog_expired(1, 1000, 1501, 500));
    assert_false(stride_link_watchdog_expired(1, 0xFFFFFF00u, 0x000000F0u, 500)); /* across the wrap */
    assert_true(stride_link_watchdog_expired(1, 0xFFFFFF00u, 0x00000200u, 500));
    assert_true(stride_link_host_lost(&L, 0));
    SEND(host_heartbeat, STRIDE_MSG_HOST_HEARTBEAT, .seq = 1, .protocol = 1); /* at t = 1000 */
    expect_no_ack();
    assert_false(stride_link_host_lost(&L, 1500));
    assert_true(stride_link_host_lost(&L, 1501));
    P.v[STRIDE_P_HEARTBEAT_TIMEOUT] = 2.0f;
    assert_false(stride_link_host_lost(&L, 2999));
    assert_true(stride_link_host_lost(&L, 3001));
    /* a refused command still proves the host is alive; noise does not */
    uint8_t junk[5] = {0, 1, 2, 3, 0};
    stride_link_rx_bytes(&L, junk, sizeof junk, 5000);
    assert_true(stride_link_host_lost(&L, 5000));
    assert_int_equal(L.rx.malformed, 1);
}

static void telemetry_rates(void **state)
{
    (void)state;
    P.v[STRIDE_P_RATE_BALANCE] = 100.0f; /* every 10 ms */
    P.v[STRIDE_P_RATE_SERVO] = 0.0f;     /* off */
    int n = 0, s = 0;
    for (uint32_t t = 0; t < 1000; t++) {
        n += stride_link_due(&L, STRIDE_TLM_BALANCE, t);
        s += stride_link_due(&L, STRIDE_TLM_SERVO, t);
    }
    assert_int_equal(n, 100);
    assert_int_equal(s, 0);
    int h = 0;
    for (uint32_t t = 0; t < 2000; t += 10) h += stride_link_due(&L, STRIDE_TLM_HEARTBEAT, t); /* 10 Hz default */
    assert_int_equal(h, 20);
}

static void transmit_ring_and_serial_path(void **state)
{
    (void)state;
    float b[3] = {0.5f, -1.0f, 2.0f};
    for (int i = 0; i < STRIDE_LINK_TX_FRAMES; i++) assert_int_equal(stride_link_send_balance(&L, 0, 1, b), 0);
    assert_int_equal(stride_link_send_balance(&L, 1, 1, b), -1);
    assert_int_equal(L.count.tx_overruns, 1);
    /* drain as serial bytes, a few at a time like a full UART, and decode them back */
    stride_link_deframer d;
    stride_link_deframer_init(&d);
    int frames = 0;
    const uint8_t *bytes;
    size_t len;
    while ((len = stride_link_tx_serial_peek(&L, &bytes)) > 0) {
        size_t take = len < 3 ? len : 3;
        stride_can_frame f;
        for (size_t i = 0; i < take; i++) {
            if (stride_link_deframer_push(&d, bytes[i], &f)) {
                frames++;
                assert_int_equal(f.id, (STRIDE_MSG_BALANCE << 4) | NODE);
                struct stride_link_msgs_balance_t m;
                stride_link_msgs_balance_unpack(&m, f.data, f.dlc);
                assert_int_equal(m.bx, 500);
                assert_int_equal(m.by, -1000);
                assert_int_equal(m.bz, 2000);
            }
        }
        stride_link_tx_serial_consume(&L, take);
    }
    assert_int_equal(frames, STRIDE_LINK_TX_FRAMES);
}

static void telemetry_saturates(void **state)
{
    (void)state;
    float big[3] = {1e9f, -1e9f, NAN};
    stride_link_send_balance(&L, 2, 0, big);
    stride_link_send_joint_torque(&L, 4, 100.0f, -100.0f, 7.0f);
    stride_link_heartbeat hb = {.state = STRIDE_STATE_WALKING, .worst_ratio = -3.0f};
    stride_link_send_heartbeat(&L, &hb, 0);
    stride_can_frame f;
    struct stride_link_msgs_balance_t b;
    struct stride_link_msgs_joint_torque_t t;
    struct stride_link_msgs_heartbeat_t h;
    assert_true(stride_link_tx_pop(&L, &f));
    stride_link_msgs_balance_unpack(&b, f.data, f.dlc);
    assert_int_equal(b.bx, INT16_MAX);
    assert_int_equal(b.by, INT16_MIN);
    assert_int_equal(b.bz, 0);
    assert_int_equal(b.leg, 2);
    assert_true(stride_link_tx_pop(&L, &f));
    stride_link_msgs_joint_torque_unpack(&t, f.data, f.dlc);
    assert_int_equal(t.dynamic_torque, INT16_MAX);
    assert_int_equal(t.static_torque, INT16_MIN);
    assert_int_equal(t.ratio, 255);
    assert_true(stride_link_tx_pop(&L, &f));
    stride_link_msgs_heartbeat_unpack(&h, f.data, f.dlc);
    assert_int_equal(h.state, STRIDE_STATE_WALKING);
    assert_int_equal(h.protocol, STRIDE_LINK_PROTOCOL_VERSION);
    assert_int_equal(h.worst_ratio, 0);
    assert_int_equal(h.host_ok, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(footprint_typed_and_acked, setup),
        cmocka_unit_test_setup(out_of_range_names_the_field, setup),
        cmocka_unit_test_setup(unknown_length_and_node, setup),
        cmocka_unit_test_setup(queue_full_keeps_order_estop_first, setup),
        cmocka_unit_test_setup(flush_answers_every_queued_command, setup),
        cmocka_unit_test_setup(parameters_get_set_refuse, setup),
        cmocka_unit_test_setup(params_from_model_gait, setup),
        cmocka_unit_test_setup(parameters_refused_by_the_robot, setup),
        cmocka_unit_test_setup(path_begin_points_commit, setup),
        cmocka_unit_test_setup(loads_and_forces, setup),
        cmocka_unit_test_setup(watchdog_is_a_function_of_time, setup),
        cmocka_unit_test_setup(telemetry_rates, setup),
        cmocka_unit_test_setup(transmit_ring_and_serial_path, setup),
        cmocka_unit_test_setup(telemetry_saturates, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
