/* A library's parse of a file, tried first in a child process.
 *
 * libhdf5 (under HDF5 and netCDF-4 files) parses metadata that trex cannot
 * check before it: B-trees, object headers, heaps.  A corrupt file can
 * crash it or make it loop.  So the parse runs first in a child; only when
 * the child finishes in time does the caller run it for real (the same
 * code on the same bytes).  A crash or a hang becomes one line naming the
 * file, and the process carries on. */
#include "formats.h"
#include "io_priv.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <poll.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* How long the child may take: TREX_LIB_GUARD_SECONDS, default 60. */
static double guard_seconds(void)
{
    const char *s = getenv("TREX_LIB_GUARD_SECONDS");
    char *end;
    double v = s ? strtod(s, &end) : 0;
    return s && *end == 0 && v > 0 ? v : 60;
}

int trex_lib_guard(const char *path, const char *lib, int (*fn)(void *ctx), void *ctx,
                   struct trex_err *e)
{
    fflush(NULL); /* nothing buffered is written twice */
    pid_t pid = fork();
    if (pid < 0) /* no child to try it in: parse here, as without the guard */
        return 0;
    if (pid == 0) {
        /* a crash kills the child, whatever handlers the process has
         * (a sanitizer's or a fuzzer's would report it as trex's own) */
        static const int sigs[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT,
                                   SIGINT,  SIGTERM, SIGHUP, SIGQUIT};
        for (size_t i = 0; i < sizeof sigs / sizeof sigs[0]; i++)
            signal(sigs[i], SIG_DFL);
        /* the child's own errors are the parent's to report, in its parse */
        int r = fn(ctx);
        _exit(r < 0 ? 2 : 0);
    }
    double limit = guard_seconds();
    int st = 0, pfd = (int)syscall(SYS_pidfd_open, pid, 0);
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        pid_t w = waitpid(pid, &st, WNOHANG);
        if (w == pid)
            break;
        if (w < 0 && errno != EINTR) {
            st = 0; /* no status to read: as if it passed */
            break;
        }
        struct timespec t1;
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double waited = (double)(t1.tv_sec - t0.tv_sec) + (t1.tv_nsec - t0.tv_nsec) * 1e-9;
        if (waited >= limit) {
            kill(pid, SIGKILL);
            while (waitpid(pid, &st, 0) < 0 && errno == EINTR)
                ;
            if (pfd >= 0)
                close(pfd);
            return trex_err_set(e, -EINVAL,
                                "%s: %s did not finish reading the file's metadata in %g s "
                                "(corrupt?)",
                                path, lib, limit);
        }
        int slept;
        if (pfd >= 0) { /* readable when the child ends */
            struct pollfd p = {.fd = pfd, .events = POLLIN};
            slept = poll(&p, 1, (int)((limit - waited) * 1000) + 1);
        } else {
            struct timespec ts = {0, 1000000};
            slept = nanosleep(&ts, NULL);
        }
        if (slept < 0 && errno == EINTR) { /* a signal trex handles: an interrupt */
            kill(pid, SIGKILL);
            while (waitpid(pid, &st, 0) < 0 && errno == EINTR)
                ;
            if (pfd >= 0)
                close(pfd);
            return trex_err_set(e, -EINTR, "%s: interrupted while reading its metadata", path);
        }
    }
    if (pfd >= 0)
        close(pfd);
#if defined(__SANITIZE_ADDRESS__) || defined(TREX_SANITIZED)
    /* a sanitizer found an error in trex's own code in the child: that is
     * trex's bug, not the file's, and must not pass for a corrupt file */
    if (WIFEXITED(st) && WEXITSTATUS(st) == 1) {
        fprintf(stderr, "trex: sanitizer error while parsing %s in the guard's child\n", path);
        abort();
    }
#endif
    if (WIFSIGNALED(st) && (WTERMSIG(st) == SIGINT || WTERMSIG(st) == SIGTERM ||
                            WTERMSIG(st) == SIGHUP || WTERMSIG(st) == SIGQUIT))
        return trex_err_set(e, -EINTR, "%s: interrupted while reading its metadata", path);
    if (WIFSIGNALED(st) || (WIFEXITED(st) && WEXITSTATUS(st) != 0 && WEXITSTATUS(st) != 2))
        return trex_err_set(e, -EINVAL,
                            "%s: %s crashed reading the file's metadata (%s %d): the file is "
                            "corrupt",
                            path, lib, WIFSIGNALED(st) ? "signal" : "exit status",
                            WIFSIGNALED(st) ? WTERMSIG(st) : WEXITSTATUS(st));
    return 0;
}
