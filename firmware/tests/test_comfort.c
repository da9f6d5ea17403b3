/* Comfort control's step-by-step adaptation on the default (reference) model, driven with
 * synthetic step ends: pitch-joint violations shorten the step and the foot angle and raise
 * the pelvis, step after step down to the limits; roll-joint violations narrow the step, never
 * below the feet's clearance; clean steps relax back to the user's values; severe violations
 * with nothing left to adapt give up after STRIDE_COMFORT_GIVE_UP steps, mild ones never do;
 * lateral sway beyond the limit narrows the next step; hip-roll violations lean the trunk over
 * the stance foot during the step, on the side that overloaded only, ankle-roll ones do not,
 * and, carrying a load, sway the pelvis further over the stance foot (back up to the bare
 * body's sway; only with a waist roll joint). */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "stride_comfort.h"

static stride_model model;
static stride_gait gait;
static stride_gait_params user, run;
static stride_comfort cf;
static const stride_comfort_gains gains = {0.15f, 1.5f};
static int n_hip = 0; /* of step()'s lateral violations, how many are hip rolls */

static int setup(void **state)
{
    (void)state;
    stride_model_result r = stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len);
    if (r.status != STRIDE_MODEL_OK) return -1;
    stride_gait_params_default(&model, &user);
    user.v[STRIDE_GP_FOOT_ANGLE] = 0.1f;
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &user, &o);
    return 0;
}

static int fresh(void **state)
{
    (void)state;
    n_hip = 0;
    stride_comfort_init(&model, &gait, &user, &cf);
    return 0;
}

/* One step of 100 walking ticks with n_sag / n_lat violating joints on `bad` of them and a
 * worst ratio; returns what the update said at the step end. */
static int step(int bad, int n_sag, int n_lat, float worst, float sway)
{
    static uint32_t index = 0;
    stride_gait_out out;
    memset(&out, 0, sizeof out);
    out.mode = STRIDE_GAIT_WALKING;
    out.step_index = index;
    cf.step_index = index;
    int give = 0;
    for (int t = 0; t < 100; t++) {
        int v = t < bad;
        give |= stride_comfort_update(&cf, &gains, &out, v ? n_sag : 0, v ? n_lat : 0, v ? n_hip : 0, worst, sway, &user);
    }
    out.step_index = ++index;
    give |= stride_comfort_update(&cf, &gains, &out, 0, 0, 0, 0.0f, sway, &user);
    stride_comfort_apply(&model, &cf, &user, &run);
    return give;
}

static void pitch_violations_shorten_and_raise(void **state)
{
    (void)state;
    float last_len = user.v[STRIDE_GP_STEP_LENGTH], last_h = user.v[STRIDE_GP_PELVIS_HEIGHT];
    for (int k = 0; k < 6; k++) {
        assert_int_equal(step(10, 2, 0, 1.2f, 0.0f), 0);
        assert_true(run.v[STRIDE_GP_STEP_LENGTH] < last_len);
        assert_true(run.v[STRIDE_GP_PELVIS_HEIGHT] > last_h || cf.dz >= cf.dz_max - 1e-6f);
        assert_true(run.v[STRIDE_GP_FOOT_ANGLE] < user.v[STRIDE_GP_FOOT_ANGLE]);
        assert_float_equal(run.v[STRIDE_GP_STEP_WIDTH], user.v[STRIDE_GP_STEP_WIDTH], 1e-6f);
        last_len = run.v[STRIDE_GP_STEP_LENGTH];
        last_h = run.v[STRIDE_GP_PELVIS_HEIGHT];
    }
    for (int k = 0; k < 20; k++) step(10, 2, 0, 1.2f, 0.0f);
    /* the limits: 0.4 of the step, the pelvis raise inside the leg's reach */
    assert_float_equal(run.v[STRIDE_GP_STEP_LENGTH], 0.4f * user.v[STRIDE_GP_STEP_LENGTH], 1e-5f);
    float H = -model.leg_geom[0].sole0.p.z;
    assert_true(run.v[STRIDE_GP_PELVIS_HEIGHT] < 0.97f * H);
    assert_true(cf.dz > 0.0f);
    assert_int_equal(cf.gave_up, 0);    /* mild violations (1.2) are lived with */
}

