/* The texture slicer (render/slicer.c) against the ray caster, through
 * the pipeline: box, ramp, shell and rt scenes, bricked and unbricked,
 * 8 and 12 bits, the eye outside, close to and inside the volume, and an
 * orthographic view, post-classified, shaded and pre-integrated, agree
 * within the tolerances below, and what is left shrinks with the step;
 * test_render's closed forms (box, ramp) and its spike narrower than a
 * code (pre-integrated) hold for the slicer; bricked and unbricked slicer
 * images agree (no seams); empty-space skipping and early termination
 * change the picture by no more than they may and draw fewer fragments;
 * bricks are uploaded once per read position, not once per frame; play
 * draws with it what render draws, byte for byte; EGL on Mesa's software
 * device draws OSMesa's bytes; without OSMesa or libEGL, --renderer
 * slicer says so in one line and draws with the ray caster; accuracy
 * --renderer raycast,slicer charts both.  Skipped (77) where OSMesa
 * cannot be opened. */
#include "harness.h"
#include "spike.h"
#include "trex_io.h"
#include "trex_pipeline.h"

#include <math.h>

static const char *trex, *dir;

/* The classification and lighting every still of the test is drawn with
 * (agree() runs the scenes under each). */
enum mode { PLAIN, SHADED, PREINT, NMODES };
static const char *mode_name[] = {"plain", "shaded", "preint"};
static enum mode mode = PLAIN;
static int noskip; /* draw through empty macro-cells too */
static float ert = 1; /* early termination: off unless termination() asks */

/* The mean and largest absolute difference over every channel. */
static void diff(const struct trex_frame *a, const struct trex_frame *b, double *mean, double *max)
{
    size_t n = (size_t)a->width * a->height * 4;
    double s = 0, m = 0;
    for (size_t i = 0; i < n; i++) {
        double d = fabs((double)a->rgba[i] - b->rgba[i]);
        s += d;
        m = d > m ? d : m;
    }
    *mean = s / n;
    *max = m;
}

enum where { OUTSIDE, CLOSE, INSIDE, ORTHO };
static const char *where_name[] = {"outside", "close", "inside", "ortho"};

static struct trex_pipe_frame view(struct trex_store *s, enum where w)
{
    const struct trex_geom *g = trex_store_geom(s);
    const struct trex_manifest *m = trex_store_manifest(s);
    struct trex_pipe_frame f = {.step = 1, .sample = 0.5};
    double r = 0;
    for (int a = 0; a < 3; a++) {
        double ext = (g->dims[a] - 1) * m->spacing[a];
        f.cam.at[a] = m->origin[a] + ext / 2;
        r += ext * ext / 4;
    }
    r = sqrt(r);
    static const double dirs[4][3] = {{0.5, -0.4, 0.77}, {0.3, 0.2, 0.93}, {0.1, 0.05, 1},
                                      {0.4, 0.3, 0.87}};
    static const double dist[4] = {3.2, 1.25, 0.15, 3};
    for (int a = 0; a < 3; a++)
        f.cam.eye[a] = f.cam.at[a] + dist[w] * r * dirs[w][a];
    f.cam.up[1] = 1;
    f.cam.fov = w == INSIDE ? 60 : 30;
    f.cam.ortho = w == ORTHO ? 2.2 * r : 0;
    f.cam.width = 96;
    f.cam.height = 80;
    struct trex_err msg;
    REQUIRE(trex_camera_init(&f.cam, &msg) == 0, "%s", msg.msg);
    return f;
}

/* One frame of view v with renderer `name`; 0, or the still's error. */
static int still(struct trex_store *s, const struct trex_tf *tf, const char *name,
                 const struct trex_pipe_frame *v, unsigned repeat, struct trex_pipe_still *st,
                 struct trex_err *e)
{
    struct trex_pipe_opts po = {.threads = 2, .compositors = 2, .tf = tf, .unit = 1};
    trex_quality_default(&po.q);
    po.q.ert = ert; /* the slicer terminates between bricks only */
    po.q.shade = mode == SHADED;
    po.q.preint = mode == PREINT;
    po.q.skip = !noskip;
    po.renderer = trex_renderer_find(name);
    REQUIRE(po.renderer, "no renderer %s", name);
    return trex_pipe_still(s, v, 1, repeat, &po, st, e);
}

