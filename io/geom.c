/* Brick geometry: how a volume is cut into equal stored bricks. */
#include "io_priv.h"

#include <errno.h>
#include <math.h>
#include <string.h>

int trex_geom_init(struct trex_geom *g, const uint32_t dims[3],
                   const uint32_t brick[3], uint32_t ghost, unsigned bits,
                   struct trex_err *e)
{
    memset(g, 0, sizeof *g);
    if (bits != 8 && bits != 12 && bits != 16)
        return trex_err_set(e, -EINVAL, "bits must be 8, 12 or 16 (got %u)", bits);
    if (ghost > 16)
        return trex_err_set(e, -EINVAL, "ghost width %u is absurd (limit 16)", ghost);
    g->bits = bits;
    g->vbytes = bits == 8 ? 1 : 2;
    g->ghost = ghost;
    uint64_t vox = 1, bricks = 1;
    for (int a = 0; a < 3; a++) {
        if (dims[a] == 0 || dims[a] > TREX_MAX_DIM)
            return trex_err_set(e, -EINVAL, "dimension %u is out of range (1..%u)",
                                dims[a], TREX_MAX_DIM);
        if (brick[a] == 0 || brick[a] > dims[a])
            return trex_err_set(e, -EINVAL, "brick edge %u must be in 1..%u",
                                brick[a], dims[a]);
        g->dims[a] = dims[a];
        g->brick[a] = brick[a];
        g->nb[a] = (dims[a] + brick[a] - 1) / brick[a];
        g->sdims[a] = brick[a] + 2 * ghost;
        vox *= g->sdims[a];
        bricks *= g->nb[a];
    }
    if (bricks > (1u << 24))
        return trex_err_set(e, -EOVERFLOW,
                            "%llu bricks is too many (limit %u); use a larger brick",
                            (unsigned long long)bricks, 1u << 24);
    if (vox * g->vbytes > (1ull << 31))
        return trex_err_set(e, -EOVERFLOW, "a brick of %llu voxels is too large",
                            (unsigned long long)vox);
    g->nbricks = (uint32_t)bricks;
    g->payload_bytes = vox * g->vbytes;
    g->slot_bytes = (g->payload_bytes + TREX_ALIGN - 1) / TREX_ALIGN * TREX_ALIGN;
    return 0;
}

void trex_geom_brick_coord(const struct trex_geom *g, uint32_t b, uint32_t c[3])
{
    c[0] = b % g->nb[0];
    c[1] = b / g->nb[0] % g->nb[1];
    c[2] = b / g->nb[0] / g->nb[1];
}

void trex_geom_brick_box(const struct trex_geom *g, uint32_t b, uint32_t lo[3],
                         uint32_t hi[3])
{
    uint32_t c[3];
    trex_geom_brick_coord(g, b, c);
    for (int a = 0; a < 3; a++) {
        lo[a] = c[a] * g->brick[a];
        uint64_t h = (uint64_t)lo[a] + g->brick[a];
        hi[a] = h > g->dims[a] ? g->dims[a] : (uint32_t)h;
    }
}

uint32_t trex_default_brick(unsigned bits)
{
    uint32_t vb = bits == 8 ? 1 : 2, b = 1;
    while ((uint64_t)(2 * b + 2) * (2 * b + 2) * (2 * b + 2) * vb <= (8u << 20))
        b *= 2;
    return b;
}

/* ---- orientation ---------------------------------------------------- */
void trex_direction_identity(double d[9])
{
    for (int i = 0; i < 9; i++)
        d[i] = i % 4 == 0;
}

int trex_direction_is_identity(const double d[9])
{
    for (int i = 0; i < 9; i++)
        if (d[i] != (i % 4 == 0))
            return 0;
    return 1;
}

int trex_direction_check(const double d[9], struct trex_err *e)
{
    for (int i = 0; i < 9; i++)
        if (!isfinite(d[i]))
            return trex_err_set(e, -EINVAL, "the direction matrix has a non-finite entry");
    for (int a = 0; a < 3; a++)
        for (int b = a; b < 3; b++) {
            double dot = 0;
            for (int r = 0; r < 3; r++)
                dot += d[3 * r + a] * d[3 * r + b];
            if (a == b && fabs(dot - 1) > 2e-6)
                return trex_err_set(e, -EINVAL,
                                    "direction of axis %d has length %g, not 1", a, sqrt(dot));
            if (a != b && fabs(dot) > 1e-6)
                return trex_err_set(e, -EINVAL,
                                    "the directions of axes %d and %d are not orthogonal "
                                    "(cosine %g): a sheared grid, which trex does not draw; "
                                    "resample it onto an orthogonal grid first",
                                    a, b, dot);
        }
    return 0;
}

void trex_index_to_world(const double spacing[3], const double origin[3], const double d[9],
                         const double ijk[3], double w[3])
{
    for (int r = 0; r < 3; r++) {
        w[r] = origin[r];
        for (int a = 0; a < 3; a++)
            w[r] += d[3 * r + a] * ijk[a] * spacing[a];
    }
}

void trex_world_bounds(const uint32_t dims[3], const double spacing[3], const double origin[3],
                       const double d[9], double lo[3], double hi[3], double centre[3])
{
    for (int r = 0; r < 3; r++) {
        lo[r] = INFINITY;
        hi[r] = -INFINITY;
    }
    for (int c = 0; c < 8; c++) {
        double ijk[3], w[3];
        for (int a = 0; a < 3; a++)
            ijk[a] = (c >> a & 1) ? dims[a] - 1.0 : 0;
        trex_index_to_world(spacing, origin, d, ijk, w);
        for (int r = 0; r < 3; r++) {
            lo[r] = fmin(lo[r], w[r]);
            hi[r] = fmax(hi[r], w[r]);
        }
    }
    double mid[3] = {(dims[0] - 1) / 2.0, (dims[1] - 1) / 2.0, (dims[2] - 1) / 2.0};
    trex_index_to_world(spacing, origin, d, mid, centre);
}
