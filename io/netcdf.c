/* NetCDF input (classic, 64-bit offset, CDF-5 and netCDF-4) through
 * libnetcdf: one variable of 1 to 3 spatial dimensions, with an optional
 * leading time dimension (the unlimited one, or one named "time" or whose
 * coordinate's units say "since") as the steps.  CF conventions:
 * scale_factor/add_offset scale the values; _FillValue, missing_value and
 * valid_min/valid_max/valid_range (in stored units) mean missing;
 * coordinate variables give spacing, origin and, where they decrease, a
 * flipped axis.  The library reads (it is not thread-safe: source.c reads
 * library inputs in order from one thread). */
#include "formats.h"
#include "io_priv.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <netcdf.h>

struct ncin {
    int ncid, varid;
    int has_time;
    size_t nsp;                /* spatial dimensions (1..3) */
    size_t len[4];             /* the variable's dims, NetCDF order */
};

static int nc_read(void *ctx, uint32_t step, uint32_t z, uint32_t nz, void *buf,
                   struct trex_err *e, const char *path)
{
    struct ncin *n = ctx;
    size_t start[4] = {0}, count[4];
    size_t k = 0;
    if (n->has_time) {
        start[k] = step;
        count[k++] = 1;
    }
    /* the slowest spatial dim is z when there are three; with fewer, z is 0 */
    for (size_t d = 0; d < n->nsp; d++, k++) {
        count[k] = n->len[k];
        if (d == 0 && n->nsp == 3) {
            start[k] = z;
            count[k] = nz;
        }
    }
    int st = nc_get_vara(n->ncid, n->varid, start, count, buf);
    if (st != NC_NOERR)
        return trex_err_set(e, -EIO, "%s: reading step %u, planes %u..%u: %s", path, step, z,
                            z + nz - 1, nc_strerror(st));
    return 0;
}

static void nc_close_in(void *ctx)
{
    struct ncin *n = ctx;
    if (n) {
        nc_close(n->ncid);
        free(n);
    }
}

static int type_of(nc_type t, int is_unsigned, enum trex_dtype *out)
{
    switch (t) {
    case NC_BYTE: *out = is_unsigned ? TREX_DT_U8 : TREX_DT_I8; return 0;
    case NC_UBYTE: *out = TREX_DT_U8; return 0;
    case NC_SHORT: *out = is_unsigned ? TREX_DT_U16 : TREX_DT_I16; return 0;
    case NC_USHORT: *out = TREX_DT_U16; return 0;
    case NC_INT: *out = is_unsigned ? TREX_DT_U32 : TREX_DT_I32; return 0;
    case NC_UINT: *out = TREX_DT_U32; return 0;
    case NC_FLOAT: *out = TREX_DT_F32; return 0;
    case NC_DOUBLE: *out = TREX_DT_F64; return 0;
    default: return -1;
    }
}

/* A numeric attribute's values (at most cap); the count, 0 if absent. */
static size_t att_doubles(int ncid, int varid, const char *name, double *v, size_t cap)
{
    nc_type t;
    size_t len;
    if (nc_inq_att(ncid, varid, name, &t, &len) != NC_NOERR || t == NC_CHAR || t == NC_STRING ||
        len == 0 || len > 64)
        return 0;
    double tmp[64];
    if (nc_get_att_double(ncid, varid, name, tmp) != NC_NOERR)
        return 0;
    size_t n = len < cap ? len : cap;
    memcpy(v, tmp, n * sizeof *v);
    return n;
}

/* A text attribute into buf ("" if absent or not text). */
static void att_text(int ncid, int varid, const char *name, char *buf, size_t cap)
{
    nc_type t;
    size_t len;
    buf[0] = 0;
    if (nc_inq_att(ncid, varid, name, &t, &len) != NC_NOERR || t != NC_CHAR || len >= cap)
        return;
    if (nc_get_att_text(ncid, varid, name, buf) != NC_NOERR)
        len = 0;
    buf[len] = 0;
}

/* The coordinate variable of dimension dim: 1-D, numeric, same name. */
static int coord_var(int ncid, int dim, const char *dname)
{
    int v, nd, d0;
    nc_type t;
    if (nc_inq_varid(ncid, dname, &v) != NC_NOERR ||
        nc_inq_var(ncid, v, NULL, &t, &nd, NULL, NULL) != NC_NOERR || nd != 1 ||
        t == NC_CHAR || t == NC_STRING)
        return -1;
    nc_inq_vardimid(ncid, v, &d0);
    return d0 == dim ? v : -1;
}

