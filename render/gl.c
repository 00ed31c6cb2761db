/* Loading the GL entry points of gl_priv.h through a context back end. */
#include "gl_priv.h"

#include "trex_common.h"

#include <errno.h>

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
