/* The scalar ray loops: one ray at a time, every feature (shading,
 * pre-integration, empty-space skipping, early termination); one
 * instantiation per voxel type, shading and pre-integration. */
#include "raycast_priv.h"

#include <math.h>
#include <string.h>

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

/* The same over a brick with missing voxels (code 0, no data): the
 * weights of the valid corners are renormalised (the value is their
 * weighted mean), and the sample is missing (OK = 0) when they sum below
 * one half: nearer missing data than valid data.  The gradient is the
 * trilinear one with every missing corner taking the sample's value.
 * docs/RENDER.md, "Missing values". */
#define SAMPLE_MISSING(T, R, S, Q, OK, WANT_G, G)                                           \
    do {                                                                                    \
        int ix_ = (int)(S)[0], iy_ = (int)(S)[1], iz_ = (int)(S)[2];                        \
        float fx = (float)((S)[0] - ix_), fy = (float)((S)[1] - iy_),                       \
              fz = (float)((S)[2] - iz_);                                                   \
        const unsigned char *c0 = (R)->data + ix_ * (R)->sx + iy_ * (R)->sy + iz_ * (R)->sz; \
        size_t sx_ = (R)->sx, sy_ = (R)->sy, sz_ = (R)->sz;                                 \
        float v_[8] = {*(const T *)c0, *(const T *)(c0 + sx_), *(const T *)(c0 + sy_),      \
                       *(const T *)(c0 + sx_ + sy_), *(const T *)(c0 + sz_),                 \
                       *(const T *)(c0 + sx_ + sz_), *(const T *)(c0 + sy_ + sz_),           \
                       *(const T *)(c0 + sx_ + sy_ + sz_)};                                  \
        float wx_[2] = {1 - fx, fx}, wy_[2] = {1 - fy, fy}, wz_[2] = {1 - fz, fz};          \
        float wsum_ = 0, vsum_ = 0;                                                         \
        for (int c_ = 0; c_ < 8; c_++) {                                                    \
            float w_ = wx_[c_ & 1] * wy_[(c_ >> 1) & 1] * wz_[c_ >> 2];                     \
            if (v_[c_] != 0) {                                                              \
                wsum_ += w_;                                                                \
                vsum_ += w_ * v_[c_];                                                       \
            }                                                                               \
        }                                                                                   \
        (OK) = wsum_ >= 0.5f;                                                               \
        (Q) = (OK) ? vsum_ / wsum_ : 0;                                                     \
        if ((OK) && (WANT_G)) {                                                             \
            for (int c_ = 0; c_ < 8; c_++)                                                  \
                v_[c_] = v_[c_] != 0 ? v_[c_] : (Q);                                        \
            float *g_ = (G);                                                                \
            float a00 = v_[0] + fx * (v_[1] - v_[0]), a10 = v_[2] + fx * (v_[3] - v_[2]);   \
            float a01 = v_[4] + fx * (v_[5] - v_[4]), a11 = v_[6] + fx * (v_[7] - v_[6]);   \
            float b0 = a00 + fy * (a10 - a00), b1 = a01 + fy * (a11 - a01);                 \
            float dx00 = v_[1] - v_[0], dx10 = v_[3] - v_[2], dx01 = v_[5] - v_[4],         \
                  dx11 = v_[7] - v_[6];                                                     \
            float dx0 = dx00 + fy * (dx10 - dx00), dx1 = dx01 + fy * (dx11 - dx01);         \
            g_[0] = dx0 + fz * (dx1 - dx0);                                                 \
            g_[1] = (a10 - a00) + fz * ((a11 - a01) - (a10 - a00));                         \
            g_[2] = b1 - b0;                                                                \
        }                                                                                   \
    } while (0)

static inline void classify_in(const float *tab, float qtop, float q, float e[4])
{
    q = q < qtop ? q : qtop; /* q >= 0: an interpolation of codes */
    int qi = (int)q;         /* <= n - 1; entry qi + 1 exists */
    float fq = q - (float)qi;
    const float *t = tab + 4 * qi;
    for (int c = 0; c < 4; c++)
        e[c] = t[c] + fq * (t[4 + c] - t[c]);
}

