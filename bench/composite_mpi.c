/* bench/composite_mpi.c - times trex's compositing across MPI ranks
 * (composite/mpi.c) on synthetic partial images, for
 * bench/bench_composite_mpi.sh, and IceT's on the same images where the
 * build found IceT (TREX_HAVE_ICET: Debian's paraview ships IceT 2.2):
 * under mpirun with P ranks, for each image size, each rank holds a frame
 * whose active box is its share of a row of P overlapping translucent
 * discs (the way convex regions project).  The two compositors take turns
 * run by run (one warm-up each), each run timed on rank 0's wall clock
 * between barriers; IceT is told the same active box (its valid-pixels
 * viewport), the same front-to-back order, premultiplied float RGBA,
 * blending, one tile gathered on rank 0.  Prints one line per size and
 * compositor: P, size, median and min ms over the runs, bytes sent per
 * frame summed over the ranks, and with IceT the ratio of the medians and
 * the largest difference between the two results on rank 0. */
#include "trex_composite_mpi.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef TREX_HAVE_ICET
#include <IceT.h>
#include <IceTMPI.h>
#endif

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void fail(const char *what, const char *msg)
{
    fprintf(stderr, "composite_mpi: %s: %s\n", what, msg);
    MPI_Abort(MPI_COMM_WORLD, 1);
}

