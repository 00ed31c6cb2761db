/* trex gen: synthetic datasets written straight into a brick store, brick
 * by brick (memory: one stored brick of codes and one row of doubles per
 * thread, plus rt's interface height map of X*Y doubles). */
#include "commands.h"
#include "fields.h"
#include "store_cli.h"

#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: trex gen KIND -o STORE [--dims NxNxN|N] [--steps T] [--bits 8|12|16]\n"
    "                [--brick N] [--ghost G] [--stripes DIR,DIR,...] [--seed S]\n"
    "                [--threads N] [--force]\n"
    "\n"
    "Writes a deterministic synthetic time series into a new brick store.\n"
    "KIND is one of:\n"
    "  rt       Rayleigh-Taylor-like mixing layer (the demo dataset); density in\n"
    "           [1, 3], heavy over light, fingers growing with time.\n"
    "           Defaults: --dims 256 --steps 8.\n"
    "  box      constant density 1 everywhere.\n"
    "  ramp     x / (X - 1), linear in x.\n"
    "  shell    1 inside a spherical shell of radius 0.6 + 0.2 t (t = step/(T-1)),\n"
    "           half-thickness 0.05, in units of half the smallest dimension.\n"
    "  extreme  NaN, +Inf, -Inf, a constant region, denormals and values over\n"
    "           1e-30 .. 1e30 (log map); step 3 is all NaN.\n"
    "           Defaults for box, ramp, shell, extreme: --dims 128 --steps 4.\n"
    "\n"
    "  -o, --output STORE   the store directory to create\n"
    "  --bits B             8 (default), 12 or 16 bits per voxel\n"
    "  --brick N            brick edge in voxels (default 128, clipped to dims)\n"
    "  --ghost G            ghost voxels on each side (default 1)\n"
    "  --stripes D1,D2,...  spread brick files round-robin over these directories\n"
    "  --seed S             seed of the random modes (default 1)\n"
    "  --threads N          worker threads (default: online CPUs)\n"
    "  --force              replace an existing store\n";

/* Work is (step, brick) pairs; with fewer bricks than threads several
 * steps are made at once, each with its own field state. */
#define MAX_BATCH 64
struct gen_ctx {
    struct field f;               /* the series; template of fs[] */
    struct field fs[MAX_BATCH];   /* steps batch .. batch + nbatch - 1 */
    uint32_t nbatch;
    struct trex_writer *w;
    const struct trex_geom *g;
    const struct trex_qmap *map;
    double **row;
    struct trex_qstats *stats; /* per worker */
    struct trex_err *err;      /* per worker */
    uint64_t all_nan_steps;
};

static int gen_brick(void *p, size_t item, unsigned worker)
{
    struct gen_ctx *c = p;
    size_t b = item % c->g->nbricks;
    const struct field *f = &c->fs[item / c->g->nbricks];
    if (cli_interrupted)
        return -EINTR;
    const struct trex_geom *g = c->g;
    uint32_t lo[3], hi[3], gh = g->ghost;
    trex_geom_brick_box(g, (uint32_t)b, lo, hi);
    size_t vb = g->vbytes, sx = g->sdims[0];
    unsigned char *out = trex_writer_buffer(c->w);
    if (!out)
        return trex_writer_error(c->w, &c->err[worker]), -EIO;
    double *row = c->row[worker];
    struct trex_qstats in = {0}, junk = {0};
    uint32_t nin = hi[0] - lo[0];
    for (uint32_t z = 0; z < g->sdims[2]; z++) {
        uint32_t k = trex_geom_source(lo[2], gh, z, g->dims[2]);
        int zin = z >= gh && z < gh + (hi[2] - lo[2]);
        for (uint32_t y = 0; y < g->sdims[1]; y++) {
            uint32_t j = trex_geom_source(lo[1], gh, y, g->dims[1]);
            int yin = y >= gh && y < gh + (hi[1] - lo[1]);
            for (uint32_t x = 0; x < sx; x++)
                row[x] = field_value(f, trex_geom_source(lo[0], gh, x, g->dims[0]), j, k);
            unsigned char *o = out + ((size_t)z * g->sdims[1] + y) * sx * vb;
            if (zin && yin) {
                trex_quantize(c->map, TREX_DT_F64, 0, row, o, gh, &junk);
                trex_quantize(c->map, TREX_DT_F64, 0, row + gh, o + gh * vb, nin, &in);
                trex_quantize(c->map, TREX_DT_F64, 0, row + gh + nin, o + (gh + nin) * vb,
                              sx - gh - nin, &junk);
            } else {
                trex_quantize(c->map, TREX_DT_F64, 0, row, o, sx, &junk);
            }
        }
    }
    trex_qstats_add(&c->stats[worker], &in);
    uint64_t inf = in.pinf + in.ninf;
    return trex_writer_submit(c->w, f->step, (uint32_t)b, out,
                           in.nan > UINT32_MAX ? UINT32_MAX : (uint32_t)in.nan,
                           inf > UINT32_MAX ? UINT32_MAX : (uint32_t)inf, &c->err[worker]) < 0
               ? -EIO
               : 0;
}