static int is_time_dim(int ncid, int dim, int unlim[], int nunlim)
{
    for (int i = 0; i < nunlim; i++)
        if (unlim[i] == dim)
            return 1;
    char name[NC_MAX_NAME + 1];
    if (nc_inq_dimname(ncid, dim, name) != NC_NOERR)
        return 0;
    if (!strcasecmp(name, "time") || !strcasecmp(name, "t"))
        return 1;
    int cv = coord_var(ncid, dim, name);
    char units[256];
    if (cv >= 0) {
        att_text(ncid, cv, "units", units, sizeof units);
        if (strstr(units, " since "))
            return 1;
    }
    return 0;
}

/* Spacing, origin and direction sign of one axis from its coordinate
 * variable; 0 (no coordinates: spacing 1), 1, or -EINVAL (uneven). */
static int axis_geometry(int ncid, int dim, size_t n, const char *path, double *spacing,
                         double *origin, double *sign, double **uneven, struct trex_err *e)
{
    char name[NC_MAX_NAME + 1];
    *spacing = 1;
    *origin = 0;
    *sign = 1;
    if (nc_inq_dimname(ncid, dim, name) != NC_NOERR)
        return 0;
    int cv = coord_var(ncid, dim, name);
    if (cv < 0)
        return 0;
    double *c = malloc(n * sizeof *c);
    if (!c)
        return trex_err_set(e, -ENOMEM, "%s: out of memory", path);
    if (nc_get_var_double(ncid, cv, c) != NC_NOERR) {
        free(c);
        return 0;
    }
    for (size_t i = 0; i < n; i++)
        if (!isfinite(c[i])) {
            free(c);
            return trex_err_set(e, -EINVAL, "%s: coordinate variable '%s' has a non-finite value",
                                path, name);
        }
    *origin = c[0];
    if (n > 1) {
        double d = (c[n - 1] - c[0]) / (double)(n - 1), worst = 0;
        for (size_t i = 0; i < n; i++)
            worst = fmax(worst, fabs(c[i] - (c[0] + d * (double)i)));
        if (!(fabs(d) > 0) || worst > 1e-5 * fabs(d)) {
            /* uneven (ocean depth levels): strictly monotonic, and only on
             * the slowest axis, which source.c resamples */
            int up = c[1] > c[0], mono = 1;
            for (size_t i = 1; i < n; i++)
                mono &= up ? c[i] > c[i - 1] : c[i] < c[i - 1];
            if (!uneven || !mono) {
                double d0 = c[1] - c[0];
                free(c);
                return trex_err_set(e, -ENOTSUP,
                                    "%s: coordinate '%s' is uneven (steps from %g; up to %g off "
                                    "a uniform grid)%s",
                                    path, name, d0, worst,
                                    mono ? ": only the slowest axis (z, depth levels) may be "
                                           "uneven"
                                         : " and not monotonic");
            }
            *uneven = c;
            *origin = c[0];
            *spacing = 1;
            *sign = up ? 1 : -1;
            return 1;
        }
        *spacing = fabs(d);
        *sign = d < 0 ? -1 : 1;
    }
    free(c);
    return 1;
}

/* Every variable of 3 or more dimensions, or 2 with a time dimension:
 * "a, b, c" for the message that asks for --var. */
static void candidates(int ncid, char *buf, size_t cap, int *count, int *only)
{
    int nvars = 0;
    buf[0] = 0;
    *count = 0;
    nc_inq_nvars(ncid, &nvars);
    for (int v = 0; v < nvars; v++) {
        int nd;
        char name[NC_MAX_NAME + 1];
        if (nc_inq_var(ncid, v, name, NULL, &nd, NULL, NULL) != NC_NOERR || nd < 3)
            continue;
        size_t k = strlen(buf);
        snprintf(buf + k, cap - k, "%s%s", *count ? ", " : "", name);
        *only = v;
        ++*count;
    }
}

/* ---- classic files: where a variable's data ends ----------------------
 * libnetcdf reads the data of a truncated classic (CDF-1, CDF-2, CDF-5)
 * file as zeros without an error, so the header is walked here (its format
 * is the netCDF "classic format specification") for the variable's begin
 * offset, and the file must reach the end of its last record. */
