/* stride_gait: the footprint-driven kinematic locomotion generator (the paper's "Klog").
 * Every control tick, from the footprint queue and the control parameters, it produces
 * the nominal pose: pelvis (base) pose in the world, both sole poses, joint targets via the
 * leg IK, support state, planned ZMP and step phase. It owns the step timing, the swing and
 * pelvis trajectories, the choice of step primitive, the stand-up / sit-down transitions and
 * the completion events. Walk-to, path and velocity requests are planned into footprints by
 * stride_path, one candidate per tick. Everything is scaled from the model.
 *
 * Cost per tick is bounded and independent of path length: one step evaluation, two leg IKs
 * (at most seven more pairs when the micro parameters must be backed off), and at step boundaries or when a
 * footprint is planned at most STRIDE_GAIT_VALIDATE_BUDGET + 1 checks of a step, each
 * STRIDE_GAIT_CHECK_SAMPLES + 1 sampled poses x 2 leg IKs. */
#ifndef STRIDE_GAIT_H
#define STRIDE_GAIT_H

#include "stride_footprint.h"
#include "stride_kinematics.h"
#include "stride_path.h"
#include "stride_support.h"   /* stride_support: the support states the dynamics consumes */

#define STRIDE_GAIT_EVENT_DEPTH 32
#define STRIDE_GAIT_CHECK_SAMPLES 24   /* poses sampled along a step before it is accepted */
#define STRIDE_GAIT_VALIDATE_BUDGET 4     /* whole-step checks allowed in one tick when nothing was checked ahead */
#define STRIDE_GAIT_SAMPLES_PER_TICK 3    /* samples a check job advances per tick (each: 2 leg IKs) */
#define STRIDE_GAIT_SPEED_SHARE 0.8f  /* steps are slowed so sampled joint speeds stay under this share of the limit */
#define STRIDE_SEQ_INTERNAL 0xFFFFFFFFu /* sequence number of steps the generator adds itself */

/* The control parameters. The first 12 are the paper's: micro (read every tick) and meta
 * (latched at step boundaries). The rest are timing and style, latched at step boundaries
 * and blended over the next step. Lengths in m, angles in rad, in the heading frame of the
 * walk (x forward, y left, z up). Ranges: stride_gait_param_range(). */
typedef enum {
    STRIDE_GP_PELVIS_X = 0, STRIDE_GP_PELVIS_Y, STRIDE_GP_PELVIS_Z,          /* micro: t_pelvis */
    STRIDE_GP_PELVIS_ROLL, STRIDE_GP_PELVIS_PITCH, STRIDE_GP_PELVIS_YAW,     /* micro: r_pelvis */
    STRIDE_GP_TORSO_ROLL, STRIDE_GP_TORSO_PITCH, STRIDE_GP_TORSO_YAW,        /* micro: r_torso (relative to pelvis) */
    STRIDE_GP_STEP_LENGTH, STRIDE_GP_FOOT_ANGLE, STRIDE_GP_STEP_WIDTH,       /* meta */
    STRIDE_GP_STEP_DURATION, STRIDE_GP_DOUBLE_SUPPORT, STRIDE_GP_CLEARANCE,  /* timing */
    STRIDE_GP_PELVIS_HEIGHT, STRIDE_GP_SWAY,
    STRIDE_GP_STYLE_PELVIS_X, STRIDE_GP_STYLE_TORSO_PITCH,                   /* style: offsets */
    STRIDE_GP_TORSO_FLEX, STRIDE_GP_TORSO_TWIST,                             /* style: rhythmic amplitudes */
    STRIDE_GP_COUNT
} stride_gait_param_id;

#define STRIDE_GP_N_MICRO 9

typedef enum { STRIDE_GP_KIND_MICRO = 0, STRIDE_GP_KIND_META, STRIDE_GP_KIND_TIMING, STRIDE_GP_KIND_STYLE } stride_gp_kind;

typedef struct { float v[STRIDE_GP_COUNT]; } stride_gait_params;

typedef struct {
    const char *name;   /* console / CSV name */
    const char *unit;   /* "m", "rad", "s", "1" */
    uint8_t kind;       /* stride_gp_kind */
    const char *help;
} stride_gait_param_info;

extern const stride_gait_param_info stride_gait_param_table[STRIDE_GP_COUNT];

/* The range of a parameter for this model (lengths scale with the leg). */
void stride_gait_param_range(const stride_model *m, int id, float *lo, float *hi);
/* Defaults from the model's gait section (micro all zero). */
void stride_gait_params_default(const stride_model *m, stride_gait_params *p);
/* Range-checked set: 0 ok, -1 unknown id, -2 not finite, -3 outside the range (unchanged). */
int stride_gait_param_set(const stride_model *m, stride_gait_params *p, int id, float value);
int stride_gait_param_find(const char *name);

