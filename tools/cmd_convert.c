/* trex convert: raw, NRRD or NIfTI time series -> brick store, through the
 * bricking engine (io/convert.c).  With automatic range, a first pass
 * reads every step for its min/max so that one value map covers the whole
 * series. */
#include "commands.h"
#include "playfiles.h"
#include "store_cli.h"
#include "trex_convert.h"

#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <malloc.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: trex convert INPUT... -o STORE [options]\n"
    "\n"
    "Turns a time series, one file per step in the order given (or files with\n"
    "a time axis: 4-D NRRD, NIfTI or HDF5, NetCDF with a time dimension, a\n"
    ".pvd collection), into a brick store.  The format is told by the name:\n"
    ".nii .nii.gz .hdr .img NIfTI-1/2 (scl_slope/scl_inter applied; the sform,\n"
    "else the qform); .nc .nc4 .cdf NetCDF classic or netCDF-4 (CF packing,\n"
    "fill values, coordinates, time); .h5 .hdf5 .he5 .hdf HDF5; .vti VTK image\n"
    "data; .pvd ParaView collections; anything else NRRD (raw or gzip, attached\n"
    "or detached header) -- unless --type is given, in which case they are raw\n"
    "files (plain or gzip-compressed) described by --dims and --type.  An input\n"
    "@LIST is a text file naming inputs, one per line (blank lines and lines\n"
    "starting with # skipped; names relative to the list's directory).\n"
    "\n"
    "raw input:\n"
    "  --dims X,Y,Z         voxels per axis (x fastest in the file)\n"
    "  --type T             u8 i8 u16 i16 u32 i32 f32 f64\n"
    "  --endian E           little (default) or big\n"
    "  --header-bytes N     bytes to skip at the start of every file\n"
    "values:\n"
    "  --bits B             8, 12 or 16 (default: 8 for 8-bit input; integer input\n"
    "                       12 when its range spans at most 4095, else 16; float 12)\n"
    "  --range MIN:MAX      physical range mapped onto the codes (default: integer\n"
    "                       input whose range fits the codes is kept exactly,\n"
    "                       code = value - lo; else the finite min and max over\n"
    "                       all steps, and the summary gives the largest error)\n"
    "  --log                logarithmic map, for huge dynamic ranges (values <= 0\n"
    "                       map to code 0 and are counted)\n"
    "  --missing V          a value that means no data (repeatable, up to 8), as\n"
    "                       NaN is and a NetCDF _FillValue or missing_value\n"
    "  --valid-range MIN:MAX  values outside are no data (NetCDF: valid_range)\n"
    "NetCDF, VTK and HDF5 input:\n"
    "  --var NAME           the NetCDF variable (default: the only one of 3 or 4\n"
    "                       dims) or VTK point-data array (default: Scalars)\n"
    "  --dataset PATH       the HDF5 dataset, 3-D or 4-D with time first (default:\n"
    "                       the only one); attributes spacing, origin, direction,\n"
    "                       _FillValue give its geometry and missing value\n"
    "geometry:\n"
    "  --spacing X,Y,Z      voxel spacing (default: from the header, else 1,1,1);\n"
    "                       with uneven z levels (NetCDF depths), Z is the step\n"
    "                       they are resampled to (default: their finest)\n"
    "  --origin X,Y,Z       world position of voxel 0 (default: from the header,\n"
    "                       else 0)\n"
    "  --direction X0,X1,X2,Y0,Y1,Y2,Z0,Z1,Z2\n"
    "                       world directions of the x, y and z index axes, unit\n"
    "                       and orthogonal: flips, permutations, rotations\n"
    "                       (default: NRRD 'space directions', NIfTI sform or\n"
    "                       qform, VTK Direction, decreasing NetCDF coordinates,\n"
    "                       else the identity)\n"
    "layout:\n"
    "  -o, --output STORE   the store directory to create\n"
    "  --brick N            brick edge (default 128, clipped to dims)\n"
    "  --ghost G            ghost voxels on each side (default 1)\n"
    "  --stripes D1,D2,...  spread brick files round-robin over these directories\n"
    "  --threads N          worker threads (default: the CPUs it may run on)\n"
    "  --force              replace an existing store\n"
    "\n"
    "Missing voxels (NaN, --missing values, outside --valid-range, a NetCDF\n"
    "_FillValue...) are no data: they get code 0, reserved for them, and are\n"
    "transparent.  +Inf maps to the top code, -Inf and out-of-range values clamp;\n"
    "each is counted in the summary and in the store (see docs/FORMAT.md).\n";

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

