/* Unit tests of the inverse dynamics against closed forms: a single pendulum and a planar
 * two-link arm (textbook equations of motion), static equilibrium of the reference robot
 * (static torque = gradient of the potential energy with the stance foot held, the ground
 * carrying the weight under the centre of mass), loads (parallel axis theorem, detach),
 * external forces (a downward force = the weight of a load at that point). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <string.h>
#include <cmocka.h>

#include "stride_dynamics.h"
#include "stride_strength.h"

/* cmocka's float assertions take double (-Wdouble-promotion): a float one of our own. */
static void near_(float a, float b, float tol, const char *expr, int line)
{
    if (!(fabsf(a - b) <= tol)) {
        print_error("line %d: %s = %.9g, expected %.9g (tolerance %.3g)\n", line, expr, (double)a, (double)b,
                    (double)tol);
        fail();
    }
}
#define NEAR(a, b, tol) near_((a), (b), (tol), #a, __LINE__)

static stride_model M;
static stride_kin K;
static stride_dyn D;
static stride_payload P;

static const float G = STRIDE_GRAVITY;

/* A chain of planar links about y hanging from a fixed root: link k has length len[k]
 * (next joint at (0,0,-len)), com at (0,0,-lc[k]), mass m[k], Iyy I[k]. */
static void chain_model(int n, const float *len, const float *lc, const float *m, const float *I)
{
    memset(&M, 0, sizeof M);
    M.n_joints = n;
    M.n_bodies = n + 1;
    M.bodies[0].mass = 1.0f;
    for (int k = 0; k < n; k++) {
        stride_joint *j = &M.joints[k];
        j->parent = (int16_t)k;
        j->origin = stride_pose_identity();
        if (k > 0) j->origin.p = stride_v3(0, 0, -len[k - 1]);
        j->axis = stride_v3(0, 1, 0);
        stride_body *b = &M.bodies[k + 1];
        b->mass = m[k];
        b->com = stride_v3(0, 0, -lc[k]);
        b->inertia[0] = I[k];
        b->inertia[1] = I[k];
        b->inertia[2] = 0.5f * I[k];
    }
}

/* Fixed root: zero root motion, no support (the root wrench is just reported). */
static void run_fixed(const float *q, const float *qd, const float *qdd, const stride_payload *pay)
{
    stride_dyn_init(&D);
    K.base = stride_pose_identity();
    memcpy(K.q, q, (size_t)M.n_joints * sizeof(float));
    memcpy(D.qd, qd, (size_t)M.n_joints * sizeof(float));
    memcpy(D.qdd, qdd, (size_t)M.n_joints * sizeof(float));
    stride_kin_forward(&M, &K);
    stride_dyn_bodies(&M, pay, &D);
    stride_dyn_rnea(&M, &K, pay, &D);
}

static void test_single_pendulum(void **state)
{
    (void)state;
    const float L = 0.3f, mass = 0.7f, Iyy = 0.002f;
    const float len[1] = {L}, lc[1] = {L}, m[1] = {mass}, I[1] = {Iyy};
    chain_model(1, len, lc, m, I);
    for (int k = 0; k < 20; k++) {
        float q = -2.0f + 0.21f * (float)k, qd = 1.5f - 0.1f * (float)k, qdd = 7.0f - 0.9f * (float)k;
        run_fixed(&q, &qd, &qdd, NULL);
        const float expect = (mass * L * L + Iyy) * qdd + mass * G * L * sinf(q);
        NEAR(D.tau[0], expect, 1e-5f * (1.0f + fabsf(expect)));
        NEAR(D.tau_static[0], mass * G * L * sinf(q), 1e-5f);
        /* the root carries the weight plus the centripetal pull */
        const float fz = (1.0f + mass) * G + mass * L * (qdd * sinf(q) + qd * qd * cosf(q));
        NEAR(D.ground.f.z, fz, 1e-4f);
    }
}

