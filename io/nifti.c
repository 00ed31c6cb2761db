/* NIfTI-1 and NIfTI-2 headers through Debian's nifti2 library (which reads
 * both, and ANALYZE 7.5, plain or gzip): only the header is read here;
 * source.c reads the voxels, which NIfTI keeps as one array at
 * iname_offset of the image file. */
#include "formats.h"
#include "io_priv.h"

#include <errno.h>
#include <math.h>
#include <string.h>
#include <zlib.h>

#include <nifti2_io.h>

static int dtype_of(int dt, enum trex_dtype *t)
{
    switch (dt) {
    case DT_UINT8: *t = TREX_DT_U8; return 0;
    case DT_INT8: *t = TREX_DT_I8; return 0;
    case DT_UINT16: *t = TREX_DT_U16; return 0;
    case DT_INT16: *t = TREX_DT_I16; return 0;
    case DT_UINT32: *t = TREX_DT_U32; return 0;
    case DT_INT32: *t = TREX_DT_I32; return 0;
    case DT_FLOAT32: *t = TREX_DT_F32; return 0;
    case DT_FLOAT64: *t = TREX_DT_F64; return 0;
    default: return -1;
    }
}

/* spacing, origin and direction from a 4x4 index-to-world matrix; 0, or
 * -EINVAL with the reason in why */
static int from_matrix(const nifti_dmat44 *m, struct trex_hdr_info *h, struct trex_err *why)
{
    for (int a = 0; a < 3; a++) {
        double n = hypot(hypot(m->m[0][a], m->m[1][a]), m->m[2][a]);
        if (!isfinite(n) || n <= 0)
            return trex_err_set(why, -EINVAL, "axis %d has length %g", a, n);
        h->spacing[a] = n;
        for (int r = 0; r < 3; r++)
            h->direction[3 * r + a] = m->m[r][a] / n;
    }
    for (int r = 0; r < 3; r++) {
        h->origin[r] = m->m[r][3];
        if (!isfinite(h->origin[r]))
            return trex_err_set(why, -EINVAL, "the origin is not finite");
    }
    return trex_direction_check(h->direction, why);
}

/* Why the library refused a header: a gzip stream that does not decode,
 * a file too short for a header, or not NIfTI at all. */
static int why_unreadable(const char *path, uint64_t size, struct trex_err *e)
{
    gzFile gz = gzopen(path, "rb");
    if (gz) {
        char buf[540];
        int direct = gzdirect(gz);
        int got = gzread(gz, buf, sizeof buf), zerr = 0;
        const char *msg = gzerror(gz, &zerr);
        if (!direct && got < 0 && zerr != Z_OK && zerr != Z_BUF_ERROR) {
            size_t n = strlen(path); /* zlib's message starts with the path */
            if (msg && !strncmp(msg, path, n) && !strncmp(msg + n, ": ", 2))
                msg += n + 2;
            int r = trex_err_set(e, -EINVAL, "%s: gzip data is corrupted: %s", path,
                                 msg ? msg : "?");
            gzclose(gz);
            return r;
        }
        if (got >= 0 && got < 348) {
            gzclose(gz);
            return trex_err_set(e, -EINVAL, "%s: truncated: %d bytes%s, shorter than a NIfTI-1 "
                                "header", path, got, direct ? "" : " after gzip decoding");
        }
        gzclose(gz);
    }
    return trex_err_set(e, -EINVAL, "%s: not a readable NIfTI-1, NIfTI-2 or ANALYZE header%s",
                        path, size < 348 ? " (truncated: shorter than a NIfTI-1 header)" : "");
}

static uint32_t bswap32(uint32_t v) { return __builtin_bswap32(v); }

/* What libnifti2 trusts before it checks it: dim[0] indexes an 8-entry
 * array on the stack of nifti_convert_n2hdr2nim (a NIfTI-2 header with a
 * huge dim[0] overwrites the stack; found by tests/fuzz_sources.c).  So
 * the fixed part of the header is read here first, and dim[0] must be
 * 1..7 in either byte order.  0, or -EINVAL with the reason. */
