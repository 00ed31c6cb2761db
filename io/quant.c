/* The quantization map: physical values <-> codes of 8, 12 or 16 bits.
 *
 * Numerics.  The linear map is q = (clamp(v) - lo) * qmax / (hi - lo).
 * Clamping first keeps v - lo within [0, hi - lo].  hi - lo itself can
 * overflow (lo = -1e308, hi = 1e308) or be denormal (a range of 1e-320),
 * where qmax / (hi - lo) overflows; both cases take a long-double path
 * (x87 extended has a 15-bit exponent, so neither can happen there).  The
 * log map works on log10 values, whose range is always modest. */
#include "io_priv.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <string.h>

int trex_qmap_init_first(struct trex_qmap *m, enum trex_map_kind kind, unsigned bits,
                         double lo, double hi, uint32_t first)
{
    memset(m, 0, sizeof *m);
    if (bits != 8 && bits != 12 && bits != 16)
        return -EINVAL;
    if (!isfinite(lo) || !isfinite(hi) || lo > hi || first > 1)
        return -EINVAL;
    if (kind == TREX_MAP_LOG && !(lo > 0))
        return -EDOM;
    if (kind != TREX_MAP_LINEAR && kind != TREX_MAP_LOG)
        return -EINVAL;
    m->kind = kind;
    m->bits = bits;
    m->lo = lo;
    m->hi = hi;
    m->qmax = (1u << bits) - 1;
    m->first = first;
    double span = m->qmax - first;
    if (kind == TREX_MAP_LOG) {
        m->a = log10(lo);
        double d = log10(hi) - m->a;
        m->s = d > 0 ? span / d : 0;
    } else {
        m->a = lo;
        double d = hi - lo;
        /* s == 0 selects the exact path (constant map or unsafe scale). */
        m->s = (isfinite(d) && d >= DBL_MIN * 0x1p60 && isfinite(span / d)) ? span / d : 0;
    }
    return 0;
}

int trex_qmap_init(struct trex_qmap *m, enum trex_map_kind kind, unsigned bits, double lo,
                   double hi)
{
    return trex_qmap_init_first(m, kind, bits, lo, hi, 0);
}

static inline uint32_t round_code(double x, uint32_t qmax)
{
    if (!(x > 0))
        return 0;
    uint32_t q = (uint32_t)(x + 0.5);
    return q > qmax ? qmax : q;
}

/* Code of a finite value already known to lie in [lo, hi]. */
static inline uint32_t code_in_range(const struct trex_qmap *m, double v)
{
    uint32_t span = m->qmax - m->first;
    if (m->kind == TREX_MAP_LOG)
        return m->first + round_code((log10(v) - m->a) * m->s, span);
    if (m->s != 0)
        return m->first + round_code((v - m->a) * m->s, span);
    if (m->hi == m->lo)
        return m->first;
    long double t = ((long double)v - m->lo) / ((long double)m->hi - m->lo);
    return m->first + round_code((double)(t * span), span);
}

int trex_qmap_unscale(const struct trex_qmap *m, double scale, double shift,
                      struct trex_qmap *stored)
{
    if (!(scale > 0) || !isfinite(scale) || !isfinite(shift))
        return -EDOM;
    if (m->kind == TREX_MAP_LOG) {
        if (shift != 0)
            return -EDOM;
        return trex_qmap_init_first(stored, m->kind, m->bits, m->lo / scale, m->hi / scale,
                                    m->first);
    }
    return trex_qmap_init_first(stored, m->kind, m->bits, (m->lo - shift) / scale,
                                (m->hi - shift) / scale, m->first);
}

uint32_t trex_qmap_code(const struct trex_qmap *m, double v)
{
    if (isnan(v))
        return 0; /* the missing code, when the map has one */
    if (m->kind == TREX_MAP_LOG && v <= 0)
        return m->first;
    if (v < m->lo)
        return m->first;
    if (v > m->hi)
        return m->qmax;
    return code_in_range(m, v);
}

