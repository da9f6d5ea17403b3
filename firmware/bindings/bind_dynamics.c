/* bind_dynamics: flat C entry points for the Python binding (ctypes) of the inverse
 * dynamics, the load/force table, the derivative estimators, the support polygon and the
 * strength check. Poses cross as 12 floats (R row-major, then p); root motion as 12 floats
 * (omega, v, alpha, a, world axes). */
#include "stride_dynamics.h"
#include "stride_strength.h"
#include <string.h>

/* Layout of the tick output after tau[n] and tau_static[n]. */
enum {
    OUT_GROUND = 0, OUT_GROUND_STATIC = 6, OUT_FOOT = 12, OUT_SHARE = 24, OUT_COM = 26, OUT_FLOOR = 29,
    OUT_ZMP = 30, OUT_ZMP_VALID = 32, OUT_ZMP_MARGIN = 33, OUT_BALANCE = 34, OUT_BALANCE_FOOT = 37,
    OUT_BASE = 43, OUT_MASS = 55, OUT_FIXED = 56
};

int stride_bind_dyn_out_fixed(void) { return OUT_FIXED; }
size_t stride_bind_sizeof_dyn(void) { return sizeof(stride_dyn); }
size_t stride_bind_sizeof_payload(void) { return sizeof(stride_payload); }
int stride_bind_max_loads(void) { return STRIDE_MAX_LOADS; }
int stride_bind_max_forces(void) { return STRIDE_MAX_FORCES; }

static stride_pose pose_in(const float *f)
{
    stride_pose p;
    memcpy(p.R.m, f, 9 * sizeof(float));
    p.p = stride_v3(f[9], f[10], f[11]);
    return p;
}
static void v3_out(stride_vec3 v, float *f)
{
    f[0] = v.x;
    f[1] = v.y;
    f[2] = v.z;
}
static stride_vec3 v3_in(const float *f) { return stride_v3(f[0], f[1], f[2]); }
static void motion_out(const stride_base_motion *b, float *f)
{
    v3_out(b->omega, f);
    v3_out(b->v, f + 3);
    v3_out(b->alpha, f + 6);
    v3_out(b->a, f + 9);
}
static void motion_in(const float *f, stride_base_motion *b)
{
    b->omega = v3_in(f);
    b->v = v3_in(f + 3);
    b->alpha = v3_in(f + 6);
    b->a = v3_in(f + 9);
}

void stride_bind_payload_clear(stride_payload *t) { stride_payload_clear(t); }
int stride_bind_load_attach(stride_payload *t, const stride_model *m, int body, float mass, const float *pos,
                            const float *inertia)
{
    return stride_load_attach(t, m, body, mass, v3_in(pos), inertia);
}
int stride_bind_load_attach_box(stride_payload *t, const stride_model *m, int body, float mass, const float *pos,
                                const float *size)
{
    return stride_load_attach_box(t, m, body, mass, v3_in(pos), v3_in(size));
}
int stride_bind_load_detach(stride_payload *t, int slot) { return stride_load_detach(t, slot); }
int stride_bind_force_apply(stride_payload *t, const stride_model *m, int body, const float *point,
                            const float *force, int frame)
{
    return stride_force_apply(t, m, body, v3_in(point), v3_in(force), frame);
}
int stride_bind_force_set(stride_payload *t, int slot, const float *force)
{
    return stride_force_set(t, slot, v3_in(force));
}
int stride_bind_force_remove(stride_payload *t, int slot) { return stride_force_remove(t, slot); }
const char *stride_bind_payload_error_str(int e) { return stride_payload_error_str(e); }

/* Root motion that keeps the stance foot fixed (motion12 out). */
void stride_bind_base_from_stance(const stride_model *m, const float *base, const float *q, const float *qd,
                                  const float *qdd, int side, float *motion)
{
    static stride_kin kin; /* host-only shim: keeps large structs off the ctypes thread stack */
    static stride_dyn dyn;
    kin.base = pose_in(base);
    memcpy(kin.q, q, (size_t)m->n_joints * sizeof(float));
    stride_kin_forward(m, &kin);
    memcpy(dyn.qd, qd, (size_t)m->n_joints * sizeof(float));
    memcpy(dyn.qdd, qdd, (size_t)m->n_joints * sizeof(float));
    stride_dyn_base_from_stance(m, &kin, side, &dyn);
    motion_out(&dyn.base, motion);
}

