/* Small shared helpers of the io module: error text, value types. */
#include "io_priv.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <time.h>

int trex_err_set(struct trex_err *e, int code, const char *fmt, ...)
{
    if (e) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(e->msg, sizeof e->msg, fmt, ap);
        va_end(ap);
    }
    return code;
}

static const struct {
    const char *name;
    size_t size;
} dtypes[TREX_DT_COUNT] = {
    [TREX_DT_U8] = {"u8", 1},   [TREX_DT_I8] = {"i8", 1},
    [TREX_DT_U16] = {"u16", 2}, [TREX_DT_I16] = {"i16", 2},
    [TREX_DT_U32] = {"u32", 4}, [TREX_DT_I32] = {"i32", 4},
    [TREX_DT_F32] = {"f32", 4}, [TREX_DT_F64] = {"f64", 8},
};

size_t trex_dtype_size(enum trex_dtype t)
{
    return (unsigned)t < TREX_DT_COUNT ? dtypes[t].size : 0;
}

const char *trex_dtype_name(enum trex_dtype t)
{
    return (unsigned)t < TREX_DT_COUNT ? dtypes[t].name : "?";
}

int trex_dtype_parse(const char *s, enum trex_dtype *out)
{
    static const struct {
        const char *alias;
        enum trex_dtype t;
    } aliases[] = {
        {"uint8", TREX_DT_U8},   {"uchar", TREX_DT_U8},    {"int8", TREX_DT_I8},
        {"char", TREX_DT_I8},    {"uint16", TREX_DT_U16},  {"ushort", TREX_DT_U16},
        {"int16", TREX_DT_I16},  {"short", TREX_DT_I16},   {"uint32", TREX_DT_U32},
        {"uint", TREX_DT_U32},   {"int32", TREX_DT_I32},   {"int", TREX_DT_I32},
        {"float32", TREX_DT_F32}, {"float", TREX_DT_F32},  {"float64", TREX_DT_F64},
        {"double", TREX_DT_F64},
    };
    for (int i = 0; i < TREX_DT_COUNT; i++)
        if (!strcasecmp(s, dtypes[i].name)) {
            *out = (enum trex_dtype)i;
            return 0;
        }
    for (size_t i = 0; i < sizeof aliases / sizeof aliases[0]; i++)
        if (!strcasecmp(s, aliases[i].alias)) {
            *out = aliases[i].t;
            return 0;
        }
    return -EINVAL;
}

int trex_full_pread(int fd, void *buf, size_t n, uint64_t off)
{
    size_t done = 0;
    while (done < n) {
        ssize_t r = pread(fd, (char *)buf + done, n - done, (off_t)(off + done));
        if (r < 0) {
            if (errno == EINTR)
                continue;
            return -errno;
        }
        if (r == 0)
            return -ENODATA; /* short file */
        done += (size_t)r;
    }
    return 0;
}

int trex_full_pwrite(int fd, const void *buf, size_t n, uint64_t off)
{
    size_t done = 0;
    while (done < n) {
        ssize_t r = pwrite(fd, (const char *)buf + done, n - done, (off_t)(off + done));
        if (r < 0) {
            if (errno == EINTR)
                continue;
            return -errno;
        }
        if (r == 0)
            return -ENOSPC;
        done += (size_t)r;
    }
    return 0;
}

static const char *file_kind(mode_t m)
{
    return S_ISFIFO(m) ? "a FIFO" : S_ISDIR(m) ? "a directory" : S_ISCHR(m) ? "a character device"
         : S_ISBLK(m) ? "a block device" : S_ISSOCK(m) ? "a socket" : "not a plain file";
}

int trex_open_input(const char *path, int extra, struct trex_err *e)
{
    /* O_NONBLOCK: open() of a FIFO without a writer would wait forever.
     * It is cleared again for the regular file (io_uring would otherwise
     * answer -EAGAIN instead of waiting for the device). */
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY | extra);
    if (fd < 0)
        return trex_err_set(e, -errno, "%s: cannot open: %s", path, strerror(errno));
    struct stat st;
    int r = fstat(fd, &st) < 0 ? -errno : 0;
    if (r == 0 && !S_ISREG(st.st_mode))
        r = trex_err_set(e, -ESPIPE, "%s: not a regular file (%s)", path, file_kind(st.st_mode));
    else if (r < 0)
        trex_err_set(e, r, "%s: cannot stat: %s", path, strerror(-r));
    int fl = r == 0 ? fcntl(fd, F_GETFL) : 0;
    if (r == 0 && (fl < 0 || fcntl(fd, F_SETFL, fl & ~O_NONBLOCK) < 0))
        r = trex_err_set(e, -errno, "%s: cannot open: %s", path, strerror(errno));
    if (r < 0) {
        close(fd);
        return r;
    }
    return fd;
}

int trex_read_file(const char *path, size_t max, char **out, size_t *len,
                   struct trex_err *e)
{
    int fd = trex_open_input(path, 0, e);
    if (fd < 0)
        return fd;
    struct stat st;
    if (fstat(fd, &st) < 0) {
        int r = -errno;
        close(fd);
        return trex_err_set(e, r, "%s: cannot stat: %s", path, strerror(-r));
    }
    if ((uint64_t)st.st_size > max) {
        close(fd);
        return trex_err_set(e, -EFBIG, "%s: too large (%lld bytes, limit %zu)", path,
                            (long long)st.st_size, max);
    }
    size_t n = (size_t)st.st_size;
    char *buf = malloc(n + 1);
    if (!buf) {
        close(fd);
        return trex_err_set(e, -ENOMEM, "%s: out of memory", path);
    }
    int r = trex_full_pread(fd, buf, n, 0);
    close(fd);
    if (r < 0) {
        free(buf);
        return trex_err_set(e, r, "%s: read failed: %s", path,
                            r == -ENODATA ? "file shrank while reading" : strerror(-r));
    }
    buf[n] = 0;
    *out = buf;
    *len = n;
    return 0;
}

int trex_mul_u64(uint64_t *out, uint64_t a, uint64_t b)
{
    return __builtin_mul_overflow(a, b, out) ? -EOVERFLOW : 0;
}

#define HUGE_ALIGN (2u << 20)

void *trex_alloc_huge(size_t n)
{
    if (n == 0 || n > SIZE_MAX - HUGE_ALIGN)
        return NULL;
    /* Over-allocate by one huge page and trim, so the start is aligned. */
    size_t len = n + HUGE_ALIGN;
    unsigned char *p = mmap(NULL, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED)
        return NULL;
    uintptr_t a = ((uintptr_t)p + HUGE_ALIGN - 1) & ~(uintptr_t)(HUGE_ALIGN - 1);
    size_t head = a - (uintptr_t)p, tail = len - head - n;
    if (head)
        munmap(p, head);
    if (tail)
        munmap((unsigned char *)a + n, tail);
    madvise((void *)a, n, MADV_HUGEPAGE); /* advice only: fine if refused */
    return (void *)a;
}

void trex_free_huge(void *p, size_t n)
{
    if (p)
        munmap(p, n);
}

double trex_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}
