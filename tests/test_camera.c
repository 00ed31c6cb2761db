/* Placing the camera (issue 14): the standard views, framing a box in
 * either field of view, the relative moves against their closed forms,
 * the visible box of a store under a transfer function (from the index),
 * the default camera framing only what is shown, a relative move equal to
 * the same camera given absolutely, and why an empty frame is empty. */
#include "harness.h"
#include "scene.h"
#include "scene_frame.h"

#include <math.h>

static const char *trex, *dir;

static double dist3(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

static int near3(const double a[3], double x, double y, double z, double tol)
{
    const double b[3] = {x, y, z};
    return dist3(a, b) <= tol;
}

static void views_and_framing(void)
{
    static const char *const names[] = {"+x", "-x", "+y", "-y", "+z", "-z", "iso"};
    const double lo[3] = {-3, 10, 2}, hi[3] = {5, 14, 40};
    const uint32_t sizes[][2] = {{100, 100}, {400, 100}, {100, 400}};
    for (size_t v = 0; v < sizeof names / sizeof names[0]; v++)
        for (size_t s = 0; s < 3; s++)
            for (int ortho = 0; ortho < 2; ortho++) {
                double d[3], up[3];
                REQUIRE(trex_view_parse(names[v], d, up) == 0, "view %s", names[v]);
                struct trex_camera c = {.fov = 30, .width = sizes[s][0], .height = sizes[s][1],
                                        .ortho = ortho ? 200 : 0};
                trex_camera_frame(&c, lo, hi, d, up);
                struct trex_err e;
                REQUIRE(trex_camera_init(&c, &e) == 0, "%s: %s", names[v], e.msg);
                CHECK(near3(c.at, 1, 12, 21, 1e-12), "%s: at %g,%g,%g", names[v], c.at[0],
                      c.at[1], c.at[2]);
                CHECK(fabs(c.fwd[0] - d[0]) + fabs(c.fwd[1] - d[1]) + fabs(c.fwd[2] - d[2]) <
                          1e-12,
                      "%s: looks along %g,%g,%g", names[v], c.fwd[0], c.fwd[1], c.fwd[2]);
                if (ortho)
                    continue; /* the user's width: only the direction is the view's */
                /* every corner inside the image, and the bounding sphere
                 * fills the narrower field of view (less 5 %) */
                double R = 0.5 * dist3(lo, hi), D = dist3(c.eye, c.at);
                double half = atan(tan(15 * M_PI / 180) * fmin(1, (double)c.width / c.height));
                CHECK(fabs(R / D - sin(half) / 1.05) < 1e-12, "%s %ux%u: R/D %g, want %g",
                      names[v], c.width, c.height, R / D, sin(half) / 1.05);
                for (int k = 0; k < 8; k++) {
                    double p[3] = {k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1],
                                   k & 4 ? hi[2] : lo[2]},
                           px, py;
                    CHECK(trex_camera_project(&c, p, &px, &py), "%s: corner behind", names[v]);
                    CHECK(px >= 0 && px <= c.width && py >= 0 && py <= c.height,
                          "%s %ux%u: corner %d at %.1f,%.1f", names[v], c.width, c.height, k, px,
                          py);
                }
            }
    double d[3], up[3];
    CHECK(trex_view_parse("+w", d, up) < 0 && trex_view_parse("", d, up) < 0, "bad view names");
    /* a degenerate box (one voxel): a camera that still works */
    const double p[3] = {7, 7, 7};
    struct trex_camera c = {.fov = 30, .width = 8, .height = 8};
    trex_view_parse("iso", d, up);
    trex_camera_frame(&c, p, p, d, up);
    struct trex_err e;
    CHECK(trex_camera_init(&c, &e) == 0, "one-voxel box: %s", e.msg);
}

