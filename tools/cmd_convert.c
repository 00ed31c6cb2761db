/* trex convert: raw or NRRD time series -> brick store.
 *
 * Memory is bounded by one layer of bricks of one step: the planes a layer
 * of bricks needs (brick edge + 2 ghosts) as codes, one input plane, and
 * one stored brick per thread.  Each input plane of a step is read and
 * quantized exactly once; planes shared by two layers (ghosts) are kept.
 * With automatic range, a first pass reads every step for its min/max so
 * that one value map covers the whole series. */
#include "commands.h"
#include "store_cli.h"

#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: trex convert INPUT... -o STORE [options]\n"
    "\n"
    "Turns a time series, one file per step in the order given (or a 4-D NRRD\n"
    "whose last axis is time), into a brick store.  Inputs are NRRD files\n"
    "(raw or gzip, attached or detached header) unless --type is given, in\n"
    "which case they are raw files described by --dims and --type.\n"
    "\n"
    "raw input:\n"
    "  --dims X,Y,Z         voxels per axis (x fastest in the file)\n"
    "  --type T             u8 i8 u16 i16 u32 i32 f32 f64\n"
    "  --endian E           little (default) or big\n"
    "  --header-bytes N     bytes to skip at the start of every file\n"
    "values:\n"
    "  --bits B             8, 12 or 16 (default: 8 for 8-bit input, 16 for\n"
    "                       16-bit input, 12 otherwise)\n"
    "  --range MIN:MAX      physical range mapped onto the codes (default: the\n"
    "                       finite min and max over all steps)\n"
    "  --log                logarithmic map, for huge dynamic ranges (values <= 0\n"
    "                       map to code 0 and are counted)\n"
    "  --spacing X,Y,Z      voxel spacing (default: from NRRD, else 1,1,1)\n"
    "  --origin X,Y,Z       world position of voxel 0 (default: from NRRD, else 0)\n"
    "layout:\n"
    "  -o, --output STORE   the store directory to create\n"
    "  --brick N            brick edge (default 128, clipped to dims)\n"
    "  --ghost G            ghost voxels on each side (default 1)\n"
    "  --stripes D1,D2,...  spread brick files round-robin over these directories\n"
    "  --threads N          worker threads (default: online CPUs)\n"
    "  --force              replace an existing store\n"
    "\n"
    "NaN maps to code 0, +Inf to the top code, -Inf to 0, out-of-range values\n"
    "clamp; each is counted in the summary and in the store (see docs/FORMAT.md).\n";

struct conv {
    struct trex_source *src;
    struct trex_writer *w;
    const struct trex_geom *g;
    struct trex_qmap map;
    enum trex_dtype type;
    int swap;
    unsigned nt;
    uint32_t X, Y, Z;
    size_t tsize;
    /* plane pool */
    uint32_t npool;
    int64_t *pool_z;          /* z held by each slot (-1: free) */
    unsigned char **pool;     /* X*Y codes each, in pool_mem */
    unsigned char *pool_mem;
    size_t pool_bytes;
    unsigned char *raw;       /* one input plane */
    unsigned char *cur_q;     /* plane being quantized */
    uint32_t cur_z;
    unsigned char **layer;    /* sdims[2] plane pointers for the current layer */
    uint32_t *miss_z, *miss_slot, nmiss; /* planes the current layer must read */
    int seekable;
    uint32_t chunk_rows, chunks;  /* rows per read in the parallel path */
    unsigned char **rows;     /* per worker: chunk_rows input rows */
    uint32_t layer_kz;
    /* per step, per brick interior counts */
    atomic_uint_least64_t *nan, *inf;
    struct trex_qstats *stats; /* per worker */
    struct trex_range *ranges; /* per worker */
    struct trex_err *err;      /* per worker */
    uint32_t step;
};

/* Quantize one input row (y of plane z) into codes, one segment per brick
 * column, counting special values per brick. */
