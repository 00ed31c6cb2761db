/* trex io: the streaming reader -- striped reader threads, each with its
 * own I/O engine (io_uring, libaio, pread), into a ring of time steps. */
#ifndef TREX_READER_H
#define TREX_READER_H

#include "trex_store.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- streaming reader --------------------------------------------- */
/* One reader thread per stripe, each with its own I/O engine, reads the
 * payloads a playback needs into a ring of K+1 time steps of slot memory
 * (K ready, one being read), verifying checksums as they arrive.  The
 * consumer says in which order it will want steps (a schedule: a range or
 * a list, whose entries are positions) and which bricks of each (needed);
 * it acquires read-only views of bricks by position, releases them, and
 * says when it is done with a position, which frees its slot for the next
 * position of the schedule. */
enum trex_engine { TREX_ENGINE_URING, TREX_ENGINE_AIO, TREX_ENGINE_PREAD, TREX_ENGINE_COUNT };
const char *trex_engine_name(enum trex_engine e);
int trex_engine_parse(const char *s, enum trex_engine *out);

struct trex_io_ops; /* reader_priv.h: an engine's table */

struct trex_reader_opts {
    enum trex_engine engine;   /* the first to try; falls back uring -> aio -> pread */
    int buffered;              /* no O_DIRECT */
    unsigned ring_steps;       /* K (0: 2); the ring holds K + 1 steps */
    unsigned queue_depth;      /* requests in flight per stripe (0: 16) */
    uint32_t request_bytes;    /* largest request (0: 1 MiB; multiple of 4096) */
    int no_verify;             /* skip checksums */
    int no_fixed;              /* do not register slot memory with io_uring */
    /* NUMA node of the cores that will use brick b, or -1 (0: all -1). */
    int (*brick_node)(void *ctx, uint32_t brick);
    void *node_ctx;
    /* Which bricks the schedule's position `pos` (of step `step`) needs:
     * set mask[b] = 1 for each, and, where the order matters, rank[b]:
     * each stripe reads its bricks by rank, lowest first, ties by brick
     * number (rank comes all 0: brick order).  A consumer that uses the
     * bricks in a known order (front to back) gets its first ones first.
     * NULL: all, in brick order.  Called, under the reader's lock, when
     * the position is given a slot. */
    void (*needed)(void *ctx, uint64_t pos, uint32_t step, uint8_t *mask, uint32_t *rank);
    void *needed_ctx;
    /* Each schedule's first position is read alone: the next ones are
     * given slots once the consumer calls trex_reader_ahead or is done
     * with it.  For a consumer whose first result is what its user waits
     * for (time to first frame): nothing else competes for the CPUs. */
    int first_alone;
    const struct trex_io_ops *engine_ops; /* tests: use this engine only */
    /* Called by stripe thread `stripe` when a brick has arrived (err 0) or
     * failed, with the CLOCK_MONOTONIC seconds it was taken and finished:
     * for traces.  NULL: none. */
    void (*on_read)(void *ctx, unsigned stripe, uint64_t pos, uint32_t step, uint32_t brick,
                    double t0, double t1, int err);
    void *on_read_ctx;
};

/* ---- NUMA ---------------------------------------------------------------- */
/* The memory nodes with CPUs, their numbers in nodes[0..cap); their count.
 * Without NUMA (no libnuma support, one node): 1, nodes[0] = -1. */
int trex_numa_nodes(int *nodes, int cap);
/* Pins the calling thread to node's CPUs (node < 0: nothing).  0 or -errno. */
int trex_numa_pin(int node);
/* How many of the pages of [addr, addr + len) are not on node (pages not
 * faulted in count), as move_pages(2) reports them; *checked: the pages
 * asked about.  0 with node < 0 or without NUMA; -errno if the call
 * failed. */
int trex_numa_misplaced(const void *addr, size_t len, int node, uint64_t *checked);

/* A read-only view of one stored brick at one step. */
struct trex_brick_view {
    const void *data;          /* stored voxel (0, 0, 0) */
    uint32_t dims[3];          /* stored dims (brick + 2 ghost) */
    size_t stride[3];          /* bytes from one voxel to the next in x, y, z */
    uint32_t ghost, vbytes;
    uint32_t step, brick;
    uint32_t lo[3], hi[3];     /* interior voxel box in the volume */
    uint32_t slot_;            /* private */
    uint64_t id_;              /* private */
};

struct trex_reader;
int trex_reader_create(struct trex_store *s, const struct trex_reader_opts *o,
                       struct trex_reader **out, struct trex_err *e);
/* Stops the reader threads (in-flight reads are waited for).  NULL ok. */
void trex_reader_destroy(struct trex_reader *r);
/* Stops reading and makes every acquire, waiting or to come, return
 * -ECANCELED (from any thread); then destroy. */
