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
    uint32_t ncells, ncell[3];
};

struct rc_brick {
    uint16_t *minmax;          /* 2 per cell */
    uint8_t **empty;           /* per table: trex_cells_classify's map */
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
    r->ncells = trex_cells_count(su->sdims, su->ghost, r->ncell);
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
    struct rc *r = ctx;
    struct rc_brick *st = state;
    if (!st)
        return;
    for (unsigned t = 0; st->empty && t < r->su.ntables; t++)
        free(st->empty[t]);
    free(st->empty);
    free(st->minmax);
    free(st);
}

static int rc_prepare(void *ctx, unsigned worker, const struct trex_brick_data *b, void **state,
                      struct trex_err *e)
{
    (void)worker;
    struct rc *r = ctx;
    struct rc_brick *st = *state;
    if (!st) {
        st = calloc(1, sizeof *st);
        if (!st || !(st->minmax = malloc(sizeof(uint16_t) * 2 * r->ncells)) ||
            !(st->empty = calloc(r->su.ntables, sizeof *st->empty)))
            goto nomem;
        for (unsigned t = 0; t < r->su.ntables; t++)
            if (!(st->empty[t] = calloc(r->ncells + 4, 1)))
                goto nomem;
        *state = st;
    }
    trex_cells_minmax(b->data, r->su.sdims, r->su.ghost, b->vbytes, st->minmax);
    for (unsigned t = 0; t < r->su.ntables; t++)
        trex_cells_classify(st->minmax, r->ncell, r->su.tf[t], r->su.pre[t], st->empty[t]);
    return 0;
nomem:
    rc_release(r, st);
    trex_err_set(e, 0, "out of memory");
    return -ENOMEM;
}

static int rc_draw(void *ctx, unsigned worker, const struct trex_render_params *rp, unsigned table,
                   const struct trex_brick_data *b, void *state, const int32_t fp[4], float *out,
                   uint64_t *samples, struct trex_err *e)
{
    (void)worker, (void)e;
    struct rc *r = ctx;
    const struct rc_brick *st = state;
    struct trex_brick_data bd = *b;
    bd.empty = rp->q.skip ? st->empty[table] : NULL;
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
