/* stride_link: the board's end of the host link. Received bytes (serial, COBS framed) or
 * CAN frames go in; validated, typed commands come out of a fixed FIFO that the controller
 * pops each tick. Refusals (unknown message, bad length, out of range, queue full, unknown
 * parameter, ...) are answered at once with an Ack frame carrying the result code; accepted
 * commands are acknowledged by the controller (stride_link_ack) once it has acted on them,
 * so its own refusals (wrong state, unreachable) reach the host the same way. Telemetry
 * encoders write frames into a transmit ring that the port drains without blocking, as CAN
 * frames or as serial bytes; both transports use the same codec (stride_link_msgs, generated
 * from firmware/protocol/stride.dbc). Also the host heartbeat watchdog, parameter get/set
 * against stride_params, per-group telemetry rates and the link counters. No I/O, no clock:
 * the caller passes the time in milliseconds. */
#ifndef STRIDE_LINK_H
#define STRIDE_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "stride_link_frame.h"
#include "stride_footprint.h"
#include "stride_params.h"

#define STRIDE_LINK_PROTOCOL_VERSION 1
#define STRIDE_LINK_CMD_QUEUE 8      /* commands between two controller ticks */
#define STRIDE_LINK_TX_FRAMES 128    /* transmit ring (frames) */
#define STRIDE_LINK_MAX_PATH 32      /* spline control points of one path */
#define STRIDE_LINK_LOAD_SLOTS 4
#define STRIDE_LINK_FORCE_SLOTS 4
#define STRIDE_LINK_NODE_BROADCAST 0 /* host frames to node 0 reach every board */

/* Message types: frame ID = (type << 4) | node. Values are the DBC's frame IDs >> 4. */
typedef enum {
    STRIDE_MSG_ESTOP = 0x01, STRIDE_MSG_STOP = 0x02, STRIDE_MSG_HOST_HEARTBEAT = 0x03,
    STRIDE_MSG_TORQUE = 0x04, STRIDE_MSG_CLEAR_ERRORS = 0x05, STRIDE_MSG_POSTURE = 0x06,
    STRIDE_MSG_FOOTPRINT = 0x08, STRIDE_MSG_FOOTPRINT_TIMING = 0x09, STRIDE_MSG_WALK_TO = 0x0A,
    STRIDE_MSG_WALK_VELOCITY = 0x0B, STRIDE_MSG_PATH_BEGIN = 0x0C, STRIDE_MSG_PATH_POINT = 0x0D,
    STRIDE_MSG_PATH_COMMIT = 0x0E, STRIDE_MSG_LOAD = 0x10, STRIDE_MSG_LOAD_OFFSET = 0x11,
    STRIDE_MSG_FORCE = 0x12, STRIDE_MSG_FORCE_POINT = 0x13, STRIDE_MSG_PARAM_GET = 0x14,
    STRIDE_MSG_PARAM_SET = 0x15,
    STRIDE_MSG_FIRST_TELEMETRY = 0x20, /* types 0x20..0x3F: board to host */
    STRIDE_MSG_ACK = 0x20, STRIDE_MSG_HEARTBEAT = 0x21, STRIDE_MSG_PARAM_VALUE = 0x22,
    STRIDE_MSG_FOOTPRINT_DONE = 0x23, STRIDE_MSG_BALANCE = 0x24, STRIDE_MSG_REACTION = 0x25,
    STRIDE_MSG_JOINT_TORQUE = 0x26, STRIDE_MSG_JOINT_STRENGTH = 0x27,
    STRIDE_MSG_STRENGTH_VIOLATION = 0x28, STRIDE_MSG_SERVO_STATUS = 0x29,
    STRIDE_MSG_BUS_STATS = 0x2A, STRIDE_MSG_LINK_STATS = 0x2B, STRIDE_MSG_LINK_STATS2 = 0x2C,
    STRIDE_MSG_TICK_STATS = 0x2D, STRIDE_MSG_TICK_MARK = 0x2E,
    STRIDE_MSG_BALANCE_CORR = 0x2F, STRIDE_MSG_COMFORT = 0x30,
    STRIDE_MSG_CRASH_REPORT = 0x31
} stride_msg_type;

