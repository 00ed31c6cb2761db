/* trex io: writing a store -- its parameters, the write-behind pool of
 * aligned slot buffers, and the commit that makes it appear whole. */
#ifndef TREX_WRITER_H
#define TREX_WRITER_H

#include "trex_store.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- store (write side) ------------------------------------------- */
struct trex_store_params {
    uint32_t dims[3];
    uint32_t brick;        /* interior edge; 0: trex_default_brick(bits);
                              clipped to dims per axis */
    uint32_t ghost;
    unsigned bits;
    uint32_t steps;
    double spacing[3], origin[3];
    double direction[9];   /* as trex_manifest's; all zero: the identity */
    struct trex_qmap map;
    uint32_t nstripes;     /* 0: one stripe inside the store */
    const char *stripe[TREX_MAX_STRIPES];
    const char *source;
    const double *levels;  /* optional: trex_manifest.levels */
    uint32_t nlevels;
    const double *times;   /* optional: steps of them (trex_manifest.times) */
    const char *time_units;
    const char *variable, *units; /* optional: trex_manifest's */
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
 * first pass over the data), and with it the store's bits where the
 * layout allows (12 and 16 bits: both 2 bytes per voxel).  Call before
 * commit. */
void trex_writer_set_map(struct trex_writer *w, const struct trex_qmap *map);
/* Records the codes' histogram for the manifest (TREX_HIST_BINS bins). */
void trex_writer_set_histogram(struct trex_writer *w, const uint64_t *hist);
/* Records conversion counts for the manifest. */
void trex_writer_set_stats(struct trex_writer *w, const struct trex_qstats *st);
/* Flushes, writes index and manifest, and renames into place. */
int trex_writer_commit(struct trex_writer *w, struct trex_err *e);
/* Bytes written so far (payload slots). */
uint64_t trex_writer_bytes(const struct trex_writer *w);
/* Removes everything not committed.  Accepts NULL. */
void trex_writer_destroy(struct trex_writer *w);

/* Removes stale temporary directories left next to `dir` by a writer that
 * was killed (their pid no longer runs). */
void trex_writer_clean_stale(const char *dir);

#ifdef __cplusplus
}
#endif
#endif
