/* The render, composite and sink stages: one function per thread. */
#include "pipeline_priv.h"

/* ---- the render stage ------------------------------------------------------ */

enum task_kind { TASK_NONE, TASK_PREPARE, TASK_ROWS };
struct task {
    enum task_kind kind;      /* PREPARE: lv, brick (fi: the frame that took it); ROWS: f, item */
    struct live *lv;
    struct fslot *f;
    uint64_t fi;
    uint32_t brick;
    size_t item;
};

/* The oldest frame of position lv still in the render stage, or NULL
 * (under mu).  A brick is prepared for such a frame, but not always for
 * the one that took the task: that one may be rendered and handed on
 * before it is done, if it does not show the brick. */
static struct fslot *rendering_frame_of(struct pipe *p, const struct live *lv)
{
    for (uint64_t i = p->frames_sunk; i < p->next_admit; i++) {
        struct fslot *f = &p->slots[i % p->nslots];
        if (f->state == S_RENDER && f->index == i && f->lv == lv)
            return f;
    }
    return NULL;
}

static struct live *live_of(struct pipe *p, uint64_t pos)
{
    for (unsigned k = 0; k < p->nlive_max; k++)
        if (p->lives[k].pos == (int64_t)pos)
            return &p->lives[k];
    return NULL;
}

static unsigned live_count(const struct pipe *p)
{
    unsigned n = 0;
    for (unsigned k = 0; k < p->nlive_max; k++)
        n += p->lives[k].pos >= 0;
    return n;
}

/* Can frame p->next_admit enter the render stage now? (under mu) */
static int can_admit(struct pipe *p)
{
    if (p->stop || p->next_admit >= p->n)
        return 0;
    struct fslot *f = &p->slots[p->next_admit % p->nslots];
    if (f->state != S_FREE)
        return 0;
    uint64_t pos = p->frame_pos[p->next_admit];
    if (!p->ahead && pos != p->frame_pos[0])
        return 0; /* until the first frame is rendered, nothing else is read */
    return live_of(p, pos) || live_count(p) < p->ring_steps + 1;
}

static void frame_rendered(struct pipe *p, struct fslot *f);

/* Admit the next frame (under mu; plans it with the lock dropped). */
static int admit(struct pipe *p)
{
    uint64_t i = p->next_admit++;
    struct fslot *f = &p->slots[i % p->nslots];
    uint64_t pos = p->frame_pos[i];
    struct live *lv = live_of(p, pos);
    if (!lv) {
        for (unsigned k = 0; k < p->nlive_max && !lv; k++)
            if (p->lives[k].pos < 0)
                lv = &p->lives[k];
        lv->pos = (int64_t)pos;
        /* prepared in the order its first frame draws them, as the
         * reader reads them (pl_needed) */
        pl_draw_rank(p, i, lv->porder, lv->prank);
        for (uint32_t b = 0; b < p->g->nbricks; b++)
            lv->porder[lv->prank[b]] = b;
        lv->next_prep = 0;
        memset(lv->nprep, 0, p->nnodes * sizeof *lv->nprep);
        lv->frames_left = p->pos[pos].nframes;
        lv->why[0] = 0;
        lv->failed_brick = -1;
        memset(lv->state, B_NONE, p->g->nbricks);
    }
    f->lv = lv;
    f->index = i;
    f->tab = p->frame_tab[i];
    if (p->o->target_ms > 0)
        f->tab = p->frame_tab[i] = pl_adapt_choose(p, i);
    f->state = -1; /* being planned */
    pthread_mutex_unlock(&p->mu);
    struct trex_err why = {"out of memory"};
    int rc = pl_plan_frame(p, f, i);
    if (rc == 0 && p->ops->frame_begin)
        rc = p->ops->frame_begin(p->rctx, i, &f->rp, (unsigned)f->tab, &why);
    pthread_mutex_lock(&p->mu);
    if (rc < 0) {
        pl_fail(p, rc, "%s", why.msg);
        return rc;
    }
    /* the bricks this frame shows that its position has not prepared */
    for (size_t k = 0; k < f->nitems; k++) {
        uint32_t b = f->items[k].b;
        if (lv->state[b] == B_NONE) {
            lv->state[b] = B_PENDING;
            /* (a brick the position's earlier frames did not show, below
             * the cursor the prepare tasks have passed) */
            if (lv->prank[b] < lv->next_prep)
                lv->next_prep = lv->prank[b];
            if (lv->prank[b] < lv->nprep[pl_node(p, b)])
                lv->nprep[pl_node(p, b)] = lv->prank[b];
        }
    }
    f->state = S_RENDER;
    if (!f->nitems)
        frame_rendered(p, f); /* nothing visible: no row task will finish it */
    pthread_cond_broadcast(&p->cv);
    return 0;
}

