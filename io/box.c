/* A box of voxels out of the bricks: the inverse of the bricking engine,
 * for `trex export` and the float64 reference. */
#include "io_priv.h"

#include <errno.h>
#include <math.h>
#include <string.h>

int trex_store_read_box(struct trex_store *s, uint32_t step, const uint32_t lo[3],
                        const uint32_t hi[3], uint16_t *codes, const atomic_int *cancel,
                        struct trex_err *e)
{
    const struct trex_geom *g = trex_store_geom(s);
    const struct trex_manifest *m = trex_store_manifest(s);
    for (int a = 0; a < 3; a++)
        if (!(lo[a] < hi[a] && hi[a] <= g->dims[a]))
            return trex_err_set(e, -EINVAL, "box %u,%u,%u..%u,%u,%u is not inside %ux%ux%u",
                                lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], g->dims[0],
                                g->dims[1], g->dims[2]);
    if (step >= m->steps)
        return trex_err_set(e, -EINVAL, "step %u does not exist (0..%u)", step, m->steps - 1);
    unsigned char *payload = malloc(g->payload_bytes);
    if (!payload)
        return trex_err_set(e, -ENOMEM, "out of memory");
    size_t bx = hi[0] - lo[0], by = hi[1] - lo[1];
    uint32_t qmax = m->map.qmax;
    int rc = 0;
    for (uint32_t kz = lo[2] / g->brick[2]; kz * g->brick[2] < hi[2] && !rc; kz++)
        for (uint32_t ky = lo[1] / g->brick[1]; ky * g->brick[1] < hi[1] && !rc; ky++)
            for (uint32_t kx = lo[0] / g->brick[0]; kx * g->brick[0] < hi[0] && !rc; kx++) {
                if (cancel && atomic_load(cancel)) {
                    rc = trex_err_set(e, -EINTR, "interrupted");
                    break;
                }
                uint32_t b = trex_geom_brick_id(g, kx, ky, kz), blo[3], bhi[3], c0[3], c1[3];
                if ((rc = trex_store_read(s, step, b, payload, 1, e)) < 0)
                    break;
                trex_geom_brick_box(g, b, blo, bhi);
                for (int a = 0; a < 3; a++) {
                    c0[a] = blo[a] > lo[a] ? blo[a] : lo[a];
                    c1[a] = bhi[a] < hi[a] ? bhi[a] : hi[a];
                }
                for (uint32_t z = c0[2]; z < c1[2]; z++)
                    for (uint32_t y = c0[1]; y < c1[1]; y++) {
                        size_t si = (((size_t)(z - blo[2] + g->ghost) * g->sdims[1]) +
                                     (y - blo[1] + g->ghost)) * g->sdims[0] +
                                    (c0[0] - blo[0] + g->ghost);
                        uint16_t *d = codes + ((size_t)(z - lo[2]) * by + (y - lo[1])) * bx +
                                      (c0[0] - lo[0]);
                        for (uint32_t x = 0; x < c1[0] - c0[0]; x++) {
                            uint32_t q = g->vbytes == 1 ? payload[si + x]
                                                        : ((const uint16_t *)payload)[si + x];
                            d[x] = (uint16_t)(q <= qmax ? q : qmax); /* see trex verify */
                        }
                    }
            }
    free(payload);
    return rc;
}

/* Value of code q and half the width of its bin, in the map's values. */
static void code_value(const struct trex_qmap *m, uint32_t q, double *v, double *half)
{
    *v = trex_qmap_value(m, q);
    double lo = trex_qmap_value(m, q > m->first ? q - 1 : q);
    double hi = trex_qmap_value(m, q < m->qmax ? q + 1 : q);
    double steps = (q > m->first) + (q < m->qmax); /* neighbours' distance, halved twice */
    *half = steps > 0 ? (hi - lo) / steps / 2 : 0;
}

int trex_store_probe(struct trex_store *s, uint32_t step, const double p[3],
                     struct trex_probe *out, const atomic_int *cancel, struct trex_err *e)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = &m->geom;
    memset(out, 0, sizeof *out);
    out->value = NAN;
    /* index coordinates: D^T (p - origin) / spacing (D is orthonormal) */
    double ijk[3];
    int inside = 1;
    for (int a = 0; a < 3; a++) {
        double d = 0;
        for (int r = 0; r < 3; r++)
            d += m->direction[3 * r + a] * (p[r] - m->origin[r]);
        ijk[a] = d / m->spacing[a];
        /* a hair outside a face (rounding of the mapping) is on it */
        double tol = 1e-9 * (g->dims[a] + 1.0);
        if (ijk[a] < 0 && ijk[a] > -tol)
            ijk[a] = 0;
        if (ijk[a] > g->dims[a] - 1.0 && ijk[a] < g->dims[a] - 1.0 + tol)
            ijk[a] = g->dims[a] - 1.0;
        inside &= ijk[a] >= 0 && ijk[a] <= g->dims[a] - 1.0;
    }
    if (!inside) {
        out->missing = 1;
        return 0;
    }
    out->inside = 1;
    uint32_t lo[3], hi[3];
    double t[3];
    for (int a = 0; a < 3; a++) {
        double f = floor(ijk[a]);
        lo[a] = f >= g->dims[a] - 1.0 ? (g->dims[a] > 1 ? g->dims[a] - 2 : 0) : (uint32_t)f;
        hi[a] = lo[a] + 2 <= g->dims[a] ? lo[a] + 2 : lo[a] + 1;
        t[a] = hi[a] - lo[a] == 2 ? ijk[a] - lo[a] : 0;
    }
    uint16_t codes[8];
    int r = trex_store_read_box(s, step, lo, hi, codes, cancel, e);
    if (r < 0)
        return r;
    double sum = 0, wsum = 0, bound = 0;
    uint32_t nx = hi[0] - lo[0], ny = hi[1] - lo[1];
    for (uint32_t k = 0; k < 8; k++) {
        uint32_t ix = k & 1, iy = k >> 1 & 1, iz = k >> 2 & 1;
        if (ix >= nx || iy >= ny || iz >= hi[2] - lo[2])
            continue;
        double w = (ix ? t[0] : 1 - t[0]) * (iy ? t[1] : 1 - t[1]) * (iz ? t[2] : 1 - t[2]);
        uint32_t q = codes[(iz * ny + iy) * nx + ix];
        if (w == 0 || q < m->map.first) /* missing: left out */
            continue;
        double v, half;
        code_value(&m->map, q, &v, &half);
        sum += w * v;
        wsum += w;
        bound = fmax(bound, half);
    }
    out->missing = !(wsum >= 0.5);
    out->value = out->missing ? NAN : sum / wsum;
    out->bound = out->missing ? 0 : bound;
    return 0;
}
