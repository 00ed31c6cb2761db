/* Sort-last compositing across MPI ranks: radix-k over row bands, active
 * pixels only (a bounding box per piece), premultiplied float OVER in the
 * visibility order, gathered on rank 0.  trex_composite_mpi.h says what the
 * order must be. */
#include "trex_composite_mpi.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int trex_mpi_radix(int p, int k[TREX_MPI_MAX_ROUNDS])
{
    int n = 0;
    for (int f = 2; p > 1 && n < TREX_MPI_MAX_ROUNDS;) {
        if (p % f == 0) {
            k[n++] = f;
            p /= f;
        } else
            f = f == 2 ? 3 : f + 2;
    }
    return n;
}

struct trex_mpi_comp {
    MPI_Comm comm;
    int rank, size, nr, k[TREX_MPI_MAX_ROUNDS];
    uint32_t w, h;
    float *recv;              /* a round's pieces in */
    size_t cap;               /* floats in it */
    int32_t (*boxes)[5];      /* the gather: every rank's box, and that it got there */
    MPI_Request *reqs;        /* the gather's receives (rank 0) */
    enum trex_op op;          /* how pieces combine (OVER: in visibility order) */
};

void trex_mpi_comp_set_op(struct trex_mpi_comp *c, enum trex_op op) { c->op = op; }

void trex_mpi_comp_destroy(struct trex_mpi_comp *c)
{
    if (!c)
        return;
    if (c->comm != MPI_COMM_NULL)
        MPI_Comm_free(&c->comm);
    free(c->recv);
    free(c->boxes);
    free(c->reqs);
    free(c);
}

static int mpi_fail(struct trex_err *e, int rc, const char *what)
{
    char s[MPI_MAX_ERROR_STRING];
    int len = 0;
    if (MPI_Error_string(rc, s, &len) != MPI_SUCCESS)
        snprintf(s, sizeof s, "error %d", rc);
    return trex_err_set(e, -EIO, "MPI %s: %s", what, s);
}

int trex_mpi_comp_create(MPI_Comm comm, uint32_t width, uint32_t height,
                         struct trex_mpi_comp **out, struct trex_err *e)
{
    struct trex_mpi_comp *c = calloc(1, sizeof *c);
    if (!c)
        return trex_err_set(e, -ENOMEM, "out of memory");
    c->comm = MPI_COMM_NULL;
    int rc = MPI_Comm_dup(comm, &c->comm);
    if (rc != MPI_SUCCESS) {
        c->comm = MPI_COMM_NULL;
        trex_mpi_comp_destroy(c);
        return mpi_fail(e, rc, "Comm_dup");
    }
    MPI_Comm_set_errhandler(c->comm, MPI_ERRORS_RETURN);
    MPI_Comm_rank(c->comm, &c->rank);
    MPI_Comm_size(c->comm, &c->size);
    c->nr = trex_mpi_radix(c->size, c->k);
    c->w = width;
    c->h = height;
    /* a round's pieces of one band: at most the band and a row per piece */
    c->cap = ((size_t)height + 64) * width * 4;
    c->recv = malloc(c->cap * sizeof(float));
    c->boxes = malloc((size_t)c->size * sizeof *c->boxes);
    c->reqs = malloc((size_t)c->size * sizeof *c->reqs);
    if (!c->recv || !c->boxes || !c->reqs || !width || !height) {
        trex_mpi_comp_destroy(c);
        return trex_err_set(e, width && height ? -ENOMEM : -EINVAL,
                            width && height ? "out of memory" : "an empty frame");
    }
    *out = c;
    return 0;
}

static inline size_t box_area(const int32_t b[4])
{
    return b[2] > b[0] && b[3] > b[1] ? (size_t)(b[2] - b[0]) * (size_t)(b[3] - b[1]) : 0;
}

