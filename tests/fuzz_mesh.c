/* libFuzzer target for the mesh parsers (PLY ASCII and binary, OBJ) and
 * the rasterizer: no crash, no hang, errors are one line naming the file,
 * accepted meshes have triangles whose indices name vertices with finite
 * coordinates, and drawing one leaves depths positive or infinite and
 * colours in [0, 1]. */
#include "trex_render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct trex_mesh m;
    struct trex_err msg;
    if (trex_mesh_parse((const char *)data, size, "f", &m, &msg) < 0) {
        if (strncmp(msg.msg, "f: ", 3) || strchr(msg.msg, '\n'))
            abort();
        return 0;
    }
    if (!m.nt || !m.v || !m.t)
        abort();
    for (size_t i = 0; i < 3 * m.nt; i++)
        if (m.t[i] >= m.nv)
            abort();
    for (size_t i = 0; i < 3 * m.nv; i++)
        if (!isfinite(m.v[i]) || (m.c && !(m.c[i] >= 0 && m.c[i] <= 1)))
            abort();
    struct trex_camera cam = {.eye = {0.5, 0.5, 3}, .at = {0.5, 0.5, 0}, .up = {0, 1, 0},
                              .fov = 60, .width = 16, .height = 16};
    struct trex_err e;
    if (trex_camera_init(&cam, &e) < 0)
        abort();
    float depth[256], rgba[1024] = {0};
    for (int i = 0; i < 256; i++)
        depth[i] = INFINITY;
    static const float grey[3] = {0.8f, 0.8f, 0.8f};
    trex_mesh_draw(&m, grey, &cam, depth, rgba);
    for (int i = 0; i < 256; i++)
        if (!(depth[i] > 0) || !(rgba[4 * i + 3] == 0 || rgba[4 * i + 3] == 1) ||
            !(rgba[4 * i] >= 0 && rgba[4 * i] <= 1))
            abort();
    trex_mesh_free(&m);
    return 0;
}
