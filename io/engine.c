/* The reader's I/O engines: the table (io_uring, libaio, pread, in the
 * order of fallback), a stripe's files (O_DIRECT unless the file system
 * refuses it), and the engine a stripe ends up with. */
#include "reader_priv.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

static const char *const engine_names[TREX_ENGINE_COUNT] = {"io_uring", "libaio", "pread"};
static const struct trex_io_ops *const engine_ops[TREX_ENGINE_COUNT] = {
    &trex_io_uring_ops, &trex_io_aio_ops, &trex_io_sync_ops};

const char *trex_engine_name(enum trex_engine e)
{
    return (unsigned)e < TREX_ENGINE_COUNT ? engine_names[e] : "?";
}

int trex_engine_parse(const char *s, enum trex_engine *out)
{
    static const struct {
        const char *n;
        enum trex_engine e;
    } t[] = {{"io_uring", TREX_ENGINE_URING}, {"uring", TREX_ENGINE_URING},
             {"libaio", TREX_ENGINE_AIO},     {"aio", TREX_ENGINE_AIO},
             {"pread", TREX_ENGINE_PREAD},    {"sync", TREX_ENGINE_PREAD},
             {"psync", TREX_ENGINE_PREAD}};
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
        if (!strcmp(s, t[i].n)) {
            *out = t[i].e;
            return 0;
        }
    return -EINVAL;
}

/* The errors with which an engine's init says "not here" (the next one is
 * tried); reader_priv.h lists them for the engines. */
static int unavailable(int err)
{
    return err == -ENOSYS || err == -EPERM || err == -EOPNOTSUPP || err == -EACCES ||
           err == -EINVAL;
}

int rd_open_files(struct trex_reader *r, struct stripe *sp, int direct,
                             struct trex_err *e)
{
    for (uint32_t i = 0; i < sp->nb; i++) {
        uint32_t b = i * r->nstripes + sp->idx;
        const char *p = trex_store_brick_path(r->s, b);
        int fd = trex_open_input(p, direct ? O_DIRECT : 0, NULL, e);
        if (fd < 0) {
            if (direct && fd == -EINVAL)
                return 1; /* no O_DIRECT here */
            return fd;
        }
        sp->fds[i] = fd;
    }
    if (direct && sp->nb) {
        /* Some file systems accept O_DIRECT at open and refuse the read. */
        void *probe;
        if (posix_memalign(&probe, TREX_ALIGN, TREX_ALIGN) != 0)
            return trex_err_set(e, -ENOMEM, "out of memory");
        ssize_t got = pread(sp->fds[0], probe, TREX_ALIGN, 0);
        int err = got < 0 ? errno : 0;
        free(probe);
        if (got < 0 && err == EINVAL)
            return 1;
    }
    return 0;
}

void rd_close_files(struct stripe *sp)
{
    for (uint32_t i = 0; i < sp->nb; i++)
        if (sp->fds[i] >= 0) {
            close(sp->fds[i]);
            sp->fds[i] = -1;
        }
}

/* The stripe's files, with O_DIRECT unless refused (then said once). */
int rd_files_open(struct trex_reader *r, struct stripe *sp, struct trex_err *e)
{
    /* files, with O_DIRECT unless refused */
    sp->direct = !r->o.buffered;
    int o = rd_open_files(r, sp, sp->direct, e);
    if (o < 0)
        return o;
    if (o == 1) {
        rd_close_files(sp);
        sp->direct = 0;
        rd_note(r, "%s: the file system refuses O_DIRECT; reading through the page cache",
                 trex_store_brick_path(r->s, sp->idx));
        if ((o = rd_open_files(r, sp, 0, e)) < 0)
            return o;
    }
    return 0;
}

/* The stripe's engine: the one asked for, falling back down the chain
 * while an engine says it is unavailable here. */
int rd_engine_init(struct trex_reader *r, struct stripe *sp, struct trex_err *e)
{
    /* the slot memory is registered later, once it is faulted in
     * (rd_try_register), by engines that can (register_bufs) */
    struct trex_io_params prm = {.fds = sp->fds, .nfds = sp->nb, .depth = sp->depth};
    if (r->o.engine_ops) {
        const char *why = NULL;
        sp->ops = r->o.engine_ops;
        int rc = sp->ops->init(&sp->eng, &prm, &why);
        if (rc < 0)
            return trex_err_set(e, rc, "%s engine: %s", sp->ops->name, strerror(-rc));
        sp->want_fixed = sp->niov && sp->ops->register_bufs;
        return 0;
    }
    for (int k = r->o.engine; k < TREX_ENGINE_COUNT; k++) {
        const char *why = NULL;
        int rc = engine_ops[k]->init(&sp->eng, &prm, &why);
        if (rc == 0) {
            sp->ops = engine_ops[k];
            if (k != (int)r->o.engine)
                r->engine = (enum trex_engine)k;
            sp->want_fixed = sp->niov && sp->ops->register_bufs;
            return 0;
        }
        sp->eng = NULL;
        /* io_uring out of locked memory (its rings): libaio needs none */
        int nolock = k == TREX_ENGINE_URING && rc == -ENOMEM && why;
        if ((!unavailable(rc) && !nolock) || k == TREX_ENGINE_PREAD)
            return trex_err_set(e, rc, "%s: %s%s%s", engine_names[k], why ? why : "",
                                why ? ": " : "", strerror(-rc));
        rd_note(r, "%s is unavailable (%s%s%s); using %s", engine_names[k], why ? why : "",
                 why ? ": " : "", strerror(-rc), engine_names[k + 1]);
    }
    return trex_err_set(e, -ENOSYS, "no I/O engine");
}
