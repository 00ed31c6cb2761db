/* trex verify: read every payload and check it against the index. */
#include "cli.h"
#include "commands.h"

#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: trex verify STORE [--threads N] [--quiet]\n"
    "\n"
    "Opens the store (which checks manifest, index and every brick header),\n"
    "then reads every (step, brick) payload and compares its XXH3 checksum with\n"
    "the index, and that it holds no code above the store's bit depth (a 12-bit\n"
    "store's 16-bit words could; other commands read such codes as the largest\n"
    "one).  Each bad payload is named as 'step T brick B (FILE)'.  Exits 0 when\n"
    "all are intact, 1 otherwise.\n";

struct vctx {
    struct trex_store *s;
    uint32_t steps, nbricks;
    void **buf;
    uint64_t bad;
    uint32_t qmax;
    int quiet;
};

static int verify_one(void *p, size_t i, unsigned worker)
{
    struct vctx *v = p;
    uint32_t b = (uint32_t)(i % v->nbricks), t = (uint32_t)(i / v->nbricks);
    if (cli_interrupted)
        return -1;
    struct trex_err e;
    int r = trex_store_read(v->s, t, b, v->buf[worker], 1, &e);
    const struct trex_geom *g = trex_store_geom(v->s);
    uint64_t above = r < 0 ? 0
                           : trex_codes_above(v->buf[worker], g->payload_bytes / g->vbytes,
                                              g->vbytes, v->qmax);
    if (above) {
        __atomic_add_fetch(&v->bad, 1, __ATOMIC_RELAXED);
        fprintf(stderr,
                "trex: step %u brick %u (%s): %llu codes above %u, the largest a %u-bit store "
                "holds (they are read as %u)\n",
                t, b, trex_store_brick_path(v->s, b), (unsigned long long)above, v->qmax,
                g->bits, v->qmax);
    }
    if (r < 0) {
        __atomic_add_fetch(&v->bad, 1, __ATOMIC_RELAXED);
        if (r == -EBADMSG)
            fprintf(stderr, "trex: step %u brick %u (%s): checksum mismatch\n", t, b,
                    trex_store_brick_path(v->s, b));
        else
            fprintf(stderr, "trex: %s\n", e.msg);
    }
    return 0;
}

/* -1: go on; else the exit status.  The store is argv[optind]. */
static int verify_parse(int argc, char **argv, unsigned *threads, int *quiet)
{
    static const struct option opts[] = {{"threads", required_argument, NULL, 't'},
                                         {"quiet", no_argument, NULL, 'q'},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    *threads = cli_default_threads();
    *quiet = 0;
    int c;
    uint32_t n;
    while ((c = getopt_long(argc, argv, "hq", opts, NULL)) != -1) {
        switch (c) {
        case 't':
            if (parse_u32(optarg, 1, 256, &n) < 0)
                return cli_error("--threads: expected 1..256, got '%s'", optarg);
            *threads = n;
            break;
        case 'q':
            *quiet = 1;
            break;
        case 'h':
            fputs(usage_text, stdout);
            return 0;
        default:
            fputs(usage_text, stderr);
            return 2;
        }
    }
    if (optind + 1 != argc) {
        fputs(usage_text, stderr);
        return 2;
    }
    return -1;
}

/* One payload buffer per thread. */
static int vctx_buffers(struct vctx *v, unsigned threads, uint64_t bytes)
{
    v->buf = calloc(threads, sizeof *v->buf);
    for (unsigned i = 0; v->buf && i < threads; i++)
        if (!(v->buf[i] = malloc(bytes))) {
            for (unsigned k = 0; k < i; k++)
                free(v->buf[k]);
            free(v->buf);
            v->buf = NULL;
        }
    return v->buf ? 0 : -1;
}

int cmd_verify(int argc, char **argv)
{
    unsigned threads;
    int quiet, rc = verify_parse(argc, argv, &threads, &quiet);
    if (rc >= 0)
        return rc;
    const char *dir = argv[optind];
    struct trex_err e;
    struct vctx v = {.quiet = quiet};
    if (trex_store_open(dir, &v.s, &e) < 0)
        return cli_error("%s", e.msg);
    const struct trex_geom *g = trex_store_geom(v.s);
    v.steps = trex_store_manifest(v.s)->steps;
    v.nbricks = g->nbricks;
    v.qmax = trex_store_manifest(v.s)->map.qmax;
    if (vctx_buffers(&v, threads, g->payload_bytes) < 0) {
        trex_store_close(v.s);
        return cli_error("%s: out of memory", dir);
    }
    cli_catch_signals();
    double t0 = trex_now();
    trex_par_for(threads, (size_t)v.steps * v.nbricks, verify_one, &v);
    double dt = trex_now() - t0;
    uint64_t total = (uint64_t)v.steps * v.nbricks;
    rc = 0;
    if (cli_interrupted)
        rc = cli_error("%s: interrupted; verification incomplete", dir);
    else if (v.bad)
        rc = cli_error("%s: %llu of %llu payloads are bad", dir, (unsigned long long)v.bad,
                       (unsigned long long)total);
    else if (!quiet)
        printf("%s: all %llu payloads intact (%u steps x %u bricks, %.1f MB in %.2f s)\n", dir,
               (unsigned long long)total, v.steps, v.nbricks,
               total * (double)g->payload_bytes / 1e6, dt);
    for (unsigned i = 0; i < threads; i++)
        free(v.buf[i]);
    free(v.buf);
    trex_store_close(v.s);
    return rc;
}
