/* The compositor on its own: exact OVER; odd, asymmetric tiles composited
 * with 1 and 3 band threads and band by band against a per-pixel serial
 * reference; 10 000 nearly transparent layers against double; the
 * visibility order for eyes anywhere (inside the grid, inside a brick, on
 * a plane, far away) and for orthographic views; the occlusion alpha
 * against OVER's; the 8- and 16-bit conversion at 0, 1, out-of-range and
 * NaN values, row bands against the whole frame. */
#include "harness.h"
#include "trex_composite.h"

#include <math.h>

static void compositing(void)
{
    /* exactly representable: 0.5 over 0.25 */
    float front[4] = {0.25f, 0.5f, 0.125f, 0.5f}, back[4] = {0.25f, 0.25f, 0.25f, 0.25f};
    trex_over(front, back);
    CHECK(back[0] == 0.375f && back[1] == 0.625f && back[2] == 0.25f && back[3] == 0.625f,
          "0.5 over 0.25: %g %g %g %g", back[0], back[1], back[2], back[3]);
    /* odd, asymmetric tiles; 1 and 3 band threads give the same frame as
     * a per-pixel serial reference */
    enum { W = 37, H = 23, N = 5 };
    struct trex_tile tiles[N];
    float *mem[N];
    uint32_t order[N] = {3, 0, 4, 1, 2};
    uint64_t seed = 42;
    for (int i = 0; i < N; i++) {
        int32_t x0 = (int32_t)(t_rand(&seed) % 20) - 3, y0 = (int32_t)(t_rand(&seed) % 12) - 2;
        int32_t x1 = x0 + 5 + (int32_t)(t_rand(&seed) % 25), y1 = y0 + 3 + (int32_t)(t_rand(&seed) % 15);
        x0 = x0 < 0 ? 0 : x0, y0 = y0 < 0 ? 0 : y0, x1 = x1 > W ? W : x1, y1 = y1 > H ? H : y1;
        size_t n = (size_t)(x1 - x0) * (size_t)(y1 - y0);
        mem[i] = malloc(n * 4 * sizeof(float));
        for (size_t k = 0; k < n; k++) {
            float a = (float)(t_rand(&seed) % 8) / 8;
            mem[i][4 * k + 3] = a;
            for (int ch = 0; ch < 3; ch++)
                mem[i][4 * k + ch] = a * (float)(t_rand(&seed) % 4) / 4;
        }
        tiles[i] = (struct trex_tile){x0, y0, x1, y1, mem[i]};
    }
    struct trex_frame f1, f3;
    trex_frame_init(&f1, W, H);
    trex_frame_init(&f3, W, H);
    trex_composite(&f1, tiles, order, N, 1);
    trex_composite(&f3, tiles, order, N, 3);
    CHECK(!memcmp(f1.rgba, f3.rgba, sizeof(float) * 4 * W * H), "1 vs 3 band threads differ");
    int bad = 0;
    for (int y = 0; y < H && !bad; y++)
        for (int x = 0; x < W && !bad; x++) {
            float acc[4] = {0, 0, 0, 0};
            for (int i = 0; i < N; i++) {
                const struct trex_tile *t = &tiles[order[i]];
                if (x < t->x0 || x >= t->x1 || y < t->y0 || y >= t->y1)
                    continue;
                trex_over(t->rgba + 4 * ((size_t)(y - t->y0) * (size_t)(t->x1 - t->x0) +
                                         (size_t)(x - t->x0)),
                          acc);
            }
            if (memcmp(acc, f1.rgba + 4 * (y * W + x), sizeof acc)) {
                CHECK(0, "first bad pixel %d,%d", x, y);
                bad = 1;
            }
        }
    for (int i = 0; i < N; i++)
        free(mem[i]);
    trex_frame_free(&f1);
    trex_frame_free(&f3);

    /* 10 000 nearly transparent layers: float error against double stays
     * bounded */
    enum { L = 10000 };
    float px[4] = {0, 0, 0, 0};
    double ref[4] = {0, 0, 0, 0};
    float layer[4] = {1e-4f * 0.7f, 1e-4f * 0.2f, 1e-4f * 0.9f, 1e-4f};
    for (int i = 0; i < L; i++) {
        trex_over(layer, px);
        double t = 1 - layer[3];
        for (int c = 0; c < 4; c++)
            ref[c] = layer[c] + t * ref[c];
    }
    for (int c = 0; c < 4; c++)
        CHECK(fabs(px[c] - ref[c]) < 1e-4 && isfinite(px[c]), "10k layers channel %d: %g vs %g", c,
              px[c], ref[c]);
}

/* Every pair in the order: a later brick must never be behind an earlier
 * one across a separating grid plane. */
