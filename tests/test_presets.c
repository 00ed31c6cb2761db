/* Colour and opacity presets (issue 14): the built-in maps by name and
 * alias, a map spread over a range, the opacity presets at their closed
 * forms, ParaView JSON rescaled to the data range (or --range, or as
 * written), a map picked by name from a file of several, and a ramp
 * rendered face-on through viridis: every column's colour is viridis of
 * its value.  Exit 0: all passed. */
#include "harness.h"
#include "annotate.h"
#include "scene.h"
#include "scene_frame.h"

#include <math.h>
#include <png.h>

static const char *trex, *dir;

/* viridis's ends and middle, as matplotlib 3.6 gives them (8-bit) */
static const double V0[3] = {68, 1, 84}, V255[3] = {253, 231, 37};

static void names_and_maps(void)
{
    CHECK(trex_colormap_known("viridis") && trex_colormap_known("VIRIDIS") &&
              trex_colormap_known("Viridis (matplotlib)") && trex_colormap_known("Cool to Warm") &&
              trex_colormap_known("grey") && !trex_colormap_known("virdis") &&
              !trex_colormap_known(""),
          "names and aliases");
    char buf[256];
    CHECK(strstr(trex_colormap_names(buf, sizeof buf), "viridis, inferno") &&
              strstr(buf, "turbo") && strstr(buf, "coolwarm"),
          "names: %s", buf);
    static const char *const all[] = {"viridis", "inferno", "magma", "plasma", "cividis",
                                      "coolwarm", "turbo", "grayscale", "rdbu"};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
        struct trex_tf tf;
        REQUIRE(trex_tf_default(&tf, 0, 1, 0.5) == 0, "tf");
        CHECK(trex_tf_colormap(&tf, all[i], -5, 34) == 0 && tf.ncolor == 256 &&
                  tf.color[0].x == -5 && tf.color[255].x == 34,
              "%s over [-5, 34]", all[i]);
        double rgba[4];
        trex_tf_eval(&tf, 14.5, rgba); /* its opacity is the default's */
        CHECK(fabs(rgba[3] - 0.5) < 1e-12, "%s: opacity kept %g", all[i], rgba[3]);
        trex_tf_free(&tf);
    }
    struct trex_tf tf;
    REQUIRE(trex_tf_default(&tf, 0, 1, 0.5) == 0, "tf");
    REQUIRE(trex_tf_colormap(&tf, "viridis", 10, 20) == 0, "viridis");
    double lo[4], hi[4], below[4];
    trex_tf_eval(&tf, 10, lo);
    trex_tf_eval(&tf, 20, hi);
    trex_tf_eval(&tf, -1e300, below);
    for (int c = 0; c < 3; c++) {
        CHECK(fabs(lo[c] - V0[c] / 255) < 1e-12 && fabs(hi[c] - V255[c] / 255) < 1e-12,
              "viridis ends, channel %d: %g %g", c, lo[c], hi[c]);
        CHECK(below[c] == lo[c], "below the range: the first colour");
    }
    CHECK(trex_tf_colormap(&tf, "nope", 0, 1) == -EINVAL, "unknown map");
    /* a degenerate range still spreads the map */
    CHECK(trex_tf_colormap(&tf, "magma", 3, 3) == 0 && tf.color[255].x > tf.color[0].x,
          "constant range");
    trex_tf_free(&tf);
}

static double alpha_at(const struct trex_tf *tf, double x)
{
    double rgba[4];
    trex_tf_eval(tf, x, rgba);
    return rgba[3];
}

