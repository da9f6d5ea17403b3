/* stride_dxl: the Dynamixel Protocol 2.0 servo bus driver. Owns one half-duplex bus (a
 * stride_hal_uart and a stride_hal_clock): the boot sequence (ping every configured servo,
 * check its model, then set return delay, operating mode, limits and status return
 * level), the per-tick exchange (SYNC_WRITE of goal positions, plus goal current for
 * current-based position servos, then one FAST_SYNC_READ of present current, velocity and
 * position or of position alone, or BULK_READ where the models' layouts differ; a
 * write-only cycle leaves the read out), unit
 * conversion with each joint's direction and offset, reply timeouts from baud and packet
 * length, bounded retries, per-servo error counters, Alert / Hardware Error Status
 * handling, reboot on request, and bus statistics.
 *
 * It is a state machine: stride_dxl_poll() does whatever can be done now and returns at
 * once, so the control loop calls it every tick (and may call it more often to finish
 * sooner). Nothing here blocks, allocates or knows about the OS or the board. */
#ifndef STRIDE_DXL_H
#define STRIDE_DXL_H

#include <stdbool.h>
#include <stdint.h>

#include "stride_dxl_models.h"
#include "stride_dxl_proto.h"
#include "stride_hal_clock.h"
#include "stride_hal_uart.h"

#define STRIDE_DXL_MAX_SERVOS 32
#define STRIDE_DXL_TX_BUF 512u

/* Defaults that follow from the bus budget (docs/servo-bus.md, `make bench`): the reference
 * robot's 21 servos take 372 bytes a tick (position feedback, as the firmware reads), so
 * 2 Mbps carries a 200 Hz loop with the bus under 50 % busy; 500 Hz wants 4 Mbps (about 70 %
 * busy). */
#define STRIDE_DXL_DEFAULT_BAUD 2000000u
#define STRIDE_DXL_DEFAULT_RATE_HZ 200u

/* ---- configuration (filled by the firmware main, e.g. from the robot model) -------------- */

typedef struct {
    uint8_t id;             /* 0..252 */
    uint16_t model_number;  /* expected model, e.g. 1020 XM430-W350 */
    int8_t direction;       /* +1 or -1: servo angle = direction * q + offset */
    float offset;           /* rad */
    float q_min, q_max;     /* joint limits, rad, written as Min/Max Position Limit; q_min >= q_max: leave */
    uint8_t operating_mode; /* STRIDE_DXL_MODE_POSITION (default), _EXT_POSITION, _CURRENT_POSITION or _PWM */
    float current_limit;    /* A, written as Current Limit where the model has one; 0: leave */
    uint16_t p_gain;        /* Position P Gain (0..16383); 0: leave the servo's */
} stride_dxl_servo_config;

typedef enum {
    STRIDE_DXL_READ_AUTO = 0,   /* FAST_SYNC_READ when all servos share a layout, else FAST_BULK_READ */
    STRIDE_DXL_READ_FAST_SYNC,
    STRIDE_DXL_READ_SYNC,
    STRIDE_DXL_READ_BULK,
    STRIDE_DXL_READ_FAST_BULK
} stride_dxl_read_mode;

/* What each cycle reads back from every servo. */
typedef enum {
    STRIDE_DXL_FEEDBACK_FULL = 0, /* Present Current/Load, Velocity and Position: 10 bytes a servo */
    STRIDE_DXL_FEEDBACK_POSITION  /* Present Position alone, 4 bytes: all the controller reads, and
                                     the reply is 126 bytes shorter for 21 servos (qd, current and
                                     load stay NAN) */
} stride_dxl_feedback;
#define STRIDE_DXL_FEEDBACK_LEN_FULL 10u    /* current/load (2), velocity (4), position (4) */
#define STRIDE_DXL_FEEDBACK_LEN_POSITION 4u
#define STRIDE_DXL_POSITION_IN_FEEDBACK 6u  /* Present Position's offset in the full block */

