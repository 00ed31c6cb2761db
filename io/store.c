/* The read side of a brick store: open and validate everything up front so
 * that later reads can only fail for reasons of the device. */
#include "io_priv.h"

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <xxhash.h>

struct trex_store {
    char *dir;
    struct trex_manifest m;
    struct trex_brick_rec *recs;   /* steps * nbricks, step-major */
    int *fd;                       /* one per brick */
    char **path;                   /* one per brick */
    uint64_t bytes;
};

#define MANIFEST_MAX (1u << 20)

void trex_store_close(struct trex_store *s)
{
    if (!s)
        return;
    uint32_t nb = s->m.geom.nbricks;
    for (uint32_t b = 0; s->fd && b < nb; b++)
        if (s->fd[b] >= 0)
            close(s->fd[b]);
    for (uint32_t b = 0; s->path && b < nb; b++)
        free(s->path[b]);
    free(s->fd);
    free(s->path);
    free(s->recs);
    trex_manifest_free(&s->m);
    free(s->dir);
    free(s);
}

char *trex_path_join(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    char *p = malloc(la + lb + 2);
    if (!p)
        return NULL;
    memcpy(p, a, la);
    p[la] = '/';
    memcpy(p + la + 1, b, lb + 1);
    return p;
}

char *trex_brick_file_path(const char *store_dir, const char *stripe, uint32_t brick)
{
    char name[32];
    snprintf(name, sizeof name, "%08u.brick", brick);
    char *sd = stripe[0] == '/' ? strdup(stripe) : trex_path_join(store_dir, stripe);
    if (!sd)
        return NULL;
    char *p = trex_path_join(sd, name);
    free(sd);
    return p;
}

uint64_t trex_store_id(const void *index, size_t index_len, const struct trex_manifest *m)
{
    struct trex_manifest c = *m;
    c.store_id = 0;
    char *text = NULL;
    uint64_t seed = 0;
    if (trex_manifest_format(&c, &text) == 0) {
        seed = XXH3_64bits(text, strlen(text));
        free(text);
    }
    return XXH3_64bits_withSeed(index, index_len, seed);
}

int trex_store_load_meta(const char *dir, struct trex_manifest *m,
                         struct trex_brick_rec **recs, struct trex_err *e)
{
    memset(m, 0, sizeof *m);
    *recs = NULL;
    char *mpath = trex_path_join(dir, "manifest"), *ipath = trex_path_join(dir, "index");
    char *buf = NULL;
    size_t len = 0;
    int r = -ENOMEM;
    if (!mpath || !ipath) {
        trex_err_set(e, r, "%s: out of memory", dir);
        goto fail;
    }
    r = trex_read_file(mpath, MANIFEST_MAX, &buf, &len, e);
    if (r < 0)
        goto fail;
    r = trex_manifest_parse(buf, len, mpath, m, e);
    free(buf);
    buf = NULL;
    if (r < 0)
        goto fail;
    const struct trex_geom *g = &m->geom;
    size_t isize = trex_index_size(m->steps, g->nbricks);
    if (isize == 0 || isize > (1ull << 40)) {
        r = trex_err_set(e, -EOVERFLOW, "%s: index would be absurdly large", mpath);
        goto fail;
    }
    r = trex_read_file(ipath, isize, &buf, &len, e);
    if (r == -EFBIG)
        r = trex_err_set(e, -EINVAL, "%s: index is too long (expected %zu bytes)", ipath,
                         isize);
    if (r < 0)
        goto fail;
    *recs = malloc((size_t)m->steps * g->nbricks * sizeof **recs);
    if (!*recs) {
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", ipath);
        goto fail;
    }
    r = trex_index_parse(buf, len, ipath, m->steps, g->nbricks, *recs, e);
    if (r < 0)
        goto fail;
    if (trex_store_id(buf, len, m) != m->store_id) {
        r = trex_err_set(e, -EBADMSG,
                         "%s: does not match %s (store id): the manifest was changed or the "
                         "index belongs to another store",
                         mpath, ipath);
        goto fail;
    }
    free(buf);
    free(mpath);
    free(ipath);
    return 0;
fail:
    free(buf);
    free(mpath);
    free(ipath);
    free(*recs);
    *recs = NULL;
    trex_manifest_free(m);
    return r;
}

