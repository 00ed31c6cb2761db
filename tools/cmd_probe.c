/* trex probe: the value at a world position, for one step or a series --
 * TRex's data probe.  Trilinear on the dequantized voxels, with the rule
 * every renderer uses for missing data (docs/RENDER.md), and the bound the
 * quantization puts on it.  Reads the 2x2x2 voxels around the point and
 * nothing else. */
#include "cli.h"
#include "commands.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: trex probe STORE --at X,Y,Z [-t STEP | --steps A:B] [--json]\n"
    "\n"
    "Prints the value of the data at the world position X,Y,Z (as `trex info`\n"
    "gives the bounds: origin, spacing and direction applied) for one step, a\n"
    "range of steps A to B inclusive, or every step (the default), one line per\n"
    "step: CSV with a header (step, time, value, error bound, missing), or JSON.\n"
    "The value is trilinear between the eight voxel centres around the point,\n"
    "each dequantized (the centre of its code's bin), so it is exact at a voxel\n"
    "centre; the error bound is half a code's width of the value map there,\n"
    "which holds against the original data for any input that was quantized.\n"
    "Missing voxels are left out and the weights of the others renormalised;\n"
    "with less than half the weight valid the value is missing (as the\n"
    "renderers draw it).  Only those eight voxels are read.  A point outside\n"
    "the volume is an error.\n";

struct probe_args {
    const char *store;
    double at[3];
    int have_at, have_steps, json;
    uint32_t a, b;
};

static int probe_parse(int argc, char **argv, struct probe_args *x)
{
    enum { O_AT = 1000, O_STEPS, O_JSON };
    static const struct option opts[] = {{"at", required_argument, NULL, O_AT},
                                         {"step", required_argument, NULL, 't'},
                                         {"steps", required_argument, NULL, O_STEPS},
                                         {"json", no_argument, NULL, O_JSON},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    memset(x, 0, sizeof *x);
    int c;
    while ((c = getopt_long(argc, argv, "ht:", opts, NULL)) != -1) {
        switch (c) {
        case O_AT:
            if (parse_vec3(optarg, x->at) < 0)
                return cli_error("--at: expected X,Y,Z, got '%s'", optarg), 2;
            x->have_at = 1;
            break;
        case 't':
            if (parse_u32(optarg, 0, UINT32_MAX, &x->a) < 0)
                return cli_error("-t: expected a step number, got '%s'", optarg), 2;
            x->b = x->a;
            x->have_steps = 1;
            break;
        case O_STEPS: {
            double lo, hi;
            if (parse_range(optarg, &lo, &hi) < 0 || lo < 0 || hi > UINT32_MAX ||
                lo != floor(lo) || hi != floor(hi))
                return cli_error("--steps: expected A:B, steps with A <= B, got '%s'", optarg), 2;
            x->a = (uint32_t)lo;
            x->b = (uint32_t)hi;
            x->have_steps = 1;
            break;
        }
        case O_JSON:
            x->json = 1;
            break;
        case 'h':
            fputs(usage_text, stdout);
            return 0;
        default:
            fputs(usage_text, stderr);
            return 2;
        }
    }
    if (optind + 1 != argc || !x->have_at) {
        fputs(usage_text, stderr);
        return 2;
    }
    x->store = argv[optind];
    return -1;
}

int cmd_probe(int argc, char **argv)
{
    struct probe_args x;
    int rc = probe_parse(argc, argv, &x);
    if (rc >= 0)
        return rc;
    struct trex_err e;
    struct trex_store *s;
    if (trex_store_open(x.store, &s, &e) < 0)
        return cli_error("%s", e.msg);
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = &m->geom;
    rc = 1;
    if (!x.have_steps)
        x.b = m->steps - 1;
    if (x.b >= m->steps || x.a > x.b) {
        cli_error("%s: steps %u..%u do not exist (the store has steps 0..%u)", x.store, x.a,
                  x.b, m->steps - 1);
        goto out;
    }
    struct trex_probe pr;
    if (trex_store_probe(s, x.a, x.at, &pr, &cli_interrupted, &e) < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    if (!pr.inside) {
        double lo[3], hi[3], c[3];
        trex_world_bounds(g->dims, m->spacing, m->origin, m->direction, lo, hi, c);
        cli_error("%s: %g,%g,%g is outside the volume (x %g .. %g, y %g .. %g, z %g .. %g)",
                  x.store, x.at[0], x.at[1], x.at[2], lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]);
        goto out;
    }
    if (x.json)
        printf("[");
    else
        printf("step,time,x,y,z,value,error_bound,missing\n");
    for (uint32_t step = x.a; step <= x.b; step++) {
        if (step > x.a && trex_store_probe(s, step, x.at, &pr, &cli_interrupted, &e) < 0) {
            if (x.json)
                printf("]\n");
            cli_error("%s", e.msg);
            goto out;
        }
        int missing = pr.missing;
        double value = pr.value, bound = pr.bound;
        double time = m->times ? m->times[step] : NAN;
        if (x.json) {
            printf("%s\n  {\"step\": %u, \"time\": ", step > x.a ? "," : "", step);
            printf(time == time ? "%.17g" : "null", time);
            printf(", \"at\": [%.17g, %.17g, %.17g], \"value\": ", x.at[0], x.at[1], x.at[2]);
            printf(missing ? "null" : "%.17g", value);
            printf(", \"error_bound\": %.17g, \"missing\": %s}", missing ? 0 : bound,
                   missing ? "true" : "false");
        } else {
            printf("%u,", step);
            if (time == time)
                printf("%.17g", time);
            printf(",%.17g,%.17g,%.17g,", x.at[0], x.at[1], x.at[2]);
            if (!missing)
                printf("%.17g", value);
            printf(",%.17g,%d\n", missing ? 0 : bound, missing);
        }
    }
    if (x.json)
        printf("\n]\n");
    rc = 0;
out:
    trex_store_close(s);
    return rc;
}