static struct trex_store *open_store(const char *name)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/%s", dir, name), &s, &e) == 0, "%s", e.msg);
    return s;
}

/* Tolerances (premultiplied RGBA in [0, 1]), without early termination
 * (the slicer stops between bricks only, the ray caster within them):
 * - the largest single difference: the opacity of two samples at the
 *   transfer function's greatest opacity, 1 - (1 - amax)^(2 step) (times
 *   1.3, the most shading can brighten), plus 0.01.  A sample that lies on the volume's outer faces
 *   is inside for one renderer and outside for the other (GL decides it
 *   with its rasterizer's fixed-point edges, the ray caster in double),
 *   and a ray crosses those faces twice.  (It halves with the step.)
 * - the mean: orthographic views sample the same points in both, so it is
 *   small (0.001); perspective views sample planes, not spheres, and the
 *   difference in where samples sit is what is left (0.01; 0.04 shaded,
 *   where the gradient of the trilinear field jumps at voxel faces).
 *   converge() checks that this part shrinks with the step. */
static double tol_max(double amax, double step)
{
    return (mode == SHADED ? 1.3 : 1.0) * (1 - pow(1 - amax, 2 * step)) + 0.01;
}

static double tol_mean(enum where w)
{
    return w == ORTHO ? 0.001 : mode == SHADED ? 0.04 : 0.01;
}

static void agree(const char *kind, const char *gen, double amax)
{
    if (mode == PLAIN)
        REQUIRE(t_run("%s gen %s -o %s/%s-b --dims 41x37x33 --steps 2 --brick 16 %s", trex, kind,
                      dir, kind, gen) == 0 &&
                    t_run("%s gen %s -o %s/%s-u --dims 41x37x33 --steps 2 --brick 64 %s", trex,
                          kind, dir, kind, gen) == 0,
                "gen %s: %s", kind, t_last_err);
    char nb[64], nu[64];
    snprintf(nb, sizeof nb, "%s-b", kind);
    snprintf(nu, sizeof nu, "%s-u", kind);
    struct trex_store *sb = open_store(nb), *su = open_store(nu);
    const struct trex_manifest *m = trex_store_manifest(sb);
    struct trex_tf tf;
    double lo = m->map.lo, hi = m->map.hi > m->map.lo ? m->map.hi : m->map.lo + 1;
    REQUIRE(trex_tf_default(&tf, lo - (hi - lo) * 0.1, hi, amax) == 0, "tf");
    for (int w = OUTSIDE; w <= ORTHO; w++) {
        struct trex_pipe_frame v = view(sb, (enum where)w);
        struct trex_pipe_still rc, sl, slu;
        struct trex_err e;
        REQUIRE(still(sb, &tf, "raycast", &v, 0, &rc, &e) == 0, "%s", e.msg);
        REQUIRE(still(sb, &tf, "slicer", &v, 0, &sl, &e) == 0, "%s", e.msg);
        REQUIRE(still(su, &tf, "slicer", &v, 0, &slu, &e) == 0, "%s", e.msg);
        double mean, max, bmean, bmax, tmax = tol_max(amax, v.sample), tmean = tol_mean(w);
        diff(&rc.img, &sl.img, &mean, &max);
        diff(&sl.img, &slu.img, &bmean, &bmax);
        fprintf(stderr, "%-6s %-6s %-8s %s: slicer vs raycast mean %.5f max %.4f; bricked vs "
                "unbricked mean %.5f max %.4f (tolerances: mean %.3f, max %.3f)\n", kind,
                mode_name[mode], where_name[w], gen, mean, max, bmean, bmax, tmean, tmax);
        CHECK(mean <= tmean && max <= tmax,
              "%s %s %s %s: slicer vs raycast differ by %.5f mean, %.4f max", kind,
              mode_name[mode], where_name[w], gen, mean, max);
        CHECK(bmean <= 0.0005 && bmax <= tmax,
              "%s %s %s %s: bricked vs unbricked slicer differ by %.5f mean, %.4f max", kind,
              mode_name[mode], where_name[w], gen, bmean, bmax);
        CHECK(!strcmp(sl.renderer, "slicer") && !sl.notes[0], "drew with %s (%s)", sl.renderer,
              sl.notes);
        trex_pipe_still_free(&rc);
        trex_pipe_still_free(&sl);
        trex_pipe_still_free(&slu);
    }
    trex_tf_free(&tf);
    trex_store_close(sb);
    trex_store_close(su);
}

