/* stride_kinematics: FK, centre of mass, sole poses and leg IK (see stride_kinematics.h). */
#include "stride_kinematics.h"
#include <math.h>
#include <string.h>

#define IK_ITERS 12
#define IK_TOL_P 1e-6f
#define IK_TOL_R 1e-6f
#define LIMIT_EPS 1e-5f

static const float STRIDE_PI = 3.14159265358979f;
_Static_assert(STRIDE_MAX_JOINTS <= 32, "stride_kin.qcs_kept holds a bit a joint");

/* R = A * Rot(coordinate axis kk, q) with c = cos q, s = sin q: column kk stays, columns
 * k0 and k1 (k1 = k0 rotated by +q) mix. Inlined with constant columns, so each axis gets
 * straight-line code (no index arithmetic: it runs for every joint of every chain). */
static inline __attribute__((always_inline)) void rotate_cols(float *R, const float *A, float c, float s, int k0,
                                                              int k1)
{
    const int kk = 3 - k0 - k1;
    for (int r = 0; r < 3; r++) {
        const float a0 = A[3 * r + k0], a1 = A[3 * r + k1], ak = A[3 * r + kk];
        R[3 * r + kk] = ak;
        R[3 * r + k0] = c * a0 + s * a1;
        R[3 * r + k1] = c * a1 - s * a0;
    }
}

/* Rotation of a joint about an axis off the coordinate axes: R = A Rot(axis, q). */
static __attribute__((noinline)) void rotate_other(float *R, const float *A, stride_vec3 ax, float q)
{
    const stride_mat3 Am = {{A[0], A[1], A[2], A[3], A[4], A[5], A[6], A[7], A[8]}};
    const stride_mat3 rot = stride_m3_axis_angle(ax, q);
    const stride_mat3 out = stride_m3_mul(&Am, &rot);
    memcpy(R, out.m, sizeof out.m);
}

/* B from the parent's rotation pr (and origin P->p), and A: pr itself for an origin without
 * rotation, else pr times the origin's rotation. general = 0 (a constant where inlined):
 * kind is a coordinate axis, and no call is left in the usual joint's code. */
static inline __attribute__((always_inline)) void child_pose_from(const float *pr, const float *A,
                                                                  const stride_pose *P, const stride_joint *j,
                                                                  float q, int kind, stride_pose *restrict B,
                                                                  int general, float *cs)
{
    const float ox = j->origin.p.x, oy = j->origin.p.y, oz = j->origin.p.z;
    B->p.x = pr[0] * ox + pr[1] * oy + pr[2] * oz + P->p.x;
    B->p.y = pr[3] * ox + pr[4] * oy + pr[5] * oz + P->p.y;
    B->p.z = pr[6] * ox + pr[7] * oy + pr[8] * oz + P->p.z;
    float s, c;
    stride_sincosf(q, &s, &c);
    if (cs) {
        cs[0] = c;
        cs[1] = s;
    }
    float *R = B->R.m;
    switch (kind) {
    case STRIDE_AXIS_X: rotate_cols(R, A, c, s, 1, 2); break;
    case STRIDE_AXIS_Y: rotate_cols(R, A, c, s, 2, 0); break;
    default: /* Z, or (general only) an axis off the coordinate axes */
        if (general && kind != STRIDE_AXIS_Z)
            rotate_other(R, A, j->axis, q);
        else
            rotate_cols(R, A, c, s, 0, 1);
    }
}

/* A joint whose origin is rotated (A = pr times that rotation) or whose axis is off the
 * coordinate axes: out of line, rare. */
static __attribute__((noinline)) void child_pose_general(const stride_pose *P, const stride_joint *j, float q,
                                                         stride_pose *B, int plain, int kind, float *cs)
{
    const float *pr = P->R.m, *o = j->origin.R.m;
    float Ab[9];
    const float *A = pr;
    if (!plain) {
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                Ab[3 * r + c] = pr[3 * r] * o[c] + pr[3 * r + 1] * o[3 + c] + pr[3 * r + 2] * o[6 + c];
        A = Ab;
    }
    child_pose_from(pr, A, P, j, q, kind, B, 1, cs);
}

