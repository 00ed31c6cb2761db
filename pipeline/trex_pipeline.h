/* trex pipeline: time-varying playback in four overlapped stages, as in
 * the original TRex -- read (the striped reader's threads), render (a pool
 * of workers taking brick tasks), composite (band threads) and sink (one
 * thread handing finished frames, in order, to a callback) -- connected by
 * a bounded set of frame slots, each stage working on a different frame at
 * the same time.  Every stage thread accounts its time as busy, starved
 * (waiting for input) or blocked (waiting for room downstream), and the
 * report names the stage with the highest busy fraction.
 *
 * Memory: the reader's K+1 steps plus `frames` frame slots (each a float
 * frame, its 8-bit RGB copy and the bricks' partial images). */
#ifndef TREX_PIPELINE_H
#define TREX_PIPELINE_H

#include "trex_composite.h"
#include "trex_io.h"
#include "trex_render.h"
#include "trex_renderer.h"

#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The network stage runs only with an exchange (across MPI ranks). */
enum trex_stage { TREX_STAGE_READ, TREX_STAGE_RENDER, TREX_STAGE_COMPOSITE, TREX_STAGE_NETWORK,
                  TREX_STAGE_SINK, TREX_STAGES };
const char *trex_stage_name(int stage);

/* One frame: a time step seen through a camera at a sample distance. */
struct trex_pipe_frame {
    uint32_t step;
    struct trex_camera cam;    /* trex_camera_init'ed; every frame the same size */
    double sample;             /* world distance between samples */
    int refined;               /* the previous frame's view again, at full quality */
};

/* What the sink is handed, frame by frame, in order. */
struct trex_pipe_out {
    uint64_t index;            /* position in the frame list */
    const struct trex_pipe_frame *frame;
    double sample;             /* the sample distance it was rendered with */
    double render_ms;          /* its render-stage time (busy thread-seconds / threads) */
    double composite_ms;       /* its composite-stage time (busy thread-seconds / threads) */
    const struct trex_frame *img;  /* premultiplied float RGBA */
    const uint8_t *rgb;        /* 8-bit RGB over opts.bg, row 0 at the top */
    int damaged;               /* a brick failed and was left out (keep_going) */
    const char *why;           /* what failed, when damaged */
    uint32_t rendered, transparent, offscreen, clipped;
    uint64_t samples;
    uint64_t bytes_read;       /* by the reader so far (for progress) */
};
/* 0, or -errno with a message: playback stops with that error. */
typedef int (*trex_pipe_sink_fn)(void *ctx, const struct trex_pipe_out *o, struct trex_err *e);

/* A frame at the network stage, between the composite stage and the sink,
 * in its own thread (frame n's exchange overlaps frame n+1's render): the
 * caller's exchange (compositing across MPI ranks) combines img with other
 * processes' frames.  img is as composited from this run's bricks, before
 * it is finished: a projection's values not yet classified, the embedded
 * surfaces not yet under it (their rays stopped at them all the same), so
 * that the frames combine as tiles do.  It says what it did: bytes sent
 * and received, and the seconds of its call spent waiting for others
 * (counted blocked, not busy). */
struct trex_pipe_exchange {
    uint64_t index;
    const struct trex_pipe_frame *frame;
    struct trex_frame *img;    /* premultiplied float RGBA, in and out */
    enum trex_op op;           /* how frames combine: OVER, or the projection's */
    uint64_t bytes_sent, bytes_received; /* out */
    double waited;             /* out */
};
/* > 0: img now holds the whole picture, which is finished and handed to
 * the sink; 0: nothing to show here (img undefined; the sink is handed
 * it as is); -errno with a message: playback stops with that error. */
typedef int (*trex_pipe_exchange_fn)(void *ctx, struct trex_pipe_exchange *x,
                                     struct trex_err *e);

/* Knobs that change what a run measures, not what it shows: for tests and
 * benchmarks only. */
