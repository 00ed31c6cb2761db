/* Orientation: a store keeps the full index-to-world mapping (spacing,
 * origin, direction matrix) and every renderer honours it.
 *
 * - Flipped and permuted NRRDs (space directions with negative or swapped
 *   axes) hold the same world field as an identity NRRD, resampled exactly
 *   (a signed permutation of the voxels); with one world camera both
 *   render the same picture, in both renderers, with and without shading,
 *   perspective and orthographic, the eye outside and inside the volume.
 *   Dropping the direction (the old behaviour) mirrors the picture, which
 *   the test also checks, so it fails if the renderer ignores the matrix.
 * - An oblique grid (a rotation about a skew axis, set with --direction):
 *   the same voxels under a rotated and mirrored grid, seen by the camera
 *   moved with it, give the identity grid's picture, mirrored (a camera's
 *   right is fwd x up in any world).
 * - info's bounds are the rotated corners; export writes space directions
 *   and origin that convert reads back to the same manifest; convert
 *   refuses a sheared matrix in one line. */
#include "harness.h"

#include <math.h>
#include <png.h>

static const char *trex, *dir;

#define NX 23
#define NY 19
#define NZ 14

/* an asymmetric field: a tilted ramp and an off-centre blob */
static uint8_t field(int i, int j, int k)
{
    double d2 = (i - 6.0) * (i - 6.0) + (j - 12.0) * (j - 12.0) + (k - 4.0) * (k - 4.0);
    double v = 20 + 4.0 * i + 2.5 * j + 1.5 * k + 150 * exp(-d2 / 18);
    return (uint8_t)(v > 255 ? 255 : v);
}

/* A signed permutation: stored axis a is world-grid axis perm[a], walked
 * backwards when flip[a].  Writes the NRRD whose voxels are the identity
 * grid's, resampled, with spacing sp and origin org of the identity grid. */
static void write_nrrd(const char *path, const int perm[3], const int flip[3], const double sp[3],
                       const double org[3])
{
    const int n0[3] = {NX, NY, NZ};
    int n[3];
    for (int a = 0; a < 3; a++)
        n[a] = n0[perm[a]];
    uint8_t *v = malloc((size_t)NX * NY * NZ);
    for (int k = 0; k < n[2]; k++)
        for (int j = 0; j < n[1]; j++)
            for (int i = 0; i < n[0]; i++) {
                int s[3] = {i, j, k}, w[3];
                for (int a = 0; a < 3; a++)
                    w[perm[a]] = flip[a] ? n[a] - 1 - s[a] : s[a];
                v[i + (size_t)n[0] * (j + (size_t)n[1] * k)] = field(w[0], w[1], w[2]);
            }
    /* axis a steps along world axis perm[a], by -sp when flipped; stored
     * voxel 0 sits at the identity grid's far end on flipped axes */
    double o[3] = {org[0], org[1], org[2]}, d[3][3] = {{0}};
    for (int a = 0; a < 3; a++) {
        int w = perm[a];
        d[a][w] = flip[a] ? -sp[w] : sp[w];
        if (flip[a])
            o[w] += sp[w] * (n0[w] - 1);
    }
    FILE *f = fopen(path, "wb");
    REQUIRE(f, "%s", path);
    fprintf(f,
            "NRRD0004\ntype: uint8\ndimension: 3\nsizes: %d %d %d\nencoding: raw\n"
            "space: right-anterior-superior\n"
            "space directions: (%.17g,%.17g,%.17g) (%.17g,%.17g,%.17g) (%.17g,%.17g,%.17g)\n"
            "space origin: (%.17g,%.17g,%.17g)\n\n",
            n[0], n[1], n[2], d[0][0], d[0][1], d[0][2], d[1][0], d[1][1], d[1][2], d[2][0],
            d[2][1], d[2][2], o[0], o[1], o[2]);
    fwrite(v, 1, (size_t)NX * NY * NZ, f);
    REQUIRE(fclose(f) == 0, "%s", path);
    free(v);
}