double trex_qmap_value(const struct trex_qmap *m, uint32_t q)
{
    if (q > m->qmax)
        q = m->qmax;
    if (q < m->first)
        return NAN; /* missing */
    uint32_t span = m->qmax - m->first;
    long double t = span ? (long double)(q - m->first) / span : 0;
    if (m->kind == TREX_MAP_LOG) {
        long double la = log10l((long double)m->lo), lb = log10l((long double)m->hi);
        double v = (double)powl(10.0L, la + t * (lb - la));
        return v < m->lo ? m->lo : v > m->hi ? m->hi : v;
    }
    long double v = (long double)m->lo + t * ((long double)m->hi - m->lo);
    return (double)v;
}

void trex_qstats_add(struct trex_qstats *acc, const struct trex_qstats *s)
{
    acc->voxels += s->voxels;
    acc->nan += s->nan;
    acc->pinf += s->pinf;
    acc->ninf += s->ninf;
    acc->below += s->below;
    acc->above += s->above;
    acc->nonpos += s->nonpos;
}

/* Per-value classification with counting; the common case (finite, in
 * range) costs two compares. */
static inline uint32_t code_count(const struct trex_qmap *m, double v,
                                  struct trex_qstats *st)
{
    if (v >= m->lo && v <= m->hi) /* a log map has lo > 0: v is positive */
        return code_in_range(m, v);
    if (isnan(v)) {
        st->nan++;
        return 0;
    }
    if (isinf(v)) {
        if (v > 0) {
            st->pinf++;
            return m->qmax;
        }
        st->ninf++;
        return m->first;
    }
    if (m->kind == TREX_MAP_LOG && v <= 0) {
        st->nonpos++;
        return m->first;
    }
    if (v < m->lo) {
        st->below++;
        return m->first;
    }
    st->above++;
    return m->qmax;
}

static inline uint16_t bswap16(uint16_t v) { return __builtin_bswap16(v); }
static inline uint32_t bswap32(uint32_t v) { return __builtin_bswap32(v); }
static inline uint64_t bswap64(uint64_t v) { return __builtin_bswap64(v); }

/* Load element i of type t as double, byte-swapping when asked. */
static inline double load(enum trex_dtype t, int swap, const void *src, size_t i)
{
    switch (t) {
    case TREX_DT_U8:
        return ((const uint8_t *)src)[i];
    case TREX_DT_I8:
        return ((const int8_t *)src)[i];
    case TREX_DT_U16: {
        uint16_t v;
        memcpy(&v, (const char *)src + 2 * i, 2);
        return swap ? bswap16(v) : v;
    }
    case TREX_DT_I16: {
        uint16_t v;
        memcpy(&v, (const char *)src + 2 * i, 2);
        return (int16_t)(swap ? bswap16(v) : v);
    }
    case TREX_DT_U32: {
        uint32_t v;
        memcpy(&v, (const char *)src + 4 * i, 4);
        return swap ? bswap32(v) : v;
    }
    case TREX_DT_I32: {
        uint32_t v;
        memcpy(&v, (const char *)src + 4 * i, 4);
        return (int32_t)(swap ? bswap32(v) : v);
    }
    case TREX_DT_F32: {
        uint32_t v;
        float f;
        memcpy(&v, (const char *)src + 4 * i, 4);
        if (swap)
            v = bswap32(v);
        memcpy(&f, &v, 4);
        return f;
    }
    case TREX_DT_F64: {
        uint64_t v;
        double d;
        memcpy(&v, (const char *)src + 8 * i, 8);
        if (swap)
            v = bswap64(v);
        memcpy(&d, &v, 8);
        return d;
    }
    default:
        return NAN;
    }
}

/* One loop per (type, code width) so the switch in load() folds away. */
#define QUANT_LOOP(T, OUT)                                                   \
    do {                                                                     \
        OUT *o = dst;                                                        \
        for (size_t i = 0; i < n; i++)                                       \
            o[i] = (OUT)code_count(m, load(T, swap, src, i), &s);            \
    } while (0)

#define QUANT_TYPE(T)                                                        \
    case T:                                                                  \
        if (m->bits == 8)                                                    \
            QUANT_LOOP(T, uint8_t);                                          \
        else                                                                 \
            QUANT_LOOP(T, uint16_t);                                         \
        break

/* The common case, linear map with a safe scale, without branches so the
 * compiler vectorizes it: NaN and out-of-range values are selected away
 * and counted with compares.  Gives the same codes as code_count(). */
