/* stride_path: walk-to, spline-path and velocity requests into footprints (see stride_path.h). */
#include "stride_path.h"
#include <math.h>
#include <string.h>

#define POSE_TOL 1e-4f   /* a foot this close to its target needs no step */

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }
static float sidesign(int f) { return f == STRIDE_LEFT ? 1.0f : -1.0f; }

stride_floor_pose stride_floor_mid(const stride_floor_pose *a, const stride_floor_pose *b)
{
    stride_floor_pose r = {0.5f * (a->x + b->x), 0.5f * (a->y + b->y),
                           stride_wrap_angle(a->yaw + 0.5f * stride_wrap_angle(b->yaw - a->yaw))};
    return r;
}

void stride_path_clear(stride_path *pl)
{
    memset(pl, 0, sizeof *pl);
    pl->mode = STRIDE_PATH_IDLE;
    pl->phase = STRIDE_PATH_PH_DONE;
}

int stride_path_active(const stride_path *pl) { return pl->mode != STRIDE_PATH_IDLE && pl->phase != STRIDE_PATH_PH_DONE; }

static int finite_pose(const stride_floor_pose *p) { return isfinite(p->x) && isfinite(p->y) && isfinite(p->yaw); }

static void table_line(stride_path *pl, const stride_floor_pose *a, float bx, float by)
{
    float dx = bx - a->x, dy = by - a->y;
    float h = stride_atan2f(dy, dx);
    pl->n_table = 2;
    pl->tx[0] = a->x; pl->ty[0] = a->y; pl->ts[0] = 0.0f; pl->th[0] = h;
    pl->tx[1] = bx; pl->ty[1] = by; pl->ts[1] = sqrtf(dx * dx + dy * dy); pl->th[1] = h;
    pl->s_total = pl->ts[1];
}

stride_fp_status stride_path_walk_to(stride_path *pl, const stride_floor_pose *start, const stride_floor_pose *goal,
                                     float step_length)
{
    if (!finite_pose(start) || !finite_pose(goal) || !isfinite(step_length)) return STRIDE_FP_BAD_NUMBER;
    stride_path_clear(pl);
    pl->mode = STRIDE_PATH_WALK_TO;
    pl->goal = *goal;
    pl->goal.yaw = stride_wrap_angle(goal->yaw);
    float dx = goal->x - start->x, dy = goal->y - start->y;
    float d = sqrtf(dx * dx + dy * dy);
    float L = stride_maxf(step_length, 1e-3f);
    float bearing = d > 1e-6f ? fabsf(stride_wrap_angle(stride_atan2f(dy, dx) - start->yaw)) : 0.0f;
    /* near goals, or sideways/backward ones not far away, are stepped to without turning */
    if (d < 1e-4f || d <= 2.0f * L || (bearing > 0.8f && d <= 4.0f * L)) {
        pl->omni = 1;
        pl->phase = STRIDE_PATH_PH_CONVERGE;
        return STRIDE_FP_OK;
    }
    table_line(pl, start, goal->x, goal->y);
    pl->phase = STRIDE_PATH_PH_TURN_IN;
    return STRIDE_FP_OK;
}

/* Catmull-Rom point and derivative of segment p1->p2 (uniform), u in [0,1]. */
static void catmull(const float *p0, const float *p1, const float *p2, const float *p3, float u, float out[2], float der[2])
{
    float u2 = u * u, u3 = u2 * u;
    for (int k = 0; k < 2; k++) {
        float a = -p0[k] + 3.0f * p1[k] - 3.0f * p2[k] + p3[k];
        float b = 2.0f * p0[k] - 5.0f * p1[k] + 4.0f * p2[k] - p3[k];
        float c = -p0[k] + p2[k];
        out[k] = 0.5f * (a * u3 + b * u2 + c * u + 2.0f * p1[k]);
        der[k] = 0.5f * (3.0f * a * u2 + 2.0f * b * u + c);
    }
}

