/* trex under mpirun: every rank runs the same command on its own region
 * of the bricks (pipeline/decomp.c), its frames are composited across the
 * ranks (composite/mpi.c), and rank 0 writes.  A build without MPI, or a
 * run not started by a launcher, is one rank and pays nothing.  This file
 * and ranks.c are the only ones in tools/ that know MPI. */
#ifndef TREX_RANKS_H
#define TREX_RANKS_H

#include "scene.h"

#include <stdio.h>

/* In main, first: MPI_Init when launched by mpirun (Open MPI's or a PMI
 * launcher's environment), else nothing.  ranks_finalize at the end. */
void ranks_init(int *argc, char ***argv);
void ranks_finalize(void);
int ranks_size(void);
int ranks_rank(void);

/* Do all ranks agree that they succeeded?  Collective: every rank calls
 * it at the same points.  0 when all did; else the lowest failing rank's
 * number, its message (msg, cap bytes: in and out) on every rank. */
int ranks_agree(int ok, char *msg, size_t cap);

/* Did every rank succeed (r >= 0)?  Else 1, after rank 0 printed the
 * failing rank's line (one rank: e's line when r < 0).  Collective. */
int ranks_failed(int r, struct trex_err *e);

/* This rank's part of a scene across the ranks: the decomposition of the
 * store's bricks (balanced by what drawing each costs over the frames,
 * trex_pipe_brick_work), the mask of this rank's, and the compositor. */
struct ranks_part {
    struct trex_decomp d;
    uint8_t *mine;              /* per brick */
    uint64_t *work;             /* per brick: what drawing it costs (+ 1), the weights */
    void *comp;                 /* the MPI compositor */
    uint64_t bytes_sent, bytes_received; /* by this rank's compositing, over the frames */
    double t_sync;              /* trex_now() as every rank left one barrier */
    struct trex_store *store;   /* the scene's */
    int agreed_stop;            /* an exchange's agreement stopped this rank's run */
};
int ranks_part_init(struct ranks_part *rp, const struct scene *sc,
                    const struct trex_pipe_frame *frames, size_t nframes, struct trex_err *e);
void ranks_part_free(struct ranks_part *rp);
/* The pipeline's exchange across the ranks (trex_pipe_opts.exchange, its
 * ctx a ranks_part): first an agreement -- did every rank get to this
 * frame?  else stop, with the failing rank's line -- then the frame
 * composited with the others'.  1 on rank 0 (the whole frame), 0 on the
 * others.  Collective, frame by frame. */
int ranks_exchange(void *ctx, struct trex_pipe_exchange *x, struct trex_err *e);
/* After a run with ranks_exchange that returned r: a rank that failed or
 * was interrupted on its own says so to the others here (who meet it at
 * their next frame's agreement, or here); one stopped by an agreement has
 * heard it already.  r, or -ECANCELED with the failing rank's line in e.
 * Collective. */
int ranks_run_end(struct ranks_part *rp, int r, struct trex_err *e);

/* Sums over the ranks, on rank 0 (in place; collective). */
void ranks_sum_u64(uint64_t *v, int n);

/* Every rank's report on rank 0: P of them, rank 0's whole, the others'
 * the numbers trex_pipe_report_ranks uses (free it); NULL on the other
 * ranks.  Collective. */
struct trex_pipe_report *ranks_gather_reports(const struct trex_pipe_report *mine);
/* The trace of every rank, a process each ("rank N"), their clocks
 * aligned at rp's barrier, written to f on rank 0 (the others, or a
 * rank 0 that could not open its file: NULL).
 * Collective.  0, or -errno (rank 0: f's error). */
int ranks_write_trace(const struct ranks_part *rp, const struct trex_pipe_report *mine, FILE *f);

#endif
