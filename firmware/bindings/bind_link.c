/* bind_link: flat entry points over the host link endpoint and framing for the Python
 * tests (cantools against the generated C codec, message by message). Commands come out
 * as a kind, a seq and a float array in the field order of stride_link_cmd; telemetry goes
 * in by message type with its arguments as floats. */
#include <string.h>

#include "stride_link.h"

size_t stride_bind_link_size(void) { return sizeof(stride_link); }
size_t stride_bind_params_size(void) { return sizeof(stride_params); }

void stride_bind_link_init(stride_link *l, stride_params *p, int node, int n_joints, int n_bodies)
{
    stride_params_init(p, NULL);
    stride_link_init(l, (uint8_t)node, p, (uint8_t)n_joints, (uint8_t)n_bodies);
}

void stride_bind_link_rx(stride_link *l, int id, const uint8_t *data, int dlc, uint32_t now_ms)
{
    stride_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = (uint16_t)id;
    f.dlc = (uint8_t)dlc;
    memcpy(f.data, data, (size_t)(dlc > 8 ? 8 : dlc));
    stride_link_rx_frame(l, &f, now_ms);
}

void stride_bind_link_rx_bytes(stride_link *l, const uint8_t *data, int n, uint32_t now_ms)
{
    stride_link_rx_bytes(l, data, (size_t)n, now_ms);
}

int stride_bind_link_pop(stride_link *l, int *kind, int *seq, int *msg_type, float *out)
{
    stride_link_cmd c;
    if (!stride_link_pop(l, &c)) return 0;
    *kind = (int)c.kind;
    *seq = c.seq;
    *msg_type = c.msg_type;
    int n = 0;
    switch (c.kind) {
    case STRIDE_CMD_TORQUE: out[n++] = c.u.torque.enable; break;
    case STRIDE_CMD_CLEAR_ERRORS: out[n++] = c.u.clear_errors.mask; break;
    case STRIDE_CMD_POSTURE: out[n++] = c.u.posture.stand; break;
    case STRIDE_CMD_FOOTPRINT:
        out[n++] = c.u.footprint.foot; out[n++] = c.u.footprint.relative;
        out[n++] = c.u.footprint.x; out[n++] = c.u.footprint.y; out[n++] = c.u.footprint.heading;
        out[n++] = c.u.footprint.duration; out[n++] = c.u.footprint.clearance; out[n++] = c.u.footprint.double_support;
        break;
    case STRIDE_CMD_WALK_TO:
        out[n++] = c.u.walk_to.relative; out[n++] = c.u.walk_to.x; out[n++] = c.u.walk_to.y; out[n++] = c.u.walk_to.yaw;
        break;
    case STRIDE_CMD_WALK_VELOCITY:
        out[n++] = c.u.walk_velocity.vx; out[n++] = c.u.walk_velocity.vy; out[n++] = c.u.walk_velocity.wz;
        break;
    case STRIDE_CMD_PATH:
        out[n++] = c.u.path.count; out[n++] = c.u.path.relative; out[n++] = c.u.path.has_yaw; out[n++] = c.u.path.yaw;
        for (int i = 0; i < STRIDE_LINK_MAX_PATH; i++) out[n++] = c.u.path.x[i];
        for (int i = 0; i < STRIDE_LINK_MAX_PATH; i++) out[n++] = c.u.path.y[i];
        break;
    case STRIDE_CMD_LOAD:
        out[n++] = c.u.load.slot; out[n++] = c.u.load.attach; out[n++] = c.u.load.link; out[n++] = c.u.load.mass;
        for (int i = 0; i < 3; i++) out[n++] = c.u.load.offset[i];
        break;
    case STRIDE_CMD_FORCE:
        out[n++] = c.u.force.slot; out[n++] = c.u.force.set; out[n++] = c.u.force.link;
        for (int i = 0; i < 3; i++) out[n++] = c.u.force.force[i];
        for (int i = 0; i < 3; i++) out[n++] = c.u.force.point[i];
        break;
    default: break;
    }
    return 1;
}

void stride_bind_link_ack(stride_link *l, int msg_type, int seq, int result, int detail)
{
    stride_link_cmd c;
    memset(&c, 0, sizeof c);
    c.msg_type = (uint8_t)msg_type;
    c.seq = (uint8_t)seq;
    stride_link_ack(l, &c, (stride_link_result)result, (uint16_t)detail);
}

/* Next transmitted frame: returns its DLC, or -1 if the ring is empty. */
int stride_bind_link_tx(stride_link *l, int *id, uint8_t *data)
{
    stride_can_frame f;
    if (!stride_link_tx_pop(l, &f)) return -1;
    *id = f.id;
    memcpy(data, f.data, 8);
    return f.dlc;
}