/* Result codes of an Ack (the DBC's Ack.result value table). */
typedef enum {
    STRIDE_RESULT_OK = 0,
    STRIDE_RESULT_UNKNOWN_MESSAGE = 1,
    STRIDE_RESULT_BAD_LENGTH = 2,
    STRIDE_RESULT_OUT_OF_RANGE = 3,
    STRIDE_RESULT_QUEUE_FULL = 4,
    STRIDE_RESULT_WRONG_STATE = 5,
    STRIDE_RESULT_UNKNOWN_PARAMETER = 6,
    STRIDE_RESULT_INCOMPLETE = 7,
    STRIDE_RESULT_BAD_INDEX = 8,
    STRIDE_RESULT_UNREACHABLE = 9,
    STRIDE_RESULT_FAULT = 10,
    STRIDE_RESULT_TORQUE_OFF = 11,
    STRIDE_RESULT_OVERLOADED = 12
} stride_link_result;

/* Board states reported in the Heartbeat (the DBC's Heartbeat.state value table). */
typedef enum {
    STRIDE_STATE_BOOTING = 0, STRIDE_STATE_IDLE = 1, STRIDE_STATE_STANDING = 2,
    STRIDE_STATE_WALKING = 3, STRIDE_STATE_STOPPING = 4, STRIDE_STATE_FAULT = 5
} stride_board_state;

/* Error bits of the Heartbeat (latched until ClearErrors). */
typedef enum {
    STRIDE_ERR_ESTOP = 1u << 0,       /* emergency stop received */
    STRIDE_ERR_HOST_LOST = 1u << 1,   /* host heartbeat lost while active */
    STRIDE_ERR_SERVO = 1u << 2,       /* a servo reported a hardware error */
    STRIDE_ERR_BUS = 1u << 3,         /* servo bus timeouts or CRC errors */
    STRIDE_ERR_STRENGTH = 1u << 4,    /* strength violations remained after comfort control */
    STRIDE_ERR_BALANCE = 1u << 5,     /* balance lost (ZMP left the support polygon) */
    STRIDE_ERR_OVERRUN = 1u << 6,     /* a control tick missed its deadline */
    STRIDE_ERR_VOLTAGE = 1u << 7,     /* supply voltage out of range */
    STRIDE_ERR_TEMPERATURE = 1u << 8, /* a servo is too hot */
    STRIDE_ERR_IK = 1u << 9,          /* a pose was unreachable */
    STRIDE_ERR_NUMERIC = 1u << 10     /* a non-finite joint target was caught: targets held */
} stride_error_bit;

/* stride_foot (STRIDE_FOOT_LEFT/RIGHT/AUTO) comes from stride_footprint.h: one definition. */

typedef enum {
    STRIDE_CMD_NONE = 0,
    STRIDE_CMD_ESTOP,         /* torque off now; always popped first */
    STRIDE_CMD_STOP,          /* finish the step, stand; popped right after an estop */
    STRIDE_CMD_TORQUE,
    STRIDE_CMD_CLEAR_ERRORS,
    STRIDE_CMD_POSTURE,
    STRIDE_CMD_FOOTPRINT,
    STRIDE_CMD_WALK_TO,
    STRIDE_CMD_WALK_VELOCITY,
    STRIDE_CMD_PATH,
    STRIDE_CMD_LOAD,
    STRIDE_CMD_FORCE
} stride_link_cmd_kind;

/* One validated command, SI units. */
typedef struct {
    stride_link_cmd_kind kind;
    uint8_t msg_type;   /* stride_msg_type it came in, for the Ack */
    uint8_t seq;        /* the host's sequence number */
    union {
        struct { uint8_t enable; } torque;
        struct { uint16_t mask; } clear_errors;
        struct { uint8_t stand; } posture;          /* 1 stand up, 0 sit down */
        struct {
            uint8_t foot;       /* stride_foot */
            uint8_t relative;   /* 1: relative to the previous footprint, else odometry frame */
            float x, y, heading;
            float duration, clearance, double_support; /* 0 = default (no FootprintTiming) */
        } footprint;
        struct { uint8_t relative; float x, y, yaw; } walk_to;
        struct { float vx, vy, wz; } walk_velocity;
        struct {
            uint8_t count, relative, has_yaw;
            float yaw;
            float x[STRIDE_LINK_MAX_PATH], y[STRIDE_LINK_MAX_PATH];
        } path;
        struct { uint8_t slot, attach, link; float mass; float offset[3]; } load;
        struct { uint8_t slot, set, link; float force[3]; float point[3]; } force;
    } u;
} stride_link_cmd;

