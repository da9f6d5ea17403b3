/* fuzz_model: the compiled model loader (stride_model_load) on arbitrary blobs. Byte 0
 * selects the mode: even = the rest is the blob as it is (header, length and CRC checks);
 * odd = the rest is a payload the harness wraps in a valid header (magic, version, length,
 * CRC-32), so the fuzzer reaches the field validation behind the checksum. A blob that
 * loads is then used as the firmware would: parameters, controller and a standing
 * generator for a few ticks. Properties: no out-of-bounds access or UB; a refused blob
 * leaves the model zeroed; a loaded one has counts inside the compile-time maxima. */
#include "fuzz_common.h"
#include "stride_controller.h"

#define BLOB_MAX 20000u

static stride_model model;
static stride_params params;
static stride_controller ctl;
static uint8_t blob[BLOB_MAX + 16];

static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1 || size > BLOB_MAX) return 0;
    size_t len;
    if (data[0] & 1u) {
        /* copy the real header's magic and version from the built-in model */
        memcpy(blob, stride_model_default_blob, 8);
        put32(blob + 8, (uint32_t)(size - 1));
        put32(blob + 12, stride_model_crc32(data + 1, size - 1));
        memcpy(blob + 16, data + 1, size - 1);
        len = size + 15;
    } else {
        memcpy(blob, data + 1, size - 1);
        len = size - 1;
    }
    stride_model_result r = stride_model_load(&model, blob, len);
    if (r.status != STRIDE_MODEL_OK) {
        static const stride_model zero;
        FUZZ_CHECK(!memcmp(&model, &zero, sizeof model));
        FUZZ_CHECK(stride_model_status_str(r.status) != NULL);
        return 0;
    }
    FUZZ_CHECK(model.n_joints >= 12 && model.n_joints <= STRIDE_MAX_JOINTS && model.n_bodies == model.n_joints + 1);
    stride_params_init(&params, &model);
    stride_ctl_init(&ctl, &model, &params);
    stride_ctl_bus_ready(&ctl);
    (void)stride_ctl_torque(&ctl, 1);
    stride_floor_pose origin = {0.0f, 0.0f, 0.0f};
    stride_gait_init_standing(&model, &ctl.gait, &ctl.gp, &origin);
    for (int k = 0; k < 20; k++) stride_ctl_tick(&ctl, &params);
    return 0;
}
