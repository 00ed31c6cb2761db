/* Blend modes (issue 14, --blend): maximum- and minimum-intensity
 * projection and the mean along the ray on a ramp against their closed
 * forms (the largest, smallest and mean x on each ray's segment through
 * the volume, with and without a clip plane), in both renderers; each mode
 * on rt and on missing values against the float64 reference, also with a
 * transfer function transparent above a value; which bricks each mode may
 * leave out; the running maximum that lets later bricks' rays go uncast;
 * the command line.  Exit 0: all passed. */
#include "harness.h"
#include "scene.h"
#include "scene_frame.h"

#include <math.h>

static const char *trex, *dir;

static void opts(struct scene_opts *o, const char *renderer, enum trex_blend b)
{
    scene_opts_init(o);
    o->width = o->height = 80;
    o->threads = 2;
    o->renderer = trex_renderer_find(renderer);
    o->q.blend = b;
}

/* One frame of step 0, and what the run says (st->img not kept). */
static float *frame(const char *store, struct scene_opts *o, struct trex_pipe_still *out,
                    struct trex_camera *cam, double **ref)
{
    return t_store_still(t_tmp("%s/%s", dir, store), o, out, cam, ref);
}

/* The ray's segment through [0, 63]^3 (and x <= cx): [t0, t1]; 0 if it
 * is shorter than `minlen`. */
static int segment(const double o[3], const double d[3], double cx, double minlen, double *t0,
                   double *t1)
{
    double a = 0, b = INFINITY;
    for (int k = 0; k < 3; k++) {
        double hi = k == 0 && cx < 63 ? cx : 63;
        if (d[k] == 0) {
            if (o[k] < 0 || o[k] > hi)
                return 0;
            continue;
        }
        double u = (0 - o[k]) / d[k], v = (hi - o[k]) / d[k];
        a = fmax(a, fmin(u, v));
        b = fmin(b, fmax(u, v));
    }
    *t0 = a;
    *t1 = b;
    return b - a >= minlen;
}

/* The ramp (x / 63, bricks of 16) through grayscale with opacity 1 (the
 * projections' default): pixel = (v, v, v, 1) for v the largest, smallest
 * or mean x / 63 of the ray's segment; within a sample step's reach of x
 * and the 8-bit codes' half step.  Grazing rays (segments under 2 voxels)
 * are not judged. */