int cmd_gen(int argc, char **argv)
{
    static const struct option opts[] = {WRITE_LONG_OPTS,
                                         {"dims", required_argument, NULL, 'd'},
                                         {"steps", required_argument, NULL, 's'},
                                         {"seed", required_argument, NULL, 'S'},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    struct write_opts wo;
    write_opts_init(&wo, 8);
    uint32_t dims[3] = {0}, steps = 0;
    uint64_t seed = 1;
    int c, rc = 1;
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        int h = write_opts_parse(&wo, c, optarg);
        if (h < 0)
            goto out;
        if (h)
            continue;
        switch (c) {
        case 'd':
            if (parse_dims(optarg, dims) < 0) {
                cli_error("--dims: expected N or NxNxN, got '%s'", optarg);
                goto out;
            }
            break;
        case 's':
            if (parse_u32(optarg, 1, TREX_MAX_STEPS, &steps) < 0) {
                cli_error("--steps: expected 1..%u, got '%s'", TREX_MAX_STEPS, optarg);
                goto out;
            }
            break;
        case 'S':
            if (parse_u64(optarg, &seed) < 0) {
                cli_error("--seed: expected an unsigned integer, got '%s'", optarg);
                goto out;
            }
            break;
        case 'h':
            fputs(usage_text, stdout);
            rc = 0;
            goto out;
        default:
            fputs(usage_text, stderr);
            rc = 2;
            goto out;
        }
    }
    if (optind + 1 != argc || !wo.out) {
        fputs(usage_text, stderr);
        rc = 2;
        goto out;
    }
    struct gen_ctx g = {0};
    if (field_parse_kind(argv[optind], &g.f.kind) < 0) {
        cli_error("'%s' is not a kind of dataset (rt, box, ramp, shell, extreme)", argv[optind]);
        goto out;
    }
    if (!dims[0]) {
        uint32_t n = g.f.kind == FIELD_RT ? 256 : 128;
        dims[0] = dims[1] = dims[2] = n;
    }
    if (!steps)
        steps = g.f.kind == FIELD_RT ? 8 : 4;
    memcpy(g.f.dims, dims, sizeof dims);
    g.f.steps = steps;
    g.f.seed = seed;

    struct trex_store_params p = {0};
    write_opts_to_params(&wo, &p);
    memcpy(p.dims, dims, sizeof dims);
    p.steps = steps;
    for (int a = 0; a < 3; a++)
        p.spacing[a] = 1;
    struct trex_qmap map;
    field_map(g.f.kind, wo.bits, &map);
    p.map = map;
    char source[128];
    snprintf(source, sizeof source, "trex gen %s seed %llu", field_kind_name(g.f.kind),
             (unsigned long long)seed);
    p.source = source;

    struct trex_err e;
    cli_catch_signals();
    if (trex_writer_create(wo.out, &p, &g.w, &e) < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    note_buffered(g.w, wo.out);
    g.g = trex_writer_geom(g.w);
    g.map = &map;
    unsigned nt = wo.threads;
    g.row = calloc(nt, sizeof *g.row);
    g.stats = calloc(nt, sizeof *g.stats);
    g.err = calloc(nt, sizeof *g.err);
    int ok = g.row && g.stats && g.err;
    for (unsigned i = 0; ok && i < nt; i++)
        ok = (g.row[i] = malloc(sizeof(double) * g.g->sdims[0])) != NULL;
    if (!ok) {
        cli_error("%s: out of memory", wo.out);
        goto done;
    }
    struct progress pr;
    progress_init(&pr, "gen");
    double t0 = trex_now();
    int r = 0;
    uint32_t batch = g.g->nbricks >= nt ? 1 : (nt + g.g->nbricks - 1) / g.g->nbricks;
    if (batch > MAX_BATCH)
        batch = MAX_BATCH;
    for (uint32_t i = 0; i < batch; i++)
        g.fs[i] = g.f;
    for (uint32_t t = 0; t < steps && !r; t += batch) {
        g.nbatch = steps - t < batch ? steps - t : batch;
        for (uint32_t i = 0; i < g.nbatch; i++)
            if (field_begin_step(&g.fs[i], t + i, nt) < 0) {
                cli_error("%s: out of memory", wo.out);
                goto done;
            }
        r = trex_par_for(nt, (size_t)g.nbatch * g.g->nbricks, gen_brick, &g);
        progress_update(&pr, t + g.nbatch, steps, trex_writer_bytes(g.w));
    }
    progress_done(&pr);
    struct trex_qstats st = {0};
    for (unsigned i = 0; i < nt; i++)
        trex_qstats_add(&st, &g.stats[i]);
    if (cli_interrupted || r == -EINTR) {
        cli_error("%s: interrupted; nothing was written", wo.out);
        goto done;
    }
    if (r) {
        for (unsigned i = 0; i < nt; i++)
            if (g.err[i].msg[0]) {
                cli_error("%s", g.err[i].msg);
                break;
            }
        goto done;
    }
    trex_writer_set_stats(g.w, &st);
    if (trex_writer_commit(g.w, &e) < 0) {
        cli_error("%s", e.msg);
        goto done;
    }
    g.all_nan_steps = g.f.kind == FIELD_EXTREME && steps > 3;
    print_write_summary(wo.out, g.g, steps, &st, trex_writer_bytes(g.w), g.all_nan_steps,
                        trex_now() - t0);
    rc = 0;
done:
    for (unsigned i = 0; g.row && i < nt; i++)
        free(g.row[i]);
    free(g.row);
    free(g.stats);
    free(g.err);
    for (uint32_t i = 0; i < MAX_BATCH; i++)
        field_free(&g.fs[i]);
    trex_writer_destroy(g.w);
out:
    write_opts_free(&wo);
    return rc;
}
