/* The write-behind pool of the store writer: `nbuf` aligned slot buffers
 * that producers take, fill and submit, and `nio` threads that hand each
 * submitted buffer to a write function and put it back.  One mutex guards
 * the free list, the work queue and the error; `cv_free` wakes producers
 * waiting for a buffer, `cv_work` the writing threads, `cv_idle` a drain.
 * A failed write is recorded once (first error wins); from then on take()
 * returns NULL and queued work is dropped, so nobody waits forever. */
#ifndef TREX_WPOOL_H
#define TREX_WPOOL_H

#include "io_priv.h"

#include <pthread.h>

struct wjob {
    struct wjob *next;
    uint32_t step, brick;
    unsigned char *mem;           /* slot bytes, 4096-aligned */
};

/* Writes job j's buffer; 0, or -errno and *what (the file, for the
 * message).  Called from the pool's threads, outside its lock; what it
 * records of a success is visible to whoever waits in wpool_drain. */
typedef int (*wpool_write_fn)(void *ctx, const struct wjob *j, const char **what);

struct wpool {
    size_t slot;                  /* bytes per buffer */
    unsigned nio, nbuf, io_started;
    pthread_t *io;
    unsigned char *mem;
    struct wjob *jobs;            /* nbuf, jobs[i].mem = mem + i * slot */
    pthread_mutex_t mu;
    pthread_cond_t cv_free, cv_work, cv_idle;
    struct wjob *free_list, *head, *tail;
    unsigned inflight;            /* submitted, not yet written */
    int stop, failed, locks;
    struct trex_err err;
    wpool_write_fn write;
    void *ctx;
};

/* nio threads (0: 4, at most 64) over nbuf buffers (0: 2 * nio + 8);
 * `what` names the store in messages. */
int wpool_start(struct wpool *p, size_t slot, unsigned nio, unsigned nbuf, wpool_write_fn write,
                void *ctx, const char *what, struct trex_err *e);
/* A free buffer (blocks while all are taken); NULL once a write failed. */
void *wpool_take(struct wpool *p);
/* The job of a buffer the pool gave, or NULL. */
struct wjob *wpool_job(struct wpool *p, const void *buf);
void wpool_give_back(struct wpool *p, struct wjob *j);
/* Queue j for writing; the pool's error (0 if none) -- then j is back in
 * the free list and e says why. */
int wpool_submit(struct wpool *p, struct wjob *j, struct trex_err *e);
/* The first write error so far (0 if none), its message into e. */
int wpool_error(struct wpool *p, struct trex_err *e);
/* Waits until nothing is in flight, stops the threads; the first error. */
int wpool_drain(struct wpool *p, struct trex_err *e);
void wpool_free(struct wpool *p);

#endif
