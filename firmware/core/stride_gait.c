/* stride_gait: footprint-driven kinematic locomotion generator (see stride_gait.h). */
#include "stride_gait.h"
#include <math.h>
#include <string.h>

static const float PI_F = 3.14159265358979f;

/* ---------------------------------------------------------------- parameters */

const stride_gait_param_info stride_gait_param_table[STRIDE_GP_COUNT] = {
    {"pelvis_x", "m", STRIDE_GP_KIND_MICRO, "pelvis translation forward (t_pelvis x)"},
    {"pelvis_y", "m", STRIDE_GP_KIND_MICRO, "pelvis translation left (t_pelvis y)"},
    {"pelvis_z", "m", STRIDE_GP_KIND_MICRO, "pelvis translation up (t_pelvis z)"},
    {"pelvis_roll", "rad", STRIDE_GP_KIND_MICRO, "pelvis rotation about x (r_pelvis)"},
    {"pelvis_pitch", "rad", STRIDE_GP_KIND_MICRO, "pelvis rotation about y, + leans forward"},
    {"pelvis_yaw", "rad", STRIDE_GP_KIND_MICRO, "pelvis rotation about z"},
    {"torso_roll", "rad", STRIDE_GP_KIND_MICRO, "torso rotation about x relative to the pelvis (r_torso)"},
    {"torso_pitch", "rad", STRIDE_GP_KIND_MICRO, "torso rotation about y, + bends forward"},
    {"torso_yaw", "rad", STRIDE_GP_KIND_MICRO, "torso rotation about z"},
    {"step_length", "m", STRIDE_GP_KIND_META, "forward distance between the feet after a step"},
    {"foot_angle", "rad", STRIDE_GP_KIND_META, "peak swing-foot pitch (toe-off, then heel-first)"},
    {"step_width", "m", STRIDE_GP_KIND_META, "lateral distance between the sole centres"},
    {"step_duration", "s", STRIDE_GP_KIND_TIMING, "one step, double plus single support"},
    {"double_support", "1", STRIDE_GP_KIND_TIMING, "share of a step with both feet down"},
    {"foot_clearance", "m", STRIDE_GP_KIND_TIMING, "swing-foot lift at mid-swing"},
    {"pelvis_height", "m", STRIDE_GP_KIND_STYLE, "pelvis origin above the soles"},
    {"sway", "1", STRIDE_GP_KIND_STYLE, "lateral sway; 1 puts a point-mass ZMP on the stance sole at mid-step"},
    {"style_pelvis_x", "m", STRIDE_GP_KIND_STYLE, "constant pelvis offset forward (crouch: negative)"},
    {"style_torso_pitch", "rad", STRIDE_GP_KIND_STYLE, "constant torso bend forward"},
    {"torso_flex", "rad", STRIDE_GP_KIND_STYLE, "rhythmic torso flexion amplitude, twice per stride"},
    {"torso_twist", "rad", STRIDE_GP_KIND_STYLE, "rhythmic torso twist amplitude, once per stride"},
};

static float standing_height(const stride_model *m) { return -m->leg_geom[0].sole0.p.z; }

void stride_gait_param_range(const stride_model *m, int id, float *lo, float *hi)
{
    float H = standing_height(m);
    float a = 0.0f, b = 0.0f;
    switch (id) {
    case STRIDE_GP_PELVIS_X: a = -0.06f * H; b = 0.06f * H; break;
    case STRIDE_GP_PELVIS_Y: a = -0.12f * H; b = 0.12f * H; break;
    case STRIDE_GP_PELVIS_Z: a = -0.2f * H; b = 0.1f * H; break;
    case STRIDE_GP_PELVIS_ROLL: case STRIDE_GP_PELVIS_PITCH: case STRIDE_GP_PELVIS_YAW: a = -0.35f; b = 0.35f; break;
    case STRIDE_GP_TORSO_ROLL: case STRIDE_GP_TORSO_PITCH: case STRIDE_GP_TORSO_YAW: a = -0.6f; b = 0.6f; break;
    case STRIDE_GP_STEP_LENGTH: a = 0.0f; b = m->gait.max_step_length; break;
    case STRIDE_GP_FOOT_ANGLE: a = 0.0f; b = 0.5f; break;
    case STRIDE_GP_STEP_WIDTH: {
        /* only here: the gait clamps its micro parameters through this every tick */
        stride_step_limits lim;
        stride_step_limits_from_model(m, &lim);
        a = lim.min_lateral;
        b = lim.max_lateral;
        break;
    }
    case STRIDE_GP_STEP_DURATION: a = stride_maxf(0.2f, 8.0f / m->gait.control_rate_hz); b = 4.0f; break;
    case STRIDE_GP_DOUBLE_SUPPORT: a = 0.05f; b = 0.8f; break;
    case STRIDE_GP_CLEARANCE: a = 0.01f * H; b = 0.3f * H; break;
    case STRIDE_GP_PELVIS_HEIGHT: a = 0.5f * H; b = 0.99f * H; break;
    case STRIDE_GP_SWAY: a = 0.0f; b = 1.5f; break;
    case STRIDE_GP_STYLE_PELVIS_X: a = -0.4f * H; b = 0.4f * H; break;
    case STRIDE_GP_STYLE_TORSO_PITCH: a = -0.3f; b = 0.8f; break;
    case STRIDE_GP_TORSO_FLEX: case STRIDE_GP_TORSO_TWIST: a = 0.0f; b = 0.3f; break;
    default: break;
    }
    *lo = a;
    *hi = b;
}

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

void stride_gait_params_default(const stride_model *m, stride_gait_params *p)
{
    memset(p, 0, sizeof *p);
    const stride_gait_defaults *d = &m->gait;
    p->v[STRIDE_GP_STEP_LENGTH] = d->step_length;
    p->v[STRIDE_GP_FOOT_ANGLE] = 0.1f;
    p->v[STRIDE_GP_STEP_WIDTH] = d->step_width;
    p->v[STRIDE_GP_STEP_DURATION] = d->step_duration;
    p->v[STRIDE_GP_DOUBLE_SUPPORT] = d->double_support;
    p->v[STRIDE_GP_CLEARANCE] = d->foot_clearance;
    p->v[STRIDE_GP_PELVIS_HEIGHT] = d->pelvis_height;
    p->v[STRIDE_GP_SWAY] = 1.0f;
    for (int i = 0; i < STRIDE_GP_COUNT; i++) {
        float lo, hi;
        stride_gait_param_range(m, i, &lo, &hi);
        p->v[i] = clampf(p->v[i], lo, hi);
    }
}

int stride_gait_param_set(const stride_model *m, stride_gait_params *p, int id, float value)
{
    if (id < 0 || id >= STRIDE_GP_COUNT) return -1;
    if (!isfinite(value)) return -2;
    float lo, hi;
    stride_gait_param_range(m, id, &lo, &hi);
    if (value < lo || value > hi) return -3;
    p->v[id] = value;
    return 0;
}

int stride_gait_param_find(const char *name)
{
    for (int i = 0; i < STRIDE_GP_COUNT; i++)
        if (strcmp(stride_gait_param_table[i].name, name) == 0) return i;
    return -1;
}

const char *stride_primitive_name(int p)
{
    static const char *names[STRIDE_PRIM_COUNT] = {"none", "curved_first", "curved_later", "curved_ending", "forward",
                                                   "backward", "lateral_left", "lateral_right", "turn", "settle"};
    return (p >= 0 && p < STRIDE_PRIM_COUNT) ? names[p] : "unknown";
}

/* ---------------------------------------------------------------- small helpers */

static float s5(float x) /* quintic smoothstep: zero velocity and acceleration at both ends */
{
    x = clampf(x, 0.0f, 1.0f);
    return x * x * x * (x * (6.0f * x - 15.0f) + 10.0f);
}

/* A rotation about z (or y, below) written out: the general axis-angle form costs some 30
 * products more, and the swing sole takes two of them a tick (and each step check sample). */
static stride_mat3 rotz(float a)
{
    float s, c;
    stride_sincosf(a, &s, &c);
    const stride_mat3 r = {{c, -s, 0.0f, s, c, 0.0f, 0.0f, 0.0f, 1.0f}};
    return r;
}

static stride_pose floor_to_pose(const stride_floor_pose *f)
{
    stride_pose p = {rotz(f->yaw), {f->x, f->y, 0.0f}};
    return p;
}

static void plan_soles(stride_step_plan *sp)
{
    sp->from_sole = floor_to_pose(&sp->from);
    sp->to_sole = floor_to_pose(&sp->to);
    sp->stance_sole = floor_to_pose(&sp->stance);
}

stride_floor_pose stride_floor_of_pose(const stride_pose *pose)
{
    stride_floor_pose f = {pose->p.x, pose->p.y, stride_atan2f(pose->R.m[3], pose->R.m[0])};
    return f;
}

static stride_floor_pose floor_inv(const stride_floor_pose *a)
{
    stride_floor_pose z = {0.0f, 0.0f, 0.0f};
    return stride_floor_relative(a, &z);
}

/* A user-frame footprint in the generator's frame (xf: see stride_gait.xf). */
static stride_footprint fp_to_gen(const stride_floor_pose *xf, const stride_footprint *f)
{
    stride_footprint r = *f;
    stride_floor_pose u = {f->x, f->y, f->yaw};
    stride_floor_pose gp = stride_floor_compose(xf, &u);
    r.x = gp.x;
    r.y = gp.y;
    r.yaw = gp.yaw;
    return r;
}

stride_floor_pose stride_gait_to_user(const stride_gait *g, const stride_floor_pose *gen)
{
    stride_floor_pose inv = floor_inv(&g->xf);
    return stride_floor_compose(&inv, gen);
}

/* The frame that takes a step exactly as requested relative to its stance foot's own request
 * (no correction): where a corrected target does not pass the checks the planner's did. */
static stride_floor_pose uncorrected_frame(const stride_gait *g, int stance_side, const stride_floor_pose *stance_gen)
{
    stride_floor_pose r = g->req[stance_side];
    if (g->in_step && g->step.primitive != STRIDE_PRIM_SETTLE && g->step.swing == stance_side) {
        r.x = g->step.fp.x; r.y = g->step.fp.y; r.yaw = g->step.fp.yaw;
    }
    stride_floor_pose ir = floor_inv(&r);
    return stride_floor_compose(stance_gen, &ir);
}

#define PLACE_FLAT_COS 0.985f /* cos 10 deg */
#define PLACE_STEP_M 0.004f    /* most a step's target moves for placement, m, */
#define PLACE_STEP_PROP 0.05f  /* plus this share of the swing foot's travel forward */
#define PLACE_STEP_RAD 0.01f   /* and rad */

/* A user-frame footprint aimed in the generator's frame through xf, its reach relative to
 * the stance sole (generator frame) kept inside the step limits: a correction is never what
 * makes a step infeasible (what it cannot take now stays in xf for the next steps). */
static stride_footprint aim(const stride_gait *g, const stride_floor_pose *xf, const stride_footprint *f,
                            const stride_floor_pose *stance)
{
    stride_footprint r = fp_to_gen(xf, f);
    if (xf->x == 0.0f && xf->y == 0.0f && xf->yaw == 0.0f) return r;
    stride_floor_pose t = {r.x, r.y, r.yaw};
    /* at most PLACE_STEP_M (plus PLACE_STEP_PROP of the swing foot's forward travel: a loaded
     * robot's long steps land short by a share of their length) / PLACE_STEP_RAD away from
     * the step as requested relative to its stance foot's request: a large error is taken
     * back over several steps, each close to the step the planner checked */
    stride_floor_pose fb = uncorrected_frame(g, 1 - f->foot, stance);
    stride_floor_pose uf = {f->x, f->y, f->yaw};
    stride_floor_pose u = stride_floor_compose(&fb, &uf);
    stride_floor_pose d = stride_floor_relative(&u, &t);
    float dl = hypotf(d.x, d.y);
    const stride_floor_pose *rs = &g->req[1 - f->foot], *rw = &g->req[f->foot];
    const float reach = (f->x - rw->x) * stride_cosf(rs->yaw) + (f->y - rw->y) * stride_sinf(rs->yaw);
    const float dmax = PLACE_STEP_M + PLACE_STEP_PROP * fabsf(reach);
    if (dl > dmax) {
        d.x *= dmax / dl;
        d.y *= dmax / dl;
    }
    d.yaw = clampf(d.yaw, -PLACE_STEP_RAD, PLACE_STEP_RAD);
    t = stride_floor_compose(&u, &d);
    stride_floor_pose rel = stride_floor_relative(stance, &t);
    const stride_step_limits *l = &g->lim;
    float sgn = f->foot == STRIDE_LEFT ? 1.0f : -1.0f;
    rel.x = clampf(rel.x, -l->max_backward, l->max_forward);
    rel.y = sgn * clampf(sgn * rel.y, 0.0f, l->max_lateral);
    rel.yaw = clampf(rel.yaw, -l->max_turn, l->max_turn);
    t = stride_floor_compose(stance, &rel);
    r.x = t.x;
    r.y = t.y;
    r.yaw = t.yaw;
    return r;
}

