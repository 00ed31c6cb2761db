/* trex export: one step (or a box of it) back out as raw voxels, NRRD,
 * NIfTI, NetCDF-4, HDF5 or VTK image data, in the store's geometry.
 * Memory: one layer of bricks of the box, in the output type. */
#include "commands.h"
#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char usage_text[] =
    "usage: trex export STORE -t STEP -o FILE.raw|.nrrd|.nii|.nc|.h5|.vti\n"
    "                   [--box X0,Y0,Z0,X1,Y1,Z1]\n"
    "                   [--type u8|u16|f32|f64|i8|i16|u32|i32] [--values] [--fill V]\n"
    "                   [--force]\n"
    "\n"
    "Writes step STEP (0-based) of the store, or the box of voxels\n"
    "[X0,X1) x [Y0,Y1) x [Z0,Z1) of it, x fastest.  --type u8 or u16 writes the\n"
    "stored codes (u8 only for 8-bit stores); f32 and f64 write the dequantized\n"
    "physical values (the centre of each code's bin); i8, i16, u32 and i32 write\n"
    "the values as integers, and only where every value present is an integer in\n"
    "that type's range (a store converted exactly from integer input: its values\n"
    "come back bit for bit); --values makes u8 and u16 values too.  Default: the\n"
    "store's own code type.  Missing voxels (no data) are code 0 as codes, NaN\n"
    "as f32/f64 values, and --fill V in any type.\n"
    "\n"
    "The name's ending picks the format, each with the box's geometry:\n"
    "  .nrrd      attached NRRD header: spacing, origin, space directions\n"
    "  .nii       NIfTI-1: sform and qform; codes of a linear map carry it as\n"
    "             scl_slope/scl_inter, so readers see values\n"
    "  .nc .nc4   NetCDF-4: the variable (the store's name, else \"values\") over\n"
    "             coordinate variables z, y, x (a flipped axis decreasing; an\n"
    "             oblique or permuted direction cannot be said, and is dropped\n"
    "             with a warning), time with its units, units, _FillValue for\n"
    "             missing voxels, scale_factor/add_offset on codes\n"
    "  .h5 .hdf5  HDF5: dataset /NAME with attributes spacing, origin, direction,\n"
    "             units, _FillValue, scale_factor/add_offset, time\n"
    "  .vti       VTK XML image data (raw appended, Origin, Spacing, Direction);\n"
    "             VTK has no value scaling: use --type f32 for values\n"
    "  other      raw, little-endian\n"
    "The file is written under a temporary name and renamed when complete; an\n"
    "existing file is replaced only with --force.\n";

/* The NRRD spelling of an output type. */
static const char *nrrd_type(enum trex_dtype t)
{
    static const char *const names[TREX_DT_COUNT] = {
        [TREX_DT_U8] = "uint8",   [TREX_DT_I8] = "int8",   [TREX_DT_U16] = "uint16",
        [TREX_DT_I16] = "int16",  [TREX_DT_U32] = "uint32", [TREX_DT_I32] = "int32",
        [TREX_DT_F32] = "float",  [TREX_DT_F64] = "double"};
    return names[t];
}

/* What the command line asks for. */
struct export_args {
    const char *store, *out, *type, *box;
    uint32_t step;
    int force, values;
    int have_fill;
    double fill;              /* --fill: what missing voxels become */
};

