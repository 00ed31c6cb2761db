/* Clip planes and their cut faces (issue 14): the geometry against closed
 * forms; the cut face on a ramp equals the face's transfer function of
 * the trilinear value at every pixel, across brick boundaries (no seams),
 * with the eye outside and inside the volume, in both renderers; clipped
 * frames against the float64 reference and between the renderers; bricks
 * a plane removes are neither read nor drawn (counted); the ray loops
 * agree bit for bit; degenerate planes; the command line.  Exit 0: all
 * passed. */
#include "harness.h"
#include "scene.h"
#include "scene_frame.h"

#include <math.h>

static const char *trex, *dir;

/* ---- geometry ----------------------------------------------------------- */

static void geometry(void)
{
    struct trex_clip c = {.n = 2, .plane = {{0, 0, 1, 10}, {1, 0, 0, 4}}};
    double klo, khi;
    int entry;
    /* down the z axis from z = 20: enters the kept side of z <= 10 at k = 10 */
    const double o[3] = {0, 0, 20}, s[3] = {0, 0, -1};
    CHECK(trex_clip_ray(&c, o, s, &klo, &khi, &entry) && klo == 10 && isinf(khi) && khi > 0 &&
              entry == 0,
          "down z: [%g, %g] entry %d", klo, khi, entry);
    /* parallel to the x plane on its removed side: nothing kept */
    const double o2[3] = {5, 0, 20};
    CHECK(!trex_clip_ray(&c, o2, s, &klo, &khi, &entry), "parallel, removed side");
    /* up z from below: kept until z = 10, no entry through a plane */
    const double o3[3] = {0, 0, -5}, s3[3] = {0, 0, 0.5};
    CHECK(trex_clip_ray(&c, o3, s3, &klo, &khi, &entry) && isinf(klo) && klo < 0 && khi == 30 &&
              entry == -1,
          "up z: [%g, %g] entry %d", klo, khi, entry);
    /* a ray leaving the kept slab before it enters: nothing */
    struct trex_clip slab = {.n = 2, .plane = {{0, 0, 1, 1}, {0, 0, -1, 1}}}; /* |z| <= 1 */
    const double o4[3] = {0, 0, 0}, s4[3] = {0, 0, 1};
    CHECK(trex_clip_ray(&slab, o4, s4, &klo, &khi, &entry) && klo == -1 && khi == 1 &&
              entry == 1,
          "slab: [%g, %g] entry %d", klo, khi, entry);
    struct trex_clip none = {0};
    CHECK(trex_clip_ray(&none, o4, s4, &klo, &khi, &entry) && isinf(klo) && isinf(khi) &&
              entry == -1,
          "no planes keep everything");
    double p[3] = {3.9, 0, 10}, q[3] = {4.1, 0, 0};
    CHECK(!trex_clip_removed(&c, p) && trex_clip_removed(&c, q), "points on and past a plane");
    /* boxes: wholly removed by one plane, not by two together */
    const double lo[3] = {5, 0, 0}, hi[3] = {8, 1, 1}, lo2[3] = {0, 0, 0}, hi2[3] = {4, 1, 1};
    CHECK(trex_clip_box_removed(&c, lo, hi) && !trex_clip_box_removed(&c, lo2, hi2),
          "box removal");
    /* faces: seen from the removed side, crossing the box */
    const double eye_above[3] = {0, 0, 50}, eye_below[3] = {0, 0, -50}, f[3] = {0, 0, -1};
    const double blo[3] = {0, 0, 8}, bhi[3] = {3, 3, 12}, blo2[3] = {0, 0, 0}, bhi2[3] = {3, 3, 9};
    struct trex_clip one = {.n = 1, .plane = {{0, 0, 1, 10}}};
    CHECK(trex_clip_face_in_box(&one, blo, bhi, eye_above, f, 0) &&
              !trex_clip_face_in_box(&one, blo, bhi, eye_below, f, 0) &&
              !trex_clip_face_in_box(&one, blo2, bhi2, eye_above, f, 0) &&
              trex_clip_face_in_box(&one, blo, bhi, eye_below, f, 1),
          "face in box (the orthographic view goes by its direction)");
    /* world to voxel: spacing 2, origin 10, axes x and y swapped */
    const double swap[9] = {0, 1, 0, 1, 0, 0, 0, 0, 1};
    struct trex_volume v = {{8, 8, 8}, {2, 2, 2}, {10, 10, 10}};
    struct trex_clip w = {.n = 1, .plane = {{3, 0, 0, 18}}}, vx;
    trex_clip_to_voxel(&w, swap, &v, &vx);
    /* world x = 10 + 2 * (voxel j): x > 6 is j > -2 ... i.e. normal along j */
    CHECK(vx.n == 1 && fabs(vx.plane[0][0]) < 1e-15 && fabs(vx.plane[0][1] - 1) < 1e-15 &&
              fabs(vx.plane[0][2]) < 1e-15 && fabs(vx.plane[0][3] - (-2)) < 1e-12,
          "to voxel: %g %g %g %g", vx.plane[0][0], vx.plane[0][1], vx.plane[0][2], vx.plane[0][3]);
}

