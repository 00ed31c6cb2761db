/* trex play: frame for frame the same images as trex render (forward,
 * reverse, loops, seeks, camera paths, any thread counts and ring sizes,
 * early termination on and off); progressive refinement; the report's
 * times add up; a stage made slow is the one named; SIGINT stops within a
 * second with whole frames and a report; a corrupted brick is reported
 * with its step and brick, or marks its frame with --keep-going; y4m. */
#include "harness.h"
#include "trex_io.h"

#include <math.h>
#include <signal.h>
#include <time.h>

static const char *trex, *dir;
static const char *view = "--size 48x40 --eye 90,-60,70 --at 20,18,16 --up 0,0,1";

static int same_file(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    unsigned char *x = t_read_file(a, &na), *y = t_read_file(b, &nb);
    int same = x && y && na == nb && !memcmp(x, y, na);
    free(x);
    free(y);
    return same;
}

/* A PNG that is whole: the signature and an IEND chunk at the end. */
static int png_whole(const char *path)
{
    size_t n;
    unsigned char *b = t_read_file(path, &n);
    int ok = b && n > 57 && !memcmp(b, "\x89PNG\r\n\x1a\n", 8) && !memcmp(b + n - 8, "IEND", 4);
    free(b);
    return ok;
}

/* The number after "key": in the object that starts at "obj": (NULL: anywhere). */
static double jnum(const char *js, const char *obj, const char *key)
{
    const char *p = js;
    if (obj) {
        char *o = t_fmt("\"%s\": {", obj);
        p = strstr(js, o);
        free(o);
        if (!p)
            return NAN;
    }
    char *k = t_fmt("\"%s\": ", key);
    const char *q = strstr(p, k);
    size_t kl = strlen(k);
    free(k);
    return q ? strtod(q + kl, NULL) : NAN;
}

/* render of (step, eye, step distance) to a PNG of its own, once */
static const char *render_ref(uint32_t t, const char *extra)
{
    unsigned h = 5381;
    for (const char *c = extra; *c; c++)
        h = h * 33 + (unsigned char)*c;
    char *path = t_fmt("%s/ref_%u_%08x.png", dir, t, h);
    static char done[64][256];
    static int ndone;
    for (int i = 0; i < ndone; i++)
        if (!strcmp(done[i], path))
            return t_keep(path);
    REQUIRE(t_run("%s render %s/s -t %u %s %s -o %s", trex, dir, t, view, extra, path) == 0,
            "render: %s", t_last_err);
    if (ndone < 64)
        snprintf(done[ndone++], sizeof done[0], "%s", path);
    return t_keep(path);
}

/* Plays with `args` into out/ and checks frame i against render of steps[i]. */
static void play_matches(const char *what, const char *args, const uint32_t *steps, size_t n,
                         const char *extra)
{
    t_rm_rf(t_tmp("%s/out", dir));
    int rc = t_run("%s play %s/s %s %s %s -o %s/out -q", trex, dir, view, extra, args, dir);
    CHECK(rc == 0, "%s: play: %s", what, t_last_err);
    if (rc)
        return;
    CHECK(t_count_entries(t_tmp("%s/out", dir), "frame_") == (int)n, "%s: %d frames, want %zu",
          what, t_count_entries(t_tmp("%s/out", dir), "frame_"), n);
    for (size_t i = 0; i < n; i++) {
        const char *ref = render_ref(steps[i], extra);
        CHECK(same_file(t_tmp("%s/out/frame_%06zu.png", dir, i), ref),
              "%s: frame %zu differs from trex render -t %u", what, i, steps[i]);
    }
}

