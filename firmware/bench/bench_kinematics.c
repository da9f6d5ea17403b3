/* bench_kinematics: ns per call of whole-body FK + CoM and of one leg IK on the default
 * model. Usage: bench_kinematics [iterations]; prints "name ns_per_call" lines. With a
 * count of 1 it is a fixed workload for callgrind instruction counts. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "stride_kinematics.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    long iters = argc > 1 ? atol(argv[1]) : 200000;
    static stride_model m;
    if (stride_model_load(&m, stride_model_default_blob, stride_model_default_blob_len).status != STRIDE_MODEL_OK) return 1;
    static stride_kin kin;
    kin.base = stride_pose_identity();
    for (int j = 0; j < m.n_joints; j++) kin.q[j] = 0.1f * (float)(j % 3);
    volatile float sink = 0.0f;
    double t0 = now_ns();
    for (long i = 0; i < iters; i++) {
        kin.q[3] = 0.5f + 1e-6f * (float)(i & 1023);
        stride_kin_forward(&m, &kin);
        stride_kin_com(&m, &kin);
        sink += kin.com.x;
    }
    double t1 = now_ns();
    float q6[6] = {0.05f, 0.05f, -0.4f, 0.8f, -0.4f, -0.05f};
    stride_pose target = stride_leg_fk(&m, 0, q6);
    float out[6];
    long ik_iters = iters / 4 > 0 ? iters / 4 : 1;
    double t2 = now_ns();
    for (long i = 0; i < ik_iters; i++) {
        target.p.x = 0.01f + 1e-7f * (float)(i & 1023);
        stride_leg_ik(&m, 0, &target, out);
        sink += out[0];
    }
    double t3 = now_ns();
    printf("fk_com_ns %.1f\n", (t1 - t0) / (double)iters);
    printf("leg_ik_ns %.1f\n", (t3 - t2) / (double)ik_iters);
    (void)sink;
    return 0;
}
