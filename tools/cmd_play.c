/* trex play: time-varying playback through the four-stage pipeline, with
 * the per-stage timing report and the bottleneck named. */
#include "commands.h"
#include "playfiles.h"
#include "pngout.h"
#include "ranks.h"
#include "scene.h"
#include "trex_pipeline.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char usage_text[] =
    "usage: trex play STORE [options]\n"
    "\n"
    "Plays a series of steps through four overlapped stages -- read (striped\n"
    "io_uring readers into a ring of K+1 steps), render (brick tasks on a pool\n"
    "of threads), composite (band threads) and sink (frames out, in order) --\n"
    "and prints how busy each stage was and which one limits the frame rate.\n"
    "Bricks that are transparent under the transfer function, off-screen or\n"
    "removed by --clip in every frame of a step are neither read nor rendered.\n"
    "Under mpirun each rank plays its own region of the bricks, a fifth\n"
    "stage (network) composites every frame across the ranks, and rank 0\n"
    "writes it and reports every rank's stages, min / median / max over the\n"
    "ranks, and the rank and stage that limit playback (docs/RANKS.md).\n"
    "Each frame equals `trex render` of the same step and view.\n"
    "\n"
    "frames:\n"
    "  --steps LIST          steps, as comma-separated A:B[:S] (A to B inclusive,\n"
    "                        every S; A > B counts down) or single steps, e.g.\n"
    "                        0:9,3,7:5 (default: all steps in order)\n"
    "  --reverse             B down to A\n"
    "  --loop N              play the steps N times (default 1)\n"
    "  --orbit DEG           turn the eye DEG degrees per frame around --at,\n"
    "                        about --up\n"
    "  --camera-path FILE    keyframes, one per line: eye X,Y,Z [at X,Y,Z]\n"
    "                        [up X,Y,Z]; frames are spread evenly along the\n"
    "                        path, linearly interpolated ('#' starts a comment)\n"
    "  --target-ms T         adaptive: each frame's sample distance is chosen to\n"
    "                        hold the render stage at T ms per frame (from 1x to\n"
    "                        13x --step, in quarter octaves); the report gives the\n"
    "                        distances used and, with --accuracy, their error\n"
    "  --accuracy FILE.json  `trex accuracy --json` of this store: the error the\n"
    "                        adaptive distances cost, interpolated from its sweep\n"
    "  --probe X,Y,Z         a data probe (repeatable, up to 16): a marker drawn at the\n"
    "                        point in every frame and its value per frame in --report\n"
    "                        (as trex probe gives it)\n"
    "  --interactive-step D  progressive refinement: frames whose camera moves\n"
    "                        use sample distance D; when the camera stops, the\n"
    "                        same view follows again at the full --step\n"
    "\n";
static const char usage_text2[] =
    "playback:\n"
    "  --fps F               hand frames out no faster than F per second; frames\n"
    "                        more than one period late are counted as late\n"
    "  --drop                with --fps: late frames are skipped (and counted)\n"
    "  --keep-going          a brick that cannot be read (I/O error, checksum)\n"
    "                        is left out of its frame, which is reported as\n"
    "                        damaged; without it playback stops with the error\n"
    "  --ring K              the reader holds K+1 steps (default 2)\n"
    "  --in-flight F         frames in flight between render and sink (default 3)\n"
    "  --io-engine E         io_uring (default), libaio or pread\n"
    "  --buffered            no O_DIRECT\n"
    "  --numa auto|off       auto (default): on a machine of several memory nodes\n"
    "                        the bricks are split among the nodes, each brick's\n"
    "                        ring memory on its node, the render threads pinned\n"
    "                        to the nodes taking their node's bricks first; off:\n"
    "                        one node, nothing pinned\n"
    "output:\n"
    "  -o, --output DIR      write frame_NNNNNN.png there (N: the frame number;\n"
    "                        each under a temporary name, then renamed)\n"
    "  --y4m FILE            YUV4MPEG2 4:4:4 (BT.601, studio range) to FILE, '-'\n"
    "                        for stdout: trex play ... --y4m - | ffmpeg -i - out.mp4\n"
    "                        (without -o or --y4m frames are made and dropped)\n"
    "  --report FILE.json    the stage-timing report as JSON (see docs/PIPELINE.md)\n"
    "  --trace FILE.json     a Chrome trace-event file (Perfetto, chrome://tracing):\n"
    "                        one track per thread, one slice per task\n"
    "  -q, --quiet           no progress bar and no table\n"
    "benchmarks and tests:\n"
    "  --test-check-nodes    ask the kernel where each brick's ring memory is\n"
    "                        (move_pages) and report pages not on its node\n"
    "  --read-only           the read stage alone: bricks are read (and checked) as\n"
    "                        for playback, nothing is rendered or written\n"
    "  --test-slow STAGE:MS[@RANK]  make read, render, composite, network or sink\n"
    "                        sleep MS per frame (on that rank only, under mpirun)\n";

enum { MAX_PROBES = 16 };

struct play {
    const char *outdir;
    FILE *y4m;
    const char *y4m_path; /* for messages */
    uint8_t *yuv;
    uint8_t *rgba;        /* --background none: each frame's PNG pixels */
    /* --probe: points, each frame's values there, markers drawn into a copy */
    struct trex_store *s;
    unsigned nprobe;
    double probe[MAX_PROBES][3];
    struct trex_probe *probed;   /* total * nprobe */
    uint8_t *marked;             /* W * H * 3 */
    /* --legend, --label, --title: drawn on a float copy, then over bg */
    const struct annot *annot;
    struct trex_frame afr;
    uint8_t *argb;
    float bg[3];
    int y4m_head;
    uint32_t W, H;
    double fps;
    int tty, quiet;
    double t0, last;
    uint64_t total, written;
    double *sample, *render_ms;  /* per frame handed out */
    struct damaged {
        uint64_t frame;
        uint32_t step;
        char why[320];
    } *dmg;
    size_t ndmg;
    int others_rank;             /* across MPI ranks, not rank 0: nothing is written */
};

static int write_y4m(struct play *pl, const uint8_t *rgb, struct trex_err *e)
{
    size_t n = (size_t)pl->W * pl->H;
    if (!pl->y4m_head) {
        unsigned fn = pl->fps > 0 ? (unsigned)lrint(pl->fps * 1000) : 25000;
        fprintf(pl->y4m, "YUV4MPEG2 W%u H%u F%u:1000 Ip A1:1 C444\n", pl->W, pl->H, fn);
        pl->y4m_head = 1;
    }
    uint8_t *Y = pl->yuv, *U = Y + n, *V = U + n;
    for (size_t i = 0; i < n; i++) {
        double r = rgb[3 * i] / 255.0, g = rgb[3 * i + 1] / 255.0, b = rgb[3 * i + 2] / 255.0;
        Y[i] = (uint8_t)lrint(16 + 65.481 * r + 128.553 * g + 24.966 * b);
        U[i] = (uint8_t)lrint(128 - 37.797 * r - 74.203 * g + 112.0 * b);
        V[i] = (uint8_t)lrint(128 + 112.0 * r - 93.786 * g - 18.214 * b);
    }
    if (fputs("FRAME\n", pl->y4m) < 0 || fwrite(pl->yuv, 1, 3 * n, pl->y4m) != 3 * n ||
        fflush(pl->y4m) != 0) {
        trex_err_set(e, 0, "%s: cannot write: %s", pl->y4m_path, strerror(errno));
        return -EIO;
    }
    return 0;
}

