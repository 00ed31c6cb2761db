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
#include <stdlib.h>
#include <string.h>
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define TREX_HAVE_AVX2_PATH 1
#endif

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

int trex_brick_classify(const struct trex_render_params *p, uint32_t qmin, uint32_t qmax,
                        const uint32_t lo[3], const uint32_t hi[3], int32_t fp[4])
{
    if (p->preint ? !trex_preint_visible(p->preint, qmin, qmax)
                  : !trex_tf_table_visible(p->tf, qmin, qmax))
        return TREX_BRICK_TRANSPARENT;
    return trex_brick_footprint(p, lo, hi, fp) ? TREX_BRICK_VISIBLE : TREX_BRICK_OFFSCREEN;
}

static inline int inside(const double p[3], const double lo[3], const double hi[3])
{
    for (int a = 0; a < 3; a++)
        if (!(p[a] >= lo[a] && p[a] < hi[a]))
            return 0;
    return 1;
}

/* The sample indices [k0, k1] of the ray ov + k * sv inside the extent;
 * returns 0 if none. */
static int sample_range(const double ov[3], const double sv[3], const double lo[3],
                        const double hi[3], int64_t *k0, int64_t *k1)
{
    double kmin = 0, kmax = INFINITY;
    for (int a = 0; a < 3; a++) {
        if (sv[a] == 0) {
            if (!(ov[a] >= lo[a] && ov[a] < hi[a]))
                return 0;
            continue;
        }
        /* an estimate: the walk below makes the ends exact */
        double inv = 1 / sv[a];
        double t0 = (lo[a] - ov[a]) * inv, t1 = (hi[a] - ov[a]) * inv;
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
        if (inside(p, lo, hi))
            break;
    }
    for (;; b--) {
        for (int i = 0; i < 3; i++)
            p[i] = ov[i] + (double)b * sv[i];
        if (inside(p, lo, hi))
            break;
    }
    *k0 = a;
    *k1 = b;
    return 1;
}

uint32_t trex_cells_count(const uint32_t sdims[3], uint32_t ghost, uint32_t ncell[3])
{
    uint32_t n = 1;
    for (int a = 0; a < 3; a++) {
        uint32_t inner = sdims[a] - 2 * ghost;
        ncell[a] = (inner + TREX_CELL - 1) / TREX_CELL;
        if (!ncell[a])
            ncell[a] = 1;
        n *= ncell[a];
    }
    return n;
}

/* Separable: along y into rows per (z, cell y), then along z per (cell
 * z, cell y), both over whole x rows (vectorized), then along x per cell.
 * mn/mx: sdims[0] * nc[1] * sdims[2] each. */
#define CELLS_SEPARABLE(T)                                                                        \
    do {                                                                                          \
        const T *v = data;                                                                        \
        size_t XX = sdims[0], Y = sdims[1], Z = sdims[2];                                         \
        for (size_t z = 0; z < Z; z++)                                                            \
            for (uint32_t cy = 0; cy < nc[1]; cy++) {                                             \
                size_t y0 = ghost + (size_t)cy * TREX_CELL, y1 = y0 + TREX_CELL + 1;              \
                if (y1 > Y)                                                                       \
                    y1 = Y;                                                                       \
                uint16_t *omn = mn + (z * nc[1] + cy) * XX, *omx = mx + (z * nc[1] + cy) * XX;     \
                const T *r0 = v + (z * Y + y0) * XX;                                               \
                for (size_t x = 0; x < XX; x++)                                                    \
                    omn[x] = omx[x] = r0[x];                                                      \
                for (size_t y = y0 + 1; y < y1; y++) {                                            \
                    const T *r = v + (z * Y + y) * XX;                                             \
                    for (size_t x = 0; x < XX; x++) {                                              \
                        uint16_t q = r[x];                                                        \
                        omn[x] = q < omn[x] ? q : omn[x];                                         \
                        omx[x] = q > omx[x] ? q : omx[x];                                         \
                    }                                                                             \
                }                                                                                 \
            }                                                                                     \
    } while (0)

static void cells_minmax_direct(const void *data, const uint32_t sdims[3], uint32_t ghost,
                                uint32_t vbytes, uint16_t *minmax);

void trex_cells_minmax(const void *data, const uint32_t sdims[3], uint32_t ghost, uint32_t vbytes,
                       uint16_t *minmax)
{
    uint32_t nc[3];
    trex_cells_count(sdims, ghost, nc);
    size_t X = sdims[0], rows = (size_t)sdims[2] * nc[1];
    uint16_t *mn = malloc(2 * rows * X * sizeof *mn);
    if (!mn) {
        cells_minmax_direct(data, sdims, ghost, vbytes, minmax);
        return;
    }
    uint16_t *mx = mn + rows * X;
    if (vbytes == 1)
        CELLS_SEPARABLE(uint8_t);
    else
        CELLS_SEPARABLE(uint16_t);
    /* along z, into the first row of each cell's z range, then along x */
    for (uint32_t cz = 0; cz < nc[2]; cz++) {
        size_t z0 = ghost + (size_t)cz * TREX_CELL, z1 = z0 + TREX_CELL + 1;
        if (z1 > sdims[2])
            z1 = sdims[2];
        for (uint32_t cy = 0; cy < nc[1]; cy++) {
            /* in place in row z0: the cell before (which ends at z0) is done */
            uint16_t *bmn = mn + (z0 * nc[1] + cy) * X, *bmx = mx + (z0 * nc[1] + cy) * X;
            for (size_t z = z0 + 1; z < z1; z++) {
                const uint16_t *rmn = mn + (z * nc[1] + cy) * X, *rmx = mx + (z * nc[1] + cy) * X;
                for (size_t x = 0; x < X; x++) {
                    bmn[x] = rmn[x] < bmn[x] ? rmn[x] : bmn[x];
                    bmx[x] = rmx[x] > bmx[x] ? rmx[x] : bmx[x];
                }
            }
            for (uint32_t cx = 0; cx < nc[0]; cx++) {
                size_t x0 = ghost + (size_t)cx * TREX_CELL, x1 = x0 + TREX_CELL + 1;
                if (x1 > X)
                    x1 = X;
                uint16_t lo = 0xffff, hi = 0;
                for (size_t x = x0; x < x1; x++) {
                    lo = bmn[x] < lo ? bmn[x] : lo;
                    hi = bmx[x] > hi ? bmx[x] : hi;
                }
                size_t i = ((size_t)cz * nc[1] + cy) * nc[0] + cx;
                minmax[2 * i] = lo;
                minmax[2 * i + 1] = hi;
            }
        }
    }
    free(mn);
}

