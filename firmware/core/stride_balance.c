/* stride_balance: balance control from the balance vector (see the header). */
#include "stride_balance.h"
#include <math.h>
#include <string.h>

#define HUMAN_LEG 0.9f          /* m: the paper's figure, whose pelvis limits are 5 / 10 / 2 cm */
#define PELVIS_SPEED 1.0f        /* 1/s: fastest pelvis correction, in lateral limits per second */
#define TORSO_SPEED 0.5f         /* rad/s: fastest torso correction */
#define TORSO_RELAX 0.5f         /* 1/s: straightening of a torso correction the pelvis no longer needs */
#define TORSO_MAX 0.35f          /* rad: largest torso correction (20 degrees), inside the waist's range */
#define SMOOTH_S 0.05f           /* s: smoothing of the applied correction */
#define FILTER_MIN 0.25f        /* s: shortest low-pass of b: about half a step, so the step's own
                                   rhythm mostly averages out and a steady load or push remains */

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* Centre-of-mass shift per radian of a rotation about world axis a through point p of the
 * bodies marked in moved[] (kin at the zero pose). */
static stride_vec3 rotation_share(const stride_model *m, const stride_kin *kin, const uint8_t *moved, stride_vec3 a,
                                  stride_vec3 p, float total)
{
    stride_vec3 s = stride_v3(0, 0, 0);
    for (int b = 0; b < m->n_bodies; b++) {
        if (!moved[b] || m->bodies[b].mass <= 0.0f) continue;
        stride_vec3 c = stride_v3_add(kin->body[b].p, stride_m3_apply(&kin->body[b].R, m->bodies[b].com));
        stride_vec3 d = stride_v3_cross(a, stride_v3_sub(c, p));
        s = stride_v3_add(s, stride_v3_scale(d, m->bodies[b].mass / total));
    }
    return s;
}

void stride_balance_init(const stride_model *m, const stride_gait *g, stride_balance *bal)
{
    memset(bal, 0, sizeof *bal);
    float H = -m->leg_geom[0].sole0.p.z;
    float s = H / HUMAN_LEG;
    bal->lim[0] = 0.05f * s;
    bal->lim[1] = 0.10f * s;
    bal->lim[2] = 0.02f * s;
    bal->com_height = g->com_height > 0.0f ? g->com_height : 0.5f * H;
    bal->err_lim = 0.5f * stride_maxf(m->sole[0].length, m->sole[0].width);
    bal->com_share = g->com_share > 0.0f ? g->com_share : 1.0f;
    /* torso sensitivities at the zero pose, pelvis at the origin */
    stride_kin kin;
    memset(&kin, 0, sizeof kin);
    kin.base.R = stride_m3_identity();
    for (int j = 0; j < m->n_joints; j++) kin.q[j] = 0.0f;
    stride_kin_forward(m, &kin);
    float total = 0.0f;
    for (int b = 0; b < m->n_bodies; b++) total += m->bodies[b].mass;
    if (total <= 0.0f) return;
    uint8_t moved[STRIDE_MAX_BODIES];
    for (int k = 0; k < 2; k++) {
        int j = m->waist[k == 0 ? STRIDE_WAIST_ROLL : STRIDE_WAIST_PITCH];
        stride_vec3 a, p;
        memset(moved, 0, sizeof moved);
        if (j >= 0) {
            /* the joint's subtree: bodies are stored parents-first, so one pass marks them */
            const stride_pose *jb = &kin.body[j + 1];
            a = stride_m3_apply(&jb->R, m->joints[j].axis);
            p = jb->p;
            moved[j + 1] = 1;
            for (int b = j + 2; b < m->n_bodies; b++) moved[b] = moved[m->joints[b - 1].parent];
            float lo = m->joints[j].lower, hi = m->joints[j].upper;
            bal->torso_lim[k] = stride_minf(TORSO_MAX, stride_minf(fabsf(lo), fabsf(hi)));
        } else {
            /* no waist joint: the hips turn the pelvis and everything above the legs */
            a = k == 0 ? stride_v3(1, 0, 0) : stride_v3(0, 1, 0);
            p = kin.body[0].p;
            for (int b = 0; b < m->n_bodies; b++) moved[b] = 1;
            for (int side = 0; side < 2; side++)
                for (int q = 0; q < STRIDE_LEG_DOF; q++) {
                    int lj = m->leg[side][q];
                    if (lj >= 0) moved[lj + 1] = 0;
                }
            bal->torso_lim[k] = 0.15f;
        }
        stride_vec3 sh = rotation_share(m, &kin, moved, a, p, total);
        /* roll moves the centre of mass sideways (y), pitch forwards (x) */
        bal->torso_share[k] = k == 0 ? sh.y : sh.x;
        if (fabsf(bal->torso_share[k]) < 1e-4f) bal->torso_lim[k] = 0.0f; /* nothing to move */
    }
}