static void identity(void)
{
    uint32_t fwd[] = {0, 1, 2, 3, 4, 5};
    play_matches("forward", "", fwd, 6, "");
    play_matches("forward, 1 thread, 1 slot, ring 1",
                 "--threads 1 --compositors 1 --in-flight 1 --ring 1", fwd, 6, "");
    play_matches("forward, 3 threads, 2 compositors, 5 slots",
                 "--threads 3 --compositors 2 --in-flight 5 --ring 3", fwd, 6, "");
    play_matches("forward, no early termination", "--io-engine pread", fwd, 6, "--ert 1");
    uint32_t rev[] = {4, 3, 2, 1};
    play_matches("reverse", "--steps 1:4 --reverse", rev, 4, "");
    uint32_t seek[] = {5, 0, 1, 2, 4, 4, 5, 0, 1, 2, 4, 4};
    play_matches("loop with seeks and a repeat", "--steps 5,0:2,4,4 --loop 2", seek, 12, "");
    uint32_t down[] = {5, 3, 1};
    play_matches("counting down", "--steps 5:0:2 --buffered", down, 3, "");
    uint32_t two[] = {2, 3};
    play_matches("shaded, pre-integrated", "--steps 2:3", two, 2, "--shade --preintegrate");
    play_matches("orthographic, no skipping, scalar loop", "--steps 2:3", two, 2,
                 "--ortho 60 --no-skip --no-simd");

    /* nothing visible: no brick is read, the frames are black */
    const char *tf0 = t_tmp("%s/clear.tf", dir), *rep0 = t_tmp("%s/clear.json", dir);
    const char *clear = "color 0 1 1 1\nopacity 0 0\nopacity 1e30 0\n";
    REQUIRE(t_write_file(tf0, clear, strlen(clear)) == 0, "tf");
    t_rm_rf(t_tmp("%s/out", dir));
    CHECK(t_run("%s play %s/s %s --tf %s -o %s/out --report %s -q", trex, dir, view, tf0, dir,
                rep0) == 0,
          "transparent: %s", t_last_err);
    char *j0 = t_read_file(rep0, NULL);
    CHECK(j0 && jnum(j0, NULL, "bytes_read") == 0 && jnum(j0, NULL, "frames") == 6,
          "transparent: %g bytes read, %g frames", j0 ? jnum(j0, NULL, "bytes_read") : -1,
          j0 ? jnum(j0, NULL, "frames") : -1);
    free(j0);
    char *tfopt = t_fmt("--tf %s", tf0);
    const char *black = render_ref(1, tfopt);
    free(tfopt);
    CHECK(same_file(t_tmp("%s/out/frame_000001.png", dir), black),
          "transparent: frame differs from trex render");

    /* a camera path whose frames fall on its keys */
    const char *path = t_tmp("%s/path.txt", dir);
    const char *keys = "# three views\n"
                       "eye 90,-60,70 at 20,18,16 up 0,0,1\n"
                       "eye -40,50,60\n"
                       "\n"
                       "eye 20,18,95 at 20,18,0 up 0,1,0\n";
    REQUIRE(t_write_file(path, keys, strlen(keys)) == 0, "write path");
    t_rm_rf(t_tmp("%s/out", dir));
    CHECK(t_run("%s play %s/s --size 48x40 --steps 1:3 --camera-path %s -o %s/out -q", trex, dir,
                path, dir) == 0,
          "camera path: %s", t_last_err);
    static const char *eyes[] = {"--eye 90,-60,70 --at 20,18,16 --up 0,0,1",
                                 "--eye -40,50,60 --at 20,18,16 --up 0,0,1",
                                 "--eye 20,18,95 --at 20,18,0 --up 0,1,0"};
    for (int i = 0; i < 3; i++) {
        const char *ref = t_tmp("%s/path_%d.png", dir, i);
        REQUIRE(t_run("%s render %s/s -t %d --size 48x40 %s -o %s", trex, dir, i + 1, eyes[i],
                      ref) == 0,
                "render: %s", t_last_err);
        CHECK(same_file(t_tmp("%s/out/frame_%06d.png", dir, i), ref),
              "camera path: frame %d differs from trex render", i);
    }

    /* progressive refinement: the camera moves (interactive step), stops
     * (the same view refined at the full step), then holds */
    const char *stop = "eye 90,-60,70 at 20,18,16 up 0,0,1\neye -40,50,60\neye -40,50,60\n";
    REQUIRE(t_write_file(path, stop, strlen(stop)) == 0, "write path");
    t_rm_rf(t_tmp("%s/out", dir));
    CHECK(t_run("%s play %s/s --size 48x40 --steps 2 --loop 3 --camera-path %s "
                "--interactive-step 2 -o %s/out -q --report %s/prog.json",
                trex, dir, path, dir, dir) == 0,
          "progressive: %s", t_last_err);
    CHECK(t_count_entries(t_tmp("%s/out", dir), "frame_") == 4, "progressive: %d frames, want 4",
          t_count_entries(t_tmp("%s/out", dir), "frame_"));
    static const char *pv[] = {"--eye 90,-60,70 --at 20,18,16 --up 0,0,1 --step 2",
                               "--eye -40,50,60 --at 20,18,16 --up 0,0,1 --step 2",
                               "--eye -40,50,60 --at 20,18,16 --up 0,0,1",
                               "--eye -40,50,60 --at 20,18,16 --up 0,0,1"};
    for (int i = 0; i < 4; i++) {
        const char *ref = t_tmp("%s/prog_%d.png", dir, i);
        REQUIRE(t_run("%s render %s/s -t 2 --size 48x40 %s -o %s", trex, dir, pv[i], ref) == 0,
                "render: %s", t_last_err);
        CHECK(same_file(t_tmp("%s/out/frame_%06d.png", dir, i), ref),
              "progressive: frame %d differs from trex render %s", i, pv[i]);
    }
    char *js = t_read_file(t_tmp("%s/prog.json", dir), NULL);
    CHECK(js && strstr(js, "\"refined_frames\": [2]"), "progressive: refined frames: %s",
          js ? strstr(js, "refined") : "(no report)");
    free(js);
}