static void cells_minmax_direct(const void *data, const uint32_t sdims[3], uint32_t ghost,
                                uint32_t vbytes, uint16_t *minmax)
{
    uint32_t nc[3];
    trex_cells_count(sdims, ghost, nc);
    for (uint32_t cz = 0; cz < nc[2]; cz++)
        for (uint32_t cy = 0; cy < nc[1]; cy++)
            for (uint32_t cx = 0; cx < nc[0]; cx++) {
                uint32_t c[3] = {cx, cy, cz}, lo[3], hi[3];
                for (int a = 0; a < 3; a++) {
                    lo[a] = ghost + c[a] * TREX_CELL;
                    hi[a] = lo[a] + TREX_CELL + 1; /* interpolation reaches one more */
                    if (hi[a] > sdims[a])
                        hi[a] = sdims[a];
                }
                uint32_t mn = 0xffff, mx = 0;
                for (uint32_t z = lo[2]; z < hi[2]; z++)
                    for (uint32_t y = lo[1]; y < hi[1]; y++) {
                        size_t row = ((size_t)z * sdims[1] + y) * sdims[0];
                        for (uint32_t x = lo[0]; x < hi[0]; x++) {
                            uint32_t v = vbytes == 1 ? ((const uint8_t *)data)[row + x]
                                                     : ((const uint16_t *)data)[row + x];
                            mn = v < mn ? v : mn;
                            mx = v > mx ? v : mx;
                        }
                    }
                size_t i = ((size_t)cz * nc[1] + cy) * nc[0] + cx;
                minmax[2 * i] = (uint16_t)mn;
                minmax[2 * i + 1] = (uint16_t)mx;
            }
}

void trex_cells_classify(const uint16_t *minmax, const uint32_t ncell[3],
                         const struct trex_tf_table *t, const struct trex_preint *pre,
                         uint8_t *empty)
{
    const int nx = (int)ncell[0], ny = (int)ncell[1], nz = (int)ncell[2];
    const size_t n = (size_t)nx * ny * nz;
    for (size_t i = 0; i < n; i++)
        empty[i] = (pre ? !trex_preint_visible(pre, minmax[2 * i], minmax[2 * i + 1])
                        : !trex_tf_table_visible(t, minmax[2 * i], minmax[2 * i + 1]))
                       ? 255 : 0;
    /* Chebyshev distance to the nearest visible cell (capped at 255): a
     * forward and a backward chamfer pass over the 26-neighbourhood, with
     * every weight 1, are exact for this metric.  A sample may move d - 1
     * cells along each axis from an empty cell of distance d and still be
     * in empty cells only. */
    for (int pass = 0; pass < 2; pass++) {
        int dir = pass ? -1 : 1;
        for (int zz = 0; zz < nz; zz++)
            for (int yy = 0; yy < ny; yy++)
                for (int xx = 0; xx < nx; xx++) {
                    int x = pass ? nx - 1 - xx : xx, y = pass ? ny - 1 - yy : yy,
                        z = pass ? nz - 1 - zz : zz;
                    uint8_t *d = &empty[((size_t)z * ny + y) * nx + x];
                    if (!*d)
                        continue;
                    /* the 13 neighbours before (x, y, z) in this pass's order */
                    for (int dz = -1; dz <= 0; dz++)
                        for (int dy = -1; dy <= 1; dy++)
                            for (int dx = -1; dx <= 1; dx++) {
                                if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0)))
                                    continue;
                                int qx = x + dir * dx, qy = y + dir * dy, qz = z + dir * dz;
                                if (qx < 0 || qy < 0 || qz < 0 || qx >= nx || qy >= ny || qz >= nz)
                                    continue;
                                unsigned v = empty[((size_t)qz * ny + qy) * nx + qx] + 1u;
                                if (v < *d)
                                    *d = (uint8_t)v;
                            }
                }
    }
}

/* Everything a ray needs, set once per brick and ray. */
struct ray {
    const unsigned char *data;
    size_t sx, sy, sz;
    double base[3], ov[3], sv[3];
    double smax[3];        /* largest stored coordinate a cell may start at */
    const float *tab;      /* n + 1 entries, the last a copy (trex_tf_table) */
    float qtop;            /* n - 1, the last code of the table: samples above
                              it (a store's payload may hold any 16-bit word)
                              saturate to it, as everywhere in trex */
    float ert;
    const struct trex_preint *pre;
    float ka, kd, ks, shin;
    float gscale[3];       /* code gradient per voxel -> per world unit */
    float dir[3];          /* ray direction (world) */
    const uint8_t *empty;  /* macro-cells, or NULL */
    uint32_t ncell[3];
    double ghost;
};

/* If the sample at stored coordinate s lies in an empty macro-cell, the
 * first k after it that leaves the cell; else k itself. */
static inline int64_t skip_empty(const struct ray *r, const double s[3], int64_t k)
{
    uint32_t c[3];
    for (int a = 0; a < 3; a++) {
        double u = (s[a] - r->ghost) * (1.0 / TREX_CELL);
        c[a] = u <= 0 ? 0 : (uint32_t)u;
        if (c[a] >= r->ncell[a])
            c[a] = r->ncell[a] - 1;
    }
    if (!r->empty[((size_t)c[2] * r->ncell[1] + c[1]) * r->ncell[0] + c[0]])
        return k;
    /* the ray parameter (in samples) where it leaves the cell */
    double kexit = INFINITY;
    for (int a = 0; a < 3; a++) {
        if (r->sv[a] == 0)
            continue;
        double face = r->ghost + (double)(c[a] + (r->sv[a] > 0)) * TREX_CELL;
        double dk = (face - s[a]) / r->sv[a];
        kexit = dk < kexit ? dk : kexit;
    }
    /* samples up to kexit are in the cell (on its far face included) */
    int64_t next = k + (int64_t)floor(kexit) + 1;
    return next > k ? next : k + 1;
}

