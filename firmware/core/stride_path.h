/* stride_path: turns the higher-level walking requests into footprints, one at a time
 * (bounded work per call, so the generator can plan incrementally, one candidate per tick):
 *  - walk to a goal floor pose (a straight line is assumed: turn to face it, walk, turn
 *    to the goal heading; near or sideways goals are reached by stepping without turning);
 *  - follow a path given by spline control points (Catmull-Rom chain, 2..STRIDE_PATH_MAX_POINTS);
 *  - walk at a velocity (vx, vy, yaw rate) until stopped.
 * Step length, lateral width and turn come from the current meta parameters and the model's
 * limits; a step the generator's checks refuse is asked for again smaller (`shrink`).
 * On a straight line a path and a walk-to produce the same footprints (the same arc-length
 * stepping code), which is what makes curved-path walking equal the straight walk there. */
#ifndef STRIDE_PATH_H
#define STRIDE_PATH_H

#include "stride_footprint.h"

#define STRIDE_PATH_MAX_POINTS 32
#define STRIDE_PATH_SUBSAMPLES 16   /* arc-length table entries per spline segment */
#define STRIDE_PATH_TABLE ((STRIDE_PATH_MAX_POINTS - 1) * STRIDE_PATH_SUBSAMPLES + 1)
#define STRIDE_PATH_MAX_SHRINK 5    /* a candidate is halved at most this many times */

typedef enum { STRIDE_PATH_IDLE = 0, STRIDE_PATH_WALK_TO, STRIDE_PATH_SPLINE, STRIDE_PATH_VELOCITY } stride_path_mode;

typedef enum {
    STRIDE_PATH_PH_TURN_IN = 0, /* turn in place to the curve's start heading */
    STRIDE_PATH_PH_TRAVEL,      /* arc-length stepping along the curve */
    STRIDE_PATH_PH_CONVERGE,    /* step (omnidirectionally) onto the goal pose, feet side by side */
    STRIDE_PATH_PH_DONE
} stride_path_phase;

/* Per-call inputs taken from the generator's current parameters. */
typedef struct {
    float step_length;   /* m, meta parameter */
    float step_width;    /* m, meta parameter */
    float step_duration; /* s, for the velocity mode */
} stride_path_params;

typedef struct {
    uint8_t mode;
    uint8_t phase;
    uint8_t omni;            /* walk-to by stepping without turning to face the goal */
    uint8_t stopping;        /* velocity mode: close the feet, then done */
    stride_floor_pose goal;  /* end pose (mid-point between the soles, heading) */
    float vx, vy, wz;        /* velocity mode, m/s, m/s, rad/s */
    /* the curve, as an arc-length table of the Catmull-Rom chain (or a straight line) */
    int n_table;
    float tx[STRIDE_PATH_TABLE], ty[STRIDE_PATH_TABLE], ts[STRIDE_PATH_TABLE], th[STRIDE_PATH_TABLE];
    float s_total;
    float s_stance;          /* arc position of the last foot placed along the curve */
    /* candidate awaiting commit */
    float pending_s;
    uint8_t pending_phase_end;
} stride_path;

void stride_path_clear(stride_path *pl);
/* Start requests from the current mid-pose of the feet. Return STRIDE_FP_OK or
 * STRIDE_FP_BAD_NUMBER (non-finite input, too few or too many points). */
stride_fp_status stride_path_walk_to(stride_path *pl, const stride_floor_pose *start, const stride_floor_pose *goal,
                                     float step_length);
stride_fp_status stride_path_spline(stride_path *pl, const stride_floor_pose *start, const float (*pts)[2], int n);
stride_fp_status stride_path_velocity(stride_path *pl, float vx, float vy, float wz);
/* Velocity mode: bring the feet side by side, then finish. Other modes: finish now. */
void stride_path_stop(stride_path *pl);
int stride_path_active(const stride_path *pl);

/* The next footprint given where the feet will be (`feet`, world floor poses after every
 * step already accepted) and the foot that stepped last. `shrink` (0..) halves the step.
 * Returns 1 with *fp filled (foot set, seq 0, duration and clearance 0), 0 when the request
 * is finished. Bounded work: no loop over the path length. */
int stride_path_next(const stride_model *m, stride_path *pl, const stride_step_limits *lim, const stride_path_params *pp,
                     const stride_floor_pose feet[2], int last_foot, int shrink, stride_footprint *fp);
/* The candidate from the last stride_path_next was accepted: advance the request. */
void stride_path_commit(stride_path *pl);

/* The curve point and heading at arc length s (clamped to [0, s_total]). */
stride_floor_pose stride_path_curve_at(const stride_path *pl, float s);
/* Mid-pose of two feet: average position, heading half-way between theirs. */
stride_floor_pose stride_floor_mid(const stride_floor_pose *a, const stride_floor_pose *b);

#endif
