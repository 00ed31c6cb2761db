/* Bad input, raw input: short, long, wrong types and dimensions: every failure is one line naming the file, exit 1
 * or 2, nothing left behind, inputs unchanged (tests/badinput.h). */
#include "badinput.h"

/* ---- 1. raw input ------------------------------------------------------ */

static void test_raw(void)
{
    char *shortf = P("short.raw"), *longf = P("long.raw"), *okf = P("ok.raw");
    write_bytes(shortf, 16 * 16 * 16 - 1, 1);
    write_bytes(longf, 16 * 16 * 16 + 1, 2);
    write_bytes(okf, 16 * 16 * 16, 3);
    uint64_t s1 = file_sig(shortf), s2 = file_sig(longf);
    char *a;

    a = F("convert '%s' --dims 16,16,16 --type u8 -o '%s/r1'", shortf, D);
    EXPECT_FAIL("raw short", run(a), shortf, "truncated");
    EXPECT_CLEAN("raw short", D, "r1");
    /* short by a whole plane, 16-bit */
    a = F("convert '%s' --dims 16,16,8 --type u16 -o '%s/r1'", shortf, D);
    EXPECT_FAIL("raw short u16", run(a), shortf, "bytes");
    EXPECT_CLEAN("raw short u16", D, "r1");
    a = F("convert '%s' --dims 16,16,16 --type u8 -o '%s/r1'", longf, D);
    EXPECT_FAIL("raw long", run(a), longf, "bytes");
    EXPECT_CLEAN("raw long", D, "r1");
    /* a bad file after a good one is still named */
    a = F("convert '%s' '%s' --dims 16,16,16 --type u8 -o '%s/r1'", okf, longf, D);
    EXPECT_FAIL("raw second long", run(a), longf, "bytes");
    EXPECT_CLEAN("raw second long", D, "r1");
    a = F("convert '%s' --header-bytes 2 --dims 16,16,16 --type u8 -o '%s/r1'", okf, D);
    EXPECT_FAIL("raw header-bytes", run(a), okf, "header");
    EXPECT_CLEAN("raw header-bytes", D, "r1");
    a = F("convert '%s/nonexistent.raw' --dims 16,16,16 --type u8 -o '%s/r1'", D, D);
    EXPECT_FAIL("raw missing", run(a), "nonexistent.raw", NULL);
    EXPECT_CLEAN("raw missing", D, "r1");

    /* Overflow: must be refused by arithmetic, not by a failing malloc, so
     * run it with a small address-space limit and insist on the message.
     * Sanitizer builds cannot start under such a limit; their allocator
     * aborts on absurd sizes instead, which fails the exit-status check. */
    const char *ulim = "ulimit -v 262144; ";
    if (!starts_under_limit(262144ul << 10)) {
        fprintf(stderr, "note: trex does not start under 'ulimit -v' (sanitizer build?); "
                        "overflow cases run without the limit\n");
        ulim = "";
    }
    static const char *const ovf[] = {
        "--dims 4294967295,4294967295,4294967295 --type f64",
        "--dims 4294967295x4294967295x4294967295 --type u8",
        "--dims 4294967295,4294967295,2 --type f64",
        "--dims 1048576,1048576,1048576 --type f64", /* 2^63: fits; size mismatch */
        "--dims 4294967295,4294967295,1 --type u8",  /* fits; size mismatch */
    };
    for (size_t i = 0; i < sizeof ovf / sizeof ovf[0]; i++) {
        char *l = F("raw dims %s", ovf[i]);
        int rc = t_run("%s%s'%s' convert '%s' %s -o '%s/r1'", ulim, tmo, trex, okf,
                       ovf[i], D);
        EXPECT_FAIL(l, rc, okf, i < 3 ? "overflow" : "bytes");
        CHECK(!strstr(t_last_err, "memory"), "%s: ran out of memory: %s", l, t_last_err);
        EXPECT_CLEAN(l, D, "r1");
    }
    /* gen with absurd dims: named after the store it would write */
    EXPECT_FAIL("gen huge dims",
                t_run("%s%s'%s' gen box --dims 4294967295 -o '%s/r1'", ulim, tmo,
                      trex, D),
                "r1", NULL);
    EXPECT_CLEAN("gen huge dims", D, "r1");

    CHECK(file_sig(shortf) == s1 && file_sig(longf) == s2, "raw inputs were modified");
}

int main(int argc, char **argv)
{
    bad_setup(argc, argv, "bad_raw", 0);
    test_raw();
    return bad_done("test_bad_raw");
}