/* Trilinear interpolation at stored coordinate s; also the gradient of
 * the trilinear field (per voxel) when g != NULL. */
#define SAMPLE(T, R, S, Q, WANT_G, G)                                                               \
    do {                                                                                    \
        int ix_ = (int)(S)[0], iy_ = (int)(S)[1], iz_ = (int)(S)[2];                        \
        float fx = (float)((S)[0] - ix_), fy = (float)((S)[1] - iy_),                       \
              fz = (float)((S)[2] - iz_);                                                   \
        const unsigned char *c0 = (R)->data + ix_ * (R)->sx + iy_ * (R)->sy + iz_ * (R)->sz; \
        size_t sx_ = (R)->sx, sy_ = (R)->sy, sz_ = (R)->sz;                                 \
        float v000 = *(const T *)c0, v100 = *(const T *)(c0 + sx_);                         \
        float v010 = *(const T *)(c0 + sy_), v110 = *(const T *)(c0 + sx_ + sy_);           \
        float v001 = *(const T *)(c0 + sz_), v101 = *(const T *)(c0 + sx_ + sz_);           \
        float v011 = *(const T *)(c0 + sy_ + sz_), v111 = *(const T *)(c0 + sx_ + sy_ + sz_); \
        float a00 = v000 + fx * (v100 - v000), a10 = v010 + fx * (v110 - v010);             \
        float a01 = v001 + fx * (v101 - v001), a11 = v011 + fx * (v111 - v011);             \
        float b0 = a00 + fy * (a10 - a00), b1 = a01 + fy * (a11 - a01);                     \
        (Q) = b0 + fz * (b1 - b0);                                                          \
        if (WANT_G) {                                                                       \
            float *g_ = (G);                                                                \
            float dx00 = v100 - v000, dx10 = v110 - v010, dx01 = v101 - v001,               \
                  dx11 = v111 - v011;                                                       \
            float dx0 = dx00 + fy * (dx10 - dx00), dx1 = dx01 + fy * (dx11 - dx01);         \
            g_[0] = dx0 + fz * (dx1 - dx0);                                                 \
            g_[1] = (a10 - a00) + fz * ((a11 - a01) - (a10 - a00));                         \
            g_[2] = b1 - b0;                                                                \
        }                                                                                   \
    } while (0)

static inline void classify(const struct ray *r, float q, float e[4])
{
    q = q < r->qtop ? q : r->qtop; /* q >= 0: an interpolation of codes */
    int qi = (int)q;               /* <= n - 1; entry qi + 1 exists */
    float fq = q - (float)qi;
    const float *t = r->tab + 4 * qi;
    for (int c = 0; c < 4; c++)
        e[c] = t[c] + fq * (t[4 + c] - t[c]);
}

/* Blinn-Phong with the light at the eye: the half vector is the view
 * direction, so diffuse and specular both use |n . d|. */
static inline void shade(const struct ray *r, const float g[3], float e[4])
{
    float n[3] = {g[0] * r->gscale[0], g[1] * r->gscale[1], g[2] * r->gscale[2]};
    float len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    float ndl = len2 > 1e-12f
                    ? fabsf(n[0] * r->dir[0] + n[1] * r->dir[1] + n[2] * r->dir[2]) / sqrtf(len2)
                    : 1.0f; /* no gradient: lit as if facing the light */
    float lit = r->ka + r->kd * ndl, spec = r->ks * powf(ndl, r->shin) * e[3];
    for (int c = 0; c < 3; c++)
        e[c] = e[c] * lit + spec;
}

/* One loop per (voxel type, shading, pre-integration): the options cost
 * nothing when off. */
#define DEFINE_MARCH(NAME, T, SHADE, PREINT)                                                \
    static uint64_t NAME(const struct ray *r, int64_t k0, int64_t k1, float acc[4])         \
    {                                                                                       \
        float prev = 0;                                                                     \
        uint64_t ns = 0;                                                                    \
        if (PREINT) {                                                                       \
            /* the value at the sample before k0, on this ray, clamped into the brick */    \
            double s[3];                                                                    \
            for (int i = 0; i < 3; i++) {                                                   \
                s[i] = r->ov[i] + (double)(k0 - 1) * r->sv[i] - r->base[i];                 \
                s[i] = s[i] < 0 ? 0 : s[i] > r->smax[i] ? r->smax[i] : s[i];                \
            }                                                                               \
            SAMPLE(T, r, s, prev, 0, (float *)NULL);                                           \
        }                                                                                   \
        for (int64_t k = k0; k <= k1; k++) {                                                \
            double s[3];                                                                    \
            for (int i = 0; i < 3; i++)                                                     \
                s[i] = r->ov[i] + (double)k * r->sv[i] - r->base[i];                        \
            if (!PREINT && r->empty) {                                                      \
                int64_t kn = skip_empty(r, s, k);                                           \
                if (kn != k) {                                                              \
                    k = kn - 1; /* the samples skipped have no opacity */                   \
                    continue;                                                               \
                }                                                                           \
            }                                                                               \
            float q, g[3], e[4];                                                            \
            ns++;                                                                           \
            SAMPLE(T, r, s, q, SHADE, g);                                  \
            if (PREINT) {                                                                   \
                trex_preint_segment(r->pre, prev, q, e);                                    \
                prev = q;                                                                   \
            } else                                                                          \
                classify(r, q, e);                                                          \
            if (e[3] > 0) {                                                                 \
                if (SHADE)                                                                  \
                    shade(r, g, e);                                                         \
                float w = 1 - acc[3];                                                       \
                acc[0] += w * e[0];                                                         \
                acc[1] += w * e[1];                                                         \
                acc[2] += w * e[2];                                                         \
                acc[3] += w * e[3];                                                         \
                if (acc[3] >= r->ert)                                                       \
                    return ns;                                                              \
            }                                                                               \
        }                                                                                   \
        return ns;                                                                          \
    }

