/* Kinematics on the default model: FK composition, centre of mass, and leg IK round trips,
 * unreachable and out-of-limit targets reported, q_out untouched on failure. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>
#include "stride_kinematics.h"

static stride_model m;
static stride_kin kin;

static int setup(void **state)
{
    (void)state;
    return stride_model_load(&m, stride_model_default_blob, stride_model_default_blob_len).status == STRIDE_MODEL_OK ? 0 : -1;
}

static uint32_t rng = 12345u;
static float frand(float lo, float hi)
{
    rng = rng * 1664525u + 1013904223u;
    return lo + (hi - lo) * (float)(rng >> 8) / 16777216.0f;
}

/* Distance of got from want in units in the last place of want (as a float). */
static double ulps(float got, double want)
{
    const float w = fabsf((float)want);
    return fabs((double)got - want) / (double)(nextafterf(w, INFINITY) - w);
}

/* The inline sin/cos the kinematics and gait use: within 2 ulp of the true values over a
 * turn either way, within 1.5e-7 up to |x| = 1e4, libm's beyond and for NaN and infinity. */
static void sincos_close_to_the_true_values(void **state)
{
    (void)state;
    double worst_ulp = 0.0, worst_abs = 0.0;
    for (long i = 0; i <= 400000; i++) {
        const float x = -3.14159265f + 6.2831853f * (float)i / 400000.0f;
        float s, c;
        stride_sincosf(x, &s, &c);
        worst_ulp = fmax(worst_ulp, fmax(ulps(s, sin((double)x)), ulps(c, cos((double)x))));
        assert_true(stride_sinf(x) == s && stride_cosf(x) == c);
    }
    for (long i = 0; i <= 400000; i++) {
        const float x = -1e4f + 2e4f * (float)i / 400000.0f;
        float s, c;
        stride_sincosf(x, &s, &c);
        worst_abs = fmax(worst_abs, fmax(fabs((double)s - sin((double)x)), fabs((double)c - cos((double)x))));
    }
    assert_true(worst_ulp <= 2.0);
    assert_true(worst_abs <= 1.5e-7);
    const float big[] = {2e4f, -3.5e5f, 1e30f};
    for (int k = 0; k < 3; k++) {
        float s, c;
        stride_sincosf(big[k], &s, &c);
        assert_true(s == sinf(big[k]) && c == cosf(big[k]));
    }
    float s, c;
    stride_sincosf(NAN, &s, &c);
    assert_true(isnan(s) && isnan(c));
    stride_sincosf(INFINITY, &s, &c);
    assert_true(isnan(s) && isnan(c));
}

/* The inline atan2 the IK seeds and the yaw reads use: within 4 ulp and 3e-7 of the true
 * value across every octant, signed zeros as atan2's, libm's for the special arguments. */
static void atan2_close_to_the_true_value(void **state)
{
    (void)state;
    double worst_ulp = 0.0, worst_abs = 0.0;
    uint32_t s = 7u;
    for (long i = 0; i < 400000; i++) {
        s = s * 1664525u + 1013904223u;
        float y = ((float)(s >> 8) / 16777216.0f - 0.5f) * 4.0f;
        s = s * 1664525u + 1013904223u;
        const float x = ((float)(s >> 8) / 16777216.0f - 0.5f) * 4.0f;
        if (i % 3 == 0) y *= 1e-3f; /* near the axes too */
        const float got = stride_atan2f(y, x);
        const double want = atan2((double)y, (double)x);
        worst_ulp = fmax(worst_ulp, ulps(got, want));
        worst_abs = fmax(worst_abs, fabs((double)got - want));
    }
    assert_true(worst_ulp <= 4.0);
    assert_true(worst_abs <= 3e-7);
    assert_true(stride_atan2f(1.0f, 0.0f) == 1.57079633f && stride_atan2f(-1.0f, 0.0f) == -1.57079633f);
    assert_true(signbit(stride_atan2f(-0.0f, 1.0f)) && stride_atan2f(0.0f, -1.0f) == 3.14159265f);
    assert_true(stride_atan2f(-0.0f, -1.0f) == -3.14159265f && stride_atan2f(0.0f, 0.0f) == atan2f(0.0f, 0.0f));
    assert_true(isnan(stride_atan2f(NAN, 1.0f)) && stride_atan2f(1.0f, INFINITY) == atan2f(1.0f, INFINITY));
}

/* The inline cosh of the gait's sway curve: within 2 ulp of the true value for |x| <= 2,
 * libm's beyond (and for NaN and infinity), even in x. */
