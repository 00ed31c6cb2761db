/* Internals of the ray caster shared by its files: the per-ray state,
 * the packets of the SIMD loops, and the loops themselves.  raycast.c
 * dispatches one brick to them; march_scalar.c, march_avx2.c (built with
 * -mavx2) and march_avx512.c (built with -mavx512f) hold one loop family
 * each; cells.c the macro-cells; footprint.c where a brick lands on
 * screen. */
#ifndef TREX_RAYCAST_PRIV_H
#define TREX_RAYCAST_PRIV_H

#include "trex_render.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define TREX_HAVE_SIMD_PATHS 1 /* march_avx2.c and march_avx512.c are built */
#endif

/* Everything a ray needs, set once per brick and ray. */
struct ray {
    const unsigned char *data;
    size_t sx, sy, sz;
    double base[3], ov[3], sv[3];
    double smax[3];        /* largest stored coordinate a cell may start at */
    const struct trex_tf_entry *ftab; /* the table at every 1 / fine of a
                              code (trex_tf_table.fent), read nearest */
    float fine;
    float qtop;            /* n - 1, the last code of the table: samples above
                              it (a store's payload may hold any 16-bit word)
                              saturate to it, as everywhere in trex */
    float ert;
    const struct trex_preint *pre;
    double kin, kout;      /* pre-integrated: where the ray enters and leaves
                              the volume, in samples (kin >= 0) */
    float ka, kd, ks, shin;
    float gscale[3];       /* code gradient per voxel -> per world unit */
    float dir[3];          /* ray direction (world) */
    const uint8_t *empty;  /* macro-cells, or NULL */
    uint32_t ncell[3];
    double ghost;
    /* the shading loops' (after what every loop reads) */
    int lit;               /* light the samples (shade); else gradients only for ... */
    float gmin, ginv, dvalue; /* ... gradient opacity (ginv 0: off) */
    int headlight;         /* the light at the eye: light = half = dir */
    float light[3], half[3]; /* a directional light and the ray's half vector */
};


/* One ray from sample k0 to k1 (inclusive) into acc (premultiplied RGBA);
 * the number of samples evaluated.  [u16][shade][preint] */
typedef uint64_t (*trex_march_fn)(const struct ray *, int64_t, int64_t, float *);
extern const trex_march_fn trex_march_scalar[2][2][2];
/* The same for bricks with missing voxels (trex_brick_data.missing). */
extern const trex_march_fn trex_march_scalar_missing[2][2][2];

/* The projections' loop (trex_blend, not composite) from sample k0 to k1:
 * m is the extreme so far (the ray's in the bricks before; -1 or 1e30:
 * none), bound the brick's extreme code, out as trex_render_brick's
 * tiles hold it; the number of samples evaluated.  [u16][missing] */
typedef uint64_t (*trex_project_fn)(const struct ray *, int64_t, int64_t, int, float, float,
                                    float *);
extern const trex_project_fn trex_project_scalar[2][2];

/* An entry's premultiplied RGBA (trex_tf_entry: the vector loops decode
 * it with the same operations). */
#define TREX_TF_RSCALE (1.0f / (float)((1u << TREX_TF_RBITS) - 1))
#define TREX_TF_GSCALE (1.0f / (float)((1u << TREX_TF_GBITS) - 1))
#define TREX_TF_BSCALE (1.0f / (float)((1u << TREX_TF_BBITS) - 1))
static inline void trex_tf_entry_rgba(const struct trex_tf_entry *t, float e[4])
{
    uint32_t w = t->rgb;
    e[0] = (float)(w & ((1u << TREX_TF_RBITS) - 1)) * TREX_TF_RSCALE * t->a;
    e[1] = (float)(w >> TREX_TF_RBITS & ((1u << TREX_TF_GBITS) - 1)) * TREX_TF_GSCALE * t->a;
    e[2] = (float)(w >> (TREX_TF_RBITS + TREX_TF_GBITS)) * TREX_TF_BSCALE * t->a;
    e[3] = t->a;
}

/* The cut face of a clip plane at voxel coordinate u (inside the brick):
 * the trilinear code there (the missing rule where the brick has missing
 * voxels) through the face's table tab (premultiplied RGBA, as r->tab);
 * all zero where the data is missing. */
void trex_face_sample(const struct ray *r, const float *tab, const double u[3], int u16,
                      int missing, float e[4]);

/* Eight rays at a time (AVX2) and sixteen (AVX-512), for the plain path:
 * post-classification, no shading, no pre-integration.  Every operation
 * is the scalar loop's, in the same order and precision (positions in
 * double, interpolation in float, no fused multiply-add), so the image is
 * bit-identical to the scalar one; each lane has its own sample index
 * between its k0 and k1 until it terminates.  Samples in empty macro-cells
 * are not added (they have no opacity), like in the scalar loop. */
#define PACKET_MAX 16
struct packet {
    double ov[3][PACKET_MAX], sv[3][PACKET_MAX];
    int32_t k0[PACKET_MAX], k1[PACKET_MAX]; /* relative to kmin */
    float ert[PACKET_MAX];
    float jinv[PACKET_MAX]; /* 1 / the largest |sv| component: samples per voxel */
    float inv[3][PACKET_MAX]; /* 1 / sv per axis (1e30 where sv == 0) */
    float up[3][PACKET_MAX];  /* 1 where sv >= 0: the cell's far face is its upper one */
    int64_t kmin;
};

/* The plain path's packets: eight rays (AVX2) and sixteen (AVX-512); the
 * number of samples evaluated.  out[l] is lane l's pixel, NULL for none. */
uint64_t trex_march8(const struct ray *r, const struct packet *pk, int vbytes, float *out[8]);
uint64_t trex_march16(const struct ray *r, const struct packet *pk, int vbytes, float *out[16]);

/* The rays of a tile of 4 x (lanes / 4) pixels (lanes 8 or 16) set up
 * four at a time with AVX2 (march_avx2.c; for both vector loops): lane l
 * is pixel (x0 + l % 4, y0 + l / 4).  For the lanes in `want`: the ray as
 * trex_camera_ray and raycast.c's voxel_ray give it (ov, sv into pk), its
 * samples inside the extent [lo, hi) as sample_range gives them (k0, k1),
 * and the loops' jump helpers (jinv, inv, up); bit for bit what the
 * scalar set-up computes, so that images stay identical.  Returns the
 * lanes that have samples. */
struct ray_tile {
    const struct trex_camera *cam;
    const double *origin, *vinv; /* the volume's origin, 1 / spacing */
    double step;
    const double *lo, *hi;       /* the brick's extent */
    int32_t x0, y0;
};
uint32_t trex_setup_tile(const struct ray_tile *t, int lanes, uint32_t want, struct packet *pk,
                         int64_t k0[], int64_t k1[]);

#endif