/* Is row task k of frame f runnable? (under mu) */
static int item_ready(const struct pipe *p, const struct fslot *f, size_t k)
{
    const struct item *it = &f->items[k];
    uint8_t st = f->lv->state[it->b];
    if (st != B_READY && st != B_FAILED)
        return 0;
    return !pl_in_waves(f) || it->wave == f->cur_wave;
}

/* NUMA: node k's next row task of frame f, if it is runnable (under mu). */
static int node_row(struct pipe *p, struct fslot *f, unsigned k, struct task *t)
{
    size_t c = f->ncur[k];
    while (c < f->nitems && pl_node(p, f->items[c].b) != k)
        c++;
    f->ncur[k] = c;
    if (c >= f->nitems || !item_ready(p, f, c))
        return 0;
    f->ncur[k] = c + 1;
    *t = (struct task){.kind = TASK_ROWS, .f = f, .item = c};
    return 1;
}

/* NUMA: node k's next brick of f's position to prepare (under mu). */
static int node_prep(struct pipe *p, struct fslot *f, unsigned k, struct task *t)
{
    struct live *lv = f->lv;
    uint32_t c = lv->nprep[k], b = 0;
    while (c < p->g->nbricks &&
           !(lv->state[b = lv->porder[c]] == B_PENDING && pl_node(p, b) == k))
        c++;
    lv->nprep[k] = c;
    if (c >= p->g->nbricks)
        return 0;
    lv->nprep[k] = c + 1;
    lv->state[b] = B_PREPPING;
    *t = (struct task){.kind = TASK_PREPARE, .lv = lv, .fi = f->index, .brick = b};
    return 1;
}

/* NUMA: the next task of a worker of node k, oldest frame first: its
 * node's rows, its node's bricks to prepare, then (stealing) another
 * node's; counted per brick's node as local or remote. (under mu) */
static int take_task_nodes(struct pipe *p, unsigned k, struct task *t)
{
    for (uint64_t i = p->frames_sunk; i < p->next_admit; i++) {
        struct fslot *f = &p->slots[i % p->nslots];
        if (f->state != S_RENDER || f->index != i)
            continue;
        for (unsigned d = 0; d < p->nnodes; d++) { /* d = 0: its own node */
            unsigned m = (k + d) % p->nnodes;
            int got = node_row(p, f, m, t) || node_prep(p, f, m, t);
            if (!got)
                continue;
            struct trex_pipe_node_report *n = &p->nst[m];
            if (t->kind == TASK_ROWS)
                *(d ? &n->rows_remote : &n->rows_local) += 1;
            else
                *(d ? &n->bricks_remote : &n->bricks_local) += 1;
            return 1;
        }
    }
    return 0;
}

/* The next task, oldest frame first: its runnable rows, else a brick of
 * its position to prepare. (under mu) */