int trex_store_open(const char *dir, struct trex_store **out, struct trex_err *e)
{
    struct trex_store *s = calloc(1, sizeof *s);
    int r = -ENOMEM;
    if (!s || !(s->dir = strdup(dir))) {
        trex_err_set(e, r, "%s: out of memory", dir);
        goto fail;
    }
    struct stat st;
    if (stat(dir, &st) < 0) {
        r = trex_err_set(e, -errno, "%s: cannot open store: %s", dir, strerror(errno));
        goto fail;
    }
    if (!S_ISDIR(st.st_mode)) {
        r = trex_err_set(e, -ENOTDIR, "%s: not a store (not a directory)", dir);
        goto fail;
    }
    r = trex_store_load_meta(dir, &s->m, &s->recs, e);
    if (r < 0)
        goto fail;
    const struct trex_geom *g = &s->m.geom;

    s->fd = malloc(g->nbricks * sizeof *s->fd);
    s->path = calloc(g->nbricks, sizeof *s->path);
    if (!s->fd || !s->path) {
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
        goto fail;
    }
    for (uint32_t b = 0; b < g->nbricks; b++)
        s->fd[b] = -1;
    uint64_t want = TREX_ALIGN + (uint64_t)s->m.steps * g->slot_bytes;
    unsigned char *hdr = malloc(TREX_ALIGN);
    if (!hdr) {
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
        goto fail;
    }
    for (uint32_t b = 0; b < g->nbricks; b++) {
        char *p = trex_brick_file_path(dir, s->m.stripe[b % s->m.nstripes], b);
        if (!p) {
            r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
            break;
        }
        s->path[b] = p;
        int fd = trex_open_input(p, 0, NULL, e);
        if (fd < 0) {
            r = fd;
            break;
        }
        s->fd[b] = fd;
        if (fstat(fd, &st) < 0) {
            r = trex_err_set(e, -errno, "%s: cannot stat: %s", p, strerror(errno));
            break;
        }
        if ((uint64_t)st.st_size < TREX_ALIGN) {
            r = trex_err_set(e, -EINVAL, "%s: brick header is truncated (%lld bytes)", p,
                             (long long)st.st_size);
            break;
        }
        r = trex_full_pread(fd, hdr, TREX_ALIGN, 0);
        if (r < 0) {
            trex_err_set(e, r, "%s: cannot read brick header: %s", p, strerror(-r));
            break;
        }
        struct trex_brick_hdr h;
        r = trex_brick_hdr_parse(hdr, p, &h, e);
        if (r < 0)
            break;
        r = -EINVAL;
        if (h.store_id != s->m.store_id) {
            trex_err_set(e, r, "%s: brick file belongs to another store (id %016llx, expected %016llx)",
                         p, (unsigned long long)h.store_id,
                         (unsigned long long)s->m.store_id);
            break;
        }
        if (h.brick != b || h.steps != s->m.steps || h.vbytes != g->vbytes ||
            h.payload_bytes != g->payload_bytes || h.slot_bytes != g->slot_bytes ||
            memcmp(h.sdims, g->sdims, sizeof h.sdims)) {
            trex_err_set(e, r, "%s: brick header disagrees with the manifest", p);
            break;
        }
        if ((uint64_t)st.st_size != want) {
            trex_err_set(e, r, "%s: brick file is %s (%lld bytes, expected %llu)", p,
                         (uint64_t)st.st_size < want ? "truncated" : "too long",
                         (long long)st.st_size, (unsigned long long)want);
            break;
        }
        s->bytes += want;
        r = 0;
    }
    free(hdr);
    if (r < 0)
        goto fail;
    *out = s;
    return 0;
fail:
    trex_store_close(s);
    *out = NULL;
    return r;
}

const struct trex_manifest *trex_store_manifest(const struct trex_store *s) { return &s->m; }
const struct trex_geom *trex_store_geom(const struct trex_store *s) { return &s->m.geom; }

const struct trex_brick_rec *trex_store_rec(const struct trex_store *s, uint32_t step,
                                            uint32_t brick)
{
    return &s->recs[(size_t)step * s->m.geom.nbricks + brick];
}

void trex_store_codes_present(const struct trex_store *s, uint32_t *qlo, uint32_t *qhi)
{
    size_t n = (size_t)s->m.steps * s->m.geom.nbricks;
    *qlo = UINT32_MAX;
    *qhi = 0;
    for (size_t i = 0; i < n; i++) {
        *qlo = s->recs[i].qmin < *qlo ? s->recs[i].qmin : *qlo;
        *qhi = s->recs[i].qmax > *qhi ? s->recs[i].qmax : *qhi;
    }
}

const char *trex_store_brick_path(const struct trex_store *s, uint32_t brick)
{
    return s->path[brick];
}

uint32_t trex_store_brick_stripe(const struct trex_store *s, uint32_t brick)
{
    return brick % s->m.nstripes;
}

uint64_t trex_store_payload_offset(const struct trex_store *s, uint32_t step)
{
    return TREX_ALIGN + (uint64_t)step * s->m.geom.slot_bytes;
}

uint64_t trex_store_bytes(const struct trex_store *s) { return s->bytes; }

int trex_store_read(struct trex_store *s, uint32_t step, uint32_t brick, void *buf,
                    int verify, struct trex_err *e)
{
    if (step >= s->m.steps || brick >= s->m.geom.nbricks)
        return trex_err_set(e, -ERANGE, "%s: step %u brick %u out of range", s->dir, step,
                            brick);
    int r = trex_full_pread(s->fd[brick], buf, s->m.geom.payload_bytes,
                            trex_store_payload_offset(s, step));
    if (r < 0)
        return trex_err_set(e, r, "%s: step %u brick %u: read failed: %s", s->path[brick],
                            step, brick, r == -ENODATA ? "file is truncated" : strerror(-r));
    if (verify &&
        trex_hash(buf, s->m.geom.payload_bytes) != trex_store_rec(s, step, brick)->checksum)
        return trex_err_set(e, -EBADMSG, "%s: step %u brick %u: checksum mismatch",
                            s->path[brick], step, brick);
    return 0;
}