/* World pose of a joint's child: parent * origin * Rot(axis, q). It runs for every joint
 * every tick (the dynamics' cost is dominated by it and the passes), so the usual cases get
 * their short forms: an origin without rotation skips one product, and a coordinate axis
 * turns the last product into a rotation of two columns (which case a joint is, the model
 * loader has noted: stride_joint.chain_kind, origin_plain, axis_kind). Inlined where the
 * chains are walked; a rotated origin and an axis off the coordinate axes go out of line, so
 * the usual joint carries none of their temporaries. */
static inline __attribute__((always_inline)) void child_pose(const stride_pose *restrict P,
                                                             const stride_joint *restrict j, float q,
                                                             stride_pose *restrict B, float *cs)
{
    const int kind = stride_chain_kind(j); /* the loader's: one test for the usual joint */
    if (kind == STRIDE_AXIS_OTHER) {
        child_pose_general(P, j, q, B, stride_joint_origin_plain(j), stride_joint_axis_kind(j), cs);
        return;
    }
    /* the parent's rotation read once, into registers: B is another pose */
    const float *pm = P->R.m;
    const float pr[9] = {pm[0], pm[1], pm[2], pm[3], pm[4], pm[5], pm[6], pm[7], pm[8]};
    child_pose_from(pr, pr, P, j, q, kind, B, 0, cs);
}

/* need NULL (a constant where inlined): every body */
static inline __attribute__((always_inline)) void forward(const stride_model *m, stride_kin *kin,
                                                          const uint8_t *need)
{
    kin->body[0] = kin->base;
    /* each joint's cos and sin kept: the dynamics' plane rotations are the same ones */
    for (int j = 0; j < m->n_joints; j++) {
        const float q = kin->q[j];
        if (!need || need[j + 1]) {
            child_pose(&kin->body[m->joints[j].parent], &m->joints[j], q, &kin->body[j + 1], kin->qcs[j]);
            kin->qcs_at[j] = q;
        } else if (!((kin->qcs_kept >> j) & 1u) || kin->qcs_at[j] != q) {
            /* unposed (the arms, say, which mostly hold still): cos and sin only when it moved */
            stride_sincosf(q, &kin->qcs[j][1], &kin->qcs[j][0]); /* as child_pose does */
            kin->qcs_at[j] = q;
            kin->qcs_kept |= 1u << j;
        }
    }
    for (int s = 0; s < 2; s++) kin->sole[s] = stride_kin_sole(m, kin, s);
}

void stride_kin_forward(const stride_model *m, stride_kin *kin) { forward(m, kin, NULL); }

void stride_kin_forward_some(const stride_model *m, stride_kin *kin, const uint8_t *need) { forward(m, kin, need); }

float stride_kin_com_of(const stride_model *m, const stride_kin *kin, const float *mass, const stride_vec3 *com,
                        stride_vec3 *out)
{
    stride_vec3 acc = {0, 0, 0};
    float total = 0.0f;
    for (int b = 0; b < m->n_bodies; b++) {
        const float mb = mass ? mass[b] : m->bodies[b].mass;
        stride_vec3 c = stride_pose_apply(&kin->body[b], com ? com[b] : m->bodies[b].com);
        acc = stride_v3_add(acc, stride_v3_scale(c, mb));
        total += mb;
    }
    *out = stride_v3_scale(acc, 1.0f / total);
    return total;
}

void stride_kin_com(const stride_model *m, stride_kin *kin)
{
    kin->mass = stride_kin_com_of(m, kin, NULL, NULL, &kin->com);
}

stride_pose stride_kin_sole(const stride_model *m, const stride_kin *kin, int side)
{
    const stride_pose *F = &kin->body[m->leg[side][STRIDE_ANKLE_ROLL] + 1], *S = &m->sole[side].frame;
    if (!stride_unit_diagonal(&S->R)) return stride_pose_mul(F, S);
    /* the usual sole, not rotated in its foot: the same product without the 3x3 one */
    stride_pose out;
    out.R = F->R;
    out.p = stride_v3_add(stride_m3_apply(&F->R, S->p), F->p);
    return out;
}

