/* The synthetic fields of `trex gen`.
 *
 * rt: a Rayleigh-Taylor-like mixing layer.  Heavy fluid (density 3) lies
 * over light fluid (density 1), z up.  The interface height h(x, y, t) is a
 * sum of seeded Fourier modes whose amplitudes grow like exp(sqrt(k) t)
 * (the linear RT growth rate goes as sqrt(A g k)) and saturate at a
 * fraction of their wavelength, so small modes grow first and large ones
 * take over, and the mixing layer widens with t^2.  Inside the layer,
 * three octaves of value noise stand in for the small-scale mixing.
 * Densities are float and are quantized over [1, 3] like real data.
 *
 * box: 1 everywhere.  ramp: x / (X - 1).  shell: 1 where the distance from
 * the centre, in units of half the smallest dimension, is within 0.05 of
 * R(t) = 0.6 + 0.2 t, else 0.  Their renders have closed forms.
 *
 * extreme: every edge case of conversion: NaN, +Inf, -Inf voxels on a
 * sparse lattice, a constant region (z < Z/4: 42), denormals (y < Y/8),
 * and elsewhere values spread log-uniformly over 1e-30 .. 1e30; the fourth
 * step (index 3), when there is one, is entirely NaN.  Quantized on a log
 * map over [1e-30, 1e30]. */
#include "fields.h"
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *const kind_names[FIELD_COUNT] = {"rt", "box", "ramp", "shell", "extreme"};

int field_parse_kind(const char *s, enum field_kind *k)
{
    for (int i = 0; i < FIELD_COUNT; i++)
        if (!strcmp(s, kind_names[i])) {
            *k = (enum field_kind)i;
            return 0;
        }
    return -EINVAL;
}

const char *field_kind_name(enum field_kind k) { return kind_names[k]; }

void field_map(enum field_kind k, unsigned bits, struct trex_qmap *m)
{
    switch (k) {
    case FIELD_RT:
        trex_qmap_init(m, TREX_MAP_LINEAR, bits, 1.0, 3.0);
        break;
    case FIELD_EXTREME:
        trex_qmap_init(m, TREX_MAP_LOG, bits, 1e-30, 1e30);
        break;
    default:
        trex_qmap_init(m, TREX_MAP_LINEAR, bits, 0.0, 1.0);
        break;
    }
}

static uint64_t mix64(uint64_t x)
{
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ull;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebull;
    x ^= x >> 31;
    return x;
}

static double unit(uint64_t h) { return (double)(h >> 11) * 0x1p-53; }

/* Value noise on the integer lattice, smooth trilinear, in [-1, 1]. */
static double lattice(uint64_t seed, int64_t x, int64_t y, int64_t z)
{
    uint64_t h = mix64(seed ^ mix64((uint64_t)x * 0x9e3779b97f4a7c15ull ^
                                    mix64((uint64_t)y * 0xc2b2ae3d27d4eb4full ^
                                          mix64((uint64_t)z))));
    return 2 * unit(h) - 1;
}

static double smooth(double t) { return t * t * (3 - 2 * t); }

/* The lattice values noise3 needs for one octave, tabulated once per
 * series: the same numbers lattice() gives, without hashing per voxel. */
static int table_init(struct lattice_table *t, uint64_t seed, double scale)
{
    t->lo = -3;
    t->n = (int64_t)ceil(scale) + 7;
    t->v = malloc(sizeof(double) * (size_t)(t->n * t->n * t->n));
    if (!t->v)
        return -ENOMEM;
    for (int64_t z = 0; z < t->n; z++)
        for (int64_t y = 0; y < t->n; y++)
            for (int64_t x = 0; x < t->n; x++)
                t->v[(z * t->n + y) * t->n + x] = lattice(seed, x + t->lo, y + t->lo, z + t->lo);
    return 0;
}

static inline double table_at(const struct lattice_table *t, int64_t x, int64_t y, int64_t z)
{
    return t->v[((z - t->lo) * t->n + (y - t->lo)) * t->n + (x - t->lo)];
}

static double noise3(const struct lattice_table *t, double x, double y, double z)
{
    double fx = floor(x), fy = floor(y), fz = floor(z);
    int64_t ix = (int64_t)fx, iy = (int64_t)fy, iz = (int64_t)fz;
    double u = smooth(x - fx), v = smooth(y - fy), w = smooth(z - fz);
    double c[2][2][2];
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            for (int d = 0; d < 2; d++)
                c[a][b][d] = table_at(t, ix + a, iy + b, iz + d);
    double x00 = c[0][0][0] + u * (c[1][0][0] - c[0][0][0]);
    double x10 = c[0][1][0] + u * (c[1][1][0] - c[0][1][0]);
    double x01 = c[0][0][1] + u * (c[1][0][1] - c[0][0][1]);
    double x11 = c[0][1][1] + u * (c[1][1][1] - c[0][1][1]);
    double y0 = x00 + v * (x10 - x00), y1 = x01 + v * (x11 - x01);
    return y0 + w * (y1 - y0);
}

