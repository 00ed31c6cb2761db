/* The renderer table, and the quality settings every renderer reads. */
#include "trex_renderer.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

extern const struct trex_renderer_ops trex_renderer_raycast, trex_renderer_slicer;

/* One line per renderer; the first is the default. */
const struct trex_renderer_ops *const trex_renderers[] = {
    &trex_renderer_raycast,
#ifdef TREX_HAVE_SLICER
    &trex_renderer_slicer,
#endif
    NULL,
};

const struct trex_renderer_ops *trex_renderer_find(const char *name)
{
    for (size_t i = 0; trex_renderers[i]; i++)
        if (!strcmp(trex_renderers[i]->name, name))
            return trex_renderers[i];
    return NULL;
}

const char *trex_renderer_names(char *buf, size_t len)
{
    size_t n = 0;
    buf[0] = 0;
    for (size_t i = 0; trex_renderers[i] && n < len; i++)
        n += (size_t)snprintf(buf + n, len - n, "%s%s", i ? "|" : "", trex_renderers[i]->name);
    return buf;
}

int trex_renderer_create(const struct trex_renderer_ops **ops, const struct trex_renderer_setup *su,
                         void **ctx, char *note, size_t len, struct trex_err *e)
{
    note[0] = 0;
    if (!*ops)
        *ops = trex_renderers[0];
    int rc = (*ops)->create(su, ctx, e);
    if (rc != -ENOSYS || *ops == trex_renderers[0])
        return rc;
    snprintf(note, len, "%s: %s; drawing with the %s instead", (*ops)->name, e->msg,
             trex_renderers[0]->name);
    *ops = trex_renderers[0];
    return (*ops)->create(su, ctx, e);
}

void trex_quality_default(struct trex_quality *q)
{
    *q = (struct trex_quality){.ert = 0.99f, .ka = 0.3f, .kd = 0.7f, .ks = 0.3f,
                               .shininess = 24, .skip = 1, .simd = TREX_SIMD_AUTO};
}

static const char *const blend_names[] = {"composite", "mip", "minip", "average"};

const char *trex_blend_name(enum trex_blend b)
{
    return (unsigned)b < sizeof blend_names / sizeof blend_names[0] ? blend_names[b] : "?";
}

int trex_blend_parse(const char *s)
{
    for (int i = 0; i < (int)(sizeof blend_names / sizeof blend_names[0]); i++)
        if (!strcmp(s, blend_names[i]))
            return i;
    return -1;
}
