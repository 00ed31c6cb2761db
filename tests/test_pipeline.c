/* The pipeline library from C, without the trex command: the renderer
 * table's contract (a counting renderer checks the order of its hooks and
 * how often each is called), a renderer's failure stopping the run with its
 * message, trex_pipe_still against trex_pipe_run, the reread knob,
 * requant8's refusal on an 8-bit store, the network stage with a test
 * exchange (frames in order, the picture it hands back shown, its bytes
 * and waits counted, its failure stopping the run), and the frame lists
 * of trex_frames_build (loop, reverse, orbit, camera path, refinement). */
#include "harness.h"
#include "trex_pipeline.h"

#include <math.h>
#include <pthread.h>
#include <time.h>

static const char *trex, *dir;

/* ---- a renderer that counts -------------------------------------------- */

struct counted {
    pthread_mutex_t mu;
    int created, destroyed;
    unsigned ntables, threads, frames;
    int prepares, draws, releases, begins, ends, bad;
    uint64_t open_frames;       /* bit i: frame i between begin and end (i < 64) */
    int fail_draw, fail_prepare;
    char why[256];
    /* first_frame_first: draws made slow; the bricks prepared, in order,
     * and those frame 0 draws, in the order it first draws them */
    unsigned draw_us;
    const void *cam0;
    uint32_t plo[64][3], dlo[64][3];
    int np, nd, prep_at_end0;
};
static struct counted C = {.mu = PTHREAD_MUTEX_INITIALIZER};

struct cstate {
    int prepared;               /* prepare returned for it */
    uint32_t lo[3];             /* the brick it holds */
};

static void bad(const char *what)
{
    pthread_mutex_lock(&C.mu);
    if (!C.bad)
        snprintf(C.why, sizeof C.why, "%s", what);
    C.bad++;
    pthread_mutex_unlock(&C.mu);
}

static int c_create(const struct trex_renderer_setup *su, void **ctx, struct trex_err *e)
{
    (void)e;
    C.created++;
    C.ntables = su->ntables;
    C.threads = su->threads;
    C.frames = su->frames;
    if (!su->ntables || !su->tf[0] || !su->quality || su->ghost < 1)
        bad("create: incomplete setup");
    *ctx = &C;
    return 0;
}

static void c_destroy(void *ctx)
{
    if (ctx != &C)
        bad("destroy: wrong context");
    C.destroyed++;
}

static int c_prepare(void *ctx, unsigned worker, const struct trex_brick_data *b, void **state,
                     struct trex_err *e)
{
    if (ctx != &C || worker >= C.threads)
        bad("prepare: wrong context or worker");
    if (C.fail_prepare) {
        trex_err_set(e, 0, "the test renderer refuses to prepare");
        return -EIO;
    }
    struct cstate *st = *state;
    if (!st && !(st = *state = calloc(1, sizeof *st)))
        return -ENOMEM;
    memcpy(st->lo, b->lo, sizeof st->lo);
    st->prepared = 1;
    pthread_mutex_lock(&C.mu);
    if (C.np < 64)
        memcpy(C.plo[C.np++], b->lo, sizeof C.plo[0]);
    C.prepares++;
    pthread_mutex_unlock(&C.mu);
    return 0;
}

static void c_release(void *ctx, void *state)
{
    (void)ctx;
    pthread_mutex_lock(&C.mu);
    C.releases++;
    pthread_mutex_unlock(&C.mu);
    free(state);
}

static int c_begin(void *ctx, uint64_t frame, const struct trex_render_params *rp, unsigned table,
                   struct trex_err *e)
{
    (void)ctx, (void)e;
    pthread_mutex_lock(&C.mu);
    C.begins++;
    if (frame == 0)
        C.cam0 = rp->cam;
    if (table >= C.ntables || !rp->tf || frame >= 64 || (C.open_frames >> frame & 1))
        C.bad++;
    else
        C.open_frames |= 1ull << frame;
    pthread_mutex_unlock(&C.mu);
    return 0;
}