/* Adaptive sample distance: an impossible budget climbs the ladder to its
 * top, an ample one stays at --step (and renders what trex render does);
 * the error comes from an accuracy sweep, interpolated log-log. */
static void adaptive(void)
{
    const char *rep = t_tmp("%s/ad.json", dir), *acc = t_tmp("%s/acc.json", dir);
    CHECK(t_run("%s play %s/s %s --step 0.5 --loop 5 --target-ms 0.001 --report %s -q", trex, dir,
                view, rep) == 0,
          "adaptive: %s", t_last_err);
    char *js = t_read_file(rep, NULL);
    double top = 0.5 * pow(2, 15 / 4.0);
    CHECK(js && fabs(jnum(js, NULL, "sample_max") - top) < 1e-4 * top &&
              jnum(js, NULL, "sample_min") == 0.5 && jnum(js, NULL, "sample_median") > 0.5,
          "adaptive, impossible budget: samples %g..%g, median %g (top rung %g)",
          js ? jnum(js, NULL, "sample_min") : -1, js ? jnum(js, NULL, "sample_max") : -1,
          js ? jnum(js, NULL, "sample_median") : -1, top);
    free(js);
    const char *rows =
        "{\"store\": \"x\", \"results\": [\n"
        "  {\"step_voxels\": 1, \"ert\": 0.99, \"preintegrate\": false, \"bits\": 8, \"ms\": 1, "
        "\"rmse\": 0.01, \"max_abs\": 0.1},\n"
        "  {\"step_voxels\": 4, \"ert\": 0.99, \"preintegrate\": false, \"bits\": 8, \"ms\": 1, "
        "\"rmse\": 0.04, \"max_abs\": 0.1},\n"
        "  {\"step_voxels\": 2, \"ert\": 1, \"preintegrate\": false, \"bits\": 8, \"ms\": 1, "
        "\"rmse\": 0.5, \"max_abs\": 0.1}\n]}\n";
    REQUIRE(t_write_file(acc, rows, strlen(rows)) == 0, "write");
    t_rm_rf(t_tmp("%s/out", dir));
    CHECK(t_run("%s play %s/s %s --step 2 --steps 0 --target-ms 100000 --accuracy %s -o %s/out "
                "--report %s -q",
                trex, dir, view, acc, dir, rep) == 0,
          "adaptive, ample budget: %s", t_last_err);
    js = t_read_file(rep, NULL);
    CHECK(js && jnum(js, NULL, "sample_max") == 2 && fabs(jnum(js, NULL, "rmse_median") - 0.02) < 1e-9,
          "adaptive, ample budget: sample %g, RMSE %g (want 2 and 0.02)",
          js ? jnum(js, NULL, "sample_max") : -1, js ? jnum(js, NULL, "rmse_median") : -1);
    free(js);
    CHECK(same_file(t_tmp("%s/out/frame_000000.png", dir), render_ref(0, "--step 2")),
          "adaptive at --step differs from trex render");
    CHECK(t_run("%s play %s/s --accuracy %s -q", trex, dir, acc) == 1 &&
              strstr(t_last_err, "--target-ms"),
          "--accuracy without --target-ms: %s", t_last_err);
}

