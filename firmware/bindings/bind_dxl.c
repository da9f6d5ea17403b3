/* bind_dxl: flat C entry points for the Python binding (ctypes) of the Dynamixel codec and
 * the driver's unit conversion, so host tests can hold the firmware's own encoder, decoder
 * and conversions against the host codec. */
#include <string.h>

#include "stride_dxl.h"

size_t stride_bind_dxl_sizeof_decoder(void) { return sizeof(stride_dxl_decoder); }
size_t stride_bind_dxl_max_params(void) { return STRIDE_DXL_MAX_PARAMS; }

uint16_t stride_bind_dxl_crc16(const uint8_t *data, size_t n) { return stride_dxl_crc16(0, data, n); }

size_t stride_bind_dxl_encode(uint8_t *out, size_t cap, uint8_t id, uint8_t inst, const uint8_t *params, size_t n)
{
    return stride_dxl_encode(out, cap, id, inst, params, n);
}

void stride_bind_dxl_decoder_init(stride_dxl_decoder *d) { stride_dxl_decoder_init(d); }

size_t stride_bind_dxl_decoder_push(stride_dxl_decoder *d, const uint8_t *data, size_t n)
{
    return stride_dxl_decoder_push(d, data, n);
}

/* Next packet: returns 1 and fills id/inst/error and params (n_params), else 0. */
int stride_bind_dxl_decoder_next(stride_dxl_decoder *d, uint8_t *id, uint8_t *inst, uint8_t *error,
                                 uint8_t *params, size_t cap, size_t *n_params)
{
    static stride_dxl_packet p;
    if (!stride_dxl_decoder_next(d, &p))
        return 0;
    *id = p.id;
    *inst = p.inst;
    *error = p.error;
    *n_params = p.n_params < cap ? p.n_params : cap;
    memcpy(params, p.params, *n_params);
    return 1;
}

uint32_t stride_bind_dxl_decoder_crc_errors(const stride_dxl_decoder *d) { return d->crc_errors; }

int32_t stride_bind_dxl_joint_to_ticks(int direction, float offset, float q)
{
    stride_dxl_servo_config s;
    memset(&s, 0, sizeof s);
    s.direction = (int8_t)direction;
    s.offset = offset;
    return stride_dxl_joint_to_ticks(&s, q);
}

float stride_bind_dxl_ticks_to_joint(int direction, float offset, int32_t ticks)
{
    stride_dxl_servo_config s;
    memset(&s, 0, sizeof s);
    s.direction = (int8_t)direction;
    s.offset = offset;
    return stride_dxl_ticks_to_joint(&s, ticks);
}
