/* trex accuracy: error against run time over a sweep of quality settings. */
#include "commands.h"
#include "scene.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char usage_text[] =
    "usage: trex accuracy STORE -t STEP [view and tf options] [--runs N] [--json]\n"
    "                     [--plot FILE.svg] [--renderer NAME[,NAME...]]\n"
    "\n"
    "Renders one view at a sweep of settings and measures each against the\n"
    "float64 reference (unbricked, no early termination, step = the finest\n"
    "sample distance of the sweep / 4):\n"
    "  sample distance   4, 2, 1, 1/2, 1/4, 1/8 of the smallest voxel spacing\n"
    "  early termination at opacity 0.95, 0.99, and off\n"
    "  pre-integration   off and on\n"
    "  bits              the store's, and 8 requantized from it for 12/16-bit stores\n"
    "                    (not for stores with missing values)\n"
    "  renderer          each of --renderer's list (default: the ray caster), e.g.\n"
    "                    --renderer raycast,slicer: one chart, one Pareto front\n"
    "For each it prints ms per frame (median of --runs, default 3, drawn from\n"
    "memory through the pipeline, one frame at a time), RMSE, max abs error and PSNR over premultiplied\n"
    "RGBA in [0, 1], and marks the Pareto front (no other setting is both\n"
    "faster and more accurate).  --plot writes the error-vs-time plot as SVG.\n"
    "Defaults: --size 128x128, and --step/--ert ignored (they are swept).\n"
    "\n";

#define MAX_RENDERERS 4

struct result {
    const struct trex_renderer_ops *rops; /* as asked */
    char renderer[32];                    /* as it drew (a fallback says so) */
    double step;      /* in units of the smallest spacing */
    double ert;
    int preint, bits;
    double ms, rmse, maxerr, psnr;
    uint64_t samples;
    int pareto, is_default;
};

static void svg(FILE *f, const struct result *r, size_t n)
{
    double tmin = INFINITY, tmax = 0, emin = INFINITY, emax = 0;
    for (size_t i = 0; i < n; i++) {
        tmin = fmin(tmin, r[i].ms), tmax = fmax(tmax, r[i].ms);
        double e = fmax(r[i].rmse, 1e-9);
        emin = fmin(emin, e), emax = fmax(emax, e);
    }
    double lt0 = floor(log10(tmin)), lt1 = ceil(log10(tmax)), le0 = floor(log10(emin)),
           le1 = ceil(log10(emax));
    if (lt1 <= lt0)
        lt1 = lt0 + 1;
    if (le1 <= le0)
        le1 = le0 + 1;
    const double W = 720, H = 480, L = 80, R = 20, T = 30, B = 60;
#define PX(ms) (L + (log10(ms) - lt0) / (lt1 - lt0) * (W - L - R))
#define PY(e) (T + (le1 - log10(fmax(e, 1e-9))) / (le1 - le0) * (H - T - B))
    fprintf(f, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%g\" height=\"%g\" "
               "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%%\" height=\"100%%\" "
               "fill=\"white\"/>\n", W, H);
    for (double d = lt0; d <= lt1; d++)
        fprintf(f, "<line x1=\"%.1f\" y1=\"%g\" x2=\"%.1f\" y2=\"%g\" stroke=\"#ddd\"/>"
                   "<text x=\"%.1f\" y=\"%g\" text-anchor=\"middle\">%g ms</text>\n",
                PX(pow(10, d)), T, PX(pow(10, d)), H - B, PX(pow(10, d)), H - B + 18, pow(10, d));
    for (double d = le0; d <= le1; d++)
        fprintf(f, "<line x1=\"%g\" y1=\"%.1f\" x2=\"%g\" y2=\"%.1f\" stroke=\"#ddd\"/>"
                   "<text x=\"%g\" y=\"%.1f\" text-anchor=\"end\">1e%g</text>\n",
                L, PY(pow(10, d)), W - R, PY(pow(10, d)), L - 6, PY(pow(10, d)) + 4, d);
    fprintf(f, "<text x=\"%g\" y=\"%g\" text-anchor=\"middle\">time per frame (log)</text>\n",
            (L + W - R) / 2, H - 15);
    fprintf(f, "<text x=\"15\" y=\"%g\" transform=\"rotate(-90 15 %g)\" text-anchor=\"middle\">"
               "RMSE vs float64 reference (log)</text>\n", (T + H - B) / 2, (T + H - B) / 2);
    /* the Pareto front, in order of time */
    size_t *idx = malloc(n * sizeof *idx), m = 0;
    for (size_t i = 0; i < n; i++)
        if (r[i].pareto)
            idx[m++] = i;
    for (size_t a = 1; a < m; a++)
        for (size_t b = a; b > 0 && r[idx[b - 1]].ms > r[idx[b]].ms; b--) {
            size_t t = idx[b];
            idx[b] = idx[b - 1];
            idx[b - 1] = t;
        }
    fprintf(f, "<polyline fill=\"none\" stroke=\"#d33\" stroke-width=\"1.5\" points=\"");
    for (size_t a = 0; a < m; a++)
        fprintf(f, "%.1f,%.1f ", PX(r[idx[a]].ms), PY(r[idx[a]].rmse));
    fprintf(f, "\"/>\n");
    free(idx);
    for (size_t i = 0; i < n; i++) {
        const char *col = r[i].preint ? "#2a6" : "#36c";
        int rad = r[i].bits == 8 ? 3 : 5, square = strcmp(r[i].renderer, "raycast") != 0;
        if (square)
            fprintf(f, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%d\" height=\"%d\" ",
                    PX(r[i].ms) - rad, PY(r[i].rmse) - rad, 2 * rad, 2 * rad);
        else
            fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%d\" ", PX(r[i].ms), PY(r[i].rmse),
                    rad);
        fprintf(f, "fill=\"%s\" stroke=\"%s\"><title>%s step %g ert %g %s %d bits: %.2f ms, "
                   "RMSE %.3g</title></%s>\n",
                r[i].pareto ? col : "none", col, r[i].renderer, r[i].step, r[i].ert,
                r[i].preint ? "preint" : "post", r[i].bits, r[i].ms, r[i].rmse,
                square ? "rect" : "circle");
        if (r[i].is_default)
            fprintf(f, "<text x=\"%.1f\" y=\"%.1f\">default</text>\n", PX(r[i].ms) + 7,
                    PY(r[i].rmse) - 7);
    }
    fprintf(f, "<text x=\"%g\" y=\"18\">filled: on the Pareto front (red line); blue: "
               "post-classification, green: pre-integrated; small: 8-bit; circle: raycast, "
               "square: another renderer (title)</text>\n</svg>\n", L);