typedef enum {
    STRIDE_GAIT_REST = 0,     /* joints at q_rest (powered-down / sitting pose) */
    STRIDE_GAIT_STANDING_UP,  /* smooth joint-space transition rest -> standing */
    STRIDE_GAIT_STANDING,     /* double stance, nothing to do */
    STRIDE_GAIT_WALKING,      /* executing steps */
    STRIDE_GAIT_SITTING_DOWN  /* standing -> rest */
} stride_gait_mode;

typedef enum {
    STRIDE_PRIM_NONE = 0,
    STRIDE_PRIM_CURVED_FIRST,   /* rhythmic: first step of a walk */
    STRIDE_PRIM_CURVED_LATER,   /* rhythmic: a step inside a walk */
    STRIDE_PRIM_CURVED_ENDING,  /* rhythmic: last step, velocity to zero */
    STRIDE_PRIM_FORWARD,        /* non-rhythmic, intermittent */
    STRIDE_PRIM_BACKWARD,
    STRIDE_PRIM_LATERAL_LEFT,
    STRIDE_PRIM_LATERAL_RIGHT,
    STRIDE_PRIM_TURN,           /* turnaround in place */
    STRIDE_PRIM_SETTLE,         /* no foot moves: the pelvis comes to rest over both feet */
    STRIDE_PRIM_COUNT
} stride_primitive;
const char *stride_primitive_name(int p);


typedef enum {
    STRIDE_EV_STEP_DONE = 0, /* a footprint was reached: requested and achieved poses */
    STRIDE_EV_REJECTED,      /* a queued or planned footprint was refused: status says why */
    STRIDE_EV_CANCELLED,     /* a queued footprint was dropped by a stop */
    STRIDE_EV_PLAN_DONE,     /* a walk-to / path / velocity request has been fully planned */
    STRIDE_EV_PLAN_FAILED,   /* the planner found no feasible next step (status: last reason) */
    STRIDE_EV_STOOD_UP,
    STRIDE_EV_AT_REST,
    STRIDE_EV_IK_HOLD        /* no pose was reachable this tick: targets held (should not happen) */
} stride_gait_event_kind;

typedef struct {
    uint8_t kind;        /* stride_gait_event_kind */
    uint8_t status;      /* stride_fp_status */
    uint8_t primitive;   /* stride_primitive of the step */
    int8_t foot;         /* side that stepped */
    uint32_t seq;        /* footprint sequence number (STRIDE_SEQ_INTERNAL for added steps) */
    uint32_t step_index; /* steps completed before this one */
    uint32_t tick;
    stride_floor_pose requested, achieved;
} stride_gait_event;

/* One step as planned when it starts (all it needs to be evaluated at any phase). */
typedef struct {
    stride_footprint fp;        /* target, foot resolved */
    int8_t swing;               /* side moving; the other stands */
    uint8_t primitive;
    uint8_t sway_kind;          /* lone, first, later, ending: how the sway meets the neighbours */
    stride_floor_pose from, to, stance;
    stride_pose from_sole, to_sole, stance_sole; /* the three as sole poses (the feet that stay put, every tick) */
    int32_t n_ticks;
    float T, T_base;            /* s: this step, and the base step time it was planned from */
    float ds0, ds1;             /* share of the step in double support before and after the swing */
    float clearance, foot_angle, sway, sway_c;
    float sway_ch, sway_rate1;  /* cosh(sway_c), and the walk profile's slope at the step's end (per step, not per tick) */
    float v_end[2];             /* the sway's rate at the step's end (x, y, per second): the next step's start */
    float p0[3], v0[3], p1[3], v1[3]; /* pelvis (x, y, yaw) Hermite ends, per second */
    float z0, z1, sx0, sx1, tp0, tp1;   /* pelvis height, style pelvis x, style torso pitch */
    float flex, twist;
    stride_floor_pose xf;       /* the frame it was aimed in: to = xf o fp (fp in the user's frame) */
} stride_step_plan;

/* A step being checked a few samples per tick (so no tick carries a whole check):
 * the next step while the current one runs, or a planner candidate. */
