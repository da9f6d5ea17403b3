/* stride_deriv: backward-stencil and encoder-fit derivative estimators (see stride_deriv.h). */
#include "stride_deriv.h"
#include <string.h>

void stride_deriv_weights3(float h1, float h2, int at, float w1[3], float w2[3])
{
    /* Lagrange quadratic through (0, f0), (h1, f1), (h1 + h2, f2). */
    const float H = h1 + h2;
    w2[0] = 2.0f / (h1 * H);
    w2[1] = -2.0f / (h1 * h2);
    w2[2] = 2.0f / (h2 * H);
    if (at <= 0) {
        w1[0] = -(2.0f * h1 + h2) / (h1 * H);
        w1[1] = H / (h1 * h2);
        w1[2] = -h1 / (h2 * H);
    } else if (at == 1) {
        w1[0] = -h2 / (h1 * H);
        w1[1] = (h2 - h1) / (h1 * h2);
        w1[2] = h1 / (h2 * H);
    } else {
        w1[0] = h2 / (h1 * H);
        w1[1] = -H / (h1 * h2);
        w1[2] = (h1 + 2.0f * h2) / (h2 * H);
    }
}

/* The root motion at sample p[at] of three in time order, from the weights w1, w2: each other
 * sample's rotation vector and displacement from it (the sample itself adds none: no rotation
 * and no displacement from itself, so it is left out rather than summed as rounding noise). */
static void pose3_w(const stride_pose *const p[3], int at, const float w1[3], const float w2[3],
                    stride_base_motion *bm)
{
    const stride_pose *c = p[at];
    const stride_mat3 Rt = stride_m3_transpose(&c->R);
    stride_vec3 om = {0, 0, 0}, al = {0, 0, 0}, v = {0, 0, 0}, a = {0, 0, 0};
    for (int k = 0; k < 3; k++) {
        if (k == at) continue;
        /* world-frame rotation vector taking the evaluated orientation to sample k */
        stride_mat3 dR = stride_m3_mul(&p[k]->R, &Rt);
        stride_vec3 phi = stride_m3_log(&dR);
        stride_vec3 dp = stride_v3_sub(p[k]->p, c->p); /* difference first: keeps float precision */
        om = stride_v3_add(om, stride_v3_scale(phi, w1[k]));
        al = stride_v3_add(al, stride_v3_scale(phi, w2[k]));
        v = stride_v3_add(v, stride_v3_scale(dp, w1[k]));
        a = stride_v3_add(a, stride_v3_scale(dp, w2[k]));
    }
    bm->omega = om;
    bm->alpha = al;
    bm->v = v;
    bm->a = a;
}

void stride_deriv_pose3(const stride_pose p[3], float h1, float h2, int at, stride_base_motion *bm)
{
    float w1[3], w2[3];
    stride_deriv_weights3(h1, h2, at, w1, w2);
    const stride_pose *const pp[3] = {&p[0], &p[1], &p[2]};
    pose3_w(pp, at < 0 ? 0 : (at > 2 ? 2 : at), w1, w2, bm);
}

void stride_deriv_gen_init(stride_deriv_gen *d, int n_joints, float dt)
{
    memset(d, 0, sizeof *d);
    d->n = n_joints < 0 ? 0 : (n_joints > STRIDE_MAX_JOINTS ? STRIDE_MAX_JOINTS : n_joints);
    d->dt = dt;
    for (int k = 0; k < 3; k++) d->base[k] = stride_pose_identity();
    stride_deriv_weights3(dt, dt, 2, d->w1, d->w2); /* the backward stencil, once */
}

void stride_deriv_gen_push(stride_deriv_gen *d, const stride_pose *base, const float *q, float *qd, float *qdd,
                           stride_base_motion *bm)
{
    /* the history is a ring (the oldest row takes this tick's angles and root pose): nothing
     * is moved each tick */
    const int i2 = d->newest == 2 ? 0 : d->newest + 1, i1 = d->newest, i0 = i2 == 2 ? 0 : i2 + 1;
    d->newest = i2;
    const float *q2 = d->q[i2], *q1 = d->q[i1], *q0 = d->q[i0];
    memcpy(d->q[i2], q, (size_t)d->n * sizeof(float));
    d->base[i2] = base ? *base : d->base[i1]; /* without one, the last pose stands */
    const stride_pose *const b[3] = {&d->base[i0], &d->base[i1], &d->base[i2]};
    if (d->count < 3) d->count++;
    const float dt = d->dt;
    if (d->count == 1) {
        memset(qd, 0, (size_t)d->n * sizeof(float));
        memset(qdd, 0, (size_t)d->n * sizeof(float));
        if (base && bm) memset(bm, 0, sizeof *bm);
        return;
    }
    if (d->count == 2) {
        for (int j = 0; j < d->n; j++) {
            qd[j] = (q2[j] - q1[j]) / dt;
            qdd[j] = 0.0f;
        }
        if (base && bm) {
            stride_mat3 Rt = stride_m3_transpose(&b[2]->R);
            stride_mat3 dR = stride_m3_mul(&b[1]->R, &Rt);
            bm->omega = stride_v3_scale(stride_m3_log(&dR), -1.0f / dt);
            bm->v = stride_v3_scale(stride_v3_sub(b[2]->p, b[1]->p), 1.0f / dt);
            bm->alpha = stride_v3(0, 0, 0);
            bm->a = stride_v3(0, 0, 0);
        }
        return;
    }
    /* (3 q_t - 4 q_{t-1} + q_{t-2}) / 2dt and (q_t - 2 q_{t-1} + q_{t-2}) / dt^2 */
    const float k1 = 0.5f / dt, k2 = 1.0f / (dt * dt);
    for (int j = 0; j < d->n; j++) {
        const float a1 = q1[j] - q2[j], a0 = q0[j] - q2[j];
        qd[j] = (-4.0f * a1 + a0) * k1;
        qdd[j] = (-2.0f * a1 + a0) * k2;
    }
    if (base && bm) pose3_w(b, 2, d->w1, d->w2, bm);
}

