/* HDF5 input through libhdf5: a 3-D dataset per file (one step each) or a
 * 4-D dataset with time first, of 8-, 16- or 32-bit integers or floats,
 * chunked and compressed or not.  Storage that no filter transforms is
 * read by trex itself, from every thread (trex_hdf5_direct, below).
 * Otherwise the library reads (hyperslabs of whole planes, in order, from
 * one thread: the Debian library is not built thread-safe); the dataset's
 * chunk cache is sized to hold every chunk a
 * plane touches, so a chunk spanning many planes is decompressed once per
 * layer of bricks, not once per plane.  Optional dataset attributes give
 * the geometry and missing values: "spacing" and "origin" (3 numbers, x
 * first), "direction" (9, row by row, as the manifest's), "_FillValue",
 * "scale_factor"/"add_offset" (value = scale * stored + offset), "units",
 * and a 3-D step's "time" and "time_units". */
#include "formats.h"
#include "io_priv.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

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

static int type_of(hid_t t, enum trex_dtype *out, hid_t *mem);

/* ---- reading the file directly ----------------------------------------
 * A dataset stored contiguously, or in chunks that no filter transforms,
 * is its voxels as they are in the file: trex reads them with pread from
 * every thread (the library would read them from one).  The chunks'
 * addresses are looked up once, when the input is opened. */
struct h5direct {
    int fd;
    int rank;                  /* 3 or 4 */
    uint64_t dims[4], chunk[4], nch[4]; /* dataset order: x last */
    size_t esize;
    uint64_t *addr;            /* per chunk, C order over nch */
};

/* Rows [y, y + ny) of plane z of step `step`: for each chunk the rows
 * cross, the part of plane z in it is one contiguous run of the file,
 * read straight into the rows it belongs to (a chunk's row past the
 * data's last x goes to a sink). */
static int direct_rows(void *ctx, uint32_t step, uint32_t z, uint32_t y, uint32_t ny, void *buf,
                       struct trex_err *e, const char *path)
{
    const struct h5direct *d = ctx;
    int k = d->rank - 3;
    uint64_t X = d->dims[k + 2], cx = d->chunk[k + 2], cy = d->chunk[k + 1], cz = d->chunk[k];
    uint64_t tc = k ? step / d->chunk[0] : 0, ti = k ? step % d->chunk[0] : 0;
    size_t es = d->esize;
    enum { ROWS = 256 };       /* rows per preadv: two iovecs each at most */
    struct iovec iov[2 * ROWS];
    unsigned char *sink = NULL; /* (cx - w) * es bytes, for the last chunk column */
    int r = 0;
    for (uint64_t yb = y / cy; r == 0 && yb * cy < (uint64_t)y + ny; yb++) {
        uint64_t ylo = yb * cy > y ? yb * cy : y;
        uint64_t yhi = (yb + 1) * cy < (uint64_t)y + ny ? (yb + 1) * cy : (uint64_t)y + ny;
        uint64_t base = (k ? tc * d->nch[1] : 0) + z / cz;
        base = (base * d->nch[k + 1] + yb) * d->nch[k + 2];
        uint64_t in = ((ti * cz + z % cz) * cy + (ylo - yb * cy)) * cx * es;
        for (uint64_t xb = 0; r == 0 && xb < d->nch[k + 2]; xb++) {
            uint64_t x0 = xb * cx, w = X - x0 < cx ? X - x0 : cx;
            if (w < cx && !sink && !(sink = malloc((size_t)((cx - w) * es)))) {
                r = -ENOMEM;
                break;
            }
            for (uint64_t j0 = ylo; r == 0 && j0 < yhi; j0 += ROWS) {
                uint64_t j1 = j0 + ROWS < yhi ? j0 + ROWS : yhi;
                int n = 0;
                for (uint64_t j = j0; j < j1; j++) {
                    unsigned char *at = (unsigned char *)buf + ((j - y) * X + x0) * es;
                    if (n && (unsigned char *)iov[n - 1].iov_base + iov[n - 1].iov_len == at) {
                        iov[n - 1].iov_len += (size_t)(w * es); /* whole rows: one run */
                        continue;
                    }
                    iov[n].iov_base = at;
                    iov[n++].iov_len = (size_t)(w * es);
                    if (w < cx && j + 1 < j1) {
                        iov[n].iov_base = sink;
                        iov[n++].iov_len = (size_t)((cx - w) * es);
                    }
                }
                r = trex_full_preadv(d->fd, iov, n,
                                     d->addr[base + xb] + in + (j0 - ylo) * cx * es);
            }
        }
    }
    free(sink);
    if (r == -ENOMEM)
        return trex_err_set(e, r, "%s: out of memory", path);
    if (r < 0)
        return trex_err_set(e, r, "%s: read failed: %s", path,
                            r == -ENODATA ? "file is truncated" : strerror(-r));
    return 0;
}

