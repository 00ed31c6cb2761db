/* The store as written by gen and convert: ghost voxels equal their
 * neighbours' values (or the clamped edge), 1 and N threads give
 * byte-identical stores, stripes are round-robin, and the reader's views
 * agree with the index. */
#include "harness.h"
#include "trex_io.h"

static const char *trex;
static const char *dir;

static uint32_t clampi(int64_t v, uint32_t n)
{
    return v < 0 ? 0 : v >= (int64_t)n ? n - 1 : (uint32_t)v;
}

static uint32_t voxel(const struct trex_geom *g, const void *p, size_t i)
{
    return g->vbytes == 1 ? ((const uint8_t *)p)[i] : ((const uint16_t *)p)[i];
}

static void check_ghosts(const char *path)
{
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(path, &s, &e) == 0, "%s", e.msg);
    const struct trex_geom *g = trex_store_geom(s);
    uint32_t steps = trex_store_manifest(s)->steps;
    void **pl = calloc(g->nbricks, sizeof *pl);
    for (uint32_t b = 0; b < g->nbricks; b++)
        pl[b] = malloc(g->payload_bytes);
    size_t checked = 0, bad = 0;
    for (uint32_t t = 0; t < steps; t++) {
        for (uint32_t b = 0; b < g->nbricks; b++)
            REQUIRE(trex_store_read(s, t, b, pl[b], 1, &e) == 0, "%s", e.msg);
        for (uint32_t b = 0; b < g->nbricks; b++) {
            uint32_t lo[3], hi[3];
            trex_geom_brick_box(g, b, lo, hi);
            const struct trex_brick_rec *rec = trex_store_rec(s, t, b);
            uint32_t mn = UINT32_MAX, mx = 0;
            for (uint32_t z = 0; z < g->sdims[2]; z++)
                for (uint32_t y = 0; y < g->sdims[1]; y++)
                    for (uint32_t x = 0; x < g->sdims[0]; x++) {
                        uint32_t v[3] = {clampi((int64_t)lo[0] - g->ghost + x, g->dims[0]),
                                         clampi((int64_t)lo[1] - g->ghost + y, g->dims[1]),
                                         clampi((int64_t)lo[2] - g->ghost + z, g->dims[2])};
                        uint32_t o = trex_geom_brick_id(g, v[0] / g->brick[0], v[1] / g->brick[1],
                                                        v[2] / g->brick[2]);
                        uint32_t olo[3], ohi[3];
                        trex_geom_brick_box(g, o, olo, ohi);
                        size_t oi = (((size_t)(v[2] - olo[2] + g->ghost) * g->sdims[1]) +
                                     (v[1] - olo[1] + g->ghost)) * g->sdims[0] +
                                    (v[0] - olo[0] + g->ghost);
                        size_t si = ((size_t)z * g->sdims[1] + y) * g->sdims[0] + x;
                        uint32_t a = voxel(g, pl[b], si), c = voxel(g, pl[o], oi);
                        mn = a < mn ? a : mn;
                        mx = a > mx ? a : mx;
                        checked++;
                        if (a != c && bad++ < 5)
                            CHECK(0, "%s step %u brick %u stored (%u,%u,%u) = %u, owner %u has %u",
                                  path, t, b, x, y, z, a, o, c);
                    }
            CHECK(rec->qmin == mn && rec->qmax == mx, "index min/max %u/%u vs %u/%u", rec->qmin,
                  rec->qmax, mn, mx);
        }
    }
    CHECK(checked > 0 && bad == 0, "%zu of %zu stored voxels disagree", bad, checked);
    for (uint32_t b = 0; b < g->nbricks; b++)
        free(pl[b]);
    free(pl);
    trex_store_close(s);
}