static int take_task(struct pipe *p, unsigned node, struct task *t)
{
    if (p->nnodes > 1)
        return take_task_nodes(p, node, t);
    for (uint64_t i = p->frames_sunk; i < p->next_admit; i++) {
        struct fslot *f = &p->slots[i % p->nslots];
        if (f->state != S_RENDER || f->index != i)
            continue;
        if (f->next_item < f->nitems && item_ready(p, f, f->next_item)) {
            *t = (struct task){.kind = TASK_ROWS, .f = f, .item = f->next_item++};
            return 1;
        }
        struct live *lv = f->lv;
        while (lv->next_prep < p->g->nbricks && lv->state[lv->porder[lv->next_prep]] != B_PENDING)
            lv->next_prep++;
        if (lv->next_prep < p->g->nbricks) {
            uint32_t b = lv->porder[lv->next_prep++];
            lv->state[b] = B_PREPPING;
            *t = (struct task){.kind = TASK_PREPARE, .lv = lv, .fi = f->index, .brick = b};
            return 1;
        }
    }
    return 0;
}

/* The renderer's view of brick b of a live position: the reader's
 * memory, or its 8-bit codes (requant8). */
static struct trex_brick_data brick_data(const struct pipe *p, const struct live *lv, uint32_t b)
{
    const struct trex_brick_view *v = &lv->views[b];
    struct trex_brick_data bd = {.data = v->data, .ghost = v->ghost, .vbytes = v->vbytes};
    const struct trex_brick_rec *rec = trex_store_rec(p->s, p->pos[lv->pos].step, b);
    /* its payload (ghosts included) holds the missing code */
    bd.missing = p->m->map.first && rec->qmin < p->m->map.first;
    bd.qmin = p->o->requant8 ? pl_code8(rec->qmin, p->m->map.qmax) : rec->qmin;
    bd.qmax = p->o->requant8 ? pl_code8(rec->qmax, p->m->map.qmax) : rec->qmax;
    for (int a = 0; a < 3; a++) {
        bd.sdims[a] = v->dims[a];
        bd.lo[a] = v->lo[a];
        bd.hi[a] = v->hi[a];
        bd.stride[a] = v->stride[a];
    }
    if (p->o->requant8) {
        bd.data = lv->codes8[b];
        bd.vbytes = 1;
        bd.stride[0] = 1;
        bd.stride[1] = v->dims[0];
        bd.stride[2] = (size_t)v->dims[0] * v->dims[1];
    }
    return bd;
}

/* 16-bit codes -> the 8-bit map's codes over the same range (pl_code8). */
static int requantize(const struct pipe *p, struct live *lv, uint32_t b)
{
    const struct trex_brick_view *v = &lv->views[b];
    size_t n = (size_t)v->dims[0] * v->dims[1] * v->dims[2];
    /* + 64: the vector loops' gathers read a word at the last voxel */
    if (!lv->codes8[b] && !(lv->codes8[b] = malloc(n + 64)))
        return -ENOMEM;
    uint8_t *dst = lv->codes8[b];
    uint32_t qmax = p->m->map.qmax;
    for (uint32_t z = 0; z < v->dims[2]; z++)
        for (uint32_t y = 0; y < v->dims[1]; y++) {
            const uint16_t *src =
                (const uint16_t *)((const char *)v->data + z * v->stride[2] + y * v->stride[1]);
            for (uint32_t x = 0; x < v->dims[0]; x++)
                *dst++ = pl_code8(src[x], qmax);
        }
    return 0;
}

/* Prepare brick b of a live position: acquire it and hand it to the
 * renderer's prepare.  (outside the lock) */
