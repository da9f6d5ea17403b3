/* stride_tick_probe: per-stage cost of stride_ctl_tick measured in place, on the controller's
 * own data, without a hook in firmware/core. The bench executable (host) and the bench
 * image (STM32F4) are linked with -Wl,--wrap=<function> for the stage entry points the
 * controller calls across translation units (the gcc options file stride_tick_probe.wrap,
 * passed as @stride_tick_probe.wrap), so those calls
 * pass through the timing wrappers of stride_tick_probe.c. The clock is the caller's:
 * nanoseconds on the host, TIM5 (one count per instruction under QEMU -icount shift=0) on
 * the board. Stages of one tick:
 *   gait      stride_gait_tick (steps, swing, leg IK)
 *   dynamics  from the end of the gait tick to the start of balance control: forward
 *             kinematics, derivatives, inverse dynamics (static and dynamic torques, ground,
 *             loads) and the strength check (the controller's analyse())
 *   balance   stride_balance_update + stride_balance_apply
 *   comfort   stride_comfort_update + stride_comfort_apply
 *   other     the rest of stride_ctl_tick (parameters, compliance compensation, state)
 *   tick      stride_ctl_tick as a whole */
#ifndef STRIDE_TICK_PROBE_H
#define STRIDE_TICK_PROBE_H

#include <stdint.h>

enum { STRIDE_PROBE_GAIT, STRIDE_PROBE_DYN, STRIDE_PROBE_BALANCE, STRIDE_PROBE_COMFORT, STRIDE_PROBE_OTHER,
       STRIDE_PROBE_TICK, STRIDE_PROBE_N };

typedef struct {
    uint32_t (*now)(void);        /* free-running counter; differences are taken modulo 2^32 */
    int enabled;                  /* 0: the wrappers only forward the calls */
    uint32_t stage[STRIDE_PROBE_N]; /* the last finished tick, in counts of now() */
    uint32_t ticks;               /* ticks measured */
    /* within a tick */
    int in_tick, gait_done;
    uint32_t t_gait_end;
} stride_tick_probe;

extern stride_tick_probe stride_probe;
extern const char *const stride_probe_stage_name[STRIDE_PROBE_N];

#endif