int main(int argc, char **argv)
{
    MPI_Init(&argc, &argv);
    int me, P;
    MPI_Comm_rank(MPI_COMM_WORLD, &me);
    MPI_Comm_size(MPI_COMM_WORLD, &P);
    int runs = argc > 1 ? atoi(argv[1]) : 7;
    if (runs < 1)
        runs = 1;
    if (P > 4096)
        fail("ranks", "more than 4096");
#ifdef TREX_HAVE_ICET
    IceTCommunicator icomm = icetCreateMPICommunicator(MPI_COMM_WORLD);
    IceTContext ictx = icetCreateContext(icomm);
    icetDiagnostics(ICET_DIAG_ERRORS | ICET_DIAG_ALL_NODES);
    icetStrategy(ICET_STRATEGY_SEQUENTIAL); /* one tile: the single-image strategy */
    icetSingleImageStrategy(ICET_SINGLE_IMAGE_STRATEGY_AUTOMATIC);
    icetSetColorFormat(ICET_IMAGE_COLOR_RGBA_FLOAT);
    icetSetDepthFormat(ICET_IMAGE_DEPTH_NONE);
    icetCompositeMode(ICET_COMPOSITE_MODE_BLEND);
    icetEnable(ICET_ORDERED_COMPOSITE);
    icetBoundingBoxd(-1, 1, -1, 1, -1, 1); /* identity matrices: the whole tile */
    if (me == 0)
        printf("IceT %s: strategy sequential (one tile), single-image automatic\n",
               ICET_VERSION);
#else
    if (me == 0)
        printf("IceT: not in this build (bench/bench_composite_mpi.sh --icet fetches it)\n");
#endif
    static const uint32_t sizes[] = {512, 1024, 2048};
    for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; si++) {
        uint32_t n = sizes[si];
        struct trex_mpi_comp *c;
        struct trex_err e;
        if (trex_mpi_comp_create(MPI_COMM_WORLD, n, n, &c, &e) < 0)
            fail("create", e.msg);
        struct trex_frame img, keep;
        if (trex_frame_init(&img, n, n) < 0 || trex_frame_init(&keep, n, n) < 0)
            fail("frames", "out of memory");
        /* rank r: a disc centred along the diagonal, overlapping its
         * neighbours', translucent */
        double cx = n * (0.5 + me) / P, cy = n * (0.5 + me) / P, rad = 0.6 * n / sqrt((double)P);
        int32_t box[4] = {(int32_t)fmax(0, cx - rad), (int32_t)fmax(0, cy - rad),
                          (int32_t)fmin(n, cx + rad + 1), (int32_t)fmin(n, cy + rad + 1)};
        memset(keep.rgba, 0, sizeof(float) * 4 * n * n);
        for (int32_t y = box[1]; y < box[3]; y++)
            for (int32_t x = box[0]; x < box[2]; x++) {
                double d = hypot(x - cx, y - cy) / rad;
                if (d >= 1)
                    continue;
                float a = (float)(0.6 * (1 - d));
                float *p = keep.rgba + 4 * ((size_t)y * n + (size_t)x);
                p[0] = a * (float)(me % 3 == 0), p[1] = a * (float)(me % 3 == 1);
                p[2] = a * (float)(me % 3 == 2), p[3] = a;
            }
        int order[4096];
        for (int i = 0; i < P; i++)
            order[i] = P - 1 - i; /* back to front: rank 0 nearest */
        int ncomp = 1;
#ifdef TREX_HAVE_ICET
        ncomp = 2;
        IceTInt iorder[4096]; /* IceT's: front to back */
        for (int i = 0; i < P; i++)
            iorder[i] = order[P - 1 - i];
        icetCompositeOrder(iorder);
        icetResetTiles();
        icetAddTile(0, 0, (IceTSizeType)n, (IceTSizeType)n, 0);
        const IceTInt valid[4] = {box[0], box[1], box[2] - box[0], box[3] - box[1]};
        const IceTDouble ident[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        const IceTFloat bg[4] = {0, 0, 0, 0};
        float *itrex = me == 0 ? malloc(sizeof(float) * 4 * n * n) : NULL;
        double maxdiff = 0;
#endif
        double *ms = malloc(2 * (size_t)runs * sizeof *ms);
        unsigned long long sent[2] = {0, 0};
        if (!ms)
            fail("runs", "out of memory");
        for (int r = 0; r < runs + 1; r++) /* one warm-up */
            for (int k = 0; k < ncomp; k++) {
                memcpy(img.rgba, keep.rgba, sizeof(float) * 4 * n * n);
                MPI_Barrier(MPI_COMM_WORLD);
                double t0 = MPI_Wtime();
                unsigned long long mine = 0;
                if (k == 0) {
                    struct trex_mpi_comp_stats st;
                    if (trex_mpi_comp_run(c, &img, box, order, &st, &e) < 0)
                        fail("composite", e.msg);
                    mine = st.bytes_sent;
#ifdef TREX_HAVE_ICET
                    if (me == 0 && r == runs)
                        memcpy(itrex, img.rgba, sizeof(float) * 4 * n * n);
                } else {
                    IceTImage out =
                        icetCompositeImage(img.rgba, NULL, valid, ident, ident, bg);
                    IceTInt b = 0;
                    icetGetIntegerv(ICET_BYTES_SENT, &b);
                    mine = (unsigned long long)b;
                    if (me == 0 && r == runs && !icetImageIsNull(out)) {
                        const IceTFloat *px = icetImageGetColorcf(out);
                        for (size_t q = 0; q < 4 * (size_t)n * n; q++)
                            maxdiff = fmax(maxdiff, fabs(px[q] - itrex[q]));
                    }
#endif
                }
                MPI_Barrier(MPI_COMM_WORLD);
                double t = (MPI_Wtime() - t0) * 1e3;
                unsigned long long all = 0;
                MPI_Reduce(&mine, &all, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
                if (r)
                    ms[k * runs + r - 1] = t, sent[k] = all;
            }
        if (me == 0) {
            double med[2];
            for (int k = 0; k < ncomp; k++) {
                qsort(ms + k * runs, (size_t)runs, sizeof *ms, cmp_d);
                med[k] = ms[k * runs + runs / 2];
                printf("P %d  %4ux%-4u  %-5s median %8.2f ms  min %8.2f ms  %8.2f MB sent per "
                       "frame",
                       P, n, n, k ? "IceT" : "trex", med[k], ms[k * runs], sent[k] / 1e6);
                if (k)
                    printf("  trex/IceT %.2f", med[0] / med[1]);
                printf("\n");
            }
#ifdef TREX_HAVE_ICET
            printf("P %d  %4ux%-4u  the two results differ by at most %.3g (of 1)\n", P, n, n,
                   maxdiff);
            free(itrex);
#endif
        }
        free(ms);
        trex_frame_free(&img);
        trex_frame_free(&keep);
        trex_mpi_comp_destroy(c);
    }
#ifdef TREX_HAVE_ICET
    icetDestroyContext(ictx);
    icetDestroyMPICommunicator(icomm);
#endif
    MPI_Finalize();
    return 0;
}