static int precheck(const char *path, struct trex_err *e)
{
    char *hname = nifti_findhdrname(path);
    const char *hp = hname ? hname : path;
    gzFile gz = gzopen(hp, "rb");
    unsigned char b[540];
    int got = gz ? gzread(gz, b, sizeof b) : -1;
    if (gz)
        gzclose(gz);
    int r = 0;
    if (got < 348) /* the library's own message covers these */
        goto out;
    uint32_t sz;
    memcpy(&sz, b, 4);
    int swap = sz == bswap32(348) || sz == bswap32(540);
    if (swap)
        sz = bswap32(sz);
    int64_t dim0;
    if (sz == 348) {
        uint16_t d;
        memcpy(&d, b + 40, 2);
        dim0 = (int16_t)(swap ? __builtin_bswap16(d) : d);
    } else if (sz == 540 && got >= 540) {
        uint64_t d;
        memcpy(&d, b + 16, 8);
        dim0 = (int64_t)(swap ? __builtin_bswap64(d) : d);
    } else
        goto out;
    if (dim0 < 1 || dim0 > 7)
        r = trex_err_set(e, -EINVAL, "%s: dim[0] is %lld, not 1..7: not a valid NIfTI-%d header",
                         hp, (long long)dim0, sz == 348 ? 1 : 2);
out:
    free(hname);
    return r;
}

int trex_nifti_header(const char *path, struct trex_hdr_info *h, struct trex_err *e)
{
    memset(h, 0, sizeof *h);
    h->missing.lo = -INFINITY; /* NIfTI has no missing values but NaN */
    h->missing.hi = INFINITY;
    /* the library's own messages go to stderr; trex says one line itself */
    nifti_set_debug_level(0);
    uint64_t size;
    int fd = trex_open_input(path, 0, &size, e);
    if (fd < 0)
        return fd;
    close(fd);
    int pr = precheck(path, e);
    if (pr < 0)
        return pr;
    nifti_image *nim = nifti_image_read(path, 0);
    if (!nim)
        return why_unreadable(path, size, e);
    int r = 0;
    struct trex_err why;
    if (nim->ndim < 1 || nim->ndim > 7) {
        r = trex_err_set(e, -EINVAL, "%s: %lld dimensions", path, (long long)nim->ndim);
        goto out;
    }
    if (nim->nu > 1 || nim->nv > 1 || nim->nw > 1) {
        r = trex_err_set(e, -ENOTSUP,
                         "%s: a %lld-D image (%lldx%lldx%lldx%lldx%lldx%lldx%lld): only 3-D "
                         "volumes and 4-D time series are supported",
                         path, (long long)nim->ndim, (long long)nim->nx, (long long)nim->ny,
                         (long long)nim->nz, (long long)nim->nt, (long long)nim->nu,
                         (long long)nim->nv, (long long)nim->nw);
        goto out;
    }
    const int64_t n[4] = {nim->nx, nim->ny, nim->nz, nim->nt};
    for (int a = 0; a < 4; a++) {
        int64_t lim = a < 3 ? TREX_MAX_DIM : TREX_MAX_STEPS;
        if (n[a] < 1 || n[a] > lim) {
            r = trex_err_set(e, -EINVAL, "%s: %s %lld is out of range (1..%lld)", path,
                             a < 3 ? "size" : "time steps", (long long)n[a], (long long)lim);
            goto out;
        }
        if (a < 3)
            h->dims[a] = (uint32_t)n[a];
    }
    h->nsteps = (uint32_t)n[3];
    if (dtype_of(nim->datatype, &h->type) < 0) {
        r = trex_err_set(e, -ENOTSUP,
                         "%s: voxel type %s is not supported (only 8-, 16- and 32-bit "
                         "integers and float32/float64 scalars)",
                         path, nifti_datatype_string(nim->datatype));
        goto out;
    }
    if ((size_t)nim->nbyper != trex_dtype_size(h->type)) {
        r = trex_err_set(e, -EINVAL, "%s: %d bytes per voxel for %s", path, nim->nbyper,
                         nifti_datatype_string(nim->datatype));
        goto out;
    }
    h->big_endian = nim->byteorder == 2; /* MSB_FIRST, which the header keeps private */
    if (!nim->iname || nim->iname_offset < 0) {
        r = trex_err_set(e, -EINVAL, "%s: no image data named in the header", path);
        goto out;
    }
    if (!(h->data_path = strdup(nim->iname))) {
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", path);
        goto out;
    }
    h->offset = (uint64_t)nim->iname_offset;
    /* scl_slope 0 (or absent: the library turns NaN into 0) is no scaling */
    h->scale = 1;
    h->shift = 0;
    if (nim->scl_slope != 0 && isfinite(nim->scl_slope)) {
        h->scale = nim->scl_slope;
        h->shift = isfinite(nim->scl_inter) ? nim->scl_inter : 0;
    }
    /* orientation: the sform, else the qform (always orthonormal), else the
     * voxel sizes alone (NIfTI's "method 1", and ANALYZE) */
    if (nim->sform_code > 0 && from_matrix(&nim->sto_xyz, h, &why) == 0)
        goto geometry_done;
    if (nim->sform_code > 0) {
        if (nim->qform_code <= 0) {
            r = trex_err_set(e, -ENOTSUP, "%s: sform: %s, and there is no qform to use instead",
                             path, why.msg);
            goto out;
        }
        int k = snprintf(h->note, sizeof h->note, "%s: the sform is not usable (%.160s); using "
                         "the qform", path, why.msg);
        (void)k; /* a long path shortens the note */
    }
    if (nim->qform_code > 0) {
        if (from_matrix(&nim->qto_xyz, h, &why) < 0) {
            r = trex_err_set(e, -EINVAL, "%s: qform: %s", path, why.msg);
            goto out;
        }
        goto geometry_done;
    }
    trex_direction_identity(h->direction);
    const double px[3] = {nim->dx, nim->dy, nim->dz};
    for (int a = 0; a < 3; a++)
        h->spacing[a] = isfinite(px[a]) && fabs(px[a]) > 0 ? fabs(px[a]) : 1;
geometry_done:
out:
    if (r < 0) {
        free(h->data_path);
        h->data_path = NULL;
    }
    nifti_image_free(nim);
    return r;
}