stride_fp_status stride_path_spline(stride_path *pl, const stride_floor_pose *start, const float (*pts)[2], int n)
{
    if (!finite_pose(start) || n < 2 || n > STRIDE_PATH_MAX_POINTS) return STRIDE_FP_BAD_NUMBER;
    float P[STRIDE_PATH_MAX_POINTS + 2][2];
    int np = 0;
    float d0x = pts[0][0] - start->x, d0y = pts[0][1] - start->y;
    if (sqrtf(d0x * d0x + d0y * d0y) > 0.01f) { /* walk from where the robot is to the path */
        if (n + 1 > STRIDE_PATH_MAX_POINTS) return STRIDE_FP_BAD_NUMBER;
        P[1][0] = start->x; P[1][1] = start->y;
        np = 1;
    }
    for (int i = 0; i < n; i++) {
        if (!isfinite(pts[i][0]) || !isfinite(pts[i][1]) || fabsf(pts[i][0]) > 1e5f || fabsf(pts[i][1]) > 1e5f)
            return STRIDE_FP_BAD_NUMBER;
        P[1 + np][0] = pts[i][0];
        P[1 + np][1] = pts[i][1];
        if (np > 0 || i > 0) {
            float ex = P[1 + np][0] - P[np][0], ey = P[1 + np][1] - P[np][1];
            if (sqrtf(ex * ex + ey * ey) < 1e-3f) return STRIDE_FP_BAD_NUMBER; /* repeated point */
        }
        np++;
    }
    stride_path_clear(pl);
    /* reflected end points: a chain of collinear, evenly spaced points is then a straight line */
    P[0][0] = 2.0f * P[1][0] - P[2][0]; P[0][1] = 2.0f * P[1][1] - P[2][1];
    P[np + 1][0] = 2.0f * P[np][0] - P[np - 1][0]; P[np + 1][1] = 2.0f * P[np][1] - P[np - 1][1];
    int k = 0;
    float s = 0.0f;
    for (int seg = 0; seg < np - 1; seg++) {
        for (int j = 0; j < STRIDE_PATH_SUBSAMPLES; j++) {
            float u = (float)j / (float)STRIDE_PATH_SUBSAMPLES, xy[2], der[2];
            catmull(P[seg], P[seg + 1], P[seg + 2], P[seg + 3], u, xy, der);
            if (k > 0) s += sqrtf((xy[0] - pl->tx[k - 1]) * (xy[0] - pl->tx[k - 1]) + (xy[1] - pl->ty[k - 1]) * (xy[1] - pl->ty[k - 1]));
            pl->tx[k] = xy[0]; pl->ty[k] = xy[1]; pl->ts[k] = s; pl->th[k] = stride_atan2f(der[1], der[0]);
            k++;
        }
    }
    float xy[2], der[2];
    catmull(P[np - 2], P[np - 1], P[np], P[np + 1], 1.0f, xy, der);
    s += sqrtf((xy[0] - pl->tx[k - 1]) * (xy[0] - pl->tx[k - 1]) + (xy[1] - pl->ty[k - 1]) * (xy[1] - pl->ty[k - 1]));
    pl->tx[k] = xy[0]; pl->ty[k] = xy[1]; pl->ts[k] = s; pl->th[k] = stride_atan2f(der[1], der[0]);
    pl->n_table = k + 1;
    pl->s_total = s;
    pl->mode = STRIDE_PATH_SPLINE;
    pl->goal.x = xy[0]; pl->goal.y = xy[1]; pl->goal.yaw = pl->th[k];
    pl->phase = STRIDE_PATH_PH_TURN_IN;
    return STRIDE_FP_OK;
}

stride_fp_status stride_path_velocity(stride_path *pl, float vx, float vy, float wz)
{
    if (!isfinite(vx) || !isfinite(vy) || !isfinite(wz) || fabsf(vx) > 100.0f || fabsf(vy) > 100.0f || fabsf(wz) > 100.0f)
        return STRIDE_FP_BAD_NUMBER;
    stride_path_clear(pl);
    pl->mode = STRIDE_PATH_VELOCITY;
    pl->phase = STRIDE_PATH_PH_TRAVEL;
    pl->vx = vx; pl->vy = vy; pl->wz = wz;
    return STRIDE_FP_OK;
}

void stride_path_stop(stride_path *pl)
{
    if (pl->mode == STRIDE_PATH_VELOCITY && pl->phase != STRIDE_PATH_PH_DONE) {
        pl->stopping = 1;
        pl->phase = STRIDE_PATH_PH_CONVERGE;
    } else {
        pl->phase = STRIDE_PATH_PH_DONE;
    }
}

stride_floor_pose stride_path_curve_at(const stride_path *pl, float s)
{
    int n = pl->n_table;
    s = clampf(s, 0.0f, pl->s_total);
    int lo = 0, hi = n - 1; /* binary search: log2 of the table size, bounded */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (pl->ts[mid] <= s) lo = mid; else hi = mid;
    }
    float ds = pl->ts[hi] - pl->ts[lo];
    float t = ds > 0.0f ? (s - pl->ts[lo]) / ds : 0.0f;
    stride_floor_pose r = {pl->tx[lo] + t * (pl->tx[hi] - pl->tx[lo]), pl->ty[lo] + t * (pl->ty[hi] - pl->ty[lo]),
                           stride_wrap_angle(pl->th[lo] + t * stride_wrap_angle(pl->th[hi] - pl->th[lo]))};
    return r;
}

