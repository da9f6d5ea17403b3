/* stride_deriv: velocity and acceleration estimators feeding the inverse dynamics. The
 * tick cannot see t + dt, so the default is the causal backward stencil over t - 2dt,
 * t - dt, t on the generated (commanded) motion, which carries no sensor noise. A second
 * estimator takes measured servo positions as integer encoder ticks: it differences the
 * ticks as integers first (exact), then fits a causal quadratic over a short window, since a
 * raw second difference of 12-bit ticks is hopelessly noisy (about 11 rad/s^2 RMS at 100 Hz,
 * 1,100 at 1 kHz). Both produce the same outputs, so the dynamics does not care which one
 * ran: the estimator is pluggable by choosing which update function the loop calls. */
#ifndef STRIDE_DERIV_H
#define STRIDE_DERIV_H

#include <stdint.h>
#include "stride_model.h"

/* Motion of the root body: world axes, classical (not spatial) quantities. */
typedef struct {
    stride_vec3 omega;  /* angular velocity, rad/s */
    stride_vec3 v;      /* velocity of the root body's origin, m/s */
    stride_vec3 alpha;  /* angular acceleration, rad/s^2 */
    stride_vec3 a;      /* acceleration of the root body's origin, m/s^2 (gravity not included) */
} stride_base_motion;

/* Weights of the 3-point (quadratic through three samples) first and second derivative at
 * sample `at` (0, 1 or 2) of samples at times 0, h1, h1 + h2; uneven spacing allowed.
 * at = 2 is the causal backward stencil, at = 1 the central one. */
void stride_deriv_weights3(float h1, float h2, int at, float w1[3], float w2[3]);

/* Causal backward estimator on the generated motion (joint angles and root pose). */
typedef struct {
    int n;                                  /* joints */
    float dt;                               /* tick, s */
    int count;                              /* samples pushed so far (saturates at 3) */
    int newest;                             /* row of q holding t; the rows before it (mod 3) t - dt, t - 2dt */
    float q[3][STRIDE_MAX_JOINTS];          /* a ring: no history moved each tick */
    stride_pose base[3];                    /* the root's poses, the same ring */
    float w1[3], w2[3];                     /* the backward stencil's weights for dt (stride_deriv_weights3) */
} stride_deriv_gen;

void stride_deriv_gen_init(stride_deriv_gen *d, int n_joints, float dt);
/* Push this tick's pose; writes qd, qdd (n entries) and the root motion. Until three
 * samples exist the missing terms are zero (first tick) or first order (second tick).
 * base may be NULL when only joint derivatives are wanted (bm is then untouched). */
void stride_deriv_gen_push(stride_deriv_gen *d, const stride_pose *base, const float *q, float *qd, float *qdd,
                           stride_base_motion *bm);

/* Root motion from three root poses at times 0, h1, h1 + h2, evaluated at sample `at`.
 * Orientation is differenced through the log map relative to the evaluated sample, whose
 * first and second derivatives at that sample are the angular velocity and acceleration. */
void stride_deriv_pose3(const stride_pose p[3], float h1, float h2, int at, stride_base_motion *bm);

/* Measured positions: causal least-squares quadratic over the last `window` samples. */
#define STRIDE_DERIV_FIT_MAX 32
typedef struct {
    int n, window, count, head;
    float dt;
    float rad_per_tick[STRIDE_MAX_JOINTS];  /* signed: includes the servo direction */
    int32_t ticks[STRIDE_DERIV_FIT_MAX][STRIDE_MAX_JOINTS]; /* ring buffer */
    float w1[STRIDE_DERIV_FIT_MAX], w2[STRIDE_DERIV_FIT_MAX]; /* weights on x_k = ticks(t-k) - ticks(t) */
} stride_deriv_meas;

/* window: samples in the fit, 3..STRIDE_DERIV_FIT_MAX (about 40 ms of ticks is a good
 * trade of lag for noise). Returns 0, or -1 for a bad window or dt. */
int stride_deriv_meas_init(stride_deriv_meas *d, int n_joints, float dt, int window, const float *rad_per_tick);
/* Push the latest encoder ticks; writes qd and qdd (joint units, rad/s and rad/s^2). Until
 * the window fills, the fit uses the samples it has (zero below three). */
void stride_deriv_meas_push(stride_deriv_meas *d, const int32_t *ticks, float *qd, float *qdd);

#endif
