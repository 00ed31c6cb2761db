#include "store_cli.h"
#include "trex_convert.h"

#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void write_opts_init(struct write_opts *w, unsigned bits)
{
    memset(w, 0, sizeof *w);
    w->ghost = 1;
    w->bits = bits;
    w->threads = cli_default_threads();
}

void write_opts_free(struct write_opts *w)
{
    for (int i = 0; i < w->nstripes; i++)
        free(w->stripe[i]);
    w->nstripes = 0;
}

int write_opts_parse(struct write_opts *w, int c, const char *arg)
{
    uint32_t v;
    switch (c) {
    case OPT_OUT:
        w->out = arg;
        return cli_path_arg("-o", arg) < 0 ? -1 : 1;
    case OPT_BRICK:
        if (parse_u32(arg, 1, 4096, &v) < 0) {
            cli_error("--brick: expected an edge of 1..4096 voxels, got '%s'", arg);
            return -1;
        }
        w->brick = v;
        return 1;
    case OPT_GHOST:
        if (parse_u32(arg, 0, 16, &v) < 0) {
            cli_error("--ghost: expected 0..16, got '%s'", arg);
            return -1;
        }
        w->ghost = v;
        return 1;
    case OPT_BITS:
        if (parse_u32(arg, 8, 16, &v) < 0 || (v != 8 && v != 12 && v != 16)) {
            cli_error("--bits: expected 8, 12 or 16, got '%s'", arg);
            return -1;
        }
        w->bits = v;
        return 1;
    case OPT_STRIPES: {
        write_opts_free(w);
        int n = split_list(arg, w->stripe, TREX_MAX_STRIPES);
        if (n <= 0) {
            cli_error("--stripes: expected DIR[,DIR...] (at most %d), got '%s'",
                      TREX_MAX_STRIPES, arg);
            return -1;
        }
        w->nstripes = n;
        return 1;
    }
    case OPT_THREADS:
        if (parse_u32(arg, 1, 256, &v) < 0) {
            cli_error("--threads: expected 1..256, got '%s'", arg);
            return -1;
        }
        w->threads = v;
        return 1;
    case OPT_FORCE:
        w->force = 1;
        return 1;
    default:
        return 0;
    }
}

void write_opts_to_params(const struct write_opts *w, struct trex_store_params *p)
{
    p->brick = w->brick;
    p->ghost = w->ghost;
    p->bits = w->bits;
    p->force = w->force;
    p->nstripes = (uint32_t)w->nstripes;
    for (int i = 0; i < w->nstripes; i++)
        p->stripe[i] = w->stripe[i];
}

void print_write_summary(const char *what, const struct trex_geom *g, uint32_t steps,
                         const struct trex_qstats *st, uint64_t bytes, uint64_t all_nan_steps,
                         double seconds)
{
    printf("%s: %u x %u x %u x %u steps, %u bits, %u bricks of %u x %u x %u (+%u ghost)\n", what,
           g->dims[0], g->dims[1], g->dims[2], steps, g->bits, g->nbricks, g->brick[0],
           g->brick[1], g->brick[2], g->ghost);
    printf("  special values: nan %" PRIu64 ", +inf %" PRIu64 ", -inf %" PRIu64
           ", below range %" PRIu64 ", above range %" PRIu64 ", non-positive (log) %" PRIu64
           "; all-NaN steps %" PRIu64 "\n",
           st->nan, st->pinf, st->ninf, st->below, st->above, st->nonpos, all_nan_steps);
    printf("  wrote %.1f MB in %.2f s (%.1f MB/s)\n", bytes / 1e6, seconds,
           seconds > 0 ? bytes / 1e6 / seconds : 0.0);
}

void note_buffered(const struct trex_writer *w, const char *out)
{
    if (!trex_writer_direct(w))
        fprintf(stderr, "trex: note: %s: the file system does not support direct I/O; "
                        "writing through the page cache\n", out);
}

/* The steps whose voxels have special values (missing, +-Inf, clamped),
 * for the summary: the first PER_STEP_MAX of them in full. */
#define PER_STEP_MAX 32
struct per_step {
    uint32_t n, more;
    uint32_t step[PER_STEP_MAX];
    struct trex_qstats st[PER_STEP_MAX];
};

static void step_done(void *ctx, uint32_t step, const struct trex_qstats *st)
{
    struct per_step *ps = ctx;
    if (!(st->nan || st->pinf || st->ninf || st->below || st->above || st->nonpos))
        return;
    if (ps->n == PER_STEP_MAX) {
        ps->more++;
        return;
    }
    ps->step[ps->n] = step;
    ps->st[ps->n++] = *st;
}

int write_steps(struct trex_source *src, struct trex_writer *w, const struct trex_qmap *map,
                const struct write_opts *wo, const char *bar, double t0,
                uint64_t *all_nan_steps)
{
    struct progress pr;
    struct per_step ps = {0};
    struct trex_convert co = {.threads = wo->threads, .cancel = &cli_interrupted,
                              .progress = progress_cb, .progress_ctx = &pr,
                              .step_done = step_done, .step_ctx = &ps};
    struct trex_qstats st;
    struct trex_err e;
    uint64_t all_nan;
    if (wo->quiet)
        co.progress = NULL;
    else
        progress_init(&pr, bar);
    int r = trex_convert_steps(src, w, map, &co, &st, &all_nan, &e);
    if (!wo->quiet)
        progress_done(&pr);
    if (r == -EINTR || cli_interrupted) {
        cli_error("%s: interrupted; nothing was written", wo->out);
        return -1;
    }
    if (r < 0) {
        cli_error("%s%s%s", r == -ENOMEM ? wo->out : "", r == -ENOMEM ? ": " : "", e.msg);
        return -1;
    }
    trex_writer_set_stats(w, &st);
    if (trex_writer_commit(w, &e) < 0) {
        cli_error("%s", e.msg);
        return -1;
    }
    if (!wo->quiet) {
        print_write_summary(wo->out, trex_writer_geom(w), trex_source_steps(src), &st,
                            trex_writer_bytes(w), all_nan, trex_now() - t0);
        for (uint32_t i = 0; i < ps.n; i++)
            printf("  step %u: missing %" PRIu64 ", +inf %" PRIu64 ", -inf %" PRIu64
                   ", below range %" PRIu64 ", above range %" PRIu64 ", non-positive %" PRIu64
                   " of %" PRIu64 " voxels\n",
                   ps.step[i], ps.st[i].nan, ps.st[i].pinf, ps.st[i].ninf, ps.st[i].below,
                   ps.st[i].above, ps.st[i].nonpos, ps.st[i].voxels);
        if (ps.more)
            printf("  ... and %u more steps with special values\n", ps.more);
    }
    if (all_nan_steps)
        *all_nan_steps = all_nan;
    return 0;
}
