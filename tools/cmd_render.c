/* trex render: one step, one view, to PNG. */
#include "commands.h"
#include "ranks.h"
#include "scene.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: trex render STORE -t STEP -o FRAME.png [options]\n"
    "\n"
    "Draws step STEP of the store, brick by brick, composites the bricks\n"
    "back to front and writes an RGB PNG over --background (row 0 at the top): one\n"
    "frame through the same pipeline as `trex play`.\n"
    "Bricks that the transfer function makes transparent (from the index's\n"
    "min/max), that are off-screen or that --clip removes are neither read nor\n"
    "rendered.  Under mpirun each rank reads and draws its own region of the\n"
    "bricks, the ranks composite the frame together and rank 0 writes it\n"
    "(docs/RANKS.md).\n"
    "\n";
static const char usage_text2[] =
    "output:\n"
    "  -o, --output FILE     the PNG to write (temporary name, then renamed)\n"
    "  --png16               16-bit PNG\n"
    "  --reference           render with the float64 reference renderer instead\n"
    "                        (unbricked, no early termination, step / 4)\n"
    "  --repeat N            render N more times after a warm-up and print the\n"
    "                        median, min and max ms per frame of those N\n"
    "  --reprepare           with --repeat: read and prepare every brick again\n"
    "                        in each frame (the macro-cells' min/max and\n"
    "                        classification), as playback does for each new\n"
    "                        step; its render time includes the preparation\n";

/* What the command line asks for. */
struct render_args {
    struct scene_opts so;
    const char *store, *out;
    uint32_t step, repeat;
    int have_step, png16, ref, reprep;
};