static void closed_form(const char *renderer)
{
    static const struct {
        double eye[3], at[3], cx;
    } views[] = {
        {{150, 60, 120}, {31.5, 31.5, 31.5}, 63}, /* perspective, oblique */
        {{-60, 20, 90}, {31.5, 31.5, 31.5}, 40},  /* x > 40 clipped away */
    };
    const enum trex_blend modes[] = {TREX_BLEND_MIP, TREX_BLEND_MINIP, TREX_BLEND_AVERAGE};
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++)
        for (size_t m = 0; m < 3; m++) {
            struct scene_opts o;
            opts(&o, renderer, modes[m]);
            o.tf_path = "grayscale";
            o.have_eye = o.have_at = o.have_up = 1;
            memcpy(o.eye, views[v].eye, sizeof o.eye);
            memcpy(o.at, views[v].at, sizeof o.at);
            o.up[2] = 1;
            o.fov = 50;
            if (views[v].cx < 63) {
                o.clip.n = 1;
                o.clip.plane[0][0] = 1;
                o.clip.plane[0][3] = views[v].cx;
            }
            struct trex_pipe_still st;
            struct trex_camera cam;
            float *img = frame("ramp", &o, &st, &cam, NULL);
            if (strcmp(st.renderer, renderer)) {
                fprintf(stderr, "%s: drew with %s (%s): skipped\n", renderer, st.renderer,
                        st.notes);
                free(img);
                return;
            }
            size_t judged = 0, bad = 0, stray = 0;
            for (uint32_t y = 0; y < cam.height; y++)
                for (uint32_t x = 0; x < cam.width; x++) {
                    double ro[3], d[3], t0, t1;
                    trex_camera_ray(&cam, x, y, ro, d);
                    const float *px = img + 4 * ((size_t)y * cam.width + x);
                    int hit = segment(ro, d, views[v].cx, 0, &t0, &t1);
                    if (!hit) {
                        stray += px[3] != 0;
                        continue;
                    }
                    if (!segment(ro, d, views[v].cx, 2, &t0, &t1))
                        continue;
                    double x0 = ro[0] + t0 * d[0], x1 = ro[0] + t1 * d[0];
                    double want = modes[m] == TREX_BLEND_MIP     ? fmax(x0, x1)
                                  : modes[m] == TREX_BLEND_MINIP ? fmin(x0, x1)
                                                                 : 0.5 * (x0 + x1);
                    want /= 63;
                    /* a sample step (0.5) along x, the codes' half step, the
                     * slicer's filtering */
                    double tol = 0.5 * fabs(d[0]) / 63 + 0.004 +
                                 (strcmp(renderer, "slicer") ? 0 : 0.004);
                    judged++;
                    if (fabs(px[0] - want) > tol || fabs(px[3] - 1) > 1e-6) {
                        if (bad++ < 3)
                            fprintf(stderr, "%s %s view %zu: pixel %u,%u: %.4f (a %.3f) want %.4f\n",
                                    renderer, trex_blend_name(modes[m]), v, x, y, px[0], px[3],
                                    want);
                    }
                }
            fprintf(stderr, "%s %s view %zu: %zu pixels judged, %zu off, %zu stray; %u bricks, %llu "
                            "samples\n",
                    renderer, trex_blend_name(modes[m]), v, judged, bad, stray, st.rendered,
                    (unsigned long long)st.samples);
            CHECK(judged > 1000 && bad == 0 && stray == 0, "%s %s view %zu: %zu of %zu off, %zu stray",
                  renderer, trex_blend_name(modes[m]), v, bad, judged, stray);
            free(img);
        }
}

static double mean_abs(const float *a, const double *ref, size_t n, double *mx)
{
    double s = 0;
    *mx = 0;
    for (size_t i = 0; i < n; i++) {
        double d = fabs(a[i] - ref[i]);
        s += d;
        *mx = d > *mx ? d : *mx;
    }
    return s / n;
}

/* Every mode on rt and on extreme (missing values) against the reference,
 * the slicer against the ray caster, also with a transfer function opaque
 * below 2 and transparent above. */
static void against_reference(void)
{
    const char *tf = t_tmp("%s/low.tf", dir);
    FILE *f = fopen(tf, "w");
    REQUIRE(f, "%s", tf);
    fputs("color 1 0.2 0.4 1\ncolor 3 1 0.8 0.1\nopacity 2.0 1\nopacity 2.2 0\n", f);
    fclose(f);
    static const struct {
        const char *store, *tf;
    } cases[] = {{"rt", NULL}, {"rt", "low"}, {"extreme", NULL}};
    const enum trex_blend modes[] = {TREX_BLEND_MIP, TREX_BLEND_MINIP, TREX_BLEND_AVERAGE};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++)
        for (size_t m = 0; m < 3; m++) {
            struct scene_opts o;
            opts(&o, "raycast", modes[m]);
            if (cases[c].tf)
                o.tf_path = tf;
            struct trex_pipe_still st;
            double *ref;
            float *img = frame(cases[c].store, &o, &st, NULL, &ref);
            size_t n = (size_t)o.width * o.height * 4, covered = 0;
            for (size_t i = 3; i < n; i += 4)
                covered += ref[i] > 0.1;
            double mx, mean = mean_abs(img, ref, n, &mx);
            fprintf(stderr, "%s%s %s: raycast vs reference mean %.5f max %.4f; %zu covered, %u "
                            "bricks transparent\n",
                    cases[c].store, cases[c].tf ? " (opaque below 2)" : "",
                    trex_blend_name(modes[m]), mean, mx, covered, st.transparent);
            CHECK(covered > 500 && mean < 0.01, "%s %s: mean %.5f max %.4f, %zu covered",
                  cases[c].store, trex_blend_name(modes[m]), mean, mx, covered);
            o.renderer = trex_renderer_find("slicer");
            float *sl = t_slicer() ? frame(cases[c].store, &o, &st, NULL, NULL) : NULL;
            if (sl && !strcmp(st.renderer, "slicer")) {
                double smx, smean = mean_abs(sl, ref, n, &smx);
                CHECK(smean < 0.012, "%s %s: slicer vs reference mean %.5f max %.4f",
                      cases[c].store, trex_blend_name(modes[m]), smean, smx);
            }
            free(sl);
            free(img);
            free(ref);
        }
}

