/* trex io: sources, the input of a conversion -- raw and NRRD files, or a
 * function of the voxel coordinates. */
#ifndef TREX_SOURCE_H
#define TREX_SOURCE_H

#include "trex_quant.h"
#include "trex_common.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- sources: the input of a conversion --------------------------- */
/* Describes raw input files (all alike); NULL selects NRRD. */
struct trex_raw_desc {
    uint32_t dims[3];
    enum trex_dtype type;
    int big_endian;
    uint64_t header_bytes;
};
/* Values that are missing (no data): any of `values`, and any outside
 * [lo, hi]; NaN always.  Missing voxels are read as NaN. */
#define TREX_MAX_MISSING 8
struct trex_missing {
    unsigned nvalues;
    double values[TREX_MAX_MISSING];
    double lo, hi;
};
/* How to open inputs: raw != NULL describes raw files; var names a NetCDF
 * variable; missing (in physical units, after a header's scaling) adds to
 * what the files say is missing. */
struct trex_source_opts {
    const struct trex_raw_desc *raw;
    const char *var;           /* NetCDF variable, VTK point-data array */
    const char *dataset;       /* HDF5 */
    const struct trex_missing *missing;
    double dz;                 /* > 0: the spacing uneven z levels are resampled
                                  to (default: their finest step) */
    const double *times;       /* optional: each input file's time (one step each) */
};
struct trex_source;
int trex_source_open_opts(const char *const *paths, size_t n, const struct trex_source_opts *o,
                          struct trex_source **out, struct trex_err *e);
/* Opens n input files forming a time series: one step per file, or one
 * 4-D NRRD or NIfTI whose last axis is time (or several, concatenated).
 * Without raw, each file's format is told by its name (trex_format_of:
 * .nii, .nii.gz, .hdr, .img are NIfTI) else NRRD.  Checks
 * every file's size against its header or description up front. */
int trex_source_open(const char *const *paths, size_t n, const struct trex_raw_desc *raw,
                     struct trex_source **out, struct trex_err *e);
void trex_source_close(struct trex_source *s);
const uint32_t *trex_source_dims(const struct trex_source *s);
uint32_t trex_source_steps(const struct trex_source *s);
enum trex_dtype trex_source_dtype(const struct trex_source *s);
int trex_source_swap(const struct trex_source *s);  /* file order != host */
/* spacing, origin and direction (as trex_manifest's) from the headers:
 * 1, 0 and the identity for raw; returns 1 if the files say them */
int trex_source_geometry(const struct trex_source *s, double spacing[3], double origin[3],
                         double direction[9]);
/* The header's value scaling (NIfTI scl_slope/scl_inter): value =
 * scale * stored + shift; returns 1 unless it is the identity. */
int trex_source_scale(const struct trex_source *s, double *scale, double *shift);
/* The type of the files' voxels; trex_source_dtype is the type read, a
 * float type when missing values are read as NaN. */
enum trex_dtype trex_source_stored_dtype(const struct trex_source *s);
/* "raw", "nrrd", "nifti", "netcdf", "hdf5", "vti", "pvd" or "function": the first input's format. */
const char *trex_source_format(const struct trex_source *s);
/* The variable's name and (in *units) its units, "" where the first
 * input does not say: NetCDF's variable and units attribute, an HDF5
 * dataset's path, a VTK array's name. */
const char *trex_source_variable(const struct trex_source *s, const char **units);
/* Each step's time (NaN where unknown) and its units ("" if none said), or
 * NULL when no file says: NetCDF's time coordinate, a .pvd's timesteps. */
const double *trex_source_times(const struct trex_source *s, const char **units);
/* Uneven z levels (NetCDF depths), resampled to uniform planes: their
 * number and coordinates (NULL and 0 when z is even), and the largest
 * difference between an original level's value and the resampled field
 * there, over the planes read so far (physical units). */
uint32_t trex_source_levels(const struct trex_source *s, const double **coords, double *err);
/* NULL, or one line the user should see about how the inputs were read
 * (for example a NIfTI sform that could not be used). */
const char *trex_source_note(const struct trex_source *s);
/* Bytes of all input data. */
uint64_t trex_source_bytes(const struct trex_source *s);
/* Reads planes [z, z + nz) of `step` (raw bytes in file order) into buf.
 * Gzip inputs are cheapest read in increasing order. */