/* The frame a step was aimed in: the one that maps its user-frame footprint onto its target
 * (xf, unless aim() moved the target). */
static stride_floor_pose step_frame(const stride_floor_pose *to, const stride_footprint *f)
{
    stride_floor_pose u = {f->x, f->y, f->yaw};
    stride_floor_pose iu = floor_inv(&u);
    return stride_floor_compose(to, &iu);
}

/* `planned` (user frame) from where the generator's feet are. */
static void planned_from_feet(stride_gait *g)
{
    for (int s = 0; s < 2; s++) g->planned[s] = g->req[s] = stride_gait_to_user(g, &g->feet[s]);
}

static void emit(stride_gait *g, int kind, int status, const stride_footprint *fp, int prim,
                 const stride_floor_pose *req, const stride_floor_pose *ach)
{
    if (g->ev_count >= STRIDE_GAIT_EVENT_DEPTH) {
        g->ev_dropped++;
        return;
    }
    stride_gait_event *e = &g->ev[(g->ev_head + g->ev_count) % STRIDE_GAIT_EVENT_DEPTH];
    memset(e, 0, sizeof *e);
    e->kind = (uint8_t)kind;
    e->status = (uint8_t)status;
    e->primitive = (uint8_t)prim;
    e->foot = fp ? fp->foot : -1;
    e->seq = fp ? fp->seq : 0;
    e->step_index = g->steps_done;
    e->tick = g->tick;
    if (req) e->requested = *req;
    else if (fp) { e->requested.x = fp->x; e->requested.y = fp->y; e->requested.yaw = fp->yaw; }
    if (ach) e->achieved = *ach;
    g->ev_count++;
}

void stride_gait_measured(stride_gait *g, const float *q, int n, int valid, float gain)
{
    g->meas_valid = 0;
    g->place_gain = isfinite(gain) ? clampf(gain, 0.0f, 1.0f) : 0.0f;
    if (!valid || !q || n <= 0 || n > STRIDE_MAX_JOINTS) return;
    /* all finite or none taken (q_meas is read only while meas_valid) */
    if (!stride_all_finite(q, n)) return;
    memcpy(g->q_meas, q, sizeof(float) * (size_t)n);
    g->meas_valid = 1;
}

int stride_gait_lands_next(const stride_gait *g)
{
    /* as stride_gait_tick: step_tick counts up to n_ticks, and finish_step measures a
     * swing step's landing */
    return g->in_step && g->step.primitive != STRIDE_PRIM_SETTLE && g->step_tick + 1 >= g->step.n_ticks;
}

int stride_gait_pop_event(stride_gait *g, stride_gait_event *ev)
{
    if (g->ev_count == 0) return 0;
    if (ev) *ev = g->ev[g->ev_head];
    g->ev_head = (uint16_t)((g->ev_head + 1) % STRIDE_GAIT_EVENT_DEPTH);
    g->ev_count--;
    return 1;
}

/* ---------------------------------------------------------------- pose composition */

typedef struct {
    float x, y, yaw, z;   /* pelvis on its nominal path */
    float sx, tp;         /* style: pelvis x offset, torso pitch */
    float flex, twist;    /* rhythmic torso terms */
} pelvis_nom;

/* Base pose and joint targets for a nominal pelvis, micro parameters scaled by `scale`, and
 * the two world sole poses. Returns the first leg IK failure, or STRIDE_IK_OK. */
static stride_ik_status compose(const stride_model *m, const pelvis_nom *pn, const float *micro, float scale,
                                const stride_pose soles[2], float q[STRIDE_MAX_JOINTS], stride_pose *base_out,
                                uint32_t *ik_count)
{
    float roll = scale * micro[STRIDE_GP_PELVIS_ROLL];
    float pitch = scale * micro[STRIDE_GP_PELVIS_PITCH];
    float yaw = pn->yaw + scale * micro[STRIDE_GP_PELVIS_YAW];
    /* torso relative to the pelvis: waist joints where they exist, otherwise the pelvis
     * itself turns (the hips carry it) */
    /* waist order: yaw, roll, pitch; a component the waist carries never reaches the legs, so
     * it is applied whole; one the hips carry is scaled with the pelvis terms */
    const float tm[3] = {micro[STRIDE_GP_TORSO_YAW], micro[STRIDE_GP_TORSO_ROLL], micro[STRIDE_GP_TORSO_PITCH]};
    const float tn[3] = {pn->twist, 0.0f, pn->tp + pn->flex};
    float torso[3];
    float waist_q[STRIDE_WAIST_DOF] = {0, 0, 0};
    for (int k = 0; k < STRIDE_WAIST_DOF; k++) torso[k] = tn[k] + (m->waist[k] >= 0 ? 1.0f : scale) * tm[k];
    for (int k = 0; k < STRIDE_WAIST_DOF; k++) {
        int j = m->waist[k];
        if (j >= 0) {
            waist_q[k] = clampf(torso[k], m->joints[j].lower, m->joints[j].upper);
        } else if (k == STRIDE_WAIST_YAW) {
            yaw += torso[k];
        } else if (k == STRIDE_WAIST_ROLL) {
            roll += torso[k];
        } else {
            pitch += torso[k];
        }
    }
    stride_pose base;
    base.R = stride_m3_rpy(roll, pitch, yaw);
    float c, s;
    stride_sincosf(pn->yaw, &s, &c);
    float ox = pn->sx + scale * micro[STRIDE_GP_PELVIS_X], oy = scale * micro[STRIDE_GP_PELVIS_Y];
    base.p = stride_v3(pn->x + c * ox - s * oy, pn->y + s * ox + c * oy, pn->z + scale * micro[STRIDE_GP_PELVIS_Z]);
    stride_pose inv = stride_pose_inv(&base);
    float leg_q[2][STRIDE_LEG_DOF];
    for (int side = 0; side < 2; side++) {
        stride_pose local = stride_pose_mul(&inv, &soles[side]);
        (*ik_count)++;
        stride_ik_status st = stride_leg_ik(m, side, &local, leg_q[side]);
        if (st != STRIDE_IK_OK) return st;
    }
    /* arms (and anything else) hold their rest pose, inside the limits as the model loader
     * requires; the legs' and the waist's angles are inside them already (the IK answers
     * within the limits, the waist is clamped above) */
    memcpy(q, m->rest_q, sizeof(float) * (size_t)m->n_joints);
    for (int side = 0; side < 2; side++)
        for (int k = 0; k < STRIDE_LEG_DOF; k++) q[m->leg[side][k]] = leg_q[side][k];
    for (int k = 0; k < STRIDE_WAIST_DOF; k++)
        if (m->waist[k] >= 0) q[m->waist[k]] = waist_q[k];
    *base_out = base;
    return STRIDE_IK_OK;
}

/* ---------------------------------------------------------------- step trajectories */

/* Lateral sway profile over a step (1 = the peak, over the stance sole). Inside a walk it is
 * the periodic solution of the linear inverted pendulum with the ZMP held on the stance sole,
 * 1 - cosh(c (2t - 1)) / cosh(c) normalised (c = omega Tb / 2, omega = sqrt(g / z_com)); its
 * sign alternates with the stance side, so position and rate are continuous across steps. A
 * walk's first step (half a base step longer) rises from rest (sin^2) to the peak at
 * mid-swing, then falls as in the walk; the last step mirrors it; a lone step is sin^2. */
enum { SWAY_LONE = 0, SWAY_FIRST, SWAY_LATER, SWAY_ENDING };
#define CHECK_ANY (-2) /* build_plan's last_foot for a check made when a footprint is queued */
static float sway_walk(float u, float c, float ch)
{
    return (1.0f - stride_coshf(c * (2.0f * u - 1.0f)) / ch) / (1.0f - 1.0f / ch);
}

/* c = sway_c, ch = cosh(c): the step plan keeps it */
static float sway_shape(float t, int kind, float c, float ch)
{
    const float h = 0.5f * PI_F;
    switch (kind) {
    case SWAY_LATER: return sway_walk(t, c, ch);
    case SWAY_FIRST: { /* peak at 2/3, then the walk's second half */
        if (t <= 2.0f / 3.0f) { float s = stride_sinf(h * t * 1.5f); return s * s; }
        return sway_walk(0.5f + 1.5f * (t - 2.0f / 3.0f), c, ch);
    }
    case SWAY_ENDING: { /* the walk's first half, peak at 1/3 */
        if (t <= 1.0f / 3.0f) return sway_walk(1.5f * t, c, ch);
        float co = stride_cosf(h * (t - 1.0f / 3.0f) * 1.5f);
        return co * co;
    }
    default: { float s = stride_sinf(PI_F * t); return s * s; }
    }
}

static void eval_pelvis(const stride_step_plan *sp, float phi, pelvis_nom *o)
{
    float t = clampf(phi, 0.0f, 1.0f), t2 = t * t, t3 = t2 * t;
    float h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2, h11 = t3 - t2;
    float P[3];
    for (int k = 0; k < 3; k++) P[k] = h00 * sp->p0[k] + h10 * sp->T * sp->v0[k] + h01 * sp->p1[k] + h11 * sp->T * sp->v1[k];
    float lx, ly; /* -sin, cos: one sincos */
    stride_sincosf(P[2], &lx, &ly);
    lx = -lx;
    float e = (sp->stance.x - P[0]) * lx + (sp->stance.y - P[1]) * ly;
    float b = sp->sway * sway_shape(t, sp->sway_kind, sp->sway_c, sp->sway_ch) * e;
    o->x = P[0] + b * lx;
    o->y = P[1] + b * ly;
    o->yaw = P[2];
    float u = s5(t);
    o->z = sp->z0 + u * (sp->z1 - sp->z0);
    o->sx = sp->sx0 + u * (sp->sx1 - sp->sx0);
    o->tp = sp->tp0 + u * (sp->tp1 - sp->tp0);
    /* (1 - cos(2 pi t)) / 2 = sin(pi t)^2: one sine for the flex and the twist */
    const float spt = stride_sinf(PI_F * t);
    o->flex = sp->flex * spt * spt;
    /* torso turns against the swinging leg; the sign flips every step and sin(pi t) is 0 at
     * both ends, so the twist is continuous with continuous rate across steps */
    o->twist = sp->twist * spt * (sp->swing == STRIDE_RIGHT ? -1.0f : 1.0f);
}

static float swing_phase(const stride_step_plan *sp, float phi)
{
    float ss = 1.0f - sp->ds0 - sp->ds1;
    if (ss <= 0.0f) return 0.0f; /* a settle: no swing at all */
    return clampf((phi - sp->ds0) / ss, 0.0f, 1.0f);
}