struct conv_args;
static int expand_inputs(struct conv_args *cv, char *const *args, size_t n);

/* What the command line asks for. */
struct conv_args {
    struct write_opts wo;
    struct trex_raw_desc raw;
    int have_dims, have_type, have_range, use_log, have_spacing, have_origin, have_dir;
    int bits_given;           /* --bits was on the command line */
    enum trex_dtype type;     /* the input's */
    int exact;                /* the automatic map keeps integer input exactly */
    int missing;              /* code 0 is reserved for missing voxels */
    double lo, hi, spacing[3], origin[3], dir[9];
    const char *var;          /* --var */
    const char *dataset;      /* --dataset */
    struct trex_missing miss; /* --missing, --valid-range */
    int have_miss;
    const char *const *inputs;
    size_t ninputs;
    char **list;              /* the inputs after @FILE expansion (owned) */
};

/* -1: go on; else the exit status.  cv->wo is freed by the caller. */
static int conv_parse(int argc, char **argv, struct conv_args *cv)
{
    enum { O_DIMS = OPT_WRITE_LAST + 1, O_TYPE, O_ENDIAN, O_HDR, O_RANGE, O_LOG, O_SPACING,
           O_ORIGIN, O_DIRECTION, O_VAR, O_MISSING, O_VALID, O_DATASET };
    static const struct option opts[] = {WRITE_LONG_OPTS,
                                         {"dims", required_argument, NULL, O_DIMS},
                                         {"type", required_argument, NULL, O_TYPE},
                                         {"endian", required_argument, NULL, O_ENDIAN},
                                         {"header-bytes", required_argument, NULL, O_HDR},
                                         {"range", required_argument, NULL, O_RANGE},
                                         {"log", no_argument, NULL, O_LOG},
                                         {"spacing", required_argument, NULL, O_SPACING},
                                         {"origin", required_argument, NULL, O_ORIGIN},
                                         {"direction", required_argument, NULL, O_DIRECTION},
                                         {"var", required_argument, NULL, O_VAR},
                                         {"dataset", required_argument, NULL, O_DATASET},
                                         {"missing", required_argument, NULL, O_MISSING},
                                         {"valid-range", required_argument, NULL, O_VALID},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    memset(cv, 0, sizeof *cv);
    cv->miss.lo = -INFINITY;
    cv->miss.hi = INFINITY;
    write_opts_init(&cv->wo, 0);
    int c;
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        int h = write_opts_parse(&cv->wo, c, optarg);
        if (h < 0)
            return 1;
        if (h)
            continue;
        switch (c) {
        case O_DIMS:
            if (parse_dims(optarg, cv->raw.dims) < 0) {
                cli_error("--dims: expected X,Y,Z, got '%s'", optarg);
                return 1;
            }
            cv->have_dims = 1;
            break;
        case O_TYPE:
            if (trex_dtype_parse(optarg, &cv->raw.type) < 0) {
                cli_error("--type: expected u8 i8 u16 i16 u32 i32 f32 f64, got '%s'", optarg);
                return 1;
            }
            cv->have_type = 1;
            break;
        case O_ENDIAN:
            if (strcmp(optarg, "little") && strcmp(optarg, "big")) {
                cli_error("--endian: expected little or big, got '%s'", optarg);
                return 1;
            }
            cv->raw.big_endian = !strcmp(optarg, "big");
            break;
        case O_HDR:
            if (parse_u64(optarg, &cv->raw.header_bytes) < 0) {
                cli_error("--header-bytes: expected a byte count, got '%s'", optarg);
                return 1;
            }
            break;
        case O_RANGE:
            if (parse_range(optarg, &cv->lo, &cv->hi) < 0) {
                cli_error("--range: expected MIN:MAX with MIN <= MAX, got '%s'", optarg);
                return 1;
            }
            cv->have_range = 1;
            break;
        case O_LOG:
            cv->use_log = 1;
            break;
        case O_SPACING:
            if (parse_vec3(optarg, cv->spacing) < 0 || !(cv->spacing[0] > 0 && cv->spacing[1] > 0 &&
                                                     cv->spacing[2] > 0)) {
                cli_error("--spacing: expected three positive numbers X,Y,Z, got '%s'", optarg);
                return 1;
            }
            cv->have_spacing = 1;
            break;
        case O_ORIGIN:
            if (parse_vec3(optarg, cv->origin) < 0) {
                cli_error("--origin: expected X,Y,Z, got '%s'", optarg);
                return 1;
            }
            cv->have_origin = 1;
            break;
        case O_VAR:
            cv->var = optarg;
            break;
        case O_DATASET:
            cv->dataset = optarg;
            break;
        case O_MISSING: {
            double v;
            if (parse_double(optarg, &v) < 0) {
                cli_error("--missing: expected a number, got '%s'", optarg);
                return 1;
            }
            if (cv->miss.nvalues == TREX_MAX_MISSING) {
                cli_error("--missing: at most %d values", TREX_MAX_MISSING);
                return 1;
            }
            cv->miss.values[cv->miss.nvalues++] = v;
            cv->have_miss = 1;
            break;
        }
        case O_VALID:
            if (parse_range(optarg, &cv->miss.lo, &cv->miss.hi) < 0) {
                cli_error("--valid-range: expected MIN:MAX with MIN <= MAX, got '%s'", optarg);
                return 1;
            }
            cv->have_miss = 1;
            break;
        case O_DIRECTION: {
            /* axis vectors, each a column of the matrix */
            double v[9];
            struct trex_err why;
            if (parse_doubles(optarg, v, 9) < 0) {
                cli_error("--direction: expected nine numbers X0,X1,X2,Y0,Y1,Y2,Z0,Z1,Z2, "
                          "got '%s'", optarg);
                return 1;
            }
            for (int a = 0; a < 3; a++)
                for (int r = 0; r < 3; r++)
                    cv->dir[3 * r + a] = v[3 * a + r];
            if (trex_direction_check(cv->dir, &why) < 0) {
                cli_error("--direction: %s", why.msg);
                return 1;
            }
            cv->have_dir = 1;
            break;
        }
        case 'h':
            fputs(usage_text, stdout);
            return 0;
        default:
            fputs(usage_text, stderr);
            return 2;
        }
    }
    if (optind >= argc || !cv->wo.out) {
        fputs(usage_text, stderr);
        return 2;
    }
    if (cv->have_dims != cv->have_type) {
        cli_error("raw input needs both --dims and --type");
        return 1;
    }
    if (expand_inputs(cv, argv + optind, (size_t)(argc - optind)) < 0)
        return 1;
    return -1;
}

