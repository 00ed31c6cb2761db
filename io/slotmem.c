/* The reader's slot memory: per stripe, a pool of slot-sized buffers
 * (K+1 per brick of the stripe) in groups, one per NUMA node its bricks
 * are on (or one), each group's free buffers a stack; the huge-page
 * allocation, its placement on the nodes, faulting it in, and the ranges
 * io_uring registers. */
#include "reader_priv.h"

#include <errno.h>
#include <numa.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

uint32_t rd_buf_take(struct trex_reader *r, uint32_t b)
{
    struct stripe *sp = &r->st[b % r->nstripes];
    uint32_t gi = sp->grp_of[b / r->nstripes];
    if (++r->bufs_held > r->stats.max_bufs_held)
        r->stats.max_bufs_held = r->bufs_held;
    return sp->fstack[sp->gbase[gi] + --sp->nfree[gi]];
}

/* Brick b of sl gives its buffer back, if it has one (under mu). */
void rd_buf_give(struct trex_reader *r, struct rslot *sl, uint32_t b)
{
    uint32_t k = sl->buf[b];
    if (k == NO_BUF)
        return;
    struct stripe *sp = &r->st[b % r->nstripes];
    uint32_t gi = sp->grp_of[b / r->nstripes];
    sp->fstack[sp->gbase[gi] + sp->nfree[gi]++] = k;
    sl->buf[b] = NO_BUF;
    r->bufs_held--;
}

/* Free the slot once nothing uses it (under mu). */

