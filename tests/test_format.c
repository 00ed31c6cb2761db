/* Manifest, index and brick header: round trips and rejection of damage;
 * the payload checksum against libxxhash. */
#include "harness.h"
#include "format.h"

#include <math.h>
#include <xxhash.h>

/* trex_hash (an AVX2 build of XXH3 where the CPU has it) must give
 * libxxhash's value for every length XXH3 treats differently (0, 1-3,
 * 4-8, 9-16, 17-128, 129-240, stripes of 64, blocks of 1024) and any
 * alignment, or stores written before would fail their checksums. */
static void check_hash(void)
{
    size_t big = (4u << 20) + 4095;
    unsigned char *buf = malloc(big + 64);
    REQUIRE(buf, "out of memory");
    uint64_t x = 0x9e3779b97f4a7c15ull;
    for (size_t i = 0; i < big + 64; i++) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        buf[i] = (unsigned char)x;
    }
    int bad = 0;
    for (size_t n = 0; n <= 2100 && bad < 5; n++)
        for (size_t a = 0; a < 64; a += 13)
            if (trex_hash(buf + a, n) != XXH3_64bits(buf + a, n)) {
                CHECK(0, "trex_hash of %zu bytes at +%zu differs from XXH3_64bits", n, a);
                bad++;
            }
    size_t sizes[] = {4096, 65536, 2197000, 2199552, big};
    for (size_t i = 0; i < sizeof sizes / sizeof *sizes; i++)
        CHECK(trex_hash(buf + 3, sizes[i]) == XXH3_64bits(buf + 3, sizes[i]),
              "trex_hash of %zu bytes differs", sizes[i]);
    CHECK(trex_hash(NULL, 0) == XXH3_64bits(NULL, 0), "empty input");
    free(buf);
}

static void make_manifest(struct trex_manifest *m)
{
    memset(m, 0, sizeof *m);
    uint32_t dims[3] = {37, 21, 1}, brick[3] = {16, 16, 1};
    REQUIRE(trex_geom_init(&m->geom, dims, brick, 2, 12, NULL) == 0, "geom");
    m->version = 1;
    m->steps = 3;
    m->spacing[0] = 0.1;
    m->spacing[1] = 1.0 / 3;
    m->spacing[2] = 7;
    m->origin[0] = -1e-300;
    /* a rotation by 90 degrees about z, then z flipped */
    const double d[9] = {0, -1, 0, 1, 0, 0, 0, 0, -1};
    memcpy(m->direction, d, sizeof d);
    /* per-step times (one unknown) and uneven levels */
    m->times = malloc(3 * sizeof *m->times);
    m->times[0] = 0.5;
    m->times[1] = NAN;
    m->times[2] = 1e9;
    strcpy(m->time_units, "hours since 1990-01-01 00:00");
    m->levels = malloc(3 * sizeof *m->levels);
    m->levels[0] = 0;
    m->levels[1] = 7.5;
    m->levels[2] = 1000;
    m->nlevels = 3;
    REQUIRE(trex_qmap_init(&m->map, TREX_MAP_LOG, 12, 1e-30, 1e30) == 0, "map");
    m->store_id = 0x0123456789abcdefull;
    m->nstripes = 2;
    m->stripe[0] = strdup("s0");
    m->stripe[1] = strdup("/mnt/disk two/x.s1");
    strcpy(m->source, "unit test");
    m->nan = 5;
    m->nonpos = UINT64_MAX;
}

