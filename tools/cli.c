#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

atomic_int cli_interrupted;

int cli_quiet_rank;
char cli_last_error[512];

int cli_error(const char *fmt, ...)
{
    va_list ap;
    if (cli_quiet_rank) { /* another rank than 0: its errors reach rank 0 (ranks_agree) */
        va_start(ap, fmt);
        vsnprintf(cli_last_error, sizeof cli_last_error, fmt, ap);
        va_end(ap);
        return 1;
    }
    va_start(ap, fmt);
    fputs("trex: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return 1;
}

void cli_usage(FILE *f, const char *head, void (*mid)(FILE *), const char *tail)
{
    if (cli_quiet_rank)
        return;
    fputs(head, f);
    if (mid)
        mid(f);
    fputs(tail, f);
}

void cli_warn(const char *fmt, ...)
{
    if (cli_quiet_rank)
        return;
    va_list ap;
    va_start(ap, fmt);
    fputs("trex: warning: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

int parse_u64(const char *s, uint64_t *out)
{
    char *end;
    if (!s || !*s || *s == '-' || *s == '+')
        return -EINVAL;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end)
        return -EINVAL;
    *out = v;
    return 0;
}

int parse_size(const char *s, int frac_ok, uint64_t *out)
{
    char *end;
    if (!s || !*s || *s == '-' || *s == '+')
        return -EINVAL;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || !(v >= 0))
        return -EINVAL;
    double mul = 1;
    switch (*end) {
    case 'k': case 'K': mul = 1024.0; end++; break;
    case 'm': case 'M': mul = 1048576.0; end++; break;
    case 'g': case 'G': mul = 1073741824.0; end++; break;
    case 't': case 'T': mul = 1099511627776.0; end++; break;
    default: break;
    }
    if (*end == 'i' && mul > 1)
        end++;
    if (*end == 'b' || *end == 'B')
        end++;
    if (*end)
        return -EINVAL;
    double b = v * mul;
    if (b >= 18446744073709551615.0)
        return -EINVAL;
    uint64_t n = (uint64_t)b;
    if (!frac_ok && (double)n != b)
        return -EINVAL;
    *out = n;
    return 0;
}

int parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out)
{
    uint64_t v;
    if (parse_u64(s, &v) < 0 || v < lo || v > hi)
        return -EINVAL;
    *out = (uint32_t)v;
    return 0;
}

int parse_double(const char *s, double *out)
{
    char *end;
    if (!s || !*s)
        return -EINVAL;
    errno = 0;
    double v = strtod(s, &end);
    if (*end || !isfinite(v))
        return -EINVAL;
    *out = v;
    return 0;
}

int parse_dims(const char *s, uint32_t dims[3])
{
    char buf[128];
    if (strlen(s) >= sizeof buf)
        return -EINVAL;
    strcpy(buf, s);
    char *parts[4];
    int n = 0;
    for (char *t = strtok(buf, "x,X"); t && n < 4; t = strtok(NULL, "x,X"))
        parts[n++] = t;
    if (n != 1 && n != 3)
        return -EINVAL;
    for (int a = 0; a < 3; a++)
        if (parse_u32(parts[n == 1 ? 0 : a], 1, UINT32_MAX, &dims[a]) < 0)
            return -EINVAL;
    return 0;
}

int cli_path_arg(const char *opt, const char *arg)
{
    if (arg && *arg)
        return 0;
    cli_error("%s: expected a path, got ''", opt);
    return -1;
}

int parse_doubles(const char *s, double *v, int count)
{
    char buf[512];
    if (strlen(s) >= sizeof buf)
        return -EINVAL;
    strcpy(buf, s);
    char *save = NULL;
    int n = 0;
    for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
        if (n >= count || parse_double(t, &v[n]) < 0)
            return -EINVAL;
        n++;
    }
    return n == count ? 0 : -EINVAL;
}

int parse_vec3(const char *s, double v[3]) { return parse_doubles(s, v, 3); }