/* -1: go on; else the exit status. */
static int export_parse(int argc, char **argv, struct export_args *x)
{
    static const struct option opts[] = {{"step", required_argument, NULL, 't'},
                                         {"output", required_argument, NULL, 'o'},
                                         {"box", required_argument, NULL, 'b'},
                                         {"type", required_argument, NULL, 'T'},
                                         {"force", no_argument, NULL, 'f'},
                                         {"values", no_argument, NULL, 'V'},
                                         {"fill", required_argument, NULL, 'F'},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    memset(x, 0, sizeof *x);
    int have_step = 0, c;
    while ((c = getopt_long(argc, argv, "ht:o:", opts, NULL)) != -1) {
        switch (c) {
        case 't':
            if (parse_u32(optarg, 0, UINT32_MAX, &x->step) < 0)
                return cli_error("-t: expected a step number, got '%s'", optarg);
            have_step = 1;
            break;
        case 'o':
            x->out = optarg;
            if (cli_path_arg("-o", optarg) < 0)
                return 2;
            break;
        case 'b':
            x->box = optarg;
            break;
        case 'T':
            x->type = optarg;
            break;
        case 'f':
            x->force = 1;
            break;
        case 'V':
            x->values = 1;
            break;
        case 'F':
            if (parse_double(optarg, &x->fill) < 0 && strcmp(optarg, "nan"))
                return cli_error("--fill: expected a number or nan, got '%s'", optarg);
            if (!strcmp(optarg, "nan"))
                x->fill = NAN;
            x->have_fill = 1;
            break;
        case 'h':
            fputs(usage_text, stdout);
            return 0;
        default:
            fputs(usage_text, stderr);
            return 2;
        }
    }
    if (optind + 1 != argc || !x->out || !have_step) {
        fputs(usage_text, stderr);
        return 2;
    }
    x->store = argv[optind];
    return -1;
}

/* What is written: the box [b0, b1), the output type, the values. */
struct export_plan {
    uint32_t b0[3], b1[3];
    enum trex_dtype ot;        /* u8 and u16 without --values: the codes */
    size_t osz;
    unsigned char *lut;        /* values: each code's value, osz bytes each; else NULL */
};

/* 0, or -1 after printing the error. */
static int export_plan(const struct export_args *x, struct trex_store *s,
                       const struct trex_manifest *m, struct export_plan *pl)
{
    const struct trex_geom *g = &m->geom;
    const char *dir = x->store, *box_arg = x->box, *type = x->type;
    memset(pl, 0, sizeof *pl);
    if (x->step >= m->steps) {
        cli_error("%s: step %u does not exist (the store has steps 0..%u)", dir, x->step,
                  m->steps - 1);
        return -1;
    }
    uint32_t b0[3] = {0, 0, 0}, b1[3] = {g->dims[0], g->dims[1], g->dims[2]};
    if (box_arg) {
        char *parts[7];
        int n = split_list(box_arg, parts, 7);
        int bad = n != 6;
        for (int i = 0; i < n; i++) {
            if (!bad && parse_u32(parts[i], 0, UINT32_MAX, i < 3 ? &b0[i] : &b1[i - 3]) < 0)
                bad = 1;
            free(parts[i]);
        }
        for (int a = 0; a < 3 && !bad; a++)
            bad = !(b0[a] < b1[a] && b1[a] <= g->dims[a]);
        if (bad) {
            cli_error("--box: expected X0,Y0,Z0,X1,Y1,Z1 with 0 <= X0 < X1 <= %u, "
                      "Y0 < Y1 <= %u, Z0 < Z1 <= %u; got '%s'",
                      g->dims[0], g->dims[1], g->dims[2], box_arg);
            return -1;
        }
    }
    enum trex_dtype ot = g->bits == 8 ? TREX_DT_U8 : TREX_DT_U16;
    if (type) {
        ot = TREX_DT_COUNT;
        for (int i = 0; i < TREX_DT_COUNT; i++)
            if (!strcmp(type, trex_dtype_name((enum trex_dtype)i)))
                ot = (enum trex_dtype)i;
        if (ot == TREX_DT_COUNT) {
            cli_error("--type: expected u8, u16, f32, f64, i8, i16, u32 or i32, got '%s'", type);
            return -1;
        }
        if (ot == TREX_DT_U8 && g->bits > 8 && !x->values) {
            cli_error("--type u8: the store has %u-bit codes; use u16 or f32", g->bits);
            return -1;
        }
    }
    pl->ot = ot;
    pl->osz = trex_dtype_size(ot);
    memcpy(pl->b0, b0, sizeof b0);
    memcpy(pl->b1, b1, sizeof b1);
    if ((ot == TREX_DT_U8 || ot == TREX_DT_U16) && !x->values)
        return 0; /* the codes */
    if (!(pl->lut = calloc((size_t)m->map.qmax + 1, pl->osz)))
        return cli_error("out of memory"), -1;
    /* integer types: every code present must be an integer value in range
     * (codes no voxel has are left 0) */
    uint32_t qlo, qhi;
    trex_store_codes_present(s, &qlo, &qhi);
    for (uint32_t q = 0; q <= m->map.qmax; q++) {
        double v = trex_qmap_value(&m->map, q);
        if (q < m->map.first) { /* missing: --fill, else NaN (float types) */
            v = x->have_fill ? x->fill : NAN;
            if (trex_dtype_put(ot, v, pl->lut + (size_t)q * pl->osz) < 0 && q >= qlo) {
                cli_error("%s: the store has missing voxels, and --type %s cannot hold %s; give "
                          "--fill V (a %s value) or use f32 or f64 (NaN)",
                          dir, type, x->have_fill ? "that --fill" : "NaN", type);
                return -1;
            }
            continue;
        }
        if (trex_dtype_put(ot, v, pl->lut + (size_t)q * pl->osz) < 0 && q >= qlo && q <= qhi) {
            cli_error("%s: --type %s: code %u is the value %.17g, not an integer in %s's range "
                      "(the store's map [%g, %g] over %u codes is not exact for it); use f32 or "
                      "f64", dir, type, q, v, type, m->map.lo, m->map.hi, m->map.qmax + 1);
            return -1;
        }
    }
    return 0;
}

/* The output format, by the name's ending. */
enum out_kind { OUT_RAW, OUT_NRRD, OUT_NII, OUT_NC, OUT_H5, OUT_VTI };

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), k = strlen(suffix);
    return n > k && !strcmp(s + n - k, suffix);
}