int trex_source_read_planes(struct trex_source *s, uint32_t step, uint32_t z, uint32_t nz,
                            void *buf, struct trex_err *e);
/* 1 unless some input must be read in order: gzip, data a library reads
 * (filtered NetCDF/HDF5 chunks), z levels being resampled. */
int trex_source_seekable(const struct trex_source *s);
/* Rows [y, y + ny) of plane z of `step`, for seekable sources; safe to
 * call from several threads at once. */
int trex_source_read_rows(struct trex_source *s, uint32_t step, uint32_t z, uint32_t y,
                          uint32_t ny, void *buf, struct trex_err *e);

/* ---- writing users' formats --------------------------------------- */
/* A single-file NIfTI-1 header (.nii, little-endian host) for a 3-D volume
 * of `type`, its voxels to follow at byte TREX_NIFTI_HEADER_BYTES: spacing,
 * origin and direction as the sform and the qform, values slope * stored
 * + inter (slope 0: none). */
#define TREX_NIFTI_HEADER_BYTES 352
int trex_nifti_encode(const uint32_t dims[3], enum trex_dtype type, const double spacing[3],
                      const double origin[3], const double dir[9], double slope, double inter,
                      unsigned char out[TREX_NIFTI_HEADER_BYTES], struct trex_err *e);

/* NetCDF-4 and HDF5 files of one 3-D volume, written plane by plane
 * through their libraries (trex export).  The volume's x is the fastest
 * axis; `origin` is voxel 0's world position. */
struct trex_export_meta {
    uint32_t dims[3];
    enum trex_dtype type;
    double spacing[3], origin[3], direction[9];
    const char *variable, *units;  /* "" or NULL: "values", none */
    double scale, offset;          /* scale != 0: value = scale * stored + offset
                                      (codes of a linear map) */
    int has_fill;                  /* missing voxels are there, stored as fill */
    double fill;
    const double *levels;          /* the uneven z levels the store came from */
    uint32_t nlevels;
    double time;                   /* the step's time (NaN: none) */
    const char *time_units;
};
struct trex_lib_writer {
    void *ctx;
    /* planes [z, z + nz), x fastest, host order */
    int (*write)(void *ctx, uint32_t z, uint32_t nz, const void *buf, struct trex_err *e);
    /* finishes the file (0) or abandons it; ctx is freed either way */
    int (*close)(void *ctx, int abandon, struct trex_err *e);
};
/* NetCDF-4: variable(z, y, x), or (time, z, y, x) with the step's time,
 * CF coordinate variables x, y, z from spacing and origin (a flipped axis
 * as a decreasing coordinate; *warn set when the direction is not
 * diagonal, which CF coordinates cannot hold), scale_factor/add_offset,
 * _FillValue, units.  HDF5: dataset /variable with the attributes
 * trex_hdf5_header reads (spacing, origin, direction, _FillValue, units,
 * scale_factor/add_offset).  The file at `path` is created or replaced. */
int trex_netcdf_export(const char *path, const struct trex_export_meta *m,
                       struct trex_lib_writer *w, int *warn, struct trex_err *e);
int trex_hdf5_export(const char *path, const struct trex_export_meta *m,
                     struct trex_lib_writer *w, struct trex_err *e);

/* A source whose values a function makes (trex gen's fields, tests). */
struct trex_source_fn {
    uint32_t dims[3], steps;
    enum trex_dtype type;      /* of the values rows() writes, host byte order */
    /* Rows [y, y + ny) of plane z of step t into buf, x fastest; called
     * from several threads at once. */
    int (*rows)(void *ctx, uint32_t t, uint32_t z, uint32_t y, uint32_t ny, void *buf,
                struct trex_err *e);
    /* Optional: called from one thread, steps in increasing order, before
     * rows() is asked for any row of step t. */
    int (*begin_step)(void *ctx, uint32_t t, struct trex_err *e);
    void *ctx;
    double spacing[3], origin[3]; /* 0 spacing: 1 */
    double direction[9];          /* all zero: the identity */
};
int trex_source_open_fn(const struct trex_source_fn *fn, struct trex_source **out,
                        struct trex_err *e);
/* Readers of a source call this before the planes or rows of step t, in
 * increasing t: the function source's begin_step (files: nothing). */
int trex_source_begin_step(struct trex_source *s, uint32_t t, struct trex_err *e);

#ifdef __cplusplus
}
#endif
#endif