static void report_adds_up(void)
{
    const char *rep = t_tmp("%s/rep.json", dir), *tr = t_tmp("%s/trace.json", dir);
    REQUIRE(t_run("%s play %s/s %s --loop 3 --report %s --trace %s", trex, dir, view, rep, tr) == 0,
            "play: %s", t_last_err);
    char *out = t_read_file(t_tmp("%s/stdout.txt", dir), NULL);
    CHECK(out && strstr(out, "bottleneck: ") && strstr(out, "busy%"), "no table: %s", out);
    free(out);
    char *js = t_read_file(rep, NULL);
    REQUIRE(js, "no report");
    double wall = jnum(js, NULL, "wall_s") * 1e3;
    CHECK(jnum(js, NULL, "frames") == 18 && jnum(js, NULL, "frames_total") == 18, "frames");
    CHECK(jnum(js, NULL, "bytes_read") > 0, "bytes_read");
    static const char *st[] = {"read", "render", "composite", "sink"};
    for (int i = 0; i < 4; i++) {
        double thr = jnum(js, st[i], "threads"), sum = jnum(js, st[i], "busy_ms") +
                                                       jnum(js, st[i], "starved_ms") +
                                                       jnum(js, st[i], "blocked_ms");
        /* under a sanitizer, threads start and stop later against the
         * wall clock: a wider margin there (it once read 112.5 against
         * 102.7 ms under TSan) */
        CHECK(thr >= 1 && fabs(sum / thr - wall) <= T_SLOW * (0.03 * wall + 5),
              "%s: busy + starved + blocked = %g ms per thread, wall %g ms", st[i], sum / thr, wall);
        CHECK(jnum(js, st[i], "ms_per_frame_p95") >= jnum(js, st[i], "ms_per_frame_median"),
              "%s: p95 below the median", st[i]);
    }
    CHECK(strstr(js, "\"bottleneck\": \""), "no bottleneck");
    /* the first frame: after the set-up, within the playback; from the
     * command's start, later still */
    double su = jnum(js, NULL, "startup_s"), ff = jnum(js, NULL, "first_frame_s"),
           ffc = jnum(js, NULL, "first_frame_from_command_s");
    CHECK(su > 0 && ff > su && ff <= su + wall / 1e3 + 1e-3 && ffc >= ff,
          "start-up %g s, first frame %g s (%g s from the command), playback %g ms", su, ff, ffc,
          wall);
    free(js);
    char *t = t_read_file(tr, NULL);
    CHECK(t && strstr(t, "\"traceEvents\"") && strstr(t, "\"trex-render-0\"") &&
              strstr(t, "\"trex-read-0\"") && strstr(t, "\"name\":\"render b") &&
              strstr(t, "\"name\":\"sink f17\""),
          "trace lacks threads or slices");
    free(t);
}

static void slow_stages(void)
{
    static const char *st[] = {"read", "render", "composite", "sink"};
    for (int i = 0; i < 4; i++) {
        const char *rep = t_tmp("%s/slow_%s.json", dir, st[i]);
        int rc = t_run("%s play %s/s --size 32x32 --test-slow %s:60 --report %s -q", trex, dir,
                       st[i], rep);
        CHECK(rc == 0, "slow %s: %s", st[i], t_last_err);
        char *js = t_read_file(rep, NULL);
        char *want = t_fmt("\"bottleneck\": \"%s\"", st[i]);
        CHECK(js && strstr(js, want), "slow %s: the report names %s", st[i],
              js && strstr(js, "\"bottleneck\"") ? strstr(js, "\"bottleneck\"") : "nothing");
        free(want);
        free(js);
    }
}

/* One step seen by frames that need different bricks (an orbit close
 * up): a later frame's bricks the earlier ones did not show are prepared
 * too (they once waited for ever), and every frame is written. */
