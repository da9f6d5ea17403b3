/* stride_model: parses and validates the compiled model blob, derives leg geometry. */
#include "stride_model.h"
#include "stride_kinematics.h"
#include <math.h>
#include <string.h>

typedef struct {
    const uint8_t *p;
    size_t left;
    int ok;
} reader;

static const uint8_t *take(reader *r, size_t n)
{
    if (!r->ok || r->left < n) {
        r->ok = 0;
        return NULL;
    }
    const uint8_t *p = r->p;
    r->p += n;
    r->left -= n;
    return p;
}

static uint32_t rd_u32(reader *r)
{
    const uint8_t *p = take(r, 4);
    return p ? (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24) : 0u;
}
static uint16_t rd_u16(reader *r)
{
    const uint8_t *p = take(r, 2);
    return p ? (uint16_t)(p[0] | (p[1] << 8)) : 0u;
}
static int16_t rd_i16(reader *r) { return (int16_t)rd_u16(r); }
static uint8_t rd_u8(reader *r)
{
    const uint8_t *p = take(r, 1);
    return p ? p[0] : 0u;
}
static int8_t rd_i8(reader *r) { return (int8_t)rd_u8(r); }
static float rd_f32(reader *r)
{
    uint32_t u = rd_u32(r);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}
static void rd_name(reader *r, char *dst)
{
    const uint8_t *p = take(r, STRIDE_NAME_LEN);
    if (p) {
        memcpy(dst, p, STRIDE_NAME_LEN);
        dst[STRIDE_NAME_LEN - 1] = '\0';
    }
}
static stride_vec3 rd_vec(reader *r)
{
    stride_vec3 v;
    v.x = rd_f32(r);
    v.y = rd_f32(r);
    v.z = rd_f32(r);
    return v;
}
static stride_mat3 rd_mat(reader *r)
{
    stride_mat3 m;
    for (int i = 0; i < 9; i++) m.m[i] = rd_f32(r);
    return m;
}

