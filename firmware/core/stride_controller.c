/* stride_controller: the per-tick control pipeline and state machine (see the header). */
#include "stride_controller.h"
#include <math.h>
#include <string.h>

/* Link parameter index -> gait parameter id (the gait range-checks against the model). */
static const struct { int8_t link; int8_t gait; } param_map[] = {
    {STRIDE_P_PELVIS_X, STRIDE_GP_PELVIS_X},         {STRIDE_P_PELVIS_Y, STRIDE_GP_PELVIS_Y},
    {STRIDE_P_PELVIS_Z, STRIDE_GP_PELVIS_Z},         {STRIDE_P_PELVIS_ROLL, STRIDE_GP_PELVIS_ROLL},
    {STRIDE_P_PELVIS_PITCH, STRIDE_GP_PELVIS_PITCH}, {STRIDE_P_PELVIS_YAW, STRIDE_GP_PELVIS_YAW},
    {STRIDE_P_TORSO_ROLL, STRIDE_GP_TORSO_ROLL},     {STRIDE_P_TORSO_PITCH, STRIDE_GP_TORSO_PITCH},
    {STRIDE_P_TORSO_YAW, STRIDE_GP_TORSO_YAW},       {STRIDE_P_STEP_LENGTH, STRIDE_GP_STEP_LENGTH},
    {STRIDE_P_FOOT_ANGLE, STRIDE_GP_FOOT_ANGLE},     {STRIDE_P_LATERAL_WIDTH, STRIDE_GP_STEP_WIDTH},
    {STRIDE_P_STEP_DURATION, STRIDE_GP_STEP_DURATION}, {STRIDE_P_DOUBLE_SUPPORT, STRIDE_GP_DOUBLE_SUPPORT},
    {STRIDE_P_FOOT_CLEARANCE, STRIDE_GP_CLEARANCE},  {STRIDE_P_PELVIS_HEIGHT, STRIDE_GP_PELVIS_HEIGHT},
};
#define N_PARAM_MAP (int)(sizeof param_map / sizeof param_map[0])
#define COMP_MAX 0.3f /* rad: the largest compliance correction a target gets */
/* A walk starts from standing only once balance has settled on what the robot carries:
 * the ZMP error it acts on within SETTLE_ERR of the sole's half length (a new load moves it
 * by centimetres, which the first steps could not also absorb), or after SETTLE_MAX_S. */
#define SETTLE_ERR 0.3f
#define SETTLE_MAX_S 3.0f

int stride_ctl_param_ok(const stride_controller *c, int index, float value)
{
    for (int i = 0; i < N_PARAM_MAP; i++) {
        if (param_map[i].link != index) continue;
        float lo, hi;
        stride_gait_param_range(c->m, param_map[i].gait, &lo, &hi);
        return value >= lo && value <= hi;
    }
    return isfinite(value);
}

/* The parameters the gait runs on: the user's, the meta ones as comfort control adapted
 * them (latched by the gait at step boundaries), plus balance control's micro correction. */
static const int8_t comfort_meta[STRIDE_CTL_COMFORT_META] = {STRIDE_GP_STEP_LENGTH, STRIDE_GP_FOOT_ANGLE, STRIDE_GP_STEP_WIDTH,
                                                    STRIDE_GP_PELVIS_HEIGHT, STRIDE_GP_SWAY};

/* Take comfort's values for the meta parameters. Done only when no step is under way or
 * one has just begun: the next step is checked ahead (a few samples a tick) against the
 * parameters in force, and a change late in a step would leave that check unfinished when
 * the step is due, so the gait would have to do it all in one tick. */
static void latch_comfort(stride_controller *c)
{
    stride_gait_params tmp = c->gp;
    stride_comfort_apply(c->m, &c->cf, &c->gp, &tmp);
    for (int i = 0; i < STRIDE_CTL_COMFORT_META; i++) c->comfort_meta[i] = tmp.v[comfort_meta[i]];
}

