/* Where the data shows: the world box of the bricks a transfer function
 * does not make transparent, from the index alone (nothing is read), for
 * the default camera to frame; and why a frame shows nothing. */
#include "trex_pipeline.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int trex_pipe_empty_why(uint32_t rendered, uint32_t transparent, uint32_t offscreen,
                        uint32_t clipped, const struct trex_frame *img, char *why, size_t cap)
{
    if (rendered == 0 && offscreen == 0 && clipped == 0) {
        snprintf(why, cap, "every brick (%u) is transparent under the transfer function",
                 transparent);
        return 1;
    }
    if (rendered == 0 && offscreen == 0) {
        snprintf(why, cap,
                 "the clip planes remove every brick the transfer function may show (%u "
                 "clipped away, %u transparent)",
                 clipped, transparent);
        return 1;
    }
    if (rendered == 0) {
        snprintf(why, cap,
                 "the %u brick(s) the transfer function shows are all outside the view (%u "
                 "transparent, %u clipped away)",
                 offscreen, transparent, clipped);
        return 1;
    }
    /* drawn, but is anything there?  (stops at the first covered pixel) */
    size_t n = (size_t)img->width * img->height;
    for (size_t i = 0; i < n; i++)
        if (img->rgba[4 * i + 3] > 0)
            return 0;
    snprintf(why, cap,
             "the %u brick(s) drawn left every pixel transparent (their samples have no "
             "opacity where the rays cross them)",
             rendered);
    return 1;
}

/* What deciding a brick's visibility from the index needs: the transfer
 * function's table over the store's codes (at opacity ratio 1: zero stays
 * zero at any step), the volume, the clip planes in voxel coordinates (n
 * 0 without).  0, or -ENOMEM with e. */
static int view_setup(struct trex_store *s, const struct trex_tf *tf, const struct trex_clip *clip,
                      struct trex_tf_table *tab, struct trex_volume *vol, struct trex_clip *vclip,
                      struct trex_err *e)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    memset(tab, 0, sizeof *tab);
    memset(vclip, 0, sizeof *vclip);
    uint32_t ncodes = m->map.qmax + 1;
    double *values = malloc(sizeof(double) * ncodes);
    if (!values)
        return trex_err_set(e, -ENOMEM, "out of memory");
    for (uint32_t q = 0; q < ncodes; q++)
        values[q] = trex_qmap_value(&m->map, q);
    int r = trex_tf_table_build(tab, tf, values, ncodes, 1.0);
    free(values);
    if (r < 0)
        return trex_err_set(e, -ENOMEM, "out of memory");
    for (int a = 0; a < 3; a++) {
        vol->dims[a] = g->dims[a];
        vol->spacing[a] = m->spacing[a];
        vol->origin[a] = m->origin[a];
    }
    if (clip)
        trex_clip_to_voxel(clip, m->direction, vol, vclip);
    return 0;
}

int trex_pipe_visible_bricks(struct trex_store *s, const struct trex_tf *tf,
                             const struct trex_clip *clip, const uint32_t *steps, size_t nsteps,
                             uint8_t *shown, uint32_t *nshown, struct trex_err *e)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    memset(shown, 0, g->nbricks);
    *nshown = 0;
    struct trex_tf_table tab;
    struct trex_volume vol;
    struct trex_clip vclip;
    int r = view_setup(s, tf, clip, &tab, &vol, &vclip, e);
    if (r < 0)
        return r;
    for (size_t k = 0; k < nsteps; k++)
        for (uint32_t b = 0; b < g->nbricks; b++) {
            if (shown[b] || steps[k] >= m->steps)
                continue;
            const struct trex_brick_rec *rec = trex_store_rec(s, steps[k], b);
            uint32_t qlo = rec->qmin < m->map.first ? m->map.first : rec->qmin; /* no data */
            if (qlo > rec->qmax || !trex_tf_table_visible(&tab, qlo, rec->qmax))
                continue;
            uint32_t il[3], ih[3];
            double xlo[3], xhi[3];
            trex_geom_brick_box(g, b, il, ih);
            trex_brick_extent(&vol, il, ih, xlo, xhi);
            if (vclip.n && trex_clip_box_removed(&vclip, xlo, xhi))
                continue;
            shown[b] = 1;
            ++*nshown;
        }
    trex_tf_table_free(&tab);
    return 0;
}