static stride_pose eval_swing(const stride_model *m, const stride_step_plan *sp, float phi)
{
    float ps = swing_phase(sp, phi);
    if (ps <= 0.0f) return sp->from_sole;
    if (ps >= 1.0f) return sp->to_sole;
    float u = s5(ps);
    float x = sp->from.x + u * (sp->to.x - sp->from.x);
    float y = sp->from.y + u * (sp->to.y - sp->from.y);
    float yaw = sp->from.yaw + u * stride_wrap_angle(sp->to.yaw - sp->from.yaw);
    float w = ps * (1.0f - ps);
    float z = sp->clearance * 64.0f * w * w * w;
    /* sin and cos of 2 pi ps from those of pi ps (the pivot's), one sincos for both */
    float s1, c1;
    stride_sincosf(PI_F * ps, &s1, &c1);
    const float sth = 2.0f * s1 * c1, cth = 1.0f - 2.0f * s1 * s1;
    float pitch = sp->foot_angle * sth * (1.0f - cth) * (0.5f / 0.649519f);
    /* toe-down early turns about the toe, heel-first late about the heel, so the sole never
     * dips; the pivot slides smoothly from toe to heel so the foot's velocity stays continuous */
    float half = 0.5f * m->sole[(int)sp->swing].length;
    const float px = half * c1;
    float sp_, cp_, sy, cy;
    stride_sincosf(pitch, &sp_, &cp_);
    stride_sincosf(yaw, &sy, &cy);
    /* R = Rz(yaw) Ry(pitch), turned about the pivot (px, 0, 0): the offset is
     * Rz (pivot - Ry pivot), whose y part before Rz is zero */
    const float lx = px - cp_ * px, lz = sp_ * px;
    stride_pose p;
    const stride_mat3 R = {{cy * cp_, -sy, cy * sp_, sy * cp_, cy, sy * sp_, -sp_, 0.0f, cp_}};
    p.R = R;
    p.p = stride_v3(x + cy * lx, y + sy * lx, z + lz);
    return p;
}

static void eval_soles(const stride_model *m, const stride_step_plan *sp, float phi, stride_pose soles[2])
{
    int sw = sp->swing;
    soles[1 - sw] = sp->stance_sole;
    soles[sw] = eval_swing(m, sp, phi);
}

static stride_vec3 eval_zmp(const stride_model *m, const stride_step_plan *sp, float phi)
{
    float c, s;
    stride_sincosf(sp->stance.yaw, &s, &c);
    float a = 0.3f * m->sole[1 - sp->swing].length;
    float k0 = 0.0f, k1 = 0.0f; /* heel -> toe for forward progress */
    switch (sp->primitive) {
    case STRIDE_PRIM_CURVED_FIRST: case STRIDE_PRIM_CURVED_LATER: case STRIDE_PRIM_CURVED_ENDING: case STRIDE_PRIM_FORWARD:
        k0 = -a; k1 = a; break;
    case STRIDE_PRIM_BACKWARD:
        k0 = a; k1 = -a; break;
    default: break;
    }
    float zs[2] = {sp->stance.x + k0 * c, sp->stance.y + k0 * s};
    float ze[2] = {sp->stance.x + k1 * c, sp->stance.y + k1 * s};
    float h0 = sp->ds0, h1 = sp->ds1, x, y;
    if (sp->primitive == STRIDE_PRIM_SETTLE) {
        float u = s5(phi);
        x = sp->p0[0] + u * (sp->p1[0] - sp->p0[0]);
        y = sp->p0[1] + u * (sp->p1[1] - sp->p0[1]);
    } else if (phi < h0) {
        float u = phi / h0;
        x = sp->p0[0] + u * (zs[0] - sp->p0[0]);
        y = sp->p0[1] + u * (zs[1] - sp->p0[1]);
    } else if (phi > 1.0f - h1) {
        float u = (phi - (1.0f - h1)) / h1;
        x = ze[0] + u * (sp->p1[0] - ze[0]);
        y = ze[1] + u * (sp->p1[1] - ze[1]);
    } else {
        float u = swing_phase(sp, phi);
        x = zs[0] + u * (ze[0] - zs[0]);
        y = zs[1] + u * (ze[1] - zs[1]);
    }
    return stride_v3(x, y, 0.0f);
}

/* ---------------------------------------------------------------- step planning */

static int resolve_foot(int foot, int last)
{
    if (foot == STRIDE_FOOT_LEFT || foot == STRIDE_FOOT_RIGHT) return foot;
    if (foot == STRIDE_FOOT_AUTO) return (last == STRIDE_LEFT || last == STRIDE_RIGHT) ? 1 - last : STRIDE_LEFT;
    return -1;
}

static float step_T(const stride_model *m, const stride_gait_params *p, const stride_footprint *fp, int32_t *n_out)
{
    float T = fp && fp->duration > 0.0f ? fp->duration : p->v[STRIDE_GP_STEP_DURATION];
    /* whole ticks: the step ends exactly on a tick, so results never depend on machine speed */
    int32_t n = (int32_t)lroundf(T * m->gait.control_rate_hz);
    if (n < 4) n = 4;
    if (n_out) *n_out = n;
    return (float)n / m->gait.control_rate_hz;
}

static int classify(const stride_model *m, const stride_step_plan *sp, int moving_in, int moving_out)
{
    float c, s;
    stride_sincosf(sp->p0[2], &s, &c);
    float ax = c * (sp->p1[0] - sp->p0[0]) + s * (sp->p1[1] - sp->p0[1]);
    float ay = -s * (sp->p1[0] - sp->p0[0]) + c * (sp->p1[1] - sp->p0[1]);
    float dyaw = fabsf(stride_wrap_angle(sp->to.yaw - sp->from.yaw));
    float eps = 0.075f * m->gait.step_length + 1e-4f; /* half a "small" step, in mid-pose advance */
    int rhythmic = moving_in || moving_out;
    if (fabsf(ax) < eps && fabsf(ay) < eps) {
        if (dyaw > 0.02f) return STRIDE_PRIM_TURN;
        return moving_in ? STRIDE_PRIM_CURVED_ENDING : STRIDE_PRIM_FORWARD;
    }
    if (ax >= fabsf(ay)) {
        if (!rhythmic) return STRIDE_PRIM_FORWARD;
        if (!moving_in) return STRIDE_PRIM_CURVED_FIRST;
        return moving_out ? STRIDE_PRIM_CURVED_LATER : STRIDE_PRIM_CURVED_ENDING;
    }
    if (-ax >= fabsf(ay)) return STRIDE_PRIM_BACKWARD;
    return ay > 0.0f ? STRIDE_PRIM_LATERAL_LEFT : STRIDE_PRIM_LATERAL_RIGHT;
}

static float prim_foot_angle(int prim)
{
    switch (prim) {
    case STRIDE_PRIM_CURVED_FIRST: case STRIDE_PRIM_CURVED_LATER: case STRIDE_PRIM_CURVED_ENDING: return 1.0f;
    case STRIDE_PRIM_FORWARD: return 0.5f; /* "more static": less foot angle change */
    default: return 0.0f;
    }
}

static int prim_rhythmic(int prim)
{
    return prim == STRIDE_PRIM_CURVED_FIRST || prim == STRIDE_PRIM_CURVED_LATER || prim == STRIDE_PRIM_CURVED_ENDING;
}

/* Rate (x, y, per second) of the lateral sway as a step ends: nonzero when it was carried into
 * the next step (first and later steps). */
static void sway_end_rate(const stride_step_plan *sp, float out[2])
{
    out[0] = out[1] = 0.0f;
    if (sp->sway_kind != SWAY_FIRST && sp->sway_kind != SWAY_LATER) return;
    float d = sp->sway_rate1;
    if (sp->sway_kind == SWAY_FIRST) d *= 1.5f;
    float lx, ly; /* -sin, cos: one sincos */
    stride_sincosf(sp->p1[2], &lx, &ly);
    lx = -lx;
    float e = (sp->stance.x - sp->p1[0]) * lx + (sp->stance.y - sp->p1[1]) * ly;
    float r = sp->sway * d * e / sp->T;
    out[0] = r * lx;
    out[1] = r * ly;
}

/* Plan a step of foot `side` from `from` to fp (stance `stance`), starting with the pelvis at
 * pel/vel and the style values `style`; `next` (may be NULL) is the footprint after it. */
static void build_plan(const stride_model *m, const stride_gait *g, const stride_gait_params *p,
                       const stride_footprint *fp, int side,
                       const stride_floor_pose *from, const stride_floor_pose *stance, const float pel[3],
                       const float vel[5], const float style[3], const stride_footprint *next, int next_side,
                       int last_foot, int prim, stride_step_plan *sp)
{
    memset(sp, 0, sizeof *sp);
    sp->fp = *fp;
    sp->fp.foot = (int8_t)side;
    sp->swing = (int8_t)side;
    sp->from = *from;
    sp->stance = *stance;
    sp->to.x = fp->x;
    sp->to.y = fp->y;
    sp->to.yaw = stride_wrap_angle(fp->yaw);
    plan_soles(sp);
    sp->T_base = step_T(m, p, fp, NULL);
    float d = p->v[STRIDE_GP_DOUBLE_SUPPORT];
    int moving_in = fabsf(vel[0]) + fabsf(vel[1]) + fabsf(vel[2]) + fabsf(vel[3]) + fabsf(vel[4]) > 1e-6f;
    int moving_out = next && next_side >= 0;
    /* sway carried through the boundary only while the stance side alternates */
    int sway_in = moving_in && last_foot == 1 - side;
    int sway_out = moving_out && next_side == 1 - side;
    sp->sway_kind = (uint8_t)(sway_in ? (sway_out ? SWAY_LATER : SWAY_ENDING) : (sway_out ? SWAY_FIRST : SWAY_LONE));
    /* the check of a footprint when it is queued (last_foot == CHECK_ANY) cannot know how the
     * walk will lead into it: it takes the walk's timing with the larger of the walk's and a
     * lone step's sway, so the step found feasible then stays feasible when it is due */
    int any = last_foot == CHECK_ANY;
    if (any) sp->sway_kind = SWAY_LATER;
    /* a step starting (ending) the sway gets half a base step more double support before
     * (after) its swing: the weight shift onto (off) the stance foot */
    float pre = (sway_in || any) ? 0.0f : 0.5f, post = (sway_out || any) ? 0.0f : 0.5f;
    float Tb = sp->T_base, Tt = Tb * (1.0f + pre + post);
    sp->n_ticks = (int32_t)lroundf(Tt * m->gait.control_rate_hz);
    sp->T = (float)sp->n_ticks / m->gait.control_rate_hz;
    sp->ds0 = (pre + 0.5f * d) * Tb / sp->T;
    sp->ds1 = (post + 0.5f * d) * Tb / sp->T;
    sp->clearance = fp->clearance > 0.0f ? fp->clearance : p->v[STRIDE_GP_CLEARANCE];
    for (int k = 0; k < 3; k++) {
        sp->p0[k] = pel[k];
        sp->v0[k] = vel[k];
    }
    if (!sway_in) { /* the previous step's sway rate, not carried by this step's sway: by the pelvis path */
        sp->v0[0] += vel[3];
        sp->v0[1] += vel[4];
    }
    stride_floor_pose m1 = stride_floor_mid(stance, &sp->to);
    sp->p1[0] = m1.x;
    sp->p1[1] = m1.y;
    sp->p1[2] = pel[2] + stride_wrap_angle(m1.yaw - pel[2]);
    if (moving_out) {
        /* Catmull-Rom rate through this step's end: continuous pelvis velocity into the next */
        stride_floor_pose nt = {next->x, next->y, next->yaw};
        const stride_floor_pose *other = next_side == side ? stance : &sp->to;
        stride_floor_pose m2 = stride_floor_mid(other, &nt);
        float T2 = step_T(m, p, next, NULL);
        float m2yaw = sp->p1[2] + stride_wrap_angle(m2.yaw - sp->p1[2]);
        sp->v1[0] = (m2.x - pel[0]) / (sp->T + T2);
        sp->v1[1] = (m2.y - pel[1]) / (sp->T + T2);
        sp->v1[2] = (m2yaw - pel[2]) / (sp->T + T2);
    }
    sp->primitive = (uint8_t)(prim != STRIDE_PRIM_NONE ? prim : classify(m, sp, moving_in, moving_out));
    sp->foot_angle = p->v[STRIDE_GP_FOOT_ANGLE] * prim_foot_angle(sp->primitive);
    sp->z0 = style[0]; sp->z1 = p->v[STRIDE_GP_PELVIS_HEIGHT];
    sp->sx0 = style[1]; sp->sx1 = p->v[STRIDE_GP_STYLE_PELVIS_X];
    sp->tp0 = style[2]; sp->tp1 = p->v[STRIDE_GP_STYLE_TORSO_PITCH];
    /* amplitude: with sway = 1 the whole body's centre of mass, as a point mass (linear inverted
     * pendulum, zmp = y - z / g * y''), keeps the ZMP on the stance sole's centre through a walk's
     * step; a lone step's sin^2 puts it there at its peak. The centre of mass moves com_share of
     * the pelvis's sideways motion (the feet stay) and stands com_height high: both found for
     * this model at set-up. */
    float zc = stride_maxf(g->com_height + (sp->z1 - g->com_ref_pelvis), 0.05f * g->H);
    sp->sway_c = 0.5f * Tb * sqrtf(9.81f / zc);
    sp->sway_ch = stride_coshf(sp->sway_c);
    sp->sway_rate1 = sp->sway_kind == SWAY_FIRST || sp->sway_kind == SWAY_LATER
                         ? -2.0f * sp->sway_c * sinhf(sp->sway_c) / sp->sway_ch / (1.0f - 1.0f / sp->sway_ch)
                         : 0.0f; /* d sway_walk / du at u = 1 */
    float amp_lone = 1.0f / (1.0f + 0.5f * PI_F * PI_F * zc / (9.81f * Tb * Tb));
    float amp_walk = 1.0f - 1.0f / sp->sway_ch;
    float amp = any ? stride_maxf(amp_lone, amp_walk) : (sp->sway_kind == SWAY_LONE ? amp_lone : amp_walk);
    sp->sway = p->v[STRIDE_GP_SWAY] * amp / g->com_share;
    if (prim_rhythmic(sp->primitive)) {
        sp->flex = p->v[STRIDE_GP_TORSO_FLEX];
        sp->twist = p->v[STRIDE_GP_TORSO_TWIST];
    }
    sway_end_rate(sp, sp->v_end); /* once a plan: the next step's inputs read it every tick */
}

