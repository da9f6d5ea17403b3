/* bench_gait: timing driver for the gait generator alone (no I/O in the measured loops).
 *   bench_gait ticks N   - N control ticks of a velocity walk (planning included), then
 *                          prints ns per tick (mean) and the slowest tick (step starts)
 *   bench_gait push N    - N explicit footprints checked and queued (geometry + the step
 *                          sampled through the leg IK): ns per footprint
 *   bench_gait path N    - N footprints from the path planner alone: ns per footprint
 *   bench_gait pipeline N - the same walk as `ticks`, each tick's motion then run through the
 *                          inverse dynamics (derivatives, RNEA, ground, balance): ns of each
 * Instruction counts come from running it under callgrind with two values of N. */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "stride_dynamics.h"
#include "stride_gait.h"

static stride_model model;
static stride_gait gait;

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static volatile float sink;

/* The generator counts its leg IK solves (the dominant cost): a deterministic measure of the
 * worst tick, which wall-clock time on a shared machine is not. */
#define ik_calls ((long)gait.ik_solves)
#define MAX_SAMPLES 200000
static double tick_ns[MAX_SAMPLES];

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void bench_ticks(long n)
{
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    float v = p.v[STRIDE_GP_STEP_LENGTH] / p.v[STRIDE_GP_STEP_DURATION];
    stride_gait_walk_velocity(&model, &gait, &p, 0.8f * v, 0.0f, 0.1f, 0);
    stride_gait_out out;
    double worst = 0.0, t0 = now_ns();
    long ik_max = 0, ik_total = 0;
    for (long i = 0; i < n; i++) {
        long ik0 = ik_calls;
        double a = now_ns();
        stride_gait_tick(&model, &gait, &p, &out);
        double d = now_ns() - a;
        long ik = ik_calls - ik0;
        ik_total += ik;
        if (ik > ik_max) ik_max = ik;
        if (d > worst) worst = d;
        if (i < MAX_SAMPLES) tick_ns[i] = d;
        stride_gait_event e;
        while (stride_gait_pop_event(&gait, &e)) sink += e.achieved.x;
        sink += out.q[0];
    }
    double total = now_ns() - t0;
    long m = n < MAX_SAMPLES ? n : MAX_SAMPLES;
    qsort(tick_ns, (size_t)m, sizeof(double), cmp_double);
    printf("ticks %ld\nns_per_tick %.1f\nmedian_tick_ns %.0f\np99_tick_ns %.0f\nworst_tick_ns %.0f\nsteps %u\nsync_checks %u\nik_per_tick %.2f\nik_max_per_tick %ld\n", n,
           total / (double)n, tick_ns[m / 2], tick_ns[(m * 99) / 100], worst, gait.steps_done, gait.sync_checks,
           (double)ik_total / (double)n, ik_max);
}

static void bench_push(long n)
{
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    float L = p.v[STRIDE_GP_STEP_LENGTH], w = p.v[STRIDE_GP_STEP_WIDTH];
    stride_floor_pose o = {0, 0, 0};
    double total = 0.0;
    long done = 0, k = 0, push_ik = 0, ik_sum = 0;
    while (done < n) {
        stride_gait_init_standing(&model, &gait, &p, &o);
        long ik0 = ik_calls; /* the counter lives in the generator: re-initialised each batch */
        for (k = 0; k < STRIDE_FP_QUEUE_DEPTH && done < n; k++, done++) {
            stride_footprint fp = {(uint32_t)k, STRIDE_FOOT_AUTO, L * (float)(k + 1), (k % 2 == 0 ? 0.5f : -0.5f) * w, 0, 0, 0};
            double a = now_ns();
            stride_fp_status st = stride_gait_push(&model, &gait, &p, &fp);
            total += now_ns() - a;
            push_ik++;
            if (st != STRIDE_FP_OK) {
                fprintf(stderr, "push refused: %s\n", stride_fp_status_str(st));
                exit(1);
            }
        }
        ik_sum += ik_calls - ik0;
    }
    printf("footprints %ld\nns_per_footprint_push %.1f\nik_per_push %.1f\n", n, total / (double)n,
           (double)ik_sum / (double)push_ik);
}

