/* trex under mpirun (ranks.h): MPI's start and end, agreement on errors,
 * a rank's region, its frames composited.  Without MPI in the build
 * (TREX_HAVE_MPI unset) every call is the one-rank answer. */
#include "ranks.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifdef TREX_HAVE_MPI
#include "trex_composite_mpi.h"

static int mpi_on, my_rank, n_ranks = 1;

void ranks_init(int *argc, char ***argv)
{
    /* launched by mpirun (Open MPI), or by a PMI/PMIx launcher */
    if (!getenv("OMPI_COMM_WORLD_SIZE") && !getenv("PMIX_RANK") && !getenv("PMI_SIZE"))
        return;
    /* the network stage's thread composites (a frame at a time), the
     * main thread agrees before and after the run: one thread in MPI at
     * a time */
    int provided = 0;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided) != MPI_SUCCESS)
        return;
    mpi_on = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &my_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &n_ranks);
    cli_quiet_rank = my_rank != 0;
    opterr = !cli_quiet_rank; /* (getopt's own messages: rank 0's only) */
    /* mpirun binds each rank to one core by default (up to 2 ranks): a
     * rank's threads then share it */
    long online = sysconf(_SC_NPROCESSORS_ONLN);
    const char *local = getenv("OMPI_COMM_WORLD_LOCAL_SIZE");
    long nlocal = local ? atol(local) : 1;
    unsigned allowed = cli_allowed_cpus();
    if (online > 0 && allowed < (unsigned long)online && nlocal * (long)allowed < online)
        cli_warn("rank 0 may use %u of this machine's %ld CPUs (%ld rank%s here; mpirun binds "
                 "each to a core by default): give mpirun --bind-to none so that the ranks' "
                 "threads use them all",
                 allowed, online, nlocal, nlocal == 1 ? "" : "s");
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

int ranks_part_init(struct ranks_part *rp, const struct scene *sc,
                    const struct trex_pipe_frame *frames, size_t nframes, struct trex_err *e)
{
    memset(rp, 0, sizeof *rp);
    const struct trex_geom *g = sc->g;
    /* weights: what drawing each brick costs over the frames (the pixels
     * of its footprint in the frames that draw it), so that a transparent,
     * clipped or off-screen half does not idle half the ranks; and one for
     * every brick, so that no region is cut from nothing */
    uint64_t *w = rp->work = malloc((g->nbricks ? g->nbricks : 1) * sizeof *w);
    rp->mine = malloc(g->nbricks ? g->nbricks : 1);
    if (!w || !rp->mine)
        return trex_err_set(e, -ENOMEM, "out of memory");
    struct trex_pipe_opts po = {0};
    scene_pipe_opts(sc, &po);
    int r = trex_pipe_brick_work(sc->s, frames, nframes, &po, w, e);
    if (r < 0)
        return r;
    for (uint32_t b = 0; b < g->nbricks; b++)
        w[b] += 1;
    int k[TREX_MPI_MAX_ROUNDS];
    unsigned ku[TREX_MPI_MAX_ROUNDS];
    int nl = trex_mpi_radix(n_ranks, k);
    for (int l = 0; l < nl; l++)
        ku[l] = (unsigned)k[l];
    r = trex_decomp_build(g, (unsigned)n_ranks, ku, (unsigned)nl, w, &rp->d, e);
    if (r < 0)
        return r;
    for (uint32_t b = 0; b < g->nbricks; b++)
        rp->mine[b] = rp->d.rank_of[b] == (uint32_t)my_rank;
    struct trex_mpi_comp *c;
    if ((r = trex_mpi_comp_create(MPI_COMM_WORLD, sc->cam.width, sc->cam.height, &c, e)) < 0)
        return r;
    rp->comp = c;
    rp->store = sc->s;
    MPI_Barrier(MPI_COMM_WORLD);
    rp->t_sync = trex_now();
    return 0;
}

void ranks_part_free(struct ranks_part *rp)
{
    trex_decomp_free(&rp->d);
    free(rp->mine);
    free(rp->work);
    trex_mpi_comp_destroy(rp->comp);
    memset(rp, 0, sizeof *rp);
}