static int prepare(struct pipe *p, struct live *lv, uint32_t b, unsigned worker, struct tacc *me,
                   double *waited, struct trex_err *why)
{
    struct trex_brick_view v;
    struct trex_err e = {0};
    int rc = trex_reader_acquire(p->r, p->pos_base + (uint64_t)lv->pos, b, TREX_NONBLOCK, &v, &e);
    *waited = 0;
    if (rc == -EAGAIN) {
        double t = tacc_set(me, TREX_STARVED); /* waiting for the read stage */
        rc = trex_reader_acquire(p->r, p->pos_base + (uint64_t)lv->pos, b, 0, &v, &e);
        *waited = tacc_set(me, TREX_BUSY) - t;
    }
    if (rc < 0) {
        *why = e;
        return rc;
    }
    lv->views[b] = v;
    if (p->kn.check_nodes && p->nnodes > 1 && p->node_of[b] >= 0) {
        /* where the kernel put the brick's slot memory */
        uint64_t checked = 0;
        int bad = trex_numa_misplaced(v.data, p->g->payload_bytes,
                                      p->node_ids[p->node_of[b]], &checked);
        pthread_mutex_lock(&p->mu);
        p->pages_checked += checked;
        p->pages_misplaced += bad > 0 ? (uint64_t)bad : 0;
        pthread_mutex_unlock(&p->mu);
    }
    if (p->kn.read_only)
        return 0;
    if (p->o->requant8 && (rc = requantize(p, lv, b)) < 0) {
        trex_err_set(why, 0, "out of memory");
    } else {
        struct trex_brick_data bd = brick_data(p, lv, b);
        struct trex_err m = {""};
        if ((rc = p->ops->prepare(p->rctx, worker, &bd, &lv->rstate[b], &m)) == 0)
            return 0;
        trex_err_set(why, 0, "%s: step %u, brick %u: %s", trex_store_brick_path(p->s, b),
                     v.step, b, m.msg);
    }
    trex_reader_release(p->r, &v);
    return rc;
}

static int render_item(struct pipe *p, struct fslot *f, const struct item *it, unsigned worker,
                       uint64_t *samples, struct trex_err *why)
{
    const int32_t *fp = f->fp[it->b];
    int32_t sub[4] = {fp[0], it->y0, fp[2], it->y1};
    struct trex_brick_data bd = brick_data(p, f->lv, it->b);
    float *out = f->tile_mem[it->b] + 4 * (size_t)(it->y0 - fp[1]) * (size_t)(fp[2] - fp[0]);
    int rc = p->ops->draw(p->rctx, worker, &f->rp, (unsigned)f->tab, &bd, f->lv->rstate[it->b],
                          sub, out, samples, why);
    if (rc == 0 && f->rp.alpha_in)
        trex_tile_accumulate_alpha(&f->tiles[it->b], f->alpha, f->fr->cam.width, it->y0, it->y1);
    if (rc == 0 && f->rp.extreme_in)
        trex_tile_accumulate_extreme(&f->tiles[it->b], f->alpha, f->fr->cam.width, it->y0, it->y1,
                                     p->op);
    return rc;
}

/* The last rows of frame f are done (under mu): release its position if
 * this was its last frame, and pass the frame on. */
static void frame_rendered(struct pipe *p, struct fslot *f)
{
    struct live *lv = f->lv;
    if (p->o->target_ms > 0)
        pl_adapt_rendered(p, f);
    if (p->kn.slow_ms[TREX_STAGE_RENDER] > 0) {
        pthread_mutex_unlock(&p->mu);
        double t0 = trex_now();
        sleep_s(p->kn.slow_ms[TREX_STAGE_RENDER] * 1e-3);
        pthread_mutex_lock(&p->mu);
        f->busy[TREX_STAGE_RENDER] += trex_now() - t0;
    }
    if (!p->ahead) { /* the first frame: the rest may come now */
        p->ahead = 1;
        trex_reader_ahead(p->r);
    }
    if (--lv->frames_left == 0) {
        for (uint32_t b = 0; b < p->g->nbricks; b++)
            if (lv->state[b] == B_READY)
                trex_reader_release(p->r, &lv->views[b]);
        trex_reader_done(p->r, p->pos_base + (uint64_t)lv->pos);
        lv->pos = -1;
    }
    if (p->ops->frame_end)
        p->ops->frame_end(p->rctx, f->index);
    f->lv = NULL;
    f->state = S_RENDERED;
    pthread_cond_broadcast(&p->cv); /* a position may be free: admission */
    pthread_cond_broadcast(&p->cv_down);
}

