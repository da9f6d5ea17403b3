/* stride_app: link <-> controller <-> servo bus, one tick at a time (see stride_app.h). */
#include "stride_app.h"
#include <math.h>
#include <string.h>
#include "stride_dxl_robot.h"

_Static_assert(STRIDE_CTL_ERR_ESTOP == STRIDE_ERR_ESTOP && STRIDE_CTL_ERR_HOST_LOST == STRIDE_ERR_HOST_LOST &&
                   STRIDE_CTL_ERR_SERVO == STRIDE_ERR_SERVO && STRIDE_CTL_ERR_BUS == STRIDE_ERR_BUS &&
                   STRIDE_CTL_ERR_STRENGTH == STRIDE_ERR_STRENGTH && STRIDE_CTL_ERR_IK == STRIDE_ERR_IK &&
                   STRIDE_CTL_ERR_NUMERIC == STRIDE_ERR_NUMERIC,
               "controller and link error bits must agree");
_Static_assert((int)STRIDE_CTL_FAULT == (int)STRIDE_STATE_FAULT && (int)STRIDE_CTL_WALKING == (int)STRIDE_STATE_WALKING,
               "controller and link states must agree");

static int param_check(void *ctx, int index, float value)
{
    return stride_ctl_param_ok((const stride_controller *)ctx, index, value);
}

int stride_app_init(stride_app *a, const stride_model *m, uint8_t node, const stride_hal_uart *uart,
                    const stride_hal_clock *clock, uint32_t reply_margin_us, int *bad_servo)
{
    memset(a, 0, sizeof *a);
    a->m = m;
    if (clock) a->clock = *clock;
    stride_params_init(&a->params, m);
    stride_ctl_init(&a->ctl, m, &a->params);
    stride_link_init(&a->link, node, &a->params, (uint8_t)m->n_joints, (uint8_t)m->n_bodies);
    memcpy(a->q_sent, m->rest_q, sizeof(float) * (size_t)m->n_joints);
    a->since_read = UINT16_MAX / 2u; /* the first cycle reads */
    a->link.param_check = param_check;
    a->link.param_ctx = &a->ctl;
    *bad_servo = -1;
    if (uart) {
        stride_dxl_config cfg;
        stride_dxl_config_defaults(&cfg);
        cfg.reply_margin_us = reply_margin_us;
        /* the controller reads the servos' positions and nothing else: velocity and current
         * would be 6 more bytes a servo each tick on the wire (126 for the reference robot) */
        cfg.feedback = STRIDE_DXL_FEEDBACK_POSITION;
        int bad = stride_dxl_config_from_model(&cfg, m);
        if (bad >= 0) {
            *bad_servo = bad;
            return -1;
        }
        if (!stride_dxl_init(&a->bus, &cfg, uart, clock, bad_servo)) return -1;
        stride_dxl_boot(&a->bus);
        a->have_bus = 1;
    } else {
        stride_ctl_bus_ready(&a->ctl);
    }
    return 0;
}

static stride_link_result result_of(stride_ctl_result r, stride_fp_status fp)
{
    switch (r) {
    case STRIDE_CTL_OK: return STRIDE_RESULT_OK;
    case STRIDE_CTL_WRONG_STATE: return STRIDE_RESULT_WRONG_STATE;
    case STRIDE_CTL_TORQUE_OFF: return STRIDE_RESULT_TORQUE_OFF;
    case STRIDE_CTL_FAULTED: return STRIDE_RESULT_FAULT;
    case STRIDE_CTL_BAD_INDEX: return STRIDE_RESULT_BAD_INDEX;
    case STRIDE_CTL_FULL: return STRIDE_RESULT_QUEUE_FULL;
    case STRIDE_CTL_OVERLOADED: return STRIDE_RESULT_OVERLOADED;
    case STRIDE_CTL_REFUSED:
        return fp == STRIDE_FP_QUEUE_FULL ? STRIDE_RESULT_QUEUE_FULL
             : (fp == STRIDE_FP_BAD_NUMBER ? STRIDE_RESULT_OUT_OF_RANGE : STRIDE_RESULT_UNREACHABLE);
    }
    return STRIDE_RESULT_FAULT;
}

