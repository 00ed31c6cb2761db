/* trex io: the brick store on the read side -- its geometry, manifest,
 * index records, opening, synchronous reads, and removal.  docs/FORMAT.md
 * is the byte-by-byte description of the store. */
#ifndef TREX_STORE_H
#define TREX_STORE_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "trex_common.h"
#include "trex_quant.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TREX_FORMAT_VERSION 1
#define TREX_ALIGN 4096u         /* brick header size and payload padding */
#define TREX_MAX_STRIPES 64
#define TREX_MAX_DIM (1u << 20)  /* per-axis limit, voxels */
#define TREX_MAX_STEPS (1u << 20)


/* ---- big buffers --------------------------------------------------- */
/* n bytes of zeroed memory, 2 MiB-aligned and marked for transparent huge
 * pages (fewer page faults and TLB misses for the hot buffers); NULL on
 * failure.  Free only with trex_free_huge(p, n). */
void *trex_alloc_huge(size_t n);
void trex_free_huge(void *p, size_t n);

/* ---- payload checksums --------------------------------------------- */
/* XXH3-64 of n bytes, the checksum a store's index keeps for each
 * payload; the same value as libxxhash's XXH3_64bits, computed by the
 * fastest implementation this CPU has (io/hash.c). */
uint64_t trex_hash(const void *p, size_t n);

/* ---- store geometry ----------------------------------------------- */
struct trex_geom {
    uint32_t dims[3];      /* volume, voxels */
    uint32_t brick[3];     /* interior brick edge per axis (<= dims) */
    uint32_t ghost;        /* ghost width, voxels, each side */
    uint32_t nb[3];        /* bricks per axis */
    uint32_t nbricks;
    uint32_t sdims[3];     /* stored brick dims = brick + 2*ghost */
    unsigned bits;         /* 8, 12, 16 */
    uint32_t vbytes;       /* 1 or 2 */
    uint64_t payload_bytes;/* sdims product * vbytes */
    uint64_t slot_bytes;   /* payload rounded up to TREX_ALIGN */
};
/* Validates and derives everything from dims, brick edge, ghost, bits.
 * -EINVAL / -EOVERFLOW with a message on absurd input. */
int trex_geom_init(struct trex_geom *g, const uint32_t dims[3],
                   const uint32_t brick[3], uint32_t ghost, unsigned bits,
                   struct trex_err *e);
/* Brick index from brick coordinates; x fastest. */
static inline uint32_t trex_geom_brick_id(const struct trex_geom *g, uint32_t bx,
                                          uint32_t by, uint32_t bz)
{
    return bx + g->nb[0] * (by + g->nb[1] * bz);
}
void trex_geom_brick_coord(const struct trex_geom *g, uint32_t b, uint32_t c[3]);
/* Interior voxel box [lo, hi) of brick b, clipped to the volume. */
void trex_geom_brick_box(const struct trex_geom *g, uint32_t b, uint32_t lo[3],
                         uint32_t hi[3]);
/* The volume voxel that stored voxel s (0 .. sdims - 1) of a brick whose
 * interior starts at voxel lo holds, on one axis of n voxels: lo - ghost
 * + s clamped to [0, n - 1] (ghosts repeat their neighbours; edges repeat
 * the edge voxel).  docs/FORMAT.md, "Geometry". */
static inline uint32_t trex_geom_source(int64_t lo, uint32_t ghost, int64_t s, uint32_t n)
{
    int64_t v = lo - (int64_t)ghost + s;
    return v < 0 ? 0 : v >= (int64_t)n ? n - 1 : (uint32_t)v;
}

/* ---- orientation -------------------------------------------------- */
/* A direction matrix as in trex_manifest.direction.  An all-zero matrix
 * (a parameter left unset) stands for the identity. */
void trex_direction_identity(double d[9]);
int trex_direction_is_identity(const double d[9]);
/* 0 when the columns are unit vectors and orthogonal within 1e-6; else
 * -EINVAL with the reason (a sheared or degenerate matrix). */
int trex_direction_check(const double d[9], struct trex_err *e);
/* World position of index coordinates ijk (fractional allowed). */
void trex_index_to_world(const double spacing[3], const double origin[3], const double d[9],
                         const double ijk[3], double w[3]);
/* The world box of the volume's voxel centres (its eight corners), and
 * their centre. */
void trex_world_bounds(const uint32_t dims[3], const double spacing[3], const double origin[3],
                       const double d[9], double lo[3], double hi[3], double centre[3]);

