/* Transfer functions: the text and ParaView JSON formats, bad input,
 * evaluation (interpolation, steps, ends), classification tables and the
 * pre-integration tables at their edges. */
#include "harness.h"
#include "trex_render.h"

#include <math.h>

static int parse(const char *text, struct trex_tf *tf, char *msg)
{
    struct trex_err e = {""};
    int r = trex_tf_parse(text, strlen(text), "tf.txt", tf, &e);
    snprintf(msg, 512, "%s", e.msg);
    return r;
}


#define TAU_MAX 27.631021115928547L /* trex_preint's cap: alpha <= 1 - 1e-12 */

/* The segment integral by brute force in long double: the scalar linear
 * from code sf to sb (values val[], linear between codes) over r units,
 * the transfer function evaluated at M midpoints, each slab's opacity
 * 1 - exp(-tau r / M) attenuated by the slabs in front of it. */
static void quad(const struct trex_tf *tf, const double *val, uint32_t n, double sf, double sb,
                 double r, long double out[4])
{
    enum { M = 200000 };
    long double C[3] = {0, 0, 0}, trans = 1, depth = 0;
    for (int i = 0; i < M; i++) {
        long double s = sf + (sb - sf) * (i + 0.5L) / M;
        uint32_t q = s >= n - 1 ? n - 2 : (uint32_t)s;
        double x = (double)(val[q] + (s - q) * (val[q + 1] - val[q])), rgba[4];
        trex_tf_eval(tf, x, rgba);
        long double a = rgba[3] < 0 ? 0 : rgba[3];
        long double tau = a >= 1 - 1e-12L ? TAU_MAX : -log1pl(-a), d = tau * r / M;
        long double al = -expm1l(-d);
        for (int c = 0; c < 3; c++)
            C[c] += trans * al * rgba[c];
        trans *= expl(-d);
        depth += d;
    }
    for (int c = 0; c < 3; c++)
        out[c] = C[c];
    out[3] = -expm1l(-depth);
}

/* The largest difference of a segment from the quadrature, absolute and
 * relative to the quadrature's largest channel. */
static double seg_err(const float seg[4], const long double ex[4], double *rel)
{
    long double m = 0, big = 0;
    for (int c = 0; c < 4; c++) {
        long double d = fabsl((long double)seg[c] - ex[c]);
        m = d > m ? d : m;
        big = ex[c] > big ? ex[c] : big;
    }
    *rel = big > 0 ? (double)(m / big) : (double)m;
    return (double)m;
}

/* seg = front OVER back (premultiplied) */
static void over(const float f[4], const float b[4], float out[4])
{
    for (int c = 0; c < 4; c++)
        out[c] = f[c] + (1 - f[3]) * b[c];
}

/* Exact pre-integration against a long-double quadrature at the extremes:
 * self-attenuation (an opaque segment shows its front colour, either way
 * along), opacities near 0 and 1, tiny and huge segment lengths and code
 * spans, segments that cross many cells, non-finite ends, and the
 * property that makes it exact: a segment cut anywhere composites to the
 * whole. */
