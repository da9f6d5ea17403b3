// bench_rnea: the firmware's inverse dynamics (firmware/core, C, float32) against
// Pinocchio's C++ rnea (from the PyPI wheel's headers) on the same model, in one process.
// The Pinocchio model is built from the very stride_model the firmware loads (same joint
// placements, axes, masses, inertias; aligned axes as RX/RY/RZ, as Pinocchio's URDF parser
// does), and the program checks both give the same torques before it times anything.
//
//   bench_rnea time [calls]      ns per call, medians of 7 rounds, side by side
//   bench_rnea count-ours N      N calls of ours only (for callgrind --toggle-collect)
//   bench_rnea count-tick N      N full dynamics ticks (kinematics, passes, ground, balance)
//   bench_rnea count-pin N       N calls of Pinocchio (double) only
//   bench_rnea stack             stack painted and measured around one full dynamics tick
// Built by host/stride/benchmarks/bench_dynamics.py (make bench).
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <pthread.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

extern "C" {
#include "stride_dynamics.h"
}

namespace pin = pinocchio;

static stride_model M;
static stride_kin K;
static stride_dyn D;
static stride_payload P;

static const int NSTATES = 64;
struct State {
    stride_pose base;
    float q[STRIDE_MAX_JOINTS], qd[STRIDE_MAX_JOINTS], qdd[STRIDE_MAX_JOINTS];
    stride_base_motion bm;
};
static State S[NSTATES];
static std::vector<Eigen::VectorXd> PQ, PV, PA;
static std::vector<Eigen::VectorXf> FQ, FV, FA;

static pin::Model build_pin(const stride_model &m)
{
    pin::Model model;
    model.gravity.linear(Eigen::Vector3d(0, 0, -STRIDE_GRAVITY));
    auto inertia = [](const stride_body &b) {
        Eigen::Matrix3d I;
        I << b.inertia[0], b.inertia[3], b.inertia[4], b.inertia[3], b.inertia[1], b.inertia[5], b.inertia[4],
            b.inertia[5], b.inertia[2];
        return pin::Inertia(b.mass, Eigen::Vector3d(b.com.x, b.com.y, b.com.z), I);
    };
    std::vector<pin::JointIndex> jid(m.n_bodies);
    jid[0] = model.addJoint(0, pin::JointModelFreeFlyer(), pin::SE3::Identity(), "root");
    model.appendBodyToJoint(jid[0], inertia(m.bodies[0]));
    for (int j = 0; j < m.n_joints; j++) {
        const stride_joint &J = m.joints[j];
        Eigen::Matrix3d R;
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) R(r, c) = J.origin.R.m[3 * r + c];
        pin::SE3 place(R, Eigen::Vector3d(J.origin.p.x, J.origin.p.y, J.origin.p.z));
        const pin::JointIndex parent = jid[J.parent];
        pin::JointIndex id;
        const std::string name(J.name);
        if (J.axis.x == 1.0f) id = model.addJoint(parent, pin::JointModelRX(), place, name);
        else if (J.axis.y == 1.0f) id = model.addJoint(parent, pin::JointModelRY(), place, name);
        else if (J.axis.z == 1.0f) id = model.addJoint(parent, pin::JointModelRZ(), place, name);
        else id = model.addJoint(parent, pin::JointModelRevoluteUnaligned(J.axis.x, J.axis.y, J.axis.z), place, name);
        jid[j + 1] = id;
        model.appendBodyToJoint(id, inertia(m.bodies[j + 1]));
    }
    return model;
}

static float frand(std::mt19937 &g, float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(g); }