void stride_balance_reset(stride_balance *bal)
{
    memset(bal->b_filt, 0, sizeof bal->b_filt);
    memset(bal->pelvis, 0, sizeof bal->pelvis);
    memset(bal->torso, 0, sizeof bal->torso);
    memset(bal->zmp_err, 0, sizeof bal->zmp_err);
    memset(bal->applied_pelvis, 0, sizeof bal->applied_pelvis);
    memset(bal->applied_torso, 0, sizeof bal->applied_torso);
}

/* First-order smoothing of the correction into what the pose gets. */
static void smooth(stride_balance *bal, float dt)
{
    float a = dt / (SMOOTH_S + dt);
    for (int i = 0; i < 2; i++) {
        bal->applied_pelvis[i] += a * (bal->pelvis[i] - bal->applied_pelvis[i]);
        bal->applied_torso[i] += a * (bal->torso[i] - bal->applied_torso[i]);
    }
}

/* Per-step lateral sway of the whole-body centre of mass (loads included); (c, s): cos and
 * sin of the pelvis's heading. */
static void track_sway(stride_balance *bal, const stride_dyn *dyn, const stride_gait_out *out, float c, float s)
{
    float y = -s * dyn->com_world.x + c * dyn->com_world.y;
    if (out->step_index != bal->step_index) {
        bal->last_sway = bal->sway_max > bal->sway_min ? bal->sway_max - bal->sway_min : 0.0f;
        bal->step_index = out->step_index;
        bal->sway_min = bal->sway_max = y;
    } else if (out->mode == STRIDE_GAIT_WALKING) {
        if (y < bal->sway_min) bal->sway_min = y;
        if (y > bal->sway_max) bal->sway_max = y;
    } else {
        bal->sway_min = bal->sway_max = y;
    }
}

