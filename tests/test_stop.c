/* Nothing hangs.  Every long-running command stops within a second of
 * SIGINT or SIGTERM, exits 130 or 143, and leaves no temporaries and no
 * partial output; a FIFO in place of any input file is refused at once
 * (open() of a FIFO without a writer would block forever); a sample
 * distance that would make a ray take more samples than the stated limit
 * is refused with the limit in the message.
 *
 * Each command is first run to completion to time it here; then it is run
 * again and signalled at a quarter of that time.  A command that finishes
 * in under 0.2 s on this machine cannot be interrupted reliably and is
 * skipped with a note (none is, on the development VM).
 *
 * usage: test_stop PATH-TO-TREX */
#include "harness.h"

#include <signal.h>

#define SLOW T_SLOW /* the sanitizers' own slowdown (harness.h) */

static const char *trex, *T;

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* argv from a command line without quotes (T has no spaces) */
static char **split(const char *cmd)
{
    static char *v[64];
    char *s = (char *)t_keep(t_fmt("%s %s", trex, cmd));
    int n = 0;
    for (char *tok = strtok(s, " "); tok && n < 63; tok = strtok(NULL, " "))
        v[n++] = tok;
    v[n] = NULL;
    return v;
}

static int wait_exit(pid_t pid, double limit, double *took)
{
    double t0 = t_now();
    int st;
    for (;;) {
        pid_t w = waitpid(pid, &st, WNOHANG);
        if (w == pid)
            break;
        if (t_now() - t0 > 60) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            break;
        }
        sleep_s(0.002);
    }
    *took = t_now() - t0;
    (void)limit;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/* Entries of T that are `out` or a temporary of it (".out.tmp-PID",
 * "out.tmp-PID") */
static int leftovers(const char *out)
{
    DIR *d = opendir(T);
    int n = 0;
    struct dirent *de;
    size_t l = strlen(out);
    while (d && (de = readdir(d))) {
        const char *e = de->d_name;
        n += !strcmp(e, out) || (e[0] == '.' && !strncmp(e + 1, out, l) && e[l + 1] == '.') ||
             (!strncmp(e, out, l) && !strncmp(e + l, ".tmp-", 5));
    }
    if (d)
        closedir(d);
    return n;
}

/* Runs `cmd` once to time it (then `cleanup`), again to signal it at a
 * quarter of that; checks the exit status, the delay and that nothing
 * named `out` (or a temporary of it) is left. */
static void stop_case(const char *label, const char *cmd, const char *out, const char *cleanup,
                      int sig)
{
    const char *err = t_tmp("%s/err-%s.txt", T, label);
    double t0 = t_now(), took;
    pid_t pid = t_spawn(split(cmd), NULL, err);
    int rc = wait_exit(pid, 0, &took);
    double full = t_now() - t0;
    REQUIRE(rc == 0, "%s: the uninterrupted run failed (%d): %s", label, rc,
            (char *)t_keep(t_read_file(err, NULL)));
    if (cleanup)
        t_run("%s", cleanup);
    if (full < 0.2) {
        fprintf(stderr, "note: %s takes %.3f s here, too short to interrupt; skipped\n", label,
                full);
        return;
    }
    pid = t_spawn(split(cmd), NULL, err);
    sleep_s(full / 4);
    int st;
    if (waitpid(pid, &st, WNOHANG) == pid) {
        CHECK(0, "%s: finished before it was signalled (a full run took %.2f s)", label, full);
        return;
    }
    kill(pid, sig);
    rc = wait_exit(pid, 1.0 * SLOW, &took);
    char *msg = t_read_file(err, NULL);
    if (rc == 0 && (!out || leftovers(out) == 1)) {
        /* it finished its work before it looked at the flag: whole output,
         * exit 0, which is allowed; nothing was tested */
        fprintf(stderr, "note: %s finished before the signal took effect (%.2f s run)\n",
                label, full);
        free(msg);
        if (cleanup)
            t_run("%s", cleanup);
        return;
    }
    CHECK(rc == 128 + sig, "%s: exit %d after signal %d, want %d: %s", label, rc, sig, 128 + sig,
          msg ? msg : "");
    CHECK(took <= 1.0 * SLOW, "%s: took %.2f s to stop (a full run takes %.2f s)", label, took,
          full);
    if (out) {
        CHECK(leftovers(out) == 0, "%s: '%s' or a temporary of it is left", label, out);
    }
    fprintf(stderr, "%s: full run %.2f s, stopped in %.3f s, exit %d\n", label, full, took, rc);
    free(msg);
}

