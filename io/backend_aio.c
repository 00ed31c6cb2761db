/* Linux native AIO engine (libaio).  Truly asynchronous only with
 * O_DIRECT; buffered files work but each submit may block. */
#include "reader_priv.h"

#include <errno.h>
#include <libaio.h>
#include <string.h>

struct aio_ctx {
    io_context_t io;
    const int *fds;
    unsigned nfds, depth;
    struct iocb *cbs;
    struct iocb **free_cbs;
    unsigned nfree;
    struct io_event *ev;
};

static int aio_init(void **out, const struct trex_io_params *p, const char **why)
{
    struct aio_ctx *c = calloc(1, sizeof *c);
    if (!c)
        return -ENOMEM;
    c->depth = p->depth ? p->depth : 1;
    c->fds = p->fds;
    c->nfds = p->nfds;
    c->cbs = calloc(c->depth, sizeof *c->cbs);
    c->free_cbs = calloc(c->depth, sizeof *c->free_cbs);
    c->ev = calloc(c->depth, sizeof *c->ev);
    if (!c->cbs || !c->free_cbs || !c->ev) {
        free(c->cbs);
        free(c->free_cbs);
        free(c->ev);
        free(c);
        return -ENOMEM;
    }
    int r = io_setup((int)c->depth, &c->io); /* returns -errno */
    if (r < 0) {
        if (why)
            *why = "io_setup";
        free(c->cbs);
        free(c->free_cbs);
        free(c->ev);
        free(c);
        return r;
    }
    for (unsigned i = 0; i < c->depth; i++)
        c->free_cbs[c->nfree++] = &c->cbs[i];
    *out = c;
    return 0;
}

static void aio_exit(void *p)
{
    struct aio_ctx *c = p;
    if (!c)
        return;
    io_destroy(c->io);
    free(c->cbs);
    free(c->free_cbs);
    free(c->ev);
    free(c);
}

static int aio_submit(void *p, const struct trex_io_req *r, unsigned n)
{
    struct aio_ctx *c = p;
    struct iocb *list[64];
    unsigned done = 0;
    while (done < n) {
        unsigned k = 0;
        while (k < 64 && done + k < n && c->nfree && r[done + k].file < c->nfds) {
            const struct trex_io_req *q = &r[done + k];
            struct iocb *cb = c->free_cbs[--c->nfree];
            io_prep_pread(cb, c->fds[q->file], q->buf, q->len, (long long)q->off);
            cb->data = (void *)(uintptr_t)q->tag;
            list[k++] = cb;
        }
        if (k == 0)
            break; /* out of control blocks, or a bad file index */
        unsigned sent = 0;
        int err = 0;
        while (sent < k) {
            int s = io_submit(c->io, (long)(k - sent), list + sent);
            if (s == -EINTR || s == -EAGAIN)
                continue;
            if (s <= 0) {
                err = s < 0 ? s : -EIO;
                break;
            }
            sent += (unsigned)s;
        }
        for (unsigned i = sent; i < k; i++)
            c->free_cbs[c->nfree++] = list[i]; /* not queued: give back */
        done += sent;
        if (err)
            return done ? (int)done : err;
    }
    return done ? (int)done : (n ? -EINVAL : 0);
}

static int aio_reap(void *p, struct trex_io_cqe *out, unsigned min, unsigned max)
{
    struct aio_ctx *c = p;
    if (max > c->depth)
        max = c->depth;
    int n;
    do
        n = io_getevents(c->io, (long)min, (long)max, c->ev, NULL);
    while (n == -EINTR);
    if (n < 0)
        return n;
    for (int i = 0; i < n; i++) {
        struct iocb *cb = c->ev[i].obj;
        out[i].tag = (uint64_t)(uintptr_t)cb->data;
        long res = (long)c->ev[i].res;
        out[i].res = (int32_t)res;
        c->free_cbs[c->nfree++] = cb;
    }
    return n;
}

const struct trex_io_ops trex_io_aio_ops = {
    .name = "libaio",
    .init = aio_init,
    .exit = aio_exit,
    .submit = aio_submit,
    .reap = aio_reap,
    .cancel = NULL,
};