static stride_floor_pose side_offset(const stride_floor_pose *mid, int f, float w)
{
    stride_floor_pose off = {0.0f, sidesign(f) * 0.5f * w, 0.0f};
    return stride_floor_compose(mid, &off);
}

static int at_pose(const stride_floor_pose *a, const stride_floor_pose *b)
{
    return fabsf(a->x - b->x) < POSE_TOL && fabsf(a->y - b->y) < POSE_TOL && fabsf(stride_wrap_angle(a->yaw - b->yaw)) < POSE_TOL;
}

/* Bring the wished target of foot f into what one step from the stance foot may do:
 * turn (less when toeing in), reach forward/back, lateral width; `shrink` halves the
 * displacement from the neutral side-by-side placement. */
static stride_floor_pose clamp_step(const stride_step_limits *lim, int f, const stride_floor_pose *stance,
                                    const stride_floor_pose *want, float w, float fwd, int shrink)
{
    float sg = sidesign(f);
    stride_floor_pose rel = stride_floor_relative(stance, want);
    float open = lim->max_turn, toe_in = 0.5f * lim->max_turn;
    float yaw = sg > 0.0f ? clampf(rel.yaw, -toe_in, open) : clampf(rel.yaw, -open, toe_in);
    if (yaw != rel.yaw) { /* keep the implied mid-point, turn the foot about it */
        stride_floor_pose off = {0.0f, -sg * 0.5f * w, 0.0f};
        stride_floor_pose midp = stride_floor_compose(want, &off);
        midp.yaw = stride_wrap_angle(stance->yaw + yaw);
        stride_floor_pose moved = side_offset(&midp, f, w);
        rel = stride_floor_relative(stance, &moved);
    }
    rel.yaw = yaw;
    rel.x = clampf(rel.x, -stride_minf(lim->max_backward, 0.6f * fwd), stride_minf(lim->max_forward, fwd));
    float lat = sg * rel.y;
    float lat_hi = stride_minf(lim->max_lateral, stride_maxf(w, lim->min_lateral) + fwd);
    lat = clampf(lat, lim->min_lateral, lat_hi);
    if (shrink > 0) {
        float k = ldexpf(1.0f, -shrink);
        float wn = stride_maxf(w, lim->min_lateral);
        rel.x *= k;
        rel.yaw *= k;
        lat = wn + (lat - wn) * k;
        if (lat < lim->min_lateral) lat = lim->min_lateral;
    }
    rel.y = sg * lat;
    return stride_floor_compose(stance, &rel);
}

static void fill(stride_footprint *fp, int f, const stride_floor_pose *p)
{
    memset(fp, 0, sizeof *fp);
    fp->foot = (int8_t)f;
    fp->x = p->x;
    fp->y = p->y;
    fp->yaw = p->yaw;
}

/* One converge step toward `goal` (mid-pose, feet side by side). 0 when already there. */
static int converge(const stride_step_limits *lim, const stride_floor_pose feet[2], int last_foot, const stride_floor_pose *goal,
                    float w, float fwd, int shrink, stride_footprint *fp)
{
    stride_floor_pose tgt[2] = {side_offset(goal, STRIDE_LEFT, w), side_offset(goal, STRIDE_RIGHT, w)};
    int done[2] = {at_pose(&feet[0], &tgt[0]), at_pose(&feet[1], &tgt[1])};
    if (done[0] && done[1]) return 0;
    int f;
    if (last_foot == STRIDE_LEFT || last_foot == STRIDE_RIGHT) {
        f = 1 - last_foot;
    } else { /* first step: open toward the motion (sideways, then turning) */
        stride_floor_pose c = stride_floor_mid(&feet[0], &feet[1]);
        stride_floor_pose d = stride_floor_relative(&c, goal);
        f = fabsf(d.y) > POSE_TOL ? (d.y > 0.0f ? STRIDE_LEFT : STRIDE_RIGHT)
                                  : (fabsf(d.yaw) > POSE_TOL ? (d.yaw > 0.0f ? STRIDE_LEFT : STRIDE_RIGHT) : STRIDE_LEFT);
    }
    if (done[f]) f = 1 - f;
    stride_floor_pose t = clamp_step(lim, f, &feet[1 - f], &tgt[f], w, fwd, shrink);
    fill(fp, f, &t);
    return 1;
}

