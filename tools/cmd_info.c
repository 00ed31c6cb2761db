/* trex info: what a store holds. */
#include "cli.h"
#include "commands.h"

#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

static const char usage_text[] =
    "usage: trex info STORE [--json]\n"
    "\n"
    "Prints the store's dims, spacing, origin, direction, world bounds and\n"
    "centre, steps, bricks, brick and ghost size, bits, value map and range,\n"
    "stripes and bytes, and the special values counted when it was written.\n"
    "--json prints the same as one JSON object.\n";

/* The codes actually present, over all steps and bricks (from the index). */
struct present {
    uint32_t qlo, qhi;
    double vlo, vhi;
    const char *mk;            /* the map's kind */
    uint64_t bytes;            /* of the brick files */
};

/* The summary, as JSON or as text. */
static void info_print(const struct trex_store *s, const char *dir, const struct present *pr,
                       int json)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = &m->geom;
    const char *mk = pr->mk;
    uint64_t bytes = pr->bytes;
    uint32_t qlo = pr->qlo, qhi = pr->qhi;
    double vlo = pr->vlo, vhi = pr->vhi;
    /* the world box of the voxel centres, and its centre (where trex's
     * default camera looks) */
    double wlo[3], whi[3], wc[3];
    const double *d = m->direction;
    trex_world_bounds(g->dims, m->spacing, m->origin, d, wlo, whi, wc);
    if (json) {
        printf("{\"format_version\": %u, \"dims\": [%u, %u, %u], "
               "\"spacing\": [%.17g, %.17g, %.17g], "
               "\"origin\": [%.17g, %.17g, %.17g], \"steps\": %u, \"bricks\": %u, "
               "\"bricks_per_axis\": [%u, %u, %u], \"brick\": [%u, %u, %u], \"ghost\": %u, "
               "\"stored_brick\": [%u, %u, %u], \"bits\": %u, \"bytes_per_voxel\": %u, "
               "\"map\": {\"kind\": \"%s\", \"min\": %.17g, \"max\": %.17g}, "
               "\"codes_present\": [%u, %u], \"values_present\": [%.17g, %.17g], "
               "\"payload_bytes\": %" PRIu64 ", \"slot_bytes\": %" PRIu64 ", \"bytes\": %" PRIu64
               ", \"store_id\": \"%016" PRIx64 "\", \"stripes\": [",
               m->version, g->dims[0], g->dims[1], g->dims[2], m->spacing[0], m->spacing[1],
               m->spacing[2], m->origin[0], m->origin[1], m->origin[2], m->steps, g->nbricks,
               g->nb[0], g->nb[1], g->nb[2], g->brick[0], g->brick[1], g->brick[2], g->ghost,
               g->sdims[0], g->sdims[1], g->sdims[2], g->bits, g->vbytes, mk, m->map.lo,
               m->map.hi, qlo, qhi, vlo, vhi, g->payload_bytes, g->slot_bytes, bytes,
               m->store_id);
        for (uint32_t i = 0; i < m->nstripes; i++) {
            if (i)
                fputs(", ", stdout);
            cli_json_str(stdout, m->stripe[i]);
        }
        printf("], \"direction\": [[%.17g, %.17g, %.17g], [%.17g, %.17g, %.17g], "
               "[%.17g, %.17g, %.17g]]",
               d[0], d[3], d[6], d[1], d[4], d[7], d[2], d[5], d[8]);
        printf(", \"bounds\": [[%.17g, %.17g], [%.17g, %.17g], [%.17g, %.17g]], "
               "\"centre\": [%.17g, %.17g, %.17g]",
               wlo[0], whi[0], wlo[1], whi[1], wlo[2], whi[2], wc[0], wc[1], wc[2]);
        printf(", \"missing_code\": %s", m->map.first ? "0" : "null");
        printf(", \"times\": ");
        if (m->times) {
            printf("[");
            for (uint32_t i = 0; i < m->steps; i++)
                printf(isnan(m->times[i]) ? "%snull" : "%s%.17g", i ? ", " : "", m->times[i]);
            printf("], \"time_units\": ");
            cli_json_str(stdout, m->time_units);
        } else
            printf("null");
        printf(", \"levels\": [");
        for (uint32_t i = 0; i < m->nlevels; i++)
            printf("%s%.17g", i ? ", " : "", m->levels[i]);
        printf("]");
        printf(", \"variable\": ");
        cli_json_str(stdout, m->variable);
        printf(", \"units\": ");
        cli_json_str(stdout, m->units);
        printf(", \"source\": ");
        cli_json_str(stdout, m->source);
        printf(", \"counts\": {\"nan\": %" PRIu64 ", \"pinf\": %" PRIu64 ", \"ninf\": %" PRIu64
               ", \"below\": %" PRIu64 ", \"above\": %" PRIu64 ", \"nonpos\": %" PRIu64 "}}\n",
               m->nan, m->pinf, m->ninf, m->below, m->above, m->nonpos);
    } else {
        printf("store       %s (format %u, id %016" PRIx64 ")\n", dir, m->version, m->store_id);
        if (m->source[0])
            printf("source      %s\n", m->source);
        printf("dims        %u x %u x %u voxels\n", g->dims[0], g->dims[1], g->dims[2]);
        printf("spacing     %g %g %g   origin %g %g %g\n", m->spacing[0], m->spacing[1],
               m->spacing[2], m->origin[0], m->origin[1], m->origin[2]);
        if (!trex_direction_is_identity(d))
            printf("direction   x axis (%g,%g,%g), y axis (%g,%g,%g), z axis (%g,%g,%g)\n",
                   d[0], d[3], d[6], d[1], d[4], d[7], d[2], d[5], d[8]);
        else
            printf("direction   identity (x, y, z axes along world x, y, z)\n");
        printf("bounds      x %g .. %g, y %g .. %g, z %g .. %g (world, voxel centres); "
               "centre %g,%g,%g\n",
               wlo[0], whi[0], wlo[1], whi[1], wlo[2], whi[2], wc[0], wc[1], wc[2]);
        printf("steps       %u\n", m->steps);
        printf("bricks      %u (%u x %u x %u), %u x %u x %u + ghost %u = %u x %u x %u stored\n",
               g->nbricks, g->nb[0], g->nb[1], g->nb[2], g->brick[0], g->brick[1], g->brick[2],
               g->ghost, g->sdims[0], g->sdims[1], g->sdims[2]);
        printf("values      %u bits in %u byte(s), %s map [%.9g, %.9g]\n", g->bits, g->vbytes,
               mk, m->map.lo, m->map.hi);
        printf("present     codes %u..%u = values %.9g .. %.9g\n", qlo, qhi, vlo, vhi);
        if (m->variable[0] || m->units[0])
            printf("variable    %s%s%s%s\n", m->variable[0] ? m->variable : "(unnamed)",
                   m->units[0] ? " (" : "", m->units, m->units[0] ? ")" : "");
        if (m->times)
            printf("times       %g .. %g%s%s (step 0 .. %u)\n", m->times[0],
                   m->times[m->steps - 1], m->time_units[0] ? " " : "", m->time_units,
                   m->steps - 1);
        if (m->nlevels)
            printf("levels      z resampled from %u uneven levels, %g .. %g (world z of voxel "
                   "planes: origin + k * %g)\n",
                   m->nlevels, m->levels[0], m->levels[m->nlevels - 1], m->spacing[2]);
        if (m->map.first)
            printf("missing     code 0 is no data (NaN, fill values, outside the valid range): "
                   "%" PRIu64 " voxels\n",
                   m->nan);
        printf("special     nan %" PRIu64 ", +inf %" PRIu64 ", -inf %" PRIu64
               ", below range %" PRIu64 ", above range %" PRIu64 ", non-positive (log) %" PRIu64
               "\n",
               m->nan, m->pinf, m->ninf, m->below, m->above, m->nonpos);
        printf("stripes     %u:", m->nstripes);
        for (uint32_t i = 0; i < m->nstripes; i++)
            printf(" %s", m->stripe[i]);
        printf("\nbytes       %" PRIu64 " (%.1f MiB; payload %" PRIu64
               " per brick-step, slot %" PRIu64 ")\n",
               bytes, bytes / 1048576.0, g->payload_bytes, g->slot_bytes);
    }
}

