/* The write side of a brick store.
 *
 * Everything is written under temporary names next to the final ones
 * (".NAME.tmp-PID"), and the store appears only at commit, by the
 * directory transaction of txn.c: an interrupted or failed run leaves no
 * half store behind, and an existing store is replaced only when asked
 * (force), only if it is trex's, and only once the new one is complete.
 * Payloads may be put from several threads in any order; each
 * lands at its computed offset, so the result does not depend on the
 * order or the thread count.  The store id is a hash of the content, so
 * the same input gives byte-identical stores (striped ones differ in the
 * random part of their outside stripes' names).
 *
 * Writes are asynchronous: producers take a slot buffer from the
 * write-behind pool (wpool.c), fill it and submit it; the pool's threads
 * pwrite submitted slots (O_DIRECT where the file system allows, so
 * nothing is copied and nothing is left to flush at commit) and put the
 * buffers back.  This file is the store's assembly: the temporaries, the
 * brick files, the index and manifest, and the commit. */
#include "io_priv.h"
#include "wpool.h"

#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <sys/random.h>

struct stripe_dir {
    char *final;   /* absolute path of the finished stripe, a name of its own */
    char *tmp;     /* where it is being written */
    int inside;    /* lives inside the store directory */
    int renamed;   /* tmp was renamed to final at commit */
};

struct trex_writer {
    char *final, *tmp;            /* the store directory */
    char *parent;                 /* the directory it is in */
    int force;
    int direct;
    struct wpool pool;            /* the write-behind buffers and threads */
    struct trex_manifest m;
    uint32_t nstripes;
    struct stripe_dir sd[TREX_MAX_STRIPES];
    int *fd;
    char **path;
    struct trex_brick_rec *recs;
    atomic_uint_fast64_t bytes;
    int committed;
};