static void quant_one_row(struct conv *c, const unsigned char *src, unsigned char *dst,
                          uint32_t y, uint32_t z, struct trex_qstats *acc)
{
    const struct trex_geom *g = c->g;
    uint32_t by = y / g->brick[1], bz = z / g->brick[2];
    for (uint32_t bx = 0; bx < g->nb[0]; bx++) {
        uint32_t x0 = bx * g->brick[0], x1 = x0 + g->brick[0] > c->X ? c->X : x0 + g->brick[0];
        struct trex_qstats s = {0};
        trex_quantize(&c->map, c->type, c->swap, src + x0 * c->tsize, dst + x0 * g->vbytes,
                      x1 - x0, &s);
        if (s.nan || s.pinf || s.ninf) {
            uint32_t b = trex_geom_brick_id(g, bx, by, bz);
            atomic_fetch_add_explicit(&c->nan[b], s.nan, memory_order_relaxed);
            atomic_fetch_add_explicit(&c->inf[b], s.pinf + s.ninf, memory_order_relaxed);
        }
        trex_qstats_add(acc, &s);
    }
}

/* In-order path (gzip): the plane is in c->raw; quantize row y. */
static int quant_row(void *p, size_t y, unsigned worker)
{
    struct conv *c = p;
    struct trex_qstats acc = {0};
    quant_one_row(c, c->raw + y * c->X * c->tsize, c->cur_q + y * c->X * c->g->vbytes,
                  (uint32_t)y, c->cur_z, &acc);
    trex_qstats_add(&c->stats[worker], &acc);
    return 0;
}

/* Parallel path: item i = (missing plane i / chunks, row chunk i % chunks);
 * each worker reads its rows itself. */
static int load_chunk(void *p, size_t i, unsigned worker)
{
    struct conv *c = p;
    uint32_t k = (uint32_t)(i / c->chunks), y0 = (uint32_t)(i % c->chunks) * c->chunk_rows;
    uint32_t ny = y0 + c->chunk_rows > c->Y ? c->Y - y0 : c->chunk_rows;
    uint32_t z = c->miss_z[k];
    unsigned char *raw = c->rows[worker];
    if (trex_source_read_rows(c->src, c->step, z, y0, ny, raw, &c->err[worker]) < 0)
        return -EIO;
    unsigned char *dst = c->pool[c->miss_slot[k]];
    struct trex_qstats acc = {0};
    for (uint32_t y = 0; y < ny; y++)
        quant_one_row(c, raw + (size_t)y * c->X * c->tsize,
                      dst + (size_t)(y0 + y) * c->X * c->g->vbytes, y0 + y, z, &acc);
    trex_qstats_add(&c->stats[worker], &acc);
    return 0;
}

/* Make layer kz's planes present in the pool: planes already there (ghosts
 * shared with the previous layer) are kept, the others read once. */
static int load_layer(struct conv *c, uint32_t kz, struct trex_err *e)
{
    const struct trex_geom *g = c->g;
    uint32_t n = g->sdims[2];
    int64_t first = (int64_t)kz * g->brick[2]; /* the layer's interior starts here */
    for (uint32_t s = 0; s < c->npool; s++) {
        int64_t z = c->pool_z[s];
        int used = 0;
        for (uint32_t j = 0; j < n && !used; j++)
            used = trex_geom_source(first, g->ghost, j, c->Z) == z;
        if (!used)
            c->pool_z[s] = -1;
    }
    c->nmiss = 0;
    for (uint32_t j = 0; j < n; j++) {
        uint32_t z = trex_geom_source(first, g->ghost, j, c->Z);
        uint32_t s, fr = UINT32_MAX;
        for (s = 0; s < c->npool; s++) {
            if (c->pool_z[s] == z)
                break;
            if (c->pool_z[s] < 0 && fr == UINT32_MAX)
                fr = s;
        }
        if (s == c->npool) {
            s = fr; /* always found: the pool holds sdims[2] planes */
            c->pool_z[s] = z;
            c->miss_z[c->nmiss] = z;
            c->miss_slot[c->nmiss++] = s;
        }
        c->layer[j] = c->pool[s];
    }
    c->layer_kz = kz;
    if (c->seekable) {
        int r = trex_par_for(c->nt, (size_t)c->nmiss * c->chunks, load_chunk, c);
        if (r < 0)
            for (unsigned i = 0; i < c->nt; i++)
                if (c->err[i].msg[0]) {
                    *e = c->err[i];
                    break;
                }
        return r;
    }
    for (uint32_t k = 0; k < c->nmiss; k++) {
        int r = trex_source_read_planes(c->src, c->step, c->miss_z[k], 1, c->raw, e);
        if (r < 0)
            return r;
        c->cur_q = c->pool[c->miss_slot[k]];
        c->cur_z = c->miss_z[k];
        trex_par_for(c->nt, c->Y, quant_row, c);
    }
    return 0;
}

