/* The playback pipeline: read -> render -> composite -> sink.
 *
 * Threads and ordering.  One mutex (p->mu) guards the frame slots, the
 * live read positions and the counters; two condition variables are
 * broadcast when they change: p->cv wakes the render workers (a task may
 * be there), p->cv_down the band threads, the sink and the watcher (a
 * frame moved on).  Frame i lives in slot
 * i % nslots from its admission to the render stage until the sink has handed
 * it on, so the stages meet only through slot states:
 *
 *   FREE -> RENDER (workers: prepare bricks, render rows of bricks)
 *        -> RENDERED (each band thread composites and converts its rows)
 *        -> COMPOSITED (the sink hands it on) -> FREE
 *
 * The frames' steps, with consecutive repeats merged, are the reader's
 * list schedule; a "position" is one entry of it.  A position is live
 * from the admission of its first frame to the end of the render of its
 * last; its bricks are acquired once (a prepare task: the view, the
 * macro-cells' min/max and their classification under every table of the
 * run); a brick is released and given back to the reader when its rows
 * of the position's last frame are done, the rest when that frame is,
 * and then the reader is told the position is done.  A frame is admitted
 * only while at most ring_steps + 1 positions are
 * live, so every live position has a ring slot and a worker blocked in
 * acquire always wakes up.
 *
 * With early ray termination the bricks of a frame are rendered front to
 * back, each told the opacity in front of it (as `trex render` does): the
 * rows of one brick are independent tasks, and the next brick's rows
 * start when the last row task of the brick before it has finished. */
#include "pipeline_priv.h"

#include <stdarg.h>

void pl_fail(struct pipe *p, int err, const char *fmt, ...)
{
    if (!p->err) {
        p->err = err;
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(p->msg, sizeof p->msg, fmt, ap);
        va_end(ap);
    }
    p->stop = 1;
    atomic_store(&p->cancel, 1);
    pthread_cond_broadcast(&p->cv);
    pthread_cond_broadcast(&p->cv_down);
}

