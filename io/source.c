/* Input sources of a conversion: raw files (plain or gzip-compressed,
 * told apart by gzip's magic), NRRD files (raw or gzip, attached or
 * detached) and NIfTI files (.nii, .nii.gz, .hdr/.img), one step per file
 * or 4-D with time last.
 * Inputs are opened read-only and never modified. */
#include "formats.h"
#include "io_priv.h"
#include "nrrd.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <zlib.h>

struct input {
    char *path;          /* the file named by the user */
    char *data_path;     /* where the voxels are (detached NRRD) */
    int fd;
    gzFile gz;           /* gzip encoding; fd then unused */
    uint64_t offset;     /* of the first voxel (raw) */
    uint64_t stride;     /* from one step to the next (raw) */
    int flip;            /* its byte order is not the first input's */
    uint64_t gz_pos;     /* uncompressed position (gzip) */
    uint64_t gz_skip;    /* uncompressed bytes before the first voxel */
    uint32_t first_step, nsteps;
    struct trex_lib_reader lib; /* lib.read: a library reads the voxels */
    double *times;       /* its steps' times (malloc'd), or NULL */
};

struct trex_source {
    uint32_t dims[3], steps;
    enum trex_dtype type;      /* as read: stype, or float when expanding */
    int swap, have_spacing;
    enum trex_dtype stype;     /* as stored in the files */
    int sswap;
    int expand;                /* missing values are read as NaN (type is float) */
    struct trex_missing miss;  /* in stored units */
    double *times;             /* each step's time (NaN: unknown), or NULL */
    char time_units[64];
    char name[64], units[64];  /* the variable's, as the first input says */
    /* uneven z levels (NetCDF depth), resampled to dims[2] uniform planes */
    double *zc;                /* the nz_in original coordinates */
    uint32_t nz_in;
    double dz;                 /* the uniform spacing, as |coordinate| steps */
    double *win[2];            /* two original planes (as doubles) ... */
    int64_t win_key[2];        /* ... and which: step * 2^32 + level, -1 none */
    double *prev_out;          /* the last resampled plane, for the error */
    int64_t prev_key;
    double resample_err;       /* the largest |original - resampled| seen */
    double spacing[3], origin[3], direction[9];
    double scale, shift;       /* value = scale * stored + shift */
    char note[320];
    const char *format;        /* of the first input */
    uint64_t plane_bytes, step_bytes;
    size_t n;
    struct input *in;
    struct trex_source_fn fn;  /* fn.rows != NULL: a function source */
};

static int host_big(void)
{
    const uint16_t one = 1;
    return *(const unsigned char *)&one == 0;
}

void trex_source_close(struct trex_source *s)
{
    if (!s)
        return;
    free(s->zc);
    free(s->times);
    free(s->win[0]);
    free(s->win[1]);
    free(s->prev_out);
    for (size_t i = 0; i < s->n; i++) {
        if (s->in[i].lib.close)
            s->in[i].lib.close(s->in[i].lib.ctx);
        if (s->in[i].gz)
            gzclose(s->in[i].gz);
        if (s->in[i].fd >= 0)
            close(s->in[i].fd);
        free(s->in[i].path);
        free(s->in[i].data_path);
        free(s->in[i].times);
    }
    free(s->in);
    free(s);
}

static int open_ro(const char *path, uint64_t *size, struct trex_err *e)
{
    return trex_open_input(path, 0, size, e);
}

/* Byte offset after skipping `lines` lines starting at `off`. */
static int skip_lines(int fd, uint64_t *off, uint64_t lines, const char *path,
                      struct trex_err *e)
{
    char buf[4096];
    while (lines > 0) {
        ssize_t r = pread(fd, buf, sizeof buf, (off_t)*off);
        if (r <= 0)
            return trex_err_set(e, -EINVAL, "%s: line skip runs past the end of the file",
                                path);
        for (ssize_t i = 0; i < r && lines > 0; i++)
            if (buf[i] == '\n') {
                lines--;
                *off += (uint64_t)i + 1;
                goto next;
            }
        *off += (uint64_t)r;
        continue;
    next:;
    }
    return 0;
}