/* A probe's marker: a cross of 9 pixels each way, white on a black rim,
 * where the point projects (none when it is behind the eye or off the
 * frame). */
static void draw_marker(uint8_t *px, unsigned ch, uint32_t W, uint32_t H, double x, double y)
{
    if (!(x >= -8 && x < W + 8.0 && y >= -8 && y < H + 8.0))
        return;
    long cx = lrint(x - 0.5), cy = lrint(y - 0.5);
    for (int pass = 0; pass < 2; pass++) /* the rim, then the cross */
        for (long d = -4; d <= 4; d++)
            for (long o = -(1 - pass); o <= 1 - pass; o++) {
                long pts[2][2] = {{cx + d, cy + o}, {cx + o, cy + d}};
                for (int k = 0; k < 2; k++) {
                    long qx = pts[k][0], qy = pts[k][1];
                    if (qx < 0 || qy < 0 || qx >= (long)W || qy >= (long)H)
                        continue;
                    uint8_t *q = px + ((size_t)qy * W + (size_t)qx) * ch;
                    memset(q, pass ? 255 : 0, 3);
                    if (ch == 4)
                        q[3] = 255;
                }
            }
}

/* The probes' values for this frame, and their markers on a copy of the
 * frame (rgb) and on the RGBA one (--background none). */
static int probe_frame(struct play *pl, const struct trex_pipe_out *o, const uint8_t **rgb,
                       struct trex_err *e)
{
    struct trex_camera c = o->frame->cam;
    int cam_ok = trex_camera_init(&c, e) == 0;
    memcpy(pl->marked, *rgb, (size_t)pl->W * pl->H * 3);
    for (unsigned k = 0; k < pl->nprobe; k++) {
        int r = trex_store_probe(pl->s, o->frame->step, pl->probe[k],
                                 &pl->probed[o->index * pl->nprobe + k], &cli_interrupted, e);
        if (r < 0)
            return r;
        double x, y;
        if (cam_ok && trex_camera_project(&c, pl->probe[k], &x, &y)) {
            draw_marker(pl->marked, 3, pl->W, pl->H, x, y);
            if (pl->rgba)
                draw_marker(pl->rgba, 4, pl->W, pl->H, x, y);
        }
    }
    *rgb = pl->marked;
    return 0;
}

/* Each frame as the pipeline hands it (across ranks, composited by the
 * network stage: rank 0 writes it). */
static int sink(void *ctx, const struct trex_pipe_out *o, struct trex_err *e)
{
    struct play *pl = ctx;
    if (pl->others_rank)
        return 0;
    const uint8_t *rgb = o->rgb;
    const struct trex_frame *img = o->img;
    if (pl->annot) {
        memcpy(pl->afr.rgba, o->img->rgba, sizeof(float) * 4 * pl->W * pl->H);
        annot_draw(&pl->afr, pl->annot, o->frame->step);
        trex_frame_to_rgb(&pl->afr, pl->bg, 0, pl->argb);
        rgb = pl->argb;
        img = &pl->afr;
    }
    if (pl->rgba)
        trex_frame_to_rgba(img, 0, pl->rgba);
    if (pl->nprobe) {
        int rc = probe_frame(pl, o, &rgb, e);
        if (rc < 0)
            return rc;
    }
    if (o->damaged) {
        struct damaged *d = realloc(pl->dmg, (pl->ndmg + 1) * sizeof *d);
        if (d) {
            pl->dmg = d;
            d[pl->ndmg].frame = o->index;
            d[pl->ndmg].step = o->frame->step;
            snprintf(d[pl->ndmg].why, sizeof d[pl->ndmg].why, "%s", o->why);
            pl->ndmg++;
        }
        cli_warn("frame %llu (step %u) is damaged: %s", (unsigned long long)o->index,
                 o->frame->step, o->why);
    }
    if (pl->outdir) {
        char path[4096];
        snprintf(path, sizeof path, "%s/frame_%06llu.png", pl->outdir,
                 (unsigned long long)o->index);
        int rc = pl->rgba ? png_write(path, pl->W, pl->H, 0, 4, pl->rgba, e)
                          : png_write_rgb(path, pl->W, pl->H, 0, rgb, e);
        if (rc < 0)
            return rc;
    }
    if (pl->y4m) {
        int rc = write_y4m(pl, rgb, e);
        if (rc < 0)
            return rc;
    }
    pl->sample[o->index] = o->sample;
    pl->render_ms[o->index] = o->render_ms;
    pl->written++;
    double t = trex_now();
    if (pl->tty && !pl->quiet && (t - pl->last >= 0.2 || pl->written == pl->total)) {
        pl->last = t;
        double el = t - pl->t0, frac = (double)pl->written / (double)pl->total;
        fprintf(stderr,
                "\rplay: frame %llu/%llu (step %u)  %6.1f frames/s  %6.2f GB/s  ETA %4.0fs ",
                (unsigned long long)pl->written, (unsigned long long)pl->total, o->frame->step,
                el > 0 ? pl->written / el : 0.0, el > 0 ? o->bytes_read / el / 1e9 : 0.0,
                frac > 0 ? el / frac - el : 0.0);
    }
    return 0;
}

/* The RMSE `trex accuracy --json` measured at a sample distance of v
 * voxels, for early termination `ert` and pre-integration `pre`: log-log
 * interpolation between the sweep's distances, clamped at its ends; NAN
 * when the file has no matching rows.  The rows of the store's own bit
 * depth (the highest in the file) are used. */
static double acc_rmse(const struct cli_acc_row *r, size_t n, double vox, double ert, int pre)
{
    int bits = 0;
    double best_ert = INFINITY;
    for (size_t i = 0; i < n; i++)
        bits = r[i].bits > bits ? r[i].bits : bits;
    for (size_t i = 0; i < n; i++)
        if (r[i].bits == bits && r[i].pre == pre &&
            fabs(r[i].ert - ert) < fabs(best_ert - ert))
            best_ert = r[i].ert;
    double lo_v = 0, lo_e = NAN, hi_v = INFINITY, hi_e = NAN;
    for (size_t i = 0; i < n; i++) {
        if (r[i].bits != bits || r[i].pre != pre || r[i].ert != best_ert || !(r[i].rmse > 0))
            continue;
        if (r[i].vox <= vox && r[i].vox >= lo_v)
            lo_v = r[i].vox, lo_e = r[i].rmse;
        if (r[i].vox >= vox && r[i].vox <= hi_v)
            hi_v = r[i].vox, hi_e = r[i].rmse;
    }
    if (isnan(lo_e))
        return hi_e; /* finer than the sweep: its finest */
    if (isnan(hi_e) || hi_v == lo_v)
        return lo_e; /* coarser than the sweep: its coarsest */
    double u = log(vox / lo_v) / log(hi_v / lo_v);
    return exp(log(lo_e) + u * (log(hi_e) - log(lo_e)));
}

