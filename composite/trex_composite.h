/* trex composite: premultiplied RGBA frames, the visibility order of a
 * grid of bricks, band-parallel back-to-front OVER, and the final
 * conversion to 8 or 16 bits. */
#ifndef TREX_COMPOSITE_H
#define TREX_COMPOSITE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A partial image: premultiplied float RGBA over the rectangle
 * [x0, x1) x [y0, y1) of the frame, rows of x1 - x0 pixels. */
struct trex_tile {
    int32_t x0, y0, x1, y1;
    const float *rgba;
};

/* The frame the tiles are composited into, in place. */
struct trex_frame {
    uint32_t width, height;
    float *rgba; /* width * height * 4, premultiplied */
};
int trex_frame_init(struct trex_frame *f, uint32_t width, uint32_t height);
void trex_frame_clear(struct trex_frame *f);
void trex_frame_free(struct trex_frame *f);

/* Premultiplied OVER: front over back, into back. */
static inline void trex_over(const float *front, float *back)
{
    float t = 1 - front[3];
    back[0] = front[0] + t * back[0];
    back[1] = front[1] + t * back[1];
    back[2] = front[2] + t * back[2];
    back[3] = front[3] + t * back[3];
}

/* Premultiplied OVER the other way round: front over back, into front
 * (what is added goes behind). */
static inline void trex_under(const float *back, float *front)
{
    float t = 1 - front[3];
    front[0] += t * back[0];
    front[1] += t * back[1];
    front[2] += t * back[2];
    front[3] += t * back[3];
}

/* Back-to-front order of the bricks of a grid with nb[a] bricks along
 * axis a, whose boundaries along a are at planes[a][0..nb[a]] (world
 * coordinates, increasing).  Perspective: the eye position decides which
 * side of each plane is near (an eye inside the grid, or inside a brick,
 * is fine: that brick comes last).  Orthographic (ortho != 0): the view
 * direction `dir` decides.  order receives nb[0]*nb[1]*nb[2] brick ids,
 * id = x + nb[0] * (y + nb[1] * z).  The order comes from splitting the
 * grid recursively by axis planes, far side first, so it is correct for
 * any eye and any box sizes. */
int trex_visibility_order(const uint32_t nb[3], const double *const planes[3],
                          const double eye[3], int ortho, const double dir[3], uint32_t *order);

/* Composites tiles[order[0]] (the farthest) ... tiles[order[n-1]] (the
 * nearest) into the frame, each OVER what is already there, with
 * `threads` threads each owning a band of rows (0 or 1: in the caller).
 * A tile is touched only in the rows and columns it covers. */
int trex_composite(struct trex_frame *f, const struct trex_tile *tiles, const uint32_t *order,
                   size_t n, unsigned threads);

/* The frame over an opaque background colour, to 8-bit (or 16-bit, when
 * depth16) RGB with rounding to nearest: out holds width * height * 3
 * samples of 1 or 2 bytes (16-bit in host order). */
void trex_frame_to_rgb(const struct trex_frame *f, const float bg[3], int depth16, void *out);
/* The same for rows [y0, y1) only; out is the whole image's buffer. */
/* The frame as RGBA with straight (not premultiplied) alpha, as PNG
 * holds it: colour = premultiplied / alpha (0 where alpha is 0). */
void trex_frame_to_rgba(const struct trex_frame *f, int depth16, void *out);
void trex_frame_rows_to_rgb(const struct trex_frame *f, const float bg[3], int depth16,
                            uint32_t y0, uint32_t y1, void *out);
/* trex_composite's work on the rows [y0, y1) only, in the caller: for
 * compositor threads that own a band. */
void trex_composite_rows(struct trex_frame *f, const struct trex_tile *tiles,
                         const uint32_t *order, size_t n, uint32_t y0, uint32_t y1);
/* How tiles combine: OVER (premultiplied colour, in order), or for the
 * projections, where a tile pixel holds (v, n, 0, 1) when it has a value
 * and alpha 0 when not, the largest or smallest v (order-free) or the
 * sums of v and n. */
enum trex_op { TREX_OP_OVER, TREX_OP_MAX, TREX_OP_MIN, TREX_OP_SUM };
/* One pixel of a projection's (value, count, -, has-value) into another's
 * by a projection's op (not OVER): the order does not matter. */
static inline void trex_combine(enum trex_op op, const float *src, float *dst)
{
    if (!(src[3] > 0))
        return;
    if (op == TREX_OP_SUM) {
        dst[0] += src[0];
        dst[1] += src[1];
        dst[3] = 1;
    } else if (!(dst[3] > 0) || (op == TREX_OP_MAX ? src[0] > dst[0] : src[0] < dst[0])) {
        dst[0] = src[0];
        dst[3] = 1;
    }
}
/* trex_composite_rows with that combination; the frame's pixels start at
 * zero (no value). */
void trex_composite_rows_op(struct trex_frame *f, const struct trex_tile *tiles,
                            const uint32_t *order, size_t n, uint32_t y0, uint32_t y1,
                            enum trex_op op);
/* A projection's frame to colour, rows [y0, y1): each pixel with a value
 * (alpha > 0) becomes the table's premultiplied RGBA at code v (sum: v /
 * n), interpolated between its entries as the renderers classify (tab:
 * ncodes + 1 entries of 4 floats, the last a copy); the others zero. */
void trex_frame_rows_classify(struct trex_frame *f, enum trex_op op, const float *tab,
                              uint32_t ncodes, uint32_t y0, uint32_t y1);
/* The frame over a layer behind everything (premultiplied RGBA, the
 * frame's size: embedded geometry), rows [y0, y1). */
void trex_frame_rows_over(struct trex_frame *f, const float *under, uint32_t y0, uint32_t y1);
/* Projections: ext (frame pixels, row stride `stride`) := the larger (op
 * MAX) or smaller (MIN) of it and the tile's value where it has one. */
void trex_tile_accumulate_extreme(const struct trex_tile *t, float *ext, size_t stride,
                                  int32_t y0, int32_t y1, enum trex_op op);
/* Occlusion: alpha (frame pixels, row stride `stride`) := alpha OVER the
 * tile's opacity, on the rows [y0, y1) of the tile (a tile in front of
 * what alpha holds).  Rows of different calls may run in parallel. */
void trex_tile_accumulate_alpha(const struct trex_tile *t, float *alpha, size_t stride,
                                int32_t y0, int32_t y1);

#ifdef __cplusplus
}
#endif
#endif
