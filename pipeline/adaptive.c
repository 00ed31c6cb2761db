/* The classification tables of a run, and the adaptive sample distance.
 *
 * One table (and its pre-integration, when asked) per distinct sample
 * distance of the frames.  With a target time (trex_pipe_opts.target_ms)
 * each distance has a ladder of LADDER tables, 2^(k/4) times it: a frame
 * entering the render stage takes the rung that would have made the last
 * rendered frame take the target time (time ~ 1 / distance), moving at
 * most 2 rungs per frame, and never finer than its own distance. */
#include "pipeline_priv.h"

int pl_tables_for(struct pipe *p, double sample, uint32_t ncodes, struct trex_err *e)
{
    const struct trex_pipe_opts *o = p->o;
    int t = 0, per = o->target_ms > 0 ? LADDER : 1;
    while (t < p->ntabs && p->tabs[t].sample != sample)
        t += per;
    if (t < p->ntabs)
        return t;
    if (t + per > MAX_TABLES)
        return trex_err_set(e, -EINVAL, "too many distinct sample distances (at most %d)",
                            MAX_TABLES / per);
    for (int k = 0; k < per; k++) {
        double d = sample * (k ? pow(2, k / 4.0) : 1), ratio = d / o->unit;
        p->tabs[t + k].sample = d;
        p->ntabs++;
        if (trex_tf_table_build(&p->tabs[t + k].tab, o->tf, p->values, ncodes, ratio) < 0 ||
            (o->q.preint &&
             trex_preint_build(&p->tabs[t + k].pre, o->tf, p->values, ncodes, ratio) < 0))
            return trex_err_set(e, -ENOMEM, "out of memory");
    }
    return t;
}

int pl_adapt_choose(struct pipe *p, uint64_t i)
{
    if (p->have_last && p->last_ms > 0) {
        /* the rung whose distance would have made the last frame take
         * target_ms: time ~ 1 / distance */
        double k = p->last_level + 4 * log2(p->last_ms / p->o->target_ms);
        int want = (int)lrint(k), lo = p->level - 2, hi = p->level + 2;
        want = want < lo ? lo : want > hi ? hi : want;
        p->level = want < 0 ? 0 : want >= LADDER ? LADDER - 1 : want;
        p->have_last = 0;
    }
    return p->base_tab[i] + p->level; /* its ladder follows its own distance */
}

void pl_adapt_rendered(struct pipe *p, const struct fslot *f)
{
    p->last_ms = f->busy[TREX_STAGE_RENDER] / p->nworkers * 1e3;
    p->last_level = f->tab % LADDER;
    p->have_last = 1;
}