/* Pelvis comes to rest over both (planted) feet: no foot moves. */
static void build_settle(const stride_model *m, const stride_gait *g, const stride_gait_params *p, stride_step_plan *sp)
{
    memset(sp, 0, sizeof *sp);
    int sw = g->last_foot == STRIDE_LEFT ? STRIDE_RIGHT : STRIDE_LEFT;
    sp->swing = (int8_t)sw;
    sp->from = sp->to = g->feet[sw];
    sp->stance = g->feet[1 - sw];
    plan_soles(sp);
    sp->fp.seq = STRIDE_SEQ_INTERNAL;
    sp->fp.foot = (int8_t)sw;
    sp->fp.x = sp->to.x; sp->fp.y = sp->to.y; sp->fp.yaw = sp->to.yaw;
    int32_t n = (int32_t)lroundf(0.5f * p->v[STRIDE_GP_STEP_DURATION] * m->gait.control_rate_hz);
    sp->n_ticks = n < 4 ? 4 : n;
    sp->T = (float)sp->n_ticks / m->gait.control_rate_hz;
    sp->ds0 = 1.0f;
    sp->ds1 = 0.0f;
    sp->primitive = STRIDE_PRIM_SETTLE;
    sp->xf = g->xf;
    stride_floor_pose mid = stride_floor_mid(&g->feet[0], &g->feet[1]);
    for (int k = 0; k < 3; k++) {
        sp->p0[k] = g->pel[k];
        sp->v0[k] = g->vel[k];
    }
    sp->v0[0] += g->vel[3]; /* the sway's rate, brought to rest by the pelvis path */
    sp->v0[1] += g->vel[4];
    sp->p1[0] = mid.x; sp->p1[1] = mid.y;
    sp->p1[2] = g->pel[2] + stride_wrap_angle(mid.yaw - g->pel[2]);
    sp->z0 = g->style[0]; sp->z1 = p->v[STRIDE_GP_PELVIS_HEIGHT];
    sp->sx0 = g->style[1]; sp->sx1 = p->v[STRIDE_GP_STYLE_PELVIS_X];
    sp->tp0 = g->style[2]; sp->tp1 = p->v[STRIDE_GP_STYLE_TORSO_PITCH];
    sway_end_rate(sp, sp->v_end);
}

static const float ZERO_MICRO[STRIDE_GP_COUNT];

/* Sample the planned step through the leg IK with the micro parameters at zero. Also
 * estimates the largest joint speed over its limit (ratio) from the samples. */
static stride_fp_status check_plan(const stride_model *m, const stride_step_plan *sp, float *speed_ratio,
                                   uint32_t *ik_count)
{
    float prev[STRIDE_MAX_JOINTS], ratio = 0.0f;
    float dt = sp->T / (float)STRIDE_GAIT_CHECK_SAMPLES;
    for (int i = 0; i <= STRIDE_GAIT_CHECK_SAMPLES; i++) {
        float phi = (float)i / (float)STRIDE_GAIT_CHECK_SAMPLES;
        pelvis_nom pn;
        stride_pose soles[2], base;
        float q[STRIDE_MAX_JOINTS];
        eval_pelvis(sp, phi, &pn);
        eval_soles(m, sp, phi, soles);
        stride_ik_status st = compose(m, &pn, ZERO_MICRO, 0.0f, soles, q, &base, ik_count);
        if (st == STRIDE_IK_LIMITS) return STRIDE_FP_LIMITS;
        if (st != STRIDE_IK_OK) return STRIDE_FP_UNREACHABLE;
        if (i > 0) {
            for (int side = 0; side < 2; side++)
                for (int k = 0; k < STRIDE_LEG_DOF; k++) {
                    int j = m->leg[side][k];
                    float v = m->joints[j].vel_limit > 0.0f ? m->joints[j].vel_limit : 1e9f;
                    float r = fabsf(q[j] - prev[j]) / (dt * v);
                    if (r > ratio) ratio = r;
                }
        }
        memcpy(prev, q, sizeof(float) * (size_t)m->n_joints);
    }
    if (speed_ratio) *speed_ratio = ratio;
    return STRIDE_FP_OK;
}

static stride_fp_status check_step_counted(const stride_model *m, const stride_gait *g, const stride_gait_params *p,
                                           int side, const stride_floor_pose *stance, const stride_floor_pose *from,
                                           const stride_footprint *to, uint32_t *ik_count)
{
    if (side != STRIDE_LEFT && side != STRIDE_RIGHT) return STRIDE_FP_BAD_NUMBER;
    stride_floor_pose t = {to->x, to->y, to->yaw};
    stride_step_limits lim = g->lim;
    stride_fp_status st = stride_footprint_check(m, &lim, side, stance, from, &t);
    if (st != STRIDE_FP_OK) return st;
    stride_floor_pose mid = stride_floor_mid(from, stance);
    float pel[3] = {mid.x, mid.y, mid.yaw}, vel[5] = {0, 0, 0, 0, 0};
    float style[3] = {p->v[STRIDE_GP_PELVIS_HEIGHT], p->v[STRIDE_GP_STYLE_PELVIS_X], p->v[STRIDE_GP_STYLE_TORSO_PITCH]};
    stride_step_plan sp;
    build_plan(m, g, p, to, side, from, stance, pel, vel, style, NULL, -1, CHECK_ANY, STRIDE_PRIM_NONE, &sp);
    return check_plan(m, &sp, NULL, ik_count);
}

stride_fp_status stride_gait_check_step(const stride_model *m, const stride_gait *g, const stride_gait_params *p,
                                        int side, const stride_floor_pose *stance, const stride_floor_pose *from,
                                        const stride_footprint *to)
{
    uint32_t n = 0;
    return check_step_counted(m, g, p, side, stance, from, to, &n);
}

/* ---------------------------------------------------------------- set-up and requests */

static void standing_nom(const stride_gait *g, pelvis_nom *pn)
{
    stride_floor_pose mid = stride_floor_mid(&g->feet[0], &g->feet[1]);
    memset(pn, 0, sizeof *pn);
    pn->x = mid.x;
    pn->y = mid.y;
    pn->yaw = g->pel[2] + stride_wrap_angle(mid.yaw - g->pel[2]);
    pn->z = g->style[0];
    pn->sx = g->style[1];
    pn->tp = g->style[2];
}

/* Base pose that puts the soles of joint pose q on the floor about `origin`. */
static stride_pose anchor_base(const stride_model *m, const float *q, const stride_floor_pose *origin)
{
    float ql[STRIDE_LEG_DOF], qr[STRIDE_LEG_DOF];
    for (int k = 0; k < STRIDE_LEG_DOF; k++) {
        ql[k] = q[m->leg[0][k]];
        qr[k] = q[m->leg[1][k]];
    }
    stride_pose sl = stride_leg_fk(m, STRIDE_LEFT, ql), sr = stride_leg_fk(m, STRIDE_RIGHT, qr);
    float yl = stride_atan2f(sl.R.m[3], sl.R.m[0]), yr = stride_atan2f(sr.R.m[3], sr.R.m[0]);
    stride_mat3 Rz = rotz(origin->yaw - 0.5f * stride_wrap_angle(yr - yl));
    stride_mat3 Rt = stride_m3_transpose(&sl.R);
    stride_pose base;
    base.R = stride_m3_mul(&Rz, &Rt); /* left sole level */
    stride_vec3 mid = stride_v3_scale(stride_v3_add(sl.p, sr.p), 0.5f);
    stride_vec3 wm = stride_m3_apply(&base.R, mid);
    base.p = stride_v3(origin->x - wm.x, origin->y - wm.y, -wm.z);
    return base;
}


static void reset_common(const stride_model *m, stride_gait *g, const stride_gait_params *p, const stride_floor_pose *origin)
{
    memset(g, 0, sizeof *g);
    stride_step_limits_from_model(m, &g->lim);
    g->H = standing_height(m);
    /* the micro parameters are clamped every tick: their ranges (the model's) looked up once */
    for (int i = 0; i < STRIDE_GP_N_MICRO; i++) stride_gait_param_range(m, i, &g->micro_lo[i], &g->micro_hi[i]);
    g->origin = *origin;
    g->origin.yaw = stride_wrap_angle(origin->yaw);
    g->last_foot = g->planned_last_foot = -1;
    stride_fp_queue_clear(&g->queue);
    stride_path_clear(&g->path);
    g->style[0] = p->v[STRIDE_GP_PELVIS_HEIGHT];
    g->style[1] = p->v[STRIDE_GP_STYLE_PELVIS_X];
    g->style[2] = p->v[STRIDE_GP_STYLE_TORSO_PITCH];
    g->pel[0] = g->origin.x;
    g->pel[1] = g->origin.y;
    g->pel[2] = g->origin.yaw;
    g->micro_share = 1.0f;
    stride_gait_measure_com(m, g, p, NULL, NULL);
}

static void standing_feet(const stride_gait *g, const stride_gait_params *p, stride_floor_pose feet[2])
{
    float w = stride_maxf(p->v[STRIDE_GP_STEP_WIDTH], g->lim.min_lateral);
    for (int s = 0; s < 2; s++) {
        stride_floor_pose off = {0.0f, (s == STRIDE_LEFT ? 0.5f : -0.5f) * w, 0.0f};
        feet[s] = stride_floor_compose(&g->origin, &off);
    }
}

/* How this model's centre of mass follows the pelvis sideways with the feet planted, and how
 * high it is, from two standing poses: the sway is sized from them. */