#define FAST_LOOP(T, OUT)                                                    \
    do {                                                                     \
        OUT *o = dst;                                                        \
        for (size_t i = 0; i < n; i++) {                                     \
            double v = load(T, 0, src, i);                                   \
            int isn = v != v, lo_ = v < lo, hi_ = v > hi;                    \
            double x = (v - a) * sc + f0;                                    \
            x = lo_ ? f0 : x;                                                \
            x = hi_ ? qm : x;                                                \
            x = isn ? 0.0 : x;                                               \
            o[i] = (OUT)(int32_t)(x + 0.5);                                  \
            nnan += isn;                                                     \
            nlo += lo_;                                                      \
            nhi += hi_;                                                      \
            npinf += v == INFINITY;                                          \
            nninf += v == -INFINITY;                                         \
        }                                                                    \
    } while (0)

#define FAST_TYPE(T)                                                         \
    case T:                                                                  \
        if (m->bits == 8)                                                    \
            FAST_LOOP(T, uint8_t);                                           \
        else                                                                 \
            FAST_LOOP(T, uint16_t);                                          \
        break

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
static void quantize_fast(const struct trex_qmap *m, enum trex_dtype t, const void *src,
                          void *dst, size_t n, struct trex_qstats *st)
{
    const double lo = m->lo, hi = m->hi, a = m->a, sc = m->s, qm = m->qmax, f0 = m->first;
    uint64_t nnan = 0, nlo = 0, nhi = 0, npinf = 0, nninf = 0;
    switch (t) {
        FAST_TYPE(TREX_DT_U8);
        FAST_TYPE(TREX_DT_I8);
        FAST_TYPE(TREX_DT_U16);
        FAST_TYPE(TREX_DT_I16);
        FAST_TYPE(TREX_DT_U32);
        FAST_TYPE(TREX_DT_I32);
        FAST_TYPE(TREX_DT_F32);
        FAST_TYPE(TREX_DT_F64);
    default:
        break;
    }
    st->voxels += n;
    st->nan += nnan;
    st->pinf += npinf;
    st->ninf += nninf;
    st->below += nlo - nninf;
    st->above += nhi - npinf;
}

void trex_quantize(const struct trex_qmap *m, enum trex_dtype t, int swap,
                   const void *src, void *dst, size_t n, struct trex_qstats *st)
{
    if (m->kind == TREX_MAP_LINEAR && m->s != 0 && !swap) {
        quantize_fast(m, t, src, dst, n, st);
        return;
    }
    struct trex_qstats s = {0};
    switch (t) {
        QUANT_TYPE(TREX_DT_U8);
        QUANT_TYPE(TREX_DT_I8);
        QUANT_TYPE(TREX_DT_U16);
        QUANT_TYPE(TREX_DT_I16);
        QUANT_TYPE(TREX_DT_U32);
        QUANT_TYPE(TREX_DT_I32);
        QUANT_TYPE(TREX_DT_F32);
        QUANT_TYPE(TREX_DT_F64);
    default:
        break;
    }
    s.voxels = n;
    trex_qstats_add(st, &s);
}

void trex_range_init(struct trex_range *r)
{
    memset(r, 0, sizeof *r);
    r->min = INFINITY;
    r->max = -INFINITY;
    r->min_pos = INFINITY;
}

/* Four lanes at a time with GCC/clang vector extensions (compilers do not
 * vectorize min/max reductions that must honour NaN): non-finite values
 * are replaced by the neutral element, selected with compare masks.
 * v - v is 0 exactly for finite v. */
typedef double v4d __attribute__((vector_size(32)));
typedef int64_t v4i __attribute__((vector_size(32)));

#define vsel(m, a, b) ((v4d)(((m) & (v4i)(a)) | (~(m) & (v4i)(b))))