static void free_list(char **list, size_t n)
{
    for (size_t i = 0; list && i < n; i++)
        free(list[i]);
    free(list);
}

/* The inputs, each argument either a file or @LIST: a text file naming one
 * input per line (cli_input_list_parse).  0, or -1 after printing the
 * error. */
static int expand_inputs(struct conv_args *cv, char *const *args, size_t n)
{
    size_t cap = n + 16, k = 0;
    char **out = calloc(cap, sizeof *out);
    if (!out)
        return cli_error("out of memory"), -1;
    for (size_t i = 0; i < n; i++) {
        char **names = NULL, *one[1];
        size_t m = 1;
        if (args[i][0] == '@') {
            if (cli_input_list_load(args[i] + 1, &names, &m) < 0)
                goto fail;
        } else if (!(one[0] = strdup(args[i]))) {
            goto nomem;
        }
        char **src = names ? names : one;
        if (k + m > cap) {
            size_t nc = 2 * (k + m);
            char **t = realloc(out, nc * sizeof *out);
            if (!t) {
                free_list(src == one ? NULL : names, m);
                if (src == one)
                    free(one[0]);
                goto nomem;
            }
            out = t, cap = nc;
        }
        memcpy(out + k, src, m * sizeof *src);
        k += m;
        free(names); /* the array; its names are out's now */
    }
    cv->list = out;
    cv->inputs = (const char *const *)out;
    cv->ninputs = k;
    return 0;
nomem:
    cli_error("out of memory");
fail:
    free_list(out, k);
    return -1;
}