static void clean_steps_relax_back(void **state)
{
    (void)state;
    for (int k = 0; k < 5; k++) step(10, 2, 0, 1.2f, 0.0f);
    float shortened = run.v[STRIDE_GP_STEP_LENGTH];
    step(0, 0, 0, 0.5f, 0.0f);
    assert_float_equal(run.v[STRIDE_GP_STEP_LENGTH], shortened, 1e-7f);   /* one clean step: not yet */
    for (int k = 0; k < 40; k++) step(0, 0, 0, 0.5f, 0.0f);
    assert_float_equal(run.v[STRIDE_GP_STEP_LENGTH], user.v[STRIDE_GP_STEP_LENGTH], 1e-6f);
    assert_float_equal(run.v[STRIDE_GP_PELVIS_HEIGHT], user.v[STRIDE_GP_PELVIS_HEIGHT], 1e-6f);
}

static void no_relaxing_near_the_limit(void **state)
{
    (void)state;
    for (int k = 0; k < 5; k++) step(10, 2, 0, 1.2f, 0.0f);
    float shortened = run.v[STRIDE_GP_STEP_LENGTH];
    for (int k = 0; k < 10; k++) step(0, 0, 0, 0.95f, 0.0f);   /* clean but close to strength */
    assert_float_equal(run.v[STRIDE_GP_STEP_LENGTH], shortened, 1e-7f);
}

static void roll_violations_narrow_the_step(void **state)
{
    (void)state;
    float w = user.v[STRIDE_GP_STEP_WIDTH];
    step(10, 0, 2, 1.2f, 0.0f);
    /* any violation shortens the step and raises the pelvis (the paper); a roll joint's also
     * narrows it */
    assert_true(run.v[STRIDE_GP_STEP_WIDTH] < w - 1e-4f);
    assert_true(run.v[STRIDE_GP_STEP_LENGTH] < user.v[STRIDE_GP_STEP_LENGTH] - 1e-4f);
    assert_true(run.v[STRIDE_GP_PELVIS_HEIGHT] > user.v[STRIDE_GP_PELVIS_HEIGHT] + 1e-5f);
    for (int k = 0; k < 30; k++) step(10, 0, 2, 1.2f, 0.0f);
    assert_true(run.v[STRIDE_GP_STEP_WIDTH] >= gait.lim.min_lateral - 1e-6f);   /* feet never collide */
    assert_true(run.v[STRIDE_GP_STEP_LENGTH] >= 0.4f * user.v[STRIDE_GP_STEP_LENGTH] - 1e-6f);
}

static void pitch_violations_keep_the_width(void **state)
{
    (void)state;
    for (int k = 0; k < 30; k++) step(10, 2, 0, 1.2f, 0.0f);
    assert_float_equal(run.v[STRIDE_GP_STEP_WIDTH], user.v[STRIDE_GP_STEP_WIDTH], 1e-6f);
}

static void severe_at_the_limits_gives_up(void **state)
{
    (void)state;
    int gave = 0, at = -1;
    for (int k = 0; k < 40 && !gave; k++) {
        gave = step(50, 2, 0, 1.9f, 0.0f);
        if (gave) at = k;
    }
    assert_int_equal(gave, 1);
    assert_true(at >= STRIDE_COMFORT_GIVE_UP);   /* not before trying every remedy */
    assert_int_equal(cf.gave_up, 1);
    assert_int_equal(step(50, 2, 0, 1.9f, 0.0f), 0); /* said once */
}

static void sway_beyond_the_limit_narrows(void **state)
{
    (void)state;
    float w = user.v[STRIDE_GP_STEP_WIDTH];
    step(0, 0, 0, 0.5f, 2.0f * 1.5f * w);
    assert_true(run.v[STRIDE_GP_STEP_WIDTH] < w);
}

static void rate_zero_switches_comfort_off(void **state)
{
    (void)state;
    stride_comfort_gains off = {0.0f, 0.0f};
    stride_gait_out out;
    memset(&out, 0, sizeof out);
    out.mode = STRIDE_GAIT_WALKING;
    for (uint32_t s = 1; s < 20; s++) {
        for (int t = 0; t < 50; t++) stride_comfort_update(&cf, &off, &out, 3, 3, 0, 1.9f, 1.0f, &user);
        out.step_index = s;
    }
    stride_comfort_apply(&model, &cf, &user, &run);
    assert_memory_equal(run.v + STRIDE_GP_STEP_LENGTH, user.v + STRIDE_GP_STEP_LENGTH, 3 * sizeof(float));
    assert_float_equal(run.v[STRIDE_GP_PELVIS_HEIGHT], user.v[STRIDE_GP_PELVIS_HEIGHT], 0.0f);
}