#define RANGE_LOOP(T)                                                        \
    case T:                                                                  \
        for (; i + 4 <= n; i += 4) {                                         \
            v4d v = {load(T, swap, src, i), load(T, swap, src, i + 1),       \
                     load(T, swap, src, i + 2), load(T, swap, src, i + 3)};  \
            v4i fin = (v - v) == zero;                                       \
            v4d a = vsel(fin, v, pinf), b = vsel(fin, v, minf);              \
            v4d c = vsel(fin & (v > zero), v, pinf);                         \
            vmn = vsel(a < vmn, a, vmn);                                     \
            vmx = vsel(b > vmx, b, vmx);                                     \
            vmp = vsel(c < vmp, c, vmp);                                     \
            cnan -= v != v;                                                  \
            cpinf -= v == pinf;                                              \
            cninf -= v == minf;                                              \
        }                                                                    \
        for (; i < n; i++) {                                                 \
            double v = load(T, swap, src, i);                                \
            if (isfinite(v)) {                                               \
                mn = v < mn ? v : mn;                                        \
                mx = v > mx ? v : mx;                                        \
                mp = v > 0 && v < mp ? v : mp;                               \
            } else if (isnan(v))                                             \
                nnan++;                                                      \
            else if (v > 0)                                                  \
                npinf++;                                                     \
            else                                                             \
                nninf++;                                                     \
        }                                                                    \
        break

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void trex_range_scan(struct trex_range *r, enum trex_dtype t, int swap,
                     const void *src, size_t n)
{
    double mn = r->min, mx = r->max, mp = r->min_pos;
    uint64_t nnan = 0, npinf = 0, nninf = 0;
    const v4d zero = {0, 0, 0, 0}, pinf = {INFINITY, INFINITY, INFINITY, INFINITY},
              minf = -pinf;
    v4d vmn = pinf, vmx = minf, vmp = pinf;
    v4i cnan = {0}, cpinf = {0}, cninf = {0};
    size_t i = 0;
    switch (t) {
        RANGE_LOOP(TREX_DT_U8);
        RANGE_LOOP(TREX_DT_I8);
        RANGE_LOOP(TREX_DT_U16);
        RANGE_LOOP(TREX_DT_I16);
        RANGE_LOOP(TREX_DT_U32);
        RANGE_LOOP(TREX_DT_I32);
        RANGE_LOOP(TREX_DT_F32);
        RANGE_LOOP(TREX_DT_F64);
    default:
        break;
    }
    for (int k = 0; k < 4; k++) {
        mn = vmn[k] < mn ? vmn[k] : mn;
        mx = vmx[k] > mx ? vmx[k] : mx;
        mp = vmp[k] < mp ? vmp[k] : mp;
        nnan += (uint64_t)cnan[k];
        npinf += (uint64_t)cpinf[k];
        nninf += (uint64_t)cninf[k];
    }
    /* finite values that are not integers (float types; integers are) */
    if (t == TREX_DT_F32 || t == TREX_DT_F64) {
        uint64_t ni = 0;
        for (size_t j = 0; j < n; j++) {
            double v = load(t, swap, src, j);
            ni += isfinite(v) && v != nearbyint(v);
        }
        r->nonint += ni;
    }
    r->min = mn;
    r->max = mx;
    r->min_pos = mp;
    r->nan += nnan;
    r->pinf += npinf;
    r->ninf += nninf;
    r->voxels += n;
}

void trex_range_merge(struct trex_range *acc, const struct trex_range *r)
{
    if (r->min < acc->min)
        acc->min = r->min;
    if (r->max > acc->max)
        acc->max = r->max;
    if (r->min_pos < acc->min_pos)
        acc->min_pos = r->min_pos;
    acc->nan += r->nan;
    acc->pinf += r->pinf;
    acc->ninf += r->ninf;
    acc->nonint += r->nonint;
    acc->voxels += r->voxels;
}

uint64_t trex_codes_above(const void *payload, size_t n, unsigned vbytes, uint32_t qmax)
{
    uint64_t c = 0;
    if (vbytes == 1) {
        const uint8_t *v = payload;
        for (size_t i = 0; i < n; i++)
            c += v[i] > qmax;
    } else {
        const uint16_t *v = payload;
        for (size_t i = 0; i < n; i++)
            c += v[i] > qmax;
    }
    return c;
}

/* One loop per stored type, over blocks from the end (the output is as
 * wide as the input or wider, in place): a block is copied out as doubles,
 * then tested with a fixed number of compares (the missing values padded
 * with NaN, which equals nothing), a loop the compiler vectorizes. */