/* STAGE:MS, or STAGE:MS@RANK (that rank only, across MPI ranks). */
static int parse_slow(const char *s, double slow[TREX_STAGES])
{
    const char *colon = strchr(s, ':');
    if (!colon)
        return -EINVAL;
    char num[64];
    const char *at = strchr(colon, '@');
    size_t nl = at ? (size_t)(at - colon - 1) : strlen(colon + 1);
    if (nl >= sizeof num)
        return -EINVAL;
    memcpy(num, colon + 1, nl);
    num[nl] = 0;
    uint32_t rank = 0;
    if (at && parse_u32(at + 1, 0, UINT32_MAX, &rank) < 0)
        return -EINVAL;
    for (int st = 0; st < TREX_STAGES; st++) {
        const char *n = trex_stage_name(st);
        if (strlen(n) == (size_t)(colon - s) && !strncmp(s, n, (size_t)(colon - s))) {
            double ms;
            if (parse_double(num, &ms) < 0 || !(ms >= 0) || ms > 1e6)
                return -EINVAL;
            if (!at || rank == (uint32_t)ranks_rank())
                slow[st] = ms;
            return 0;
        }
    }
    return -EINVAL;
}

/* A comma-separated list of "A", "A:B" or "A:B:S" (A > B counts down):
 * the steps in order, appended to *list.  0 or -EINVAL. */
static int parse_steps(const char *s, uint32_t last, uint32_t **list, uint64_t *n)
{
    char *copy = strdup(s), *save = NULL;
    if (!copy)
        return -ENOMEM;
    int rc = 0;
    for (char *seg = strtok_r(copy, ",", &save); seg && !rc; seg = strtok_r(NULL, ",", &save)) {
        char *p1 = strchr(seg, ':'), *p2 = p1 ? strchr(p1 + 1, ':') : NULL;
        if (p1)
            *p1++ = 0;
        if (p2)
            *p2++ = 0;
        uint32_t a, b, st = 1;
        if (parse_u32(seg, 0, last, &a) < 0 || (p1 && parse_u32(p1, 0, last, &b) < 0) ||
            (p2 && parse_u32(p2, 1, UINT32_MAX, &st) < 0)) {
            rc = -EINVAL;
            break;
        }
        if (!p1)
            b = a;
        uint64_t k = (a <= b ? b - a : a - b) / st + 1;
        if (*n + k > 1000000) {
            rc = -E2BIG;
            break;
        }
        uint32_t *l = realloc(*list, (*n + k) * sizeof *l);
        if (!l) {
            rc = -ENOMEM;
            break;
        }
        *list = l;
        for (uint64_t i = 0; i < k; i++)
            l[(*n)++] = a <= b ? a + (uint32_t)(i * st) : a - (uint32_t)(i * st);
    }
    free(copy);
    return rc;
}

/* Adaptive playback: what the sample distances were and cost. */
struct adapt {
    int on;
    double target, base, smed, smin, smax, rmed, emed, emax;
    const char *from;
};

static void adapt_summary(struct adapt *a, const struct play *pl, uint64_t n, double target,
                          double base, double smin_spacing, const struct cli_acc_row *acc,
                          size_t nacc, const char *from, double ert, int pre)
{
    memset(a, 0, sizeof *a);
    a->on = target > 0;
    a->target = target;
    a->base = base;
    a->from = from;
    a->emed = a->emax = NAN;
    double *v = malloc(3 * (n ? n : 1) * sizeof *v), *r = v + n, *e = r + n;
    if (!v)
        return;
    size_t k = 0;
    for (uint64_t i = 0; i < n; i++)
        if (!isnan(pl->sample[i])) {
            v[k] = pl->sample[i];
            r[k] = pl->render_ms[i];
            e[k] = acc ? acc_rmse(acc, nacc, v[k] / smin_spacing, ert >= 1 ? 1 : ert, pre) : NAN;
            k++;
        }
    if (k) {
        a->smin = a->smax = v[0];
        for (size_t i = 0; i < k; i++) {
            a->smin = v[i] < a->smin ? v[i] : a->smin;
            a->smax = v[i] > a->smax ? v[i] : a->smax;
            a->emax = i == 0 || e[i] > a->emax ? e[i] : a->emax;
        }
        a->smed = trex_median(v, k);
        a->rmed = trex_median(r, k);
        a->emed = acc ? trex_median(e, k) : NAN;
    }
    free(v);
}

static void json_num_or_null(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, "%.6g", v);
    else
        fprintf(f, "null");
}

static void json_stage(FILE *f, const struct trex_pipe_report *r, int s)
{
    const struct trex_pipe_stage_report *st = &r->st[s];
    fprintf(f,
            "    \"%s\": {\"threads\": %u, \"busy_ms\": %.3f, \"starved_ms\": %.3f, "
            "\"blocked_ms\": %.3f, \"busy_fraction\": %.4f, \"ms_per_frame_median\": %.3f, "
            "\"ms_per_frame_p95\": %.3f, \"frames\": %llu}",
            trex_stage_name(s), st->threads, st->busy * 1e3, st->starved * 1e3,
            st->blocked * 1e3, r->busy_frac[s], st->ms_median, st->ms_p95,
            (unsigned long long)st->frames);
}

static void json_rstat(FILE *f, const char *name, const struct trex_ranks_stat *x, double unit)
{
    fprintf(f, "\"%s\": {\"min\": %.6g, \"median\": %.6g, \"max\": %.6g, \"max_rank\": %d}", name,
            x->min * unit, x->median * unit, x->max * unit, x->max_rank);
}

/* Across ranks: each stage over the ranks, and each rank's numbers. */
static void json_ranks(FILE *f, const struct trex_ranks_report *rr,
                       const struct trex_pipe_report *all)
{
    fprintf(f, ",\n  \"ranks\": {\n    \"n\": %u,\n    \"limit\": {\"rank\": %d, \"stage\": \"%s\"},\n"
               "    \"imbalance\": %s,\n    \"stages\": {",
            rr->n, rr->limit_rank, trex_stage_name(rr->limit_stage),
            rr->imbalance ? "true" : "false");
    for (int s = 0; s < TREX_STAGES; s++) {
        fprintf(f, "%s\n      \"%s\": {", s ? "," : "", trex_stage_name(s));
        json_rstat(f, "busy_fraction", &rr->busy[s], 1);
        fprintf(f, ", ");
        json_rstat(f, "ms_per_frame", &rr->ms[s], 1);
        fprintf(f, "}");
    }
    fprintf(f, "\n    },\n    ");
    json_rstat(f, "bytes_read", &rr->bytes_read, 1);
    fprintf(f, ",\n    ");
    json_rstat(f, "bricks_read", &rr->bricks_read, 1);
    fprintf(f, ",\n    ");
    json_rstat(f, "bytes_sent_per_frame", &rr->sent_per_frame, 1);
    fprintf(f, ",\n    ");
    json_rstat(f, "bytes_received_per_frame", &rr->received_per_frame, 1);
    fprintf(f, ",\n    \"per_rank\": [");
    for (unsigned q = 0; q < rr->n; q++) {
        const struct trex_pipe_report *x = &all[q];
        fprintf(f,
                "%s\n      {\"rank\": %u, \"frames\": %llu, \"bytes_read\": %llu, "
                "\"bricks_read\": %llu, \"bricks_skipped\": %llu, \"bytes_sent\": %llu, "
                "\"bytes_received\": %llu, \"samples\": %llu, \"wall_s\": %.6f, \"busy_fraction\": {",
                q ? "," : "", q, (unsigned long long)x->frames_done,
                (unsigned long long)x->bytes_read, (unsigned long long)x->bricks_read,
                (unsigned long long)x->bricks_skipped, (unsigned long long)x->net_sent,
                (unsigned long long)x->net_received, (unsigned long long)x->samples, x->wall);
        for (int s = 0; s < TREX_STAGES; s++)
            fprintf(f, "%s\"%s\": %.4f", s ? ", " : "", trex_stage_name(s), x->busy_frac[s]);
        fprintf(f, "}}");
    }
    fprintf(f, "\n    ]\n  }");
}