void stride_gait_measure_com(const stride_model *m, stride_gait *g, const stride_gait_params *p, const float *mass,
                             const stride_vec3 *com)
{
    stride_floor_pose feet[2];
    standing_feet(g, p, feet);
    stride_pose soles[2] = {floor_to_pose(&feet[0]), floor_to_pose(&feet[1])};
    stride_floor_pose mid = stride_floor_mid(&feet[0], &feet[1]);
    pelvis_nom pn;
    memset(&pn, 0, sizeof pn);
    pn.x = mid.x; pn.y = mid.y; pn.yaw = mid.yaw;
    pn.z = p->v[STRIDE_GP_PELVIS_HEIGHT];
    pn.sx = p->v[STRIDE_GP_STYLE_PELVIS_X];
    pn.tp = p->v[STRIDE_GP_STYLE_TORSO_PITCH];
    if (!mass) {   /* what the sway uses if the poses cannot be composed */
        g->com_share = g->com_share_bare = 1.0f;
        g->com_height = g->com_ref_pelvis = pn.z;
    }
    float delta = 0.25f * stride_maxf(p->v[STRIDE_GP_STEP_WIDTH], g->lim.min_lateral);
    stride_kin kin;
    stride_vec3 c[2];
    for (int i = 0; i < 2; i++) {
        pelvis_nom q = pn;
        q.x -= stride_sinf(mid.yaw) * delta * (float)i;
        q.y += stride_cosf(mid.yaw) * delta * (float)i;
        if (compose(m, &q, ZERO_MICRO, 0.0f, soles, kin.q, &kin.base, &g->ik_solves) != STRIDE_IK_OK) return;
        stride_kin_forward(m, &kin);
        if (!(stride_kin_com_of(m, &kin, mass, com, &c[i]) > 0.0f)) return;
    }
    float share = (-(c[1].x - c[0].x) * stride_sinf(mid.yaw) + (c[1].y - c[0].y) * stride_cosf(mid.yaw)) / delta;
    g->com_share = clampf(share, 0.2f, 1.5f);
    if (!mass) {
        g->com_share_bare = g->com_share;
        g->com_height = c[0].z;
    }
}

void stride_gait_init(const stride_model *m, stride_gait *g, const stride_gait_params *p, const stride_floor_pose *origin)
{
    reset_common(m, g, p, origin);
    g->mode = STRIDE_GAIT_REST;
    memcpy(g->q, m->rest_q, sizeof(float) * (size_t)m->n_joints);
    g->base = anchor_base(m, g->q, &g->origin);
    for (int s = 0; s < 2; s++) {
        float q6[STRIDE_LEG_DOF];
        for (int k = 0; k < STRIDE_LEG_DOF; k++) q6[k] = g->q[m->leg[s][k]];
        stride_pose local = stride_leg_fk(m, s, q6);
        stride_pose w = stride_pose_mul(&g->base, &local);
        g->feet[s] = stride_floor_of_pose(&w);
    }
    planned_from_feet(g);
}

/* Standing pose for the current feet and params; 0 when the IK cannot reach it. */
static int standing_pose(const stride_model *m, stride_gait *g, const stride_gait_params *p, float scale,
                         float q[STRIDE_MAX_JOINTS], stride_pose *base)
{
    pelvis_nom pn;
    standing_nom(g, &pn);
    stride_pose soles[2] = {floor_to_pose(&g->feet[0]), floor_to_pose(&g->feet[1])};
    return compose(m, &pn, p->v, scale, soles, q, base, &g->ik_solves) == STRIDE_IK_OK;
}

void stride_gait_init_standing(const stride_model *m, stride_gait *g, const stride_gait_params *p,
                               const stride_floor_pose *origin)
{
    reset_common(m, g, p, origin);
    g->mode = STRIDE_GAIT_STANDING;
    standing_feet(g, p, g->feet);
    planned_from_feet(g);
    memcpy(g->q, m->rest_q, sizeof(float) * (size_t)m->n_joints);
    if (!standing_pose(m, g, p, 1.0f, g->q, &g->base)) standing_pose(m, g, p, 0.0f, g->q, &g->base);
}

static int32_t transition_ticks(const stride_model *m, const float *a, const float *b)
{
    /* a quintic's peak rate is 1.875 x the mean: keep it under a third of each joint's limit */
    float T = 1.0f;
    for (int j = 0; j < m->n_joints; j++) {
        float v = m->joints[j].vel_limit > 0.0f ? m->joints[j].vel_limit : 1.0f;
        float t = 1.875f * fabsf(b[j] - a[j]) / (0.33f * v);
        if (t > T) T = t;
    }
    return (int32_t)ceilf(T * m->gait.control_rate_hz);
}

int stride_gait_stand_up(const stride_model *m, stride_gait *g, const stride_gait_params *p)
{
    if (g->mode != STRIDE_GAIT_REST) return 0;
    stride_floor_pose rest_feet[2] = {g->feet[0], g->feet[1]};
    g->origin = stride_floor_mid(&rest_feet[0], &rest_feet[1]);
    standing_feet(g, p, g->feet);
    float q[STRIDE_MAX_JOINTS];
    stride_pose base;
    g->style[0] = p->v[STRIDE_GP_PELVIS_HEIGHT];
    g->style[1] = p->v[STRIDE_GP_STYLE_PELVIS_X];
    g->style[2] = p->v[STRIDE_GP_STYLE_TORSO_PITCH];
    if (!standing_pose(m, g, p, 0.0f, q, &base)) {
        g->feet[0] = rest_feet[0];
        g->feet[1] = rest_feet[1];
        return 0;
    }
    planned_from_feet(g);
    memcpy(g->tr_from, g->q, sizeof g->tr_from);
    g->tr_ticks = transition_ticks(m, g->tr_from, q);
    g->tr_tick = 0;
    g->pel[0] = g->origin.x; g->pel[1] = g->origin.y; g->pel[2] = g->origin.yaw;
    g->mode = STRIDE_GAIT_STANDING_UP;
    return 1;
}

int stride_gait_sit_down(const stride_model *m, stride_gait *g)
{
    if (g->mode != STRIDE_GAIT_STANDING || g->queue.count > 0 || stride_path_active(&g->path)) return 0;
    float rest[STRIDE_MAX_JOINTS];
    memcpy(rest, m->rest_q, sizeof(float) * (size_t)m->n_joints);
    memcpy(g->tr_from, g->q, sizeof g->tr_from);
    g->tr_ticks = transition_ticks(m, g->tr_from, rest);
    g->tr_tick = 0;
    g->origin = stride_floor_mid(&g->feet[0], &g->feet[1]);
    g->mode = STRIDE_GAIT_SITTING_DOWN;
    return 1;
}

static int can_take_steps(const stride_gait *g)
{
    return g->mode == STRIDE_GAIT_STANDING || g->mode == STRIDE_GAIT_WALKING;
}

static stride_fp_status check_durations(const stride_model *m, const stride_footprint *fp)
{
    float lo, hi;
    if (!isfinite(fp->duration) || !isfinite(fp->clearance)) return STRIDE_FP_BAD_NUMBER;
    stride_gait_param_range(m, STRIDE_GP_STEP_DURATION, &lo, &hi);
    if (fp->duration != 0.0f && (fp->duration < lo || fp->duration > hi)) return STRIDE_FP_BAD_NUMBER;
    stride_gait_param_range(m, STRIDE_GP_CLEARANCE, &lo, &hi);
    if (fp->clearance != 0.0f && (fp->clearance < lo || fp->clearance > hi)) return STRIDE_FP_BAD_NUMBER;
    return STRIDE_FP_OK;
}

/* Check against where the feet will be and append; the queue is untouched on refusal. */
static stride_fp_status accept(const stride_model *m, stride_gait *g, const stride_gait_params *p, const stride_footprint *fp)
{
    if (!can_take_steps(g) || g->stop_requested) return STRIDE_FP_NOT_WALKING;
    if (stride_fp_queue_free(&g->queue) <= 0) return STRIDE_FP_QUEUE_FULL;
    int side = resolve_foot(fp->foot, g->planned_last_foot);
    if (side < 0) return STRIDE_FP_BAD_NUMBER;
    stride_fp_status st = check_durations(m, fp);
    if (st != STRIDE_FP_OK) return st;
    st = check_step_counted(m, g, p, side, &g->planned[1 - side], &g->planned[side], fp, &g->ik_solves);
    if (st != STRIDE_FP_OK) return st;
    stride_footprint f = *fp;
    f.foot = (int8_t)side;
    f.yaw = stride_wrap_angle(f.yaw);
    stride_fp_queue_push(&g->queue, &f);
    g->planned[side].x = f.x;
    g->planned[side].y = f.y;
    g->planned[side].yaw = f.yaw;
    g->planned_last_foot = (int8_t)side;
    return STRIDE_FP_OK;
}

stride_fp_status stride_gait_push(const stride_model *m, stride_gait *g, const stride_gait_params *p, const stride_footprint *fp)
{
    return accept(m, g, p, fp);
}

static stride_floor_pose planned_mid(const stride_gait *g) { return stride_floor_mid(&g->planned[0], &g->planned[1]); }

stride_fp_status stride_gait_walk_to(const stride_model *m, stride_gait *g, const stride_gait_params *p,
                                     const stride_floor_pose *goal, uint32_t seq_base)
{
    (void)m;
    if (!can_take_steps(g) || g->stop_requested) return STRIDE_FP_NOT_WALKING;
    stride_floor_pose start = planned_mid(g);
    stride_fp_status st = stride_path_walk_to(&g->path, &start, goal, p->v[STRIDE_GP_STEP_LENGTH]);
    g->path_seq = seq_base;
    g->path_shrink = 0;
    return st;
}

stride_fp_status stride_gait_follow_path(const stride_model *m, stride_gait *g, const stride_gait_params *p,
                                         const float (*pts)[2], int n, uint32_t seq_base)
{
    (void)m; (void)p;
    if (!can_take_steps(g) || g->stop_requested) return STRIDE_FP_NOT_WALKING;
    stride_floor_pose start = planned_mid(g);
    stride_fp_status st = stride_path_spline(&g->path, &start, pts, n);
    g->path_seq = seq_base;
    g->path_shrink = 0;
    return st;
}

stride_fp_status stride_gait_walk_velocity(const stride_model *m, stride_gait *g, const stride_gait_params *p,
                                           float vx, float vy, float wz, uint32_t seq_base)
{
    (void)m; (void)p;
    if (!can_take_steps(g) || g->stop_requested) return STRIDE_FP_NOT_WALKING;
    stride_fp_status st = stride_path_velocity(&g->path, vx, vy, wz);
    g->path_seq = seq_base;
    g->path_shrink = 0;
    return st;
}

static void replan_chain(stride_gait *g)
{
    planned_from_feet(g);
    g->planned_last_foot = g->last_foot;
    if (g->in_step) {
        stride_floor_pose inv = floor_inv(&g->step.xf);
        g->planned[(int)g->step.swing] = stride_floor_compose(&inv, &g->step.to);
        if (g->step.primitive != STRIDE_PRIM_SETTLE) g->planned_last_foot = g->step.swing;
    }
    for (int i = 0; i < g->queue.count; i++) { /* bounded by the queue depth */
        const stride_footprint *f = stride_fp_queue_peek(&g->queue, i);
        g->planned[(int)f->foot].x = f->x;
        g->planned[(int)f->foot].y = f->y;
        g->planned[(int)f->foot].yaw = f->yaw;
        g->planned_last_foot = f->foot;
    }
}

void stride_gait_stop(stride_gait *g)
{
    stride_footprint f;
    while (stride_fp_queue_pop(&g->queue, &f)) emit(g, STRIDE_EV_CANCELLED, STRIDE_FP_CANCELLED, &f, STRIDE_PRIM_NONE, NULL, NULL);
    stride_path_clear(&g->path);
    if (g->mode == STRIDE_GAIT_WALKING) g->stop_requested = 1;
    replan_chain(g);
}

int stride_gait_idle(const stride_gait *g)
{
    return (g->mode == STRIDE_GAIT_STANDING || g->mode == STRIDE_GAIT_REST) && g->queue.count == 0 &&
           !stride_path_active(&g->path) && !g->in_step && !g->stop_requested;
}

/* ---------------------------------------------------------------- per tick */

/* ---------------------------------------------------------------- checks spread over ticks */

/* The pelvis (x, y, yaw wrapped), its rate (and the sway's) and the style values a step
 * leaves for the next one. */
