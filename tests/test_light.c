/* Lighting controls and gradient opacity (issue 14): on a ramp, whose
 * gradient is the x axis everywhere, a pixel's colour over its opacity is
 * Blinn-Phong's closed form c (ka + kd |n.l|) + ks |n.h|^shininess for
 * every light (the headlight, directional ones) and coefficient, in both
 * renderers; gradient opacity scales each sample's opacity by its ramp at
 * the ramp's known gradient (1 - A' = (1 - m a)^N against 1 - A = (1 -
 * a)^N), none below LO, all above HI; the command line.  Exit 0: all
 * passed. */
#include "harness.h"
#include "scene.h"
#include "scene_frame.h"

#include <math.h>

static const char *trex, *dir;

static float *render(const char *store, struct scene_opts *o)
{
    return t_store_frame(t_tmp("%s/%s", dir, store), o, NULL);
}

/* Looking down -z at the 16-bit ramp, orthographic, a constant colour c
 * and opacity: the middle 32 x 32 pixels. */
static void view(struct scene_opts *o, const char *tf, const char *renderer)
{
    scene_opts_init(o);
    o->width = o->height = 48;
    o->threads = 2;
    o->tf_path = tf;
    o->have_eye = o->have_at = o->have_up = 1;
    o->eye[0] = o->at[0] = 31.5, o->eye[1] = o->at[1] = 31.5, o->eye[2] = 100, o->at[2] = 0;
    o->up[1] = 1;
    o->ortho = 40;
    o->q.ert = 1;
    o->renderer = trex_renderer_find(renderer);
}

static void phong(const char *tf, const char *renderer)
{
    static const struct {
        double l[3];
        float ka, kd, ks, shin;
    } cases[] = {
        {{0, 0, 0}, 0.3f, 0.7f, 0.3f, 24},     /* headlight: n . l = n . h = 0 */
        {{1, 0, 0}, 0.3f, 0.7f, 0.3f, 24},     /* along the gradient */
        {{0.6, 0, 0.8}, 0.2f, 0.5f, 0.6f, 8},  /* oblique */
        {{-3, 1, 2}, 0.1f, 0.9f, 1.0f, 2},     /* unnormalised, from the other side */
    };
    const double c = 0.8, v[3] = {0, 0, 1}; /* v: towards the eye */
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct scene_opts o;
        view(&o, tf, renderer);
        o.q.shade = 1;
        memcpy(o.q.light, cases[i].l, sizeof o.q.light);
        o.q.ka = cases[i].ka, o.q.kd = cases[i].kd, o.q.ks = cases[i].ks;
        o.q.shininess = cases[i].shin;
        double l[3], h[3], ll = 0, hl = 0;
        int head = !(cases[i].l[0] || cases[i].l[1] || cases[i].l[2]);
        for (int a = 0; a < 3; a++)
            ll += cases[i].l[a] * cases[i].l[a];
        for (int a = 0; a < 3; a++) {
            l[a] = head ? v[a] : cases[i].l[a] / sqrt(ll);
            h[a] = l[a] + v[a];
            hl += h[a] * h[a];
        }
        double ndl = fabs(l[0]), ndh = fabs(h[0] / sqrt(hl));
        /* the ray caster's table holds the colour as 11-, 11- and 10-bit
         * fractions (trex_tf_entry); the slicer's, as it is */
        double want[3];
        for (int ch = 0; ch < 3; ch++) {
            double m = ch < 2 ? 2047 : 1023,
                   cq = strcmp(renderer, "slicer") ? floor(c * m + 0.5) / m : c;
            want[ch] = cq * (cases[i].ka + cases[i].kd * ndl) + cases[i].ks * pow(ndh, cases[i].shin);
        }
        float *img = render("ramp16", &o);
        double worst = 0, amin = 1;
        for (uint32_t y = 8; y < 40; y++)
            for (uint32_t x = 8; x < 40; x++) {
                const float *px = img + 4 * ((size_t)y * o.width + x);
                amin = fmin(amin, px[3]);
                for (int ch = 0; ch < 3; ch++)
                    worst = fmax(worst, fabs(px[ch] / px[3] - want[ch]));
            }
        double tol = strcmp(renderer, "slicer") ? 2e-4 : 3e-3;
        fprintf(stderr, "%s light %g,%g,%g ka %g kd %g ks %g n %g: colour/alpha %.5f, off by %.2g\n",
                renderer, cases[i].l[0], cases[i].l[1], cases[i].l[2], cases[i].ka, cases[i].kd,
                cases[i].ks, cases[i].shin, want[2], worst);
        CHECK(amin > 0.05 && worst < tol, "%s case %zu: colour/alpha off by %g (want %g)",
              renderer, i, worst, want[2]);
        free(img);
    }
}

