/* Bricking: a source's steps, plane by plane, into a store being written.
 *
 * Memory is bounded by one layer of bricks of one step: the planes a layer
 * of bricks needs (brick edge + 2 ghosts) as codes, one input plane, and
 * one stored brick per thread.  Each input plane of a step is read and
 * quantized exactly once; planes shared by two layers (ghosts) are kept.
 * Every stored voxel -- ghosts and the clamped margin at the volume's
 * faces included -- is gathered from those planes by trex_geom_source, the
 * one definition of the ghost clamp. */
#include "io_priv.h"
#include "trex_convert.h"

#include <errno.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>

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
    uint64_t (*hist)[TREX_HIST_BINS]; /* per worker: codes of the sampled rows */
    struct trex_range *ranges; /* per worker */
    struct trex_err *err;      /* per worker */
    uint32_t step;
    const struct trex_convert *o;
};

static int cancelled(const struct conv *c)
{
    return c->o->cancel && atomic_load(c->o->cancel);
}

static void first_error(const struct conv *c, struct trex_err *e)
{
    for (unsigned i = 0; i < c->nt; i++)
        if (c->err[i].msg[0]) {
            *e = c->err[i];
            return;
        }
}

static void progress(const struct conv *c, uint64_t done, uint64_t total, uint64_t bytes)
{
    if (c->o->progress)
        c->o->progress(c->o->progress_ctx, done, total, bytes);
}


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

/* The store's histogram (manifest `histogram`): every voxel's code (so
 * that it does not depend on the grid's orientation), by bins of equal
 * code width; missing voxels are not counted.  The shift maps a code to
 * its bin: codes are 8, 12 or 16 bits, the bins 256. */
static void hist_row(const struct conv *c, unsigned worker, const unsigned char *codes)
{
    uint64_t *h = c->hist[worker];
    unsigned shift = c->map.bits > 8 ? c->map.bits - 8 : 0;
    uint32_t X = c->X, first = c->map.first; /* codes below first: missing */
    if (c->g->vbytes == 1)
        for (uint32_t x = 0; x < X; x++)
            h[codes[x]] += codes[x] >= first;
    else
        for (uint32_t x = 0; x < X; x++) {
            uint32_t q = ((const uint16_t *)codes)[x];
            h[q >> shift] += q >= first;
        }
}

/* In-order path (gzip): the plane is in c->raw; quantize row y. */
static int quant_row(void *p, size_t y, unsigned worker)
{
    struct conv *c = p;
    struct trex_qstats acc = {0};
    quant_one_row(c, c->raw + y * c->X * c->tsize, c->cur_q + y * c->X * c->g->vbytes,
                  (uint32_t)y, c->cur_z, &acc);
    hist_row(c, worker, c->cur_q + y * c->X * c->g->vbytes);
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
    for (uint32_t y = 0; y < ny; y++) {
        quant_one_row(c, raw + (size_t)y * c->X * c->tsize,
                      dst + (size_t)(y0 + y) * c->X * c->g->vbytes, y0 + y, z, &acc);
        hist_row(c, worker, dst + (size_t)(y0 + y) * c->X * c->g->vbytes);
    }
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
        if (r == -EIO)
            first_error(c, e);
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
    if (cancelled(c))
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
    uint32_t step, chunk_rows, chunks;
    unsigned char **buf; /* per worker */
};

/* Item i = (plane, row chunk) of step ps->step; each worker reads its own
 * rows. */
