/* Reading input files: never blocking in open(), whole small files. */
#include "trex_common.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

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

int trex_full_preadv(int fd, struct iovec *iov, int n, uint64_t off)
{
    while (n > 0 && iov->iov_len == 0)
        iov++, n--;
    while (n > 0) {
        ssize_t r = preadv(fd, iov, n, (off_t)off);
        if (r < 0) {
            if (errno == EINTR)
                continue;
            return -errno;
        }
        if (r == 0)
            return -ENODATA;
        off += (uint64_t)r;
        for (size_t k = (size_t)r; n > 0 && (k || iov->iov_len == 0);) {
            size_t step = k < iov->iov_len ? k : iov->iov_len;
            iov->iov_base = (char *)iov->iov_base + step;
            iov->iov_len -= step;
            k -= step;
            if (iov->iov_len == 0)
                iov++, n--;
        }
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

int trex_open_input(const char *path, int extra, uint64_t *size, struct trex_err *e)
{
    if (size)
        *size = 0;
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
    if (size)
        *size = (uint64_t)st.st_size;
    return fd;
}

int trex_read_file(const char *path, size_t max, char **out, size_t *len,
                   struct trex_err *e)
{
    uint64_t size;
    int fd = trex_open_input(path, 0, &size, e);
    if (fd < 0)
        return fd;
    if (size > max) {
        close(fd);
        return trex_err_set(e, -EFBIG, "%s: too large (%llu bytes, limit %zu)", path,
                            (unsigned long long)size, max);
    }
    size_t n = (size_t)size;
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

