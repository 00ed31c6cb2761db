/* The OSMesa back end of the GL context table: Mesa's off-screen GL
 * (llvmpipe on a machine without a GPU), opened with dlopen on first use.
 *
 * The few OSMesa names are declared here, with the values of Mesa's
 * GL/osmesa.h, so that building trex needs no GL headers beyond
 * glcorearb.h and running it needs libOSMesa only when the slicer draws.
 * TREX_OSMESA names another library file (tests: one that is not there). */
#include "gl_priv.h"

#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define OSMESA_FORMAT 0x22
#define OSMESA_DEPTH_BITS 0x30
#define OSMESA_STENCIL_BITS 0x31
#define OSMESA_ACCUM_BITS 0x32
#define OSMESA_PROFILE 0x33
#define OSMESA_CORE_PROFILE 0x34
#define OSMESA_CONTEXT_MAJOR_VERSION 0x36
#define OSMESA_CONTEXT_MINOR_VERSION 0x37

typedef void *(*create_fn)(const int *attribs, void *share);
typedef void (*destroy_fn)(void *ctx);
typedef unsigned char (*make_current_fn)(void *ctx, void *buf, unsigned type, int w, int h);
typedef void (*(*proc_fn)(const char *name))(void);

static struct {
    pthread_once_t once;
    int rc;
    char why[256];
    void *lib;
    create_fn create;
    destroy_fn destroy;
    make_current_fn make_current;
    proc_fn proc;
} osm = {.once = PTHREAD_ONCE_INIT};

/* A context and the 1x1 buffer OSMesa wants bound with it (trex draws
 * into framebuffer objects of its own). */
struct osm_ctx {
    void *ctx;
    unsigned char buf[16];
};

static void osm_open_once(void)
{
    const char *names[] = {getenv("TREX_OSMESA"), "libOSMesa.so.8", "libOSMesa.so.6"};
    const char *err = "";
    for (size_t i = 0; i < 3 && !osm.lib; i++) {
        if (!names[i] || (i > 0 && names[0]))
            continue; /* TREX_OSMESA, when set, is the only one tried */
        osm.lib = dlopen(names[i], RTLD_NOW | RTLD_LOCAL);
        if (!osm.lib)
            err = dlerror();
    }
    if (!osm.lib) {
        snprintf(osm.why, sizeof osm.why, "OSMesa: %s", err);
        osm.rc = -ENOSYS;
        return;
    }
    /* dlsym returns functions as data pointers (POSIX) */
    *(void **)&osm.create = dlsym(osm.lib, "OSMesaCreateContextAttribs");
    *(void **)&osm.destroy = dlsym(osm.lib, "OSMesaDestroyContext");
    *(void **)&osm.make_current = dlsym(osm.lib, "OSMesaMakeCurrent");
    *(void **)&osm.proc = dlsym(osm.lib, "OSMesaGetProcAddress");
    if (!osm.create || !osm.destroy || !osm.make_current || !osm.proc) {
        snprintf(osm.why, sizeof osm.why,
                 "OSMesa: the library lacks OSMesaCreateContextAttribs (Mesa 11.2 or later)");
        osm.rc = -ENOSYS;
    }
}

static int osm_open(char *why, size_t len)
{
    pthread_once(&osm.once, osm_open_once);
    if (osm.rc)
        snprintf(why, len, "%s", osm.why);
    return osm.rc;
}

static void *osm_create(void *share, char *why, size_t len)
{
    static const int attribs[] = {OSMESA_FORMAT, 0x1908 /* GL_RGBA */, OSMESA_DEPTH_BITS, 0,
                                  OSMESA_STENCIL_BITS, 0, OSMESA_ACCUM_BITS, 0,
                                  OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                                  OSMESA_CONTEXT_MAJOR_VERSION, 3,
                                  OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
    struct osm_ctx *c = calloc(1, sizeof *c);
    if (!c) {
        snprintf(why, len, "out of memory");
        return NULL;
    }
    c->ctx = osm.create(attribs, share ? ((struct osm_ctx *)share)->ctx : NULL);
    if (!c->ctx) {
        snprintf(why, len, "OSMesa: no OpenGL 3.3 core context");
        free(c);
        return NULL;
    }
    return c;
}

static int osm_make_current(void *ctx)
{
    struct osm_ctx *c = ctx;
    if (!c)
        return osm.make_current(NULL, NULL, 0, 0, 0) ? 0 : -EIO;
    return osm.make_current(c->ctx, c->buf, 0x1401 /* GL_UNSIGNED_BYTE */, 1, 1) ? 0 : -EIO;
}

static void osm_destroy(void *ctx)
{
    struct osm_ctx *c = ctx;
    if (!c)
        return;
    osm.destroy(c->ctx);
    free(c);
}

static void (*osm_proc(const char *name))(void) { return osm.proc(name); }

static const char *osm_device(void) { return "OSMesa"; }

const struct trex_glctx_ops trex_glctx_osmesa = {
    .name = "osmesa",
    .open = osm_open,
    .create = osm_create,
    .make_current = osm_make_current,
    .destroy = osm_destroy,
    .proc = osm_proc,
    .device = osm_device,
};
