/* Regions across ranks, on one process (issue 15): trex_decomp cuts the
 * brick grid into P convex regions (every brick in exactly one, boxes
 * disjoint and covering, balanced by weight), and for cameras outside, an
 * eye inside the volume and orthographic views, drawing each region alone
 * (the pipeline's brick mask) and compositing the P partial frames with
 * OVER in trex_decomp_order's order gives the frame of the whole volume,
 * up to float rounding; cuts land nearest the weight's share; what each
 * brick costs to draw (trex_pipe_brick_work, the ranks' weights) counts
 * its footprint in the frames that draw it.  Exit 0: all passed. */
#include "harness.h"
#include "scene.h"
#include "scene_frame.h"

#include <math.h>

static const char *trex, *dir;

static unsigned radix(unsigned p, unsigned *k)
{
    unsigned n = 0;
    for (unsigned f = 2; p > 1;)
        if (p % f == 0)
            k[n++] = f, p /= f;
        else
            f = f == 2 ? 3 : f + 2;
    return n;
}

static void partition(const struct trex_geom *g)
{
    for (unsigned P = 1; P <= 12; P++) {
        unsigned k[32], nl = radix(P, k);
        struct trex_decomp d;
        struct trex_err e;
        REQUIRE(trex_decomp_build(g, P, k, nl, NULL, &d, &e) == 0, "P %u: %s", P, e.msg);
        uint32_t *count = calloc(P, sizeof *count);
        REQUIRE(count, "out of memory");
        int bad = 0;
        for (uint32_t b = 0; b < g->nbricks; b++) {
            uint32_t c[3], r = d.rank_of[b];
            trex_geom_brick_coord(g, b, c);
            if (r >= P) {
                bad++;
                continue;
            }
            count[r]++;
            for (int a = 0; a < 3; a++)
                bad += !(c[a] >= d.box[r][a] && c[a] < d.box[r][3 + a]);
        }
        uint64_t vol = 0;
        uint32_t mn = UINT32_MAX, mx = 0;
        for (unsigned r = 0; r < P; r++) {
            uint64_t v = 1;
            for (int a = 0; a < 3; a++)
                v *= d.box[r][3 + a] > d.box[r][a] ? d.box[r][3 + a] - d.box[r][a] : 0;
            vol += v;
            bad += v != count[r];
            mn = count[r] < mn ? count[r] : mn;
            mx = count[r] > mx ? count[r] : mx;
        }
        /* slabs of whole slices: a rank's share is off by at most a
         * slice of its parent's box (<= 36 bricks of the 6^3 grid here);
         * a level of more parts than the axis has slices (7, 11 over 6)
         * leaves some regions empty */
        int room = 1;
        for (unsigned l = 0; l < nl; l++)
            room &= k[l] <= 6;
        CHECK(!bad && vol == g->nbricks && (mn > 0 || !room) && mx - mn <= 36,
              "P %u: %d misplaced, %llu in boxes, counts %u..%u", P, bad, (unsigned long long)vol,
              mn, mx);
        free(count);
        trex_decomp_free(&d);
    }
    /* weights: half the bricks weigh nothing (a transparent half): the
     * other half is what is balanced */
    uint64_t *w = calloc(g->nbricks, sizeof *w);
    REQUIRE(w, "out of memory");
    for (uint32_t b = 0; b < g->nbricks; b++) {
        uint32_t c[3];
        trex_geom_brick_coord(g, b, c);
        w[b] = c[2] >= g->nb[2] / 2 ? 100 : 0;
    }
    unsigned k[32], nl = radix(4, k);
    struct trex_decomp d;
    struct trex_err e;
    REQUIRE(trex_decomp_build(g, 4, k, nl, w, &d, &e) == 0, "%s", e.msg);
    uint64_t load[4] = {0};
    for (uint32_t b = 0; b < g->nbricks; b++)
        load[d.rank_of[b]] += w[b];
    uint64_t lmin = load[0], lmax = load[0];
    for (int r = 1; r < 4; r++)
        lmin = load[r] < lmin ? load[r] : lmin, lmax = load[r] > lmax ? load[r] : lmax;
    CHECK(lmin > 0 && lmax <= 2 * lmin, "weighted: loads %llu..%llu", (unsigned long long)lmin,
          (unsigned long long)lmax);
    trex_decomp_free(&d);
    free(w);
}