static enum out_kind out_kind(const char *out)
{
    return ends_with(out, ".nrrd")                              ? OUT_NRRD
           : ends_with(out, ".nii")                             ? OUT_NII
           : ends_with(out, ".nc") || ends_with(out, ".nc4")    ? OUT_NC
           : ends_with(out, ".h5") || ends_with(out, ".hdf5")   ? OUT_H5
           : ends_with(out, ".vti")                             ? OUT_VTI
                                                                : OUT_RAW;
}

/* VTK's name of an output type. */
static const char *vtk_type(enum trex_dtype t)
{
    static const char *const names[TREX_DT_COUNT] = {
        [TREX_DT_U8] = "UInt8",   [TREX_DT_I8] = "Int8",   [TREX_DT_U16] = "UInt16",
        [TREX_DT_I16] = "Int16",  [TREX_DT_U32] = "UInt32", [TREX_DT_I32] = "Int32",
        [TREX_DT_F32] = "Float32", [TREX_DT_F64] = "Float64"};
    return names[t];
}

/* s with XML's special characters as entities (an attribute's value). */
static void xml_attr(FILE *f, const char *s)
{
    for (; *s; s++)
        switch (*s) {
        case '&': fputs("&amp;", f); break;
        case '<': fputs("&lt;", f); break;
        case '>': fputs("&gt;", f); break;
        case '"': fputs("&quot;", f); break;
        default: fputc(*s, f);
        }
}

/* What the box is, for every header: its voxel 0 in the world, the linear
 * map of codes (slope 0: values, or a log map), what missing voxels are. */
