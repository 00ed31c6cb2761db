/* bench/ioprobe.c - the smallest io_uring loop that reads a trex store the
 * way the streaming reader does, with one thing varied: how much memory the
 * reads land in.
 *
 * It reads every (step, brick) slot in playback order (step by step, brick
 * by brick, each slot in equal 4096-multiple parts of at most the request
 * size: the reader's split), keeps QD requests in flight on one ring with
 * the files and the buffer registered (read_fixed), and after refilling the
 * queue verifies each completed slot's XXH3 checksum, as the reader does.
 * A slot lands in the next free slot-sized buffer of a region of BUFFERS
 * bytes, used round-robin:
 *   --buffers ring      (K+1) steps of slots, the reader's footprint: a
 *                       buffer is written again K+1 steps later
 *   --buffers min       the fewest buffers that keep QD requests in flight
 *                       (about what fio's iodepth x bs buffers are)
 *   --buffers SIZE      any size
 * Everything else is the same, so the ratio of two footprints is the cost of
 * writing memory that is no longer in any cache, and trex iobench against
 * `--buffers ring` is the reader's own overhead.  See bench/README.md.
 *
 * Not part of trex: a measuring tool for bench/bench_read.sh --probe and
 * bench/bench_footprint.sh. */
#include "cli.h"
#include "trex_io.h"

#include <errno.h>
#include <stdarg.h>
#include <fcntl.h>
#include <liburing.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#ifndef MADV_POPULATE_WRITE
#define MADV_POPULATE_WRITE 23
#endif

static const char usage[] =
    "usage: ioprobe STORE [--qd N] [--request-size SIZE] [--buffers ring|min|SIZE]\n"
    "               [--ring K] [--no-verify] [--runs N]\n"
    "Reads every slot of STORE in playback order with one io_uring (O_DIRECT,\n"
    "fixed files and buffer) into a round-robin set of slot buffers and prints\n"
    "one line per run: MB/s (10^6 bytes of slot data per second), seconds,\n"
    "buffer bytes.  Defaults: --qd 16 --request-size 1m --buffers ring --ring 2\n"
    "--runs 1.  SIZE takes k/m/g suffixes (powers of 1024).\n";

