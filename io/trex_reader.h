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
 * consumer says in which order it will want steps (schedule) and which
 * bricks of each step (needed); it acquires read-only views of bricks,
 * releases them, and says when it is done with a step, which frees its
 * slot for the next step of the schedule. */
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
    /* Which bricks of `step` to read: set mask[b] = 1 for each.  NULL:
     * all.  Called when a step is given a slot. */
    void (*needed)(void *ctx, uint32_t step, uint8_t *mask);
    void *needed_ctx;
    const struct trex_io_ops *engine_ops; /* tests: use this engine only */
    /* Called by stripe thread `stripe` when a brick has arrived (err 0) or
     * failed, with the CLOCK_MONOTONIC seconds it was taken and finished:
     * for traces.  pos: the position in a list schedule (else the step).
     * NULL: none. */
    void (*on_read)(void *ctx, unsigned stripe, uint64_t pos, uint32_t step, uint32_t brick,
                    double t0, double t1, int err);
    /* In a list schedule, instead of `needed`: which bricks the
     * occurrence at list position pos needs (mask as for `needed`). */
    void (*needed_pos)(void *ctx, uint64_t pos, uint32_t step, uint8_t *mask);
    void *on_read_ctx;
};

/* A read-only view of one stored brick at one step. */
struct trex_brick_view {
    const void *data;          /* stored voxel (0, 0, 0) */
    uint32_t dims[3];          /* stored dims (brick + 2 ghost) */
    size_t stride[3];          /* bytes from one voxel to the next in x, y, z */
    uint32_t ghost, vbytes;
    uint32_t step, brick;
    uint32_t lo[3], hi[3];     /* interior voxel box in the volume */
    uint32_t slot_;            /* private */
    uint64_t key_;             /* private */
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

/* Two schedules, two keys.  A range schedule (scrubbing: seek to any
 * step, forward or back, looping) is keyed by step: acquire, brick_done,
 * step_done.  A list schedule (a frame list, where a step may come more
 * than once) is keyed by position in the list: acquire_at, brick_done_at,
 * pos_done.  A call with the other schedule's key is refused with
 * -EINVAL and changes nothing (docs/DECISIONS.md).
 *
 * Playback order: from `first`, stepping by `dir` (+1 or -1) through
 * [lo, hi], wrapping around if `loop`, else ending at the bound.  Steps
 * already in the ring that come next in the new order are kept; the
 * others are dropped and their in-flight reads cancelled (a seek). */
int trex_reader_schedule(struct trex_reader *r, uint32_t first, int dir, int loop,
                         uint32_t lo, uint32_t hi);
/* Playback order as an explicit list of steps (a step may come more than
 * once; each occurrence is read into its own slot, in order).  Replaces
 * any earlier schedule and drops what the ring holds.  Consumers then use
 * the positions in the list: trex_reader_acquire_at / trex_reader_pos_done. */
int trex_reader_schedule_list(struct trex_reader *r, const uint32_t *steps, size_t n);
#define TREX_NONBLOCK 1
/* A view of (step, brick).  Blocks until it is read unless TREX_NONBLOCK
 * (then -EAGAIN).  -ENOENT: the step is not coming in the schedule;
 * -ENODATA: the brick was not needed; other: the read failed, e.msg names
 * file, step, brick and the error. */
int trex_reader_acquire(struct trex_reader *r, uint32_t step, uint32_t brick, int flags,
                        struct trex_brick_view *v, struct trex_err *e);
void trex_reader_release(struct trex_reader *r, const struct trex_brick_view *v);
/* The consumer will not acquire this brick of this step (position) again:
 * once its views are released, its memory is given back at once instead
 * of with the step, and a brick not read yet is not read.  The memory
 * given back last is read into next, so a consumer that keeps up with the
 * disk keeps the reads in memory still in the caches (docs/READER.md).
 * Once its memory is given back, acquiring it returns -ENODATA.  A step
 * (position) that has no slot yet is not affected. */
int trex_reader_brick_done(struct trex_reader *r, uint32_t step, uint32_t brick);
int trex_reader_brick_done_at(struct trex_reader *r, uint64_t pos, uint32_t brick);
/* The consumer is finished with `step`: its slot is reused once every
 * view of it is released. */
int trex_reader_step_done(struct trex_reader *r, uint32_t step);
/* The same for a list schedule, by position in the list. */
int trex_reader_acquire_at(struct trex_reader *r, uint64_t pos, uint32_t brick, int flags,
                           struct trex_brick_view *v, struct trex_err *e);
int trex_reader_pos_done(struct trex_reader *r, uint64_t pos);

struct trex_reader_stats {
    uint64_t bytes;            /* payload bytes read */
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
