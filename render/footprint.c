/* Where a brick lands on screen: its extent in world space, the pixels it
 * may cover, and what a frame needs of it (visible, transparent under the
 * transfer function, or off-screen). */
#include "trex_render.h"

#include <math.h>

void trex_brick_extent(const struct trex_volume *v, const uint32_t lo[3], const uint32_t hi[3],
                       double blo[3], double bhi[3])
{
    for (int a = 0; a < 3; a++) {
        blo[a] = lo[a];
        bhi[a] = hi[a] >= v->dims[a] ? v->dims[a] - 1.0 : hi[a];
    }
}

int trex_brick_footprint(const struct trex_render_params *p, const uint32_t lo[3],
                         const uint32_t hi[3], int32_t fp[4])
{
    const struct trex_camera *c = p->cam;
    const struct trex_volume *v = p->vol;
    double blo[3], bhi[3];
    trex_brick_extent(v, lo, hi, blo, bhi);
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    int behind = 0, ahead = 0;
    double w[8][3]; /* the corners */
    for (int i = 0; i < 8; i++) {
        for (int a = 0; a < 3; a++)
            w[i][a] = v->origin[a] + ((i >> a) & 1 ? bhi[a] : blo[a]) * v->spacing[a];
        ahead += (w[i][0] - c->eye[0]) * c->fwd[0] + (w[i][1] - c->eye[1]) * c->fwd[1] +
                     (w[i][2] - c->eye[2]) * c->fwd[2] > 0;
    }
    if (!ahead) /* wholly behind the eye's plane: rays only go forward */
        return fp[0] = fp[1] = fp[2] = fp[3] = 0, 0;
    for (int i = 0; i < 8; i++) {
        double px, py;
        if (!trex_camera_project(c, w[i], &px, &py)) {
            behind = 1;
            break;
        }
        x0 = px < x0 ? px : x0;
        x1 = px > x1 ? px : x1;
        y0 = py < y0 ? py : y0;
        y1 = py > y1 ? py : y1;
    }
    int32_t W = (int32_t)c->width, H = (int32_t)c->height;
    if (behind) {
        /* a corner behind the eye: the brick may cover any pixel */
        fp[0] = 0, fp[1] = 0, fp[2] = W, fp[3] = H;
        return 1;
    }
    /* one pixel of margin: the footprint is only a bound */
    double fx0 = floor(x0) - 1, fy0 = floor(y0) - 1, fx1 = ceil(x1) + 2, fy1 = ceil(y1) + 2;
    fp[0] = fx0 < 0 ? 0 : fx0 > W ? W : (int32_t)fx0;
    fp[1] = fy0 < 0 ? 0 : fy0 > H ? H : (int32_t)fy0;
    fp[2] = fx1 < 0 ? 0 : fx1 > W ? W : (int32_t)fx1;
    fp[3] = fy1 < 0 ? 0 : fy1 > H ? H : (int32_t)fy1;
    return fp[2] > fp[0] && fp[3] > fp[1];
}

int trex_brick_classify(const struct trex_render_params *p, uint32_t qmin, uint32_t qmax,
                        const uint32_t lo[3], const uint32_t hi[3], int32_t fp[4])
{
    int face = 0;
    if (p->clip && p->clip->n) {
        const struct trex_volume *v = p->vol;
        const struct trex_camera *c = p->cam;
        double blo[3], bhi[3], eye[3], fwd[3];
        trex_brick_extent(v, lo, hi, blo, bhi);
        if (trex_clip_box_removed(p->clip, blo, bhi))
            return TREX_BRICK_CLIPPED;
        for (int a = 0; a < 3; a++) {
            eye[a] = (c->eye[a] - v->origin[a]) / v->spacing[a];
            fwd[a] = c->fwd[a] / v->spacing[a];
        }
        face = p->clip_face && trex_tf_table_visible(p->clip_face, qmin, qmax) &&
               trex_clip_face_in_box(p->clip, blo, bhi, eye, fwd, c->ortho > 0);
    }
    /* a projection shows one value per ray: a brick can be left out only
     * where whatever it holds is transparent together with everything it
     * could hide (mip: every code up to its largest; minip: down from its
     * smallest); the mean depends on every sample */
    int transparent;
    switch (p->q.blend) {
    case TREX_BLEND_MIP:
        transparent = qmin > qmax || !trex_tf_table_visible(p->tf, 0, qmax);
        break;
    case TREX_BLEND_MINIP:
        transparent = qmin > qmax ||
                      !trex_tf_table_visible(p->tf, qmin, p->tf->n ? p->tf->n - 1 : 0);
        break;
    case TREX_BLEND_AVERAGE:
        transparent = qmin > qmax; /* no data at all */
        break;
    default:
        transparent = !face && (p->preint ? !trex_preint_visible(p->preint, qmin, qmax)
                                          : !trex_tf_table_visible(p->tf, qmin, qmax));
    }
    if (transparent)
        return TREX_BRICK_TRANSPARENT;
    return trex_brick_footprint(p, lo, hi, fp) ? TREX_BRICK_VISIBLE : TREX_BRICK_OFFSCREEN;
}

