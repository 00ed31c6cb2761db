/* The bad-input tests' shared part: the binary, the temporary directory,
 * the tmpfs mounts, and the helpers.  One test program per concern
 * includes it (test_bad_raw.c, _nrrd, _store, _stripes, _full, _signals,
 * _existing, _export); each calls bad_setup() and returns bad_done().
 *
 * Bad input, damaged stores, unwritable and full destinations, signals:
 * every failure of the trex command must be one line on stderr of the form
 * "trex: <file>: <problem>" naming the offending file, exit 1 or 2 (never a
 * crash, never a hang), and leave nothing behind: no output store, no
 * ".NAME.tmp-PID" / ".NAME.old-PID" directory next to it, no partial export,
 * and inputs byte-identical.
 *
 * usage: test_bad_CONCERN PATH-TO-TREX.  Mount sub-cases (read-only tmpfs,
 * full tmpfs) need CAP_SYS_ADMIN; they are skipped, with a note, without.
 * All inputs are made here; everything lives under one temporary dir. */
#ifndef TREX_BADINPUT_H
#define TREX_BADINPUT_H
#include "harness.h"

#include <signal.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/statvfs.h>
#include <time.h>
#include <zlib.h>

static const char *trex; /* the binary */
static const char *D;    /* the test's temporary directory */
static char tmo[64];     /* "timeout ... " prefix, or "" */
static char mnt_ro[4200], mnt_full[4200];
static int have_ro, have_full;

/* ---- small helpers ----------------------------------------------------- */

/* Strings made with F() live until exit, reachable from this list, so that
 * the test need not free each one (and leak checkers stay quiet). */
static char **kept;
static size_t nkept, capkept;
static inline char *keep(char *p)
{
    if (nkept == capkept) {
        capkept = capkept ? 2 * capkept : 256;
        kept = realloc(kept, capkept * sizeof *kept);
        REQUIRE(kept, "out of memory");
    }
    return kept[nkept++] = p;
}
#define F(...) keep(t_fmt(__VA_ARGS__))
static inline char *P(const char *name) { return F("%s/%s", D, name); }

static inline int run(const char *args) { return t_run("%s'%s' %s", tmo, trex, args); }

static inline double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static inline void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* A whole file as a NUL-terminated string (t_read_file's is not). */
static inline char *read_text(const char *path, size_t *n)
{
    size_t len = 0;
    char *b = t_read_file(path, &len), *r = b ? realloc(b, len + 1) : NULL;
    if (!r) {
        free(b);
        return NULL;
    }
    r[len] = 0;
    if (n)
        *n = len;
    return r;
}

static inline int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

/* The last command failed the way the project rule says: exit 1 or 2, one
 * line "trex: ...", naming `file` (and containing `what`, if not NULL). */
static inline void expect_fail(int line, int strict, const char *label, int rc, const char *file,
                        const char *what)
{
    const char *e = t_last_err;
    size_t n = strlen(e);
    const char *why = NULL;
    if (rc != 1 && rc != 2)
        why = "exit status is not 1 or 2";
    else if (count_lines(e) != 1 || e[n - 1] != '\n')
        why = "stderr is not exactly one line";
    else if (strncmp(e, "trex: ", 6))
        why = "stderr does not start with 'trex: '";
    else if (!strstr(e, file))
        why = "stderr does not name the file";
    else if (strict && !strstr(e, F("%s: ", file)))
        why = "stderr does not say 'FILE: problem'";
    else if (what && !strstr(e, what))
        why = "stderr does not say what is wrong";
    if (why) {
        fprintf(stderr, "FAIL %s:%d: %s: %s (exit %d; want the name '%s'%s%s%s): '%s'\n",
                __FILE__, line, label, why, rc, file, what ? " and '" : "", what ? what : "",
                what ? "'" : "", e);
        t_failures++;
    }
}
#define EXPECT_FAIL(label, rc, file, what) expect_fail(__LINE__, 1, label, rc, file, what)
/* the same, where `file` need only appear somewhere in the message */
#define EXPECT_FAIL_NAMES(label, rc, file, what) \
    expect_fail(__LINE__, 0, label, rc, file, what)

/* FNV-1a, for comparing files and trees. */
static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *c = p;
    for (size_t i = 0; i < n; i++)
        h = (h ^ c[i]) * 0x100000001b3ull;
    return h;
}

