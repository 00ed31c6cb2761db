/* Back-to-front OVER of brick tiles in bands of rows, and the visibility
 * order of a brick grid. */
#include "trex_composite.h"
#include "trex_common.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int trex_frame_init(struct trex_frame *f, uint32_t width, uint32_t height)
{
    f->width = width;
    f->height = height;
    f->rgba = calloc((size_t)width * height * 4, sizeof(float));
    return f->rgba ? 0 : -ENOMEM;
}

void trex_frame_clear(struct trex_frame *f)
{
    memset(f->rgba, 0, (size_t)f->width * f->height * 4 * sizeof(float));
}

void trex_frame_free(struct trex_frame *f)
{
    if (f) {
        free(f->rgba);
        f->rgba = NULL;
    }
}

struct bsp {
    const uint32_t *nb;
    const double *const *planes;
    const double *eye, *dir;
    int ortho;
    uint32_t *order;
    size_t n;
};

/* Emit the bricks of [lo, hi) (brick indices per axis), far to near. */
static void bsp(struct bsp *b, const uint32_t lo[3], const uint32_t hi[3])
{
    int axis = -1;
    uint32_t best = 1;
    for (int a = 0; a < 3; a++)
        if (hi[a] - lo[a] > best) {
            best = hi[a] - lo[a];
            axis = a;
        }
    if (axis < 0) {
        b->order[b->n++] = lo[0] + b->nb[0] * (lo[1] + b->nb[1] * lo[2]);
        return;
    }
    uint32_t m = lo[axis] + (hi[axis] - lo[axis]) / 2;
    double plane = b->planes[axis][m];
    /* is the low half the near one? */
    int low_near = b->ortho ? b->dir[axis] > 0 : b->eye[axis] < plane;
    uint32_t alo[3], ahi[3], blo[3], bhi[3];
    memcpy(alo, lo, sizeof alo);
    memcpy(ahi, hi, sizeof ahi);
    memcpy(blo, lo, sizeof blo);
    memcpy(bhi, hi, sizeof bhi);
    ahi[axis] = m; /* low half */
    blo[axis] = m; /* high half */
    if (low_near) {
        bsp(b, blo, bhi);
        bsp(b, alo, ahi);
    } else {
        bsp(b, alo, ahi);
        bsp(b, blo, bhi);
    }
}

int trex_visibility_order(const uint32_t nb[3], const double *const planes[3],
                          const double eye[3], int ortho, const double dir[3], uint32_t *order)
{
    for (int a = 0; a < 3; a++)
        if (nb[a] == 0)
            return -EINVAL;
    struct bsp b = {nb, planes, eye, dir, ortho, order, 0};
    uint32_t lo[3] = {0, 0, 0}, hi[3] = {nb[0], nb[1], nb[2]};
    bsp(&b, lo, hi);
    return (int)b.n;
}

struct band {
    struct trex_frame *f;
    const struct trex_tile *tiles;
    const uint32_t *order;
    size_t n;
    uint32_t y0, y1;
};

static void composite_band(const struct band *b);

void trex_composite_rows(struct trex_frame *f, const struct trex_tile *tiles,
                         const uint32_t *order, size_t n, uint32_t y0, uint32_t y1)
{
    struct band b = {.f = f, .tiles = tiles, .order = order, .n = n, .y0 = y0, .y1 = y1};
    composite_band(&b);
}

void trex_tile_accumulate_alpha(const struct trex_tile *t, float *alpha, size_t stride,
                                int32_t y0, int32_t y1)
{
    if (!t->rgba)
        return;
    y0 = y0 > t->y0 ? y0 : t->y0;
    y1 = y1 < t->y1 ? y1 : t->y1;
    uint32_t tw = (uint32_t)(t->x1 - t->x0);
    for (int32_t y = y0; y < y1; y++)
        for (int32_t x = t->x0; x < t->x1; x++) {
            float *A = &alpha[(size_t)y * stride + (uint32_t)x];
            float a = t->rgba[4 * ((size_t)(y - t->y0) * tw + (uint32_t)(x - t->x0)) + 3];
            *A = *A + (1 - *A) * a;
        }
}

static void composite_band(const struct band *b)
{
    uint32_t W = b->f->width;
    for (size_t i = 0; i < b->n; i++) {
        const struct trex_tile *t = &b->tiles[b->order[i]];
        int32_t y0 = t->y0 > (int32_t)b->y0 ? t->y0 : (int32_t)b->y0;
        int32_t y1 = t->y1 < (int32_t)b->y1 ? t->y1 : (int32_t)b->y1;
        if (y0 >= y1 || t->x1 <= t->x0 || !t->rgba)
            continue;
        uint32_t tw = (uint32_t)(t->x1 - t->x0);
        for (int32_t y = y0; y < y1; y++) {
            const float *src = t->rgba + 4 * (size_t)(y - t->y0) * tw;
            float *dst = b->f->rgba + 4 * ((size_t)y * W + (size_t)t->x0);
            for (uint32_t x = 0; x < tw; x++)
                trex_over(src + 4 * x, dst + 4 * x);
        }
    }
}

/* The frame in `bands` equal bands of rows, one per trex_par_for item. */
struct banded {
    struct band whole;
    uint32_t bands;
};

static int band_item(void *ctx, size_t i, unsigned worker)
{
    (void)worker;
    const struct banded *j = ctx;
    struct band b = j->whole;
    uint32_t H = b.f->height;
    b.y0 = (uint32_t)((uint64_t)H * i / j->bands);
    b.y1 = (uint32_t)((uint64_t)H * (i + 1) / j->bands);
    composite_band(&b);
    return 0;
}