int stride_path_next(const stride_model *m, stride_path *pl, const stride_step_limits *lim, const stride_path_params *pp,
                     const stride_floor_pose feet[2], int last_foot, int shrink, stride_footprint *fp)
{
    (void)m;
    if (!stride_path_active(pl)) return 0;
    float w = stride_maxf(pp->step_width, lim->min_lateral);
    float L = stride_maxf(pp->step_length, 0.25f * lim->max_forward); /* a zero step length would never arrive */
    pl->pending_phase_end = 0;
    pl->pending_s = pl->s_stance;
    /* at most two phase changes per call: bounded */
    for (int pass = 0; pass < 3; pass++) {
        switch (pl->phase) {
        case STRIDE_PATH_PH_TURN_IN: {
            stride_floor_pose start = {pl->tx[0], pl->ty[0], pl->th[0]};
            if (converge(lim, feet, last_foot, &start, w, L, shrink, fp)) return 1;
            pl->phase = STRIDE_PATH_PH_TRAVEL;
            pl->s_stance = 0.0f;
            break;
        }
        case STRIDE_PATH_PH_TRAVEL: {
            if (pl->mode == STRIDE_PATH_VELOCITY) {
                int f = (last_foot == STRIDE_LEFT || last_foot == STRIDE_RIGHT) ? 1 - last_foot : STRIDE_LEFT;
                float sg = sidesign(f), T = pp->step_duration;
                float vx = pl->vx * T, vy = pl->vy * T, wz = pl->wz * T;
                /* the foot on the side of the motion opens by two steps' worth, the other closes */
                stride_floor_pose rel = {vx, sg * w + (sg * vy > 0.0f ? 2.0f * vy : 0.0f), sg * wz > 0.0f ? 2.0f * wz : 0.0f};
                stride_floor_pose want = stride_floor_compose(&feet[1 - f], &rel);
                stride_floor_pose t = clamp_step(lim, f, &feet[1 - f], &want, w, lim->max_forward, shrink);
                fill(fp, f, &t);
                return 1;
            }
            float rem = pl->s_total - pl->s_stance;
            if (rem <= 1e-5f) {
                pl->phase = STRIDE_PATH_PH_CONVERGE;
                break;
            }
            int f = (last_foot == STRIDE_LEFT || last_foot == STRIDE_RIGHT) ? 1 - last_foot : STRIDE_LEFT;
            const stride_floor_pose *st = &feet[1 - f];
            float n = ceilf(rem / L - 1e-3f);
            if (n < 1.0f) n = 1.0f;
            float adv = ldexpf(rem / n, -shrink);
            float s_t = pl->s_stance + adv;
            /* a sharp bend: shorter step so the turn stays within what one step can do */
            for (int h = 0; h < 8; h++) {
                stride_floor_pose c = stride_path_curve_at(pl, s_t);
                float dyaw = stride_wrap_angle(c.yaw - st->yaw);
                float allow = (sidesign(f) * dyaw >= 0.0f ? 1.0f : 0.5f) * lim->max_turn;
                if (fabsf(dyaw) <= allow) break;
                s_t = pl->s_stance + 0.5f * (s_t - pl->s_stance);
            }
            stride_floor_pose c = stride_path_curve_at(pl, s_t);
            stride_floor_pose want = side_offset(&c, f, w);
            stride_floor_pose t = clamp_step(lim, f, st, &want, w, L, 0);
            fill(fp, f, &t);
            pl->pending_s = s_t;
            return 1;
        }
        case STRIDE_PATH_PH_CONVERGE: {
            stride_floor_pose goal = pl->goal;
            if (pl->stopping) {
                int lf = (last_foot == STRIDE_LEFT || last_foot == STRIDE_RIGHT) ? last_foot : STRIDE_LEFT;
                stride_floor_pose off = {0.0f, -sidesign(lf) * 0.5f * w, 0.0f};
                goal = stride_floor_compose(&feet[lf], &off);
            }
            if (converge(lim, feet, last_foot, &goal, w, L, shrink, fp)) return 1;
            pl->phase = STRIDE_PATH_PH_DONE;
            return 0;
        }
        default:
            return 0;
        }
    }
    return 0;
}

void stride_path_commit(stride_path *pl)
{
    if (pl->phase == STRIDE_PATH_PH_TRAVEL && pl->mode != STRIDE_PATH_VELOCITY) {
        pl->s_stance = pl->pending_s;
        if (pl->s_stance >= pl->s_total - 1e-5f) pl->phase = STRIDE_PATH_PH_CONVERGE;
    }
}
