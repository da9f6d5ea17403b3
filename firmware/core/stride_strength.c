/* stride_strength: available torque and violations (see stride_strength.h). */
#include "stride_strength.h"
#include <math.h>

/* The polynomial at q, scaled, never below zero: the strength held still. */
static float at_rest(const stride_strength *s, float q, float scale)
{
    const float t = (s->c[0] + (s->c[1] + s->c[2] * q) * q) * scale;
    return t > 0.0f ? t : 0.0f;
}

/* The torque-speed line's share left at speed qd. */
static float speed_share(const stride_strength *s, float qd)
{
    const float k = 1.0f - fabsf(qd) / s->speed0;
    return k > 0.0f ? k : 0.0f;
}

float stride_strength_eval(const stride_strength *s, float q, float qd, float scale)
{
    return at_rest(s, q, scale) * speed_share(s, qd);
}

void stride_strength_available(const stride_joint *j, float q, float qd, float scale, float *pos, float *neg)
{
    *pos = stride_strength_eval(&j->strength_pos, q, qd, scale);
    *neg = stride_strength_eval(&j->strength_neg, q, qd, scale);
}

/* the external definition of the header's inline function (C11 6.7.4) */
extern inline float stride_strength_judge(const stride_joint *j, float q, float qd, float tau, const float *tau_static,
                                          float scale, float *pos, float *neg, float *ratio);

int stride_strength_check(const stride_model *m, const float *q, const float *qd, const float *tau,
                          const float *tau_static, float scale, uint8_t *violation, float *excess)
{
    int count = 0;
    for (int j = 0; j < m->n_joints; j++) {
        float pos, neg;
        const float over = stride_strength_judge(&m->joints[j], q[j], qd[j], tau[j], tau_static ? &tau_static[j] : NULL,
                                                 scale, &pos, &neg, NULL);
        violation[j] = over > 0.0f;
        if (excess) excess[j] = over > 0.0f ? over : 0.0f;
        count += over > 0.0f;
    }
    return count;
}