/* ---- frames --------------------------------------------------------------- */

/* One frame of step 0 of `store` with the options, and what the run says. */
static float *frame(const char *store, struct scene_opts *o, struct trex_pipe_still *out,
                    struct trex_camera *cam)
{
    return t_store_still(t_tmp("%s/%s", dir, store), o, out, cam, NULL);
}

static void opts(struct scene_opts *o, const char *renderer)
{
    scene_opts_init(o);
    o->width = o->height = 96;
    o->threads = 2;
    o->q.ert = 1;
    o->renderer = trex_renderer_find(renderer);
}

/* The 64^3 ramp (x / 63), bricks of 16, the volume transparent: every
 * pixel whose ray meets the plane inside the volume shows the default face,
 * grey 0.1 + 0.9 v with opacity v for the trilinear value v (v = x / 63 up
 * to the 8-bit codes' half step), premultiplied; the others nothing.  `bad` counts pixels off by more than tol. */
static void face_check(const char *what, const float *img, const struct trex_camera *cam,
                       const double pl[4], double tol, size_t *bad, size_t *faces)
{
    *bad = *faces = 0;
    for (uint32_t y = 0; y < cam->height; y++)
        for (uint32_t x = 0; x < cam->width; x++) {
            double o[3], d[3], want[4] = {0, 0, 0, 0};
            trex_camera_ray(cam, x, y, o, d);
            double nd = pl[0] * d[0] + pl[1] * d[1] + pl[2] * d[2];
            double t = (pl[3] - (pl[0] * o[0] + pl[1] * o[1] + pl[2] * o[2])) / nd;
            double p[3];
            int in = nd < 0 && t >= 0;
            for (int a = 0; a < 3; a++) {
                p[a] = o[a] + t * d[a];
                in &= p[a] >= 0 && p[a] <= 63;
            }
            /* the volume's faces themselves: either side of the rule */
            int edge = 0;
            for (int a = 0; a < 3; a++)
                edge |= fabs(p[a]) < 0.6 || fabs(p[a] - 63) < 0.6;
            if (in) {
                double v = p[0] / 63;
                want[0] = want[1] = want[2] = v * (0.1 + 0.9 * v); /* trex_tf_default's grey */
                want[3] = v;
                ++*faces;
            }
            const float *px = img + 4 * ((size_t)y * cam->width + x);
            double err = 0;
            for (int c = 0; c < 4; c++)
                err = fmax(err, fabs(px[c] - want[c]));
            if (err > tol && !(edge && nd < 0)) {
                if (*bad < 3)
                    fprintf(stderr, "%s: pixel %u,%u: %.4f %.4f want %.4f %.4f\n", what, x, y,
                            px[0], px[3], want[0], want[3]);
                ++*bad;
            }
        }
}

