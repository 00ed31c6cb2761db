/* The renderer table: how the bricks of a frame become partial images.
 *
 * A renderer is one file with one `struct trex_renderer_ops` and one line
 * in render/renderer.c's table, the way io/'s engines are.  The frame
 * path (pipeline/) owns everything else -- which bricks a frame needs,
 * their footprints, the order, occlusion between bricks, compositing --
 * and calls the hooks below:
 *
 *   create       once per run, before any other hook
 *   prepare      once per brick and read position, when the brick arrives
 *   frame_begin  once per frame, before its first draw      (optional)
 *   draw         per band of rows of a brick's footprint, many per brick
 *   frame_end    once per frame, after its last draw         (optional)
 *   release      once per prepared state, at the end of the run
 *   destroy      once, last
 *
 * prepare and draw run on the render workers (worker < threads), many at
 * once, on different bricks and frames; a state is handed to draw only
 * after its prepare has returned.  Up to `frames` frames are between
 * frame_begin and frame_end at the same time, told apart by their index;
 * frame_end is called under the pipeline's lock, so it must be short.
 * Every hook that can fail returns 0 or a negative errno with one line in
 * e (struct trex_err, as everywhere in trex).  A renderer that cannot run
 * on this machine (a library missing) fails create with -ENOSYS: the frame
 * path then draws with the default renderer and says so once
 * (trex_renderer_create). */
#ifndef TREX_RENDERER_H
#define TREX_RENDERER_H

#include "trex_render.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What a renderer is told once per run.  The struct and its arrays are
 * the caller's only during create (copy what you keep); what they point
 * at -- the volume, the tables, the quality -- lives until destroy. */
struct trex_renderer_setup {
    const struct trex_volume *vol;
    uint32_t sdims[3], ghost, vbytes;   /* every brick's stored layout */
    /* The run's classification tables, one per sample distance; draw
     * names the one a frame uses by its index.  pre[t] is NULL unless
     * quality.preint. */
    unsigned ntables;
    const struct trex_tf_table *const *tf;
    const struct trex_preint *const *pre;
    const struct trex_quality *quality;
    unsigned threads, frames;           /* render workers, frames in flight */
    int missing;                        /* code 0 is missing: some bricks may
                                           come with trex_brick_data.missing */
    /* clip planes in voxel coordinates and the cut face's classification
     * (trex_render_params has the same two; NULL: none) */
    const struct trex_clip *clip;
    const struct trex_tf_table *clip_face;
    double dvalue;                      /* the data's value per code (trex_render_params) */
    int geometry;                       /* frames come with geom_depth (trex_render_params) */
};

/* What a renderer counts over a run (all zero where it has nothing to
 * count): brick uploads to a graphics pipe, their bytes, slice polygons
 * drawn; and where it draws ("" for the CPU). */
struct trex_renderer_counters {
    uint64_t uploads, upload_bytes, slices;
    char device[160];
};

#define TREX_RENDERER_WHOLE UINT32_MAX /* rows: whole footprints only */

struct trex_renderer_ops {
    const char *name;                   /* as --renderer spells it */
    /* Rows of a footprint per draw: 0 the frame path's choice (a few, for
     * load balance), TREX_RENDERER_WHOLE one draw per brick and frame. */
    uint32_t rows;
    int (*create)(const struct trex_renderer_setup *su, void **ctx, struct trex_err *e);
    void (*destroy)(void *ctx);
    /* A brick arrived (b->data is valid until release or the next prepare
     * into the same state): make what draw needs.  *state is NULL the
     * first time; later it is a state this hook made before, for another
     * brick, to be reused. */
    int (*prepare)(void *ctx, unsigned worker, const struct trex_brick_data *b, void **state,
                   struct trex_err *e);
    void (*release)(void *ctx, void *state);
    int (*frame_begin)(void *ctx, uint64_t frame, const struct trex_render_params *rp,
                       unsigned table, struct trex_err *e);
    void (*frame_end)(void *ctx, uint64_t frame);
    /* Rows fp[1]..fp[3] of the brick's footprint (columns fp[0]..fp[2])
     * into out, premultiplied float RGBA, row after row; *samples gets the
     * samples it evaluated.  rp->alpha_in, when set, is the opacity in
     * front of the brick (occlusion); rp->cancel asks it to stop early. */
    int (*draw)(void *ctx, unsigned worker, const struct trex_render_params *rp, unsigned table,
                const struct trex_brick_data *b, void *state, const int32_t fp[4], float *out,
                uint64_t *samples, struct trex_err *e);
    void (*counters)(void *ctx, struct trex_renderer_counters *c); /* optional */
};

/* The renderers built in, first the default; NULL-terminated. */
extern const struct trex_renderer_ops *const trex_renderers[];
/* The renderer called `name`, or NULL. */
const struct trex_renderer_ops *trex_renderer_find(const char *name);
/* "raycast|..." into buf (for --help and messages); returns buf. */
const char *trex_renderer_names(char *buf, size_t len);
/* Create *ops (NULL: the default).  If it cannot run here (-ENOSYS), the
 * default is created instead, *ops set to it and note (len bytes) says
 * why in one line; else note is "". */
int trex_renderer_create(const struct trex_renderer_ops **ops, const struct trex_renderer_setup *su,
                         void **ctx, char *note, size_t len, struct trex_err *e);

#ifdef __cplusplus
}
#endif
#endif