/* b := b intersected with rows [y0, y1) (an empty box stays empty) */
static void box_rows(int32_t b[4], int32_t y0, int32_t y1)
{
    b[1] = b[1] > y0 ? b[1] : y0;
    b[3] = b[3] < y1 ? b[3] : y1;
    if (!box_area(b))
        b[0] = b[1] = b[2] = b[3] = 0;
}

static void box_union(int32_t u[4], const int32_t b[4])
{
    if (!box_area(b))
        return;
    if (!box_area(u)) {
        memcpy(u, b, 4 * sizeof *u);
        return;
    }
    u[0] = b[0] < u[0] ? b[0] : u[0];
    u[1] = b[1] < u[1] ? b[1] : u[1];
    u[2] = b[2] > u[2] ? b[2] : u[2];
    u[3] = b[3] > u[3] ? b[3] : u[3];
}

/* MPI's type for box b of a frame W pixels wide: its rows of RGBA floats,
 * from the box's first pixel on. */
static int box_type(const int32_t b[4], int W, MPI_Datatype *t)
{
    int rc = MPI_Type_vector(b[3] - b[1], 4 * (b[2] - b[0]), 4 * W, MPI_FLOAT, t);
    return rc == MPI_SUCCESS ? MPI_Type_commit(t) : rc;
}

/* A piece (box b, its pixels packed at src) into the frame, in place: in
 * front of it (OVER) or behind it (under), or by the projection's op. */
static void merge_piece(const struct trex_mpi_comp *c, struct trex_frame *img,
                        const int32_t b[4], const float *src, int front)
{
    if (!box_area(b))
        return;
    size_t bw = (size_t)(b[2] - b[0]), W = img->width;
    for (int32_t y = b[1]; y < b[3]; y++, src += 4 * bw) {
        float *dst = img->rgba + 4 * ((size_t)y * W + (size_t)b[0]);
        if (c->op != TREX_OP_OVER)
            for (size_t x = 0; x < bw; x++)
                trex_combine(c->op, src + 4 * x, dst + 4 * x);
        else if (front)
            for (size_t x = 0; x < bw; x++)
                trex_over(src + 4 * x, dst + 4 * x);
        else
            for (size_t x = 0; x < bw; x++)
                trex_under(src + 4 * x, dst + 4 * x);
    }
}

