/* bind_controller: flat C entry points for the Python binding (ctypes) of the whole control
 * tick (stride_controller) without a link or a bus, so host tests and tools run the board's
 * pipeline (gait, dynamics, balance, comfort) tick by tick. The host owns the memory
 * (stride_bind_sizeof_controller / _params); a tick's observables cross as a row of floats
 * (layout below, stride_bind_ctl_row_width). */
#include "stride_controller.h"
#include <math.h>
#include <string.h>

size_t stride_bind_sizeof_controller(void) { return sizeof(stride_controller); }
size_t stride_bind_sizeof_params(void) { return sizeof(stride_params); }
int stride_bind_param_index(uint16_t id) { return stride_param_index_of(id); }

void stride_bind_ctl_init(stride_controller *c, stride_params *p, const stride_model *m)
{
    stride_params_init(p, m);
    stride_ctl_init(c, m, p);
    stride_ctl_bus_ready(c);
}

int stride_bind_ctl_set_param(stride_controller *c, stride_params *p, int index, float value)
{
    if (index < 0 || index >= STRIDE_PARAM_COUNT || !stride_ctl_param_ok(c, index, value)) return -1;
    if (!(value >= stride_param_table[index].min && value <= stride_param_table[index].max)) return -1;
    p->v[index] = value;
    stride_ctl_params(c, p);
    return 0;
}

int stride_bind_ctl_torque(stride_controller *c, int on) { return stride_ctl_torque(c, on); }
int stride_bind_ctl_posture(stride_controller *c, int stand) { return stride_ctl_posture(c, stand); }
void stride_bind_ctl_stop(stride_controller *c) { stride_ctl_stop(c); }

int stride_bind_ctl_footprint(stride_controller *c, int foot, float x, float y, float yaw, uint32_t seq)
{
    stride_footprint fp;
    memset(&fp, 0, sizeof fp);
    fp.foot = (int8_t)foot;
    fp.x = x; fp.y = y; fp.yaw = yaw;
    fp.seq = seq;
    stride_fp_status st = STRIDE_FP_OK;
    int r = stride_ctl_footprint(c, &fp, &st);
    return r == STRIDE_CTL_OK ? 0 : (r == STRIDE_CTL_REFUSED ? 100 + (int)st : r);
}

int stride_bind_ctl_walk_to(stride_controller *c, float x, float y, float yaw)
{
    stride_fp_status st = STRIDE_FP_OK;
    int r = stride_ctl_walk_to(c, x, y, yaw, &st);
    return r == STRIDE_CTL_OK ? 0 : (r == STRIDE_CTL_REFUSED ? 100 + (int)st : r);
}

int stride_bind_ctl_load(stride_controller *c, int slot, int attach, int body, float mass, const float *offset)
{
    return stride_ctl_load(c, slot, attach, body, mass, stride_v3(offset[0], offset[1], offset[2]));
}

int stride_bind_ctl_force(stride_controller *c, int slot, int set, int body, const float *force, const float *point)
{
    return stride_ctl_force(c, slot, set, body, stride_v3(force[0], force[1], force[2]),
                            stride_v3(point[0], point[1], point[2]));
}

void stride_bind_ctl_tick(stride_controller *c, const stride_params *p) { stride_ctl_tick(c, p); }

/* Row layout. */
enum {
    R_STATE = 0, R_MODE, R_SUPPORT, R_PHASE, R_STEPS, R_ERRORS, R_NVIOL, R_WORST,
    R_BX, R_BY, R_BZ, R_ZMP_ERR_X, R_ZMP_ERR_Y, R_PELVIS_X, R_PELVIS_Y, R_TORSO_ROLL, R_TORSO_PITCH,
    R_LEN_SCALE, R_DZ, R_WIDTH_SCALE, R_LAST_SWAY, R_GAVE_UP, R_STEPS_ENDED, R_LAST_VIOL,
    R_STEP_LENGTH, R_FOOT_ANGLE, R_WIDTH, R_PELVIS_HEIGHT,
    R_COM_X, R_COM_Y, R_COM_Z, R_ZMP_X, R_ZMP_Y, R_ZMP_VALID, R_BASE_X, R_BASE_Y, R_BASE_Z, R_WORST_JOINT, R_OVERLOAD, R_IK_SOLVES, R_SYNC_CHECKS, R_LEAN, R_LEAN_NOW, R_SWAY_SCALE, R_COM_SHARE,
    R_SETTLE_ERR, R_HOLD_START, R_MICRO_SCALE,
    R_Q /* then n_joints targets, tau, static tau, available +, available - */
};

