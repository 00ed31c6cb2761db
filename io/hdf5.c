/* HDF5 input through libhdf5: a 3-D dataset per file (one step each) or a
 * 4-D dataset with time first, of 8-, 16- or 32-bit integers or floats,
 * chunked and compressed or not.  The library reads (hyperslabs of whole
 * planes, in order, from one thread: the Debian library is not built
 * thread-safe); the dataset's chunk cache is sized to hold every chunk a
 * plane touches, so a chunk spanning many planes is decompressed once per
 * layer of bricks, not once per plane.  Optional dataset attributes give
 * the geometry and missing values: "spacing" and "origin" (3 numbers, x
 * first), "direction" (9, row by row, as the manifest's), "_FillValue". */
#include "formats.h"
#include "io_priv.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <hdf5.h>

struct h5in {
    hid_t file, dset, space, mtype;
    int rank;                  /* 3 or 4 */
    hsize_t dims[4];
};

static int h5_read(void *ctx, uint32_t step, uint32_t z, uint32_t nz, void *buf,
                   struct trex_err *e, const char *path)
{
    struct h5in *h = ctx;
    hsize_t start[4] = {0}, count[4];
    int k = 0;
    if (h->rank == 4) {
        start[0] = step;
        count[0] = 1;
        k = 1;
    }
    start[k] = z;
    count[k] = nz;
    count[k + 1] = h->dims[k + 1];
    count[k + 2] = h->dims[k + 2];
    hsize_t mdims[3] = {nz, h->dims[k + 1], h->dims[k + 2]};
    hid_t mem = H5Screate_simple(3, mdims, NULL);
    herr_t st = mem < 0 ? -1
                        : H5Sselect_hyperslab(h->space, H5S_SELECT_SET, start, NULL, count, NULL);
    if (st >= 0)
        st = H5Dread(h->dset, h->mtype, mem, h->space, H5P_DEFAULT, buf);
    if (mem >= 0)
        H5Sclose(mem);
    if (st < 0)
        return trex_err_set(e, -EIO,
                            "%s: reading step %u, planes %u..%u failed (truncated or corrupt "
                            "data?)",
                            path, step, z, z + nz - 1);
    return 0;
}

static void h5_close(void *ctx)
{
    struct h5in *h = ctx;
    if (!h)
        return;
    if (h->space >= 0)
        H5Sclose(h->space);
    if (h->dset >= 0)
        H5Dclose(h->dset);
    if (h->file >= 0)
        H5Fclose(h->file);
    free(h);
}

/* The dataset's type as a trex type and the native memory type to read. */
static int type_of(hid_t t, enum trex_dtype *out, hid_t *mem)
{
    H5T_class_t c = H5Tget_class(t);
    size_t sz = H5Tget_size(t);
    if (c == H5T_FLOAT && sz == 4) {
        *out = TREX_DT_F32;
        *mem = H5T_NATIVE_FLOAT;
        return 0;
    }
    if (c == H5T_FLOAT && sz == 8) {
        *out = TREX_DT_F64;
        *mem = H5T_NATIVE_DOUBLE;
        return 0;
    }
    if (c != H5T_INTEGER)
        return -1;
    int sgn = H5Tget_sign(t) == H5T_SGN_2;
    switch (sz) {
    case 1: *out = sgn ? TREX_DT_I8 : TREX_DT_U8; *mem = sgn ? H5T_NATIVE_INT8 : H5T_NATIVE_UINT8; return 0;
    case 2: *out = sgn ? TREX_DT_I16 : TREX_DT_U16; *mem = sgn ? H5T_NATIVE_INT16 : H5T_NATIVE_UINT16; return 0;
    case 4: *out = sgn ? TREX_DT_I32 : TREX_DT_U32; *mem = sgn ? H5T_NATIVE_INT32 : H5T_NATIVE_UINT32; return 0;
    default: return -1;
    }
}

