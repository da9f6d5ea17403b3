/* stride_dynamics: Newton-Euler inverse dynamics of one tick (see stride_dynamics.h).
 *
 * The passes run in world axes on the body poses the kinematics already computed, with
 * every position taken relative to the root origin, so the float32 arithmetic does not
 * lose digits to the robot's distance from the world origin. Moments of the inward pass
 * are all about that one point: a child's wrench is added to its parent's as is, and a
 * joint torque is the axis component of the subtree moment moved to the joint. */
#include "stride_dynamics.h"
#include <math.h>
#include <string.h>

typedef stride_vec3 v3;

static inline v3 vadd(v3 a, v3 b) { v3 r = {a.x + b.x, a.y + b.y, a.z + b.z}; return r; }
static inline v3 vsub(v3 a, v3 b) { v3 r = {a.x - b.x, a.y - b.y, a.z - b.z}; return r; }
static inline v3 vscl(v3 a, float s) { v3 r = {a.x * s, a.y * s, a.z * s}; return r; }
static inline float vdot(v3 a, v3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline v3 vcross(v3 a, v3 b)
{
    v3 r = {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return r;
}
static inline v3 mapply(const stride_mat3 *R, v3 v)
{
    const float *m = R->m;
    v3 r = {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
            m[6] * v.x + m[7] * v.y + m[8] * v.z};
    return r;
}
static inline v3 mapply_t(const stride_mat3 *R, v3 v)
{
    const float *m = R->m;
    v3 r = {m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
            m[2] * v.x + m[5] * v.y + m[8] * v.z};
    return r;
}
/* Symmetric inertia (Ixx Iyy Izz Ixy Ixz Iyz, tensor entries) times v. */
static inline v3 iapply(const float I[6], v3 v)
{
    v3 r = {I[0] * v.x + I[3] * v.y + I[4] * v.z, I[3] * v.x + I[1] * v.y + I[5] * v.z,
            I[4] * v.x + I[5] * v.y + I[2] * v.z};
    return r;
}

void stride_dyn_init(stride_dyn *dyn)
{
    memset(dyn, 0, sizeof *dyn);
    dyn->gravity = stride_v3(0.0f, 0.0f, -STRIDE_GRAVITY);
    dyn->support = STRIDE_SUPPORT_BOTH;
    dyn->sole_split = 1.0f;
}

void stride_dyn_plan_soles(const stride_model *m, const stride_kin *kin, stride_dyn *dyn)
{
    for (int s = 0; s < 2; s++) dyn->zmp_plan[s] = stride_kin_sole(m, kin, s).p;
}

void stride_dyn_base_from_stance(const stride_model *m, const stride_kin *kin, int side, stride_dyn *dyn)
{
    /* Spatial vectors (angular, linear) in world axes about the world point at the root
     * origin this instant. Foot twist = V0 + sum S_k qd_k = 0 gives V0; foot acceleration
     * = A0 + sum (S_k qdd_k + V_k x S_k qd_k) = 0 gives A0. */
    const v3 p0 = kin->body[0].p;
    v3 S_a[STRIDE_LEG_DOF], S_l[STRIDE_LEG_DOF];
    v3 V_a = {0, 0, 0}, V_l = {0, 0, 0};
    for (int k = 0; k < STRIDE_LEG_DOF; k++) {
        const int j = m->leg[side][k];
        const stride_pose *b = &kin->body[j + 1];
        S_a[k] = mapply(&b->R, m->joints[j].axis);
        S_l[k] = vcross(vsub(b->p, p0), S_a[k]);
        V_a = vsub(V_a, vscl(S_a[k], dyn->qd[j]));
        V_l = vsub(V_l, vscl(S_l[k], dyn->qd[j]));
    }
    v3 A_a = {0, 0, 0}, A_l = {0, 0, 0};
    v3 Vk_a = V_a, Vk_l = V_l;
    for (int k = 0; k < STRIDE_LEG_DOF; k++) {
        const int j = m->leg[side][k];
        const v3 sa = vscl(S_a[k], dyn->qd[j]), sl = vscl(S_l[k], dyn->qd[j]);
        Vk_a = vadd(Vk_a, sa);
        Vk_l = vadd(Vk_l, sl);
        /* (w, v) x_m (a, b) = (w x a, w x b + v x a) */
        A_a = vsub(A_a, vadd(vscl(S_a[k], dyn->qdd[j]), vcross(Vk_a, sa)));
        A_l = vsub(A_l, vadd(vscl(S_l[k], dyn->qdd[j]), vadd(vcross(Vk_a, sl), vcross(Vk_l, sa))));
    }
    dyn->base.omega = V_a;
    dyn->base.v = V_l;                          /* the fixed point is the root origin now */
    dyn->base.alpha = A_a;
    dyn->base.a = vadd(A_l, vcross(V_a, V_l));  /* classical = spatial + w x v */
}

/* Parallel axis term m * (|d|^2 E - d d^T) added to I (tensor entries). */
static void add_shifted(float I[6], const float Ic[6], float mass, v3 d)
{
    I[0] += Ic[0] + mass * (d.y * d.y + d.z * d.z);
    I[1] += Ic[1] + mass * (d.x * d.x + d.z * d.z);
    I[2] += Ic[2] + mass * (d.x * d.x + d.y * d.y);
    I[3] += Ic[3] - mass * d.x * d.y;
    I[4] += Ic[4] - mass * d.x * d.z;
    I[5] += Ic[5] - mass * d.y * d.z;
}

void stride_dyn_bodies(const stride_model *m, const stride_payload *payload, stride_dyn *dyn)
{
    float total = 0.0f;
    for (int b = 0; b < m->n_bodies; b++) {
        dyn->mass[b] = m->bodies[b].mass;
        dyn->com[b] = m->bodies[b].com;
        memcpy(dyn->inertia[b], m->bodies[b].inertia, sizeof dyn->inertia[b]);
    }
    if (payload) {
        for (int s = 0; s < STRIDE_MAX_LOADS; s++) {
            const stride_load *l = &payload->load[s];
            if (!l->active || l->body < 0 || l->body >= m->n_bodies) continue;
            const int b = l->body;
            const float m1 = dyn->mass[b], m2 = l->mass, M = m1 + m2;
            const v3 c = vscl(vadd(vscl(dyn->com[b], m1), vscl(l->pos, m2)), 1.0f / M);
            float I[6] = {0, 0, 0, 0, 0, 0};
            add_shifted(I, dyn->inertia[b], m1, vsub(dyn->com[b], c));
            add_shifted(I, l->inertia, m2, vsub(l->pos, c));
            dyn->mass[b] = M;
            dyn->com[b] = c;
            memcpy(dyn->inertia[b], I, sizeof I);
        }
    }
    for (int b = 0; b < m->n_bodies; b++) total += dyn->mass[b];
    dyn->total_mass = total;
}

/* Scalar 3-vector helpers on float[3]: kept apart from stride_vec3 by value, whose
 * packing into SSE registers cost more than the arithmetic in the passes below. */
#define V3(v) float v[3]
static inline void ld3(float o[3], stride_vec3 v) { o[0] = v.x; o[1] = v.y; o[2] = v.z; }
static inline void st3(stride_vec3 *o, const float v[3]) { o->x = v[0]; o->y = v[1]; o->z = v[2]; }
static inline void cross3(float o[3], const float a[3], const float b[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
static inline void mul3(float o[3], const float R[9], const float v[3]) /* o = R v */
{
    o[0] = R[0] * v[0] + R[1] * v[1] + R[2] * v[2];
    o[1] = R[3] * v[0] + R[4] * v[1] + R[5] * v[2];
    o[2] = R[6] * v[0] + R[7] * v[1] + R[8] * v[2];
}
static inline void mul3t(float o[3], const float R[9], const float v[3]) /* o = R^T v */
{
    o[0] = R[0] * v[0] + R[3] * v[1] + R[6] * v[2];
    o[1] = R[1] * v[0] + R[4] * v[1] + R[7] * v[2];
    o[2] = R[2] * v[0] + R[5] * v[1] + R[8] * v[2];
}
static inline void imul3(float o[3], const float I[6], const float v[3])
{
    o[0] = I[0] * v[0] + I[3] * v[1] + I[4] * v[2];
    o[1] = I[3] * v[0] + I[1] * v[1] + I[5] * v[2];
    o[2] = I[4] * v[0] + I[5] * v[1] + I[2] * v[2];
}

/* World axis of joint j for the child rotation R: a column of R when the axis is a
 * coordinate axis (the usual case), R * axis otherwise. */
static inline void joint_axis(float a[3], const float R[9], const stride_joint *jt)
{
    switch (jt->axis_kind ? jt->axis_kind : stride_axis_kind(jt->axis)) {
    case STRIDE_AXIS_X: a[0] = R[0]; a[1] = R[3]; a[2] = R[6]; break;
    case STRIDE_AXIS_Y: a[0] = R[1]; a[1] = R[4]; a[2] = R[7]; break;
    case STRIDE_AXIS_Z: a[0] = R[2]; a[1] = R[5]; a[2] = R[8]; break;
    default: {
        float v[3];
        ld3(v, jt->axis);
        mul3(a, R, v);
    }
    }
}

/* Newton-Euler of body i about its centre of mass (inertia in body axes), from its motion
 * (w, dw, origin acceleration acc with gravity as an upward acceleration, all world) and
 * origin ri relative to the root: its wrench F, N (about the root origin), static Fs, Ns,
 * and mass * centre of mass added to mc. */
static inline __attribute__((always_inline)) void body_wrench(stride_dyn *restrict dyn, int i, const float *restrict R,
                                                              const float w[3], const float dw[3], const float acc[3],
                                                              const float ri[3], const float up[3], float mc[3])
{
    V3(cl);
    V3(dl);
    V3(c);
    V3(t);
    V3(u);
    V3(F);
    V3(Fs);
    ld3(cl, dyn->com[i]);
    mul3(dl, R, cl);
    const float mass = dyn->mass[i];
    cross3(t, w, dl);
    cross3(u, w, t);
    cross3(t, dw, dl);
    for (int k = 0; k < 3; k++) {
        c[k] = ri[k] + dl[k];
        F[k] = mass * (acc[k] + t[k] + u[k]);
        Fs[k] = mass * up[k];
        mc[k] += mass * c[k];
    }
    st3(&dyn->f[i], F);
    st3(&dyn->fs[i], Fs);
    cross3(u, c, Fs);
    st3(&dyn->ns[i], u);
    V3(wl);
    V3(dwl);
    V3(Iw);
    V3(Nl);
    V3(N);
    const float *I = dyn->inertia[i];
    mul3t(wl, R, w);
    mul3t(dwl, R, dw);
    imul3(Iw, I, wl);
    imul3(Nl, I, dwl);
    cross3(t, wl, Iw);
    for (int k = 0; k < 3; k++) Nl[k] += t[k];
    mul3(N, R, Nl);
    cross3(t, c, F);
    for (int k = 0; k < 3; k++) N[k] += t[k];
    st3(&dyn->n[i], N);
}

void stride_dyn_rnea(const stride_model *restrict m, const stride_kin *restrict kin,
                     const stride_payload *restrict payload, stride_dyn *restrict dyn)
{
    V3(p0);
    V3(up);
    ld3(p0, kin->body[0].p);
    ld3(up, dyn->gravity);
    up[0] = -up[0];
    up[1] = -up[1];
    up[2] = -up[2]; /* gravity as an upward acceleration of the root */
    float mc[3] = {0, 0, 0};
    const int nb = m->n_bodies;
    if (nb > 0) { /* the root: its motion is the base's */
        V3(w);
        V3(dw);
        V3(acc);
        const float ri[3] = {0.0f, 0.0f, 0.0f};
        ld3(w, dyn->base.omega);
        ld3(dw, dyn->base.alpha);
        ld3(acc, dyn->base.a);
        acc[0] += up[0];
        acc[1] += up[1];
        acc[2] += up[2];
        st3(&dyn->r[0], ri);
        st3(&dyn->w[0], w);
        st3(&dyn->dw[0], dw);
        st3(&dyn->acc[0], acc);
        body_wrench(dyn, 0, kin->body[0].R.m, w, dw, acc, ri, up, mc);
    }
    for (int i = 1; i < nb; i++) {
        const float *R = kin->body[i].R.m;
        V3(w);
        V3(dw);
        V3(acc);
        V3(ri);
        /* outward: the joint point is fixed on the parent, the axis turns with qd */
        const int j = i - 1, p = m->joints[j].parent;
        V3(a);
        V3(wp);
        V3(dwp);
        V3(rp);
        V3(d);
        V3(t);
        V3(u);
        joint_axis(a, R, &m->joints[j]);
        ld3(wp, dyn->w[p]);
        ld3(dwp, dyn->dw[p]);
        ld3(rp, dyn->r[p]);
        ld3(acc, dyn->acc[p]);
        const float qd = dyn->qd[j], qdd = dyn->qdd[j];
        ld3(ri, kin->body[i].p);
        for (int k = 0; k < 3; k++) {
            ri[k] -= p0[k];
            d[k] = ri[k] - rp[k];
            w[k] = wp[k] + a[k] * qd;
        }
        /* dw = dwp + a qdd + wp x (a qd) */
        cross3(t, wp, a);
        for (int k = 0; k < 3; k++) dw[k] = dwp[k] + a[k] * qdd + t[k] * qd;
        /* acc = accp + dwp x d + wp x (wp x d) */
        cross3(t, wp, d);
        cross3(u, wp, t);
        cross3(t, dwp, d);
        for (int k = 0; k < 3; k++) acc[k] += t[k] + u[k];
        st3(&dyn->axis[j], a);
        st3(&dyn->r[i], ri);
        st3(&dyn->w[i], w);
        st3(&dyn->dw[i], dw);
        st3(&dyn->acc[i], acc);
        body_wrench(dyn, i, R, w, dw, acc, ri, up, mc);
    }
    const float inv_m = 1.0f / dyn->total_mass;
    dyn->com_world = stride_v3(p0[0] + mc[0] * inv_m, p0[1] + mc[1] * inv_m, p0[2] + mc[2] * inv_m);
    if (payload) {
        /* an external force moved to the body's reference point with its extra moment */
        for (int s = 0; s < STRIDE_MAX_FORCES; s++) {
            const stride_ext_force *x = &payload->force[s];
            if (!x->active || x->body < 0 || x->body >= nb) continue;
            const int b = x->body;
            const stride_mat3 *R = &kin->body[b].R;
            const v3 pt = vadd(dyn->r[b], mapply(R, x->point));
            const v3 fw = x->frame == STRIDE_FORCE_BODY ? mapply(R, x->force) : x->force;
            const v3 mo = vcross(pt, fw);
            dyn->f[b] = vsub(dyn->f[b], fw);
            dyn->n[b] = vsub(dyn->n[b], mo);
            dyn->fs[b] = vsub(dyn->fs[b], fw);
            dyn->ns[b] = vsub(dyn->ns[b], mo);
        }
    }
    /* inward: children before parents (parent index < child index) */
    for (int i = nb - 1; i >= 1; i--) {
        const int j = i - 1, p = m->joints[j].parent;
        V3(a);
        V3(r);
        V3(f);
        V3(n);
        V3(fs);
        V3(ns);
        V3(t);
        ld3(a, dyn->axis[j]);
        ld3(r, dyn->r[i]);
        ld3(f, dyn->f[i]);
        ld3(n, dyn->n[i]);
        ld3(fs, dyn->fs[i]);
        ld3(ns, dyn->ns[i]);
        cross3(t, r, f);
        dyn->tau[j] = a[0] * (n[0] - t[0]) + a[1] * (n[1] - t[1]) + a[2] * (n[2] - t[2]);
        cross3(t, r, fs);
        dyn->tau_static[j] = a[0] * (ns[0] - t[0]) + a[1] * (ns[1] - t[1]) + a[2] * (ns[2] - t[2]);
        dyn->f[p].x += f[0];
        dyn->f[p].y += f[1];
        dyn->f[p].z += f[2];
        dyn->n[p].x += n[0];
        dyn->n[p].y += n[1];
        dyn->n[p].z += n[2];
        dyn->fs[p].x += fs[0];
        dyn->fs[p].y += fs[1];
        dyn->fs[p].z += fs[2];
        dyn->ns[p].x += ns[0];
        dyn->ns[p].y += ns[1];
        dyn->ns[p].z += ns[2];
    }
    dyn->ground.f = dyn->f[0];
    dyn->ground.n = vadd(dyn->n[0], vcross(kin->body[0].p, dyn->f[0]));
    dyn->ground_static.f = dyn->fs[0];
    dyn->ground_static.n = vadd(dyn->ns[0], vcross(kin->body[0].p, dyn->fs[0]));
}

/* Each foot's part of a ground wrench (F, N: moment about the root origin) in double
 * stance, moments about the root origin. Both ways give each foot its weight share w of
 * the force. sole_split = 0 (the paper): each foot also carries w of the whole moment, so
 * its share of the force acts at the wrench's ZMP, wherever that is, and a foot's ankle
 * feels the lever from the ZMP out to it. sole_split = 1 (the lever rule): each foot's force
 * acts at a point of its own sole, its centre moved by the offset that makes the weighted
 * points meet the wrench's ZMP (clamped into the sole), and only what that leaves (the
 * twist about z, and what the clamps cut) is shared by w: the feet push down under
 * themselves, as a flat-footed double stance does. Between 0 and 1: blended. The sum of
 * the feet is (F, N) either way. */
/* ZMP (x, y) on the plane z = h of a wrench (F, N): moment and h about the same origin. */
static void zmp_on(v3 F, v3 N, float h, float *x, float *y)
{
    *x = (h * F.x - N.y) / F.z;
    *y = (h * F.y + N.x) / F.z;
}

static void split_wrench(const stride_model *m, const stride_kin *kin, const stride_dyn *dyn, const stride_pose sp[2],
                         v3 F, v3 N, float h, v3 f[2], v3 n[2])
{
    const float *w = dyn->share;
    for (int s = 0; s < 2; s++) {
        f[s] = vscl(F, w[s]);
        n[s] = vscl(N, w[s]);
    }
    const float ks = dyn->sole_split > 0.0f ? (dyn->sole_split < 1.0f ? dyn->sole_split : 1.0f) : 0.0f;
    if (ks <= 0.0f || w[0] <= 0.0f || w[1] <= 0.0f || F.z <= 1e-3f * dyn->total_mass * STRIDE_GRAVITY) return;
    const v3 p0 = kin->body[0].p;
    /* the wrench's ZMP on z = h, relative to the root origin */
    float zx, zy;
    zmp_on(F, N, h - p0.z, &zx, &zy);
    const float dx = zx - (w[0] * (sp[0].p.x - p0.x) + w[1] * (sp[1].p.x - p0.x));
    const float dy = zy - (w[0] * (sp[0].p.y - p0.y) + w[1] * (sp[1].p.y - p0.y));
    v3 rest = N;
    v3 nq[2];
    for (int s = 0; s < 2; s++) {
        /* the offset in sole axes, clamped to the sole rectangle */
        const float *R = sp[s].R.m;
        float lx = R[0] * dx + R[3] * dy, ly = R[1] * dx + R[4] * dy;
        const float hl = 0.5f * m->sole[s].length, hw = 0.5f * m->sole[s].width;
        lx = lx > hl ? hl : (lx < -hl ? -hl : lx);
        ly = ly > hw ? hw : (ly < -hw ? -hw : ly);
        const v3 q = {sp[s].p.x - p0.x + R[0] * lx + R[1] * ly, sp[s].p.y - p0.y + R[3] * lx + R[4] * ly,
                      sp[s].p.z - p0.z};
        nq[s] = vcross(q, f[s]);
        rest = vsub(rest, nq[s]);
    }
    for (int s = 0; s < 2; s++) n[s] = vadd(vscl(n[s], 1.0f - ks), vscl(vadd(nq[s], vscl(rest, w[s])), ks));
}

void stride_dyn_ground(const stride_model *m, const stride_kin *kin, stride_dyn *dyn)
{
    /* shares judged from where the centre of mass projects (the paper), or share_zmp of the
     * way towards the ZMP of the required wrench (where the weight really goes while it
     * moves from foot to foot) */
    const stride_pose sole[2] = {stride_kin_sole(m, kin, 0), stride_kin_sole(m, kin, 1)};
    v3 judge = dyn->com_world;
    const float kz = dyn->share_zmp > 0.0f ? (dyn->share_zmp < 1.0f ? dyn->share_zmp : 1.0f) : 0.0f;
    if (kz > 0.0f && dyn->support == STRIDE_SUPPORT_BOTH && dyn->ground.f.z > 0.2f * dyn->total_mass * STRIDE_GRAVITY) {
        float zx, zy;
        zmp_on(dyn->ground.f, dyn->ground.n, 0.5f * (sole[0].p.z + sole[1].p.z), &zx, &zy);
        judge.x += kz * (zx - judge.x);
        judge.y += kz * (zy - judge.y);
    }
    stride_support_shares(m, kin, dyn->support, judge, dyn->share);
    float zsum = 0.0f, zmin = INFINITY;
    for (int s = 0; s < 2; s++) {
        const float zs = sole[s].p.z;
        zsum += dyn->share[s] * zs;
        if (zs < zmin) zmin = zs;
    }
    const float h = dyn->support == STRIDE_SUPPORT_NONE ? zmin : zsum;
    v3 f[2], n[2], fs[2], ns[2];
    split_wrench(m, kin, dyn, sole, dyn->f[0], dyn->n[0], h, f, n);
    split_wrench(m, kin, dyn, sole, dyn->fs[0], dyn->ns[0], h, fs, ns);
    const v3 p0 = kin->body[0].p, Fs = dyn->fs[0], Ns = dyn->ns[0];
    for (int s = 0; s < 2; s++) {
        dyn->foot[s].f = f[s];
        dyn->foot[s].n = vadd(n[s], vcross(p0, f[s]));
        /* The foot's share enters at the foot: every joint between it and the root carries
         * it, which is the same as rooting the tree at the stance foot. */
        for (int k = 0; k < STRIDE_LEG_DOF; k++) {
            const int j = m->leg[s][k];
            const v3 a = dyn->axis[j], ri = dyn->r[j + 1];
            /* this pose held on this foot alone (the whole static wrench through the leg) */
            dyn->tau_static_alone[j] = dyn->tau_static[j] - vdot(a, vsub(Ns, vcross(ri, Fs)));
            if (dyn->share[s] <= 0.0f) continue;
            dyn->tau[j] -= vdot(a, vsub(n[s], vcross(ri, f[s])));
            dyn->tau_static[j] -= vdot(a, vsub(ns[s], vcross(ri, fs[s])));
        }
    }
    dyn->floor_z = h;
    /* ZMP of the total wrench on the floor plane z = h:
     * p_x = (h f_x - n_y) / f_z, p_y = (h f_y + n_x) / f_z (moment about the world origin) */
    const float fz = dyn->ground.f.z;
    dyn->zmp_valid = dyn->support != STRIDE_SUPPORT_NONE && fz > 1e-3f * dyn->total_mass * STRIDE_GRAVITY;
    if (dyn->zmp_valid) {
        zmp_on(dyn->ground.f, dyn->ground.n, h, &dyn->zmp[0], &dyn->zmp[1]);
        stride_polygon poly;
        stride_support_polygon(m, kin, dyn->support, &poly);
        dyn->zmp_margin = stride_polygon_margin(&poly, dyn->zmp[0], dyn->zmp[1]);
    } else {
        dyn->zmp[0] = dyn->com_world.x;
        dyn->zmp[1] = dyn->com_world.y;
        dyn->zmp_margin = -INFINITY;
    }
}

void stride_dyn_balance(const stride_model *m, const stride_kin *kin, stride_dyn *dyn)
{
    (void)m;
    const v3 p0 = kin->body[0].p, F = dyn->f[0], N = dyn->n[0];
    v3 b = {0, 0, 0};
    for (int s = 0; s < 2; s++) {
        /* moment of the total wrench about the planned ZMP, taken relative to the root */
        const v3 bs = vsub(N, vcross(vsub(dyn->zmp_plan[s], p0), F));
        dyn->balance_foot[s] = vscl(bs, dyn->share[s]);
        b = vadd(b, dyn->balance_foot[s]);
    }
    dyn->balance = b;
}

void stride_dyn_tick(const stride_model *m, const stride_kin *kin, const stride_payload *payload, stride_dyn *dyn)
{
    stride_dyn_bodies(m, payload, dyn);
    stride_dyn_rnea(m, kin, payload, dyn);
    stride_dyn_ground(m, kin, dyn);
    stride_dyn_balance(m, kin, dyn);
}
