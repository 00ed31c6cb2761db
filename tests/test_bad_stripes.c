/* Bad input, stripes: unwritable and missing stripe directories: every failure is one line naming the file, exit 1
 * or 2, nothing left behind, inputs unchanged (tests/badinput.h). */
#include "badinput.h"

/* ---- 5. and 6. unwritable and full destinations ------------------------ */

static void test_stripes(void)
{
    char *nonexist = P("no/such/dir"), *afile = P("afile"), *okdir = P("okdir");
    REQUIRE(t_write_file(afile, "unrelated\n", 10) == 0, "write");
    mkdir(okdir, 0755);
    char *in = P("ok.raw"); /* from bad_setup */
    const char *gen = "gen ramp --dims 40 --steps 2 --brick 16";
    struct {
        const char *label, *stripes, *name;
    } sc[] = {
        {"stripe does not exist", nonexist, nonexist},
        {"stripe is a regular file", afile, afile},
        {"second stripe does not exist", F("%s,%s", okdir, nonexist), nonexist},
        {"second stripe is a regular file", F("%s,%s", okdir, afile), afile},
    };
    for (size_t i = 0; i < sizeof sc / sizeof sc[0]; i++) {
        for (int k = 0; k < 2; k++) {
            char *a = k ? F("convert '%s' --dims 16,16,16 --type u8 --brick 8 -o '%s/w1' "
                                "--stripes '%s'",
                                in, D, sc[i].stripes)
                        : F("%s -o '%s/w1' --stripes '%s'", gen, D, sc[i].stripes);
            char *l = F("%s (%s)", sc[i].label, k ? "convert" : "gen");
            EXPECT_FAIL(l, run(a), sc[i].name, NULL);
            EXPECT_CLEAN(l, D, "w1");
            CHECK(t_count_entries(okdir, "") == 0, "%s: left something in %s", l, okdir);
        }
    }
    CHECK(!t_exists(nonexist) && !t_exists(P("no")), "a missing stripe dir was created");
    {
        size_t n;
        char *b = read_text(afile, &n);
        CHECK(b && n == 10 && !memcmp(b, "unrelated\n", 10), "%s was changed", afile);
        free(b);
    }
    /* output store itself in a missing directory / under a regular file */
    EXPECT_FAIL("output under a missing dir", run(F("%s -o '%s/w1'", gen, nonexist)),
                F("%s/w1", nonexist), NULL);
    EXPECT_FAIL("output under a regular file", run(F("%s -o '%s/w1'", gen, afile)),
                F("%s/w1", afile), NULL);
    CHECK(!t_exists(P("no")), "output under a missing dir: created it");

    /* read-only file system */
    if (have_ro) {
        char *a = F("%s -o '%s/w1' --stripes '%s'", gen, D, mnt_ro);
        EXPECT_FAIL("stripe on a read-only fs (gen)", run(a), mnt_ro, "Read-only");
        EXPECT_CLEAN("stripe on a read-only fs (gen)", D, "w1");
        a = F("convert '%s' --dims 16,16,16 --type u8 --brick 8 -o '%s/w1' --stripes '%s,%s'",
                  in, D, okdir, mnt_ro);
        EXPECT_FAIL("second stripe on a read-only fs (convert)", run(a), mnt_ro, "Read-only");
        EXPECT_CLEAN("second stripe on a read-only fs (convert)", D, "w1");
        CHECK(t_count_entries(okdir, "") == 0, "read-only stripe: left something in %s",
              okdir);
        a = F("%s -o '%s/w1'", gen, mnt_ro);
        /* named by its temporary directory, which is what could not be made */
        EXPECT_FAIL_NAMES("store on a read-only fs", run(a), F("%s/.w1.tmp-", mnt_ro),
                          "Read-only");
        CHECK(t_count_entries(mnt_ro, "") == 0, "read-only fs is not empty");
    } else {
        fprintf(stderr, "SKIP: read-only tmpfs sub-cases (mount not permitted)\n");
    }
}

int main(int argc, char **argv)
{
    bad_setup(argc, argv, "bad_stripes", 0);
    test_stripes();
    return bad_done("test_bad_stripes");
}