static void c_end(void *ctx, uint64_t frame)
{
    (void)ctx;
    pthread_mutex_lock(&C.mu);
    C.ends++;
    if (frame == 0)
        C.prep_at_end0 = C.prepares;
    if (frame >= 64 || !(C.open_frames >> frame & 1))
        C.bad++;
    else
        C.open_frames &= ~(1ull << frame);
    pthread_mutex_unlock(&C.mu);
}

/* Every pixel of the footprint: premultiplied (0.25, 0.5, 0.125, 0.5). */
static int c_draw(void *ctx, unsigned worker, const struct trex_render_params *rp, unsigned table,
                  const struct trex_brick_data *b, void *state, const int32_t fp[4], float *out,
                  uint64_t *samples, struct trex_err *e)
{
    (void)rp;
    const struct cstate *st = state;
    if (ctx != &C || worker >= C.threads || table >= C.ntables)
        bad("draw: wrong context, worker or table");
    if (!st || !st->prepared || memcmp(st->lo, b->lo, sizeof st->lo))
        bad("draw: a state that was not prepared for this brick");
    if (C.fail_draw) {
        trex_err_set(e, 0, "the test renderer cannot draw");
        return -EPROTO;
    }
    size_t n = (size_t)(fp[2] - fp[0]) * (size_t)(fp[3] - fp[1]);
    for (size_t i = 0; i < n; i++) {
        out[4 * i] = 0.25f;
        out[4 * i + 1] = 0.5f;
        out[4 * i + 2] = 0.125f;
        out[4 * i + 3] = 0.5f;
    }
    *samples = n;
    if (C.draw_us)
        usleep(C.draw_us);
    pthread_mutex_lock(&C.mu);
    int seen = rp->cam != C.cam0;
    for (int k = 0; k < C.nd && !seen; k++)
        seen = !memcmp(C.dlo[k], b->lo, sizeof C.dlo[0]);
    if (!seen && C.nd < 64)
        memcpy(C.dlo[C.nd++], b->lo, sizeof C.dlo[0]);
    C.draws++;
    pthread_mutex_unlock(&C.mu);
    return 0;
}

static const struct trex_renderer_ops counting = {
    .name = "counting", .create = c_create, .destroy = c_destroy, .prepare = c_prepare,
    .release = c_release, .frame_begin = c_begin, .frame_end = c_end, .draw = c_draw,
};

static void counted_reset(void)
{
    pthread_mutex_destroy(&C.mu);
    memset(&C, 0, sizeof C);
    pthread_mutex_init(&C.mu, NULL);
}

/* ---- set-up -------------------------------------------------------------- */

static struct trex_store *open_store(const char *name)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/%s", dir, name), &s, &e) == 0, "%s", e.msg);
    return s;
}

/* The whole volume in view from +z, 48x40 pixels. */
static struct trex_pipe_frame view(struct trex_store *s, uint32_t step)
{
    const struct trex_geom *g = trex_store_geom(s);
    const struct trex_manifest *m = trex_store_manifest(s);
    struct trex_pipe_frame f = {.step = step, .sample = 0.5};
    for (int a = 0; a < 3; a++)
        f.cam.at[a] = m->origin[a] + (g->dims[a] - 1) * m->spacing[a] / 2;
    memcpy(f.cam.eye, f.cam.at, sizeof f.cam.eye);
    f.cam.eye[2] += 4.0 * g->dims[0];
    f.cam.eye[0] += 0.3 * g->dims[0];
    f.cam.up[1] = 1;
    f.cam.fov = 30;
    f.cam.width = 48;
    f.cam.height = 40;
    struct trex_err msg;
    REQUIRE(trex_camera_init(&f.cam, &msg) == 0, "%s", msg.msg);
    return f;
}

