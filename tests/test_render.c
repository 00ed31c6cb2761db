/* Rendering and compositing at their extremes and against closed forms:
 * opacity correction for alpha near 0 and 1 and step ratios 1e-6..1e6;
 * a constant box and a
 * ramp seen face-on against 1 - (1 - a)^(L / unit); bricked against
 * unbricked renders (no seams: eye inside the volume, inside a brick, on
 * a brick face, rays grazing brick faces); the float64 reference; NaN-free
 * renders of `gen extreme`; 10 000 nearly transparent layers; a 1x1 image
 * and a 1x1x1 volume. */
#include "harness.h"
#include "spike.h"
#include "scene.h"
#include "scene_frame.h"

#include <float.h>
#include <math.h>

static const char *trex, *dir;

static void opacity_extremes(void)
{
    const double alphas[] = {0, 1e-300, 1e-12, 1e-6, 0.5, 1 - 1e-6, 1 - 1e-12, 1};
    double prev_a[64];
    int na = sizeof alphas / sizeof alphas[0];
    for (int ri = 0; ri <= 48; ri++) {
        double ratio = pow(10, -6 + ri * 0.25);
        double prev = -1;
        for (int i = 0; i < na; i++) {
            double a = trex_opacity_correct(alphas[i], ratio);
            CHECK(a >= 0 && a <= 1 && !isnan(a), "alpha %g ratio %g -> %g", alphas[i], ratio, a);
            CHECK(a >= prev, "not monotone in alpha at %g ratio %g", alphas[i], ratio);
            prev = a;
            if (ri > 0)
                CHECK(a >= prev_a[i], "not monotone in ratio at alpha %g ratio %g", alphas[i],
                      ratio);
            prev_a[i] = a;
            long double ref = alphas[i] >= 1 ? 1.0L
                              : 1.0L - powl(1.0L - (long double)alphas[i], (long double)ratio);
            if (alphas[i] < 1e-3) /* 1 - (1 - a)^r loses digits in long double too */
                ref = -expm1l((long double)ratio * log1pl(-(long double)alphas[i]));
            double err = fabs((double)(a - ref));
            CHECK(err <= 1e-14 * (double)fabsl(ref) + 1e-300 || err <= 4 * DBL_EPSILON,
                  "alpha %g ratio %g: %.17g vs reference %.17Lg", alphas[i], ratio, a, ref);
        }
    }
    CHECK(trex_opacity_correct(NAN, 1) == 0 && trex_opacity_correct(0.5, NAN) == 0, "NaN in");
    CHECK(trex_opacity_correct(-1, 1) == 0 && trex_opacity_correct(2, 1) == 1, "out of range");
    CHECK(trex_opacity_correct(0.5, INFINITY) == 1 && trex_opacity_correct(0.5, 0) == 0, "ratio ends");
    /* a very opaque medium: optical depth >> 1 per step stays finite */
    CHECK(trex_opacity_correct(1 - 1e-15, 1e6) == 1, "opaque");
}

static void write_tf(const char *path, const char *text)
{
    REQUIRE(t_write_file(path, text, strlen(text)) == 0, "write tf");
}

static struct trex_store *open_store(const char *name)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/%s", dir, name), &s, &e) == 0, "%s", e.msg);
    return s;
}

/* What the tests read of a render. */
struct scene_stats {
    uint64_t samples;
};

/* Render a store with the given options into a newly allocated float
 * RGBA copy of the frame: one frame through the pipeline, as `trex
 * render` draws it. */
static float *render(const char *store, struct scene_opts *o, uint32_t t, struct scene_stats *st)
{
    struct trex_store *s = open_store(store);
    struct t_frame_info info;
    float *img = t_scene_frame(s, o, t, &info);
    if (st)
        st->samples = info.samples;
    trex_store_close(s);
    return img;
}