static void bench_path(long n)
{
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_step_limits lim;
    stride_step_limits_from_model(&model, &lim);
    stride_path_params pp = {p.v[STRIDE_GP_STEP_LENGTH], p.v[STRIDE_GP_STEP_WIDTH], p.v[STRIDE_GP_STEP_DURATION]};
    static stride_path pl;
    float pts[10][2];
    for (int i = 0; i < 10; i++) {
        pts[i][0] = 0.3f * (float)i;
        pts[i][1] = (i % 2) ? 0.2f : 0.0f;
    }
    double total = 0.0;
    long done = 0;
    while (done < n) {
        stride_floor_pose feet[2] = {{0, 0.5f * pp.step_width, 0}, {0, -0.5f * pp.step_width, 0}}, o = {0, 0, 0};
        stride_path_spline(&pl, &o, (const float(*)[2])pts, 10);
        int last = -1;
        stride_footprint fp;
        while (done < n) {
            double a = now_ns();
            int got = stride_path_next(&model, &pl, &lim, &pp, feet, last, 0, &fp);
            if (got) stride_path_commit(&pl);
            total += now_ns() - a;
            if (!got) break;
            feet[(int)fp.foot] = (stride_floor_pose){fp.x, fp.y, fp.yaw};
            last = fp.foot;
            done++;
        }
    }
    printf("footprints %ld\nns_per_footprint_path %.1f\n", n, total / (double)n);
}

static stride_dyn dyn;
static stride_kin kin;
static stride_deriv_gen deriv;

static void bench_pipeline(long n)
{
    stride_gait_params p;
    stride_gait_params_default(&model, &p);
    stride_floor_pose o = {0, 0, 0};
    stride_gait_init_standing(&model, &gait, &p, &o);
    float v = p.v[STRIDE_GP_STEP_LENGTH] / p.v[STRIDE_GP_STEP_DURATION];
    stride_gait_walk_velocity(&model, &gait, &p, 0.8f * v, 0.0f, 0.1f, 0);
    stride_dyn_init(&dyn);
    stride_deriv_gen_init(&deriv, model.n_joints, 1.0f / model.gait.control_rate_hz);
    stride_gait_out out;
    double t_gait = 0.0, t_dyn = 0.0;
    for (long i = 0; i < n; i++) {
        double a = now_ns();
        stride_gait_tick(&model, &gait, &p, &out);
        double b = now_ns();
        kin.base = out.base;
        memcpy(kin.q, out.q, sizeof kin.q);
        stride_kin_forward(&model, &kin);
        stride_deriv_gen_push(&deriv, &kin.base, kin.q, dyn.qd, dyn.qdd, &dyn.base);
        dyn.support = (stride_support)out.support;
        stride_dyn_plan_soles(&model, &kin, &dyn);
        stride_dyn_tick(&model, &kin, NULL, &dyn);
        double c = now_ns();
        t_gait += b - a;
        t_dyn += c - b;
        stride_gait_event e;
        while (stride_gait_pop_event(&gait, &e)) sink += e.achieved.x;
        sink += dyn.tau[0];
    }
    printf("ticks %ld\nns_gait %.1f\nns_dynamics %.1f\n", n, t_gait / (double)n, t_dyn / (double)n);
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: bench_gait ticks|push|path N\n");
        return 2;
    }
    stride_model_result r = stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len);
    if (r.status != STRIDE_MODEL_OK) {
        fprintf(stderr, "model: %s\n", stride_model_status_str(r.status));
        return 1;
    }
    long n = strtol(argv[2], NULL, 10);
    if (n <= 0) return 2;
    if (strcmp(argv[1], "ticks") == 0) bench_ticks(n);
    else if (strcmp(argv[1], "push") == 0) bench_push(n);
    else if (strcmp(argv[1], "path") == 0) bench_path(n);
    else if (strcmp(argv[1], "pipeline") == 0) bench_pipeline(n);
    else return 2;
    return 0;
}