/* Serialised transmit bytes (what a UART would send); returns the count written. */
int stride_bind_link_tx_serial(stride_link *l, uint8_t *out, int max)
{
    int n = 0;
    const uint8_t *b;
    size_t len;
    while (n < max && (len = stride_link_tx_serial_peek(l, &b)) > 0) {
        size_t take = len < (size_t)(max - n) ? len : (size_t)(max - n);
        memcpy(&out[n], b, take);
        stride_link_tx_serial_consume(l, take);
        n += (int)take;
    }
    return n;
}

int stride_bind_link_send(stride_link *l, int msg_type, const float *v, uint32_t now_ms)
{
    switch (msg_type) {
    case STRIDE_MSG_HEARTBEAT: {
        stride_link_heartbeat hb = {(uint8_t)v[0], (uint8_t)v[1], (uint16_t)v[2], (uint8_t)v[3], (uint16_t)v[4], v[5]};
        return stride_link_send_heartbeat(l, &hb, now_ms);
    }
    case STRIDE_MSG_PARAM_VALUE: return stride_link_send_param_value(l, (uint8_t)v[0], (uint16_t)v[1], v[2]);
    case STRIDE_MSG_FOOTPRINT_DONE:
        return stride_link_send_footprint_done(l, (uint8_t)v[0], (uint8_t)v[1], (uint8_t)v[2], v[3], v[4], v[5]);
    case STRIDE_MSG_BALANCE: return stride_link_send_balance(l, (uint8_t)v[0], (uint8_t)v[1], &v[2]);
    case STRIDE_MSG_REACTION: return stride_link_send_reaction(l, (uint8_t)v[0], &v[1]);
    case STRIDE_MSG_JOINT_TORQUE: return stride_link_send_joint_torque(l, (uint8_t)v[0], v[1], v[2], v[3]);
    case STRIDE_MSG_JOINT_STRENGTH: return stride_link_send_joint_strength(l, (uint8_t)v[0], v[1], v[2]);
    case STRIDE_MSG_STRENGTH_VIOLATION:
        return stride_link_send_violation(l, (uint8_t)v[0], (uint16_t)v[1], v[2], (uint8_t)v[3]);
    case STRIDE_MSG_SERVO_STATUS:
        return stride_link_send_servo_status(l, (uint8_t)v[0], (uint8_t)v[1], (uint8_t)v[2], v[3], v[4], v[5],
                                             (uint8_t)v[6]);
    case STRIDE_MSG_BUS_STATS:
        return stride_link_send_bus_stats(l, (uint32_t)v[0], (uint32_t)v[1], (uint32_t)v[2], (uint32_t)v[3]);
    case STRIDE_MSG_LINK_STATS:
    case STRIDE_MSG_LINK_STATS2: return stride_link_send_link_stats(l);
    case STRIDE_MSG_TICK_STATS: return stride_link_send_tick_stats(l, (uint32_t)v[0], (uint32_t)v[1], (uint32_t)v[2]);
    case STRIDE_MSG_BALANCE_CORR: return stride_link_send_balance_corr(l, v[0], v[1], v[2], v[3]);
    case STRIDE_MSG_COMFORT:
        return stride_link_send_comfort(l, (uint16_t)v[0], (uint8_t)v[1], v[2], v[3], v[4], v[5]);
    default: return -2;
    }
}

int stride_bind_link_host_lost(const stride_link *l, uint32_t now_ms) { return stride_link_host_lost(l, now_ms); }
int stride_bind_link_protocol_version(void) { return STRIDE_LINK_PROTOCOL_VERSION; }

int stride_bind_param_count(void) { return STRIDE_PARAM_COUNT; }

void stride_bind_param_info(int i, int *id, const char **name, const char **unit, float *lo, float *hi, float *def)
{
    const stride_param_info *p = &stride_param_table[i];
    *id = p->id;
    *name = p->name;
    *unit = p->unit;
    *lo = p->min;
    *hi = p->max;
    *def = p->def;
}

int stride_bind_frame_encode(int id, const uint8_t *data, int dlc, uint8_t *out)
{
    stride_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = (uint16_t)id;
    f.dlc = (uint8_t)dlc;
    memcpy(f.data, data, (size_t)(dlc > 8 ? 8 : (dlc < 0 ? 0 : dlc)));
    return (int)stride_link_frame_encode(&f, out);
}

/* TickMark carries full 32-bit counters, more than the float array above holds exactly. */
int stride_bind_link_send_tick_mark(stride_link *l, uint32_t tick, uint32_t cycles)
{
    return stride_link_send_tick_mark(l, tick, cycles);
}