static int same_tree(const char *a, const char *b)
{
    return t_run("diff -r -q %s %s", a, b) == 0;
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_store TREX");
    trex = argv[1];
    dir = t_tmpdir("store");

    /* gen: odd dims, ghost 2, 12 bits; 1 vs 2 vs 3 threads. */
    for (int th = 1; th <= 3; th++)
        REQUIRE(t_run("%s gen rt -o %s/rt%d --dims 45x37x29 --steps 3 --bits 12 --brick 16 "
                      "--ghost 2 --threads %d",
                      trex, dir, th, th) == 0,
                "gen: %s", t_last_err);
    CHECK(same_tree(t_tmp("%s/rt1", dir), t_tmp("%s/rt2", dir)), "gen 1 vs 2 threads differ");
    CHECK(same_tree(t_tmp("%s/rt1", dir), t_tmp("%s/rt3", dir)), "gen 1 vs 3 threads differ");
    check_ghosts(t_tmp("%s/rt1", dir));
    REQUIRE(t_run("%s verify %s/rt1", trex, dir) == 0, "verify: %s", t_last_err);

    /* A different seed gives a different store. */
    REQUIRE(t_run("%s gen rt -o %s/rt_seed --dims 45x37x29 --steps 3 --bits 12 --brick 16 "
                  "--ghost 2 --seed 2",
                  trex, dir) == 0,
            "gen seed: %s", t_last_err);
    CHECK(!same_tree(t_tmp("%s/rt1", dir), t_tmp("%s/rt_seed", dir)), "seed ignored");

    /* convert: export floats of the gen store and convert them back, with
     * 1 and 2 threads, ghost 1 and ghost 3. */
    char *list = strdup("");
    for (int t = 0; t < 3; t++) {
        REQUIRE(t_run("%s export %s/rt1 -t %d --type f32 -o %s/in%d.raw", trex, dir, t, dir, t) == 0,
                "export: %s", t_last_err);
        char *nl = t_fmt("%s %s/in%d.raw", list, dir, t);
        free(list);
        list = nl;
    }
    for (int th = 1; th <= 2; th++)
        REQUIRE(t_run("%s convert %s --dims 45,37,29 --type f32 --bits 16 --brick 12 --ghost 3 "
                      "--threads %d -o %s/cv%d",
                      trex, list, th, dir, th) == 0,
                "convert: %s", t_last_err);
    CHECK(same_tree(t_tmp("%s/cv1", dir), t_tmp("%s/cv2", dir)), "convert 1 vs 2 threads differ");
    check_ghosts(t_tmp("%s/cv1", dir));

    /* ghost 0 and a one-brick volume */
    REQUIRE(t_run("%s gen shell -o %s/g0 --dims 20 --steps 2 --brick 7 --ghost 0", trex, dir) == 0,
            "gen ghost 0: %s", t_last_err);
    check_ghosts(t_tmp("%s/g0", dir));
    REQUIRE(t_run("%s gen ramp -o %s/one --dims 1 --steps 1", trex, dir) == 0, "1x1x1: %s",
            t_last_err);
    check_ghosts(t_tmp("%s/one", dir));

    /* Stripes: round-robin over three directories, readable, verifiable. */
    for (int i = 0; i < 3; i++)
        mkdir(t_tmp("%s/disk%d", dir, i), 0777);
    REQUIRE(t_run("%s gen box -o %s/striped --dims 40 --steps 2 --brick 16 --stripes "
                  "%s/disk0,%s/disk1,%s/disk2",
                  trex, dir, dir, dir, dir) == 0,
            "striped gen: %s", t_last_err);
    {
        struct trex_store *s;
        struct trex_err e;
        REQUIRE(trex_store_open(t_tmp("%s/striped", dir), &s, &e) == 0, "%s", e.msg);
        const struct trex_geom *g = trex_store_geom(s);
        CHECK(g->nbricks == 27, "bricks %u", g->nbricks);
        for (uint32_t b = 0; b < g->nbricks; b++) {
            /* DIR/NAME.sK-TOKEN/: a stripe directory of this store's own */
            const char *want = t_tmp("/disk%u/striped.s%u-", b % 3, b % 3);
            const char *tail = t_tmp("/%08u.brick", b);
            const char *p = trex_store_brick_path(s, b);
            CHECK(strstr(p, want) != NULL && strlen(p) > strlen(tail) &&
                      !strcmp(p + strlen(p) - strlen(tail), tail),
                  "brick %u at %s, expected ...%s*%s", b, p, want, tail);
            CHECK(trex_store_brick_stripe(s, b) == b % 3, "stripe of %u", b);
        }
        for (int i = 0; i < 3; i++) {
            CHECK(t_count_entries(t_tmp("%s/disk%d", dir, i), "") == 1, "disk%d: one stripe",
                  i);
            char *sd = strdup(trex_store_brick_path(s, (uint32_t)i));
            REQUIRE(sd, "oom");
            *strrchr(sd, '/') = 0;
            CHECK(t_count_entries(sd, "") == 9, "disk%d holds 9 bricks", i);
            free(sd);
        }
        trex_store_close(s);
    }
    CHECK(t_run("%s verify %s/striped", trex, dir) == 0, "verify striped: %s", t_last_err);
    /* Replacing a striped store with --force keeps it consistent. */
    CHECK(t_run("%s gen ramp -o %s/striped --dims 40 --steps 2 --brick 16 --force --stripes "
                "%s/disk0,%s/disk1,%s/disk2",
                trex, dir, dir, dir, dir) == 0,
          "force striped: %s", t_last_err);
    CHECK(t_run("%s verify %s/striped", trex, dir) == 0, "verify replaced: %s", t_last_err);
    for (int i = 0; i < 3; i++) {
        CHECK(t_count_entries(t_tmp("%s/disk%d", dir, i), ".") == 0, "disk%d has leftovers", i);
        CHECK(t_count_entries(t_tmp("%s/disk%d", dir, i), "") == 1,
              "disk%d: the old store's stripe was not removed", i);
    }

    /* The writer API: an uncommitted writer leaves nothing behind, and a
     * commit with a missing payload is refused. */
    {
        struct trex_store_params p = {.dims = {10, 10, 10}, .brick = 4, .ghost = 1, .bits = 8,
                                      .steps = 2, .spacing = {1, 1, 1}};
        trex_qmap_init(&p.map, TREX_MAP_LINEAR, 8, 0, 1);
        struct trex_writer *w;
        struct trex_err e;
        const char *out = t_tmp("%s/api", dir);
        REQUIRE(trex_writer_create(out, &p, &w, &e) == 0, "%s", e.msg);
        const struct trex_geom *g = trex_writer_geom(w);
        unsigned char *buf = calloc(1, g->payload_bytes);
        CHECK(trex_writer_put(w, 0, 0, buf, 0, 0, &e) == 0, "put: %s", e.msg);
        CHECK(trex_writer_put(w, 2, 0, buf, 0, 0, &e) == -ERANGE, "put out of range");
        CHECK(trex_writer_commit(w, &e) < 0 && strstr(e.msg, "never written"), "partial commit");
        trex_writer_destroy(w);
        CHECK(!t_exists(out), "aborted store exists");
        CHECK(t_count_entries(dir, ".api") == 0, "aborted writer left a temporary");
        free(buf);
        trex_writer_destroy(NULL);
        trex_store_close(NULL);
    }
    free(list);
    t_cleanup();
    return t_done();
}
