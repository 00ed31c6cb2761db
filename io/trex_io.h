/* trex io: the brick store (manifest, index, brick files), value
 * quantization, source readers (raw, NRRD) and store writing.
 *
 * Conventions: functions return 0 (or a count) on success and a negative
 * errno on failure.  Functions that can fail for a reason worth naming take
 * a `struct trex_err` and fill it with a one-line message that names the
 * file and the problem; the library never prints and never exits.
 *
 * docs/FORMAT.md is the byte-by-byte description of the store. */
#ifndef TREX_IO_H
#define TREX_IO_H

#include <stddef.h>
#include <stdint.h>

#include "trex_common.h" /* the error type, the clock, input files */

#ifdef __cplusplus
extern "C" {
#endif

#define TREX_FORMAT_VERSION 1
#define TREX_ALIGN 4096u         /* brick header size and payload padding */
#define TREX_MAX_STRIPES 64
#define TREX_MAX_DIM (1u << 20)  /* per-axis limit, voxels */
#define TREX_MAX_STEPS (1u << 20)


/* ---- big buffers --------------------------------------------------- */
/* n bytes of zeroed memory, 2 MiB-aligned and marked for transparent huge
 * pages (fewer page faults and TLB misses for the hot buffers); NULL on
 * failure.  Free only with trex_free_huge(p, n). */
void *trex_alloc_huge(size_t n);
void trex_free_huge(void *p, size_t n);

/* ---- payload checksums --------------------------------------------- */
/* XXH3-64 of n bytes, the checksum a store's index keeps for each
 * payload; the same value as libxxhash's XXH3_64bits, computed by the
 * fastest implementation this CPU has (io/hash.c). */
uint64_t trex_hash(const void *p, size_t n);

/* ---- value types of source data ---------------------------------- */
enum trex_dtype {
    TREX_DT_U8,
    TREX_DT_I8,
    TREX_DT_U16,
    TREX_DT_I16,
    TREX_DT_U32,
    TREX_DT_I32,
    TREX_DT_F32,
    TREX_DT_F64,
    TREX_DT_COUNT
};
size_t trex_dtype_size(enum trex_dtype t);
const char *trex_dtype_name(enum trex_dtype t);
/* Parses "u8", "int16", "float", "double", ... ; -EINVAL if unknown. */
int trex_dtype_parse(const char *s, enum trex_dtype *out);

/* ---- quantization map --------------------------------------------- */
enum trex_map_kind { TREX_MAP_LINEAR = 0, TREX_MAP_LOG = 1 };

/* Physical value v  ->  code q in [0, qmax], qmax = 2^bits - 1.
 *   linear: q = round((v - lo) / (hi - lo) * qmax)
 *   log:    q = round((log10 v - log10 lo) / (log10 hi - log10 lo) * qmax)
 * Values outside [lo, hi] clamp; NaN maps to 0; +Inf to qmax, -Inf to 0;
 * in log mode v <= 0 maps to 0.  lo == hi maps everything finite to 0.
 * The outcome of each special value is counted in trex_qstats. */
struct trex_qmap {
    enum trex_map_kind kind;
    unsigned bits;   /* 8, 12 or 16 */
    double lo, hi;   /* physical range (log: both > 0) */
    /* derived by trex_qmap_init: */
    uint32_t qmax;
    double a, s;     /* q = (f(v) - a) * s, f = identity or log10 */
};
int trex_qmap_init(struct trex_qmap *m, enum trex_map_kind kind, unsigned bits,
                   double lo, double hi);
/* Code for one value; no counting. */
uint32_t trex_qmap_code(const struct trex_qmap *m, double v);
/* How many of the n stored words (vbytes 1 or 2) are codes above qmax: a
 * 12-bit store's payload can hold any 16-bit word, and a checksum only
 * says the bytes are the ones written.  Readers saturate such codes to
 * qmax; `trex verify` reports them. */
uint64_t trex_codes_above(const void *payload, size_t n, unsigned vbytes, uint32_t qmax);
/* Physical value of code q (the centre of its bin). */
double trex_qmap_value(const struct trex_qmap *m, uint32_t q);

struct trex_qstats {
    uint64_t voxels;
    uint64_t nan, pinf, ninf;
    uint64_t below, above;   /* finite values clamped to lo / hi */
    uint64_t nonpos;         /* log map: finite values <= 0 */
};
void trex_qstats_add(struct trex_qstats *acc, const struct trex_qstats *s);

/* Quantize n values of type t (in host byte order unless `swap`) at src
 * into codes (uint8_t if bits == 8, else uint16_t) at dst.  Adds to st. */
void trex_quantize(const struct trex_qmap *m, enum trex_dtype t, int swap,
                   const void *src, void *dst, size_t n,
                   struct trex_qstats *st);

/* Running range of finite values (and the least positive one, for log). */
struct trex_range {
    double min, max;       /* of finite values; min > max when none */
    double min_pos;        /* least finite value > 0; +Inf when none */
    uint64_t nan, pinf, ninf, voxels;
};
void trex_range_init(struct trex_range *r);
void trex_range_scan(struct trex_range *r, enum trex_dtype t, int swap,
                     const void *src, size_t n);
void trex_range_merge(struct trex_range *acc, const struct trex_range *r);

/* ---- store geometry ----------------------------------------------- */
struct trex_geom {
    uint32_t dims[3];      /* volume, voxels */
    uint32_t brick[3];     /* interior brick edge per axis (<= dims) */
    uint32_t ghost;        /* ghost width, voxels, each side */
    uint32_t nb[3];        /* bricks per axis */
    uint32_t nbricks;
    uint32_t sdims[3];     /* stored brick dims = brick + 2*ghost */
    unsigned bits;         /* 8, 12, 16 */
    uint32_t vbytes;       /* 1 or 2 */
    uint64_t payload_bytes;/* sdims product * vbytes */
    uint64_t slot_bytes;   /* payload rounded up to TREX_ALIGN */
};
/* Validates and derives everything from dims, brick edge, ghost, bits.
 * -EINVAL / -EOVERFLOW with a message on absurd input. */
int trex_geom_init(struct trex_geom *g, const uint32_t dims[3],
                   const uint32_t brick[3], uint32_t ghost, unsigned bits,
                   struct trex_err *e);
/* Brick index from brick coordinates; x fastest. */
static inline uint32_t trex_geom_brick_id(const struct trex_geom *g, uint32_t bx,
                                          uint32_t by, uint32_t bz)
{
    return bx + g->nb[0] * (by + g->nb[1] * bz);
}
void trex_geom_brick_coord(const struct trex_geom *g, uint32_t b, uint32_t c[3]);
/* Interior voxel box [lo, hi) of brick b, clipped to the volume. */
void trex_geom_brick_box(const struct trex_geom *g, uint32_t b, uint32_t lo[3],
                         uint32_t hi[3]);
/* The volume voxel that stored voxel s (0 .. sdims - 1) of a brick whose
 * interior starts at voxel lo holds, on one axis of n voxels: lo - ghost
 * + s clamped to [0, n - 1] (ghosts repeat their neighbours; edges repeat
 * the edge voxel).  docs/FORMAT.md, "Geometry". */
static inline uint32_t trex_geom_source(int64_t lo, uint32_t ghost, int64_t s, uint32_t n)
{
    int64_t v = lo - (int64_t)ghost + s;
    return v < 0 ? 0 : v >= (int64_t)n ? n - 1 : (uint32_t)v;
}

/* ---- manifest ----------------------------------------------------- */
struct trex_manifest {
    unsigned version;
    struct trex_geom geom;
    uint32_t steps;
    double spacing[3], origin[3];
    struct trex_qmap map;
    uint64_t store_id;     /* content hash; also in every brick header */
    uint32_t nstripes;
    char *stripe[TREX_MAX_STRIPES]; /* directory of each stripe (malloc'd);
                                       relative paths are relative to the
                                       store directory */
    char source[256];      /* free text: what the data came from */
    uint64_t nan, pinf, ninf, below, above, nonpos; /* conversion counts */
};

/* ---- index records (the codecs of manifest, index and brick headers are
 * internal: io/format.h) -------------------------------------------- */
struct trex_brick_rec {
    uint64_t checksum;     /* XXH3-64 of the payload (unpadded) */
    uint32_t qmin, qmax;   /* code range of the payload incl. ghosts */
    uint32_t nan;          /* special values in the interior */
    uint32_t inf;
    uint32_t flags;        /* TREX_REC_* */
    uint32_t reserved;
};

/* ---- store (read side) -------------------------------------------- */
struct trex_store;
/* Opens and validates manifest, index and every brick header (magic,
 * store id, geometry, file size).  Errors name the file. */
int trex_store_open(const char *dir, struct trex_store **out,
                    struct trex_err *e);
void trex_store_close(struct trex_store *s);
const struct trex_manifest *trex_store_manifest(const struct trex_store *s);
const struct trex_geom *trex_store_geom(const struct trex_store *s);
const struct trex_brick_rec *trex_store_rec(const struct trex_store *s,
                                            uint32_t step, uint32_t brick);
/* Path of brick b's file (valid while the store is open). */
const char *trex_store_brick_path(const struct trex_store *s, uint32_t brick);
uint32_t trex_store_brick_stripe(const struct trex_store *s, uint32_t brick);
/* Byte offset of (step, brick) inside the brick file. */
uint64_t trex_store_payload_offset(const struct trex_store *s, uint32_t step);
/* Synchronous read of one payload into buf (payload_bytes).  Verifies the
 * checksum when `verify`; -EBADMSG on mismatch. */
int trex_store_read(struct trex_store *s, uint32_t step, uint32_t brick,
                    void *buf, int verify, struct trex_err *e);
/* Total bytes of all brick files. */
uint64_t trex_store_bytes(const struct trex_store *s);

/* ---- store (write side) ------------------------------------------- */
struct trex_store_params {
    uint32_t dims[3];
    uint32_t brick;        /* interior edge; 0: trex_default_brick(bits);
                              clipped to dims per axis */
    uint32_t ghost;
    unsigned bits;
    uint32_t steps;
    double spacing[3], origin[3];
    struct trex_qmap map;
    uint32_t nstripes;     /* 0: one stripe inside the store */
    const char *stripe[TREX_MAX_STRIPES];
    const char *source;
    int force;             /* replace an existing store */
    /* I/O: payloads are written by io_threads threads (0: 4) from
     * `buffers` 4096-aligned slot buffers (0: 2 * io_threads + 8), with
     * O_DIRECT unless `buffered` or the file system refuses it. */
    unsigned io_threads, buffers;
    int buffered;
};
/* Default brick edge for the given bits: the largest power of two whose
 * stored brick is at most 8 MiB (128 for 8, 12 and 16 bits). */
uint32_t trex_default_brick(unsigned bits);

struct trex_writer;
/* Creates temporary directories next to the final ones (never touches an
 * existing store unless force, and then only at commit). */
int trex_writer_create(const char *dir, const struct trex_store_params *p,
                       struct trex_writer **out, struct trex_err *e);
const struct trex_geom *trex_writer_geom(const struct trex_writer *w);
/* The zero-copy way to write a payload: take a slot buffer (4096-aligned,
 * slot_bytes long; blocks while all are in flight), fill its first
 * payload_bytes with codes in the stored brick layout, and submit it.
 * Submit computes checksum and min/max in the calling thread and queues
 * the write; the buffer comes back to the pool once written.  Both are
 * safe from several threads for different (step, brick).  `nan`/`inf`
 * are the special values counted in the brick's interior.
 * buffer() returns NULL once a write has failed (submit and commit then
 * report that error); release() returns a buffer that is not submitted. */
void *trex_writer_buffer(struct trex_writer *w);
void trex_writer_release(struct trex_writer *w, void *buf);
int trex_writer_submit(struct trex_writer *w, uint32_t step, uint32_t brick, void *buf,
                       uint32_t nan, uint32_t inf, struct trex_err *e);
/* The first write error so far (0 if none), its message into e. */
int trex_writer_error(struct trex_writer *w, struct trex_err *e);
/* Copying convenience: buffer + memcpy + submit. */
int trex_writer_put(struct trex_writer *w, uint32_t step, uint32_t brick,
                    const void *payload, uint32_t nan, uint32_t inf,
                    struct trex_err *e);
/* 1 if payloads are written with O_DIRECT, 0 if buffered (asked for, or
 * refused by the file system: the caller may say so). */
int trex_writer_direct(const struct trex_writer *w);
/* Replaces the value map given at create (it may only be known after a
 * first pass over the data).  Call before commit. */
void trex_writer_set_map(struct trex_writer *w, const struct trex_qmap *map);
/* Records conversion counts for the manifest. */
void trex_writer_set_stats(struct trex_writer *w, const struct trex_qstats *st);
/* Flushes, writes index and manifest, and renames into place. */
int trex_writer_commit(struct trex_writer *w, struct trex_err *e);
/* Bytes written so far (payload slots). */
uint64_t trex_writer_bytes(const struct trex_writer *w);
/* Removes everything not committed.  Accepts NULL. */
void trex_writer_destroy(struct trex_writer *w);

/* Removes the store at dir: exactly the files its manifest and index list
 * (brick files in every stripe, inside or outside, index, manifest) and
 * the directories that held them.  A directory holding anything else is
 * refused, naming the first foreign file, and nothing is removed. */
int trex_store_remove(const char *dir, struct trex_err *e);

/* Removes stale temporary directories left next to `dir` by a writer that
 * was killed (their pid no longer runs). */
void trex_writer_clean_stale(const char *dir);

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

/* Playback order: from `first`, stepping by `dir` (+1 or -1) through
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
void trex_reader_brick_done(struct trex_reader *r, uint32_t step, uint32_t brick);
void trex_reader_brick_done_at(struct trex_reader *r, uint64_t pos, uint32_t brick);
/* The consumer is finished with `step`: its slot is reused once every
 * view of it is released. */
void trex_reader_step_done(struct trex_reader *r, uint32_t step);
/* The same for a list schedule, by position in the list. */
int trex_reader_acquire_at(struct trex_reader *r, uint64_t pos, uint32_t brick, int flags,
                           struct trex_brick_view *v, struct trex_err *e);
void trex_reader_pos_done(struct trex_reader *r, uint64_t pos);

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

/* ---- sources: the input of a conversion --------------------------- */
/* Describes raw input files (all alike); NULL selects NRRD. */
struct trex_raw_desc {
    uint32_t dims[3];
    enum trex_dtype type;
    int big_endian;
    uint64_t header_bytes;
};
struct trex_source;
/* Opens n input files forming a time series: one step per file, or one
 * 4-D NRRD whose last axis is time (or several, concatenated).  Checks
 * every file's size against its header or description up front. */
int trex_source_open(const char *const *paths, size_t n, const struct trex_raw_desc *raw,
                     struct trex_source **out, struct trex_err *e);
void trex_source_close(struct trex_source *s);
const uint32_t *trex_source_dims(const struct trex_source *s);
uint32_t trex_source_steps(const struct trex_source *s);
enum trex_dtype trex_source_dtype(const struct trex_source *s);
int trex_source_swap(const struct trex_source *s);  /* file order != host */
/* spacing/origin from NRRD headers (1 and 0 for raw); returns 1 if known */
int trex_source_spacing(const struct trex_source *s, double spacing[3], double origin[3]);
/* Bytes of all input data. */
uint64_t trex_source_bytes(const struct trex_source *s);
/* Reads planes [z, z + nz) of `step` (raw bytes in file order) into buf.
 * Gzip inputs are cheapest read in increasing order. */
int trex_source_read_planes(struct trex_source *s, uint32_t step, uint32_t z, uint32_t nz,
                            void *buf, struct trex_err *e);
/* 1 unless some input is gzip (which must be read in order). */
int trex_source_seekable(const struct trex_source *s);
/* Rows [y, y + ny) of plane z of `step`, for seekable sources; safe to
 * call from several threads at once. */
int trex_source_read_rows(struct trex_source *s, uint32_t step, uint32_t z, uint32_t y,
                          uint32_t ny, void *buf, struct trex_err *e);

/* A source whose values a function makes (trex gen's fields, tests). */
struct trex_source_fn {
    uint32_t dims[3], steps;
    enum trex_dtype type;      /* of the values rows() writes, host byte order */
    /* Rows [y, y + ny) of plane z of step t into buf, x fastest; called
     * from several threads at once. */
    int (*rows)(void *ctx, uint32_t t, uint32_t z, uint32_t y, uint32_t ny, void *buf,
                struct trex_err *e);
    /* Optional: called from one thread, steps in increasing order, before
     * rows() is asked for any row of step t. */
    int (*begin_step)(void *ctx, uint32_t t, struct trex_err *e);
    void *ctx;
    double spacing[3], origin[3]; /* 0 spacing: 1 */
};
int trex_source_open_fn(const struct trex_source_fn *fn, struct trex_source **out,
                        struct trex_err *e);
/* Readers of a source call this before the planes or rows of step t, in
 * increasing t: the function source's begin_step (files: nothing). */
int trex_source_begin_step(struct trex_source *s, uint32_t t, struct trex_err *e);

#ifdef __cplusplus
}
#endif
#endif
