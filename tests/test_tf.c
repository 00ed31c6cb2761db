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
    return t_done();
}