struct collect {
    uint64_t frames;
    struct trex_frame last;
    uint32_t rendered;
};

static int collect(void *ctx, const struct trex_pipe_out *o, struct trex_err *e)
{
    (void)e;
    struct collect *c = ctx;
    c->frames++;
    c->rendered = o->rendered;
    memcpy(c->last.rgba, o->img->rgba, sizeof(float) * 4 * o->img->width * o->img->height);
    return 0;
}

/* The tests' options, handing every frame to collect() into c. */
static void opts(struct trex_pipe_opts *po, const struct trex_tf *tf, struct collect *c)
{
    memset(po, 0, sizeof *po);
    po->threads = 2;
    po->compositors = 2;
    po->tf = tf;
    po->unit = 1;
    trex_quality_default(&po->q);
    memset(c, 0, sizeof *c);
    REQUIRE(trex_frame_init(&c->last, 48, 40) == 0, "oom");
    po->sink = collect;
    po->sink_ctx = c;
}

/* ---- the tests ------------------------------------------------------------- */

static void renderer_contract(struct trex_store *s, const struct trex_tf *tf)
{
    /* 5 frames over steps 0 0 1 2 2: three positions */
    struct trex_pipe_frame fr[5];
    const uint32_t steps[5] = {0, 0, 1, 2, 2};
    for (int i = 0; i < 5; i++)
        fr[i] = view(s, steps[i]);
    counted_reset();
    struct trex_pipe_opts po;
    struct collect c;
    opts(&po, tf, &c);
    po.renderer = &counting;
    struct trex_pipe_report rep;
    struct trex_err msg;
    int rc = trex_pipe_run(s, fr, 5, &po, &rep, &msg);
    CHECK(rc == 0, "run: %s", msg.msg);
    CHECK(c.frames == 5, "%llu frames handed on", (unsigned long long)c.frames);
    CHECK(!C.bad, "hook order: %s (%d)", C.why[0] ? C.why : "begin/end", C.bad);
    CHECK(C.created == 1 && C.destroyed == 1, "create %d, destroy %d", C.created, C.destroyed);
    CHECK(C.begins == 5 && C.ends == 5 && !C.open_frames, "begin %d, end %d", C.begins, C.ends);
    CHECK(C.threads == 2 && C.frames == 3, "setup: %u threads, %u frames", C.threads, C.frames);
    /* every visible brick prepared once per position, not per frame */
    uint32_t nb = trex_store_geom(s)->nbricks;
    CHECK(c.rendered > 0 && c.rendered <= nb, "%u bricks rendered", c.rendered);
    CHECK(C.prepares >= 3 && C.prepares <= 3 * (int)nb,
          "%d prepares for 3 positions of %u bricks", C.prepares, nb);
    CHECK(C.releases > 0 && C.releases <= C.prepares, "%d releases, %d prepares", C.releases,
          C.prepares);
    CHECK(C.draws >= 5 * (int)c.rendered, "%d draws for 5 frames of %u bricks", C.draws,
          c.rendered);
    /* the composite of layers of constant colour: OVER of k copies of
     * (0.25, 0.5, 0.125, 0.5) has alpha 1 - 0.5^k, colour in proportion */
    int covered = 0;
    for (size_t i = 0; i < (size_t)48 * 40; i++) {
        const float *p = &c.last.rgba[4 * i];
        if (p[3] == 0)
            continue;
        covered++;
        double k = -log2(1 - p[3]);
        CHECK(fabs(k - lrint(k)) < 1e-4 && k >= 1 && k <= nb, "pixel %zu: alpha %g is not 1 - 0.5^k",
              i, p[3]);
        CHECK(fabs(p[0] - 0.5f * p[3]) < 1e-6 && fabs(p[1] - p[3]) < 1e-6 &&
                  fabs(p[2] - 0.25f * p[3]) < 1e-6,
              "pixel %zu: colour (%g %g %g) is not in proportion to alpha %g", i, p[0], p[1], p[2],
              p[3]);
        if (t_failures > 5)
            break;
    }
    CHECK(covered > 48 * 40 / 10, "only %d pixels covered", covered);
    trex_pipe_report_free(&rep);

    /* reread: every frame its own position, so five times the preparations
     * of one frame's bricks */
    counted_reset();
    struct trex_pipe_knobs kn = {.reread = 1};
    po.knobs = &kn;
    fr[1] = fr[0];
    for (int i = 0; i < 5; i++)
        fr[i] = fr[0];
    c.frames = 0;
    rc = trex_pipe_run(s, fr, 5, &po, &rep, &msg);
    CHECK(rc == 0, "reread: %s", msg.msg);
    CHECK(C.prepares == 5 * (int)c.rendered, "reread: %d prepares for 5 frames of %u bricks",
          C.prepares, c.rendered);
    trex_pipe_report_free(&rep);
    po.knobs = NULL;

    /* a renderer that fails: the run stops with its message */
    counted_reset();
    C.fail_draw = 1;
    rc = trex_pipe_run(s, fr, 5, &po, &rep, &msg);
    CHECK(rc == -EPROTO && strstr(msg.msg, "the test renderer cannot draw"), "draw failure: %d %s",
          rc, msg.msg);
    CHECK(C.created == 1 && C.destroyed == 1, "after a failure: create %d, destroy %d",
          C.created, C.destroyed);
    trex_pipe_report_free(&rep);
    counted_reset();
    C.fail_prepare = 1;
    rc = trex_pipe_run(s, fr, 5, &po, &rep, &msg);
    CHECK(rc == -EIO && strstr(msg.msg, "the test renderer refuses to prepare") &&
              strstr(msg.msg, "brick"),
          "prepare failure: %d %s", rc, msg.msg);
    trex_pipe_report_free(&rep);
    trex_frame_free(&c.last);
}

