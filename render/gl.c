/* Loading the GL entry points of gl_priv.h through a context back end. */
#include "gl_priv.h"

#include "trex_common.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

int trex_gl_load(const struct trex_glctx_ops *ops, struct trex_gl *gl, struct trex_err *e)
{
    char why[256] = "";
    int rc = ops->open(why, sizeof why);
    if (rc < 0)
        return trex_err_set(e, rc, "%s", why);
#define TREX_GL_LOAD(type, fn)                                                                 \
    if (!(gl->fn = (type)ops->proc("gl" #fn)))                                                 \
        return trex_err_set(e, -ENOSYS, "%s: no entry point gl" #fn, ops->name);
    TREX_GL_FUNCS(TREX_GL_LOAD)
#undef TREX_GL_LOAD
    return 0;
}

int trex_gl_choose(const struct trex_glctx_ops **ops, struct trex_gl *gl, struct trex_err *e)
{
    const struct trex_glctx_ops *order[2] = {NULL, &trex_glctx_osmesa};
#ifdef TREX_HAVE_EGL
    order[0] = &trex_glctx_egl;
#endif
    const char *want = getenv("TREX_GL");
    if (want && *want) {
        for (int i = 0; i < 2; i++)
            if (order[i] && !strcmp(want, order[i]->name)) {
                *ops = order[i];
                return trex_gl_load(order[i], gl, e);
            }
        return trex_err_set(e, -EINVAL, "TREX_GL=%s: not a GL back end of this build (%s)", want,
                            order[0] ? "egl or osmesa" : "osmesa");
    }
    int rc = -ENOSYS;
    for (int i = 0; i < 2 && rc < 0; i++)
        if (order[i] && (rc = trex_gl_load(order[i], gl, e)) == 0)
            *ops = order[i];
    return rc;
}
