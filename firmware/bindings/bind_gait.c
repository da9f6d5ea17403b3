/* bind_gait: flat C entry points for the Python binding (ctypes) of the gait generator,
 * footprint queue and path planner. Parameters cross as STRIDE_GP_COUNT floats; one tick's
 * output as a row of floats (layout: stride_bind_gait_row_width()). */
#include "stride_gait.h"
#include <string.h>

size_t stride_bind_sizeof_gait(void) { return sizeof(stride_gait); }
int stride_bind_gait_param_count(void) { return STRIDE_GP_COUNT; }
int stride_bind_fp_queue_depth(void) { return STRIDE_FP_QUEUE_DEPTH; }
int stride_bind_path_max_points(void) { return STRIDE_PATH_MAX_POINTS; }
const char *stride_bind_gait_param_name(int id) { return (id >= 0 && id < STRIDE_GP_COUNT) ? stride_gait_param_table[id].name : ""; }
const char *stride_bind_gait_param_unit(int id) { return (id >= 0 && id < STRIDE_GP_COUNT) ? stride_gait_param_table[id].unit : ""; }
const char *stride_bind_gait_param_help(int id) { return (id >= 0 && id < STRIDE_GP_COUNT) ? stride_gait_param_table[id].help : ""; }
int stride_bind_gait_param_kind(int id) { return (id >= 0 && id < STRIDE_GP_COUNT) ? stride_gait_param_table[id].kind : -1; }
const char *stride_bind_fp_status_name(int s) { return stride_fp_status_name((stride_fp_status)s); }
const char *stride_bind_fp_status_str(int s) { return stride_fp_status_str((stride_fp_status)s); }
const char *stride_bind_primitive_name(int p) { return stride_primitive_name(p); }

void stride_bind_gait_param_range(const stride_model *m, int id, float *lo, float *hi) { stride_gait_param_range(m, id, lo, hi); }

void stride_bind_gait_params_default(const stride_model *m, float *v)
{
    stride_gait_params p;
    stride_gait_params_default(m, &p);
    memcpy(v, p.v, sizeof p.v);
}

static stride_gait_params params_in(const float *v)
{
    stride_gait_params p;
    memcpy(p.v, v, sizeof p.v);
    return p;
}

void stride_bind_gait_init(const stride_model *m, stride_gait *g, const float *v, const float *origin, int standing)
{
    stride_gait_params p = params_in(v);
    stride_floor_pose o = {origin[0], origin[1], origin[2]};
    if (standing) stride_gait_init_standing(m, g, &p, &o);
    else stride_gait_init(m, g, &p, &o);
}

int stride_bind_gait_stand_up(const stride_model *m, stride_gait *g, const float *v)
{
    stride_gait_params p = params_in(v);
    return stride_gait_stand_up(m, g, &p);
}

int stride_bind_gait_sit_down(const stride_model *m, stride_gait *g) { return stride_gait_sit_down(m, g); }

int stride_bind_gait_push(const stride_model *m, stride_gait *g, const float *v, unsigned seq, int foot, const float *xyz_yaw_dur_clr)
{
    stride_gait_params p = params_in(v);
    stride_footprint fp = {seq, (int8_t)foot, xyz_yaw_dur_clr[0], xyz_yaw_dur_clr[1], xyz_yaw_dur_clr[2],
                           xyz_yaw_dur_clr[3], xyz_yaw_dur_clr[4]};
    if (foot < -128 || foot > 127) fp.foot = -1;
    return (int)stride_gait_push(m, g, &p, &fp);
}

int stride_bind_gait_walk_to(const stride_model *m, stride_gait *g, const float *v, const float *goal, unsigned seq_base)
{
    stride_gait_params p = params_in(v);
    stride_floor_pose gp = {goal[0], goal[1], goal[2]};
    return (int)stride_gait_walk_to(m, g, &p, &gp, seq_base);
}

int stride_bind_gait_follow_path(const stride_model *m, stride_gait *g, const float *v, const float *pts, int n, unsigned seq_base)
{
    stride_gait_params p = params_in(v);
    if (n < 0 || n > STRIDE_PATH_MAX_POINTS) return (int)STRIDE_FP_BAD_NUMBER;
    float buf[STRIDE_PATH_MAX_POINTS][2];
    memcpy(buf, pts, sizeof(float) * 2 * (size_t)n);
    return (int)stride_gait_follow_path(m, g, &p, (const float(*)[2])buf, n, seq_base);
}

