/* stride_dynamics: the inverse dynamics of one control tick (Ko & Badler's method on a
 * robot): recursive Newton-Euler over the model tree, O(n), with the loads and external
 * forces of a stride_payload; the ground reaction the motion requires, entering through the
 * stance foot (single support) or split between the feet by weight share (double support);
 * the dynamic and the static (same pose held still) torque of every joint; the ZMP and the
 * balance vector. float32, no malloc, no recursion; everything per tick lives in stride_dyn.
 *
 * Contract of one tick (the caller owns kin and the inputs of dyn):
 *   1. kin: base pose and q set, stride_kin_forward() run (body poses current; or
 *      stride_kin_forward_some() with the bodies stride_dyn_kin_need() marks).
 *   2. dyn->qd, dyn->qdd: joint velocities and accelerations (e.g. stride_deriv_gen_push).
 *   3. dyn->base: root (pelvis) angular velocity, origin velocity, angular acceleration and
 *      classical origin acceleration, world axes, gravity NOT included. For a robot on the
 *      ground they must agree with the stance foot being fixed; stride_dyn_base_from_stance()
 *      computes them so from qd, qdd (or difference the root pose, stride_deriv_gen_push).
 *   4. dyn->support, and dyn->zmp_plan[side] (the planned ZMP of each foot on its sole,
 *      world; stride_dyn_plan_soles() puts them at the sole centres).
 *   5. stride_dyn_bodies(m, payload, dyn)   effective mass, com and inertia per body
 *      stride_dyn_rnea(m, kin, payload, dyn) joint torques of the free tree and the
 *                                            required root wrench (dynamic and static)
 *      stride_dyn_ground(m, kin, dyn)        shares, foot wrenches, stance-rooted torques, ZMP
 *      stride_dyn_zmp_margin(m, kin, dyn)    the ZMP's margin in the support polygon (optional)
 *      stride_dyn_balance(m, kin, dyn)       balance vectors about the planned ZMP points
 *   or stride_dyn_tick(m, kin, payload, dyn), which runs the five in order.
 * Signs: tau[j] is the torque the joint's servo applies to its child body (the URDF child,
 * away from the pelvis) about the joint axis, whichever foot is the root; wrenches are what
 * the ground applies to the robot. */
#ifndef STRIDE_DYNAMICS_H
#define STRIDE_DYNAMICS_H

#include <stdint.h>
#include "stride_deriv.h"
#include "stride_kinematics.h"
#include "stride_loads.h"
#include "stride_support.h"

#define STRIDE_GRAVITY 9.81f

/* A force and a moment in world axes; the moment's reference point is stated where used. */
typedef struct {
    stride_vec3 f, n;
} stride_wrench;

typedef struct {
    /* ---- inputs, set by the caller each tick ---- */
    float qd[STRIDE_MAX_JOINTS];
    float qdd[STRIDE_MAX_JOINTS];
    stride_base_motion base;
    stride_support support;
    stride_vec3 zmp_plan[2];         /* planned ZMP per foot (the fake joint), world */
    stride_vec3 gravity;             /* world, set to (0, 0, -9.81) by stride_dyn_init */
    float share_zmp;                 /* double stance: 0 judges the feet's shares from the centre of
                                        mass projection (the paper, stride_dyn_init's default), 1 from
                                        the required wrench's ZMP, between: that far towards it */
    float sole_split;                /* double stance: 0 gives each foot its share of the whole wrench
                                        (the paper), 1 its share of the force at a point of its own sole
                                        (the lever rule, stride_dyn_init's default); see stride_dyn_ground */
    uint8_t want_alone;              /* 1 (stride_dyn_init's default): stride_dyn_ground also gives
                                        tau_static_alone; 0 leaves it as it was (the controller reads it
                                        only standing) */

    /* ---- effective inertials, stride_dyn_bodies (model + loads) ---- */
    float mass[STRIDE_MAX_BODIES];
    stride_vec3 com[STRIDE_MAX_BODIES];       /* body frame */
    float inertia[STRIDE_MAX_BODIES][6];      /* about com, body axes: Ixx Iyy Izz Ixy Ixz Iyz */
    float total_mass;

    /* ---- outputs ---- */
    float tau[STRIDE_MAX_JOINTS];             /* dynamic joint torque, N.m */
    float tau_static[STRIDE_MAX_JOINTS];      /* same pose held still (gravity, loads, forces) */
    float tau_static_alone[STRIDE_MAX_JOINTS];/* leg joints: the same pose held on that foot alone
                                                 (the whole static ground wrench through its leg;
                                                 with want_alone) */
    stride_wrench ground;                     /* required total ground wrench, moment about the world origin */
    stride_wrench ground_static;
    stride_wrench foot[2];                    /* share of each foot (moment about the world origin) */
    float share[2];                           /* weight share of each foot, sum 1 (0 when NONE) */
    stride_vec3 com_world;                    /* whole-body centre of mass, loads included */
    float floor_z;                            /* height of the floor the ZMP is taken on */
    float zmp[2];                             /* x, y on the floor (valid when zmp_valid) */
    uint8_t zmp_valid;                        /* 0 when the required vertical force is ~0 or pulls */
    float zmp_margin;                         /* distance inside (>0) / outside (<0) the support polygon
                                                 (stride_dyn_zmp_margin) */
    stride_vec3 balance;                      /* balance vector b (N.m): weighted over the feet */
    stride_vec3 balance_foot[2];              /* moment of each foot's wrench about its planned ZMP */

    /* ---- scratch of the passes ---- */
    /* body axes, about the body's own origin: motion, then the subtree's wrench, first
     * moment (mass times centre of mass) and mass; gravity's upward acceleration. One
     * record a body, so a pass reaches all of a body's vectors from one address. */
    struct {
        stride_vec3 w, dw, acc, up, f, n, h;
        float msub;
    } b[STRIDE_MAX_BODIES];
    /* the whole robot's wrench, world axes, moment about the root origin, and the same
     * held still */
    stride_vec3 f_total, n_total, f_static, n_static;

    /* ---- still chains (stride_dyn_rnea), kept from tick to tick ---- */
    /* The end of a chain of bodies off the legs (an arm, a head) whose joints all hold still
     * (qd = qdd = 0: the arms while the robot walks) moves as one rigid body with its parent.
     * Its joints' torques are then linear in that parent's motion (its acceleration, angular
     * acceleration and the six products of its angular velocity's components), with
     * coefficients made once for the pose, and its wrench on the parent is that of one rigid
     * body: the passes skip its bodies. stride_dyn_bodies finds the chains and drops the
     * coefficients (the inertials they were made from changed). */
    uint8_t chain[STRIDE_MAX_BODIES];          /* each chain's first body: its subtree is a chain
                                                  without a leg joint, its parent's is not */
    uint8_t n_chains;
    uint8_t chain_next[STRIDE_MAX_BODIES];     /* the next body down a chain (0: its end) */
    uint8_t still_root[STRIDE_MAX_BODIES];     /* body i's coefficients: made in the still part of a
                                                  chain from this body (0: none) */
    float still_q[STRIDE_MAX_JOINTS];          /* joint j's angle they were made at */
    float still_c[STRIDE_MAX_JOINTS][12];      /* joint j's torque: this . (acc, dw, wx wx, wy wy, wz wz,
                                                  wx wy, wy wz, wz wx) of the root's parent, its axes */
    float still_sub[STRIDE_MAX_BODIES][10];    /* body i and the rest of its chain as one body: mass,
                                                  first moment and inertia (Ixx Iyy Izz Ixy Ixz Iyz)
                                                  about the part's parent's origin, in its axes */
} stride_dyn;

