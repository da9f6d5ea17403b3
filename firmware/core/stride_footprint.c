/* stride_footprint: footprint queue and geometric step checks (see stride_footprint.h). */
#include "stride_footprint.h"
#include <math.h>
#include <string.h>

static const float PI_F = 3.14159265358979f;

const char *stride_fp_status_str(stride_fp_status s)
{
    switch (s) {
    case STRIDE_FP_OK: return "ok";
    case STRIDE_FP_QUEUE_FULL: return "footprint queue full";
    case STRIDE_FP_BAD_NUMBER: return "invalid number, foot, duration or clearance";
    case STRIDE_FP_TOO_FAR: return "too far for one step (length, lateral reach or turn)";
    case STRIDE_FP_CROSSING: return "crosses over the stance foot";
    case STRIDE_FP_COLLISION: return "the feet would collide";
    case STRIDE_FP_UNREACHABLE: return "a pose along the step is out of the leg's reach";
    case STRIDE_FP_LIMITS: return "a pose along the step needs a joint beyond its limit";
    case STRIDE_FP_NOT_WALKING: return "not standing or walking";
    case STRIDE_FP_CANCELLED: return "cancelled by a stop";
    }
    return "unknown footprint status";
}

const char *stride_fp_status_name(stride_fp_status s)
{
    switch (s) {
    case STRIDE_FP_OK: return "ok";
    case STRIDE_FP_QUEUE_FULL: return "queue_full";
    case STRIDE_FP_BAD_NUMBER: return "bad_number";
    case STRIDE_FP_TOO_FAR: return "too_far";
    case STRIDE_FP_CROSSING: return "crossing";
    case STRIDE_FP_COLLISION: return "collision";
    case STRIDE_FP_UNREACHABLE: return "unreachable";
    case STRIDE_FP_LIMITS: return "joint_limits";
    case STRIDE_FP_NOT_WALKING: return "not_walking";
    case STRIDE_FP_CANCELLED: return "cancelled";
    }
    return "unknown";
}

void stride_fp_queue_clear(stride_fp_queue *q)
{
    q->head = 0;
    q->count = 0;
}

stride_fp_status stride_fp_queue_push(stride_fp_queue *q, const stride_footprint *fp)
{
    if (q->count >= STRIDE_FP_QUEUE_DEPTH) return STRIDE_FP_QUEUE_FULL;
    q->item[(q->head + q->count) % STRIDE_FP_QUEUE_DEPTH] = *fp;
    q->count++;
    return STRIDE_FP_OK;
}

const stride_footprint *stride_fp_queue_peek(const stride_fp_queue *q, int i)
{
    if (i < 0 || i >= q->count) return NULL;
    return &q->item[(q->head + i) % STRIDE_FP_QUEUE_DEPTH];
}

int stride_fp_queue_pop(stride_fp_queue *q, stride_footprint *out)
{
    if (q->count == 0) return 0;
    if (out) *out = q->item[q->head];
    q->head = (uint16_t)((q->head + 1) % STRIDE_FP_QUEUE_DEPTH);
    q->count--;
    return 1;
}

int stride_fp_queue_free(const stride_fp_queue *q) { return STRIDE_FP_QUEUE_DEPTH - q->count; }

float stride_wrap_angle(float a)
{
    /* bounded: callers pass sums of a few wrapped angles */
    if (!isfinite(a)) return a;
    a = fmodf(a + PI_F, 2.0f * PI_F);
    if (a < 0.0f) a += 2.0f * PI_F;
    return a - PI_F;
}

stride_floor_pose stride_floor_relative(const stride_floor_pose *ref, const stride_floor_pose *p)
{
    float c, s;
    stride_sincosf(ref->yaw, &s, &c);
    float dx = p->x - ref->x, dy = p->y - ref->y;
    stride_floor_pose r = {c * dx + s * dy, -s * dx + c * dy, stride_wrap_angle(p->yaw - ref->yaw)};
    return r;
}

stride_floor_pose stride_floor_compose(const stride_floor_pose *ref, const stride_floor_pose *rel)
{
    float c, s;
    stride_sincosf(ref->yaw, &s, &c);
    stride_floor_pose r = {ref->x + c * rel->x - s * rel->y, ref->y + s * rel->x + c * rel->y,
                           stride_wrap_angle(ref->yaw + rel->yaw)};
    return r;
}

static float max_sole_width(const stride_model *m)
{
    return stride_maxf(m->sole[0].width, m->sole[1].width);
}