static int setup(struct pipe *p, struct trex_err *e)
{
    const struct trex_geom *g = p->g;
    const struct trex_pipe_opts *o = p->o;
    for (int a = 0; a < 3; a++) {
        p->vol.dims[a] = g->dims[a];
        p->vol.spacing[a] = p->m->spacing[a];
        p->vol.origin[a] = p->m->origin[a];
    }
    /* the codes as drawn: the store's, or 8-bit ones requantized from them */
    const struct trex_qmap *map = &p->m->map;
    p->vbytes = g->vbytes;
    if (o->requant8) {
        if (map->first) {
            trex_err_set(e, 0, "the store has missing values: 8-bit requantization is not "
                               "supported for it");
            return -EINVAL;
        }
        if (g->vbytes != 2) {
            trex_err_set(e, 0, "the store already has 8-bit codes");
            return -EINVAL;
        }
        trex_qmap_init(&p->map8, map->kind, 8, map->lo, map->hi);
        map = &p->map8;
        p->vbytes = 1;
    }
    uint32_t ncodes = map->qmax + 1;
    p->values = malloc(sizeof(double) * ncodes);
    p->frame_tab = malloc(p->n * sizeof *p->frame_tab);
    p->base_tab = malloc(p->n * sizeof *p->base_tab);
    p->frame_pos = malloc(p->n * sizeof *p->frame_pos);
    p->pos = malloc(p->n * sizeof *p->pos);
    p->gcam = malloc(p->n * sizeof *p->gcam);
    p->span = calloc(p->n, sizeof *p->span);
    p->frame_busy = calloc(p->n * TREX_STAGES, sizeof *p->frame_busy);
    if (!p->values || !p->frame_tab || !p->base_tab || !p->frame_pos || !p->pos || !p->gcam || !p->span || !p->frame_busy)
        goto nomem;
    for (uint32_t q = 0; q < ncodes; q++)
        p->values[q] = trex_qmap_value(map, q);
    /* the quality as the renderers see it: the light in the grid frame
     * (as the camera, trex_camera_to_grid: D^T l); gradients in data units */
    p->q = o->q;
    const double *dm = p->m->direction;
    for (int a = 0; a < 3; a++)
        p->q.light[a] = dm[a] * o->q.light[0] + dm[3 + a] * o->q.light[1] + dm[6 + a] * o->q.light[2];
    p->dvalue = map->qmax > map->first ? (p->values[map->qmax] - p->values[map->first]) /
                                             (double)(map->qmax - map->first)
                                       : 1;
    /* a projection's table: the transfer function of one value per ray,
     * opacity as given */
    static const enum trex_op ops[] = {TREX_OP_OVER, TREX_OP_MAX, TREX_OP_MIN, TREX_OP_SUM};
    p->op = (unsigned)o->q.blend < 4 ? ops[o->q.blend] : TREX_OP_OVER;
    if (p->op != TREX_OP_OVER && trex_tf_table_build(&p->proj_tab, o->tf, p->values, ncodes, 1.0) < 0)
        goto nomem;
    /* clip planes: in voxel coordinates, the cut face's table for a
     * surface (opacity as given: ratio 1) */
    if (o->clip.n) {
        trex_clip_to_voxel(&o->clip, p->m->direction, &p->vol, &p->vclip);
        if (o->clip_tf && trex_tf_table_build(&p->clip_tab, o->clip_tf, p->values, ncodes, 1.0) < 0)
            goto nomem;
    }
    if (!(p->rorder = malloc((g->nbricks ? g->nbricks : 1) * sizeof *p->rorder)))
        goto nomem;
    for (int a = 0; a < 3; a++) {
        if (!(p->planes[a] = malloc(sizeof(double) * (g->nb[a] + 1))))
            goto nomem;
        for (uint32_t i = 0; i <= g->nb[a]; i++) {
            double v = i < g->nb[a] ? (double)i * g->brick[a] : g->dims[a] - 1.0;
            p->planes[a][i] = p->vol.origin[a] + v * p->vol.spacing[a];
        }
    }
    /* one table per distinct sample distance; positions */
    const struct trex_camera *c0 = &p->frames[0].cam;
    for (size_t i = 0; i < p->n; i++) {
        const struct trex_pipe_frame *f = &p->frames[i];
        if (f->step >= p->m->steps) {
            trex_err_set(e, 0, "frame %zu: step %u is past the store's last step %u", i,
                         f->step, p->m->steps - 1);
            return -EINVAL;
        }
        if (f->cam.width != c0->width || f->cam.height != c0->height) {
            trex_err_set(e, 0, "frame %zu: %ux%u differs from the first frame's %ux%u", i,
                         f->cam.width, f->cam.height, c0->width, c0->height);
            return -EINVAL;
        }
        /* the renderers see the camera in the grid's frame */
        p->gcam[i] = f->cam;
        trex_camera_to_grid(&p->gcam[i], p->m->direction, p->m->origin);
        struct trex_err why;
        if (trex_step_check(&p->vol, f->sample, "sample distance", &why) < 0) {
            trex_err_set(e, 0, "frame %zu: %s", i, why.msg);
            return -EINVAL;
        }
        int t = pl_tables_for(p, f->sample, ncodes, e);
        if (t < 0)
            return t;
        p->frame_tab[i] = p->base_tab[i] = t;
        if (i == 0 || f->step != p->frames[i - 1].step || p->kn.reread) {
            p->pos[p->npos] = (struct posinfo){f->step, i, 0};
            p->npos++;
        }
        p->pos[p->npos - 1].nframes++;
        p->frame_pos[i] = p->npos - 1;
    }
    /* A ring of more steps than the series has positions holds memory for
     * nothing (64 steps of an 8-step store: 1.15 GB): capped, and said. */
    if (p->npos && p->ring_steps + 1 > p->npos) {
        unsigned k = p->npos > 1 ? (unsigned)p->npos - 1 : 1;
        if (k < p->ring_steps && o->reader.ring_steps) /* asked for, not the default */
            snprintf(p->ring_note, sizeof p->ring_note,
                     "--ring %u capped at %u: playback has only %llu time step position%s",
                     p->ring_steps, k, (unsigned long long)p->npos, p->npos == 1 ? "" : "s");
        p->ring_steps = k;
        p->nlive_max = p->ring_steps + 1;
    }
    /* NUMA: this run's bricks among the memory nodes with CPUs, as among
     * ranks, balanced by what drawing them costs */
    p->nnodes = 1;
    int ids[TREX_PIPE_MAX_NODES];
    int nn = trex_numa_nodes(ids, TREX_PIPE_MAX_NODES);
    if (o->numa_nodes != 1 && nn > 1 && g->nbricks) {
        uint64_t *w = o->brick_work ? NULL : malloc(g->nbricks * sizeof *w);
        if ((!o->brick_work && !w) || !(p->node_of = malloc(g->nbricks * sizeof *p->node_of))) {
            free(w);
            goto nomem;
        }
        int r = w ? trex_pipe_brick_work(p->s, p->frames, p->n, o, w, e) : 0;
        for (uint32_t b = 0; w && r == 0 && b < g->nbricks; b++)
            w[b] += 1;
        if (r == 0)
            r = trex_decomp_nodes(g, o->bricks, w ? w : o->brick_work, (unsigned)nn, p->node_of,
                                  e);
        free(w);
        if (r < 0)
            return r;
        p->nnodes = (unsigned)nn;
        memcpy(p->node_ids, ids, sizeof ids);
    }
    for (unsigned k = 0; k < p->nnodes; k++) {
        p->nst[k].node = p->nnodes > 1 ? p->node_ids[k] : -1;
        p->nst[k].workers = p->nworkers / p->nnodes + (k < p->nworkers % p->nnodes);
    }
    /* frame slots and live positions */
    p->slots = calloc(p->nslots, sizeof *p->slots);
    p->lives = calloc(p->nlive_max, sizeof *p->lives);
    if (!p->slots || !p->lives)
        goto nomem;
    size_t px = (size_t)c0->width * c0->height;
    for (unsigned k = 0; k < p->nslots; k++) {
        struct fslot *f = &p->slots[k];
        f->index = UINT64_MAX;
        f->fp = malloc(g->nbricks * sizeof *f->fp);
        f->order = malloc(g->nbricks * sizeof *f->order);
        f->tiles = calloc(g->nbricks, sizeof *f->tiles);
        f->tile_mem = calloc(g->nbricks, sizeof *f->tile_mem);
        f->tile_cap = calloc(g->nbricks, sizeof *f->tile_cap);
        f->wave_left = malloc(g->nbricks * sizeof *f->wave_left);
        f->alpha = malloc(px * sizeof(float));
        if (o->nmeshes && (!(f->gdepth = malloc(px * sizeof(float))) ||
                           !(f->grgba = malloc(px * 4 * sizeof(float)))))
            goto nomem;
        f->rgb = malloc(px * 3);
        f->ncur = calloc(p->nnodes, sizeof *f->ncur);
        if (!f->ncur || !f->fp || !f->order || !f->tiles || !f->tile_mem || !f->tile_cap || !f->wave_left ||
            !f->alpha || !f->rgb || trex_frame_init(&f->img, c0->width, c0->height) < 0)
            goto nomem;
    }
    for (unsigned k = 0; k < p->nlive_max; k++) {
        struct live *lv = &p->lives[k];
        lv->pos = -1;
        lv->state = calloc(g->nbricks, 1);
        lv->views = calloc(g->nbricks, sizeof *lv->views);
        lv->rstate = calloc(g->nbricks, sizeof *lv->rstate);
        lv->codes8 = calloc(g->nbricks, sizeof *lv->codes8);
        lv->nprep = calloc(p->nnodes, sizeof *lv->nprep);
        lv->porder = malloc((g->nbricks ? g->nbricks : 1) * sizeof *lv->porder);
        lv->prank = malloc((g->nbricks ? g->nbricks : 1) * sizeof *lv->prank);
        if (!lv->porder || !lv->prank || !lv->nprep || !lv->state || !lv->views || !lv->rstate || !lv->codes8)
            goto nomem;
    }
    /* the renderer, told the run's tables */
    const struct trex_tf_table *tf[MAX_TABLES];
    const struct trex_preint *pre[MAX_TABLES];
    for (int t = 0; t < p->ntabs; t++) {
        tf[t] = &p->tabs[t].tab;
        pre[t] = o->q.preint ? &p->tabs[t].pre : NULL;
    }
    struct trex_renderer_setup su = {.vol = &p->vol, .ghost = g->ghost, .vbytes = p->vbytes,
                                     .ntables = (unsigned)p->ntabs, .tf = tf, .pre = pre,
                                     .quality = &p->q, .threads = p->nworkers,
                                     .frames = p->nslots, .missing = p->m->map.first != 0,
                                     .clip = p->vclip.n ? &p->vclip : NULL, .dvalue = p->dvalue,
                                     .geometry = o->nmeshes > 0,
                                     .clip_face = p->vclip.n && o->clip_tf &&
                                                          p->op == TREX_OP_OVER
                                                      ? &p->clip_tab
                                                      : NULL};
    memcpy(su.sdims, g->sdims, sizeof su.sdims);
    int rc = trex_renderer_create(&p->ops, &su, &p->rctx, p->render_note, sizeof p->render_note, e);
    p->rows_per_item = p->ops->rows ? p->ops->rows : ROWS_PER_ITEM;
    return rc;
nomem:
    trex_err_set(e, 0, "out of memory");
    return -ENOMEM;
}