/* A numeric attribute of exactly n values (read as double); 1 if there. */
static int attr_doubles(hid_t obj, const char *name, double *v, hssize_t n)
{
    if (H5Aexists(obj, name) <= 0)
        return 0;
    hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
    if (a < 0)
        return 0;
    hid_t sp = H5Aget_space(a), t = H5Aget_type(a);
    int ok = sp >= 0 && t >= 0 && H5Sget_simple_extent_npoints(sp) == n &&
             (H5Tget_class(t) == H5T_FLOAT || H5Tget_class(t) == H5T_INTEGER) &&
             H5Aread(a, H5T_NATIVE_DOUBLE, v) >= 0;
    if (t >= 0)
        H5Tclose(t);
    if (sp >= 0)
        H5Sclose(sp);
    H5Aclose(a);
    return ok;
}

/* The datasets of 3 or 4 dimensions in the file, for a message. */
struct listing {
    char buf[512];
    int count;
    char only[256];
};

static herr_t list_one(hid_t loc, const char *name, const H5O_info_t *info, void *p)
{
    struct listing *l = p;
    if (info->type != H5O_TYPE_DATASET || !strcmp(name, "."))
        return 0;
    hid_t d = H5Dopen2(loc, name, H5P_DEFAULT);
    if (d < 0)
        return 0;
    hid_t sp = H5Dget_space(d);
    int rank = sp >= 0 ? H5Sget_simple_extent_ndims(sp) : 0;
    if (sp >= 0)
        H5Sclose(sp);
    H5Dclose(d);
    if (rank == 3 || rank == 4) {
        size_t k = strlen(l->buf);
        snprintf(l->buf + k, sizeof l->buf - k, "%s/%s", l->count ? ", " : "", name);
        snprintf(l->only, sizeof l->only, "/%s", name);
        l->count++;
    }
    return 0;
}