/* The float64 reference of the scene's view of step t. */
static int reference(struct scene *sc, uint32_t t, unsigned substeps, double *out, struct trex_err *e)
{
    return scene_reference(sc, t, sc->step, substeps, NULL, out, e);
}

static double max_diff(const float *a, const float *b, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n; i++) {
        double d = fabs((double)a[i] - b[i]);
        m = d > m || d != d ? d : m;
    }
    return m;
}

static void closed_forms(void)
{
    /* box: constant density, opacity 0.05 per unit everywhere, white */
    char *tf = t_fmt("%s/const.tf", dir);
    write_tf(tf, "color 0 1 1 1\nopacity 0 0.05\nopacity 1 0.05\n");
    REQUIRE(t_run("%s gen box -o %s/box8 --dims 33 --steps 1 --brick 8", trex, dir) == 0, "%s",
            t_last_err);
    REQUIRE(t_run("%s gen box -o %s/box1 --dims 33 --steps 1 --brick 64", trex, dir) == 0, "%s",
            t_last_err);
    struct scene_opts o;
    scene_opts_init(&o);
    o.width = o.height = 33;
    o.ortho = 33; /* pixel centres on voxel centres */
    o.have_eye = o.have_at = 1;
    o.eye[0] = o.at[0] = 16, o.eye[1] = o.at[1] = 16;
    o.eye[2] = 34; /* 4 steps of 0.5 above the top face */
    o.at[2] = 0;
    o.tf_path = tf;
    o.step = 0.5;
    o.unit = 1;
    o.q.ert = 1;
    double expect = 1 - pow(1 - 0.05, 32.0);
    const char *stores[] = {"box8", "box1"};
    float *img[2];
    for (int k = 0; k < 2; k++) {
        img[k] = render(stores[k], &o, 0, NULL);
        int bad = 0;
        for (int y = 1; y < 32 && !bad; y++)
            for (int x = 1; x < 32 && !bad; x++) {
                const float *p = img[k] + 4 * (y * 33 + x);
                if (fabs(p[3] - expect) > 2e-6 || fabs(p[0] - expect) > 2e-6) {
                    CHECK(0, "%s pixel %d,%d: alpha %.9g, expected 1-(1-a)^L = %.9g", stores[k], x,
                          y, p[3], expect);
                    bad = 1;
                }
            }
    }
    CHECK(max_diff(img[0], img[1], 33 * 33 * 4) <= 1e-5, "box: bricked vs unbricked %g",
          max_diff(img[0], img[1], 33 * 33 * 4));
    free(img[0]);
    free(img[1]);

    /* pre-integrated, the segments cover exactly the ray's path through the
     * volume, whatever the step and where the eye is: from outside with a
     * step that does not divide the path (post-classification is off by
     * the part of a step its samples over- or under-count), jittered or
     * not, and from inside (the path starts at the eye) */
    const struct { double eye, step; int jitter; } box_pre[] = {
        {34.3, 0.7, 0}, {34.3, 0.7, 1}, {33.05, 1.9, 0}, {20.3, 0.7, 0}, {20.3, 0.3, 0}};
    for (size_t i = 0; i < sizeof box_pre / sizeof box_pre[0]; i++) {
        o.eye[2] = box_pre[i].eye;
        o.step = box_pre[i].step;
        o.q.jitter = box_pre[i].jitter;
        o.q.preint = 1;
        double path = box_pre[i].eye > 32 ? 32 : box_pre[i].eye;
        double want = 1 - pow(1 - 0.05, path);
        float *pi = render("box8", &o, 0, NULL);
        const float *c = pi + 4 * (16 * 33 + 16);
        CHECK(fabs(c[3] - want) < 4e-6 && fabs(c[0] - want) < 4e-6,
              "pre-integrated box, eye at z %g, step %g%s: alpha %.9g, expected %.9g",
              box_pre[i].eye, box_pre[i].step, box_pre[i].jitter ? ", jittered" : "", c[3], want);
        free(pi);
        if (i == 0) { /* the same view post-classified is off by more */
            o.q.preint = 0;
            float *po = render("box8", &o, 0, NULL);
            double pa = po[4 * (16 * 33 + 16) + 3];
            CHECK(fabs(pa - want) > 1e-4, "post-classified box, step 0.7: alpha %.9g, the exact %.9g",
                  pa, want);
            free(po);
        }
    }
    o.eye[2] = 34, o.step = 0.5, o.q.jitter = 0, o.q.preint = 0;

    /* ramp: opacity = value = x / (X - 1) (quantized to 8 bits) */
    write_tf(tf, "color 0 1 1 1\nopacity 0 0\nopacity 1 1\n");
    REQUIRE(t_run("%s gen ramp -o %s/ramp --dims 33 --steps 1 --brick 8", trex, dir) == 0, "%s",
            t_last_err);
    o.q.ert = 1;
    float *r = render("ramp", &o, 0, NULL);
    for (int x = 0; x < 33; x++) {
        double q = round(255.0 * x / 32), a = q / 255;
        double e = a >= 1 ? 1 : 1 - pow(1 - a, 32.0);
        if (x == 32)
            e = 0; /* the last voxel centre is outside the half-open extent */
        const float *p = r + 4 * (16 * 33 + x);
        CHECK(fabs(p[3] - e) <= 4e-6, "ramp column %d: %.9g, expected %.9g", x, p[3], e);
    }
    free(r);

    /* shell: against its analytic chord along the axis through the centre,
     * and the bricked render against the float64 reference at matching
     * step, for all three analytic fields */
    REQUIRE(t_run("%s gen shell -o %s/shell --dims 65 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    write_tf(tf, "color 0 1 1 1\nopacity 0 0\nopacity 1 0.2\n");
    scene_opts_init(&o);
    o.width = o.height = 65;
    o.ortho = 65;
    o.have_eye = o.have_at = 1;
    o.eye[0] = o.at[0] = 32, o.eye[1] = o.at[1] = 32;
    o.eye[2] = 66;
    o.at[2] = 0;
    o.tf_path = tf;
    o.step = 0.25;
    o.unit = 1;
    o.q.ert = 1;
    float *sh = render("shell", &o, 0, NULL);
    /* the shell is 1 where | r / 32.5 - 0.6 | <= 0.05: along the centre axis
     * two crossings of 0.1 * 32.5 = 3.25 voxels each; the trilinear field
     * of the voxelized shell integrates to the number of voxel centres
     * inside, within one voxel per crossing */
    int inside = 0;
    for (int k = 0; k < 64; k++) {
        double dz = (k + 0.5 - 32.5) / 32.5, rr = fabs(dz);
        inside += fabs(rr - 0.6) <= 0.05;
    }
    double a_lo = 1 - pow(1 - 0.2, inside - 2.0), a_hi = 1 - pow(1 - 0.2, inside + 2.0);
    double a_c = sh[4 * (32 * 65 + 32) + 3];
    CHECK(a_c >= a_lo && a_c <= a_hi, "shell centre: alpha %g outside [%g, %g] (%d voxels inside)",
          a_c, a_lo, a_hi, inside);
    double analytic = 1 - pow(1 - 0.2, 2 * 0.1 * 32.5);
    CHECK(fabs(a_c - analytic) < 0.15, "shell centre: alpha %g vs analytic chord %g", a_c, analytic);
    free(sh);
    const char *fields[] = {"box8", "ramp", "shell"};
    for (int f = 0; f < 3; f++) {
        float *fimg = render(fields[f], &o, 0, NULL);
        struct trex_store *st = open_store(fields[f]);
        struct scene sc;
        struct trex_err msg;
        REQUIRE(scene_init(&sc, st, &o, &(uint32_t){0}, 1, &msg) == 0, "%s", msg.msg);
        size_t n = (size_t)65 * 65 * 4;
        double *ref = malloc(sizeof(double) * n), worst = 0;
        REQUIRE(reference(&sc, 0, 1, ref, &msg) == 0, "%s", msg.msg);
        for (size_t i = 0; i < n; i++)
            worst = fmax(worst, fabs(ref[i] - fimg[i]));
        CHECK(worst < 2e-3, "%s: bricked render vs float64 reference at the same step: %g",
              fields[f], worst);
        free(ref);
        scene_free(&sc);
        trex_store_close(st);
        free(fimg);
    }
    free(tf);
}

static void seams(void)
{
    REQUIRE(t_run("%s gen rt -o %s/rt8 --dims 37x33x29 --steps 2 --brick 8 --bits 12", trex, dir) == 0,
            "%s", t_last_err);
    REQUIRE(t_run("%s gen rt -o %s/rt1 --dims 37x33x29 --steps 2 --brick 64 --bits 12", trex, dir) ==
                0,
            "%s", t_last_err);
    char *tf = t_fmt("%s/rt.tf", dir);
    write_tf(tf, "color 1 0 0 1\ncolor 2 1 1 1\ncolor 3 1 0 0\nopacity 1 0\nopacity 1.6 0\n"
                 "opacity 2 0.6\nopacity 2.6 0.1\nopacity 3 0\n");
    struct {
        const char *what;
        double eye[3], at[3], ortho;
        uint32_t w, h;
    } views[] = {
        {"outside, oblique", {70, -40, 60}, {18, 16, 14}, 0, 64, 48},
        {"eye inside the volume", {20, 15, 13}, {36, 30, 2}, 0, 48, 48},
        {"eye inside a brick", {4.5, 4.5, 4.5}, {30, 20, 25}, 0, 40, 40},
        {"eye on a brick face", {8, 8, 8}, {30, 30, 1}, 0, 40, 40},
        /* axis-parallel rays, pixel centres on brick faces x = 8, 16, ... */
        {"grazing brick faces", {18, 16, 60}, {18, 16, 0}, 37, 37, 33},
        {"rays along x", {80, 16, 14}, {0, 16, 14}, 33, 33, 29},
    };
    uint64_t skipped_all = 0, all_all = 0;
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        struct scene_opts o;
        scene_opts_init(&o);
        o.width = views[v].w;
        o.height = views[v].h;
        o.have_eye = o.have_at = 1;
        memcpy(o.eye, views[v].eye, sizeof o.eye);
        memcpy(o.at, views[v].at, sizeof o.at);
        o.ortho = views[v].ortho;
        if (o.ortho)
            o.up[0] = 0, o.up[1] = 1, o.up[2] = 0;
        if (views[v].eye[0] == 80)
            o.up[0] = 0, o.up[1] = 0, o.up[2] = 1;
        o.tf_path = tf;
        o.q.ert = 1;
        float *a = render("rt8", &o, 1, NULL), *b = render("rt1", &o, 1, NULL);
        size_t n = (size_t)o.width * o.height * 4;
        o.threads = 1;
        float *a1 = render("rt8", &o, 1, NULL);
        o.threads = 3;
        o.compositors = 2;
        float *a3 = render("rt8", &o, 1, NULL);
        CHECK(!memcmp(a1, a, n * sizeof(float)) && !memcmp(a3, a, n * sizeof(float)),
              "%s: 1, 2 and 3 threads give different images", views[v].what);
        /* the loops take the same samples and give the same image, with
         * and without early termination (the AVX-512 loop samples ahead
         * of its lookups and of termination, and must add none of it) */
        for (int e = 0; e < 2; e++) {
            o.q.ert = e ? 0.99f : 1;
            struct scene_stats st[3];
            float *im[3];
            for (int k = 0; k < 3; k++) {
                o.q.simd = k == 0 ? TREX_SIMD_AUTO : k == 1 ? TREX_SIMD_SCALAR : TREX_SIMD_AVX2;
                im[k] = render("rt8", &o, 1, &st[k]); /* AVX2 even where AVX-512 is there */
            }
            o.q.simd = TREX_SIMD_AUTO;
            CHECK(e || !memcmp(im[0], a, n * sizeof(float)), "%s: a second render differs",
                  views[v].what);
            CHECK(!memcmp(im[1], im[0], n * sizeof(float)),
                  "%s, ert %g: vector and scalar loops differ (%g)", views[v].what, o.q.ert,
                  max_diff(im[1], im[0], n));
            CHECK(!memcmp(im[2], im[0], n * sizeof(float)),
                  "%s, ert %g: AVX2 and default loops differ (%g)", views[v].what, o.q.ert,
                  max_diff(im[2], im[0], n));
            CHECK(st[1].samples == st[0].samples && st[2].samples == st[0].samples,
                  "%s, ert %g: samples %llu (default), %llu (scalar), %llu (AVX2)", views[v].what,
                  o.q.ert, (unsigned long long)st[0].samples, (unsigned long long)st[1].samples,
                  (unsigned long long)st[2].samples);
            for (int k = 0; k < 3; k++)
                free(im[k]);
        }
        o.q.ert = 1;
        o.q.skip = 0;
        struct scene_stats s_skip, s_all;
        float *ns = render("rt8", &o, 1, &s_all);
        o.q.skip = 1;
        free(render("rt8", &o, 1, &s_skip));
        CHECK(!memcmp(ns, a, n * sizeof(float)), "%s: empty-space skipping changes the image",
              views[v].what);
        CHECK(s_skip.samples <= s_all.samples, "%s: skipping added samples", views[v].what);
        skipped_all += s_skip.samples, all_all += s_all.samples;
        free(ns);
        /* early termination across bricks (occlusion): within 1 - ert of
         * the full integral, for bricked and unbricked alike */
        o.q.ert = 0.99;
        float *ea = render("rt8", &o, 1, NULL), *eb = render("rt1", &o, 1, NULL);
        CHECK(max_diff(ea, a, n) <= 0.0101 && max_diff(eb, b, n) <= 0.0101,
              "%s: early termination costs more than 1 - ert (%g, %g)", views[v].what,
              max_diff(ea, a, n), max_diff(eb, b, n));
        free(ea);
        free(eb);
        o.q.ert = 1;
        free(a1);
        free(a3);
        double d = max_diff(a, b, n), sum = 0;
        for (size_t i = 0; i < n; i++)
            sum += b[i];
        CHECK(d <= 1e-5, "%s: bricked vs unbricked differ by %g", views[v].what, d);
        CHECK(sum > 1, "%s: the view shows nothing (sum %g)", views[v].what, sum);
        /* the float64 reference at the same sample positions */
        struct trex_store *s = open_store("rt1");
        struct scene sc;
        struct trex_err msg;
        REQUIRE(scene_init(&sc, s, &o, &(uint32_t){0}, 1, &msg) == 0, "%s", msg.msg);
        double *ref = malloc(sizeof(double) * n);
        REQUIRE(reference(&sc, 1, 1, ref, &msg) == 0, "%s", msg.msg);
        double worst = 0;
        for (size_t i = 0; i < n; i++)
            worst = fmax(worst, fabs(ref[i] - b[i]));
        CHECK(worst < 2e-3, "%s: fast vs float64 reference differ by %g", views[v].what, worst);
        free(ref);
        scene_free(&sc);
        trex_store_close(s);
        free(a);
        free(b);
    }
    CHECK(skipped_all < all_all * 0.95, "empty-space skipping saved under 5%% (%llu of %llu)",
          (unsigned long long)skipped_all, (unsigned long long)all_all);
    free(tf);
}

static void extremes(void)
{
    REQUIRE(t_run("%s gen extreme -o %s/ex --dims 30 --steps 4 --brick 8 --bits 16", trex, dir) == 0,
            "%s", t_last_err);
    char *tf = t_fmt("%s/ex.tf", dir);
    /* a spike narrower than one code, and huge physical values */
    write_tf(tf, "color 1e-30 1 0 0\ncolor 1e30 0 0 1\nopacity 1e-30 0.9\nopacity 1 0.0\n"
                 "opacity 1e29 1\nopacity 1e30 1\n");
    struct scene_opts o;
    scene_opts_init(&o);
    o.width = 40, o.height = 30;
    o.tf_path = tf;
    for (uint32_t t = 0; t < 4; t++) {
        float *img = render("ex", &o, t, NULL);
        int nan = 0;
        for (size_t i = 0; i < 40 * 30 * 4; i++)
            nan += !isfinite(img[i]) || img[i] < 0 || img[i] > 1.0001f;
        CHECK(nan == 0, "extreme step %u: %d bad pixel values", t, nan);
        free(img);
    }
    free(tf);
    /* 1x1 image, 1x1x1 volume, a 1-voxel-thick slab */
    REQUIRE(t_run("%s gen box -o %s/one --dims 1 --steps 1", trex, dir) == 0, "%s", t_last_err);
    REQUIRE(t_run("%s gen box -o %s/slab --dims 1x20x20 --steps 1", trex, dir) == 0, "%s", t_last_err);
    scene_opts_init(&o);
    o.width = o.height = 1;
    float *img = render("box8", &o, 0, NULL);
    CHECK(img[3] > 0 && img[3] <= 1, "1x1 image of a box: alpha %g", img[3]);
    free(img);
    o.width = o.height = 8;
    img = render("one", &o, 0, NULL);
    for (int i = 0; i < 8 * 8 * 4; i++)
        CHECK(img[i] == 0, "1x1x1 volume has no extent, pixel value %g", img[i]);
    free(img);
    img = render("slab", &o, 0, NULL);
    free(img);
}

/* A spike in opacity narrower than one quantization step: the code table
 * misses it (post-classification; its error is reported), pre-integration
 * catches it at every step length and converges to the closed form. */
static void spike(void)
{
    REQUIRE(t_run("%s gen ramp -o %s/ramp256 --dims 256x4x4 --steps 1 --brick 64", trex, dir) == 0,
            "%s", t_last_err);
    char *tf = t_fmt("%s/spike.tf", dir);
    char text[256];
    spike_tf(text, sizeof text);
    write_tf(tf, text);
    double expect = spike_closed_form();
    const double steps[] = {1, 0.5, 0.25, 0.125};
    double prev = -1;
    for (int pi = 0; pi < 2; pi++)
        for (size_t si = 0; si < sizeof steps / sizeof steps[0]; si++) {
            struct scene_opts o;
            scene_opts_init(&o);
            o.width = 3, o.height = 3;
            o.ortho = 3;
            o.have_eye = o.have_at = 1;
            o.eye[0] = -8, o.eye[1] = 1.5, o.eye[2] = 1.5;
            o.at[0] = 100, o.at[1] = 1.5, o.at[2] = 1.5;
            o.up[0] = 0, o.up[1] = 0, o.up[2] = 1;
            o.tf_path = tf;
            o.step = steps[si];
            o.unit = 1;
            o.q.ert = 1;
            o.q.preint = pi;
            float *img = render("ramp256", &o, 0, NULL);
            double a = img[4 * 4 + 3]; /* centre pixel */
            free(img);
            spike_check("raycast", pi, steps[si], a, expect, &prev);
        }
    free(tf);
}

/* Empty-space skipping: the cells' Chebyshev distances against brute
 * force, and on a sparse shell in one brick of 12^3 cells (long jumps
 * through empty cells) every loop (scalar, AVX2, AVX-512) with and without
 * skipping gives the same image, and the loops evaluate the same samples. */
static void skipping(void)
{
    uint32_t nc[3] = {7, 5, 9};
    size_t n = 7 * 5 * 9;
    uint16_t *mm = malloc(sizeof(uint16_t) * 2 * n);
    uint8_t *e = malloc(n);
    struct trex_tf_table tab = {0};
    tab.n = 256;
    tab.rgba = calloc(4 * 257, sizeof(float)); /* n + 1, as trex_tf_table_build makes it */
    tab.nonzero = calloc(257, sizeof(uint32_t));
    REQUIRE(mm && e && tab.rgba && tab.nonzero, "out of memory");
    for (int i = 0; i < 256; i++) {
        tab.rgba[4 * i + 3] = i >= 200 ? 0.5f : 0; /* codes >= 200 are visible */
        tab.nonzero[i + 1] = tab.nonzero[i] + (i >= 200);
    }
    for (int trial = 0; trial < 4; trial++) {
        unsigned seed = 12345u + (unsigned)trial;
        for (size_t i = 0; i < n; i++) {
            seed = seed * 1103515245u + 12345u;
            int vis = trial == 3 ? 0 : ((seed >> 16) % 97) < (unsigned)(trial * 3 + 1);
            mm[2 * i] = vis ? 150 : 0;
            mm[2 * i + 1] = vis ? 210 : 100;
        }
        trex_cells_classify(mm, nc, &tab, NULL, e);
        int bad = 0;
        for (int z = 0; z < 9; z++)
            for (int y = 0; y < 5; y++)
                for (int x = 0; x < 7; x++) {
                    int best = 255;
                    for (int qz = 0; qz < 9; qz++)
                        for (int qy = 0; qy < 5; qy++)
                            for (int qx = 0; qx < 7; qx++) {
                                size_t q = ((size_t)qz * 5 + qy) * 7 + qx;
                                if (mm[2 * q + 1] < 200)
                                    continue;
                                int d = abs(qx - x);
                                d = abs(qy - y) > d ? abs(qy - y) : d;
                                d = abs(qz - z) > d ? abs(qz - z) : d;
                                best = d < best ? d : best;
                            }
                    bad += e[((size_t)z * 5 + y) * 7 + x] != best;
                }
        CHECK(!bad, "trial %d: %d cells with a wrong distance to the nearest visible cell", trial,
              bad);
    }
    free(tab.rgba);
    free(tab.nonzero);
    free(mm);
    free(e);

    /* the cells' min/max (separable passes) against brute force, for odd
     * brick shapes, both voxel sizes, ghost 1 and 2 */
    static const uint32_t shapes[][4] = {{19, 11, 27, 1}, {10, 10, 10, 1}, {3, 5, 4, 1},
                                         {21, 9, 14, 2}, {130, 17, 9, 1}};
    for (size_t sh = 0; sh < sizeof shapes / sizeof shapes[0]; sh++)
        for (uint32_t vb = 1; vb <= 2; vb++) {
            uint32_t sd[3] = {shapes[sh][0], shapes[sh][1], shapes[sh][2]}, g = shapes[sh][3], nc3[3];
            size_t nv = (size_t)sd[0] * sd[1] * sd[2];
            uint32_t ncells = trex_cells_count(sd, g, nc3);
            uint8_t *vox = malloc(nv * vb);
            uint16_t *got = malloc(sizeof(uint16_t) * 2 * ncells);
            REQUIRE(vox && got, "out of memory");
            unsigned seed = 777u + (unsigned)sh;
            for (size_t i = 0; i < nv * vb; i++) {
                seed = seed * 1103515245u + 12345u;
                vox[i] = (uint8_t)(seed >> 16);
            }
            trex_cells_minmax(vox, sd, g, vb, got);
            int bad = 0;
            for (uint32_t cz = 0; cz < nc3[2]; cz++)
                for (uint32_t cy = 0; cy < nc3[1]; cy++)
                    for (uint32_t cx = 0; cx < nc3[0]; cx++) {
                        uint32_t c[3] = {cx, cy, cz}, lo[3], hi[3], mn = 0xffff, mx = 0;
                        for (int ax = 0; ax < 3; ax++) {
                            lo[ax] = g + c[ax] * TREX_CELL;
                            hi[ax] = lo[ax] + TREX_CELL + 1 < sd[ax] ? lo[ax] + TREX_CELL + 1 : sd[ax];
                        }
                        for (uint32_t z = lo[2]; z < hi[2]; z++)
                            for (uint32_t y = lo[1]; y < hi[1]; y++)
                                for (uint32_t x = lo[0]; x < hi[0]; x++) {
                                    size_t k = ((size_t)z * sd[1] + y) * sd[0] + x;
                                    uint32_t q = vb == 1 ? vox[k] : ((const uint16_t *)vox)[k];
                                    mn = q < mn ? q : mn;
                                    mx = q > mx ? q : mx;
                                }
                        size_t i = ((size_t)cz * nc3[1] + cy) * nc3[0] + cx;
                        bad += got[2 * i] != mn || got[2 * i + 1] != mx;
                    }
            CHECK(!bad, "cells min/max %ux%ux%u ghost %u, %u-byte voxels: %d cells wrong", sd[0],
                  sd[1], sd[2], g, vb, bad);
            free(vox);
            free(got);
        }

    REQUIRE(t_run("%s gen shell -o %s/shell97 --dims 97 --steps 1 --brick 128", trex, dir) == 0,
            "%s", t_last_err);
    char *tf = t_fmt("%s/skip.tf", dir);
    write_tf(tf, "color 0 1 0.5 0.2\nopacity 0 0\nopacity 0.9 0\nopacity 1 0.3\n");
    static const struct {
        const char *what;
        double eye[3], at[3];
    } views[] = {
        {"outside", {150, -90, 120}, {48, 48, 48}},
        {"inside the empty centre", {50, 47, 45}, {0, 20, 96}},
        {"inside the empty corner", {3, 4, 2}, {96, 90, 80}},
    };
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        struct scene_opts o;
        scene_opts_init(&o);
        o.width = 61, o.height = 47;
        o.have_eye = o.have_at = 1;
        memcpy(o.eye, views[v].eye, sizeof o.eye);
        memcpy(o.at, views[v].at, sizeof o.at);
        o.tf_path = tf;
        o.step = 0.3;
        size_t np = (size_t)o.width * o.height * 4;
        o.q.skip = 0;
        struct scene_stats all, st[3];
        float *ref = render("shell97", &o, 0, &all);
        o.q.skip = 1;
        double sum = 0;
        for (size_t i = 0; i < np; i++)
            sum += ref[i];
        CHECK(sum > 1, "%s: the view shows nothing", views[v].what);
        for (int simd = 0; simd < 3; simd++) {
            o.q.simd = (enum trex_simd)simd; /* AUTO, SCALAR, AVX2 */
            float *img = render("shell97", &o, 0, &st[simd]);
            CHECK(!memcmp(img, ref, np * sizeof(float)),
                  "%s, loop %d: skipping changes the image (%g)", views[v].what, simd,
                  max_diff(img, ref, np));
            free(img);
        }
        CHECK(st[0].samples == st[1].samples && st[2].samples == st[1].samples,
              "%s: the loops evaluate different samples (%llu, %llu scalar, %llu AVX2)",
              views[v].what, (unsigned long long)st[0].samples, (unsigned long long)st[1].samples,
              (unsigned long long)st[2].samples);
        CHECK(st[1].samples * 2 < all.samples, "%s: skipping saved under half (%llu of %llu)",
              views[v].what, (unsigned long long)st[1].samples, (unsigned long long)all.samples);
        free(ref);
    }
    free(tf);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_render TREX");
    trex = argv[1];
    dir = t_tmpdir("render");
    opacity_extremes();
    closed_forms();
    seams();
    skipping();
    extremes();
    spike();
    t_cleanup();
    return t_done();
}
