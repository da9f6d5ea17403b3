/* stride_hal_clock: a free-running microsecond clock for timeouts and statistics. It wraps
 * at 2^32 us (about 71 minutes): compare times only by unsigned difference, e.g.
 * (uint32_t)(now - start) >= timeout. Provided by the port, read without blocking. */
#ifndef STRIDE_HAL_CLOCK_H
#define STRIDE_HAL_CLOCK_H

#include <stdint.h>

typedef struct {
    uint32_t (*now_us)(void *ctx);
    void *ctx;
} stride_hal_clock;

static inline uint32_t stride_clock_now(const stride_hal_clock *c) { return c->now_us(c->ctx); }

#endif