static void cut_face(const char *renderer)
{
    /* the volume transparent: the face alone */
    const char *tf = t_tmp("%s/clear.tf", dir);
    FILE *f = fopen(tf, "w");
    REQUIRE(f, "%s", tf);
    fputs("color 0 1 1 1\nopacity 0 0\nopacity 1 0\n", f);
    fclose(f);
    static const struct {
        const char *what;
        double eye[3], at[3];
        double plane[4];
        double ortho;
    } views[] = {
        /* from above, orthographic, an oblique plane across many bricks */
        {"oblique, ortho", {31.5, 31.5, 200}, {31.5, 31.5, 0}, {0.3, -0.2, 1, 40}, 70},
        /* the eye inside the volume, on the removed side, perspective */
        {"eye inside", {31.5, 31.5, 55}, {31.5, 31.5, 0}, {0.1, 0.2, 1, 40}, 0},
        /* a plane on brick faces (x = 32): drawn once */
        {"on brick faces", {120, 20, 30}, {0, 31.5, 31.5}, {1, 0, 0, 32}, 0},
    };
    for (size_t i = 0; i < sizeof views / sizeof views[0]; i++) {
        struct scene_opts o;
        opts(&o, renderer);
        o.tf_path = tf;
        o.have_eye = o.have_at = o.have_up = 1;
        memcpy(o.eye, views[i].eye, sizeof o.eye);
        memcpy(o.at, views[i].at, sizeof o.at);
        o.up[1] = 1;
        o.fov = 60;
        o.ortho = views[i].ortho;
        o.clip.n = 1;
        memcpy(o.clip.plane[0], views[i].plane, sizeof views[i].plane);
        struct trex_pipe_still st;
        struct trex_camera cam;
        float *img = frame("ramp", &o, &st, &cam);
        if (strcmp(st.renderer, renderer)) {
            fprintf(stderr, "%s: drew with %s (%s): skipped\n", renderer, st.renderer, st.notes);
            free(img);
            return;
        }
        double len = sqrt(views[i].plane[0] * views[i].plane[0] +
                          views[i].plane[1] * views[i].plane[1] +
                          views[i].plane[2] * views[i].plane[2]);
        double pl[4];
        for (int c = 0; c < 4; c++)
            pl[c] = views[i].plane[c] / len;
        size_t bad, faces;
        /* the slicer's positions and weights are GL floats */
        double tol = strcmp(renderer, "slicer") ? 0.006 : 0.012;
        face_check(views[i].what, img, &cam, pl, tol, &bad, &faces);
        size_t allow = strcmp(renderer, "slicer") ? 0 : faces / 500; /* polygon edges */
        CHECK(faces > 500 && bad <= allow, "%s, %s: %zu of %zu face pixels off", renderer,
              views[i].what, bad, faces);
        CHECK(st.rendered > 0 && st.transparent + st.clipped + st.offscreen + st.rendered == 64,
              "%s, %s: %u rendered, %u clipped, %u transparent", renderer, views[i].what,
              st.rendered, st.clipped, st.transparent);
        fprintf(stderr, "%s, %s: %zu face pixels, %zu off; bricks %u rendered, %u clipped, %u "
                        "transparent\n",
                renderer, views[i].what, faces, bad, st.rendered, st.clipped, st.transparent);
        free(img);
    }
}

/* Bricks a plane removes are not read: x > 31.5 removes the 32 bricks from
 * x = 32 on; with a flat opacity every other brick is read once. */
