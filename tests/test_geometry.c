/* Embedded opaque geometry (issue 14, --geometry): the PLY and OBJ
 * parsers on every form they take and on bad files (one message naming
 * the file, nothing allocated for a count the file cannot hold); a plane
 * through `box` at a known depth, face-on and oblique, gives at every
 * pixel the closed-form opacity of the samples in front of it over the
 * plane's shaded colour, across the bricks (no seams: the same bricked and
 * unbricked), in both renderers; the nearer of two meshes wins; the
 * reference agrees; the command line.  Exit 0: all passed. */
#include "harness.h"
#include "scene.h"
#include "scene_frame.h"

#include <math.h>

static const char *trex, *dir;

static int parse(const char *text, size_t len, struct trex_mesh *m, struct trex_err *e)
{
    return trex_mesh_parse(text, len, "m.ply", m, e);
}

static void put16(unsigned char *p, int big, uint32_t v, int n)
{
    for (int i = 0; i < n; i++)
        p[big ? n - 1 - i : i] = (unsigned char)(v >> (8 * i));
}

static void parsers(void)
{
    struct trex_mesh m;
    struct trex_err e;
    const char *ply = "ply\nformat ascii 1.0\ncomment a quad and a triangle\n"
                      "element vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
                      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                      "property float nx\n"
                      "element face 2\nproperty list uchar int vertex_indices\n"
                      "property uchar flags\nend_header\n"
                      "0 0 0 255 0 0 1\n1 0 0 0 255 0 1\n1 1 0 0 0 255 1\n0 1 0 255 255 255 1\n"
                      "2 2 2 0 0 0 1\n4 0 1 2 3 7\n3 2 3 4 9\n";
    REQUIRE(parse(ply, strlen(ply), &m, &e) == 0, "ascii ply: %s", e.msg);
    CHECK(m.nv == 5 && m.nt == 3 && m.c && m.c[0] == 1 && m.c[4] == 1 && m.c[8] == 1 &&
              m.t[3] == 0 && m.t[4] == 2 && m.t[5] == 3 && m.hi[2] == 2,
          "ascii ply: %zu vertices, %zu triangles", m.nv, m.nt);
    trex_mesh_free(&m);
    /* binary, both byte orders: two triangles, int16 coordinates and a
     * uint list count, an extra element skipped */
    for (int big = 0; big < 2; big++) {
        char hdr[512];
        int hl = snprintf(hdr, sizeof hdr,
                          "ply\nformat binary_%s_endian 1.0\nelement vertex 4\nproperty short x\n"
                          "property short y\nproperty short z\nelement edge 1\nproperty int a\n"
                          "element face 2\nproperty list uint ushort vertex_index\nend_header\n",
                          big ? "big" : "little");
        unsigned char body[256], *p = body;
        const int xyz[4][3] = {{0, 0, 5}, {10, 0, 5}, {10, 10, 5}, {-3, 10, 5}};
        for (int v = 0; v < 4; v++)
            for (int a = 0; a < 3; a++, p += 2)
                put16(p, big, (uint32_t)(uint16_t)(int16_t)xyz[v][a], 2);
        put16(p, big, 77, 4), p += 4; /* the edge */
        const int f[2][3] = {{0, 1, 2}, {0, 2, 3}};
        for (int k = 0; k < 2; k++) {
            put16(p, big, 3, 4), p += 4;
            for (int i = 0; i < 3; i++, p += 2)
                put16(p, big, (uint32_t)f[k][i], 2);
        }
        char buf[1024];
        memcpy(buf, hdr, (size_t)hl);
        memcpy(buf + hl, body, (size_t)(p - body));
        size_t len = (size_t)hl + (size_t)(p - body);
        REQUIRE(parse(buf, len, &m, &e) == 0, "binary %s ply: %s", big ? "big" : "little", e.msg);
        CHECK(m.nv == 4 && m.nt == 2 && !m.c && m.v[9] == -3 && m.t[5] == 3 && m.lo[0] == -3,
              "binary %s: %zu %zu %g", big ? "big" : "little", m.nv, m.nt, m.v[9]);
        trex_mesh_free(&m);
        /* cut short: the data ends early */
        CHECK(parse(buf, len - 3, &m, &e) == -EINVAL && strstr(e.msg, "m.ply") &&
                  strstr(e.msg, "ends early"),
              "truncated binary: %s", e.msg);
    }
    /* an element with no properties claims 2^64 - 1 rows of nothing: read
     * in no time (fuzz_mesh found this looping for ever) */
    const char *empty = "ply\nformat ascii 1.0\nelement junk 18446744073709551615\n"
                        "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    REQUIRE(parse(empty, strlen(empty), &m, &e) == 0, "an empty element: %s", e.msg);
    CHECK(m.nv == 3 && m.nt == 1, "an empty element: %zu %zu", m.nv, m.nt);
    trex_mesh_free(&m);
    const char *obj = "# a quad\nv 0 0 0\nv 1 0 0 0.5 0.5 0.5\nv 1 1 0\nv 0 1 0\n"
                      "vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3//1 -1\no x\ns off\n";
    REQUIRE(trex_mesh_parse(obj, strlen(obj), "m.obj", &m, &e) == 0, "obj: %s", e.msg);
    CHECK(m.nv == 4 && m.nt == 2 && !m.c && m.t[5] == 3, "obj: %zu %zu (colours only for some: none)",
          m.nv, m.nt);
    trex_mesh_free(&m);
    static const struct {
        const char *text, *want;
    } bad[] = {
        {"ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0 0 0\n",
         "claims 1000000000 rows"},
        {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
         "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
         "index 3 is not one of the 3 vertices"},
        {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float y\nend_header\n1\n2\n3\n",
         "no x, y and z"},
        {"ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown PLY format"},
        {"ply\nformat ascii 1.0\nelement vertex 1\n", "no end_header"},
        {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n",
         "no triangles"},
        {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
         "nan 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
         "not a finite number"},
        {"v 0 0 0\nv 1 0 0\nf 1 2 3\n", "face index 3 is not one of the 2 vertices"},
        {"v 0 0\n", "a vertex needs x y z"},
        {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "a face is vertex indices"},
        {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "face index 0"},
        {"", "no triangles"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        int r = trex_mesh_parse(bad[i].text, strlen(bad[i].text), "bad.mesh", &m, &e);
        CHECK(r < 0 && strstr(e.msg, "bad.mesh") && strstr(e.msg, bad[i].want) && !m.v && !m.t,
              "bad %zu: %d '%s' (want '%s')", i, r, e.msg, bad[i].want);
    }
}

/* ---- frames --------------------------------------------------------------- */

static const char *write_plane(const char *name, const double n[3], double d)
{
    /* a big square on the plane n . p = d, around the volume's middle */
    double c[3] = {31.5, 31.5, 31.5}, len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    double u[3] = {n[0] / len, n[1] / len, n[2] / len}, t = (d / len) - (u[0] * c[0] + u[1] * c[1] + u[2] * c[2]);
    for (int a = 0; a < 3; a++)
        c[a] += t * u[a]; /* onto the plane */
    double a1[3] = {fabs(u[0]) < 0.9 ? 1 : 0, fabs(u[0]) < 0.9 ? 0 : 1, 0}, b1[3], a2[3];
    /* a2 = u x a1, b1 = u x a2: two axes in the plane */
    a2[0] = u[1] * a1[2] - u[2] * a1[1], a2[1] = u[2] * a1[0] - u[0] * a1[2],
    a2[2] = u[0] * a1[1] - u[1] * a1[0];
    double l2 = sqrt(a2[0] * a2[0] + a2[1] * a2[1] + a2[2] * a2[2]);
    for (int a = 0; a < 3; a++)
        a2[a] /= l2;
    b1[0] = u[1] * a2[2] - u[2] * a2[1], b1[1] = u[2] * a2[0] - u[0] * a2[2],
    b1[2] = u[0] * a2[1] - u[1] * a2[0];
    const char *path = t_tmp("%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    REQUIRE(f, "%s", path);
    const double s = 200;
    for (int k = 0; k < 4; k++) {
        double sa = (k == 1 || k == 2) ? s : -s, sb = k >= 2 ? s : -s;
        fprintf(f, "v %.17g %.17g %.17g\n", c[0] + sa * a2[0] + sb * b1[0],
                c[1] + sa * a2[1] + sb * b1[1], c[2] + sa * a2[2] + sb * b1[2]);
    }
    fprintf(f, "f 1 2 3 4\n");
    fclose(f);
    return path;
}

static void view(struct scene_opts *o, const char *renderer, const char *tf)
{
    scene_opts_init(o);
    o->width = o->height = 64;
    o->threads = 2;
    o->tf_path = tf;
    o->have_eye = o->have_at = o->have_up = 1;
    o->eye[0] = o->at[0] = 31.5, o->eye[1] = o->at[1] = 31.5, o->eye[2] = 100, o->at[2] = 0;
    o->up[1] = 1;
    o->ortho = 50;
    o->q.ert = 1;
    o->renderer = trex_renderer_find(renderer);
}

static float *render(const char *store, struct scene_opts *o, struct trex_camera *cam)
{
    struct t_frame_info info;
    float *img = t_store_frame(t_tmp("%s/%s", dir, store), o, &info);
    if (cam)
        *cam = info.cam;
    return img;
}

/* `box` (value 1 everywhere), white with opacity 0.2 per unit (at half a
 * voxel: a = 1 - 0.8^0.5 per sample), looked down on: a pixel is the
 * volume's 1 - (1 - a)^N over the plane's grey 0.8 (0.3 + 0.7 |n.d|),
 * where N counts the ray's samples k * step inside the volume's extent
 * [0, 63) and in front of the plane.  Pixels where N is not clear (a
 * sample within 1e-4 of the plane) are not judged. */
static void closed_form(const char *renderer, const char *tf)
{
    static const struct {
        const char *what;
        double n[3], d;
    } planes[] = {
        {"face-on at z = 50.2", {0, 0, 1}, 50.2},
        {"oblique", {0.3, -0.2, 1}, 40},
        {"above the volume", {0, 0, 1}, 80.3},
        {"below it", {0, 0, 1}, -5.1},
    };
    const double step = 0.5, a = 1 - sqrt(0.8);
    for (size_t i = 0; i < sizeof planes / sizeof planes[0]; i++) {
        const char *mesh = write_plane(t_tmp("plane%zu.obj", i), planes[i].n, planes[i].d);
        for (int bricked = 0; bricked < 2; bricked++) {
            struct scene_opts o;
            view(&o, renderer, tf);
            o.geometry[o.ngeometry++] = mesh;
            struct trex_camera cam;
            float *img = render(bricked ? "box16" : "box64", &o, &cam);
            double len = sqrt(planes[i].n[0] * planes[i].n[0] + planes[i].n[1] * planes[i].n[1] +
                              planes[i].n[2] * planes[i].n[2]);
            size_t judged = 0, bad = 0;
            for (uint32_t y = 0; y < cam.height; y++)
                for (uint32_t x = 0; x < cam.width; x++) {
                    double ro[3], d[3];
                    trex_camera_ray(&cam, x, y, ro, d);
                    double nd = (planes[i].n[0] * d[0] + planes[i].n[1] * d[1] +
                                 planes[i].n[2] * d[2]);
                    double tg = (planes[i].d - (planes[i].n[0] * ro[0] + planes[i].n[1] * ro[1] +
                                                planes[i].n[2] * ro[2])) / nd;
                    float tgf = (float)tg; /* as the depth buffer holds it */
                    int n = 0, unclear = 0;
                    for (int k = 0; k < 1000; k++) {
                        double t = k * step, p[3];
                        int in = 1;
                        for (int c = 0; c < 3; c++) {
                            p[c] = ro[c] + t * d[c];
                            in &= p[c] >= 0 && p[c] < 63;
                        }
                        unclear |= fabs(t - tgf) < 1e-4;
                        if (in && t < tgf)
                            n++;
                    }
                    if (unclear)
                        continue;
                    double A = 1 - pow(1 - a, n), g = 0.8 * (0.3 + 0.7 * fabs(nd) / len);
                    double want = A + (1 - A) * g;
                    const float *px = img + 4 * ((size_t)y * cam.width + x);
                    double tol = strcmp(renderer, "slicer") ? 2e-5 : 2e-3;
                    judged++;
                    if (fabs(px[0] - want) > tol || fabs(px[3] - 1) > 1e-6) {
                        if (bad++ < 3)
                            fprintf(stderr, "%s %s: pixel %u,%u: %.5f want %.5f (N %d)\n", renderer,
                                    planes[i].what, x, y, px[0], want, n);
                    }
                }
            fprintf(stderr, "%s, %s, %s: %zu pixels judged, %zu off\n", renderer, planes[i].what,
                    bricked ? "bricks of 16" : "one brick", judged, bad);
            CHECK(judged > 3000 && bad <= judged / 500, "%s %s %s: %zu of %zu off", renderer,
                  planes[i].what, bricked ? "bricked" : "unbricked", bad, judged);
            free(img);
        }
    }
}

/* Two planes: the nearer hides the farther; the reference agrees with the
 * ray caster on rt with a mesh across its bricks. */
static void depth_and_reference(const char *tf)
{
    const double n[3] = {0, 0, 1}, n2[3] = {0.2, 0.1, 1};
    const char *near = write_plane("near.obj", n, 45), *far = write_plane("far.obj", n2, 20);
    struct scene_opts o;
    view(&o, "raycast", tf);
    o.geometry[o.ngeometry++] = near;
    float *one = render("box16", &o, NULL);
    o.geometry[o.ngeometry++] = far;
    float *two = render("box16", &o, NULL);
    size_t np = (size_t)o.width * o.height * 4;
    CHECK(!memcmp(one, two, np * sizeof(float)), "a plane behind another shows through");
    free(one);
    free(two);
    /* rt, default transfer function, an oblique mesh through it */
    struct scene_opts r;
    scene_opts_init(&r);
    r.width = r.height = 64;
    r.threads = 2;
    r.geometry[r.ngeometry++] = far;
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/rt", dir), &s, &e) == 0, "%s", e.msg);
    uint32_t t = 0;
    struct scene sc;
    REQUIRE(scene_init(&sc, s, &r, &t, 1, &e) == 0, "%s", e.msg);
    float *img = t_scene_frame(s, &r, 0, NULL);
    double *ref = malloc(np * sizeof(double));
    REQUIRE(ref, "out of memory");
    REQUIRE(scene_reference(&sc, 0, sc.step, 4, NULL, ref, &e) == 0, "%s", e.msg);
    double sum = 0, mx = 0;
    for (size_t i = 0; i < np; i++) {
        double d = fabs(img[i] - ref[i]);
        sum += d;
        mx = d > mx ? d : mx;
    }
    fprintf(stderr, "rt with a mesh: raycast vs reference mean %.5f max %.4f\n", sum / np, mx);
    CHECK(sum / np < 0.004, "rt with a mesh vs the reference: mean %g max %g", sum / np, mx);
    free(ref);
    free(img);
    scene_free(&sc);
    trex_store_close(s);
}

static void cli(void)
{
    const char *r = t_tmp("%s render %s/box16 -t 0 -o %s/g.png --size 16x16", trex, dir, dir);
    CHECK(t_run("%s --geometry %s/nosuch.ply", r, dir) == 1 && strstr(t_last_err, "nosuch.ply"),
          "missing mesh: %s", t_last_err);
    const char *bad = t_tmp("%s/bad.obj", dir);
    FILE *f = fopen(bad, "w");
    REQUIRE(f, "%s", bad);
    fputs("v 0 0 0\nf 1 2 3\n", f);
    fclose(f);
    CHECK(t_run("%s --geometry %s", r, bad) == 1 && strstr(t_last_err, "bad.obj: line 2"),
          "bad mesh: %s", t_last_err);
    char many[4096] = "";
    for (int i = 0; i < 17; i++)
        snprintf(many + strlen(many), sizeof many - strlen(many), " --geometry %s/near.obj", dir);
    CHECK(t_run("%s%s", r, many) == 1 && strstr(t_last_err, "at most 16"), "17 meshes: %s",
          t_last_err);
    CHECK(t_run("%s --geometry %s/near.obj %s --blend mip", r, dir,
                t_slicer() ? "--renderer slicer" : "") == 0 &&
              t_run("%s play %s/box16 -q --size 16x16 --geometry %s/near.obj", trex, dir, dir) == 0,
          "with other options, play: %s", t_last_err);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_geometry TREX");
    trex = argv[1];
    dir = t_tmpdir("geometry");
    parsers();
    REQUIRE(t_run("%s gen box -o %s/box16 --dims 64 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    REQUIRE(t_run("%s gen box -o %s/box64 --dims 64 --steps 1 --brick 64", trex, dir) == 0, "%s",
            t_last_err);
    REQUIRE(t_run("%s gen rt -o %s/rt --dims 48 --steps 1 --brick 16", trex, dir) == 0, "%s",
            t_last_err);
    const char *tf = t_tmp("%s/white.tf", dir);
    FILE *f = fopen(tf, "w");
    REQUIRE(f, "%s", tf);
    fputs("color 0 1 1 1\nopacity 0 0.2\n", f);
    fclose(f);
    closed_form("raycast", tf);
    if (t_slicer())
        closed_form("slicer", tf);
    depth_and_reference(tf);
    cli();
    t_rm_rf(dir);
    return t_done();
}