static uint64_t file_sig(const char *path)
{
    size_t n = 0;
    void *b = t_read_file(path, &n);
    if (!b)
        return 0;
    uint64_t h = fnv(0xcbf29ce484222325ull, b, n) ^ n;
    free(b);
    return h;
}

/* Order-independent signature of a whole tree: names, types, contents. */
static uint64_t tree_acc;
static size_t tree_root;
static inline int tree_entry(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)ftw;
    const char *rel = p + tree_root;
    uint64_t h = fnv(0xcbf29ce484222325ull, rel, strlen(rel));
    h = fnv(h, &flag, sizeof flag);
    if (flag == FTW_F)
        h ^= file_sig(p) * 31 + (uint64_t)sb->st_size;
    tree_acc += h * 0x9e3779b97f4a7c15ull + (h >> 29);
    return 0;
}
static uint64_t tree_sig(const char *dir)
{
    tree_acc = 0;
    tree_root = strlen(dir);
    if (nftw(dir, tree_entry, 16, FTW_PHYS) < 0)
        return 0;
    return tree_acc;
}

/* Nothing of an output `name` in directory `parent`: not the store, no
 * ".name.tmp-*", no ".name.old-*". */
static inline int leftovers(const char *parent, const char *name)
{
    char *p = F("%s/%s", parent, name), *a = F(".%s.tmp-", name),
         *b = F(".%s.old-", name);
    return t_exists(p) + t_count_entries(parent, a) + t_count_entries(parent, b);
}
#define EXPECT_CLEAN(label, parent, name)                                              \
    CHECK(leftovers(parent, name) == 0, "%s: '%s' or a temporary of it is left in %s", \
          label, name, parent)

static inline void flip_byte(const char *path, off_t off)
{
    int fd = open(path, O_RDWR);
    REQUIRE(fd >= 0, "open %s: %s", path, strerror(errno));
    unsigned char c;
    REQUIRE(pread(fd, &c, 1, off) == 1, "pread %s", path);
    c ^= 0x5a;
    REQUIRE(pwrite(fd, &c, 1, off) == 1, "pwrite %s", path);
    close(fd);
}

static inline void cp_tree(const char *from, const char *to)
{
    t_rm_rf(to);
    REQUIRE(t_run("cp -a '%s' '%s'", from, to) == 0, "cp -a %s %s failed", from, to);
}

static inline void write_f32_volume(const char *path, uint32_t n, unsigned seed)
{
    size_t cnt = (size_t)n * n * n;
    float *v = malloc(cnt * sizeof *v);
    REQUIRE(v, "oom");
    uint64_t s = seed;
    for (size_t i = 0; i < cnt; i++)
        v[i] = (float)((i % 997) * 0.001) + (float)(t_rand(&s) >> 40) * 1e-9f;
    REQUIRE(t_write_file(path, v, cnt * sizeof *v) == 0, "write %s", path);
    free(v);
}

static inline void write_bytes(const char *path, size_t n, unsigned seed)
{
    unsigned char *b = malloc(n ? n : 1);
    REQUIRE(b, "oom");
    uint64_t s = seed;
    for (size_t i = 0; i < n; i++)
        b[i] = (unsigned char)t_rand(&s);
    REQUIRE(t_write_file(path, b, n) == 0, "write %s", path);
    free(b);
}

/* gzip `n` bytes into memory (zlib gz* API through a file). */
static inline void *gzip_bytes(const void *data, size_t n, size_t *outlen)
{
    char *tmp = P("gz.tmp");
    gzFile g = gzopen(tmp, "wb6");
    REQUIRE(g, "gzopen %s", tmp);
    REQUIRE(gzwrite(g, data, (unsigned)n) == (int)n, "gzwrite");
    REQUIRE(gzclose(g) == Z_OK, "gzclose");
    void *b = t_read_file(tmp, outlen);
    REQUIRE(b, "read %s", tmp);
    unlink(tmp);
    return b;
}

