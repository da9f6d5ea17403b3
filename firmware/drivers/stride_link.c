/* stride_link: host link endpoint (validation, command FIFO, acks, telemetry, watchdog). */
#include "stride_link.h"

#include <math.h>
#include <string.h>

#include "stride_link_msgs.h"

/* Frame length of each command type (0: not a command). */
static const uint8_t cmd_length[STRIDE_MSG_FIRST_TELEMETRY] = {
    [STRIDE_MSG_ESTOP] = STRIDE_LINK_MSGS_ESTOP_LENGTH,
    [STRIDE_MSG_STOP] = STRIDE_LINK_MSGS_STOP_LENGTH,
    [STRIDE_MSG_HOST_HEARTBEAT] = STRIDE_LINK_MSGS_HOST_HEARTBEAT_LENGTH,
    [STRIDE_MSG_TORQUE] = STRIDE_LINK_MSGS_TORQUE_LENGTH,
    [STRIDE_MSG_CLEAR_ERRORS] = STRIDE_LINK_MSGS_CLEAR_ERRORS_LENGTH,
    [STRIDE_MSG_POSTURE] = STRIDE_LINK_MSGS_POSTURE_LENGTH,
    [STRIDE_MSG_FOOTPRINT] = STRIDE_LINK_MSGS_FOOTPRINT_LENGTH,
    [STRIDE_MSG_FOOTPRINT_TIMING] = STRIDE_LINK_MSGS_FOOTPRINT_TIMING_LENGTH,
    [STRIDE_MSG_WALK_TO] = STRIDE_LINK_MSGS_WALK_TO_LENGTH,
    [STRIDE_MSG_WALK_VELOCITY] = STRIDE_LINK_MSGS_WALK_VELOCITY_LENGTH,
    [STRIDE_MSG_PATH_BEGIN] = STRIDE_LINK_MSGS_PATH_BEGIN_LENGTH,
    [STRIDE_MSG_PATH_POINT] = STRIDE_LINK_MSGS_PATH_POINT_LENGTH,
    [STRIDE_MSG_PATH_COMMIT] = STRIDE_LINK_MSGS_PATH_COMMIT_LENGTH,
    [STRIDE_MSG_LOAD] = STRIDE_LINK_MSGS_LOAD_LENGTH,
    [STRIDE_MSG_LOAD_OFFSET] = STRIDE_LINK_MSGS_LOAD_OFFSET_LENGTH,
    [STRIDE_MSG_FORCE] = STRIDE_LINK_MSGS_FORCE_LENGTH,
    [STRIDE_MSG_FORCE_POINT] = STRIDE_LINK_MSGS_FORCE_POINT_LENGTH,
    [STRIDE_MSG_PARAM_GET] = STRIDE_LINK_MSGS_PARAM_GET_LENGTH,
    [STRIDE_MSG_PARAM_SET] = STRIDE_LINK_MSGS_PARAM_SET_LENGTH,
};

void stride_link_init(stride_link *l, uint8_t node, stride_params *params, uint8_t n_joints, uint8_t n_bodies)
{
    memset(l, 0, sizeof *l);
    l->node = node & 0x0Fu;
    l->protocol = STRIDE_LINK_PROTOCOL_VERSION;
    l->params = params;
    l->n_joints = n_joints;
    l->n_bodies = n_bodies;
    stride_link_deframer_init(&l->rx);
}

/* ---- transmit ring ---- */

static int push(stride_link *l, uint8_t type, const uint8_t *data, int len)
{
    if (len < 0) return -1; /* cannot happen: pack buffers are 8 bytes */
    if (l->tx_len == STRIDE_LINK_TX_FRAMES) {
        l->count.tx_overruns++;
        return -1;
    }
    stride_can_frame *f = &l->tx[(l->tx_head + l->tx_len) % STRIDE_LINK_TX_FRAMES];
    f->id = (uint16_t)((type << 4) | l->node);
    f->dlc = (uint8_t)len;
    memset(f->data, 0, sizeof f->data);
    memcpy(f->data, data, (size_t)len);
    l->tx_len++;
    return 0;
}

int stride_link_tx_push(stride_link *l, const stride_can_frame *f)
{
    if (l->tx_len == STRIDE_LINK_TX_FRAMES) {
        l->count.tx_overruns++;
        return -1;
    }
    l->tx[(l->tx_head + l->tx_len) % STRIDE_LINK_TX_FRAMES] = *f;
    l->tx_len++;
    return 0;
}

