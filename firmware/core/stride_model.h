/* stride_model: the constant robot description the controller runs on (the analogue of
 * MuJoCo's mjModel). Compiled on the host from URDF + YAML by `stride model compile` into a
 * versioned little-endian blob; stride_model_load() parses and validates that blob into this
 * struct and derives what the kinematics needs. Nothing in core hard-codes a robot: every
 * count, length and mass comes from here, bounded by the compile-time maxima below. */
#ifndef STRIDE_MODEL_H
#define STRIDE_MODEL_H

#include <stddef.h>
#include <stdint.h>
#include "stride_math.h"

#define STRIDE_MAX_JOINTS 32
#define STRIDE_MAX_BODIES (STRIDE_MAX_JOINTS + 1)
#define STRIDE_MAX_ARM_JOINTS 4
#define STRIDE_NAME_LEN 24
#define STRIDE_LEG_DOF 6
#define STRIDE_WAIST_DOF 3

#define STRIDE_MODEL_MAGIC 0x4D525453u /* "STRM" little-endian */
#define STRIDE_MODEL_VERSION 3u

enum stride_side { STRIDE_LEFT = 0, STRIDE_RIGHT = 1 };

/* Order of the joints of one leg, hip to ankle. */
enum stride_leg_joint {
    STRIDE_HIP_YAW = 0, STRIDE_HIP_ROLL, STRIDE_HIP_PITCH, STRIDE_KNEE, STRIDE_ANKLE_PITCH, STRIDE_ANKLE_ROLL
};
enum stride_waist_joint { STRIDE_WAIST_YAW = 0, STRIDE_WAIST_ROLL, STRIDE_WAIST_PITCH };

/* Available torque of one direction of a joint (comfort control's strength):
 * tau_avail(q, qd) = (c[0] + c[1] q + c[2] q^2) * max(0, 1 - |qd| / speed0), in N.m,
 * before the run-time strength scale. For a servo, c = {stall * derating, 0, 0} and
 * speed0 is its no-load speed. */
typedef struct {
    float c[3];
    float speed0; /* rad/s at which strength reaches zero */
} stride_strength;

/* stride_joint.axis_kind: which unit coordinate axis a joint axis is exactly (the usual
 * case, which the chains turn into a rotation of two columns). */
enum { STRIDE_AXIS_TEST = 0, STRIDE_AXIS_X, STRIDE_AXIS_Y, STRIDE_AXIS_Z, STRIDE_AXIS_OTHER };
static inline uint8_t stride_axis_kind(stride_vec3 a)
{
    if (a.x == 1.0f && a.y == 0.0f && a.z == 0.0f) return STRIDE_AXIS_X;
    if (a.x == 0.0f && a.y == 1.0f && a.z == 0.0f) return STRIDE_AXIS_Y;
    if (a.x == 0.0f && a.y == 0.0f && a.z == 1.0f) return STRIDE_AXIS_Z;
    return STRIDE_AXIS_OTHER;
}
/* A rotation with a unit diagonal is the identity. */
static inline int stride_unit_diagonal(const stride_mat3 *R) { return R->m[0] == 1.0f && R->m[4] == 1.0f && R->m[8] == 1.0f; }

typedef struct {
    char name[STRIDE_NAME_LEN];
    int16_t parent;         /* body index of the parent (0 = root); always < own body index */
    stride_pose origin;     /* parent body frame -> this joint's (= child body's) frame at q = 0 */
    stride_vec3 axis;       /* unit rotation axis in the child frame */
    float lower, upper;     /* position limits, rad */
    float vel_limit;        /* rad/s */
    float effort_limit;     /* N.m (URDF) */
    float q_rest;           /* rest (sitting / powered-down) pose, rad, inside [lower, upper] (the loader checks) */
    /* servo */
    uint8_t servo_id;
    uint16_t servo_model;   /* Dynamixel model number */
    int8_t direction;       /* +1 or -1: servo angle = direction * q + offset */
    /* derived by the loader, so the per-tick chains need not test the floats each time
     * (0 for a joint built otherwise: they then test as before) */
    uint8_t axis_kind;      /* STRIDE_AXIS_X/Y/Z when axis is exactly that unit axis, else STRIDE_AXIS_TEST */
    uint8_t origin_plain;   /* 1: origin.R has a unit diagonal (the identity), 2: not, 0: test */
    uint8_t chain_kind;     /* STRIDE_AXIS_X/Y/Z: a plane rotation about that axis (origin_plain 1 and
                               axis_kind that axis), STRIDE_AXIS_OTHER otherwise, 0: test */
    float offset;           /* rad */
    float stiffness;        /* N.m/rad of the servo's position loop (compliance compensation) */
    uint16_t p_gain;        /* Position P Gain the servo is set to (the stiffness is computed from it) */
    stride_strength strength_pos, strength_neg; /* flexion (+q) and extension (-q) */
} stride_joint;

/* The loader's notes of a joint (stride_joint.axis_kind, origin_plain, chain_kind), or, for
 * one built without the loader (0), worked out from its axis and origin. */
static inline uint8_t stride_joint_axis_kind(const stride_joint *j)
{
    return j->axis_kind ? j->axis_kind : stride_axis_kind(j->axis);
}
static inline int stride_joint_origin_plain(const stride_joint *j)
{
    return j->origin_plain ? j->origin_plain == 1 : stride_unit_diagonal(&j->origin.R);
}
static inline uint8_t stride_chain_kind_of(const stride_joint *j)
{
    return stride_joint_origin_plain(j) ? stride_joint_axis_kind(j) : (uint8_t)STRIDE_AXIS_OTHER;
}
static inline uint8_t stride_chain_kind(const stride_joint *j)
{
    return j->chain_kind ? j->chain_kind : stride_chain_kind_of(j);
}