struct cdf {
    const unsigned char *p, *end;
    int ver;                   /* 1, 2 or 5 */
    int bad;
};

static uint64_t cdf_u(struct cdf *c, int bytes)
{
    uint64_t v = 0;
    if (c->bad || c->end - c->p < bytes) {
        c->bad = 1;
        return 0;
    }
    for (int i = 0; i < bytes; i++)
        v = v << 8 | *c->p++;
    return v;
}

static uint64_t cdf_count(struct cdf *c) { return cdf_u(c, c->ver == 5 ? 8 : 4); }

static void cdf_skip(struct cdf *c, uint64_t n)
{
    if (n > (uint64_t)(c->end - c->p)) { /* before the padding: n may be 2^64 - 1 */
        c->bad = 1;
        return;
    }
    n = (n + 3) & ~(uint64_t)3;
    if (c->bad || (uint64_t)(c->end - c->p) < n)
        c->bad = 1;
    else
        c->p += n;
}

static size_t cdf_tsize(uint64_t t)
{
    static const size_t sz[] = {0, 1, 1, 2, 4, 4, 8, 1, 2, 4, 8, 8};
    return t < sizeof sz / sizeof sz[0] ? sz[t] : 0;
}

/* name: count, then the bytes padded to 4; returns a pointer into the header */
static const unsigned char *cdf_name(struct cdf *c, uint64_t *len)
{
    *len = cdf_count(c);
    const unsigned char *s = c->p;
    cdf_skip(c, *len);
    return c->bad ? NULL : s;
}

static void cdf_atts(struct cdf *c)
{
    uint64_t tag = cdf_u(c, 4), n = cdf_count(c);
    if (tag == 0 && n == 0)
        return;
    if (tag != 0x0C) {
        c->bad = 1;
        return;
    }
    for (uint64_t i = 0; i < n && !c->bad; i++) {
        uint64_t len;
        cdf_name(c, &len);
        size_t ts = cdf_tsize(cdf_u(c, 4));
        uint64_t ne = cdf_count(c);
        if (!ts || ne > (uint64_t)(c->end - c->p)) {
            c->bad = 1;
            return;
        }
        cdf_skip(c, ne * ts);
    }
}

/* Where a classic file holds variable `var`'s data. */
struct cdf_place {
    uint64_t begin;            /* its first byte */
    uint64_t stride;           /* from one record to the next; 0: not a record variable */
};

/* The byte the file must reach for variable `var` (NULL: any) to be
 * whole, in *need (0 when unknown: a streaming file, or var not found),
 * and where var is, in *at when not NULL (begin 0 when unknown).
 * -1 when the header is malformed: a count larger than the bytes left,
 * which libnetcdf would trust with an allocation of that size; -2 when it
 * runs past h[n) but `whole` says h is not the whole file.  A record's size
 * is counted from the variables' shapes, as libnetcdf does (a header's vsize
 * cannot hold more than 4 GiB): each record variable padded to 4 bytes, but
 * not when there is only one. */