int cmd_info(int argc, char **argv)
{
    static const struct option opts[] = {
        {"json", no_argument, NULL, 'j'}, {"help", no_argument, NULL, 'h'}, {0}};
    int json = 0, c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'j')
            json = 1;
        else if (c == 'h') {
            fputs(usage_text, stdout);
            return 0;
        } else {
            fputs(usage_text, stderr);
            return 2;
        }
    }
    if (optind + 1 != argc) {
        fputs(usage_text, stderr);
        return 2;
    }
    const char *dir = argv[optind];
    struct trex_store *s;
    struct trex_err e;
    if (trex_store_open(dir, &s, &e) < 0)
        return cli_error("%s", e.msg);
    const struct trex_manifest *m = trex_store_manifest(s);
    /* The range of codes actually present, over all steps and bricks. */
    uint32_t qlo, qhi;
    trex_store_codes_present(s, &qlo, &qhi);
    /* the missing code is no value (a brick holding it has qmin 0: the
     * index does not say its least valid code, so this is a lower bound) */
    if (qlo < m->map.first)
        qlo = m->map.first;
    if (qhi < qlo)
        qhi = qlo; /* every voxel missing */
    double vlo = trex_qmap_value(&m->map, qlo), vhi = trex_qmap_value(&m->map, qhi);
    struct present pr = {qlo, qhi, vlo, vhi, m->map.kind == TREX_MAP_LOG ? "log" : "linear",
                         trex_store_bytes(s)};
    info_print(s, dir, &pr, json);
    trex_store_close(s);
    return 0;
}
