/* The CPU ray caster: one brick at a time into its screen footprint.
 *
 * Samples sit at o + k * step * d for integer k >= 0, the same for every
 * brick on a ray, and a brick takes exactly the samples inside its own
 * extent (half-open towards its upper neighbours), so the bricks of a
 * volume together take every sample of the unbricked ray once: their
 * composite equals the unbricked render up to float rounding.  Sample
 * positions are computed in voxel coordinates by one formula for all
 * bricks, and membership is decided by comparing those positions, so two
 * bricks can never both take (or both miss) a sample on their face.
 *
 * This file casts one brick: it sets up each ray (or packet of rays) and
 * hands it to a loop of raycast_priv.h. */
#include "raycast_priv.h"

#include <math.h>
#include <string.h>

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

/* Pre-integration: the sample parameters where the ray enters and leaves
 * the volume's extent [0, dims - 1] (entry not behind the origin). */
static void volume_span(const struct trex_volume *v, const double ov[3], const double sv[3],
                        double *kin, double *kout)
{
    double kmin = 0, kmax = INFINITY;
    for (int a = 0; a < 3; a++) {
        if (sv[a] == 0)
            continue; /* parallel: sample_range decides whether it is inside */
        double t0 = (0 - ov[a]) / sv[a], t1 = (v->dims[a] - 1.0 - ov[a]) / sv[a];
        kmin = fmax(kmin, fmin(t0, t1));
        kmax = fmin(kmax, fmax(t0, t1));
    }
    *kin = kmin;
    *kout = kmax;
}

/* --jitter: the ray's samples start trex_jitter(x, y) of a step further
 * along it (every brick sees the same samples: the offset is the pixel's) */
static inline double jitter(int32_t x, int32_t y, double step, double o[3], const double d[3])
{
    double j = trex_jitter((uint32_t)x, (uint32_t)y) * step;
    for (int a = 0; a < 3; a++)
        o[a] += j * d[a];
    return j;
}

/* Embedded geometry: the ray parameter, in samples from the ray's origin
 * (moved `shift` along it by jitter), where the pixel's ray meets an
 * opaque surface; INFINITY where it meets none. */
static inline double geom_k(const struct trex_render_params *p, int32_t x, int32_t y, double shift)
{
    if (!p->geom_depth)
        return INFINITY;
    float t = p->geom_depth[(size_t)y * p->cam->width + (uint32_t)x];
    return isinf(t) ? INFINITY : ((double)t - shift) / p->step;
}

/* The samples [k0, k1] cut to those in front of the surface at kg:
 * whether any are left. */
static inline int geom_cut(int have, double kg, int64_t k0, int64_t *k1)
{
    if (!have || !(kg < INFINITY))
        return have;
    double last = ceil(kg) - 1;
    if (last < (double)k0)
        return 0;
    if (last < (double)*k1)
        *k1 = (int64_t)last;
    return 1;
}

/* What the clip planes make of a ray with samples [k0, k1] in the brick
 * (have: any): the samples they keep (returns whether any are left) and
 * the cut face, when the ray enters the kept region through a plane at a
 * point of this brick's extent, into face (premultiplied; untouched, all
 * zero, when there is none). */
static int clip_ray(const struct trex_render_params *p, const struct ray *r,
                    const struct trex_brick_data *b, const double blo[3], const double bhi[3],
                    const double ov[3], const double sv[3], int have, double kg, int64_t *k0,
                    int64_t *k1, float face[4])
{
    double klo, khi;
    int entry;
    if (!trex_clip_ray(p->clip, ov, sv, &klo, &khi, &entry))
        return 0;
    if (entry >= 0 && p->clip_face && klo >= 0 && klo < kg) { /* (not behind a surface) */
        double u[3];
        for (int a = 0; a < 3; a++)
            u[a] = ov[a] + klo * sv[a];
        if (inside(u, blo, bhi))
            trex_face_sample(r, p->clip_face->rgba, u, b->vbytes == 2, b->missing, face);
    }
    if (!have || klo > 9e15 || khi < 0)
        return 0;
    if (klo > (double)*k0)
        *k0 = (int64_t)ceil(klo);
    if (khi < (double)*k1)
        *k1 = (int64_t)floor(khi);
    return *k0 <= *k1;
}

/* A ray's samples [k0, k1] (have: any) cut by clip planes and embedded
 * geometry, for every loop (not inlined: the packet's lane loop without
 * them pays nothing): 0 no samples left (a cut face alone is written to
 * acc), 1 samples, 2 samples behind a cut face (in face; *ert set for what
 * is behind it). */