static void step_end(const stride_step_plan *sp, float pel[3], float vel[5], float style[3])
{
    for (int k = 0; k < 3; k++) {
        pel[k] = sp->p1[k];
        vel[k] = sp->v1[k];
    }
    vel[3] = sp->v_end[0];
    vel[4] = sp->v_end[1];
    pel[2] = stride_wrap_angle(pel[2]);
    style[0] = sp->z1;
    style[1] = sp->sx1;
    style[2] = sp->tp1;
}

static void plan_inputs(const stride_gait *g, stride_floor_pose feet[2], float pel[3], float vel[5], float style[3],
                        int8_t *last_foot)
{
    *last_foot = g->last_foot;
    feet[0] = g->feet[0];
    feet[1] = g->feet[1];
    for (int k = 0; k < 3; k++) {
        pel[k] = g->pel[k];
        vel[k] = g->vel[k];
        style[k] = g->style[k];
    }
    vel[3] = g->vel[3];
    vel[4] = g->vel[4];
    if (g->in_step) { /* where the current step will leave things (finish_step) */
        const stride_step_plan *sp = &g->step;
        feet[(int)sp->swing] = sp->to;
        step_end(sp, pel, vel, style);
        if (sp->primitive != STRIDE_PRIM_SETTLE) *last_foot = sp->swing;
    }
}

/* memcmp(a, b, n) == 0, a word at a time: newlib's memcmp is a call that goes byte by byte
 * on the Cortex-M4, and job_matches compares some 200 bytes every tick. The same bytes are
 * compared (padding included), so the answer is memcmp's. */
static inline int same_bytes(const void *a, const void *b, size_t n)
{
    const unsigned char *x = a, *y = b;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        uint32_t u, v;
        memcpy(&u, x + i, 4);
        memcpy(&v, y + i, 4);
        if (u != v) return 0;
    }
    for (; i < n; i++)
        if (x[i] != y[i]) return 0;
    return 1;
}

static int job_matches(const stride_step_job *j, const stride_gait *g, const stride_gait_params *p)
{
    stride_floor_pose feet[2];
    float pel[3], vel[5], style[3];
    int8_t last;
    plan_inputs(g, feet, pel, vel, style, &last);
    if (last != j->last_foot) return 0;
    const stride_footprint *head = stride_fp_queue_peek(&g->queue, 0);
    const stride_footprint *next = stride_fp_queue_peek(&g->queue, 1);
    if (!head || !same_bytes(head, &j->head, sizeof *head)) return 0;
    if ((next != NULL) != (j->has_next != 0)) return 0;
    if (next && !same_bytes(next, &j->next, sizeof *next)) return 0;
    return same_bytes(feet, j->feet, sizeof feet) && same_bytes(pel, j->pel, sizeof pel) &&
           same_bytes(vel, j->vel, sizeof vel) && same_bytes(style, j->style, sizeof style) &&
           same_bytes(p->v + STRIDE_GP_N_MICRO, j->pv + STRIDE_GP_N_MICRO,
                      sizeof(float) * (STRIDE_GP_COUNT - STRIDE_GP_N_MICRO));
}

/* The primitive of a step as requested relative to its stance foot's request: a corrected
 * target (a few mm off) must not turn, say, a turn in place into a walking step. */
static int prim_as_requested(const stride_model *m, const stride_gait *g, const stride_gait_params *p,
                             const stride_footprint *f, int side, const stride_floor_pose *from,
                             const stride_floor_pose *stance, const float pel[3], const float vel[5],
                             const float style[3], const stride_footprint *next, int last_foot)
{
    stride_step_plan sp;
    stride_floor_pose fb = uncorrected_frame(g, 1 - side, stance);
    stride_footprint fu = fp_to_gen(&fb, f), nu;
    if (next) nu = fp_to_gen(&fb, next);
    build_plan(m, g, p, &fu, side, from, stance, pel, vel, style, next ? &nu : NULL, next ? next->foot : -1, last_foot,
               STRIDE_PRIM_NONE, &sp);
    return sp.primitive;
}

static void job_build(const stride_model *m, const stride_gait *g, stride_step_job *j, const stride_gait_params *p)
{
    /* a next-step job plans in the generator's frame, a planner candidate in the user's */
    stride_floor_pose id = {0.0f, 0.0f, 0.0f};
    const stride_floor_pose *xf = j->kind == 0 ? &j->xf : &id;
    int side = j->head.foot;
    stride_footprint f = j->kind == 0 ? aim(g, xf, &j->head, &j->feet[1 - side]) : j->head, nx = fp_to_gen(xf, &j->next);
    if (j->pass == 1) f.duration = j->plan.T_base * j->ratio / STRIDE_GAIT_SPEED_SHARE + 1.0f / m->gait.control_rate_hz;
    int with_next = j->variant == 0 && j->has_next;
    int prim = j->kind == 0 && g->place_gain > 0.0f
                   ? prim_as_requested(m, g, p, &j->head, side, &j->feet[side], &j->feet[1 - side], j->pel, j->vel,
                                       j->style, with_next ? &j->next : NULL, j->last_foot)
                   : STRIDE_PRIM_NONE;
    build_plan(m, g, p, &f, side, &j->feet[side], &j->feet[1 - side], j->pel, j->vel, j->style,
               with_next ? &nx : NULL, with_next ? j->next.foot : -1, j->last_foot, prim, &j->plan);
    j->plan.fp = j->head;
    j->plan.fp.foot = (int8_t)side;
    j->plan.xf = step_frame(&j->plan.to, &j->head);
    j->sample = 0;
    j->ratio = 0.0f;
}

/* Start checking the queue head as the next step, from where the feet and pelvis will be. */
static void job_start_next(const stride_model *m, stride_gait *g, const stride_gait_params *p)
{
    stride_step_job *j = &g->job;
    memset(j, 0, sizeof *j);
    const stride_footprint *head = stride_fp_queue_peek(&g->queue, 0);
    if (!head) return;
    const stride_footprint *next = stride_fp_queue_peek(&g->queue, 1);
    j->active = 1;
    j->kind = 0;
    j->head = *head;
    j->has_next = next != NULL;
    if (next) j->next = *next;
    plan_inputs(g, j->feet, j->pel, j->vel, j->style, &j->last_foot);
    memcpy(j->pv, p->v, sizeof j->pv);
    j->variant = j->has_next ? 0 : 1;
    j->xf = g->xf;
    stride_footprint hg = aim(g, &j->xf, head, &j->feet[1 - head->foot]);
    stride_floor_pose t = {hg.x, hg.y, hg.yaw};
    stride_fp_status st = stride_footprint_check(m, &g->lim, head->foot, &j->feet[1 - head->foot], &j->feet[(int)head->foot], &t);
    if (st != STRIDE_FP_OK && g->place_gain > 0.0f) {
        g->place_fallbacks++;
        j->xf = uncorrected_frame(g, 1 - head->foot, &j->feet[1 - head->foot]);
        hg = aim(g, &j->xf, head, &j->feet[1 - head->foot]);
        t.x = hg.x; t.y = hg.y; t.yaw = hg.yaw;
        st = stride_footprint_check(m, &g->lim, head->foot, &j->feet[1 - head->foot], &j->feet[(int)head->foot], &t);
    }
    if (st != STRIDE_FP_OK) {
        j->done = 1;
        j->status = (uint8_t)st;
        return;
    }
    job_build(m, g, j, p);
}

/* Advance a job by up to `n` samples; the plan it ends with is checked whole. */
static void job_advance(const stride_model *m, const stride_gait *g, stride_step_job *j, const stride_gait_params *p,
                        int n, uint32_t *ik_count)
{
    while (j->active && !j->done && n-- > 0) {
        stride_step_plan *sp = &j->plan;
        float phi = (float)j->sample / (float)STRIDE_GAIT_CHECK_SAMPLES;
        pelvis_nom pn;
        stride_pose soles[2], base;
        float q[STRIDE_MAX_JOINTS];
        eval_pelvis(sp, phi, &pn);
        eval_soles(m, sp, phi, soles);
        stride_ik_status st = compose(m, &pn, ZERO_MICRO, 0.0f, soles, q, &base, ik_count);
        if (st != STRIDE_IK_OK) {
            if (j->kind == 0 && j->variant == 0) { /* try ending the step at rest instead */
                j->variant = 1;
                j->pass = 0;
                job_build(m, g, j, p);
                continue;
            }
            j->done = 1;
            j->status = (uint8_t)(st == STRIDE_IK_LIMITS ? STRIDE_FP_LIMITS : STRIDE_FP_UNREACHABLE);
            return;
        }
        float dt = sp->T / (float)STRIDE_GAIT_CHECK_SAMPLES;
        for (int side = 0; side < 2; side++)
            for (int k = 0; k < STRIDE_LEG_DOF; k++) {
                const stride_joint *jt = &m->joints[m->leg[side][k]];
                float qk = q[m->leg[side][k]];
                if (j->sample > 0 && jt->vel_limit > 0.0f) {
                    float r = fabsf(qk - j->prev[side][k]) / (dt * jt->vel_limit);
                    if (r > j->ratio) j->ratio = r;
                }
                j->prev[side][k] = qk;
            }
        if (++j->sample > STRIDE_GAIT_CHECK_SAMPLES) {
            if (j->kind == 0 && j->pass == 0 && j->ratio > STRIDE_GAIT_SPEED_SHARE) {
                j->pass = 1; /* the same step, slower */
                job_build(m, g, j, p);
                continue;
            }
            j->done = 1;
            j->status = STRIDE_FP_OK;
        }
    }
}

/* Ticks one whole check takes, and the most checks a next-step job runs (two variants, each
 * possibly slowed once). */
#define CHECK_TICKS ((STRIDE_GAIT_CHECK_SAMPLES + STRIDE_GAIT_SAMPLES_PER_TICK) / STRIDE_GAIT_SAMPLES_PER_TICK)
#define JOB_MAX_CHECKS 4

/* 1 while the planner is checking the footprint that will follow the queue's only one, and
 * the step under way leaves time to check the head after it. A check of the head meanwhile
 * (as a step ending at rest) would be thrown away when that footprint lands: on a planned
 * walk that was one whole check per step, some 600 instructions a tick on the board. Nothing
 * else changes: the check that counts starts on the tick the footprint lands, as before. */
static int planner_fills_next(const stride_gait *g)
{
    const stride_step_job *pj = &g->pjob;
    if (g->queue.count != 1 || !pj->active || pj->done) return 0;
    if (!g->in_step) return 1; /* standing: the first step waits for a second footprint anyway */
    const int planner_left = (STRIDE_GAIT_CHECK_SAMPLES + 1 - pj->sample + STRIDE_GAIT_SAMPLES_PER_TICK - 1) /
                             STRIDE_GAIT_SAMPLES_PER_TICK;
    /* then the tick the check starts on (it samples from the next), its checks, and one spare */
    return g->step.n_ticks - g->step_tick > planner_left + 1 + JOB_MAX_CHECKS * CHECK_TICKS + 1;
}

static void job_tick(const stride_model *m, stride_gait *g, const stride_gait_params *p)
{
    if (g->queue.count == 0 || g->stop_requested || !can_take_steps(g)) {
        g->job.active = 0;
        return;
    }
    if (planner_fills_next(g)) return;
    if (!g->job.active || !job_matches(&g->job, g, p)) {
        job_start_next(m, g, p);
        /* during a step its samples begin next tick: the tick that plans the check (and,
         * after the planner, took the planner's last samples) carries no IK of it; standing,
         * the first step waits for this check, so it samples at once */
        if (g->in_step) return;
    }
    job_advance(m, g, &g->job, p, STRIDE_GAIT_SAMPLES_PER_TICK, &g->ik_solves);
}

/* The planner: one candidate at a time, while fewer than two footprints wait; its check
 * (geometry at once, then the step sampled through the leg IK) advances a few samples per
 * tick like the next-step check. */
