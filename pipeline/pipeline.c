/* The playback pipeline: read -> render -> composite -> sink.
 *
 * Threads and ordering.  One mutex (p->mu) guards the frame slots, the
 * live read positions and the counters; one condition variable (p->cv)
 * is broadcast whenever any of them changes.  Frame i lives in slot
 * i % F from its admission to the render stage until the sink has handed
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
 * only while at most K+1 positions are
 * live, so every live position has a ring slot and a worker blocked in
 * acquire always wakes up.
 *
 * With early ray termination the bricks of a frame are rendered front to
 * back, each told the opacity in front of it (as `trex render` does): the
 * rows of one brick are independent tasks, and the next brick's rows
 * start when the last row task of the brick before it has finished. */
#include "trex_pipeline.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define ROWS_PER_ITEM 8
#define MAX_TABLES 20
#define LADDER 16            /* adaptive: 2^(k/4) x the frame's distance, k < LADDER */

static const char *const stage_names[TREX_STAGES] = {"read", "render", "composite", "sink"};

const char *trex_stage_name(int stage)
{
    return stage >= 0 && stage < TREX_STAGES ? stage_names[stage] : "?";
}

static void sleep_s(double s)
{
    if (s <= 0)
        return;
    struct timespec ts = {(time_t)s, (long)((s - floor(s)) * 1e9)};
    while (nanosleep(&ts, &ts) < 0 && errno == EINTR) {
    }
}

/* ---- time accounting and trace events (each owned by one thread) ------ */

enum { T_BUSY, T_STARVED, T_BLOCKED };

struct tev {
    double t0, t1;
    uint32_t kind, frame, brick, step;
};

enum { EV_READ, EV_PREP, EV_RENDER, EV_COMPOSITE, EV_SINK, EV_LATE };
static const char *const ev_names[] = {"read", "prepare", "render", "composite", "sink", "late"};

struct tacc {
    char name[24];
    int stage;
    double acc[3], mark;
    int state;
    struct tev *ev;
    size_t nev, cap;
    int trace;
};

static void tacc_start(struct tacc *t, int stage, const char *name, int trace)
{
    memset(t, 0, sizeof *t);
    snprintf(t->name, sizeof t->name, "%s", name);
    t->stage = stage;
    t->trace = trace;
    t->mark = trex_now();
}

static double tacc_set(struct tacc *t, int state)
{
    double n = trex_now();
    t->acc[t->state] += n - t->mark;
    t->mark = n;
    t->state = state;
    return n;
}

static void tacc_event(struct tacc *t, int kind, double t0, double t1, uint32_t frame,
                       uint32_t brick, uint32_t step)
{
    if (!t->trace)
        return;
    if (t->nev == t->cap) {
        size_t cap = t->cap ? 2 * t->cap : 256;
        struct tev *e = realloc(t->ev, cap * sizeof *e);
        if (!e)
            return; /* the trace loses events, playback goes on */
        t->ev = e;
        t->cap = cap;
    }
    t->ev[t->nev++] = (struct tev){t0, t1, (uint32_t)kind, frame, brick, step};
}

struct trex_pipe_trace {
    struct tacc *threads;
    size_t n;
    double t0;
};

/* ---- the pipeline's state ----------------------------------------------- */

/* GIVEN: its view released and the brick given back to the reader early
 * (no frame will draw it again at this position) */
enum { B_NONE, B_PENDING, B_PREPPING, B_READY, B_FAILED, B_GIVEN };
enum { S_FREE, S_RENDER, S_RENDERED, S_COMPOSITED };

struct table {
    double sample;
    struct trex_tf_table tab;
    struct trex_preint pre;
};

struct posinfo {
    uint32_t step;
    uint64_t first, nframes;  /* the frames that show it */
};

struct live {                 /* a live read position */
    int64_t pos;              /* -1: free */
    uint8_t *state;           /* per brick */
    struct trex_brick_view *views;
    uint16_t **cellmm;        /* per brick, kept for reuse */
    uint8_t **empty;          /* per brick x table */
    uint32_t next_prep;       /* bricks below this are taken */
    uint64_t frames_left;     /* frames not yet through the render stage */
    char why[320];            /* the first failure */
    int32_t failed_brick;
};

struct item {
    uint32_t b, wave;
    int32_t y0, y1;
};

struct fslot {
    int state;
    uint64_t index;
    const struct trex_pipe_frame *fr;
    struct live *lv;
    int tab;
    struct trex_render_params rp;
    int32_t (*fp)[4];
    uint32_t *order;          /* back to front, every brick */
    struct item *items;
    size_t nitems, next_item, items_done;
    uint32_t *wave_left;      /* per wave (a visible brick, front to back) */
    uint32_t nwaves, cur_wave;
    struct trex_tile *tiles;
    float **tile_mem;
    size_t *tile_cap;
    float *alpha;
    struct trex_frame img;
    uint8_t *rgb;
    unsigned bands_done;
    double busy[TREX_STAGES]; /* thread-seconds spent on this frame */
    int damaged;
    char why[320];
    uint64_t samples;
    uint32_t rendered, transparent, offscreen;
};

struct pipe {
    struct trex_store *s;
    const struct trex_manifest *m;
    const struct trex_geom *g;
    const struct trex_pipe_opts *o;
    const struct trex_pipe_frame *frames;
    size_t n;
    struct trex_volume vol;
    double *values;
    double *planes[3];
    uint32_t ncells, ncell[3];
    struct table tabs[MAX_TABLES];
    int ntabs;
    int *frame_tab;           /* per frame (adaptive: chosen at admission) */
    int *base_tab;            /* per frame: the table of its own sample distance */
    int level;                /* adaptive: the current rung */
    double last_ms;           /* adaptive: the last rendered frame's render ms */
    int last_level, have_last;
    uint64_t *frame_pos;      /* per frame: its read position */
    struct posinfo *pos;
    uint64_t npos;
    double (*span)[2];        /* per position: first take, last arrival */
    pthread_mutex_t span_mu;
    struct trex_reader *r;
    unsigned K, F, M, N;
    struct fslot *slots;
    struct live *lives;
    unsigned nlive_max;
    pthread_mutex_t mu;
    pthread_cond_t cv;        /* render workers: a task may be there */
    pthread_cond_t cv_down;   /* band threads, the sink, the watcher: a frame moved on */
    uint64_t next_admit, frames_sunk;
    int stop, interrupted, err;
    atomic_int cancel;        /* stop, for the ray casters in flight */
    char ring_note[128];      /* --ring was capped */
    char msg[512];
    struct tacc *tw;          /* N render workers, M band threads, the sink */
    struct tacc *tr;          /* the reader's threads (events only) */
    unsigned nreader;
    uint64_t late, dropped, damaged, samples;
    double t_start, t_first_sink, t_end;
    double *frame_busy;       /* per frame x stage: busy thread-seconds */
};