static int scan_chunk(void *p, size_t i, unsigned worker)
{
    struct pscan *ps = p;
    struct conv *c = ps->c;
    if (cancelled(c))
        return -EINTR;
    uint32_t y0 = (uint32_t)(i % ps->chunks) * ps->chunk_rows;
    uint32_t z = (uint32_t)(i / ps->chunks), t = ps->step;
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
        uint32_t steps = trex_source_steps(c->src);
        for (uint32_t t = 0; ok && t < steps && r == 0; t++) {
            ps.step = t;
            if ((r = trex_source_begin_step(c->src, t, e)) < 0)
                break;
            r = trex_par_for(c->nt, (size_t)c->Z * ps.chunks, scan_chunk, &ps);
            if (r == -EIO)
                first_error(c, e);
            progress(c, t + 1, steps, trex_source_bytes(c->src));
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
    uint32_t steps = trex_source_steps(c->src);
    int r = 0;
    for (uint32_t t = 0; t < steps && !r; t++)
        for (uint32_t z = 0; z < c->Z && !r; z += chunk) {
            if (cancelled(c)) {
                r = -EINTR;
                break;
            }
            if (z == 0 && (r = trex_source_begin_step(c->src, t, e)) < 0)
                break;
            s.nz = z + chunk > c->Z ? c->Z - z : chunk;
            if ((r = trex_source_read_planes(c->src, t, z, s.nz, s.buf, e)) < 0)
                break;
            trex_par_for(c->nt, s.nz, scan_plane, &s);
            progress(c, (uint64_t)t * c->Z + z + s.nz, (uint64_t)steps * c->Z,
                     ((uint64_t)t * c->Z + z + s.nz) * plane);
        }
    free(s.buf);
    trex_range_init(out);
    for (unsigned i = 0; i < c->nt; i++)
        trex_range_merge(out, &c->ranges[i]);
    return r;
}

/* The state both passes share: the source's shape and per-worker scratch. */
static int conv_init(struct conv *c, struct trex_source *src, const struct trex_convert *o,
                     struct trex_err *e)
{
    memset(c, 0, sizeof *c);
    c->o = o;
    c->src = src;
    const uint32_t *dims = trex_source_dims(src);
    c->X = dims[0];
    c->Y = dims[1];
    c->Z = dims[2];
    c->type = trex_source_dtype(src);
    c->swap = trex_source_swap(src);
    c->tsize = trex_dtype_size(c->type);
    c->seekable = trex_source_seekable(src);
    c->nt = o->threads ? o->threads : 1;
    c->stats = calloc(c->nt, sizeof *c->stats);
    c->ranges = calloc(c->nt, sizeof *c->ranges);
    c->rows = calloc(c->nt, sizeof *c->rows);
    c->err = calloc(c->nt, sizeof *c->err);
    c->hist = calloc(c->nt, sizeof *c->hist);
    if (!c->stats || !c->ranges || !c->rows || !c->err || !c->hist)
        return trex_err_set(e, -ENOMEM, "out of memory");
    return 0;
}

static void conv_free(struct conv *c)
{
    trex_free_huge(c->pool_mem, c->pool_bytes);
    for (unsigned i = 0; c->rows && i < c->nt; i++)
        free(c->rows[i]);
    free(c->rows);
    free(c->miss_z);
    free(c->miss_slot);
    free(c->pool);
    free(c->pool_z);
    free(c->layer);
    free(c->raw);
    free(c->nan);
    free(c->inf);
    free(c->stats);
    free(c->ranges);
    free(c->err);
    free(c->hist);
}

int trex_convert_range(struct trex_source *src, const struct trex_convert *o,
                       struct trex_range *out, struct trex_err *e)
{
    struct conv c;
    int r = conv_init(&c, src, o, e);
    if (r == 0)
        r = scan_range(&c, out, e);
    conv_free(&c);
    return r;
}

/* The plane pool and scratch of the writing pass. */
static int conv_alloc(struct conv *c, struct trex_err *e)
{
    const struct trex_geom *g = c->g;
    size_t plane_codes = (size_t)c->X * c->Y * g->vbytes;
    c->npool = g->sdims[2];
    c->pool = calloc(c->npool, sizeof *c->pool);
    c->pool_z = malloc(c->npool * sizeof *c->pool_z);
    c->layer = calloc(g->sdims[2], sizeof *c->layer);
    /* one whole input plane, for the in-order (gzip) path only */
    c->raw = c->seekable ? NULL : malloc((size_t)c->X * c->Y * c->tsize);
    c->miss_z = malloc(g->sdims[2] * sizeof *c->miss_z);
    c->miss_slot = malloc(g->sdims[2] * sizeof *c->miss_slot);
    /* about 1 MiB of input per read */
    size_t row_bytes = (size_t)c->X * c->tsize;
    c->chunk_rows = (uint32_t)((1u << 20) / row_bytes);
    if (c->chunk_rows < 1)
        c->chunk_rows = 1;
    if (c->chunk_rows > c->Y)
        c->chunk_rows = c->Y;
    c->chunks = (c->Y + c->chunk_rows - 1) / c->chunk_rows;
    c->nan = calloc(g->nbricks, sizeof *c->nan);
    c->inf = calloc(g->nbricks, sizeof *c->inf);
    int ok = c->pool && c->pool_z && c->layer && (c->raw || c->seekable) && c->nan && c->inf &&
             c->miss_z && c->miss_slot;
    c->pool_bytes = plane_codes * c->npool;
    if (ok && (c->pool_mem = trex_alloc_huge(c->pool_bytes)))
        for (uint32_t i = 0; i < c->npool; i++)
            c->pool[i] = c->pool_mem + plane_codes * i;
    ok = ok && c->pool_mem;
    for (unsigned i = 0; ok && i < c->nt; i++)
        ok = (c->rows[i] = malloc(row_bytes * c->chunk_rows)) != NULL;
    if (!ok)
        return trex_err_set(e, -ENOMEM, "out of memory for %u planes of %zu bytes", c->npool,
                            plane_codes);
    return 0;
}

int trex_convert_steps(struct trex_source *src, struct trex_writer *w, const struct trex_qmap *map,
                       const struct trex_convert *o, struct trex_qstats *st, uint64_t *all_nan,
                       struct trex_err *e)
{
    struct conv cv;
    memset(st, 0, sizeof *st);
    *all_nan = 0;
    int r = conv_init(&cv, src, o, e);
    cv.w = w;
    /* map is over physical values; the quantizer reads stored ones */
    cv.map = *map;
    double scale, shift;
    if (r == 0 && trex_source_scale(src, &scale, &shift) &&
        trex_qmap_unscale(map, scale, shift, &cv.map) < 0)
        r = trex_err_set(e, -EDOM,
                         "convert: the inputs' value scaling %g x + %g cannot be %s (a scale "
                         "must be positive%s)",
                         scale, shift, map->kind == TREX_MAP_LOG ? "logarithmic" : "applied",
                         map->kind == TREX_MAP_LOG ? ", and a log map has no offset" : "");
    cv.g = trex_writer_geom(w);
    const struct trex_geom *g = cv.g;
    if (r == 0 && (cv.X != g->dims[0] || cv.Y != g->dims[1] || cv.Z != g->dims[2]))
        r = trex_err_set(e, -EINVAL, "convert: the source is %ux%ux%u, the store %ux%ux%u", cv.X,
                         cv.Y, cv.Z, g->dims[0], g->dims[1], g->dims[2]);
    if (r == 0)
        r = conv_alloc(&cv, e);
    uint32_t steps = trex_source_steps(src);
    uint64_t step_vox = (uint64_t)cv.X * cv.Y * cv.Z;
    for (uint32_t t = 0; t < steps && r == 0; t++) {
        cv.step = t;
        for (uint32_t s = 0; s < cv.npool; s++)
            cv.pool_z[s] = -1;
        for (uint32_t b = 0; b < g->nbricks; b++) {
            atomic_store(&cv.nan[b], 0);
            atomic_store(&cv.inf[b], 0);
        }
        uint64_t nan_before = 0;
        struct trex_qstats before = {0};
        for (unsigned i = 0; i < cv.nt; i++) {
            nan_before += cv.stats[i].nan;
            trex_qstats_add(&before, &cv.stats[i]);
        }
        if ((r = trex_source_begin_step(src, t, e)) < 0)
            break;
        for (uint32_t kz = 0; kz < g->nb[2] && r == 0; kz++) {
            if (cancelled(&cv)) {
                r = -EINTR;
                break;
            }
            if ((r = load_layer(&cv, kz, e)) < 0)
                break;
            r = trex_par_for(cv.nt, (size_t)g->nb[0] * g->nb[1], put_brick, &cv);
            if (r == -EIO)
                first_error(&cv, e);
            progress(&cv, (uint64_t)t * g->nb[2] + kz + 1, (uint64_t)steps * g->nb[2],
                     trex_writer_bytes(w));
        }
        uint64_t nan_after = 0;
        struct trex_qstats after = {0};
        for (unsigned i = 0; i < cv.nt; i++) {
            nan_after += cv.stats[i].nan;
            trex_qstats_add(&after, &cv.stats[i]);
        }
        *all_nan += nan_after - nan_before == step_vox;
        if (r == 0 && o->step_done) {
            struct trex_qstats d = {after.voxels - before.voxels, after.nan - before.nan,
                                    after.pinf - before.pinf, after.ninf - before.ninf,
                                    after.below - before.below, after.above - before.above,
                                    after.nonpos - before.nonpos};
            o->step_done(o->step_ctx, t, &d);
        }
    }
    if (r == -EINTR)
        trex_err_set(e, -EINTR, "interrupted");
    for (unsigned i = 0; cv.stats && i < cv.nt; i++)
        trex_qstats_add(st, &cv.stats[i]);
    if (r == 0) {
        uint64_t h[TREX_HIST_BINS] = {0};
        for (unsigned i = 0; i < cv.nt; i++)
            for (int b = 0; b < TREX_HIST_BINS; b++)
                h[b] += cv.hist[i][b];
        trex_writer_set_histogram(w, h);
    }
    conv_free(&cv);
    return r;
}