static void opacity_presets(void)
{
    struct trex_tf tf;
    struct trex_err e;
    REQUIRE(trex_tf_default(&tf, 0, 1, 0.5) == 0, "tf");
    REQUIRE(trex_tf_opacity(&tf, "ramp", 2, 6, 0.4, &e) == 0, "%s", e.msg);
    CHECK(alpha_at(&tf, 2) == 0 && fabs(alpha_at(&tf, 4) - 0.2) < 1e-15 && alpha_at(&tf, 6) == 0.4 &&
              alpha_at(&tf, 100) == 0.4 && alpha_at(&tf, -100) == 0,
          "ramp");
    REQUIRE(trex_tf_opacity(&tf, "flat", 2, 6, 0.3, &e) == 0, "%s", e.msg);
    CHECK(alpha_at(&tf, -1e300) == 0.3 && alpha_at(&tf, 1e300) == 0.3, "flat");
    REQUIRE(trex_tf_opacity(&tf, "tent:0.25,0.5", 0, 8, 1, &e) == 0, "%s", e.msg);
    /* peak at 2, zero at 0 and 4 */
    CHECK(alpha_at(&tf, 2) == 1 && alpha_at(&tf, 0) == 0 && alpha_at(&tf, 4) == 0 &&
              fabs(alpha_at(&tf, 3) - 0.5) < 1e-15 && alpha_at(&tf, 7) == 0,
          "tent: %g %g %g", alpha_at(&tf, 2), alpha_at(&tf, 3), alpha_at(&tf, 4));
    static const char *const bad[] = {"tent:", "tent:1.5,0.5", "tent:0.5,0", "tent:0.5,3",
                                      "tent:0.5,0.5x", "slope", ""};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        CHECK(trex_tf_opacity(&tf, bad[i], 0, 1, 0.5, &e) == -EINVAL && strstr(e.msg, "tent:C,W"),
              "'%s' accepted", bad[i]);
    CHECK(trex_tf_opacity(&tf, "ramp", 0, 1, 1.5, &e) == -EINVAL, "amax 1.5");
    trex_tf_free(&tf);
}

static void json_rescale_and_pick(void)
{
    /* ParaView's Cool to Warm over [-1, 1] with an opacity over [0, 10] */
    const char *one = "[{\"Name\": \"mine\", \"RGBPoints\": [-1, 0, 0, 1, 1, 1, 0, 0],"
                      " \"Points\": [0, 0, 0.5, 0, 10, 1, 0.5, 0]}]";
    struct trex_tf tf;
    struct trex_err e;
    REQUIRE(trex_tf_parse(one, strlen(one), "one.json", &tf, &e) == 0, "%s", e.msg);
    CHECK(tf.gave == (TREX_TF_GAVE_COLOR | TREX_TF_GAVE_ALPHA), "gave %u", tf.gave);
    trex_tf_rescale(&tf, -5, 34);
    CHECK(tf.color[0].x == -5 && tf.color[1].x == 34 && tf.alpha[0].x == -5 && tf.alpha[1].x == 34,
          "rescaled: colour %g..%g opacity %g..%g", tf.color[0].x, tf.color[1].x, tf.alpha[0].x,
          tf.alpha[1].x);
    trex_tf_free(&tf);
    const char *only_colour = "{\"RGBPoints\": [0, 0, 0, 0, 1, 1, 1, 1]}";
    REQUIRE(trex_tf_parse(only_colour, strlen(only_colour), "c.json", &tf, &e) == 0, "%s", e.msg);
    CHECK(tf.gave == TREX_TF_GAVE_COLOR, "colour only: gave %u", tf.gave);
    trex_tf_free(&tf);
    const char *three = "[{\"Name\": \"Alpha\", \"RGBPoints\": [0, 1, 0, 0, 1, 1, 0, 0]},"
                        " {\"Name\": \"Beta\", \"RGBPoints\": [0, 0, 1, 0, 1, 0, 1, 0]},"
                        " {\"RGBPoints\": [0, 0, 0, 1, 1, 0, 0, 1]}]";
    CHECK(trex_tf_parse(three, strlen(three), "p.json", &tf, &e) < 0 &&
              strstr(e.msg, "holds 3 colour maps (Alpha, Beta, (unnamed))") &&
              strstr(e.msg, "--tf p.json:NAME"),
          "several, no pick: %s", e.msg);
    REQUIRE(trex_tf_parse_pick(three, strlen(three), "p.json", "beta", &tf, &e) == 0, "%s", e.msg);
    CHECK(tf.color[0].g == 1 && tf.color[0].r == 0, "picked Beta");
    trex_tf_free(&tf);
    CHECK(trex_tf_parse_pick(three, strlen(three), "p.json", "Gamma", &tf, &e) < 0 &&
              strstr(e.msg, "no colour map named 'Gamma' (it has: Alpha, Beta"),
          "unknown pick: %s", e.msg);
    CHECK(trex_tf_parse_pick("color 0 1 1 1\n", 14, "t.tf", "x", &tf, &e) < 0 &&
              strstr(e.msg, "JSON"),
          "pick on text: %s", e.msg);
}