struct trex_pipe_knobs {
    double slow_ms[TREX_STAGES]; /* each stage sleeps this long per frame */
    int read_only;             /* the read stage alone: bricks are acquired and
                                  released, nothing is rendered, composited or
                                  handed to the sink */
    int reread;                /* every frame is a read position of its own, even
                                  where the frame before shows the same step: each
                                  frame reads and prepares its bricks again */
    int check_nodes;           /* NUMA: ask the kernel where each brick's slot memory
                                  is (move_pages), counted in the report */
};

struct trex_pipe_opts {
    unsigned threads;          /* render workers (0: 1) */
    unsigned compositors;      /* composite band threads (0: 1) */
    unsigned frames;           /* frame slots (frames in flight; 0: 3) */
    struct trex_reader_opts reader; /* needed and on_read are the pipeline's */
    const struct trex_tf *tf;
    double unit;               /* opacity unit distance (world) */
    struct trex_quality q;     /* trex_quality_default, then as asked */
    const struct trex_renderer_ops *renderer; /* NULL: the first of trex_renderers */
    int requant8;              /* draw 8-bit codes requantized from a 12/16-bit store's
                                  (what an 8-bit store would give; accuracy's sweep) */
    float bg[3];               /* the background the RGB frames are composited over */
    struct trex_clip clip;     /* clip planes, world coordinates (n 0: none) */
    const struct trex_tf *clip_tf; /* the cut face's classification (NULL: no face) */
    /* embedded opaque geometry (world coordinates): drawn per frame, the
     * volume composited over it, each ray stopped at it */
    const struct trex_mesh *meshes;
    unsigned nmeshes;
    /* NULL: every brick; else per brick, non-zero for those this run
     * reads and draws (a rank's region, trex_decomp): the others are left
     * out as if off-screen, uncounted */
    const uint8_t *bricks;
    trex_pipe_exchange_fn exchange; /* NULL: no network stage */
    void *exchange_ctx;
    trex_pipe_sink_fn sink;
    void *sink_ctx;
    double fps;                /* > 0: hand frames to the sink no faster than this */
    int drop;                  /* with fps: frames later than one period are not handed */
    int keep_going;            /* a failed brick marks its frame instead of stopping */
    int (*should_stop)(void *ctx); /* polled; non-zero: stop soon (SIGINT) */
    void *stop_ctx;
    int trace;                 /* record a trace of every task */
    /* > 0: adaptive sample distance.  Each frame entering the render stage
     * takes the sample distance that would have made the last rendered
     * frame take this long in the render stage (busy thread-seconds /
     * threads), from a ladder of 2^(k/4) times the frame's own distance,
     * k = 0..15, moving at most 2 rungs per frame and never finer than the
     * frame's own distance. */
    double target_ms;
    const struct trex_pipe_knobs *knobs; /* tests and benchmarks; NULL: none */
    /* NUMA: 0 uses every memory node with CPUs -- the bricks split among
     * them as among ranks (trex_decomp_nodes, balanced by drawing cost),
     * each brick's slot memory on its node, the render workers pinned
     * round-robin to the nodes, each taking its node's bricks first
     * (stealing when it has none, counted); 1: one node, nothing pinned */
    unsigned numa_nodes;
    /* per brick, what drawing it costs over these frames (trex_pipe_brick_work,
     * + 1 each) when the caller has it already (the ranks' regions); NULL:
     * computed here, where NUMA needs it */
    const uint64_t *brick_work;
};

#define TREX_PIPE_MAX_NODES 16
/* Per memory node (NUMA), in the report. */
struct trex_pipe_node_report {
    int node;                        /* its number */
    unsigned workers;                /* render workers pinned to it */
    uint64_t bytes_read;             /* of its bricks */
    uint64_t bricks_local, bricks_remote; /* its bricks prepared by its own workers, or others' */
    uint64_t rows_local, rows_remote;     /* its row tasks likewise */
};

struct trex_pipe_stage_report {
    unsigned threads;
    double busy, starved, blocked;   /* seconds, summed over the stage's threads */
    double ms_median, ms_p95;        /* per frame: busy thread-seconds / threads */
    uint64_t frames;                 /* frames (read: list positions) it finished */
};

struct trex_pipe_trace;

