/* Bricking: the steps of a source (raw or NRRD files, or a function of
 * the voxel coordinates) into a store being written, and the range pass
 * that an automatic value map needs first.  `trex convert` and `trex gen`
 * are both this engine with a different source. */
#ifndef TREX_CONVERT_H
#define TREX_CONVERT_H

#include "trex_writer.h"
#include "trex_source.h"

#include <stdatomic.h>

#ifdef __cplusplus
extern "C" {
#endif

struct trex_convert {
    unsigned threads;          /* workers (0: 1) */
    const atomic_int *cancel;  /* optional: non-zero stops the pass (-EINTR) */
    /* optional, from the calling thread: `done` of `total` units (planes in
     * the range pass, layers of bricks in the writing pass), bytes so far */
    void (*progress)(void *ctx, uint64_t done, uint64_t total, uint64_t bytes);
    void *progress_ctx;
    /* optional, from the calling thread after each step of the writing pass:
     * the statistics of that step's voxels (missing, clamped, non-finite) */
    void (*step_done)(void *ctx, uint32_t step, const struct trex_qstats *st);
    void *step_ctx;
};

/* The finite range (and NaN/Inf counts) over every step of src, of the
 * stored values (before trex_source_scale's scaling). */
int trex_convert_range(struct trex_source *src, const struct trex_convert *o,
                       struct trex_range *out, struct trex_err *e);
/* Every step of src, quantized with map (over physical values: the
 * source's scaling is applied), gathered into bricks of w's
 * geometry (ghosts included) and submitted to w; w is neither committed
 * nor destroyed.  *st: the statistics of every input voxel; *all_nan: the
 * steps that are NaN throughout.  0, -EINTR when cancelled, else -errno
 * with e naming the file. */
int trex_convert_steps(struct trex_source *src, struct trex_writer *w, const struct trex_qmap *map,
                       const struct trex_convert *o, struct trex_qstats *st, uint64_t *all_nan,
                       struct trex_err *e);

#ifdef __cplusplus
}
#endif
#endif
