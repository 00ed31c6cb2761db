/* The reader's stripe threads: each takes PENDING bricks of its stripe in
 * the schedule's order, issues their reads on its engine, reaps, resubmits
 * short reads, verifies checksums outside the lock and publishes the
 * bricks. */
#include "reader_priv.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

/* Next PENDING brick of this stripe, earliest slot first (under mu). */
static int take_pending(struct trex_reader *r, struct stripe *sp, uint32_t *slot, uint32_t *brick)
{
    struct rslot *best = NULL;
    for (uint32_t k = 0; k < r->nslots; k++) {
        struct rslot *sl = &r->slot[k];
        if (sl->step < 0 || sl->done || sl->cursor[sp->idx] >= sp->nb)
            continue;
        if (!best || sl->seq < best->seq)
            best = sl;
    }
    while (best) {
        uint32_t *c = &best->cursor[sp->idx];
        while (*c < sp->nb) {
            uint32_t b = best->order[sp->ooff + (*c)++];
            if (best->state[b] == B_PENDING) {
                best->state[b] = B_INFLIGHT;
                best->buf[b] = rd_buf_take(r, b);
                best->outstanding++;
                *slot = (uint32_t)(best - r->slot);
                *brick = b;
                return 1;
            }
        }
        /* this slot has nothing more for us; look at the next one */
        struct rslot *next = NULL;
        for (uint32_t k = 0; k < r->nslots; k++) {
            struct rslot *sl = &r->slot[k];
            if (sl->step < 0 || sl->done || sl->cursor[sp->idx] >= sp->nb)
                continue;
            if (!next || sl->seq < next->seq)
                next = sl;
        }
        best = next;
    }
    return 0;
}

static void finish_payload(struct trex_reader *r, struct stripe *sp, struct payload *p)
{
    const struct trex_geom *g = r->g;
    int err = p->err;
    pthread_mutex_lock(&r->mu);
    struct rslot *sl = &r->slot[p->slot];
    int current = sl->gen == p->gen && !sl->done;
    int64_t step = sl->step;
    uint64_t key = sl->key;
    pthread_mutex_unlock(&r->mu);
    if (current && !err && !r->o.no_verify &&
        trex_hash(p->mem, g->payload_bytes) !=
            trex_store_rec(r->s, (uint32_t)step, p->brick)->checksum)
        err = -EBADMSG;
    if (current && r->o.on_read)
        r->o.on_read(r->o.on_read_ctx, sp->idx, key, (uint32_t)step, p->brick, p->t_take, trex_now(),
                     err);
    pthread_mutex_lock(&r->mu);
    if (sl->gen == p->gen && !sl->done) {
        sl->state[p->brick] = err ? B_ERROR : B_READY;
        sl->err[p->brick] = err;
        rd_brick_try_free(r, sl, p->brick); /* given back while it was read */
        if (err)
            r->stats.errors++;
        else {
            r->stats.bytes += g->payload_bytes;
            r->stats.bricks++;
        }
    } else {
        r->stats.cancelled++;
    }
    sl->outstanding--;
    rd_try_free(r, sl);
    rd_assign(r);
    pthread_mutex_unlock(&r->mu);
    p->used = 0;
    (void)sp;
}

/* The stripe thread's loop: (1) take PENDING bricks as payloads, (2) stop
 * and cancel payloads of dropped slots, (3) fill the device queue, (4)
 * verify and publish the payloads the last reap completed -- after the
 * queue is full again, so hashing never leaves the device idle -- and
 * (5) reap completions, resubmitting short reads, -EAGAIN and -EINTR. */