static int classic_need(const unsigned char *h, size_t n, int whole, const char *var,
                        uint64_t *need, struct cdf_place *at)
{
    struct cdf c = {h, h + n, 0, 0};
    *need = 0;
    if (at)
        at->begin = at->stride = 0;
    if (n < 4 || memcmp(h, "CDF", 3) || (h[3] != 1 && h[3] != 2 && h[3] != 5))
        return 0;
    c.ver = h[3];
    c.p += 4;
    uint64_t numrecs = cdf_count(&c);
    int streaming = numrecs == (c.ver == 5 ? UINT64_MAX : 0xFFFFFFFFu);
    uint64_t *dlen = NULL, recsize = 0, begin = 0, per = 0, nrec = 0;
    int found = 0, isrec = 0, r = 0;
    uint64_t tag = cdf_u(&c, 4), ndims = cdf_count(&c);
    if (!(tag == 0 && ndims == 0) && (tag != 0x0A || ndims > (uint64_t)(c.end - c.p) / 8)) {
        c.bad = 1;
        goto out;
    }
    if (!(dlen = calloc(ndims ? ndims : 1, sizeof *dlen)))
        return 0;
    for (uint64_t i = 0; i < ndims && !c.bad; i++) {
        uint64_t len;
        cdf_name(&c, &len);
        dlen[i] = cdf_count(&c);
    }
    cdf_atts(&c);
    tag = cdf_u(&c, 4);
    uint64_t nvars = cdf_count(&c);
    if (c.bad || (tag != 0x0B && !(tag == 0 && nvars == 0)) ||
        nvars > (uint64_t)(c.end - c.p) / 16) {
        c.bad = 1;
        goto out;
    }
    for (uint64_t v = 0; v < nvars && !c.bad; v++) {
        uint64_t len;
        const unsigned char *name = cdf_name(&c, &len);
        uint64_t nd = cdf_count(&c), elems = 1;
        if (nd > (uint64_t)(c.end - c.p) / 4) {
            c.bad = 1;
            break;
        }
        int rec = 0;
        for (uint64_t d = 0; d < nd && !c.bad; d++) {
            uint64_t id = cdf_count(&c);
            if (id >= ndims) {
                c.bad = 1;
                break;
            }
            if (dlen[id] == 0 && d == 0)
                rec = 1;
            else if (trex_mul_u64(&elems, elems, dlen[id] ? dlen[id] : 1) < 0)
                c.bad = 1;
        }
        cdf_atts(&c);
        size_t ts = cdf_tsize(cdf_u(&c, 4));
        cdf_count(&c); /* vsize */
        uint64_t b = cdf_u(&c, c.ver == 1 ? 4 : 8), bytes;
        if (!ts || trex_mul_u64(&bytes, elems, ts) < 0 || bytes > UINT64_MAX / 4)
            c.bad = 1;
        if (c.bad)
            break;
        if (rec) {
            recsize += (bytes + 3) & ~(uint64_t)3;
            nrec++;
        }
        if (var && name && len == strlen(var) && !memcmp(name, var, len)) {
            found = 1;
            isrec = rec;
            begin = b;
            per = bytes;
        }
    }
    if (nrec == 1 && isrec)
        recsize = per;
out:
    free(dlen);
    if (c.bad)
        r = whole ? -1 : -2;
    else if (found && !isrec)
        *need = begin + per;
    else if (found && !streaming && numrecs &&
             (trex_mul_u64(need, numrecs - 1, recsize) < 0 || *need > UINT64_MAX - begin - per))
        *need = UINT64_MAX; /* more than any file */
    else if (found && !streaming && numrecs)
        *need += begin + per;
    if (at && *need) {
        at->begin = begin;
        at->stride = isrec ? recsize : 0;
    }
    return r;
}

/* The start of a file (up to 4 MiB) and whether that is all of it. */
static unsigned char *file_head(const char *path, uint64_t size, size_t *n)
{
    *n = size < (4u << 20) ? (size_t)size : (4u << 20);
    unsigned char *b = malloc(*n ? *n : 1);
    int fd = b ? open(path, O_RDONLY | O_CLOEXEC) : -1;
    ssize_t got = fd >= 0 ? pread(fd, b, *n, 0) : -1;
    if (fd >= 0)
        close(fd);
    if (got < 0) {
        free(b);
        return NULL;
    }
    *n = (size_t)got;
    return b;
}

static int netcdf_header(const char *path, const char *var, struct trex_hdr_info *h,
                         struct trex_err *e, int probe);

struct probe_args {
    const char *path, *var;
};

/* The guard's child: the whole parse, and the chunk index read through. */
static int netcdf_probe(void *p)
{
    const struct probe_args *a = p;
    struct trex_hdr_info h;
    struct trex_err e;
    int r = netcdf_header(a->path, a->var, &h, &e, 1);
    if (r == 0)
        trex_hdr_release(&h);
    return r;
}

/* A netCDF-4 file is HDF5, parsed by libhdf5 in a guard's child first
 * (io/guard.c); a classic one trex walks itself before libnetcdf. */
int trex_netcdf_header(const char *path, const char *var, struct trex_hdr_info *h,
                       struct trex_err *e)
{
    unsigned char m[4] = {0};
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    ssize_t got = fd >= 0 ? pread(fd, m, 4, 0) : -1;
    if (fd >= 0)
        close(fd);
    if (got == 4 && memcmp(m, "CDF", 3)) {
        struct probe_args a = {path, var};
        int r = trex_lib_guard(path, "HDF5 (under libnetcdf)", netcdf_probe, &a, e);
        if (r < 0)
            return r;
    }
    return netcdf_header(path, var, h, e, 0);
}

