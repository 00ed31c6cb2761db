/* rawtonc: raw steps (x fastest) -> one NetCDF-4 file with the variable
 * `v` (time, z, y, x), written plane by plane with libnetcdf (its default
 * chunking, no compression unless -z), for bench/bench_convert_formats.sh.
 *   rawtonc -d X,Y,Z -t u8|i16|f32 [-z LEVEL] -o OUT.nc STEP.raw...  */
#include <netcdf.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define CK(x)                                                                                \
    do {                                                                                     \
        int st_ = (x);                                                                       \
        if (st_ != NC_NOERR) {                                                               \
            fprintf(stderr, "rawtonc: %s: %s\n", #x, nc_strerror(st_));                      \
            return 1;                                                                        \
        }                                                                                    \
    } while (0)

int main(int argc, char **argv)
{
    size_t X = 0, Y = 0, Z = 0;
    const char *type = "u8", *out = NULL;
    int level = 0, c;
    while ((c = getopt(argc, argv, "d:t:o:z:")) != -1) {
        if (c == 'd' && sscanf(optarg, "%zu,%zu,%zu", &X, &Y, &Z) != 3)
            return fprintf(stderr, "rawtonc: -d X,Y,Z\n"), 2;
        if (c == 't')
            type = optarg;
        if (c == 'o')
            out = optarg;
        if (c == 'z')
            level = atoi(optarg);
    }
    if (!X || !out || optind >= argc)
        return fprintf(stderr, "usage: rawtonc -d X,Y,Z -t u8|i16|f32 [-z L] -o OUT STEP...\n"), 2;
    nc_type nt = !strcmp(type, "u8") ? NC_UBYTE : !strcmp(type, "i16") ? NC_SHORT : NC_FLOAT;
    size_t ts = nt == NC_UBYTE ? 1 : nt == NC_SHORT ? 2 : 4, plane = X * Y * ts;
    int nc, dims[4], v;
    CK(nc_create(out, NC_NETCDF4 | NC_CLOBBER, &nc));
    CK(nc_def_dim(nc, "time", NC_UNLIMITED, &dims[0]));
    CK(nc_def_dim(nc, "z", Z, &dims[1]));
    CK(nc_def_dim(nc, "y", Y, &dims[2]));
    CK(nc_def_dim(nc, "x", X, &dims[3]));
    CK(nc_def_var(nc, "v", nt, 4, dims, &v));
    if (level)
        CK(nc_def_var_deflate(nc, v, 0, 1, level));
    /* a chunk cache for every chunk one plane touches, so that a chunk is
     * compressed once, not once per plane written into it */
    int storage;
    size_t ck[4];
    CK(nc_inq_var_chunking(nc, v, &storage, ck));
    if (storage == NC_CHUNKED) {
        size_t n = ((Y + ck[2] - 1) / ck[2]) * ((X + ck[3] - 1) / ck[3]);
        CK(nc_set_var_chunk_cache(nc, v, n * ck[0] * ck[1] * ck[2] * ck[3] * ts * 5 / 4,
                                  n * 13 + 521, 1.0f));
    }
    CK(nc_enddef(nc));
    unsigned char *buf = malloc(plane);
    for (int s = optind; s < argc; s++) {
        FILE *f = fopen(argv[s], "rb");
        if (!f)
            return perror(argv[s]), 1;
        for (size_t z = 0; z < Z; z++) {
            if (fread(buf, 1, plane, f) != plane)
                return fprintf(stderr, "rawtonc: %s is short\n", argv[s]), 1;
            size_t start[4] = {(size_t)(s - optind), z, 0, 0}, count[4] = {1, 1, Y, X};
            CK(nc_put_vara(nc, v, start, count, buf));
        }
        fclose(f);
    }
    free(buf);
    CK(nc_close(nc));
    return 0;
}
