/* Bad input, export: bad arguments and outputs that appear whole: every failure is one line naming the file, exit 1
 * or 2, nothing left behind, inputs unchanged (tests/badinput.h). */
#include "badinput.h"

/* ---- 9. export --------------------------------------------------------- */

static void test_export(const char *good)
{
    char *s12 = P("s12"), *exp = P("exp9");
    char *a = F("gen ramp --dims 24 --steps 2 --bits 12 -o '%s'", s12);
    REQUIRE(run(a) == 0, "gen 12-bit: %s", t_last_err);
    t_rm_rf(exp);
    mkdir(exp, 0755);
    struct {
        const char *label, *store, *args, *name, *what;
        int loose; /* an option, not a file, is at fault */
    } ec[] = {
        {"export step out of range", good, "-t 2", good, "step 2", 0},
        {"export step far out of range", good, "-t 4294967295", good, "step", 0},
        {"export step not a number", good, "-t two", "'two'", "-t", 1},
        {"export box too few", good, "-t 0 --box 0,0,0,1,1", "--box", NULL, 0},
        {"export box empty", good, "-t 0 --box 0,0,0,0,1,1", "--box", NULL, 0},
        {"export box outside", good, "-t 0 --box 0,0,0,41,40,40", "--box", NULL, 0},
        {"export box reversed", good, "-t 0 --box 5,5,5,1,1,1", "--box", NULL, 0},
        {"export box garbage", good, "-t 0 --box a,b,c,d,e,f", "--box", NULL, 0},
        {"export box negative", good, "-t 0 --box -1,0,0,1,1,1", "--box", NULL, 0},
        {"export u8 from 12 bits", s12, "-t 0 --type u8", "--type u8", "12-bit", 1},
        {"export bad type", good, "-t 0 --type f16", "--type", "'f16'", 1},
        {"export store missing", "NOSTORE", "-t 0", "NOSTORE", NULL, 0},
    };
    for (size_t i = 0; i < sizeof ec / sizeof ec[0]; i++) {
        for (int k = 0; k < 2; k++) {
            const char *sfx = k ? "nrrd" : "raw";
            const char *store = strcmp(ec[i].store, "NOSTORE") ? ec[i].store : P("nostore");
            a = F("export '%s' %s -o '%s/out.%s'", store, ec[i].args, exp, sfx);
            char *l = F("%s (.%s)", ec[i].label, sfx);
            const char *name = strcmp(ec[i].name, "NOSTORE") ? ec[i].name : store;
            expect_fail(__LINE__, !ec[i].loose, l, run(a), name, ec[i].what);
            CHECK(t_count_entries(exp, "") == 0, "%s: left a file behind", l);
        }
    }
    /* output in a directory that does not exist */
    char *nod = F("%s/nodir/out.raw", D);
    a = F("export '%s' -t 0 -o '%s'", good, nod);
    EXPECT_FAIL("export into a missing dir", run(a), nod, NULL);
    CHECK(!t_exists(P("nodir")), "export into a missing dir: created it");
    /* an existing output is not replaced without --force */
    char *exist = F("%s/exists.raw", exp);
    REQUIRE(t_write_file(exist, "old", 3) == 0, "write");
    a = F("export '%s' -t 0 -o '%s'", good, exist);
    EXPECT_FAIL("export onto an existing file", run(a), exist, "already exists");
    {
        size_t n;
        char *b = read_text(exist, &n);
        CHECK(b && n == 3 && !memcmp(b, "old", 3) && t_count_entries(exp, "") == 1,
              "export onto an existing file: touched it or left a temporary");
        free(b);
    }
    /* output on a full file system */
    if (have_full) {
        char *fo = F("%s/big.raw", mnt_full);
        a = F("export '%s' -t 0 --type f32 -o '%s'", P("bigexp"), fo);
        char *g = F("gen ramp --dims 96 --steps 1 -o '%s/bigexp'", D);
        REQUIRE(run(g) == 0, "gen bigexp: %s", t_last_err);
        EXPECT_FAIL("export onto a full fs", run(a), fo, "No space left on device");
        CHECK(fs_untouched(mnt_full), "export onto a full fs: left a partial file");
    }
    /* sanity: the same exports work with good arguments */
    a = F("export '%s' -t 1 --box 1,2,3,20,21,22 --type f32 -o '%s/good.nrrd'", s12, exp);
    CHECK(run(a) == 0, "good export fails: %s", t_last_err);
    t_rm_rf(s12);
    t_rm_rf(exp);
}

int main(int argc, char **argv)
{
    char *good = bad_setup(argc, argv, "bad_export", 1);
    test_export(good);
    return bad_done("test_bad_export");
}