/* What is left between the two in perspective is where the samples sit:
 * it shrinks with the step (shaded rt from inside, the largest mean). */
static void converge(void)
{
    struct trex_store *s = open_store("rt-b");
    const struct trex_manifest *m = trex_store_manifest(s);
    struct trex_tf tf;
    double lo = m->map.lo, hi = m->map.hi;
    REQUIRE(trex_tf_default(&tf, lo - (hi - lo) * 0.1, hi, 0.5) == 0, "tf");
    mode = SHADED;
    double prev = 0;
    for (int i = 0; i < 2; i++) {
        struct trex_pipe_frame v = view(s, INSIDE);
        v.sample = i ? 0.125 : 0.5;
        struct trex_pipe_still rc, sl;
        struct trex_err e;
        REQUIRE(still(s, &tf, "raycast", &v, 0, &rc, &e) == 0, "%s", e.msg);
        REQUIRE(still(s, &tf, "slicer", &v, 0, &sl, &e) == 0, "%s", e.msg);
        double mean, max;
        diff(&rc.img, &sl.img, &mean, &max);
        fprintf(stderr, "rt shaded inside, step %g: slicer vs raycast mean %.5f max %.4f\n",
                v.sample, mean, max);
        if (i)
            CHECK(mean < 0.5 * prev, "the difference does not shrink with the step: %.5f, then "
                  "%.5f at a quarter of the step", prev, mean);
        prev = mean;
        trex_pipe_still_free(&rc);
        trex_pipe_still_free(&sl);
    }
    mode = PLAIN;
    trex_tf_free(&tf);
    trex_store_close(s);
}

/* test_render's closed forms, through the slicer: a box of constant
 * opacity seen along z (every interior pixel 1 - (1 - a)^L, bricked and
 * not) and a ramp whose opacity is its value (each column its own). */
static void closed_forms(void)
{
    REQUIRE(t_run("%s gen box -o %s/cbox8 --dims 33 --steps 1 --brick 8", trex, dir) == 0 &&
                t_run("%s gen box -o %s/cbox1 --dims 33 --steps 1 --brick 64", trex, dir) == 0 &&
                t_run("%s gen ramp -o %s/cramp --dims 33 --steps 1 --brick 8", trex, dir) == 0,
            "%s", t_last_err);
    struct trex_pipe_frame v = {.step = 0, .sample = 0.5};
    /* orthographic, pixel centres on voxel centres, 4 steps above the top */
    v.cam = (struct trex_camera){.eye = {16, 16, 34}, .at = {16, 16, 0}, .up = {0, 1, 0},
                                 .fov = 30, .ortho = 33, .width = 33, .height = 33};
    struct trex_err e;
    REQUIRE(trex_camera_init(&v.cam, &e) == 0, "%s", e.msg);
    const char *box_tf = "color 0 1 1 1\nopacity 0 0.05\nopacity 1 0.05\n";
    const char *ramp_tf = "color 0 1 1 1\nopacity 0 0\nopacity 1 1\n";
    struct trex_tf tf;
    REQUIRE(trex_tf_parse(box_tf, strlen(box_tf), "const.tf", &tf, &e) == 0, "%s", e.msg);
    double expect = 1 - pow(1 - 0.05, 32.0), worst = 0;
    const char *boxes_[] = {"cbox8", "cbox1"};
    for (int k = 0; k < 2; k++) {
        struct trex_store *s = open_store(boxes_[k]);
        struct trex_pipe_still st;
        REQUIRE(still(s, &tf, "slicer", &v, 0, &st, &e) == 0, "%s", e.msg);
        for (int y = 1; y < 32; y++)
            for (int x = 1; x < 32; x++) {
                const float *p = st.img.rgba + 4 * (y * 33 + x);
                double d = fmax(fabs(p[3] - expect), fabs(p[0] - expect));
                worst = d > worst ? d : worst;
            }
        trex_pipe_still_free(&st);
        trex_store_close(s);
    }
    fprintf(stderr, "closed form, box: alpha 1 - 0.95^32 = %.9f, largest difference %.2g\n",
            expect, worst);
    CHECK(worst <= 1e-5, "box: a pixel differs from 1 - (1 - a)^L = %.9f by %g", expect, worst);
    trex_tf_free(&tf);
    REQUIRE(trex_tf_parse(ramp_tf, strlen(ramp_tf), "ramp.tf", &tf, &e) == 0, "%s", e.msg);
    struct trex_store *s = open_store("cramp");
    struct trex_pipe_still st;
    REQUIRE(still(s, &tf, "slicer", &v, 0, &st, &e) == 0, "%s", e.msg);
    worst = 0;
    /* columns 0 and 32 are on the volume's faces: whether their centres
     * are inside is GL's fill rule's (see tol_max) */
    for (int x = 1; x < 32; x++) {
        double q = round(255.0 * x / 32), a = q / 255;
        double want = a >= 1 ? 1 : 1 - pow(1 - a, 32.0);
        double d = fabs(st.img.rgba[4 * (16 * 33 + x) + 3] - want);
        worst = d > worst ? d : worst;
    }
    fprintf(stderr, "closed form, ramp: largest difference over columns 1..31 %.2g\n", worst);
    CHECK(worst <= 1e-5, "ramp: a column differs from 1 - (1 - a)^L by %g", worst);
    trex_pipe_still_free(&st);
    trex_store_close(s);
    trex_tf_free(&tf);
}

