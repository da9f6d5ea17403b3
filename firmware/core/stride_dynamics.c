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

void stride_dyn_rnea(const stride_model *m, const stride_kin *kin, const stride_payload *payload, stride_dyn *dyn)
{
    const v3 p0 = kin->body[0].p;
    const v3 up = vscl(dyn->gravity, -1.0f); /* gravity as an upward acceleration of the root */
    v3 mc = {0, 0, 0};
    const int nb = m->n_bodies;
    for (int i = 0; i < nb; i++) {
        const stride_mat3 *R = &kin->body[i].R;
        if (i == 0) {
            dyn->r[0] = stride_v3(0, 0, 0);
            dyn->w[0] = dyn->base.omega;
            dyn->dw[0] = dyn->base.alpha;
            dyn->acc[0] = vadd(dyn->base.a, up);
        } else {
            /* outward: the joint point is fixed on the parent, the axis turns with qd */
            const int j = i - 1, p = m->joints[j].parent;
            const v3 a = mapply(R, m->joints[j].axis);
            const v3 ri = vsub(kin->body[i].p, p0), d = vsub(ri, dyn->r[p]);
            const v3 wp = dyn->w[p], dwp = dyn->dw[p], wq = vscl(a, dyn->qd[j]);
            dyn->axis[j] = a;
            dyn->r[i] = ri;
            dyn->w[i] = vadd(wp, wq);
            dyn->dw[i] = vadd(vadd(dwp, vscl(a, dyn->qdd[j])), vcross(wp, wq));
            dyn->acc[i] = vadd(dyn->acc[p], vadd(vcross(dwp, d), vcross(wp, vcross(wp, d))));
        }
        /* Newton-Euler of the body about its centre of mass; inertia in body axes */
        const v3 w = dyn->w[i], dw = dyn->dw[i];
        const v3 dl = mapply(R, dyn->com[i]), c = vadd(dyn->r[i], dl);
        const v3 ac = vadd(dyn->acc[i], vadd(vcross(dw, dl), vcross(w, vcross(w, dl))));
        const float mass = dyn->mass[i];
        const v3 F = vscl(ac, mass), Fs = vscl(up, mass);
        const v3 wl = mapply_t(R, w), dwl = mapply_t(R, dw);
        const v3 Nl = vadd(iapply(dyn->inertia[i], dwl), vcross(wl, iapply(dyn->inertia[i], wl)));
        dyn->f[i] = F;
        dyn->n[i] = vadd(mapply(R, Nl), vcross(c, F));
        dyn->fs[i] = Fs;
        dyn->ns[i] = vcross(c, Fs);
        mc = vadd(mc, vscl(c, mass));
    }
    dyn->com_world = vadd(p0, vscl(mc, 1.0f / dyn->total_mass));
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
        const v3 a = dyn->axis[j], ri = dyn->r[i];
        dyn->tau[j] = vdot(a, vsub(dyn->n[i], vcross(ri, dyn->f[i])));
        dyn->tau_static[j] = vdot(a, vsub(dyn->ns[i], vcross(ri, dyn->fs[i])));
        dyn->f[p] = vadd(dyn->f[p], dyn->f[i]);
        dyn->n[p] = vadd(dyn->n[p], dyn->n[i]);
        dyn->fs[p] = vadd(dyn->fs[p], dyn->fs[i]);
        dyn->ns[p] = vadd(dyn->ns[p], dyn->ns[i]);
    }
    dyn->ground.f = dyn->f[0];
    dyn->ground.n = vadd(dyn->n[0], vcross(p0, dyn->f[0]));
    dyn->ground_static.f = dyn->fs[0];
    dyn->ground_static.n = vadd(dyn->ns[0], vcross(p0, dyn->fs[0]));
}

void stride_dyn_ground(const stride_model *m, const stride_kin *kin, stride_dyn *dyn)
{
    stride_support_shares(m, kin, dyn->support, dyn->com_world, dyn->share);
    const v3 F = dyn->f[0], N = dyn->n[0], Fs = dyn->fs[0], Ns = dyn->ns[0];
    float zsum = 0.0f, zmin = INFINITY;
    for (int s = 0; s < 2; s++) {
        const float w = dyn->share[s];
        const float zs = stride_kin_sole(m, kin, s).p.z;
        zsum += w * zs;
        if (zs < zmin) zmin = zs;
        dyn->foot[s].f = vscl(dyn->ground.f, w);
        dyn->foot[s].n = vscl(dyn->ground.n, w);
        if (w <= 0.0f) continue;
        /* The foot's share enters at the foot: every joint between it and the root carries
         * it, which is the same as rooting the tree at the stance foot. */
        for (int k = 0; k < STRIDE_LEG_DOF; k++) {
            const int j = m->leg[s][k];
            const v3 a = dyn->axis[j], ri = dyn->r[j + 1];
            dyn->tau[j] -= w * vdot(a, vsub(N, vcross(ri, F)));
            dyn->tau_static[j] -= w * vdot(a, vsub(Ns, vcross(ri, Fs)));
        }
    }
    dyn->floor_z = dyn->support == STRIDE_SUPPORT_NONE ? zmin : zsum;
    /* ZMP of the total wrench on the floor plane z = h:
     * p_x = (h f_x - n_y) / f_z, p_y = (h f_y + n_x) / f_z (moment about the world origin) */
    const float fz = dyn->ground.f.z, h = dyn->floor_z;
    dyn->zmp_valid = dyn->support != STRIDE_SUPPORT_NONE && fz > 1e-3f * dyn->total_mass * STRIDE_GRAVITY;
    if (dyn->zmp_valid) {
        dyn->zmp[0] = (h * dyn->ground.f.x - dyn->ground.n.y) / fz;
        dyn->zmp[1] = (h * dyn->ground.f.y + dyn->ground.n.x) / fz;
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