#define RT_MODES 24

struct rt_ctx {
    struct field *f;
    double kx[RT_MODES], ky[RT_MODES], ph[RT_MODES], amp[RT_MODES];
};

static int rt_row(void *p, size_t j, unsigned worker)
{
    (void)worker;
    struct rt_ctx *c = p;
    struct field *f = c->f;
    double y = (j + 0.5) / f->dims[1];
    for (uint32_t i = 0; i < f->dims[0]; i++) {
        double x = (i + 0.5) / f->dims[0], h = 0;
        for (int m = 0; m < RT_MODES; m++)
            h += c->amp[m] * cos(2 * M_PI * (c->kx[m] * x + c->ky[m] * y) + c->ph[m]);
        /* Spikes of heavy fluid fall further than bubbles rise. */
        if (h < 0)
            h *= 1.4;
        f->height[(size_t)j * f->dims[0] + i] = 0.5 + h;
    }
    return 0;
}

int field_begin_step(struct field *f, uint32_t t, unsigned threads)
{
    f->step = t;
    f->tau = f->steps > 1 ? (double)t / (f->steps - 1) : 0;
    if (f->kind != FIELD_RT)
        return 0;
    if (!f->height) {
        f->height = malloc(sizeof(double) * f->dims[0] * f->dims[1]);
        if (!f->height)
            return -ENOMEM;
        double sc = RT_NOISE_SCALE;
        for (int o = 0; o < RT_OCTAVES; o++, sc *= RT_NOISE_GAIN)
            if (table_init(&f->noise[o], f->seed + (uint64_t)o, sc) < 0)
                return -ENOMEM;
    }
    struct rt_ctx c = {.f = f};
    for (int m = 0; m < RT_MODES; m++) {
        uint64_t h = mix64(f->seed * 31 + (uint64_t)m + 1);
        /* wavenumbers 1..12 per axis, random orientation */
        double k = 1 + 11 * unit(mix64(h ^ 1)), th = 2 * M_PI * unit(mix64(h ^ 2));
        c.kx[m] = round(k * cos(th));
        c.ky[m] = round(k * sin(th));
        if (c.kx[m] == 0 && c.ky[m] == 0)
            c.kx[m] = 1;
        double kk = hypot(c.kx[m], c.ky[m]);
        c.ph[m] = 2 * M_PI * unit(mix64(h ^ 3));
        double a0 = 0.002 * (0.5 + unit(mix64(h ^ 4)));
        double grow = a0 * exp(4.0 * sqrt(kk) * f->tau), cap = 0.12 / kk;
        c.amp[m] = grow < cap ? grow : cap;
    }
    f->width = 0.01 + 0.2 * f->tau * f->tau;
    return trex_par_for(threads, f->dims[1], rt_row, &c);
}

void field_free(struct field *f)
{
    free(f->height);
    f->height = NULL;
    for (int o = 0; o < RT_OCTAVES; o++) {
        free(f->noise[o].v);
        f->noise[o].v = NULL;
    }
}