static void one_step_orbit(void)
{
    const char *rep = t_tmp("%s/orbit.json", dir);
    int rc = t_run("timeout 120 %s play %s/s --steps 2 --loop 6 --orbit 60 --dolly 3 --size 48x48 "
                   "-o %s/orbit --report %s -q",
                   trex, dir, dir, rep);
    CHECK(rc == 0, "one step, orbiting close up: exit %d: %s", rc, t_last_err);
    char *js = t_read_file(rep, NULL);
    CHECK(js && jnum(js, NULL, "frames") == 6, "one step, orbiting: %g frames",
          js ? jnum(js, NULL, "frames") : -1);
    free(js);
}

static void interrupt(void)
{
    const char *out = t_tmp("%s/int", dir), *rep = t_tmp("%s/int.json", dir);
    t_rm_rf(out);
    char *cmd = t_fmt("exec %s play %s/s --size 32x32 --loop 50 --fps 20 -o %s --report %s -q "
                      "2>%s/int.err",
                      trex, dir, out, rep, dir);
    pid_t pid = fork();
    REQUIRE(pid >= 0, "fork");
    if (pid == 0) {
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    free(cmd);
    struct timespec d = {1, 200000000};
    nanosleep(&d, NULL);
    double t0 = t_now();
    kill(pid, SIGINT);
    int st = 0;
    REQUIRE(waitpid(pid, &st, 0) == pid, "waitpid");
    double took = t_now() - t0;
    CHECK(took < 1.0, "SIGINT: stopped after %.2f s", took);
    CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 130, "SIGINT: exit status %d",
          WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st));
    char *js = t_read_file(rep, NULL);
    CHECK(js && strstr(js, "\"interrupted\": true"), "SIGINT: no report of an interrupted run");
    int frames = js ? (int)jnum(js, NULL, "frames") : -1;
    CHECK(frames > 0 && frames < 300, "SIGINT: %d frames reported", frames);
    CHECK(t_count_entries(out, "frame_") == frames, "SIGINT: %d files for %d frames",
          t_count_entries(out, "frame_"), frames);
    for (int i = 0; i < frames; i++)
        CHECK(png_whole(t_tmp("%s/frame_%06d.png", out, i)), "SIGINT: frame %d is not whole", i);
    DIR *dd = opendir(out);
    int tmp = 0;
    for (struct dirent *e; dd && (e = readdir(dd));)
        tmp += strstr(e->d_name, ".tmp") != NULL;
    if (dd)
        closedir(dd);
    CHECK(tmp == 0, "SIGINT: %d temporary files left", tmp);
    free(js);
}

static void corrupt(void)
{
    REQUIRE(t_run("%s gen rt -o %s/bad --dims 40x36x32 --steps 5 --brick 16 --bits 8", trex,
                  dir) == 0,
            "gen: %s", t_last_err);
    struct trex_store *s;
    struct trex_err e;
    REQUIRE(trex_store_open(t_tmp("%s/bad", dir), &s, &e) == 0, "%s", e.msg);
    char *path = strdup(trex_store_brick_path(s, 4));
    uint64_t off = trex_store_payload_offset(s, 2) + 100;
    trex_store_close(s);
    int fd = open(path, O_RDWR);
    REQUIRE(fd >= 0, "open %s", path);
    unsigned char c;
    REQUIRE(pread(fd, &c, 1, (off_t)off) == 1, "pread");
    c ^= 0x10;
    REQUIRE(pwrite(fd, &c, 1, (off_t)off) == 1, "pwrite");
    close(fd);
    free(path);
    const char *out = t_tmp("%s/badout", dir);
    int rc = t_run("%s play %s/bad --size 32x32 -o %s -q", trex, dir, out);
    CHECK(rc == 1 && strstr(t_last_err, "step 2") && strstr(t_last_err, "brick 4") &&
              strstr(t_last_err, "checksum"),
          "corrupt brick: rc %d: %s", rc, t_last_err);
    CHECK(!t_exists(t_tmp("%s/frame_000002.png", out)), "the broken frame was written");
    const char *rep = t_tmp("%s/bad.json", dir);
    rc = t_run("%s play %s/bad --size 32x32 -o %s -q --keep-going --report %s", trex, dir, out, rep);
    CHECK(rc == 0 && strstr(t_last_err, "frame 2 (step 2) is damaged"), "keep-going: rc %d: %s",
          rc, t_last_err);
    char *js = t_read_file(rep, NULL);
    CHECK(js && jnum(js, NULL, "frames_damaged") == 1 && strstr(js, "\"frame\": 2, \"step\": 2"),
          "keep-going: report: %s", js ? strstr(js, "\"damaged\"") : "none");
    free(js);
    CHECK(t_count_entries(out, "frame_") == 5, "keep-going: %d frames",
          t_count_entries(out, "frame_"));
}