static void not_read(void)
{
    struct scene_opts o;
    opts(&o, "raycast");
    o.opacity = "flat";
    o.clip.n = 1;
    double pl[4] = {1, 0, 0, 31.5};
    memcpy(o.clip.plane[0], pl, sizeof pl);
    struct trex_pipe_still st;
    float *img = frame("ramp", &o, &st, NULL);
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/ramp", dir), &s, &e) == 0, "%s", e.msg);
    uint64_t payload = trex_store_geom(s)->payload_bytes;
    trex_store_close(s);
    CHECK(st.clipped == 32 && st.rendered == 32 && st.bytes_read == 32 * payload,
          "clipped %u, rendered %u, read %llu bytes (want %llu)", st.clipped, st.rendered,
          (unsigned long long)st.bytes_read, (unsigned long long)(32 * payload));
    free(img);
    /* every brick removed: an empty frame that says why */
    pl[0] = -1, pl[3] = -100; /* x < 100 removed */
    memcpy(o.clip.plane[0], pl, sizeof pl);
    img = frame("ramp", &o, &st, NULL);
    CHECK(st.clipped == 64 && st.bytes_read == 0 && strstr(st.empty_why, "clip planes remove"),
          "all clipped: %u, why '%s'", st.clipped, st.empty_why);
    free(img);
}

static double mean_abs(const float *a, const float *b, size_t n, double *mx)
{
    double s = 0;
    *mx = 0;
    for (size_t i = 0; i < n; i++) {
        double d = fabs(a[i] - b[i]);
        s += d;
        *mx = d > *mx ? d : *mx;
    }
    return s / n;
}

/* rt with two planes and the default transfer function: the ray caster
 * against the float64 reference, the slicer against the ray caster; the
 * scalar and SIMD loops bit for bit. */
static void against_reference(void)
{
    struct scene_opts o;
    opts(&o, "raycast");
    o.clip.n = 2;
    double p0[4] = {1, 0.2, 0, 26}, p1[4] = {0, -1, 0.3, -10};
    memcpy(o.clip.plane[0], p0, sizeof p0);
    memcpy(o.clip.plane[1], p1, sizeof p1);
    struct trex_pipe_still st;
    float *img = frame("rt", &o, &st, NULL);
    size_t n = (size_t)o.width * o.height * 4;
    /* the reference */
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/rt", dir), &s, &e) == 0, "%s", e.msg);
    uint32_t t = 0;
    struct scene sc;
    REQUIRE(scene_init(&sc, s, &o, &t, 1, &e) == 0, "%s", e.msg);
    double *ref = malloc(n * sizeof(double));
    float *reff = malloc(n * sizeof(float));
    REQUIRE(ref && reff, "out of memory");
    REQUIRE(scene_reference(&sc, 0, sc.step, 4, NULL, ref, &e) == 0, "%s", e.msg);
    for (size_t i = 0; i < n; i++)
        reff[i] = (float)ref[i];
    double mx, mean = mean_abs(img, reff, n, &mx);
    size_t covered = 0;
    for (size_t i = 3; i < n; i += 4)
        covered += reff[i] > 0.05f;
    fprintf(stderr, "rt clipped: raycast vs reference mean %.5f max %.4f (%zu pixels covered)\n",
            mean, mx, covered);
    CHECK(covered > n / 4 / 10 && mean < 0.004 && mx < 0.25,
          "raycast vs reference: mean %.5f max %.4f, %zu covered", mean, mx, covered);
    /* the reference without the planes differs: they did something */
    sc.clip.n = 0;
    REQUIRE(scene_reference(&sc, 0, sc.step, 4, NULL, ref, &e) == 0, "%s", e.msg);
    double d = 0;
    for (size_t i = 0; i < n; i++)
        d += fabs(ref[i] - reff[i]);
    CHECK(d / n > 10 * mean, "the planes change the reference (%.5f)", d / n);
    scene_free(&sc);
    trex_store_close(s);
    /* the scalar loop: the same bits */
    o.q.simd = TREX_SIMD_SCALAR;
    float *sc_img = frame("rt", &o, NULL, NULL);
    CHECK(!memcmp(sc_img, img, n * sizeof(float)), "scalar and SIMD loops differ under clipping");
    o.q.simd = TREX_SIMD_AVX2;
    float *av = frame("rt", &o, NULL, NULL);
    CHECK(!memcmp(av, img, n * sizeof(float)), "AVX2 and the best loop differ under clipping");
    free(sc_img);
    free(av);
    /* the slicer */
    o.q.simd = TREX_SIMD_AUTO;
    o.renderer = trex_renderer_find("slicer");
    float *sl = t_slicer() ? frame("rt", &o, &st, NULL) : NULL;
    if (!sl)
        fprintf(stderr, "slicer: not in this build's run (TREX_TEST_NO_SLICER)\n");
    else if (!strcmp(st.renderer, "slicer")) {
        mean = mean_abs(sl, img, n, &mx);
        fprintf(stderr, "rt clipped: slicer vs raycast mean %.5f max %.4f\n", mean, mx);
        CHECK(mean < 0.004, "slicer vs raycast: mean %.5f max %.4f", mean, mx);
    } else
        fprintf(stderr, "slicer: drew with %s (%s): skipped\n", st.renderer, st.notes);
    free(sl);
    free(img);
    free(ref);
    free(reff);
}