static void preint_exact(void)
{
    struct trex_tf tf;
    char msg[512];
    double val[256];
    for (int q = 0; q < 256; q++)
        val[q] = q / 255.0;
    struct trex_preint p;
    float seg[4], s1[4], s2[4];
    long double ex[4];
    double rel, err;
    /* red in front of blue at code 127.5, opacity 0.9 per unit */
    REQUIRE(parse("color 0 1 0 0\ncolor 0.5 1 0 0\ncolor 0.5 0 0 1\ncolor 1 0 0 1\n"
                  "opacity 0 0.9\nopacity 1 0.9\n",
                  &tf, msg) == 0,
            "%s", msg);
    REQUIRE(trex_preint_build(&p, &tf, val, 256, 5) == 0, "preint");
    CHECK(p.fine == 2 && p.ncell == 255 * 2, "8-bit: %u cells per code, %u cells", p.fine, p.ncell);
    const double spans[][3] = {{0, 255, 5}, {255, 0, 5}, {125, 130, 20}, {130, 125, 20},
                               {125, 130, 1e6}, {127, 128, 1e-6}};
    for (size_t i = 0; i < sizeof spans / sizeof spans[0]; i++) {
        trex_preint_segment_r(&p, spans[i][0], spans[i][1], spans[i][2], seg);
        quad(&tf, val, 256, spans[i][0], spans[i][1], spans[i][2], ex);
        err = seg_err(seg, ex, &rel);
        fprintf(stderr, "preint %g -> %g over %g: %.7f %.7f %.7f %.7f, quadrature %.7Lf %.7Lf "
                        "%.7Lf %.7Lf, error %.2g (relative %.2g)\n",
                spans[i][0], spans[i][1], spans[i][2], seg[0], seg[1], seg[2], seg[3], ex[0],
                ex[1], ex[2], ex[3], err, rel);
        CHECK(rel < 1e-5, "self-attenuation %g -> %g over %g: error %g", spans[i][0], spans[i][1],
              spans[i][2], rel);
    }
    /* opaque: the front colour, whichever way the segment runs */
    trex_preint_segment_r(&p, 0, 255, 5, seg);
    CHECK(seg[0] > 0.99f && seg[2] < 0.01f, "front red: %g %g", seg[0], seg[2]);
    trex_preint_segment_r(&p, 255, 0, 5, seg);
    CHECK(seg[2] > 0.99f && seg[0] < 0.01f, "front blue: %g %g", seg[0], seg[2]);
    /* cut anywhere (in cells or not), the parts composite to the whole */
    const double cuts[][3] = {{120.3, 121.77, 124.9}, {124.9, 122.13, 120.3}, {10, 10.01, 10.5}};
    for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++) {
        double a = cuts[i][0], m = cuts[i][1], b = cuts[i][2], r = 3;
        trex_preint_segment_r(&p, a, b, r, seg);
        trex_preint_segment_r(&p, a, m, r * (m - a) / (b - a), s1);
        trex_preint_segment_r(&p, m, b, r * (b - m) / (b - a), s2);
        float two[4];
        over(s1, s2, two);
        double d = 0;
        for (int c = 0; c < 4; c++)
            d = fmax(d, fabs(two[c] - seg[c]));
        CHECK(d < 1e-6, "%g -> %g cut at %g: parts differ from the whole by %g", a, b, m, d);
    }
    trex_preint_free(&p);
    trex_tf_free(&tf);

    /* a colour ramp under a ramp of opacity: many cells, grouped into
     * pieces (their own attenuation neglected) */
    REQUIRE(parse("color 0 1 0 0\ncolor 1 0 0 1\nopacity 0 0.1\nopacity 1 0.95\n", &tf, msg) == 0,
            "%s", msg);
    REQUIRE(trex_preint_build(&p, &tf, val, 256, 1) == 0, "preint");
    const double ramps[][3] = {{0, 255, 3}, {255, 0, 3}, {40, 46, 2}, {200, 201, 0.5}, {3, 250, 0.01}};
    for (size_t i = 0; i < sizeof ramps / sizeof ramps[0]; i++) {
        trex_preint_segment_r(&p, ramps[i][0], ramps[i][1], ramps[i][2], seg);
        quad(&tf, val, 256, ramps[i][0], ramps[i][1], ramps[i][2], ex);
        err = seg_err(seg, ex, &rel);
        fprintf(stderr, "preint ramp %g -> %g over %g: alpha %.7f vs %.7Lf, error %.2g\n",
                ramps[i][0], ramps[i][1], ramps[i][2], seg[3], ex[3], err);
        CHECK(err < 2e-3, "ramp %g -> %g over %g: error %g", ramps[i][0], ramps[i][1], ramps[i][2],
              err);
    }
    /* huge length: opaque at once, the colour where the segment starts */
    trex_preint_segment_r(&p, 100, 200, 1e12, seg);
    CHECK(seg[3] == 1 && fabs(seg[0] - (1 - 100.0 / 255)) < 2e-3 && seg[0] <= seg[3],
          "huge length: %g %g %g %g", seg[0], seg[1], seg[2], seg[3]);
    /* tiny code span: as the flat segment */
    trex_preint_segment_r(&p, 77, 77, 0.5, s1);
    trex_preint_segment_r(&p, 77, 77 + 1e-7, 0.5, s2);
    CHECK(fabs(s1[3] - s2[3]) < 1e-6 && fabs(s1[0] - s2[0]) < 1e-6, "tiny span: %g vs %g", s1[3],
          s2[3]);
    /* tiny length: no opacity to speak of, none below zero, no NaN */
    trex_preint_segment_r(&p, 10, 240, 1e-300, seg);
    CHECK(seg[3] >= 0 && seg[3] < 1e-290 && seg[0] >= 0 && seg[0] <= seg[3], "tiny length %g",
          seg[3]);
    /* non-finite ends: clamped to the codes, finite */
    const double bad[] = {NAN, INFINITY, -INFINITY, -1e300, 1e300};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        trex_preint_segment_r(&p, bad[i], 128, 1, seg);
        int ok = 1;
        for (int c = 0; c < 4; c++)
            ok &= isfinite(seg[c]) && seg[c] >= 0 && seg[c] <= 1;
        CHECK(ok, "end %g: %g %g %g %g", bad[i], seg[0], seg[1], seg[2], seg[3]);
    }
    trex_preint_free(&p);
    trex_tf_free(&tf);

    /* near-transparent: alpha ~ 1e-21, relative accuracy kept */
    REQUIRE(parse("color 0 0.25 0.5 1\nopacity 0 1e-12\nopacity 1 1e-12\n", &tf, msg) == 0, "%s",
            msg);
    REQUIRE(trex_preint_build(&p, &tf, val, 256, 1e-9) == 0, "preint");
    trex_preint_segment(&p, 3, 250, seg);
    quad(&tf, val, 256, 3, 250, 1e-9, ex);
    err = seg_err(seg, ex, &rel);
    CHECK(seg[3] > 0 && rel < 1e-6, "near-transparent: alpha %g vs %Lg, relative error %g", seg[3],
          ex[3], rel);
    trex_preint_free(&p);
    trex_tf_free(&tf);
    /* near-opaque: 1 - 1e-9 per unit and exactly 1 (tau capped); within
     * the colour's change across one cell (1/510 here) of the quadrature */
    const char *opaque[] = {"color 0 1 0 0\ncolor 1 0 1 0\nopacity 0 0.999999999\nopacity 1 0.999999999\n",
                            "color 0 1 0 0\ncolor 1 0 1 0\nopacity 0 1\nopacity 1 1\n"};
    for (int k = 0; k < 2; k++) {
        REQUIRE(parse(opaque[k], &tf, msg) == 0, "%s", msg);
        REQUIRE(trex_preint_build(&p, &tf, val, 256, 1) == 0, "preint");
        trex_preint_segment(&p, 20, 30, seg);
        quad(&tf, val, 256, 20, 30, 1, ex);
        err = seg_err(seg, ex, &rel);
        CHECK(seg[3] == 1 && err < 5e-4 && seg[0] <= 1 && isfinite(seg[1]),
              "near-opaque %d: %g %g %g %g, error %g", k, seg[0], seg[1], seg[2], seg[3], err);
        trex_preint_free(&p);
        trex_tf_free(&tf);
    }
    /* 16-bit codes: one cell per code */
    static double v16[65536];
    for (int q = 0; q < 65536; q++)
        v16[q] = q / 65535.0;
    REQUIRE(parse("color 0 1 0 0\ncolor 1 0 0 1\nopacity 0 0.1\nopacity 1 0.95\n", &tf, msg) == 0,
            "%s", msg);
    REQUIRE(trex_preint_build(&p, &tf, v16, 65536, 1) == 0, "preint 16-bit");
    CHECK(p.fine == 1 && p.ncell == 65535, "16-bit: %u cells per code", p.fine);
    trex_preint_segment(&p, 30000, 30020.5, seg);
    quad(&tf, v16, 65536, 30000, 30020.5, 1, ex);
    err = seg_err(seg, ex, &rel);
    CHECK(rel < 1e-5, "16-bit segment: relative error %g", rel);
    trex_preint_free(&p);
    trex_tf_free(&tf);
}

