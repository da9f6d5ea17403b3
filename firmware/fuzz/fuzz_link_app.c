/* fuzz_link_app: host link messages into the whole application without a servo bus
 * (stride_link rx -> validation -> command FIFO -> stride_app dispatch -> controller:
 * footprints, walk-to, paths, velocity, loads, forces, parameters, estop...). Input is a
 * program of records:
 *   0x00-0x3F  one CAN frame: ID (2 bytes LE), DLC, 8 data bytes (stride_link_rx_frame)
 *   0x40-0x7F  (op & 0x3F) + 1 raw serial bytes (stride_link_rx_bytes: COBS framing)
 *   0x80-0xFF  (op & 0x3F) + 1 control ticks, 5 ms each
 * Properties after every tick: every joint target is finite and inside its joint limits;
 * the command FIFO never exceeds its depth; every frame the board sends is a valid frame. */
#include "fuzz_common.h"
#include "stride_app.h"

static stride_model model;
static stride_app app;

static void drain(stride_app *a, int serial)
{
    if (serial) {
        const uint8_t *b;
        size_t n;
        while ((n = stride_link_tx_serial_peek(&a->link, &b)) > 0) {
            FUZZ_CHECK(n <= STRIDE_LINK_FRAME_MAX_ENCODED);
            stride_link_tx_serial_consume(&a->link, n);
        }
    } else {
        stride_can_frame f;
        while (stride_link_tx_pop(&a->link, &f)) FUZZ_CHECK(f.dlc <= 8 && f.id <= STRIDE_CAN_MAX_ID);
    }
}

static void check_targets(const stride_app *a)
{
    for (int j = 0; j < a->m->n_joints; j++) {
        float q = a->ctl.q_target[j];
        FUZZ_CHECK(isfinite(q));
        FUZZ_CHECK(q >= a->m->joints[j].lower && q <= a->m->joints[j].upper);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (model.n_joints == 0 &&
        stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len).status != STRIDE_MODEL_OK)
        abort();
    int bad = -1;
    stride_app_init(&app, &model, 1, NULL, NULL, 0, &bad);
    fuzz_in in = {data, size};
    uint32_t now_ms = 0;
    int ticks = 0;
    while (in.left && ticks < 1500) {
        uint8_t op = fz_u8(&in);
        if (op < 0x40) {
            stride_can_frame f;
            f.id = (uint16_t)(fz_u16(&in) & 0x7FFu);
            f.dlc = (uint8_t)(fz_u8(&in) % 9u);
            memset(f.data, 0, sizeof f.data);
            fz_bytes(&in, f.data, 8);
            stride_link_rx_frame(&app.link, &f, now_ms);
        } else if (op < 0x80) {
            uint8_t b[64];
            size_t n = fz_bytes(&in, b, (size_t)(op & 0x3Fu) + 1u);
            stride_link_rx_bytes(&app.link, b, n, now_ms);
        } else {
            for (int k = 0; k <= (op & 0x3F); k++, ticks++) {
                stride_app_tick(&app, now_ms);
                now_ms += 5;
                FUZZ_CHECK(stride_link_queue_depth(&app.link) <= STRIDE_LINK_CMD_QUEUE);
                check_targets(&app);
                drain(&app, op & 0x40);
            }
        }
    }
    return 0;
}