static int open_nrrd(struct trex_source *s, struct input *in, int first,
                     struct trex_err *e)
{
    uint64_t fsize;
    int fd = open_ro(in->path, &fsize, e);
    if (fd < 0)
        return fd;
    char *hb = malloc(65536);
    if (!hb) {
        close(fd);
        return trex_err_set(e, -ENOMEM, "%s: out of memory", in->path);
    }
    ssize_t got = pread(fd, hb, 65536, 0);
    if (got < 0) {
        int r = trex_err_set(e, -errno, "%s: read failed: %s", in->path, strerror(errno));
        free(hb);
        close(fd);
        return r;
    }
    struct trex_nrrd h;
    int r = trex_nrrd_parse(hb, (size_t)got, (uint64_t)got == fsize, in->path, &h, e);
    free(hb);
    if (r < 0) {
        close(fd);
        return r;
    }
    for (int a = 0; a < 3; a++)
        if (h.sizes[a] > TREX_MAX_DIM) {
            close(fd);
            return trex_err_set(e, -EINVAL, "%s: size %llu on axis %d exceeds the limit of %u",
                                in->path, (unsigned long long)h.sizes[a], a, TREX_MAX_DIM);
        }
    uint32_t dims[3] = {(uint32_t)h.sizes[0], (uint32_t)h.sizes[1], (uint32_t)h.sizes[2]};
    if (first) {
        memcpy(s->dims, dims, sizeof dims);
        s->type = h.type;
        s->swap = trex_dtype_size(h.type) > 1 && h.big_endian != host_big();
        memcpy(s->spacing, h.spacing, sizeof s->spacing);
        memcpy(s->origin, h.origin, sizeof s->origin);
        memcpy(s->direction, h.direction, sizeof s->direction);
        s->have_spacing = 1;
        s->plane_bytes = (uint64_t)dims[0] * dims[1] * trex_dtype_size(h.type);
        s->step_bytes = s->plane_bytes * dims[2]; /* the parser checked overflow */
    } else if (memcmp(dims, s->dims, sizeof dims) || h.type != s->type ||
               (trex_dtype_size(h.type) > 1 && h.big_endian != host_big()) != s->swap) {
        close(fd);
        return trex_err_set(e, -EINVAL,
                            "%s: dims or type differ from the first input (%ux%ux%u %s)",
                            in->path, s->dims[0], s->dims[1], s->dims[2],
                            trex_dtype_name(s->type));
    }
    in->nsteps = (uint32_t)h.sizes[3];
    in->stride = s->step_bytes;
    uint64_t data_size = fsize, off = h.header_bytes;
    if (h.data_file[0]) {
        close(fd);
        if (!(in->data_path = trex_path_beside(in->path, h.data_file)))
            return trex_err_set(e, -ENOMEM, "%s: out of memory", in->path);
        fd = open_ro(in->data_path, &data_size, e);
        if (fd < 0)
            return fd;
        off = 0;
    }
    const char *dp = in->data_path ? in->data_path : in->path;
    uint64_t bytes = s->step_bytes * in->nsteps;
    if (h.encoding == TREX_NRRD_GZIP) {
        /* Skips count in the compressed stream for lines, uncompressed for
         * bytes (as teem does); the gzip stream starts after the lines. */
        r = skip_lines(fd, &off, h.line_skip, dp, e);
        if (r < 0) {
            close(fd);
            return r;
        }
        if (lseek(fd, (off_t)off, SEEK_SET) < 0) {
            close(fd);
            return trex_err_set(e, -errno, "%s: seek failed", dp);
        }
        in->gz = gzdopen(fd, "rb");
        if (!in->gz) {
            close(fd);
            return trex_err_set(e, -ENOMEM, "%s: cannot start gzip decoding", dp);
        }
        gzbuffer(in->gz, 1 << 20);
        in->fd = -1;
        /* zlib would pass data that is not gzip through unchanged */
        if (gzdirect(in->gz))
            return trex_err_set(e, -EINVAL, "%s: encoding is gzip but the data is not gzip",
                                dp);
        in->gz_skip = h.byte_skip;
        in->gz_pos = 0;
        return 0;
    }
    r = skip_lines(fd, &off, h.line_skip, dp, e);
    if (r < 0) {
        close(fd);
        return r;
    }
    off += h.byte_skip;
    if (data_size < off || data_size - off != bytes) {
        close(fd);
        return trex_err_set(e, -EINVAL,
                            "%s: data is %llu bytes but the header says %llu (%ux%ux%ux%u %s)",
                            dp, (unsigned long long)(data_size < off ? 0 : data_size - off),
                            (unsigned long long)bytes, dims[0], dims[1], dims[2], in->nsteps,
                            trex_dtype_name(h.type));
    }
    in->fd = fd;
    in->offset = off;
    return 0;
}

/* The input holding step `step`. */
void trex_hdr_release(struct trex_hdr_info *h)
{
    if (h->lib.close)
        h->lib.close(h->lib.ctx);
    free(h->data_path);
    free(h->times);
    free(h->zc);
    memset(h, 0, sizeof *h);
}

static struct input *input_of(struct trex_source *s, uint32_t step)
{
    size_t i = 0;
    while (i + 1 < s->n && step >= s->in[i + 1].first_step)
        i++;
    return &s->in[i];
}

/* The uncompressed size mod 2^32 in a gzip file's trailer, or -1 if the
 * file does not start with gzip's magic. */
static int64_t gzip_isize(int fd, uint64_t size)
{
    unsigned char mg[2], tl[4];
    if (size < 18 || pread(fd, mg, 2, 0) != 2 || mg[0] != 0x1f || mg[1] != 0x8b ||
        pread(fd, tl, 4, (off_t)size - 4) != 4)
        return -1;
    return (int64_t)((uint32_t)tl[0] | (uint32_t)tl[1] << 8 | (uint32_t)tl[2] << 16 |
                     (uint32_t)tl[3] << 24);
}

/* A header format's input (formats.h): the geometry of the first, the
 * same dims, type and scaling for the others, and its data file opened
 * (gzip or plain) with its size checked against the header. */
