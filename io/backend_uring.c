/* io_uring engine: one ring per reader thread, the stripe's files
 * registered (IOSQE_FIXED_FILE) and, where the memlock limit allows, the
 * slot memory too (read_fixed: no page pinning per request). */
#include "reader_priv.h"

#include <errno.h>
#include <liburing.h>
#include <string.h>

#define CANCEL_TAG UINT64_MAX /* completions of cancel requests are ours */

struct uring_ctx {
    struct io_uring ring;
    unsigned nfds, pending; /* prepared, not yet submitted */
};

static int uring_init(void **out, const struct trex_io_params *p, const char **why)
{
    struct uring_ctx *c = calloc(1, sizeof *c);
    if (!c)
        return -ENOMEM;
    unsigned entries = 1;
    while (entries < 2 * (p->depth ? p->depth : 1))
        entries *= 2; /* room for a cancel per request */
    int r = io_uring_queue_init(entries, &c->ring, 0);
    if (r < 0) {
        /* (ENOMEM: since Linux 6.13 the rings are charged to the user's
         * locked memory, which RLIMIT_MEMLOCK bounds and which every process
         * of the user shares, perf's buffers included) */
        if (why)
            *why = r == -ENOMEM ? "io_uring_setup (its rings count against the locked-memory "
                                  "limit, ulimit -l)"
                                : "io_uring_setup";
        free(c);
        return r;
    }
    r = io_uring_register_files(&c->ring, p->fds, p->nfds);
    if (r < 0) {
        if (why)
            *why = "registering files";
        io_uring_queue_exit(&c->ring);
        free(c);
        return r;
    }
    c->nfds = p->nfds;
    *out = c;
    return 0;
}

static int uring_register_bufs(void *p, const struct iovec *bufs, unsigned n, const char **why)
{
    struct uring_ctx *c = p;
    int r = io_uring_register_buffers(&c->ring, bufs, n);
    if (r < 0 && why)
        *why = r == -ENOMEM ? "registering buffers: ENOMEM (memlock limit)" : "registering buffers";
    return r;
}

static void uring_exit(void *p)
{
    struct uring_ctx *c = p;
    if (!c)
        return;
    io_uring_queue_exit(&c->ring);
    free(c);
}

/* Submit what is prepared; a few tries, then leave the rest for later
 * (the kernel may be short of resources: -EAGAIN, or take none). */
static int flush(struct uring_ctx *c)
{
    for (int tries = 0; c->pending && tries < 4; tries++) {
        int s = io_uring_submit(&c->ring);
        if (s == -EINTR || s == -EAGAIN || s == 0)
            continue;
        if (s < 0)
            return s;
        c->pending -= (unsigned)s < c->pending ? (unsigned)s : c->pending;
    }
    return c->pending ? -EAGAIN : 0;
}

/* Prepared entries stay in the submission ring until submitted, so once
 * prepared a request counts as queued: a flush that fails now is retried
 * at the next submit or reap. */
static int uring_submit(void *p, const struct trex_io_req *r, unsigned n)
{
    struct uring_ctx *c = p;
    unsigned i = 0;
    for (; i < n; i++) {
        if (r[i].file >= c->nfds)
            break;
        struct io_uring_sqe *sqe = io_uring_get_sqe(&c->ring);
        if (!sqe) {
            flush(c);
            if (!(sqe = io_uring_get_sqe(&c->ring)))
                break;
        }
        if (r[i].buf_index >= 0)
            io_uring_prep_read_fixed(sqe, (int)r[i].file, r[i].buf, r[i].len, r[i].off,
                                     r[i].buf_index);
        else
            io_uring_prep_read(sqe, (int)r[i].file, r[i].buf, r[i].len, r[i].off);
        sqe->flags |= IOSQE_FIXED_FILE;
        io_uring_sqe_set_data64(sqe, r[i].tag);
        c->pending++;
    }
    int f = flush(c);
    if (i == 0)
        return f < 0 ? f : (n ? -EBUSY : 0);
    return (int)i;
}

static int uring_reap(void *p, struct trex_io_cqe *out, unsigned min, unsigned max)
{
    struct uring_ctx *c = p;
    unsigned n = 0;
    if (c->pending)
        flush(c); /* what an earlier flush could not submit */
    while (n < max) {
        struct io_uring_cqe *cqe;
        int r = n < min ? io_uring_wait_cqe(&c->ring, &cqe) : io_uring_peek_cqe(&c->ring, &cqe);
        if (r == -EAGAIN)
            break; /* nothing more ready */
        if (r == -EINTR)
            continue;
        if (r < 0)
            return n ? (int)n : r;
        uint64_t tag = io_uring_cqe_get_data64(cqe);
        int32_t res = cqe->res;
        io_uring_cqe_seen(&c->ring, cqe);
        if (tag == CANCEL_TAG)
            continue;
        out[n].tag = tag;
        out[n].res = res;
        n++;
    }
    return (int)n;
}

static int uring_cancel(void *p, uint64_t tag)
{
    struct uring_ctx *c = p;
    struct io_uring_sqe *sqe = io_uring_get_sqe(&c->ring);
    if (!sqe)
        return -EBUSY;
    io_uring_prep_cancel64(sqe, tag, 0);
    io_uring_sqe_set_data64(sqe, CANCEL_TAG);
    c->pending++;
    int f = flush(c);
    return f < 0 ? f : 0;
}

const struct trex_io_ops trex_io_uring_ops = {
    .name = "io_uring",
    .init = uring_init,
    .exit = uring_exit,
    .submit = uring_submit,
    .reap = uring_reap,
    .cancel = uring_cancel,
    .register_bufs = uring_register_bufs,
};
