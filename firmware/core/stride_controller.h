/* stride_controller: one control tick of the robot, board- and link-independent (the
 * paper's frame): the gait generator's pose (nominal plus the corrections of the last tick),
 * the inverse dynamics on it (loads and forces included), the strength check, balance
 * control (micro parameters for the next tick) and comfort control (meta parameters for the
 * next step), compliance compensation of the servo targets. It owns the
 * robot's state machine (booting, idle, standing, walking, stopping, fault) and the safe
 * reactions (stop and hold on host loss, hold on a servo fault, torque off on emergency
 * stop). Commands arrive as function calls; the caller (firmware/app) maps link messages to
 * them and servo feedback in, and sends q_target out. */
#ifndef STRIDE_CONTROLLER_H
#define STRIDE_CONTROLLER_H

#include <stdint.h>
#include "stride_balance.h"
#include "stride_comfort.h"
#include "stride_dynamics.h"
#include "stride_gait.h"
#include "stride_params.h"
#include "stride_strength.h"

/* Same values as the link's Heartbeat.state (docs/protocol.md). */
typedef enum {
    STRIDE_CTL_BOOTING = 0, STRIDE_CTL_IDLE = 1, STRIDE_CTL_STANDING = 2,
    STRIDE_CTL_WALKING = 3, STRIDE_CTL_STOPPING = 4, STRIDE_CTL_FAULT = 5
} stride_ctl_state;

/* Outcome of a command, mapped by the caller onto the link's result codes. */
typedef enum {
    STRIDE_CTL_OK = 0,
    STRIDE_CTL_WRONG_STATE,   /* not possible in the current state (e.g. walking while idle) */
    STRIDE_CTL_REFUSED,       /* the gait refused it: see the footprint status */
    STRIDE_CTL_TORQUE_OFF,    /* the servos are off: turn torque on first */
    STRIDE_CTL_FAULTED,       /* the controller is in FAULT: clear errors first */
    STRIDE_CTL_BAD_INDEX,     /* load/force slot or link out of range */
    STRIDE_CTL_FULL,          /* load/force table full */
    STRIDE_CTL_OVERLOADED     /* a walk refused: the robot with its declared loads needs more than the legs'
                                 servos give (overload_joint: the one that needs the most) */
} stride_ctl_result;

#define STRIDE_CTL_SLOTS 8

/* Error bits, latched until cleared (same values as the link's Heartbeat.errors). */
#define STRIDE_CTL_ERR_ESTOP (1u << 0)
#define STRIDE_CTL_ERR_HOST_LOST (1u << 1)
#define STRIDE_CTL_ERR_SERVO (1u << 2)
#define STRIDE_CTL_ERR_BUS (1u << 3)
#define STRIDE_CTL_ERR_STRENGTH (1u << 4)
#define STRIDE_CTL_ERR_BALANCE (1u << 5)
#define STRIDE_CTL_ERR_OVERRUN (1u << 6)
#define STRIDE_CTL_ERR_IK (1u << 9)
#define STRIDE_CTL_ERR_NUMERIC (1u << 10) /* a non-finite target was caught and held */

#define STRIDE_CTL_COMFORT_META 5 /* meta parameters comfort control sets */