void *rd_stripe_thread(void *arg)
{
    struct stripe *sp = arg;
    struct trex_reader *r = sp->r;
    const struct trex_geom *g = r->g;
    char name[16];
    snprintf(name, sizeof name, "trex-read-%u", sp->idx);
    pthread_setname_np(pthread_self(), name);
    uint64_t part_max = r->o.request_bytes;
    struct trex_io_req batch[64];
    pthread_mutex_lock(&r->mu);
    rd_set_state(sp, TREX_BUSY); /* from its creation until now it waited to run */
    for (;;) {
        rd_try_register(r, sp); /* once the populating thread is through */
        /* 1. new payloads, only as many as the free queue entries need:
         * each takes a buffer, and the fewer buffers are in use, the more
         * of them are still in the caches when they are read into again */
        long want = (long)sp->depth - (long)sp->inflight;
        for (unsigned i = 0; i < sp->npl; i++) {
            const struct payload *c = &sp->pl[i];
            if (c->used && !c->complete && c->issued < c->total)
                want -= (long)((c->total - c->issued + c->part - 1) / c->part);
        }
        for (unsigned i = 0; i < sp->npl && !r->stop && want > 0; i++) {
            struct payload *p = &sp->pl[i];
            uint32_t k, b;
            if (p->used || !take_pending(r, sp, &k, &b))
                continue;
            struct rslot *sl = &r->slot[k];
            /* equal parts of at most request_bytes, multiples of 4096 */
            uint64_t total = g->slot_bytes, nparts = (total + part_max - 1) / part_max;
            uint64_t part = (total / nparts + TREX_ALIGN - 1) / TREX_ALIGN * TREX_ALIGN;
            *p = (struct payload){.used = 1, .slot = k, .brick = b, .gen = sl->gen,
                                  .buf = sl->buf[b], .total = total, .part = part,
                                  .file_off = trex_store_payload_offset(r->s, (uint32_t)sl->step),
                                  .mem = sp->mem + (size_t)sl->buf[b] * g->slot_bytes,
                                  .seq = ++sp->take_seq,
                                  .t_take = trex_now()};
            want -= (long)((total + part - 1) / part);
        }
        /* 2. payloads of dropped slots: issue nothing more, cancel what flies */
        int any = 0;
        for (unsigned i = 0; i < sp->npl; i++) {
            struct payload *p = &sp->pl[i];
            if (!p->used)
                continue;
            any = 1;
            struct rslot *sl = &r->slot[p->slot];
            if ((sl->gen != p->gen || sl->done || r->stop) && !p->cancel_sent && !p->complete) {
                p->cancel_sent = 1;
                p->issued = p->total;
                if (sp->ops->cancel)
                    for (unsigned q = 0; q < sp->depth; q++)
                        if (sp->rq[q].used && sp->rq[q].pl == i)
                            sp->ops->cancel(sp->eng, q);
                if (!p->parts)
                    p->complete = 1;
            }
        }
        if (!sp->inflight && !any) {
            if (r->stop)
                break;
            /* nothing to read: the ring is full (the consumer holds every
             * slot: blocked) or the schedule has nothing more (starved) */
            rd_set_state(sp, rd_more(r) ? TREX_BLOCKED : TREX_STARVED);
            pthread_cond_wait(&r->cv, &r->mu);
            rd_set_state(sp, TREX_BUSY);
            continue;
        }
        pthread_mutex_unlock(&r->mu);

        /* 3. fill the queue, 64 requests per submit, oldest payload first
         * (in the schedule's order: a payload left behind would keep its
         * step waiting while later ones are read) */
        for (;;) {
            unsigned nb = 0;
            while (nb < 64 && sp->inflight + nb < sp->depth) {
                unsigned i = sp->npl;
                for (unsigned j = 0; j < sp->npl; j++) {
                    const struct payload *c = &sp->pl[j];
                    if (c->used && !c->complete && c->issued < c->total &&
                        (i == sp->npl || c->seq < sp->pl[i].seq))
                        i = j;
                }
                if (i == sp->npl)
                    break;
                struct payload *p = &sp->pl[i];
                while (p->used && !p->complete && p->issued < p->total &&
                       sp->inflight + nb < sp->depth && nb < 64) {
                    unsigned q = sp->rq_hint;
                    while (sp->rq[q].used)
                        q = (q + 1) % sp->depth;
                    sp->rq_hint = (q + 1) % sp->depth;
                    uint64_t len = p->total - p->issued < p->part ? p->total - p->issued : p->part;
                    struct req *rqp = &sp->rq[q];
                    rqp->used = 1;
                    rqp->pl = i;
                    rqp->io = (struct trex_io_req){
                        .tag = q, .file = p->brick / r->nstripes, .buf = p->mem + p->issued,
                        .off = p->file_off + p->issued, .len = (uint32_t)len,
                        .buf_index = sp->fixed ? (int)(p->buf / sp->bufs_per_iov) : -1};
                    batch[nb++] = rqp->io;
                    p->issued += len;
                    p->parts++;
                }
            }
            if (!nb)
                break;
            int s = sp->ops->submit(sp->eng, batch, nb);
            unsigned queued = s > 0 ? (unsigned)s : 0;
            sp->inflight += queued;
            for (unsigned j = queued; j < nb; j++) {
                /* not queued: take it back; if nothing went, fail the payload */
                struct req *rqp = &sp->rq[batch[j].tag];
                struct payload *p = &sp->pl[rqp->pl];
                p->parts--;
                p->issued -= batch[j].len;
                rqp->used = 0;
                if (s < 0 && !p->err) {
                    p->err = s;
                    p->issued = p->total;
                }
                if (p->err && !p->parts)
                    p->complete = 1;
            }
            if (queued < nb)
                break;
        }

        /* 4. verify and publish what is complete */
        for (unsigned i = 0; i < sp->npl; i++)
            if (sp->pl[i].used && sp->pl[i].complete)
                finish_payload(r, sp, &sp->pl[i]);

        /* 5. completions */
        if (sp->inflight) {
            unsigned before = sp->inflight;
            int n = sp->ops->reap(sp->eng, sp->cq, 1, sp->depth);
            pthread_mutex_lock(&r->mu);
            /* in flight at this reap: halfway between before and after it */
            r->stats.inflight_sum += 2ull * before - (n > 0 ? (unsigned)n : 0);
            r->stats.inflight_samples += 2;
            r->stats.requests += n > 0 ? (unsigned)n : 0;
            pthread_mutex_unlock(&r->mu);
            for (int j = 0; j < n; j++) {
                struct req *rqp = &sp->rq[sp->cq[j].tag];
                struct payload *p = &sp->pl[rqp->pl];
                int32_t res = sp->cq[j].res;
                int again = (res == -EAGAIN || res == -EINTR) && !p->cancel_sent;
                if (res > 0 && (uint32_t)res < rqp->io.len && !p->cancel_sent) {
                    /* a short read: ask for the rest */
                    rqp->io.buf = (unsigned char *)rqp->io.buf + res;
                    rqp->io.off += (uint32_t)res;
                    rqp->io.len -= (uint32_t)res;
                    again = 1;
                }
                if (again) {
                    if (sp->ops->submit(sp->eng, &rqp->io, 1) == 1) {
                        pthread_mutex_lock(&r->mu);
                        r->stats.resubmits++;
                        pthread_mutex_unlock(&r->mu);
                        continue;
                    }
                    res = -EIO;
                }
                sp->inflight--;
                rqp->used = 0;
                p->parts--;
                if (res == 0)
                    res = -ENODATA; /* end of file inside a payload */
                if (res < 0 && !p->err) {
                    p->err = res;
                    p->issued = p->total; /* issue no more of it */
                }
                if (!p->parts && p->issued >= p->total)
                    p->complete = 1;
            }
            if (n < 0) {
                /* The engine is broken.  Its requests may still be in the
                 * kernel, writing into their buffers, so no buffer may be
                 * read into again: the whole reader stops, and every
                 * acquire reports the failure (the engine's exit at
                 * destroy waits for the kernel).  What was in flight is
                 * failed, never published. */
                pthread_mutex_lock(&r->mu);
                if (!r->fail) {
                    r->fail = n;
                    snprintf(r->fail_msg, sizeof r->fail_msg,
                             "%s: the %s engine failed waiting for reads: %s; reading stopped",
                             trex_store_brick_path(r->s, sp->idx), sp->ops->name, strerror(-n));
                }
                r->stop = 1;
                pthread_cond_broadcast(&r->cv);
                pthread_mutex_unlock(&r->mu);
                for (unsigned q = 0; q < sp->depth; q++)
                    if (sp->rq[q].used) {
                        struct payload *p = &sp->pl[sp->rq[q].pl];
                        sp->rq[q].used = 0;
                        sp->inflight--;
                        if (!p->err)
                            p->err = n;
                        p->issued = p->total;
                        if (!--p->parts)
                            p->complete = 1;
                    }
            }
        }
        pthread_mutex_lock(&r->mu);
    }
    pthread_mutex_unlock(&r->mu);
    return NULL;
}
