/* The streaming reader: striped readers into a ring of K+1 time steps.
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
 * cancels and drains what it has in flight, then exits. */
#include "reader_priv.h"

#include <errno.h>
#include <numa.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>

/* GONE: read, then given back by the consumer (trex_reader_brick_done) */
enum { B_IDLE, B_PENDING, B_INFLIGHT, B_READY, B_ERROR, B_GONE };

#define NO_BUF UINT32_MAX

struct rslot {
    int64_t step;            /* -1: free */
    uint64_t key;            /* the step, or its position in a list schedule */
    uint64_t seq;            /* order given out */
    uint32_t gen;
    int done;                /* consumer finished, or dropped by a seek */
    unsigned refs, outstanding;
    uint8_t *state;          /* per brick */
    int *err;                /* per brick: -errno of a failed read */
    uint32_t *cursor;        /* per stripe: next brick index to look at */
    uint32_t *buf;           /* per brick: its stripe's buffer, or NO_BUF */
    unsigned *brefs;         /* per brick: views held */
    uint8_t *bdone;          /* per brick: the consumer is done with it */
};

struct payload {
    int used, cancel_sent, complete; /* complete: all parts back, to publish */
    uint32_t slot, brick, gen, buf;
    uint64_t issued, total;  /* bytes handed to requests / to read */
    uint64_t part;           /* request size for this payload */
    unsigned parts;          /* requests in flight */
    int err;
    uint64_t file_off;
    unsigned char *mem;
    double t_take;           /* when it was taken (seconds, CLOCK_MONOTONIC) */
    uint64_t seq;            /* taking order: requests are issued oldest payload first */
};

struct req {
    int used;
    unsigned pl;             /* payload index */
    struct trex_io_req io;
};

struct stripe {
    struct trex_reader *r;
    unsigned idx;
    pthread_t tid;
    int started;
    const struct trex_io_ops *ops;
    void *eng;
    int fixed, direct;
    int *fds;                /* bricks idx, idx + S, ... */
    uint32_t nb;
    /* Slot memory: a pool of nbuf slot-sized buffers (K+1 per brick of
     * the stripe), in groups: one per NUMA node its bricks are on, or one.
     * A (slot, brick) takes a buffer of its brick's group when its read
     * starts and gives it back when the slot is freed or the consumer is
     * done with the brick.  Each group's free buffers are a stack, so the
     * buffer given back last is the next one read into: with a consumer
     * that keeps up, the reads land in memory still in the caches. */
    unsigned char *mem;
    size_t mem_bytes;
    uint32_t nbuf, ngrp;
    uint32_t *grp_of;        /* local brick i (brick i*S + idx) -> group */
    uint32_t *gbase, *gsize; /* group g: buffers gbase[g] .. + gsize[g] */
    uint32_t *fstack, *nfree;/* group g's free buffers: fstack[gbase[g] ..], nfree[g] of them */
    struct iovec *iov;
    unsigned niov;
    uint32_t bufs_per_iov;
    unsigned depth, npl, inflight, rq_hint;
    uint64_t take_seq;
    struct payload *pl;
    struct req *rq;
    struct trex_io_cqe *cq;
    struct trex_acct acct; /* busy / starved / blocked (under mu) */
};

/* Switch the stripe's state (under mu). */
static void set_state(struct stripe *sp, int state) { trex_acct_set(&sp->acct, state); }

struct trex_reader {
    struct trex_store *s;
    const struct trex_geom *g;
    uint32_t steps, nstripes, nslots;
    struct trex_reader_opts o;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    struct rslot *slot;
    uint8_t *mask;           /* scratch for needed() */
    uint64_t seqctr;
    /* schedule: a range (dir, loop, lo, hi; keys are steps) or a list
     * (keys are positions in it) */
    int planned, end;
    uint64_t cursor;
    uint32_t lo, hi;
    int dir, loop;
    uint32_t *list;
    uint64_t nlist;
    int stop;
    struct stripe *st;
    enum trex_engine engine;
    int direct, fixed;
    char notes[1024];
    struct trex_reader_stats stats;
    unsigned bufs_held;      /* slot buffers in use, all stripes */
    int fail;                /* -errno of a broken engine: everything stops */
    char fail_msg[512];
};

static const char *const engine_names[TREX_ENGINE_COUNT] = {"io_uring", "libaio", "pread"};
static const struct trex_io_ops *const engine_ops[TREX_ENGINE_COUNT] = {
    &trex_io_uring_ops, &trex_io_aio_ops, &trex_io_sync_ops};

