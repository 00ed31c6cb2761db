/* Clip planes: world to voxel coordinates, the part of a ray they keep,
 * and the tests a frame asks of a brick (wholly removed; may a cut face
 * show in it).  Every renderer decides sample membership from
 * trex_clip_ray on the ray's own numbers, the same in every brick, so no
 * two bricks both take or both miss a sample on a clip plane. */
#include "trex_render.h"

#include <math.h>

void trex_clip_to_voxel(const struct trex_clip *world, const double dir[9],
                        const struct trex_volume *v, struct trex_clip *vox)
{
    /* n . (origin + D (u * s)) > d  <=>  sum_a (D^T n)_a s_a u_a > d - n . origin */
    vox->n = world->n < TREX_CLIP_MAX ? world->n : TREX_CLIP_MAX;
    for (unsigned i = 0; i < vox->n; i++) {
        const double *w = world->plane[i];
        double m[3], len = 0, d = w[3];
        for (int a = 0; a < 3; a++) {
            m[a] = (dir[a] * w[0] + dir[3 + a] * w[1] + dir[6 + a] * w[2]) * v->spacing[a];
            len += m[a] * m[a];
            d -= w[a] * v->origin[a];
        }
        len = sqrt(len);
        for (int a = 0; a < 3; a++)
            vox->plane[i][a] = len > 0 ? m[a] / len : 0;
        vox->plane[i][3] = len > 0 ? d / len : d;
    }
}

int trex_clip_ray(const struct trex_clip *c, const double o[3], const double s[3], double *klo,
                  double *khi, int *entry)
{
    double lo = -INFINITY, hi = INFINITY;
    int in = -1;
    for (unsigned i = 0; i < c->n; i++) {
        const double *pl = c->plane[i];
        /* removed where f(k) = a + k b > 0 */
        double a = pl[0] * o[0] + pl[1] * o[1] + pl[2] * o[2] - pl[3];
        double b = pl[0] * s[0] + pl[1] * s[1] + pl[2] * s[2];
        if (b == 0) {
            if (a > 0)
                return 0;
            continue;
        }
        double k = -a / b;
        if (b > 0) {
            hi = k < hi ? k : hi;
        } else if (k > lo) {
            lo = k;
            in = (int)i;
        }
    }
    *klo = lo;
    *khi = hi;
    *entry = in;
    return lo <= hi;
}

int trex_clip_removed(const struct trex_clip *c, const double p[3])
{
    for (unsigned i = 0; i < c->n; i++) {
        const double *pl = c->plane[i];
        if (pl[0] * p[0] + pl[1] * p[1] + pl[2] * p[2] > pl[3])
            return 1;
    }
    return 0;
}

/* The least and greatest of n . p - d over the corners of [lo, hi]. */
static void box_span(const double pl[4], const double lo[3], const double hi[3], double *fmin,
                     double *fmax)
{
    double a = -pl[3], b = -pl[3];
    for (int k = 0; k < 3; k++) {
        a += pl[k] * (pl[k] > 0 ? lo[k] : hi[k]);
        b += pl[k] * (pl[k] > 0 ? hi[k] : lo[k]);
    }
    *fmin = a;
    *fmax = b;
}

int trex_clip_box_removed(const struct trex_clip *c, const double lo[3], const double hi[3])
{
    for (unsigned i = 0; i < c->n; i++) {
        double f0, f1;
        box_span(c->plane[i], lo, hi, &f0, &f1);
        if (f0 > 0)
            return 1;
    }
    return 0;
}

int trex_clip_face_in_box(const struct trex_clip *c, const double lo[3], const double hi[3],
                          const double eye[3], const double fwd[3], int ortho)
{
    for (unsigned i = 0; i < c->n; i++) {
        const double *pl = c->plane[i];
        double facing = ortho ? -(pl[0] * fwd[0] + pl[1] * fwd[1] + pl[2] * fwd[2])
                              : pl[0] * eye[0] + pl[1] * eye[1] + pl[2] * eye[2] - pl[3];
        if (!(facing > 0))
            continue; /* seen from the kept side: rays leave through it */
        double f0, f1;
        box_span(pl, lo, hi, &f0, &f1);
        if (f0 <= 0 && f1 >= 0)
            return 1;
    }
    return 0;
}