static void compose_run(stride_controller *c)
{
    c->gp_run = c->gp;
    for (int i = 0; i < STRIDE_CTL_COMFORT_META; i++) c->gp_run.v[comfort_meta[i]] = c->comfort_meta[i];
    /* comfort's trunk lean follows the step being taken (amplitude set at its start) */
    c->gp_run.v[STRIDE_GP_TORSO_ROLL] += stride_comfort_lean(&c->cf, &c->out);
    stride_balance_apply(&c->bal, c->gp_run.v);
}

void stride_ctl_params(stride_controller *c, const stride_params *p)
{
    for (int i = 0; i < N_PARAM_MAP; i++) {
        float v = p->v[param_map[i].link];
        if (c->gp.v[param_map[i].gait] != v) {
            /* outside the model's own range: keep the last accepted value */
            (void)stride_gait_param_set(c->m, &c->gp, param_map[i].gait, v);
        }
    }
    if (c->gait.mode != STRIDE_GAIT_WALKING) latch_comfort(c);
    compose_run(c);
}

static void reset_motion(stride_controller *c)
{
    stride_deriv_gen_init(&c->deriv, c->m->n_joints, c->dt);
}

void stride_ctl_init(stride_controller *c, const stride_model *m, const stride_params *p)
{
    memset(c, 0, sizeof *c);
    c->overload_joint = -1;
    c->m = m;
    c->dt = 1.0f / m->gait.control_rate_hz;
    stride_gait_params_default(m, &c->gp);
    stride_floor_pose origin = {0.0f, 0.0f, 0.0f};
    stride_gait_init(m, &c->gait, &c->gp, &origin);
    stride_balance_init(m, &c->gait, &c->bal);
    stride_comfort_init(m, &c->gait, &c->gp, &c->cf);
    stride_ctl_params(c, p);
    stride_dyn_init(&c->dyn);
    stride_payload_clear(&c->payload);
    c->inertials_stale = 1;
    reset_motion(c);
    for (int i = 0; i < STRIDE_CTL_SLOTS; i++) c->load_slot[i] = c->force_slot[i] = -1;
    memcpy(c->q_target, m->rest_q, sizeof(float) * (size_t)m->n_joints);
    c->next_seq = 256u;
    c->state = STRIDE_CTL_BOOTING;
}

void stride_ctl_bus_ready(stride_controller *c)
{
    if (c->state == STRIDE_CTL_BOOTING) c->state = STRIDE_CTL_IDLE;
}

void stride_ctl_fault(stride_controller *c, uint16_t error_bits)
{
    c->errors |= error_bits;
    if (c->state != STRIDE_CTL_FAULT) {
        stride_gait_stop(&c->gait);
        c->hold = 1;  /* keep the last targets: the servos hold the robot where it is */
        c->state = STRIDE_CTL_FAULT;
    }
}

void stride_ctl_estop(stride_controller *c)
{
    c->torque_on = 0;
    stride_ctl_fault(c, STRIDE_CTL_ERR_ESTOP);
}

/* A load changed: the gait sizes its sideways sway for the loaded body (a backpack on the
 * torso moves with the pelvis, so more of the centre of mass follows it), from the next step
 * it plans; set-up takes the bare body's again after a fault, then this for the loads. */
static void size_sway(stride_controller *c)
{
    stride_dyn_bodies(c->m, &c->payload, &c->dyn);
    stride_gait_measure_com(c->m, &c->gait, &c->gp_run, c->dyn.mass, c->dyn.com);
    stride_comfort_sway_max(&c->cf, c->gait.com_share_bare, c->gait.com_share);
}

