/* The I/O engines behind the streaming reader: one ops table per backend,
 * one file each (backend_uring.c, backend_aio.c, backend_sync.c).  A
 * test may bring its own table (trex_reader_opts.engine_ops) to inject
 * faults.
 *
 * An engine serves one reader thread (one stripe): it is created for a
 * table of open files and a queue depth, optionally registers the memory
 * reads will land in, takes read requests and hands back completions.  It
 * never prints and never retries: short reads, -EAGAIN and -EINTR come
 * back as they are and the reader resubmits. */
#ifndef TREX_READER_PRIV_H
#define TREX_READER_PRIV_H

#include "io_priv.h"

#include <sys/uio.h>

struct trex_io_req {
    uint64_t tag;        /* returned with the completion */
    unsigned file;       /* index into the engine's file table */
    void *buf;
    uint64_t off;
    uint32_t len;
    int buf_index;       /* registered buffer holding buf, or -1 */
};

struct trex_io_cqe {
    uint64_t tag;
    int32_t res;         /* bytes read, or -errno */
};

struct trex_io_params {
    const int *fds;
    unsigned nfds;
    unsigned depth;              /* most requests in flight */
    const struct iovec *bufs;    /* memory to register (may be NULL) */
    unsigned nbufs;
};

struct trex_io_ops {
    const char *name;
    /* Set up.  *fixed = 1 if reads may name a registered buffer.  An
     * engine the system cannot provide returns -ENOSYS, -EPERM,
     * -EOPNOTSUPP, -EACCES or -EINVAL (the reader then tries the next
     * one: reader.c's unavailable()); *why,
     * if set, says what failed (e.g. "registering buffers: ENOMEM"). */
    int (*init)(void **ctx, const struct trex_io_params *p, int *fixed, const char **why);
    void (*exit)(void *ctx);
    /* Queue n requests; at most depth are ever in flight.  Returns how
     * many were queued, from the front (n, or fewer), or -errno if none. */
    int (*submit)(void *ctx, const struct trex_io_req *reqs, unsigned n);
    /* Wait for at least `min` completions (0: just look), take up to max.
     * Returns how many, or -errno. */
    int (*reap)(void *ctx, struct trex_io_cqe *out, unsigned min, unsigned max);
    /* Ask to cancel the request with this tag: it then completes early
     * with -ECANCELED (or normally, if too late).  NULL if unsupported. */
    int (*cancel)(void *ctx, uint64_t tag);
};

extern const struct trex_io_ops trex_io_uring_ops;
extern const struct trex_io_ops trex_io_aio_ops;
extern const struct trex_io_ops trex_io_sync_ops;

#endif