DEFINE_MARCH(march_u8, uint8_t, 0, 0)
DEFINE_MARCH(march_u16, uint16_t, 0, 0)
DEFINE_MARCH(march_u8_s, uint8_t, 1, 0)
DEFINE_MARCH(march_u16_s, uint16_t, 1, 0)
DEFINE_MARCH(march_u8_p, uint8_t, 0, 1)
DEFINE_MARCH(march_u16_p, uint16_t, 0, 1)
DEFINE_MARCH(march_u8_sp, uint8_t, 1, 1)
DEFINE_MARCH(march_u16_sp, uint16_t, 1, 1)

typedef uint64_t (*march_fn)(const struct ray *, int64_t, int64_t, float *);

#ifdef TREX_HAVE_AVX2_PATH
/* Eight rays at a time (AVX2), for the plain path: post-classification,
 * no shading, no pre-integration.  Every operation is the scalar loop's,
 * in the same order and precision (positions in double, interpolation in
 * float, no fused multiply-add), so the image is bit-identical to the
 * scalar one; lanes march in lockstep, each active between its own k0 and
 * k1 until it terminates.  Samples in empty macro-cells are not evaluated
 * (they have no opacity), like in the scalar loop. */
#define PACKET_MAX 16
struct packet {
    double ov[3][PACKET_MAX], sv[3][PACKET_MAX];
    int32_t k0[PACKET_MAX], k1[PACKET_MAX]; /* relative to kmin */
    float ert[PACKET_MAX];
    float jinv[PACKET_MAX]; /* 1 / the largest |sv| component: samples per voxel */
    float inv[3][PACKET_MAX]; /* 1 / sv per axis (1e30 where sv == 0) */
    float up[3][PACKET_MAX];  /* 1 where sv >= 0: the cell's far face is its upper one */
    int64_t kmin;
};

__attribute__((target("avx2"))) static inline __m256i cells_of(const struct ray *r, __m256i ix,
                                                                __m256i iy, __m256i iz)
{
    const __m256i g = _mm256_set1_epi32((int)r->ghost), zero = _mm256_setzero_si256();
    __m256i c[3] = {_mm256_srai_epi32(_mm256_sub_epi32(ix, g), 3),
                    _mm256_srai_epi32(_mm256_sub_epi32(iy, g), 3),
                    _mm256_srai_epi32(_mm256_sub_epi32(iz, g), 3)};
    for (int a = 0; a < 3; a++)
        c[a] = _mm256_min_epi32(_mm256_max_epi32(c[a], zero),
                                _mm256_set1_epi32((int)r->ncell[a] - 1));
    return _mm256_add_epi32(
        _mm256_mullo_epi32(_mm256_add_epi32(_mm256_mullo_epi32(c[2], _mm256_set1_epi32((int)r->ncell[1])),
                                            c[1]),
                           _mm256_set1_epi32((int)r->ncell[0])),
        c[0]);
}

__attribute__((target("avx2"))) static uint64_t march8(const struct ray *r,
                                                        const struct packet *pk, int vbytes,
                                                        float *out[8])
{
    const __m256d bx = _mm256_set1_pd(r->base[0]), by = _mm256_set1_pd(r->base[1]),
                  bz = _mm256_set1_pd(r->base[2]);
    __m256d ov[3][2], sv[3][2];
    for (int a = 0; a < 3; a++)
        for (int h = 0; h < 2; h++) {
            ov[a][h] = _mm256_loadu_pd(&pk->ov[a][4 * h]);
            sv[a][h] = _mm256_loadu_pd(&pk->sv[a][4 * h]);
        }
    const __m256i k0 = _mm256_loadu_si256((const __m256i *)pk->k0),
                  k1 = _mm256_loadu_si256((const __m256i *)pk->k1);
    const __m256 ert = _mm256_loadu_ps(pk->ert), one = _mm256_set1_ps(1), zf = _mm256_setzero_ps();
    const __m256i vmask = _mm256_set1_epi32(vbytes == 1 ? 0xff : 0xffff);
    const __m256 qtop = _mm256_set1_ps(r->qtop);
    const __m256i osx = _mm256_set1_epi32((int)r->sx), osy = _mm256_set1_epi32((int)r->sy),
                  osz = _mm256_set1_epi32((int)r->sz);
    const int sx = (int)r->sx, sy = (int)r->sy, sz = (int)r->sz;
    __m256 a0 = zf, a1 = zf, a2 = zf, a3 = zf;
    __m256i alive = _mm256_cmpgt_epi32(_mm256_add_epi32(k1, _mm256_set1_epi32(1)), k0);
    int32_t kend = 0;
    for (int i = 0; i < 8; i++)
        kend = pk->k1[i] > kend ? pk->k1[i] : kend;
    uint64_t ns = 0;
    const int *data = (const int *)r->data;
    for (int32_t kr = 0; kr <= kend; kr++) {
        __m256i kv = _mm256_set1_epi32(kr);
        __m256i act = _mm256_and_si256(alive, _mm256_andnot_si256(_mm256_cmpgt_epi32(k0, kv),
                                                                  _mm256_andnot_si256(_mm256_cmpgt_epi32(kv, k1),
                                                                                      _mm256_set1_epi32(-1))));
        if (_mm256_testz_si256(act, act))
            continue;
        __m256d kd = _mm256_set1_pd((double)(pk->kmin + kr));
        __m256d s[3][2];
        for (int h = 0; h < 2; h++) {
            s[0][h] = _mm256_sub_pd(_mm256_add_pd(ov[0][h], _mm256_mul_pd(kd, sv[0][h])), bx);
            s[1][h] = _mm256_sub_pd(_mm256_add_pd(ov[1][h], _mm256_mul_pd(kd, sv[1][h])), by);
            s[2][h] = _mm256_sub_pd(_mm256_add_pd(ov[2][h], _mm256_mul_pd(kd, sv[2][h])), bz);
        }
        __m256i ii[3];
        __m256 ff[3];
        for (int a = 0; a < 3; a++) {
            __m128i lo = _mm256_cvttpd_epi32(s[a][0]), hi = _mm256_cvttpd_epi32(s[a][1]);
            __m128 flo = _mm256_cvtpd_ps(_mm256_sub_pd(s[a][0], _mm256_cvtepi32_pd(lo)));
            __m128 fhi = _mm256_cvtpd_ps(_mm256_sub_pd(s[a][1], _mm256_cvtepi32_pd(hi)));
            ii[a] = _mm256_set_m128i(hi, lo);
            ff[a] = _mm256_set_m128(fhi, flo);
        }
        if (r->empty) {
            /* inactive lanes point at cell 0: a gather must not need its
             * mask to stay inside memory (qemu's TCG, for one, reads
             * masked-off lanes) */
            __m256i ci = _mm256_and_si256(cells_of(r, ii[0], ii[1], ii[2]), act);
            __m256i e = _mm256_and_si256(
                _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), (const int *)r->empty, ci, act,
                                            1),
                _mm256_set1_epi32(0xff));
            act = _mm256_and_si256(act, _mm256_cmpeq_epi32(e, _mm256_setzero_si256()));
            if (_mm256_testz_si256(act, act))
                continue;
        }
        ns += (uint64_t)__builtin_popcount((unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(act)));
        __m256i off = _mm256_and_si256(
            _mm256_add_epi32(
                _mm256_add_epi32(_mm256_mullo_epi32(ii[0], osx), _mm256_mullo_epi32(ii[1], osy)),
                _mm256_mullo_epi32(ii[2], osz)),
            act); /* inactive lanes at voxel 0, as above */
        const __m256i z = _mm256_setzero_si256();
        /* one 32-bit gather holds a voxel and its x neighbour (sx is the
         * voxel size): four gathers for the eight corners */