typedef struct {
    char name[STRIDE_NAME_LEN];
    float mass;             /* kg, > 0 */
    stride_vec3 com;        /* centre of mass in the body frame */
    float inertia[6];       /* about the com in body axes: Ixx Iyy Izz Ixy Ixz Iyz */
} stride_body;

/* Foot sole: a rectangle in the foot (ankle-roll child) body's frame. */
typedef struct {
    stride_pose frame;      /* sole centre, x forward along the sole, z out of the sole */
    float length, width;    /* m */
} stride_sole;

typedef struct {
    float control_rate_hz;
    float step_length;      /* m, nominal forward step */
    float step_width;       /* m, lateral distance between the feet centres when standing */
    float step_duration;    /* s, one step (single + double support) */
    float double_support;   /* share of the step in double support, 0..1 */
    float foot_clearance;   /* m */
    float pelvis_height;    /* m, nominal sole-to-pelvis-origin height while walking */
    float max_step_length;  /* m */
    float max_step_turn;    /* rad per step */
} stride_gait_defaults;

/* Leg geometry derived at load time for the analytic IK. */
typedef struct {
    stride_vec3 hip;        /* intersection of the hip axes, pelvis frame, q = 0 */
    stride_vec3 knee;       /* a point on the knee axis, pelvis frame, q = 0 */
    stride_vec3 ankle;      /* intersection of the ankle axes, pelvis frame, q = 0 */
    stride_pose ankle_to_sole; /* sole frame in the foot body frame */
    stride_pose sole_to_ankle; /* its inverse (the IK seed starts from a sole pose) */
    stride_pose sole0;      /* sole frame in the pelvis frame at q = 0 */
    float thigh, shank;     /* |knee-hip|, |ankle-knee| */
    float knee_bias0;       /* interior angle offset hip-knee-ankle at q = 0 */
    float knee_bias_cos, knee_bias_sin; /* of knee_bias0 (the IK seed composes angles without trig) */
    float length;           /* |ankle-hip| at q = 0 (fully straight) */
    float axis_sign[STRIDE_LEG_DOF]; /* +1/-1: joint axis along or against z,x,y,y,y,x */
    stride_vec3 ankle_in_foot; /* the ankle point in the foot body frame */
    uint8_t seed_exact;     /* 1: the closed form reproduces this leg's chain (stride_leg_seed_exact) */
    uint8_t limits_in_pi;   /* 1: every joint's limits inside [-pi, pi] (a wrapped angle needs no other check) */
} stride_leg_geom;

typedef struct {
    char name[STRIDE_NAME_LEN];
    int n_joints;
    int n_bodies;                         /* n_joints + 1; body 0 is the root (pelvis) */
    stride_joint joints[STRIDE_MAX_JOINTS]; /* joint j moves body j + 1 */
    stride_body bodies[STRIDE_MAX_BODIES];
    int8_t leg[2][STRIDE_LEG_DOF];        /* joint index per leg joint */
    int8_t waist[STRIDE_WAIST_DOF];       /* -1 when the model has no such joint */
    int8_t arm[2][STRIDE_MAX_ARM_JOINTS]; /* -1 padded */
    int8_t torso_body;                    /* body carrying the torso (loads, wind); root if no waist */
    stride_sole sole[2];
    stride_gait_defaults gait;
    /* derived by stride_model_load */
    float total_mass;
    stride_leg_geom leg_geom[2];
    float rest_q[STRIDE_MAX_JOINTS];      /* joints[j].q_rest side by side: a whole pose in one copy */
} stride_model;

/* Result codes of the loader: the first problem found, with the offending element. */
typedef enum {
    STRIDE_MODEL_OK = 0,
    STRIDE_MODEL_ERR_SHORT,       /* blob shorter than its fields */
    STRIDE_MODEL_ERR_MAGIC,
    STRIDE_MODEL_ERR_VERSION,
    STRIDE_MODEL_ERR_COUNT,       /* joint count out of range */
    STRIDE_MODEL_ERR_PARENT,      /* parent index not before the body */
    STRIDE_MODEL_ERR_AXIS,        /* axis not unit length */
    STRIDE_MODEL_ERR_ROTATION,    /* origin rotation not orthonormal */
    STRIDE_MODEL_ERR_LIMITS,      /* lower > upper or non-finite */
    STRIDE_MODEL_ERR_MASS,        /* non-positive or non-finite mass / inertia */
    STRIDE_MODEL_ERR_LEG,         /* leg joint index invalid or not a hip-to-ankle chain */
    STRIDE_MODEL_ERR_LEG_GEOMETRY,/* hip or ankle axes do not intersect, axes not as required */
    STRIDE_MODEL_ERR_INDEX,       /* waist/arm/torso index invalid */
    STRIDE_MODEL_ERR_GAIT,        /* gait default out of range */
    STRIDE_MODEL_ERR_TRAILING,    /* bytes after the last field */
    STRIDE_MODEL_ERR_CRC          /* checksum mismatch */
} stride_model_status;

typedef struct {
    stride_model_status status;
    int element;                  /* joint/body index the error is about, or -1 */
} stride_model_result;

/* Parse and validate a compiled model blob. On error *out is left zeroed. */
stride_model_result stride_model_load(stride_model *out, const uint8_t *blob, size_t len);
/* CRC-32 (IEEE, reflected) of the blob's payload, as its header carries it. */
uint32_t stride_model_crc32(const uint8_t *p, size_t n);
const char *stride_model_status_str(stride_model_status s);
int stride_model_joint_index(const stride_model *m, const char *name);

/* Default model linked into the firmware image (firmware/models/<name>.c). */
extern const uint8_t stride_model_default_blob[];
extern const size_t stride_model_default_blob_len;

#endif