/* Gradient opacity on the 16-bit ramp: |grad| = 1/63 per world unit. */
static void gradient_opacity(const char *tf, const char *renderer)
{
    struct scene_opts o;
    view(&o, tf, renderer);
    float *plain = render("ramp16", &o);
    const double g = 1.0 / 63;
    static const double ramps[][2] = {{0, 0.05}, {0.01, 0.02}, {0.02, 0.1}, {0, 0.001}};
    /* the per-sample opacity: 0.05 per unit at half-unit steps */
    double as = 1 - pow(1 - 0.05, 0.5);
    for (size_t i = 0; i < sizeof ramps / sizeof ramps[0]; i++) {
        double m = (g - ramps[i][0]) / (ramps[i][1] - ramps[i][0]);
        m = m < 0 ? 0 : m > 1 ? 1 : m;
        o.q.gmin = (float)ramps[i][0];
        o.q.gmax = (float)ramps[i][1];
        float *img = render("ramp16", &o);
        double worst = 0;
        for (uint32_t y = 8; y < 40; y++)
            for (uint32_t x = 8; x < 40; x++) {
                size_t k = 4 * ((size_t)y * o.width + x);
                double A = plain[k + 3], N = log(1 - A) / log(1 - as);
                double want = 1 - pow(1 - m * as, N);
                worst = fmax(worst, fabs(img[k + 3] - want));
            }
        /* the 16-bit codes step by 1040 or 1041 a voxel: the gradient is
         * 1/63 within 1/65535, m within that over the ramp's width, and
         * alpha within N a (<= 3.2 here) times that */
        double tol = (strcmp(renderer, "slicer") ? 1e-4 : 1e-3) +
                     3.2 / 65535 / (ramps[i][1] - ramps[i][0]);
        fprintf(stderr, "%s gradient opacity %g:%g (m %.3f): alpha off by %.2g\n", renderer,
                ramps[i][0], ramps[i][1], m, worst);
        CHECK(worst < tol, "%s gradient opacity %g:%g: alpha off by %g", renderer, ramps[i][0],
              ramps[i][1], worst);
        free(img);
    }
    free(plain);
}

static void cli(void)
{
    const char *r = t_tmp("%s render %s/ramp16 -t 0 -o %s/l.png --size 16x16", trex, dir, dir);
    CHECK(t_run("%s --light 0,0,0", r) == 1 && strstr(t_last_err, "--light: expected"),
          "zero light: %s", t_last_err);
    CHECK(t_run("%s --ambient -1", r) == 1 && strstr(t_last_err, "--ambient: expected"),
          "negative ambient: %s", t_last_err);
    CHECK(t_run("%s --shininess 5000", r) == 1, "shininess 5000: %s", t_last_err);
    CHECK(t_run("%s --gradient-opacity 2:1", r) == 1 &&
              strstr(t_last_err, "--gradient-opacity: expected"),
          "reversed ramp: %s", t_last_err);
    CHECK(t_run("%s --blend mip --gradient-opacity 0:1", r) != 0 &&
              strstr(t_last_err, "gradient-opacity applies to --blend composite"),
          "mip + gradient opacity: %s", t_last_err);
    CHECK(t_run("%s --blend mip --specular 1", r) != 0 &&
              strstr(t_last_err, "applies to --blend composite"),
          "mip + specular: %s", t_last_err);
    CHECK(t_run("%s render %s/extreme -t 0 -o %s/l.png --size 16x16 --gradient-opacity 0:1",
                trex, dir, dir) != 0 &&
              strstr(t_last_err, "logarithmic value map"),
          "log map: %s", t_last_err);
    CHECK(t_run("%s --light headlight --diffuse 0.5 --gradient-opacity 0:0.05", r) == 0 &&
              t_run("%s --light 1,2,3 %s", r, t_slicer() ? "--renderer slicer" : "") == 0,
          "accepted: %s", t_last_err);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_light TREX");
    trex = argv[1];
    dir = t_tmpdir("light");
    REQUIRE(t_run("%s gen ramp -o %s/ramp16 --dims 64 --steps 1 --brick 32 --bits 16", trex, dir) == 0,
            "%s", t_last_err);
    REQUIRE(t_run("%s gen extreme -o %s/extreme --dims 16 --steps 1", trex, dir) == 0, "%s",
            t_last_err);
    const char *tf = t_tmp("%s/flat.tf", dir);
    FILE *f = fopen(tf, "w");
    REQUIRE(f, "%s", tf);
    fputs("color 0 0.8 0.8 0.8\nopacity 0 0.05\n", f);
    fclose(f);
    const char *renderers[] = {"raycast", "slicer"};
    for (int k = 0; k < 1 + t_slicer(); k++) { /* (without GL the slicer's half draws with the
                                                  ray caster) */
        phong(tf, renderers[k]);
        gradient_opacity(tf, renderers[k]);
    }
    cli();
    t_rm_rf(dir);
    return t_done();
}