static void direct_close(void *ctx)
{
    struct h5direct *d = ctx;
    if (d) {
        if (d->fd >= 0)
            close(d->fd);
        free(d->addr);
        free(d);
    }
}

/* The chunk table of dataset `ds` into d; 0, or -1 when a chunk is
 * filtered, unwritten or outside the file. */
static int chunk_table(hid_t ds, hid_t dcpl, struct h5direct *d, uint64_t fsize)
{
    hsize_t c[4];
    if (H5Pget_chunk(dcpl, d->rank, c) != d->rank)
        return -1;
    uint64_t n = 1, bytes = d->esize;
    for (int a = 0; a < d->rank; a++) {
        if (c[a] == 0)
            return -1;
        d->chunk[a] = c[a];
        d->nch[a] = (d->dims[a] + c[a] - 1) / c[a];
        n *= d->nch[a];
        bytes *= c[a];
        if (n > (1u << 22) || bytes > (1ull << 32))
            return -1;
    }
    if (!(d->addr = malloc(n * sizeof *d->addr)))
        return -1;
    hsize_t at[4];
    for (uint64_t i = 0; i < n; i++) {
        uint64_t rest = i;
        for (int a = d->rank - 1; a >= 0; a--) {
            at[a] = (rest % d->nch[a]) * d->chunk[a];
            rest /= d->nch[a];
        }
        unsigned mask = 0;
        haddr_t addr = HADDR_UNDEF;
        hsize_t size = 0;
        if (H5Dget_chunk_info_by_coord(ds, at, &mask, &addr, &size) < 0 || addr == HADDR_UNDEF ||
            mask != 0 || size != bytes || addr > fsize || fsize - addr < bytes)
            return -1;
        d->addr[i] = addr;
    }
    return 0;
}

/* Every chunk's index entry of a chunked dataset (at most 2^22 of them),
 * looked up and forgotten. */
static void touch_index(hid_t ds)
{
    hid_t sp = H5Dget_space(ds), dcpl = H5Dget_create_plist(ds);
    int rank = sp >= 0 ? H5Sget_simple_extent_ndims(sp) : -1;
    hsize_t dims[4], c[4], at[4] = {0};
    if (rank >= 1 && rank <= 4 && dcpl >= 0 && H5Pget_layout(dcpl) == H5D_CHUNKED &&
        H5Pget_chunk(dcpl, rank, c) == rank && H5Sget_simple_extent_dims(sp, dims, NULL) == rank) {
        uint64_t n = 1, nch[4];
        for (int a = 0; a < rank && n; a++) {
            nch[a] = c[a] ? (dims[a] + c[a] - 1) / c[a] : 0;
            n = nch[a] && n <= (1u << 22) / nch[a] ? n * nch[a] : 0;
        }
        for (uint64_t i = 0; i < n; i++) {
            uint64_t rest = i;
            for (int a = rank - 1; a >= 0; a--) {
                at[a] = (rest % nch[a]) * c[a];
                rest /= nch[a];
            }
            unsigned mask;
            haddr_t addr;
            hsize_t size;
            H5Dget_chunk_info_by_coord(ds, at, &mask, &addr, &size);
        }
    }
    if (dcpl >= 0)
        H5Pclose(dcpl);
    if (sp >= 0)
        H5Sclose(sp);
}