static int open_header_input(struct trex_source *s, struct input *in, int first,
                             const char *fmt, const struct trex_source_opts *o,
                             struct trex_err *e)
{
    struct trex_hdr_info h;
    int r = !strcmp(fmt, "netcdf") ? trex_netcdf_header(in->path, o->var, &h, e)
            : !strcmp(fmt, "vti")  ? trex_vti_header(in->path, o->var, &h, e)
            : !strcmp(fmt, "hdf5") ? trex_hdf5_header(in->path, o->dataset, &h, e)
                                   : trex_nifti_header(in->path, &h, e);
    if (r < 0)
        return r;
    in->data_path = h.data_path;
    in->lib = h.lib;
    in->times = h.times; /* owned by the input from here on */
    int swap = trex_dtype_size(h.type) > 1 && h.big_endian != host_big();
    if (first) {
        uint64_t v;
        if (trex_mul_u64(&v, h.dims[0], h.dims[1]) < 0 || trex_mul_u64(&v, v, h.dims[2]) < 0 ||
            trex_mul_u64(&v, v, trex_dtype_size(h.type)) < 0 ||
            trex_mul_u64(&v, v, h.nsteps) < 0)
            return trex_err_set(e, -EOVERFLOW, "%s: dims %ux%ux%ux%u overflow 64 bits", in->path,
                                h.dims[0], h.dims[1], h.dims[2], h.nsteps);
        memcpy(s->dims, h.dims, sizeof s->dims);
        s->type = h.type;
        s->swap = swap;
        memcpy(s->spacing, h.spacing, sizeof s->spacing);
        memcpy(s->origin, h.origin, sizeof s->origin);
        memcpy(s->direction, h.direction, sizeof s->direction);
        s->have_spacing = 1;
        s->scale = h.scale;
        s->shift = h.shift;
        s->miss = h.missing;
        s->zc = h.zc;
        h.zc = NULL;
        memcpy(s->note, h.note, sizeof s->note);
        memcpy(s->name, h.name, sizeof s->name);
        memcpy(s->units, h.units, sizeof s->units);
        s->plane_bytes = (uint64_t)h.dims[0] * h.dims[1] * trex_dtype_size(h.type);
        s->step_bytes = s->plane_bytes * h.dims[2];
    } else if (memcmp(h.dims, s->dims, sizeof h.dims) || h.type != s->type) {
        return trex_err_set(e, -EINVAL,
                            "%s: dims or type (%ux%ux%u %s) differ from the first input's "
                            "(%ux%ux%u %s)",
                            in->path, h.dims[0], h.dims[1], h.dims[2], trex_dtype_name(h.type),
                            s->dims[0], s->dims[1], s->dims[2], trex_dtype_name(s->type));
    } else if (h.scale != s->scale || h.shift != s->shift) {
        free(h.zc);
        return trex_err_set(e, -EINVAL,
                            "%s: its value scaling (%g x + %g) differs from the first input's "
                            "(%g x + %g)",
                            in->path, h.scale, h.shift, s->scale, s->shift);
    } else if (!h.zc != !s->zc || (h.zc && memcmp(h.zc, s->zc, sizeof *h.zc * h.dims[2]))) {
        free(h.zc);
        return trex_err_set(e, -EINVAL, "%s: its z levels differ from the first input's",
                            in->path);
    }
    free(h.zc);
    in->flip = swap != s->swap; /* classic NetCDF, then netCDF-4 */
    in->nsteps = h.nsteps;
    if (h.time_units[0] && !s->time_units[0])
        memcpy(s->time_units, h.time_units, sizeof s->time_units);
    in->stride = h.step_stride ? h.step_stride : s->step_bytes;
    if (in->lib.read || in->lib.rows)
        return 0;
    uint64_t size, want;
    if (trex_mul_u64(&want, in->stride, h.nsteps - 1) < 0 ||
        (want += h.offset + s->step_bytes) < h.offset + s->step_bytes)
        return trex_err_set(e, -EOVERFLOW, "%s: data size overflows 64 bits", in->path);
    struct trex_err why;
    int fd = open_ro(in->data_path, &size, &why);
    if (fd < 0 && strcmp(in->data_path, in->path))
        return trex_err_set(e, fd, "%s: its image file: %s", in->path, why.msg);
    if (fd < 0)
        return trex_err_set(e, fd, "%s", why.msg);
    in->fd = fd;
    int64_t isize = gzip_isize(fd, size);
    if (isize >= 0) {
        if ((uint32_t)isize != (uint32_t)want)
            return trex_err_set(e, -EINVAL,
                                "%s: gzip data is not the %llu bytes the header says (%ux%ux%ux%u "
                                "%s after %llu; its trailer says %llu, mod 2^32): truncated?",
                                in->data_path, (unsigned long long)want, s->dims[0], s->dims[1],
                                s->dims[2], h.nsteps, trex_dtype_name(s->type),
                                (unsigned long long)h.offset, (unsigned long long)isize);
        if (!(in->gz = gzdopen(fd, "rb")))
            return trex_err_set(e, -ENOMEM, "%s: cannot start gzip decoding", in->data_path);
        gzbuffer(in->gz, 1 << 20);
        in->fd = -1;
        in->gz_skip = h.offset;
        return 0;
    }
    if (size < want || (size != want && !h.more_after))
        return trex_err_set(e, -EINVAL,
                            "%s: data is %llu bytes but the header says %llu (%ux%ux%ux%u %s "
                            "after %llu)%s",
                            in->data_path, (unsigned long long)size, (unsigned long long)want,
                            s->dims[0], s->dims[1], s->dims[2], h.nsteps,
                            trex_dtype_name(s->type), (unsigned long long)h.offset,
                            size < want ? ": truncated" : "");
    in->offset = h.offset;
    return 0;
}

static size_t ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), k = strlen(suffix);
    return n >= k && !strcasecmp(s + n - k, suffix);
}