static void teardown(struct pipe *p)
{
    for (unsigned k = 0; p->slots && k < p->nslots; k++) {
        struct fslot *f = &p->slots[k];
        for (uint32_t b = 0; f->tile_mem && b < p->g->nbricks; b++)
            free(f->tile_mem[b]);
        free(f->fp);
        free(f->order);
        free(f->tiles);
        free(f->tile_mem);
        free(f->tile_cap);
        free(f->wave_left);
        free(f->alpha);
        free(f->gdepth);
        free(f->grgba);
        free(f->rgb);
        free(f->items);
        free(f->ncur);
        trex_frame_free(&f->img);
    }
    for (unsigned k = 0; p->lives && k < p->nlive_max; k++) {
        struct live *lv = &p->lives[k];
        for (uint32_t b = 0; lv->rstate && b < p->g->nbricks; b++)
            if (lv->rstate[b])
                p->ops->release(p->rctx, lv->rstate[b]);
        for (uint32_t b = 0; lv->codes8 && b < p->g->nbricks; b++)
            free(lv->codes8[b]);
        free(lv->state);
        free(lv->views);
        free(lv->rstate);
        free(lv->codes8);
        free(lv->nprep);
        free(lv->porder);
        free(lv->prank);
    }
    free(p->node_of);
    if (p->rctx)
        p->ops->destroy(p->rctx);
    free(p->slots);
    free(p->lives);
    for (int t = 0; t < p->ntabs; t++) {
        trex_tf_table_free(&p->tabs[t].tab);
        trex_preint_free(&p->tabs[t].pre);
    }
    for (int a = 0; a < 3; a++)
        free(p->planes[a]);
    free(p->rorder);
    trex_tf_table_free(&p->clip_tab);
    trex_tf_table_free(&p->proj_tab);
    free(p->values);
    free(p->frame_tab);
    free(p->base_tab);
    free(p->frame_pos);
    free(p->pos);
    free(p->gcam);
    free(p->span);
    free(p->frame_busy);
}