static int write_report(const char *path, const char *store, const struct trex_pipe_report *r,
                        const struct play *pl, const struct trex_pipe_frame *frames,
                        const struct adapt *ad, const struct trex_ranks_report *rr,
                        const struct trex_pipe_report *all, double pre)
{
    char *tmp;
    FILE *f = cli_out_open(path, &tmp);
    if (!f)
        return -1;
    fprintf(f, "{\n  \"store\": ");
    cli_json_str(f, store);
    fprintf(f,
            ",\n  \"frames\": %llu,\n  \"frames_total\": %llu,\n  \"frames_late\": %llu,\n"
            "  \"frames_dropped\": %llu,\n  \"frames_damaged\": %llu,\n  \"interrupted\": %s,\n"
            "  \"bytes_read\": %llu,\n  \"bricks_read\": %llu,\n  \"bricks_skipped\": %llu,\n"
            "  \"bricks_clipped\": %llu,\n  \"samples\": %llu,\n  \"wall_s\": %.6f,\n"
            "  \"frames_per_s\": %.4f,\n  \"read_gb_per_s\": %.4f,\n  \"ring_steps\": %u,\n"
            "  \"startup_s\": %.6f,\n  \"first_frame_s\": %.6f,\n  \"first_frame_from_command_s\": %.6f,\n"
            "  \"stages\": {\n",
            (unsigned long long)r->frames_done, (unsigned long long)r->frames_total,
            (unsigned long long)r->frames_late, (unsigned long long)r->frames_dropped,
            (unsigned long long)r->frames_damaged, r->interrupted ? "true" : "false",
            (unsigned long long)r->bytes_read, (unsigned long long)r->bricks_read,
            (unsigned long long)r->bricks_skipped, (unsigned long long)r->bricks_clipped,
            (unsigned long long)r->samples, r->wall,
            r->wall > 0 ? (r->frames_done + r->frames_dropped) / r->wall : 0,
            r->wall > 0 ? r->bytes_read / r->wall / 1e9 : 0, r->ring_steps, r->startup_s,
            r->first_frame_s, r->first_frame_s > 0 ? r->first_frame_s + pre : 0);
    for (int s = 0; s < TREX_STAGES; s++) {
        json_stage(f, r, s);
        fprintf(f, s + 1 < TREX_STAGES ? ",\n" : "\n");
    }
    fprintf(f, "  },\n  \"bottleneck\": \"%s\",\n  \"paced\": %s,\n  \"verdict\": ",
            trex_stage_name(rr ? rr->limit_stage : r->bottleneck), r->paced ? "true" : "false");
    cli_json_str(f, rr ? rr->verdict : r->verdict);
    fprintf(f, ",\n  \"numa\": {\"nodes\": %u, \"pages_checked\": %llu, \"pages_misplaced\": %llu, "
               "\"per_node\": [",
            r->nnodes, (unsigned long long)r->pages_checked,
            (unsigned long long)r->pages_misplaced);
    for (unsigned k = 0; k < r->nnodes && r->nnodes > 1; k++) {
        const struct trex_pipe_node_report *n = &r->node[k];
        fprintf(f,
                "%s\n    {\"node\": %d, \"workers\": %u, \"bytes_read\": %llu, \"bricks_local\": %llu, "
                "\"bricks_remote\": %llu, \"rows_local\": %llu, \"rows_remote\": %llu}",
                k ? "," : "", n->node, n->workers, (unsigned long long)n->bytes_read,
                (unsigned long long)n->bricks_local, (unsigned long long)n->bricks_remote,
                (unsigned long long)n->rows_local, (unsigned long long)n->rows_remote);
    }
    fprintf(f, "%s]}", r->nnodes > 1 ? "\n  " : "");
    if (rr)
        json_ranks(f, rr, all);
    fprintf(f, ",\n  \"probes\": [");
    for (unsigned k = 0; k < pl->nprobe; k++) {
        fprintf(f, "%s\n    {\"at\": [%.17g, %.17g, %.17g], \"values\": [", k ? "," : "",
                pl->probe[k][0], pl->probe[k][1], pl->probe[k][2]);
        for (uint64_t i = 0; i < pl->total; i++) {
            const struct trex_probe *p = &pl->probed[i * pl->nprobe + k];
            fprintf(f, p->missing ? "%snull" : "%s%.17g", i ? ", " : "", p->value);
        }
        fprintf(f, "], \"error_bounds\": [");
        for (uint64_t i = 0; i < pl->total; i++)
            fprintf(f, "%s%.17g", i ? ", " : "", pl->probed[i * pl->nprobe + k].bound);
        fprintf(f, "]}");
    }
    fprintf(f, "%s]", pl->nprobe ? "\n  " : "");
    fprintf(f, ",\n  \"notes\": ");
    cli_json_str(f, r->notes);
    fprintf(f, ",\n  \"frames_empty\": %llu,\n  \"empty_why\": ",
            (unsigned long long)r->frames_empty);
    cli_json_str(f, r->empty_why);
    fprintf(f, ",\n  \"renderer\": {\"name\": ");
    cli_json_str(f, r->renderer);
    fprintf(f, ", \"device\": ");
    cli_json_str(f, r->rcount.device);
    fprintf(f, ", \"uploads\": %llu, \"upload_bytes\": %llu, \"slices\": %llu}",
            (unsigned long long)r->rcount.uploads, (unsigned long long)r->rcount.upload_bytes,
            (unsigned long long)r->rcount.slices);
    fprintf(f, ",\n  \"damaged\": [");
    for (size_t i = 0; i < pl->ndmg; i++) {
        fprintf(f, "%s\n    {\"frame\": %llu, \"step\": %u, \"why\": ", i ? "," : "",
                (unsigned long long)pl->dmg[i].frame, pl->dmg[i].step);
        cli_json_str(f, pl->dmg[i].why);
        fprintf(f, "}");
    }
    fprintf(f, "%s],\n  \"refined_frames\": [", pl->ndmg ? "\n  " : "");
    int first = 1;
    for (uint64_t i = 0; i < r->frames_total; i++)
        if (frames[i].refined) {
            fprintf(f, "%s%llu", first ? "" : ", ", (unsigned long long)i);
            first = 0;
        }
    fprintf(f, "],\n  \"adaptive\": ");
    if (ad->on) {
        fprintf(f, "{\"target_ms\": %.6g, \"step\": %.6g, \"sample_median\": %.6g, "
                   "\"sample_min\": %.6g, \"sample_max\": %.6g, \"render_ms_median\": %.6g, "
                   "\"rmse_median\": ",
                ad->target, ad->base, ad->smed, ad->smin, ad->smax, ad->rmed);
        json_num_or_null(f, ad->emed);
        fprintf(f, ", \"rmse_max\": ");
        json_num_or_null(f, ad->emax);
        fprintf(f, ", \"accuracy_file\": ");
        if (ad->from)
            cli_json_str(f, ad->from);
        else
            fprintf(f, "null");
        fprintf(f, "}");
    } else
        fprintf(f, "null");
    fprintf(f, "\n}\n");
    return cli_out_commit(f, tmp, path, 1);
}

