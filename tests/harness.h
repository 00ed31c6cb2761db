/* Minimal test harness: one main() per test, exit 0 pass, 1 fail, 77 skip.
 * Header-only so every test is one file. */
#ifndef TREX_HARNESS_H
#define TREX_HARNESS_H

#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define SKIP_CODE 77

/* How much slower a sanitizer build runs: time limits and margins scale by
 * it. */
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define T_SLOW 3.0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define T_SLOW 3.0
#endif
#endif
#ifndef T_SLOW
#define T_SLOW 1.0
#endif

static int t_failures;

#define CHECK(cond, ...)                                                           \
    do {                                                                           \
        if (!(cond)) {                                                             \
            fprintf(stderr, "FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond);        \
            fprintf(stderr, __VA_ARGS__);                                          \
            fputc('\n', stderr);                                                   \
            t_failures++;                                                          \
        }                                                                          \
    } while (0)

#define REQUIRE(cond, ...)                                                         \
    do {                                                                           \
        if (!(cond)) {                                                             \
            fprintf(stderr, "FATAL %s:%d: %s: ", __FILE__, __LINE__, #cond);       \
            fprintf(stderr, __VA_ARGS__);                                          \
            fputc('\n', stderr);                                                   \
            exit(1);                                                               \
        }                                                                          \
    } while (0)

/* CLOCK_MONOTONIC seconds */
static inline double t_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static inline int t_done(void)
{
    if (t_failures)
        fprintf(stderr, "%d check(s) failed\n", t_failures);
    return t_failures ? 1 : 0;
}

static inline char *t_fmt(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static inline char *t_fmt(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *s = NULL;
    if (vasprintf(&s, fmt, ap) < 0)
        s = NULL;
    va_end(ap);
    REQUIRE(s, "out of memory");
    return s;
}

/* Like t_fmt, but owned by the harness and freed at exit: for strings
 * built inline as arguments. */
struct t_str_node {
    struct t_str_node *next;
    char *s;
};
static struct t_str_node *t_strs;
static void t_free_strs(void)
{
    while (t_strs) {
        struct t_str_node *n = t_strs->next;
        free(t_strs->s);
        free(t_strs);
        t_strs = n;
    }
}
#define t_tmp(...) t_keep(t_fmt(__VA_ARGS__))
static inline const char *t_keep(char *s)
{
    struct t_str_node *node = malloc(sizeof *node);
    REQUIRE(node, "out of memory");
    if (!t_strs)
        atexit(t_free_strs);
    node->s = s;
    node->next = t_strs;
    t_strs = node;
    return s;
}

static int t_rm_entry(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)sb;
    (void)ftw;
    if (flag == FTW_DP)
        rmdir(p);
    else
        unlink(p);
    return 0;
}

static inline void t_rm_rf(const char *p) { nftw(p, t_rm_entry, 16, FTW_DEPTH | FTW_PHYS); }

/* A fresh directory under $TMPDIR (or /tmp); removed by t_cleanup(). */
static char t_dir[4096];
static inline const char *t_tmpdir(const char *name)
{
    const char *base = getenv("TMPDIR");
    snprintf(t_dir, sizeof t_dir, "%s/trex-%s-XXXXXX", base && *base ? base : "/tmp", name);
    REQUIRE(mkdtemp(t_dir), "mkdtemp: %s", strerror(errno));
    return t_dir;
}
static inline void t_cleanup(void)
{
    if (t_dir[0] && !getenv("TREX_KEEP_TMP"))
        t_rm_rf(t_dir);
}

/* Run a shell command; returns its exit status (or 128+signal). The
 * command's stderr is captured into t_dir/stderr.txt and echoed. */
static char t_last_err[8192];
static inline int t_run(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static inline int t_run(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *cmd = NULL;
    REQUIRE(vasprintf(&cmd, fmt, ap) >= 0, "oom");
    va_end(ap);
    char *full = t_fmt("(%s) >%s/stdout.txt 2>%s/stderr.txt", cmd, t_dir, t_dir);
    int st = system(full);
    free(full);
    char *ep = t_fmt("%s/stderr.txt", t_dir);
    FILE *f = fopen(ep, "r");
    size_t n = f ? fread(t_last_err, 1, sizeof t_last_err - 1, f) : 0;
    t_last_err[n] = 0;
    if (f)
        fclose(f);
    free(ep);
    int rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    if (getenv("TREX_TEST_VERBOSE"))
        fprintf(stderr, "$ %s -> %d\n%s", cmd, rc, t_last_err);
    free(cmd);
    return rc;
}

static inline int t_write_file(const char *path, const void *buf, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    size_t w = fwrite(buf, 1, n, f);
    return fclose(f) == 0 && w == n ? 0 : -1;
}

static inline void *t_read_file(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    /* one more byte, NUL, so text files can be searched as strings */
    char *buf = malloc((len > 0 ? (size_t)len : 0) + 1);
    if (buf && fread(buf, 1, (size_t)len, f) != (size_t)len) {
        free(buf);
        buf = NULL;
    }
    if (buf)
        buf[len > 0 ? len : 0] = 0;
    fclose(f);
    if (buf && n)
        *n = (size_t)len;
    return buf;
}

static inline int t_exists(const char *p)
{
    struct stat st;
    return lstat(p, &st) == 0;
}

/* Count directory entries (other than . and ..) whose names start with
 * prefix. */
#include <dirent.h>
static inline int t_count_entries(const char *dir, const char *prefix)
{
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    int n = 0;
    struct dirent *de;
    while ((de = readdir(d)))
        if (strcmp(de->d_name, ".") && strcmp(de->d_name, "..") &&
            !strncmp(de->d_name, prefix, strlen(prefix)))
            n++;
    closedir(d);
    return n;
}

/* Simple deterministic PRNG for test data (splitmix64). */
static inline uint64_t t_rand(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* A listing of a whole tree, one sorted line per entry below dir:
 * "relative/path TYPE SIZE HASH" (HASH of a regular file's bytes, FNV-1a),
 * malloc'd; compare two listings to see that nothing changed. */
struct t_tree_acc {
    char **line;
    size_t n, cap, root;
};
static struct t_tree_acc *t_tree_cur;
static int t_tree_entry(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)ftw;
    struct t_tree_acc *a = t_tree_cur;
    if (strlen(p) <= a->root)
        return 0; /* the root itself */
    uint64_t h = 0xcbf29ce484222325ull;
    if (flag == FTW_F && S_ISREG(sb->st_mode)) {
        size_t n = 0;
        unsigned char *b = t_read_file(p, &n);
        for (size_t i = 0; b && i < n; i++)
            h = (h ^ b[i]) * 0x100000001b3ull;
        free(b);
    }
    char type = S_ISDIR(sb->st_mode) ? 'd' : S_ISREG(sb->st_mode) ? 'f' : S_ISLNK(sb->st_mode) ? 'l' : 'o';
    if (a->n == a->cap) {
        a->cap = a->cap ? 2 * a->cap : 64;
        a->line = realloc(a->line, a->cap * sizeof *a->line);
        REQUIRE(a->line, "out of memory");
    }
    a->line[a->n++] = t_fmt("%s %c %lld %016llx", p + a->root + 1, type,
                            type == 'f' ? (long long)sb->st_size : 0LL, (unsigned long long)h);
    return 0;
}
static int t_cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}
static inline char *t_tree_list(const char *dir)
{
    struct t_tree_acc a = {.root = strlen(dir)};
    t_tree_cur = &a;
    if (nftw(dir, t_tree_entry, 16, FTW_PHYS) < 0) {
        t_tree_cur = NULL;
        return t_fmt("(cannot list %s: %s)", dir, strerror(errno));
    }
    t_tree_cur = NULL;
    qsort(a.line, a.n, sizeof *a.line, t_cmp_str);
    size_t len = 1;
    for (size_t i = 0; i < a.n; i++)
        len += strlen(a.line[i]) + 1;
    char *out = malloc(len);
    REQUIRE(out, "out of memory");
    out[0] = 0;
    char *o = out;
    for (size_t i = 0; i < a.n; i++) {
        o += sprintf(o, "%s\n", a.line[i]);
        free(a.line[i]);
    }
    free(a.line);
    return out;
}

/* Starts argv with `env` ("NAME=VALUE" or NULL) added, stdout to /dev/null
 * and stderr to errpath. */
static inline pid_t t_spawn(char *const argv[], const char *env, const char *errpath)
{
    pid_t pid = fork();
    REQUIRE(pid >= 0, "fork: %s", strerror(errno));
    if (pid == 0) {
        signal(SIGINT, SIG_DFL); /* a background parent may have it ignored */
        int fd = open(errpath, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        int nul = open("/dev/null", O_WRONLY);
        if (fd >= 0)
            dup2(fd, 2);
        if (nul >= 0)
            dup2(nul, 1);
        if (env)
            putenv((char *)env);
        execv(argv[0], argv);
        _exit(127);
    }
    return pid;
}

#endif