int trex_mpi_comp_run(struct trex_mpi_comp *c, struct trex_frame *img, const int32_t box[4],
                      const int *order, struct trex_mpi_comp_stats *st, struct trex_err *e)
{
    double t0 = MPI_Wtime();
    struct trex_mpi_comp_stats s = {0};
    if (img->width != c->w || img->height != c->h)
        return trex_err_set(e, -EINVAL, "a %ux%u frame for a %ux%u compositor", img->width,
                            img->height, c->w, c->h);
    int P = c->size, me = c->rank;
    int pos[4096], *posp = P <= 4096 ? pos : malloc((size_t)P * sizeof *posp);
    if (!posp)
        return trex_err_set(e, -ENOMEM, "out of memory");
    for (int i = 0; i < P; i++)
        posp[i] = -1;
    for (int i = 0; i < P; i++) {
        if (order[i] < 0 || order[i] >= P || posp[order[i]] >= 0) {
            if (posp != pos)
                free(posp);
            return trex_err_set(e, -EINVAL, "the order is not a permutation of the %d ranks", P);
        }
        posp[order[i]] = i;
    }
    int32_t mine[4] = {box[0], box[1], box[2], box[3]};
    if (mine[0] < 0)
        mine[0] = 0;
    if (mine[2] > (int32_t)c->w)
        mine[2] = (int32_t)c->w;
    box_rows(mine, 0, (int32_t)c->h);
    if (mine[0] >= mine[2])
        mine[0] = mine[1] = mine[2] = mine[3] = 0;
    int32_t y0 = 0, y1 = (int32_t)c->h; /* my band */
    int stride = 1, rc = 0;
    const int W = (int)c->w;
    for (int r = 0; rc == 0 && r < c->nr; r++) {
        int k = c->k[r], digit = me / stride % k, base = me - digit * stride;
        int32_t hdr_out[64][4], hdr_in[64][4];
        int32_t py[65] = {0};
        if (k > 64) {
            rc = trex_err_set(e, -EINVAL, "a radix-k round of %d ranks (at most 64)", k);
            break;
        }
        for (int j = 0; j <= k; j++)
            py[j] = y0 + (int32_t)((int64_t)(y1 - y0) * j / k);
        MPI_Request req[128];
        int nreq = 0;
        /* headers: the box each member sends each other member */
        for (int j = 0; j < k; j++) {
            memcpy(hdr_out[j], mine, sizeof mine);
            box_rows(hdr_out[j], py[j], py[j + 1]);
        }
        for (int j = 0; j < k && rc == 0; j++) {
            if (j == digit)
                continue;
            int peer = base + j * stride;
            int a = MPI_Irecv(hdr_in[j], 4, MPI_INT32_T, peer, 2 * r, c->comm, &req[nreq++]);
            int b = MPI_Isend(hdr_out[j], 4, MPI_INT32_T, peer, 2 * r, c->comm, &req[nreq++]);
            if (a != MPI_SUCCESS || b != MPI_SUCCESS)
                rc = mpi_fail(e, a != MPI_SUCCESS ? a : b, "header exchange");
            s.bytes_sent += 16;
            s.bytes_received += 16;
        }
        if (rc == 0 && nreq && (rc = MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE)) != MPI_SUCCESS)
            rc = mpi_fail(e, rc, "header exchange");
        if (rc)
            break;
        /* the pieces: mine of each other member's part out, theirs of mine in */
        nreq = 0;
        size_t ro = 0, roff[64];
        memcpy(hdr_in[digit], hdr_out[digit], sizeof mine);
        for (int j = 0; j < k && rc == 0; j++) {
            if (j == digit)
                continue;
            int peer = base + j * stride;
            size_t na = box_area(hdr_in[j]) * 4, nb = box_area(hdr_out[j]) * 4;
            roff[j] = ro;
            if (na) {
                if (ro + na > c->cap || na > (size_t)INT32_MAX) {
                    rc = trex_err_set(e, -EPROTO, "rank %d sent a piece larger than its part", peer);
                    break;
                }
                int a = MPI_Irecv(c->recv + ro, (int)na, MPI_FLOAT, peer, 2 * r + 1, c->comm,
                                  &req[nreq++]);
                if (a != MPI_SUCCESS)
                    rc = mpi_fail(e, a, "piece exchange");
                ro += na;
                s.bytes_received += na * sizeof(float);
            }
            if (nb && rc == 0) { /* (straight from the frame: its rows of the box) */
                MPI_Datatype t;
                int b = box_type(hdr_out[j], W, &t);
                if (b == MPI_SUCCESS) {
                    b = MPI_Isend(img->rgba + 4 * ((size_t)hdr_out[j][1] * (size_t)W +
                                                   (size_t)hdr_out[j][0]),
                                  1, t, peer, 2 * r + 1, c->comm, &req[nreq++]);
                    MPI_Type_free(&t);
                }
                if (b != MPI_SUCCESS)
                    rc = mpi_fail(e, b, "piece exchange");
                s.bytes_sent += nb * sizeof(float);
            }
        }
        if (rc == 0 && nreq && (rc = MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE)) != MPI_SUCCESS)
            rc = mpi_fail(e, rc, "piece exchange");
        if (rc)
            break;
        /* my part: every member's piece of it, back to front */
        int32_t ny0 = py[digit], ny1 = py[digit + 1], u[4] = {0, 0, 0, 0};
        for (int j = 0; j < k; j++)
            box_union(u, hdr_in[j]);
        int idx[64] = {0};
        for (int j = 0; j < k; j++)
            idx[j] = j;
        for (int a = 1; a < k; a++) /* by visibility: farthest first */
            for (int b = a; b > 0 && posp[base + idx[b] * stride] < posp[base + idx[b - 1] * stride];
                 b--) {
                int t = idx[b];
                idx[b] = idx[b - 1];
                idx[b - 1] = t;
            }
        /* in place, from my piece outward: the nearer pieces over it
         * (nearest first), it over the farther ones (nearest first); a
         * projection's values combined in any order.  (My band of the
         * frame is zero outside my piece.) */
        int pm = 0;
        while (idx[pm] != digit)
            pm++;
        for (int at = pm + 1; at < k; at++)
            merge_piece(c, img, hdr_in[idx[at]], c->recv + roff[idx[at]], 1);
        for (int at = pm - 1; at >= 0; at--)
            merge_piece(c, img, hdr_in[idx[at]], c->recv + roff[idx[at]], 0);
        memcpy(mine, u, sizeof mine);
        y0 = ny0, y1 = ny1;
        stride *= k;
        s.rounds++;
    }
    if (posp != pos)
        free(posp);
    /* the gather: each rank's part (its box) to rank 0, straight from the
     * frame into rank 0's.  Every rank learns every box, and whether every
     * rank got here, in one collective (so none waits for ever) */
    int32_t(*all)[5] = c->boxes;
    int32_t me5[5] = {mine[0], mine[1], mine[2], mine[3], rc == 0};
    int g = MPI_Allgather(me5, 5, MPI_INT32_T, all, 5, MPI_INT32_T, c->comm);
    if (rc == 0 && g != MPI_SUCCESS)
        rc = mpi_fail(e, g, "gather");
    for (int q = 0; rc == 0 && q < P; q++)
        if (!all[q][4])
            rc = trex_err_set(e, -EPROTO, "rank %d failed before the gather", q);
    if (rc == 0) {
        s.bytes_sent += 20, s.bytes_received += 20u * (unsigned)(P - 1);
        MPI_Request *req = c->reqs;
        int nreq = 0;
        if (me == 0) {
            /* outside my own part's box, nothing yet */
            for (int32_t y = 0; y < (int32_t)c->h; y++) {
                float *row = img->rgba + 4 * (size_t)y * (size_t)W;
                if (y < mine[1] || y >= mine[3] || !box_area(mine)) {
                    memset(row, 0, 4 * (size_t)W * sizeof(float));
                    continue;
                }
                memset(row, 0, 4 * (size_t)mine[0] * sizeof(float));
                memset(row + 4 * (size_t)mine[2], 0, 4 * (size_t)(W - mine[2]) * sizeof(float));
            }
        }
        for (int q = me == 0 ? 1 : me; rc == 0 && q < (me == 0 ? P : me + 1); q++) {
            const int32_t *b = all[q];
            if (!box_area(b))
                continue;
            MPI_Datatype t;
            int a = box_type(b, W, &t);
            float *at = img->rgba + 4 * ((size_t)b[1] * (size_t)W + (size_t)b[0]);
            MPI_Request one;
            if (a == MPI_SUCCESS) {
                a = me == 0 ? MPI_Irecv(at, 1, t, q, 1000, c->comm, &req[nreq++])
                            : MPI_Isend(at, 1, t, 0, 1000, c->comm, &one);
                MPI_Type_free(&t);
            }
            if (a == MPI_SUCCESS && me != 0)
                a = MPI_Wait(&one, MPI_STATUS_IGNORE);
            if (a != MPI_SUCCESS)
                rc = mpi_fail(e, a, "gather");
            size_t n = box_area(b) * 4 * sizeof(float);
            *(me == 0 ? &s.bytes_received : &s.bytes_sent) += n;
        }
        if (me == 0 && nreq && (g = MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE)) != MPI_SUCCESS &&
            rc == 0)
            rc = mpi_fail(e, g, "gather");
    }
    s.seconds = MPI_Wtime() - t0;
    if (st)
        *st = s;
    return rc;
}