typedef struct {
    uint8_t active, done, status;   /* status: stride_fp_status once done */
    uint8_t kind;                   /* 0: next step (variants), 1: planner candidate (rest to rest) */
    uint8_t variant, pass;          /* next step: 0 = into the footprint after it, 1 = ending at rest; pass 1 = slowed */
    int16_t sample;
    float ratio;
    float prev[2][STRIDE_LEG_DOF];
    stride_step_plan plan;
    /* the inputs the result holds for */
    stride_floor_pose feet[2];
    float pel[3], vel[5], style[3];
    float pv[STRIDE_GP_COUNT];
    stride_footprint head, next;    /* user frame */
    int8_t has_next, last_foot;
    stride_floor_pose xf;           /* generator frame from the user's the step is planned in */
} stride_step_job;

typedef struct {
    float q[STRIDE_MAX_JOINTS];   /* joint targets, rad, inside the limits */
    stride_pose base;             /* pelvis (root body) in the world; the sole frames follow
                                     from q and base (stride_gait_soles) */
    uint8_t support;              /* stride_support (bit 0 left, bit 1 right): which feet carry weight */
    uint8_t mode;                 /* stride_gait_mode */
    uint8_t primitive;            /* of the current step */
    int8_t swing;                 /* side in the air or about to be, -1 when none */
    float phase;                  /* 0..1 through the current step, 0 when none */
    stride_vec3 zmp;              /* planned ZMP on the floor, world */
    uint32_t step_index;          /* steps completed */
    uint32_t tick;
    float micro_scale;            /* share of the micro parameters applied (1 unless IK forced less) */
    uint16_t events;              /* events waiting to be drained */
} stride_gait_out;

typedef struct {
    stride_step_limits lim;
    float H;                       /* standing height: pelvis origin above the sole, straight leg */
    float com_share;               /* sideways centre-of-mass motion per unit of pelvis motion (feet planted) */
    float com_share_bare;          /* ... of the model alone (no loads) */
    float com_height, com_ref_pelvis; /* centre-of-mass height when standing at pelvis height com_ref_pelvis */
    uint8_t mode;
    uint32_t tick;
    stride_fp_queue queue;
    stride_floor_pose feet[2];     /* where each sole stands now (floor poses) */
    stride_floor_pose planned[2];  /* where they will stand after every queued footprint */
    int8_t last_foot, planned_last_foot;
    int8_t in_step;
    int8_t stop_requested;
    int8_t hold_start;             /* set by the caller each tick: 1 = do not begin a walk from standing
                                      yet (balance is still settling on a new load) */
    int32_t step_tick;             /* ticks into the current step */
    stride_step_plan step;
    float vel[5];                  /* pelvis path (x, y, yaw) rate, then the sway's (x, y) rate, at the end of the last step */
    float pel[3];                  /* pelvis (x, y, yaw) at the end of the last step */
    float style[3];                /* current pelvis height, style pelvis x, style torso pitch */
    float q[STRIDE_MAX_JOINTS];
    stride_pose base;
    /* transitions */
    int32_t tr_ticks, tr_tick;
    float tr_from[STRIDE_MAX_JOINTS];
    stride_floor_pose origin;      /* mid-pose the robot rests / stands on */
    /* planner */
    stride_path path;
    int8_t path_shrink;
    uint8_t path_status;
    uint32_t path_seq;
    /* events */
    stride_gait_event ev[STRIDE_GAIT_EVENT_DEPTH];
    uint16_t ev_head, ev_count;
    uint32_t ev_dropped;
    uint32_t steps_done;
    float micro_share;             /* share of the micro parameters applied last tick */
    float micro_lo[STRIDE_GP_N_MICRO], micro_hi[STRIDE_GP_N_MICRO]; /* their ranges (stride_gait_param_range) */
    stride_step_job job;           /* the next step, checked ahead */
    stride_step_job pjob;          /* the planner's candidate */
    uint32_t sync_checks;          /* whole-step checks a tick had to do at once (nothing checked ahead) */
    uint32_t ik_solves;            /* leg IK solves so far (ticks and pushes): the dominant cost, for budgets */
    /* placement feedback (stride_gait_measured): footprints, `planned` and the planner are in
     * the user's frame, the generator (feet, steps, pelvis, base) in its own; xf maps the
     * first onto the second (footprint f is stepped to xf o f) and absorbs each landing's error
     * as the servos' present positions measure it, so the generator's feet stay continuous */
    stride_floor_pose xf;
    float q_meas[STRIDE_MAX_JOINTS];
    float place_gain;              /* share of a measured landing error corrected (0: off) */
    uint8_t meas_valid;
    uint32_t place_updates;        /* landings measured so far */
    uint32_t place_fallbacks;      /* steps taken uncorrected (the corrected target failed the check) */
    stride_floor_pose place_err;   /* last landing: commanded sole in the measured one's frame */
    stride_floor_pose req[2];      /* each foot's last footprint as requested (user frame) */
} stride_gait;