typedef struct {
    uint8_t n_servos;
    stride_dxl_servo_config servo[STRIDE_DXL_MAX_SERVOS];
    uint8_t return_delay;        /* Return Delay Time written at boot, 2 us units (default 0) */
    uint8_t status_return_level; /* 1 (ping + reads) or 2 (all; default) */
    uint8_t max_retries;         /* extra tries of a failed transaction (default 1) */
    uint8_t max_missed_cycles;   /* consecutive cycles without a servo's reply before it faults (default 3) */
    uint32_t reply_margin_us;    /* added to every computed reply timeout: servo processing,
                                    adapters, OS scheduling (default 300; a PTY mock needs ms) */
    uint32_t reboot_timeout_us;  /* how long a rebooted servo may take to answer pings again (default 1 s) */
    stride_dxl_read_mode read_mode;
    bool sequence_check;         /* tag each cycle (default on): see below */
    stride_dxl_feedback feedback; /* what each cycle reads (default FULL) */
} stride_dxl_config;

/* Sequence check. Protocol 2.0 carries no sequence number, so a reply that comes later than
 * its timeout could pass for the reply to the next identical request, and a lost SYNC_WRITE
 * goes unnoticed. With sequence_check the boot maps, through the X series' indirect
 * addresses, a write window (Indirect Data 1..5 = Goal Position, then a plain tag byte) and
 * a read window (Indirect Data 5..15 = the tag, Present Current/Load, Velocity, Position;
 * with STRIDE_DXL_FEEDBACK_POSITION Indirect Data 5..9 = the tag, Present Position).
 * Each cycle writes goal + a new tag with one SYNC_WRITE and reads tag + feedback with one
 * FAST_SYNC_READ: feedback whose tag is not this cycle's (a late reply, or a servo that
 * missed the write) is refused and counted as stale. Costs one byte per servo each way. */
#define STRIDE_DXL_INDIRECT_ADDR 168u  /* Indirect Address 1 */
#define STRIDE_DXL_INDIRECT_DATA 224u  /* Indirect Data 1 */
#define STRIDE_DXL_SEQ_WRITE_LEN 5u    /* goal position (4) + tag */
#define STRIDE_DXL_SEQ_READ_ADDR (STRIDE_DXL_INDIRECT_DATA + 4u) /* the tag */
#define STRIDE_DXL_SEQ_READ_LEN (1u + STRIDE_DXL_FEEDBACK_LEN_FULL) /* tag + the full feedback */

/* Bytes each servo's feedback takes in a cycle's read: the tag (with sequence_check) and
 * the feedback block cfg->feedback asks for. */
uint16_t stride_dxl_read_len(const stride_dxl_config *cfg);

/* Defaults for every field; n_servos = 0. */
void stride_dxl_config_defaults(stride_dxl_config *cfg);
/* Append a servo; returns false (and changes nothing) when the list is full, the ID is out
 * of range or already used, or the direction is not +1/-1. */
bool stride_dxl_config_add(stride_dxl_config *cfg, const stride_dxl_servo_config *servo);

/* ---- state seen by the controller and the host ------------------------------------------- */

typedef enum {
    STRIDE_DXL_OFF = 0,      /* not started */
    STRIDE_DXL_BOOTING,
    STRIDE_DXL_READY,        /* every servo answered and is configured: may walk */
    STRIDE_DXL_BOOT_FAILED,  /* a servo is missing or of the wrong model: see faults */
    STRIDE_DXL_FAULT         /* a servo stopped answering or reports a hardware error */
} stride_dxl_state;

/* Per-servo fault bits. */
#define STRIDE_DXL_FAULT_MISSING 0x01u     /* no answer to PING at boot */
#define STRIDE_DXL_FAULT_MODEL 0x02u       /* answered with another model number */
#define STRIDE_DXL_FAULT_CONFIG 0x04u      /* a boot write failed or was refused */
#define STRIDE_DXL_FAULT_NO_REPLY 0x08u    /* stopped answering while running */
#define STRIDE_DXL_FAULT_HARDWARE 0x10u    /* Alert bit: Hardware Error Status is non-zero */