stride_ctl_result stride_ctl_clear_errors(stride_controller *c, uint16_t mask)
{
    c->errors &= (uint16_t)~mask;
    if (c->state == STRIDE_CTL_FAULT && c->errors == 0) {
        /* start over from a known pose: at rest, torque as it is */
        stride_floor_pose gen = stride_floor_of_pose(&c->out.base);
        stride_floor_pose origin = stride_gait_to_user(&c->gait, &gen); /* the user's frame carries on */
        stride_balance_reset(&c->bal);
        stride_comfort_reset(&c->cf);
        latch_comfort(c);
        compose_run(c);
        stride_gait_init(c->m, &c->gait, &c->gp_run, &origin);
        size_sway(c);
        c->hold = 0;
        reset_motion(c);
        c->state = STRIDE_CTL_IDLE;
    }
    return STRIDE_CTL_OK;
}

stride_ctl_result stride_ctl_torque(stride_controller *c, int on)
{
    if (on && c->state == STRIDE_CTL_FAULT) return STRIDE_CTL_FAULTED;
    if (on && c->state == STRIDE_CTL_BOOTING) return STRIDE_CTL_WRONG_STATE;
    if (!on && (c->state == STRIDE_CTL_WALKING || c->state == STRIDE_CTL_STOPPING)) return STRIDE_CTL_WRONG_STATE;
    c->torque_on = on ? 1 : 0;
    return STRIDE_CTL_OK;
}

static stride_ctl_result ready_to_move(const stride_controller *c)
{
    if (c->state == STRIDE_CTL_FAULT) return STRIDE_CTL_FAULTED;
    if (c->state == STRIDE_CTL_BOOTING) return STRIDE_CTL_WRONG_STATE;
    if (!c->torque_on) return STRIDE_CTL_TORQUE_OFF;
    return STRIDE_CTL_OK;
}

stride_ctl_result stride_ctl_posture(stride_controller *c, int stand)
{
    stride_ctl_result r = ready_to_move(c);
    if (r != STRIDE_CTL_OK) return r;
    int ok = stand ? stride_gait_stand_up(c->m, &c->gait, &c->gp_run) : stride_gait_sit_down(c->m, &c->gait);
    return ok ? STRIDE_CTL_OK : STRIDE_CTL_WRONG_STATE;
}

static stride_ctl_result walking_allowed(const stride_controller *c)
{
    stride_ctl_result r = ready_to_move(c);
    if (r != STRIDE_CTL_OK) return r;
    uint8_t mode = c->gait.mode;
    if (mode == STRIDE_GAIT_STANDING && c->overload > c->overload_limit) return STRIDE_CTL_OVERLOADED;
    return (mode == STRIDE_GAIT_STANDING || mode == STRIDE_GAIT_WALKING) ? STRIDE_CTL_OK : STRIDE_CTL_WRONG_STATE;
}

/* A new walking request gives comfort control a fresh try (after it stopped a walk). */
static stride_ctl_result rearm(stride_controller *c, stride_ctl_result r)
{
    if (r == STRIDE_CTL_OK) {
        c->cf.gave_up = 0;
        c->cf.stuck_steps = 0;
    }
    return r;
}

static stride_ctl_result from_fp(stride_fp_status s, stride_fp_status *status)
{
    if (status) *status = s;
    return s == STRIDE_FP_OK ? STRIDE_CTL_OK : STRIDE_CTL_REFUSED;
}

stride_ctl_result stride_ctl_footprint(stride_controller *c, const stride_footprint *fp, stride_fp_status *status)
{
    stride_ctl_result r = walking_allowed(c);
    if (r != STRIDE_CTL_OK) return r;
    return rearm(c, from_fp(stride_gait_push(c->m, &c->gait, &c->gp_run, fp), status));
}

stride_ctl_result stride_ctl_walk_to(stride_controller *c, float x, float y, float yaw, stride_fp_status *status)
{
    stride_ctl_result r = walking_allowed(c);
    if (r != STRIDE_CTL_OK) return r;
    stride_floor_pose goal = {x, y, yaw};
    uint32_t seq = c->plan_seq = c->next_seq;
    c->next_seq = c->next_seq + 256u < 256u ? 256u : c->next_seq + 256u;
    return rearm(c, from_fp(stride_gait_walk_to(c->m, &c->gait, &c->gp_run, &goal, seq), status));
}

