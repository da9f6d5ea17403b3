/* stride_dxl_models: what the bus driver needs to know per Dynamixel model number: the
 * control-table addresses it reads and writes, whether the model senses current (XL430
 * reports Present Load instead), its current limit and operating modes. X-series models
 * share one layout; a model with another layout makes the driver use BULK_READ. */
#ifndef STRIDE_DXL_MODELS_H
#define STRIDE_DXL_MODELS_H

#include <stdbool.h>
#include <stdint.h>

/* X-series control table (e-manual). */
enum stride_dxl_addr {
    STRIDE_DXL_ADDR_MODEL = 0, STRIDE_DXL_ADDR_ID = 7, STRIDE_DXL_ADDR_BAUD = 8,
    STRIDE_DXL_ADDR_RETURN_DELAY = 9, STRIDE_DXL_ADDR_OPERATING_MODE = 11,
    STRIDE_DXL_ADDR_CURRENT_LIMIT = 38, STRIDE_DXL_ADDR_MAX_POSITION = 48, STRIDE_DXL_ADDR_MIN_POSITION = 52,
    STRIDE_DXL_ADDR_TORQUE_ENABLE = 64, STRIDE_DXL_ADDR_STATUS_RETURN = 68,
    STRIDE_DXL_ADDR_HW_ERROR = 70, STRIDE_DXL_ADDR_POSITION_P_GAIN = 84, STRIDE_DXL_ADDR_GOAL_PWM = 100, STRIDE_DXL_ADDR_GOAL_CURRENT = 102,
    STRIDE_DXL_ADDR_GOAL_POSITION = 116, STRIDE_DXL_ADDR_PRESENT_CURRENT = 126,
    STRIDE_DXL_ADDR_PRESENT_VELOCITY = 128, STRIDE_DXL_ADDR_PRESENT_POSITION = 132
};

/* Hardware Error Status bits. */
#define STRIDE_DXL_HW_VOLTAGE 0x01u
#define STRIDE_DXL_HW_OVERHEAT 0x04u
#define STRIDE_DXL_HW_ENCODER 0x08u
#define STRIDE_DXL_HW_SHOCK 0x10u
#define STRIDE_DXL_HW_OVERLOAD 0x20u

/* Operating Mode values. */
#define STRIDE_DXL_MODE_CURRENT 0u
#define STRIDE_DXL_MODE_VELOCITY 1u
#define STRIDE_DXL_MODE_POSITION 3u
#define STRIDE_DXL_MODE_EXT_POSITION 4u
#define STRIDE_DXL_MODE_CURRENT_POSITION 5u
#define STRIDE_DXL_MODE_PWM 16u

/* Units of one count (X series). */
#define STRIDE_DXL_TICKS_PER_REV 4096
#define STRIDE_DXL_POSITION_CENTRE 2048   /* tick at which the servo angle is 0 rad */
#define STRIDE_DXL_RAD_PER_TICK (6.28318530718f / 4096.0f)
#define STRIDE_DXL_RADS_PER_VEL (0.229f * 6.28318530718f / 60.0f)
#define STRIDE_DXL_LOAD_PER_COUNT 0.001f  /* Present Load: 0.1 % of the maximum */
#define STRIDE_DXL_PWM_MAX 885            /* Goal PWM at 100 % (0.113 % a count) */

typedef struct {
    uint16_t model_number;
    const char *name;
    uint16_t feedback_addr;   /* first byte of Present Current/Load .. Present Position */
    uint8_t feedback_len;     /* 10: current/load (2), velocity (4), position (4) */
    bool has_current;         /* Present Current (else Present Load in 0.1 %) */
    float amp_per_count;      /* unit of Present/Goal Current and Current Limit, A */
    uint16_t current_limit_max; /* register maximum of Current Limit (0: no such register) */
    uint32_t mode_mask;       /* bit m set when Operating Mode m is supported */
} stride_dxl_model_info;

/* Info of a model number, or NULL when the driver does not know it. */
const stride_dxl_model_info *stride_dxl_model_find(uint16_t model_number);

#endif