void stride_step_limits_from_model(const stride_model *m, stride_step_limits *lim)
{
    const stride_gait_defaults *g = &m->gait;
    lim->margin = 0.1f * max_sole_width(m);
    lim->max_forward = g->max_step_length;
    lim->max_backward = 0.6f * g->max_step_length;
    lim->min_lateral = max_sole_width(m) + lim->margin;
    lim->max_lateral = stride_maxf(g->step_width, lim->min_lateral) + 0.6f * g->max_step_length;
    lim->max_turn = g->max_step_turn;
}

/* Separating-axis test of two rectangles on the floor. */
int stride_soles_overlap(const stride_model *m, const stride_floor_pose *a, const stride_floor_pose *b, float margin)
{
    /* both soles use their own side's size; which side is which does not change the answer much,
     * so take the larger of the two for both (conservative) */
    float hl = 0.5f * stride_maxf(m->sole[0].length, m->sole[1].length) + 0.5f * margin;
    float hw = 0.5f * max_sole_width(m) + 0.5f * margin;
    float ax[2][2] = {{stride_cosf(a->yaw), stride_sinf(a->yaw)}, {-stride_sinf(a->yaw), stride_cosf(a->yaw)}};
    float bx[2][2] = {{stride_cosf(b->yaw), stride_sinf(b->yaw)}, {-stride_sinf(b->yaw), stride_cosf(b->yaw)}};
    float d[2] = {b->x - a->x, b->y - a->y};
    const float (*axes[4])[2] = {&ax[0], &ax[1], &bx[0], &bx[1]};
    for (int k = 0; k < 4; k++) {
        const float *n = *axes[k];
        float dist = fabsf(d[0] * n[0] + d[1] * n[1]);
        float ra = hl * fabsf(ax[0][0] * n[0] + ax[0][1] * n[1]) + hw * fabsf(ax[1][0] * n[0] + ax[1][1] * n[1]);
        float rb = hl * fabsf(bx[0][0] * n[0] + bx[0][1] * n[1]) + hw * fabsf(bx[1][0] * n[0] + bx[1][1] * n[1]);
        if (dist > ra + rb) return 0;
    }
    return 1;
}

static int finite_pose(const stride_floor_pose *p)
{
    return isfinite(p->x) && isfinite(p->y) && isfinite(p->yaw);
}

#define PATH_SAMPLES 4

stride_fp_status stride_footprint_check(const stride_model *m, const stride_step_limits *lim, int side,
                                        const stride_floor_pose *stance, const stride_floor_pose *from,
                                        const stride_floor_pose *to)
{
    if (side != STRIDE_LEFT && side != STRIDE_RIGHT) return STRIDE_FP_BAD_NUMBER;
    if (!finite_pose(to) || !finite_pose(stance) || !finite_pose(from)) return STRIDE_FP_BAD_NUMBER;
    if (fabsf(to->x) > 1e6f || fabsf(to->y) > 1e6f) return STRIDE_FP_BAD_NUMBER;
    stride_floor_pose rel = stride_floor_relative(stance, to);
    float lateral = side == STRIDE_LEFT ? rel.y : -rel.y; /* > 0: on its own side */
    if (lateral < 0.0f) return STRIDE_FP_CROSSING;
    if (rel.x > lim->max_forward + 1e-5f || rel.x < -lim->max_backward - 1e-5f ||
        lateral > lim->max_lateral + 1e-5f || fabsf(rel.yaw) > lim->max_turn + 1e-5f)
        return STRIDE_FP_TOO_FAR;
    if (stride_soles_overlap(m, stance, to, lim->margin)) return STRIDE_FP_COLLISION;
    /* the swing foot follows the straight (x, y, yaw) line from `from` to `to` */
    float dyaw = stride_wrap_angle(to->yaw - from->yaw);
    for (int i = 1; i < PATH_SAMPLES; i++) {
        float s = (float)i / (float)PATH_SAMPLES;
        stride_floor_pose p = {from->x + s * (to->x - from->x), from->y + s * (to->y - from->y), from->yaw + s * dyaw};
        stride_floor_pose pr = stride_floor_relative(stance, &p);
        float lat = side == STRIDE_LEFT ? pr.y : -pr.y;
        if (lat < 0.0f) return STRIDE_FP_CROSSING;
        /* in the air the sole may pass closer than on the floor, but never overlap */
        if (stride_soles_overlap(m, stance, &p, 0.0f)) return STRIDE_FP_COLLISION;
    }
    return STRIDE_FP_OK;
}
