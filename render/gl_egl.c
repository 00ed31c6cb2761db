/* The EGL back end of the GL context table: a GPU without a display
 * (EGL_EXT_platform_device), libEGL opened with dlopen on first use.
 *
 * Contexts are OpenGL 3.3 core, made current with no surface
 * (EGL_KHR_surfaceless_context: trex draws into framebuffer objects of
 * its own).  Devices are enumerated with EGL_EXT_device_enumeration; the
 * first that is not Mesa's software device (EGL_MESA_device_software) is
 * used, or TREX_EGL_DEVICE=N (the software device too, for tests).
 * TREX_EGL names another library file (tests: one that is not there). */
#include "gl_priv.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_DEVICES 16

static struct {
    pthread_once_t once;
    int rc;
    char why[256];
    char device[160];
    void *lib;
    EGLDisplay dpy;
    PFNEGLGETPROCADDRESSPROC get_proc;
    PFNEGLCREATECONTEXTPROC create;
    PFNEGLDESTROYCONTEXTPROC destroy;
    PFNEGLMAKECURRENTPROC make_current;
    PFNEGLGETERRORPROC get_error;
} egl = {.once = PTHREAD_ONCE_INIT};

static int fail(const char *fmt, const char *arg)
{
    snprintf(egl.why, sizeof egl.why, fmt, arg);
    egl.rc = -ENOSYS;
    return -ENOSYS;
}

static int has(const char *list, const char *ext)
{
    size_t n = strlen(ext);
    for (const char *p = list ? strstr(list, ext) : NULL; p; p = strstr(p + n, ext))
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == 0))
            return 1;
    return 0;
}

/* dlsym returns functions as data pointers (POSIX) */
#define SYM(dst, name) (*(void **)&(dst) = dlsym(egl.lib, name))

/* Opens libEGL and the device's display into egl: 0, or -ENOSYS with
 * egl.why set (fail). */
static int egl_load(void)
{
    const char *name = getenv("TREX_EGL") ? getenv("TREX_EGL") : "libEGL.so.1";
    if (!(egl.lib = dlopen(name, RTLD_NOW | RTLD_LOCAL)))
        return fail("EGL: %s", dlerror());
    PFNEGLQUERYSTRINGPROC query_string;
    PFNEGLINITIALIZEPROC initialize;
    PFNEGLBINDAPIPROC bind_api;
    if (!SYM(egl.get_proc, "eglGetProcAddress") || !SYM(query_string, "eglQueryString") ||
        !SYM(initialize, "eglInitialize") || !SYM(bind_api, "eglBindAPI") ||
        !SYM(egl.create, "eglCreateContext") || !SYM(egl.destroy, "eglDestroyContext") ||
        !SYM(egl.make_current, "eglMakeCurrent") || !SYM(egl.get_error, "eglGetError"))
        return fail("EGL: %s lacks the EGL 1.4 entry points", name);
    const char *client = query_string(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!has(client, "EGL_EXT_device_enumeration") || !has(client, "EGL_EXT_platform_device"))
        return fail("EGL: %s cannot enumerate devices (no EGL_EXT_device_enumeration or "
                    "EGL_EXT_platform_device)", name);
    PFNEGLQUERYDEVICESEXTPROC query_devices =
        (PFNEGLQUERYDEVICESEXTPROC)egl.get_proc("eglQueryDevicesEXT");
    PFNEGLQUERYDEVICESTRINGEXTPROC device_string =
        (PFNEGLQUERYDEVICESTRINGEXTPROC)egl.get_proc("eglQueryDeviceStringEXT");
    PFNEGLGETPLATFORMDISPLAYEXTPROC platform_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)egl.get_proc("eglGetPlatformDisplayEXT");
    EGLDeviceEXT dev[MAX_DEVICES];
    EGLint ndev = 0;
    if (!query_devices || !device_string || !platform_display ||
        !query_devices(MAX_DEVICES, dev, &ndev) || ndev < 1)
        return fail("EGL: %s", "no devices");
    /* the first GPU, or the device asked for */
    int pick = -1;
    const char *want = getenv("TREX_EGL_DEVICE");
    if (want) {
        char *end;
        long i = strtol(want, &end, 10);
        if (*want == 0 || *end || i < 0 || i >= ndev)
            return fail("EGL: TREX_EGL_DEVICE=%s: no such device", want);
        pick = (int)i;
    }
    for (int i = 0; i < ndev && pick < 0; i++)
        if (!has(device_string(dev[i], EGL_EXTENSIONS), "EGL_MESA_device_software"))
            pick = i;
    if (pick < 0)
        return fail("EGL: %s", "no GPU (only Mesa's software device)");
    EGLint major, minor;
    egl.dpy = platform_display(EGL_PLATFORM_DEVICE_EXT, dev[pick], NULL);
    if (egl.dpy == EGL_NO_DISPLAY || !initialize(egl.dpy, &major, &minor))
        return fail("EGL: %s", "cannot initialise the device's display");
    const char *ext = query_string(egl.dpy, EGL_EXTENSIONS);
    if (!has(ext, "EGL_KHR_surfaceless_context") || !has(ext, "EGL_KHR_no_config_context"))
        return fail("EGL: %s", "the device has no surfaceless, config-less contexts");
    if (!bind_api(EGL_OPENGL_API))
        return fail("EGL: %s", "the device has no desktop OpenGL");
    snprintf(egl.device, sizeof egl.device, "EGL device %d (%s)", pick,
             query_string(egl.dpy, EGL_VENDOR));
    return 0;
}

static void egl_open_once(void) { egl_load(); }

static int egl_open(char *why, size_t len)
{
    pthread_once(&egl.once, egl_open_once);
    if (egl.rc)
        snprintf(why, len, "%s", egl.why);
    return egl.rc;
}

static void *egl_create(void *share, char *why, size_t len)
{
    static const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                     EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                     EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    EGLContext c = egl.create(egl.dpy, EGL_NO_CONFIG_KHR, share ? (EGLContext)share : EGL_NO_CONTEXT,
                              attribs);
    if (c == EGL_NO_CONTEXT) {
        snprintf(why, len, "EGL: no OpenGL 3.3 core context (error 0x%04x)", egl.get_error());
        return NULL;
    }
    return c;
}

static int egl_make_current(void *ctx)
{
    return egl.make_current(egl.dpy, EGL_NO_SURFACE, EGL_NO_SURFACE,
                            ctx ? (EGLContext)ctx : EGL_NO_CONTEXT)
               ? 0
               : -EIO;
}

static void egl_destroy(void *ctx)
{
    if (ctx)
        egl.destroy(egl.dpy, (EGLContext)ctx);
}

static void (*egl_proc(const char *name))(void) { return egl.get_proc(name); }

static const char *egl_device(void) { return egl.device; }

const struct trex_glctx_ops trex_glctx_egl = {
    .name = "egl",
    .open = egl_open,
    .create = egl_create,
    .make_current = egl_make_current,
    .destroy = egl_destroy,
    .proc = egl_proc,
    .device = egl_device,
};
