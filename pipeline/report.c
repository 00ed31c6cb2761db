/* The report of a run: per-stage times, the bottleneck and its verdict. */
#include "pipeline_priv.h"

static const char *const stage_names[TREX_STAGES] = {"read", "render", "composite", "network",
                                                      "sink"};

const char *trex_stage_name(int stage)
{
    return stage >= 0 && stage < TREX_STAGES ? stage_names[stage] : "?";
}

/* ---- setup, run, report ------------------------------------------------------------ */

static void med_p95(double *v, size_t n, double *med, double *p95)
{
    *med = *p95 = 0;
    if (!n)
        return;
    *med = trex_median(v, n); /* sorts v */
    *p95 = trex_percentile_sorted(v, n, 95);
}

static const char *const advice[TREX_STAGES] = {
    ("I/O bound; more stripes, a faster disk, or fewer bytes per step (a tighter transfer "
     "function leaves more bricks unread)"),
    "compute bound; more --threads, a larger --step, or a lower --ert",
    "composite bound; more --compositors or a smaller --size",
    ("network bound; compositing across the ranks: a faster interconnect, fewer ranks, or a "
     "smaller --size"),
    "output bound; writing frames (PNG encoding, the disk under -o, or the pipe)"};

void pl_make_report(struct pipe *p, struct trex_pipe_report *rep, const struct tacc *tw)
{
    double wall = p->t_end > p->t_start ? p->t_end - p->t_start : 0;
    rep->wall = wall;
    rep->startup_s = p->t_start > p->t_begin && p->t_begin > 0 ? p->t_start - p->t_begin : 0;
    rep->first_frame_s = p->t_first_done > 0 ? p->t_first_done - p->t_begin : 0;
    rep->frames_done = p->frames_sunk - p->dropped;
    rep->frames_late = p->late;
    rep->frames_dropped = p->dropped;
    rep->frames_damaged = p->damaged;
    rep->frames_empty = p->empty;
    snprintf(rep->empty_why, sizeof rep->empty_why, "%s", p->empty_why);
    rep->samples = p->samples;
    rep->ring_steps = p->ring_steps;
    rep->interrupted = p->interrupted;
    unsigned nthr[TREX_STAGES] = {p->nreader, p->nworkers, p->nbands, p->nnet, 1};
    for (int s = 0; s < TREX_STAGES; s++)
        rep->st[s].threads = nthr[s];
    for (unsigned i = 0; i < p->nreader; i++) {
        struct trex_reader_times t;
        trex_reader_thread_times(p->r, i, p->t_end, &t);
        rep->st[TREX_STAGE_READ].busy += t.busy;
        rep->st[TREX_STAGE_READ].starved += t.starved;
        rep->st[TREX_STAGE_READ].blocked += t.blocked;
    }
    for (unsigned i = 0; i < p->nworkers + p->nbands + p->nnet + 1; i++) {
        struct trex_pipe_stage_report *sr = &rep->st[tw[i].stage];
        sr->busy += tw[i].acct.sec[TREX_BUSY];
        sr->starved += tw[i].acct.sec[TREX_STARVED];
        sr->blocked += tw[i].acct.sec[TREX_BLOCKED];
    }
    struct trex_reader_stats rs;
    trex_reader_stats(p->r, &rs);
    rep->bytes_read = rs.bytes;
    rep->bricks_read = rs.bricks;
    rep->bricks_skipped = rs.skipped;
    rep->bricks_clipped = p->clipped;
    rep->nnodes = p->nnodes;
    pthread_mutex_lock(&p->span_mu); /* (bytes_read: the reader's threads) */
    memcpy(rep->node, p->nst, sizeof rep->node);
    pthread_mutex_unlock(&p->span_mu);
    rep->pages_checked = p->pages_checked;
    rep->pages_misplaced = p->pages_misplaced;
    rep->net_sent = p->net_sent;
    rep->net_received = p->net_received;
    /* per frame */
    size_t nf = p->frames_sunk, cap = nf > p->npos ? nf : p->npos;
    double *v = malloc((cap ? cap : 1) * sizeof *v);
    if (v) {
        for (int s = TREX_STAGE_RENDER; s < TREX_STAGES; s++) {
            for (size_t i = 0; i < nf; i++)
                v[i] = nthr[s] ? p->frame_busy[i * TREX_STAGES + s] / nthr[s] * 1e3 : 0;
            med_p95(v, nf, &rep->st[s].ms_median, &rep->st[s].ms_p95);
            rep->st[s].frames = nthr[s] ? nf : 0;
        }
        /* the reader's threads may still be finishing reads after a stop
         * or an error (they are joined after the report): read the spans
         * under their lock */
        size_t k = 0;
        pthread_mutex_lock(&p->span_mu);
        for (uint64_t q = 0; q < p->npos; q++)
            if (p->span[q][1] > 0)
                v[k++] = (p->span[q][1] - p->span[q][0]) * 1e3;
        pthread_mutex_unlock(&p->span_mu);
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
    snprintf(rep->notes, sizeof rep->notes, "%s%s%s%s%s", p->render_note,
             p->render_note[0] && (p->ring_note[0] || rn[0]) ? "; " : "", p->ring_note,
             p->ring_note[0] && rn[0] ? "; " : "", rn);
    snprintf(rep->renderer, sizeof rep->renderer, "%s", p->ops->name);
    if (p->ops->counters && p->rctx)
        p->ops->counters(p->rctx, &rep->rcount);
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

/* ---- across ranks ------------------------------------------------------------------ */

static struct trex_ranks_stat rank_stat(const double *v, unsigned n, double *tmp)
{
    struct trex_ranks_stat s = {v[0], 0, v[0], 0};
    for (unsigned r = 0; r < n; r++) {
        if (v[r] > s.max)
            s.max = v[r], s.max_rank = (int)r;
        s.min = v[r] < s.min ? v[r] : s.min;
        tmp[r] = v[r];
    }
    s.median = trex_median(tmp, n);
    return s;
}

void trex_pipe_report_ranks(const struct trex_pipe_report *rep, unsigned n,
                            struct trex_ranks_report *out)
{
    memset(out, 0, sizeof *out);
    out->n = n;
    double *v = malloc(2 * (n ? n : 1) * sizeof *v), *tmp = v ? v + n : NULL;
    if (!v || !n) {
        free(v);
        snprintf(out->verdict, sizeof out->verdict, "%s", n ? rep[0].verdict : "no ranks");
        return;
    }
#define RANKS_STAT(dst, expr)                                                                  \
    do {                                                                                       \
        for (unsigned r_ = 0; r_ < n; r_++) {                                                  \
            const struct trex_pipe_report *x = &rep[r_];                                       \
            v[r_] = (expr);                                                                    \
        }                                                                                      \
        (dst) = rank_stat(v, n, tmp);                                                          \
    } while (0)
    for (int s = 0; s < TREX_STAGES; s++) {
        RANKS_STAT(out->busy[s], x->busy_frac[s]);
        RANKS_STAT(out->ms[s], x->st[s].ms_median);
    }
    RANKS_STAT(out->bytes_read, (double)x->bytes_read);
    RANKS_STAT(out->bricks_read, (double)x->bricks_read);
    RANKS_STAT(out->sent_per_frame, x->frames_done ? (double)x->net_sent / x->frames_done : 0);
    RANKS_STAT(out->received_per_frame,
               x->frames_done ? (double)x->net_received / x->frames_done : 0);
#undef RANKS_STAT
    /* the busiest stage of any rank limits playback: every rank waits for
     * every other at each frame's compositing */
    int ls = rep[0].bottleneck;
    for (int s = 0; s < TREX_STAGES; s++)
        if (out->busy[s].max > out->busy[ls].max)
            ls = s;
    const struct trex_ranks_stat *b = &out->busy[ls];
    out->limit_stage = ls;
    out->limit_rank = b->max_rank;
    out->imbalance = n > 1 && b->max >= 0.5 && b->max >= 1.5 * b->median;
    if (rep[0].paced) /* no stage limits it: rank 0's verdict says so */
        snprintf(out->verdict, sizeof out->verdict, "%s", rep[0].verdict);
    else if (out->imbalance)
        snprintf(out->verdict, sizeof out->verdict,
                 "%s on rank %d: %.0f%% busy, ranks' median %.0f%%: imbalance -- its region "
                 "costs more than the others' (the regions balance their bricks' footprints "
                 "over the frames, not the samples early ray termination and empty cells "
                 "save); fewer ranks, or a view that shows the regions alike",
                 stage_names[ls], b->max_rank, 100 * b->max, 100 * b->median);
    else
        snprintf(out->verdict, sizeof out->verdict,
                 "%s on rank %d: %.0f%% busy (ranks' median %.0f%%, min %.0f%%) -- %s",
                 stage_names[ls], b->max_rank, 100 * b->max, 100 * b->median, 100 * b->min,
                 advice[ls]);
    free(v);
}
