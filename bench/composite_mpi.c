/* bench/composite_mpi.c - times trex's compositing across MPI ranks
 * (composite/mpi.c) on synthetic partial images, for
 * bench/bench_composite_mpi.sh: under mpirun with P ranks, for each image
 * size, each rank holds a frame whose active box is its share of a row of
 * P overlapping discs' boxes (the way convex regions project); every run
 * composites once, all ranks timed by rank 0's wall clock after a barrier.
 * Prints one line per size: P, size, median and min ms over the runs, and
 * the bytes sent per frame summed over the ranks. */
#include "trex_composite_mpi.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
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
    static const uint32_t sizes[] = {512, 1024, 2048};
    for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; si++) {
        uint32_t n = sizes[si];
        struct trex_mpi_comp *c;
        struct trex_err e;
        if (trex_mpi_comp_create(MPI_COMM_WORLD, n, n, &c, &e) < 0) {
            fprintf(stderr, "composite_mpi: %s\n", e.msg);
            MPI_Abort(MPI_COMM_WORLD, 1);
        }
        struct trex_frame img, keep;
        if (trex_frame_init(&img, n, n) < 0 || trex_frame_init(&keep, n, n) < 0)
            MPI_Abort(MPI_COMM_WORLD, 1);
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
            order[i] = P - 1 - i; /* rank 0 nearest: any order costs the same */
        double *ms = malloc((size_t)runs * sizeof *ms);
        unsigned long long sent = 0;
        for (int r = 0; r < runs + 1; r++) { /* one warm-up */
            memcpy(img.rgba, keep.rgba, sizeof(float) * 4 * n * n);
            MPI_Barrier(MPI_COMM_WORLD);
            double t0 = MPI_Wtime();
            struct trex_mpi_comp_stats st;
            if (trex_mpi_comp_run(c, &img, box, order, &st, &e) < 0) {
                fprintf(stderr, "composite_mpi: %s\n", e.msg);
                MPI_Abort(MPI_COMM_WORLD, 1);
            }
            MPI_Barrier(MPI_COMM_WORLD);
            double t = (MPI_Wtime() - t0) * 1e3;
            unsigned long long mine = st.bytes_sent, all = 0;
            MPI_Reduce(&mine, &all, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
            if (r)
                ms[r - 1] = t, sent = all;
        }
        if (me == 0) {
            qsort(ms, (size_t)runs, sizeof *ms, cmp_d);
            printf("P %d  %4ux%-4u  median %8.2f ms  min %8.2f ms  %8.2f MB sent per frame\n", P,
                   n, n, ms[runs / 2], ms[0], sent / 1e6);
        }
        free(ms);
        trex_frame_free(&img);
        trex_frame_free(&keep);
        trex_mpi_comp_destroy(c);
    }
    MPI_Finalize();
    return 0;
}
