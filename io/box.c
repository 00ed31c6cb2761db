/* A box of voxels out of the bricks: the inverse of the bricking engine,
 * for `trex export` and the float64 reference. */
#include "io_priv.h"

#include <errno.h>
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
