/* No silent failures, and messages that tell the truth: write errors on
 * standard output, JSON from file names that are not UTF-8, overflowing
 * arguments reported as what they are, empty paths refused up front, one
 * stripe directory given twice, a failed `play -o DIR` leaving no empty
 * DIR, the verdict under --fps pacing, and --ring capped at the series.
 * (Full-disk messages of every output are in test_bad_full.)
 *
 * usage: test_messages PATH-TO-TREX */
#include "harness.h"

#include <cjson/cJSON.h>

static const char *trex, *T;

static int run(const char *fmt, const char *a, const char *b)
{
    char *args = t_fmt(fmt, a, b);
    int rc = t_run("timeout 60 %s %s", trex, args);
    free(args);
    return rc;
}

/* well-formed UTF-8 (RFC 3629) */
static int utf8_ok(const unsigned char *s, size_t n)
{
    for (size_t i = 0; i < n;) {
        unsigned char c = s[i];
        size_t k = c < 0x80 ? 1 : c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3
                 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
        if (!k || i + k > n)
            return 0;
        for (size_t j = 1; j < k; j++)
            if ((s[i + j] & 0xc0) != 0x80)
                return 0;
        if ((c == 0xe0 && s[i + 1] < 0xa0) || (c == 0xed && s[i + 1] > 0x9f) ||
            (c == 0xf0 && s[i + 1] < 0x90) || (c == 0xf4 && s[i + 1] > 0x8f))
            return 0;
        i += k;
    }
    return 1;
}

static char *out_txt(void)
{
    return (char *)t_keep(t_read_file(t_tmp("%s/stdout.txt", T), NULL));
}

static void one_line_has(const char *label, int rc, int want_rc, const char *want)
{
    const char *nl = strchr(t_last_err, '\n');
    CHECK(rc == want_rc && nl && !nl[1] && strstr(t_last_err, want),
          "%s: exit %d (want %d), want one line with '%s': %s", label, rc, want_rc, want,
          t_last_err);
}