void *pl_render_thread(void *arg)
{
    struct worker *w = arg;
    struct pipe *p = w->p;
    struct tacc *me = w->me;
    char name[16];
    snprintf(name, sizeof name, "trex-render-%u", w->idx);
    pthread_setname_np(pthread_self(), name);
    /* NUMA: the workers round-robin over the nodes, each on its node's CPUs */
    unsigned node = p->nnodes > 1 ? w->idx % p->nnodes : 0;
    if (p->nnodes > 1)
        trex_numa_pin(p->node_ids[node]); /* (refused: it runs anywhere, as without) */
    tacc_set(me, TREX_BUSY);
    pthread_mutex_lock(&p->mu);
    for (;;) {
        if (p->stop)
            break;
        struct task t;
        if (!take_task(p, node, &t)) {
            if (can_admit(p)) {
                admit(p);
                continue;
            }
            if (p->next_admit >= p->n && p->frames_sunk >= p->n)
                break;
            /* nothing to do: input not there (starved), or every slot
             * waits for the stages downstream (blocked) */
            int downstream = p->next_admit < p->n &&
                             p->slots[p->next_admit % p->nslots].state != S_FREE;
            for (uint64_t i = p->frames_sunk; i < p->next_admit && downstream; i++)
                if (p->slots[i % p->nslots].state == S_RENDER)
                    downstream = 0;
            if (p->next_admit >= p->n) {
                /* nothing more to admit: only wait for the end */
                downstream = 0;
            }
            tacc_set(me, downstream ? TREX_BLOCKED : TREX_STARVED);
            pthread_cond_wait(&p->cv, &p->mu);
            tacc_set(me, TREX_BUSY);
            continue;
        }
        pthread_mutex_unlock(&p->mu);
        double t0 = trex_now(), waited = 0;
        uint64_t ns = 0;
        int rc = 0;
        struct trex_err why = {""};
        if (t.kind == TASK_PREPARE)
            rc = prepare(p, t.lv, t.brick, w->idx, me, &waited, &why);
        else {
            const struct item *it = &t.f->items[t.item];
            if (t.f->lv->state[it->b] == B_READY && !p->kn.read_only)
                rc = render_item(p, t.f, it, w->idx, &ns, &why);
        }
        double t1 = trex_now();
        pthread_mutex_lock(&p->mu);
        if (t.kind == TASK_PREPARE) {
            /* the slice starts when the brick is there */
            tacc_event(me, EV_PREP, t0 + waited, t1, (uint32_t)t.fi, t.brick,
                       p->pos[t.lv->pos].step);
            struct fslot *bf = rendering_frame_of(p, t.lv);
            if (bf) /* (none: the run is stopping) */
                bf->busy[TREX_STAGE_RENDER] += t1 - t0 - waited;
            if (rc == -ECANCELED) {
                t.lv->state[t.brick] = B_FAILED;
            } else if (rc < 0) {
                t.lv->state[t.brick] = B_FAILED;
                if (!t.lv->why[0])
                    snprintf(t.lv->why, sizeof t.lv->why, "%s", why.msg);
                if (!p->o->keep_going || rc == -ENOMEM)
                    pl_fail(p, rc, "%s", why.msg);
            } else
                t.lv->state[t.brick] = B_READY;
            pthread_cond_broadcast(&p->cv);
            continue;
        }
        struct fslot *f = t.f;
        const struct item *it = &f->items[t.item];
        tacc_event(me, EV_RENDER, t0, t1, (uint32_t)f->index, it->b, f->fr->step);
        f->busy[TREX_STAGE_RENDER] += t1 - t0;
        f->samples += ns;
        if (rc < 0)
            pl_fail(p, rc, "%s", why.msg); /* the renderer failed: stop */
        if (f->lv->state[it->b] == B_FAILED && !f->damaged) {
            f->damaged = 1;
            snprintf(f->why, sizeof f->why, "%s", f->lv->why[0] ? f->lv->why : "a brick failed");
            f->tiles[it->b].rgba = NULL;
        } else if (f->lv->state[it->b] == B_FAILED)
            f->tiles[it->b].rgba = NULL;
        f->items_done++;
        int advanced = 0;
        if (--f->wave_left[it->wave] == 0) {
            /* the brick's rows of this frame are done (a wave is one
             * brick); if this is its position's last frame, nothing reads
             * the brick again: give its memory back now, for the reads to
             * come, instead of with the position */
            struct live *lv = f->lv;
            if (lv->frames_left == 1 && lv->state[it->b] == B_READY) {
                trex_reader_release(p->r, &lv->views[it->b]);
                lv->state[it->b] = B_GIVEN;
                trex_reader_brick_done(p->r, p->pos_base + (uint64_t)lv->pos, it->b);
            }
            while (f->cur_wave < f->nwaves && f->wave_left[f->cur_wave] == 0) {
                f->cur_wave++;
                advanced = 1;
            }
        }
        if (f->items_done == f->nitems)
            frame_rendered(p, f);
        else if (advanced && pl_in_waves(f))
            pthread_cond_broadcast(&p->cv); /* the next brick's rows are runnable */
    }
    pthread_cond_broadcast(&p->cv);
    pthread_mutex_unlock(&p->mu);
    tacc_set(me, TREX_STARVED); /* idle until the end; closed at t_end */
    return NULL;
}