typedef struct {
    /* latest feedback, joint frame (direction and offset applied) */
    float q;                /* rad */
    float qd;               /* rad/s */
    float current;          /* A (NAN on models without current sensing) */
    float load;             /* share of maximum load, -1..1 (models without current sensing; else NAN) */
    int32_t raw_position;   /* Present Position as read, ticks */
    uint32_t stamp_us;      /* clock time the feedback arrived */
    bool valid;             /* feedback received at least once since boot */
    /* health */
    uint16_t model_number;  /* as answered to PING (0 when it did not answer) */
    uint8_t firmware;
    uint8_t fault;          /* STRIDE_DXL_FAULT_* bits */
    uint8_t hw_error;       /* Hardware Error Status last read */
    uint8_t last_error;     /* ERR byte of its last status packet */
    uint8_t missed;         /* consecutive cycles without its reply */
    uint32_t replies, timeouts, crc_errors, error_replies;
} stride_dxl_servo_status;

typedef struct {
    uint32_t tx_packets, rx_packets;
    uint32_t tx_bytes, rx_bytes;
    uint32_t crc_errors;    /* status packets dropped for a bad CRC (decoder) */
    uint32_t timeouts;      /* transactions that ran out of time (before retries) */
    uint32_t retries;
    uint32_t stray_packets; /* well-formed packets nobody was waiting for (late, wrong ID, echo) */
    uint32_t stale_replies; /* feedback refused by the sequence check (late reply or lost write) */
    uint32_t cycles;        /* cycles completed (all expected feedback arrived) */
    uint32_t cycles_partial;/* cycles that ended with some feedback missing */
    uint32_t write_cycles;  /* cycles that wrote goals and read nothing (stride_dxl_cycle_write) */
    uint32_t overruns;      /* stride_dxl_cycle_start() refused because the bus was busy */
    uint32_t bad_goals;     /* non-finite goals given to stride_dxl_cycle_start() (held, not sent) */
    uint32_t rtt_last_us, rtt_max_us; /* a reading cycle's round trip: first byte out to last feedback in */
    uint64_t rtt_sum_us;
} stride_dxl_stats;

/* ---- the bus ------------------------------------------------------------------------------ */

typedef enum { STRIDE_DXL_JOB_NONE = 0, STRIDE_DXL_JOB_BOOT, STRIDE_DXL_JOB_CYCLE, STRIDE_DXL_JOB_REBOOT,
               STRIDE_DXL_JOB_TORQUE } stride_dxl_job;

/* One instruction and the replies it waits for (internal, but sized here so the bus has no
 * hidden allocation). */
typedef struct {
    uint8_t tx[STRIDE_DXL_TX_BUF];
    uint16_t tx_len, tx_sent;
    uint8_t phase;                        /* 0 idle, 1 sending, 2 draining, 3 receiving, 4 done */
    uint8_t reply;                        /* 0 none, 1 single, 2 one per servo, 3 fast */
    uint8_t n_expect;
    uint8_t expect[STRIDE_DXL_MAX_SERVOS];   /* servo indices in reply order */
    uint16_t expect_len[STRIDE_DXL_MAX_SERVOS];
    uint32_t got_mask;                    /* bit per expect[] entry */
    uint32_t t_start, timeout_us;
    uint32_t reply_bytes;                 /* a fast read's reply length, unstuffed (else 0) */
    uint32_t crc_at_start;
    bool failed;                          /* timed out / corrupt (after the last byte was waited for) */
    bool timed;                           /* timeout_us and reply_bytes already computed */
    bool cached;                          /* the expectations are the read cache's (stride_dxl_read_cache) */
    uint8_t tries;
} stride_dxl_txn;

