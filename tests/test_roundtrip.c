/* convert -> export round trips through the CLI.
 *
 * Each input type is given data whose codes are known exactly: with
 * --range LO:LO+QMAX the map is q = v - LO, so integer-valued inputs come
 * back bit for bit (float inputs, which reserve code 0 for missing voxels:
 * --range LO:LO+QMAX-1 and q = v - LO + 1).  Shapes cover dims that are not multiples of the
 * brick, 1x1x1, 1xNxM and Nx1x1; encodings cover raw (both endians, with a
 * header), NRRD raw/gzip, attached/detached, 3-D per file and 4-D.  A
 * random float series checks the half-step bound of automatic ranges. */
#include "harness.h"
#include "trex_io.h"

#include <math.h>
#include <zlib.h>

static const char *trex;
static const char *dir;

struct shape {
    uint32_t x, y, z, brick;
};

/* The value of voxel i at step t, as an integer offset from LO, within
 * [0, qmax]; a few special positions become NaN/Inf for float types. */
static uint32_t pattern(size_t i, uint32_t t, uint32_t qmax)
{
    return (uint32_t)((i * 2654435761u + t * 40503u + (i >> 3)) % (qmax + 1));
}

static void put_value(enum trex_dtype dt, void *buf, size_t i, double v, int big)
{
    unsigned char tmp[8];
    size_t n = trex_dtype_size(dt);
    switch (dt) {
    case TREX_DT_U8: tmp[0] = (uint8_t)v; break;
    case TREX_DT_I8: { int8_t x = (int8_t)v; memcpy(tmp, &x, 1); break; }
    case TREX_DT_U16: { uint16_t x = (uint16_t)v; memcpy(tmp, &x, 2); break; }
    case TREX_DT_I16: { int16_t x = (int16_t)v; memcpy(tmp, &x, 2); break; }
    case TREX_DT_U32: { uint32_t x = (uint32_t)v; memcpy(tmp, &x, 4); break; }
    case TREX_DT_I32: { int32_t x = (int32_t)v; memcpy(tmp, &x, 4); break; }
    case TREX_DT_F32: { float x = (float)v; memcpy(tmp, &x, 4); break; }
    case TREX_DT_F64: memcpy(tmp, &v, 8); break;
    default: break;
    }
    if (big)
        for (size_t k = 0; k < n / 2; k++) {
            unsigned char c = tmp[k];
            tmp[k] = tmp[n - 1 - k];
            tmp[n - 1 - k] = c;
        }
    memcpy((char *)buf + i * n, tmp, n);
}

struct tcase {
    enum trex_dtype dt;
    unsigned bits;
    double lo;
};

static const struct tcase cases[] = {
    {TREX_DT_U8, 8, 0},        {TREX_DT_I8, 8, -128},     {TREX_DT_U16, 16, 0},
    {TREX_DT_I16, 16, -32768}, {TREX_DT_U32, 16, 100000}, {TREX_DT_I32, 16, -70000},
    {TREX_DT_F32, 12, -1000},  {TREX_DT_F64, 12, 1e6},    {TREX_DT_U16, 12, 10},
    {TREX_DT_F32, 8, 3},
};

enum enc { ENC_RAW, ENC_RAW_BIG, ENC_RAW_HDR, ENC_NRRD, ENC_NRRD_GZ, ENC_NRRD_DETACHED,
           ENC_NRRD_4D };
static const char *enc_name[] = {"raw", "raw-big", "raw-hdr", "nrrd", "nrrd-gz",
                                 "nrrd-detached", "nrrd-4d"};

static unsigned char *gzip_buf(const void *src, size_t n, size_t *out_n)
{
    z_stream z;
    memset(&z, 0, sizeof z);
    REQUIRE(deflateInit2(&z, 6, Z_DEFLATED, 31, 8, Z_DEFAULT_STRATEGY) == Z_OK, "deflate");
    size_t cap = deflateBound(&z, n) + 64;
    unsigned char *out = malloc(cap);
    z.next_in = (unsigned char *)src;
    z.avail_in = (uInt)n;
    z.next_out = out;
    z.avail_out = (uInt)cap;
    REQUIRE(deflate(&z, Z_FINISH) == Z_STREAM_END, "deflate finish");
    *out_n = z.total_out;
    deflateEnd(&z);
    return out;
}