static void fail(struct pipe *p, int err, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* The first error wins and stops everything (under mu). */
static void fail(struct pipe *p, int err, const char *fmt, ...)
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

/* ---- per-frame planning (outside the lock) ----------------------------- */

static void frame_params(const struct pipe *p, uint64_t i, int tab, struct trex_render_params *rp)
{
    const struct trex_pipe_opts *o = p->o;
    const struct table *t = &p->tabs[tab];
    *rp = (struct trex_render_params){.cam = &p->frames[i].cam, .vol = &p->vol, .tf = &t->tab,
                                      .step = t->sample, .ert = o->ert,
                                      .preint = o->preint ? &t->pre : NULL, .shade = o->shade,
                                      .ka = o->ka, .kd = o->kd, .ks = o->ks,
                                      .shininess = o->shininess, .no_simd = o->no_simd,
                                      .cancel = &p->cancel};
}

/* What frame i needs of brick b (TREX_BRICK_*), its footprint in fp. */
static int brick_need(const struct pipe *p, uint64_t i, const struct trex_render_params *rp,
                      uint32_t b, int32_t fp[4])
{
    const struct trex_brick_rec *rec = trex_store_rec(p->s, p->frames[i].step, b);
    uint32_t lo[3], hi[3];
    trex_geom_brick_box(p->g, b, lo, hi);
    return trex_brick_classify(rp, rec->qmin, rec->qmax, lo, hi, fp);
}

/* The reader asks which bricks a position needs: those any of its frames
 * shows (called under the reader's lock, in position order). */
static void needed_pos(void *ctx, uint64_t pos, uint32_t step, uint8_t *mask)
{
    struct pipe *p = ctx;
    (void)step;
    const struct posinfo *pi = &p->pos[pos];
    for (uint64_t i = pi->first; i < pi->first + pi->nframes; i++) {
        struct trex_render_params rp;
        frame_params(p, i, p->base_tab[i], &rp); /* the adaptive choice is not made yet */
        for (uint32_t b = 0; b < p->g->nbricks; b++) {
            int32_t fp[4];
            if (!mask[b] && brick_need(p, i, &rp, b, fp) == TREX_BRICK_VISIBLE)
                mask[b] = 1;
        }
    }
}

static void on_read(void *ctx, unsigned stripe, uint64_t pos, uint32_t step, uint32_t brick,
                    double t0, double t1, int err)
{
    struct pipe *p = ctx;
    (void)err;
    if (pos >= p->npos)
        return;
    pthread_mutex_lock(&p->span_mu);
    double *sp = p->span[pos];
    if (sp[0] == 0 || t0 < sp[0])
        sp[0] = t0;
    if (t1 > sp[1])
        sp[1] = t1;
    pthread_mutex_unlock(&p->span_mu);
    if (stripe < p->nreader)
        tacc_event(&p->tr[stripe], EV_READ, t0, t1, (uint32_t)pos, brick, step);
    double slow = p->o->slow_ms[TREX_STAGE_READ];
    if (slow > 0) {
        /* tests: the read stage made slow, per step, in the reader thread */
        uint32_t nb = p->g->nbricks / p->nreader ? p->g->nbricks / p->nreader : 1;
        sleep_s(slow * 1e-3 / nb);
    }
}

/* Lays out frame i in slot f: visible bricks, footprints, tiles, items. */
static int plan_frame(struct pipe *p, struct fslot *f, uint64_t i)
{
    const struct trex_geom *g = p->g;
    f->fr = &p->frames[i];
    frame_params(p, i, f->tab, &f->rp);
    f->nitems = f->next_item = f->items_done = 0;
    f->nwaves = f->cur_wave = 0;
    f->bands_done = 0;
    f->damaged = 0;
    f->why[0] = 0;
    f->samples = 0;
    f->rendered = f->transparent = f->offscreen = 0;
    memset(f->busy, 0, sizeof f->busy);
    const struct trex_camera *c = &f->fr->cam;
    const double *planes[3] = {p->planes[0], p->planes[1], p->planes[2]};
    trex_visibility_order(g->nb, planes, c->eye, c->ortho > 0, c->fwd, f->order);
    size_t nitems = 0;
    for (uint32_t b = 0; b < g->nbricks; b++) {
        f->tiles[b].rgba = NULL;
        int v = brick_need(p, i, &f->rp, b, f->fp[b]);
        if (v == TREX_BRICK_TRANSPARENT) {
            f->transparent++;
            f->fp[b][0] = f->fp[b][2] = 0;
        } else if (v == TREX_BRICK_OFFSCREEN) {
            f->offscreen++;
            f->fp[b][0] = f->fp[b][2] = 0;
        } else {
            f->rendered++;
            nitems += (size_t)(f->fp[b][3] - f->fp[b][1] + ROWS_PER_ITEM - 1) / ROWS_PER_ITEM;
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
        if (p->o->read_only) /* one empty task per brick: it waits for the read */
            f->items[f->nitems++] = (struct item){b, f->nwaves, fp[1], fp[1]};
        for (int32_t y = fp[1]; y < fp[3] && !p->o->read_only; y += ROWS_PER_ITEM)
            f->items[f->nitems++] = (struct item){b, f->nwaves, y,
                                                  y + ROWS_PER_ITEM < fp[3] ? y + ROWS_PER_ITEM
                                                                            : fp[3]};
        f->wave_left[f->nwaves++] = (uint32_t)f->nitems - first;
    }
    if (f->rp.ert < 1) {
        memset(f->alpha, 0, sizeof(float) * c->width * c->height);
        f->rp.alpha_in = f->alpha;
        f->rp.alpha_stride = c->width;
    }
    return 0;
}

/* ---- the render stage ------------------------------------------------------ */

struct task {
    int kind;                 /* 0 none, 1 prepare (lv, brick), 2 rows (f, item) */
    struct live *lv;
    struct fslot *f;
    uint32_t brick;
    size_t item;
};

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
    struct fslot *f = &p->slots[p->next_admit % p->F];
    if (f->state != S_FREE)
        return 0;
    uint64_t pos = p->frame_pos[p->next_admit];
    return live_of(p, pos) || live_count(p) < p->K + 1;
}

static void frame_rendered(struct pipe *p, struct fslot *f);

/* Admit the next frame (under mu; plans it with the lock dropped). */
static int admit(struct pipe *p)
{
    uint64_t i = p->next_admit++;
    struct fslot *f = &p->slots[i % p->F];
    uint64_t pos = p->frame_pos[i];
    struct live *lv = live_of(p, pos);
    if (!lv) {
        for (unsigned k = 0; k < p->nlive_max && !lv; k++)
            if (p->lives[k].pos < 0)
                lv = &p->lives[k];
        lv->pos = (int64_t)pos;
        lv->next_prep = 0;
        lv->frames_left = p->pos[pos].nframes;
        lv->why[0] = 0;
        lv->failed_brick = -1;
        memset(lv->state, B_NONE, p->g->nbricks);
    }
    f->lv = lv;
    f->index = i;
    f->tab = p->frame_tab[i];
    if (p->o->target_ms > 0) {
        if (p->have_last && p->last_ms > 0) {
            /* the rung whose distance would have made the last frame take
             * target_ms: time ~ 1 / distance */
            double k = p->last_level + 4 * log2(p->last_ms / p->o->target_ms);
            int want = (int)lrint(k), lo = p->level - 2, hi = p->level + 2;
            want = want < lo ? lo : want > hi ? hi : want;
            p->level = want < 0 ? 0 : want >= LADDER ? LADDER - 1 : want;
            p->have_last = 0;
        }
        f->tab = p->base_tab[i] + p->level; /* its ladder follows its own distance */
        p->frame_tab[i] = f->tab;
    }
    f->state = -1; /* being planned */
    pthread_mutex_unlock(&p->mu);
    int rc = plan_frame(p, f, i);
    pthread_mutex_lock(&p->mu);
    if (rc < 0) {
        fail(p, rc, "out of memory");
        return rc;
    }
    /* the bricks this frame shows that its position has not prepared */
    for (size_t k = 0; k < f->nitems; k++)
        if (lv->state[f->items[k].b] == B_NONE)
            lv->state[f->items[k].b] = B_PENDING;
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
    return f->rp.ert >= 1 || it->wave == f->cur_wave;
}

/* The next task, oldest frame first: its runnable rows, else a brick of
 * its position to prepare. (under mu) */
static int take_task(struct pipe *p, struct task *t)
{
    for (uint64_t i = p->frames_sunk; i < p->next_admit; i++) {
        struct fslot *f = &p->slots[i % p->F];
        if (f->state != S_RENDER || f->index != i)
            continue;
        if (f->next_item < f->nitems && item_ready(p, f, f->next_item)) {
            *t = (struct task){.kind = 2, .f = f, .item = f->next_item++};
            return 1;
        }
        struct live *lv = f->lv;
        while (lv->next_prep < p->g->nbricks && lv->state[lv->next_prep] != B_PENDING)
            lv->next_prep++;
        if (lv->next_prep < p->g->nbricks) {
            uint32_t b = lv->next_prep++;
            lv->state[b] = B_PREPPING;
            *t = (struct task){.kind = 1, .lv = lv, .f = f, .brick = b};
            return 1;
        }
    }
    return 0;
}

/* Prepare brick b of a live position: acquire it and classify its
 * macro-cells under every table.  (outside the lock) */
static int prepare(struct pipe *p, struct live *lv, uint32_t b, struct tacc *me, double *waited,
                   char *why, size_t whylen)
{
    struct trex_brick_view v;
    struct trex_err e = {0};
    int rc = trex_reader_acquire_at(p->r, (uint64_t)lv->pos, b, TREX_NONBLOCK, &v, &e);
    *waited = 0;
    if (rc == -EAGAIN) {
        double t = tacc_set(me, T_STARVED); /* waiting for the read stage */
        rc = trex_reader_acquire_at(p->r, (uint64_t)lv->pos, b, 0, &v, &e);
        *waited = tacc_set(me, T_BUSY) - t;
    }
    if (rc < 0) {
        snprintf(why, whylen, "%.300s", e.msg);
        return rc;
    }
    lv->views[b] = v;
    if (p->o->read_only)
        return 0;
    const struct trex_geom *g = p->g;
    if (!lv->cellmm[b] && !(lv->cellmm[b] = malloc(sizeof(uint16_t) * 2 * p->ncells)))
        goto nomem;
    trex_cells_minmax(v.data, g->sdims, g->ghost, g->vbytes, lv->cellmm[b]);
    for (int t = 0; t < p->ntabs; t++) {
        uint8_t **e8 = &lv->empty[(size_t)b * p->ntabs + t];
        if (!*e8 && !(*e8 = calloc(p->ncells + 4, 1)))
            goto nomem;
        trex_cells_classify(lv->cellmm[b], p->ncell, &p->tabs[t].tab,
                            p->o->preint ? &p->tabs[t].pre : NULL, *e8);
    }
    return 0;
nomem:
    trex_reader_release(p->r, &v);
    snprintf(why, whylen, "out of memory");
    return -ENOMEM;
}

static uint64_t render_item(struct pipe *p, struct fslot *f, const struct item *it)
{
    const struct trex_geom *g = p->g;
    const struct trex_brick_view *v = &f->lv->views[it->b];
    const int32_t *fp = f->fp[it->b];
    int32_t sub[4] = {fp[0], it->y0, fp[2], it->y1};
    struct trex_brick_data bd = {.data = v->data, .ghost = g->ghost, .vbytes = g->vbytes,
                                 .empty = p->o->no_skip
                                              ? NULL
                                              : f->lv->empty[(size_t)it->b * p->ntabs + f->tab]};
    memcpy(bd.ncell, p->ncell, sizeof bd.ncell);
    for (int a = 0; a < 3; a++) {
        bd.sdims[a] = g->sdims[a];
        bd.lo[a] = v->lo[a];
        bd.hi[a] = v->hi[a];
        bd.stride[a] = v->stride[a];
    }
    float *out = f->tile_mem[it->b] + 4 * (size_t)(it->y0 - fp[1]) * (size_t)(fp[2] - fp[0]);
    uint64_t n = trex_render_brick(&f->rp, &bd, sub, out);
    if (f->rp.alpha_in)
        trex_tile_accumulate_alpha(&f->tiles[it->b], f->alpha, f->fr->cam.width, it->y0, it->y1);
    return n;
}

/* The last rows of frame f are done (under mu): release its position if
 * this was its last frame, and pass the frame on. */
static void frame_rendered(struct pipe *p, struct fslot *f)
{
    struct live *lv = f->lv;
    if (p->o->target_ms > 0) {
        p->last_ms = f->busy[TREX_STAGE_RENDER] / p->N * 1e3;
        p->last_level = f->tab % LADDER;
        p->have_last = 1;
    }
    if (p->o->slow_ms[TREX_STAGE_RENDER] > 0) {
        pthread_mutex_unlock(&p->mu);
        double t0 = trex_now();
        sleep_s(p->o->slow_ms[TREX_STAGE_RENDER] * 1e-3);
        pthread_mutex_lock(&p->mu);
        f->busy[TREX_STAGE_RENDER] += trex_now() - t0;
    }
    if (--lv->frames_left == 0) {
        for (uint32_t b = 0; b < p->g->nbricks; b++)
            if (lv->state[b] == B_READY)
                trex_reader_release(p->r, &lv->views[b]);
        trex_reader_pos_done(p->r, (uint64_t)lv->pos);
        lv->pos = -1;
    }
    f->lv = NULL;
    f->state = S_RENDERED;
    pthread_cond_broadcast(&p->cv); /* a position may be free: admission */
    pthread_cond_broadcast(&p->cv_down);
}

struct worker {
    struct pipe *p;
    struct tacc *me;
    unsigned idx;
};

static void *render_thread(void *arg)
{
    struct worker *w = arg;
    struct pipe *p = w->p;
    struct tacc *me = w->me;
    char name[16];
    snprintf(name, sizeof name, "trex-render-%u", w->idx);
    pthread_setname_np(pthread_self(), name);
    tacc_set(me, T_BUSY);
    pthread_mutex_lock(&p->mu);
    for (;;) {
        if (p->stop)
            break;
        struct task t;
        if (!take_task(p, &t)) {
            if (can_admit(p)) {
                admit(p);
                continue;
            }
            if (p->next_admit >= p->n && p->frames_sunk >= p->n)
                break;
            /* nothing to do: input not there (starved), or every slot
             * waits for the stages downstream (blocked) */
            int downstream = p->next_admit < p->n &&
                             p->slots[p->next_admit % p->F].state != S_FREE;
            for (uint64_t i = p->frames_sunk; i < p->next_admit && downstream; i++)
                if (p->slots[i % p->F].state == S_RENDER)
                    downstream = 0;
            if (p->next_admit >= p->n) {
                /* nothing more to admit: only wait for the end */
                downstream = 0;
            }
            tacc_set(me, downstream ? T_BLOCKED : T_STARVED);
            pthread_cond_wait(&p->cv, &p->mu);
            tacc_set(me, T_BUSY);
            continue;
        }
        pthread_mutex_unlock(&p->mu);
        double t0 = trex_now(), waited = 0;
        uint64_t ns = 0;
        int rc = 0;
        char why[320] = "";
        if (t.kind == 1)
            rc = prepare(p, t.lv, t.brick, me, &waited, why, sizeof why);
        else {
            const struct item *it = &t.f->items[t.item];
            if (t.f->lv->state[it->b] == B_READY && !p->o->read_only)
                ns = render_item(p, t.f, it);
        }
        double t1 = trex_now();
        pthread_mutex_lock(&p->mu);
        if (t.kind == 1) {
            /* the slice starts when the brick is there */
            tacc_event(me, EV_PREP, t0 + waited, t1, (uint32_t)t.f->index, t.brick,
                       p->pos[t.lv->pos].step);
            t.f->busy[TREX_STAGE_RENDER] += t1 - t0 - waited;
            if (rc == -ECANCELED) {
                t.lv->state[t.brick] = B_FAILED;
            } else if (rc < 0) {
                t.lv->state[t.brick] = B_FAILED;
                if (!t.lv->why[0])
                    snprintf(t.lv->why, sizeof t.lv->why, "%s", why);
                if (!p->o->keep_going || rc == -ENOMEM)
                    fail(p, rc, "%s", why);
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
                trex_reader_brick_done_at(p->r, (uint64_t)lv->pos, it->b);
            }
            while (f->cur_wave < f->nwaves && f->wave_left[f->cur_wave] == 0) {
                f->cur_wave++;
                advanced = 1;
            }
        }
        if (f->items_done == f->nitems)
            frame_rendered(p, f);
        else if (advanced && f->rp.ert < 1)
            pthread_cond_broadcast(&p->cv); /* the next brick's rows are runnable */
    }
    pthread_cond_broadcast(&p->cv);
    pthread_mutex_unlock(&p->mu);
    tacc_set(me, T_STARVED); /* idle until the end; closed at t_end */
    return NULL;
}

/* ---- the composite stage ----------------------------------------------------- */

static void *band_thread(void *arg)
{
    struct worker *w = arg;
    struct pipe *p = w->p;
    struct tacc *me = w->me;
    char name[16];
    snprintf(name, sizeof name, "trex-comp-%u", w->idx);
    pthread_setname_np(pthread_self(), name);
    tacc_set(me, T_BUSY);
    uint32_t H = p->frames[0].cam.height;
    uint32_t y0 = (uint32_t)((uint64_t)H * w->idx / p->M),
             y1 = (uint32_t)((uint64_t)H * (w->idx + 1) / p->M);
    const float bg[3] = {0, 0, 0};
    pthread_mutex_lock(&p->mu);
    for (uint64_t i = 0; i < p->n; i++) {
        struct fslot *f = &p->slots[i % p->F];
        tacc_set(me, T_STARVED);
        while (!p->stop && !(f->index == i && f->state == S_RENDERED))
            pthread_cond_wait(&p->cv_down, &p->mu);
        tacc_set(me, T_BUSY);
        if (p->stop)
            break;
        pthread_mutex_unlock(&p->mu);
        double t0 = trex_now();
        uint32_t W = f->img.width;
        if (!p->o->read_only) {
            memset(f->img.rgba + 4 * (size_t)W * y0, 0, sizeof(float) * 4 * (size_t)W * (y1 - y0));
            trex_composite_rows(&f->img, f->tiles, f->order, p->g->nbricks, y0, y1);
            trex_frame_rows_to_rgb(&f->img, bg, 0, y0, y1, f->rgb);
        }
        sleep_s(p->o->slow_ms[TREX_STAGE_COMPOSITE] * 1e-3);
        double t1 = trex_now();
        tacc_event(me, EV_COMPOSITE, t0, t1, (uint32_t)i, y0, f->fr->step);
        pthread_mutex_lock(&p->mu);
        f->busy[TREX_STAGE_COMPOSITE] += t1 - t0;
        if (++f->bands_done == p->M) {
            f->state = S_COMPOSITED;
            pthread_cond_broadcast(&p->cv_down);
        }
    }
    pthread_mutex_unlock(&p->mu);
    tacc_set(me, T_STARVED); /* idle until the end; closed at t_end */
    return NULL;
}

/* ---- the sink stage -------------------------------------------------------------- */

static int stopping(struct pipe *p)
{
    pthread_mutex_lock(&p->mu);
    int st = p->stop;
    pthread_mutex_unlock(&p->mu);
    return st;
}

static void *sink_thread(void *arg)
{
    struct worker *w = arg;
    struct pipe *p = w->p;
    struct tacc *me = w->me;
    pthread_setname_np(pthread_self(), "trex-sink");
    tacc_set(me, T_BUSY);
    double period = p->o->fps > 0 ? 1 / p->o->fps : 0;
    pthread_mutex_lock(&p->mu);
    for (uint64_t i = 0; i < p->n; i++) {
        struct fslot *f = &p->slots[i % p->F];
        tacc_set(me, T_STARVED);
        while (!p->stop && !(f->index == i && f->state == S_COMPOSITED))
            pthread_cond_wait(&p->cv_down, &p->mu);
        tacc_set(me, T_BUSY);
        if (p->stop)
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
                tacc_set(me, T_BLOCKED); /* paced: the clock is not there yet */
                /* in slices, so that a stop is seen within 50 ms */
                for (double left = due - t; left > 0 && !stopping(p); left = due - trex_now())
                    sleep_s(left < 0.05 ? left : 0.05);
                tacc_set(me, T_BUSY);
            }
        }
        double t0 = trex_now();
        int rc = 0;
        char msg[512] = "";
        if (hand && p->o->sink && !p->o->read_only) {
            struct trex_pipe_out out = {.index = i, .frame = f->fr, .sample = f->rp.step,
                                        .render_ms = f->busy[TREX_STAGE_RENDER] / p->N * 1e3,
                                        .img = &f->img, .rgb = f->rgb,
                                        .damaged = f->damaged, .why = f->why,
                                        .rendered = f->rendered, .transparent = f->transparent,
                                        .offscreen = f->offscreen, .samples = f->samples};
            struct trex_reader_stats rs;
            trex_reader_stats(p->r, &rs);
            out.bytes_read = rs.bytes;
            rc = p->o->sink(p->o->sink_ctx, &out, msg, sizeof msg);
        }
        sleep_s(p->o->slow_ms[TREX_STAGE_SINK] * 1e-3);
        double t1 = trex_now();
        tacc_event(me, EV_SINK, t0, t1, (uint32_t)i, 0, f->fr->step);
        pthread_mutex_lock(&p->mu);
        f->busy[TREX_STAGE_SINK] += t1 - t0;
        p->samples += f->samples;
        p->damaged += f->damaged != 0;
        if (rc < 0) {
            fail(p, rc, "%s", msg);
            break;
        }
        p->frames_sunk = i + 1;
        p->t_end = t1;
        memcpy(&p->frame_busy[i * TREX_STAGES], f->busy, sizeof f->busy);
        f->state = S_FREE;
        pthread_cond_broadcast(&p->cv); /* a slot for the render stage */
        pthread_cond_broadcast(&p->cv_down);
    }
    pthread_mutex_unlock(&p->mu);
    tacc_set(me, T_STARVED); /* idle until the end; closed at t_end */
    return NULL;
}

