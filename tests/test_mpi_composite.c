/* The compositor across MPI ranks (composite/mpi.c), run under mpirun
 * with P ranks (tests/mpi_run.sh): the radix-k factors; for frames of
 * several sizes and partial images of random boxes (empty, one pixel, the
 * whole frame) with random premultiplied colour, and random visibility
 * orders of the radix tree's recursion, rank 0's composite equals OVER of
 * all P images in that order computed on one rank; one active pixel costs
 * headers and that pixel, not frames.  Exit 0: all passed (on every rank). */
#include "harness.h"
#include "trex_composite_mpi.h"

#include <math.h>

static uint64_t rng(uint64_t *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return *s >> 33;
}

static double unit(uint64_t *s) { return (double)rng(s) / 2147483648.0; }

/* Rank q's partial image for frame f: a random box, random colour. */
static void partial(struct trex_frame *img, int q, int f, int32_t box[4])
{
    uint64_t s = (uint64_t)(q + 1) * 1000003u + (uint64_t)f * 7919u;
    for (int i = 0; i < 4; i++)
        rng(&s);
    uint32_t W = img->width, H = img->height;
    int kind = (int)(rng(&s) % 8);
    if (kind == 0) { /* nothing */
        box[0] = box[1] = box[2] = box[3] = 0;
    } else if (kind == 1) { /* the whole frame */
        box[0] = box[1] = 0, box[2] = (int32_t)W, box[3] = (int32_t)H;
    } else if (kind == 2) { /* one pixel */
        box[0] = (int32_t)(rng(&s) % W), box[1] = (int32_t)(rng(&s) % H);
        box[2] = box[0] + 1, box[3] = box[1] + 1;
    } else {
        int32_t a = (int32_t)(rng(&s) % W), b = (int32_t)(rng(&s) % W);
        int32_t c = (int32_t)(rng(&s) % H), d = (int32_t)(rng(&s) % H);
        box[0] = a < b ? a : b, box[2] = (a < b ? b : a) + 1;
        box[1] = c < d ? c : d, box[3] = (c < d ? d : c) + 1;
    }
    memset(img->rgba, 0, sizeof(float) * 4 * W * H);
    for (int32_t y = box[1]; y < box[3]; y++)
        for (int32_t x = box[0]; x < box[2]; x++) {
            float *p = img->rgba + 4 * ((size_t)y * W + (size_t)x);
            double a = unit(&s);
            a = kind == 4 ? 1 : a; /* some opaque */
            for (int ch = 0; ch < 3; ch++)
                p[ch] = (float)(a * unit(&s));
            p[3] = (float)a;
        }
}

/* A visibility order of the radix tree's recursion: at each node its
 * children in a random order (the same on every rank). */
static void tree_order(const int *k, int level, int base, int stride, uint64_t *s, int *out,
                       int *n)
{
    if (level < 0) {
        out[(*n)++] = base;
        return;
    }
    int kk = k[level], perm[64];
    for (int i = 0; i < kk; i++)
        perm[i] = i;
    for (int i = kk - 1; i > 0; i--) {
        int j = (int)(rng(s) % (uint64_t)(i + 1)), t = perm[i];
        perm[i] = perm[j], perm[j] = t;
    }
    for (int i = 0; i < kk; i++)
        tree_order(k, level - 1, base + perm[i] * stride / kk, stride / kk, s, out, n);
}

