/* Macro-cells: the code min/max of each TREX_CELL^3 block of a brick's
 * samples, and their classification under a transfer function (empty, and
 * how far from anything visible), for empty-space skipping. */
#include "trex_render.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

uint32_t trex_cells_count(const uint32_t sdims[3], uint32_t ghost, uint32_t ncell[3])
{
    uint32_t n = 1;
    for (int a = 0; a < 3; a++) {
        uint32_t inner = sdims[a] - 2 * ghost;
        ncell[a] = (inner + TREX_CELL - 1) / TREX_CELL;
        if (!ncell[a])
            ncell[a] = 1;
        n *= ncell[a];
    }
    return n;
}

/* Separable: along y into rows per (z, cell y), then along z per (cell
 * z, cell y), both over whole x rows (vectorized), then along x per cell;
 * the rows' min/max in the voxels' own type T (8-bit voxels: twice the
 * lanes per vector of 16-bit ones, half the memory).  buf: 2 * sdims[0] *
 * nc[1] * sdims[2] T's. */
#define CELLS_SEPARABLE(T)                                                                        \
    do {                                                                                          \
        const T *v = data;                                                                        \
        size_t X = sdims[0], Y = sdims[1], Z = sdims[2], rows = Z * nc[1];                        \
        T *mn = buf, *mx = mn + rows * X;                                                         \
        for (size_t z = 0; z < Z; z++)                                                            \
            for (uint32_t cy = 0; cy < nc[1]; cy++) {                                             \
                size_t y0 = ghost + (size_t)cy * TREX_CELL, y1 = y0 + TREX_CELL + 1;              \
                if (y1 > Y)                                                                       \
                    y1 = Y;                                                                       \
                T *omn = mn + (z * nc[1] + cy) * X, *omx = mx + (z * nc[1] + cy) * X;             \
                const T *r0 = v + (z * Y + y0) * X;                                               \
                for (size_t x = 0; x < X; x++)                                                    \
                    omn[x] = omx[x] = r0[x];                                                      \
                for (size_t y = y0 + 1; y < y1; y++) {                                            \
                    const T *r = v + (z * Y + y) * X;                                             \
                    for (size_t x = 0; x < X; x++) {                                              \
                        T q = r[x];                                                               \
                        omn[x] = q < omn[x] ? q : omn[x];                                         \
                        omx[x] = q > omx[x] ? q : omx[x];                                         \
                    }                                                                             \
                }                                                                                 \
            }                                                                                     \
        /* along z, into the first row of each cell's z range, then along x */                   \
        for (uint32_t cz = 0; cz < nc[2]; cz++) {                                                 \
            size_t z0 = ghost + (size_t)cz * TREX_CELL, z1 = z0 + TREX_CELL + 1;                  \
            if (z1 > Z)                                                                           \
                z1 = Z;                                                                           \
            for (uint32_t cy = 0; cy < nc[1]; cy++) {                                             \
                /* in place in row z0: the cell before (which ends at z0) is done */             \
                T *bmn = mn + (z0 * nc[1] + cy) * X, *bmx = mx + (z0 * nc[1] + cy) * X;           \
                for (size_t z = z0 + 1; z < z1; z++) {                                            \
                    const T *rmn = mn + (z * nc[1] + cy) * X, *rmx = mx + (z * nc[1] + cy) * X;   \
                    for (size_t x = 0; x < X; x++) {                                              \
                        bmn[x] = rmn[x] < bmn[x] ? rmn[x] : bmn[x];                               \
                        bmx[x] = rmx[x] > bmx[x] ? rmx[x] : bmx[x];                               \
                    }                                                                             \
                }                                                                                 \
                for (uint32_t cx = 0; cx < nc[0]; cx++) {                                         \
                    size_t x0 = ghost + (size_t)cx * TREX_CELL, x1 = x0 + TREX_CELL + 1;          \
                    if (x1 > X)                                                                   \
                        x1 = X;                                                                   \
                    T lo = bmn[x0], hi = bmx[x0];                                                 \
                    for (size_t x = x0 + 1; x < x1; x++) {                                        \
                        lo = bmn[x] < lo ? bmn[x] : lo;                                           \
                        hi = bmx[x] > hi ? bmx[x] : hi;                                           \
                    }                                                                             \
                    size_t i = ((size_t)cz * nc[1] + cy) * nc[0] + cx;                            \
                    minmax[2 * i] = lo;                                                           \
                    minmax[2 * i + 1] = hi;                                                       \
                }                                                                                 \
            }                                                                                     \
        }                                                                                         \
    } while (0)

static void cells_minmax_direct(const void *data, const uint32_t sdims[3], uint32_t ghost,
                                uint32_t vbytes, uint16_t *minmax);

void trex_cells_minmax(const void *data, const uint32_t sdims[3], uint32_t ghost, uint32_t vbytes,
                       uint16_t *minmax)
{
    uint32_t nc[3];
    trex_cells_count(sdims, ghost, nc);
    void *buf = malloc(2 * (size_t)sdims[0] * sdims[2] * nc[1] * vbytes);
    if (!buf) {
        cells_minmax_direct(data, sdims, ghost, vbytes, minmax);
        return;
    }
    if (vbytes == 1)
        CELLS_SEPARABLE(uint8_t);
    else
        CELLS_SEPARABLE(uint16_t);
    free(buf);
}

