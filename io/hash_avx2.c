/* XXH3-64 compiled for AVX2 (this file only is built with -mavx2, and
 * trex_hash calls it only where the CPU has AVX2). */
#include "io_priv.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

uint64_t trex_hash_avx2(const void *p, size_t n) { return XXH3_64bits(p, n); }