int trex_composite(struct trex_frame *f, const struct trex_tile *tiles, const uint32_t *order,
                   size_t n, unsigned threads)
{
    if (threads < 1)
        threads = 1;
    if (threads > f->height)
        threads = f->height;
    if (threads > 64)
        threads = 64;
    struct banded j = {{f, tiles, order, n, 0, f->height}, threads};
    return trex_par_for(threads, threads, band_item, &j);
}

void trex_frame_to_rgb(const struct trex_frame *f, const float bg[3], int depth16, void *out)
{
    trex_frame_rows_to_rgb(f, bg, depth16, 0, f->height, out);
}

void trex_frame_rows_to_rgb(const struct trex_frame *f, const float bg[3], int depth16,
                            uint32_t y0, uint32_t y1, void *out)
{
    size_t n = (size_t)f->width * (y1 < f->height ? y1 : f->height);
    float scale = depth16 ? 65535.0f : 255.0f;
    for (size_t i = (size_t)f->width * y0; i < n; i++) {
        const float *p = f->rgba + 4 * i;
        for (int c = 0; c < 3; c++) {
            float v = p[c] + (1 - p[3]) * bg[c];
            v = v != v ? 0 : v < 0 ? 0 : v > 1 ? 1 : v; /* NaN shows as black */
            long q = lrintf(v * scale);
            if (depth16)
                ((uint16_t *)out)[3 * i + c] = (uint16_t)q;
            else
                ((uint8_t *)out)[3 * i + c] = (uint8_t)q;
        }
    }
}

void trex_frame_to_rgba(const struct trex_frame *f, int depth16, void *out)
{
    size_t n = (size_t)f->width * f->height;
    float scale = depth16 ? 65535.0f : 255.0f;
    for (size_t i = 0; i < n; i++) {
        const float *p = f->rgba + 4 * i;
        float a = p[3] != p[3] ? 0 : p[3] < 0 ? 0 : p[3] > 1 ? 1 : p[3];
        for (int c = 0; c < 4; c++) {
            float v = c == 3 ? a : a > 0 ? p[c] / a : 0;
            v = v != v ? 0 : v < 0 ? 0 : v > 1 ? 1 : v;
            long q = lrintf(v * scale);
            if (depth16)
                ((uint16_t *)out)[4 * i + c] = (uint16_t)q;
            else
                ((uint8_t *)out)[4 * i + c] = (uint8_t)q;
        }
    }
}

void trex_composite_rows_op(struct trex_frame *f, const struct trex_tile *tiles,
                            const uint32_t *order, size_t n, uint32_t y0, uint32_t y1,
                            enum trex_op op)
{
    if (op == TREX_OP_OVER) {
        trex_composite_rows(f, tiles, order, n, y0, y1);
        return;
    }
    uint32_t W = f->width;
    for (size_t i = 0; i < n; i++) {
        const struct trex_tile *t = &tiles[order[i]];
        int32_t ty0 = t->y0 > (int32_t)y0 ? t->y0 : (int32_t)y0;
        int32_t ty1 = t->y1 < (int32_t)y1 ? t->y1 : (int32_t)y1;
        if (ty0 >= ty1 || t->x1 <= t->x0 || !t->rgba)
            continue;
        uint32_t tw = (uint32_t)(t->x1 - t->x0);
        for (int32_t y = ty0; y < ty1; y++) {
            const float *src = t->rgba + 4 * (size_t)(y - t->y0) * tw;
            float *dst = f->rgba + 4 * ((size_t)y * W + (size_t)t->x0);
            for (uint32_t x = 0; x < tw; x++, src += 4, dst += 4)
                trex_combine(op, src, dst);
        }
    }
}

void trex_frame_rows_classify(struct trex_frame *f, enum trex_op op, const float *tab,
                              uint32_t ncodes, uint32_t y0, uint32_t y1)
{
    float top = ncodes ? (float)(ncodes - 1) : 0;
    for (size_t i = (size_t)y0 * f->width; i < (size_t)y1 * f->width; i++) {
        float *px = f->rgba + 4 * i;
        if (!(px[3] > 0)) {
            px[0] = px[1] = px[2] = px[3] = 0;
            continue;
        }
        float q = op == TREX_OP_SUM ? px[0] / px[1] : px[0];
        q = q > 0 ? (q < top ? q : top) : 0;
        uint32_t qi = (uint32_t)q;
        float fq = q - (float)qi;
        const float *e = tab + 4 * (size_t)qi;
        for (int c = 0; c < 4; c++)
            px[c] = e[c] + fq * (e[4 + c] - e[c]);
    }
}

void trex_tile_accumulate_extreme(const struct trex_tile *t, float *ext, size_t stride,
                                  int32_t y0, int32_t y1, enum trex_op op)
{
    if (!t->rgba)
        return;
    y0 = y0 > t->y0 ? y0 : t->y0;
    y1 = y1 < t->y1 ? y1 : t->y1;
    uint32_t tw = (uint32_t)(t->x1 - t->x0);
    for (int32_t y = y0; y < y1; y++)
        for (int32_t x = t->x0; x < t->x1; x++) {
            const float *src = t->rgba + 4 * ((size_t)(y - t->y0) * tw + (uint32_t)(x - t->x0));
            float *E = &ext[(size_t)y * stride + (uint32_t)x];
            if (src[3] > 0 && (op == TREX_OP_MAX ? src[0] > *E : src[0] < *E))
                *E = src[0];
        }
}

void trex_frame_rows_over(struct trex_frame *f, const float *under, uint32_t y0, uint32_t y1)
{
    for (size_t i = (size_t)y0 * f->width; i < (size_t)y1 * f->width; i++) {
        float *px = f->rgba + 4 * i;
        const float *u = under + 4 * i;
        float t = 1 - px[3];
        for (int c = 0; c < 4; c++)
            px[c] += t * u[c];
    }
}