static void hip_roll_violations_lean_the_trunk(void **state)
{
    (void)state;
    assert_true(cf.lean_max > 0.02f && cf.lean_max <= 0.08f + 1e-6f);
    /* ankle rolls alone: narrower, no lean */
    step(10, 0, 1, 1.1f, 0.0f);
    assert_float_equal(cf.lean[0], 0.0f, 0.0f);
    assert_float_equal(cf.lean[1], 0.0f, 0.0f);
    /* the left hip roll alone: a lean over the left foot only */
    n_hip = 1;
    step(10, 0, 1, 1.1f, 0.0f);
    assert_true(cf.lean[0] > 0.0f);
    assert_float_equal(cf.lean[1], 0.0f, 0.0f);
    n_hip = 3;   /* both */
    float last = 0.0f;
    for (int k = 0; k < 4; k++) {
        step(10, 0, 1, 1.1f, 0.0f);
        assert_true(cf.lean[1] > last && cf.lean[1] <= cf.lean_max && cf.lean[0] >= cf.lean[1]);
        last = cf.lean[1];
    }
    for (int k = 0; k < 30; k++) step(10, 0, 1, 1.1f, 0.0f);
    assert_float_equal(cf.lean[0], cf.lean_max, 1e-6f);
    assert_float_equal(cf.lean[1], cf.lean_max, 1e-6f);
    const float L = cf.lean_max;
    /* over the stance foot, held through single support (the stance hip works hardest just
     * after lift-off and before touch-down), turning over in the double stances, nothing at
     * the step's ends or standing */
    stride_gait_out out;
    memset(&out, 0, sizeof out);
    out.mode = STRIDE_GAIT_WALKING;
    out.swing = STRIDE_RIGHT; /* standing on the left: lean left, a negative roll */
    out.phase = 0.5f;
    assert_float_equal(stride_comfort_lean(&cf, &out), -L, 1e-6f);
    out.phase = 0.2f;   /* just after lift-off: most of the lean already */
    float early = stride_comfort_lean(&cf, &out);
    assert_true(early < -0.7f * L && early > -L);
    out.phase = 0.35f;
    assert_float_equal(stride_comfort_lean(&cf, &out), -L, 1e-6f);
    out.phase = 0.15f;  /* half-way through the turn-over */
    assert_float_equal(stride_comfort_lean(&cf, &out), -0.5f * L, 1e-6f);
    out.swing = STRIDE_LEFT;
    assert_float_equal(stride_comfort_lean(&cf, &out), 0.5f * L, 1e-6f);
    out.phase = 0.85f;
    assert_float_equal(stride_comfort_lean(&cf, &out), 0.5f * L, 1e-6f);
    out.phase = 0.0f;
    assert_float_equal(stride_comfort_lean(&cf, &out), 0.0f, 1e-6f);
    out.phase = 1.0f;
    assert_float_equal(stride_comfort_lean(&cf, &out), 0.0f, 1e-6f);
    out.phase = 0.5f;
    out.mode = STRIDE_GAIT_STANDING;
    assert_float_equal(stride_comfort_lean(&cf, &out), 0.0f, 0.0f);
    /* clean steps: back to upright */
    n_hip = 0;
    for (int k = 0; k < 60; k++) step(0, 0, 0, 0.5f, 0.0f);
    assert_float_equal(cf.lean[0], 0.0f, 0.0f);
    assert_float_equal(cf.lean[1], 0.0f, 0.0f);
}

static void one_sided_lean(void **state)
{
    /* only the right hip overloads (a push from the left): standing on the left the trunk
     * stays upright, standing on the right it leans right */
    (void)state;
    n_hip = 2;
    for (int k = 0; k < 5; k++) step(10, 0, 1, 1.1f, 0.0f);
    assert_float_equal(cf.lean[0], 0.0f, 0.0f);
    assert_true(cf.lean[1] > 0.0f);
    stride_gait_out out;
    memset(&out, 0, sizeof out);
    out.mode = STRIDE_GAIT_WALKING;
    out.phase = 0.5f;
    out.swing = STRIDE_RIGHT;
    assert_float_equal(stride_comfort_lean(&cf, &out), 0.0f, 0.0f);
    out.swing = STRIDE_LEFT;
    assert_float_equal(stride_comfort_lean(&cf, &out), cf.lean[1], 1e-6f);
}