static char *xasprintf(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static char *xasprintf(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *s = NULL;
    if (vasprintf(&s, fmt, ap) < 0)
        s = NULL;
    va_end(ap);
    return s;
}

void trex_writer_clean_stale(const char *dir)
{
    char *parent, *base;
    if (trex_split_path(dir, &parent, &base) < 0)
        return;
    trex_clean_stale(parent, base);
    free(parent);
    free(base);
}

/* What is at the store's path may be replaced: nothing, or (with force) a
 * trex store or an empty directory whose files this process can remove. */
static int check_target(const char *p, int force, struct trex_err *e)
{
    struct stat st;
    if (lstat(p, &st) < 0)
        return errno == ENOENT ? 0
                               : trex_err_set(e, -errno, "%s: %s", p, strerror(errno));
    struct trex_owned o;
    int r = trex_owned_claim(p, &o, e);
    if (r < 0)
        return r;
    if (!force)
        r = trex_err_set(e, -EEXIST, "%s: already exists (use --force to replace it)", p);
    else
        r = trex_owned_removable(&o, "the old store", e);
    trex_owned_free(&o);
    return r;
}

static int make_dir(const char *p, struct trex_err *e)
{
    if (mkdir(p, 0777) < 0)
        return trex_err_set(e, -errno, "%s: cannot create directory: %s", p,
                            strerror(errno));
    return 0;
}

void trex_writer_destroy(struct trex_writer *w)
{
    if (!w)
        return;
    wpool_free(&w->pool);
    for (uint32_t b = 0; w->fd && b < w->m.geom.nbricks; b++)
        if (w->fd[b] >= 0)
            close(w->fd[b]);
    if (!w->committed) {
        /* Only what this run made, by the names it gave them. */
        for (uint32_t i = 0; i < w->nstripes; i++)
            if (!w->sd[i].inside)
                trex_tmp_remove(w->sd[i].renamed ? w->sd[i].final : w->sd[i].tmp);
        trex_tmp_remove(w->tmp);
    }
    for (uint32_t i = 0; i < w->nstripes; i++) {
        free(w->sd[i].final);
        free(w->sd[i].tmp);
    }
    for (uint32_t b = 0; w->path && b < w->m.geom.nbricks; b++)
        free(w->path[b]);
    free(w->path);
    free(w->fd);
    free(w->recs);
    free(w->final);
    free(w->tmp);
    free(w->parent);
    trex_manifest_free(&w->m);
    free(w);
}

/* The pool's write: job j's slot at its offset in its brick file, and the
 * record that it was written. */
static int write_job(void *ctx, const struct wjob *j, const char **what)
{
    struct trex_writer *w = ctx;
    const struct trex_geom *g = &w->m.geom;
    uint64_t off = TREX_ALIGN + (uint64_t)j->step * g->slot_bytes;
    int r = trex_full_pwrite(w->fd[j->brick], j->mem, g->slot_bytes, off);
    if (r < 0) {
        *what = w->path[j->brick];
        return r;
    }
    if (!w->direct)
        sync_file_range(w->fd[j->brick], (off_t)off, (off_t)g->slot_bytes,
                        SYNC_FILE_RANGE_WRITE); /* start writeback now */
    w->recs[(size_t)j->step * g->nbricks + j->brick].flags = TREX_REC_WRITTEN;
    atomic_fetch_add(&w->bytes, g->slot_bytes);
    return 0;
}

void *trex_writer_buffer(struct trex_writer *w) { return wpool_take(&w->pool); }

void trex_writer_release(struct trex_writer *w, void *buf)
{
    struct wjob *j = wpool_job(&w->pool, buf);
    if (j)
        wpool_give_back(&w->pool, j);
}

int trex_writer_direct(const struct trex_writer *w) { return w->direct; }

int trex_writer_create(const char *dir, const struct trex_store_params *p,
                       struct trex_writer **out, struct trex_err *e)
{
    *out = NULL;
    struct trex_writer *w = calloc(1, sizeof *w);
    char *parent = NULL, *base = NULL;
    int r = -ENOMEM;
    if (!w || trex_split_path(dir, &parent, &base) < 0)
        goto oom;
    if (!base[0] || trex_dot_name(base)) {
        r = trex_err_set(e, -EINVAL, "'%s': not a name a store can be written to", dir);
        goto fail;
    }
    w->m.version = TREX_FORMAT_VERSION;
    uint32_t edge = p->brick ? p->brick : trex_default_brick(p->bits), brick[3];
    for (int a = 0; a < 3; a++)
        brick[a] = p->dims[a] && edge > p->dims[a] ? p->dims[a] : edge;
    struct trex_err ge;
    r = trex_geom_init(&w->m.geom, p->dims, brick, p->ghost, p->bits, &ge);
    if (r < 0) {
        trex_err_set(e, r, "%s: %s", dir, ge.msg);
        goto fail;
    }
    const struct trex_geom *g = &w->m.geom;
    uint64_t fsize;
    if (p->steps == 0 || p->steps > TREX_MAX_STEPS ||
        trex_mul_u64(&fsize, g->slot_bytes, p->steps) < 0 || fsize > (1ull << 50)) {
        r = trex_err_set(e, -EINVAL, "%s: %u steps is out of range", dir, p->steps);
        goto fail;
    }
    fsize += TREX_ALIGN;
    w->m.steps = p->steps;
    memcpy(w->m.spacing, p->spacing, sizeof w->m.spacing);
    memcpy(w->m.origin, p->origin, sizeof w->m.origin);
    static const double zero[9];
    if (!memcmp(p->direction, zero, sizeof zero))
        trex_direction_identity(w->m.direction);
    else {
        memcpy(w->m.direction, p->direction, sizeof w->m.direction);
        if ((r = trex_direction_check(p->direction, &ge)) < 0) {
            trex_err_set(e, r, "%s: %s", dir, ge.msg);
            goto fail;
        }
    }
    w->m.map = p->map;
    if (p->nlevels) {
        if (!(w->m.levels = malloc(sizeof(double) * p->nlevels))) {
            r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
            goto fail;
        }
        memcpy(w->m.levels, p->levels, sizeof(double) * p->nlevels);
        w->m.nlevels = p->nlevels;
    }
    if (p->times) {
        if (!(w->m.times = malloc(sizeof(double) * p->steps))) {
            r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
            goto fail;
        }
        memcpy(w->m.times, p->times, sizeof(double) * p->steps);
        snprintf(w->m.time_units, sizeof w->m.time_units, "%s", p->time_units ? p->time_units : "");
        for (char *c = w->m.time_units; *c; c++)
            if (*c == '\n' || *c == '\r')
                *c = ' ';
    }
    snprintf(w->m.variable, sizeof w->m.variable, "%s", p->variable ? p->variable : "");
    snprintf(w->m.units, sizeof w->m.units, "%s", p->units ? p->units : "");
    for (char *c = w->m.variable; *c; c++)
        if (*c == '\n' || *c == '\r')
            *c = ' ';
    for (char *c = w->m.units; *c; c++)
        if (*c == '\n' || *c == '\r')
            *c = ' ';
    if (p->source)
        snprintf(w->m.source, sizeof w->m.source, "%s", p->source);
    for (char *c = w->m.source; *c; c++)
        if (*c == '\n' || *c == '\r')
            *c = ' ';
    if (p->nstripes > TREX_MAX_STRIPES) {
        r = trex_err_set(e, -EINVAL, "%s: at most %d stripes", dir, TREX_MAX_STRIPES);
        goto fail;
    }

    w->final = strdup(dir);
    w->parent = strdup(parent);
    w->force = p->force;
    w->tmp = xasprintf("%s/.%s.tmp-%d", parent, base, (int)getpid());
    if (!w->final || !w->tmp || !w->parent)
        goto oom;
    struct stat pst;
    if (stat(parent, &pst) < 0 || !S_ISDIR(pst.st_mode)) {
        r = trex_err_set(e, -ENOENT, "%s: directory '%s' does not exist", dir, parent);
        goto fail;
    }
    r = check_target(w->final, p->force, e);
    if (r < 0)
        goto fail;
    trex_clean_stale(parent, base);
    /* Outside stripes get a name of their own for this store, so a new
     * store never writes where an old one (or another writer) has its
     * bricks: the store directory's switch is the one point of commit. */
    uint32_t token = 0;
    ssize_t got;
    while ((got = getrandom(&token, sizeof token, 0)) < 0 && errno == EINTR)
        ;
    if (got != (ssize_t)sizeof token) /* no getrandom: still distinct per writer */
        token = (uint32_t)getpid() * 2654435761u ^ (uint32_t)(trex_now() * 1e6);
    struct stat sdst[TREX_MAX_STRIPES];

    w->nstripes = p->nstripes ? p->nstripes : 1;
    w->m.nstripes = w->nstripes;
    for (uint32_t i = 0; i < w->nstripes; i++) {
        struct stripe_dir *s = &w->sd[i];
        if (!p->nstripes) {
            s->inside = 1;
            w->m.stripe[i] = strdup("s0");
            if (!w->m.stripe[i] || !(s->tmp = trex_path_join(w->tmp, "s0")))
                goto oom;
            continue;
        }
        char real[PATH_MAX];
        if (!realpath(p->stripe[i], real)) {
            r = trex_err_set(e, -errno, "%s: stripe directory: %s", p->stripe[i],
                             strerror(errno));
            goto fail;
        }
        struct stat sst;
        if (stat(real, &sst) < 0 || !S_ISDIR(sst.st_mode)) {
            r = trex_err_set(e, -ENOTDIR, "%s: stripe directory: %s", p->stripe[i],
                             strerror(ENOTDIR));
            goto fail;
        }
        if (access(real, W_OK) < 0) {
            r = trex_err_set(e, -errno, "%s: stripe directory is not writable: %s",
                             p->stripe[i], strerror(errno));
            goto fail;
        }
        /* The same directory twice, under any name (by device and inode). */
        sdst[i] = sst;
        for (uint32_t j = 0; j < i; j++)
            if (sdst[j].st_dev == sst.st_dev && sdst[j].st_ino == sst.st_ino) {
                r = trex_err_set(e, -EINVAL, "%s: stripe directory given twice (as %s too)",
                                 p->stripe[i], p->stripe[j]);
                goto fail;
            }
        s->final = xasprintf("%s/%s.s%u-%08x", real, base, i, (unsigned)token);
        s->tmp = xasprintf("%s/.%s.s%u-%08x.tmp-%d", real, base, i, (unsigned)token,
                           (int)getpid());
        if (!s->final || !s->tmp || !(w->m.stripe[i] = strdup(s->final)))
            goto oom;
        trex_clean_stale(real, base);
    }

    r = make_dir(w->tmp, e);
    if (r < 0) {
        free(w->tmp);
        w->tmp = NULL; /* not ours: do not remove */
        goto fail;
    }
    for (uint32_t i = 0; i < w->nstripes; i++)
        if ((r = make_dir(w->sd[i].tmp, e)) < 0) {
            if (!w->sd[i].inside) {
                free(w->sd[i].tmp);
                w->sd[i].tmp = NULL;
            }
            goto fail;
        }

    size_t nrec = (size_t)p->steps * g->nbricks;
    w->recs = calloc(nrec, sizeof *w->recs);
    w->fd = malloc(g->nbricks * sizeof *w->fd);
    w->path = calloc(g->nbricks, sizeof *w->path);
    if (!w->recs || !w->fd || !w->path)
        goto oom;
    for (uint32_t b = 0; b < g->nbricks; b++)
        w->fd[b] = -1;
    w->direct = !p->buffered;
    for (uint32_t b = 0; b < g->nbricks; b++) {
        struct stripe_dir *s = &w->sd[b % w->nstripes];
        char name[32];
        snprintf(name, sizeof name, "%08u.brick", b);
        if (!(w->path[b] = trex_path_join(s->tmp, name)))
            goto oom;
        int flags = O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC;
        int fd = open(w->path[b], flags | (w->direct ? O_DIRECT : 0), 0666);
        if (fd < 0 && errno == EINVAL && w->direct) {
            /* This file system refuses O_DIRECT: buffered for all.  Some
             * kernels (tmpfs on 6.1) create the file before they refuse
             * the flag; it is ours, in our own temporary directory. */
            w->direct = 0;
            unlink(w->path[b]);
            fd = open(w->path[b], flags, 0666);
        }
        if (fd < 0) {
            r = trex_err_set(e, -errno, "%s: cannot create: %s", w->path[b], strerror(errno));
            goto fail;
        }
        w->fd[b] = fd;
        /* Reserve the space now, so a full disk is found before any work. */
        int fr = posix_fallocate(fd, 0, (off_t)fsize);
        if (fr == EOPNOTSUPP || fr == EINVAL)
            fr = ftruncate(fd, (off_t)fsize) < 0 ? errno : 0;
        if (fr) {
            r = trex_err_set(e, -fr, "%s: cannot allocate %llu bytes: %s", w->path[b],
                             (unsigned long long)fsize, strerror(fr));
            goto fail;
        }
    }
    r = wpool_start(&w->pool, (size_t)w->m.geom.slot_bytes, p->io_threads, p->buffers,
                    write_job, w, w->final, e);
    if (r < 0)
        goto fail;
    free(parent);
    free(base);
    *out = w;
    return 0;
oom:
    r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
fail:
    free(parent);
    free(base);
    trex_writer_destroy(w);
    return r;
}

const struct trex_geom *trex_writer_geom(const struct trex_writer *w) { return &w->m.geom; }

uint64_t trex_writer_bytes(const struct trex_writer *w) { return atomic_load(&w->bytes); }

void trex_writer_set_map(struct trex_writer *w, const struct trex_qmap *map)
{
    w->m.map = *map;
    /* 12 and 16 bits share the layout (2 bytes per voxel) */
    if (map->bits > 8 && w->m.geom.bits > 8)
        w->m.geom.bits = map->bits;
}

void trex_writer_set_histogram(struct trex_writer *w, const uint64_t *hist)
{
    memcpy(w->m.hist, hist, sizeof w->m.hist);
    w->m.has_hist = 1;
}

void trex_writer_set_stats(struct trex_writer *w, const struct trex_qstats *st)
{
    w->m.nan = st->nan;
    w->m.pinf = st->pinf;
    w->m.ninf = st->ninf;
    w->m.below = st->below;
    w->m.above = st->above;
    w->m.nonpos = st->nonpos;
}

int trex_writer_submit(struct trex_writer *w, uint32_t step, uint32_t brick, void *buf,
                       uint32_t nan, uint32_t inf, struct trex_err *e)
{
    const struct trex_geom *g = &w->m.geom;
    struct wjob *j = wpool_job(&w->pool, buf);
    if (!j)
        return trex_err_set(e, -EINVAL, "%s: submit of a buffer the writer did not give",
                            w->final);
    if (step >= w->m.steps || brick >= g->nbricks) {
        trex_writer_release(w, buf);
        return trex_err_set(e, -ERANGE, "%s: step %u brick %u out of range", w->final, step,
                            brick);
    }
    struct trex_brick_rec *rec = &w->recs[(size_t)step * g->nbricks + brick];
    size_t n = g->payload_bytes / g->vbytes;
    uint32_t lo, hi;
    if (g->vbytes == 1) {
        const uint8_t *v = buf;
        uint8_t l = 0xff, h = 0;
        for (size_t i = 0; i < n; i++) {
            l = v[i] < l ? v[i] : l;
            h = v[i] > h ? v[i] : h;
        }
        lo = l;
        hi = h;
    } else {
        const uint16_t *v = buf;
        uint16_t l = 0xffff, h = 0;
        for (size_t i = 0; i < n; i++) {
            l = v[i] < l ? v[i] : l;
            h = v[i] > h ? v[i] : h;
        }
        lo = l;
        hi = h;
    }
    memset(j->mem + g->payload_bytes, 0, g->slot_bytes - g->payload_bytes);
    rec->checksum = trex_hash(buf, g->payload_bytes);
    rec->qmin = lo;
    rec->qmax = hi;
    rec->nan = nan;
    rec->inf = inf;
    j->step = step;
    j->brick = brick;
    return wpool_submit(&w->pool, j, e);
}

int trex_writer_error(struct trex_writer *w, struct trex_err *e)
{
    return wpool_error(&w->pool, e);
}

int trex_writer_put(struct trex_writer *w, uint32_t step, uint32_t brick,
                    const void *payload, uint32_t nan, uint32_t inf, struct trex_err *e)
{
    void *buf = trex_writer_buffer(w);
    if (!buf)
        return trex_writer_error(w, e);
    memcpy(buf, payload, w->m.geom.payload_bytes);
    return trex_writer_submit(w, step, brick, buf, nan, inf, e);
}

static int write_small(const char *path, const void *buf, size_t n, struct trex_err *e)
{
    int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0)
        return trex_err_set(e, -errno, "%s: cannot create: %s", path, strerror(errno));
    int r = trex_full_pwrite(fd, buf, n, 0);
    if (r == 0 && fsync(fd) < 0)
        r = -errno;
    if (close(fd) < 0 && r == 0)
        r = -errno;
    if (r < 0)
        return trex_err_set(e, r, "%s: write failed: %s", path, strerror(-r));
    return 0;
}

