/* stride_strength: available joint torque from the model's strength polynomials, and the
 * check of required torque against it (violation per joint). Used by the dynamics' analysis
 * and by comfort control, which reacts to violations. */
#ifndef STRIDE_STRENGTH_H
#define STRIDE_STRENGTH_H

#include <stdint.h>
#include "stride_model.h"

/* (c0 + c1 q + c2 q^2) * max(0, 1 - |qd| / speed0) * scale, never below zero, N.m. */
float stride_strength_eval(const stride_strength *s, float q, float qd, float scale);

/* Available torque of joint j in the + direction (pos, >= 0) and - direction (neg, >= 0,
 * a magnitude) at angle q and velocity qd; scale is the run-time strength factor (1 =
 * the model's continuous-duty strength, < 1 comfortable, > 1 up to stall). */
void stride_strength_available(const stride_joint *j, float q, float qd, float scale, float *pos, float *neg);

/* Flags every joint whose required torque tau exceeds the available torque in its
 * direction: violation[j] = 1, and excess[j] = how far beyond (N.m, 0 when within; excess
 * may be NULL). Returns the number of violating joints. */
int stride_strength_check(const stride_model *m, const float *q, const float *qd, const float *tau, float scale,
                          uint8_t *violation, float *excess);

#endif
