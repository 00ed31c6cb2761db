/* trex io: value types of source data, the quantization map from physical
 * values to 8/12/16-bit codes, its statistics, and range scans. */
#ifndef TREX_QUANT_H
#define TREX_QUANT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- value types of source data ---------------------------------- */
enum trex_dtype {
    TREX_DT_U8,
    TREX_DT_I8,
    TREX_DT_U16,
    TREX_DT_I16,
    TREX_DT_U32,
    TREX_DT_I32,
    TREX_DT_F32,
    TREX_DT_F64,
    TREX_DT_COUNT
};
size_t trex_dtype_size(enum trex_dtype t);
const char *trex_dtype_name(enum trex_dtype t);
/* v as type t (host order) at out; -1, nothing written, when t is an
 * integer type and v is not an integer in its range. */
int trex_dtype_put(enum trex_dtype t, double v, void *out);
/* Parses "u8", "int16", "float", "double", ... ; -EINVAL if unknown. */
int trex_dtype_parse(const char *s, enum trex_dtype *out);

/* ---- quantization map --------------------------------------------- */
enum trex_map_kind { TREX_MAP_LINEAR = 0, TREX_MAP_LOG = 1 };

/* Physical value v  ->  code q in [0, qmax], qmax = 2^bits - 1.
 *   linear: q = round((v - lo) / (hi - lo) * qmax)
 *   log:    q = round((log10 v - log10 lo) / (log10 hi - log10 lo) * qmax)
 * Values outside [lo, hi] clamp; NaN maps to 0; +Inf to qmax, -Inf to 0;
 * in log mode v <= 0 maps to 0.  lo == hi maps everything finite to 0.
 * The outcome of each special value is counted in trex_qstats. */
struct trex_qmap {
    enum trex_map_kind kind;
    unsigned bits;   /* 8, 12 or 16 */
    double lo, hi;   /* physical range (log: both > 0) */
    uint32_t first;  /* 1: code 0 is "missing" (no data) and the values use
                        codes 1..qmax; 0: no missing code (trex_qmap_init) */
    /* derived by trex_qmap_init: */
    uint32_t qmax;
    double a, s;     /* q = (f(v) - a) * s, f = identity or log10 */
};
int trex_qmap_init(struct trex_qmap *m, enum trex_map_kind kind, unsigned bits,
                   double lo, double hi);
/* The same with code 0 reserved for missing voxels when first == 1: the
 * values map onto codes 1..qmax, NaN (a missing voxel) onto 0. */
int trex_qmap_init_first(struct trex_qmap *m, enum trex_map_kind kind, unsigned bits,
                         double lo, double hi, uint32_t first);
/* The map over stored values s whose physical values are scale * s +
 * shift (NIfTI scl_slope/scl_inter, CF scale_factor/add_offset): the same
 * codes for the same physical values.  -EDOM for scale <= 0, or a log map
 * with a shift (log does not commute with it). */
int trex_qmap_unscale(const struct trex_qmap *m, double scale, double shift,
                      struct trex_qmap *stored);
/* Code for one value; no counting. */
uint32_t trex_qmap_code(const struct trex_qmap *m, double v);
/* How many of the n stored words (vbytes 1 or 2) are codes above qmax: a
 * 12-bit store's payload can hold any 16-bit word, and a checksum only
 * says the bytes are the ones written.  Readers saturate such codes to
 * qmax; `trex verify` reports them. */
uint64_t trex_codes_above(const void *payload, size_t n, unsigned vbytes, uint32_t qmax);
/* Physical value of code q (the centre of its bin); NaN for the missing
 * code. */
double trex_qmap_value(const struct trex_qmap *m, uint32_t q);

struct trex_qstats {
    uint64_t voxels;
    uint64_t nan, pinf, ninf;
    uint64_t below, above;   /* finite values clamped to lo / hi */
    uint64_t nonpos;         /* log map: finite values <= 0 */
};
void trex_qstats_add(struct trex_qstats *acc, const struct trex_qstats *s);

/* Quantize n values of type t (in host byte order unless `swap`) at src
 * into codes (uint8_t if bits == 8, else uint16_t) at dst.  Adds to st. */
void trex_quantize(const struct trex_qmap *m, enum trex_dtype t, int swap,
                   const void *src, void *dst, size_t n,
                   struct trex_qstats *st);

/* Running range of finite values (and the least positive one, for log). */
struct trex_range {
    double min, max;       /* of finite values; min > max when none */
    double min_pos;        /* least finite value > 0; +Inf when none */
    uint64_t nan, pinf, ninf, voxels;
    uint64_t nonint;       /* finite values that are not integers */
};
void trex_range_init(struct trex_range *r);
void trex_range_scan(struct trex_range *r, enum trex_dtype t, int swap,
                     const void *src, size_t n);
void trex_range_merge(struct trex_range *acc, const struct trex_range *r);

#ifdef __cplusplus
}
#endif
#endif