static int put_brick(void *p, size_t i, unsigned worker)
{
    struct conv *c = p;
    if (cli_interrupted)
        return -EINTR;
    const struct trex_geom *g = c->g;
    uint32_t b = trex_geom_brick_id(g, (uint32_t)(i % g->nb[0]), (uint32_t)(i / g->nb[0]),
                                    c->layer_kz);
    uint32_t lo[3], hi[3];
    trex_geom_brick_box(g, b, lo, hi);
    size_t vb = g->vbytes, sx = g->sdims[0], gh = g->ghost;
    unsigned char *out = trex_writer_buffer(c->w);
    if (!out)
        return trex_writer_error(c->w, &c->err[worker]), -EIO;
    /* x range of the brick row that comes straight from the plane */
    int64_t x0 = (int64_t)lo[0] - (int64_t)gh;
    uint32_t lead = x0 < 0 ? (uint32_t)-x0 : 0;
    uint32_t body = (uint32_t)((int64_t)c->X - (x0 + lead));
    if (body > sx - lead)
        body = (uint32_t)(sx - lead);
    for (uint32_t z = 0; z < g->sdims[2]; z++) {
        const unsigned char *plane = c->layer[z];
        for (uint32_t y = 0; y < g->sdims[1]; y++) {
            uint32_t yy = trex_geom_source(lo[1], (uint32_t)gh, y, c->Y);
            const unsigned char *row = plane + (size_t)yy * c->X * vb;
            unsigned char *o = out + ((size_t)z * g->sdims[1] + y) * sx * vb;
            for (uint32_t x = 0; x < lead; x++)
                memcpy(o + x * vb, row, vb);
            memcpy(o + lead * vb, row + (x0 + lead) * vb, body * vb);
            for (uint32_t x = lead + body; x < sx; x++)
                memcpy(o + x * vb, row + (c->X - 1) * vb, vb);
        }
    }
    uint64_t nan = atomic_load(&c->nan[b]), inf = atomic_load(&c->inf[b]);
    return trex_writer_submit(c->w, c->step, b, out, nan > UINT32_MAX ? UINT32_MAX : (uint32_t)nan,
                           inf > UINT32_MAX ? UINT32_MAX : (uint32_t)inf, &c->err[worker]) < 0
               ? -EIO
               : 0;
}

struct scan {
    struct conv *c;
    unsigned char *buf;
    uint32_t nz;
};

static int scan_plane(void *p, size_t z, unsigned worker)
{
    struct scan *s = p;
    size_t plane = (size_t)s->c->X * s->c->Y;
    trex_range_scan(&s->c->ranges[worker], s->c->type, s->c->swap,
                    s->buf + z * plane * s->c->tsize, plane);
    return 0;
}

struct pscan {
    struct conv *c;
    uint32_t chunk_rows, chunks;
    unsigned char **buf; /* per worker */
};

/* Item i = (step, plane, row chunk); each worker reads its own rows. */
static int scan_chunk(void *p, size_t i, unsigned worker)
{
    struct pscan *ps = p;
    struct conv *c = ps->c;
    if (cli_interrupted)
        return -EINTR;
    uint32_t y0 = (uint32_t)(i % ps->chunks) * ps->chunk_rows;
    uint32_t z = (uint32_t)(i / ps->chunks % c->Z), t = (uint32_t)(i / ps->chunks / c->Z);
    uint32_t ny = y0 + ps->chunk_rows > c->Y ? c->Y - y0 : ps->chunk_rows;
    if (trex_source_read_rows(c->src, t, z, y0, ny, ps->buf[worker], &c->err[worker]) < 0)
        return -EIO;
    trex_range_scan(&c->ranges[worker], c->type, c->swap, ps->buf[worker], (size_t)ny * c->X);
    return 0;
}