static uint8_t *read_png(const char *path, uint32_t *w, uint32_t *h)
{
    png_image im;
    memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    REQUIRE(png_image_begin_read_from_file(&im, path), "%s: %s", path, im.message);
    im.format = PNG_FORMAT_RGB;
    uint8_t *buf = malloc(PNG_IMAGE_SIZE(im));
    REQUIRE(png_image_finish_read(&im, NULL, buf, 0, NULL), "%s: %s", path, im.message);
    *w = im.width;
    *h = im.height;
    return buf;
}

/* largest channel difference, the mean one and the share of pixels
 * differing by more than 3, of two PNGs (b mirrored left to right when
 * `mirror`) */
static int png_cmp(const char *a, const char *b, int mirror, double *mean, double *off)
{
    uint32_t wa, ha, wb, hb;
    uint8_t *pa = read_png(a, &wa, &ha), *pb = read_png(b, &wb, &hb);
    REQUIRE(wa == wb && ha == hb, "%s and %s differ in size", a, b);
    int mx = 0;
    double sum = 0, lit = 0, bad = 0;
    for (uint32_t y = 0; y < ha; y++)
        for (uint32_t x = 0; x < wa; x++) {
            int pxd = 0;
            for (int c = 0; c < 3; c++) {
                size_t i = ((size_t)y * wa + x) * 3 + c;
                size_t j = ((size_t)y * wa + (mirror ? wa - 1 - x : x)) * 3 + c;
                int d = abs(pa[i] - pb[j]);
                pxd = d > pxd ? d : pxd;
                sum += d;
                lit += pa[i] > 0;
            }
            mx = pxd > mx ? pxd : mx;
            bad += pxd > 3;
        }
    REQUIRE(lit > wa * ha * 0.05, "%s is nearly black: the view misses the data", a);
    *mean = sum / ((double)wa * ha * 3);
    *off = bad / ((double)wa * ha);
    free(pa);
    free(pb);
    return mx;
}

/* The same picture: the ray caster within 3 everywhere; the slicer so too
 * but for a few pixels on the volume's outer faces, where GL's fixed-point
 * edges decide which pixel centres a face covers (docs/SLICER.md) */
static void same_picture(const char *a, const char *b, int mirror, const char *renderer,
                         const char *what)
{
    double mean, off;
    int mx = png_cmp(a, b, mirror, &mean, &off);
    int slicer = !strcmp(renderer, "slicer");
    CHECK(mean < 0.05 && (mx <= 3 || (slicer && off <= 0.002 && mx <= 24)),
          "%s, %s: differs by up to %d (mean %.3f, %.2f %% of pixels by more than 3)", what,
          renderer, mx, mean, 100 * off);
}

static const char *render(const char *store, const char *name, const char *view,
                          const char *renderer)
{
    const char *out = t_tmp("%s/%s.png", dir, name);
    REQUIRE(t_run("%s render %s -t 0 -o %s --size 96x80 --ert 1 --renderer %s %s", trex, store,
                  out, renderer, view) == 0,
            "render %s: %s", name, t_last_err);
    return out;
}

static const double SP[3] = {1.0, 1.25, 0.8}, ORG[3] = {3, -2, 5};