const char *trex_format_of(const char *path)
{
    static const char *const nifti[] = {".nii", ".nii.gz", ".hdr", ".hdr.gz", ".img", ".img.gz"};
    static const char *const netcdf[] = {".nc", ".nc4", ".cdf", ".netcdf"};
    static const char *const hdf5[] = {".h5", ".hdf5", ".he5", ".hdf"};
    if (ends_with(path, ".vti"))
        return "vti";
    if (ends_with(path, ".pvd"))
        return "pvd";
    for (size_t i = 0; i < sizeof nifti / sizeof nifti[0]; i++)
        if (ends_with(path, nifti[i]))
            return "nifti";
    for (size_t i = 0; i < sizeof netcdf / sizeof netcdf[0]; i++)
        if (ends_with(path, netcdf[i]))
            return "netcdf";
    /* the magic of a regular file (never blocking on a FIFO: the open
     * that follows names what it is) */
    for (size_t i = 0; i < sizeof hdf5 / sizeof hdf5[0]; i++)
        if (ends_with(path, hdf5[i]))
            return "hdf5";
    unsigned char m[8] = {0};
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    struct stat st;
    if (fd >= 0) {
        if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || pread(fd, m, 8, 0) != 8)
            m[0] = 0;
        close(fd);
    }
    if (!memcmp(m, "CDF", 3) && (m[3] == 1 || m[3] == 2 || m[3] == 5))
        return "netcdf";
    if (!memcmp(m, "\x89HDF\r\n\x1a\n", 8))
        return "hdf5";
    return "nrrd";
}

static int missing_rules(const struct trex_missing *m)
{
    return m->nvalues || m->lo > -INFINITY || m->hi < INFINITY;
}

/* After every input is open: what the user says is missing (physical
 * units) joins what the files say (stored units), and with any rule the
 * source reads floats, missing voxels as NaN. */
static int settle_missing(struct trex_source *s, const struct trex_missing *user,
                          double dz_want, struct trex_err *e)
{
    s->stype = s->type;
    s->sswap = s->swap;
    if (user) {
        struct trex_missing *m = &s->miss;
        for (unsigned i = 0; i < user->nvalues; i++) {
            if (m->nvalues == TREX_MAX_MISSING)
                return trex_err_set(e, -EINVAL, "more than %d missing values", TREX_MAX_MISSING);
            m->values[m->nvalues++] = (user->values[i] - s->shift) / s->scale;
        }
        double lo = (user->lo - s->shift) / s->scale, hi = (user->hi - s->shift) / s->scale;
        if (user->lo > -INFINITY)
            m->lo = fmax(m->lo, lo);
        if (user->hi < INFINITY)
            m->hi = fmin(m->hi, hi);
    }
    if (s->zc) {
        /* uneven levels: the finest step (or the one asked for), over the
         * same span, read as floats */
        uint32_t n = s->dims[2];
        double span = fabs(s->zc[n - 1] - s->zc[0]), dmin = INFINITY;
        for (uint32_t k = 1; k < n; k++)
            dmin = fmin(dmin, fabs(s->zc[k] - s->zc[k - 1]));
        if (dz_want > 0)
            dmin = dz_want;
        double m = ceil(span / dmin - 1e-9) + 1;
        if (!(m <= TREX_MAX_DIM))
            return trex_err_set(e, -EINVAL,
                                "uneven z levels over %g at a spacing of %g would make %.0f "
                                "planes (at most %u)",
                                span, dmin, m, TREX_MAX_DIM);
        s->nz_in = n;
        s->dims[2] = (uint32_t)m;
        s->dz = span / (m - 1);
        s->spacing[2] = s->dz;
        s->win_key[0] = s->win_key[1] = s->prev_key = -1;
        size_t plane = (size_t)s->dims[0] * s->dims[1] * sizeof(double);
        if (!(s->win[0] = malloc(plane)) || !(s->win[1] = malloc(plane)) ||
            !(s->prev_out = malloc(plane)))
            return trex_err_set(e, -ENOMEM, "out of memory for resampling the z levels");
    } else if (!missing_rules(&s->miss))
        return 0;
    s->expand = 1;
    s->type = trex_dtype_size(s->stype) <= 2 || s->stype == TREX_DT_F32 ? TREX_DT_F32
                                                                           : TREX_DT_F64;
    s->swap = 0;
    return 0;
}

int trex_source_open(const char *const *paths, size_t n, const struct trex_raw_desc *raw,
                     struct trex_source **out, struct trex_err *e)
{
    struct trex_source_opts o = {.raw = raw};
    return trex_source_open_opts(paths, n, &o, out, e);
}

/* ParaView collections among the inputs become the files they list. */
static int expand_pvd(const char *const *paths, size_t n, char ***out, double **tout,
                      size_t *nout, struct trex_err *e)
{
    char **all = NULL;
    double *at = NULL;
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        char **f = NULL;
        double *ft = NULL;
        size_t m = 1;
        int r = 0;
        if (!strcmp(trex_format_of(paths[i]), "pvd"))
            r = trex_pvd_list(paths[i], &f, &ft, &m, e);
        char **na = r < 0 ? NULL : realloc(all, (k + m) * sizeof *all);
        if (na)
            all = na;
        double *nt = na ? realloc(at, (k + m) * sizeof *at) : NULL;
        if (nt)
            at = nt;
        if (!na || !nt) {
            if (r == 0)
                r = trex_err_set(e, -ENOMEM, "out of memory");
            for (size_t j = 0; f && j < m; j++)
                free(f[j]);
            free(f);
            free(ft);
            for (size_t j = 0; j < k; j++)
                free(all[j]);
            free(all);
            free(at);
            return r;
        }
        for (size_t j = 0; j < m; j++) {
            at[k] = ft ? ft[j] : NAN; /* a file given as such: no time */
            all[k++] = f ? f[j] : strdup(paths[i]);
        }
        free(f);
        free(ft);
    }
    *out = all;
    *tout = at;
    *nout = k;
    return 0;
}

