/* The I/O engines behind the streaming reader: one ops table per backend,
 * one file each (backend_uring.c, backend_aio.c, backend_sync.c).  A
 * test may bring its own table (trex_reader_opts.engine_ops) to inject
 * faults.
 *
 * An engine serves one reader thread (one stripe): it is created for a
 * table of open files and a queue depth, optionally registers the memory
 * reads will land in, takes read requests and hands back completions.  It
 * never prints and never retries: short reads, -EAGAIN and -EINTR come
 * back as they are and the reader resubmits. */
#ifndef TREX_READER_PRIV_H
#define TREX_READER_PRIV_H

#include "io_priv.h"

#include <sys/uio.h>

struct trex_io_req {
    uint64_t tag;        /* returned with the completion */
    unsigned file;       /* index into the engine's file table */
    void *buf;
    uint64_t off;
    uint32_t len;
    int buf_index;       /* registered buffer holding buf, or -1 */
};

struct trex_io_cqe {
    uint64_t tag;
    int32_t res;         /* bytes read, or -errno */
};

struct trex_io_params {
    const int *fds;
    unsigned nfds;
    unsigned depth;              /* most requests in flight */
};

struct trex_io_ops {
    const char *name;
    /* Set up.  An engine the system cannot provide returns -ENOSYS,
     * -EPERM, -EOPNOTSUPP, -EACCES or -EINVAL (the reader then tries the
     * next one: engine.c's unavailable()); *why, if set, says what
     * failed (e.g. "registering files"). */
    int (*init)(void **ctx, const struct trex_io_params *p, const char **why);
    void (*exit)(void *ctx);
    /* Queue n requests; at most depth are ever in flight.  Returns how
     * many were queued, from the front (n, or fewer), or -errno if none. */
    int (*submit)(void *ctx, const struct trex_io_req *reqs, unsigned n);
    /* Wait for at least `min` completions (0: just look), take up to max.
     * Returns how many, or -errno. */
    int (*reap)(void *ctx, struct trex_io_cqe *out, unsigned min, unsigned max);
    /* Ask to cancel the request with this tag: it then completes early
     * with -ECANCELED (or normally, if too late).  NULL if unsupported. */
    int (*cancel)(void *ctx, uint64_t tag);
    /* Register the slot memory for reads naming a buffer (trex_io_req
     * buf_index), later than init, while requests may be in flight (the
     * memory is faulted in by then).  0, or -errno with *why.  NULL:
     * the engine has no registered buffers. */
    int (*register_bufs)(void *ctx, const struct iovec *bufs, unsigned n, const char **why);
};

extern const struct trex_io_ops trex_io_uring_ops;
extern const struct trex_io_ops trex_io_aio_ops;
extern const struct trex_io_ops trex_io_sync_ops;

/* ---- the reader's state, shared by reader.c, ring.c, stripe.c, slotmem.c
 * and engine.c (reader.c's header comment says who holds what lock) ---- */

#include <pthread.h>
#include <stdatomic.h>

/* GONE: read, then given back by the consumer (trex_reader_brick_done) */
enum { B_IDLE, B_PENDING, B_INFLIGHT, B_READY, B_ERROR, B_GONE };

#define NO_BUF UINT32_MAX

struct rslot {
    int64_t step;            /* -1: free */
    uint64_t key;            /* its position in the schedule */
    uint64_t seq;            /* order to read in: given out, or kept by a seek */
    uint64_t id;             /* this occupancy of the slot (views name it) */
    uint32_t gen;
    int done;                /* consumer finished, or dropped by a seek */
    unsigned refs, outstanding;
    uint8_t *state;          /* per brick */
    int *err;                /* per brick: -errno of a failed read */
    uint32_t *order;         /* the bricks in reading order, by stripe: stripe s's
                                at [st[s].ooff, + st[s].nb) */
    uint32_t *cursor;        /* per stripe: next entry of its part of order */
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
    int want_fixed;          /* register the memory once it is faulted in (under mu) */
    atomic_int populated;    /* the populating thread has faulted it all in */
    int *fds;                /* bricks idx, idx + S, ... */
    uint32_t nb;
    uint32_t ooff;           /* its bricks' part of each slot's order */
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
static inline void rd_set_state(struct stripe *sp, int state) { trex_acct_set(&sp->acct, state); }

struct trex_reader {
    struct trex_store *s;
    const struct trex_geom *g;
    uint32_t steps, nstripes, nslots;
    struct trex_reader_opts o;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    struct rslot *slot;
    uint8_t *mask;           /* scratch for needed() */
    uint32_t *rank;          /* scratch for needed() */
    uint64_t *keys;          /* scratch: (rank, brick), sorted */
    uint64_t seqctr;
    /* the schedule: positions base .. base + count - 1 (count RD_EPOCH:
     * a loop), cursor the next one to be given a slot; each schedule's
     * base is the next multiple of RD_EPOCH, so positions are never
     * reused.  A position's step: list[pos - base], or the range
     * (first, dir, lo, hi) stepped pos - base times. */
    int planned;
    uint64_t base, count, cursor;
    int ahead;               /* positions past the schedule's first may be given slots */
    uint32_t first, lo, hi;
    int dir;
    uint32_t *list;
    int stop;
    struct stripe *st;
    enum trex_engine engine;
    int direct;
    char notes[1024];        /* (under mu once the threads run) */
    char notes_out[1024];    /* trex_reader_notes' copy */
    pthread_t pop_tid;       /* faults the slot memory in, in the background */
    int pop_started;
    atomic_int pop_stop;
    struct trex_reader_stats stats;
    unsigned bufs_held;      /* slot buffers in use, all stripes */
    int fail;                /* -errno of a broken engine: everything stops */
    char fail_msg[512];
};

#define RD_EPOCH_BITS 40
#define RD_EPOCH (1ull << RD_EPOCH_BITS) /* the most positions of one schedule */

/* Has the schedule positions not given a slot yet? (under mu) */
static inline int rd_more(const struct trex_reader *r)
{
    return r->planned && r->cursor - r->base < r->count;
}

/* reader.c */
void rd_note(struct trex_reader *r, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* ring.c (under mu) */
uint32_t rd_pos_step(const struct trex_reader *r, uint64_t pos);
struct rslot *rd_slot_of(struct trex_reader *r, uint64_t key);
void rd_try_free(struct trex_reader *r, struct rslot *sl);
void rd_brick_try_free(struct trex_reader *r, struct rslot *sl, uint32_t b);
void rd_assign(struct trex_reader *r);
void rd_drop(struct trex_reader *r, struct rslot *sl);
/* slotmem.c */
int rd_slotmem_init(struct trex_reader *r, struct stripe *sp, struct trex_err *e);
/* The populating thread: every stripe's slot memory faulted in, lowest
 * addresses (the first buffers read into) first, at a low priority; each
 * stripe marked populated when done.  (arg: the reader) */
void *rd_populate_thread(void *arg);
/* A stripe thread registers its memory once it is populated (under mu;
 * drops it for the call). */
void rd_try_register(struct trex_reader *r, struct stripe *sp);
void rd_slotmem_free(struct stripe *sp);
uint32_t rd_buf_take(struct trex_reader *r, uint32_t b);
void rd_buf_give(struct trex_reader *r, struct rslot *sl, uint32_t b);
/* stripe.c */
void *rd_stripe_thread(void *arg);
/* engine.c */
int rd_files_open(struct trex_reader *r, struct stripe *sp, struct trex_err *e);
void rd_close_files(struct stripe *sp);
int rd_engine_init(struct trex_reader *r, struct stripe *sp, struct trex_err *e);

#endif
