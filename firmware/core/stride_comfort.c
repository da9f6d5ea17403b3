/* stride_comfort: step-by-step adaptation of the meta parameters to strength (see the header). */
#include "stride_comfort.h"
#include <math.h>
#include <string.h>

#define RELAX_AFTER 2        /* clean steps before relaxing towards the user's values */
#define RELAX_MARGIN 0.85f   /* ... and only while the worst ratio stayed under this */
#define RELAX_SHARE 0.25f    /* share of the way back per relaxing step */
#define WIDTH_MIN_SCALE 0.3f
#define LEAN_MAX 0.08f       /* rad */
#define LEAN_RAMP 0.3f       /* share of the step over which the lean turns in and out */

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

void stride_comfort_init(const stride_model *m, const stride_gait *g, const stride_gait_params *user,
                         stride_comfort *cf)
{
    memset(cf, 0, sizeof *cf);
    float H = -m->leg_geom[0].sole0.p.z;
    /* a straighter knee, but not so straight that a step's reach is lost */
    cf->dz_max = stride_maxf(0.0f, 0.4f * (0.97f * H - user->v[STRIDE_GP_PELVIS_HEIGHT]));
    cf->min_scale = 0.4f;
    cf->min_width = g->lim.min_lateral;
    /* a few degrees move the upper body's centre of mass a fair part of the way to the hip;
     * never more than half of the waist roll joint's range. Only with a waist roll joint:
     * without one the pelvis would have to roll, tilting both hips and the swing leg with
     * it, and a robot without a waist pushed from the side fell that way where, not
     * leaning, comfort stopped it safely */
    cf->lean_max = 0.0f;
    int wr = m->waist[STRIDE_WAIST_ROLL];
    if (wr >= 0) cf->lean_max = stride_minf(LEAN_MAX, 0.5f * stride_minf(m->joints[wr].upper, -m->joints[wr].lower));
    if (cf->lean_max < 0.0f) cf->lean_max = 0.0f;
    cf->sway_max = 1.0f;
    stride_comfort_reset(cf);
}

void stride_comfort_reset(stride_comfort *cf)
{
    cf->len_scale = 1.0f;
    cf->dz = 0.0f;
    cf->width_scale = 1.0f;
    cf->lean[0] = cf->lean[1] = 0.0f;
    cf->sway_scale = 1.0f;
    cf->viol_ticks = cf->viol_lateral = 0;
    cf->viol_hip_roll[0] = cf->viol_hip_roll[1] = 0;
    cf->worst = 0.0f;
    cf->last_viol_ticks = 0;
    cf->clean_steps = cf->stuck_steps = 0;
    cf->gave_up = 0;
}

/* Narrowest width comfort may ask for: never down to the feet's own clearance, a planned
 * curve needs some room to toe in. */
static float width_floor(const stride_comfort *cf, float w)
{
    return stride_minf(w, cf->min_width + 0.5f * stride_maxf(0.0f, w - cf->min_width));
}

/* Nothing left to adapt for the directions that violated this step (every violation
 * shortens and raises; roll joints also narrow, lean and sway). */
static int at_limits(const stride_comfort *cf, float w)
{
    int sag = cf->len_scale <= cf->min_scale + 1e-4f && cf->dz >= cf->dz_max - 1e-5f;
    int lat = (cf->width_scale <= WIDTH_MIN_SCALE + 1e-4f || w * cf->width_scale <= width_floor(cf, w) + 1e-5f) &&
              (cf->viol_hip_roll[0] == 0 || cf->lean[0] >= cf->lean_max - 1e-5f) &&
              (cf->viol_hip_roll[1] == 0 || cf->lean[1] >= cf->lean_max - 1e-5f) &&
              (cf->viol_hip_roll[0] + cf->viol_hip_roll[1] == 0 || cf->sway_scale >= cf->sway_max - 1e-5f);
    return sag && (cf->viol_lateral == 0 || lat);
}