/* ---- manifest ----------------------------------------------------- */
#define TREX_HIST_BINS 256
struct trex_manifest {
    unsigned version;
    struct trex_geom geom;
    uint32_t steps;
    double spacing[3], origin[3];
    /* orientation: column a (direction[3 * r + a], r = 0..2) is the unit
     * world vector of index axis a; orthonormal (flips, permutations,
     * rotations); the identity when the manifest has no direction line.
     * World position of voxel (i, j, k): origin + D (spacing * ijk). */
    double direction[9];
    struct trex_qmap map;
    uint64_t store_id;     /* content hash; also in every brick header */
    uint32_t nstripes;
    char *stripe[TREX_MAX_STRIPES]; /* directory of each stripe (malloc'd);
                                       relative paths are relative to the
                                       store directory */
    char source[256];      /* free text: what the data came from */
    /* uneven z levels the store was resampled from (NetCDF depths): their
     * world z coordinates, nlevels of them (malloc'd; NULL, 0: none) */
    double *levels;
    uint32_t nlevels;
    /* each step's time (malloc'd, steps of them; NaN unknown) and its
     * units, when the input said (NetCDF, .pvd); NULL, "": none */
    double *times;
    char time_units[64];
    /* what the values are, when the input said (NetCDF's variable and its
     * units attribute, an HDF5 dataset, a VTK array): one line each, "" */
    char variable[64], units[64];
    /* the codes of a sample of the voxels (every 4th row of every 4th
     * plane of every step), in TREX_HIST_BINS bins of equal code width,
     * missing voxels not counted; has_hist 0: the manifest has none */
    int has_hist;
    uint64_t hist[TREX_HIST_BINS];
    uint64_t nan, pinf, ninf, below, above, nonpos; /* conversion counts */
};

/* ---- index records (the codecs of manifest, index and brick headers are
 * internal: io/format.h) -------------------------------------------- */
struct trex_brick_rec {
    uint64_t checksum;     /* XXH3-64 of the payload (unpadded) */
    uint32_t qmin, qmax;   /* code range of the payload incl. ghosts */
    uint32_t nan;          /* special values in the interior */
    uint32_t inf;
    uint32_t flags;        /* TREX_REC_* */
    uint32_t reserved;
};

/* ---- store (read side) -------------------------------------------- */
struct trex_store;
/* Opens and validates manifest, index and every brick header (magic,
 * store id, geometry, file size).  Errors name the file. */
int trex_store_open(const char *dir, struct trex_store **out,
                    struct trex_err *e);
void trex_store_close(struct trex_store *s);
const struct trex_manifest *trex_store_manifest(const struct trex_store *s);
const struct trex_geom *trex_store_geom(const struct trex_store *s);
const struct trex_brick_rec *trex_store_rec(const struct trex_store *s,
                                            uint32_t step, uint32_t brick);
/* The least and greatest code present over every step and brick (from
 * the index; *qlo > *qhi for a store without bricks). */
void trex_store_codes_present(const struct trex_store *s, uint32_t *qlo, uint32_t *qhi);
/* Path of brick b's file (valid while the store is open). */
const char *trex_store_brick_path(const struct trex_store *s, uint32_t brick);
uint32_t trex_store_brick_stripe(const struct trex_store *s, uint32_t brick);
/* Byte offset of (step, brick) inside the brick file. */
uint64_t trex_store_payload_offset(const struct trex_store *s, uint32_t step);
/* Synchronous read of one payload into buf (payload_bytes).  Verifies the
 * checksum when `verify`; -EBADMSG on mismatch. */
int trex_store_read(struct trex_store *s, uint32_t step, uint32_t brick,
                    void *buf, int verify, struct trex_err *e);
/* Total bytes of all brick files. */
uint64_t trex_store_bytes(const struct trex_store *s);
/* The voxels of step `step` in the box [lo, hi) (volume voxels), gathered
 * from every brick that overlaps it (each read and checked once), into
 * codes: (hi - lo) product entries, x fastest, codes above the bit depth
 * saturated to the top code.  0, -EINTR once *cancel is set, or -errno
 * with e naming the file. */
int trex_store_read_box(struct trex_store *s, uint32_t step, const uint32_t lo[3],
                        const uint32_t hi[3], uint16_t *codes, const atomic_int *cancel,
                        struct trex_err *e);
/* The value at world position p of step `step` (trex probe): trilinear
 * over the eight voxel centres around it, dequantized, missing voxels left
 * out and the others' weights renormalised (missing below half the
 * weight: the renderers' rule), with half a code's width of the map at the
 * corners used as the error bound.  inside 0: p is outside the volume
 * (nothing read).  Reads only those voxels' bricks. */
struct trex_probe {
    int inside, missing;
    double value, bound;
};
int trex_store_probe(struct trex_store *s, uint32_t step, const double p[3],
                     struct trex_probe *out, const atomic_int *cancel, struct trex_err *e);

/* ---- what the system says about a store's files (io/probe.c) ------ */
/* Drops the page cache of every brick file (posix_fadvise DONTNEED): the
 * next reads come from the device.  0 or -errno with the file named. */
int trex_store_drop_cache(struct trex_store *s, struct trex_err *e);
/* Percent of the brick files' pages in the page cache (mincore), or -1
 * when it cannot be known (a file neither owned nor writable by the
 * caller reads as all resident, so it is not asked). */
double trex_store_resident(struct trex_store *s);
/* /sys/dev/block/MAJ:MIN/stat of the device holding brick 0 (malloc'd),
 * or NULL (not a block device: tmpfs, overlay, ...). */
char *trex_store_devstat_path(const struct trex_store *s);
struct trex_devstat {
    int ok;
    uint64_t ios, sectors, ticks; /* reads completed, sectors read, ms spent by reads */
};
void trex_devstat_read(const char *path, struct trex_devstat *d);

/* Removes the store at dir: exactly the files its manifest and index list
 * (brick files in every stripe, inside or outside, index, manifest) and
 * the directories that held them.  A directory holding anything else is
 * refused, naming the first foreign file, and nothing is removed. */
int trex_store_remove(const char *dir, struct trex_err *e);

#ifdef __cplusplus
}
#endif
#endif
