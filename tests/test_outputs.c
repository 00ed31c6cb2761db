/* Outputs that never lose a user's data: what `--force` may replace, the
 * commit's atomic switch, newcomers during a run, two writers at once, a
 * kill at every step of the commit, outside stripes, and a replacement
 * that cannot remove the old store.  Every case compares listings of the
 * directories involved (names, types, sizes, contents) before and after.
 *
 * The commit's steps are reached with the writer's test hook
 * TREX_TEST_STOP_AT=STEP (the process stops itself with SIGSTOP there).
 *
 * usage: test_outputs PATH-TO-TREX */
#include "harness.h"

#include <signal.h>

static const char *trex;
static const char *T; /* where the outputs go: the test's directory's w/ */

static char **kept;
static size_t nkept;
static char *keep(char *p)
{
    kept = realloc(kept, (nkept + 1) * sizeof *kept);
    REQUIRE(kept, "out of memory");
    return kept[nkept++] = p;
}
#define F(...) keep(t_fmt(__VA_ARGS__))
static char *L(const char *dir) { return keep(t_tree_list(dir)); }

static int run(const char *args) { return t_run("timeout 60 '%s' %s", trex, args); }

/* gen KIND -o T/NAME, small, with optional extra options */
static const char *gen_args(const char *kind, const char *name, const char *extra)
{
    return F("gen %s -o '%s/%s' --dims 24 --steps 2 --brick 8 %s", kind, T, name,
             extra ? extra : "");
}
static int gen(const char *kind, const char *name, const char *extra)
{
    return run(gen_args(kind, name, extra));
}

/* The store id in NAME's manifest, or "" */
static const char *sid(const char *name)
{
    char *m = t_read_file(F("%s/%s/manifest", T, name), NULL);
    const char *s = m ? strstr(m, "store-id ") : NULL;
    char *out = F("%.16s", s ? s + 9 : "");
    free(m);
    return out;
}

static int verifies(const char *name) { return run(F("verify '%s/%s'", T, name)) == 0; }

/* Entries of dir whose names start with ".NAME." (temporaries) */
static int temps(const char *dir, const char *name)
{
    return t_count_entries(dir, F(".%s.", name));
}

static char *argv_buf[64];
static char *const *gen_argv(const char *kind, const char *name, const char *extra)
{
    char *s = F("%s %s", trex, gen_args(kind, name, extra));
    int n = 0;
    for (char *tok = strtok(s, " "); tok && n < 63; tok = strtok(NULL, " ")) {
        size_t l = strlen(tok);
        if (l >= 2 && tok[0] == '\'' && tok[l - 1] == '\'') {
            tok[l - 1] = 0;
            tok++;
        }
        argv_buf[n++] = tok;
    }
    argv_buf[n] = NULL;
    return argv_buf;
}

/* Starts gen stopped at a commit step; returns its pid once it has stopped
 * there (0 if it exited first, its status in *st). */
static pid_t start_stopped(const char *step, const char *kind, const char *name,
                           const char *extra, const char *errfile, int *st)
{
    pid_t pid = t_spawn(gen_argv(kind, name, extra), F("TREX_TEST_STOP_AT=%s", step), errfile);
    double t0 = t_now();
    for (;;) {
        pid_t w = waitpid(pid, st, WUNTRACED);
        if (w == pid && WIFSTOPPED(*st))
            return pid;
        if (w == pid)
            return 0;
        REQUIRE(t_now() - t0 < 60, "gen did not reach %s", step);
    }
}