static void cells_minmax_direct(const void *data, const uint32_t sdims[3], uint32_t ghost,
                                uint32_t vbytes, uint16_t *minmax)
{
    uint32_t nc[3];
    trex_cells_count(sdims, ghost, nc);
    for (uint32_t cz = 0; cz < nc[2]; cz++)
        for (uint32_t cy = 0; cy < nc[1]; cy++)
            for (uint32_t cx = 0; cx < nc[0]; cx++) {
                uint32_t c[3] = {cx, cy, cz}, lo[3], hi[3];
                for (int a = 0; a < 3; a++) {
                    lo[a] = ghost + c[a] * TREX_CELL;
                    hi[a] = lo[a] + TREX_CELL + 1; /* interpolation reaches one more */
                    if (hi[a] > sdims[a])
                        hi[a] = sdims[a];
                }
                uint32_t mn = 0xffff, mx = 0;
                for (uint32_t z = lo[2]; z < hi[2]; z++)
                    for (uint32_t y = lo[1]; y < hi[1]; y++) {
                        size_t row = ((size_t)z * sdims[1] + y) * sdims[0];
                        for (uint32_t x = lo[0]; x < hi[0]; x++) {
                            uint32_t v = vbytes == 1 ? ((const uint8_t *)data)[row + x]
                                                     : ((const uint16_t *)data)[row + x];
                            mn = v < mn ? v : mn;
                            mx = v > mx ? v : mx;
                        }
                    }
                size_t i = ((size_t)cz * nc[1] + cy) * nc[0] + cx;
                minmax[2 * i] = (uint16_t)mn;
                minmax[2 * i + 1] = (uint16_t)mx;
            }
}

void trex_cells_classify(const uint16_t *minmax, const uint32_t ncell[3],
                         const struct trex_tf_table *t, const struct trex_preint *pre,
                         uint8_t *empty)
{
    const int nx = (int)ncell[0], ny = (int)ncell[1], nz = (int)ncell[2];
    const size_t n = (size_t)nx * ny * nz;
    for (size_t i = 0; i < n; i++)
        empty[i] = (pre ? !trex_preint_visible(pre, minmax[2 * i], minmax[2 * i + 1])
                        : !trex_tf_table_visible(t, minmax[2 * i], minmax[2 * i + 1]))
                       ? 255 : 0;
    /* Chebyshev distance to the nearest visible cell (capped at 255): a
     * forward and a backward chamfer pass over the 26-neighbourhood, with
     * every weight 1, are exact for this metric.  A sample may move d - 1
     * cells along each axis from an empty cell of distance d and still be
     * in empty cells only. */
    for (int pass = 0; pass < 2; pass++) {
        int dir = pass ? -1 : 1;
        for (int zz = 0; zz < nz; zz++)
            for (int yy = 0; yy < ny; yy++)
                for (int xx = 0; xx < nx; xx++) {
                    int x = pass ? nx - 1 - xx : xx, y = pass ? ny - 1 - yy : yy,
                        z = pass ? nz - 1 - zz : zz;
                    uint8_t *d = &empty[((size_t)z * ny + y) * nx + x];
                    if (!*d)
                        continue;
                    /* the 13 neighbours before (x, y, z) in this pass's order */
                    for (int dz = -1; dz <= 0; dz++)
                        for (int dy = -1; dy <= 1; dy++)
                            for (int dx = -1; dx <= 1; dx++) {
                                if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0)))
                                    continue;
                                int qx = x + dir * dx, qy = y + dir * dy, qz = z + dir * dz;
                                if (qx < 0 || qy < 0 || qz < 0 || qx >= nx || qy >= ny || qz >= nz)
                                    continue;
                                unsigned v = empty[((size_t)qz * ny + qy) * nx + qx] + 1u;
                                if (v < *d)
                                    *d = (uint8_t)v;
                            }
                }
    }
}


void trex_cell_maps_free(struct trex_cell_maps *c)
{
    for (unsigned t = 0; c->empty && t < c->ntables; t++)
        free(c->empty[t]);
    free(c->empty);
    free(c->minmax);
    memset(c, 0, sizeof *c);
}

int trex_cell_maps_update(struct trex_cell_maps *c, const void *data, const uint32_t sdims[3],
                          uint32_t ghost, uint32_t vbytes, unsigned ntables,
                          const struct trex_tf_table *const *tf,
                          const struct trex_preint *const *pre)
{
    uint32_t nc[3], n = trex_cells_count(sdims, ghost, nc);
    if (!c->minmax) {
        /* the maps get 4 bytes of slack: the SIMD loops read ahead */
        if (!(c->minmax = malloc(sizeof(uint16_t) * 2 * n)) ||
            !(c->empty = calloc(ntables ? ntables : 1, sizeof *c->empty))) {
            trex_cell_maps_free(c);
            return -ENOMEM;
        }
        c->ntables = ntables;
        for (unsigned t = 0; t < ntables; t++)
            if (!(c->empty[t] = calloc((size_t)n + 4, 1))) {
                trex_cell_maps_free(c);
                return -ENOMEM;
            }
    }
    trex_cells_minmax(data, sdims, ghost, vbytes, c->minmax);
    for (unsigned t = 0; t < ntables; t++)
        trex_cells_classify(c->minmax, nc, tf[t], pre ? pre[t] : NULL, c->empty[t]);
    return 0;
}
