/* What each frame needs: its classification table, the bricks it draws
 * (and the reader need not read), their footprints and row items. */
#include "pipeline_priv.h"

/* ---- per-frame planning (outside the lock) ----------------------------- */

static void frame_params(const struct pipe *p, uint64_t i, int tab, struct trex_render_params *rp)
{
    const struct trex_pipe_opts *o = p->o;
    const struct table *t = &p->tabs[tab];
    *rp = (struct trex_render_params){.cam = &p->gcam[i], .vol = &p->vol, .tf = &t->tab,
                                      .step = t->sample, .q = p->q, .dvalue = p->dvalue,
                                      .preint = o->q.preint ? &t->pre : NULL,
                                      .cancel = &p->cancel,
                                      .clip = p->vclip.n ? &p->vclip : NULL,
                                      .clip_face = p->vclip.n && o->clip_tf &&
                                                           p->op == TREX_OP_OVER
                                                       ? &p->clip_tab
                                                       : NULL};
}

/* What frame i needs of brick b (TREX_BRICK_*), its footprint in fp. */
static int brick_need(const struct pipe *p, uint64_t i, const struct trex_render_params *rp,
                      uint32_t b, int32_t fp[4])
{
    const struct trex_brick_rec *rec = trex_store_rec(p->s, p->frames[i].step, b);
    uint32_t lo[3], hi[3];
    trex_geom_brick_box(p->g, b, lo, hi);
    uint32_t qlo = rec->qmin, qhi = rec->qmax;
    if (qlo < p->m->map.first) /* missing voxels: their code has no data */
        qlo = p->m->map.first; /* all missing: qlo > qhi, transparent */
    if (p->o->requant8) { /* the range of its 8-bit codes */
        qlo = pl_code8(qlo, p->m->map.qmax);
        qhi = pl_code8(qhi, p->m->map.qmax);
    }
    return trex_brick_classify(rp, qlo, qhi, lo, hi, fp);
}

/* The reader asks on which node a brick's slot memory goes. */
int pl_brick_node(void *ctx, uint32_t brick)
{
    const struct pipe *p = ctx;
    int k = p->node_of ? p->node_of[brick] : -1;
    return k >= 0 ? p->node_ids[k] : -1;
}

/* The reader asks which bricks a position needs: those any of its frames
 * shows, ranked in the order its first frame draws them, so that the
 * first bricks drawn are the first read (called under the reader's lock,
 * in position order). */
void pl_needed(void *ctx, uint64_t pos, uint32_t step, uint8_t *mask, uint32_t *rank)
{
    struct pipe *p = ctx;
    (void)step;
    const struct posinfo *pi = &p->pos[pos - p->pos_base];
    pl_draw_rank(p, pi->first, p->rorder, rank);
    for (uint64_t i = pi->first; i < pi->first + pi->nframes; i++) {
        struct trex_render_params rp;
        frame_params(p, i, p->base_tab[i], &rp); /* the adaptive choice is not made yet */
        for (uint32_t b = 0; b < p->g->nbricks; b++) {
            int32_t fp[4];
            if (p->o->bricks && !p->o->bricks[b])
                continue; /* another rank's */
            if (!mask[b] && brick_need(p, i, &rp, b, fp) == TREX_BRICK_VISIBLE)
                mask[b] = 1;
        }
    }
}

void pl_on_read(void *ctx, unsigned stripe, uint64_t pos, uint32_t step, uint32_t brick,
                    double t0, double t1, int err)
{
    struct pipe *p = ctx;
    (void)err;
    pos -= p->pos_base;
    if (pos >= p->npos)
        return;
    pthread_mutex_lock(&p->span_mu);
    double *sp = p->span[pos];
    if (sp[0] == 0 || t0 < sp[0])
        sp[0] = t0;
    if (t1 > sp[1])
        sp[1] = t1;
    if (!err)
        p->nst[pl_node(p, brick)].bytes_read += p->g->payload_bytes;
    pthread_mutex_unlock(&p->span_mu);
    if (stripe < p->nreader)
        tacc_event(&p->tr[stripe], EV_READ, t0, t1, (uint32_t)pos, brick, step);
    double slow = p->kn.slow_ms[TREX_STAGE_READ];
    if (slow > 0) {
        /* tests: the read stage made slow, per step, in the reader thread */
        uint32_t nb = p->g->nbricks / p->nreader ? p->g->nbricks / p->nreader : 1;
        sleep_s(slow * 1e-3 / nb);
    }
}

/* A projection's brick order: its bricks by the extreme they may reach,
 * the least promising first (the items go from the end of the order), so
 * that the running extreme the first ones find lets the rays of the
 * others stop before they start; ties keep the visibility order. */
static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static int extreme_order(const struct pipe *p, uint32_t step, uint32_t *order);

/* Frame i's bricks back to front, as they are composited, or for a
 * projection least promising first; its items draw them from the end of
 * this order.  0 or -ENOMEM. */
int pl_draw_order(const struct pipe *p, uint64_t i, uint32_t *order)
{
    const struct trex_camera *c = &p->gcam[i];
    const double *planes[3] = {p->planes[0], p->planes[1], p->planes[2]};
    trex_visibility_order(p->g->nb, planes, c->eye, c->ortho > 0, c->fwd, order);
    if ((p->op == TREX_OP_MAX || p->op == TREX_OP_MIN) &&
        extreme_order(p, p->frames[i].step, order) < 0)
        return -ENOMEM;
    return 0;
}

void pl_draw_rank(const struct pipe *p, uint64_t i, uint32_t *order, uint32_t *rank)
{
    uint32_t n = p->g->nbricks;
    if (pl_draw_order(p, i, order) < 0) /* out of memory: brick order */
        for (uint32_t k = 0; k < n; k++)
            order[k] = n - 1 - k;
    for (uint32_t k = 0; k < n; k++) /* drawn from the end of the order */
        rank[order[k]] = n - 1 - k;
}

