/* The CPU ray caster behind the renderer table (trex_renderer.h).
 *
 * prepare: the code min/max of the brick's macro-cells, and which cells
 * are empty under each of the run's tables (for skipping); draw: the
 * rays of the rows asked for (raycast.c), told which cells to skip. */
#include "trex_renderer.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

struct rc {
    struct trex_renderer_setup su;    /* su.tf and su.pre point at the two below */
    const struct trex_tf_table **tf;
    const struct trex_preint **pre;
    uint32_t ncell[3];
};

struct rc_brick {
    struct trex_cell_maps cells;
};

static int rc_create(const struct trex_renderer_setup *su, void **ctx, struct trex_err *e)
{
    struct rc *r = calloc(1, sizeof *r);
    if (!r) {
        trex_err_set(e, 0, "out of memory");
        return -ENOMEM;
    }
    r->su = *su;
    r->tf = malloc(sizeof *r->tf * (su->ntables ? su->ntables : 1));
    r->pre = malloc(sizeof *r->pre * (su->ntables ? su->ntables : 1));
    if (!r->tf || !r->pre) {
        free(r->tf);
        free(r->pre);
        free(r);
        trex_err_set(e, 0, "out of memory");
        return -ENOMEM;
    }
    for (unsigned t = 0; t < su->ntables; t++) {
        r->tf[t] = su->tf[t];
        r->pre[t] = su->pre[t];
    }
    r->su.tf = r->tf;
    r->su.pre = r->pre;
    trex_cells_count(su->sdims, su->ghost, r->ncell);
    *ctx = r;
    return 0;
}

static void rc_destroy(void *ctx)
{
    struct rc *r = ctx;
    free(r->tf);
    free(r->pre);
    free(r);
}

static void rc_release(void *ctx, void *state)
{
    (void)ctx;
    struct rc_brick *st = state;
    if (!st)
        return;
    trex_cell_maps_free(&st->cells);
    free(st);
}

static int rc_prepare(void *ctx, unsigned worker, const struct trex_brick_data *b, void **state,
                      struct trex_err *e)
{
    (void)worker;
    struct rc *r = ctx;
    struct rc_brick *st = *state;
    if (!st && !(st = *state = calloc(1, sizeof *st)))
        return trex_err_set(e, -ENOMEM, "out of memory");
    if (trex_cell_maps_update(&st->cells, b->data, r->su.sdims, r->su.ghost, b->vbytes,
                              r->su.ntables, r->su.tf, r->su.pre) < 0)
        return trex_err_set(e, -ENOMEM, "out of memory");
    return 0;
}

static int rc_draw(void *ctx, unsigned worker, const struct trex_render_params *rp, unsigned table,
                   const struct trex_brick_data *b, void *state, const int32_t fp[4], float *out,
                   uint64_t *samples, struct trex_err *e)
{
    (void)worker, (void)e;
    struct rc *r = ctx;
    const struct rc_brick *st = state;
    struct trex_brick_data bd = *b;
    bd.empty = rp->q.skip ? st->cells.empty[table] : NULL;
    for (int a = 0; a < 3; a++)
        bd.ncell[a] = r->ncell[a];
    *samples = trex_render_brick(rp, &bd, fp, out);
    return 0;
}

const struct trex_renderer_ops trex_renderer_raycast = {
    .name = "raycast",
    .create = rc_create,
    .destroy = rc_destroy,
    .prepare = rc_prepare,
    .release = rc_release,
    .draw = rc_draw,
};
