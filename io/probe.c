/* What the system says about a store's files: their pages in the page
 * cache (dropped, or counted with mincore) and the block device under
 * them (/sys/dev/block/MAJ:MIN/stat).  For benchmarks (trex iobench), so
 * that a read is known to come from the device. */
#include "io_priv.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>

/* Drops the cached pages of every brick file; returns 0 or -errno with
 * the file named in e. */
int trex_store_drop_cache(struct trex_store *s, struct trex_err *e)
{
    uint32_t nbricks = trex_store_geom(s)->nbricks;
    for (uint32_t b = 0; b < nbricks; b++) {
        const char *p = trex_store_brick_path(s, b);
        int fd = open(p, O_RDONLY | O_CLOEXEC);
        if (fd < 0)
            return trex_err_set(e, -errno, "%s: cannot open: %s", p, strerror(errno));
        int r = posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED);
        close(fd);
        if (r)
            return trex_err_set(e, -r, "%s: cannot drop its page cache: %s", p, strerror(r));
    }
    return 0;
}

/* Percent of the brick files' pages in the page cache (mincore), or -1. */
double trex_store_resident(struct trex_store *s)
{
    long pg = sysconf(_SC_PAGESIZE);
    uint64_t pages = 0, in = 0;
    if (pg <= 0)
        return -1;
    uint32_t nbricks = trex_store_geom(s)->nbricks;
    for (uint32_t b = 0; b < nbricks; b++) {
        int fd = open(trex_store_brick_path(s, b), O_RDONLY | O_CLOEXEC);
        struct stat st;
        if (fd < 0)
            return -1;
        /* mincore reports every page resident for a file the caller
         * neither owns nor may write: no answer is better than that */
        if (fstat(fd, &st) < 0 || st.st_size <= 0 ||
            (st.st_uid != geteuid() && access(trex_store_brick_path(s, b), W_OK) < 0)) {
            close(fd);
            return -1;
        }
        size_t len = (size_t)st.st_size, np = (len + (size_t)pg - 1) / (size_t)pg;
        void *m = mmap(NULL, len, PROT_READ, MAP_SHARED, fd, 0);
        close(fd);
        if (m == MAP_FAILED)
            return -1;
        unsigned char *vec = malloc(np);
        int ok = vec && mincore(m, len, vec) == 0;
        for (size_t i = 0; ok && i < np; i++)
            in += vec[i] & 1;
        pages += np;
        free(vec);
        munmap(m, len);
        if (!ok)
            return -1;
    }
    return pages ? 100.0 * (double)in / (double)pages : 0;
}

/* /sys/dev/block/MAJ:MIN/stat of the device holding brick 0 (malloc'd),
 * or NULL (not a block device: tmpfs, overlay, ...). */
char *trex_store_devstat_path(const struct trex_store *s)
{
    struct stat st;
    if (stat(trex_store_brick_path(s, 0), &st) < 0 || major(st.st_dev) == 0)
        return NULL;
    char *p = malloc(64);
    if (!p)
        return NULL;
    snprintf(p, 64, "/sys/dev/block/%u:%u/stat", major(st.st_dev), minor(st.st_dev));
    if (access(p, R_OK) < 0) {
        free(p);
        return NULL;
    }
    return p;
}

void trex_devstat_read(const char *path, struct trex_devstat *d)
{
    d->ok = 0;
    FILE *f = path ? fopen(path, "r") : NULL;
    if (!f)
        return;
    unsigned long long ios, merges, sectors, ticks;
    d->ok = fscanf(f, "%llu %llu %llu %llu", &ios, &merges, &sectors, &ticks) == 4;
    fclose(f);
    d->ios = ios;
    d->sectors = sectors;
    d->ticks = ticks;
}