int main(int argc, char **argv)
{
    if (argc < 2)
        return fprintf(stderr, "usage: test_messages TREX\n"), 2;
    trex = argv[1];
    T = t_tmpdir("messages");
    const char *s = t_tmp("%s/s", T);
    REQUIRE(run("gen box -o %s --dims 24 --steps 4 --brick 8%s", s, "") == 0, "gen: %s",
            t_last_err);

    /* standard output that cannot be written */
    static const char *outs[] = {"info %s --json", "info %s", "verify %s", "--version",
                                 "iobench %s --runs 1 --json",
                                 "accuracy %s -t 0 --size 8x8 --runs 1 --json",
                                 "play %s --size 8x8"};
    for (size_t i = 0; i < sizeof outs / sizeof *outs; i++) {
        char *cmd = t_fmt(outs[i], s);
        int rc = t_run("%s %s > /dev/full", trex, cmd);
        CHECK(rc == 1 && strstr(t_last_err, "standard output: write failed: No space left on device"),
              "'%s > /dev/full': exit %d: %s", cmd, rc, t_last_err);
        rc = t_run("%s %s >&-", trex, cmd);
        CHECK(rc == 1 && strstr(t_last_err, "standard output: write failed: Bad file descriptor"),
              "'%s >&-': exit %d: %s", cmd, rc, t_last_err);
        free(cmd);
    }

    /* file names that are not UTF-8 give valid JSON */
    const char *bad = t_tmp("%s/in\xff\xfe-\xc3\x28.raw", T), *bd = t_tmp("%s/d\xe9", T);
    REQUIRE(t_write_file(bad, "\x01\x02\x03\x04\x05\x06\x07\x08", 8) == 0, "write");
    REQUIRE(mkdir(bd, 0777) == 0, "mkdir");
    CHECK(t_run("%s convert '%s' --dims 2,2,2 --type u8 --stripes '%s' -o %s/u", trex, bad, bd, T) ==
              0,
          "convert from a non-UTF-8 name: %s", t_last_err);
    CHECK(t_run("%s info %s/u --json", trex, T) == 0, "info: %s", t_last_err);
    {
        char *o = out_txt();
        cJSON *j = o ? cJSON_Parse(o) : NULL;
        CHECK(o && utf8_ok((const unsigned char *)o, strlen(o)) && j &&
                  strstr(o, "\\ufffd") != NULL,
              "info --json of non-UTF-8 names is not valid UTF-8 JSON: %s", o ? o : "");
        cJSON_Delete(j);
    }
    CHECK(t_run("%s accuracy '%s/u' -t 0 --size 8x8 --runs 1 --json", trex, T) == 0,
          "accuracy: %s", t_last_err);

    /* arguments that overflow are named for what they are */
    const char *raw = t_tmp("%s/h.raw", T);
    REQUIRE(t_write_file(raw, "0123456789", 10) == 0, "write");
    one_line_has("--header-bytes 2^64-1",
                 t_run("%s convert %s --dims 2,2,2 --type u8 --header-bytes 18446744073709551615 "
                       "-o %s/hb",
                       trex, raw, T),
                 1, "--header-bytes 18446744073709551615 is more than the whole file (10 bytes)");
    one_line_has("--eye 1e308", run("render %s -t 0 --size 8x8 --eye 1e308,0,0 -o %s/x.png", s, T),
                 1, "the eye at 1e+308,0,0 is too far out");
    one_line_has("--fov 1e-300", run("render %s -t 0 --size 8x8 --fov 1e-300 -o %s/x.png", s, T),
                 1, "--fov: expected degrees in [0.0001, 180)");
    one_line_has("--up 0,0,0", run("render %s -t 0 --size 8x8 --up 0,0,0 -o %s/x.png", s, T), 1,
                 "'up' 0,0,0 is not a direction");
    CHECK(run("render %s -t 0 --size 8x8 --up 1e308,1e308,0 -o %s/x.png", s, T) == 0,
          "--up 1e308,1e308,0 is a direction, not parallel to the view: %s", t_last_err);

    /* empty paths: refused before any work */
    static const char *empty[] = {
        "gen box -o '' --dims 8%s", "convert %s --dims 2,2,2 --type u8 -o ''",
        "render %s -t 0 -o ''", "export %s -t 0 -o ''", "play %s -o '' -q",
        "play %s --report '' -q", "play %s --trace '' -q", "play %s --y4m '' -q",
        "accuracy %s -t 0 --plot ''"};
    for (size_t i = 0; i < sizeof empty / sizeof *empty; i++) {
        const char *arg = i == 0 ? "" : i == 1 ? raw : s;
        char *cmd = t_fmt(empty[i], arg);
        int rc = t_run("%s %s", trex, cmd);
        CHECK((rc == 1 || rc == 2) && strstr(t_last_err, "expected a path, got ''"),
              "'%s': exit %d: %s", cmd, rc, t_last_err);
        free(cmd);
    }

    /* one stripe directory twice, under two spellings */
    mkdir(t_tmp("%s/D", T), 0777);
    one_line_has("--stripes D,D/.",
                 t_run("%s gen box -o %s/tw --dims 8 --stripes %s/D,%s/D/.", trex, T, T, T), 1,
                 "stripe directory given twice");

    /* a failed play -o DIR leaves no DIR it made */
    CHECK(run("play %s --size 8x8 -q -o %s/newdir --y4m /nonexistent/v.y4m", s, T) == 1 &&
              !t_exists(t_tmp("%s/newdir", T)),
          "a failed play left its new -o directory: %s", t_last_err);

    /* the verdict under --fps pacing */
    CHECK(run("play %s --size 8x8 --fps 20 --loop 2 --report %s/r.json", s, T) == 0, "%s",
          t_last_err);
    {
        char *o = out_txt(), *r = (char *)t_keep(t_read_file(t_tmp("%s/r.json", T), NULL));
        CHECK(o && strstr(o, "bottleneck: paced: playback runs at the requested 20 frames/s") &&
                  strstr(o, "without pacing"),
              "paced verdict: %s", o ? o : "");
        CHECK(r && strstr(r, "\"paced\": true"), "report: not paced");
    }
    CHECK(run("play %s --size 8x8 --report %s/r.json -q", s, T) == 0, "%s", t_last_err);
    {
        char *r = (char *)t_keep(t_read_file(t_tmp("%s/r.json", T), NULL));
        CHECK(r && strstr(r, "\"paced\": false"), "report: paced without --fps");
    }

    /* --ring capped at the series, said once */
    CHECK(run("play %s --size 8x8 --ring 64 --report %s/r.json -q", s, T) == 0, "%s", t_last_err);
    {
        char *r = (char *)t_keep(t_read_file(t_tmp("%s/r.json", T), NULL));
        const char *w = strstr(t_last_err, "--ring 64 capped at 3: playback has only 4");
        CHECK(w && !strstr(w + 1, "--ring 64 capped") && r && strstr(r, "\"ring_steps\": 3,"),
              "ring cap: %s", t_last_err);
    }
    t_cleanup();
    return t_done();
}