/* The march's classification: the fine table's entry nearest q (the
 * vector loops compute the same index with the same float operations). */
static inline void classify(const struct ray *r, float q, float e[4])
{
    q = q < r->qtop ? q : r->qtop;
    trex_tf_entry_rgba(r->ftab + (int)(q * r->fine + 0.5f), e);
}

void trex_face_sample(const struct ray *r, const float *tab, const double u[3], int u16,
                      int missing, float e[4])
{
    double s[3];
    for (int i = 0; i < 3; i++) {
        s[i] = u[i] - r->base[i];
        s[i] = s[i] < 0 ? 0 : s[i] > r->smax[i] ? r->smax[i] : s[i];
    }
    float q;
    int ok = 1;
    if (missing && u16)
        SAMPLE_MISSING(uint16_t, r, s, q, ok, 0, (float *)NULL);
    else if (missing)
        SAMPLE_MISSING(uint8_t, r, s, q, ok, 0, (float *)NULL);
    else if (u16)
        SAMPLE(uint16_t, r, s, q, 0, (float *)NULL);
    else
        SAMPLE(uint8_t, r, s, q, 0, (float *)NULL);
    if (!ok) {
        e[0] = e[1] = e[2] = e[3] = 0;
        return;
    }
    classify_in(tab, r->qtop, q, e);
}

/* The gradient's part: opacity modulated by its magnitude (gradient
 * opacity), then Blinn-Phong, two-sided (a volume's gradient has either
 * sign): diffuse |n . l|, specular |n . h|^shininess.  With the light at
 * the eye the half vector is the view direction, so both use |n . d|. */
static inline void shade(const struct ray *r, const float g[3], float e[4])
{
    float n[3] = {g[0] * r->gscale[0], g[1] * r->gscale[1], g[2] * r->gscale[2]};
    float len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    if (r->ginv > 0) {
        float m = (sqrtf(len2) * r->dvalue - r->gmin) * r->ginv;
        m = m > 0 ? (m < 1 ? m : 1) : 0;
        for (int c = 0; c < 4; c++)
            e[c] *= m;
    }
    if (!r->lit)
        return;
    const float *l = r->headlight ? r->dir : r->light;
    float ndl = len2 > 1e-12f ? fabsf(n[0] * l[0] + n[1] * l[1] + n[2] * l[2]) / sqrtf(len2)
                              : 1.0f; /* no gradient: lit as if facing the light */
    float ndh = r->headlight || !(len2 > 1e-12f)
                    ? ndl
                    : fabsf(n[0] * r->half[0] + n[1] * r->half[1] + n[2] * r->half[2]) /
                          sqrtf(len2);
    float lit = r->ka + r->kd * ndl, spec = r->ks * powf(ndh, r->shin) * e[3];
    for (int c = 0; c < 3; c++)
        e[c] = e[c] * lit + spec;
}

/* One loop per (voxel type, shading, pre-integration, missing voxels): the
 * options cost nothing when off.  With MISS, samples come from
 * SAMPLE_MISSING: a missing sample has no opacity, and a pre-integrated
 * segment with a missing end none either.  Pre-integrated, sample k ends
 * the segment from k - 1; the ray's first segment in the volume starts
 * where it enters (r->kin) and its last ends where it leaves (r->kout),
 * so the segments cover exactly the part of the ray inside the volume. */