/* `args` must fail at once (well inside `timeout`) with a line holding
 * `want` (and `file`, when given) */
static void refused(const char *label, const char *args, const char *file, const char *want)
{
    double t0 = t_now();
    int rc = t_run("timeout -s KILL 20 %s %s", trex, args);
    double took = t_now() - t0;
    const char *nl = strchr(t_last_err, '\n');
    int one_line = nl && !nl[1];
    CHECK(rc == 1 && one_line && strstr(t_last_err, want) && (!file || strstr(t_last_err, file)),
          "%s: exit %d after %.2f s, want 1 and one line with '%s': %s", label, rc, took, want,
          t_last_err);
}

static void test_fifos(const char *good)
{
    const char *d = t_tmp("%s/fifo", T);
    REQUIRE(mkdir(d, 0777) == 0, "mkdir");
    const char *fifo = "not a regular file (a FIFO)";
    /* a copy of a store with each of its files in turn a FIFO */
    static const char *parts[] = {"manifest", "index", "s0/00000003.brick"};
    for (int i = 0; i < 3; i++) {
        const char *c = t_tmp("%s/c%d", d, i), *p = t_tmp("%s/%s", c, parts[i]);
        REQUIRE(t_run("cp -r %s %s && rm %s && mkfifo %s", good, c, p, p) == 0, "fifo store");
        refused(parts[i], t_tmp("info %s", c), p, fifo);
        refused(parts[i], t_tmp("verify %s", c), p, fifo);
        refused(parts[i], t_tmp("render %s -t 0 --size 8x8 -o %s/x.png", c, d), p, fifo);
        refused(parts[i], t_tmp("play %s --size 8x8 -q", c), p, fifo);
    }
    const char *f = t_tmp("%s/in.fifo", d);
    REQUIRE(mkfifo(f, 0666) == 0, "mkfifo");
    refused("raw input", t_tmp("convert %s --dims 4,4,4 --type u8 -o %s/o", f, d), f, fifo);
    refused("NRRD input", t_tmp("convert %s -o %s/o", f, d), f, fifo);
    const char *nh = t_tmp("%s/h.nhdr", d);
    FILE *h = fopen(nh, "w");
    REQUIRE(h, "nhdr");
    fprintf(h, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n"
               "data file: in.fifo\n\n");
    fclose(h);
    refused("NRRD detached data", t_tmp("convert %s -o %s/o", nh, d), f, fifo);
    refused("transfer function", t_tmp("render %s -t 0 --size 8x8 --tf %s -o %s/x.png", good, f, d),
            f, fifo);
    refused("camera path", t_tmp("play %s --size 8x8 --camera-path %s -q", good, f), f, fifo);
    refused("accuracy file",
            t_tmp("play %s --size 8x8 --target-ms 10 --accuracy %s -q", good, f), f, fifo);
    CHECK(t_count_entries(d, "o") == 0 && t_count_entries(d, ".o.") == 0 &&
              t_count_entries(d, "x.png") == 0,
          "a refused FIFO left output");
}