static void plan_tick(const stride_model *m, stride_gait *g, const stride_gait_params *p)
{
    stride_step_job *j = &g->pjob;
    if (!stride_path_active(&g->path) || !can_take_steps(g) || g->stop_requested) {
        j->active = 0;
        return;
    }
    if (g->queue.count >= 2 || stride_fp_queue_free(&g->queue) <= 0) return;
    if (j->active && !same_bytes(j->feet, g->planned, sizeof j->feet)) j->active = 0; /* an explicit push came between */
    if (!j->active) {
        stride_path_params pp = {p->v[STRIDE_GP_STEP_LENGTH], p->v[STRIDE_GP_STEP_WIDTH], p->v[STRIDE_GP_STEP_DURATION]};
        stride_footprint fp;
        if (!stride_path_next(m, &g->path, &g->lim, &pp, g->planned, g->planned_last_foot, g->path_shrink, &fp)) {
            emit(g, STRIDE_EV_PLAN_DONE, STRIDE_FP_OK, NULL, STRIDE_PRIM_NONE, NULL, NULL);
            g->path.mode = STRIDE_PATH_IDLE;
            return;
        }
        fp.seq = g->path_seq;
        fp.yaw = stride_wrap_angle(fp.yaw);
        stride_floor_pose t = {fp.x, fp.y, fp.yaw};
        int side = fp.foot;
        stride_fp_status st = stride_footprint_check(m, &g->lim, side, &g->planned[1 - side], &g->planned[side], &t);
        memset(j, 0, sizeof *j);
        j->kind = 1;
        j->head = fp;
        j->feet[0] = g->planned[0];
        j->feet[1] = g->planned[1];
        if (st != STRIDE_FP_OK) {
            j->active = j->done = 1;
            j->status = (uint8_t)st;
        } else {
            stride_floor_pose mid = stride_floor_mid(&g->planned[side], &g->planned[1 - side]);
            j->pel[0] = mid.x; j->pel[1] = mid.y; j->pel[2] = mid.yaw;
            j->style[0] = p->v[STRIDE_GP_PELVIS_HEIGHT];
            j->style[1] = p->v[STRIDE_GP_STYLE_PELVIS_X];
            j->style[2] = p->v[STRIDE_GP_STYLE_TORSO_PITCH];
            j->variant = 1;
            j->last_foot = CHECK_ANY;
            j->active = 1;
            job_build(m, g, j, p);
        }
    }
    job_advance(m, g, j, p, STRIDE_GAIT_SAMPLES_PER_TICK, &g->ik_solves);
    if (!j->done) return;
    j->active = 0;
    if (j->status == STRIDE_FP_OK) {
        stride_footprint f = j->head;
        stride_fp_queue_push(&g->queue, &f);
        g->planned[(int)f.foot].x = f.x;
        g->planned[(int)f.foot].y = f.y;
        g->planned[(int)f.foot].yaw = f.yaw;
        g->planned_last_foot = f.foot;
        stride_path_commit(&g->path);
        g->path_seq++;
        g->path_shrink = 0;
        return;
    }
    g->path_status = j->status;
    if (++g->path_shrink > STRIDE_PATH_MAX_SHRINK) {
        emit(g, STRIDE_EV_PLAN_FAILED, j->status, &j->head, STRIDE_PRIM_NONE, NULL, NULL);
        stride_path_clear(&g->path);
    }
}

static int feet_side_by_side(const stride_gait *g, float w)
{
    stride_floor_pose rel = stride_floor_relative(&g->feet[1], &g->feet[0]); /* left in right's frame */
    return fabsf(rel.x) < 1e-4f && fabsf(rel.yaw) < 1e-4f && fabsf(rel.y - w) < 1e-4f;
}

/* fp and next in the user's frame, or (user 0) already in the generator's (a closing step). */
static int try_plan(const stride_model *m, stride_gait *g, const stride_gait_params *p, const stride_footprint *fp_in,
                    int side, const stride_footprint *next_in, int next_side, int user, int *budget, stride_fp_status *why)
{
    stride_step_plan sp;
    stride_floor_pose id = {0.0f, 0.0f, 0.0f}, fb;
    const stride_floor_pose *xf = user ? &g->xf : &id;
    stride_footprint fpg = user ? aim(g, xf, fp_in, &g->feet[1 - side]) : *fp_in, nxg;
    const stride_footprint *fp = &fpg, *next = NULL;
    stride_floor_pose t = {fp->x, fp->y, fp->yaw};
    *why = stride_footprint_check(m, &g->lim, side, &g->feet[1 - side], &g->feet[side], &t);
    if (*why != STRIDE_FP_OK && user && g->place_gain > 0.0f) {
        g->place_fallbacks++;
        fb = uncorrected_frame(g, 1 - side, &g->feet[1 - side]);
        xf = &fb;
        fpg = aim(g, xf, fp_in, &g->feet[1 - side]);
        t.x = fpg.x; t.y = fpg.y; t.yaw = fpg.yaw;
        *why = stride_footprint_check(m, &g->lim, side, &g->feet[1 - side], &g->feet[side], &t);
    }
    if (*why != STRIDE_FP_OK) return 0;
    if (next_in) {
        nxg = fp_to_gen(xf, next_in);
        next = &nxg;
    }
    /* with the next footprint (continuous pelvis velocity), else ending at rest */
    for (int variant = next ? 0 : 1; variant < 2; variant++) {
        stride_footprint f = *fp;
        for (int pass = 0; pass < 2; pass++) {
            if (*budget <= 0) return -1;
            (*budget)--;
            g->sync_checks++;
            float ratio = 0.0f;
            int prim = user && g->place_gain > 0.0f
                           ? prim_as_requested(m, g, p, fp_in, side, &g->feet[side], &g->feet[1 - side], g->pel, g->vel,
                                               g->style, variant == 0 ? next_in : NULL, g->last_foot)
                           : STRIDE_PRIM_NONE;
            build_plan(m, g, p, &f, side, &g->feet[side], &g->feet[1 - side], g->pel, g->vel, g->style,
                       variant == 0 ? next : NULL, variant == 0 ? next_side : -1, g->last_foot, prim, &sp);
            *why = check_plan(m, &sp, &ratio, &g->ik_solves);
            if (*why != STRIDE_FP_OK) break;
            if (ratio <= STRIDE_GAIT_SPEED_SHARE || pass == 1) {
                g->step = sp;
                if (user) {
                    g->step.fp = *fp_in;
                    g->step.fp.foot = (int8_t)side;
                }
                g->step.xf = step_frame(&g->step.to, &g->step.fp);
                return 1;
            }
            /* too fast for the servos: the same step, slower (the estimate is linear in 1/T) */
            f.duration = sp.T_base * ratio / STRIDE_GAIT_SPEED_SHARE + 1.0f / m->gait.control_rate_hz;
        }
    }
    return 0;
}

/* Choose and plan the next step (or a settle); 0 when there is nothing to do. */
static int begin_step(const stride_model *m, stride_gait *g, const stride_gait_params *p)
{
    int budget = STRIDE_GAIT_VALIDATE_BUDGET;
    int moving = fabsf(g->vel[0]) + fabsf(g->vel[1]) + fabsf(g->vel[2]) + fabsf(g->vel[3]) + fabsf(g->vel[4]) > 1e-6f;
    float w = stride_maxf(p->v[STRIDE_GP_STEP_WIDTH], g->lim.min_lateral);
    if (g->stop_requested) {
        g->stop_requested = 0;
        if (!feet_side_by_side(g, w)) {
            /* closing step: the other foot comes beside the one that landed last */
            int lf = g->last_foot >= 0 ? g->last_foot : STRIDE_LEFT;
            for (int attempt = 0; attempt < 2; attempt++) {
                int c = attempt == 0 ? 1 - lf : lf;
                stride_floor_pose off = {0.0f, (c == STRIDE_LEFT ? 1.0f : -1.0f) * w, 0.0f};
                stride_floor_pose t = stride_floor_compose(&g->feet[1 - c], &off);
                stride_footprint fp = {STRIDE_SEQ_INTERNAL, (int8_t)c, t.x, t.y, t.yaw, 0.0f, 0.0f};
                stride_fp_status why;
                if (try_plan(m, g, p, &fp, c, NULL, -1, 0, &budget, &why) == 1) goto started;
            }
        }
        if (!moving) return 0;
        build_settle(m, g, p, &g->step);
        goto started;
    }
    if (g->queue.count > 0 && g->job.active && g->job.done && job_matches(&g->job, g, p)) {
        /* checked ahead, a few samples per tick */
        stride_footprint fp = *stride_fp_queue_peek(&g->queue, 0);
        g->job.active = 0;
        stride_fp_queue_pop(&g->queue, NULL);
        if (g->job.status == STRIDE_FP_OK) {
            g->step = g->job.plan;
            goto started;
        }
        emit(g, STRIDE_EV_REJECTED, g->job.status, &fp, STRIDE_PRIM_NONE, NULL, NULL);
        replan_chain(g);
        if (!moving) return 0;
        build_settle(m, g, p, &g->step);
        goto started;
    }
    while (g->queue.count > 0) { /* nothing checked ahead (a late footprint): check now, bounded */
        stride_footprint fp = *stride_fp_queue_peek(&g->queue, 0);
        int side = fp.foot;
        const stride_footprint *next = stride_fp_queue_peek(&g->queue, 1);
        int next_side = next ? next->foot : -1;
        stride_fp_status why;
        int r = try_plan(m, g, p, &fp, side, next, next_side, 1, &budget, &why);
        if (r == 1) {
            stride_fp_queue_pop(&g->queue, NULL);
            goto started;
        }
        if (r < 0) break; /* out of checks this tick */
        stride_fp_queue_pop(&g->queue, NULL);
        emit(g, STRIDE_EV_REJECTED, why, &fp, STRIDE_PRIM_NONE, NULL, NULL);
        replan_chain(g);
    }
    if (!moving) return 0;
    build_settle(m, g, p, &g->step);
started:
    g->in_step = 1;
    g->step_tick = 0;
    return 1;
}

static void micro_clamped(const stride_gait *g, const stride_gait_params *p, float out[STRIDE_GP_COUNT])
{
    memset(out, 0, sizeof(float) * STRIDE_GP_COUNT);
    for (int i = 0; i < STRIDE_GP_N_MICRO; i++)
        out[i] = isfinite(p->v[i]) ? clampf(p->v[i], g->micro_lo[i], g->micro_hi[i]) : 0.0f;
}

/* Targets for this tick with as much of the micro parameters as the IK allows. The share
 * applied is a state: it ramps back up at a bounded rate; when the IK cannot reach a pose it
 * keeps last tick's share while that still works, else it drops to the largest share found by
 * bisection just below it (or, failing that, below that), so a pose at the edge of the
 * workspace or of a joint range neither jumps nor chatters. Bounded: at most 3 + MICRO_BISECT
 * poses. */
#define MICRO_BISECT 5
#define MICRO_RAMP_S 1.0f
#define MICRO_NEAR 0.1f
static int try_share(const stride_model *m, stride_gait *g, const float *micro, const pelvis_nom *pn,
                     const stride_pose soles[2], float s, float q[STRIDE_MAX_JOINTS], stride_pose *base)
{
    return compose(m, pn, micro, s, soles, q, base, &g->ik_solves) == STRIDE_IK_OK;
}

static void solve_tick(const stride_model *m, stride_gait *g, const float *micro, const pelvis_nom *pn,
                       const stride_pose soles[2], stride_gait_out *out)
{
    float q[STRIDE_MAX_JOINTS], qt[STRIDE_MAX_JOINTS];
    stride_pose base, bt;
    float prev = g->micro_share;
    float s = stride_minf(1.0f, prev + 1.0f / (MICRO_RAMP_S * m->gait.control_rate_hz));
    int ok = try_share(m, g, micro, pn, soles, s, q, &base);
    if (!ok && prev < s) {
        s = prev;
        ok = try_share(m, g, micro, pn, soles, s, q, &base);
    }
    if (!ok) {
        float hi = s, lo = stride_maxf(0.0f, s - MICRO_NEAR);
        ok = try_share(m, g, micro, pn, soles, lo, q, &base);
        if (!ok) {
            hi = lo;
            lo = 0.0f;
            ok = try_share(m, g, micro, pn, soles, 0.0f, q, &base); /* the nominal pose, checked ahead */
        }
        if (ok) {
            for (int i = 0; i < MICRO_BISECT; i++) {
                float mid = 0.5f * (lo + hi);
                if (try_share(m, g, micro, pn, soles, mid, qt, &bt)) {
                    lo = mid;
                    memcpy(q, qt, sizeof(float) * (size_t)m->n_joints);
                    base = bt;
                } else {
                    hi = mid;
                }
            }
            s = lo;
        }
    }
    if (!ok) {
        out->micro_scale = 0.0f;
        g->micro_share = 0.0f;
        emit(g, STRIDE_EV_IK_HOLD, STRIDE_FP_UNREACHABLE, NULL, STRIDE_PRIM_NONE, NULL, NULL);
        return;
    }
    memcpy(g->q, q, sizeof(float) * (size_t)m->n_joints);
    g->base = base;
    g->micro_share = s;
    out->micro_scale = s;
}

