/* trex gen: synthetic datasets written into a brick store (fields.c's
 * field_write: the bricking engine with the field as its source). */
#include "commands.h"
#include "fields.h"
#include "store_cli.h"
#include "trex_convert.h"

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
    "  --threads N          worker threads (default: the CPUs it may run on)\n"
    "  --force              replace an existing store\n";

/* What the command line asks for. */
struct gen_args {
    struct write_opts wo;
    uint32_t dims[3], steps;
    uint64_t seed;
    const char *kind;
};

/* -1: go on; else the exit status.  g->wo is freed by the caller. */
static int gen_parse(int argc, char **argv, struct gen_args *g)
{
    static const struct option opts[] = {WRITE_LONG_OPTS,
                                         {"dims", required_argument, NULL, 'd'},
                                         {"steps", required_argument, NULL, 's'},
                                         {"seed", required_argument, NULL, 'S'},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    memset(g, 0, sizeof *g);
    write_opts_init(&g->wo, 8);
    g->seed = 1;
    int c;
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        int h = write_opts_parse(&g->wo, c, optarg);
        if (h < 0)
            return 1;
        if (h)
            continue;
        switch (c) {
        case 'd':
            if (parse_dims(optarg, g->dims) < 0) {
                cli_error("--dims: expected N or NxNxN, got '%s'", optarg);
                return 1;
            }
            break;
        case 's':
            if (parse_u32(optarg, 1, TREX_MAX_STEPS, &g->steps) < 0) {
                cli_error("--steps: expected 1..%u, got '%s'", TREX_MAX_STEPS, optarg);
                return 1;
            }
            break;
        case 'S':
            if (parse_u64(optarg, &g->seed) < 0) {
                cli_error("--seed: expected an unsigned integer, got '%s'", optarg);
                return 1;
            }
            break;
        case 'h':
            fputs(usage_text, stdout);
            return 0;
        default:
            fputs(usage_text, stderr);
            return 2;
        }
    }
    if (optind + 1 != argc || !g->wo.out) {
        fputs(usage_text, stderr);
        return 2;
    }
    g->kind = argv[optind];
    return -1;
}

int cmd_gen(int argc, char **argv)
{
    struct gen_args a;
    int rc = gen_parse(argc, argv, &a);
    if (rc >= 0)
        goto out;
    rc = 1;
    enum field_kind kind;
    if (field_parse_kind(a.kind, &kind) < 0) {
        cli_error("'%s' is not a kind of dataset (rt, box, ramp, shell, extreme)", a.kind);
        goto out;
    }
    if (!a.dims[0]) {
        uint32_t n = kind == FIELD_RT ? 256 : 128;
        a.dims[0] = a.dims[1] = a.dims[2] = n;
    }
    if (!a.steps)
        a.steps = kind == FIELD_RT ? 8 : 4;
    cli_catch_signals();
    rc = field_write(kind, a.dims, a.steps, a.seed, &a.wo) < 0;
out:
    write_opts_free(&a.wo);
    return rc;
}
