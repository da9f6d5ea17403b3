/* stride_loads: the load and external-force table (see stride_loads.h). */
#include "stride_loads.h"
#include <math.h>
#include <string.h>

void stride_payload_clear(stride_payload *t) { memset(t, 0, sizeof *t); }

static int finite3(stride_vec3 v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

/* Physical inertia: finite, non-negative principal moments obeying the triangle
 * inequality. Checked on the diagonal and by the Gershgorin-free 2x2 minors, which is
 * enough to reject typos without an eigen-solver on the board. */
static int inertia_ok(const float I[6])
{
    for (int k = 0; k < 6; k++)
        if (!isfinite(I[k])) return 0;
    if (I[0] < 0.0f || I[1] < 0.0f || I[2] < 0.0f) return 0;
    if (I[0] * I[1] < I[3] * I[3] || I[0] * I[2] < I[4] * I[4] || I[1] * I[2] < I[5] * I[5]) return 0;
    const float tol = 1e-6f * (I[0] + I[1] + I[2]);
    if (I[0] > I[1] + I[2] + tol || I[1] > I[0] + I[2] + tol || I[2] > I[0] + I[1] + tol) return 0;
    return 1;
}

int stride_load_attach(stride_payload *t, const stride_model *m, int body, float mass, stride_vec3 pos,
                       const float inertia[6])
{
    if (body < 0 || body >= m->n_bodies) return STRIDE_PAYLOAD_BAD_BODY;
    if (!isfinite(mass) || mass <= 0.0f || !finite3(pos)) return STRIDE_PAYLOAD_BAD_VALUE;
    if (inertia && !inertia_ok(inertia)) return STRIDE_PAYLOAD_BAD_VALUE;
    for (int s = 0; s < STRIDE_MAX_LOADS; s++) {
        stride_load *l = &t->load[s];
        if (l->active) continue;
        memset(l, 0, sizeof *l);
        l->body = (int8_t)body;
        l->mass = mass;
        l->pos = pos;
        if (inertia) memcpy(l->inertia, inertia, sizeof l->inertia);
        l->active = 1; /* last, so a half-filled slot is never used */
        return s;
    }
    return STRIDE_PAYLOAD_FULL;
}

int stride_load_attach_box(stride_payload *t, const stride_model *m, int body, float mass, stride_vec3 pos,
                           stride_vec3 size)
{
    if (!finite3(size) || size.x < 0.0f || size.y < 0.0f || size.z < 0.0f || !isfinite(mass))
        return STRIDE_PAYLOAD_BAD_VALUE;
    const float k = mass / 12.0f;
    float I[6] = {k * (size.y * size.y + size.z * size.z), k * (size.x * size.x + size.z * size.z),
                  k * (size.x * size.x + size.y * size.y), 0.0f, 0.0f, 0.0f};
    return stride_load_attach(t, m, body, mass, pos, I);
}

int stride_load_detach(stride_payload *t, int slot)
{
    if (slot < 0 || slot >= STRIDE_MAX_LOADS || !t->load[slot].active) return STRIDE_PAYLOAD_BAD_SLOT;
    t->load[slot].active = 0;
    return slot;
}

int stride_force_apply(stride_payload *t, const stride_model *m, int body, stride_vec3 point, stride_vec3 force,
                       int frame)
{
    if (body < 0 || body >= m->n_bodies) return STRIDE_PAYLOAD_BAD_BODY;
    if (!finite3(point) || !finite3(force) || (frame != STRIDE_FORCE_WORLD && frame != STRIDE_FORCE_BODY))
        return STRIDE_PAYLOAD_BAD_VALUE;
    for (int s = 0; s < STRIDE_MAX_FORCES; s++) {
        stride_ext_force *f = &t->force[s];
        if (f->active) continue;
        f->body = (int8_t)body;
        f->frame = (uint8_t)frame;
        f->point = point;
        f->force = force;
        f->active = 1;
        return s;
    }
    return STRIDE_PAYLOAD_FULL;
}

int stride_force_set(stride_payload *t, int slot, stride_vec3 force)
{
    if (slot < 0 || slot >= STRIDE_MAX_FORCES || !t->force[slot].active) return STRIDE_PAYLOAD_BAD_SLOT;
    if (!finite3(force)) return STRIDE_PAYLOAD_BAD_VALUE;
    t->force[slot].force = force;
    return slot;
}

int stride_force_remove(stride_payload *t, int slot)
{
    if (slot < 0 || slot >= STRIDE_MAX_FORCES || !t->force[slot].active) return STRIDE_PAYLOAD_BAD_SLOT;
    t->force[slot].active = 0;
    return slot;
}

const char *stride_payload_error_str(int err)
{
    switch (err) {
    case STRIDE_PAYLOAD_FULL: return "table full";
    case STRIDE_PAYLOAD_BAD_BODY: return "no such body";
    case STRIDE_PAYLOAD_BAD_VALUE: return "bad value (non-finite, mass <= 0 or non-physical inertia)";
    case STRIDE_PAYLOAD_BAD_SLOT: return "slot not in use";
    default: return err >= 0 ? "ok" : "unknown error";
    }
}