/* ---- the composite stage ----------------------------------------------------- */

/* A stage thread waits (starved) for frame i to reach `state` in its slot
 * (under mu): the slot, or NULL when the run stops. */
static struct fslot *wait_frame(struct pipe *p, struct tacc *me, uint64_t i, int state)
{
    struct fslot *f = &p->slots[i % p->nslots];
    tacc_set(me, TREX_STARVED);
    while (!p->stop && !(f->index == i && f->state == state))
        pthread_cond_wait(&p->cv_down, &p->mu);
    tacc_set(me, TREX_BUSY);
    return p->stop ? NULL : f;
}

/* Rows [y0, y1) of a composited frame to what the sink shows: a
 * projection's values to colour, the volume over the surfaces behind it,
 * the RGB over the background. */
static void finish_rows(struct pipe *p, struct fslot *f, uint32_t y0, uint32_t y1)
{
    if (p->op != TREX_OP_OVER)
        trex_frame_rows_classify(&f->img, p->op, p->proj_tab.rgba, p->proj_tab.n, y0, y1);
    if (p->o->nmeshes)
        trex_frame_rows_over(&f->img, f->grgba, y0, y1);
    trex_frame_rows_to_rgb(&f->img, p->o->bg, 0, y0, y1, f->rgb);
}