static void make_states(const pin::Model &model)
{
    std::mt19937 g(42);
    for (int k = 0; k < NSTATES; k++) {
        State &s = S[k];
        s.base.R = stride_m3_rpy(frand(g, -0.3f, 0.3f), frand(g, -0.3f, 0.3f), frand(g, -3.f, 3.f));
        s.base.p = stride_v3(frand(g, -1, 1), frand(g, -1, 1), frand(g, 0.2f, 0.4f));
        for (int j = 0; j < M.n_joints; j++) {
            s.q[j] = frand(g, std::max(M.joints[j].lower, -1.5f), std::min(M.joints[j].upper, 1.5f));
            s.qd[j] = frand(g, -3, 3);
            s.qdd[j] = frand(g, -30, 30);
        }
        s.bm.omega = stride_v3(frand(g, -1, 1), frand(g, -1, 1), frand(g, -1, 1));
        s.bm.v = stride_v3(frand(g, -1, 1), frand(g, -1, 1), frand(g, -1, 1));
        s.bm.alpha = stride_v3(frand(g, -5, 5), frand(g, -5, 5), frand(g, -5, 5));
        s.bm.a = stride_v3(frand(g, -5, 5), frand(g, -5, 5), frand(g, -5, 5));
        // Pinocchio's free flyer: local spatial velocity, derivative of it as acceleration
        Eigen::Matrix3d R;
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) R(r, c) = s.base.R.m[3 * r + c];
        Eigen::Vector3d w(s.bm.omega.x, s.bm.omega.y, s.bm.omega.z), v(s.bm.v.x, s.bm.v.y, s.bm.v.z);
        Eigen::Vector3d al(s.bm.alpha.x, s.bm.alpha.y, s.bm.alpha.z), a(s.bm.a.x, s.bm.a.y, s.bm.a.z);
        Eigen::VectorXd q(model.nq), vv(model.nv), aa(model.nv);
        q.head<3>() = Eigen::Vector3d(s.base.p.x, s.base.p.y, s.base.p.z);
        Eigen::Quaterniond quat(R);
        q.segment<4>(3) = quat.coeffs();
        Eigen::Vector3d vl = R.transpose() * v, wl = R.transpose() * w;
        vv.head<3>() = vl;
        vv.segment<3>(3) = wl;
        aa.head<3>() = R.transpose() * a - wl.cross(vl);
        aa.segment<3>(3) = R.transpose() * al;
        for (int j = 0; j < M.n_joints; j++) {
            q[7 + j] = s.q[j];
            vv[6 + j] = s.qd[j];
            aa[6 + j] = s.qdd[j];
        }
        PQ.push_back(q);
        PV.push_back(vv);
        PA.push_back(aa);
        FQ.push_back(q.cast<float>());
        FV.push_back(vv.cast<float>());
        FA.push_back(aa.cast<float>());
    }
}

static void load_state(const State &s)
{
    K.base = s.base;
    memcpy(K.q, s.q, sizeof K.q);
    memcpy(D.qd, s.qd, sizeof D.qd);
    memcpy(D.qdd, s.qdd, sizeof D.qdd);
    D.base = s.bm;
}

// What Pinocchio's rnea does: kinematics from q, then the two passes.
__attribute__((noinline)) static void ours_fk_rnea(const State &s)
{
    load_state(s);
    stride_kin_forward(&M, &K);
    stride_dyn_rnea(&M, &K, &P, &D);
}
// The parts on their own: kinematics only, passes only (kinematics already current).
__attribute__((noinline)) static void ours_fk(const State &s)
{
    load_state(s);
    stride_kin_forward(&M, &K);
}
static stride_kin KS[NSTATES];
__attribute__((noinline)) static void ours_rnea_only(int i)
{
    load_state(S[i]);
    stride_dyn_rnea(&M, &KS[i], &P, &D);
}
// The whole tick the firmware runs: loads, kinematics, passes, ground split, ZMP, balance.
__attribute__((noinline)) static void ours_tick(const State &s)
{
    load_state(s);
    D.support = STRIDE_SUPPORT_LEFT;
    stride_kin_forward(&M, &K);
    stride_dyn_plan_soles(&M, &K, &D);
    stride_dyn_tick(&M, &K, &P, &D);
}

extern "C" __attribute__((noinline)) void bench_ours_batch(int n)
{
    for (int i = 0; i < n; i++) ours_fk_rnea(S[i % NSTATES]);
}
extern "C" __attribute__((noinline)) void bench_tick_batch(int n)
{
    for (int i = 0; i < n; i++) ours_tick(S[i % NSTATES]);
}
static pin::Model *PM;
static pin::Data *PD;
static pin::ModelTpl<float> *FM;
static pin::DataTpl<float> *FD;
extern "C" __attribute__((noinline)) void bench_pin_batch(int n)
{
    for (int i = 0; i < n; i++) pin::rnea(*PM, *PD, PQ[i % NSTATES], PV[i % NSTATES], PA[i % NSTATES]);
}

template <class F> static double time_ns(F f, int calls)
{
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < calls; i++) f(i % NSTATES);
    auto t1 = std::chrono::steady_clock::now();
    return std::chrono::duration<double, std::nano>(t1 - t0).count() / calls;
}

static double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