struct trex_pipe_report {
    struct trex_pipe_stage_report st[TREX_STAGES];
    double busy_frac[TREX_STAGES];   /* busy / (threads * wall) */
    int bottleneck;                  /* the stage with the highest busy fraction */
    char verdict[480];               /* one line: which, by how much, what would move it */
    int paced;                       /* --fps held playback back: the sink waited on the
                                        clock most of the run (the verdict says so, and
                                        names the stage that would limit it unpaced) */
    uint64_t frames_total, frames_done, frames_late, frames_dropped, frames_damaged;
    uint64_t bytes_read, samples;
    uint64_t bricks_read;            /* bricks the reader read ... */
    uint64_t bricks_skipped;         /* ... and left unread: no frame of their step needed them */
    uint64_t bricks_clipped;         /* bricks clipping left out, summed over the frames */
    uint64_t net_sent, net_received; /* the exchange's bytes, over the frames */
    unsigned nnodes;                 /* memory nodes used (1: no NUMA placement) */
    struct trex_pipe_node_report node[TREX_PIPE_MAX_NODES];
    uint64_t pages_checked, pages_misplaced; /* knobs.check_nodes: slot memory pages
                                                asked about, and not on their brick's node */
    double wall;                     /* seconds from start to the last frame */
    double startup_s;                /* trex_pipe_run's set-up before playback starts
                                        (tables, the reader and its threads) */
    double first_frame_s;            /* from trex_pipe_run's call until the first
                                        frame was handed on (0: none was) */
    unsigned ring_steps;
    char notes[1024];                /* the renderer's and the reader's fallbacks, once each */
    uint64_t frames_empty;           /* frames that show nothing ... */
    char empty_why[400];             /* ... and why the first one does ("" if none) */
    char renderer[32];               /* the renderer that drew */
    struct trex_renderer_counters rcount;
    int interrupted;
    struct trex_pipe_trace *trace;
};

/* Plays the frames.  0 when all were handed to the sink (or dropped);
 * -EINTR when should_stop stopped it (the report says what was done);
 * else -errno with a one-line message naming the file, step and brick.
 * The report is filled in every case; free it with trex_pipe_report_free. */
int trex_pipe_run(struct trex_store *s, const struct trex_pipe_frame *frames, size_t n,
                  const struct trex_pipe_opts *o, struct trex_pipe_report *rep, struct trex_err *e);
void trex_pipe_report_free(struct trex_pipe_report *rep);

/* A run across ranks, from each rank's report: every stage's busy
 * fraction and time per frame as min, median and max over the ranks, the
 * bytes each moved, and the verdict naming the rank and stage that limit
 * playback -- an imbalance when that stage's median over the ranks is far
 * below it ("render on rank 3: 95% busy, ranks' median 40%: imbalance"). */
struct trex_ranks_stat {
    double min, median, max;
    int max_rank;                    /* the rank with the max */
};
struct trex_ranks_report {
    unsigned n;
    struct trex_ranks_stat busy[TREX_STAGES];  /* busy fraction */
    struct trex_ranks_stat ms[TREX_STAGES];    /* ms per frame, median over frames */
    struct trex_ranks_stat bytes_read, bricks_read;
    struct trex_ranks_stat sent_per_frame, received_per_frame; /* bytes */
    int limit_rank, limit_stage;     /* the busiest stage of any rank */
    int imbalance;                   /* it is busy >= 50% and >= 1.5x its ranks' median */
    char verdict[480];
};
void trex_pipe_report_ranks(const struct trex_pipe_report *per_rank, unsigned n,
                            struct trex_ranks_report *out);
/* Why a frame shows nothing, into why (cap bytes): no brick drawn because
 * every brick is transparent under the transfer function, or the clip
 * planes remove those that are not, or they lie outside the view; or the
 * bricks drawn left every pixel transparent.  0 when the frame shows
 * something (why untouched). */
int trex_pipe_empty_why(uint32_t rendered, uint32_t transparent, uint32_t offscreen,
                        uint32_t clipped, const struct trex_frame *img, char *why, size_t cap);
/* The world box (lo, hi) of the bricks of `steps` that `tf` does not make
 * transparent (missing voxels are no data) and the clip planes (world,
 * NULL: none) do not remove, and how many there are, from the store's
 * index alone; none: the whole volume's box, *nvisible 0. */