static void test_two_link_arm(void **state)
{
    (void)state;
    const float len[2] = {0.25f, 0.2f}, lc[2] = {0.12f, 0.09f}, m[2] = {0.9f, 0.5f}, I[2] = {0.004f, 0.0015f};
    chain_model(2, len, lc, m, I);
    const float a = I[0] + I[1] + m[0] * lc[0] * lc[0] + m[1] * (len[0] * len[0] + lc[1] * lc[1]);
    const float b = m[1] * len[0] * lc[1], d = I[1] + m[1] * lc[1] * lc[1];
    for (int k = 0; k < 30; k++) {
        const float q[2] = {-1.5f + 0.1f * (float)k, 2.0f - 0.13f * (float)k};
        const float qd[2] = {0.8f - 0.07f * (float)k, -1.1f + 0.09f * (float)k};
        const float qdd[2] = {3.0f - 0.3f * (float)k, -5.0f + 0.4f * (float)k};
        run_fixed(q, qd, qdd, NULL);
        const float c2 = cosf(q[1]), s2 = sinf(q[1]);
        const float g1 = m[0] * G * lc[0] * sinf(q[0]) + m[1] * G * (len[0] * sinf(q[0]) + lc[1] * sinf(q[0] + q[1]));
        const float g2 = m[1] * G * lc[1] * sinf(q[0] + q[1]);
        const float t1 = (a + 2 * b * c2) * qdd[0] + (d + b * c2) * qdd[1] - b * s2 * (2 * qd[0] * qd[1] + qd[1] * qd[1]) + g1;
        const float t2 = (d + b * c2) * qdd[0] + d * qdd[1] + b * s2 * qd[0] * qd[0] + g2;
        NEAR(D.tau[0], t1, 2e-5f * (1.0f + fabsf(t1)));
        NEAR(D.tau[1], t2, 2e-5f * (1.0f + fabsf(t2)));
        NEAR(D.tau_static[0], g1, 2e-5f);
        NEAR(D.tau_static[1], g2, 2e-5f);
    }
}

static void load_default(void)
{
    stride_model_result r = stride_model_load(&M, stride_model_default_blob, stride_model_default_blob_len);
    assert_int_equal(r.status, STRIDE_MODEL_OK);
}

/* A bent standing pose of the default model (knees bent, both feet level). */
static void stand_pose(float *q)
{
    memset(q, 0, STRIDE_MAX_JOINTS * sizeof(float));
    for (int s = 0; s < 2; s++) {
        q[M.leg[s][STRIDE_HIP_PITCH]] = -0.4f;
        q[M.leg[s][STRIDE_KNEE]] = 0.8f;
        q[M.leg[s][STRIDE_ANKLE_PITCH]] = -0.4f;
    }
}

/* Potential energy with the left foot held where it is at q0: the root is placed so that
 * the foot body keeps its world pose. */
static float potential_left_fixed(const float *q, const stride_pose *foot_world)
{
    static stride_kin k;
    k.base = stride_pose_identity();
    memcpy(k.q, q, sizeof k.q);
    stride_kin_forward(&M, &k);
    const int foot = M.leg[STRIDE_LEFT][STRIDE_ANKLE_ROLL] + 1;
    stride_pose inv = stride_pose_inv(&k.body[foot]);
    k.base = stride_pose_mul(foot_world, &inv);
    stride_kin_forward(&M, &k);
    float V = 0.0f;
    for (int b = 0; b < M.n_bodies; b++) {
        stride_vec3 c = stride_pose_apply(&k.body[b], D.com[b]);
        V += D.mass[b] * G * c.z;
    }
    return V;
}

