/* Internals of the pipeline shared by its files (see pipeline.c for the
 * threads and their ordering): the per-thread time accounts, the state of
 * a run, and the functions one file calls in another.
 *   pipeline.c  set-up, the run (threads, the watcher), tear-down
 *   plan.c      what each frame needs: tables, bricks, row items
 *   stages.c    the render, composite, network and sink threads
 *   adaptive.c  the classification tables and the adaptive sample ladder
 *   report.c    the report and the bottleneck verdict
 *   trace.c     the Perfetto trace */
#ifndef TREX_PIPELINE_PRIV_H
#define TREX_PIPELINE_PRIV_H

#include "trex_pipeline.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define ROWS_PER_ITEM 8
#define MAX_TABLES 20
#define LADDER 16            /* adaptive: 2^(k/4) x the frame's distance, k < LADDER */

static inline void sleep_s(double s)
{
    if (s <= 0)
        return;
    struct timespec ts = {(time_t)s, (long)((s - floor(s)) * 1e9)};
    while (nanosleep(&ts, &ts) < 0 && errno == EINTR) {
    }
}
/* ---- time accounting and trace events (each owned by one thread) ------ */


struct tev {
    double t0, t1;
    uint32_t kind, frame, brick, step;
};

enum { EV_READ, EV_PREP, EV_RENDER, EV_COMPOSITE, EV_NETWORK, EV_SINK, EV_LATE };

struct tacc {
    char name[24];
    int stage;
    struct trex_acct acct;
    struct tev *ev;
    size_t nev, cap;
    int trace;
};

static inline void tacc_start(struct tacc *t, int stage, const char *name, int trace)
{
    memset(t, 0, sizeof *t);
    snprintf(t->name, sizeof t->name, "%s", name);
    t->stage = stage;
    t->trace = trace;
    trex_acct_start(&t->acct, trex_now(), TREX_BUSY);
}

static inline double tacc_set(struct tacc *t, int state) { return trex_acct_set(&t->acct, state); }

static inline void tacc_event(struct tacc *t, int kind, double t0, double t1, uint32_t frame,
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
enum { S_FREE, S_RENDER, S_RENDERED, S_COMPOSITED, S_EXCHANGED };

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
    void **rstate;            /* per brick: the renderer's prepared state (reused) */
    uint8_t **codes8;         /* per brick, with requant8: its 8-bit codes */
    uint32_t *porder;         /* the bricks in the order its first frame draws them */
    uint32_t *prank;          /* brick -> its place in porder */
    uint32_t next_prep;       /* bricks before this place of porder are taken */
    uint64_t frames_left;     /* frames not yet through the render stage */
    char why[320];            /* the first failure */
    int32_t failed_brick;
    uint32_t *nprep;          /* NUMA: per node, its bricks before this place are taken */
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
    size_t *ncur;             /* NUMA: per node, its items below this are taken */
    uint32_t *wave_left;      /* per wave (a visible brick, front to back) */
    uint32_t nwaves, cur_wave;
    struct trex_tile *tiles;
    float **tile_mem;
    size_t *tile_cap;
    float *alpha;
    float *gdepth, *grgba;       /* embedded geometry: per pixel depth and colour */
    struct trex_frame img;
    uint8_t *rgb;
    unsigned bands_done;
    double busy[TREX_STAGES]; /* thread-seconds spent on this frame */
    int damaged;
    char why[320];
    uint64_t samples;
    uint32_t rendered, transparent, offscreen, clipped;
};

/* Are frame f's bricks drawn one after another, front to back (or for a
 * projection, the most promising first), each told what those before
 * found (early termination; a projection's running extreme)? */
static inline int pl_in_waves(const struct fslot *f)
{
    return f->rp.alpha_in || f->rp.extreme_in;
}

