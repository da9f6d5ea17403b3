/* stride_math: small float32 vector, rotation and pose algebra used by every core module.
 * Row-major 3x3 matrices; poses are (R, p) with x_parent = R * x_child + p. */
#ifndef STRIDE_MATH_H
#define STRIDE_MATH_H

#include <math.h>

typedef struct { float x, y, z; } stride_vec3;
typedef struct { float m[9]; } stride_mat3; /* row-major: m[3*r + c] */
typedef struct { stride_mat3 R; stride_vec3 p; } stride_pose;

/* Rotation of angle about a unit axis (Rodrigues). */
stride_mat3 stride_m3_axis_angle(stride_vec3 axis, float angle);
stride_mat3 stride_m3_rpy(float roll, float pitch, float yaw);         /* Rz(yaw) Ry(pitch) Rx(roll) */
void stride_m3_to_rpy(const stride_mat3 *R, float *roll, float *pitch, float *yaw);
/* Rotation vector (axis * angle) of R, the log map; used for orientation errors. */
stride_vec3 stride_m3_log(const stride_mat3 *R);
stride_pose stride_pose_inv(const stride_pose *a);

/* The small ones are inline (C11 inline functions, external definitions in stride_math.c):
 * the kinematics, dynamics and gait call them tens of times a tick, and out of line each
 * call also passed its matrices through memory. m3_apply is a * v, m3_apply_t a^T * v. */
/* fmaxf / fminf with their NaN rule (the other argument wins), inline: the Cortex-M4 has no
 * float min/max instruction, so the libm ones are calls, a few dozen a tick. */
inline float stride_maxf(float a, float b) { return (a > b || b != b) ? a : b; }
inline float stride_minf(float a, float b) { return (a < b || b != b) ? a : b; }
/* sin and cos of x at once, inline: the core takes a hundred a tick (every joint pose of the
 * kinematics and the leg chains, the gait's curves), and newlib's sinf and cosf are calls of
 * some fifty instructions each on the Cortex-M4. Reduction by pi/2 in three parts (Cody and
 * Waite) and the minimax polynomials of Cephes on [-pi/4, pi/4]: within 2 ulp of the true
 * values for |x| <= pi and 1.5e-7 of them up to |x| = 1e4 (test_kinematics); beyond, and
 * for NaN or infinity, libm's. */
inline void stride_sincosf(float x, float *s, float *c)
{
    if (!(x >= -1e4f && x <= 1e4f)) {
        *s = sinf(x);
        *c = cosf(x);
        return;
    }
    const float fj = x * 0.636619772f;
    const int j = (int)(fj + (fj >= 0.0f ? 0.5f : -0.5f));
    const float fq = (float)j;
    const float r = ((x - fq * 1.5703125f) - fq * 4.837512969970703125e-4f) - fq * 7.54978995489188216e-8f;
    const float z = r * r;
    const float sr = ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f) * z * r + r;
    const float cr = ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z + 4.166664568298827e-2f) * z * z -
                     0.5f * z + 1.0f;
    switch (j & 3) {
    case 0: *s = sr; *c = cr; break;
    case 1: *s = cr; *c = -sr; break;
    case 2: *s = -sr; *c = -cr; break;
    default: *s = -cr; *c = sr; break;
    }
}
inline float stride_sinf(float x)
{
    float s, c;
    stride_sincosf(x, &s, &c);
    return s;
}
inline float stride_cosf(float x)
{
    float s, c;
    stride_sincosf(x, &s, &c);
    return c;
}
/* atan2 inline, for the same reason (newlib's atan2f is over a hundred instructions): the
 * octant folded onto [0, 1], above tan(pi/8) shifted by pi/4, and Cephes' atanf
 * polynomial; within 4 ulp and 3e-7 of the true value (test_kinematics). Both zero, NaN or
 * infinite arguments: libm's. */