#undef PX
#undef PY
}

/* What the command line asks for. */
struct acc_args {
    struct scene_opts so;
    const struct trex_renderer_ops *rend[MAX_RENDERERS];
    unsigned nrend;
    const char *store, *plot;
    uint32_t step, runs;
    int have_step, json;
};

/* -1: go on; else the exit status. */
static int acc_parse(int argc, char **argv, struct acc_args *a)
{
    enum { O_JSON = SO_LAST + 1, O_PLOT, O_RUNS };
    static const struct option opts[] = {SCENE_LONG_OPTS,
                                         {"json", no_argument, NULL, O_JSON},
                                         {"plot", required_argument, NULL, O_PLOT},
                                         {"runs", required_argument, NULL, O_RUNS},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    memset(a, 0, sizeof *a);
    scene_opts_init(&a->so);
    a->so.width = a->so.height = 128;
    a->runs = 3;
    int c;
    while ((c = getopt_long(argc, argv, "ht:", opts, NULL)) != -1) {
        if (c == SO_RENDERER) { /* a list: each name through the scene's parser */
            a->nrend = 0;
            for (const char *p = optarg;; p++) {
                size_t len = strcspn(p, ",");
                char name[64];
                snprintf(name, sizeof name, "%.*s", (int)(len < 63 ? len : 63), p);
                if (a->nrend == MAX_RENDERERS)
                    return cli_error("--renderer: at most %d renderers", MAX_RENDERERS);
                if (scene_opts_parse(&a->so, c, name) < 0)
                    return 2;
                for (unsigned i = 0; i < a->nrend; i++)
                    if (a->rend[i] == a->so.renderer)
                        return cli_error("--renderer: %s is named twice", name);
                a->rend[a->nrend++] = a->so.renderer;
                p += len;
                if (!*p)
                    break;
            }
            continue;
        }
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
        case O_JSON:
            a->json = 1;
            break;
        case O_PLOT:
            a->plot = optarg;
            if (cli_path_arg("--plot", optarg) < 0)
                return 2;
            break;
        case O_RUNS:
            if (parse_u32(optarg, 1, 1000, &a->runs) < 0)
                return cli_error("--runs: expected 1..1000, got '%s'", optarg);
            break;
        case 'h':
            fputs(usage_text, stdout);
            scene_usage(stdout);
            return 0;
        default:
            fputs(usage_text, stderr);
            scene_usage(stderr);
            return 2;
        }
    }
    if (optind + 1 != argc || !a->have_step) {
        fputs(usage_text, stderr);
        scene_usage(stderr);
        return 2;
    }
    a->store = argv[optind];
    if (!a->nrend)
        a->rend[a->nrend++] = trex_renderers[0];
    a->so.renderer = a->rend[0];
    return -1;
}