/* -1: go on; else the exit status. */
static int render_parse(int argc, char **argv, struct render_args *a)
{
    enum { O_PNG16 = SO_LAST + 1, O_REF, O_REPEAT, O_REPREP };
    static const struct option opts[] = {SCENE_LONG_OPTS,
                                         {"step-index", required_argument, NULL, 't'},
                                         {"output", required_argument, NULL, 'o'},
                                         {"png16", no_argument, NULL, O_PNG16},
                                         {"reference", no_argument, NULL, O_REF},
                                         {"repeat", required_argument, NULL, O_REPEAT},
                                         {"reprepare", no_argument, NULL, O_REPREP},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    memset(a, 0, sizeof *a);
    scene_opts_init(&a->so);
    int c;
    while ((c = getopt_long(argc, argv, "ht:o:", opts, NULL)) != -1) {
        int h = scene_opts_parse(&a->so, c, optarg);
        if (h < 0)
            return 1;
        if (h)
            continue;
        switch (c) {
        case 't':
            if (parse_u32(optarg, 0, UINT32_MAX, &a->step) < 0)
                return cli_error("-t: expected a step number, got '%s'", optarg);
            a->have_step = 1;
            break;
        case 'o':
            a->out = optarg;
            if (cli_path_arg("-o", optarg) < 0)
                return 2;
            break;
        case O_PNG16:
            a->png16 = 1;
            break;
        case O_REF:
            a->ref = 1;
            break;
        case O_REPREP:
            a->reprep = 1;
            break;
        case O_REPEAT:
            if (parse_u32(optarg, 1, 100000, &a->repeat) < 0)
                return cli_error("--repeat: expected 1..100000, got '%s'", optarg);
            break;
        case 'h':
            cli_usage(stdout, usage_text, scene_usage, usage_text2);
            return 0;
        default:
            cli_usage(stderr, usage_text, scene_usage, usage_text2);
            return 2;
        }
    }
    if (optind + 1 != argc || !a->out || !a->have_step) {
        cli_usage(stderr, usage_text, scene_usage, usage_text2);
        return 2;
    }
    a->store = argv[optind];
    return -1;
}

/* The float64 reference of the scene's view, to PNG.  The exit status. */
static int render_reference(const struct render_args *a, struct scene *sc)
{
    struct trex_err msg;
    double *img = malloc(sizeof(double) * 4 * sc->cam.width * sc->cam.height);
    struct trex_frame fr = {.width = sc->cam.width, .height = sc->cam.height};
    if (!img)
        return cli_error("out of memory");
    double t0 = trex_now();
    if (scene_reference(sc, a->step, sc->step, 4, &cli_interrupted, img, &msg) < 0 ||
        scene_write_png(sc, &fr, img, a->step, a->out, a->png16, &msg) < 0) {
        free(img);
        return cli_error("%s", msg.msg);
    }
    printf("%s: reference render of step %u, %ux%u, step %g / 4, in %.1f ms\n", a->out,
           a->step, sc->cam.width, sc->cam.height, sc->step, (trex_now() - t0) * 1e3);
    free(img);
    return 0;
}

/* The frame through the pipeline (1 + --repeat times), to PNG.  The exit
 * status. */
static int render_frame(const struct render_args *a, struct scene *sc)
{
    struct trex_err msg = {""};
    struct trex_pipe_opts po = {0};
    scene_pipe_opts(sc, &po);
    po.should_stop = cli_should_stop;
    struct trex_pipe_knobs kn = {.reread = a->reprep};
    po.knobs = &kn;
    /* across ranks: this rank's region only, composited below */
    int P = ranks_size(), me = ranks_rank();
    struct ranks_part part = {0};
    struct trex_pipe_frame fr = scene_frame(sc, a->step);
    if (P > 1) {
        if (ranks_failed(ranks_part_init(&part, sc, &fr, 1, &msg), &msg)) {
            ranks_part_free(&part);
            return 1;
        }
        po.bricks = part.mine;
        po.brick_work = part.work;
        po.exchange = ranks_exchange; /* each frame composited across the ranks */
        po.exchange_ctx = &part;
    }
    struct trex_pipe_still st;
    int r0 = trex_pipe_still(sc->s, &fr, 1, a->repeat, &po, &st, &msg), r = r0;
    if (P > 1 && (r = ranks_run_end(&part, r0, &msg)) < 0) { /* (every rank knows) */
        if (r0 == 0) /* (another rank failed) */
            trex_pipe_still_free(&st);
        ranks_part_free(&part);
        return cli_error("%s", msg.msg);
    }
    if (ranks_failed(r, &msg)) {
        if (r == 0)
            trex_pipe_still_free(&st);
        ranks_part_free(&part);
        return 1;
    }
    if (P > 1) {
        uint64_t sums[5] = {st.rendered, st.transparent, st.offscreen, st.clipped, st.samples};
        ranks_sum_u64(sums, 5);
        st.rendered = (uint32_t)sums[0], st.transparent = (uint32_t)sums[1];
        st.offscreen = (uint32_t)sums[2], st.clipped = (uint32_t)sums[3], st.samples = sums[4];
        uint64_t sent = part.bytes_sent;
        ranks_sum_u64(&sent, 1);
        ranks_part_free(&part);
        /* the bricks each rank read (its own only: their sum is one
         * process's) */
        static uint64_t read[4096]; /* (the compositing refuses more ranks) */
        memset(read, 0, sizeof read);
        read[me] = st.bytes_read / sc->g->payload_bytes;
        ranks_sum_u64(read, P < 4096 ? P : 4096);
        if (me != 0) { /* rank 0 writes */
            trex_pipe_still_free(&st);
            return 0;
        }
        st.empty_why[0] = 0; /* (a rank's part may be empty; the whole is rank 0's) */
        printf("%d ranks: composited across them, %.1f MB sent; bricks read per rank:", P,
               sent / 1e6);
        for (int q = 0; q < P && q < 4096; q++)
            printf(" %llu", (unsigned long long)read[q]);
        printf("\n");
    }
    if (st.notes[0])
        cli_warn("%s", st.notes);
    if (st.empty_why[0]) /* "frame 0 (step S): why" */
        cli_warn("%s shows nothing: %s", a->out, strchr(st.empty_why, ':') + 2);
    uint32_t repeat = a->repeat;
    if (repeat) {
        /* the repeats: entries 1..repeat */
        double *ms = st.wall_ms + 1, rms = trex_median(st.render_ms + 1, repeat),
               cms = trex_median(st.composite_ms + 1, repeat);
        double med = trex_median(ms, repeat);
        printf("repeat %u: median %.2f ms, min %.2f, max %.2f per frame; %.1f M samples/s "
               "(%u threads); render %.2f ms, composite %.2f ms (medians%s)\n",
               repeat, med, ms[0], ms[repeat - 1], st.samples / (med / 1e3) / 1e6, sc->threads,
               rms, cms, a->reprep ? "; preparation included" : "");
    }
    int rc = 0;
    if (scene_write_png(sc, &st.img, NULL, a->step, a->out, a->png16, &msg) < 0)
        rc = cli_error("%s", msg.msg);
    else
        printf("%s: step %u, %ux%u; %u of %u bricks rendered (%u transparent, %u off-screen, "
               "%u clipped); %.1f M samples; render %.1f ms, composite %.1f ms\n",
               a->out, a->step, sc->cam.width, sc->cam.height, st.rendered, sc->g->nbricks,
               st.transparent, st.offscreen, st.clipped, st.samples / 1e6, st.render_ms[repeat],
               st.composite_ms[repeat]);
    trex_pipe_still_free(&st);
    return rc;
}

int cmd_render(int argc, char **argv)
{
    struct render_args a;
    int rc = render_parse(argc, argv, &a);
    if (rc >= 0)
        return rc;
    struct trex_err e = {""};
    struct trex_store *s = NULL;
    if (ranks_failed(trex_store_open(a.store, &s, &e), &e)) {
        trex_store_close(s);
        return 1;
    }
    const struct trex_manifest *m = trex_store_manifest(s);
    struct scene sc;
    rc = 1;
    if (a.step >= m->steps)
        cli_error("%s: step %u does not exist (the store has steps 0..%u)", a.store, a.step,
                  m->steps - 1);
    else if (ranks_failed(scene_init(&sc, s, &a.so, &a.step, 1, &e), &e)) {
        scene_free(&sc);
    } else {
        cli_catch_signals();
        rc = !a.ref ? render_frame(&a, &sc) : ranks_rank() == 0 ? render_reference(&a, &sc) : 0;
        scene_free(&sc);
    }
    trex_store_close(s);
    return rc;
}
