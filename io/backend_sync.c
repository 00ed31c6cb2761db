/* pread engine: each request is read at submit, synchronously, and its
 * completion waits in a small queue for reap.  The fallback that always
 * works, buffered or with O_DIRECT. */
#include "reader_priv.h"

#include <errno.h>
#include <string.h>

struct sync_ctx {
    const int *fds;
    unsigned nfds, depth, head, count;
    struct trex_io_cqe *q;
};

static int sync_init(void **out, const struct trex_io_params *p, const char **why)
{
    (void)why;
    struct sync_ctx *c = calloc(1, sizeof *c);
    if (!c || !(c->q = calloc(p->depth ? p->depth : 1, sizeof *c->q))) {
        free(c);
        return -ENOMEM;
    }
    c->fds = p->fds;
    c->nfds = p->nfds;
    c->depth = p->depth ? p->depth : 1;
    *out = c;
    return 0;
}

static void sync_exit(void *p)
{
    struct sync_ctx *c = p;
    if (c)
        free(c->q);
    free(c);
}

static int sync_submit(void *p, const struct trex_io_req *r, unsigned n)
{
    struct sync_ctx *c = p;
    for (unsigned i = 0; i < n; i++) {
        if (c->count == c->depth || r[i].file >= c->nfds)
            return i ? (int)i : -EINVAL;
        ssize_t got = pread(c->fds[r[i].file], r[i].buf, r[i].len, (off_t)r[i].off);
        struct trex_io_cqe *q = &c->q[(c->head + c->count++) % c->depth];
        q->tag = r[i].tag;
        q->res = got < 0 ? -errno : (int32_t)got;
    }
    return (int)n;
}

static int sync_reap(void *p, struct trex_io_cqe *out, unsigned min, unsigned max)
{
    struct sync_ctx *c = p;
    (void)min; /* everything submitted has completed */
    unsigned n = 0;
    while (n < max && c->count) {
        out[n++] = c->q[c->head];
        c->head = (c->head + 1) % c->depth;
        c->count--;
    }
    return (int)n;
}

const struct trex_io_ops trex_io_sync_ops = {
    .name = "pread",
    .init = sync_init,
    .exit = sync_exit,
    .submit = sync_submit,
    .reap = sync_reap,
    .cancel = NULL,
};