/* The frame of the scene, RGBA floats (caller frees). */
static float *render(const char *store, struct scene_opts *o)
{
    return t_store_frame(t_tmp("%s/%s", dir, store), o, NULL);
}

/* Looking down z at a 64^3 ramp (x / 63), one pixel per voxel column:
 * with a flat opacity, pixel x is viridis(x / 63 over the range) times the
 * column's constant opacity (x / 63 as the 8-bit store holds it). */
static void face_on(void)
{
    REQUIRE(t_run("%s gen ramp -o %s/ramp --dims 64 --steps 1 --brick 32", trex, dir) == 0, "%s",
            t_last_err);
    struct scene_opts o;
    scene_opts_init(&o);
    o.width = o.height = 64;
    o.ortho = 64;
    o.have_eye = o.have_at = o.have_up = 1;
    o.eye[0] = o.at[0] = 31.5, o.eye[1] = o.at[1] = 31.5, o.eye[2] = 70, o.at[2] = 0;
    o.up[1] = 1;
    o.tf_path = "viridis";
    o.opacity = "flat";
    o.q.ert = 1;
    o.threads = 2;
    struct trex_tf ref;
    REQUIRE(trex_tf_default(&ref, 0, 1, 0.2) == 0 && trex_tf_colormap(&ref, "viridis", 0, 1) == 0,
            "ref");
    for (int pass = 0; pass < 2; pass++) {
        if (pass) { /* --range 0:2: the data uses the map's lower half */
            o.range_mode = 1;
            o.range_lo = 0;
            o.range_hi = 2;
        }
        float *img = render("ramp", &o);
        int bad = 0;
        double a = img[4 * (32 * 64 + 10) + 3];
        CHECK(a > 0.5 && a < 1, "opacity %g", a);
        for (int x = 1; x < 63 && !bad; x++) {
            const float *p = img + 4 * (32 * 64 + x);
            double want[4];
            /* the stored value: the 8-bit code of x / 63 */
            trex_tf_eval(&ref, round(x / 63.0 * 255) / 255 / (pass ? 2 : 1), want);
            for (int c = 0; c < 3 && !bad; c++)
                if (fabs(p[c] / p[3] - want[c]) > 2e-3) {
                    CHECK(0, "pass %d column %d channel %d: %g, viridis says %g", pass, x, c,
                          p[c] / p[3], want[c]);
                    bad = 1;
                }
            CHECK(fabs(p[3] - a) < 1e-5, "column %d opacity %g vs %g", x, p[3], a);
        }
        free(img);
    }
    /* --colormap MAP and --opacity together: both apply (the flat opacity
     * of the pass above, the same picture as --tf viridis) */
    o.tf_path = NULL;
    o.colormap = "viridis";
    float *both = render("ramp", &o);
    o.tf_path = "viridis";
    o.colormap = NULL;
    float *tf_only = render("ramp", &o);
    CHECK(!memcmp(both, tf_only, sizeof(float) * 64 * 64 * 4),
          "--colormap viridis --opacity flat differs from --tf viridis --opacity flat");
    free(both);
    free(tf_only);
    trex_tf_free(&ref);
    /* --colormap over a trex text file keeps its opacity and the data's
     * values; unknown names are refused in one line naming the choices */
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/x.png --size 8x8 --tf nosuch", trex, dir, dir) == 1 &&
              strstr(t_last_err, "'nosuch' is neither a file nor a colour map (viridis"),
          "unknown --tf: %s", t_last_err);
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/x.png --size 8x8 --colormap nosuch", trex, dir, dir) ==
                  1 &&
              strstr(t_last_err, "--colormap: 'nosuch'"),
          "unknown --colormap: %s", t_last_err);
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/x.png --size 8x8 --opacity tent:2,1", trex, dir,
                dir) == 1 &&
              strstr(t_last_err, "tent:C,W"),
          "bad --opacity: %s", t_last_err);
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/x.png --size 8x8 --range 3:1", trex, dir, dir) == 2 ||
              strstr(t_last_err, "--range"),
          "bad --range: %s", t_last_err);
    const char *multi = t_tmp("%s/presets.json", dir);
    const char *text = "[{\"Name\": \"A\", \"RGBPoints\": [0, 1, 0, 0, 1, 1, 0, 0]},"
                       " {\"Name\": \"B b\", \"RGBPoints\": [0, 0, 1, 0, 1, 0, 1, 0]}]";
    REQUIRE(t_write_file(multi, text, strlen(text)) == 0, "json");
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/x.png --size 8x8 --tf %s", trex, dir, dir, multi) ==
                  1 &&
              strstr(t_last_err, "(A, B b)"),
          "several maps: %s", t_last_err);
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/x.png --size 8x8 --tf '%s:B b'", trex, dir, dir,
                multi) == 0,
          "FILE:NAME: %s", t_last_err);
}