/* An overloaded refusal's detail: the leg joint that needs the most (index + 1, low byte;
 * 0 when none) and its torque as a percentage of what its servo gives (high byte, at most
 * 255), so the host can say which servo to relieve. */
static uint16_t overload_detail(const stride_controller *c)
{
    if (c->overload_joint < 0) return 0u;
    float pct = c->overload * 100.0f;
    uint16_t hi = pct >= 255.0f ? 255u : (pct > 0.0f ? (uint16_t)(pct + 0.5f) : 0u);
    return (uint16_t)((hi << 8) | (uint16_t)(c->overload_joint + 1));
}

static int moves(stride_link_cmd_kind k)
{
    return k == STRIDE_CMD_POSTURE || k == STRIDE_CMD_FOOTPRINT || k == STRIDE_CMD_WALK_TO ||
           k == STRIDE_CMD_WALK_VELOCITY || k == STRIDE_CMD_PATH;
}

static void dispatch(stride_app *a, const stride_link_cmd *cmd)
{
    stride_controller *c = &a->ctl;
    stride_ctl_result r = STRIDE_CTL_OK;
    stride_fp_status fp = STRIDE_FP_OK;
    if (a->fault_pending && moves(cmd->kind)) {
        /* a fault is being brought to a stop: no new motion */
        stride_link_ack(&a->link, cmd, STRIDE_RESULT_FAULT, 0);
        return;
    }
    switch (cmd->kind) {
    case STRIDE_CMD_ESTOP:
        /* torque off goes out in this tick's bus slot, instead of the goal write: the tick
         * sees torque_on != bus_torque and sends the torque write without starting a cycle */
        stride_ctl_estop(c);
        break;
    case STRIDE_CMD_STOP: stride_ctl_stop(c); break;
    case STRIDE_CMD_TORQUE: r = stride_ctl_torque(c, cmd->u.torque.enable); break;
    case STRIDE_CMD_CLEAR_ERRORS:
        r = stride_ctl_clear_errors(c, cmd->u.clear_errors.mask);
        if (cmd->u.clear_errors.mask & STRIDE_ERR_HOST_LOST) a->host_lost_latched = 0;
        break;
    case STRIDE_CMD_POSTURE: r = stride_ctl_posture(c, cmd->u.posture.stand); break;
    case STRIDE_CMD_FOOTPRINT: {
        stride_footprint f;
        memset(&f, 0, sizeof f);
        f.seq = cmd->seq;
        f.foot = (int8_t)cmd->u.footprint.foot;
        f.x = cmd->u.footprint.x;
        f.y = cmd->u.footprint.y;
        f.yaw = cmd->u.footprint.heading;
        f.duration = cmd->u.footprint.duration;
        f.clearance = cmd->u.footprint.clearance;
        if (cmd->u.footprint.relative) {
            /* relative to the last planned footprint of the same foot's partner frame: the
             * mid-point of where the feet will be */
            const stride_floor_pose *pl = c->gait.planned;
            float mx = 0.5f * (pl[0].x + pl[1].x), my = 0.5f * (pl[0].y + pl[1].y);
            float yaw = 0.5f * (pl[0].yaw + pl[1].yaw);
            float cx = cosf(yaw), sx = sinf(yaw);
            f.x = mx + cx * cmd->u.footprint.x - sx * cmd->u.footprint.y;
            f.y = my + sx * cmd->u.footprint.x + cx * cmd->u.footprint.y;
            f.yaw = yaw + cmd->u.footprint.heading;
        }
        r = stride_ctl_footprint(c, &f, &fp);
        break;
    }
    case STRIDE_CMD_WALK_TO: {
        float x = cmd->u.walk_to.x, y = cmd->u.walk_to.y, yaw = cmd->u.walk_to.yaw;
        if (cmd->u.walk_to.relative) {
            stride_floor_pose ob = stride_floor_of_pose(&c->out.base);
            stride_floor_pose o = stride_gait_to_user(&c->gait, &ob);
            float cx = cosf(o.yaw), sx = sinf(o.yaw);
            float wx = o.x + cx * x - sx * y, wy = o.y + sx * x + cx * y;
            x = wx;
            y = wy;
            yaw += o.yaw;
        }
        r = stride_ctl_walk_to(c, x, y, yaw, &fp);
        break;
    }
    case STRIDE_CMD_WALK_VELOCITY:
        r = stride_ctl_velocity(c, cmd->u.walk_velocity.vx, cmd->u.walk_velocity.vy, cmd->u.walk_velocity.wz, &fp);
        break;
    case STRIDE_CMD_PATH: {
        static float pts[STRIDE_LINK_MAX_PATH][2];
        int n = cmd->u.path.count;
        for (int i = 0; i < n; i++) {
            pts[i][0] = cmd->u.path.x[i];
            pts[i][1] = cmd->u.path.y[i];
        }
        r = stride_ctl_path(c, (const float (*)[2])pts, n, &fp);
        break;
    }
    case STRIDE_CMD_LOAD:
        r = stride_ctl_load(c, cmd->u.load.slot, cmd->u.load.attach, cmd->u.load.link, cmd->u.load.mass,
                            stride_v3(cmd->u.load.offset[0], cmd->u.load.offset[1], cmd->u.load.offset[2]));
        break;
    case STRIDE_CMD_FORCE:
        r = stride_ctl_force(c, cmd->u.force.slot, cmd->u.force.set, cmd->u.force.link,
                             stride_v3(cmd->u.force.force[0], cmd->u.force.force[1], cmd->u.force.force[2]),
                             stride_v3(cmd->u.force.point[0], cmd->u.force.point[1], cmd->u.force.point[2]));
        break;
    case STRIDE_CMD_NONE: break;
    }
    if (r == STRIDE_CTL_OK &&
        (cmd->kind == STRIDE_CMD_WALK_TO || cmd->kind == STRIDE_CMD_PATH || cmd->kind == STRIDE_CMD_WALK_VELOCITY))
        a->plan_host_seq[(c->plan_seq >> 8) & 15u] = cmd->seq;
    uint16_t detail = r == STRIDE_CTL_REFUSED ? (uint16_t)fp : 0u;
    if (r == STRIDE_CTL_OVERLOADED) detail = overload_detail(c);
    stride_link_ack(&a->link, cmd, result_of(r, fp), detail);
    if (cmd->kind == STRIDE_CMD_ESTOP) stride_link_flush(&a->link, STRIDE_RESULT_FAULT);
}