static void order_check(const uint32_t nb[3], const double eye[3], int ortho, const double dirv[3])
{
    double *planes[3];
    for (int a = 0; a < 3; a++) {
        planes[a] = malloc(sizeof(double) * (nb[a] + 1));
        for (uint32_t i = 0; i <= nb[a]; i++)
            planes[a][i] = i * 10.0 + (i % 2) * 3; /* uneven bricks */
    }
    uint32_t n = nb[0] * nb[1] * nb[2], *order = malloc(n * sizeof *order);
    const double *pl[3] = {planes[0], planes[1], planes[2]};
    CHECK(trex_visibility_order(nb, pl, eye, ortho, dirv, order) == (int)n, "count");
    uint32_t *pos = calloc(n, sizeof *pos);
    for (uint32_t i = 0; i < n; i++)
        pos[order[i]] = i;
    int bad = 0;
    for (uint32_t i = 0; i < n && !bad; i++)
        for (uint32_t j = 0; j < n && !bad; j++) {
            if (pos[i] >= pos[j])
                continue; /* i drawn before j: j must not be farther than i */
            uint32_t ci[3] = {i % nb[0], i / nb[0] % nb[1], i / nb[0] / nb[1]};
            uint32_t cj[3] = {j % nb[0], j / nb[0] % nb[1], j / nb[0] / nb[1]};
            /* j is behind i when every plane separating them has i on the
             * eye's side (if one has j on the eye's side, no ray meets i
             * and then j: it would cross that plane twice) */
            int separating = 0, j_behind = 1;
            for (int a = 0; a < 3; a++) {
                if (ci[a] == cj[a])
                    continue;
                if (ortho && dirv[a] == 0) {
                    j_behind = 0; /* no ray crosses this plane: none meets both */
                    continue;
                }
                separating++;
                uint32_t lo_c = ci[a] < cj[a] ? ci[a] : cj[a], hi_c = ci[a] < cj[a] ? cj[a] : ci[a];
                int i_low = ci[a] < cj[a], low_near;
                if (ortho)
                    low_near = dirv[a] > 0;
                else if (eye[a] < planes[a][lo_c + 1])
                    low_near = 1;
                else if (eye[a] > planes[a][hi_c])
                    low_near = 0;
                else {
                    j_behind = 0; /* the eye is between them along a */
                    continue;
                }
                if (i_low != low_near)
                    j_behind = 0;
            }
            if (separating && j_behind) {
                CHECK(0, "brick %u drawn after %u but is behind it (eye %g,%g,%g)", j, i, eye[0],
                      eye[1], eye[2]);
                bad = 1;
            }
        }
    for (int a = 0; a < 3; a++)
        free(planes[a]);
    free(order);
    free(pos);
}

static void visibility(void)
{
    uint32_t nb[3] = {4, 3, 5};
    const double eyes[][3] = {{-50, -50, -50}, {100, 40, 20}, {15, 15, 15}, {20, 13, 23},
                              {10, 10, 10}, {1e6, -1e6, 3}};
    double d0[3] = {0, 0, 0};
    for (size_t i = 0; i < sizeof eyes / sizeof eyes[0]; i++)
        order_check(nb, eyes[i], 0, d0);
    const double dirs[][3] = {{0, 0, -1}, {1, 1, 1}, {-0.3, 0.5, 0.8}};
    for (size_t i = 0; i < 3; i++)
        order_check(nb, d0, 1, dirs[i]);
    uint32_t one[3] = {1, 1, 1};
    order_check(one, eyes[0], 0, d0);
}

/* The band-owning pieces: composite and convert band by band, against
 * the whole-frame functions; the occlusion alpha against OVER's alpha. */