/* Telemetry groups with their own rate parameter (rate_* in stride_params). */
typedef enum {
    STRIDE_TLM_HEARTBEAT = 0, /* Heartbeat */
    STRIDE_TLM_BALANCE,       /* Balance, Reaction */
    STRIDE_TLM_TORQUE,        /* JointTorque, JointStrength */
    STRIDE_TLM_SERVO,         /* ServoStatus */
    STRIDE_TLM_STATS,         /* BusStats, LinkStats, TickStats */
    STRIDE_TLM_GROUPS
} stride_tlm_group;

typedef struct {
    uint32_t frames_ok;     /* frames for this node that decoded to a known message */
    uint32_t unknown_id;    /* unknown message types (refused when in the command range) */
    uint32_t bad_length;
    uint32_t out_of_range;
    uint32_t refused;       /* every refusal Ack, whatever the reason, incl. the controller's */
    uint32_t queue_full;
    uint32_t tx_overruns;   /* frames dropped because the transmit ring was full (the link's, or a
                               port's own queue behind it: the STM32F4 CAN mailboxes' ring) */
    uint32_t other_node;    /* frames addressed to another board (ignored) */
} stride_link_counters;

typedef struct {
    uint8_t state;          /* stride_board_state */
    uint8_t torque_on;
    uint16_t errors;
    uint8_t queue_depth;
    uint16_t step_count;
    float worst_ratio;
} stride_link_heartbeat;

typedef struct {
    uint8_t node;                       /* 1..15 */
    uint8_t protocol;                   /* advertised version: STRIDE_LINK_PROTOCOL_VERSION */
    uint8_t n_joints, n_bodies;         /* index limits for Load/Force links (0: no check) */
    stride_params *params;              /* shared with the controller */
    /* optional second range check of a ParamSet (by stride_param_index): the robot's own
     * limits, narrower than the table's (e.g. the model's maximum step length); 0 refuses */
    int (*param_check)(void *ctx, int index, float value);
    void *param_ctx;
    stride_link_deframer rx;
    stride_link_counters count;
    /* command FIFO; estop and stop are latched apart so a full queue cannot delay them */
    stride_link_cmd queue[STRIDE_LINK_CMD_QUEUE];
    uint8_t q_head, q_len;
    uint8_t estop_pending, estop_seq, stop_pending, stop_seq;
    /* staged parts of multi-frame commands */
    uint8_t timing_staged;
    float timing[3];
    uint8_t path_open, path_count, path_relative, path_has_yaw;
    float path_yaw;
    uint32_t path_mask;
    float path_x[STRIDE_LINK_MAX_PATH], path_y[STRIDE_LINK_MAX_PATH];
    uint8_t load_offset_staged[STRIDE_LINK_LOAD_SLOTS];
    float load_offset[STRIDE_LINK_LOAD_SLOTS][3];
    uint8_t force_point_staged[STRIDE_LINK_FORCE_SLOTS], force_link[STRIDE_LINK_FORCE_SLOTS];
    float force_point[STRIDE_LINK_FORCE_SLOTS][3];
    /* watchdog */
    uint8_t host_seen, host_protocol;
    uint32_t host_last_ms;
    /* telemetry schedule */
    uint32_t tlm_next_ms[STRIDE_TLM_GROUPS];
    /* transmit ring of frames, and the serial encoding of the frame being sent */
    stride_can_frame tx[STRIDE_LINK_TX_FRAMES];
    uint16_t tx_head, tx_len;
    uint8_t ser[STRIDE_LINK_FRAME_MAX_ENCODED];
    uint8_t ser_len, ser_pos;
} stride_link;

void stride_link_init(stride_link *l, uint8_t node, stride_params *params, uint8_t n_joints, uint8_t n_bodies);

/* Receive side. */
void stride_link_rx_bytes(stride_link *l, const uint8_t *data, size_t n, uint32_t now_ms);
void stride_link_rx_frame(stride_link *l, const stride_can_frame *f, uint32_t now_ms);

/* Controller side: pop the next command (1) or nothing (0, cmd untouched); estop first,
 * then stop. */
int stride_link_pop(stride_link *l, stride_link_cmd *cmd);
int stride_link_queue_depth(const stride_link *l);
/* Answer a popped command: STRIDE_RESULT_OK or the controller's refusal. detail: the
 * 1-based field that was refused, or 0. */
void stride_link_ack(stride_link *l, const stride_link_cmd *cmd, stride_link_result result, uint16_t detail);
/* Refuse and drop everything queued (e.g. after an estop), each with its own Ack. */
void stride_link_flush(stride_link *l, stride_link_result result);