int main(void)
{
    /* geometry */
    struct trex_geom g;
    uint32_t d1[3] = {1, 1, 1}, b1[3] = {1, 1, 1};
    CHECK(trex_geom_init(&g, d1, b1, 1, 8, NULL) == 0 && g.nbricks == 1 && g.sdims[0] == 3 &&
              g.payload_bytes == 27 && g.slot_bytes == 4096,
          "1x1x1");
    uint32_t d2[3] = {100, 1, 1}, b2[3] = {32, 1, 1};
    CHECK(trex_geom_init(&g, d2, b2, 1, 16, NULL) == 0 && g.nb[0] == 4 && g.nbricks == 4,
          "Nx1x1");
    uint32_t lo[3], hi[3];
    trex_geom_brick_box(&g, 3, lo, hi);
    CHECK(lo[0] == 96 && hi[0] == 100, "last brick box %u..%u", lo[0], hi[0]);
    uint32_t big[3] = {TREX_MAX_DIM + 1, 1, 1}, bb[3] = {1, 1, 1};
    struct trex_err e;
    CHECK(trex_geom_init(&g, big, bb, 1, 8, &e) == -EINVAL, "dim limit");
    uint32_t many[3] = {1u << 20, 1u << 20, 1u << 20}, one[3] = {1, 1, 1};
    CHECK(trex_geom_init(&g, many, one, 1, 8, &e) == -EOVERFLOW, "too many bricks");
    uint32_t bz[3] = {10, 10, 10}, b0[3] = {0, 1, 1};
    CHECK(trex_geom_init(&g, bz, b0, 1, 8, &e) == -EINVAL, "brick 0");
    CHECK(trex_geom_init(&g, bz, one, 17, 8, &e) == -EINVAL, "ghost 17");

    /* manifest round trip */
    struct trex_manifest m, p;
    make_manifest(&m);
    char *text;
    REQUIRE(trex_manifest_format(&m, &text) == 0, "format");
    int r = trex_manifest_parse(text, strlen(text), "manifest", &p, &e);
    CHECK(r == 0, "parse: %s", e.msg);
    if (r == 0) {
        CHECK(!memcmp(&p.geom, &m.geom, sizeof p.geom), "geom");
        CHECK(p.steps == 3 && p.spacing[1] == m.spacing[1] && p.origin[0] == m.origin[0],
              "numbers round-trip exactly");
        CHECK(!memcmp(p.direction, m.direction, sizeof p.direction), "direction");
        CHECK(p.times && p.times[0] == 0.5 && isnan(p.times[1]) && p.times[2] == 1e9 &&
                  !strcmp(p.time_units, m.time_units),
              "times and their units");
        CHECK(p.nlevels == 3 && p.levels[1] == 7.5 && p.levels[2] == 1000, "levels");
        CHECK(p.map.kind == TREX_MAP_LOG && p.map.lo == 1e-30 && p.map.hi == 1e30, "map");
        CHECK(p.store_id == m.store_id, "id");
        CHECK(p.nstripes == 2 && !strcmp(p.stripe[1], "/mnt/disk two/x.s1"), "stripe with space");
        CHECK(!strcmp(p.source, "unit test") && p.nan == 5 && p.nonpos == UINT64_MAX, "counts");
        trex_manifest_free(&p);
    }
    /* Every truncation of the manifest fails cleanly (no final newline or
     * a missing key), and the message names the file. */
    size_t len = strlen(text);
    for (size_t n = 0; n < len; n++) {
        char *cut = malloc(n ? n : 1);
        memcpy(cut, text, n);
        r = trex_manifest_parse(cut, n, "M", &p, &e);
        CHECK(r < 0, "truncation at %zu accepted", n);
        if (r < 0)
            CHECK(!strncmp(e.msg, "M: ", 3), "message names the file: %s", e.msg);
        else
            trex_manifest_free(&p);
        free(cut);
    }
    /* Damaged values. */
    const char *bad[] = {
        "trex-store 2\n",
        "trex-store 1\ndims 0 1 1\n",
        "trex-store 1\ndims 1 1\n",
        "trex-store 1\ndims -1 1 1\n",
        "trex-store 1\ndims 99999999999999999999 1 1\n",
        "trex-store 1\nbogus 1\n",
        "trex-store 1\nbits 8\nbits 8\n",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        r = trex_manifest_parse(bad[i], strlen(bad[i]), "M", &p, &e);
        CHECK(r < 0, "bad manifest %zu accepted", i);
        if (r == 0)
            trex_manifest_free(&p);
    }
    /* Replace one field at a time with nonsense. */
    const char *subs[][2] = {
        {"bits 12", "bits 10"},   {"ghost 2", "ghost 99"},  {"map log", "map cubic"},
        {"steps 3", "steps 0"},   {"stripes 2", "stripes 3"}, {"spacing 0.1", "spacing -0.1"},
        {"store-id 0123456789abcdef", "store-id 0123"}, {"brick 16 16 1", "brick 16 16 2"},
        /* a sheared, a scaled and a short direction matrix */
        {"direction 0 -1 0 1 0 0 0 0 -1", "direction 0 -1 0 1 0.5 0 0 0 -1"},
        {"direction 0 -1 0 1 0 0 0 0 -1", "direction 0 -1 0 1 0 0 0 0 -2"},
        {"direction 0 -1 0 1 0 0 0 0 -1", "direction 0 -1 0 1 0 0 0 0"},
        {"times 3 0.5", "times 2 0.5"},         /* not one per step */
        {"levels 3 0 7.5 1000", "levels 3 0 7.5 7.5"}, /* not monotonic */
        {"levels 3 0 7.5 1000", "levels 3 0 7.5 x"},
    };
    for (size_t i = 0; i < sizeof subs / sizeof subs[0]; i++) {
        char *s = strstr(text, subs[i][0]);
        REQUIRE(s, "'%s' not in manifest", subs[i][0]);
        char *mod = t_fmt("%.*s%s%s", (int)(s - text), text, subs[i][1], s + strlen(subs[i][0]));
        r = trex_manifest_parse(mod, strlen(mod), "M", &p, &e);
        CHECK(r < 0, "'%s' accepted", subs[i][1]);
        if (r == 0)
            trex_manifest_free(&p);
        free(mod);
    }
    free(text);

    /* index round trip and damage */
    uint32_t steps = 3, nb = m.geom.nbricks;
    size_t isz = trex_index_size(steps, nb);
    CHECK(isz == 64 + 32 * steps * nb, "index size");
    CHECK(trex_index_size(UINT32_MAX, UINT32_MAX) == 0 || sizeof(size_t) > 8, "overflow -> 0");
    struct trex_brick_rec *recs = calloc(steps * nb, sizeof *recs), *back = calloc(steps * nb, sizeof *back);
    for (uint32_t i = 0; i < steps * nb; i++)
        recs[i] = (struct trex_brick_rec){.checksum = 0x1111111111111111ull * i, .qmin = i,
                                          .qmax = i + 7, .nan = i * 3, .inf = 1,
                                          .flags = TREX_REC_WRITTEN};
    unsigned char *ib = malloc(isz);
    trex_index_format(ib, steps, nb, recs);
    CHECK(trex_index_parse(ib, isz, "I", steps, nb, back, &e) == 0, "index parse: %s", e.msg);
    CHECK(!memcmp(recs, back, steps * nb * sizeof *recs), "index round trip");
    CHECK(trex_index_parse(ib, isz - 1, "I", steps, nb, back, &e) < 0, "short index");
    CHECK(trex_index_parse(ib, isz, "I", steps + 1, nb, back, &e) < 0, "wrong counts");
    for (size_t off = 0; off < isz; off += 7) {
        ib[off] ^= 0x10;
        r = trex_index_parse(ib, isz, "I", steps, nb, back, &e);
        CHECK(r < 0, "flipped byte %zu accepted", off);
        CHECK(r >= 0 || !strncmp(e.msg, "I: ", 3), "message: %s", e.msg);
        ib[off] ^= 0x10;
    }

    /* brick header */
    unsigned char hb[4096];
    struct trex_brick_hdr h = {.store_id = 42, .brick = 7, .steps = 3, .sdims = {5, 6, 7},
                               .vbytes = 2, .payload_bytes = 420, .slot_bytes = 4096},
                          h2;
    trex_brick_hdr_format(hb, &h);
    CHECK(trex_brick_hdr_parse(hb, "B", &h2, &e) == 0 && !memcmp(&h, &h2, sizeof h), "hdr");
    for (size_t off = 0; off < 4096; off += 97) {
        hb[off] ^= 1;
        CHECK(trex_brick_hdr_parse(hb, "B", &h2, &e) < 0, "hdr flip %zu accepted", off);
        hb[off] ^= 1;
    }
    free(recs);
    free(back);
    free(ib);
    trex_manifest_free(&m);
    check_hash();
    return t_done();
}
