/* stride_kinematics: forward kinematics of every body, whole-body centre of mass, sole
 * poses, and the analytic (Newton-polished) inverse kinematics of each 6-DOF leg.
 * Stage functions take (model, data) in the manner of MuJoCo and allocate nothing. */
#ifndef STRIDE_KINEMATICS_H
#define STRIDE_KINEMATICS_H

#include "stride_model.h"

typedef struct {
    stride_pose base;                       /* root body in the world */
    float q[STRIDE_MAX_JOINTS];             /* joint positions, rad */
    stride_pose body[STRIDE_MAX_BODIES];    /* world pose of every body frame */
    float qcs[STRIDE_MAX_JOINTS][2];        /* cos q, sin q of each joint (the dynamics' plane rotations) */
    float qcs_at[STRIDE_MAX_JOINTS];        /* the angle qcs was made for, and (qcs_kept bit j) that it may */
    uint32_t qcs_kept;                      /* be kept: a body left unposed whose joint has not moved */
    stride_pose sole[2];                    /* world pose of each sole frame (stride_kin_sole), left first */
    stride_vec3 com;                        /* whole-body centre of mass, world */
    float mass;                             /* total mass, kg */
} stride_kin;

/* World pose of every body from kin->base and kin->q, and of the two soles (kin->sole: the
 * support polygon, the ground stage and the planned ZMP read them several times a tick). */
void stride_kin_forward(const stride_model *m, stride_kin *kin);
/* The same for the bodies marked in need[body] only (a marked body's parent marked too, and
 * the feet: stride_dyn_kin_need makes such a set); the others keep the poses they had.
 * Every joint's cos and sin (qcs) and both soles, as stride_kin_forward. */
void stride_kin_forward_some(const stride_model *m, stride_kin *kin, const uint8_t *need);
/* Whole-body centre of mass from kin->body (run stride_kin_forward first). */
void stride_kin_com(const stride_model *m, stride_kin *kin);
/* The same for other body masses and centres of mass (body frames; e.g. with loads,
 * stride_dyn_bodies), the model's where NULL: the centre into *out, the total mass returned. */
float stride_kin_com_of(const stride_model *m, const stride_kin *kin, const float *mass, const stride_vec3 *com,
                        stride_vec3 *out);
/* World pose of a foot's sole frame from kin->body. */
stride_pose stride_kin_sole(const stride_model *m, const stride_kin *kin, int side);

/* Sole pose in the pelvis (root) frame for the six joint angles of one leg. */
stride_pose stride_leg_fk(const stride_model *m, int side, const float q[STRIDE_LEG_DOF]);

typedef enum {
    STRIDE_IK_OK = 0,
    STRIDE_IK_UNREACHABLE,     /* too far or too near the hip for the leg */
    STRIDE_IK_LIMITS,          /* a solution exists only beyond a joint limit */
    STRIDE_IK_NO_CONVERGENCE,  /* near a singularity: residual stayed above tolerance */
    STRIDE_IK_BAD_INPUT        /* non-finite target or side out of range */
} stride_ik_status;

/* Leg joint angles that put the sole frame at `sole` (pelvis frame). On success writes
 * q_out (hip yaw .. ankle roll, inside the joint limits); on failure leaves q_out as it
 * was and returns why. Residual after success: < 2e-6 m and < 2e-6 rad. */
stride_ik_status stride_leg_ik(const stride_model *m, int side, const stride_pose *sole,
                               float q_out[STRIDE_LEG_DOF]);
const char *stride_ik_status_str(stride_ik_status s);

/* 1 when the IK's closed form alone meets its tolerance on this leg of the model (axes
 * exactly yaw-roll-pitch / pitch / pitch-roll through the hip and ankle points, as the
 * closed form assumes): checked on sample poses across the joint ranges, each at half
 * of the tolerance. The loader records it (stride_leg_geom.seed_exact); the IK then takes a
 * seed that needed no clamping without verifying it on the chain. */
int stride_leg_seed_exact(const stride_model *m, int side);

#endif