static const char *nrrd_type(enum trex_dtype dt)
{
    static const char *n[] = {"uint8", "int8", "uint16", "int16", "uint32", "int32", "float",
                              "double"};
    return n[dt];
}

/* Write the input files; returns the list of paths for the command line. */
static char *write_inputs(const struct tcase *c, const struct shape *s, uint32_t steps,
                          enum enc enc, const char *tag, uint16_t **expect)
{
    size_t nvox = (size_t)s->x * s->y * s->z, ts = trex_dtype_size(c->dt);
    uint32_t qmax = (1u << c->bits) - 1;
    int isfloat = c->dt == TREX_DT_F32 || c->dt == TREX_DT_F64;
    char *list = strdup("");
    unsigned char *all = malloc(nvox * ts * steps);
    for (uint32_t t = 0; t < steps; t++) {
        unsigned char *buf = all + t * nvox * ts;
        for (size_t i = 0; i < nvox; i++) {
            /* float input reserves code 0 for missing voxels (NaN): its
             * values take codes 1..qmax, the range [lo, lo + qmax - 1] */
            uint32_t q = pattern(i, t, qmax - (uint32_t)isfloat);
            double v = c->lo + q;
            q += (uint32_t)isfloat;
            if (isfloat && i % 17 == 5) {
                v = i % 3 == 0 ? NAN : i % 3 == 1 ? INFINITY : -INFINITY;
                q = isnan(v) ? 0 : v > 0 ? qmax : 1;
            }
            expect[t][i] = (uint16_t)q;
            put_value(c->dt, buf, i, v, enc == ENC_RAW_BIG);
        }
        if (enc == ENC_NRRD_4D)
            continue;
        char *path = t_fmt("%s/%s-%u.%s", dir, tag, t,
                           enc <= ENC_RAW_HDR ? "raw" : enc == ENC_NRRD_DETACHED ? "nhdr" : "nrrd");
        if (enc <= ENC_RAW_HDR) {
            size_t hdr = enc == ENC_RAW_HDR ? 123 : 0;
            unsigned char *b = calloc(1, hdr + nvox * ts);
            memset(b, 0xAB, hdr);
            memcpy(b + hdr, buf, nvox * ts);
            REQUIRE(t_write_file(path, b, hdr + nvox * ts) == 0, "write");
            free(b);
        } else {
            char *h = t_fmt("NRRD0004\n# test\ntype: %s\ndimension: 3\nsizes: %u %u %u\n"
                            "endian: little\nencoding: %s\nspacings: 0.5 2 1\n%s%s%s\n",
                            nrrd_type(c->dt), s->x, s->y, s->z,
                            enc == ENC_NRRD_GZ ? "gzip" : "raw",
                            enc == ENC_NRRD_DETACHED ? "data file: " : "",
                            enc == ENC_NRRD_DETACHED ? tag : "",
                            enc == ENC_NRRD_DETACHED ? t_tmp("-%u.data\n", t) : "");
            size_t hl = strlen(h), dl = nvox * ts;
            unsigned char *data = buf;
            if (enc == ENC_NRRD_GZ)
                data = gzip_buf(buf, nvox * ts, &dl);
            if (enc == ENC_NRRD_DETACHED) {
                REQUIRE(t_write_file(path, h, hl) == 0, "write");
                char *dp = t_fmt("%s/%s-%u.data", dir, tag, t);
                REQUIRE(t_write_file(dp, data, dl) == 0, "write");
                free(dp);
            } else {
                unsigned char *b = malloc(hl + dl);
                memcpy(b, h, hl);
                memcpy(b + hl, data, dl);
                REQUIRE(t_write_file(path, b, hl + dl) == 0, "write");
                free(b);
            }
            if (data != buf)
                free(data);
            free(h);
        }
        char *nl = t_fmt("%s %s", list, path);
        free(list);
        list = nl;
        free(path);
    }
    if (enc == ENC_NRRD_4D) {
        char *path = t_fmt("%s/%s-4d.nrrd", dir, tag);
        char *h = t_fmt("NRRD0005\ntype: %s\ndimension: 4\nsizes: %u %u %u %u\nendian: little\n"
                        "encoding: raw\n\n",
                        nrrd_type(c->dt), s->x, s->y, s->z, steps);
        size_t hl = strlen(h), dl = nvox * ts * steps;
        unsigned char *b = malloc(hl + dl);
        memcpy(b, h, hl);
        memcpy(b + hl, all, dl);
        REQUIRE(t_write_file(path, b, hl + dl) == 0, "write");
        free(b);
        free(h);
        free(list);
        list = path;
    }
    free(all);
    return list;
}