int trex_pipe_check_store(struct trex_store *s, struct trex_err *e)
{
    if (trex_store_geom(s)->ghost < 1) {
        trex_err_set(e, 0, "%s: bricks have no ghost voxels; rendering needs --ghost 1 or more",
                     trex_store_brick_path(s, 0));
        return -EINVAL;
    }
    return 0;
}

int trex_pipe_run(struct trex_store *s, const struct trex_pipe_frame *frames, size_t n,
                  const struct trex_pipe_opts *o, struct trex_pipe_report *rep, struct trex_err *e)
{
    memset(rep, 0, sizeof *rep);
    rep->frames_total = n;
    if (!n) {
        trex_err_set(e, 0, "no frames to play");
        return -EINVAL;
    }
    double t_begin = trex_now();
    struct pipe *p = calloc(1, sizeof *p);
    if (!p) {
        trex_err_set(e, 0, "out of memory");
        return -ENOMEM;
    }
    p->s = s;
    p->m = trex_store_manifest(s);
    p->g = trex_store_geom(s);
    p->o = o;
    if (o->knobs)
        p->kn = *o->knobs;
    p->ops = o->renderer ? o->renderer : trex_renderers[0];
    p->frames = frames;
    p->n = n;
    p->ring_steps = o->reader.ring_steps ? o->reader.ring_steps : 2;
    p->nslots = o->frames ? o->frames : 3;
    p->nworkers = o->threads ? o->threads : 1;
    p->nbands = o->compositors ? o->compositors : 1;
    if (p->nbands > frames[0].cam.height)
        p->nbands = frames[0].cam.height;
    p->nlive_max = p->ring_steps + 1;
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->cv, NULL);
    pthread_cond_init(&p->cv_down, NULL);
    pthread_mutex_init(&p->span_mu, NULL);
    int rc = 0;
    struct tacc *tw = NULL;
    struct worker *wk = NULL;
    pthread_t *tid = NULL;
    p->nnet = o->exchange ? 1 : 0;
    unsigned nthreads = p->nworkers + p->nbands + p->nnet + 1, started = 0;
    if ((rc = trex_pipe_check_store(s, e)) < 0)
        goto out;
    if ((rc = setup(p, e)) < 0)
        goto out;
    tw = calloc(nthreads, sizeof *tw);
    wk = calloc(nthreads, sizeof *wk);
    tid = calloc(nthreads, sizeof *tid);
    if (!tw || !wk || !tid) {
        trex_err_set(e, 0, "out of memory");
        rc = -ENOMEM;
        goto out;
    }
    struct trex_reader_opts ro = o->reader;
    ro.ring_steps = p->ring_steps;
    ro.needed = pl_needed;
    ro.needed_ctx = p;
    ro.first_alone = 1; /* the first frame alone, then read ahead (stages.c) */
    ro.on_read = pl_on_read;
    ro.on_read_ctx = p;
    if (p->nnodes > 1) { /* each brick's slot memory on its node */
        ro.brick_node = pl_brick_node;
        ro.node_ctx = p;
    }
    /* the reader's threads get their event buffers before they start */
    p->nreader = p->m->nstripes;
    p->tr = calloc(p->nreader, sizeof *p->tr);
    if (!p->tr) {
        trex_err_set(e, 0, "out of memory");
        rc = -ENOMEM;
        goto out;
    }
    for (unsigned i = 0; i < p->nreader; i++) {
        char name[24];
        snprintf(name, sizeof name, "trex-read-%u", i);
        tacc_start(&p->tr[i], TREX_STAGE_READ, name, o->trace);
    }
    if ((rc = trex_reader_create(s, &ro, &p->r, e)) < 0)
        goto out;
    p->t_begin = t_begin;
    p->t_start = trex_now(); /* playback starts once the reader is there */
    uint32_t *list = malloc(p->npos * sizeof *list);
    if (!list) {
        trex_err_set(e, 0, "out of memory");
        rc = -ENOMEM;
        goto out;
    }
    for (uint64_t q = 0; q < p->npos; q++)
        list[q] = p->pos[q].step;
    rc = trex_reader_schedule_list(p->r, list, p->npos, &p->pos_base);
    free(list);
    if (rc < 0) {
        trex_err_set(e, 0, "cannot schedule the steps: %s", strerror(-rc));
        goto out;
    }
    for (unsigned i = 0; i < nthreads; i++) {
        char name[24];
        unsigned nb = p->nworkers + p->nbands;
        int stage = i < p->nworkers ? TREX_STAGE_RENDER
                    : i < nb        ? TREX_STAGE_COMPOSITE
                    : i < nb + p->nnet ? TREX_STAGE_NETWORK
                                       : TREX_STAGE_SINK;
        unsigned idx = i < p->nworkers ? i : i < nb ? i - p->nworkers : 0;
        if (stage == TREX_STAGE_SINK || stage == TREX_STAGE_NETWORK)
            snprintf(name, sizeof name, "trex-%s", stage == TREX_STAGE_SINK ? "sink" : "net");
        else
            snprintf(name, sizeof name, "trex-%s-%u",
                     stage == TREX_STAGE_RENDER ? "render" : "comp", idx);
        tacc_start(&tw[i], stage, name, o->trace);
        /* every account starts with playback; until the thread runs, it waits */
        trex_acct_start(&tw[i].acct, p->t_start, TREX_STARVED);
        wk[i] = (struct worker){p, &tw[i], idx};
        void *(*fn)(void *) = stage == TREX_STAGE_RENDER      ? pl_render_thread
                              : stage == TREX_STAGE_COMPOSITE ? pl_band_thread
                              : stage == TREX_STAGE_NETWORK   ? pl_net_thread
                                                              : pl_sink_thread;
        int t = pthread_create(&tid[i], NULL, fn, &wk[i]);
        if (t) {
            pthread_mutex_lock(&p->mu);
            pl_fail(p, -t, "cannot start the pipeline's threads: %s", strerror(t));
            pthread_mutex_unlock(&p->mu);
            break;
        }
        started++;
    }
    /* watch for the end, an error or a stop request */
    pthread_mutex_lock(&p->mu);
    while (p->frames_sunk < p->n && !p->stop) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += 50 * 1000000L;
        if (ts.tv_nsec >= 1000000000L) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&p->cv_down, &p->mu, &ts);
        if (o->should_stop && o->should_stop(o->stop_ctx)) {
            p->interrupted = 1;
            p->stop = 1;
            atomic_store(&p->cancel, 1);
            pthread_cond_broadcast(&p->cv);
            pthread_cond_broadcast(&p->cv_down);
        }
    }
    int stopped = p->stop;
    pthread_mutex_unlock(&p->mu);
    if (stopped)
        trex_reader_interrupt(p->r); /* wakes workers waiting in acquire */
    for (unsigned i = 0; i < started; i++)
        pthread_join(tid[i], NULL);
    if (p->t_end < p->t_start || p->interrupted || p->err)
        p->t_end = trex_now();
    /* every thread's account ends at t_end, in the state it was left in */
    for (unsigned i = 0; i < started; i++) {
        trex_acct_totals(&tw[i].acct, p->t_end, tw[i].acct.sec);
        tw[i].acct.mark = p->t_end;
    }
    pl_make_report(p, rep, tw);
    /* the reader's threads may still be finishing reads (after a stop):
     * join them before their event buffers move into the trace */
    trex_reader_destroy(p->r);
    p->r = NULL;
    if (p->err) {
        rc = p->err;
        trex_err_set(e, 0, "%s", p->msg);
    } else if (p->interrupted) {
        rc = -EINTR;
        trex_err_set(e, 0, "interrupted after %llu of %zu frames",
                     (unsigned long long)p->frames_sunk, n);
    }
    if (o->trace) {
        struct trex_pipe_trace *tr = calloc(1, sizeof *tr);
        size_t nt = p->nreader + nthreads;
        if (tr && (tr->threads = calloc(nt, sizeof *tr->threads))) {
            memcpy(tr->threads, p->tr, p->nreader * sizeof *p->tr);
            memcpy(tr->threads + p->nreader, tw, nthreads * sizeof *tw);
            tr->n = nt;
            tr->t0 = p->t_start;
            for (unsigned i = 0; i < p->nreader; i++)
                p->tr[i].ev = NULL;
            for (unsigned i = 0; i < nthreads; i++)
                tw[i].ev = NULL;
            rep->trace = tr;
        } else
            free(tr);
    }
out:
    trex_reader_destroy(p->r);
    for (unsigned i = 0; p->tr && i < p->nreader; i++)
        free(p->tr[i].ev);
    for (unsigned i = 0; tw && i < nthreads; i++)
        free(tw[i].ev);
    free(p->tr);
    free(tw);
    free(wk);
    free(tid);
    teardown(p);
    pthread_mutex_destroy(&p->mu);
    pthread_cond_destroy(&p->cv);
    pthread_cond_destroy(&p->cv_down);
    pthread_mutex_destroy(&p->span_mu);
    free(p);
    return rc;
}
