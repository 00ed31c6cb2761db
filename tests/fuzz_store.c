/* libFuzzer target for the store's parsers: manifest text, index image and
 * brick header.  The first byte picks the parser.  Besides "no crash", it
 * checks that errors are one line and that accepted manifests re-format
 * and re-parse to the same geometry. */
#include "io_priv.h"

#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    struct trex_err e = {{0}};
    const char *buf = (const char *)data + 1;
    size_t len = size - 1;
    switch (data[0] % 4) {
    case 0: {
        struct trex_manifest m;
        if (trex_manifest_parse(buf, len, "f", &m, &e) == 0) {
            char *t;
            struct trex_manifest m2;
            if (trex_manifest_format(&m, &t) != 0)
                abort();
            if (trex_manifest_parse(t, strlen(t), "f", &m2, &e) != 0 ||
                memcmp(&m.geom, &m2.geom, sizeof m.geom) || m.steps != m2.steps)
                abort();
            trex_manifest_free(&m2);
            free(t);
            trex_manifest_free(&m);
        } else if (strchr(e.msg, '\n') || strncmp(e.msg, "f: ", 3)) {
            abort();
        }
        break;
    }
    case 1: {
        /* Counts come from the input's header so the parser gets past it. */
        if (len < 64)
            break;
        uint32_t steps = (uint32_t)data[17] % 8 + 1, nb = (uint32_t)data[21] % 8 + 1;
        struct trex_brick_rec recs[64];
        if (trex_index_parse(buf, len, "f", steps, nb, recs, &e) != 0 && strchr(e.msg, '\n'))
            abort();
        break;
    }
    case 2: {
        if (len < 4096)
            break;
        struct trex_brick_hdr h;
        trex_brick_hdr_parse(buf, "f", &h, &e);
        break;
    }
    case 3: {
        /* A manifest and its index, as a store is opened: the manifest's
         * counts size the index, and the store id binds the two.  The
         * manifest ends at the first NUL (manifests may not hold one). */
        const char *nul = memchr(buf, 0, len);
        if (!nul)
            break;
        struct trex_manifest m;
        if (trex_manifest_parse(buf, (size_t)(nul - buf), "f", &m, &e) != 0)
            break;
        const char *ix = nul + 1;
        size_t ilen = len - (size_t)(ix - buf);
        size_t isize = trex_index_size(m.steps, m.geom.nbricks);
        if (isize && isize <= (1u << 20)) {
            struct trex_brick_rec *recs =
                malloc((size_t)m.steps * m.geom.nbricks * sizeof *recs);
            if (recs && trex_index_parse(ix, ilen, "i", m.steps, m.geom.nbricks, recs, &e) == 0) {
                (void)trex_store_id(ix, ilen, &m);
                for (size_t i = 0; i < (size_t)m.steps * m.geom.nbricks; i++)
                    if (recs[i].qmin > recs[i].qmax)
                        abort(); /* the parser promises ordered ranges */
            } else if (recs && (strchr(e.msg, '\n') || strncmp(e.msg, "i: ", 3))) {
                abort();
            }
            free(recs);
        }
        trex_manifest_free(&m);
        break;
    }
    }
    return 0;
}