inline float stride_atan2f(float y, float x)
{
    const float ax = fabsf(x), ay = fabsf(y);
    if (!(ax <= 3.4e38f && ay <= 3.4e38f) || (ax == 0.0f && ay == 0.0f)) return atan2f(y, x);
    const int swap = ay > ax;
    float t = swap ? ax / ay : ay / ax, base = 0.0f;
    if (t > 0.414213562f) {
        base = 0.785398163f;
        t = (t - 1.0f) / (t + 1.0f);
    }
    const float z = t * t;
    float a = ((((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z - 3.33329491539e-1f) * z * t +
               t) + base;
    if (swap) a = 1.57079633f - a;
    if (x < 0.0f) a = 3.14159265f - a;
    return signbit(y) ? -a : a;
}
/* 1 when all n values are finite: x * 0 is 0 for a finite x and NaN for NaN or an
 * infinity, so the sum is finite only when every one is (a multiply-add each and one test,
 * where a test each would compare and branch n times). */
inline int stride_all_finite(const float *v, int n)
{
    float s = 0.0f;
    for (int i = 0; i < n; i++) s += v[i] * 0.0f;
    return isfinite(s);
}
/* cosh inline, for the gait's sway curve (newlib's coshf is a call of some ninety
 * instructions, once or twice a tick): its Taylor series to x^14 / 14! for |x| <= 2 (the
 * rest is under 1e-9 of it), within 2 ulp of the true value (test_kinematics); libm's
 * beyond, and for NaN or infinity. */
inline float stride_coshf(float x)
{
    const float z = x * x;
    if (!(z <= 4.0f)) return coshf(x);
    return 1.0f + z * (0.5f + z * (4.16666667e-2f + z * (1.38888889e-3f + z * (2.48015873e-5f +
           z * (2.75573192e-7f + z * (2.08767570e-9f + z * 1.14707456e-11f))))));
}
inline stride_vec3 stride_v3(float x, float y, float z) { stride_vec3 v = {x, y, z}; return v; }
inline stride_vec3 stride_v3_add(stride_vec3 a, stride_vec3 b) { return stride_v3(a.x + b.x, a.y + b.y, a.z + b.z); }
inline stride_vec3 stride_v3_sub(stride_vec3 a, stride_vec3 b) { return stride_v3(a.x - b.x, a.y - b.y, a.z - b.z); }
inline stride_vec3 stride_v3_scale(stride_vec3 a, float s) { return stride_v3(a.x * s, a.y * s, a.z * s); }
inline float stride_v3_dot(stride_vec3 a, stride_vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline stride_vec3 stride_v3_cross(stride_vec3 a, stride_vec3 b)
{
    return stride_v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
inline float stride_v3_norm(stride_vec3 a) { return sqrtf(stride_v3_dot(a, a)); }
inline stride_mat3 stride_m3_identity(void)
{
    stride_mat3 r = {{1, 0, 0, 0, 1, 0, 0, 0, 1}};
    return r;
}
inline stride_mat3 stride_m3_mul(const stride_mat3 *a, const stride_mat3 *b)
{
    stride_mat3 r;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r.m[3 * i + j] = a->m[3 * i] * b->m[j] + a->m[3 * i + 1] * b->m[3 + j] + a->m[3 * i + 2] * b->m[6 + j];
    return r;
}
inline stride_mat3 stride_m3_transpose(const stride_mat3 *a)
{
    stride_mat3 r = {{a->m[0], a->m[3], a->m[6], a->m[1], a->m[4], a->m[7], a->m[2], a->m[5], a->m[8]}};
    return r;
}
inline stride_vec3 stride_m3_apply(const stride_mat3 *a, stride_vec3 v)
{
    return stride_v3(a->m[0] * v.x + a->m[1] * v.y + a->m[2] * v.z,
                     a->m[3] * v.x + a->m[4] * v.y + a->m[5] * v.z,
                     a->m[6] * v.x + a->m[7] * v.y + a->m[8] * v.z);
}
inline stride_vec3 stride_m3_apply_t(const stride_mat3 *a, stride_vec3 v)
{
    return stride_v3(a->m[0] * v.x + a->m[3] * v.y + a->m[6] * v.z,
                     a->m[1] * v.x + a->m[4] * v.y + a->m[7] * v.z,
                     a->m[2] * v.x + a->m[5] * v.y + a->m[8] * v.z);
}
inline stride_pose stride_pose_identity(void)
{
    stride_pose p = {stride_m3_identity(), {0, 0, 0}};
    return p;
}
inline stride_pose stride_pose_mul(const stride_pose *a, const stride_pose *b)
{
    stride_pose r;
    r.R = stride_m3_mul(&a->R, &b->R);
    r.p = stride_v3_add(stride_m3_apply(&a->R, b->p), a->p);
    return r;
}
inline stride_vec3 stride_pose_apply(const stride_pose *a, stride_vec3 v)
{
    return stride_v3_add(stride_m3_apply(&a->R, v), a->p);
}

#endif