/* Pre-integrated slicing of a spike in opacity narrower than one code
 * (test_render's spike, through the slicer): at every step the pixel's
 * opacity is the closed form's, and it converges as the step shrinks;
 * post-classification misses the spike. */
static void spike(void)
{
    REQUIRE(t_run("%s gen ramp -o %s/ramp256 --dims 256x4x4 --steps 1 --brick 64", trex, dir) == 0,
            "%s", t_last_err);
    struct trex_store *s = open_store("ramp256");
    char text[256];
    spike_tf(text, sizeof text);
    struct trex_tf tf;
    struct trex_err e;
    REQUIRE(trex_tf_parse(text, strlen(text), "spike.tf", &tf, &e) == 0, "%s", e.msg);
    double expect = spike_closed_form(), prev = -1;
    const double steps[] = {1, 0.5, 0.25, 0.125};
    for (int pi = 0; pi < 2; pi++)
        for (size_t si = 0; si < sizeof steps / sizeof steps[0]; si++) {
            struct trex_pipe_frame v = {.step = 0, .sample = steps[si]};
            v.cam = (struct trex_camera){.eye = {-8, 1.5, 1.5}, .at = {100, 1.5, 1.5},
                                         .up = {0, 0, 1}, .fov = 30, .ortho = 3, .width = 3,
                                         .height = 3};
            REQUIRE(trex_camera_init(&v.cam, &e) == 0, "%s", e.msg);
            struct trex_pipe_still st;
            mode = pi ? PREINT : PLAIN;
            REQUIRE(still(s, &tf, "slicer", &v, 0, &st, &e) == 0, "%s", e.msg);
            double a = st.img.rgba[4 * 4 + 3]; /* the centre pixel */
            trex_pipe_still_free(&st);
            spike_check("slicer", pi, steps[si], a, expect, &prev);
        }
    mode = PLAIN;
    trex_tf_free(&tf);
    trex_store_close(s);
}

/* Empty-space skipping: slices are cut from the boxes of non-empty
 * macro-cells only; the picture is the same with fewer fragments, up to
 * float rounding (the polygons are split differently) and the samples on
 * the volume's outer faces (their edges are other points: see tol_max). */