/* A cut goes where the weight before it comes nearest the share, not
 * where it first passes it: slices weighing 30 30 30 100 5 5 split in two
 * as 90 | 110, not 190 | 10. */
static void nearest_cut(const struct trex_geom *g)
{
    static const uint64_t slice[6] = {30, 30, 30, 100, 5, 5};
    uint64_t *w = calloc(g->nbricks, sizeof *w);
    REQUIRE(w && g->nb[0] == 6, "out of memory, or not 6 slices");
    for (uint32_t b = 0; b < g->nbricks; b++) {
        uint32_t c[3];
        trex_geom_brick_coord(g, b, c);
        w[b] = slice[c[0]];
    }
    unsigned k[1] = {2};
    struct trex_decomp d;
    struct trex_err e;
    REQUIRE(trex_decomp_build(g, 2, k, 1, w, &d, &e) == 0, "%s", e.msg);
    uint64_t load[2] = {0};
    for (uint32_t b = 0; b < g->nbricks; b++)
        load[d.rank_of[b]] += w[b];
    uint64_t per = (uint64_t)g->nb[1] * g->nb[2];
    CHECK(d.node[0].axis == 0 && load[0] == 90 * per && load[1] == 110 * per,
          "slices 30 30 30 100 5 5 split %llu | %llu (x %llu)", (unsigned long long)(load[0] / per),
          (unsigned long long)(load[1] / per), (unsigned long long)per);
    trex_decomp_free(&d);
    free(w);
}

/* A rank's bricks among memory nodes (trex_decomp_nodes): every brick of
 * the mask on one node, the others on none; the nodes' shares within a
 * slice of each other; one node: all on node 0. */
static void nodes(const struct trex_geom *g)
{
    uint8_t *mask = malloc(g->nbricks);
    int *node = malloc(g->nbricks * sizeof *node);
    REQUIRE(mask && node, "out of memory");
    for (uint32_t b = 0; b < g->nbricks; b++) { /* a 3 x 6 x 4 box of the 6^3 grid */
        uint32_t c[3];
        trex_geom_brick_coord(g, b, c);
        mask[b] = c[0] >= 3 && c[2] < 4;
    }
    struct trex_err e;
    for (unsigned nn = 1; nn <= 4; nn++) {
        REQUIRE(trex_decomp_nodes(g, mask, NULL, nn, node, &e) == 0, "%s", e.msg);
        unsigned count[4] = {0}, bad = 0;
        for (uint32_t b = 0; b < g->nbricks; b++) {
            if (!mask[b]) {
                bad += node[b] != -1;
                continue;
            }
            if (node[b] < 0 || node[b] >= (int)nn)
                bad++;
            else
                count[node[b]]++;
        }
        unsigned mn = 72, mx = 0;
        for (unsigned k = 0; k < nn; k++)
            mn = count[k] < mn ? count[k] : mn, mx = count[k] > mx ? count[k] : mx;
        /* slabs of the box's longest axis (y, 6 slices of 12 bricks) */
        CHECK(!bad && mx - mn <= 12 && mn > 0, "%u nodes: %u misplaced, %u..%u bricks each", nn,
              bad, mn, mx);
    }
    free(mask);
    free(node);
}

/* What drawing each brick costs (trex_pipe_brick_work): its footprint's
 * pixels in each frame that draws it; nothing for bricks clipped away or
 * off-screen; the nearer corner's brick more than the far one's; over two
 * frames the sum of each. */
