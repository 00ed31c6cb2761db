/* trex convert: raw or NRRD time series -> brick store, through the
 * bricking engine (io/convert.c).  With automatic range, a first pass
 * reads every step for its min/max so that one value map covers the whole
 * series. */
#include "commands.h"
#include "store_cli.h"
#include "trex_convert.h"

#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: trex convert INPUT... -o STORE [options]\n"
    "\n"
    "Turns a time series, one file per step in the order given (or a 4-D NRRD\n"
    "whose last axis is time), into a brick store.  Inputs are NRRD files\n"
    "(raw or gzip, attached or detached header) unless --type is given, in\n"
    "which case they are raw files described by --dims and --type.\n"
    "\n"
    "raw input:\n"
    "  --dims X,Y,Z         voxels per axis (x fastest in the file)\n"
    "  --type T             u8 i8 u16 i16 u32 i32 f32 f64\n"
    "  --endian E           little (default) or big\n"
    "  --header-bytes N     bytes to skip at the start of every file\n"
    "values:\n"
    "  --bits B             8, 12 or 16 (default: 8 for 8-bit input, 16 for\n"
    "                       16-bit input, 12 otherwise)\n"
    "  --range MIN:MAX      physical range mapped onto the codes (default: the\n"
    "                       finite min and max over all steps)\n"
    "  --log                logarithmic map, for huge dynamic ranges (values <= 0\n"
    "                       map to code 0 and are counted)\n"
    "  --spacing X,Y,Z      voxel spacing (default: from NRRD, else 1,1,1)\n"
    "  --origin X,Y,Z       world position of voxel 0 (default: from NRRD, else 0)\n"
    "layout:\n"
    "  -o, --output STORE   the store directory to create\n"
    "  --brick N            brick edge (default 128, clipped to dims)\n"
    "  --ghost G            ghost voxels on each side (default 1)\n"
    "  --stripes D1,D2,...  spread brick files round-robin over these directories\n"
    "  --threads N          worker threads (default: online CPUs)\n"
    "  --force              replace an existing store\n"
    "\n"
    "NaN maps to code 0, +Inf to the top code, -Inf to 0, out-of-range values\n"
    "clamp; each is counted in the summary and in the store (see docs/FORMAT.md).\n";

/* Enough write buffers to hold a whole layer of bricks, so the disk stays
 * busy while the next layer is read and quantized (at most 512 MiB of
 * them). */
static unsigned layer_buffers(const struct write_opts *wo, const uint32_t dims[3])
{
    uint32_t edge = wo->brick ? wo->brick : trex_default_brick(wo->bits), per_layer = 1;
    uint64_t slot = (uint64_t)(edge + 2 * wo->ghost) * (edge + 2 * wo->ghost) *
                    (edge + 2 * wo->ghost) * (wo->bits == 8 ? 1 : 2);
    for (int a = 0; a < 2; a++)
        per_layer *= (dims[a] + edge - 1) / edge;
    uint64_t want = per_layer + 16, cap = slot ? (512ull << 20) / slot : want;
    return (unsigned)(want < cap ? want : cap < 16 ? 16 : cap);
}

static unsigned default_bits(enum trex_dtype t)
{
    size_t s = trex_dtype_size(t);
    return s == 1 ? 8 : (t == TREX_DT_U16 || t == TREX_DT_I16) ? 16 : 12;
}

