/* Sample jitter (issue 14, --jitter): the offsets' range, spread and
 * determinism; a sharp edge seen face-on, where unjittered samples give
 * every pixel the same value and jittered ones spread it around the same
 * mean; frames reproducible, the same bricked and unbricked (every brick
 * sees each ray's samples), the same in every ray loop, and the slicer
 * close to the ray caster.  Exit 0: all passed. */
#include "harness.h"
#include "scene.h"
#include "scene_frame.h"

#include <math.h>

static const char *trex, *dir;

static void offsets(void)
{
    enum { N = 512, BINS = 16 };
    size_t hist[BINS] = {0};
    double sum = 0;
    for (uint32_t y = 0; y < N; y++)
        for (uint32_t x = 0; x < N; x++) {
            float j = trex_jitter(x, y);
            if (!(j >= 0 && j < 1)) {
                CHECK(0, "jitter(%u, %u) = %g", x, y, j);
                return;
            }
            hist[(int)(j * BINS)]++;
            sum += j;
        }
    CHECK(fabs(sum / ((double)N * N) - 0.5) < 0.01, "mean offset %g", sum / ((double)N * N));
    for (int b = 0; b < BINS; b++)
        CHECK(fabs((double)hist[b] / ((double)N * N) - 1.0 / BINS) < 0.1 / BINS,
              "bin %d holds %zu of %d", b, hist[b], N * N);
    /* neighbours differ (no flat runs: a pattern, not a constant) */
    size_t same = 0;
    for (uint32_t x = 0; x + 1 < N; x++)
        same += trex_jitter(x, 7) == trex_jitter(x + 1, 7);
    CHECK(same == 0, "%zu neighbouring pixels share an offset", same);
    CHECK(trex_jitter(123, 456) == trex_jitter(123, 456) && trex_jitter(32767, 32767) < 1,
          "deterministic, and in range at the largest image");
}

static float *render(const char *store, struct scene_opts *o)
{
    return t_store_frame(t_tmp("%s/%s", dir, store), o, NULL);
}

/* The ramp (x / 63) seen face-on along -x through a thin shell of
 * opacity at x = 32, about a step thick: without jitter the samples in it
 * sit at the same depths on every ray, so every pixel is the same; with it
 * the depths, and the pixels, spread, around the same mean. */
static void edge(void)
{
    const char *tf = t_tmp("%s/edge.tf", dir);
    FILE *f = fopen(tf, "w");
    REQUIRE(f, "%s", tf);
    fputs("color 0 1 1 1\nopacity 0.49 0\nopacity 0.505 0.5\nopacity 0.52 0\n", f);
    fclose(f);
    struct scene_opts o;
    scene_opts_init(&o);
    o.width = o.height = 32;
    o.threads = 2;
    o.tf_path = tf;
    o.have_eye = o.have_at = o.have_up = 1;
    o.eye[0] = -40, o.eye[1] = o.eye[2] = 31.5;
    o.at[0] = 31.5, o.at[1] = o.at[2] = 31.5;
    o.up[2] = 1;
    o.ortho = 40;
    o.step = 1.7; /* coarse: the edge falls between samples */
    o.q.ert = 1;
    float *flat = render("ramp", &o);
    o.q.jitter = 1;
    float *jit = render("ramp", &o);
    double m0 = 0, m1 = 0, lo0 = 1, hi0 = 0, lo1 = 1, hi1 = 0;
    size_t n = (size_t)o.width * o.height;
    for (size_t i = 0; i < n; i++) {
        double a = flat[4 * i + 3], b = jit[4 * i + 3];
        m0 += a / n, m1 += b / n;
        lo0 = fmin(lo0, a), hi0 = fmax(hi0, a), lo1 = fmin(lo1, b), hi1 = fmax(hi1, b);
    }
    fprintf(stderr, "edge: without jitter alpha %.4f..%.4f (mean %.4f), with %.4f..%.4f (mean %.4f)\n",
            lo0, hi0, m0, lo1, hi1, m1);
    CHECK(hi0 - lo0 < 1e-6, "without jitter the pixels differ (%g..%g)", lo0, hi0);
    CHECK(hi1 - lo1 > 0.05, "with jitter the pixels do not spread (%g..%g)", lo1, hi1);
    CHECK(fabs(m1 - m0) < 0.5 * (hi1 - lo1), "means %g and %g", m0, m1);
    free(flat);
    free(jit);
}

static double max_diff(const float *a, const float *b, size_t n, double *mean)
{
    double mx = 0, s = 0;
    for (size_t i = 0; i < n; i++) {
        double d = fabs(a[i] - b[i]);
        mx = d > mx ? d : mx;
        s += d;
    }
    *mean = s / n;
    return mx;
}

static void frames(void)
{
    struct scene_opts o;
    scene_opts_init(&o);
    o.width = o.height = 64;
    o.threads = 2;
    o.q.jitter = 1;
    o.q.ert = 1;
    o.tf_path = "viridis";
    o.opacity = "tent:0.5,0.2";
    o.have_eye = o.have_at = 1; /* not framed: the two stores' visible boxes differ */
    o.eye[0] = 120, o.eye[1] = 90, o.eye[2] = 70;
    o.at[0] = o.at[1] = o.at[2] = 23.5;
    size_t n = (size_t)o.width * o.height * 4;
    float *a = render("rt", &o), *b = render("rt", &o);
    CHECK(!memcmp(a, b, n * sizeof(float)), "jittered frames are not reproducible");
    float *u = render("rt1", &o); /* one brick */
    double mean, mx = max_diff(a, u, n, &mean);
    CHECK(mx < 1e-4, "bricked vs unbricked with jitter: max %g", mx);
    o.q.simd = TREX_SIMD_SCALAR;
    float *sc = render("rt", &o);
    CHECK(!memcmp(a, sc, n * sizeof(float)), "scalar and SIMD loops differ with jitter");
    o.q.simd = TREX_SIMD_AUTO;
    o.q.jitter = 0;
    float *off = render("rt", &o);
    mx = max_diff(a, off, n, &mean);
    CHECK(mx > 0 && mean < 0.01, "jitter changes the frame by mean %g, max %g", mean, mx);
    o.q.jitter = 1;
    o.renderer = trex_renderer_find("slicer");
    float *sl = t_slicer() ? render("rt", &o) : NULL;
    if (sl) {
        mx = max_diff(a, sl, n, &mean);
        fprintf(stderr, "rt jittered: slicer vs raycast mean %.5f max %.4f\n", mean, mx);
        CHECK(mean < 0.008, "slicer vs raycast with jitter: mean %g", mean);
    }
    free(a), free(b), free(u), free(sc), free(off), free(sl);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_jitter TREX");
    trex = argv[1];
    dir = t_tmpdir("jitter");
    offsets();
    REQUIRE(t_run("%s gen ramp -o %s/ramp --dims 64 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    REQUIRE(t_run("%s gen rt -o %s/rt --dims 48 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    REQUIRE(t_run("%s gen rt -o %s/rt1 --dims 48 --steps 1 --brick 48", trex, dir) == 0, "%s",
            t_last_err);
    edge();
    frames();
    t_rm_rf(dir);
    return t_done();
}