static void flips_and_permutations(void)
{
    static const int ident[3] = {0, 1, 2}, none[3] = {0, 0, 0};
    write_nrrd(t_tmp("%s/id.nrrd", dir), ident, none, SP, ORG);
    REQUIRE(t_run("%s convert %s/id.nrrd -o %s/id --brick 8", trex, dir, dir) == 0, "%s",
            t_last_err);
    struct {
        const char *name;
        int perm[3], flip[3];
    } v[] = {
        {"flipx", {0, 1, 2}, {1, 0, 0}},
        {"swapxy", {1, 0, 2}, {0, 0, 0}},
        {"lps", {0, 1, 2}, {1, 1, 0}},       /* LPS storage of RAS data */
        {"perm_flip", {2, 0, 1}, {0, 1, 1}}, /* a cyclic permutation, two flips */
    };
    /* the identity grid's centre is (3 + 11, -2 + 11.25, 5 + 5.2) */
    const char *views[] = {
        "--eye 40,30,50 --at 14,9.25,10.2 --up 0,1,0",
        "--eye -20,5,-30 --at 14,9.25,10.2 --up 0,0,1 --shade",
        "--eye 14,-40,10 --at 14,9.25,10.2 --up 1,0,0 --ortho 45",
        "--eye 15,10,11 --at 30,0,-5 --up 0,1,0 --fov 80", /* inside the volume */
    };
    const char *renderers[] = {"raycast", "slicer"};
    int nrend = getenv("TREX_TEST_NO_SLICER") ? 1 : 2; /* TSan: tests/CMakeLists.txt */
    for (size_t k = 0; k < sizeof v / sizeof v[0]; k++) {
        const char *nrrd = t_tmp("%s/%s.nrrd", dir, v[k].name);
        const char *store = t_tmp("%s/%s", dir, v[k].name);
        write_nrrd(nrrd, v[k].perm, v[k].flip, SP, ORG);
        REQUIRE(t_run("%s convert %s -o %s --brick 8", trex, nrrd, store) == 0, "%s", t_last_err);
        for (size_t q = 0; q < sizeof views / sizeof views[0]; q++)
            for (int r = 0; r < nrend; r++) {
                const char *a = render(t_tmp("%s/id", dir), t_tmp("id_%zu_%d", q, r), views[q],
                                       renderers[r]);
                const char *b = render(store, t_tmp("%s_%zu_%d", v[k].name, q, r), views[q],
                                       renderers[r]);
                /* the same samples, up to the rounding of their positions
                 * and of brick faces the flips move */
                same_picture(a, b, 0, renderers[r], t_tmp("%s, view %zu", v[k].name, q));
            }
    }
    /* the same voxels without the direction are another picture: the
     * checks above would catch a renderer that ignored the matrix */
    const char *flat = t_tmp("%s/flipx_flat", dir);
    REQUIRE(t_run("%s convert %s/flipx.nrrd -o %s --brick 8 --direction 1,0,0,0,1,0,0,0,1 "
                  "--origin 3,-2,5",
                  trex, dir, flat) == 0,
            "%s", t_last_err);
    double mean, off;
    int mx = png_cmp(render(t_tmp("%s/id", dir), "flat_a", views[0], "raycast"),
                     render(flat, "flat_b", views[0], "raycast"), 0, &mean, &off);
    CHECK(mx > 40, "a mirrored volume renders like the original (max difference %d)", mx);
}

static void mat_vec(const double r[9], const double v[3], double o[3])
{
    for (int i = 0; i < 3; i++)
        o[i] = r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2];
}