#define W(O) _mm256_mask_i32gather_epi32(z, data, _mm256_add_epi32(off, _mm256_set1_epi32(O)), act, 1)
#define LO(w) _mm256_cvtepi32_ps(_mm256_and_si256((w), vmask))
#define HI(w) _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32((w), 8 * sx), vmask))
        __m256i w00 = W(0), w10 = W(sy), w01 = W(sz), w11 = W(sy + sz);
        __m256 v000 = LO(w00), v100 = HI(w00), v010 = LO(w10), v110 = HI(w10);
        __m256 v001 = LO(w01), v101 = HI(w01), v011 = LO(w11), v111 = HI(w11);
#undef W
#undef LO
#undef HI
        __m256 fx = ff[0], fy = ff[1], fz = ff[2];
        __m256 a00 = _mm256_add_ps(v000, _mm256_mul_ps(fx, _mm256_sub_ps(v100, v000)));
        __m256 a10 = _mm256_add_ps(v010, _mm256_mul_ps(fx, _mm256_sub_ps(v110, v010)));
        __m256 a01 = _mm256_add_ps(v001, _mm256_mul_ps(fx, _mm256_sub_ps(v101, v001)));
        __m256 a11 = _mm256_add_ps(v011, _mm256_mul_ps(fx, _mm256_sub_ps(v111, v011)));
        __m256 b0 = _mm256_add_ps(a00, _mm256_mul_ps(fy, _mm256_sub_ps(a10, a00)));
        __m256 b1 = _mm256_add_ps(a01, _mm256_mul_ps(fy, _mm256_sub_ps(a11, a01)));
        __m256 q = _mm256_add_ps(b0, _mm256_mul_ps(fz, _mm256_sub_ps(b1, b0)));
        q = _mm256_min_ps(q, qtop); /* see classify() */
        __m256i qi = _mm256_cvttps_epi32(q);
        __m256 fq = _mm256_sub_ps(q, _mm256_cvtepi32_ps(qi));
        __m256i ti = _mm256_and_si256(_mm256_slli_epi32(qi, 2), act);
        __m256 actf = _mm256_castsi256_ps(act);
        __m256 e[4];
        for (int ch = 0; ch < 4; ch++) {
            __m256 t0 = _mm256_mask_i32gather_ps(zf, r->tab + ch, ti, actf, 4);
            __m256 t1 = _mm256_mask_i32gather_ps(zf, r->tab + 4 + ch, ti, actf, 4);
            e[ch] = _mm256_add_ps(t0, _mm256_mul_ps(fq, _mm256_sub_ps(t1, t0)));
        }
        __m256 add = _mm256_and_ps(actf, _mm256_cmp_ps(e[3], zf, _CMP_GT_OQ));
        __m256 w = _mm256_sub_ps(one, a3);
        a0 = _mm256_blendv_ps(a0, _mm256_add_ps(a0, _mm256_mul_ps(w, e[0])), add);
        a1 = _mm256_blendv_ps(a1, _mm256_add_ps(a1, _mm256_mul_ps(w, e[1])), add);
        a2 = _mm256_blendv_ps(a2, _mm256_add_ps(a2, _mm256_mul_ps(w, e[2])), add);
        a3 = _mm256_blendv_ps(a3, _mm256_add_ps(a3, _mm256_mul_ps(w, e[3])), add);
        __m256 done = _mm256_and_ps(add, _mm256_cmp_ps(a3, ert, _CMP_GE_OQ));
        alive = _mm256_andnot_si256(_mm256_castps_si256(done), alive);
        if (_mm256_testz_si256(alive, alive))
            break;
    }
    float l0[8], l1[8], l2[8], l3[8];
    _mm256_storeu_ps(l0, a0);
    _mm256_storeu_ps(l1, a1);
    _mm256_storeu_ps(l2, a2);
    _mm256_storeu_ps(l3, a3);
    for (int i = 0; i < 8; i++)
        if (out[i]) {
            out[i][0] = l0[i];
            out[i][1] = l1[i];
            out[i][2] = l2[i];
            out[i][3] = l3[i];
        }
    return ns;
}

