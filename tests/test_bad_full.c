/* Bad input, full destinations: a full disk while writing, playing, exporting: every failure is one line naming the file, exit 1
 * or 2, nothing left behind, inputs unchanged (tests/badinput.h). */
#include "badinput.h"

/* ---- 6. full destinations --------------------------------------------- */


static void test_full(void)
{
    if (!have_full) {
        fprintf(stderr, "SKIP: full-disk sub-cases (mount not permitted)\n");
        return;
    }
    const char *F = mnt_full;
    REQUIRE(fs_untouched(F), "fresh tmpfs %s is not empty", F);
    /* gen: 66^3 bytes x 8 steps > 2 MiB */
    /* the file that cannot be allocated is a brick file in the store's
     * temporary directory: ".g.tmp-PID/s0/N.brick" */
    EXPECT_FAIL_NAMES("full disk (gen)",
                      run(F("gen ramp --dims 64 --steps 8 --threads 2 -o '%s/g'", F)),
                      F("%s/.g.tmp-", F), "No space left on device");
    EXPECT_CLEAN("full disk (gen)", F, "g");
    CHECK(fs_untouched(F), "full disk (gen): the tmpfs is not empty afterwards");

    /* convert: 4 steps of 64^3 f32 into 16-bit codes, > 2 MiB */
    char *ins[4];
    for (int i = 0; i < 4; i++) {
        ins[i] = F("%s/full%d.raw", D, i);
        write_f32_volume(ins[i], 64, 10 + i);
    }
    uint64_t sig0 = file_sig(ins[0]);
    char *list = F("'%s' '%s' '%s' '%s'", ins[0], ins[1], ins[2], ins[3]);
    EXPECT_FAIL_NAMES(
        "full disk (convert)",
        run(F("convert %s --dims 64,64,64 --type f32 --bits 16 -o '%s/c'", list, F)),
        F("%s/.c.tmp-", F), "No space left on device");
    EXPECT_CLEAN("full disk (convert)", F, "c");
    CHECK(fs_untouched(F), "full disk (convert): the tmpfs is not empty afterwards");
    /* the store elsewhere, a stripe on the full fs */
    EXPECT_FAIL_NAMES("full stripe (convert)",
                      run(F("convert %s --dims 64,64,64 --type f32 --bits 16 --brick 32 "
                                "-o '%s/fc' --stripes '%s'",
                                list, D, F)),
                      F("%s/.fc.s0-", F), "No space left on device");
    EXPECT_CLEAN("full stripe (convert)", D, "fc");
    CHECK(fs_untouched(F), "full stripe (convert): the tmpfs is not empty afterwards");
    CHECK(file_sig(ins[0]) == sig0, "full disk: input was modified");

    /* The brick file fits, but the index or the manifest written at commit
     * does not: one brick of 16^3 bytes (a 4 KiB slot) per step, steps
     * chosen from the free space (tmpfs counts whole pages). */
    struct statvfs sv;
    long pg = sysconf(_SC_PAGESIZE);
    if (statvfs(F, &sv) == 0 && pg == 4096 && sv.f_frsize == 4096) {
        uint64_t freeb = (uint64_t)sv.f_bavail * sv.f_frsize;
        int did_index = 0, did_manifest = 0;
        for (uint64_t S = freeb / 4096 - 1; S > 16 && !(did_index && did_manifest); S--) {
            uint64_t brick = 4096 * (S + 1), idx = (64 + 32 * S + 4095) / 4096 * 4096;
            if (brick > freeb)
                continue;
            uint64_t rest = freeb - brick;
            const char *which = NULL;
            if (rest < idx && !did_index)
                which = "index", did_index = 1;
            else if (rest == idx && !did_manifest)
                which = "manifest", did_manifest = 1;
            else if (rest > idx)
                break;
            if (!which)
                continue;
            char *l = F("full disk at commit (%s)", which);
            EXPECT_FAIL(l,
                        run(F("gen box --dims 16 --brick 16 --ghost 0 --steps %llu -o "
                                  "'%s/b'",
                                  (unsigned long long)S, F)),
                        which, "No space left on device");
            CHECK(strstr(t_last_err, F("%s/.b.tmp-", F)),
                  "%s: the file is not the store's %s: %s", l, which, t_last_err);
            EXPECT_CLEAN(l, F, "b");
            CHECK(fs_untouched(F), "%s: the tmpfs is not empty afterwards", l);
        }
        CHECK(did_index, "full disk at commit: no step count makes the index not fit");
        if (!did_manifest)
            fprintf(stderr, "note: no step count leaves exactly the index's space; "
                            "manifest-at-commit sub-case not run\n");
    } else {
        fprintf(stderr, "SKIP: commit-time full-disk sub-cases (page size is not 4 KiB)\n");
    }
    for (int i = 0; i < 4; i++) {
        unlink(ins[i]);
    }

    /* play's outputs on a full disk (filled first, so that the first write
     * fails, however small): each names its file and says why */
    char *ps = P("fullplay");
    REQUIRE(run(F("gen shell -o '%s' --dims 24 --steps 2 --brick 8", ps)) == 0, "gen: %s",
            t_last_err);
    static const char *outs[][2] = {
        {"play PNG frames", "-o '%s/frames'"}, {"play y4m", "--y4m '%s/v.y4m'"},
        {"play trace", "--trace '%s/t.json'"}, {"play report", "--report '%s/r.json'"}};
    static const char *named[] = {"frames/frame_000000.png", "v.y4m", "t.json", "r.json"};
    for (int i = 0; i < 4; i++) {
        char *label = F("full disk (%s)", outs[i][0]), *opt = F(outs[i][1], F);
        EXPECT_FAIL_NAMES(label,
                          t_run("dd if=/dev/zero of='%s/fill' bs=64k 2>/dev/null; %s'%s' play "
                                "'%s' --size 16x16 -q %s",
                                F, tmo, trex, ps, opt),
                          F("%s/%s", F, named[i]), "No space left on device");
        unlink(F("%s/fill", F));
        t_rm_rf(F("%s/frames", F));
        CHECK(fs_untouched(F), "%s: the tmpfs is not empty afterwards", label);
    }
    t_rm_rf(ps);
}

int main(int argc, char **argv)
{
    bad_setup(argc, argv, "bad_full", 0);
    test_full();
    return bad_done("test_bad_full");
}