enum { EXPAND_BLOCK = 1024 };
#define EXPAND_LOOP(ST, CT, OUT)                                                 \
    do {                                                                         \
        OUT *o = buf;                                                            \
        double d[EXPAND_BLOCK];                                                  \
        for (size_t end = n; end > 0;) {                                         \
            size_t b = end > EXPAND_BLOCK ? end - EXPAND_BLOCK : 0, len = end - b; \
            if (swap)                                                            \
                for (size_t i = 0; i < len; i++)                                 \
                    d[i] = load(ST, 1, buf, b + i);                              \
            else                                                                 \
                for (size_t i = 0; i < len; i++)                                 \
                    d[i] = (double)((const CT *)buf)[b + i];                     \
            for (size_t i = 0; i < len; i++) {                                   \
                double v = d[i];                                                 \
                int miss = (v != v) | (v < lo) | (v > hi);                       \
                for (unsigned k = 0; k < TREX_MAX_MISSING; k++)                  \
                    miss |= v == vals[k];                                        \
                o[b + i] = miss ? (OUT)NAN : (OUT)v;                             \
            }                                                                    \
            end = b;                                                             \
        }                                                                        \
    } while (0)

#define EXPAND_TYPE(ST, CT)                                                      \
    case ST:                                                                     \
        if (out == TREX_DT_F32)                                                  \
            EXPAND_LOOP(ST, CT, float);                                          \
        else                                                                     \
            EXPAND_LOOP(ST, CT, double);                                         \
        break

/* x as a float rounded up (dir > 0) or down, so that for every float v,
 * (double)v < x is v < up(x) and (double)v > x is v > down(x). */
static float float_toward(double x, int dir)
{
    if (x != x)
        return NAN;
    if (x > FLT_MAX)
        return dir > 0 || x == INFINITY ? INFINITY : FLT_MAX;
    if (x < -FLT_MAX)
        return dir < 0 || x == -INFINITY ? -INFINITY : -FLT_MAX;
    float f = (float)x;
    if (dir > 0 && (double)f < x)
        f = nextafterf(f, INFINITY);
    if (dir < 0 && (double)f > x)
        f = nextafterf(f, -INFINITY);
    return f;
}

/* float stored, float read, host order (NetCDF's float variables with
 * their default fill): the same tests in floats, twice as wide a vector.
 * A missing value no float equals is dropped. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
static void expand_f32(const struct trex_missing *m, float *p, size_t n)
{
    float vals[TREX_MAX_MISSING], lo = float_toward(m->lo, 1), hi = float_toward(m->hi, -1);
    unsigned nv = 0;
    for (unsigned k = 0; k < m->nvalues; k++)
        if (fabs(m->values[k]) <= FLT_MAX || isinf(m->values[k]))
            if ((double)(float)m->values[k] == m->values[k])
                vals[nv++] = (float)m->values[k];
    while (nv < TREX_MAX_MISSING)
        vals[nv++] = NAN;
    for (size_t i = 0; i < n; i++) {
        float v = p[i];
        int miss = (v != v) | (v < lo) | (v > hi);
        for (unsigned k = 0; k < TREX_MAX_MISSING; k++)
            miss |= v == vals[k];
        p[i] = miss ? NAN : v;
    }
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void trex_missing_expand(const struct trex_missing *m, enum trex_dtype st, int swap, void *buf,
                         size_t n, enum trex_dtype out)
{
    if (st == TREX_DT_F32 && out == TREX_DT_F32 && !swap) {
        expand_f32(m, buf, n);
        return;
    }
    double vals[TREX_MAX_MISSING], lo = m->lo, hi = m->hi;
    for (unsigned k = 0; k < TREX_MAX_MISSING; k++)
        vals[k] = k < m->nvalues ? m->values[k] : NAN;
    switch (st) {
        EXPAND_TYPE(TREX_DT_U8, uint8_t);
        EXPAND_TYPE(TREX_DT_I8, int8_t);
        EXPAND_TYPE(TREX_DT_U16, uint16_t);
        EXPAND_TYPE(TREX_DT_I16, int16_t);
        EXPAND_TYPE(TREX_DT_U32, uint32_t);
        EXPAND_TYPE(TREX_DT_I32, int32_t);
        EXPAND_TYPE(TREX_DT_F32, float);
        EXPAND_TYPE(TREX_DT_F64, double);
    default:
        break;
    }
}