/* The cycle's read instruction as last built, with its expected replies and timeout
 * (internal): the same every tick until a servo drops out or the configuration changes, so
 * it is built once and copied. Its parameters hold no 0xFD after FF FF (IDs stop at 252),
 * so it is never stuffed. */
#define STRIDE_DXL_READ_CACHE_TX (14u + 5u * STRIDE_DXL_MAX_SERVOS)
typedef struct {
    bool valid;
    uint32_t mask;                        /* servos read */
    uint8_t mode;                         /* stride_dxl_read_mode in force */
    bool seq;
    uint8_t feedback;
    uint32_t margin_us;
    uint8_t reply;
    uint8_t n_expect;
    uint16_t tx_len;
    uint8_t tx[STRIDE_DXL_READ_CACHE_TX];
    uint8_t expect[STRIDE_DXL_MAX_SERVOS];
    uint16_t expect_len[STRIDE_DXL_MAX_SERVOS];
    uint32_t timeout_us, reply_bytes;
} stride_dxl_read_cache;

typedef struct {
    stride_dxl_config cfg;
    stride_hal_uart uart;
    stride_hal_clock clock;
    stride_dxl_state state;
    stride_dxl_servo_status servo[STRIDE_DXL_MAX_SERVOS];
    const stride_dxl_model_info *model[STRIDE_DXL_MAX_SERVOS];
    bool same_layout;                         /* every model's feedback at the same address and length */
    stride_dxl_stats stats;
    stride_dxl_decoder dec;
    stride_dxl_packet pkt;
    stride_dxl_txn txn;
    stride_dxl_read_cache read_cache;
    /* job sequencing */
    stride_dxl_job job;
    uint8_t step, index;
    uint8_t srl[STRIDE_DXL_MAX_SERVOS];       /* Status Return Level believed in force */
    uint8_t rdt[STRIDE_DXL_MAX_SERVOS];       /* Return Delay Time believed in force */
    uint32_t reboot_mask;                     /* servos asked to reboot */
    int8_t torque_request;                    /* -1 none, 0 off, 1 on */
    uint32_t job_t0;
    uint32_t cycle_t0;
    uint32_t rx_stamp;                        /* clock time the packet being handled arrived (one read a packet) */
    uint32_t alert_mask;                      /* servos whose Hardware Error Status must be read */
    uint32_t cycle_got;                       /* servos with feedback this cycle */
    uint32_t missed_mask;                     /* servos whose missed count is not 0 */
    /* per servo, from cfg at init, for the conversions of every tick: the direction as a
     * float, and the goal's clamp (q_min, q_max; -inf, +inf where the servo keeps its own) */
    float dir[STRIDE_DXL_MAX_SERVOS], goal_lo[STRIDE_DXL_MAX_SERVOS], goal_hi[STRIDE_DXL_MAX_SERVOS];
    bool dec_has_cached;                      /* the decoder's fast layout is the read cache's */
    uint32_t cycle_mask;                      /* servos this cycle reads (not silent, not missing) */
    bool mask_stale;                          /* a fault that changes cycle_mask may have been set or cleared */
    uint8_t read_tries;                       /* retries of this cycle's read */
    uint8_t seq;                              /* tag of the cycle in flight */
    bool torque_on;
    /* goals of the cycle in flight, servo units */
    int32_t goal_ticks[STRIDE_DXL_MAX_SERVOS];
    uint32_t goal_sent;                       /* servos with a goal in goal_ticks */
    int16_t goal_current[STRIDE_DXL_MAX_SERVOS]; /* Goal Current or Goal PWM, register units */
    bool write_effort;                        /* efforts given this cycle */
    bool cycle_reads;                         /* the cycle in flight reads feedback */
    bool fed;                                 /* the last cycle finished read feedback */
} stride_dxl_bus;

/* Check the configuration and take the UART and clock (copied). Returns false, leaving the
 * bus OFF, when the configuration is invalid (no servos, bad ID or direction, a model the
 * driver does not know or an operating mode the model lacks, zero baud); *bad_index is the
 * offending servo or -1. */