static void roundtrip(const struct tcase *c, const struct shape *s, enum enc enc, int threads)
{
    uint32_t steps = 3;
    size_t nvox = (size_t)s->x * s->y * s->z;
    uint16_t *expect[3];
    for (int t = 0; t < 3; t++)
        expect[t] = malloc(nvox * 2);
    char tag[96];
    snprintf(tag, sizeof tag, "%s-%u-%ux%ux%u-%s", trex_dtype_name(c->dt), c->bits, s->x, s->y,
             s->z, enc_name[enc]);
    char *inputs = write_inputs(c, s, steps, enc, tag, expect);
    uint32_t qmax = (1u << c->bits) - 1;
    char *store = t_fmt("%s/%s.trex", dir, tag);
    char *raw_opts = enc <= ENC_RAW_HDR
                         ? t_fmt("--dims %u,%u,%u --type %s%s%s", s->x, s->y, s->z,
                                 trex_dtype_name(c->dt), enc == ENC_RAW_BIG ? " --endian big" : "",
                                 enc == ENC_RAW_HDR ? " --header-bytes 123" : "")
                         : strdup("");
    int isfloat = c->dt == TREX_DT_F32 || c->dt == TREX_DT_F64;
    int rc = t_run("%s convert %s %s --bits %u --range %.17g:%.17g --brick %u --threads %d -o %s",
                   trex, inputs, raw_opts, c->bits, c->lo, c->lo + qmax - isfloat, s->brick,
                   threads, store);
    CHECK(rc == 0, "%s: convert failed (%d): %s", tag, rc, t_last_err);
    if (rc == 0) {
        for (uint32_t t = 0; t < steps; t++) {
            char *out = t_fmt("%s/%s-out%u.raw", dir, tag, t);
            rc = t_run("%s export %s -t %u -o %s", trex, store, t, out);
            CHECK(rc == 0, "%s: export failed: %s", tag, t_last_err);
            size_t n = 0;
            unsigned char *got = t_read_file(out, &n);
            size_t vb = c->bits == 8 ? 1 : 2;
            CHECK(got && n == nvox * vb, "%s: export size %zu, expected %zu", tag, n, nvox * vb);
            if (got && n == nvox * vb) {
                size_t bad = 0, first = 0;
                for (size_t i = 0; i < nvox; i++) {
                    uint32_t q = vb == 1 ? got[i] : ((uint16_t *)got)[i];
                    if (q != expect[t][i] && !bad++)
                        first = i;
                }
                CHECK(bad == 0, "%s step %u: %zu voxels differ, first at %zu: %u vs %u", tag, t,
                      bad, first,
                      vb == 1 ? got[first] : ((uint16_t *)got)[first], expect[t][first]);
            }
            free(got);
            unlink(out);
            free(out);
        }
        /* A box of the last step. */
        if (s->x > 2 && s->y > 1) {
            char *out = t_fmt("%s/%s-box.raw", dir, tag);
            uint32_t x0 = 1, x1 = s->x - 1, y0 = s->y / 2, y1 = s->y, z0 = 0, z1 = s->z;
            rc = t_run("%s export %s -t 2 --box %u,%u,%u,%u,%u,%u --type u16 -o %s", trex, store,
                       x0, y0, z0, x1, y1, z1, out);
            CHECK(rc == 0, "%s: box export: %s", tag, t_last_err);
            size_t n = 0;
            uint16_t *got = t_read_file(out, &n);
            size_t bw = x1 - x0, bh = y1 - y0, bd = z1 - z0;
            CHECK(got && n == bw * bh * bd * 2, "%s: box size %zu", tag, n);
            for (size_t k = 0; got && n == bw * bh * bd * 2 && k < bd; k++)
                for (size_t j = 0; j < bh; j++)
                    for (size_t i = 0; i < bw; i++) {
                        size_t src = ((z0 + k) * s->y + y0 + j) * s->x + x0 + i;
                        if (got[(k * bh + j) * bw + i] != expect[2][src]) {
                            CHECK(0, "%s: box voxel %zu,%zu,%zu", tag, i, j, k);
                            k = bd;
                            j = bh;
                            break;
                        }
                    }
            free(got);
            free(out);
        }
    }
    t_run("rm -rf %s %s/%s*", store, dir, tag);
    free(store);
    free(raw_opts);
    free(inputs);
    for (int t = 0; t < 3; t++)
        free(expect[t]);
}