/* Composites this rank's frame img (drawn through cam) with the others'
 * (collective); on rank 0 img becomes the whole frame. */
static int composite(struct ranks_part *rp, const struct trex_camera *cam, struct trex_frame *img,
                     struct trex_err *e)
{
    struct trex_store *s = rp->store;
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
    rp->bytes_received += st.bytes_received;
    return r;
}

int ranks_exchange(void *ctx, struct trex_pipe_exchange *x, struct trex_err *e)
{
    struct ranks_part *rp = ctx;
    char m[512] = "";
    double t0 = trex_now();
    if (ranks_agree(1, m, sizeof m)) {
        rp->agreed_stop = 1;
        return trex_err_set(e, -ECANCELED, "%s", m);
    }
    x->waited = trex_now() - t0;
    uint64_t s0 = rp->bytes_sent, r0 = rp->bytes_received;
    trex_mpi_comp_set_op(rp->comp, x->op);
    int r = composite(rp, &x->frame->cam, x->img, e);
    x->bytes_sent = rp->bytes_sent - s0;
    x->bytes_received = rp->bytes_received - r0;
    return r < 0 ? r : my_rank == 0;
}

/* A report as numbers: what trex_pipe_report_ranks reads. */
#define REP_NUMS (8 * TREX_STAGES + 10)
static void rep_pack(const struct trex_pipe_report *r, double *v)
{
    for (int s = 0; s < TREX_STAGES; s++) {
        const struct trex_pipe_stage_report *st = &r->st[s];
        double *o = v + 8 * s;
        o[0] = st->threads, o[1] = st->busy, o[2] = st->starved, o[3] = st->blocked;
        o[4] = st->ms_median, o[5] = st->ms_p95, o[6] = (double)st->frames;
        o[7] = r->busy_frac[s];
    }
    double *o = v + 8 * TREX_STAGES;
    o[0] = (double)r->frames_done, o[1] = (double)r->bytes_read, o[2] = (double)r->bricks_read;
    o[3] = (double)r->bricks_skipped, o[4] = (double)r->bricks_clipped;
    o[5] = (double)r->net_sent, o[6] = (double)r->net_received, o[7] = (double)r->samples;
    o[8] = r->wall, o[9] = r->bottleneck;
}

static void rep_unpack(const double *v, struct trex_pipe_report *r)
{
    memset(r, 0, sizeof *r);
    for (int s = 0; s < TREX_STAGES; s++) {
        struct trex_pipe_stage_report *st = &r->st[s];
        const double *o = v + 8 * s;
        st->threads = (unsigned)o[0], st->busy = o[1], st->starved = o[2], st->blocked = o[3];
        st->ms_median = o[4], st->ms_p95 = o[5], st->frames = (uint64_t)o[6];
        r->busy_frac[s] = o[7];
    }
    const double *o = v + 8 * TREX_STAGES;
    r->frames_done = (uint64_t)o[0], r->bytes_read = (uint64_t)o[1];
    r->bricks_read = (uint64_t)o[2], r->bricks_skipped = (uint64_t)o[3];
    r->bricks_clipped = (uint64_t)o[4], r->net_sent = (uint64_t)o[5];
    r->net_received = (uint64_t)o[6], r->samples = (uint64_t)o[7];
    r->wall = o[8], r->bottleneck = (int)o[9];
}

/* Rank 0's buffer for a gather of n bytes: every rank sends into it, so
 * without it there is no gather to take part in -- every rank stops, with
 * one line. */
static void *rank0_alloc(size_t n, const char *what)
{
    void *p = malloc(n ? n : 1);
    if (!p) {
        cli_error("rank 0: out of memory for %s (%zu bytes)", what, n);
        MPI_Abort(MPI_COMM_WORLD, 1);
    }
    return p;
}

