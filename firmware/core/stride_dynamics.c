/* stride_dynamics: Newton-Euler inverse dynamics of one tick (see stride_dynamics.h).
 *
 * The passes run in body axes (stride_dyn_rnea): each body's vectors in its own frame,
 * about its own origin, so positions stay small and float32 keeps its digits wherever the
 * robot is; the whole robot's wrench and the ground stage are in world axes, moments about
 * the root origin. */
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

void stride_dyn_init(stride_dyn *dyn)
{
    memset(dyn, 0, sizeof *dyn);
    dyn->gravity = stride_v3(0.0f, 0.0f, -STRIDE_GRAVITY);
    dyn->support = STRIDE_SUPPORT_BOTH;
    dyn->sole_split = 1.0f;
    dyn->want_alone = 1;
}

void stride_dyn_plan_soles(const stride_model *m, const stride_kin *kin, stride_dyn *dyn)
{
    (void)m;
    for (int s = 0; s < 2; s++) dyn->zmp_plan[s] = kin->sole[s].p;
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
    /* the chains that may hold still as one (stride_dyn_rnea): bodies whose subtree is a chain
     * without a leg joint (an arm, a head), from the first such body down. A subtree that
     * branches is left out: the upper body of a robot with a waist holds still now and then
     * while its arms always do, and a part inside it would be made again each time the larger
     * one came to rest. The coefficients made from the old inertials are dropped. */
    uint8_t no[STRIDE_MAX_BODIES] = {0}, children[STRIDE_MAX_BODIES] = {0};
    for (int side = 0; side < 2; side++)
        for (int k = 0; k < STRIDE_LEG_DOF; k++)
            if (m->leg[side][k] >= 0) no[m->leg[side][k] + 1] = 1;
    for (int b = 1; b < m->n_bodies; b++) children[m->joints[b - 1].parent]++;
    for (int b = m->n_bodies - 1; b >= 1; b--) {
        if (children[b] > 1) no[b] = 1;
        if (no[b]) no[m->joints[b - 1].parent] = 1;
    }
    no[0] = 1;
    int n = 0;
    memset(dyn->chain_next, 0, sizeof dyn->chain_next);
    for (int b = 1; b < m->n_bodies; b++) {
        if (no[b]) continue;
        const int p = m->joints[b - 1].parent;
        if (no[p]) dyn->chain[n++] = (uint8_t)b;
        else dyn->chain_next[p] = (uint8_t)b; /* a chain's body has one child */
    }
    dyn->n_chains = (uint8_t)n;
    memset(dyn->still_root, 0, sizeof dyn->still_root);
}

/* World axis of joint j for the child rotation R: a column of R when the axis is a
 * coordinate axis (the usual case), R * axis otherwise. */
static inline v3 joint_axis(const stride_mat3 *R, const stride_joint *jt)
{
    const float *r = R->m;
    switch (stride_joint_axis_kind(jt)) {
    case STRIDE_AXIS_X: return stride_v3(r[0], r[3], r[6]);
    case STRIDE_AXIS_Y: return stride_v3(r[1], r[4], r[7]);
    case STRIDE_AXIS_Z: return stride_v3(r[2], r[5], r[8]);
    default: return mapply(R, jt->axis);
    }
}

/* The rotation from a parent body's axes to its child's. For the usual joint (an origin
 * without rotation, a coordinate axis) it is the joint's own rotation, a plane rotation by
 * (c, s) = (cos q, sin q) as the kinematics turned it (stride_kin.qcs): a vector moves
 * across it in 6 flops. Otherwise a vector goes through world axes with the two bodies'
 * rotations. Made where a pass uses it, so its fields stay in registers. */
typedef struct {
    float c, s;
    const stride_mat3 *Rp, *Ri;
} rel_rot;

static inline __attribute__((always_inline)) rel_rot rel_at(const stride_model *m, const stride_kin *kin, int i)
{
    const int j = i - 1;
    const rel_rot t = {kin->qcs[j][0], kin->qcs[j][1], &kin->body[m->joints[j].parent].R, &kin->body[i].R};
    return t;
}