static void hip_roll_violations_widen_the_sway(void **state)
{
    (void)state;
    const float S = user.v[STRIDE_GP_SWAY];
    /* no loads declared: the sway is the one sized for this body, never widened */
    n_hip = 3;
    for (int k = 0; k < 5; k++) step(10, 0, 1, 1.1f, 0.0f);
    assert_float_equal(cf.sway_scale, 1.0f, 0.0f);
    assert_float_equal(run.v[STRIDE_GP_SWAY], S, 0.0f);
    stride_comfort_reset(&cf);
    /* a backpack: the loaded body's sway is 0.86 / 0.80 narrower than the bare one's */
    stride_comfort_sway_max(&cf, 0.80f, 0.86f);
    const float smax = 0.86f / 0.80f;
    assert_float_equal(cf.sway_max, smax, 1e-6f);
    /* ankle rolls alone: the sway stays the user's */
    n_hip = 0;
    step(10, 0, 1, 1.1f, 0.0f);
    assert_float_equal(cf.sway_scale, 1.0f, 0.0f);
    assert_float_equal(run.v[STRIDE_GP_SWAY], S, 0.0f);
    /* a hip roll: further over the stance foot, step by step back up to the bare body's */
    n_hip = 1;
    float last = 1.0f;
    for (int k = 0; k < 2; k++) {
        step(10, 0, 1, 1.1f, 0.0f);
        assert_true(cf.sway_scale > last && cf.sway_scale <= smax);
        assert_float_equal(run.v[STRIDE_GP_SWAY], S * cf.sway_scale, 1e-6f);
        last = cf.sway_scale;
    }
    for (int k = 0; k < 30; k++) step(10, 0, 1, 1.1f, 0.0f);
    assert_float_equal(cf.sway_scale, smax, 1e-6f);
    /* clean steps: back to the user's sway */
    n_hip = 0;
    for (int k = 0; k < 60; k++) step(0, 0, 0, 0.5f, 0.0f);
    assert_float_equal(cf.sway_scale, 1.0f, 0.0f);
    assert_float_equal(run.v[STRIDE_GP_SWAY], S, 0.0f);
    /* never more than STRIDE_COMFORT_SWAY_MAX, and a lighter load takes the excess back */
    stride_comfort_sway_max(&cf, 0.5f, 1.0f);
    assert_float_equal(cf.sway_max, STRIDE_COMFORT_SWAY_MAX, 0.0f);
    n_hip = 2;
    for (int k = 0; k < 30; k++) step(10, 0, 1, 1.1f, 0.0f);
    assert_float_equal(cf.sway_scale, STRIDE_COMFORT_SWAY_MAX, 1e-6f);
    stride_comfort_sway_max(&cf, 0.80f, 0.82f);
    assert_float_equal(cf.sway_scale, 0.82f / 0.80f, 1e-6f);
    /* a robot without a waist roll joint (no lean either): the sway is left alone */
    stride_comfort_reset(&cf);
    cf.lean_max = 0.0f;   /* as init leaves it, before any load is declared */
    stride_comfort_sway_max(&cf, 0.80f, 0.86f);
    n_hip = 3;
    for (int k = 0; k < 5; k++) step(10, 0, 1, 1.1f, 0.0f);
    assert_float_equal(cf.sway_scale, 1.0f, 0.0f);
    assert_float_equal(cf.lean[0] + cf.lean[1], 0.0f, 0.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(pitch_violations_shorten_and_raise, fresh),
        cmocka_unit_test_setup(clean_steps_relax_back, fresh),
        cmocka_unit_test_setup(no_relaxing_near_the_limit, fresh),
        cmocka_unit_test_setup(roll_violations_narrow_the_step, fresh),
        cmocka_unit_test_setup(pitch_violations_keep_the_width, fresh),
        cmocka_unit_test_setup(severe_at_the_limits_gives_up, fresh),
        cmocka_unit_test_setup(sway_beyond_the_limit_narrows, fresh),
        cmocka_unit_test_setup(rate_zero_switches_comfort_off, fresh),
        cmocka_unit_test_setup(hip_roll_violations_lean_the_trunk, fresh),
        cmocka_unit_test_setup(one_sided_lean, fresh),
        cmocka_unit_test_setup(hip_roll_violations_widen_the_sway, fresh),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