static void box_meta(const struct export_args *x, const struct trex_manifest *m,
                     const struct export_plan *pl, struct trex_export_meta *em)
{
    memset(em, 0, sizeof *em);
    double ijk[3] = {pl->b0[0], pl->b0[1], pl->b0[2]};
    for (int a = 0; a < 3; a++)
        em->dims[a] = pl->b1[a] - pl->b0[a];
    em->type = pl->ot;
    memcpy(em->spacing, m->spacing, sizeof em->spacing);
    memcpy(em->direction, m->direction, sizeof em->direction);
    trex_index_to_world(m->spacing, m->origin, m->direction, ijk, em->origin);
    em->variable = m->variable;
    em->units = m->units;
    if (!pl->lut && m->map.kind == TREX_MAP_LINEAR) {
        em->scale = (m->map.hi - m->map.lo) / (m->map.qmax - m->map.first);
        em->offset = m->map.lo - em->scale * m->map.first; /* code `first` is lo */
        if (em->scale == 0)
            em->scale = 1; /* a constant map: every code is lo */
    }
    if (m->map.first) { /* the store has a missing code: what it becomes */
        unsigned char fv[8];
        em->fill = !pl->lut ? 0 : x->have_fill ? x->fill : NAN;
        /* NaN in an integer type: no voxel is missing (export_plan) */
        em->has_fill = trex_dtype_put(pl->ot, em->fill, fv) == 0;
    }
    em->levels = m->levels;
    em->nlevels = m->nlevels;
    em->time = m->times ? m->times[x->step] : NAN;
    em->time_units = m->time_units;
}

/* The header of the FILE formats into f. */
static int write_header(const struct export_args *x, const struct trex_manifest *m,
                        const struct export_plan *pl, const struct trex_export_meta *em,
                        enum out_kind kind, FILE *f)
{
    const uint32_t *b0 = pl->b0, *b1 = pl->b1, *bd = em->dims;
    const double *o = em->origin, *d = m->direction;
    struct trex_err e;
    if (kind == OUT_NRRD) {
        /* each axis's step as a vector (direction times spacing) */
        double v[3][3];
        for (int a = 0; a < 3; a++)
            for (int r = 0; r < 3; r++)
                v[a][r] = d[3 * r + a] * m->spacing[a];
        fprintf(f,
                "NRRD0004\n# trex export of %s step %u box %u,%u,%u,%u,%u,%u\n"
                "type: %s\ndimension: 3\nsizes: %u %u %u\nendian: little\nencoding: raw\n"
                "space dimension: 3\nspace directions: (%.17g,%.17g,%.17g) (%.17g,%.17g,%.17g) "
                "(%.17g,%.17g,%.17g)\n"
                "space origin: (%.17g,%.17g,%.17g)\n",
                x->store, x->step, b0[0], b0[1], b0[2], b1[0], b1[1], b1[2], nrrd_type(pl->ot),
                bd[0], bd[1], bd[2], v[0][0], v[0][1], v[0][2], v[1][0], v[1][1], v[1][2],
                v[2][0], v[2][1], v[2][2], o[0], o[1], o[2]);
        /* the uneven levels the store was resampled from, as a key/value */
        if (m->nlevels) {
            fprintf(f, "trex original z levels:=");
            for (uint32_t i = 0; i < m->nlevels; i++)
                fprintf(f, "%s%.17g", i ? " " : "", m->levels[i]);
            fprintf(f, "\n");
        }
        fprintf(f, "\n");
    } else if (kind == OUT_NII) {
        double slope = em->scale, inter = em->offset;
        if (!pl->lut && m->map.kind != TREX_MAP_LINEAR)
            cli_warn("%s: a log map cannot be NIfTI scaling; the file holds the codes", x->out);
        unsigned char hdr[TREX_NIFTI_HEADER_BYTES];
        if (trex_nifti_encode(bd, pl->ot, m->spacing, o, d, slope, inter, hdr, &e) < 0)
            return cli_error("%s: %s", x->out, e.msg), -1;
        fwrite(hdr, 1, sizeof hdr, f);
    } else if (kind == OUT_VTI) {
        if (!pl->lut)
            cli_warn("%s: VTK has no value scaling: the file holds the store's codes (--type "
                     "f32 writes values)",
                     x->out);
        const char *name = m->variable[0] ? m->variable : "values";
        fprintf(f,
                "<?xml version=\"1.0\"?>\n<!-- trex export of step %u box "
                "%u,%u,%u,%u,%u,%u -->\n"
                "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                "header_type=\"UInt64\">\n"
                "  <ImageData WholeExtent=\"0 %u 0 %u 0 %u\" Origin=\"%.17g %.17g %.17g\" "
                "Spacing=\"%.17g %.17g %.17g\"\n"
                "   Direction=\"%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\">\n"
                "    <Piece Extent=\"0 %u 0 %u 0 %u\">\n      <PointData Scalars=\"",
                x->step, b0[0], b0[1], b0[2], b1[0], b1[1], b1[2], bd[0] - 1, bd[1] - 1,
                bd[2] - 1, o[0], o[1], o[2], m->spacing[0], m->spacing[1], m->spacing[2], d[0],
                d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8], bd[0] - 1, bd[1] - 1, bd[2] - 1);
        xml_attr(f, name);
        fprintf(f, "\">\n        <DataArray type=\"%s\" Name=\"", vtk_type(pl->ot));
        xml_attr(f, name);
        fprintf(f, "\" format=\"appended\" offset=\"0\"/>\n      </PointData>\n    </Piece>\n"
                   "  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _");
        uint64_t bytes = (uint64_t)bd[0] * bd[1] * bd[2] * pl->osz;
        fwrite(&bytes, sizeof bytes, 1, f); /* little-endian host */
    }
    return 0;
}