/* The same set as a mask: shown[b] = 1 for those bricks (nbricks
 * entries), *nshown of them. */
int trex_pipe_visible_bricks(struct trex_store *s, const struct trex_tf *tf,
                             const struct trex_clip *clip, const uint32_t *steps, size_t nsteps,
                             uint8_t *shown, uint32_t *nshown, struct trex_err *e);
/* What drawing each brick costs over the frames, as the options o would
 * draw them (their transfer function, blend mode and clip planes): the
 * pixels of its footprint summed over the frames that draw it (neither
 * transparent, clipped away nor off-screen; at most 256 of the frames,
 * evenly spread), per brick into work (nbricks entries).  The ranks'
 * regions are balanced by it.  0, or -errno with e. */
int trex_pipe_brick_work(struct trex_store *s, const struct trex_pipe_frame *frames, size_t n,
                         const struct trex_pipe_opts *o, uint64_t *work, struct trex_err *e);
int trex_pipe_visible_box(struct trex_store *s, const struct trex_tf *tf,
                          const struct trex_clip *clip, const uint32_t *steps, size_t nsteps,
                          double lo[3], double hi[3], uint32_t *nvisible,
                          struct trex_err *e);
/* ---- regions across ranks ---------------------------------------------- */
/* The brick grid cut into convex regions along brick boundaries, one per
 * rank, as a tree whose level l (from the leaves) cuts each node's box of
 * bricks into k[l] slabs along its longest axis, balanced by weight (per
 * brick; NULL: one each).  Rank numbers are the leaves' mixed-radix
 * places, rank = d_0 + k_0 (d_1 + ...), as the MPI compositor's radix-k
 * rounds group them (composite/trex_composite_mpi.h). */
#define TREX_DECOMP_MAX_LEVELS 32
#define TREX_DECOMP_MAX_K 64
struct trex_decomp_node {
    uint32_t lo[3], hi[3];               /* bricks */
    uint32_t base;                       /* its first rank */
    unsigned k;                          /* 0: a leaf */
    int axis;
    uint32_t cut[TREX_DECOMP_MAX_K + 1]; /* slab j is [cut[j], cut[j + 1]) */
    uint32_t child[TREX_DECOMP_MAX_K];
};
struct trex_decomp {
    unsigned nranks, nlevels, k[TREX_DECOMP_MAX_LEVELS];
    uint32_t (*box)[6];                  /* per rank: bricks lo[3], hi[3] (maybe empty) */
    uint32_t *rank_of;                   /* per brick */
    struct trex_decomp_node *node;       /* node[0] the root */
    size_t nnode;
};
int trex_decomp_build(const struct trex_geom *g, unsigned nranks, const unsigned *k,
                      unsigned nlevels, const uint64_t *weight, struct trex_decomp *d,
                      struct trex_err *e);
void trex_decomp_free(struct trex_decomp *d);
/* The bricks of mask (NULL: all) among nnodes memory nodes, as ranks are:
 * their bounding box cut into nnodes slabs along its longest axis,
 * balanced by weight (NULL: one each).  node_of[b]: 0..nnodes-1, or -1
 * for a brick outside the mask.  0, or -errno with e. */
int trex_decomp_nodes(const struct trex_geom *g, const uint8_t *mask, const uint64_t *weight,
                      unsigned nnodes, int *node_of, struct trex_err *e);
/* The ranks back to front for a (world) camera of the store: order[0] the
 * farthest region.  Every node's slabs far to near, the slab holding the
 * eye last: a visibility order of convex regions, correct for an eye
 * anywhere, and the tree's recursion the compositor needs. */
int trex_decomp_order(const struct trex_decomp *d, struct trex_store *s,
                      const struct trex_camera *cam, int *order, struct trex_err *e);

/* 0 if the store can be drawn (its bricks have ghost voxels), else
 * -EINVAL and a message naming it. */
int trex_pipe_check_store(struct trex_store *s, struct trex_err *e);
/* A Chrome trace-event JSON file (opens in Perfetto and chrome://tracing):
 * one track per thread, one slice per task.  -EINVAL if no trace was
 * recorded, -EIO if writing failed. */