/* The trace (across ranks: every rank calls it, rank 0 writes; path NULL
 * on the others). */
static int write_trace(const char *path, const struct trex_pipe_report *r,
                       const struct ranks_part *rp)
{
    char *tmp = NULL;
    FILE *f = path ? cli_out_open(path, &tmp) : NULL;
    if (rp) {
        int rc = ranks_write_trace(rp, r, f);
        if (!path)
            return 0;
        if (!f)
            return -1;
        if (rc < 0 && rc != -EIO) {
            cli_error("%s: cannot write the trace: %s", path, strerror(-rc));
            return cli_out_commit(f, tmp, path, 0);
        }
        return cli_out_commit(f, tmp, path, 1);
    }
    if (!f)
        return -1;
    int rc = trex_pipe_write_trace(r, f);
    if (rc < 0 && rc != -EIO) { /* a write error: the commit says which */
        cli_error("%s: cannot write the trace: %s", path, strerror(-rc));
        return cli_out_commit(f, tmp, path, 0);
    }
    return cli_out_commit(f, tmp, path, 1);
}

/* Across ranks: every stage over the ranks, what they read and sent. */
static void print_ranks(FILE *f, const struct trex_ranks_report *rr)
{
    fprintf(f, "over the %u ranks (the stages above are rank 0's):\n", rr->n);
    fprintf(f, "%-10s %6s %6s %6s %5s  %9s %9s %9s\n", "stage", "busy%", "median", "max",
            "rank", "ms/frame", "median", "max");
    for (int s = 0; s < TREX_STAGES; s++) {
        const struct trex_ranks_stat *b = &rr->busy[s], *m = &rr->ms[s];
        if (s == TREX_STAGE_NETWORK || b->max > 0 || m->max > 0)
            fprintf(f, "%-10s %6.1f %6.1f %6.1f %5d  %9.2f %9.2f %9.2f\n", trex_stage_name(s),
                    100 * b->min, 100 * b->median, 100 * b->max, b->max_rank, m->min, m->median,
                    m->max);
    }
    fprintf(f,
            "network: %.3f MB sent, %.3f MB received per frame (median over the ranks; max "
            "%.3f, %.3f); read per rank %.1f / %.1f / %.1f MB, %.0f / %.0f / %.0f bricks "
            "(min / median / max)\n",
            rr->sent_per_frame.median / 1e6, rr->received_per_frame.median / 1e6,
            rr->sent_per_frame.max / 1e6, rr->received_per_frame.max / 1e6,
            rr->bytes_read.min / 1e6, rr->bytes_read.median / 1e6, rr->bytes_read.max / 1e6,
            rr->bricks_read.min, rr->bricks_read.median, rr->bricks_read.max);
}

static void print_table(FILE *f, const struct trex_pipe_report *r,
                        const struct trex_ranks_report *rr, double pre)
{
    fprintf(f, "%-10s %7s %10s %8s %6s %8s %8s  %s\n", "stage", "threads", "ms/frame", "p95",
            "busy%", "starved%", "blocked%", "throughput");
    for (int s = 0; s < TREX_STAGES; s++) {
        const struct trex_pipe_stage_report *st = &r->st[s];
        if (!st->threads) /* (the network stage, on one process) */
            continue;
        double denom = st->threads * r->wall;
        char thr[64];
        if (s == TREX_STAGE_READ)
            snprintf(thr, sizeof thr, "%.1f MB/s", r->wall > 0 ? r->bytes_read / r->wall / 1e6 : 0);
        else
            snprintf(thr, sizeof thr, "%.2f frames/s", r->wall > 0 ? st->frames / r->wall : 0);
        fprintf(f, "%-10s %7u %10.2f %8.2f %6.1f %8.1f %8.1f  %s\n", trex_stage_name(s),
                st->threads, st->ms_median, st->ms_p95, 100 * r->busy_frac[s],
                denom > 0 ? 100 * st->starved / denom : 0, denom > 0 ? 100 * st->blocked / denom : 0,
                thr);
    }
    fprintf(f,
            "frames %llu of %llu (%llu late, %llu dropped, %llu damaged) in %.2f s = %.2f "
            "frames/s; read %.1f MB (%.1f MB/s; %llu bricks, %llu left unread",
            (unsigned long long)r->frames_done, (unsigned long long)r->frames_total,
            (unsigned long long)r->frames_late, (unsigned long long)r->frames_dropped,
            (unsigned long long)r->frames_damaged, r->wall,
            r->wall > 0 ? (r->frames_done + r->frames_dropped) / r->wall : 0, r->bytes_read / 1e6,
            r->wall > 0 ? r->bytes_read / r->wall / 1e6 : 0, (unsigned long long)r->bricks_read,
            (unsigned long long)r->bricks_skipped);
    if (r->bricks_clipped)
        fprintf(f, "; %llu brick-frames clipped away", (unsigned long long)r->bricks_clipped);
    fprintf(f, ")\n");
    if (r->first_frame_s > 0)
        fprintf(f,
                "first frame %.3f s after the command started (%.3f s before playback: %.3f s "
                "the store and the scene, %.3f s the pipeline's set-up)\n",
                pre + r->first_frame_s, pre + r->startup_s, pre, r->startup_s);
    if (r->nnodes > 1) {
        fprintf(f, "numa: %u nodes", r->nnodes);
        for (unsigned k = 0; k < r->nnodes; k++) {
            const struct trex_pipe_node_report *n = &r->node[k];
            fprintf(f,
                    "; node %d: %u workers, %.1f MB read, bricks %llu local / %llu stolen, rows "
                    "%llu / %llu",
                    n->node, n->workers, n->bytes_read / 1e6, (unsigned long long)n->bricks_local,
                    (unsigned long long)n->bricks_remote, (unsigned long long)n->rows_local,
                    (unsigned long long)n->rows_remote);
        }
        if (r->pages_checked)
            fprintf(f, "; %llu of %llu slot pages off their node",
                    (unsigned long long)r->pages_misplaced, (unsigned long long)r->pages_checked);
        fprintf(f, "\n");
    }
    if (rr)
        print_ranks(f, rr);
    fprintf(f, "bottleneck: %s\n", rr ? rr->verdict : r->verdict);
}

