/* trex under mpirun (ranks.h): MPI's start and end, agreement on errors,
 * a rank's region, its frames composited.  Without MPI in the build
 * (TREX_HAVE_MPI unset) every call is the one-rank answer. */
#include "ranks.h"

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef TREX_HAVE_MPI
#include "trex_composite_mpi.h"

static int mpi_on, my_rank, n_ranks = 1;

void ranks_init(int *argc, char ***argv)
{
    /* launched by mpirun (Open MPI), or by a PMI/PMIx launcher */
    if (!getenv("OMPI_COMM_WORLD_SIZE") && !getenv("PMIX_RANK") && !getenv("PMI_SIZE"))
        return;
    /* the sink thread composites (a frame at a time), the main thread
     * agrees at the end: one thread in MPI at a time */
    int provided = 0;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided) != MPI_SUCCESS)
        return;
    mpi_on = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &my_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &n_ranks);
    cli_quiet_rank = my_rank != 0;
}

void ranks_finalize(void)
{
    if (mpi_on)
        MPI_Finalize();
    mpi_on = 0;
}

int ranks_size(void) { return n_ranks; }
int ranks_rank(void) { return my_rank; }

int ranks_agree(int ok, char *msg, size_t cap)
{
    if (n_ranks == 1)
        return ok ? 0 : 1;
    int mine = ok ? INT_MAX : my_rank, first = INT_MAX;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (first == INT_MAX)
        return 0;
    char buf[512];
    snprintf(buf, sizeof buf, "%s", first == my_rank ? msg : "");
    MPI_Bcast(buf, sizeof buf, MPI_CHAR, first, MPI_COMM_WORLD);
    snprintf(msg, cap, "rank %d: %s", first, buf);
    return first ? first : INT_MAX; /* (rank 0 failing is not "0") */
}

void ranks_sum_u64(uint64_t *v, int n)
{
    if (n_ranks == 1)
        return;
    uint64_t out[16];
    for (int i = 0; i < n; i += 16) {
        int m = n - i < 16 ? n - i : 16;
        MPI_Reduce(v + i, out, m, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
        if (my_rank == 0)
            memcpy(v + i, out, (size_t)m * sizeof *v);
    }
}

int ranks_part_init(struct ranks_part *rp, const struct scene *sc, const uint32_t *steps,
                    size_t nsteps, struct trex_err *e)
{
    memset(rp, 0, sizeof *rp);
    const struct trex_geom *g = sc->g;
    /* weights: the bricks the transfer function shows in the steps (one
     * each, so a transparent half does not idle half the ranks), and a
     * little for every brick, so no region is cut from nothing */
    uint64_t *w = malloc((g->nbricks ? g->nbricks : 1) * sizeof *w);
    rp->mine = malloc(g->nbricks ? g->nbricks : 1);
    if (!w || !rp->mine) {
        free(w);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    uint32_t nshown; /* (rp->mine holds the shown ones until it holds this rank's) */
    int r = trex_pipe_visible_bricks(sc->s, &sc->tf, NULL, steps, nsteps, rp->mine, &nshown, e);
    if (r < 0) {
        free(w);
        return r;
    }
    for (uint32_t b = 0; b < g->nbricks; b++)
        w[b] = rp->mine[b] ? 65 : 1;
    int k[TREX_MPI_MAX_ROUNDS];
    unsigned ku[TREX_MPI_MAX_ROUNDS];
    int nl = trex_mpi_radix(n_ranks, k);
    for (int l = 0; l < nl; l++)
        ku[l] = (unsigned)k[l];
    r = trex_decomp_build(g, (unsigned)n_ranks, ku, (unsigned)nl, w, &rp->d, e);
    free(w);
    if (r < 0)
        return r;
    for (uint32_t b = 0; b < g->nbricks; b++)
        rp->mine[b] = rp->d.rank_of[b] == (uint32_t)my_rank;
    struct trex_mpi_comp *c;
    if ((r = trex_mpi_comp_create(MPI_COMM_WORLD, sc->cam.width, sc->cam.height, &c, e)) < 0)
        return r;
    rp->comp = c;
    return 0;
}

void ranks_part_free(struct ranks_part *rp)
{
    trex_decomp_free(&rp->d);
    free(rp->mine);
    trex_mpi_comp_destroy(rp->comp);
    memset(rp, 0, sizeof *rp);
}

int ranks_composite(struct ranks_part *rp, struct trex_store *s, const struct trex_camera *cam,
                    struct trex_frame *img, struct trex_err *e)
{
    int order[4096];
    if (n_ranks > 4096)
        return trex_err_set(e, -E2BIG, "more than 4096 ranks");
    int r = trex_decomp_order(&rp->d, s, cam, order, e);
    if (r < 0)
        return r;
    /* this rank's active pixels: the box of those with any opacity */
    int32_t box[4] = {INT32_MAX, INT32_MAX, -1, -1};
    for (uint32_t y = 0; y < img->height; y++)
        for (uint32_t x = 0; x < img->width; x++)
            if (img->rgba[4 * ((size_t)y * img->width + x) + 3] > 0) {
                box[0] = (int32_t)x < box[0] ? (int32_t)x : box[0];
                box[2] = (int32_t)x + 1 > box[2] ? (int32_t)x + 1 : box[2];
                box[1] = (int32_t)y < box[1] ? (int32_t)y : box[1];
                box[3] = (int32_t)y + 1;
            }
    if (box[2] < 0)
        box[0] = box[1] = box[2] = box[3] = 0;
    struct trex_mpi_comp_stats st;
    r = trex_mpi_comp_run(rp->comp, img, box, order, &st, e);
    rp->bytes_sent += st.bytes_sent;
    return r;
}

#else /* one rank */

void ranks_init(int *argc, char ***argv)
{
    (void)argc, (void)argv;
}
void ranks_finalize(void) {}
int ranks_size(void) { return 1; }
int ranks_rank(void) { return 0; }
int ranks_agree(int ok, char *msg, size_t cap)
{
    (void)msg, (void)cap;
    return ok ? 0 : 1;
}
void ranks_sum_u64(uint64_t *v, int n) { (void)v, (void)n; }
int ranks_part_init(struct ranks_part *rp, const struct scene *sc, const uint32_t *steps,
                    size_t nsteps, struct trex_err *e)
{
    (void)sc, (void)steps, (void)nsteps;
    memset(rp, 0, sizeof *rp);
    return trex_err_set(e, -ENOSYS, "this trex was built without MPI");
}
void ranks_part_free(struct ranks_part *rp) { memset(rp, 0, sizeof *rp); }
int ranks_composite(struct ranks_part *rp, struct trex_store *s, const struct trex_camera *cam,
                    struct trex_frame *img, struct trex_err *e)
{
    (void)rp, (void)s, (void)cam, (void)img;
    return trex_err_set(e, -ENOSYS, "this trex was built without MPI");
}

#endif

int ranks_failed(int r, struct trex_err *e)
{
    if (ranks_size() == 1)
        return r < 0 ? (e->msg[0] ? cli_error("%s", e->msg) : 1) : 0;
    /* no message: the command printed it already (rank 0) or kept it (the
     * others, cli_last_error) */
    int printed = r < 0 && !e->msg[0] && ranks_rank() == 0;
    if (r < 0 && !e->msg[0])
        snprintf(e->msg, sizeof e->msg, "%s", cli_last_error[0] ? cli_last_error : "failed");
    int first = ranks_agree(r >= 0, e->msg, sizeof e->msg);
    if (!first)
        return 0;
    return first == INT_MAX && printed ? 1 : cli_error("%s", e->msg);
}
