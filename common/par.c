/* trex_par_for: n independent items on up to `threads` threads (the
 * calling thread is one of them), taken in order from a shared counter.
 *
 * The helper threads are a pool that lives for the process: started as
 * calls need them (at most 255), each waiting for the next job.  The pool
 * helps one call at a time; a call made while it is busy (from another
 * thread, or from inside an item) starts threads of its own for its
 * duration, as every call did before the pool. */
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

/* Threads of the call's own (the pool is busy). */
static void par_spawned(struct par_job *j, unsigned threads)
{
    pthread_t tid[256];
    struct par_arg args[256];
    unsigned started = 0;
    for (unsigned t = 1; t < threads; t++) {
        args[t] = (struct par_arg){j, t};
        if (pthread_create(&tid[t], NULL, par_thread, &args[t]) != 0)
            break;
        started = t;
    }
    par_run(j, 0);
    for (unsigned t = 1; t <= started; t++)
        pthread_join(tid[t], NULL);
}

static struct {
    pthread_mutex_t mu;
    pthread_cond_t work, done;
    unsigned nthreads;        /* helpers started (they never exit) */
    int busy;                 /* a call is using the pool */
    struct par_job *job;      /* its job */
    unsigned want, joined;    /* helpers it may take, helpers that took a worker index */
    unsigned running;         /* helpers still in the job */
} pool = {.mu = PTHREAD_MUTEX_INITIALIZER, .work = PTHREAD_COND_INITIALIZER,
            .done = PTHREAD_COND_INITIALIZER};

static void *pool_thread(void *arg)
{
    (void)arg;
    pthread_setname_np(pthread_self(), "trex-work");
    pthread_mutex_lock(&pool.mu);
    for (;;) {
        while (!pool.job || pool.joined >= pool.want)
            pthread_cond_wait(&pool.work, &pool.mu);
        struct par_job *j = pool.job;
        unsigned worker = ++pool.joined;
        pool.running++;
        pthread_mutex_unlock(&pool.mu);
        par_run(j, worker);
        pthread_mutex_lock(&pool.mu);
        if (--pool.running == 0)
            pthread_cond_broadcast(&pool.done);
    }
    return NULL;
}

int trex_par_for(unsigned threads, size_t n, trex_par_fn fn, void *ctx)
{
    struct par_job j = {.fn = fn, .ctx = ctx, .n = n};
    atomic_init(&j.next, 0);
    atomic_init(&j.result, 0);
    if (threads > n)
        threads = (unsigned)(n ? n : 1);
    if (threads > 256)
        threads = 256;
    if (threads <= 1) {
        par_run(&j, 0);
        return atomic_load(&j.result);
    }
    pthread_mutex_lock(&pool.mu);
    if (pool.busy) {
        pthread_mutex_unlock(&pool.mu);
        par_spawned(&j, threads);
        return atomic_load(&j.result);
    }
    pool.busy = 1;
    while (pool.nthreads < threads - 1) {
        pthread_t t;
        pthread_attr_t at;
        pthread_attr_init(&at);
        pthread_attr_setdetachstate(&at, PTHREAD_CREATE_DETACHED);
        int r = pthread_create(&t, &at, pool_thread, NULL);
        pthread_attr_destroy(&at);
        if (r != 0)
            break; /* fewer helpers: the items are shared by those there are */
        pool.nthreads++;
    }
    pool.job = &j;
    pool.want = threads - 1 < pool.nthreads ? threads - 1 : pool.nthreads;
    pool.joined = 0;
    pthread_cond_broadcast(&pool.work);
    pthread_mutex_unlock(&pool.mu);
    par_run(&j, 0);
    pthread_mutex_lock(&pool.mu);
    pool.want = pool.joined; /* no helper joins a job that is over */
    while (pool.running)
        pthread_cond_wait(&pool.done, &pool.mu);
    pool.job = NULL;
    pool.busy = 0;
    pthread_mutex_unlock(&pool.mu);
    return atomic_load(&j.result);
}