bool stride_dxl_init(stride_dxl_bus *bus, const stride_dxl_config *cfg, const stride_hal_uart *uart,
                     const stride_hal_clock *clock, int *bad_index);

/* Start (or restart) the boot sequence; torque is switched off on every servo. */
void stride_dxl_boot(stride_dxl_bus *bus);

/* Advance the bus: send, receive, time out, retry, move to the next step. Never blocks.
 * Returns true while a job (boot, cycle, reboot, torque) is in progress. */
bool stride_dxl_poll(stride_dxl_bus *bus);

/* Start one control cycle: goal positions (rad, joint frame, one per configured servo, in
 * configuration order) and efforts (may be NULL: then no effort is written and the servos
 * keep what they hold): goal current in A (joint frame) for current-based position servos,
 * duty -1..1 for PWM servos (Goal PWM, 885 = 100 %), ignored for the others. Returns false
 * and counts an overrun when the bus is still busy with the previous cycle or another job,
 * or when it is not READY / FAULT. Feedback is in the servo status once stride_dxl_poll()
 * reports the cycle done. Servos in a NO_REPLY fault are left out of the reads. A
 * non-finite goal is never sent: that servo keeps its last goal (else its position) and
 * stats.bad_goals counts it; a non-finite effort writes no effort. */
bool stride_dxl_cycle_start(stride_dxl_bus *bus, const float *q_goal, const float *effort_goal);

/* A cycle that writes the goals (and efforts) as stride_dxl_cycle_start does and reads
 * nothing: the servo status keeps the last feedback, no servo's missed count moves (reads
 * are what count them), and stats.write_cycles counts it. For a caller that needs feedback
 * less often than it sends goals (the app reads at its feedback_rate parameter): a read is
 * most of a cycle's bytes and of its work on the board. */
bool stride_dxl_cycle_write(stride_dxl_bus *bus, const float *q_goal, const float *effort_goal);

/* True when the last cycle finished, and it read feedback: the servo status is that cycle's
 * (a servo without its reply has missed > 0). False while a cycle is in flight, and after
 * a write-only cycle. */
bool stride_dxl_fed(const stride_dxl_bus *bus);

/* Queue a torque on/off for every servo (one SYNC_WRITE); done by the next polls. */
void stride_dxl_set_torque(stride_dxl_bus *bus, bool on);

/* Queue a REBOOT of servo index i (clears its hardware error and faults once it answers and
 * is configured again). Returns false for a bad index. Also allowed after a failed boot
 * (a servo that reported a hardware error): the state stays BOOT_FAILED, boot again. */
bool stride_dxl_reboot(stride_dxl_bus *bus, int i);

bool stride_dxl_busy(const stride_dxl_bus *bus);
stride_dxl_state stride_dxl_get_state(const stride_dxl_bus *bus);
const stride_dxl_servo_status *stride_dxl_servo(const stride_dxl_bus *bus, int i);
const stride_dxl_stats *stride_dxl_get_stats(const stride_dxl_bus *bus);
/* Bit i set for every servo index with any fault bit. */
uint32_t stride_dxl_fault_mask(const stride_dxl_bus *bus);
const char *stride_dxl_state_str(stride_dxl_state s);

/* Wire time of n bytes at the bus's baud, us (8N1: 10 bits per byte), rounded up. */
uint32_t stride_dxl_wire_us(uint32_t baud, uint32_t n_bytes);
/* Bytes on the wire of one cycle for this configuration (instructions and replies, no
 * stuffing), efforts written: the figure behind the bus timing budget. */
uint32_t stride_dxl_cycle_bytes(const stride_dxl_config *cfg);

/* Unit conversion (exposed for tests and the host bindings). */
int32_t stride_dxl_joint_to_ticks(const stride_dxl_servo_config *s, float q);
float stride_dxl_ticks_to_joint(const stride_dxl_servo_config *s, int32_t ticks);

#endif
