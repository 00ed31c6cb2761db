/* The write-behind pool (wpool.h). */
#include "wpool.h"

#include <errno.h>
#include <string.h>

static void stop_threads(struct wpool *p)
{
    if (!p->io_started)
        return;
    pthread_mutex_lock(&p->mu);
    p->stop = 1;
    pthread_cond_broadcast(&p->cv_work);
    pthread_mutex_unlock(&p->mu);
    for (unsigned i = 0; i < p->io_started; i++)
        pthread_join(p->io[i], NULL);
    p->io_started = 0;
}

static void *io_thread(void *arg)
{
    struct wpool *p = arg;
    pthread_setname_np(pthread_self(), "trex-write");
    pthread_mutex_lock(&p->mu);
    for (;;) {
        while (!p->head && !p->stop)
            pthread_cond_wait(&p->cv_work, &p->mu);
        if (!p->head)
            break; /* stop, and nothing left */
        struct wjob *j = p->head;
        p->head = j->next;
        if (!p->head)
            p->tail = NULL;
        int failed = p->failed;
        pthread_mutex_unlock(&p->mu);
        const char *what = "";
        int r = failed ? 0 : p->write(p->ctx, j, &what);
        pthread_mutex_lock(&p->mu);
        if (r < 0 && !p->failed) {
            p->failed = r;
            trex_err_set(&p->err, r, "%s: write failed: %s", what, strerror(-r));
        }
        j->next = p->free_list;
        p->free_list = j;
        if (--p->inflight == 0)
            pthread_cond_broadcast(&p->cv_idle);
        pthread_cond_signal(&p->cv_free);
        if (p->failed)
            pthread_cond_broadcast(&p->cv_free);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

int wpool_start(struct wpool *p, size_t slot, unsigned nio, unsigned nbuf, wpool_write_fn write,
                void *ctx, const char *what, struct trex_err *e)
{
    memset(p, 0, sizeof *p);
    p->slot = slot;
    p->write = write;
    p->ctx = ctx;
    p->nio = nio ? nio : 4;
    if (p->nio > 64)
        p->nio = 64;
    p->nbuf = nbuf ? nbuf : 2 * p->nio + 8;
    uint64_t total;
    if (trex_mul_u64(&total, slot, p->nbuf) < 0 || total > SIZE_MAX ||
        !(p->mem = trex_alloc_huge((size_t)total)))
        return trex_err_set(e, -ENOMEM, "%s: out of memory for %u write buffers", what,
                            p->nbuf);
    p->jobs = calloc(p->nbuf, sizeof *p->jobs);
    p->io = calloc(p->nio, sizeof *p->io);
    if (!p->jobs || !p->io)
        return trex_err_set(e, -ENOMEM, "%s: out of memory", what);
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->cv_free, NULL);
    pthread_cond_init(&p->cv_work, NULL);
    pthread_cond_init(&p->cv_idle, NULL);
    p->locks = 1;
    for (unsigned i = 0; i < p->nbuf; i++) {
        p->jobs[i].mem = p->mem + (size_t)i * slot;
        p->jobs[i].next = p->free_list;
        p->free_list = &p->jobs[i];
    }
    for (unsigned i = 0; i < p->nio; i++) {
        int r = pthread_create(&p->io[i], NULL, io_thread, p);
        if (r)
            return trex_err_set(e, -r, "%s: cannot start writer threads: %s", what,
                                strerror(r));
        p->io_started++;
    }
    return 0;
}

void *wpool_take(struct wpool *p)
{
    pthread_mutex_lock(&p->mu);
    while (!p->free_list && !p->failed)
        pthread_cond_wait(&p->cv_free, &p->mu);
    struct wjob *j = p->failed ? NULL : p->free_list;
    if (j)
        p->free_list = j->next;
    pthread_mutex_unlock(&p->mu);
    return j ? j->mem : NULL;
}

struct wjob *wpool_job(struct wpool *p, const void *buf)
{
    const unsigned char *b = buf;
    if (!p->mem || b < p->mem || b >= p->mem + p->slot * p->nbuf ||
        (size_t)(b - p->mem) % p->slot)
        return NULL;
    return &p->jobs[(size_t)(b - p->mem) / p->slot];
}

void wpool_give_back(struct wpool *p, struct wjob *j)
{
    pthread_mutex_lock(&p->mu);
    j->next = p->free_list;
    p->free_list = j;
    pthread_cond_signal(&p->cv_free);
    pthread_mutex_unlock(&p->mu);
}

int wpool_submit(struct wpool *p, struct wjob *j, struct trex_err *e)
{
    j->next = NULL;
    pthread_mutex_lock(&p->mu);
    int failed = p->failed;
    if (failed) {
        trex_err_set(e, failed, "%s", p->err.msg);
        j->next = p->free_list;
        p->free_list = j;
        pthread_cond_signal(&p->cv_free);
    } else {
        if (p->tail)
            p->tail->next = j;
        else
            p->head = j;
        p->tail = j;
        p->inflight++;
        pthread_cond_signal(&p->cv_work);
    }
    pthread_mutex_unlock(&p->mu);
    return failed;
}

int wpool_error(struct wpool *p, struct trex_err *e)
{
    pthread_mutex_lock(&p->mu);
    int r = p->failed;
    if (r)
        trex_err_set(e, r, "%s", p->err.msg);
    pthread_mutex_unlock(&p->mu);
    return r;
}

int wpool_drain(struct wpool *p, struct trex_err *e)
{
    pthread_mutex_lock(&p->mu);
    while (p->inflight)
        pthread_cond_wait(&p->cv_idle, &p->mu);
    int failed = p->failed;
    if (failed)
        trex_err_set(e, failed, "%s", p->err.msg);
    pthread_mutex_unlock(&p->mu);
    stop_threads(p);
    return failed;
}

void wpool_free(struct wpool *p)
{
    if (p->locks)
        stop_threads(p);
    if (p->locks) {
        pthread_mutex_destroy(&p->mu);
        pthread_cond_destroy(&p->cv_free);
        pthread_cond_destroy(&p->cv_work);
        pthread_cond_destroy(&p->cv_idle);
    }
    free(p->io);
    free(p->jobs);
    trex_free_huge(p->mem, p->slot * p->nbuf);
    memset(p, 0, sizeof *p);
}