static void skipping(const char *name)
{
    struct trex_store *s = open_store(name);
    const struct trex_manifest *m = trex_store_manifest(s);
    struct trex_tf tf; /* the lower half of the range is transparent */
    REQUIRE(trex_tf_default(&tf, (m->map.lo + m->map.hi) / 2, m->map.hi, 0.8) == 0, "tf");
    for (int w = OUTSIDE; w <= ORTHO; w += INSIDE - OUTSIDE) {
        struct trex_pipe_frame v = view(s, (enum where)w);
        struct trex_pipe_still on, off;
        struct trex_err e;
        REQUIRE(still(s, &tf, "slicer", &v, 0, &on, &e) == 0, "%s", e.msg);
        noskip = 1;
        REQUIRE(still(s, &tf, "slicer", &v, 0, &off, &e) == 0, "%s", e.msg);
        noskip = 0;
        double mean, max;
        diff(&on.img, &off.img, &mean, &max);
        fprintf(stderr, "skipping, %s %s: %llu fragments, %llu without (%.1f %%); images differ "
                "by %.2g mean, %.2g max\n", name, where_name[w], (unsigned long long)on.samples,
                (unsigned long long)off.samples, 100.0 * on.samples / off.samples, mean, max);
        CHECK(on.samples < off.samples, "%s %s: skipping drew %llu fragments, not fewer than %llu",
              name, where_name[w], (unsigned long long)on.samples,
              (unsigned long long)off.samples);
        CHECK(mean <= 1e-5 && max <= tol_max(0.8, v.sample), "%s %s: skipping changed the image by %g mean, %g max",
              name, where_name[w], mean, max);
        trex_pipe_still_free(&on);
        trex_pipe_still_free(&off);
    }
    trex_tf_free(&tf);
    trex_store_close(s);
}

/* Early termination between bricks: where the bricks in front are
 * already opaque (q.ert), a brick's fragments are not shaded (stencil)
 * and a brick entirely behind them is not drawn at all.  What is dropped
 * is at most 1 - ert of each channel; fewer fragments are drawn. */
static void termination(void)
{
    struct trex_store *s = open_store("shell-b");
    const struct trex_manifest *m = trex_store_manifest(s);
    struct trex_tf tf;
    REQUIRE(trex_tf_default(&tf, m->map.lo - 1, m->map.hi, 0.9) == 0, "tf");
    for (int w = OUTSIDE; w <= ORTHO; w++) {
        struct trex_pipe_frame v = view(s, (enum where)w);
        struct trex_pipe_still on, off;
        struct trex_err e;
        ert = 0.95f;
        REQUIRE(still(s, &tf, "slicer", &v, 0, &on, &e) == 0, "%s", e.msg);
        ert = 1;
        REQUIRE(still(s, &tf, "slicer", &v, 0, &off, &e) == 0, "%s", e.msg);
        double mean, max;
        diff(&on.img, &off.img, &mean, &max);
        fprintf(stderr, "termination at 0.95, %s: %llu fragments, %llu without (%.1f %%); images "
                "differ by %.2g mean, %.2g max\n", where_name[w], (unsigned long long)on.samples,
                (unsigned long long)off.samples, 100.0 * on.samples / off.samples, mean, max);
        CHECK(on.samples < off.samples, "%s: early termination drew %llu fragments, not fewer "
              "than %llu", where_name[w], (unsigned long long)on.samples,
              (unsigned long long)off.samples);
        CHECK(max <= 0.05 + 1e-4, "%s: early termination at 0.95 changed a pixel by %g",
              where_name[w], max);
        trex_pipe_still_free(&on);
        trex_pipe_still_free(&off);
    }
    trex_tf_free(&tf);
    trex_store_close(s);
}

/* A brick is uploaded once per read position: four frames of one step
 * upload each visible brick once. */
static void uploads(void)
{
    struct trex_store *s = open_store("rt-b");
    const struct trex_manifest *m = trex_store_manifest(s);
    struct trex_tf tf;
    REQUIRE(trex_tf_default(&tf, m->map.lo, m->map.hi, 0.5) == 0, "tf");
    struct trex_pipe_frame v = view(s, OUTSIDE);
    struct trex_pipe_still st;
    struct trex_err e;
    REQUIRE(still(s, &tf, "slicer", &v, 3, &st, &e) == 0, "%s", e.msg);
    CHECK(st.rendered > 1 && st.rcount.uploads == st.rendered,
          "4 frames of %u bricks made %llu uploads", st.rendered,
          (unsigned long long)st.rcount.uploads);
    CHECK(st.rcount.slices > 0, "no slices counted");
    trex_pipe_still_free(&st);
    trex_tf_free(&tf);
    trex_store_close(s);
}

static int same_file(const char *a, const char *b)
{
    return t_run("cmp -s %s %s", a, b) == 0;
}

/* The command line: play's frames are render's; without OSMesa, one line
 * and the ray caster's picture. */