stride_ctl_result stride_ctl_path(stride_controller *c, const float (*pts)[2], int n, stride_fp_status *status)
{
    stride_ctl_result r = walking_allowed(c);
    if (r != STRIDE_CTL_OK) return r;
    uint32_t seq = c->plan_seq = c->next_seq;
    c->next_seq = c->next_seq + 256u < 256u ? 256u : c->next_seq + 256u;
    return rearm(c, from_fp(stride_gait_follow_path(c->m, &c->gait, &c->gp_run, pts, n, seq), status));
}

stride_ctl_result stride_ctl_velocity(stride_controller *c, float vx, float vy, float wz, stride_fp_status *status)
{
    stride_ctl_result r = walking_allowed(c);
    if (r != STRIDE_CTL_OK) return r;
    uint32_t seq = c->plan_seq = c->next_seq;
    c->next_seq = c->next_seq + 256u < 256u ? 256u : c->next_seq + 256u;
    return rearm(c, from_fp(stride_gait_walk_velocity(c->m, &c->gait, &c->gp_run, vx, vy, wz, seq), status));
}

void stride_ctl_stop(stride_controller *c)
{
    stride_gait_stop(&c->gait);
}

/* Standing: in single support one leg carries all, so the pose held on one foot alone
 * estimates what the first step will need (the largest leg joint's ratio). */
static float leg_overload(const stride_controller *c, int8_t *worst_joint)
{
    float legs = 0.0f;
    *worst_joint = -1;
    for (int side = 0; side < 2; side++) {
        for (int k = 0; k < STRIDE_LEG_DOF; k++) {
            int j = c->m->leg[side][k];
            if (j < 0) continue;
            float ts = c->dyn.tau_static_alone[j];
            float av = ts >= 0.0f ? c->avail_pos[j] : c->avail_neg[j];
            /* against the servos' own strength: strength_scale chooses how comfortably to
             * walk (comfort control), not what the servos can carry */
            float r = av > 1e-6f ? fabsf(ts) / av * c->overload_scale : 0.0f;
            if (r > legs) {
                legs = r;
                *worst_joint = (int8_t)j;
            }
        }
    }
    return legs;
}

/* A load or force changed: estimate again now, on the last tick's pose, so that a walk
 * requested before the next tick is judged with it. */
static void reestimate(stride_controller *c)
{
    c->bal_stale = 1;   /* balance has not seen it yet: no walk begins before it has */
    c->inertials_stale = 1;
    if (c->gait.mode != STRIDE_GAIT_STANDING || c->out.mode != STRIDE_GAIT_STANDING) return;
    stride_kin_forward(c->m, &c->kin); /* every body: a new load or force may be on one the tick left out */
    stride_dyn_bodies(c->m, &c->payload, &c->dyn);
    stride_dyn_rnea(c->m, &c->kin, &c->payload, &c->dyn);
    c->dyn.want_alone = 1;
    stride_dyn_ground(c->m, &c->kin, &c->dyn);
    c->overload = leg_overload(c, &c->overload_joint);
}

stride_ctl_result stride_ctl_load(stride_controller *c, int slot, int attach, int body, float mass, stride_vec3 offset)
{
    if (slot < 0 || slot >= STRIDE_CTL_SLOTS) return STRIDE_CTL_BAD_INDEX;
    if (c->load_slot[slot] >= 0) {
        stride_load_detach(&c->payload, c->load_slot[slot]);
        c->load_slot[slot] = -1;
    }
    stride_ctl_result r = STRIDE_CTL_OK;
    if (attach && (body < 0 || body >= c->m->n_bodies)) {
        r = STRIDE_CTL_BAD_INDEX;
    } else if (attach) {
        int k = stride_load_attach(&c->payload, c->m, body, mass, offset, NULL);
        if (k < 0) r = STRIDE_CTL_FULL;
        else c->load_slot[slot] = (int8_t)k;
    }
    size_sway(c);
    reestimate(c);
    return r;
}

