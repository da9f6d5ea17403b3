/* stride_params: the table of run-time parameters (ID, name, unit, range, default) and
 * the live values. The host link reads and writes them by ID (ParamGet/ParamSet, range
 * checked here); the controller reads them by index every tick (p->v[STRIDE_P_ALPHA]).
 * IDs are part of the wire protocol (docs/protocol.md): never renumber, only add. */
#ifndef STRIDE_PARAMS_H
#define STRIDE_PARAMS_H

#include <stdint.h>
#include "stride_model.h"

/* X(index name, wire ID, name, unit, min, max, default). Control parameters 1-12 are the
 * method's: micro (pelvis translation and rotation, torso rotation; offsets from the
 * normal gait, updated each tick) and meta (step length, foot angle, lateral width;
 * applied from the next step). Pelvis translation limits follow the paper (5, 10, 2 cm). */
#define STRIDE_PARAM_LIST(X)                                                                   \
    X(PELVIS_X,         1, "pelvis_x",          "m",       -0.05f,  0.05f,   0.0f)             \
    X(PELVIS_Y,         2, "pelvis_y",          "m",       -0.10f,  0.10f,   0.0f)             \
    X(PELVIS_Z,         3, "pelvis_z",          "m",       -0.10f,  0.02f,   0.0f)             \
    X(PELVIS_ROLL,      4, "pelvis_roll",       "rad",     -0.35f,  0.35f,   0.0f)             \
    X(PELVIS_PITCH,     5, "pelvis_pitch",      "rad",     -0.35f,  0.35f,   0.0f)             \
    X(PELVIS_YAW,       6, "pelvis_yaw",        "rad",     -0.35f,  0.35f,   0.0f)             \
    X(TORSO_ROLL,       7, "torso_roll",        "rad",     -0.52f,  0.52f,   0.0f)             \
    X(TORSO_PITCH,      8, "torso_pitch",       "rad",     -0.52f,  0.79f,   0.0f)             \
    X(TORSO_YAW,        9, "torso_yaw",         "rad",     -0.52f,  0.52f,   0.0f)             \
    X(STEP_LENGTH,     10, "step_length",       "m",        0.0f,   0.30f,   0.05f)            \
    X(FOOT_ANGLE,      11, "foot_angle",        "rad",     -0.60f,  0.60f,   0.0f)             \
    X(LATERAL_WIDTH,   12, "lateral_width",     "m",       -0.05f,  0.40f,   0.07f)            \
    X(ALPHA,           20, "alpha",             "1/s",      0.0f,   50.0f,   8.0f)             \
    X(BETA,            21, "beta",              "1/s",      0.0f,   50.0f,   8.0f)             \
    X(STRENGTH_SCALE,  22, "strength_scale",    "1",        0.1f,   2.0f,    0.9f)             \
    X(COMPLIANCE,      23, "compliance_comp",   "1",        0.0f,   2.0f,    1.0f)             \
    X(COMFORT_RATE,    24, "comfort_rate",      "1",        0.0f,   1.0f,    0.15f)            \
    X(SWAY_LIMIT,      25, "sway_limit",        "1",        0.0f,   5.0f,    1.5f)             \
    X(BALANCE_NOMINAL, 26, "balance_nominal",   "1",        0.0f,   1.0f,    0.0f)             \
    X(OVERLOAD_LIMIT,  27, "overload_limit",    "1",        0.5f,   10.0f,   0.9f)             \
    X(SHARE_DYNAMIC,   28, "share_dynamic",     "1",        0.0f,   1.0f,    0.0f)             \
    X(PLACEMENT,       29, "placement_corr",    "1",        0.0f,   1.0f,    1.0f)             \
    X(HEARTBEAT_TIMEOUT,30, "heartbeat_timeout", "s",       0.05f,  10.0f,   0.5f)             \
    X(SOLE_SPLIT,      31, "sole_split",        "1",        0.0f,   1.0f,    1.0f)             \
    X(FEEDBACK_RATE,   32, "feedback_rate",     "Hz",       1.0f,   1000.0f, 50.0f)            \
    X(RATE_HEARTBEAT,  40, "rate_heartbeat",    "Hz",       1.0f,   100.0f,  10.0f)            \
    X(RATE_BALANCE,    41, "rate_balance",      "Hz",       0.0f,   1000.0f, 20.0f)            \
    X(RATE_TORQUE,     42, "rate_torque",       "Hz",       0.0f,   1000.0f, 10.0f)            \
    X(RATE_SERVO,      43, "rate_servo",        "Hz",       0.0f,   100.0f,  2.0f)             \
    X(RATE_STATS,      44, "rate_stats",        "Hz",       0.0f,   100.0f,  1.0f)             \
    X(MAX_STEP_LENGTH, 50, "max_step_length",   "m",        0.0f,   0.50f,   0.12f)            \
    X(MAX_STEP_TURN,   51, "max_step_turn",     "rad",      0.0f,   1.20f,   0.35f)            \
    X(STEP_DURATION,   52, "step_duration",     "s",        0.2f,   5.0f,    0.8f)             \
    X(DOUBLE_SUPPORT,  53, "double_support",    "1",        0.0f,   0.9f,    0.2f)             \
    X(FOOT_CLEARANCE,  54, "foot_clearance",    "m",        0.0f,   0.10f,   0.03f)            \
    X(PELVIS_HEIGHT,   55, "pelvis_height",     "m",        0.05f,  2.0f,    0.3f)             \
    X(MAX_SPEED,       56, "max_speed",         "m/s",      0.0f,   1.0f,    0.15f)            \
    X(MAX_TURN_RATE,   57, "max_turn_rate",     "rad/s",    0.0f,   2.0f,    0.5f)

typedef enum {
#define STRIDE_PARAM_ENUM(idx, id, name, unit, lo, hi, def) STRIDE_P_##idx,
    STRIDE_PARAM_LIST(STRIDE_PARAM_ENUM)
#undef STRIDE_PARAM_ENUM
    STRIDE_PARAM_COUNT
} stride_param_index;

typedef struct {
    uint16_t id;        /* wire ID */
    const char *name;
    const char *unit;   /* SI */
    float min, max, def;
} stride_param_info;

typedef struct {
    float v[STRIDE_PARAM_COUNT]; /* by stride_param_index */
} stride_params;

typedef enum {
    STRIDE_PARAM_OK = 0,
    STRIDE_PARAM_UNKNOWN,       /* no parameter has this ID */
    STRIDE_PARAM_RANGE          /* outside [min, max] or not a number */
} stride_param_status;

extern const stride_param_info stride_param_table[STRIDE_PARAM_COUNT];

/* Index of a wire ID, or -1. */
int stride_param_index_of(uint16_t id);
/* Table defaults; with a model, its gait defaults (clamped into range) replace the
 * generic ones for step length, lateral width, step duration, double support, clearance,
 * pelvis height, maximum step length and turn. */
void stride_params_init(stride_params *p, const stride_model *m);
stride_param_status stride_params_set(stride_params *p, uint16_t id, float value);
stride_param_status stride_params_get(const stride_params *p, uint16_t id, float *value);

#endif