typedef struct {
    const stride_model *m;
    stride_gait_params gp;                  /* the user's parameters (from the link's) */
    stride_gait_params gp_run;              /* what the gait runs on: gp + balance + comfort */
    float comfort_meta[STRIDE_CTL_COMFORT_META]; /* comfort's step length, foot angle, width,
                                               pelvis height, sway, latched when a step begins */
    stride_gait gait;
    stride_gait_out out;
    stride_kin kin;
    stride_dyn dyn;
    stride_payload payload;
    stride_deriv_gen deriv;
    stride_balance bal;
    stride_comfort cf;
    int8_t load_slot[STRIDE_CTL_SLOTS];     /* host slot -> payload load index, -1 free */
    int8_t force_slot[STRIDE_CTL_SLOTS];    /* host slot -> payload force index */
    /* outputs of the tick */
    float q_target[STRIDE_MAX_JOINTS];      /* servo goals, rad, inside the limits */
    float avail_pos[STRIDE_MAX_JOINTS];     /* available torque +q / -q now, N.m */
    float avail_neg[STRIDE_MAX_JOINTS];
    /* the strength check, as the paper's torque panels: a joint violates when the motion's
     * torque (dyn.tau) exceeds what its servo gives at this angle and speed, or the same pose
     * held still (dyn.tau_static) exceeds what it gives at this angle at rest */
    uint8_t violation[STRIDE_MAX_JOINTS];   /* this tick */
    float ratio[STRIDE_MAX_JOINTS];         /* required / available, the larger of the two */
    float excess[STRIDE_MAX_JOINTS];        /* N.m beyond strength, the larger of the two (0 if none) */
    uint8_t n_violations;                   /* joints in violation this tick */
    uint32_t violation_ticks;               /* ticks with any violation since start */
    float worst_ratio;                      /* max ratio[] this tick */
    float overload;                         /* standing: the leg joints' static torque ratio with the
                                               pose held on one foot alone, the single-support
                                               estimate a walk is checked against (again at once
                                               when a load or force changes) */
    int8_t overload_joint;                  /* the leg joint that ratio belongs to, -1 when none */
    float overload_scale;                   /* strength_scale of the last analysed tick */
    float overload_limit;                   /* from the overload_limit parameter */
    /* measured joint angles (servo present positions), for the gait's placement feedback */
    float q_meas[STRIDE_MAX_JOINTS];
    uint8_t meas_valid;
    /* state */
    uint8_t state;                          /* stride_ctl_state */
    uint8_t torque_on;
    uint8_t hold;                           /* 1: targets frozen (fault) */
    uint16_t settle_ticks;                  /* ticks a queued walk has waited for balance to settle */
    uint8_t bal_stale;                      /* 1: a load or force changed since balance last ran */
    uint8_t inertials_stale;                /* 1: dyn's effective inertials (model + loads) need
                                               recomputing: a load came or went */
    uint8_t kin_need[STRIDE_MAX_BODIES];    /* the bodies whose poses the tick computes (stride_dyn_kin_need,
                                               again with inertials_stale) */
    uint16_t errors;                        /* STRIDE_ERR_* style bits, latched */
    uint32_t tick;
    float dt;
    /* sequence numbers of planned footprints: plan k's steps are k*256 + 0, 1, ...; plans
     * start at 256 so they never collide with a host footprint's seq (0..255) */
    uint32_t next_seq;
    uint32_t plan_seq;                      /* base of the last plan accepted */
} stride_controller;

void stride_ctl_init(stride_controller *c, const stride_model *m, const stride_params *p);
/* The servo bus is up (or not): BOOTING -> IDLE. */
void stride_ctl_bus_ready(stride_controller *c);
/* Latch a fault: stop walking, freeze targets at the last safe pose, state FAULT. */
void stride_ctl_fault(stride_controller *c, uint16_t error_bits);
/* Emergency stop: torque off now, FAULT until errors are cleared. */
void stride_ctl_estop(stride_controller *c);
stride_ctl_result stride_ctl_clear_errors(stride_controller *c, uint16_t mask);
stride_ctl_result stride_ctl_torque(stride_controller *c, int on);
stride_ctl_result stride_ctl_posture(stride_controller *c, int stand);
/* Walking requests; *status gets the gait's reason on STRIDE_CTL_REFUSED. */
stride_ctl_result stride_ctl_footprint(stride_controller *c, const stride_footprint *fp, stride_fp_status *status);
stride_ctl_result stride_ctl_walk_to(stride_controller *c, float x, float y, float yaw, stride_fp_status *status);
stride_ctl_result stride_ctl_path(stride_controller *c, const float (*pts)[2], int n, stride_fp_status *status);
stride_ctl_result stride_ctl_velocity(stride_controller *c, float vx, float vy, float wz, stride_fp_status *status);
void stride_ctl_stop(stride_controller *c);
/* Loads and forces by host slot (0..STRIDE_CTL_SLOTS-1); body is a body index. */
stride_ctl_result stride_ctl_load(stride_controller *c, int slot, int attach, int body, float mass, stride_vec3 offset);
stride_ctl_result stride_ctl_force(stride_controller *c, int slot, int set, int body, stride_vec3 force, stride_vec3 point);
/* 1 when the link parameter (stride_param_index) may take this value on this robot: the
 * gait's share is checked against the model's own range (stride_gait_param_range). */
int stride_ctl_param_ok(const stride_controller *c, int index, float value);
/* Parameters changed by the host: copy the gait's share into the gait parameters. */
void stride_ctl_params(stride_controller *c, const stride_params *p);
/* The servos' present positions (rad, joint order) for the next tick; valid 0 when some
 * servo's feedback is missing or stale. Without it the gait runs open loop (no placement
 * feedback). */
void stride_ctl_measured(stride_controller *c, const float *q, int n, int valid);
/* 1 when the next tick uses measured angles (a step lands on it, with placement_corr on):
 * the caller that reads the servos less often than every tick reads them for it. */
int stride_ctl_wants_measured(const stride_controller *c, const stride_params *p);
/* One control tick. */
void stride_ctl_tick(stride_controller *c, const stride_params *p);

#endif
