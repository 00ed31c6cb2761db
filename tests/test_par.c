/* trex_par_for and its pool: every item once, worker indices below the
 * thread count and never two items at once on one index, the first error
 * stops it, nested calls (from inside an item) and calls from two threads
 * at once do not deadlock and give every item, repeated calls reuse the
 * pool, n = 0 and threads > n. */
#include "harness.h"
#include "trex_common.h"

#include <pthread.h>
#include <stdatomic.h>

#define N 5000

struct job {
    atomic_int seen[N];
    atomic_int busy[64];      /* per worker index: items running now */
    atomic_int bad;
    unsigned threads;
    int fail_at, nested;
};

static int item(void *ctx, size_t i, unsigned worker)
{
    struct job *j = ctx;
    if (worker >= j->threads || atomic_fetch_add(&j->busy[worker], 1) != 0)
        atomic_fetch_add(&j->bad, 1);
    atomic_fetch_add(&j->seen[i], 1);
    int r = 0;
    if (j->fail_at >= 0 && (int)i == j->fail_at)
        r = -42;
    if (j->nested && i % 997 == 0) {
        /* a call from inside an item: the pool is busy, it gets its own */
        struct job *k = calloc(1, sizeof *k);
        k->threads = 3;
        k->fail_at = -1;
        if (trex_par_for(3, 100, item, k) != 0 || atomic_load(&k->bad))
            atomic_fetch_add(&j->bad, 1);
        for (int q = 0; q < 100; q++)
            if (atomic_load(&k->seen[q]) != 1)
                atomic_fetch_add(&j->bad, 1);
        free(k);
    }
    atomic_fetch_sub(&j->busy[worker], 1);
    return r;
}

static void run(unsigned threads, size_t n, int fail_at, int nested, const char *what)
{
    struct job *j = calloc(1, sizeof *j);
    j->threads = threads;
    j->fail_at = fail_at;
    j->nested = nested;
    int r = trex_par_for(threads, n, item, j);
    CHECK(atomic_load(&j->bad) == 0, "%s: %d bad worker indices or nested calls", what,
          atomic_load(&j->bad));
    if (fail_at < 0) {
        CHECK(r == 0, "%s: returned %d", what, r);
        for (size_t i = 0; i < n; i++)
            if (atomic_load(&j->seen[i]) != 1) {
                CHECK(0, "%s: item %zu ran %d times", what, i, atomic_load(&j->seen[i]));
                break;
            }
    } else {
        CHECK(r == -42, "%s: the error was %d, not the item's", what, r);
        for (size_t i = 0; i < n; i++)
            CHECK(atomic_load(&j->seen[i]) <= 1, "%s: item %zu ran twice", what, i);
    }
    free(j);
}

static void *concurrent(void *arg)
{
    (void)arg;
    for (int k = 0; k < 20; k++)
        run(4, N, -1, 0, "concurrent");
    return NULL;
}

int main(void)
{
    run(1, N, -1, 0, "one thread");
    for (int k = 0; k < 50; k++) /* the pool, reused */
        run(1 + (unsigned)(k % 7), N, -1, 0, "repeated");
    run(8, 3, -1, 0, "more threads than items");
    run(4, 0, -1, 0, "no items");
    run(4, N, 1234, 0, "an error");
    run(4, N, -1, 1, "nested");
    pthread_t a, b;
    pthread_create(&a, NULL, concurrent, NULL);
    pthread_create(&b, NULL, concurrent, NULL);
    pthread_join(a, NULL);
    pthread_join(b, NULL);
    return t_done();
}