/* First pass: the finite range over all steps. */
static int scan_range(struct conv *c, struct trex_range *out, struct trex_err *e)
{
    if (c->seekable) {
        size_t row = (size_t)c->X * c->tsize;
        struct pscan ps = {.c = c, .chunk_rows = (uint32_t)((1u << 20) / row)};
        if (ps.chunk_rows < 1)
            ps.chunk_rows = 1;
        if (ps.chunk_rows > c->Y)
            ps.chunk_rows = c->Y;
        ps.chunks = (c->Y + ps.chunk_rows - 1) / ps.chunk_rows;
        ps.buf = calloc(c->nt, sizeof *ps.buf);
        int ok = ps.buf != NULL;
        for (unsigned i = 0; ok && i < c->nt; i++)
            ok = (ps.buf[i] = malloc(row * ps.chunk_rows)) != NULL;
        int r = ok ? 0 : trex_err_set(e, -ENOMEM, "out of memory");
        for (unsigned i = 0; i < c->nt; i++)
            trex_range_init(&c->ranges[i]);
        if (ok)
            r = trex_par_for(c->nt, (size_t)trex_source_steps(c->src) * c->Z * ps.chunks, scan_chunk,
                        &ps);
        if (r == -EIO)
            for (unsigned i = 0; i < c->nt; i++)
                if (c->err[i].msg[0]) {
                    *e = c->err[i];
                    break;
                }
        for (unsigned i = 0; ps.buf && i < c->nt; i++)
            free(ps.buf[i]);
        free(ps.buf);
        trex_range_init(out);
        for (unsigned i = 0; i < c->nt; i++)
            trex_range_merge(out, &c->ranges[i]);
        return r;
    }
    size_t plane = (size_t)c->X * c->Y * c->tsize;
    uint32_t chunk = (uint32_t)((32u << 20) / plane);
    if (chunk < 1)
        chunk = 1;
    if (chunk > c->Z)
        chunk = c->Z;
    struct scan s = {.c = c, .buf = malloc(plane * chunk)};
    if (!s.buf)
        return trex_err_set(e, -ENOMEM, "out of memory");
    for (unsigned i = 0; i < c->nt; i++)
        trex_range_init(&c->ranges[i]);
    struct progress pr;
    progress_init(&pr, "range");
    uint32_t steps = trex_source_steps(c->src);
    int r = 0;
    for (uint32_t t = 0; t < steps && !r; t++)
        for (uint32_t z = 0; z < c->Z && !r; z += chunk) {
            if (cli_interrupted) {
                r = -EINTR;
                break;
            }
            s.nz = z + chunk > c->Z ? c->Z - z : chunk;
            if ((r = trex_source_read_planes(c->src, t, z, s.nz, s.buf, e)) < 0)
                break;
            trex_par_for(c->nt, s.nz, scan_plane, &s);
            progress_update(&pr, (uint64_t)t * c->Z + z + s.nz, (uint64_t)steps * c->Z,
                            ((uint64_t)t * c->Z + z + s.nz) * plane);
        }
    progress_done(&pr);
    free(s.buf);
    trex_range_init(out);
    for (unsigned i = 0; i < c->nt; i++)
        trex_range_merge(out, &c->ranges[i]);
    return r;
}

static unsigned default_bits(enum trex_dtype t)
{
    size_t s = trex_dtype_size(t);
    return s == 1 ? 8 : (t == TREX_DT_U16 || t == TREX_DT_I16) ? 16 : 12;
}