static int datatype_of(enum trex_dtype t)
{
    switch (t) {
    case TREX_DT_U8: return DT_UINT8;
    case TREX_DT_I8: return DT_INT8;
    case TREX_DT_U16: return DT_UINT16;
    case TREX_DT_I16: return DT_INT16;
    case TREX_DT_U32: return DT_UINT32;
    case TREX_DT_I32: return DT_INT32;
    case TREX_DT_F32: return DT_FLOAT32;
    case TREX_DT_F64: return DT_FLOAT64;
    default: return DT_UNKNOWN;
    }
}

int trex_nifti_encode(const uint32_t dims[3], enum trex_dtype type, const double spacing[3],
                      const double origin[3], const double dir[9], double slope, double inter,
                      unsigned char out[TREX_NIFTI_HEADER_BYTES], struct trex_err *e)
{
    const int64_t d[8] = {3, dims[0], dims[1], dims[2], 1, 1, 1, 1};
    nifti_set_debug_level(0);
    nifti_image *nim = nifti_make_new_nim(d, datatype_of(type), 0);
    if (!nim)
        return trex_err_set(e, -ENOMEM, "out of memory for a NIfTI header");
    /* sform: the full index-to-world matrix; qform: the same, as the
     * quaternion NIfTI readers that ignore the sform use */
    nifti_dmat44 m;
    memset(&m, 0, sizeof m);
    for (int r = 0; r < 3; r++) {
        for (int a = 0; a < 3; a++)
            m.m[r][a] = dir[3 * r + a] * spacing[a];
        m.m[r][3] = origin[r];
    }
    m.m[3][3] = 1;
    nim->sto_xyz = m;
    nim->sto_ijk = nifti_dmat44_inverse(m);
    nim->sform_code = NIFTI_XFORM_SCANNER_ANAT;
    nifti_dmat44_to_quatern(m, &nim->quatern_b, &nim->quatern_c, &nim->quatern_d,
                            &nim->qoffset_x, &nim->qoffset_y, &nim->qoffset_z, &nim->dx,
                            &nim->dy, &nim->dz, &nim->qfac);
    nim->qform_code = NIFTI_XFORM_SCANNER_ANAT;
    nim->dx = nim->pixdim[1] = spacing[0];
    nim->dy = nim->pixdim[2] = spacing[1];
    nim->dz = nim->pixdim[3] = spacing[2];
    nim->scl_slope = slope;
    nim->scl_inter = inter;
    nim->xyz_units = NIFTI_UNITS_UNKNOWN;
    nifti_1_header h;
    int r = nifti_convert_nim2n1hdr(nim, &h);
    nifti_image_free(nim);
    if (r != 0)
        return trex_err_set(e, -EINVAL, "cannot make a NIfTI-1 header");
    h.vox_offset = TREX_NIFTI_HEADER_BYTES;
    memcpy(h.magic, "n+1", 4);
    memset(out, 0, TREX_NIFTI_HEADER_BYTES);
    memcpy(out, &h, sizeof h); /* then 4 zero bytes: no extensions */
    return 0;
}
