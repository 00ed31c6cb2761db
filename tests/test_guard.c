/* The library guard (io/guard.c): a parse that crashes, hangs or fails in
 * the child, and one that passes.  Exit 0: all passed. */
#include "formats.h"
#include "harness.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>


static int crashes(void *p)
{
    (void)p;
    raise(SIGSEGV); /* as a library's wild read ends */
    return 0;
}

static int hangs(void *p)
{
    (void)p;
    for (;;)
        pause();
    return 0;
}

static int fails(void *p)
{
    (void)p;
    return -22;
}

static int passes(void *p)
{
    *(int *)p = 1; /* the child's memory: the parent's stays 0 */
    return 0;
}

int main(void)
{
    struct trex_err e = {0};
    int r = trex_lib_guard("/data/bad.h5", "HDF5", crashes, NULL, &e);
    CHECK(r < 0 && strstr(e.msg, "/data/bad.h5") && strstr(e.msg, "crashed") &&
              strstr(e.msg, "signal 11") && !strchr(e.msg, '\n'),
          "a crash: %d %s", r, e.msg);
    setenv("TREX_LIB_GUARD_SECONDS", "0.3", 1);
    double t0 = t_now();
    memset(&e, 0, sizeof e);
    r = trex_lib_guard("/data/loop.nc", "HDF5", hangs, NULL, &e);
    double dt = t_now() - t0;
    CHECK(r < 0 && strstr(e.msg, "/data/loop.nc") && strstr(e.msg, "did not finish") &&
              strstr(e.msg, "0.3 s"),
          "a hang: %d %s", r, e.msg);
    CHECK(dt >= 0.3 && dt < 5, "a hang ended after %.2f s", dt);
    unsetenv("TREX_LIB_GUARD_SECONDS");
    memset(&e, 0, sizeof e);
    CHECK(trex_lib_guard("/data/err.h5", "HDF5", fails, NULL, &e) == 0 && !e.msg[0],
          "an error in the child is the parent's to meet: %s", e.msg);
    int touched = 0;
    t0 = t_now();
    CHECK(trex_lib_guard("/data/ok.h5", "HDF5", passes, &touched, &e) == 0 && touched == 0,
          "a parse that passes");
    CHECK(t_now() - t0 < 1, "a quick parse took %.3f s", t_now() - t0);
    return t_done();
}