int rd_slotmem_init(struct trex_reader *r, struct stripe *sp, struct trex_err *e)
{
    const struct trex_geom *g = r->g;
    /* slot memory: K+1 buffers per brick, grouped by the NUMA node of the
     * brick (one group without NUMA), each group one range */
    sp->nbuf = r->nslots * sp->nb;
    sp->grp_of = calloc(sp->nb ? sp->nb : 1, sizeof *sp->grp_of);
    int *gnode = malloc((sp->nb ? sp->nb : 1) * sizeof *gnode);
    if (!sp->grp_of || !gnode) {
        free(gnode);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    sp->ngrp = 1;
    gnode[0] = -1;
    if (r->o.brick_node && numa_available() >= 0 && numa_num_configured_nodes() > 1) {
        sp->ngrp = 0;
        for (uint32_t i = 0; i < sp->nb; i++) {
            int node = r->o.brick_node(r->o.node_ctx, i * r->nstripes + sp->idx);
            uint32_t gi = 0;
            while (gi < sp->ngrp && gnode[gi] != node)
                gi++;
            if (gi == sp->ngrp)
                gnode[sp->ngrp++] = node;
            sp->grp_of[i] = gi;
        }
        if (!sp->ngrp)
            sp->ngrp = 1;
    }
    sp->gbase = calloc(sp->ngrp, sizeof *sp->gbase);
    sp->gsize = calloc(sp->ngrp, sizeof *sp->gsize);
    sp->nfree = calloc(sp->ngrp, sizeof *sp->nfree);
    sp->fstack = malloc((sp->nbuf ? sp->nbuf : 1) * sizeof *sp->fstack);
    if (!sp->gbase || !sp->gsize || !sp->nfree || !sp->fstack) {
        free(gnode);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    for (uint32_t i = 0; i < sp->nb; i++)
        sp->gsize[sp->grp_of[i]] += r->nslots;
    for (uint32_t gi = 1; gi < sp->ngrp; gi++)
        sp->gbase[gi] = sp->gbase[gi - 1] + sp->gsize[gi - 1];
    for (uint32_t gi = 0; gi < sp->ngrp; gi++) {
        /* reversed, so the first reads take the lowest buffers */
        for (uint32_t j = 0; j < sp->gsize[gi]; j++)
            sp->fstack[sp->gbase[gi] + j] = sp->gbase[gi] + sp->gsize[gi] - 1 - j;
        sp->nfree[gi] = sp->gsize[gi];
    }
    /* + 64: vector loops may read a word past a brick's last voxel */
    sp->mem_bytes = (size_t)g->slot_bytes * (sp->nbuf ? sp->nbuf : 1) + 64;
    /* whole huge pages: a partial last one would be small pages, and
     * io_uring registers a buffer as huge-page segments only when every
     * page of it is in a folio of the same size */
    sp->mem_bytes = (sp->mem_bytes + (2u << 20) - 1) & ~(size_t)((2u << 20) - 1);
    sp->mem = trex_alloc_huge(sp->mem_bytes);
    if (!sp->mem) {
        free(gnode);
        return trex_err_set(e, -ENOMEM, "out of memory for %zu bytes of slot memory",
                            sp->mem_bytes);
    }
    for (uint32_t gi = 0; gi < sp->ngrp; gi++)
        if (gnode[gi] >= 0)
            numa_tonode_memory(sp->mem + (size_t)sp->gbase[gi] * g->slot_bytes,
                               (size_t)sp->gsize[gi] * g->slot_bytes, gnode[gi]);
    free(gnode);
    /* not faulted in here: the reads fault in what they read into, as
     * they need it (faulting it all in, first or behind the first reads,
     * kept the first frame waiting: docs/READER.md); trex_reader_settle
     * faults it all in to register it */
    /* registered buffers: <= 1 GiB each, on slot-buffer boundaries */
    sp->bufs_per_iov = (uint32_t)((1ull << 30) / g->slot_bytes);
    if (!r->o.no_fixed && sp->bufs_per_iov > 0 && sp->nbuf) {
        sp->niov = (sp->nbuf + sp->bufs_per_iov - 1) / sp->bufs_per_iov;
        sp->iov = calloc(sp->niov, sizeof *sp->iov);
        if (!sp->iov)
            return trex_err_set(e, -ENOMEM, "out of memory");
        for (unsigned i = 0; i < sp->niov; i++) {
            uint32_t n = sp->nbuf - i * sp->bufs_per_iov;
            if (n > sp->bufs_per_iov)
                n = sp->bufs_per_iov;
            sp->iov[i].iov_base = sp->mem + (size_t)i * sp->bufs_per_iov * g->slot_bytes;
            sp->iov[i].iov_len = (size_t)n * g->slot_bytes;
        }
    }
    return 0;
}

void rd_slotmem_free(struct stripe *sp)
{
    free(sp->iov);
    free(sp->grp_of);
    free(sp->gbase);
    free(sp->gsize);
    free(sp->fstack);
    free(sp->nfree);
    trex_free_huge(sp->mem, sp->mem_bytes);
}

#ifndef MADV_POPULATE_WRITE
#define MADV_POPULATE_WRITE 23
#endif

void *rd_populate_thread(void *arg)
{
    struct trex_reader *r = arg;
    pthread_setname_np(pthread_self(), "trex-populate");
    const size_t chunk = (size_t)32 << 20;
    for (uint32_t i = 0; i < r->nstripes; i++) {
        struct stripe *sp = &r->st[i];
        pthread_mutex_lock(&r->mu);
        int want = sp->want_fixed;
        pthread_mutex_unlock(&r->mu);
        if (!want)
            continue;
        /* (the kernel zeroes what it faults in; a page a read faulted in
         * already is left as it is.  Where MADV_POPULATE_WRITE is missing,
         * before 5.14, nothing: the reads and the registration fault the
         * memory in themselves) */
        for (size_t off = 0; off < sp->mem_bytes && !atomic_load(&r->pop_stop); off += chunk) {
            size_t n = sp->mem_bytes - off < chunk ? sp->mem_bytes - off : chunk;
            if (madvise(sp->mem + off, n, MADV_POPULATE_WRITE) != 0)
                break;
        }
        pthread_mutex_lock(&r->mu);
        atomic_store(&sp->populated, 1);
        pthread_cond_broadcast(&r->cv); /* its stripe thread registers it */
        pthread_mutex_unlock(&r->mu);
    }
    return NULL;
}

void rd_try_register(struct trex_reader *r, struct stripe *sp)
{
    if (!sp->want_fixed || !atomic_load(&sp->populated))
        return;
    /* (want_fixed stays set until it is done, for trex_reader_settle;
     * only this stripe's thread calls this) */
    pthread_mutex_unlock(&r->mu);
    const char *why = NULL;
    /* (want_fixed: the engine has register_bufs) */
    int rc = sp->ops->register_bufs(sp->eng, sp->iov, sp->niov, &why);
    pthread_mutex_lock(&r->mu);
    sp->want_fixed = 0;
    if (rc == 0)
        sp->fixed = 1;
    else
        rd_note(r, "io_uring: %s; using plain reads", why ? why : "cannot register buffers");
    pthread_cond_broadcast(&r->cv); /* trex_reader_settle */
}