struct pipe {
    struct trex_store *s;
    const struct trex_manifest *m;
    const struct trex_geom *g;
    const struct trex_pipe_opts *o;
    struct trex_pipe_knobs kn;    /* o->knobs, or none */
    const struct trex_renderer_ops *ops;
    void *rctx;               /* the renderer's, from ops->create */
    struct trex_qmap map8;    /* requant8: the 8-bit map the bricks are drawn with */
    uint32_t vbytes;          /* bytes per code as drawn (1 with requant8) */
    const struct trex_pipe_frame *frames;
    struct trex_camera *gcam;       /* each frame's camera in the grid frame */
    size_t n;
    struct trex_volume vol;
    double *values;
    double *planes[3];
    uint32_t *rorder;         /* pl_needed's scratch (under the reader's lock) */
    int ahead;                /* a frame is rendered: the reader reads ahead, and
                                 frames of other positions are admitted (under mu) */
    struct table tabs[MAX_TABLES];
    int ntabs;
    struct trex_clip vclip;   /* o->clip in voxel coordinates */
    struct trex_tf_table clip_tab; /* the cut face's classification (o->clip_tf) */
    enum trex_op op;          /* how tiles combine: OVER, or a projection's */
    struct trex_quality q;    /* o->q, its light in the grid frame */
    double dvalue;            /* the drawn map's value per code (its slope) */
    struct trex_tf_table proj_tab; /* a projection's classification (opacity as given) */
    uint64_t clipped;         /* bricks left out by clipping, over the frames */
    int *frame_tab;           /* per frame (adaptive: chosen at admission) */
    int *base_tab;            /* per frame: the table of its own sample distance */
    int level;                /* adaptive: the current rung */
    double last_ms;           /* adaptive: the last rendered frame's render ms */
    int last_level, have_last;
    uint64_t *frame_pos;      /* per frame: its position (index into pos) */
    struct posinfo *pos;
    uint64_t npos;
    uint64_t pos_base;        /* the reader's position of pos[0] */
    double (*span)[2];        /* per position: first take, last arrival */
    pthread_mutex_t span_mu;
    struct trex_reader *r;
    unsigned ring_steps;      /* the reader holds ring_steps + 1 positions */
    unsigned nslots;          /* frame slots: frames in flight */
    unsigned nbands;          /* composite (band) threads */
    unsigned nworkers;        /* render workers */
    unsigned nnet;            /* network threads: 1 with an exchange, else 0 */
    unsigned nnodes;          /* NUMA nodes used (1: none) */
    int node_ids[TREX_PIPE_MAX_NODES];
    int *node_of;             /* per brick: its node's index, or -1 (not this run's) */
    struct trex_pipe_node_report nst[TREX_PIPE_MAX_NODES]; /* bytes under span_mu; the rest under mu */
    uint64_t pages_checked, pages_misplaced;
    uint64_t net_sent, net_received;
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
    char render_note[384];    /* the renderer asked for could not run here */
    uint64_t empty;           /* frames that showed nothing (the sink's) */
    char empty_why[400];      /* the first one's reason */
    uint32_t rows_per_item;   /* rows of a footprint per render item (the renderer's) */
    char msg[512];
    struct tacc *tw;          /* N render workers, M band threads, the network
                                 thread (with an exchange), the sink */
    struct tacc *tr;          /* the reader's threads (events only) */
    unsigned nreader;
    uint64_t late, dropped, damaged, samples;
    double t_begin;           /* trex_pipe_run called */
    double t_start, t_first_sink, t_end;
    double t_first_done;      /* the first frame handed on (the sink returned) */
    double *frame_busy;       /* per frame x stage: busy thread-seconds */
};

struct worker {
    struct pipe *p;
    struct tacc *me;
    unsigned idx;
};

/* Brick b's node index (0 without NUMA, or for a brick of no node). */
static inline unsigned pl_node(const struct pipe *p, uint32_t b)
{
    return p->nnodes > 1 && p->node_of[b] > 0 ? (unsigned)p->node_of[b] : 0;
}


/* requant8: the 8-bit code of store code q (codes above the store's bit
 * depth saturate, as everywhere). */
static inline uint8_t pl_code8(uint32_t q, uint32_t qmax)
{
    return (uint8_t)lrint((q < qmax ? q : qmax) * (255.0 / qmax));
}

/* The first error wins and stops everything (under mu). */
void pl_fail(struct pipe *p, int err, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* plan.c: the reader's callbacks, and a frame's plan at admission */
void pl_needed(void *ctx, uint64_t pos, uint32_t step, uint8_t *mask, uint32_t *rank);
int pl_draw_order(const struct pipe *p, uint64_t i, uint32_t *order);
/* Frame i's drawing rank: rank[b] is brick b's place in the order its
 * items draw the bricks (0 first); order receives pl_draw_order's (its
 * scratch).  Out of memory: brick order. */
void pl_draw_rank(const struct pipe *p, uint64_t i, uint32_t *order, uint32_t *rank);
int pl_brick_node(void *ctx, uint32_t brick);
void pl_on_read(void *ctx, unsigned stripe, uint64_t pos, uint32_t step, uint32_t brick,
                double t0, double t1, int ok);
int pl_plan_frame(struct pipe *p, struct fslot *f, uint64_t i);
/* stages.c: the threads (arg: a struct worker) */
void *pl_render_thread(void *arg);
void *pl_band_thread(void *arg);
void *pl_net_thread(void *arg);
void *pl_sink_thread(void *arg);
/* adaptive.c: the tables of a sample distance (its ladder when adaptive;
 * the index of the first, or -errno), the rung frame i takes at admission
 * (under mu), and a rendered frame's time (under mu) */
int pl_tables_for(struct pipe *p, double sample, uint32_t ncodes, struct trex_err *e);
int pl_adapt_choose(struct pipe *p, uint64_t i);
void pl_adapt_rendered(struct pipe *p, const struct fslot *f);
/* report.c */
void pl_make_report(struct pipe *p, struct trex_pipe_report *rep, const struct tacc *tw);

#endif