static void test_static_equilibrium_is_gradient_of_potential(void **state)
{
    (void)state;
    load_default();
    float q[STRIDE_MAX_JOINTS], zero[STRIDE_MAX_JOINTS] = {0};
    stand_pose(q);
    q[M.waist[STRIDE_WAIST_PITCH] >= 0 ? M.waist[STRIDE_WAIST_PITCH] : 0] += 0.3f;
    stride_payload_clear(&P);
    assert_true(stride_load_attach(&P, &M, M.torso_body, 0.5f, stride_v3(0.03f, 0.01f, 0.1f), NULL) >= 0);
    stride_dyn_init(&D);
    K.base = stride_pose_identity();
    K.base.p = stride_v3(0.3f, -0.2f, 0.28f);
    memcpy(K.q, q, sizeof K.q);
    memcpy(D.qd, zero, sizeof D.qd);
    memcpy(D.qdd, zero, sizeof D.qdd);
    stride_kin_forward(&M, &K);
    D.support = STRIDE_SUPPORT_LEFT;
    stride_dyn_plan_soles(&M, &K, &D);
    stride_dyn_tick(&M, &K, &P, &D);
    /* held still: dynamic = static, the ground carries exactly the weight */
    for (int j = 0; j < M.n_joints; j++) NEAR(D.tau[j], D.tau_static[j], 1e-5f);
    NEAR(D.ground.f.z, (M.total_mass + 0.5f) * G, 1e-4f);
    NEAR(D.ground.f.x, 0.0f, 1e-5f);
    /* ZMP right under the centre of mass */
    NEAR(D.zmp[0], D.com_world.x, 1e-5f);
    NEAR(D.zmp[1], D.com_world.y, 1e-5f);
    /* static torque = dV/dq with the stance foot fixed, for every joint */
    const int foot = M.leg[STRIDE_LEFT][STRIDE_ANKLE_ROLL] + 1;
    const stride_pose foot_world = K.body[foot];
    for (int j = 0; j < M.n_joints; j++) {
        float qp[STRIDE_MAX_JOINTS], qm[STRIDE_MAX_JOINTS];
        memcpy(qp, q, sizeof qp);
        memcpy(qm, q, sizeof qm);
        const float h = 2e-3f;
        qp[j] += h;
        qm[j] -= h;
        const float grad = (potential_left_fixed(qp, &foot_world) - potential_left_fixed(qm, &foot_world)) / (2 * h);
        NEAR(D.tau_static[j], grad, 4e-3f);
    }
}

/* The bodies stride_dyn_kin_need marks are all the tick's stages read: with only those
 * posed (stride_kin_forward_some; the others left NaN), the RNEA, the ground and the
 * balance stage give exactly what every body posed gives, with a load and forces on bodies
 * nothing else needs (a load on one, a world push and a body-frame force on others) and
 * the robot moving. The marked bodies' poses are the full pass's, the others untouched. */
