/* Views, each drawn again and again through the pipeline in one run: the
 * frame path of `trex render` (one view) and `trex accuracy` (one view
 * per sample distance of a setting, so that the step is read and its
 * bricks prepared once).  One frame in flight, so that each repeat's wall
 * time is that frame's alone. */
#include "pipeline_priv.h"

struct still_ctx {
    struct trex_pipe_still *st; /* per view */
    unsigned per;              /* frames per view: 1 + repeat */
    double last;               /* when the frame before was handed on */
};

static int still_sink(void *ctx, const struct trex_pipe_out *o, struct trex_err *e)
{
    struct still_ctx *c = ctx;
    struct trex_pipe_still *st = &c->st[o->index / c->per];
    unsigned k = (unsigned)(o->index % c->per);
    double now = trex_now();
    st->wall_ms[k] = (now - c->last) * 1e3;
    st->render_ms[k] = o->render_ms;
    st->composite_ms[k] = o->composite_ms;
    c->last = now;
    st->rendered = o->rendered;
    st->transparent = o->transparent;
    st->offscreen = o->offscreen;
    st->clipped = o->clipped;
    st->samples = o->samples;
    st->bytes_read = o->bytes_read;
    if (o->damaged) {
        trex_err_set(e, 0, "%s", o->why);
        return -EIO;
    }
    if (k == st->repeat) /* the view's last */
        memcpy(st->img.rgba, o->img->rgba, sizeof(float) * 4 * o->img->width * o->img->height);
    return 0;
}

void trex_pipe_still_free(struct trex_pipe_still *st)
{
    trex_frame_free(&st->img);
    free(st->wall_ms);
    memset(st, 0, sizeof *st);
}

int trex_pipe_still(struct trex_store *s, const struct trex_pipe_frame *views, size_t nviews,
                    unsigned repeat, const struct trex_pipe_opts *o, struct trex_pipe_still *out,
                    struct trex_err *e)
{
    size_t per = (size_t)repeat + 1, n = nviews * per;
    struct trex_pipe_frame *frames = malloc((n ? n : 1) * sizeof *frames);
    int ok = frames != NULL;
    for (size_t v = 0; v < nviews; v++) {
        struct trex_pipe_still *st = &out[v];
        memset(st, 0, sizeof *st);
        st->repeat = repeat;
        st->wall_ms = malloc(sizeof(double) * 3 * per);
        if (!st->wall_ms ||
            trex_frame_init(&st->img, views[v].cam.width, views[v].cam.height) < 0)
            ok = 0;
        else {
            st->render_ms = st->wall_ms + per;
            st->composite_ms = st->render_ms + per;
        }
        for (size_t k = 0; frames && k < per; k++)
            frames[v * per + k] = views[v];
    }
    int rc = -ENOMEM;
    if (!ok)
        trex_err_set(e, rc, "out of memory");
    else {
        struct trex_pipe_opts po = *o;
        po.frames = 1;
        po.fps = 0;
        struct still_ctx c = {.st = out, .per = (unsigned)per, .last = trex_now()};
        po.sink = still_sink;
        po.sink_ctx = &c;
        struct trex_pipe_report rep;
        rc = trex_pipe_run(s, frames, n, &po, &rep, e);
        for (size_t v = 0; v < nviews; v++) {
            snprintf(out[v].notes, sizeof out[v].notes, "%s", v ? "" : rep.notes);
            snprintf(out[v].empty_why, sizeof out[v].empty_why, "%s", v ? "" : rep.empty_why);
            snprintf(out[v].renderer, sizeof out[v].renderer, "%s", rep.renderer);
            if (!v)
                out[v].rcount = rep.rcount;
        }
        trex_pipe_report_free(&rep);
    }
    free(frames);
    for (size_t v = 0; rc < 0 && v < nviews; v++)
        trex_pipe_still_free(&out[v]);
    return rc;
}