/* Random floats with automatic range: exported f32 within half a step. */
static void half_step(unsigned bits)
{
    uint32_t X = 29, Y = 17, Z = 11, steps = 2;
    size_t n = (size_t)X * Y * Z;
    float *v = malloc(n * 4 * steps);
    uint64_t seed = 1234 + bits;
    double lo = INFINITY, hi = -INFINITY;
    char *list = strdup("");
    for (uint32_t t = 0; t < steps; t++) {
        for (size_t i = 0; i < n; i++) {
            double u = (double)(t_rand(&seed) >> 11) * 0x1p-53;
            float x = (float)(-3.7 + 1234.5 * u * u);
            v[t * n + i] = x;
            lo = x < lo ? x : lo;
            hi = x > hi ? x : hi;
        }
        char *p = t_fmt("%s/hs%u-%u.raw", dir, bits, t);
        REQUIRE(t_write_file(p, v + t * n, n * 4) == 0, "write");
        char *nl = t_fmt("%s %s", list, p);
        free(list);
        list = nl;
        free(p);
    }
    char *store = t_fmt("%s/hs%u.trex", dir, bits);
    int rc = t_run("%s convert %s --dims %u,%u,%u --type f32 --bits %u --brick 8 -o %s", trex, list,
                   X, Y, Z, bits, store);
    CHECK(rc == 0, "half-step convert: %s", t_last_err);
    double hs = 0.5 * (hi - lo) / ((1u << bits) - 1);
    for (uint32_t t = 0; rc == 0 && t < steps; t++) {
        char *out = t_fmt("%s/hs%u-out.raw", dir, bits);
        CHECK(t_run("%s export %s -t %u --type f32 -o %s --force", trex, store, t, out) == 0,
              "export: %s", t_last_err);
        size_t len;
        float *got = t_read_file(out, &len);
        REQUIRE(got && len == n * 4, "export size");
        double worst = 0;
        for (size_t i = 0; i < n; i++) {
            double err = fabs((double)got[i] - v[t * n + i]);
            worst = err > worst ? err : worst;
        }
        /* half a step, plus the f32 rounding of the exported value */
        double tol = hs * (1 + 1e-9) + fmax(fabs(lo), fabs(hi)) * 0x1p-24;
        CHECK(worst <= tol, "bits %u: error %g > %g", bits, worst, tol);
        CHECK(worst >= hs * 0.5, "bits %u: error %g suspiciously small vs %g", bits, worst, hs);
        free(got);
        free(out);
    }
    free(store);
    free(list);
    free(v);
}

/* Exact by default: integer input converted without --range (and
 * without --bits) keeps its values -- code = value - lo -- in the widths
 * convert picks (8 bits for 1-byte input, 12 when the range spans at most
 * 4095, else 16), and export --type f32 gives them back bit for bit;
 * where the type's whole range fits, the codes are the values.  Float
 * input, or --bits too narrow for the range, is quantized and the summary
 * says by how much at most. */
struct exact_case {
    enum trex_dtype dt;
    double min, max;     /* the data's range */
    const char *opts;    /* extra convert options */
    unsigned bits;       /* what convert must pick */
    double lo;           /* the map's lo (hi = lo + qmax) */
    int exact;
};