static int __attribute__((noinline))
ray_cut(const struct trex_render_params *p, const struct ray *r, const struct trex_brick_data *b,
         const double blo[3], const double bhi[3], int32_t x, int32_t y, double shift,
         const double ov[3], const double sv[3], int have, int64_t *k0, int64_t *k1, float face[4],
         float *ert, float *acc)
{
    double kg = geom_k(p, x, y, shift);
    face[0] = face[1] = face[2] = face[3] = 0;
    if (p->clip && p->clip->n)
        have = clip_ray(p, r, b, blo, bhi, ov, sv, have, kg, k0, k1, face);
    have = geom_cut(have, kg, *k0, k1);
    if (!(face[3] > 0))
        return have;
    if (!have || face[3] >= *ert) { /* the face alone */
        memcpy(acc, face, 4 * sizeof *face);
        return 0;
    }
    *ert = (*ert - face[3]) / (1 - face[3]);
    return 2;
}

/* acc = face OVER acc (premultiplied) */
static inline void face_over(const float face[4], float acc[4])
{
    float w = 1 - face[3];
    for (int c = 0; c < 4; c++)
        acc[c] = face[c] + w * acc[c];
}

/* A projection (trex_blend): one ray at a time, clipped as in composite
 * (no cut faces), each into what trex_render_brick's tiles hold. */
static uint64_t project_brick(const struct trex_render_params *p, const struct trex_brick_data *b,
                              const int32_t fp[4], float *out, struct ray *r, const double blo[3],
                              const double bhi[3], const double vinv[3])
{
    const struct trex_camera *c = p->cam;
    int mode = (int)p->q.blend, extra = (p->clip && p->clip->n) || p->geom_depth;
    trex_project_fn project = trex_project_scalar[b->vbytes == 2][b->missing != 0];
    float none = mode == TREX_BLEND_MINIP ? 1e30f : -1.0f;
    float bound = mode == TREX_BLEND_MINIP ? (float)b->qmin : (float)b->qmax;
    uint32_t fw = (uint32_t)(fp[2] - fp[0]);
    uint64_t n = 0;
    for (int32_t y = fp[1]; y < fp[3]; y++)
        for (int32_t x = fp[0]; x < fp[2]; x++) {
            if (p->cancel && atomic_load_explicit(p->cancel, memory_order_relaxed))
                return n;
            float *acc = out + 4 * ((size_t)(y - fp[1]) * fw + (uint32_t)(x - fp[0]));
            acc[0] = acc[1] = acc[2] = acc[3] = 0;
            float m = p->extreme_in ? p->extreme_in[(size_t)y * p->alpha_stride + (uint32_t)x]
                                    : none;
            if (mode == TREX_BLEND_MIP ? m >= bound : mode == TREX_BLEND_MINIP && m <= bound)
                continue; /* this brick cannot pass what the ray found before */
            double o[3], d[3];
            trex_camera_ray(c, x, y, o, d);
            double shift = p->q.jitter ? jitter(x, y, p->step, o, d) : 0;
            voxel_ray(p->vol, vinv, p->step, o, d, r->ov, r->sv);
            int64_t k0, k1;
            int have = sample_range(r->ov, r->sv, blo, bhi, &k0, &k1);
            float face[4], ert = 2; /* (no cut faces in a projection) */
            if (extra)
                have = ray_cut(p, r, b, blo, bhi, x, y, shift, r->ov, r->sv, have, &k0, &k1, face,
                               &ert, acc);
            if (have)
                n += project(r, k0, k1, mode, bound, m, acc);
        }
    return n;
}

/* Pixel (x, y) of a packet: its accumulator in the footprint's tile out
 * (fw wide) cleared, *ert its termination threshold after what lies in
 * front (alpha_in); NULL where the pixel is outside the footprint or
 * already hidden. */
static float *lane_pixel(const struct trex_render_params *p, const int32_t fp[4], float *out,
                         uint32_t fw, int32_t x, int32_t y, float *ert)
{
    *ert = p->q.ert;
    if (x >= fp[2] || y >= fp[3])
        return NULL;
    float *acc = out + 4 * ((size_t)(y - fp[1]) * fw + (uint32_t)(x - fp[0]));
    acc[0] = acc[1] = acc[2] = acc[3] = 0;
    if (p->alpha_in && p->q.ert < 1) {
        float a0 = p->alpha_in[(size_t)y * p->alpha_stride + (uint32_t)x];
        if (a0 >= p->q.ert)
            return NULL;
        *ert = (p->q.ert - a0) / (1 - a0);
    }
    return acc;
}

/* The lanes of the plain path's loop a choice gives on this CPU and
 * build: 16 (AVX-512), 8 (AVX2) or 0 (scalar). */
static int simd_lanes(enum trex_simd want)
{
#ifdef TREX_HAVE_SIMD_PATHS
    if (want == TREX_SIMD_SCALAR || !__builtin_cpu_supports("avx2"))
        return 0;
    return want != TREX_SIMD_AVX2 && __builtin_cpu_supports("avx512f") ? 16 : 8;
#else
    (void)want;
    return 0;
#endif
}