int trex_hdf5_direct(const char *path, const char *dataset, int rank, struct trex_hdr_info *h)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) < 0 || rank < 3 || rank > 4) {
        if (fd >= 0)
            close(fd);
        return 0;
    }
    uint64_t fsize = (uint64_t)st.st_size;
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t ds = f < 0 ? -1 : H5Dopen2(f, dataset, H5P_DEFAULT);
    hid_t sp = ds < 0 ? -1 : H5Dget_space(ds), ft = ds < 0 ? -1 : H5Dget_type(ds);
    hid_t dcpl = ds < 0 ? -1 : H5Dget_create_plist(ds);
    struct h5direct *d = calloc(1, sizeof *d);
    int ok = d && sp >= 0 && ft >= 0 && dcpl >= 0 && H5Sget_simple_extent_ndims(sp) == rank &&
             H5Pget_nfilters(dcpl) == 0 && H5Pget_external_count(dcpl) == 0;
    hsize_t dims[4];
    enum trex_dtype t;
    hid_t mem;
    if (ok) {
        d->fd = fd;
        d->rank = rank;
        d->esize = trex_dtype_size(h->type);
        H5Sget_simple_extent_dims(sp, dims, NULL);
        int k = rank - 3;
        /* the same bytes (NetCDF's _Unsigned makes a signed byte unsigned) */
        int fl = h->type == TREX_DT_F32 || h->type == TREX_DT_F64;
        ok = type_of(ft, &t, &mem) == 0 && (H5Tget_class(ft) == H5T_FLOAT) == fl &&
             H5Tget_size(ft) == d->esize && (!k || dims[0] == h->nsteps);
        for (int a = 0; ok && a < 3; a++)
            ok = dims[k + 2 - a] == h->dims[a];
        for (int a = 0; a < rank; a++)
            d->dims[a] = dims[a];
        H5T_order_t order = ok ? H5Tget_order(ft) : H5T_ORDER_ERROR;
        ok = ok && (order == H5T_ORDER_LE || order == H5T_ORDER_BE || d->esize == 1);
        h->big_endian = order == H5T_ORDER_BE;
    }
    H5D_layout_t lay = ok ? H5Pget_layout(dcpl) : H5D_LAYOUT_ERROR;
    int r = 0;
    if (lay == H5D_CONTIGUOUS) {
        haddr_t off = H5Dget_offset(ds);
        uint64_t bytes = (uint64_t)h->nsteps * h->dims[0] * h->dims[1] * h->dims[2] * d->esize;
        if (off != HADDR_UNDEF && off <= fsize && fsize - off >= bytes &&
            (h->data_path = strdup(path))) {
            h->offset = off;
            h->more_after = 1;
            r = 1;
        }
    } else if (lay == H5D_CHUNKED && chunk_table(ds, dcpl, d, fsize) == 0) {
        h->lib.ctx = d;
        h->lib.rows = direct_rows;
        h->lib.close = direct_close;
        d = NULL;
        fd = -1;
        r = 1;
    }
    if (dcpl >= 0)
        H5Pclose(dcpl);
    if (ft >= 0)
        H5Tclose(ft);
    if (sp >= 0)
        H5Sclose(sp);
    if (ds >= 0)
        H5Dclose(ds);
    if (f >= 0)
        H5Fclose(f);
    if (d) {
        d->fd = -1;
        direct_close(d);
    }
    if (fd >= 0)
        close(fd);
    if (!r)
        h->big_endian = 0; /* the library reads in host order */
    return r;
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

/* A string attribute (fixed or variable length) into buf, "" if absent. */
static void attr_text(hid_t obj, const char *name, char *buf, size_t cap)
{
    buf[0] = 0;
    if (H5Aexists(obj, name) <= 0)
        return;
    hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
    hid_t t = a < 0 ? -1 : H5Aget_type(a), sp = a < 0 ? -1 : H5Aget_space(a);
    if (t >= 0 && sp >= 0 && H5Tget_class(t) == H5T_STRING &&
        H5Sget_simple_extent_npoints(sp) == 1) {
        if (H5Tis_variable_str(t) > 0) {
            char *v = NULL;
            hid_t mt = H5Tcopy(H5T_C_S1);
            H5Tset_size(mt, H5T_VARIABLE);
            H5Tset_cset(mt, H5Tget_cset(t)); /* h5py writes UTF-8 */
            if (H5Aread(a, mt, &v) >= 0 && v)
                snprintf(buf, cap, "%s", v);
            if (v)
                H5free_memory(v);
            H5Tclose(mt);
        } else {
            size_t n = H5Tget_size(t);
            char *v = n < 65536 ? calloc(1, n + 1) : NULL;
            if (v && H5Aread(a, t, v) >= 0)
                snprintf(buf, cap, "%s", v);
            free(v);
        }
    }
    if (sp >= 0)
        H5Sclose(sp);
    if (t >= 0)
        H5Tclose(t);
    if (a >= 0)
        H5Aclose(a);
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

static int hdf5_header(const char *path, const char *dataset, struct trex_hdr_info *h,
                       struct trex_err *e, int probe);

struct probe_args {
    const char *path, *name;
};

/* The guard's child: the whole parse, and the chunk index read through. */
static int hdf5_probe(void *p)
{
    const struct probe_args *a = p;
    struct trex_hdr_info h;
    struct trex_err e;
    int r = hdf5_header(a->path, a->name, &h, &e, 1);
    if (r == 0)
        trex_hdr_release(&h);
    return r;
}

int trex_hdf5_header(const char *path, const char *dataset, struct trex_hdr_info *h,
                     struct trex_err *e)
{
    struct probe_args a = {path, dataset};
    int r = trex_lib_guard(path, "HDF5", hdf5_probe, &a, e);
    return r < 0 ? r : hdf5_header(path, dataset, h, e, 0);
}

void trex_hdf5_touch(const char *path, const char *dataset)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t ds = f < 0 ? -1 : H5Dopen2(f, dataset, H5P_DEFAULT);
    if (ds >= 0)
        touch_index(ds);
    if (ds >= 0)
        H5Dclose(ds);
    if (f >= 0)
        H5Fclose(f);
}