static int extreme_order(const struct pipe *p, uint32_t step, uint32_t *order)
{
    uint32_t n = p->g->nbricks;
    uint64_t *key = malloc((n ? n : 1) * sizeof *key);
    if (!key)
        return -ENOMEM;
    for (uint32_t k = 0; k < n; k++) { /* (extreme, place in the visibility order): unique */
        const struct trex_brick_rec *rec = trex_store_rec(p->s, step, order[k]);
        uint64_t v = p->op == TREX_OP_MAX ? rec->qmax : 0xffffu - rec->qmin;
        key[k] = v << 32 | k;
    }
    qsort(key, n, sizeof *key, cmp_u64);
    for (uint32_t k = 0; k < n; k++) /* order[] is rewritten from a copy in key */
        key[k] = (key[k] & 0xffffffff00000000u) | order[key[k] & 0xffffffffu];
    for (uint32_t k = 0; k < n; k++)
        order[k] = (uint32_t)(key[k] & 0xffffffffu);
    free(key);
    return 0;
}

/* Lays out frame i in slot f: visible bricks, footprints, tiles, items. */
int pl_plan_frame(struct pipe *p, struct fslot *f, uint64_t i)
{
    const struct trex_geom *g = p->g;
    f->fr = &p->frames[i];
    frame_params(p, i, f->tab, &f->rp);
    f->nitems = f->next_item = f->items_done = 0;
    memset(f->ncur, 0, p->nnodes * sizeof *f->ncur);
    f->nwaves = f->cur_wave = 0;
    f->bands_done = 0;
    f->damaged = 0;
    f->why[0] = 0;
    f->samples = 0;
    f->rendered = f->transparent = f->offscreen = f->clipped = 0;
    memset(f->busy, 0, sizeof f->busy);
    const struct trex_camera *c = &p->gcam[i];
    if (pl_draw_order(p, i, f->order) < 0)
        return -ENOMEM;
    size_t nitems = 0;
    for (uint32_t b = 0; b < g->nbricks; b++) {
        f->tiles[b].rgba = NULL;
        if (p->o->bricks && !p->o->bricks[b]) { /* another rank's */
            f->fp[b][0] = f->fp[b][2] = 0;
            continue;
        }
        int v = brick_need(p, i, &f->rp, b, f->fp[b]);
        if (v == TREX_BRICK_TRANSPARENT) {
            f->transparent++;
            f->fp[b][0] = f->fp[b][2] = 0;
        } else if (v == TREX_BRICK_OFFSCREEN || v == TREX_BRICK_CLIPPED) {
            *(v == TREX_BRICK_CLIPPED ? &f->clipped : &f->offscreen) += 1;
            f->fp[b][0] = f->fp[b][2] = 0;
        } else {
            f->rendered++;
            nitems += ((size_t)(f->fp[b][3] - f->fp[b][1]) + p->rows_per_item - 1) / p->rows_per_item;
        }
    }
    struct item *it = realloc(f->items, (nitems ? nitems : 1) * sizeof *it);
    if (!it)
        return -ENOMEM;
    f->items = it;
    /* items front to back, grouped by brick: wave w is the w-th visible
     * brick from the front */
    for (uint32_t n = g->nbricks; n-- > 0;) {
        uint32_t b = f->order[n];
        const int32_t *fp = f->fp[b];
        if (fp[2] <= fp[0])
            continue;
        size_t need = (size_t)(fp[2] - fp[0]) * (size_t)(fp[3] - fp[1]) * 4;
        if (need > f->tile_cap[b]) {
            free(f->tile_mem[b]);
            f->tile_cap[b] = 0;
            if (!(f->tile_mem[b] = malloc(need * sizeof(float))))
                return -ENOMEM;
            f->tile_cap[b] = need;
        }
        f->tiles[b] = (struct trex_tile){fp[0], fp[1], fp[2], fp[3], f->tile_mem[b]};
        uint32_t first = (uint32_t)f->nitems;
        if (p->kn.read_only) /* one empty task per brick: it waits for the read */
            f->items[f->nitems++] = (struct item){b, f->nwaves, fp[1], fp[1]};
        for (int32_t y = fp[1]; y < fp[3] && !p->kn.read_only;) {
            int32_t y1 = (uint32_t)(fp[3] - y) > p->rows_per_item ? y + (int32_t)p->rows_per_item
                                                                    : fp[3];
            f->items[f->nitems++] = (struct item){b, f->nwaves, y, y1};
            y = y1;
        }
        f->wave_left[f->nwaves++] = (uint32_t)f->nitems - first;
    }
    if (p->o->nmeshes) { /* the surfaces: their depth stops the rays */
        trex_meshes_draw(p->o->meshes, p->o->nmeshes, &f->fr->cam, f->gdepth, f->grgba);
        f->rp.geom_depth = f->gdepth;
    }
    if (p->op == TREX_OP_MAX || p->op == TREX_OP_MIN) { /* the running extreme */
        float none = p->op == TREX_OP_MAX ? -1.0f : 1e30f;
        for (size_t k = 0; k < (size_t)c->width * c->height; k++)
            f->alpha[k] = none;
        f->rp.extreme_in = f->alpha;
        f->rp.alpha_stride = c->width;
    } else if (f->rp.q.ert < 1 && p->op == TREX_OP_OVER) {
        memset(f->alpha, 0, sizeof(float) * c->width * c->height);
        f->rp.alpha_in = f->alpha;
        f->rp.alpha_stride = c->width;
    }
    return 0;
}