int parse_range(const char *s, double *lo, double *hi)
{
    /* The separator is the first ':' that is not a sign or exponent part. */
    const char *c = strchr(s + (*s == '-' ? 1 : 0), ':');
    if (!c)
        return -EINVAL;
    char a[128];
    size_t n = (size_t)(c - s);
    if (n == 0 || n >= sizeof a)
        return -EINVAL;
    memcpy(a, s, n);
    a[n] = 0;
    if (parse_double(a, lo) < 0 || parse_double(c + 1, hi) < 0 || !(*lo <= *hi))
        return -EINVAL;
    return 0;
}

int split_list(const char *s, char **out, int max)
{
    int n = 0;
    const char *p = s;
    while (*p) {
        const char *c = strchr(p, ',');
        size_t l = c ? (size_t)(c - p) : strlen(p);
        if (l == 0 || n >= max) {
            while (n > 0)
                free(out[--n]);
            return -EINVAL;
        }
        out[n] = strndup(p, l);
        if (!out[n]) {
            while (n > 0)
                free(out[--n]);
            return -ENOMEM;
        }
        n++;
        p += l;
        if (*p == ',')
            p++;
    }
    return n;
}

static void on_signal(int sig)
{
    int none = 0; /* the first signal is the one the exit status names */
    atomic_compare_exchange_strong(&cli_interrupted, &none, sig);
}

int cli_stdout_close(void)
{
    int bad = ferror(stdout);
    errno = 0;
    if (fclose(stdout) != 0 || bad) {
        int err = errno ? errno : EIO;
        fprintf(stderr, "trex: standard output: write failed: %s\n", strerror(err));
        return -1;
    }
    return 0;
}

void cli_catch_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
}

void progress_init(struct progress *p, const char *what)
{
    p->tty = isatty(STDERR_FILENO);
    p->t0 = trex_now();
    p->last = 0;
    p->what = what;
}

void progress_update(struct progress *p, uint64_t done, uint64_t total, uint64_t bytes)
{
    if (!p->tty)
        return;
    double t = trex_now();
    if (t - p->last < 0.2 && done < total)
        return;
    p->last = t;
    double el = t - p->t0, frac = total ? (double)done / (double)total : 1;
    int w = 30, fill = (int)(frac * w);
    char bar[64];
    for (int i = 0; i < w; i++)
        bar[i] = i < fill ? '#' : '.';
    bar[w] = 0;
    double eta = frac > 0 ? el / frac - el : 0;
    fprintf(stderr, "\r%s [%s] %5.1f%%  %7.1f MB/s  ETA %4.0fs ", p->what, bar, 100 * frac,
            el > 0 ? bytes / el / 1e6 : 0.0, eta);
}

void progress_cb(void *ctx, uint64_t done, uint64_t total, uint64_t bytes)
{
    progress_update(ctx, done, total, bytes);
}

void progress_done(struct progress *p)
{
    if (p->tty)
        fputs("\r\033[K", stderr);
}

int cli_should_stop(void *ctx)
{
    (void)ctx;
    return atomic_load(&cli_interrupted) != 0;
}

unsigned cli_allowed_cpus(void)
{
    cpu_set_t set;
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0)
        n = CPU_COUNT(&set); /* (taskset, a cpuset, mpirun's binding) */
    return n < 1 ? 1 : (unsigned)n;
}

unsigned cli_default_threads(void)
{
    unsigned n = cli_allowed_cpus();
    return n > 64 ? 64 : n;
}

void cli_raise_nofile(void)
{
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur < rl.rlim_max) {
        rl.rlim_cur = rl.rlim_max;
        setrlimit(RLIMIT_NOFILE, &rl);
    }
}

/* The length of the well-formed UTF-8 sequence at s (RFC 3629: no
 * overlong forms, no surrogates, nothing past U+10FFFF), or 0. */