/* Start at rest (joints at q_rest) on the floor at `origin` (mid-point between the soles). */
void stride_gait_init(const stride_model *m, stride_gait *g, const stride_gait_params *p, const stride_floor_pose *origin);
/* Start already standing (feet side by side at step_width about `origin`). */
void stride_gait_init_standing(const stride_model *m, stride_gait *g, const stride_gait_params *p,
                               const stride_floor_pose *origin);
/* Size the sideways sway again for these body masses and centres of mass (body frames; the
 * bodies with their loads, stride_dyn_bodies), or the model's own when NULL: com_share, how
 * much of the centre of mass moves with the pelvis. The pendulum height (com_height) is the
 * bare body's in both cases (measured in MuJoCo, sizing it for a backpack too shrinks the
 * sway past what the loaded robot needs). Steps planned from now on use them. */
void stride_gait_measure_com(const stride_model *m, stride_gait *g, const stride_gait_params *p, const float *mass,
                             const stride_vec3 *com);
int stride_gait_stand_up(const stride_model *m, stride_gait *g, const stride_gait_params *p);
int stride_gait_sit_down(const stride_model *m, stride_gait *g);

/* Queue an explicit footprint: checked against where the feet will be (geometry and the
 * planned step sampled through the leg IK); refused with the reason, queue untouched. */
stride_fp_status stride_gait_push(const stride_model *m, stride_gait *g, const stride_gait_params *p, const stride_footprint *fp);
/* Higher-level requests, planned into footprints a bounded amount per tick. seq_base
 * numbers the planned footprints (seq_base, seq_base + 1, ...). */
stride_fp_status stride_gait_walk_to(const stride_model *m, stride_gait *g, const stride_gait_params *p,
                                     const stride_floor_pose *goal, uint32_t seq_base);
stride_fp_status stride_gait_follow_path(const stride_model *m, stride_gait *g, const stride_gait_params *p,
                                         const float (*pts)[2], int n, uint32_t seq_base);
stride_fp_status stride_gait_walk_velocity(const stride_model *m, stride_gait *g, const stride_gait_params *p,
                                           float vx, float vy, float wz, uint32_t seq_base);
/* Finish the current step, drop what is queued (CANCELLED events), end with the feet side
 * by side (adding a closing step when needed). */
void stride_gait_stop(stride_gait *g);

/* One control tick: advance time by 1 / control_rate_hz and write the nominal pose. */
void stride_gait_tick(const stride_model *m, stride_gait *g, const stride_gait_params *p, stride_gait_out *out);

/* Both sole frames in the world of a gait output: the leg kinematics of out->q from
 * out->base. Not part of the tick (the controller's analysis poses every body anyway; on
 * the board the two leg chains were some 2 % of the tick): for whoever needs them. */
void stride_gait_soles(const stride_model *m, const stride_gait_out *out, stride_pose sole[2]);

int stride_gait_pop_event(stride_gait *g, stride_gait_event *ev);

/* Measured joint angles (servo present positions, rad; valid 0 when some leg servo's feedback
 * is missing) for the next tick, and the share of a landing's error to correct (0..1). At
 * each step's end the swing sole's measured pose relative to the stance sole (forward
 * kinematics of both legs) gives the landing error, which xf absorbs: later steps are aimed
 * in the generator's frame so that, by the kinematic odometry, they land on the footprints
 * as requested in the user's frame. Stance-foot slip is not seen. */
void stride_gait_measured(stride_gait *g, const float *q, int n, int valid, float gain);
/* 1 when the next tick ends a step that measures its landing (a swing step): the tick whose
 * stride_gait_measured angles place_update reads. */
int stride_gait_lands_next(const stride_gait *g);
/* A generator-frame floor pose (out.base, out.sole) in the user's frame. */
stride_floor_pose stride_gait_to_user(const stride_gait *g, const stride_floor_pose *gen);
/* 1 when standing or at rest with nothing queued or planned. */
int stride_gait_idle(const stride_gait *g);

/* Check one step (geometry, then the planned step sampled through the leg IK) as if it
 * were taken from rest to rest with parameters p. */
stride_fp_status stride_gait_check_step(const stride_model *m, const stride_gait *g, const stride_gait_params *p,
                                        int side, const stride_floor_pose *stance, const stride_floor_pose *from,
                                        const stride_footprint *to);

/* Floor pose (x, y, yaw) of a world sole pose. */
stride_floor_pose stride_floor_of_pose(const stride_pose *pose);

#endif