const char *trex_simd_loop(enum trex_simd want)
{
    int lanes = simd_lanes(want);
    return lanes == 16 ? "avx512" : lanes == 8 ? "avx2" : "scalar";
}

uint64_t trex_render_brick(const struct trex_render_params *p, const struct trex_brick_data *b,
                           const int32_t fp[4], float *out)
{
    const struct trex_camera *c = p->cam;
    const struct trex_volume *v = p->vol;
    double blo[3], bhi[3];
    trex_brick_extent(v, b->lo, b->hi, blo, bhi);
    struct ray r = {.data = b->data, .sx = b->stride[0], .sy = b->stride[1], .sz = b->stride[2],
                    .ftab = p->tf->fent, .fine = (float)p->tf->fine, .ert = p->q.ert,
                    .pre = p->preint, .ka = p->q.ka, .kd = p->q.kd, .ks = p->q.ks,
                    .shin = p->q.shininess, .empty = b->empty, .ghost = b->ghost};
    memcpy(r.ncell, b->ncell, sizeof r.ncell);
    double vinv[3];
    for (int a = 0; a < 3; a++) {
        vinv[a] = 1 / v->spacing[a];
        r.base[a] = (double)b->lo[a] - b->ghost;
        r.smax[a] = b->sdims[a] - 1.000001;
        r.gscale[a] = (float)(1 / v->spacing[a]);
    }
    r.qtop = p->tf->n ? (float)(p->tf->n - 1) : 0;
    if (p->q.blend != TREX_BLEND_COMPOSITE)
        return project_brick(p, b, fp, out, &r, blo, bhi, vinv);
    /* gradients: for lighting, for gradient opacity, or both */
    int grad = p->q.shade || p->q.gmax > 0;
    r.lit = p->q.shade != 0;
    if (p->q.gmax > 0) {
        r.gmin = p->q.gmin;
        r.ginv = p->q.gmax > p->q.gmin ? 1 / (p->q.gmax - p->q.gmin) : 1e30f;
        r.dvalue = (float)p->dvalue;
    }
    r.headlight = !(p->q.light[0] || p->q.light[1] || p->q.light[2]);
    if (!r.headlight) {
        double len = sqrt(p->q.light[0] * p->q.light[0] + p->q.light[1] * p->q.light[1] +
                          p->q.light[2] * p->q.light[2]);
        for (int a = 0; a < 3; a++)
            r.light[a] = (float)(p->q.light[a] / len);
    }
    trex_march_fn march = (b->missing ? trex_march_scalar_missing : trex_march_scalar)
        [b->vbytes == 2][grad][p->preint != NULL];
    uint32_t fw = (uint32_t)(fp[2] - fp[0]);
    uint64_t n = 0;
    /* a ray's samples cut by planes or surfaces */
    int extra = (p->clip && p->clip->n) || p->geom_depth;
#ifdef TREX_HAVE_SIMD_PATHS
    int lanes = !grad && !p->preint && !b->missing && b->stride[2] * b->sdims[2] < (1u << 30)
                    ? simd_lanes(p->q.simd)
                    : 0;
    if (lanes) {
        /* a packet is a tile of 4 x (lanes / 4) pixels: neighbouring rays
         * cross the same macro-cells, so the lanes stay busy together */
        const int tw = 4, th = lanes / 4;
        /* the plain case, no jitter, no cuts: a packet's rays set up at once */
        const int setv = !extra && !p->q.jitter;
        for (int32_t y0 = fp[1]; y0 < fp[3]; y0 += th)
            for (int32_t x0 = fp[0]; x0 < fp[2]; x0 += tw) {
                if (p->cancel && atomic_load_explicit(p->cancel, memory_order_relaxed))
                    return n;
                struct packet pk;
                float *outp[PACKET_MAX], faces[PACKET_MAX][4];
                uint32_t withface = 0; /* lanes with a cut face in front */
                int64_t k0s[PACKET_MAX], k1s[PACKET_MAX];
                int any = 0;
                int64_t kmin = INT64_MAX;
                if (setv) {
                    uint32_t want = 0;
                    float *accs[PACKET_MAX];
                    for (int l = 0; l < PACKET_MAX; l++) {
                        outp[l] = NULL;
                        accs[l] = l < lanes ? lane_pixel(p, fp, out, fw, x0 + l % tw, y0 + l / tw,
                                                         &pk.ert[l])
                                            : NULL;
                        want |= (uint32_t)(accs[l] != NULL) << l;
                    }
                    struct ray_tile tl = {c, v->origin, vinv, p->step, blo, bhi, x0, y0};
                    uint32_t got = want ? trex_setup_tile(&tl, lanes, want, &pk, k0s, k1s) : 0;
                    for (int l = 0; l < lanes; l++)
                        if (got >> l & 1) {
                            outp[l] = accs[l];
                            any = 1;
                            kmin = k0s[l] < kmin ? k0s[l] : kmin;
                        }
                }
                for (int l = 0; l < PACKET_MAX && !setv; l++) {
                    int32_t x = x0 + l % tw, y = y0 + l / tw;
                    outp[l] = NULL;
                    k0s[l] = 1, k1s[l] = 0; /* empty */
                    pk.ert[l] = p->q.ert;
                    pk.jinv[l] = 0;
                    for (int a = 0; a < 3; a++)
                        pk.inv[a][l] = pk.up[a][l] = 0;
                    for (int a = 0; a < 3; a++)
                        pk.ov[a][l] = pk.sv[a][l] = 0;
                    float *acc = l < lanes ? lane_pixel(p, fp, out, fw, x, y, &pk.ert[l]) : NULL;
                    if (!acc)
                        continue;
                    double o[3], d[3], ovl[3], svl[3];
                    trex_camera_ray(c, x, y, o, d);
                    double shift = p->q.jitter ? jitter(x, y, p->step, o, d) : 0;
                    voxel_ray(v, vinv, p->step, o, d, ovl, svl);
                    int have = sample_range(ovl, svl, blo, bhi, &k0s[l], &k1s[l]);
                    if (extra) {
                        have = ray_cut(p, &r, b, blo, bhi, x, y, shift, ovl, svl, have, &k0s[l],
                                        &k1s[l], faces[l], &pk.ert[l], acc);
                        withface |= (uint32_t)(have > 1) << l;
                    }
                    if (!have)
                        continue;
                    double m = 0;
                    for (int a = 0; a < 3; a++) {
                        pk.ov[a][l] = ovl[a];
                        pk.sv[a][l] = svl[a];
                        m = fabs(svl[a]) > m ? fabs(svl[a]) : m;
                    }
                    /* the jump helpers: a jump of n samples moves at most
                     * n * m voxels per axis */
                    pk.jinv[l] = m > 0 ? (float)(1 / m) : 0;
                    for (int a = 0; a < 3; a++) {
                        pk.inv[a][l] = svl[a] != 0 ? (float)(1 / svl[a]) : 1e30f;
                        pk.up[a][l] = svl[a] >= 0;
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
                    n += lanes == 16 ? trex_march16(&r, &pk, (int)b->vbytes, outp)
                                     : trex_march8(&r, &pk, (int)b->vbytes, outp);
                } else {
                    for (int l = 0; l < lanes; l++) /* absurdly long rays: one at a time */
                        if (outp[l]) {
                            for (int a = 0; a < 3; a++)
                                r.ov[a] = pk.ov[a][l], r.sv[a] = pk.sv[a][l];
                            r.ert = pk.ert[l];
                            n += march(&r, k0s[l], k1s[l], outp[l]);
                        }
                }
                for (int l = 0; withface && l < lanes; l++)
                    if (withface >> l & 1)
                        face_over(faces[l], outp[l]);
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
            r.ert = p->q.ert;
            if (p->alpha_in && p->q.ert < 1) {
                float a0 = p->alpha_in[(size_t)y * p->alpha_stride + (uint32_t)x];
                if (a0 >= p->q.ert)
                    continue; /* hidden behind what is in front */
                r.ert = (p->q.ert - a0) / (1 - a0);
            }
            double o[3], d[3];
            trex_camera_ray(c, x, y, o, d);
            double shift = p->q.jitter ? jitter(x, y, p->step, o, d) : 0;
            voxel_ray(v, vinv, p->step, o, d, r.ov, r.sv);
            if (r.pre) { /* the last segment ends at the volume's face or a surface */
                volume_span(v, r.ov, r.sv, &r.kin, &r.kout);
                r.kout = fmin(r.kout, geom_k(p, x, y, shift));
            }
            for (int a = 0; a < 3; a++)
                r.dir[a] = (float)d[a];
            if (r.lit && !r.headlight) { /* the half vector of light and eye: l - d */
                double h[3] = {r.light[0] - d[0], r.light[1] - d[1], r.light[2] - d[2]};
                double hl = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
                for (int a = 0; a < 3; a++)
                    r.half[a] = hl > 0 ? (float)(h[a] / hl) : 0;
            }
            int64_t k0, k1;
            int have = sample_range(r.ov, r.sv, blo, bhi, &k0, &k1);
            float face[4];
            if (extra)
                have = ray_cut(p, &r, b, blo, bhi, x, y, shift, r.ov, r.sv, have, &k0, &k1, face,
                               &r.ert, acc);
            if (have)
                n += march(&r, k0, k1, acc);
            if (have == 2)
                face_over(face, acc);
        }
    return n;
}
