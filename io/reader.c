/* The streaming reader: striped readers into a ring of K+1 time steps.
 * This file: the consumer's side (acquire, release, done) and set-up;
 * ring.c the schedule and the slots, stripe.c the reader threads,
 * slotmem.c their memory, engine.c the I/O engines and files.
 *
 * Threads and ordering.  One mutex (r->mu) guards the ring (slots, brick
 * states, refs), the schedule and the statistics; one condition variable
 * (r->cv) is broadcast whenever any of them changes.  Each stripe has one
 * thread that owns its engine, its files, its request table and its
 * in-flight payloads; it takes PENDING bricks of its stripe from the
 * slots in the order the slots were given out (the schedule's order),
 * reads them outside the lock, verifies the checksum outside the lock,
 * and publishes READY or ERROR under the lock.  Slot memory is a pool of
 * buffers; a (slot, brick) takes one when its read starts and holds it
 * until the slot is freed -- the consumer is done with its step, no view
 * of it is held and no read into it is in flight (done && !refs &&
 * !outstanding) -- or until the consumer gives the brick back and no
 * view or read holds it (bdone && !brefs, not INFLIGHT): that is what
 * keeps the kernel from writing into memory a consumer is looking at.
 * A seek drops slots by bumping their generation; reads of
 * an old generation are cancelled where the engine can, and their
 * completions are discarded.  Destroy sets `stop`; each stripe thread
 * cancels and drains what it has in flight, then exits. */#include "reader_priv.h"