/* The source and the writer (created first: it fails fast on an existing
 * store, an unwritable stripe or a full disk, before the range pass).
 * 0, or -1 after printing the error. */
static int conv_open(struct conv_args *cv, struct trex_source **src, struct trex_writer **w)
{
    struct trex_err e;
    struct trex_source_opts so = {.raw = cv->have_type ? &cv->raw : NULL, .var = cv->var,
                                  .dataset = cv->dataset,
                                  .missing = cv->have_miss ? &cv->miss : NULL,
                                  .dz = cv->have_spacing ? cv->spacing[2] : 0};
    if (trex_source_open_opts(cv->inputs, cv->ninputs, &so, src, &e) < 0)
        return cli_error("%s", e.msg), -1;
    const uint32_t *dims = trex_source_dims(*src);
    /* the files' type: missing values are read as NaN in a float type,
     * but integers stay exact */
    enum trex_dtype type = trex_source_stored_dtype(*src);
    cv->type = type;
    cv->bits_given = cv->wo.bits != 0;
    if (!cv->wo.bits)
        cv->wo.bits = default_bits(type);
    struct trex_store_params p = {0};
    write_opts_to_params(&cv->wo, &p);
    memcpy(p.dims, dims, sizeof p.dims);
    p.steps = trex_source_steps(*src);
    double sp[3], org[3], dir[9];
    trex_source_geometry(*src, sp, org, dir);
    memcpy(p.spacing, cv->have_spacing ? cv->spacing : sp, sizeof p.spacing);
    memcpy(p.origin, cv->have_origin ? cv->origin : org, sizeof p.origin);
    memcpy(p.direction, cv->have_dir ? cv->dir : dir, sizeof p.direction);
    double rerr;
    p.nlevels = trex_source_levels(*src, &p.levels, &rerr);
    p.times = trex_source_times(*src, &p.time_units);
    p.variable = trex_source_variable(*src, &p.units);
    if (p.nlevels && cv->have_spacing)
        p.spacing[2] = sp[2]; /* the resampled planes' (near the one asked for) */
    double scale, shift;
    if (trex_source_scale(*src, &scale, &shift) && !(scale > 0))
        return cli_error("%s: value scaling %g x + %g: only a positive scale is supported",
                         cv->inputs[0], scale, shift),
               -1;
    const char *note = trex_source_note(*src);
    if (note)
        cli_warn("%s", note);
    char source[256];
    snprintf(source, sizeof source, "trex convert %s %s%s, %u file(s), first %s",
             trex_source_format(*src), trex_dtype_name(type),
             trex_source_swap(*src) ? " byte-swapped" : "", (unsigned)cv->ninputs,
             cv->inputs[0]);
    p.source = source;
    trex_qmap_init(&p.map, TREX_MAP_LINEAR, cv->wo.bits, 0, 0); /* set_map replaces it */
    p.buffers = layer_buffers(&cv->wo, dims);
    if (trex_writer_create(cv->wo.out, &p, w, &e) < 0)
        return cli_error("%s", e.msg), -1;
    note_buffered(*w, cv->wo.out);
    return 0;
}