/* The box, layer by layer, into f or the library writer lw (then f is
 * NULL), after the header and before the footer.  0, or -1 after printing
 * the error (f is closed, lw abandoned, in every case). */
static int export_body(const struct export_args *x, struct trex_store *s,
                       const struct export_plan *pl, FILE *f, struct trex_lib_writer *lw,
                       const char *tmp)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = &m->geom;
    const char *out = x->out;
    enum out_kind kind = out_kind(out);
    const uint32_t *b0 = pl->b0, *b1 = pl->b1;
    size_t osz = pl->osz;
    const unsigned char *lut = pl->lut;
    uint32_t bx = b1[0] - b0[0], by = b1[1] - b0[1];
    struct trex_export_meta em;
    box_meta(x, m, pl, &em);
    struct trex_err e;
    int err = 0;
    if (f && write_header(x, m, pl, &em, kind, f) < 0)
        err = 1;
    /* One layer of bricks at a time, z ascending. */
    size_t row = (size_t)bx * osz, plane = row * by, lvox = (size_t)bx * by * g->brick[2];
    unsigned char *slab = malloc(plane * g->brick[2]);
    uint16_t *codes = malloc(lvox * sizeof *codes);
    if (!err && (!slab || !codes)) {
        cli_error("%s: out of memory", out);
        err = 1;
    }
    for (uint32_t kz = b0[2] / g->brick[2]; kz * g->brick[2] < b1[2] && !err; kz++) {
        uint32_t lo[3] = {b0[0], b0[1], kz * g->brick[2] > b0[2] ? kz * g->brick[2] : b0[2]};
        uint32_t hi[3] = {b1[0], b1[1],
                          (kz + 1) * g->brick[2] < b1[2] ? (kz + 1) * g->brick[2] : b1[2]};
        int r = trex_store_read_box(s, x->step, lo, hi, codes, &cli_interrupted, &e);
        if (r == -EINTR)
            cli_error("%s: interrupted; nothing written", out);
        else if (r < 0)
            cli_error("%s", e.msg);
        size_t n = (size_t)bx * by * (hi[2] - lo[2]);
        for (size_t i = 0; r == 0 && i < n; i++) {
            if (lut)
                memcpy(slab + osz * i, lut + osz * codes[i], osz);
            else if (pl->ot == TREX_DT_U8)
                slab[i] = (unsigned char)codes[i];
            else
                memcpy(slab + 2 * i, &codes[i], 2);
        }
        if (r < 0)
            err = 1;
        else if (lw && lw->write(lw->ctx, lo[2] - b0[2], hi[2] - lo[2], slab, &e) < 0) {
            cli_error("%s: %s", out,
                      !strncmp(e.msg, tmp, strlen(tmp)) ? e.msg + strlen(tmp) + 2 : e.msg);
            err = 1;
        } else if (f && fwrite(slab, plane, hi[2] - lo[2], f) != hi[2] - lo[2]) {
            cli_error("%s: write failed: %s", out, strerror(errno));
            err = 1;
        }
    }
    free(slab);
    free(codes);
    if (f && !err && kind == OUT_VTI)
        fputs("\n  </AppendedData>\n</VTKFile>\n", f);
    if (lw) {
        if (lw->close(lw->ctx, err, &e) < 0 && !err) {
            cli_error("%s: %s", out,
                      !strncmp(e.msg, tmp, strlen(tmp)) ? e.msg + strlen(tmp) + 2 : e.msg);
            err = 1;
        }
        return err ? -1 : 0;
    }
    if (!err && (fflush(f) != 0 || ferror(f))) {
        cli_error("%s: write failed: %s", out, strerror(errno));
        err = 1;
    }
    fclose(f);
    return err ? -1 : 0;
}

