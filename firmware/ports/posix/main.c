/* main: the POSIX firmware process. Loads the robot model (built-in or --model FILE);
 * the control loop, servo bus and host link join it as their issues land. */
#include <stdio.h>
#include <string.h>
#include "posix_model_file.h"
#include "stride_kinematics.h"

static stride_model model;

static void usage(void)
{
    fprintf(stderr, "usage: stride_fw [--model FILE] [--info]\n");
}

int main(int argc, char **argv)
{
    const char *model_path = NULL;
    int info = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--model") == 0 && i + 1 < argc) {
            model_path = argv[++i];
        } else if (strcmp(argv[i], "--info") == 0) {
            info = 1;
        } else {
            fprintf(stderr, "stride_fw: unknown argument '%s'\n", argv[i]);
            usage();
            return 2;
        }
    }
    if (stride_posix_load_model(&model, model_path) != 0) return 1;
    printf("MODEL %s joints=%d bodies=%d mass=%.3f rate=%.0f\n", model.name, model.n_joints, model.n_bodies,
           (double)model.total_mass, (double)model.gait.control_rate_hz);
    if (info) {
        for (int j = 0; j < model.n_joints; j++)
            printf("JOINT %d %s id=%d limits=[%.3f,%.3f]\n", j, model.joints[j].name, model.joints[j].servo_id,
                   (double)model.joints[j].lower, (double)model.joints[j].upper);
    }
    return 0;
}