int cmd_convert(int argc, char **argv)
{
    enum { O_DIMS = OPT_WRITE_LAST + 1, O_TYPE, O_ENDIAN, O_HDR, O_RANGE, O_LOG, O_SPACING,
           O_ORIGIN };
    static const struct option opts[] = {WRITE_LONG_OPTS,
                                         {"dims", required_argument, NULL, O_DIMS},
                                         {"type", required_argument, NULL, O_TYPE},
                                         {"endian", required_argument, NULL, O_ENDIAN},
                                         {"header-bytes", required_argument, NULL, O_HDR},
                                         {"range", required_argument, NULL, O_RANGE},
                                         {"log", no_argument, NULL, O_LOG},
                                         {"spacing", required_argument, NULL, O_SPACING},
                                         {"origin", required_argument, NULL, O_ORIGIN},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    struct write_opts wo;
    write_opts_init(&wo, 0);
    struct trex_raw_desc raw = {0};
    int have_dims = 0, have_type = 0, have_range = 0, use_log = 0, have_spacing = 0,
        have_origin = 0, c, rc = 1;
    double lo = 0, hi = 0, spacing[3], origin[3];
    struct conv cv = {0};
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        int h = write_opts_parse(&wo, c, optarg);
        if (h < 0)
            goto out;
        if (h)
            continue;
        switch (c) {
        case O_DIMS:
            if (parse_dims(optarg, raw.dims) < 0) {
                cli_error("--dims: expected X,Y,Z, got '%s'", optarg);
                goto out;
            }
            have_dims = 1;
            break;
        case O_TYPE:
            if (trex_dtype_parse(optarg, &raw.type) < 0) {
                cli_error("--type: expected u8 i8 u16 i16 u32 i32 f32 f64, got '%s'", optarg);
                goto out;
            }
            have_type = 1;
            break;
        case O_ENDIAN:
            if (strcmp(optarg, "little") && strcmp(optarg, "big")) {
                cli_error("--endian: expected little or big, got '%s'", optarg);
                goto out;
            }
            raw.big_endian = !strcmp(optarg, "big");
            break;
        case O_HDR:
            if (parse_u64(optarg, &raw.header_bytes) < 0) {
                cli_error("--header-bytes: expected a byte count, got '%s'", optarg);
                goto out;
            }
            break;
        case O_RANGE:
            if (parse_range(optarg, &lo, &hi) < 0) {
                cli_error("--range: expected MIN:MAX with MIN <= MAX, got '%s'", optarg);
                goto out;
            }
            have_range = 1;
            break;
        case O_LOG:
            use_log = 1;
            break;
        case O_SPACING:
            if (parse_vec3(optarg, spacing) < 0 || !(spacing[0] > 0 && spacing[1] > 0 &&
                                                     spacing[2] > 0)) {
                cli_error("--spacing: expected three positive numbers X,Y,Z, got '%s'", optarg);
                goto out;
            }
            have_spacing = 1;
            break;
        case O_ORIGIN:
            if (parse_vec3(optarg, origin) < 0) {
                cli_error("--origin: expected X,Y,Z, got '%s'", optarg);
                goto out;
            }
            have_origin = 1;
            break;
        case 'h':
            fputs(usage_text, stdout);
            rc = 0;
            goto out;
        default:
            fputs(usage_text, stderr);
            rc = 2;
            goto out;
        }
    }
    if (optind >= argc || !wo.out) {
        fputs(usage_text, stderr);
        rc = 2;
        goto out;
    }
    if (have_dims != have_type) {
        cli_error("raw input needs both --dims and --type");
        goto out;
    }
    struct trex_err e;
    if (trex_source_open((const char *const *)argv + optind, (size_t)(argc - optind),
                         have_type ? &raw : NULL, &cv.src, &e) < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    const uint32_t *dims = trex_source_dims(cv.src);
    cv.X = dims[0];
    cv.Y = dims[1];
    cv.Z = dims[2];
    cv.type = trex_source_dtype(cv.src);
    cv.swap = trex_source_swap(cv.src);
    cv.tsize = trex_dtype_size(cv.type);
    cv.seekable = trex_source_seekable(cv.src);
    cv.nt = wo.threads;
    if (!wo.bits)
        wo.bits = default_bits(cv.type);
    uint32_t steps = trex_source_steps(cv.src);

    struct trex_store_params p = {0};
    write_opts_to_params(&wo, &p);
    memcpy(p.dims, dims, sizeof p.dims);
    p.steps = steps;
    double sp[3], org[3];
    trex_source_spacing(cv.src, sp, org);
    memcpy(p.spacing, have_spacing ? spacing : sp, sizeof p.spacing);
    memcpy(p.origin, have_origin ? origin : org, sizeof p.origin);
    char source[256];
    snprintf(source, sizeof source, "trex convert %s %s%s, %u file(s), first %s",
             have_type ? "raw" : "nrrd", trex_dtype_name(cv.type), cv.swap ? " byte-swapped" : "",
             (unsigned)(argc - optind), argv[optind]);
    p.source = source;

    cv.stats = calloc(cv.nt, sizeof *cv.stats);
    cv.ranges = calloc(cv.nt, sizeof *cv.ranges);
    cv.rows = calloc(cv.nt, sizeof *cv.rows);
    cv.err = calloc(cv.nt, sizeof *cv.err);
    if (!cv.stats || !cv.ranges || !cv.rows || !cv.err) {
        cli_error("out of memory");
        goto out;
    }
    /* Create the writer first: it fails fast on an existing store, an
     * unwritable stripe or a full disk, before the range pass. */
    struct trex_qmap tmp;
    trex_qmap_init(&tmp, TREX_MAP_LINEAR, wo.bits, 0, 0);
    p.map = tmp;
    /* Enough write buffers to hold a whole layer of bricks, so the disk
     * stays busy while the next layer is read and quantized (at most
     * 512 MiB of them). */
    {
        uint32_t edge = wo.brick ? wo.brick : trex_default_brick(wo.bits), per_layer = 1;
        uint64_t slot = (uint64_t)(edge + 2 * wo.ghost) * (edge + 2 * wo.ghost) *
                        (edge + 2 * wo.ghost) * (wo.bits == 8 ? 1 : 2);
        for (int a = 0; a < 2; a++)
            per_layer *= (dims[a] + edge - 1) / edge;
        uint64_t want = per_layer + 16, cap = slot ? (512ull << 20) / slot : want;
        p.buffers = (unsigned)(want < cap ? want : cap < 16 ? 16 : cap);
    }
    cli_catch_signals();
    if (trex_writer_create(wo.out, &p, &cv.w, &e) < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    note_buffered(cv.w, wo.out);
    double t0 = trex_now();
    struct trex_range rg;
    if (!have_range) {
        int r = scan_range(&cv, &rg, &e);
        if (r == -EINTR || cli_interrupted) {
            cli_error("%s: interrupted; nothing was written", wo.out);
            goto out;
        }
        if (r < 0) {
            cli_error("%s", e.msg);
            goto out;
        }
        if (use_log) {
            if (!(rg.max > 0)) {
                cli_error("%s: --log needs positive values, and there are none", argv[optind]);
                goto out;
            }
            lo = rg.min_pos;
            hi = rg.max;
        } else if (rg.min <= rg.max) {
            lo = rg.min;
            hi = rg.max;
        } /* else: no finite value at all; map [0, 0] */
    }
    int qr = trex_qmap_init(&cv.map, use_log ? TREX_MAP_LOG : TREX_MAP_LINEAR, wo.bits, lo, hi);
    if (qr == -EDOM) {
        cli_error("--range: a log map needs MIN > 0 (got %g)", lo);
        goto out;
    }
    if (qr < 0) {
        cli_error("--range %g:%g is not usable", lo, hi);
        goto out;
    }
    /* The writer keeps the map it was created with in its manifest. */
    trex_writer_set_map(cv.w, &cv.map);

    cv.g = trex_writer_geom(cv.w);
    const struct trex_geom *g = cv.g;
    size_t plane_codes = (size_t)cv.X * cv.Y * g->vbytes;
    cv.npool = g->sdims[2];
    cv.pool = calloc(cv.npool, sizeof *cv.pool);
    cv.pool_z = malloc(cv.npool * sizeof *cv.pool_z);
    cv.layer = calloc(g->sdims[2], sizeof *cv.layer);
    /* one whole input plane, for the in-order (gzip) path only */
    cv.raw = cv.seekable ? NULL : malloc((size_t)cv.X * cv.Y * cv.tsize);
    cv.miss_z = malloc(g->sdims[2] * sizeof *cv.miss_z);
    cv.miss_slot = malloc(g->sdims[2] * sizeof *cv.miss_slot);
    /* about 1 MiB of input per read */
    size_t row_bytes = (size_t)cv.X * cv.tsize;
    cv.chunk_rows = (uint32_t)((1u << 20) / row_bytes);
    if (cv.chunk_rows < 1)
        cv.chunk_rows = 1;
    if (cv.chunk_rows > cv.Y)
        cv.chunk_rows = cv.Y;
    cv.chunks = (cv.Y + cv.chunk_rows - 1) / cv.chunk_rows;
    cv.nan = calloc(g->nbricks, sizeof *cv.nan);
    cv.inf = calloc(g->nbricks, sizeof *cv.inf);
    int ok = cv.pool && cv.pool_z && cv.layer && (cv.raw || cv.seekable) && cv.nan && cv.inf &&
             cv.miss_z &&
             cv.miss_slot;
    cv.pool_bytes = plane_codes * cv.npool;
    if (ok && (cv.pool_mem = trex_alloc_huge(cv.pool_bytes)))
        for (uint32_t i = 0; i < cv.npool; i++)
            cv.pool[i] = cv.pool_mem + plane_codes * i;
    ok = ok && cv.pool_mem;
    for (unsigned i = 0; ok && i < cv.nt; i++)
        ok = (cv.rows[i] = malloc(row_bytes * cv.chunk_rows)) != NULL;
    if (!ok) {
        cli_error("%s: out of memory for %u planes of %zu bytes", wo.out, cv.npool, plane_codes);
        goto out;
    }
    struct progress pr;
    progress_init(&pr, "convert");
    uint64_t all_nan = 0;
    uint64_t step_vox = (uint64_t)cv.X * cv.Y * cv.Z;
    int r = 0;
    for (uint32_t t = 0; t < steps && !r; t++) {
        cv.step = t;
        for (uint32_t s = 0; s < cv.npool; s++)
            cv.pool_z[s] = -1;
        for (uint32_t b = 0; b < g->nbricks; b++) {
            atomic_store(&cv.nan[b], 0);
            atomic_store(&cv.inf[b], 0);
        }
        uint64_t nan_before = 0;
        for (unsigned i = 0; i < cv.nt; i++)
            nan_before += cv.stats[i].nan;
        for (uint32_t kz = 0; kz < g->nb[2] && !r; kz++) {
            if (cli_interrupted) {
                r = -EINTR;
                break;
            }
            if ((r = load_layer(&cv, kz, &e)) < 0)
                break;
            r = trex_par_for(cv.nt, (size_t)g->nb[0] * g->nb[1], put_brick, &cv);
            progress_update(&pr, (uint64_t)t * g->nb[2] + kz + 1, (uint64_t)steps * g->nb[2],
                            trex_writer_bytes(cv.w));
        }
        uint64_t nan_after = 0;
        for (unsigned i = 0; i < cv.nt; i++)
            nan_after += cv.stats[i].nan;
        all_nan += nan_after - nan_before == step_vox;
    }
    progress_done(&pr);
    if (r == -EINTR || cli_interrupted) {
        cli_error("%s: interrupted; nothing was written", wo.out);
        goto out;
    }
    if (r == -EIO) {
        for (unsigned i = 0; i < cv.nt; i++)
            if (cv.err[i].msg[0]) {
                cli_error("%s", cv.err[i].msg);
                break;
            }
        goto out;
    }
    if (r < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    struct trex_qstats st = {0};
    for (unsigned i = 0; i < cv.nt; i++)
        trex_qstats_add(&st, &cv.stats[i]);
    trex_writer_set_stats(cv.w, &st);
    if (trex_writer_commit(cv.w, &e) < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    double dt = trex_now() - t0;
    print_write_summary(wo.out, g, steps, &st, trex_writer_bytes(cv.w), all_nan, dt);
    printf("  value map: %s [%.9g, %.9g]%s; read %.1f MB of input (%.1f MB/s)\n",
           use_log ? "log" : "linear", cv.map.lo, cv.map.hi,
           have_range ? " (given)" : " (automatic: finite min and max over all steps)",
           trex_source_bytes(cv.src) / 1e6, trex_source_bytes(cv.src) / 1e6 / dt);
    if (all_nan)
        cli_warn("%llu step(s) are entirely NaN; they are stored as code 0",
                 (unsigned long long)all_nan);
    rc = 0;
out:
    trex_writer_destroy(cv.w);
    trex_source_close(cv.src);
    trex_free_huge(cv.pool_mem, cv.pool_bytes);
    for (unsigned i = 0; cv.rows && i < cv.nt; i++)
        free(cv.rows[i]);
    free(cv.rows);
    free(cv.miss_z);
    free(cv.miss_slot);
    free(cv.pool);
    free(cv.pool_z);
    free(cv.layer);
    free(cv.raw);
    free(cv.nan);
    free(cv.inf);
    free(cv.stats);
    free(cv.ranges);
    free(cv.err);
    write_opts_free(&wo);
    return rc;
}