/* header text + data bytes -> file */
static inline void write_nrrd(const char *path, const char *hdr, const void *data, size_t n)
{
    size_t hl = strlen(hdr);
    char *b = malloc(hl + n + 1);
    REQUIRE(b, "oom");
    memcpy(b, hdr, hl);
    if (n)
        memcpy(b + hl, data, n);
    REQUIRE(t_write_file(path, b, hl + n) == 0, "write %s", path);
    free(b);
}

static inline int mount_tmpfs(const char *dir, unsigned long flags, const char *opts)
{
    mkdir(dir, 0755);
    if (mount("tmpfs", dir, "tmpfs", flags, opts) < 0) {
        fprintf(stderr, "note: cannot mount tmpfs on %s (%s)\n", dir, strerror(errno));
        return 0;
    }
    return 1;
}

static inline void unmount_all(void)
{
    if (have_ro && umount2(mnt_ro, MNT_DETACH) == 0)
        have_ro = 0;
    if (have_full && umount2(mnt_full, MNT_DETACH) == 0)
        have_full = 0;
}

static inline void at_exit(void)
{
    unmount_all();
    t_cleanup();
}

static inline int fs_untouched(const char *mnt)
{
    struct statvfs sv;
    return t_count_entries(mnt, "") == 0 && statvfs(mnt, &sv) == 0 && sv.f_bfree == sv.f_blocks;
}

/* Does `trex --version` run with its address space limited to `bytes`? */
static inline int starts_under_limit(unsigned long bytes)
{
    pid_t pid = fork();
    REQUIRE(pid >= 0, "fork: %s", strerror(errno));
    if (pid == 0) {
        struct rlimit rl = {bytes, bytes};
        int nul = open("/dev/null", O_WRONLY);
        if (nul >= 0) {
            dup2(nul, 1);
            dup2(nul, 2);
        }
        if (setrlimit(RLIMIT_AS, &rl) == 0)
            execl(trex, trex, "--version", (char *)NULL);
        _exit(127);
    }
    int st;
    return waitpid(pid, &st, 0) == pid && WIFEXITED(st) && WEXITSTATUS(st) == 0;
}

static double bad_t0;
/* Sets up what main() of the single test did: the binary, the directory,
 * the tmpfs mounts; with `good`, the reference store (27 bricks of 16^3
 * +1 ghost, 2 steps) at P("good"), whose signature bad_done() checks. */
static uint64_t bad_gsig;
static char *bad_good;
static inline char *bad_setup(int argc, char **argv, const char *name, int good)
{
    REQUIRE(argc == 2, "usage: %s PATH-TO-TREX", argv[0]);
    trex = argv[1];
    REQUIRE(access(trex, X_OK) == 0, "%s is not executable", trex);
    D = t_tmpdir(name);
    atexit(at_exit);
    if (system("timeout 5 true >/dev/null 2>&1") == 0)
        snprintf(tmo, sizeof tmo, "timeout -k 5 60 ");
    else
        fprintf(stderr, "note: no 'timeout' command; a hang would not be caught\n");
    snprintf(mnt_ro, sizeof mnt_ro, "%s/ro", D);
    snprintf(mnt_full, sizeof mnt_full, "%s/full", D);
    have_ro = mount_tmpfs(mnt_ro, MS_RDONLY | MS_NOSUID | MS_NODEV, "size=1m");
    have_full = mount_tmpfs(mnt_full, MS_NOSUID | MS_NODEV, "size=2m");
    bad_t0 = now();
    /* a good 16^3 u8 raw file, the input of many cases */
    write_bytes(P("ok.raw"), 16 * 16 * 16, 3);
    if (!good)
        return NULL;
    bad_good = P("good");
    char *a = F("gen ramp --dims 40 --steps 2 --brick 16 -o '%s'", bad_good);
    REQUIRE(run(a) == 0, "gen of the reference store fails: %s", t_last_err);
    bad_gsig = tree_sig(bad_good);
    return bad_good;
}

static inline int bad_done(const char *name)
{
    if (bad_good)
        CHECK(tree_sig(bad_good) == bad_gsig, "the reference store changed");
    unmount_all();
    CHECK(!have_ro && !have_full, "could not unmount the test's tmpfs");
    fprintf(stderr, "%s: %.1f s\n", name, now() - bad_t0);
    return t_done();
}
#endif