static void test_some_bodies_serve_every_stage(void **state)
{
    (void)state;
    load_default();
    uint8_t need[STRIDE_MAX_BODIES];
    stride_dyn_kin_need(&M, NULL, need);
    int spare[STRIDE_MAX_BODIES], n_spare = 0;
    for (int b = 0; b < M.n_bodies; b++)
        if (!need[b]) spare[n_spare++] = b;
    assert_true(n_spare >= 3); /* the reference robot's arms: only their joints' cos and sin */
    stride_payload_clear(&P);
    /* the last body is a leaf: its mark can only come from the load on it */
    assert_true(stride_load_attach(&P, &M, spare[n_spare - 1], 0.3f, stride_v3(0.01f, 0.02f, -0.05f), NULL) >= 0);
    assert_true(stride_force_apply(&P, &M, spare[0], stride_v3(0.0f, 0.01f, -0.04f),
                                   stride_v3(3.0f, -2.0f, 1.0f), STRIDE_FORCE_WORLD) >= 0);
    assert_true(stride_force_apply(&P, &M, spare[n_spare / 2], stride_v3(0.02f, 0.0f, 0.0f),
                                   stride_v3(-1.0f, 0.5f, 2.0f), STRIDE_FORCE_BODY) >= 0);
    stride_dyn_kin_need(&M, &P, need);
    for (int k = 0; k < 3; k++) {
        const int b = k == 0 ? spare[n_spare - 1] : (k == 1 ? spare[0] : spare[n_spare / 2]);
        for (int i = b; ; i = M.joints[i - 1].parent) { /* marked, with every parent */
            assert_true(need[i]);
            if (i == 0) break;
        }
    }
    float q[STRIDE_MAX_JOINTS];
    stand_pose(q);
    static stride_kin Ks;
    static stride_dyn Df, Ds;
    for (int pass = 0; pass < 2; pass++) {
        stride_kin *k = pass ? &Ks : &K;
        stride_dyn *d = pass ? &Ds : &Df;
        stride_dyn_init(d);
        memset(k, 0, sizeof *k);
        for (int b = 0; b < STRIDE_MAX_BODIES; b++)
            for (int e = 0; e < 9; e++) k->body[b].R.m[e] = k->body[b].p.x = NAN;
        k->base = stride_pose_identity();
        k->base.p = stride_v3(0.1f, -0.05f, 0.28f);
        for (int j = 0; j < M.n_joints; j++) {
            k->q[j] = q[j] + 0.05f * (float)((j % 5) - 2);
            d->qd[j] = 0.3f * (float)((j % 3) - 1);
            d->qdd[j] = 2.0f * (float)((j % 4) - 1.5f);
        }
        d->base.omega = stride_v3(0.1f, -0.2f, 0.05f);
        d->base.alpha = stride_v3(-0.5f, 0.3f, 0.2f);
        d->base.a = stride_v3(0.4f, 0.1f, -0.3f);
        if (pass) stride_kin_forward_some(&M, k, need);
        else stride_kin_forward(&M, k);
        d->support = STRIDE_SUPPORT_BOTH;
        stride_dyn_plan_soles(&M, k, d);
        stride_dyn_bodies(&M, &P, d);
        stride_dyn_rnea(&M, k, &P, d);
        stride_dyn_ground(&M, k, d);
        stride_dyn_balance(&M, k, d);
    }
    for (int b = 0; b < M.n_bodies; b++) {
        if (need[b]) assert_memory_equal(&Ks.body[b], &K.body[b], sizeof K.body[b]);
        else assert_true(isnan(Ks.body[b].p.x));
    }
    assert_memory_equal(Ks.qcs, K.qcs, sizeof K.qcs);
    assert_memory_equal(Ks.sole, K.sole, sizeof K.sole);
    for (int j = 0; j < M.n_joints; j++) {
        assert_true(isfinite(Df.tau[j]));
        assert_memory_equal(&Ds.tau[j], &Df.tau[j], sizeof(float));
        assert_memory_equal(&Ds.tau_static[j], &Df.tau_static[j], sizeof(float));
        assert_memory_equal(&Ds.tau_static_alone[j], &Df.tau_static_alone[j], sizeof(float));
    }
    assert_memory_equal(&Ds.ground, &Df.ground, sizeof Df.ground);
    assert_memory_equal(&Ds.ground_static, &Df.ground_static, sizeof Df.ground_static);
    assert_memory_equal(Ds.foot, Df.foot, sizeof Df.foot);
    assert_memory_equal(&Ds.com_world, &Df.com_world, sizeof Df.com_world);
    assert_memory_equal(Ds.zmp, Df.zmp, sizeof Df.zmp);
    assert_memory_equal(&Ds.balance, &Df.balance, sizeof Df.balance);
    assert_memory_equal(Ds.balance_foot, Df.balance_foot, sizeof Df.balance_foot);
    /* without want_alone the ground stage leaves tau_static_alone as it was, and all else alike */
    for (int j = 0; j < M.n_joints; j++) Ds.tau_static_alone[j] = NAN;
    Ds.want_alone = 0;
    stride_dyn_rnea(&M, &Ks, &P, &Ds);
    stride_dyn_ground(&M, &Ks, &Ds);
    for (int j = 0; j < M.n_joints; j++) {
        assert_true(isnan(Ds.tau_static_alone[j]));
        assert_memory_equal(&Ds.tau[j], &Df.tau[j], sizeof(float));
        assert_memory_equal(&Ds.tau_static[j], &Df.tau_static[j], sizeof(float));
    }
    assert_memory_equal(Ds.foot, Df.foot, sizeof Df.foot);
}

/* A chain off the legs whose joints hold still (the arms while the robot walks) is taken as
 * one rigid body with coefficients kept from tick to tick (stride_dyn.still_*). One dyn kept
 * over a run of ticks gives what the passes give on the same inputs (a fresh dyn each tick
 * with the still joints' speeds 1e-30: not still, so every body goes through the passes):
 * both arms still, one arm moving, an arm still only from the elbow down, a still arm moved
 * to another pose, a load put on the forearm and taken off, the robot's root and the other
 * joints moving all along. */