/* One dynamics tick. motion: root motion (12) or NULL to take it from the stance foot
 * (support LEFT/RIGHT; BOTH uses the left foot; NONE at rest). zmp_plan: 6 floats or NULL
 * for the sole centres. payload may be NULL. out: tau[n], tau_static[n], then OUT_FIXED. */
void stride_bind_dyn_tick(const stride_model *m, const float *base, const float *q, const float *qd,
                          const float *qdd, const float *motion, int support, const float *zmp_plan,
                          const stride_payload *payload, float *out)
{
    static stride_kin kin;
    static stride_dyn dyn;
    const int n = m->n_joints;
    stride_dyn_init(&dyn);
    kin.base = pose_in(base);
    memcpy(kin.q, q, (size_t)n * sizeof(float));
    stride_kin_forward(m, &kin);
    memcpy(dyn.qd, qd, (size_t)n * sizeof(float));
    memcpy(dyn.qdd, qdd, (size_t)n * sizeof(float));
    dyn.support = (stride_support)support;
    if (motion) motion_in(motion, &dyn.base);
    else if (dyn.support != STRIDE_SUPPORT_NONE)
        stride_dyn_base_from_stance(m, &kin, dyn.support == STRIDE_SUPPORT_RIGHT ? STRIDE_RIGHT : STRIDE_LEFT, &dyn);
    if (zmp_plan) {
        dyn.zmp_plan[0] = v3_in(zmp_plan);
        dyn.zmp_plan[1] = v3_in(zmp_plan + 3);
    } else {
        stride_dyn_plan_soles(m, &kin, &dyn);
    }
    stride_dyn_tick(m, &kin, payload, &dyn);
    memcpy(out, dyn.tau, (size_t)n * sizeof(float));
    memcpy(out + n, dyn.tau_static, (size_t)n * sizeof(float));
    float *o = out + 2 * n;
    v3_out(dyn.ground.f, o + OUT_GROUND);
    v3_out(dyn.ground.n, o + OUT_GROUND + 3);
    v3_out(dyn.ground_static.f, o + OUT_GROUND_STATIC);
    v3_out(dyn.ground_static.n, o + OUT_GROUND_STATIC + 3);
    for (int s = 0; s < 2; s++) {
        v3_out(dyn.foot[s].f, o + OUT_FOOT + 6 * s);
        v3_out(dyn.foot[s].n, o + OUT_FOOT + 6 * s + 3);
        v3_out(dyn.balance_foot[s], o + OUT_BALANCE_FOOT + 3 * s);
    }
    o[OUT_SHARE] = dyn.share[0];
    o[OUT_SHARE + 1] = dyn.share[1];
    v3_out(dyn.com_world, o + OUT_COM);
    o[OUT_FLOOR] = dyn.floor_z;
    o[OUT_ZMP] = dyn.zmp[0];
    o[OUT_ZMP + 1] = dyn.zmp[1];
    o[OUT_ZMP_VALID] = (float)dyn.zmp_valid;
    o[OUT_ZMP_MARGIN] = dyn.zmp_margin;
    v3_out(dyn.balance, o + OUT_BALANCE);
    motion_out(&dyn.base, o + OUT_BASE);
    o[OUT_MASS] = dyn.total_mass;
}

/* Derivatives of a whole recorded series (offline analysis): h[T-1] time steps, q[T*n],
 * base[T*12]. central = 0: the causal backward stencil (rows 0 and 1 use the first three
 * samples); central = 1: the central one (first and last rows one-sided). Outputs qd, qdd
 * [T*n] and the root motion [T*12]. */