static void exact_default(const struct exact_case *c, size_t k)
{
    const uint32_t nx = 23, ny = 9, nz = 7;
    size_t n = (size_t)nx * ny * nz, vs = trex_dtype_size(c->dt);
    unsigned char *buf = malloc(n * vs);
    float *want = malloc(n * sizeof *want);
    REQUIRE(buf && want, "out of memory");
    for (size_t i = 0; i < n; i++) {
        /* the range's ends and a spread between (integers) */
        double v = i == 0 ? c->min : i == 1 ? c->max
                   : c->min + (double)((i * 2654435761u) % (uint64_t)(c->max - c->min + 1));
        put_value(c->dt, buf, i, v, 0);
        want[i] = (float)v;
    }
    char *in = t_fmt("%s/exact-%zu.raw", dir, k);
    char *store = t_fmt("%s/exact-%zu.trex", dir, k);
    char *out = t_fmt("%s/exact-%zu.f32", dir, k);
    REQUIRE(t_write_file(in, buf, n * vs) == 0, "write %s", in);
    char *log = t_fmt("%s/exact.log", dir);
    int rc = t_run("%s convert %s --dims %u,%u,%u --type %s %s -o %s > %s", trex, in, nx, ny, nz,
                   trex_dtype_name(c->dt), c->opts, store, log);
    CHECK(rc == 0, "%s: convert: %s", in, t_last_err);
    size_t ln = 0;
    char *summary = t_read_file(log, &ln);
    REQUIRE(summary, "no summary");
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(store, &s, &e) == 0, "%s", e.msg);
    const struct trex_manifest *m = trex_store_manifest(s);
    double qmax = (double)((1u << c->bits) - 1);
    CHECK(m->geom.bits == c->bits && m->map.bits == c->bits, "%s: %u bits (map %u), expected %u",
          trex_dtype_name(c->dt), m->geom.bits, m->map.bits, c->bits);
    if (c->exact)
        CHECK(m->map.lo == c->lo && m->map.hi == c->lo + qmax, "%s: map [%g, %g], expected [%g, %g]",
              trex_dtype_name(c->dt), m->map.lo, m->map.hi, c->lo, c->lo + qmax);
    CHECK(c->exact ? strstr(summary, "automatic: exact") && !strstr(summary, "largest error")
                   : strstr(summary, "largest error") && !strstr(summary, "automatic: exact"),
          "%s: the summary does not say %s: %s", trex_dtype_name(c->dt),
          c->exact ? "exact" : "the largest error", summary);
    trex_store_close(s);
    REQUIRE(t_run("%s export %s -t 0 --type f32 -o %s", trex, store, out) == 0, "export: %s",
            t_last_err);
    size_t on = 0;
    float *got = t_read_file(out, &on);
    REQUIRE(got && on == n * sizeof(float), "export size %zu", on);
    size_t bad = 0;
    double worst = 0;
    for (size_t i = 0; i < n; i++) {
        bad += got[i] != want[i];
        double d = fabs((double)got[i] - want[i]);
        worst = d > worst ? d : worst;
    }
    if (c->exact)
        CHECK(bad == 0, "%s [%g, %g]: %zu of %zu values differ after convert and export (worst %g)",
              trex_dtype_name(c->dt), c->min, c->max, bad, n, worst);
    else
        CHECK(worst <= (c->max - c->min) / qmax / 2 * (1 + 1e-6) + 1e-6 * fabs(c->max),
              "%s: lossy error %g is more than half a code", trex_dtype_name(c->dt), worst);
    free(got);
    /* in the input's own type: the input file's bytes (exact), or refused
     * with one line (lossy: the values are not integers) */
    if (c->dt != TREX_DT_F32 && c->dt != TREX_DT_F64) {
        char *own = t_fmt("%s/exact-%zu.own", dir, k);
        rc = t_run("%s export %s -t 0 --type %s --values -o %s", trex, store,
                   trex_dtype_name(c->dt), own);
        if (c->exact) {
            size_t bn = 0;
            unsigned char *b = t_read_file(own, &bn);
            CHECK(rc == 0 && b && bn == n * vs && !memcmp(b, buf, n * vs),
                  "%s: export --type %s --values is not the input bit for bit (rc %d: %s)",
                  trex_dtype_name(c->dt), trex_dtype_name(c->dt), rc, t_last_err);
            free(b);
        } else {
            CHECK(rc == 1 && strstr(t_last_err, "not an integer") && !t_exists(own),
                  "%s: a lossy store exported as %s: rc %d, '%s'", trex_dtype_name(c->dt),
                  trex_dtype_name(c->dt), rc, t_last_err);
        }
        free(own);
    }
    free(summary);
    free(buf);
    free(want);
    free(in);
    free(store);
    free(out);
    free(log);
}