int stride_bind_gait_walk_velocity(const stride_model *m, stride_gait *g, const float *v, const float *vel, unsigned seq_base)
{
    stride_gait_params p = params_in(v);
    return (int)stride_gait_walk_velocity(m, g, &p, vel[0], vel[1], vel[2], seq_base);
}

void stride_bind_gait_stop(stride_gait *g) { stride_gait_stop(g); }
int stride_bind_gait_idle(const stride_gait *g) { return stride_gait_idle(g); }
int stride_bind_gait_mode(const stride_gait *g) { return g->mode; }
int stride_bind_gait_queue_count(const stride_gait *g) { return g->queue.count; }

float stride_bind_model_control_rate(const stride_model *m) { return m->gait.control_rate_hz; }

int stride_bind_gait_row_width(const stride_model *m) { return m->n_joints + 12 + 24 + 11; }

static void pose_out(const stride_pose *p, float *f)
{
    memcpy(f, p->R.m, 9 * sizeof(float));
    f[9] = p->p.x;
    f[10] = p->p.y;
    f[11] = p->p.z;
}

static void row_out(const stride_model *m, const stride_gait_out *o, float *r)
{
    int n = m->n_joints;
    memcpy(r, o->q, sizeof(float) * (size_t)n);
    pose_out(&o->base, r + n);
    stride_pose sole[2];
    stride_gait_soles(m, o, sole);
    pose_out(&sole[0], r + n + 12);
    pose_out(&sole[1], r + n + 24);
    float *t = r + n + 36;
    t[0] = (float)o->support;
    t[1] = (float)o->mode;
    t[2] = (float)o->primitive;
    t[3] = (float)o->swing;
    t[4] = o->phase;
    t[5] = o->zmp.x;
    t[6] = o->zmp.y;
    t[7] = (float)o->step_index;
    t[8] = o->micro_scale;
    t[9] = (float)o->tick;
    t[10] = (float)o->events;
}

/* Run up to n ticks with fixed parameters, one row each; stops early after the generator
 * has been idle for `idle_stop` consecutive ticks (0: never). Returns the ticks run. */
int stride_bind_gait_run(const stride_model *m, stride_gait *g, const float *v, int n, int idle_stop, float *rows)
{
    stride_gait_params p = params_in(v);
    int w = stride_bind_gait_row_width(m), idle = 0;
    for (int i = 0; i < n; i++) {
        stride_gait_out o;
        stride_gait_tick(m, g, &p, &o);
        row_out(m, &o, rows + (size_t)i * (size_t)w);
        if (idle_stop > 0) {
            idle = stride_gait_idle(g) ? idle + 1 : 0;
            if (idle >= idle_stop) return i + 1;
        }
    }
    return n;
}

/* Event: ints {kind, status, primitive, foot, seq, step_index, tick}, floats {req x y yaw, ach x y yaw}. */
int stride_bind_gait_pop_event(stride_gait *g, long long *iv, float *fv)
{
    stride_gait_event e;
    if (!stride_gait_pop_event(g, &e)) return 0;
    iv[0] = e.kind; iv[1] = e.status; iv[2] = e.primitive; iv[3] = e.foot;
    iv[4] = (long long)e.seq; iv[5] = e.step_index; iv[6] = e.tick;
    fv[0] = e.requested.x; fv[1] = e.requested.y; fv[2] = e.requested.yaw;
    fv[3] = e.achieved.x; fv[4] = e.achieved.y; fv[5] = e.achieved.yaw;
    return 1;
}

/* Feet now and as planned: 4 x (x, y, yaw): now L, now R, planned L, planned R. */
void stride_bind_gait_feet(const stride_gait *g, float *f)
{
    const stride_floor_pose *src[4] = {&g->feet[0], &g->feet[1], &g->planned[0], &g->planned[1]};
    for (int i = 0; i < 4; i++) {
        f[3 * i] = src[i]->x;
        f[3 * i + 1] = src[i]->y;
        f[3 * i + 2] = src[i]->yaw;
    }
}
