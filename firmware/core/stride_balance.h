/* stride_balance: balance control (the paper's Dyncontrol, first half). Every tick, from
 * the inverse dynamics' balance vector b (the moment of the required ground wrench about
 * the planned ZMP), it moves the pelvis perpendicular to b (alpha b') and bends the torso
 * along b (beta b) for the next tick, so the ZMP the motion needs returns to the planned
 * one; loads and external forces enter through b at once. It owns the correction state,
 * the per-axis pelvis limits scaled from the model (the paper's 5 / 10 / 2 cm for a human),
 * the step-periodic torso gain and the per-step lateral sway measurement that narrows the
 * next step when a step swayed too much.
 *
 * Gains are rates (1/s) so one default serves every robot of the class: the pelvis moves
 * the centre of mass towards cancelling the ZMP error at alpha per second; the torso takes
 * what the pelvis limits leave, at up to beta per second mid-step. b is low-passed with a
 * time constant above alpha * z_com / g: without it the loop is unstable, because moving the
 * centre of mass first pushes the ZMP the other way (the cart-table's inverse response). */
#ifndef STRIDE_BALANCE_H
#define STRIDE_BALANCE_H

#include "stride_dynamics.h"
#include "stride_gait.h"

typedef struct {
    /* constant, from the model (stride_balance_init) */
    float lim[3];          /* pelvis translation limits x, y, z (m) */
    float torso_lim[2];    /* torso roll, pitch limits (rad) */
    float torso_share[2];  /* centre-of-mass shift (m) per rad of torso roll (y) and pitch (x), signed */
    float com_height;      /* m above the soles, standing */
    float com_share;       /* centre-of-mass shift per unit of pelvis shift (the gait measured it) */
    float err_lim;         /* m: largest ZMP error one tick counts (half the sole) */
    /* state */
    float b[3];            /* balance vector of this tick about the planned ZMP, world (N.m) */
    float b_filt[3];       /* low-passed balance vector, world (N.m) */
    float pelvis[3];       /* pelvis correction, heading frame (x forward, y left, z up), m */
    float torso[2];        /* torso correction roll, pitch (rad) */
    float zmp_err[2];      /* last ZMP error the correction acted on, heading frame (m) */
    float settle_err;      /* m: the larger of this tick's unfiltered ZMP error and zmp_err (0 while
                              inactive): how far balance still is from what the robot carries */
    float applied_pelvis[2], applied_torso[2]; /* what the pose gets: the correction smoothed, so
                              its velocity never jumps (a jump is an acceleration spike) */
    /* lateral sway of the current step: whole-body centre of mass, heading frame */
    float sway_min, sway_max;
    float last_sway;       /* peak-to-peak of the last finished step (m) */
    uint32_t step_index;   /* step the sway belongs to */
    float decay_dt, decay; /* the let-go factor exp(-dt / 0.2 s) for the last dt (expf is a call) */
} stride_balance;

typedef struct {
    float alpha;           /* 1/s: pelvis correction rate (0 switches the pelvis part off) */
    float beta;            /* 1/s: peak torso correction rate (0 switches the torso part off) */
    float ds_gain;         /* share of both rates applied in double stance */
    float nominal;         /* 0..1: share of the nominal gait's own imbalance corrected (1: all of
                              b; 0: only what loads and external forces add) */
} stride_balance_gains;

void stride_balance_init(const stride_model *m, const stride_gait *g, stride_balance *bal);
/* Forget the correction (rest, transitions, after a fault). */
void stride_balance_reset(stride_balance *bal);
/* One tick after the inverse dynamics of the pose in out: update the correction for the
 * next tick from dyn's balance vector. active = 0 lets the correction decay to zero. */
void stride_balance_update(const stride_model *m, stride_balance *bal, const stride_balance_gains *k,
                           const stride_kin *kin, const stride_payload *pl, const stride_dyn *dyn,
                           const stride_gait_out *out, float dt, int active);
/* Write the correction into the micro parameters (added to the user's values in p). */
void stride_balance_apply(const stride_balance *bal, float micro[STRIDE_GP_N_MICRO]);

#endif