stride_ctl_result stride_ctl_force(stride_controller *c, int slot, int set, int body, stride_vec3 force, stride_vec3 point)
{
    if (slot < 0 || slot >= STRIDE_CTL_SLOTS) return STRIDE_CTL_BAD_INDEX;
    if (c->force_slot[slot] >= 0) {
        stride_force_remove(&c->payload, c->force_slot[slot]);
        c->force_slot[slot] = -1;
    }
    stride_ctl_result r = STRIDE_CTL_OK;
    if (set && (body < 0 || body >= c->m->n_bodies)) {
        r = STRIDE_CTL_BAD_INDEX;
    } else if (set) {
        int k = stride_force_apply(&c->payload, c->m, body, point, force, STRIDE_FORCE_WORLD);
        if (k < 0) r = STRIDE_CTL_FULL;
        else c->force_slot[slot] = (int8_t)k;
    }
    reestimate(c);
    return r;
}

static uint8_t state_of(const stride_controller *c)
{
    switch (c->gait.mode) {
    case STRIDE_GAIT_REST: return STRIDE_CTL_IDLE;
    /* a transition (standing up, finishing the last step, sitting down) reads as STOPPING:
     * moving towards rest, not yet ready for steps */
    case STRIDE_GAIT_STANDING_UP: return STRIDE_CTL_STOPPING;
    /* a walk whose first footprints the planner is still laying down (or that waits for
     * balance to settle on a new load) reads as WALKING: STANDING with an empty queue is then
     * only ever a robot with nothing to do, which is what a host waits for */
    case STRIDE_GAIT_STANDING:
        return stride_path_active(&c->gait.path) && !c->gait.stop_requested ? STRIDE_CTL_WALKING : STRIDE_CTL_STANDING;
    case STRIDE_GAIT_WALKING: return c->gait.stop_requested ? STRIDE_CTL_STOPPING : STRIDE_CTL_WALKING;
    case STRIDE_GAIT_SITTING_DOWN: return STRIDE_CTL_STOPPING;
    default: return STRIDE_CTL_FAULT;
    }
}

