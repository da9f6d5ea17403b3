/* stride_math: float32 vector, rotation and pose algebra (see stride_math.h). */
#include "stride_math.h"
#include <math.h>

/* the external definitions of the header's inline functions (C11 6.7.4) */
extern inline float stride_maxf(float a, float b);
extern inline float stride_minf(float a, float b);
extern inline void stride_sincosf(float x, float *s, float *c);
extern inline float stride_sinf(float x);
extern inline float stride_cosf(float x);
extern inline float stride_atan2f(float y, float x);
extern inline float stride_coshf(float x);
extern inline int stride_all_finite(const float *v, int n);
extern inline stride_vec3 stride_v3(float x, float y, float z);
extern inline stride_vec3 stride_v3_add(stride_vec3 a, stride_vec3 b);
extern inline stride_vec3 stride_v3_sub(stride_vec3 a, stride_vec3 b);
extern inline stride_vec3 stride_v3_scale(stride_vec3 a, float s);
extern inline float stride_v3_dot(stride_vec3 a, stride_vec3 b);
extern inline stride_vec3 stride_v3_cross(stride_vec3 a, stride_vec3 b);
extern inline float stride_v3_norm(stride_vec3 a);
extern inline stride_mat3 stride_m3_identity(void);
extern inline stride_mat3 stride_m3_mul(const stride_mat3 *a, const stride_mat3 *b);
extern inline stride_mat3 stride_m3_transpose(const stride_mat3 *a);
extern inline stride_vec3 stride_m3_apply(const stride_mat3 *a, stride_vec3 v);
extern inline stride_vec3 stride_m3_apply_t(const stride_mat3 *a, stride_vec3 v);
extern inline stride_pose stride_pose_identity(void);
extern inline stride_pose stride_pose_mul(const stride_pose *a, const stride_pose *b);
extern inline stride_vec3 stride_pose_apply(const stride_pose *a, stride_vec3 v);

stride_mat3 stride_m3_axis_angle(stride_vec3 k, float angle)
{
    float s, c;
    stride_sincosf(angle, &s, &c);
    const float t = 1.0f - c;
    stride_mat3 r = {{t * k.x * k.x + c, t * k.x * k.y - s * k.z, t * k.x * k.z + s * k.y,
                      t * k.x * k.y + s * k.z, t * k.y * k.y + c, t * k.y * k.z - s * k.x,
                      t * k.x * k.z - s * k.y, t * k.y * k.z + s * k.x, t * k.z * k.z + c}};
    return r;
}

stride_mat3 stride_m3_rpy(float roll, float pitch, float yaw)
{
    float cr, sr, cp, sp, cy, sy;
    stride_sincosf(roll, &sr, &cr);
    stride_sincosf(pitch, &sp, &cp);
    stride_sincosf(yaw, &sy, &cy);
    stride_mat3 r = {{cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
                      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
                      -sp, cp * sr, cp * cr}};
    return r;
}

void stride_m3_to_rpy(const stride_mat3 *R, float *roll, float *pitch, float *yaw)
{
    *pitch = stride_atan2f(-R->m[6], sqrtf(R->m[7] * R->m[7] + R->m[8] * R->m[8]));
    *roll = stride_atan2f(R->m[7], R->m[8]);
    *yaw = stride_atan2f(R->m[3], R->m[0]);
}

stride_vec3 stride_m3_log(const stride_mat3 *R)
{
    float tr = R->m[0] + R->m[4] + R->m[8];
    float c = 0.5f * (tr - 1.0f);
    c = c > 1.0f ? 1.0f : (c < -1.0f ? -1.0f : c);
    float th = acosf(c);
    stride_vec3 w = stride_v3(R->m[7] - R->m[5], R->m[2] - R->m[6], R->m[3] - R->m[1]);
    if (th < 1e-3f)
        return stride_v3_scale(w, 0.5f); /* small angle: sin(th)/th ~ 1 */
    if (th > 3.14f) {
        /* near pi: axis from the diagonal, sign from the skew part */
        stride_vec3 a = stride_v3(sqrtf(stride_maxf(0.0f, (R->m[0] + 1.0f) * 0.5f)),
                                  sqrtf(stride_maxf(0.0f, (R->m[4] + 1.0f) * 0.5f)),
                                  sqrtf(stride_maxf(0.0f, (R->m[8] + 1.0f) * 0.5f)));
        if (R->m[1] + R->m[3] < 0.0f) a.y = -a.y;
        if (R->m[2] + R->m[6] < 0.0f) a.z = -a.z;
        if (stride_v3_dot(a, w) < 0.0f) a = stride_v3_scale(a, -1.0f);
        return stride_v3_scale(a, th);
    }
    return stride_v3_scale(w, th / (2.0f * stride_sinf(th)));
}

stride_pose stride_pose_inv(const stride_pose *a)
{
    stride_pose r;
    r.R = stride_m3_transpose(&a->R);
    r.p = stride_v3_scale(stride_m3_apply(&r.R, a->p), -1.0f);
    return r;
}