static void brick_work(void)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/rt", dir), &s, &e) == 0, "%s", e.msg);
    const struct trex_geom *g = trex_store_geom(s);
    struct scene_opts o;
    scene_opts_init(&o);
    o.width = o.height = 64;
    o.tf_path = "viridis";
    o.opacity = "flat"; /* every brick shows */
    o.fov = 70;         /* all of it on screen */
    o.have_eye = o.have_at = o.have_up = 1;
    double eye[3] = {120, 95, 70}, at[3] = {23.5, 23.5, 23.5}, up[3] = {0, 0, 1};
    memcpy(o.eye, eye, sizeof eye), memcpy(o.at, at, sizeof at), memcpy(o.up, up, sizeof up);
    uint32_t t = 0;
    struct scene sc;
    REQUIRE(scene_init(&sc, s, &o, &t, 1, &e) == 0, "%s", e.msg);
    struct trex_pipe_opts po = {0};
    scene_pipe_opts(&sc, &po);
    struct trex_pipe_frame fr[2] = {scene_frame(&sc, 0), scene_frame(&sc, 0)};
    uint64_t *w = calloc(3 * (size_t)g->nbricks, sizeof *w), *w2 = w + g->nbricks,
             *w3 = w2 + g->nbricks;
    REQUIRE(w, "out of memory");
    REQUIRE(trex_pipe_brick_work(s, fr, 1, &po, w, &e) == 0, "%s", e.msg);
    uint32_t near = trex_geom_brick_id(g, 5, 5, 5), far = trex_geom_brick_id(g, 0, 0, 0);
    int zero = 0;
    for (uint32_t b = 0; b < g->nbricks; b++)
        zero += w[b] == 0;
    CHECK(!zero && w[near] > w[far] && w[near] <= 64 * 64,
          "framed: %d bricks cost nothing, near %llu, far %llu", zero,
          (unsigned long long)w[near], (unsigned long long)w[far]);
    /* looking away from the volume: nothing is drawn */
    fr[1].cam.at[0] = 300, fr[1].cam.at[1] = 300, fr[1].cam.at[2] = 100;
    REQUIRE(trex_camera_init(&fr[1].cam, &e) == 0, "%s", e.msg);
    REQUIRE(trex_pipe_brick_work(s, fr + 1, 1, &po, w2, &e) == 0, "%s", e.msg);
    REQUIRE(trex_pipe_brick_work(s, fr, 2, &po, w3, &e) == 0, "%s", e.msg);
    int off = 0, sum = 0;
    for (uint32_t b = 0; b < g->nbricks; b++)
        off += w2[b] != 0, sum += w3[b] != w[b] + w2[b];
    CHECK(!off && !sum, "looking away: %d bricks cost something; %d sums differ", off, sum);
    /* a clip plane removing x > 23.5: the bricks from x = 24 on cost nothing */
    po.clip.n = 1;
    double pl[4] = {1, 0, 0, 23.5};
    memcpy(po.clip.plane[0], pl, sizeof pl);
    REQUIRE(trex_pipe_brick_work(s, fr, 1, &po, w2, &e) == 0, "%s", e.msg);
    int wrong = 0;
    for (uint32_t b = 0; b < g->nbricks; b++) {
        uint32_t c[3];
        trex_geom_brick_coord(g, b, c);
        wrong += c[0] >= 3 ? w2[b] != 0 : w2[b] != w[b];
    }
    CHECK(!wrong, "clipped: %d bricks' costs wrong", wrong);
    free(w);
    scene_free(&sc);
    trex_store_close(s);
}

/* One frame of the scene with only the bricks of `mask` (NULL: all). */
static float *frame(struct trex_store *s, struct scene_opts *o, const uint8_t *mask,
                    struct trex_camera *cam)
{
    struct scene sc;
    struct trex_err e;
    uint32_t t = 0;
    REQUIRE(scene_init(&sc, s, o, &t, 1, &e) == 0, "%s", e.msg);
    struct trex_pipe_opts po = {0};
    scene_pipe_opts(&sc, &po);
    po.bricks = mask;
    struct trex_pipe_frame fr = scene_frame(&sc, 0);
    struct trex_pipe_still st;
    REQUIRE(trex_pipe_still(s, &fr, 1, 0, &po, &st, &e) == 0, "%s", e.msg);
    size_t n = (size_t)st.img.width * st.img.height * 4;
    float *img = malloc(n * sizeof(float));
    REQUIRE(img, "out of memory");
    memcpy(img, st.img.rgba, n * sizeof(float));
    if (cam)
        *cam = sc.cam;
    trex_pipe_still_free(&st);
    scene_free(&sc);
    return img;
}

