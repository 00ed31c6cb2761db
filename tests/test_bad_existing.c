/* Bad input, existing outputs: a store in the way, --force: every failure is one line naming the file, exit 1
 * or 2, nothing left behind, inputs unchanged (tests/badinput.h). */
#include "badinput.h"

/* ---- 8. existing store ------------------------------------------------- */

static void test_existing(const char *good)
{
    char *st = P("ex"), *in = P("ok.raw");
    const char *gen = "gen ramp --dims 40 --steps 2 --brick 16";
    cp_tree(good, st);
    uint64_t sig = tree_sig(st);
    char *a = F("%s -o '%s'", gen, st);
    EXPECT_FAIL("gen onto a store", run(a), st, "already exists");
    CHECK(tree_sig(st) == sig, "gen onto a store: the old store changed");
    a = F("convert '%s' --dims 16,16,16 --type u8 -o '%s'", in, st);
    EXPECT_FAIL("convert onto a store", run(a), st, "already exists");
    CHECK(tree_sig(st) == sig, "convert onto a store: the old store changed");
    CHECK(t_count_entries(D, ".ex.") == 0, "convert onto a store: temporaries left");
    /* --force with a bad input: refused, the old store stays */
    a = F("convert '%s/short.raw' --dims 16,16,16 --type u8 --force -o '%s'", D, st);
    EXPECT_FAIL("convert --force with bad input", run(a), "short.raw", NULL);
    CHECK(tree_sig(st) == sig, "convert --force with bad input: the old store changed");
    /* --force: replaced, verifies, nothing else left */
    a = F("convert '%s' --dims 16,16,16 --type u8 --force -o '%s'", in, st);
    CHECK(run(a) == 0, "convert --force onto a store fails: %s", t_last_err);
    CHECK(tree_sig(st) != sig, "convert --force: the store was not replaced");
    a = F("verify '%s'", st);
    CHECK(run(a) == 0, "convert --force: verify fails: %s", t_last_err);
    a = F("info '%s'", st);
    {
        int rc = run(a);
        char *op = P("stdout.txt"), *o = read_text(op, NULL);
        CHECK(rc == 0 && o && strstr(o, "16 x 16 x 16 voxels"),
              "convert --force: info does not show the new store: %s", o ? o : "");
        free(o);
    }
    a = F("%s --force -o '%s'", gen, st);
    CHECK(run(a) == 0, "gen --force onto a store fails: %s", t_last_err);
    CHECK(tree_sig(st) == sig, "gen --force: not the same store as before (deterministic)");
    CHECK(t_count_entries(D, ".ex.") == 0, "--force: temporaries left");

    /* --force onto something that is not a store */
    char *nd = P("notastore"), *precious = P("notastore/thesis.tex");
    mkdir(nd, 0755);
    REQUIRE(t_write_file(precious, "precious\n", 9) == 0, "write");
    a = F("%s --force -o '%s'", gen, nd);
    EXPECT_FAIL("gen --force onto a non-store", run(a), precious, "not a trex store");
    a = F("convert '%s' --dims 16,16,16 --type u8 --force -o '%s'", in, nd);
    EXPECT_FAIL("convert --force onto a non-store", run(a), precious, "not a trex store");
    {
        size_t n;
        char *b = read_text(precious, &n);
        CHECK(b && n == 9 && !memcmp(b, "precious\n", 9) && t_count_entries(nd, "") == 1,
              "--force onto a non-store: the unrelated file did not survive as it was");
        free(b);
    }
    CHECK(t_count_entries(D, ".notastore.") == 0, "--force onto a non-store: temporaries");
    /* ... and onto a regular file */
    a = F("%s --force -o '%s'", gen, precious);
    EXPECT_FAIL("gen --force onto a regular file", run(a), precious, NULL);
    {
        size_t n;
        char *b = read_text(precious, &n);
        CHECK(b && n == 9 && !memcmp(b, "precious\n", 9) && t_count_entries(nd, "") == 1,
              "--force onto a regular file: touched it or left something");
        free(b);
    }
    t_rm_rf(st);
}

int main(int argc, char **argv)
{
    char *good = bad_setup(argc, argv, "bad_existing", 1);
    test_existing(good);
    return bad_done("test_bad_existing");
}