static int netcdf_header(const char *path, const char *var, struct trex_hdr_info *h,
                         struct trex_err *e, int probe)
{
    memset(h, 0, sizeof *h);
    uint64_t size;
    int fd = trex_open_input(path, 0, &size, e);
    if (fd < 0)
        return fd;
    close(fd);
    /* a classic header is walked before the library trusts its counts */
    size_t hn;
    unsigned char *hb = file_head(path, size, &hn);
    uint64_t need;
    int walk = hb ? classic_need(hb, hn, hn == size, NULL, &need, NULL) : 0;
    if (walk == -1) {
        free(hb);
        return trex_err_set(e, -EINVAL,
                            "%s: malformed classic NetCDF header (a count exceeds the file)",
                            path);
    }
    int ncid, st = nc_open(path, NC_NOWRITE, &ncid);
    if (st != NC_NOERR) {
        free(hb);
        return trex_err_set(e, -EINVAL, "%s: not a readable NetCDF file: %s", path,
                            nc_strerror(st));
    }
    int r = 0, varid = -1;
    struct ncin *n = NULL;
    char vname[NC_MAX_NAME + 1] = "";
    if (var) {
        if (nc_inq_varid(ncid, var, &varid) != NC_NOERR) {
            char list[512];
            int count, only;
            candidates(ncid, list, sizeof list, &count, &only);
            r = trex_err_set(e, -EINVAL, "%s: no variable '%s'%s%s", path, var,
                             count ? "; volumes in the file: " : "", list);
            goto fail;
        }
    } else {
        char list[512];
        int count, only = -1;
        candidates(ncid, list, sizeof list, &count, &only);
        if (count != 1) {
            r = trex_err_set(e, -EINVAL, count ? "%s: %d variables could be the volume (%s): "
                                                 "pick one with --var"
                                               : "%s: no variable of 3 or 4 dimensions%.0d%s",
                             path, count, list);
            goto fail;
        }
        varid = only;
    }
    int nd, dims[NC_MAX_VAR_DIMS];
    nc_type t;
    nc_inq_var(ncid, varid, vname, &t, &nd, dims, NULL);
    char uns[16];
    att_text(ncid, varid, "_Unsigned", uns, sizeof uns);
    if (type_of(t, !strcasecmp(uns, "true"), &h->type) < 0) {
        r = trex_err_set(e, -ENOTSUP,
                         "%s: variable '%s' has NetCDF type %d, which is not supported (only "
                         "8-, 16- and 32-bit integers, float and double)",
                         path, vname, (int)t);
        goto fail;
    }
    if (!(n = calloc(1, sizeof *n))) {
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", path);
        goto fail;
    }
    int unlim[NC_MAX_DIMS], nunlim = 0;
    nc_inq_unlimdims(ncid, &nunlim, unlim);
    n->has_time = nd >= 2 && is_time_dim(ncid, dims[0], unlim, nunlim);
    n->nsp = (size_t)nd - (size_t)n->has_time;
    if (nd > 4 || n->nsp < 1 || n->nsp > 3) {
        r = trex_err_set(e, -ENOTSUP,
                         "%s: variable '%s' has %d dimensions%s: only 1 to 3 spatial ones, with "
                         "time first, are supported",
                         path, vname, nd, n->has_time ? " (time first)" : "");
        goto fail;
    }
    for (int d = 0; d < nd; d++)
        nc_inq_dimlen(ncid, dims[d], &n->len[d]);
    h->nsteps = n->has_time ? (uint32_t)(n->len[0] > TREX_MAX_STEPS ? 0 : n->len[0]) : 1;
    if (n->has_time && (n->len[0] == 0 || n->len[0] > TREX_MAX_STEPS)) {
        r = trex_err_set(e, -EINVAL, "%s: variable '%s' has %zu time steps (1..%u)", path, vname,
                         n->len[0], TREX_MAX_STEPS);
        goto fail;
    }
    if (n->has_time) { /* the time coordinate and its units, per step */
        char tname[NC_MAX_NAME + 1];
        int tv = nc_inq_dimname(ncid, dims[0], tname) == NC_NOERR ? coord_var(ncid, dims[0], tname)
                                                                   : -1;
        if (tv >= 0 && (h->times = malloc(sizeof(double) * h->nsteps)) &&
            nc_get_var_double(ncid, tv, h->times) == NC_NOERR)
            att_text(ncid, tv, "units", h->time_units, sizeof h->time_units);
        else {
            free(h->times);
            h->times = NULL;
        }
    }
    trex_direction_identity(h->direction);
    /* trex's x is the fastest (last) NetCDF dimension */
    for (int a = 0; a < 3; a++) {
        h->dims[a] = 1;
        h->spacing[a] = 1;
    }
    for (size_t s = 0; s < n->nsp; s++) {
        int dim = dims[n->has_time + s];
        size_t len = n->len[n->has_time + s];
        int a = (int)(n->nsp - 1 - s);
        if (len == 0 || len > TREX_MAX_DIM) {
            r = trex_err_set(e, -EINVAL, "%s: variable '%s': dimension of size %zu (1..%u)",
                             path, vname, len, TREX_MAX_DIM);
            goto fail;
        }
        h->dims[a] = (uint32_t)len;
        double sign;
        int g = axis_geometry(ncid, dim, len, path, &h->spacing[a], &h->origin[a], &sign,
                              a == 2 && len > 1 ? &h->zc : NULL, e);
        if (g < 0) {
            r = g;
            goto fail;
        }
        h->direction[3 * a + a] = sign;
    }
    /* CF packing and missing values, in stored units */
    double v[8];
    h->scale = att_doubles(ncid, varid, "scale_factor", v, 1) ? v[0] : 1;
    h->shift = att_doubles(ncid, varid, "add_offset", v, 1) ? v[0] : 0;
    struct trex_missing *m = &h->missing;
    m->lo = -INFINITY;
    m->hi = INFINITY;
    size_t k = att_doubles(ncid, varid, "_FillValue", v, 1);
    if (k)
        m->values[m->nvalues++] = v[0];
    else if (h->type == TREX_DT_F32 || h->type == TREX_DT_F64) /* the default fill */
        m->values[m->nvalues++] = h->type == TREX_DT_F32 ? (double)NC_FILL_FLOAT : NC_FILL_DOUBLE;
    k = att_doubles(ncid, varid, "missing_value", v, 8);
    for (size_t i = 0; i < k && m->nvalues < TREX_MAX_MISSING; i++)
        m->values[m->nvalues++] = v[i];
    if (att_doubles(ncid, varid, "valid_range", v, 2) == 2) {
        m->lo = v[0];
        m->hi = v[1];
    }
    if (att_doubles(ncid, varid, "valid_min", v, 1))
        m->lo = v[0];
    if (att_doubles(ncid, varid, "valid_max", v, 1))
        m->hi = v[0];
    /* a classic file must hold the variable's last byte */
    int fmt = 0;
    struct cdf_place at = {0, 0};
    nc_inq_format(ncid, &fmt);
    if (fmt == NC_FORMAT_CLASSIC || fmt == NC_FORMAT_64BIT_OFFSET || fmt == NC_FORMAT_CDF5) {
        /* the same head, walked again for this variable */
        if (!hb || classic_need(hb, hn, hn == size, vname, &need, &at) < 0)
            need = 0;
        if (need > size) {
            r = trex_err_set(e, -EINVAL,
                             "%s: truncated: variable '%s' ends at byte %llu, the file has %llu",
                             path, vname, (unsigned long long)need, (unsigned long long)size);
            goto fail;
        }
    }
    att_text(ncid, varid, "units", h->units, sizeof h->units);
    snprintf(h->name, sizeof h->name, "%s", vname);
    /* Data trex can read itself, from every thread: a classic variable is
     * a big-endian array at `begin` (a record variable one step per
     * record); a netCDF-4 one is an HDF5 dataset (trex_hdf5_direct). */
    if (need && at.begin && (!at.stride || n->has_time) && (h->data_path = strdup(path))) {
        h->offset = at.begin;
        h->step_stride = at.stride;
        h->big_endian = 1;
        h->more_after = 1;
        goto direct;
    }
    if ((fmt == NC_FORMAT_NETCDF4 || fmt == NC_FORMAT_NETCDF4_CLASSIC) && n->nsp == 3) {
        /* a variable named as a dimension but not its coordinates is stored
         * under another name */
        char alt[NC_MAX_NAME + 32];
        snprintf(alt, sizeof alt, "_nc4_non_coord_%s", vname);
        if (trex_hdf5_direct(path, vname, nd, h) || trex_hdf5_direct(path, alt, nd, h))
            goto direct;
    }
    /* a chunk cache holding every chunk one plane touches (up to 1 GiB),
     * so that a chunk spanning many planes is read once per layer of
     * bricks, not once per plane (libnetcdf's default holds a few) */
    int storage;
    size_t chunk[NC_MAX_VAR_DIMS];
    if (nc_inq_var_chunking(ncid, varid, &storage, chunk) == NC_NOERR && storage == NC_CHUNKED) {
        double per = (double)trex_dtype_size(h->type), nch = 1;
        for (int d = 0; d < nd; d++)
            per *= (double)chunk[d];
        /* the chunks across the dims below the plane's (y and x) */
        for (int d = nd - 2; d < nd && d >= 0; d++)
            if (d >= (int)n->has_time)
                nch *= ceil((double)n->len[d] / (double)chunk[d]);
        double bytes = fmin(per * nch * 1.25, 1024.0 * 1048576.0);
        nc_set_var_chunk_cache(ncid, varid, (size_t)bytes, (size_t)fmax(nch * 13, 521), 1.0f);
    }
    if (probe && (fmt == NC_FORMAT_NETCDF4 || fmt == NC_FORMAT_NETCDF4_CLASSIC)) {
        char alt[NC_MAX_NAME + 32];
        snprintf(alt, sizeof alt, "_nc4_non_coord_%s", vname);
        trex_hdf5_touch(path, vname);
        trex_hdf5_touch(path, alt);
    }
    n->ncid = ncid;
    n->varid = varid;
    h->lib.ctx = n;
    h->lib.read = nc_read;
    h->lib.close = nc_close_in;
    free(hb);
    return 0;
direct:
    free(hb);
    free(n);
    nc_close(ncid);
    return 0;
fail:
    free(hb);
    free(n);
    free(h->zc);
    h->zc = NULL;
    free(h->times);
    h->times = NULL;
    nc_close(ncid);
    return r;
}

