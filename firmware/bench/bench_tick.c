/* bench_tick: cost of the whole control tick (stride_ctl_tick) and of its stages on the
 * reference robot: it stands up, a load is declared on the torso (a backpack behind it, as
 * the load-N simulation scenarios do) so balance and comfort control do real work, then it
 * walks towards a goal far ahead and each walking tick is measured.
 *   bench_tick walk N [LOAD [X Y Z]]  N walking ticks with a load of LOAD x the robot's mass
 *                              (default 0.45) at X Y Z on the torso (m; the host bench passes
 *                              the load-N scenarios' backpack position, which it derives from
 *                              the model; default behind the reference torso's back). Every
 *                              other tick the stages are timed in
 *                              place (stride_tick_probe: link-time wrappers around the
 *                              stage functions the controller calls, on its own data); the
 *                              ticks in between are timed whole without the probe.
 *   bench_tick count N [LOAD [X Y Z]]  the same walk, probe off, each measured tick through
 *                              bench_walk_tick(): run under callgrind with
 *                              --toggle-collect=bench_walk_tick, the inclusive cost of each
 *                              stage function is its instructions over the N ticks.
 * Prints 'name value' lines. */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>

#include "stride_controller.h"
#include "stride_tick_probe.h"

static stride_model model;
static stride_params params;
static stride_controller ctl;

static uint32_t now_ns32(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint32_t)((uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec);
}

/* The measured call, kept out of line so callgrind can collect exactly these ticks. */
__attribute__((noinline)) void bench_walk_tick(void);
__attribute__((noinline)) void bench_walk_tick(void) { stride_ctl_tick(&ctl, &params); }

#define MAX_SAMPLES 50000
static uint32_t whole_ns[MAX_SAMPLES], stage_ns[STRIDE_PROBE_N][MAX_SAMPLES];
static int cmp_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

static int fail(const char *what)
{
    fprintf(stderr, "bench_tick: %s (state %u, errors 0x%x)\n", what, ctl.state, ctl.errors);
    return 1;
}

