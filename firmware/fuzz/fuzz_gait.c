/* fuzz_gait: footprint and path validation (stride_footprint, stride_path, stride_gait
 * push / walk-to / follow-path / velocity) with arbitrary numbers, on the default model,
 * the generator starting from standing. Input is a program of records (op, then its
 * arguments as float32 bit patterns: NaN, infinities and huge values included):
 *   0 footprint (foot, x, y, yaw, duration, clearance)   1 walk-to (x, y, yaw)
 *   2 path (n, then n points)   3 velocity (vx, vy, wz)   4 stop   5 sit down   6 stand up
 *   7 parameter (id, value) through stride_gait_param_set   8.. (op & 0x1F) + 1 ticks
 * Properties: no out-of-bounds access or UB; a push refused leaves the queue as it was;
 * the queue never exceeds its depth; the pose written every tick is finite and every joint
 * inside its limits. */
#include "fuzz_common.h"
#include "stride_gait.h"

static stride_model model;
static stride_gait g;
static stride_gait_params gp;
static stride_gait_out out;

static void check_out(void)
{
    for (int j = 0; j < model.n_joints; j++) {
        FUZZ_CHECK(isfinite(out.q[j]));
        FUZZ_CHECK(out.q[j] >= model.joints[j].lower - 1e-4f && out.q[j] <= model.joints[j].upper + 1e-4f);
    }
    FUZZ_CHECK(g.queue.count <= STRIDE_FP_QUEUE_DEPTH);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (model.n_joints == 0 &&
        stride_model_load(&model, stride_model_default_blob, stride_model_default_blob_len).status != STRIDE_MODEL_OK)
        abort();
    stride_gait_params_default(&model, &gp);
    stride_floor_pose origin = {0.0f, 0.0f, 0.0f};
    stride_gait_init_standing(&model, &g, &gp, &origin);
    fuzz_in in = {data, size};
    uint32_t seq = 256;
    int ticks = 0;
    while (in.left && ticks < 3000) {
        uint8_t op = fz_u8(&in);
        switch (op) {
        case 0: {
            stride_footprint fp;
            memset(&fp, 0, sizeof fp);
            fp.seq = fz_u8(&in);
            fp.foot = (int8_t)fz_u8(&in);
            fp.x = fz_f32(&in);
            fp.y = fz_f32(&in);
            fp.yaw = fz_f32(&in);
            fp.duration = fz_f32(&in);
            fp.clearance = fz_f32(&in);
            uint16_t before = g.queue.count;
            stride_fp_status s = stride_gait_push(&model, &g, &gp, &fp);
            FUZZ_CHECK(s == STRIDE_FP_OK ? g.queue.count == before + 1 : g.queue.count == before);
            break;
        }
        case 1: {
            stride_floor_pose goal = {fz_f32(&in), fz_f32(&in), fz_f32(&in)};
            (void)stride_gait_walk_to(&model, &g, &gp, &goal, seq += 256);
            break;
        }
        case 2: {
            static float pts[STRIDE_PATH_MAX_POINTS + 4][2];
            int n = fz_u8(&in) % (STRIDE_PATH_MAX_POINTS + 4);
            for (int i = 0; i < n; i++) {
                pts[i][0] = fz_f32(&in);
                pts[i][1] = fz_f32(&in);
            }
            (void)stride_gait_follow_path(&model, &g, &gp, (const float (*)[2])pts, n, seq += 256);
            break;
        }
        case 3: {
            float vx = fz_f32(&in), vy = fz_f32(&in), wz = fz_f32(&in);
            (void)stride_gait_walk_velocity(&model, &g, &gp, vx, vy, wz, seq += 256);
            break;
        }
        case 4: stride_gait_stop(&g); break;
        case 5: (void)stride_gait_sit_down(&model, &g); break;
        case 6: (void)stride_gait_stand_up(&model, &g, &gp); break;
        case 7: {
            int id = fz_u8(&in) % (STRIDE_GP_COUNT + 2);
            (void)stride_gait_param_set(&model, &gp, id, fz_f32(&in));
            break;
        }
        default:
            for (int k = 0; k <= (op & 0x1F); k++, ticks++) {
                stride_gait_tick(&model, &g, &gp, &out);
                check_out();
                stride_gait_event ev;
                while (stride_gait_pop_event(&g, &ev)) {
                }
            }
            break;
        }
    }
    return 0;
}