static void oblique(void)
{
    /* a rotation by 35 degrees about (1, 2, 3) / |.|, then a mirror in x:
     * orthonormal, determinant -1 */
    double ax[3] = {1, 2, 3}, n = sqrt(14.0), c = cos(35 * M_PI / 180), s = sin(35 * M_PI / 180);
    for (int i = 0; i < 3; i++)
        ax[i] /= n;
    double R[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double k = (i == j) * c + (1 - c) * ax[i] * ax[j];
            if (i != j) {
                int m = 3 - i - j;
                double sg = ((i + 1) % 3 == j) ? -1 : 1;
                k += sg * s * ax[m];
            }
            R[3 * i + j] = k;
        }
    for (int j = 0; j < 3; j++)
        R[j] = -R[j]; /* mirror: world x negated */
    char dirarg[512];
    /* --direction lists the axis vectors: the columns */
    snprintf(dirarg, sizeof dirarg, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", R[0],
             R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8]);
    const double ob[3] = {-7, 4, 100};
    REQUIRE(t_run("%s convert %s/id.nrrd -o %s/obl --brick 8 --direction %s --origin %g,%g,%g",
                  trex, dir, dir, dirarg, ob[0], ob[1], ob[2]) == 0,
            "%s", t_last_err);
    /* world point x of the identity grid is ob + R (x - ORG) in the oblique one */
    double eye[3] = {40, 30, 50}, at[3] = {14, 9.25, 10.2}, up[3] = {0, 1, 0}, e2[3], a2[3], u2[3];
    for (int i = 0; i < 3; i++) {
        eye[i] -= ORG[i];
        at[i] -= ORG[i];
    }
    mat_vec(R, eye, e2);
    mat_vec(R, at, a2);
    mat_vec(R, up, u2);
    for (int i = 0; i < 3; i++) {
        e2[i] += ob[i];
        a2[i] += ob[i];
    }
    const char *renderers[] = {"raycast", "slicer"};
    int nrend = getenv("TREX_TEST_NO_SLICER") ? 1 : 2;
    for (int r = 0; r < nrend; r++) {
        for (int shade = 0; shade < 2; shade++) {
            const char *a = render(t_tmp("%s/id", dir), t_tmp("obl_a%d%d", r, shade),
                                   t_tmp("--eye 40,30,50 --at 14,9.25,10.2 --up 0,1,0%s",
                                         shade ? " --shade" : ""),
                                   renderers[r]);
            const char *b = render(
                t_tmp("%s/obl", dir), t_tmp("obl_b%d%d", r, shade),
                t_tmp("--eye %.17g,%.17g,%.17g --at %.17g,%.17g,%.17g --up %.17g,%.17g,%.17g%s",
                      e2[0], e2[1], e2[2], a2[0], a2[1], a2[2], u2[0], u2[1], u2[2],
                      shade ? " --shade" : ""),
                renderers[r]);
            /* a mirrored world, seen by a camera whose right is fwd x up,
             * is the mirror image */
            same_picture(a, b, 1, renderers[r], shade ? "oblique, shaded" : "oblique");
        }
    }
    /* info: the bounds are those of the rotated corners, the direction the
     * matrix given */
    REQUIRE(t_run("%s info --json %s/obl", trex, dir) == 0, "%s", t_last_err);
    size_t len;
    char *js = t_read_file(t_tmp("%s/stdout.txt", dir), &len);
    REQUIRE(js, "info output");
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int cn = 0; cn < 8; cn++) {
        double p[3] = {(cn & 1) ? (NX - 1) * SP[0] : 0, (cn & 2) ? (NY - 1) * SP[1] : 0,
                       (cn & 4) ? (NZ - 1) * SP[2] : 0},
               w[3];
        mat_vec(R, p, w);
        for (int i = 0; i < 3; i++) {
            lo[i] = fmin(lo[i], w[i] + ob[i]);
            hi[i] = fmax(hi[i], w[i] + ob[i]);
        }
    }
    const char *b = strstr(js, "\"bounds\": [[");
    double got[6];
    REQUIRE(b && sscanf(b, "\"bounds\": [[%lf, %lf], [%lf, %lf], [%lf, %lf]]", &got[0], &got[1],
                        &got[2], &got[3], &got[4], &got[5]) == 6,
            "no bounds in %s", js);
    for (int i = 0; i < 3; i++)
        CHECK(fabs(got[2 * i] - lo[i]) < 1e-9 && fabs(got[2 * i + 1] - hi[i]) < 1e-9,
              "bounds on axis %d: %g..%g, expected %g..%g", i, got[2 * i], got[2 * i + 1], lo[i],
              hi[i]);
    const char *d = strstr(js, "\"direction\": [[");
    double gd[9];
    REQUIRE(d && sscanf(d, "\"direction\": [[%lf, %lf, %lf], [%lf, %lf, %lf], [%lf, %lf, %lf]]",
                        &gd[0], &gd[1], &gd[2], &gd[3], &gd[4], &gd[5], &gd[6], &gd[7],
                        &gd[8]) == 9,
            "no direction in %s", js);
    for (int a = 0; a < 3; a++)
        for (int i = 0; i < 3; i++)
            CHECK(gd[3 * a + i] == R[3 * i + a], "direction of axis %d, component %d", a, i);
    free(js);
    /* export writes the geometry back; convert reads the same manifest lines */
    REQUIRE(t_run("%s export %s/obl -t 0 -o %s/obl.nrrd --box 2,3,1,20,17,12", trex, dir, dir) == 0,
            "%s", t_last_err);
    REQUIRE(t_run("%s convert %s/obl.nrrd -o %s/obl2", trex, dir, dir) == 0, "%s", t_last_err);
    char *m1 = t_read_file(t_tmp("%s/obl/manifest", dir), &len);
    char *m2 = t_read_file(t_tmp("%s/obl2/manifest", dir), &len);
    REQUIRE(m1 && m2, "manifests");
    const char *d1 = strstr(m1, "\ndirection "), *d2 = strstr(m2, "\ndirection ");
    REQUIRE(d1 && d2, "a direction line in both manifests");
    double x1[9], x2[9];
    REQUIRE(sscanf(d1, "\ndirection %lf %lf %lf %lf %lf %lf %lf %lf %lf", &x1[0], &x1[1], &x1[2],
                   &x1[3], &x1[4], &x1[5], &x1[6], &x1[7], &x1[8]) == 9 &&
                sscanf(d2, "\ndirection %lf %lf %lf %lf %lf %lf %lf %lf %lf", &x2[0], &x2[1],
                       &x2[2], &x2[3], &x2[4], &x2[5], &x2[6], &x2[7], &x2[8]) == 9,
            "direction lines");
    for (int i = 0; i < 9; i++)
        CHECK(fabs(x1[i] - x2[i]) < 1e-12, "direction entry %d: %.17g came back %.17g", i, x1[i],
              x2[i]);
    /* the box's voxel 0 lands where it was */
    const char *o2 = strstr(m2, "\norigin ");
    double og[3], want[3], p[3] = {2 * SP[0], 3 * SP[1], 1 * SP[2]};
    mat_vec(R, p, want);
    REQUIRE(o2 && sscanf(o2, "\norigin %lf %lf %lf", &og[0], &og[1], &og[2]) == 3, "origin");
    for (int i = 0; i < 3; i++)
        CHECK(fabs(og[i] - (want[i] + ob[i])) < 1e-9, "exported origin %d: %g, expected %g", i,
              og[i], want[i] + ob[i]);
    free(m1);
    free(m2);
}