double field_value(const struct field *f, uint32_t i, uint32_t j, uint32_t k)
{
    double x = (i + 0.5) / f->dims[0], y = (j + 0.5) / f->dims[1], z = (k + 0.5) / f->dims[2];
    switch (f->kind) {
    case FIELD_RT: {
        double h = f->height[(size_t)j * f->dims[0] + i];
        double d = (z - h) / (0.004 + 0.3 * f->width);
        double rho = 2 + tanh(d);
        double layer = exp(-(z - h) * (z - h) / (f->width * f->width + 1e-6));
        if (layer > 1e-3) {
            double n = 0, s = RT_NOISE_SCALE, a = 0.5;
            for (int o = 0; o < RT_OCTAVES; o++, s *= RT_NOISE_GAIN, a *= 0.5)
                n += a * noise3(&f->noise[o], x * s, y * s, z * s - 1.5 * f->tau);
            rho += 1.6 * layer * n * (0.3 + f->tau);
        }
        return rho < 1 ? 1 : rho > 3 ? 3 : rho;
    }
    case FIELD_BOX:
        return 1.0;
    case FIELD_RAMP:
        return f->dims[0] > 1 ? (double)i / (f->dims[0] - 1) : 0.0;
    case FIELD_SHELL: {
        uint32_t mn = f->dims[0];
        if (f->dims[1] < mn)
            mn = f->dims[1];
        if (f->dims[2] < mn)
            mn = f->dims[2];
        double half = mn / 2.0;
        double dx = (i + 0.5 - f->dims[0] / 2.0) / half, dy = (j + 0.5 - f->dims[1] / 2.0) / half,
               dz = (k + 0.5 - f->dims[2] / 2.0) / half;
        double r = sqrt(dx * dx + dy * dy + dz * dz), R = 0.6 + 0.2 * f->tau;
        return fabs(r - R) <= 0.05 ? 1.0 : 0.0;
    }
    case FIELD_EXTREME: {
        if (f->step == 3)
            return NAN;
        uint64_t h = (uint64_t)i * 73856093u ^ (uint64_t)j * 19349663u ^
                     (uint64_t)k * 83492791u ^ (uint64_t)f->step * 2654435761u;
        if (h % 101 == 0)
            return NAN;
        if (h % 103 == 0)
            return INFINITY;
        if (h % 107 == 0)
            return -INFINITY;
        if (k < f->dims[2] / 4)
            return 42.0;
        if (j < f->dims[1] / 8)
            return 1e-310 * (1 + i % 4);
        double u = x + 0.5 * y + 0.25 * z + 0.1 * f->tau;
        u -= floor(u);
        return pow(10.0, -30 + 60 * u);
    }
    default:
        return NAN;
    }
}

/* ---- the field as a store ------------------------------------------------ */

/* The field as a source of float64 rows: the bricking engine (io/convert.c)
 * quantizes them and gathers the bricks, as it does for `trex convert`
 * (memory: the engine's layer of planes of codes, rows of doubles, plus
 * rt's interface height map of X*Y doubles). */
struct gen_ctx {
    struct field f;
    unsigned threads;
};

static int gen_rows(void *ctx, uint32_t t, uint32_t z, uint32_t y, uint32_t ny, void *buf,
                    struct trex_err *e)
{
    (void)e;
    const struct gen_ctx *g = ctx;
    double *out = buf;
    if (t != g->f.step)
        return trex_err_set(e, -EINVAL, "gen: step %u asked for while making step %u", t,
                            g->f.step);
    for (uint32_t j = y; j < y + ny; j++)
        for (uint32_t i = 0; i < g->f.dims[0]; i++)
            *out++ = field_value(&g->f, i, j, z);
    return 0;
}

static int gen_begin_step(void *ctx, uint32_t t, struct trex_err *e)
{
    struct gen_ctx *g = ctx;
    if (field_begin_step(&g->f, t, g->threads) < 0)
        return trex_err_set(e, -ENOMEM, "out of memory");
    return 0;
}

int field_write(enum field_kind kind, const uint32_t dims[3], uint32_t steps, uint64_t seed,
                const struct write_opts *wo)
{
    struct gen_ctx g = {.f = {.kind = kind, .steps = steps, .seed = seed},
                        .threads = wo->threads};
    memcpy(g.f.dims, dims, sizeof g.f.dims);
    struct trex_store_params p = {0};
    write_opts_to_params(wo, &p);
    memcpy(p.dims, dims, sizeof p.dims);
    p.steps = steps;
    for (int a = 0; a < 3; a++)
        p.spacing[a] = 1;
    struct trex_qmap map;
    field_map(kind, wo->bits, &map);
    p.map = map;
    char source[128];
    snprintf(source, sizeof source, "trex gen %s seed %llu", field_kind_name(kind),
             (unsigned long long)seed);
    p.source = source;
    struct trex_err e;
    struct trex_source *src = NULL;
    struct trex_writer *w = NULL;
    struct trex_source_fn fn = {.dims = {dims[0], dims[1], dims[2]}, .steps = steps,
                                .type = TREX_DT_F64, .rows = gen_rows,
                                .begin_step = gen_begin_step, .ctx = &g};
    int rc = -1;
    if (trex_source_open_fn(&fn, &src, &e) < 0 || trex_writer_create(wo->out, &p, &w, &e) < 0)
        cli_error("%s", e.msg);
    else {
        note_buffered(w, wo->out);
        rc = write_steps(src, w, &map, wo, "gen", trex_now(), NULL);
    }
    field_free(&g.f);
    trex_writer_destroy(w);
    trex_source_close(src);
    return rc;
}
