/* fuzz_link_frame: the host link's serial deframer (stride_link_frame) on arbitrary bytes.
 * Properties: no out-of-bounds access or UB; every frame it yields is valid (DLC <= 8,
 * 11-bit ID) and is counted; re-encoding it gives bytes that decode to the same frame. */
#include "fuzz_common.h"
#include "stride_link_frame.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    stride_link_deframer d;
    stride_link_deframer_init(&d);
    uint32_t yielded = 0;
    for (size_t i = 0; i < size; i++) {
        stride_can_frame f;
        if (!stride_link_deframer_push(&d, data[i], &f)) continue;
        yielded++;
        FUZZ_CHECK(f.dlc <= 8 && f.id <= STRIDE_CAN_MAX_ID);
        uint8_t enc[STRIDE_LINK_FRAME_MAX_ENCODED];
        size_t n = stride_link_frame_encode(&f, enc);
        FUZZ_CHECK(n > 2 && n <= sizeof enc);
        stride_link_deframer again;
        stride_link_deframer_init(&again);
        stride_can_frame g;
        int got = 0;
        for (size_t k = 0; k < n; k++) got += stride_link_deframer_push(&again, enc[k], &g);
        FUZZ_CHECK(got == 1 && g.id == f.id && g.dlc == f.dlc && !memcmp(g.data, f.data, f.dlc));
    }
    FUZZ_CHECK(d.frames_ok == yielded);
    return 0;
}