static int dtype_is_int(enum trex_dtype t) { return t != TREX_DT_F32 && t != TREX_DT_F64; }

/* Integer input whose range [min, max] fits the codes is kept exactly: the
 * map is [lo, lo + qmax], so a value v is the code v - lo and comes back
 * bit for bit.  The width: --bits, else 8 for 1-byte input, else 12 when
 * the range spans at most 4095, else 16.  Where the input type's whole
 * range fits (u8, i8 in 8 bits; u16, i16 in 16), lo is the type's least
 * value, so codes are the values (shifted for signed types); else lo is
 * min.  A wider range stays [min, max] (lossy, in 16 bits unless --bits
 * says otherwise).  The width changes only within the store's bytes per
 * voxel (the writer was made with the default's). */
static void exact_map(struct conv_args *cv, const struct trex_range *rg)
{
    /* integer types, or float values that are all integers */
    if (!dtype_is_int(cv->type) && rg->nonint)
        return;
    double min = rg->min, max = rg->max;
    double span = max - min;
    unsigned bits = cv->wo.bits;
    if (!cv->bits_given && bits > 8)
        bits = span <= 4095 ? 12 : 16;
    /* with a missing code, the values have one code less (0 is missing) */
    double qmax = (double)((1u << bits) - 1) - cv->missing;
    cv->wo.bits = bits;
    if (span > qmax)
        return; /* lossy: [min, max] */
    double lo = min;
    if (cv->missing)
        ; /* no type's whole range fits beside the missing code */
    else if (bits == 8 && cv->type == TREX_DT_U8)
        lo = 0;
    else if (bits == 8 && cv->type == TREX_DT_I8)
        lo = -128;
    else if (bits == 16 && cv->type == TREX_DT_U16)
        lo = 0;
    else if (bits == 16 && cv->type == TREX_DT_I16)
        lo = -32768;
    cv->lo = lo;
    cv->hi = lo + qmax;
    cv->exact = 1;
}

/* The value map: given, or from a first pass over every step.  0, or -1
 * after printing the error. */
static int conv_map(struct conv_args *cv, struct trex_source *src, struct trex_qmap *map)
{
    if (!cv->have_range) {
        struct trex_err e;
        struct trex_range rg;
        struct progress pr;
        struct trex_convert co = {.threads = cv->wo.threads, .cancel = &cli_interrupted,
                                  .progress = progress_cb, .progress_ctx = &pr};
        progress_init(&pr, "range");
        int r = trex_convert_range(src, &co, &rg, &e);
        progress_done(&pr);
        if (r == -EINTR || cli_interrupted)
            return cli_error("%s: interrupted; nothing was written", cv->wo.out), -1;
        if (r < 0)
            return cli_error("%s", e.msg), -1;
        if (cv->use_log) {
            if (!(rg.max > 0))
                return cli_error("%s: --log needs positive values, and there are none",
                                 cv->inputs[0]),
                       -1;
            cv->lo = rg.min_pos;
            cv->hi = rg.max;
        } else if (rg.min <= rg.max) {
            cv->lo = rg.min;
            cv->hi = rg.max;
            cv->missing = rg.nan > 0; /* NaN, fill values, outside the valid range */
            exact_map(cv, &rg);
        } /* else: no finite value at all; map [0, 0] */
        /* the range is of stored values; the map is of physical ones */
        double a, b;
        if (trex_source_scale(src, &a, &b) && a > 0) {
            cv->lo = a * cv->lo + b;
            cv->hi = a * cv->hi + b;
        }
    }
    /* a given range skips the range pass: float input (and input read with
     * missing values as NaN) gets a missing code in case */
    enum trex_dtype rt = trex_source_dtype(src);
    if (cv->have_range && (rt == TREX_DT_F32 || rt == TREX_DT_F64))
        cv->missing = 1;
    int qr = trex_qmap_init_first(map, cv->use_log ? TREX_MAP_LOG : TREX_MAP_LINEAR, cv->wo.bits,
                                  cv->lo, cv->hi, (uint32_t)cv->missing);
    if (qr == -EDOM)
        return cli_error("--range: a log map needs MIN > 0 (got %g)", cv->lo), -1;
    if (qr < 0)
        return cli_error("--range %g:%g is not usable", cv->lo, cv->hi), -1;
    return 0;
}

