/* NetCDF and HDF5 data that trex reads itself (io/hdf5.c trex_hdf5_direct,
 * the classic-file walk in io/netcdf.c) against the same data read by the
 * libraries: files written here through libnetcdf and libhdf5 in every
 * storage layout, opened as a conversion opens them, every row read back
 * in a scrambled order from two threads and compared with the values
 * written.  A layout trex must read itself (seekable) or must leave to the
 * library (filters, unwritten chunks) is checked too.  Exit 0: all passed. */
#include "harness.h"
#include "trex_source.h"

#include <hdf5.h>
#include <netcdf.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char dir[] = "/tmp/trex-direct-XXXXXX";

#define NC(x)                                                                               \
    do {                                                                                    \
        int st_ = (x);                                                                      \
        if (st_ != NC_NOERR) {                                                              \
            fprintf(stderr, "%s:%d: %s: %s\n", __FILE__, __LINE__, #x, nc_strerror(st_));    \
            exit(1);                                                                        \
        }                                                                                   \
    } while (0)
#define H5(x)                                                                               \
    do {                                                                                    \
        if ((x) < 0) {                                                                      \
            fprintf(stderr, "%s:%d: %s failed\n", __FILE__, __LINE__, #x);                  \
            exit(1);                                                                        \
        }                                                                                   \
    } while (0)

/* Odd sizes, so that chunks end past the data on every axis. */
enum { T = 3, Z = 13, Y = 11, X = 9 };

/* The value written at (t, z, y, x); exact in every type used. */
static double val(int t, int z, int y, int x) { return (t * 37 + z * 17 + y * 5 + x * 3) % 120; }

static char *path_of(const char *name)
{
    static char p[8][256];
    static int k;
    char *s = p[k++ % 8];
    snprintf(s, sizeof p[0], "%s/%s", dir, name);
    return s;
}

static void fill_short(short *v, int t)
{
    for (int z = 0; z < Z; z++)
        for (int y = 0; y < Y; y++)
            for (int x = 0; x < X; x++)
                *v++ = (short)val(t, z, y, x);
}

/* ---- reading back ---------------------------------------------------- */
struct job {
    struct trex_source *s;
    unsigned worker;
    int bad;
    char msg[1100];
};

static double as_double(const void *p, enum trex_dtype t, size_t i)
{
    switch (t) {
    case TREX_DT_U8: return ((const uint8_t *)p)[i];
    case TREX_DT_I16: return ((const int16_t *)p)[i];
    case TREX_DT_F32: return ((const float *)p)[i];
    case TREX_DT_F64: return ((const double *)p)[i];
    default: return -1e300;
    }
}

static void *read_rows(void *arg)
{
    struct job *j = arg;
    enum trex_dtype t = trex_source_dtype(j->s);
    int sw = trex_source_swap(j->s);
    size_t w = trex_dtype_size(t);
    unsigned char buf[4 * X * 8];
    /* the rows of every step, two at a time, in a scrambled order; worker
     * w takes every other pair */
    unsigned n = T * Z * ((Y + 1) / 2);
    for (unsigned i = j->worker; i < n && !j->bad; i += 2) {
        unsigned k = (i * 7919u) % n; /* 7919 is prime to n */
        int tt = (int)(k / (Z * ((Y + 1) / 2))), rest = (int)(k % (Z * ((Y + 1) / 2)));
        int z = rest / ((Y + 1) / 2), y = rest % ((Y + 1) / 2) * 2;
        uint32_t ny = y + 2 <= Y ? 2 : 1;
        struct trex_err e = {0};
        if (trex_source_read_rows(j->s, (uint32_t)tt, (uint32_t)z, (uint32_t)y, ny, buf, &e) < 0) {
            snprintf(j->msg, sizeof j->msg, "read_rows: %s", e.msg);
            j->bad = 1;
            break;
        }
        for (uint32_t r = 0; r < ny && !j->bad; r++)
            for (int x = 0; x < X; x++) {
                unsigned char v[8];
                memcpy(v, buf + (r * X + x) * w, w);
                for (size_t a = 0; sw && a < w / 2; a++) {
                    unsigned char c = v[a];
                    v[a] = v[w - 1 - a];
                    v[w - 1 - a] = c;
                }
                double got = as_double(v, t, 0), want = val(tt, z, y + (int)r, x);
                if (got != want) {
                    snprintf(j->msg, sizeof j->msg, "step %d (%d, %d, %d): %g, wrote %g", tt, x,
                             y + (int)r, z, got, want);
                    j->bad = 1;
                }
            }
    }
    return NULL;
}

/* Opens `files` (n of them: T steps in all) as convert does and checks
 * that trex reads them itself (seekable == 1) or leaves them to the
 * library (0), and that every value comes back. */
static void check_read(const char *what, const char **files, size_t n, const char *var,
                       int seekable)
{
    struct trex_source_opts o = {.var = var, .dataset = var};
    struct trex_source *s;
    struct trex_err e = {0};
    if (trex_source_open_opts(files, n, &o, &s, &e) < 0) {
        CHECK(0, "%s: open: %s", what, e.msg);
        return;
    }
    const uint32_t *d = trex_source_dims(s);
    CHECK(d[0] == X && d[1] == Y && d[2] == Z && trex_source_steps(s) == T,
          "%s: dims %ux%ux%u x %u", what, d[0], d[1], d[2], trex_source_steps(s));
    CHECK(trex_source_seekable(s) == seekable, "%s: seekable %d, want %d", what,
          trex_source_seekable(s), seekable);
    if (trex_source_seekable(s)) {
        struct job j[2] = {{s, 0, 0, ""}, {s, 1, 0, ""}};
        pthread_t th;
        CHECK(pthread_create(&th, NULL, read_rows, &j[1]) == 0, "thread");
        read_rows(&j[0]);
        pthread_join(th, NULL);
        for (int i = 0; i < 2; i++)
            CHECK(!j[i].bad, "%s: %s", what, j[i].msg);
    } else { /* in order, planes */
        size_t w = trex_dtype_size(trex_source_dtype(s));
        unsigned char *buf = malloc((size_t)X * Y * w);
        int bad = 0;
        for (int t = 0; t < T && !bad; t++)
            for (int z = 0; z < Z && !bad; z++) {
                if (trex_source_read_planes(s, (uint32_t)t, (uint32_t)z, 1, buf, &e) < 0) {
                    CHECK(0, "%s: read_planes: %s", what, e.msg);
                    bad = 1;
                    break;
                }
                for (int i = 0; i < X * Y && !bad; i++)
                    if (as_double(buf, trex_source_dtype(s), (size_t)i) !=
                        val(t, z, i / X, i % X)) {
                        CHECK(0, "%s: step %d plane %d voxel %d", what, t, z, i);
                        bad = 1;
                    }
            }
        free(buf);
    }
    trex_source_close(s);
}

/* ---- NetCDF ---------------------------------------------------------- */
/* v(time, z, y, x) of shorts; chunk NULL: contiguous (fixed time). */
static const char *nc4_file(const char *name, const size_t *chunk, int deflate, int skip_chunk)
{
    const char *p = path_of(name);
    int nc, dims[4], v;
    NC(nc_create(p, NC_CLOBBER | NC_NETCDF4, &nc));
    NC(nc_def_dim(nc, "time", chunk ? NC_UNLIMITED : T, &dims[0]));
    NC(nc_def_dim(nc, "z", Z, &dims[1]));
    NC(nc_def_dim(nc, "y", Y, &dims[2]));
    NC(nc_def_dim(nc, "x", X, &dims[3]));
    NC(nc_def_var(nc, "v", NC_SHORT, 4, dims, &v));
    if (chunk)
        NC(nc_def_var_chunking(nc, v, NC_CHUNKED, chunk));
    else
        NC(nc_def_var_chunking(nc, v, NC_CONTIGUOUS, NULL));
    if (deflate)
        NC(nc_def_var_deflate(nc, v, 1, 1, 4));
    NC(nc_enddef(nc));
    static short buf[Z * Y * X];
    for (int t = 0; t < T; t++) {
        fill_short(buf, t);
        size_t start[4] = {(size_t)t, 0, 0, 0}, count[4] = {1, Z, Y, X};
        if (skip_chunk && t == 1) { /* leave the first chunk of step 1 unwritten */
            start[1] = chunk[1];
            count[1] = Z - chunk[1];
            NC(nc_put_vara_short(nc, v, start, count, buf + chunk[1] * Y * X));
            continue;
        }
        NC(nc_put_vara_short(nc, v, start, count, buf));
    }
    NC(nc_close(nc));
    return p;
}

/* A classic file: record variables v (shorts) and, with `other`, w (an
 * int per record, so that v's records are not adjacent); v is written
 * through the library, as CDF-1 or 64-bit offset. */
static const char *classic_file(const char *name, int other, int fmt, int record)
{
    const char *p = path_of(name);
    int nc, dims[4], v, w;
    NC(nc_create(p, NC_CLOBBER | fmt, &nc));
    NC(nc_def_dim(nc, "time", record ? NC_UNLIMITED : T, &dims[0]));
    NC(nc_def_dim(nc, "z", Z, &dims[1]));
    NC(nc_def_dim(nc, "y", Y, &dims[2]));
    NC(nc_def_dim(nc, "x", X, &dims[3]));
    if (other)
        NC(nc_def_var(nc, "w", NC_INT, 1, dims, &w));
    NC(nc_def_var(nc, "v", NC_SHORT, 4, dims, &v));
    NC(nc_enddef(nc));
    static short buf[Z * Y * X];
    for (int t = 0; t < T; t++) {
        fill_short(buf, t);
        size_t start[4] = {(size_t)t, 0, 0, 0}, count[4] = {1, Z, Y, X};
        NC(nc_put_vara_short(nc, v, start, count, buf));
        if (other) {
            int iv = -t - 1;
            NC(nc_put_var1_int(nc, w, start, &iv));
        }
    }
    NC(nc_close(nc));
    return p;
}

/* ---- HDF5 ------------------------------------------------------------ */
/* A 4-D dataset "d" (time first) of type `ft` (file) written from `mt`
 * (memory) doubles; chunk NULL: contiguous. */
static const char *h5_file(const char *name, hid_t ft, const hsize_t *chunk, int deflate)
{
    const char *p = path_of(name);
    hid_t f = H5Fcreate(p, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    H5(f);
    hsize_t dims[4] = {T, Z, Y, X};
    hid_t sp = H5Screate_simple(4, dims, NULL), dcpl = H5Pcreate(H5P_DATASET_CREATE);
    if (chunk)
        H5(H5Pset_chunk(dcpl, 4, chunk));
    if (deflate)
        H5(H5Pset_deflate(dcpl, 4));
    hid_t d = H5Dcreate2(f, "d", ft, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5(d);
    static double buf[T * Z * Y * X];
    for (int t = 0, i = 0; t < T; t++)
        for (int z = 0; z < Z; z++)
            for (int y = 0; y < Y; y++)
                for (int x = 0; x < X; x++)
                    buf[i++] = val(t, z, y, x);
    H5(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf));
    H5Dclose(d);
    H5Pclose(dcpl);
    H5Sclose(sp);
    H5Fclose(f);
    return p;
}

int main(void)
{
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    /* netCDF-4 */
    const size_t ck[4] = {1, 4, 3, 5}, ckx[4] = {2, 5, 4, X};
    const char *f = nc4_file("chunked.nc", ck, 0, 0);
    check_read("netCDF-4, chunks across x", &f, 1, NULL, 1);
    f = nc4_file("rows.nc", ckx, 0, 0);
    check_read("netCDF-4, chunks of whole rows, two steps each", &f, 1, NULL, 1);
    f = nc4_file("contig.nc", NULL, 0, 0);
    check_read("netCDF-4, contiguous", &f, 1, NULL, 1);
    f = nc4_file("deflate.nc", ck, 1, 0);
    check_read("netCDF-4, deflate: the library", &f, 1, NULL, 0);
    f = nc4_file("partial.nc", ck, 0, 1);
    {   /* an unwritten chunk reads as the fill value, through the library */
        struct trex_source *s;
        struct trex_err e = {0};
        struct trex_source_opts o = {0};
        CHECK(trex_source_open_opts(&f, 1, &o, &s, &e) == 0, "partial: %s", e.msg);
        if (s) {
            CHECK(!trex_source_seekable(s), "an unwritten chunk: the library");
            trex_source_close(s);
        }
    }
    /* classic */
    f = classic_file("rec2.nc", 1, 0, 1);
    check_read("CDF-1, two record variables", &f, 1, "v", 1);
    f = classic_file("rec1.nc", 0, 0, 1);
    check_read("CDF-1, one record variable of odd size (no padding)", &f, 1, "v", 1);
    f = classic_file("fixed.nc", 1, NC_64BIT_OFFSET, 0);
    check_read("CDF-2, fixed time dimension", &f, 1, "v", 1);
    /* one classic step file and a netCDF-4 one: byte orders differ */
    {
        const char *two[2] = {classic_file("mixed1.nc", 0, 0, 1),
                              nc4_file("mixed2.nc", ck, 0, 0)};
        struct trex_source *s;
        struct trex_err e = {0};
        struct trex_source_opts o = {0};
        CHECK(trex_source_open_opts(two, 2, &o, &s, &e) == 0, "mixed: %s", e.msg);
        if (s) {
            CHECK(trex_source_steps(s) == 2 * T && trex_source_seekable(s), "mixed: steps %u",
                  trex_source_steps(s));
            int16_t a[X], b[X];
            CHECK(trex_source_read_rows(s, 1, 5, 4, 1, a, &e) == 0 &&
                      trex_source_read_rows(s, T + 1, 5, 4, 1, b, &e) == 0,
                  "mixed: %s", e.msg);
            int sw = trex_source_swap(s);
            for (int x = 0; x < X; x++) {
                int16_t va = sw ? (int16_t)__builtin_bswap16((uint16_t)a[x]) : a[x];
                int16_t vb = sw ? (int16_t)__builtin_bswap16((uint16_t)b[x]) : b[x];
                CHECK(va == val(1, 5, 4, x) && vb == val(1, 5, 4, x), "mixed x %d: %d %d", x, va,
                      vb);
            }
            trex_source_close(s);
        }
    }
    /* HDF5 */
    const hsize_t hc[4] = {2, 4, 3, 5};
    f = h5_file("be.h5", H5T_IEEE_F32BE, hc, 0);
    check_read("HDF5, big-endian float chunks", &f, 1, NULL, 1);
    f = h5_file("le64.h5", H5T_IEEE_F64LE, hc, 0);
    check_read("HDF5, double chunks", &f, 1, NULL, 1);
    f = h5_file("contig.h5", H5T_STD_U8LE, NULL, 0);
    check_read("HDF5, contiguous bytes", &f, 1, NULL, 1);
    f = h5_file("deflate.h5", H5T_STD_I16BE, hc, 1);
    check_read("HDF5, deflate: the library", &f, 1, NULL, 0);
    /* a truncated chunked file: refused at open or at the read, never read
     * past its end as zeros */
    {
        const char *t = h5_file("trunc.h5", H5T_IEEE_F32LE, hc, 0);
        struct stat st;
        stat(t, &st);
        if (truncate(t, st.st_size - 100) == 0) {
            struct trex_source *s = NULL;
            struct trex_err e = {0};
            struct trex_source_opts o = {0};
            int r = trex_source_open_opts(&t, 1, &o, &s, &e);
            if (r == 0) {
                float buf[X * Y];
                int bad = 0;
                for (int z = 0; z < Z && !bad; z++)
                    bad = trex_source_read_planes(s, T - 1, (uint32_t)z, 1, buf, &e) < 0;
                CHECK(bad && strstr(e.msg, "trunc.h5"), "a truncated file read whole (%s)", e.msg);
                trex_source_close(s);
            } else
                CHECK(strstr(e.msg, "trunc.h5"), "truncated: %s", e.msg);
        }
    }
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return t_done();
}