static void test_still_chains_match_the_passes(void **state)
{
    (void)state;
    load_default();
    /* the arms: each a chain of bodies without a leg joint */
    static stride_dyn Dk, Dr;
    stride_dyn_init(&Dk);
    stride_payload_clear(&P);
    stride_dyn_bodies(&M, &P, &Dk);
    assert_int_equal(Dk.n_chains, 2);
    int arm[2][8], len[2] = {0, 0};
    for (int c = 0; c < 2; c++)
        for (int i = Dk.chain[c]; i; i = Dk.chain_next[i]) arm[c][len[c]++] = i;
    assert_true(len[0] >= 2 && len[1] >= 2);
    float q[STRIDE_MAX_JOINTS];
    stand_pose(q);
    int loaded = 0;
    for (int t = 0; t < 60; t++) {
        const int phase = t / 10; /* 0, 1: both still; 2: arm 0 moves; 3: arm 0 still from its second body;
                                     4: both still, arm 1 posed anew halfway; 5: a load on arm 1's last body */
        if (phase == 5 && !loaded) {
            assert_true(stride_load_attach(&P, &M, arm[1][len[1] - 1], 0.4f, stride_v3(0.01f, 0.0f, -0.06f), NULL) >= 0);
            stride_dyn_bodies(&M, &P, &Dk);
            loaded = 1;
        }
        float qd[STRIDE_MAX_JOINTS], qdd[STRIDE_MAX_JOINTS];
        for (int j = 0; j < M.n_joints; j++) {
            qd[j] = 0.4f * sinf(0.3f * (float)t + (float)j);
            qdd[j] = 3.0f * cosf(0.2f * (float)t + 0.5f * (float)j);
            K.q[j] = q[j] + 0.1f * sinf(0.05f * (float)t * (float)(j + 1));
        }
        int still[STRIDE_MAX_BODIES] = {0};
        for (int c = 0; c < 2; c++)
            for (int k = 0; k < len[c]; k++) {
                const int i = arm[c][k];
                int s = 1;
                if (phase == 2 && c == 0) s = 0;
                if (phase == 3 && c == 0 && k == 0) s = 0;
                still[i] = s;
                if (s) {
                    qd[i - 1] = qdd[i - 1] = 0.0f;
                    K.q[i - 1] = 0.3f * (float)(k + 1) * (c ? -1.0f : 1.0f) + (t >= 45 && c == 1 ? 0.2f : 0.0f);
                }
            }
        K.base = stride_pose_identity();
        K.base.p = stride_v3(0.01f * (float)t, -0.05f, 0.28f);
        stride_kin_forward(&M, &K);
        for (int pass = 0; pass < 2; pass++) {
            stride_dyn *d = pass ? &Dr : &Dk;
            if (pass) {
                stride_dyn_init(d);
                stride_dyn_bodies(&M, &P, d);
            }
            for (int j = 0; j < M.n_joints; j++) {
                d->qd[j] = pass && still[j + 1] ? 1e-30f : qd[j];
                d->qdd[j] = qdd[j];
            }
            d->base.omega = stride_v3(0.3f * sinf(0.1f * (float)t), -0.2f, 0.1f);
            d->base.alpha = stride_v3(-0.5f, 0.3f * cosf(0.2f * (float)t), 0.2f);
            d->base.a = stride_v3(0.4f, 0.1f, -0.3f);
            stride_dyn_rnea(&M, &K, &P, d);
        }
        /* the kept dyn took the still parts whole, with coefficients made for them */
        for (int c = 0; c < 2; c++) {
            int root = 0;
            for (int k = 0; k < len[c]; k++)
                if (still[arm[c][k]] && !root) root = arm[c][k];
            for (int k = 0; k < len[c]; k++)
                if (still[arm[c][k]]) assert_int_equal(Dk.still_root[arm[c][k]], root);
        }
        for (int j = 0; j < M.n_joints; j++) {
            NEAR(Dk.tau[j], Dr.tau[j], 2e-5f * (1.0f + fabsf(Dr.tau[j])));
            NEAR(Dk.tau_static[j], Dr.tau_static[j], 2e-5f * (1.0f + fabsf(Dr.tau_static[j])));
        }
        NEAR(Dk.ground.f.x, Dr.ground.f.x, 1e-4f);
        NEAR(Dk.ground.f.z, Dr.ground.f.z, 1e-3f);
        NEAR(Dk.ground.n.x, Dr.ground.n.x, 1e-4f);
        NEAR(Dk.ground.n.y, Dr.ground.n.y, 1e-4f);
        NEAR(Dk.ground_static.n.y, Dr.ground_static.n.y, 1e-4f);
        NEAR(Dk.com_world.x, Dr.com_world.x, 1e-6f);
    }
}