struct trex_pipe_report *ranks_gather_reports(const struct trex_pipe_report *mine)
{
    double v[REP_NUMS], *every = NULL;
    struct trex_pipe_report *all = NULL;
    rep_pack(mine, v);
    if (my_rank == 0) {
        every = rank0_alloc((size_t)n_ranks * sizeof v, "the ranks' reports");
        all = rank0_alloc((size_t)n_ranks * sizeof *all, "the ranks' reports");
    }
    MPI_Gather(v, REP_NUMS, MPI_DOUBLE, every, REP_NUMS, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    if (my_rank != 0)
        return NULL;
    for (int r = 0; r < n_ranks; r++)
        rep_unpack(every + (size_t)r * REP_NUMS, &all[r]);
    all[0] = *mine; /* rank 0's own, whole (its verdict, paced, notes) */
    all[0].trace = NULL;
    free(every);
    return all;
}

int ranks_write_trace(const struct ranks_part *rp, const struct trex_pipe_report *mine, FILE *f)
{
    char *buf = NULL, name[32];
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    snprintf(name, sizeof name, "trex play rank %d", my_rank);
    if (m) {
        if (trex_pipe_trace_process(mine, m, my_rank + 1, name, rp->t_sync) < 0)
            len = 0;
        if (fclose(m) != 0)
            len = 0;
    }
    /* a rank's part is at most 1 GiB (beyond that, its track is left out) */
    int n = m && len <= (1u << 30) ? (int)len : 0;
    int *lens = NULL, *offs = NULL;
    char *all = NULL;
    size_t total = 0;
    if (my_rank == 0) {
        lens = rank0_alloc((size_t)n_ranks * sizeof *lens, "the trace");
        offs = rank0_alloc((size_t)n_ranks * sizeof *offs, "the trace");
    }
    MPI_Gather(&n, 1, MPI_INT, lens, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (my_rank == 0) {
        for (int r = 0; r < n_ranks; r++) {
            if (total + (size_t)lens[r] > INT_MAX)
                lens[r] = 0; /* (beyond what one gather moves: left out) */
            offs[r] = (int)total;
            total += (size_t)lens[r];
        }
        all = rank0_alloc(total, "the trace");
    }
    /* every rank learns how much of its own part rank 0 takes */
    int take = n;
    MPI_Scatter(lens, 1, MPI_INT, &take, 1, MPI_INT, 0, MPI_COMM_WORLD);
    MPI_Gatherv(buf, take, MPI_CHAR, all, lens, offs, MPI_CHAR, 0, MPI_COMM_WORLD);
    free(buf);
    int rc = 0;
    if (my_rank == 0 && f) {
        trex_pipe_trace_open(f);
        int first = 1;
        for (int r = 0; r < n_ranks; r++) {
            if (!lens[r])
                continue;
            if (!first)
                fputs(",\n", f);
            fwrite(all + offs[r], 1, (size_t)lens[r], f);
            first = 0;
        }
        rc = trex_pipe_trace_close(f);
    }
    free(all);
    free(lens);
    free(offs);
    return rc;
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
int ranks_exchange(void *ctx, struct trex_pipe_exchange *x, struct trex_err *e)
{
    (void)ctx, (void)x;
    return trex_err_set(e, -ENOSYS, "this trex was built without MPI");
}
int ranks_part_init(struct ranks_part *rp, const struct scene *sc,
                    const struct trex_pipe_frame *frames, size_t nframes, struct trex_err *e)
{
    (void)sc, (void)frames, (void)nframes;
    memset(rp, 0, sizeof *rp);
    return trex_err_set(e, -ENOSYS, "this trex was built without MPI");
}
void ranks_part_free(struct ranks_part *rp) { memset(rp, 0, sizeof *rp); }
struct trex_pipe_report *ranks_gather_reports(const struct trex_pipe_report *mine)
{
    struct trex_pipe_report *all = malloc(sizeof *all);
    if (all) {
        all[0] = *mine;
        all[0].trace = NULL;
    }
    return all;
}
int ranks_write_trace(const struct ranks_part *rp, const struct trex_pipe_report *mine, FILE *f)
{
    (void)rp;
    return f ? trex_pipe_write_trace(mine, f) : 0;
}

#endif

int ranks_run_end(struct ranks_part *rp, int r, struct trex_err *e)
{
    if (ranks_size() == 1 || rp->agreed_stop)
        return r;
    char m[sizeof e->msg];
    memcpy(m, e->msg, sizeof m);
    int first = ranks_agree(r == 0, m, sizeof m);
    if (!first)
        return r;
    memcpy(e->msg, m, sizeof m);
    return r == 0 ? -ECANCELED : r;
}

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