/* The seq a FootprintDone carries: the host's Footprint seq, or for a planned step the seq
 * of the WalkTo / PathCommit / WalkVelocity that planned it. */
static uint8_t host_seq_of(const stride_app *a, uint32_t seq)
{
    return seq < 256u ? (uint8_t)seq : a->plan_host_seq[(seq >> 8) & 15u];
}

static void send_servo(stride_app *a, int i)
{
    const stride_dxl_servo_status *s = &a->bus.servo[i];
    /* position: the last one received (stale when fault says the servo stopped answering) */
    stride_link_send_servo_status(&a->link, (uint8_t)i, a->bus.cfg.servo[i].id, s->hw_error, NAN, NAN, s->q, s->fault);
}

static void watch_bus(stride_app *a)
{
    if (!a->have_bus) return;
    /* a servo that has just faulted is reported at once (which one and why), not at rate_servo;
     * the faulted ones as a mask first: the usual tick has none new, and looks no further */
    uint32_t faulted = 0;
    for (int i = 0; i < a->bus.cfg.n_servos; i++) faulted |= (uint32_t)(a->bus.servo[i].fault != 0) << i;
    const uint32_t fresh = faulted & ~a->servo_fault_seen;
    a->servo_fault_seen = faulted;
    for (int i = 0; i < a->bus.cfg.n_servos && (fresh >> i); i++)
        if (fresh & (1u << i)) send_servo(a, i);
    stride_dxl_state st = stride_dxl_get_state(&a->bus);
    if (st == STRIDE_DXL_READY) stride_ctl_bus_ready(&a->ctl);
    stride_controller *c = &a->ctl;
    if ((st == STRIDE_DXL_FAULT || st == STRIDE_DXL_BOOT_FAILED) && !a->bus_fault_latched) {
        a->bus_fault_latched = 1;
        uint16_t bits = STRIDE_ERR_BUS;
        for (int i = 0; i < a->bus.cfg.n_servos; i++)
            if (a->bus.servo[i].fault & STRIDE_DXL_FAULT_HARDWARE) bits |= STRIDE_ERR_SERVO;
        if (c->state != STRIDE_CTL_FAULT && c->torque_on && c->gait.mode == STRIDE_GAIT_WALKING) {
            c->errors |= bits;  /* reported now; latched as a fault once the feet are down */
            a->fault_pending = bits;
            a->fault_deadline = a->ticks + (uint32_t)(3.0f * a->params.v[STRIDE_P_STEP_DURATION] / c->dt);
            stride_ctl_stop(c);
        } else {
            stride_ctl_fault(c, bits);
        }
    }
    if (a->fault_pending &&
        (stride_gait_idle(&c->gait) || c->state == STRIDE_CTL_FAULT || (int32_t)(a->ticks - a->fault_deadline) >= 0)) {
        stride_ctl_fault(c, a->fault_pending);
        a->fault_pending = 0;
    }
    if (st == STRIDE_DXL_READY && c->state != STRIDE_CTL_FAULT) a->bus_fault_latched = 0;
}