/* 3-vectors as three scalars v##x, v##y, v##z: the passes below keep every vector in
 * registers (struct or array temporaries went through the stack on the Cortex-M4, and
 * those loads and stores cost as much as the arithmetic). */
#define LD(v, src) const float v##x = (src).x, v##y = (src).y, v##z = (src).z
#define ST(dst, v) ((dst).x = v##x, (dst).y = v##y, (dst).z = v##z)
#define ACC(dst, v) ((dst).x += v##x, (dst).y += v##y, (dst).z += v##z)
#define CROSS(o, a, b) \
    const float o##x = a##y * b##z - a##z * b##y, o##y = a##z * b##x - a##x * b##z, o##z = a##x * b##y - a##y * b##x
#define IAPPLY(o, I, v)                                          \
    const float o##x = I[0] * v##x + I[3] * v##y + I[4] * v##z, \
                o##y = I[3] * v##x + I[1] * v##y + I[5] * v##z, \
                o##z = I[4] * v##x + I[5] * v##y + I[2] * v##z
#define XFORM(o, fn, t, kind, v) \
    float o##x, o##y, o##z;      \
    fn(t, kind, v##x, v##y, v##z, &o##x, &o##y, &o##z)

/* (x, y, z) in the parent's axes into the child's; kind is a constant where this is inlined */
static inline __attribute__((always_inline)) void to_child(const rel_rot *t, int kind, float x, float y, float z,
                                                           float *ox, float *oy, float *oz)
{
    const float c = t->c, s = t->s;
    switch (kind) {
    case STRIDE_AXIS_X: *ox = x; *oy = c * y + s * z; *oz = c * z - s * y; break;
    case STRIDE_AXIS_Y: *ox = c * x - s * z; *oy = y; *oz = c * z + s * x; break;
    case STRIDE_AXIS_Z: *ox = c * x + s * y; *oy = c * y - s * x; *oz = z; break;
    default: {
        const v3 o = mapply_t(t->Ri, mapply(t->Rp, stride_v3(x, y, z)));
        *ox = o.x; *oy = o.y; *oz = o.z;
    }
    }
}

/* (x, y, z) in the child's axes into the parent's */
static inline __attribute__((always_inline)) void to_parent(const rel_rot *t, int kind, float x, float y, float z,
                                                            float *ox, float *oy, float *oz)
{
    const float c = t->c, s = t->s;
    switch (kind) {
    case STRIDE_AXIS_X: *ox = x; *oy = c * y - s * z; *oz = c * z + s * y; break;
    case STRIDE_AXIS_Y: *ox = c * x + s * z; *oy = y; *oz = c * z - s * x; break;
    case STRIDE_AXIS_Z: *ox = c * x - s * y; *oy = c * y + s * x; *oz = z; break;
    default: {
        const v3 o = mapply_t(t->Rp, mapply(t->Ri, stride_v3(x, y, z)));
        *ox = o.x; *oy = o.y; *oz = o.z;
    }
    }
}

/* The joint axis in the child's axes (the joint's rotation leaves it where it is): a
 * constant unit vector for a coordinate axis, so the products with it fold away. */
static inline __attribute__((always_inline)) void child_axis(const stride_joint *jt, int kind, float *x, float *y,
                                                             float *z)
{
    switch (kind) {
    case STRIDE_AXIS_X: *x = 1.0f; *y = 0.0f; *z = 0.0f; break;
    case STRIDE_AXIS_Y: *x = 0.0f; *y = 1.0f; *z = 0.0f; break;
    case STRIDE_AXIS_Z: *x = 0.0f; *y = 0.0f; *z = 1.0f; break;
    default: *x = jt->axis.x; *y = jt->axis.y; *z = jt->axis.z;
    }
}

/* Body i's Newton-Euler wrench about its origin (its axes) from its motion: F = m (acc +
 * dw x c + w x (w x c)), N = I dw + w x I w + c x F; its mass and first moment m c start
 * the subtree's. */
static inline __attribute__((always_inline)) void body_wrench(stride_dyn *restrict dyn, int i, float wx, float wy,
                                                              float wz, float dwx, float dwy, float dwz, float accx,
                                                              float accy, float accz)
{
    LD(c, dyn->com[i]);
    const float mass = dyn->mass[i];
    const float *I = dyn->inertia[i];
    CROSS(u, w, c);
    CROSS(v, w, u);
    CROSS(e, dw, c);
    const float Fx = mass * (accx + ex + vx), Fy = mass * (accy + ey + vy), Fz = mass * (accz + ez + vz);
    IAPPLY(Iw, I, w);
    IAPPLY(Id, I, dw);
    CROSS(g, w, Iw);
    CROSS(k, c, F);
    ST(dyn->b[i].f, F);
    dyn->b[i].n.x = Idx + gx + kx;
    dyn->b[i].n.y = Idy + gy + ky;
    dyn->b[i].n.z = Idz + gz + kz;
    dyn->b[i].h = stride_v3(mass * cx, mass * cy, mass * cz);
    dyn->b[i].msub = mass;
}

/* Body i's motion from its parent's (all in the child's axes), then its wrench. */
static inline __attribute__((always_inline)) void motion_out(const stride_model *restrict m,
                                                             const stride_kin *restrict kin, stride_dyn *restrict dyn,
                                                             int i, int kind)
{
    const rel_rot rel = rel_at(m, kin, i), *t = &rel;
    const int j = i - 1, p = m->joints[j].parent;
    const stride_joint *jt = &m->joints[j];
    LD(wp, dyn->b[p].w);
    LD(dwp, dyn->b[p].dw);
    LD(d, jt->origin.p);
    LD(ap0, dyn->b[p].acc);
    LD(upp, dyn->b[p].up);
    /* the joint point's acceleration, parent axes: accp + dwp x d + wp x (wp x d) */
    CROSS(u, wp, d);
    CROSS(v, wp, u);
    CROSS(e, dwp, d);
    const float apx = ap0x + ex + vx, apy = ap0y + ey + vy, apz = ap0z + ez + vz;
    XFORM(x, to_child, t, kind, wp);
    XFORM(y, to_child, t, kind, dwp);
    XFORM(acc, to_child, t, kind, ap);
    XFORM(up, to_child, t, kind, upp);
    float ax, ay, az;
    child_axis(jt, kind, &ax, &ay, &az);
    const float qd = dyn->qd[j], qdd = dyn->qdd[j];
    /* w = wp + a qd, dw = dwp + a qdd + wp x (a qd) */
    CROSS(g, x, a);
    const float wx = xx + ax * qd, wy = xy + ay * qd, wz = xz + az * qd;
    const float dwx = yx + ax * qdd + gx * qd, dwy = yy + ay * qdd + gy * qd, dwz = yz + az * qdd + gz * qd;
    ST(dyn->b[i].w, w);
    ST(dyn->b[i].dw, dw);
    ST(dyn->b[i].acc, acc);
    ST(dyn->b[i].up, up);
    body_wrench(dyn, i, wx, wy, wz, dwx, dwy, dwz, accx, accy, accz);
}

/* Joint j's torques from body i's subtree (the axis component of its moment about the
 * joint; held still, of its weight at its centre of mass), and the subtree added to its
 * parent's. */
static inline __attribute__((always_inline)) void wrench_in(const stride_model *restrict m,
                                                            const stride_kin *restrict kin, stride_dyn *restrict dyn,
                                                            int i, int kind)
{
    const rel_rot rel = rel_at(m, kin, i), *t = &rel;
    const int j = i - 1, p = m->joints[j].parent;
    const stride_joint *jt = &m->joints[j];
    float ax, ay, az;
    child_axis(jt, kind, &ax, &ay, &az);
    LD(f, dyn->b[i].f);
    LD(n, dyn->b[i].n);
    LD(h, dyn->b[i].h);
    LD(u, dyn->b[i].up);
    LD(d, jt->origin.p);
    const float ms = dyn->b[i].msub;
    dyn->tau[j] = ax * nx + ay * ny + az * nz;
    CROSS(k, h, u);
    dyn->tau_static[j] = ax * kx + ay * ky + az * kz;
    XFORM(fp, to_parent, t, kind, f);
    XFORM(np, to_parent, t, kind, n);
    XFORM(hp, to_parent, t, kind, h);
    CROSS(e, d, fp);
    ACC(dyn->b[p].f, fp);
    dyn->b[p].n.x += npx + ex;
    dyn->b[p].n.y += npy + ey;
    dyn->b[p].n.z += npz + ez;
    dyn->b[p].h.x += hpx + ms * dx;
    dyn->b[p].h.y += hpy + ms * dy;
    dyn->b[p].h.z += hpz + ms * dz;
    dyn->b[p].msub += ms;
}

void stride_dyn_kin_need(const stride_model *m, const stride_payload *payload, uint8_t need[STRIDE_MAX_BODIES])
{
    const int nb = m->n_bodies;
    memset(need, 0, STRIDE_MAX_BODIES);
    need[0] = 1;
    for (int side = 0; side < 2; side++) /* the soles, the ground stage's leg joints */
        for (int k = 0; k < STRIDE_LEG_DOF; k++)
            if (m->leg[side][k] >= 0) need[m->leg[side][k] + 1] = 1;
    for (int j = 0; j < m->n_joints; j++) /* the passes go through world axes there */
        if (stride_chain_kind(&m->joints[j]) == STRIDE_AXIS_OTHER) need[j + 1] = 1;
    if (payload) { /* the RNEA's force paths, balance's loads and forces */
        for (int i = 0; i < STRIDE_MAX_LOADS; i++)
            if (payload->load[i].active && payload->load[i].body >= 0 && payload->load[i].body < nb)
                need[payload->load[i].body] = 1;
        for (int i = 0; i < STRIDE_MAX_FORCES; i++)
            if (payload->force[i].active && payload->force[i].body >= 0 && payload->force[i].body < nb)
                need[payload->force[i].body] = 1;
    }
    /* each with its parents: a parent's index is below its child's, so one pass inward */
    for (int b = nb - 1; b >= 1; b--)
        if (need[b]) need[m->joints[b - 1].parent] = 1;
}

/* ---------------------------------------------------------------- still chains */

enum { STILL = 0xFF }; /* the passes' kind of a body in a still chain: skipped */

/* A body's joint holds still this tick: no speed and no acceleration. The derivative
 * stencils give exactly 0 for an angle that has not changed. */
static inline int joint_still(const stride_dyn *dyn, int j) { return dyn->qd[j] == 0.0f && dyn->qdd[j] == 0.0f; }

/* The still part of each chain: from the body after its last moving joint to its end (an
 * arm whose joints all hold still, from its first body). roots[] takes each part's first
 * body; the passes skip the parts' bodies (*skip, bit i - 1 for body i). Returns how many
 * parts; *stale is set when a body's coefficients were made for another part or angle. */
static __attribute__((noinline)) int still_parts(const stride_kin *kin, const stride_dyn *dyn,
                                                 uint8_t roots[STRIDE_MAX_BODIES], uint32_t *skip, int *stale)
{
    const uint8_t *next = dyn->chain_next;
    uint32_t sk = 0;
    int n = 0, st = 0;
    for (int c = 0; c < dyn->n_chains; c++) {
        int r = 0;
        for (int i = dyn->chain[c]; i; i = next[i])
            if (!joint_still(dyn, i - 1)) r = 0;
            else if (!r) r = i;
        if (!r) continue;
        roots[n++] = (uint8_t)r;
        for (int i = r; i; i = next[i]) {
            sk |= 1u << (i - 1);
            st |= dyn->still_root[i] != r || dyn->still_q[i - 1] != kin->q[i - 1];
        }
    }
    *skip = sk;
    *stale = st;
    return n;
}

/* The pose of a still part's next body (joint j) relative to the part's parent: R and o
 * carried down the part, first = 1 at its first body. */
static void still_step(const stride_model *m, const stride_kin *kin, int j, int first, stride_mat3 *R, v3 *o)
{
    const stride_joint *jt = &m->joints[j];
    const stride_mat3 Rj = stride_m3_axis_angle(jt->axis, kin->q[j]);
    const stride_mat3 Ro = stride_m3_mul(&jt->origin.R, &Rj); /* child axes in the parent's */
    if (first) {
        *R = Ro;
        *o = jt->origin.p;
    } else {
        *o = vadd(*o, mapply(R, jt->origin.p));
        *R = stride_m3_mul(R, &Ro);
    }
}

/* An inertia's six entries (Ixx Iyy Izz Ixy Ixz Iyz) as its symmetric matrix. */
static stride_mat3 inertia_m3(const float I[6])
{
    const stride_mat3 r = {{I[0], I[3], I[4], I[3], I[1], I[5], I[4], I[5], I[2]}};
    return r;
}

/* Each still part's coefficients, and each body's rest of the part as one body, from the
 * bodies' poses relative to the part's parent (made here from the joint angles: the
 * kinematics leaves these bodies' world poses out). Runs when a part comes to rest or
 * changes, or the loads change. */
static __attribute__((noinline)) void still_make(const stride_model *m, const stride_kin *kin, stride_dyn *dyn,
                                                 const uint8_t *roots, int n_roots)
{
    const uint8_t *next = dyn->chain_next;
    for (int k = 0; k < n_roots; k++) {
        const int r = roots[k];
        stride_mat3 R; /* the body's axes in the part's parent's */
        v3 o;          /* and its origin */
        uint8_t at[STRIDE_MAX_BODIES];
        int len = 0;
        for (int i = r; i; i = next[i]) { /* outward: each body's own inertia there */
            still_step(m, kin, i - 1, i == r, &R, &o);
            const float mass = dyn->mass[i];
            const v3 c = vadd(o, mapply(&R, dyn->com[i]));
            /* R Ic R^T, then the parallel axis term about the parent's origin */
            const stride_mat3 Ic = inertia_m3(dyn->inertia[i]), Rt = stride_m3_transpose(&R);
            const stride_mat3 T = stride_m3_mul(&R, &Ic), W = stride_m3_mul(&T, &Rt);
            float *S = dyn->still_sub[i];
            const float I6[6] = {W.m[0], W.m[4], W.m[8], W.m[1], W.m[2], W.m[5]};
            S[0] = mass;
            S[1] = mass * c.x;
            S[2] = mass * c.y;
            S[3] = mass * c.z;
            for (int e = 0; e < 6; e++) S[4 + e] = 0.0f;
            add_shifted(&S[4], I6, mass, c);
            at[len++] = (uint8_t)i;
        }
        for (int l = len - 1; l >= 1; l--) /* inward: the rest of the part from each body as one */
            for (int e = 0; e < 10; e++) dyn->still_sub[at[l - 1]][e] += dyn->still_sub[at[l]][e];
        for (int i = r; i; i = next[i]) { /* outward again: each joint's torque, linear in the parent's motion */
            const int j = i - 1;
            still_step(m, kin, j, i == r, &R, &o);
            const float *S = dyn->still_sub[i], M = S[0], *I = &S[4];
            const v3 h = stride_v3(S[1], S[2], S[3]);
            /* tau = a . (N - o x F), N = I dw + w x I w + h x acc, F = M acc + dw x h + w x (w x h),
             * with b = a x o: acc's coefficients a x h - M b, dw's I a - h x b, and w's the
             * quadratic form sym(I [a]x) - sym(b h^T) + (b . h) E */
            const v3 a = mapply(&R, m->joints[j].axis);
            const v3 b = vcross(a, o);
            const v3 ca = vsub(vcross(a, h), vscl(b, M));
            const stride_mat3 Im = inertia_m3(I), ax = {{0.0f, -a.z, a.y, a.z, 0.0f, -a.x, -a.y, a.x, 0.0f}};
            const v3 cd = vsub(mapply(&Im, a), vcross(h, b));
            const stride_mat3 IA = stride_m3_mul(&Im, &ax); /* I [a]x */
            const float *A = IA.m, bv[3] = {b.x, b.y, b.z}, hv[3] = {h.x, h.y, h.z}, bh = vdot(b, h);
            float Q[9]; /* the form */
            for (int u = 0; u < 3; u++)
                for (int v = 0; v < 3; v++)
                    Q[3 * u + v] = 0.5f * (A[3 * u + v] + A[3 * v + u]) - 0.5f * (bv[u] * hv[v] + bv[v] * hv[u]) +
                                   (u == v ? bh : 0.0f);
            float *C = dyn->still_c[j];
            C[0] = ca.x; C[1] = ca.y; C[2] = ca.z;
            C[3] = cd.x; C[4] = cd.y; C[5] = cd.z;
            C[6] = Q[0]; C[7] = Q[4]; C[8] = Q[8];
            C[9] = 2.0f * Q[1]; C[10] = 2.0f * Q[5]; C[11] = 2.0f * Q[2];
            dyn->still_root[i] = (uint8_t)r;
            dyn->still_q[j] = kin->q[j];
        }
    }
}

/* The still parts' joint torques from their parents' motion (the outward pass has been
 * there), and each part's wrench, first moment and mass added to its parent's, as the
 * inward pass would have. */
static __attribute__((noinline)) void still_apply(const stride_model *m, stride_dyn *restrict dyn,
                                                  const uint8_t *roots, int n_roots)
{
    const uint8_t *next = dyn->chain_next;
    for (int k = 0; k < n_roots; k++) {
        const int r = roots[k], p = m->joints[r - 1].parent;
        LD(w, dyn->b[p].w);
        LD(dw, dyn->b[p].dw);
        LD(acc, dyn->b[p].acc);
        LD(u, dyn->b[p].up);
        const float xx = wx * wx, yy = wy * wy, zz = wz * wz, xy = wx * wy, yz = wy * wz, zx = wz * wx;
        for (int i = r; i; i = next[i]) {
            const float *C = dyn->still_c[i - 1];
            dyn->tau[i - 1] = C[0] * accx + C[1] * accy + C[2] * accz + C[3] * dwx + C[4] * dwy + C[5] * dwz +
                              C[6] * xx + C[7] * yy + C[8] * zz + C[9] * xy + C[10] * yz + C[11] * zx;
            dyn->tau_static[i - 1] = C[0] * ux + C[1] * uy + C[2] * uz;
        }
        /* the part as one body moving with its parent */
        const float *S = dyn->still_sub[r], M = S[0], *I = &S[4];
        const float hx = S[1], hy = S[2], hz = S[3];
        CROSS(e, dw, h);
        CROSS(g, w, h);
        CROSS(v, w, g);
        IAPPLY(Iw, I, w);
        IAPPLY(Id, I, dw);
        CROSS(q, w, Iw);
        CROSS(k2, h, acc);
        dyn->b[p].f.x += M * accx + ex + vx;
        dyn->b[p].f.y += M * accy + ey + vy;
        dyn->b[p].f.z += M * accz + ez + vz;
        dyn->b[p].n.x += Idx + qx + k2x;
        dyn->b[p].n.y += Idy + qy + k2y;
        dyn->b[p].n.z += Idz + qz + k2z;
        dyn->b[p].h.x += hx;
        dyn->b[p].h.y += hy;
        dyn->b[p].h.z += hz;
        dyn->b[p].msub += M;
    }
}

/* The classic recursive Newton-Euler in body axes (Luh, Walker and Paul), every vector of a
 * body in its own frame about its own origin: a joint's transform is its plane rotation
 * and its fixed offset, the axis a coordinate vector, a body's centre of mass and inertia
 * constants. Gravity enters as an upward acceleration of the root. The held pose's torques
 * come from each subtree's mass and first moment alone (the static wrench of a subtree is
 * its weight at its centre of mass). External forces are added afterwards in world axes,
 * joint by joint along their body's path to the root. Each joint kind's code is inlined
 * with the kind a constant, so a plane rotation costs what it should. */
void stride_dyn_rnea(const stride_model *restrict m, const stride_kin *restrict kin,
                     const stride_payload *restrict payload, stride_dyn *restrict dyn)
{
    const int nb = m->n_bodies;
    const v3 p0 = kin->body[0].p, upw = vscl(dyn->gravity, -1.0f); /* gravity as the root's upward acceleration */
    const stride_mat3 *R0 = &kin->body[0].R;
    uint8_t kind[STRIDE_MAX_JOINTS]; /* each joint's, found outward, used again inward */
    uint8_t roots[STRIDE_MAX_BODIES];
    uint32_t skip = 0;
    int stale = 0;
    const int n_still = dyn->n_chains ? still_parts(kin, dyn, roots, &skip, &stale) : 0;
    if (stale) still_make(m, kin, dyn, roots, n_still);
    if (nb > 0) { /* the root: its motion is the base's, in its own axes */
        const v3 w = mapply_t(R0, dyn->base.omega), dw = mapply_t(R0, dyn->base.alpha);
        const v3 acc = mapply_t(R0, vadd(dyn->base.a, upw));
        dyn->b[0].w = w;
        dyn->b[0].dw = dw;
        dyn->b[0].acc = acc;
        dyn->b[0].up = mapply_t(R0, upw);
        body_wrench(dyn, 0, w.x, w.y, w.z, dw.x, dw.y, dw.z, acc.x, acc.y, acc.z);
    }
    /* outward: parents before children */
    for (int i = 1; i < nb; i++) {
        /* X, Y, Z: a plane rotation about that axis; OTHER: through world axes */
        switch (kind[i - 1] = (skip >> (i - 1)) & 1u ? (uint8_t)STILL : stride_chain_kind(&m->joints[i - 1])) {
        case STILL: break;
        case STRIDE_AXIS_X: motion_out(m, kin, dyn, i, STRIDE_AXIS_X); break;
        case STRIDE_AXIS_Y: motion_out(m, kin, dyn, i, STRIDE_AXIS_Y); break;
        case STRIDE_AXIS_Z: motion_out(m, kin, dyn, i, STRIDE_AXIS_Z); break;
        default: motion_out(m, kin, dyn, i, STRIDE_AXIS_OTHER);
        }
    }
    if (n_still) still_apply(m, dyn, roots, n_still);
    /* inward: children before parents (parent index < child index) */
    for (int i = nb - 1; i >= 1; i--) {
        switch (kind[i - 1]) {
        case STILL: break;
        case STRIDE_AXIS_X: wrench_in(m, kin, dyn, i, STRIDE_AXIS_X); break;
        case STRIDE_AXIS_Y: wrench_in(m, kin, dyn, i, STRIDE_AXIS_Y); break;
        case STRIDE_AXIS_Z: wrench_in(m, kin, dyn, i, STRIDE_AXIS_Z); break;
        default: wrench_in(m, kin, dyn, i, STRIDE_AXIS_OTHER);
        }
    }
    /* the whole robot in world axes, moments about the root origin */
    const v3 hw = mapply(R0, dyn->b[0].h);
    const float inv_m = 1.0f / dyn->total_mass;
    dyn->com_world = vadd(p0, vscl(hw, inv_m));
    v3 F = mapply(R0, dyn->b[0].f), N = mapply(R0, dyn->b[0].n);
    v3 Fs = vscl(upw, dyn->b[0].msub), Ns = vcross(hw, upw);
    if (payload) {
        /* an external force: off the subtree wrench of every joint between it and the root */
        for (int s = 0; s < STRIDE_MAX_FORCES; s++) {
            const stride_ext_force *x = &payload->force[s];
            if (!x->active || x->body < 0 || x->body >= nb) continue;
            const int b = x->body;
            const stride_mat3 *Rb = &kin->body[b].R;
            const v3 pt = vadd(vsub(kin->body[b].p, p0), mapply(Rb, x->point)); /* about the root origin */
            const v3 fw = x->frame == STRIDE_FORCE_BODY ? mapply(Rb, x->force) : x->force;
            const v3 mo = vcross(pt, fw);
            F = vsub(F, fw);
            N = vsub(N, mo);
            Fs = vsub(Fs, fw);
            Ns = vsub(Ns, mo);
            for (int i = b; i >= 1; i = m->joints[i - 1].parent) {
                const int j = i - 1;
                const v3 a = joint_axis(&kin->body[i].R, &m->joints[j]), lever = vsub(pt, vsub(kin->body[i].p, p0));
                const float dt = vdot(a, vcross(lever, fw));
                dyn->tau[j] -= dt;
                dyn->tau_static[j] -= dt;
            }
        }
    }
    dyn->f_total = F;
    dyn->n_total = N;
    dyn->f_static = Fs;
    dyn->n_static = Ns;
    dyn->ground.f = F;
    dyn->ground.n = vadd(N, vcross(p0, F));
    dyn->ground_static.f = Fs;
    dyn->ground_static.n = vadd(Ns, vcross(p0, Fs));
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
    const stride_pose *sole = kin->sole;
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
    split_wrench(m, kin, dyn, sole, dyn->f_total, dyn->n_total, h, f, n);
    split_wrench(m, kin, dyn, sole, dyn->f_static, dyn->n_static, h, fs, ns);
    const v3 p0 = kin->body[0].p, Fs = dyn->f_static, Ns = dyn->n_static;
    for (int s = 0; s < 2; s++) {
        dyn->foot[s].f = f[s];
        dyn->foot[s].n = vadd(n[s], vcross(p0, f[s]));
        /* The foot's share enters at the foot: every joint between it and the root carries
         * it, which is the same as rooting the tree at the stance foot. */
        for (int k = 0; k < STRIDE_LEG_DOF; k++) {
            const int j = m->leg[s][k];
            /* the joint's world axis, and its origin about the root origin */
            const v3 a = joint_axis(&kin->body[j + 1].R, &m->joints[j]), ri = vsub(kin->body[j + 1].p, p0);
            /* a wrench (f, n) about the root origin turns joint j by a . (n - ri x f), which
             * is a . n - f . (a x ri): a x ri once for the three wrenches below */
            const v3 g = vcross(a, ri);
            /* this pose held on this foot alone (the whole static wrench through the leg) */
            if (dyn->want_alone) dyn->tau_static_alone[j] = dyn->tau_static[j] - (vdot(a, Ns) - vdot(Fs, g));
            if (dyn->share[s] <= 0.0f) continue;
            dyn->tau[j] -= vdot(a, n[s]) - vdot(f[s], g);
            dyn->tau_static[j] -= vdot(a, ns[s]) - vdot(fs[s], g);
        }
    }
    dyn->floor_z = h;
    /* ZMP of the total wrench on the floor plane z = h:
     * p_x = (h f_x - n_y) / f_z, p_y = (h f_y + n_x) / f_z (moment about the world origin) */
    const float fz = dyn->ground.f.z;
    dyn->zmp_valid = dyn->support != STRIDE_SUPPORT_NONE && fz > 1e-3f * dyn->total_mass * STRIDE_GRAVITY;
    if (dyn->zmp_valid) {
        zmp_on(dyn->ground.f, dyn->ground.n, h, &dyn->zmp[0], &dyn->zmp[1]);
        dyn->zmp_margin = NAN; /* stride_dyn_zmp_margin's */
    } else {
        dyn->zmp[0] = dyn->com_world.x;
        dyn->zmp[1] = dyn->com_world.y;
        dyn->zmp_margin = -INFINITY;
    }
}

void stride_dyn_zmp_margin(const stride_model *m, const stride_kin *kin, stride_dyn *dyn)
{
    if (!dyn->zmp_valid) return; /* -INFINITY already */
    stride_polygon poly;
    stride_support_polygon(m, kin, dyn->support, &poly);
    dyn->zmp_margin = stride_polygon_margin(&poly, dyn->zmp[0], dyn->zmp[1]);
}

void stride_dyn_balance(const stride_model *m, const stride_kin *kin, stride_dyn *dyn)
{
    (void)m;
    const v3 p0 = kin->body[0].p, F = dyn->f_total, N = dyn->n_total;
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
#ifdef RNEA_TWICE
    stride_dyn_rnea(m, kin, payload, dyn);
#endif
    stride_dyn_ground(m, kin, dyn);
    stride_dyn_zmp_margin(m, kin, dyn);
    stride_dyn_balance(m, kin, dyn);
}