int trex_source_open_opts(const char *const *paths, size_t n, const struct trex_source_opts *o,
                          struct trex_source **out, struct trex_err *e)
{
    const struct trex_raw_desc *raw = o->raw;
    *out = NULL;
    int any_pvd = 0;
    for (size_t i = 0; !raw && i < n; i++)
        any_pvd |= !strcmp(trex_format_of(paths[i]), "pvd");
    if (any_pvd) {
        char **list = NULL;
        double *times = NULL;
        size_t m = 0;
        int r = expand_pvd(paths, n, &list, &times, &m, e);
        if (r < 0)
            return r;
        struct trex_err why;
        struct trex_source_opts o2 = *o;
        o2.times = times;
        r = trex_source_open_opts((const char *const *)list, m, &o2, out, &why);
        free(times);
        if (r < 0) { /* the collection the file came from, then the file */
            const char *pvd = NULL;
            for (size_t i = 0; i < n && !pvd; i++)
                if (!strcmp(trex_format_of(paths[i]), "pvd"))
                    pvd = paths[i];
            trex_err_set(e, r, "%s: %s", pvd, why.msg);
        }
        for (size_t i = 0; i < m; i++)
            free(list[i]);
        free(list);
        if (r == 0)
            (*out)->format = "pvd";
        return r;
    }
    if (n == 0)
        return trex_err_set(e, -EINVAL, "no input files");
    struct trex_source *s = calloc(1, sizeof *s);
    if (!s || !(s->in = calloc(n, sizeof *s->in))) {
        free(s);
        return trex_err_set(e, -ENOMEM, "out of memory");
    }
    for (size_t i = 0; i < n; i++)
        s->in[i].fd = -1;
    s->n = n;
    s->scale = 1;
    s->format = "raw";
    s->miss.lo = -INFINITY;
    s->miss.hi = INFINITY;
    int r = 0;
    if (raw) {
        s->type = raw->type;
        s->swap = trex_dtype_size(raw->type) > 1 && raw->big_endian != host_big();
        memcpy(s->dims, raw->dims, sizeof s->dims);
        for (int a = 0; a < 3; a++)
            s->spacing[a] = 1;
    }
    trex_direction_identity(s->direction);
    for (size_t i = 0; i < n; i++) {
        struct input *in = &s->in[i];
        if (!(in->path = strdup(paths[i]))) {
            r = trex_err_set(e, -ENOMEM, "out of memory");
            goto fail;
        }
        if (raw) {
            uint64_t size;
            int fd = open_ro(in->path, &size, e);
            if (fd < 0) {
                r = fd;
                goto fail;
            }
            in->fd = fd;
            in->offset = raw->header_bytes;
            in->nsteps = 1; /* so stride is not used */
            /* gzip-compressed raw: the magic 1f 8b; --header-bytes count
             * in the uncompressed data */
            int64_t gzs = gzip_isize(fd, size);
            int gz = gzs >= 0;
            uint32_t isize = gz ? (uint32_t)gzs : 0;
            if (i == 0) {
                uint64_t v;
                if (trex_mul_u64(&v, s->dims[0], s->dims[1]) < 0 ||
                    trex_mul_u64(&v, v, s->dims[2]) < 0 ||
                    trex_mul_u64(&v, v, trex_dtype_size(s->type)) < 0) {
                    r = trex_err_set(e, -EOVERFLOW, "%s: dims %ux%ux%u overflow 64 bits",
                                     in->path, s->dims[0], s->dims[1], s->dims[2]);
                    goto fail;
                }
                s->plane_bytes = (uint64_t)s->dims[0] * s->dims[1] * trex_dtype_size(s->type);
                s->step_bytes = v;
            }
            uint64_t want = raw->header_bytes + s->step_bytes;
            if (gz) {
                /* the trailer holds the uncompressed size mod 2^32 */
                if (isize != (uint32_t)want) {
                    r = trex_err_set(e, -EINVAL,
                                     "%s: gzip data is not the %llu bytes %ux%ux%u %s%s needs "
                                     "(its trailer says %llu, mod 2^32): truncated, or wrong "
                                     "--dims or --type?",
                                     in->path, (unsigned long long)want, s->dims[0], s->dims[1],
                                     s->dims[2], trex_dtype_name(s->type),
                                     raw->header_bytes ? " plus header" : "",
                                     (unsigned long long)isize);
                    goto fail;
                }
                if (!(in->gz = gzdopen(fd, "rb"))) {
                    r = trex_err_set(e, -ENOMEM, "%s: cannot start gzip decoding", in->path);
                    goto fail;
                }
                gzbuffer(in->gz, 1 << 20);
                in->fd = -1;
                in->gz_skip = raw->header_bytes;
                in->gz_pos = 0;
                in->offset = 0;
            } else if (want < raw->header_bytes || raw->header_bytes > size) {
                r = trex_err_set(e, -EINVAL,
                                 "%s: --header-bytes %llu is more than the whole file (%llu bytes)",
                                 in->path, (unsigned long long)raw->header_bytes,
                                 (unsigned long long)size);
                goto fail;
            }
            if (!gz && size != want) {
                r = trex_err_set(e, -EINVAL,
                                 "%s: file is %llu bytes but %ux%ux%u %s%s needs %llu%s", in->path,
                                 (unsigned long long)size, s->dims[0], s->dims[1], s->dims[2],
                                 trex_dtype_name(s->type),
                                 raw->header_bytes ? " plus header" : "",
                                 (unsigned long long)want,
                                 size < want ? " (truncated?)" : " (wrong --dims or --type?)");
                goto fail;
            }
            for (int a = 0; a < 3 && i == 0; a++)
                if (s->dims[a] > TREX_MAX_DIM) {
                    r = trex_err_set(e, -EINVAL, "%s: --dims %u on axis %d exceeds the limit of %u",
                                     in->path, s->dims[a], a, TREX_MAX_DIM);
                    goto fail;
                }

        } else {
            const char *fmt = trex_format_of(in->path);
            if (i == 0)
                s->format = fmt;
            if (!strcmp(fmt, "nifti") || !strcmp(fmt, "netcdf") || !strcmp(fmt, "hdf5") ||
                !strcmp(fmt, "vti"))
                r = open_header_input(s, in, i == 0, fmt, o, e);
            else
                r = open_nrrd(s, in, i == 0, e);
            if (r < 0)
                goto fail;
        }
        in->first_step = s->steps;
        if (s->steps + (uint64_t)in->nsteps > TREX_MAX_STEPS) {
            r = trex_err_set(e, -EINVAL, "%s: more than %u steps in all", in->path,
                             TREX_MAX_STEPS);
            goto fail;
        }
        s->steps += in->nsteps;
    }
    if ((r = settle_missing(s, o->missing, o->dz, e)) < 0)
        goto fail;
    /* each step's time: from the files (NetCDF's time coordinate), or the
     * collection's timesteps (one step per file) */
    int any = 0;
    for (size_t i = 0; i < n; i++)
        any |= s->in[i].times != NULL || (o->times && o->times[i] == o->times[i]);
    if (any) {
        if (!(s->times = malloc(sizeof(double) * s->steps))) {
            r = trex_err_set(e, -ENOMEM, "out of memory");
            goto fail;
        }
        for (size_t i = 0; i < n; i++)
            for (uint32_t k = 0; k < s->in[i].nsteps; k++)
                s->times[s->in[i].first_step + k] =
                    s->in[i].times ? s->in[i].times[k] : o->times ? o->times[i] : NAN;
    }
    *out = s;
    return 0;
fail:
    trex_source_close(s);
    return r;
}

