/* trex common: what every module needs once.  The error type, the clock,
 * medians and percentiles, and reading an input file without blocking.
 * Every other library may include this; it includes nothing of trex. */
#ifndef TREX_COMMON_H
#define TREX_COMMON_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* One-line error text naming the file and the problem. */
struct trex_err {
    char msg[1024];
};
/* Fill e (if not NULL) printf-style; returns `code` so callers can write
 * `return trex_err_set(e, -EINVAL, "%s: bad", path);`. */
int trex_err_set(struct trex_err *e, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* CLOCK_MONOTONIC seconds, for every timing in trex */
double trex_now(void);

/* A thread's time account, as every stage reports it: seconds busy,
 * starved (waiting for work from upstream) and blocked (waiting for room
 * downstream), and the state it is in since `mark`.  Owned by one thread,
 * or read under its owner's lock. */
enum trex_acct_state { TREX_BUSY, TREX_STARVED, TREX_BLOCKED };
struct trex_acct {
    double sec[3];
    double mark;
    int state;
};
/* Starts the account at time t in state s. */
static inline void trex_acct_start(struct trex_acct *a, double t, int s)
{
    a->sec[0] = a->sec[1] = a->sec[2] = 0;
    a->mark = t;
    a->state = s;
}
/* Switches to state s now; returns now. */
static inline double trex_acct_set(struct trex_acct *a, int s)
{
    double t = trex_now();
    a->sec[a->state] += t - a->mark;
    a->mark = t;
    a->state = s;
    return t;
}
/* The totals until time `until`, the state it is in counted up to then. */
static inline void trex_acct_totals(const struct trex_acct *a, double until, double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = a->sec[i];
    if (a->mark > 0 && until > a->mark)
        out[a->state] += until - a->mark;
}

/* Sorts v (n >= 1) in place and returns its median (the mean of the two
 * middle values for even n); NAN for n == 0. */
double trex_median(double *v, size_t n);
/* Of v sorted ascending (n >= 1): the p-th percentile by nearest rank,
 * p in (0, 100]; NAN for n == 0. */
double trex_percentile_sorted(const double *v, size_t n, double p);

/* pread/pwrite until n bytes or an error; EINTR retried.  0, -ENODATA at
 * the end of the file (read), -ENOSPC when nothing more is written, or
 * -errno. */
int trex_full_pread(int fd, void *buf, size_t n, uint64_t off);
int trex_full_pwrite(int fd, const void *buf, size_t n, uint64_t off);
/* preadv until every iovec is full (n of them, n <= IOV_MAX), as
 * trex_full_pread; iov is consumed (its entries are advanced). */
struct iovec;
int trex_full_preadv(int fd, struct iovec *iov, int n, uint64_t off);

/* Opens an input file read-only (O_CLOEXEC | extra, e.g. O_DIRECT) without
 * ever blocking in open(): a FIFO, device or socket in its place is refused
 * with "PATH: not a regular file (a FIFO)" and -ESPIPE, as is a
 * directory.  The file descriptor (and the file's size in *size, if not
 * NULL), or a negative errno with e filled (-EINVAL: the file system
 * refuses `extra`, e.g. O_DIRECT). */
int trex_open_input(const char *path, int extra, uint64_t *size, struct trex_err *e);
/* A whole small input file (at most max bytes) into a malloc'd
 * NUL-terminated buffer, opened as trex_open_input does. */
int trex_read_file(const char *path, size_t max, char **out, size_t *len,
                   struct trex_err *e);

/* Runs fn(ctx, i, worker) for i in [0, n) on up to `threads` threads (the
 * caller's among them; worker < threads names the thread, each running
 * one at a time).  Stops taking items at the first non-zero return, which
 * it returns; else 0.  The helper threads are a pool that lives for the
 * process; a call made while the pool is busy (another thread's, or one
 * from inside an item) gets threads of its own. */
typedef int (*trex_par_fn)(void *ctx, size_t i, unsigned worker);
int trex_par_for(unsigned threads, size_t n, trex_par_fn fn, void *ctx);

#ifdef __cplusplus
}
#endif
#endif
