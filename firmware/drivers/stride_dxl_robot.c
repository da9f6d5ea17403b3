/* stride_dxl_robot: bus configuration from the robot model (see header). */
#include "stride_dxl_robot.h"

#include <string.h>

int stride_dxl_config_from_model(stride_dxl_config *cfg, const stride_model *m)
{
    for (int j = 0; j < m->n_joints; j++) {
        const stride_joint *jt = &m->joints[j];
        stride_dxl_servo_config s;
        memset(&s, 0, sizeof s);
        s.id = jt->servo_id;
        s.model_number = jt->servo_model;
        s.direction = jt->direction;
        s.offset = jt->offset;
        s.q_min = jt->lower;
        s.q_max = jt->upper;
        s.operating_mode = STRIDE_DXL_MODE_POSITION;
        s.p_gain = jt->p_gain;
        if (!stride_dxl_config_add(cfg, &s))
            return j;
    }
    return -1;
}
