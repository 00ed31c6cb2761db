/* trex render and trex accuracy from the command line: a PNG of the right
 * size appears whole (and nothing on failure), 16-bit PNGs, the reference
 * renderer, --repeat timing, and the accuracy sweep's JSON and SVG. */
#include "harness.h"

static const char *trex, *dir;

/* width, height, bit depth from a PNG's IHDR; 0 if not a PNG */
static int png_info(const char *path, uint32_t *w, uint32_t *h, int *depth)
{
    size_t n;
    unsigned char *b = t_read_file(path, &n);
    int ok = b && n > 33 && !memcmp(b, "\x89PNG\r\n\x1a\n", 8) && !memcmp(b + 12, "IHDR", 4);
    if (ok) {
        *w = (uint32_t)b[16] << 24 | (uint32_t)b[17] << 16 | (uint32_t)b[18] << 8 | b[19];
        *h = (uint32_t)b[20] << 24 | (uint32_t)b[21] << 16 | (uint32_t)b[22] << 8 | b[23];
        *depth = b[24];
    }
    free(b);
    return ok;
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_render_cli TREX");
    trex = argv[1];
    dir = t_tmpdir("rcli");
    REQUIRE(t_run("%s gen shell -o %s/s --dims 40x30x20 --steps 2 --bits 12 --brick 16", trex, dir) == 0,
            "gen: %s", t_last_err);
    uint32_t w, h;
    int depth;
    CHECK(t_run("%s render %s/s -t 1 -o %s/a.png --size 37x23", trex, dir, dir) == 0, "render: %s",
          t_last_err);
    CHECK(png_info(t_tmp("%s/a.png", dir), &w, &h, &depth) && w == 37 && h == 23 && depth == 8,
          "a.png is %ux%u depth %d", w, h, depth);
    CHECK(t_run("%s render %s/s -t 0 -o %s/b.png --size 16x16 --png16 --shade --preintegrate", trex,
                dir, dir) == 0,
          "render 16-bit: %s", t_last_err);
    CHECK(png_info(t_tmp("%s/b.png", dir), &w, &h, &depth) && depth == 16, "b.png depth %d", depth);
    CHECK(t_run("%s render %s/s -t 0 -o %s/c.png --size 16x16 --reference", trex, dir, dir) == 0,
          "reference: %s", t_last_err);
    CHECK(png_info(t_tmp("%s/c.png", dir), &w, &h, &depth) && w == 16, "c.png");
    CHECK(t_run("%s render %s/s -t 0 -o %s/d.png --size 16x16 --repeat 3 --ortho 50 --eye 20,15,80 "
                "--at 20,15,0",
                trex, dir, dir) == 0,
          "repeat: %s", t_last_err);
    /* failures: one line, no PNG, no temporary left */
    CHECK(t_run("%s render %s/s -t 5 -o %s/e.png", trex, dir, dir) == 1 &&
              strstr(t_last_err, "step 5 does not exist"),
          "bad step: %s", t_last_err);
    CHECK(t_run("%s render %s/s -t 0 -o %s/nodir/e.png --size 8x8", trex, dir, dir) == 1 &&
              strstr(t_last_err, "nodir/e.png"),
          "bad output dir: %s", t_last_err);
    CHECK(t_run("%s render %s/s -t 0 -o %s/e.png --fov 200", trex, dir, dir) == 1, "bad fov");
    CHECK(t_run("%s render %s/s -t 0 -o %s/e.png --tf %s/missing.tf", trex, dir, dir, dir) == 1 &&
              strstr(t_last_err, "missing.tf"),
          "missing tf: %s", t_last_err);
    CHECK(!t_exists(t_tmp("%s/e.png", dir)) && t_count_entries(dir, "e.png.tmp") == 0,
          "failed renders left files");
    /* accuracy: JSON with the sweep, 8-bit requantized rows, an SVG */
    CHECK(t_run("%s accuracy %s/s -t 1 --size 12x10 --runs 1 --json --plot %s/acc.svg", trex, dir,
                dir) == 0,
          "accuracy: %s", t_last_err);
    size_t n;
    char *js = t_read_file(t_tmp("%s/stdout.txt", dir), &n);
    REQUIRE(js, "no accuracy output");
    int rows = 0, eight = 0, pareto = 0, dflt = 0;
    for (char *p = js; (p = strstr(p, "\"step_voxels\"")); p++)
        rows++;
    for (char *p = js; (p = strstr(p, "\"bits\": 8")); p++)
        eight++;
    for (char *p = js; (p = strstr(p, "\"pareto\": true")); p++)
        pareto++;
    for (char *p = js; (p = strstr(p, "\"default\": true")); p++)
        dflt++;
    CHECK(rows == 72 && eight == 36 && pareto >= 1 && dflt == 1,
          "accuracy rows %d, 8-bit %d, pareto %d, default %d", rows, eight, pareto, dflt);
    free(js);
    char *svg = t_read_file(t_tmp("%s/acc.svg", dir), &n);
    CHECK(svg && strstr(svg, "<svg") && strstr(svg, "</svg>") && strstr(svg, "polyline"), "svg");
    free(svg);

    /* pre-integrated is never less accurate than post-classified at the
     * same step and termination (docs/ACCURACY.md), here on the demo's
     * field and transfer function, seen obliquely */
    REQUIRE(t_run("%s gen rt -o %s/rt --dims 48 --steps 1 --brick 16", trex, dir) == 0, "gen rt: %s",
            t_last_err);
    const char *rt_tf = "color 1 0.1 0.2 0.8\ncolor 1.6 0.2 0.6 1\ncolor 2 1 1 0.9\n"
                        "color 2.4 1 0.6 0.1\ncolor 3 0.8 0.1 0.05\nopacity 1 0\nopacity 1.3 0\n"
                        "opacity 1.7 0.15\nopacity 2 0.4\nopacity 2.3 0.15\nopacity 2.7 0\n"
                        "opacity 3 0\n"; /* data/rt.tf */
    char *tfp = t_fmt("%s/rt.tf", dir);
    REQUIRE(t_write_file(tfp, rt_tf, strlen(rt_tf)) == 0, "writing %s", tfp);
    CHECK(t_run("%s accuracy %s/rt -t 0 --tf %s --eye 300,-240,220 --up 0,0,1 --size 48x48 --runs 1 "
                "--json",
                trex, dir, tfp) == 0,
          "accuracy rt: %s", t_last_err);
    js = t_read_file(t_tmp("%s/stdout.txt", dir), &n);
    REQUIRE(js, "no accuracy output");
    struct { double step, ert, rmse; } post[64];
    int npost = 0, npre = 0;
    for (int pass = 0; pass < 2; pass++)
        for (char *p = js; (p = strstr(p, "\"step_voxels\"")); p++) {
            double st, e, rmse;
            char pi[8];
            if (sscanf(p, "\"step_voxels\": %lf, \"ert\": %lf, \"preintegrate\": %7[a-z]", &st, &e,
                       pi) != 3 || !strstr(p, "\"rmse\"") ||
                sscanf(strstr(p, "\"rmse\""), "\"rmse\": %lf", &rmse) != 1)
                continue;
            int pre = !strcmp(pi, "true");
            if (pass == 0 && !pre && npost < 64)
                post[npost].step = st, post[npost].ert = e, post[npost++].rmse = rmse;
            if (pass == 1 && pre) {
                npre++;
                for (int i = 0; i < npost; i++)
                    if (post[i].step == st && post[i].ert == e)
                        CHECK(rmse <= post[i].rmse,
                              "step %g, ert %g: pre-integrated RMSE %g, post-classified %g", st, e,
                              rmse, post[i].rmse);
            }
        }
    CHECK(npost == 18 && npre == 18, "accuracy rows: %d post, %d pre-integrated", npost, npre);
    free(js);
    free(tfp);
    t_cleanup();
    return t_done();
}