/* What the command line asks for. */
struct play_args {
    struct scene_opts so;
    struct trex_pipe_opts po;  /* fps, drop, keep_going, reader, target_ms */
    struct trex_pipe_knobs kn;
    const char *store, *steps_arg, *path_arg, *outdir, *y4m, *report, *trace, *acc_path;
    uint32_t loop, ring, inflight;
    double orbit, istep;
    int reverse, quiet;
    unsigned nprobe;
    double probe[MAX_PROBES][3];
};

/* -1: go on; else the exit status (after --help, or a message). */
static int play_parse(int argc, char **argv, struct play_args *a)
{
    enum { O_STEPS = SO_LAST + 1, O_REVERSE, O_LOOP, O_ORBIT, O_PATH, O_ISTEP, O_FPS, O_DROP,
           O_KEEP, O_RING, O_INFLIGHT, O_ENGINE, O_BUFFERED, O_Y4M, O_REPORT, O_TRACE, O_SLOW,
           O_READONLY, O_TARGET, O_ACCURACY, O_PROBE, O_NUMA, O_CHECK_NODES };
    static const struct option opts[] = {SCENE_LONG_OPTS,
                                         {"steps", required_argument, NULL, O_STEPS},
                                         {"reverse", no_argument, NULL, O_REVERSE},
                                         {"loop", required_argument, NULL, O_LOOP},
                                         {"orbit", required_argument, NULL, O_ORBIT},
                                         {"camera-path", required_argument, NULL, O_PATH},
                                         {"interactive-step", required_argument, NULL, O_ISTEP},
                                         {"fps", required_argument, NULL, O_FPS},
                                         {"drop", no_argument, NULL, O_DROP},
                                         {"keep-going", no_argument, NULL, O_KEEP},
                                         {"ring", required_argument, NULL, O_RING},
                                         {"in-flight", required_argument, NULL, O_INFLIGHT},
                                         {"io-engine", required_argument, NULL, O_ENGINE},
                                         {"buffered", no_argument, NULL, O_BUFFERED},
                                         {"output", required_argument, NULL, 'o'},
                                         {"y4m", required_argument, NULL, O_Y4M},
                                         {"report", required_argument, NULL, O_REPORT},
                                         {"trace", required_argument, NULL, O_TRACE},
                                         {"quiet", no_argument, NULL, 'q'},
                                         {"test-slow", required_argument, NULL, O_SLOW},
                                         {"read-only", no_argument, NULL, O_READONLY},
                                         {"numa", required_argument, NULL, O_NUMA},
                                         {"test-check-nodes", no_argument, NULL, O_CHECK_NODES},
                                         {"target-ms", required_argument, NULL, O_TARGET},
                                         {"accuracy", required_argument, NULL, O_ACCURACY},
                                         {"probe", required_argument, NULL, O_PROBE},
                                         {"help", no_argument, NULL, 'h'},
                                         {0}};
    memset(a, 0, sizeof *a);
    scene_opts_init(&a->so);
    a->loop = 1;
    a->inflight = 3; /* ring 0: the pipeline's default, 2 */
    int c;
    while ((c = getopt_long(argc, argv, "ho:q", opts, NULL)) != -1) {
        int h = scene_opts_parse(&a->so, c, optarg);
        if (h < 0)
            return 1;
        if (h)
            continue;
        switch (c) {
        case O_STEPS:
            a->steps_arg = optarg;
            break;
        case O_REVERSE:
            a->reverse = 1;
            break;
        case O_LOOP:
            if (parse_u32(optarg, 1, 1000000, &a->loop) < 0)
                return cli_error("--loop: expected 1..1000000, got '%s'", optarg);
            break;
        case O_PROBE:
            if (a->nprobe == MAX_PROBES)
                return cli_error("--probe: at most %d points", MAX_PROBES);
            if (parse_vec3(optarg, a->probe[a->nprobe]) < 0)
                return cli_error("--probe: expected X,Y,Z, got '%s'", optarg);
            a->nprobe++;
            break;
        case O_ORBIT:
            if (parse_double(optarg, &a->orbit) < 0 || !isfinite(a->orbit))
                return cli_error("--orbit: expected degrees per frame, got '%s'", optarg);
            break;
        case O_PATH:
            a->path_arg = optarg;
            break;
        case O_ISTEP:
            if (parse_double(optarg, &a->istep) < 0 || !(a->istep > 0) || !isfinite(a->istep))
                return cli_error("--interactive-step: expected a positive distance, got '%s'",
                                 optarg);
            break;
        case O_FPS:
            if (parse_double(optarg, &a->po.fps) < 0 || !(a->po.fps > 0) || a->po.fps > 1e4)
                return cli_error("--fps: expected a rate in (0, 10000], got '%s'", optarg);
            break;
        case O_DROP:
            a->po.drop = 1;
            break;
        case O_KEEP:
            a->po.keep_going = 1;
            break;
        case O_RING:
            if (parse_u32(optarg, 1, 64, &a->ring) < 0)
                return cli_error("--ring: expected 1..64, got '%s'", optarg);
            break;
        case O_INFLIGHT:
            if (parse_u32(optarg, 1, 64, &a->inflight) < 0)
                return cli_error("--in-flight: expected 1..64, got '%s'", optarg);
            break;
        case O_ENGINE:
            if (trex_engine_parse(optarg, &a->po.reader.engine) < 0)
                return cli_error("--io-engine: expected io_uring, libaio or pread, got '%s'",
                                 optarg);
            break;
        case O_BUFFERED:
            a->po.reader.buffered = 1;
            break;
        case 'o':
            a->outdir = optarg;
            if (cli_path_arg("-o", optarg) < 0)
                return 2;
            break;
        case O_Y4M:
            a->y4m = optarg;
            if (cli_path_arg("--y4m", optarg) < 0)
                return 2;
            break;
        case O_REPORT:
            a->report = optarg;
            if (cli_path_arg("--report", optarg) < 0)
                return 2;
            break;
        case O_TRACE:
            a->trace = optarg;
            if (cli_path_arg("--trace", optarg) < 0)
                return 2;
            break;
        case 'q':
            a->quiet = 1;
            break;
        case O_SLOW:
            if (parse_slow(optarg, a->kn.slow_ms) < 0)
                return cli_error("--test-slow: expected STAGE:MS[@RANK] with STAGE read, "
                                 "render, composite, network or sink, got '%s'",
                                 optarg);
            break;
        case O_TARGET:
            if (parse_double(optarg, &a->po.target_ms) < 0 || !(a->po.target_ms > 0) ||
                a->po.target_ms > 1e6)
                return cli_error("--target-ms: expected a positive time, got '%s'", optarg);
            break;
        case O_ACCURACY:
            a->acc_path = optarg;
            break;
        case O_NUMA:
            if (strcmp(optarg, "auto") && strcmp(optarg, "off"))
                return cli_error("--numa: expected auto or off, got '%s'", optarg);
            a->po.numa_nodes = !strcmp(optarg, "off");
            break;
        case O_CHECK_NODES:
            a->kn.check_nodes = 1;
            break;
        case O_READONLY:
            a->kn.read_only = 1;
            break;
        case 'h':
            cli_usage(stdout, usage_text, scene_usage, usage_text2);
            return 0;
        default:
            cli_usage(stderr, usage_text, scene_usage, usage_text2);
            return 2;
        }
    }
    if (optind + 1 != argc) {
        cli_usage(stderr, usage_text, scene_usage, usage_text2);
        return 2;
    }
    if (a->po.drop && !(a->po.fps > 0))
        return cli_error("--drop needs --fps");
    if (a->acc_path && !(a->po.target_ms > 0))
        return cli_error("--accuracy needs --target-ms");
    if (a->orbit != 0 && a->path_arg)
        return cli_error("--orbit and --camera-path exclude each other");
    a->store = argv[optind];
    return -1;
}