/* ---- setup, run, report ------------------------------------------------------------ */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Median and 95th percentile (nearest rank) of v[0..n); sorts v. */
static void med_p95(double *v, size_t n, double *med, double *p95)
{
    *med = *p95 = 0;
    if (!n)
        return;
    qsort(v, n, sizeof *v, cmp_double);
    *med = n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
    size_t k = (size_t)ceil(0.95 * (double)n);
    *p95 = v[(k ? k : 1) - 1];
}

static const char *const advice[TREX_STAGES] = {
    ("I/O bound; more stripes, a faster disk, or fewer bytes per step (a tighter transfer "
     "function leaves more bricks unread)"),
    "compute bound; more --threads, a larger --step, or a lower --ert",
    "composite bound; more --compositors or a smaller --size",
    "output bound; writing frames (PNG encoding, the disk under -o, or the pipe)"};

static void make_report(struct pipe *p, struct trex_pipe_report *rep, const struct tacc *tw)
{
    double wall = p->t_end > p->t_start ? p->t_end - p->t_start : 0;
    rep->wall = wall;
    rep->frames_done = p->frames_sunk - p->dropped;
    rep->frames_late = p->late;
    rep->frames_dropped = p->dropped;
    rep->frames_damaged = p->damaged;
    rep->samples = p->samples;
    rep->ring_steps = p->K;
    rep->interrupted = p->interrupted;
    unsigned nthr[TREX_STAGES] = {p->nreader, p->N, p->M, 1};
    for (int s = 0; s < TREX_STAGES; s++)
        rep->st[s].threads = nthr[s];
    for (unsigned i = 0; i < p->nreader; i++) {
        struct trex_reader_times t;
        trex_reader_thread_times(p->r, i, p->t_end, &t);
        rep->st[TREX_STAGE_READ].busy += t.busy;
        rep->st[TREX_STAGE_READ].starved += t.starved;
        rep->st[TREX_STAGE_READ].blocked += t.blocked;
    }
    for (unsigned i = 0; i < p->N + p->M + 1; i++) {
        struct trex_pipe_stage_report *sr = &rep->st[tw[i].stage];
        sr->busy += tw[i].acc[T_BUSY];
        sr->starved += tw[i].acc[T_STARVED];
        sr->blocked += tw[i].acc[T_BLOCKED];
    }
    struct trex_reader_stats rs;
    trex_reader_stats(p->r, &rs);
    rep->bytes_read = rs.bytes;
    /* per frame */
    size_t nf = p->frames_sunk, cap = nf > p->npos ? nf : p->npos;
    double *v = malloc((cap ? cap : 1) * sizeof *v);
    if (v) {
        for (int s = TREX_STAGE_RENDER; s < TREX_STAGES; s++) {
            for (size_t i = 0; i < nf; i++)
                v[i] = p->frame_busy[i * TREX_STAGES + s] / nthr[s] * 1e3;
            med_p95(v, nf, &rep->st[s].ms_median, &rep->st[s].ms_p95);
            rep->st[s].frames = nf;
        }
        size_t k = 0;
        for (uint64_t q = 0; q < p->npos; q++)
            if (p->span[q][1] > 0)
                v[k++] = (p->span[q][1] - p->span[q][0]) * 1e3;
        med_p95(v, k, &rep->st[TREX_STAGE_READ].ms_median, &rep->st[TREX_STAGE_READ].ms_p95);
        rep->st[TREX_STAGE_READ].frames = k;
        free(v);
    }
    int best = 0, second = -1;
    for (int s = 0; s < TREX_STAGES; s++) {
        double denom = (double)nthr[s] * wall;
        rep->busy_frac[s] = denom > 0 ? rep->st[s].busy / denom : 0;
        if (rep->busy_frac[s] > rep->busy_frac[best])
            best = s;
    }
    for (int s = 0; s < TREX_STAGES; s++)
        if (s != best && (second < 0 || rep->busy_frac[s] > rep->busy_frac[second]))
            second = s;
    rep->bottleneck = best;
    char rate[64];
    if (best == TREX_STAGE_READ)
        snprintf(rate, sizeof rate, "%.2f GB/s", wall > 0 ? rep->bytes_read / wall / 1e9 : 0);
    else
        snprintf(rate, sizeof rate, "%.2f frames/s", wall > 0 ? p->frames_sunk / wall : 0);
    /* Paced (--fps): the sink's blocked time is waiting for frames' due
     * times.  When that is most of the run, no stage limits playback; say
     * so, and which stage would without pacing. */
    double pace = wall > 0 ? rep->st[TREX_STAGE_SINK].blocked / wall : 0;
    rep->paced = p->o->fps > 0 && pace > 0.5;
    if (rep->paced)
        snprintf(rep->verdict, sizeof rep->verdict,
                 "paced: playback runs at the requested %g frames/s (the sink waited for the "
                 "clock %.0f%% of the time); without pacing %s would limit it, %.0f%% busy "
                 "(next: %s %.0f%%) -- %s",
                 p->o->fps, 100 * pace, stage_names[best], 100 * rep->busy_frac[best],
                 stage_names[second], 100 * rep->busy_frac[second], advice[best]);
    else
        snprintf(rep->verdict, sizeof rep->verdict,
                 "%s: %.0f%% busy at %s (next: %s %.0f%%) -- %s", stage_names[best],
                 100 * rep->busy_frac[best], rate, stage_names[second],
                 100 * rep->busy_frac[second], advice[best]);
    const char *rn = trex_reader_notes(p->r);
    snprintf(rep->notes, sizeof rep->notes, "%s%s%s", p->ring_note, p->ring_note[0] && rn[0] ? "; " : "",
             rn);
}