/* The sweep's settings. */
static const double sweep_steps[] = {4, 2, 1, 0.5, 0.25, 0.125}; /* x the smallest spacing */
static const double sweep_erts[] = {0.95, 0.99, 1};
#define NSTEPS (sizeof sweep_steps / sizeof sweep_steps[0])
#define NERTS (sizeof sweep_erts / sizeof sweep_erts[0])

static double smallest_spacing(const struct scene *sc)
{
    const double *sp = sc->vol.spacing;
    return fmin(sp[0], fmin(sp[1], sp[2]));
}

/* The error of img against ref into r. */
static void acc_error(const struct trex_frame *img, const double *ref, struct result *r)
{
    size_t np = (size_t)img->width * img->height * 4;
    double se = 0, mx = 0;
    for (size_t i = 0; i < np; i++) {
        double d = fabs((double)img->rgba[i] - ref[i]);
        se += d * d;
        mx = d > mx ? d : mx;
    }
    r->rmse = sqrt(se / np);
    r->maxerr = mx;
    r->psnr = r->rmse > 0 ? 20 * log10(1 / r->rmse) : INFINITY;
}

/* The settings that share bits, classification and ert -- one per sample
 * distance, r[si * NERTS] -- in one pipeline run, so that the step is read
 * and its bricks prepared once: each view a warm-up frame, then `runs`
 * from memory.  0, or -1 after printing the error. */
static int acc_group(const struct acc_args *a, const struct scene *sc, const double *ref,
                     struct result *r)
{
    struct trex_pipe_opts po = {0};
    scene_pipe_opts(sc, &po);
    po.should_stop = cli_should_stop;
    po.renderer = r->rops;
    po.q.ert = r->ert >= 1 ? 2 : (float)r->ert;
    po.q.preint = r->preint;
    po.requant8 = r->bits == 8 && sc->g->bits > 8;
    struct trex_pipe_frame views[NSTEPS];
    struct trex_pipe_still st[NSTEPS];
    for (size_t si = 0; si < NSTEPS; si++) {
        views[si] = scene_frame(sc, a->step);
        views[si].sample = r[si * NERTS].step * smallest_spacing(sc);
    }
    struct trex_err msg;
    if (trex_pipe_still(sc->s, views, NSTEPS, a->runs, &po, st, &msg) < 0)
        return cli_error("%s", msg.msg), -1;
    static char said[1024]; /* each note once, not once per run */
    if (st[0].notes[0] && strcmp(said, st[0].notes)) {
        cli_warn("%s", st[0].notes);
        snprintf(said, sizeof said, "%s", st[0].notes);
    }
    for (size_t si = 0; si < NSTEPS; si++) {
        struct result *rs = &r[si * NERTS];
        snprintf(rs->renderer, sizeof rs->renderer, "%s", st[si].renderer);
        rs->ms = trex_median(st[si].wall_ms + 1, a->runs);
        rs->samples = st[si].samples;
        acc_error(&st[si].img, ref, rs);
        trex_pipe_still_free(&st[si]);
    }
    return 0;
}

/* The reference (the finest step of the sweep / 4), then every setting,
 * into res (n entries).  0, or -1 after printing the error. */
static int acc_sweep(const struct acc_args *a, const struct scene *sc, struct result *res,
                     size_t n)
{
    size_t np = (size_t)sc->cam.width * sc->cam.height * 4;
    double *ref = malloc(sizeof(double) * np);
    if (!ref)
        return cli_error("out of memory"), -1;
    double t0 = trex_now(), rstep = sweep_steps[NSTEPS - 1] * smallest_spacing(sc);
    struct trex_err msg;
    int rc = scene_reference(sc, a->step, rstep, 4, &cli_interrupted, ref, &msg);
    if (rc < 0)
        cli_error("%s", msg.msg);
    else if (!a->json)
        fprintf(stderr, "reference: step %g / 4, %.1f s\n", rstep, trex_now() - t0);
    for (size_t k = 0; k < n; k++) {
        /* renderer, then bits, then classification, then step, then ert,
         * ert fastest */
        struct result *r = &res[k];
        size_t per = n / a->nrend, ri = k / per, ei = k % NERTS, si = k / NERTS % NSTEPS,
               pre = k / NERTS / NSTEPS % 2, bi = k % per / NERTS / NSTEPS / 2;
        r->rops = a->rend[ri];
        r->step = sweep_steps[si];
        r->ert = sweep_erts[ei];
        r->preint = (int)pre;
        r->bits = bi ? 8 : (int)sc->g->bits;
        r->is_default = sweep_steps[si] == 0.5 && sweep_erts[ei] == 0.99 && !pre && !bi && !ri;
    }
    /* one run per (bits, classification, ert): its first setting is at
     * step index 0, the others NERTS apart */
    for (size_t k = 0; rc == 0 && k < n; k += NSTEPS * NERTS)
        for (size_t ei = 0; rc == 0 && ei < NERTS; ei++)
            rc = acc_group(a, sc, ref, &res[k + ei]);
    free(ref);
    return rc < 0 ? -1 : 0;
}

