/* stride_support: support polygon and double-stance shares (see stride_support.h). */
#include "stride_support.h"
#include <math.h>

const char *stride_support_str(stride_support s)
{
    switch (s) {
    case STRIDE_SUPPORT_LEFT: return "left";
    case STRIDE_SUPPORT_RIGHT: return "right";
    case STRIDE_SUPPORT_BOTH: return "both";
    default: return "none";
    }
}

void stride_sole_corners(const stride_model *m, const stride_kin *kin, int side, stride_vec3 out[4])
{
    const stride_pose sp = kin->sole[side];
    const float hl = 0.5f * m->sole[side].length, hw = 0.5f * m->sole[side].width;
    const float sx[4] = {hl, -hl, -hl, hl}, sy[4] = {hw, hw, -hw, -hw};
    for (int k = 0; k < 4; k++) out[k] = stride_pose_apply(&sp, stride_v3(sx[k], sy[k], 0.0f));
}

float stride_sole_distance(const stride_model *m, const stride_kin *kin, int side, float x, float y)
{
    const stride_pose sp = kin->sole[side];
    /* the horizontal offset in sole axes (drop the vertical so height does not count) */
    const stride_vec3 d = stride_v3(x - sp.p.x, y - sp.p.y, 0.0f);
    const stride_vec3 l = stride_m3_apply_t(&sp.R, d);
    const float ex = fabsf(l.x) - 0.5f * m->sole[side].length, ey = fabsf(l.y) - 0.5f * m->sole[side].width;
    const float ox = ex > 0.0f ? ex : 0.0f, oy = ey > 0.0f ? ey : 0.0f;
    return sqrtf(ox * ox + oy * oy);
}

void stride_support_shares(const stride_model *m, const stride_kin *kin, stride_support s, stride_vec3 com,
                           float share[2])
{
    (void)m; /* the soles come from kin */
    share[0] = share[1] = 0.0f;
    if (s == STRIDE_SUPPORT_LEFT) share[0] = 1.0f;
    else if (s == STRIDE_SUPPORT_RIGHT) share[1] = 1.0f;
    else if (s == STRIDE_SUPPORT_BOTH) {
        const stride_pose sl = kin->sole[STRIDE_LEFT], sr = kin->sole[STRIDE_RIGHT];
        const float ex = sl.p.x - sr.p.x, ey = sl.p.y - sr.p.y;
        const float len2 = ex * ex + ey * ey;
        if (len2 < 1e-12f) {
            share[0] = share[1] = 0.5f;
            return;
        }
        /* the lever rule between the sole centres: where the centre of mass projects on the
         * right-to-left centre line, 0 at the right centre, 1 at the left */
        float w = ((com.x - sr.p.x) * ex + (com.y - sr.p.y) * ey) / len2;
        w = w < 0.0f ? 0.0f : (w > 1.0f ? 1.0f : w);
        share[0] = w;
        share[1] = 1.0f - w;
    }
}

static float cross2(float ox, float oy, float ax, float ay, float bx, float by)
{
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox);
}

/* One sole: its corners, counter-clockwise, already are the hull when every turn is strictly
 * to the left (a sole seen from above; not when it stands on edge). The hull below would
 * give the same points in the same order, starting from the lowest x (then y), so that is
 * where this one starts too. 0 when the corners are not such a polygon. */
static int sole_polygon(const float px[4], const float py[4], stride_polygon *poly)
{
    int first = 0;
    for (int i = 0; i < 4; i++) {
        const int a = (i + 1) & 3, b = (i + 2) & 3;
        if (!(cross2(px[i], py[i], px[a], py[a], px[b], py[b]) > 0.0f)) return 0;
        if (px[i] < px[first] || (px[i] == px[first] && py[i] < py[first])) first = i;
    }
    poly->n = 4;
    for (int i = 0; i < 4; i++) {
        poly->x[i] = px[(first + i) & 3];
        poly->y[i] = py[(first + i) & 3];
    }
    return 1;
}

void stride_support_polygon(const stride_model *m, const stride_kin *kin, stride_support s, stride_polygon *poly)
{
    float px[STRIDE_SUPPORT_MAX_VERTS], py[STRIDE_SUPPORT_MAX_VERTS];
    int n = 0;
    for (int side = 0; side < 2; side++) {
        if (!(s == STRIDE_SUPPORT_BOTH || (int)s == side + 1)) continue;
        stride_vec3 c[4];
        stride_sole_corners(m, kin, side, c);
        for (int k = 0; k < 4; k++) {
            px[n] = c[k].x;
            py[n] = c[k].y;
            n++;
        }
    }
    if (n == 4 && sole_polygon(px, py, poly)) return;
    /* Andrew's monotone chain on at most 8 points: insertion sort, then two sweeps. */
    for (int i = 1; i < n; i++) {
        const float tx = px[i], ty = py[i];
        int k = i - 1;
        while (k >= 0 && (px[k] > tx || (px[k] == tx && py[k] > ty))) {
            px[k + 1] = px[k];
            py[k + 1] = py[k];
            k--;
        }
        px[k + 1] = tx;
        py[k + 1] = ty;
    }
    float hx[2 * STRIDE_SUPPORT_MAX_VERTS], hy[2 * STRIDE_SUPPORT_MAX_VERTS];
    int h = 0;
    for (int i = 0; i < n; i++) {
        while (h >= 2 && cross2(hx[h - 2], hy[h - 2], hx[h - 1], hy[h - 1], px[i], py[i]) <= 0.0f) h--;
        hx[h] = px[i];
        hy[h] = py[i];
        h++;
    }
    for (int i = n - 2, lower = h + 1; i >= 0; i--) {
        while (h >= lower && cross2(hx[h - 2], hy[h - 2], hx[h - 1], hy[h - 1], px[i], py[i]) <= 0.0f) h--;
        hx[h] = px[i];
        hy[h] = py[i];
        h++;
    }
    poly->n = h > 1 ? h - 1 : h; /* the last point repeats the first */
    if (poly->n > STRIDE_SUPPORT_MAX_VERTS) poly->n = STRIDE_SUPPORT_MAX_VERTS;
    for (int i = 0; i < poly->n; i++) {
        poly->x[i] = hx[i];
        poly->y[i] = hy[i];
    }
}

float stride_polygon_margin(const stride_polygon *poly, float x, float y)
{
    if (poly->n < 3) return -INFINITY;
    float inside = INFINITY, outside = 0.0f;
    int out = 0;
    for (int i = 0; i < poly->n; i++) {
        const int k = (i + 1) % poly->n;
        const float ex = poly->x[k] - poly->x[i], ey = poly->y[k] - poly->y[i];
        const float len = sqrtf(ex * ex + ey * ey);
        if (len < 1e-9f) continue;
        const float d = cross2(poly->x[i], poly->y[i], poly->x[k], poly->y[k], x, y) / len; /* > 0 left of edge */
        if (d < inside) inside = d;
        if (d < 0.0f) {
            out = 1;
            /* distance to the edge segment, for the outside distance */
            float t = ((x - poly->x[i]) * ex + (y - poly->y[i]) * ey) / (len * len);
            t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
            const float dx = x - (poly->x[i] + t * ex), dy = y - (poly->y[i] + t * ey);
            const float dist = sqrtf(dx * dx + dy * dy);
            if (outside == 0.0f || dist < outside) outside = dist;
        }
    }
    return out ? -outside : inside;
}