static int setup(struct pipe *p, char *msg, size_t msglen)
{
    const struct trex_geom *g = p->g;
    const struct trex_pipe_opts *o = p->o;
    for (int a = 0; a < 3; a++) {
        p->vol.dims[a] = g->dims[a];
        p->vol.spacing[a] = p->m->spacing[a];
        p->vol.origin[a] = p->m->origin[a];
    }
    uint32_t ncodes = p->m->map.qmax + 1;
    p->values = malloc(sizeof(double) * ncodes);
    p->frame_tab = malloc(p->n * sizeof *p->frame_tab);
    p->base_tab = malloc(p->n * sizeof *p->base_tab);
    p->frame_pos = malloc(p->n * sizeof *p->frame_pos);
    p->pos = malloc(p->n * sizeof *p->pos);
    p->span = calloc(p->n, sizeof *p->span);
    p->frame_busy = calloc(p->n * TREX_STAGES, sizeof *p->frame_busy);
    if (!p->values || !p->frame_tab || !p->base_tab || !p->frame_pos || !p->pos || !p->span || !p->frame_busy)
        goto nomem;
    for (uint32_t q = 0; q < ncodes; q++)
        p->values[q] = trex_qmap_value(&p->m->map, q);
    for (int a = 0; a < 3; a++) {
        if (!(p->planes[a] = malloc(sizeof(double) * (g->nb[a] + 1))))
            goto nomem;
        for (uint32_t i = 0; i <= g->nb[a]; i++) {
            double v = i < g->nb[a] ? (double)i * g->brick[a] : g->dims[a] - 1.0;
            p->planes[a][i] = p->vol.origin[a] + v * p->vol.spacing[a];
        }
    }
    p->ncells = trex_cells_count(g->sdims, g->ghost, p->ncell);
    /* one table per distinct sample distance; positions */
    const struct trex_camera *c0 = &p->frames[0].cam;
    for (size_t i = 0; i < p->n; i++) {
        const struct trex_pipe_frame *f = &p->frames[i];
        if (f->step >= p->m->steps) {
            snprintf(msg, msglen, "frame %zu: step %u is past the store's last step %u", i,
                     f->step, p->m->steps - 1);
            return -EINVAL;
        }
        if (f->cam.width != c0->width || f->cam.height != c0->height) {
            snprintf(msg, msglen, "frame %zu: %ux%u differs from the first frame's %ux%u", i,
                     f->cam.width, f->cam.height, c0->width, c0->height);
            return -EINVAL;
        }
        char why[400];
        if (trex_step_check(&p->vol, f->sample, "sample distance", why, sizeof why) < 0) {
            snprintf(msg, msglen, "frame %zu: %s", i, why);
            return -EINVAL;
        }
        /* the frame's own distance (adaptive: and its ladder) */
        int t = 0, per = o->target_ms > 0 ? LADDER : 1;
        while (t < p->ntabs && p->tabs[t].sample != f->sample)
            t += per;
        if (t == p->ntabs) {
            if (t + per > MAX_TABLES) {
                snprintf(msg, msglen, "too many distinct sample distances (at most %d)",
                         MAX_TABLES / per);
                return -EINVAL;
            }
            for (int k = 0; k < per; k++) {
                double d = f->sample * (k ? pow(2, k / 4.0) : 1), ratio = d / o->unit;
                p->tabs[t + k].sample = d;
                p->ntabs++;
                if (trex_tf_table_build(&p->tabs[t + k].tab, o->tf, p->values, ncodes, ratio) < 0 ||
                    (o->preint &&
                     trex_preint_build(&p->tabs[t + k].pre, o->tf, p->values, ncodes, ratio) < 0))
                    goto nomem;
            }
        }
        p->frame_tab[i] = p->base_tab[i] = t;
        if (i == 0 || f->step != p->frames[i - 1].step) {
            p->pos[p->npos] = (struct posinfo){f->step, i, 0};
            p->npos++;
        }
        p->pos[p->npos - 1].nframes++;
        p->frame_pos[i] = p->npos - 1;
    }
    /* A ring of more steps than the series has positions holds memory for
     * nothing (64 steps of an 8-step store: 1.15 GB): capped, and said. */
    if (p->npos && p->K + 1 > p->npos) {
        unsigned k = p->npos > 1 ? (unsigned)p->npos - 1 : 1;
        if (k < p->K && o->reader.ring_steps) /* asked for, not the default */
            snprintf(p->ring_note, sizeof p->ring_note,
                     "--ring %u capped at %u: playback has only %llu time step position%s",
                     p->K, k, (unsigned long long)p->npos, p->npos == 1 ? "" : "s");
        p->K = k;
        p->nlive_max = p->K + 1;
    }
    /* frame slots and live positions */
    p->slots = calloc(p->F, sizeof *p->slots);
    p->lives = calloc(p->nlive_max, sizeof *p->lives);
    if (!p->slots || !p->lives)
        goto nomem;
    size_t px = (size_t)c0->width * c0->height;
    for (unsigned k = 0; k < p->F; k++) {
        struct fslot *f = &p->slots[k];
        f->index = UINT64_MAX;
        f->fp = malloc(g->nbricks * sizeof *f->fp);
        f->order = malloc(g->nbricks * sizeof *f->order);
        f->tiles = calloc(g->nbricks, sizeof *f->tiles);
        f->tile_mem = calloc(g->nbricks, sizeof *f->tile_mem);
        f->tile_cap = calloc(g->nbricks, sizeof *f->tile_cap);
        f->wave_left = malloc(g->nbricks * sizeof *f->wave_left);
        f->alpha = malloc(px * sizeof(float));
        f->rgb = malloc(px * 3);
        if (!f->fp || !f->order || !f->tiles || !f->tile_mem || !f->tile_cap || !f->wave_left ||
            !f->alpha || !f->rgb || trex_frame_init(&f->img, c0->width, c0->height) < 0)
            goto nomem;
    }
    for (unsigned k = 0; k < p->nlive_max; k++) {
        struct live *lv = &p->lives[k];
        lv->pos = -1;
        lv->state = calloc(g->nbricks, 1);
        lv->views = calloc(g->nbricks, sizeof *lv->views);
        lv->cellmm = calloc(g->nbricks, sizeof *lv->cellmm);
        lv->empty = calloc((size_t)g->nbricks * p->ntabs, sizeof *lv->empty);
        if (!lv->state || !lv->views || !lv->cellmm || !lv->empty)
            goto nomem;
    }
    return 0;
nomem:
    snprintf(msg, msglen, "out of memory");
    return -ENOMEM;
}