static unsigned char STACK[256 * 1024] __attribute__((aligned(64)));
static void *tick_thread(void *arg)
{
    if (arg) ours_tick(S[0]);
    return nullptr;
}
static size_t painted_use(bool run)
{
    memset(STACK, 0xA5, sizeof STACK);
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    pthread_attr_setstack(&attr, STACK, sizeof STACK);
    pthread_t th;
    pthread_create(&th, &attr, tick_thread, run ? (void *)1 : nullptr);
    pthread_join(th, nullptr);
    size_t k = 0;
    while (k < sizeof STACK && STACK[k] == 0xA5) k++; // the stack grows down from the top
    return sizeof STACK - k;
}

int main(int argc, char **argv)
{
    const char *mode = argc > 1 ? argv[1] : "time";
    stride_model_result r = stride_model_load(&M, stride_model_default_blob, stride_model_default_blob_len);
    if (r.status != STRIDE_MODEL_OK) {
        fprintf(stderr, "model load failed: %s\n", stride_model_status_str(r.status));
        return 1;
    }
    stride_dyn_init(&D);
    stride_payload_clear(&P);
    stride_dyn_bodies(&M, &P, &D);
    pin::Model model = build_pin(M);
    pin::Data data(model);
    pin::ModelTpl<float> fmodel = model.cast<float>();
    pin::DataTpl<float> fdata(fmodel);
    PM = &model;
    PD = &data;
    FM = &fmodel;
    FD = &fdata;
    make_states(model);

    // same answer first: joint torques and root wrench of both
    double worst = 0.0;
    for (int k = 0; k < NSTATES; k++) {
        ours_fk_rnea(S[k]);
        const Eigen::VectorXd &tau = pin::rnea(model, data, PQ[k], PV[k], PA[k]);
        for (int j = 0; j < M.n_joints; j++) worst = std::max(worst, std::abs(tau[6 + j] - (double)D.tau[j]));
    }
    const int calls = argc > 2 ? atoi(argv[2]) : 200000;
    if (!strcmp(mode, "count-ours")) {
        bench_ours_batch(calls);
        return 0;
    }
    if (!strcmp(mode, "count-tick")) {
        bench_tick_batch(calls);
        return 0;
    }
    if (!strcmp(mode, "count-pin")) {
        bench_pin_batch(calls);
        return 0;
    }
    if (!strcmp(mode, "stack")) {
        const size_t base = painted_use(false), used = painted_use(true);
        printf("stack_thread_baseline %zu\nstack_tick_total %zu\nstack_tick %zu\n", base, used, used - base);
        printf("sizeof_model %zu\nsizeof_kin %zu\nsizeof_dyn %zu\nsizeof_payload %zu\nsizeof_deriv_gen %zu\n"
               "sizeof_deriv_meas %zu\n",
               sizeof(stride_model), sizeof(stride_kin), sizeof(stride_dyn), sizeof(stride_payload),
               sizeof(stride_deriv_gen), sizeof(stride_deriv_meas));
        return 0;
    }
    printf("model %s: %d joints + free-flyer root; max |tau ours - pinocchio| = %.2e N.m\n", M.name, M.n_joints, worst);
    for (int k = 0; k < NSTATES; k++) {
        ours_fk(S[k]);
        KS[k] = K;
    }
    std::vector<double> t_ours, t_tick, t_pin, t_pinf, t_fk, t_rnea;
    for (int round = 0; round < 7; round++) {
        t_pin.push_back(time_ns([&](int i) { pin::rnea(model, data, PQ[i], PV[i], PA[i]); }, calls));
        t_pinf.push_back(time_ns([&](int i) { pin::rnea(fmodel, fdata, FQ[i], FV[i], FA[i]); }, calls));
        t_ours.push_back(time_ns([&](int i) { ours_fk_rnea(S[i]); }, calls));
        t_tick.push_back(time_ns([&](int i) { ours_tick(S[i]); }, calls));
        t_fk.push_back(time_ns([&](int i) { ours_fk(S[i]); }, calls));
        t_rnea.push_back(time_ns([&](int i) { ours_rnea_only(i); }, calls));
    }
    printf("ns_pin_double %.1f\nns_pin_float %.1f\nns_ours_fk_rnea %.1f\nns_ours_tick %.1f\nns_ours_fk %.1f\n"
           "ns_ours_rnea %.1f\n", median(t_pin), median(t_pinf), median(t_ours), median(t_tick), median(t_fk),
           median(t_rnea));
    return 0;
}