static void test_load_parallel_axis(void **state)
{
    (void)state;
    load_default();
    const int b = M.torso_body;
    const stride_body *body = &M.bodies[b];
    stride_payload_clear(&P);
    const float mL = 0.8f;
    const stride_vec3 pos = stride_v3(0.05f, -0.02f, 0.12f), size = stride_v3(0.1f, 0.06f, 0.04f);
    int slot = stride_load_attach_box(&P, &M, b, mL, pos, size);
    assert_true(slot >= 0);
    stride_dyn_init(&D);
    stride_dyn_bodies(&M, &P, &D);
    const float m1 = body->mass, Mt = m1 + mL;
    stride_vec3 c = stride_v3_scale(stride_v3_add(stride_v3_scale(body->com, m1), stride_v3_scale(pos, mL)), 1.0f / Mt);
    NEAR(D.mass[b], Mt, 1e-6f);
    NEAR(D.com[b].x, c.x, 1e-6f);
    NEAR(D.com[b].z, c.z, 1e-6f);
    /* Ixx about the new com: both parts shifted (y, z offsets), box Ixx = m (sy^2 + sz^2) / 12 */
    const stride_vec3 d1 = stride_v3_sub(body->com, c), d2 = stride_v3_sub(pos, c);
    const float Ixx = body->inertia[0] + m1 * (d1.y * d1.y + d1.z * d1.z) + mL / 12.0f * (size.y * size.y + size.z * size.z) +
                      mL * (d2.y * d2.y + d2.z * d2.z);
    const float Ixz = body->inertia[4] - m1 * d1.x * d1.z - mL * d2.x * d2.z;
    NEAR(D.inertia[b][0], Ixx, 1e-7f);
    NEAR(D.inertia[b][4], Ixz, 1e-8f);
    NEAR(D.total_mass, M.total_mass + mL, 1e-5f);
    /* detach: back to the model's own */
    assert_int_equal(stride_load_detach(&P, slot), slot);
    stride_dyn_bodies(&M, &P, &D);
    NEAR(D.mass[b], body->mass, 0.0f);
    NEAR(D.inertia[b][0], body->inertia[0], 0.0f);
    /* table limits and refusals */
    for (int k = 0; k < STRIDE_MAX_LOADS; k++) assert_int_equal(stride_load_attach(&P, &M, 1, 0.1f, pos, NULL), k);
    assert_int_equal(stride_load_attach(&P, &M, 1, 0.1f, pos, NULL), STRIDE_PAYLOAD_FULL);
    stride_payload_clear(&P);
    assert_int_equal(stride_load_attach(&P, &M, M.n_bodies, 0.1f, pos, NULL), STRIDE_PAYLOAD_BAD_BODY);
    assert_int_equal(stride_load_attach(&P, &M, 1, -0.1f, pos, NULL), STRIDE_PAYLOAD_BAD_VALUE);
    const float bad_I[6] = {1e-3f, 1e-3f, 5e-3f, 0, 0, 0}; /* violates the triangle inequality */
    assert_int_equal(stride_load_attach(&P, &M, 1, 0.1f, pos, bad_I), STRIDE_PAYLOAD_BAD_VALUE);
    assert_int_equal(stride_load_detach(&P, 3), STRIDE_PAYLOAD_BAD_SLOT);
    assert_int_equal(stride_force_apply(&P, &M, 1, pos, stride_v3(NAN, 0, 0), STRIDE_FORCE_WORLD), STRIDE_PAYLOAD_BAD_VALUE);
}

/* A downward force m g at a point equals a point mass m there, for the static torques;
 * and a load changes the torques only from the next tick's stride_dyn_bodies on. */
static void test_force_equals_weight_of_a_load(void **state)
{
    (void)state;
    load_default();
    float q[STRIDE_MAX_JOINTS];
    stand_pose(q);
    const int arm_body = M.arm[STRIDE_LEFT][0] >= 0 ? M.arm[STRIDE_LEFT][0] + 1 : 1;
    const stride_vec3 pt = stride_v3(0.02f, 0.03f, -0.05f);
    float with_load[STRIDE_MAX_JOINTS], with_force[STRIDE_MAX_JOINTS];
    for (int pass = 0; pass < 2; pass++) {
        stride_payload_clear(&P);
        if (pass == 0) stride_load_attach(&P, &M, arm_body, 0.4f, pt, NULL);
        else stride_force_apply(&P, &M, arm_body, pt, stride_v3(0, 0, -0.4f * G), STRIDE_FORCE_WORLD);
        stride_dyn_init(&D);
        K.base = stride_pose_identity();
        K.base.p = stride_v3(0, 0, 0.28f);
        memcpy(K.q, q, sizeof K.q);
        stride_kin_forward(&M, &K);
        D.support = STRIDE_SUPPORT_RIGHT;
        stride_dyn_plan_soles(&M, &K, &D);
        stride_dyn_tick(&M, &K, &P, &D);
        memcpy(pass == 0 ? with_load : with_force, D.tau_static, sizeof with_load);
    }
    for (int j = 0; j < M.n_joints; j++) NEAR(with_load[j], with_force[j], 2e-5f);
    /* a change to the table shows in the next tick, not in results already computed */
    float before = D.tau_static[M.leg[STRIDE_RIGHT][STRIDE_KNEE]];
    stride_force_set(&P, 0, stride_v3(0, 0, -2.0f * G));
    NEAR(D.tau_static[M.leg[STRIDE_RIGHT][STRIDE_KNEE]], before, 0.0f);
    stride_dyn_tick(&M, &K, &P, &D);
    assert_true(fabsf(D.tau_static[M.leg[STRIDE_RIGHT][STRIDE_KNEE]] - before) > 0.01f);
}