/* What a playback holds, from the store to the report. */
struct play_state {
    struct trex_store *s;
    struct scene sc;
    int scene_ok;
    uint32_t *seq;             /* the steps of --steps */
    uint64_t nsteps;
    struct trex_camera_key *keys;
    size_t nkeys;
    struct trex_pipe_frame *frames;
    uint64_t n;
    struct cli_acc_row *acc;
    size_t nacc;
    struct play pl;
    struct trex_pipe_report rep;
    FILE *y4m_f;
    char *y4m_tmp;
    int made_dir;
    int want_trace;            /* (every rank's: rank 0 writes them all) */
    double t_cmd, t_run;       /* the command's start; trex_pipe_run's call */
};

/* The scene and the frame list.  0, or -1 after printing the error. */
static int play_frames(const struct play_args *a, struct play_state *st)
{
    const struct trex_manifest *m = trex_store_manifest(st->s);
    struct trex_err msg;
    char all[32];
    snprintf(all, sizeof all, "0:%u", m->steps - 1);
    int pr = parse_steps(a->steps_arg ? a->steps_arg : all, m->steps - 1, &st->seq, &st->nsteps);
    if (pr < 0) {
        cli_error("--steps: expected a list of A[:B[:S]] with steps in 0..%u and S >= 1%s, "
                  "got '%s'",
                  m->steps - 1, pr == -E2BIG ? " (at most 1 000 000 frames)" : "", a->steps_arg);
        return -1;
    }
    st->scene_ok = 1; /* scene_init clears it first: scene_free is safe either way */
    if (scene_init(&st->sc, st->s, &a->so, st->seq, st->nsteps, &msg) < 0)
        return cli_error("%s", msg.msg), -1;
    if (a->path_arg &&
        cli_camera_path_load(a->path_arg, &st->sc.cam, &st->keys, &st->nkeys) < 0)
        return -1;
    if (a->istep > 0 &&
        trex_step_check(&st->sc.vol, a->istep, "--interactive-step", &msg) < 0)
        return cli_error("%s", msg.msg), -1;
    /* the frames: steps x loops, cameras, refinement */
    struct trex_frames_spec spec = {.steps = st->seq, .nsteps = st->nsteps, .loop = a->loop,
                                    .reverse = a->reverse, .cam = st->sc.cam,
                                    .sample = st->sc.step, .orbit = a->orbit, .keys = st->keys,
                                    .nkeys = st->nkeys, .interactive = a->istep};
    if (trex_frames_build(&spec, &st->frames, &st->n, &msg) < 0)
        return cli_error("%s", msg.msg), -1;
    return 0;
}

/* The outputs (-o, --y4m) and the sink's state.  0, or -1 (printed). */
static int play_outputs(const struct play_args *a, struct play_state *st)
{
    struct play *pl = &st->pl;
    if (a->outdir) {
        if (mkdir(a->outdir, 0777) == 0) {
            st->made_dir = 1; /* a failed run removes it again if it stays empty */
        } else if (errno != EEXIST) {
            cli_error("%s: cannot create: %s", a->outdir, strerror(errno));
            return -1;
        }
    }
    if (a->y4m) {
        if (!strcmp(a->y4m, "-"))
            st->y4m_f = stdout;
        else if (!(st->y4m_f = cli_out_open(a->y4m, &st->y4m_tmp)))
            return -1;
        if (!(pl->yuv = malloc((size_t)st->sc.cam.width * st->sc.cam.height * 3)))
            return cli_error("out of memory"), -1;
    }
    if (a->outdir && st->sc.bg_none &&
        !(pl->rgba = malloc((size_t)st->sc.cam.width * st->sc.cam.height * 4)))
        return cli_error("out of memory"), -1;
    if (a->y4m && st->sc.bg_none)
        cli_warn("%s: y4m has no alpha channel: its frames are over black",
                 strcmp(a->y4m, "-") ? a->y4m : "standard output");
    if (annot_any(&st->sc.annot)) {
        pl->annot = &st->sc.annot;
        memcpy(pl->bg, st->sc.bg, sizeof pl->bg);
        if (trex_frame_init(&pl->afr, st->sc.cam.width, st->sc.cam.height) < 0 ||
            !(pl->argb = malloc((size_t)st->sc.cam.width * st->sc.cam.height * 3)))
            return cli_error("out of memory"), -1;
    }
    if (a->nprobe) {
        pl->s = st->s;
        pl->nprobe = a->nprobe;
        memcpy(pl->probe, a->probe, sizeof pl->probe);
        pl->probed = calloc(st->n * a->nprobe, sizeof *pl->probed);
        pl->marked = malloc((size_t)st->sc.cam.width * st->sc.cam.height * 3);
        if (!pl->probed || !pl->marked)
            return cli_error("out of memory"), -1;
        for (uint64_t i = 0; i < st->n * a->nprobe; i++) /* frames not handed: none */
            pl->probed[i] = (struct trex_probe){.missing = 1, .value = NAN};
        for (unsigned k = 0; k < a->nprobe; k++) { /* a point outside is refused up front */
            struct trex_probe pr;
            struct trex_err e;
            if (trex_store_probe(st->s, st->frames[0].step, a->probe[k], &pr, NULL, &e) < 0)
                return cli_error("%s", e.msg), -1;
            if (!pr.inside)
                return cli_error("--probe %g,%g,%g: outside the volume (trex info gives its "
                                 "bounds)",
                                 a->probe[k][0], a->probe[k][1], a->probe[k][2]),
                       -1;
        }
    }
    pl->outdir = a->outdir;
    pl->y4m = st->y4m_f;
    pl->y4m_path = a->y4m && strcmp(a->y4m, "-") ? a->y4m : "standard output";
    pl->W = st->sc.cam.width;
    pl->H = st->sc.cam.height;
    pl->fps = a->po.fps;
    pl->tty = isatty(2);
    pl->quiet = a->quiet;
    pl->total = st->n;
    if (!(pl->sample = malloc(2 * st->n * sizeof *pl->sample)))
        return cli_error("out of memory"), -1;
    pl->render_ms = pl->sample + st->n;
    for (uint64_t i = 0; i < 2 * st->n; i++)
        pl->sample[i] = NAN;
    pl->t0 = trex_now();
    return 0;
}