/* A fault that holds the pose at once (estop, numeric, or a step that could not finish)
 * leaves the step in progress unfinished: the host hears of it as skipped. */
static void report_interrupted_step(stride_app *a)
{
    stride_controller *c = &a->ctl;
    if (c->state != STRIDE_CTL_FAULT) {
        a->fault_step_reported = 0;
        return;
    }
    if (a->fault_step_reported) return;
    a->fault_step_reported = 1;
    const stride_footprint *f = &c->gait.step.fp;
    if (c->hold && c->gait.in_step && f->seq != STRIDE_SEQ_INTERNAL)
        stride_link_send_footprint_done(&a->link, host_seq_of(a, f->seq), (uint8_t)f->foot, 2, f->x, f->y, f->yaw);
}

static void events(stride_app *a)
{
    stride_gait_event ev;
    while (stride_gait_pop_event(&a->ctl.gait, &ev)) {
        if (ev.kind == STRIDE_EV_STEP_DONE) {
            a->step_count++;
            if (ev.seq != STRIDE_SEQ_INTERNAL)
                stride_link_send_footprint_done(&a->link, host_seq_of(a, ev.seq), (uint8_t)ev.foot, 0, ev.achieved.x,
                                                ev.achieved.y, ev.achieved.yaw);
        } else if (ev.kind == STRIDE_EV_REJECTED || ev.kind == STRIDE_EV_CANCELLED) {
            if (ev.seq != STRIDE_SEQ_INTERNAL)
                stride_link_send_footprint_done(&a->link, host_seq_of(a, ev.seq), (uint8_t)ev.foot, 2, ev.requested.x,
                                                ev.requested.y, ev.requested.yaw);
        }
    }
}