int trex_pipe_brick_work(struct trex_store *s, const struct trex_pipe_frame *frames, size_t n,
                         const struct trex_pipe_opts *o, uint64_t *work, struct trex_err *e)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    memset(work, 0, g->nbricks * sizeof *work);
    struct trex_tf_table tab;
    struct trex_volume vol;
    struct trex_clip vclip;
    int r = view_setup(s, o->tf, o->clip.n ? &o->clip : NULL, &tab, &vol, &vclip, e);
    if (r < 0)
        return r;
    /* at most 256 frames, evenly spread: the cost's shape, not its sum */
    size_t every = n > 256 ? (n + 255) / 256 : 1;
    for (size_t i = 0; i < n; i += every) {
        if (frames[i].step >= m->steps)
            continue;
        struct trex_camera cam = frames[i].cam;
        trex_camera_to_grid(&cam, m->direction, m->origin);
        struct trex_render_params rp = {.cam = &cam, .vol = &vol, .tf = &tab,
                                        .step = frames[i].sample, .q = o->q,
                                        .clip = vclip.n ? &vclip : NULL};
        for (uint32_t b = 0; b < g->nbricks; b++) {
            const struct trex_brick_rec *rec = trex_store_rec(s, frames[i].step, b);
            uint32_t qlo = rec->qmin < m->map.first ? m->map.first : rec->qmin, lo[3], hi[3];
            int32_t fp[4];
            trex_geom_brick_box(g, b, lo, hi);
            if (trex_brick_classify(&rp, qlo, rec->qmax, lo, hi, fp) == TREX_BRICK_VISIBLE)
                work[b] += (uint64_t)(fp[2] - fp[0]) * (uint64_t)(fp[3] - fp[1]);
        }
    }
    trex_tf_table_free(&tab);
    return 0;
}

int trex_pipe_visible_box(struct trex_store *s, const struct trex_tf *tf,
                          const struct trex_clip *clip, const uint32_t *steps, size_t nsteps,
                          double lo[3], double hi[3], uint32_t *nvisible, struct trex_err *e)
{
    const struct trex_manifest *m = trex_store_manifest(s);
    const struct trex_geom *g = trex_store_geom(s);
    double c[3];
    trex_world_bounds(g->dims, m->spacing, m->origin, m->direction, lo, hi, c);
    uint8_t *shown = malloc(g->nbricks ? g->nbricks : 1);
    if (!shown)
        return trex_err_set(e, -ENOMEM, "out of memory");
    int r = trex_pipe_visible_bricks(s, tf, clip, steps, nsteps, shown, nvisible, e);
    double blo[3] = {INFINITY, INFINITY, INFINITY}, bhi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t b = 0; r == 0 && b < g->nbricks; b++) {
        if (!shown[b])
            continue;
        /* the brick's voxel centres, up to the next brick's first (the
         * cells between are drawn by this one) */
        uint32_t il[3], ih[3];
        trex_geom_brick_box(g, b, il, ih);
        for (int corner = 0; corner < 8; corner++) {
            double ijk[3], w[3];
            for (int a = 0; a < 3; a++) {
                uint32_t top = ih[a] < g->dims[a] ? ih[a] : g->dims[a] - 1;
                ijk[a] = corner >> a & 1 ? top : il[a];
            }
            trex_index_to_world(m->spacing, m->origin, m->direction, ijk, w);
            for (int a = 0; a < 3; a++) {
                blo[a] = fmin(blo[a], w[a]);
                bhi[a] = fmax(bhi[a], w[a]);
            }
        }
    }
    free(shown);
    if (r == 0 && *nvisible)
        for (int a = 0; a < 3; a++) {
            lo[a] = blo[a];
            hi[a] = bhi[a];
        }
    return r;
}