static int walk(long n, float load_share, stride_vec3 off, int timed)
{
    stride_params_init(&params, &model);
    /* walking "comfortably" (85 % of the servos' continuous strength): with the default 1 the
     * 45 % backpack stays inside the servos (worst ratio about 0.9) and comfort would idle */
    params.v[STRIDE_P_STRENGTH_SCALE] = 0.85f;
    stride_ctl_init(&ctl, &model, &params);
    stride_ctl_bus_ready(&ctl);
    if (stride_ctl_torque(&ctl, 1) != STRIDE_CTL_OK) return fail("torque refused");
    stride_ctl_tick(&ctl, &params);
    if (stride_ctl_posture(&ctl, 1) != STRIDE_CTL_OK) return fail("stand refused");
    for (int i = 0; i < 2000 && ctl.state != STRIDE_CTL_STANDING; i++) stride_ctl_tick(&ctl, &params);
    if (ctl.state != STRIDE_CTL_STANDING) return fail("never stood");
    float mass = load_share * model.total_mass;
    if (mass > 0.0f) {
        if (stride_ctl_load(&ctl, 0, 1, model.torso_body, mass, off) != STRIDE_CTL_OK) return fail("load refused");
    }
    for (int i = 0; i < 20; i++) stride_ctl_tick(&ctl, &params); /* the overload estimate sees the load */
    const stride_gait_params *gp = &ctl.gp;
    /* a goal far ahead, as the load-N scenarios walk to one: comfort control may then
     * shorten the steps (a velocity walk sets them from the speed) */
    float goal = 400.0f * gp->v[STRIDE_GP_STEP_LENGTH];
    stride_fp_status fs;
    stride_ctl_result r = stride_ctl_walk_to(&ctl, goal, 0.0f, 0.0f, &fs);
    if (r != STRIDE_CTL_OK) return fail(r == STRIDE_CTL_OVERLOADED ? "walk refused: overloaded" : "walk refused");
    while (ctl.gait.mode != STRIDE_GAIT_WALKING) stride_ctl_tick(&ctl, &params);

    stride_probe.now = now_ns32;
    double sum[STRIDE_PROBE_N] = {0}, plain = 0.0;
    uint32_t mx[STRIDE_PROBE_N] = {0};
    long probed = 0, unprobed = 0, walking = 0;
    float pel_max = 0.0f, torso_max = 0.0f, len_min = 1.0f, width_min = 1.0f, dz_max = 0.0f;
    uint32_t viol0 = ctl.violation_ticks, steps0 = ctl.out.step_index;
    for (long i = 0; walking < n && i < 4 * n; i++) {
        if (ctl.gait.mode != STRIDE_GAIT_WALKING) break;
        if (!timed) {
            bench_walk_tick();
        } else if (i % 2 == 0) {
            stride_probe.enabled = 1;
            stride_ctl_tick(&ctl, &params);
            stride_probe.enabled = 0;
            for (int s = 0; s < STRIDE_PROBE_N; s++) {
                sum[s] += stride_probe.stage[s];
                if (stride_probe.stage[s] > mx[s]) mx[s] = stride_probe.stage[s];
                if (probed < MAX_SAMPLES) stage_ns[s][probed] = stride_probe.stage[s];
            }
            probed++;
        } else {
            uint32_t t0 = now_ns32();
            stride_ctl_tick(&ctl, &params);
            uint32_t d = now_ns32() - t0;
            plain += d;
            if (unprobed < MAX_SAMPLES) whole_ns[unprobed] = d;
            unprobed++;
        }
        walking++;
        pel_max = fmaxf(pel_max, fmaxf(fabsf(ctl.bal.pelvis[0]), fabsf(ctl.bal.pelvis[1])));
        torso_max = fmaxf(torso_max, fmaxf(fabsf(ctl.bal.torso[0]), fabsf(ctl.bal.torso[1])));
        len_min = fminf(len_min, ctl.cf.len_scale);
        width_min = fminf(width_min, ctl.cf.width_scale);
        dz_max = fmaxf(dz_max, ctl.cf.dz);
        stride_gait_event e;
        while (stride_gait_pop_event(&ctl.gait, &e)) {
        }
    }
    printf("ticks %ld\nrate_hz %.0f\nload_kg %.3f\nsteps %u\nviolation_ticks %u\n", walking,
           (double)model.gait.control_rate_hz, (double)mass, ctl.out.step_index - steps0, ctl.violation_ticks - viol0);
    printf("balance_pelvis_max_m %.4f\nbalance_torso_max_rad %.4f\ncomfort_len_scale_min %.3f\n"
           "comfort_width_scale_min %.3f\ncomfort_dz_max_m %.4f\n",
           (double)pel_max, (double)torso_max, (double)len_min, (double)width_min, (double)dz_max);
    printf("state %u\nerrors %u\n", ctl.state, ctl.errors);
    /* what one clock read adds to a timed stage (each timed call carries about one) */
    uint32_t best = UINT32_MAX;
    for (int i = 0; i < 1000; i++) {
        uint32_t a = now_ns32(), b = now_ns32();
        if (b - a < best) best = b - a;
    }
    printf("clock_read_ns %u\n", best);
    if (timed && probed > 0 && unprobed > 0) {
        long k = probed < MAX_SAMPLES ? probed : MAX_SAMPLES;
        for (int s = 0; s < STRIDE_PROBE_N; s++) {
            qsort(stage_ns[s], (size_t)k, sizeof stage_ns[s][0], cmp_u32);
            const char *nm = stride_probe_stage_name[s];
            printf("ns_%s %.1f\nmedian_ns_%s %u\nmax_ns_%s %u\n", nm, sum[s] / (double)probed, nm, stage_ns[s][k / 2],
                   nm, mx[s]);
        }
        long m = unprobed < MAX_SAMPLES ? unprobed : MAX_SAMPLES;
        qsort(whole_ns, (size_t)m, sizeof whole_ns[0], cmp_u32);
        printf("ns_tick_plain %.1f\nmedian_ns_tick_plain %u\np99_ns_tick_plain %u\n", plain / (double)unprobed,
               whole_ns[m / 2], whole_ns[(m * 99) / 100]);
    }
    return walking == n ? 0 : fail("the walk ended before N ticks");
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: bench_tick walk|count N [LOAD [X Y Z]]\n");
        return 2;
    }
    stride_model_result mr = stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len);
    if (mr.status != STRIDE_MODEL_OK) {
        fprintf(stderr, "model: %s\n", stride_model_status_str(mr.status));
        return 1;
    }
    long n = strtol(argv[2], NULL, 10);
    float load = argc > 3 ? strtof(argv[3], NULL) : 0.45f;
    stride_vec3 off = {-0.105f, 0.0f, 0.08f};
    if (argc > 6) off = (stride_vec3){strtof(argv[4], NULL), strtof(argv[5], NULL), strtof(argv[6], NULL)};
    if (n <= 0 || !(load >= 0.0f && load < 5.0f) || !isfinite(off.x) || !isfinite(off.y) || !isfinite(off.z)) return 2;
    if (strcmp(argv[1], "walk") == 0) return walk(n, load, off, 1);
    if (strcmp(argv[1], "count") == 0) return walk(n, load, off, 0);
    return 2;
}