static void telemetry(stride_app *a, uint32_t now_ms)
{
    stride_controller *c = &a->ctl;
    stride_link *l = &a->link;
    if (stride_link_due(l, STRIDE_TLM_HEARTBEAT, now_ms)) {
        stride_link_heartbeat hb = {c->state, c->torque_on, c->errors, (uint8_t)(STRIDE_FP_QUEUE_DEPTH - stride_fp_queue_free(&c->gait.queue)),
                                    a->step_count, c->worst_ratio};
        stride_link_send_heartbeat(l, &hb, now_ms);
    }
    if (stride_link_due(l, STRIDE_TLM_BALANCE, now_ms)) {
        for (int s = 0; s < 2; s++) {
            float b[3] = {c->dyn.balance_foot[s].x, c->dyn.balance_foot[s].y, c->dyn.balance_foot[s].z};
            float f[3] = {c->dyn.foot[s].f.x, c->dyn.foot[s].f.y, c->dyn.foot[s].f.z};
            stride_link_send_balance(l, (uint8_t)s, (uint8_t)(((unsigned)c->dyn.support >> s) & 1u), b);
            stride_link_send_reaction(l, (uint8_t)s, f);
        }
        /* balance control's correction, with the balance vectors */
        stride_link_send_balance_corr(l, c->bal.applied_pelvis[0], c->bal.applied_pelvis[1], c->bal.applied_torso[0],
                                      c->bal.applied_torso[1]);
    }
    /* comfort control: the parameters the next step uses, once per finished step */
    if (c->cf.steps_ended != a->comfort_reported) {
        a->comfort_reported = c->cf.steps_ended;
        const stride_gait_params *g = &c->gp_run;
        stride_link_send_comfort(l, (uint16_t)c->out.step_index,
                                 (uint8_t)(c->cf.last_viol_ticks > 255u ? 255u : c->cf.last_viol_ticks),
                                 g->v[STRIDE_GP_STEP_LENGTH], g->v[STRIDE_GP_FOOT_ANGLE], g->v[STRIDE_GP_STEP_WIDTH],
                                 g->v[STRIDE_GP_PELVIS_HEIGHT]);
    }
    if (stride_link_due(l, STRIDE_TLM_TORQUE, now_ms)) {
        for (int j = 0; j < a->m->n_joints; j++) {
            stride_link_send_joint_torque(l, (uint8_t)j, c->dyn.tau[j], c->dyn.tau_static[j], c->ratio[j]);
            stride_link_send_joint_strength(l, (uint8_t)j, c->avail_pos[j], c->avail_neg[j]);
        }
    }
    if (a->have_bus && stride_link_due(l, STRIDE_TLM_SERVO, now_ms)) {
        for (int i = 0; i < a->bus.cfg.n_servos; i++) send_servo(a, i);
    }
    if (stride_link_due(l, STRIDE_TLM_STATS, now_ms)) {
        if (a->have_bus) {
            const stride_dxl_stats *st = stride_dxl_get_stats(&a->bus);
            stride_link_send_bus_stats(l, st->tx_packets, st->rx_packets, st->timeouts, st->crc_errors);
        }
        stride_link_send_link_stats(l);
        stride_link_send_tick_stats(l, a->compute_us, a->compute_max_us, a->overruns);
    }
    /* a violation is reported once per step, as it happens */
    if (c->violation_ticks && a->violation_step != (uint16_t)(a->step_count + 1)) {
        for (int j = 0; j < a->m->n_joints; j++) {
            if (!c->violation[j]) continue;
            stride_link_send_violation(l, (uint8_t)j, (uint16_t)(a->step_count + 1), c->excess[j], 1);
            a->violation_step = (uint16_t)(a->step_count + 1);
        }
    }
}

/* The servos' present positions as the controller's measured joint angles (servo i drives
 * joint i): valid only when the last cycle read them and every servo answered. */
static void measured(stride_app *a)
{
    float q[STRIDE_MAX_JOINTS];
    int n = a->have_bus ? a->bus.cfg.n_servos : 0;
    int valid = n == a->m->n_joints && stride_dxl_get_state(&a->bus) == STRIDE_DXL_READY && stride_dxl_fed(&a->bus);
    for (int i = 0; valid && i < n; i++) {
        const stride_dxl_servo_status *s = &a->bus.servo[i];
        valid = s->valid && s->missed == 0 && s->fault == 0;
        q[i] = s->q;
    }
    stride_ctl_measured(&a->ctl, q, n, valid);
}

/* Whether this tick's cycle reads the servos' feedback as well as writing their goals. The
 * controller closes no loop on it every tick: it reads the measured angles when a step
 * lands (placement feedback), and the host sees them at rate_servo. A read is most of a
 * cycle's bytes and, on the board, some 6,000 instructions (the reply's receive interrupts,
 * its CRC and parsing; docs/performance.md), so it runs at feedback_rate, on the tick before
 * a landing, and every tick while a servo's reply is missing (a silent servo still faults
 * after max_missed_cycles + 1 reads in a row, those then a tick apart). */
