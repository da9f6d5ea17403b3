/* stride_params: parameter table, defaults and range-checked access by wire ID. */
#include "stride_params.h"

const stride_param_info stride_param_table[STRIDE_PARAM_COUNT] = {
#define STRIDE_PARAM_ROW(idx, id, name, unit, lo, hi, def) {id, name, unit, lo, hi, def},
    STRIDE_PARAM_LIST(STRIDE_PARAM_ROW)
#undef STRIDE_PARAM_ROW
};

int stride_param_index_of(uint16_t id)
{
    /* A linear scan: ~30 entries, called only when a ParamGet/Set arrives. */
    for (int i = 0; i < STRIDE_PARAM_COUNT; i++)
        if (stride_param_table[i].id == id) return i;
    return -1;
}

static float clamp_to(int i, float v)
{
    const stride_param_info *info = &stride_param_table[i];
    if (!(v >= info->min)) return info->min; /* also catches NaN */
    if (v > info->max) return info->max;
    return v;
}

void stride_params_init(stride_params *p, const stride_model *m)
{
    for (int i = 0; i < STRIDE_PARAM_COUNT; i++) p->v[i] = stride_param_table[i].def;
    if (!m) return;
    const stride_gait_defaults *g = &m->gait;
    p->v[STRIDE_P_STEP_LENGTH] = clamp_to(STRIDE_P_STEP_LENGTH, g->step_length);
    p->v[STRIDE_P_LATERAL_WIDTH] = clamp_to(STRIDE_P_LATERAL_WIDTH, g->step_width);
    p->v[STRIDE_P_STEP_DURATION] = clamp_to(STRIDE_P_STEP_DURATION, g->step_duration);
    p->v[STRIDE_P_DOUBLE_SUPPORT] = clamp_to(STRIDE_P_DOUBLE_SUPPORT, g->double_support);
    p->v[STRIDE_P_FOOT_CLEARANCE] = clamp_to(STRIDE_P_FOOT_CLEARANCE, g->foot_clearance);
    p->v[STRIDE_P_PELVIS_HEIGHT] = clamp_to(STRIDE_P_PELVIS_HEIGHT, g->pelvis_height);
    p->v[STRIDE_P_MAX_STEP_LENGTH] = clamp_to(STRIDE_P_MAX_STEP_LENGTH, g->max_step_length);
    p->v[STRIDE_P_MAX_STEP_TURN] = clamp_to(STRIDE_P_MAX_STEP_TURN, g->max_step_turn);
}

stride_param_status stride_params_set(stride_params *p, uint16_t id, float value)
{
    int i = stride_param_index_of(id);
    if (i < 0) return STRIDE_PARAM_UNKNOWN;
    const stride_param_info *info = &stride_param_table[i];
    if (!(value >= info->min && value <= info->max)) return STRIDE_PARAM_RANGE;
    p->v[i] = value;
    return STRIDE_PARAM_OK;
}

stride_param_status stride_params_get(const stride_params *p, uint16_t id, float *value)
{
    int i = stride_param_index_of(id);
    if (i < 0) return STRIDE_PARAM_UNKNOWN;
    *value = p->v[i];
    return STRIDE_PARAM_OK;
}