int trex_pipe_write_trace(const struct trex_pipe_report *rep, FILE *f);
/* Its parts, for a trace of several processes (one per rank): the
 * opening, one process's tracks (pid, named `name`, times from `origin`
 * on trex_now()'s clock; origin < 0: the run's start; processes one after
 * another are separated by ",\n"), the end. */
void trex_pipe_trace_open(FILE *f);
int trex_pipe_trace_process(const struct trex_pipe_report *rep, FILE *f, int pid,
                            const char *name, double origin);
int trex_pipe_trace_close(FILE *f);

/* ---- frame lists ------------------------------------------------------------ */
/* A camera keyframe of a camera path. */
struct trex_camera_key {
    double eye[3], at[3], up[3];
};
/* What to play: steps, repeats, a camera motion, refinement. */
struct trex_frames_spec {
    const uint32_t *steps;     /* the steps in order */
    uint64_t nsteps;
    uint32_t loop;             /* the list this many times (0: once) */
    int reverse;               /* the same steps, last first */
    struct trex_camera cam;    /* the view (trex_camera_init'ed) */
    double sample;             /* the sample distance */
    double orbit;              /* != 0: frame i turned i * orbit degrees about the up
                                  axis through cam.at */
    const struct trex_camera_key *keys; /* else a camera path, or NULL: interpolated */
    size_t nkeys;              /* linearly over the frames, first key to last */
    double interactive;        /* > 0: progressive refinement -- frames whose view moves
                                  take this sample distance, and where the camera
                                  stops, the same view follows at `sample` (refined) */
};
/* The frame list (at most TREX_MAX_FRAMES frames, malloc'ed into *out).
 * 0, or -EINVAL / -E2BIG / -ENOMEM with a message naming the frame. */
#define TREX_MAX_FRAMES 1000000
int trex_frames_build(const struct trex_frames_spec *sp, struct trex_pipe_frame **out,
                      uint64_t *n, struct trex_err *e);

/* Views drawn one after another, each 1 + repeat times in a row, one
 * frame in flight, in one trex_pipe_run (the frame path of `trex render`
 * and `trex accuracy`): the first frame of a step reads its bricks, the
 * others draw them from memory (or read them again with knobs->reread).
 * out[v] (nviews entries) is view v's: img a copy of its last frame. */
struct trex_pipe_still {
    struct trex_frame img;     /* trex_frame_free it */
    uint32_t rendered, transparent, offscreen, clipped; /* bricks of the frame */
    uint64_t samples;          /* of the last frame */
    uint64_t bytes_read;       /* by the reader, until the view's last frame */
    /* per frame of the view, 1 + repeat entries (malloc'ed;
     * trex_pipe_still_free): wall time from the frame before (for the
     * first frame of the first view, from the call, reading included), and
     * its render and composite time */
    double *wall_ms, *render_ms, *composite_ms;
    unsigned repeat;
    char notes[1024];          /* the run's (trex_pipe_report.notes), in the first view's */
    char empty_why[400];       /* the run's first empty frame (trex_pipe_report), or "" */
    char renderer[32];         /* the renderer that drew */
    struct trex_renderer_counters rcount; /* the run's, in the first view's */
};
int trex_pipe_still(struct trex_store *s, const struct trex_pipe_frame *views, size_t nviews,
                    unsigned repeat, const struct trex_pipe_opts *o, struct trex_pipe_still *out,
                    struct trex_err *e);
void trex_pipe_still_free(struct trex_pipe_still *st);

/* The float64 reference of step `step` (trex_render_reference over the
 * whole step, gathered from its bricks) as the options o would draw it:
 * their transfer function, opacity unit, blend mode, clip planes and cut
 * face, rows on o->threads threads (the rest of o is not read).  out is
 * cam->width * cam->height * 4 premultiplied RGBA doubles.  The sample
 * distance is sample / substeps. */
int trex_pipe_reference(struct trex_store *s, uint32_t step, const struct trex_camera *cam,
                        const struct trex_pipe_opts *o, double sample, unsigned substeps,
                        const atomic_int *cancel, double *out, struct trex_err *e);

#ifdef __cplusplus
}
#endif
#endif