static int hdf5_header(const char *path, const char *dataset, struct trex_hdr_info *h,
                       struct trex_err *e, int probe)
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
    /* CF packing, as NetCDF's (h5netcdf and trex export write it) */
    h->scale = attr_doubles(in->dset, "scale_factor", v, 1) ? v[0] : 1;
    h->shift = attr_doubles(in->dset, "add_offset", v, 1) ? v[0] : 0;
    /* a 3-D step's time (trex export writes it) */
    if (in->rank == 3 && attr_doubles(in->dset, "time", v, 1) &&
        (h->times = malloc(sizeof *h->times))) {
        h->times[0] = v[0];
        attr_text(in->dset, "time_units", h->time_units, sizeof h->time_units);
    }
    const char *base = strrchr(name, '/'); /* the dataset's own name */
    snprintf(h->name, sizeof h->name, "%.63s", base ? base + 1 : name);
    attr_text(in->dset, "units", h->units, sizeof h->units);
    if (trex_hdf5_direct(path, name, in->rank, h)) {
        h5_close(in);
        return 0;
    }
    if (probe)
        touch_index(in->dset);
    h->lib.ctx = in;
    h->lib.read = h5_read;
    h->lib.close = h5_close;
    return 0;
fail:
    h5_close(in);
    return r;
}

/* ---- writing ---------------------------------------------------------- */
struct h5out {
    hid_t file, dset, space, mtype;
    uint32_t dims[3];
    char *path;
};

static hid_t h5_mem_type(enum trex_dtype t)
{
    switch (t) {
    case TREX_DT_U8: return H5T_NATIVE_UINT8;
    case TREX_DT_I8: return H5T_NATIVE_INT8;
    case TREX_DT_U16: return H5T_NATIVE_UINT16;
    case TREX_DT_I16: return H5T_NATIVE_INT16;
    case TREX_DT_U32: return H5T_NATIVE_UINT32;
    case TREX_DT_I32: return H5T_NATIVE_INT32;
    case TREX_DT_F32: return H5T_NATIVE_FLOAT;
    default: return H5T_NATIVE_DOUBLE;
    }
}

static int h5_out_write(void *ctx, uint32_t z, uint32_t nz, const void *buf, struct trex_err *e)
{
    struct h5out *o = ctx;
    hsize_t start[3] = {z, 0, 0}, count[3] = {nz, o->dims[1], o->dims[0]};
    hid_t mem = H5Screate_simple(3, count, NULL);
    herr_t st = mem < 0 ? -1
                        : H5Sselect_hyperslab(o->space, H5S_SELECT_SET, start, NULL, count, NULL);
    if (st >= 0)
        st = H5Dwrite(o->dset, o->mtype, mem, o->space, H5P_DEFAULT, buf);
    if (mem >= 0)
        H5Sclose(mem);
    if (st < 0)
        return trex_err_set(e, -EIO, "%s: writing planes %u..%u failed", o->path, z, z + nz - 1);
    return 0;
}

static int h5_out_close(void *ctx, int abandon, struct trex_err *e)
{
    struct h5out *o = ctx;
    int r = 0;
    if (o->space >= 0)
        H5Sclose(o->space);
    if (o->dset >= 0 && H5Dclose(o->dset) < 0)
        r = -EIO;
    if (o->file >= 0 && H5Fclose(o->file) < 0)
        r = -EIO;
    if (r < 0 && !abandon)
        r = trex_err_set(e, -EIO, "%s: finishing the file failed", o->path);
    free(o->path);
    free(o);
    return abandon ? 0 : r;
}