static void moves(void)
{
    struct trex_err e;
    /* eye on +z at distance 10, up +y */
    struct trex_camera c = {.eye = {0, 0, 10}, .up = {0, 1, 0}, .fov = 40, .width = 8,
                            .height = 8};
    struct trex_camera m = c;
    REQUIRE(trex_camera_move(&m, 90, 0, 0, 1, 1, &e) == 0, "%s", e.msg);
    CHECK(near3(m.eye, 10, 0, 0, 1e-9) && near3(m.up, 0, 1, 0, 0),
          "azimuth 90: eye %g,%g,%g", m.eye[0], m.eye[1], m.eye[2]);
    m = c;
    REQUIRE(trex_camera_move(&m, 0, 90, 0, 1, 1, &e) == 0, "%s", e.msg);
    CHECK(near3(m.eye, 0, 10, 0, 1e-9) && near3(m.up, 0, 0, -1, 1e-12),
          "elevation 90: eye %g,%g,%g up %g,%g,%g", m.eye[0], m.eye[1], m.eye[2], m.up[0], m.up[1],
          m.up[2]);
    m = c;
    REQUIRE(trex_camera_move(&m, 0, 0, 90, 1, 1, &e) == 0, "%s", e.msg);
    /* clockwise as seen from the eye (looking down -z, x to the right) */
    CHECK(near3(m.eye, 0, 0, 10, 0) && near3(m.up, 1, 0, 0, 1e-12), "roll 90: up %g,%g,%g",
          m.up[0], m.up[1], m.up[2]);
    m = c;
    REQUIRE(trex_camera_move(&m, 0, 0, 0, 4, 1, &e) == 0, "%s", e.msg);
    CHECK(near3(m.eye, 0, 0, 2.5, 1e-12) && m.fov == 40, "dolly 4: eye z %g", m.eye[2]);
    m = c;
    REQUIRE(trex_camera_move(&m, 0, 0, 0, 1, 2, &e) == 0, "%s", e.msg);
    CHECK(fabs(tan(m.fov * M_PI / 360) - tan(20 * M_PI / 180) / 2) < 1e-12 &&
              near3(m.eye, 0, 0, 10, 0),
          "zoom 2: fov %g", m.fov);
    m = c;
    m.ortho = 30;
    REQUIRE(trex_camera_move(&m, 0, 0, 0, 1, 3, &e) == 0, "%s", e.msg);
    CHECK(m.ortho == 10, "zoom 3 ortho: %g", m.ortho);
    /* nothing asked: bit for bit the same camera */
    m = c;
    m.eye[0] = 0.1;
    m.up[2] = 0.3;
    struct trex_camera k = m;
    REQUIRE(trex_camera_move(&m, 0, 0, 0, 1, 1, &e) == 0, "%s", e.msg);
    CHECK(!memcmp(&m, &k, sizeof m), "identity moves changed the camera");
    /* extremes: full turns, tiny and huge factors, bad factors */
    m = c;
    REQUIRE(trex_camera_move(&m, 360, 0, 0, 1, 1, &e) == 0, "%s", e.msg);
    CHECK(near3(m.eye, 0, 0, 10, 1e-9), "azimuth 360");
    m = c;
    CHECK(trex_camera_move(&m, 0, 0, 0, 1e6, 1e6, &e) == 0 && m.fov > 0 && m.eye[2] > 0,
          "huge factors");
    CHECK(trex_camera_move(&m, 0, 0, 0, 0, 1, &e) < 0 && strstr(e.msg, "dolly"), "dolly 0");
    CHECK(trex_camera_move(&m, 0, 0, 0, 1, NAN, &e) < 0, "zoom NaN");
    m = c;
    m.up[1] = 0;
    CHECK(trex_camera_move(&m, 10, 0, 0, 1, 1, &e) < 0 && strstr(e.msg, "not a direction"),
          "zero up: %s", e.msg);
}

static struct trex_store *open_store(const char *name)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/%s", dir, name), &s, &e) == 0, "%s", e.msg);
    return s;
}

/* The frame of a scene (one step, through the pipeline); *why gets its
 * empty-frame reason.  Caller frees. */
static float *render(struct trex_store *s, struct scene_opts *o, uint32_t t, char *why,
                     struct trex_camera *cam)
{
    struct t_frame_info info;
    float *img = t_scene_frame(s, o, t, &info);
    if (why)
        snprintf(why, 400, "%s", info.empty_why);
    if (cam)
        *cam = info.cam;
    return img;
}