/* ---- writing ---------------------------------------------------------- */
struct ncout {
    int ncid, varid, has_time;
    nc_type t;
    char *path;
};

static nc_type nc_type_of(enum trex_dtype t)
{
    switch (t) {
    case TREX_DT_U8: return NC_UBYTE;
    case TREX_DT_I8: return NC_BYTE;
    case TREX_DT_U16: return NC_USHORT;
    case TREX_DT_I16: return NC_SHORT;
    case TREX_DT_U32: return NC_UINT;
    case TREX_DT_I32: return NC_INT;
    case TREX_DT_F32: return NC_FLOAT;
    default: return NC_DOUBLE;
    }
}

static int nc_out_write(void *ctx, uint32_t z, uint32_t nz, const void *buf, struct trex_err *e)
{
    struct ncout *o = ctx;
    size_t start[4] = {0}, count[4];
    int k = 0, nd = o->has_time ? 4 : 3;
    if (o->has_time)
        count[k++] = 1;
    start[k] = z;
    count[k] = nz;
    int dims[4];
    nc_inq_vardimid(o->ncid, o->varid, dims);
    for (int d = k + 1; d < nd; d++)
        nc_inq_dimlen(o->ncid, dims[d], &count[d]);
    int st = nc_put_vara(o->ncid, o->varid, start, count, buf);
    if (st != NC_NOERR)
        return trex_err_set(e, -EIO, "%s: writing planes %u..%u: %s", o->path, z, z + nz - 1,
                            nc_strerror(st));
    return 0;
}