/* Sole pose and, when wanted, each joint's axis and position (pelvis frame). */
static stride_pose leg_chain(const stride_model *m, int side, const float q[STRIDE_LEG_DOF],
                             stride_vec3 axis[STRIDE_LEG_DOF], stride_vec3 pos[STRIDE_LEG_DOF])
{
    /* the same product as the FK's, joint by joint (child_pose's short forms: the IK's
     * Newton iterations run this chain several times a leg a tick). The joint's rotation
     * leaves its own axis and point where they are, so both are read after it. */
    stride_pose T = stride_pose_identity(), B;
    for (int k = 0; k < STRIDE_LEG_DOF; k++) {
        const stride_joint *j = &m->joints[m->leg[side][k]];
        child_pose(&T, j, q[k], &B, NULL);
        T = B;
        if (axis) {
            axis[k] = stride_m3_apply(&T.R, j->axis);
            pos[k] = T.p;
        }
    }
    return stride_pose_mul(&T, &m->sole[side].frame);
}

stride_pose stride_leg_fk(const stride_model *m, int side, const float q[STRIDE_LEG_DOF])
{
    return leg_chain(m, side, q, NULL, NULL);
}

static float wrap(float a)
{
    while (a > STRIDE_PI) a -= 2.0f * STRIDE_PI;
    while (a < -STRIDE_PI) a += 2.0f * STRIDE_PI;
    return a;
}

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* Closed-form seeds for an idealised leg (axes exactly z,x,y,y,y,x through the hip and ankle
 * points, thigh and shank lengths as measured); Newton polishing removes the difference.
 * The closed form has two ankle branches (roll or roll + pi) and two hip Euler branches;
 * `branch` (0..3) picks one, 0 being the usual one. Returns 0 when out of the leg's reach. */