/* ---- the command line ----------------------------------------------------- */

static void cli(void)
{
    const char *r = t_tmp("%s render %s/ramp -t 0 -o %s/c.png --size 16x16", trex, dir, dir);
    CHECK(t_run("%s --clip 0,0,0,1", r) == 1 && strstr(t_last_err, "non-zero normal"),
          "zero normal: %s", t_last_err);
    CHECK(t_run("%s --clip 1,0,nan,1", r) == 1 && strstr(t_last_err, "--clip"), "nan: %s",
          t_last_err);
    CHECK(t_run("%s --clip 1,0,0", r) == 1 && strstr(t_last_err, "NX,NY,NZ,D"), "three: %s",
          t_last_err);
    CHECK(t_run("%s --clip 1,0,0,1 --clip 1,0,0,1 --clip 1,0,0,1 --clip 1,0,0,1 --clip 1,0,0,1 "
                "--clip 1,0,0,1 --clip 1,0,0,1",
                r) == 1 &&
              strstr(t_last_err, "at most 6"),
          "seven planes: %s", t_last_err);
    CHECK(t_run("%s --clip 1,0,0,20 --clip-tf nosuch", r) == 1 &&
              strstr(t_last_err, "--clip-tf: 'nosuch'"),
          "clip-tf: %s", t_last_err);
    CHECK(t_run("%s --clip 1,0,0,20 --clip-tf viridis", r) == 0 &&
              t_run("%s --clip 1,0,0,20 --clip-tf none", r) == 0,
          "clip-tf viridis, none: %s", t_last_err);
    /* play's report counts them */
    const char *rep = t_tmp("%s/r.json", dir);
    CHECK(t_run("%s play %s/ramp -q --size 32x32 --clip 1,0,0,31.5 --opacity flat --report %s",
                trex, dir, rep) == 0,
          "play: %s", t_last_err);
    char *buf = NULL;
    size_t len = 0;
    struct trex_err e;
    REQUIRE(trex_read_file(rep, 1 << 20, &buf, &len, &e) == 0, "%s", e.msg);
    CHECK(strstr(buf, "\"bricks_clipped\": 32,") && strstr(buf, "\"bricks_read\": 32,") &&
              strstr(buf, "\"bricks_skipped\": 32,"),
          "report: %.600s", buf);
    free(buf);
    /* accuracy measures a clipped view against the reference */
    CHECK(t_run("%s accuracy %s/rt -t 0 --size 24x24 --clip 1,0,0,20", trex, dir) == 0,
          "accuracy --clip: %s", t_last_err);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_clip TREX");
    trex = argv[1];
    dir = t_tmpdir("clip");
    geometry();
    REQUIRE(t_run("%s gen ramp -o %s/ramp --dims 64 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    REQUIRE(t_run("%s gen rt -o %s/rt --dims 48 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    cut_face("raycast");
    if (t_slicer())
        cut_face("slicer");
    not_read();
    against_reference();
    cli();
    t_rm_rf(dir);
    return t_done();
}
