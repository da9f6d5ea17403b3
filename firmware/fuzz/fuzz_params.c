/* fuzz_params: the parameter setter as the host reaches it: ParamSet / ParamGet frames
 * (any ID, any float32 bit pattern) into the link endpoint, range-checked by the table
 * (stride_params) and by the robot's own ranges (stride_ctl_param_ok), applied by the
 * controller (stride_ctl_params) while it walks. Input: records of 7 bytes (op, id LE,
 * value LE): op bit 0 = get instead of set, op bits 1-7 = ticks to run after it.
 * Properties: an Ack OK only for a value inside the table's and the robot's range, a
 * refusal changes nothing; every table value stays finite and in range; the gait's
 * parameters stay inside the model's ranges; joint targets stay finite and inside limits. */
#include "fuzz_common.h"
#include "stride_controller.h"
#include "stride_link.h"
#include "stride_link_msgs.h"

static stride_model model;
static stride_params params;
static stride_controller ctl;
static stride_link link;

static int param_check(void *ctx, int index, float value)
{
    return stride_ctl_param_ok((const stride_controller *)ctx, index, value);
}

static void check_state(void)
{
    for (int i = 0; i < STRIDE_PARAM_COUNT; i++) {
        float v = params.v[i];
        FUZZ_CHECK(isfinite(v) && v >= stride_param_table[i].min && v <= stride_param_table[i].max);
    }
    for (int k = 0; k < STRIDE_GP_COUNT; k++) {
        float lo, hi;
        stride_gait_param_range(&model, k, &lo, &hi);
        FUZZ_CHECK(isfinite(ctl.gp.v[k]) && ctl.gp.v[k] >= lo && ctl.gp.v[k] <= hi);
    }
    for (int j = 0; j < model.n_joints; j++) {
        float q = ctl.q_target[j];
        FUZZ_CHECK(isfinite(q) && q >= model.joints[j].lower && q <= model.joints[j].upper);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (model.n_joints == 0 &&
        stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len).status != STRIDE_MODEL_OK)
        abort();
    stride_params_init(&params, &model);
    stride_ctl_init(&ctl, &model, &params);
    stride_link_init(&link, 1, &params, (uint8_t)model.n_joints, (uint8_t)model.n_bodies);
    link.param_check = param_check;
    link.param_ctx = &ctl;
    stride_ctl_bus_ready(&ctl);
    (void)stride_ctl_torque(&ctl, 1);
    stride_floor_pose origin = {0.0f, 0.0f, 0.0f};
    stride_gait_init_standing(&model, &ctl.gait, &ctl.gp, &origin);
    stride_fp_status fs;
    (void)stride_ctl_velocity(&ctl, 0.1f, 0.0f, 0.1f, &fs);
    fuzz_in in = {data, size};
    uint8_t seq = 0;
    int ticks = 0;
    while (in.left && ticks < 1000) {
        uint8_t op = fz_u8(&in);
        int get = op & 1;
        struct stride_link_msgs_param_set_t m = {.seq = ++seq, .id = fz_u16(&in), .value = fz_f32(&in)};
        stride_params before = params;
        stride_can_frame f = {.id = (uint16_t)(((get ? STRIDE_MSG_PARAM_GET : STRIDE_MSG_PARAM_SET) << 4) | 1u)};
        f.dlc = (uint8_t)(get ? STRIDE_LINK_MSGS_PARAM_GET_LENGTH : STRIDE_LINK_MSGS_PARAM_SET_LENGTH);
        FUZZ_CHECK(stride_link_msgs_param_set_pack(f.data, &m, sizeof f.data) >= 0);
        stride_link_rx_frame(&link, &f, 0);
        /* the endpoint answers a ParamSet / ParamGet itself, at once: find its Ack */
        int acks = 0, ok = 0;
        stride_can_frame t;
        while (stride_link_tx_pop(&link, &t)) {
            if ((t.id >> 4) != STRIDE_MSG_ACK) continue;
            struct stride_link_msgs_ack_t a;
            FUZZ_CHECK(stride_link_msgs_ack_unpack(&a, t.data, t.dlc) == 0);
            FUZZ_CHECK(a.seq == seq);
            acks++;
            ok = a.result == STRIDE_RESULT_OK;
        }
        FUZZ_CHECK(acks == 1);
        int idx = stride_param_index_of(m.id);
        if (get || !ok) {
            FUZZ_CHECK(!memcmp(&before, &params, sizeof params));
        } else {
            FUZZ_CHECK(idx >= 0 && params.v[idx] == m.value && stride_ctl_param_ok(&ctl, idx, m.value));
        }
        for (int k = 0; k < (op >> 1); k++, ticks++) {
            stride_ctl_tick(&ctl, &params);
            stride_gait_event ev;
            while (stride_gait_pop_event(&ctl.gait, &ev)) {
            }
            check_state();
        }
    }
    return 0;
}