/* Watchdog: 1 when no valid host frame for longer than heartbeat_timeout (also before the
 * first one). The pure form takes the times. */
int stride_link_watchdog_expired(uint8_t seen, uint32_t last_ms, uint32_t now_ms, uint32_t timeout_ms);
int stride_link_host_lost(const stride_link *l, uint32_t now_ms);

/* 1 when the group is due at now (per its rate parameter; rate 0 = never), and schedules
 * the next time. */
int stride_link_due(stride_link *l, stride_tlm_group g, uint32_t now_ms);

/* Telemetry encoders: return 0, or -1 if the transmit ring was full (counted). Values are
 * saturated to what the message can carry. */
int stride_link_send_heartbeat(stride_link *l, const stride_link_heartbeat *hb, uint32_t now_ms);
int stride_link_send_footprint_done(stride_link *l, uint8_t seq, uint8_t foot, uint8_t outcome, float x, float y,
                                    float heading);
int stride_link_send_balance(stride_link *l, uint8_t leg, uint8_t support, const float b[3]);
int stride_link_send_reaction(stride_link *l, uint8_t leg, const float f[3]);
int stride_link_send_joint_torque(stride_link *l, uint8_t joint, float dynamic_torque, float static_torque,
                                  float ratio);
int stride_link_send_joint_strength(stride_link *l, uint8_t joint, float positive, float negative);
int stride_link_send_violation(stride_link *l, uint8_t joint, uint16_t step, float excess, uint8_t count);
/* fault: the bus driver's STRIDE_DXL_FAULT_* bits of this servo (why it is out of service) */
int stride_link_send_servo_status(stride_link *l, uint8_t joint, uint8_t servo_id, uint8_t hw_error,
                                  float temperature, float voltage, float position, uint8_t fault);
int stride_link_send_bus_stats(stride_link *l, uint32_t packets, uint32_t ok, uint32_t timeouts, uint32_t crc_errors);
int stride_link_send_link_stats(stride_link *l); /* LinkStats and LinkStats2 from the counters */
int stride_link_send_tick_stats(stride_link *l, uint32_t compute_us, uint32_t compute_max_us, uint32_t overruns);
/* Lockstep simulation only: marks the end of one tick's output (tick, bus cycles started). */
int stride_link_send_tick_mark(stride_link *l, uint32_t tick, uint32_t cycles);
/* Balance control's pelvis displacement (x, y, m) and torso bend (roll, pitch, rad). */
int stride_link_send_balance_corr(stride_link *l, float pelvis_x, float pelvis_y, float torso_roll, float torso_pitch);
/* Comfort control at a step end: the parameters the next step uses. */
int stride_link_send_comfort(stride_link *l, uint16_t step, uint8_t violations, float step_length, float foot_angle,
                             float lateral_width, float pelvis_height);
/* CrashReport causes (the DBC's CrashReport.cause value table). */
typedef enum {
    STRIDE_CRASH_HARD_FAULT = 1, STRIDE_CRASH_MEM_MANAGE = 2, STRIDE_CRASH_BUS_FAULT = 3,
    STRIDE_CRASH_USAGE_FAULT = 4, STRIDE_CRASH_WATCHDOG = 5, STRIDE_CRASH_NMI = 6
} stride_crash_cause;
/* A fault report. The encoder alone (no ring, no endpoint state) is for a fault handler,
 * which cannot trust the endpoint; fsr is the compacted fault status (see the DBC). */
void stride_link_encode_crash_report(uint8_t node, uint8_t cause, uint8_t after_reset, uint32_t fsr, uint32_t pc,
                                     stride_can_frame *f);
int stride_link_send_crash_report(stride_link *l, uint8_t cause, uint8_t after_reset, uint32_t fsr, uint32_t pc);
int stride_link_send_param_value(stride_link *l, uint8_t seq, uint16_t id, float value);

/* Transmit side, for the port. CAN: pop whole frames. Serial: peek at the pending encoded
 * bytes, write what the port can, consume that many. */
int stride_link_tx_pop(stride_link *l, stride_can_frame *f);
/* Queue a frame as it is (ID included) for sending: 0, or -1 when the ring is full (counted). */
int stride_link_tx_push(stride_link *l, const stride_can_frame *f);
size_t stride_link_tx_serial_peek(stride_link *l, const uint8_t **bytes);
void stride_link_tx_serial_consume(stride_link *l, size_t n);

#endif