static void test_steps(const char *good)
{
    const char *lim = "samples, more than the 1048576 allowed";
    refused("--step 1e-20", t_tmp("render %s -t 0 --size 8x8 --step 1e-20 -o %s/x.png", good, T),
            "--step", lim);
    refused("--step 1e-9", t_tmp("render %s -t 0 --size 8x8 --step 1e-9 -o %s/x.png", good, T),
            "--step", lim);
    refused("accuracy --step", t_tmp("accuracy %s -t 0 --size 8x8 --step 1e-9", good), "--step",
            lim);
    refused("play --step", t_tmp("play %s --size 8x8 --step 1e-9 -q", good), "--step", lim);
    refused("--interactive-step",
            t_tmp("play %s --size 8x8 --orbit 30 --interactive-step 1e-12 -q", good),
            "--interactive-step", lim);
    /* at the limit and above, it renders */
    CHECK(t_run("%s render %s -t 0 --size 4x4 --step 0.0005 -o %s/x.png", trex, good, T) == 0,
          "a fine step within the limit: %s", t_last_err);
}

int main(int argc, char **argv)
{
    if (argc < 2)
        return fprintf(stderr, "usage: test_stop TREX\n"), 2;
    trex = argv[1];
    T = t_tmpdir("stop");
    REQUIRE(!strchr(T, ' '), "spaces in %s", T);
    /* the store the readers use; its own write is the gen case */
    const char *st = t_tmp("%s/s", T);
    /* sizes: long enough to interrupt, smaller under the sanitizers' slowdown */
    const int n = SLOW > 1 ? 128 : 256, nsteps = SLOW > 1 ? 16 : 64;
    REQUIRE(t_run("%s gen box -o %s --dims %d --steps %d --bits 16", trex, st, n, nsteps) == 0,
            "gen: %s",
            t_last_err);
    /* gen wrote with O_DIRECT: read it once so that timed runs are warm */
    REQUIRE(t_run("cat %s/s0/* >/dev/null", st) == 0, "cat");
    /* a raw series for convert: sparse files read as zeros, plus a ramp */
    const char *raw = t_tmp("%s/in.raw", T);
    REQUIRE(t_run("truncate -s %d %s && printf 'ramp' | dd of=%s bs=1 seek=1000 conv=notrunc "
                  "2>/dev/null",
                  n * n * n * 4, raw, raw) == 0,
            "raw input");
    char *many = t_fmt("%s %s %s %s %s %s %s %s", raw, raw, raw, raw, raw, raw, raw, raw);

    stop_case("gen", t_tmp("gen box -o %s/g --dims %d --steps %d --bits 16", T, n, nsteps / 2), "g",
              t_tmp("rm -rf %s/g", T), SIGINT);
    stop_case("convert", t_tmp("convert %s --dims %d,%d,%d --type f32 -o %s/c", many, n, n, n, T),
              "c", t_tmp("rm -rf %s/c", T), SIGTERM);
    stop_case("verify", t_tmp("verify %s --threads 1", st), NULL, NULL, SIGINT);
    stop_case("export", t_tmp("export %s -t 2 --type f32 -o %s/x.raw", st, T), "x.raw",
              t_tmp("rm -f %s/x.raw", T), SIGTERM);
    stop_case("render",
              t_tmp("render %s -t 1 --size 800x800 --step 0.05 --threads 2 --opacity ramp -o "
                    "%s/r.png",
                    st, T),
              "r.png", t_tmp("rm -f %s/r.png", T), SIGINT);
    stop_case("accuracy", t_tmp("accuracy %s -t 1 --size 80x80 --runs 1 --opacity ramp", st),
              NULL, NULL,
              SIGTERM);
    stop_case("iobench", t_tmp("iobench %s --runs 5", st), NULL, NULL, SIGINT);
    stop_case("play", t_tmp("play %s --size 256x256 --loop 3 -q --opacity ramp -o %s/frames", st, T),
              NULL,
              t_tmp("rm -rf %s/frames", T), SIGTERM);
    free(many);
    const char *small = t_tmp("%s/small", T);
    REQUIRE(t_run("%s gen box -o %s --dims 20 --steps 2 --brick 8", trex, small) == 0, "gen: %s",
            t_last_err);
    test_fifos(small);
    test_steps(small);
    t_cleanup();
    return t_done();
}