/* After the run: notes, the table, the adaptive summary, the report and
 * trace files, the y4m file whole or not at all.  The exit status. */
static int play_finish(const struct play_args *a, struct play_state *st,
                       const struct trex_pipe_opts *po, const struct ranks_part *rp, int r,
                       const struct trex_err *msg)
{
    const struct trex_manifest *m = trex_store_manifest(st->s);
    /* across ranks: every rank's report to rank 0, over the ranks there */
    struct trex_pipe_report *all = NULL;
    struct trex_ranks_report rr;
    int P = ranks_size(), with_rr = 0;
    if (rp) {
        all = ranks_gather_reports(&st->rep);
        if (all) {
            trex_pipe_report_ranks(all, (unsigned)P, &rr);
            with_rr = 1;
        }
    }
    if (st->pl.tty && !a->quiet)
        fputc('\n', stderr);
    if (st->rep.notes[0])
        cli_warn("%s", st->rep.notes);
    if (st->rep.frames_empty)
        cli_warn("%llu of %llu frames show nothing; the first, %s",
                 (unsigned long long)st->rep.frames_empty,
                 (unsigned long long)st->rep.frames_done, st->rep.empty_why);
    FILE *tf = st->y4m_f == stdout ? stderr : stdout;
    struct adapt ad;
    double smin_sp = fmin(m->spacing[0], fmin(m->spacing[1], m->spacing[2]));
    adapt_summary(&ad, &st->pl, st->n, po->target_ms, st->sc.step, smin_sp, st->acc, st->nacc,
                  a->acc_path, po->q.ert, po->q.preint);
    if (!a->quiet) {
        print_table(tf, &st->rep, with_rr ? &rr : NULL, st->t_run - st->t_cmd);
        if (ad.on) {
            fprintf(tf,
                    "adaptive: target %.3g ms; sample distance median %.4g (%.2fx --step), "
                    "%.4g..%.4g; render median %.3g ms per frame",
                    ad.target, ad.smed, ad.smed / ad.base, ad.smin, ad.smax, ad.rmed);
            if (st->acc)
                fprintf(tf, "; RMSE median %.3g, max %.3g (interpolated from %s)\n", ad.emed,
                        ad.emax, a->acc_path);
            else
                fprintf(tf, "; give --accuracy for the error this costs\n");
        }
    }
    int wrote = 0;
    if (a->report)
        wrote |= write_report(a->report, a->store, &st->rep, &st->pl, st->frames, &ad,
                              with_rr ? &rr : NULL, all, st->t_run - st->t_cmd) < 0;
    free(all);
    if (st->want_trace)
        wrote |= write_trace(a->trace, &st->rep, rp) < 0;
    if (st->y4m_tmp) {
        /* whole, or not at all when playback failed */
        wrote |= cli_out_commit(st->y4m_f, st->y4m_tmp, a->y4m, r == 0) < 0;
        st->y4m_f = NULL;
        st->y4m_tmp = NULL;
    }
    if (r == -EINTR) {
        cli_error("%s", msg->msg);
        return 130;
    }
    if (r < 0) {
        cli_error("%s", msg->msg);
        return 1;
    }
    return wrote ? 1 : 0;
}

static void play_free(const struct play_args *a, struct play_state *st, int rc)
{
    if (st->y4m_tmp)
        cli_out_commit(st->y4m_f, st->y4m_tmp, a->y4m, 0); /* an error before playback */
    if (st->made_dir && rc != 0)
        rmdir(a->outdir); /* only if no frame was written into it */
    trex_pipe_report_free(&st->rep);
    free(st->pl.yuv);
    free(st->pl.rgba);
    free(st->pl.probed);
    free(st->pl.marked);
    free(st->pl.argb);
    trex_frame_free(&st->pl.afr);
    free(st->pl.sample);
    free(st->pl.dmg);
    free(st->acc);
    free(st->keys);
    free(st->frames);
    free(st->seq);
    if (st->scene_ok)
        scene_free(&st->sc);
    trex_store_close(st->s);
}

int cmd_play(int argc, char **argv)
{
    struct play_args a;
    int rc = play_parse(argc, argv, &a);
    if (rc >= 0)
        return rc;
    /* across ranks: every rank plays its region; rank 0 writes, reports
     * and shows progress */
    int P = ranks_size(), me = ranks_rank();
    struct play_state st = {0};
    st.t_cmd = trex_now();
    st.want_trace = a.trace != NULL; /* (every rank's: rank 0 writes them) */
    if (P > 1 && me != 0) {
        a.outdir = NULL, a.y4m = NULL, a.report = NULL, a.trace = NULL;
        a.quiet = 1, a.nprobe = 0;
    }
    struct trex_err e = {""};
    if (ranks_failed(a.acc_path && cli_accuracy_load(a.acc_path, &st.acc, &st.nacc) < 0 ? -1 : 0,
                     &e))
        return 1;
    /* the rows of the renderer that plays (rows that name none: any) */
    const char *rname = (a.so.renderer ? a.so.renderer : trex_renderers[0])->name;
    size_t kept = 0;
    for (size_t i = 0; i < st.nacc; i++)
        if (!st.acc[i].renderer[0] || !strcmp(st.acc[i].renderer, rname))
            st.acc[kept++] = st.acc[i];
    if (a.acc_path && !kept) {
        free(st.acc);
        return cli_error("%s: no rows for the %s renderer", a.acc_path, rname);
    }
    st.nacc = kept;
    if (ranks_failed(trex_store_open(a.store, &st.s, &e), &e)) {
        trex_store_close(st.s);
        free(st.acc);
        return 1;
    }
    rc = 1;
    struct ranks_part part = {0};
    e.msg[0] = 0;
    int ok = !ranks_failed(play_frames(&a, &st), &e);
    e.msg[0] = 0;
    ok = ok && !ranks_failed(play_outputs(&a, &st), &e);
    if (ok && P > 1) { /* this rank's region */
        ok = !ranks_failed(ranks_part_init(&part, &st.sc, st.frames, st.n, &e), &e);
        st.pl.others_rank = me != 0;
    }
    if (ok) {
        struct trex_pipe_opts po = a.po;
        scene_pipe_opts(&st.sc, &po);
        po.bricks = part.mine;
        po.brick_work = part.work;
        if (P > 1) {
            po.exchange = ranks_exchange;
            po.exchange_ctx = &part;
        }
        po.frames = a.inflight;
        po.reader.ring_steps = a.ring;
        po.knobs = &a.kn;
        po.sink = sink;
        po.sink_ctx = &st.pl;
        po.should_stop = cli_should_stop;
        po.trace = st.want_trace;
        cli_catch_signals();
        signal(SIGPIPE, SIG_IGN); /* a closed pipe is a write error, not a kill */
        st.t_run = trex_now();
        int r = trex_pipe_run(st.s, st.frames, st.n, &po, &st.rep, &e);
        if (P > 1)
            r = ranks_run_end(&part, r, &e);
        rc = play_finish(&a, &st, &po, P > 1 ? &part : NULL, r, &e);
    }
    ranks_part_free(&part);
    play_free(&a, &st, rc);
    return rc;
}