/* mip on the ramp seen from +x: the nearest bricks hold the largest
 * codes, come first, and every other brick's rays stop before they start,
 * so mip takes the samples of one brick in four along x, the mean all. */
static void running_extreme(void)
{
    struct scene_opts o;
    opts(&o, "raycast", TREX_BLEND_MIP);
    o.have_eye = o.have_at = 1;
    o.eye[0] = 300, o.eye[1] = o.eye[2] = 31.5;
    o.at[0] = 0, o.at[1] = o.at[2] = 31.5;
    o.up[2] = 1, o.have_up = 1;
    o.ortho = 70;
    o.tf_path = "grayscale";
    struct trex_pipe_still mip, avg;
    float *a = frame("ramp", &o, &mip, NULL, NULL);
    o.q.blend = TREX_BLEND_AVERAGE;
    float *b = frame("ramp", &o, &avg, NULL, NULL);
    fprintf(stderr, "ramp from +x: mip %llu samples, average %llu\n",
            (unsigned long long)mip.samples, (unsigned long long)avg.samples);
    CHECK(mip.samples * 3 < avg.samples, "mip %llu samples, average %llu",
          (unsigned long long)mip.samples, (unsigned long long)avg.samples);
    /* and the picture is still the maximum: x = 63 on every covered ray */
    size_t bad = 0, covered = 0;
    for (size_t i = 0; i < (size_t)o.width * o.height; i++)
        if (a[4 * i + 3] > 0) {
            covered++;
            bad += fabs(a[4 * i] - 1) > 0.01;
        }
    CHECK(covered > 1000 && bad == 0, "mip from +x: %zu of %zu pixels not the maximum", bad,
          covered);
    free(a);
    free(b);
}

/* Which bricks a frame may leave out (trex_brick_classify): a brick whose
 * codes are transparent may hide, under mip, everything below its maximum,
 * so it stays unless those are transparent too; minip likewise above its
 * minimum; the mean needs every brick with data. */