/* A setting is on the Pareto front when no other is both faster and more
 * accurate. */
static void acc_pareto(struct result *res, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        res[i].pareto = 1;
        for (size_t j = 0; j < n; j++)
            if (j != i && res[j].ms <= res[i].ms && res[j].rmse <= res[i].rmse &&
                (res[j].ms < res[i].ms || res[j].rmse < res[i].rmse))
                res[i].pareto = 0;
    }
}

static void acc_print(const struct acc_args *a, const struct scene *sc, const struct result *res,
                      size_t n)
{
    double smin = smallest_spacing(sc);
    if (a->json) {
        printf("{\"store\": ");
        cli_json_str(stdout, a->store);
        printf(", \"step\": %u, \"size\": [%u, %u], \"runs\": %u, "
               "\"reference_step\": %g, \"threads\": %u, \"results\": [",
               a->step, sc->cam.width, sc->cam.height, a->runs,
               sweep_steps[NSTEPS - 1] * smin / 4, sc->threads);
        for (size_t i = 0; i < n; i++)
            printf("%s\n  {\"renderer\": \"%s\", \"step_voxels\": %g, \"ert\": %g, "
                   "\"preintegrate\": %s, \"bits\": %d, "
                   "\"ms\": %.3f, \"rmse\": %.6g, \"max_abs\": %.6g, \"psnr\": %.2f, "
                   "\"samples\": %llu, \"pareto\": %s, \"default\": %s}",
                   i ? "," : "", res[i].renderer, res[i].step, res[i].ert,
                   res[i].preint ? "true" : "false",
                   res[i].bits, res[i].ms, res[i].rmse, res[i].maxerr,
                   isfinite(res[i].psnr) ? res[i].psnr : 999.0,
                   (unsigned long long)res[i].samples, res[i].pareto ? "true" : "false",
                   res[i].is_default ? "true" : "false");
        printf("\n]}\n");
    } else {
        printf("%-8s %-8s %-5s %-7s %-4s %10s %10s %10s %8s %s\n", "renderer", "step/vx", "ert",
               "class", "bits", "ms/frame", "RMSE", "max abs", "PSNR", "");
        for (size_t i = 0; i < n; i++)
            printf("%-8s %-8g %-5g %-7s %-4d %10.2f %10.3g %10.3g %8.2f %s%s\n", res[i].renderer,
                   res[i].step, res[i].ert,
                   res[i].preint ? "preint" : "post", res[i].bits, res[i].ms, res[i].rmse,
                   res[i].maxerr, res[i].psnr, res[i].pareto ? "pareto" : "",
                   res[i].is_default ? " default" : "");
    }
}

int cmd_accuracy(int argc, char **argv)
{
    struct acc_args a;
    int rc = acc_parse(argc, argv, &a);
    if (rc >= 0)
        return rc;
    struct trex_err e;
    struct trex_store *s;
    if (trex_store_open(a.store, &s, &e) < 0)
        return cli_error("%s", e.msg);
    if (a.step >= trex_store_manifest(s)->steps) {
        trex_store_close(s);
        return cli_error("%s: step %u does not exist", a.store, a.step);
    }
    cli_catch_signals();
    struct scene sc;
    struct result *res = NULL;
    rc = 1;
    if (scene_init(&sc, s, &a.so, &a.step, 1, &e) < 0) {
        cli_error("%s", e.msg);
        goto out;
    }
    /* 8-bit rows requantized from 12/16 bits, except where the store has
     * missing values (the 8-bit map has no missing code) */
    int rows8 = sc.g->bits > 8 && !trex_store_manifest(s)->map.first;
    size_t n = NSTEPS * NERTS * 2 * (rows8 ? 2 : 1) * a.nrend;
    if (!(res = calloc(n, sizeof *res))) {
        cli_error("out of memory");
        goto out;
    }
    if (acc_sweep(&a, &sc, res, n) < 0)
        goto out;
    acc_pareto(res, n);
    acc_print(&a, &sc, res, n);
    if (a.plot) {
        char *tmp;
        FILE *f = cli_out_open(a.plot, &tmp);
        if (!f)
            goto out;
        svg(f, res, n);
        if (cli_out_commit(f, tmp, a.plot, 1) < 0)
            goto out;
    }
    rc = 0;
out:
    free(res);
    scene_free(&sc);
    trex_store_close(s);
    return rc;
}