static void regions_composite(void)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/rt", dir), &s, &e) == 0, "%s", e.msg);
    const struct trex_geom *g = trex_store_geom(s);
    static const struct {
        const char *what;
        double eye[3], at[3], ortho, up[3];
    } views[] = {
        {"outside", {120, 95, 70}, {23.5, 23.5, 23.5}, 0, {0, 0, 1}},
        {"eye inside", {30, 20, 26}, {0, 47, 10}, 0, {0, 0, 1}},
        /* near a corner: several slabs on one side of the eye */
        {"eye inside, near a corner", {3, 4, 5}, {40, 40, 40}, 0, {0, 0, 1}},
        {"orthographic", {23.5, 23.5, 200}, {23.5, 23.5, 0}, 60, {0, 1, 0}},
        {"oblique orthographic", {-50, 90, -30}, {23.5, 23.5, 23.5}, 70, {0, 0, 1}},
    };
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        struct scene_opts o;
        scene_opts_init(&o);
        o.width = o.height = 64;
        o.threads = 2;
        o.q.ert = 1; /* each region alone knows nothing of what is in front */
        o.tf_path = "viridis";
        o.opacity = "tent:0.5,0.6";
        o.have_eye = o.have_at = o.have_up = 1;
        memcpy(o.eye, views[v].eye, sizeof o.eye);
        memcpy(o.at, views[v].at, sizeof o.at);
        memcpy(o.up, views[v].up, sizeof o.up);
        o.ortho = views[v].ortho;
        struct trex_camera cam;
        float *whole = frame(s, &o, NULL, &cam);
        size_t n = (size_t)o.width * o.height;
        for (unsigned P = 2; P <= 7; P++) {
            unsigned k[32], nl = radix(P, k);
            struct trex_decomp d;
            REQUIRE(trex_decomp_build(g, P, k, nl, NULL, &d, &e) == 0, "%s", e.msg);
            int order[64];
            REQUIRE(trex_decomp_order(&d, s, &cam, order, &e) == 0, "%s", e.msg);
            float *acc = calloc(n * 4, sizeof *acc);
            uint8_t *mask = malloc(g->nbricks);
            REQUIRE(acc && mask, "out of memory");
            for (unsigned i = 0; i < P; i++) { /* back to front */
                for (uint32_t b = 0; b < g->nbricks; b++)
                    mask[b] = d.rank_of[b] == (uint32_t)order[i];
                float *part = frame(s, &o, mask, NULL);
                for (size_t p = 0; p < n; p++)
                    trex_over(part + 4 * p, acc + 4 * p);
                free(part);
            }
            double mx = 0;
            for (size_t p = 0; p < 4 * n; p++)
                mx = fmax(mx, fabs(acc[p] - whole[p]));
            CHECK(mx < 2e-5, "%s, P %u: the regions' composite is off by %g", views[v].what, P, mx);
            if (mx >= 2e-5 || P == 7)
                fprintf(stderr, "%s, P %u: off by %.3g\n", views[v].what, P, mx);
            free(acc);
            free(mask);
            trex_decomp_free(&d);
        }
        free(whole);
    }
    trex_store_close(s);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_decomp TREX");
    trex = argv[1];
    dir = t_tmpdir("decomp");
    REQUIRE(t_run("%s gen rt -o %s/rt --dims 48 --steps 1 --brick 8", trex, dir) == 0, "%s",
            t_last_err);
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/rt", dir), &s, &e) == 0, "%s", e.msg);
    partition(trex_store_geom(s));
    nearest_cut(trex_store_geom(s));
    nodes(trex_store_geom(s));
    trex_store_close(s);
    brick_work();
    regions_composite();
    /* refusals */
    {
        struct trex_geom g = {.nb = {2, 2, 2}, .nbricks = 8};
        struct trex_decomp d;
        unsigned k[2] = {2, 3};
        CHECK(trex_decomp_build(&g, 5, k, 2, NULL, &d, &e) == -EINVAL && strstr(e.msg, "product"),
              "5 ranks from 2 x 3: %s", e.msg);
        k[0] = 1;
        CHECK(trex_decomp_build(&g, 3, k, 2, NULL, &d, &e) == -EINVAL, "a level of 1: %s", e.msg);
        /* more ranks than bricks: some regions are empty, all bricks placed */
        unsigned k2[4] = {2, 2, 2, 2};
        REQUIRE(trex_decomp_build(&g, 16, k2, 4, NULL, &d, &e) == 0, "%s", e.msg);
        int placed = 1;
        for (uint32_t b = 0; b < 8; b++)
            placed &= d.rank_of[b] < 16;
        CHECK(placed, "16 ranks over 8 bricks");
        trex_decomp_free(&d);
    }
    t_rm_rf(dir);
    return t_done();
}