void trex_reader_interrupt(struct trex_reader *r);
/* What the reader fell back to, one line each ("io_uring: ...; using
 * libaio"), "" if nothing.  For the CLI to print once. */
const char *trex_reader_notes(const struct trex_reader *r);
enum trex_engine trex_reader_engine(const struct trex_reader *r);
int trex_reader_direct(const struct trex_reader *r);
int trex_reader_fixed(const struct trex_reader *r);
/* The ring's memory is faulted in by the reads, as they need it, and
 * they read into plain buffers.  This faults it all in (a thread of the
 * reader's, while reads go on) and registers it with io_uring, and waits
 * until that is settled (registered, or refused and said in the notes;
 * at once with an engine that registers nothing or opts.no_fixed):
 * trex_reader_fixed says which.  For benchmarks that want registered
 * buffers; playback does not call it (docs/READER.md). */
void trex_reader_settle(struct trex_reader *r);

/* The schedule is a sequence of positions, each naming a step; every
 * keyed call takes a position.  Positions are never reused: each schedule
 * has a range of 2^40 of its own (the first starts at 0; a loop ends
 * after 2^40 positions, a list may not be longer) and *pos (NULL: not
 * wanted) says where it starts, set before any `needed` of it runs.  A
 * position of an earlier schedule, given a slot yet or not, is not coming
 * (-ENOENT), so a late call can never touch the new schedule's slots.
 *
 * A range (scrubbing): from `first`, stepping by `dir` (+1 or -1) through
 * [lo, hi], wrapping around if `loop` (endless), else ending at the
 * bound; the k-th step of that order is at position *pos + k. */
int trex_reader_schedule(struct trex_reader *r, uint32_t first, int dir, int loop,
                         uint32_t lo, uint32_t hi, uint64_t *pos);
/* A list: steps[i] at position *pos + i (a step may come more than once;
 * each occurrence is read into its own slot, in order). */
int trex_reader_schedule_list(struct trex_reader *r, const uint32_t *steps, size_t n,
                              uint64_t *pos);
/* Either call again is a seek: the ring's slots that hold the steps of
 * the new schedule's first positions, in order, are kept (with the bricks
 * `needed` chose for them) and read first; the others are dropped and
 * their in-flight reads cancelled. */
#define TREX_NONBLOCK 1
/* A view of brick `brick` at position `pos`.  Blocks until it is read
 * unless TREX_NONBLOCK (then -EAGAIN).  -ENOENT: the position is not
 * coming in the schedule (or its slot is done); -ENODATA: the brick was
 * not needed or was given back; other: the read failed, e.msg names file,
 * step, brick and the error. */
int trex_reader_acquire(struct trex_reader *r, uint64_t pos, uint32_t brick, int flags,
                        struct trex_brick_view *v, struct trex_err *e);
void trex_reader_release(struct trex_reader *r, const struct trex_brick_view *v);
/* The consumer will not acquire this brick of this position again: once
 * its views are released, its memory is given back at once instead of
 * with the position, and a brick not read yet is not read.  The memory
 * given back last is read into next, so a consumer that keeps up with the
 * disk keeps the reads in memory still in the caches (docs/READER.md).
 * Once its memory is given back, acquiring it returns -ENODATA.
 * -ENOENT: the position holds no slot (not yet, or no longer): nothing
 * changes. */
int trex_reader_brick_done(struct trex_reader *r, uint64_t pos, uint32_t brick);
/* With opts.first_alone: read ahead of the schedule's first position
 * now (from any thread). */
void trex_reader_ahead(struct trex_reader *r);
/* The consumer is finished with position `pos`: its slot is reused once
 * every view of it is released.  -ENOENT as for brick_done. */
int trex_reader_done(struct trex_reader *r, uint64_t pos);

struct trex_reader_stats {
    uint64_t bytes;            /* payload bytes read */
    uint64_t bricks;           /* bricks read */
    uint64_t skipped;          /* bricks of the positions scheduled that needed() left
                                  out: never read */
    uint64_t requests, resubmits, cancelled, errors;
    uint64_t inflight_sum, inflight_samples; /* mean requests in flight */
    unsigned max_steps_held;   /* most ring slots ever holding a step */
    unsigned max_bufs_held;    /* most slot buffers (one payload each) ever in use */
    unsigned bufs_held;        /* slot buffers in use now */
};
void trex_reader_stats(struct trex_reader *r, struct trex_reader_stats *st);
/* Per reader thread (one per stripe), seconds from its start until
 * `until` (CLOCK_MONOTONIC seconds; 0: now): busy (reading or verifying),
 * starved (the schedule has nothing more for it) and blocked (every ring
 * slot is held by the consumer). */
struct trex_reader_times {
    double busy, starved, blocked;
};
unsigned trex_reader_threads(const struct trex_reader *r);
void trex_reader_thread_times(struct trex_reader *r, unsigned i, double until,
                              struct trex_reader_times *t);

#ifdef __cplusplus
}
#endif
#endif
