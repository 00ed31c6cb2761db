/* The CPU ray caster: one brick at a time into its screen footprint.
 *
 * Samples sit at o + k * step * d for integer k >= 0, the same for every
 * brick on a ray, and a brick takes exactly the samples inside its own
 * extent (half-open towards its upper neighbours), so the bricks of a
 * volume together take every sample of the unbricked ray once: their
 * composite equals the unbricked render up to float rounding.  Sample
 * positions are computed in voxel coordinates by one formula for all
 * bricks, and membership is decided by comparing those positions, so two
 * bricks can never both take (or both miss) a sample on their face. */
#include "trex_render.h"

#include <math.h>
#include <string.h>

void trex_brick_extent(const struct trex_volume *v, const uint32_t lo[3], const uint32_t hi[3],
                       double blo[3], double bhi[3], int closed[3])
{
    for (int a = 0; a < 3; a++) {
        blo[a] = lo[a];
        closed[a] = 0;
        bhi[a] = hi[a] >= v->dims[a] ? v->dims[a] - 1.0 : hi[a];
    }
}

int trex_brick_footprint(const struct trex_render_params *p, const uint32_t lo[3],
                         const uint32_t hi[3], int32_t fp[4])
{
    const struct trex_camera *c = p->cam;
    const struct trex_volume *v = p->vol;
    double blo[3], bhi[3];
    int closed[3];
    trex_brick_extent(v, lo, hi, blo, bhi, closed);
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    int behind = 0;
    for (int i = 0; i < 8; i++) {
        double w[3];
        for (int a = 0; a < 3; a++)
            w[a] = v->origin[a] + ((i >> a) & 1 ? bhi[a] : blo[a]) * v->spacing[a];
        double px, py;
        if (!trex_camera_project(c, w, &px, &py)) {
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

static inline int inside(const double p[3], const double lo[3], const double hi[3],
                         const int closed[3])
{
    for (int a = 0; a < 3; a++)
        if (!(p[a] >= lo[a] && (p[a] < hi[a] || (closed[a] && p[a] <= hi[a]))))
            return 0;
    return 1;
}

/* The sample indices [k0, k1] of the ray ov + k * sv inside the extent;
 * returns 0 if none. */
static int sample_range(const double ov[3], const double sv[3], const double lo[3],
                        const double hi[3], const int closed[3], int64_t *k0, int64_t *k1)
{
    double kmin = 0, kmax = INFINITY;
    for (int a = 0; a < 3; a++) {
        if (sv[a] == 0) {
            if (!(ov[a] >= lo[a] && (ov[a] < hi[a] || (closed[a] && ov[a] <= hi[a]))))
                return 0;
            continue;
        }
        double t0 = (lo[a] - ov[a]) / sv[a], t1 = (hi[a] - ov[a]) / sv[a];
        if (t0 > t1) {
            double t = t0;
            t0 = t1;
            t1 = t;
        }
        kmin = t0 > kmin ? t0 : kmin;
        kmax = t1 < kmax ? t1 : kmax;
    }
    if (!(kmax >= kmin - 2) || kmax > 9e15)
        return 0;
    int64_t a = (int64_t)floor(kmin) - 1, b = (int64_t)ceil(kmax) + 1;
    if (a < 0)
        a = 0;
    double p[3];
    /* walk the ends in until they are inside: the box is convex */
    for (;; a++) {
        if (a > b)
            return 0;
        for (int i = 0; i < 3; i++)
            p[i] = ov[i] + (double)a * sv[i];
        if (inside(p, lo, hi, closed))
            break;
    }
    for (;; b--) {
        for (int i = 0; i < 3; i++)
            p[i] = ov[i] + (double)b * sv[i];
        if (inside(p, lo, hi, closed))
            break;
    }
    *k0 = a;
    *k1 = b;
    return 1;
}

#define RAY_LOOP(T)                                                                         \
    for (int64_t k = k0; k <= k1; k++) {                                                    \
        double s[3];                                                                        \
        for (int i = 0; i < 3; i++)                                                         \
            s[i] = ov[i] + (double)k * sv[i] - base[i];                                     \
        int ix = (int)s[0], iy = (int)s[1], iz = (int)s[2];                                 \
        float fx = (float)(s[0] - ix), fy = (float)(s[1] - iy), fz = (float)(s[2] - iz);   \
        const unsigned char *c0 = data + ix * sx + iy * sy + iz * sz;                       \
        float v000 = *(const T *)c0, v100 = *(const T *)(c0 + sx);                          \
        float v010 = *(const T *)(c0 + sy), v110 = *(const T *)(c0 + sx + sy);              \
        float v001 = *(const T *)(c0 + sz), v101 = *(const T *)(c0 + sx + sz);              \
        float v011 = *(const T *)(c0 + sy + sz), v111 = *(const T *)(c0 + sx + sy + sz);    \
        float a00 = v000 + fx * (v100 - v000), a10 = v010 + fx * (v110 - v010);             \
        float a01 = v001 + fx * (v101 - v001), a11 = v011 + fx * (v111 - v011);             \
        float b0 = a00 + fy * (a10 - a00), b1 = a01 + fy * (a11 - a01);                     \
        float q = b0 + fz * (b1 - b0);                                                      \
        int qi = (int)q;                                                                    \
        if (qi > nmax)                                                                      \
            qi = nmax;                                                                      \
        float fq = q - (float)qi;                                                           \
        const float *e = tab + 4 * qi;                                                      \
        float sa = e[3] + fq * (e[7] - e[3]);                                               \
        if (sa > 0) {                                                                       \
            float w = 1 - acc[3];                                                           \
            acc[0] += w * (e[0] + fq * (e[4] - e[0]));                                      \
            acc[1] += w * (e[1] + fq * (e[5] - e[1]));                                      \
            acc[2] += w * (e[2] + fq * (e[6] - e[2]));                                      \
            acc[3] += w * sa;                                                               \
            if (acc[3] >= ert) {                                                            \
                n += (uint64_t)(k - k0 + 1);                                                \
                goto done;                                                                  \
            }                                                                               \
        }                                                                                   \
    }                                                                                       \
    n += (uint64_t)(k1 - k0 + 1)

uint64_t trex_render_brick(const struct trex_render_params *p, const struct trex_brick_data *b,
                           const int32_t fp[4], float *out)
{
    const struct trex_camera *c = p->cam;
    const struct trex_volume *v = p->vol;
    double blo[3], bhi[3], base[3];
    int closed[3];
    trex_brick_extent(v, b->lo, b->hi, blo, bhi, closed);
    for (int a = 0; a < 3; a++)
        base[a] = (double)b->lo[a] - b->ghost;
    const unsigned char *data = b->data;
    const size_t sx = b->stride[0], sy = b->stride[1], sz = b->stride[2];
    const float *tab = p->tf->rgba;
    /* the table holds n entries: interpolation reads entry qi + 1 */
    const int nmax = (int)p->tf->n - 2 < 0 ? 0 : (int)p->tf->n - 2;
    const float ert = p->ert;
    uint32_t fw = (uint32_t)(fp[2] - fp[0]);
    uint64_t n = 0;
    for (int32_t y = fp[1]; y < fp[3]; y++)
        for (int32_t x = fp[0]; x < fp[2]; x++) {
            float *acc = out + 4 * ((size_t)(y - fp[1]) * fw + (uint32_t)(x - fp[0]));
            acc[0] = acc[1] = acc[2] = acc[3] = 0;
            double o[3], d[3], ov[3], sv[3];
            trex_camera_ray(c, x, y, o, d);
            for (int a = 0; a < 3; a++) {
                ov[a] = (o[a] - v->origin[a]) / v->spacing[a];
                sv[a] = p->step * d[a] / v->spacing[a];
            }
            int64_t k0, k1;
            if (!sample_range(ov, sv, blo, bhi, closed, &k0, &k1))
                continue;
            if (b->vbytes == 1) {
                RAY_LOOP(uint8_t);
            } else {
                RAY_LOOP(uint16_t);
            }
        done:;
        }
    return n;
}