/* The first frame first: nothing of the next steps is prepared (or
 * read: first_alone) until it is rendered, though its draws are slow and
 * a worker waits between its bricks (2 workers); its bricks are read and
 * prepared in the order it draws them, front to back (1 worker: the
 * order they are taken in is the order they are prepared in). */
static void first_frame_first(struct trex_store *s, const struct trex_tf *tf)
{
    struct trex_pipe_frame fr[3] = {view(s, 0), view(s, 1), view(s, 2)};
    for (unsigned threads = 1; threads <= 2; threads++) {
        counted_reset();
        C.draw_us = 2000;
        struct trex_pipe_opts po;
        struct collect c;
        opts(&po, tf, &c);
        po.renderer = &counting;
        po.threads = threads;
        struct trex_pipe_report rep;
        struct trex_err msg;
        int rc = trex_pipe_run(s, fr, 3, &po, &rep, &msg);
        CHECK(rc == 0 && c.frames == 3, "run: %s", msg.msg);
        CHECK(!C.bad, "hook order: %s", C.why);
        CHECK(C.nd > 2 && C.prep_at_end0 == C.nd,
              "%u workers: %d bricks prepared before frame 0 was rendered, which draws %d",
              threads, C.prep_at_end0, C.nd);
        for (int k = 0; threads == 1 && k < C.nd && k < C.np; k++)
            CHECK(!memcmp(C.plo[k], C.dlo[k], sizeof C.plo[0]),
                  "prepare %d: brick at %u,%u,%u; frame 0 draws %u,%u,%u there", k, C.plo[k][0],
                  C.plo[k][1], C.plo[k][2], C.dlo[k][0], C.dlo[k][1], C.dlo[k][2]);
        trex_pipe_report_free(&rep);
        trex_frame_free(&c.last);
    }
}