int trex_writer_commit(struct trex_writer *w, struct trex_err *e)
{
    const struct trex_geom *g = &w->m.geom;
    int failed = wpool_drain(&w->pool, e);
    if (failed)
        return failed;
    size_t nrec = (size_t)w->m.steps * g->nbricks;
    for (size_t i = 0; i < nrec; i++)
        if (!(w->recs[i].flags & TREX_REC_WRITTEN))
            return trex_err_set(e, -EINVAL, "%s: step %zu brick %zu was never written",
                                w->final, i / g->nbricks, i % g->nbricks);
    size_t isize = trex_index_size(w->m.steps, g->nbricks);
    unsigned char *index = malloc(isize), *hdr = NULL;
    if (posix_memalign((void **)&hdr, TREX_ALIGN, TREX_ALIGN) != 0)
        hdr = NULL; /* aligned: brick files may be open with O_DIRECT */
    char *text = NULL;
    int r = -ENOMEM;
    if (!index || !hdr) {
        trex_err_set(e, r, "%s: out of memory", w->final);
        goto out;
    }
    trex_index_format(index, w->m.steps, g->nbricks, w->recs);
    w->m.store_id = 0;
    w->m.store_id = trex_store_id(index, isize, &w->m);
    for (uint32_t b = 0; b < g->nbricks; b++) {
        struct trex_brick_hdr h = {
            .store_id = w->m.store_id, .brick = b, .steps = w->m.steps,
            .vbytes = g->vbytes, .payload_bytes = g->payload_bytes,
            .slot_bytes = g->slot_bytes,
        };
        memcpy(h.sdims, g->sdims, sizeof h.sdims);
        trex_brick_hdr_format(hdr, &h);
        r = trex_full_pwrite(w->fd[b], hdr, TREX_ALIGN, 0);
        if (r < 0) {
            trex_err_set(e, r, "%s: write failed: %s", w->path[b], strerror(-r));
            goto out;
        }
    }
    /* One flush per stripe file system, then the small files. */
    for (uint32_t i = 0; i < w->nstripes; i++)
        if (syncfs(w->fd[i < g->nbricks ? i : 0]) < 0) {
            r = trex_err_set(e, -errno, "%s: flush failed: %s", w->sd[i].tmp, strerror(errno));
            goto out;
        }
    for (uint32_t b = 0; b < g->nbricks; b++) {
        if (close(w->fd[b]) < 0) {
            w->fd[b] = -1;
            r = trex_err_set(e, -errno, "%s: write failed: %s", w->path[b], strerror(errno));
            goto out;
        }
        w->fd[b] = -1;
    }
    char *ip = trex_path_join(w->tmp, "index");
    if (!ip) {
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", w->final);
        goto out;
    }
    r = write_small(ip, index, isize, e);
    free(ip);
    if (r < 0)
        goto out;
    if ((r = trex_manifest_format(&w->m, &text)) < 0) {
        trex_err_set(e, r, "%s: out of memory", w->final);
        goto out;
    }
    char *mp = trex_path_join(w->tmp, "manifest");
    if (!mp) {
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", w->final);
        goto out;
    }
    r = write_small(mp, text, strlen(text), e);
    free(mp);
    if (r < 0)
        goto out;
    for (uint32_t i = 0; i < w->nstripes; i++)
        if (!w->sd[i].inside)
            trex_fsync_dir(w->sd[i].tmp);
    trex_fsync_dir(w->tmp);
    trex_txn_stop_at("commit");
    struct trex_txn_stripe ts[TREX_MAX_STRIPES];
    uint32_t nts = 0;
    for (uint32_t i = 0; i < w->nstripes; i++)
        if (!w->sd[i].inside)
            ts[nts++] = (struct trex_txn_stripe){w->sd[i].tmp, w->sd[i].final, 0};
    struct trex_txn txn = {w->parent, w->tmp, w->final, w->force, ts, nts, 0};
    r = trex_txn_switch(&txn, e);
    for (uint32_t i = 0, k = 0; i < w->nstripes; i++)
        if (!w->sd[i].inside)
            w->sd[i].renamed = ts[k++].renamed;
    w->committed = txn.committed;
out:
    free(text);
    free(index);
    free(hdr);
    return r;
}