static size_t utf8_len(const unsigned char *s)
{
    unsigned char c = s[0];
    size_t n = c < 0x80 ? 1 : c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3
             : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
    if (n <= 1)
        return n;
    unsigned char lo = 0x80, hi = 0xbf; /* the second byte's range */
    if (c == 0xe0)
        lo = 0xa0;
    else if (c == 0xed)
        hi = 0x9f;
    else if (c == 0xf0)
        lo = 0x90;
    else if (c == 0xf4)
        hi = 0x8f;
    if (s[1] < lo || s[1] > hi)
        return 0;
    for (size_t i = 2; i < n; i++)
        if (s[i] < 0x80 || s[i] > 0xbf)
            return 0;
    return n;
}

void cli_json_str(FILE *f, const char *str)
{
    const unsigned char *s = (const unsigned char *)str;
    fputc('"', f);
    while (*s) {
        size_t n = utf8_len(s);
        if (n == 0) { /* a byte that is not UTF-8 (a file name's, say) */
            fputs("\\ufffd", f);
            s++;
        } else if (*s == '"' || *s == '\\') {
            fprintf(f, "\\%c", *s++);
        } else if (*s < 0x20 || *s == 0x7f) {
            fprintf(f, "\\u%04x", *s++);
        } else {
            fwrite(s, 1, n, f);
            s += n;
        }
    }
    fputc('"', f);
}

/* Outputs are stdio streams over a file descriptor that remember the first
 * write error (fopencookie), so that a full disk is reported as "No space
 * left on device" however long ago the failing write was buffered. */
struct out_ck {
    int fd, err;
    FILE *f;
    struct out_ck *next;
};
static struct out_ck *outs; /* the open outputs (the main thread's) */

static ssize_t out_write(void *c, const char *buf, size_t n)
{
    struct out_ck *o = c;
    size_t done = 0;
    while (done < n) {
        ssize_t w = write(o->fd, buf + done, n - done);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0) {
            if (!o->err)
                o->err = w < 0 ? errno : ENOSPC;
            return done ? (ssize_t)done : -1;
        }
        done += (size_t)w;
    }
    return (ssize_t)done;
}

static int out_close(void *c)
{
    struct out_ck *o = c;
    if (fsync(o->fd) < 0 && !o->err && errno != EINVAL)
        o->err = errno;
    if (close(o->fd) < 0 && !o->err)
        o->err = errno;
    return o->err ? -1 : 0;
}

FILE *cli_out_open(const char *path, char **tmp)
{
    *tmp = NULL;
    struct out_ck *o = calloc(1, sizeof *o);
    if (!o || asprintf(tmp, "%s.tmp-%d", path, (int)getpid()) < 0) {
        free(o);
        *tmp = NULL;
        cli_error("%s: out of memory", path);
        return NULL;
    }
    o->fd = open(*tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    cookie_io_functions_t io = {.write = out_write, .close = out_close};
    FILE *f = o->fd < 0 ? NULL : fopencookie(o, "w", io);
    if (!f) {
        cli_error("%s: cannot write: %s", path, strerror(errno));
        if (o->fd >= 0) {
            close(o->fd);
            unlink(*tmp);
        }
        free(o);
        free(*tmp);
        *tmp = NULL;
        return NULL;
    }
    o->f = f;
    o->next = outs;
    outs = o;
    return f;
}

int cli_out_commit(FILE *f, char *tmp, const char *path, int ok)
{
    struct out_ck **pp = &outs, *o = NULL;
    for (; *pp; pp = &(*pp)->next)
        if ((*pp)->f == f) {
            o = *pp;
            *pp = o->next;
            break;
        }
    int bad = ferror(f) != 0;
    errno = 0;
    int closed = fclose(f) == 0;
    int err = o && o->err ? o->err : errno ? errno : EIO;
    free(o);
    int rc = 0;
    if (ok && !bad && closed && rename(tmp, path) < 0)
        err = errno, closed = 0;
    if (!ok || bad || !closed) {
        if (ok)
            cli_error("%s: cannot write: %s", path, strerror(err));
        unlink(tmp);
        rc = -1;
    }
    free(tmp);
    return rc;
}
