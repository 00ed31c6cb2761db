/* trex under mpirun: every rank runs the same command on its own region
 * of the bricks (pipeline/decomp.c), its frames are composited across the
 * ranks (composite/mpi.c), and rank 0 writes.  A build without MPI, or a
 * run not started by a launcher, is one rank and pays nothing.  This file
 * and ranks.c are the only ones in tools/ that know MPI. */
#ifndef TREX_RANKS_H
#define TREX_RANKS_H

#include "scene.h"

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
 * store's bricks (balanced by the bricks the transfer function shows in
 * the steps), the mask of this rank's, and the compositor. */
struct ranks_part {
    struct trex_decomp d;
    uint8_t *mine;              /* per brick */
    void *comp;                 /* the MPI compositor */
    uint64_t bytes_sent;        /* by this rank's compositing, over the frames */
};
int ranks_part_init(struct ranks_part *rp, const struct scene *sc, const uint32_t *steps,
                    size_t nsteps, struct trex_err *e);
void ranks_part_free(struct ranks_part *rp);
/* Composites this rank's frame img (drawn through cam) with the others'
 * (collective); on rank 0 img becomes the whole frame. */
int ranks_composite(struct ranks_part *rp, struct trex_store *s, const struct trex_camera *cam,
                    struct trex_frame *img, struct trex_err *e);
/* Sums over the ranks, on rank 0 (in place; collective). */
void ranks_sum_u64(uint64_t *v, int n);

#endif