int stride_link_tx_pop(stride_link *l, stride_can_frame *f)
{
    if (l->tx_len == 0) return 0;
    *f = l->tx[l->tx_head];
    l->tx_head = (uint16_t)((l->tx_head + 1) % STRIDE_LINK_TX_FRAMES);
    l->tx_len--;
    return 1;
}

size_t stride_link_tx_serial_peek(stride_link *l, const uint8_t **bytes)
{
    if (l->ser_pos >= l->ser_len) {
        stride_can_frame f;
        l->ser_len = l->ser_pos = 0;
        if (!stride_link_tx_pop(l, &f)) return 0;
        l->ser_len = (uint8_t)stride_link_frame_encode(&f, l->ser);
    }
    *bytes = &l->ser[l->ser_pos];
    return (size_t)(l->ser_len - l->ser_pos);
}

void stride_link_tx_serial_consume(stride_link *l, size_t n)
{
    size_t left = (size_t)(l->ser_len - l->ser_pos);
    l->ser_pos = (uint8_t)(l->ser_pos + (n < left ? n : left));
}

/* ---- acks ---- */

static void send_ack(stride_link *l, uint8_t type, uint8_t seq, stride_link_result result, uint16_t detail)
{
    struct stride_link_msgs_ack_t m = {
        .cmd = type, .seq = seq, .result = (uint8_t)result, .detail = detail,
        .queue_free = (uint8_t)(STRIDE_LINK_CMD_QUEUE - l->q_len),
    };
    uint8_t d[8];
    if (result != STRIDE_RESULT_OK) l->count.refused++;
    push(l, STRIDE_MSG_ACK, d, stride_link_msgs_ack_pack(d, &m, sizeof d));
}

void stride_link_ack(stride_link *l, const stride_link_cmd *cmd, stride_link_result result, uint16_t detail)
{
    send_ack(l, cmd->msg_type, cmd->seq, result, detail);
}

/* ---- command FIFO ---- */

static stride_link_cmd *enqueue(stride_link *l, stride_link_cmd_kind kind, uint8_t type, uint8_t seq)
{
    if (l->q_len == STRIDE_LINK_CMD_QUEUE) {
        l->count.queue_full++;
        send_ack(l, type, seq, STRIDE_RESULT_QUEUE_FULL, 0);
        return NULL;
    }
    stride_link_cmd *c = &l->queue[(l->q_head + l->q_len) % STRIDE_LINK_CMD_QUEUE];
    memset(c, 0, sizeof *c);
    c->kind = kind;
    c->msg_type = type;
    c->seq = seq;
    l->q_len++;
    return c;
}

int stride_link_pop(stride_link *l, stride_link_cmd *cmd)
{
    /* the app asks every tick and there is usually nothing: return before clearing the
     * command (some 150 instructions on the board) */
    if (!l->estop_pending && !l->stop_pending && l->q_len == 0) return 0;
    memset(cmd, 0, sizeof *cmd);
    if (l->estop_pending) {
        l->estop_pending = 0;
        cmd->kind = STRIDE_CMD_ESTOP;
        cmd->msg_type = STRIDE_MSG_ESTOP;
        cmd->seq = l->estop_seq;
        return 1;
    }
    if (l->stop_pending) {
        l->stop_pending = 0;
        cmd->kind = STRIDE_CMD_STOP;
        cmd->msg_type = STRIDE_MSG_STOP;
        cmd->seq = l->stop_seq;
        return 1;
    }
    *cmd = l->queue[l->q_head];
    l->q_head = (uint8_t)((l->q_head + 1) % STRIDE_LINK_CMD_QUEUE);
    l->q_len--;
    return 1;
}

int stride_link_queue_depth(const stride_link *l)
{
    return l->q_len + l->estop_pending + l->stop_pending;
}

void stride_link_flush(stride_link *l, stride_link_result result)
{
    while (l->q_len > 0) {
        stride_link_cmd *c = &l->queue[l->q_head];
        l->q_head = (uint8_t)((l->q_head + 1) % STRIDE_LINK_CMD_QUEUE);
        l->q_len--;
        send_ack(l, c->msg_type, c->seq, result, 0);
    }
}

/* ---- receive ---- */

#define M(msg) stride_link_msgs_##msg
/* Field check: refuse with the 1-based field number when the raw value is outside the
 * DBC range. */