/* The end of a step: adapt for the next one. Returns 1 when giving up. */
static int step_end(stride_comfort *cf, const stride_comfort_gains *k, float last_sway, const stride_gait_params *user)
{
    cf->steps_ended++;
    cf->last_viol_ticks = cf->viol_ticks;
    float r = clampf(k->rate, 0.0f, 1.0f);
    int give_up = 0;
    if (cf->viol_ticks > 0 && r > 0.0f) {
        cf->clean_steps = 0;
        /* mild violations at the limits are lived with; severe ones mean the servos are near
         * stall and cannot keep the pose */
        if (at_limits(cf, user->v[STRIDE_GP_STEP_WIDTH]) && cf->worst >= STRIDE_COMFORT_SEVERE) {
            if (++cf->stuck_steps >= STRIDE_COMFORT_GIVE_UP && !cf->gave_up) cf->gave_up = give_up = 1;
        } else {
            cf->stuck_steps = 0;
        }
        /* any violation, as the paper: a shorter step with less foot angle needs less hip
         * torque, hence less down the leg (and less fore-aft pelvis acceleration for the
         * ankles); a higher pelvis, a straighter knee. For a roll joint the narrower step,
         * the lean and the sway below add what this lacks. */
        cf->len_scale = stride_maxf(cf->min_scale, cf->len_scale - r * (cf->len_scale - cf->min_scale) - 0.5f * r * (1.0f - cf->min_scale));
        cf->dz = stride_minf(cf->dz_max, cf->dz + r * cf->dz_max + 0.5f * r * (cf->dz_max - cf->dz));
        if (cf->viol_lateral > 0) {
            /* hip and ankle roll: a narrower step needs less sideways sway, so less roll torque */
            cf->width_scale = stride_maxf(WIDTH_MIN_SCALE, cf->width_scale - r * (cf->width_scale - WIDTH_MIN_SCALE) - 0.5f * r * (1.0f - WIDTH_MIN_SCALE));
        }
        for (int s = 0; s < 2; s++) {
            /* a stance hip roll: lean the trunk over it, on that side only (a push from one
             * side, or a load off the centre line, overloads one hip; leaning over the other
             * would add to the push) */
            if (cf->viol_hip_roll[s] == 0) continue;
            cf->lean[s] = stride_minf(cf->lean_max, cf->lean[s] + r * cf->lean_max + 0.5f * r * (cf->lean_max - cf->lean[s]));
        }
        if (cf->viol_hip_roll[0] + cf->viol_hip_roll[1] > 0 && cf->sway_max > 1.0f) {
            /* and sway further over the stance foot: the whole body's centre of mass closer
             * above the stance hip (both sides: the sway is one amplitude), up to sway_max */
            const float smax = cf->sway_max;
            const float rs = stride_minf(1.0f, 2.0f * r);
            cf->sway_scale = stride_minf(smax, cf->sway_scale + rs * (smax - 1.0f) + 0.5f * rs * (smax - cf->sway_scale));
        }
    } else {
        cf->stuck_steps = 0;
        if (cf->clean_steps < 0xFFFF) cf->clean_steps++;
        if (cf->clean_steps >= RELAX_AFTER && cf->worst < RELAX_MARGIN) {
            cf->len_scale += RELAX_SHARE * (1.0f - cf->len_scale);
            cf->dz -= RELAX_SHARE * cf->dz;
            cf->width_scale += RELAX_SHARE * (1.0f - cf->width_scale);
            cf->sway_scale += RELAX_SHARE * (1.0f - cf->sway_scale);
            if (cf->sway_scale - 1.0f < 1e-3f) cf->sway_scale = 1.0f;
            for (int s = 0; s < 2; s++) {
                cf->lean[s] -= RELAX_SHARE * cf->lean[s];
                if (cf->lean[s] < 1e-4f) cf->lean[s] = 0.0f;
            }
            if (1.0f - cf->len_scale < 1e-3f) cf->len_scale = 1.0f;
            if (1.0f - cf->width_scale < 1e-3f) cf->width_scale = 1.0f;
            if (cf->dz < 1e-5f) cf->dz = 0.0f;
        }
    }
    /* lateral sway: narrow the next step when this one swayed more than allowed */
    float w = user->v[STRIDE_GP_STEP_WIDTH];
    if (k->sway_limit > 0.0f && w > 1e-6f && last_sway > k->sway_limit * w * cf->width_scale) {
        cf->width_scale = stride_maxf(WIDTH_MIN_SCALE, cf->width_scale * 0.85f);
        cf->clean_steps = 0;
    }
    cf->viol_ticks = cf->viol_lateral = 0;
    cf->viol_hip_roll[0] = cf->viol_hip_roll[1] = 0;
    cf->worst = 0.0f;
    return give_up;
}