static void cosh_close_to_the_true_value(void **state)
{
    (void)state;
    double worst_ulp = 0.0;
    for (long i = 0; i <= 400000; i++) {
        const float x = -2.0f + 4.0f * (float)i / 400000.0f;
        const float got = stride_coshf(x);
        worst_ulp = fmax(worst_ulp, ulps(got, cosh((double)x)));
        assert_true(got == stride_coshf(-x));
    }
    assert_true(worst_ulp <= 2.0);
    const float beyond[] = {2.0001f, -2.5f, 7.0f, -40.0f, 100.0f};
    for (int k = 0; k < 5; k++) assert_true(stride_coshf(beyond[k]) == coshf(beyond[k]));
    assert_true(isnan(stride_coshf(NAN)) && isinf(stride_coshf(-INFINITY)));
}

static void zero_pose_matches_leg_geometry(void **state)
{
    (void)state;
    kin.base = stride_pose_identity();
    memset(kin.q, 0, sizeof kin.q);
    stride_kin_forward(&m, &kin);
    stride_kin_com(&m, &kin);
    assert_true(fabsf(kin.mass - m.total_mass) < 1e-5f);
    for (int s = 0; s < 2; s++) {
        stride_pose sole = stride_kin_sole(&m, &kin, s);
        stride_pose want = m.leg_geom[s].sole0;
        assert_true(stride_v3_norm(stride_v3_sub(sole.p, want.p)) < 1e-6f);
        float q6[6] = {0};
        stride_pose leg = stride_leg_fk(&m, s, q6);
        assert_true(stride_v3_norm(stride_v3_sub(leg.p, want.p)) < 1e-6f);
    }
    /* whole-body CoM moves with the base */
    stride_vec3 c0 = kin.com;
    kin.base.p = stride_v3(1.0f, -2.0f, 0.5f);
    stride_kin_forward(&m, &kin);
    stride_kin_com(&m, &kin);
    assert_true(fabsf(kin.com.x - c0.x - 1.0f) < 1e-5f && fabsf(kin.com.y - c0.y + 2.0f) < 1e-5f);
}

static void ik_round_trip(void **state)
{
    (void)state;
    int tested = 0;
    for (int it = 0; it < 2000; it++) {
        int s = it & 1;
        float q[6], out[6];
        for (int k = 0; k < 6; k++) {
            const stride_joint *j = &m.joints[m.leg[s][k]];
            q[k] = frand(j->lower, j->upper);
        }
        stride_pose T = stride_leg_fk(&m, s, q);
        assert_int_equal(stride_leg_ik(&m, s, &T, out), STRIDE_IK_OK);
        stride_pose T2 = stride_leg_fk(&m, s, out);
        assert_true(stride_v3_norm(stride_v3_sub(T.p, T2.p)) < 1e-5f);
        stride_mat3 Tt = stride_m3_transpose(&T2.R);
        stride_mat3 dR = stride_m3_mul(&T.R, &Tt);
        assert_true(stride_v3_norm(stride_m3_log(&dR)) < 1e-4f);
        for (int k = 0; k < 6; k++) {
            const stride_joint *j = &m.joints[m.leg[s][k]];
            assert_true(out[k] >= j->lower && out[k] <= j->upper);
        }
        tested++;
    }
    assert_int_equal(tested, 2000);
}

/* Largest IK residual (m or rad) over n random poses of a leg, each joint in the middle
 * `span` of its range; infinite when a pose found no solution. */
static float worst_round_trip(const stride_model *mm, int s, int n, float span)
{
    float worst = 0.0f;
    for (int it = 0; it < n; it++) {
        float q[6], out[6];
        for (int k = 0; k < 6; k++) {
            const stride_joint *j = &mm->joints[mm->leg[s][k]];
            const float mid = 0.5f * (j->lower + j->upper), half = 0.5f * span * (j->upper - j->lower);
            q[k] = frand(mid - half, mid + half);
        }
        stride_pose T = stride_leg_fk(mm, s, q);
        if (stride_leg_ik(mm, s, &T, out) != STRIDE_IK_OK) return INFINITY;
        stride_pose T2 = stride_leg_fk(mm, s, out);
        stride_mat3 Tt = stride_m3_transpose(&T2.R);
        stride_mat3 dR = stride_m3_mul(&T.R, &Tt);
        float ep = stride_v3_norm(stride_v3_sub(T.p, T2.p)), er = stride_v3_norm(stride_m3_log(&dR));
        worst = fmaxf(worst, fmaxf(ep, er));
    }
    return worst;
}

/* The closed form is certified exact on the reference legs, and the IK that then skips the
 * verifying chain still keeps its promised residual; a leg the closed form does not fit (a
 * knee moved 3 mm sideways) is not certified, and its IK still polishes to the promise.
 * Certifying that leg anyway would break the promise: the certificate is what guards it. */