static void test_backward_stencil_exact_on_quadratics(void **state)
{
    (void)state;
    static stride_deriv_gen d;
    const float dt = 0.005f;
    stride_deriv_gen_init(&d, 2, dt);
    float qd[2], qdd[2];
    stride_base_motion bm;
    for (int k = 0; k < 10; k++) {
        const float t = dt * (float)k;
        const float q[2] = {0.3f + 0.5f * t + 2.0f * t * t, -1.0f * t * t};
        stride_pose base = stride_pose_identity();
        base.R = stride_m3_axis_angle(stride_v3(0, 0, 1), 0.4f * t); /* steady yaw rate 0.4 rad/s */
        base.p = stride_v3(0.1f * t, 0, 0.28f + 0.5f * t * t);
        stride_deriv_gen_push(&d, &base, q, qd, qdd, &bm);
        if (k >= 2) {
            NEAR(qd[0], 0.5f + 4.0f * t, 2e-4f);
            NEAR(qdd[0], 4.0f, 2e-2f);
            NEAR(qdd[1], -2.0f, 2e-2f);
            NEAR(bm.omega.z, 0.4f, 1e-4f);
            NEAR(bm.alpha.z, 0.0f, 2e-2f);
            NEAR(bm.v.x, 0.1f, 1e-4f);
            NEAR(bm.a.z, 1.0f, 2e-2f);
        }
    }
}

static void test_measured_fit_exact_on_quadratic_ticks_and_smooths_noise(void **state)
{
    (void)state;
    static stride_deriv_meas d;
    const float dt = 0.005f, rpt = 6.2831853f / 4096.0f;
    const float scale[1] = {rpt};
    assert_int_equal(stride_deriv_meas_init(&d, 1, dt, 8, scale), 0);
    assert_int_equal(stride_deriv_meas_init(&d, 1, dt, 2, scale), -1);
    assert_int_equal(stride_deriv_meas_init(&d, 1, dt, 8, scale), 0);
    float qd, qdd;
    /* ticks following an exact integer quadratic: 2048 + 3k + k^2 (k = tick index) */
    for (int k = 0; k < 20; k++) {
        const int32_t t = 2048 + 3 * k + k * k;
        stride_deriv_meas_push(&d, &t, &qd, &qdd);
        if (k >= 8) {
            NEAR(qd, (3.0f + 2.0f * (float)k) * rpt / dt, 1e-3f * fabsf(qd));
            NEAR(qdd, 2.0f * rpt / (dt * dt), 1e-3f * fabsf(qdd));
        }
    }
    /* +-1 tick noise on a still joint: the fit's acceleration noise is well below the raw
     * second difference's (which is (x0 - 2 x1 + x2) / dt^2) */
    assert_int_equal(stride_deriv_meas_init(&d, 1, dt, 8, scale), 0);
    uint32_t seed = 12345u;
    int32_t hist[3] = {0, 0, 0};
    double fit2 = 0.0, raw2 = 0.0;
    int cnt = 0;
    for (int k = 0; k < 400; k++) {
        seed = seed * 1664525u + 1013904223u;
        const int32_t t = 1000 + (int32_t)((seed >> 16) % 3u) - 1;
        stride_deriv_meas_push(&d, &t, &qd, &qdd);
        hist[0] = hist[1];
        hist[1] = hist[2];
        hist[2] = t;
        if (k >= 8) {
            const float raw = (float)(hist[2] - 2 * hist[1] + hist[0]) * rpt / (dt * dt);
            fit2 += (double)(qdd * qdd);
            raw2 += (double)(raw * raw);
            cnt++;
        }
    }
    assert_true(fit2 < 0.05 * raw2);
    (void)cnt;
}