static void cli(void)
{
    char st[512];
    snprintf(st, sizeof st, "%s/rt-b", dir);
    const char *view = "--size 64x48";
    REQUIRE(t_run("%s play %s %s --renderer slicer -o %s/frames -q", trex, st, view, dir) == 0,
            "play: %s", t_last_err);
    for (int t = 0; t < 2; t++) {
        REQUIRE(t_run("%s render %s -t %d %s --renderer slicer -o %s/r%d.png", trex, st, t, view,
                      dir, t) == 0,
                "render: %s", t_last_err);
        CHECK(same_file(t_tmp("%s/r%d.png", dir, t), t_tmp("%s/frames/frame_%06d.png", dir, t)),
              "play frame %d differs from render -t %d", t, t);
    }
    REQUIRE(t_run("%s render %s -t 1 %s -o %s/ray.png", trex, st, view, dir) == 0, "%s",
            t_last_err);
    int rc = t_run("TREX_OSMESA=%s/no-such-libOSMesa.so %s render %s -t 1 %s --renderer slicer "
                   "-o %s/fallback.png",
                   dir, trex, st, view, dir);
    CHECK(rc == 0, "render without OSMesa failed: %s", t_last_err);
    CHECK(strstr(t_last_err, "slicer: OSMesa:") && strstr(t_last_err, "no-such-libOSMesa.so") &&
              strstr(t_last_err, "drawing with the raycast instead"),
          "the fallback was not said: '%s'", t_last_err);
    CHECK(same_file(t_tmp("%s/ray.png", dir), t_tmp("%s/fallback.png", dir)),
          "without OSMesa the picture is not the ray caster's");
    /* the EGL back end, on Mesa's software device here (a GPU where there
     * is one): the same llvmpipe draws the same bytes as OSMesa's */
    const char *shade = "--shade --preintegrate";
    REQUIRE(t_run("TREX_GL=osmesa %s render %s -t 1 %s %s --renderer slicer -o %s/osmesa.png",
                  trex, st, view, shade, dir) == 0,
            "%s", t_last_err);
    rc = t_run("TREX_GL=egl TREX_EGL_DEVICE=0 %s render %s -t 1 %s %s --renderer slicer -o "
               "%s/egl.png", trex, st, view, shade, dir);
    CHECK(rc == 0, "render with EGL failed: %s", t_last_err);
    if (strstr(t_last_err, "slicer: EGL:"))
        fprintf(stderr, "EGL cannot draw here (%s): its check is skipped\n", t_last_err);
    else
        CHECK(same_file(t_tmp("%s/osmesa.png", dir), t_tmp("%s/egl.png", dir)),
              "EGL's picture on the software device is not OSMesa's");
    rc = t_run("TREX_GL=egl TREX_EGL=%s/no-such-libEGL.so %s render %s -t 1 %s --renderer slicer "
               "-o %s/fallback-egl.png", dir, trex, st, view, dir);
    CHECK(rc == 0 && strstr(t_last_err, "slicer: EGL:") &&
              strstr(t_last_err, "no-such-libEGL.so") &&
              strstr(t_last_err, "drawing with the raycast instead"),
          "without libEGL (rc %d): '%s'", rc, t_last_err);
    CHECK(same_file(t_tmp("%s/ray.png", dir), t_tmp("%s/fallback-egl.png", dir)),
          "without libEGL the picture is not the ray caster's");
    rc = t_run("TREX_GL=vulkan %s render %s -t 1 %s --renderer slicer -o %s/bad.png", trex, st,
               view, dir);
    CHECK(rc == 1 && strstr(t_last_err, "TREX_GL=vulkan: not a GL back end") &&
              !t_exists(t_tmp("%s/bad.png", dir)),
          "TREX_GL=vulkan: rc %d, '%s'", rc, t_last_err);
}

static size_t count(const char *hay, const char *needle)
{
    size_t n = 0;
    for (const char *p = strstr(hay, needle); p; p = strstr(p + 1, needle))
        n++;
    return n;
}

/* trex accuracy --renderer raycast,slicer: both renderers' sweeps in one
 * table and chart, one Pareto front over them; play --accuracy takes the
 * rows of the renderer it plays with. */