#define IK_BRANCHES 4
#define REACH_TOL 1e-5f
static int ik_seed(const stride_model *m, int side, const stride_pose *sole, int branch, float q[STRIDE_LEG_DOF],
                   int *clean)
{
    const stride_leg_geom *g = &m->leg_geom[side];
    stride_pose foot = stride_pose_mul(sole, &g->sole_to_ankle);         /* foot body in pelvis */
    stride_vec3 ankle = stride_pose_apply(&foot, g->ankle_in_foot);
    /* hip relative to the ankle, in foot axes */
    stride_vec3 r = stride_m3_apply_t(&foot.R, stride_v3_sub(g->hip, ankle));
    float C = stride_v3_norm(r);
    float A = g->thigh, B = g->shank;
    if (C > A + B + REACH_TOL || C < fabsf(A - B) - REACH_TOL || C < 1e-6f) return 0;
    /* the angles come from acos / asin / atan2 of the geometry; the rotations composed from
     * them use the cosines and sines those same ratios give, without calling sin and cos */
    const float ck_raw = (A * A + B * B - C * C) / (2.0f * A * B);
    float ck = clampf(ck_raw, -1.0f, 1.0f);
    float si = sqrtf(stride_maxf(0.0f, 1.0f - ck * ck));              /* sin(interior) = sin(pi - interior) */
    float interior = stride_atan2f(si, ck);                           /* acos(ck), si >= 0 */
    float knee = g->knee_bias0 - interior;                 /* 0 when straight, > 0 bent */
    float kc = g->knee_bias_cos * ck + g->knee_bias_sin * si, ks = g->knee_bias_sin * ck - g->knee_bias_cos * si;
    float b = (r.z >= 0.0f ? 1.0f : -1.0f) * ((branch & 1) ? -1.0f : 1.0f);
    float ryz = sqrtf(r.y * r.y + r.z * r.z);
    float ankle_roll = stride_atan2f(b * r.y, b * r.z);
    float rc = ryz > 1e-9f ? b * r.z / ryz : 1.0f, rs = ryz > 1e-9f ? b * r.y / ryz : 0.0f;
    const float sa_raw = A * si / C;
    float sa = clampf(sa_raw, -1.0f, 1.0f);
    /* nothing clamped or degenerate: the closed form is the exact answer for an ideal leg */
    *clean = ck == ck_raw && sa == sa_raw && ryz > 1e-9f;
    /* ankle_pitch = -(atan2(r.x, b ryz) + asin(sa)), up to 2 pi: one atan2 of its cosine
     * and sine, which the hip needs anyway */
    float ca = sqrtf(stride_maxf(0.0f, 1.0f - sa * sa));     /* of asin(sa), ca >= 0 */
    float bc = b * ryz / C, bs = r.x / C;                     /* of atan2(r.x, b ryz): |r| = C */
    float pc = bc * ca - bs * sa, ps = -(bs * ca + bc * sa);  /* of ankle_pitch */
    float ankle_pitch = stride_atan2f(ps, pc);
    float tc = kc * pc - ks * ps, ts = ks * pc + kc * ps;     /* of knee + ankle_pitch */
    /* hip rotation: R_hip = R_foot * Rx(roll)^T * Ry(knee + pitch)^T = Rz(y) Rx(r) Ry(p).
     * The Euler angles read five of its entries: R's middle column is that of
     * t = R_foot Rx^T (Ry^T leaves it), and the outer two of R's bottom row mix t's outer
     * columns there; Rx^T mixes only R_foot's last two columns. Only those products are
     * formed, not the two 3x3 ones. */
    const float *F = foot.R.m;
    const float r1 = F[1] * rc - F[2] * rs, r4 = F[4] * rc - F[5] * rs, r7 = F[7] * rc - F[8] * rs;
    const float t6 = F[6], t8 = F[7] * rs + F[8] * rc;
    const float r6 = t6 * tc + t8 * ts, r8 = t8 * tc - t6 * ts;
    float hy = stride_atan2f(-r1, r4);
    /* -R1 sin(hy) + R4 cos(hy) with hy = atan2(-R1, R4) is hypot(R1, R4) */
    float hr = stride_atan2f(r7, sqrtf(r1 * r1 + r4 * r4));
    float hp = stride_atan2f(-r6, r8);
    if (branch & 2) { /* the other Euler solution of the same rotation */
        hy += STRIDE_PI;
        hr = STRIDE_PI - hr;
        hp += STRIDE_PI;
    }
    float ideal[STRIDE_LEG_DOF] = {hy, hr, hp, knee, ankle_pitch, ankle_roll};
    /* an atan2 is inside [-pi, pi] already, and so is its negative: only the knee's offset
     * angle and the other Euler solution's shifted ones need wrapping */
    for (int k = 0; k < STRIDE_LEG_DOF; k++) {
        const float a = g->axis_sign[k] * ideal[k];
        q[k] = (branch & 2) || k == STRIDE_KNEE ? wrap(a) : a;
    }
    return 1;
}

/* Solve the 6x6 system A x = b by Gaussian elimination with partial pivoting; a tiny
 * diagonal damping keeps it defined at singular configurations. */
static void solve6(float A[6][6], float b[6], float x[6])
{
    for (int i = 0; i < 6; i++) A[i][i] += 1e-7f;
    for (int c = 0; c < 6; c++) {
        int piv = c;
        for (int r = c + 1; r < 6; r++)
            if (fabsf(A[r][c]) > fabsf(A[piv][c])) piv = r;
        if (piv != c) {
            for (int k = 0; k < 6; k++) {
                float t = A[c][k]; A[c][k] = A[piv][k]; A[piv][k] = t;
            }
            float t = b[c]; b[c] = b[piv]; b[piv] = t;
        }
        float d = A[c][c];
        if (fabsf(d) < 1e-12f) d = d < 0.0f ? -1e-12f : 1e-12f;
        for (int r = c + 1; r < 6; r++) {
            float f = A[r][c] / d;
            for (int k = c; k < 6; k++) A[r][k] -= f * A[c][k];
            b[r] -= f * b[c];
        }
    }
    for (int r = 5; r >= 0; r--) {
        float s = b[r];
        for (int k = r + 1; k < 6; k++) s -= A[r][k] * x[k];
        float d = fabsf(A[r][r]) < 1e-12f ? 1e-12f : A[r][r];
        x[r] = s / d;
    }
}

