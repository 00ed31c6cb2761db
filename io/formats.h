/* Header formats whose voxels are one contiguous array in a file (plain or
 * gzip-compressed): what a header says, for io/source.c to read the data
 * as it reads raw input.  Internal to the io module. */
#ifndef TREX_FORMATS_H
#define TREX_FORMATS_H

#include "trex_io.h"

struct trex_hdr_info {
    uint32_t dims[3], nsteps;  /* nsteps: the 4th axis (time), 1 if none */
    enum trex_dtype type;
    int big_endian;
    char *data_path;           /* malloc'd: the file holding the voxels */
    uint64_t offset;           /* of the first voxel (uncompressed bytes) */
    double spacing[3], origin[3], direction[9];
    double scale, shift;       /* value = scale * stored + shift */
    char note[320];            /* "" or one line worth telling the user */
};

/* NIfTI-1 or NIfTI-2 (.nii, .nii.gz, .hdr/.img, gzip or not), through
 * Debian's nifti2 library: dims and steps (a 4th dimension is time), type,
 * byte order, scl_slope/scl_inter, and the sform (else the qform, else the
 * voxel sizes) as spacing, origin and an orthonormal direction matrix.
 * Errors name the file. */
int trex_nifti_header(const char *path, struct trex_hdr_info *h, struct trex_err *e);

/* "nifti" for names ending .nii, .nii.gz, .hdr, .hdr.gz, .img, .img.gz;
 * "nrrd" otherwise. */
const char *trex_format_of(const char *path);

#endif