const char *trex_engine_name(enum trex_engine e)
{
    return (unsigned)e < TREX_ENGINE_COUNT ? engine_names[e] : "?";
}

int trex_engine_parse(const char *s, enum trex_engine *out)
{
    static const struct {
        const char *n;
        enum trex_engine e;
    } t[] = {{"io_uring", TREX_ENGINE_URING}, {"uring", TREX_ENGINE_URING},
             {"libaio", TREX_ENGINE_AIO},     {"aio", TREX_ENGINE_AIO},
             {"pread", TREX_ENGINE_PREAD},    {"sync", TREX_ENGINE_PREAD},
             {"psync", TREX_ENGINE_PREAD}};
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
        if (!strcmp(s, t[i].n)) {
            *out = t[i].e;
            return 0;
        }
    return -EINVAL;
}

static void add_note(struct trex_reader *r, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
static void add_note(struct trex_reader *r, const char *fmt, ...)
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

/* ---- the schedule (under mu) ------------------------------------------ */

static uint32_t key_step(const struct trex_reader *r, uint64_t key)
{
    return r->list ? r->list[key] : (uint32_t)key;
}

static int plan_next(const struct trex_reader *r, uint64_t t, uint64_t *out)
{
    if (r->list) {
        *out = t + 1;
        return t + 1 < r->nlist;
    }
    if (r->dir > 0) {
        if (t < r->hi) {
            *out = t + 1;
            return 1;
        }
    } else if (t > r->lo) {
        *out = t - 1;
        return 1;
    }
    if (!r->loop)
        return 0;
    *out = r->dir > 0 ? r->lo : r->hi;
    return 1;
}

static struct rslot *slot_of(struct trex_reader *r, uint64_t key)
{
    for (uint32_t k = 0; k < r->nslots; k++)
        if (r->slot[k].step >= 0 && r->slot[k].key == key)
            return &r->slot[k];
    return NULL;
}

/* A buffer for brick b's next read (under mu).  Never fails: each
 * (slot, brick) holds at most one, and a group has K+1 per brick. */
static uint32_t buf_take(struct trex_reader *r, uint32_t b)
{
    struct stripe *sp = &r->st[b % r->nstripes];
    uint32_t gi = sp->grp_of[b / r->nstripes];
    if (++r->bufs_held > r->stats.max_bufs_held)
        r->stats.max_bufs_held = r->bufs_held;
    return sp->fstack[sp->gbase[gi] + --sp->nfree[gi]];
}

/* Brick b of sl gives its buffer back, if it has one (under mu). */
static void buf_give(struct trex_reader *r, struct rslot *sl, uint32_t b)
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
static void try_free(struct trex_reader *r, struct rslot *sl)
{
    if (sl->step >= 0 && sl->done && !sl->refs && !sl->outstanding) {
        sl->step = -1;
        for (uint32_t b = 0; b < r->g->nbricks; b++)
            buf_give(r, sl, b);
    }
}

/* Brick b of sl, given back by the consumer: its buffer goes back once
 * no view and no read holds it; a brick not read yet is not read (under
 * mu). */
static void brick_try_free(struct trex_reader *r, struct rslot *sl, uint32_t b)
{
    if (!sl->bdone[b] || sl->brefs[b])
        return;
    if (sl->state[b] == B_PENDING)
        sl->state[b] = B_IDLE;
    else if (sl->state[b] == B_READY || sl->state[b] == B_ERROR) {
        sl->state[b] = B_GONE;
        buf_give(r, sl, b);
    }
}

/* Give free slots to the next steps of the schedule. */
static void assign(struct trex_reader *r)
{
    const struct trex_geom *g = r->g;
    while (r->planned && !r->end && !r->stop) {
        uint64_t key = r->cursor;
        uint32_t t = key_step(r, key);
        if (slot_of(r, key))
            break; /* still held from the previous lap */
        struct rslot *sl = NULL;
        for (uint32_t k = 0; k < r->nslots && !sl; k++)
            if (r->slot[k].step < 0)
                sl = &r->slot[k];
        if (!sl)
            break;
        sl->step = t;
        sl->key = key;
        sl->seq = ++r->seqctr;
        sl->gen++;
        sl->done = 0;
        sl->refs = 0;
        sl->outstanding = 0;
        if (r->list && r->o.needed_pos) {
            memset(r->mask, 0, g->nbricks);
            r->o.needed_pos(r->o.needed_ctx, key, t, r->mask);
        } else if (r->o.needed) {
            memset(r->mask, 0, g->nbricks);
            r->o.needed(r->o.needed_ctx, t, r->mask);
        } else {
            memset(r->mask, 1, g->nbricks);
        }
        for (uint32_t b = 0; b < g->nbricks; b++) {
            sl->state[b] = r->mask[b] ? B_PENDING : B_IDLE;
            sl->err[b] = 0;
            sl->brefs[b] = 0;
            sl->bdone[b] = 0;
        }
        memset(sl->cursor, 0, r->nstripes * sizeof *sl->cursor);
        unsigned held = 0;
        for (uint32_t k = 0; k < r->nslots; k++)
            held += r->slot[k].step >= 0;
        if (held > r->stats.max_steps_held)
            r->stats.max_steps_held = held;
        if (!plan_next(r, key, &r->cursor))
            r->end = 1;
    }
    pthread_cond_broadcast(&r->cv);
}

/* Drop a slot (seek): nothing more is started, in-flight reads are
 * cancelled by their stripe threads, completions are ignored. */
static void drop(struct trex_reader *r, struct rslot *sl)
{
    if (sl->step < 0 || sl->done)
        return;
    sl->done = 1;
    sl->gen++;
    for (uint32_t b = 0; b < r->g->nbricks; b++)
        if (sl->state[b] == B_PENDING)
            sl->state[b] = B_IDLE;
    try_free(r, sl);
}

int trex_reader_schedule(struct trex_reader *r, uint32_t first, int dir, int loop, uint32_t lo,
                         uint32_t hi)
{
    if (lo > hi || hi >= r->steps || first < lo || first > hi || (dir != 1 && dir != -1))
        return -EINVAL;
    pthread_mutex_lock(&r->mu);
    if (r->list) {
        /* keys were list positions: nothing carries over */
        for (uint32_t k = 0; k < r->nslots; k++)
            drop(r, &r->slot[k]);
        free(r->list);
        r->list = NULL;
    }
    r->planned = 1;
    r->end = 0;
    r->dir = dir;
    r->loop = loop;
    r->lo = lo;
    r->hi = hi;
    /* Keep the slots that hold what comes next, in order. */
    uint8_t keep[256] = {0};
    uint64_t c = first;
    int more = 1;
    for (uint32_t n = 0; more && n < r->nslots; n++) {
        struct rslot *sl = slot_of(r, c);
        if (!sl || sl->done)
            break;
        keep[sl - r->slot] = 1;
        more = plan_next(r, c, &c);
        if (more && c == first)
            more = 0; /* the whole loop is in the ring */
    }
    r->cursor = c;
    r->end = !more;
    for (uint32_t k = 0; k < r->nslots; k++)
        if (!keep[k])
            drop(r, &r->slot[k]);
    assign(r);
    pthread_mutex_unlock(&r->mu);
    return 0;
}

int trex_reader_schedule_list(struct trex_reader *r, const uint32_t *steps, size_t n)
{
    if (!n)
        return -EINVAL;
    for (size_t i = 0; i < n; i++)
        if (steps[i] >= r->steps)
            return -EINVAL;
    uint32_t *l = malloc(n * sizeof *l);
    if (!l)
        return -ENOMEM;
    memcpy(l, steps, n * sizeof *l);
    pthread_mutex_lock(&r->mu);
    for (uint32_t k = 0; k < r->nslots; k++)
        drop(r, &r->slot[k]);
    free(r->list);
    r->list = l;
    r->nlist = n;
    r->planned = 1;
    r->end = 0;
    r->cursor = 0;
    assign(r);
    pthread_mutex_unlock(&r->mu);
    return 0;
}

/* ---- consumer ---------------------------------------------------------- */

/* Will `key` be given a slot later in the schedule? (under mu) */
static int coming(const struct trex_reader *r, uint64_t key)
{
    if (!r->planned || r->end)
        return 0;
    if (r->list)
        return key >= r->cursor && key < r->nlist;
    uint64_t c = r->cursor;
    for (uint32_t n = 0; n < r->steps; n++) {
        if (c == key)
            return 1;
        if (!plan_next(r, c, &c) || c == r->cursor)
            return 0;
    }
    return 0;
}

static int acquire_key(struct trex_reader *r, uint64_t key, uint32_t brick, int flags,
                       struct trex_brick_view *v, struct trex_err *e)
{
    const struct trex_geom *g = r->g;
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
        struct rslot *sl = slot_of(r, key);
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
                v->key_ = key;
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
        } else if (!coming(r, key) || r->stop) {
            if (r->list)
                rc = trex_err_set(e, -ENOENT, "position %llu is not coming in the schedule",
                                  (unsigned long long)key);
            else
                rc = trex_err_set(e, -ENOENT, "step %u is not coming in the schedule",
                                  (uint32_t)key);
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

int trex_reader_acquire(struct trex_reader *r, uint32_t step, uint32_t brick, int flags,
                        struct trex_brick_view *v, struct trex_err *e)
{
    if (step >= r->steps || brick >= r->g->nbricks)
        return trex_err_set(e, -ERANGE, "step %u brick %u out of range", step, brick);
    if (r->list)
        return trex_err_set(e, -EINVAL, "a list schedule: acquire by position");
    return acquire_key(r, step, brick, flags, v, e);
}

int trex_reader_acquire_at(struct trex_reader *r, uint64_t pos, uint32_t brick, int flags,
                           struct trex_brick_view *v, struct trex_err *e)
{
    if (!r->list || pos >= r->nlist || brick >= r->g->nbricks)
        return trex_err_set(e, -ERANGE, "position %llu brick %u out of range",
                            (unsigned long long)pos, brick);
    return acquire_key(r, pos, brick, flags, v, e);
}

void trex_reader_release(struct trex_reader *r, const struct trex_brick_view *v)
{
    pthread_mutex_lock(&r->mu);
    struct rslot *sl = &r->slot[v->slot_];
    if (sl->refs && sl->step == (int64_t)v->step && sl->key == v->key_ &&
        v->brick < r->g->nbricks && sl->brefs[v->brick]) {
        sl->refs--;
        sl->brefs[v->brick]--;
        brick_try_free(r, sl, v->brick);
        try_free(r, sl);
        assign(r);
    }
    pthread_mutex_unlock(&r->mu);
}

static void brick_done_key(struct trex_reader *r, uint64_t key, uint32_t brick)
{
    if (brick >= r->g->nbricks)
        return;
    pthread_mutex_lock(&r->mu);
    struct rslot *sl = slot_of(r, key);
    if (sl && !sl->done) {
        uint8_t was = sl->state[brick];
        sl->bdone[brick] = 1;
        brick_try_free(r, sl, brick);
        if (sl->state[brick] != was)
            pthread_cond_broadcast(&r->cv); /* a waiter for it gets -ENODATA now */
    }
    pthread_mutex_unlock(&r->mu);
}

void trex_reader_brick_done(struct trex_reader *r, uint32_t step, uint32_t brick)
{
    if (!r->list)
        brick_done_key(r, step, brick);
}

void trex_reader_brick_done_at(struct trex_reader *r, uint64_t pos, uint32_t brick)
{
    if (r->list)
        brick_done_key(r, pos, brick);
}

static void done_key(struct trex_reader *r, uint64_t key)
{
    pthread_mutex_lock(&r->mu);
    struct rslot *sl = slot_of(r, key);
    if (sl && !sl->done) {
        sl->done = 1;
        for (uint32_t b = 0; b < r->g->nbricks; b++)
            if (sl->state[b] == B_PENDING)
                sl->state[b] = B_IDLE;
        try_free(r, sl);
        assign(r);
    }
    pthread_mutex_unlock(&r->mu);
}

void trex_reader_step_done(struct trex_reader *r, uint32_t step)
{
    if (!r->list)
        done_key(r, step);
}

void trex_reader_pos_done(struct trex_reader *r, uint64_t pos)
{
    if (r->list)
        done_key(r, pos);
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

const char *trex_reader_notes(const struct trex_reader *r) { return r->notes; }
enum trex_engine trex_reader_engine(const struct trex_reader *r) { return r->engine; }
int trex_reader_direct(const struct trex_reader *r) { return r->direct; }
int trex_reader_fixed(const struct trex_reader *r) { return r->fixed; }

/* ---- stripe threads ------------------------------------------------------ */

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
            uint32_t b = *c * r->nstripes + sp->idx;
            (*c)++;
            if (best->state[b] == B_PENDING) {
                best->state[b] = B_INFLIGHT;
                best->buf[b] = buf_take(r, b);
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
        brick_try_free(r, sl, p->brick); /* given back while it was read */
        if (err)
            r->stats.errors++;
        else
            r->stats.bytes += g->payload_bytes;
    } else {
        r->stats.cancelled++;
    }
    sl->outstanding--;
    try_free(r, sl);
    assign(r);
    pthread_mutex_unlock(&r->mu);
    p->used = 0;
    (void)sp;
}

/* The stripe thread's loop: (1) take PENDING bricks as payloads, (2) stop
 * and cancel payloads of dropped slots, (3) fill the device queue, (4)
 * verify and publish the payloads the last reap completed -- after the
 * queue is full again, so hashing never leaves the device idle -- and
 * (5) reap completions, resubmitting short reads, -EAGAIN and -EINTR. */
static void *stripe_thread(void *arg)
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
    set_state(sp, TREX_BUSY); /* from its creation until now it waited to run */
    for (;;) {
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
            set_state(sp, r->planned && !r->end ? TREX_BLOCKED : TREX_STARVED);
            pthread_cond_wait(&r->cv, &r->mu);
            set_state(sp, TREX_BUSY);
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

/* ---- setup ----------------------------------------------------------------- */

/* The errors with which an engine's init says "not here" (the next one is
 * tried); reader_priv.h lists them for the engines. */
static int unavailable(int err)
{
    return err == -ENOSYS || err == -EPERM || err == -EOPNOTSUPP || err == -EACCES ||
           err == -EINVAL;
}

static int open_stripe_files(struct trex_reader *r, struct stripe *sp, int direct,
                             struct trex_err *e)
{
    for (uint32_t i = 0; i < sp->nb; i++) {
        uint32_t b = i * r->nstripes + sp->idx;
        const char *p = trex_store_brick_path(r->s, b);
        int fd = trex_open_input(p, direct ? O_DIRECT : 0, NULL, e);
        if (fd < 0) {
            if (direct && fd == -EINVAL)
                return 1; /* no O_DIRECT here */
            return fd;
        }
        sp->fds[i] = fd;
    }
    if (direct && sp->nb) {
        /* Some file systems accept O_DIRECT at open and refuse the read. */
        void *probe;
        if (posix_memalign(&probe, TREX_ALIGN, TREX_ALIGN) != 0)
            return trex_err_set(e, -ENOMEM, "out of memory");
        ssize_t got = pread(sp->fds[0], probe, TREX_ALIGN, 0);
        int err = got < 0 ? errno : 0;
        free(probe);
        if (got < 0 && err == EINVAL)
            return 1;
    }
    return 0;
}

static void close_stripe_files(struct stripe *sp)
{
    for (uint32_t i = 0; i < sp->nb; i++)
        if (sp->fds[i] >= 0) {
            close(sp->fds[i]);
            sp->fds[i] = -1;
        }
}

void trex_reader_destroy(struct trex_reader *r)
{
    if (!r)
        return;
    if (r->st) {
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
                close_stripe_files(sp);
            free(sp->fds);
            free(sp->iov);
            free(sp->grp_of);
            free(sp->gbase);
            free(sp->gsize);
            free(sp->fstack);
            free(sp->nfree);
            free(sp->pl);
            free(sp->rq);
            free(sp->cq);
            trex_free_huge(sp->mem, sp->mem_bytes);
        }
        free(r->st);
        pthread_mutex_destroy(&r->mu);
        pthread_cond_destroy(&r->cv);
    }
    for (uint32_t k = 0; r->slot && k < r->nslots; k++) {
        free(r->slot[k].state);
        free(r->slot[k].err);
        free(r->slot[k].cursor);
        free(r->slot[k].buf);
        free(r->slot[k].brefs);
        free(r->slot[k].bdone);
    }
    free(r->slot);
    free(r->mask);
    free(r->list);
    free(r);
}

static int setup_stripe(struct trex_reader *r, struct stripe *sp, struct trex_err *e)
{
    const struct trex_geom *g = r->g;
    sp->r = r;
    sp->nb = g->nbricks / r->nstripes + (sp->idx < g->nbricks % r->nstripes);
    sp->fds = malloc((sp->nb ? sp->nb : 1) * sizeof *sp->fds);
    if (!sp->fds)
        return trex_err_set(e, -ENOMEM, "out of memory");
    for (uint32_t i = 0; i < sp->nb; i++)
        sp->fds[i] = -1;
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
    /* fault the memory in now (huge pages where the kernel gives them),
     * not during the first reads; the kernel zeroes it, so no second
     * pass over it is needed where MADV_POPULATE_WRITE exists (5.14) */
#ifndef MADV_POPULATE_WRITE
#define MADV_POPULATE_WRITE 23
#endif
    if (madvise(sp->mem, sp->mem_bytes, MADV_POPULATE_WRITE) != 0)
        memset(sp->mem, 0, sp->mem_bytes);
    /* files, with O_DIRECT unless refused */
    sp->direct = !r->o.buffered;
    int o = open_stripe_files(r, sp, sp->direct, e);
    if (o < 0)
        return o;
    if (o == 1) {
        close_stripe_files(sp);
        sp->direct = 0;
        add_note(r, "%s: the file system refuses O_DIRECT; reading through the page cache",
                 trex_store_brick_path(r->s, sp->idx));
        if ((o = open_stripe_files(r, sp, 0, e)) < 0)
            return o;
    }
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
    sp->depth = r->o.queue_depth;
    /* payloads in flight, plus as many again completed and waiting to be
     * verified while the queue is refilled */
    sp->npl = 2 * sp->depth;
    sp->pl = calloc(sp->npl, sizeof *sp->pl);
    sp->rq = calloc(sp->depth, sizeof *sp->rq);
    sp->cq = calloc(sp->depth, sizeof *sp->cq);
    if (!sp->pl || !sp->rq || !sp->cq)
        return trex_err_set(e, -ENOMEM, "out of memory");
    /* the engine, falling back down the chain */
    struct trex_io_params prm = {.fds = sp->fds, .nfds = sp->nb, .depth = sp->depth,
                                 .bufs = sp->iov, .nbufs = sp->niov};
    if (r->o.engine_ops) {
        const char *why = NULL;
        sp->ops = r->o.engine_ops;
        int rc = sp->ops->init(&sp->eng, &prm, &sp->fixed, &why);
        if (rc < 0)
            return trex_err_set(e, rc, "%s engine: %s", sp->ops->name, strerror(-rc));
        return 0;
    }
    for (int k = r->o.engine; k < TREX_ENGINE_COUNT; k++) {
        const char *why = NULL;
        int rc = engine_ops[k]->init(&sp->eng, &prm, &sp->fixed, &why);
        if (rc == 0) {
            sp->ops = engine_ops[k];
            if (k != (int)r->o.engine)
                r->engine = (enum trex_engine)k;
            if (prm.nbufs && !sp->fixed && k == TREX_ENGINE_URING)
                add_note(r, "io_uring: %s; using plain reads",
                         why ? why : "cannot register buffers");
            return 0;
        }
        sp->eng = NULL;
        if (!unavailable(rc) || k == TREX_ENGINE_PREAD)
            return trex_err_set(e, rc, "%s: %s%s%s", engine_names[k], why ? why : "",
                                why ? ": " : "", strerror(-rc));
        add_note(r, "%s is unavailable (%s%s%s); using %s", engine_names[k], why ? why : "",
                 why ? ": " : "", strerror(-rc), engine_names[k + 1]);
    }
    return trex_err_set(e, -ENOSYS, "no I/O engine");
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
    if (!r->slot || !r->mask) {
        rc = trex_err_set(e, -ENOMEM, "out of memory");
        goto fail;
    }
    for (uint32_t k = 0; k < r->nslots; k++) {
        struct rslot *sl = &r->slot[k];
        sl->step = -1;
        sl->state = calloc(g->nbricks, 1);
        sl->err = calloc(g->nbricks, sizeof *sl->err);
        sl->cursor = calloc(r->nstripes, sizeof *sl->cursor);
        sl->buf = malloc(g->nbricks * sizeof *sl->buf);
        sl->brefs = calloc(g->nbricks, sizeof *sl->brefs);
        sl->bdone = calloc(g->nbricks, 1);
        if (!sl->state || !sl->err || !sl->cursor || !sl->buf || !sl->brefs || !sl->bdone) {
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
    r->fixed = 1;
    for (uint32_t i = 0; i < r->nstripes; i++) {
        r->st[i].idx = i;
        if ((rc = setup_stripe(r, &r->st[i], e)) < 0)
            goto fail;
        r->direct &= r->st[i].direct;
        r->fixed &= r->st[i].fixed;
    }
    for (uint32_t i = 0; i < r->nstripes; i++) {
        /* the thread's account starts now, waiting, as the pipeline's
         * threads' do: a thread the scheduler starts late has not lost
         * that time from its busy + starved + blocked */
        trex_acct_start(&r->st[i].acct, trex_now(), TREX_STARVED);
        int t = pthread_create(&r->st[i].tid, NULL, stripe_thread, &r->st[i]);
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