static void still_is_run(struct trex_store *s, const struct trex_tf *tf)
{
    /* the ray caster: the still's last repeat equals a plain run's frame */
    struct trex_pipe_frame f = view(s, 1);
    struct trex_pipe_opts po;
    struct collect c;
    opts(&po, tf, &c);
    struct trex_pipe_report rep;
    struct trex_err msg;
    REQUIRE(trex_pipe_run(s, &f, 1, &po, &rep, &msg) == 0, "run: %s", msg.msg);
    trex_pipe_report_free(&rep);
    po.sink = NULL;
    struct trex_pipe_still st;
    REQUIRE(trex_pipe_still(s, &f, 1, 3, &po, &st, &msg) == 0, "still: %s", msg.msg);
    CHECK(!memcmp(st.img.rgba, c.last.rgba, sizeof(float) * 4 * 48 * 40),
          "trex_pipe_still's frame differs from trex_pipe_run's");
    double sum = 0;
    for (size_t i = 0; i < (size_t)4 * 48 * 40; i++)
        sum += st.img.rgba[i];
    CHECK(sum > 1, "the view shows nothing (sum %g)", sum);
    CHECK(st.repeat == 3 && st.samples > 0 && st.rendered > 0, "still: %u repeats, %llu samples",
          st.repeat, (unsigned long long)st.samples);
    for (unsigned i = 0; i <= 3; i++)
        CHECK(st.wall_ms[i] >= 0 && st.render_ms[i] >= 0 && st.composite_ms[i] >= 0,
              "frame %u: negative times", i);
    trex_pipe_still_free(&st);
    /* an 8-bit store has nothing to requantize */
    po.requant8 = 1;
    CHECK(trex_pipe_still(s, &f, 1, 0, &po, &st, &msg) == -EINVAL &&
              strstr(msg.msg, "8-bit"),
          "requant8 on an 8-bit store: %s", msg.msg);
    trex_frame_free(&c.last);
}

/* The network stage without MPI: an exchange that doubles the frames it
 * is handed (as compositing with an equal partner would, give or take
 * OVER) and says it sent bytes and waited; one that fails at frame 3. */
struct xch {
    int calls, fail_at, replace;
    uint64_t order_bad;
    uint64_t next;
};

static int exchange(void *ctx, struct trex_pipe_exchange *x, struct trex_err *e)
{
    struct xch *c = ctx;
    c->order_bad += x->index != c->next++;
    if (c->fail_at >= 0 && c->calls == c->fail_at)
        return trex_err_set(e, -EPROTO, "the test exchange fails at frame %d", c->calls);
    c->calls++;
    size_t n = (size_t)4 * x->img->width * x->img->height;
    if (c->replace)
        for (size_t i = 0; i < n; i++)
            x->img->rgba[i] *= 0.5f;
    x->bytes_sent = 1000;
    x->bytes_received = 10;
    struct timespec ts = {0, 3 * 1000000L}; /* "waiting" 3 ms for the others */
    nanosleep(&ts, NULL);
    x->waited = 0.003;
    return c->replace;
}