void stride_bind_deriv_series(int n, int T, const float *h, const float *q, const float *base, int central,
                              float *qd, float *qdd, float *motion)
{
    for (int r = 0; r < T; r++) {
        int first, at;
        if (central) {
            first = r == 0 ? 0 : (r == T - 1 ? T - 3 : r - 1);
            at = r - first;
        } else {
            first = r < 2 ? 0 : r - 2;
            at = r - first;
        }
        float w1[3], w2[3];
        stride_deriv_weights3(h[first], h[first + 1], at, w1, w2);
        const float *qc = q + (size_t)r * (size_t)n;
        for (int j = 0; j < n; j++) {
            float d1 = 0.0f, d2 = 0.0f;
            for (int k = 0; k < 3; k++) {
                const float x = q[(size_t)(first + k) * (size_t)n + (size_t)j] - qc[j];
                d1 += w1[k] * x;
                d2 += w2[k] * x;
            }
            qd[(size_t)r * (size_t)n + (size_t)j] = d1;
            qdd[(size_t)r * (size_t)n + (size_t)j] = d2;
        }
        stride_pose p[3];
        for (int k = 0; k < 3; k++) p[k] = pose_in(base + (size_t)(first + k) * 12);
        stride_base_motion bm;
        stride_deriv_pose3(p, h[first], h[first + 1], at, &bm);
        motion_out(&bm, motion + (size_t)r * 12);
    }
}

/* The streaming estimators over a series, as the firmware loop would run them. */
void stride_bind_deriv_gen_run(int n, int T, float dt, const float *q, const float *base, float *qd, float *qdd,
                               float *motion)
{
    static stride_deriv_gen d;
    stride_deriv_gen_init(&d, n, dt);
    for (int r = 0; r < T; r++) {
        stride_pose p = pose_in(base + (size_t)r * 12);
        stride_base_motion bm;
        stride_deriv_gen_push(&d, &p, q + (size_t)r * (size_t)n, qd + (size_t)r * (size_t)n,
                              qdd + (size_t)r * (size_t)n, &bm);
        motion_out(&bm, motion + (size_t)r * 12);
    }
}

int stride_bind_deriv_meas_run(int n, int T, float dt, int window, const float *rad_per_tick, const int32_t *ticks,
                               float *qd, float *qdd)
{
    static stride_deriv_meas d;
    if (stride_deriv_meas_init(&d, n, dt, window, rad_per_tick) != 0) return -1;
    for (int r = 0; r < T; r++)
        stride_deriv_meas_push(&d, ticks + (size_t)r * (size_t)n, qd + (size_t)r * (size_t)n,
                               qdd + (size_t)r * (size_t)n);
    return 0;
}

int stride_bind_strength_check(const stride_model *m, const float *q, const float *qd, const float *tau,
                               const float *tau_static, float scale,
                               uint8_t *violation, float *excess)
{
    return stride_strength_check(m, q, qd, tau, tau_static, scale, violation, excess);
}

void stride_bind_strength_available(const stride_model *m, const float *q, const float *qd, float scale, float *pos,
                                    float *neg)
{
    for (int j = 0; j < m->n_joints; j++) stride_strength_available(&m->joints[j], q[j], qd[j], scale, &pos[j], &neg[j]);
}

/* Support polygon (xy[16]) for a pose; returns the vertex count. */
int stride_bind_support_polygon(const stride_model *m, const float *base, const float *q, int support, float *xy)
{
    static stride_kin kin;
    kin.base = pose_in(base);
    memcpy(kin.q, q, (size_t)m->n_joints * sizeof(float));
    stride_kin_forward(m, &kin);
    stride_polygon poly;
    stride_support_polygon(m, &kin, (stride_support)support, &poly);
    for (int i = 0; i < poly.n; i++) {
        xy[2 * i] = poly.x[i];
        xy[2 * i + 1] = poly.y[i];
    }
    return poly.n;
}

void stride_bind_support_shares(const stride_model *m, const float *base, const float *q, int support,
                                const float *com, float *share)
{
    static stride_kin kin;
    kin.base = pose_in(base);
    memcpy(kin.q, q, (size_t)m->n_joints * sizeof(float));
    stride_kin_forward(m, &kin);
    stride_support_shares(m, &kin, (stride_support)support, v3_in(com), share);
}
