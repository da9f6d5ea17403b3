/* stride_comfort: comfort control (the paper's Dyncontrol, second half). Every tick it
 * counts the joints whose required torque exceeds their strength (the controller's check:
 * the motion's torque, or the pose held still, stride_strength); at the end of each step with
 * a violation it shortens the step and the foot angle and raises the pelvis during stance (a
 * straighter knee needs less knee torque), step after step until no violation remains, as
 * the paper does for any violation (a violation at a hip or ankle roll joint also narrows the
 * next step: less sideways sway; one at a stance hip roll also leans the trunk over that stance hip
 * during the step, as people do with weak hip abductors or a heavy load: the hip roll carries
 * the body above it about the lever from its centre of mass out to the hip, which neither
 * the step's length, width nor the knee changes; and it sways the pelvis a little further
 * over the stance foot, which shortens that lever for the whole body), and relaxes back towards the user's values when steps stay well inside
 * strength (the load went away). It also narrows the next step when the last one swayed too
 * much (stride_balance's measurement). When even its limits leave violations step after
 * step, the load is more than the servos can carry: it asks the controller to stop in double
 * stance. It owns the adaptation state only; the values reach the gait as meta parameters,
 * which the gait latches at step boundaries. */
#ifndef STRIDE_COMFORT_H
#define STRIDE_COMFORT_H

#include <stdint.h>
#include "stride_gait.h"

#define STRIDE_COMFORT_GIVE_UP 3   /* severe violating steps at the adaptation limits before stopping */
#define STRIDE_COMFORT_SWAY_MAX 1.12f /* most the sway is widened for a stance hip roll */
#define STRIDE_COMFORT_SEVERE 1.8f /* required / continuous strength counted severe: near stall (the default
                                      continuous-duty derating is half of stall) */

typedef struct {
    /* constant, from the model */
    float dz_max;          /* m: the most the pelvis is raised above the user's height */
    float min_scale;       /* smallest share of the user's step length and foot angle */
    float min_width;       /* m: narrowest lateral width (the model's step limits) */
    /* adaptation, relative to the user's parameters */
    float len_scale;       /* step length and foot angle factor, min_scale..1 */
    float dz;              /* pelvis raise, 0..dz_max */
    float width_scale;     /* lateral width factor from sway */
    float lean[2];         /* rad: trunk lean over each side's stance hip (left, right), 0..lean_max */
    float lean_max;
    float sway_scale;      /* sideways sway factor for a stance hip roll, 1..sway_max */
    float sway_max;        /* the loaded body's sway back up to the bare body's (set by the
                              controller with the loads, stride_comfort_sway_max), at most
                              STRIDE_COMFORT_SWAY_MAX; 1 without loads or a waist roll joint */
    /* the step being taken */
    uint32_t step_index;
    uint16_t viol_ticks;   /* ticks of this step with any violation */
    uint16_t viol_lateral; /* ... of a roll joint (hip, ankle) */
    uint16_t viol_hip_roll[2]; /* ... of the left / right hip roll joint */
    float worst;           /* worst required / available ratio this step */
    /* outcome of the last finished step */
    uint16_t last_viol_ticks;
    uint16_t clean_steps;  /* consecutive finished steps without violation */
    uint16_t stuck_steps;  /* consecutive violating steps with nothing left to adapt */
    uint8_t gave_up;       /* 1: stop requested, the load is beyond the servos */
    uint32_t steps_ended;  /* finished steps seen (the app reports each) */
} stride_comfort;

typedef struct {
    float rate;            /* share of the remaining room taken per violating step (0: off) */
    float sway_limit;      /* lateral sway (peak to peak) allowed, as a share of the lateral width */
} stride_comfort_gains;

void stride_comfort_init(const stride_model *m, const stride_gait *g, const stride_gait_params *user,
                         stride_comfort *cf);
void stride_comfort_reset(stride_comfort *cf);
/* Once per analysed tick: n_sagittal / n_lateral joints violate (roll joints of the legs are
 * lateral, the rest sagittal; hip_roll_sides: bit 0 the left hip roll is one of the lateral
 * ones, bit 1 the right), worst = max
 * ratio; out is the gait's pose
 * (its step_index tells when a step ended); last_sway is the sway of the step that ended.
 * Returns 1 on the tick it decides to give up (the caller stops walking). */
int stride_comfort_update(stride_comfort *cf, const stride_comfort_gains *k, const stride_gait_out *out, int n_sagittal,
                          int n_lateral, int hip_roll_sides, float worst, float last_sway, const stride_gait_params *user);
/* The meta parameters of the next step: user's values with the adaptation applied. */
void stride_comfort_apply(const stride_model *m, const stride_comfort *cf, const stride_gait_params *user,
                          stride_gait_params *run);
/* Torso roll (rad, added to the micro parameter) of the trunk lean at this point of the
 * step: over the stance foot, held through single support and turned over in the double
 * stances (eased over 0.3 of the step at each end; 0 at the step's ends). */
float stride_comfort_lean(const stride_comfort *cf, const stride_gait_out *out);

/* The loads changed the gait's sway sizing (bare and loaded centre-of-mass shares): comfort
 * may widen the sway for a stance hip roll back up to the bare body's, no further. */
void stride_comfort_sway_max(stride_comfort *cf, float share_bare, float share_loaded);

#endif
