/* Codes above a store's bit depth.  A 12-bit store keeps 16-bit words, so
 * a payload can hold codes up to 65535 with a valid checksum.  `verify`
 * must report them (step, brick, count); every other command reads them
 * as the largest code (saturation), never past a table: a store of codes
 * 65535 renders, plays and exports exactly as one of codes 4095.
 *
 * usage: test_codes PATH-TO-TREX */
#include "harness.h"
#include "trex_io.h"

static const char *trex, *T;

/* A 12-bit store NAME of dims^3 voxels, one brick, two steps, every stored
 * word `code` except (when `spot`) one interior voxel at half that. */
static void make(const char *name, uint16_t code, int spot)
{
    struct trex_store_params p = {.dims = {12, 10, 9}, .brick = 16, .ghost = 1, .bits = 12,
                                  .steps = 2, .spacing = {1, 1, 1}};
    REQUIRE(trex_qmap_init(&p.map, TREX_MAP_LINEAR, 12, 0, 1) == 0, "qmap");
    struct trex_writer *w;
    struct trex_err e;
    REQUIRE(trex_writer_create(t_tmp("%s/%s", T, name), &p, &w, &e) == 0, "%s", e.msg);
    const struct trex_geom *g = trex_writer_geom(w);
    size_t n = g->payload_bytes / 2;
    uint16_t *v = malloc(g->payload_bytes);
    REQUIRE(v, "oom");
    for (size_t i = 0; i < n; i++)
        v[i] = code;
    if (spot)
        v[n / 2] = code / 2;
    for (uint32_t t = 0; t < 2; t++)
        for (uint32_t b = 0; b < g->nbricks; b++)
            REQUIRE(trex_writer_put(w, t, b, v, 0, 0, &e) == 0, "%s", e.msg);
    REQUIRE(trex_writer_commit(w, &e) == 0, "%s", e.msg);
    trex_writer_destroy(w);
    free(v);
}

static int same_file(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    char *x = t_read_file(a, &na), *y = t_read_file(b, &nb);
    int same = x && y && na == nb && !memcmp(x, y, na);
    free(x);
    free(y);
    return same;
}

int main(int argc, char **argv)
{
    if (argc < 2)
        return fprintf(stderr, "usage: test_codes TREX\n"), 2;
    trex = argv[1];
    T = t_tmpdir("codes");
    make("hi", 65535, 0);  /* every code past the top */
    make("top", 4095, 0);  /* the same, saturated by hand */
    make("mix", 40000, 1); /* past the top but one voxel */

    /* verify names them */
    CHECK(t_run("%s verify %s/hi", trex, T) == 1 &&
              strstr(t_last_err, "step 0 brick 0") && strstr(t_last_err, "step 1 brick 0") &&
              strstr(t_last_err, "codes above 4095, the largest a 12-bit store holds"),
          "verify of codes above the bit depth: %s", t_last_err);
    CHECK(t_run("%s verify %s/top", trex, T) == 0, "verify of a good store: %s", t_last_err);
    CHECK(t_run("%s verify %s/mix", trex, T) == 1 && strstr(t_last_err, "codes above 4095"),
          "verify, all but one code: %s", t_last_err);
    CHECK(t_run("%s info %s/hi", trex, T) == 0, "info: %s", t_last_err);

    /* export: saturated in every type (f32 used to read past its table) */
    for (int i = 0; i < 2; i++) {
        const char *type = i ? "f32" : "u16";
        CHECK(t_run("%s export %s/hi -t 1 --type %s -o %s/hi.raw", trex, T, type, T) == 0 &&
                  t_run("%s export %s/top -t 1 --type %s -o %s/top.raw", trex, T, type, T) == 0,
              "export %s: %s", type, t_last_err);
        CHECK(same_file(t_tmp("%s/hi.raw", T), t_tmp("%s/top.raw", T)),
              "export --type %s of codes past the top differs from the top code", type);
        unlink(t_tmp("%s/hi.raw", T));
        unlink(t_tmp("%s/top.raw", T));
    }

    /* render and play: the same picture as the saturated store, in every
     * renderer path (the whole brick used to be skipped as transparent) */
    static const char *modes[] = {"", "--shade", "--preintegrate", "--no-simd", "--simd avx2",
                                  "--no-skip"};
    for (size_t i = 0; i < sizeof modes / sizeof *modes; i++) {
        CHECK(t_run("%s render %s/hi -t 1 --size 40x32 %s -o %s/hi.png", trex, T, modes[i], T) ==
                      0 &&
                  t_run("%s render %s/top -t 1 --size 40x32 %s -o %s/top.png", trex, T, modes[i],
                        T) == 0,
              "render %s: %s", modes[i], t_last_err);
        CHECK(same_file(t_tmp("%s/hi.png", T), t_tmp("%s/top.png", T)),
              "render %s of codes past the top differs from the top code", modes[i]);
    }
    /* --simd: each loop (or the best the CPU has, said) the same picture;
     * another name refused in one line */
    CHECK(t_run("%s render %s/hi -t 1 --size 40x32 -o %s/auto.png", trex, T, T) == 0, "render: %s",
          t_last_err);
    static const char *loops[] = {"auto", "avx512", "avx2", "scalar"};
    for (size_t i = 0; i < sizeof loops / sizeof *loops; i++) {
        CHECK(t_run("%s render %s/hi -t 1 --size 40x32 --simd %s -o %s/simd.png", trex, T, loops[i],
                    T) == 0,
              "--simd %s: %s", loops[i], t_last_err);
        CHECK(same_file(t_tmp("%s/auto.png", T), t_tmp("%s/simd.png", T)),
              "--simd %s gives another picture", loops[i]);
    }
    CHECK(t_run("%s render %s/hi -t 1 --size 40x32 --simd sse2 -o %s/simd.png", trex, T, T) == 1 &&
              strstr(t_last_err, "--simd: expected auto, avx512, avx2 or scalar, got 'sse2'") &&
              strchr(t_last_err, '\n') == t_last_err + strlen(t_last_err) - 1,
          "--simd sse2: %s", t_last_err);
    CHECK(t_run("%s render %s/top -t 1 --size 40x32 --tf /dev/null -o %s/x.png", trex, T, T) != 0,
          "a FIFO-like transfer function was accepted");
    CHECK(t_run("%s play %s/hi --size 40x32 -o %s/phi -q", trex, T, T) == 0 &&
              t_run("%s play %s/top --size 40x32 -o %s/ptop -q", trex, T, T) == 0,
          "play: %s", t_last_err);
    CHECK(same_file(t_tmp("%s/phi/frame_000001.png", T), t_tmp("%s/ptop/frame_000001.png", T)),
          "play of codes past the top differs from the top code");
    CHECK(t_run("%s render %s/mix -t 0 --size 40x32 --shade -o %s/mix.png", trex, T, T) == 0,
          "render of mixed codes: %s", t_last_err);
    CHECK(t_run("%s accuracy %s/hi -t 0 --size 24x20 --runs 1", trex, T) == 0,
          "accuracy: %s", t_last_err);
    t_cleanup();
    return t_done();
}
