/* Header formats whose voxels are one contiguous array in a file (plain or
 * gzip-compressed): what a header says, for io/source.c to read the data
 * as it reads raw input.  Internal to the io module. */
#ifndef TREX_FORMATS_H
#define TREX_FORMATS_H

#include "trex_io.h"

/* A reader of the voxels other than one contiguous array (NetCDF, HDF5).
 * Either `read`: a library reads planes [z, z + nz) of step `step`
 * (counted within the file) in host order, called from one thread, steps
 * and planes in increasing order; or `rows`: rows [y, y + ny) of plane z,
 * in the file's byte order (trex_hdr_info.big_endian), from any thread in
 * any order (trex reads the file itself: HDF5 chunks that are not
 * filtered). */
struct trex_lib_reader {
    void *ctx;
    int (*read)(void *ctx, uint32_t step, uint32_t z, uint32_t nz, void *buf,
                struct trex_err *e, const char *path);
    int (*rows)(void *ctx, uint32_t step, uint32_t z, uint32_t y, uint32_t ny, void *buf,
                struct trex_err *e, const char *path);
    void (*close)(void *ctx);
};

struct trex_hdr_info {
    uint32_t dims[3], nsteps;  /* nsteps: the 4th axis (time), 1 if none */
    enum trex_dtype type;
    int big_endian;
    char *data_path;           /* malloc'd: the file holding the voxels */
    uint64_t offset;           /* of the first voxel (uncompressed bytes) */
    uint64_t step_stride;      /* bytes from one step's first voxel to the
                                  next's (a NetCDF record), 0: a step's size */
    int more_after;            /* the file goes on after the voxels (VTK's
                                  appended data: other arrays, closing tags) */
    double spacing[3], origin[3], direction[9];
    double scale, shift;       /* value = scale * stored + shift */
    char note[320];            /* "" or one line worth telling the user */
    struct trex_missing missing; /* in stored units (lo, hi: -Inf, +Inf for none) */
    char name[64], units[64];  /* the variable's, when the format says */
    struct trex_lib_reader lib; /* lib.read or lib.rows != NULL: they read
                                   the voxels (data_path, offset unused) */
    double *times;             /* malloc'd, or NULL: each step's time (nsteps) */
    char time_units[64];
    double *zc;                /* malloc'd, or NULL: the dims[2] uneven (strictly
                                  monotonic) z coordinates, which the source
                                  resamples to a uniform spacing */
};

/* Frees what a header function returned in h (closing its reader). */
void trex_hdr_release(struct trex_hdr_info *h);

/* NIfTI-1 or NIfTI-2 (.nii, .nii.gz, .hdr/.img, gzip or not), through
 * Debian's nifti2 library: dims and steps (a 4th dimension is time), type,
 * byte order, scl_slope/scl_inter, and the sform (else the qform, else the
 * voxel sizes) as spacing, origin and an orthonormal direction matrix.
 * Errors name the file. */
int trex_nifti_header(const char *path, struct trex_hdr_info *h, struct trex_err *e);

/* NetCDF (classic or netCDF-4) through libnetcdf: the variable `var`, or
 * the only one of 3 or more dimensions (else an error listing them). */
int trex_netcdf_header(const char *path, const char *var, struct trex_hdr_info *h,
                       struct trex_err *e);

/* HDF5 through libhdf5: the dataset `dataset` (a path in the file), or
 * the only one of 3 or 4 dimensions (else an error listing them). */
int trex_hdf5_header(const char *path, const char *dataset, struct trex_hdr_info *h,
                     struct trex_err *e);

/* Where the HDF5 file at `path` holds dataset `dataset` (of `rank` 3, or
 * 4 with time first, and the dims h->dims and h->nsteps say), when trex
 * can read it without the library, which is then thread-safe and in any
 * order: contiguous storage (h->data_path and h->offset, as raw data), or
 * chunks without filters, all written (h->lib.rows).  Sets h->big_endian.
 * 1 if so, 0 if the library must read it (filters, unwritten chunks,
 * external or virtual storage, or anything unexpected); never an error. */
int trex_hdf5_direct(const char *path, const char *dataset, int rank, struct trex_hdr_info *h);

/* Runs fn(ctx), a parse of `path` by library `lib` ("HDF5"), first in a
 * child process (io/guard.c): 0 when the child finished in time (the
 * caller then parses for real), else an error naming the file -- the
 * library crashed, or did not finish in TREX_LIB_GUARD_SECONDS (default
 * 60).  fn's own errors are not reported: the caller's parse meets them. */
int trex_lib_guard(const char *path, const char *lib, int (*fn)(void *ctx), void *ctx,
                   struct trex_err *e);
/* Reads the chunk index of `dataset` in the HDF5 file at `path` (every
 * chunk's entry), so that a guarded parse meets a corrupt index. */
void trex_hdf5_touch(const char *path, const char *dataset);

/* VTK XML image data through expat: the point-data array `var`, else the
 * Scalars one, else the only scalar one. */
int trex_vti_header(const char *path, const char *var, struct trex_hdr_info *h,
                    struct trex_err *e);
/* The .vti files a ParaView collection lists, in the order of their
 * timesteps, and those timesteps (malloc'd; relative names made relative
 * to the .pvd's folder). */
int trex_pvd_list(const char *path, char ***files, double **times, size_t *n,
                  struct trex_err *e);

/* "vti", "pvd" by name; "hdf5" for .h5, .hdf5, .he5, .hdf or HDF5's signature (but .nc files
 * are netCDF-4, read through libnetcdf); "nifti" for names ending .nii, .nii.gz, .hdr, .hdr.gz, .img, .img.gz;
 * "netcdf" for .nc, .nc4, .cdf, .netcdf or a file starting with CDF's
 * magic; "nrrd" otherwise. */
const char *trex_format_of(const char *path);

#endif