static const struct exact_case exact_cases[] = {
    {TREX_DT_U8, 3, 200, "", 8, 0, 1},                 /* identity */
    {TREX_DT_I8, -100, 90, "", 8, -128, 1},             /* shifted identity */
    {TREX_DT_U16, 100, 3000, "", 12, 100, 1},          /* spans <= 4095: 12 bits */
    {TREX_DT_U16, 0, 60000, "", 16, 0, 1},             /* identity */
    {TREX_DT_I16, -1000, 2000, "", 12, -1000, 1},
    {TREX_DT_I16, -30000, 30000, "", 16, -32768, 1},
    {TREX_DT_U32, 100000, 150000, "", 16, 100000, 1},  /* 16 bits from min */
    {TREX_DT_I32, -7, 4000, "", 12, -7, 1},
    {TREX_DT_U16, 0, 60000, "--bits 8", 8, 0, 0},      /* too narrow: lossy */
    {TREX_DT_U32, 0, 1000000, "", 16, 0, 0},           /* too wide: lossy */
    {TREX_DT_F32, -5, 34, "", 12, -5, 1},              /* float, all integers: exact */
    {TREX_DT_F64, -5.5, 34.5, "", 12, 0, 0},           /* float, fractions: lossy */
};

/* info gives the world box of the voxel centres and its centre, so that
 * a camera can be placed: origin + [0, dims - 1] * spacing per axis. */
static void info_bounds(void)
{
    unsigned char buf[5 * 6 * 7] = {0};
    char *in = t_fmt("%s/bounds.raw", dir), *store = t_fmt("%s/bounds.trex", dir);
    char *json = t_fmt("%s/bounds.json", dir), *text = t_fmt("%s/bounds.txt", dir);
    REQUIRE(t_write_file(in, buf, sizeof buf) == 0, "write");
    REQUIRE(t_run("%s convert %s --dims 5,6,7 --type u8 --spacing 0.5,2,1 --origin -3,4,10 -o %s",
                  trex, in, store) == 0 &&
                t_run("%s info %s --json > %s", trex, store, json) == 0 &&
                t_run("%s info %s > %s", trex, store, text) == 0,
            "%s", t_last_err);
    size_t n;
    char *j = t_read_file(json, &n), *t = t_read_file(text, &n);
    REQUIRE(j && t, "info output");
    CHECK(strstr(j, "\"bounds\": [[-3, -1], [4, 14], [10, 16]], \"centre\": [-2, 9, 13]"),
          "info --json bounds: %s", j);
    CHECK(strstr(t, "bounds      x -3 .. -1, y 4 .. 14, z 10 .. 16") && strstr(t, "centre -2,9,13"),
          "info bounds: %s", t);
    free(j);
    free(t);
    free(in);
    free(store);
    free(json);
    free(text);
}

/* gzip-compressed raw input (told by gzip's magic) converts as the plain
 * file does, steps can come from a list file (@FILE, names relative to
 * it), and each bad case is one line naming the file: a trailer that is
 * not the size --dims needs, a truncated or corrupted stream, a list that
 * is missing, empty or names another list. */