static void test_strength_polynomial_and_violation(void **state)
{
    (void)state;
    stride_strength s = {{2.0f, 0.5f, -1.0f}, 4.0f};
    NEAR(stride_strength_eval(&s, 0.0f, 0.0f, 1.0f), 2.0f, 1e-6f);
    NEAR(stride_strength_eval(&s, 1.0f, 2.0f, 1.0f), 1.5f * 0.5f, 1e-6f);
    NEAR(stride_strength_eval(&s, 1.0f, -2.0f, 0.5f), 1.5f * 0.5f * 0.5f, 1e-6f);
    NEAR(stride_strength_eval(&s, 0.0f, 5.0f, 1.0f), 0.0f, 0.0f); /* beyond no-load speed */
    NEAR(stride_strength_eval(&s, 3.0f, 0.0f, 1.0f), 0.0f, 0.0f); /* polynomial negative */
    load_default();
    float q[STRIDE_MAX_JOINTS] = {0}, qd[STRIDE_MAX_JOINTS] = {0}, tau[STRIDE_MAX_JOINTS] = {0}, ex[STRIDE_MAX_JOINTS];
    uint8_t v[STRIDE_MAX_JOINTS];
    const int kn = M.leg[0][STRIDE_KNEE];
    const float avail = M.joints[kn].strength_pos.c[0];
    tau[kn] = avail * 1.1f;
    tau[0] = -0.5f * M.joints[0].strength_neg.c[0];
    assert_int_equal(stride_strength_check(&M, q, qd, tau, NULL, 1.0f, v, ex), 1);
    assert_int_equal(v[kn], 1);
    assert_int_equal(v[0], 0);
    NEAR(ex[kn], 0.1f * avail, 1e-5f);
    assert_int_equal(stride_strength_check(&M, q, qd, tau, NULL, 1.2f, v, NULL), 0);
    /* the held pose counts too: a knee moving fast has less strength, but the pose held
     * still is judged at rest; a static torque beyond the strength at rest violates even
     * when the motion's torque is inside */
    float ts[STRIDE_MAX_JOINTS] = {0}, mov[2], held[2];
    const float fast = 0.5f * M.joints[kn].strength_pos.speed0;
    stride_strength_available(&M.joints[kn], 0.0f, 0.0f, 1.0f, &held[0], &held[1]);
    stride_strength_judge(&M.joints[kn], 0.0f, fast, 0.0f, NULL, 1.0f, &mov[0], &mov[1], NULL);
    NEAR(held[0], avail, 1e-6f);
    NEAR(mov[0], 0.5f * avail, 1e-6f);
    tau[kn] = 0.4f * avail;
    ts[kn] = 1.05f * avail;
    qd[kn] = fast;
    assert_int_equal(stride_strength_check(&M, q, qd, tau, NULL, 1.0f, v, ex), 0);
    assert_int_equal(stride_strength_check(&M, q, qd, tau, ts, 1.0f, v, ex), 1);
    assert_int_equal(v[kn], 1);
    NEAR(ex[kn], 0.05f * avail, 1e-5f);
    ts[kn] = 0.9f * avail;   /* held inside strength at rest, though over the moving strength */
    assert_int_equal(stride_strength_check(&M, q, qd, tau, ts, 1.0f, v, ex), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_single_pendulum),
        cmocka_unit_test(test_two_link_arm),
        cmocka_unit_test(test_static_equilibrium_is_gradient_of_potential),
        cmocka_unit_test(test_some_bodies_serve_every_stage),
        cmocka_unit_test(test_still_chains_match_the_passes),
        cmocka_unit_test(test_load_parallel_axis),
        cmocka_unit_test(test_force_equals_weight_of_a_load),
        cmocka_unit_test(test_backward_stencil_exact_on_quadratics),
        cmocka_unit_test(test_measured_fit_exact_on_quadratic_ticks_and_smooths_noise),
        cmocka_unit_test(test_strength_polynomial_and_violation),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