static int one_line(const char *s)
{
    const char *nl = strchr(s, '\n');
    return nl && !nl[1];
}

static void refused(void)
{
    /* sheared: y axis not orthogonal to x */
    CHECK(t_run("%s convert %s/id.nrrd -o %s/shear --direction 1,0,0,0.5,0.8660254,0,0,0,1", trex,
                dir, dir) != 0,
          "sheared --direction accepted");
    CHECK(strstr(t_last_err, "not orthogonal") && one_line(t_last_err), "sheared --direction: %s",
          t_last_err);
    CHECK(!t_exists(t_tmp("%s/shear", dir)), "a store appeared after a refused --direction");
    FILE *f = fopen(t_tmp("%s/shear.nrrd", dir), "wb");
    fprintf(f, "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
               "space dimension: 3\nspace directions: (1,0,0) (1,1,0) (0,0,1)\n\n");
    fwrite("abcdefgh", 1, 8, f);
    fclose(f);
    CHECK(t_run("%s convert %s/shear.nrrd -o %s/shear", trex, dir, dir) != 0, "sheared NRRD");
    CHECK(strstr(t_last_err, "shear.nrrd") && strstr(t_last_err, "not orthogonal") &&
              one_line(t_last_err),
          "sheared NRRD: %s", t_last_err);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_orient TREX");
    trex = argv[1];
    dir = t_tmpdir("orient");
    flips_and_permutations();
    oblique();
    refused();
    t_cleanup();
    return t_done();
}