/* Zero everything, gravity (0, 0, -9.81), support BOTH. */
void stride_dyn_init(stride_dyn *dyn);

/* Root motion that keeps the stance foot's sole fixed in the world (zero twist and zero
 * acceleration) given kin (forward run), dyn->qd and dyn->qdd. Writes dyn->base. */
void stride_dyn_base_from_stance(const stride_model *m, const stride_kin *kin, int side, stride_dyn *dyn);

/* Planned ZMP of each foot at its sole centre (a default until the gait plans them). */
void stride_dyn_plan_soles(const stride_model *m, const stride_kin *kin, stride_dyn *dyn);

/* Effective mass, centre of mass and inertia of every body: model plus active loads
 * (parallel axis theorem). payload may be NULL. */
void stride_dyn_bodies(const stride_model *m, const stride_payload *payload, stride_dyn *dyn);

/* The bodies whose world poses (kin->body) the stages of a tick read, marked in need: the
 * root; the legs (the soles, the ground stage's leg joints); a joint whose rotation is not a
 * plane rotation about a coordinate axis (the passes go through world axes there); the
 * bodies of payload's loads and forces (the RNEA's force paths, stride_balance_update); each
 * with its parents. The rest need only the joints' cos and sin: stride_kin_forward_some
 * with this set leaves their poses out. payload may be NULL. */
void stride_dyn_kin_need(const stride_model *m, const stride_payload *payload, uint8_t need[STRIDE_MAX_BODIES]);

/* Outward pass (velocities, accelerations) and inward pass (forces, torques) with the
 * root free: tau and tau_static of a tree hanging from the root, and the wrench the
 * environment must apply to make that motion (dyn->ground, ground_static, whole robot).
 * External forces of payload (may be NULL) act on their bodies. */
void stride_dyn_rnea(const stride_model *m, const stride_kin *kin, const stride_payload *payload, stride_dyn *dyn);

/* Support: shares from the centre of mass, each foot's ground wrench, the torques of the
 * supporting legs re-rooted at their feet (the ground wrench enters there), the ZMP of
 * the total wrench. NONE leaves the torques of the free tree (nothing pushes back). It
 * corrects tau in place: run it once per stride_dyn_rnea. zmp_margin is left to the next
 * stage (NAN; -INFINITY when there is no valid ZMP). */
void stride_dyn_ground(const stride_model *m, const stride_kin *kin, stride_dyn *dyn);

/* The ZMP's margin in the support polygon (dyn->zmp_margin), after stride_dyn_ground: for
 * analysis and inspection. The controller's tick does not read it and leaves it out (the
 * polygon of two soles is a hull of eight corners, some 600 instructions). */
void stride_dyn_zmp_margin(const stride_model *m, const stride_kin *kin, stride_dyn *dyn);

/* Balance vector: moment of each foot's ground wrench about its planned ZMP
 * (balance_foot), and b = sum over feet of share * (moment of the total wrench about that
 * foot's planned ZMP), i.e. the total wrench's moment about the share-weighted planned ZMP.
 * b = 0 when the real ZMP is the planned one and nothing twists about z. */
void stride_dyn_balance(const stride_model *m, const stride_kin *kin, stride_dyn *dyn);

/* The stages in order: bodies, RNEA, ground, ZMP margin, balance. */
void stride_dyn_tick(const stride_model *m, const stride_kin *kin, const stride_payload *payload, stride_dyn *dyn);

#endif