#define FIELD(msg, sig, idx)                                                              \
    do {                                                                                  \
        if (!M(msg##_##sig##_is_in_range)(m.sig)) { refuse_range(l, type, seq, idx); return; } \
    } while (0)
#define PHYS(msg, sig) M(msg##_##sig##_decode)(m.sig)

static void refuse(stride_link *l, uint8_t type, uint8_t seq, stride_link_result r, uint16_t detail)
{
    send_ack(l, type, seq, r, detail);
}

static void refuse_range(stride_link *l, uint8_t type, uint8_t seq, uint16_t field)
{
    l->count.out_of_range++;
    refuse(l, type, seq, STRIDE_RESULT_OUT_OF_RANGE, field);
}

static void on_param(stride_link *l, uint8_t type, uint8_t seq, uint16_t id, int set, float value)
{
    stride_param_status st = STRIDE_PARAM_UNKNOWN;
    if (l->params && set && l->param_check) {
        int i = stride_param_index_of(id);
        const stride_param_info *info = i >= 0 ? &stride_param_table[i] : NULL;
        /* in the table's range but not the robot's: refused, the value stays as it was */
        if (info && value >= info->min && value <= info->max && !l->param_check(l->param_ctx, i, value)) {
            l->count.out_of_range++;
            refuse(l, type, seq, STRIDE_RESULT_OUT_OF_RANGE, id);
            return;
        }
    }
    if (l->params) st = set ? stride_params_set(l->params, id, value) : stride_params_get(l->params, id, &value);
    if (st == STRIDE_PARAM_UNKNOWN) {
        refuse(l, type, seq, STRIDE_RESULT_UNKNOWN_PARAMETER, id);
        return;
    }
    if (st == STRIDE_PARAM_RANGE) {
        l->count.out_of_range++;
        refuse(l, type, seq, STRIDE_RESULT_OUT_OF_RANGE, id);
        return;
    }
    stride_params_get(l->params, id, &value);
    stride_link_send_param_value(l, seq, id, value);
    send_ack(l, type, seq, STRIDE_RESULT_OK, id);
}

static void dispatch(stride_link *l, const stride_can_frame *f, uint8_t type, uint8_t seq)
{
    const uint8_t *d = f->data;
    const size_t n = f->dlc;
    stride_link_cmd *c;
    switch (type) {
    case STRIDE_MSG_ESTOP:
        if (l->estop_pending) send_ack(l, type, l->estop_seq, STRIDE_RESULT_OK, 0); /* merged */
        l->estop_pending = 1;
        l->estop_seq = seq;
        return;
    case STRIDE_MSG_STOP:
        if (l->stop_pending) send_ack(l, type, l->stop_seq, STRIDE_RESULT_OK, 0);
        l->stop_pending = 1;
        l->stop_seq = seq;
        return;
    case STRIDE_MSG_HOST_HEARTBEAT: {
        struct M(host_heartbeat_t) m;
        M(host_heartbeat_unpack)(&m, d, n);
        l->host_protocol = m.protocol;
        return; /* not acknowledged: the board's Heartbeat answers */
    }
    case STRIDE_MSG_TORQUE: {
        struct M(torque_t) m;
        M(torque_unpack)(&m, d, n);
        if ((c = enqueue(l, STRIDE_CMD_TORQUE, type, seq))) c->u.torque.enable = m.enable;
        return;
    }
    case STRIDE_MSG_CLEAR_ERRORS: {
        struct M(clear_errors_t) m;
        M(clear_errors_unpack)(&m, d, n);
        if ((c = enqueue(l, STRIDE_CMD_CLEAR_ERRORS, type, seq))) c->u.clear_errors.mask = m.mask;
        return;
    }
    case STRIDE_MSG_POSTURE: {
        struct M(posture_t) m;
        M(posture_unpack)(&m, d, n);
        FIELD(posture, posture, 2);
        if ((c = enqueue(l, STRIDE_CMD_POSTURE, type, seq))) c->u.posture.stand = m.posture;
        return;
    }
    case STRIDE_MSG_FOOTPRINT: {
        struct M(footprint_t) m;
        M(footprint_unpack)(&m, d, n);
        FIELD(footprint, foot, 2);
        FIELD(footprint, heading, 6);
        if (!(c = enqueue(l, STRIDE_CMD_FOOTPRINT, type, seq))) return;
        c->u.footprint.foot = m.foot;
        c->u.footprint.relative = m.frame;
        c->u.footprint.x = PHYS(footprint, x);
        c->u.footprint.y = PHYS(footprint, y);
        c->u.footprint.heading = PHYS(footprint, heading);
        if (l->timing_staged) {
            c->u.footprint.duration = l->timing[0];
            c->u.footprint.clearance = l->timing[1];
            c->u.footprint.double_support = l->timing[2];
            l->timing_staged = 0;
        }
        return;
    }
    case STRIDE_MSG_FOOTPRINT_TIMING: {
        struct M(footprint_timing_t) m;
        M(footprint_timing_unpack)(&m, d, n);
        FIELD(footprint_timing, duration, 2);
        FIELD(footprint_timing, clearance, 3);
        FIELD(footprint_timing, double_support, 4);
        l->timing[0] = PHYS(footprint_timing, duration);
        l->timing[1] = PHYS(footprint_timing, clearance);
        l->timing[2] = PHYS(footprint_timing, double_support);
        l->timing_staged = 1;
        send_ack(l, type, seq, STRIDE_RESULT_OK, 0);
        return;
    }
    case STRIDE_MSG_WALK_TO: {
        struct M(walk_to_t) m;
        M(walk_to_unpack)(&m, d, n);
        FIELD(walk_to, yaw, 5);
        if (!(c = enqueue(l, STRIDE_CMD_WALK_TO, type, seq))) return;
        c->u.walk_to.relative = m.frame;
        c->u.walk_to.x = PHYS(walk_to, x);
        c->u.walk_to.y = PHYS(walk_to, y);
        c->u.walk_to.yaw = PHYS(walk_to, yaw);
        return;
    }
    case STRIDE_MSG_WALK_VELOCITY: {
        struct M(walk_velocity_t) m;
        M(walk_velocity_unpack)(&m, d, n);
        FIELD(walk_velocity, vx, 2);
        FIELD(walk_velocity, vy, 3);
        FIELD(walk_velocity, wz, 4);
        if (!(c = enqueue(l, STRIDE_CMD_WALK_VELOCITY, type, seq))) return;
        c->u.walk_velocity.vx = PHYS(walk_velocity, vx);
        c->u.walk_velocity.vy = PHYS(walk_velocity, vy);
        c->u.walk_velocity.wz = PHYS(walk_velocity, wz);
        return;
    }
    case STRIDE_MSG_PATH_BEGIN: {
        struct M(path_begin_t) m;
        M(path_begin_unpack)(&m, d, n);
        FIELD(path_begin, count, 2);
        FIELD(path_begin, yaw, 5);
        l->path_open = 1;
        l->path_count = m.count;
        l->path_relative = m.frame;
        l->path_has_yaw = m.has_yaw;
        l->path_yaw = PHYS(path_begin, yaw);
        l->path_mask = 0;
        send_ack(l, type, seq, STRIDE_RESULT_OK, 0);
        return;
    }
    case STRIDE_MSG_PATH_POINT: {
        struct M(path_point_t) m;
        M(path_point_unpack)(&m, d, n);
        if (!l->path_open) {
            refuse(l, type, seq, STRIDE_RESULT_WRONG_STATE, 0);
            return;
        }
        FIELD(path_point, index, 2);
        if (m.index >= l->path_count) {
            refuse_range(l, type, seq, 2);
            return;
        }
        l->path_x[m.index] = PHYS(path_point, x);
        l->path_y[m.index] = PHYS(path_point, y);
        l->path_mask |= 1u << m.index;
        send_ack(l, type, seq, STRIDE_RESULT_OK, 0);
        return;
    }
    case STRIDE_MSG_PATH_COMMIT: {
        struct M(path_commit_t) m;
        M(path_commit_unpack)(&m, d, n);
        if (!l->path_open) {
            refuse(l, type, seq, STRIDE_RESULT_WRONG_STATE, 0);
            return;
        }
        if (m.count != l->path_count) {
            refuse_range(l, type, seq, 2);
            return;
        }
        uint32_t want = (l->path_count >= 32) ? 0xFFFFFFFFu : ((1u << l->path_count) - 1u);
        if ((l->path_mask & want) != want) {
            uint16_t missing = 0;
            for (int i = 0; i < l->path_count; i++) missing += !(l->path_mask & (1u << i));
            refuse(l, type, seq, STRIDE_RESULT_INCOMPLETE, missing);
            return;
        }
        if (!(c = enqueue(l, STRIDE_CMD_PATH, type, seq))) return; /* path stays open: commit again */
        c->u.path.count = l->path_count;
        c->u.path.relative = l->path_relative;
        c->u.path.has_yaw = l->path_has_yaw;
        c->u.path.yaw = l->path_yaw;
        memcpy(c->u.path.x, l->path_x, sizeof c->u.path.x);
        memcpy(c->u.path.y, l->path_y, sizeof c->u.path.y);
        l->path_open = 0;
        return;
    }
    case STRIDE_MSG_LOAD: {
        struct M(load_t) m;
        M(load_unpack)(&m, d, n);
        FIELD(load, slot, 2);
        FIELD(load, mass, 5);
        if (l->n_bodies && m.link >= l->n_bodies) {
            refuse(l, type, seq, STRIDE_RESULT_BAD_INDEX, 4);
            return;
        }
        if (!(c = enqueue(l, STRIDE_CMD_LOAD, type, seq))) return;
        c->u.load.slot = m.slot;
        c->u.load.attach = m.attach;
        c->u.load.link = m.link;
        c->u.load.mass = PHYS(load, mass);
        if (l->load_offset_staged[m.slot]) {
            memcpy(c->u.load.offset, l->load_offset[m.slot], sizeof c->u.load.offset);
            l->load_offset_staged[m.slot] = 0;
        }
        return;
    }
    case STRIDE_MSG_LOAD_OFFSET: {
        struct M(load_offset_t) m;
        M(load_offset_unpack)(&m, d, n);
        FIELD(load_offset, slot, 2);
        l->load_offset[m.slot][0] = PHYS(load_offset, x);
        l->load_offset[m.slot][1] = PHYS(load_offset, y);
        l->load_offset[m.slot][2] = PHYS(load_offset, z);
        l->load_offset_staged[m.slot] = 1;
        send_ack(l, type, seq, STRIDE_RESULT_OK, 0);
        return;
    }
    case STRIDE_MSG_FORCE: {
        struct M(force_t) m;
        M(force_unpack)(&m, d, n);
        FIELD(force, slot, 2);
        if (m.set && !l->force_point_staged[m.slot]) {
            refuse(l, type, seq, STRIDE_RESULT_INCOMPLETE, 1);
            return;
        }
        if (!(c = enqueue(l, STRIDE_CMD_FORCE, type, seq))) return;
        c->u.force.slot = m.slot;
        c->u.force.set = m.set;
        c->u.force.link = l->force_link[m.slot];
        c->u.force.force[0] = PHYS(force, fx);
        c->u.force.force[1] = PHYS(force, fy);
        c->u.force.force[2] = PHYS(force, fz);
        memcpy(c->u.force.point, l->force_point[m.slot], sizeof c->u.force.point);
        return;
    }
    case STRIDE_MSG_FORCE_POINT: {
        struct M(force_point_t) m;
        M(force_point_unpack)(&m, d, n);
        FIELD(force_point, slot, 2);
        if (l->n_bodies && m.link >= l->n_bodies) {
            refuse(l, type, seq, STRIDE_RESULT_BAD_INDEX, 3);
            return;
        }
        l->force_link[m.slot] = m.link;
        l->force_point[m.slot][0] = PHYS(force_point, px);
        l->force_point[m.slot][1] = PHYS(force_point, py);
        l->force_point[m.slot][2] = PHYS(force_point, pz);
        l->force_point_staged[m.slot] = 1;
        send_ack(l, type, seq, STRIDE_RESULT_OK, 0);
        return;
    }
    case STRIDE_MSG_PARAM_GET: {
        struct M(param_get_t) m;
        M(param_get_unpack)(&m, d, n);
        on_param(l, type, seq, m.id, 0, 0.0f);
        return;
    }
    case STRIDE_MSG_PARAM_SET: {
        struct M(param_set_t) m;
        M(param_set_unpack)(&m, d, n);
        on_param(l, type, seq, m.id, 1, m.value);
        return;
    }
    default:
        return; /* unreachable: filtered by cmd_length */
    }
}

void stride_link_rx_frame(stride_link *l, const stride_can_frame *f, uint32_t now_ms)
{
    uint8_t node = (uint8_t)(f->id & 0x0Fu);
    uint8_t type = (uint8_t)(f->id >> 4);
    if (node != l->node && node != STRIDE_LINK_NODE_BROADCAST) {
        l->count.other_node++;
        return;
    }
    if (type >= STRIDE_MSG_FIRST_TELEMETRY) {
        l->count.unknown_id++; /* not a command: never answered (shared bus traffic) */
        return;
    }
    uint8_t seq = f->dlc > 0 ? f->data[0] : 0;
    if (cmd_length[type] == 0) {
        l->count.unknown_id++;
        refuse(l, type, seq, STRIDE_RESULT_UNKNOWN_MESSAGE, 0);
        return;
    }
    if (f->dlc != cmd_length[type]) {
        l->count.bad_length++;
        refuse(l, type, seq, STRIDE_RESULT_BAD_LENGTH, f->dlc);
        return;
    }
    l->count.frames_ok++;
    l->host_seen = 1;
    l->host_last_ms = now_ms;
    dispatch(l, f, type, seq);
}

void stride_link_rx_bytes(stride_link *l, const uint8_t *data, size_t n, uint32_t now_ms)
{
    stride_can_frame f;
    for (size_t i = 0; i < n; i++)
        if (stride_link_deframer_push(&l->rx, data[i], &f)) stride_link_rx_frame(l, &f, now_ms);
}

/* ---- watchdog and schedule ---- */

int stride_link_watchdog_expired(uint8_t seen, uint32_t last_ms, uint32_t now_ms, uint32_t timeout_ms)
{
    return !seen || (uint32_t)(now_ms - last_ms) > timeout_ms; /* wraps safely */
}

static uint32_t ms_of(float seconds)
{
    return (uint32_t)lroundf(seconds * 1000.0f);
}

int stride_link_host_lost(const stride_link *l, uint32_t now_ms)
{
    float timeout = l->params ? l->params->v[STRIDE_P_HEARTBEAT_TIMEOUT] : stride_param_table[STRIDE_P_HEARTBEAT_TIMEOUT].def;
    return stride_link_watchdog_expired(l->host_seen, l->host_last_ms, now_ms, ms_of(timeout));
}

int stride_link_due(stride_link *l, stride_tlm_group g, uint32_t now_ms)
{
    static const stride_param_index rate_param[STRIDE_TLM_GROUPS] = {
        STRIDE_P_RATE_HEARTBEAT, STRIDE_P_RATE_BALANCE, STRIDE_P_RATE_TORQUE, STRIDE_P_RATE_SERVO, STRIDE_P_RATE_STATS,
    };
    float rate = l->params ? l->params->v[rate_param[g]] : stride_param_table[rate_param[g]].def;
    if (!(rate > 0.0f)) return 0;
    if ((int32_t)(now_ms - l->tlm_next_ms[g]) < 0) return 0;
    uint32_t period = ms_of(1.0f / rate);
    if (period == 0) period = 1;
    l->tlm_next_ms[g] += period;
    if ((int32_t)(now_ms - l->tlm_next_ms[g]) >= 0) l->tlm_next_ms[g] = now_ms + period; /* fell behind: no burst */
    return 1;
}

/* ---- telemetry ---- */

static float sat(float v, float lo, float hi)
{
    if (v != v) return 0.0f; /* NaN */
    return v < lo ? lo : (v > hi ? hi : v);
}

/* Encode a physical value, saturated to the signal's raw range, with the generated scaling. */
#define ENC_S16(msg, sig, v) M(msg##_##sig##_encode)(sat((v), M(msg##_##sig##_decode)(INT16_MIN), M(msg##_##sig##_decode)(INT16_MAX)))
#define ENC_U16(msg, sig, v) M(msg##_##sig##_encode)(sat((v), 0.0f, M(msg##_##sig##_decode)(UINT16_MAX)))
#define ENC_U8(msg, sig, v) M(msg##_##sig##_encode)(sat((v), 0.0f, M(msg##_##sig##_decode)(UINT8_MAX)))
#define PACK(msg, type)                                                \
    do {                                                               \
        uint8_t d_[8];                                                 \
        return push(l, type, d_, M(msg##_pack)(d_, &m, sizeof d_));    \
    } while (0)

int stride_link_send_heartbeat(stride_link *l, const stride_link_heartbeat *hb, uint32_t now_ms)
{
    struct M(heartbeat_t) m = {
        .state = hb->state, .host_ok = (uint8_t)!stride_link_host_lost(l, now_ms), .torque_on = hb->torque_on ? 1u : 0u,
        .protocol = l->protocol, .errors = hb->errors, .queue_depth = hb->queue_depth,
        .step_count = hb->step_count, .worst_ratio = ENC_U8(heartbeat, worst_ratio, hb->worst_ratio),
    };
    PACK(heartbeat, STRIDE_MSG_HEARTBEAT);
}

int stride_link_send_param_value(stride_link *l, uint8_t seq, uint16_t id, float value)
{
    struct M(param_value_t) m = {.seq = seq, .id = id, .value = value};
    PACK(param_value, STRIDE_MSG_PARAM_VALUE);
}

int stride_link_send_footprint_done(stride_link *l, uint8_t seq, uint8_t foot, uint8_t outcome, float x, float y,
                                    float heading)
{
    struct M(footprint_done_t) m = {
        .seq = seq, .foot = foot & 1u, .outcome = outcome & 3u, .x = ENC_S16(footprint_done, x, x),
        .y = ENC_S16(footprint_done, y, y), .heading = ENC_S16(footprint_done, heading, heading),
    };
    PACK(footprint_done, STRIDE_MSG_FOOTPRINT_DONE);
}

int stride_link_send_balance(stride_link *l, uint8_t leg, uint8_t support, const float b[3])
{
    struct M(balance_t) m = {
        .leg = leg & 3u, .support = support ? 1u : 0u, .bx = ENC_S16(balance, bx, b[0]),
        .by = ENC_S16(balance, by, b[1]), .bz = ENC_S16(balance, bz, b[2]),
    };
    PACK(balance, STRIDE_MSG_BALANCE);
}

int stride_link_send_reaction(stride_link *l, uint8_t leg, const float f[3])
{
    struct M(reaction_t) m = {
        .leg = leg & 3u, .fx = ENC_S16(reaction, fx, f[0]), .fy = ENC_S16(reaction, fy, f[1]),
        .fz = ENC_S16(reaction, fz, f[2]),
    };
    PACK(reaction, STRIDE_MSG_REACTION);
}

int stride_link_send_joint_torque(stride_link *l, uint8_t joint, float dynamic_torque, float static_torque, float ratio)
{
    struct M(joint_torque_t) m = {
        .joint = joint, .dynamic_torque = ENC_S16(joint_torque, dynamic_torque, dynamic_torque),
        .static_torque = ENC_S16(joint_torque, static_torque, static_torque), .ratio = ENC_U8(joint_torque, ratio, ratio),
    };
    PACK(joint_torque, STRIDE_MSG_JOINT_TORQUE);
}

int stride_link_send_joint_strength(stride_link *l, uint8_t joint, float positive, float negative)
{
    struct M(joint_strength_t) m = {
        .joint = joint, .positive = ENC_S16(joint_strength, positive, positive),
        .negative = ENC_S16(joint_strength, negative, negative),
    };
    PACK(joint_strength, STRIDE_MSG_JOINT_STRENGTH);
}

int stride_link_send_violation(stride_link *l, uint8_t joint, uint16_t step, float excess, uint8_t count)
{
    struct M(strength_violation_t) m = {
        .joint = joint, .step = step, .excess = ENC_S16(strength_violation, excess, excess), .count = count,
    };
    PACK(strength_violation, STRIDE_MSG_STRENGTH_VIOLATION);
}

int stride_link_send_servo_status(stride_link *l, uint8_t joint, uint8_t servo_id, uint8_t hw_error, float temperature,
                                  float voltage, float position, uint8_t fault)
{
    struct M(servo_status_t) m = {
        .joint = joint, .servo_id = servo_id, .hw_error = hw_error, .fault = fault,
        .temperature = ENC_U8(servo_status, temperature, temperature), .voltage = ENC_U8(servo_status, voltage, voltage),
        .position = ENC_S16(servo_status, position, position),
    };
    PACK(servo_status, STRIDE_MSG_SERVO_STATUS);
}

int stride_link_send_bus_stats(stride_link *l, uint32_t packets, uint32_t ok, uint32_t timeouts, uint32_t crc_errors)
{
    struct M(bus_stats_t) m = {
        .packets = (uint16_t)packets, .ok = (uint16_t)ok, .timeouts = (uint16_t)timeouts,
        .crc_errors = (uint16_t)crc_errors,
    };
    PACK(bus_stats, STRIDE_MSG_BUS_STATS);
}

int stride_link_send_link_stats(stride_link *l)
{
    struct M(link_stats_t) a = {
        .frames_ok = (uint16_t)l->count.frames_ok, .bad_crc = (uint16_t)l->rx.bad_crc,
        .malformed = (uint16_t)l->rx.malformed, .unknown_id = (uint16_t)l->count.unknown_id,
    };
    uint8_t d[8];
    int r = push(l, STRIDE_MSG_LINK_STATS, d, M(link_stats_pack)(d, &a, sizeof d));
    struct M(link_stats2_t) m = {
        .refused = (uint16_t)l->count.refused, .tx_overruns = (uint16_t)l->count.tx_overruns,
        .queue_full = (uint16_t)l->count.queue_full, .bad_length = (uint16_t)l->count.bad_length,
    };
    int r2 = push(l, STRIDE_MSG_LINK_STATS2, d, M(link_stats2_pack)(d, &m, sizeof d));
    return (r < 0 || r2 < 0) ? -1 : 0;
}

int stride_link_send_tick_stats(stride_link *l, uint32_t compute_us, uint32_t compute_max_us, uint32_t overruns)
{
    struct M(tick_stats_t) m = {
        .compute = (uint16_t)(compute_us > UINT16_MAX ? UINT16_MAX : compute_us),
        .compute_max = (uint16_t)(compute_max_us > UINT16_MAX ? UINT16_MAX : compute_max_us),
        .overruns = (uint16_t)overruns,
    };
    PACK(tick_stats, STRIDE_MSG_TICK_STATS);
}

int stride_link_send_tick_mark(stride_link *l, uint32_t tick, uint32_t cycles)
{
    struct M(tick_mark_t) m = {.tick = tick, .cycles = cycles};
    PACK(tick_mark, STRIDE_MSG_TICK_MARK);
}

void stride_link_encode_crash_report(uint8_t node, uint8_t cause, uint8_t after_reset, uint32_t fsr, uint32_t pc,
                                     stride_can_frame *f)
{
    struct M(crash_report_t) m = {.cause = (uint8_t)(cause & 15u), .after_reset = (uint8_t)(after_reset & 1u),
                                  .fsr = fsr & 0xFFFFFFu, .pc = pc};
    memset(f, 0, sizeof *f);
    f->id = (uint16_t)((STRIDE_MSG_CRASH_REPORT << 4) | node);
    int n = M(crash_report_pack)(f->data, &m, sizeof f->data);
    f->dlc = (uint8_t)(n < 0 ? 0 : n);
}

int stride_link_send_crash_report(stride_link *l, uint8_t cause, uint8_t after_reset, uint32_t fsr, uint32_t pc)
{
    stride_can_frame f;
    stride_link_encode_crash_report(l->node, cause, after_reset, fsr, pc, &f);
    return push(l, STRIDE_MSG_CRASH_REPORT, f.data, f.dlc);
}

int stride_link_send_balance_corr(stride_link *l, float pelvis_x, float pelvis_y, float torso_roll, float torso_pitch)
{
    struct M(balance_corr_t) m = {
        .pelvis_x = ENC_S16(balance_corr, pelvis_x, pelvis_x), .pelvis_y = ENC_S16(balance_corr, pelvis_y, pelvis_y),
        .torso_roll = ENC_S16(balance_corr, torso_roll, torso_roll),
        .torso_pitch = ENC_S16(balance_corr, torso_pitch, torso_pitch),
    };
    PACK(balance_corr, STRIDE_MSG_BALANCE_CORR);
}

/* 12-bit fields: saturate to the raw range before the generated scaling */
#define ENC_BITS(msg, sig, v, lo, hi) M(msg##_##sig##_encode)(sat((v), M(msg##_##sig##_decode)(lo), M(msg##_##sig##_decode)(hi)))

int stride_link_send_comfort(stride_link *l, uint16_t step, uint8_t violations, float step_length, float foot_angle,
                             float lateral_width, float pelvis_height)
{
    struct M(comfort_t) m = {
        .step = (uint16_t)(step & 0x0FFFu), .violations = violations,
        .step_length = ENC_BITS(comfort, step_length, step_length, 0, 4095),
        .foot_angle = ENC_U8(comfort, foot_angle, foot_angle),
        .lateral_width = ENC_BITS(comfort, lateral_width, lateral_width, -2048, 2047),
        .pelvis_height = ENC_BITS(comfort, pelvis_height, pelvis_height, 0, 4095),
    };
    PACK(comfort, STRIDE_MSG_COMFORT);
}