/* The same with sixteen rays and AVX-512 mask registers. */
__attribute__((target("avx512f"))) static uint64_t march16(const struct ray *r,
                                                            const struct packet *pk, int vbytes,
                                                            float *out[16])
{
    __m512d ov[3][2], sv[3][2], base[3];
    for (int a = 0; a < 3; a++) {
        base[a] = _mm512_set1_pd(r->base[a]);
        for (int h = 0; h < 2; h++) {
            ov[a][h] = _mm512_loadu_pd(&pk->ov[a][8 * h]);
            sv[a][h] = _mm512_loadu_pd(&pk->sv[a][8 * h]);
        }
    }
    const __m512i k0 = _mm512_loadu_si512(pk->k0), k1 = _mm512_loadu_si512(pk->k1);
    const __m512 ert = _mm512_loadu_ps(pk->ert), one = _mm512_set1_ps(1), zf = _mm512_setzero_ps();
    const __m512i vmask = _mm512_set1_epi32(vbytes == 1 ? 0xff : 0xffff);
    const __m512i zi = _mm512_setzero_si512();
    const __m512 qtop = _mm512_set1_ps(r->qtop);
    const __m512i osx = _mm512_set1_epi32((int)r->sx), osy = _mm512_set1_epi32((int)r->sy),
                  osz = _mm512_set1_epi32((int)r->sz);
    const int sx = (int)r->sx, sy = (int)r->sy, sz = (int)r->sz;
    __m512 a0 = zf, a1 = zf, a2 = zf, a3 = zf;
    __mmask16 alive = _mm512_cmple_epi32_mask(k0, k1);
    uint64_t ns = 0;
    const int *data = (const int *)r->data;
    const __m512 jinv = _mm512_loadu_ps(pk->jinv);
    __m512 invv[3], upv[3];
    for (int a = 0; a < 3; a++) {
        invv[a] = _mm512_loadu_ps(pk->inv[a]);
        upv[a] = _mm512_loadu_ps(pk->up[a]);
    }
    const __m512d kmin = _mm512_set1_pd((double)pk->kmin);
    /* every lane has its own sample index: a lane in an empty cell jumps
     * as far as the cell's distance to the nearest visible cell allows,
     * while the others take their samples */
    __m512i kv = k0;
    for (;;) {
        __mmask16 act = alive & _mm512_cmple_epi32_mask(kv, k1);
        if (!act)
            break;
        __m512d kd[2] = {_mm512_add_pd(_mm512_cvtepi32_pd(_mm512_castsi512_si256(kv)), kmin),
                         _mm512_add_pd(_mm512_cvtepi32_pd(_mm512_extracti64x4_epi64(kv, 1)), kmin)};
        __m512i ii[3];
        __m512 ff[3];
        for (int a = 0; a < 3; a++) {
            __m512d s0 = _mm512_sub_pd(_mm512_add_pd(ov[a][0], _mm512_mul_pd(kd[0], sv[a][0])), base[a]);
            __m512d s1 = _mm512_sub_pd(_mm512_add_pd(ov[a][1], _mm512_mul_pd(kd[1], sv[a][1])), base[a]);
            __m256i lo = _mm512_cvttpd_epi32(s0), hi = _mm512_cvttpd_epi32(s1);
            __m256 flo = _mm512_cvtpd_ps(_mm512_sub_pd(s0, _mm512_cvtepi32_pd(lo)));
            __m256 fhi = _mm512_cvtpd_ps(_mm512_sub_pd(s1, _mm512_cvtepi32_pd(hi)));
            ii[a] = _mm512_inserti64x4(_mm512_castsi256_si512(lo), hi, 1);
            ff[a] = _mm512_castpd_ps(_mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_castps_pd(flo)),
                                                        _mm256_castps_pd(fhi), 1));
        }
        __m512i step = _mm512_set1_epi32(1);
        if (r->empty) {
            const __m512i g = _mm512_set1_epi32((int)r->ghost);
            __m512i c[3];
            for (int a = 0; a < 3; a++)
                c[a] = _mm512_min_epi32(_mm512_max_epi32(_mm512_srai_epi32(_mm512_sub_epi32(ii[a], g), 3), zi),
                                        _mm512_set1_epi32((int)r->ncell[a] - 1));
            __m512i ci = _mm512_add_epi32(
                _mm512_mullo_epi32(_mm512_add_epi32(_mm512_mullo_epi32(c[2], _mm512_set1_epi32((int)r->ncell[1])),
                                                    c[1]),
                                   _mm512_set1_epi32((int)r->ncell[0])),
                c[0]);
            __m512i e = _mm512_and_si512(_mm512_mask_i32gather_epi32(zi, act, ci, r->empty, 1),
                                         _mm512_set1_epi32(0xff));
            __mmask16 emp = act & _mm512_cmpneq_epi32_mask(e, zi);
            /* distance d: d - 1 cells on every axis are safe, less a margin
             * for rounding; at least one sample */
            __m512 reach = _mm512_sub_ps(_mm512_cvtepi32_ps(_mm512_slli_epi32(_mm512_sub_epi32(e, step), 3)),
                                         _mm512_set1_ps(0.125f));
            __m512i jump = _mm512_cvttps_epi32(_mm512_mul_ps(reach, jinv));
            /* or to where the ray leaves this cell, if that is farther:
             * the samples strictly before the exit are in it (the exit is
             * shortened a little against rounding) */
            __m512 kexit = _mm512_set1_ps(1e30f);
            for (int a = 0; a < 3; a++) {
                __m512 face = _mm512_add_ps(
                    _mm512_set1_ps((float)r->ghost),
                    _mm512_mul_ps(_mm512_set1_ps(TREX_CELL),
                                  _mm512_add_ps(_mm512_cvtepi32_ps(c[a]), upv[a])));
                __m512 sa = _mm512_add_ps(_mm512_cvtepi32_ps(ii[a]), ff[a]);
                kexit = _mm512_min_ps(kexit, _mm512_mul_ps(_mm512_sub_ps(face, sa), invv[a]));
            }
            __m512i jexit = _mm512_cvttps_epi32(
                _mm512_min_ps(_mm512_mul_ps(kexit, _mm512_set1_ps(0.999f)), _mm512_set1_ps(1e9f)));
            jump = _mm512_max_epi32(jump, jexit);
            jump = _mm512_min_epi32(_mm512_max_epi32(jump, step), _mm512_set1_epi32(1 << 29));
            step = _mm512_mask_mov_epi32(step, emp, jump);
            act &= (__mmask16)~emp;
            if (!act) {
                kv = _mm512_add_epi32(kv, step);
                continue;
            }
        }
        kv = _mm512_add_epi32(kv, step);
        ns += (uint64_t)__builtin_popcount((unsigned)act);
        /* inactive lanes at voxel 0 (see march8), for free: a masked add */
        __m512i off = _mm512_maskz_add_epi32(act,
                                             _mm512_add_epi32(_mm512_mullo_epi32(ii[0], osx),
                                                              _mm512_mullo_epi32(ii[1], osy)),
                                             _mm512_mullo_epi32(ii[2], osz));
