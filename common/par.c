/* trex_par_for: n independent items on up to `threads` threads (the
 * calling thread is one of them), taken in order from a shared counter. */
#include "trex_common.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>

struct par_job {
    trex_par_fn fn;
    void *ctx;
    size_t n;
    atomic_size_t next;
    atomic_int result;
};

struct par_arg {
    struct par_job *job;
    unsigned worker;
};

static void par_run(struct par_job *j, unsigned worker)
{
    for (;;) {
        if (atomic_load(&j->result))
            return;
        size_t i = atomic_fetch_add(&j->next, 1);
        if (i >= j->n)
            return;
        int r = j->fn(j->ctx, i, worker);
        if (r) {
            int zero = 0;
            atomic_compare_exchange_strong(&j->result, &zero, r);
            return;
        }
    }
}

static void *par_thread(void *p)
{
    struct par_arg *a = p;
    char name[16];
    snprintf(name, sizeof name, "trex-work-%u", a->worker);
    pthread_setname_np(pthread_self(), name);
    par_run(a->job, a->worker);
    return NULL;
}

int trex_par_for(unsigned threads, size_t n, trex_par_fn fn, void *ctx)
{
    struct par_job j = {.fn = fn, .ctx = ctx, .n = n};
    atomic_init(&j.next, 0);
    atomic_init(&j.result, 0);
    if (threads > n)
        threads = (unsigned)(n ? n : 1);
    pthread_t tid[256];
    struct par_arg args[256];
    unsigned started = 0;
    if (threads > 256)
        threads = 256;
    for (unsigned t = 1; t < threads; t++) {
        args[t] = (struct par_arg){&j, t};
        if (pthread_create(&tid[t], NULL, par_thread, &args[t]) != 0)
            break;
        started = t;
    }
    par_run(&j, 0);
    for (unsigned t = 1; t <= started; t++)
        pthread_join(tid[t], NULL);
    return atomic_load(&j.result);
}