int main(void)
{
    struct trex_tf tf;
    char msg[512];
    /* text */
    CHECK(parse("trex-tf\n# c\ncolor 0 0 0 0\ncolor 10 1 0.5 0 # warm\nopacity 0 0\n"
                "opacity 10 0.8\n",
                &tf, msg) == 0,
          "text: %s", msg);
    double c[4];
    trex_tf_eval(&tf, 5, c);
    CHECK(fabs(c[0] - 0.5) < 1e-12 && fabs(c[1] - 0.25) < 1e-12 && c[2] == 0 &&
              fabs(c[3] - 0.4) < 1e-12,
          "midpoint %g %g %g %g", c[0], c[1], c[2], c[3]);
    trex_tf_eval(&tf, -100, c);
    CHECK(c[0] == 0 && c[3] == 0, "below the first point");
    trex_tf_eval(&tf, 1e300, c);
    CHECK(c[0] == 1 && c[3] == 0.8, "above the last point");
    trex_tf_free(&tf);
    /* a step: two points at the same value, kept in file order */
    CHECK(parse("opacity 0 0\nopacity 1 0\nopacity 1 1\nopacity 2 1\n", &tf, msg) == 0, "%s", msg);
    trex_tf_eval(&tf, 0.999999, c);
    CHECK(c[3] < 1e-5, "just below the step: %g", c[3]);
    trex_tf_eval(&tf, 1.000001, c);
    CHECK(c[3] == 1, "just above the step: %g", c[3]);
    trex_tf_eval(&tf, 0.5, c);
    CHECK(c[0] == 1 && c[1] == 1 && c[2] == 1, "no colour points: white");
    trex_tf_free(&tf);
    /* unsorted points are sorted */
    CHECK(parse("opacity 2 1\nopacity 0 0\n", &tf, msg) == 0 && tf.alpha[0].x == 0, "sort");
    trex_tf_free(&tf);

    /* ParaView JSON, as its colour map editor writes it */
    const char *pv = "[{\"ColorSpace\": \"Diverging\", \"Name\": \"Preset\", \"Creator\": "
                     "\"Generated\",\n \"NanColor\": [1, 1, 0],\n \"RGBPoints\": [-1, 0, 0, 1, "
                     "0, 1, 1, 1, 1.5e0, 1, 0, 0],\n \"Points\": [-1, 0, 0.5, 0, 1.5, 0.5, 0.5, 0]}]";
    CHECK(parse(pv, &tf, msg) == 0, "paraview: %s", msg);
    CHECK(tf.ncolor == 3 && tf.nalpha == 2 && tf.color[2].x == 1.5 && tf.alpha[1].a == 0.5,
          "paraview points %zu %zu", tf.ncolor, tf.nalpha);
    trex_tf_eval(&tf, -0.5, c);
    CHECK(fabs(c[0] - 0.5) < 1e-12 && fabs(c[2] - 1) < 1e-12 && fabs(c[3] - 0.1) < 1e-12,
          "paraview eval %g %g %g %g", c[0], c[1], c[2], c[3]);
    trex_tf_free(&tf);
    CHECK(parse("{\"Points\": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}", &tf, msg) == 0, "object: %s", msg);
    trex_tf_free(&tf);

    /* bad input: one line naming the file, never a crash */
    const char *bad[] = {
        "", "# nothing\n", "colour 0 1 1 1\n", "color 0 1 1\n", "color 0 1 1 1 5\n",
        "opacity 0 1.5\n", "opacity 0 -0.1\n", "color 0 2 0 0\n", "opacity nan 0.5\n",
        "opacity inf 0.5\n", "opacity 0 0.5 junk\n", "[", "{\"RGBPoints\": [0, 1, 1]}",
        "{\"RGBPoints\": [0, 1, 1, 1, }", "{\"Points\": \"x\"}", "[{\"Name\": 3}]",
        "{\"RGBPoints\": [0, 1, 1, 1]", "[1, 2, 3]",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        int r = parse(bad[i], &tf, msg);
        CHECK(r < 0, "bad %zu accepted: '%s'", i, bad[i]);
        if (r < 0)
            CHECK(!strncmp(msg, "tf.txt: ", 8) && !strchr(msg, '\n'), "message: %s", msg);
        else
            trex_tf_free(&tf);
    }
    /* JSON's defined outcomes: each an error that says which */
    static const struct {
        const char *text, *says;
    } js[] = {
        /* a repeated key (the hand-written parser freed twice on the second) */
        {"{\"Points\": [0, 0, 0.5, 0], \"Points\": [1]}", "\"Points\" is given twice"},
        {"{\"RGBPoints\": [0, 1, 1, 1], \"RGBPoints\": [0, 1, 1, 1]}", "given twice"},
        {"{\"RGBPoints\": {\"a\": 1}}", "must be an array of numbers"},
        {"{\"RGBPoints\": [0, 1, \"1\", 1]}", "element 2 is not a finite number"},
        {"{\"RGBPoints\": [0, 1, true, 1]}", "element 2 is not a finite number"},
        {"{\"Points\": [0, 1e999, 0.5, 0]}", "element 1 is not a finite number"},
        {"[{\"Points\": [0, 0, 0.5, 0]}, {\"Points\": [0, 1, 0.5, 0]}]", "holds 2 colour maps"},
        {"[]", "no colour map"},
        {"{\"Points\": [0, 0, 0.5, 0] trailing", "malformed JSON"},
    };
    for (size_t i = 0; i < sizeof js / sizeof js[0]; i++) {
        int r = parse(js[i].text, &tf, msg);
        CHECK(r < 0 && strstr(msg, js[i].says) && !strncmp(msg, "tf.txt: ", 8),
              "JSON %zu: %d '%s', want '%s'", i, r, msg, js[i].says);
        if (r == 0)
            trex_tf_free(&tf);
    }
    /* keys it does not read may repeat; a one-map array is the same as the map */
    CHECK(parse("[{\"Name\": \"a\", \"Name\": \"b\", \"Points\": [0, 0, 0.5, 0, 9, 1, 0.5, 0]}]",
                &tf, msg) == 0 && tf.nalpha == 2,
          "repeated Name: %s", msg);
    trex_tf_free(&tf);

    /* classification table: premultiplied, opacity corrected, visibility */
    CHECK(parse("color 0 1 0.5 0.25\nopacity 0 0\nopacity 100 0\nopacity 101 0.5\nopacity 255 0.5\n",
                &tf, msg) == 0,
          "%s", msg);
    double val[256];
    for (int q = 0; q < 256; q++)
        val[q] = q;
    struct trex_tf_table t;
    REQUIRE(trex_tf_table_build(&t, &tf, val, 256, 0.5) == 0, "table");
    double a = 1 - sqrt(0.5);
    CHECK(fabsf(t.rgba[4 * 200 + 3] - (float)a) < 1e-7 && fabsf(t.rgba[4 * 200 + 1] - (float)(0.5 * a)) < 1e-7,
          "entry 200: %g %g", t.rgba[4 * 200 + 3], t.rgba[4 * 200 + 1]);
    CHECK(t.first == 101 && t.last == 255, "first %u last %u", t.first, t.last);
    CHECK(!trex_tf_table_visible(&t, 0, 100) && trex_tf_table_visible(&t, 90, 101) &&
              trex_tf_table_visible(&t, 255, 255) && !trex_tf_table_visible(&t, 5, 4) &&
              trex_tf_table_visible(&t, 200, 9999),
          "visible ranges");
    trex_tf_table_free(&t);

    /* the ray caster's packed entries (trex_tf_entry): the opacity as the
     * float table's, the colour within half a step of its 11, 11 and 10
     * bits (decoded as documented), 0 and 1 exact; for a ramp of colours,
     * tiny and near-one opacities and 8- and 16-bit tables */
    struct trex_tf tf2;
    CHECK(parse("color 0 0 0 0\ncolor 50 1 1 1\ncolor 51 0.3 0.7 0.01\ncolor 255 1 0 0.5\n"
                "opacity 0 0\nopacity 10 1e-7\nopacity 60 0.5\nopacity 200 0.999999\n"
                "opacity 255 1\n",
                &tf2, msg) == 0,
          "%s", msg);
    static double v16[65536];
    for (uint32_t q = 0; q < 65536; q++)
        v16[q] = q * (255.0 / 65535);
    const uint32_t sizes[2] = {256, 65536};
    for (int k = 0; k < 2; k++) {
        REQUIRE(trex_tf_table_build(&t, &tf2, k ? v16 : val, sizes[k], 1) == 0, "table %u", sizes[k]);
        size_t ent = (size_t)(t.n - 1) * t.fine + 1, off = 0;
        const int bits[3] = {11, 11, 10};
        for (size_t i = 0; i < ent; i++) {
            const float *f = t.frgba + 4 * i;
            const struct trex_tf_entry *e = t.fent + i;
            if (memcmp(&e->a, &f[3], sizeof(float))) {
                off++;
                continue;
            }
            for (int ch = 0, sh = 0; ch < 3; sh += bits[ch], ch++) {
                double m = (double)((1u << bits[ch]) - 1), code = (double)(e->rgb >> sh & ((1u << bits[ch]) - 1));
                double got = code / m * e->a, want = f[ch];
                /* half a step of the fraction, times the opacity, plus float rounding */
                if (!(fabs(got - want) <= e->a / (2 * m) * (1 + 1e-6) + 1e-7 * want))
                    off++;
            }
        }
        CHECK(off == 0, "%u codes: %zu packed entries off the float table", sizes[k], off);
        /* value 50: white; value 255: (1, 0, 0.5), decoded in float as the
         * loops do: red and green exact */
        const struct trex_tf_entry *w = t.fent + (k ? 12850 : 50 * 16), *r = t.fent + ent - 1;
        float wr = (float)(w->rgb & 0x7ff) * (1.0f / 2047.0f) * w->a,
              wb = (float)(w->rgb >> 22) * (1.0f / 1023.0f) * w->a,
              rr = (float)(r->rgb & 0x7ff) * (1.0f / 2047.0f) * r->a;
        CHECK(w->a > 0 && wr == w->a && wb == w->a && rr == r->a && (r->rgb >> 11 & 0x7ff) == 0,
              "%u codes: white %g %g of %g, red %g of %g, green code %u", sizes[k], wr, wb, w->a,
              rr, r->a, r->rgb >> 11 & 0x7ff);
        CHECK(t.fent[0].a == 0 && t.fent[0].rgb == 0, "transparent entry not zero");
        trex_tf_table_free(&t);
    }
    trex_tf_free(&tf2);

    /* pre-integration: T is non-decreasing; a flat segment in an opaque
     * region gives the corrected opacity; a transparent range is invisible */
    struct trex_preint p;
    REQUIRE(trex_preint_build(&p, &tf, val, 256, 0.5) == 0, "preint");
    for (int q = 1; q < 256; q++)
        CHECK(p.T[q] >= p.T[q - 1], "T decreases at %d", q);
    float seg[4];
    trex_preint_segment(&p, 200, 200, seg);
    CHECK(fabs(seg[3] - a) < 1e-6 && fabs(seg[0] - a) < 1e-6, "flat opaque segment %g vs %g", seg[3], a);
    trex_preint_segment(&p, 10, 90, seg);
    CHECK(seg[3] == 0 && seg[0] == 0, "transparent segment %g", seg[3]);
    trex_preint_segment(&p, 90, 200, seg); /* half of the segment opaque */
    CHECK(seg[3] > 0 && seg[3] < a, "partial segment %g", seg[3]);
    trex_preint_segment(&p, -5, 1e9, seg);
    CHECK(seg[3] >= 0 && seg[3] <= 1 && isfinite(seg[0]), "ends clamp");
    CHECK(!trex_preint_visible(&p, 0, 99) && trex_preint_visible(&p, 50, 150) &&
              trex_preint_visible(&p, 200, 200),
          "preint visibility");
    trex_preint_free(&p);
    /* opacity 1 everywhere: tau is capped, alpha stays 1, no NaN */
    trex_tf_free(&tf);
    CHECK(parse("opacity 0 1\nopacity 255 1\n", &tf, msg) == 0, "%s", msg);
    REQUIRE(trex_preint_build(&p, &tf, val, 256, 1e6) == 0, "preint opaque");
    trex_preint_segment(&p, 3, 7, seg);
    CHECK(seg[3] == 1 && isfinite(seg[0]), "opaque segment %g", seg[3]);
    trex_preint_free(&p);
    trex_tf_free(&tf);
    preint_exact();
    return t_done();
}
