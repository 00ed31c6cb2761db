/* Bad input, damaged stores: manifests, indexes, brick files: every failure is one line naming the file, exit 1
 * or 2, nothing left behind, inputs unchanged (tests/badinput.h). */
#include "badinput.h"

/* ---- 3. and 4. damaged stores ------------------------------------------ */

/* info, verify and export on the damaged copy `c` must each fail naming
 * `file`; the copy must not change; export must leave nothing. */
static void damaged(const char *label, const char *c, const char *file, const char *what)
{
    uint64_t before = tree_sig(c);
    char *exp = P("exp");
    t_rm_rf(exp);
    mkdir(exp, 0755);
    const char *cmd[3] = {"info", "verify", "export"};
    for (int k = 0; k < 3; k++) {
        char *a = k < 2 ? F("%s '%s'", cmd[k], c)
                        : F("export '%s' -t 0 -o '%s/out.nrrd'", c, exp);
        char *l = F("%s: trex %s", label, cmd[k]);
        EXPECT_FAIL(l, run(a), file, what);
    }
    CHECK(t_count_entries(exp, "") == 0, "%s: export left a file behind", label);
    CHECK(tree_sig(c) == before, "%s: reading the store changed it", label);
}

static void test_stores(const char *good)
{
    char *c = P("c"), *man = P("c/manifest"), *idx = P("c/index"),
         *brk = P("c/s0/00000005.brick");
    size_t ml = 0, il = 0;
    char *mtext = read_text(F("%s/manifest", good), &ml);
    REQUIRE(mtext && ml > 100, "cannot read the manifest of %s", good);
    char *itext = read_text(F("%s/index", good), &il);
    REQUIRE(itext && il > 64 + 32 * 10, "cannot read the index of %s", good);
    struct stat bst;
    REQUIRE(stat(F("%s/s0/00000005.brick", good), &bst) == 0, "no brick 5 in %s", good);

    /* manifest */
    cp_tree(good, c);
    unlink(man);
    damaged("manifest missing", c, man, NULL);
    cp_tree(good, c);
    REQUIRE(truncate(man, (off_t)(ml / 2)) == 0, "truncate");
    damaged("manifest cut in the middle", c, man, NULL);
    cp_tree(good, c);
    {
        /* cut at a line boundary, near the end */
        size_t k = ml - 1;
        while (k > 0 && mtext[k - 1] != '\n')
            k--;
        REQUIRE(k > 0 && truncate(man, (off_t)k) == 0, "truncate");
        damaged("manifest cut at a line end", c, man, NULL);
    }
    cp_tree(good, c);
    REQUIRE(truncate(man, 0) == 0, "truncate");
    damaged("manifest empty", c, man, NULL);
    cp_tree(good, c);
    flip_byte(man, 0); /* "trex-store" -> garbage */
    damaged("manifest bad first line", c, man, NULL);
    /* a byte changed so the key no longer parses */
    cp_tree(good, c);
    {
        const char *k = strstr(mtext, "\ndims ");
        REQUIRE(k, "no dims line");
        flip_byte(man, (off_t)(k - mtext + 2));
        damaged("manifest key corrupted", c, man, NULL);
    }
    /* a byte changed so it still parses but says something else: the map
     * range, a digit of the store id, the spacing */
    static const char *const keys[] = {"\nmap linear ", "\nstore-id ", "\nspacing "};
    for (int i = 0; i < 3; i++) {
        cp_tree(good, c);
        const char *k = strstr(mtext, keys[i]);
        REQUIRE(k, "no '%s' line", keys[i] + 1);
        size_t off = (size_t)(k - mtext) + strlen(keys[i]);
        unsigned char ch = (unsigned char)mtext[off];
        int fd = open(man, O_RDWR);
        REQUIRE(fd >= 0, "open");
        unsigned char nc = ch == '1' ? '2' : ch == 'f' ? 'e' : '1';
        REQUIRE(pwrite(fd, &nc, 1, (off_t)off) == 1, "pwrite");
        close(fd);
        char *l = F("manifest value changed (%s)", keys[i] + 1);
        damaged(l, c, man, NULL);
    }

    /* index */
    cp_tree(good, c);
    unlink(idx);
    damaged("index missing", c, idx, NULL);
    cp_tree(good, c);
    REQUIRE(truncate(idx, (off_t)(il / 2)) == 0, "truncate");
    damaged("index truncated", c, idx, "truncated");
    cp_tree(good, c);
    REQUIRE(truncate(idx, 10) == 0, "truncate");
    damaged("index truncated into its header", c, idx, "truncated");
    cp_tree(good, c);
    REQUIRE(truncate(idx, (off_t)il - 1) == 0, "truncate");
    damaged("index one byte short", c, idx, "truncated");
    cp_tree(good, c);
    {
        int fd = open(idx, O_WRONLY | O_APPEND);
        REQUIRE(fd >= 0 && write(fd, "x", 1) == 1, "append");
        close(fd);
    }
    damaged("index one byte long", c, idx, "long");
    /* one byte of each field of a record: checksum, qmin, qmax, nan, inf,
     * flags, reserved; the index checksum must catch every one */
    static const int fields[] = {0, 8, 12, 16, 20, 24, 28};
    for (int i = 0; i < 7; i++) {
        cp_tree(good, c);
        flip_byte(idx, 64 + 32 * 7 + fields[i]);
        char *l = F("index record byte %d flipped", fields[i]);
        damaged(l, c, idx, "checksum");
    }
    cp_tree(good, c);
    flip_byte(idx, 60); /* the checksum itself */
    damaged("index checksum flipped", c, idx, "checksum");
    cp_tree(good, c);
    flip_byte(idx, 2); /* magic */
    damaged("index magic flipped", c, idx, NULL);

    /* brick file header, size, presence */
    static const off_t hdr_offs[] = {0, 13, 17, 30, 44, 50, 2000, 4095};
    for (size_t i = 0; i < sizeof hdr_offs / sizeof hdr_offs[0]; i++) {
        cp_tree(good, c);
        flip_byte(brk, hdr_offs[i]);
        char *l = F("brick header byte %lld flipped", (long long)hdr_offs[i]);
        damaged(l, c, brk, NULL);
    }
    cp_tree(good, c);
    REQUIRE(truncate(brk, 100) == 0, "truncate");
    damaged("brick file truncated to 100 bytes", c, brk, "truncated");
    cp_tree(good, c);
    REQUIRE(truncate(brk, 0) == 0, "truncate");
    damaged("brick file empty", c, brk, "truncated");
    cp_tree(good, c);
    REQUIRE(truncate(brk, bst.st_size - 1) == 0, "truncate");
    damaged("brick file one byte short", c, brk, "truncated");
    cp_tree(good, c);
    REQUIRE(truncate(brk, bst.st_size + 4096) == 0, "truncate");
    damaged("brick file too long", c, brk, "long");
    cp_tree(good, c);
    unlink(brk);
    damaged("brick file missing", c, brk, NULL);
    /* a brick file of another store in its place */
    cp_tree(good, c);
    {
        /* same geometry, different content: shell instead of ramp */
        char *other = P("other"), *a = F("gen shell --dims 40 --steps 2 --brick 16 -o '%s'", other);
        REQUIRE(run(a) == 0, "gen other: %s", t_last_err);
        REQUIRE(t_run("cp '%s/s0/00000005.brick' '%s'", other, brk) == 0, "cp");
        damaged("brick file of another store", c, brk, "another store");
        t_rm_rf(other);
    }

    /* 4. a payload corrupted after conversion */
    cp_tree(good, c);
    flip_byte(brk, 4096 + 10);
    {
        char *a = F("verify '%s'", c);
        int rc = run(a);
        CHECK(rc == 1, "payload flipped: verify exit %d (want 1): %s", rc, t_last_err);
        CHECK(strstr(t_last_err, "step 0 brick 5") && strstr(t_last_err, brk),
              "payload flipped: verify does not name step 0 brick 5 and %s: %s", brk,
              t_last_err);
        int mism = 0;
        for (const char *q = t_last_err; (q = strstr(q, "checksum mismatch")); q++)
            mism++;
        CHECK(mism == 1, "payload flipped: %d payloads reported bad (want 1): %s", mism,
              t_last_err);
        CHECK(strstr(t_last_err, "1 of 54 payloads are bad"),
              "payload flipped: no summary '1 of 54 payloads are bad': %s", t_last_err);
        CHECK(count_lines(t_last_err) == 2, "payload flipped: verify printed %d lines: %s",
              count_lines(t_last_err), t_last_err);
        /* export of step 0 meets it; step 1 and the other bricks are fine */
        char *exp = P("exp");
        t_rm_rf(exp);
        mkdir(exp, 0755);
        a = F("export '%s' -t 0 -o '%s/o.raw'", c, exp);
        EXPECT_FAIL("payload flipped: export step 0", run(a), brk, "step 0 brick 5");
        CHECK(t_count_entries(exp, "") == 0, "payload flipped: export left a file behind");
        a = F("export '%s' -t 0 --box 32,16,0,40,32,16 -o '%s/o.raw'", c, exp);
        EXPECT_FAIL("payload flipped: export box", run(a), brk, "step 0 brick 5");
        CHECK(t_count_entries(exp, "") == 0, "payload flipped: export left a file behind");
        a = F("export '%s' -t 1 -o '%s/o.raw'", c, exp);
        CHECK(run(a) == 0, "payload flipped: export of step 1 fails: %s", t_last_err);
        struct stat st;
        CHECK(stat(F("%s/o.raw", exp), &st) == 0 && st.st_size == 40 * 40 * 40,
              "payload flipped: export of step 1 has the wrong size");
        a = F("export '%s' -t 0 --box 0,0,0,32,40,40 -o '%s/o2.raw'", c, exp);
        CHECK(run(a) == 0, "payload flipped: export of step 0 away from brick 5 fails: %s",
              t_last_err);
        a = F("info '%s'", c);
        CHECK(run(a) == 0, "payload flipped: info fails: %s", t_last_err);
        t_rm_rf(exp);
    }
    /* the last byte of the last payload of the last brick (18^3 = 5832
     * bytes of payload in a slot of 8192) */
    cp_tree(good, c);
    {
        flip_byte(P("c/s0/00000026.brick"), 4096 + 8192 + 5831);
        char *a = F("verify '%s'", c);
        int rc = run(a);
        CHECK(rc == 1 && strstr(t_last_err, "step 1 brick 26"),
              "last payload flipped: verify exit %d: %s", rc, t_last_err);
    }
    t_rm_rf(c);
    free(mtext);
    free(itext);
}

int main(int argc, char **argv)
{
    char *good = bad_setup(argc, argv, "bad_store", 1);
    test_stores(good);
    return bad_done("test_bad_store");
}