static void outputs_and_errors(void)
{
    const char *y = t_tmp("%s/a.y4m", dir);
    CHECK(t_run("%s play %s/s --size 16x12 --steps 0:2 --y4m %s -q", trex, dir, y) == 0,
          "y4m: %s", t_last_err);
    size_t n;
    char *b = t_read_file(y, &n);
    const char *head = "YUV4MPEG2 W16 H12 F25000:1000 Ip A1:1 C444\n";
    CHECK(b && n == strlen(head) + 3 * (6 + 16 * 12 * 3) && !memcmp(b, head, strlen(head)),
          "y4m: %zu bytes", b ? n : 0);
    free(b);
    CHECK(t_run("%s play %s/s --size 16x12 --steps 0 --y4m - --fps 30", trex, dir) == 0,
          "y4m to stdout: %s", t_last_err);
    b = t_read_file(t_tmp("%s/stdout.txt", dir), &n);
    CHECK(b && n > 10 && !memcmp(b, "YUV4MPEG2 W16 H12 F30000:1000", 29) &&
              strstr(t_last_err, "bottleneck:"),
          "y4m to stdout: stdout is not the stream, or the table is not on stderr");
    free(b);
    /* pacing: at 1000 frames/s with a sink that takes 20 ms, frames are late */
    const char *rep = t_tmp("%s/late.json", dir), *out = t_tmp("%s/late", dir);
    CHECK(t_run("%s play %s/s --size 16x12 --loop 2 --fps 1000 --drop --test-slow sink:20 -o %s "
                "--report %s -q",
                trex, dir, out, rep) == 0,
          "late: %s", t_last_err);
    char *js = t_read_file(rep, NULL);
    double late = js ? jnum(js, NULL, "frames_late") : -1,
           dropped = js ? jnum(js, NULL, "frames_dropped") : -1;
    CHECK(late >= 5 && dropped == late &&
              t_count_entries(out, "frame_") == 12 - (int)dropped,
          "late %g, dropped %g, %d files", late, dropped, t_count_entries(out, "frame_"));
    free(js);
    /* bad input: one line, non-zero */
    CHECK(t_run("%s play %s/s --steps 3:9 -q", trex, dir) == 1 && strstr(t_last_err, "--steps"),
          "bad steps: %s", t_last_err);
    const char *path = t_tmp("%s/bad.path", dir);
    REQUIRE(t_write_file(path, "eye 1,2\n", 8) == 0, "write");
    CHECK(t_run("%s play %s/s --camera-path %s -q", trex, dir, path) == 1 &&
              strstr(t_last_err, "bad.path:1:"),
          "bad camera path: %s", t_last_err);
    CHECK(t_run("%s play %s/s --drop -q", trex, dir) == 1 && strstr(t_last_err, "--fps"),
          "--drop without --fps: %s", t_last_err);
    CHECK(t_run("%s play %s/missing -q", trex, dir) == 1 && strstr(t_last_err, "missing"),
          "missing store: %s", t_last_err);
    CHECK(t_run("%s play %s/s --size 16x12 -q -o %s/nodir/x", trex, dir, dir) == 1 &&
              strstr(t_last_err, "nodir"),
          "bad output dir: %s", t_last_err);
}

int main(int argc, char **argv)
{
    REQUIRE(argc == 2, "usage: test_play TREX");
    trex = argv[1];
    dir = t_tmpdir("play");
    REQUIRE(t_run("%s gen rt -o %s/s --dims 40x36x32 --steps 6 --brick 16 --bits 8", trex, dir) == 0,
            "gen: %s", t_last_err);
    identity();
    adaptive();
    report_adds_up();
    slow_stages();
    one_step_orbit();
    interrupt();
    corrupt();
    outputs_and_errors();
    t_cleanup();
    return t_done();
}