#define W(O) _mm512_mask_i32gather_epi32(zi, act, _mm512_add_epi32(off, _mm512_set1_epi32(O)), data, 1)
#define LO(w) _mm512_cvtepi32_ps(_mm512_and_si512((w), vmask))
#define HI(w) _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srli_epi32((w), 8 * sx), vmask))
        __m512i w00 = W(0), w10 = W(sy), w01 = W(sz), w11 = W(sy + sz);
        __m512 v000 = LO(w00), v100 = HI(w00), v010 = LO(w10), v110 = HI(w10);
        __m512 v001 = LO(w01), v101 = HI(w01), v011 = LO(w11), v111 = HI(w11);
#undef W
#undef LO
#undef HI
        __m512 fx = ff[0], fy = ff[1], fz = ff[2];
        __m512 a00 = _mm512_add_ps(v000, _mm512_mul_ps(fx, _mm512_sub_ps(v100, v000)));
        __m512 a10 = _mm512_add_ps(v010, _mm512_mul_ps(fx, _mm512_sub_ps(v110, v010)));
        __m512 a01 = _mm512_add_ps(v001, _mm512_mul_ps(fx, _mm512_sub_ps(v101, v001)));
        __m512 a11 = _mm512_add_ps(v011, _mm512_mul_ps(fx, _mm512_sub_ps(v111, v011)));
        __m512 b0 = _mm512_add_ps(a00, _mm512_mul_ps(fy, _mm512_sub_ps(a10, a00)));
        __m512 b1 = _mm512_add_ps(a01, _mm512_mul_ps(fy, _mm512_sub_ps(a11, a01)));
        __m512 q = _mm512_add_ps(b0, _mm512_mul_ps(fz, _mm512_sub_ps(b1, b0)));
        q = _mm512_min_ps(q, qtop); /* see classify() */
        __m512i qi = _mm512_cvttps_epi32(q);
        __m512 fq = _mm512_sub_ps(q, _mm512_cvtepi32_ps(qi));
        __m512i ti = _mm512_maskz_slli_epi32(act, qi, 2); /* inactive lanes: entry 0 */
        __m512 e[4];
        for (int ch = 0; ch < 4; ch++) {
            __m512 t0 = _mm512_mask_i32gather_ps(zf, act, ti, r->tab + ch, 4);
            __m512 t1 = _mm512_mask_i32gather_ps(zf, act, ti, r->tab + 4 + ch, 4);
            e[ch] = _mm512_add_ps(t0, _mm512_mul_ps(fq, _mm512_sub_ps(t1, t0)));
        }
        __mmask16 add = act & _mm512_cmp_ps_mask(e[3], zf, _CMP_GT_OQ);
        __m512 w = _mm512_sub_ps(one, a3);
        a0 = _mm512_mask_add_ps(a0, add, a0, _mm512_mul_ps(w, e[0]));
        a1 = _mm512_mask_add_ps(a1, add, a1, _mm512_mul_ps(w, e[1]));
        a2 = _mm512_mask_add_ps(a2, add, a2, _mm512_mul_ps(w, e[2]));
        a3 = _mm512_mask_add_ps(a3, add, a3, _mm512_mul_ps(w, e[3]));
        alive &= (__mmask16)~(add & _mm512_cmp_ps_mask(a3, ert, _CMP_GE_OQ));
    }
    float l[4][16];
    _mm512_storeu_ps(l[0], a0);
    _mm512_storeu_ps(l[1], a1);
    _mm512_storeu_ps(l[2], a2);
    _mm512_storeu_ps(l[3], a3);
    for (int i = 0; i < 16; i++)
        if (out[i])
            for (int c = 0; c < 4; c++)
                out[i][c] = l[c][i];
    return ns;
}
#endif

/* The ray o + k * step * d in voxel coordinates: one formula for every
 * brick and both loops, so all bricks see the same samples. */
static inline void voxel_ray(const struct trex_volume *v, const double vinv[3], double step,
                             const double o[3], const double d[3], double ov[3], double sv[3])
{
    for (int a = 0; a < 3; a++) {
        ov[a] = (o[a] - v->origin[a]) * vinv[a];
        sv[a] = step * d[a] * vinv[a];
    }
}