uint32_t stride_model_crc32(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static int finite3(stride_vec3 v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

static int orthonormal(const stride_mat3 *R)
{
    stride_mat3 Rt = stride_m3_transpose(R);
    stride_mat3 I = stride_m3_mul(R, &Rt);
    for (int i = 0; i < 9; i++) {
        float want = (i % 4 == 0) ? 1.0f : 0.0f;
        if (!isfinite(I.m[i]) || fabsf(I.m[i] - want) > 1e-4f) return 0;
    }
    /* det > 0: a rotation, not a reflection */
    stride_vec3 c0 = stride_v3(R->m[0], R->m[3], R->m[6]), c1 = stride_v3(R->m[1], R->m[4], R->m[7]),
                c2 = stride_v3(R->m[2], R->m[5], R->m[8]);
    return stride_v3_dot(stride_v3_cross(c0, c1), c2) > 0.0f;
}

/* Pose of body b's frame in the root frame at q = 0 (parents precede children). */
static stride_pose zero_pose(const stride_model *m, int body)
{
    stride_pose chain[STRIDE_MAX_BODIES];
    int n = 0;
    for (int b = body; b > 0 && n < STRIDE_MAX_BODIES; b = m->joints[b - 1].parent) chain[n++] = m->joints[b - 1].origin;
    stride_pose T = stride_pose_identity();
    while (n > 0) T = stride_pose_mul(&T, &chain[--n]);
    return T;
}

/* Closest points of two lines (p + s a, q + t b); returns their distance, midpoint in *mid. */
static float line_meet(stride_vec3 p, stride_vec3 a, stride_vec3 q, stride_vec3 b, stride_vec3 *mid)
{
    stride_vec3 w = stride_v3_sub(p, q);
    float aa = stride_v3_dot(a, a), bb = stride_v3_dot(b, b), ab = stride_v3_dot(a, b);
    float aw = stride_v3_dot(a, w), bw = stride_v3_dot(b, w);
    float den = aa * bb - ab * ab;
    float s = 0.0f, t = 0.0f;
    if (den > 1e-9f) {
        s = (ab * bw - bb * aw) / den;
        t = (aa * bw - ab * aw) / den;
    }
    stride_vec3 pa = stride_v3_add(p, stride_v3_scale(a, s)), qb = stride_v3_add(q, stride_v3_scale(b, t));
    *mid = stride_v3_scale(stride_v3_add(pa, qb), 0.5f);
    return stride_v3_norm(stride_v3_sub(pa, qb));
}

static float point_line_dist(stride_vec3 x, stride_vec3 p, stride_vec3 a)
{
    stride_vec3 d = stride_v3_sub(x, p);
    return stride_v3_norm(stride_v3_sub(d, stride_v3_scale(a, stride_v3_dot(d, a))));
}

#define AXIS_TOL 1e-4f /* m: how far apart "intersecting" axes may pass */
#define AXIS_ALIGN 0.9f /* cos of the largest tilt from the nominal axis the IK seed copes with */

static stride_model_status derive_leg(stride_model *m, int side)
{
    static const stride_vec3 nominal[STRIDE_LEG_DOF] = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {1, 0, 0}};
    stride_leg_geom *g = &m->leg_geom[side];
    stride_vec3 pt[STRIDE_LEG_DOF], ax[STRIDE_LEG_DOF];
    for (int k = 0; k < STRIDE_LEG_DOF; k++) {
        int j = m->leg[side][k];
        stride_pose T = zero_pose(m, j + 1);
        pt[k] = T.p;
        ax[k] = stride_m3_apply(&T.R, m->joints[j].axis);
        float d = stride_v3_dot(ax[k], nominal[k]);
        if (fabsf(d) < AXIS_ALIGN) return STRIDE_MODEL_ERR_LEG_GEOMETRY;
        g->axis_sign[k] = d > 0.0f ? 1.0f : -1.0f;
    }
    if (line_meet(pt[1], ax[1], pt[2], ax[2], &g->hip) > AXIS_TOL) return STRIDE_MODEL_ERR_LEG_GEOMETRY;
    if (point_line_dist(g->hip, pt[0], ax[0]) > AXIS_TOL) return STRIDE_MODEL_ERR_LEG_GEOMETRY;
    if (line_meet(pt[4], ax[4], pt[5], ax[5], &g->ankle) > AXIS_TOL) return STRIDE_MODEL_ERR_LEG_GEOMETRY;
    g->knee = pt[3];
    g->thigh = stride_v3_norm(stride_v3_sub(g->knee, g->hip));
    g->shank = stride_v3_norm(stride_v3_sub(g->ankle, g->knee));
    g->length = stride_v3_norm(stride_v3_sub(g->ankle, g->hip));
    if (g->thigh < 1e-3f || g->shank < 1e-3f) return STRIDE_MODEL_ERR_LEG_GEOMETRY;
    /* interior angle at the knee when straight: pi for an in-line leg, less with knee offsets */
    float c = (g->thigh * g->thigh + g->shank * g->shank - g->length * g->length) / (2.0f * g->thigh * g->shank);
    c = c > 1.0f ? 1.0f : (c < -1.0f ? -1.0f : c);
    g->knee_bias0 = acosf(c);
    g->knee_bias_cos = c;
    g->knee_bias_sin = sqrtf(stride_maxf(0.0f, 1.0f - c * c));
    int foot = m->leg[side][STRIDE_ANKLE_ROLL] + 1;
    stride_pose F = zero_pose(m, foot);
    stride_pose Finv = stride_pose_inv(&F);
    g->ankle_in_foot = stride_pose_apply(&Finv, g->ankle);
    g->ankle_to_sole = m->sole[side].frame;
    g->sole_to_ankle = stride_pose_inv(&g->ankle_to_sole);
    g->sole0 = stride_pose_mul(&F, &m->sole[side].frame);
    return STRIDE_MODEL_OK;
}

static stride_model_result fail(stride_model *out, stride_model_status s, int element)
{
    memset(out, 0, sizeof *out);
    stride_model_result r = {s, element};
    return r;
}

static int valid_joint_index(const stride_model *m, int j) { return j >= 0 && j < m->n_joints; }

stride_model_result stride_model_load(stride_model *out, const uint8_t *blob, size_t len)
{
    memset(out, 0, sizeof *out);
    reader r = {blob, len, blob != NULL};
    if (rd_u32(&r) != STRIDE_MODEL_MAGIC) return fail(out, r.ok ? STRIDE_MODEL_ERR_MAGIC : STRIDE_MODEL_ERR_SHORT, -1);
    if (rd_u32(&r) != STRIDE_MODEL_VERSION) return fail(out, r.ok ? STRIDE_MODEL_ERR_VERSION : STRIDE_MODEL_ERR_SHORT, -1);
    uint32_t payload = rd_u32(&r), crc = rd_u32(&r);
    if (!r.ok || payload > r.left) return fail(out, STRIDE_MODEL_ERR_SHORT, -1);
    if (payload < r.left) return fail(out, STRIDE_MODEL_ERR_TRAILING, -1);
    if (stride_model_crc32(r.p, payload) != crc) return fail(out, STRIDE_MODEL_ERR_CRC, -1);

    stride_model *m = out;
    rd_name(&r, m->name);
    int n = rd_u16(&r);
    if (!r.ok) return fail(out, STRIDE_MODEL_ERR_SHORT, -1);
    if (n < 2 * STRIDE_LEG_DOF || n > STRIDE_MAX_JOINTS) return fail(out, STRIDE_MODEL_ERR_COUNT, n);
    m->n_joints = n;
    m->n_bodies = n + 1;
    for (int j = 0; j < n; j++) {
        stride_joint *jt = &m->joints[j];
        rd_name(&r, jt->name);
        jt->parent = rd_i16(&r);
        jt->origin.p = rd_vec(&r);
        jt->origin.R = rd_mat(&r);
        jt->axis = rd_vec(&r);
        jt->lower = rd_f32(&r);
        jt->upper = rd_f32(&r);
        jt->vel_limit = rd_f32(&r);
        jt->effort_limit = rd_f32(&r);
        jt->q_rest = rd_f32(&r);
        jt->servo_id = rd_u8(&r);
        jt->servo_model = rd_u16(&r);
        jt->direction = rd_i8(&r);
        jt->offset = rd_f32(&r);
        jt->stiffness = rd_f32(&r);
        jt->p_gain = rd_u16(&r);
        stride_strength *st[2] = {&jt->strength_pos, &jt->strength_neg};
        for (int k = 0; k < 2; k++) {
            for (int c = 0; c < 3; c++) st[k]->c[c] = rd_f32(&r);
            st[k]->speed0 = rd_f32(&r);
        }
        if (!r.ok) return fail(out, STRIDE_MODEL_ERR_SHORT, j);
        if (jt->parent < 0 || jt->parent > j) return fail(out, STRIDE_MODEL_ERR_PARENT, j);
        if (!finite3(jt->origin.p) || !orthonormal(&jt->origin.R)) return fail(out, STRIDE_MODEL_ERR_ROTATION, j);
        if (!finite3(jt->axis) || fabsf(stride_v3_norm(jt->axis) - 1.0f) > 1e-4f) return fail(out, STRIDE_MODEL_ERR_AXIS, j);
        jt->axis_kind = stride_axis_kind(jt->axis);
        jt->origin_plain = stride_unit_diagonal(&jt->origin.R) ? 1u : 2u;
        jt->chain_kind = stride_chain_kind_of(jt);
        if (!isfinite(jt->lower) || !isfinite(jt->upper) || !(jt->lower < jt->upper) || !isfinite(jt->q_rest) ||
            jt->q_rest < jt->lower || jt->q_rest > jt->upper || !isfinite(jt->offset) ||
            (jt->direction != 1 && jt->direction != -1) || !isfinite(jt->vel_limit) || !isfinite(jt->effort_limit) ||
            !(jt->stiffness > 0.0f) || !isfinite(jt->stiffness) || jt->p_gain < 1 || jt->p_gain > 16383)
            return fail(out, STRIDE_MODEL_ERR_LIMITS, j);
        for (int k = 0; k < 2; k++) {
            if (!(st[k]->speed0 > 0.0f) || !isfinite(st[k]->speed0)) return fail(out, STRIDE_MODEL_ERR_LIMITS, j);
            for (int c = 0; c < 3; c++)
                if (!isfinite(st[k]->c[c])) return fail(out, STRIDE_MODEL_ERR_LIMITS, j);
        }
    }
    m->total_mass = 0.0f;
    for (int b = 0; b < m->n_bodies; b++) {
        stride_body *bd = &m->bodies[b];
        rd_name(&r, bd->name);
        bd->mass = rd_f32(&r);
        bd->com = rd_vec(&r);
        for (int k = 0; k < 6; k++) bd->inertia[k] = rd_f32(&r);
        if (!r.ok) return fail(out, STRIDE_MODEL_ERR_SHORT, b);
        if (!(bd->mass > 0.0f) || !isfinite(bd->mass) || !finite3(bd->com)) return fail(out, STRIDE_MODEL_ERR_MASS, b);
        for (int k = 0; k < 6; k++)
            if (!isfinite(bd->inertia[k]) || (k < 3 && bd->inertia[k] < 0.0f)) return fail(out, STRIDE_MODEL_ERR_MASS, b);
        m->total_mass += bd->mass;
    }
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < STRIDE_LEG_DOF; k++) m->leg[s][k] = rd_i8(&r);
    for (int k = 0; k < STRIDE_WAIST_DOF; k++) m->waist[k] = rd_i8(&r);
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < STRIDE_MAX_ARM_JOINTS; k++) m->arm[s][k] = rd_i8(&r);
    m->torso_body = rd_i8(&r);
    for (int s = 0; s < 2; s++) {
        m->sole[s].frame.p = rd_vec(&r);
        m->sole[s].frame.R = rd_mat(&r);
        m->sole[s].length = rd_f32(&r);
        m->sole[s].width = rd_f32(&r);
    }
    stride_gait_defaults *gd = &m->gait;
    gd->control_rate_hz = rd_f32(&r);
    gd->step_length = rd_f32(&r);
    gd->step_width = rd_f32(&r);
    gd->step_duration = rd_f32(&r);
    gd->double_support = rd_f32(&r);
    gd->foot_clearance = rd_f32(&r);
    gd->pelvis_height = rd_f32(&r);
    gd->max_step_length = rd_f32(&r);
    gd->max_step_turn = rd_f32(&r);
    if (!r.ok) return fail(out, STRIDE_MODEL_ERR_SHORT, -1);
    if (r.left != 0) return fail(out, STRIDE_MODEL_ERR_TRAILING, -1);

    /* cross-references */
    int used[STRIDE_MAX_JOINTS] = {0};
    for (int s = 0; s < 2; s++) {
        int parent_body = 0;
        for (int k = 0; k < STRIDE_LEG_DOF; k++) {
            int j = m->leg[s][k];
            if (!valid_joint_index(m, j) || used[j]) return fail(out, STRIDE_MODEL_ERR_LEG, j);
            used[j] = 1;
            if (m->joints[j].parent != parent_body) return fail(out, STRIDE_MODEL_ERR_LEG, j);
            parent_body = j + 1;
        }
    }
    for (int k = 0; k < STRIDE_WAIST_DOF; k++)
        if (m->waist[k] != -1 && !valid_joint_index(m, m->waist[k])) return fail(out, STRIDE_MODEL_ERR_INDEX, m->waist[k]);
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < STRIDE_MAX_ARM_JOINTS; k++)
            if (m->arm[s][k] != -1 && !valid_joint_index(m, m->arm[s][k])) return fail(out, STRIDE_MODEL_ERR_INDEX, m->arm[s][k]);
    if (m->torso_body < 0 || m->torso_body >= m->n_bodies) return fail(out, STRIDE_MODEL_ERR_INDEX, m->torso_body);
    for (int s = 0; s < 2; s++)
        if (!finite3(m->sole[s].frame.p) || !orthonormal(&m->sole[s].frame.R) || !(m->sole[s].length > 0.0f) ||
            !(m->sole[s].width > 0.0f))
            return fail(out, STRIDE_MODEL_ERR_LEG, -1);
    if (!(gd->control_rate_hz >= 10.0f && gd->control_rate_hz <= 2000.0f) || !(gd->step_duration > 0.05f) ||
        !(gd->double_support >= 0.0f && gd->double_support < 1.0f) || !(gd->pelvis_height > 0.0f) ||
        !(gd->step_width >= 0.0f) || !(gd->foot_clearance > 0.0f) || !(gd->step_length >= 0.0f) ||
        !(gd->max_step_length > 0.0f) || !(gd->max_step_turn > 0.0f))
        return fail(out, STRIDE_MODEL_ERR_GAIT, -1);
    for (int s = 0; s < 2; s++) {
        stride_model_status st = derive_leg(m, s);
        if (st != STRIDE_MODEL_OK) return fail(out, st, m->leg[s][0]);
        m->leg_geom[s].seed_exact = (uint8_t)stride_leg_seed_exact(m, s);
        int in_pi = 1;
        for (int k = 0; k < STRIDE_LEG_DOF; k++) {
            const stride_joint *jt = &m->joints[m->leg[s][k]];
            in_pi &= jt->lower >= -3.14159265f && jt->upper <= 3.14159265f;
        }
        m->leg_geom[s].limits_in_pi = (uint8_t)in_pi;
    }
    for (int j = 0; j < m->n_joints; j++) m->rest_q[j] = m->joints[j].q_rest;
    stride_model_result ok = {STRIDE_MODEL_OK, -1};
    return ok;
}

