/* stride_math: small float32 vector, rotation and pose algebra used by every core module.
 * Row-major 3x3 matrices; poses are (R, p) with x_parent = R * x_child + p. */
#ifndef STRIDE_MATH_H
#define STRIDE_MATH_H

typedef struct { float x, y, z; } stride_vec3;
typedef struct { float m[9]; } stride_mat3; /* row-major: m[3*r + c] */
typedef struct { stride_mat3 R; stride_vec3 p; } stride_pose;

stride_vec3 stride_v3(float x, float y, float z);
stride_vec3 stride_v3_add(stride_vec3 a, stride_vec3 b);
stride_vec3 stride_v3_sub(stride_vec3 a, stride_vec3 b);
stride_vec3 stride_v3_scale(stride_vec3 a, float s);
float stride_v3_dot(stride_vec3 a, stride_vec3 b);
stride_vec3 stride_v3_cross(stride_vec3 a, stride_vec3 b);
float stride_v3_norm(stride_vec3 a);

stride_mat3 stride_m3_identity(void);
stride_mat3 stride_m3_mul(const stride_mat3 *a, const stride_mat3 *b);
stride_mat3 stride_m3_transpose(const stride_mat3 *a);
stride_vec3 stride_m3_apply(const stride_mat3 *a, stride_vec3 v);      /* a * v */
stride_vec3 stride_m3_apply_t(const stride_mat3 *a, stride_vec3 v);    /* a^T * v */
/* Rotation of angle about a unit axis (Rodrigues). */
stride_mat3 stride_m3_axis_angle(stride_vec3 axis, float angle);
stride_mat3 stride_m3_rpy(float roll, float pitch, float yaw);         /* Rz(yaw) Ry(pitch) Rx(roll) */
void stride_m3_to_rpy(const stride_mat3 *R, float *roll, float *pitch, float *yaw);
/* Rotation vector (axis * angle) of R, the log map; used for orientation errors. */
stride_vec3 stride_m3_log(const stride_mat3 *R);

stride_pose stride_pose_identity(void);
stride_pose stride_pose_mul(const stride_pose *a, const stride_pose *b);
stride_pose stride_pose_inv(const stride_pose *a);
stride_vec3 stride_pose_apply(const stride_pose *a, stride_vec3 v);

#endif
