/* libFuzzer target for the users'-format headers read through their
 * reference libraries (NIfTI through libnifti2, classic NetCDF and
 * netCDF-4 through libnetcdf, HDF5 through libhdf5 -- under the guard that
 * parses it in a child first, io/guard.c -- VTK XML image data and
 * ParaView collections through expat) and trex's code around them
 * (io/nifti.c, io/netcdf.c with its walk of classic headers, io/hdf5.c
 * with its chunk table and direct reads, io/vti.c with its base64,
 * zlib-block and ascii streams, io/source.c): the input's first byte picks the
 * format and whether the rest is stored gzip-compressed; the rest is written to a
 * file of that format's name and opened as convert opens it.  Besides "no
 * crash", it checks what the source promises: a one-line message naming
 * the file on error; on success sane dims and steps, and every plane of the
 * first step read (or refused with a message) when it is small. */
#include "trex_io.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const char *const suffix[] = {".nii", ".nii.gz", ".nc", ".vti", ".pvd", ".h5"};

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    /* a library that loops gives up well within libFuzzer's -timeout */
    setenv("TREX_LIB_GUARD_SECONDS", "2", 1);
    return 0;
}

static void one_line(const struct trex_err *e, const char *path)
{
    if (!strstr(e->msg, path) || strchr(e->msg, '\n'))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    unsigned mode = data[0] % (sizeof suffix / sizeof suffix[0]);
    char path[64];
    snprintf(path, sizeof path, "/tmp/trex-fuzz-src-%d%s", (int)getpid(), suffix[mode]);
    if (mode == 1) {
        gzFile gz = gzopen(path, "wb1");
        if (!gz)
            return 0;
        if (size > 1)
            gzwrite(gz, data + 1, (unsigned)(size - 1));
        gzclose(gz);
    } else {
        FILE *f = fopen(path, "wb");
        if (!f)
            return 0;
        fwrite(data + 1, 1, size - 1, f);
        fclose(f);
    }
    struct trex_source *s;
    struct trex_err e;
    const char *paths[] = {path};
    int r = trex_source_open(paths, 1, NULL, &s, &e);
    if (r < 0) {
        one_line(&e, path);
    } else {
        const uint32_t *d = trex_source_dims(s);
        if (!d[0] || !d[1] || !d[2] || d[0] > TREX_MAX_DIM || d[1] > TREX_MAX_DIM ||
            d[2] > TREX_MAX_DIM || !trex_source_steps(s))
            abort();
        uint64_t plane = (uint64_t)d[0] * d[1] * trex_dtype_size(trex_source_dtype(s));
        if (plane * d[2] <= (1u << 20)) {
            void *buf = malloc(plane ? plane : 1);
            for (uint32_t z = 0; buf && z < d[2]; z++)
                if (trex_source_read_planes(s, 0, z, 1, buf, &e) < 0) {
                    one_line(&e, path);
                    break;
                }
            free(buf);
        }
        trex_source_close(s);
    }
    unlink(path);
    return 0;
}