int stride_bind_ctl_row_width(const stride_model *m) { return R_Q + 5 * m->n_joints; }

void stride_bind_ctl_row(const stride_controller *c, float *row)
{
    const stride_model *m = c->m;
    row[R_STATE] = c->state;
    row[R_MODE] = c->out.mode;
    row[R_SUPPORT] = c->out.support;
    row[R_PHASE] = c->out.phase;
    row[R_STEPS] = (float)c->out.step_index;
    row[R_ERRORS] = c->errors;
    row[R_NVIOL] = c->n_violations;
    row[R_WORST] = c->worst_ratio;
    row[R_BX] = c->bal.b[0]; row[R_BY] = c->bal.b[1]; row[R_BZ] = c->bal.b[2];
    row[R_ZMP_ERR_X] = c->bal.zmp_err[0]; row[R_ZMP_ERR_Y] = c->bal.zmp_err[1];
    row[R_PELVIS_X] = c->bal.applied_pelvis[0]; row[R_PELVIS_Y] = c->bal.applied_pelvis[1];
    row[R_TORSO_ROLL] = c->bal.applied_torso[0]; row[R_TORSO_PITCH] = c->bal.applied_torso[1];
    row[R_LEN_SCALE] = c->cf.len_scale; row[R_DZ] = c->cf.dz; row[R_WIDTH_SCALE] = c->cf.width_scale;
    row[R_LAST_SWAY] = c->bal.last_sway; row[R_GAVE_UP] = c->cf.gave_up;
    row[R_STEPS_ENDED] = (float)c->cf.steps_ended; row[R_LAST_VIOL] = c->cf.last_viol_ticks;
    row[R_STEP_LENGTH] = c->gp_run.v[STRIDE_GP_STEP_LENGTH];
    row[R_FOOT_ANGLE] = c->gp_run.v[STRIDE_GP_FOOT_ANGLE];
    row[R_WIDTH] = c->gp_run.v[STRIDE_GP_STEP_WIDTH];
    row[R_PELVIS_HEIGHT] = c->gp_run.v[STRIDE_GP_PELVIS_HEIGHT];
    row[R_COM_X] = c->dyn.com_world.x; row[R_COM_Y] = c->dyn.com_world.y; row[R_COM_Z] = c->dyn.com_world.z;
    row[R_ZMP_X] = c->dyn.zmp[0]; row[R_ZMP_Y] = c->dyn.zmp[1]; row[R_ZMP_VALID] = c->dyn.zmp_valid;
    row[R_BASE_X] = c->out.base.p.x; row[R_BASE_Y] = c->out.base.p.y; row[R_BASE_Z] = c->out.base.p.z;
    int wj = -1;
    float wr = 0.0f;
    for (int j = 0; j < m->n_joints; j++)
        if (c->ratio[j] > wr) wr = c->ratio[j], wj = j;
    row[R_WORST_JOINT] = (float)wj;
    row[R_OVERLOAD] = c->overload;
    row[R_IK_SOLVES] = (float)c->gait.ik_solves;
    row[R_SYNC_CHECKS] = (float)c->gait.sync_checks;
    row[R_LEAN] = fmaxf(c->cf.lean[0], c->cf.lean[1]);
    row[R_LEAN_NOW] = stride_comfort_lean(&c->cf, &c->out);
    row[R_SWAY_SCALE] = c->cf.sway_scale;
    row[R_COM_SHARE] = c->gait.com_share;
    row[R_SETTLE_ERR] = c->bal.settle_err;
    row[R_HOLD_START] = c->gait.hold_start;
    row[R_MICRO_SCALE] = c->out.micro_scale;
    for (int j = 0; j < m->n_joints; j++) {
        row[R_Q + j] = c->q_target[j];
        row[R_Q + m->n_joints + j] = c->dyn.tau[j];
        row[R_Q + 2 * m->n_joints + j] = c->dyn.tau_static[j];
        row[R_Q + 3 * m->n_joints + j] = c->avail_pos[j];
        row[R_Q + 4 * m->n_joints + j] = c->avail_neg[j];
    }
}