uint64_t trex_render_brick(const struct trex_render_params *p, const struct trex_brick_data *b,
                           const int32_t fp[4], float *out)
{
    const struct trex_camera *c = p->cam;
    const struct trex_volume *v = p->vol;
    double blo[3], bhi[3];
    trex_brick_extent(v, b->lo, b->hi, blo, bhi);
    struct ray r = {.data = b->data, .sx = b->stride[0], .sy = b->stride[1], .sz = b->stride[2],
                    .tab = p->tf->rgba, .ert = p->ert, .pre = p->preint, .ka = p->ka, .kd = p->kd,
                    .ks = p->ks, .shin = p->shininess, .empty = b->empty,
                    .ghost = b->ghost};
    memcpy(r.ncell, b->ncell, sizeof r.ncell);
    double vinv[3];
    for (int a = 0; a < 3; a++) {
        vinv[a] = 1 / v->spacing[a];
        r.base[a] = (double)b->lo[a] - b->ghost;
        r.smax[a] = b->sdims[a] - 1.000001;
        r.gscale[a] = (float)(1 / v->spacing[a]);
    }
    r.qtop = p->tf->n ? (float)(p->tf->n - 1) : 0;
    static const march_fn fns[2][2][2] = {
        {{march_u8, march_u8_p}, {march_u8_s, march_u8_sp}},
        {{march_u16, march_u16_p}, {march_u16_s, march_u16_sp}}};
    march_fn march = fns[b->vbytes == 2][p->shade != 0][p->preint != NULL];
    uint32_t fw = (uint32_t)(fp[2] - fp[0]);
    uint64_t n = 0;
#ifdef TREX_HAVE_AVX2_PATH
    int simd = !p->shade && !p->preint && !p->no_simd && __builtin_cpu_supports("avx2") &&
               b->stride[2] * b->sdims[2] < (1u << 30);
    int lanes = simd && p->no_simd != 2 && __builtin_cpu_supports("avx512f") ? 16 : 8;
    if (simd) {
        /* a packet is a tile of 4 x (lanes / 4) pixels: neighbouring rays
         * cross the same macro-cells, so the lanes stay busy together */
        const int tw = 4, th = lanes / 4;
        for (int32_t y0 = fp[1]; y0 < fp[3]; y0 += th)
            for (int32_t x0 = fp[0]; x0 < fp[2]; x0 += tw) {
                if (p->cancel && atomic_load_explicit(p->cancel, memory_order_relaxed))
                    return n;
                struct packet pk;
                float *outp[PACKET_MAX];
                int64_t k0s[PACKET_MAX], k1s[PACKET_MAX];
                int any = 0;
                int64_t kmin = INT64_MAX;
                for (int l = 0; l < PACKET_MAX; l++) {
                    int32_t x = x0 + l % tw, y = y0 + l / tw;
                    outp[l] = NULL;
                    k0s[l] = 1, k1s[l] = 0; /* empty */
                    pk.ert[l] = p->ert;
                    pk.jinv[l] = 0;
                    for (int a = 0; a < 3; a++)
                        pk.inv[a][l] = pk.up[a][l] = 0;
                    for (int a = 0; a < 3; a++)
                        pk.ov[a][l] = pk.sv[a][l] = 0;
                    if (l >= lanes || x >= fp[2] || y >= fp[3])
                        continue;
                    float *acc = out + 4 * ((size_t)(y - fp[1]) * fw + (uint32_t)(x - fp[0]));
                    acc[0] = acc[1] = acc[2] = acc[3] = 0;
                    if (p->alpha_in && p->ert < 1) {
                        float a0 = p->alpha_in[(size_t)y * p->alpha_stride + (uint32_t)x];
                        if (a0 >= p->ert)
                            continue;
                        pk.ert[l] = (p->ert - a0) / (1 - a0);
                    }
                    double o[3], d[3], ovl[3], svl[3];
                    trex_camera_ray(c, x, y, o, d);
                    voxel_ray(v, vinv, p->step, o, d, ovl, svl);
                    if (!sample_range(ovl, svl, blo, bhi, &k0s[l], &k1s[l]))
                        continue;
                    double m = 0;
                    for (int a = 0; a < 3; a++) {
                        pk.ov[a][l] = ovl[a];
                        pk.sv[a][l] = svl[a];
                        m = fabs(svl[a]) > m ? fabs(svl[a]) : m;
                    }
                    if (lanes == 16) { /* only march16 jumps lane by lane */
                        /* a jump of n samples moves at most n * m voxels per axis */
                        pk.jinv[l] = m > 0 ? (float)(1 / m) : 0;
                        for (int a = 0; a < 3; a++) {
                            pk.inv[a][l] = svl[a] != 0 ? (float)(1 / svl[a]) : 1e30f;
                            pk.up[a][l] = svl[a] >= 0;
                        }
                    }
                    outp[l] = acc;
                    any = 1;
                    kmin = k0s[l] < kmin ? k0s[l] : kmin;
                }
                if (!any)
                    continue;
                int ok = 1;
                for (int l = 0; l < PACKET_MAX; l++) {
                    if (!outp[l]) {
                        pk.k0[l] = 1, pk.k1[l] = 0;
                        continue;
                    }
                    if (k1s[l] - kmin > INT32_MAX / 2)
                        ok = 0;
                    pk.k0[l] = (int32_t)(k0s[l] - kmin);
                    pk.k1[l] = (int32_t)(k1s[l] - kmin);
                }
                pk.kmin = kmin;
                if (ok) {
                    n += lanes == 16 ? march16(&r, &pk, (int)b->vbytes, outp)
                                     : march8(&r, &pk, (int)b->vbytes, outp);
                    continue;
                }
                for (int l = 0; l < lanes; l++) /* absurdly long rays: one at a time */
                    if (outp[l]) {
                        for (int a = 0; a < 3; a++)
                            r.ov[a] = pk.ov[a][l], r.sv[a] = pk.sv[a][l];
                        r.ert = pk.ert[l];
                        n += march(&r, k0s[l], k1s[l], outp[l]);
                    }
            }
        return n;
    }
#endif
    for (int32_t y = fp[1]; y < fp[3]; y++)
        for (int32_t x = fp[0]; x < fp[2]; x++) {
            if (p->cancel && atomic_load_explicit(p->cancel, memory_order_relaxed))
                return n;
            float *acc = out + 4 * ((size_t)(y - fp[1]) * fw + (uint32_t)(x - fp[0]));
            acc[0] = acc[1] = acc[2] = acc[3] = 0;
            if (p->alpha_in && p->ert < 1) {
                float a0 = p->alpha_in[(size_t)y * p->alpha_stride + (uint32_t)x];
                if (a0 >= p->ert)
                    continue; /* hidden behind what is in front */
                r.ert = (p->ert - a0) / (1 - a0);
            }
            double o[3], d[3];
            trex_camera_ray(c, x, y, o, d);
            voxel_ray(v, vinv, p->step, o, d, r.ov, r.sv);
            for (int a = 0; a < 3; a++)
                r.dir[a] = (float)d[a];
            int64_t k0, k1;
            if (!sample_range(r.ov, r.sv, blo, bhi, &k0, &k1))
                continue;
            n += march(&r, k0, k1, acc);
        }
    return n;
}