#include <errno.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void rd_note(struct trex_reader *r, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
void rd_note(struct trex_reader *r, const char *fmt, ...)
{
    char line[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    if (strstr(r->notes, line))
        return; /* once */
    size_t n = strlen(r->notes);
    snprintf(r->notes + n, sizeof r->notes - n, "%s%s", n ? "\n" : "", line);
}

/* ---- consumer ---------------------------------------------------------- */

/* Will `pos` be given a slot later in the schedule? (under mu) */
static int coming(const struct trex_reader *r, uint64_t pos)
{
    return rd_more(r) && pos >= r->cursor && pos - r->base < r->count;
}

int trex_reader_acquire(struct trex_reader *r, uint64_t pos, uint32_t brick, int flags,
                        struct trex_brick_view *v, struct trex_err *e)
{
    const struct trex_geom *g = r->g;
    if (brick >= g->nbricks)
        return trex_err_set(e, -ERANGE, "brick %u out of range (%u bricks)", brick, g->nbricks);
    pthread_mutex_lock(&r->mu);
    int rc;
    for (;;) {
        if (r->stop) {
            if (r->fail)
                rc = trex_err_set(e, r->fail, "%s", r->fail_msg);
            else
                rc = trex_err_set(e, -ECANCELED, "the reader was interrupted");
            break;
        }
        struct rslot *sl = rd_slot_of(r, pos);
        uint32_t step = sl ? (uint32_t)sl->step : 0;
        if (sl && !sl->done) {
            uint8_t st = sl->state[brick];
            if (st == B_READY) {
                sl->refs++;
                sl->brefs[brick]++;
                unsigned k = (unsigned)(sl - r->slot);
                struct stripe *sp = &r->st[brick % r->nstripes];
                v->data = sp->mem + (size_t)sl->buf[brick] * g->slot_bytes;
                for (int a = 0; a < 3; a++)
                    v->dims[a] = g->sdims[a];
                v->stride[0] = g->vbytes;
                v->stride[1] = (size_t)g->vbytes * g->sdims[0];
                v->stride[2] = v->stride[1] * g->sdims[1];
                v->ghost = g->ghost;
                v->vbytes = g->vbytes;
                v->step = step;
                v->brick = brick;
                trex_geom_brick_box(g, brick, v->lo, v->hi);
                v->slot_ = k;
                v->id_ = sl->id;
                rc = 0;
                break;
            }
            if (st == B_IDLE || st == B_GONE) {
                rc = trex_err_set(e, -ENODATA,
                                  st == B_IDLE ? "step %u brick %u was not asked for"
                                               : "step %u brick %u was given back",
                                  step, brick);
                break;
            }
            if (st == B_ERROR) {
                int err = sl->err[brick];
                rc = trex_err_set(e, err, "%s: step %u brick %u: %s",
                                  trex_store_brick_path(r->s, brick), step, brick,
                                  err == -EBADMSG ? "checksum mismatch"
                                                  : strerror(-err));
                break;
            }
        } else if (!coming(r, pos) || r->stop) {
            rc = trex_err_set(e, -ENOENT, "position %llu is not coming in the schedule",
                              (unsigned long long)pos);
            break;
        }
        if (flags & TREX_NONBLOCK) {
            rc = -EAGAIN;
            break;
        }
        pthread_cond_wait(&r->cv, &r->mu);
    }
    pthread_mutex_unlock(&r->mu);
    return rc;
}

void trex_reader_release(struct trex_reader *r, const struct trex_brick_view *v)
{
    pthread_mutex_lock(&r->mu);
    struct rslot *sl = &r->slot[v->slot_];
    if (sl->refs && sl->step == (int64_t)v->step && sl->id == v->id_ &&
        v->brick < r->g->nbricks && sl->brefs[v->brick]) {
        sl->refs--;
        sl->brefs[v->brick]--;
        rd_brick_try_free(r, sl, v->brick);
        rd_try_free(r, sl);
        rd_assign(r);
    }
    pthread_mutex_unlock(&r->mu);
}

int trex_reader_brick_done(struct trex_reader *r, uint64_t pos, uint32_t brick)
{
    if (brick >= r->g->nbricks)
        return -ERANGE;
    pthread_mutex_lock(&r->mu);
    struct rslot *sl = rd_slot_of(r, pos);
    int rc = -ENOENT;
    if (sl && !sl->done) {
        uint8_t was = sl->state[brick];
        sl->bdone[brick] = 1;
        rd_brick_try_free(r, sl, brick);
        if (sl->state[brick] != was)
            pthread_cond_broadcast(&r->cv); /* a waiter for it gets -ENODATA now */
        rc = 0;
    }
    pthread_mutex_unlock(&r->mu);
    return rc;
}

int trex_reader_done(struct trex_reader *r, uint64_t pos)
{
    pthread_mutex_lock(&r->mu);
    struct rslot *sl = rd_slot_of(r, pos);
    int rc = -ENOENT;
    if (sl && !sl->done) {
        sl->done = 1;
        for (uint32_t b = 0; b < r->g->nbricks; b++)
            if (sl->state[b] == B_PENDING)
                sl->state[b] = B_IDLE;
        rd_try_free(r, sl);
        r->ahead |= pos == r->base;
        rd_assign(r);
        rc = 0;
    }
    pthread_mutex_unlock(&r->mu);
    return rc;
}

void trex_reader_ahead(struct trex_reader *r)
{
    pthread_mutex_lock(&r->mu);
    r->ahead = 1;
    rd_assign(r);
    pthread_mutex_unlock(&r->mu);
}

void trex_reader_interrupt(struct trex_reader *r)
{
    pthread_mutex_lock(&r->mu);
    r->stop = 1;
    pthread_cond_broadcast(&r->cv);
    pthread_mutex_unlock(&r->mu);
}

unsigned trex_reader_threads(const struct trex_reader *r) { return r->nstripes; }

void trex_reader_thread_times(struct trex_reader *r, unsigned i, double until,
                              struct trex_reader_times *t)
{
    memset(t, 0, sizeof *t);
    if (i >= r->nstripes)
        return;
    pthread_mutex_lock(&r->mu);
    struct stripe *sp = &r->st[i];
    double acc[3];
    trex_acct_totals(&sp->acct, until > 0 ? until : trex_now(), acc);
    pthread_mutex_unlock(&r->mu);
    t->busy = acc[TREX_BUSY];
    t->starved = acc[TREX_STARVED];
    t->blocked = acc[TREX_BLOCKED];
}

void trex_reader_stats(struct trex_reader *r, struct trex_reader_stats *st)
{
    pthread_mutex_lock(&r->mu);
    *st = r->stats;
    st->bufs_held = r->bufs_held;
    pthread_mutex_unlock(&r->mu);
}

const char *trex_reader_notes(const struct trex_reader *r)
{
    /* (a stripe thread may add one while playback runs) */
    struct trex_reader *w = (struct trex_reader *)r;
    if (!r->st)
        return r->notes;
    pthread_mutex_lock(&w->mu);
    memcpy(w->notes_out, r->notes, sizeof w->notes_out);
    pthread_mutex_unlock(&w->mu);
    return r->notes_out;
}

void trex_reader_settle(struct trex_reader *r)
{
    pthread_mutex_lock(&r->mu);
    int want = 0;
    for (uint32_t i = 0; i < r->nstripes; i++)
        want |= r->st[i].want_fixed;
    if (want && !r->pop_started && !r->stop && !r->fail) {
        int pt = pthread_create(&r->pop_tid, NULL, rd_populate_thread, r);
        if (pt) {
            rd_note(r, "cannot start a thread to fault the ring in: %s; using plain reads",
                    strerror(pt));
            for (uint32_t i = 0; i < r->nstripes; i++)
                r->st[i].want_fixed = 0;
        } else
            r->pop_started = 1;
    }
    for (;;) {
        int waiting = 0;
        for (uint32_t i = 0; i < r->nstripes; i++)
            waiting |= r->st[i].want_fixed;
        if (!waiting || r->stop || r->fail)
            break;
        pthread_cond_wait(&r->cv, &r->mu);
    }
    pthread_mutex_unlock(&r->mu);
}
enum trex_engine trex_reader_engine(const struct trex_reader *r) { return r->engine; }
int trex_reader_direct(const struct trex_reader *r) { return r->direct; }
int trex_reader_fixed(const struct trex_reader *r)
{
    /* every stripe's, each set by its thread when it registers its memory */
    struct trex_reader *w = (struct trex_reader *)r;
    pthread_mutex_lock(&w->mu);
    int f = r->nstripes > 0;
    for (uint32_t i = 0; i < r->nstripes; i++)
        f &= r->st[i].fixed;
    pthread_mutex_unlock(&w->mu);
    return f;
}

/* ---- set-up and tear-down ------------------------------------------------------- */

void trex_reader_destroy(struct trex_reader *r)
{
    if (!r)
        return;
    if (r->st) {
        atomic_store(&r->pop_stop, 1);
        if (r->pop_started)
            pthread_join(r->pop_tid, NULL);
        pthread_mutex_lock(&r->mu);
        r->stop = 1;
        pthread_cond_broadcast(&r->cv);
        pthread_mutex_unlock(&r->mu);
        for (uint32_t i = 0; i < r->nstripes; i++)
            if (r->st[i].started)
                pthread_join(r->st[i].tid, NULL);
        for (uint32_t i = 0; i < r->nstripes; i++) {
            struct stripe *sp = &r->st[i];
            if (sp->eng)
                sp->ops->exit(sp->eng);
            if (sp->fds)
                rd_close_files(sp);
            free(sp->fds);
            rd_slotmem_free(sp);
            free(sp->pl);
            free(sp->rq);
            free(sp->cq);
        }
        free(r->st);
        pthread_mutex_destroy(&r->mu);
        pthread_cond_destroy(&r->cv);
    }
    for (uint32_t k = 0; r->slot && k < r->nslots; k++) {
        free(r->slot[k].state);
        free(r->slot[k].err);
        free(r->slot[k].cursor);
        free(r->slot[k].order);
        free(r->slot[k].buf);
        free(r->slot[k].brefs);
        free(r->slot[k].bdone);
    }
    free(r->slot);
    free(r->mask);
    free(r->rank);
    free(r->keys);
    free(r->list);
    free(r);
}

static int setup_stripe(struct trex_reader *r, struct stripe *sp, struct trex_err *e)
{
    const struct trex_geom *g = r->g;
    sp->r = r;
    sp->nb = g->nbricks / r->nstripes + (sp->idx < g->nbricks % r->nstripes);
    sp->ooff = sp->idx ? sp[-1].ooff + sp[-1].nb : 0;
    sp->fds = malloc((sp->nb ? sp->nb : 1) * sizeof *sp->fds);
    if (!sp->fds)
        return trex_err_set(e, -ENOMEM, "out of memory");
    for (uint32_t i = 0; i < sp->nb; i++)
        sp->fds[i] = -1;
    int rc;
    if ((rc = rd_slotmem_init(r, sp, e)) < 0 || (rc = rd_files_open(r, sp, e)) < 0)
        return rc;
    sp->depth = r->o.queue_depth;
    /* payloads in flight, plus as many again completed and waiting to be
     * verified while the queue is refilled */
    sp->npl = 2 * sp->depth;
    sp->pl = calloc(sp->npl, sizeof *sp->pl);
    sp->rq = calloc(sp->depth, sizeof *sp->rq);
    sp->cq = calloc(sp->depth, sizeof *sp->cq);
    if (!sp->pl || !sp->rq || !sp->cq)
        return trex_err_set(e, -ENOMEM, "out of memory");
    return rd_engine_init(r, sp, e);
}

int trex_reader_create(struct trex_store *s, const struct trex_reader_opts *o,
                       struct trex_reader **out, struct trex_err *e)
{
    *out = NULL;
    struct trex_reader *r = calloc(1, sizeof *r);
    if (!r)
        return trex_err_set(e, -ENOMEM, "out of memory");
    r->s = s;
    r->g = trex_store_geom(s);
    const struct trex_manifest *m = trex_store_manifest(s);
    r->steps = m->steps;
    r->nstripes = m->nstripes;
    if (o)
        r->o = *o;
    if ((unsigned)r->o.engine >= TREX_ENGINE_COUNT)
        r->o.engine = TREX_ENGINE_URING;
    if (!r->o.ring_steps)
        r->o.ring_steps = 2;
    if (!r->o.queue_depth)
        r->o.queue_depth = 16;
    if (!r->o.request_bytes)
        r->o.request_bytes = 1u << 20;
    int rc;
    if (r->o.ring_steps > 255 || r->o.queue_depth > 4096 || r->o.request_bytes % TREX_ALIGN) {
        rc = trex_err_set(e, -EINVAL,
                          "reader: ring of %u steps, queue depth %u or request size %u is "
                          "out of range",
                          r->o.ring_steps, r->o.queue_depth, r->o.request_bytes);
        goto fail;
    }
    r->nslots = r->o.ring_steps + 1;
    r->engine = r->o.engine;
    const struct trex_geom *g = r->g;
    r->slot = calloc(r->nslots, sizeof *r->slot);
    r->mask = malloc(g->nbricks);
    r->rank = malloc((g->nbricks ? g->nbricks : 1) * sizeof *r->rank);
    r->keys = malloc((g->nbricks ? g->nbricks : 1) * sizeof *r->keys);
    if (!r->slot || !r->mask || !r->rank || !r->keys) {
        rc = trex_err_set(e, -ENOMEM, "out of memory");
        goto fail;
    }
    for (uint32_t k = 0; k < r->nslots; k++) {
        struct rslot *sl = &r->slot[k];
        sl->step = -1;
        sl->state = calloc(g->nbricks, 1);
        sl->err = calloc(g->nbricks, sizeof *sl->err);
        sl->cursor = calloc(r->nstripes, sizeof *sl->cursor);
        sl->order = malloc((g->nbricks ? g->nbricks : 1) * sizeof *sl->order);
        sl->buf = malloc(g->nbricks * sizeof *sl->buf);
        sl->brefs = calloc(g->nbricks, sizeof *sl->brefs);
        sl->bdone = calloc(g->nbricks, 1);
        if (!sl->state || !sl->err || !sl->cursor || !sl->order || !sl->buf || !sl->brefs || !sl->bdone) {
            rc = trex_err_set(e, -ENOMEM, "out of memory");
            goto fail;
        }
        for (uint32_t b = 0; b < g->nbricks; b++)
            sl->buf[b] = NO_BUF;
    }
    pthread_mutex_init(&r->mu, NULL);
    pthread_cond_init(&r->cv, NULL);
    r->st = calloc(r->nstripes, sizeof *r->st);
    if (!r->st) {
        pthread_mutex_destroy(&r->mu);
        pthread_cond_destroy(&r->cv);
        rc = trex_err_set(e, -ENOMEM, "out of memory");
        goto fail;
    }
    r->direct = 1;
    for (uint32_t i = 0; i < r->nstripes; i++) {
        r->st[i].idx = i;
        if ((rc = setup_stripe(r, &r->st[i], e)) < 0)
            goto fail;
        r->direct &= r->st[i].direct;
    }
    /* the slot memory is faulted in by the reads, as they need it; only
     * trex_reader_settle faults it all in (and registers it) */
    for (uint32_t i = 0; i < r->nstripes; i++) {
        /* the thread's account starts now, waiting, as the pipeline's
         * threads' do: a thread the scheduler starts late has not lost
         * that time from its busy + starved + blocked */
        trex_acct_start(&r->st[i].acct, trex_now(), TREX_STARVED);
        int t = pthread_create(&r->st[i].tid, NULL, rd_stripe_thread, &r->st[i]);
        if (t) {
            rc = trex_err_set(e, -t, "cannot start reader threads: %s", strerror(t));
            goto fail;
        }
        r->st[i].started = 1;
    }
    *out = r;
    return 0;
fail:
    trex_reader_destroy(r);
    return rc;
}
