/* bind_kinematics: flat C entry points for the Python binding (ctypes) of the model loader
 * and the kinematics. Poses cross the boundary as 12 floats: R row-major, then p. */
#include "stride_kinematics.h"
#include <string.h>

size_t stride_bind_sizeof_model(void) { return sizeof(stride_model); }
size_t stride_bind_sizeof_kin(void) { return sizeof(stride_kin); }
int stride_bind_max_joints(void) { return STRIDE_MAX_JOINTS; }

int stride_bind_model_load(stride_model *m, const uint8_t *blob, size_t len, int *element)
{
    stride_model_result r = stride_model_load(m, blob, len);
    *element = r.element;
    return (int)r.status;
}

const char *stride_bind_model_status_str(int s) { return stride_model_status_str((stride_model_status)s); }
const char *stride_bind_ik_status_str(int s) { return stride_ik_status_str((stride_ik_status)s); }
int stride_bind_model_n_joints(const stride_model *m) { return m->n_joints; }
float stride_bind_model_total_mass(const stride_model *m) { return m->total_mass; }

static stride_pose pose_in(const float *f)
{
    stride_pose p;
    memcpy(p.R.m, f, 9 * sizeof(float));
    p.p = stride_v3(f[9], f[10], f[11]);
    return p;
}

static void pose_out(const stride_pose *p, float *f)
{
    memcpy(f, p->R.m, 9 * sizeof(float));
    f[9] = p->p.x;
    f[10] = p->p.y;
    f[11] = p->p.z;
}

/* World poses of all bodies (n_bodies x 12), the centre of mass (3) and both soles (2 x 12). */
void stride_bind_fk(const stride_model *m, const float *base, const float *q, float *bodies, float *com, float *soles)
{
    stride_kin kin;
    kin.base = pose_in(base);
    memset(kin.q, 0, sizeof kin.q);
    memcpy(kin.q, q, (size_t)m->n_joints * sizeof(float));
    stride_kin_forward(m, &kin);
    stride_kin_com(m, &kin);
    for (int b = 0; b < m->n_bodies; b++) pose_out(&kin.body[b], bodies + 12 * b);
    com[0] = kin.com.x;
    com[1] = kin.com.y;
    com[2] = kin.com.z;
    for (int s = 0; s < 2; s++) pose_out(&kin.sole[s], soles + 12 * s);
}

void stride_bind_leg_fk(const stride_model *m, int side, const float *q6, float *sole)
{
    stride_pose p = stride_leg_fk(m, side, q6);
    pose_out(&p, sole);
}

int stride_bind_leg_ik(const stride_model *m, int side, const float *sole, float *q6)
{
    stride_pose p = pose_in(sole);
    return (int)stride_leg_ik(m, side, &p, q6);
}

/* Joint index table: leg[2][6], waist[3], arm[2][4] as ints (-1 absent), torso body. */
void stride_bind_model_roles(const stride_model *m, int *leg, int *waist, int *arm, int *torso)
{
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < STRIDE_LEG_DOF; k++) leg[6 * s + k] = m->leg[s][k];
    for (int k = 0; k < STRIDE_WAIST_DOF; k++) waist[k] = m->waist[k];
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < STRIDE_MAX_ARM_JOINTS; k++) arm[STRIDE_MAX_ARM_JOINTS * s + k] = m->arm[s][k];
    *torso = m->torso_body;
}
