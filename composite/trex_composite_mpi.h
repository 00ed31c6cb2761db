/* trex composite across MPI ranks: sort-last compositing of the ranks'
 * partial images by radix-k (Peterka et al., SC 2009) -- binary swap when
 * the number of ranks is a power of two -- sending only the active pixels
 * of each piece (its bounding box), premultiplied float OVER exactly as on
 * one machine, the result gathered on rank 0.  MPI is the transport; this
 * file and composite/mpi.c are the only ones that include mpi.h.
 *
 * The ranks are the leaves of a tree whose level r (counted from the
 * leaves) groups k_r consecutive subtrees: rank = d_0 + k_0 (d_1 + k_1
 * (d_2 + ...)), digit d_r its place among its siblings at level r
 * (trex_mpi_radix gives the k_r).  A decomposition of the volume that
 * follows the same tree -- each node's region split into k_r convex parts
 * -- composites correctly in any visibility order that the tree's
 * recursion gives (far children first at every node): the members of a
 * round's group then hold contiguous runs of that order. */
#ifndef TREX_COMPOSITE_MPI_H
#define TREX_COMPOSITE_MPI_H

#include "trex_common.h"
#include "trex_composite.h"

#include <mpi.h>

#ifdef __cplusplus
extern "C" {
#endif

#define TREX_MPI_MAX_ROUNDS 32
/* The radix-k factors of p, leaves first: 2s first (binary swap), then 3s,
 * then the remaining prime factors (a prime p is one round of direct
 * send among p).  The number of rounds (0 for p = 1). */
int trex_mpi_radix(int p, int k[TREX_MPI_MAX_ROUNDS]);

/* What a composite did on this rank. */
struct trex_mpi_comp_stats {
    uint64_t bytes_sent, bytes_received; /* pixel and header bytes, gather included */
    int rounds;
    double seconds;                      /* the call, waits included */
};

struct trex_mpi_comp;
/* A compositor for frames of width x height on comm (duplicated: its
 * messages never meet the caller's).  Collective.  0, or -errno with e. */
int trex_mpi_comp_create(MPI_Comm comm, uint32_t width, uint32_t height,
                         struct trex_mpi_comp **c, struct trex_err *e);
void trex_mpi_comp_destroy(struct trex_mpi_comp *c);
/* How the ranks' frames combine: TREX_OP_OVER (the default) in the
 * visibility order, or a projection's op on its values before they are
 * classified (trex_combine; the order does not matter). */
void trex_mpi_comp_set_op(struct trex_mpi_comp *c, enum trex_op op);

/* Composites this rank's partial image img (premultiplied RGBA, the whole
 * frame, zero outside box = {x0, y0, x1, y1}, half-open; an empty box for
 * nothing) with the other ranks': order[0] is the farthest rank,
 * order[P - 1] the nearest (a visibility order of the tree's recursion,
 * the same on every rank).  On rank 0 img becomes the composite; on the
 * others it is left undefined.  Collective; 0 or -errno with e. */
int trex_mpi_comp_run(struct trex_mpi_comp *c, struct trex_frame *img, const int32_t box[4],
                      const int *order, struct trex_mpi_comp_stats *st, struct trex_err *e);

#ifdef __cplusplus
}
#endif
#endif
