/* stride_strength: available joint torque from the model's strength polynomials, and the
 * check of required torque against it (violation per joint). Used by the dynamics' analysis
 * and by comfort control, which reacts to violations. */
#ifndef STRIDE_STRENGTH_H
#define STRIDE_STRENGTH_H

#include <math.h>
#include <stdint.h>
#include "stride_model.h"

/* (c0 + c1 q + c2 q^2) * max(0, 1 - |qd| / speed0) * scale, never below zero, N.m. */
float stride_strength_eval(const stride_strength *s, float q, float qd, float scale);

/* Available torque of joint j in the + direction (pos, >= 0) and - direction (neg, >= 0,
 * a magnitude) at angle q and velocity qd; scale is the run-time strength factor (1 =
 * the model's continuous-duty strength, < 1 comfortable, > 1 up to stall). */
void stride_strength_available(const stride_joint *j, float q, float qd, float scale, float *pos, float *neg);

/* One joint judged, as the paper's torque panels: the available torque at q and qd in
 * both directions (pos, neg, as stride_strength_available), and how far the required torque
 * goes beyond it (N.m, negative when within): the motion's torque tau against the strength
 * at qd and, when tau_static is not NULL, the pose held still against the strength at rest,
 * the larger of the two. ratio (may be NULL): required / available, the larger of the two. */
/* Inline: the controller judges every joint every tick, and as a call with nine arguments
 * it cost a third more. */
inline float stride_strength_judge(const stride_joint *j, float q, float qd, float tau, const float *tau_static,
                                   float scale, float *pos, float *neg, float *ratio)
{
    const stride_strength *sp = &j->strength_pos, *sn = &j->strength_neg;
    /* the polynomials at q, scaled, never below zero: the strength held still */
    float hold_pos = (sp->c[0] + (sp->c[1] + sp->c[2] * q) * q) * scale;
    float hold_neg = (sn->c[0] + (sn->c[1] + sn->c[2] * q) * q) * scale;
    hold_pos = hold_pos > 0.0f ? hold_pos : 0.0f;
    hold_neg = hold_neg > 0.0f ? hold_neg : 0.0f;
    /* the torque-speed lines' shares left at qd */
    const float aq = fabsf(qd);
    float kp = 1.0f - aq / sp->speed0, kn = 1.0f - aq / sn->speed0;
    *pos = hold_pos * (kp > 0.0f ? kp : 0.0f);
    *neg = hold_neg * (kn > 0.0f ? kn : 0.0f);
    const float avail = tau >= 0.0f ? *pos : *neg, at = fabsf(tau);
    float over = at - avail;
    float r = avail > 1e-6f ? at / avail : (at > 1e-6f ? 99.0f : 0.0f);
    if (tau_static) {
        const float ts = *tau_static, hold = ts >= 0.0f ? hold_pos : hold_neg, as = fabsf(ts);
        const float oh = as - hold, rh = hold > 1e-6f ? as / hold : (as > 1e-6f ? 99.0f : 0.0f);
        if (oh > over) over = oh;
        if (rh > r) r = rh;
    }
    if (ratio) *ratio = r;
    return over;
}

/* Flags every joint whose required torque exceeds the available torque in its direction,
 * as the paper's torque panels: the motion's torque tau against the strength at qd, and
 * (tau_static not NULL) the pose held still against the strength at rest. violation[j] = 1,
 * and excess[j] = how far beyond, the larger of the two (N.m, 0 when within; excess may be
 * NULL). Returns the number of violating joints. */
int stride_strength_check(const stride_model *m, const float *q, const float *qd, const float *tau,
                          const float *tau_static, float scale, uint8_t *violation, float *excess);

#endif
