/* stride_footprint: the footprint (where and how one foot lands), the fixed-size FIFO of
 * accepted footprints the gait generator consumes, and the geometric checks of one step
 * against the stance foot (reach, crossing, collision, bad numbers). The IK check of a
 * step needs the planned trajectory and lives in stride_gait (stride_gait_check_step);
 * both report with the reason codes below. Floor poses are (x, y, yaw) of a sole frame's
 * centre on the floor (z = 0), world axes per REP-103 (x forward, y left, z up). */
#ifndef STRIDE_FOOTPRINT_H
#define STRIDE_FOOTPRINT_H

#include <stdint.h>
#include "stride_model.h"

#define STRIDE_FP_QUEUE_DEPTH 32   /* accepted footprints waiting (compile-time maximum) */

typedef enum { STRIDE_FOOT_LEFT = 0, STRIDE_FOOT_RIGHT = 1, STRIDE_FOOT_AUTO = 2 } stride_foot;

typedef struct { float x, y, yaw; } stride_floor_pose;

typedef struct {
    uint32_t seq;       /* caller's sequence number, echoed in the completion event */
    int8_t foot;        /* stride_foot; AUTO = the foot that did not step last */
    float x, y, yaw;    /* sole centre and heading on the floor, m and rad (world) */
    float duration;     /* s for this step; 0 = the current step_duration parameter */
    float clearance;    /* m swing height for this step; 0 = the current parameter */
} stride_footprint;

/* Why a footprint was refused (or how a step ended). */
typedef enum {
    STRIDE_FP_OK = 0,
    STRIDE_FP_QUEUE_FULL,   /* no room in the queue: nothing was changed */
    STRIDE_FP_BAD_NUMBER,   /* non-finite value, foot not left/right/auto, duration or clearance out of range */
    STRIDE_FP_TOO_FAR,      /* beyond the step length, lateral reach or turn one step can do */
    STRIDE_FP_CROSSING,     /* lands on the far side of the stance foot (legs would cross) */
    STRIDE_FP_COLLISION,    /* the soles would overlap or pass too close (leg collision) */
    STRIDE_FP_UNREACHABLE,  /* the leg IK cannot reach a pose sampled along the planned step */
    STRIDE_FP_LIMITS,       /* a pose sampled along the step needs a joint beyond its limit */
    STRIDE_FP_NOT_WALKING,  /* the generator is not standing or walking (rest, transition) */
    STRIDE_FP_CANCELLED     /* dropped from the queue by a stop */
} stride_fp_status;

const char *stride_fp_status_str(stride_fp_status s);
/* Short machine-friendly name ("too_far", ...), used by the CLI and the Python binding. */
const char *stride_fp_status_name(stride_fp_status s);

/* FIFO of accepted footprints: entries leave in the order they entered, none is lost. */
typedef struct {
    stride_footprint item[STRIDE_FP_QUEUE_DEPTH];
    uint16_t head;      /* index of the oldest entry */
    uint16_t count;
} stride_fp_queue;

void stride_fp_queue_clear(stride_fp_queue *q);
/* Append a copy of *fp; STRIDE_FP_QUEUE_FULL (queue untouched) when there is no room. */
stride_fp_status stride_fp_queue_push(stride_fp_queue *q, const stride_footprint *fp);
/* The i-th oldest entry (0 = next to execute), or NULL. */
const stride_footprint *stride_fp_queue_peek(const stride_fp_queue *q, int i);
/* Remove the oldest entry into *out (may be NULL); 0 when empty. */
int stride_fp_queue_pop(stride_fp_queue *q, stride_footprint *out);
int stride_fp_queue_free(const stride_fp_queue *q);

/* Step limits derived from the model (and the current lateral width). */
typedef struct {
    float max_forward;   /* m, swing sole ahead of the stance sole, along the stance heading */
    float max_backward;  /* m, behind it */
    float min_lateral;   /* m, sole centres apart sideways (the soles' widths plus a margin) */
    float max_lateral;   /* m */
    float max_turn;      /* rad, heading change relative to the stance foot */
    float margin;        /* m, the least gap kept between the two sole rectangles */
} stride_step_limits;

void stride_step_limits_from_model(const stride_model *m, stride_step_limits *lim);

/* Geometric check of the swing foot `side` moving from `from` to `to` while the other
 * foot stands at `stance`: numbers, reach, crossing, and sole-rectangle clearance at the
 * target and along the straight path between. */
stride_fp_status stride_footprint_check(const stride_model *m, const stride_step_limits *lim, int side,
                                        const stride_floor_pose *stance, const stride_floor_pose *from,
                                        const stride_floor_pose *to);

/* Helpers shared by the planner and the generator. */
float stride_wrap_angle(float a);
/* `p` expressed in the frame of `ref` (x along ref's heading). */
stride_floor_pose stride_floor_relative(const stride_floor_pose *ref, const stride_floor_pose *p);
/* Compose: `rel` given in `ref`'s frame, returned in world. */
stride_floor_pose stride_floor_compose(const stride_floor_pose *ref, const stride_floor_pose *rel);
/* 1 when the two sole rectangles (centres, headings, the model's sole sizes grown by
 * `margin` on each side) overlap. */
int stride_soles_overlap(const stride_model *m, const stride_floor_pose *a, const stride_floor_pose *b, float margin);

#endif
