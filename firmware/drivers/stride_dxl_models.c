/* stride_dxl_models: the table of Dynamixel models the driver knows (see header). */
#include "stride_dxl_models.h"

#include <stddef.h>

#define M(m) (1u << (m))
#define X_MODES_ALL (M(0) | M(1) | M(3) | M(4) | M(5) | M(16))

static const stride_dxl_model_info MODELS[] = {
    {1020, "xm430-w350", 126, 10, true, 0.00269f, 1193, X_MODES_ALL},
    {1030, "xm430-w210", 126, 10, true, 0.00269f, 1193, X_MODES_ALL},
    {1060, "xl430-w250", 126, 10, false, 0.0f, 0, M(1) | M(3) | M(4) | M(16)},
    {1120, "xm540-w270", 126, 10, true, 0.00269f, 2047, X_MODES_ALL},
    {1130, "xm540-w150", 126, 10, true, 0.00269f, 2047, X_MODES_ALL},
};

const stride_dxl_model_info *stride_dxl_model_find(uint16_t model_number)
{
    for (size_t i = 0; i < sizeof MODELS / sizeof MODELS[0]; i++)
        if (MODELS[i].model_number == model_number)
            return &MODELS[i];
    return NULL;
}