#define DEFINE_MARCH(NAME, T, SHADE, PREINT, MISS)                                          \
    static uint64_t NAME(const struct ray *r, int64_t k0, int64_t k1, float acc[4])         \
    {                                                                                       \
        float prev = 0;                                                                     \
        int prev_ok = 1;                                                                    \
        double part = 1; /* the next segment's length, in steps */                          \
        uint64_t ns = 0;                                                                    \
        if (PREINT) {                                                                       \
            /* the value at the sample before k0 (or where the ray enters the volume,       \
             * if after it), on this ray, clamped into the brick */                         \
            double s[3], kp = (double)(k0 - 1);                                             \
            if (kp < r->kin) {                                                              \
                part = (double)k0 - r->kin;                                                 \
                kp = r->kin;                                                                \
            }                                                                               \
            for (int i = 0; i < 3; i++) {                                                   \
                s[i] = r->ov[i] + kp * r->sv[i] - r->base[i];                               \
                s[i] = s[i] < 0 ? 0 : s[i] > r->smax[i] ? r->smax[i] : s[i];                \
            }                                                                               \
            if (MISS)                                                                       \
                SAMPLE_MISSING(T, r, s, prev, prev_ok, 0, (float *)NULL);                   \
            else                                                                            \
                SAMPLE(T, r, s, prev, 0, (float *)NULL);                                    \
        }                                                                                   \
        /* pre-integrated, one more pass: the tail to where the ray leaves */               \
        int64_t kend = k1;                                                                  \
        if (PREINT && (double)(k1 + 1) > r->kout && r->kout > (double)k1)                   \
            kend = k1 + 1;                                                                  \
        for (int64_t k = k0; k <= kend; k++) {                                              \
            double s[3];                                                                    \
            int tail = PREINT && k > k1;                                                    \
            for (int i = 0; i < 3; i++) {                                                   \
                s[i] = r->ov[i] + (tail ? r->kout : (double)k) * r->sv[i] - r->base[i];     \
                if (tail)                                                                   \
                    s[i] = s[i] < 0 ? 0 : s[i] > r->smax[i] ? r->smax[i] : s[i];            \
            }                                                                               \
            if (tail)                                                                       \
                part = r->kout - (double)k1;                                                \
            if (!PREINT && r->empty) {                                                      \
                int64_t kn = skip_empty(r, s, k);                                           \
                if (kn != k) {                                                              \
                    k = kn - 1; /* the samples skipped have no opacity */                   \
                    continue;                                                               \
                }                                                                           \
            }                                                                               \
            float q, g[3], e[4];                                                            \
            int ok = 1;                                                                     \
            ns++;                                                                           \
            if (MISS)                                                                       \
                SAMPLE_MISSING(T, r, s, q, ok, SHADE, g);                                   \
            else                                                                            \
                SAMPLE(T, r, s, q, SHADE, g);                                               \
            if (PREINT) {                                                                   \
                if (ok && prev_ok)                                                          \
                    trex_preint_segment_r(r->pre, prev, q, r->pre->ratio * part, e);        \
                else                                                                        \
                    e[3] = 0;                                                               \
                prev = q;                                                                   \
                prev_ok = ok;                                                               \
                part = 1;                                                                   \
            } else if (ok)                                                                  \
                classify(r, q, e);                                                          \
            else                                                                            \
                e[3] = 0;                                                                   \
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
            if (PREINT && r->empty && !tail) {                                              \
                /* in an empty cell: on to its last sample (or k1), whose segment from   \
                 * this one has both ends in the cell and no opacity */                     \
                int64_t to = skip_empty(r, s, k) - 2;                                       \
                to = to < k1 - 1 ? to : k1 - 1;                                             \
                k = to > k ? to : k;                                                        \
            }                                                                               \
        }                                                                                   \
        return ns;                                                                          \
    }