static int finish(pid_t pid)
{
    int st;
    kill(pid, SIGCONT);
    REQUIRE(waitpid(pid, &st, 0) == pid, "waitpid");
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

static char *slurp(const char *path)
{
    char *s = t_read_file(path, NULL);
    return keep(s ? s : strdup(""));
}

/* ---- 1. what --force may replace --------------------------------------- */

static void foreign_case(const char *label, const char *name, const char *stripes,
                         const char *foreign_rel, int as_dir)
{
    REQUIRE(gen("box", name, stripes) == 0, "%s: gen: %s", label, t_last_err);
    const char *sd = NULL; /* the first stripe directory of the store */
    if (stripes) {
        char *m = slurp(F("%s/%s/manifest", T, name));
        char *s = strstr(m, "stripe 0 ");
        REQUIRE(s, "no stripe line");
        sd = F("%.*s", (int)strcspn(s + 9, "\n"), s + 9);
    }
    const char *fp = !strncmp(foreign_rel, "STRIPE/", 7) ? F("%s/%s", sd, foreign_rel + 7)
                                                         : F("%s/%s/%s", T, name, foreign_rel);
    if (as_dir < 0) {
        REQUIRE(symlink("/etc/hostname", fp) == 0, "symlink");
    } else if (as_dir) {
        REQUIRE(mkdir(fp, 0777) == 0, "mkdir %s", fp);
        REQUIRE(t_write_file(F("%s/keep.txt", fp), "mine\n", 5) == 0, "write");
    } else {
        REQUIRE(t_write_file(fp, "mine\n", 5) == 0, "write %s", fp);
    }
    const char *before = L(T);
    for (int force = 0; force < 2; force++) {
        int rc = gen("ramp", name, F("%s %s", stripes ? stripes : "", force ? "--force" : ""));
        CHECK(rc == 1, "%s (force %d): exit %d, want 1", label, force, rc);
        CHECK(strstr(t_last_err, fp) && strstr(t_last_err, "not written by trex"),
              "%s (force %d): the message does not name %s: %s", label, force, fp, t_last_err);
        CHECK(!strcmp(L(T), before), "%s (force %d): something changed:\n%s\n---\n%s", label,
              force, before, L(T));
    }
}

static void test_foreign(void)
{
    for (int i = 0; i < 2; i++)
        mkdir(F("%s/d%d", T, i), 0777);
    REQUIRE(!strchr(T, ' '), "the test directory has a space"); /* gen_argv splits */
    const char *st2 = F("--stripes %s/d0,%s/d1", T, T);
    foreign_case("a file in the store", "f1", NULL, "notes.txt", 0);
    foreign_case("a file in its stripe", "f2", NULL, "s0/notes.txt", 0);
    foreign_case("a directory in its stripe", "f3", NULL, "s0/mine", 1);
    foreign_case("a directory in the store", "f4", NULL, "mine", 1);
    foreign_case("a file in an outside stripe", "f5", st2, "STRIPE/notes.txt", 0);
    foreign_case("a symbolic link in the store", "f7", NULL, "link", -1);
    foreign_case("a brick file number the store does not have", "f6", NULL,
                 "s0/00000099.brick", 0);

    /* a directory with no manifest, and one whose manifest is not trex's */
    mkdir(F("%s/notstore", T), 0777);
    t_write_file(F("%s/notstore/data.bin", T), "x", 1);
    mkdir(F("%s/badman", T), 0777);
    t_write_file(F("%s/badman/manifest", T), "hello\n", 6);
    t_write_file(F("%s/badman/index", T), "x", 1);
    const char *before = L(T);
    CHECK(gen("box", "notstore", "--force") == 1 && strstr(t_last_err, "not a trex store"),
          "--force onto a directory without a manifest: %s", t_last_err);
    CHECK(gen("box", "badman", "--force") == 1 && strstr(t_last_err, "not a trex store"),
          "--force onto a directory with a foreign manifest: %s", t_last_err);
    CHECK(!strcmp(L(T), before), "a refused --force changed something");

    /* an empty directory may be replaced with --force, not without */
    mkdir(F("%s/empty", T), 0777);
    CHECK(gen("box", "empty", NULL) == 1 && strstr(t_last_err, "already exists"),
          "an empty directory without --force: %s", t_last_err);
    CHECK(gen("box", "empty", "--force") == 0 && verifies("empty"),
          "--force onto an empty directory: %s", t_last_err);

    /* a leftover-like name that holds a user's file: only trex's names go */
    mkdir(F("%s/.lo.tmp-999999999", T), 0777);
    t_write_file(F("%s/.lo.tmp-999999999/mine.txt", T), "mine\n", 5);
    t_write_file(F("%s/.lo.tmp-999999999/index", T), "x", 1);
    CHECK(gen("box", "lo", NULL) == 0, "gen next to a fake leftover: %s", t_last_err);
    CHECK(t_exists(F("%s/.lo.tmp-999999999/mine.txt", T)),
          "cleaning a leftover removed a file trex did not write");
}

/* ---- outside stripes replaced ------------------------------------------ */

static void test_stripes_replaced(void)
{
    const char *d = F("%s/sr", T);
    mkdir(d, 0777);
    for (int i = 0; i < 3; i++)
        mkdir(F("%s/D%d", d, i), 0777);
    t_write_file(F("%s/D0/user.txt", d), "mine\n", 5);
    mkdir(F("%s/D1/x.s1", d), 0777); /* a user's directory with a stripe-like name */
    t_write_file(F("%s/D1/x.s1/a", d), "mine\n", 5);
    const char *two = F("--stripes %s/D0,%s/D1", d, d);
    REQUIRE(run(F("gen box -o %s/x --dims 24 --steps 2 --brick 8 %s", d, two)) == 0, "%s",
            t_last_err);
    CHECK(t_count_entries(F("%s/D0", d), "x.s0-") == 1, "no stripe x.s0-* in D0");
    /* replaced onto the same stripes: one stripe directory per disk */
    CHECK(run(F("gen ramp -o %s/x --dims 24 --steps 2 --brick 8 %s --force", d, two)) == 0,
          "%s", t_last_err);
    CHECK(t_count_entries(F("%s/D0", d), "x.s0-") == 1 &&
              t_count_entries(F("%s/D1", d), "x.s1-") == 1,
          "the old stripes were left beside the new ones");
    /* replaced onto other stripes: the old ones go, the disks' other files stay */
    CHECK(run(F("gen ramp -o %s/x --dims 24 --steps 2 --brick 8 --stripes %s/D2 --force", d,
                d)) == 0,
          "%s", t_last_err);
    CHECK(t_count_entries(F("%s/D0", d), "x.") == 0 && t_count_entries(F("%s/D1", d), "x.s1-") == 0,
          "replacing onto other stripes orphaned the old ones");
    CHECK(t_exists(F("%s/D0/user.txt", d)) && t_exists(F("%s/D1/x.s1/a", d)),
          "a user's file in a stripe disk was removed");
    /* and back inside the store */
    CHECK(run(F("gen box -o %s/x --dims 24 --steps 2 --brick 8 --force", d)) == 0, "%s",
          t_last_err);
    CHECK(t_count_entries(F("%s/D2", d), "") == 0, "the outside stripe was left: %s",
          L(F("%s/D2", d)));
    CHECK(run(F("verify %s/x", d)) == 0, "%s", t_last_err);
}

/* ---- newcomers during the run, two writers at once ---------------------- */

static void test_newcomers(void)
{
    int st;
    const char *err = F("%s/err.txt", T);
    /* a user's directory appears during the run, without and with --force */
    for (int force = 0; force < 2; force++) {
        const char *name = force ? "nc1" : "nc0";
        pid_t pid = start_stopped("commit", "box", name, force ? "--force" : NULL, err, &st);
        REQUIRE(pid, "gen exited before its commit: %s", slurp(err));
        REQUIRE(mkdir(F("%s/%s", T, name), 0777) == 0, "mkdir");
        t_write_file(F("%s/%s/mine.txt", T, name), "mine\n", 5);
        const char *before = L(F("%s/%s", T, name));
        int rc = finish(pid);
        const char *msg = slurp(err);
        CHECK(rc == 1, "newcomer (force %d): exit %d: %s", force, rc, msg);
        CHECK(strstr(msg, name) && (force ? strstr(msg, "not a trex store") != NULL
                                          : strstr(msg, "appeared") != NULL),
              "newcomer (force %d): message: %s", force, msg);
        CHECK(!strcmp(L(F("%s/%s", T, name)), before), "newcomer (force %d): it was touched",
              force);
        CHECK(temps(T, name) == 0, "newcomer (force %d): temporaries left", force);
    }
    /* another writer's store appears during a forced run: replaced, whole */
    pid_t pid = start_stopped("commit", "box", "nc2", "--force", err, &st);
    REQUIRE(pid, "gen exited before its commit: %s", slurp(err));
    REQUIRE(gen("ramp", "nc2", NULL) == 0, "%s", t_last_err);
    const char *other = sid("nc2");
    CHECK(finish(pid) == 0, "forced run over a newcomer store: %s", slurp(err));
    CHECK(strcmp(sid("nc2"), other) && verifies("nc2"), "the newcomer was not replaced");
    CHECK(temps(T, "nc2") == 0, "temporaries left");

    /* two writers, no --force: exactly one wins, at the commit point and at random */
    for (int hooked = 1; hooked >= 0; hooked--) {
        const char *name = hooked ? "two1" : "two0";
        const char *e2 = F("%s/err2.txt", T);
        pid_t a, b;
        if (hooked) {
            a = start_stopped("commit", "box", name, NULL, err, &st);
            b = start_stopped("commit", "ramp", name, NULL, e2, &st);
            REQUIRE(a && b, "writers did not reach the commit");
        } else {
            a = t_spawn(gen_argv("box", name, NULL), NULL, err);
            b = t_spawn(gen_argv("ramp", name, NULL), NULL, e2);
        }
        int ra = finish(a), rb = finish(b);
        CHECK((ra == 0) + (rb == 0) == 1, "two writers (hooked %d): exits %d and %d: %s %s",
              hooked, ra, rb, slurp(err), slurp(e2));
        CHECK(verifies(name), "two writers: the winner's store does not verify");
        CHECK(temps(T, name) == 0, "two writers: temporaries left");
    }
}

/* ---- a kill at each step of the commit --------------------------------- */

static void test_kill_steps(void)
{
    static const char *steps[] = {"commit", "stripes", "switch", "done"};
    const char *d = F("%s/ks", T);
    mkdir(d, 0777);
    mkdir(F("%s/A", d), 0777);
    mkdir(F("%s/B", d), 0777);
    const char *stripes = F("--stripes %s/A,%s/B", d, d);
    const char *err = F("%s/err.txt", T);
    for (int i = 0; i < 4; i++) {
        for (int fresh = 0; fresh < 2; fresh++) {
            const char *name = F("ks/k%d%d", i, fresh);
            const char *base = F("k%d%d", i, fresh);
            if (!fresh)
                REQUIRE(gen("box", name, stripes) == 0, "%s", t_last_err);
            const char *old = fresh ? "" : sid(name);
            int st;
            pid_t pid = start_stopped(steps[i], "ramp", name,
                                      F("%s%s", stripes, fresh ? "" : " --force"), err, &st);
            REQUIRE(pid, "gen did not reach %s: %s", steps[i], slurp(err));
            int after = i >= 2; /* the new store is in place from "switch" on */
            for (int killed = 0; killed < 2; killed++) {
                if (killed) {
                    kill(pid, SIGKILL);
                    waitpid(pid, &st, 0);
                }
                if (after || !fresh) {
                    CHECK(verifies(name), "%s at %s (fresh %d, killed %d): the path does not "
                                          "hold a whole store: %s",
                          name, steps[i], fresh, killed, t_last_err);
                    CHECK(!strcmp(sid(name), old) == !after,
                          "%s at %s: the path holds the %s store", name, steps[i],
                          after ? "old" : "new");
                } else {
                    CHECK(!t_exists(F("%s/%s", T, name)), "%s at %s: a store appeared early",
                          name, steps[i]);
                }
            }
            /* the next run on the path cleans the killed run's leftovers */
            CHECK(gen("box", name, F("%s --force", stripes)) == 0, "next run: %s", t_last_err);
            CHECK(temps(d, base) == 0 && temps(F("%s/A", d), base) == 0 &&
                      temps(F("%s/B", d), base) == 0,
                  "%s at %s: leftovers not cleaned:\n%s", name, steps[i], L(d));
            CHECK(t_count_entries(F("%s/A", d), F("%s.s0-", base)) == 1 &&
                      t_count_entries(F("%s/B", d), F("%s.s1-", base)) == 1,
                  "%s at %s: stripes of a dead run left:\n%s", name, steps[i], L(d));
        }
    }
}

/* ---- a --force that cannot remove the old store ------------------------ */

static void test_unremovable(void)
{
    REQUIRE(gen("box", "ro", NULL) == 0, "%s", t_last_err);
    const char *s0 = F("%s/ro/s0", T);
    if (t_run("chattr +i '%s'", s0) != 0) {
        fprintf(stderr, "note: chattr +i not available here; unremovable case skipped\n");
        return;
    }
    const char *before = L(T);
    int rc = gen("ramp", "ro", "--force");
    CHECK(rc == 1 && strstr(t_last_err, "cannot remove") && strstr(t_last_err, s0),
          "--force onto an immutable store: exit %d: %s", rc, t_last_err);
    t_run("chattr -i '%s'", s0);
    CHECK(!strcmp(L(T), before), "--force onto an unremovable store changed something");
    CHECK(verifies("ro"), "the old store does not verify");
}

/* ---- iobench --scratch -------------------------------------------------- */

static void test_scratch(void)
{
    const char *d = F("%s/scr", T);
    mkdir(d, 0777);
    mkdir(F("%s/iobench-scratch.trex", d), 0777);
    t_write_file(F("%s/iobench-scratch.trex/mine.txt", d), "mine\n", 5);
    const char *before = L(d);
    CHECK(run(F("iobench --scratch 4M %s --runs 1", d)) != 0 && strstr(t_last_err, "mine.txt"),
          "iobench --scratch onto a user's directory: %s", t_last_err);
    CHECK(!strcmp(L(d), before), "iobench --scratch touched a user's directory");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_outputs TREX\n");
        return 2;
    }
    trex = argv[1];
    T = F("%s/w", t_tmpdir("outputs")); /* t_run's stderr.txt stays outside */
    REQUIRE(mkdir(T, 0777) == 0, "mkdir %s", T);
    test_foreign();
    test_stripes_replaced();
    test_newcomers();
    test_kill_steps();
    test_unremovable();
    test_scratch();
    for (size_t i = 0; i < nkept; i++)
        free(kept[i]);
    free(kept);
    t_cleanup();
    return t_done();
}