/* A PNG as 8-bit RGBA (opaque when it has no alpha); NULL if unreadable. */
static uint8_t *read_png(const char *path, uint32_t *w, uint32_t *h, int *had_alpha)
{
    png_image im;
    memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&im, path))
        return NULL;
    *had_alpha = (im.format & PNG_FORMAT_FLAG_ALPHA) != 0;
    im.format = PNG_FORMAT_RGBA;
    uint8_t *buf = malloc(PNG_IMAGE_SIZE(im));
    if (!buf || !png_image_finish_read(&im, NULL, buf, 0, NULL)) {
        free(buf);
        png_image_free(&im);
        return NULL;
    }
    *w = im.width;
    *h = im.height;
    return buf;
}

/* --background: the empty pixels are it, the drawn ones the frame over
 * it; none writes the frame's alpha. */
static void backgrounds(void)
{
    const char *v = "--size 24x20 --tf viridis --opacity tent:0.5,0.6";
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/bg.png %s --eye 32,32,200 --at 32,32,300 "
                "--background 0.2,0.4,0.6",
                trex, dir, dir, v) == 0,
          "%s", t_last_err);
    uint32_t w, h;
    int alpha;
    uint8_t *p = read_png(t_tmp("%s/bg.png", dir), &w, &h, &alpha);
    REQUIRE(p && w == 24 && h == 20 && !alpha, "bg.png");
    int bad = 0;
    for (size_t i = 0; i < (size_t)w * h && !bad; i++)
        bad = p[4 * i] != 51 || p[4 * i + 1] != 102 || p[4 * i + 2] != 153;
    CHECK(!bad, "an empty frame is the background");
    free(p);
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/k.png %s", trex, dir, dir, v) == 0 &&
              t_run("%s render %s/ramp -t 0 -o %s/w.png %s --background 1,1,1", trex, dir, dir,
                    v) == 0 &&
              t_run("%s render %s/ramp -t 0 -o %s/n.png %s --background none", trex, dir, dir,
                    v) == 0,
          "%s", t_last_err);
    int ak, aw, an;
    uint8_t *k = read_png(t_tmp("%s/k.png", dir), &w, &h, &ak);
    uint8_t *wh = read_png(t_tmp("%s/w.png", dir), &w, &h, &aw);
    uint8_t *n = read_png(t_tmp("%s/n.png", dir), &w, &h, &an);
    REQUIRE(k && wh && n && !ak && !aw && an, "the three PNGs (alpha %d %d %d)", ak, aw, an);
    int drawn = 0, empty = 0;
    bad = 0;
    for (size_t i = 0; i < (size_t)w * h && !bad; i++) {
        int a = n[4 * i + 3];
        drawn += a > 0;
        empty += a == 0;
        for (int c = 0; c < 3 && !bad; c++) {
            /* over white = over black + (1 - alpha) white */
            int want = k[4 * i + c] + (255 - a);
            bad |= abs(wh[4 * i + c] - (want > 255 ? 255 : want)) > 1;
            /* straight alpha: colour * alpha is the black render */
            bad |= abs(n[4 * i + c] * a / 255 - k[4 * i + c]) > 2;
            if (bad)
                CHECK(0, "pixel %zu channel %d: black %d white %d none %d alpha %d", i, c,
                      k[4 * i + c], wh[4 * i + c], n[4 * i + c], a);
        }
    }
    CHECK(drawn > 20 && empty > 20, "the view has %d drawn and %d empty pixels", drawn, empty);
    free(k);
    free(wh);
    free(n);
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/x.png --background 1,2,0", trex, dir, dir) == 1 &&
              strstr(t_last_err, "--background"),
          "bad background: %s", t_last_err);
    /* play: RGBA frames; a y4m says it is over black */
    CHECK(t_run("%s play %s/ramp -q %s --background none -o %s/pl --y4m %s/pl.y4m", trex, dir, v,
                dir, dir) == 0 &&
              strstr(t_last_err, "y4m has no alpha"),
          "play none: %s", t_last_err);
    p = read_png(t_tmp("%s/pl/frame_000000.png", dir), &w, &h, &alpha);
    CHECK(p && alpha, "play's frame has no alpha");
    free(p);
}

