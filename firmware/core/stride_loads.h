/* stride_loads: the run-time table of loads (masses attached to links) and external forces
 * (3D forces at points of links) that the dynamics adds to the constant model. A console
 * command or the host fills it between ticks; the next dynamics tick reads it as it stands
 * (stride_dyn_bodies), so a change takes effect on the next tick. Fixed-size, no malloc. */
#ifndef STRIDE_LOADS_H
#define STRIDE_LOADS_H

#include <stdint.h>
#include "stride_model.h"

#define STRIDE_MAX_LOADS 8
#define STRIDE_MAX_FORCES 8

/* A rigid load fixed to a body: point mass (inertia all zero) or a body with inertia. */
typedef struct {
    uint8_t active;
    int8_t body;            /* body index (0 = root) */
    float mass;             /* kg, > 0 */
    stride_vec3 pos;        /* the load's centre of mass in the body frame */
    float inertia[6];       /* about the load's own centre of mass, body axes: Ixx Iyy Izz Ixy Ixz Iyz */
} stride_load;

enum stride_force_frame {
    STRIDE_FORCE_WORLD = 0, /* force vector in world axes (wind, a push, a rope) */
    STRIDE_FORCE_BODY = 1   /* force vector in the body's axes (turns with the link) */
};

typedef struct {
    uint8_t active;
    int8_t body;
    uint8_t frame;          /* enum stride_force_frame: axes of `force` */
    stride_vec3 point;      /* point of application in the body frame */
    stride_vec3 force;      /* N */
} stride_ext_force;

typedef struct {
    stride_load load[STRIDE_MAX_LOADS];
    stride_ext_force force[STRIDE_MAX_FORCES];
} stride_payload;

/* Negative results of the table functions (a slot index >= 0 means success). */
enum stride_payload_error {
    STRIDE_PAYLOAD_FULL = -1,      /* every slot in use */
    STRIDE_PAYLOAD_BAD_BODY = -2,  /* body index outside the model */
    STRIDE_PAYLOAD_BAD_VALUE = -3, /* non-finite number, mass <= 0, non-physical inertia */
    STRIDE_PAYLOAD_BAD_SLOT = -4   /* slot out of range or not in use */
};

void stride_payload_clear(stride_payload *t);
/* Attach a load; inertia may be NULL for a point mass. Returns the slot or an error. */
int stride_load_attach(stride_payload *t, const stride_model *m, int body, float mass, stride_vec3 pos,
                       const float inertia[6]);
/* Attach a solid box of the given full edge lengths (body axes) centred at pos. */
int stride_load_attach_box(stride_payload *t, const stride_model *m, int body, float mass, stride_vec3 pos,
                           stride_vec3 size);
int stride_load_detach(stride_payload *t, int slot);
/* Apply a force at a point of a body; frame is enum stride_force_frame. Returns the slot. */
int stride_force_apply(stride_payload *t, const stride_model *m, int body, stride_vec3 point, stride_vec3 force,
                       int frame);
/* Change the force vector of an applied force (same point and frame). */
int stride_force_set(stride_payload *t, int slot, stride_vec3 force);
int stride_force_remove(stride_payload *t, int slot);
const char *stride_payload_error_str(int err);

#endif