void *pl_band_thread(void *arg)
{
    struct worker *w = arg;
    struct pipe *p = w->p;
    struct tacc *me = w->me;
    char name[16];
    snprintf(name, sizeof name, "trex-comp-%u", w->idx);
    pthread_setname_np(pthread_self(), name);
    tacc_set(me, TREX_BUSY);
    uint32_t H = p->frames[0].cam.height;
    uint32_t y0 = (uint32_t)((uint64_t)H * w->idx / p->nbands),
             y1 = (uint32_t)((uint64_t)H * (w->idx + 1) / p->nbands);
    pthread_mutex_lock(&p->mu);
    for (uint64_t i = 0; i < p->n; i++) {
        struct fslot *f = wait_frame(p, me, i, S_RENDERED);
        if (!f)
            break;
        pthread_mutex_unlock(&p->mu);
        double t0 = trex_now();
        uint32_t W = f->img.width;
        if (!p->kn.read_only) {
            memset(f->img.rgba + 4 * (size_t)W * y0, 0, sizeof(float) * 4 * (size_t)W * (y1 - y0));
            trex_composite_rows_op(&f->img, f->tiles, f->order, p->g->nbricks, y0, y1, p->op);
            if (!p->nnet) /* (with an exchange, after it) */
                finish_rows(p, f, y0, y1);
        }
        sleep_s(p->kn.slow_ms[TREX_STAGE_COMPOSITE] * 1e-3);
        double t1 = trex_now();
        tacc_event(me, EV_COMPOSITE, t0, t1, (uint32_t)i, y0, f->fr->step);
        pthread_mutex_lock(&p->mu);
        f->busy[TREX_STAGE_COMPOSITE] += t1 - t0;
        if (++f->bands_done == p->nbands) {
            f->state = S_COMPOSITED;
            pthread_cond_broadcast(&p->cv_down);
        }
    }
    pthread_mutex_unlock(&p->mu);
    tacc_set(me, TREX_STARVED); /* idle until the end; closed at t_end */
    return NULL;
}

static int stopping(struct pipe *p)
{
    pthread_mutex_lock(&p->mu);
    int st = p->stop;
    pthread_mutex_unlock(&p->mu);
    return st;
}

/* ---- the network stage (with an exchange) ------------------------------------------ */

void *pl_net_thread(void *arg)
{
    struct worker *w = arg;
    struct pipe *p = w->p;
    struct tacc *me = w->me;
    pthread_setname_np(pthread_self(), "trex-net");
    tacc_set(me, TREX_BUSY);
    pthread_mutex_lock(&p->mu);
    for (uint64_t i = 0; i < p->n; i++) {
        struct fslot *f = wait_frame(p, me, i, S_COMPOSITED);
        if (!f)
            break;
        pthread_mutex_unlock(&p->mu);
        double t0 = trex_now();
        struct trex_pipe_exchange x = {.index = i, .frame = f->fr, .img = &f->img,
                                     .op = p->op};
        struct trex_err msg = {""};
        int rc = 0;
        if (!p->kn.read_only) {
            rc = p->o->exchange(p->o->exchange_ctx, &x, &msg);
            if (rc > 0) /* the whole picture (a projection's values, the
                           volume without the surfaces) to what is shown */
                finish_rows(p, f, 0, f->img.height);
        }
        sleep_s(p->kn.slow_ms[TREX_STAGE_NETWORK] * 1e-3);
        double t1 = trex_now();
        double waited = x.waited > 0 && x.waited < t1 - t0 ? x.waited : 0;
        /* the wait for the other ranks is blocked time, not busy */
        tacc_set(me, TREX_BUSY); /* (the call's time into busy first) */
        me->acct.sec[TREX_BUSY] -= waited;
        me->acct.sec[TREX_BLOCKED] += waited;
        tacc_event(me, EV_NETWORK, t0, t1, (uint32_t)i, 0, f->fr->step);
        pthread_mutex_lock(&p->mu);
        f->busy[TREX_STAGE_NETWORK] += t1 - t0 - waited;
        p->net_sent += x.bytes_sent;
        p->net_received += x.bytes_received;
        if (rc < 0) {
            pl_fail(p, rc, "%s", msg.msg);
            break;
        }
        f->state = S_EXCHANGED;
        pthread_cond_broadcast(&p->cv_down);
    }
    pthread_mutex_unlock(&p->mu);
    tacc_set(me, TREX_STARVED); /* idle until the end; closed at t_end */
    return NULL;
}

/* ---- the sink stage -------------------------------------------------------------- */