static void bands(void)
{
    enum { W = 29, H = 17, N = 4 };
    struct trex_tile tiles[N];
    float *mem[N];
    uint32_t order[N] = {2, 0, 3, 1};
    uint64_t seed = 7;
    for (int i = 0; i < N; i++) {
        int32_t x0 = (int32_t)(t_rand(&seed) % 10), y0 = (int32_t)(t_rand(&seed) % 8);
        int32_t x1 = x0 + 3 + (int32_t)(t_rand(&seed) % 16), y1 = y0 + 2 + (int32_t)(t_rand(&seed) % 9);
        x1 = x1 > W ? W : x1, y1 = y1 > H ? H : y1;
        size_t n = (size_t)(x1 - x0) * (size_t)(y1 - y0);
        mem[i] = malloc(n * 4 * sizeof(float));
        for (size_t k = 0; k < n; k++) {
            float a = (float)(t_rand(&seed) % 9) / 8;
            mem[i][4 * k + 3] = a;
            for (int ch = 0; ch < 3; ch++)
                mem[i][4 * k + ch] = a * (float)(t_rand(&seed) % 5) / 4;
        }
        tiles[i] = (struct trex_tile){x0, y0, x1, y1, mem[i]};
    }
    struct trex_frame whole, banded;
    REQUIRE(trex_frame_init(&whole, W, H) == 0 && trex_frame_init(&banded, W, H) == 0, "oom");
    trex_composite(&whole, tiles, order, N, 1);
    const uint32_t cuts[] = {0, 1, 6, 7, 16, H};
    for (size_t k = 0; k + 1 < sizeof cuts / sizeof cuts[0]; k++)
        trex_composite_rows(&banded, tiles, order, N, cuts[k], cuts[k + 1]);
    CHECK(!memcmp(whole.rgba, banded.rgba, sizeof(float) * 4 * W * H),
          "band by band differs from the whole frame");
    /* the occlusion alpha, front to back, is OVER's alpha */
    float *alpha = calloc((size_t)W * H, sizeof(float));
    for (int i = N; i-- > 0;) {
        const struct trex_tile *t = &tiles[order[i]];
        trex_tile_accumulate_alpha(t, alpha, W, t->y0, t->y1);
    }
    int bad = 0;
    for (size_t p = 0; p < (size_t)W * H && !bad; p++)
        if (fabsf(alpha[p] - whole.rgba[4 * p + 3]) > 1e-6f) {
            CHECK(0, "pixel %zu: occlusion alpha %g, OVER's %g", p, alpha[p], whole.rgba[4 * p + 3]);
            bad = 1;
        }
    free(alpha);
    /* conversion: bands equal the whole; a grey background shows through */
    const float bg[3] = {0.5f, 0.25f, 0};
    for (int d16 = 0; d16 < 2; d16++) {
        size_t bytes = (size_t)W * H * 3 * (d16 ? 2 : 1);
        unsigned char *a = malloc(bytes), *b = calloc(bytes, 1);
        trex_frame_to_rgb(&whole, bg, d16, a);
        for (size_t k = 0; k + 1 < sizeof cuts / sizeof cuts[0]; k++)
            trex_frame_rows_to_rgb(&whole, bg, d16, cuts[k], cuts[k + 1], b);
        CHECK(!memcmp(a, b, bytes), "%d-bit: rows differ from the whole", d16 ? 16 : 8);
        free(a);
        free(b);
    }
    for (int i = 0; i < N; i++)
        free(mem[i]);
    trex_frame_free(&whole);
    trex_frame_free(&banded);
}

/* The conversion at its extremes: 0, 1, over 1, negative, NaN, +-Inf. */
static void conversion(void)
{
    const float px[][4] = {{0, 0, 0, 0},         {1, 1, 1, 1},      {2, 0.5f, -1, 1},
                           {NAN, 0, 0, 0.5f},    {INFINITY, 0, 0, 1}, {0.25f, 0.25f, 0.25f, 0.5f},
                           {0, 0, 0, NAN},       {-INFINITY, 0, 0, 1}};
    enum { N = sizeof px / sizeof px[0] };
    struct trex_frame f;
    REQUIRE(trex_frame_init(&f, N, 1) == 0, "oom");
    memcpy(f.rgba, px, sizeof px);
    const float bg[3] = {1, 0, 0.5f};
    uint8_t rgb8[N * 3];
    uint16_t rgb16[N * 3];
    trex_frame_to_rgb(&f, bg, 0, rgb8);
    trex_frame_to_rgb(&f, bg, 1, rgb16);
    /* transparent: the background; opaque white: white */
    CHECK(rgb8[0] == 255 && rgb8[1] == 0 && rgb8[2] == 128, "transparent over bg: %u %u %u",
          rgb8[0], rgb8[1], rgb8[2]);
    CHECK(rgb8[3] == 255 && rgb8[4] == 255 && rgb8[5] == 255, "opaque white");
    CHECK(rgb16[3] == 65535 && rgb16[0] == 65535 && rgb16[1] == 0, "16-bit ends");
    /* out of range clamps; (0.25, 0.25, 0.25, 0.5) over bg is 0.25 + 0.5 * bg */
    CHECK(rgb8[6] == 255 && rgb8[7] == 128 && rgb8[8] == 0, "clamped: %u %u %u", rgb8[6],
          rgb8[7], rgb8[8]);
    CHECK(rgb8[15] == 191 && rgb8[16] == 64 && rgb8[17] == 128, "half over bg: %u %u %u",
          rgb8[15], rgb8[16], rgb8[17]);
    /* NaN and Inf give defined bytes, not garbage: each channel is one of
     * the values a finite neighbour in [0, 1] could give */
    for (int i = 0; i < N * 3; i++)
        CHECK(rgb8[i] == (uint8_t)((rgb16[i] + 128) / 257) ||
                  rgb8[i] == (uint8_t)(rgb16[i] / 257),
              "channel %d: 8-bit %u and 16-bit %u disagree", i, rgb8[i], rgb16[i]);
    trex_frame_free(&f);
}

int main(void)
{
    compositing();
    visibility();
    bands();
    conversion();
    return t_done();
}