const uint32_t *trex_source_dims(const struct trex_source *s) { return s->dims; }
uint32_t trex_source_steps(const struct trex_source *s) { return s->steps; }
enum trex_dtype trex_source_dtype(const struct trex_source *s) { return s->type; }
enum trex_dtype trex_source_stored_dtype(const struct trex_source *s) { return s->stype; }
int trex_source_swap(const struct trex_source *s) { return s->swap; }
uint64_t trex_source_bytes(const struct trex_source *s) { return s->step_bytes * s->steps; }

int trex_source_geometry(const struct trex_source *s, double spacing[3], double origin[3],
                         double direction[9])
{
    for (int a = 0; a < 3; a++) {
        spacing[a] = s->have_spacing ? s->spacing[a] : 1;
        origin[a] = s->have_spacing ? s->origin[a] : 0;
    }
    memcpy(direction, s->direction, sizeof s->direction);
    return s->have_spacing;
}

int trex_source_scale(const struct trex_source *s, double *scale, double *shift)
{
    *scale = s->scale;
    *shift = s->shift;
    return s->scale != 1 || s->shift != 0;
}

const char *trex_source_format(const struct trex_source *s) { return s->format; }

const char *trex_source_variable(const struct trex_source *s, const char **units)
{
    *units = s->units;
    return s->name;
}

const double *trex_source_times(const struct trex_source *s, const char **units)
{
    *units = s->time_units;
    return s->times;
}

uint32_t trex_source_levels(const struct trex_source *s, const double **coords, double *err)
{
    *coords = s->zc;
    *err = s->resample_err * s->scale;
    return s->zc ? s->nz_in : 0;
}

const char *trex_source_note(const struct trex_source *s) { return s->note[0] ? s->note : NULL; }

static int gz_fail(struct input *in, const char *what, struct trex_err *e)
{
    int zerr = 0;
    const char *msg = gzerror(in->gz, &zerr);
    if (msg && !strncmp(msg, "<fd:", 4) && strstr(msg, ": "))
        msg = strstr(msg, ": ") + 2; /* zlib's name for a gzdopen'ed fd */
    const char *dp = in->data_path ? in->data_path : in->path;
    if (zerr == Z_OK || zerr == Z_STREAM_END || zerr == Z_BUF_ERROR)
        return trex_err_set(e, -EINVAL, "%s: gzip data ends early (%s)", dp, what);
    return trex_err_set(e, -EINVAL, "%s: gzip data is corrupted: %s", dp, msg ? msg : "?");
}

int trex_source_open_fn(const struct trex_source_fn *fn, struct trex_source **out,
                        struct trex_err *e)
{
    *out = NULL;
    if (!fn->rows || !fn->steps || !fn->dims[0] || !fn->dims[1] || !fn->dims[2] ||
        !trex_dtype_size(fn->type))
        return trex_err_set(e, -EINVAL, "a function source needs rows, steps, dims and a type");
    struct trex_source *s = calloc(1, sizeof *s);
    if (!s)
        return trex_err_set(e, -ENOMEM, "out of memory");
    s->fn = *fn;
    s->scale = 1;
    s->format = "function";
    memcpy(s->dims, fn->dims, sizeof s->dims);
    s->steps = fn->steps;
    s->type = s->stype = fn->type;
    s->miss.lo = -INFINITY;
    s->miss.hi = INFINITY;
    s->have_spacing = 1;
    for (int a = 0; a < 3; a++) {
        s->spacing[a] = fn->spacing[a] > 0 ? fn->spacing[a] : 1;
        s->origin[a] = fn->origin[a];
    }
    static const double zero[9];
    if (memcmp(fn->direction, zero, sizeof zero))
        memcpy(s->direction, fn->direction, sizeof s->direction);
    else
        trex_direction_identity(s->direction);
    s->plane_bytes = (uint64_t)s->dims[0] * s->dims[1] * trex_dtype_size(s->type);
    s->step_bytes = s->plane_bytes * s->dims[2];
    *out = s;
    return 0;
}