void *pl_sink_thread(void *arg)
{
    struct worker *w = arg;
    struct pipe *p = w->p;
    struct tacc *me = w->me;
    pthread_setname_np(pthread_self(), "trex-sink");
    tacc_set(me, TREX_BUSY);
    double period = p->o->fps > 0 ? 1 / p->o->fps : 0;
    int ready = p->nnet ? S_EXCHANGED : S_COMPOSITED;
    pthread_mutex_lock(&p->mu);
    for (uint64_t i = 0; i < p->n; i++) {
        struct fslot *f = wait_frame(p, me, i, ready);
        if (!f)
            break;
        pthread_mutex_unlock(&p->mu);
        double t = trex_now();
        int hand = 1;
        if (i == 0)
            p->t_first_sink = t;
        if (period > 0) {
            double due = p->t_first_sink + (double)i * period;
            if (t > due + period) {
                tacc_event(me, EV_LATE, t, t, (uint32_t)i, 0, f->fr->step);
                pthread_mutex_lock(&p->mu);
                p->late++;
                if (p->o->drop) {
                    p->dropped++;
                    hand = 0;
                }
                pthread_mutex_unlock(&p->mu);
            } else if (t < due) {
                tacc_set(me, TREX_BLOCKED); /* paced: the clock is not there yet */
                /* in slices, so that a stop is seen within 50 ms */
                for (double left = due - t; left > 0 && !stopping(p); left = due - trex_now())
                    sleep_s(left < 0.05 ? left : 0.05);
                tacc_set(me, TREX_BUSY);
            }
        }
        double t0 = trex_now();
        int rc = 0;
        struct trex_err msg = {""};
        if (hand && p->o->sink && !p->kn.read_only) {
            struct trex_pipe_out out = {.index = i, .frame = f->fr, .sample = f->rp.step,
                                        .render_ms = f->busy[TREX_STAGE_RENDER] / p->nworkers * 1e3,
                                        .composite_ms =
                                            f->busy[TREX_STAGE_COMPOSITE] / p->nbands * 1e3,
                                        .img = &f->img, .rgb = f->rgb,
                                        .damaged = f->damaged, .why = f->why,
                                        .rendered = f->rendered, .transparent = f->transparent,
                                        .offscreen = f->offscreen, .clipped = f->clipped,
                                        .samples = f->samples};
            struct trex_reader_stats rs;
            trex_reader_stats(p->r, &rs);
            out.bytes_read = rs.bytes;
            rc = p->o->sink(p->o->sink_ctx, &out, &msg);
        }
        if (!p->kn.read_only && !f->damaged) {
            char why[320];
            if (trex_pipe_empty_why(f->rendered, f->transparent, f->offscreen, f->clipped,
                                    &f->img, why, sizeof why) && p->empty++ == 0)
                snprintf(p->empty_why, sizeof p->empty_why, "frame %llu (step %u): %s",
                         (unsigned long long)i, f->fr->step, why);
        }
        sleep_s(p->kn.slow_ms[TREX_STAGE_SINK] * 1e-3);
        double t1 = trex_now();
        tacc_event(me, EV_SINK, t0, t1, (uint32_t)i, 0, f->fr->step);
        pthread_mutex_lock(&p->mu);
        f->busy[TREX_STAGE_SINK] += t1 - t0;
        p->samples += f->samples;
        p->clipped += f->clipped;
        p->damaged += f->damaged != 0;
        if (rc < 0) {
            pl_fail(p, rc, "%s", msg.msg);
            break;
        }
        p->frames_sunk = i + 1;
        p->t_end = t1;
        if (i == 0)
            p->t_first_done = t1;
        memcpy(&p->frame_busy[i * TREX_STAGES], f->busy, sizeof f->busy);
        f->state = S_FREE;
        pthread_cond_broadcast(&p->cv); /* a slot for the render stage */
        pthread_cond_broadcast(&p->cv_down);
    }
    pthread_mutex_unlock(&p->mu);
    tacc_set(me, TREX_STARVED); /* idle until the end; closed at t_end */
    return NULL;
}