static int read_due(const stride_app *a)
{
    const float rate = a->m->gait.control_rate_hz, want = a->params.v[STRIDE_P_FEEDBACK_RATE];
    /* cycles from one read to the next: the control rate over the feedback rate, rounded
     * (0 or 1 at or above the control rate: every cycle) */
    const int every = (int)(rate / want + 0.5f);
    /* a servo that missed a read and is still read (not yet left out as silent) */
    const uint32_t missing = a->bus.missed_mask & a->bus.cycle_mask;
    return (int)a->since_read + 1 >= every || missing != 0u || stride_ctl_wants_measured(&a->ctl, &a->params);
}

/* The last gate before the servos: every target finite and inside its joint's limits. A
 * non-finite one (a bug upstream) must never move a servo: the last good targets are sent
 * again and the controller faults (numeric), holding them. */
static const float *gate_targets(stride_app *a)
{
    stride_controller *c = &a->ctl;
    /* the usual tick: every target inside its limits (so finite too), sent as it is */
    int inside = 1;
    for (int j = 0; j < a->m->n_joints && inside; j++) {
        const float q = c->q_target[j];
        inside = q >= a->m->joints[j].lower && q <= a->m->joints[j].upper;
    }
    if (inside) {
        memcpy(a->q_sent, c->q_target, sizeof(float) * (size_t)a->m->n_joints);
        return a->q_sent;
    }
    int bad = 0;
    for (int j = 0; j < a->m->n_joints; j++) bad |= !isfinite(c->q_target[j]);
    if (bad) {
        a->bad_targets++;
        stride_ctl_fault(c, STRIDE_CTL_ERR_NUMERIC);
        return a->q_sent;
    }
    for (int j = 0; j < a->m->n_joints; j++) {
        const stride_joint *jt = &a->m->joints[j];
        float q = c->q_target[j];
        if (q < jt->lower || q > jt->upper) {
            a->clamped_targets++;
            q = q < jt->lower ? jt->lower : jt->upper;
        }
        a->q_sent[j] = q;
    }
    return a->q_sent;
}

void stride_app_tick(stride_app *a, uint32_t now_ms)
{
    stride_controller *c = &a->ctl;
    uint32_t t0 = a->clock.now_us ? stride_clock_now(&a->clock) : 0u;
    a->ticks++;
    watch_bus(a);
    stride_link_cmd cmd;
    while (stride_link_pop(&a->link, &cmd)) dispatch(a, &cmd);
    /* host watchdog: finish the step, stand, hold; walking resumes only on a new command */
    if (stride_link_host_lost(&a->link, now_ms) && a->link.host_seen) {
        if (!a->host_lost_latched) {
            a->host_lost_latched = 1;
            c->errors |= STRIDE_CTL_ERR_HOST_LOST;
            stride_ctl_stop(c);
        }
    } else if (a->host_lost_latched && a->link.host_seen) {
        a->host_lost_latched = 0;  /* host back: the error bit stays latched until cleared */
    }
    measured(a);
    stride_ctl_tick(c, &a->params);
    events(a);
    report_interrupted_step(a);
    if (a->have_bus) {
        if (c->torque_on != a->bus_torque) {
            stride_dxl_set_torque(&a->bus, c->torque_on != 0);
            a->bus_torque = c->torque_on;
        } else if (stride_dxl_get_state(&a->bus) == STRIDE_DXL_READY || stride_dxl_get_state(&a->bus) == STRIDE_DXL_FAULT) {
            const int read = read_due(a);
            const float *goal = gate_targets(a);
            if (read ? stride_dxl_cycle_start(&a->bus, goal, NULL) : stride_dxl_cycle_write(&a->bus, goal, NULL)) {
                a->cycles_started++;
                a->since_read = read ? 0u : (uint16_t)(a->since_read + 1u);
            } else {
                a->overruns++;
            }
        }
    }
    telemetry(a, now_ms);
    if (a->clock.now_us) {
        a->compute_us = (uint32_t)(stride_clock_now(&a->clock) - t0);
        if (a->compute_us > a->compute_max_us) a->compute_max_us = a->compute_us;
    }
}