static void framing_the_visible(void)
{
    REQUIRE(t_run("%s gen ramp -o %s/ramp --dims 64 --steps 1 --brick 16", trex, dir) == 0,
            "gen: %s", t_last_err);
    const char *tf = t_tmp("%s/high.tf", dir);
    const char *text = "trex-tf\ncolor 0 1 1 1\nopacity 0 0\nopacity 0.8 0\nopacity 0.81 0.5\n"
                       "opacity 1 0.5\n";
    REQUIRE(t_write_file(tf, text, strlen(text)) == 0, "tf");
    struct trex_store *s = open_store("ramp");
    struct trex_tf f;
    struct trex_err e;
    REQUIRE(trex_tf_parse(text, strlen(text), tf, &f, &e) == 0, "%s", e.msg);
    double lo[3], hi[3];
    uint32_t nv, step = 0;
    REQUIRE(trex_pipe_visible_box(s, &f, NULL, &step, 1, lo, hi, &nv, &e) == 0, "%s", e.msg);
    /* ramp = x / 63: values above 0.8 from x = 51, in the bricks of x >= 48
     * (the ghost of the brick before reaches x = 48 only: it stays dark) */
    CHECK(nv == 16 && lo[0] == 48 && hi[0] == 63 && lo[1] == 0 && hi[1] == 63 && lo[2] == 0 &&
              hi[2] == 63,
          "visible box x %g..%g y %g..%g z %g..%g, %u bricks", lo[0], hi[0], lo[1], hi[1], lo[2],
          hi[2], nv);
    trex_tf_free(&f);
    /* the default camera frames it: the drawn pixels sit around the centre */
    struct scene_opts o;
    scene_opts_init(&o);
    o.width = o.height = 64;
    o.tf_path = tf;
    o.threads = 2;
    struct trex_camera cam;
    float *img = render(s, &o, 0, NULL, &cam);
    CHECK(near3(cam.at, 55.5, 31.5, 31.5, 1e-9), "looks at %g,%g,%g", cam.at[0], cam.at[1],
          cam.at[2]);
    double sx = 0, sy = 0, sw = 0;
    int x0 = 64, x1 = -1, y0 = 64, y1 = -1;
    for (int y = 0; y < 64; y++)
        for (int x = 0; x < 64; x++) {
            double a = img[4 * (y * 64 + x) + 3];
            if (a > 0.01) {
                sx += a * x, sy += a * y, sw += a;
                x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1;
                y0 = y < y0 ? y : y0, y1 = y > y1 ? y : y1;
            }
        }
    CHECK(sw > 0 && fabs(sx / sw - 31.5) < 8 && fabs(sy / sw - 31.5) < 8,
          "the shown part is not centred: centroid %.1f,%.1f", sw ? sx / sw : -1,
          sw ? sy / sw : -1);
    CHECK(x1 - x0 > 20 && y1 - y0 > 20, "the shown part is small: %d x %d pixels", x1 - x0,
          y1 - y0);
    free(img);
    /* a relative move equals the same camera given absolutely */
    o.view = "+z";
    o.azimuth = 90;
    float *rel = render(s, &o, 0, NULL, &cam);
    struct scene_opts a;
    scene_opts_init(&a);
    a.width = a.height = 64;
    a.tf_path = tf;
    a.threads = 2;
    a.have_eye = a.have_at = a.have_up = 1;
    memcpy(a.eye, cam.eye, sizeof a.eye);
    memcpy(a.at, cam.at, sizeof a.at);
    memcpy(a.up, cam.up, sizeof a.up);
    float *abs_ = render(s, &a, 0, NULL, NULL);
    CHECK(!memcmp(rel, abs_, sizeof(float) * 64 * 64 * 4), "--azimuth differs from its eye");
    CHECK(near3(cam.up, 0, 1, 0, 1e-12) && cam.eye[0] < cam.at[0] - 10,
          "+z then azimuth 90: eye %g,%g,%g", cam.eye[0], cam.eye[1], cam.eye[2]);
    free(rel);
    free(abs_);
    /* why an empty frame is empty */
    char why[400];
    scene_opts_init(&a);
    a.width = a.height = 16;
    a.threads = 2;
    a.have_eye = a.have_at = 1;
    memcpy(a.eye, (double[3]){32, 32, 200}, sizeof a.eye);
    memcpy(a.at, (double[3]){32, 32, 300}, sizeof a.at);
    free(render(s, &a, 0, why, NULL));
    CHECK(strstr(why, "outside the view"), "looking away: '%s'", why);
    a.tf_path = t_tmp("%s/none.tf", dir);
    text = "trex-tf\ncolor 0 1 1 1\nopacity 0 0\nopacity 1 0\n";
    REQUIRE(t_write_file(a.tf_path, text, strlen(text)) == 0, "tf");
    a.have_eye = a.have_at = 0;
    free(render(s, &a, 0, why, NULL));
    CHECK(strstr(why, "transparent under the transfer function"), "all transparent: '%s'", why);
    a.tf_path = tf;
    free(render(s, &a, 0, why, NULL));
    CHECK(why[0] == 0, "a frame with data: '%s'", why);
    struct trex_frame blank;
    REQUIRE(trex_frame_init(&blank, 4, 4) == 0, "frame");
    memset(blank.rgba, 0, sizeof(float) * 64);
    CHECK(trex_pipe_empty_why(3, 1, 0, 0, &blank, why, sizeof why) &&
              strstr(why, "left every pixel transparent"),
          "drawn but empty: '%s'", why);
    blank.rgba[4 * 7 + 3] = 1e-30f;
    CHECK(!trex_pipe_empty_why(3, 1, 0, 0, &blank, why, sizeof why), "one faint pixel is not empty");
    trex_frame_free(&blank);
    /* the CLI says it once, on one line, and exits 0 */
    CHECK(t_run("%s render %s/ramp -t 0 -o %s/away.png --size 8x8 --eye 32,32,200 --at 32,32,300",
                trex, dir, dir) == 0 &&
              strstr(t_last_err, "away.png shows nothing") && strstr(t_last_err, "outside the view"),
          "render warning: %s", t_last_err);
    CHECK(t_run("%s play %s/ramp -q --size 8x8 --tf %s --steps 0 --loop 3", trex, dir,
                a.tf_path = t_tmp("%s/none.tf", dir)) == 0 &&
              strstr(t_last_err, "3 of 3 frames show nothing"),
          "play warning: %s", t_last_err);
    trex_store_close(s);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_camera TREX");
    trex = argv[1];
    dir = t_tmpdir("camera");
    views_and_framing();
    moves();
    framing_the_visible();
    t_rm_rf(dir);
    return t_done();
}
