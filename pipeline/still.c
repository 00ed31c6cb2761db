/* One view, drawn again and again through the pipeline: the frame path of
 * `trex render` and `trex accuracy`.  One frame in flight, so that each
 * repeat's wall time is that frame's alone. */
#include "pipeline_priv.h"

struct still_ctx {
    struct trex_pipe_still *st;
    double last;               /* when the frame before was handed on */
};

static int still_sink(void *ctx, const struct trex_pipe_out *o, struct trex_err *e)
{
    struct still_ctx *c = ctx;
    struct trex_pipe_still *st = c->st;
    double now = trex_now();
    st->wall_ms[o->index] = (now - c->last) * 1e3;
    st->render_ms[o->index] = o->render_ms;
    st->composite_ms[o->index] = o->composite_ms;
    c->last = now;
    st->rendered = o->rendered;
    st->transparent = o->transparent;
    st->offscreen = o->offscreen;
    st->samples = o->samples;
    st->bytes_read = o->bytes_read;
    if (o->damaged) {
        trex_err_set(e, 0, "%s", o->why);
        return -EIO;
    }
    if (o->index == st->repeat) /* the last */
        memcpy(st->img.rgba, o->img->rgba, sizeof(float) * 4 * o->img->width * o->img->height);
    return 0;
}

void trex_pipe_still_free(struct trex_pipe_still *st)
{
    trex_frame_free(&st->img);
    free(st->wall_ms);
    memset(st, 0, sizeof *st);
}

int trex_pipe_still(struct trex_store *s, const struct trex_pipe_frame *f, unsigned repeat,
                    const struct trex_pipe_opts *o, struct trex_pipe_still *out, struct trex_err *e)
{
    memset(out, 0, sizeof *out);
    out->repeat = repeat;
    size_t n = (size_t)repeat + 1;
    struct trex_pipe_frame *frames = malloc(n * sizeof *frames);
    out->wall_ms = malloc(sizeof(double) * 3 * n);
    if (!frames || !out->wall_ms || trex_frame_init(&out->img, f->cam.width, f->cam.height) < 0) {
        free(frames);
        trex_pipe_still_free(out);
        trex_err_set(e, 0, "out of memory");
        return -ENOMEM;
    }
    out->render_ms = out->wall_ms + n;
    out->composite_ms = out->render_ms + n;
    for (size_t i = 0; i < n; i++)
        frames[i] = *f;
    struct trex_pipe_opts po = *o;
    po.frames = 1;
    po.fps = 0;
    struct still_ctx c = {.st = out, .last = trex_now()};
    po.sink = still_sink;
    po.sink_ctx = &c;
    struct trex_pipe_report rep;
    int rc = trex_pipe_run(s, frames, n, &po, &rep, e);
    trex_pipe_report_free(&rep);
    free(frames);
    if (rc < 0)
        trex_pipe_still_free(out);
    return rc;
}