static void slew_style(const stride_model *m, stride_gait *g, const stride_gait_params *p)
{
    float dt = 1.0f / m->gait.control_rate_hz;
    float rate[3] = {0.1f * g->H, 0.1f * g->H, 0.3f};
    float want[3] = {p->v[STRIDE_GP_PELVIS_HEIGHT], p->v[STRIDE_GP_STYLE_PELVIS_X], p->v[STRIDE_GP_STYLE_TORSO_PITCH]};
    for (int k = 0; k < 3; k++) g->style[k] += clampf(want[k] - g->style[k], -rate[k] * dt, rate[k] * dt);
}

/* The landed swing sole in the generator's frame by the kinematic odometry: the stance sole
 * stands where the generator put it, the swing sole relative to it from the forward
 * kinematics of both legs' measured angles. 0 without valid measurements. */
static int measured_landing(const stride_model *m, const stride_gait *g, int sw, stride_floor_pose *act)
{
    if (!g->meas_valid) return 0;
    float qs[STRIDE_LEG_DOF], qt[STRIDE_LEG_DOF];
    for (int k = 0; k < STRIDE_LEG_DOF; k++) {
        qs[k] = g->q_meas[m->leg[sw][k]];
        qt[k] = g->q_meas[m->leg[1 - sw][k]];
    }
    stride_pose ps = stride_leg_fk(m, sw, qs), pt = stride_leg_fk(m, 1 - sw, qt);
    stride_pose ipt = stride_pose_inv(&pt);
    stride_pose rel3 = stride_pose_mul(&ipt, &ps); /* swing sole in the stance sole's frame */
    /* both soles (nearly) flat on the floor, or this measures no landing: on the walk the
     * landed sole stands rolled a few degrees on its edge, that still measures its place */
    if (rel3.R.m[8] < PLACE_FLAT_COS) return 0;
    stride_floor_pose rel = stride_floor_of_pose(&rel3);
    if (!isfinite(rel.x) || !isfinite(rel.y) || !isfinite(rel.yaw)) return 0;
    *act = stride_floor_compose(&g->feet[1 - sw], &rel);
    return 1;
}

/* A step ended: fold its measured landing error (a share place_gain of it, taken about the
 * landed sole) into xf, so the next steps are aimed from where the foot really is. */
static void place_update(const stride_model *m, stride_gait *g, const stride_step_plan *sp)
{
    stride_floor_pose act;
    if (g->place_gain <= 0.0f || !measured_landing(m, g, sp->swing, &act)) return;
    stride_floor_pose e = stride_floor_relative(&act, &sp->to); /* commanded sole in the landed one's frame */
    g->place_err = e;
    g->place_updates++;
    /* an error this large is no landing error (a fall, a sensor fault): leave the frame */
    if (hypotf(e.x, e.y) > 0.5f * g->lim.max_forward || fabsf(e.yaw) > 0.5f * g->lim.max_turn) return;
    stride_floor_pose ek = {g->place_gain * e.x, g->place_gain * e.y, g->place_gain * e.yaw};
    stride_floor_pose a = stride_floor_compose(&act, &ek);
    stride_floor_pose ia = floor_inv(&act);
    stride_floor_pose d = stride_floor_compose(&a, &ia);   /* act o ek o act^-1 */
    g->xf = stride_floor_compose(&d, &g->xf);
}

static void finish_step(const stride_model *m, stride_gait *g)
{
    stride_step_plan *sp = &g->step;
    if (sp->primitive != STRIDE_PRIM_SETTLE) {
        int sw = sp->swing;
        float q6[STRIDE_LEG_DOF];
        for (int k = 0; k < STRIDE_LEG_DOF; k++) q6[k] = g->q[m->leg[sw][k]];
        stride_pose local = stride_leg_fk(m, sw, q6);
        stride_pose world = stride_pose_mul(&g->base, &local);
        stride_floor_pose achg = stride_floor_of_pose(&world);
        /* both in the user's frame: the footprint as requested, the commanded sole */
        stride_floor_pose ixf = floor_inv(&sp->xf);
        stride_floor_pose req = {sp->fp.x, sp->fp.y, sp->fp.yaw};
        stride_floor_pose ach = stride_floor_compose(&ixf, &achg);
        emit(g, STRIDE_EV_STEP_DONE, STRIDE_FP_OK, &sp->fp, sp->primitive, &req, &ach);
        place_update(m, g, sp);
        g->req[sw] = req;
        g->feet[sw] = sp->to;
        g->last_foot = (int8_t)sw;
        g->steps_done++;
    }
    step_end(sp, g->pel, g->vel, g->style);
    g->in_step = 0;
}

void stride_gait_soles(const stride_model *m, const stride_gait_out *out, stride_pose sole[2])
{
    for (int s = 0; s < 2; s++) {
        float q6[STRIDE_LEG_DOF];
        for (int k = 0; k < STRIDE_LEG_DOF; k++) q6[k] = out->q[m->leg[s][k]];
        stride_pose local = stride_leg_fk(m, s, q6);
        sole[s] = stride_pose_mul(&out->base, &local);
    }
}

static void fill_out(const stride_model *m, const stride_gait *g, stride_gait_out *out)
{
    memcpy(out->q, g->q, sizeof(float) * (size_t)m->n_joints);
    out->base = g->base;
    out->mode = g->mode;
    out->step_index = g->steps_done;
    out->tick = g->tick;
    out->events = g->ev_count;
}

void stride_gait_tick(const stride_model *m, stride_gait *g, const stride_gait_params *p, stride_gait_out *out)
{
    g->tick++;
    out->support = STRIDE_SUPPORT_BOTH;
    out->primitive = STRIDE_PRIM_NONE;
    out->swing = -1;
    out->phase = 0.0f;
    out->micro_scale = 1.0f;
    float micro[STRIDE_GP_COUNT];
    micro_clamped(g, p, micro);
    plan_tick(m, g, p);
    job_tick(m, g, p);

    if (g->mode == STRIDE_GAIT_REST) {
        memcpy(g->q, m->rest_q, sizeof(float) * (size_t)m->n_joints);
        g->base = anchor_base(m, g->q, &g->origin);
        out->zmp = stride_v3(g->origin.x, g->origin.y, 0.0f);
        out->micro_scale = 0.0f;
        fill_out(m, g, out);
        return;
    }
    if (g->mode == STRIDE_GAIT_STANDING_UP || g->mode == STRIDE_GAIT_SITTING_DOWN) {
        float target[STRIDE_MAX_JOINTS];
        stride_pose base;
        g->tr_tick++;
        float u = s5((float)g->tr_tick / (float)g->tr_ticks);
        if (g->mode == STRIDE_GAIT_STANDING_UP) {
            /* toward the standing pose with the micro parameters as they are now */
            if (!standing_pose(m, g, p, 1.0f, target, &base)) standing_pose(m, g, p, 0.0f, target, &base);
        } else {
            memcpy(target, m->rest_q, sizeof(float) * (size_t)m->n_joints);
            u = s5((float)g->tr_tick / (float)g->tr_ticks);
        }
        for (int j = 0; j < m->n_joints; j++) g->q[j] = g->tr_from[j] + u * (target[j] - g->tr_from[j]);
        g->base = anchor_base(m, g->q, &g->origin);
        out->zmp = stride_v3(g->origin.x, g->origin.y, 0.0f);
        out->micro_scale = u;
        if (g->tr_tick >= g->tr_ticks) {
            if (g->mode == STRIDE_GAIT_STANDING_UP) {
                g->mode = STRIDE_GAIT_STANDING;
                emit(g, STRIDE_EV_STOOD_UP, STRIDE_FP_OK, NULL, STRIDE_PRIM_NONE, NULL, NULL);
            } else {
                g->mode = STRIDE_GAIT_REST;
                for (int s = 0; s < 2; s++) {
                    stride_floor_pose f;
                    float q6[STRIDE_LEG_DOF];
                    for (int k = 0; k < STRIDE_LEG_DOF; k++) q6[k] = g->q[m->leg[s][k]];
                    stride_pose local = stride_leg_fk(m, s, q6);
                    stride_pose wpose = stride_pose_mul(&g->base, &local);
                    f = stride_floor_of_pose(&wpose);
                    g->feet[s] = f;
                }
                planned_from_feet(g);
                g->last_foot = g->planned_last_foot = -1;
                emit(g, STRIDE_EV_AT_REST, STRIDE_FP_OK, NULL, STRIDE_PRIM_NONE, NULL, NULL);
            }
        }
        fill_out(m, g, out);
        return;
    }

    if (!g->in_step) {
        /* while a request is being planned, wait for a second footprint so the first step
         * already knows where the walk goes (one tick at most) */
        int wait = g->mode == STRIDE_GAIT_STANDING && stride_path_active(&g->path) && g->queue.count < 2;
        /* standing, there is time: start once the step has been checked ahead */
        if (g->mode == STRIDE_GAIT_STANDING && g->queue.count > 0 && !g->stop_requested &&
            !(g->job.active && g->job.done && job_matches(&g->job, g, p)))
            wait = 1;
        if (g->mode == STRIDE_GAIT_STANDING && g->hold_start) wait = 1;
        if (!wait && (g->queue.count > 0 || g->stop_requested || g->mode == STRIDE_GAIT_WALKING)) {
            if (begin_step(m, g, p)) g->mode = STRIDE_GAIT_WALKING;
            else g->mode = STRIDE_GAIT_STANDING;
        }
    }

    if (!g->in_step) { /* standing */
        g->mode = STRIDE_GAIT_STANDING;
        slew_style(m, g, p);
        pelvis_nom pn;
        standing_nom(g, &pn);
        g->pel[0] = pn.x; g->pel[1] = pn.y; g->pel[2] = stride_wrap_angle(pn.yaw);
        g->vel[0] = g->vel[1] = g->vel[2] = g->vel[3] = g->vel[4] = 0.0f;
        stride_pose soles[2] = {floor_to_pose(&g->feet[0]), floor_to_pose(&g->feet[1])};
        solve_tick(m, g, micro, &pn, soles, out);
        out->zmp = stride_v3(pn.x, pn.y, 0.0f);
        fill_out(m, g, out);
        return;
    }

    stride_step_plan *sp = &g->step;
    g->step_tick++;
    float phi = (float)g->step_tick / (float)sp->n_ticks;
    pelvis_nom pn;
    stride_pose soles[2];
    eval_pelvis(sp, phi, &pn);
    eval_soles(m, sp, phi, soles);
    solve_tick(m, g, micro, &pn, soles, out);
    out->zmp = eval_zmp(m, sp, phi);
    out->phase = phi;
    out->primitive = sp->primitive;
    out->swing = sp->primitive == STRIDE_PRIM_SETTLE ? -1 : sp->swing;
    float ps = swing_phase(sp, phi);
    if (sp->primitive != STRIDE_PRIM_SETTLE && ps > 0.0f && ps < 1.0f)
        out->support = sp->swing == STRIDE_LEFT ? STRIDE_SUPPORT_RIGHT : STRIDE_SUPPORT_LEFT;
    if (g->step_tick >= sp->n_ticks) finish_step(m, g);
    fill_out(m, g, out);
}