static void teardown(struct pipe *p)
{
    for (unsigned k = 0; p->slots && k < p->F; k++) {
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
        free(f->rgb);
        free(f->items);
        trex_frame_free(&f->img);
    }
    for (unsigned k = 0; p->lives && k < p->nlive_max; k++) {
        struct live *lv = &p->lives[k];
        for (uint32_t b = 0; lv->cellmm && b < p->g->nbricks; b++)
            free(lv->cellmm[b]);
        for (size_t b = 0; lv->empty && b < (size_t)p->g->nbricks * p->ntabs; b++)
            free(lv->empty[b]);
        free(lv->state);
        free(lv->views);
        free(lv->cellmm);
        free(lv->empty);
    }
    free(p->slots);
    free(p->lives);
    for (int t = 0; t < p->ntabs; t++) {
        trex_tf_table_free(&p->tabs[t].tab);
        trex_preint_free(&p->tabs[t].pre);
    }
    for (int a = 0; a < 3; a++)
        free(p->planes[a]);
    free(p->values);
    free(p->frame_tab);
    free(p->base_tab);
    free(p->frame_pos);
    free(p->pos);
    free(p->span);
    free(p->frame_busy);
}

int trex_pipe_run(struct trex_store *s, const struct trex_pipe_frame *frames, size_t n,
                  const struct trex_pipe_opts *o, struct trex_pipe_report *rep, char *msg,
                  size_t msglen)
{
    memset(rep, 0, sizeof *rep);
    rep->frames_total = n;
    if (!n) {
        snprintf(msg, msglen, "no frames to play");
        return -EINVAL;
    }
    struct pipe *p = calloc(1, sizeof *p);
    if (!p) {
        snprintf(msg, msglen, "out of memory");
        return -ENOMEM;
    }
    p->s = s;
    p->m = trex_store_manifest(s);
    p->g = trex_store_geom(s);
    p->o = o;
    p->frames = frames;
    p->n = n;
    p->K = o->reader.ring_steps ? o->reader.ring_steps : 2;
    p->F = o->frames ? o->frames : 3;
    p->N = o->threads ? o->threads : 1;
    p->M = o->compositors ? o->compositors : 1;
    if (p->M > frames[0].cam.height)
        p->M = frames[0].cam.height;
    p->nlive_max = p->K + 1;
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->cv, NULL);
    pthread_cond_init(&p->cv_down, NULL);
    pthread_mutex_init(&p->span_mu, NULL);
    int rc = 0;
    struct tacc *tw = NULL;
    struct worker *wk = NULL;
    pthread_t *tid = NULL;
    unsigned nthreads = p->N + p->M + 1, started = 0;
    if (p->g->ghost < 1) {
        snprintf(msg, msglen, "%s: bricks have no ghost voxels; rendering needs --ghost 1 or more",
                 trex_store_brick_path(s, 0));
        rc = -EINVAL;
        goto out;
    }
    if ((rc = setup(p, msg, msglen)) < 0)
        goto out;
    tw = calloc(nthreads, sizeof *tw);
    wk = calloc(nthreads, sizeof *wk);
    tid = calloc(nthreads, sizeof *tid);
    if (!tw || !wk || !tid) {
        snprintf(msg, msglen, "out of memory");
        rc = -ENOMEM;
        goto out;
    }
    struct trex_reader_opts ro = o->reader;
    ro.ring_steps = p->K;
    ro.needed = NULL;
    ro.needed_pos = needed_pos;
    ro.needed_ctx = p;
    ro.on_read = on_read;
    ro.on_read_ctx = p;
    /* the reader's threads get their event buffers before they start */
    p->nreader = p->m->nstripes;
    p->tr = calloc(p->nreader, sizeof *p->tr);
    if (!p->tr) {
        snprintf(msg, msglen, "out of memory");
        rc = -ENOMEM;
        goto out;
    }
    for (unsigned i = 0; i < p->nreader; i++) {
        char name[24];
        snprintf(name, sizeof name, "trex-read-%u", i);
        tacc_start(&p->tr[i], TREX_STAGE_READ, name, o->trace);
    }
    struct trex_err e = {0};
    if ((rc = trex_reader_create(s, &ro, &p->r, &e)) < 0) {
        snprintf(msg, msglen, "%s", e.msg);
        goto out;
    }
    p->t_start = trex_now(); /* playback starts once the ring's memory is there */
    uint32_t *list = malloc(p->npos * sizeof *list);
    if (!list) {
        snprintf(msg, msglen, "out of memory");
        rc = -ENOMEM;
        goto out;
    }
    for (uint64_t q = 0; q < p->npos; q++)
        list[q] = p->pos[q].step;
    rc = trex_reader_schedule_list(p->r, list, p->npos);
    free(list);
    if (rc < 0) {
        snprintf(msg, msglen, "cannot schedule the steps: %s", strerror(-rc));
        goto out;
    }
    for (unsigned i = 0; i < nthreads; i++) {
        char name[24];
        int stage = i < p->N ? TREX_STAGE_RENDER
                             : i < p->N + p->M ? TREX_STAGE_COMPOSITE : TREX_STAGE_SINK;
        unsigned idx = i < p->N ? i : i < p->N + p->M ? i - p->N : 0;
        if (stage == TREX_STAGE_SINK)
            snprintf(name, sizeof name, "trex-sink");
        else
            snprintf(name, sizeof name, "trex-%s-%u",
                     stage == TREX_STAGE_RENDER ? "render" : "comp", idx);
        tacc_start(&tw[i], stage, name, o->trace);
        /* every account starts with playback; until the thread runs, it waits */
        tw[i].mark = p->t_start;
        tw[i].state = T_STARVED;
        wk[i] = (struct worker){p, &tw[i], idx};
        void *(*fn)(void *) = stage == TREX_STAGE_RENDER      ? render_thread
                              : stage == TREX_STAGE_COMPOSITE ? band_thread
                                                              : sink_thread;
        int t = pthread_create(&tid[i], NULL, fn, &wk[i]);
        if (t) {
            pthread_mutex_lock(&p->mu);
            fail(p, -t, "cannot start the pipeline's threads: %s", strerror(t));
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
    for (unsigned i = 0; i < started; i++)
        if (p->t_end > tw[i].mark)
            tw[i].acc[tw[i].state] += p->t_end - tw[i].mark;
    make_report(p, rep, tw);
    /* the reader's threads may still be finishing reads (after a stop):
     * join them before their event buffers move into the trace */
    trex_reader_destroy(p->r);
    p->r = NULL;
    if (p->err) {
        rc = p->err;
        snprintf(msg, msglen, "%s", p->msg);
    } else if (p->interrupted) {
        rc = -EINTR;
        snprintf(msg, msglen, "interrupted after %llu of %zu frames",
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

void trex_pipe_report_free(struct trex_pipe_report *rep)
{
    if (!rep || !rep->trace)
        return;
    for (size_t i = 0; i < rep->trace->n; i++)
        free(rep->trace->threads[i].ev);
    free(rep->trace->threads);
    free(rep->trace);
    rep->trace = NULL;
}

int trex_pipe_write_trace(const struct trex_pipe_report *rep, FILE *f)
{
    const struct trex_pipe_trace *tr = rep->trace;
    if (!tr)
        return -EINVAL;
    fprintf(f, "{\"displayTimeUnit\":\"ms\",\"traceEvents\":[\n");
    fprintf(f, "{\"ph\":\"M\",\"pid\":1,\"name\":\"process_name\",\"args\":{\"name\":\"trex play\"}}");
    for (size_t i = 0; i < tr->n; i++) {
        const struct tacc *t = &tr->threads[i];
        fprintf(f, ",\n{\"ph\":\"M\",\"pid\":1,\"tid\":%zu,\"name\":\"thread_name\",\"args\":{\"name\":\"%s\"}}",
                i + 1, t->name);
        fprintf(f, ",\n{\"ph\":\"M\",\"pid\":1,\"tid\":%zu,\"name\":\"thread_sort_index\",\"args\":{\"sort_index\":%zu}}",
                i + 1, i);
    }
    for (size_t i = 0; i < tr->n; i++) {
        const struct tacc *t = &tr->threads[i];
        for (size_t k = 0; k < t->nev; k++) {
            const struct tev *e = &t->ev[k];
            const char *what = ev_names[e->kind];
            double ts = (e->t0 - tr->t0) * 1e6, dur = (e->t1 - e->t0) * 1e6;
            if (e->kind == EV_LATE)
                fprintf(f, ",\n{\"ph\":\"i\",\"s\":\"t\",\"pid\":1,\"tid\":%zu,\"name\":\"late\",\"ts\":%.3f,"
                           "\"args\":{\"frame\":%u,\"step\":%u}}",
                        i + 1, ts, e->frame, e->step);
            else if (e->kind == EV_READ || e->kind == EV_PREP || e->kind == EV_RENDER)
                fprintf(f, ",\n{\"ph\":\"X\",\"pid\":1,\"tid\":%zu,\"name\":\"%s b%u\",\"ts\":%.3f,"
                           "\"dur\":%.3f,\"args\":{\"%s\":%u,\"step\":%u,\"brick\":%u}}",
                        i + 1, what, e->brick, ts, dur, e->kind == EV_READ ? "position" : "frame",
                        e->frame, e->step, e->brick);
            else
                fprintf(f, ",\n{\"ph\":\"X\",\"pid\":1,\"tid\":%zu,\"name\":\"%s f%u\",\"ts\":%.3f,"
                           "\"dur\":%.3f,\"args\":{\"frame\":%u,\"step\":%u}}",
                        i + 1, what, e->frame, ts, dur, e->frame, e->step);
        }
    }
    fprintf(f, "\n]}\n");
    return ferror(f) ? -EIO : 0;
}
