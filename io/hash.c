/* Payload checksums: XXH3-64 (the value in a store's index), computed by
 * the widest implementation this CPU runs.  Every implementation gives
 * the same value (XXH3's definition); this only changes how fast.  The
 * system's libxxhash is built for baseline x86-64 (SSE2); an AVX2 build
 * of the same code, from xxhash.h inline, takes less CPU per payload, and
 * the reader hashes every payload it reads (the CPU s/GB columns of
 * `trex iobench` and bench/bench_read.sh show it; docs/READER.md). */
#include "io_priv.h"

#include <xxhash.h>

#if defined(__x86_64__) && defined(__GNUC__)
uint64_t trex_hash_avx2(const void *p, size_t n); /* hash_avx2.c */

static uint64_t hash_lib(const void *p, size_t n) { return XXH3_64bits(p, n); }

static uint64_t (*pick(void))(const void *, size_t)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") ? trex_hash_avx2 : hash_lib;
}

uint64_t trex_hash(const void *p, size_t n)
{
    /* one pointer, written once with the same value by whichever thread
     * gets here first: a benign race made a plain atomic */
    static uint64_t (*_Atomic fn)(const void *, size_t);
    uint64_t (*f)(const void *, size_t) = fn;
    if (!f)
        fn = f = pick();
    return f(p, n);
}
#else
uint64_t trex_hash(const void *p, size_t n) { return XXH3_64bits(p, n); }
#endif