static void leave_out(void)
{
    struct trex_tf tf = {0};
    struct trex_tf_color col[2] = {{0, 1, 1, 1}, {255, 1, 1, 1}};
    /* opaque over codes [0, 100], transparent from 110 on */
    struct trex_tf_alpha al[2] = {{100, 1}, {110, 0}};
    tf.color = col, tf.ncolor = 2, tf.alpha = al, tf.nalpha = 2;
    double value[256];
    for (int q = 0; q < 256; q++)
        value[q] = q;
    struct trex_tf_table tab;
    REQUIRE(trex_tf_table_build(&tab, &tf, value, 256, 1.0) == 0, "table");
    struct trex_camera cam = {.eye = {8, 8, 100}, .at = {8, 8, 0}, .up = {0, 1, 0}, .fov = 40,
                              .width = 32, .height = 32};
    struct trex_err e;
    REQUIRE(trex_camera_init(&cam, &e) == 0, "%s", e.msg);
    struct trex_volume vol = {{16, 16, 16}, {1, 1, 1}, {0, 0, 0}};
    struct trex_render_params rp = {.cam = &cam, .vol = &vol, .tf = &tab, .step = 0.5};
    const uint32_t lo[3] = {0, 0, 0}, hi[3] = {16, 16, 16};
    int32_t fp[4];
    static const struct {
        enum trex_blend b;
        uint32_t qmin, qmax;
        int want;
    } cases[] = {
        {TREX_BLEND_COMPOSITE, 150, 200, TREX_BRICK_TRANSPARENT},
        {TREX_BLEND_MIP, 150, 200, TREX_BRICK_VISIBLE},   /* hides what is below */
        {TREX_BLEND_MINIP, 150, 200, TREX_BRICK_TRANSPARENT}, /* all above transparent */
        {TREX_BLEND_MINIP, 20, 40, TREX_BRICK_VISIBLE},
        {TREX_BLEND_AVERAGE, 150, 200, TREX_BRICK_VISIBLE},
        {TREX_BLEND_MIP, 1, 0, TREX_BRICK_TRANSPARENT},   /* no data */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        rp.q.blend = cases[i].b;
        int got = trex_brick_classify(&rp, cases[i].qmin, cases[i].qmax, lo, hi, fp);
        CHECK(got == cases[i].want, "%s, codes %u..%u: %d, want %d", trex_blend_name(cases[i].b),
              cases[i].qmin, cases[i].qmax, got, cases[i].want);
    }
    /* transparent below instead: mip may leave out a brick of low codes */
    struct trex_tf_alpha below[2] = {{100, 0}, {110, 1}};
    tf.alpha = below;
    trex_tf_table_free(&tab);
    REQUIRE(trex_tf_table_build(&tab, &tf, value, 256, 1.0) == 0, "table");
    rp.q.blend = TREX_BLEND_MIP;
    CHECK(trex_brick_classify(&rp, 20, 90, lo, hi, fp) == TREX_BRICK_TRANSPARENT &&
              trex_brick_classify(&rp, 20, 120, lo, hi, fp) == TREX_BRICK_VISIBLE,
          "mip with the low codes transparent");
    rp.q.blend = TREX_BLEND_MINIP;
    CHECK(trex_brick_classify(&rp, 20, 90, lo, hi, fp) == TREX_BRICK_VISIBLE,
          "minip keeps a brick whose minimum hides what is above");
    trex_tf_table_free(&tab);
}

static void cli(void)
{
    const char *r = t_tmp("%s render %s/rt -t 0 -o %s/b.png --size 16x16", trex, dir, dir);
    CHECK(t_run("%s --blend max", r) == 1 && strstr(t_last_err, "--blend: expected composite"),
          "bad mode: %s", t_last_err);
    CHECK(t_run("%s --blend mip --shade", r) != 0 &&
              strstr(t_last_err, "--shade (or a lighting option) applies to --blend composite only"),
          "mip --shade: %s", t_last_err);
    CHECK(t_run("%s --blend minip", r) == 0 && t_run("%s --blend average --reference", r) == 0,
          "minip, average --reference: %s", t_last_err);
    CHECK(t_run("%s play %s/rt -q --size 16x16 --blend mip", trex, dir) == 0, "play --blend: %s",
          t_last_err);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_blend TREX");
    trex = argv[1];
    dir = t_tmpdir("blend");
    REQUIRE(t_run("%s gen ramp -o %s/ramp --dims 64 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    REQUIRE(t_run("%s gen rt -o %s/rt --dims 48 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    REQUIRE(t_run("%s gen extreme -o %s/extreme --dims 40 --steps 1 --brick 16", trex, dir) == 0,
            "%s", t_last_err);
    closed_form("raycast");
    if (t_slicer())
        closed_form("slicer");
    against_reference();
    leave_out();
    running_extreme();
    cli();
    t_rm_rf(dir);
    return t_done();
}