/* Inverse dynamics and the strength check of the pose in c->out. */
static void analyse(stride_controller *c, const stride_params *p)
{
    const stride_model *m = c->m;
    c->kin.base = c->out.base;
    memcpy(c->kin.q, c->out.q, sizeof c->kin.q);
    /* only the bodies the stages below read (the arms, say, need only their joints' cos and
     * sin); which they are changes only with the loads and forces */
    if (c->inertials_stale) stride_dyn_kin_need(m, &c->payload, c->kin_need);
    stride_kin_forward_some(m, &c->kin, c->kin_need);
    stride_deriv_gen_push(&c->deriv, &c->kin.base, c->kin.q, c->dyn.qd, c->dyn.qdd, &c->dyn.base);
    switch (c->out.support) {
    case 1: c->dyn.support = STRIDE_SUPPORT_LEFT; break;
    case 2: c->dyn.support = STRIDE_SUPPORT_RIGHT; break;
    default: c->dyn.support = STRIDE_SUPPORT_BOTH; break;
    }
    stride_dyn_plan_soles(m, &c->kin, &c->dyn);
    c->dyn.share_zmp = p->v[STRIDE_P_SHARE_DYNAMIC];
    c->dyn.sole_split = p->v[STRIDE_P_SOLE_SPLIT];
    /* the pose held on one foot alone: read only standing (leg_overload, and re-estimating) */
    c->dyn.want_alone = c->out.mode == STRIDE_GAIT_STANDING;
    if (c->dyn.support == STRIDE_SUPPORT_LEFT) c->dyn.zmp_plan[STRIDE_LEFT] = c->out.zmp;
    if (c->dyn.support == STRIDE_SUPPORT_RIGHT) c->dyn.zmp_plan[STRIDE_RIGHT] = c->out.zmp;
    /* the stages of stride_dyn_tick; the effective inertials change only with the loads */
    if (c->inertials_stale) {
        stride_dyn_bodies(m, &c->payload, &c->dyn);
        c->inertials_stale = 0;
    }
    stride_dyn_rnea(m, &c->kin, &c->payload, &c->dyn);
    stride_dyn_ground(m, &c->kin, &c->dyn);
    stride_dyn_balance(m, &c->kin, &c->dyn);
    float scale = p->v[STRIDE_P_STRENGTH_SCALE];
    /* available torque once per joint, and the check against it (as stride_strength_check):
     * the motion's torque against the strength at this speed, and, as the paper's green bar,
     * the pose held still against the strength at rest. A loaded stance hip that the swing's
     * dynamics relieve only in mid-step violates as held: comfort adapts until the pose
     * could be held, so a slower step (a walk's stopping step) stays inside strength too. */
    int nviol = 0;
    float worst = 0.0f;
    for (int j = 0; j < m->n_joints; j++) {
        const float over = stride_strength_judge(&m->joints[j], c->kin.q[j], c->dyn.qd[j], c->dyn.tau[j],
                                                 &c->dyn.tau_static[j], scale, &c->avail_pos[j], &c->avail_neg[j],
                                                 &c->ratio[j]);
        c->violation[j] = over > 0.0f;
        c->excess[j] = over > 0.0f ? over : 0.0f;
        nviol += c->violation[j];
        if (c->ratio[j] > worst) worst = c->ratio[j];
    }
    c->n_violations = (uint8_t)nviol;
    if (nviol > 0) c->violation_ticks++;
    c->worst_ratio = worst;
    c->overload_scale = scale;
    c->overload = 0.0f;
    c->overload_joint = -1;
    if (c->out.mode == STRIDE_GAIT_STANDING) c->overload = leg_overload(c, &c->overload_joint);
    c->overload_limit = p->v[STRIDE_P_OVERLOAD_LIMIT];
}

/* Balance (micro parameters, next tick) and comfort (meta parameters, next step). */
static void correct(stride_controller *c, const stride_params *p)
{
    uint8_t mode = c->out.mode;
    int moving = mode == STRIDE_GAIT_WALKING || mode == STRIDE_GAIT_STANDING;
    stride_balance_gains bk = {p->v[STRIDE_P_ALPHA], p->v[STRIDE_P_BETA], 0.5f, p->v[STRIDE_P_BALANCE_NOMINAL]};
    stride_balance_update(c->m, &c->bal, &bk, &c->kin, &c->payload, &c->dyn, &c->out, c->dt, moving);
    c->bal_stale = 0;
    stride_comfort_gains ck = {p->v[STRIDE_P_COMFORT_RATE], p->v[STRIDE_P_SWAY_LIMIT]};
    int lateral = 0, hip_roll = 0;
    for (int side = 0; side < 2; side++) {
        int hr = c->m->leg[side][STRIDE_HIP_ROLL], ar = c->m->leg[side][STRIDE_ANKLE_ROLL];
        lateral += (hr >= 0 && c->violation[hr]) + (ar >= 0 && c->violation[ar]);
        if (hr >= 0 && c->violation[hr]) hip_roll |= 1 << side;
    }
    if (stride_comfort_update(&c->cf, &ck, &c->out, c->n_violations - lateral, lateral, hip_roll, c->worst_ratio,
                              c->bal.last_sway, &c->gp)) {
        /* more than the servos can carry even at comfort's limits: stop in double stance */
        c->errors |= STRIDE_CTL_ERR_STRENGTH;
        stride_gait_stop(&c->gait);
    }
    if (c->out.mode != STRIDE_GAIT_WALKING || c->gait.step_tick == 1) latch_comfort(c);
    compose_run(c);
}