static int die(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("ioprobe: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return 1;
}

struct buf {
    int busy; /* parts in flight, or waiting to be verified */
    uint32_t step, brick, parts_left;
};

int main(int argc, char **argv)
{
    const char *store = NULL, *bufarg = "ring";
    uint32_t qd = 16, ring = 2, runs = 1;
    uint64_t req = 1u << 20, bufsize = 0;
    int verify = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            return 0;
        } else if (!strcmp(a, "--no-verify")) {
            verify = 0;
        } else if (a[0] == '-' && !v) {
            return die("%s needs a value", a);
        } else if (!strcmp(a, "--qd")) {
            if (parse_u32(v, 1, 4096, &qd) < 0)
                return die("--qd: expected 1..4096, got '%s'", v);
            i++;
        } else if (!strcmp(a, "--request-size")) {
            if (parse_size(v, 0, &req) < 0 || !req || req % TREX_ALIGN || req > (1u << 30))
                return die("--request-size: expected a multiple of 4096 up to 1g, got '%s'", v);
            i++;
        } else if (!strcmp(a, "--buffers")) {
            bufarg = v;
            if (strcmp(v, "ring") && strcmp(v, "min") &&
                (parse_size(v, 0, &bufsize) < 0 || !bufsize || bufsize > (1ull << 40)))
                return die("--buffers: expected ring, min or a size, got '%s'", v);
            i++;
        } else if (!strcmp(a, "--ring")) {
            if (parse_u32(v, 1, 255, &ring) < 0)
                return die("--ring: expected 1..255, got '%s'", v);
            i++;
        } else if (!strcmp(a, "--runs")) {
            if (parse_u32(v, 1, 1000, &runs) < 0)
                return die("--runs: expected 1..1000, got '%s'", v);
            i++;
        } else if (a[0] == '-' || store) {
            fputs(usage, stderr);
            return die("unexpected argument '%s'", a);
        } else {
            store = a;
        }
    }
    if (!store) {
        fputs(usage, stderr);
        return 1;
    }
    struct trex_err e = {{0}};
    struct trex_store *s;
    if (trex_store_open(store, &s, &e) < 0)
        return die("%s", e.msg);
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t nsteps = trex_store_manifest(s)->steps, nb = g->nbricks;
    uint64_t slot = g->slot_bytes;
    /* the reader's split: equal parts of at most req, multiples of 4096 */
    uint64_t nparts = (slot + req - 1) / req;
    uint64_t part = (slot / nparts + TREX_ALIGN - 1) / TREX_ALIGN * TREX_ALIGN;
    uint64_t nbuf;
    if (!strcmp(bufarg, "ring"))
        nbuf = (ring + 1) * nb;
    else if (!strcmp(bufarg, "min"))
        nbuf = (qd + nparts - 1) / nparts + 1;
    else
        nbuf = bufsize / slot;
    uint64_t minbuf = (qd + nparts - 1) / nparts + 1;
    if (nbuf < minbuf)
        nbuf = minbuf; /* fewer could not keep qd requests in flight */
    size_t bytes = (size_t)(nbuf * slot + (2u << 20) - 1) & ~(size_t)((2u << 20) - 1);

    /* everything from here is released at `out`, whatever happens */
    int status = 1, ring_up = 0;
    uint32_t nopen = 0;
    unsigned char *mem = NULL;
    struct io_uring r;
    int *fds = malloc(nb * sizeof *fds);
    struct buf *bf = calloc(nbuf, sizeof *bf);
    uint32_t *ready = malloc(nbuf * sizeof *ready);
    if (!fds || !bf || !ready) {
        die("out of memory");
        goto out;
    }
    for (; nopen < nb; nopen++)
        if ((fds[nopen] = open(trex_store_brick_path(s, nopen), O_RDONLY | O_DIRECT)) < 0) {
            die("%s: %s", trex_store_brick_path(s, nopen), strerror(errno));
            goto out;
        }
    /* as the reader's slot memory: 2 MiB-aligned, huge pages where the
     * kernel gives them, faulted in now */
    if (!(mem = trex_alloc_huge(bytes))) {
        die("out of memory for %s buffers", bufarg);
        goto out;
    }
    if (madvise(mem, bytes, MADV_POPULATE_WRITE))
        memset(mem, 0, bytes);

    unsigned entries = 1;
    while (entries < qd)
        entries *= 2;
    int rc = io_uring_queue_init(entries, &r, 0);
    if (rc < 0) {
        die("io_uring_queue_init: %s", strerror(-rc));
        goto out;
    }
    ring_up = 1;
    if ((rc = io_uring_register_files(&r, fds, nb)) < 0) {
        die("registering files: %s", strerror(-rc));
        goto out;
    }
    /* registered as the reader does: buffers of at most 1 GiB (the
     * kernel's limit per buffer), on slot boundaries */
    uint64_t per_iov = (1ull << 30) / slot;
    int fixed = 0;
    rc = -E2BIG; /* a slot over 1 GiB cannot be registered */
    if (per_iov) {
        uint64_t niov = (nbuf + per_iov - 1) / per_iov;
        struct iovec *iov = calloc(niov, sizeof *iov);
        if (!iov) {
            die("out of memory");
            goto out;
        }
        for (uint64_t i = 0; i < niov; i++) {
            iov[i].iov_base = mem + i * per_iov * slot;
            iov[i].iov_len = (i + 1 < niov ? per_iov : nbuf - i * per_iov) * slot;
        }
        fixed = (rc = io_uring_register_buffers(&r, iov, (unsigned)niov)) == 0;
        free(iov);
    }
    if (!fixed)
        fprintf(stderr, "ioprobe: note: registering buffers: %s; reading without them\n",
                strerror(-rc));

    for (uint64_t run = 0; run < runs; run++) {
        for (uint32_t b = 0; b < nb; b++)
            posix_fadvise(fds[b], 0, 0, POSIX_FADV_DONTNEED);
        memset(bf, 0, nbuf * sizeof *bf);
        uint64_t total = (uint64_t)nsteps * nb; /* slots */
        uint64_t next = 0, done = 0, bad = 0, nextbuf = 0;
        uint64_t cur = UINT64_MAX, cur_part = 0; /* the slot being issued */
        unsigned inflight = 0, nready = 0;
        double t0 = trex_now();
        while (done < total) {
            /* fill the queue, slot by slot, parts in order */
            unsigned queued = 0;
            while (inflight < qd) {
                if (cur == UINT64_MAX) {
                    if (next == total || bf[nextbuf].busy)
                        break; /* nothing more, or the next buffer is not free */
                    cur = nextbuf;
                    nextbuf = (nextbuf + 1) % nbuf;
                    bf[cur] = (struct buf){.busy = 1, .step = (uint32_t)(next / nb),
                                           .brick = (uint32_t)(next % nb),
                                           .parts_left = (uint32_t)nparts};
                    cur_part = 0;
                    next++;
                }
                uint64_t off = cur_part * part, len = slot - off < part ? slot - off : part;
                unsigned char *dst = mem + cur * slot + off;
                uint64_t foff = trex_store_payload_offset(s, bf[cur].step) + off;
                struct io_uring_sqe *sqe = io_uring_get_sqe(&r);
                if (fixed)
                    io_uring_prep_read_fixed(sqe, (int)bf[cur].brick, dst, (unsigned)len, foff,
                                             (int)(cur / per_iov));
                else
                    io_uring_prep_read(sqe, (int)bf[cur].brick, dst, (unsigned)len, foff);
                sqe->flags |= IOSQE_FIXED_FILE;
                io_uring_sqe_set_data64(sqe, cur << 32 | len);
                inflight++;
                queued++;
                if (++cur_part == nparts)
                    cur = UINT64_MAX;
            }
            if (queued && (rc = io_uring_submit(&r)) < 0) {
                die("io_uring_submit: %s", strerror(-rc));
                goto out;
            }
            /* verify what completed, after the queue is full again */
            for (unsigned i = 0; i < nready; i++) {
                struct buf *p = &bf[ready[i]];
                if (verify && trex_hash(mem + ready[i] * slot, g->payload_bytes) !=
                                  trex_store_rec(s, p->step, p->brick)->checksum)
                    bad++;
                p->busy = 0;
                done++;
            }
            nready = 0;
            if (!inflight)
                continue;
            struct io_uring_cqe *cqe;
            if ((rc = io_uring_wait_cqe(&r, &cqe)) < 0) {
                die("io_uring_wait_cqe: %s", strerror(-rc));
                goto out;
            }
            unsigned head, n = 0;
            io_uring_for_each_cqe(&r, head, cqe)
            {
                uint64_t d = io_uring_cqe_get_data64(cqe);
                if (cqe->res != (int)(d & 0xffffffffu)) {
                    die("a read returned %d (short reads are not retried here)", cqe->res);
                    goto out;
                }
                struct buf *p = &bf[d >> 32];
                if (--p->parts_left == 0)
                    ready[nready++] = (uint32_t)(d >> 32);
                n++;
            }
            io_uring_cq_advance(&r, n);
            inflight -= n;
        }
        double t = trex_now() - t0;
        if (bad)
            fprintf(stderr, "ioprobe: %llu slots failed their checksum\n",
                    (unsigned long long)bad);
        printf("%.1f MB/s %.6f s, %llu buffers of %llu bytes (%.1f MiB)%s, qd %llu, "
               "parts of %llu\n",
               (double)total * slot / t / 1e6, t, (unsigned long long)nbuf,
               (unsigned long long)slot, nbuf * slot / 1048576.0, fixed ? ", fixed" : ", not fixed",
               (unsigned long long)qd, (unsigned long long)part);
        if (bad)
            goto out;
    }
    status = 0;
out:
    if (ring_up)
        io_uring_queue_exit(&r);
    trex_free_huge(mem, bytes);
    while (nopen > 0)
        close(fds[--nopen]);
    free(fds);
    free(bf);
    free(ready);
    trex_store_close(s);
    return status;
}