/* Writes the export under a temporary name next to x->out and renames it
 * into place: the file appears whole or not at all.  The exit status. */
static int export_file(const struct export_args *x, struct trex_store *s,
                       const struct export_plan *pl)
{
    char *tmp = NULL;
    if (!x->force && access(x->out, F_OK) == 0)
        return cli_error("%s: already exists (use --force to replace it)", x->out);
    if (asprintf(&tmp, "%s.tmp-%d", x->out, (int)getpid()) < 0)
        return cli_error("out of memory");
    cli_catch_signals(); /* from here on, an interrupt removes the temporary */
    int rc = 1, fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
        cli_error("%s: cannot create: %s", x->out, strerror(errno));
        free(tmp);
        return 1;
    }
    enum out_kind kind = out_kind(x->out);
    FILE *f = NULL;
    struct trex_lib_writer lw;
    if (kind == OUT_NC || kind == OUT_H5) {
        /* the library replaces the (empty) temporary trex made its own */
        struct trex_export_meta em;
        struct trex_err e;
        box_meta(x, trex_store_manifest(s), pl, &em);
        int warn = 0;
        int r = kind == OUT_NC ? trex_netcdf_export(tmp, &em, &lw, &warn, &e)
                               : trex_hdf5_export(tmp, &em, &lw, &e);
        if (r < 0) {
            cli_error("%s: %s", x->out,
                      !strncmp(e.msg, tmp, strlen(tmp)) ? e.msg + strlen(tmp) + 2 : e.msg);
            goto done;
        }
        if (warn)
            cli_warn("%s: the store's direction is not a flip of the axes, which NetCDF "
                     "coordinates cannot say: written along the grid's own axes (.nrrd or "
                     ".nii keep it)",
                     x->out);
    } else if (!(f = fdopen(dup(fd), "wb"))) {
        cli_error("%s: out of memory", x->out);
        goto done;
    } else
        setvbuf(f, NULL, _IOFBF, 1 << 20);
    if (export_body(x, s, pl, f, f ? NULL : &lw, tmp) < 0) /* closes f or lw */
        goto done;
    int closed = close(fd) == 0;
    /* synced by name: a library may have made the file anew */
    fd = open(tmp, O_RDONLY | O_CLOEXEC);
    int synced = fd >= 0 && fsync(fd) == 0;
    if (!synced || !closed) {
        cli_error("%s: write failed: %s", x->out, strerror(errno));
        goto done;
    }
    if (cli_interrupted) { /* the last moment to stop without an output */
        cli_error("%s: interrupted; nothing written", x->out);
        goto done;
    }
    if (rename(tmp, x->out) < 0) {
        cli_error("%s: cannot rename into place: %s", x->out, strerror(errno));
        goto done;
    }
    rc = 0;
done:
    if (fd >= 0)
        close(fd);
    if (rc)
        unlink(tmp);
    free(tmp);
    return rc;
}

int cmd_export(int argc, char **argv)
{
    struct export_args x;
    int rc = export_parse(argc, argv, &x);
    if (rc >= 0)
        return rc;
    struct trex_err e;
    struct trex_store *s;
    if (trex_store_open(x.store, &s, &e) < 0)
        return cli_error("%s", e.msg);
    struct export_plan pl;
    rc = export_plan(&x, s, trex_store_manifest(s), &pl) < 0 ? 1 : export_file(&x, s, &pl);
    free(pl.lut);
    trex_store_close(s);
    return rc;
}
