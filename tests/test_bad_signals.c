/* Bad input, signals: SIGINT and SIGTERM at any moment: every failure is one line naming the file, exit 1
 * or 2, nothing left behind, inputs unchanged (tests/badinput.h). */
#include "badinput.h"

/* ---- 7. signals -------------------------------------------------------- */

static pid_t spawn(char *const argv[], const char *errpath) { return t_spawn(argv, NULL, errpath); }

/* Wait for pid up to `secs`; kill -9 and reap it if it is still there. */
static int wait_for(pid_t pid, double secs, int *st)
{
    double t0 = now();
    pid_t w;
    while ((w = waitpid(pid, st, WNOHANG)) == 0 && now() - t0 < secs)
        sleep_ms(5);
    if (w == pid)
        return 1;
    kill(pid, SIGKILL);
    waitpid(pid, st, 0);
    return 0;
}

static void test_signals(void)
{
    enum { NF = 4, MAXREP = 16 };
    char *in[NF];
    for (int i = 0; i < NF; i++) {
        in[i] = F("%s/big%d.raw", D, i);
        write_f32_volume(in[i], 256, 100 + i);
    }
    uint64_t sig0 = file_sig(in[0]);
    char *out = P("killed"), *base = P("timing"), *errp = P("kill.err");
    /* convert IN... -o OUT, the inputs listed `reps` times over */
    char *argv[8 + NF * MAXREP];
    int reps = 1, st;
    double T = 0;
    for (;;) {
        int k = 0;
        argv[k++] = (char *)trex;
        argv[k++] = "convert";
        for (int r = 0; r < reps; r++)
            for (int i = 0; i < NF; i++)
                argv[k++] = in[i];
        char *tail[] = {"--dims", "256,256,256", "--type", "f32", "-o", base, NULL};
        memcpy(argv + k, tail, sizeof tail);
        /* how long a whole conversion takes here (and warm the page cache) */
        double t0 = now();
        pid_t pid = spawn(argv, errp);
        REQUIRE(wait_for(pid, 120, &st) && WIFEXITED(st) && WEXITSTATUS(st) == 0,
                "signals: the timing conversion failed (status %#x)", st);
        T = now() - t0;
        t_rm_rf(base);
        if (T >= 1.0 || reps >= MAXREP)
            break;
        reps *= 2;
    }
    /* interrupt well inside the read/convert passes, before the commit: at
     * a fifth of a run of a second or more, so that a run that goes faster
     * than the timing one (a machine less loaded than it was) is still
     * busy (under parallel ctest it was not, once in a while) */
    double at = T / 5 < 0.2 ? T / 5 : 0.2;
    for (int k = 0; argv[k]; k++)
        if (argv[k] == base)
            argv[k] = out;

    for (int pass = 0; pass < 2; pass++) {
        int sig = pass == 0 ? SIGKILL : SIGINT;
        const char *sname = pass == 0 ? "SIGKILL" : "SIGINT";
        double t0 = now();
        pid_t pid = spawn(argv, errp);
        char *tmpname = F("%s/.killed.tmp-%d", D, (int)pid);
        /* wait for the writer to exist, then until `at` has passed */
        while (!t_exists(tmpname) && now() - t0 < 30 && waitpid(pid, &st, WNOHANG) == 0)
            sleep_ms(2);
        while (now() - t0 < at)
            sleep_ms(2);
        pid_t w = waitpid(pid, &st, WNOHANG);
        CHECK(w == 0, "%s: convert ended before it could be interrupted (%.2f s, status %#x)",
              sname, now() - t0, st);
        if (w == 0) {
            kill(pid, sig);
            CHECK(wait_for(pid, 30, &st), "%s: convert did not exit within 30 s", sname);
        }
        char *err = read_text(errp, NULL);
        if (pass == 0) {
            CHECK(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL, "SIGKILL: not killed");
            CHECK(!t_exists(out), "SIGKILL: the final store exists");
            CHECK(t_exists(tmpname), "SIGKILL: no %s left (was a write interrupted?)",
                  tmpname);
        } else {
            CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 130, "SIGINT: exit status %#x (want 130)",
                  st);
            CHECK(err && count_lines(err) == 1 && strstr(err, "interrupted") &&
                      strstr(err, F("%s: ", out)) && !strncmp(err, "trex: ", 6),
                  "SIGINT: stderr is not one 'trex: %s: interrupted' line: '%s'", out,
                  err ? err : "");
            EXPECT_CLEAN("SIGINT", D, "killed");
        }
        free(err);
        if (pass == 0) {
            /* re-run to completion: succeeds, verifies, the stale dir is gone */
            pid = spawn(argv, errp);
            CHECK(wait_for(pid, 120, &st) && WIFEXITED(st) && WEXITSTATUS(st) == 0,
                  "re-run after SIGKILL fails (status %#x)", st);
            CHECK(run(F("verify '%s'", out)) == 0, "re-run after SIGKILL: verify fails: %s",
                  t_last_err);
            CHECK(!t_exists(tmpname) && t_count_entries(D, ".killed.tmp-") == 0 &&
                      t_count_entries(D, ".killed.old-") == 0,
                  "re-run after SIGKILL: the stale temporary directory is still there");
            t_rm_rf(out);
        }
    }
    CHECK(file_sig(in[0]) == sig0, "signals: input was modified");
    for (int i = 0; i < NF; i++)
        unlink(in[i]);
}

int main(int argc, char **argv)
{
    bad_setup(argc, argv, "bad_signals", 0);
    test_signals();
    return bad_done("test_bad_signals");
}