/* Least-squares weights of b and 2c for x(s) = a + b s + c s^2 over s = -k (k = 0..N-1,
 * in ticks): rows of (A^T A)^-1 A^T, with the 3x3 normal matrix inverted by cofactors. */
static void fit_weights(int N, float w1[], float w2[])
{
    float S[5] = {0, 0, 0, 0, 0};
    for (int k = 0; k < N; k++) {
        float s = -(float)k, p = 1.0f;
        for (int e = 0; e < 5; e++) {
            S[e] += p;
            p *= s;
        }
    }
    /* normal matrix M = [[S0 S1 S2] [S1 S2 S3] [S2 S3 S4]], symmetric */
    const float a = S[0], b = S[1], c = S[2], d = S[3], e = S[4];
    const float C00 = c * e - d * d, C01 = -(b * e - c * d), C02 = b * d - c * c;
    const float C11 = a * e - c * c, C12 = -(a * d - b * c), C22 = a * c - b * b;
    const float det = a * C00 + b * C01 + c * C02;
    for (int k = 0; k < N; k++) {
        const float s = -(float)k;
        w1[k] = (C01 + C11 * s + C12 * s * s) / det;
        w2[k] = 2.0f * (C02 + C12 * s + C22 * s * s) / det;
    }
}

int stride_deriv_meas_init(stride_deriv_meas *d, int n_joints, float dt, int window, const float *rad_per_tick)
{
    if (window < 3 || window > STRIDE_DERIV_FIT_MAX || !(dt > 0.0f) || n_joints < 0 || n_joints > STRIDE_MAX_JOINTS)
        return -1;
    memset(d, 0, sizeof *d);
    d->n = n_joints;
    d->dt = dt;
    d->window = window;
    memcpy(d->rad_per_tick, rad_per_tick, (size_t)n_joints * sizeof(float));
    fit_weights(window, d->w1, d->w2);
    return 0;
}

void stride_deriv_meas_push(stride_deriv_meas *d, const int32_t *ticks, float *qd, float *qdd)
{
    d->head = (d->head + 1) % STRIDE_DERIV_FIT_MAX;
    memcpy(d->ticks[d->head], ticks, (size_t)d->n * sizeof(int32_t));
    if (d->count < d->window) d->count++;
    const int N = d->count;
    if (N < 3) {
        memset(qd, 0, (size_t)d->n * sizeof(float));
        memset(qdd, 0, (size_t)d->n * sizeof(float));
        return;
    }
    float w1[STRIDE_DERIV_FIT_MAX], w2[STRIDE_DERIV_FIT_MAX];
    const float *u1 = d->w1, *u2 = d->w2;
    if (N < d->window) { /* still filling: weights for the samples there are */
        fit_weights(N, w1, w2);
        u1 = w1;
        u2 = w2;
    }
    const float s1 = 1.0f / d->dt, s2 = 1.0f / (d->dt * d->dt);
    for (int j = 0; j < d->n; j++) {
        const int32_t now = d->ticks[d->head][j];
        float a1 = 0.0f, a2 = 0.0f;
        for (int k = 1; k < N; k++) { /* k = 0 contributes x_0 = 0 */
            const int idx = (d->head - k + STRIDE_DERIV_FIT_MAX) % STRIDE_DERIV_FIT_MAX;
            /* integer difference, exact; modulo 2^32 so a wrapped counter still differences */
            const float x = (float)(int32_t)((uint32_t)d->ticks[idx][j] - (uint32_t)now);
            a1 += u1[k] * x;
            a2 += u2[k] * x;
        }
        qd[j] = a1 * s1 * d->rad_per_tick[j];
        qdd[j] = a2 * s2 * d->rad_per_tick[j];
    }
}