int stride_comfort_update(stride_comfort *cf, const stride_comfort_gains *k, const stride_gait_out *out, int n_sagittal,
                          int n_lateral, int hip_roll_sides, float worst, float last_sway, const stride_gait_params *user)
{
    int give_up = 0;
    if (out->step_index != cf->step_index) {
        cf->step_index = out->step_index;
        give_up = step_end(cf, k, last_sway, user);
    }
    if (out->mode != STRIDE_GAIT_WALKING) {
        /* only walking is adapted; standing still with a load shows up in the first step */
        return give_up;
    }
    if (n_sagittal + n_lateral > 0 && cf->viol_ticks < 0xFFFF) cf->viol_ticks++;
    if (n_lateral > 0 && cf->viol_lateral < 0xFFFF) cf->viol_lateral++;
    for (int s = 0; s < 2; s++)
        if ((hip_roll_sides >> s) & 1 && cf->viol_hip_roll[s] < 0xFFFF) cf->viol_hip_roll[s]++;
    if (worst > cf->worst) cf->worst = worst;
    return give_up;
}

void stride_comfort_apply(const stride_model *m, const stride_comfort *cf, const stride_gait_params *user,
                          stride_gait_params *run)
{
    run->v[STRIDE_GP_STEP_LENGTH] = user->v[STRIDE_GP_STEP_LENGTH] * cf->len_scale;
    run->v[STRIDE_GP_FOOT_ANGLE] = user->v[STRIDE_GP_FOOT_ANGLE] * cf->len_scale;
    float lo, hi;
    stride_gait_param_range(m, STRIDE_GP_PELVIS_HEIGHT, &lo, &hi);
    run->v[STRIDE_GP_PELVIS_HEIGHT] = clampf(user->v[STRIDE_GP_PELVIS_HEIGHT] + cf->dz, lo, hi);
    float w = user->v[STRIDE_GP_STEP_WIDTH];
    run->v[STRIDE_GP_STEP_WIDTH] = stride_maxf(width_floor(cf, w), w * cf->width_scale);
    run->v[STRIDE_GP_SWAY] = user->v[STRIDE_GP_SWAY] * cf->sway_scale;
}

void stride_comfort_sway_max(stride_comfort *cf, float share_bare, float share_loaded)
{
    /* only back up to the sway sized for the bare body (a loaded body's is narrower): a short
     * heavy test robot, unloaded, widened it in turns and tipped over. And, like the lean,
     * only with a waist roll joint: the variant without one, pushed from the side, fell
     * swaying further where, not swaying, comfort stopped it safely */
    float r = share_bare > 0.0f && cf->lean_max > 0.0f ? share_loaded / share_bare : 1.0f;
    cf->sway_max = clampf(isfinite(r) ? r : 1.0f, 1.0f, STRIDE_COMFORT_SWAY_MAX);
    if (cf->sway_scale > cf->sway_max) cf->sway_scale = cf->sway_max;
}

float stride_comfort_lean(const stride_comfort *cf, const stride_gait_out *out)
{
    if (out->mode != STRIDE_GAIT_WALKING || out->swing < 0) return 0.0f;
    const float lean = cf->lean[1 - out->swing];   /* over the stance side */
    if (lean <= 0.0f) return 0.0f;
    /* roll about +x tips the top towards -y: over the left foot is a negative roll */
    const float side = out->swing == STRIDE_RIGHT ? -1.0f : 1.0f;
    /* the stance hip roll works hardest just after lift-off and just before touch-down
     * (the pelvis swings out over the stance foot and back), so the lean is held through
     * single support; it turns over in the double stances, eased in over LEAN_RAMP of the
     * step each side so that the trunk's roll acceleration stays small */
    const float ph = clampf(out->phase, 0.0f, 1.0f);
    const float u = clampf(stride_minf(ph, 1.0f - ph) / LEAN_RAMP, 0.0f, 1.0f);
    if (u >= 1.0f) return side * lean; /* the ramp's top, 0.5 (1 - cos pi): held through single support */
    return side * lean * 0.5f * (1.0f - stride_cosf(3.14159265f * u));
}