/* The default opacity against its closed forms. */
static void auto_opacity(void)
{
    double x[8] = {0, 1, 2, 3, 4, 5, 6, 7}, amax;
    struct trex_tf tf;
    REQUIRE(trex_tf_default(&tf, 0, 7, 0.2) == 0, "tf");
    /* a dominant background at 0, a rare feature at 6 */
    uint64_t h[8] = {1000000, 0, 0, 0, 0, 0, 100, 0};
    REQUIRE(trex_tf_opacity_auto(&tf, x, h, 8, 200, &amax) == 0, "auto");
    double w6 = 1 - (100 / 3.0) / (1000000 / 2.0), w0 = 0; /* smoothed over 3 bins */
    double mean = (1000000 * w0 + 100 * w6) / 1000100.0;
    CHECK(fabs(amax - fmin(1, log(2) / (200 * mean))) < 1e-12, "amax %g", amax);
    CHECK(alpha_at(&tf, 0) == 0 && fabs(alpha_at(&tf, 6) - amax * w6) < 1e-12 && amax == 1,
          "a rare feature shows, the background not: %g %g (amax %g)", alpha_at(&tf, 0),
          alpha_at(&tf, 6), amax);
    /* a background in the middle, features at both ends */
    uint64_t h2[8] = {300, 300, 0, 0, 5000, 0, 0, 300};
    REQUIRE(trex_tf_opacity_auto(&tf, x, h2, 8, 50, &amax) == 0, "auto");
    /* smoothed: bins 3..5 share the peak; 0 (300, 300 beside) 0.82, 7 0.91 */
    CHECK(alpha_at(&tf, 4) == 0 && fabs(alpha_at(&tf, 0) - amax * (1 - 300 / (5000 / 3.0))) < 1e-12 &&
              fabs(alpha_at(&tf, 7) - amax * (1 - 150 / (5000 / 3.0))) < 1e-12,
          "the common value is the least opaque: %g %g %g (amax %g)", alpha_at(&tf, 4),
          alpha_at(&tf, 0), alpha_at(&tf, 7), amax);
    /* a flat histogram: a ramp, so that a ray of `length` units through the
     * mix reaches 1/2 */
    uint64_t flat[8] = {10, 10, 10, 10, 10, 10, 10, 10};
    REQUIRE(trex_tf_opacity_auto(&tf, x, flat, 8, 1000, &amax) == 0, "auto");
    CHECK(alpha_at(&tf, 0) == 0 && fabs(alpha_at(&tf, 7) - amax) < 1e-15 &&
              fabs(amax - log(2) / (1000 * 0.5)) < 1e-12,
          "flat histogram: ramp to %g", amax);
    /* a constant field (everything in one bin at the foot): flat */
    uint64_t one[8] = {5, 0, 0, 0, 0, 0, 0, 0};
    REQUIRE(trex_tf_opacity_auto(&tf, x, one, 8, 10, &amax) == 0, "auto");
    CHECK(fabs(alpha_at(&tf, 0) - log(2) / 10) < 1e-12 && alpha_at(&tf, 0) == alpha_at(&tf, 7),
          "constant: flat %g", alpha_at(&tf, 0));
    /* a one-voxel volume (length 0) and a tiny one: at most opacity 1 */
    REQUIRE(trex_tf_opacity_auto(&tf, x, one, 8, 0, &amax) == 0 && amax == 1, "length 0");
    REQUIRE(trex_tf_opacity_auto(&tf, x, one, 8, 1e-300, &amax) == 0 && amax == 1, "tiny");
    /* huge counts do not overflow */
    uint64_t big[8] = {UINT64_MAX / 2, 1, 0, 0, 0, 0, 0, UINT64_MAX / 4};
    REQUIRE(trex_tf_opacity_auto(&tf, x, big, 8, 1e6, &amax) == 0 && amax > 0 && amax <= 1,
            "huge counts: %g", amax);
    trex_tf_free(&tf);
}

