/* gatherprobe: how many of the ray caster's gathers one core does per
 * second -- the limit its AVX-512 loop (render/march_avx512.c) runs into.
 *
 * Times the two forms that loop issues per 16 samples, each on its own
 * and in the loop's mix (4 + 2): vpgatherdd with 16 32-bit indices (the
 * voxels, four: one word holds a voxel and its x neighbour) and
 * vpgatherdq with 8 32-bit indices into 64-bit entries (the fine
 * classification table, trex_tf_entry: one per 8 lanes).  The macro-cell
 * lookup, a vpgatherdd in most iterations, is left out.  Indices are random within a
 * table of the given size (one L1-resident, one the size of a brick's
 * voxels), 8 independent chains so that latency is hidden: the figure is
 * throughput.  Prints, per form and size, the median of --runs timings
 * in million gathers and elements per second for one thread, and the
 * samples per second that the loop's gathers alone would allow on one
 * core: 16 / (4 t_dd + 2 t_dq).
 *
 *   gatherprobe [--runs N] [--ms T]
 *
 * Built only with a compiler that has AVX-512 intrinsics; exits 2 where
 * the CPU lacks AVX-512F. */
#include <immintrin.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + t.tv_nsec * 1e-9;
}

static int cmpd(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

#define CHAINS 8
#define NIDX 4096 /* index vectors cycled through (16 each) */

/* kind 0: dd16, 1: dq8, 2: the loop's mix (4 dd16 + 2 dq8 per round).
 * Returns rounds per second; a round is one gather (kinds 0, 1) or the
 * six of one loop iteration (kind 2). */
__attribute__((target("avx512f"))) static double time_kind(int kind, const int32_t *tab,
                                                            uint32_t words, const int32_t *idx,
                                                            double seconds, uint64_t *sink)
{
    const long long *qtab = (const long long *)tab;
    __m512i acc[CHAINS];
    for (int c = 0; c < CHAINS; c++)
        acc[c] = _mm512_setzero_si512();
    const __m512i qmask = _mm512_set1_epi32((int)(words / 2 - 1));
    uint64_t rounds = 0;
    double t0 = now(), t = t0;
    while (t - t0 < seconds) {
        for (int rep = 0; rep < NIDX; rep += CHAINS) {
            for (int c = 0; c < CHAINS; c++) {
                __m512i iv = _mm512_loadu_si512(idx + 16 * (size_t)(rep + c));
                if (kind == 0) {
                    acc[c] = _mm512_add_epi32(acc[c], _mm512_i32gather_epi32(iv, tab, 4));
                } else if (kind == 1) {
                    __m256i lo = _mm512_castsi512_si256(_mm512_and_si512(iv, qmask));
                    acc[c] = _mm512_add_epi64(acc[c], _mm512_i32gather_epi64(lo, qtab, 8));
                } else {
                    __m512i qv = _mm512_and_si512(iv, qmask);
                    __m256i lo = _mm512_castsi512_si256(qv), hi = _mm512_extracti64x4_epi64(qv, 1);
                    /* four rows of the voxels' neighbourhood */
                    __m512i r1 = _mm512_add_epi32(iv, _mm512_set1_epi32(16)),
                            r2 = _mm512_add_epi32(iv, _mm512_set1_epi32(32)),
                            r3 = _mm512_add_epi32(iv, _mm512_set1_epi32(48));
                    __m512i s = _mm512_add_epi32(_mm512_add_epi32(_mm512_i32gather_epi32(iv, tab, 4),
                                                                  _mm512_i32gather_epi32(r1, tab, 4)),
                                                 _mm512_add_epi32(_mm512_i32gather_epi32(r2, tab, 4),
                                                                  _mm512_i32gather_epi32(r3, tab, 4)));
                    __m512i q = _mm512_add_epi64(_mm512_i32gather_epi64(lo, qtab, 8),
                                                 _mm512_i32gather_epi64(hi, qtab, 8));
                    acc[c] = _mm512_add_epi32(acc[c], _mm512_add_epi32(s, q));
                }
            }
        }
        rounds += NIDX;
        t = now();
    }
    __m512i all = acc[0];
    for (int c = 1; c < CHAINS; c++)
        all = _mm512_xor_si512(all, acc[c]);
    int32_t out[16];
    _mm512_storeu_si512(out, all);
    for (int i = 0; i < 16; i++)
        *sink += (uint32_t)out[i];
    return (double)rounds / (t - t0);
}

int main(int argc, char **argv)
{
    int runs = 5;
    double ms = 200;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--runs") && i + 1 < argc)
            runs = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--ms") && i + 1 < argc)
            ms = atof(argv[++i]);
        else {
            fprintf(stderr, "usage: gatherprobe [--runs N] [--ms T]\n");
            return 2;
        }
    }
    if (runs < 1 || runs > 101 || !(ms > 0 && ms < 1e5)) {
        fprintf(stderr, "gatherprobe: --runs 1..101, --ms > 0\n");
        return 2;
    }
    __builtin_cpu_init();
    if (!__builtin_cpu_supports("avx512f")) {
        fprintf(stderr, "gatherprobe: this CPU has no AVX-512F\n");
        return 2;
    }
    /* a table of 32 KiB (L1) and one of 2.2 MB (a 130^3 8-bit brick) */
    const uint32_t sizes[2] = {32u << 10, 130u * 130u * 130u};
    const char *names[2] = {"32 KiB", "2.2 MB"};
    int32_t *idx = malloc(sizeof(int32_t) * 16 * NIDX);
    uint64_t sink = 0, seed = 88172645463325252ull;
    printf("gatherprobe: one thread, %d runs of %.0f ms each, medians; %d independent chains\n", runs,
           ms, CHAINS);
    printf("%-7s %-34s %12s %12s\n", "table", "form", "M gathers/s", "M elements/s");
    for (int z = 0; z < 2; z++) {
        uint32_t words = 1;
        while (words * 4 < sizes[z])
            words <<= 1; /* a power of two, for the masks */
        int32_t *tab = aligned_alloc(64, (size_t)words * 4 + 1024);
        for (uint32_t i = 0; i < words + 256; i++)
            tab[i] = (int32_t)i;
        for (int i = 0; i < 16 * NIDX; i++) {
            seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
            idx[i] = (int32_t)(seed % (words - 64)); /* word indices */
        }
        double rate[3];
        for (int k = 0; k < 3; k++) {
            double *v = malloc(sizeof(double) * (size_t)runs);
            for (int r = 0; r < runs; r++)
                v[r] = time_kind(k, tab, words, idx, ms * 1e-3, &sink);
            qsort(v, (size_t)runs, sizeof *v, cmpd);
            rate[k] = v[runs / 2];
            free(v);
        }
        printf("%-7s %-34s %12.1f %12.1f\n", names[z], "vpgatherdd, 16 x 32-bit", rate[0] / 1e6,
               16 * rate[0] / 1e6);
        printf("%-7s %-34s %12.1f %12.1f\n", names[z], "vpgatherdq, 8 x 64-bit", rate[1] / 1e6,
               8 * rate[1] / 1e6);
        printf("%-7s %-34s %12.1f %12.1f\n", names[z], "the loop's mix: 4 dd16 + 2 dq8",
               6 * rate[2] / 1e6, 80 * rate[2] / 1e6);
        printf("%-7s limit of the loop's gathers: %.1f M samples/s per core (16 lanes / (4 dd16 + "
               "2 dq8)), %.1f M from the mix timed together\n",
               names[z], 16 / (4 / rate[0] + 2 / rate[1]) / 1e6, 16 * rate[2] / 1e6);
        free(tab);
    }
    free(idx);
    fprintf(stderr, "(checksum %llu)\n", (unsigned long long)(sink & 0xff));
    return 0;
}