int cmd_convert(int argc, char **argv)
{
    enum { O_DIMS = OPT_WRITE_LAST + 1, O_TYPE, O_ENDIAN, O_HDR, O_RANGE, O_LOG, O_SPACING,
           O_ORIGIN };
    static const struct option opts[] = {WRITE_LONG_OPTS,
                                         {"dims", required_argument, NULL, O_DIMS},
                                         {"type", required_argument, NULL, O_TYPE},
                                         {"endian", required_argument, NULL, O_ENDIAN},
                                         {"header-bytes", required_argument, NULL, O_HDR},
                                         {"range", required_argument, NULL, O_RANGE},
                                         {"log", no_argument, NULL, O_LOG},
                                         {"spacing", required_argument, NULL, O_SPACING},
                                         {"origin", required_argument, NULL, O_ORIGIN},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    struct write_opts wo;
    write_opts_init(&wo, 0);
    struct trex_raw_desc raw = {0};
    int have_dims = 0, have_type = 0, have_range = 0, use_log = 0, have_spacing = 0,
        have_origin = 0, c, rc = 1;
    double lo = 0, hi = 0, spacing[3], origin[3];
    struct trex_source *src = NULL;
    struct trex_writer *w = NULL;
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        int h = write_opts_parse(&wo, c, optarg);
        if (h < 0)
            goto out;
        if (h)
            continue;
        switch (c) {
        case O_DIMS:
            if (parse_dims(optarg, raw.dims) < 0) {
                cli_error("--dims: expected X,Y,Z, got '%s'", optarg);
                goto out;
            }
            have_dims = 1;
            break;
        case O_TYPE:
            if (trex_dtype_parse(optarg, &raw.type) < 0) {
                cli_error("--type: expected u8 i8 u16 i16 u32 i32 f32 f64, got '%s'", optarg);
                goto out;
            }
            have_type = 1;
            break;
        case O_ENDIAN:
            if (strcmp(optarg, "little") && strcmp(optarg, "big")) {
                cli_error("--endian: expected little or big, got '%s'", optarg);
                goto out;
            }
            raw.big_endian = !strcmp(optarg, "big");
            break;
        case O_HDR:
            if (parse_u64(optarg, &raw.header_bytes) < 0) {
                cli_error("--header-bytes: expected a byte count, got '%s'", optarg);
                goto out;
            }
            break;
        case O_RANGE:
            if (parse_range(optarg, &lo, &hi) < 0) {
                cli_error("--range: expected MIN:MAX with MIN <= MAX, got '%s'", optarg);
                goto out;
            }
            have_range = 1;
            break;
        case O_LOG:
            use_log = 1;
            break;
        case O_SPACING:
            if (parse_vec3(optarg, spacing) < 0 || !(spacing[0] > 0 && spacing[1] > 0 &&
                                                     spacing[2] > 0)) {
                cli_error("--spacing: expected three positive numbers X,Y,Z, got '%s'", optarg);
                goto out;
            }
            have_spacing = 1;
            break;
        case O_ORIGIN:
            if (parse_vec3(optarg, origin) < 0) {
                cli_error("--origin: expected X,Y,Z, got '%s'", optarg);
                goto out;
            }
            have_origin = 1;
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
    if (optind >= argc || !wo.out) {
        fputs(usage_text, stderr);
        rc = 2;
        goto out;
    }
    if (have_dims != have_type) {
        cli_error("raw input needs both --dims and --type");
        goto out;
    }
    struct trex_err e;
    if (trex_source_open((const char *const *)argv + optind, (size_t)(argc - optind),
                         have_type ? &raw : NULL, &src, &e) < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    const uint32_t *dims = trex_source_dims(src);
    enum trex_dtype type = trex_source_dtype(src);
    if (!wo.bits)
        wo.bits = default_bits(type);
    uint32_t steps = trex_source_steps(src);

    struct trex_store_params p = {0};
    write_opts_to_params(&wo, &p);
    memcpy(p.dims, dims, sizeof p.dims);
    p.steps = steps;
    double sp[3], org[3];
    trex_source_spacing(src, sp, org);
    memcpy(p.spacing, have_spacing ? spacing : sp, sizeof p.spacing);
    memcpy(p.origin, have_origin ? origin : org, sizeof p.origin);
    char source[256];
    snprintf(source, sizeof source, "trex convert %s %s%s, %u file(s), first %s",
             have_type ? "raw" : "nrrd", trex_dtype_name(type),
             trex_source_swap(src) ? " byte-swapped" : "", (unsigned)(argc - optind),
             argv[optind]);
    p.source = source;
    /* Create the writer first: it fails fast on an existing store, an
     * unwritable stripe or a full disk, before the range pass. */
    struct trex_qmap map;
    trex_qmap_init(&map, TREX_MAP_LINEAR, wo.bits, 0, 0);
    p.map = map;
    p.buffers = layer_buffers(&wo, dims);
    cli_catch_signals();
    if (trex_writer_create(wo.out, &p, &w, &e) < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    note_buffered(w, wo.out);
    double t0 = trex_now();
    if (!have_range) {
        struct progress pr;
        struct trex_convert co = {.threads = wo.threads, .cancel = &cli_interrupted,
                                  .progress = progress_cb, .progress_ctx = &pr};
        struct trex_range rg;
        progress_init(&pr, "range");
        int r = trex_convert_range(src, &co, &rg, &e);
        progress_done(&pr);
        if (r == -EINTR || cli_interrupted) {
            cli_error("%s: interrupted; nothing was written", wo.out);
            goto out;
        }
        if (r < 0) {
            cli_error("%s", e.msg);
            goto out;
        }
        if (use_log) {
            if (!(rg.max > 0)) {
                cli_error("%s: --log needs positive values, and there are none", argv[optind]);
                goto out;
            }
            lo = rg.min_pos;
            hi = rg.max;
        } else if (rg.min <= rg.max) {
            lo = rg.min;
            hi = rg.max;
        } /* else: no finite value at all; map [0, 0] */
    }
    int qr = trex_qmap_init(&map, use_log ? TREX_MAP_LOG : TREX_MAP_LINEAR, wo.bits, lo, hi);
    if (qr == -EDOM) {
        cli_error("--range: a log map needs MIN > 0 (got %g)", lo);
        goto out;
    }
    if (qr < 0) {
        cli_error("--range %g:%g is not usable", lo, hi);
        goto out;
    }
    /* The writer keeps the map it was created with in its manifest. */
    trex_writer_set_map(w, &map);
    uint64_t all_nan;
    if (write_steps(src, w, &map, &wo, "convert", t0, &all_nan) < 0)
        goto out;
    double dt = trex_now() - t0;
    printf("  value map: %s [%.9g, %.9g]%s; read %.1f MB of input (%.1f MB/s)\n",
           use_log ? "log" : "linear", map.lo, map.hi,
           have_range ? " (given)" : " (automatic: finite min and max over all steps)",
           trex_source_bytes(src) / 1e6, trex_source_bytes(src) / 1e6 / dt);
    if (all_nan)
        cli_warn("%llu step(s) are entirely NaN; they are stored as code 0",
                 (unsigned long long)all_nan);
    rc = 0;
out:
    trex_writer_destroy(w);
    trex_source_close(src);
    write_opts_free(&wo);
    return rc;
}
