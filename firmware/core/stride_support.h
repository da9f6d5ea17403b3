/* stride_support: the support state (which feet carry the robot), the support polygon
 * (convex hull of the supporting soles on the floor), and the double-stance weight share
 * of each foot judged from where the centre of mass projects relative to the soles. */
#ifndef STRIDE_SUPPORT_H
#define STRIDE_SUPPORT_H

#include "stride_kinematics.h"

typedef enum {
    STRIDE_SUPPORT_NONE = 0,  /* both feet off the ground (a jump, a fall, lifted up) */
    STRIDE_SUPPORT_LEFT = 1,  /* left foot supporting, right off */
    STRIDE_SUPPORT_RIGHT = 2, /* right foot supporting, left off */
    STRIDE_SUPPORT_BOTH = 3
} stride_support;

#define STRIDE_SUPPORT_MAX_VERTS 8

typedef struct {
    int n;                                     /* vertices, counter-clockwise seen from above */
    float x[STRIDE_SUPPORT_MAX_VERTS], y[STRIDE_SUPPORT_MAX_VERTS];
} stride_polygon;

const char *stride_support_str(stride_support s);

/* Each takes a kin that stride_kin_forward filled: the soles come from kin->sole. */

/* The four sole corners of one foot in the world (x, y, z each). */
void stride_sole_corners(const stride_model *m, const stride_kin *kin, int side, stride_vec3 out[4]);

/* Horizontal distance from (x, y) to a foot's sole rectangle (0 inside). The rectangle is
 * taken in the sole's own axes, exact for a flat sole and close for a slightly tilted one. */
float stride_sole_distance(const stride_model *m, const stride_kin *kin, int side, float x, float y);

/* Weight share of each foot, share[0] + share[1] = 1 while anything supports (both 0 for
 * NONE). Single support gives 1 to the stance foot. In double support, the lever rule
 * between the sole centres: the centre of mass is projected on the floor line from the
 * right sole centre to the left one, and each foot carries the share a beam on two supports
 * there would (0 / 1 at and beyond a centre). A flat foot on a compliant floor loads close
 * to that, and so does MuJoCo's floor (docs/dynamics.md). The paper's rule, all on one foot
 * while the centre of mass is anywhere over its sole, put a stance foot's whole load on one
 * hip roll while the centre of mass crossed the last centimetre between closely set feet.
 * Continuous in the centre of mass; lifting or setting down a foot is torque-neutral when
 * the centre of mass is over the other sole's centre (a dynamic gait's lift-off is not). */
void stride_support_shares(const stride_model *m, const stride_kin *kin, stride_support s, stride_vec3 com,
                           float share[2]);

/* Convex hull of the supporting soles' corners projected on the floor (n = 0 for NONE). */
void stride_support_polygon(const stride_model *m, const stride_kin *kin, stride_support s, stride_polygon *poly);

/* Signed distance of (x, y) to the polygon edge: > 0 inside, < 0 outside (m). */
float stride_polygon_margin(const stride_polygon *poly, float x, float y);

#endif