int trex_source_begin_step(struct trex_source *s, uint32_t t, struct trex_err *e)
{
    return s->fn.begin_step ? s->fn.begin_step(s->fn.ctx, t, e) : 0;
}

static int read_stored_planes(struct trex_source *s, uint32_t step, uint32_t z, uint32_t nz,
                              void *buf, struct trex_err *e);

/* The stored values at the start of buf become the type read, missing
 * ones NaN (in place, from the end: the type read is at least as wide). */
static void expand(const struct trex_source *s, void *buf, size_t n)
{
    if (s->expand)
        trex_missing_expand(&s->miss, s->stype, s->sswap, buf, n, s->type);
}

/* Original level k of step `step` as doubles (missing: NaN) in one of the
 * two window planes; its index, or -1 with e set. */
static int orig_plane(struct trex_source *s, uint32_t step, uint32_t k, struct trex_err *e)
{
    int64_t key = (int64_t)step << 32 | k;
    for (int i = 0; i < 2; i++)
        if (s->win_key[i] == key)
            return i;
    /* replace the plane that is not the level below k (reads go upwards) */
    int w = s->win_key[0] == key - 1 ? 1 : 0;
    int r = read_stored_planes(s, step, k, 1, s->win[w], e);
    if (r < 0) {
        s->win_key[w] = -1;
        return -1;
    }
    trex_missing_expand(&s->miss, s->stype, s->sswap, s->win[w],
                        (size_t)s->dims[0] * s->dims[1], TREX_DT_F64);
    s->win_key[w] = key;
    return w;
}

/* Resampled plane j of step `step` into out (type s->type): linear along z
 * between the two levels around it, a missing neighbour taken as the
 * renderers take one (the other's value where its weight is at least one
 * half, else missing).  With the plane before it at hand, the error at an
 * original level between the two is measured. */
static int resampled_plane(struct trex_source *s, uint32_t step, uint32_t j, void *out,
                           struct trex_err *e)
{
    uint32_t n = s->nz_in;
    double u = j * s->dz, c0 = s->zc[0];
    uint32_t k = 0;
    while (k + 2 < n && fabs(s->zc[k + 1] - c0) <= u)
        k++;
    double rk = fabs(s->zc[k] - c0), rk1 = fabs(s->zc[k + 1] - c0);
    double t = (u - rk) / (rk1 - rk);
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    int a = orig_plane(s, step, k, e);
    if (a < 0)
        return -EIO;
    int b = orig_plane(s, step, k + 1, e);
    if (b < 0)
        return -EIO;
    const double *pa = s->win[a], *pb = s->win[b];
    size_t np = (size_t)s->dims[0] * s->dims[1];
    int64_t key = (int64_t)step << 32 | j;
    /* an original level strictly between plane j - 1 and j: level k */
    int measure = j > 0 && s->prev_key == key - 1 && rk > u - s->dz && rk < u;
    double sw = measure ? (rk - (u - s->dz)) / s->dz : 0, err = 0;
    for (size_t i = 0; i < np; i++) {
        double va = pa[i], vb = pb[i], v;
        if (va == va && vb == vb)
            v = va + t * (vb - va);
        else if (va == va)
            v = t <= 0.5 ? va : NAN;
        else if (vb == vb)
            v = t >= 0.5 ? vb : NAN;
        else
            v = NAN;
        if (measure) {
            double back = s->prev_out[i] + sw * (v - s->prev_out[i]);
            if (va == va && back == back)
                err = fmax(err, fabs(va - back));
        }
        if (s->type == TREX_DT_F32)
            ((float *)out)[i] = (float)v;
        else
            ((double *)out)[i] = v;
        s->prev_out[i] = v;
    }
    s->prev_key = key;
    s->resample_err = fmax(s->resample_err, err);
    return 0;
}

int trex_source_read_planes(struct trex_source *s, uint32_t step, uint32_t z, uint32_t nz,
                            void *buf, struct trex_err *e)
{
    if (s->zc) {
        if (step >= s->steps || z > s->dims[2] || nz > s->dims[2] - z)
            return trex_err_set(e, -ERANGE, "planes %u+%u of step %u out of range", z, nz, step);
        size_t pb = (size_t)s->dims[0] * s->dims[1] * trex_dtype_size(s->type);
        for (uint32_t j = 0; j < nz; j++) {
            int r = resampled_plane(s, step, z + j, (char *)buf + j * pb, e);
            if (r < 0)
                return r;
        }
        return 0;
    }
    int r = read_stored_planes(s, step, z, nz, buf, e);
    if (r == 0)
        expand(s, buf, (size_t)nz * s->dims[0] * s->dims[1]);
    return r;
}

/* An input in the other byte order than the first is turned to its order. */
static void flip(const struct trex_source *s, const struct input *in, void *buf, size_t n)
{
    if (!in->flip)
        return;
    size_t w = trex_dtype_size(s->stype); /* as stored: before expand() */
    unsigned char *p = buf;
    for (size_t i = 0; i < n; i++, p += w)
        for (size_t a = 0; a < w / 2; a++) {
            unsigned char t = p[a];
            p[a] = p[w - 1 - a];
            p[w - 1 - a] = t;
        }
}

static int read_input_planes(struct trex_source *s, struct input *in, uint32_t step, uint32_t z,
                             uint32_t nz, void *buf, struct trex_err *e);