/* e = (position, rotation vector) from have to want; 1 when both are within scale times
 * the tolerance. */
static int pose_error_within(const stride_pose *want, const stride_pose *have, float e[6], float scale)
{
    stride_vec3 dp = stride_v3_sub(want->p, have->p);
    stride_mat3 Ht = stride_m3_transpose(&have->R);
    stride_mat3 dR = stride_m3_mul(&want->R, &Ht);
    stride_vec3 w = stride_m3_log(&dR);
    e[0] = dp.x; e[1] = dp.y; e[2] = dp.z; e[3] = w.x; e[4] = w.y; e[5] = w.z;
    return stride_v3_norm(dp) < scale * IK_TOL_P && stride_v3_norm(w) < scale * IK_TOL_R;
}

static int pose_error(const stride_pose *want, const stride_pose *have, float e[6])
{
    return pose_error_within(want, have, e, 1.0f);
}

/* Newton iterations on the exact leg chain from seed q; 1 when the residual is in tolerance. */
static int ik_polish(const stride_model *m, int side, const stride_pose *sole, float q[STRIDE_LEG_DOF])
{
    for (int it = 0; it <= IK_ITERS; it++) {
        stride_vec3 axis[STRIDE_LEG_DOF], pos[STRIDE_LEG_DOF];
        stride_pose T = leg_chain(m, side, q, axis, pos);
        float e[6];
        if (pose_error(sole, &T, e)) return 1;
        if (it == IK_ITERS) break;
        /* geometric Jacobian of the sole frame: linear rows then angular rows */
        float J[6][6], dq[6];
        for (int k = 0; k < STRIDE_LEG_DOF; k++) {
            stride_vec3 lin = stride_v3_cross(axis[k], stride_v3_sub(T.p, pos[k]));
            J[0][k] = lin.x; J[1][k] = lin.y; J[2][k] = lin.z;
            J[3][k] = axis[k].x; J[4][k] = axis[k].y; J[5][k] = axis[k].z;
        }
        solve6(J, e, dq);
        for (int k = 0; k < STRIDE_LEG_DOF; k++) q[k] += clampf(dq[k], -0.5f, 0.5f);
    }
    return 0;
}

/* 1 when every angle (wrapped) lies inside its joint's limits; clamps rounding slack and
 * counts in *clamped the angles that moved. in_pi (a constant where inlined): the leg's
 * limits lie inside [-pi, pi], so an angle inside them is a wrapped one already. */
static inline __attribute__((always_inline)) int limits_met(const stride_model *m, int side,
                                                            float q[STRIDE_LEG_DOF], int *clamped, int in_pi)
{
    int n = 0;
    for (int k = 0; k < STRIDE_LEG_DOF; k++) {
        const stride_joint *j = &m->joints[m->leg[side][k]];
        /* the usual angle, already wrapped and inside the limits: nothing to do (what the
         * steps below would find, in two comparisons or four) */
        if (q[k] >= j->lower && q[k] <= j->upper && (in_pi || (q[k] <= STRIDE_PI && q[k] >= -STRIDE_PI))) continue;
        float a = wrap(q[k]);
        if (!isfinite(a) || a < j->lower - LIMIT_EPS || a > j->upper + LIMIT_EPS) return 0;
        float c = clampf(a, j->lower, j->upper);
        n += c != a;
        q[k] = c;
    }
    if (clamped) *clamped = n;
    return 1;
}

static int within_limits(const stride_model *m, int side, float q[STRIDE_LEG_DOF], int *clamped)
{
    return m->leg_geom[side].limits_in_pi ? limits_met(m, side, q, clamped, 1) : limits_met(m, side, q, clamped, 0);
}

