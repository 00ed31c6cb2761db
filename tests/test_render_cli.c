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
    t_cleanup();
    return t_done();
}