static int nc_out_close(void *ctx, int abandon, struct trex_err *e)
{
    struct ncout *o = ctx;
    int st = nc_close(o->ncid), r = 0;
    if (st != NC_NOERR && !abandon)
        r = trex_err_set(e, -EIO, "%s: finishing the file: %s", o->path, nc_strerror(st));
    free(o->path);
    free(o);
    return r;
}

int trex_netcdf_export(const char *path, const struct trex_export_meta *m,
                       struct trex_lib_writer *w, int *warn, struct trex_err *e)
{
    struct ncout *o = calloc(1, sizeof *o);
    if (!o || !(o->path = strdup(path))) {
        free(o);
        return trex_err_set(e, -ENOMEM, "%s: out of memory", path);
    }
    int st = nc_create(path, NC_CLOBBER | NC_NETCDF4, &o->ncid);
    if (st != NC_NOERR) {
        free(o->path);
        free(o);
        return trex_err_set(e, -EIO, "%s: cannot create: %s", path, nc_strerror(st));
    }
    /* the direction, as CF coordinates can say it: a sign per axis */
    double sign[3];
    *warn = 0;
    for (int a = 0; a < 3; a++) {
        sign[a] = m->direction[3 * a + a] < 0 ? -1 : 1;
        for (int r = 0; r < 3; r++)
            if (r != a && m->direction[3 * r + a] != 0)
                *warn = 1;
        if (fabs(m->direction[3 * a + a]) != 1)
            *warn = 1;
    }
    static const char *const names[3] = {"x", "y", "z"};
    const char *var = m->variable && m->variable[0] ? m->variable : "values";
    o->has_time = m->time == m->time;
    int dim[4], cv[4], k = 0;
#define NCK(x)                                                                                  \
    do {                                                                                        \
        if (st == NC_NOERR)                                                                     \
            st = (x);                                                                           \
    } while (0)
    if (o->has_time) {
        NCK(nc_def_dim(o->ncid, "time", NC_UNLIMITED, &dim[0]));
        NCK(nc_def_var(o->ncid, "time", NC_DOUBLE, 1, &dim[0], &cv[0]));
        if (m->time_units && m->time_units[0])
            NCK(nc_put_att_text(o->ncid, cv[0], "units", strlen(m->time_units), m->time_units));
        k = 1;
    }
    for (int a = 2; a >= 0; a--, k++) { /* z, y, x: x is the fastest */
        NCK(nc_def_dim(o->ncid, names[a], m->dims[a], &dim[k]));
        NCK(nc_def_var(o->ncid, names[a], NC_DOUBLE, 1, &dim[k], &cv[k]));
        if (a == 2 && m->nlevels)
            NCK(nc_put_att_double(o->ncid, cv[k], "trex_original_levels", NC_DOUBLE, m->nlevels,
                                  m->levels));
    }
    int nd = k;
    if (st == NC_NOERR && nc_inq_varid(o->ncid, var, &o->varid) == NC_NOERR)
        var = "values"; /* the variable would be named as a coordinate */
    o->t = nc_type_of(m->type);
    NCK(nc_def_var(o->ncid, var, o->t, nd, dim, &o->varid));
    if (st == NC_NOERR && m->has_fill) { /* the fill in the variable's type */
        unsigned char fv[8];
        trex_dtype_put(m->type, m->fill, fv); /* export checked it fits */
        st = nc_put_att(o->ncid, o->varid, "_FillValue", o->t, 1, fv);
    }
    if (m->scale != 0) {
        NCK(nc_put_att_double(o->ncid, o->varid, "scale_factor", NC_DOUBLE, 1, &m->scale));
        NCK(nc_put_att_double(o->ncid, o->varid, "add_offset", NC_DOUBLE, 1, &m->offset));
    }
    if (m->units && m->units[0])
        NCK(nc_put_att_text(o->ncid, o->varid, "units", strlen(m->units), m->units));
    NCK(nc_enddef(o->ncid));
    /* the coordinates */
    k = 0;
    if (o->has_time) {
        size_t z0 = 0, one = 1;
        NCK(nc_put_vara_double(o->ncid, cv[0], &z0, &one, &m->time));
        k = 1;
    }
    for (int a = 2; a >= 0 && st == NC_NOERR; a--, k++) {
        double *c = malloc(sizeof(double) * m->dims[a]);
        if (!c) {
            nc_close(o->ncid);
            free(o->path);
            free(o);
            return trex_err_set(e, -ENOMEM, "%s: out of memory", path);
        }
        double sg = *warn ? 1 : sign[a]; /* not diagonal: along the grid's own axes */
        for (uint32_t i = 0; i < m->dims[a]; i++)
            c[i] = m->origin[a] + sg * m->spacing[a] * i;
        st = nc_put_var_double(o->ncid, cv[k], c);
        free(c);
    }
#undef NCK
    if (st != NC_NOERR) {
        nc_close(o->ncid);
        free(o->path);
        free(o);
        return trex_err_set(e, -EIO, "%s: writing the header: %s", path, nc_strerror(st));
    }
    w->ctx = o;
    w->write = nc_out_write;
    w->close = nc_out_close;
    return 0;
}