static void gz_and_lists(void)
{
    enum { NX = 19, NY = 8, NZ = 5 };
    uint16_t v[NX * NY * NZ];
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        v[i] = (uint16_t)(1000 + (i * 2654435761u) % 3000);
    char *raw = t_fmt("%s/gz.raw", dir), *gz = t_fmt("%s/gz.raw.gz", dir);
    REQUIRE(t_write_file(raw, v, sizeof v) == 0, "write");
    gzFile g = gzopen(gz, "wb");
    REQUIRE(g && gzwrite(g, v, sizeof v) == (int)sizeof v && gzclose(g) == Z_OK, "gzip");
    const char *d = "--dims 19,8,5 --type u16";
    REQUIRE(t_run("mkdir -p %s/l && cp %s %s/l/a.raw && cp %s %s/l/b.raw.gz", dir, raw, dir, gz,
                  dir) == 0 &&
                t_write_file(t_keep(t_fmt("%s/l/steps.txt", dir)), "# two steps\na.raw\n\n  b.raw.gz \n",
                             31) == 0,
            "setup");
    int rc = t_run("%s convert %s %s -o %s/gz.trex", trex, gz, d, dir);
    CHECK(rc == 0, "gzip raw: %s", t_last_err);
    rc = t_run("%s convert @%s/l/steps.txt %s -o %s/list.trex", trex, dir, d, dir);
    CHECK(rc == 0, "list: %s", t_last_err);
    for (int t = 0; t < 2 && rc == 0; t++) {
        char *out = t_fmt("%s/list-%d.f32", dir, t);
        REQUIRE(t_run("%s export %s/list.trex -t %d --type f32 -o %s", trex, dir, t, out) == 0,
                "%s", t_last_err);
        size_t n;
        float *f = t_read_file(out, &n);
        size_t bad = 0;
        for (size_t i = 0; f && i < sizeof v / sizeof v[0]; i++)
            bad += f[i] != (float)v[i];
        CHECK(f && n == sizeof v * 2 && bad == 0, "list step %d: %zu values differ", t, bad);
        free(f);
        free(out);
    }
    /* bad inputs: one line naming the file */
    size_t n;
    unsigned char *z = t_read_file(gz, &n);
    REQUIRE(z && n > 40, "read gz");
    char *trunc = t_fmt("%s/trunc.raw.gz", dir), *bad = t_fmt("%s/bad.raw.gz", dir);
    REQUIRE(t_write_file(trunc, z, n / 2) == 0, "write");
    for (size_t i = 20; i < 28; i++)
        z[i] ^= 0x5a;
    REQUIRE(t_write_file(bad, z, n) == 0, "write");
    free(z);
    struct {
        const char *args, *file, *says;
    } bads[] = {
        {t_keep(t_fmt("%s --dims 19,8,6 --type u16", gz)), gz, "trailer says"},
        {t_keep(t_fmt("%s %s", trunc, d)), trunc, "truncated"},
        {t_keep(t_fmt("%s %s", bad, d)), bad, "gzip data"},
        {t_keep(t_fmt("@%s/l/none.txt %s", dir, d)), "none.txt", "(an input list)"},
    };
    for (size_t i = 0; i < sizeof bads / sizeof bads[0]; i++) {
        rc = t_run("%s convert %s -o %s/bad%zu.trex", trex, bads[i].args, dir, i);
        const char *nl = strchr(t_last_err, '\n');
        CHECK(rc == 1 && strstr(t_last_err, bads[i].file) && strstr(t_last_err, bads[i].says) &&
                  (!nl || !nl[1]) && !t_exists(t_tmp("%s/bad%zu.trex", dir, i)),
              "%s: rc %d, '%s'", bads[i].args, rc, t_last_err);
    }
    free(raw);
    free(gz);
    free(trunc);
    free(bad);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_roundtrip TREX");
    trex = argv[1];
    dir = t_tmpdir("roundtrip");
    const struct shape odd = {37, 21, 13, 8}, one = {1, 1, 1, 64}, slab = {1, 19, 23, 8},
                       line = {45, 1, 1, 16};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        roundtrip(&cases[i], &odd, ENC_RAW, 2);
    const struct shape *shapes[] = {&one, &slab, &line};
    for (int s = 0; s < 3; s++) {
        roundtrip(&cases[0], shapes[s], ENC_RAW, 2);
        roundtrip(&cases[6], shapes[s], ENC_RAW, 1);
    }
    for (int e = ENC_RAW_BIG; e <= ENC_NRRD_4D; e++) {
        roundtrip(&cases[3], &odd, (enum enc)e, 2);  /* i16 */
        roundtrip(&cases[7], &odd, (enum enc)e, 2);  /* f64 */
    }
    roundtrip(&cases[0], &odd, ENC_NRRD_GZ, 1);
    half_step(8);
    half_step(12);
    half_step(16);
    for (size_t i = 0; i < sizeof exact_cases / sizeof exact_cases[0]; i++)
        exact_default(&exact_cases[i], i);
    info_bounds();
    gz_and_lists();
    t_cleanup();
    return t_done();
}