/* The histogram convert keeps is every voxel's code; a default render of
 * the demo data shows its interior: covered, far from opaque. */
static void histogram_and_default(void)
{
    enum { N = 20 };
    unsigned char v[N * N * N];
    uint64_t want[256] = {0};
    for (int i = 0; i < N * N * N; i++) {
        v[i] = (unsigned char)((i * 7 + i / 13) % 200 + (i % 9 == 0 ? 50 : 0));
        want[v[i]]++;
    }
    REQUIRE(t_write_file(t_tmp("%s/h.raw", dir), v, sizeof v) == 0, "raw");
    REQUIRE(t_run("%s convert %s/h.raw --dims %d,%d,%d --type u8 -o %s/h --brick 8", trex, dir, N,
                  N, N, dir) == 0,
            "%s", t_last_err);
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/h", dir), &s, &e) == 0, "%s", e.msg);
    const struct trex_manifest *m = trex_store_manifest(s);
    /* u8 stored exactly: code = value - lo */
    uint32_t lo = (uint32_t)m->map.lo;
    int same = m->has_hist;
    for (int b = 0; b < 256 && same; b++)
        same = m->hist[b] == (b + lo < 256 ? want[b + lo] : 0);
    CHECK(same, "the histogram is not the voxels' (has %d)", m->has_hist);
    trex_store_close(s);
    REQUIRE(t_run("%s gen rt -o %s/rt --dims 48 --steps 2 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    struct scene_opts o;
    scene_opts_init(&o);
    o.width = o.height = 48;
    o.threads = 2;
    float *img = render("rt", &o);
    int covered = 0;
    double amax = 0;
    for (int i = 0; i < 48 * 48; i++) {
        covered += img[4 * i + 3] > 0.02;
        amax = fmax(amax, img[4 * i + 3]);
    }
    CHECK(covered > 48 * 48 / 5 && amax < 0.95, "default: %d pixels covered, peak opacity %g",
          covered, amax);
    free(img);
}

/* Legend and labels drawn onto a known background: the bar's pixels are
 * the transfer function's colours at their values, text covers its
 * corner and only there, play's frames have the same bar. */
static void annotations(void)
{
    const uint32_t W = 240, H = 180;
    const char *away = "--eye 32,32,200 --at 32,32,300 --tf viridis --opacity flat";
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/l0.png --size %ux%u %s", trex, dir, dir, W, H,
                away) == 0 &&
              t_run("%s render %s/ramp -t 0 -o %s/l1.png --size %ux%u %s --legend", trex, dir,
                    dir, W, H, away) == 0 &&
              t_run("%s render %s/ramp -t 0 -o %s/l2.png --size %ux%u %s --label --title Hello",
                    trex, dir, dir, W, H, away) == 0,
          "%s", t_last_err);
    uint32_t w, h;
    int al;
    uint8_t *p0 = read_png(t_tmp("%s/l0.png", dir), &w, &h, &al);
    uint8_t *p1 = read_png(t_tmp("%s/l1.png", dir), &w, &h, &al);
    uint8_t *p2 = read_png(t_tmp("%s/l2.png", dir), &w, &h, &al);
    REQUIRE(p0 && p1 && p2 && w == W && h == H, "legend PNGs");
    int blank = 1;
    for (size_t i = 0; i < (size_t)W * H * 4 && blank; i++)
        blank = (i % 4 == 3) || p0[i] == 0;
    CHECK(blank, "no annotation: the empty frame is all background");
    long b[4];
    annot_legend_box(W, H, b);
    struct trex_tf ref;
    REQUIRE(trex_tf_default(&ref, 0, 1, 0.2) == 0 && trex_tf_colormap(&ref, "viridis", 0, 1) == 0,
            "ref");
    int bad = 0;
    for (long y = b[1]; y < b[3] && !bad; y++) {
        double v = 1 - (y - b[1] + 0.5) / (double)(b[3] - b[1]), want[4];
        trex_tf_eval(&ref, v, want);
        const uint8_t *q = p1 + 4 * ((size_t)y * W + (size_t)b[0] + 1);
        for (int c = 0; c < 3 && !bad; c++)
            if (abs(q[c] - (int)lrint(want[c] * 255)) > 1) {
                CHECK(0, "bar row %ld channel %d: %d, viridis(%g) is %g", y, c, q[c], v,
                      want[c] * 255);
                bad = 1;
            }
    }
    trex_tf_free(&ref);
    /* the flat opacity's curve runs down the bar's right edge, in white */
    const uint8_t *edge = p1 + 4 * ((size_t)((b[1] + b[3]) / 2) * W + (size_t)b[2] - 1);
    CHECK(edge[0] == 255 && edge[1] == 255 && edge[2] == 255, "opacity curve %d,%d,%d", edge[0],
          edge[1], edge[2]);
    /* text: the tick values left of the bar; the label bottom left, the
     * title top centre -- and nothing elsewhere */
    int ticks = 0, label = 0, title = 0, stray = 0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            int on1 = p1[4 * (y * W + x)] > 40, on2 = p2[4 * (y * W + x)] > 40;
            if (on1 && (long)x < b[0] - 2 && (long)x > b[0] - 60)
                ticks++;
            if (on2 && y > H - 30 && x < W / 2)
                label++;
            else if (on2 && y < 30 && x > W / 4 && x < 3 * W / 4)
                title++;
            else if (on2)
                stray++;
        }
    CHECK(ticks > 20 && label > 20 && title > 20 && stray == 0,
          "text pixels: ticks %d, label %d, title %d, elsewhere %d", ticks, label, title, stray);
    free(p0);
    free(p1);
    free(p2);
    /* play draws the same bar in every frame; without a font the bar stays
     * and that is said once */
    CHECK(t_run("%s play %s/ramp -q --size %ux%u %s --legend -o %s/lp", trex, dir, W, H, away,
                dir) == 0,
          "%s", t_last_err);
    p1 = read_png(t_tmp("%s/l1.png", dir), &w, &h, &al);
    uint8_t *pp = read_png(t_tmp("%s/lp/frame_000000.png", dir), &w, &h, &al);
    CHECK(p1 && pp && !memcmp(p1, pp, (size_t)W * H * 4), "play's frame differs from render's");
    free(pp);
    CHECK(t_run("TREX_FONT=%s/nofont.ttf %s render %s/ramp -t 0 -o %s/l3.png --size %ux%u %s "
                "--legend",
                dir, trex, dir, dir, W, H, away) == 0 &&
              strstr(t_last_err, "cannot load the font"),
          "no font: %s", t_last_err);
    pp = read_png(t_tmp("%s/l3.png", dir), &w, &h, &al);
    const uint8_t *q1 = p1 + 4 * ((size_t)b[1] * W + (size_t)b[0] + 1);
    const uint8_t *q3 = pp ? pp + 4 * ((size_t)b[1] * W + (size_t)b[0] + 1) : q1 + 1;
    CHECK(pp && !memcmp(q1, q3, 3), "no font: the bar is still drawn");
    free(pp);
    free(p1);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_presets TREX");
    trex = argv[1];
    dir = t_tmpdir("presets");
    names_and_maps();
    opacity_presets();
    json_rescale_and_pick();
    face_on();
    backgrounds();
    auto_opacity();
    histogram_and_default();
    annotations();
    t_rm_rf(dir);
    return t_done();
}
