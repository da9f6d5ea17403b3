/* stride_posix_clock: the HAL microsecond clock from CLOCK_MONOTONIC. */
#define _DEFAULT_SOURCE
#include "stride_posix_hal.h"

#include <time.h>

uint32_t stride_posix_now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint32_t)((uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u);
}

static uint32_t now_us(void *ctx)
{
    (void)ctx;
    return stride_posix_now_us();
}

stride_hal_clock stride_posix_clock_hal(void)
{
    stride_hal_clock c = {now_us, NULL};
    return c;
}