static void closed_form_certified_only_where_exact(void **state)
{
    (void)state;
    for (int s = 0; s < 2; s++) {
        assert_int_equal(m.leg_geom[s].seed_exact, 1);
        assert_int_equal(stride_leg_seed_exact(&m, s), 1);
        float w = worst_round_trip(&m, s, 500, 1.0f);
        assert_true(w < 2e-6f);
    }
    static stride_model bent;
    bent = m;
    const int knee = bent.leg[STRIDE_LEFT][STRIDE_KNEE];
    bent.joints[knee].origin.p.y += 0.003f;
    assert_int_equal(stride_leg_seed_exact(&bent, STRIDE_LEFT), 0);
    assert_int_equal(stride_leg_seed_exact(&bent, STRIDE_RIGHT), 1);
    bent.leg_geom[STRIDE_LEFT].seed_exact = 0;
    float w = worst_round_trip(&bent, STRIDE_LEFT, 200, 0.6f);
    assert_true(w < 2e-6f);
    bent.leg_geom[STRIDE_LEFT].seed_exact = 1;
    w = worst_round_trip(&bent, STRIDE_LEFT, 200, 0.6f);
    assert_true(w > 1e-4f);
}

static void unreachable_reported(void **state)
{
    (void)state;
    float q6[6] = {0}, out[6] = {9, 9, 9, 9, 9, 9};
    stride_pose T = stride_leg_fk(&m, STRIDE_LEFT, q6);
    T.p.z -= 0.05f; /* below a straight leg */
    assert_int_equal(stride_leg_ik(&m, STRIDE_LEFT, &T, out), STRIDE_IK_UNREACHABLE);
    for (int k = 0; k < 6; k++) assert_true(out[k] == 9.0f);
    T.p = m.leg_geom[0].hip; /* the sole at the hip: only a knee folded past its limit */
    assert_int_not_equal(stride_leg_ik(&m, STRIDE_LEFT, &T, out), STRIDE_IK_OK);
    for (int k = 0; k < 6; k++) assert_true(out[k] == 9.0f);
    T.p.x = NAN;
    assert_int_equal(stride_leg_ik(&m, STRIDE_LEFT, &T, out), STRIDE_IK_BAD_INPUT);
    /* any one of the twelve entries not finite (NaN, +inf or -inf), on a reachable target:
     * refused as bad input, nothing written */
    const stride_pose good = stride_leg_fk(&m, STRIDE_LEFT, (float[6]){0.0f, 0.0f, -0.4f, 0.8f, -0.4f, 0.0f});
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    for (int e = 0; e < 12; e++)
        for (int b = 0; b < 3; b++) {
            stride_pose P = good;
            float *entry = e < 9 ? &P.R.m[e] : (e == 9 ? &P.p.x : (e == 10 ? &P.p.y : &P.p.z));
            *entry = bad[b];
            assert_int_equal(stride_leg_ik(&m, STRIDE_LEFT, &P, out), STRIDE_IK_BAD_INPUT);
            for (int k = 0; k < 6; k++) assert_true(out[k] == 9.0f);
        }
    assert_int_equal(stride_leg_ik(&m, STRIDE_LEFT, &good, out), STRIDE_IK_OK);
    for (int k = 0; k < 6; k++) out[k] = 9.0f;
    /* foot yawed far beyond the hip yaw range: a solution exists only past the limit */
    float q_yaw[6] = {0.0f, 0.0f, -0.4f, 0.8f, -0.4f, 0.0f};
    stride_pose Y = stride_leg_fk(&m, STRIDE_LEFT, q_yaw);
    stride_mat3 Rz = stride_m3_axis_angle(stride_v3(0, 0, 1), 2.0f);
    stride_vec3 rel = stride_v3_sub(Y.p, m.leg_geom[0].hip);
    Y.R = stride_m3_mul(&Rz, &Y.R);
    Y.p = stride_v3_add(m.leg_geom[0].hip, stride_m3_apply(&Rz, rel));
    assert_int_equal(stride_leg_ik(&m, STRIDE_LEFT, &Y, out), STRIDE_IK_LIMITS);
    for (int k = 0; k < 6; k++) assert_true(out[k] == 9.0f);
    assert_int_equal(stride_leg_ik(&m, 2, &Y, out), STRIDE_IK_BAD_INPUT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(sincos_close_to_the_true_values),
        cmocka_unit_test(atan2_close_to_the_true_value),
        cmocka_unit_test(cosh_close_to_the_true_value),
        cmocka_unit_test(zero_pose_matches_leg_geometry),
        cmocka_unit_test(ik_round_trip),
        cmocka_unit_test(closed_form_certified_only_where_exact),
        cmocka_unit_test(unreachable_reported),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