static void accuracy(void)
{
    const char *st = t_tmp("%s/rt-b", dir);
    REQUIRE(t_run("%s accuracy %s -t 0 --size 24x20 --runs 1 --json > %s/one.json", trex, st,
                  dir) == 0 &&
                t_run("%s accuracy %s -t 0 --size 24x20 --runs 1 --json --renderer "
                      "raycast,slicer --plot %s/acc.svg > %s/both.json", trex, st, dir, dir) == 0,
            "accuracy: %s", t_last_err);
    size_t n1, n2, ns;
    char *one = t_read_file(t_tmp("%s/one.json", dir), &n1);
    char *both = t_read_file(t_tmp("%s/both.json", dir), &n2);
    char *svg = t_read_file(t_tmp("%s/acc.svg", dir), &ns);
    REQUIRE(one && both && svg, "accuracy's outputs are missing");
    size_t rows = count(one, "\"step_voxels\"");
    CHECK(rows > 0 && count(one, "\"renderer\": \"raycast\"") == rows,
          "one renderer: %zu rows, not all raycast", rows);
    CHECK(count(both, "\"renderer\": \"raycast\"") == rows &&
              count(both, "\"renderer\": \"slicer\"") == rows,
          "two renderers: %zu raycast and %zu slicer rows, expected %zu each",
          count(both, "\"renderer\": \"raycast\""), count(both, "\"renderer\": \"slicer\""),
          rows);
    CHECK(count(both, "\"pareto\": true") >= 1 && count(both, "\"default\": true") == 1,
          "no Pareto front, or not one default");
    CHECK(count(svg, "<rect x=") == rows && count(svg, "<circle") == rows,
          "the chart has %zu squares and %zu circles for %zu rows each", count(svg, "<rect x="),
          count(svg, "<circle"), rows);
    free(one);
    free(both);
    free(svg);
    int rc = t_run("%s play %s --size 24x20 --target-ms 1000 --accuracy %s/both.json -q "
                   "--renderer slicer", trex, st, dir);
    CHECK(rc == 0, "play --accuracy with the slicer's rows: %s", t_last_err);
    rc = t_run("%s play %s --size 24x20 --target-ms 1000 --accuracy %s/one.json -q "
               "--renderer slicer", trex, st, dir);
    CHECK(rc == 1 && strstr(t_last_err, "no rows for the slicer renderer"),
          "play --accuracy without the slicer's rows: rc %d, '%s'", rc, t_last_err);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_slicer TREX");
    trex = argv[1];
    if (!trex_renderer_find("slicer")) {
        fprintf(stderr, "built without the slicer: skipped\n");
        return SKIP_CODE;
    }
    dir = t_tmpdir("slicer");
    /* can OSMesa be opened here? */
    REQUIRE(t_run("%s gen box -o %s/probe --dims 8 --steps 1", trex, dir) == 0, "%s", t_last_err);
    {
        struct trex_store *s = open_store("probe");
        struct trex_tf tf;
        REQUIRE(trex_tf_default(&tf, 0, 2, 0.5) == 0, "tf");
        struct trex_pipe_frame v = view(s, OUTSIDE);
        v.step = 0;
        struct trex_pipe_still st;
        struct trex_err e;
        REQUIRE(still(s, &tf, "slicer", &v, 0, &st, &e) == 0, "%s", e.msg);
        int skip = strcmp(st.renderer, "slicer") != 0;
        if (skip)
            fprintf(stderr, "no OSMesa here (%s): skipped\n", st.notes);
        trex_pipe_still_free(&st);
        trex_tf_free(&tf);
        trex_store_close(s);
        if (skip) {
            t_cleanup();
            return SKIP_CODE;
        }
    }
    for (mode = PLAIN; mode < NMODES; mode++) {
        agree("box", "--bits 8", 0.05);
        agree("ramp", "--bits 12", 0.3);
        agree("shell", "--bits 8", 0.5);
        agree("rt", "--bits 8", 0.5);
    }
    mode = PLAIN;
    converge();
    closed_forms();
    spike();
    skipping("shell-b");
    skipping("rt-u");
    /* bricks of 32: the last on each axis is partial (41 x 37 x 33) and
     * its cells past the extent hold the volume's clamped margin, which no
     * sample may read (a box of them sliced there drew a frame's worth of
     * garbage; the rt field is visible at the volume's faces) */
    REQUIRE(t_run("%s gen rt -o %s/rt-32 --dims 41x37x33 --steps 2 --brick 32", trex, dir) == 0,
            "%s", t_last_err);
    skipping("rt-32");
    termination();
    uploads();
    cli();
    accuracy();
    t_cleanup();
    return t_done();
}
