/* Bad input, damaged stores, unwritable and full destinations, signals:
 * every failure of the trex command must be one line on stderr of the form
 * "trex: <file>: <problem>" naming the offending file, exit 1 or 2 (never a
 * crash, never a hang), and leave nothing behind: no output store, no
 * ".NAME.tmp-PID" / ".NAME.old-PID" directory next to it, no partial export,
 * and inputs byte-identical.
 *
 * usage: test_badinput PATH-TO-TREX.  Mount sub-cases (read-only tmpfs,
 * full tmpfs) need CAP_SYS_ADMIN; they are skipped, with a note, without.
 * All inputs are made here; everything lives under one temporary dir. */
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
static char *keep(char *p)
{
    if (nkept == capkept) {
        capkept = capkept ? 2 * capkept : 256;
        kept = realloc(kept, capkept * sizeof *kept);
        REQUIRE(kept, "out of memory");
    }
    return kept[nkept++] = p;
}
#define F(...) keep(t_fmt(__VA_ARGS__))
static char *P(const char *name) { return F("%s/%s", D, name); }

static int run(const char *args) { return t_run("%s'%s' %s", tmo, trex, args); }

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* A whole file as a NUL-terminated string (t_read_file's is not). */
static char *read_text(const char *path, size_t *n)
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

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

/* The last command failed the way the project rule says: exit 1 or 2, one
 * line "trex: ...", naming `file` (and containing `what`, if not NULL). */
static void expect_fail(int line, int strict, const char *label, int rc, const char *file,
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
static int tree_entry(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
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
static int leftovers(const char *parent, const char *name)
{
    char *p = F("%s/%s", parent, name), *a = F(".%s.tmp-", name),
         *b = F(".%s.old-", name);
    return t_exists(p) + t_count_entries(parent, a) + t_count_entries(parent, b);
}
#define EXPECT_CLEAN(label, parent, name)                                              \
    CHECK(leftovers(parent, name) == 0, "%s: '%s' or a temporary of it is left in %s", \
          label, name, parent)

static void flip_byte(const char *path, off_t off)
{
    int fd = open(path, O_RDWR);
    REQUIRE(fd >= 0, "open %s: %s", path, strerror(errno));
    unsigned char c;
    REQUIRE(pread(fd, &c, 1, off) == 1, "pread %s", path);
    c ^= 0x5a;
    REQUIRE(pwrite(fd, &c, 1, off) == 1, "pwrite %s", path);
    close(fd);
}

static void cp_tree(const char *from, const char *to)
{
    t_rm_rf(to);
    REQUIRE(t_run("cp -a '%s' '%s'", from, to) == 0, "cp -a %s %s failed", from, to);
}

static void write_f32_volume(const char *path, uint32_t n, unsigned seed)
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

static void write_bytes(const char *path, size_t n, unsigned seed)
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
static void *gzip_bytes(const void *data, size_t n, size_t *outlen)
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
static void write_nrrd(const char *path, const char *hdr, const void *data, size_t n)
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

static int mount_tmpfs(const char *dir, unsigned long flags, const char *opts)
{
    mkdir(dir, 0755);
    if (mount("tmpfs", dir, "tmpfs", flags, opts) < 0) {
        fprintf(stderr, "note: cannot mount tmpfs on %s (%s)\n", dir, strerror(errno));
        return 0;
    }
    return 1;
}

static void unmount_all(void)
{
    if (have_ro && umount2(mnt_ro, MNT_DETACH) == 0)
        have_ro = 0;
    if (have_full && umount2(mnt_full, MNT_DETACH) == 0)
        have_full = 0;
}

static void at_exit(void)
{
    unmount_all();
    t_cleanup();
}

static int fs_untouched(const char *mnt)
{
    struct statvfs sv;
    return t_count_entries(mnt, "") == 0 && statvfs(mnt, &sv) == 0 && sv.f_bfree == sv.f_blocks;
}

/* Does `trex --version` run with its address space limited to `bytes`? */
static int starts_under_limit(unsigned long bytes)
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

/* ---- 1. raw input ------------------------------------------------------ */

static void test_raw(void)
{
    char *shortf = P("short.raw"), *longf = P("long.raw"), *okf = P("ok.raw");
    write_bytes(shortf, 16 * 16 * 16 - 1, 1);
    write_bytes(longf, 16 * 16 * 16 + 1, 2);
    write_bytes(okf, 16 * 16 * 16, 3);
    uint64_t s1 = file_sig(shortf), s2 = file_sig(longf);
    char *a;

    a = F("convert '%s' --dims 16,16,16 --type u8 -o '%s/r1'", shortf, D);
    EXPECT_FAIL("raw short", run(a), shortf, "truncated");
    EXPECT_CLEAN("raw short", D, "r1");
    /* short by a whole plane, 16-bit */
    a = F("convert '%s' --dims 16,16,8 --type u16 -o '%s/r1'", shortf, D);
    EXPECT_FAIL("raw short u16", run(a), shortf, "bytes");
    EXPECT_CLEAN("raw short u16", D, "r1");
    a = F("convert '%s' --dims 16,16,16 --type u8 -o '%s/r1'", longf, D);
    EXPECT_FAIL("raw long", run(a), longf, "bytes");
    EXPECT_CLEAN("raw long", D, "r1");
    /* a bad file after a good one is still named */
    a = F("convert '%s' '%s' --dims 16,16,16 --type u8 -o '%s/r1'", okf, longf, D);
    EXPECT_FAIL("raw second long", run(a), longf, "bytes");
    EXPECT_CLEAN("raw second long", D, "r1");
    a = F("convert '%s' --header-bytes 2 --dims 16,16,16 --type u8 -o '%s/r1'", okf, D);
    EXPECT_FAIL("raw header-bytes", run(a), okf, "header");
    EXPECT_CLEAN("raw header-bytes", D, "r1");
    a = F("convert '%s/nonexistent.raw' --dims 16,16,16 --type u8 -o '%s/r1'", D, D);
    EXPECT_FAIL("raw missing", run(a), "nonexistent.raw", NULL);
    EXPECT_CLEAN("raw missing", D, "r1");

    /* Overflow: must be refused by arithmetic, not by a failing malloc, so
     * run it with a small address-space limit and insist on the message.
     * Sanitizer builds cannot start under such a limit; their allocator
     * aborts on absurd sizes instead, which fails the exit-status check. */
    const char *ulim = "ulimit -v 262144; ";
    if (!starts_under_limit(262144ul << 10)) {
        fprintf(stderr, "note: trex does not start under 'ulimit -v' (sanitizer build?); "
                        "overflow cases run without the limit\n");
        ulim = "";
    }
    static const char *const ovf[] = {
        "--dims 4294967295,4294967295,4294967295 --type f64",
        "--dims 4294967295x4294967295x4294967295 --type u8",
        "--dims 4294967295,4294967295,2 --type f64",
        "--dims 1048576,1048576,1048576 --type f64", /* 2^63: fits; size mismatch */
        "--dims 4294967295,4294967295,1 --type u8",  /* fits; size mismatch */
    };
    for (size_t i = 0; i < sizeof ovf / sizeof ovf[0]; i++) {
        char *l = F("raw dims %s", ovf[i]);
        int rc = t_run("%s%s'%s' convert '%s' %s -o '%s/r1'", ulim, tmo, trex, okf,
                       ovf[i], D);
        EXPECT_FAIL(l, rc, okf, i < 3 ? "overflow" : "bytes");
        CHECK(!strstr(t_last_err, "memory"), "%s: ran out of memory: %s", l, t_last_err);
        EXPECT_CLEAN(l, D, "r1");
    }
    /* gen with absurd dims: named after the store it would write */
    EXPECT_FAIL("gen huge dims",
                t_run("%s%s'%s' gen box --dims 4294967295 -o '%s/r1'", ulim, tmo,
                      trex, D),
                "r1", NULL);
    EXPECT_CLEAN("gen huge dims", D, "r1");

    CHECK(file_sig(shortf) == s1 && file_sig(longf) == s2, "raw inputs were modified");
}

/* ---- 2. NRRD ----------------------------------------------------------- */

static char *n1_path(void)
{
    static char p[4200];
    snprintf(p, sizeof p, "%s/n1", D);
    return p;
}

static void test_nrrd(void)
{
    enum { N = 32 };
    size_t nvox = N * N * N;
    unsigned char *vox = malloc(nvox);
    REQUIRE(vox, "oom");
    uint64_t s = 7;
    for (size_t i = 0; i < nvox; i++)
        vox[i] = (unsigned char)(t_rand(&s) & 0x3f); /* compressible */
    size_t gzlen;
    unsigned char *gz = gzip_bytes(vox, nvox, &gzlen);
    REQUIRE(gzlen > 200, "gzip output too short (%zu)", gzlen);

    static const char hdr_u8[] = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\n"
                                 "encoding: raw\n\n";
    static const char hdr_u8_gz[] = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\n"
                                    "encoding: gzip\n\n";
    struct {
        const char *label, *file, *hdr;
        const void *data;
        size_t n;
        const char *what;
    } cases[] = {
        {"nrrd garbage", "garbage.nrrd", "this is not a volume\nat all\n\n", vox, 100, "NRRD"},
        {"nrrd empty", "empty.nrrd", "", NULL, 0, "empty"},
        {"nrrd bad magic", "magic.nrrd",
         "NRRD0009\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: raw\n\n", vox, nvox,
         "NRRD"},
        {"nrrd no blank line", "noend.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: raw\n", NULL, 0,
         NULL},
        {"nrrd bad field", "field.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: raw\nbogus: 1\n\n",
         vox, nvox, "bogus"},
        {"nrrd missing sizes", "nosizes.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nencoding: raw\n\n", vox, nvox, "sizes"},
        {"nrrd ascii", "ascii.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: ascii\n\n",
         "1 2 3 4 5 6 7 8\n", 16, "ascii"},
        {"nrrd int64", "int64.nrrd",
         "NRRD0004\ntype: int64\ndimension: 3\nsizes: 2 2 2\nendian: little\n"
         "encoding: raw\n\n",
         vox, 64, "64"},
        {"nrrd dimension 2", "dim2.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 32 32\nencoding: raw\n\n", vox, 1024,
         "dimension"},
        {"nrrd sizes overflow", "ovf.nrrd",
         "NRRD0004\ntype: double\ndimension: 3\nsizes: 2147483648 2147483648 2147483648\n"
         "endian: little\nencoding: raw\n\n",
         vox, 64, "overflow"},
        {"nrrd lies (attached)", "lies.nrrd", hdr_u8, vox, nvox - N * N, "bytes"},
        {"nrrd lies by one byte", "lies1.nrrd", hdr_u8, vox, nvox - 1, "bytes"},
        {"nrrd too much data", "more.nrrd", hdr_u8, vox, 1, "bytes"}, /* patched below */
        {"nrrd gzip truncated", "gztrunc.nrrd", hdr_u8_gz, gz, gzlen / 2, "gzip"},
        {"nrrd gzip lies", "gzlies.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 33\nencoding: gzip\n\n", gz, gzlen,
         "gzip"},
        {"nrrd gzip missing trailer", "gztrail.nrrd", hdr_u8_gz, gz, gzlen - 8, "gzip"},
        {"nrrd gzip is not gzip", "gznot.nrrd", hdr_u8_gz, vox, nvox, "not gzip"},
        {"nrrd gzip longer than the header says", "gzlong.nrrd",
         "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 31\nencoding: gzip\n\n", gz, gzlen,
         "longer"},
    };
    /* "too much data": whole volume plus a spare plane */
    unsigned char *more = calloc(nvox + N * N, 1);
    REQUIRE(more, "oom");
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        if (!strcmp(cases[i].file, "more.nrrd")) {
            cases[i].data = more;
            cases[i].n = nvox + N * N;
        }

    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *f = P(cases[i].file);
        write_nrrd(f, cases[i].hdr, cases[i].data, cases[i].n);
        uint64_t sig = file_sig(f);
        char *a = F("convert '%s' -o '%s/n1'", f, D);
        EXPECT_FAIL(cases[i].label, run(a), f, cases[i].what);
        EXPECT_CLEAN(cases[i].label, D, "n1");
        /* the same with a given range: the conversion pass meets the problem */
        a = F("convert '%s' --range 0:255 -o '%s/n1'", f, D);
        EXPECT_FAIL(cases[i].label, run(a), f, cases[i].what);
        EXPECT_CLEAN(cases[i].label, D, "n1");
        CHECK(file_sig(f) == sig, "%s: input was modified", cases[i].label);
        t_rm_rf(n1_path());
    }

    /* gzip data corrupted in the middle (bad deflate data or CRC) */
    {
        unsigned char *bad = malloc(gzlen);
        REQUIRE(bad, "oom");
        memcpy(bad, gz, gzlen);
        for (size_t k = gzlen / 2; k < gzlen / 2 + 16; k++)
            bad[k] ^= 0xa5;
        char *f = P("gzcorrupt.nrrd");
        write_nrrd(f, hdr_u8_gz, bad, gzlen);
        char *a = F("convert '%s' -o '%s/n1'", f, D);
        EXPECT_FAIL("nrrd gzip corrupted", run(a), f, "gzip");
        EXPECT_CLEAN("nrrd gzip corrupted", D, "n1");
        free(bad);
    }

    /* detached header: the data file is short, too long, or missing; the
     * error names the data file */
    {
        char *nh = P("det.nhdr"), *dat = P("det.raw");
        write_nrrd(nh,
                   "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: raw\n"
                   "data file: det.raw\n",
                   NULL, 0);
        struct {
            const char *label;
            size_t n;
        } dc[] = {{"nrrd detached short", nvox / 2}, {"nrrd detached long", nvox + 5}};
        for (int k = 0; k < 2; k++) {
            write_nrrd(dat, "", k ? more : vox, dc[k].n);
            char *a = F("convert '%s' -o '%s/n1'", nh, D);
            EXPECT_FAIL(dc[k].label, run(a), dat, "bytes");
            EXPECT_CLEAN(dc[k].label, D, "n1");
        }
        unlink(dat);
        char *a = F("convert '%s' -o '%s/n1'", nh, D);
        EXPECT_FAIL("nrrd detached missing", run(a), dat, NULL);
        EXPECT_CLEAN("nrrd detached missing", D, "n1");
        /* detached gzip, truncated */
        char *nhg = P("detgz.nhdr"), *datg = P("detgz.raw.gz");
        write_nrrd(nhg,
                   "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 32 32 32\nencoding: gzip\n"
                   "data file: detgz.raw.gz\n\n",
                   NULL, 0);
        write_nrrd(datg, "", gz, gzlen / 3);
        a = F("convert '%s' -o '%s/n1'", nhg, D);
        EXPECT_FAIL("nrrd detached gzip truncated", run(a), datg, "gzip");
        EXPECT_CLEAN("nrrd detached gzip truncated", D, "n1");
    }
    /* sanity: the good gzip file converts (so the failures above are real) */
    {
        char *f = P("good.nrrd");
        write_nrrd(f, hdr_u8_gz, gz, gzlen);
        char *a = F("convert '%s' -o '%s/n1'", f, D);
        CHECK(run(a) == 0, "good gzip NRRD does not convert: %s", t_last_err);
        a = F("verify '%s/n1'", D);
        CHECK(run(a) == 0, "good gzip NRRD store does not verify: %s", t_last_err);
        char *st = P("n1");
        t_rm_rf(st);
    }
    free(more);
    free(gz);
    free(vox);
}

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

/* ---- 5. and 6. unwritable and full destinations ------------------------ */

static void test_stripes(void)
{
    char *nonexist = P("no/such/dir"), *afile = P("afile"), *okdir = P("okdir");
    REQUIRE(t_write_file(afile, "unrelated\n", 10) == 0, "write");
    mkdir(okdir, 0755);
    char *in = P("ok.raw"); /* from test_raw */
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
        {"export bad type", good, "-t 0 --type f64", "--type", "'f64'", 1},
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
    REQUIRE(argc == 2, "usage: %s PATH-TO-TREX", argv[0]);
    trex = argv[1];
    REQUIRE(access(trex, X_OK) == 0, "%s is not executable", trex);
    D = t_tmpdir("badinput");
    atexit(at_exit);
    if (system("timeout 5 true >/dev/null 2>&1") == 0)
        snprintf(tmo, sizeof tmo, "timeout -k 5 60 ");
    else
        fprintf(stderr, "note: no 'timeout' command; a hang would not be caught\n");
    snprintf(mnt_ro, sizeof mnt_ro, "%s/ro", D);
    snprintf(mnt_full, sizeof mnt_full, "%s/full", D);
    have_ro = mount_tmpfs(mnt_ro, MS_RDONLY | MS_NOSUID | MS_NODEV, "size=1m");
    have_full = mount_tmpfs(mnt_full, MS_NOSUID | MS_NODEV, "size=2m");

    double t0 = now();
    /* the reference store: 27 bricks of 16^3 (+1 ghost), 2 steps */
    char *good = P("good");
    char *a = F("gen ramp --dims 40 --steps 2 --brick 16 -o '%s'", good);
    REQUIRE(run(a) == 0, "gen of the reference store fails: %s", t_last_err);
    uint64_t gsig = tree_sig(good);

    test_raw();
    test_nrrd();
    test_stores(good);
    test_stripes();
    test_full();
    test_existing(good);
    test_export(good);
    test_signals();

    CHECK(tree_sig(good) == gsig, "the reference store changed");
    unmount_all();
    CHECK(!have_ro && !have_full, "could not unmount the test's tmpfs");
    fprintf(stderr, "test_badinput: %.1f s\n", now() - t0);
    return t_done();
}