static void network_stage(struct trex_store *s, const struct trex_tf *tf)
{
    struct trex_pipe_frame fr[6];
    for (int i = 0; i < 6; i++)
        fr[i] = view(s, (uint32_t)(i / 2));
    struct trex_pipe_opts po;
    struct collect c;
    opts(&po, tf, &c);
    struct trex_pipe_report rep;
    struct trex_err msg;
    REQUIRE(trex_pipe_run(s, fr, 6, &po, &rep, &msg) == 0, "run: %s", msg.msg);
    CHECK(rep.st[TREX_STAGE_NETWORK].threads == 0 && rep.st[TREX_STAGE_NETWORK].frames == 0,
          "no exchange, yet a network stage");
    trex_pipe_report_free(&rep);
    struct trex_frame plain;
    REQUIRE(trex_frame_init(&plain, 48, 40) == 0, "oom");
    memcpy(plain.rgba, c.last.rgba, sizeof(float) * 4 * 48 * 40);
    /* replacing the picture: the sink gets the exchanged one */
    struct xch x = {.fail_at = -1, .replace = 1};
    po.exchange = exchange;
    po.exchange_ctx = &x;
    c.frames = 0;
    REQUIRE(trex_pipe_run(s, fr, 6, &po, &rep, &msg) == 0, "run: %s", msg.msg);
    double off = 0;
    for (size_t i = 0; i < (size_t)4 * 48 * 40; i++)
        off = fmax(off, fabs(c.last.rgba[i] - 0.5f * plain.rgba[i]));
    const struct trex_pipe_stage_report *n = &rep.st[TREX_STAGE_NETWORK];
    CHECK(x.calls == 6 && !x.order_bad && c.frames == 6 && off < 1e-6,
          "exchange: %d calls, %llu out of order, %llu frames, off by %g", x.calls,
          (unsigned long long)x.order_bad, (unsigned long long)c.frames, off);
    CHECK(n->threads == 1 && n->frames == 6 && rep.net_sent == 6000 && rep.net_received == 60,
          "network stage: %u threads, %llu frames, %llu / %llu bytes", n->threads,
          (unsigned long long)n->frames, (unsigned long long)rep.net_sent,
          (unsigned long long)rep.net_received);
    /* the waits are blocked time, not busy: 6 x 3 ms */
    CHECK(n->blocked >= 0.017 && n->busy < n->blocked + 0.05,
          "network: busy %g s, blocked %g s", n->busy, n->blocked);
    trex_pipe_report_free(&rep);
    /* an exchange that fails stops playback with its message (no frame
     * after it is handed on) */
    struct xch y = {.fail_at = 3, .replace = 0};
    po.exchange_ctx = &y;
    c.frames = 0;
    int rc = trex_pipe_run(s, fr, 6, &po, &rep, &msg);
    CHECK(rc == -EPROTO && strstr(msg.msg, "the test exchange fails at frame 3") && c.frames <= 3,
          "a failing exchange: rc %d, %llu frames, '%s'", rc, (unsigned long long)c.frames,
          msg.msg);
    trex_pipe_report_free(&rep);
    trex_frame_free(&plain);
    trex_frame_free(&c.last);
}