const char *stride_model_status_str(stride_model_status s)
{
    switch (s) {
    case STRIDE_MODEL_OK: return "ok";
    case STRIDE_MODEL_ERR_SHORT: return "model data truncated";
    case STRIDE_MODEL_ERR_MAGIC: return "not a compiled stride model (bad magic)";
    case STRIDE_MODEL_ERR_VERSION: return "model format version not supported";
    case STRIDE_MODEL_ERR_COUNT: return "joint count out of range";
    case STRIDE_MODEL_ERR_PARENT: return "joint parent is not an earlier body";
    case STRIDE_MODEL_ERR_AXIS: return "joint axis is not a unit vector";
    case STRIDE_MODEL_ERR_ROTATION: return "joint origin is not a finite rotation and position";
    case STRIDE_MODEL_ERR_LIMITS: return "joint limits, rest pose, servo or strength data invalid";
    case STRIDE_MODEL_ERR_MASS: return "body mass or inertia invalid";
    case STRIDE_MODEL_ERR_LEG: return "leg is not a 6-joint chain from the root, or sole invalid";
    case STRIDE_MODEL_ERR_LEG_GEOMETRY: return "leg geometry unsupported (hip or ankle axes do not intersect, or axes not yaw-roll-pitch / pitch / pitch-roll)";
    case STRIDE_MODEL_ERR_INDEX: return "waist, arm or torso index invalid";
    case STRIDE_MODEL_ERR_GAIT: return "gait default out of range";
    case STRIDE_MODEL_ERR_TRAILING: return "extra bytes after the model";
    case STRIDE_MODEL_ERR_CRC: return "model checksum mismatch";
    }
    return "unknown model error";
}

int stride_model_joint_index(const stride_model *m, const char *name)
{
    for (int j = 0; j < m->n_joints; j++)
        if (strncmp(m->joints[j].name, name, STRIDE_NAME_LEN) == 0) return j;
    return -1;
}