void stride_ctl_measured(stride_controller *c, const float *q, int n, int valid)
{
    c->meas_valid = 0;
    if (!valid || !q || n != c->m->n_joints) return;
    memcpy(c->q_meas, q, sizeof(float) * (size_t)n);
    c->meas_valid = 1;
}

int stride_ctl_wants_measured(const stride_controller *c, const stride_params *p)
{
    return !c->hold && c->torque_on && p->v[STRIDE_P_PLACEMENT] > 0.0f && stride_gait_lands_next(&c->gait);
}

/* Placement feedback: the measured joint angles go to the gait, which corrects where the
 * next steps are aimed from the measured landings (parameter placement_corr, 0 = off). The
 * measurement is used once: the caller supplies it again each tick. */
static void place_feedback(stride_controller *c, const stride_params *p)
{
    stride_gait_measured(&c->gait, c->q_meas, c->m->n_joints, c->meas_valid, p->v[STRIDE_P_PLACEMENT]);
    c->meas_valid = 0;
}

/* Hold a walk's first step while balance is still moving the body onto a new load (not
 * with balance control off: nothing would move). */
static void hold_for_balance(stride_controller *c, const stride_params *p)
{
    const stride_balance *b = &c->bal;
    int balancing = p->v[STRIDE_P_ALPHA] > 0.0f || p->v[STRIDE_P_BETA] > 0.0f;
    int standing = balancing && c->gait.mode == STRIDE_GAIT_STANDING && !c->gait.in_step;
    int queued = standing && (c->gait.queue.count > 0 || stride_path_active(&c->gait.path));
    int unsettled = standing && (c->bal_stale || b->settle_err > SETTLE_ERR * b->err_lim) &&
                    c->settle_ticks * c->dt < SETTLE_MAX_S;
    /* the wait is counted from when there is a walk to begin, and starts again for the next */
    if (!queued) c->settle_ticks = 0;
    else if (unsettled) c->settle_ticks++;
    c->gait.hold_start = (int8_t)unsettled;
}

void stride_ctl_tick(stride_controller *c, const stride_params *p)
{
    const stride_model *m = c->m;
    c->tick++;
    stride_ctl_params(c, p);
    if (c->state == STRIDE_CTL_BOOTING) return;
    if (!c->hold && c->torque_on) {
        place_feedback(c, p);
        hold_for_balance(c, p);
        stride_gait_tick(m, &c->gait, &c->gp_run, &c->out);
        if (!stride_all_finite(c->out.q, m->n_joints)) {
            stride_ctl_fault(c, STRIDE_CTL_ERR_NUMERIC);
            return;
        }
        analyse(c, p);
        correct(c, p);
        /* Compliance compensation: a position servo gives torque only through its position
         * error (tau = K (q_goal - q)), so ask for the planned angle plus the torque the
         * inverse dynamics says the joint must give, over its stiffness. Without this the
         * stance hip sags under the body's weight and the swing foot lands early. */
        float comp = p->v[STRIDE_P_COMPLIANCE];
        for (int j = 0; j < m->n_joints; j++) {
            const stride_joint *jt = &m->joints[j];
            float d = comp * c->dyn.tau[j] / jt->stiffness;
            /* clamped, and a NaN (it fails both tests) none: one pair of compares */
            d = d <= COMP_MAX ? (d >= -COMP_MAX ? d : -COMP_MAX) : (d > COMP_MAX ? COMP_MAX : 0.0f);
            float q = c->out.q[j] + d;
            c->q_target[j] = q < jt->lower ? jt->lower : (q > jt->upper ? jt->upper : q);
        }
    } else if (!c->hold && c->tick == 1) {
        /* torque off from boot: describe the rest pose so telemetry has something real */
        stride_gait_tick(m, &c->gait, &c->gp_run, &c->out);
    }
    if (c->state != STRIDE_CTL_FAULT) c->state = state_of(c);
}