void stride_balance_update(const stride_model *m, stride_balance *bal, const stride_balance_gains *k,
                           const stride_kin *kin, const stride_payload *pl, const stride_dyn *dyn,
                           const stride_gait_out *out, float dt, int active)
{
    (void)m;
    float yaw = stride_floor_of_pose(&out->base).yaw;
    float c, s;
    stride_sincosf(yaw, &s, &c);
    track_sway(bal, dyn, out, c, s);
    /* anti-windup: when the leg IK could apply only part of the micro parameters this tick,
     * the correction beyond that part did nothing; keep what took effect */
    if (out->micro_scale < 0.999f && out->micro_scale >= 0.0f) {
        for (int i = 0; i < 3; i++) bal->pelvis[i] *= out->micro_scale;
        for (int i = 0; i < 2; i++) bal->torso[i] *= out->micro_scale;
    }
    float alpha = isfinite(k->alpha) ? stride_maxf(k->alpha, 0.0f) : 0.0f;
    float beta = isfinite(k->beta) ? stride_maxf(k->beta, 0.0f) : 0.0f;
    /* b about the gait's planned ZMP, in single and double stance alike: the planned ZMP
     * moves heel to toe on the stance sole and from foot to foot in double stance. (About
     * the share-weighted sole points, dyn->balance, the double-stance reference would follow
     * the centre of mass, and no pelvis motion could cancel a steady push.) */
    stride_vec3 zp = stride_v3(out->zmp.x, out->zmp.y, dyn->floor_z);
    stride_vec3 bfull = stride_v3_sub(dyn->ground.n, stride_v3_cross(zp, dyn->ground.f));
    /* the share of b the loads and external forces cause (held still: their weight and
     * push, which the ground must answer); the rest is the nominal gait's own imbalance.
     * A load rides on the body, so along the heading its weight counts about the bare
     * body's centre of mass: what it adds is its lever from the body's own centre. About the
     * planned ZMP, which runs heel to toe every step, that lever would swing by
     * m_load / m_robot of the ZMP's travel for the correction to chase (with the centre of
     * the 45 % backpack 5 cm behind the torso, the reference robot fell at its 2nd step; the
     * pelvis and torso see-sawed with the step). Across the heading it counts about the
     * planned ZMP, foot to foot: about the centre of mass there too, six of the ten loaded
     * walks of the variant models fell sideways (docs/balance-comfort.md). */
    stride_vec3 df = stride_v3(0, 0, 0);
    stride_vec3 bpay = stride_v3(0, 0, 0);
    if (pl) {
        float ml = 0.0f;
        stride_vec3 ln = stride_v3(0, 0, 0), mr = stride_v3(0, 0, 0);
        for (int i = 0; i < STRIDE_MAX_LOADS; i++) {
            const stride_load *ld = &pl->load[i];
            if (!ld->active) continue;
            const stride_pose *bp = &kin->body[ld->body];
            stride_vec3 r = stride_pose_apply(bp, ld->pos);
            stride_vec3 w = stride_v3_scale(dyn->gravity, ld->mass);
            df = stride_v3_sub(df, w);
            ln = stride_v3_sub(ln, stride_v3_cross(r, w));
            ml += ld->mass;
            mr = stride_v3_add(mr, stride_v3_scale(r, ld->mass));
        }
        float mb = dyn->total_mass - ml;
        if (ml > 0.0f && mb > 0.0f) {
            /* bare centre of mass = (whole - loads) / bare mass; the reference point takes its
             * along-heading part and the planned ZMP's across-heading part */
            stride_vec3 cb = stride_v3_scale(stride_v3_sub(stride_v3_scale(dyn->com_world, dyn->total_mass), mr), 1.0f / mb);
            float along = (cb.x - zp.x) * c + (cb.y - zp.y) * s;
            stride_vec3 ref = stride_v3(zp.x + along * c, zp.y + along * s, dyn->floor_z);
            bpay = stride_v3_sub(ln, stride_v3_cross(ref, df));
        }
        for (int i = 0; i < STRIDE_MAX_FORCES; i++) {
            const stride_ext_force *ef = &pl->force[i];
            if (!ef->active) continue;
            const stride_pose *bp = &kin->body[ef->body];
            stride_vec3 r = stride_pose_apply(bp, ef->point);
            stride_vec3 f = ef->frame == STRIDE_FORCE_BODY ? stride_m3_apply(&bp->R, ef->force) : ef->force;
            df = stride_v3_sub(df, f);
            bpay = stride_v3_sub(bpay, stride_v3_sub(stride_v3_cross(r, f), stride_v3_cross(zp, f)));
        }
    }
    /* what the correction itself adds: its centre-of-mass shift moves the robot's weight
     * (b_x = dy F_z, b_y = -dx F_z); kept in b, so the loop settles where the shift cancels
     * the load's moment rather than winding up to its limits */
    float ux = bal->com_share * bal->applied_pelvis[0] + bal->torso_share[1] * bal->applied_torso[1];
    float uy = bal->com_share * bal->applied_pelvis[1] + bal->torso_share[0] * bal->applied_torso[0];
    float cx = c * ux - s * uy, cy = s * ux + c * uy;
    float fz_robot = dyn->ground.f.z - df.z;
    stride_vec3 bcorr = stride_v3(cy * fz_robot, -cx * fz_robot, 0.0f);
    /* the nominal gait's own imbalance (model error of the plan) is corrected only in the
     * share `nominal`: on a compliant servo robot the plan walks better as planned */
    float wn = isfinite(k->nominal) ? clampf(k->nominal, 0.0f, 1.0f) : 0.0f;
    stride_vec3 bnom = stride_v3_sub(stride_v3_sub(bfull, bpay), bcorr);
    stride_vec3 b = stride_v3_add(stride_v3_add(bpay, bcorr), stride_v3_scale(bnom, wn));
    bal->b[0] = b.x; bal->b[1] = b.y; bal->b[2] = b.z;
    bal->settle_err = 0.0f;
    if (!active || !isfinite(b.x) || !isfinite(b.y) || !isfinite(b.z)) {
        /* let go smoothly: a correction dropped at once would jump the pose */
        if (dt != bal->decay_dt) {
            bal->decay_dt = dt;
            bal->decay = expf(-dt / 0.2f);
        }
        const float d = bal->decay;
        for (int i = 0; i < 3; i++) bal->pelvis[i] *= d, bal->b_filt[i] = 0.0f;
        for (int i = 0; i < 2; i++) bal->torso[i] *= d;
        smooth(bal, dt);
        return;
    }
    /* low-pass b: its time constant must exceed alpha z_com / g (see the header) */
    float tf = stride_maxf(FILTER_MIN, 2.0f * alpha * bal->com_height / STRIDE_GRAVITY);
    float a = dt / (tf + dt);
    for (int i = 0; i < 3; i++) bal->b_filt[i] += a * (bal->b[i] - bal->b_filt[i]);
    /* b = r x F about the planned ZMP: the ZMP the motion needs lies at (-b_y, b_x) / F_z from
     * it; the centre of mass must move the opposite way, i.e. along b rotated 90 degrees
     * clockwise, b' = (b_y, -b_x) */
    float fz = stride_maxf(dyn->ground.f.z, 0.2f * dyn->total_mass * STRIDE_GRAVITY);
    if (!(fz > 0.0f)) {
        smooth(bal, dt);
        return;
    }
    float ex = -bal->b_filt[1] / fz, ey = bal->b_filt[0] / fz;   /* ZMP error, world */
    /* a spike (an impact, a jump of the pose) must not throw the correction: no error
     * larger than the sole counts */
    ex = clampf(ex, -bal->err_lim, bal->err_lim);
    ey = clampf(ey, -bal->err_lim, bal->err_lim);
    float hx = c * ex + s * ey, hy = -s * ex + c * ey;            /* heading frame */
    bal->zmp_err[0] = hx;
    bal->zmp_err[1] = hy;
    float rx = -bal->b[1] / fz, ry = bal->b[0] / fz;
    bal->settle_err = stride_maxf(stride_maxf(fabsf(hx), fabsf(hy)), stride_minf(sqrtf(rx * rx + ry * ry), bal->err_lim));
    int both = out->support == STRIDE_SUPPORT_BOTH;
    float gain = both ? k->ds_gain : 1.0f;
    /* the centre of mass moves com_share of the pelvis (feet planted): ~1 here, the gait
     * measured it; the remainder of the ZMP error after the pelvis limit goes to the torso */
    float want[2] = {-hx, -hy};
    float rest[2];
    for (int i = 0; i < 2; i++) {
        float step = gain * alpha * dt * want[i] / bal->com_share;
        /* bounded speed: a correction that lurches accelerates the body, which the ZMP feels */
        float vmax = PELVIS_SPEED * bal->lim[1] * dt;
        step = clampf(step, -vmax, vmax);
        float p = bal->pelvis[i] + step;
        float pc = clampf(p, -bal->lim[i], bal->lim[i]);
        bal->pelvis[i] = pc;
        /* share of this tick's request the limit cut off */
        float cut = fabsf(step) > 1e-9f ? clampf((p - pc) / step, 0.0f, 1.0f) : 0.0f;
        rest[i] = want[i] * cut;
    }
    /* torso gain over the step: smallest at heel strike (a bend then would spike the waist
     * torque), largest mid-step */
    float sp = stride_sinf(3.14159265f * out->phase);
    float bphase = 0.2f + 0.8f * sp * sp;
    float bg = gain * beta * bphase * dt;
    /* roll moves the centre of mass in y, pitch in x; torso_share carries the sign */
    const int axis_of[2] = {1, 0};
    for (int t = 0; t < 2; t++) {
        float share = bal->torso_share[t];
        if (bal->torso_lim[t] <= 0.0f || fabsf(share) < 1e-4f) continue;
        float r = rest[axis_of[t]];
        if (r != 0.0f) {
            float d = clampf(bg * r / share, -TORSO_SPEED * dt, TORSO_SPEED * dt);
            bal->torso[t] = clampf(bal->torso[t] + d, -bal->torso_lim[t], bal->torso_lim[t]);
        } else {
            /* not needed: straighten up at the same rate */
            bal->torso[t] *= 1.0f - stride_minf(1.0f, TORSO_RELAX * dt);
        }
    }
    smooth(bal, dt);
}


void stride_balance_apply(const stride_balance *bal, float micro[STRIDE_GP_N_MICRO])
{
    micro[STRIDE_GP_PELVIS_X] += bal->applied_pelvis[0];
    micro[STRIDE_GP_PELVIS_Y] += bal->applied_pelvis[1];
    micro[STRIDE_GP_TORSO_ROLL] += bal->applied_torso[0];
    micro[STRIDE_GP_TORSO_PITCH] += bal->applied_torso[1];
}