/* A scalar or small array attribute of doubles. */
static herr_t put_doubles(hid_t obj, const char *name, const double *v, hsize_t n)
{
    hid_t sp = n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, NULL);
    hid_t a = sp < 0 ? -1 : H5Acreate2(obj, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT);
    herr_t st = a < 0 ? -1 : H5Awrite(a, H5T_NATIVE_DOUBLE, v);
    if (a >= 0)
        H5Aclose(a);
    if (sp >= 0)
        H5Sclose(sp);
    return st;
}

static herr_t put_text(hid_t obj, const char *name, const char *v)
{
    hid_t t = H5Tcopy(H5T_C_S1), sp = H5Screate(H5S_SCALAR);
    herr_t st = t < 0 || sp < 0 ? -1 : H5Tset_size(t, strlen(v) + 1);
    hid_t a = st < 0 ? -1 : H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
    st = a < 0 ? -1 : H5Awrite(a, t, v);
    if (a >= 0)
        H5Aclose(a);
    if (sp >= 0)
        H5Sclose(sp);
    if (t >= 0)
        H5Tclose(t);
    return st;
}

int trex_hdf5_export(const char *path, const struct trex_export_meta *m,
                     struct trex_lib_writer *w, struct trex_err *e)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    struct h5out *o = calloc(1, sizeof *o);
    if (!o || !(o->path = strdup(path))) {
        free(o);
        return trex_err_set(e, -ENOMEM, "%s: out of memory", path);
    }
    o->file = o->dset = o->space = -1;
    memcpy(o->dims, m->dims, sizeof o->dims);
    o->mtype = h5_mem_type(m->type);
    char name[80];
    snprintf(name, sizeof name, "/%s",
             m->variable && m->variable[0] && !strchr(m->variable, '/') ? m->variable : "values");
    hsize_t dims[3] = {m->dims[2], m->dims[1], m->dims[0]};
    hid_t ft = H5Tcopy(o->mtype);
    herr_t st = ft < 0 ? -1 : H5Tset_order(ft, H5T_ORDER_LE); /* files are little-endian */
    o->file = st < 0 ? -1 : H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    o->space = o->file < 0 ? -1 : H5Screate_simple(3, dims, NULL);
    hid_t dcpl = o->space < 0 ? -1 : H5Pcreate(H5P_DATASET_CREATE);
    unsigned char fv[8];
    if (dcpl >= 0 && m->has_fill) { /* the fill in the dataset's type */
        trex_dtype_put(m->type, m->fill, fv); /* export checked it fits */
        H5Pset_fill_value(dcpl, o->mtype, fv);
    }
    o->dset = dcpl < 0 ? -1
                       : H5Dcreate2(o->file, name, ft, o->space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    st = o->dset < 0 ? -1 : put_doubles(o->dset, "spacing", m->spacing, 3);
    if (st >= 0)
        st = put_doubles(o->dset, "origin", m->origin, 3);
    if (st >= 0)
        st = put_doubles(o->dset, "direction", m->direction, 9);
    if (st >= 0 && m->has_fill)
        st = put_doubles(o->dset, "_FillValue", &m->fill, 1);
    if (st >= 0 && m->scale != 0) {
        st = put_doubles(o->dset, "scale_factor", &m->scale, 1);
        if (st >= 0)
            st = put_doubles(o->dset, "add_offset", &m->offset, 1);
    }
    if (st >= 0 && m->units && m->units[0])
        st = put_text(o->dset, "units", m->units);
    if (st >= 0 && m->nlevels)
        st = put_doubles(o->dset, "trex_original_levels", m->levels, m->nlevels);
    if (st >= 0 && m->time == m->time) {
        st = put_doubles(o->dset, "time", &m->time, 1);
        if (st >= 0 && m->time_units && m->time_units[0])
            st = put_text(o->dset, "time_units", m->time_units);
    }
    if (dcpl >= 0)
        H5Pclose(dcpl);
    if (ft >= 0)
        H5Tclose(ft);
    if (st < 0) {
        h5_out_close(o, 1, e);
        return trex_err_set(e, -EIO, "%s: cannot create the HDF5 file and its dataset", path);
    }
    w->ctx = o;
    w->write = h5_out_write;
    w->close = h5_out_close;
    return 0;
}