int main(int argc, char **argv)
{
    MPI_Init(&argc, &argv);
    int me, P;
    MPI_Comm_rank(MPI_COMM_WORLD, &me);
    MPI_Comm_size(MPI_COMM_WORLD, &P);
    /* the factors */
    int k[TREX_MPI_MAX_ROUNDS];
    CHECK(trex_mpi_radix(1, k) == 0 && trex_mpi_radix(8, k) == 3 && k[0] == 2 && k[2] == 2 &&
              trex_mpi_radix(12, k) == 3 && k[0] == 2 && k[1] == 2 && k[2] == 3 &&
              trex_mpi_radix(7, k) == 1 && k[0] == 7 && trex_mpi_radix(45, k) == 3 && k[2] == 5,
          "radix factors");
    int nr = trex_mpi_radix(P, k);
    static const uint32_t sizes[][2] = {{64, 48}, {1, 1}, {33, 17}, {5, 200}};
    for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; si++) {
        uint32_t W = sizes[si][0], H = sizes[si][1];
        struct trex_mpi_comp *c;
        struct trex_err e;
        REQUIRE(trex_mpi_comp_create(MPI_COMM_WORLD, W, H, &c, &e) == 0, "%s", e.msg);
        struct trex_frame img, ref, other;
        REQUIRE(trex_frame_init(&img, W, H) == 0 && trex_frame_init(&ref, W, H) == 0 &&
                    trex_frame_init(&other, W, H) == 0,
                "frames");
        for (int f = 0; f < 12; f++) {
            int order[4096], n = 0;
            uint64_t s = 99 + (uint64_t)f * 31 + si;
            int leaves = 1;
            for (int r = 0; r < nr; r++)
                leaves *= k[r];
            tree_order(k, nr - 1, 0, leaves, &s, order, &n);
            REQUIRE(n == P, "order of %d for %d ranks", n, P);
            int32_t box[4];
            partial(&img, me, f, box);
            struct trex_mpi_comp_stats st;
            int rc = trex_mpi_comp_run(c, &img, box, order, &st, &e);
            CHECK(rc == 0, "rank %d: %s", me, e.msg);
            if (me == 0 && rc == 0) { /* OVER of all, back to front, on one rank */
                memset(ref.rgba, 0, sizeof(float) * 4 * W * H);
                for (int i = 0; i < P; i++) {
                    int32_t b[4];
                    partial(&other, order[i], f, b);
                    for (size_t p = 0; p < (size_t)W * H; p++)
                        trex_over(other.rgba + 4 * p, ref.rgba + 4 * p);
                }
                double mx = 0;
                for (size_t p = 0; p < (size_t)W * H * 4; p++)
                    mx = fmax(mx, fabs(img.rgba[p] - ref.rgba[p]));
                CHECK(mx < 2e-6, "P %d, %ux%u frame %d: composite off by %g", P, W, H, f, mx);
            }
        }
        trex_frame_free(&img);
        trex_frame_free(&ref);
        trex_frame_free(&other);
        trex_mpi_comp_destroy(c);
    }
    /* only active pixels travel: one pixel on rank 0, nothing elsewhere */
    {
        struct trex_mpi_comp *c;
        struct trex_err e;
        REQUIRE(trex_mpi_comp_create(MPI_COMM_WORLD, 256, 256, &c, &e) == 0, "%s", e.msg);
        struct trex_frame img;
        REQUIRE(trex_frame_init(&img, 256, 256) == 0, "frame");
        memset(img.rgba, 0, sizeof(float) * 4 * 256 * 256);
        int32_t box[4] = {0, 0, 0, 0};
        if (me == 0) {
            box[0] = 100, box[1] = 200, box[2] = 101, box[3] = 201;
            img.rgba[4 * (200 * 256 + 100) + 3] = 0.5f;
        }
        int order[4096];
        for (int i = 0; i < P; i++)
            order[i] = i;
        struct trex_mpi_comp_stats st;
        CHECK(trex_mpi_comp_run(c, &img, box, order, &st, &e) == 0, "%s", e.msg);
        unsigned long long mine = st.bytes_sent, total = 0;
        MPI_Allreduce(&mine, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
        /* headers (16 bytes to each group member each round, 16 to the
         * gather) and the pixel twice at most: far from one 256^2 frame */
        unsigned long long bound = 16ull * (unsigned long long)P * (unsigned long long)(P + 1) + 64;
        CHECK(total <= bound, "one pixel: %llu bytes sent in all (bound %llu)", total, bound);
        if (me == 0)
            CHECK(img.rgba[4 * (200 * 256 + 100) + 3] == 0.5f && img.rgba[3] == 0,
                  "the pixel gathered");
        trex_frame_free(&img);
        trex_mpi_comp_destroy(c);
    }
    /* a bad order is refused, on every rank alike */
    struct trex_mpi_comp *c;
    struct trex_err e;
    REQUIRE(trex_mpi_comp_create(MPI_COMM_WORLD, 4, 4, &c, &e) == 0, "%s", e.msg);
    struct trex_frame img;
    REQUIRE(trex_frame_init(&img, 4, 4) == 0, "frame");
    int bad[4096];
    for (int i = 0; i < P; i++)
        bad[i] = 0;
    int32_t box[4] = {0, 0, 4, 4};
    CHECK(P == 1 || (trex_mpi_comp_run(c, &img, box, bad, NULL, &e) == -EINVAL &&
                     strstr(e.msg, "not a permutation")),
          "a bad order: %s", e.msg);
    trex_frame_free(&img);
    trex_mpi_comp_destroy(c);
    int failed = t_failures, any = 0;
    MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    if (me == 0)
        fprintf(stderr, "P = %d (%d rounds): %s\n", P, nr, any ? "FAILED" : "passed");
    MPI_Finalize();
    return any ? 1 : 0;
}