int cmd_convert(int argc, char **argv)
{
    /* HDF5 (under netCDF-4) allocates and frees a chunk-sized buffer per
     * chunk it reads; served by mmap each time, every page of it faults in
     * again.  Large blocks from the heap, kept for reuse: 1.2-1.5x faster
     * NetCDF-4 input (bench/bench_convert_formats.sh) */
    mallopt(M_MMAP_THRESHOLD, 512 << 20);
    mallopt(M_TRIM_THRESHOLD, 1024 << 20);
    struct conv_args cv;
    int rc = conv_parse(argc, argv, &cv);
    if (rc >= 0) {
        write_opts_free(&cv.wo);
        free_list(cv.list, cv.ninputs);
        return rc;
    }
    rc = 1;
    struct trex_source *src = NULL;
    struct trex_writer *w = NULL;
    struct trex_qmap map;
    uint64_t all_nan;
    cli_catch_signals();
    double t0 = 0;
    if (conv_open(&cv, &src, &w) == 0 && (t0 = trex_now(), conv_map(&cv, src, &map) == 0)) {
        trex_writer_set_map(w, &map); /* the manifest keeps the map */
        if (write_steps(src, w, &map, &cv.wo, "convert", t0, &all_nan) == 0) {
            double sa, sb;
            int scaled = trex_source_scale(src, &sa, &sb);
            double dt = trex_now() - t0;
            char err[96] = "";
            if (!cv.exact) /* half a code: the largest rounding error */
                snprintf(err, sizeof err, "; largest error %s%.3g (half a code)",
                         cv.use_log ? "a factor of " : "",
                         cv.use_log ? pow(map.hi / map.lo, 0.5 / (map.qmax - map.first))
                                    : (map.hi - map.lo) / (map.qmax - map.first) / 2);
            printf("  value map: %s [%.9g, %.9g], %u bits%s%s%s; read %.1f MB of input (%.1f MB/s)\n",
                   cv.use_log ? "log" : "linear", map.lo, map.hi, map.bits,
                   map.first ? " on codes 1.., code 0 = missing (no data)" : "",
                   cv.have_range ? " (given)"
                   : cv.exact && scaled
                       ? " (automatic: exact, code = stored integer - its least, the header's "
                         "scaling applied)"
                   : cv.exact ? " (automatic: exact, code = value - lo for integer input)"
                              : " (automatic: finite min and max over all steps)",
                   err, trex_source_bytes(src) / 1e6, trex_source_bytes(src) / 1e6 / dt);
            const double *lv;
            double rerr;
            uint32_t nl = trex_source_levels(src, &lv, &rerr);
            if (nl)
                printf("  z: %u uneven levels from %g to %g resampled to %u planes %g apart "
                       "(linear); largest resampling error %.3g (value at a level against the "
                       "planes around it); the levels are kept in the store\n",
                       nl, lv[0], lv[nl - 1], trex_source_dims(src)[2],
                       fabs(lv[nl - 1] - lv[0]) / (trex_source_dims(src)[2] - 1), rerr);
            if (all_nan)
                cli_warn("%llu step(s) are entirely NaN; they are stored as code 0",
                         (unsigned long long)all_nan);
            rc = 0;
        }
    }
    trex_writer_destroy(w);
    trex_source_close(src);
    write_opts_free(&cv.wo);
    free_list(cv.list, cv.ninputs);
    return rc;
}
