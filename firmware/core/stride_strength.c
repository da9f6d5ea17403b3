/* stride_strength: available torque and violations (see stride_strength.h). */
#include "stride_strength.h"
#include <math.h>

float stride_strength_eval(const stride_strength *s, float q, float qd, float scale)
{
    const float poly = s->c[0] + (s->c[1] + s->c[2] * q) * q;
    float speed = 1.0f - fabsf(qd) / s->speed0;
    if (speed < 0.0f) speed = 0.0f;
    const float t = poly * speed * scale;
    return t > 0.0f ? t : 0.0f;
}

void stride_strength_available(const stride_joint *j, float q, float qd, float scale, float *pos, float *neg)
{
    *pos = stride_strength_eval(&j->strength_pos, q, qd, scale);
    *neg = stride_strength_eval(&j->strength_neg, q, qd, scale);
}

void stride_strength_available_held(const stride_joint *j, float q, float qd, float scale, float *pos, float *neg,
                                    float *hold_pos, float *hold_neg)
{
    const stride_strength *s[2] = {&j->strength_pos, &j->strength_neg};
    float *moving[2] = {pos, neg}, *held[2] = {hold_pos, hold_neg};
    for (int k = 0; k < 2; k++) {
        const float poly = (s[k]->c[0] + (s[k]->c[1] + s[k]->c[2] * q) * q) * scale;
        float speed = 1.0f - fabsf(qd) / s[k]->speed0;
        if (speed < 0.0f) speed = 0.0f;
        *held[k] = poly > 0.0f ? poly : 0.0f;
        *moving[k] = *held[k] * speed;
    }
}

int stride_strength_check(const stride_model *m, const float *q, const float *qd, const float *tau,
                          const float *tau_static, float scale, uint8_t *violation, float *excess)
{
    int count = 0;
    for (int j = 0; j < m->n_joints; j++) {
        float pos, neg, hpos, hneg;
        stride_strength_available_held(&m->joints[j], q[j], qd[j], scale, &pos, &neg, &hpos, &hneg);
        float over = tau[j] >= 0.0f ? tau[j] - pos : -tau[j] - neg;
        if (tau_static) {
            const float ts = tau_static[j], os = ts >= 0.0f ? ts - hpos : -ts - hneg;
            if (os > over) over = os;
        }
        violation[j] = over > 0.0f;
        if (excess) excess[j] = over > 0.0f ? over : 0.0f;
        count += over > 0.0f;
    }
    return count;
}
