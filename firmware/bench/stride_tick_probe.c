/* stride_tick_probe: the timing wrappers (see the header). Each __wrap_X is what the
 * controller's call to X reaches when linked with -Wl,--wrap=X; __real_X is the original. */
#include "stride_tick_probe.h"
#include <string.h>
#include "stride_controller.h"

stride_tick_probe stride_probe;
const char *const stride_probe_stage_name[STRIDE_PROBE_N] = {"gait", "dynamics", "balance", "comfort", "other", "tick"};

/* Each wrapper has the type of the function it wraps, checked against the header's prototype:
 * the linker alone would let a changed signature through, arguments in the wrong registers. */
#define SAME_TYPE(fn, type) _Static_assert(_Generic(&fn, type *: 1, default: 0), #fn " changed: update its wrapper")
typedef void ctl_tick_fn(stride_controller *c, const stride_params *p);
typedef void gait_tick_fn(const stride_model *m, stride_gait *g, const stride_gait_params *p, stride_gait_out *out);
typedef void balance_update_fn(const stride_model *m, stride_balance *bal, const stride_balance_gains *k,
                               const stride_kin *kin, const stride_payload *pl, const stride_dyn *dyn,
                               const stride_gait_out *out, float dt, int active);
typedef void balance_apply_fn(const stride_balance *bal, float micro[STRIDE_GP_N_MICRO]);
typedef int comfort_update_fn(stride_comfort *cf, const stride_comfort_gains *k, const stride_gait_out *out,
                              int n_sagittal, int n_lateral, int hip_roll_sides, float worst, float last_sway,
                              const stride_gait_params *user);
typedef void comfort_apply_fn(const stride_model *m, const stride_comfort *cf, const stride_gait_params *user,
                              stride_gait_params *run);
SAME_TYPE(stride_ctl_tick, ctl_tick_fn);
SAME_TYPE(stride_gait_tick, gait_tick_fn);
SAME_TYPE(stride_balance_update, balance_update_fn);
SAME_TYPE(stride_balance_apply, balance_apply_fn);
SAME_TYPE(stride_comfort_update, comfort_update_fn);
SAME_TYPE(stride_comfort_apply, comfort_apply_fn);
ctl_tick_fn __real_stride_ctl_tick, __wrap_stride_ctl_tick;
gait_tick_fn __real_stride_gait_tick, __wrap_stride_gait_tick;
balance_update_fn __real_stride_balance_update, __wrap_stride_balance_update;
balance_apply_fn __real_stride_balance_apply, __wrap_stride_balance_apply;
comfort_update_fn __real_stride_comfort_update, __wrap_stride_comfort_update;
comfort_apply_fn __real_stride_comfort_apply, __wrap_stride_comfort_apply;

static uint32_t acc[STRIDE_PROBE_N];

/* The clock. A port with an inline counter read names it (STRIDE_PROBE_CLOCK, with its
 * header force-included, in its bench build), and each reading is a load or two. Through
 * the now() pointer a reading is a call, and the wrappers' own readings count inside the
 * tick they measure: about 80 instructions a tick more on the board. */
#ifdef STRIDE_PROBE_CLOCK
#define NOW() STRIDE_PROBE_CLOCK()
#else
#define NOW() stride_probe.now()
#endif

static int active(void) { return stride_probe.enabled && stride_probe.in_tick; }

void __wrap_stride_ctl_tick(stride_controller *c, const stride_params *p)
{
    if (!stride_probe.enabled) {
        __real_stride_ctl_tick(c, p);
        return;
    }
    memset(acc, 0, sizeof acc);
    stride_probe.in_tick = 1;
    stride_probe.gait_done = 0;
    uint32_t t0 = NOW();
    __real_stride_ctl_tick(c, p);
    uint32_t whole = NOW() - t0;
    stride_probe.in_tick = 0;
    acc[STRIDE_PROBE_TICK] = whole;
    uint32_t parts = acc[STRIDE_PROBE_GAIT] + acc[STRIDE_PROBE_DYN] + acc[STRIDE_PROBE_BALANCE] + acc[STRIDE_PROBE_COMFORT];
    acc[STRIDE_PROBE_OTHER] = whole > parts ? whole - parts : 0u;
    memcpy(stride_probe.stage, acc, sizeof acc);
    stride_probe.ticks++;
}

void __wrap_stride_gait_tick(const stride_model *m, stride_gait *g, const stride_gait_params *p, stride_gait_out *out)
{
    if (!active()) {
        __real_stride_gait_tick(m, g, p, out);
        return;
    }
    uint32_t t0 = NOW();
    __real_stride_gait_tick(m, g, p, out);
    uint32_t t1 = NOW();
    acc[STRIDE_PROBE_GAIT] += t1 - t0;
    stride_probe.t_gait_end = t1;
    stride_probe.gait_done = 1;
}

void __wrap_stride_balance_update(const stride_model *m, stride_balance *bal, const stride_balance_gains *k,
                                  const stride_kin *kin, const stride_payload *pl, const stride_dyn *dyn,
                                  const stride_gait_out *out, float dt, int on)
{
    if (!active()) {
        __real_stride_balance_update(m, bal, k, kin, pl, dyn, out, dt, on);
        return;
    }
    uint32_t t0 = NOW();
    if (stride_probe.gait_done) {
        /* the span since the gait tick returned: the controller's analyse() */
        acc[STRIDE_PROBE_DYN] += t0 - stride_probe.t_gait_end;
        stride_probe.gait_done = 0;
    }
    __real_stride_balance_update(m, bal, k, kin, pl, dyn, out, dt, on);
    acc[STRIDE_PROBE_BALANCE] += NOW() - t0;
}

void __wrap_stride_balance_apply(const stride_balance *bal, float micro[STRIDE_GP_N_MICRO])
{
    if (!active()) {
        __real_stride_balance_apply(bal, micro);
        return;
    }
    uint32_t t0 = NOW();
    __real_stride_balance_apply(bal, micro);
    acc[STRIDE_PROBE_BALANCE] += NOW() - t0;
}

int __wrap_stride_comfort_update(stride_comfort *cf, const stride_comfort_gains *k, const stride_gait_out *out,
                                 int n_sagittal, int n_lateral, int hip_roll_sides, float worst, float last_sway,
                                 const stride_gait_params *user)
{
    if (!active()) return __real_stride_comfort_update(cf, k, out, n_sagittal, n_lateral, hip_roll_sides, worst, last_sway, user);
    uint32_t t0 = NOW();
    int r = __real_stride_comfort_update(cf, k, out, n_sagittal, n_lateral, hip_roll_sides, worst, last_sway, user);
    acc[STRIDE_PROBE_COMFORT] += NOW() - t0;
    return r;
}

void __wrap_stride_comfort_apply(const stride_model *m, const stride_comfort *cf, const stride_gait_params *user,
                                 stride_gait_params *run)
{
    if (!active()) {
        __real_stride_comfort_apply(m, cf, user, run);
        return;
    }
    uint32_t t0 = NOW();
    __real_stride_comfort_apply(m, cf, user, run);
    acc[STRIDE_PROBE_COMFORT] += NOW() - t0;
}