static int read_stored_planes(struct trex_source *s, uint32_t step, uint32_t z, uint32_t nz,
                              void *buf, struct trex_err *e)
{
    if (step >= s->steps || z > s->dims[2] || nz > s->dims[2] - z)
        return trex_err_set(e, -ERANGE, "planes %u+%u of step %u out of range", z, nz, step);
    if (s->fn.rows) {
        for (uint32_t k = 0; k < nz; k++) {
            int r = s->fn.rows(s->fn.ctx, step, z + k, 0, s->dims[1],
                               (char *)buf + k * s->plane_bytes, e);
            if (r < 0)
                return r;
        }
        return 0;
    }
    struct input *in = input_of(s, step);
    int r = read_input_planes(s, in, step, z, nz, buf, e);
    if (r == 0)
        flip(s, in, buf, (size_t)nz * s->dims[0] * s->dims[1]);
    return r;
}

/* Planes [z, z + nz) of step `step` from input `in`, as it stores them. */
static int read_input_planes(struct trex_source *s, struct input *in, uint32_t step, uint32_t z,
                             uint32_t nz, void *buf, struct trex_err *e)
{
    if (in->lib.rows) {
        for (uint32_t k = 0; k < nz; k++) {
            int r = in->lib.rows(in->lib.ctx, step - in->first_step, z + k, 0, s->dims[1],
                                 (char *)buf + k * s->plane_bytes, e, in->path);
            if (r < 0)
                return r;
        }
        return 0;
    }
    if (in->lib.read)
        return in->lib.read(in->lib.ctx, step - in->first_step, z, nz, buf, e, in->path);
    uint64_t off = (uint64_t)(step - in->first_step) * in->stride + z * s->plane_bytes;
    uint64_t len = nz * s->plane_bytes;
    if (in->gz) {
        uint64_t want = in->gz_skip + off;
        if (want < in->gz_pos) {
            if (gzrewind(in->gz) < 0)
                return gz_fail(in, "rewind", e);
            in->gz_pos = 0;
        }
        char tmp[65536];
        while (in->gz_pos < want) {
            uint64_t k = want - in->gz_pos < sizeof tmp ? want - in->gz_pos : sizeof tmp;
            int got = gzread(in->gz, tmp, (unsigned)k);
            if (got <= 0)
                return gz_fail(in, "while skipping", e);
            in->gz_pos += (uint64_t)got;
        }
        uint64_t done = 0;
        while (done < len) {
            uint64_t k = len - done > (1u << 30) ? (1u << 30) : len - done;
            int got = gzread(in->gz, (char *)buf + done, (unsigned)k);
            if (got <= 0)
                return gz_fail(in, "while reading voxels", e);
            done += (uint64_t)got;
            in->gz_pos += (uint64_t)got;
        }
        /* After the last voxel the stream must end cleanly, which is where
         * zlib checks the CRC and length in the gzip trailer. */
        if (in->gz_pos == in->gz_skip + (uint64_t)in->nsteps * s->step_bytes) {
            int got = gzread(in->gz, tmp, 1);
            if (got > 0)
                return trex_err_set(e, -EINVAL, "%s: gzip data is longer than the header says",
                                    in->data_path ? in->data_path : in->path);
            int zerr = 0;
            gzerror(in->gz, &zerr);
            if (got < 0 || zerr != Z_OK)
                return gz_fail(in, "in the gzip trailer", e);
        }
        return 0;
    }
    int r = trex_full_pread(in->fd, buf, len, in->offset + off);
    if (r < 0)
        return trex_err_set(e, r, "%s: read failed: %s", in->data_path ? in->data_path : in->path,
                            r == -ENODATA ? "file is truncated" : strerror(-r));
    return 0;
}

int trex_source_seekable(const struct trex_source *s)
{
    if (s->zc) /* resampled planes are made in order */
        return 0;
    for (size_t i = 0; i < s->n; i++)
        if (s->in[i].gz || s->in[i].lib.read)
            return 0;
    return 1;
}

int trex_source_read_rows(struct trex_source *s, uint32_t step, uint32_t z, uint32_t y,
                          uint32_t ny, void *buf, struct trex_err *e)
{
    if (step >= s->steps || z >= s->dims[2] || y > s->dims[1] || ny > s->dims[1] - y)
        return trex_err_set(e, -ERANGE, "rows %u+%u of plane %u of step %u out of range", y, ny,
                            z, step);
    if (s->fn.rows)
        return s->fn.rows(s->fn.ctx, step, z, y, ny, buf, e);
    struct input *in = input_of(s, step);
    if (in->gz || in->lib.read || s->zc)
        return trex_err_set(e, -ESPIPE, "%s: %s cannot be read out of order", in->path,
                            in->gz ? "gzip data" : s->zc ? "uneven z levels" : "this format");
    uint64_t row = s->plane_bytes / s->dims[1];
    uint64_t off = (uint64_t)(step - in->first_step) * in->stride + z * s->plane_bytes + y * row;
    int r = in->lib.rows ? in->lib.rows(in->lib.ctx, step - in->first_step, z, y, ny, buf, e,
                                        in->path)
                         : trex_full_pread(in->fd, buf, ny * row, in->offset + off);
    if (r < 0 && in->lib.rows)
        return r;
    if (r < 0)
        return trex_err_set(e, r, "%s: read failed: %s", in->data_path ? in->data_path : in->path,
                            r == -ENODATA ? "file is truncated" : strerror(-r));
    flip(s, in, buf, (size_t)ny * s->dims[0]);
    expand(s, buf, (size_t)ny * s->dims[0]);
    return 0;
}