int trex_hdf5_header(const char *path, const char *dataset, struct trex_hdr_info *h,
                     struct trex_err *e)
{
    memset(h, 0, sizeof *h);
    h->missing.lo = -INFINITY;
    h->missing.hi = INFINITY;
    uint64_t size;
    int fd = trex_open_input(path, 0, &size, e);
    if (fd < 0)
        return fd;
    close(fd);
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL); /* trex says one line itself */
    if (H5Fis_hdf5(path) <= 0)
        return trex_err_set(e, -EINVAL, "%s: not a readable HDF5 file", path);
    struct h5in *in = calloc(1, sizeof *in);
    if (!in)
        return trex_err_set(e, -ENOMEM, "%s: out of memory", path);
    in->file = in->dset = in->space = -1;
    int r = 0;
    in->file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (in->file < 0) {
        r = trex_err_set(e, -EINVAL, "%s: not a readable HDF5 file (truncated or corrupt?)",
                         path);
        goto fail;
    }
    struct listing l = {"", 0, ""};
    if (!dataset || H5Lexists(in->file, dataset, H5P_DEFAULT) <= 0)
        H5Ovisit2(in->file, H5_INDEX_NAME, H5_ITER_NATIVE, list_one, &l, H5O_INFO_BASIC);
    if (dataset && H5Lexists(in->file, dataset, H5P_DEFAULT) <= 0) {
        r = trex_err_set(e, -EINVAL, "%s: no dataset '%s'%s%s", path, dataset,
                         l.count ? "; volumes in the file: " : "", l.buf);
        goto fail;
    }
    if (!dataset && l.count != 1) {
        r = trex_err_set(e, -EINVAL,
                         l.count ? "%s: %d datasets could be the volume (%s): pick one with "
                                   "--dataset"
                                 : "%s: no dataset of 3 or 4 dimensions%.0d%s",
                         path, l.count, l.buf);
        goto fail;
    }
    const char *name = dataset ? dataset : l.only;
    /* a chunk cache that holds every chunk one plane touches (up to 1 GiB) */
    hid_t dapl = H5Pcreate(H5P_DATASET_ACCESS);
    in->dset = H5Dopen2(in->file, name, H5P_DEFAULT);
    if (in->dset < 0) {
        H5Pclose(dapl);
        r = trex_err_set(e, -EINVAL, "%s: cannot open dataset '%s'", path, name);
        goto fail;
    }
    in->space = H5Dget_space(in->dset);
    in->rank = in->space >= 0 ? H5Sget_simple_extent_ndims(in->space) : -1;
    if (in->rank != 3 && in->rank != 4) {
        H5Pclose(dapl);
        r = trex_err_set(e, -ENOTSUP,
                         "%s: dataset '%s' has %d dimensions: only 3-D, or 4-D with time first, "
                         "are supported",
                         path, name, in->rank);
        goto fail;
    }
    H5Sget_simple_extent_dims(in->space, in->dims, NULL);
    hid_t dcpl = H5Dget_create_plist(in->dset);
    hsize_t chunk[4];
    if (dcpl >= 0 && H5Pget_layout(dcpl) == H5D_CHUNKED &&
        H5Pget_chunk(dcpl, in->rank, chunk) == in->rank) {
        hid_t ft = H5Dget_type(in->dset);
        int k = in->rank - 3;
        double per = (double)H5Tget_size(ft);
        for (int d = 0; d < in->rank; d++)
            per *= (double)chunk[d];
        double n = ceil((double)in->dims[k + 1] / chunk[k + 1]) *
                   ceil((double)in->dims[k + 2] / chunk[k + 2]);
        double bytes = fmin(per * n * 1.25, 1024.0 * 1048576.0);
        H5Tclose(ft);
        H5Dclose(in->dset);
        H5Pset_chunk_cache(dapl, (size_t)fmax(n * 13, 521), (size_t)bytes, 1.0);
        in->dset = H5Dopen2(in->file, name, dapl);
    }
    if (dcpl >= 0)
        H5Pclose(dcpl);
    H5Pclose(dapl);
    if (in->dset < 0) {
        r = trex_err_set(e, -EINVAL, "%s: cannot open dataset '%s'", path, name);
        goto fail;
    }
    hid_t ft = H5Dget_type(in->dset);
    int tr = type_of(ft, &h->type, &in->mtype);
    H5Tclose(ft);
    if (tr < 0) {
        r = trex_err_set(e, -ENOTSUP,
                         "%s: dataset '%s' is not of 8-, 16- or 32-bit integers or 32- or "
                         "64-bit floats",
                         path, name);
        goto fail;
    }
    int k = in->rank - 3;
    if (k && (in->dims[0] == 0 || in->dims[0] > TREX_MAX_STEPS)) {
        r = trex_err_set(e, -EINVAL, "%s: dataset '%s' has %llu time steps (1..%u)", path, name,
                         (unsigned long long)in->dims[0], TREX_MAX_STEPS);
        goto fail;
    }
    h->nsteps = k ? (uint32_t)in->dims[0] : 1;
    for (int a = 0; a < 3; a++) {
        hsize_t n = in->dims[k + 2 - a]; /* C order: x is the last */
        if (n == 0 || n > TREX_MAX_DIM) {
            r = trex_err_set(e, -EINVAL, "%s: dataset '%s': size %llu on axis %d (1..%u)", path,
                             name, (unsigned long long)n, a, TREX_MAX_DIM);
            goto fail;
        }
        h->dims[a] = (uint32_t)n;
        h->spacing[a] = 1;
    }
    trex_direction_identity(h->direction);
    double v[9];
    if (attr_doubles(in->dset, "spacing", v, 3)) {
        for (int a = 0; a < 3; a++)
            if (!(v[a] > 0) || !isfinite(v[a])) {
                r = trex_err_set(e, -EINVAL, "%s: attribute spacing of '%s' is not positive",
                                 path, name);
                goto fail;
            }
        memcpy(h->spacing, v, sizeof h->spacing);
    }
    if (attr_doubles(in->dset, "origin", v, 3))
        memcpy(h->origin, v, sizeof h->origin);
    struct trex_err why;
    if (attr_doubles(in->dset, "direction", v, 9)) {
        if (trex_direction_check(v, &why) < 0) {
            r = trex_err_set(e, -EINVAL, "%s: attribute direction of '%s': %s", path, name,
                             why.msg);
            goto fail;
        }
        memcpy(h->direction, v, sizeof h->direction);
    }
    if (attr_doubles(in->dset, "_FillValue", v, 1))
        h->missing.values[h->missing.nvalues++] = v[0];
    h->scale = 1;
    h->shift = 0;
    snprintf(h->name, sizeof h->name, "%.63s", name);
    h->lib.ctx = in;
    h->lib.read = h5_read;
    h->lib.close = h5_close;
    return 0;
fail:
    h5_close(in);
    return r;
}