static void frame_lists(struct trex_store *s)
{
    struct trex_pipe_frame base = view(s, 0), *f;
    uint64_t n;
    struct trex_err msg;
    const uint32_t steps[3] = {2, 0, 1};
    /* loop and reverse */
    struct trex_frames_spec sp = {.steps = steps, .nsteps = 3, .loop = 2, .reverse = 1,
                                  .cam = base.cam, .sample = 0.5};
    REQUIRE(trex_frames_build(&sp, &f, &n, &msg) == 0, "%s", msg.msg);
    const uint32_t want[6] = {1, 0, 2, 1, 0, 2};
    CHECK(n == 6, "loop 2 of 3 steps: %llu frames", (unsigned long long)n);
    for (uint64_t i = 0; i < n && i < 6; i++)
        CHECK(f[i].step == want[i] && f[i].sample == 0.5 && !f[i].refined, "frame %llu: step %u",
              (unsigned long long)i, f[i].step);
    free(f);
    /* an orbit of 90 degrees a frame is back where it started after 4 */
    sp = (struct trex_frames_spec){.steps = steps, .nsteps = 1, .loop = 5, .cam = base.cam,
                                   .sample = 0.5, .orbit = 90};
    REQUIRE(trex_frames_build(&sp, &f, &n, &msg) == 0, "%s", msg.msg);
    double d0 = 0, d2 = 0, dist[5];
    for (int i = 0; i < 5; i++) {
        dist[i] = 0;
        for (int a = 0; a < 3; a++)
            dist[i] += pow(f[i].cam.eye[a] - f[i].cam.at[a], 2);
    }
    for (int a = 0; a < 3; a++) {
        d0 += fabs(f[4].cam.eye[a] - base.cam.eye[a]);
        d2 += fabs(f[2].cam.eye[a] - base.cam.eye[a]);
    }
    CHECK(d0 < 1e-9 && d2 > 1, "orbit: frame 4 off the start by %g, frame 2 by %g", d0, d2);
    for (int i = 1; i < 5; i++)
        CHECK(fabs(dist[i] - dist[0]) < 1e-9 * dist[0], "orbit: frame %d changed the distance", i);
    free(f);
    /* a camera path: the first and last frames sit on the first and last
     * keys; refinement adds the full-quality view where the camera stops */
    struct trex_camera_key keys[2];
    memcpy(keys[0].eye, base.cam.eye, sizeof keys[0].eye);
    memcpy(keys[0].at, base.cam.at, sizeof keys[0].at);
    memcpy(keys[0].up, base.cam.up, sizeof keys[0].up);
    keys[1] = keys[0];
    keys[1].eye[0] += 10;
    sp = (struct trex_frames_spec){.steps = steps, .nsteps = 1, .loop = 3, .cam = base.cam,
                                   .sample = 0.5, .keys = keys, .nkeys = 2,
                                   .interactive = 2};
    REQUIRE(trex_frames_build(&sp, &f, &n, &msg) == 0, "%s", msg.msg);
    CHECK(n == 4, "path of 3 moving frames + the refined stop: %llu frames", (unsigned long long)n);
    if (n == 4) {
        CHECK(f[0].cam.eye[0] == keys[0].eye[0] && f[2].cam.eye[0] == keys[1].eye[0] &&
                  f[1].cam.eye[0] == keys[0].eye[0] + 5,
              "path: eye x %g %g %g", f[0].cam.eye[0], f[1].cam.eye[0], f[2].cam.eye[0]);
        CHECK(f[0].sample == 2 && f[2].sample == 2 && !f[2].refined, "moving frames' sample");
        CHECK(f[3].refined && f[3].sample == 0.5 && f[3].cam.eye[0] == keys[1].eye[0],
              "the refined stop: refined %d sample %g", f[3].refined, f[3].sample);
    }
    free(f);
    /* too many */
    sp = (struct trex_frames_spec){.steps = steps, .nsteps = 3, .loop = 1000000,
                                   .cam = base.cam, .sample = 0.5};
    CHECK(trex_frames_build(&sp, &f, &n, &msg) == -E2BIG && strstr(msg.msg, "too many"),
          "3 000 000 frames: %s", msg.msg);
    /* a path key that makes a degenerate view names the frame */
    keys[1] = keys[0];
    memcpy(keys[1].eye, keys[1].at, sizeof keys[1].eye);
    sp = (struct trex_frames_spec){.steps = steps, .nsteps = 1, .loop = 2, .cam = base.cam,
                                   .sample = 0.5, .keys = keys, .nkeys = 2};
    CHECK(trex_frames_build(&sp, &f, &n, &msg) == -EINVAL && strstr(msg.msg, "frame 1"),
          "eye on at: %s", msg.msg);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_pipeline TREX");
    trex = argv[1];
    dir = t_tmpdir("pipeline");
    REQUIRE(t_run("%s gen rt -o %s/s --dims 40x36x32 --steps 3 --brick 16 --bits 8", trex, dir) == 0,
            "gen: %s", t_last_err);
    struct trex_store *s = open_store("s");
    const struct trex_manifest *m = trex_store_manifest(s);
    struct trex_tf tf;
    REQUIRE(trex_tf_default(&tf, m->map.lo, m->map.hi, 0.5) == 0, "tf");
    renderer_contract(s, &tf);
    first_frame_first(s, &tf);
    still_is_run(s, &tf);
    network_stage(s, &tf);
    frame_lists(s);
    trex_tf_free(&tf);
    trex_store_close(s);
    t_cleanup();
    return t_done();
}