stride_ik_status stride_leg_ik(const stride_model *m, int side, const stride_pose *sole, float q_out[STRIDE_LEG_DOF])
{
    if (side != STRIDE_LEFT && side != STRIDE_RIGHT) return STRIDE_IK_BAD_INPUT;
    const float p[3] = {sole->p.x, sole->p.y, sole->p.z};
    if (!stride_all_finite(sole->R.m, 9) || !stride_all_finite(p, 3)) return STRIDE_IK_BAD_INPUT;
    stride_ik_status why = STRIDE_IK_UNREACHABLE;
    const int exact_leg = m->leg_geom[side].seed_exact;
    for (int branch = 0; branch < IK_BRANCHES; branch++) {
        float q[STRIDE_LEG_DOF];
        int clean = 0;
        if (!ik_seed(m, side, sole, branch, q, &clean)) return STRIDE_IK_UNREACHABLE;
        /* on a leg the closed form is exact for, a clean seed is the answer: verifying it on
         * the chain (six joint poses and a rotation log) is the IK's largest cost, and a
         * gait tick solves two legs plus the step check's samples */
        if (!(exact_leg && clean) && !ik_polish(m, side, sole, q)) {
            if (why == STRIDE_IK_UNREACHABLE) why = STRIDE_IK_NO_CONVERGENCE;
            continue;
        }
        int clamped = 0;
        if (!within_limits(m, side, q, &clamped)) {
            why = STRIDE_IK_LIMITS;
            continue;
        }
        /* clamping by up to LIMIT_EPS must not spoil the accuracy promised (wrapping by 2 pi
         * alone does not move the pose, so nothing to check when nothing was clamped) */
        if (clamped) {
            stride_pose T = leg_chain(m, side, q, NULL, NULL);
            float e[6];
            if (!pose_error(sole, &T, e) && (!ik_polish(m, side, sole, q) || !within_limits(m, side, q, NULL)))
                continue;
        }
        memcpy(q_out, q, sizeof q);
        return STRIDE_IK_OK;
    }
    return why;
}

/* Sample poses for the certificate: each joint at fixed fractions of its range (spread by a
 * golden-ratio sequence, kept off the limits), so every joint moves and the knee is bent. */
#define SEED_SAMPLES 16
int stride_leg_seed_exact(const stride_model *m, int side)
{
    for (int i = 0; i < SEED_SAMPLES; i++) {
        float q[STRIDE_LEG_DOF];
        for (int k = 0; k < STRIDE_LEG_DOF; k++) {
            const stride_joint *j = &m->joints[m->leg[side][k]];
            float f = (float)(i * STRIDE_LEG_DOF + k + 1) * 0.6180339887f;
            f = 0.2f + 0.6f * (f - floorf(f));
            /* within the limits and at most 1 rad from the middle: clear of the reach boundary */
            float mid = 0.5f * (j->lower + j->upper), half = 0.5f * (j->upper - j->lower);
            q[k] = mid + clampf((2.0f * f - 1.0f) * half, -1.0f, 1.0f);
        }
        const stride_pose sole = leg_chain(m, side, q, NULL, NULL);
        int met = 0;
        for (int branch = 0; branch < IK_BRANCHES && !met; branch++) {
            float qs[STRIDE_LEG_DOF], e[6];
            int clean = 0;
            if (!ik_seed(m, side, &sole, branch, qs, &clean) || !clean) continue;
            const stride_pose T = leg_chain(m, side, qs, NULL, NULL);
            met = pose_error_within(&sole, &T, e, 0.5f);
        }
        if (!met) return 0;
    }
    return 1;
}

const char *stride_ik_status_str(stride_ik_status s)
{
    switch (s) {
    case STRIDE_IK_OK: return "ok";
    case STRIDE_IK_UNREACHABLE: return "target out of the leg's reach";
    case STRIDE_IK_LIMITS: return "target needs a joint beyond its limit";
    case STRIDE_IK_NO_CONVERGENCE: return "no accurate solution (near a singular configuration)";
    case STRIDE_IK_BAD_INPUT: return "invalid target";
    }
    return "unknown IK status";
}