DEFINE_MARCH(march_u8, uint8_t, 0, 0, 0)
DEFINE_MARCH(march_u16, uint16_t, 0, 0, 0)
DEFINE_MARCH(march_u8_s, uint8_t, 1, 0, 0)
DEFINE_MARCH(march_u16_s, uint16_t, 1, 0, 0)
DEFINE_MARCH(march_u8_p, uint8_t, 0, 1, 0)
DEFINE_MARCH(march_u16_p, uint16_t, 0, 1, 0)
DEFINE_MARCH(march_u8_sp, uint8_t, 1, 1, 0)
DEFINE_MARCH(march_u16_sp, uint16_t, 1, 1, 0)
DEFINE_MARCH(march_u8_m, uint8_t, 0, 0, 1)
DEFINE_MARCH(march_u16_m, uint16_t, 0, 0, 1)
DEFINE_MARCH(march_u8_sm, uint8_t, 1, 0, 1)
DEFINE_MARCH(march_u16_sm, uint16_t, 1, 0, 1)
DEFINE_MARCH(march_u8_pm, uint8_t, 0, 1, 1)
DEFINE_MARCH(march_u16_pm, uint16_t, 0, 1, 1)
DEFINE_MARCH(march_u8_spm, uint8_t, 1, 1, 1)
DEFINE_MARCH(march_u16_spm, uint16_t, 1, 1, 1)

const trex_march_fn trex_march_scalar_missing[2][2][2] = {
    {{march_u8_m, march_u8_pm}, {march_u8_sm, march_u8_spm}},
    {{march_u16_m, march_u16_pm}, {march_u16_sm, march_u16_spm}}};

const trex_march_fn trex_march_scalar[2][2][2] = {
    {{march_u8, march_u8_p}, {march_u8_s, march_u8_sp}},
    {{march_u16, march_u16_p}, {march_u16_s, march_u16_sp}}};

/* The projections (trex_blend): the extreme or the sum of the codes of
 * the samples k0..k1 with data, into out as trex_render_brick's tiles hold
 * them.  A maximum that reaches `bound` (the brick's largest code) stops
 * the ray: no later sample can pass it (likewise a minimum at its
 * smallest).  No macro-cells: they classify opacity, which a projection
 * does not accumulate. */
#define DEFINE_PROJECT(NAME, T, MISS)                                                       \
    static uint64_t NAME(const struct ray *r, int64_t k0, int64_t k1, int mode, float bound, \
                         float m, float out[4])                                             \
    {                                                                                       \
        uint64_t ns = 0;                                                                    \
        double sum = 0;                                                                     \
        uint64_t cnt = 0;                                                                   \
        for (int64_t k = k0; k <= k1; k++) {                                                \
            double s[3];                                                                    \
            for (int i = 0; i < 3; i++)                                                     \
                s[i] = r->ov[i] + (double)k * r->sv[i] - r->base[i];                        \
            float q;                                                                        \
            int ok = 1;                                                                     \
            ns++;                                                                           \
            if (MISS)                                                                       \
                SAMPLE_MISSING(T, r, s, q, ok, 0, (float *)NULL);                           \
            else                                                                            \
                SAMPLE(T, r, s, q, 0, (float *)NULL);                                       \
            if (!ok)                                                                        \
                continue;                                                                   \
            cnt++;                                                                          \
            if (mode == TREX_BLEND_MIP) {                                                   \
                m = q > m ? q : m;                                                          \
                if (m >= bound)                                                             \
                    break;                                                                  \
            } else if (mode == TREX_BLEND_MINIP) {                                          \
                m = q < m ? q : m;                                                          \
                if (m <= bound)                                                             \
                    break;                                                                  \
            } else                                                                          \
                sum += q;                                                                   \
        }                                                                                   \
        out[0] = out[1] = out[2] = out[3] = 0;                                              \
        if (cnt) {                                                                          \
            out[0] = mode == TREX_BLEND_AVERAGE ? (float)sum : m;                           \
            out[1] = mode == TREX_BLEND_AVERAGE ? (float)cnt : 0;                           \
            out[3] = 1;                                                                     \
        }                                                                                   \
        return ns;                                                                          \
    }

DEFINE_PROJECT(project_u8, uint8_t, 0)
DEFINE_PROJECT(project_u16, uint16_t, 0)
DEFINE_PROJECT(project_u8_m, uint8_t, 1)
DEFINE_PROJECT(project_u16_m, uint16_t, 1)

const trex_project_fn trex_project_scalar[2][2] = {{project_u8, project_u8_m},
                                                   {project_u16, project_u16_m}};
